//! Matrix Market coordinate files (1-based, real general) of matrices on a
//! compressed-column pattern, and the export of the eigenproblem J x = lambda M x.
//!
//! J = dR/dq = -K and M = -dR/d(dq/dt) = C (K, C as assembled, R = -r) at a
//! steady state; explicit zeros of the shared pattern are not written.

use crate::error::{Result, VelumError};
use faer::sparse::SymbolicSparseColMat;
use std::io::Write;
use std::path::Path;

/// Write the nonzeros of `vals` on `pattern` (header comments `comments`);
/// returns the number written.
pub fn write_matrix_market(path: &Path, pattern: &SymbolicSparseColMat<usize>, vals: &[f64], comments: &[String]) -> Result<usize> {
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    let nnz = vals.iter().filter(|v| **v != 0.0).count();
    super::write_with(path, |w| {
        writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
        writeln!(w, "% written by velum {}", super::VERSION)?;
        for c in comments {
            writeln!(w, "% {c}")?;
        }
        writeln!(w, "{} {} {}", pattern.nrows(), pattern.ncols(), nnz)?;
        for j in 0..pattern.ncols() {
            for k in cp[j]..cp[j + 1] {
                if vals[k] != 0.0 {
                    writeln!(w, "{} {} {:.17e}", ri[k] + 1, j + 1, vals[k])?;
                }
            }
        }
        Ok(())
    })?;
    Ok(nnz)
}

/// `J.mtx` (J = -K) and `M.mtx` (M = C) into `dir`; returns the nonzeros
/// written of J and M.
pub fn export_eigenproblem(
    dir: &Path,
    pattern: &SymbolicSparseColMat<usize>,
    k: &[f64],
    c: &[f64],
    comments: &[String],
) -> Result<(usize, usize)> {
    std::fs::create_dir_all(dir).map_err(|e| VelumError::io(dir, e))?;
    let j: Vec<f64> = k.iter().map(|x| -x).collect();
    let mut cj = vec!["J = dR/dq = -K (R = -(weak residual)); eigenproblem J x = lambda M x".to_string()];
    cj.extend_from_slice(comments);
    let mut cm = vec!["M = -dR/d(dq/dt) = C (singular: algebraic unknowns have zero rows)".to_string()];
    cm.extend_from_slice(comments);
    let nj = write_matrix_market(&dir.join("J.mtx"), pattern, &j, &cj)?;
    Ok((nj, write_matrix_market(&dir.join("M.mtx"), pattern, c, &cm)?))
}

/// The SciPy recipe that works on the exported pencil with the shift s
/// (M is singular and nonsymmetric, so `eigs(J, M=M, sigma=s)` is wrong:
/// SciPy's generalized mode assumes M symmetric positive definite).
pub fn scipy_recipe(s: [f64; 2]) -> String {
    let sign = if s[1] < 0.0 { '-' } else { '+' };
    format!(
        "import scipy.io, scipy.sparse.linalg as sla; \
J = scipy.io.mmread('J.mtx').tocsc(); M = scipy.io.mmread('M.mtx').tocsc(); s = {} {sign} {}j; \
lu = sla.splu((J - s * M).astype(complex)); \
op = sla.LinearOperator(J.shape, matvec=lambda x: lu.solve(M @ x), dtype=complex); \
mu = sla.eigs(op, k=6, which='LM', return_eigenvectors=False); lam = s + 1 / mu",
        s[0],
        s[1].abs()
    )
}
