//! Dense-to-CSC conversion for Clarabel.

use clarabel::algebra::CscMatrix;

/// A `rows x cols` CSC matrix from an entry function, keeping non-zeros only; with `upper_only`
/// only entries on or above the diagonal (Clarabel's `P`).
pub fn csc_from_dense(
    rows: usize,
    cols: usize,
    at: impl Fn(usize, usize) -> f64,
    upper_only: bool,
) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..cols {
        for i in 0..rows {
            if upper_only && i > j {
                break;
            }
            let x = at(i, j);
            if x != 0.0 {
                rowval.push(i);
                nzval.push(x);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}
