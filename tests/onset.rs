//! The onset Newton (solvers::onset) on a system with a known answer, whose
//! eigenvalue moves only through its base state:
//!
//!   x' = p - x,
//!   z' = (a(x) + i w(x)) z - |z|^2 z,   a(x) = tanh(10 (x - 0.37)),  w(x) = 1.3 + 0.5 x,
//!
//! (z = y1 + i y2). Steady state x = p, z = 0; eigenvalues -1 and
//! a(p) +- i w(p), so dlambda/dp = 10 sech^2(10 (p - 0.37)) + 0.5 i along the
//! branch while J at a frozen base state does not depend on p at all: the
//! derivative comes entirely from the base-state sensitivity term. The onset
//! is p_c = 0.37, omega_c = 1.485; far from it tanh flattens and a plain Newton
//! step overshoots, which the bracket safeguard has to catch.

use faer::c64;
mod common;

use common::{ParamKernel, Toy};
use velum::assembly::{Assembled, Want};
use velum::elements::kernel::{ElemOut, Kernel};
use velum::solvers::continuation::ContinuationSettings;
use velum::solvers::eigen::{tracked_pair, EigenSettings};
use velum::solvers::linear::{SparseLu, SymbolicFactor};
use velum::solvers::newton::NewtonSettings;
use velum::solvers::onset::{eigen_derivative, onset_newton, state_sensitivity, OnsetSettings, OnsetStart, StepKind};
use velum::system::System;

struct Osc {
    p: f64,
}

const A0: f64 = 0.37;
const W0: f64 = 1.3;
const B: f64 = 0.5;

fn a(x: f64) -> (f64, f64) {
    let t = (10.0 * (x - A0)).tanh();
    (t, 10.0 * (1.0 - t * t))
}

impl Kernel for Osc {
    fn n_local(&self) -> usize {
        3
    }
    fn name(&self) -> &str {
        "osc"
    }
    fn eval(&self, _e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        let (x, y1, y2) = (q[0], q[1], q[2]);
        let (ax, dax) = a(x);
        let w = W0 + B * x;
        let r2 = y1 * y1 + y2 * y2;
        let f = [self.p - x, ax * y1 - w * y2 - r2 * y1, w * y1 + ax * y2 - r2 * y2];
        for i in 0..3 {
            out.r[i] = qd[i] - f[i];
        }
        // K = -df/dq (row-major 3 x 3)
        let df = [
            [-1.0, 0.0, 0.0],
            [dax * y1 - B * y2, ax - r2 - 2.0 * y1 * y1, -w - 2.0 * y1 * y2],
            [B * y1 + dax * y2, w - 2.0 * y1 * y2, ax - r2 - 2.0 * y2 * y2],
        ];
        for i in 0..3 {
            for j in 0..3 {
                out.k[3 * i + j] = -df[i][j];
                out.c[3 * i + j] = if i == j { 1.0 } else { 0.0 };
            }
        }
    }
}

impl ParamKernel for Osc {
    fn p(&self) -> f64 {
        self.p
    }
    fn set_p(&mut self, p: f64) {
        self.p = p;
    }
}

type Sys = Toy<Osc>;

fn system(p: f64) -> (Sys, Vec<f64>) {
    (Toy::new(Osc { p }, 3), vec![p, 0.0, 0.0])
}

fn settings() -> OnsetSettings {
    OnsetSettings {
        eigen: EigenSettings { nev: 2, tol: 1e-12, ..Default::default() },
        newton: NewtonSettings { tol: 1e-14, step_tol: 1e-15, ..Default::default() },
        cont: ContinuationSettings { initial_step: 0.05, min_step: 1e-8, max_step: 0.1, grow: 1.5, easy_iterations: 4 },
        p_tol: 1e-12,
        max_iter: 30,
        min_overlap: 0.5,
    }
}

fn exact(p: f64) -> (c64, c64) {
    let (t, dt) = a(p);
    (c64::new(t, W0 + B * p), c64::new(dt, B))
}

/// The pair of branch a(x) + i w(x) at the steady state of p.
fn pair_at(sys: &Sys, q: &[f64]) -> velum::solvers::eigen::TrackedPair {
    let sym = SymbolicFactor::new(sys.pattern()).unwrap();
    let mut am = Assembled::default();
    sys.assemble(0.0, q, &[0.0; 3], Want::MATRICES, &mut am).unwrap();
    let (l, _) = exact(sys.k.p);
    tracked_pair(&sym, &am.k, &am.c, l + c64::new(0.01, 0.01), None, &[1.0; 3], 0.5, &settings().eigen, None).unwrap()
}

#[test]
fn eigenvalue_derivative_is_the_base_state_term() {
    let p = 0.3;
    let (mut sys, q) = system(p);
    let tp = pair_at(&sys, &q);
    let (l, dl) = exact(p);
    assert!((tp.pair.lambda() - l).norm() < 1e-12, "lambda {} against {l}", tp.pair.lambda());
    assert!(tp.left_residual_rel < 1e-12, "left eigenvector residual {}", tp.left_residual_rel);
    let sym = SymbolicFactor::new(sys.pattern()).unwrap();
    let mut lu = SparseLu::new(&sym);
    let qp = state_sensitivity(&mut sys, &q, &sym, &mut lu).unwrap();
    assert!((qp[0] - 1.0).abs() < 1e-12 && qp[1].abs() < 1e-14 && qp[2].abs() < 1e-14, "q_p = {qp:?}");
    let d = eigen_derivative(&mut sys, &q, &qp, tp.pair.lambda(), &tp.pair.vector, &tp.left).unwrap();
    assert!((d.total - dl).norm() < 1e-7 * dl.norm(), "dlambda/dp = {} against {dl}", d.total);
    assert!(d.partial.norm() < 1e-10, "frozen base state: dlambda/dp = {} (J does not depend on p)", d.partial);
    // against a finite difference of lambda(p) computed by full solves
    let h = 1e-5;
    let lam = |pp: f64| {
        let (s, q) = system(pp);
        pair_at(&s, &q).pair.lambda()
    };
    let fd = (lam(p + h) - lam(p - h)) / (2.0 * h);
    assert!((d.total - fd).norm() < 1e-6 * fd.norm(), "adjoint {} against finite difference {fd}", d.total);
}

#[test]
fn onset_newton_converges_quadratically_to_the_known_onset() {
    let (mut sys, mut q) = system(0.33);
    let tp = pair_at(&sys, &q);
    let start = OnsetStart { lambda: tp.pair.lambda(), vector: Some(tp.pair.vector.clone()), select: None, bracket: None };
    let r = onset_newton(&mut sys, &mut q, start, &[1.0; 3], &settings(), |_| {}).unwrap();
    for h in &r.history {
        println!(
            "p {:.16} sigma {:+.3e} dsigma/dp {:.6} step {:+.3e} {:?} solves {}+{}",
            h.p, h.sigma, h.dsigma_dp, h.step, h.step_kind, h.right_solves, h.left_solves
        );
    }
    assert!(r.converged, "{:?}", r.warnings);
    assert!((r.p_c - A0).abs() < 1e-13, "p_c = {}", r.p_c);
    assert!((r.omega_c - (W0 + B * A0)).abs() < 1e-10, "omega_c = {}", r.omega_c);
    assert!(r.history.iter().all(|h| h.step_kind == StepKind::Newton || h.step_kind == StepKind::Converged));
    // quadratic: e_{k+1} <= C e_k^2 with C = |f''/(2 f')| = |tanh''| / (2 |tanh'|) * 10 <= 10
    let e: Vec<f64> = r.history.iter().map(|h| (h.p - A0).abs()).collect();
    for w in e.windows(2) {
        if w[0] > 1e-6 {
            assert!(w[1] <= 10.0 * w[0] * w[0] + 1e-14, "not quadratic: {e:?}");
        }
    }
    assert!(r.eigen_solves <= 6, "{} eigen solves", r.eigen_solves);
    // the base state followed p
    assert!((q[0] - sys.k.p).abs() < 1e-12);
}

#[test]
fn a_newton_step_out_of_the_bracket_falls_back_to_bracketing() {
    // at p = 0.52 (10 (p - 0.37) = 1.5) the Newton step lands near p = 0.02
    let (mut sys, mut q) = system(0.52);
    let tp = pair_at(&sys, &q);
    let sa = exact(0.3).0.re;
    let sb = exact(0.55).0.re;
    let start =
        OnsetStart { lambda: tp.pair.lambda(), vector: Some(tp.pair.vector.clone()), select: None, bracket: Some([(0.3, sa), (0.55, sb)]) };
    let r = onset_newton(&mut sys, &mut q, start, &[1.0; 3], &settings(), |_| {}).unwrap();
    assert!(r.converged);
    assert!((r.p_c - A0).abs() < 1e-12, "p_c = {}", r.p_c);
    assert_eq!(r.history[0].step_kind, StepKind::Bracket, "{:?}", r.history.iter().map(|h| (h.p, h.step_kind)).collect::<Vec<_>>());
    // and without a bracket the same start is refused rather than run away
    let (mut sys, mut q) = system(0.52);
    let start = OnsetStart { lambda: tp.pair.lambda(), vector: Some(tp.pair.vector.clone()), select: None, bracket: None };
    let plain = onset_newton(&mut sys, &mut q, start, &[1.0; 3], &settings(), |_| {});
    if let Ok(p) = plain {
        // a run-away Newton must not report convergence at a wrong parameter
        assert!(!p.converged || (p.p_c - A0).abs() < 1e-10, "reported p_c = {}", p.p_c);
    }
}
