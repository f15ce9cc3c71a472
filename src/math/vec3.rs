//! Minimal 3D vector and rotation types, generic over [`Real`] so that kinematics and geometry can
//! be evaluated with `f64` or with dual numbers.

use super::Real;
use std::ops::{Add, Mul, Neg, Sub};

/// A 3D vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<T> {
    /// x component.
    pub x: T,
    /// y component.
    pub y: T,
    /// z component.
    pub z: T,
}

impl<T: Real> V3<T> {
    /// A vector from components.
    #[inline(always)]
    pub fn new(x: T, y: T, z: T) -> Self {
        V3 { x, y, z }
    }
    /// The zero vector.
    #[inline(always)]
    pub fn zero() -> Self {
        V3::new(T::zero(), T::zero(), T::zero())
    }
    /// A constant vector from `f64` components.
    #[inline(always)]
    pub fn cst(v: [f64; 3]) -> Self {
        V3::new(T::cst(v[0]), T::cst(v[1]), T::cst(v[2]))
    }
    /// Component `i` (0, 1 or 2).
    #[inline(always)]
    pub fn get(&self, i: usize) -> T {
        match i {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
    /// Sets component `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: T) {
        match i {
            0 => self.x = v,
            1 => self.y = v,
            _ => self.z = v,
        }
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(&self, o: &V3<T>) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(&self, o: &V3<T>) -> V3<T> {
        V3::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }
    /// Squared Euclidean norm.
    #[inline(always)]
    pub fn norm2(&self) -> T {
        self.dot(self)
    }
    /// Euclidean norm.
    #[inline(always)]
    pub fn norm(&self) -> T {
        self.norm2().sqrt()
    }
    /// Multiplication by a scalar.
    #[inline(always)]
    pub fn scale(&self, s: T) -> V3<T> {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
    /// The values, without derivatives.
    #[inline(always)]
    pub fn re(&self) -> [f64; 3] {
        [self.x.re(), self.y.re(), self.z.re()]
    }
}

impl<T: Real> Add for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn add(self, o: V3<T>) -> V3<T> {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<T: Real> Sub for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn sub(self, o: V3<T>) -> V3<T> {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<T: Real> Neg for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn neg(self) -> V3<T> {
        V3::new(-self.x, -self.y, -self.z)
    }
}
impl<T: Real> Mul<f64> for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn mul(self, s: f64) -> V3<T> {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}

/// A 3x3 matrix stored by rows (used for rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M3<T> {
    /// Rows.
    pub r: [V3<T>; 3],
}

impl<T: Real> M3<T> {
    /// The identity.
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        M3 { r: [V3::new(o, z, z), V3::new(z, o, z), V3::new(z, z, o)] }
    }
    /// A constant matrix from `f64` rows.
    pub fn cst(m: [[f64; 3]; 3]) -> Self {
        M3 { r: [V3::cst(m[0]), V3::cst(m[1]), V3::cst(m[2])] }
    }
    /// Rotation by `angle` about the unit `axis` (Rodrigues' formula).
    #[inline]
    pub fn rotation(axis: [f64; 3], angle: T) -> Self {
        let (s, c) = (angle.sin(), angle.cos());
        let t = T::one() - c;
        let [x, y, z] = axis;
        M3 {
            r: [
                V3::new(c + t * (x * x), t * (x * y) - s * z, t * (x * z) + s * y),
                V3::new(t * (x * y) + s * z, c + t * (y * y), t * (y * z) - s * x),
                V3::new(t * (x * z) - s * y, t * (y * z) + s * x, c + t * (z * z)),
            ],
        }
    }
    /// Matrix-vector product.
    #[inline(always)]
    pub fn mul_v(&self, v: &V3<T>) -> V3<T> {
        V3::new(self.r[0].dot(v), self.r[1].dot(v), self.r[2].dot(v))
    }
    /// Transposed matrix-vector product.
    #[inline(always)]
    pub fn tr_mul_v(&self, v: &V3<T>) -> V3<T> {
        self.r[0].scale(v.x) + self.r[1].scale(v.y) + self.r[2].scale(v.z)
    }
    /// Column `j`.
    #[inline(always)]
    pub fn col(&self, j: usize) -> V3<T> {
        V3::new(self.r[0].get(j), self.r[1].get(j), self.r[2].get(j))
    }
    /// Matrix product.
    #[inline]
    pub fn mul_m(&self, o: &M3<T>) -> M3<T> {
        let c = [o.col(0), o.col(1), o.col(2)];
        let row = |i: usize| V3::new(self.r[i].dot(&c[0]), self.r[i].dot(&c[1]), self.r[i].dot(&c[2]));
        M3 { r: [row(0), row(1), row(2)] }
    }
}

/// A rigid transform `p -> R p + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T> {
    /// Rotation.
    pub rot: M3<T>,
    /// Translation.
    pub pos: V3<T>,
}

impl<T: Real> Pose<T> {
    /// The identity transform.
    pub fn identity() -> Self {
        Pose { rot: M3::identity(), pos: V3::zero() }
    }
    /// Applies the transform to a point.
    #[inline(always)]
    pub fn apply(&self, p: &V3<T>) -> V3<T> {
        self.rot.mul_v(p) + self.pos
    }
    /// Applies the inverse transform to a point.
    #[inline(always)]
    pub fn apply_inv(&self, p: &V3<T>) -> V3<T> {
        self.rot.tr_mul_v(&(*p - self.pos))
    }
    /// Composition `self * o` (first `o`, then `self`).
    #[inline]
    pub fn compose(&self, o: &Pose<T>) -> Pose<T> {
        Pose { rot: self.rot.mul_m(&o.rot), pos: self.apply(&o.pos) }
    }
}
