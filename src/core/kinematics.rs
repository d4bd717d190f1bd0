//! Rigid motion: body frame to inertial frame (Eq 1, `X = Q x + Δ`).
//!
//! Inertial X points downstream (the wing flies towards −X), Z up, +Y the modelled
//! semispan; the fluid is at rest. At time t the body point x maps to
//!
//! ```text
//! X = R(t) x + Δ(t),   Δ = (−U t, 0, h(t)),   φ(t) = A_φ sin(ωt + ψ_φ),   h(t) = A_h sin(ωt + ψ_h)
//! R = R_y(θ) R_x(φ)   (FlapAxis::PitchedChord, the default)   or   R_x(φ) R_y(θ)   (InertialX)
//! ```
//!
//! with θ the constant nose-up root pitch (`R_y(θ)` takes (x, 0, 0) to
//! (x cos θ, 0, −x sin θ)) and φ > 0 raising the tip. The paper never states the
//! flapping axis outright. Its own statements fix it: the body frame is attached to
//! the wing root with x along the root chord (x_o is "measured aft from the leading
//! edge" and the twist formulas of Eqs 29–30 rotate it from the body x axis, so the
//! pitch is not inside x_o); the body-to-inertial transform is "defined by a set of
//! Euler angles (in this case, only the flapping angle)", so flapping is a rotation
//! about the body x axis; and the root "is given a constant angle of attack (pitch)",
//! the fixed orientation of that body frame in flight. That is flapping about the
//! pitched root chord: the stroke plane tilts with the pitch, the tip moving forward
//! on the downstroke. The other reading (pitch inside x_o, flapping about the inertial
//! X axis) is `InertialX`; docs/paper-results.md ("What each reading changes") gives
//! the effect of the choice on every paper case. Both move root points off the
//! symmetry plane (the pitched trailing edge or the cambered section rotates about the
//! hinge), which leaves the root segments unpaired with their images: a close vortex
//! pair forms and the root wake goes chaotic (docs/method.md, "The root on the
//! symmetry plane"). So the root column is pinned to Y = 0 after the rotation
//! ([`nodes_to_world`]), keeping it on the plane a body would occupy; the projection
//! is linear, so it is differentiable like the rest.

use super::params::{FlapAxis, Motion};
use super::real::Real;
use super::vec3::Vec3;

/// The rigid transform at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Row-major rotation `world_from_body`.
    pub rotation: [[f64; 3]; 3],
    /// Position of the body origin (root leading edge) in the world (m).
    pub origin_m: [f64; 3],
    /// Flapping angle φ (rad).
    pub flap_rad: f64,
}

impl Pose {
    /// The pose of `motion` at time `t_s`.
    pub fn at(motion: &Motion, t_s: f64) -> Self {
        let wt = motion.omega_rad_s * t_s;
        let phi = motion.flap_amplitude_rad * (wt + motion.flap_phase_rad).sin();
        let h = motion.plunge_amplitude_m * (wt + motion.plunge_phase_rad).sin();
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = motion.root_pitch_rad.sin_cos();
        let rx = [[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]];
        let ry = [[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]];
        let rotation = match motion.flap_axis {
            FlapAxis::InertialX => matmul(rx, ry),
            FlapAxis::PitchedChord => matmul(ry, rx),
        };
        Self { rotation, origin_m: [-motion.speed_m_s * t_s, 0.0, h], flap_rad: phi }
    }

    /// `world_from_body` applied to a point.
    #[inline]
    pub fn apply<T: Real>(&self, p: Vec3<T>) -> Vec3<T> {
        let r = &self.rotation;
        let row = |k: usize| {
            T::from_f64(r[k][0]) * p.x
                + T::from_f64(r[k][1]) * p.y
                + T::from_f64(r[k][2]) * p.z
                + T::from_f64(self.origin_m[k])
        };
        Vec3::new(row(0), row(1), row(2))
    }
}

fn matmul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Transform body-frame nodes (row-major, `cols` per row) to the world, pinning the
/// root column (j = 0) to the symmetry plane.
pub fn nodes_to_world<T: Real>(pose: &Pose, body: &[Vec3<T>], cols: usize, out: &mut Vec<Vec3<T>>) {
    out.clear();
    out.extend(body.iter().map(|&p| pose.apply(p)));
    for row in out.chunks_mut(cols) {
        row[0].y = T::from_f64(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(axis: FlapAxis) -> Motion {
        Motion {
            speed_m_s: 1.0,
            density_kg_m3: 1.0,
            omega_rad_s: 1.5,
            root_pitch_rad: 5f64.to_radians(),
            flap_amplitude_rad: 45f64.to_radians(),
            flap_phase_rad: 0.0,
            flap_axis: axis,
            plunge_amplitude_m: 0.0,
            plunge_phase_rad: 0.0,
        }
    }

    /// At φ = 0 both axes give the pitched wing: the trailing edge at (c cos θ − Ut,
    /// 0, −c sin θ). A quarter period later the tip leading edge is raised by
    /// (b/2) sin 45° about the inertial X axis; about the pitched chord the stroke
    /// plane tilts with the pitch: the raised tip also moves aft by (b/2) sin 45° sin θ.
    #[test]
    fn pitch_and_flap_signs() {
        let th = 5f64.to_radians();
        let s45 = 45f64.to_radians().sin();
        for axis in [FlapAxis::InertialX, FlapAxis::PitchedChord] {
            let m = motion(axis);
            let p = Pose::at(&m, 0.0).apply(Vec3::new(1.0, 0.0, 0.0));
            assert!((p.x - th.cos()).abs() < 1e-15 && (p.z + th.sin()).abs() < 1e-15);
            let t = 0.25 * 2.0 * std::f64::consts::PI / m.omega_rad_s;
            let tip = Pose::at(&m, t).apply(Vec3::new(0.0, 3.0, 0.0));
            let (z, x) = match axis {
                FlapAxis::InertialX => (3.0 * s45, 0.0),
                FlapAxis::PitchedChord => (3.0 * s45 * th.cos(), 3.0 * s45 * th.sin()),
            };
            assert!((tip.z - z).abs() < 1e-12 && (tip.x + t - x).abs() < 1e-12, "{axis:?}: {tip:?}");
        }
    }
}
