//! The Turek-Hron (2006) benchmark scene: mesh and node update, the coupled
//! Jacobian by finite differences, steady CSM1 / CFD1 / FSI1 against the
//! published values, the case files, the CLI verbs on the scene at level 1
//! (steady, eigen, track, run, check-jacobian: exit codes, summary.json,
//! field-named errors), and (ignored, heavier) the mesh convergence table, the
//! outflow-condition study, mesh pictures, the level-2 eigenvalues and onsets
//! and the FSI2 limit cycle.
//!
//!   cargo test --release --test turek_hron
//!   cargo test --release --test turek_hron convergence_table -- --ignored --nocapture   (levels 1-4, a few minutes)
//!   cargo test --release --test turek_hron level_2_ -- --ignored --nocapture            (eigen + track of FSI2 and FSI3, ~10 min)
//!   cargo test --release --test turek_hron fsi2_limit_cycle -- --ignored --nocapture    (level 1, 8 s of flow, under a minute)

mod common;

use common::cli::velum_cli;
use std::path::Path;
use velum::case::{Case, Outflow, TurekHronTest};
use velum::mesh::channel::CantileverShape;
use velum::mesh::node_update::MovingMesh;
use velum::mesh::turek_hron::{ThBoundary, TurekHronGeometry, TurekHronMesh, TurekHronMeshOpts};
use velum::models::turek_hron::*;
use velum::solvers::jacobian_check::{check, wiggle};
use velum::studies::turek_hron::{newton_settings, solve_cfd, solve_csm, solve_fsi, steady_from_case};
use velum::system::System;

fn bench(t: TurekHronTest) -> TurekHronParams {
    TurekHronParams::benchmark(t).unwrap()
}

/// value / published - 1 (positive: too large in magnitude).
fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}

/// Control positions of an inextensible cantilever-like deflection of the
/// flag: centreline w(xi) = a xi^2 + b xi^3 from the root corners, tip
/// deflection d and the tip slope of a tip-loaded cantilever, 3 d / (2 l);
/// sections stay normal to the centreline (so the tip moves upstream).
fn deflected_controls(m: &TurekHronMesh, d: f64) -> Vec<[f64; 2]> {
    let g = m.geom;
    let x0 = g.x_attach();
    let l = g.x_tip() - x0;
    let sh = CantileverShape::new(x0, g.centre[1], l, d, (1.5 * d / l).atan()).unwrap();
    m.controls_for_displacement(|x| {
        let (r, dr) = sh.eval(x[0] - x0);
        let nd = (dr[0] * dr[0] + dr[1] * dr[1]).sqrt();
        let eta = x[1] - g.centre[1];
        [r[0] - eta * dr[1] / nd - x[0], r[1] + eta * dr[0] / nd - x[1]]
    })
}

#[test]
fn geometry_groups_and_published_parameters() {
    let g = TurekHronGeometry::benchmark();
    assert!((g.x_attach() - (2.0 + 0.24f64.sqrt())).abs() < 1e-15 && (g.x_attach() - 2.4899).abs() < 1e-4);
    assert_eq!(g.point_a(), [6.0, 2.0]);
    assert_eq!(g.x_tip(), 6.0);
    // FSI1: E_s = 1.4e6 Pa, Re = 20, Q = mu U /(E D), Lambda^2 = rho_s U^2 / E = (rho_s/rho_f) Re St^2 Q
    let p = bench(TurekHronTest::Fsi1);
    let gr = p.groups();
    assert!((p.young() - 1.4e6).abs() < 1e-6);
    assert!((gr.re - 20.0).abs() < 1e-12);
    assert!((gr.q - 0.2 / 1.4e5).abs() < 1e-18);
    assert!((gr.lambda_sq - 1000.0 * 0.04 / 1.4e6).abs() < 1e-18);
    assert!((gr.lambda_sq - gr.density_ratio * gr.re * gr.st * gr.st * gr.q).abs() < 1e-18);
    assert!((gr.force_scale - 0.2).abs() < 1e-15 && (gr.time_scale - 0.5).abs() < 1e-15);
    // CSM1 gravity: rho_s g D / E_s
    let c = bench(TurekHronTest::Csm1).groups();
    assert!((c.gravity_body_force - 1000.0 * 2.0 * 0.1 / 1.4e6).abs() < 1e-18);
    // CFD2, FSI2, FSI3
    assert!((bench(TurekHronTest::Cfd2).groups().re - 100.0).abs() < 1e-10);
    let f2 = bench(TurekHronTest::Fsi2).groups();
    assert!((f2.re - 100.0).abs() < 1e-10 && (f2.density_ratio - 10.0).abs() < 1e-14);
    let f3 = bench(TurekHronTest::Fsi3);
    assert!((f3.groups().re - 200.0).abs() < 1e-10 && (f3.young() - 5.6e6).abs() < 1e-6);
    assert!(published_steady(TurekHronTest::Fsi1).unwrap().uy == Some(8.2090e-4));
}

#[test]
fn mesh_area_converges_at_fourth_order_and_curved_nodes_lie_on_the_circle() {
    let g = TurekHronGeometry::benchmark();
    let exact = g.fluid_area();
    let mut prev: Option<f64> = None;
    println!("level  elements  nodes    fluid area error  ratio   flag area error");
    for level in 1..=4 {
        let m = TurekHronMesh::benchmark(level).unwrap();
        let err = m.fluid_area(&m.fluid.nodes) - exact;
        let ferr = m.flag_area() - g.flag_area();
        let ratio = prev.map(|p| p / err).unwrap_or(f64::NAN);
        println!("{level:>5}  {:>8}  {:>6}   {err:+.3e}        {ratio:5.1}   {ferr:+.3e}", m.fluid.n_elems(), m.fluid.n_nodes());
        // isoparametric quadratic arcs: O(h^4) (each halving gains a factor ~16)
        if let Some(p) = prev {
            assert!(p / err > 12.0, "level {level}: area error ratio {}", p / err);
        }
        prev = Some(err);
        // every node of the cylinder's fluid edges and of the flag's clamped face is on the circle
        let on = |p: [f64; 2]| ((p[0] - g.centre[0]).hypot(p[1] - g.centre[1]) - g.radius).abs();
        let worst = m.boundary(ThBoundary::Cylinder).iter().map(|&n| on(m.fluid.nodes[n])).fold(0.0, f64::max);
        let worst_s = m.flag.clamped_face().iter().map(|&n| on(m.flag.coords(n))).fold(0.0, f64::max);
        assert!(worst < 1e-14 && worst_s < 1e-14, "level {level}: off the circle by {worst:.1e} / {worst_s:.1e}");
        // the fluid's flag faces are the solid's face nodes, bit for bit
        for c in m.control_points() {
            assert_eq!(m.fluid.nodes[c.fluid_node], m.flag.coords(c.solid_node));
        }
        // and the flag's area converges like the fluid's
        assert!(ferr.abs() < 5e-6 / 4f64.powi(level as i32 - 1));
        if level == 4 {
            assert!((err / exact).abs() < 1e-10, "relative area error {:.2e}", err / exact);
        }
    }
}

#[test]
fn node_update_is_exact_at_the_reference_and_fixes_the_rigid_boundaries() {
    let m = TurekHronMesh::benchmark(2).unwrap();
    let x = m.positions(&m.reference_controls());
    let d = x.iter().zip(&m.fluid.nodes).map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs())).fold(0.0, f64::max);
    assert!(d < 1e-13, "update at the reference controls moves a node by {d:.1e}");
    for b in [ThBoundary::Inlet, ThBoundary::WallBottom, ThBoundary::WallTop, ThBoundary::Outlet, ThBoundary::Cylinder] {
        for &n in m.boundary(b) {
            let (w, _) = m.update_weights(n);
            let root = m.node_control(n).map(|c| m.control_points()[c].at_root).unwrap_or(false);
            assert!(w.is_empty() || root, "{b:?} node {n} moves with the flag");
        }
    }
    // flag nodes follow their control exactly
    for (k, c) in m.control_points().iter().enumerate() {
        assert_eq!(m.update_weights(c.fluid_node).0, &[(k, 1.0)]);
    }
    let moving: Vec<&str> = m.blocks.iter().filter(|b| b.moving).map(|b| b.name).collect();
    assert_eq!(moving, vec!["NE", "SE", "FB", "FA", "WB", "WT", "WA"]);
}

#[test]
fn no_inverted_elements_at_large_flag_deflection() {
    for level in [1, 3] {
        let m = TurekHronMesh::benchmark(level).unwrap();
        let st0 = m.fluid.min_jacobian(&m.fluid.nodes);
        assert!(st0.min_det > 0.0);
        // FSI2 amplitude: uy(A) about +-0.09 m = 0.9 D; and beyond
        for d in [0.9, -0.9, 1.2, -1.2] {
            let p = deflected_controls(&m, d);
            let a = p[m.control_points().iter().position(|c| c.solid_node == m.point_a_node()).unwrap()];
            let st = m.jacobian_at(&p);
            println!(
                "level {level}: tip deflection {d:+.1} D, A at ({:.4}, {:.4}): min det J {:.3e}, min det J / det J_ref {:.3}",
                a[0], a[1], st.min_det, st.min_ratio
            );
            assert!(a[0] < 5.9, "the tip must move upstream");
            assert!(st.min_det > 0.0, "level {level}, d {d}: inverted element {}", st.element);
            if d.abs() <= 0.9 {
                assert!(st.min_ratio > 0.4, "level {level}, d {d}: element squeezed to {}", st.min_ratio);
            }
        }
    }
}

#[test]
fn fsi_jacobian_and_mass_match_finite_differences() {
    // a soft flag (mu_s = 100 Pa) raises Q to 7e-3 so that the coupling blocks
    // are far above finite-difference round-off; gravity on, mesh deformed
    let mut p = bench(TurekHronTest::Fsi1);
    p.mu_s = 100.0;
    p.gravity = 2.0;
    let mesh = TurekHronMesh::build(&TurekHronGeometry::benchmark(), 1, &TurekHronMeshOpts::tiny()).unwrap();
    let m = TurekHronFsi::new(p, mesh).unwrap();
    assert!(m.n_dofs() < 1000);
    let q0 = m.initial_guess();
    let q: Vec<f64> = q0.iter().enumerate().map(|(i, v)| v + 0.01 * wiggle(i, 3)).collect();
    let qd: Vec<f64> = (0..q.len()).map(|i| 0.01 * wiggle(i, 4)).collect();
    let r = check(&m, 0.0, &q, &qd, 1e-6, 100_000).unwrap();
    assert_eq!(r.columns_checked, r.n);
    for b in &r.blocks {
        if b.jacobian_scale > 0.0 || b.mass_scale > 0.0 {
            println!(
                "{:>20} x {:<20} K {:.2e} (scale {:.2e})  C {:.2e} (scale {:.2e})",
                b.rows, b.cols, b.jacobian_error, b.jacobian_scale, b.mass_error, b.mass_scale
            );
        }
        assert!(
            b.jacobian_error < 1e-6 && b.mass_error < 1e-6,
            "block {} x {}: K {:.2e} C {:.2e}",
            b.rows,
            b.cols,
            b.jacobian_error,
            b.mass_error
        );
    }
    let has = |rows: &str, cols: &str, mass: bool| {
        r.blocks.iter().any(|b| b.rows == rows && b.cols == cols && if mass { b.mass_scale > 0.0 } else { b.jacobian_scale > 0.0 })
    };
    assert!(has("structure velocity", "fluid pressure", false), "traction block missing");
    assert!(has("structure velocity", "fluid velocity", false), "viscous traction block missing");
    assert!(has("fluid velocity", "structure position", false), "shape-derivative block missing");
    assert!(has("fluid pressure", "structure position", false), "continuity shape-derivative block missing");
    assert!(has("fluid velocity", "structure position", true), "ALE mass block missing");
    assert!(has("structure velocity", "fluid velocity", true), "added-mass block missing");
    // and during the inflow ramp (time-dependent offsets)
    let mut p2 = p;
    p2.ramp_time = 2.0;
    let mut m2 =
        TurekHronFsi::new(p2, TurekHronMesh::build(&TurekHronGeometry::benchmark(), 1, &TurekHronMeshOpts::tiny()).unwrap()).unwrap();
    m2.set_inflow_ramp(true);
    assert!(m2.offsets_at(1.7 / m2.groups.time_scale).value != m2.offsets.value, "the ramp must act");
    let r2 = check(&m2, 1.7 / m2.groups.time_scale, &q, &qd, 1e-6, 100_000).unwrap();
    assert!(r2.worst_jacobian < 1e-6 && r2.worst_mass < 1e-6, "ramped: K {:.2e} C {:.2e}", r2.worst_jacobian, r2.worst_mass);
}

#[test]
fn steady_csm1_cfd1_fsi1_at_level_2() {
    let ns = newton_settings();
    let mut csm = TurekHronCsm::new(bench(TurekHronTest::Csm1), TurekHronGeometry::benchmark(), 2, &TurekHronMeshOpts::default()).unwrap();
    let (q, out) = solve_csm(&mut csm, 4, &ns).unwrap();
    let a = csm.displacement_a(&q);
    println!("CSM1 L2: ux {:.5e} uy {:.5e} (residual {:.1e})", a[0], a[1], out.residual);
    assert!(rel(a[0], -7.187e-3).abs() < 1e-2 && rel(a[1], -6.610e-2).abs() < 5e-3);
    let mut cfd = TurekHronCfd::new(bench(TurekHronTest::Cfd1), TurekHronMesh::benchmark(2).unwrap()).unwrap();
    let (q, _) = solve_cfd(&mut cfd, &ns).unwrap();
    let f = cfd.steady_forces(&q);
    println!("CFD1 L2: drag {:.5} lift {:.5}", f[0], f[1]);
    assert!(rel(f[0], 14.29).abs() < 2e-3 && rel(f[1], 1.119).abs() < 2e-3);
    let mut fsi = TurekHronFsi::new(bench(TurekHronTest::Fsi1), TurekHronMesh::benchmark(2).unwrap()).unwrap();
    let (q, out) = solve_fsi(&mut fsi, &ns).unwrap();
    let (a, ff) = (fsi.displacement_a(&q), fsi.steady_forces(&q));
    let (rs, rf) = fsi.residual_split(&q).unwrap();
    println!(
        "FSI1 L2: ux {:.5e} uy {:.5e} drag {:.5} lift {:.5} (residual structure {rs:.1e}, fluid {rf:.1e}, {} Newton iterations)",
        a[0], a[1], ff[0], ff[1], out.first_newton_iterations
    );
    assert!(rel(a[0], 2.27e-5).abs() < 1e-2 && rel(a[1], 8.209e-4).abs() < 1e-2);
    assert!(rel(ff[0], 14.295).abs() < 2e-3 && rel(ff[1], 0.7638).abs() < 5e-3);
    // the flexible flag bends up, which lowers the lift against the rigid one (1.118 -> 0.766)
    assert!(a[1] > 0.0 && ff[1] < 0.8 * f[1]);
    // Q = 0: the structure feels no fluid, the fluid sees the rigid flag: CFD1 exactly
    fsi.set_traction(false);
    let (q0, _) = solve_fsi(&mut fsi, &ns).unwrap();
    let (a0, f0) = (fsi.displacement_a(&q0), fsi.steady_forces(&q0));
    assert!(a0[0].abs() < 1e-14 && a0[1].abs() < 1e-14, "{a0:?}");
    assert!((f0[0] - f[0]).abs() < 1e-9 * f[0] && (f0[1] - f[1]).abs() < 1e-9 * f[0], "{f0:?} vs {f:?}");
}

#[test]
fn fsi1_base_state_is_linearly_stable() {
    use faer::c64;
    use velum::assembly::{Assembled, Want};
    use velum::solvers::eigen::{shift_invert, EigenSettings};
    use velum::solvers::linear::SymbolicFactor;
    let mut m = TurekHronFsi::new(bench(TurekHronTest::Fsi1), TurekHronMesh::benchmark(1).unwrap()).unwrap();
    let (q, _) = solve_fsi(&mut m, &newton_settings()).unwrap();
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a).unwrap();
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    // J x = lambda M x, J = -K, M = C, lambda in U/D; shift at 0
    let res = shift_invert(&sym, &a.k, &a.c, c64::new(0.0, 0.0), &EigenSettings { nev: 6, tol: 1e-10, ..Default::default() }).unwrap();
    let conv: Vec<_> = res.pairs.iter().filter(|p| p.converged).collect();
    assert!(conv.len() >= 4, "{} converged pairs", conv.len());
    for p in &conv {
        println!("lambda = {:+.6e} {:+.6e} i  (U/D), residual {:.1e}", p.re, p.im, p.residual_rel);
        assert!(p.re < 0.0, "FSI1 must be stable: {} {:+}i", p.re, p.im);
    }
}

fn load(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn case_error(name: &str, sets: &[&str]) -> String {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    match Case::load(&Path::new("cases").join(name), &s) {
        Ok(_) => panic!("{name} {sets:?} should fail"),
        Err(velum::VelumError::Case { field, .. }) => field,
        Err(e) => panic!("{name} {sets:?}: not a case error: {e}"),
    }
}

#[test]
fn case_files_carry_the_published_parameters_and_name_bad_fields() {
    for (file, t) in [
        ("turek_hron_csm1.toml", TurekHronTest::Csm1),
        ("turek_hron_cfd1.toml", TurekHronTest::Cfd1),
        ("turek_hron_cfd2.toml", TurekHronTest::Cfd2),
        ("turek_hron_fsi1.toml", TurekHronTest::Fsi1),
        ("turek_hron_fsi2.toml", TurekHronTest::Fsi2),
        ("turek_hron_fsi3.toml", TurekHronTest::Fsi3),
    ] {
        let c = load(file, &[]);
        let s = TurekHronSetup::from_case(&c).unwrap();
        assert_eq!(s.benchmark, t, "{file}");
        let p = bench(t);
        // the fields a model uses are the published ones
        match s.model {
            velum::case::TurekHronModel::Csm => {
                assert!(s.params.rho_s == p.rho_s && s.params.mu_s == p.mu_s && s.params.nu_s == p.nu_s && s.params.gravity == p.gravity)
            }
            velum::case::TurekHronModel::Cfd => {
                assert!(s.params.rho_f == p.rho_f && s.params.nu_f == p.nu_f && s.params.u_mean == p.u_mean)
            }
            velum::case::TurekHronModel::Fsi => assert_eq!(s.params, p, "{file}"),
        }
        assert_eq!(s.params.outflow, Outflow::Parallel);
        // every case builds its model at level 1
        let sc = TurekHronScene::from_case(&load(file, &["mesh.level=1"])).unwrap();
        assert_eq!(sc.model(), s.model);
        assert!(sc.system().n_dofs() > 100);
    }
    assert_eq!(case_error("turek_hron_fsi1.toml", &["turek_hron.nu_s=0.5"]), "turek_hron.nu_s");
    assert_eq!(case_error("turek_hron_fsi1.toml", &["turek_hron.mu_s=-1"]), "turek_hron.mu_s");
    assert_eq!(case_error("turek_hron_fsi1.toml", &["turek_hron.u_mean=0"]), "turek_hron.u_mean");
    assert_eq!(case_error("turek_hron_fsi1.toml", &["turek_hron.benchmark=\"cfd1\""]), "turek_hron.benchmark");
    assert_eq!(case_error("turek_hron_cfd1.toml", &["turek_hron.outflow=\"open\""]), "turek_hron.outflow");
    assert_eq!(case_error("turek_hron_cfd1.toml", &["mesh.nx=4"]), "mesh.nx");
    assert_eq!(case_error("turek_hron_cfd1.toml", &["mesh.level=9"]), "mesh.level");
    assert!(case_error("turek_hron_cfd1.toml", &["turek_hron.rho=1"]).starts_with("turek_hron"));
    // a case of kind turek_hron without its section
    let e = Case::from_toml_str("[problem]\nkind = \"turek_hron\"\n", "inline", &[]).unwrap_err();
    assert!(matches!(e, velum::VelumError::Case { ref field, .. } if field == "turek_hron"), "{e}");
}

#[test]
fn steady_from_case_reports_values_and_errors() {
    let (_, _, st) = steady_from_case(&load("turek_hron_fsi1.toml", &["mesh.level=1"])).unwrap();
    println!("{}", serde_json::to_string_pretty(&st.values).unwrap());
    let (ex, ey) = (st.relative_error.ux.unwrap(), st.relative_error.uy.unwrap());
    assert!(ex.abs() < 0.05 && ey.abs() < 0.05 && st.relative_error.drag.unwrap().abs() < 0.01);
    assert_eq!(st.level, 1);
    let (_, _, st) = steady_from_case(&load("turek_hron_csm1.toml", &["mesh.level=2"])).unwrap();
    assert!(st.relative_error.uy.unwrap().abs() < 5e-3 && st.values.drag.is_none());
    assert_eq!(st.solve.continuation.steps.len(), 4);
}

// ---------------------------------------------------------------- heavier studies (ignored)

/// Mesh convergence of CSM1, CFD1, CFD2 and FSI1 at levels 1 .. VELUM_TH_LEVELS (default 4).
#[test]
#[ignore]
fn convergence_table() {
    let top: u32 = std::env::var("VELUM_TH_LEVELS").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let ns = newton_settings();
    let pct = |v: f64, p: Option<f64>| p.map(|p| format!("{:+.3} %", 100.0 * rel(v, p))).unwrap_or_default();
    let mut rows = Vec::new();
    for level in 1..=top {
        let t0 = std::time::Instant::now();
        let mut m =
            TurekHronCsm::new(bench(TurekHronTest::Csm1), TurekHronGeometry::benchmark(), level, &TurekHronMeshOpts::default()).unwrap();
        let (q, _) = solve_csm(&mut m, 4, &ns).unwrap();
        let a = m.displacement_a(&q);
        let p = published_steady(TurekHronTest::Csm1).unwrap();
        rows.push(format!(
            "| CSM1 | {level} | {} | {:.5e} ({}) | {:.5e} ({}) | | | {:.2} |",
            m.n_dofs(),
            a[0],
            pct(a[0], p.ux),
            a[1],
            pct(a[1], p.uy),
            t0.elapsed().as_secs_f64()
        ));
        println!("{}", rows.last().unwrap());
    }
    for t in [TurekHronTest::Cfd1, TurekHronTest::Cfd2] {
        for level in 1..=top {
            let t0 = std::time::Instant::now();
            let mut m = TurekHronCfd::new(bench(t), TurekHronMesh::benchmark(level).unwrap()).unwrap();
            let (q, _) = solve_cfd(&mut m, &ns).unwrap();
            let f = m.steady_forces(&q);
            let p = published_steady(t).unwrap();
            rows.push(format!(
                "| {t:?} | {level} | {} | | | {:.5} ({}) | {:.5} ({}) | {:.2} |",
                m.n_dofs(),
                f[0],
                pct(f[0], p.drag),
                f[1],
                pct(f[1], p.lift),
                t0.elapsed().as_secs_f64()
            ));
            println!("{}", rows.last().unwrap());
        }
    }
    for level in 1..=top {
        let t0 = std::time::Instant::now();
        let mut m = TurekHronFsi::new(bench(TurekHronTest::Fsi1), TurekHronMesh::benchmark(level).unwrap()).unwrap();
        let (q, _) = solve_fsi(&mut m, &ns).unwrap();
        let (a, f) = (m.displacement_a(&q), m.steady_forces(&q));
        let p = published_steady(TurekHronTest::Fsi1).unwrap();
        rows.push(format!(
            "| FSI1 | {level} | {} | {:.5e} ({}) | {:.5e} ({}) | {:.5} ({}) | {:.5} ({}) | {:.2} |",
            m.n_dofs(),
            a[0],
            pct(a[0], p.ux),
            a[1],
            pct(a[1], p.uy),
            f[0],
            pct(f[0], p.drag),
            f[1],
            pct(f[1], p.lift),
            t0.elapsed().as_secs_f64()
        ));
        println!("{}", rows.last().unwrap());
    }
    println!(
        "\n| test | level | unknowns | ux(A) [m] | uy(A) [m] | drag [N/m] | lift [N/m] | wall [s] |\n|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        println!("{r}");
    }
}

/// Parallel outflow (v = 0) against traction-free outflow on CFD1 and CFD2.
#[test]
#[ignore]
fn outflow_condition_effect() {
    for level in [1, 2, 3] {
        for t in [TurekHronTest::Cfd1, TurekHronTest::Cfd2] {
            let mut f = [[0.0; 2]; 2];
            for (i, of) in [Outflow::Parallel, Outflow::TractionFree].into_iter().enumerate() {
                let mut p = bench(t);
                p.outflow = of;
                let mut m = TurekHronCfd::new(p, TurekHronMesh::benchmark(level).unwrap()).unwrap();
                let (q, _) = solve_cfd(&mut m, &newton_settings()).unwrap();
                f[i] = m.steady_forces(&q);
            }
            println!(
                "{t:?} level {level}: drag {:.6} / {:.6} (rel diff {:.1e}), lift {:.6} / {:.6} (rel diff {:.1e})",
                f[0][0],
                f[1][0],
                rel(f[1][0], f[0][0]),
                f[0][1],
                f[1][1],
                rel(f[1][1], f[0][1])
            );
        }
    }
}

/// Draw the mesh edges (each element side sampled as its quadratic) into a PNG (window [x0, x1] x [y0, y1]).
fn draw(path: &str, nodes: &[[f64; 2]], elems: &[[usize; 9]], extra: &[[usize; 9]], extra_nodes: &[[f64; 2]], win: [f64; 4], px: u32) {
    use plotters::prelude::*;
    let (w, h) = (px, (px as f64 * (win[3] - win[2]) / (win[1] - win[0])) as u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let map =
        |p: [f64; 2]| (((p[0] - win[0]) / (win[1] - win[0]) * w as f64) as i32, ((win[3] - p[1]) / (win[3] - win[2]) * h as f64) as i32);
    for (els, nd, col) in [(elems, nodes, BLUE), (extra, extra_nodes, RED)] {
        for el in els {
            for side in [[0, 1, 2], [2, 5, 8], [8, 7, 6], [6, 3, 0]] {
                let (a, b, c) = (nd[el[side[0]]], nd[el[side[1]]], nd[el[side[2]]]);
                let pts: Vec<(i32, i32)> = (0..=8)
                    .map(|k| {
                        let s = k as f64 / 8.0 * 2.0 - 1.0;
                        let (n0, n1, n2) = (0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0));
                        map([n0 * a[0] + n1 * b[0] + n2 * c[0], n0 * a[1] + n1 * b[1] + n2 * c[1]])
                    })
                    .collect();
                root.draw(&PathElement::new(pts, col.stroke_width(1))).unwrap();
            }
        }
    }
    root.present().unwrap();
}

/// Mesh pictures (level 2) at the reference and at a 0.9 D tip deflection into VELUM_TH_FIG_DIR (default /tmp).
#[test]
#[ignore]
fn draw_meshes() {
    let dir = std::env::var("VELUM_TH_FIG_DIR").unwrap_or_else(|_| "/tmp".into());
    let m = TurekHronMesh::benchmark(2).unwrap();
    let f = |n: &str| format!("{dir}/{n}");
    draw(&f("turek_hron_mesh_full.png"), &m.fluid.nodes, &m.fluid.elems, &m.flag.elements, &m.flag.nodes, [0.0, 25.0, 0.0, 4.1], 2400);
    draw(&f("turek_hron_mesh_cylinder.png"), &m.fluid.nodes, &m.fluid.elems, &m.flag.elements, &m.flag.nodes, [0.0, 7.0, 0.0, 4.1], 1600);
    let p = deflected_controls(&m, 0.9);
    let x = m.positions(&p);
    let mut flag = m.flag.nodes.clone();
    let (nc, nr) = m.flag.grid();
    // the flag's interior nodes drawn by the same cantilever map as its faces
    let g = m.geom;
    let x0 = g.x_attach();
    let sh = CantileverShape::new(x0, g.centre[1], g.x_tip() - x0, 0.9, (1.5 * 0.9 / (g.x_tip() - x0)).atan()).unwrap();
    for c in 0..nc {
        for r in 0..nr {
            let n = m.flag.node(c, r);
            let xr = m.flag.nodes[n];
            let (rr, dr) = sh.eval(xr[0] - x0);
            let nd = (dr[0] * dr[0] + dr[1] * dr[1]).sqrt();
            let eta = xr[1] - g.centre[1];
            flag[n] = [rr[0] - eta * dr[1] / nd, rr[1] + eta * dr[0] / nd];
        }
    }
    draw(&f("turek_hron_mesh_deflected.png"), &x, &m.fluid.elems, &m.flag.elements, &flag, [0.0, 12.0, 0.0, 4.1], 2000);
}

/// FSI1 at one level with grading ratios from the environment
/// (VELUM_TH_LEVEL, VELUM_TH_GRADING = "radial,flag,rows,wake,thickness").
#[test]
#[ignore]
fn grading_study() {
    let level: u32 = std::env::var("VELUM_TH_LEVEL").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let g: Vec<f64> =
        std::env::var("VELUM_TH_GRADING").unwrap_or_else(|_| "4,4,4,6,2".into()).split(',').map(|x| x.parse().unwrap()).collect();
    let o = TurekHronMeshOpts {
        grading_radial: g[0],
        grading_flag: g[1],
        grading_rows: g[2],
        grading_wake: g[3],
        grading_thickness: g[4],
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let mut m =
        TurekHronFsi::new(bench(TurekHronTest::Fsi1), TurekHronMesh::build(&TurekHronGeometry::benchmark(), level, &o).unwrap()).unwrap();
    let (q, _) = solve_fsi(&mut m, &newton_settings()).unwrap();
    let (a, f) = (m.displacement_a(&q), m.steady_forces(&q));
    let p = published_steady(TurekHronTest::Fsi1).unwrap();
    println!(
        "FSI1 L{level} grading {g:?}: n {} ux {:.5e} ({:+.3}%) uy {:.5e} ({:+.3}%) drag {:.5} ({:+.3}%) lift {:.5} ({:+.3}%) {:.1} s",
        m.n_dofs(),
        a[0],
        100.0 * rel(a[0], p.ux.unwrap()),
        a[1],
        100.0 * rel(a[1], p.uy.unwrap()),
        f[0],
        100.0 * rel(f[0], p.drag.unwrap()),
        f[1],
        100.0 * rel(f[1], p.lift.unwrap()),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn fsi2_transient_start_runs_with_the_inflow_ramp() {
    use velum::case::TimeScheme;
    use velum::solvers::time::Stepper;
    let mut m = TurekHronFsi::new(bench(TurekHronTest::Fsi2), TurekHronMesh::benchmark(1).unwrap()).unwrap();
    m.set_inflow_ramp(true);
    let dt = 0.01 / m.groups.time_scale; // 0.01 s
    let mut q = m.initial_state();
    let mut st = Stepper::new(&m, TimeScheme::Midpoint, 0.5, dt, 0.0, newton_settings()).unwrap();
    for _ in 0..5 {
        st.step(&m, &mut q).unwrap();
    }
    let qd = st.rate(&q);
    let (a, f) = (m.displacement_a(&q), m.forces(st.t, &q, &qd));
    println!("FSI2 level 1 after 0.05 s of the ramp: u_A = {a:?} m, forces {f:?} N/m");
    // the inflow is ramped from rest: at 0.05 s it is (1 - cos(pi 0.05/2))/2 = 1.5e-3 of the full value
    assert!(f[0] > 0.0 && f[0] < 0.05 * 136.7 && a[0].is_finite() && a[1].is_finite());
}

/// Eigenvalues of the FSI2 and FSI3 steady base states near the published
/// oscillation frequencies (phase-2 preview; shifts i 2 pi f D / U).
#[test]
#[ignore]
fn fsi2_fsi3_base_state_eigenvalues() {
    use faer::c64;
    use velum::assembly::{Assembled, Want};
    use velum::solvers::eigen::{shift_invert, EigenSettings};
    use velum::solvers::linear::SymbolicFactor;
    let level: u32 = std::env::var("VELUM_TH_LEVEL").ok().and_then(|s| s.parse().ok()).unwrap_or(2);
    for (t, f_hz) in [(TurekHronTest::Fsi2, 2.0), (TurekHronTest::Fsi3, 5.3)] {
        let mut m = TurekHronFsi::new(bench(t), TurekHronMesh::benchmark(level).unwrap()).unwrap();
        let (q, _) = solve_fsi(&mut m, &newton_settings()).unwrap();
        let mut a = Assembled::default();
        m.assemble(0.0, &q, &vec![0.0; q.len()], Want::MATRICES, &mut a).unwrap();
        let sym = SymbolicFactor::new(m.pattern()).unwrap();
        let w = 2.0 * std::f64::consts::PI * f_hz * m.groups.time_scale;
        let res = shift_invert(&sym, &a.k, &a.c, c64::new(0.0, w), &EigenSettings { nev: 6, tol: 1e-10, ..Default::default() }).unwrap();
        for p in res.pairs.iter().filter(|p| p.converged) {
            println!(
                "{t:?} L{level}: lambda = {:+.5} {:+.5} i (U/D) = growth {:+.4} 1/s, f = {:.4} Hz, residual {:.1e}",
                p.re,
                p.im,
                p.re / m.groups.time_scale,
                p.im / m.groups.time_scale / (2.0 * std::f64::consts::PI),
                p.residual_rel
            );
        }
    }
}

// ---------------------------------------------------------------- the CLI verbs

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn cli_eigen_of_fsi2_finds_the_unstable_flag_pair_near_2_hz() {
    let (code, out, s) = velum_cli("eigen", &["eigen", "cases/turek_hron_fsi2.toml", "--set", "mesh.level=1"]);
    assert_eq!(code, Some(0), "{out}");
    let r = &s.unwrap()["results"];
    let d = &r["dominant"];
    // level 1 (2,054 unknowns): 0.0708 + 1.1600i U/D, i.e. growth 0.71 1/s at 1.85 Hz; level 2 0.101 + 1.200i (1.91 Hz)
    let (sigma, f) = (num(&d["re"]), num(&d["frequency_hz"]));
    assert!(sigma > 0.03 && sigma < 0.2, "sigma {sigma}");
    assert!((f / 2.0 - 1.0).abs() < 0.15, "f {f} Hz against the published 2.0 Hz");
    assert_eq!(d["kind"], "flag");
    assert!(num(&d["residual_rel"]) < 1e-8);
    // it comes from the flag's second in-vacuo bending mode, not from the wake
    assert_eq!(r["dominant_origin"]["origin"], "flag", "{}", r["dominant_origin"]);
    assert!(out.contains("UNSTABLE"), "{out}");
}

#[test]
fn cli_track_of_fsi2_materials_finds_the_onset_in_re() {
    // a short sweep at level 1 across the onset (old sequence: Re_c = 62.65 at level 1 with the case's 12-step sweep; 58.31 at level 2)
    let (code, out, s) = velum_cli(
        "track",
        &[
            "track",
            "cases/turek_hron_fsi2.toml",
            "--set",
            "mesh.level=1",
            "--set",
            "mesh.sequence=uniform",
            "--set",
            "track.re_start=70",
            "--set",
            "track.re_end=56",
            "--set",
            "track.steps=2",
        ],
    );
    assert_eq!(code, Some(0), "{out}");
    let o = &s.as_ref().unwrap()["results"]["onset"];
    let re_c = num(&o["re_c"]);
    assert!((re_c - 62.65).abs() < 0.05, "Re_c {re_c}");
    assert!(o["converged"].as_bool().unwrap());
    assert!((num(&o["frequency_hz"]) - 1.56).abs() < 0.02, "{o}");
    // soft onset; the normal form mapped to uy(A): the cycle lies past U_c, and
    // A^2 / (U - U_c) = |z|^2 / (U - U_c) x (2 |v_A| D)^2
    let r = &s.as_ref().unwrap()["results"];
    assert!(out.contains("supercritical") && out.contains("uy(A) of the cycle"), "{out}");
    let (a, nf) = (&r["point_a"], &r["normal_form"]);
    let k = num(&a["amplitude_sq_per_u"]);
    let va2 = num(&a["v_a"][0]).powi(2) + num(&a["v_a"][1]).powi(2);
    assert!(k > 0.0 && (k / (num(&nf["z_sq_per_p"]) * 4.0 * va2 * 0.01) - 1.0).abs() < 1e-12, "{a} {}", nf["z_sq_per_p"]);
    // a sweep that stays unstable: exit 3, summary written
    let (code, out, s) = velum_cli(
        "track3",
        &[
            "track",
            "cases/turek_hron_fsi2.toml",
            "--set",
            "mesh.level=1",
            "--set",
            "track.re_start=100",
            "--set",
            "track.re_end=90",
            "--set",
            "track.steps=1",
        ],
    );
    assert_eq!(code, Some(3), "{out}");
    assert!(out.contains("no onset in [100, 90] (Re): unstable throughout"), "{out}");
    assert!(s.unwrap()["results"]["onset"].is_null());
}

#[test]
fn cli_steady_run_and_check_jacobian() {
    let (code, out, s) =
        velum_cli("steady", &["steady", "cases/turek_hron_cfd1.toml", "--set", "mesh.level=1", "--set", "mesh.sequence=uniform"]);
    assert_eq!(code, Some(0), "{out}");
    let q = &s.unwrap()["results"]["quantities"];
    // level 1 of the old sequence: drag 14.2548 (-0.25 %), lift 1.13807 (+1.70 %)
    assert_eq!(q[0]["quantity"], "drag");
    assert!((num(&q[0]["relative_error"]) + 0.0025).abs() < 3e-4, "{q}");
    let (code, out, s) =
        velum_cli("run", &["run", "cases/turek_hron_fsi2.toml", "--set", "mesh.level=1", "--set", "time.steps=5", "--set", "time.dt=0.01"]);
    assert_eq!(code, Some(0), "{out}");
    let r = &s.unwrap()["results"];
    assert_eq!(r["steps_done"], 5);
    assert!((num(&r["t_end_s"]) - 0.05).abs() < 1e-12);
    let (code, out, s) = velum_cli("check", &["check-jacobian", "cases/turek_hron_csm1.toml", "--set", "mesh.level=1"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(s.is_some());
}

#[test]
fn cli_bad_input_names_the_field() {
    for (args, field) in [
        (vec!["eigen", "cases/turek_hron_csm1.toml"], "turek_hron.model"),
        (vec!["run", "cases/turek_hron_cfd1.toml"], "turek_hron.model"),
        (vec!["track", "cases/turek_hron_fsi1.toml", "--set", "mesh.level=1"], "track"),
        (vec!["steady", "cases/turek_hron_fsi2.toml", "--set", "turek_hron.perturbation=-1"], "turek_hron.perturbation"),
        (vec!["steady", "cases/turek_hron_fsi2.toml", "--set", "turek_hron.start=\"wobble\""], "turek_hron.start"),
        (vec!["eigen", "cases/turek_hron_fsi3.toml", "--set", "turek_hron.structural_shifts=20"], "turek_hron.structural_shifts"),
        (vec!["run", "cases/turek_hron_fsi3.toml", "--set", "time.dt=0"], "time.dt"),
        (
            vec!["track", "cases/turek_hron_fsi2.toml", "--set", "track.accuracy=1e-4", "--set", "track.coarse_level=0"],
            "track.coarse_level",
        ),
        (vec!["validate", "turek-hron-convergence", "cases/fsi_solid2d.toml"], "problem.kind"),
    ] {
        let (code, out, _) = velum_cli("bad", &args);
        assert_eq!(code, Some(2), "{args:?}: {out}");
        assert!(out.contains(&format!("`{field}`")), "{args:?}: expected the field `{field}` in {out}");
    }
    assert_eq!(case_error("turek_hron_fsi2.toml", &["turek_hron.perturbation=0"]), "turek_hron.perturbation");
    assert_eq!(case_error("turek_hron_fsi2.toml", &["turek_hron.start=\"later\""]), "turek_hron.start");
}

// ---------------------------------------------------------------- heavier CLI studies (ignored)

/// Level 2 of the old sequence: eigen and track of FSI2 and FSI3 (the numbers of docs/turek_hron.md).
#[test]
#[ignore]
fn level_2_eigen_and_track_of_fsi2_and_fsi3() {
    let old = ["--set", "mesh.sequence=uniform", "--set", "mesh.level=2"];
    for (case, sigma, f_hz) in [("cases/turek_hron_fsi2.toml", 0.1011, 1.9105), ("cases/turek_hron_fsi3.toml", 0.1968, 5.4440)] {
        let (code, out, s) = velum_cli("eigen2", &["eigen", case, old[0], old[1], old[2], old[3]]);
        println!("{out}");
        assert_eq!(code, Some(0));
        let d = &s.unwrap()["results"]["dominant"];
        assert!((num(&d["re"]) - sigma).abs() < 2e-3 && (num(&d["frequency_hz"]) - f_hz).abs() < 5e-3, "{d}");
    }
    // FSI2 materials: onset at Re 58.31 (1.523 Hz); FSI3 materials: see docs
    let (code, out, s) = velum_cli("track2", &["track", "cases/turek_hron_fsi2.toml", old[0], old[1], old[2], old[3]]);
    println!("{out}");
    assert_eq!(code, Some(0));
    assert!((num(&s.unwrap()["results"]["onset"]["re_c"]) - 58.307).abs() < 0.01);
    let (code, out, _) = velum_cli("track3", &["track", "cases/turek_hron_fsi3.toml", old[0], old[1], old[2], old[3]]);
    println!("{out}");
    assert_eq!(code, Some(0));
}

/// The accuracy-targeted onset of the FSI2 flag (corner sequence, levels 1-4,
/// a few minutes): each Newton level converged, and the Richardson estimate of level 3
/// (from levels 1-2-3) within 3x of its error against the levels 2-3-4 limit.
#[test]
#[ignore]
fn fsi2_accuracy_targeted_onset() {
    let (code, out, s) =
        velum_cli("accuracy", &["track", "cases/turek_hron_fsi2.toml", "--set", "track.accuracy=1e-6", "--set", "track.max_level=4"]);
    println!("{out}");
    assert_eq!(code, Some(0), "{out}");
    let a = &s.unwrap()["results"]["accuracy"];
    let lv = a["levels"].as_array().unwrap();
    assert_eq!(lv.len(), 4, "{a}");
    assert!(lv.iter().all(|l| l["converged"].as_bool().unwrap()), "{a}");
    let u: Vec<f64> = lv.iter().map(|l| num(&l["u_c"])).collect();
    let rich = |a: f64, b: f64, c: f64| {
        let p = ((b - a) / (c - b)).abs().log2();
        (p, c + (c - b) / (2f64.powf(p) - 1.0))
    };
    let (p3, r3) = rich(u[0], u[1], u[2]);
    let (p4, r4) = rich(u[1], u[2], u[3]);
    let (est3, err3) = ((u[2] - r3).abs() / r3, (u[2] - r4).abs() / r4);
    println!("orders {p3:.2} {p4:.2}; level 3: estimate {est3:.3e}, error against the 2-3-4 limit {err3:.3e}");
    // measured: orders 3.43, 4.62; estimate 1.0e-3 against the error 4.2e-4
    assert!(est3 / err3 < 3.0 && err3 / est3 < 3.0, "estimate {est3:e} against error {err3:e}");
    // the reported estimate: levels 2-3-4 with the order capped at 4
    let p = p4.min(4.0);
    let r = u[3] + (u[3] - u[2]) / (2f64.powf(p) - 1.0);
    assert!((num(&a["error_estimate"]) - (u[3] - r).abs() / r).abs() < 1e-9, "{a}");
}

/// FSI2 at level 1 from the steady state along the unstable eigenvector: early
/// growth against the eigenvalue, then the limit cycle against the published one.
#[test]
#[ignore]
fn fsi2_limit_cycle() {
    let (code, out, s) = velum_cli(
        "cycle",
        &[
            "run",
            "cases/turek_hron_fsi2.toml",
            "--set",
            "mesh.level=1",
            "--set",
            "mesh.sequence=uniform",
            "--set",
            "time.scheme=midpoint",
            "--set",
            "turek_hron.start=base_eigenvector",
            "--set",
            "time.dt=0.005",
            "--set",
            "time.steps=1600",
        ],
    );
    println!("{out}");
    assert_eq!(code, Some(0));
    let r = &s.unwrap()["results"];
    let g = &r["growth"];
    assert!(num(&g["relative_difference_sigma"]).abs() < 0.02 && num(&g["relative_difference_omega"]).abs() < 0.01, "{g}");
    let uy = r["periodic"].as_array().unwrap().iter().find(|p| p["quantity"] == "uy(A)").unwrap();
    assert!(num(&uy["relative_error_amplitude"]).abs() < 0.1 && num(&uy["relative_error_frequency"]).abs() < 0.1, "{uy}");
}

#[test]
fn fsi2_transient_from_a_small_eigenvector_start_grows_at_the_discrete_eigenvalue() {
    // level 1, 4 s from the eigenvector scaled to uy(A) = 1e-7 m (the limit
    // cycle is 8e-2 m, so the run stays linear): the fitted growth rate and
    // frequency are those of the eigenvalue mapped through the midpoint rule
    // (measured: 3.0e-8 and 4.5e-9 relative)
    let (code, out, s) = velum_cli(
        "linear",
        &[
            "run",
            "cases/turek_hron_fsi2.toml",
            "--set",
            "mesh.level=1",
            "--set",
            "mesh.sequence=uniform",
            "--set",
            "time.scheme=midpoint",
            "--set",
            "turek_hron.start=base_eigenvector",
            "--set",
            "turek_hron.perturbation=1e-7",
            "--set",
            "time.steps=800",
        ],
    );
    assert_eq!(code, Some(0), "{out}");
    let g = &s.unwrap()["results"]["growth"];
    assert_eq!(g["fit"]["trustworthy"], true, "{g}");
    let (ds, dw) = (num(&g["relative_difference_sigma"]), num(&g["relative_difference_omega"]));
    assert!(ds.abs() < 1e-6 && dw.abs() < 1e-7, "transient against the discrete eigenvalue: sigma {ds:.2e}, omega {dw:.2e}");
    // and the eigenvalue itself is the level-1 flutter pair of the old sequence (0.0708 + 1.1600i U/D)
    let ev = &g["eigenvalue"];
    assert!((num(&ev[0]) - 0.0708).abs() < 1e-3 && (num(&ev[1]) - 1.160).abs() < 1e-3, "{ev}");
}
