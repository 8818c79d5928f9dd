//! velum's eigen stage against SLEPc + MUMPS, the solver a stability
//! researcher with large problems would pick (`velum bench --peer`, and the
//! `eigen_slepc_mumps` stage of `velum bench`).
//!
//! Problem: the 2-d plate (cases/fsi_solid2d.toml) at Re = 25.2, base state
//! q by continuation, J = -K(q), M = C(q); one shift s = i omega_2 (the
//! in-vacuo mode-2 frequency, near the flutter eigenvalue), the nev = 6
//! eigenvalues of J x = lambda M x nearest s, tolerance 1e-10, one thread.
//!
//! * velum: shift-invert Krylov-Schur on T = (J - s M)^{-1} M with the default
//!   complex LU of A = J - s M (the multifrontal LU; [`crate::solvers::eigen::shift_invert`]);
//!   the eigen stage is LU + Krylov, as SLEPc's is setup + solve. faer's
//!   supernodal LU (`linear.lu = "amd_ata"`) is timed beside it (fill, factor, solve).
//! * peer: `slepc_peer.py` (embedded here, written beside the exported J.mtx,
//!   M.mtx and run with the system python3): SLEPc's Krylov-Schur, ST
//!   sinvert, KSP preonly, PC lu with MUMPS, target s; then MUMPS alone on
//!   A: factor time, factor entries INFOG(29), ordering, time of one solve.
//!
//! Per level: unknowns n, the exact L + U entries of velum's factors
//! ([`SymbolicFactor::exact_fill`]: strict L plus U with its diagonal, dense
//! fronts counted whole as MUMPS counts them) against
//! MUMPS's factor entries, complex factor and solve times of both, both eigen
//! stages and their ratio velum / peer, and |lambda_velum - lambda_peer| of
//! the eigenvalue nearest s. The two are run alternately (velum, peer, velum,
//! peer, ...; medians) so that a shared machine's load falls on both. When
//! slepc4py cannot be imported the peer columns are empty and the note says why.

use super::{load_average, Stage};
use crate::assembly::{Assembled, Want};
use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::{OutDir, Silent, VERSION};
use crate::models::fsi::Fsi;
use crate::solvers::eigen::{shift_invert, EigenSettings, KrylovMethod, ShiftResult};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::NewtonSettings;
use crate::studies::fsi::steady_base;
use crate::studies::settings::OfCase;
use crate::system::System;
use faer::c64;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The peer script (src/bench/slepc_peer.py).
pub const SCRIPT: &str = include_str!("slepc_peer.py");

/// How to install the peer (Debian's packages).
pub const INSTALL: &str =
    "apt-get install python3-slepc4py-complex python3-petsc4py-complex python3-slepc4py python3-petsc4py (Debian's PETSc/SLEPc 3.18 complex builds; the system python3)";

/// One eigenvalue the peer found, with its own residual ||J x - lambda M x|| / ||x||.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PeerEigenvalue {
    pub re: f64,
    pub im: f64,
    pub residual: f64,
}

/// What `slepc_peer.py` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PeerRun {
    pub peer: String,
    pub unknowns: usize,
    pub shift: [f64; 2],
    pub nev: usize,
    pub tol: f64,
    pub ncv: usize,
    pub eps_seconds: f64,
    /// CPU time of the same (the process's; robust on a loaded machine).
    #[serde(default)]
    pub eps_cpu_seconds: f64,
    pub eps_setup_seconds: f64,
    pub eps_restarts: usize,
    pub n_converged: usize,
    pub eigenvalues: Vec<PeerEigenvalue>,
    pub mumps_factor_seconds: f64,
    #[serde(default)]
    pub mumps_factor_cpu_seconds: f64,
    pub mumps_solve_seconds: f64,
    pub mumps_factor_entries: u64,
    pub mumps_ordering: String,
    pub mumps_solve_residual: f64,
}

/// The interpreter that has Debian's petsc4py (the system one, not a virtualenv's).
fn python() -> PathBuf {
    let sys = PathBuf::from("/usr/bin/python3");
    if sys.exists() {
        sys
    } else {
        PathBuf::from("python3")
    }
}

/// Write the peer script into `dir` and check that it can import slepc4py:
/// Ok(script path and the peer's versions) or Err(why not, for the note).
pub fn peer_ready(dir: &Path) -> std::result::Result<(PathBuf, String), String> {
    let script = dir.join("slepc_peer.py");
    std::fs::write(&script, SCRIPT).map_err(|e| format!("cannot write {}: {e}", script.display()))?;
    let out = std::process::Command::new(python())
        .arg(&script)
        .arg("--check")
        .output()
        .map_err(|e| format!("no python3 ({e}); install: {INSTALL}"))?;
    if out.status.success() {
        Ok((script, String::from_utf8_lossy(&out.stdout).trim().to_string()))
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("").trim().to_string();
        Err(format!("slepc4py not importable ({last}); install: {INSTALL}"))
    }
}

/// Run the peer on DIR/J.mtx, DIR/M.mtx.
pub fn run_peer(script: &Path, mats: &Path, shift: c64, nev: usize, tol: f64) -> Result<PeerRun> {
    let out = std::process::Command::new(python())
        .arg(script)
        .arg(mats)
        .arg("--shift")
        .arg(format!("{:e},{:e}", shift.re, shift.im))
        .arg("--nev")
        .arg(nev.to_string())
        .arg("--tol")
        .arg(format!("{tol:e}"))
        .output()
        .map_err(|e| VelumError::solver("SLEPc peer", e.to_string()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(VelumError::solver("SLEPc peer", err.lines().last().unwrap_or("failed").to_string()));
    }
    serde_json::from_slice(&out.stdout).map_err(|e| VelumError::solver("SLEPc peer", format!("unreadable output: {e}")))
}

/// The settings of the compared eigen solve (nev 6, tol 1e-10, velum's Krylov-Schur).
pub fn compared_settings() -> EigenSettings {
    EigenSettings { nev: 6, tol: 1e-10, method: KrylovMethod::Velum, ..Default::default() }
}

/// The converged eigenvalue nearest the shift.
fn nearest(r: &ShiftResult) -> Option<c64> {
    let s = c64::new(r.shift[0], r.shift[1]);
    r.pairs.iter().filter(|p| p.converged).map(|p| p.lambda()).min_by(|a, b| (a - s).norm().total_cmp(&(b - s).norm()))
}

fn peer_nearest(p: &PeerRun) -> Option<c64> {
    let s = c64::new(p.shift[0], p.shift[1]);
    p.eigenvalues.iter().map(|e| c64::new(e.re, e.im)).min_by(|a, b| (a - s).norm().total_cmp(&(b - s).norm()))
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// One level of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PeerLevel {
    pub level: u32,
    pub unknowns: usize,
    pub nonzeros: usize,
    pub shift: [f64; 2],
    /// Exact L + U entries of velum's ordering (strict L, U with diagonal).
    pub velum_lu_entries: usize,
    /// Complex factorisation of J - s M: first (new storage) and refactorisation (storage reused), s.
    pub velum_factor_first_seconds: f64,
    pub velum_factor_seconds: f64,
    /// One complex solve, s (mean of 20).
    pub velum_solve_seconds: f64,
    /// The same three for faer's supernodal LU on AMD of A^T A (`linear.lu =
    /// "amd_ata"`, the default before the multifrontal LU), measured in the same run.
    pub faer_lu_entries: usize,
    pub faer_factor_seconds: f64,
    pub faer_solve_seconds: f64,
    /// Eigen stage (LU + Krylov), median, s; and its parts of that run.
    pub velum_eigen_seconds: f64,
    /// CPU time of the eigen stage (median), s.
    pub velum_eigen_cpu_seconds: f64,
    pub velum_eigen_lu_seconds: f64,
    pub velum_eigen_krylov_seconds: f64,
    pub velum_operator_applications: usize,
    pub velum_lambda: Option<[f64; 2]>,
    pub repeats: usize,
    pub peer: Option<PeerRun>,
    /// The peer's eigen stage (EPS setup + solve), median, s.
    pub peer_eigen_seconds: Option<f64>,
    pub peer_eigen_cpu_seconds: Option<f64>,
    pub peer_factor_seconds: Option<f64>,
    pub peer_solve_seconds: Option<f64>,
    /// velum eigen stage / peer eigen stage (wall, and CPU).
    pub ratio: Option<f64>,
    pub cpu_ratio: Option<f64>,
    /// velum complex refactorisation / MUMPS factorisation.
    pub factor_ratio: Option<f64>,
    /// |lambda_velum - lambda_peer| / |lambda_velum| of the eigenvalue nearest the shift.
    pub eigenvalue_difference: Option<f64>,
    pub note: String,
}

/// The complex LU of A = J - s M: first factorisation, refactorisation, mean solve time.
fn velum_lu_times(sym: &SymbolicFactor, a: &Assembled, s: c64) -> Result<(f64, f64, f64)> {
    let vals: Vec<c64> = a.k.iter().zip(&a.c).map(|(kk, cc)| c64::new(-kk - s.re * cc, -s.im * cc)).collect();
    let mut lu = SparseLu::<c64>::new(sym);
    let t0 = Instant::now();
    lu.factor(&vals)?;
    let first = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    lu.factor(&vals)?;
    let refac = t1.elapsed().as_secs_f64();
    let b: Vec<c64> = (0..vals.len().min(lu.n())).map(|i| c64::new(1.0 + (i % 7) as f64, (i % 3) as f64)).collect();
    let mut x = b.clone();
    let reps = 20;
    let t2 = Instant::now();
    for _ in 0..reps {
        x.copy_from_slice(&b);
        lu.solve_in_place(&mut x)?;
    }
    let solve = t2.elapsed().as_secs_f64() / reps as f64;
    let res = lu.relative_residual(&x, &b);
    if !(res < 1e-8) {
        return Err(VelumError::Singular { what: "peer bench LU".into(), detail: format!("relative residual {res:.1e}") });
    }
    Ok((first, refac, solve))
}

/// The base state and matrices of the plate at one mesh level.
fn plate_level(level: u32) -> Result<(Fsi, Assembled, f64)> {
    let case = Case::preset_with("fsi_solid2d", &[format!("mesh.level={level}")])?;
    let mut m = Fsi::from_case(&case)?;
    let re = case.flow.as_ref().map(|f| f.re).unwrap_or(25.2);
    let ns = NewtonSettings::of(&case);
    let (q, _) = steady_base(&mut m, re, &ns, &Silent)?;
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a)?;
    let w2 = m.invacuo_omega(2);
    Ok((m, a, w2))
}

/// Compare at one level (J, M exported into `dir`); `script` is None when the
/// peer is not available (`why` says why).
fn compare_level(level: u32, dir: &Path, script: Option<&Path>, why: &str, reps: usize, quiet: bool) -> Result<PeerLevel> {
    let (m, a, w2) = plate_level(level)?;
    let s = c64::new(0.0, w2);
    let pattern = m.pattern();
    let (n, nnz) = (pattern.ncols(), pattern.row_idx().len());
    let sym = SymbolicFactor::new(pattern)?;
    let vals: Vec<c64> = a.k.iter().zip(&a.c).map(|(kk, cc)| c64::new(-kk - s.re * cc, -s.im * cc)).collect();
    let (l, u) = sym.exact_fill(&vals)?;
    let (f_first, f_re, solve) = velum_lu_times(&sym, &a, s)?;
    let (faer_fill, faer_factor, faer_solve) = {
        let fs = SymbolicFactor::with_kind(pattern, crate::solvers::linear::LuKind::AmdAta)?;
        let (fl, fu) = fs.exact_fill(&vals)?;
        let (_, fr, fsv) = velum_lu_times(&fs, &a, s)?;
        (fl + fu, fr, fsv)
    };
    drop(vals);
    let mats = dir.join(format!("level{level}"));
    if script.is_some() {
        crate::io::matrix_market::export_eigenproblem(
            &mats,
            pattern,
            &a.k,
            &a.c,
            &[format!("velum bench --peer, plate level {level}, Re = 25.2")],
        )?;
    }
    let es = compared_settings();
    let (mut tv, mut tp) = (Vec::new(), Vec::new());
    let (mut cv, mut cp) = (Vec::new(), Vec::new());
    let mut last: Option<ShiftResult> = None;
    let mut peer: Option<PeerRun> = None;
    let mut note = String::new();
    for rep in 0..reps.max(1) {
        let t0 = Instant::now();
        let c0 = super::process_cpu_seconds();
        let r = shift_invert(&sym, &a.k, &a.c, s, &es)?;
        tv.push(t0.elapsed().as_secs_f64());
        cv.push(super::process_cpu_seconds() - c0);
        last = Some(r);
        if let Some(sc) = script {
            match run_peer(sc, &mats, s, es.nev, es.tol) {
                Ok(p) => {
                    tp.push(p.eps_seconds);
                    cp.push(p.eps_cpu_seconds);
                    peer = Some(p);
                }
                Err(e) => {
                    note = format!("peer failed: {e}");
                    break;
                }
            }
        }
        if !quiet {
            eprintln!("bench --peer: level {level} ({n} unknowns) repeat {} done", rep + 1);
        }
    }
    if script.is_none() {
        note = format!("peer skipped: {why}");
    }
    let r = last.ok_or_else(|| VelumError::solver("bench", "no eigen run"))?;
    let lv = nearest(&r);
    let tvm = median(&mut tv);
    let tpm = if tp.is_empty() { None } else { Some(median(&mut tp)) };
    let cvm = median(&mut cv);
    let cpm = if cp.is_empty() { None } else { Some(median(&mut cp)) };
    let diff = match (lv, peer.as_ref().and_then(peer_nearest)) {
        (Some(x), Some(y)) => Some((x - y).norm() / x.norm().max(1e-300)),
        _ => None,
    };
    Ok(PeerLevel {
        level,
        unknowns: n,
        nonzeros: nnz,
        shift: [s.re, s.im],
        velum_lu_entries: l + u,
        velum_factor_first_seconds: f_first,
        velum_factor_seconds: f_re,
        velum_solve_seconds: solve,
        faer_lu_entries: faer_fill,
        faer_factor_seconds: faer_factor,
        faer_solve_seconds: faer_solve,
        velum_eigen_seconds: tvm,
        velum_eigen_cpu_seconds: cvm,
        velum_eigen_lu_seconds: r.lu_seconds,
        velum_eigen_krylov_seconds: r.arnoldi_seconds,
        velum_operator_applications: r.operator_applications,
        velum_lambda: lv.map(|z| [z.re, z.im]),
        repeats: tv.len(),
        peer_eigen_seconds: tpm,
        peer_eigen_cpu_seconds: cpm,
        cpu_ratio: cpm.map(|p| cvm / p),
        peer_factor_seconds: peer.as_ref().map(|p| p.mumps_factor_seconds),
        peer_solve_seconds: peer.as_ref().map(|p| p.mumps_solve_seconds),
        ratio: tpm.map(|p| tvm / p),
        factor_ratio: peer.as_ref().map(|p| f_re / p.mumps_factor_seconds),
        eigenvalue_difference: diff,
        peer,
        note,
    })
}

/// The `eigen_slepc_mumps` stage of `velum bench`: the peer on the matrices
/// of a bench problem (written into `dir`), or a stage with a note saying why
/// it was skipped.
pub fn peer_stage(
    dir: &Path,
    pattern: &faer::sparse::SymbolicSparseColMat<usize>,
    a: &Assembled,
    s: c64,
    velum: Option<&ShiftResult>,
) -> Result<Stage> {
    let mut st = Stage {
        stage: "eigen_slepc_mumps".into(),
        threads: 1,
        seconds: f64::NAN,
        cpu_seconds: f64::NAN,
        repeats: 0,
        peak_rss_mb: 0.0,
        note: String::new(),
    };
    std::fs::create_dir_all(dir).map_err(|e| VelumError::io(dir, e))?;
    match peer_ready(dir) {
        Err(why) => st.note = format!("skipped: {why}"),
        Ok((script, _)) => {
            crate::io::matrix_market::export_eigenproblem(dir, pattern, &a.k, &a.c, &["velum bench".to_string()])?;
            let es = compared_settings();
            match run_peer(&script, dir, s, es.nev, es.tol) {
                Err(e) => st.note = format!("peer failed: {e}"),
                Ok(p) => {
                    st.seconds = p.eps_seconds;
                    st.repeats = 1;
                    let d = match (velum.and_then(nearest), peer_nearest(&p)) {
                        (Some(x), Some(y)) => format!("{:.1e}", (x - y).norm() / x.norm().max(1e-300)),
                        _ => "-".into(),
                    };
                    st.note = format!(
                        "{}: setup {:.3} s, MUMPS factor {:.3} s ({} entries, {}), solve {:.4} s, {} converged; nearest eigenvalue differs from velum's by {d} relative",
                        p.peer, p.eps_setup_seconds, p.mumps_factor_seconds, p.mumps_factor_entries, p.mumps_ordering, p.mumps_solve_seconds, p.n_converged
                    );
                }
            }
        }
    }
    Ok(st)
}

/// `velum bench --peer --levels ...`: the per-level table (peer.json, peer.md).
pub fn peer_bench(levels: &[u32], out: &Path, quiet: bool) -> Result<()> {
    let dir = OutDir::create(out)?;
    let ready = peer_ready(&dir.file(""));
    let (script, why, version) = match &ready {
        Ok((p, v)) => (Some(p.as_path()), String::new(), v.clone()),
        Err(w) => (None, w.clone(), String::new()),
    };
    let load_start = load_average();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().map_err(|e| VelumError::solver("bench", e.to_string()))?;
    let mut rows = Vec::new();
    for &l in levels {
        let reps = if l >= 3 { 1 } else { 3 };
        let row = pool.install(|| compare_level(l, &dir.file(""), script, &why, reps, quiet))?;
        rows.push(row);
    }
    let load_end = load_average();
    dir.write_json(
        "peer.json",
        &serde_json::json!({"velum_version": VERSION, "peer": version, "install": INSTALL, "load_average_start": load_start, "load_average_end": load_end, "levels": rows}),
    )?;
    let f = |x: Option<f64>, d: usize| x.map(|v| format!("{v:.d$}")).unwrap_or_else(|| "-".into());
    let mut md = format!(
        "velum bench --peer — plate (fsi_solid2d) at Re = 25.2, shift i omega_2, nev 6, tol 1e-10, one thread; load average {load_start:.1} at start, {load_end:.1} at end\n\n\
         | level | unknowns | L+U velum ({lu}) | L+U faer (AMD A^T A) | MUMPS factor entries | velum factor s | faer factor s | MUMPS factor s | velum solve ms | faer solve ms | MUMPS solve ms | velum eigen s (CPU) | SLEPc + MUMPS s (CPU) | ratio wall (CPU) | applications | eigenvalue difference |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        lu = crate::solvers::linear::LuKind::default().ordering()
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {:.2}M | {:.2}M | {} | {:.3} | {:.3} | {} | {:.1} | {:.1} | {} | {:.3} ({:.3}) | {} ({}) | {} ({}) | {} | {} |\n",
            r.level,
            r.unknowns,
            r.velum_lu_entries as f64 / 1e6,
            r.faer_lu_entries as f64 / 1e6,
            r.peer
                .as_ref()
                .map(|p| format!("{:.2}M ({})", p.mumps_factor_entries as f64 / 1e6, p.mumps_ordering))
                .unwrap_or_else(|| "-".into()),
            r.velum_factor_seconds,
            r.faer_factor_seconds,
            f(r.peer_factor_seconds, 3),
            1e3 * r.velum_solve_seconds,
            1e3 * r.faer_solve_seconds,
            f(r.peer_solve_seconds.map(|s| 1e3 * s), 1),
            r.velum_eigen_seconds,
            r.velum_eigen_cpu_seconds,
            f(r.peer_eigen_seconds, 3),
            f(r.peer_eigen_cpu_seconds, 3),
            f(r.ratio, 2),
            f(r.cpu_ratio, 2),
            r.velum_operator_applications,
            r.eigenvalue_difference.map(|d| format!("{d:.1e}")).unwrap_or_else(|| "-".into()),
        ));
    }
    for r in &rows {
        if !r.note.is_empty() {
            md.push_str(&format!("\nlevel {}: {}\n", r.level, r.note));
        }
    }
    std::fs::write(dir.file("peer.md"), &md).map_err(|e| VelumError::Io { path: dir.file("peer.md"), source: e })?;
    if !quiet {
        print!("{md}");
    }
    Ok(())
}
