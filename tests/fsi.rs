//! The monolithic FSI system: finite-difference check of the coupled Jacobian
//! and mass matrix (coupling and shape-derivative blocks included), sparse
//! shift-invert against dense QZ on a coarse coupled mesh, Q = 0 against the
//! beam in vacuo, and the reference case's flutter at Re = 25.2.

use faer::c64;
use velum::assembly::{Assembled, Want};
use velum::case::Case;
use velum::io::Silent;
use velum::mesh::channel::ChannelMeshOpts;
use velum::models::fsi::Fsi;
use velum::solvers::eigen::{dense_eigenvalues, EigenSettings};
use velum::solvers::jacobian_check::check;
use velum::solvers::jacobian_check::wiggle;
use velum::solvers::newton::NewtonSettings;
use velum::studies::fsi::{fsi_eigen, fsi_shifts, steady_base};
use velum::studies::settings::OfCase;
use velum::system::System;

fn case(file: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(std::path::Path::new(file), &s).unwrap()
}

/// A very coarse channel (a few hundred unknowns).
fn tiny() -> ChannelMeshOpts {
    ChannelMeshOpts { n_splitter: 1, n_plate: 3, n_wake: 2, n_outlet: 1, n_side: 2, n_thickness: 1, ..Default::default() }
}

fn quiet() -> Silent {
    Silent
}

#[test]
fn coupled_jacobian_and_mass_match_finite_differences() {
    for file in ["cases/fsi_beam1d.toml", "cases/fsi_solid2d.toml"] {
        // Q raised to 0.01 so that the coupling blocks are O(1) and above FD round-off
        let c = case(file, &["mesh.level=1", "fsi.q=0.01"]);
        let mut m = Fsi::from_case_opts(&c, Some(tiny())).unwrap();
        m.set_load_factor(0.5);
        let q0 = m.initial_state();
        let q: Vec<f64> = q0.iter().enumerate().map(|(i, v)| v + 0.01 * wiggle(i, 3)).collect();
        let qd: Vec<f64> = (0..q.len()).map(|i| 0.01 * wiggle(i, 4)).collect();
        let r = check(&m as &dyn System, 0.0, &q, &qd, 1e-6, 100_000).unwrap();
        for b in &r.blocks {
            assert!(
                b.jacobian_error < 1e-6 && b.mass_error < 1e-6,
                "{file}: block {} x {}: K {:.2e} C {:.2e}",
                b.rows,
                b.cols,
                b.jacobian_error,
                b.mass_error
            );
        }
        // the coupling blocks exist (structure rows x fluid columns, fluid rows x structure columns)
        let has = |rows: &str, cols: &str| r.blocks.iter().any(|b| b.rows == rows && b.cols == cols && b.jacobian_scale > 0.0);
        assert!(has("structure velocity", "fluid pressure"), "{file}: traction block missing");
        assert!(has("fluid velocity", "structure position"), "{file}: shape-derivative block missing");
        assert!(
            r.blocks.iter().any(|b| b.rows == "fluid velocity" && b.cols == "structure position" && b.mass_scale > 0.0),
            "{file}: ALE mass block missing"
        );
    }
}

#[test]
fn sparse_multishift_matches_dense_qz_on_a_coarse_coupled_mesh() {
    let c = case("cases/fsi_beam1d.toml", &["mesh.level=1"]);
    let mut m = Fsi::from_case_opts(&c, Some(tiny())).unwrap();
    let (q, _) = steady_base(&mut m, 25.2, &NewtonSettings::default(), &quiet()).unwrap();
    let n = m.n_dofs();
    assert!(n < 1500, "tiny mesh has {n} unknowns");
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; n], Want::MATRICES, &mut a).unwrap();
    let dense = dense_eigenvalues(m.pattern(), &a.k, &a.c).unwrap();
    let es = EigenSettings { nev: 10, tol: 1e-12, ..Default::default() };
    let res = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &es).unwrap();
    for p in res.eigenvalues.iter().filter(|p| p.converged) {
        let l = c64::new(p.re, p.im);
        let d = dense.iter().map(|z| (z - l).norm()).fold(f64::INFINITY, f64::min);
        assert!(d < 1e-7 * (1.0 + l.norm()), "sparse {l} not in dense spectrum (distance {d:.2e})");
    }
    // the rightmost dense eigenvalues within the scanned band (shifts at 0 and
    // i omega_1..3 of the in-vacuo modes) are found by the scan; beyond it
    // (here the coarse beam's highest discrete modes near 165i and 334i) the
    // scan claims nothing
    let band = 1.2 * m.invacuo_omega(3);
    let inband: Vec<c64> = dense.iter().copied().filter(|z| z.im.abs() <= band).collect();
    for z in inband.iter().take(6) {
        assert!(
            res.eigenvalues.iter().any(|p| (c64::new(p.re, p.im) - z).norm() < 1e-7 * (1.0 + z.norm())),
            "scan missed {z}; dense leading {:?}",
            &dense[..6]
        );
    }
    // and the flutter candidate is the rightmost structural pair
    let f = res.flutter.expect("flutter candidate");
    assert_eq!(f.invacuo_mode, Some(2));
}

#[test]
fn without_traction_the_structure_has_its_invacuo_eigenvalues() {
    use velum::models::beam1d::Beam1d;
    use velum::studies::invacuo;
    let c = case("cases/fsi_beam1d.toml", &["mesh.level=1", "fsi.traction=false"]);
    let mut m = Fsi::from_case(&c).unwrap();
    let (q, _) = steady_base(&mut m, 25.2, &NewtonSettings::default(), &quiet()).unwrap();
    let res = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &EigenSettings { nev: 8, tol: 1e-12, ..Default::default() }).unwrap();
    // the same beam alone: same stations, thickness, Lambda^2, in FSI units
    let xi = m.mesh.plate_xi_stations();
    let lam = m.params.lambda_sq;
    let bc = case("cases/invacuo_beam1d.toml", &["load.kind=none", &format!("mesh.elements={}", xi.len() - 1), "eigen.nev=8"]);
    let mut b = Beam1d::new(1.6, 0.05, lam, xi.len() - 1, 1.0, 5).unwrap();
    // rebuild on exactly the FSI stations
    b.beam.elems = xi.windows(2).map(|w| velum::physics::beam::BeamElem { xi_a: w[0], le: w[1] - w[0] }).collect();
    b.nodes = xi.clone();
    let e = invacuo::eigen(&mut b, &bc).unwrap();
    for k in 1..=3 {
        let wb = e.eigenvalues.iter().find(|p| p.mode == Some(k)).unwrap().im;
        let p = res.eigenvalues.iter().filter(|p| p.im > 0.0).min_by(|x, y| (x.im - wb).abs().total_cmp(&(y.im - wb).abs())).unwrap();
        assert!((p.im - wb).abs() < 1e-9 * wb && p.re.abs() < 1e-9 * wb, "mode {k}: FSI {} {:+}i vs beam {wb}", p.re, p.im);
        assert!(p.invacuo_mode == Some(k), "mode {k} labelled {:?}", p.label);
        // in vacuo the eigenvector is the Euler-Bernoulli shape
        let o = p.shape_overlap.unwrap();
        assert!(p.shape_mode == Some(k) && o > 0.999, "mode {k}: shape {:?}, overlap {o}", p.shape_mode);
    }
    // and every other eigenvalue decays (fluid modes)
    assert!(res.eigenvalues.iter().all(|p| p.re < 1e-9), "a non-structural mode grows");
}

#[test]
fn reference_case_flutters_below_the_invacuo_mode_2_frequency() {
    for file in ["cases/fsi_beam1d.toml", "cases/fsi_solid2d.toml"] {
        let c = case(file, &["mesh.level=1"]);
        let mut m = Fsi::from_case(&c).unwrap();
        let (q, _) = steady_base(&mut m, 25.2, &NewtonSettings::default(), &quiet()).unwrap();
        let res = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &EigenSettings { nev: 6, tol: 1e-10, ..Default::default() }).unwrap();
        let f = res.flutter.expect("flutter candidate");
        let r = f.omega_over_invacuo.unwrap();
        assert!(f.re > 0.0, "{file}: Re = 25.2 must be unstable: {f:?}");
        assert_eq!(f.invacuo_mode, Some(2), "{file}");
        assert_eq!(f.shape_mode, Some(2), "{file}: flutter shape");
        assert!(velum::studies::fsi::label_warning(&f).is_none(), "{file}");
        assert!(r > 0.9 && r < 1.0, "{file}: omega/omega_vac = {r}");
        // U/10 on the ray is stable
        let (q, _) = steady_base(&mut m, 2.52, &NewtonSettings::default(), &quiet()).unwrap();
        let res = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &EigenSettings { nev: 6, tol: 1e-10, ..Default::default() }).unwrap();
        assert!(res.leading.unwrap().re < 0.0, "{file}: U/10 must be stable");
    }
}

/// The exact eigenvalue derivative of the onset Newton on the coupled system
/// (2-d plate, level 1, Re = 19.6, flutter pair): against central differences
/// of lambda(Re) computed by full base-state and eigen solves, along the
/// branch and at a frozen base state; and the base-state sensitivity q_p
/// against a difference of base states.
#[test]
fn flutter_eigenvalue_derivative_matches_finite_differences() {
    use velum::assembly::{Assembled, Want};
    use velum::solvers::eigen::tracked_pair;
    use velum::solvers::linear::{SparseLu, SymbolicFactor};
    use velum::solvers::onset::{eigen_derivative, state_sensitivity};
    use velum::system::Parametric;
    let case = velum::case::Case::preset_with("fsi_solid2d", &["mesh.level=1".to_string()]).unwrap();
    let ns = NewtonSettings::of(&case);
    let es = EigenSettings { nev: 6, ..EigenSettings::of(&case) };
    let pair = |m: &Fsi, q: &[f64], s: c64, x0: Option<&[c64]>| {
        let sym = SymbolicFactor::new(m.pattern()).unwrap();
        let mut a = Assembled::default();
        m.assemble(0.0, q, &vec![0.0; q.len()], Want::MATRICES, &mut a).unwrap();
        tracked_pair(&sym, &a.k, &a.c, s, x0, &m.structure_weights(), 0.5, &es, None).unwrap()
    };
    let base = |re: f64| {
        let mut m = Fsi::from_case(&case).unwrap();
        let (q, _) = steady_base(&mut m, re, &ns, &quiet()).unwrap();
        (m, q)
    };
    let re = 19.6;
    let (mut m, q) = base(re);
    let t0 = pair(&m, &q, c64::new(0.0, 3.24), None);
    let tp = pair(&m, &q, t0.pair.lambda() + c64::new(1e-3, 1e-3), Some(&t0.pair.vector));
    assert!(
        (tp.pair.lambda() - t0.pair.lambda()).norm() < 1e-9,
        "inverse iteration {} against Krylov {}",
        tp.pair.lambda(),
        t0.pair.lambda()
    );
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    let mut lu = SparseLu::new(&sym);
    let qp = state_sensitivity(&mut m, &q, &sym, &mut lu).unwrap();
    let d = eigen_derivative(&mut m, &q, &qp, tp.pair.lambda(), &tp.pair.vector, &tp.left).unwrap();
    let h = 1e-3;
    let (mp, qp_plus) = base(re + h);
    let (mm, qm) = base(re - h);
    let fd = (pair(&mp, &qp_plus, tp.pair.lambda(), Some(&tp.pair.vector)).pair.lambda()
        - pair(&mm, &qm, tp.pair.lambda(), Some(&tp.pair.vector)).pair.lambda())
        / (2.0 * h);
    assert!((d.total - fd).norm() < 2e-5 * fd.norm(), "dlambda/dRe = {} against the finite difference {fd}", d.total);
    m.set_parameter(re + h);
    let lp = pair(&m, &q, tp.pair.lambda(), Some(&tp.pair.vector)).pair.lambda();
    m.set_parameter(re - h);
    let lm = pair(&m, &q, tp.pair.lambda(), Some(&tp.pair.vector)).pair.lambda();
    m.set_parameter(re);
    let fdf = (lp - lm) / (2.0 * h);
    assert!((d.partial - fdf).norm() < 2e-5 * fdf.norm(), "frozen base state: {} against {fdf}", d.partial);
    // the base-state term is a few per cent of the derivative here: it matters
    assert!((d.total - d.partial).norm() > 0.02 * d.total.norm());
    let qpn = qp.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let err = qp_plus.iter().zip(&qm).zip(&qp).map(|((a, b), c)| ((a - b) / (2.0 * h) - c).abs()).fold(0.0f64, f64::max);
    assert!(err < 1e-6 * qpn, "q_p against central differences of base states: {err:.2e} (|q_p| {qpn:.2e})");
}

/// The eigenmode fields written to VTK are the linearisation of the state's
/// fields: sample(q0 + v) - sample(q0) = sample_perturbation(v) for positions,
/// velocities, pressure and the structure, and every field is in the files
/// (ASCII and base64 binary) with lambda, Re and the convention in FieldData.
#[test]
fn eigenmode_vtk_fields_are_the_linearised_state_fields() {
    use velum::io::vtk::{FieldValue, VtkFormat};
    for file in ["cases/fsi_beam1d.toml", "cases/fsi_solid2d.toml"] {
        let c = case(file, &["mesh.level=1"]);
        let m = Fsi::from_case_opts(&c, Some(tiny())).unwrap();
        let q0 = m.initial_state();
        let v: Vec<f64> = (0..q0.len()).map(|i| 1e-3 * ((i as f64) * 0.7).sin()).collect();
        let q1: Vec<f64> = q0.iter().zip(&v).map(|(a, b)| a + b).collect();
        let (s0, s1, dv) = (m.sample_fields(0.0, &q0), m.sample_fields(0.0, &q1), m.sample_perturbation(&v));
        let diff = |a: &[[f64; 2]], b: &[[f64; 2]], d: &[[f64; 2]]| {
            a.iter().zip(b).zip(d).fold(0.0f64, |e, ((x, y), z)| e.max((y[0] - x[0] - z[0]).abs()).max((y[1] - x[1] - z[1]).abs()))
        };
        assert!(diff(&s0.pos, &s1.pos, &dv.pos) < 1e-14, "{file}: positions");
        assert!(diff(&s0.vel, &s1.vel, &dv.vel) < 1e-14, "{file}: velocities");
        assert!(diff(&s0.structure_pos, &s1.structure_pos, &dv.structure_pos) < 1e-14, "{file}: structure");
        let dp = s0.pressure.iter().zip(&s1.pressure).zip(&dv.pressure).fold(0.0f64, |e, ((x, y), z)| e.max((y - x - z).abs()));
        assert!(dp < 1e-14, "{file}: pressure {dp}");
        assert!(dv.pressure.iter().any(|p| p.abs() > 1e-6), "{file}: the perturbation has a pressure");

        let ev: Vec<c64> = v.iter().enumerate().map(|(i, &x)| c64::new(x, 0.5 * x * (i % 3) as f64)).collect();
        let mut g = m.fluid_grid(0.0, &q0, Some(&ev)).unwrap();
        let mut gs = m.structure_grid(0.0, &q0, Some(&ev)).unwrap();
        for name in ["eigen_velocity_re", "eigen_velocity_im", "eigen_pressure_re", "eigen_pressure_im", "eigen_displacement_im"] {
            assert!(g.point_data.iter().any(|(n, _)| n == name), "{file}: {name}");
        }
        for name in ["displacement", "mode_displacement_re", "mode_displacement_im", "mode_velocity_re"] {
            assert!(gs.point_data.iter().any(|(n, _)| n == name), "{file}: {name}");
        }
        g.add_field_numbers("lambda", &[0.01, 3.2]);
        g.add_field_text("convention", "J x = lambda M x");
        let ascii = g.to_xml();
        assert!(ascii.contains("<FieldData>") && ascii.contains("Name=\"lambda\" NumberOfTuples=\"2\""));
        assert!(ascii.contains("Name=\"eigen_pressure_re\""));
        g.format = VtkFormat::Binary;
        gs.format = VtkFormat::Binary;
        let bin = g.to_xml();
        assert!(bin.contains("format=\"binary\"") && !bin.contains("format=\"ascii\">\n0"));
        assert!(bin.len() < ascii.len(), "binary is smaller");
        assert!(matches!(g.field_data[0].1, FieldValue::Numbers(_)));
        assert!(gs.to_xml().contains("Name=\"mode_velocity_im\""));
    }
}

#[test]
fn element_products_match_the_assembled_matrices() {
    use velum::assembly::Products;
    for file in ["cases/fsi_beam1d.toml", "cases/fsi_solid2d.toml"] {
        let c = case(file, &["mesh.level=1", "fsi.q=0.01"]);
        let mut m = Fsi::from_case_opts(&c, Some(tiny())).unwrap();
        m.set_load_factor(0.5);
        let n = m.n_dofs();
        let q: Vec<f64> = m.initial_state().iter().enumerate().map(|(i, v)| v + 0.01 * wiggle(i, 3)).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.01 * wiggle(i, 4)).collect();
        let xs: Vec<Vec<f64>> = (5..9).map(|s| (0..n).map(|i| wiggle(i, s)).collect()).collect();
        let forward = [(&xs[0][..], &xs[1][..]), (&xs[1][..], &xs[0][..])];
        let adjoint = [&xs[2][..], &xs[3][..]];
        let got = m.products(0.0, &q, &qd, &forward, &adjoint).unwrap();
        let mut a = Assembled::default();
        m.assemble(0.0, &q, &qd, Want::MATRICES, &mut a).unwrap();
        let want = Products::of_matrices(m.pattern(), &a.k, &a.c, &forward, &adjoint);
        let rel = |x: &[f64], y: &[f64]| {
            let scale = y.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            x.iter().zip(y).fold(0.0f64, |e, (u, v)| e.max((u - v).abs())) / scale
        };
        for (x, y) in got.forward.iter().zip(&want.forward) {
            assert!(rel(x, y) < 1e-12, "{file}: forward product differs by {:.2e}", rel(x, y));
        }
        for ((xk, xc), (yk, yc)) in got.adjoint.iter().zip(&want.adjoint) {
            assert!(
                rel(xk, yk) < 1e-12 && rel(xc, yc) < 1e-12,
                "{file}: adjoint products differ by {:.2e}, {:.2e}",
                rel(xk, yk),
                rel(xc, yc)
            );
        }
    }
}
