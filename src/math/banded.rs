//! Cholesky factorization of a symmetric positive definite band matrix, and the solve of a band
//! matrix plus a low-rank term (Woodbury). The trajectory refinement's Gauss-Newton systems are
//! of this form: command-change penalties couple only neighbouring steps (a band of one step's
//! commands), and the goal residual adds a term of rank at most the object's coordinates.
//! Written by hand: nalgebra has no band storage, and these are a few loops over our row-major
//! slices.

use super::dense::{cholesky_in_place, cholesky_solve_in_place};

/// A symmetric band matrix of size `n` and half-bandwidth `p`, its lower band stored row by row:
/// entry `(i, j)`, `i - p <= j <= i`, at `i * (p + 1) + (j + p - i)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Size.
    pub n: usize,
    /// Half-bandwidth.
    pub p: usize,
    /// The lower band (see the type's documentation).
    pub data: Vec<f64>,
}

impl Band {
    /// The zero band matrix.
    pub fn zeros(n: usize, p: usize) -> Band {
        Band { n, p, data: vec![0.0; n * (p + 1)] }
    }

    fn at(&self, i: usize, j: usize) -> usize {
        i * (self.p + 1) + (j + self.p - i)
    }

    /// Entry `(i, j)` of the lower band (`j <= i`, `i - j <= p`).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[self.at(i, j)]
    }

    /// Adds `v` to entry `(i, j)` of the lower band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let k = self.at(i, j);
        self.data[k] += v;
    }

    /// Sets row and column `i` to those of the identity.
    pub fn clear_row(&mut self, i: usize) {
        for j in i.saturating_sub(self.p)..i {
            let k = self.at(i, j);
            self.data[k] = 0.0;
        }
        for r in i + 1..(i + self.p + 1).min(self.n) {
            let k = self.at(r, i);
            self.data[k] = 0.0;
        }
        let k = self.at(i, i);
        self.data[k] = 1.0;
    }

    /// Factorizes in place into its band Cholesky factor `L` (`A = L L'`); `false` when not
    /// numerically positive definite.
    pub fn cholesky(&mut self) -> bool {
        let (n, p) = (self.n, self.p);
        for j in 0..n {
            let lo = j.saturating_sub(p);
            let mut d = self.get(j, j);
            for k in lo..j {
                d -= self.get(j, k).powi(2);
            }
            if d.is_nan() || d <= 0.0 {
                return false;
            }
            let d = d.sqrt();
            let kj = self.at(j, j);
            self.data[kj] = d;
            for i in j + 1..(j + p + 1).min(n) {
                let mut s = self.get(i, j);
                for k in i.saturating_sub(p).max(lo)..j {
                    s -= self.get(i, k) * self.get(j, k);
                }
                let ki = self.at(i, j);
                self.data[ki] = s / d;
            }
        }
        true
    }

    /// Solves `L L' x = b` in place with the factor from [`Band::cholesky`].
    pub fn solve(&self, b: &mut [f64]) {
        let (n, p) = (self.n, self.p);
        for i in 0..n {
            let mut s = b[i];
            for k in i.saturating_sub(p)..i {
                s -= self.get(i, k) * b[k];
            }
            b[i] = s / self.get(i, i);
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..(i + p + 1).min(n) {
                s -= self.get(k, i) * b[k];
            }
            b[i] = s / self.get(i, i);
        }
    }
}

/// Solves `(A + J' J) x = b` in place, `A` given by its band Cholesky factor and `J` (`m x n`,
/// row-major) of small rank `m`, by the Woodbury identity:
/// `x = A^-1 b - A^-1 J' (I + J A^-1 J')^-1 J A^-1 b`. `false` when the small system is not
/// positive definite (it is whenever `A` is).
pub fn solve_band_plus_low_rank(factor: &Band, j: &[f64], m: usize, b: &mut [f64]) -> bool {
    let n = factor.n;
    factor.solve(b);
    if m == 0 {
        return true;
    }
    // Y = A^-1 J' (columns), S = I + J Y.
    let mut y = vec![0.0; m * n];
    for r in 0..m {
        let col = &mut y[r * n..(r + 1) * n];
        col.copy_from_slice(&j[r * n..(r + 1) * n]);
        factor.solve(col);
    }
    let mut s = vec![0.0; m * m];
    for a in 0..m {
        for c in 0..m {
            let v: f64 = j[a * n..(a + 1) * n].iter().zip(&y[c * n..(c + 1) * n]).map(|(x, z)| x * z).sum();
            s[a * m + c] = if a == c { v + 1.0 } else { v };
        }
    }
    let mut w: Vec<f64> =
        (0..m).map(|r| j[r * n..(r + 1) * n].iter().zip(b.iter()).map(|(x, z)| x * z).sum()).collect();
    if !cholesky_in_place(&mut s, m) {
        return false;
    }
    cholesky_solve_in_place(&s, m, &mut w);
    for (r, wr) in w.iter().enumerate() {
        for (bi, yi) in b.iter_mut().zip(&y[r * n..(r + 1) * n]) {
            *bi -= wr * yi;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_plus_low_rank_solve_matches_the_dense_solve() {
        let (n, p, m) = (9, 2, 2);
        let mut band = Band::zeros(n, p);
        let mut dense = vec![0.0; n * n];
        for i in 0..n {
            for jj in i.saturating_sub(p)..=i {
                let v = if i == jj { 4.0 + i as f64 * 0.1 } else { 0.3 + 0.05 * (i + jj) as f64 };
                band.add(i, jj, v);
                dense[i * n + jj] = v;
                dense[jj * n + i] = v;
            }
        }
        band.clear_row(4);
        for k in 0..n {
            dense[4 * n + k] = 0.0;
            dense[k * n + 4] = 0.0;
        }
        dense[4 * n + 4] = 1.0;
        let j: Vec<f64> = (0..m * n).map(|k| ((k * 7 % 11) as f64 - 5.0) * 0.2).collect();
        for r in 0..m {
            for a in 0..n {
                for c in 0..n {
                    dense[a * n + c] += j[r * n + a] * j[r * n + c];
                }
            }
        }
        let b0: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin()).collect();
        let mut x = b0.clone();
        assert!(band.cholesky());
        assert!(solve_band_plus_low_rank(&band, &j, m, &mut x));
        let mut l = dense.clone();
        assert!(cholesky_in_place(&mut l, n));
        let mut xd = b0.clone();
        cholesky_solve_in_place(&l, n, &mut xd);
        for (a, b) in x.iter().zip(&xd) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
}
