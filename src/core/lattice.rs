//! The vortex lattice of the wing at one step: ring corners, collocation points,
//! normals, and the unique segments of any ring lattice (wing or wake).
//!
//! Placement (Katz & Plotkin, Low-Speed Aerodynamics, Sec. 13.12): each ring's leading
//! segment lies on its panel's quarter chord, so the last ring extends a quarter panel
//! chord past the trailing edge, where the wake is attached; the collocation point is
//! the panel's three-quarter-chord, mid-span point (the ring centre). The alternative
//! (`LastRing::TrailingEdge`: last ring ending at the trailing edge) shifts the last
//! collocation point to 5/8 of its panel; the quarter-chord rule is the one whose 2D
//! limit satisfies the Kutta condition exactly (the lumped-vortex element), so it is
//! the default.
//!
//! Ring `(i, j)` has corners `P1 = R[i][j]`, `P2 = R[i][j+1]`, `P3 = R[i+1][j+1]`,
//! `P4 = R[i+1][j]`, circulating P1→P2→P3→P4: positive Γ on the leading segment
//! (along +y) gives lift for a wing flying towards −X, and the normal
//! `(P3 − P1) × (P2 − P4)` points up.

use super::biot_savart::Segments;
use super::params::LastRing;
use super::real::Real;
use super::vec3::Vec3;

/// The wing's lattice at one step (world frame).
#[derive(Clone, Debug)]
pub struct Lattice<T> {
    /// Corner rows (M + 1).
    pub rows: usize,
    /// Corner columns.
    pub cols: usize,
    /// Ring corners, row-major `rows x cols` (m).
    pub rings: Vec<Vec3<T>>,
    /// Collocation points, row-major `(rows−1) x (cols−1)` (m).
    pub colloc: Vec<Vec3<T>>,
    /// Unit normals at the collocation points (up for an unpitched wing).
    pub normal: Vec<Vec3<T>>,
    /// Unit chordwise direction of each panel (aft).
    pub chord_dir: Vec<Vec3<T>>,
}

default_without_bound!(Lattice { rows, cols, rings, colloc, normal, chord_dir });

impl<T: Real> Lattice<T> {
    /// Build from the world-frame surface nodes (row-major, `rows x cols`).
    pub fn build(&mut self, nodes: &[Vec3<T>], rows: usize, cols: usize, last: LastRing) {
        let at = |i: usize, j: usize| nodes[i * cols + j];
        let quarter = T::from_f64(0.25);
        self.rows = rows;
        self.cols = cols;
        self.rings.clear();
        for i in 0..rows {
            for j in 0..cols {
                let r = if i + 1 < rows {
                    at(i, j).lerp(at(i + 1, j), quarter)
                } else if last == LastRing::KatzPlotkin {
                    at(i, j) + (at(i, j) - at(i - 1, j)) * quarter
                } else {
                    at(i, j)
                };
                self.rings.push(r);
            }
        }
        self.colloc.clear();
        self.normal.clear();
        self.chord_dir.clear();
        let half = T::from_f64(0.5);
        let three_q = T::from_f64(0.75);
        for i in 0..rows - 1 {
            for j in 0..cols - 1 {
                let le = at(i, j).lerp(at(i, j + 1), half);
                let te = at(i + 1, j).lerp(at(i + 1, j + 1), half);
                // The ring centre: 3/4 of the panel, or 5/8 for a last ring ending at the TE.
                let f = if i + 2 == rows && last == LastRing::TrailingEdge { T::from_f64(0.625) } else { three_q };
                self.colloc.push(le.lerp(te, f));
                self.chord_dir.push((te - le).normalized());
                let r = |a: usize, b: usize| self.rings[a * cols + b];
                let n = (r(i + 1, j + 1) - r(i, j)).cross(r(i, j + 1) - r(i + 1, j));
                self.normal.push(n.normalized());
            }
        }
    }
    /// Number of panels.
    pub fn panels(&self) -> usize {
        (self.rows - 1) * (self.cols - 1)
    }
    /// Corner `(i, j)`.
    #[inline]
    pub fn ring(&self, i: usize, j: usize) -> Vec3<T> {
        self.rings[i * self.cols + j]
    }
    /// The four corners of ring `p` (row-major panel index) in circulation order.
    pub fn ring_corners(&self, p: usize) -> [Vec3<T>; 4] {
        let (i, j) = (p / (self.cols - 1), p % (self.cols - 1));
        [self.ring(i, j), self.ring(i, j + 1), self.ring(i + 1, j + 1), self.ring(i + 1, j)]
    }
}

/// Net strengths of the unique segments of a ring lattice.
///
/// Spanwise segment on corner row `r` from column `j` to `j+1`:
/// `Γ[r][j] − Γ[r−1][j]`; chordwise segment on column `j` from row `r` to `r+1`:
/// `Γ[r][j−1] − Γ[r][j]` (missing rings count as zero). With `mirror`, each segment is
/// followed by its image in y = 0.
#[allow(clippy::too_many_arguments)]
pub fn push_lattice_segments<T: Real>(
    corners: &[Vec3<T>],
    gamma: &[T],
    rows: usize,
    cols: usize,
    mirror: bool,
    spanwise: Option<&mut Segments<T>>,
    chordwise: Option<&mut Segments<T>>,
) {
    push_edges(corners, gamma, [rows, cols], mirror, spanwise, chordwise, None);
}

/// [`push_lattice_segments`] with each bound segment (every chordwise one, and every
/// spanwise one but the trailing row's, which is shed vorticity) split at its
/// midpoint into two halves of its circulation, and the midpoints pushed to `mids`
/// in the order of the segments (the bound spanwise row by row, then the chordwise):
/// the Kutta–Joukowski forces' evaluation points.
///
/// A midpoint is then an end of both halves of its own segment (and, on the symmetry
/// plane, of its image's), where every kernel's value is exactly zero; summed with no
/// core, as the Kutta–Joukowski forces sum it, so is every derivative (a core leaves
/// there terms of order 1/δ² in the point's and the end's motion, which cancel only to
/// their rounding). The whole segment would give there the rounding of `r1 × r2`
/// over the bound vortex's guard core: about 1e-5 `Γ/c`, zero in exact arithmetic,
/// its bits following the design's last bits. Anywhere else the two halves induce
/// what the segment does (Biot–Savart adds along a line), up to rounding and the
/// guard core's share, about `(δ/d)²` at a distance `d`: parts in 1e10 a tenth of a
/// chord away.
#[allow(clippy::too_many_arguments)]
pub fn push_split_lattice_segments<T: Real>(
    corners: &[Vec3<T>],
    gamma: &[T],
    rows: usize,
    cols: usize,
    mirror: bool,
    spanwise: &mut Segments<T>,
    chordwise: &mut Segments<T>,
    mids: &mut Vec<Vec3<T>>,
) {
    mids.clear();
    push_edges(corners, gamma, [rows, cols], mirror, Some(spanwise), Some(chordwise), Some(mids));
}

/// The edges of [`push_lattice_segments`], the bound ones split at their midpoints
/// if `mids` is given (the midpoints numbered after the nodes, spanwise first).
fn push_edges<T: Real>(
    corners: &[Vec3<T>],
    gamma: &[T],
    [rows, cols]: [usize; 2],
    mirror: bool,
    spanwise: Option<&mut Segments<T>>,
    chordwise: Option<&mut Segments<T>>,
    mut mids: Option<&mut Vec<Vec3<T>>>,
) {
    let (pr, pc) = (rows.saturating_sub(1), cols - 1);
    let g = |r: isize, j: isize| -> T {
        if r < 0 || j < 0 || r as usize >= pr || j as usize >= pc {
            T::from_f64(0.0)
        } else {
            gamma[r as usize * pc + j as usize]
        }
    };
    let at = |r: usize, j: usize| corners[r * cols + j];
    // Vertex numbers: the set's first new vertex plus the node's index, then the
    // midpoints' (the `k`-th bound edge's).
    let count = corners.len() + if mids.is_some() { pr * pc + pr * cols } else { 0 };
    let node = |first: u32, r: usize, j: usize| first + (r * cols + j) as u32;
    let mid = |first: u32, k: usize| first + (corners.len() + k) as u32;
    // The edge `a -> b` from vertex `ia` to `ib`; split at its midpoint, vertex `im`,
    // if it is bound and the midpoints are asked for.
    let mut push = |s: &mut Segments<T>, [a, b]: [Vec3<T>; 2], gamma: T, [ia, ib]: [u32; 2], im: Option<u32>| match (
        mids.as_deref_mut(),
        im,
    ) {
        (Some(mids), Some(im)) => {
            let m = (a + b) * T::from_f64(0.5);
            mids.push(m);
            s.push_lattice_edge(a, m, gamma, [ia, im], mirror);
            s.push_lattice_edge(m, b, gamma, [im, ib], mirror);
        }
        _ => s.push_lattice_edge(a, b, gamma, [ia, ib], mirror),
    };
    if let Some(s) = spanwise {
        let first = s.begin_lattice(count);
        for r in 0..rows {
            for j in 0..pc {
                let (ri, ji) = (r as isize, j as isize);
                let ends = [node(first, r, j), node(first, r, j + 1)];
                let im = (r < pr).then(|| mid(first, r * pc + j));
                push(s, [at(r, j), at(r, j + 1)], g(ri, ji) - g(ri - 1, ji), ends, im);
            }
        }
    }
    if let Some(s) = chordwise {
        let first = s.begin_lattice(count);
        for r in 0..pr {
            for j in 0..cols {
                let (ri, ji) = (r as isize, j as isize);
                let ends = [node(first, r, j), node(first, r + 1, j)];
                let im = mid(first, pr * pc + r * cols + j);
                push(s, [at(r, j), at(r + 1, j)], g(ri, ji - 1) - g(ri, ji), ends, Some(im));
            }
        }
    }
}

/// Mirror a half-wing node grid (root column first) into the full span: columns run
/// from the left tip through the root to the right tip, so y increases with column.
pub fn full_span<T: Real>(half: &[Vec3<T>], rows: usize, half_cols: usize, out: &mut Vec<Vec3<T>>) {
    out.clear();
    for i in 0..rows {
        let row = &half[i * half_cols..(i + 1) * half_cols];
        out.extend(row[1..].iter().rev().map(|p| p.mirror_y()));
        out.extend_from_slice(row);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::biot_savart::{Points, Velocities, add_induced};

    /// The unique-segment lattice induces the same velocity as the sum of its rings
    /// (each ring as four segments): the net-strength bookkeeping is exact.
    #[test]
    fn unique_segments_equal_sum_of_rings() {
        let (rows, cols) = (4, 5);
        let mut corners = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                let (x, y) = (i as f64 * 0.3, j as f64 * 0.4);
                corners.push(Vec3::new(x, y, 0.05 * (x * y).sin()));
            }
        }
        let gamma: Vec<f64> = (0..(rows - 1) * (cols - 1)).map(|k| 1.0 + 0.1 * k as f64).collect();
        let mut a = Segments::new();
        let mut b = Segments::new();
        push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut a), None);
        let mut c = Segments::new();
        push_lattice_segments(&corners, &gamma, rows, cols, true, None, Some(&mut c));
        let lat = Lattice { rings: corners.clone(), rows, cols, ..Default::default() };
        for p in 0..(rows - 1) * (cols - 1) {
            let q = lat.ring_corners(p);
            for k in 0..4 {
                b.push_mirrored(q[k], q[(k + 1) % 4], gamma[p], true);
            }
        }
        let mut pts = Points::default();
        pts.push(Vec3::new(0.45, 0.7, 0.3));
        pts.push(Vec3::new(-0.2, 1.1, -0.1));
        let (mut va, mut vb) = (Velocities::default(), Velocities::default());
        va.zeroed(2);
        vb.zeroed(2);
        add_induced(&a, &pts, 0.0, &mut va);
        add_induced(&c, &pts, 0.0, &mut va);
        add_induced(&b, &pts, 0.0, &mut vb);
        for k in 0..2 {
            assert!((va.get(k) - vb.get(k)).norm() < 1e-13, "{:?} vs {:?}", va.get(k), vb.get(k));
        }
    }

    /// The split lattice ([`push_split_lattice_segments`]) at each bound segment's
    /// midpoint induces what the whole segments do without that one (and without its
    /// image, which lies on the same line at the root): against the pairs summed one
    /// by one, with and without images, on a cambered lattice whose root column is
    /// on y = 0; and elsewhere what the whole segments do. With no core, different
    /// orders of the same sums: 1e-13 of the largest velocity. With the bound
    /// vortices' guard core (δ = 1e-6 chord), 1e-9: the core term `δ²|r0|²` moves a
    /// velocity at distance `d` from a segment by about `(δ/d)²` of it, and is not
    /// additive along a line, so the halves' share differs from the whole's (here
    /// 1.2e-10 at the point 0.05 from the lattice).
    #[test]
    fn split_segments_leave_out_each_midpoints_own_segment() {
        use crate::core::biot_savart::{add_induced_sets, segment_velocity};
        let (rows, cols) = (4, 5);
        let mut corners = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                let (x, y) = (i as f64 * 0.3 + 0.01 * j as f64, j as f64 * 0.4);
                corners.push(Vec3::new(x, y, 0.05 * (x * y).sin() + 0.02 * x * x));
            }
        }
        let gamma: Vec<f64> = (0..(rows - 1) * (cols - 1)).map(|k| 1.0 + 0.1 * k as f64).collect();
        for (mirror, guard2, tol) in
            [(false, 0.0, 1e-13), (true, 0.0, 1e-13), (false, 1e-12, 1e-9), (true, 1e-12, 1e-9)]
        {
            let (mut span, mut chord, mut mids) = (Segments::new(), Segments::new(), Vec::new());
            push_split_lattice_segments(&corners, &gamma, rows, cols, mirror, &mut span, &mut chord, &mut mids);
            let (mut wspan, mut wchord) = (Segments::new(), Segments::new());
            push_lattice_segments(&corners, &gamma, rows, cols, mirror, Some(&mut wspan), Some(&mut wchord));
            // The bound segments, in the midpoints' order: index in its set, and
            // whether its image is on its line.
            let per = if mirror { 2 } else { 1 };
            let bound_span = (0..(rows - 1) * (cols - 1)).map(|k| (0, per * k, false));
            let bound_chord = (0..(rows - 1) * cols).map(|k| (1, per * k, mirror && k % cols == 0));
            let own: Vec<_> = bound_span.chain(bound_chord).collect();
            assert_eq!(mids.len(), own.len());
            let mut pts = Points::default();
            pts.assign(&mids);
            pts.push(Vec3::new(0.45, 0.7, 0.3));
            pts.push(Vec3::new(0.3, 0.2, -0.05));
            let mut v = Velocities::default();
            v.zeroed(pts.len());
            add_induced_sets(&[&span, &chord], &pts, guard2, &mut v);
            let whole = [&wspan, &wchord];
            let (mut largest, mut worst): (f64, f64) = (0.0, 0.0);
            for i in 0..pts.len() {
                let p = Vec3::new(pts.x[i], pts.y[i], pts.z[i]);
                let mut u = Vec3::zero();
                for (set, segs) in whole.iter().enumerate() {
                    for j in 0..segs.len() {
                        let left_out =
                            own.get(i).is_some_and(|&(s, k, image)| s == set && (j == k || (image && j == k + 1)));
                        if !left_out {
                            u += segment_velocity(p, segs.a(j), segs.b(j), segs.gamma(j), guard2);
                        }
                    }
                }
                largest = largest.max(u.norm());
                worst = worst.max((v.get(i) - u).norm());
            }
            assert!(
                largest > 0.1 && worst < tol * largest,
                "mirror {mirror}, core {guard2}: off by {worst:e} of {largest:e}"
            );
        }
    }
}
