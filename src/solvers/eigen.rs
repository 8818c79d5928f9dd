//! Generalised eigenproblem J x = lambda M x by shift-invert Krylov-Schur.
//!
//! J = dR/dq = -K and M = -dR/d(dq/dt) = C (K, C from the assembly, R = -r),
//! at a steady state. Perturbations grow as exp(lambda t), lambda = sigma + i omega.
//! M may be singular (pressures, constraints): those eigenvalues are infinite.
//!
//! For a shift s (real or complex) we factorise A = J - s M once (faer sparse
//! LU on the shared symbolic analysis) and run Krylov-Schur on the operator
//!
//!   T = (J - s M)^{-1} M,   T y = nu y  <=>  lambda = s + 1/nu.
//!
//! M is applied from a compact copy holding only its nonzeros ([`CompactM`]).
//! Infinite eigenvalues map to nu = 0 and are never among the largest |nu|
//! (any |nu| below 1e-6 ||T|| is dropped: round-off splits the index-2 Jordan
//! blocks of nu = 0 into |nu| ~ sqrt(eps) ||T||); the start vector is T^3
//! applied to a random vector, so it has no component in the infinite
//! eigenspace. Two Krylov-Schur implementations ([`KrylovMethod`]):
//!
//! * `Velum` (default): complex arithmetic with a subspace of
//!   m = max(2 nev + 16, 28) vectors, thick restart on the wanted Ritz vectors
//!   ([`krylov_schur`]), a Ritz pair converged when its residual
//!   |b^H y| <= tol |nu| (relative to its own nu). For a real shift the
//!   complex operator costs one real solve with two right-hand sides.
//!   Falls back to `Faer` if it has not converged after
//!   [`VELUM_MAX_RESTARTS`] restarts.
//! * `Faer`: faer's `partial_eigen` (whose subspace is never below 32..64
//!   vectors, i.e. >= 64 solves); its tolerance is absolute on the nu scale,
//!   so it is scaled by a power-iteration estimate of |nu_max|.
//!
//! Every reported pair is checked independently: residual =
//! ||J x - lambda M x||_2 / ||x||_2, and residual_rel = residual /
//! (||J||_1 + |lambda| ||M||_1); `converged` needs Krylov-Schur convergence
//! and residual_rel below `accept_tol`.

use super::linear::{LuScalar, SparseLu, SymbolicFactor};
use crate::assembly::spmv;
use crate::error::{Result, VelumError};
use faer::c64;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::eigen::{partial_eigen, partial_eigen_scratch, PartialEigenParams};
use faer::matrix_free::LinOp;
use faer::sparse::SymbolicSparseColMat;
use faer::{Mat, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};

/// Settings of one shift-invert solve.
#[derive(Debug, Clone, Copy)]
pub struct EigenSettings {
    pub nev: usize,
    pub tol: f64,
    pub max_dim: usize,
    pub max_restarts: usize,
    /// Largest residual_rel for a pair to count as converged.
    pub accept_tol: f64,
    /// Seed of the random start vector.
    pub seed: u64,
    /// Krylov-Schur implementation.
    pub method: KrylovMethod,
    /// Reuse the numeric LU storage of the previous solve on the same symbolic
    /// factorisation (1.2-1.7x faster than a first factorisation).
    pub reuse_lu: bool,
    /// Sparse LU variant of the symbolic factorisations the callers build (`linear.lu`).
    pub lu: crate::solvers::linear::LuKind,
}

/// Which Krylov-Schur runs on the shift-invert operator (`eigen.method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KrylovMethod {
    /// velum's own (complex arithmetic, subspace m = max(2 nev + 16, 28),
    /// thick restart on the wanted Ritz vectors, per-pair relative tolerance);
    /// falls back to `Faer` if it does not converge.
    #[default]
    Velum,
    /// faer's `partial_eigen` (its subspace is at least 32..64 vectors).
    Faer,
}

impl Default for EigenSettings {
    fn default() -> Self {
        EigenSettings {
            nev: 6,
            tol: 1e-10,
            max_dim: 0,
            max_restarts: 1000,
            accept_tol: 1e-8,
            seed: 12345,
            method: KrylovMethod::Velum,
            reuse_lu: true,
            lu: crate::solvers::linear::LuKind::default(),
        }
    }
}

/// One eigenpair.
#[derive(Debug, Clone, Serialize)]
pub struct EigenPair {
    pub re: f64,
    pub im: f64,
    /// ||J x - lambda M x||_2 / ||x||_2
    pub residual: f64,
    /// residual / (||J||_1 + |lambda| ||M||_1)
    pub residual_rel: f64,
    pub converged: bool,
    /// Shift that produced it.
    pub shift: [f64; 2],
    #[serde(skip)]
    pub vector: Vec<c64>,
}

impl EigenPair {
    pub fn lambda(&self) -> c64 {
        c64::new(self.re, self.im)
    }
}

/// Result of one shift.
#[derive(Debug, Clone, Serialize)]
pub struct ShiftResult {
    pub shift: [f64; 2],
    pub pairs: Vec<EigenPair>,
    pub n_converged_krylov: usize,
    pub nu_max_estimate: f64,
    /// Estimate of ||(J - sM)^{-1} M|| (infinite eigenvalues: |nu| below 1e-6 of it).
    pub operator_norm_estimate: f64,
    pub lu_seconds: f64,
    pub arnoldi_seconds: f64,
    pub lu_residual: f64,
    /// Applications of T = (J - sM)^{-1} M (one sparse solve each), start-up included.
    pub operator_applications: usize,
    /// Krylov-Schur restarts (velum's method; 0 for faer's).
    pub restarts: usize,
    /// The method that produced the pairs (velum's falls back to faer's).
    pub method: KrylovMethod,
}

/// Operator T = (J - s M)^{-1} M.
struct ShiftInvert<'a, T: LuScalar> {
    lu: &'a SparseLu<T>,
    m: &'a CompactM,
    n: usize,
    applies: std::sync::atomic::AtomicUsize,
}

impl<T: LuScalar> std::fmt::Debug for ShiftInvert<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ShiftInvert(n = {})", self.n)
    }
}

/// M in compressed columns holding only its nonzeros (M = C has far fewer
/// nonzeros than the J pattern it is assembled on: no pressure columns, no
/// stiffness couplings). Same entries in the same order as the pattern walk
/// that skips zeros, so products are bit-identical to it.
#[derive(Debug, Clone)]
pub struct CompactM {
    col_ptr: Vec<usize>,
    row_idx: Vec<u32>,
    vals: Vec<f64>,
}

impl CompactM {
    pub fn new(pattern: &SymbolicSparseColMat<usize>, m: &[f64]) -> Self {
        let cp = pattern.col_ptr();
        let ri = pattern.row_idx();
        let mut col_ptr = Vec::with_capacity(pattern.ncols() + 1);
        let mut row_idx = Vec::new();
        let mut vals = Vec::new();
        col_ptr.push(0);
        for j in 0..pattern.ncols() {
            for k in cp[j]..cp[j + 1] {
                if m[k] != 0.0 {
                    row_idx.push(ri[k] as u32);
                    vals.push(m[k]);
                }
            }
            col_ptr.push(vals.len());
        }
        CompactM { col_ptr, row_idx, vals }
    }
    pub fn nnz(&self) -> usize {
        self.vals.len()
    }
    /// y = M x.
    pub(crate) fn apply<T: LuScalar>(&self, x: &[T], y: &mut [T]) {
        y.iter_mut().for_each(|v| *v = T::zero_val());
        for j in 0..self.col_ptr.len() - 1 {
            let xj = x[j];
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let r = self.row_idx[k] as usize;
                y[r] += scale::<T>(self.vals[k], xj);
            }
        }
    }
    /// y = M x for complex x (real M: two real multiply-adds per entry).
    fn apply_c64(&self, x: &[c64], y: &mut [c64]) {
        y.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
        for j in 0..self.col_ptr.len() - 1 {
            let xj = x[j];
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let r = self.row_idx[k] as usize;
                let a = self.vals[k];
                y[r].re += a * xj.re;
                y[r].im += a * xj.im;
            }
        }
    }
    /// y = M^T x for complex x (M real, so M^H = M^T).
    fn apply_t_c64(&self, x: &[c64], y: &mut [c64]) {
        for j in 0..self.col_ptr.len() - 1 {
            let mut acc = c64::new(0.0, 0.0);
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                acc += x[self.row_idx[k] as usize] * self.vals[k];
            }
            y[j] = acc;
        }
    }
    /// [yr | yi] = M [Re x | Im x] for complex x into one real n x 2 column-major buffer.
    fn apply_split(&self, x: &[c64], y: &mut [f64]) {
        let n = x.len();
        y.iter_mut().for_each(|v| *v = 0.0);
        let (yr, yi) = y.split_at_mut(n);
        for j in 0..self.col_ptr.len() - 1 {
            let xj = x[j];
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let r = self.row_idx[k] as usize;
                yr[r] += self.vals[k] * xj.re;
                yi[r] += self.vals[k] * xj.im;
            }
        }
    }
}

/// M x for real M and a column of scalars (walking the full pattern).
fn m_apply<T: LuScalar>(pattern: &SymbolicSparseColMat<usize>, m: &[f64], x: &[T], y: &mut [T]) {
    y.iter_mut().for_each(|v| *v = T::zero_val());
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    for j in 0..pattern.ncols() {
        let xj = x[j];
        for k in cp[j]..cp[j + 1] {
            let mk = m[k];
            if mk != 0.0 {
                y[ri[k]] += scale::<T>(mk, xj);
            }
        }
    }
}

fn scale<T: LuScalar>(a: f64, x: T) -> T {
    T::from_f64(a) * x
}

impl<T: LuScalar> ShiftInvert<'_, T> {
    /// y = T x on a complex vector: one complex solve (complex shift), or one
    /// real solve with the two right-hand sides M Re x, M Im x (real shift).
    fn apply_complex(&self, x: &[c64], y: &mut [c64], buf: &mut Vec<T>, stack: &mut MemStack) {
        let n = self.n;
        self.applies.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if <T as faer::traits::ComplexField>::IS_REAL {
            buf.resize(2 * n, T::zero_val());
            // T = f64 here: reinterpret the buffer through from_f64 / to_c64
            let mut tmp = vec![0.0f64; 2 * n];
            self.m.apply_split(x, &mut tmp);
            for i in 0..2 * n {
                buf[i] = T::from_f64(tmp[i]);
            }
            let _ = self.lu.solve_with_stack(MatMut::from_column_major_slice_mut(&mut buf[..], n, 2), stack);
            for i in 0..n {
                y[i] = c64::new(buf[i].to_c64().re, buf[n + i].to_c64().re);
            }
        } else {
            buf.resize(n, T::zero_val());
            self.m.apply_c64(x, y);
            for i in 0..n {
                buf[i] = T::from_c64(y[i]);
            }
            let _ = self.lu.solve_with_stack(MatMut::from_column_major_slice_mut(&mut buf[..], n, 1), stack);
            for i in 0..n {
                y[i] = buf[i].to_c64();
            }
        }
    }
}

impl<T: LuScalar> LinOp<T> for ShiftInvert<'_, T> {
    fn apply_scratch(&self, rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::and(self.lu.solve_scratch(rhs_ncols), StackReq::new::<T>(self.n * rhs_ncols))
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, mut out: MatMut<'_, T>, rhs: MatRef<'_, T>, _par: Par, stack: &mut MemStack) {
        let n = self.n;
        self.applies.fetch_add(rhs.ncols(), std::sync::atomic::Ordering::Relaxed);
        let mut x = vec![T::zero_val(); n];
        let mut y = vec![T::zero_val(); n];
        for c in 0..rhs.ncols() {
            for i in 0..n {
                x[i] = rhs[(i, c)];
            }
            self.m.apply(&x, &mut y);
            {
                let ym = MatMut::from_column_major_slice_mut(&mut y, n, 1);
                let _ = self.lu.solve_with_stack(ym, stack);
            }
            for i in 0..n {
                out[(i, c)] = y[i];
            }
        }
    }
    fn conj_apply(&self, mut out: MatMut<'_, T>, rhs: MatRef<'_, T>, par: Par, stack: &mut MemStack) {
        let mut tmp = Mat::<T>::zeros(rhs.nrows(), rhs.ncols());
        for c in 0..rhs.ncols() {
            for i in 0..rhs.nrows() {
                tmp[(i, c)] = rhs[(i, c)].conj_val();
            }
        }
        let mut res = Mat::<T>::zeros(rhs.nrows(), rhs.ncols());
        self.apply(res.as_mut(), tmp.as_ref(), par, stack);
        for c in 0..rhs.ncols() {
            for i in 0..rhs.nrows() {
                out[(i, c)] = res[(i, c)].conj_val();
            }
        }
    }
}

/// Simple deterministic pseudo-random numbers (xorshift) for start vectors.
fn random_vec(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

/// 1-norm (max column sum) of a pattern matrix.
pub(crate) fn norm1(pattern: &SymbolicSparseColMat<usize>, vals: &[f64]) -> f64 {
    let cp = pattern.col_ptr();
    (0..pattern.ncols()).map(|j| vals[cp[j]..cp[j + 1]].iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// ||J x - lambda M x||_2 / ||x||_2 with J = -K, M = C.
pub(crate) fn pair_residual(pattern: &SymbolicSparseColMat<usize>, k: &[f64], c: &[f64], lambda: c64, x: &[c64]) -> f64 {
    let n = x.len();
    let xr: Vec<f64> = x.iter().map(|z| z.re).collect();
    let xi: Vec<f64> = x.iter().map(|z| z.im).collect();
    let mut kr = vec![0.0; n];
    let mut ki = vec![0.0; n];
    let mut cr = vec![0.0; n];
    let mut ci = vec![0.0; n];
    spmv(pattern, k, &xr, &mut kr);
    spmv(pattern, k, &xi, &mut ki);
    spmv(pattern, c, &xr, &mut cr);
    spmv(pattern, c, &xi, &mut ci);
    let mut rn = 0.0;
    let mut xn = 0.0;
    for i in 0..n {
        // J x = -K x ; lambda M x = lambda (cr + i ci)
        let jx = c64::new(-kr[i], -ki[i]);
        let mx = c64::new(cr[i], ci[i]);
        let r = jx - lambda * mx;
        rn += r.norm_sqr();
        xn += x[i].norm_sqr();
    }
    if xn == 0.0 {
        f64::INFINITY
    } else {
        (rn / xn).sqrt()
    }
}

/// Shift-invert Krylov-Schur about one shift `s`. `k`, `c` are K = dr/dq and
/// C = dr/d(dq/dt) on `sym.pattern`.
pub fn shift_invert(sym: &SymbolicFactor, k: &[f64], c: &[f64], s: c64, st: &EigenSettings) -> Result<ShiftResult> {
    if s.im == 0.0 {
        let vals: Vec<f64> = k.iter().zip(c).map(|(kk, cc)| -kk - s.re * cc).collect();
        run::<f64>(sym, k, c, s, vals, st)
    } else {
        let vals: Vec<c64> = k.iter().zip(c).map(|(kk, cc)| c64::new(-kk - s.re * cc, -s.im * cc)).collect();
        run::<c64>(sym, k, c, s, vals, st)
    }
}

/// [`shift_invert`] for several shifts, in a rayon `par_iter` (one complex LU
/// per shift; with two threads the second core takes the second shift, memory
/// for one factorisation per thread). Results in the order of `shifts`.
pub(crate) fn shift_invert_many(
    sym: &SymbolicFactor,
    k: &[f64],
    c: &[f64],
    shifts: &[c64],
    st: &EigenSettings,
) -> Result<Vec<ShiftResult>> {
    use rayon::prelude::*;
    shifts.par_iter().map(|&s| shift_invert(sym, k, c, s, st)).collect()
}

/// Relative distance |l1 - l2| < MERGE_TOL (1 + |l1|) under which two pairs
/// found from different shifts are one eigenvalue.
pub(crate) const MERGE_TOL: f64 = 1e-7;

/// What a multi-shift scan found.
#[derive(Debug, Clone)]
pub struct MultiShift {
    /// Each shift's own result, in the order of the shifts.
    pub per_shift: Vec<ShiftResult>,
    /// The pairs of all shifts merged ([`merge_shifts`] with [`MERGE_TOL`]),
    /// by decreasing real part; with `conjugates`, completed by the conjugate
    /// of every complex pair ([`with_conjugates`]).
    pub pairs: Vec<EigenPair>,
    /// Wall time of all shifts together.
    pub seconds: f64,
}

/// Eigenpairs near several shifts: the one multi-shift loop of velum (shifts
/// in parallel on the rayon pool, [`shift_invert_many`]), merged.
pub(crate) fn multi_shift(
    sym: &SymbolicFactor,
    k: &[f64],
    c: &[f64],
    shifts: &[c64],
    st: &EigenSettings,
    conjugates: bool,
) -> Result<MultiShift> {
    let t0 = std::time::Instant::now();
    let per_shift = shift_invert_many(sym, k, c, shifts, st)?;
    let merged = merge_shifts(&per_shift, MERGE_TOL);
    let pairs = if conjugates { with_conjugates(merged, MERGE_TOL) } else { merged };
    Ok(MultiShift { per_shift, pairs, seconds: t0.elapsed().as_secs_f64() })
}

impl MultiShift {
    /// Sum of the LU times of all shifts.
    pub fn lu_seconds(&self) -> f64 {
        self.per_shift.iter().map(|r| r.lu_seconds).sum()
    }
    /// Sum of the Krylov times of all shifts.
    pub fn arnoldi_seconds(&self) -> f64 {
        self.per_shift.iter().map(|r| r.arnoldi_seconds).sum()
    }
}

fn to_t<T: LuScalar>(x: f64) -> T {
    T::from_f64(x)
}

fn to_c64<T: LuScalar>(x: T) -> c64 {
    x.to_c64()
}

/// The numeric LU of a shift-invert solve: in the storage of the previous
/// solve on the same symbolic factorisation ([`SparseLu::reusing`]) when
/// `reuse` (the setting `eigen.reuse_lu`), else new.
fn lu_for<T: LuScalar>(sym: &SymbolicFactor, reuse: bool) -> SparseLu<T> {
    if reuse {
        SparseLu::reusing(sym)
    } else {
        SparseLu::new(sym)
    }
}

fn run<T: LuScalar>(sym: &SymbolicFactor, k: &[f64], c: &[f64], s: c64, vals: Vec<T>, st: &EigenSettings) -> Result<ShiftResult> {
    let n = sym.pattern.nrows();
    let t0 = std::time::Instant::now();
    let mut lu = lu_for::<T>(sym, st.reuse_lu);
    lu.factor(&vals)?;
    drop(vals);
    let lu_seconds = t0.elapsed().as_secs_f64();
    let mc = CompactM::new(&sym.pattern, c);
    let op = ShiftInvert { lu: &lu, m: &mc, n, applies: Default::default() };
    let par = Par::Seq;
    let mut mem = MemBuffer::new(StackReq::or(op.apply_scratch(1, par), lu.solve_scratch(2)));
    // start vector: T * random
    let r = random_vec(n, st.seed);
    let mut v = Mat::<T>::zeros(n, 1);
    for i in 0..n {
        v[(i, 0)] = to_t::<T>(r[i]);
    }
    let mut w = Mat::<T>::zeros(n, 1);
    op.apply(w.as_mut(), v.as_ref(), par, MemStack::new(&mut mem));
    // ||T r|| / ||r|| of a random r estimates ||T|| (T restricted to the
    // infinite eigenspace is nilpotent, so only this first product sees it)
    let t_norm = {
        let wn = (0..n).map(|i| to_c64(w[(i, 0)]).norm_sqr()).sum::<f64>().sqrt();
        let rn = r.iter().map(|x| x * x).sum::<f64>().sqrt();
        wn / rn.max(1e-300)
    };
    // check the factorisation by the residual of one solve
    let lu_residual = {
        let mut b = vec![T::zero_val(); n];
        let vv: Vec<T> = (0..n).map(|i| v[(i, 0)]).collect();
        m_apply(&sym.pattern, c, &vv, &mut b);
        let x: Vec<T> = (0..n).map(|i| w[(i, 0)]).collect();
        lu.relative_residual(&x, &b)
    };
    if !(lu_residual < 1e-6) {
        return Err(VelumError::Singular {
            what: "shift-invert LU".into(),
            detail: format!("relative residual {lu_residual:.3e} at shift {s}: J - sigma M singular (shift on an eigenvalue?)"),
        });
    }
    let nev = st.nev.min(n);
    let t1 = std::time::Instant::now();
    // (nu, vector, Krylov-converged) of the wanted pairs, and |nu_max|
    let mut found: Option<(Vec<(c64, Vec<c64>, bool)>, usize, f64, usize)> = None;
    let mut method = st.method;
    let m_dim = if st.max_dim == 0 { (2 * nev + 16).max(28) } else { st.max_dim };
    if method == KrylovMethod::Velum && m_dim + 2 < n {
        // two more products: the start vector T^3 r has no component in the
        // infinite eigenspace (Jordan chains of nu = 0 have length <= 2 here)
        let mut x: Vec<c64> = (0..n).map(|i| to_c64(w[(i, 0)])).collect();
        let mut y = vec![c64::new(0.0, 0.0); n];
        let mut buf = Vec::new();
        for _ in 0..2 {
            let nrm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            if nrm == 0.0 {
                break;
            }
            x.iter_mut().for_each(|z| *z *= 1.0 / nrm);
            op.apply_complex(&x, &mut y, &mut buf, MemStack::new(&mut mem));
            std::mem::swap(&mut x, &mut y);
        }
        if x.iter().all(|z| z.norm_sqr() == 0.0) {
            return Err(VelumError::solver("eigen", "M annihilates the start vector (M = 0?)"));
        }
        let mut apply = |xx: &[c64], yy: &mut [c64]| op.apply_complex(xx, yy, &mut buf, MemStack::new(&mut mem));
        match krylov_schur(n, &mut apply, &x, nev, m_dim, st.tol, st.max_restarts.min(VELUM_MAX_RESTARTS), st.seed) {
            Some(ks) if ks.pairs.iter().all(|p| p.2) => {
                let numax = ks.pairs.iter().map(|p| p.0.norm()).fold(0.0, f64::max);
                let nc = ks.pairs.iter().filter(|p| p.2).count();
                found = Some((ks.pairs, nc, numax, ks.restarts));
            }
            _ => method = KrylovMethod::Faer,
        }
    }
    if found.is_none() {
        // faer's Krylov-Schur: a few power iterations for |nu_max| (its tolerance is absolute)
        let mut nu_est = 0.0;
        for _ in 0..8 {
            let nrm = (0..n).map(|i| to_c64(w[(i, 0)]).norm_sqr()).sum::<f64>().sqrt();
            if nrm == 0.0 {
                break;
            }
            for i in 0..n {
                v[(i, 0)] = w[(i, 0)] * to_t::<T>(1.0 / nrm);
            }
            op.apply(w.as_mut(), v.as_ref(), par, MemStack::new(&mut mem));
            nu_est = (0..n).map(|i| to_c64(w[(i, 0)]).norm_sqr()).sum::<f64>().sqrt();
        }
        if nu_est == 0.0 {
            return Err(VelumError::solver("eigen", "M annihilates the start vector (M = 0?)"));
        }
        let nrm = (0..n).map(|i| to_c64(w[(i, 0)]).norm_sqr()).sum::<f64>().sqrt();
        for i in 0..n {
            v[(i, 0)] = w[(i, 0)] * to_t::<T>(1.0 / nrm);
        }
        let params = PartialEigenParams {
            max_dim: if st.max_dim == 0 { (2 * nev + 16).max(48) } else { st.max_dim },
            max_restarts: st.max_restarts,
            ..Default::default()
        };
        let mut vecs = Mat::<c64>::zeros(n, nev);
        let mut vals_out = vec![c64::new(0.0, 0.0); nev];
        let req = partial_eigen_scratch::<T>(&op, nev, par, params);
        let mut emem = MemBuffer::new(req);
        let info = partial_eigen::<T>(vecs.as_mut(), &mut vals_out, &op, v.col(0), st.tol * nu_est, par, MemStack::new(&mut emem), params);
        let pairs = (0..nev).map(|idx| (vals_out[idx], (0..n).map(|i| vecs[(i, idx)]).collect(), idx < info.n_converged_eigen)).collect();
        found = Some((pairs, info.n_converged_eigen, nu_est, 0));
    }
    let (found, n_conv, nu_est, restarts) = found.unwrap();
    let arnoldi_seconds = t1.elapsed().as_secs_f64();
    let jn = norm1(&sym.pattern, k);
    let mn = norm1(&sym.pattern, c);
    let mut pairs = Vec::new();
    for (nu, x, kconv) in found {
        // infinite eigenvalues: nu = 0 up to round-off of the operator norm
        if !(nu.norm() > 1e-10 * nu_est) || !(nu.norm() > 1e-6 * t_norm) || !nu.re.is_finite() {
            continue;
        }
        let lambda = s + c64::new(1.0, 0.0) / nu;
        let res = pair_residual(&sym.pattern, k, c, lambda, &x);
        let rel = res / (jn + lambda.norm() * mn).max(1e-300);
        pairs.push(EigenPair {
            re: lambda.re,
            im: lambda.im,
            residual: res,
            residual_rel: rel,
            converged: kconv && rel < st.accept_tol,
            shift: [s.re, s.im],
            vector: x,
        });
    }
    let operator_applications = op.applies.load(std::sync::atomic::Ordering::Relaxed);
    if st.reuse_lu {
        lu.recycle();
    }
    Ok(ShiftResult {
        shift: [s.re, s.im],
        pairs,
        n_converged_krylov: n_conv,
        nu_max_estimate: nu_est,
        operator_norm_estimate: t_norm,
        lu_seconds,
        arnoldi_seconds,
        lu_residual,
        operator_applications,
        restarts,
        method,
    })
}

/// Restarts of velum's Krylov-Schur before it hands over to faer's.
pub(crate) const VELUM_MAX_RESTARTS: usize = 60;

/// Result of [`krylov_schur`]: (Ritz value nu, Ritz vector, converged) of the
/// wanted pairs in order of decreasing |nu|, and the number of restarts.
struct KsResult {
    pairs: Vec<(c64, Vec<c64>, bool)>,
    restarts: usize,
}

/// Krylov-Schur (Stewart 2002) for the `nev` eigenvalues of largest modulus of
/// a complex linear operator, in complex arithmetic with a subspace of `m`
/// vectors. The Krylov decomposition A V_m = V_m S + v_m b^H (V orthonormal,
/// classical Gram-Schmidt with one full reorthogonalisation) is expanded to m
/// vectors; the Ritz pairs (theta_i, y_i) of S give residuals
/// ||A V y - theta V y|| = |b^H y| (||y|| = 1), converged when below
/// tol |theta_i|. Restart: the p = (nev + m)/2 Ritz vectors of largest
/// |theta| span an invariant subspace of S; with Y_p = Q R (thin QR) the
/// decomposition A (V Q) = (V Q)(Q^H S Q) + v_m (b^H Q) is again of
/// Krylov-Schur form and the expansion continues from column p. Returns None
/// when S Q = Q (Q^H S Q) fails to hold (nearly defective Ritz vectors): the
/// caller then uses faer's implementation.
/// One classical Gram-Schmidt pass of w against the first `k` columns of V:
/// c = V_k^H w, w <- w - V_k c (c left in `coef[0..k]`; called twice for
/// re-orthogonalisation).
fn orthogonalise(v: &Mat<c64>, k: usize, w: &mut [c64], coef: &mut Mat<c64>) {
    use faer::linalg::matmul::matmul;
    use faer::Accum;
    let n = w.len();
    let one = c64::new(1.0, 0.0);
    let vk = v.as_ref().subcols(0, k);
    let mut ck = coef.as_mut().subrows_mut(0, k);
    matmul(ck.as_mut(), Accum::Replace, vk.adjoint(), MatRef::from_column_major_slice(w, n, 1), one, Par::Seq);
    matmul(MatMut::from_column_major_slice_mut(w, n, 1), Accum::Add, vk, ck.as_ref(), -one, Par::Seq);
}

#[allow(clippy::too_many_arguments)]
fn krylov_schur(
    n: usize,
    apply: &mut dyn FnMut(&[c64], &mut [c64]),
    v0: &[c64],
    nev: usize,
    m: usize,
    tol: f64,
    max_restarts: usize,
    seed: u64,
) -> Option<KsResult> {
    use faer::linalg::matmul::matmul;
    use faer::Accum;
    let zero = c64::new(0.0, 0.0);
    let one = c64::new(1.0, 0.0);
    if nev == 0 || m <= nev || m + 1 > n {
        return None;
    }
    let mut v = Mat::<c64>::zeros(n, m + 1);
    let mut h = Mat::<c64>::zeros(m + 1, m);
    let nrm = v0.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
    if !(nrm > 0.0) {
        return None;
    }
    for i in 0..n {
        v[(i, 0)] = v0[i] * (1.0 / nrm);
    }
    let mut w = vec![zero; n];
    let mut x = vec![zero; n];
    let mut coef = Mat::<c64>::zeros(m + 1, 1);
    let mut k = 0usize;
    let mut restarts = 0usize;
    loop {
        // expand columns k..m
        for j in k..m {
            for i in 0..n {
                x[i] = v[(i, j)];
            }
            apply(&x, &mut w);
            let mut hsum = vec![zero; j + 1];
            for _pass in 0..2 {
                orthogonalise(&v, j + 1, &mut w, &mut coef);
                for i in 0..=j {
                    hsum[i] += coef[(i, 0)];
                }
            }
            for i in 0..=j {
                h[(i, j)] += hsum[i];
            }
            let beta = w.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            let hn = hsum.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            if !(beta > 1e-12 * hn.max(1e-300)) {
                // invariant subspace: continue with a random vector orthogonal to V
                let r = random_vec(n, seed.wrapping_add(7 + j as u64));
                for i in 0..n {
                    w[i] = c64::new(r[i], 0.0);
                }
                for _pass in 0..2 {
                    orthogonalise(&v, j + 1, &mut w, &mut coef);
                }
                let b2 = w.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
                if !(b2 > 0.0) {
                    return None;
                }
                for i in 0..n {
                    v[(i, j + 1)] = w[i] * (1.0 / b2);
                }
                h[(j + 1, j)] = zero;
            } else {
                for i in 0..n {
                    v[(i, j + 1)] = w[i] * (1.0 / beta);
                }
                h[(j + 1, j)] = c64::new(beta, 0.0);
            }
        }
        // Ritz pairs of S = H[0..m, 0..m]
        let sm = h.as_ref().subrows(0, m).to_owned();
        let eig = sm.eigen().ok()?;
        let theta: Vec<c64> = (0..m).map(|i| eig.S()[i]).collect();
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| theta[b].norm().partial_cmp(&theta[a].norm()).unwrap_or(std::cmp::Ordering::Equal));
        let mut y = Mat::<c64>::zeros(m, m);
        for (c, &i) in order.iter().enumerate() {
            let col = eig.U().col(i);
            let nn = (0..m).map(|r| col[r].norm_sqr()).sum::<f64>().sqrt().max(1e-300);
            for r in 0..m {
                y[(r, c)] = col[r] * (1.0 / nn);
            }
        }
        let conv: Vec<bool> = (0..nev)
            .map(|c| {
                let res: c64 = (0..m).map(|r| h[(m, r)] * y[(r, c)]).sum();
                res.norm() <= tol * theta[order[c]].norm()
            })
            .collect();
        if conv.iter().all(|&b| b) || restarts >= max_restarts {
            let mut xv = Mat::<c64>::zeros(n, nev);
            matmul(xv.as_mut(), Accum::Replace, v.as_ref().subcols(0, m), y.as_ref().subcols(0, nev), one, Par::Seq);
            let pairs = (0..nev).map(|c| (theta[order[c]], (0..n).map(|i| xv[(i, c)]).collect(), conv[c])).collect();
            return Some(KsResult { pairs, restarts });
        }
        // thick restart on the p wanted Ritz vectors
        let p = ((nev + m) / 2).clamp(nev + 1, m - 1);
        let qr = y.as_ref().subcols(0, p).qr();
        let q = qr.compute_thin_Q();
        let mut sq = Mat::<c64>::zeros(m, p);
        matmul(sq.as_mut(), Accum::Replace, sm.as_ref(), q.as_ref(), one, Par::Seq);
        let mut snew = Mat::<c64>::zeros(p, p);
        matmul(snew.as_mut(), Accum::Replace, q.as_ref().adjoint(), sq.as_ref(), one, Par::Seq);
        // invariance check: || S Q - Q S_p || small against ||S||
        let mut e = sq.clone();
        matmul(e.as_mut(), Accum::Add, q.as_ref(), snew.as_ref(), -one, Par::Seq);
        let snorm = sm.norm_l2().max(1e-300);
        if !(e.norm_l2() <= 1e-8 * snorm) {
            return None;
        }
        let mut vq = Mat::<c64>::zeros(n, p);
        matmul(vq.as_mut(), Accum::Replace, v.as_ref().subcols(0, m), q.as_ref(), one, Par::Seq);
        let bnew: Vec<c64> = (0..p).map(|c| (0..m).map(|r| h[(m, r)] * q[(r, c)]).sum()).collect();
        for c in 0..p {
            for i in 0..n {
                v[(i, c)] = vq[(i, c)];
            }
        }
        for i in 0..n {
            v[(i, p)] = v[(i, m)];
        }
        h.fill(zero);
        for c in 0..p {
            for r in 0..p {
                h[(r, c)] = snew[(r, c)];
            }
            h[(p, c)] = bnew[c];
        }
        k = p;
        restarts += 1;
    }
}

/// Merge the pairs of several shifts, dropping duplicates (|dl| < tol (1 + |l|))
/// and keeping the smaller residual; sorted by decreasing real part.
pub fn merge_shifts(results: &[ShiftResult], tol: f64) -> Vec<EigenPair> {
    let mut all: Vec<EigenPair> = Vec::new();
    for r in results {
        for p in &r.pairs {
            let l = p.lambda();
            if let Some(q) = all.iter_mut().find(|q| (q.lambda() - l).norm() < tol * (1.0 + l.norm())) {
                if p.residual_rel < q.residual_rel {
                    *q = p.clone();
                }
            } else {
                all.push(p.clone());
            }
        }
    }
    all.sort_by(|a, b| b.re.total_cmp(&a.re));
    all
}

extern "C" fn capped_shift_count(n: usize, nh: usize) -> usize {
    let _ = nh;
    if n < 30 {
        2
    } else if n < 60 {
        4
    } else if n < 150 {
        12
    } else {
        32
    }
}
extern "C" fn capped_deflation_window(n: usize, nh: usize) -> usize {
    let _ = nh;
    if n < 30 {
        2
    } else if n < 60 {
        4
    } else if n < 150 {
        10
    } else {
        let m = n.min(589) as f64;
        (m / m.log2()) as usize
    }
}

/// J and M are real, so the conjugate of every eigenpair is one too: add the
/// conjugates that a complex shift did not return (same residual, conjugated
/// vector), keeping the order by decreasing real part.
pub(crate) fn with_conjugates(pairs: Vec<EigenPair>, tol: f64) -> Vec<EigenPair> {
    let mut out = pairs.clone();
    for p in &pairs {
        if p.im == 0.0 {
            continue;
        }
        let c = c64::new(p.re, -p.im);
        if !out.iter().any(|q| (q.lambda() - c).norm() < tol * (1.0 + c.norm())) {
            let mut q = p.clone();
            q.im = -p.im;
            q.shift = [p.shift[0], -p.shift[1]];
            q.vector = p.vector.iter().map(|z| z.conj()).collect();
            out.push(q);
        }
    }
    out.sort_by(|a, b| {
        b.re.partial_cmp(&a.re).unwrap_or(std::cmp::Ordering::Equal).then(b.im.partial_cmp(&a.im).unwrap_or(std::cmp::Ordering::Equal))
    });
    out
}

/// Dense reference: all finite eigenvalues of J x = lambda M x (real QZ via
/// faer's `gevd_real`, eigenvalues only), for small problems and tests.
/// The QZ shift count and deflation window are capped at faer's n < 590
/// values (faer's defaults above that size are 15-40x slower, see
/// NUMERICS-NOTES); for a complex pair the second eigenvalue is taken as
/// conj(alpha_j) / beta_{j+1}. Eigenvalues with |beta| <= 1e-12 max|beta| (or
/// |lambda| >= 1e12) are infinite and dropped. Sorted by decreasing real part.
pub fn dense_eigenvalues(pattern: &SymbolicSparseColMat<usize>, k: &[f64], c: &[f64]) -> Result<Vec<c64>> {
    use faer::linalg::evd::ComputeEigenvectors;
    use faer::linalg::gevd::{gevd_real, gevd_scratch, GevdParams};
    let n = pattern.nrows();
    if n > 2500 {
        return Err(VelumError::solver("dense eigen", format!("n = {n} too large for the dense reference")));
    }
    let mut j = Mat::<f64>::zeros(n, n);
    let mut m = Mat::<f64>::zeros(n, n);
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    for col in 0..n {
        for p in cp[col]..cp[col + 1] {
            j[(ri[p], col)] += -k[p];
            m[(ri[p], col)] += c[p];
        }
    }
    let mut params: GevdParams = <GevdParams as faer::Auto<f64>>::auto();
    params.schur.recommended_shift_count = capped_shift_count;
    params.schur.recommended_deflation_window = capped_deflation_window;
    let par = Par::Seq;
    let mut sre = faer::diag::Diag::<f64>::zeros(n);
    let mut sim = faer::diag::Diag::<f64>::zeros(n);
    let mut beta = faer::diag::Diag::<f64>::zeros(n);
    // (eigenvalues only: faer then skips parts of the QZ that the values need,
    // so the right eigenvectors are requested as its own high-level API does)
    let mut ur = Mat::<f64>::zeros(n, n);
    let req = gevd_scratch::<f64>(n, ComputeEigenvectors::No, ComputeEigenvectors::Yes, par, params.into());
    let mut mem = MemBuffer::new(req);
    gevd_real(
        j.as_mut(),
        m.as_mut(),
        sre.as_mut(),
        sim.as_mut(),
        beta.as_mut(),
        None,
        Some(ur.as_mut()),
        par,
        MemStack::new(&mut mem),
        params.into(),
    )
    .map_err(|e| VelumError::solver("dense eigen", format!("{e:?}")))?;
    let scale = (0..n).map(|i| beta[i].abs()).fold(0.0, f64::max).max(1e-300);
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let (a, bi, b) = (sre[i], sim[i], beta[i]);
        let pair = bi != 0.0 && i + 1 < n;
        let mut push = |l: c64, bb: f64| {
            if bb.abs() > 1e-12 * scale && l.re.is_finite() && l.im.is_finite() && l.norm() < 1e12 {
                out.push(l);
            }
        };
        push(c64::new(a / b, bi / b), b);
        if pair {
            let b2 = beta[i + 1];
            push(c64::new(a / b2, -bi / b2), b2);
            i += 2;
        } else {
            i += 1;
        }
    }
    out.sort_by(|a, b| b.re.total_cmp(&a.re));
    Ok(out)
}

// ---------------------------------------------------------------------------
// One tracked pair with its left eigenvector (the onset Newton's eigen solve).

/// y = (J - lambda M) x with J = -K, M = C, complex x.
pub(crate) fn pencil_apply(pattern: &SymbolicSparseColMat<usize>, k: &[f64], c: &[f64], lambda: c64, x: &[c64]) -> Vec<c64> {
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    let mut y = vec![c64::new(0.0, 0.0); x.len()];
    for j in 0..pattern.ncols() {
        let xj = x[j];
        for p in cp[j]..cp[j + 1] {
            y[ri[p]] += xj * (-k[p]) - lambda * xj * c[p];
        }
    }
    y
}

/// y^H = w^H (J - lambda M), returned as the column y = (J - lambda M)^H w.
pub(crate) fn pencil_apply_adjoint(pattern: &SymbolicSparseColMat<usize>, k: &[f64], c: &[f64], lambda: c64, w: &[c64]) -> Vec<c64> {
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    let lc = lambda.conj();
    (0..pattern.ncols())
        .map(|j| (cp[j]..cp[j + 1]).fold(c64::new(0.0, 0.0), |acc, p| acc + w[ri[p]] * (-k[p]) - lc * w[ri[p]] * c[p]))
        .collect()
}

/// w^H M x for real M = C on the pattern.
pub(crate) fn m_form(pattern: &SymbolicSparseColMat<usize>, c: &[f64], w: &[c64], x: &[c64]) -> c64 {
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    let mut s = c64::new(0.0, 0.0);
    for j in 0..pattern.ncols() {
        for p in cp[j]..cp[j + 1] {
            if c[p] != 0.0 {
                s += w[ri[p]].conj() * x[j] * c[p];
            }
        }
    }
    s
}

fn norm2_c(x: &[c64]) -> f64 {
    x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

fn dot_c(a: &[c64], b: &[c64]) -> c64 {
    a.iter().zip(b).fold(c64::new(0.0, 0.0), |s, (x, y)| s + x.conj() * y)
}

/// A pair followed from a nearby one, with its left eigenvector.
#[derive(Debug, Clone, Serialize)]
pub struct TrackedPair {
    /// lambda, right eigenvector x (J x = lambda M x) and its residuals.
    pub pair: EigenPair,
    /// Left eigenvector w: w^H J = lambda w^H M.
    #[serde(skip)]
    pub left: Vec<c64>,
    /// ||(J - lambda M)^H w|| / ((||J||_1 + |lambda| ||M||_1) ||w||).
    pub left_residual_rel: f64,
    /// Inverse iterations for x and for w.
    pub right_iterations: usize,
    pub left_iterations: usize,
    /// The right pair came from Krylov-Schur (no start vector, or inverse
    /// iteration did not converge / left the start vector's branch).
    pub krylov: bool,
    /// |x0^H W x| / (||x0||_W ||x||_W) with the start vector (1 without one).
    pub overlap: f64,
    pub lu_seconds: f64,
    pub seconds: f64,
    /// Solves with the LU of J - s M (direct and adjoint).
    pub solves: usize,
}

/// Weighted overlap |a^H W b| / (||a||_W ||b||_W) of two eigenvectors.
pub fn overlap(a: &[c64], b: &[c64], w: &[f64]) -> f64 {
    let mut d = c64::new(0.0, 0.0);
    let (mut na, mut nb) = (0.0, 0.0);
    for i in 0..a.len() {
        d += a[i].conj() * b[i] * w[i];
        na += a[i].norm_sqr() * w[i];
        nb += b[i].norm_sqr() * w[i];
    }
    d.norm() / (na * nb).sqrt().max(1e-300)
}

/// The eigenpair near the shift `s` continuing the branch of `x0`, and its left
/// eigenvector, on one complex LU of A = J - s M:
///
/// * right: inverse iteration x <- A^{-1} M x from x0, lambda = s + 1/theta with
///   theta = x^H A^{-1} M x / x^H x; it converges with ratio |lambda - s| /
///   |lambda_2 - s| (lambda_2 the next eigenvalue from s), so a shift at the
///   predicted eigenvalue needs a few solves. Without x0, when the residual has
///   not fallen below `target` within `max_iter` solves, or when the overlap with
///   x0 (weights `w`) drops below `min_overlap`, Krylov-Schur on the same
///   operator finds the nev pairs nearest s and `select` (default: the largest
///   overlap with x0, else the nearest to s) picks one;
/// * left: inverse iteration w <- A^{-H} M^H w (faer's adjoint solve on the same
///   factors) from w0 = x.
///
/// Residuals are relative: ||r|| / ((||J||_1 + |lambda| ||M||_1) ||x||).
#[allow(clippy::too_many_arguments)]
pub fn tracked_pair(
    sym: &SymbolicFactor,
    k: &[f64],
    c: &[f64],
    s: c64,
    x0: Option<&[c64]>,
    weights: &[f64],
    min_overlap: f64,
    st: &EigenSettings,
    select: Option<&dyn Fn(&[EigenPair]) -> Option<usize>>,
) -> Result<TrackedPair> {
    let t0 = std::time::Instant::now();
    let n = sym.pattern.nrows();
    // a shift exactly on the eigenvalue makes J - sM singular (a zero pivot,
    // which faer does not flag): keep it 1e-9 (1 + |s|) away, which costs
    // nothing in the convergence ratio |lambda - s| / |lambda_2 - s|
    let s = s + c64::new(0.6, 0.8) * (1e-9 * (1.0 + s.norm()));
    let vals: Vec<c64> = k.iter().zip(c).map(|(kk, cc)| c64::new(-kk - s.re * cc, -s.im * cc)).collect();
    let mut lu = lu_for::<c64>(sym, st.reuse_lu);
    lu.factor(&vals)?;
    drop(vals);
    let lu_seconds = t0.elapsed().as_secs_f64();
    let mc = CompactM::new(&sym.pattern, c);
    let jn = norm1(&sym.pattern, k);
    let mn = norm1(&sym.pattern, c);
    let rel = |lambda: c64, r: f64| r / (jn + lambda.norm() * mn).max(1e-300);
    // inverse iteration: converged at an operator residual tol_t, acceptable
    // (when it stalls at round-off) below accept_t
    let tol_t = 1e-12_f64.max(0.01 * st.tol);
    let accept_t = 1e-8_f64.max(st.tol);
    let max_iter = 40;
    let mut mem = MemBuffer::new(lu.solve_scratch(1));
    let mut solves = 0usize;
    let mut solve = |b: &mut [c64], adjoint: bool, solves: &mut usize| {
        *solves += 1;
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        let stack = MemStack::new(&mut mem);
        let _ = if adjoint { lu.solve_adjoint_with_stack(rhs, stack) } else { lu.solve_with_stack(rhs, stack) };
    };
    // right eigenvector by inverse iteration
    let mut right: Option<(c64, Vec<c64>, usize)> = None;
    if let Some(x0) = x0 {
        let mut x: Vec<c64> = x0.to_vec();
        let nx = norm2_c(&x).max(1e-300);
        x.iter_mut().for_each(|z| *z /= nx);
        // converged when the residual of the shift-inverted operator T = A^{-1} M,
        // ||T x - theta x|| / |theta| (x normalised), is below tol_t: the measure
        // Krylov-Schur uses, independent of the scaling of J's rows
        let mut best: Option<(f64, c64, Vec<c64>)> = None;
        for _ in 1..=max_iter {
            let mut y = vec![c64::new(0.0, 0.0); n];
            mc.apply_c64(&x, &mut y);
            solve(&mut y, false, &mut solves);
            let theta = dot_c(&x, &y);
            if theta.norm() == 0.0 || !theta.re.is_finite() {
                break;
            }
            let rt = y.iter().zip(&x).map(|(a, b)| (a - theta * b).norm_sqr()).sum::<f64>().sqrt() / theta.norm();
            let lambda = s + c64::new(1.0, 0.0) / theta;
            let ny = norm2_c(&y).max(1e-300);
            y.iter_mut().for_each(|z| *z /= ny);
            x = y;
            let stalled = best.as_ref().is_some_and(|b| rt > 0.5 * b.0);
            if best.as_ref().is_none_or(|b| rt < b.0) {
                best = Some((rt, lambda, x.clone()));
            }
            if rt < tol_t || (stalled && best.as_ref().is_some_and(|b| b.0 < accept_t)) {
                break;
            }
        }
        if let Some((r, lambda, x)) = best {
            if r < accept_t && overlap(x0, &x, weights) >= min_overlap {
                right = Some((lambda, x, solves));
            }
        }
    }
    let mut krylov = false;
    if right.is_none() {
        krylov = true;
        let cands: Vec<EigenPair> = if n < 100 {
            // small systems: the general shift-invert solve (dense fallback)
            let r = shift_invert(sym, k, c, s, st)?;
            solves += r.operator_applications;
            r.pairs
        } else {
            let op = ShiftInvert { lu: &lu, m: &mc, n, applies: Default::default() };
            let r = random_vec(n, st.seed);
            let mut x: Vec<c64> = r.iter().map(|&v| c64::new(v, 0.0)).collect();
            let mut y = vec![c64::new(0.0, 0.0); n];
            let mut buf = Vec::new();
            let mut kmem = MemBuffer::new(StackReq::or(op.apply_scratch(1, Par::Seq), lu.solve_scratch(2)));
            for _ in 0..3 {
                let nrm = norm2_c(&x).max(1e-300);
                x.iter_mut().for_each(|z| *z /= nrm);
                op.apply_complex(&x, &mut y, &mut buf, MemStack::new(&mut kmem));
                std::mem::swap(&mut x, &mut y);
            }
            let nev = st.nev.max(1);
            let m_dim = if st.max_dim == 0 { (2 * nev + 16).max(28) } else { st.max_dim };
            let mut apply = |xx: &[c64], yy: &mut [c64]| op.apply_complex(xx, yy, &mut buf, MemStack::new(&mut kmem));
            let ks = krylov_schur(n, &mut apply, &x, nev, m_dim, st.tol, st.max_restarts.min(VELUM_MAX_RESTARTS), st.seed)
                .ok_or_else(|| VelumError::not_converged("tracked eigenpair", format!("Krylov-Schur at shift {s} did not converge")))?;
            solves += op.applies.load(std::sync::atomic::Ordering::Relaxed);
            ks.pairs
                .into_iter()
                .filter(|p| p.0.norm() > 0.0 && p.0.re.is_finite())
                .map(|(nu, x, kc)| {
                    let lambda = s + c64::new(1.0, 0.0) / nu;
                    let res = pair_residual(&sym.pattern, k, c, lambda, &x);
                    let rr = rel(lambda, res);
                    EigenPair {
                        re: lambda.re,
                        im: lambda.im,
                        residual: res,
                        residual_rel: rr,
                        converged: kc && rr < st.accept_tol,
                        shift: [s.re, s.im],
                        vector: x,
                    }
                })
                .collect()
        };
        let idx = match select {
            Some(f) => f(&cands),
            None => match x0 {
                Some(x0) => cands
                    .iter()
                    .enumerate()
                    .filter(|p| p.1.converged)
                    .max_by(|a, b| overlap(x0, &a.1.vector, weights).total_cmp(&overlap(x0, &b.1.vector, weights)))
                    .map(|p| p.0),
                None => cands
                    .iter()
                    .enumerate()
                    .filter(|p| p.1.converged)
                    .min_by(|a, b| (a.1.lambda() - s).norm().total_cmp(&(b.1.lambda() - s).norm()))
                    .map(|p| p.0),
            },
        };
        let i = idx.ok_or_else(|| {
            VelumError::not_converged("tracked eigenpair", format!("no converged pair near the shift {s} continues the branch"))
        })?;
        let p = &cands[i];
        right = Some((p.lambda(), p.vector.clone(), solves));
    }
    let (lambda, x, right_solves) = right.ok_or_else(|| VelumError::not_converged("tracked eigenpair", "no right eigenvector"))?;
    // left eigenvector by inverse iteration with the adjoint operator A^{-H} M^H,
    // converged on its own residual ||y - theta w|| / |theta| like the right one
    let mut w: Vec<c64> = x.clone();
    let mut left_best: Option<(f64, Vec<c64>)> = None;
    let mut left_iterations = 0;
    for it in 1..=max_iter {
        left_iterations = it;
        let mut y = vec![c64::new(0.0, 0.0); n];
        mc.apply_t_c64(&w, &mut y);
        solve(&mut y, true, &mut solves);
        let theta = dot_c(&w, &y);
        if theta.norm() == 0.0 || !theta.re.is_finite() {
            break;
        }
        let rt = y.iter().zip(&w).map(|(a, b)| (a - theta * b).norm_sqr()).sum::<f64>().sqrt() / theta.norm();
        let ny = norm2_c(&y).max(1e-300);
        y.iter_mut().for_each(|z| *z /= ny);
        w = y;
        let stalled = left_best.as_ref().is_some_and(|b| rt > 0.5 * b.0);
        if left_best.as_ref().is_none_or(|b| rt < b.0) {
            left_best = Some((rt, w.clone()));
        }
        if rt < tol_t || (stalled && left_best.as_ref().is_some_and(|b| b.0 < accept_t)) {
            break;
        }
    }
    let left_res_t = left_best.as_ref().map(|b| b.0).unwrap_or(f64::INFINITY);
    if !(left_res_t < accept_t) {
        return Err(VelumError::not_converged(
            "left eigenvector",
            format!("inverse iteration at shift {s}: operator residual {left_res_t:.2e}"),
        ));
    }
    let left_best = left_best.map(|(_, w)| (rel(lambda, norm2_c(&pencil_apply_adjoint(&sym.pattern, k, c, lambda, &w))), w));
    let (left_res, left) = left_best.ok_or_else(|| VelumError::not_converged("left eigenvector", "no iterate"))?;
    let res = pair_residual(&sym.pattern, k, c, lambda, &x);
    let rr = rel(lambda, res);
    let ov = x0.map(|x0| overlap(x0, &x, weights)).unwrap_or(1.0);
    if st.reuse_lu {
        lu.recycle();
    }
    Ok(TrackedPair {
        pair: EigenPair {
            re: lambda.re,
            im: lambda.im,
            residual: res,
            residual_rel: rr,
            converged: rr < st.accept_tol,
            shift: [s.re, s.im],
            vector: x,
        },
        left,
        left_residual_rel: left_res,
        right_iterations: right_solves,
        left_iterations,
        krylov,
        overlap: ov,
        lu_seconds,
        seconds: t0.elapsed().as_secs_f64(),
        solves,
    })
}
