//! Dense LU factorisation of the influence matrix (Eq 4) for each scalar the time
//! march runs over: faer's partial-pivoting LU for `f64` (faster than nalgebra's at
//! these sizes, docs/design.md "Dependencies"), a generic one for dual numbers, and for
//! the direct method's tangent the value system's factors reused (Eq 21).

use crate::core::real::Real;

/// How the solver factors a matrix of this scalar.
pub trait Factor: Real {
    /// Dense LU factorisation of a square matrix of this scalar.
    type Lu: DenseLu<Self> + Send;
    /// Whether this scalar is the direct method's tangent: the solver then solves the
    /// value system once and the tangents through the same factors (Eq 21) instead of
    /// factoring a matrix of this scalar.
    const DIRECT: bool = false;
    /// Whether this scalar records its operations on the calling thread (reverse
    /// mode's tape): the solver then keeps every operation on a step's own thread
    /// (only the factoring of `C1`'s values, which records nothing, may move).
    const RECORDS: bool = false;
    /// For a [`Factor::DIRECT`] scalar, Eq 21's circulation into `out`: `gamma` holds
    /// the values of `C1 Γ = b` (solved with `lu`, the factors of `C1`'s values) and `r`
    /// the right-hand side whose derivatives are `db − dC1 Γ`. By default each
    /// direction of [`Real::tangent`] is solved through the same factors.
    fn direct_circulation(lu: FaerLu, gamma: &[f64], r: &[Self], out: &mut [Self]) {
        let n = gamma.len();
        let dirs = Self::directions();
        // Column k of the tangent right-hand sides, column-major n x directions.
        let mut d = vec![0.0; n * dirs];
        for (m, r) in r.iter().enumerate() {
            for k in 0..dirs {
                d[m + k * n] = r.tangent(k);
            }
        }
        for column in d.chunks_mut(n) {
            lu.solve_in_place(column);
        }
        let mut dm = vec![0.0; dirs];
        for m in 0..n {
            for k in 0..dirs {
                dm[k] = d[m + k * n];
            }
            out[m] = Self::from_parts(gamma[m], &dm);
        }
    }
    /// Factor a column-major `n x n` matrix; `None` if it is singular.
    fn factor(a: &[Self], n: usize) -> Option<Self::Lu>;
}

/// A factorised square matrix that solves `A x = b` and `A^T x = b` in place.
pub trait DenseLu<T> {
    /// Overwrite `b` with the solution of `A x = b`.
    fn solve_in_place(&self, b: &mut [T]);
    /// Overwrite `b` with the solution of `A^T x = b` (for an adjoint).
    fn solve_transpose_in_place(&self, b: &mut [T]);
}

/// faer's partial-pivoting LU of an `f64` matrix.
pub struct FaerLu(faer::linalg::solvers::PartialPivLu<f64>);

impl DenseLu<f64> for FaerLu {
    fn solve_in_place(&self, b: &mut [f64]) {
        use faer::linalg::solvers::Solve;
        let n = b.len();
        self.0.solve_in_place(faer::MatMut::from_column_major_slice_mut(b, n, 1));
    }
    fn solve_transpose_in_place(&self, b: &mut [f64]) {
        use faer::linalg::solvers::Solve;
        let n = b.len();
        self.0.solve_transpose_in_place(faer::MatMut::from_column_major_slice_mut(b, n, 1));
    }
}

impl Factor for f64 {
    type Lu = FaerLu;
    fn factor(a: &[f64], n: usize) -> Option<FaerLu> {
        let m = faer::MatRef::from_column_major_slice(a, n, n);
        let lu = m.partial_piv_lu();
        // A zero (or non-finite) pivot means the lattice is degenerate.
        let u = lu.U();
        let ok = (0..n).all(|i| {
            let d = u[(i, i)];
            d.is_finite() && d != 0.0
        });
        ok.then_some(FaerLu(lu))
    }
}

impl Factor for num_dual::Dual64 {
    type Lu = GaussLu<num_dual::Dual64>;
    fn factor(a: &[Self], n: usize) -> Option<Self::Lu> {
        GaussLu::new(a, n)
    }
}

/// LU with partial pivoting (on the value parts) for any [`Real`]: `P A = L U`.
/// faer's LU needs a field of its own; this one serves the dual numbers.
#[derive(Clone, Debug)]
pub struct GaussLu<T> {
    n: usize,
    /// Column-major L (unit, below the diagonal) and U (on and above).
    lu: Vec<T>,
    /// Row `k` of `P A` is row `perm[k]` of `A`.
    perm: Vec<usize>,
}

impl<T: Real> GaussLu<T> {
    /// Factor the column-major `n x n` matrix `a`; `None` on a zero pivot.
    pub fn new(a: &[T], n: usize) -> Option<Self> {
        let mut lu = a.to_vec();
        let mut perm: Vec<usize> = (0..n).collect();
        let at = |r: usize, c: usize| r + c * n;
        for k in 0..n {
            let p = (k..n).max_by(|&i, &j| lu[at(i, k)].value().abs().total_cmp(&lu[at(j, k)].value().abs()))?;
            let pivot = lu[at(p, k)];
            if pivot.value() == 0.0 || !pivot.value().is_finite() {
                return None;
            }
            if p != k {
                for c in 0..n {
                    lu.swap(at(p, c), at(k, c));
                }
                perm.swap(p, k);
            }
            for r in k + 1..n {
                let f = lu[at(r, k)] / pivot;
                lu[at(r, k)] = f;
                for c in k + 1..n {
                    let u = lu[at(k, c)];
                    lu[at(r, c)] -= f * u;
                }
            }
        }
        Some(Self { n, lu, perm })
    }
}

impl<T: Real> DenseLu<T> for GaussLu<T> {
    fn solve_in_place(&self, b: &mut [T]) {
        let n = self.n;
        let at = |r: usize, c: usize| r + c * n;
        let mut y: Vec<T> = self.perm.iter().map(|&p| b[p]).collect();
        for r in 0..n {
            for c in 0..r {
                let l = self.lu[at(r, c)];
                let yc = y[c];
                y[r] -= l * yc;
            }
        }
        for r in (0..n).rev() {
            for c in r + 1..n {
                let u = self.lu[at(r, c)];
                let yc = y[c];
                y[r] -= u * yc;
            }
            y[r] = y[r] / self.lu[at(r, r)];
        }
        b.copy_from_slice(&y);
    }
    fn solve_transpose_in_place(&self, b: &mut [T]) {
        // A^T x = b with P A = L U: U^T L^T (P x) = b.
        let n = self.n;
        let at = |r: usize, c: usize| r + c * n;
        let mut z = b.to_vec();
        for r in 0..n {
            for c in 0..r {
                let u = self.lu[at(c, r)];
                let zc = z[c];
                z[r] -= u * zc;
            }
            z[r] = z[r] / self.lu[at(r, r)];
        }
        for r in (0..n).rev() {
            for c in r + 1..n {
                let l = self.lu[at(c, r)];
                let zc = z[c];
                z[r] -= l * zc;
            }
        }
        for (k, &p) in self.perm.iter().enumerate() {
            b[p] = z[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(n: usize) -> Vec<f64> {
        // Diagonally weak, so pivoting matters.
        (0..n * n).map(|k| ((k * 7919 % 101) as f64 / 50.0 - 1.0) + if k % (n + 1) == 0 { 0.1 } else { 0.0 }).collect()
    }

    /// The generic LU reconstructs: A x = b and A^T x = b hold to roundoff, and it
    /// agrees with faer's.
    #[test]
    fn gauss_lu_solves_and_transposes() {
        let n = 9;
        let a = matrix(n);
        let b: Vec<f64> = (0..n).map(|k| (k as f64).sin()).collect();
        let lu = GaussLu::new(&a, n).expect("regular");
        let (mut x, mut xt) = (b.clone(), b.clone());
        lu.solve_in_place(&mut x);
        lu.solve_transpose_in_place(&mut xt);
        for r in 0..n {
            let ax: f64 = (0..n).map(|c| a[r + c * n] * x[c]).sum();
            let atx: f64 = (0..n).map(|c| a[c + r * n] * xt[c]).sum();
            assert!((ax - b[r]).abs() < 1e-12 && (atx - b[r]).abs() < 1e-12, "row {r}: {ax} {atx} vs {}", b[r]);
        }
        let faer = f64::factor(&a, n).expect("regular");
        let mut y = b.clone();
        faer.solve_in_place(&mut y);
        for k in 0..n {
            assert!((y[k] - x[k]).abs() < 1e-11);
        }
    }

    /// Dual numbers through the LU: d/ds of the solution of (A + s E) x = b at s = 0 is
    /// −A⁻¹ E x, checked against the dual part.
    #[test]
    fn dual_lu_differentiates_the_solve() {
        use num_dual::Dual64;
        let n = 6;
        let a = matrix(n);
        let e: Vec<f64> = (0..n * n).map(|k| ((k * 31 % 17) as f64) / 17.0).collect();
        let b: Vec<f64> = (0..n).map(|k| 1.0 + k as f64).collect();
        let ad: Vec<Dual64> = a.iter().zip(&e).map(|(&a, &e)| Dual64::new(a, e)).collect();
        let mut xd: Vec<Dual64> = b.iter().map(|&v| Dual64::from_re(v)).collect();
        GaussLu::new(&ad, n).expect("regular").solve_in_place(&mut xd);
        let x: Vec<f64> = xd.iter().map(|v| v.re).collect();
        let mut rhs: Vec<f64> = (0..n).map(|r| -(0..n).map(|c| e[r + c * n] * x[c]).sum::<f64>()).collect();
        f64::factor(&a, n).expect("regular").solve_in_place(&mut rhs);
        for k in 0..n {
            assert!((xd[k].eps - rhs[k]).abs() < 1e-10 * (1.0 + rhs[k].abs()), "{k}: {} vs {}", xd[k].eps, rhs[k]);
        }
    }
}
