//! `velum bench [--quick]`: speed of every stage on a fixed set of problems,
//! at 1 and 2 threads (rayon pools), in one process: on a shared machine only
//! ratios measured back to back mean much, so the load average at the start
//! and the end is recorded with the results.
//!
//! For each problem: unknowns n, nonzeros nnz of the Jacobian pattern, and the
//! wall time (median of `repeats`), the process CPU time of that repeat
//! (all threads; CPU < wall means the process waited for a core) and the
//! peak-RSS growth of each stage:
//!
//! * `base_state`: the steady base state r(q, 0; Re) = 0 at Re = 25.2 by
//!   natural continuation from Re = 1 (FSI; in vacuo: one Newton solve);
//! * `assembly_r_K_C`, `assembly_r_K`: r, K = dr/dq (and C = dr/d(dq/dt));
//! * `lu_symbolic` (COLAMD + supernodal structure), `lu_numeric_first` (new
//!   storage), `lu_refactor` (storage reused), `lu_solve` (one solve and its
//!   residual check);
//! * `newton_iteration`: assembly of r, K + refactorisation + checked solve,
//!   the unit of the peer comparison;
//! * `time_step_midpoint`: one implicit-midpoint step (dt = T_2/50,
//!   T_2 = 2 pi/omega_2 of the in-vacuo mode 2) from the base state plus a
//!   small mode-2 deflection (2-3 Newton iterations);
//! * `time_step_full_newton`, `time_step_simplified_newton`,
//!   `time_step_anderson` (FSI): consecutive steps of that trajectory with a
//!   fresh LU every iteration, with the LU kept (the default), and kept with
//!   Anderson(5), refactor rate 0.7 and the extrapolated predictor (the
//!   Turek-Hron cases' settings); the note gives the counts and the
//!   milliseconds per step in residuals, Jacobians, factorisations, solves;
//! * `eigen_nev6`: one shift-invert solve J x = lambda M x (J = -K, M = C),
//!   nev = 6, one shift s = i omega_2 near the flutter frequency, velum's
//!   Krylov-Schur; `eigen_nev6_faer`: the same with faer's Krylov-Schur;
//!   `eigen_2_shifts`: shifts i omega_1 and i omega_2 in a rayon `par_iter`
//!   (the second core takes the second shift); `eigen_slepc_mumps` (FSI, one
//!   thread, not `--quick`): the same solve as `eigen_nev6` by SLEPc's
//!   Krylov-Schur with a MUMPS shift-invert ([`peer`]), skipped with a note
//!   when slepc4py cannot be imported;
//! * `onset_search`: the full onset search of `velum track` with
//!   track.modes = [2] (base state at Re = 6, multi-shift scan, sweep 6..30,
//!   Illinois refinement of the sign change of Re(lambda) to 1e-6 in Re).
//!
//! Writes `bench.json`, `bench.csv`, `bench.md` (table: 1 and 2 threads side by
//! side) and prints the table. It is a benchmark, not a test: CI runs only
//! `--quick` (an in-vacuo beam and a coarse FSI channel) as a smoke test.

pub mod peer;
pub mod speed_accuracy;

use crate::assembly::{Assembled, Want};
use crate::case::Case;
use crate::case::StepNewton;
use crate::error::{Result, VelumError};
use crate::io::{OutDir, Silent, VERSION};
use crate::mesh::channel::ChannelMeshOpts;
use crate::models::fsi::Fsi;
use crate::physics::loads::{cantilever_mode, cantilever_mode_slope};
use crate::solvers::eigen::{shift_invert, shift_invert_many, EigenSettings, KrylovMethod, ShiftResult};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::{self, NewtonSettings};
use crate::solvers::time::{SteadyProblem, StepSettings, Stepper};
use crate::studies::fsi::{steady_base, track_fsi};
use crate::studies::settings::OfCase;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Timing of one stage.
#[derive(Debug, Clone, Serialize)]
pub struct Stage {
    pub stage: String,
    pub threads: usize,
    pub seconds: f64,
    /// Process CPU time of the same (median) repeat: all threads; below the
    /// wall time when the machine is shared and this process waited for a core.
    pub cpu_seconds: f64,
    pub repeats: usize,
    /// Growth of the peak resident set during the stage (MB; 0 if unavailable).
    pub peak_rss_mb: f64,
    pub note: String,
}

/// Bench result of one problem.
#[derive(Debug, Clone, Serialize)]
pub struct ProblemBench {
    pub name: String,
    pub description: String,
    pub unknowns: usize,
    pub nonzeros: usize,
    pub stages: Vec<Stage>,
}

/// Reset the peak-RSS counter (Linux) and return the current RSS (MB).
fn rss_reset() -> f64 {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    rss_field("VmRSS:")
}
fn rss_field(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with(key)).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<f64>().ok()))
        .map(|kb| kb / 1024.0)
        .unwrap_or(0.0)
}

/// The 1-minute load average (0 if unavailable).
pub fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok())).unwrap_or(0.0)
}

/// CPU time of this process (all threads), seconds (NaN where unavailable).
#[cfg(unix)]
#[allow(unsafe_code)]
pub fn process_cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
    } else {
        f64::NAN
    }
}

/// CPU time of this process: not measured on this platform.
#[cfg(not(unix))]
pub fn process_cpu_seconds() -> f64 {
    f64::NAN
}

/// Time `f` (median of `reps` runs, wall and CPU) and the peak-RSS growth over the runs.
pub fn time_stage<T>(stage: &str, threads: usize, reps: usize, mut f: impl FnMut() -> Result<T>) -> Result<(Stage, T)> {
    let base = rss_reset();
    let mut ts = Vec::new();
    let mut last = None;
    for _ in 0..reps.max(1) {
        let c0 = process_cpu_seconds();
        let t0 = Instant::now();
        last = Some(f()?);
        ts.push((t0.elapsed().as_secs_f64(), process_cpu_seconds() - c0));
    }
    ts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let peak = rss_field("VmHWM:");
    let Some(last) = last else { return Err(VelumError::solver("bench", "stage ran no repeat")) };
    let (wall, cpu) = ts[ts.len() / 2];
    Ok((
        Stage {
            stage: stage.into(),
            threads,
            seconds: wall,
            cpu_seconds: cpu,
            repeats: ts.len(),
            peak_rss_mb: (peak - base).max(0.0),
            note: String::new(),
        },
        last,
    ))
}

/// Stages common to every System: assembly, LU, Newton, time step, eigen.
pub fn bench_system(sys: &dyn System, q_guess: &[f64], threads: usize, quick: bool, shift: c64) -> Result<Vec<Stage>> {
    let reps = if quick { 1 } else { 5 };
    let mut out = Vec::new();
    // base state
    let ns = NewtonSettings::default();
    let sym0 = SymbolicFactor::new(sys.pattern())?;
    let (st, q) = time_stage("base_state", threads, 1, || {
        let mut q = q_guess.to_vec();
        let mut lu = SparseLu::new(&sym0);
        let prob = SteadyProblem { sys, t: 0.0 };
        let rep = newton::solve(&prob, &mut q, &sym0, &mut lu, &ns)?;
        Ok((q, rep.iterations))
    })?;
    let (q, its) = q;
    let mut st = st;
    st.note = format!("one Newton solve, {its} iterations");
    out.push(st);
    let (st, a) = assembly_stage(sys, &q, threads, reps)?;
    out.push(st);
    out.extend(lu_stages(sys, &a, threads, reps)?);
    let dt = 0.01;
    let mut stp = Stepper::new(sys, crate::case::TimeScheme::Midpoint, 0.5, dt, 0.0, ns)?;
    let (mut st, its) = time_stage("time_step_midpoint", threads, reps, || {
        let mut qq = q.clone();
        Ok(stp.step(sys, &mut qq)?.iterations)
    })?;
    st.note = format!("dt = {dt}, {its} Newton iterations");
    out.push(st);
    let sym = SymbolicFactor::new(sys.pattern())?;
    out.extend(eigen_stages(&sym, &a, threads, if quick { 1 } else { 3 }, quick, &[shift])?.0);
    Ok(out)
}

/// Symbolic, first numeric, refactor and solve of the LU of K.
/// `assembly_r_K_C`: r, K and C at the state q (zero rate).
fn assembly_stage(sys: &dyn System, q: &[f64], threads: usize, reps: usize) -> Result<(Stage, Assembled)> {
    let z = vec![0.0; q.len()];
    time_stage("assembly_r_K_C", threads, reps, || {
        let mut a = Assembled::default();
        sys.assemble(0.0, q, &z, Want::ALL, &mut a)?;
        Ok(a)
    })
}

fn lu_stages(sys: &dyn System, a: &Assembled, threads: usize, reps: usize) -> Result<Vec<Stage>> {
    let mut out = Vec::new();
    let (st, sym) = time_stage("lu_symbolic", threads, reps, || SymbolicFactor::fresh(sys.pattern(), Default::default()))?;
    out.push(st);
    let (st, mut lu) = time_stage("lu_numeric_first", threads, reps, || {
        let mut lu = SparseLu::<f64>::new(&sym);
        lu.factor(&a.k)?;
        Ok(lu)
    })?;
    out.push(st);
    let (st, _) = time_stage("lu_refactor", threads, reps, || lu.factor(&a.k))?;
    out.push(st);
    let (mut st, res) = time_stage("lu_solve", threads, reps, || {
        let mut b = a.r.clone();
        b.iter_mut().enumerate().for_each(|(i, x)| *x += 1e-3 * (i % 7) as f64);
        lu.checked_solve(&mut b)
    })?;
    st.note = format!("relative residual {res:.1e}");
    out.push(st);
    Ok(out)
}

fn eigen_note(r: &ShiftResult) -> String {
    format!(
        "LU {:.3} s + Krylov {:.3} s, {} operator applications, {} restarts, {} converged, {:?}",
        r.lu_seconds,
        r.arnoldi_seconds,
        r.operator_applications,
        r.restarts,
        r.pairs.iter().filter(|p| p.converged).count(),
        r.method
    )
}

/// One eigen solve (velum's and, unless quick, faer's Krylov-Schur) about
/// `shifts[0]`; with two shifts also both in a rayon par_iter.
fn eigen_stages(
    sym: &SymbolicFactor,
    a: &Assembled,
    threads: usize,
    reps: usize,
    quick: bool,
    shifts: &[c64],
) -> Result<(Vec<Stage>, ShiftResult)> {
    let mut out = Vec::new();
    let es = EigenSettings { nev: 6, tol: 1e-10, method: KrylovMethod::Velum, ..Default::default() };
    let (mut st, r) = time_stage("eigen_nev6", threads, reps, || shift_invert(sym, &a.k, &a.c, shifts[0], &es))?;
    st.note = eigen_note(&r);
    out.push(st);
    if !quick {
        let esf = EigenSettings { method: KrylovMethod::Faer, ..es };
        let (mut st, rf) = time_stage("eigen_nev6_faer", threads, reps, || shift_invert(sym, &a.k, &a.c, shifts[0], &esf))?;
        let d = leading_difference(&r, &rf);
        st.note = format!("{}; eigenvalue nearest the shift differs from velum's by {d:.1e} relative", eigen_note(&rf));
        out.push(st);
    }
    if shifts.len() >= 2 {
        let (mut st, rs) = time_stage("eigen_2_shifts", threads, 1, || shift_invert_many(sym, &a.k, &a.c, &shifts[..2], &es))?;
        st.note = format!(
            "shifts {}i and {}i in parallel (rayon); {} + {} converged",
            shifts[0].im,
            shifts[1].im,
            rs[0].pairs.iter().filter(|p| p.converged).count(),
            rs[1].pairs.iter().filter(|p| p.converged).count()
        );
        out.push(st);
    }
    Ok((out, r))
}

/// |lambda_a - lambda_b| / |lambda_a| of the converged pairs nearest the shift
/// (both solves return the eigenvalues nearest it).
fn leading_difference(a: &ShiftResult, b: &ShiftResult) -> f64 {
    let s = c64::new(a.shift[0], a.shift[1]);
    let near = |r: &ShiftResult| {
        r.pairs
            .iter()
            .filter(|p| p.converged)
            .min_by(|x, y| (x.lambda() - s).norm().total_cmp(&(y.lambda() - s).norm()))
            .map(|p| p.lambda())
    };
    match (near(a), near(b)) {
        // a real shift leaves conjugate pairs equidistant: either member may come first
        (Some(x), Some(y)) => (x - y).norm().min((x - y.conj()).norm()) / x.norm().max(1e-300),
        _ => f64::NAN,
    }
}

/// How an FSI problem's channel mesh is made.
#[derive(Debug, Clone, Copy)]
pub enum MeshChoice {
    /// The case's default element counts at this level.
    Level(u32),
    /// Level 2 with every element count along and across the channel times this factor.
    Scaled(f64),
    /// A very coarse channel (a few hundred unknowns, smoke tests).
    Tiny,
}

/// One problem of the fixed set.
#[derive(Debug, Clone)]
pub struct Problem {
    pub name: &'static str,
    pub description: &'static str,
    pub case: &'static str,
    pub fsi: Option<(MeshChoice, bool)>,
    pub sets: Vec<&'static str>,
}

/// The coarse FSI channel of the smoke test.
pub fn tiny_opts() -> ChannelMeshOpts {
    ChannelMeshOpts { n_splitter: 1, n_plate: 3, n_wake: 2, n_outlet: 1, n_side: 2, n_thickness: 1, ..Default::default() }
}

/// Channel options scaled from the defaults (element counts times `f`).
pub fn scaled_opts(f: f64) -> ChannelMeshOpts {
    let d = ChannelMeshOpts::default();
    let s = |x: usize| ((x as f64) * f).round().max(1.0) as usize;
    ChannelMeshOpts {
        n_splitter: s(d.n_splitter),
        n_plate: s(d.n_plate),
        n_wake: s(d.n_wake),
        n_outlet: s(d.n_outlet),
        n_side: s(d.n_side),
        ..d
    }
}

/// Build the FSI model of a problem.
pub fn build_fsi(case: &Case, mesh: MeshChoice) -> Result<Fsi> {
    match mesh {
        MeshChoice::Level(_) => Fsi::from_case(case),
        MeshChoice::Scaled(f) => Fsi::from_case_opts(case, Some(scaled_opts(f))),
        MeshChoice::Tiny => Fsi::from_case_opts(case, Some(tiny_opts())),
    }
}

/// The fixed problem set.
pub fn problems(quick: bool) -> Vec<Problem> {
    let inv = |name, description, sets| Problem { name, description, case: "cases/invacuo_beam1d.toml", fsi: None, sets };
    let fsi = |name, description, case, mesh, onset| Problem { name, description, case, fsi: Some((mesh, onset)), sets: vec![] };
    // the peer-size problems: the uniform sequence's level-2 counts scaled (the same meshes as before the corner sequence)
    let peer = |name, description, case, f| Problem { name, description, case, fsi: Some((MeshChoice::Scaled(f), false)), sets: vec![] };
    let beam = "cases/fsi_beam1d.toml";
    let solid = "cases/fsi_solid2d.toml";
    if quick {
        return vec![
            inv("beam1d_invacuo_64", "Hermite beam in vacuo, 64 elements", vec!["load.kind=none"]),
            fsi("fsi_beam1d_tiny", "beam in channel flow, coarse channel", beam, MeshChoice::Tiny, true),
        ];
    }
    vec![
        inv("beam1d_invacuo_64", "Hermite beam in vacuo, 64 elements", vec!["load.kind=none"]),
        inv("beam1d_invacuo_1024", "Hermite beam in vacuo, 1024 elements", vec!["load.kind=none", "mesh.elements=1024"]),
        fsi("fsi_beam1d_L1", "beam in channel flow, mesh level 1 (reference, corner sequence)", beam, MeshChoice::Level(1), true),
        fsi("fsi_solid2d_L1", "2-d solid in channel flow, mesh level 1 (reference, corner sequence)", solid, MeshChoice::Level(1), true),
        fsi("fsi_beam1d_L2", "beam in channel flow, mesh level 2 (corner sequence)", beam, MeshChoice::Level(2), true),
        fsi("fsi_solid2d_L2", "2-d solid in channel flow, mesh level 2 (corner sequence)", solid, MeshChoice::Level(2), true),
        peer("fsi_beam1d_peer20k", "beam in channel flow, uniform level 2 x 1.4 elements (peer size ~20k)", beam, 1.4),
        peer("fsi_solid2d_peer39k", "2-d solid in channel flow, uniform level 2 x 1.8 elements (peer size ~39k)", solid, 1.8),
    ]
}

/// All stages of one FSI problem at one thread count.
fn bench_fsi(
    case: &Case,
    mesh: MeshChoice,
    onset: bool,
    threads: usize,
    quick: bool,
    peer_dir: Option<&Path>,
) -> Result<(Vec<Stage>, usize, usize)> {
    let reps = if quick { 1 } else { 3 };
    let quiet = Silent;
    let mut m = build_fsi(case, mesh)?;
    let (n, nnz) = (m.n_dofs(), m.pattern().row_idx().len());
    let re = case.flow.as_ref().map(|f| f.re).unwrap_or(25.2);
    let ns = NewtonSettings::of(case);
    let mut out = Vec::new();
    let (mut st, (q, rep)) = time_stage("base_state", threads, 1, || steady_base(&mut m, re, &ns, &quiet))?;
    st.note = format!(
        "Re = {re} by continuation from Re = 1: {} steps, {} Newton iterations, {} halvings",
        rep.steps.len(),
        rep.newton_iterations,
        rep.halvings
    );
    out.push(st);
    let z = vec![0.0; n];
    let (st, a) = assembly_stage(&m, &q, threads, reps)?;
    out.push(st);
    let (st, _) = time_stage("assembly_r_K", threads, reps, || {
        let mut a = Assembled::default();
        m.assemble(0.0, &q, &z, Want { residual: true, jacobian: true, mass: false }, &mut a)?;
        Ok(a)
    })?;
    out.push(st);
    out.extend(lu_stages(&m, &a, threads, reps)?);
    // one Newton iteration: assembly (r, K), refactorisation, checked solve
    let sym = SymbolicFactor::new(m.pattern())?;
    let mut lu = SparseLu::<f64>::new(&sym);
    lu.factor(&a.k)?;
    let (mut ta, mut tl) = (Vec::new(), Vec::new());
    let (mut st, res) = time_stage("newton_iteration", threads, reps, || {
        let t0 = Instant::now();
        let mut b = Assembled::default();
        m.assemble(0.0, &q, &z, Want { residual: true, jacobian: true, mass: false }, &mut b)?;
        ta.push(t0.elapsed().as_secs_f64());
        let t1 = Instant::now();
        lu.factor(&b.k)?;
        let mut dq: Vec<f64> = b.r.iter().map(|x| -x).collect();
        let r = lu.checked_solve(&mut dq)?;
        tl.push(t1.elapsed().as_secs_f64());
        Ok(r)
    })?;
    let med = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    st.note = format!("assembly {:.3} s + LU refactor and solve {:.3} s (medians), residual {res:.1e}", med(&mut ta), med(&mut tl));
    out.push(st);
    // one time step from the base state plus a small mode-2 deflection
    let w2 = m.invacuo_omega(2);
    let dt = 2.0 * std::f64::consts::PI / w2 / 50.0;
    let (l, _) = m.plate_dims();
    let dq = m.structure_displacement(|xi| (cantilever_mode(2, xi, l), cantilever_mode_slope(2, xi, l)));
    let q1: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + 1e-4 * b).collect();
    // the step's cost with full Newton (a fresh LU every iteration) and with
    // simplified Newton (the LU kept across iterations and steps), over the
    // same consecutive steps of the trajectory
    let accelerated = StepSettings {
        newton: StepNewton::Simplified,
        anderson: 5,
        refactor_rate: 0.7,
        predictor: crate::case::StepPredictor::Extrapolate,
        ..StepSettings::default()
    };
    for (name, settings) in [
        ("time_step_full_newton", StepSettings { newton: StepNewton::Full, ..StepSettings::default() }),
        ("time_step_simplified_newton", StepSettings::default()),
        ("time_step_anderson", accelerated),
    ] {
        let mut stp = Stepper::with_settings(&m, crate::case::TimeScheme::Midpoint, 0.5, dt, 0.0, ns, settings)?;
        let mut qq = q1.clone();
        let steps = reps.max(4);
        let (mut st, _) = time_stage(name, threads, steps, || Ok(stp.step(&m, &mut qq)?.iterations))?;
        let c = stp.counts;
        let per = |x: usize| x as f64 / c.steps.max(1) as f64;
        let ms = |x: f64| 1e3 * x / c.steps.max(1) as f64;
        let sec = stp.seconds;
        st.note = format!(
            "dt = T_2/50 = {dt:.4}, median of {} consecutive steps; per step: {:.2} iterations, {:.2} residual and {:.2} Jacobian assemblies, {:.2} factorisations, {:.2} solves; ms per step: residual {:.2}, Jacobian {:.2}, factor {:.2}, solve {:.2}",
            c.steps,
            per(c.newton_iterations),
            per(c.solve.residual_assemblies),
            per(c.solve.jacobian_assemblies),
            per(c.solve.factorisations),
            per(c.solve.solves),
            ms(sec.residual),
            ms(sec.jacobian),
            ms(sec.factor),
            ms(sec.solve)
        );
        out.push(st);
    }
    drop(lu);
    let mut ab = Assembled::default();
    m.assemble(0.0, &q, &z, Want::MATRICES, &mut ab)?;
    let ereps = if quick || n > 15_000 { 1 } else { 3 };
    let (stages, r) = eigen_stages(&sym, &ab, threads, ereps, quick, &[c64::new(0.0, w2), c64::new(0.0, m.invacuo_omega(1))])?;
    out.extend(stages);
    // the same solve by SLEPc + MUMPS (one thread, full bench only)
    if let Some(d) = peer_dir.filter(|_| threads == 1 && !quick) {
        out.push(peer::peer_stage(d, m.pattern(), &ab, c64::new(0.0, w2), Some(&r))?);
    }
    drop(ab);
    if onset {
        let mut c2 = case.clone();
        if let Some(t) = c2.track.as_mut() {
            t.modes = vec![2];
        }
        let mut m2 = build_fsi(&c2, mesh)?;
        let (mut st, r) = time_stage("onset_search", threads, 1, || track_fsi(&mut m2, &c2, &quiet))?;
        st.note = match &r.track.onset {
            Some(o) => format!(
                "Re_c = {:.7}, omega_c = {:.6}, {} eigen solves ({} in the refinement), base states {:.1} s, eigen {:.1} s",
                o.p_c, o.omega_c, r.track.eigen_solves, o.solves, r.track.seconds_base, r.track.seconds_eigen
            ),
            None => "no onset in the sweep".into(),
        };
        out.push(st);
    }
    Ok((out, n, nnz))
}

/// `velum bench`
pub fn bench(quick: bool, out: &Path, quiet: bool) -> Result<()> {
    let dir = OutDir::create(out)?;
    let load_start = load_average();
    let t_all = Instant::now();
    let mut all = Vec::new();
    for p in problems(quick) {
        let mut sets: Vec<String> = p.sets.iter().map(|s| s.to_string()).collect();
        if let Some((MeshChoice::Level(l), _)) = p.fsi {
            sets.push(format!("mesh.level={l}"));
        }
        if let Some((MeshChoice::Scaled(_), _)) = p.fsi {
            sets.push("mesh.level=2".into());
        }
        if let Some((MeshChoice::Tiny, _)) = p.fsi {
            sets.push("mesh.level=1".into());
        }
        let case = Case::preset_with(p.case.trim_start_matches("cases/").trim_end_matches(".toml"), &sets)?;
        let mut pb: Option<ProblemBench> = None;
        for threads in [1usize, 2] {
            let pool =
                rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| VelumError::solver("bench", e.to_string()))?;
            let (stages, n, nnz) = pool.install(|| -> Result<(Vec<Stage>, usize, usize)> {
                match p.fsi {
                    None => {
                        let mut model = crate::studies::invacuo::build(&case)?;
                        model.set_load_factor(0.0);
                        let q0 = model.initial_state();
                        let st = bench_system(&*model, &q0, threads, quick, c64::new(0.0, 0.0))?;
                        Ok((st, model.n_dofs(), model.pattern().row_idx().len()))
                    }
                    Some((mesh, onset)) => bench_fsi(&case, mesh, onset, threads, quick, Some(&dir.file(&format!("peer_{}", p.name)))),
                }
            })?;
            let e = pb.get_or_insert_with(|| ProblemBench {
                name: p.name.to_string(),
                description: p.description.to_string(),
                unknowns: n,
                nonzeros: nnz,
                stages: Vec::new(),
            });
            e.stages.extend(stages);
            if !quiet {
                eprintln!("bench: {} ({n} unknowns) at {threads} thread(s) done, {:.0} s so far", p.name, t_all.elapsed().as_secs_f64());
            }
        }
        if let Some(pb) = pb {
            all.push(pb);
        }
    }
    let load_end = load_average();
    let cpus = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    // long CSV (one row per stage and thread count)
    let mut rows = Vec::new();
    for p in &all {
        for s in &p.stages {
            rows.push(vec![
                p.name.clone(),
                p.unknowns.to_string(),
                p.nonzeros.to_string(),
                s.stage.clone(),
                s.threads.to_string(),
                format!("{:.6e}", s.seconds),
                format!("{:.6e}", s.cpu_seconds),
                format!("{:.1}", s.peak_rss_mb),
                s.note.replace(',', ";"),
            ]);
        }
    }
    dir.write_csv_str(
        "bench.csv",
        &["problem", "unknowns", "nonzeros", "stage", "threads", "seconds", "cpu_seconds", "peak_rss_mb", "note"],
        &rows,
    )?;
    let machine = serde_json::json!({"cpus": cpus, "load_average_start": load_start, "load_average_end": load_end,
        "note": "timings are wall clock on this machine, possibly shared with other work (load average above); compare ratios within one run"});
    dir.write_json("bench.json", &serde_json::json!({"velum_version": VERSION, "quick": quick, "machine": machine, "total_seconds": t_all.elapsed().as_secs_f64(), "problems": all}))?;
    // wide table: 1 and 2 threads side by side
    let mut md = String::new();
    md.push_str(&format!(
        "velum bench{} — {cpus} CPUs, load average {load_start:.1} at start, {load_end:.1} at end (shared machine: compare ratios)\n\n",
        if quick { " --quick" } else { "" }
    ));
    md.push_str("| problem | unknowns | nonzeros | stage | 1 thread: wall (cpu) s | 2 threads: wall (cpu) s | peak MB (1 thr) | note (1 thread) |\n|---|---:|---:|---|---:|---:|---:|---|\n");
    let mut text = format!(
        "{:<22} {:>8} {:>9} {:<20} {:>17} {:>17} {:>8}  note\n",
        "problem", "unknowns", "nonzeros", "stage", "1 thr wall (cpu)", "2 thr wall (cpu)", "peak MB"
    );
    for p in &all {
        let mut names: Vec<&str> = Vec::new();
        for s in &p.stages {
            if !names.contains(&s.stage.as_str()) {
                names.push(&s.stage);
            }
        }
        for name in names {
            let get = |t: usize| p.stages.iter().find(|s| s.stage == name && s.threads == t);
            let (s1, s2) = (get(1), get(2));
            let f = |s: Option<&Stage>| s.map(|s| format!("{:.4} ({:.4})", s.seconds, s.cpu_seconds)).unwrap_or_default();
            let mb = s1.map(|s| format!("{:.0}", s.peak_rss_mb)).unwrap_or_default();
            let note = s1.map(|s| s.note.clone()).unwrap_or_default();
            let (a, b, c) = (p.unknowns.to_string(), p.nonzeros.to_string(), [f(s1), f(s2), mb]);
            text.push_str(&format!("{:<22} {a:>8} {b:>9} {name:<20} {:>17} {:>17} {:>8}  {note}\n", p.name, c[0], c[1], c[2]));
            md.push_str(&format!("| {} | {a} | {b} | {name} | {} | {} | {} | {} |\n", p.name, c[0], c[1], c[2], note.replace('|', "/")));
        }
    }
    crate::io::write_atomic(&dir.file("bench.md"), md.as_bytes())?;
    if !quiet {
        print!("{text}");
    }
    Ok(())
}
