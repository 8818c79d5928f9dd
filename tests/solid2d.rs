//! Tests of the 2-d plate in vacuo (issue 3). Fast tests run by default
//! (`cargo test --release --test solid2d`); the heavier studies are
//! `#[ignore]`d and print their tables:
//!
//!   cargo test --release --test solid2d -- --ignored --nocapture --test-threads=1
//!
//! (study_thickness_gap: 1-d/2-d frequency gaps at h/l = 1/32, 1/64, 1/128 on
//! refined meshes; study_mesh_convergence; study_timings).

use velum::case::Case;
use velum::commands::invacuo::{eigen, run, steady, EigenResult};
use velum::mesh::plate::PlateMesh;
use velum::models::beam1d::Beam1d;
use velum::models::solid2d::{timoshenko_cantilever_omega, Solid2d, Solid2dParams};
use velum::output::Progress;
use velum::physics::loads::cantilever_root;
use velum::case::Constitutive;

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

fn quiet() -> Progress { Progress::new(true, 0, "") }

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
        // a moderately large perturbation (strains ~ 0.3): both matrices exact to FD accuracy
        let (r, _) = velum::commands::check::check_invacuo(&case, 1e-6, 0.005).unwrap();
        eprintln!("{law}: perturb 0.005: K {:.2e}, C {:.2e}", r.worst_jacobian, r.worst_mass);
        assert!(r.worst_jacobian < 1e-5 && r.worst_mass < 1e-5, "{law}: {:?}", r.blocks);
    }
    // the CLI default (perturbation 0.05, elements inverted): K exact; the C
    // error is round-off of the O(100) residual against O(1e-4) mass entries
    let case = solid_case(&["mesh.nx=4", "mesh.ny=2"]);
    let (r, _) = velum::commands::check::check_invacuo(&case, 1e-6, 0.05).unwrap();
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
    assert!(res.eigenvalues.iter().any(|p| p.kind == "axial" && p.im > 0.0));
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
        let g: Vec<f64> = p.iter().zip(&b).map(|(a, c)| a - c).collect();
        let t: Vec<f64> = (1..=2).map(|n| timoshenko_ratio(n, h) - 1.0).collect();
        eprintln!("h/l = 1/{}: gap 2d - 1d = {:?}, Timoshenko {:?}", (1.0 / h).round(), g, t);
        gaps.push(g);
    }
    // mode 2: a few tenths of a percent at 1/32, shrinking by at least 2.5x at 1/64
    assert!(gaps[0][1] < -1e-3 && gaps[0][1] > -1e-2, "mode-2 gap {}", gaps[0][1]);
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
    for &(nx, ny, g, gy) in &[(16, 2, 4.0, 1.0), (40, 2, 4.0, 1.0), (48, 4, 8.0, 4.0), (64, 4, 16.0, 4.0), (96, 8, 16.0, 8.0), (160, 8, 16.0, 8.0), (320, 16, 64.0, 16.0), (480, 24, 64.0, 16.0)] {
        let t = std::time::Instant::now();
        let p = plate_ratios(h, nx, ny, g, gy, 4);
        eprintln!("{nx:>4} x {ny:>2}, g {g:>4}, gy {gy:>4}: {:?}  ({:.2} s)", p, t.elapsed().as_secs_f64());
    }
}

#[test]
#[ignore]
fn study_thickness_gap() {
    // x-grading scaled so that the clamp elements shrink with h (dx_min ~ h/12 .. h/25)
    for &(inv, nx, ny, g) in &[(32.0, 160, 8, 32.0), (32.0, 320, 16, 32.0), (64.0, 160, 8, 64.0), (64.0, 320, 16, 64.0), (128.0, 160, 8, 128.0), (128.0, 320, 16, 128.0)] {
        let h = 1.0 / inv;
        let p = plate_ratios(h, nx, ny, g, 8.0, 4);
        let b = beam_ratios(h, 64, 4);
        let gap: Vec<f64> = p.iter().zip(&b).map(|(a, c)| a - c).collect();
        let t: Vec<f64> = (1..=4).map(|n| timoshenko_ratio(n, h) - 1.0).collect();
        eprintln!("h/l = 1/{inv} ({nx}x{ny}, g {g}): 2d {:?}\n   1d {:?}\n   gap {:?}\n   Timoshenko(5/6) {:?}", p, b, gap, t);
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
    for &(nx, ny, gx, gy) in &[(64, 2, 16.0, 1.0), (64, 2, 16.0, 3.0), (64, 3, 16.0, 4.0), (96, 3, 32.0, 4.0), (96, 4, 32.0, 8.0), (160, 4, 64.0, 8.0), (160, 6, 64.0, 16.0), (320, 8, 64.0, 16.0)] {
        let t = std::time::Instant::now();
        let p = plate_ratios_mesh(h, mesh_xy(h, nx, ny, gx, gy), 4);
        eprintln!("{nx:>4} x 2*{ny:>2}, gx {gx:>4} gy {gy:>4}: {:?}  ({:.2} s)", p, t.elapsed().as_secs_f64());
    }
}

fn params(h: f64) -> Solid2dParams {
    Solid2dParams { length: 1.0, thickness: h, poisson: 0.3333, lambda_sq: 1.0, law: Constitutive::Svk, n_gauss: 3 }
}

fn mesh_xy(h: f64, nx: usize, ny: usize, gx: f64, gy: f64) -> PlateMesh {
    let xs = velum::mesh::line::graded_nodes(0.0, 1.0, nx, gx, true);
    // symmetric grading towards both faces
    let half = velum::mesh::line::graded_nodes(0.0, 0.5 * h, ny, gy, false);
    let mut ys: Vec<f64> = half.iter().rev().map(|y| -y).collect();
    ys.extend(half.iter().skip(1));
    PlateMesh::from_stations(&xs, &ys).unwrap()
}
