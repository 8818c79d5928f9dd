//! Where methods fail: each test provokes a known failure of a method and
//! checks that velum reports it (or that the alternative method recovers),
//! with a control case showing the same check passes when the method works.
//! Fast tests use the coarse channel of `velum bench --quick` (a few hundred
//! unknowns) or mesh level 1; heavy demonstrations are #[ignore] (commands in
//! the README, section "Where methods fail").
//!
//! (a) transient fits near neutral stability and after nonlinear saturation
//!     are flagged as not trustworthy; (b) a single far shift misses the
//!     flutter eigenvalue and the multi-shift scan finds it; (c) BDF2 at coarse
//!     dt damps the growth rate by about (omega dt)^4/(4 dt) and shifts the
//!     transient onset, against the implicit midpoint rule and the eigen
//!     onset; (d) on too coarse a mesh the onset is flagged as unconverged by
//!     its level-to-level change; (e) Newton without continuation fails at high
//!     Re and continuation (with step halving) recovers; (f) at large amplitude
//!     the linear growth prediction overestimates the nonlinear transient.

use faer::c64;
use velum::analysis::extrapolation::interpolated_zero;
use velum::analysis::fit::fit_damped_sinusoid;
use velum::bench::{build_fsi, tiny_opts, MeshChoice};
use velum::case::{Case, TimeScheme};
use velum::io::Silent;
use velum::models::fsi::Fsi;
use velum::physics::loads::{cantilever_mode, cantilever_mode_slope};
use velum::solvers::continuation::{continue_to, ContinuationSettings};
use velum::solvers::eigen::EigenSettings;
use velum::solvers::linear::{SparseLu, SymbolicFactor};
use velum::solvers::newton::{self, NewtonSettings};
use velum::solvers::time::{SteadyProblem, Stepper};
use velum::studies::fsi::{fsi_eigen, fsi_shifts, steady_base, track_fsi, STRUCTURAL_SHARE};
use velum::studies::settings::OfCase;
use velum::studies::validation::{level_change_flags, onset_at_level_opts, OnsetLevel, ONSET_CHANGE_TOL};
use velum::system::System;

const BEAM: &str = "cases/fsi_beam1d.toml";

fn quiet() -> Silent {
    Silent
}

fn case(sets: &[String]) -> Case {
    Case::load(std::path::Path::new(BEAM), sets).unwrap()
}

/// The coarse beam-in-channel model (243 unknowns) at Re.
fn tiny(re: f64) -> (Case, Fsi) {
    let c = case(&["mesh.level=1".into(), format!("flow.re={re}")]);
    let m = build_fsi(&c, MeshChoice::Tiny).unwrap();
    (c, m)
}

/// Tip trace y(t) of a midpoint/BDF2 transient from the base state plus a
/// mode-2 deflection of `amp` (H), `periods` periods of the in-vacuo mode 2 at
/// `per_period` steps each; stops early (returning what it has) if a step fails.
fn transient(
    m: &mut Fsi,
    c: &Case,
    re: f64,
    scheme: TimeScheme,
    per_period: f64,
    periods: f64,
    amp: f64,
) -> (Vec<f64>, Vec<f64>, f64, bool) {
    let ns = NewtonSettings::from(&c.newton);
    let (qb, _) = steady_base(m, re, &ns, &quiet()).unwrap();
    let (l, _) = m.plate_dims();
    let dq = m.structure_displacement(|xi| (cantilever_mode(2, xi, l), cantilever_mode_slope(2, xi, l)));
    let mut q: Vec<f64> = qb.iter().zip(&dq).map(|(a, b)| a + amp * b).collect();
    let y0 = m.tip(&qb)[1];
    let period = 2.0 * std::f64::consts::PI / m.invacuo_omega(2);
    let dt = period / per_period;
    let mut st = Stepper::new(&*m, scheme, 0.5, dt, 0.0, ns).unwrap();
    let (mut t, mut y) = (vec![0.0], vec![m.tip(&q)[1] - y0]);
    let mut completed = true;
    for _ in 0..(periods * per_period).round() as usize {
        if st.step(&*m, &mut q).is_err() {
            completed = false;
            break;
        }
        t.push(st.t);
        y.push(m.tip(&q)[1] - y0);
    }
    (t, y, period, completed)
}

/// Samples with t in [a, b).
fn window(t: &[f64], y: &[f64], a: f64, b: f64) -> (Vec<f64>, Vec<f64>) {
    t.iter().zip(y).filter(|(tt, _)| **tt >= a - 1e-12 && **tt < b).map(|(a, b)| (*a, *b)).unzip()
}

/// Deterministic noise in [-1/2, 1/2).
fn noise(i: usize) -> f64 {
    let mut s = (i as u64).wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    s ^= s >> 33;
    s = s.wrapping_mul(0xff51afd7ed558ccd);
    s ^= s >> 33;
    (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

// ---------------------------------------------------------------- (a)

#[test]
fn a_fit_flags_near_neutral_and_saturated_synthetic_signals() {
    let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.01).collect();
    // control: clean growth is trustworthy and exact
    let y: Vec<f64> = t.iter().map(|&t| 1e-3 * (0.12 * t).exp() * (2.6 * t).cos()).collect();
    let f = fit_damped_sinusoid(&t, &y).unwrap();
    assert!(f.trustworthy && (f.growth_rate - 0.12).abs() < 1e-6, "{f:?}");
    // near neutral: sigma = 2e-5 under 5 % measurement noise is not resolved
    let y: Vec<f64> = t.iter().enumerate().map(|(i, &t)| 1e-3 * (2e-5 * t).exp() * (2.6 * t).cos() + 5e-5 * noise(i)).collect();
    let f = fit_damped_sinusoid(&t, &y).unwrap();
    println!(
        "near neutral (synthetic): sigma {:.3e} +- {:.1e}, trustworthy {}, {:?}",
        f.growth_rate, f.growth_rate_stderr, f.trustworthy, f.reasons
    );
    assert!(!f.trustworthy && f.reasons.iter().any(|r| r.contains("not resolved")), "{f:?}");
    // saturation: logistic envelope
    let y: Vec<f64> = t
        .iter()
        .map(|&t| {
            let e = (0.3 * t).exp();
            1e-3 * e / (1.0 + 1e-2 * (e - 1.0)) * (2.6 * t).cos()
        })
        .collect();
    let f = fit_damped_sinusoid(&t, &y).unwrap();
    println!("saturating (synthetic): sigma {:.3e}, trustworthy {}, {:?}", f.growth_rate, f.trustworthy, f.reasons);
    assert!(!f.trustworthy && f.reasons.iter().any(|r| r.contains("not exponential")), "{f:?}");
}

#[test]
fn a_fit_flags_real_transients_near_onset_and_after_saturation() {
    // eigen onset of the coarse channel
    let (mut c, mut m) = tiny(6.0);
    c.track.as_mut().unwrap().modes = vec![2];
    let on = track_fsi(&mut m, &c, &quiet()).unwrap().track.onset.unwrap();
    // near neutral: a transient at Re_c (the start excites modes 1 and 3 too)
    let (c, mut m) = tiny(on.p_c);
    let (t, y, period, ok) = transient(&mut m, &c, on.p_c, TimeScheme::Midpoint, 25.0, 4.0, 1e-4);
    assert!(ok);
    let (tw, yw) = window(&t, &y, 0.0, 4.0 * period);
    let f = fit_damped_sinusoid(&tw, &yw).unwrap();
    println!(
        "near onset (velum, Re = {:.4}): sigma {:.3e} +- {:.1e}, trustworthy {}, {:?}",
        on.p_c, f.growth_rate, f.growth_rate_stderr, f.trustworthy, f.reasons
    );
    assert!(!f.trustworthy, "a fit at the onset should not be trusted: {f:?}");
    // control and saturation at Re = 25.2: linear window trustworthy and close
    // to the eigenvalue; the late, saturating window flagged
    let (c, mut m) = tiny(25.2);
    let ns = NewtonSettings::from(&c.newton);
    let (qb, _) = steady_base(&mut m, 25.2, &ns, &quiet()).unwrap();
    let e = fsi_eigen(&m, &qb, &[c64::new(0.0, m.invacuo_omega(2))], &EigenSettings::default()).unwrap().flutter.unwrap();
    let (t, y, period, _) = transient(&mut m, &c, 25.2, TimeScheme::Midpoint, 25.0, 16.0, 1e-3);
    let (tl, yl) = window(&t, &y, 2.0 * period, 8.0 * period);
    let fl = fit_damped_sinusoid(&tl, &yl).unwrap();
    let (ts, ys) = window(&t, &y, 9.0 * period, 16.0 * period);
    let fs = fit_damped_sinusoid(&ts, &ys).unwrap();
    let amp = ys.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    println!("Re 25.2: eigen sigma {:.4}; linear window sigma {:.4} (trustworthy {}); saturating window (amplitude up to {amp:.3} H) sigma {:.4}, trustworthy {}, {:?}",
        e.re, fl.growth_rate, fl.trustworthy, fs.growth_rate, fs.trustworthy, fs.reasons);
    assert!(fl.trustworthy && (fl.growth_rate - e.re).abs() < 0.05 * e.re, "{fl:?}");
    assert!(amp > 0.1, "the late window should be at large amplitude ({amp})");
    assert!(!fs.trustworthy && fs.reasons.iter().any(|r| r.contains("not exponential")), "{fs:?}");
}

// ---------------------------------------------------------------- (b)

#[test]
fn b_single_far_shift_misses_flutter_mode_multishift_finds_it() {
    let c = case(&["mesh.level=1".into()]);
    let mut m = Fsi::from_case(&c).unwrap();
    let ns = NewtonSettings::from(&c.newton);
    let (q, _) = steady_base(&mut m, 25.2, &ns, &quiet()).unwrap();
    let es = EigenSettings { nev: 4, ..Default::default() };
    let single = fsi_eigen(&m, &q, &[c64::new(0.0, 0.0)], &es).unwrap();
    let multi = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &es).unwrap();
    let f = multi.flutter.clone().expect("the multi-shift scan finds the flutter eigenvalue");
    let found_by_single =
        single.eigenvalues.iter().any(|p| p.converged && (c64::new(p.re, p.im) - c64::new(f.re, f.im)).norm() < 1e-6 * (1.0 + f.im.abs()));
    println!("shift 0 (nev 4): {:?}", single.eigenvalues.iter().map(|p| (p.re, p.im, p.label)).collect::<Vec<_>>());
    println!("multi-shift ({} shifts): flutter {:.6} {:+.6}i ({}), unstable {}", multi.shifts.len(), f.re, f.im, f.label, f.re > 0.0);
    assert!(f.re > 0.0 && f.label.to_string().contains("mode 2"), "Re = 25.2 flutters in mode 2: {f:?}");
    assert!(!found_by_single, "shift 0 alone should miss the flutter eigenvalue");
    // the single far shift also fails to flag the instability: its rightmost converged pair is stable
    let lead = single.leading.as_ref().map(|p| p.re).unwrap_or(f64::NEG_INFINITY);
    assert!(
        lead < 0.0 && single.flutter.as_ref().map(|p| p.structure_share >= STRUCTURAL_SHARE && p.re > 0.0) != Some(true),
        "shift 0 reports stability (leading sigma {lead}) although Re = 25.2 flutters"
    );
}

// ---------------------------------------------------------------- (c)

#[test]
fn c_bdf2_at_coarse_dt_damps_growth_and_shifts_transient_onset() {
    let (mut c, mut m) = tiny(6.0);
    c.track.as_mut().unwrap().modes = vec![2];
    let eig_onset = track_fsi(&mut m, &c, &quiet()).unwrap().track.onset.unwrap().p_c;
    let n = 12.0; // dt = T/12
    let sig = |re: f64, scheme: TimeScheme| {
        let (c, mut m) = tiny(re);
        let (t, y, period, ok) = transient(&mut m, &c, re, scheme, n, 6.0, 1e-4);
        assert!(ok);
        let (tw, yw) = window(&t, &y, 2.0 * period, 6.0 * period + 1e-9);
        let f = fit_damped_sinusoid(&tw, &yw).unwrap();
        (f.growth_rate, f.omega, period / n)
    };
    let res = [18.0, 20.0, 22.0, 25.2];
    let mid: Vec<(f64, f64, f64)> = res.iter().map(|&r| sig(r, TimeScheme::Midpoint)).collect();
    let bdf: Vec<(f64, f64, f64)> = res.iter().map(|&r| sig(r, TimeScheme::Bdf2)).collect();
    let (c, mut m) = tiny(25.2);
    let (q, _) = steady_base(&mut m, 25.2, &NewtonSettings::from(&c.newton), &quiet()).unwrap();
    let e = fsi_eigen(&m, &q, &[c64::new(0.0, m.invacuo_omega(2))], &EigenSettings::default()).unwrap().flutter.unwrap();
    let (sm, sb, dt) = (mid[3].0, bdf[3].0, bdf[3].2);
    let predicted = (e.im * dt).powi(4) / (4.0 * dt);
    println!("Re 25.2, dt = T/12 = {dt:.4}: eigen sigma {:.4}, midpoint {:.4}, BDF2 {:.4}; BDF2 damping {:.4} against (omega dt)^4/(4 dt) = {predicted:.4}", e.re, sm, sb, sm - sb);
    assert!((sm - e.re).abs() < 0.1 * e.re, "midpoint at T/12 keeps the growth rate: {sm} vs {}", e.re);
    assert!(sm - sb > 0.5 * predicted && sm - sb < 1.5 * predicted, "BDF2 damping {} against the predicted {predicted}", sm - sb);
    let zm = interpolated_zero(&res.iter().zip(&mid).map(|(r, s)| (*r, s.0)).collect::<Vec<_>>()).unwrap();
    let zb = interpolated_zero(&res.iter().zip(&bdf).map(|(r, s)| (*r, s.0)).collect::<Vec<_>>()).unwrap();
    println!("transient onset (interpolated growth rates at Re = {res:?}): midpoint {zm:.3}, BDF2 {zb:.3}; eigen onset {eig_onset:.3}");
    assert!((zm - eig_onset).abs() < 0.01 * eig_onset, "midpoint transient onset {zm} against eigen {eig_onset}");
    assert!(zb - eig_onset > 0.05 * eig_onset, "BDF2 at T/12 delays the onset: {zb} against {eig_onset}");
}

// ---------------------------------------------------------------- (d)

#[test]
fn d_coarse_mesh_onset_is_flagged_unconverged() {
    let sets = vec!["track.modes=[2]".to_string()];
    let levels: Vec<OnsetLevel> =
        [1, 2].iter().map(|&l| onset_at_level_opts(&std::path::PathBuf::from(BEAM), &sets, l, Some(tiny_opts())).unwrap()).collect();
    let (ch, converged, why) = level_change_flags(&levels, ONSET_CHANGE_TOL);
    println!("coarse channel: {:?}; changes {ch:?}; {why:?}", levels.iter().map(|l| (l.level, l.unknowns, l.re_c)).collect::<Vec<_>>());
    assert!(!converged && why.as_deref().unwrap_or("").contains("refine the mesh"));
    assert!(ch[1].unwrap() > ONSET_CHANGE_TOL);
    // the same flag passes when the change is small (the reference meshes' 18.6997 -> 18.7296, see README)
    let mk = |level, re_c| OnsetLevel { level, unknowns: 0, re_c, omega_c: 0.0, converged: true, eigen_solves: 0, seconds: 0.0 };
    let (_, ok, none) = level_change_flags(&[mk(1, 18.6997), mk(2, 18.7296)], ONSET_CHANGE_TOL);
    assert!(ok && none.is_none());
    let (_, one, why1) = level_change_flags(&[mk(1, 18.6997)], ONSET_CHANGE_TOL);
    assert!(!one && why1.is_some(), "a single level cannot be judged converged");
}

/// Positive control on the reference meshes (levels 1 and 2, about 50 s).
#[test]
#[ignore]
fn d_reference_mesh_onset_is_flagged_converged() {
    let sets = vec!["track.modes=[2]".to_string()];
    let levels: Vec<OnsetLevel> =
        [1, 2].iter().map(|&l| onset_at_level_opts(&std::path::PathBuf::from(BEAM), &sets, l, None).unwrap()).collect();
    let (ch, converged, why) = level_change_flags(&levels, ONSET_CHANGE_TOL);
    println!("reference meshes: {:?}; changes {ch:?}; {why:?}", levels.iter().map(|l| (l.level, l.unknowns, l.re_c)).collect::<Vec<_>>());
    assert!(converged, "{why:?}");
}

// ---------------------------------------------------------------- (e)

#[test]
fn e_newton_without_continuation_fails_at_high_re_continuation_recovers() {
    let re = 400.0;
    // the old (uniform) level-1 channel: on the corner sequence's level 1 the
    // direct Newton happens to converge at this Re
    let c = case(&["mesh.level=1".into(), "mesh.sequence=uniform".into(), format!("flow.re={re}")]);
    let mut m = Fsi::from_case(&c).unwrap();
    let ns = NewtonSettings::from(&c.newton);
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    let mut lu = SparseLu::new(&sym);
    // direct: Newton from the Stokes-like initial state (fluid at rest, inflow imposed)
    m.set_re(re);
    let mut qd = m.initial_state();
    let direct = newton::solve(&SteadyProblem { sys: &m, t: 0.0 }, &mut qd, &sym, &mut lu, &ns);
    println!(
        "direct Newton at Re = {re}: {}",
        match &direct {
            Ok(r) => format!("converged in {} ({}): {:?}", r.iterations, r.converged_by, r.residual_history),
            Err(e) => e.to_string().chars().take(160).collect(),
        }
    );
    assert!(direct.is_err(), "direct Newton at Re = {re} was expected to fail");
    // continuation from the same rest state with the whole way as its first
    // step (that step is the direct attempt): it fails, the step is halved,
    // Newton converges at the lower Re and the continuation goes on from there
    m.set_re(1.0);
    let mut q = m.initial_state();
    let s = ContinuationSettings { initial_step: re - 1.0, min_step: 1e-2, max_step: re, grow: 1.5, easy_iterations: 5 };
    let rep = continue_to(&mut m, &mut q, re, &s, &ns, &sym, &mut lu, |_, _| {}).unwrap();
    println!(
        "continuation 1 -> {re} from rest: {} steps, {} halvings, {} Newton iterations: {:?}",
        rep.steps.len(),
        rep.halvings,
        rep.newton_iterations,
        rep.steps.iter().map(|s| (s.parameter, s.accepted)).collect::<Vec<_>>()
    );
    assert!(rep.halvings >= 1 && !rep.steps[0].accepted && rep.steps.last().unwrap().accepted);
    assert!((m.params.re - re).abs() < 1e-12);
    // the default continuation of velum's base states reaches the same state
    let (qb, rb) = steady_base(&mut m, re, &ns, &quiet()).unwrap();
    let d = q.iter().zip(&qb).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!(
        "steady_base (first solve at Re = 1, then steps): {:?}, {} halvings; max difference of the states {d:.1e}",
        rb.steps.iter().map(|s| s.parameter).collect::<Vec<_>>(),
        rb.halvings
    );
    assert!(d < 1e-7, "{d}");
    // from the converged Re = 1 (Stokes) state even one jump to Re = 400 converges:
    // what fails is the start from rest, not the size of the step in Re
    m.set_re(1.0);
    let mut q1 = m.initial_state();
    velum::solvers::continuation::solve_here(&m, &mut q1, &ns, &sym, &mut lu).unwrap();
    m.set_re(re);
    let its = velum::solvers::continuation::solve_here(&m, &mut q1, &ns, &sym, &mut lu).unwrap();
    println!("one Newton solve at Re = {re} from the Re = 1 state: {its} iterations");
}

// ---------------------------------------------------------------- (f)

/// Linear growth against the nonlinear transient at the paper's amplitude
/// (eta0 = 0.01 l = 0.016 H, mesh level 1, Re = 25.2, dt = T/25; about a minute).
#[test]
#[ignore]
fn f_large_amplitude_linear_prediction_against_nonlinear_transient() {
    let c = case(&["mesh.level=1".into(), "flow.re=25.2".into()]);
    let mut m = Fsi::from_case(&c).unwrap();
    let (q, _) = steady_base(&mut m, 25.2, &NewtonSettings::from(&c.newton), &quiet()).unwrap();
    let e = fsi_eigen(&m, &q, &[c64::new(0.0, m.invacuo_omega(2))], &EigenSettings::default()).unwrap().flutter.unwrap();
    let (t, y, period, completed) = transient(&mut m, &c, 25.2, TimeScheme::Midpoint, 25.0, 16.0, 0.016);
    // amplitude per period (max |y| over each period) and zero-crossing periods
    let np = ((t.last().unwrap() / period).floor() as usize).max(1);
    let amps: Vec<f64> =
        (0..np).map(|k| window(&t, &y, k as f64 * period, (k + 1) as f64 * period).1.iter().fold(0.0f64, |a, v| a.max(v.abs()))).collect();
    let k0 = 2;
    println!(
        "eigen: sigma {:.4}, omega {:.4}; run {} after t = {:.2} ({} periods)",
        e.re,
        e.im,
        if completed { "completed" } else { "stopped (Newton failed)" },
        t.last().unwrap(),
        np
    );
    for (k, a) in amps.iter().enumerate() {
        let lin = amps[k0] * (e.re * (k as f64 - k0 as f64) * period).exp();
        println!("period {k:2}: amplitude {a:.4e} H, linear prediction {lin:.4e} H, ratio {:.3}", a / lin);
    }
    let last = amps.len() - 1;
    let lin_last = amps[k0] * (e.re * (last - k0) as f64 * period).exp();
    // linear regime: growth per period matches exp(sigma T) early on
    let g_early = amps[k0 + 2] / amps[k0 + 1];
    assert!(
        (g_early.ln() / period - e.re).abs() < 0.15 * e.re,
        "early growth {g_early} per period against exp(sigma T) = {}",
        (e.re * period).exp()
    );
    // large amplitude: at 20 x eta0 and beyond the nonlinear amplitude falls below the linear prediction
    assert!(amps[last] > 20.0 * 0.016, "the run should reach the paper's 20 eta0 ({})", amps[last]);
    assert!(amps[last] < 0.9 * lin_last, "nonlinear amplitude {} against linear {}", amps[last], lin_last);
}

// ---------------------------------------------------------------- (g)

/// Frequency labels under strong fluid loading: at 10U (Re = 252 on the ray)
/// the flutter pair sits between the in-vacuo frequencies of modes 2 and 3 and
/// its frequency label (mode 3) disagrees with its shape (mode 2); the summary
/// warns. Control: at the reference Re the two agree (tests/fsi.rs).
#[test]
fn g_frequency_label_disagrees_with_shape_at_10u_and_is_flagged() {
    let c = Case::load(std::path::Path::new("cases/fig9_10U.toml"), &["mesh.level=1".to_string()]).unwrap();
    let mut m = Fsi::from_case(&c).unwrap();
    let re = c.flow.as_ref().unwrap().re;
    let (q, _) = steady_base(&mut m, re, &NewtonSettings::from(&c.newton), &quiet()).unwrap();
    let res = fsi_eigen(&m, &q, &velum::studies::fsi::fsi_shifts(&m, &c), &velum::solvers::eigen::EigenSettings::of(&c)).unwrap();
    let f = res.flutter.unwrap();
    println!(
        "10U: flutter {:.4} {:+.4}i, label {} (omega/omega_vac {:?}), shape mode {:?} overlap {:?}",
        f.re, f.im, f.label, f.omega_over_invacuo, f.shape_mode, f.shape_overlap
    );
    assert!(f.re > 0.0);
    assert_eq!(f.shape_mode, Some(2));
    assert_ne!(f.invacuo_mode, f.shape_mode);
    let w = velum::studies::fsi::label_warning(&f).expect("a warning");
    assert!(w.contains("unreliable"), "{w}");
}
