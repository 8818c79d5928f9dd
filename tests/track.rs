//! Continuation, eigenvalue tracking and onset location on a system with a
//! known answer: three nonlinear oscillators (amplitudes z_k = x_k + i y_k)
//!   dz_k/dt = (a_k(p) + i w_k) (z_k - c_k p) - |z_k - c_k p|^2 (z_k - c_k p)
//! whose steady state z_k = c_k p moves with p and whose eigenvalues are
//! a_k(p) +- i w_k. Mode 0 crosses at a_0(p) = p - 0.37 = 0, with omega = 1.3.

use faer::c64;
mod common;

use common::{ParamKernel, Toy};
use velum::elements::kernel::{ElemOut, Kernel};
use velum::solvers::continuation::ContinuationSettings;
use velum::solvers::eigen::EigenSettings;
use velum::solvers::linear::SymbolicFactor;
use velum::solvers::newton::NewtonSettings;
use velum::solvers::track::{eigen_at, track, Refine, TrackSettings};
use velum::system::System;

struct Osc {
    p: f64,
}

const W: [f64; 3] = [1.3, 0.9, 2.0];
const C: [f64; 3] = [0.5, -1.0, 0.2];

fn a(k: usize, p: f64) -> f64 {
    match k {
        0 => p - 0.37,
        1 => -0.2 - 0.1 * p,
        _ => -1.0 + 0.5 * p,
    }
}

impl Kernel for Osc {
    fn n_local(&self) -> usize {
        2
    }
    fn name(&self) -> &str {
        "osc"
    }
    fn eval(&self, e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        // r = dz/dt - f(z)
        let (ak, wk) = (a(e, self.p), W[e]);
        let x = q[0] - C[e] * self.p;
        let y = q[1];
        let r2 = x * x + y * y;
        let fx = ak * x - wk * y - r2 * x;
        let fy = wk * x + ak * y - r2 * y;
        out.r[0] = qd[0] - fx;
        out.r[1] = qd[1] - fy;
        // K = -df/dq
        out.k[0] = -(ak - r2 - 2.0 * x * x);
        out.k[1] = -(-wk - 2.0 * x * y);
        out.k[2] = -(wk - 2.0 * x * y);
        out.k[3] = -(ak - r2 - 2.0 * y * y);
        out.c[0] = 1.0;
        out.c[3] = 1.0;
    }
}

impl ParamKernel for Osc {
    fn p(&self) -> f64 {
        self.p
    }
    fn set_p(&mut self, p: f64) {
        self.p = p;
    }
    fn p_name(&self) -> &'static str {
        "p"
    }
}

#[test]
fn onset_of_the_crossing_mode_is_found_to_1e_6() {
    for refine in [Refine::Illinois, Refine::Newton] {
        let solves = onset_case(refine);
        // Newton from the nearer sweep point: one solve per iterate, a handful in all
        if refine == Refine::Newton {
            assert!(solves <= 4, "Newton refinement took {solves} eigen solves");
        }
    }
}

/// The sweep and the refinement by `refine`; returns the refinement's eigen solves.
fn onset_case(refine: Refine) -> usize {
    let mut sys = Toy::new(Osc { p: 0.0 }, 6);
    let mut q = vec![0.0; 6];
    let sym = SymbolicFactor::new(sys.pattern()).unwrap();
    let es = EigenSettings { nev: 2, tol: 1e-12, ..Default::default() };
    // initial modes: one shift per oscillator frequency
    let mut init = Vec::new();
    for (k, &w) in W.iter().enumerate() {
        let pairs = eigen_at(&sys, &sym, &q, c64::new(0.0, w), &es).unwrap();
        let p = pairs.into_iter().filter(|p| p.im > 0.0).min_by(|x, y| (x.im - w).abs().total_cmp(&(y.im - w).abs())).unwrap();
        init.push((p, format!("osc{k}")));
    }
    let st = TrackSettings {
        refine,
        eigen: EigenSettings { nev: 2, tol: 1e-12, ..Default::default() },
        p_tol: 1e-6,
        max_refine: 40,
        cont: ContinuationSettings { initial_step: 0.1, min_step: 1e-6, max_step: 0.2, grow: 1.5, easy_iterations: 4 },
        newton: NewtonSettings { tol: 1e-13, step_tol: 1e-14, ..Default::default() },
        min_overlap: 0.5,
    };
    let ps: Vec<f64> = (1..=8).map(|i| 0.1 * i as f64).collect();
    let r = track(&mut sys, &mut q, &ps, &init, &[1.0; 6], &st, |_| {}).unwrap();
    // base state followed p: z_k = c_k p
    for k in 0..3 {
        assert!((q[2 * k] - C[k] * sys.k.p).abs() < 1e-10, "base state not continued");
    }
    let on = r.onset.expect("onset found");
    assert_eq!(on.branch, 0, "the crossing branch is oscillator 0");
    assert!(on.converged);
    assert!((on.p_c - 0.37).abs() < 1e-6 * 0.37, "p_c = {}", on.p_c);
    assert!((on.omega_c - 1.3).abs() < 1e-9, "omega_c = {}", on.omega_c);
    // the other branches were followed with their own eigenvalues
    for (k, b) in r.branches.iter().enumerate() {
        for pt in &b.points {
            assert!((pt.re - a(k, pt.p)).abs() < 1e-9 && (pt.im - W[k]).abs() < 1e-9, "branch {k} at p {}: {} {}", pt.p, pt.re, pt.im);
        }
    }
    if refine == Refine::Newton {
        // agreement of the two refinements far below the bracket tolerance
        assert!((on.p_c - 0.37).abs() < 1e-12, "Newton p_c = {}", on.p_c);
        assert!(on.newton.as_ref().is_some_and(|h| h.len() == on.solves));
    }
    on.solves
}

/// Counts the progress messages of a study.
#[derive(Default)]
struct Count(std::sync::atomic::AtomicUsize);

impl velum::io::Progress for Count {
    fn message(&self, _msg: &str) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Count {
    fn get(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }
}

#[test]
fn accuracy_target_without_onset_runs_the_coarse_sweep_once_and_keeps_it() {
    use velum::studies::{fsi, track as track_study, Track};
    let set: Vec<String> =
        ["mesh.level=0", "track.coarse_level=0", "track.accuracy=1e-3", "track.re_start=22", "track.re_end=30", "track.steps=2"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let case = velum::case::Case::load(std::path::Path::new("cases/fsi_beam1d.toml"), &set).unwrap();
    let with_target = Count::default();
    let Track::Fsi { sweep, accuracy, .. } = track_study(&case, &with_target).unwrap() else { panic!("an fsi case tracks as Fsi") };
    assert!(accuracy.is_none() && sweep.track.onset.is_none(), "no sign change in [22, 30] on level 0");
    // the same sweep on its own: the accuracy-targeted study adds only its "level 0: sweep" line
    let alone = Count::default();
    let (_, one) = fsi::onset(&case, &alone).unwrap();
    assert!(alone.get() > 0);
    assert_eq!(with_target.get(), alone.get() + 1, "the coarse sweep ran more than once");
    assert_eq!(one.re_values, sweep.re_values);
    assert_eq!(one.track.eigen_solves, sweep.track.eigen_solves);
    // the error form keeps exit code 3
    match fsi::accurate_onset(&case, 1e-3, &velum::io::Silent) {
        Err(e) => assert!(matches!(e, velum::VelumError::NoOnset { .. }) && e.exit_code() == 3, "{e}"),
        Ok(_) => panic!("an onset where the sweep has none"),
    }
}

#[test]
fn a_pair_followed_along_a_homotopy_ends_at_the_known_eigenvalue() {
    use velum::solvers::homotopy::{follow_pair, HomotopySettings};
    // the homotopy p = s p0: mode 0 goes from a_0(p0) + 1.3 i to a_0(0) + 1.3 i = -0.37 + 1.3 i,
    // its steady state z_0 = c_0 p with it
    let p0 = 0.8;
    let mut sys = Toy::new(Osc { p: p0 }, 6);
    let q: Vec<f64> = (0..6).map(|j| if j % 2 == 0 { C[j / 2] * p0 } else { 0.0 }).collect();
    let sym = SymbolicFactor::new(sys.pattern()).unwrap();
    let es = EigenSettings { nev: 2, tol: 1e-12, ..Default::default() };
    let pairs = eigen_at(&sys, &sym, &q, c64::new(0.0, W[0]), &es).unwrap();
    let p = pairs.into_iter().filter(|p| p.im > 0.0).min_by(|x, y| (x.im - W[0]).abs().total_cmp(&(y.im - W[0]).abs())).unwrap();
    assert!((p.re - a(0, p0)).abs() < 1e-10 && (p.im - W[0]).abs() < 1e-10, "{p:?}");
    let hs = HomotopySettings::standard("test homotopy", 0.8);
    let set = |s: &mut Toy<Osc>, x: f64| s.k.p = x * p0;
    let r = follow_pair(&mut sys, &set, &q, &p, &hs, &es, &NewtonSettings::default()).unwrap();
    assert_eq!(r.s_end, 0.0, "{:?}", r.warnings);
    assert!(r.warnings.is_empty() && r.steps >= 10, "{} steps, {:?}", r.steps, r.warnings);
    assert!((r.lambda - c64::new(a(0, 0.0), W[0])).norm() < 1e-10, "{:?}", r.lambda);
    // along the path sigma = a_0(s p0) exactly, and the state is the steady one
    for x in &r.path {
        assert!((x[1] - a(0, x[0] * p0)).abs() < 1e-9 && (x[2] - W[0]).abs() < 1e-9, "{x:?}");
    }
    assert!(r.state.iter().all(|v| v.abs() < 1e-12), "{:?}", r.state);
    assert_eq!(sys.k.p, p0, "the system is left at s = 1");
}
