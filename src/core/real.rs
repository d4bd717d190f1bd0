//! The scalar the physics is written over.
//!
//! Every stage of the core is generic over [`Real`], so the same time march runs in
//! `f64` (production), in the direct method's tangents
//! ([`crate::core::sensitivity::tangent::Tangent`]) and in `num_dual::Dual64` (forward-mode dual numbers through everything:
//! the reference). Monomorphised for `f64`, the generic code compiles to the same
//! machine code as hand-written `f64` code.
//!
//! `Real` is the arithmetic alone. What a scalar does in the Biot–Savart sums
//! ([`crate::core::biot_savart::Induce`]) and in the dense solve
//! ([`crate::core::lu::Factor`]) are traits of those stages, so that the tangent can
//! replace both with its own kernels without this file knowing them.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f64`, or a number carrying derivatives (tangent, dual).
pub trait Real:
    Copy
    + Send
    + Sync
    + Debug
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + 'static
{
    /// A constant.
    fn from_f64(v: f64) -> Self;
    /// The value part (the number itself for `f64`, the real part of a dual).
    fn value(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (radians).
    fn atan2(self, x: Self) -> Self;
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Directions carried by [`Real::tangent`] (0 for `f64`).
    fn directions() -> usize {
        0
    }
    /// The derivative along direction `k < directions()`.
    fn tangent(&self, _k: usize) -> f64 {
        0.0
    }
    /// A number from its value and its `directions()` derivatives.
    fn from_parts(v: f64, _d: &[f64]) -> Self {
        Self::from_f64(v)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
}

/// Forward-mode dual numbers (one derivative direction): the whole simulation run in
/// `Dual64` carries the exact derivative of every quantity with respect to the seeded
/// input, to machine precision (the reference for the hand-derived sensitivities).
impl Real for num_dual::Dual64 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        num_dual::Dual64::from_re(v)
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        num_dual::DualNum::sqrt(&self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        num_dual::DualNum::sin(&self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        num_dual::DualNum::cos(&self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        num_dual::DualNum::atan2(&self, x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        num_dual::DualNum::exp(&self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        num_dual::DualNum::ln(&self)
    }
}
