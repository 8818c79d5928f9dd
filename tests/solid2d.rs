//! Tests of the 2-d plate in vacuo (issue 3). Fast tests run by default
//! (`cargo test --release --test solid2d`); the heavier studies are
//! `#[ignore]`d and print their tables:
//!
//!   cargo test --release --test solid2d -- --ignored --nocapture --test-threads=1
//!
//! (study_thickness_gap: 1-d/2-d frequency gaps at h/l = 1/32, 1/64, 1/128 on
//! refined meshes; study_mesh_convergence; study_timings).

use velum::case::Case;
use velum::case::Constitutive;
use velum::io::Silent;
use velum::mesh::plate::PlateMesh;
use velum::models::beam1d::Beam1d;
use velum::models::solid2d::{timoshenko_cantilever_omega, Solid2d, Solid2dParams};
use velum::models::InVacuoModel;
use velum::physics::loads::cantilever_root;
use velum::studies::invacuo::{eigen, run, steady, EigenResult};

fn case_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases").join(name)
}

fn solid_case(sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::load(&case_path("invacuo_solid2d.toml"), &s).expect("solid case")
}

fn beam_case(sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::load(&case_path("invacuo_beam1d.toml"), &s).expect("beam case")
}

fn quiet() -> Silent {
    Silent
}

/// omega_n / omega_EB for bending modes 1..=nmax.
fn ratios(res: &EigenResult, nmax: usize) -> Vec<f64> {
    (1..=nmax)
        .map(|n| {
            let p = res.eigenvalues.iter().find(|p| p.mode == Some(n)).unwrap_or_else(|| panic!("mode {n} not found"));
            assert!(p.converged, "mode {n} not converged (residual {})", p.residual_rel);
            p.im / p.theory_omega.unwrap()
        })
        .collect()
}

fn plate_ratios(h: f64, nx: usize, ny: usize, g: f64, gy: f64, nmax: usize) -> Vec<f64> {
    let h_s = format!("solid.thickness={h}");
    let nx_s = format!("mesh.nx={nx}");
    let ny_s = format!("mesh.ny={ny}");
    let g_s = format!("mesh.grading={g}");
    let gy_s = format!("mesh.grading_y={gy}");
    let case = solid_case(&["load.kind=\"none\"", &h_s, &nx_s, &ny_s, &g_s, &gy_s]);
    let mut m = Solid2d::from_case(&case).unwrap();
    ratios(&eigen(&mut m, &case).unwrap(), nmax)
}

fn beam_ratios(h: f64, ne: usize, nmax: usize) -> Vec<f64> {
    let h_s = format!("beam.thickness={h}");
    let ne_s = format!("mesh.elements={ne}");
    let case = beam_case(&["load.kind=\"none\"", &h_s, &ne_s]);
    let mut m = Beam1d::from_case(&case).unwrap();
    ratios(&eigen(&mut m, &case).unwrap(), nmax)
}

fn timoshenko_ratio(n: usize, h: f64) -> f64 {
    let nu: f64 = 0.3333;
    let b = cantilever_root(n);
    let web = b * b * h / (12.0 * (1.0 - nu * nu)).sqrt();
    timoshenko_cantilever_omega(n, 1.0, h, nu, 1.0, 5.0 / 6.0) / web
}

// ---------------------------------------------------------------------------
// Jacobians

#[test]
fn assembled_jacobian_matches_finite_differences() {
    for law in ["svk", "neo_hookean"] {
        let l = format!("solid.constitutive=\"{law}\"");
        let case = solid_case(&["mesh.nx=4", "mesh.ny=2", &l]);
        // a moderately large perturbation (strains ~ 0.1): both matrices exact to FD accuracy
        let (r, _, _) = velum::studies::check::check_case(&case, 1e-6, 0.002).unwrap();
        eprintln!("{law}: perturb 0.002: K {:.2e}, C {:.2e}", r.worst_jacobian, r.worst_mass);
        assert!(r.worst_jacobian < 1e-6 && r.worst_mass < 1e-6, "{law}: {:?}", r.blocks);
    }
    // the CLI default (perturbation 0.05, elements inverted): K exact; the C
    // error is round-off of the O(100) residual against O(1e-4) mass entries
    let case = solid_case(&["mesh.nx=4", "mesh.ny=2"]);
    let (r, _, _) = velum::studies::check::check_case(&case, 1e-6, 0.05).unwrap();
    eprintln!("svk: perturb 0.05: K {:.2e}, C {:.2e}", r.worst_jacobian, r.worst_mass);
    assert!(r.worst_jacobian < 1e-7 && r.worst_mass < 1e-3);
}

// ---------------------------------------------------------------------------
// The case file in a short mode

#[test]
fn case_file_eigen_coarse_mode2_vs_theory() {
    let case = solid_case(&["mesh.nx=16", "mesh.ny=2", "load.kind=\"none\""]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let res = eigen(&mut m, &case).unwrap();
    let r = ratios(&res, 4);
    eprintln!("coarse 16x2: omega/omega_EB = {r:?}");
    // plane-strain Euler-Bernoulli minus the Timoshenko thickness effect
    // (0.50 % for mode 2 at h/l = 1/32) and a coarse-mesh error below 0.2 %
    assert!(r[1] > 0.990 && r[1] < 0.998, "mode 2 ratio {}", r[1]);
    assert!((r[0] - 1.0).abs() < 2e-3, "mode 1 ratio {}", r[0]);
    // the axial mode is labelled as such
    assert!(res.eigenvalues.iter().any(|p| p.kind == velum::models::ModeKind::Axial && p.im > 0.0));
}

#[test]
fn case_file_steady_run_shipped_mesh() {
    let case = solid_case(&["time.steps=40"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let amp = case.load.amplitude;
    eprintln!("steady tip deflection {:?} (linear theory {amp})", st.tip_deflection);
    // eta0 = 0.04: tip within 4 % of linear theory (geometric nonlinearity shortens it)
    assert!((st.tip_deflection[1] / amp - 1.0).abs() < 0.04);
    assert!(st.tip_deflection[0] < 0.0);
    let r = run(&mut m, &case, &quiet(), 4).unwrap();
    eprintln!("run: energy drift {:.2e}, {:.2} ms/step", r.energy_drift, 1e3 * r.seconds_per_step);
    assert!(r.energy_drift < 1e-3, "energy drift {}", r.energy_drift);
    assert!(r.trace.len() == 41);
}

// ---------------------------------------------------------------------------
// Cross-model agreement

#[test]
fn thickness_gap_shrinks_cheap() {
    // 1-d beam and 2-d plate, each against its own Euler-Bernoulli value
    let mut gaps = Vec::new();
    for &h in &[1.0 / 32.0, 1.0 / 64.0] {
        let p = plate_ratios(h, 48, 4, 8.0, 4.0, 2);
        let b = beam_ratios(h, 32, 2);
        // the beam case in a short mode: Euler-Bernoulli to 1e-6
        assert!(b.iter().all(|r| (r - 1.0).abs() < 1e-6), "beam {b:?}");
        let g: Vec<f64> = p.iter().zip(&b).map(|(a, c)| a - c).collect();
        let t: Vec<f64> = (1..=2).map(|n| timoshenko_ratio(n, h) - 1.0).collect();
        eprintln!("h/l = 1/{}: gap 2d - 1d = {:?}, Timoshenko {:?}", (1.0 / h).round(), g, t);
        gaps.push(g);
    }
    // mode 2: a few tenths of a percent at 1/32, within 30 % of the Timoshenko
    // (kappa = 5/6) drop, and shrinking by at least 2.5x at 1/64
    let t2 = timoshenko_ratio(2, 1.0 / 32.0) - 1.0;
    assert!(gaps[0][1] < -1e-3 && gaps[0][1] > -1e-2, "mode-2 gap {}", gaps[0][1]);
    assert!((gaps[0][1] - t2).abs() < 0.3 * t2.abs(), "mode-2 gap {} vs Timoshenko {t2}", gaps[0][1]);
    assert!(gaps[1][1].abs() < gaps[0][1].abs() / 2.5, "{:?}", gaps);
}

#[test]
fn timoshenko_reference_limits() {
    // thin limit -> Euler-Bernoulli; thickness effect grows like (b h/l)^2
    for n in 1..=4 {
        let r = timoshenko_ratio(n, 1e-4);
        assert!((r - 1.0).abs() < 1e-6, "mode {n}: {r}");
    }
    let d32 = 1.0 - timoshenko_ratio(2, 1.0 / 32.0);
    let d64 = 1.0 - timoshenko_ratio(2, 1.0 / 64.0);
    assert!(d32 > 1e-3 && d32 < 1e-2 && (d32 / d64 - 4.0).abs() < 0.2, "{d32} {d64}");
}

// ---------------------------------------------------------------------------
// Studies (ignored by default)

#[test]
#[ignore]
fn study_mesh_convergence() {
    let h = 1.0 / 32.0;
    let mut all: Vec<Vec<f64>> = Vec::new();
    for &(nx, ny, g, gy) in &[
        (16, 2, 4.0, 1.0),
        (40, 2, 4.0, 1.0),
        (48, 4, 8.0, 4.0),
        (64, 4, 16.0, 4.0),
        (96, 8, 16.0, 8.0),
        (160, 8, 16.0, 8.0),
        (320, 16, 64.0, 16.0),
        (480, 24, 64.0, 16.0),
    ] {
        let t = std::time::Instant::now();
        let p = plate_ratios(h, nx, ny, g, gy, 4);
        eprintln!("{nx:>4} x {ny:>2}, g {g:>4}, gy {gy:>4}: {:?}  ({:.2} s)", p, t.elapsed().as_secs_f64());
        all.push(p);
    }
    // converged: the two finest meshes agree to 5e-6 in every mode, ten times
    // closer than the coarsest is to the finest
    let (n, last) = (all.len(), all.last().unwrap());
    for k in 0..4 {
        let d_last = (last[k] - all[n - 2][k]).abs();
        let d_first = (last[k] - all[0][k]).abs();
        assert!(d_last < 5e-6 && d_first > 10.0 * d_last, "mode {}: {d_first:.2e} then {d_last:.2e}", k + 1);
    }
}

#[test]
#[ignore]
fn study_thickness_gap() {
    // meshes A (320 x 8), B (640 x 8), C (320 x 16); x-grading 32, y-grading 8.
    // B is reported; max(|B - A|, |C - A|) estimates its discretisation error.
    let mut rows: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    for &inv in &[32.0, 64.0, 128.0] {
        let h = 1.0 / inv;
        let a = plate_ratios(h, 320, 8, 32.0, 8.0, 4);
        let bm = plate_ratios(h, 640, 8, 32.0, 8.0, 4);
        let c = plate_ratios(h, 320, 16, 32.0, 8.0, 4);
        let beam = beam_ratios(h, 64, 4);
        let beam2 = beam_ratios(h, 128, 4);
        eprintln!("h/l = 1/{inv}:");
        let mut row = Vec::new();
        for n in 0..4 {
            let err = (bm[n] - a[n]).abs().max((c[n] - a[n]).abs()) + (beam2[n] - beam[n]).abs();
            let t = timoshenko_ratio(n + 1, h) - 1.0;
            row.push((bm[n] - beam2[n], bm[n] - 1.0 - t, err));
            eprintln!(
                "  mode {}: 2d {:.7}  1d {:.9}  gap {:+.4e} (+-{:.1e})  Timoshenko(5/6) {:+.4e}  2d - Timoshenko {:+.4e}",
                n + 1,
                bm[n],
                beam2[n],
                bm[n] - beam2[n],
                err,
                t,
                bm[n] - 1.0 - t
            );
        }
        rows.push(row);
    }
    // the 2-d / 1-d gap is resolved (larger than its discretisation error) and,
    // for the bending modes 2-4, shrinks about fourfold (> 3.5) per halving of h; the
    // 2-d plate stays within 2e-3 of Timoshenko (shear factor 5/6), and that
    // difference roughly halves with h (the root-stiffening term, order h)
    for n in 1..4 {
        for w in rows.windows(2) {
            assert!(w[1][n].0.abs() < w[0][n].0.abs() / 3.5, "mode {}: gap {:.3e} then {:.3e}", n + 1, w[0][n].0, w[1][n].0);
        }
    }
    for (i, r) in rows.iter().enumerate() {
        for (n, &(gap, dt, err)) in r.iter().enumerate() {
            assert!(dt.abs() < 2e-3, "h index {i}, mode {}: 2d - Timoshenko {dt:.2e}", n + 1);
            if n > 0 {
                assert!(gap.abs() > 5.0 * err, "h index {i}, mode {}: gap {gap:.2e} not resolved (+- {err:.1e})", n + 1);
            }
        }
    }
    for w in rows.windows(2) {
        for n in 0..4 {
            assert!(w[1][n].1.abs() < 0.6 * w[0][n].1.abs(), "mode {}: 2d - Timoshenko {:.2e} then {:.2e}", n + 1, w[0][n].1, w[1][n].1);
        }
    }
}

fn plate_ratios_mesh(h: f64, mesh: PlateMesh, nmax: usize) -> Vec<f64> {
    let case = solid_case(&["load.kind=\"none\""]);
    let mut m = Solid2d::new(params(h), mesh).unwrap();
    ratios(&eigen(&mut m, &case).unwrap(), nmax)
}

#[test]
#[ignore]
fn study_mesh_xy_grading() {
    let h = 1.0 / 32.0;
    let mut all: Vec<Vec<f64>> = Vec::new();
    for &(nx, ny, gx, gy) in &[
        (64, 2, 16.0, 1.0),
        (64, 2, 16.0, 3.0),
        (64, 3, 16.0, 4.0),
        (96, 3, 32.0, 4.0),
        (96, 4, 32.0, 8.0),
        (160, 4, 64.0, 8.0),
        (160, 6, 64.0, 16.0),
        (320, 8, 64.0, 16.0),
    ] {
        let t = std::time::Instant::now();
        let p = plate_ratios_mesh(h, mesh_xy(h, nx, ny, gx, gy), 4);
        eprintln!("{nx:>4} x 2*{ny:>2}, gx {gx:>4} gy {gy:>4}: {:?}  ({:.2} s)", p, t.elapsed().as_secs_f64());
        all.push(p);
    }
    // every mesh within 5e-4 of the finest; grading across the thickness helps
    // at a fixed mesh (64 x 2*2: gy = 3 closer to the finest than gy = 1)
    let fine = all.last().unwrap().clone();
    for p in &all {
        for k in 0..4 {
            assert!((p[k] - fine[k]).abs() < 5e-4, "mode {}: {} against {}", k + 1, p[k], fine[k]);
        }
    }
    for k in 0..4 {
        assert!((all[1][k] - fine[k]).abs() < (all[0][k] - fine[k]).abs(), "mode {}: y-grading did not help", k + 1);
    }
}

fn params(h: f64) -> Solid2dParams {
    Solid2dParams { length: 1.0, thickness: h, poisson: 0.3333, lambda_sq: 1.0, law: Constitutive::Svk, n_gauss: 3 }
}

fn mesh_xy(h: f64, nx: usize, ny: usize, gx: f64, gy: f64) -> PlateMesh {
    let xs = velum::mesh::grading::graded(0.0, 1.0, nx, gx, velum::mesh::grading::Fine::Start);
    // symmetric grading towards both faces
    let half = velum::mesh::grading::graded(0.0, 0.5 * h, ny, gy, velum::mesh::grading::Fine::End);
    let mut ys: Vec<f64> = half.iter().rev().map(|y| -y).collect();
    ys.extend(half.iter().skip(1));
    PlateMesh::from_stations(&xs, &ys).unwrap()
}

// ---------------------------------------------------------------------------
// Statics

/// Centreline tip deflection under a small uniform top-face load vs q l^4/(8B).
#[test]
fn static_uniform_load_tip_deflection_vs_beam_theory() {
    let case = solid_case(&["load.kind=\"uniform\"", "load.value=1e-4", "load.increments=1", "newton.tol=1e-30"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let eb = 1e-4 / 8.0; // q l^4/(8B) with q = value B/l^3, l = 1
    let h: f64 = 1.0 / 32.0;
    let nu: f64 = 0.3333;
    // Timoshenko shear deflection q l^2/(2 kappa G A), relative to EB: (2/3)(h/l)^2/(kappa (1 - nu))
    let shear = (2.0 / 3.0) * h * h / (5.0 / 6.0 * (1.0 - nu));
    let rel = st.tip_deflection[1] / eb - 1.0;
    eprintln!(
        "uniform load: tip deflection {:.6e}, q l^4/(8B) = {eb:.6e}, relative difference {rel:.3e} (Timoshenko shear term {shear:.3e})",
        st.tip_deflection[1]
    );
    assert!(rel.abs() < 3e-3, "relative error {rel}");
}

/// Max relative errors (S11, S12, S22) against the St Venant solution for x >= xmin,
/// sampled at the points `pts` (parametric) of every element.
fn st_venant_errors(sets: &[&str], pts: &[f64], xmins: &[f64]) -> (Vec<[f64; 3]>, f64) {
    let mut v = vec!["load.kind=\"tip\"", "load.value=1e-4", "load.increments=1", "newton.tol=1e-30"];
    v.extend_from_slice(sets);
    let case = solid_case(&v);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let raw = m.raw(&st.state);
    let (l, h) = (m.params.length, m.params.thickness);
    let p = 1e-4 * m.params.rigidity() / (l * l);
    let i = h * h * h / 12.0;
    let smax = p * l * 0.5 * h / i;
    let tmax = 1.5 * p / h;
    let mut out = Vec::new();
    for &xmin in xmins {
        let mut err = [0.0f64; 3];
        for e in 0..m.mesh.n_elements() {
            let loc = m.local(&raw, e);
            for &a in pts {
                for &b in pts {
                    let s = m.solid.sample(e, &loc, a, b);
                    let (x, y) = (s.x0[0], s.x0[1]);
                    if x < xmin {
                        continue;
                    }
                    let sxx = -p * (l - x) * y / i;
                    let sxy = p * (0.25 * h * h - y * y) / (2.0 * i);
                    err[0] = err[0].max((s.s[0] - sxx).abs() / smax);
                    err[1] = err[1].max((s.s[2] - sxy).abs() / tmax);
                    err[2] = err[2].max(s.s[1].abs() / smax);
                }
            }
        }
        out.push(err);
    }
    // tip deflection relative to P l^3/(3B)
    (out, st.tip_deflection[1] / (1e-4 / 3.0) - 1.0)
}

const BARLOW: [f64; 2] = [-0.577350269189626, 0.577350269189626];
const GAUSS3: [f64; 3] = [-0.774596669241483, 0.0, 0.774596669241483];

/// Stress field under a parabolic end shear vs the St Venant (Timoshenko-Goodier) solution
/// sigma_xx = -P (l - x) y / I, sigma_xy = P (h^2/4 - y^2)/(2 I), sigma_yy = 0, I = h^3/12,
/// sampled at the 2x2 Gauss (Barlow) points, for x >= 4 h.
#[test]
fn st_venant_end_shear_stress_field() {
    let h = 1.0 / 32.0;
    // shipped mesh: bending stress; the shear stress of slender Q9 elements is poor (dx/h ~ 1.6 at the tip)
    let (e, tip) = st_venant_errors(&[], &BARLOW, &[4.0 * h]);
    eprintln!(
        "St Venant, shipped mesh, x >= 4h, Barlow points: S11 {:.3e}, S12 {:.3e}, S22 {:.3e}; tip/(P l^3/3B) - 1 = {tip:.3e}",
        e[0][0], e[0][1], e[0][2]
    );
    assert!(e[0][0] < 5e-3, "{e:?}");
    // a mesh with dx = h/2 resolves the shear stress too
    let (e, _) = st_venant_errors(&["mesh.nx=64", "mesh.grading=1.0", "mesh.ny=4", "mesh.grading_y=1.0"], &BARLOW, &[4.0 * h]);
    eprintln!("St Venant, 64 x 4 uniform, x >= 4h, Barlow points: S11 {:.3e}, S12 {:.3e}, S22 {:.3e}", e[0][0], e[0][1], e[0][2]);
    assert!(e[0][0] < 2e-3 && e[0][1] < 2e-2 && e[0][2] < 2e-3, "{e:?}");
}

#[test]
#[ignore]
fn study_st_venant() {
    let h = 1.0 / 32.0;
    let mut results = Vec::new();
    let xm = [1.0 * h, 2.0 * h, 4.0 * h, 8.0 * h];
    for sets in [
        vec![],
        vec!["mesh.nx=64", "mesh.grading=1.0", "mesh.ny=4", "mesh.grading_y=1.0"],
        vec!["mesh.nx=128", "mesh.grading=1.0", "mesh.ny=4", "mesh.grading_y=1.0"],
        vec!["mesh.nx=128", "mesh.grading=4.0", "mesh.ny=8", "mesh.grading_y=4.0"],
    ] {
        for (name, pts) in [("Barlow 2x2", &BARLOW[..]), ("Gauss 3x3", &GAUSS3[..])] {
            let (e, tip) = st_venant_errors(&sets, pts, &xm);
            eprintln!("{sets:?} {name}: tip {tip:.3e}");
            for (x, r) in xm.iter().zip(&e) {
                eprintln!("   x >= {:.0} h: S11 {:.3e}, S12 {:.3e}, S22 {:.3e}", x / h, r[0], r[1], r[2]);
            }
            results.push((name, e, tip));
        }
    }
    // every mesh: tip deflection within 1.5e-3 of beam theory; the refined meshes
    // (the last three) at the Barlow points and two thicknesses from the clamp:
    // all three stress components within 5e-4 of St Venant
    for (name, e, tip) in &results {
        assert!(tip.abs() < 1.5e-3, "{name}: tip error {tip}");
        let _ = e;
    }
    for (name, e, _) in results.iter().skip(2).step_by(2) {
        assert!(e[1].iter().all(|v| *v < 5e-4), "{name}: stresses at x >= 2h {:?}", e[1]);
    }
}

/// Large deflection under a dead tip load vs the inextensible elastica (alpha = P l^2/B = 2).
#[test]
fn large_tip_load_vs_elastica() {
    let case = solid_case(&["load.kind=\"tip\"", "load.value=2.0", "load.increments=6"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let (_, d, xt) = velum::analysis::reference::elastica_tip_load(2.0);
    eprintln!("alpha = 2: tip deflection {:.6} (elastica {d:.6}), tip x {:.6} (elastica {xt:.6})", st.tip_deflection[1], st.tip[0]);
    assert!((st.tip_deflection[1] / d - 1.0).abs() < 5e-3);
    assert!((st.tip[0] / xt - 1.0).abs() < 5e-3);
}

// ---------------------------------------------------------------------------
// Laws, embedding, output

#[test]
fn laws_share_the_linearisation() {
    let a = plate_ratios(1.0 / 32.0, 16, 2, 4.0, 1.0, 3);
    let c = solid_case(&[
        "mesh.nx=16",
        "mesh.ny=2",
        "mesh.grading=4.0",
        "mesh.grading_y=1.0",
        "load.kind=\"none\"",
        "solid.constitutive=\"neo_hookean\"",
    ]);
    let mut m = Solid2d::from_case(&c).unwrap();
    let b = ratios(&eigen(&mut m, &c).unwrap(), 3);
    for n in 0..3 {
        assert!((a[n] - b[n]).abs() < 1e-9, "{a:?} vs {b:?}");
    }
    // ... but not the nonlinear response: the eta0 = 0.2 mode-2 tip differs
    let mut tips = Vec::new();
    for law in ["svk", "neo_hookean"] {
        let l = format!("solid.constitutive=\"{law}\"");
        let c = solid_case(&["mesh.nx=16", "mesh.ny=2", "load.amplitude=0.2", "load.increments=4", &l]);
        let mut m = Solid2d::from_case(&c).unwrap();
        tips.push(steady(&mut m, &c, &quiet()).unwrap().tip_deflection[1]);
    }
    eprintln!("eta0 = 0.2 tip: svk {}, neo-Hookean {}", tips[0], tips[1]);
    assert!(tips[0] != tips[1] && (tips[0] / tips[1] - 1.0).abs() < 0.02);
}

/// The plate embedded at a raw-dof base inside a larger system gives the same
/// residual and matrices (the FSI layout contract).
#[test]
fn plate_embeds_at_any_base() {
    use velum::assembly::{Assembled, Assembler, BlockConn, DofMapBuilder, Offsets, Want};
    use velum::mesh::plate::Face;
    use velum::models::solid2d::{clamp_upstream_face, edge_block, plate_block};
    use velum::system::System;
    let case = solid_case(&["mesh.nx=6", "mesh.ny=2", "load.kind=\"uniform\"", "load.value=3.0"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    m.traction.load_factor = 1.0;
    let base = 7;
    let nraw = base + m.mesh.n_raw() + 3;
    let mut db = DofMapBuilder::new(nraw);
    for a in 0..base {
        db.fix(a, 0.0);
    }
    for a in base + m.mesh.n_raw()..nraw {
        db.fix(a, 0.0);
    }
    clamp_upstream_face(&mut db, &m.mesh, base);
    let mut edges = m.mesh.face_edges(Face::Top);
    edges.extend(m.mesh.face_edges(Face::Tip));
    let blocks: Vec<BlockConn> = vec![plate_block(&m.mesh, base), edge_block(&edges, base)];
    let asm = Assembler::new(db.build().unwrap(), blocks).unwrap();
    let off = Offsets::from_map(&asm.map);
    assert_eq!(asm.n(), m.n_dofs());
    let q: Vec<f64> = m.initial_state().iter().enumerate().map(|(i, v)| v + 1e-3 * ((i as f64) * 0.37).sin()).collect();
    let qd: Vec<f64> = (0..q.len()).map(|i| 1e-2 * ((i as f64) * 0.11).cos()).collect();
    let (mut a1, mut a2) = (Assembled::default(), Assembled::default());
    m.assemble(0.0, &q, &qd, Want::ALL, &mut a1).unwrap();
    asm.assemble(&[&m.solid, &m.traction], &off, &q, &qd, Want::ALL, &mut a2).unwrap();
    let d = a1.r.iter().zip(&a2.r).fold(0.0f64, |x, (a, b)| x.max((a - b).abs()));
    assert!(d < 1e-15, "{d}");
    assert_eq!(a1.k.len(), a2.k.len());
    let dk = a1.k.iter().zip(&a2.k).fold(0.0f64, |x, (a, b)| x.max((a - b).abs()));
    assert!(dk < 1e-12, "{dk}");
    // face lists: corners included, ordered
    let top = m.mesh.top_face();
    assert_eq!(top.len(), 2 * 6 + 1);
    assert_eq!(m.mesh.tip_face().first(), m.mesh.bottom_face().last());
    assert_eq!(m.mesh.tip_face().last(), top.last());
}

#[test]
fn vtk_output_of_a_deformed_plate() {
    let case = solid_case(&["mesh.nx=8", "mesh.ny=2", "load.amplitude=0.1"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let dir = std::env::temp_dir().join(format!("velum_solid2d_vtk_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plate.vtu");
    m.vtk(&st.state).unwrap().expect("the 2-d plate has VTK output").write(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(&format!("NumberOfPoints=\"{}\" NumberOfCells=\"{}\"", m.mesh.n_nodes(), m.mesh.n_elements())));
    for name in ["displacement", "cauchy_xx", "axial_stress", "pk2_11", "von_mises"] {
        assert!(text.contains(&format!("Name=\"{name}\"")), "{name}");
    }
    let types = &text[text.find("Name=\"types\"").unwrap()..];
    let types = &types[types.find('>').unwrap() + 1..types.find("</DataArray>").unwrap()];
    assert_eq!(types.split_whitespace().filter(|t| *t == "28").count(), m.mesh.n_elements());
    // the tip displacement written equals the model's tip deflection at the tip-face midpoint node
    let g = m.vtk_grid(&st.state).unwrap();
    let tipnode = m.mesh.tip_face()[m.mesh.tip_face().len() / 2];
    let (_, f) = g.point_data.iter().find(|(n, _)| n == "displacement").unwrap();
    if let velum::io::vtk::Field::Vector(v) = f {
        assert!((v[tipnode][1] - st.tip_deflection[1]).abs() < 1e-14);
    } else {
        panic!("displacement is a vector");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Mode-2 static tip vs amplitude: load per deformed vs per undeformed top-face length.
#[test]
#[ignore]
fn study_mode_load_measure() {
    use velum::physics::solid2d::EdgeLoadKind;
    for &a in &[0.0001, 0.01, 0.02, 0.04] {
        let am = format!("load.amplitude={a}");
        let mut tips = Vec::new();
        for kind in [EdgeLoadKind::PerDeformedLength, EdgeLoadKind::PerUndeformedLength] {
            let case = solid_case(&[&am]);
            let mut m = Solid2d::from_case(&case).unwrap();
            for e in 0..m.n_top_edges {
                m.traction.edges[e].kind = kind;
            }
            tips.push(steady(&mut m, &case, &quiet()).unwrap().tip_deflection[1] / a);
        }
        let bc = beam_case(&[&am]);
        let mut b = Beam1d::from_case(&bc).unwrap();
        let tb = steady(&mut b, &bc, &quiet()).unwrap().tip_deflection[1] / a;
        eprintln!("eta0 {a}: tip/eta0: 2-d per deformed {:.6}, per undeformed {:.6}; beam {:.6}", tips[0], tips[1], tb);
        if a < 1e-3 {
            // linear limit: both load measures give the linear tip (the 2-d plate within its 1e-3 thickness gap)
            assert!((tips[0] - 1.0).abs() < 2e-3 && (tips[1] - 1.0).abs() < 2e-3 && (tb - 1.0).abs() < 1e-5, "{tips:?} {tb}");
        } else {
            // a follower-like load per deformed length bends more than the dead load per undeformed length
            assert!(tips[0] > tips[1], "eta0 {a}: {tips:?}");
        }
    }
}

/// A thin plate (h/l = 1/256, 384 x 4 elements) under a large tip load
/// (P l^2 / B = 10) converges with the case's default increments and Newton
/// settings (relative residual test, halved increments where Newton fails),
/// and lands on the inextensible elastica (the stricter-tolerance comparison:
/// `thin_plate_state_is_converged`, ignored).
#[test]
fn thin_plate_under_a_large_tip_load_converges_to_the_elastica() {
    let sets = ["solid.thickness=0.00390625", "mesh.nx=384", "load.kind=\"tip\"", "load.value=10"];
    let case = solid_case(&sets);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let (_, d, xt) = velum::analysis::reference::elastica_tip_load(10.0);
    println!(
        "alpha = 10, h/l = 1/256: tip deflection {:.6} (elastica {d:.6}), tip x {:.6} (elastica {xt:.6}), {} increments, {} halvings",
        st.tip_deflection[1],
        st.tip[0],
        st.increments.len(),
        st.halvings
    );
    assert!((st.tip_deflection[1] / d - 1.0).abs() < 2e-3, "deflection {} against {d}", st.tip_deflection[1]);
    assert!((st.tip[0] / xt - 1.0).abs() < 2e-3, "tip x {} against {xt}", st.tip[0]);
}

/// The thin plate's state of the default settings is converged: a stricter
/// Newton tolerance moves the tip by less than 1e-7 (cargo test --release --test
/// solid2d thin_plate_state_is_converged -- --ignored).
#[test]
#[ignore]
fn thin_plate_state_is_converged() {
    let sets = ["solid.thickness=0.00390625", "mesh.nx=384", "load.kind=\"tip\"", "load.value=10"];
    let case = solid_case(&sets);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &quiet()).unwrap();
    let mut strict: Vec<&str> = sets.to_vec();
    strict.push("newton.tol=1e-14");
    let case2 = solid_case(&strict);
    let mut m2 = Solid2d::from_case(&case2).unwrap();
    let st2 = steady(&mut m2, &case2, &quiet()).unwrap();
    assert!((st2.tip_deflection[1] - st.tip_deflection[1]).abs() < 1e-7, "{} against {}", st2.tip_deflection[1], st.tip_deflection[1]);
}
