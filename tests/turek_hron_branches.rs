//! The steady branches of the Turek-Hron FSI3 scene (issue 22): the
//! secant-predictor jump check on synthetic paths, `velum steady` reporting
//! the branch (level 1), and (ignored) the investigation of docs/turek_hron.md
//! "Steady branches of FSI3": continuation in U with the leading eigenvalues at
//! U = 0.5, 1, 1.5, 2 m/s, the flag pushed up and down at U = 2 m/s (gravity
//! homotopy) and released, and the stability of every state found.
//!
//!   cargo test --release --test turek_hron_branches
//!   VELUM_LEVEL=2 cargo test --release --test turek_hron_branches fsi3_branches -- --ignored --nocapture

mod common;

use common::cli::velum_cli;
use std::path::Path;
use velum::case::Case;
use velum::models::turek_hron::TurekHronFsi;
use velum::solvers::continuation::ContinuationSettings;
use velum::solvers::eigen::EigenSettings;
use velum::studies::turek_hron::*;
use velum::system::Parametric;

fn pt(u: f64, uy: f64, lift: f64) -> PathPoint {
    PathPoint { u_mean: u, uy_a: uy, lift }
}

/// A smooth path with growing steps (uy ~ U^2, lift ~ U^2 + U^3) has no jump;
/// the same path with one point moved to another branch has one, at that step.
#[test]
fn jump_check_flags_an_unpredicted_change_and_not_a_smooth_path() {
    let mut u = 0.02;
    let mut h = 0.02;
    let mut smooth = Vec::new();
    while u <= 2.0 {
        smooth.push(pt(u, 4e-4 * u * u, 20.0 * u * u + 5.0 * u * u * u));
        u += h;
        h = (h * 1.5).min(0.08);
    }
    let check = JumpCheck::default();
    let j = continuation_jumps(&smooth, &check);
    assert!(j.is_empty(), "smooth path flagged: {j:?}");
    // the last point on a branch with 6x the deflection and 3x the lift (the level-3 FSI3 symptom)
    let mut jumped = smooth.clone();
    let last = jumped.last_mut().unwrap();
    last.uy_a *= 6.0;
    last.lift *= 3.0;
    let u_last = last.u_mean;
    let j = continuation_jumps(&jumped, &check);
    assert_eq!(j.len(), 2, "{j:?}");
    assert!(j.iter().all(|x| x.u_mean == u_last));
    assert!(j.iter().any(|x| x.quantity == "uy(A)") && j.iter().any(|x| x.quantity == "lift"));
    // a jump in the middle of the path, then smooth again on the new branch: flagged once per quantity
    let mut mid = smooth.clone();
    let k = mid.len() / 2;
    for p in mid.iter_mut().skip(k) {
        p.uy_a += 5e-3;
    }
    let j = continuation_jumps(&mid, &check);
    assert_eq!(j.len(), 1, "{j:?}");
    assert_eq!(j[0].u_mean, mid[k].u_mean);
    assert_eq!(j[0].quantity, "uy(A)");
    let b = BranchReport::of_path(jumped, 0.02, 1e4, &check).unwrap();
    assert!(!b.symmetric && b.deflection_over_thickness > SYMMETRIC_DEFLECTION);
    assert_eq!(b.warnings().len(), 2);
    let b = BranchReport::of_path(smooth.clone(), 0.02, 1e4, &check).unwrap();
    assert!(b.symmetric && b.warnings().is_empty());
    // the same small tip deflection with a lift of half the drag: not symmetric
    let drag = 2.0 * smooth.last().unwrap().lift;
    let b = BranchReport::of_path(smooth, 0.02, drag, &check).unwrap();
    assert!(!b.symmetric && (b.lift_over_drag - 0.5).abs() < 1e-12, "{b:?}");
}

fn load(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `velum steady` of FSI3 at level 1 names the branch in the one-line result
/// and in summary.json (the returned uy(A) and lift, the accepted path).
#[test]
fn cli_steady_of_fsi3_reports_the_branch() {
    let (code, out, s) = velum_cli("steady", &["steady", "cases/turek_hron_fsi3.toml", "--set", "mesh.level=1"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("branch: uy(A) = "), "{out}");
    let r = &s.unwrap()["results"];
    let b = &r["branch"];
    let uy = b["uy_a"].as_f64().unwrap();
    let q = r["quantities"].as_array().unwrap();
    let uy_row = q.iter().find(|x| x["quantity"] == "uy(A)").unwrap()["value"].as_f64().unwrap();
    assert_eq!(uy, uy_row);
    assert!(b["symmetric"].is_boolean() && b["lift"].is_f64());
    let path = b["path"].as_array().unwrap();
    assert!(path.len() >= 3, "{b}");
    assert!((path.last().unwrap()["u_mean"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert!(b["jumps"].is_array());
    // level 1's default steps (0.2 m/s growing to 0.8 m/s) stride over the steady-wake transition
    // near U = 1.8 m/s: the check flags it and the path is re-solved with smaller steps
    let dj = b["default_path_jumps"].as_array().expect("the default path jumps at level 1");
    assert!(!dj.is_empty());
    let refs = b["refinements"].as_array().unwrap();
    assert!(!refs.is_empty() && refs[0]["max_step"].as_f64() == Some(REFINED_STEPS[0]), "{b}");
    assert!(b["path"].as_array().unwrap().len() > 30, "the refined path is returned: {b}");
    // CFD: no branch
    let (code, out, s) = velum_cli("cfd", &["steady", "cases/turek_hron_cfd1.toml", "--set", "mesh.level=1"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(s.unwrap()["results"]["branch"].is_null() && !out.contains("branch:"));
}

fn print_points(tag: &str, pts: &[BranchPoint]) {
    for p in pts {
        println!(
            "{tag}: U {:.3} Re {:.1}: uy(A) {:+.5e} m, ux(A) {:+.4e}, drag {:.3}, lift {:+.3} N/m; leading real {:?}, leading {:?} ({:?} Hz); {:.1} s",
            p.u_mean, p.re_number, p.uy_a, p.ux_a, p.drag, p.lift, p.leading_real, p.leading, p.leading_hz, p.seconds
        );
        println!("{tag}:   eigenvalues {:?}", p.eigenvalues.iter().map(|e| format!("{:+.4}{:+.4}i", e[0], e[1])).collect::<Vec<_>>());
    }
}

fn env_list(name: &str, default: &[f64]) -> Vec<f64> {
    match std::env::var(name) {
        Ok(s) if !s.trim().is_empty() => s.split(',').map(|x| x.trim().parse().unwrap()).collect(),
        _ => default.to_vec(),
    }
}

/// docs/turek_hron.md "Steady branches of FSI3": level from VELUM_LEVEL (default 2);
/// VELUM_MAX_STEP [m/s] the continuation's largest step (default: the steady solve's 0.08);
/// VELUM_EIGEN=0 skips the eigenvalues; VELUM_STATIONS the U [m/s] visited in turn (the
/// state at 2 m/s is kept; a station continuation cannot reach ends the list);
/// VELUM_PUSH the gravities g [m/s^2] of the pushes at U = 2 (each: g, then 0);
/// VELUM_DOWN the U each distinct pushed state is then continued to.
#[test]
#[ignore]
fn fsi3_branches() {
    let level: u32 = std::env::var("VELUM_LEVEL").ok().and_then(|s| s.parse().ok()).unwrap_or(2);
    let max_step: f64 = std::env::var("VELUM_MAX_STEP").ok().and_then(|s| s.parse().ok()).unwrap_or(0.08);
    let eig = std::env::var("VELUM_EIGEN").map(|s| s != "0").unwrap_or(true);
    let stations = env_list("VELUM_STATIONS", &[0.5, 1.0, 1.5, 1.75, 1.9, 1.95, 2.0]);
    let pushes = env_list("VELUM_PUSH", &[-2.0, 2.0]);
    let down = env_list("VELUM_DOWN", &[]);
    let lv = format!("mesh.level={level}");
    let case = load("turek_hron_fsi3.toml", &[&lv, "turek_hron.u_mean=0.02"]);
    let ns = newton_settings();
    let mut m = TurekHronFsi::from_case(&case).unwrap();
    let t0 = std::time::Instant::now();
    let (mut q, _, path0) = solve_fsi_with_path(&mut m, &ns, None).unwrap();
    assert_eq!(path0.len(), 1);
    let cs = ContinuationSettings { initial_step: 0.02_f64.min(max_step), min_step: 1e-6, max_step, grow: 1.5, easy_iterations: 4 };
    let es = EigenSettings { nev: 8, ..Default::default() };
    let shifts = [faer::c64::new(0.0, 0.0), faer::c64::new(0.0, 1.8)];
    let e = if eig { Some((&es, &shifts[..])) } else { None };
    let mut path = path0;
    let mut q2: Option<Vec<f64>> = None;
    for &u in &stations {
        match branch_points(&mut m, &mut q, &[u], &cs, &ns, e) {
            Ok((pts, pp)) => {
                print_points("continuation", &pts);
                path.extend(pp);
                if u == 2.0 {
                    q2 = Some(q.clone());
                }
            }
            Err(err) => {
                println!("continuation to U = {u}: {err} (last converged U = {})", m.params.u_mean);
                break;
            }
        }
    }
    println!("level {level}, {} unknowns, max step {max_step} m/s, {:.1} s", q.len(), t0.elapsed().as_secs_f64());
    for p in &path {
        println!("path: U {:.5} uy(A) {:+.5e} lift {:+.4}", p.u_mean, p.uy_a, p.lift);
    }
    let jumps = continuation_jumps(&path, &JumpCheck::default());
    println!("jumps: {jumps:#?}");
    let Some(q_sym) = q2 else { return };
    let uy_sym = m.displacement_a(&q_sym)[1];
    for &g in &pushes {
        let tag = format!("push g={g}");
        let mut qp = q_sym.clone();
        set_fsi_gravity(&mut m, 0.0);
        m.set_parameter(2.0);
        match gravity_push(&mut m, &mut qp, &[g, 0.0], &ns) {
            Ok(gp) => {
                for r in &gp {
                    println!("{tag}: g {:+.4} uy(A) {:+.5e} lift {:+.4}", r[0], r[1], r[2]);
                }
                let (pp, _) = branch_points(&mut m, &mut qp, &[2.0], &cs, &ns, e).unwrap();
                print_points(&tag, &pp);
                if (pp[0].uy_a - uy_sym).abs() > 1e-4 {
                    println!("{tag}: a second steady state at U = 2 m/s");
                    for &u in &down {
                        match branch_points(&mut m, &mut qp, &[u], &cs, &ns, e) {
                            Ok((pts, _)) => print_points(&format!("{tag} continued"), &pts),
                            Err(err) => {
                                println!("{tag} continued to U = {u}: {err} (last converged U = {})", m.params.u_mean);
                                break;
                            }
                        }
                    }
                }
            }
            Err(err) => println!("{tag}: {err}"),
        }
    }
    set_fsi_gravity(&mut m, 0.0);
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
}
