//! Solvers: they know only the assembled system.
//!
//! A [`System`] is r(q, dq/dt; t) = 0 on n free unknowns, with
//! K = dr/dq and C = dr/d(dq/dt) on one fixed sparsity pattern. Newton
//! (`newton`), time stepping (`time`), the eigen solver (`eigen`: J x = lambda M x
//! with J = -K, M = C at a steady state) and continuation (`continuation`) are
//! written against this trait only.

pub mod continuation;
pub mod eigen;
pub mod jacobian_check;
pub mod linear;
pub mod memory;
pub mod newton;
pub mod normal_form;
pub mod onset;
pub mod time;
pub mod track;

use crate::assembly::{Assembled, Want};
use crate::error::Result;
use faer::sparse::SymbolicSparseColMat;

/// The discrete system seen by every solver.
pub trait System: Sync {
    /// Number of free unknowns.
    fn n_dofs(&self) -> usize;
    /// Sparsity pattern of K and C (square, n x n).
    fn pattern(&self) -> &SymbolicSparseColMat<usize>;
    /// r(q, qdot; t) and optionally K = dr/dq, C = dr/dqdot.
    fn assemble(&self, t: f64, q: &[f64], qdot: &[f64], want: Want, out: &mut Assembled) -> Result<()>;
    /// Unknowns whose rate never enters r (pressures): true.
    fn algebraic(&self) -> &[bool];
    /// Names of the fields (blocks) the unknowns belong to, for diagnostics.
    fn field_names(&self) -> Vec<&'static str> {
        vec!["all"]
    }
    /// Field index of unknown j (into `field_names`).
    fn dof_field(&self, _j: usize) -> usize {
        0
    }
    /// What may explain a failed step at state q (e.g. the moving mesh's
    /// smallest Jacobian ratio), for error messages.
    fn diagnose(&self, _q: &[f64]) -> Option<String> {
        None
    }
    /// Why a converged step's state q is not admissible (e.g. an inverted
    /// element of the moving mesh), if it is not: the stepper then treats
    /// the step as failed (and retries it as substeps).
    fn inadmissible(&self, _q: &[f64]) -> Option<String> {
        None
    }
    /// Whether field f's local error counts in error-controlled steps (a
    /// field fixed by constraint rows evaluated at the scheme's collocation
    /// state, such as a node update, carries the midpoint rule's alternating
    /// component in its end values and tells nothing of the step's accuracy).
    fn error_controlled(&self, _field: usize) -> bool {
        true
    }
}

/// Max-norm; NaN if any entry is NaN (`f64::max` drops NaN, which made a NaN
/// residual look converged).
pub fn max_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| if x.is_nan() || m.is_nan() { f64::NAN } else { m.max(x.abs()) })
}
/// 2-norm.
pub fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    #[test]
    fn max_norm_propagates_nan() {
        assert_eq!(super::max_norm(&[1.0, -3.0, 2.0]), 3.0);
        assert!(super::max_norm(&[1.0, f64::NAN, 2.0]).is_nan());
        assert!(super::max_norm(&[f64::NAN]).is_nan());
        assert_eq!(super::max_norm(&[f64::NEG_INFINITY, 1.0]), f64::INFINITY);
    }
}
