//! The CLI contract: clear errors naming the field (exit code 2, no panic),
//! `--set` overrides, summary.json contents.

use std::path::PathBuf;
use std::process::Command;
use velum::case::Case;
use velum::VelumError;

fn velum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_velum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("velum-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn beam_case_text() -> String {
    std::fs::read_to_string("cases/invacuo_beam1d.toml").unwrap()
}

/// Run velum, expect exit code 2 and an error message containing every `needle`.
fn expect_case_error(args: &[&str], needles: &[&str]) {
    let out = velum().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "args {args:?}: expected `{n}` in `{err}`");
    }
}

#[test]
fn missing_file_is_exit_2_and_names_the_file() {
    expect_case_error(&["eigen", "no/such/case.toml", "--quiet"], &["no/such/case.toml"]);
}

#[test]
fn malformed_toml_names_file_and_line() {
    let d = tmp("malformed");
    let p = d.join("bad.toml");
    std::fs::write(&p, "[problem]\nkind = \"invacuo_beam1d\"\n[mesh\nelements = 3\n").unwrap();
    expect_case_error(&["eigen", p.to_str().unwrap(), "--quiet"], &["bad.toml", "malformed TOML", "line 3"]);
}

#[test]
fn unknown_key_is_named() {
    let d = tmp("unknown");
    let p = d.join("c.toml");
    std::fs::write(&p, beam_case_text().replace("elements = 64", "elemnts = 64")).unwrap();
    expect_case_error(&["eigen", p.to_str().unwrap(), "--quiet"], &["mesh.elemnts", "unknown field"]);
    // unknown section too
    let p2 = d.join("c2.toml");
    std::fs::write(&p2, format!("{}\n[bogus]\nx = 1\n", beam_case_text())).unwrap();
    expect_case_error(&["eigen", p2.to_str().unwrap(), "--quiet"], &["bogus"]);
}

#[test]
fn wrong_type_is_named() {
    expect_case_error(
        &["eigen", "cases/invacuo_beam1d.toml", "--set", "mesh.elements=\"ten\"", "--quiet"],
        &["mesh.elements", "invalid type"],
    );
    expect_case_error(&["steady", "cases/invacuo_beam1d.toml", "--set", "beam.thickness=true", "--quiet"], &["beam.thickness"]);
}

#[test]
fn non_physical_values_are_named() {
    for (set, field) in [
        ("mesh.elements=0", "mesh.elements"),
        ("beam.thickness=-0.1", "beam.thickness"),
        ("beam.thickness=0", "beam.thickness"),
        ("beam.length=0", "beam.length"),
        ("beam.length=-2", "beam.length"),
        ("time.dt=0", "time.dt"),
        ("eigen.nev=0", "eigen.nev"),
        ("load.increments=0", "load.increments"),
        ("beam.poisson=0.7", "beam.poisson"),
    ] {
        expect_case_error(&["eigen", "cases/invacuo_beam1d.toml", "--set", set, "--quiet"], &[field]);
    }
}

#[test]
fn malformed_override_is_named() {
    expect_case_error(
        &["eigen", "cases/invacuo_beam1d.toml", "--set", "mesh.elements", "--quiet"],
        &["mesh.elements", "section.field=value"],
    );
    expect_case_error(
        &["eigen", "cases/invacuo_beam1d.toml", "--set", "problem.kind=flute", "--quiet"],
        &["problem.kind", "unknown variant"],
    );
}

#[test]
fn library_errors_are_typed() {
    let text = beam_case_text().replace("elements = 64", "elements = -3");
    match Case::from_toml_str(&text, "inline", &[]) {
        Err(VelumError::Case { field, .. }) => assert_eq!(field, "mesh.elements"),
        other => panic!("expected a case error, got {other:?}"),
    }
    let c = Case::from_toml_str(&beam_case_text(), "inline", &["mesh.elements=8".into(), "load.amplitude=0.2".into()]).unwrap();
    assert_eq!(c.mesh.elements, Some(8));
    assert_eq!(c.load.amplitude, 0.2);
}

#[test]
fn summary_json_records_version_mesh_and_overrides() {
    let d = tmp("summary");
    let out = velum()
        .args(["eigen", "cases/invacuo_beam1d.toml", "--set", "mesh.elements=8", "--set", "load.kind=none", "--quiet", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["velum_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(s["case"]["mesh"]["elements"], 8);
    assert_eq!(s["model"]["elements"], 8);
    assert_eq!(s["model"]["unknowns"], 9 * 8 - 6);
    let eig = s["results"]["eigenvalues"].as_array().unwrap();
    assert!(!eig.is_empty());
    for e in eig {
        for k in ["re", "im", "residual", "converged"] {
            assert!(e.get(k).is_some(), "eigenvalue entry lacks {k}");
        }
    }
    assert!(d.join("eigenvalues.csv").exists());
    assert!(d.join("modes.csv").exists());
}

#[test]
fn bench_quick_smoke_test() {
    let d = tmp("bench");
    let out = velum().args(["bench", "--quick", "--quiet", "--out"]).arg(&d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("bench.json")).unwrap()).unwrap();
    let probs = s["problems"].as_array().unwrap();
    assert!(!probs.is_empty());
    for p in probs {
        let stages = p["stages"].as_array().unwrap();
        assert!(stages.iter().any(|s| s["threads"] == 1) && stages.iter().any(|s| s["threads"] == 2));
        assert!(stages.iter().all(|s| s["seconds"].as_f64().unwrap() >= 0.0));
    }
}

// ------------------------------------------------------------ what a user sees

fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("velum-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn track_without_onset_exits_3_with_a_verdict() {
    let d = fresh("no-onset");
    let out = velum()
        .args(["track", "cases/fsi_beam1d.toml", "--one-level", "--quiet", "--out"])
        .arg(&d)
        .args(["--set", "mesh.level=0", "--set", "track.re_start=22", "--set", "track.re_end=30", "--set", "track.steps=2"])
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{line} {}", String::from_utf8_lossy(&out.stderr));
    assert!(line.contains("unstable throughout"), "{line}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["results"]["verdict"], "unstable_throughout");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn run_that_stops_early_keeps_trace_and_summary_and_exits_1() {
    let d = fresh("early-stop");
    let out = velum()
        // an impulsive start (the inflow on in one step) at Re 252 defeats Newton in step 2
        // (time.dt = 1e-300 no longer fails: the step is then at the residual's round-off floor
        // from the start, and the state correctly does not move); with substeps allowed
        // (time.max_splits, default 4) the step is retried as 2..16 substeps and succeeds, so
        // they are switched off here
        .args(["run", "cases/fig9_10U.toml", "--quiet", "--out"])
        .arg(&d)
        .args(["--set", "mesh.level=0", "--set", "time.ramp_steps=1", "--set", "time.steps=3", "--set", "time.max_splits=0"])
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{line}");
    assert!(line.contains("stopped early"), "{line}");
    assert!(d.join("trace.csv").exists());
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert!(s["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("stopped early")), "{}", s["warnings"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn failed_commands_leave_no_empty_output_folder() {
    let d = fresh("failed-plot");
    let out = velum().args(["plot", "nosuch", "--out"]).arg(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("fig2_static_shapes"), "the error lists the names");
    assert!(!d.exists(), "empty folder left behind by plot");
    let d = fresh("failed-steady");
    let out = velum()
        .args(["steady", "cases/fsi_beam1d.toml", "--quiet", "--set", "mesh.level=0", "--set", "newton.max_iter=1", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(!d.exists(), "empty folder left behind by steady");
}

#[test]
fn plot_works_from_another_directory() {
    let d = fresh("plot-elsewhere");
    let out = velum().args(["plot", "mesh_slit", "--quiet", "--out"]).arg(&d).current_dir(std::env::temp_dir()).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    for ext in ["png", "svg", "csv"] {
        assert!(d.join(format!("mesh_slit.{ext}")).exists(), "{ext}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn progress_is_plain_lines_in_a_log_and_quiet_keeps_the_result() {
    // stderr is a pipe here, as in a batch job: plain `[velum]` lines, no bar
    let d = fresh("progress");
    let out = velum().args(["steady", "cases/fsi_beam1d.toml", "--set", "mesh.level=0", "--out"]).arg(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.lines().any(|l| l.starts_with("[velum] ")), "no plain progress lines: {err}");
    assert!(!err.contains('\r'), "terminal control characters in a log: {err:?}");
    let res = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(!res.trim().is_empty());
    // --quiet: no progress, the same one-line result
    let q = velum().args(["steady", "cases/fsi_beam1d.toml", "--set", "mesh.level=0", "--quiet", "--out"]).arg(&d).output().unwrap();
    assert!(!String::from_utf8_lossy(&q.stderr).contains("[velum]"));
    let first = |s: &str| s.lines().next().unwrap_or("").split(',').next().unwrap_or("").to_string();
    assert_eq!(first(&String::from_utf8_lossy(&q.stdout)), first(&res));
    let _ = std::fs::remove_dir_all(&d);
}
