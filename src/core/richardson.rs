//! Richardson extrapolation of a quantity computed at several resolutions: the model
//! f(h) = F + C·h^p, with h the grid spacing relative to the coarsest (1 / the
//! refinement factor). Three resolutions give the observed order p and F; two give F
//! with p = 1 assumed. The error estimate of the finest result is |f_finest − F|.

/// What extrapolation gives for one quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extrapolation {
    /// The extrapolated value F (h → 0).
    pub value: f64,
    /// The order p: observed from three resolutions, or assumed (1) from two.
    pub order: f64,
    /// Whether `order` was assumed rather than observed.
    pub assumed: bool,
    /// |finest − F|: the estimated error of the finest result.
    pub error: f64,
}

/// Why a quantity cannot be extrapolated.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum NotExtrapolated {
    /// Fewer than two resolutions, a value that is not finite, or spacings not
    /// decreasing.
    #[error("needs two or more finite values at decreasing spacings")]
    Input,
    /// The differences change sign: the values oscillate as the grid is refined, so
    /// they are not in the range where f = F + C·h^p holds.
    #[error("the values oscillate with refinement (not in the asymptotic range)")]
    Oscillating,
    /// The observed order is outside 0.25 … 6: the values are not in the asymptotic
    /// range (or the differences are round-off).
    #[error("the observed order of convergence is outside 0.25 to 6 (not in the asymptotic range)")]
    Order,
}

/// Lowest and highest order believed.
const ORDERS: (f64, f64) = (0.25, 6.0);

/// Extrapolate `f` computed at spacings `h` (coarsest first, decreasing); with more
/// than three, the finest three are used.
pub fn extrapolate(h: &[f64], f: &[f64]) -> Result<Extrapolation, NotExtrapolated> {
    let n = h.len().min(f.len());
    if n < 2
        || h[..n].iter().chain(&f[..n]).any(|x| !x.is_finite())
        || h[..n].windows(2).any(|w| w[1] >= w[0] || w[1] <= 0.0)
    {
        return Err(NotExtrapolated::Input);
    }
    let finest = f[n - 1];
    if n == 2 {
        let (h1, h2) = (h[0], h[1]);
        let c = (f[0] - f[1]) / (h1 - h2);
        let value = f[1] - c * h2;
        return Ok(Extrapolation { value, order: 1.0, assumed: true, error: (finest - value).abs() });
    }
    let (h1, h2, h3) = (h[n - 3], h[n - 2], h[n - 1]);
    let (f1, f2, f3) = (f[n - 3], f[n - 2], f[n - 1]);
    if f2 == f3 && f1 == f2 {
        return Ok(Extrapolation { value: f3, order: f64::NAN, assumed: false, error: 0.0 });
    }
    let q = (f1 - f2) / (f2 - f3);
    if !(q.is_finite() && q > 0.0) {
        return Err(NotExtrapolated::Oscillating);
    }
    // (h1^p − h2^p) / (h2^p − h3^p) grows with p from ln(h1/h2)/ln(h2/h3) at p → 0;
    // bisect for the p where it equals q.
    let ratio = |p: f64| (h1.powf(p) - h2.powf(p)) / (h2.powf(p) - h3.powf(p));
    let (mut lo, mut hi) = ORDERS;
    if !(ratio(lo) <= q && q <= ratio(hi)) {
        return Err(NotExtrapolated::Order);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = 0.5 * (lo + hi);
    let c = (f2 - f3) / (h2.powf(p) - h3.powf(p));
    let value = f3 - c * h3.powf(p);
    Ok(Extrapolation { value, order: p, assumed: false, error: (finest - value).abs() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f = 2 + 3 h² at h = 1, 2/3, 1/2 (refinements 1, 1.5, 2): order 2 and F = 2.
    #[test]
    fn a_second_order_sequence_gives_its_limit_and_order() {
        let h = [1.0, 2.0 / 3.0, 0.5];
        let f: Vec<f64> = h.iter().map(|h| 2.0 + 3.0 * h * h).collect();
        let e = extrapolate(&h, &f).expect("extrapolates");
        assert!((e.order - 2.0).abs() < 1e-9, "{e:?}");
        assert!((e.value - 2.0).abs() < 1e-12, "{e:?}");
        assert!((e.error - 0.75).abs() < 1e-12, "3 · 0.5² from the finest: {e:?}");
        assert!(!e.assumed);
    }

    #[test]
    fn two_resolutions_assume_first_order() {
        let e = extrapolate(&[1.0, 0.5], &[3.0, 2.5]).expect("extrapolates");
        assert_eq!((e.value, e.order, e.assumed), (2.0, 1.0, true));
        assert_eq!(e.error, 0.5);
    }

    #[test]
    fn oscillating_or_out_of_range_sequences_are_refused() {
        let h = [1.0, 2.0 / 3.0, 0.5];
        assert_eq!(extrapolate(&h, &[1.0, 2.0, 1.5]), Err(NotExtrapolated::Oscillating));
        // Differences that grow: an "order" below zero.
        assert_eq!(extrapolate(&h, &[1.0, 1.1, 1.5]), Err(NotExtrapolated::Order));
        assert_eq!(extrapolate(&[1.0], &[1.0]), Err(NotExtrapolated::Input));
        assert_eq!(extrapolate(&[0.5, 1.0], &[1.0, 2.0]), Err(NotExtrapolated::Input));
    }
}
