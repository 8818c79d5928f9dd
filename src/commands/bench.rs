//! `velum bench [--quick]`: speed of every stage on a fixed set of problems,
//! at 1 and 2 threads, in one process (ratios are what count on a shared
//! machine). For each problem: unknowns, nonzeros, and the wall time (median of
//! repeats) and peak-RSS growth of: assembly of r, K, C; symbolic LU; first
//! numeric LU; refactorisation; one solve; a full Newton solve; one time step;
//! one eigen solve (nev 6, one shift); and, for FSI problems, a full onset
//! search. Writes `bench.json` and `bench.csv` and prints a table. It is a
//! benchmark, not a test: CI runs only `--quick` as a smoke test.

use crate::assembly::{Assembled, Want};
use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::output::{OutDir, VERSION};
use crate::solvers::eigen::{shift_invert, EigenSettings};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::{self, NewtonSettings};
use crate::solvers::time::{SteadyProblem, Stepper};
use crate::solvers::System;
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
    pub repeats: usize,
    /// Growth of the peak resident set during the stage (MB; 0 if unavailable).
    pub peak_rss_mb: f64,
    pub note: String,
}

/// Bench result of one problem.
#[derive(Debug, Clone, Serialize)]
pub struct ProblemBench {
    pub name: String,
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

/// Time `f` (median of `reps` runs) and the peak-RSS growth over the runs.
pub fn time_stage<T>(stage: &str, threads: usize, reps: usize, mut f: impl FnMut() -> Result<T>) -> Result<(Stage, T)> {
    let base = rss_reset();
    let mut ts = Vec::new();
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        last = Some(f()?);
        ts.push(t0.elapsed().as_secs_f64());
    }
    ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let peak = rss_field("VmHWM:");
    Ok((Stage { stage: stage.into(), threads, seconds: ts[ts.len() / 2], repeats: ts.len(), peak_rss_mb: (peak - base).max(0.0), note: String::new() }, last.unwrap()))
}

/// Stages common to every System: assembly, LU, Newton, time step, eigen.
pub fn bench_system(sys: &dyn System, q_guess: &[f64], threads: usize, quick: bool, shift: c64) -> Result<Vec<Stage>> {
    let reps = if quick { 1 } else { 5 };
    let n = sys.n_dofs();
    let z = vec![0.0; n];
    let mut out = Vec::new();
    // base state
    let ns = NewtonSettings::default();
    let sym0 = SymbolicFactor::new(sys.pattern())?;
    let (st, q) = time_stage("newton_solve", threads, 1, || {
        let mut q = q_guess.to_vec();
        let mut lu = SparseLu::new(&sym0);
        let prob = SteadyProblem { sys, t: 0.0 };
        let rep = newton::solve(&prob, &mut q, &sym0, &mut lu, &ns)?;
        Ok((q, rep.iterations))
    })?;
    let (q, its) = q;
    let mut st = st;
    st.note = format!("{its} iterations");
    out.push(st);
    let (st, a) = time_stage("assembly_r_K_C", threads, reps, || {
        let mut a = Assembled::default();
        sys.assemble(0.0, &q, &z, Want::ALL, &mut a)?;
        Ok(a)
    })?;
    out.push(st);
    let (st, sym) = time_stage("lu_symbolic", threads, reps, || SymbolicFactor::new(sys.pattern()))?;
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
    let dt = 0.01;
    let (st, _) = time_stage("time_step_midpoint", threads, reps, || {
        let mut stp = Stepper::new(sys, crate::case::TimeScheme::Midpoint, 0.5, dt, 0.0, ns)?;
        let mut qq = q.clone();
        stp.step(sys, &mut qq)
    })?;
    out.push(st);
    let es = EigenSettings { nev: 6, tol: 1e-10, ..Default::default() };
    let (mut st, r) = time_stage("eigen_solve_nev6", threads, reps.min(3), || shift_invert(&sym, &a.k, &a.c, shift, &es))?;
    st.note = format!("LU {:.3} s + Arnoldi {:.3} s, {} converged", r.lu_seconds, r.arnoldi_seconds, r.pairs.iter().filter(|p| p.converged).count());
    out.push(st);
    Ok(out)
}

/// The fixed problem set: (name, case file, overrides, eigen shift).
fn problems(quick: bool) -> Vec<(&'static str, &'static str, Vec<&'static str>, c64)> {
    let mut v = vec![
        ("beam1d_invacuo_64", "cases/invacuo_beam1d.toml", vec!["load.kind=none"], c64::new(0.0, 0.0)),
    ];
    if !quick {
        v.push(("beam1d_invacuo_1024", "cases/invacuo_beam1d.toml", vec!["load.kind=none", "mesh.elements=1024"], c64::new(0.0, 0.0)));
    }
    v
}

/// `velum bench`
pub fn cmd_bench(quick: bool, out: &Path, quiet: bool) -> Result<()> {
    let dir = OutDir::create(out)?;
    let mut all = Vec::new();
    for (name, file, sets, shift) in problems(quick) {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let case = Case::load(Path::new(file), &sets)?;
        let mut pb = None;
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| VelumError::solver("bench", e.to_string()))?;
            let stages = pool.install(|| -> Result<(Vec<Stage>, usize, usize)> {
                let mut model = crate::commands::invacuo::build(&case)?;
                model.set_load_factor(0.0);
                let q0 = model.initial_state();
                let st = bench_system(&*model, &q0, threads, quick, shift)?;
                Ok((st, model.n_dofs(), model.pattern().row_idx().len()))
            })?;
            let e = pb.get_or_insert_with(|| ProblemBench { name: name.to_string(), unknowns: stages.1, nonzeros: stages.2, stages: Vec::new() });
            e.stages.extend(stages.0);
        }
        if !quiet { eprintln!("bench: {name} done"); }
        all.push(pb.unwrap());
    }
    let mut rows = Vec::new();
    println!("{:<24} {:>9} {:>10} {:<22} {:>3} {:>11} {:>9}  note", "problem", "unknowns", "nonzeros", "stage", "thr", "seconds", "peak MB");
    for p in &all {
        for s in &p.stages {
            println!("{:<24} {:>9} {:>10} {:<22} {:>3} {:>11.4e} {:>9.1}  {}", p.name, p.unknowns, p.nonzeros, s.stage, s.threads, s.seconds, s.peak_rss_mb, s.note);
            rows.push(vec![p.name.clone(), p.unknowns.to_string(), p.nonzeros.to_string(), s.stage.clone(), s.threads.to_string(), format!("{:.6e}", s.seconds), format!("{:.1}", s.peak_rss_mb), s.note.replace(',', ";")]);
        }
    }
    dir.write_csv_str("bench.csv", &["problem", "unknowns", "nonzeros", "stage", "threads", "seconds", "peak_rss_mb", "note"], &rows)?;
    dir.write_json("bench.json", &serde_json::json!({"velum_version": VERSION, "quick": quick, "problems": all}))?;
    Ok(())
}
