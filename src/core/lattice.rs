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
/// `Γ[r][j−1] − Γ[r][j]` (missing rings count as zero). `skip_last_row` leaves out
/// the last spanwise row (used by Kutta–Joukowski, where the trailing row is wake).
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
    let (pr, pc) = (rows.saturating_sub(1), cols - 1);
    let g = |r: isize, j: isize| -> T {
        if r < 0 || j < 0 || r as usize >= pr || j as usize >= pc {
            T::from_f64(0.0)
        } else {
            gamma[r as usize * pc + j as usize]
        }
    };
    let at = |r: usize, j: usize| corners[r * cols + j];
    // Vertex numbers: the set's first new vertex plus the node's index.
    let id = |first: u32, r: usize, j: usize| first + (r * cols + j) as u32;
    if let Some(s) = spanwise {
        let first = s.begin_lattice(corners.len());
        for r in 0..rows {
            for j in 0..pc {
                let (ri, ji) = (r as isize, j as isize);
                let ends = [id(first, r, j), id(first, r, j + 1)];
                s.push_lattice_edge(at(r, j), at(r, j + 1), g(ri, ji) - g(ri - 1, ji), ends, mirror);
            }
        }
    }
    if let Some(s) = chordwise {
        let first = s.begin_lattice(corners.len());
        for r in 0..pr {
            for j in 0..cols {
                let (ri, ji) = (r as isize, j as isize);
                let ends = [id(first, r, j), id(first, r + 1, j)];
                s.push_lattice_edge(at(r, j), at(r + 1, j), g(ri, ji - 1) - g(ri, ji), ends, mirror);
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
}
