//! The scalar abstraction used by kinematics and geometry.
//!
//! Kinematics and signed distances are written once, generically over [`Real`]. Evaluated with
//! `f64` they give values; evaluated with [`crate::math::Dual`] they also give exact first
//! derivatives with respect to the generalized coordinates (forward-mode differentiation), which
//! is how the dynamics obtains `d phi / dq` and `d J / dq` for the gradient `A`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f64`, or a dual number carrying derivatives.
pub trait Real:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (all derivatives zero).
    fn cst(x: f64) -> Self;
    /// The value, without derivatives.
    fn re(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (rad).
    fn atan2(self, x: Self) -> Self;
    /// Absolute value (derivative of the sign branch taken at the value).
    fn abs(self) -> Self {
        if self.re() < 0.0 { -self } else { self }
    }
    /// Zero.
    fn zero() -> Self {
        Self::cst(0.0)
    }
    /// One.
    fn one() -> Self {
        Self::cst(1.0)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn re(self) -> f64 {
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
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}
