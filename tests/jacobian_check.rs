//! The finite-difference check tells a correct Jacobian (truncation ~eps^2,
//! round-off ~1/eps, small in between) from a wrong entry (an error
//! independent of the step), on a small nonlinear kernel with an optional
//! deliberate error in one entry; and the CLI's verdict and exit code.

mod common;

use common::Toy;
use velum::elements::kernel::{ElemOut, Kernel};
use velum::solvers::jacobian_check::{check_scan, ErrorBehaviour};

/// r = qdot - f(q), f = (sin(q0) q1, q0^2 - exp(q1)); K optionally wrong in (1, 0).
struct K2 {
    wrong: f64,
}

impl Kernel for K2 {
    fn n_local(&self) -> usize {
        2
    }
    fn name(&self) -> &str {
        "k2"
    }
    fn eval(&self, _e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        let (a, b) = (q[0], q[1]);
        out.r[0] = qd[0] - a.sin() * b;
        out.r[1] = qd[1] - (a * a - b.exp());
        out.k[0] = -a.cos() * b;
        out.k[1] = -a.sin();
        out.k[2] = -2.0 * a * (1.0 + self.wrong);
        out.k[3] = b.exp();
        out.c[0] = 1.0;
        out.c[3] = 1.0;
    }
}

fn sys(wrong: f64) -> Toy<K2> {
    Toy::new(K2 { wrong }, 2)
}

#[test]
fn scan_passes_a_correct_jacobian_and_flags_a_wrong_entry() {
    let eps = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7];
    let q = [0.7, 0.3];
    let qd = [0.1, -0.2];
    let ok = check_scan(&sys(0.0), 0.0, &q, &qd, &eps, 1e-7, 10).unwrap();
    assert!(ok.pass, "{ok:?}");
    let b = &ok.blocks[0];
    assert_ne!(b.jacobian_behaviour, ErrorBehaviour::Plateau);
    // the truncation error falls like eps^2 at the large steps
    assert!(b.jacobian[0] / b.jacobian[1] > 50.0, "{:?}", b.jacobian);
    let bad = check_scan(&sys(1e-3), 0.0, &q, &qd, &eps, 1e-7, 10).unwrap();
    assert!(!bad.pass);
    assert_eq!(bad.blocks[0].jacobian_behaviour, ErrorBehaviour::Plateau, "{:?}", bad.blocks[0].jacobian);
    // the plateau is the size of the error put in (relative to the block's largest entry)
    let wrong_rel = 2.0 * 0.7 * 1e-3 / (0.3f64.exp());
    assert!((bad.blocks[0].jacobian_min / wrong_rel - 1.0).abs() < 0.05, "{} against {wrong_rel}", bad.blocks[0].jacobian_min);
}

#[test]
fn cli_check_jacobian_passes_the_shipped_coarse_fsi_case() {
    let d = std::env::temp_dir().join(format!("velum-cj-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_velum"))
        .args(["check-jacobian", "cases/fsi_solid2d.toml", "--set", "mesh.level=1", "--quiet", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["results"]["verdict"], "pass");
    assert_eq!(s["results"]["settings"]["coupling_q"], 1e-2);
    // a tolerance no difference can meet fails with exit code 1 and the verdict written
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_velum"))
        .args(["check-jacobian", "cases/fsi_solid2d.toml", "--set", "mesh.level=1", "--tol", "1e-14", "--eps", "1e-6", "--quiet", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["results"]["verdict"], "fail");
}
