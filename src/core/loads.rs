//! Loads at one step: the paper's panel forces (Eqs 7–8), power (Eq 9), the
//! Kutta–Joukowski cross-check, the KS deflection function (Eq 34), and the cycle
//! averages (Eq 13).
//!
//! Per panel `(m, n)` with span `b` and chord `c` from the body-frame mesh, velocity
//! `V` (flight + flapping + morphing, backward difference of the collocation point),
//! relative wind `W = −V`, `e_D = W/|W|`, `e_L` the part of the normal `s`
//! perpendicular to `W`, `α = atan2(W·s, W·ĉ)`, `ΔΓ = Γ_mn − Γ_{m−1,n}`,
//! `Γ̄ = (Γ_mn + Γ_{m−1,n})/2` (the `m−1` terms vanish at the leading edge) and `w`
//! the induced velocity of the streamwise segments along `e_L` (Eq 5):
//!
//! ```text
//! L = ρ b [ |V| ΔΓ + c dΓ̄/dt ] cos α
//! D = ρ b [ −w ΔΓ + c dΓ̄/dt sin α ]          (Katz & Plotkin 13.150–153)
//! F = L e_L + D e_D
//! ```
//!
//! Power, with `V_f` the flapping + morphing velocity (the forward flight removed,
//! the Froude definition; keeping it would count the thrust power too):
//! `PowerModel::Force` is `P = −Σ F·V_f`; `PowerModel::Pressure` is Eq 9 as printed,
//! `P = −Σ b c p (V_f·s)` with `p = ρ [ |V| ΔΓ / c + dΓ̄/dt ]` (so `L = p b c cos α`).
//! Eq 9 charges the full normal force with no leading-edge suction while the drag
//! term of Eq 8 assumes suction; at k = 0.75 the two differ by a factor of about two
//! (docs/method.md, "The choices the paper leaves open"). Both are computed every step; the case chooses which is `C_P`.

use super::real::Real;
use super::vec3::Vec3;

/// Cycle-resolved loads of one step, both halves of the wing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLoads<T> {
    /// Step index i.
    pub step: usize,
    /// Time t_i (s).
    pub t_s: f64,
    /// Flapping angle φ(t_i) (rad).
    pub flap_rad: f64,
    /// Lift coefficient F_Z / (qS).
    pub cl: T,
    /// Thrust coefficient −F_X / (qS).
    pub ct: T,
    /// Power coefficient P / (qSU) of the chosen power model.
    pub cp: T,
    /// Force-based power coefficient −Σ F·V_f / (qSU).
    pub cp_force: T,
    /// Eq 9 pressure-based power coefficient.
    pub cp_pressure: T,
    /// KS aggregate of the upward deflection minus its limit (m), Eq 34.
    pub ks_m: T,
}

/// Inputs of the paper's force model for one panel.
#[derive(Clone, Copy, Debug)]
pub struct PanelInputs<T> {
    /// Panel velocity V (m/s).
    pub velocity: Vec3<T>,
    /// Flapping + morphing part of V (m/s).
    pub velocity_flap: Vec3<T>,
    /// Unit normal s.
    pub normal: Vec3<T>,
    /// Unit chordwise direction ĉ.
    pub chord_dir: Vec3<T>,
    /// Panel span b and chord c from the body-frame mesh (m).
    pub span_m: T,
    /// Panel chord (m).
    pub chord_m: T,
    /// Induced velocity of the streamwise segments (m/s), Eq 5, as a vector.
    pub induced_streamwise: Vec3<T>,
    /// ΔΓ (m²/s).
    pub d_gamma: T,
    /// dΓ̄/dt (m²/s²).
    pub d_gamma_bar_dt: T,
}

/// Force (N) and the two powers (W) of one panel (Eqs 7–9).
pub fn paper_panel<T: Real>(p: &PanelInputs<T>, rho: T) -> (Vec3<T>, T, T) {
    let speed = p.velocity.norm();
    let e_d = -p.velocity * (T::from_f64(1.0) / speed);
    let e_l = (p.normal - e_d * p.normal.dot(e_d)).normalized();
    let alpha = e_d.dot(p.normal).atan2(e_d.dot(p.chord_dir));
    let w = p.induced_streamwise.dot(e_l);
    let unsteady = p.chord_m * p.d_gamma_bar_dt;
    let lift = rho * p.span_m * (speed * p.d_gamma + unsteady) * alpha.cos();
    let drag = rho * p.span_m * (-w * p.d_gamma + unsteady * alpha.sin());
    let force = e_l * lift + e_d * drag;
    let pressure = rho * (speed * p.d_gamma / p.chord_m + p.d_gamma_bar_dt);
    let p_force = -force.dot(p.velocity_flap);
    let p_pressure = -(p.span_m * p.chord_m * pressure) * p.velocity_flap.dot(p.normal);
    (force, p_force, p_pressure)
}

/// Eq 34: `KS = (1/ρ) ln Σ exp(ρ (z − z_o − w_max))` over the nodes, evaluated with
/// the largest term factored out (a constant shift, so derivatives are unchanged).
pub fn ks<T: Real>(deflection_minus_limit_m: impl Iterator<Item = T> + Clone, rho_per_m: f64) -> T {
    let top = deflection_minus_limit_m.clone().map(|d| d.value()).fold(f64::NEG_INFINITY, f64::max);
    let rho = T::from_f64(rho_per_m);
    let top_t = T::from_f64(top);
    let sum = deflection_minus_limit_m.fold(T::from_f64(0.0), |acc, d| acc + (rho * (d - top_t)).exp());
    top_t + sum.ln() / rho
}

/// Eq 13 weights over steps `from..=to`: trapezoidal, `1/(to − from)` inside and half
/// at both ends (the paper: 1/40, halved at steps 10 and 50).
pub fn average_weight(step: usize, from: usize, to: usize) -> f64 {
    if step < from || step > to || to == from {
        return 0.0;
    }
    let w = 1.0 / (to - from) as f64;
    if step == from || step == to { 0.5 * w } else { w }
}

/// Cycle means of a history (Eq 13).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Means<T> {
    /// Mean lift coefficient.
    pub cl: T,
    /// Mean thrust coefficient.
    pub ct: T,
    /// Mean power coefficient (chosen model).
    pub cp: T,
    /// Mean force-based power coefficient.
    pub cp_force: T,
    /// Mean Eq 9 power coefficient.
    pub cp_pressure: T,
    /// Propulsive efficiency η = mean C_T / mean C_P (Eq 10).
    pub efficiency: T,
}

impl<T: Real> Means<T> {
    /// Average `history` over steps `from..=to`.
    pub fn of(history: &[StepLoads<T>], from: usize, to: usize) -> Self {
        let z = T::from_f64(0.0);
        let mut m = Means { cl: z, ct: z, cp: z, cp_force: z, cp_pressure: z, efficiency: z };
        for s in history {
            let w = T::from_f64(average_weight(s.step, from, to));
            m.cl += w * s.cl;
            m.ct += w * s.ct;
            m.cp += w * s.cp;
            m.cp_force += w * s.cp_force;
            m.cp_pressure += w * s.cp_pressure;
        }
        m.efficiency = m.ct / m.cp;
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weights of the paper's window sum to one, with 1/80 at steps 10 and 50.
    #[test]
    fn paper_weights() {
        let total: f64 = (0..=60).map(|i| average_weight(i, 10, 50)).sum();
        assert!((total - 1.0).abs() < 1e-14);
        assert_eq!(average_weight(10, 10, 50), 1.0 / 80.0);
        assert_eq!(average_weight(30, 10, 50), 1.0 / 40.0);
        assert_eq!(average_weight(9, 10, 50), 0.0);
    }

    /// KS bounds the maximum from above by at most ln(n)/ρ (Eq 34's property).
    #[test]
    fn ks_bounds_max() {
        let d = [-0.5, -0.1, -0.12, -0.3];
        let k: f64 = ks(d.iter().copied(), 150.0);
        assert!(k >= -0.1 && k <= -0.1 + (4f64).ln() / 150.0, "{k}");
    }

    /// A flat panel in a steady stream at α: the lift of Eq 7 is ρ U ΔΓ b cos α along
    /// e_L, and with no induced velocity and no unsteadiness there is no drag.
    #[test]
    fn steady_panel_is_kutta_joukowski() {
        let a = 0.1f64;
        let p = PanelInputs {
            velocity: Vec3::new(-2.0, 0.0, 0.0),
            velocity_flap: Vec3::zero(),
            normal: Vec3::new(a.sin(), 0.0, a.cos()),
            chord_dir: Vec3::new(a.cos(), 0.0, -a.sin()),
            span_m: 0.5,
            chord_m: 0.2,
            induced_streamwise: Vec3::zero(),
            d_gamma: 0.3,
            d_gamma_bar_dt: 0.0,
        };
        let (f, pf, pp) = paper_panel(&p, 1.2);
        let lift = 1.2 * 0.5 * 2.0 * 0.3 * a.cos();
        assert!((f.z - lift).abs() < 1e-14 && f.x.abs() < 1e-14, "{f:?}");
        assert_eq!((pf, pp), (0.0, 0.0));
    }
}
