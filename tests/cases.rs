//! Every case file in cases/ is parsed and run in a short mode with a few
//! scalar checks. A new case file without an entry here fails the test.

use std::path::Path;
use velum::case::Case;

fn load(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Short-mode runs, one per case file.
fn run_case(name: &str) {
    use velum::io::Silent;
    use velum::studies::invacuo;
    let q = Silent;
    match name {
        "invacuo_beam1d.toml" => {
            let c = load(name, &["mesh.elements=16", "load.increments=2"]);
            let mut m = invacuo::build(&c).unwrap();
            let st = invacuo::steady(&mut *m, &c, &q).unwrap();
            // linear tip deflection 0.04 reduced by geometric nonlinearity, a few percent at most... and positive
            assert!(st.tip_deflection[1] > 0.03 && st.tip_deflection[1] < 0.04, "{:?}", st.tip_deflection);
            let c = load(name, &["mesh.elements=16", "load.kind=none", "eigen.nev=4"]);
            let mut m = invacuo::build(&c).unwrap();
            let e = invacuo::eigen(&mut *m, &c).unwrap();
            let w2 = e.eigenvalues.iter().find(|p| p.mode == Some(2)).unwrap();
            assert!(w2.relative_error.unwrap().abs() < 1e-5);
            let c = load(name, &["mesh.elements=16", "time.steps=40"]);
            let mut m = invacuo::build(&c).unwrap();
            let r = invacuo::run(&mut *m, &c, &q, 0).unwrap();
            assert!(r.energy_drift < 1e-3, "energy drift {}", r.energy_drift); // midpoint: bounded O(dt^2) oscillation for the nonlinear beam
        }
        "invacuo_solid2d.toml" => {
            let s = cli(&["eigen", &path(name), "--set", "mesh.nx=8", "--set", "mesh.ny=2", "--set", "load.kind=none"]);
            let e = s["results"]["eigenvalues"].as_array().unwrap();
            let m2 = e.iter().find(|p| p["mode"] == 2).expect("mode 2");
            assert!(m2["relative_error"].as_f64().unwrap().abs() < 2e-2, "{m2}");
        }
        "channel_rigid_plate.toml" => {
            let s = cli(&["steady", &path(name), "--set", "mesh.level=1"]);
            let r = &s["results"]["steady"];
            let dp = r["pressure_drop"].as_f64().unwrap();
            let drag = r["drag"].as_f64().unwrap();
            // level-1 values within 1 % of the level-4 ones (214.755, 40.527)
            assert!((dp / 214.755 - 1.0).abs() < 1e-2 && (drag / 40.527 - 1.0).abs() < 1e-2, "dp {dp}, drag {drag}");
        }
        "orr_sommerfeld.toml" => {
            let s = cli(&["eigen", &path(name), "--set", "mesh.nx=8", "--set", "mesh.ny=32"]);
            let c = &s["results"]["least_stable"]["c"];
            let (cr, ci) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
            assert!((cr - 0.23752649).abs() < 1e-3 && (ci - 0.00373967).abs() < 1e-3, "c = {cr} + {ci} i");
        }
        "orr_sommerfeld_critical.toml" => {
            let s = cli(&["eigen", &path(name), "--set", "mesh.nx=8", "--set", "mesh.ny=32", "--set", "track.re_tol=1e-2"]);
            let rec = s["results"]["critical"]["re_c"].as_f64().unwrap();
            assert!((rec / 5772.22 - 1.0).abs() < 0.05, "Re_c = {rec}");
        }
        n if n.starts_with("fsi_") || n.starts_with("fig9_") => {
            // coarsest mesh: the eigenvalues are found and labelled, the flutter candidate converged
            let s = cli(&["eigen", &path(name), "--set", "mesh.level=1", "--set", "eigen.nev=6", "--set", "fsi.structural_shifts=2"]);
            let f = &s["results"]["eigen"]["flutter"];
            assert!(f["converged"].as_bool().unwrap(), "{f}");
            assert!(f["residual_rel"].as_f64().unwrap() < 1e-8);
            let r = f["omega_over_invacuo"].as_f64().unwrap();
            assert!(r > 0.5 && r < 1.5, "omega / omega_vac = {r}");
            // and a few time steps of the case's transient
            // the first steps of the case's own inflow ramp (an impulsive start, ramp_steps = 1, at Re 252
            // defeats Newton in step 2 of fig9_10U, and so does a 3-step ramp on the corner level 1)
            let s = cli(&["run", &path(name), "--set", "mesh.level=1", "--set", "time.steps=3"]);
            assert!(s["results"]["run"]["seconds_per_step"].as_f64().unwrap() > 0.0);
        }
        n if n.starts_with("turek_hron_") => {
            // `velum steady` at level 2: the published steady quantities (CSM1, CFD1, CFD2, FSI1) within 1 %;
            // FSI2 / FSI3: their (unstable) steady states (eigen, track, run: tests/turek_hron.rs).
            // CFD2 (Re 100) at level 3: its lift is 2.2 % low on level 2 of the corner sequence (docs/turek_hron.md)
            let level = if n.contains("cfd2") { "mesh.level=3" } else { "mesh.level=2" };
            let s = cli(&["steady", &path(name), "--set", level]);
            let r = &s["results"];
            let errs: Vec<f64> = ["ux", "uy", "drag", "lift"].iter().filter_map(|k| r["relative_error"][k].as_f64()).collect();
            assert!(errs.iter().all(|e| e.abs() < 1e-2), "{name}: relative errors {errs:?}");
            assert_eq!(errs.is_empty(), n.contains("fsi2") || n.contains("fsi3"), "{name}: {errs:?}");
            // residual floor: 1.5e-9 for FSI3 (Re 200) on level 2 of the corner sequence, Newton converged by its step test
            assert!(r["values"]["drag"].as_f64().is_none_or(|d| d > 0.0) && r["solve"]["residual"].as_f64().unwrap() < 1e-8, "{name}: {r}");
        }
        other => panic!("case file {other} has no short-mode test in tests/cases.rs"),
    }
}

fn path(name: &str) -> String {
    format!("cases/{name}")
}

/// Run the velum binary quietly into a temporary directory and return summary.json.
fn cli(args: &[&str]) -> serde_json::Value {
    let d = std::env::temp_dir().join(format!("velum-cases-{}-{}", std::process::id(), args.join("_").replace(['/', '=', '.'], "-")));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_velum")).args(args).args(["--quiet", "--out"]).arg(&d).output().unwrap();
    assert!(out.status.success(), "velum {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn every_case_file_runs_in_short_mode() {
    let mut names: Vec<String> = std::fs::read_dir("cases")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(!names.is_empty());
    for n in &names {
        // every case must at least parse and validate
        let _ = load(n, &[]);
    }
    for n in &names {
        run_case(n);
    }
}
