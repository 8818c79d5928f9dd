//! Assembly: raw degrees of freedom, affine constraints, sparsity pattern and
//! parallel scatter of element contributions.
//!
//! Every nodal quantity of every field is a *raw* dof. Raw dofs are related to
//! the *free* unknowns q (the ones Newton and the eigen solver see) by an
//! affine trial map and a linear test map (deal.II's AffineConstraints idea):
//!
//!   q_raw[a]      = sum_j T[a, j] q[j] + b[a](t)        (trial: values)
//!   dq_raw[a]/dt  = sum_j T[a, j] dq[j]/dt + db[a]/dt
//!   R[j]         += sum_a S[a, j] r_raw[a]                (test: equations)
//!
//! A free raw dof has T = S = identity on its own unknown. A Dirichlet dof has
//! T = 0, b = value, S = 0 (its equation is dropped). A periodic slave has
//! T = S = identity onto its master. A fluid node position placed by the
//! algebraic node update has T = dX/dq_structure and S = 0; a fluid velocity on
//! the plate (no slip) has T = St * (structure velocity interpolation) and S =
//! (fluid-to-structure load scale) * (structure test function), which makes the
//! fluid traction enter the structural equations in its weak, residual-based
//! form (its scale, e.g. the FSI parameter Q, is a runtime group scale so that
//! continuation can change it). Because T and S are constant, the global Jacobian is exactly
//! K = S^T K_e T summed over elements, including all coupling and shape
//! derivative blocks.
//!
//! The assembler knows nothing of physics: it receives kernels
//! (`crate::elements::kernel::Kernel`) and the raw dofs of each element.

use crate::elements::jet::{Jet, Scalar};
use crate::elements::kernel::{ElemOut, Kernel};
use crate::error::{Result, VelumError};
use faer::sparse::SymbolicSparseColMat;
use rayon::prelude::*;

/// Builder of a [`DofMap`].
#[derive(Debug, Clone)]
pub struct DofMapBuilder {
    n_raw: usize,
    kind: Vec<RawKind>,
    algebraic: Vec<bool>,
}

#[derive(Debug, Clone)]
enum RawKind {
    Free,
    /// trial combination of other raw dofs + offset, test combination onto raw dofs
    Constrained {
        trial: Vec<(usize, f64)>,
        offset: f64,
        test: Vec<(usize, f64)>,
        group: u8,
    },
}

/// Number of test-scale groups (group 0 is always scale 1).
pub(crate) const N_GROUPS: usize = 8;

impl DofMapBuilder {
    /// All `n_raw` raw dofs start free.
    pub fn new(n_raw: usize) -> Self {
        DofMapBuilder { n_raw, kind: vec![RawKind::Free; n_raw], algebraic: vec![false; n_raw] }
    }
    pub fn n_raw(&self) -> usize {
        self.n_raw
    }
    /// Dirichlet: raw dof `a` takes the (time-independent part of the) value `v`; its equation is dropped.
    pub fn fix(&mut self, a: usize, v: f64) {
        self.kind[a] = RawKind::Constrained { trial: vec![], offset: v, test: vec![], group: 0 };
    }
    /// General affine constraint: value = sum c * raw[m] + offset; residual row
    /// distributed as sum s * (row of raw[m']).
    pub(crate) fn constrain(&mut self, a: usize, trial: Vec<(usize, f64)>, offset: f64, test: Vec<(usize, f64)>) {
        self.kind[a] = RawKind::Constrained { trial, offset, test, group: 0 };
    }
    /// As [`DofMapBuilder::constrain`], with the test coefficients multiplied at
    /// assembly time by the runtime scale of `group` (1..N_GROUPS; see
    /// [`Assembler::set_group_scale`]). Used for parameter-dependent coupling
    /// weights such as the FSI parameter Q.
    pub(crate) fn constrain_grouped(&mut self, a: usize, trial: Vec<(usize, f64)>, offset: f64, test: Vec<(usize, f64)>, group: u8) {
        self.kind[a] = RawKind::Constrained { trial, offset, test, group };
    }
    /// Periodic / identity link: raw dof `a` is the same unknown as raw dof `m`.
    pub(crate) fn link(&mut self, a: usize, m: usize) {
        self.constrain(a, vec![(m, 1.0)], 0.0, vec![(m, 1.0)]);
    }
    /// Mark raw dof `a` as algebraic (its rate never appears: pressures).
    pub(crate) fn set_algebraic(&mut self, a: usize, alg: bool) {
        self.algebraic[a] = alg;
    }
    pub fn is_constrained(&self, a: usize) -> bool {
        matches!(self.kind[a], RawKind::Constrained { .. })
    }

    /// Number the free raw dofs and resolve chains of constraints.
    pub fn build(self) -> Result<DofMap> {
        let n_raw = self.n_raw;
        let mut free_of_raw = vec![usize::MAX; n_raw];
        let mut raw_of_free = Vec::new();
        for a in 0..n_raw {
            if let RawKind::Free = self.kind[a] {
                free_of_raw[a] = raw_of_free.len();
                raw_of_free.push(a);
            }
        }
        // Resolve trial / test maps to free unknowns (chains allowed, cycles rejected).
        #[allow(clippy::too_many_arguments)]
        fn resolve(
            kind: &[RawKind],
            free_of_raw: &[usize],
            a: usize,
            coef: f64,
            depth: usize,
            trial: bool,
            acc: &mut Vec<(usize, f64)>,
            off: &mut f64,
            grp: &mut u8,
        ) -> Result<()> {
            if depth > 16 {
                return Err(VelumError::solver("dof map", format!("constraint chain too deep at raw dof {a} (cycle?)")));
            }
            match &kind[a] {
                RawKind::Free => acc.push((free_of_raw[a], coef)),
                RawKind::Constrained { trial: t, offset, test, group } => {
                    let list = if trial { t } else { test };
                    if trial {
                        *off += coef * offset;
                    }
                    if *group != 0 {
                        if *grp != 0 && *grp != *group {
                            return Err(VelumError::solver("dof map", format!("raw dof {a}: chained test groups {} and {group}", *grp)));
                        }
                        *grp = *group;
                    }
                    for &(m, c) in list {
                        resolve(kind, free_of_raw, m, coef * c, depth + 1, trial, acc, off, grp)?;
                    }
                }
            }
            Ok(())
        }
        let mut t_ptr = vec![0usize];
        let mut t_idx = Vec::new();
        let mut t_val = Vec::new();
        let mut s_ptr = vec![0usize];
        let mut s_idx = Vec::new();
        let mut s_val = Vec::new();
        let mut s_grp = Vec::new();
        let mut offset = vec![0.0; n_raw];
        for a in 0..n_raw {
            let mut acc = Vec::new();
            let mut off = 0.0;
            let mut g0 = 0u8;
            resolve(&self.kind, &free_of_raw, a, 1.0, 0, true, &mut acc, &mut off, &mut g0)?;
            merge(&mut acc);
            for (j, c) in acc {
                t_idx.push(j);
                t_val.push(c);
            }
            t_ptr.push(t_idx.len());
            offset[a] = off;
            let mut acc = Vec::new();
            let mut dummy = 0.0;
            let mut grp = 0u8;
            resolve(&self.kind, &free_of_raw, a, 1.0, 0, false, &mut acc, &mut dummy, &mut grp)?;
            if grp as usize >= N_GROUPS {
                return Err(VelumError::solver("dof map", format!("raw dof {a}: test group {grp} >= {N_GROUPS}")));
            }
            merge(&mut acc);
            for (j, c) in acc {
                s_idx.push(j);
                s_val.push(c);
                s_grp.push(grp);
            }
            s_ptr.push(s_idx.len());
        }
        let n_free = raw_of_free.len();
        // An unknown is algebraic when every raw dof it feeds (by trial) is algebraic.
        let mut alg = vec![true; n_free];
        let mut touched = vec![false; n_free];
        for a in 0..n_raw {
            for k in t_ptr[a]..t_ptr[a + 1] {
                let j = t_idx[k];
                touched[j] = true;
                if !self.algebraic[a] {
                    alg[j] = false;
                }
            }
        }
        for j in 0..n_free {
            if !touched[j] {
                alg[j] = true;
            }
        }
        Ok(DofMap { n_raw, n_free, raw_of_free, free_of_raw, t_ptr, t_idx, t_val, s_ptr, s_idx, s_val, s_grp, offset, algebraic: alg })
    }
}

fn merge(acc: &mut Vec<(usize, f64)>) {
    acc.sort_by_key(|p| p.0);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(acc.len());
    for &(j, c) in acc.iter() {
        if let Some(last) = out.last_mut() {
            if last.0 == j {
                last.1 += c;
                continue;
            }
        }
        out.push((j, c));
    }
    out.retain(|p| p.1 != 0.0);
    *acc = out;
}

/// The resolved map between raw dofs and free unknowns.
#[derive(Debug, Clone)]
pub struct DofMap {
    pub n_raw: usize,
    pub n_free: usize,
    raw_of_free: Vec<usize>,
    free_of_raw: Vec<usize>,
    t_ptr: Vec<usize>,
    t_idx: Vec<usize>,
    t_val: Vec<f64>,
    s_ptr: Vec<usize>,
    s_idx: Vec<usize>,
    s_val: Vec<f64>,
    s_grp: Vec<u8>,
    offset: Vec<f64>,
    algebraic: Vec<bool>,
}

impl DofMap {
    /// Trial expansion of raw dof `a`: (free index, coefficient) pairs.
    pub(crate) fn trial(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        (self.t_ptr[a]..self.t_ptr[a + 1]).map(move |k| (self.t_idx[k], self.t_val[k]))
    }
    /// Test expansion of raw dof `a` (coefficients before group scaling).
    pub fn test(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        (self.s_ptr[a]..self.s_ptr[a + 1]).map(move |k| (self.s_idx[k], self.s_val[k]))
    }
    /// Test expansion of raw dof `a` with the group of each entry.
    pub(crate) fn test_grouped(&self, a: usize) -> impl Iterator<Item = (usize, f64, u8)> + '_ {
        (self.s_ptr[a]..self.s_ptr[a + 1]).map(move |k| (self.s_idx[k], self.s_val[k], self.s_grp[k]))
    }
    /// Constant offset b[a] (Dirichlet values etc.) as built.
    pub fn base_offset(&self) -> &[f64] {
        &self.offset
    }
    /// Free index of raw dof `a`, if it is free.
    pub(crate) fn free_index(&self, a: usize) -> Option<usize> {
        let j = self.free_of_raw[a];
        (j != usize::MAX).then_some(j)
    }
    /// Raw dof behind free unknown `j`.
    pub(crate) fn raw_index(&self, j: usize) -> usize {
        self.raw_of_free[j]
    }
    /// Algebraic flags of the free unknowns.
    pub fn algebraic(&self) -> &[bool] {
        &self.algebraic
    }
    /// Raw values from free values and an offset vector (`offsets` = None: the built ones).
    pub(crate) fn expand(&self, q: &[f64], offsets: Option<&[f64]>) -> Vec<f64> {
        let off = offsets.unwrap_or(&self.offset);
        (0..self.n_raw).map(|a| off[a] + self.trial(a).map(|(j, c)| c * q[j]).sum::<f64>()).collect()
    }
    /// Free values read off a raw vector (constrained raw values are ignored).
    pub fn restrict(&self, raw: &[f64]) -> Vec<f64> {
        self.raw_of_free.iter().map(|&a| raw[a]).collect()
    }
}

/// Offsets (values and rates of b(t)) for all raw dofs, for one assembly.
#[derive(Debug, Clone)]
pub struct Offsets {
    pub value: Vec<f64>,
    pub rate: Vec<f64>,
}

impl Offsets {
    /// The built (time-independent) offsets with zero rates.
    pub fn from_map(map: &DofMap) -> Self {
        Offsets { value: map.offset.clone(), rate: vec![0.0; map.n_raw] }
    }
}

/// What an assembly call computes.
#[derive(Debug, Clone, Copy)]
pub struct Want {
    pub residual: bool,
    /// K = dr/dq
    pub jacobian: bool,
    /// C = dr/d(dq/dt)
    pub mass: bool,
}

impl Want {
    pub const RESIDUAL: Want = Want { residual: true, jacobian: false, mass: false };
    pub const ALL: Want = Want { residual: true, jacobian: true, mass: true };
    pub const MATRICES: Want = Want { residual: false, jacobian: true, mass: true };
}

/// Assembled residual and matrices (values on the assembler's pattern).
#[derive(Debug, Clone, Default)]
pub struct Assembled {
    pub r: Vec<f64>,
    pub k: Vec<f64>,
    pub c: Vec<f64>,
}

/// Products with K and C at one state without the matrices
/// ([`Assembler::products`], [`crate::system::System::products`]).
#[derive(Debug, Clone, Default)]
pub struct Products {
    /// K x_q + C x_qd for each forward direction (x_q, x_qd).
    pub forward: Vec<Vec<f64>>,
    /// (K^T y, C^T y) for each adjoint vector y.
    pub adjoint: Vec<(Vec<f64>, Vec<f64>)>,
}

impl Products {
    /// The products from assembled K and C on `pattern`.
    pub fn of_matrices(
        pattern: &SymbolicSparseColMat<usize>,
        k: &[f64],
        c: &[f64],
        forward: &[(&[f64], &[f64])],
        adjoint: &[&[f64]],
    ) -> Self {
        let cp = pattern.col_ptr();
        let ri = pattern.row_idx();
        let n = pattern.nrows();
        let fw = forward
            .iter()
            .map(|(xq, xd)| {
                let mut y = vec![0.0; n];
                for j in 0..pattern.ncols() {
                    for p in cp[j]..cp[j + 1] {
                        y[ri[p]] += k[p] * xq[j] + c[p] * xd[j];
                    }
                }
                y
            })
            .collect();
        let ad = adjoint
            .iter()
            .map(|y| {
                let mut ky = vec![0.0; pattern.ncols()];
                let mut cy = vec![0.0; pattern.ncols()];
                for j in 0..pattern.ncols() {
                    for p in cp[j]..cp[j + 1] {
                        ky[j] += k[p] * y[ri[p]];
                        cy[j] += c[p] * y[ri[p]];
                    }
                }
                (ky, cy)
            })
            .collect();
        Products { forward: fw, adjoint: ad }
    }

    fn zeros(n: usize, nf: usize, na: usize) -> Self {
        Products { forward: vec![vec![0.0; n]; nf], adjoint: vec![(vec![0.0; n], vec![0.0; n]); na] }
    }

    fn add(&mut self, o: &Products) {
        for (a, b) in self.forward.iter_mut().zip(&o.forward) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        for ((ak, ac), (bk, bc)) in self.adjoint.iter_mut().zip(&o.adjoint) {
            ak.iter_mut().zip(bk).for_each(|(x, y)| *x += y);
            ac.iter_mut().zip(bc).for_each(|(x, y)| *x += y);
        }
    }
}

/// Per-element scatter plan.
#[derive(Debug, Clone)]
struct ElemPlan {
    /// free unknowns touched by the trial map (columns)
    cols: Vec<u32>,
    /// free unknowns touched by the test map (rows)
    rows: Vec<u32>,
    /// per local dof j: range into t_entries
    t_ptr: Vec<u32>,
    t_entries: Vec<(u32, f64)>, // (index into cols, coef)
    s_ptr: Vec<u32>,
    s_entries: Vec<(u32, f64, u8)>, // (index into rows, coef, group)
    /// positions of (rows[r], cols[c]) in the value array, column-major
    /// (pos[c n_r + r]): a column's rows are sorted, so the writes of one column
    /// go to nearby entries of the value array
    pos: Vec<u32>,
}

impl ElemPlan {
    /// The element's raw values and rates from the free ones: q_raw = T q + b
    /// (in f64 or in Taylor jets).
    fn gather<T: Scalar>(&self, raw: &[usize], offsets: &Offsets, q: &[T], qdot: &[T], ql: &mut Vec<T>, vl: &mut Vec<T>) {
        ql.clear();
        vl.clear();
        for (j, &a) in raw.iter().enumerate() {
            let mut v = T::cst(offsets.value[a]);
            let mut w = T::cst(offsets.rate[a]);
            for &(ci, c) in &self.t_entries[self.t_ptr[j] as usize..self.t_ptr[j + 1] as usize] {
                let col = self.cols[ci as usize] as usize;
                v += q[col] * c;
                w += qdot[col] * c;
            }
            ql.push(v);
            vl.push(w);
        }
    }
}

/// One block of elements sharing a kernel.
#[derive(Debug, Clone)]
pub struct BlockConn {
    /// n_local of the block's kernel
    pub n_local: usize,
    /// raw dofs of every element, flattened (n_elem * n_local)
    pub raw: Vec<usize>,
}

impl BlockConn {
    pub(crate) fn n_elem(&self) -> usize {
        self.raw.len().checked_div(self.n_local).unwrap_or(0)
    }
}

/// The assembler: pattern + per-element plans. Build once per mesh.
#[derive(Debug)]
pub struct Assembler {
    pub map: DofMap,
    blocks: Vec<BlockConn>,
    plans: Vec<Vec<ElemPlan>>,
    pattern: SymbolicSparseColMat<usize>,
    group_scale: [f64; N_GROUPS],
}

impl Assembler {
    /// Build the sparsity pattern (diagonal always included) and scatter plans.
    pub fn new(map: DofMap, blocks: Vec<BlockConn>) -> Result<Self> {
        let n = map.n_free;
        for (b, blk) in blocks.iter().enumerate() {
            if blk.n_local > 0 && blk.raw.len() % blk.n_local != 0 {
                return Err(VelumError::solver("assembly", format!("block {b}: connectivity length not a multiple of n_local")));
            }
            if let Some(&a) = blk.raw.iter().find(|&&a| a >= map.n_raw) {
                return Err(VelumError::solver("assembly", format!("block {b}: raw dof {a} out of range")));
            }
        }
        // per element: cols, rows
        let mut plans: Vec<Vec<ElemPlan>> = blocks
            .par_iter()
            .map(|blk| {
                (0..blk.n_elem())
                    .map(|e| {
                        let raw = &blk.raw[e * blk.n_local..(e + 1) * blk.n_local];
                        let mut cols: Vec<u32> = raw.iter().flat_map(|&a| map.trial(a).map(|(j, _)| j as u32)).collect();
                        cols.sort_unstable();
                        cols.dedup();
                        let mut rows: Vec<u32> = raw.iter().flat_map(|&a| map.test(a).map(|(j, _)| j as u32)).collect();
                        rows.sort_unstable();
                        rows.dedup();
                        let mut t_ptr = vec![0u32];
                        let mut t_entries = Vec::new();
                        let mut s_ptr = vec![0u32];
                        let mut s_entries = Vec::new();
                        for &a in raw {
                            for (j, c) in map.trial(a) {
                                let ci = cols.binary_search(&(j as u32)).unwrap() as u32;
                                t_entries.push((ci, c));
                            }
                            t_ptr.push(t_entries.len() as u32);
                            for (j, c, g) in map.test_grouped(a) {
                                let ri = rows.binary_search(&(j as u32)).unwrap() as u32;
                                s_entries.push((ri, c, g));
                            }
                            s_ptr.push(s_entries.len() as u32);
                        }
                        ElemPlan { cols, rows, t_ptr, t_entries, s_ptr, s_entries, pos: Vec::new() }
                    })
                    .collect()
            })
            .collect();
        // column sets
        let mut colsets: Vec<Vec<u32>> = (0..n).map(|j| vec![j as u32]).collect();
        for bp in &plans {
            for p in bp {
                for &c in &p.cols {
                    let cs = &mut colsets[c as usize];
                    cs.extend_from_slice(&p.rows);
                }
            }
        }
        colsets.par_iter_mut().for_each(|cs| {
            cs.sort_unstable();
            cs.dedup();
        });
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0usize);
        let mut row_idx = Vec::new();
        for cs in &colsets {
            row_idx.extend(cs.iter().map(|&r| r as usize));
            col_ptr.push(row_idx.len());
        }
        drop(colsets);
        if row_idx.len() > u32::MAX as usize {
            return Err(VelumError::solver("assembly", "more than 2^32 nonzeros"));
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        {
            let cp = pattern.col_ptr();
            let ri = pattern.row_idx();
            plans.par_iter_mut().for_each(|bp| {
                for p in bp.iter_mut() {
                    let nr = p.rows.len();
                    let nc = p.cols.len();
                    let mut pos = vec![0u32; nr * nc];
                    for (ci, &c) in p.cols.iter().enumerate() {
                        let col = &ri[cp[c as usize]..cp[c as usize + 1]];
                        for (rr, &r) in p.rows.iter().enumerate() {
                            let k = col.binary_search(&(r as usize)).unwrap();
                            pos[ci * nr + rr] = (cp[c as usize] + k) as u32;
                        }
                    }
                    p.pos = pos;
                }
            });
        }
        Ok(Assembler { map, blocks, plans, pattern, group_scale: [1.0; N_GROUPS] })
    }

    pub fn n(&self) -> usize {
        self.map.n_free
    }
    /// Runtime scale of the test coefficients of `group` (group 0 stays 1).
    pub(crate) fn set_group_scale(&mut self, group: u8, scale: f64) {
        if group != 0 && (group as usize) < N_GROUPS {
            self.group_scale[group as usize] = scale;
        }
    }
    pub fn group_scale(&self, group: u8) -> f64 {
        self.group_scale[group as usize]
    }
    pub fn nnz(&self) -> usize {
        self.pattern.row_idx().len()
    }
    pub fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    pub fn blocks(&self) -> &[BlockConn] {
        &self.blocks
    }

    /// Assemble the residual and/or matrices. `kernels[b]` evaluates block `b`.
    pub fn assemble(
        &self,
        kernels: &[&dyn Kernel],
        offsets: &Offsets,
        q: &[f64],
        qdot: &[f64],
        want: Want,
        out: &mut Assembled,
    ) -> Result<()> {
        let n = self.n();
        let nnz = self.nnz();
        if kernels.len() != self.blocks.len() {
            return Err(VelumError::solver("assembly", format!("{} kernels for {} blocks", kernels.len(), self.blocks.len())));
        }
        if q.len() != n || qdot.len() != n {
            return Err(VelumError::solver("assembly", format!("state has length {} / {}, expected {n}", q.len(), qdot.len())));
        }
        for (b, (k, blk)) in kernels.iter().zip(&self.blocks).enumerate() {
            if k.n_local() != blk.n_local {
                return Err(VelumError::solver(
                    "assembly",
                    format!("kernel {} of block {b} has n_local {} != {}", k.name(), k.n_local(), blk.n_local),
                ));
            }
        }
        let want_mats = want.jacobian || want.mass;
        let (nthreads, items) = self.work_items();
        let make = || Assembled {
            r: if want.residual { vec![0.0; n] } else { Vec::new() },
            k: if want.jacobian { vec![0.0; nnz] } else { Vec::new() },
            c: if want.mass { vec![0.0; nnz] } else { Vec::new() },
        };
        // small problems: one part (thread start-up costs more than it saves)
        let work: usize = self.blocks.iter().map(|b| b.n_elem() * b.n_local * b.n_local).sum();
        let nparts = if work < 400_000 { 1 } else { nthreads.min(items.len().max(1)) };
        let per = items.len().div_ceil(nparts.max(1)).max(1);
        let parts: Vec<Assembled> = items
            .par_chunks(per)
            .map(|its| {
                let mut acc = make();
                let mut eo = ElemOut::default();
                let mut ql = Vec::new();
                let mut vl = Vec::new();
                let mut tmp = Vec::new();
                let mut g = Vec::new();
                for &(b, s, e) in its {
                    let blk = &self.blocks[b];
                    let kern = kernels[b];
                    let nl = blk.n_local;
                    for el in s..e {
                        let plan = &self.plans[b][el];
                        let raw = &blk.raw[el * nl..(el + 1) * nl];
                        plan.gather(raw, offsets, q, qdot, &mut ql, &mut vl);
                        eo.reset(nl, want_mats);
                        kern.eval(el, &ql, &vl, &mut eo);
                        if want.residual {
                            for i in 0..nl {
                                let ri = eo.r[i];
                                if ri == 0.0 {
                                    continue;
                                }
                                for &(rr, s, g) in &plan.s_entries[plan.s_ptr[i] as usize..plan.s_ptr[i + 1] as usize] {
                                    acc.r[plan.rows[rr as usize] as usize] += s * self.group_scale[g as usize] * ri;
                                }
                            }
                        }
                        if want.jacobian {
                            scatter_matrix(plan, nl, &eo.k, &self.group_scale, &mut tmp, &mut g, &mut acc.k);
                        }
                        if want.mass {
                            scatter_matrix(plan, nl, &eo.c, &self.group_scale, &mut tmp, &mut g, &mut acc.c);
                        }
                    }
                }
                acc
            })
            .collect();
        // reduce
        let mut parts = parts.into_iter();
        let mut first = parts.next().unwrap_or_else(make);
        for p in parts {
            add_into(&mut first.r, &p.r);
            add_into(&mut first.k, &p.k);
            add_into(&mut first.c, &p.c);
        }
        *out = first;
        Ok(())
    }
}

impl Assembler {
    /// The threads and the work items of a parallel pass over the elements:
    /// (block, first element, end) chunks, about four per thread.
    fn work_items(&self) -> (usize, Vec<(usize, usize, usize)>) {
        let nthreads = rayon::current_num_threads().max(1);
        let total: usize = self.blocks.iter().map(|b| b.n_elem()).sum();
        let chunk = (total / (4 * nthreads)).max(64);
        let mut items = Vec::new();
        for (b, blk) in self.blocks.iter().enumerate() {
            let ne = blk.n_elem();
            let mut s = 0;
            while s < ne {
                let e = (s + chunk).min(ne);
                items.push((b, s, e));
                s = e;
            }
        }
        (nthreads, items)
    }

    /// K x_q + C x_qd for each forward direction and (K^T y, C^T y) for each
    /// adjoint vector at (q, qdot), element by element (K = sum_e S^T K_e T,
    /// so K x = sum_e S^T K_e (T x) and K^T y = sum_e T^T K_e^T (S y)): the
    /// kernels are evaluated as for [`Assembler::assemble`], the matrices are
    /// not formed.
    pub fn products(
        &self,
        kernels: &[&dyn Kernel],
        offsets: &Offsets,
        q: &[f64],
        qdot: &[f64],
        forward: &[(&[f64], &[f64])],
        adjoint: &[&[f64]],
    ) -> Result<Products> {
        let n = self.n();
        if kernels.len() != self.blocks.len() || q.len() != n || qdot.len() != n {
            return Err(VelumError::solver("assembly", "products: kernels or state do not match the assembler"));
        }
        if forward.iter().any(|(a, b)| a.len() != n || b.len() != n) || adjoint.iter().any(|y| y.len() != n) {
            return Err(VelumError::solver("assembly", "products: a vector does not match the system size"));
        }
        let (nthreads, items) = self.work_items();
        let per = items.len().div_ceil(nthreads.min(items.len().max(1))).max(1);
        let (nf, na) = (forward.len(), adjoint.len());
        let parts: Vec<Products> = items
            .par_chunks(per)
            .map(|its| {
                let mut acc = Products::zeros(n, nf, na);
                let mut eo = ElemOut::default();
                let (mut ql, mut vl, mut xl, mut xdl, mut yl, mut t) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
                for &(b, s, e) in its {
                    let blk = &self.blocks[b];
                    let nl = blk.n_local;
                    for el in s..e {
                        let plan = &self.plans[b][el];
                        let raw = &blk.raw[el * nl..(el + 1) * nl];
                        let trial = |j: usize| &plan.t_entries[plan.t_ptr[j] as usize..plan.t_ptr[j + 1] as usize];
                        let test = |i: usize| &plan.s_entries[plan.s_ptr[i] as usize..plan.s_ptr[i + 1] as usize];
                        plan.gather(raw, offsets, q, qdot, &mut ql, &mut vl);
                        eo.reset(nl, true);
                        kernels[b].eval(el, &ql, &vl, &mut eo);
                        for (f, (xq, xd)) in forward.iter().enumerate() {
                            xl.clear();
                            xdl.clear();
                            for j in 0..nl {
                                let (mut v, mut w) = (0.0, 0.0);
                                for &(ci, c) in trial(j) {
                                    let col = plan.cols[ci as usize] as usize;
                                    v += c * xq[col];
                                    w += c * xd[col];
                                }
                                xl.push(v);
                                xdl.push(w);
                            }
                            for i in 0..nl {
                                let ts = test(i);
                                if ts.is_empty() {
                                    continue;
                                }
                                let (kr, cr) = (&eo.k[i * nl..(i + 1) * nl], &eo.c[i * nl..(i + 1) * nl]);
                                let mut yi = 0.0;
                                for j in 0..nl {
                                    yi += kr[j] * xl[j] + cr[j] * xdl[j];
                                }
                                for &(rr, s, g) in ts {
                                    acc.forward[f][plan.rows[rr as usize] as usize] += s * self.group_scale[g as usize] * yi;
                                }
                            }
                        }
                        for (a, y) in adjoint.iter().enumerate() {
                            yl.clear();
                            for i in 0..nl {
                                let mut v = 0.0;
                                for &(rr, s, g) in test(i) {
                                    v += s * self.group_scale[g as usize] * y[plan.rows[rr as usize] as usize];
                                }
                                yl.push(v);
                            }
                            for (m, acc_m) in [(&eo.k, 0usize), (&eo.c, 1)] {
                                t.clear();
                                t.resize(nl, 0.0);
                                for i in 0..nl {
                                    let yi = yl[i];
                                    if yi == 0.0 {
                                        continue;
                                    }
                                    let row = &m[i * nl..(i + 1) * nl];
                                    for j in 0..nl {
                                        t[j] += row[j] * yi;
                                    }
                                }
                                let out = if acc_m == 0 { &mut acc.adjoint[a].0 } else { &mut acc.adjoint[a].1 };
                                for j in 0..nl {
                                    for &(ci, c) in trial(j) {
                                        out[plan.cols[ci as usize] as usize] += c * t[j];
                                    }
                                }
                            }
                        }
                    }
                }
                acc
            })
            .collect();
        let mut parts = parts.into_iter();
        let mut first = parts.next().unwrap_or_else(|| Products::zeros(n, nf, na));
        for p in parts {
            first.add(&p);
        }
        Ok(first)
    }
}

impl Assembler {
    /// The residual in Taylor-jet arithmetic ([`crate::elements::jet`]) at the
    /// jet state (q, qdot): R = sum_e S^T r_e(T q + b, T qdot + db/dt). None when
    /// a kernel has no jet residual; an error when an element is degenerate at
    /// the jets' values.
    pub fn residual_jets(&self, kernels: &[&dyn Kernel], offsets: &Offsets, q: &[Jet], qdot: &[Jet]) -> Result<Option<Vec<Jet>>> {
        let n = self.n();
        if kernels.len() != self.blocks.len() || q.len() != n || qdot.len() != n {
            return Err(VelumError::solver("assembly", "jet residual: kernels or state do not match the assembler"));
        }
        let (nthreads, items) = self.work_items();
        let per = items.len().div_ceil(nthreads.min(items.len().max(1))).max(1);
        // Err(true): a kernel without jets; Err(false): a degenerate element
        let parts: Vec<std::result::Result<Vec<Jet>, bool>> = items
            .par_chunks(per)
            .map(|its| {
                let mut acc = vec![Jet::default(); n];
                let (mut ql, mut vl, mut rl) = (Vec::new(), Vec::new(), Vec::new());
                for &(b, s, e) in its {
                    let blk = &self.blocks[b];
                    let nl = blk.n_local;
                    for el in s..e {
                        let plan = &self.plans[b][el];
                        plan.gather(&blk.raw[el * nl..(el + 1) * nl], offsets, q, qdot, &mut ql, &mut vl);
                        rl.clear();
                        rl.resize(nl, Jet::default());
                        match kernels[b].eval_jet(el, &ql, &vl, &mut rl) {
                            Some(true) => {}
                            other => return Err(other.is_none()),
                        }
                        for (i, ri) in rl.iter().enumerate() {
                            for &(rr, s, g) in &plan.s_entries[plan.s_ptr[i] as usize..plan.s_ptr[i + 1] as usize] {
                                acc[plan.rows[rr as usize] as usize] += *ri * (s * self.group_scale[g as usize]);
                            }
                        }
                    }
                }
                Ok(acc)
            })
            .collect();
        let mut total = vec![Jet::default(); n];
        for p in parts {
            match p {
                Ok(p) => total.iter_mut().zip(&p).for_each(|(x, y)| *x += *y),
                Err(true) => return Ok(None),
                Err(false) => return Err(VelumError::solver("assembly", "jet residual: a degenerate element at the jets' values")),
            }
        }
        Ok(Some(total))
    }
}

fn add_into(a: &mut [f64], b: &[f64]) {
    if a.len() == b.len() {
        a.par_iter_mut().zip(b.par_iter()).with_min_len(1 << 14).for_each(|(x, y)| *x += y);
    }
}

/// G = S^T K_e T, scattered into `vals`. Rows of K_e without a test entry
/// (S = 0: e.g. node positions placed by the node update) are skipped; G is
/// written column by column (the order of the positions, see [`ElemPlan::pos`]).
fn scatter_matrix(plan: &ElemPlan, nl: usize, ke: &[f64], gs: &[f64; N_GROUPS], tmp: &mut Vec<f64>, g: &mut Vec<f64>, vals: &mut [f64]) {
    let nc = plan.cols.len();
    let nr = plan.rows.len();
    if nr == 0 || nc == 0 {
        return;
    }
    tmp.clear();
    tmp.resize(nl * nc, 0.0);
    for i in 0..nl {
        if plan.s_ptr[i] == plan.s_ptr[i + 1] {
            continue;
        }
        let row = &ke[i * nl..(i + 1) * nl];
        let trow = &mut tmp[i * nc..(i + 1) * nc];
        for j in 0..nl {
            let kij = row[j];
            if kij == 0.0 {
                continue;
            }
            for &(ci, c) in &plan.t_entries[plan.t_ptr[j] as usize..plan.t_ptr[j + 1] as usize] {
                trow[ci as usize] += kij * c;
            }
        }
    }
    g.clear();
    g.resize(nr * nc, 0.0);
    for i in 0..nl {
        let sl = &plan.s_entries[plan.s_ptr[i] as usize..plan.s_ptr[i + 1] as usize];
        if sl.is_empty() {
            continue;
        }
        let trow = &tmp[i * nc..(i + 1) * nc];
        for &(rr, s, gr) in sl {
            let s = s * gs[gr as usize];
            let grow = &mut g[rr as usize * nc..(rr as usize + 1) * nc];
            for c in 0..nc {
                grow[c] += s * trow[c];
            }
        }
    }
    for (ci, pc) in plan.pos.chunks_exact(nr).enumerate() {
        for (rr, &p) in pc.iter().enumerate() {
            let v = g[rr * nc + ci];
            if v != 0.0 {
                vals[p as usize] += v;
            }
        }
    }
}

/// Dense copy of a pattern matrix (small problems and tests only).
pub fn to_dense(pattern: &SymbolicSparseColMat<usize>, vals: &[f64]) -> Vec<Vec<f64>> {
    let n = pattern.nrows();
    let mut d = vec![vec![0.0; pattern.ncols()]; n];
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    for j in 0..pattern.ncols() {
        for k in cp[j]..cp[j + 1] {
            d[ri[k]][j] += vals[k];
        }
    }
    d
}

/// y = A x for a pattern matrix.
pub(crate) fn spmv(pattern: &SymbolicSparseColMat<usize>, vals: &[f64], x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    for j in 0..pattern.ncols() {
        let xj = x[j];
        if xj == 0.0 {
            continue;
        }
        for k in cp[j]..cp[j + 1] {
            y[ri[k]] += vals[k] * xj;
        }
    }
}
