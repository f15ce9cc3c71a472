//! Small dense linear algebra on reusable buffers (no allocation in the hot loops).

/// A dense row-major matrix backed by a reusable `Vec`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DenseMat {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Row-major entries, `rows * cols` of them.
    pub data: Vec<f64>,
}

impl DenseMat {
    /// A zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        DenseMat { rows, cols, data: vec![0.0; rows * cols] }
    }
    /// Resizes (keeping the allocation) and sets every entry to zero.
    #[inline]
    pub fn reset(&mut self, rows: usize, cols: usize) {
        self.rows = rows;
        self.cols = cols;
        self.data.clear();
        self.data.resize(rows * cols, 0.0);
    }
    /// Entry `(i, j)`.
    #[inline(always)]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }
    /// Mutable entry `(i, j)`.
    #[inline(always)]
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.data[i * self.cols + j]
    }
    /// Row `i` as a slice.
    #[inline(always)]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }
    /// Row `i` as a mutable slice.
    #[inline(always)]
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        let c = self.cols;
        &mut self.data[i * c..(i + 1) * c]
    }
    /// Appends a row (the matrix must have `cols == row.len()` or be empty with `cols` set).
    #[inline]
    pub fn push_row(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.cols);
        self.data.extend_from_slice(row);
        self.rows += 1;
    }
    /// The first `n` rows as a new matrix.
    pub fn top_rows(&self, n: usize) -> DenseMat {
        DenseMat { rows: n, cols: self.cols, data: self.data[..n * self.cols].to_vec() }
    }
}

/// Dot product of two slices of equal length.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// In-place Cholesky factorization `A = L L'` of a symmetric positive definite `n x n` row-major
/// matrix (only the lower triangle is read; `L` overwrites it). Returns `false` if the matrix is
/// not numerically positive definite.
#[inline]
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    // Column by column; each entry's products are subtracted in increasing `k` as in the
    // textbook loop (so the factor is the same to the bit), but the rows below the diagonal are
    // done four at a time: independent chains the processor overlaps.
    for j in 0..n {
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let rj = &mut head[j * n..(j + 1) * n];
        let mut d = rj[j];
        for x in &rj[..j] {
            d -= x * x;
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        rj[j] = d;
        let inv = 1.0 / d;
        let rj = &rj[..j];
        let mut quads = tail.chunks_exact_mut(4 * n);
        for quad in quads.by_ref() {
            let (r0, rest) = quad.split_at_mut(n);
            let (r1, rest) = rest.split_at_mut(n);
            let (r2, r3) = rest.split_at_mut(n);
            let (mut s0, mut s1, mut s2, mut s3) = (r0[j], r1[j], r2[j], r3[j]);
            for (k, x) in rj.iter().enumerate() {
                s0 -= r0[k] * x;
                s1 -= r1[k] * x;
                s2 -= r2[k] * x;
                s3 -= r3[k] * x;
            }
            r0[j] = s0 * inv;
            r1[j] = s1 * inv;
            r2[j] = s2 * inv;
            r3[j] = s3 * inv;
        }
        for r in quads.into_remainder().chunks_exact_mut(n) {
            let mut s = r[j];
            for (y, x) in r[..j].iter().zip(rj) {
                s -= y * x;
            }
            r[j] = s * inv;
        }
    }
    true
}

/// Solves `L L' x = b` in place given the factor from [`cholesky_in_place`].
#[inline]
pub fn cholesky_solve_in_place(l: &[f64], n: usize, b: &mut [f64]) {
    // Forward by columns: each `b[i]` has its products subtracted in increasing `k`, as the
    // row-by-row loop does (the same bits), with the rows' updates independent of each other.
    for k in 0..n {
        let bk = b[k] / l[k * n + k];
        b[k] = bk;
        for i in k + 1..n {
            b[i] -= l[i * n + k] * bk;
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_system() {
        let a0 = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut a = a0;
        assert!(cholesky_in_place(&mut a, 3));
        let mut b = [1.0, 2.0, 3.0];
        cholesky_solve_in_place(&a, 3, &mut b);
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| a0[i * 3 + j] * b[j]).sum();
            assert!((r - [1.0, 2.0, 3.0][i]).abs() < 1e-12);
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut not_pd, 2));
    }
}
