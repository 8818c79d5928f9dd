//! Newton-Raphson on F(q) = 0 with an exact sparse Jacobian.
//!
//!   J_F(q_k) dq = -F(q_k),   q_{k+1} = q_k + alpha dq
//!
//! with alpha = 1 unless the residual max-norm grows by more than `max_growth`
//! (or becomes non-finite), in which case the step is halved (at most
//! `max_halvings` times). Converged when
//!
//! * ||F||_inf <= tol F_ref, F_ref = ||F(q_0)||_inf the residual of the initial
//!   guess (for a load increment from equilibrium: the load increment; for a
//!   time step: the imbalance of the predictor), so the test is relative to the
//!   scale of what is being solved (a thin plate under a small load as much as
//!   a stiff one); or ||F||_inf <= atol (absolute, 0 = off); or
//! * ||F||_inf <= F_floor = 100 eps ||J||_inf max(||q||_inf, 1): the round-off
//!   level of evaluating F (eps the machine epsilon, ||J||_inf the largest row
//!   sum of |J|), below which no iteration can go, provided the residual is
//!   not above F_ref (a diverging iterate has a huge floor and must not pass); or
//! * (after at least one step) ||dq||_inf <= step_tol max(||q||_inf, 1) and
//!   ||F||_inf <= max(sqrt(tol) F_ref, F_floor): the step is at round-off and
//!   the residual has fallen by at least sqrt(tol), so a stalled iteration far
//!   from the solution is never reported as converged.
//! One sparse LU per iteration; the symbolic factorisation is the caller's and
//! is reused. Every linear solve is checked by its residual because faer does
//! not flag singular matrices.
//!
//! Simplified Newton ([`solve_kept`], the time stepper's default): the LU of
//! the Newton matrix J_F(q*) at some earlier iterate q* (of this solve or of an
//! earlier one, e.g. the previous time step) is kept in a [`KeptMatrix`], and
//!
//!   J_F(q*) dq = -F(q_k),   q_{k+1} = q_k + dq
//!
//! costs one residual assembly and one pair of triangular solves. The
//! iteration contracts linearly with rate rho_k = ||F(q_{k+1})|| / ||F(q_k)||
//! (about ||I - J_F(q*)^-1 J_F(q_k)||); when rho_k exceeds `refactor_rate`, or
//! a step with the kept matrix raises the residual at all, or a linear solve
//! fails its check, J_F is assembled and factorised afresh at the current
//! iterate and the solve continues as full Newton from there (with step
//! halving on growth). The residual test is made per block b of unknowns
//! (fields: fluid velocity, pressure, mesh, structure, ...):
//! ||F_b|| <= max(tol ||F_b(q_0)||, atol, F_floor,b) for every b, with
//! F_floor,b = 100 eps ||J_b||_inf max(||q||_inf, 1) from the kept matrix's
//! rows of b: a linearly converging iteration must not stop when the block
//! with the largest residual (in its own units) has converged and a small one
//! (a thin structure's) has not, which a quadratically converging full Newton
//! never shows. The contraction rate is that of max_b ||F_b|| / ||J_b||_inf
//! (a size in the units of q) over the blocks not yet converged, so that a
//! block whose residual started near zero (continuity after the predictor)
//! and grows at the first correction does not condemn a good matrix. When
//! the kept matrix uses up `max_iter` iterations it is refactorised and the
//! iteration gets another `max_iter`.
//!
//! Anderson acceleration (depth m, `time.anderson`): the simplified-Newton
//! map G(q) = q + f(q), f = -J_F(q*)^-1 F(q), has a few slowly contracting
//! directions when J_F changes quickly (a thin flag in large rotation: the
//! rotated axial stiffness leaks into the soft bending modes). With the last
//! m + 1 iterates q_j and steps f_j,
//!
//!   gamma = argmin || f_m - sum_j gamma_j (f_{j+1} - f_j) ||_2,
//!   q_{m+1} = q_m + f_m - sum_j gamma_j ((q_{j+1} - q_j) + (f_{j+1} - f_j)),
//!
//! a secant (multisecant Broyden) correction of the kept matrix at the cost
//! of a few dot products; an accelerated step that raises the residual past
//! `max_growth` is replaced by the plain one, and a new matrix starts a new
//! history. Every assembly, factorisation and solve is counted
//! ([`SolveCounts`]).

use super::linear::{SparseLu, SymbolicFactor};
use super::max_norm;
use crate::error::{Result, VelumError};
use serde::Serialize;

/// A nonlinear function with Jacobian on a fixed pattern.
pub trait Nonlinear {
    fn n(&self) -> usize;
    /// F(q) into `r`.
    fn residual(&self, q: &[f64], r: &mut Vec<f64>) -> Result<()>;
    /// F(q) into `r` and the Jacobian values (on the symbolic factor's pattern) into `jac`.
    fn residual_and_jacobian(&self, q: &[f64], r: &mut Vec<f64>, jac: &mut Vec<f64>) -> Result<()>;
    /// The block (field) of each unknown, for [`solve_kept`]'s convergence
    /// test per block (None: one block).
    fn blocks(&self) -> Option<&[usize]> {
        None
    }
}

/// Newton settings.
#[derive(Debug, Clone, Copy)]
pub struct NewtonSettings {
    /// Relative residual tolerance (of ||F(q_0)||_inf).
    pub tol: f64,
    /// Absolute residual tolerance (0: none).
    pub atol: f64,
    pub step_tol: f64,
    pub max_iter: usize,
    pub max_halvings: usize,
    /// A full step is accepted unless it multiplies ||F||_inf by more than this
    /// (the max-norm is a poor merit function for stiff structures: the first
    /// Newton step of a bending problem raises the axial residual).
    pub max_growth: f64,
    /// Largest acceptable relative residual of a linear solve.
    pub linear_check: f64,
    /// Sparse LU variant of the factorisations (`linear.lu`).
    pub lu: crate::solvers::linear::LuKind,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-10,
            atol: 0.0,
            step_tol: 1e-12,
            max_iter: 25,
            max_halvings: 8,
            max_growth: 1e3,
            linear_check: 1e-6,
            lu: crate::solvers::linear::LuKind::default(),
        }
    }
}

/// What one Newton solve did.
#[derive(Debug, Clone, Serialize, Default)]
pub struct NewtonReport {
    pub iterations: usize,
    pub residual_history: Vec<f64>,
    pub step_history: Vec<f64>,
    pub halvings: usize,
    pub linear_residual_max: f64,
    pub converged: bool,
    /// ||F(q_0)||_inf, the reference of the relative test.
    pub initial_residual: f64,
    /// Which test was met: "residual", "round-off floor" or "step".
    pub converged_by: String,
    /// The round-off level 100 eps ||J||_inf max(||q||_inf, 1) of the last iterate.
    pub residual_floor: f64,
    /// Wall time in assemblies (residual only and residual + Jacobian).
    pub assembly_seconds: f64,
    /// Wall time in factorisations and solves.
    pub lu_seconds: f64,
    /// The part of `assembly_seconds` spent in residual + Jacobian assemblies.
    pub jacobian_seconds: f64,
    /// The part of `lu_seconds` spent in numeric factorisations.
    pub factor_seconds: f64,
    /// Residual and Jacobian assemblies, factorisations and solves of this solve.
    pub counts: SolveCounts,
}

impl NewtonReport {
    /// Add another solve's iterations, counts and times (substeps of one step).
    pub(crate) fn add_costs(&mut self, o: &NewtonReport) {
        self.iterations += o.iterations;
        self.counts.add(&o.counts);
        self.assembly_seconds += o.assembly_seconds;
        self.jacobian_seconds += o.jacobian_seconds;
        self.lu_seconds += o.lu_seconds;
        self.factor_seconds += o.factor_seconds;
    }
}

/// q + alpha dq into `qtrial` and its residual into `rtrial` (timed and
/// counted in `rep`); returns ||F(qtrial)||_inf.
fn trial_residual(
    f: &dyn Nonlinear,
    q: &[f64],
    dq: &[f64],
    alpha: f64,
    qtrial: &mut [f64],
    rtrial: &mut Vec<f64>,
    rep: &mut NewtonReport,
) -> Result<f64> {
    for i in 0..q.len() {
        qtrial[i] = q[i] + alpha * dq[i];
    }
    let t = std::time::Instant::now();
    f.residual(qtrial, rtrial)?;
    rep.assembly_seconds += t.elapsed().as_secs_f64();
    rep.counts.residual_assemblies += 1;
    Ok(max_norm(rtrial))
}

/// How often the expensive parts ran.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, Default, PartialEq, Eq)]
pub struct SolveCounts {
    /// Residual assemblies (an assembly of residual and Jacobian counts in both).
    pub residual_assemblies: usize,
    pub jacobian_assemblies: usize,
    /// Numeric LU factorisations.
    pub factorisations: usize,
    /// Solves with a factorisation (pairs of triangular solves).
    pub solves: usize,
}

impl SolveCounts {
    /// Add another solve's counts.
    pub fn add(&mut self, o: &SolveCounts) {
        self.residual_assemblies += o.residual_assemblies;
        self.jacobian_assemblies += o.jacobian_assemblies;
        self.factorisations += o.factorisations;
        self.solves += o.solves;
    }
}

/// Row sums of |J| of values on the factor's pattern.
fn row_sums(sym: &SymbolicFactor, jac: &[f64]) -> Vec<f64> {
    let pat = &sym.pattern;
    let cp = pat.col_ptr();
    let ri = pat.row_idx();
    let mut rows = vec![0.0f64; pat.nrows()];
    if jac.len() == ri.len() {
        for j in 0..pat.ncols() {
            for k in cp[j]..cp[j + 1] {
                rows[ri[k]] += jac[k].abs();
            }
        }
    }
    rows
}

/// Max-norm of v per block (`blocks[i]` the block of entry i; NaN propagates).
fn block_norms(v: &[f64], blocks: Option<&[usize]>, nb: usize) -> Vec<f64> {
    match blocks {
        None => vec![max_norm(v)],
        Some(b) => {
            let mut out = vec![0.0f64; nb];
            for (i, x) in v.iter().enumerate() {
                let k = b[i];
                out[k] = if x.is_nan() || out[k].is_nan() { f64::NAN } else { out[k].max(x.abs()) };
            }
            out
        }
    }
}

/// ||J||_inf (largest row sum of |J|) of values on the factor's pattern.
fn row_norm(sym: &SymbolicFactor, jac: &[f64]) -> f64 {
    row_sums(sym, jac).into_iter().fold(0.0, f64::max)
}

/// Solve F(q) = 0 from the initial guess in `q` (overwritten).
pub fn solve(f: &dyn Nonlinear, q: &mut [f64], sym: &SymbolicFactor, lu: &mut SparseLu<f64>, s: &NewtonSettings) -> Result<NewtonReport> {
    let n = f.n();
    let mut rep = NewtonReport::default();
    let mut r = Vec::with_capacity(n);
    let mut jac = Vec::new();
    let mut qtrial = vec![0.0; n];
    let mut rtrial = Vec::with_capacity(n);
    let mut first = true;
    let mut rnorm;
    loop {
        let t0 = std::time::Instant::now();
        f.residual_and_jacobian(q, &mut r, &mut jac)?;
        rep.counts.residual_assemblies += 1;
        rep.counts.jacobian_assemblies += 1;
        rep.assembly_seconds += t0.elapsed().as_secs_f64();
        rep.jacobian_seconds += t0.elapsed().as_secs_f64();
        rnorm = max_norm(&r);
        if first {
            rep.residual_history.push(rnorm);
            rep.initial_residual = rnorm;
            first = false;
        }
        if !rnorm.is_finite() {
            return Err(VelumError::not_converged("Newton", format!("residual not finite after {} iterations", rep.iterations)));
        }
        let floor = 100.0 * f64::EPSILON * row_norm(sym, &jac) * max_norm(q).max(1.0);
        rep.residual_floor = floor;
        // The floor counts only for a residual not above the initial one: a
        // diverging iterate has a huge ||J|| ||q|| and so a huge floor (an
        // initial state already at round-off converges at the first check
        // after one step).
        let at_floor = rnorm <= floor && rnorm <= rep.initial_residual;
        if rnorm <= s.tol * rep.initial_residual || rnorm <= s.atol || at_floor {
            rep.converged = true;
            rep.converged_by =
                if rnorm <= s.tol * rep.initial_residual || rnorm <= s.atol { "residual".into() } else { "round-off floor".into() };
            return Ok(rep);
        }
        if rep.iterations >= s.max_iter {
            return Err(VelumError::not_converged(
                "Newton",
                format!("{} iterations, residual history {:?}", rep.iterations, rep.residual_history),
            ));
        }
        let t1 = std::time::Instant::now();
        lu.factor(&jac)?;
        rep.factor_seconds += t1.elapsed().as_secs_f64();
        let mut dq: Vec<f64> = r.iter().map(|x| -x).collect();
        let lres = lu.checked_solve(&mut dq)?;
        rep.counts.factorisations += 1;
        rep.counts.solves += 1;
        rep.lu_seconds += t1.elapsed().as_secs_f64();
        rep.linear_residual_max = rep.linear_residual_max.max(lres);
        if !(lres <= s.linear_check) {
            return Err(VelumError::Singular {
                what: "Newton linear solve".into(),
                detail: format!("relative residual {lres:.3e} (Jacobian numerically singular?)"),
            });
        }
        // step with halving on residual growth
        let mut alpha = 1.0;
        let mut accepted = false;
        for h in 0..=s.max_halvings {
            let rt = trial_residual(f, q, &dq, alpha, &mut qtrial, &mut rtrial, &mut rep)?;
            if rt.is_finite() && (rt < s.max_growth * rnorm || h == s.max_halvings || rnorm <= 10.0 * s.tol * rep.initial_residual) {
                accepted = rt.is_finite();
                break;
            }
            alpha *= 0.5;
            rep.halvings += 1;
        }
        if !accepted {
            return Err(VelumError::not_converged("Newton", "step halving failed (residual not finite)"));
        }
        q.copy_from_slice(&qtrial);
        rep.iterations += 1;
        let dqn = alpha * max_norm(&dq);
        rep.step_history.push(dqn);
        rep.residual_history.push(max_norm(&rtrial));
        let rnew = max_norm(&rtrial);
        if dqn <= s.step_tol * max_norm(q).max(1.0)
            && rnew <= rnorm
            && rnew <= (s.tol.sqrt() * rep.initial_residual).max(rep.residual_floor)
        {
            rep.converged = true;
            rep.converged_by = "step".into();
            return Ok(rep);
        }
    }
}

/// The factorised Newton matrix a simplified Newton iteration keeps.
pub struct KeptMatrix {
    pub lu: SparseLu<f64>,
    /// Whether `lu` holds a factorisation usable for the current problem.
    pub valid: bool,
    /// ||J||_inf of the factorised matrix (for the round-off floor).
    pub row_norm: f64,
    /// The iterate at which the factorised matrix was assembled (a restart
    /// rebuilds the identical matrix from it).
    pub origin: Vec<f64>,
    /// Row sums of |J| of the factorised matrix (per-block round-off floors).
    pub row_sums: Vec<f64>,
}

impl KeptMatrix {
    /// Storage for the factor's pattern, holding no factorisation yet.
    pub fn new(sym: &SymbolicFactor) -> Self {
        KeptMatrix { lu: SparseLu::new(sym), valid: false, row_norm: 0.0, origin: Vec::new(), row_sums: Vec::new() }
    }
}

/// The Anderson step from the history (q_j, f_j), j = 0..m (f_j the
/// simplified-Newton step at q_j, the last the current iterate):
///
///   gamma = argmin || f_m - sum_j gamma_j (f_{j+1} - f_j) ||_2,
///   dq = f_m - sum_j gamma_j ((q_{j+1} - q_j) + (f_{j+1} - f_j)),
///
/// by modified Gram-Schmidt on the differences, newest first; a difference
/// nearly dependent on the newer ones ends the basis (it and all older
/// ones are left out). None when no difference is usable.
fn anderson_step(hist: &std::collections::VecDeque<(Vec<f64>, Vec<f64>)>) -> Option<Vec<f64>> {
    let m = hist.len() - 1;
    let n = hist[0].0.len();
    let fm = &hist[m].1;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    // newest difference first
    let mut qs: Vec<Vec<f64>> = Vec::new();
    let mut r = vec![vec![0.0f64; m]; m];
    let mut used = 0;
    for k in 0..m {
        let j = m - 1 - k;
        let mut v: Vec<f64> = (0..n).map(|i| hist[j + 1].1[i] - hist[j].1[i]).collect();
        let norm0 = dot(&v, &v).sqrt();
        if !(norm0 > 0.0) {
            break;
        }
        for (a, qa) in qs.iter().enumerate() {
            let c = dot(qa, &v);
            r[a][k] = c;
            v.iter_mut().zip(qa).for_each(|(x, y)| *x -= c * y);
        }
        let norm = dot(&v, &v).sqrt();
        if norm < 1e-8 * norm0 {
            break;
        }
        r[k][k] = norm;
        v.iter_mut().for_each(|x| *x /= norm);
        qs.push(v);
        used += 1;
    }
    if used == 0 {
        return None;
    }
    // gamma = R^-1 Q^T f_m
    let mut g: Vec<f64> = qs.iter().map(|qa| dot(qa, fm)).collect();
    for a in (0..used).rev() {
        let mut x = g[a];
        for b in a + 1..used {
            x -= r[a][b] * g[b];
        }
        g[a] = x / r[a][a];
    }
    let mut dq = fm.clone();
    for (k, gk) in g.iter().enumerate() {
        let j = m - 1 - k;
        for i in 0..n {
            dq[i] -= gk * ((hist[j + 1].0[i] - hist[j].0[i]) + (hist[j + 1].1[i] - hist[j].1[i]));
        }
    }
    dq.iter().all(|x| x.is_finite()).then_some(dq)
}

/// max_i sum_j |J_ij| over the rows i of each block (1 where a block has
/// no rows or the matrix is not valid), the scales of the contraction rate.
fn block_row_norms(km: &KeptMatrix, blocks: Option<&[usize]>, nb: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; nb];
    match blocks {
        Some(b) if km.valid && km.row_sums.len() == b.len() => {
            for (i, s) in km.row_sums.iter().enumerate() {
                out[b[i]] = out[b[i]].max(*s);
            }
        }
        _ => {}
    }
    out.iter().map(|&x| if x > 0.0 { x } else { 1.0 }).collect()
}

/// Assemble F and J_F at q and factorise J_F into `km` (F goes into `r`).
pub fn refresh(
    f: &dyn Nonlinear,
    q: &[f64],
    sym: &SymbolicFactor,
    km: &mut KeptMatrix,
    r: &mut Vec<f64>,
    rep: &mut NewtonReport,
) -> Result<()> {
    let mut jac = Vec::new();
    let t0 = std::time::Instant::now();
    f.residual_and_jacobian(q, r, &mut jac)?;
    rep.assembly_seconds += t0.elapsed().as_secs_f64();
    rep.jacobian_seconds += t0.elapsed().as_secs_f64();
    rep.counts.residual_assemblies += 1;
    rep.counts.jacobian_assemblies += 1;
    let t1 = std::time::Instant::now();
    km.valid = false;
    km.lu.factor(&jac)?;
    rep.lu_seconds += t1.elapsed().as_secs_f64();
    rep.factor_seconds += t1.elapsed().as_secs_f64();
    rep.counts.factorisations += 1;
    km.row_sums = row_sums(sym, &jac);
    km.row_norm = km.row_sums.iter().cloned().fold(0.0, f64::max);
    km.origin.clear();
    km.origin.extend_from_slice(q);
    km.valid = true;
    Ok(())
}

/// Solve F(q) = 0 from the initial guess in `q` (overwritten) by simplified
/// Newton with the matrix kept in `km` (see the module doc): refactorised only
/// when the contraction rate exceeds `refactor_rate`, a step raises the
/// residual, or a linear solve fails its check. On return `km` holds the
/// matrix last used (valid for the next solve on the same problem family).
pub fn solve_kept(
    f: &dyn Nonlinear,
    q: &mut [f64],
    sym: &SymbolicFactor,
    km: &mut KeptMatrix,
    s: &NewtonSettings,
    refactor_rate: f64,
    anderson: usize,
) -> Result<NewtonReport> {
    let n = f.n();
    let mut rep = NewtonReport::default();
    let mut r = Vec::with_capacity(n);
    let t0 = std::time::Instant::now();
    f.residual(q, &mut r)?;
    rep.assembly_seconds += t0.elapsed().as_secs_f64();
    rep.counts.residual_assemblies += 1;
    let mut rnorm = max_norm(&r);
    rep.initial_residual = rnorm;
    rep.residual_history.push(rnorm);
    let q0_norm = max_norm(q).max(1.0);
    let blocks = f.blocks().filter(|b| b.len() == n);
    let nb = blocks.map(|b| b.iter().cloned().max().unwrap_or(0) + 1).unwrap_or(1);
    let bref = block_norms(&r, blocks, nb);
    let mut bnorm = bref.clone();
    // per-block round-off floors of the kept matrix, 100 eps ||J_b||_inf (times max(||q||, 1) when used)
    let block_floors = |km: &KeptMatrix| -> Vec<f64> {
        if !km.valid {
            return vec![0.0; nb];
        }
        match blocks {
            None => vec![100.0 * f64::EPSILON * km.row_norm],
            Some(b) => {
                let mut out = vec![0.0f64; nb];
                for (i, s) in km.row_sums.iter().enumerate() {
                    out[b[i]] = out[b[i]].max(100.0 * f64::EPSILON * s);
                }
                out
            }
        }
    };
    let block_done = |bn: &[f64], floors: &[f64], qn: f64| -> Vec<bool> {
        (0..nb).map(|k| bn[k] <= s.tol * bref[k] || bn[k] <= s.atol || bn[k] <= floors[k] * qn).collect()
    };
    let mut qtrial = vec![0.0; n];
    let mut rtrial = Vec::with_capacity(n);
    // the matrix was factorised at an iterate of this solve
    let mut fresh = false;
    // Anderson history: iterates q_j and their simplified-Newton steps f_j (one matrix)
    let mut hist: std::collections::VecDeque<(Vec<f64>, Vec<f64>)> = std::collections::VecDeque::new();
    let mut budget = s.max_iter;
    loop {
        if !rnorm.is_finite() {
            return Err(VelumError::not_converged("Newton", format!("residual not finite after {} iterations", rep.iterations)));
        }
        // the floors scale with the initial state's size, so that a diverging
        // iterate (huge q) cannot raise them and pass as converged
        let floors = block_floors(km);
        rep.residual_floor = 100.0 * f64::EPSILON * km.row_norm * q0_norm;
        let done = block_done(&bnorm, &floors, q0_norm);
        if done.iter().all(|&d| d) && rnorm <= rep.initial_residual.max(rep.residual_floor) {
            rep.converged = true;
            rep.converged_by = if (0..nb).all(|k| bnorm[k] <= s.tol * bref[k] || bnorm[k] <= s.atol) {
                "residual".into()
            } else {
                "round-off floor".into()
            };
            return Ok(rep);
        }
        if rep.iterations >= budget {
            if !fresh && km.valid {
                // the kept matrix used up the budget: a fresh matrix gets its own
                km.valid = false;
                budget = rep.iterations + s.max_iter;
                continue;
            }
            return Err(VelumError::not_converged(
                "Newton (simplified)",
                format!("{} iterations, residual history {:?}", rep.iterations, rep.residual_history),
            ));
        }
        if !km.valid {
            refresh(f, q, sym, km, &mut r, &mut rep)?;
            rnorm = max_norm(&r);
            fresh = true;
            hist.clear();
        }
        let t1 = std::time::Instant::now();
        let mut dq: Vec<f64> = r.iter().map(|x| -x).collect();
        let lres = km.lu.checked_solve(&mut dq)?;
        rep.lu_seconds += t1.elapsed().as_secs_f64();
        rep.counts.solves += 1;
        rep.linear_residual_max = rep.linear_residual_max.max(lres);
        if !(lres <= s.linear_check) {
            if !fresh {
                km.valid = false;
                continue;
            }
            return Err(VelumError::Singular {
                what: "Newton linear solve".into(),
                detail: format!("relative residual {lres:.3e} (Jacobian numerically singular?)"),
            });
        }
        // Anderson acceleration of the fixed-point map q -> q + f(q), f = -P^-1 F
        let mut plain: Option<Vec<f64>> = None;
        if anderson > 0 {
            hist.push_back((q.to_vec(), dq.clone()));
            while hist.len() > anderson + 1 {
                hist.pop_front();
            }
            if hist.len() >= 2 {
                if let Some(step) = anderson_step(&hist) {
                    plain = Some(std::mem::replace(&mut dq, step));
                }
            }
        }
        let mut alpha = 1.0;
        let mut accepted = false;
        let mut retry_fresh = false;
        let mut h = 0;
        while h <= s.max_halvings {
            let rt = trial_residual(f, q, &dq, alpha, &mut qtrial, &mut rtrial, &mut rep)?;
            // a fresh matrix may raise ||F||_inf (by up to max_growth: the
            // first step of a bending problem raises the axial residual); a
            // kept one must not, or it is refactorised at the iterate before
            // the step (accepting growth let a stale matrix drive a
            // large-amplitude step to a residual of 1e70)
            let growth = if fresh { s.max_growth } else { 1.0 };
            let ok = rt.is_finite() && rt < growth * rnorm;
            if ok || rnorm <= 10.0 * s.tol * rep.initial_residual {
                accepted = rt.is_finite();
                break;
            }
            if let Some(p) = plain.take() {
                // the accelerated step went astray: the plain one, a fresh history
                dq = p;
                let last = hist.pop_back();
                hist.clear();
                hist.extend(last);
                continue;
            }
            if !fresh {
                // a kept matrix that sends the iterate astray: refactorise here
                retry_fresh = true;
                break;
            }
            if h == s.max_halvings {
                accepted = rt.is_finite();
                break;
            }
            alpha *= 0.5;
            rep.halvings += 1;
            h += 1;
        }
        if retry_fresh {
            km.valid = false;
            continue;
        }
        if !accepted {
            return Err(VelumError::not_converged("Newton (simplified)", "step halving failed (residual not finite)"));
        }
        q.copy_from_slice(&qtrial);
        std::mem::swap(&mut r, &mut rtrial);
        rep.iterations += 1;
        let rold = rnorm;
        rnorm = max_norm(&r);
        let bold = std::mem::replace(&mut bnorm, block_norms(&r, blocks, nb));
        let dqn = alpha * max_norm(&dq);
        rep.step_history.push(dqn);
        rep.residual_history.push(rnorm);
        if dqn <= s.step_tol * max_norm(q).max(1.0)
            && rnorm <= rold
            && rnorm <= (s.tol.sqrt() * rep.initial_residual).max(rep.residual_floor)
        {
            rep.converged = true;
            rep.converged_by = "step".into();
            return Ok(rep);
        }
        // contraction too slow for the kept matrix (in a block not yet
        // converged): a fresh one at the next iterate
        let done = block_done(&bnorm, &block_floors(km), q0_norm);
        // The rate is that of the largest scaled residual r_b / ||J_b||_inf
        // (a size in the units of q) over the blocks not yet converged: a
        // block whose residual started near zero (continuity after a
        // predictor that satisfies it) may grow at the first correction
        // without the kept matrix being poor.
        let scales = block_row_norms(km, blocks, nb);
        let scaled = |v: &[f64]| (0..nb).filter(|&k| !done[k]).map(|k| v[k] / scales[k]).fold(0.0f64, f64::max);
        let rate = scaled(&bnorm) / scaled(&bold).max(f64::MIN_POSITIVE);

        if rate > refactor_rate {
            km.valid = false;
        }
    }
}
