//! Friction at a contact (DESIGN.md sections 1 and 7), in one place: the tangent basis, the
//! pyramid's rays, the constraint rows each contact contributes (pyramid or second-order
//! "icecream" cone), the cone dimensions, and the conversion of the dual variables (impulses) to
//! contact forces. The log-barrier of either cone, with its derivatives, is [`Cone`].
//!
//! Rows of a contact with Jacobian `J_c = J_A(p_A) - J_B(p_B)` (3 x n_v, the relative velocity of
//! the witness points), unit normal `n` (from B to A) and friction coefficient `mu`:
//! - pyramid, `n_d` rays `d_j`: `J_ij = (n + mu d_j)' J_c`, offset `phi / h`, each `>= 0`;
//! - icecream: `w = [n'J_c / mu; t1'J_c; t2'J_c] v + [phi / (mu h); 0; 0]` in the Lorentz cone
//!   (in a plane only `t1`: then it is the 2-ray pyramid, see the tests).
//!
//! Every row is `dir' J_c v + phi_weight * phi / h` for a direction and a weight given by
//! [`Friction::row`]; the dual variable of a row is the impulse along its direction, so the
//! contact impulse is `sum_r lambda_r dir_r` for both cones ([`Friction::force`]).

mod barrier;

pub use barrier::Cone;

use super::settings::FrictionCone;
use crate::math::{Real, V3};
use crate::model::Plane;

/// The largest number of rows of one icecream cone (normal and two tangents).
pub const MAX_CONE_DIM: usize = 3;

/// The friction model of a step: which cone, how many pyramid rays, and whether contacts have one
/// tangent direction (planar tasks) or two (3D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    /// Pyramid or icecream.
    pub cone: FrictionCone,
    /// Rays of the pyramid per contact: 2 in a plane (`+t`, `-t`), >= 3 in 3D. Unused by the
    /// icecream cone.
    pub n_d: usize,
    /// Unit normal of a planar task's plane (contacts then have the single tangent
    /// `t = plane_normal x n`); `None` in 3D.
    pub plane_normal: Option<[f64; 3]>,
}

/// How a pyramid ray is made from the tangents.
#[derive(Clone, Copy, Debug)]
enum RayForm {
    /// `+-` tangent `k`.
    Tangent { k: usize, negative: bool },
    /// `cos(angle) t1 + sin(angle) t2`.
    Angle(f64),
}

/// One constraint row of a contact: `dir' J_c v + phi_weight * phi / h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row<T> {
    /// Direction (world) that multiplies the contact Jacobian.
    pub dir: V3<T>,
    /// Weight of `phi / h` in the row's offset: 1 on pyramid rows, `1 / mu` on the cone's normal
    /// row, 0 on its tangent rows.
    pub phi_weight: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Friction { cone: FrictionCone::Pyramid, n_d: 2, plane_normal: Some([0.0, 0.0, 1.0]) }
    }
}

impl Friction {
    /// The friction model of a task in `plane` (settings already validated: `n_d == 2` in a
    /// plane, `n_d >= 3` in 3D).
    pub fn new(cone: FrictionCone, n_d: usize, plane: Plane) -> Self {
        Friction { cone, n_d, plane_normal: plane.normal() }
    }

    /// Tangent directions per contact: 1 in a plane, 2 in 3D.
    #[inline]
    pub fn n_tangents(&self) -> usize {
        if self.plane_normal.is_some() { 1 } else { 2 }
    }

    /// Constraint rows per contact: `n_d` (pyramid) or `1 + n_tangents` (icecream).
    #[inline]
    pub fn rows_per_contact(&self) -> usize {
        match self.cone {
            FrictionCone::Pyramid => self.n_d,
            FrictionCone::Icecream => 1 + self.n_tangents(),
        }
    }

    /// The set the rows of the contacts must lie in (and its barrier).
    #[inline]
    pub fn constraint_cone(&self) -> Cone {
        match self.cone {
            FrictionCone::Pyramid => Cone::Nonnegative,
            FrictionCone::Icecream => Cone::Lorentz { dim: self.rows_per_contact() },
        }
    }

    /// The unit tangents `[t1, t2]` at a contact with unit normal `n` (`t2 = 0` in a plane).
    /// In a plane `t1 = plane_normal x n`. In 3D the basis rule of DESIGN.md section 7:
    /// `t1 = normalize(n x a)`, `t2 = n x t1`, with `a = e_x` unless `|n_x| > 0.9`, then `e_y`.
    /// (Only the pyramid depends on this choice; the icecream cone does not.)
    #[inline(always)]
    pub fn tangents<T: Real>(&self, n: &V3<T>) -> [V3<T>; 2] {
        match self.plane_normal {
            Some(e3) => [V3::<T>::cst(e3).cross(n), V3::zero()],
            None => {
                let a = if n.x.re().abs() > 0.9 { [0.0, 1.0, 0.0] } else { [1.0, 0.0, 0.0] };
                let t1 = n.cross(&V3::cst(a));
                let t1 = t1.scale(T::one() / t1.norm());
                [t1, n.cross(&t1)]
            }
        }
    }

    /// Pyramid ray `j` (`0..n_d`), a unit tangent: in a plane `+t1`, `-t1`; in 3D with `n_d = 4`
    /// `+t1, -t1, +t2, -t2` (DESIGN.md section 7); otherwise `n_d` evenly spaced directions
    /// `cos(2 pi j / n_d) t1 + sin(2 pi j / n_d) t2`.
    #[inline(always)]
    pub fn ray<T: Real>(&self, tangents: &[V3<T>; 2], j: usize) -> V3<T> {
        match self.ray_form(j) {
            RayForm::Tangent { k, negative: false } => tangents[k],
            RayForm::Tangent { k, negative: true } => -tangents[k],
            RayForm::Angle(angle) => tangents[0] * angle.cos() + tangents[1] * angle.sin(),
        }
    }

    /// How pyramid ray `j` is made from the tangents (see [`Friction::ray`]).
    #[inline(always)]
    fn ray_form(&self, j: usize) -> RayForm {
        if self.plane_normal.is_some() || self.n_d == 4 {
            RayForm::Tangent { k: j / 2, negative: !j.is_multiple_of(2) }
        } else {
            RayForm::Angle(2.0 * std::f64::consts::PI * j as f64 / self.n_d as f64)
        }
    }

    /// Weight of `phi / h` in the offset of row `r` of a contact with friction coefficient `mu`.
    #[inline(always)]
    pub fn phi_weight(&self, mu: f64, r: usize) -> f64 {
        match self.cone {
            FrictionCone::Pyramid => 1.0,
            FrictionCone::Icecream if r == 0 => 1.0 / mu,
            FrictionCone::Icecream => 0.0,
        }
    }

    /// Row `r` (`0..rows_per_contact()`) of a contact with unit normal `n`, its `tangents` and
    /// friction coefficient `mu` (> 0).
    #[inline(always)]
    pub fn row<T: Real>(&self, n: &V3<T>, tangents: &[V3<T>; 2], mu: f64, r: usize) -> Row<T> {
        // `n +- mu t` without forming `-t`: the hot loops build these rows with dual numbers.
        let dir = match (self.cone, r) {
            (FrictionCone::Pyramid, _) => match self.ray_form(r) {
                RayForm::Tangent { k, negative: false } => *n + tangents[k] * mu,
                RayForm::Tangent { k, negative: true } => *n - tangents[k] * mu,
                RayForm::Angle(_) => *n + self.ray(tangents, r) * mu,
            },
            (FrictionCone::Icecream, 0) => *n * (1.0 / mu),
            (FrictionCone::Icecream, _) => tangents[r - 1],
        };
        Row { dir, phi_weight: self.phi_weight(mu, r) }
    }

    /// The contact force on A (N, world) from the dual variables `impulses` of one contact's rows
    /// (N s; from the exact solvers, or [`Cone::impulses`] of the smoothed solution), for either
    /// cone: `sum_r impulses_r dir_r / h` (force = impulse / h).
    pub fn force(&self, n: &V3<f64>, tangents: &[V3<f64>; 2], mu: f64, impulses: &[f64], h: f64) -> [f64; 3] {
        let mut f = [0.0; 3];
        for (r, l) in impulses.iter().enumerate() {
            let d = self.row(n, tangents, mu, r).dir.re();
            for i in 0..3 {
                f[i] += l * d[i] / h;
            }
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANE: Friction =
        Friction { cone: FrictionCone::Pyramid, n_d: 2, plane_normal: Some([0.0, 0.0, 1.0]) };

    fn space(cone: FrictionCone, n_d: usize) -> Friction {
        Friction::new(cone, n_d, Plane::Space)
    }

    fn unit(v: [f64; 3]) -> V3<f64> {
        let v = V3::<f64>::cst(v);
        v.scale(1.0 / v.norm())
    }

    const NORMALS: [[f64; 3]; 7] = [
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.3, -0.5, 0.8],
        [0.95, 0.2, -0.1],
        [-0.9, 0.1, 0.05],
        [0.2, 0.2, -0.9],
    ];

    #[test]
    fn rays_are_unit_tangents_orthogonal_to_the_normal() {
        for n_d in [3, 4, 5, 8] {
            let f = space(FrictionCone::Pyramid, n_d);
            for n in NORMALS.map(unit) {
                let t = f.tangents(&n);
                let mut sum = V3::<f64>::zero();
                for j in 0..n_d {
                    let d = f.ray(&t, j);
                    assert!((d.norm() - 1.0).abs() < 1e-14, "n_d {n_d}, ray {j}: {:?}", d);
                    assert!(d.dot(&n).abs() < 1e-14);
                    sum = sum + d;
                }
                // Evenly spaced: the rays sum to zero.
                assert!(sum.norm() < 1e-13, "n_d {n_d}: sum {sum:?}");
            }
        }
        // In a plane: +t and -t with t = e_z x n, in the plane.
        let n = unit([0.6, -0.8, 0.0]);
        let t = PLANE.tangents(&n);
        assert_eq!(PLANE.n_tangents(), 1);
        assert!((t[0].norm() - 1.0).abs() < 1e-15 && t[0].dot(&n).abs() < 1e-15 && t[0].z == 0.0);
        assert_eq!(t[1], V3::zero());
        assert_eq!(PLANE.ray(&t, 0), t[0]);
        assert_eq!(PLANE.ray(&t, 1), -t[0]);
    }

    #[test]
    fn basis_rule_of_the_four_ray_pyramid() {
        let f = space(FrictionCone::Pyramid, 4);
        for n in NORMALS.map(unit) {
            let [t1, t2] = f.tangents(&n);
            let a = if n.x.abs() > 0.9 { V3::cst([0.0, 1.0, 0.0]) } else { V3::cst([1.0, 0.0, 0.0]) };
            let c = n.cross(&a);
            let expect_t1 = c.scale(1.0 / c.norm());
            assert!((t1 - expect_t1).norm() < 1e-15, "{n:?}");
            assert!((t2 - n.cross(&t1)).norm() < 1e-15);
            // A right-handed orthonormal frame (t1, t2, n).
            assert!((t1.cross(&t2) - n).norm() < 1e-14 && t1.dot(&t2).abs() < 1e-15);
            let rays: Vec<_> = (0..4).map(|j| f.ray(&[t1, t2], j)).collect();
            assert_eq!(rays, vec![t1, -t1, t2, -t2]);
        }
        // The threshold: |n_x| = 0.95 uses e_y (t1 = n x e_y), n_x = 0.3 uses e_x.
        let n = unit([0.95, 0.2, -0.1]);
        let t1 = f.tangents(&n)[0];
        assert!(t1.dot(&V3::cst([0.0, 1.0, 0.0])).abs() < 1e-15);
        let n = unit([0.3, -0.5, 0.8]);
        let t1 = f.tangents(&n)[0];
        assert!(t1.dot(&V3::cst([1.0, 0.0, 0.0])).abs() < 1e-15);
    }

    #[test]
    fn rows_and_cone_dimensions() {
        let mu = 0.5;
        assert_eq!(PLANE.rows_per_contact(), 2);
        assert_eq!(PLANE.constraint_cone(), Cone::Nonnegative);
        let ice_plane = Friction { cone: FrictionCone::Icecream, ..PLANE };
        assert_eq!(ice_plane.rows_per_contact(), 2);
        assert_eq!(ice_plane.constraint_cone(), Cone::Lorentz { dim: 2 });
        assert_eq!(space(FrictionCone::Icecream, 4).rows_per_contact(), 3);
        assert_eq!(space(FrictionCone::Icecream, 4).constraint_cone(), Cone::Lorentz { dim: 3 });
        assert_eq!(space(FrictionCone::Pyramid, 6).rows_per_contact(), 6);
        let n = unit([0.3, -0.5, 0.8]);
        let f = space(FrictionCone::Pyramid, 4);
        let t = f.tangents(&n);
        for j in 0..4 {
            let r = f.row(&n, &t, mu, j);
            assert_eq!(r.phi_weight, 1.0);
            // n'dir = 1 and the tangential part has length mu: the edge of the friction cone.
            assert!((r.dir.dot(&n) - 1.0).abs() < 1e-15);
            assert!(((r.dir - n).norm() - mu).abs() < 1e-15);
        }
        let ice = space(FrictionCone::Icecream, 4);
        let r0 = ice.row(&n, &t, mu, 0);
        assert!((r0.dir - n.scale(2.0)).norm() < 1e-15 && r0.phi_weight == 2.0);
        assert_eq!(ice.row(&n, &t, mu, 2), Row { dir: t[1], phi_weight: 0.0 });
    }

    #[test]
    fn icecream_in_a_plane_is_the_two_ray_pyramid() {
        // With relative velocity u = J_c v and offset phi / h, the pyramid rows are
        // s+- = (n +- mu t)'u + phi/h and the cone rows w = [n'u / mu + phi / (mu h); t'u], so
        // w0^2 - w1^2 = s+ s- / mu^2: the same feasible set, barriers equal up to a constant.
        let mu = 0.6;
        let ice = Friction { cone: FrictionCone::Icecream, ..PLANE };
        let n = unit([0.6, -0.8, 0.0]);
        let t = PLANE.tangents(&n);
        for (u, phi_h) in [([0.3, 0.1, 0.0], 0.2), ([-0.5, 0.9, 0.0], 0.05), ([2.0, -1.0, 0.0], -0.1)] {
            let u = V3::<f64>::cst(u);
            let rows = |f: &Friction| -> Vec<f64> {
                (0..f.rows_per_contact())
                    .map(|r| {
                        let row = f.row(&n, &t, mu, r);
                        row.dir.dot(&u) + row.phi_weight * phi_h
                    })
                    .collect()
            };
            let (s, w) = (rows(&PLANE), rows(&ice));
            assert!((w[0] * w[0] - w[1] * w[1] - s[0] * s[1] / (mu * mu)).abs() < 1e-14, "{s:?} {w:?}");
            assert_eq!(s[0] >= 0.0 && s[1] >= 0.0, w[0] >= w[1].abs());
            // The same contact impulse from matching duals: z = [(l+ + l-) mu, (l+ - l-) mu].
            let (lp, lm) = (0.4, 0.1);
            let fp = PLANE.force(&n, &t, mu, &[lp, lm], 0.1);
            let fi = ice.force(&n, &t, mu, &[(lp + lm) * mu, (lp - lm) * mu], 0.1);
            assert!((V3::<f64>::cst(fp) - V3::cst(fi)).norm() < 1e-14, "{fp:?} {fi:?}");
        }
    }

    #[test]
    fn forces_are_impulses_over_h_along_the_rows() {
        let (mu, h) = (0.8, 0.1);
        let n = unit([0.3, -0.5, 0.8]);
        let ice = space(FrictionCone::Icecream, 4);
        let t = ice.tangents(&n);
        // Icecream duals: z0 along n / mu, z1, z2 along the tangents.
        let f = ice.force(&n, &t, mu, &[1.6, 0.3, -0.2], h);
        let expect = (n.scale(1.6 / mu) + t[0] * 0.3 - t[1] * 0.2) * (1.0 / h);
        assert!((V3::cst(f) - expect).norm() < 1e-13, "{f:?}");
        // Pyramid: equal impulses on opposite rays give a pure normal force.
        let pyr = space(FrictionCone::Pyramid, 4);
        let f = pyr.force(&n, &t, mu, &[0.5, 0.5, 0.5, 0.5], h);
        assert!((V3::cst(f) - n.scale(20.0)).norm() < 1e-13, "{f:?}");
        // In a plane a single ray gives normal impulse l and friction mu l.
        let n = unit([0.0, 1.0, 0.0]);
        let t = PLANE.tangents(&n);
        let f = PLANE.force(&n, &t, mu, &[0.1, 0.0], h);
        assert!((V3::cst(f) - (n + t[0] * mu) * 1.0).norm() < 1e-14, "{f:?}");
    }
}
