//! Multifrontal sparse LU on the symmetric pattern of A + A^T, with threshold
//! partial pivoting and delayed pivots (the method of MUMPS and MA41).
//!
//! Symbols: A (n x n, unsymmetric values, pattern not necessarily symmetric);
//! S = pattern(A + A^T); pi a fill-reducing order of S (approximate minimum
//! degree); B = P A P^T with P the permutation of pi, B[p, q] = A[fwd[p], fwd[q]].
//! The elimination tree of S in that order, grouped into (relaxed) supernodes
//! s = columns [b_s, e_s) with the row structure R_s below them (faer's
//! symbolic supernodal Cholesky of S), gives a front for every supernode:
//!
//!   F_s = [ A_11  A_12 ]  rows and columns: the fully summed ones
//!         [ A_21  A_22 ]  (the supernode's own plus the pivots its children
//!                          delayed, D_s), then R_s
//!
//! assembled from the entries of B whose smaller index lies in [b_s, e_s) and
//! the contribution blocks of the children (extend-add). Its fully summed
//! block is factorised with row pivoting restricted to the fully summed rows:
//! column j is accepted with the pivot row i maximising |a_ij| over those rows
//! if
//!
//!   |a_ij| >= u max_{r >= j} |a_rj|        (threshold u, default 0.1)
//!
//! (the maximum runs over all remaining rows of the front, R_s included), else
//! it is delayed: moved behind the fully summed block and passed up with the
//! contribution block, whose row and column lists then grow by the delayed
//! indices. With k' accepted pivots the front becomes
//!
//!   P_f F_s Q_f = [ L_11      ] [ U_11  U_12 ]   + [ 0  0 ]
//!                 [ L_21  I   ] [       0    ]     [ 0  C  ]
//!
//! and the contribution (Schur complement) C = A_22 - L_21 U_12 goes to the
//! parent. At a root every row is fully summed, so partial pivoting always
//! finds the largest entry; a zero column there means A is singular. The
//! fully summed block is factorised in blocks of [`BLOCK`] columns:
//! left-looking inside a block (so a delayed column can be restored and
//! swapped out), one triangular solve and one GEMM per block for the rest of
//! the front (faer's dense kernels).
//!
//! Threads: independent subtrees of the front tree (split by their flop
//! counts, `MfSymbolic::split`) are factorised on the rayon threads, the top
//! of the tree after them; the fronts are kept in supernode order, so the
//! factors and every solve are bitwise the same on any number of threads.
//!
//! Solves: B = P_r^T L U P_c^T with the pivot rows r_k and columns c_k of all
//! fronts in order. B y = w: forward with L front by front (scatter and
//! gather through the fronts' row lists), backward with U in reverse; the
//! adjoint B^H y = w: forward with U^H through the column lists, backward with
//! L^H through the row lists.
//!
//! Why: faer's sparse LU bounds its structure by chol(A^T A), whose fill on
//! velum's Taylor-Hood FSI Jacobians is 1.6-2.5x the factor size MUMPS reaches
//! on A + A^T (docs/performance.md); this factorisation works on the pattern
//! MUMPS orders.

use crate::error::{Result, VelumError};
use faer::c64;
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_unit_lower_triangular_in_place;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholeskyRaw, SymmetricOrdering};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Accum, MatMut, Par, Side};

/// The arithmetic of the scalars the factorisations work in (f64 and c64).
pub trait FactorScalar:
    faer::traits::ComplexField<Real = f64>
    + Copy
    + Send
    + Sync
    + std::fmt::Debug
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::AddAssign
    + std::ops::SubAssign
    + 'static
{
    fn abs_val(self) -> f64;
    /// |z|^2.
    fn abs2_val(self) -> f64;
    fn zero_val() -> Self;
    fn from_f64(x: f64) -> Self;
    fn to_c64(self) -> c64;
    fn conj_val(self) -> Self;
    fn div_val(self, d: Self) -> Self;
    /// f64: the real part of z; c64: z.
    fn from_c64(z: c64) -> Self;
}
impl FactorScalar for f64 {
    fn abs_val(self) -> f64 {
        self.abs()
    }
    fn abs2_val(self) -> f64 {
        self * self
    }
    fn zero_val() -> Self {
        0.0
    }
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_c64(self) -> c64 {
        c64::new(self, 0.0)
    }
    fn conj_val(self) -> Self {
        self
    }
    fn div_val(self, d: Self) -> Self {
        self / d
    }
    fn from_c64(z: c64) -> Self {
        z.re
    }
}
impl FactorScalar for c64 {
    fn abs_val(self) -> f64 {
        self.norm()
    }
    fn abs2_val(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    fn zero_val() -> Self {
        c64::new(0.0, 0.0)
    }
    fn from_f64(x: f64) -> Self {
        c64::new(x, 0.0)
    }
    fn to_c64(self) -> c64 {
        self
    }
    fn conj_val(self) -> Self {
        self.conj()
    }
    fn div_val(self, d: Self) -> Self {
        self / d
    }
    fn from_c64(z: c64) -> Self {
        z
    }
}

/// Columns per block of a front's partial factorisation.
pub(crate) const BLOCK: usize = 32;

/// Default pivot threshold u. MUMPS uses 0.01 by default (CNTL(1)); on
/// velum's 1-d beam FSI Jacobians 0.01 lost six digits of the onset
/// eigenvalue's growth rate (3e-6 relative at level 2), 0.1 keeps it to
/// 1e-10 at the same cost.
pub(crate) const THRESHOLD: f64 = 0.1;

const NONE: usize = usize::MAX;

/// Symbolic analysis: order, supernodes, their row structures, the tree and
/// where every entry of A is assembled.
#[derive(Debug)]
pub(crate) struct MfSymbolic {
    n: usize,
    /// B[p, q] = A[fwd[p], fwd[q]].
    fwd: Vec<usize>,
    begin: Vec<usize>,
    end: Vec<usize>,
    /// R_s of supernode s: rows[rows_ptr[s]..rows_ptr[s + 1]] (B numbering, > e_s - 1).
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// Children of s: children[child_ptr[s]..child_ptr[s + 1]].
    child_ptr: Vec<usize>,
    children: Vec<usize>,
    /// Entries of A assembled at s: (index into A's values, B row, B column).
    asm_ptr: Vec<usize>,
    asm: Vec<(usize, usize, usize)>,
    /// L + U entries (strict L, U with its diagonal) if no pivot is delayed.
    fill: usize,
    /// Parent supernode (NONE at a root) and the flops of each subtree
    /// (partial LU of its fronts without delays).
    parent: Vec<usize>,
    work: Vec<f64>,
}

impl MfSymbolic {
    /// Order the pattern of A + A^T by AMD and build the supernodal tree.
    pub(crate) fn new(pat: SymbolicSparseColMatRef<'_, usize>) -> Result<Self> {
        let n = pat.ncols();
        if pat.nrows() != n {
            return Err(VelumError::solver("multifrontal LU", "matrix is not square"));
        }
        let s = symmetric_pattern(pat);
        // faer's default supernode relaxation (amalgamation) shapes the fronts
        let params =
            CholeskySymbolicParams { supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL, ..Default::default() };
        let chol = factorize_symbolic_cholesky(s.as_ref(), Side::Upper, SymmetricOrdering::Amd, params)
            .map_err(|e| VelumError::solver("multifrontal symbolic", format!("{e:?}")))?;
        let (fwd, inv) = match chol.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (f.to_vec(), i.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        // supernodes [begin, end) and their row structures below the diagonal block
        let (begin, end, rows_ptr, rows) = match chol.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => {
                let ns = sn.n_supernodes();
                let mut rows_ptr = Vec::with_capacity(ns + 1);
                let mut rows = Vec::new();
                rows_ptr.push(0);
                for s in 0..ns {
                    let mut r: Vec<usize> = sn.supernode(s).pattern().to_vec();
                    r.sort_unstable();
                    rows.extend_from_slice(&r);
                    rows_ptr.push(rows.len());
                }
                (sn.supernode_begin().to_vec(), sn.supernode_end().to_vec(), rows_ptr, rows)
            }
            // faer keeps tiny problems simplicial: one column per supernode
            SymbolicCholeskyRaw::Simplicial(sc) => {
                let (cp, ri) = (sc.col_ptr(), sc.row_idx());
                let mut rows_ptr = vec![0usize];
                let mut rows = Vec::new();
                for j in 0..n {
                    let mut r: Vec<usize> = ri[cp[j]..cp[j + 1]].iter().copied().filter(|&i| i > j).collect();
                    r.sort_unstable();
                    rows.extend_from_slice(&r);
                    rows_ptr.push(rows.len());
                }
                ((0..n).collect(), (1..=n).collect(), rows_ptr, rows)
            }
        };
        let ns = begin.len();
        let mut col_sn = vec![0usize; n];
        for s in 0..ns {
            for c in begin[s]..end[s] {
                col_sn[c] = s;
            }
        }
        let mut parent = vec![NONE; ns];
        let mut nchild = vec![0usize; ns + 1];
        for s in 0..ns {
            if rows_ptr[s + 1] > rows_ptr[s] {
                let p = col_sn[rows[rows_ptr[s]]];
                if p <= s {
                    return Err(VelumError::solver("multifrontal symbolic", "supernode tree is not ordered"));
                }
                parent[s] = p;
                nchild[p + 1] += 1;
            }
        }
        for s in 0..ns {
            nchild[s + 1] += nchild[s];
        }
        let child_ptr = nchild.clone();
        let mut children = vec![0usize; child_ptr[ns]];
        let mut pos = child_ptr.clone();
        for s in 0..ns {
            if parent[s] != NONE {
                children[pos[parent[s]]] = s;
                pos[parent[s]] += 1;
            }
        }
        // entries of A by the supernode of their smaller B index
        let (cp, ri) = (pat.col_ptr(), pat.row_idx());
        let mut cnt = vec![0usize; ns + 1];
        for j in 0..n {
            for &i in &ri[cp[j]..cp[j + 1]] {
                let m = inv[i].min(inv[j]);
                cnt[col_sn[m] + 1] += 1;
            }
        }
        for s in 0..ns {
            cnt[s + 1] += cnt[s];
        }
        let asm_ptr = cnt.clone();
        let mut asm = vec![(0usize, 0usize, 0usize); asm_ptr[ns]];
        let mut pos = asm_ptr.clone();
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                let (bi, bj) = (inv[ri[k]], inv[j]);
                let s = col_sn[bi.min(bj)];
                asm[pos[s]] = (k, bi, bj);
                pos[s] += 1;
            }
        }
        let mut fill = 0usize;
        for s in 0..ns {
            let w = end[s] - begin[s];
            let r = rows_ptr[s + 1] - rows_ptr[s];
            fill += w * w + 2 * w * r;
        }
        // subtree work: a front of c pivots and r further rows costs about
        // 2/3 c^3 + 2 c^2 r + 2 c r^2 flops (children have smaller indices)
        let mut work = vec![0.0f64; ns];
        for s in 0..ns {
            let c = (end[s] - begin[s]) as f64;
            let r = (rows_ptr[s + 1] - rows_ptr[s]) as f64;
            work[s] += 2.0 / 3.0 * c * c * c + 2.0 * c * c * r + 2.0 * c * r * r;
            if parent[s] != NONE {
                let w = work[s];
                work[parent[s]] += w;
            }
        }
        Ok(MfSymbolic { n, fwd, begin, end, rows_ptr, rows, child_ptr, children, asm_ptr, asm, fill, parent, work })
    }

    /// L + U entries (strict L plus U with its diagonal, zeros inside the
    /// dense fronts included, as MUMPS counts them) if no pivot is delayed.
    pub(crate) fn fill(&self) -> usize {
        self.fill
    }

    fn n_supernodes(&self) -> usize {
        self.begin.len()
    }

    /// Disjoint subtrees for `threads` workers and the rest of the tree (the
    /// "top"), each as a list of supernodes, children first. The heaviest
    /// subtree is split into its children (its root moves to the top) until
    /// none holds more than 1/(2 threads) of the work, or there are 8 per
    /// thread. One thread, or a small tree: no subtrees.
    pub(crate) fn split(&self, threads: usize) -> (Vec<Vec<usize>>, Vec<usize>) {
        let ns = self.n_supernodes();
        let all = || (0..ns).collect::<Vec<usize>>();
        let total: f64 = (0..ns).filter(|&s| self.parent[s] == NONE).map(|s| self.work[s]).sum();
        if threads < 2 || ns < 64 || !(total > 1e7) {
            return (Vec::new(), all());
        }
        let mut cand: Vec<usize> = (0..ns).filter(|&s| self.parent[s] == NONE).collect();
        let mut in_top = vec![false; ns];
        let limit = total / (2 * threads) as f64;
        while let Some((i, &heavy)) = cand.iter().enumerate().max_by(|a, b| self.work[*a.1].total_cmp(&self.work[*b.1])) {
            let kids = &self.children[self.child_ptr[heavy]..self.child_ptr[heavy + 1]];
            if self.work[heavy] <= limit || kids.is_empty() || cand.len() + kids.len() > 8 * threads {
                break;
            }
            cand.swap_remove(i);
            in_top[heavy] = true;
            cand.extend_from_slice(kids);
        }
        if cand.len() < 2 {
            return (Vec::new(), all());
        }
        // supernode -> subtree: walk up to the first candidate (or the top)
        let mut owner = vec![NONE; ns];
        for (t, &c) in cand.iter().enumerate() {
            owner[c] = t;
        }
        let mut tasks: Vec<Vec<usize>> = vec![Vec::new(); cand.len()];
        let mut top = Vec::new();
        for s in (0..ns).rev() {
            // parents have larger indices: owner[parent] is known when s is visited
            if owner[s] == NONE && !in_top[s] {
                let p = self.parent[s];
                owner[s] = if p == NONE { NONE } else { owner[p] };
            }
        }
        for s in 0..ns {
            if in_top[s] || owner[s] == NONE {
                top.push(s);
            } else {
                tasks[owner[s]].push(s);
            }
        }
        tasks.retain(|t| !t.is_empty());
        (tasks, top)
    }
}

/// The pattern of A + A^T (diagonal included).
fn symmetric_pattern(pat: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
    let n = pat.ncols();
    let (cp, ri) = (pat.col_ptr(), pat.row_idx());
    let mut cnt = vec![0usize; n + 1];
    for j in 0..n {
        for &i in &ri[cp[j]..cp[j + 1]] {
            cnt[j + 1] += 1;
            if i != j {
                cnt[i + 1] += 1;
            }
        }
        cnt[j + 1] += 1; // diagonal
    }
    for j in 0..n {
        cnt[j + 1] += cnt[j];
    }
    let mut idx = vec![0usize; cnt[n]];
    let mut pos = cnt.clone();
    for j in 0..n {
        idx[pos[j]] = j;
        pos[j] += 1;
        for &i in &ri[cp[j]..cp[j + 1]] {
            if i != j {
                idx[pos[j]] = i;
                pos[j] += 1;
                idx[pos[i]] = j;
                pos[i] += 1;
            }
        }
    }
    let mut col_ptr = vec![0usize; n + 1];
    let mut row_idx = Vec::with_capacity(idx.len());
    for j in 0..n {
        let mut c = idx[cnt[j]..cnt[j + 1]].to_vec();
        c.sort_unstable();
        c.dedup();
        row_idx.extend_from_slice(&c);
        col_ptr[j + 1] = row_idx.len();
    }
    SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
}

/// One factorised front: its pivots (B numbering), the rest of its row and
/// column lists, [L_11\U_11; L_21] (nf x k', column major) and U_12
/// (k' x (nf - k'), column major).
#[derive(Debug)]
struct Front<T> {
    /// The supernode (fronts are solved in supernode order whatever the threads).
    sn: usize,
    rows: Vec<usize>,
    cols: Vec<usize>,
    k: usize,
    l: Vec<T>,
    u12: Vec<T>,
}

/// A contribution block waiting for its parent (stored under the child's
/// index): row and column lists (the first `ndelay` of each are delayed
/// pivots) and the dense block.
struct Contribution<T> {
    rows: Vec<usize>,
    cols: Vec<usize>,
    ndelay: usize,
    val: Vec<T>,
}

/// Numeric factors.
#[derive(Debug)]
pub struct MfNumeric<T> {
    fronts: Vec<Front<T>>,
    /// Row and column scalings (powers of two): the factors are those of
    /// diag(dr) A diag(dc).
    dr: Vec<f64>,
    dc: Vec<f64>,
    /// Pivots delayed from a front to its parent, summed over fronts.
    pub(crate) delayed: usize,
    /// Entries stored: strict L plus U with its diagonal (dense fronts: zeros included).
    pub(crate) entries: usize,
    /// Of these, the strict L part.
    pub(crate) l_entries: usize,
}

impl<T> Default for MfNumeric<T> {
    fn default() -> Self {
        MfNumeric { fronts: Vec::new(), dr: Vec::new(), dc: Vec::new(), delayed: 0, entries: 0, l_entries: 0 }
    }
}

/// Factorise A (values on the analysed pattern) with threshold `u`.
pub(crate) fn factor<T: FactorScalar>(
    sym: &MfSymbolic,
    pat: SymbolicSparseColMatRef<'_, usize>,
    vals: &[T],
    u: f64,
    num: &mut MfNumeric<T>,
) -> Result<()> {
    if vals.len() != pat.row_idx().len() {
        return Err(VelumError::solver("multifrontal LU", "value array does not match the pattern"));
    }
    let n = sym.n;
    let ns = sym.n_supernodes();
    equilibrate(pat, vals, &mut num.dr, &mut num.dc);
    let scaled: Vec<T> = {
        let (cp, ri) = (pat.col_ptr(), pat.row_idx());
        let mut v = Vec::with_capacity(vals.len());
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                v.push(vals[k] * T::from_f64(num.dr[ri[k]] * num.dc[j]));
            }
        }
        v
    };
    num.fronts.clear();
    num.fronts.reserve(ns);
    num.delayed = 0;
    num.entries = 0;
    num.l_entries = 0;
    // independent subtrees on the rayon threads, then the top of the tree
    let (tasks, top) = sym.split(rayon::current_num_threads());
    let parts: Vec<Result<Part<T>>> = {
        use rayon::prelude::*;
        tasks.par_iter().map(|list| factor_list(sym, &scaled, list, u, Vec::new())).collect()
    };
    let mut incoming = Vec::new();
    for part in parts {
        let part = part?;
        num.absorb(part.fronts, part.delayed, part.entries, part.l_entries);
        incoming.extend(part.out);
    }
    let part = factor_list(sym, &scaled, &top, u, incoming)?;
    num.absorb(part.fronts, part.delayed, part.entries, part.l_entries);
    // the sequential order, so that solves round the same on any number of threads
    num.fronts.sort_unstable_by_key(|f| f.sn);
    Ok(())
}

/// The fronts of one list of supernodes (children before parents) and the
/// contribution blocks it leaves for supernodes outside the list.
struct Part<T> {
    fronts: Vec<Front<T>>,
    delayed: usize,
    entries: usize,
    l_entries: usize,
    out: Vec<(usize, Contribution<T>)>,
}

impl<T> MfNumeric<T> {
    fn absorb(&mut self, fronts: Vec<Front<T>>, delayed: usize, entries: usize, l_entries: usize) {
        self.fronts.extend(fronts);
        self.delayed += delayed;
        self.entries += entries;
        self.l_entries += l_entries;
    }
}

/// Factorise the supernodes of `list` in order, with the contribution blocks
/// `incoming` (child index, block) from outside the list.
fn factor_list<T: FactorScalar>(
    sym: &MfSymbolic,
    scaled: &[T],
    list: &[usize],
    u: f64,
    incoming: Vec<(usize, Contribution<T>)>,
) -> Result<Part<T>> {
    let n = sym.n;
    let mut pending: std::collections::HashMap<usize, Contribution<T>> = incoming.into_iter().collect();
    let mut part = Part { fronts: Vec::with_capacity(list.len()), delayed: 0, entries: 0, l_entries: 0, out: Vec::new() };
    let mut rpos = vec![NONE; n];
    let mut cpos = vec![NONE; n];
    let zero = T::zero_val();
    let mut front: Vec<T> = Vec::new();
    let mut kid_cbs: Vec<Contribution<T>> = Vec::new();
    for &s in list {
        let (b, e) = (sym.begin[s], sym.end[s]);
        let rs = &sym.rows[sym.rows_ptr[s]..sym.rows_ptr[s + 1]];
        let kids = &sym.children[sym.child_ptr[s]..sym.child_ptr[s + 1]];
        kid_cbs.clear();
        for c in kids {
            if let Some(cb) = pending.remove(c) {
                kid_cbs.push(cb);
            }
        }
        // row and column lists: own columns, delayed pivots, structure
        let mut rows: Vec<usize> = (b..e).collect();
        let mut cols: Vec<usize> = (b..e).collect();
        for cb in &kid_cbs {
            rows.extend_from_slice(&cb.rows[..cb.ndelay]);
            cols.extend_from_slice(&cb.cols[..cb.ndelay]);
        }
        let kfs = rows.len();
        rows.extend_from_slice(rs);
        cols.extend_from_slice(rs);
        let nf = rows.len();
        for (i, &r) in rows.iter().enumerate() {
            rpos[r] = i;
        }
        for (i, &c) in cols.iter().enumerate() {
            cpos[c] = i;
        }
        // one buffer for every front: no page faults for fresh allocations
        front.clear();
        front.resize(nf * nf, zero);
        let f = &mut front[..];
        for &(k, bi, bj) in &sym.asm[sym.asm_ptr[s]..sym.asm_ptr[s + 1]] {
            let (i, j) = (rpos[bi], cpos[bj]);
            if i == NONE || j == NONE {
                return Err(VelumError::solver("multifrontal LU", "an entry falls outside its front"));
            }
            f[j * nf + i] += scaled[k];
        }
        for cb in kid_cbs.drain(..) {
            let m = cb.rows.len();
            let lr: Vec<usize> = cb.rows.iter().map(|&r| rpos[r]).collect();
            if lr.contains(&NONE) {
                return Err(VelumError::solver("multifrontal LU", "a contribution falls outside its parent"));
            }
            for (jj, &cc) in cb.cols.iter().enumerate() {
                let j = cpos[cc];
                if j == NONE {
                    return Err(VelumError::solver("multifrontal LU", "a contribution falls outside its parent"));
                }
                let src = &cb.val[jj * m..(jj + 1) * m];
                let dst = &mut f[j * nf..(j + 1) * nf];
                for (ii, &i) in lr.iter().enumerate() {
                    dst[i] += src[ii];
                }
            }
        }
        let root = rs.is_empty();
        let k = partial_factor(f, nf, kfs, &mut rows, &mut cols, if root { 0.0 } else { u })?;
        if root && k < kfs {
            return Err(VelumError::Singular {
                what: "multifrontal LU".into(),
                detail: format!("no nonzero pivot for {} of the last {} fully summed columns", kfs - k, kfs),
            });
        }
        for &r in &rows {
            rpos[r] = NONE;
        }
        for &c in &cols {
            cpos[c] = NONE;
        }
        part.delayed += kfs - k;
        let m = nf - k;
        if !root {
            let mut val = Vec::with_capacity(m * m);
            for j in k..nf {
                val.extend_from_slice(&f[j * nf + k..(j + 1) * nf]);
            }
            pending.insert(s, Contribution { rows: rows[k..].to_vec(), cols: cols[k..].to_vec(), ndelay: kfs - k, val });
        }
        let l = f[..k * nf].to_vec();
        let mut u12 = Vec::with_capacity(k * m);
        for j in k..nf {
            u12.extend_from_slice(&f[j * nf..j * nf + k]);
        }
        part.entries += k * nf + k * m;
        part.l_entries += k * k.saturating_sub(1) / 2 + m * k;
        part.fronts.push(Front { sn: s, rows, cols, k, l, u12 });
    }
    part.out = pending.into_iter().collect();
    Ok(part)
}

/// Ruiz equilibration (Ruiz 2001), [`EQUILIBRATION_SWEEPS`] sweeps: row and
/// column scalings dr, dc (powers of two, so scaling is exact, indexed by the
/// original numbering) with the largest |dr_i a_ij dc_j| of every row and
/// column near 1, so that the pivot threshold compares like with like.
fn equilibrate<T: FactorScalar>(pat: SymbolicSparseColMatRef<'_, usize>, vals: &[T], dr: &mut Vec<f64>, dc: &mut Vec<f64>) {
    let n = pat.ncols();
    let (cp, ri) = (pat.col_ptr(), pat.row_idx());
    dr.clear();
    dr.resize(n, 1.0);
    dc.clear();
    dc.resize(n, 1.0);
    let abs: Vec<f64> = vals.iter().map(|v| v.abs_val()).collect();
    let mut rmax = vec![0.0f64; n];
    for _ in 0..EQUILIBRATION_SWEEPS {
        rmax.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            let mut cmax = 0.0f64;
            for k in cp[j]..cp[j + 1] {
                let a = dr[ri[k]] * abs[k] * dc[j];
                cmax = cmax.max(a);
                rmax[ri[k]] = rmax[ri[k]].max(a);
            }
            if cmax > 0.0 {
                dc[j] *= pow2_inv_sqrt(cmax);
            }
        }
        for i in 0..n {
            if rmax[i] > 0.0 {
                dr[i] *= pow2_inv_sqrt(rmax[i]);
            }
        }
    }
}

/// Sweeps of [`equilibrate`].
const EQUILIBRATION_SWEEPS: usize = 4;

/// The power of two nearest 1 / sqrt(x).
fn pow2_inv_sqrt(x: f64) -> f64 {
    (-(x.log2() / 2.0).round()).exp2()
}

/// Partial factorisation of the front `f` (nf x nf, column major) on its
/// first `kfs` rows and columns with threshold `u`; swaps rows and columns
/// (and their lists) so that the accepted pivots come first. Returns k', the
/// number of pivots accepted.
fn partial_factor<T: FactorScalar>(f: &mut [T], nf: usize, kfs: usize, rows: &mut [usize], cols: &mut [usize], u: f64) -> Result<usize> {
    let mut kc_end = kfs; // untried fully summed columns are [j, kc_end)
    let mut j = 0usize;
    let mut save: Vec<T> = Vec::with_capacity(nf);
    while j < kc_end {
        let j0 = j;
        // left-looking inside the block [j0, j0 + BLOCK)
        while j < kc_end && j - j0 < BLOCK {
            save.clear();
            save.extend_from_slice(&f[j * nf + j0..(j + 1) * nf]);
            {
                let (left, right) = f.split_at_mut(j * nf);
                let col = &mut right[..nf];
                for p in j0..j {
                    let up = col[p];
                    if up.abs2_val() == 0.0 {
                        continue;
                    }
                    let lp = &left[p * nf..(p + 1) * nf];
                    for i in p + 1..nf {
                        col[i] -= lp[i] * up;
                    }
                }
            }
            // squared magnitudes: no square roots in the search
            let col = &f[j * nf..(j + 1) * nf];
            let (mut ip, mut best) = (j, -1.0f64);
            for (i, v) in col.iter().enumerate().take(kfs).skip(j) {
                let a = v.abs2_val();
                if a > best {
                    best = a;
                    ip = i;
                }
            }
            let mut big = best.max(0.0);
            for v in &col[kfs..nf] {
                big = big.max(v.abs2_val());
            }
            if !best.is_finite() || !big.is_finite() {
                return Err(VelumError::Singular { what: "multifrontal LU".into(), detail: "non-finite entry in a front".into() });
            }
            if best > 0.0 && best >= u * u * big {
                if ip != j {
                    for c in 0..nf {
                        f.swap(c * nf + j, c * nf + ip);
                    }
                    rows.swap(j, ip);
                }
                let piv = f[j * nf + j];
                let col = &mut f[j * nf..(j + 1) * nf];
                for v in &mut col[j + 1..] {
                    *v = v.div_val(piv);
                }
                j += 1;
            } else {
                // restore and delay: swap with the last untried fully summed column
                f[j * nf + j0..(j + 1) * nf].copy_from_slice(&save);
                let last = kc_end - 1;
                if last != j {
                    swap_cols(f, nf, j, last);
                    cols.swap(j, last);
                }
                kc_end -= 1;
            }
        }
        let j1 = j;
        if j1 > j0 && j1 < nf {
            // the rest of the front: U rows of the block, then the Schur update
            let fm = MatMut::from_column_major_slice_mut(f, nf, nf);
            let (left, right) = fm.split_at_col_mut(j1);
            let l11 = left.rb().submatrix(j0, j0, j1 - j0, j1 - j0);
            let l21 = left.rb().submatrix(j1, j0, nf - j1, j1 - j0);
            let (top, bottom) = right.split_at_row_mut(j1);
            let mut u12 = top.submatrix_mut(j0, 0, j1 - j0, nf - j1);
            solve_unit_lower_triangular_in_place(l11, u12.rb_mut(), Par::Seq);
            matmul(bottom, Accum::Add, l21, u12.rb(), T::from_f64(-1.0), Par::Seq);
        }
        if j1 == j0 {
            break;
        }
    }
    Ok(j)
}

fn swap_cols<T: Copy>(f: &mut [T], nf: usize, a: usize, b: usize) {
    let (a, b) = (a.min(b), a.max(b));
    let (x, y) = f.split_at_mut(b * nf);
    x[a * nf..(a + 1) * nf].swap_with_slice(&mut y[..nf]);
}

/// Solve A x = b in place (`adjoint`: A^H x = b) for one right-hand side.
pub(crate) fn solve<T: FactorScalar>(sym: &MfSymbolic, num: &MfNumeric<T>, b: &mut [T], adjoint: bool) {
    let n = sym.n;
    let zero = T::zero_val();
    // A = Dr^-1 Ahat Dc^-1: A x = b -> x = Dc Ahat^-1 Dr b; A^H y = b -> y = Dr Ahat^-H Dc b
    let (din, dout) = if adjoint { (&num.dc, &num.dr) } else { (&num.dr, &num.dc) };
    let mut w = vec![zero; n];
    for p in 0..n {
        let o = sym.fwd[p];
        w[p] = b[o] * T::from_f64(din[o]);
    }
    let mut x = vec![zero; n];
    let mut tmp: Vec<T> = Vec::new();
    if !adjoint {
        // L: forward through the row lists
        for fr in &num.fronts {
            let nf = fr.rows.len();
            tmp.clear();
            tmp.extend(fr.rows.iter().map(|&r| w[r]));
            for i in 0..fr.k {
                let ti = tmp[i];
                let li = &fr.l[i * nf..(i + 1) * nf];
                for r in i + 1..nf {
                    tmp[r] -= li[r] * ti;
                }
            }
            for (v, &r) in tmp.iter().zip(&fr.rows) {
                w[r] = *v;
            }
        }
        // U: backward through the column lists
        for fr in num.fronts.iter().rev() {
            let nf = fr.rows.len();
            let k = fr.k;
            tmp.clear();
            tmp.extend(fr.rows[..k].iter().map(|&r| w[r]));
            for (c, &cc) in fr.cols[k..].iter().enumerate() {
                let xc = x[cc];
                let uc = &fr.u12[c * k..(c + 1) * k];
                for i in 0..k {
                    tmp[i] -= uc[i] * xc;
                }
            }
            for i in (0..k).rev() {
                let ui = &fr.l[i * nf..i * nf + i + 1];
                let ti = tmp[i].div_val(ui[i]);
                tmp[i] = ti;
                for r in 0..i {
                    tmp[r] -= ui[r] * ti;
                }
            }
            for i in 0..k {
                x[fr.cols[i]] = tmp[i];
            }
        }
        for p in 0..n {
            let o = sym.fwd[p];
            b[o] = x[p] * T::from_f64(dout[o]);
        }
    } else {
        // U^H: forward through the column lists
        for fr in &num.fronts {
            let nf = fr.rows.len();
            let k = fr.k;
            tmp.clear();
            tmp.extend(fr.cols.iter().map(|&c| w[c]));
            for c in 0..k {
                let uc = &fr.l[c * nf..c * nf + c + 1];
                let mut s = tmp[c];
                for i in 0..c {
                    s -= uc[i].conj_val() * tmp[i];
                }
                tmp[c] = s.div_val(uc[c].conj_val());
            }
            for c in 0..nf - k {
                let uc = &fr.u12[c * k..(c + 1) * k];
                let mut s = tmp[k + c];
                for i in 0..k {
                    s -= uc[i].conj_val() * tmp[i];
                }
                tmp[k + c] = s;
            }
            for (v, &c) in tmp.iter().zip(&fr.cols) {
                w[c] = *v;
            }
        }
        // pivot k's value moves from its column to its row
        for fr in &num.fronts {
            for i in 0..fr.k {
                x[fr.rows[i]] = w[fr.cols[i]];
            }
        }
        // L^H: backward through the row lists
        for fr in num.fronts.iter().rev() {
            let nf = fr.rows.len();
            let k = fr.k;
            tmp.clear();
            tmp.extend(fr.rows.iter().map(|&r| x[r]));
            for i in (0..k).rev() {
                let li = &fr.l[i * nf..(i + 1) * nf];
                let mut s = tmp[i];
                for r in i + 1..nf {
                    s -= li[r].conj_val() * tmp[r];
                }
                tmp[i] = s;
            }
            for i in 0..k {
                x[fr.rows[i]] = tmp[i];
            }
        }
        for p in 0..n {
            let o = sym.fwd[p];
            b[o] = x[p] * T::from_f64(dout[o]);
        }
    }
}

/// Solve for every column of `rhs`.
pub(crate) fn solve_mat<T: FactorScalar>(sym: &MfSymbolic, num: &MfNumeric<T>, mut rhs: MatMut<'_, T>, adjoint: bool) {
    let n = rhs.nrows();
    let mut buf = vec![T::zero_val(); n];
    for j in 0..rhs.ncols() {
        for i in 0..n {
            buf[i] = rhs[(i, j)];
        }
        solve(sym, num, &mut buf, adjoint);
        for i in 0..n {
            rhs[(i, j)] = buf[i];
        }
    }
}
