//! The toy test systems shared by the solver tests: one element kernel K on a
//! single block of raw dofs, assembled into a `System`
//!
//!   R(q, qdot) = sum_e r_e(q_e, qdot_e),   J = dR/dq,   M = -dR/d(qdot),
//!
//! with no constraints (every dof free). A kernel that carries a parameter p
//! (`ParamKernel`) makes the system `Parametric`, for continuation, tracking
//! and the onset Newton. Each test file states its own kernel and answer.
//! [`cli`] runs the binary.

#![allow(dead_code)]

pub mod cli;

use faer::sparse::SymbolicSparseColMat;
use velum::assembly::{Assembled, Assembler, BlockConn, DofMapBuilder, Offsets, Want};
use velum::elements::jet::Jet;
use velum::elements::kernel::Kernel;
use velum::system::Parametric;
use velum::system::System;

/// A kernel with a parameter p the system is continued in.
pub trait ParamKernel {
    fn p(&self) -> f64;
    fn set_p(&mut self, p: f64);
    /// The parameter's name in messages (the library's default, "Re", unless overridden).
    fn p_name(&self) -> &'static str {
        "Re"
    }
}

/// Kernel `k` on `n_dofs` raw dofs, elements of `k.n_local()` consecutive dofs.
pub struct Toy<K> {
    pub k: K,
    asm: Assembler,
    off: Offsets,
}

impl<K: Kernel> Toy<K> {
    pub fn new(k: K, n_dofs: usize) -> Toy<K> {
        let map = DofMapBuilder::new(n_dofs).build().unwrap();
        let asm = Assembler::new(map, vec![BlockConn { n_local: k.n_local(), raw: (0..n_dofs).collect() }]).unwrap();
        let off = Offsets::from_map(&asm.map);
        Toy { k, asm, off }
    }
}

impl<K: Kernel> System for Toy<K> {
    fn n_dofs(&self) -> usize {
        self.asm.n()
    }
    fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.asm.pattern()
    }
    fn assemble(&self, _t: f64, q: &[f64], qd: &[f64], w: Want, out: &mut Assembled) -> velum::Result<()> {
        self.asm.assemble(&[&self.k], &self.off, q, qd, w, out)
    }
    fn residual_jets(&self, _t: f64, q: &[Jet], qd: &[Jet]) -> velum::Result<Option<Vec<Jet>>> {
        self.asm.residual_jets(&[&self.k], &self.off, q, qd)
    }
    fn algebraic(&self) -> &[bool] {
        self.asm.map.algebraic()
    }
}

impl<K: Kernel + ParamKernel> Parametric for Toy<K> {
    fn parameter(&self) -> f64 {
        self.k.p()
    }
    fn set_parameter(&mut self, p: f64) {
        self.k.set_p(p);
    }
    fn parameter_name(&self) -> &'static str {
        self.k.p_name()
    }
}
