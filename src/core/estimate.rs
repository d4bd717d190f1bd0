//! What a run will cost, from its sizes alone, before any of it is allocated: memory,
//! Biot–Savart pair evaluations, and (with [`calibrate`]) seconds.
//!
//! Every count is an `f64`, so no size overflows: an absurd case gets an absurd
//! (or infinite) estimate, never a panic.

use super::params::Params;

/// The sizes a run's cost depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    /// Chordwise panels M.
    pub chordwise: f64,
    /// Spanwise panels N on each half (`mesh.spanwise`): the modelled half with
    /// symmetry, each of the two halves modelled without it.
    pub spanwise: f64,
    /// Time steps.
    pub steps: f64,
    /// One half modelled with mirror images (each influence evaluated twice).
    pub symmetry: bool,
    /// Free wake (roll-up).
    pub free_wake: bool,
    /// Newest wake rows that move (0: all).
    pub free_rows: f64,
    /// Tangent directions carried (0 for a plain run; a gradient run's variables).
    pub directions: f64,
}

/// Bytes that reverse mode's record of a run of these sizes holds
/// ([`crate::core::sensitivity::Method::Adjoint`]): about 80 B a recorded variable
/// (its record, value and adjoints, and the sums' records of their inputs), with
/// about 15 variables a wake corner and step and 312 a wing node and step, and the
/// factors of every step's influence matrix.
/// Fitted to three recorded runs (the paper's case over 1.25 periods and 12 x 20 / 80
/// over 0.75 and 1.25; within 10 % of their counts, docs/performance.md).
pub fn adjoint_bytes(s: Size) -> f64 {
    let n = if s.symmetry { s.spanwise } else { 2.0 * s.spanwise };
    let (cols, nodes) = (n + 1.0, (s.chordwise + 1.0) * (n + 1.0));
    // Σ over the steps of the wake's corners (an upper bound for a wake with fixed
    // rows: its images are recorded every step, moving or not).
    let corners = cols * s.steps * (s.steps + 1.0) / 2.0;
    // Each step's solve keeps the factors of its `C1` (faer's L and U, two n x n
    // matrices of 8-byte entries).
    let factors = 16.0 * (s.chordwise * n).powi(2) * s.steps;
    80.0 * (15.0 * corners + 312.0 * nodes * s.steps) + factors
}

impl Size {
    /// The sizes of `params`, a plain run.
    pub fn of<T>(params: &Params<T>) -> Self {
        Self {
            chordwise: params.mesh.chordwise as f64,
            spanwise: params.mesh.spanwise as f64,
            steps: params.time.steps as f64,
            symmetry: params.wake.symmetry,
            free_wake: params.wake.free,
            free_rows: params.wake.free_rows as f64,
            directions: 0.0,
        }
    }

    /// The same run carrying `n` tangent directions (the direct method).
    pub fn with_directions(self, n: usize) -> Self {
        Self { directions: n as f64, ..self }
    }
}

/// A run's estimated cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Wing panels modelled.
    pub wing_panels: f64,
    /// Wake panels at the last step.
    pub wake_panels: f64,
    /// Peak memory (bytes): the influence matrix and its factors, the wake, the
    /// history, times the tangent directions carried where they multiply.
    pub memory_bytes: f64,
    /// Biot–Savart segment–point evaluations over the whole run.
    pub pairs: f64,
    /// Segment–point pairs of the run's largest single sum over the wake, at its last
    /// step: the larger of its roll-up (free wake; two segments a panel, about 8 % fewer
    /// than the solver's sets hold) and one of its two sums at the collocation points
    /// (the wake's spanwise or streamwise segments).
    pub largest_sum: f64,
}

impl Estimate {
    /// From the sizes: per step, the wing's matrix (4 segments a ring), the wake's
    /// influence on the wing and, with a free wake, every moving wake node against every
    /// segment; twice over with symmetry; times (1 + directions) for a tangent run.
    pub fn of(s: Size) -> Self {
        // Without symmetry both halves are modelled: 2N panels across, no images.
        let n = if s.symmetry { s.spanwise } else { 2.0 * s.spanwise };
        let (m, steps) = (s.chordwise, s.steps);
        let wing = m * n;
        let images = if s.symmetry { 2.0 } else { 1.0 };
        let tangent = 1.0 + s.directions;
        // Σ_{i=1..S} of the wake's rows i, and of their squares.
        let rows = steps * (steps + 1.0) / 2.0;
        let rows2 = steps * (steps + 1.0) * (2.0 * steps + 1.0) / 6.0;
        let matrix = 4.0 * wing * wing * steps;
        let wake_on_wing = 2.0 * wing * n * rows;
        let rollup = if !s.free_wake {
            0.0
        } else if s.free_rows > 0.0 {
            // Only the newest rows move: (free rows x N nodes) against every segment.
            let moving = s.free_rows.min(steps) * (n + 1.0);
            moving * 2.0 * (wing * steps + n * rows)
        } else {
            (n + 1.0) * 2.0 * (wing * rows + n * rows2)
        };
        let pairs = images * tangent * (matrix + wake_on_wing + rollup);
        // The last step's sums: the moving nodes against the wing's and the wake's
        // segments (two a panel), and the collocation points against one of the wake's
        // two sets (one segment a panel).
        let last_rollup = if !s.free_wake {
            0.0
        } else {
            let rows = if s.free_rows > 0.0 { s.free_rows.min(steps) } else { steps };
            rows * (n + 1.0) * 2.0 * (wing + n * steps)
        };
        let largest_sum = images * last_rollup.max(wing * n * steps);
        // The matrix and its LU (and the solver's copies of the right-hand side), the
        // wake's nodes and circulations with their tangents, a history row per step.
        let wake_nodes = (n + 1.0) * (steps + 1.0);
        let memory_bytes = 8.0 * (2.0 * wing * wing + 6.0 * wing * tangent)
            + 32.0 * wake_nodes * tangent * 2.0
            + 80.0 * steps * tangent
            + 32.0e6;
        Self { wing_panels: wing * images, wake_panels: n * steps * images, memory_bytes, pairs, largest_sum }
    }

    /// Seconds at `seconds_per_pair` (from [`calibrate`]).
    pub fn seconds(&self, seconds_per_pair: f64) -> f64 {
        self.pairs * seconds_per_pair
    }
}

/// Seconds per Biot–Savart pair of this build on this machine: `params` at 6 x 10
/// panels with a free wake, timed between its steps 60 and 120, over the pairs those
/// steps add (the marginal cost, which a long run's time is, free of the fixed costs of
/// a short one; about half a second).
pub fn calibrate(params: &Params<f64>) -> f64 {
    const FROM: usize = 60;
    const TO: usize = 120;
    let mut p = params.clone();
    p.mesh.chordwise = 6;
    p.mesh.spanwise = 10;
    p.time.steps = TO;
    p.time.average_from = 1;
    p.wake.free = true;
    p.wake.free_rows = 0;
    let pairs = |steps: usize| Estimate::of(Size { steps: steps as f64, ..Size::of(&p) }).pairs;
    let mut sim = super::solver::Simulation::new(p.clone());
    let mut started = std::time::Instant::now();
    while !sim.is_done() {
        if sim.step() == FROM {
            started = std::time::Instant::now();
        }
        if sim.advance().is_err() {
            break;
        }
    }
    started.elapsed().as_secs_f64() / (pairs(TO) - pairs(FROM)).max(1.0)
}

/// A byte count as a person reads it (`12.8 GB`).
pub fn bytes(b: f64) -> String {
    match b {
        b if !b.is_finite() => "an unbounded amount".into(),
        b if b >= 1e15 => format!("{b:.1e} bytes"),
        b if b >= 1e12 => format!("{:.3} TB", b / 1e12),
        b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        b => format!("{:.0} MB", b / 1e6),
    }
}

/// A duration as a person reads it (`3 min`, `2.5 h`, `4e12 years`).
pub fn duration(s: f64) -> String {
    match s {
        s if !s.is_finite() => "forever".into(),
        s if s >= 3.15e7 => format!("{:.2e} years", s / 3.15e7),
        s if s >= 2.0 * 86_400.0 => format!("{:.1} days", s / 86_400.0),
        s if s >= 2.0 * 3_600.0 => format!("{:.1} h", s / 3_600.0),
        s if s >= 120.0 => format!("{:.0} min", s / 60.0),
        s => format!("{s:.1} s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn size(m: f64, n: f64, steps: f64) -> Size {
        Size { chordwise: m, spanwise: n, steps, symmetry: true, free_wake: true, free_rows: 0.0, directions: 0.0 }
    }

    #[test]
    fn a_200_by_200_mesh_needs_the_memory_it_took() {
        // The measurement: 12.5 GB reached in 8 s (and still growing) before a
        // memory limit aborted it; the matrix and its LU alone are 2 x 40000² x 8 B.
        let e = Estimate::of(size(200.0, 200.0, 50.0));
        assert!(e.memory_bytes > 25e9 && e.memory_bytes < 27e9, "{}", bytes(e.memory_bytes));
    }

    #[test]
    fn absurd_sizes_give_infinite_estimates_not_panics() {
        let e = Estimate::of(size(9.2e18, 10.0, 1e300));
        assert!(e.memory_bytes.is_infinite() || e.memory_bytes > 1e30);
        assert!(e.pairs.is_infinite());
        assert_eq!(duration(e.seconds(1e-9)), "forever");
    }

    #[test]
    fn the_largest_sum_is_the_last_roll_up() {
        // The paper's case (6 x 10 panels, images, 50 steps): the solver's last roll-up
        // sums 550 moving nodes (50 free rows of 11) against about 2410 segments, images
        // included (1.33e6 pairs); the estimate counts two segments a panel, 1120 a half.
        let e = Estimate::of(size(6.0, 10.0, 50.0));
        assert_eq!(e.largest_sum, 550.0 * 2.0 * 1120.0);
        // Without roll-up, the collocation points against one of the wake's sets.
        let fixed = Estimate::of(Size { free_wake: false, ..size(6.0, 10.0, 50.0) });
        assert_eq!(fixed.largest_sum, 2.0 * 60.0 * 500.0);
        // Without symmetry both halves are modelled, 20 panels across, no images: 1050
        // moving nodes (the solver's count too) against 2240 segments (the solver's
        // about 2400, as with images).
        let full = Estimate::of(Size { symmetry: false, ..size(6.0, 10.0, 50.0) });
        assert_eq!(full.largest_sum, 1050.0 * 2240.0);
        assert_eq!(full.wing_panels, 120.0);
    }

    #[test]
    fn the_free_wake_is_cubic_in_steps() {
        // Doubling the steps of a long run costs close to 8 times the pairs.
        let (a, b) = (Estimate::of(size(6.0, 10.0, 400.0)), Estimate::of(size(6.0, 10.0, 800.0)));
        let ratio = b.pairs / a.pairs;
        assert!(ratio > 7.0 && ratio < 8.0, "{ratio}");
    }
}
