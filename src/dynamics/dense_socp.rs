//! A dense primal-dual interior-point solver for the exact step with the second-order
//! ("icecream") friction cone: `min 1/2 v'Qv - tau'v  s.t.  G v + c in K`, `K` a product of
//! Lorentz cones of dimension `dim` (rows in consecutive groups of `dim`, the first row of each
//! group the cone's axis: `w0 >= |(w1, .., w_dim-1)|`).
//!
//! Why by hand: Clarabel is a general sparse conic solver; these problems are tiny (tens of
//! velocity coordinates, up to ~100 rows) and dense, and its setup and sparse LDL dominate the
//! step time. Here each Newton system is reduced to the dense `n x n` positive definite
//! `Q + G' W^-2 G` and Cholesky factored, with `G' W^-2 G` built from the contacts' row
//! patterns.
//!
//! The method is CVXOPT's `coneqp` (L. Vandenberghe, "The CVXOPT linear and quadratic cone
//! program solvers", 2010): Nesterov-Todd scaling `W` per cone (`W z = W^-1 s = lambda`),
//! Mehrotra predictor-corrector, CVXOPT's starting point. The unconstrained minimizer `Q^-1 tau`
//! is tried first. No infeasibility certificates are computed: multipliers growing without bound
//! end the solve (`Infeasible` when `z / |z|` is an approximate certificate, else
//! `NumericalError`) and the caller falls back to Clarabel for the verdict. Checked against
//! Clarabel in the tests.

use super::dense_qp::{inf_norm, set};
use super::problem::{CostMatrix, RowPattern, row_dot, tr_mul_sparse};
use super::status::StepStatus;
use crate::math::{DenseMat, cholesky_in_place, cholesky_solve_in_place, dot};

/// Largest cone dimension handled (the icecream cone has 3 rows per contact in 3D, 2 in a plane).
pub const MAX_DIM: usize = 3;

/// The gap target relative to the tolerance (see [`solve`]).
const STRICT_GAP: f64 = 1e-2;

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub struct SocpWorkspace {
    /// Primal solution `v`.
    pub v: Vec<f64>,
    /// Dual solution (contact impulses), one per row, each block in the cone.
    pub z: Vec<f64>,
    s: Vec<f64>,
    rd: Vec<f64>,
    rp: Vec<f64>,
    lambda: Vec<f64>,
    sc: Scaling,
    /// Right-hand side of the Newton system (see [`Triple`]).
    rhs: Triple,
    dir: Triple,
    aff: Triple,
    err: Triple,
    corr: Triple,
    best: Best,
}

/// The last iterate that met the tolerance (or the reduced one), with its status and iteration.
#[derive(Clone, Debug, Default)]
struct Best {
    v: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    status: Option<StepStatus>,
    iterations: usize,
}

impl Best {
    fn keep(&mut self, v: &[f64], s: &[f64], z: &[f64], status: Option<StepStatus>, iterations: usize) {
        for (d, x) in [(&mut self.v, v), (&mut self.s, s), (&mut self.z, z)] {
            d.clear();
            d.extend_from_slice(x);
        }
        self.status = status;
        self.iterations = iterations;
    }

    /// Puts the kept iterate back and returns its outcome; `otherwise` when none was kept.
    fn restore(
        &self,
        v: &mut Vec<f64>,
        s: &mut Vec<f64>,
        z: &mut Vec<f64>,
        otherwise: SocpOutcome,
    ) -> SocpOutcome {
        match self.status {
            Some(status) => {
                for (d, x) in [(v, &self.v), (s, &self.s), (z, &self.z)] {
                    d.clear();
                    d.extend_from_slice(x);
                }
                SocpOutcome { status, iterations: self.iterations }
            }
            None => otherwise,
        }
    }
}

/// A vector of the Newton system: `v` (n), `z`, `s` (m). As a right-hand side `(r1, r3, r2)` of
/// `Q dv - G'dz = r1`, `G dv - ds = r2`, `W dz + W^-1 ds = r3`: `v` holds `r1`, `s` holds `r2`,
/// `z` holds `r3`.
#[derive(Clone, Debug, Default)]
struct Triple {
    v: Vec<f64>,
    z: Vec<f64>,
    s: Vec<f64>,
}

impl Triple {
    fn resize(&mut self, n: usize, m: usize) {
        set(&mut self.v, n, 0.0);
        set(&mut self.z, m, 0.0);
        set(&mut self.s, m, 0.0);
    }
}

/// The Nesterov-Todd scaling of every cone and the factored reduced matrix.
#[derive(Clone, Debug, Default)]
struct Scaling {
    /// Per cone: `W` (`MAX_DIM x MAX_DIM`, row-major, symmetric).
    w: Vec<[f64; MAX_DIM * MAX_DIM]>,
    /// Per cone: `W^-1`.
    winv: Vec<[f64; MAX_DIM * MAX_DIM]>,
    /// `W^-1 G` on the pattern's columns (`m x n`, row-major).
    ghat: Vec<f64>,
    /// Lower Cholesky factor of `Q + ghat' ghat`.
    k: Vec<f64>,
    t: Vec<f64>,
    tn: Vec<f64>,
}

/// Outcome of a dense SOCP solve.
#[derive(Clone, Copy, Debug)]
pub struct SocpOutcome {
    /// `Solved`, `AlmostSolved` (converged to a looser tolerance, then stalled), `IterationLimit`,
    /// `Infeasible` (approximate certificate) or `NumericalError`.
    pub status: StepStatus,
    /// Interior-point iterations (0 when the unconstrained minimizer is feasible).
    pub iterations: usize,
}

/// `|x_1..|` of a cone block.
#[inline]
fn tail_norm(x: &[f64]) -> f64 {
    dot(&x[1..], &x[1..]).sqrt()
}

/// `x' J x = x0^2 - |x_1..|^2`, as `(x0 - t)(x0 + t)` to keep digits near the boundary.
#[inline]
fn jnorm2(x: &[f64]) -> f64 {
    let t = tail_norm(x);
    (x[0] - t) * (x[0] + t)
}

/// Whether every block of `x` is strictly inside the cone.
fn strictly_inside(x: &[f64], dim: usize) -> bool {
    x.chunks_exact(dim).all(|b| b[0] > tail_norm(b))
}

/// Largest `t` in `(0, inf]` with `x + t d` in the cone, for `x` strictly inside.
fn block_max_step(x: &[f64], d: &[f64]) -> f64 {
    // q(t) = a t^2 + b t + c = (x + t d)' J (x + t d); c > 0. The path leaves the cone at the
    // first positive root of q (the set of feasible t is an interval containing 0).
    let a = d[0] * d[0] - dot(&d[1..], &d[1..]);
    let b = 2.0 * (x[0] * d[0] - dot(&x[1..], &d[1..]));
    let c = jnorm2(x);
    let scale = dot(d, d).max(f64::MIN_POSITIVE);
    if a.abs() <= 1e-14 * scale {
        return if b < 0.0 { -c / b } else { f64::INFINITY };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (r1, r2) = (q / a, if q != 0.0 { c / q } else { f64::INFINITY });
    let mut t = f64::INFINITY;
    for r in [r1, r2] {
        if r > 0.0 && r < t {
            t = r;
        }
    }
    t
}

fn max_step(x: &[f64], d: &[f64], dim: usize) -> f64 {
    x.chunks_exact(dim)
        .zip(d.chunks_exact(dim))
        .map(|(x, d)| block_max_step(x, d))
        .fold(f64::INFINITY, f64::min)
}

/// CVXOPT's shift into the cone: if some block is not strictly inside, add `(1 + a) e` to every
/// block, `a` the largest `-(x0 - |x_1..|)`.
fn shift_inside(x: &mut [f64], dim: usize) {
    let a = x.chunks_exact(dim).map(|b| tail_norm(b) - b[0]).fold(f64::NEG_INFINITY, f64::max);
    let nrm = dot(x, x).sqrt();
    if a >= -1e-8 * nrm.max(1.0) {
        for b in x.chunks_exact_mut(dim) {
            b[0] += 1.0 + a;
        }
    }
}

/// Jordan product `x o y = (x'y, x0 y_1.. + y0 x_1..)` of one block, into `out`.
#[inline]
fn jordan(x: &[f64], y: &[f64], out: &mut [f64]) {
    out[0] = dot(x, y);
    for i in 1..x.len() {
        out[i] = x[0] * y[i] + y[0] * x[i];
    }
}

/// Solves `l o x = r` for `x` (one block, `l` strictly inside), in place of `r`.
#[inline]
fn jordan_solve(l: &[f64], r: &mut [f64]) {
    let det = jnorm2(l);
    let x0 = (l[0] * r[0] - dot(&l[1..], &r[1..])) / det;
    r[0] = x0;
    for i in 1..l.len() {
        r[i] = (r[i] - x0 * l[i]) / l[0];
    }
}

/// `y = A x` for a `dim x dim` block stored in a `MAX_DIM x MAX_DIM` array.
#[inline]
fn block_mul(a: &[f64; MAX_DIM * MAX_DIM], x: &[f64], y: &mut [f64]) {
    let dim = x.len();
    for i in 0..dim {
        let mut acc = 0.0;
        for j in 0..dim {
            acc += a[i * MAX_DIM + j] * x[j];
        }
        y[i] = acc;
    }
}

/// Nesterov-Todd scaling of one block pair `(s, z)` (both strictly inside): `W`, `W^-1`, and
/// `lambda = W z`. `None` if the blocks are numerically on the boundary.
fn nt_scaling(
    s: &[f64],
    z: &[f64],
    w: &mut [f64; MAX_DIM * MAX_DIM],
    winv: &mut [f64; MAX_DIM * MAX_DIM],
    lambda: &mut [f64],
) -> Option<()> {
    let dim = s.len();
    let (sn2, zn2) = (jnorm2(s), jnorm2(z));
    if !(sn2 > 0.0 && zn2 > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
        return None;
    }
    let (sn, zn) = (sn2.sqrt(), zn2.sqrt());
    let mut sb = [0.0; MAX_DIM];
    let mut zb = [0.0; MAX_DIM];
    for i in 0..dim {
        sb[i] = s[i] / sn;
        zb[i] = z[i] / zn;
    }
    let gamma = (0.5 * (1.0 + dot(&sb[..dim], &zb[..dim]))).sqrt();
    // wbar = (sbar + J zbar) / (2 gamma), wbar' J wbar = 1 (CVXOPT's scaling point).
    let mut wb = [0.0; MAX_DIM];
    wb[0] = (sb[0] + zb[0]) / (2.0 * gamma);
    for i in 1..dim {
        wb[i] = (sb[i] - zb[i]) / (2.0 * gamma);
    }
    // W^2 / beta^2 = 2 wbar wbar' - J; its square root 2 u u' - J, u = (wbar + e) / sqrt(2 (wbar0 + 1)).
    let f = 1.0 / (2.0 * (wb[0] + 1.0)).sqrt();
    wb[0] += 1.0;
    for x in wb[..dim].iter_mut() {
        *x *= f;
    }
    let beta = (sn / zn).sqrt();
    // W = beta (2 u u' - J), W^-1 = (2 J u u' J - J) / beta.
    let jsign = |i: usize| if i == 0 { 1.0 } else { -1.0 };
    *w = [0.0; MAX_DIM * MAX_DIM];
    *winv = [0.0; MAX_DIM * MAX_DIM];
    for i in 0..dim {
        for j in 0..dim {
            let jij = if i == j { jsign(i) } else { 0.0 };
            let ww = 2.0 * wb[i] * wb[j];
            w[i * MAX_DIM + j] = beta * (ww - jij);
            winv[i * MAX_DIM + j] = (jsign(i) * jsign(j) * ww - jij) / beta;
        }
    }
    block_mul(w, z, lambda);
    if lambda.iter().all(|x| x.is_finite()) && lambda[0] > tail_norm(lambda) { Some(()) } else { None }
}

/// The data of one solve, shared by its steps.
#[derive(Clone, Copy)]
struct Problem<'a> {
    cost: &'a CostMatrix,
    tau: &'a [f64],
    g: &'a DenseMat,
    pattern: &'a RowPattern,
    c: &'a [f64],
    /// Cone dimension.
    dim: usize,
    /// Velocity coordinates.
    n: usize,
    /// Rows.
    m: usize,
    n_cones: usize,
}

/// The residuals and the gap of one iterate.
struct Measures {
    /// `s'z / cones`.
    mu: f64,
    /// Dual residual relative to its terms.
    res_d: f64,
    /// Primal residual relative to its terms.
    res_p: f64,
    /// The scale of the dual terms at this iterate.
    scale_d: f64,
    /// `s'z`.
    gap: f64,
    /// The gap relative to the scales.
    gap_rel: f64,
}

/// Solves the problem into `ws.v`, `ws.z`. `dim` is the cone dimension (1 ..= [`MAX_DIM`]; the
/// rows of `g` come in blocks of `dim`); `pattern` gives each row's structural columns, and the
/// rows of one block must share the columns (as [`RowPattern::rebuild`] builds them). `tol` is the
/// relative tolerance of the residuals and the gap, `max_iter` the iteration limit.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    cost: &CostMatrix,
    tau: &[f64],
    g: &DenseMat,
    pattern: &RowPattern,
    c: &[f64],
    dim: usize,
    tol: f64,
    max_iter: usize,
    ws: &mut SocpWorkspace,
) -> SocpOutcome {
    let (n, m) = (cost.n_v, g.rows);
    if dim == 0 || dim > MAX_DIM || !m.is_multiple_of(dim) {
        return SocpOutcome { status: StepStatus::NumericalError, iterations: 0 };
    }
    let p = Problem { cost, tau, g, pattern, c, dim, n, m, n_cones: m / dim };
    if unconstrained_feasible(&p, ws) {
        return SocpOutcome { status: StepStatus::Solved, iterations: 0 };
    }
    if !cvxopt_start(&p, ws) {
        return SocpOutcome { status: StepStatus::NumericalError, iterations: 0 };
    }
    let scale_d = 1.0 + inf_norm(tau);
    let scale_p = 1.0 + inf_norm(c);
    let reduced = (1e4 * tol).min(tol.sqrt());
    set(&mut ws.lambda, m, 0.0);
    ws.best.status = None;
    for it in 1..=max_iter {
        let r = measure(&p, ws, scale_d, scale_p);
        if let Some(outcome) = verdict(&p, ws, &r, tol, reduced, it) {
            return outcome;
        }
        let stalled = SocpOutcome { status: StepStatus::NumericalError, iterations: it - 1 };
        if !rescale(&p, ws) {
            return ws.best.restore(&mut ws.v, &mut ws.s, &mut ws.z, stalled);
        }
        let sigma = predictor(&p, ws, r.gap);
        corrector(&p, ws, sigma, r.mu);
        if !take_step(&p, ws) {
            return ws.best.restore(&mut ws.v, &mut ws.s, &mut ws.z, stalled);
        }
    }
    let limit = SocpOutcome { status: StepStatus::IterationLimit, iterations: max_iter };
    ws.best.restore(&mut ws.v, &mut ws.s, &mut ws.z, limit)
}

/// The unconstrained minimizer `Q^-1 tau` into `ws.v` (with `z = 0`, `s = G v + c`); whether it
/// is feasible (then it is the solution).
#[inline(always)]
fn unconstrained_feasible(p: &Problem<'_>, ws: &mut SocpWorkspace) -> bool {
    ws.v.clear();
    ws.v.extend_from_slice(p.tau);
    cholesky_solve_in_place(&p.cost.q_chol, p.n, &mut ws.v);
    set(&mut ws.z, p.m, 0.0);
    ws.s.clear();
    ws.s.extend((0..p.m).map(|r| row_dot(p.g, p.pattern, r, &ws.v) + p.c[r]));
    ws.s.chunks_exact(p.dim).all(|b| b[0] >= tail_norm(b))
}

/// Sizes the buffers and sets CVXOPT's start: `v` minimizes `1/2 v'Qv - tau'v + 1/2 |G v + c|^2`;
/// `s = G v + c`, `z = -s`, each shifted into the cone. `false` when the matrix does not factor.
#[inline(always)]
fn cvxopt_start(p: &Problem<'_>, ws: &mut SocpWorkspace) -> bool {
    let (n, m) = (p.n, p.m);
    for t in [&mut ws.rhs, &mut ws.dir, &mut ws.aff, &mut ws.err, &mut ws.corr] {
        t.resize(n, m);
    }
    set(&mut ws.sc.tn, n, 0.0);
    let sc = &mut ws.sc;
    let mut eye = [0.0; MAX_DIM * MAX_DIM];
    for i in 0..MAX_DIM {
        eye[i * MAX_DIM + i] = 1.0;
    }
    sc.w.clear();
    sc.w.resize(p.n_cones, eye);
    sc.winv.clear();
    sc.winv.resize(p.n_cones, eye);
    if !sc.factor(p.cost, p.g, p.pattern, p.dim) {
        return false;
    }
    tr_mul_sparse(p.g, p.pattern, p.c, &mut ws.v);
    for i in 0..n {
        ws.v[i] = p.tau[i] - ws.v[i];
    }
    cholesky_solve_in_place(&sc.k, n, &mut ws.v);
    ws.s.clear();
    ws.s.extend((0..m).map(|r| row_dot(p.g, p.pattern, r, &ws.v) + p.c[r]));
    ws.z.clear();
    ws.z.extend(ws.s.iter().map(|x| -x));
    shift_inside(&mut ws.s, p.dim);
    shift_inside(&mut ws.z, p.dim);
    true
}

/// The residuals `rd = Q v - tau - G'z`, `rp = G v + c - s` (into `ws.rd`, `ws.rp`) and the gap,
/// relative to the sizes of their terms (as Clarabel's criteria); `scale_d`, `scale_p` are the
/// data's scales.
#[inline(always)]
fn measure(p: &Problem<'_>, ws: &mut SocpWorkspace, scale_d: f64, scale_p: f64) -> Measures {
    let n = p.n;
    set(&mut ws.rd, n, 0.0);
    super::problem::mat_vec(&p.cost.q, n, &ws.v, &mut ws.rd);
    tr_mul_sparse(p.g, p.pattern, &ws.z, &mut ws.sc.tn);
    for i in 0..n {
        ws.rd[i] -= p.tau[i] + ws.sc.tn[i];
    }
    ws.rp.clear();
    ws.rp.extend((0..p.m).map(|r| row_dot(p.g, p.pattern, r, &ws.v) + p.c[r] - ws.s[r]));
    let gap = dot(&ws.s, &ws.z);
    let mu = gap / p.n_cones as f64;
    let scale_d = scale_d.max(1.0 + inf_norm(&ws.sc.tn));
    let (res_d, res_p) = (inf_norm(&ws.rd) / scale_d, inf_norm(&ws.rp) / scale_p);
    Measures { mu, res_d, res_p, scale_d, gap, gap_rel: gap / (scale_p * scale_d) }
}

/// How iteration `it` ends the solve, if it does: a numerical error, multipliers growing without
/// bound ([`diverged`]), convergence, or a kept iterate put back when the accuracy was lost.
///
/// Converged: the residuals at `tol` and the gap 100 times below (v converges more slowly than
/// the gap on nearly degenerate contacts). Iterates with the gap only at `tol` (Clarabel's
/// criterion) or at the `reduced` tolerance are kept, to return when the reduced matrix's
/// conditioning ends the progress first.
#[inline(always)]
fn verdict(
    p: &Problem<'_>,
    ws: &mut SocpWorkspace,
    r: &Measures,
    tol: f64,
    reduced: f64,
    it: usize,
) -> Option<SocpOutcome> {
    let (res_d, res_p, gap_rel) = (r.res_d, r.res_p, r.gap_rel);
    let finite = r.mu.is_finite() && res_d.is_finite() && res_p.is_finite();
    if !finite {
        return Some(SocpOutcome { status: StepStatus::NumericalError, iterations: it });
    }
    if inf_norm(&ws.z) > 1e12 * r.scale_d {
        return Some(SocpOutcome { status: diverged(p.g, p.pattern, p.c, p.dim, ws), iterations: it });
    }
    if res_d <= tol && res_p <= tol && gap_rel <= STRICT_GAP * tol {
        return Some(SocpOutcome { status: StepStatus::Solved, iterations: it - 1 });
    }
    let level = if res_d <= tol && res_p <= tol && gap_rel <= tol {
        Some(StepStatus::Solved)
    } else if res_d <= reduced && res_p <= reduced && gap_rel <= reduced {
        Some(StepStatus::AlmostSolved)
    } else {
        None
    };
    let rank = |l: Option<StepStatus>| match l {
        Some(StepStatus::Solved) => 2,
        Some(_) => 1,
        None => 0,
    };
    if rank(level) > 0 && rank(level) >= rank(ws.best.status) {
        ws.best.keep(&ws.v, &ws.s, &ws.z, level, it - 1);
    } else if rank(level) < rank(ws.best.status) {
        let lost = SocpOutcome { status: StepStatus::NumericalError, iterations: it - 1 };
        return Some(ws.best.restore(&mut ws.v, &mut ws.s, &mut ws.z, lost));
    }
    None
}

/// The Nesterov-Todd scaling of every cone (and `lambda = W z`) and the reduced matrix
/// `K = Q + (W^-1 G)'(W^-1 G)`, factored; `false` when an iterate is numerically on a cone's
/// boundary or `K` does not factor.
#[inline(always)]
fn rescale(p: &Problem<'_>, ws: &mut SocpWorkspace) -> bool {
    for k in 0..p.n_cones {
        let b = k * p.dim..(k + 1) * p.dim;
        if nt_scaling(
            &ws.s[b.clone()],
            &ws.z[b.clone()],
            &mut ws.sc.w[k],
            &mut ws.sc.winv[k],
            &mut ws.lambda[b],
        )
        .is_none()
        {
            return false;
        }
    }
    ws.sc.factor(p.cost, p.g, p.pattern, p.dim)
}

/// The predictor: the affine direction of `lambda o (dz~ + ds~) = -lambda o lambda` (so
/// `r3 = -lambda`) into `ws.dir`; returns Mehrotra's centering `sigma = (gap_aff / gap)^3`.
#[inline(always)]
fn predictor(p: &Problem<'_>, ws: &mut SocpWorkspace, gap: f64) -> f64 {
    for i in 0..p.n {
        ws.rhs.v[i] = -ws.rd[i];
    }
    for r in 0..p.m {
        ws.rhs.s[r] = -ws.rp[r];
        ws.rhs.z[r] = -ws.lambda[r];
    }
    direction(p.cost, p.g, p.pattern, p.dim, ws, false);
    let dim = p.dim;
    let alpha_aff = max_step(&ws.s, &ws.dir.s, dim).min(max_step(&ws.z, &ws.dir.z, dim)).min(1.0);
    let mut gap_aff = 0.0;
    for r in 0..p.m {
        gap_aff += (ws.s[r] + alpha_aff * ws.dir.s[r]) * (ws.z[r] + alpha_aff * ws.dir.z[r]);
    }
    (gap_aff.max(0.0) / gap).powi(3).clamp(0.0, 1.0)
}

/// The corrector direction into `ws.dir` (the affine one moves to `ws.aff`):
/// `lambda o (dz~ + ds~) = -lambda o lambda - ds~a o dz~a + sigma mu e`, with the scaled affine
/// directions `ds~a = W^-1 ds_a`, `dz~a = W dz_a`.
#[inline(always)]
fn corrector(p: &Problem<'_>, ws: &mut SocpWorkspace, sigma: f64, mu: f64) {
    let dim = p.dim;
    let mut blk = [0.0; MAX_DIM];
    let mut blk2 = [0.0; MAX_DIM];
    std::mem::swap(&mut ws.aff, &mut ws.dir);
    for k in 0..p.n_cones {
        let b = k * dim..(k + 1) * dim;
        block_mul(&ws.sc.winv[k], &ws.aff.s[b.clone()], &mut blk[..dim]);
        block_mul(&ws.sc.w[k], &ws.aff.z[b.clone()], &mut blk2[..dim]);
        let r3 = &mut ws.rhs.z[b.clone()];
        jordan(&blk[..dim], &blk2[..dim], r3);
        for x in r3.iter_mut() {
            *x = -*x;
        }
        r3[0] += sigma * mu;
        jordan_solve(&ws.lambda[b.clone()], r3);
        for (x, l) in r3.iter_mut().zip(&ws.lambda[b]) {
            *x -= l;
        }
    }
    direction(p.cost, p.g, p.pattern, p.dim, ws, true);
}

/// Steps along `ws.dir` by 0.99 of the largest step inside the cones (at most 1); `false` when no
/// step keeps `s` and `z` strictly inside.
#[inline(always)]
fn take_step(p: &Problem<'_>, ws: &mut SocpWorkspace) -> bool {
    let dim = p.dim;
    let mut alpha = (0.99 * max_step(&ws.s, &ws.dir.s, dim).min(max_step(&ws.z, &ws.dir.z, dim))).min(1.0);
    // Rounding can leave a full step a hair outside a cone whose slack goes to zero (a
    // sticking contact: s at the apex); shorten the step then.
    let mut inside = false;
    for _ in 0..20 {
        if alpha.is_nan() || alpha <= 1e-12 {
            break;
        }
        ws.sc.t.clear();
        ws.sc.t.extend(ws.s.iter().zip(&ws.dir.s).map(|(x, d)| x + alpha * d));
        ws.lambda.clear();
        ws.lambda.extend(ws.z.iter().zip(&ws.dir.z).map(|(x, d)| x + alpha * d));
        if strictly_inside(&ws.sc.t, dim) && strictly_inside(&ws.lambda, dim) {
            inside = true;
            break;
        }
        alpha *= 0.5;
    }
    if !inside {
        return false;
    }
    for i in 0..p.n {
        ws.v[i] += alpha * ws.dir.v[i];
    }
    std::mem::swap(&mut ws.s, &mut ws.sc.t);
    std::mem::swap(&mut ws.z, &mut ws.lambda);
    true
}

/// Verdict when the multipliers grow without bound: `Infeasible` if `y = z / |z|` is an
/// approximate certificate (`G'y ~ 0`, `c'y < 0`), else `NumericalError`.
#[inline(never)]
fn diverged(g: &DenseMat, pattern: &RowPattern, c: &[f64], dim: usize, ws: &mut SocpWorkspace) -> StepStatus {
    let nz = dot(&ws.z, &ws.z).sqrt();
    let y = &mut ws.sc.t;
    y.clear();
    y.extend(ws.z.iter().map(|x| x / nz));
    let cy = dot(c, y);
    tr_mul_sparse(g, pattern, y, &mut ws.sc.tn);
    let gscale = g.data.iter().fold(0.0, |m: f64, x| m.max(x.abs())).max(1.0);
    if strictly_inside(y, dim) && cy < 0.0 && inf_norm(&ws.sc.tn) <= 1e-6 * gscale.max(-cy) {
        StepStatus::Infeasible
    } else {
        StepStatus::NumericalError
    }
}

/// The Newton direction `ws.dir` for the right-hand side `ws.rhs`, with one step of iterative
/// refinement on the unreduced system (the reduced matrix is ill-conditioned near the solution;
/// CVXOPT refines once for second-order cones too).
///
/// The predictor (`refine = false`) is not refined: it only sets the centering and the
/// second-order term of the corrector.
// Not inlined: inlined twice into the loop of `solve` it made the exact Allegro step about 10%
// slower (`contactplan bench`).
#[inline(never)]
fn direction(
    cost: &CostMatrix,
    g: &DenseMat,
    pattern: &RowPattern,
    dim: usize,
    ws: &mut SocpWorkspace,
    refine: bool,
) {
    ws.sc.solve(g, pattern, dim, &ws.rhs, &mut ws.dir);
    if !refine {
        return;
    }
    ws.sc.residual(cost, g, pattern, dim, &ws.rhs, &ws.dir, &mut ws.err);
    ws.sc.solve(g, pattern, dim, &ws.err, &mut ws.corr);
    for (d, e) in [(&mut ws.dir.v, &ws.corr.v), (&mut ws.dir.z, &ws.corr.z), (&mut ws.dir.s, &ws.corr.s)] {
        for (x, y) in d.iter_mut().zip(e) {
            *x += y;
        }
    }
}

impl Scaling {
    /// `ghat = W^-1 G` (pattern columns), `k = chol(Q + ghat' ghat)`.
    fn factor(&mut self, cost: &CostMatrix, g: &DenseMat, pattern: &RowPattern, dim: usize) -> bool {
        let n = cost.n_v;
        let m = g.rows;
        self.ghat.resize(m * n, 0.0);
        self.k.clear();
        self.k.extend_from_slice(&cost.q);
        for (k, winv) in self.winv.iter().enumerate() {
            let r0 = k * dim;
            let idx = pattern.row(r0);
            for a in 0..dim {
                for &j in idx {
                    let mut acc = 0.0;
                    for b in 0..dim {
                        acc += winv[a * MAX_DIM + b] * g.data[(r0 + b) * n + j];
                    }
                    self.ghat[(r0 + a) * n + j] = acc;
                }
            }
            // K += sum_a ghat_a' ghat_a (lower triangle).
            for a in 0..dim {
                let row = &self.ghat[(r0 + a) * n..(r0 + a + 1) * n];
                for (p, &i) in idx.iter().enumerate() {
                    let x = row[i];
                    let ki = &mut self.k[i * n..i * n + n];
                    for &j in &idx[..=p] {
                        ki[j] += x * row[j];
                    }
                }
            }
        }
        cholesky_in_place(&mut self.k, n)
    }

    /// Solves `Q dv - G'dz = r1`, `G dv - ds = r2`, `W dz + W^-1 ds = r3` (see [`Triple`]):
    /// `K dv = r1 + ghat' t` with `t = W^-1 r2 + r3`, `dz = W^-1 (t - ghat dv)`, `ds = G dv - r2`.
    fn solve(&mut self, g: &DenseMat, pattern: &RowPattern, dim: usize, rhs: &Triple, out: &mut Triple) {
        let n = g.cols;
        let m = g.rows;
        self.t.resize(m, 0.0);
        for k in 0..m / dim {
            let b = k * dim..(k + 1) * dim;
            block_mul(&self.winv[k], &rhs.s[b.clone()], &mut self.t[b.clone()]);
            for (t, r) in self.t[b.clone()].iter_mut().zip(&rhs.z[b]) {
                *t += r;
            }
        }
        out.v.copy_from_slice(&rhs.v);
        for r in 0..m {
            let a = self.t[r];
            let row = &self.ghat[r * n..(r + 1) * n];
            for &i in pattern.row(r) {
                out.v[i] += a * row[i];
            }
        }
        cholesky_solve_in_place(&self.k, n, &mut out.v);
        for r in 0..m {
            let (row, grow) = (&self.ghat[r * n..(r + 1) * n], g.row(r));
            let (mut acc, mut gacc) = (0.0, 0.0);
            for &i in pattern.row(r) {
                acc += row[i] * out.v[i];
                gacc += grow[i] * out.v[i];
            }
            self.t[r] -= acc;
            out.s[r] = gacc - rhs.s[r];
        }
        for k in 0..m / dim {
            let b = k * dim..(k + 1) * dim;
            block_mul(&self.winv[k], &self.t[b.clone()], &mut out.z[b]);
        }
    }

    /// `err = rhs - A x` for the unreduced system of [`Scaling::solve`].
    #[allow(clippy::too_many_arguments)]
    fn residual(
        &mut self,
        cost: &CostMatrix,
        g: &DenseMat,
        pattern: &RowPattern,
        dim: usize,
        rhs: &Triple,
        x: &Triple,
        err: &mut Triple,
    ) {
        let n = g.cols;
        let m = g.rows;
        super::problem::mat_vec(&cost.q, n, &x.v, &mut err.v);
        tr_mul_sparse(g, pattern, &x.z, &mut self.tn);
        for i in 0..n {
            err.v[i] = rhs.v[i] - (err.v[i] - self.tn[i]);
        }
        for r in 0..m {
            let grow = g.row(r);
            let mut acc = 0.0;
            for &i in pattern.row(r) {
                acc += grow[i] * x.v[i];
            }
            err.s[r] = rhs.s[r] - (acc - x.s[r]);
        }
        let mut a = [0.0; MAX_DIM];
        let mut b2 = [0.0; MAX_DIM];
        for k in 0..m / dim {
            let b = k * dim..(k + 1) * dim;
            block_mul(&self.w[k], &x.z[b.clone()], &mut a[..dim]);
            block_mul(&self.winv[k], &x.s[b.clone()], &mut b2[..dim]);
            for (i, e) in err.z[b.clone()].iter_mut().enumerate() {
                *e = rhs.z[k * dim + i] - (a[i] + b2[i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::exact_clarabel;
    use crate::dynamics::friction::Cone;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    struct Problem {
        cost: CostMatrix,
        tau: Vec<f64>,
        g: DenseMat,
        pattern: RowPattern,
        c: Vec<f64>,
        dim: usize,
    }

    /// A random problem, feasible by construction: `G v0 + c` strictly inside the cones. Each
    /// cone's rows touch a random subset of the columns; `tau = Q v_free` with a large `v_free`
    /// so that most problems have active cones.
    fn random_problem(seed: u64) -> Problem {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(2..=12usize);
        let n_cones = rng.random_range(1..=10usize);
        let dim = rng.random_range(2..=3usize);
        let a: Vec<f64> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut q = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                q[i * n + j] = (0..n).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>();
            }
            q[i * n + i] += 0.1;
        }
        let mut q_chol = q.clone();
        assert!(cholesky_in_place(&mut q_chol, n));
        let cost = CostMatrix { n_v: n, q, q_chol };
        let mut g = DenseMat::zeros(n_cones * dim, n);
        let mut cols: Vec<Vec<usize>> = Vec::new();
        for k in 0..n_cones {
            let width = rng.random_range(1..=n.min(5));
            let mut c: Vec<usize> = (0..n).collect();
            for i in 0..width {
                let j = rng.random_range(i..n);
                c.swap(i, j);
            }
            c.truncate(width);
            c.sort_unstable();
            for r in 0..dim {
                for &j in &c {
                    *g.at_mut(k * dim + r, j) = rng.random_range(-1.0..1.0);
                }
            }
            cols.push(c);
        }
        let mut pattern = RowPattern::default();
        pattern.rebuild(cols.iter().map(|c| c.as_slice()), dim);
        let v0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut c = vec![0.0; n_cones * dim];
        for k in 0..n_cones {
            let tail: Vec<f64> = (1..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let s0 = dot(&tail, &tail).sqrt() + rng.random_range(0.01..1.0);
            for r in 0..dim {
                let s = if r == 0 { s0 } else { tail[r - 1] };
                c[k * dim + r] = s - dot(g.row(k * dim + r), &v0);
            }
        }
        let v_free: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
        let mut tau = vec![0.0; n];
        crate::dynamics::problem::mat_vec(&cost.q, n, &v_free, &mut tau);
        Problem { cost, tau, g, pattern, c, dim }
    }

    /// Clarabel at 1e-14 (the Drake reference's tolerance) or, when it does not reach that
    /// (`false`), at 1e-12 as in the step (often only `AlmostSolved` on these random problems,
    /// with v up to 1e-3 off): `(v, solved at 1e-14)`.
    fn clarabel(p: &Problem) -> Option<(Vec<f64>, bool)> {
        use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};
        let n = p.cost.n_v;
        let pm = crate::math::csc_from_dense(n, n, |i, j| p.cost.q[i * n + j], true);
        let a = crate::math::csc_from_dense(p.g.rows, n, |i, j| -p.g.at(i, j), false);
        let q: Vec<f64> = p.tau.iter().map(|t| -t).collect();
        let cones = Cone::Lorentz { dim: p.dim }.clarabel_cones(p.g.rows);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            .tol_gap_abs(1e-14)
            .tol_gap_rel(1e-14)
            .tol_feas(1e-14)
            .build()
            .ok()?;
        let mut solver = DefaultSolver::new(&pm, &q, &a, &p.c, &cones, settings).ok()?;
        solver.solve();
        let sol = &solver.solution;
        if sol.status == SolverStatus::Solved {
            return Some((sol.x.clone(), true));
        }
        let r = exact_clarabel::solve(&p.cost, &p.tau, &p.g, &p.c, Cone::Lorentz { dim: p.dim }, 1e-12, 100);
        r.status.is_ok().then_some((r.v, false))
    }

    fn objective(p: &Problem, v: &[f64]) -> f64 {
        let mut qv = vec![0.0; v.len()];
        crate::dynamics::problem::mat_vec(&p.cost.q, v.len(), v, &mut qv);
        0.5 * dot(v, &qv) - dot(&p.tau, v)
    }

    fn slack(p: &Problem, v: &[f64]) -> Vec<f64> {
        (0..p.g.rows).map(|r| dot(p.g.row(r), v) + p.c[r]).collect()
    }

    fn dense(p: &Problem, ws: &mut SocpWorkspace) -> SocpOutcome {
        solve(&p.cost, &p.tau, &p.g, &p.pattern, &p.c, p.dim, 1e-12, 100, ws)
    }

    /// Checks one random problem against Clarabel; returns the dense outcome.
    fn check(seed: u64, ws: &mut SocpWorkspace) -> Result<SocpOutcome, TestCaseError> {
        let p = random_problem(seed);
        let o = dense(&p, ws);
        prop_assert!(o.status.is_ok(), "seed {} {:?} iterations {}", seed, o.status, o.iterations);
        let fo = objective(&p, &ws.v);
        match clarabel(&p) {
            Some((rv, true)) => {
                let vn = inf_norm(&rv).max(1.0);
                let dv = ws.v.iter().zip(&rv).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                prop_assert!(dv <= 1e-7 * vn, "seed {}: v {:?} vs clarabel {:?}", seed, ws.v, rv);
                let fr = objective(&p, &rv);
                prop_assert!((fo - fr).abs() <= 1e-9 * fr.abs().max(1.0), "objective {fo} vs clarabel {fr}");
            }
            Some((rv, false)) => {
                // Clarabel stopped short of 1e-14: the dense solution is at least as good (and
                // certified below).
                let fr = objective(&p, &rv);
                prop_assert!(fo <= fr + 1e-9 * fr.abs().max(1.0), "objective {fo} vs clarabel {fr}");
            }
            // Clarabel fails at 1e-12 too (a handful of these random problems): the certificate.
            None => {}
        }
        // Primal and dual feasibility, complementarity, stationarity (to the reduced tolerance
        // for AlmostSolved).
        let t = if o.status == StepStatus::Solved { 1e-9 } else { 1e-7 };
        let s = slack(&p, &ws.v);
        let zn = inf_norm(&ws.z).max(1.0);
        for (sb, zb) in s.chunks_exact(p.dim).zip(ws.z.chunks_exact(p.dim)) {
            prop_assert!(sb[0] >= tail_norm(sb) - t, "s {sb:?}");
            prop_assert!(zb[0] >= tail_norm(zb) - t * zn, "z {zb:?}");
        }
        prop_assert!(dot(&s, &ws.z).abs() <= t * zn, "s'z = {}", dot(&s, &ws.z));
        let n = p.cost.n_v;
        let mut grad = vec![0.0; n];
        crate::dynamics::problem::mat_vec(&p.cost.q, n, &ws.v, &mut grad);
        let mut gz = vec![0.0; n];
        tr_mul_sparse(&p.g, &p.pattern, &ws.z, &mut gz);
        let stat = (0..n).map(|i| (grad[i] - p.tau[i] - gz[i]).abs()).fold(0.0, f64::max);
        prop_assert!(stat <= t * (1.0 + inf_norm(&p.tau)), "stationarity {stat}");
        Ok(o)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn agrees_with_clarabel_on_random_problems(seed in any::<u64>()) {
            let mut ws = SocpWorkspace::default();
            check(seed, &mut ws)?;
        }
    }

    #[test]
    fn random_problems_exercise_the_interior_point_with_one_workspace() {
        let mut ws = SocpWorkspace::default();
        let (mut constrained, mut solved) = (0, 0);
        for seed in 0..500 {
            let o = check(seed, &mut ws).unwrap();
            constrained += (o.iterations > 0) as usize;
            solved += (o.status == StepStatus::Solved) as usize;
        }
        assert!(constrained > 400, "most random problems have active cones ({constrained})");
        // The rest stop at the reduced tolerance (and still pass the checks).
        assert!(solved > 490, "{solved} of 500 solved to the full tolerance");
    }

    #[test]
    fn an_infeasible_problem_is_not_solved() {
        // One cone with G = 0 and c = (-1, 0, 0): no v puts G v + c in the cone.
        let p = Problem {
            cost: CostMatrix { n_v: 2, q: vec![1.0, 0.0, 0.0, 1.0], q_chol: vec![1.0, 0.0, 0.0, 1.0] },
            tau: vec![1.0, 0.0],
            g: DenseMat::zeros(3, 2),
            pattern: {
                let mut r = RowPattern::default();
                r.rebuild([&[0usize, 1][..]].into_iter(), 3);
                r
            },
            c: vec![-1.0, 0.0, 0.0],
            dim: 3,
        };
        let mut ws = SocpWorkspace::default();
        let o = dense(&p, &mut ws);
        assert!(!o.status.is_ok(), "{:?}", o.status);
    }

    #[test]
    fn block_max_step_finds_the_boundary() {
        let x = [2.0, 0.5, -0.5];
        for d in [[-1.0, 0.3, 0.2], [0.0, 1.0, 0.0], [-3.0, 0.0, 0.0], [1.0, 0.1, 0.1], [1.0, 1.0, 0.0]] {
            let t = block_max_step(&x, &d);
            if t.is_finite() {
                let y: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + t * b).collect();
                assert!((y[0] - tail_norm(&y)).abs() < 1e-12, "{d:?}: {y:?}");
            } else {
                // Never leaves: far along the direction is still inside.
                let y: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + 1e6 * b).collect();
                assert!(y[0] >= tail_norm(&y), "{d:?}");
            }
        }
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        let (s, z) = ([2.0, 0.5, -0.7], [1.0, -0.2, 0.6]);
        let mut w = [0.0; 9];
        let mut wi = [0.0; 9];
        let mut lam = [0.0; 3];
        nt_scaling(&s, &z, &mut w, &mut wi, &mut lam).unwrap();
        let mut l2 = [0.0; 3];
        block_mul(&wi, &s, &mut l2);
        for i in 0..3 {
            assert!((lam[i] - l2[i]).abs() < 1e-14, "{lam:?} vs {l2:?}");
        }
        // W W^-1 = I.
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| w[i * 3 + k] * wi[k * 3 + j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
