//! A dense primal active-set solver for small box-constrained QPs,
//! `min 1/2 u'Pu + q'u  s.t.  lo <= u <= hi` with `P` symmetric positive definite: exact in a
//! finite number of steps, with every iterate feasible. The capped command uses it (a handful of
//! variables, microseconds) and falls back to Clarabel if it does not finish; the tests check it
//! against Clarabel on random problems.

use crate::math::{cholesky_in_place, cholesky_solve_in_place};

/// Solves the box QP from the feasible start `clamp(0)`. Returns `None` if a reduced Hessian is
/// not positive definite or the iteration limit is hit.
pub fn solve_box_qp(p: &[f64], q: &[f64], lo: &[f64], hi: &[f64]) -> Option<Vec<f64>> {
    let n = q.len();
    let mut u: Vec<f64> = (0..n).map(|i| 0.0f64.clamp(lo[i], hi[i])).collect();
    // 0: free, -1: at lo, +1: at hi.
    let mut state: Vec<i8> = (0..n).map(|i| if lo[i] == hi[i] { -1 } else { 0 }).collect();
    let mut pf = Vec::with_capacity(n * n);
    let mut rhs = Vec::with_capacity(n);
    for _ in 0..(10 * n + 20) {
        let free: Vec<usize> = (0..n).filter(|&i| state[i] == 0).collect();
        let m = free.len();
        // Minimizer over the free variables with the others at their bounds.
        pf.clear();
        for &i in &free {
            for &j in &free {
                pf.push(p[i * n + j]);
            }
        }
        rhs.clear();
        for &i in &free {
            let mut r = -q[i];
            for j in 0..n {
                if state[j] != 0 {
                    r -= p[i * n + j] * u[j];
                }
            }
            rhs.push(r);
        }
        if m > 0 {
            if !cholesky_in_place(&mut pf, m) {
                return None;
            }
            cholesky_solve_in_place(&pf, m, &mut rhs);
        }
        // Step from u towards the free minimizer, stopping at the first bound hit.
        let mut alpha = 1.0f64;
        let mut hit = None;
        for (k, &i) in free.iter().enumerate() {
            let d = rhs[k] - u[i];
            if d > 0.0 && u[i] + d > hi[i] {
                let a = (hi[i] - u[i]) / d;
                if a < alpha {
                    alpha = a;
                    hit = Some((i, 1));
                }
            } else if d < 0.0 && u[i] + d < lo[i] {
                let a = (lo[i] - u[i]) / d;
                if a < alpha {
                    alpha = a;
                    hit = Some((i, -1));
                }
            }
        }
        for (k, &i) in free.iter().enumerate() {
            u[i] = (u[i] + alpha * (rhs[k] - u[i])).clamp(lo[i], hi[i]);
        }
        if let Some((i, s)) = hit {
            u[i] = if s > 0 { hi[i] } else { lo[i] };
            state[i] = s;
            continue;
        }
        // At the free minimizer: release the bound with the most negative multiplier.
        let mut worst = None;
        let mut worst_val = -1e-12;
        for i in 0..n {
            if state[i] == 0 || lo[i] == hi[i] {
                continue;
            }
            let g: f64 = (0..n).map(|j| p[i * n + j] * u[j]).sum::<f64>() + q[i];
            // Multiplier of the active bound: g >= 0 at lo, g <= 0 at hi.
            let lam = if state[i] < 0 { g } else { -g };
            if lam < worst_val {
                worst_val = lam;
                worst = Some(i);
            }
        }
        match worst {
            Some(i) => state[i] = 0,
            None => return Some(u),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interior_and_bound_solutions() {
        // P = I, q = -(0.1, 2): unconstrained (0.1, 2); box [-1, 1]^2 gives (0.1, 1).
        let p = [1.0, 0.0, 0.0, 1.0];
        let u = solve_box_qp(&p, &[-0.1, -2.0], &[-1.0, -1.0], &[1.0, 1.0]).unwrap();
        assert!((u[0] - 0.1).abs() < 1e-15 && (u[1] - 1.0).abs() < 1e-15);
        // Coupled: P = [[2, 1], [1, 2]], q = (-3, 3): unconstrained (3, -3); box [-1, 1].
        let p = [2.0, 1.0, 1.0, 2.0];
        let u = solve_box_qp(&p, &[-3.0, 3.0], &[-1.0, -1.0], &[1.0, 1.0]).unwrap();
        assert_eq!(u, vec![1.0, -1.0]);
        // A fixed variable (lo == hi).
        let u = solve_box_qp(&p, &[-3.0, 3.0], &[-1.0, 0.5], &[1.0, 0.5]).unwrap();
        assert!((u[1] - 0.5).abs() < 1e-15 && (u[0] - 1.0).abs() < 1e-15);
    }
}
