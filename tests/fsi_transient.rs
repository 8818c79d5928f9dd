//! Transients of the monolithic FSI (issue 5): the checks of the issue as fast
//! tests at mesh level 1, and (ignored, slow) the documented studies whose
//! numbers are in the README:
//!
//!   cargo test --release --test fsi_transient -- --ignored --nocapture --test-threads=1
//!
//! Fast tests: Q = 0 (fsi.traction = false) leaves the plate oscillating freely
//! while the fluid mesh moves, the fluid power is identically 0 and the
//! structure energy constant; with the traction on, the discrete energy
//! balance E(t) - E(0) = int P dt closes and the fluid does positive work on the
//! unstable plate; an eigenvector start reproduces the eigenvalue (mapped
//! through the midpoint rule's amplification factor); the paper start deflects
//! the plate by eta0 and ramps the inflow; the fit flags too few cycles, a
//! changing growth rate and an unresolved growth rate; VTK output is
//! well-formed XML with consistent sizes.

use std::path::Path;
use velum::analysis::fit::fit_damped_sinusoid;
use velum::analysis::window::{fit_window, fit_with_halves};
use velum::case::{Case, TimeScheme};
use velum::io::Silent;
use velum::models::fsi::Fsi;
use velum::solvers::time::discrete_eigenvalue;
use velum::studies::fsi::{run_fsi_with, FsiRun, SnapshotPlan};
use velum::studies::settings::OfCase;

fn case(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn run(c: &Case, every: usize) -> (Fsi, FsiRun) {
    let mut m = Fsi::from_case(c).unwrap();
    let r = run_fsi_with(&mut m, c, &Silent, SnapshotPlan { every, from_time: 0.0 }).unwrap();
    assert!(r.stopped_early.is_none(), "{:?}", r.stopped_early);
    (m, r)
}

/// Largest |tip_y - y_base| over each period-long stretch, first and last.
fn first_last_period_amplitude(r: &FsiRun, period: f64, t_from: f64) -> (f64, f64) {
    let yb = r.tip_base[1];
    let t_end = r.trace.rows.last().unwrap().t;
    let amp = |a: f64, b: f64| r.trace.rows.iter().filter(|x| x.t >= a && x.t <= b).map(|x| (x.tip_y - yb).abs()).fold(0.0f64, f64::max);
    (amp(t_from, t_from + period), amp(t_end - period, t_end))
}

#[test]
fn q0_plate_oscillates_freely_and_moves_the_mesh() {
    // eigenvector start: with Q = 0 the eigenvector is the plate's own mode 2
    let c = case("fig9_Q0.toml", &["mesh.level=1", "fsi.start=base_eigenvector", "fsi.perturbation=1e-3", "time.dt=0.1", "time.steps=72"]);
    let (m, r) = run(&c, 12);
    // the fluid never acts on the plate
    assert!(r.trace.rows.iter().skip(1).all(|x| x.fluid_power == 0.0 || x.fluid_power.is_nan()), "fluid power not zero");
    assert_eq!(r.fluid_work_total, 0.0);
    // structure energy constant (midpoint; the SVK energy is not quadratic: drift O(dt^2 amplitude^2))
    let drift = (r.structure_energy_final - r.structure_energy_initial).abs() / r.structure_energy_initial;
    assert!(drift < 1e-3, "energy drift {drift}"); // measured 3.4e-4 (dt = 0.1, tip amplitude 1e-3 H; 7e-8 at 1e-5 H)
                                                   // neutral: the fitted growth rate changes the amplitude by < 0.5 % over 10 periods
    let f = r.fit.as_ref().expect("fit");
    let t = 2.0 * std::f64::consts::PI / f.omega;
    let change = (f.growth_rate * 10.0 * t).exp() - 1.0;
    assert!(change.abs() < 5e-3, "amplitude change over 10 periods {change} (sigma {})", f.growth_rate);
    // and the frequency is the plate's in vacuo (mode 2 of the 2-d plate; midpoint phase error (omega dt)^2/12 = 0.7 %)
    let w2 = m.invacuo_omega(2);
    assert!((f.omega / w2 - 1.0).abs() < 0.02, "omega {} vs in-vacuo {w2}", f.omega);
    let ev = r.start_eigenvalue.unwrap();
    assert!(ev[0].abs() < 1e-8, "Q = 0 eigenvalue not neutral: {ev:?}");
    // the fluid mesh moves with the plate: some fluid node is displaced by a good part of the tip excursion
    let ext = |a: &&(f64, Vec<f64>)| (m.tip(&a.1)[1] - r.tip_base[1]).abs();
    let (tk, qk) = r.snapshots.iter().skip(1).max_by(|a, b| ext(a).total_cmp(&ext(b))).unwrap();
    let fs = m.sample_fields(*tk, qk);
    let moved = fs.pos.iter().zip(&m.mesh.fluid.nodes).map(|(p, x)| (p[1] - x[1]).abs()).fold(0.0f64, f64::max);
    let tip_exc = (m.tip(qk)[1] - r.tip_base[1]).abs();
    assert!(*tk > 0.0 && tip_exc > 5e-4 && moved > 0.5 * tip_exc, "fluid mesh moved {moved}, tip excursion {tip_exc} at t = {tk}");
    // no slip: the fluid on the plate moves with it (largest plate speed over the snapshots)
    let (vmax_plate, vmax_fluid) = r
        .snapshots
        .iter()
        .map(|(t, q)| {
            let f = m.sample_fields(*t, q);
            let vp = f.structure_vel.iter().map(|v| v[1].abs()).fold(0.0f64, f64::max);
            let g = m.mesh.geom;
            let vf = m
                .mesh
                .fluid
                .nodes
                .iter()
                .zip(&f.vel)
                .filter(|(x, _)| (x[0] - g.x_tip).abs() < 1e-9 && x[1] >= g.y_bottom_face - 1e-9 && x[1] <= g.y_top_face + 1e-9)
                .map(|(_, v)| v[1].abs())
                .fold(0.0f64, f64::max);
            (vp, vf)
        })
        .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    assert!(
        vmax_plate > 1e-3 && (vmax_fluid / vmax_plate - 1.0).abs() < 0.2,
        "plate speed {vmax_plate}, fluid speed at the tip {vmax_fluid}"
    );
}

#[test]
fn energy_balance_closes_and_fluid_feeds_the_unstable_plate() {
    let c = case("fsi_solid2d.toml", &["mesh.level=1", "fsi.start=base_mode2", "time.steps=120"]);
    let (_, r) = run(&c, 0);
    // discrete balance of the midpoint rule: E(T) - E(0) = sum P dt (SVK strain energy quartic: O(dt^2) small)
    let de = r.structure_energy_final - r.structure_energy_initial;
    assert!(r.fluid_work_total > 0.0 && de > 0.0, "W {} dE {de}", r.fluid_work_total);
    assert!(
        r.energy_balance_residual.abs() < 1e-4 * r.fluid_work_total,
        "balance residual {} vs work {}",
        r.energy_balance_residual,
        r.fluid_work_total
    );
    // 6 time units after skipping one period: fewer than 3 cycles, so the fit must not be trusted
    let f = r.fit.as_ref().expect("fit");
    assert!(!f.trustworthy && f.reasons.iter().any(|s| s.contains("cycles")), "{:?}", f.reasons);
    // the per-cycle work equals the per-cycle energy change
    let (w, e) = (r.fluid_work_per_cycle.unwrap(), r.structure_energy_change_per_cycle.unwrap());
    assert!(w > 0.0 && ((w - e) / w).abs() < 1e-3, "work per cycle {w}, energy change {e}");
}

#[test]
fn eigenvector_start_reproduces_the_eigenvalue() {
    // beam, level 1, coarse dt: the fitted sigma and omega match the eigenvalue mapped through
    // the midpoint amplification factor (a property of the linearised discrete system)
    let c =
        case("fsi_beam1d.toml", &["mesh.level=1", "fsi.start=base_eigenvector", "fsi.perturbation=1e-4", "time.dt=0.1", "time.steps=100"]);
    let (_, r) = run(&c, 0);
    let ev = r.start_eigenvalue.expect("eigenvalue");
    let d = r.start_eigenvalue_discrete.unwrap();
    let f = r.fit.as_ref().expect("fit");
    assert!(f.trustworthy, "{:?}", f.reasons);
    assert!(ev[0] > 0.05, "reference beam should flutter: {ev:?}");
    assert!(
        (f.growth_rate - d[0]).abs() < 2e-3 && (f.omega - d[1]).abs() < 2e-3,
        "fit {} {} vs discrete eigenvalue {d:?} (continuous {ev:?})",
        f.growth_rate,
        f.omega
    );
    // the mapping itself: midpoint lowers sigma by ~ omega^2 dt^2/4, omega by ~ omega^2 dt^2/12
    let w = ev[1];
    assert!(
        (d[0] / ev[0] - (1.0 - w * w * 0.01 / 4.0)).abs() < 2e-3 && (d[1] / ev[1] - (1.0 - w * w * 0.01 / 12.0)).abs() < 5e-4,
        "{d:?} {ev:?}"
    );
}

#[test]
fn paper_start_deflects_by_eta0_and_ramps_the_inflow() {
    for name in ["fsi_beam1d.toml", "fsi_solid2d.toml"] {
        let c = case(name, &["mesh.level=1", "fsi.start=paper", "time.ramp_steps=4", "time.steps=6"]);
        let (m, r) = run(&c, 1);
        let eta = c.load.amplitude;
        let dy = r.tip_initial[1] - r.tip_base[1];
        // linear theory gives eta0 (the 2-d plate with the Euler-Bernoulli load: within 5 %)
        assert!((dy / eta - 1.0).abs() < 0.05, "{name}: initial tip deflection {dy} vs eta0 {eta}");
        // fluid at rest at t = 0, full Poiseuille inflow after the ramp: in each
        // inlet [a, b], u = 6 U (y - a)(b - y)/(b - a)^2 (peak 1.5 U), at every inlet node
        let ch = c.channel.as_ref().unwrap();
        let (yb, yt) = (ch.y0 - 0.5 * ch.thickness, ch.y0 + 0.5 * ch.thickness);
        let poiseuille = |y: f64| {
            let (a, b) = if y <= yb {
                (0.0, yb)
            } else if y >= yt {
                (yt, ch.height)
            } else {
                return 0.0;
            };
            6.0 * (y - a) * (b - y) / ((b - a) * (b - a))
        };
        let inflow_error = |t: f64, q: &[f64]| {
            let f = m.sample_fields(t, q);
            f.pos.iter().zip(&f.vel).filter(|(p, _)| p[0] < 1e-9).map(|(p, v)| (v[0] - poiseuille(p[1])).abs()).fold(0.0f64, f64::max)
        };
        let inflow_max = |t: f64, q: &[f64]| {
            let f = m.sample_fields(t, q);
            f.pos.iter().zip(&f.vel).filter(|(p, _)| p[0] < 1e-9).map(|(_, v)| v[0].abs()).fold(0.0f64, f64::max)
        };
        let (t0, q0) = &r.snapshots[0];
        let (t1, q1) = r.snapshots.last().unwrap();
        assert!(inflow_max(*t0, q0) < 1e-12, "{name}: inflow at t = 0");
        assert!(
            *t1 >= 4.0 * c.time.dt && inflow_error(*t1, q1) < 1e-9,
            "{name}: inflow after the ramp off Poiseuille by {}",
            inflow_error(*t1, q1)
        );
        assert!(inflow_max(*t1, q1) > 1.4 && inflow_max(*t1, q1) <= 1.5 + 1e-9, "{name}: peak inflow {}", inflow_max(*t1, q1));
    }
}

/// Synthetic traces: the fit window and the halves check.
#[test]
fn fit_flags_saturation_too_few_cycles_and_noise() {
    let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.01).collect();
    // clean growth: trusted, recovered
    let y: Vec<f64> = t.iter().map(|&t| 0.5 + 1e-3 * (0.09 * t).exp() * (2.7 * t).cos()).collect();
    let (f, _, _, _) = fit_with_halves(&t, &y, 0.5);
    let f = f.unwrap();
    assert!(f.trustworthy && (f.growth_rate - 0.09).abs() < 1e-6, "{f:?}");
    // growth rate halves midway (saturation-like), same waveform: the halves disagree
    let y2: Vec<f64> = t
        .iter()
        .map(|&t| {
            let g = if t < 15.0 { 0.09 * t } else { 1.35 + 0.045 * (t - 15.0) };
            0.5 + 1e-3 * g.exp() * (2.7 * t).cos()
        })
        .collect();
    let (f2, e2, l2, _) = fit_with_halves(&t, &y2, 0.5);
    let f2 = f2.unwrap();
    assert!(!f2.trustworthy, "{f2:?}");
    assert!((e2.unwrap().growth_rate - 0.09).abs() < 5e-3 && (l2.unwrap().growth_rate - 0.045).abs() < 5e-3);
    // two cycles only
    let n = 470;
    let (f3, _, _, _) = fit_with_halves(&t[..n], &y[..n], 0.5);
    let f3 = f3.unwrap();
    assert!(!f3.trustworthy && f3.reasons.iter().any(|s| s.contains("cycles")), "{:?}", f3.reasons);
    // growth rate below the noise: tiny sigma, noisy samples
    let mut seed = 12345u64;
    let mut noise = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let y4: Vec<f64> = t.iter().map(|&t| (1e-4 * t).exp() * (2.7 * t).cos() + 0.2 * noise()).collect();
    let f4 = fit_damped_sinusoid(&t, &y4).unwrap();
    assert!(!f4.trustworthy && f4.reasons.iter().any(|s| s.contains("not resolved")), "{f4:?}");
    // growth by 160x per cycle (10U): no three crossings of the mean, the envelope-normalised fit recovers it
    let t6: Vec<f64> = (0..300).map(|i| i as f64 * 0.05).collect();
    let y6: Vec<f64> = t6.iter().map(|&t| 0.5 + 1e-7 * (0.75 * t).exp() * (0.93 * t + 0.3).cos()).collect();
    assert!(fit_damped_sinusoid(&t6, &y6).is_none());
    let (f6, method) = velum::analysis::window::fit_trace(&t6, &y6, 0.5);
    let f6 = f6.expect("envelope-normalised fit");
    assert!(method.contains("envelope") && (f6.growth_rate - 0.75).abs() < 1e-6 && (f6.omega - 0.93).abs() < 1e-6, "{f6:?}");
    // window: starts after 2 t_ramp + 1 period, ends where a decaying trace reaches the noise
    let y5: Vec<f64> = t.iter().map(|&t| 0.5 + 1e-2 * (-t).exp() * (6.0 * t).cos()).collect();
    let (i0, i1, w) = fit_window(&t, &y5, 0.5, 0.5, 1.0, 1.0);
    let period = 2.0 * std::f64::consts::PI / 6.0;
    assert!((w.t_start - (1.0 + period)).abs() < 0.02, "{w:?}");
    assert!(i1 < t.len() && i1 > i0, "decaying trace must end the window early: {w:?}");
    assert!(w.t_end > 14.0 && w.t_end < 17.5, "{w:?}"); // excursion 1e-6 x its maximum (~1e-3 near t = 2)
                                                        // the BDF2 mapping damps: sigma_dt < sigma for a neutral mode
    let d = discrete_eigenvalue(faer::c64::new(0.0, 2.7), 0.05, TimeScheme::Bdf2, 0.5);
    assert!(d.re < 0.0 && (d.re / (-(2.7f64.powi(4)) * 0.05f64.powi(3) / 4.0) - 1.0).abs() < 0.1, "{d:?}");
    let d = discrete_eigenvalue(faer::c64::new(0.0, 2.7), 0.05, TimeScheme::Midpoint, 0.5);
    assert!(d.re.abs() < 1e-14);
}

/// Minimal XML well-formedness: balanced tags, one root, and the element names.
fn xml_tags(s: &str) -> Result<Vec<String>, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = s;
    let mut roots = 0;
    while let Some(i) = rest.find('<') {
        let j = rest[i..].find('>').ok_or("unterminated tag")? + i;
        let tag = &rest[i + 1..j];
        rest = &rest[j + 1..];
        if tag.starts_with('?') {
            continue;
        }
        if let Some(n) = tag.strip_prefix('/') {
            let top = stack.pop().ok_or(format!("close {n} without open"))?;
            if top != n.trim() {
                return Err(format!("close {n} does not match {top}"));
            }
            continue;
        }
        let name = tag.split_whitespace().next().ok_or("empty tag")?.trim_end_matches('/').to_string();
        if stack.is_empty() {
            roots += 1;
        }
        names.push(name.clone());
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} roots"));
    }
    Ok(names)
}

fn attr(s: &str, key: &str) -> Vec<String> {
    s.match_indices(&format!("{key}=\""))
        .map(|(i, m)| {
            let r = &s[i + m.len()..];
            r[..r.find('"').unwrap()].to_string()
        })
        .collect()
}

#[test]
fn vtk_output_is_valid_xml() {
    for name in ["fsi_solid2d.toml", "fsi_beam1d.toml"] {
        let d = std::env::temp_dir().join(format!("velum-fsi-vtk-{}-{name}", std::process::id()));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_velum"))
            .args([
                "run",
                &format!("cases/{name}"),
                "--set",
                "mesh.level=1",
                "--set",
                "time.steps=4",
                "--set",
                "fsi.start=paper",
                "--set",
                "time.ramp_steps=2",
                "--vtk",
                "--quiet",
                "--out",
            ])
            .arg(&d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let pvd = std::fs::read_to_string(d.join("run.pvd")).unwrap();
        let tags = xml_tags(&pvd).unwrap();
        assert_eq!(tags[0], "VTKFile");
        let files = attr(&pvd, "file");
        let parts = attr(&pvd, "part");
        assert!(files.len() >= 4 && parts.iter().any(|p| p == "0") && parts.iter().any(|p| p == "1"), "{files:?} {parts:?}");
        for f in &files {
            let x = std::fs::read_to_string(d.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
            let t = xml_tags(&x).unwrap_or_else(|e| panic!("{f}: {e}"));
            assert!(
                t.contains(&"UnstructuredGrid".to_string()) && t.contains(&"Points".to_string()) && t.contains(&"Cells".to_string()),
                "{f}"
            );
            let np: usize = attr(&x, "NumberOfPoints")[0].parse().unwrap();
            let nc: usize = attr(&x, "NumberOfCells")[0].parse().unwrap();
            assert!(np > 0 && nc > 0);
            // the Points array holds 3 np numbers
            let pa = x.split("<Points>").nth(1).unwrap().split("</DataArray>").next().unwrap();
            let body = &pa[pa.find('>').unwrap() + 1..];
            assert_eq!(body.split_whitespace().count(), 3 * np, "{f}");
            let types = x.split("Name=\"types\"").nth(1).unwrap().split("</DataArray>").next().unwrap();
            assert_eq!(types[types.find('>').unwrap() + 1..].split_whitespace().count(), nc, "{f}");
            assert!(!x.contains("NaN"), "{f}: NaN in output");
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}

// ---------------------------------------------------------------- studies (ignored)

/// Q = 0 over 10 periods with the midpoint rule: amplitude drift (documented in the README).
#[test]
#[ignore]
fn study_q0_ten_periods() {
    for (start, level) in [("base_eigenvector", 1), ("base_eigenvector", 2), ("paper", 1)] {
        let lv = format!("mesh.level={level}");
        let st = format!("fsi.start={start}");
        let c = case("fig9_Q0.toml", &[&lv, &st, "fsi.perturbation=1e-3", "time.dt=0.05", "time.steps=460"]);
        let (m, r) = run(&c, 0);
        let t2 = 2.0 * std::f64::consts::PI / m.invacuo_omega(2);
        let (a0, a1) = first_last_period_amplitude(&r, t2, 2.0 * m.ramp_time);
        let f = r.fit.as_ref().unwrap();
        let drift_fit = (f.growth_rate * 10.0 * 2.0 * std::f64::consts::PI / f.omega).exp() - 1.0;
        let drift_e = (r.structure_energy_final - r.structure_energy_initial) / r.structure_energy_initial;
        println!("Q = 0, start {start}, level {level}: {} unknowns, {:.3} s/step; fit sigma {:.3e} +- {:.1e}, omega {:.5} ({:.4} omega_vac), trusted {} {:?}; \
                  amplitude change over 10 periods from the fit {:.2e}; peak |y| first/last period {:.6e} / {:.6e} (ratio - 1 = {:.2e}); energy drift {:.2e}; fluid work {}",
            r.unknowns, r.seconds_per_step, f.growth_rate, f.growth_rate_stderr, f.omega, f.omega / m.invacuo_omega(2), f.trustworthy, f.reasons, drift_fit, a0, a1, a1 / a0 - 1.0, drift_e, r.fluid_work_total);
        assert_eq!(r.fluid_work_total, 0.0);
        assert!(drift_e.abs() < 1e-3);
        if start == "base_eigenvector" {
            assert!(drift_fit.abs() < 5e-3 && (a1 / a0 - 1.0).abs() < 5e-3, "drift {drift_fit}, peaks {a0} {a1}");
        }
    }
}

/// Growth rate and frequency of the reference (2-d solid, Re = 25.2) against dt,
/// mesh level and scheme, eigenvector start (linear regime), with the eigenvalue
/// at each level; the numbers go to the README table.
#[test]
#[ignore]
fn study_reference_convergence() {
    let levels: Vec<u32> =
        std::env::var("VELUM_STUDY_LEVELS").ok().map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect()).unwrap_or(vec![1, 2]);
    println!("| level | unknowns | scheme | dt | sigma (fit) | omega (fit) | trusted | sigma (eig, dt-mapped) | omega (eig, dt-mapped) | eigenvalue | s/step |");
    let mut by: Vec<(u32, &str, f64, f64)> = Vec::new();
    for &level in &levels {
        for scheme in ["midpoint", "bdf2"] {
            for dt in [0.05, 0.025] {
                let steps = (10.0f64 / dt).round() as usize;
                let sets = [
                    format!("mesh.level={level}"),
                    format!("time.scheme={scheme}"),
                    format!("time.dt={dt}"),
                    format!("time.steps={steps}"),
                    "fsi.start=base_eigenvector".to_string(),
                    "fsi.perturbation=1e-4".to_string(),
                ];
                let s: Vec<&str> = sets.iter().map(|x| x.as_str()).collect();
                let c = case("fsi_solid2d.toml", &s);
                let (_, r) = run(&c, 0);
                let f = r.fit.as_ref().unwrap();
                let e = r.start_eigenvalue.unwrap();
                let d = r.start_eigenvalue_discrete.unwrap();
                println!(
                    "| {level} | {} | {scheme} | {dt} | {:.5} | {:.5} | {} | {:.5} | {:.5} | {:.5} + {:.5}i | {:.3} |",
                    r.unknowns, f.growth_rate, f.omega, f.trustworthy, d[0], d[1], e[0], e[1], r.seconds_per_step
                );
                by.push((level, if scheme == "midpoint" { "m" } else { "b" }, dt, f.growth_rate));
            }
        }
    }
    // halving dt (midpoint) and refining one level change sigma by less than the smallest
    // |sigma| the paper's conclusions rest on ('U, 2H': about 0.036)
    let get = |l: u32, s: &str, dt: f64| by.iter().find(|x| x.0 == l && x.1 == s && x.2 == dt).map(|x| x.3).unwrap();
    for &l in &levels {
        assert!((get(l, "m", 0.05) - get(l, "m", 0.025)).abs() < 0.01);
    }
    for w in levels.windows(2) {
        assert!((get(w[0], "m", 0.025) - get(w[1], "m", 0.025)).abs() < 0.01);
    }
}

/// Every Fig 9 case: transient (eigenvector start, small amplitude) against the
/// eigenvalue, and the paper-start run of the case file itself.
#[test]
#[ignore]
fn study_fig9_cases() {
    let level = std::env::var("VELUM_STUDY_LEVEL").ok().and_then(|s| s.parse::<u32>().ok()).unwrap_or(1);
    // (file, eigenvector-start perturbation, steps of the eigenvector run)
    let cases = [
        ("fig9_U_over_10.toml", 1e-3, 370),
        ("fig9_U.toml", 1e-3, 400),
        ("fig9_2U.toml", 1e-5, 300),
        ("fig9_10U.toml", 1e-7, 300),
        ("fig9_Q0.toml", 1e-3, 450),
        ("fig9_U_2H.toml", 1e-3, 310),
        ("fig9_U_2h.toml", 1e-3, 300),
        ("fig9_U_10rho.toml", 1e-6, 300),
    ];
    println!("| case | Re | eigenvalue (start) | dt-mapped | fit (eigenvector start) | trusted | fit (paper start) | trusted | eigenvalue nearest the paper-start omega | paper-start max tip excursion | stopped |");
    let mut trusted = 0;
    for (file, pert, steps) in cases {
        let lv = format!("mesh.level={level}");
        let p = format!("fsi.perturbation={pert}");
        let st = format!("time.steps={steps}");
        let c = case(file, &[&lv, "fsi.start=base_eigenvector", &p, &st]);
        let mut m = Fsi::from_case(&c).unwrap();
        let r = run_fsi_with(&mut m, &c, &Silent, SnapshotPlan::default()).unwrap();
        // the paper-start run of the case file (VELUM_STUDY_SKIP_PAPER=1: 1 step only; the figure runs print these fits)
        let skip_paper = std::env::var("VELUM_STUDY_SKIP_PAPER").is_ok();
        let c2 = if skip_paper { case(file, &[&lv, "time.steps=1"]) } else { case(file, &[&lv]) };
        let mut m2 = Fsi::from_case(&c2).unwrap();
        let r2 = run_fsi_with(&mut m2, &c2, &Silent, SnapshotPlan::default()).unwrap();
        let e = r.start_eigenvalue.unwrap();
        let d = r.start_eigenvalue_discrete.unwrap();
        let fs = |f: &Option<velum::analysis::fit::Fit>| {
            f.as_ref()
                .map(|f| {
                    (
                        format!("{:.4} + {:.4}i", f.growth_rate, f.omega),
                        if f.trustworthy { "yes".to_string() } else { format!("no: {}", f.reasons.join("; ")) },
                    )
                })
                .unwrap_or(("none".into(), "-".into()))
        };
        // the eigenvector-start transient reproduces its eigenvalue as the time stepper maps it
        if let Some(f) = r.fit.as_ref().filter(|f| f.trustworthy) {
            trusted += 1;
            let rel = (f.growth_rate - d[0]).hypot(f.omega - d[1]) / d[0].hypot(d[1]);
            assert!(rel < 1e-2, "{file}: fit {} + {}i against the dt-mapped eigenvalue {} + {}i", f.growth_rate, f.omega, d[0], d[1]);
        }
        let (a, at) = fs(&r.fit);
        let (b, bt) = fs(&r2.fit);
        // the structural eigenvalue nearest the paper-start run's frequency (the mode its trace shows)
        let w_near = r2.fit.as_ref().map(|f| f.omega).or(if skip_paper { r.fit.as_ref().map(|f| f.omega) } else { None });
        let near = w_near
            .map(|w| {
                let ns = velum::solvers::newton::NewtonSettings::from(&c2.newton);
                let mut m3 = Fsi::from_case(&c2).unwrap();
                let (qb, _) = velum::studies::fsi::steady_base(&mut m3, c2.flow.as_ref().unwrap().re, &ns, &Silent).unwrap();
                let ev = velum::studies::fsi::fsi_eigen(
                    &m3,
                    &qb,
                    &velum::studies::fsi::fsi_shifts(&m3, &c2),
                    &velum::solvers::eigen::EigenSettings::of(&c2),
                )
                .unwrap();
                ev.eigenvalues
                    .iter()
                    .filter(|p| p.converged && p.structure_share >= velum::studies::fsi::STRUCTURAL_SHARE && p.im > 0.0)
                    .min_by(|x, y| (x.im - w).abs().total_cmp(&(y.im - w).abs()))
                    .map(|p| format!("{:.4} + {:.4}i ({})", p.re, p.im, p.label))
                    .unwrap_or("none".into())
            })
            .unwrap_or("-".into());
        println!(
            "| {file} | {} | {:.4} + {:.4}i | {:.4} + {:.4}i | {a} | {at} | {b} | {bt} | {near} | {:.3} | {} |",
            m.params.re,
            e[0],
            e[1],
            d[0],
            d[1],
            r2.tip_excursion_max,
            r2.stopped_early.as_deref().map(|s| &s[..s.len().min(40)]).unwrap_or("no")
        );
    }
    assert!(trusted >= 6, "only {trusted} of 8 eigenvector-start fits trusted");
}

/// The figure code on a short level-1 run (fast; checks the files appear).
#[test]
fn transient_figures_draw_at_level_1() {
    let s = velum::figures::fsi_transient::FigSettings { level: 1, steps_scale: 0.1 };
    let d = std::env::temp_dir().join(format!("velum-fsi-figs-{}", std::process::id()));
    velum::figures::fsi_transient::draw_with("fig8", &d, true, &s).unwrap();
    let png = d.join("fig8_tip_traces.png");
    assert!(std::fs::metadata(&png).map(|m| m.len() > 10_000).unwrap_or(false));
    let svg = std::fs::read_to_string(d.join("fig8_tip_traces.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
    let csv = std::fs::read_to_string(d.join("fig8_tip_traces.csv")).unwrap();
    assert!(csv.lines().count() > 100);
    let _ = std::fs::remove_dir_all(&d);
}
