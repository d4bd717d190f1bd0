//! Morphing: the body-frame shape `x_i = x_o + morphing` at one step (Eqs 29–31).
//!
//! With `s = 2 y_o / b`, twist shapes `T1(s)`, `T2(s)` and bend shapes `B1(s)`,
//! `B2(s)` (polynomials from the case; defaults `T1 = s`, `T2 = B2 = P2(s) = 12 s⁴ −
//! 28 s³ + 15 s²`, `B1 = s²`: the tip moves by δ1, as `B2`'s tip moves by δ2; the
//! printed `δ1 (y_o/b)²` would be `s²/4`, see docs/method.md, "The choices the paper leaves open", for the evidence):
//!
//! ```text
//! x = x_le + x_o [cos(θ1 T1) + cos(θ2 T2) − 1]
//! z = z_o − x_o sin(θ1 T1) − x_o sin(θ2 T2) + δ1 B1 + δ2 B2
//! y = y_o − f (y_o / b)²
//! ```
//!
//! The two twists add displacements (they are not one rotation) and the camber is not
//! rotated, which is the paper's formula. Positive twist is nose up (trailing edge
//! down), positive bending is +z. Foreshortening `f` keeps the straight distance from
//! the root leading edge to the tip leading edge: with the tip's bending deflection
//! `w = δ1 B1(1) + δ2 B2(1)`, `(b/2 − f/4)² + w² = (b/2)²`, so
//! `f = 4 (b/2 − sqrt((b/2)² − w²))` (smooth in `w` for `|w| < b/2`; the case
//! validation keeps the bend amplitudes below that). The arc-length reading would
//! need an integral per step for a change of well under 1 % of the tip position at
//! the paper's bounds; the straight distance is the simpler, exact-to-differentiate one.

use super::geometry::BodyMesh;
use super::params::Morphing;
use super::real::Real;
use super::vec3::Vec3;

/// Generalised coordinates `[θ1, θ2, δ1, δ2]` (rad, rad, m, m) at phase `t/T`.
pub fn coordinates<T: Real>(morphing: &Morphing<T>, t_over_t: f64) -> [T; 4] {
    morphing.modes().map(|m| m.schedule.value(t_over_t))
}

/// The morphed body-frame nodes for coordinates `q = [θ1, θ2, δ1, δ2]`, written into
/// `out` (resized to the mesh's node count).
pub fn morph_into<T: Real>(mesh: &BodyMesh, morphing: &Morphing<T>, q: [T; 4], out: &mut Vec<Vec3<T>>) {
    let [th1, th2, d1, d2] = q;
    let one = T::from_f64(1.0);
    let half_span = T::from_f64(0.5 * mesh.span_m);
    let w_tip = d1 * T::from_f64(morphing.bend1.shape.eval(1.0)) + d2 * T::from_f64(morphing.bend2.shape.eval(1.0));
    let f = T::from_f64(4.0) * (half_span - (half_span * half_span - w_tip * w_tip).sqrt());
    out.clear();
    for node in &mesh.nodes {
        let s = node.s;
        let a1 = th1 * T::from_f64(morphing.twist1.shape.eval(s));
        let a2 = th2 * T::from_f64(morphing.twist2.shape.eval(s));
        let bend = d1 * T::from_f64(morphing.bend1.shape.eval(s)) + d2 * T::from_f64(morphing.bend2.shape.eval(s));
        let xo = T::from_f64(node.x_local_m);
        let yb = node.y_m / mesh.span_m;
        out.push(Vec3::new(
            T::from_f64(node.x_le_m) + xo * (a1.cos() + a2.cos() - one),
            T::from_f64(node.y_m) - f * T::from_f64(yb * yb),
            T::from_f64(node.z_m) - xo * a1.sin() - xo * a2.sin() + bend,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::params::{Camber, MeshParams, ModeShape, MorphMode, Spacing, Wing};
    use crate::core::schedule::Schedule;

    fn mesh() -> BodyMesh {
        let wing = Wing { span_m: 6.0, root_chord_m: 1.0, taper_ratio: 1.0, sweep_rad: 0.0, camber: Camber::Flat };
        let m = MeshParams {
            chordwise: 4,
            spanwise: 8,
            chordwise_spacing: Spacing::Uniform,
            spanwise_spacing: Spacing::Uniform,
            last_ring: crate::core::params::LastRing::KatzPlotkin,
        };
        BodyMesh::new(&wing, &m)
    }

    fn morphing() -> Morphing<f64> {
        let p2 = vec![0.0, 0.0, 15.0, -28.0, 12.0];
        let mode = |c: Vec<f64>| MorphMode { shape: ModeShape { coefficients: c }, schedule: Schedule::None };
        Morphing {
            twist1: mode(vec![0.0, 1.0]),
            twist2: mode(p2.clone()),
            bend1: mode(vec![0.0, 0.0, 1.0]),
            bend2: mode(p2),
        }
    }

    /// P2 as in docs/method.md, "Morphing modes and P2": P2(1) = −1, P2(1/2) = +1, P2(0) = 0.
    #[test]
    fn p2_values() {
        let p2 = ModeShape { coefficients: vec![0.0, 0.0, 15.0, -28.0, 12.0] };
        assert!((p2.eval(1.0) + 1.0).abs() < 1e-14);
        assert!((p2.eval(0.5) - 1.0).abs() < 1e-14);
        assert_eq!(p2.eval(0.0), 0.0);
    }

    /// Tip twist of 10° nose up moves the tip trailing edge down by c sin 10° and
    /// forward by c (1 − cos 10°); the root does not move.
    #[test]
    fn twist_moves_tip_trailing_edge_down() {
        let (mesh, mph) = (mesh(), morphing());
        let mut out = Vec::new();
        let th = 10f64.to_radians();
        morph_into(&mesh, &mph, [th, 0.0, 0.0, 0.0], &mut out);
        let tip_te = out[4 * 9 + 8];
        assert!((tip_te.z + th.sin()).abs() < 1e-14, "{tip_te:?}");
        assert!((tip_te.x - th.cos()).abs() < 1e-14);
        let root_te = out[4 * 9];
        assert!((root_te.z).abs() < 1e-14 && (root_te.x - 1.0).abs() < 1e-14);
    }

    /// Bending keeps the root-to-tip straight distance of the leading edge (the
    /// foreshortening definition) and lifts the tip by δ1 B1(1) = δ1.
    #[test]
    fn bending_keeps_leading_edge_length() {
        let (mesh, mph) = (mesh(), morphing());
        let mut out = Vec::new();
        morph_into(&mesh, &mph, [0.0, 0.0, 0.7, 0.0], &mut out);
        let tip = out[8];
        assert!((tip.z - 0.7).abs() < 1e-14, "{tip:?}");
        assert!(((tip.y * tip.y + tip.z * tip.z).sqrt() - 3.0).abs() < 1e-13, "{tip:?}");
    }

    /// Mode shapes are data: the printed reading of B1 (`δ1 (y_o/b)²`, shape s²/4) is
    /// one coefficient away, and moves the tip a quarter as far for the same δ1.
    #[test]
    fn printed_b1_moves_the_tip_by_a_quarter_delta1() {
        let (mesh, mut mph) = (mesh(), morphing());
        mph.bend1.shape = ModeShape { coefficients: vec![0.0, 0.0, 0.25] };
        let mut out = Vec::new();
        morph_into(&mesh, &mph, [0.0, 0.0, 0.7, 0.0], &mut out);
        assert!((out[8].z - 0.175).abs() < 1e-14, "{:?}", out[8]);
        assert!(((out[8].y * out[8].y + out[8].z * out[8].z).sqrt() - 3.0).abs() < 1e-13);
    }
}
