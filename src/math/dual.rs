//! A forward-mode dual number with a fixed number `N` of derivative lanes.
//!
//! `Dual { v, d }` represents `v + sum_k d[k] eps_k`. Derivatives with respect to more than `N`
//! inputs are obtained in several passes (seed lanes `0..N` with a block of inputs each pass), so
//! the type stays `Copy` and allocation-free; callers pick the smallest `N` that covers the inputs.

use super::Real;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The largest number of lanes used in one pass.
pub const LANES: usize = 8;

/// A dual number: a value and its derivatives along `N` seeded directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Derivatives, one per seeded direction.
    pub d: [f64; N],
}

impl<const N: usize> Default for Dual<N> {
    fn default() -> Self {
        Dual { v: 0.0, d: [0.0; N] }
    }
}

impl<const N: usize> Dual<N> {
    /// A variable: value `v` with derivative 1 in `lane`.
    #[inline]
    pub fn var(v: f64, lane: usize) -> Self {
        let mut d = [0.0; N];
        d[lane] = 1.0;
        Dual { v, d }
    }
    #[inline(always)]
    fn chain(self, v: f64, dv: f64) -> Self {
        let mut d = self.d;
        for x in &mut d {
            *x *= dv;
        }
        Dual { v, d }
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Dual { v: x, d: [0.0; N] }
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
        let r2 = self.v * self.v + x.v * x.v;
        let mut out = Dual::cst(self.v.atan2(x.v));
        for k in 0..N {
            out.d[k] = (x.v * self.d[k] - self.v * x.d[k]) / r2;
        }
        out
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn add(mut self, o: Dual<N>) -> Dual<N> {
        self.v += o.v;
        for k in 0..N {
            self.d[k] += o.d[k];
        }
        self
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn sub(mut self, o: Dual<N>) -> Dual<N> {
        self.v -= o.v;
        for k in 0..N {
            self.d[k] -= o.d[k];
        }
        self
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn mul(self, o: Dual<N>) -> Dual<N> {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn div(self, o: Dual<N>) -> Dual<N> {
        let inv = 1.0 / o.v;
        let v = self.v * inv;
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = (self.d[k] - v * o.d[k]) * inv;
        }
        Dual { v, d }
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn neg(mut self) -> Dual<N> {
        self.v = -self.v;
        for x in &mut self.d {
            *x = -*x;
        }
        self
    }
}
impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn add(mut self, o: f64) -> Dual<N> {
        self.v += o;
        self
    }
}
impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn sub(mut self, o: f64) -> Dual<N> {
        self.v -= o;
        self
    }
}
impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn mul(mut self, o: f64) -> Dual<N> {
        self.v *= o;
        for x in &mut self.d {
            *x *= o;
        }
        self
    }
}
impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn div(self, o: f64) -> Dual<N> {
        self * (1.0 / o)
    }
}
impl<const N: usize> AddAssign for Dual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Dual<N>) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for Dual<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Dual<N>) {
        *self = *self - o;
    }
}
impl<const N: usize> MulAssign for Dual<N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Dual<N>) {
        *self = *self * o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_of_elementary_functions() {
        let x = Dual::<4>::var(0.7, 0);
        let y = Dual::<4>::var(1.3, 1);
        let f = (x * y).sin() + (x / y).sqrt() - y.ln() * x.cos();
        let fx = |x: f64, y: f64| (x * y).sin() + (x / y).sqrt() - y.ln() * x.cos();
        let e = 1e-6;
        let dx = (fx(0.7 + e, 1.3) - fx(0.7 - e, 1.3)) / (2.0 * e);
        let dy = (fx(0.7, 1.3 + e) - fx(0.7, 1.3 - e)) / (2.0 * e);
        assert!((f.v - fx(0.7, 1.3)).abs() < 1e-14);
        assert!((f.d[0] - dx).abs() < 1e-8, "{} vs {}", f.d[0], dx);
        assert!((f.d[1] - dy).abs() < 1e-8, "{} vs {}", f.d[1], dy);
        assert_eq!(f.d[2], 0.0);
    }
}
