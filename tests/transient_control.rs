//! Transients at the cost of a few solves per step (issue 19): simplified
//! Newton against full Newton, a failed step retried as substeps on a problem
//! with a known solution, kill-and-resume of the real binary bit for bit, and
//! the refusal of a checkpoint of another case; error-controlled steps on an
//! ODE and an index-2 system with known solutions and on Turek-Hron FSI2.

use faer::sparse::SymbolicSparseColMat;
use std::path::{Path, PathBuf};
use std::process::Command;
use velum::assembly::{Assembled, Want};
use velum::case::{Case, TimeScheme};
use velum::io::Silent;
use velum::models::fsi::Fsi;
use velum::solvers::newton::NewtonSettings;
use velum::solvers::time::{ErrorControl, StepSettings, Stepper};
use velum::studies::fsi::{run_fsi_with, SnapshotPlan};
use velum::system::System;

fn case(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn simplified_newton_matches_full_newton_with_a_fraction_of_the_factorisations() {
    let sets = ["mesh.level=1", "fsi.start=base_eigenvector", "fsi.perturbation=1e-3", "time.dt=0.1", "time.steps=40"];
    let mut runs = Vec::new();
    for newton in ["full", "simplified"] {
        let mut s: Vec<&str> = sets.to_vec();
        let n = format!("time.newton={newton}");
        s.push(&n);
        let c = case("fsi_beam1d.toml", &s);
        let mut m = Fsi::from_case(&c).unwrap();
        let r = run_fsi_with(&mut m, &c, &Silent, SnapshotPlan::default()).unwrap();
        assert!(r.stopped_early.is_none(), "{newton}: {:?}", r.stopped_early);
        runs.push(r);
    }
    let (full, simp) = (&runs[0], &runs[1]);
    let amp = full.trace.rows.iter().map(|x| (x.tip_y - full.tip_base[1]).abs()).fold(0.0f64, f64::max);
    let diff = full.trace.rows.iter().zip(&simp.trace.rows).map(|(a, b)| (a.tip_y - b.tip_y).abs()).fold(0.0f64, f64::max);
    // both solve every step to newton.tol = 1e-10 relative: the traces agree far below the amplitude
    assert!(diff < 1e-6 * amp, "tip traces differ by {diff:.3e} (amplitude {amp:.3e})");
    let (cf, cs) = (full.counts, simp.counts);
    assert_eq!(cf.steps, 40);
    assert_eq!(cs.steps, 40);
    assert_eq!(cf.solve.factorisations, cf.newton_iterations, "full Newton factorises every iteration: {cf:?}");
    assert!(cs.solve.factorisations * 4 <= cf.solve.factorisations, "simplified {cs:?} against full {cf:?}");
    assert_eq!(cs.solve.solves, cs.newton_iterations, "one solve per simplified iteration: {cs:?}");
}

/// dq/dt = -q^3 (exact q(t) = q0 / sqrt(1 + 2 q0^2 t)), one unknown.
struct Cubic {
    pattern: SymbolicSparseColMat<usize>,
    alg: Vec<bool>,
}

impl Cubic {
    fn new() -> Self {
        Cubic { pattern: SymbolicSparseColMat::new_checked(1, 1, vec![0, 1], None, vec![0]), alg: vec![false] }
    }
}

impl System for Cubic {
    fn n_dofs(&self) -> usize {
        1
    }
    fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn assemble(&self, _t: f64, q: &[f64], qdot: &[f64], want: Want, out: &mut Assembled) -> velum::Result<()> {
        out.r = if want.residual { vec![qdot[0] + q[0].powi(3)] } else { Vec::new() };
        out.k = if want.jacobian { vec![3.0 * q[0] * q[0]] } else { Vec::new() };
        out.c = if want.mass { vec![1.0] } else { Vec::new() };
        Ok(())
    }
    fn algebraic(&self) -> &[bool] {
        &self.alg
    }
}

#[test]
fn a_step_whose_newton_fails_is_retried_as_substeps_and_stays_accurate() {
    let sys = Cubic::new();
    let q0 = 10.0;
    let ns = NewtonSettings { max_iter: 6, ..Default::default() };
    let exact = |t: f64| q0 / (1.0 + 2.0 * q0 * q0 * t).sqrt();
    // without splits the first step (q from 10 towards ~0.7 at dt = 0.01) fails in 6 iterations
    let settings = StepSettings { max_splits: 0, ..StepSettings::default() };
    let mut st = Stepper::with_settings(&sys, TimeScheme::Midpoint, 0.5, 0.01, 0.0, ns, settings).unwrap();
    let mut q = vec![q0];
    assert!(st.step(&sys, &mut q).is_err(), "the test needs a step that fails at full size");
    assert_eq!(q[0], q0, "a failed step leaves the state as it was");
    // with splits: every step done, the solution within the midpoint rule's accuracy
    let settings = StepSettings { max_splits: 8, ..settings };
    let mut st = Stepper::with_settings(&sys, TimeScheme::Midpoint, 0.5, 0.01, 0.0, ns, settings).unwrap();
    let mut q = vec![q0];
    for _ in 0..100 {
        st.step(&sys, &mut q).unwrap();
    }
    assert!(st.counts.split_steps >= 1, "{:?}", st.counts);
    assert!((st.t - 1.0).abs() < 1e-12);
    let e = exact(1.0);
    assert!((q[0] - e).abs() < 1e-3 * e, "q(1) = {} against exact {e}", q[0]);
    assert!(st.last_split_reason.as_deref().is_some_and(|s| s.contains("substeps")), "{:?}", st.last_split_reason);
}

#[test]
fn error_controlled_steps_follow_a_known_solution_with_growing_steps() {
    // dq/dt = -q^3 from q0 = 1: the solution slows down, so the steps should grow
    let sys = Cubic::new();
    let exact = |t: f64| 1.0 / (1.0 + 2.0 * t).sqrt();
    let mut errors = Vec::new();
    for tol in [1e-4, 1e-6] {
        let ec = ErrorControl { tol, h_min: 1e-9, h_max: 1.0 };
        let mut st =
            Stepper::with_settings(&sys, TimeScheme::Midpoint, 0.5, 1e-3, 0.0, NewtonSettings::default(), StepSettings::default()).unwrap();
        let mut q = vec![1.0];
        let mut hs = Vec::new();
        while st.t < 10.0 * (1.0 - 1e-12) {
            let s = st.step_adaptive(&sys, &mut q, &ec, 10.0 - st.t).unwrap();
            hs.push(s.h);
        }
        assert!((st.t - 10.0).abs() < 1e-9);
        let e = (q[0] - exact(10.0)).abs() / exact(10.0);
        errors.push(e);
        // far fewer steps than at the first step size, and the last step much larger than the first
        assert!(hs.len() < 2_000 && hs[hs.len() - 2] > 8.0 * hs[0], "{} steps, h {} .. {}", hs.len(), hs[0], hs[hs.len() - 2]);
        assert!(e < 50.0 * tol, "tol {tol}: relative error at t = 10 {e:.2e}");
    }
    // a tighter tolerance gives a smaller error
    assert!(errors[1] < 0.1 * errors[0], "{errors:?}");
    // BDF2 is refused
    let mut st = Stepper::new(&sys, TimeScheme::Bdf2, 0.5, 1e-3, 0.0, NewtonSettings::default()).unwrap();
    let ec = ErrorControl { tol: 1e-6, h_min: 1e-9, h_max: 1.0 };
    assert!(st.step_adaptive(&sys, &mut [1.0], &ec, 1.0).is_err());
}

#[test]
fn bad_time_settings_are_refused_naming_the_field() {
    for (set, field) in [
        ("time.dt=0", "time.dt"),
        ("time.dt=nan", "time.dt"),
        ("time.tol=-1", "time.tol"),
        ("time.tol=nan", "time.tol"),
        ("time.refactor_rate=1.5", "time.refactor_rate"),
        ("time.checkpoint_seconds=-3", "time.checkpoint_seconds"),
        ("time.anderson=99", "time.anderson"),
        ("time.predictor=\"wobble\"", "time.predictor"),
    ] {
        let out = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--set", set]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(field), "{set}: {err}");
    }
    let out =
        velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--set", "time.scheme=bdf2", "--set", "time.tol=1e-4"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("time.tol"));
}

fn velum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_velum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("velum-transient-control-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_killed_run_resumes_to_the_same_trace_bit_for_bit() {
    let sets = [
        "--set",
        "mesh.level=1",
        "--set",
        "fsi.start=base_eigenvector",
        "--set",
        "fsi.perturbation=1e-3",
        "--set",
        "time.dt=0.05",
        "--set",
        "time.steps=240",
        "--set",
        "time.checkpoint_every=10",
    ];
    let (a, b) = (tmp("a"), tmp("b"));
    let st = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--out"]).arg(&a).args(sets).output().unwrap().status;
    assert!(st.success());
    // the same run, killed (SIGKILL) once it has written a checkpoint
    let mut child = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--out"]).arg(&b).args(sets).spawn().unwrap();
    let ck = b.join("checkpoint.json");
    let t0 = std::time::Instant::now();
    while !ck.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(ck.exists(), "no checkpoint written");
    let head: serde_json::Value = serde_json::from_slice(&std::fs::read(&ck).unwrap()).unwrap();
    let step = head["header"]["step"].as_u64().unwrap();
    assert!(!status.success() && step < 240, "the run was not killed before its end (step {step}, {status:?})");
    assert!(!b.join("trace.csv").exists());
    let st = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--resume", "--out"]).arg(&b).args(sets).output().unwrap().status;
    assert!(st.success());
    let (ta, tb) = (std::fs::read(a.join("trace.csv")).unwrap(), std::fs::read(b.join("trace.csv")).unwrap());
    assert!(ta == tb, "the resumed trace differs from the uninterrupted one (killed at step {step})");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(b.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["results"]["run"]["resumed_from_step"].as_u64(), Some(step));

    // a checkpoint of another case is refused (exit 2) and nothing is overwritten
    let ck_before = std::fs::read(&ck).unwrap();
    let out = velum()
        .args(["run", "cases/fsi_beam1d.toml", "--quiet", "--resume", "--out"])
        .arg(&b)
        .args(sets)
        .args(["--set", "fsi.perturbation=2e-3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--resume") && err.contains("another case"), "{err}");
    assert!(std::fs::read(&ck).unwrap() == ck_before && std::fs::read(b.join("trace.csv")).unwrap() == tb);
    // and a resume without a checkpoint is bad input too
    let c = tmp("c");
    let out = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--resume", "--out"]).arg(&c).args(sets).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn sigterm_stops_a_run_with_its_trace_and_a_checkpoint_and_resume_finishes_it() {
    let sets = [
        "--set",
        "mesh.level=1",
        "--set",
        "fsi.start=base_eigenvector",
        "--set",
        "time.dt=0.05",
        "--set",
        "time.steps=400",
        "--set",
        "time.checkpoint_every=10",
    ];
    let d = tmp("term");
    let child = velum()
        .args(["run", "cases/fsi_beam1d.toml", "--quiet", "--out"])
        .arg(&d)
        .args(sets)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !d.join("checkpoint.json").exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let st = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(143), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["interrupted"], "SIGTERM");
    let done = s["results"]["run"]["steps_done"].as_u64().unwrap();
    assert!(done < 400, "the run ended before the signal");
    assert!(d.join("trace.csv").exists());
    let ck: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(ck["header"]["step"].as_u64(), Some(done), "the checkpoint is of the last finished step");
    let out = velum().args(["run", "cases/fsi_beam1d.toml", "--quiet", "--resume", "--out"]).arg(&d).args(sets).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["results"]["run"]["resumed_from_step"].as_u64(), Some(done));
    assert_eq!(s["results"]["run"]["steps_done"].as_u64(), Some(400));
    let _ = std::fs::remove_dir_all(&d);
}

/// F(q) = (q_0^3 + q_0 - 2 + 0.1 q_1, q_1 - 0.5 q_0): root (1, 0.5) nearly.
struct Stiff2 {
    pattern: SymbolicSparseColMat<usize>,
}

impl velum::solvers::newton::Nonlinear for Stiff2 {
    fn n(&self) -> usize {
        2
    }
    fn residual(&self, q: &[f64], r: &mut Vec<f64>) -> velum::Result<()> {
        *r = vec![q[0].powi(3) + q[0] - 2.0 + 0.1 * q[1], q[1] - 0.5 * q[0]];
        Ok(())
    }
    fn residual_and_jacobian(&self, q: &[f64], r: &mut Vec<f64>, jac: &mut Vec<f64>) -> velum::Result<()> {
        self.residual(q, r)?;
        // column-major full 2x2 pattern: (0,0), (1,0), (0,1), (1,1)
        *jac = vec![3.0 * q[0] * q[0] + 1.0, -0.5, 0.1, 1.0];
        Ok(())
    }
    fn blocks(&self) -> Option<&[usize]> {
        None
    }
}

#[test]
fn anderson_acceleration_rescues_a_poor_kept_matrix() {
    use velum::solvers::linear::SymbolicFactor;
    use velum::solvers::newton::{refresh, solve_kept, KeptMatrix, NewtonReport, Nonlinear};
    let f = Stiff2 { pattern: SymbolicSparseColMat::new_checked(2, 2, vec![0, 2, 4], None, vec![0, 1, 0, 1]) };
    let sym = SymbolicFactor::new(&f.pattern).unwrap();
    let s = NewtonSettings { tol: 1e-12, max_iter: 400, ..NewtonSettings::default() };
    let mut solved = Vec::new();
    for depth in [0usize, 3] {
        // the matrix of q = (4, 2): dF_0/dq_0 = 49 against 4 at the root, so
        // the plain iteration contracts at about 1 - 4/49 = 0.92 per step
        let mut km = KeptMatrix::new(&sym);
        let mut r = Vec::new();
        refresh(&f, &[4.0, 2.0], &sym, &mut km, &mut r, &mut NewtonReport::default()).unwrap();
        let mut q = vec![1.5, 0.7];
        let rep = solve_kept(&f, &mut q, &sym, &mut km, &s, 0.999, depth).unwrap();
        assert_eq!(rep.counts.factorisations, 0, "depth {depth}: the kept matrix must do it alone: {rep:?}");
        let mut res = Vec::new();
        f.residual(&q, &mut res).unwrap();
        assert!(res.iter().all(|x| x.abs() < 1e-10), "depth {depth}: residual {res:?}");
        solved.push((rep.iterations, q));
    }
    let ((plain, qp), (aa, qa)) = (&solved[0], &solved[1]);
    println!("kept matrix of (4, 2): plain {plain} iterations, Anderson(3) {aa}");
    assert!(*plain > 100, "the plain iteration should crawl: {plain} iterations");
    assert!(*aa <= 12, "Anderson(3) should converge like a secant method: {aa} iterations (plain {plain})");
    assert!((qp[0] - qa[0]).abs() < 1e-10 && (qp[1] - qa[1]).abs() < 1e-10, "{qp:?} {qa:?}");
}

#[test]
fn accelerated_extrapolated_steps_match_full_newton() {
    // the Turek-Hron cases' step settings (Anderson 5, refactor rate 0.7,
    // extrapolated predictor) on the beam: the same trace as full Newton
    let sets = ["mesh.level=1", "fsi.start=base_eigenvector", "fsi.perturbation=1e-3", "time.dt=0.1", "time.steps=40"];
    let mut runs = Vec::new();
    for extra in [&["time.newton=full"][..], &["time.anderson=5", "time.refactor_rate=0.7", "time.predictor=extrapolate"][..]] {
        let mut s: Vec<&str> = sets.to_vec();
        s.extend_from_slice(extra);
        let c = case("fsi_beam1d.toml", &s);
        let mut m = Fsi::from_case(&c).unwrap();
        runs.push(run_fsi_with(&mut m, &c, &Silent, SnapshotPlan::default()).unwrap());
    }
    let (full, acc) = (&runs[0], &runs[1]);
    let amp = full.trace.rows.iter().map(|x| (x.tip_y - full.tip_base[1]).abs()).fold(0.0f64, f64::max);
    let diff = full.trace.rows.iter().zip(&acc.trace.rows).map(|(a, b)| (a.tip_y - b.tip_y).abs()).fold(0.0f64, f64::max);
    println!("diff {diff:.3e} of amplitude {amp:.3e}; {:?} against {:?}", acc.counts, full.counts);
    // newton.tol = 1e-10 relative to a predictor residual O(dt^2) times the
    // condition of the step matrix: a few 1e-6 of the amplitude
    assert!(diff < 1e-5 * amp, "tip traces differ by {diff:.3e} (amplitude {amp:.3e})");
    assert!(acc.counts.solve.factorisations * 10 <= full.counts.solve.factorisations, "{:?} against {:?}", acc.counts, full.counts);
    assert!(acc.step_seconds.total() > 0.0 && acc.step_seconds.factor <= acc.step_seconds.total());
}

/// u1' + p = cos t + 1/2, u2' + p = 1/2 - sin t, u1 + u2 = sin t + cos t (p
/// algebraic: an index-2 constraint, like incompressibility). From the
/// inconsistent start u1 = 0, u2 = 1 + eps the midpoint rule's end values
/// carry (-1)^n eps/2 in u1 and u2 for ever (the constraint holds at the
/// midpoints), whatever the step; u1 - u2 = sin t - cos t - eps is smooth.
struct Constrained {
    pattern: SymbolicSparseColMat<usize>,
    alg: Vec<bool>,
}

impl Constrained {
    fn new() -> Self {
        let col_ptr = vec![0, 3, 6, 9];
        let row_idx = vec![0, 1, 2, 0, 1, 2, 0, 1, 2];
        Constrained { pattern: SymbolicSparseColMat::new_checked(3, 3, col_ptr, None, row_idx), alg: vec![false, false, true] }
    }
}

impl System for Constrained {
    fn n_dofs(&self) -> usize {
        3
    }
    fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn assemble(&self, t: f64, q: &[f64], qdot: &[f64], want: Want, out: &mut Assembled) -> velum::Result<()> {
        let (s, c) = t.sin_cos();
        out.r = if want.residual { vec![qdot[0] + q[2] - c - 0.5, qdot[1] + q[2] - 0.5 + s, q[0] + q[1] - s - c] } else { Vec::new() };
        // column-major dense 3 x 3
        out.k = if want.jacobian { vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0] } else { Vec::new() };
        out.c = if want.mass { vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0] } else { Vec::new() };
        Ok(())
    }
    fn algebraic(&self) -> &[bool] {
        &self.alg
    }
}

#[test]
fn the_midpoint_rules_alternating_mode_does_not_stall_error_control() {
    // end values alternate by +-eps/2 = 5e-4 at every step size: a predictor
    // that does not know the mode sees an error that no step size removes
    let sys = Constrained::new();
    let eps = 1e-3;
    let tol = 1e-6;
    let ec = ErrorControl { tol, h_min: 1e-9, h_max: 1.0 };
    let mut st =
        Stepper::with_settings(&sys, TimeScheme::Midpoint, 0.5, 1e-3, 0.0, NewtonSettings::default(), StepSettings::default()).unwrap();
    let mut q = vec![0.0, 1.0 + eps, 0.0];
    let mut hs = Vec::new();
    let t_end = 5.0;
    while st.t < t_end * (1.0 - 1e-12) {
        let s = st.step_adaptive(&sys, &mut q, &ec, t_end - st.t).unwrap_or_else(|e| panic!("t = {}: {e}", st.t));
        hs.push(s.h);
    }
    // the alternating mode is still there (the scheme does not damp it; the
    // end values' constraint defect is +-eps plus O(h^2) from g'') ...
    let (s, c) = t_end.sin_cos();
    let defect = q[0] + q[1] - s - c;
    assert!((defect.abs() - eps).abs() < 0.2 * eps, "alternating defect {defect:.3e}");
    // ... but the steps grew far above the first, and the smooth part's error
    // is within the sum of the steps' local tolerances (the scale of u is 1)
    assert!(hs.iter().cloned().fold(0.0, f64::max) > 16.0 * hs[0], "h {} .. {:?}", hs[0], hs.iter().cloned().fold(0.0, f64::max));
    assert!(hs.len() < 1_000, "{} steps", hs.len());
    let diff = (q[0] - q[1]) - (s - c - eps);
    assert!(diff.abs() < hs.len() as f64 * tol, "u1 - u2 off by {diff:.3e} after {} steps", hs.len());
    assert_eq!(st.control.accepted, hs.len());
}

#[test]
fn error_controlled_turek_hron_fsi2_grows_its_steps_and_stays_near_a_fine_fixed_step_run() {
    // 0.5 s of FSI2 at level 1 from the eigenvector: time.tol = 1e-4 against fixed steps of dt/4
    let base = ["mesh.level=1", "time.scheme=midpoint", "turek_hron.start=base_eigenvector", "time.steps=100"];
    let run = |extra: &[&str]| {
        let mut s = base.to_vec();
        s.extend_from_slice(extra);
        let c = case("turek_hron_fsi2.toml", &s);
        let (_, r) = velum::studies::turek_hron::run(&c, &Silent).unwrap();
        assert!(r.stopped_early.is_none(), "{extra:?}: {:?}", r.stopped_early);
        r
    };
    let tol = 1e-4;
    let ctrl = run(&["time.tol=1e-4"]);
    let fine = run(&["time.dt=0.00125", "time.steps=400"]);
    let ec = ctrl.error_control.as_ref().expect("an error-control report");
    let (a, b) = (ctrl.trace.last().unwrap(), fine.trace.last().unwrap());
    assert!((a.t - 0.5).abs() < 1e-12 && (b.t - 0.5).abs() < 1e-9, "end times {} {}", a.t, b.t);
    assert_eq!(ec.accepted_steps, ctrl.counts.steps);
    assert!(ec.h_max > 2.0 * 0.005 && ec.h_min >= 0.005 * (1.0 - 1e-12), "steps {:.3e} .. {:.3e} s", ec.h_min, ec.h_max);
    assert!(ec.accepted_steps < 100, "{} steps", ec.accepted_steps);
    // the structure's positions are measured against their largest value, the flag's tip at x = 0.6 m
    let err = (a.uy - b.uy).abs() / 0.6;
    eprintln!(
        "{} steps ({} rejected), h {:.3e} .. {:.3e} s: uy(A) {:.6e} against {:.6e} m, {err:.2e} of 0.6 m",
        ec.accepted_steps, ec.rejected_steps, ec.h_min, ec.h_max, a.uy, b.uy
    );
    assert!(err < 5.0 * tol, "uy(A) {:.6e} against {:.6e} m: {err:.2e} of 0.6 m", a.uy, b.uy);
}
