//! The multilevel start of the accuracy-targeted onset: a finer level's base
//! state from the coarser level's state interpolated onto it (nested corner
//! meshes, Q9/Q4 prolongation). The interpolated state reproduces the coarse
//! one at the nodes the levels share, Newton converges from it in a few
//! iterations, and the state it reaches is the one continuation from Re = 1
//! reaches.

use velum::case::Case;
use velum::io::Silent;
use velum::models::fsi::Fsi;
use velum::solvers::newton::NewtonSettings;
use velum::studies::fsi::base::{prolongated_state, prolongated_vector, steady_base_from};
use velum::studies::fsi::steady_base;
use velum::studies::settings::OfCase;
use velum::system::System;

fn plate(level: u32, re: f64) -> (Case, Fsi) {
    let sets = vec![format!("mesh.level={level}"), format!("flow.re={re}")];
    let c = Case::load(std::path::Path::new("cases/fsi_solid2d.toml"), &sets).unwrap();
    let m = Fsi::from_case(&c).unwrap();
    (c, m)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn interpolated_state_starts_newton_at_the_continued_solution() {
    let re = 8.0;
    let (c0, mut m0) = plate(0, re);
    let ns = NewtonSettings::of(&c0);
    let (q0, _) = steady_base(&mut m0, re, &ns, &Silent).unwrap();
    let (_, mut m1) = plate(1, re);
    // the interpolated state keeps the coarse tip (a node of both levels) exactly
    let qp = prolongated_state(&m0, &q0, &m1).expect("the plate's levels are nested");
    assert_eq!(qp.len(), m1.n_dofs());
    let (t0, tp) = (m0.tip(&q0), m1.tip(&qp));
    assert!((t0[0] - tp[0]).abs() < 1e-12 && (t0[1] - tp[1]).abs() < 1e-12, "tip {t0:?} against {tp:?}");
    // a perturbation is interpolated the same way (real and imaginary parts)
    let xc: Vec<faer::c64> = q0.iter().map(|&v| faer::c64::new(v, -2.0 * v)).collect();
    let xf = prolongated_vector(&m0, &xc, &m1).unwrap();
    assert_eq!(xf.len(), m1.n_dofs());
    assert!(xf.iter().any(|z| z.norm() > 0.0));
    // Newton from it reaches the state continuation from Re = 1 reaches
    let (qn, rep) = steady_base_from(&mut m1, &m0, &q0, re, &ns, &Silent).unwrap();
    assert_eq!(rep.steps.len(), 1, "one Newton solve, no continuation: {:?}", rep.steps);
    assert!(rep.newton_iterations <= 8, "{} Newton iterations from the interpolated state", rep.newton_iterations);
    let (_, mut m1c) = plate(1, re);
    let (qc, repc) = steady_base(&mut m1c, re, &ns, &Silent).unwrap();
    assert!(repc.newton_iterations > rep.newton_iterations);
    let scale = qc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let d = max_abs_diff(&qn, &qc);
    assert!(d < 1e-8 * scale, "interpolated start and continuation differ by {d:.2e} (scale {scale:.2e})");
}

#[test]
fn a_beam_has_no_interpolated_start() {
    let sets = vec!["mesh.level=0".to_string()];
    let c = Case::load(std::path::Path::new("cases/fsi_beam1d.toml"), &sets).unwrap();
    let m0 = Fsi::from_case(&c).unwrap();
    let c1 = Case::load(std::path::Path::new("cases/fsi_beam1d.toml"), &["mesh.level=1".to_string()]).unwrap();
    let m1 = Fsi::from_case(&c1).unwrap();
    assert!(prolongated_state(&m0, &m0.initial_state(), &m1).is_none());
}
