//! The set the contact rows must lie in, as a product of cones, and its log-barrier with value,
//! gradient and Hessian, the smoothed impulses, and the Clarabel cone blocks:
//! - [`Cone::Nonnegative`] (pyramid rows): `s_r >= 0` for every row, barrier `-sum_r log s_r`;
//! - [`Cone::Lorentz`] (icecream): each block `w` of `dim` rows in `w0 >= |(w1, .., w_dim-1)|`,
//!   barrier `-sum_blocks log(w0^2 - w1^2 - ..)` (with `w0 > 0`).
//!
//! The derivatives with respect to the barrier arguments are written once, generic over the
//! scalar: with `f64` for Newton's gradient and the impulses, with dual numbers for the gradient
//! `A` (derivative of `grad F` with respect to `q`).

use super::MAX_CONE_DIM;
use crate::dynamics::problem::RowPattern;
use crate::math::{DenseMat, Real};
use clarabel::solver::SupportedConeT;

/// The cone of every contact's rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cone {
    /// Every row nonnegative (pyramid).
    #[default]
    Nonnegative,
    /// Each block of `dim` consecutive rows (one contact) in a Lorentz cone; `dim` in
    /// `2..=3` (normal row, then one or two tangent rows).
    Lorentz {
        /// Rows per block.
        dim: usize,
    },
}

/// `-log s` of a nonnegative row: derivative `-1 / s` (its second derivative is its square).
#[inline(always)]
fn nonnegative_gradient<T: Real>(s: T) -> T {
    -(T::one() / s)
}

/// One Lorentz block `w`: `g = w0^2 - w1^2 - ..` and `D w` with `D = diag(1, -1, ..)`. The
/// barrier `-log g` has gradient `-2 D w / g` and Hessian `-2 D / g + 4 (D w)(D w)' / g^2`.
#[inline(always)]
fn lorentz_block<T: Real>(w: &[T]) -> (T, [T; MAX_CONE_DIM]) {
    debug_assert!((2..=MAX_CONE_DIM).contains(&w.len()));
    let mut g = w[0] * w[0];
    let mut dw = [T::zero(); MAX_CONE_DIM];
    dw[0] = w[0];
    for i in 1..w.len() {
        g -= w[i] * w[i];
        dw[i] = -w[i];
    }
    (g, dw)
}

impl Cone {
    /// Rows per block: 1 for [`Cone::Nonnegative`], `dim` for [`Cone::Lorentz`].
    #[inline]
    pub fn block(&self) -> usize {
        match *self {
            Cone::Nonnegative => 1,
            Cone::Lorentz { dim } => dim,
        }
    }

    /// The Clarabel cones of `rows` constraint rows (`A v + s = b`, `s` in the cones).
    pub fn clarabel_cones(&self, rows: usize) -> Vec<SupportedConeT<f64>> {
        match *self {
            Cone::Nonnegative => vec![SupportedConeT::NonnegativeConeT(rows)],
            Cone::Lorentz { dim } => (0..rows / dim).map(|_| SupportedConeT::SecondOrderConeT(dim)).collect(),
        }
    }

    /// The barrier's value at the arguments `s` (one per row), or `None` outside the open cone.
    pub fn barrier_value(&self, s: &[f64]) -> Option<f64> {
        let mut f = 0.0;
        match *self {
            Cone::Nonnegative => {
                for &x in s {
                    if x <= 0.0 || x.is_nan() {
                        return None;
                    }
                    f -= x.ln();
                }
            }
            Cone::Lorentz { dim } => {
                for w in s.chunks_exact(dim) {
                    let (g, _) = lorentz_block(w);
                    if w[0] <= 0.0 || g <= 0.0 || g.is_nan() {
                        return None;
                    }
                    f -= g.ln();
                }
            }
        }
        Some(f)
    }

    /// The change of the nonnegative barrier from `s` to `s (1 + t a)` (row-wise), i.e. along a
    /// line with ratios `a_r = (G dv)_r / s_r`: `-sum_r ln(1 + t a_r)`, exact near convergence
    /// (no cancellation) and with one logarithm per block of factors (products kept in range).
    #[inline]
    pub fn nonnegative_change(ratios: &[f64], t: f64) -> f64 {
        let mut acc = 0.0;
        let mut prod = 1.0;
        for a in ratios {
            prod *= 1.0 + t * a;
            if !(1e-100..=1e100).contains(&prod) {
                acc += prod.ln();
                prod = 1.0;
            }
        }
        -(acc + prod.ln())
    }

    /// The barrier's gradient with respect to its arguments `s` (one per row) into `out`.
    #[inline]
    pub fn barrier_gradient<T: Real>(&self, s: &[T], out: &mut Vec<T>) {
        out.clear();
        match *self {
            Cone::Nonnegative => out.extend(s.iter().map(|&x| nonnegative_gradient(x))),
            Cone::Lorentz { dim } => {
                for w in s.chunks_exact(dim) {
                    let (g, dw) = lorentz_block(w);
                    out.extend(dw[..dim].iter().map(|&d| -(d * 2.0) / g));
                }
            }
        }
    }

    /// The impulses (dual variables, one per row) of the smoothed step with barrier weight
    /// `kappa` at arguments `s`: `-(d barrier / d s) / kappa`. On a pyramid row `1 / (kappa s)`,
    /// the force at a distance of DESIGN.md section 1.
    pub fn impulses(&self, s: &[f64], kappa: f64, out: &mut Vec<f64>) {
        self.barrier_gradient(s, out);
        out.iter_mut().for_each(|x| *x = -*x / kappa);
    }

    /// Adds the barrier's derivatives in `v` for rows `G` (arguments `s = G v + c`):
    /// `grad += G' dB/ds` and `H += G' d2B/ds2 G` (lower triangle of the row-major `n x n`
    /// `h`), visiting only the pattern's columns. `w` is scratch.
    #[inline]
    pub(crate) fn add_barrier_derivatives(
        &self,
        g: &DenseMat,
        pattern: &RowPattern,
        s: &[f64],
        grad: &mut [f64],
        h: &mut [f64],
        w: &mut Vec<f64>,
    ) {
        match *self {
            Cone::Nonnegative => add_nonnegative(g, pattern, s, grad, h),
            // The block size as a constant for the common sizes (unrolled inner loops).
            Cone::Lorentz { dim: 3 } => add_lorentz::<3>(g, pattern, s, grad, h, w),
            Cone::Lorentz { dim: 2 } => add_lorentz::<2>(g, pattern, s, grad, h, w),
            Cone::Lorentz { dim } => add_lorentz_dyn(dim, g, pattern, s, grad, h, w),
        }
    }
}

/// The nonnegative barrier's derivatives in one pass over the rows: the Hessian in `s` is
/// `diag(1 / s^2)`, the square of the gradient.
#[inline]
fn add_nonnegative(g: &DenseMat, pattern: &RowPattern, s: &[f64], grad: &mut [f64], h: &mut [f64]) {
    let n = g.cols;
    let mut vals = [0.0f64; 64];
    for (r, &sr) in s.iter().enumerate().take(g.rows) {
        let row = g.row(r);
        let idx = pattern.row(r);
        let gr = nonnegative_gradient(sr);
        let d = gr * gr;
        let k = idx.len();
        if k > vals.len() {
            // Very wide rows (more than 64 coordinates): plain loops.
            for (p, &i) in idx.iter().enumerate() {
                grad[i] += gr * row[i];
                let a = d * row[i];
                for &j in &idx[..=p] {
                    h[i * n + j] += a * row[j];
                }
            }
            continue;
        }
        for (v, &i) in vals.iter_mut().zip(idx) {
            *v = row[i];
        }
        for p in 0..k {
            let i = idx[p];
            let gi = vals[p];
            grad[i] += gr * gi;
            let a = d * gi;
            let hrow = &mut h[i * n..i * n + n];
            for (&j, &gj) in idx[..=p].iter().zip(&vals[..=p]) {
                hrow[j] += a * gj;
            }
        }
    }
}

/// The Lorentz barrier's derivatives, block by block (rows of one block share the contact's
/// columns). A block's Hessian in `s`, `-2 D / g + 4 (D w)(D w)' / g^2`, is a diagonal plus one
/// rank-one term, so `C' H C` takes `dim + 1` products per entry of the block's columns (gathered
/// once into local rows) instead of `dim^2`.
fn add_lorentz<const D: usize>(
    g: &DenseMat,
    pattern: &RowPattern,
    s: &[f64],
    grad: &mut [f64],
    h: &mut [f64],
    w: &mut Vec<f64>,
) {
    add_lorentz_dyn(D, g, pattern, s, grad, h, w)
}

/// [`add_lorentz`] with the block size `dim` as a value, inlined into each constant size. (The
/// const parameter is what makes the compiler keep one unrolled copy per size: three calls of
/// this function with literal sizes in the `match` get folded into one: the Allegro
/// `smoothed_step_b` then took at least 307-328 us against 196-216 us, minima over 101 rounds.)
#[inline(always)]
fn add_lorentz_dyn(
    dim: usize,
    g: &DenseMat,
    pattern: &RowPattern,
    s: &[f64],
    grad: &mut [f64],
    h: &mut [f64],
    w: &mut Vec<f64>,
) {
    const WIDE: usize = 64;
    let n = g.cols;
    Cone::Lorentz { dim }.barrier_gradient(s, w);
    let mut vals = [[0.0f64; WIDE]; MAX_CONE_DIM];
    let mut u = [0.0f64; WIDE];
    for (k, blk) in s.chunks_exact(dim).enumerate() {
        let (gk, dw) = lorentz_block(blk);
        let idx = pattern.row(k * dim);
        let p = idx.len();
        // Diagonal coefficients and the rank-one factor `a = 2 D w / g`.
        let mut diag = [0.0f64; MAX_CONE_DIM];
        let mut a = [0.0f64; MAX_CONE_DIM];
        for i in 0..dim {
            diag[i] = if i == 0 { -2.0 / gk } else { 2.0 / gk };
            a[i] = 2.0 * dw[i] / gk;
        }
        if p > WIDE {
            // Very wide blocks (more than 64 coordinates): entry by entry from the rows.
            for i in 0..dim {
                let ri = g.row(k * dim + i);
                for &c in idx {
                    grad[c] += w[k * dim + i] * ri[c];
                }
                for j in 0..dim {
                    let hw = if i == j { diag[i] } else { 0.0 } + a[i] * a[j];
                    let rj = g.row(k * dim + j);
                    for (q, &c) in idx.iter().enumerate() {
                        let x = hw * ri[c];
                        for &b in &idx[..=q] {
                            h[c * n + b] += x * rj[b];
                        }
                    }
                }
            }
            continue;
        }
        u[..p].iter_mut().for_each(|x| *x = 0.0);
        for i in 0..dim {
            let ri = g.row(k * dim + i);
            let wi = w[k * dim + i];
            for (q, &c) in idx.iter().enumerate() {
                let x = ri[c];
                vals[i][q] = x;
                u[q] += a[i] * x;
                grad[c] += wi * x;
            }
        }
        for q in 0..p {
            let hrow = &mut h[idx[q] * n..idx[q] * n + n];
            let uq = u[q];
            let mut dq = [0.0f64; MAX_CONE_DIM];
            for i in 0..dim {
                dq[i] = diag[i] * vals[i][q];
            }
            for (b, &c) in idx[..=q].iter().enumerate() {
                let mut x = uq * u[b];
                for i in 0..dim {
                    x += dq[i] * vals[i][b];
                }
                hrow[c] += x;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Dual;

    /// `-sum log` of the barrier as a plain function of `s`, for finite differences.
    fn value(cone: Cone, s: &[f64]) -> f64 {
        cone.barrier_value(s).expect("inside the cone")
    }

    /// Rows `G` (`m x n`, dense pattern) and arguments `s = G v + c` strictly inside.
    fn data(m: usize, n: usize, block: usize) -> (DenseMat, RowPattern, Vec<f64>) {
        let mut g = DenseMat::zeros(m, n);
        for r in 0..m {
            for c in 0..n {
                *g.at_mut(r, c) = ((r * 3 + c) as f64 * 0.7).sin() * 3.0 / (n as f64).sqrt();
            }
        }
        let mut pattern = RowPattern::default();
        let cols: Vec<usize> = (0..n).collect();
        pattern.rebuild(std::iter::repeat_n(&cols[..], m), 1);
        let c = (0..m)
            .map(|r| if r % block == 0 { 2.0 + 0.1 * r as f64 } else { 0.3 * (r % block) as f64 - 0.4 })
            .collect();
        (g, pattern, c)
    }

    fn args(g: &DenseMat, c: &[f64], v: &[f64]) -> Vec<f64> {
        (0..g.rows).map(|r| crate::math::dot(g.row(r), v) + c[r]).collect()
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        // n = 70 takes the wide-row paths (more than 64 coordinates per row).
        for (cone, n) in [
            (Cone::Nonnegative, 3),
            (Cone::Lorentz { dim: 2 }, 3),
            (Cone::Lorentz { dim: 3 }, 3),
            (Cone::Nonnegative, 70),
            (Cone::Lorentz { dim: 3 }, 70),
        ] {
            let m = 6;
            let (g, pattern, c) = data(m, n, cone.block());
            let v: Vec<f64> = (0..n).map(|i| 0.1 * ((i as f64) * 1.3).sin() / (n as f64).sqrt()).collect();
            let f = |v: &[f64]| value(cone, &args(&g, &c, v));
            let derivatives = |v: &[f64]| {
                let (mut gr, mut hh) = (vec![0.0; n], vec![0.0; n * n]);
                cone.add_barrier_derivatives(
                    &g,
                    &pattern,
                    &args(&g, &c, v),
                    &mut gr,
                    &mut hh,
                    &mut Vec::new(),
                );
                (gr, hh)
            };
            let (grad, h) = derivatives(&v);
            let e = 1e-5;
            let shifted = |i: usize, d: f64| {
                let mut w = v.clone();
                w[i] += d;
                w
            };
            for i in 0..n {
                let fd = (f(&shifted(i, e)) - f(&shifted(i, -e))) / (2.0 * e);
                assert!(
                    (grad[i] - fd).abs() < 1e-7 * (1.0 + fd.abs()),
                    "{cone:?} n {n} grad {i}: {} vs {fd}",
                    grad[i]
                );
            }
            for j in 0..n {
                // d/dv_j of the analytic gradient, by differences of the gradient.
                let (gp, gm) = (derivatives(&shifted(j, e)).0, derivatives(&shifted(j, -e)).0);
                for i in j..n {
                    let fd = (gp[i] - gm[i]) / (2.0 * e);
                    let an = h[i * n + j];
                    assert!(
                        (an - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{cone:?} n {n} H {i}{j}: {an} vs {fd}"
                    );
                }
            }
            // The upper triangle is left alone.
            assert_eq!(h[1], 0.0);
        }
    }

    #[test]
    fn dual_gradient_matches_finite_differences() {
        // The generic gradient evaluated with dual numbers (as the gradient `A` does) gives its
        // own derivative: column k of the Hessian in s.
        for (cone, s0) in [(Cone::Nonnegative, [1.5, 0.4, 0.3]), (Cone::Lorentz { dim: 3 }, [1.5, 0.4, -0.3])]
        {
            let s: Vec<Dual<3>> = s0.iter().enumerate().map(|(k, &x)| Dual::var(x, k)).collect();
            let mut gd = Vec::new();
            cone.barrier_gradient(&s, &mut gd);
            let grad_at = |s: &[f64]| {
                let mut g = Vec::new();
                cone.barrier_gradient(s, &mut g);
                g
            };
            for (d, f) in gd.iter().zip(grad_at(&s0)) {
                assert!((d.v - f).abs() <= 1e-15 * f.abs(), "{cone:?}: {} vs {f}", d.v);
            }
            let e = 1e-6;
            for k in 0..3 {
                let (mut sp, mut sm) = (s0, s0);
                sp[k] += e;
                sm[k] -= e;
                let (gp, gm) = (grad_at(&sp), grad_at(&sm));
                for i in 0..3 {
                    let fd = (gp[i] - gm[i]) / (2.0 * e);
                    assert!((gd[i].d[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "{cone:?} {i}{k}");
                }
            }
        }
    }

    #[test]
    fn lorentz_in_a_plane_is_the_two_ray_pyramid() {
        // w = [w0, w1]: w0^2 - w1^2 = (w0 + w1)(w0 - w1), the product of the two pyramid rows.
        let w = [0.9, 0.35, 1.2, -0.7];
        let pyr: Vec<f64> = w.chunks(2).flat_map(|b| [b[0] + b[1], b[0] - b[1]]).collect();
        let (vl, vp) = (value(Cone::Lorentz { dim: 2 }, &w), value(Cone::Nonnegative, &pyr));
        assert!((vl - vp).abs() < 1e-14, "{vl} vs {vp}");
        // Gradients agree through the linear map: dB/dw0 = dB/ds+ + dB/ds-, dB/dw1 = dB/ds+ - dB/ds-.
        let (mut gl, mut gp) = (Vec::new(), Vec::new());
        Cone::Lorentz { dim: 2 }.barrier_gradient(&w[..], &mut gl);
        Cone::Nonnegative.barrier_gradient(&pyr[..], &mut gp);
        for k in 0..2 {
            assert!((gl[2 * k] - (gp[2 * k] + gp[2 * k + 1])).abs() < 1e-14);
            assert!((gl[2 * k + 1] - (gp[2 * k] - gp[2 * k + 1])).abs() < 1e-14);
        }
        // Outside the cone: no value.
        assert_eq!(Cone::Lorentz { dim: 2 }.barrier_value(&[0.5, 0.6]), None);
        assert_eq!(Cone::Lorentz { dim: 3 }.barrier_value(&[-1.0, 0.0, 0.0]), None);
        assert_eq!(Cone::Nonnegative.barrier_value(&[0.5, 0.0]), None);
    }

    #[test]
    fn line_change_and_impulses() {
        let s = [0.5, 2.0, 1e-3];
        let a = [-0.5, 3.0, 100.0];
        let t = 0.7;
        let moved: Vec<f64> = s.iter().zip(&a).map(|(s, a)| s * (1.0 + t * a)).collect();
        let direct = value(Cone::Nonnegative, &moved) - value(Cone::Nonnegative, &s);
        assert!((Cone::nonnegative_change(&a, t) - direct).abs() < 1e-12);
        let mut lam = Vec::new();
        Cone::Nonnegative.impulses(&s, 10.0, &mut lam);
        assert!((lam[1] - 1.0 / 20.0).abs() < 1e-16);
        Cone::Lorentz { dim: 3 }.impulses(&[2.0, 1.0, 0.0], 1.0, &mut lam);
        // 2 D w / g with g = 3.
        assert!((lam[0] - 4.0 / 3.0).abs() < 1e-15 && (lam[1] + 2.0 / 3.0).abs() < 1e-15 && lam[2] == 0.0);
        assert_eq!(Cone::Lorentz { dim: 3 }.clarabel_cones(6).len(), 2);
        assert!(matches!(Cone::Nonnegative.clarabel_cones(4)[..], [SupportedConeT::NonnegativeConeT(4)]));
    }
}
