//! The assembled system: the one interface between the models, which build
//! it, and the solvers, which see nothing else.
//!
//! A [`System`] is r(q, dq/dt; t) = 0 on n free unknowns q, with
//! K = dr/dq and C = dr/d(dq/dt) assembled on one fixed sparsity pattern
//! (the stability problem: J = -K, M = C, J x = lambda M x). A
//! [`Parametric`] system has one continuation parameter p (Re, a mean
//! velocity U, or a load factor): r(q, 0; p) = 0 is continued in p.

use crate::assembly::{Assembled, Products, Want};
use crate::elements::jet::Jet;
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
    /// Products with K and C at (q, qdot; t) ([`Products`]): K x_q + C x_qd for
    /// each forward direction, (K^T y, C^T y) for each adjoint vector. The
    /// default assembles K and C; systems built on one assembler form the
    /// products element by element without them.
    fn products(&self, t: f64, q: &[f64], qdot: &[f64], forward: &[(&[f64], &[f64])], adjoint: &[&[f64]]) -> Result<Products> {
        let mut a = Assembled::default();
        self.assemble(t, q, qdot, Want::MATRICES, &mut a)?;
        Ok(Products::of_matrices(self.pattern(), &a.k, &a.c, forward, adjoint))
    }
    /// r in Taylor-jet arithmetic at a jet state ([`crate::elements::jet`]):
    /// exact second and third directional derivatives. None (the default) when
    /// the system's kernels have no jet residual.
    fn residual_jets(&self, _t: f64, _q: &[Jet], _qdot: &[Jet]) -> Result<Option<Vec<Jet>>> {
        Ok(None)
    }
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
    /// The unit of field f in error-controlled steps, or None when its local
    /// error does not count. Fields of one unit share one scale (the largest
    /// |q_i| over their differential unknowns), so that a field that is small
    /// now (a structure near rest) is not held to a tolerance relative to its
    /// own tiny values when it is the same physical quantity as another (the
    /// fluid velocity, which it equals on the interface). Default: each field
    /// its own unit.
    fn error_unit(&self, field: usize) -> Option<usize> {
        Some(field)
    }
}

/// A system with one continuation parameter.
pub trait Parametric: System {
    fn parameter(&self) -> f64;
    fn set_parameter(&mut self, p: f64);
    fn parameter_name(&self) -> &'static str {
        "Re"
    }
}

/// `impl System for $ty` by handing n_dofs, pattern, assemble, products, residual_jets, algebraic,
/// field_names and dof_field to its field `$field` (itself a [`System`]);
/// the diagnostics (`diagnose`, `inadmissible`, `error_unit`) keep the
/// trait's defaults.
macro_rules! delegate_system {
    ($ty:ty, $field:ident) => {
        impl $crate::system::System for $ty {
            fn n_dofs(&self) -> usize {
                $crate::system::System::n_dofs(&self.$field)
            }
            fn pattern(&self) -> &faer::sparse::SymbolicSparseColMat<usize> {
                $crate::system::System::pattern(&self.$field)
            }
            fn assemble(
                &self,
                t: f64,
                q: &[f64],
                qdot: &[f64],
                want: $crate::assembly::Want,
                out: &mut $crate::assembly::Assembled,
            ) -> $crate::error::Result<()> {
                $crate::system::System::assemble(&self.$field, t, q, qdot, want, out)
            }
            fn products(
                &self,
                t: f64,
                q: &[f64],
                qdot: &[f64],
                forward: &[(&[f64], &[f64])],
                adjoint: &[&[f64]],
            ) -> $crate::error::Result<$crate::assembly::Products> {
                $crate::system::System::products(&self.$field, t, q, qdot, forward, adjoint)
            }
            fn residual_jets(
                &self,
                t: f64,
                q: &[$crate::elements::jet::Jet],
                qdot: &[$crate::elements::jet::Jet],
            ) -> $crate::error::Result<Option<Vec<$crate::elements::jet::Jet>>> {
                $crate::system::System::residual_jets(&self.$field, t, q, qdot)
            }
            fn algebraic(&self) -> &[bool] {
                $crate::system::System::algebraic(&self.$field)
            }
            fn field_names(&self) -> Vec<&'static str> {
                $crate::system::System::field_names(&self.$field)
            }
            fn dof_field(&self, j: usize) -> usize {
                $crate::system::System::dof_field(&self.$field, j)
            }
        }
    };
}
pub(crate) use delegate_system;

/// `impl System for $ty` for a model built on one assembler: n_dofs, pattern,
/// assemble, products and algebraic hand over to the assembler `asm` with the
/// model's kernels and its offsets at time `t` (expressions in the model `m`);
/// the block after them holds the model's own methods (field_names,
/// dof_field, diagnostics).
macro_rules! system_on_assembler {
    ($ty:ty, |$m:ident, $t:ident| { asm: $asm:expr, kernels: $kernels:expr, offsets: $offsets:expr $(,)? }, { $($rest:tt)* }) => {
        impl $crate::system::System for $ty {
            fn n_dofs(&self) -> usize {
                let $m = self;
                $asm.n()
            }
            fn pattern(&self) -> &faer::sparse::SymbolicSparseColMat<usize> {
                let $m = self;
                $asm.pattern()
            }
            fn assemble(
                &self,
                $t: f64,
                q: &[f64],
                qdot: &[f64],
                want: $crate::assembly::Want,
                out: &mut $crate::assembly::Assembled,
            ) -> $crate::error::Result<()> {
                let $m = self;
                let _ = $t;
                $asm.assemble(&$kernels, &$offsets, q, qdot, want, out)
            }
            fn products(
                &self,
                $t: f64,
                q: &[f64],
                qdot: &[f64],
                forward: &[(&[f64], &[f64])],
                adjoint: &[&[f64]],
            ) -> $crate::error::Result<$crate::assembly::Products> {
                let $m = self;
                let _ = $t;
                $asm.products(&$kernels, &$offsets, q, qdot, forward, adjoint)
            }
            fn residual_jets(
                &self,
                $t: f64,
                q: &[$crate::elements::jet::Jet],
                qdot: &[$crate::elements::jet::Jet],
            ) -> $crate::error::Result<Option<Vec<$crate::elements::jet::Jet>>> {
                let $m = self;
                let _ = $t;
                $asm.residual_jets(&$kernels, &$offsets, q, qdot)
            }
            fn algebraic(&self) -> &[bool] {
                let $m = self;
                $asm.map.algebraic()
            }
            $($rest)*
        }
    };
}
pub(crate) use system_on_assembler;
