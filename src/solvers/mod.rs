//! Solvers: they know only the assembled system.
//!
//! A [`crate::system::System`] is r(q, dq/dt; t) = 0 on n free unknowns, with
//! K = dr/dq and C = dr/d(dq/dt) on one fixed sparsity pattern. Newton
//! (`newton`), time stepping (`time`), the eigen solver (`eigen`: J x = lambda M x
//! with J = -K, M = C at a steady state) and continuation (`continuation`) are
//! written against this trait (and [`crate::system::Parametric`]) only.

pub mod continuation;
pub mod eigen;
pub mod homotopy;
pub mod jacobian_check;
pub mod linear;
pub mod memory;
pub mod multifrontal;
pub mod newton;
pub mod normal_form;
pub mod onset;
pub mod time;
pub mod track;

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
