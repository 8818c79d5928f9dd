//! The in-vacuo 1-d beam: frequencies against Euler-Bernoulli with the
//! convergence rate, sparse against dense eigen solves, the elastica, the
//! linear limit of the mode-2 load, free oscillation and energy.

use faer::c64;
use velum::analysis::reference::{cantilever_mode, elastica_tip_load, euler_bernoulli_omega};
use velum::assembly::{Assembled, Want};
use velum::case::Case;
use velum::io::Silent;
use velum::models::beam1d::Beam1d;
use velum::models::InVacuoModel;
use velum::solvers::eigen::{dense_eigenvalues, merge_shifts, shift_invert, EigenSettings};
use velum::solvers::linear::SymbolicFactor;
use velum::studies::invacuo::{eigen, run, steady};
use velum::system::System;

fn case(sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::load(std::path::Path::new("cases/invacuo_beam1d.toml"), &s).unwrap()
}

fn quiet() -> Silent {
    Silent
}

#[test]
fn shipped_case_modes_1_to_4_match_euler_bernoulli_to_1e_5() {
    let c = case(&["load.kind=none"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let r = eigen(&mut m, &c).unwrap();
    for n in 1..=4 {
        let p = r.eigenvalues.iter().find(|p| p.mode == Some(n)).unwrap_or_else(|| panic!("mode {n} not found"));
        let w = euler_bernoulli_omega(n, 1.0 / 32.0, 1.0, 1.0);
        let err = (p.im - w).abs() / w;
        assert!(err < 1e-5, "mode {n}: omega {} vs {w}, rel. error {err:.2e}", p.im);
        assert!(p.re.abs() < 1e-9 * w, "mode {n} should be neutral: re = {}", p.re);
        assert!(p.converged && p.residual_rel < 1e-10, "mode {n}: residual {}", p.residual_rel);
    }
    // the first axial mode, omega = pi/2 (stretching stiffness 1, Lambda^2 = 1), is labelled axial
    let ax = r.eigenvalues.iter().find(|p| p.kind == velum::models::ModeKind::Axial && p.im > 0.0).expect("axial mode");
    assert!((ax.im - std::f64::consts::FRAC_PI_2).abs() < 1e-6, "axial {}", ax.im);
}

#[test]
fn frequency_error_converges_at_fourth_order() {
    let mut errs = Vec::new();
    for ne in [8, 16, 32] {
        let c = case(&["load.kind=none", &format!("mesh.elements={ne}")]);
        let mut m = Beam1d::from_case(&c).unwrap();
        let r = eigen(&mut m, &c).unwrap();
        let e: Vec<f64> = (2..=3)
            .map(|n| {
                let p = r.eigenvalues.iter().find(|p| p.mode == Some(n)).unwrap();
                let w = euler_bernoulli_omega(n, 1.0 / 32.0, 1.0, 1.0);
                (p.im - w) / w
            })
            .collect();
        errs.push(e);
    }
    for k in 0..2 {
        for i in 0..2 {
            let order = (errs[i][k] / errs[i + 1][k]).log2();
            assert!(errs[i][k] > 0.0, "Hermite FE frequencies converge from above");
            assert!((3.7..4.3).contains(&order), "mode {}: observed order {order:.2} ({:?})", k + 2, errs);
        }
    }
}

#[test]
fn sparse_shift_invert_matches_dense_qz() {
    // deformed (loaded) base state, so J is not symmetric-looking and has coupling
    let c = case(&["mesh.elements=6", "load.amplitude=0.2"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let st = steady(&mut m, &c, &quiet()).unwrap();
    let q = st.state;
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a).unwrap();
    let dense = dense_eigenvalues(m.pattern(), &a.k, &a.c).unwrap();
    assert_eq!(dense.len(), m.n_dofs(), "M is regular for the beam");
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    let es = EigenSettings { nev: 10, tol: 1e-12, ..Default::default() };
    let res = vec![
        shift_invert(&sym, &a.k, &a.c, c64::new(0.0, 0.0), &es).unwrap(),
        shift_invert(&sym, &a.k, &a.c, c64::new(0.01, 1.5), &es).unwrap(),
    ];
    let pairs = merge_shifts(&res, 1e-8);
    assert!(pairs.len() >= 10);
    for p in &pairs {
        let l = p.lambda();
        let d = dense.iter().map(|z| (z - l).norm()).fold(f64::INFINITY, f64::min);
        assert!(d < 1e-8 * (1.0 + l.norm()), "sparse eigenvalue {l} has no dense partner (distance {d:.2e})");
        assert!(p.converged);
    }
    // and the complex shift finds the dense eigenvalues nearest to it
    let s = c64::new(0.01, 1.5);
    let mut by_dist: Vec<c64> = dense.clone();
    by_dist.sort_by(|x, y| (x - s).norm().total_cmp(&(y - s).norm()));
    for z in by_dist.iter().take(4) {
        assert!(res[1].pairs.iter().any(|p| (p.lambda() - z).norm() < 1e-8 * (1.0 + z.norm())), "missed {z}");
    }
}

#[test]
fn massless_beam_has_no_finite_eigenvalues() {
    // Lambda^2 = 0: M is singular (momentum rows have no rate); every
    // eigenvalue is infinite and none may be reported as finite.
    let c = case(&["mesh.elements=6", "load.kind=none", "beam.lambda_sq=0"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let q = m.initial_state();
    m.set_load_factor(0.0);
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a).unwrap();
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    let r = shift_invert(&sym, &a.k, &a.c, c64::new(0.3, 0.2), &EigenSettings { nev: 6, ..Default::default() }).unwrap();
    assert!(
        r.pairs.is_empty(),
        "reported a finite eigenvalue: {:?}",
        r.pairs.iter().map(|p| (p.re, p.im, p.residual_rel)).collect::<Vec<_>>()
    );
    assert!(dense_eigenvalues(m.pattern(), &a.k, &a.c).unwrap().is_empty());
}

#[test]
fn small_amplitude_mode_load_gives_the_linear_mode_shape() {
    let c = case(&["load.amplitude=1e-5", "load.increments=1"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let r = steady(&mut m, &c, &quiet()).unwrap();
    let shape = m.centreline(&r.state);
    let worst = shape.iter().map(|p| (p[2] / 1e-5 - cantilever_mode(2, p[0], 1.0)).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "max |y/eta0 - phi_2| = {worst:.2e}");
    // nearly linear: one step to O(eta0^2), then round-off (or the round-off floor)
    assert!(r.increments[0].newton_iterations <= 4, "{:?}", r.increments[0]);
}

fn tip_load(alpha: f64, h: f64) -> [f64; 2] {
    let c = case(&[
        "load.kind=tip",
        &format!("load.value={alpha}"),
        "load.direction=[0, -1]",
        "load.increments=10",
        &format!("beam.thickness={h}"),
    ]);
    let mut m = Beam1d::from_case(&c).unwrap();
    steady(&mut m, &c, &quiet()).unwrap().tip
}

#[test]
fn tip_load_reproduces_the_elastica() {
    for alpha in [1.0, 2.0, 5.0, 10.0] {
        let (_, delta, xtip) = elastica_tip_load(alpha);
        let t32 = tip_load(alpha, 1.0 / 32.0);
        let t64 = tip_load(alpha, 1.0 / 64.0);
        let e32 = [(-t32[1] - delta).abs(), (t32[0] - xtip).abs()];
        let e64 = [(-t64[1] - delta).abs(), (t64[0] - xtip).abs()];
        // the only difference to the inextensible elastica is axial stretching, O(alpha h^2/12)
        for k in 0..2 {
            assert!(e32[k] < alpha / (12.0 * 32.0 * 32.0) + 1e-6, "alpha {alpha}: error {:.2e}", e32[k]);
            let ratio = e32[k] / e64[k];
            assert!((3.0..5.0).contains(&ratio), "alpha {alpha}: halving h should quarter the stretching error, ratio {ratio:.2}");
        }
    }
}

#[test]
fn free_oscillation_conserves_energy_and_matches_the_eigenvalue() {
    let c = case(&["mesh.elements=16", "load.amplitude=1e-3", "time.dt=0.2", "time.steps=500"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let r = run(&mut m, &c, &quiet(), 0).unwrap();
    let f = r.fit.clone().expect("fit");
    assert!(f.omega_trustworthy, "{:?}", f.reasons);
    let mut m2 = Beam1d::from_case(&case(&["mesh.elements=16", "load.kind=none"])).unwrap();
    let e = eigen(&mut m2, &case(&["mesh.elements=16", "load.kind=none"])).unwrap();
    let w = e.eigenvalues.iter().find(|p| p.mode == Some(2)).unwrap().im;
    // midpoint phase error: omega_h = (2/dt) atan(omega dt / 2) ~ omega (1 - (omega dt)^2/12)
    let expected = 2.0 / 0.2 * (w * 0.2 / 2.0).atan();
    assert!((f.omega - expected).abs() / w < 2e-4, "omega {} expected {expected} (eigen {w})", f.omega);
    assert!(r.energy_drift < 1e-6, "energy drift {:.2e}", r.energy_drift);
    assert!(f.growth_rate.abs() < 1e-5, "non-dissipative scheme must not damp: {}", f.growth_rate);
    // at a coarse step (omega dt = 0.2) BDF2 damps the oscillation, midpoint does not:
    // BDF2 per-step amplification ~ 1 - (omega dt)^4/4, i.e. sigma ~ -(omega dt)^4/(4 dt)
    for (scheme, expect_damped) in [("bdf2", true), ("midpoint", false)] {
        let c2 = case(&["mesh.elements=16", "load.amplitude=1e-3", "time.dt=1.0", "time.steps=200", &format!("time.scheme={scheme}")]);
        let mut m3 = Beam1d::from_case(&c2).unwrap();
        let g = run(&mut m3, &c2, &quiet(), 0).unwrap().fit.unwrap().growth_rate;
        let sig = -(w * 1.0f64).powi(4) / 4.0;
        if expect_damped {
            assert!(g < 0.5 * sig && g > 2.0 * sig, "BDF2 growth {g:.3e}, expected about {sig:.3e}");
        } else {
            assert!(g.abs() < 1e-6, "midpoint growth {g:.3e}");
        }
    }
}

#[test]
fn assembled_jacobian_and_mass_match_finite_differences() {
    let c = case(&["mesh.elements=5", "load.amplitude=0.3"]);
    let (r, _, _) = velum::studies::check::check_case(&c, 1e-6, 0.05).unwrap();
    assert!(r.worst_jacobian < 1e-6, "{:?}", r.blocks);
    assert!(r.worst_mass < 1e-6, "{:?}", r.blocks);
    // and the tip load case
    let c = case(&["mesh.elements=5", "load.kind=tip", "load.value=3"]);
    let (r, _, _) = velum::studies::check::check_case(&c, 1e-6, 0.05).unwrap();
    assert!(r.worst_jacobian < 1e-6);
}

#[test]
fn newton_converges_quadratically() {
    let c = case(&["load.amplitude=0.2", "load.increments=1"]);
    let mut m = Beam1d::from_case(&c).unwrap();
    let r = steady(&mut m, &c, &quiet()).unwrap();
    assert!(r.increments[0].newton_iterations <= 12);
    // newton.tol = 1e-10 is relative to the initial residual (the load increment, O(0.1) here)
    assert!(r.increments[0].final_residual < 1e-10, "{:?}", r.increments[0]);
}
