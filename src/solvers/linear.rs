//! Sparse direct solves: velum's multifrontal LU (default) or faer's
//! supernodal LU.
//!
//! The symbolic analysis (fill-reducing order, elimination tree, supernodes)
//! is computed once per sparsity pattern and shared (`Arc`) between the real
//! Jacobian and every complex shifted matrix J - sigma M built on the same
//! pattern; each numeric factorisation reuses its storage. faer does not
//! detect numerical singularity, so every solve can be checked by its
//! residual ||A x - b|| / (||A||_1 ||x|| + ||b||) (`checked_solve`).
//!
//! Variants ([`LuKind`], case field `linear.lu`):
//! * `multifrontal` (default): `solvers::multifrontal`, an unsymmetric
//!   multifrontal LU on the pattern of A + A^T in an approximate minimum
//!   degree order, with Ruiz equilibration, threshold partial pivoting
//!   (u = 0.1) and delayed pivots. Its factors hold the entries of a
//!   Cholesky factor of A + A^T (plus delays), which on velum's Taylor-Hood
//!   FSI Jacobians is 0.5x the fill of faer's LU below and within 1.0-1.16x
//!   of MUMPS's (docs/performance.md).
//! * `amd_ata`: approximate minimum degree of the pattern of A^T A, through
//!   faer's low-level supernodal symbolic and numeric LU on that column
//!   order. faer's partial-pivoting LU eliminates along the column
//!   elimination tree of A^T A, so this is the graph whose fill matters for
//!   it: 23-31 % fewer L+U entries than COLAMD (13k-209k unknowns).
//! * `supernodal`: faer's high-level path, COLAMD ordering, supernodal forced;
//! * `simplicial`, `auto`: faer's other variants with COLAMD (for comparison).

pub use super::multifrontal::FactorScalar;
use crate::error::{Result, VelumError};
use faer::c64;
use faer::dyn_stack::StackReq;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::perm::PermRef;
use faer::reborrow::IntoConst;
use faer::sparse::linalg::lu::{factorize_symbolic_lu, supernodal, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Spec};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The sparse LU variant (`linear.lu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LuKind {
    /// Approximate minimum degree of the pattern of A^T A with faer's
    /// supernodal LU on that order (23-31 % less fill than COLAMD on velum's
    /// FSI Jacobians, refactorisation 0.56x the time; the default before the
    /// multifrontal LU).
    AmdAta,
    /// faer's supernodal LU with its COLAMD ordering.
    Supernodal,
    /// faer's simplicial LU (7x slower on Taylor-Hood matrices; for comparison).
    Simplicial,
    /// faer's own choice by its flop-ratio heuristic.
    Auto,
    /// velum's multifrontal LU on the pattern of A + A^T (AMD order,
    /// threshold pivoting with delayed pivots; `solvers::multifrontal`).
    #[default]
    Multifrontal,
}

impl LuKind {
    /// The fill-reducing column ordering this choice uses, as reported in summaries.
    pub(crate) fn ordering(self) -> &'static str {
        match self {
            LuKind::AmdAta => "AMD of A^T A",
            LuKind::Supernodal | LuKind::Simplicial | LuKind::Auto => "COLAMD",
            LuKind::Multifrontal => "AMD of A + A^T",
        }
    }
}

/// Scalars the sparse LU is used with (f64 and c64): the factorisations'
/// arithmetic ([`FactorScalar`]) and their slot in a pool of spare storage.
pub trait LuScalar: FactorScalar {
    /// This scalar type's slot in a [`Spares`] pool.
    fn spare_slot(s: &mut Spares) -> &mut Option<Parts<Self>>;
}
impl LuScalar for f64 {
    fn spare_slot(s: &mut Spares) -> &mut Option<Parts<Self>> {
        &mut s.real
    }
}
impl LuScalar for c64 {
    fn spare_slot(s: &mut Spares) -> &mut Option<Parts<Self>> {
        &mut s.complex
    }
}

/// Numeric storage of a finished factorisation: factors, factorisation and
/// solve workspaces.
pub(crate) type Parts<T> = (Numeric<T>, MemBuffer, MemBuffer);

/// The numeric factors of one of the two symbolic paths (one value per
/// factorisation, never in a collection: the size difference is harmless).
#[allow(clippy::large_enum_variant)]
pub enum Numeric<T: LuScalar> {
    /// faer's high-level LU (COLAMD).
    High(NumericLu<usize, T>),
    /// faer's supernodal LU on a supplied column order, with its row
    /// permutation and the transposed values it needs.
    Low(Box<LowNumeric<T>>),
    /// velum's multifrontal LU.
    Multi(Box<super::multifrontal::MfNumeric<T>>),
}

/// Numeric storage of the low-level supernodal path.
pub struct LowNumeric<T: LuScalar> {
    lu: supernodal::SupernodalLu<usize, T>,
    row_fwd: Vec<usize>,
    row_inv: Vec<usize>,
    at_cp: Vec<usize>,
    at_ri: Vec<usize>,
    at_v: Vec<T>,
}

/// The symbolic analysis of the low-level path: the column order (fwd[k] =
/// original column eliminated k-th, inv its inverse) and faer's supernodal symbolic LU.
#[derive(Debug)]
pub(crate) struct LowSymbolic {
    n: usize,
    fwd: Vec<usize>,
    inv: Vec<usize>,
    sym: supernodal::SymbolicSupernodalLu<usize>,
    /// Sum of the column counts of chol(A^T A) in this order (bounds nnz(L), nnz(U)).
    fill: usize,
}

impl LowSymbolic {
    fn perm(&self) -> PermRef<'_, usize> {
        PermRef::new_checked(&self.fwd, &self.inv, self.n)
    }

    /// faer's steps after the ordering: column elimination tree (of A^T A) in
    /// the given order, postorder, column counts of chol(A^T A), supernodal
    /// symbolic LU.
    fn new(pat: SymbolicSparseColMatRef<'_, usize>, fwd: Vec<usize>, inv: Vec<usize>) -> Result<Self> {
        let n = pat.ncols();
        let m = pat.nrows();
        let at = transpose_pattern(pat);
        let perm = PermRef::new_checked(&fwd, &inv, n);
        let mut etree = vec![0usize; n];
        let mut post = vec![0usize; n];
        let mut col_counts = vec![0usize; n];
        let mut min_col = vec![0usize; m];
        let req = StackReq::or(
            StackReq::or(
                faer::sparse::linalg::qr::col_etree_scratch::<usize>(m, n),
                faer::sparse::linalg::qr::postorder_scratch::<usize>(n),
            ),
            faer::sparse::linalg::qr::column_counts_aat_scratch::<usize>(m, n),
        );
        let mut mem = MemBuffer::new(req);
        let et = faer::sparse::linalg::qr::col_etree(pat, Some(perm), &mut etree, MemStack::new(&mut mem));
        faer::sparse::linalg::qr::postorder(&mut post, et, MemStack::new(&mut mem));
        faer::sparse::linalg::qr::column_counts_ata(
            &mut col_counts,
            &mut min_col,
            at.as_ref(),
            Some(perm),
            et,
            &post,
            MemStack::new(&mut mem),
        );
        let mut smem = MemBuffer::new(supernodal::factorize_supernodal_symbolic_lu_scratch::<usize>(m, n));
        let sym = supernodal::factorize_supernodal_symbolic_lu::<usize>(
            pat,
            Some(perm),
            &min_col,
            et,
            &col_counts,
            MemStack::new(&mut smem),
            Default::default(),
        )
        .map_err(|e| VelumError::solver("symbolic LU", format!("{e:?}")))?;
        let fill = col_counts.iter().sum();
        Ok(LowSymbolic { n, fwd, inv, sym, fill })
    }
}

/// The pattern of A^T.
fn transpose_pattern(pat: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
    let (m, n) = (pat.nrows(), pat.ncols());
    let cp = pat.col_ptr();
    let ri = pat.row_idx();
    let mut tcp = vec![0usize; m + 1];
    for &r in ri {
        tcp[r + 1] += 1;
    }
    for i in 0..m {
        tcp[i + 1] += tcp[i];
    }
    let mut tri = vec![0usize; ri.len()];
    let mut pos = tcp.clone();
    for c in 0..n {
        for k in cp[c]..cp[c + 1] {
            tri[pos[ri[k]]] = c;
            pos[ri[k]] += 1;
        }
    }
    SymbolicSparseColMat::new_checked(n, m, tcp, None, tri)
}

/// Approximate minimum degree of the pattern of A^T A (off-diagonal), as a
/// column order (fwd, inv).
fn amd_ata(pat: SymbolicSparseColMatRef<'_, usize>) -> Result<(Vec<usize>, Vec<usize>)> {
    let n = pat.ncols();
    let at = transpose_pattern(pat);
    let (acp, ari) = (at.col_ptr(), at.row_idx());
    let (cp, ri) = (pat.col_ptr(), pat.row_idx());
    // column c of A^T A: every column sharing a row with column c
    let mut mark = vec![usize::MAX; n];
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0usize);
    for c in 0..n {
        mark[c] = c;
        let start = row_idx.len();
        for k in cp[c]..cp[c + 1] {
            let r = ri[k];
            for &c2 in &ari[acp[r]..acp[r + 1]] {
                if mark[c2] != c {
                    mark[c2] = c;
                    row_idx.push(c2);
                }
            }
        }
        row_idx[start..].sort_unstable();
        col_ptr.push(row_idx.len());
    }
    let nnz = row_idx.len();
    let g = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    let mut fwd = vec![0usize; n];
    let mut inv = vec![0usize; n];
    let mut mem = MemBuffer::new(faer::sparse::linalg::amd::order_maybe_unsorted_scratch::<usize>(n, nnz));
    faer::sparse::linalg::amd::order_maybe_unsorted(&mut fwd, &mut inv, g.as_ref(), Default::default(), MemStack::new(&mut mem))
        .map_err(|e| VelumError::solver("AMD ordering", format!("{e:?}")))?;
    Ok((fwd, inv))
}

/// The symbolic analysis of either path.
#[derive(Debug)]
pub(crate) enum Symbolic {
    High(SymbolicLu<usize>),
    Low(LowSymbolic),
    Multi(super::multifrontal::MfSymbolic),
}

/// Numeric storage handed back by finished factorisations for the next one on
/// the same symbolic factorisation (one real and one complex at most). It is
/// owned by the [`SymbolicFactor`], so it is freed with the last clone of it.
#[derive(Default)]
pub struct Spares {
    real: Option<Parts<f64>>,
    complex: Option<Parts<c64>>,
}

impl std::fmt::Debug for Spares {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Spares(real: {}, complex: {})", self.real.is_some(), self.complex.is_some())
    }
}

/// The last [`MEMO_ANALYSES`] symbolic analyses of [`SymbolicFactor::with_kind`],
/// least recently used first (a memo of a deterministic function of the pattern
/// and the variant: the memory preflight and every solver of a level share one).
type Analysis = (LuKind, SymbolicSparseColMat<usize>, Arc<Symbolic>);
static ANALYSES: std::sync::Mutex<Vec<Analysis>> = std::sync::Mutex::new(Vec::new());
const MEMO_ANALYSES: usize = 4;

fn same_pattern(a: &SymbolicSparseColMat<usize>, b: &SymbolicSparseColMat<usize>) -> bool {
    a.nrows() == b.nrows() && a.ncols() == b.ncols() && a.col_ptr() == b.col_ptr() && a.row_idx() == b.row_idx()
}

/// Symbolic LU of one pattern (shareable across scalar types).
#[derive(Debug, Clone)]
pub struct SymbolicFactor {
    pub pattern: SymbolicSparseColMat<usize>,
    lu: Arc<Symbolic>,
    spares: Arc<std::sync::Mutex<Spares>>,
    /// The LU variant of the analysis.
    pub kind: LuKind,
}

impl SymbolicFactor {
    /// Symbolic factorisation with the default [`LuKind`] (multifrontal).
    pub fn new(pattern: &SymbolicSparseColMat<usize>) -> Result<Self> {
        Self::with_kind(pattern, LuKind::default())
    }

    /// Symbolic factorisation of the given variant (module doc; case field `linear.lu`).
    /// The last few analyses are remembered (pattern, variant, analysis): a study
    /// that asks again for the same pattern (memory preflight, base state, onset
    /// Newton, normal form on one mesh) gets the same analysis without recomputing
    /// it. Numeric storage is not shared between such calls.
    pub(crate) fn with_kind(pattern: &SymbolicSparseColMat<usize>, kind: LuKind) -> Result<Self> {
        let mut memo = ANALYSES.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = memo.iter().position(|(k, pat, _)| *k == kind && same_pattern(pat, pattern)) {
            let hit = memo.remove(i);
            let lu = hit.2.clone();
            memo.push(hit);
            return Ok(SymbolicFactor { pattern: pattern.clone(), lu, spares: Arc::default(), kind });
        }
        let fresh = Self::fresh(pattern, kind)?;
        if memo.len() >= MEMO_ANALYSES {
            memo.remove(0);
        }
        memo.push((kind, pattern.clone(), fresh.lu.clone()));
        Ok(fresh)
    }

    /// Symbolic factorisation of the given variant, always computed (benchmarks).
    pub fn fresh(pattern: &SymbolicSparseColMat<usize>, kind: LuKind) -> Result<Self> {
        use faer::sparse::linalg::SupernodalThreshold as T;
        let lu = match kind {
            LuKind::AmdAta => {
                let (fwd, inv) = amd_ata(pattern.as_ref())?;
                Symbolic::Low(LowSymbolic::new(pattern.as_ref(), fwd, inv)?)
            }
            LuKind::Multifrontal => Symbolic::Multi(super::multifrontal::MfSymbolic::new(pattern.as_ref())?),
            k => {
                let thr = match k {
                    LuKind::Simplicial => T::FORCE_SIMPLICIAL,
                    LuKind::Auto => T::AUTO,
                    _ => T::FORCE_SUPERNODAL,
                };
                let params = LuSymbolicParams { supernodal_flop_ratio_threshold: thr, ..Default::default() };
                Symbolic::High(
                    factorize_symbolic_lu(pattern.as_ref(), params).map_err(|e| VelumError::solver("symbolic LU", format!("{e:?}")))?,
                )
            }
        };
        Ok(SymbolicFactor { pattern: pattern.clone(), lu: Arc::new(lu), spares: Arc::default(), kind })
    }

    /// Exact numbers of entries of L and U (diagonal of U included, unit
    /// diagonal of L not) of a partial-pivoting LU of the matrix with values
    /// `vals` in this analysis' column order, by faer's simplicial
    /// (Gilbert-Peierls) LU: the structural fill of the ordering, to compare
    /// with other solvers' factor sizes. The supernodal factors velum solves
    /// with store at least this (dense blocks within supernodes). Slow (the
    /// simplicial kernel is several times slower): for benchmarks only. For
    /// the multifrontal LU: the entries its fronts store after a factorisation
    /// of `vals` (delayed pivots included, dense fronts counted whole).
    pub fn exact_fill<T: LuScalar>(&self, vals: &[T]) -> Result<(usize, usize)> {
        if vals.len() != self.pattern.row_idx().len() {
            return Err(VelumError::solver("LU fill", "value array does not match the pattern"));
        }
        let n = self.pattern.ncols();
        if let Symbolic::Multi(m) = &*self.lu {
            let mut num = super::multifrontal::MfNumeric::default();
            super::multifrontal::factor(m, self.pattern.as_ref(), vals, super::multifrontal::THRESHOLD, &mut num)?;
            return Ok((num.l_entries, num.entries - num.l_entries));
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), vals);
        let mut row_fwd = vec![0usize; n];
        let mut row_inv = vec![0usize; n];
        let mut lu = faer::sparse::linalg::lu::simplicial::SimplicialLu::<usize, T>::new();
        let mut mem = MemBuffer::new(faer::sparse::linalg::lu::simplicial::factorize_simplicial_numeric_lu_scratch::<usize, T>(n, n));
        let perm = match &*self.lu {
            Symbolic::High(s) => s.col_perm(),
            Symbolic::Low(l) => l.perm(),
            Symbolic::Multi(_) => unreachable!("handled above"),
        };
        faer::sparse::linalg::lu::simplicial::factorize_simplicial_numeric_lu(
            &mut row_fwd,
            &mut row_inv,
            &mut lu,
            a,
            perm,
            MemStack::new(&mut mem),
        )
        .map_err(|e| VelumError::Singular { what: "LU fill".into(), detail: format!("{e:?}") })?;
        let l = lu.l_factor_unsorted().compute_nnz();
        let u = lu.u_factor_unsorted().compute_nnz();
        // faer's simplicial L stores its unit diagonal explicitly
        Ok((l.saturating_sub(n), u))
    }

    #[cfg(test)]
    pub(crate) fn lu_for_tests(&self) -> &Symbolic {
        &self.lu
    }

    /// The fill bound F of the analysis, with nnz(L) + nnz(U) <= 2 F - n: for
    /// faer's low-level path the entries of chol(A^T A) in the LU's column
    /// order, which hold the structures of L and U under any partial
    /// pivoting; for the multifrontal LU half its fronts' L + U entries (plus
    /// n) before delayed pivots; None for faer's high-level path.
    pub(crate) fn fill_bound(&self) -> Option<usize> {
        match &*self.lu {
            Symbolic::Low(l) => Some(l.fill),
            Symbolic::Multi(m) => Some((m.fill() + self.pattern.ncols()).div_ceil(2)),
            Symbolic::High(_) => None,
        }
    }

    fn factor_scratch<T: LuScalar>(&self, par: Par) -> StackReq {
        match &*self.lu {
            Symbolic::High(s) => s.factorize_numeric_lu_scratch::<T>(par, Spec::<PartialPivLuParams, T>::default()),
            Symbolic::Low(l) => StackReq::and(
                supernodal::factorize_supernodal_numeric_lu_scratch::<usize, T>(&l.sym, Spec::<PartialPivLuParams, T>::default()),
                StackReq::new::<usize>(l.n + 1),
            ),
            Symbolic::Multi(_) => StackReq::EMPTY,
        }
    }

    fn solve_req<T: LuScalar>(&self, ncols: usize, par: Par) -> StackReq {
        match &*self.lu {
            Symbolic::High(s) => s.solve_in_place_scratch::<T>(ncols, par),
            Symbolic::Low(l) => supernodal::solve_in_place_scratch::<usize, T>(l.n, ncols, par),
            Symbolic::Multi(_) => StackReq::EMPTY,
        }
    }

    fn empty_numeric<T: LuScalar>(&self) -> Numeric<T> {
        match &*self.lu {
            Symbolic::High(_) => Numeric::High(NumericLu::new()),
            Symbolic::Low(l) => {
                let nnz = self.pattern.row_idx().len();
                Numeric::Low(Box::new(LowNumeric {
                    lu: supernodal::SupernodalLu::new(),
                    row_fwd: vec![0; l.n],
                    row_inv: vec![0; l.n],
                    at_cp: vec![0; l.n + 1],
                    at_ri: vec![0; nnz],
                    at_v: vec![T::zero_val(); nnz],
                }))
            }
            Symbolic::Multi(_) => Numeric::Multi(Box::default()),
        }
    }
}

/// A numeric LU factorisation reusing a symbolic one.
pub struct SparseLu<T: LuScalar> {
    sym: SymbolicFactor,
    numeric: Numeric<T>,
    mem: MemBuffer,
    solve_mem: MemBuffer,
    factored: bool,
    /// Copy of the factorised matrix values (for residual checks).
    vals: Vec<T>,
    par: Par,
}

impl<T: LuScalar> std::fmt::Debug for SparseLu<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SparseLu(n = {}, factored = {})", self.n(), self.factored)
    }
}

impl<T: LuScalar> SparseLu<T> {
    pub fn new(sym: &SymbolicFactor) -> Self {
        let par = Par::Seq;
        let req = sym.factor_scratch::<T>(par);
        let sreq = sym.solve_req::<T>(1, par);
        SparseLu {
            sym: sym.clone(),
            numeric: sym.empty_numeric::<T>(),
            mem: MemBuffer::new(req),
            solve_mem: MemBuffer::new(sreq),
            factored: false,
            vals: Vec::new(),
            par,
        }
    }

    /// A factorisation on `sym` in the storage a previous one handed back with
    /// [`SparseLu::recycle`] if there is one (a refactorisation into existing
    /// storage is 1.2-1.7x faster than a first factorisation), else new.
    pub(crate) fn reusing(sym: &SymbolicFactor) -> Self {
        let parts = sym.spares.lock().ok().and_then(|mut s| T::spare_slot(&mut s).take());
        match parts {
            Some((numeric, mem, solve_mem)) => {
                SparseLu { sym: sym.clone(), numeric, mem, solve_mem, factored: false, vals: Vec::new(), par: Par::Seq }
            }
            None => Self::new(sym),
        }
    }

    /// Hand the numeric storage back to the symbolic factorisation for the
    /// next [`SparseLu::reusing`].
    pub(crate) fn recycle(self) {
        if let Ok(mut s) = self.sym.spares.lock() {
            *T::spare_slot(&mut s) = Some((self.numeric, self.mem, self.solve_mem));
        }
    }

    pub fn n(&self) -> usize {
        self.sym.pattern.nrows()
    }

    /// Numeric factorisation of the matrix with values `vals` on the pattern.
    pub fn factor(&mut self, vals: &[T]) -> Result<()> {
        if vals.len() != self.sym.pattern.row_idx().len() {
            return Err(VelumError::solver("LU", "value array does not match the pattern"));
        }
        if vals.iter().any(|v| !v.abs_val().is_finite()) {
            return Err(VelumError::Singular { what: "LU".into(), detail: "matrix has non-finite entries".into() });
        }
        let a = SparseColMatRef::new(self.sym.pattern.as_ref(), vals);
        self.factored = false;
        let singular = |e: &dyn std::fmt::Debug| VelumError::Singular { what: "LU".into(), detail: format!("{e:?}") };
        match (&*self.sym.lu, &mut self.numeric) {
            (Symbolic::High(s), Numeric::High(num)) => {
                s.factorize_numeric_lu(num, a, self.par, MemStack::new(&mut self.mem), Spec::<PartialPivLuParams, T>::default())
                    .map_err(|e| singular(&e))?;
            }
            (Symbolic::Low(l), Numeric::Low(num)) => {
                let num = &mut **num;
                // the transpose with values, as faer's high-level path builds every call
                let at = {
                    let mut tmem = MemBuffer::new(StackReq::new::<usize>(a.nrows() + 1));
                    faer::sparse::utils::transpose(&mut num.at_v, &mut num.at_cp, &mut num.at_ri, a, MemStack::new(&mut tmem)).into_const()
                };
                supernodal::factorize_supernodal_numeric_lu(
                    &mut num.row_fwd,
                    &mut num.row_inv,
                    &mut num.lu,
                    a,
                    at,
                    l.perm(),
                    &l.sym,
                    self.par,
                    MemStack::new(&mut self.mem),
                    Spec::<PartialPivLuParams, T>::default(),
                )
                .map_err(|e| singular(&e))?;
            }
            (Symbolic::Multi(m), Numeric::Multi(num)) => {
                super::multifrontal::factor(m, self.sym.pattern.as_ref(), vals, super::multifrontal::THRESHOLD, num)?;
            }
            _ => return Err(VelumError::solver("LU", "numeric storage of another symbolic path")),
        }
        self.vals.clear();
        self.vals.extend_from_slice(vals);
        self.factored = true;
        Ok(())
    }

    /// Solve A x = b in place (no check).
    pub(crate) fn solve_in_place(&mut self, b: &mut [T]) -> Result<()> {
        if !self.factored {
            return Err(VelumError::solver("LU solve", "matrix not factorised"));
        }
        let n = self.n();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        let mut mem = std::mem::replace(&mut self.solve_mem, MemBuffer::new(StackReq::EMPTY));
        let r = self.solve_with_stack(rhs, MemStack::new(&mut mem));
        self.solve_mem = mem;
        r
    }

    /// Scratch needed by [`SparseLu::solve_with_stack`] for `ncols` right-hand sides.
    pub(crate) fn solve_scratch(&self, ncols: usize) -> faer::dyn_stack::StackReq {
        self.sym.solve_req::<T>(ncols, self.par)
    }

    fn solve_conj(&self, rhs: MatMut<'_, T>, stack: &mut MemStack, adjoint: bool) -> Result<()> {
        if !self.factored {
            return Err(VelumError::solver("LU solve", "matrix not factorised"));
        }
        match (&*self.sym.lu, &self.numeric) {
            (Symbolic::High(s), Numeric::High(num)) => {
                let lu = faer::sparse::linalg::lu::LuRef::new_unchecked(s, num);
                if adjoint {
                    lu.solve_transpose_in_place_with_conj(Conj::Yes, rhs, self.par, stack);
                } else {
                    lu.solve_in_place_with_conj(Conj::No, rhs, self.par, stack);
                }
            }
            (Symbolic::Low(l), Numeric::Low(num)) => {
                let rp = PermRef::new_checked(&num.row_fwd, &num.row_inv, l.n);
                if adjoint {
                    num.lu.solve_transpose_in_place_with_conj(rp, l.perm(), Conj::Yes, rhs, self.par, stack);
                } else {
                    num.lu.solve_in_place_with_conj(rp, l.perm(), Conj::No, rhs, self.par, stack);
                }
            }
            (Symbolic::Multi(m), Numeric::Multi(num)) => super::multifrontal::solve_mat(m, num, rhs, adjoint),
            _ => return Err(VelumError::solver("LU solve", "numeric storage of another symbolic path")),
        }
        Ok(())
    }

    /// Solve A X = B in place with caller-provided scratch (shared access: usable from a `LinOp`).
    pub(crate) fn solve_with_stack(&self, rhs: MatMut<'_, T>, stack: &mut MemStack) -> Result<()> {
        self.solve_conj(rhs, stack, false)
    }

    /// Solve A^H X = B in place with caller-provided scratch (the adjoint: left
    /// eigenvectors and sensitivities).
    pub(crate) fn solve_adjoint_with_stack(&self, rhs: MatMut<'_, T>, stack: &mut MemStack) -> Result<()> {
        self.solve_conj(rhs, stack, true)
    }

    /// Solve and return the relative residual ||A x - b|| / (||A||_1 ||x|| + ||b||) (max norms).
    pub fn checked_solve(&mut self, b: &mut [T]) -> Result<f64> {
        let rhs: Vec<T> = b.to_vec();
        self.solve_in_place(b)?;
        Ok(self.relative_residual(b, &rhs))
    }

    /// ||A x - b|| / (||A||_1 ||x|| + ||b||) for the factorised A.
    pub(crate) fn relative_residual(&self, x: &[T], b: &[T]) -> f64 {
        let n = self.n();
        let cp = self.sym.pattern.col_ptr();
        let ri = self.sym.pattern.row_idx();
        let mut ax = vec![T::zero_val(); n];
        let mut anorm = 0.0f64;
        for j in 0..n {
            let mut colsum = 0.0;
            for k in cp[j]..cp[j + 1] {
                ax[ri[k]] += self.vals[k] * x[j];
                colsum += self.vals[k].abs_val();
            }
            anorm = anorm.max(colsum);
        }
        let mut rn = 0.0f64;
        let mut xn = 0.0f64;
        let mut bn = 0.0f64;
        for i in 0..n {
            rn = rn.max((ax[i] - b[i]).abs_val());
            xn = xn.max(x[i].abs_val());
            bn = bn.max(b[i].abs_val());
        }
        let den = anorm * xn + bn;
        if den == 0.0 {
            0.0
        } else if !rn.is_finite() {
            f64::INFINITY
        } else {
            rn / den
        }
    }
}

/// Values of a*K + b*C on the common pattern.
pub fn combine(k: &[f64], a: f64, c: &[f64], b: f64) -> Vec<f64> {
    if c.is_empty() || b == 0.0 {
        return k.iter().map(|x| a * x).collect();
    }
    k.iter().zip(c).map(|(x, y)| a * x + b * y).collect()
}

/// The multifrontal LU through [`SparseLu`] and on its own (it lives beside the
/// dispatch that selects it).
#[cfg(test)]
mod multifrontal_tests {
    use crate::solvers::linear::{LuKind, LuScalar, SparseLu, SymbolicFactor};
    use faer::c64;
    use faer::sparse::SymbolicSparseColMat;

    /// A saddle-point matrix [K B^T; B 0] on an m x m grid (K: nonsymmetric
    /// 5-point operator with two unknowns per node, B: one constraint per
    /// node coupling its neighbours), rows and columns shuffled: zero
    /// diagonals that force delayed pivots.
    fn saddle(m: usize, seed: u64) -> (SymbolicSparseColMat<usize>, Vec<f64>) {
        let mut st = seed;
        let mut rnd = move || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((st >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let nv = 2 * m * m;
        let n = nv + m * m;
        let node = |i: usize, j: usize| i * m + j;
        let mut trip: Vec<(usize, usize, f64)> = Vec::new();
        for i in 0..m {
            for j in 0..m {
                let a = node(i, j);
                let mut nb = vec![a];
                if i > 0 {
                    nb.push(node(i - 1, j));
                }
                if i + 1 < m {
                    nb.push(node(i + 1, j));
                }
                if j > 0 {
                    nb.push(node(i, j - 1));
                }
                if j + 1 < m {
                    nb.push(node(i, j + 1));
                }
                for d in 0..2 {
                    for &b in &nb {
                        let v = if b == a { 4.0 + rnd() } else { -1.0 + 0.5 * rnd() };
                        trip.push((2 * a + d, 2 * b + d, v));
                    }
                }
                for &b in &nb {
                    for d in 0..2 {
                        let v = rnd();
                        trip.push((nv + a, 2 * b + d, v));
                        trip.push((2 * b + d, nv + a, v + 0.1 * rnd()));
                    }
                }
            }
        }
        // shuffle the numbering
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let r = ((rnd() + 0.5) * (i + 1) as f64) as usize % (i + 1);
            perm.swap(i, r);
        }
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for (r, c, v) in trip {
            cols[perm[c]].push((perm[r], v));
        }
        let mut cp = vec![0usize];
        let mut ri = Vec::new();
        let mut vals = Vec::new();
        for col in &mut cols {
            col.sort_by_key(|e| e.0);
            let mut last = usize::MAX;
            for &(r, v) in col.iter() {
                if r == last {
                    *vals.last_mut().unwrap() += v;
                } else {
                    ri.push(r);
                    vals.push(v);
                    last = r;
                }
            }
            cp.push(ri.len());
        }
        (SymbolicSparseColMat::new_checked(n, n, cp, None, ri), vals)
    }

    fn check<T: LuScalar>(pat: &SymbolicSparseColMat<usize>, vals: &[T]) {
        let sym = SymbolicFactor::with_kind(pat, LuKind::Multifrontal).unwrap();
        let mut lu = SparseLu::<T>::new(&sym);
        lu.factor(vals).unwrap();
        let n = pat.ncols();
        let b: Vec<T> = (0..n).map(|i| T::from_f64(((i * 7919) % 13) as f64 - 6.0)).collect();
        let mut x = b.clone();
        let res = lu.checked_solve(&mut x).unwrap();
        assert!(res < 1e-13, "residual {res:e}");
        // adjoint: A^H y = b, checked against A^H applied explicitly
        let mut y = b.clone();
        let ym = faer::MatMut::from_column_major_slice_mut(&mut y, n, 1);
        let mut mem = faer::dyn_stack::MemBuffer::new(lu.solve_scratch(1));
        lu.solve_adjoint_with_stack(ym, faer::dyn_stack::MemStack::new(&mut mem)).unwrap();
        let (cp, ri) = (pat.col_ptr(), pat.row_idx());
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for j in 0..n {
            let mut s = T::zero_val();
            for k in cp[j]..cp[j + 1] {
                s += vals[k].conj_val() * y[ri[k]];
            }
            worst = worst.max((s - b[j]).abs_val());
            scale = scale.max(b[j].abs_val());
        }
        let ynorm = y.iter().fold(0.0f64, |a, v| a.max(v.abs_val()));
        assert!(worst / (scale + ynorm) < 1e-11, "adjoint residual {worst:e}");
    }

    #[test]
    fn saddle_point_systems_solve_to_round_off_with_delayed_pivots() {
        for (m, seed) in [(3, 1u64), (8, 2), (20, 3)] {
            let (pat, vals) = saddle(m, seed);
            check::<f64>(&pat, &vals);
            let cv: Vec<c64> = vals.iter().enumerate().map(|(k, &v)| c64::new(v, 0.3 * ((k % 5) as f64 - 2.0) * v)).collect();
            check::<c64>(&pat, &cv);
            let sym = SymbolicFactor::with_kind(&pat, LuKind::Multifrontal).unwrap();
            let (l, u) = sym.exact_fill(&vals).unwrap();
            assert!(l + u >= pat.row_idx().len(), "fill {l} + {u}");
        }
    }

    #[test]
    fn subtrees_on_two_threads_give_the_same_factors_as_one() {
        let (pat, vals) = saddle(45, 11);
        let n = pat.ncols();
        let b: Vec<f64> = (0..n).map(|i| ((i * 31) % 17) as f64 - 8.0).collect();
        let solve_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let sym = SymbolicFactor::with_kind(&pat, LuKind::Multifrontal).unwrap();
                if let super::Symbolic::Multi(m) = sym.lu_for_tests() {
                    let (tasks, _) = m.split(threads);
                    assert!(threads == 1 || tasks.len() >= 2, "the test matrix should split into subtrees");
                }
                let mut lu = SparseLu::<f64>::new(&sym);
                lu.factor(&vals).unwrap();
                let mut x = b.clone();
                let res = lu.checked_solve(&mut x).unwrap();
                assert!(res < 1e-13, "residual {res:e}");
                x
            })
        };
        assert_eq!(solve_on(1), solve_on(2), "the subtree split must not change a digit");
    }

    #[test]
    fn tiny_systems_take_the_simplicial_structure() {
        // 1 x 1 and a 3 x 3 arrow matrix with a zero diagonal entry
        let p1 = SymbolicSparseColMat::new_checked(1, 1, vec![0, 1], None, vec![0]);
        check::<f64>(&p1, &[2.5]);
        let p3 = SymbolicSparseColMat::new_checked(3, 3, vec![0, 2, 4, 7], None, vec![0, 2, 1, 2, 0, 1, 2]);
        check::<f64>(&p3, &[1.0, 2.0, 3.0, -1.0, 0.5, 4.0, 0.0]);
        check::<c64>(
            &p3,
            &[
                c64::new(1.0, 1.0),
                c64::new(2.0, 0.0),
                c64::new(3.0, 0.0),
                c64::new(-1.0, 0.0),
                c64::new(0.5, 0.0),
                c64::new(4.0, 0.0),
                c64::new(0.0, 0.0),
            ],
        );
    }

    #[test]
    fn delayed_pivots_occur_on_zero_diagonals() {
        let (pat, vals) = saddle(10, 7);
        if let super::Symbolic::Multi(m) = SymbolicFactor::with_kind(&pat, LuKind::Multifrontal).unwrap().lu_for_tests() {
            let mut num = crate::solvers::multifrontal::MfNumeric::default();
            crate::solvers::multifrontal::factor(m, pat.as_ref(), &vals, crate::solvers::multifrontal::THRESHOLD, &mut num).unwrap();
            assert!(num.delayed > 0, "a saddle-point matrix in AMD order should delay some pivots");
        } else {
            panic!("not the multifrontal path");
        }
    }
}
