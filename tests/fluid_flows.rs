//! Fluid solutions: Poiseuille exact on a distorted mesh, Kovasznay
//! convergence rates, the rigid-plate channel at Re = 25.2.

use velum::assembly::{Assembled, DofMapBuilder, Want};
use velum::case::ChannelSection;
use velum::mesh::channel::{ChannelMesh, ChannelMeshOpts, ChannelVariant};
use velum::mesh::rect::RectMesh;
use velum::models::channel::*;
use velum::physics::fluid::FluidKernel;
use velum::solvers::linear::{SparseLu, SymbolicFactor};
use velum::solvers::max_norm;
use velum::solvers::newton::{self, NewtonSettings};
use velum::solvers::time::SteadyProblem;
use velum::system::System;

fn solve_steady(sys: &dyn System, q: &mut [f64]) -> newton::NewtonReport {
    let sym = SymbolicFactor::new(sys.pattern()).unwrap();
    let mut lu = SparseLu::new(&sym);
    let prob = SteadyProblem { sys, t: 0.0 };
    newton::solve(&prob, q, &sym, &mut lu, &NewtonSettings { tol: 1e-11, ..Default::default() }).unwrap()
}

/// Dirichlet velocity on the whole boundary from `u`, pressure pinned at one corner.
fn enclosed_model(rect: &RectMesh, re: f64, u: impl Fn([f64; 2]) -> [f64; 2], p0: f64) -> FluidModel {
    let lay = FluidLayout::new(0, &rect.fluid, 0);
    let mut db = DofMapBuilder::new(lay.n_raw());
    fix_positions(&mut db, &rect.fluid, &lay);
    for &n in rect.left.iter().chain(&rect.right).chain(&rect.bottom).chain(&rect.top) {
        let v = u(rect.fluid.nodes[n]);
        db.fix(lay.vel(n, 0), v[0]);
        db.fix(lay.vel(n, 1), v[1]);
    }
    set_pressure_algebraic(&mut db, &lay);
    db.fix(lay.pres(rect.fluid.pressure_index(rect.left[0]).unwrap()), p0);
    let mut k = FluidKernel::new(re, 1.0);
    k.shape_derivatives = false;
    FluidModel::new(rect.fluid.clone(), lay, k, db, None).unwrap()
}

#[test]
fn poiseuille_exact_on_distorted_mesh() {
    // channel [0, 3] x [0, 1], graded rows, corners moved in x (straight-sided
    // trapezoids; x bilinear and y affine per element, so u = 6 y (1 - y) and
    // p = 12 (L - x) lie in the Q2-Q1 space), inflow Poiseuille, no slip, parallel outflow.
    let ys = velum::mesh::channel::graded(0.0, 1.0, 5, 2.5, velum::mesh::channel::Fine::Both);
    let xs: Vec<f64> = (0..=6).map(|i| 0.5 * i as f64).collect();
    let mut rect = RectMesh::new(xs, ys).unwrap();
    rect.distort_corners(|p| {
        let bump = (p[0] * (3.0 - p[0])).max(0.0);
        [p[0] + 0.12 * bump * (7.0 * p[1] + 3.0 * p[0]).sin(), p[1]]
    });
    let lay = FluidLayout::new(0, &rect.fluid, 0);
    let mut db = DofMapBuilder::new(lay.n_raw());
    fix_positions(&mut db, &rect.fluid, &lay);
    for &n in &rect.right {
        db.fix(lay.vel(n, 1), 0.0);
    }
    for &n in &rect.left {
        let y = rect.fluid.nodes[n][1];
        db.fix(lay.vel(n, 0), poiseuille(y, 0.0, 1.0, 1.0));
        db.fix(lay.vel(n, 1), 0.0);
    }
    for &n in rect.bottom.iter().chain(&rect.top) {
        db.fix(lay.vel(n, 0), 0.0);
        db.fix(lay.vel(n, 1), 0.0);
    }
    set_pressure_algebraic(&mut db, &lay);
    let mut k = FluidKernel::new(50.0, 1.0);
    k.shape_derivatives = false;
    let model = FluidModel::new(rect.fluid.clone(), lay, k, db, None).unwrap();
    let mut q = model.state_from(|_| [0.0, 0.0], |_| 0.0);
    let rep = solve_steady(&model, &mut q);
    let exact = model.state_from(|x| [poiseuille(x[1], 0.0, 1.0, 1.0), 0.0], |x| 12.0 * (3.0 - x[0]));
    let err = q.iter().zip(&exact).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    // and the exact state has a round-off residual
    let mut a = Assembled::default();
    model.assemble(0.0, &exact, &vec![0.0; q.len()], Want::RESIDUAL, &mut a).unwrap();
    println!("Poiseuille: {} Newton iterations, max error {err:.3e}, residual of the exact state {:.3e}", rep.iterations, max_norm(&a.r));
    assert!(err < 1e-10, "max nodal error {err}");
    assert!(max_norm(&a.r) < 1e-11);
}

fn kovasznay(re: f64) -> (impl Fn([f64; 2]) -> [f64; 2], impl Fn([f64; 2]) -> f64) {
    // Re (u . grad) u = -grad p + lap u ; lambda = Re/2 - sqrt(Re^2/4 + 4 pi^2)
    let pi = std::f64::consts::PI;
    let lam = re / 2.0 - (re * re / 4.0 + 4.0 * pi * pi).sqrt();
    let u = move |x: [f64; 2]| {
        let e = (lam * x[0]).exp();
        [1.0 - e * (2.0 * pi * x[1]).cos(), lam / (2.0 * pi) * e * (2.0 * pi * x[1]).sin()]
    };
    let p = move |x: [f64; 2]| -0.5 * re * (2.0 * lam * x[0]).exp();
    (u, p)
}

#[test]
fn kovasznay_convergence_rates() {
    let re = 20.0;
    let (ue, pe) = kovasznay(re);
    let mut rows = Vec::new();
    for &n in &[6usize, 12, 24] {
        let mut rect = RectMesh::uniform(-0.5, 1.5, -0.5, 1.5, n, n).unwrap();
        // smooth distortion: curved isoparametric elements
        rect.distort_all(|p| {
            let (sx, sy) = ((std::f64::consts::PI * (p[0] + 0.5) / 2.0).sin(), (std::f64::consts::PI * (p[1] + 0.5) / 2.0).sin());
            [p[0] + 0.06 * sx * sy, p[1] - 0.05 * sx * sx * sy]
        });
        let p0 = pe(rect.fluid.nodes[rect.left[0]]);
        let model = enclosed_model(&rect, re, &ue, p0);
        let mut q = model.state_from(&ue, |_| 0.0);
        // start from the exact boundary values but zero interior
        q.iter_mut().for_each(|v| *v *= 0.0);
        solve_steady(&model, &mut q);
        let (eu, ep) = model.l2_errors(0.0, &q, &ue, &pe);
        println!("Kovasznay n = {n:3}: unknowns {:6}, |e_u| = {eu:.4e}, |e_p| = {ep:.4e}", model.n_dofs());
        rows.push((2.0 / n as f64, eu, ep));
    }
    let slope = |i: usize, f: fn(&(f64, f64, f64)) -> f64| (f(&rows[i + 1]) / f(&rows[i])).ln() / (rows[i + 1].0 / rows[i].0).ln();
    let (su1, su2) = (slope(0, |r| r.1), slope(1, |r| r.1));
    let (sp1, sp2) = (slope(0, |r| r.2), slope(1, |r| r.2));
    println!("velocity slopes {su1:.3} {su2:.3}, pressure slopes {sp1:.3} {sp2:.3}");
    assert!(su2 > 2.8 && su2 < 3.5, "velocity L2 slope {su2}");
    assert!(sp2 > 1.8 && sp2 < 3.2, "pressure L2 slope {sp2}");
}

#[test]
fn rigid_plate_channel_level1() {
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let mut g = ChannelSection::default();
        if variant == ChannelVariant::Slit {
            g.thickness = 0.0;
        }
        let mesh = ChannelMesh::build(&g, variant, 1, &ChannelMeshOpts::default()).unwrap();
        let params = ChannelFlowParams { re: 25.2, st: 1.0, u_upper: 1.0, u_lower: 1.0, ramp_time: 0.0 };
        let ch = ChannelFlow::new(mesh, params, PlateMotion::Rigid).unwrap();
        let mut q = ch.initial_guess();
        let t0 = std::time::Instant::now();
        let rep = solve_steady(&ch, &mut q);
        let dp = ch.pressure_drop(0.0, &q);
        let f = ch.plate_force(0.0, &q, &vec![0.0; q.len()]);
        println!(
            "{variant:?}: n = {}, {} its ({:.2} s; assembly {:.3} s, LU {:.3} s), dp = {dp:.6}, F = {f:?}",
            ch.n_dofs(),
            rep.iterations,
            t0.elapsed().as_secs_f64(),
            rep.assembly_seconds,
            rep.lu_seconds
        );
        // THICK: within 0.2 % of the level-4 values (214.755, 40.527; tests/cases.rs);
        // SLIT: its level-1 values when this test was written (203.1406, 40.4556),
        // 2 % below the THICK drop (wider side channels), drag within 0.2 % of THICK's
        let (dp_ref, f_ref) = if variant == ChannelVariant::Thick { (214.755, 40.527) } else { (203.1406, 40.4556) };
        let tol = if variant == ChannelVariant::Thick { 2e-3 } else { 1e-4 };
        assert!((dp / dp_ref - 1.0).abs() < tol, "{variant:?}: dp = {dp}");
        assert!((f[0] / f_ref - 1.0).abs() < tol, "{variant:?}: drag = {}", f[0]);
        assert!(f[1].abs() < 1e-9 * f[0], "{variant:?}: the symmetric channel has no lift: {}", f[1]);
    }
}
