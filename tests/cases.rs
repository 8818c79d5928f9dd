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
    use velum::commands::invacuo;
    use velum::output::Progress;
    let q = Progress::new(true, 0, "");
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
        other => panic!("case file {other} has no short-mode test in tests/cases.rs"),
    }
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
