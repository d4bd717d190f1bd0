//! The time march (docs/design.md, "One time step"): geometry, shedding, the influence
//! system, loads, roll-up.
//!
//! Per step `i ≥ 1`, in this order:
//! 1. geometry at `t_i = i Δt`: morph (Eqs 29–31), move (Eq 1), lattice;
//! 2. shed (Eqs 2–3): the trailing edge becomes wake row 0, the new ring carries the
//!    trailing ring circulation of step `i − 1`;
//! 3. solve Eq 4, `C1 Γ_wing = L − C2 Γ_wake`: `C1(m, n)` is the velocity along the
//!    normal `s_m` of collocation point `m` induced by unit ring `n` and its image,
//!    `L_m = s_m · (X_c^i − X_c^{i−1}) / Δt` (the surface's own velocity: flight,
//!    flapping and morphing; no separate freestream), the wake taken just after
//!    shedding; one LU per step (`Factor::factor`);
//! 4. loads (Eqs 5, 7–10, 34), see `loads`;
//! 5. roll-up (Eqs 11–12): every free wake corner moves by Δt times the velocity that
//!    wing and wake induce at the new circulation.
//!
//! Step 0 is geometry only, Γ = 0 (an impulsive start). The state after every step is
//! readable through the accessors, so a GUI can draw the run while it is computed.

use super::biot_savart::{
    AutoChoice, Induce, MIXED_PAIRS, Points, Segments, Velocities, add_induced, add_induced_sets, induce_at,
    influence_matrix,
};
use super::estimate::{Estimate, Size};
use super::geometry::BodyMesh;
use super::kinematics::{Pose, nodes_to_world};
use super::lattice::{Lattice, full_span, push_lattice_segments, push_split_lattice_segments};
use super::loads::{Means, PanelInputs, StepLoads, ks, paper_panel};
use super::lu::Factor;
use super::lu::{DenseLu, FaerLu};
use super::modes::{coordinates, morph_into};
use super::params::{ForceModel, Params, PowerModel};
use super::vec3::Vec3;
use super::wake::Wake;

/// What the time march needs of its scalar: the arithmetic ([`Real`](super::real::Real)), the
/// Biot–Savart sums ([`Induce`]) and the dense solve ([`Factor`]); `f64`, the dual
/// numbers and the direct method's tangent all have it.
pub trait Scalar: Induce + Factor {}

impl<T: Induce + Factor> Scalar for T {}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The influence matrix had a zero pivot (a degenerate lattice).
    #[error("step {step}: the influence matrix is singular (degenerate lattice)")]
    Singular {
        /// The step.
        step: usize,
    },
    /// A circulation, force or wake position became NaN or infinite.
    #[error("step {step}: non-finite {what} (the design or the time step is unphysical)")]
    NonFinite {
        /// The step.
        step: usize,
        /// What went non-finite.
        what: &'static str,
    },
    /// The run ended, but its means are physically impossible ([`crate::core::sanity`]).
    #[error("the cycle means are physically impossible: {0}")]
    Unphysical(String),
}

/// The wing at one step.
#[derive(Clone, Debug)]
struct Frame<T> {
    /// Morphed body-frame nodes of the half wing.
    body: Vec<Vec3<T>>,
    /// Body-frame nodes of the modelled surface (half or full span).
    model_body: Vec<Vec3<T>>,
    /// World-frame nodes of the half wing.
    half_world: Vec<Vec3<T>>,
    /// World-frame nodes of the modelled surface.
    world: Vec<Vec3<T>>,
    lattice: Lattice<T>,
    /// Ring circulations, row-major panels (m²/s).
    gamma: Vec<T>,
    /// Pressure jump p of Eq 9 per panel (Pa).
    pressure: Vec<T>,
    /// Panel span and chord from the body-frame mesh (m).
    span: Vec<T>,
    chord: Vec<T>,
}

default_without_bound!(Frame { body, model_body, half_world, world, lattice, gamma, pressure, span, chord });

/// Scratch buffers reused every step (no allocation in the step loop once warm).
#[derive(Debug)]
struct Scratch<T> {
    /// The wake's attached row: spanwise segments on the wing's trailing ring row.
    wake_attached: Segments<T>,
    /// The other spanwise wake segments.
    wake_span: Segments<T>,
    wake_chord: Segments<T>,
    wing_span: Segments<T>,
    wing_chord: Segments<T>,
    pts: Points<T>,
    vel: Velocities<T>,
    vel_wake_chord: Velocities<T>,
    vel_chord: Velocities<T>,
    matrix: Vec<T>,
    rhs: Vec<T>,
    /// `biot_savart.method = "auto"`'s verdicts for the wake sums: streamwise and
    /// spanwise at the collocation points, the roll-up, Kutta–Joukowski's.
    choices: [AutoChoice; 4],
}

default_without_bound!(Scratch {
    wake_attached,
    wake_span,
    wake_chord,
    wing_span,
    wing_chord,
    pts,
    vel,
    vel_wake_chord,
    vel_chord,
    matrix,
    rhs,
    choices
});

/// A running simulation.
#[derive(Debug)]
pub struct Simulation<T: Scalar> {
    params: Params<T>,
    body: BodyMesh,
    dt_s: f64,
    core2: T,
    /// Core radius² for the wing's own bound vortices at wing points: a roundoff
    /// guard only (1e-6 chord), so a point on a segment's line gets no spurious value.
    guard2: T,
    /// Corner columns of the modelled surface.
    cols: usize,
    /// Column of the root (on the symmetry plane).
    root_col: usize,
    step: usize,
    cur: Frame<T>,
    prev: Frame<T>,
    wake: Wake<T>,
    history: Vec<StepLoads<T>>,
    /// Added to the generalised coordinates at step `i`: `offsets[i] = [θ1, θ2, δ1, δ2]`
    /// (rad, m; empty for none). The hook of the per-step modal sensitivity (tangents
    /// with direction j seeded at step j only).
    offsets: Vec<[T; 4]>,
    scratch: Scratch<T>,
}

impl<T: Scalar> Simulation<T> {
    /// Set up step 0 (geometry only, Γ = 0).
    pub fn new(params: Params<T>) -> Self {
        Self::start(params, Vec::new())
    }

    fn start(params: Params<T>, offsets: Vec<[T; 4]>) -> Self {
        let body = BodyMesh::new(&params.wing, &params.mesh);
        let n = params.mesh.spanwise;
        let (cols, root_col) = if params.wake.symmetry { (n + 1, 0) } else { (2 * n + 1, n) };
        let core = params.wake.core_radius_m;
        let mut sim = Self {
            dt_s: params.dt_s(),
            core2: T::from_f64(core * core),
            guard2: T::from_f64((1e-6 * params.wing.root_chord_m).powi(2)),
            params,
            body,
            cols,
            root_col,
            step: 0,
            cur: Frame::default(),
            prev: Frame::default(),
            wake: Wake::default(),
            history: Vec::new(),
            offsets,
            scratch: Scratch::default(),
        };
        let mut f = Frame::default();
        sim.build_frame(0, &mut f);
        f.gamma = vec![T::from_f64(0.0); f.lattice.panels()];
        f.pressure = f.gamma.clone();
        sim.wake = Wake::start(Self::trailing_edge(&f));
        let zero = T::from_f64(0.0);
        let ks0 = sim.ks_of(&f);
        sim.history.push(StepLoads {
            step: 0,
            t_s: 0.0,
            flap_rad: Pose::at(&sim.params.motion, 0.0).flap_rad,
            cl: zero,
            ct: zero,
            cp: zero,
            cp_force: zero,
            cp_pressure: zero,
            ks_m: ks0,
        });
        sim.cur = f;
        if Estimate::of(Size::of(&sim.params)).largest_sum >= MIXED_PAIRS as f64 {
            // A run whose largest sum will reach the exact sums' limit takes one
            // precision from its first step (`auto`: mixed for every wake sum).
            sim.scratch.choices.iter_mut().for_each(AutoChoice::set_large);
        }
        sim
    }

    /// Set up step 0, with `offset = (j, dq)` added to the generalised coordinates of
    /// step `j` only (a per-step shape change, the design variables x^j of Eq 14 in
    /// modal coordinates).
    pub fn with_offset(params: Params<T>, offset: (usize, [T; 4])) -> Self {
        let zero = T::from_f64(0.0);
        let mut offsets = vec![[zero; 4]; offset.0 + 1];
        offsets[offset.0] = offset.1;
        Self::start(params, offsets)
    }

    /// Set up step 0, with `offsets[i]` added to the generalised coordinates of step
    /// `i` (steps beyond the vector get none).
    pub fn with_offsets(params: Params<T>, offsets: Vec<[T; 4]>) -> Self {
        Self::start(params, offsets)
    }

    /// The parameters.
    pub fn params(&self) -> &Params<T> {
        &self.params
    }
    /// The last computed step.
    pub fn step(&self) -> usize {
        self.step
    }
    /// Whether every step of the case has been computed.
    pub fn is_done(&self) -> bool {
        self.step >= self.params.time.steps
    }
    /// Loads of steps `0..=step()`.
    pub fn history(&self) -> &[StepLoads<T>] {
        &self.history
    }
    /// The wing's lattice at the last step (world frame).
    pub fn lattice(&self) -> &Lattice<T> {
        &self.cur.lattice
    }
    /// Morphed body-frame nodes of the half wing at the last step (row-major, M + 1
    /// rows of N + 1 columns, root first).
    pub fn body_nodes(&self) -> &[Vec3<T>] {
        &self.cur.body
    }
    /// World-frame surface nodes of the modelled wing at the last step.
    pub fn surface_nodes(&self) -> &[Vec3<T>] {
        &self.cur.world
    }
    /// World-frame surface nodes of the modelled wing at step `i`, morphed and moved
    /// as the march builds them at `t = i Δt`, whether or not the run has reached it.
    pub fn surface_nodes_at(&self, i: usize) -> Vec<Vec3<T>> {
        let mut f = Frame::default();
        self.build_frame(i, &mut f);
        f.world
    }
    /// Ring circulations at the last step (m²/s).
    pub fn gamma(&self) -> &[T] {
        &self.cur.gamma
    }
    /// Pressure jump per panel at the last step (Pa).
    pub fn pressure(&self) -> &[T] {
        &self.cur.pressure
    }
    /// The wake after the last step's roll-up.
    pub fn wake(&self) -> &Wake<T> {
        &self.wake
    }
    /// Wing panels of the model (both halves counted once each when not symmetric).
    pub fn wing_panels(&self) -> usize {
        self.cur.lattice.panels()
    }
    /// Cycle means over the averaging window (Eq 13), once the run is complete.
    pub fn means(&self) -> Means<T> {
        Means::of(&self.history, self.params.time.average_from, self.params.time.steps)
    }

    /// Run every remaining step.
    pub fn run(&mut self) -> Result<Means<T>, SolveError> {
        while !self.is_done() {
            self.advance()?;
        }
        Ok(self.means())
    }

    /// Compute the next step; returns its loads.
    pub fn advance(&mut self) -> Result<&StepLoads<T>, SolveError> {
        let i = self.step + 1;
        std::mem::swap(&mut self.cur, &mut self.prev);
        let mut f = std::mem::take(&mut self.cur);
        self.build_frame(i, &mut f);
        self.cur = f;
        let pc = self.cols - 1;
        let te_gamma = &self.prev.gamma[self.prev.gamma.len() - pc..];
        self.wake.shed(Self::trailing_edge(&self.cur), te_gamma);
        self.build_wake_segments();
        self.solve_circulation(i)?;
        let loads = self.loads(i)?;
        self.history.push(loads);
        if self.params.wake.free {
            self.roll_up(i)?;
        }
        self.step = i;
        Ok(&self.history[i])
    }

    fn build_frame(&self, i: usize, f: &mut Frame<T>) {
        let t = i as f64 * self.dt_s;
        let mut q = coordinates(&self.params.morphing, t / self.params.period_s());
        if let Some(dq) = self.offsets.get(i) {
            for k in 0..4 {
                q[k] += dq[k];
            }
        }
        morph_into(&self.body, &self.params.morphing, q, &mut f.body);
        let pose = Pose::at(&self.params.motion, t);
        let half_cols = self.params.mesh.spanwise + 1;
        let rows = self.params.mesh.chordwise + 1;
        nodes_to_world(&pose, &f.body, half_cols, &mut f.half_world);
        if self.params.wake.symmetry {
            f.world.clone_from(&f.half_world);
            f.model_body.clone_from(&f.body);
        } else {
            full_span(&f.half_world, rows, half_cols, &mut f.world);
            full_span(&f.body, rows, half_cols, &mut f.model_body);
        }
        f.lattice.build(&f.world, rows, self.cols, self.params.mesh.last_ring);
        panel_dimensions(&f.model_body, rows, self.cols, &mut f.span, &mut f.chord);
    }

    /// The last ring row of a frame: where the wake is attached.
    fn trailing_edge(f: &Frame<T>) -> &[Vec3<T>] {
        let lat = &f.lattice;
        &lat.rings[(lat.rows - 1) * lat.cols..]
    }

    fn build_wake_segments(&mut self) {
        let s = &mut self.scratch;
        s.wake_span.clear();
        s.wake_chord.clear();
        let w = &self.wake;
        push_lattice_segments(
            &w.corners,
            &w.gamma,
            w.rows(),
            w.cols,
            self.params.wake.symmetry,
            Some(&mut s.wake_span),
            Some(&mut s.wake_chord),
        );
        // The attached row's spanwise segments come first (with their images).
        let k = (w.cols - 1) * if self.params.wake.symmetry { 2 } else { 1 };
        s.wake_span.split_front_into(k, &mut s.wake_attached);
    }

    /// Eq 4: assemble, factor and solve for the wing's circulation at step `i`.
    fn solve_circulation(&mut self, i: usize) -> Result<(), SolveError> {
        let mirror = self.params.wake.symmetry;
        let lat = &self.cur.lattice;
        let n = lat.panels();
        let s = &mut self.scratch;
        let (guard, core2) = (self.guard2, self.core2);
        s.pts.assign(&lat.colloc);
        let far = &self.params.biot_savart;
        let Scratch { wake_attached, wake_span, wake_chord, pts, vel, vel_wake_chord, matrix, choices, .. } = &mut *s;
        // Wake influence, streamwise and spanwise parts kept apart (Eq 5 reuses the first).
        let mut wake = move || {
            vel_wake_chord.zeroed(n);
            induce_at(far, &mut choices[0], i, &[&*wake_chord], pts, core2, vel_wake_chord);
            vel.zeroed(n);
            induce_at(far, &mut choices[1], i, &[&*wake_span], pts, core2, vel);
            add_induced(wake_attached, pts, guard, vel);
        };
        // The matrix is factored (serial) while the wake sums run beside it: the same
        // results, in less time on a second core.
        let factor = || {
            if T::DIRECT {
                value_factors(lat, mirror, guard).map(Factors::Values)
            } else {
                influence_matrix(lat, mirror, guard, matrix);
                T::factor(matrix, n).map(Factors::Own)
            }
        };
        // A scalar that records its operations on this thread's tape runs the wake
        // sums here (a rayon join called from outside the pool would move both) and the
        // factoring, in values with nothing recorded, on a thread of its own.
        let lu = if T::RECORDS {
            std::thread::scope(|s| {
                let lu = s.spawn(factor);
                wake();
                // A panic there is a panic here, as `rayon::join` passes it on.
                lu.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
        } else {
            rayon::join(factor, wake).0
        };
        let lu = lu.ok_or(SolveError::Singular { step: i })?;
        let inv_dt = T::from_f64(1.0 / self.dt_s);
        s.rhs.clear();
        for m in 0..n {
            let v_surface = (lat.colloc[m] - self.prev.lattice.colloc[m]) * inv_dt;
            let v_wake = s.vel.get(m) + s.vel_wake_chord.get(m);
            s.rhs.push((v_surface - v_wake).dot(lat.normal[m]));
        }
        match lu {
            Factors::Own(lu) => lu.solve_in_place(&mut s.rhs),
            Factors::Values(values) => direct_solve(lat, mirror, guard, &s.pts, values, &mut s.rhs),
        }
        if s.rhs.iter().any(|g| !g.value().is_finite()) {
            return Err(SolveError::NonFinite { step: i, what: "circulation" });
        }
        self.cur.gamma.clone_from(&s.rhs);
        Ok(())
    }

    /// Loads at step `i` (Eqs 5, 7–10, 34) or Kutta–Joukowski.
    fn loads(&mut self, i: usize) -> Result<StepLoads<T>, SolveError> {
        let p = &self.params;
        let mirror = p.wake.symmetry;
        let s = &mut self.scratch;
        let (cur, prev) = (&mut self.cur, &self.prev);
        let lat = &cur.lattice;
        let n = lat.panels();
        let pc = self.cols - 1;
        // Eq 5: streamwise segments of wing and wake at the collocation points.
        s.wing_span.clear();
        s.wing_chord.clear();
        push_lattice_segments(
            &lat.rings,
            &cur.gamma,
            lat.rows,
            lat.cols,
            mirror,
            Some(&mut s.wing_span),
            Some(&mut s.wing_chord),
        );
        s.vel_chord.clone_from(&s.vel_wake_chord);
        add_induced(&s.wing_chord, &s.pts, self.guard2, &mut s.vel_chord);
        let rho = T::from_f64(p.motion.density_kg_m3);
        let inv_dt = T::from_f64(1.0 / self.dt_s);
        let flight = Vec3::from_f64([-p.motion.speed_m_s, 0.0, 0.0]);
        let (mut force, mut p_force, mut p_pressure) = (Vec3::zero(), T::from_f64(0.0), T::from_f64(0.0));
        cur.pressure.clear();
        let half = T::from_f64(0.5);
        for k in 0..n {
            let v = (lat.colloc[k] - prev.lattice.colloc[k]) * inv_dt;
            let up = |g: &[T]| if k >= pc { g[k - pc] } else { T::from_f64(0.0) };
            let bar = (cur.gamma[k] + up(&cur.gamma)) * half;
            let bar_prev = (prev.gamma[k] + up(&prev.gamma)) * half;
            let inputs = PanelInputs {
                velocity: v,
                velocity_flap: v - flight,
                normal: lat.normal[k],
                chord_dir: lat.chord_dir[k],
                span_m: cur.span[k],
                chord_m: cur.chord[k],
                induced_streamwise: s.vel_chord.get(k),
                d_gamma: cur.gamma[k] - up(&cur.gamma),
                d_gamma_bar_dt: (bar - bar_prev) * inv_dt,
            };
            let (f, pf, pp) = paper_panel(&inputs, rho);
            cur.pressure.push(rho * (v.norm() * inputs.d_gamma / inputs.chord_m + inputs.d_gamma_bar_dt));
            force += f;
            p_force += pf;
            p_pressure += pp;
        }
        // The panel loop runs for either force model: it gives the pressure jump and
        // the Eq 9 power that every run reports.
        if p.forces == ForceModel::KuttaJoukowski {
            (force, p_force) = kutta_joukowski(
                s,
                cur,
                prev,
                mirror,
                [self.guard2, self.core2],
                (&p.biot_savart, i),
                rho,
                inv_dt,
                flight,
            );
        }
        let halves = T::from_f64(if mirror { 2.0 } else { 1.0 });
        let qs = T::from_f64(p.dynamic_pressure_pa() * p.reference_area_m2());
        let qsu = qs * T::from_f64(p.motion.speed_m_s);
        let cp_force = halves * p_force / qsu;
        let cp_pressure = halves * p_pressure / qsu;
        let loads = StepLoads {
            step: i,
            t_s: i as f64 * self.dt_s,
            flap_rad: Pose::at(&p.motion, i as f64 * self.dt_s).flap_rad,
            cl: halves * force.z / qs,
            ct: -(halves * force.x) / qs,
            cp: match p.power {
                PowerModel::Force => cp_force,
                PowerModel::Pressure => cp_pressure,
            },
            cp_force,
            cp_pressure,
            ks_m: self.ks_of(&self.cur),
        };
        let finite = [loads.cl, loads.ct, loads.cp_force, loads.cp_pressure].iter().all(|x| x.value().is_finite());
        if !finite {
            return Err(SolveError::NonFinite { step: i, what: "load" });
        }
        Ok(loads)
    }

    /// Eq 34 at one frame: upward deflection of every half-wing body node.
    fn ks_of(&self, f: &Frame<T>) -> T {
        let limit = self.params.ks_limit_m;
        let d = f.body.iter().zip(&self.body.nodes).map(move |(x, o)| x.z - T::from_f64(o.z_m + limit));
        ks(d, self.params.ks_rho_per_m)
    }

    /// Eqs 11–12: move the free wake corners with the induced velocity.
    fn roll_up(&mut self, i: usize) -> Result<(), SolveError> {
        let range = self.wake.free_range(self.params.wake.free_rows);
        if range.is_empty() {
            return Ok(());
        }
        let s = &mut self.scratch;
        s.pts.assign(&self.wake.corners[range.clone()]);
        s.vel.zeroed(range.len());
        let all = [&s.wing_span, &s.wing_chord, &s.wake_attached, &s.wake_span, &s.wake_chord];
        induce_at(&self.params.biot_savart, &mut s.choices[2], i, &all, &s.pts, self.core2, &mut s.vel);
        if s.pts.len() * all.iter().map(|set| set.len()).sum::<usize>() >= MIXED_PAIRS {
            // The run is past the exact sums' size: its other sums follow (`auto`).
            s.choices.iter_mut().for_each(AutoChoice::set_large);
        }
        let dt = T::from_f64(self.dt_s);
        let cols = self.wake.cols;
        for (k, c) in self.wake.corners[range.clone()].iter_mut().enumerate() {
            *c += s.vel.get(k) * dt;
            if (range.start + k) % cols == self.root_col {
                c.y = T::from_f64(0.0);
            }
        }
        if self.wake.corners[range].iter().any(|c| !c.x.value().is_finite() || !c.z.value().is_finite()) {
            return Err(SolveError::NonFinite { step: i, what: "wake position" });
        }
        Ok(())
    }
}

/// KS (Eq 34, m) of the wing's body at steps `from..=` the case's last, from the
/// geometry alone: the values a run's history holds, without the flow.
pub fn ks_steps<T: Scalar>(params: Params<T>, from: usize) -> Vec<(usize, T)> {
    let sim = Simulation::start(params, Vec::new());
    let mut f = Frame::default();
    (from..=sim.params.time.steps)
        .map(|i| {
            sim.build_frame(i, &mut f);
            (i, sim.ks_of(&f))
        })
        .collect()
}

/// Eq 21 for the direct method's tangents: `C1 Γ = b` in values with faer's LU, then
/// `C1 dΓ = db − dC1 Γ` for every direction through the same factors.
///
/// `dC1 Γ` (how the matrix changes with the geometry, times the circulation) is never
/// formed as a matrix: it is the tangent of `s_m · u_m`, `u_m` the velocity that the
/// wing's rings, carrying the solved values Γ as constants, induce at collocation
/// point `m` (the same segments, images and guard core as `C1`; the kernel's tangent
/// is the hand-derived one, and the normals' tangents come from the rings'). `lu`
/// is [`value_factors`]'s; `rhs` holds Γ on return.
fn direct_solve<T: Scalar>(lat: &Lattice<T>, mirror: bool, guard: T, colloc: &Points<T>, lu: FaerLu, rhs: &mut [T]) {
    let n = lat.panels();
    let mut gamma: Vec<f64> = rhs.iter().map(|b| b.value()).collect();
    lu.solve_in_place(&mut gamma);
    let constants: Vec<T> = gamma.iter().map(|&g| T::from_f64(g)).collect();
    let mut segs = Segments::new();
    push_lattice_segments(&lat.rings, &constants, lat.rows, lat.cols, mirror, None, Some(&mut segs));
    let mut span = Segments::new();
    push_lattice_segments(&lat.rings, &constants, lat.rows, lat.cols, mirror, Some(&mut span), None);
    let mut vel = Velocities::default();
    vel.zeroed(n);
    add_induced_sets(&[&span, &segs], colloc, guard, &mut vel);
    let r: Vec<T> = (0..n).map(|m| rhs[m] - vel.get(m).dot(lat.normal[m])).collect();
    T::direct_circulation(lu, &gamma, &r, rhs);
}

/// The factors a step solves Eq 4 with: the matrix's own, or for the direct method's
/// tangent those of its values ([`direct_solve`]).
enum Factors<L> {
    Own(L),
    Values(FaerLu),
}

/// The factors of `C1` in values, for [`direct_solve`]; `None` on a singular matrix.
fn value_factors<T: Scalar>(lat: &Lattice<T>, mirror: bool, guard: T) -> Option<FaerLu> {
    let value = |x: &[Vec3<T>]| x.iter().map(|p| Vec3::new(p.x.value(), p.y.value(), p.z.value())).collect();
    let vlat = Lattice::<f64> {
        rows: lat.rows,
        cols: lat.cols,
        rings: value(&lat.rings),
        colloc: value(&lat.colloc),
        normal: value(&lat.normal),
        chord_dir: Vec::new(),
    };
    let mut matrix = Vec::new();
    influence_matrix(&vlat, mirror, guard.value(), &mut matrix);
    f64::factor(&matrix, lat.panels())
}

/// Panel span and chord from body-frame nodes (mean of opposite edges, m).
fn panel_dimensions<T: Scalar>(nodes: &[Vec3<T>], rows: usize, cols: usize, span: &mut Vec<T>, chord: &mut Vec<T>) {
    let at = |i: usize, j: usize| nodes[i * cols + j];
    let half = T::from_f64(0.5);
    span.clear();
    chord.clear();
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            span.push(half * ((at(i, j + 1) - at(i, j)).norm() + (at(i + 1, j + 1) - at(i + 1, j)).norm()));
            chord.push(half * ((at(i + 1, j) - at(i, j)).norm() + (at(i + 1, j + 1) - at(i, j + 1)).norm()));
        }
    }
}

/// Kutta–Joukowski forces: `ρ Γ (u × l)` on every bound segment (the trailing row,
/// a quarter panel behind the trailing edge, is shed vorticity and carries none), `u`
/// the fluid velocity relative to the segment's midpoint, induced by every other
/// segment ([`push_split_lattice_segments`]); plus `ρ dΓ/dt A n` per ring.
/// `mirror`: whether the wing's sets carry images in y = 0; `cores`: the bound
/// vortices' guard and the wake core (radius², m²); `far`: how the wake's sums run,
/// and the step. Returns the force (N) and the force-based power (W).
#[allow(clippy::too_many_arguments)]
fn kutta_joukowski<T: Scalar>(
    s: &mut Scratch<T>,
    cur: &Frame<T>,
    prev: &Frame<T>,
    mirror: bool,
    cores: [T; 2],
    (far, step): (&super::biot_savart::FarField, usize),
    rho: T,
    inv_dt: T,
    flight: Vec3<T>,
) -> (Vec3<T>, T) {
    let (lat, plat) = (&cur.lattice, &prev.lattice);
    let (rows, cols) = (lat.rows, lat.cols);
    let (mut span, mut chord) = (Segments::new(), Segments::new());
    push_lattice_segments(&lat.rings, &cur.gamma, rows, cols, false, Some(&mut span), Some(&mut chord));
    let (mut pspan, mut pchord) = (Segments::new(), Segments::new());
    push_lattice_segments(&plat.rings, &cur.gamma, rows, cols, false, Some(&mut pspan), Some(&mut pchord));
    let half = T::from_f64(0.5);
    // (start, end, Γ, midpoint one step earlier); spanwise rows 0..M−1 come first.
    let bound_span =
        (0..(rows - 1) * (cols - 1)).map(|k| (span.a(k), span.b(k), span.gamma(k), (pspan.a(k) + pspan.b(k)) * half));
    let bound_chord =
        (0..chord.len()).map(|k| (chord.a(k), chord.b(k), chord.gamma(k), (pchord.a(k) + pchord.b(k)) * half));
    let segs: Vec<_> = bound_span.chain(bound_chord).collect();
    s.vel.zeroed(segs.len());
    let [guard2, core2] = cores;
    // The wing's segments with each bound one split at its midpoint, the point where
    // its force takes the velocity: there it (and its image, on the symmetry plane)
    // induces exactly zero, the kernels' value at a segment's own end. Without the
    // bound vortices' guard core: at a segment's end the core leaves derivative terms
    // of order 1/δ² (δ = 1e-6 chord) in the point's motion and in the end's, which
    // cancel only to their rounding; with none, every kernel gives zero there, in
    // the value and in each derivative. (No midpoint lies on another bound line; the
    // core changes the velocities elsewhere by about (δ/d)², parts in 1e10.)
    let (mut wing_span, mut wing_chord, mut mids) = (Segments::new(), Segments::new(), Vec::new());
    push_split_lattice_segments(&lat.rings, &cur.gamma, rows, cols, mirror, &mut wing_span, &mut wing_chord, &mut mids);
    debug_assert_eq!(mids.len(), segs.len());
    s.pts.assign(&mids);
    add_induced_sets(&[&wing_span, &wing_chord], &s.pts, T::from_f64(0.0), &mut s.vel);
    add_induced(&s.wake_attached, &s.pts, guard2, &mut s.vel);
    induce_at(far, &mut s.choices[3], step, &[&s.wake_span, &s.wake_chord], &s.pts, core2, &mut s.vel);
    let mut force = Vec3::zero();
    let mut power = T::from_f64(0.0);
    for (k, &(a, b, gamma, prev_mid)) in segs.iter().enumerate() {
        let v_kin = ((a + b) * half - prev_mid) * inv_dt;
        let f = (s.vel.get(k) - v_kin).cross(b - a) * (rho * gamma);
        power -= f.dot(v_kin - flight);
        force += f;
    }
    for p in 0..cur.gamma.len() {
        let c = lat.ring_corners(p);
        let area = (c[2] - c[0]).cross(c[1] - c[3]) * half;
        let f = area * (rho * (cur.gamma[p] - prev.gamma[p]) * inv_dt);
        let v = (lat.colloc[p] - plat.colloc[p]) * inv_dt;
        power -= f.dot(v - flight);
        force += f;
    }
    (force, power)
}
