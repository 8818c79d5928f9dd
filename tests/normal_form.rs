//! The Hopf normal form (solvers::normal_form) on a system whose first
//! Lyapunov coefficient is known in closed form.
//!
//! The planar flow, z = x + i y, s = (x, y),
//!
//!   dz/dt = f(z) = (mu(p) + i omega(p)) z + g20/2 z^2 + g11 z zb + g02/2 zb^2 + g21/2 z^2 zb,
//!   mu = a_r (p - p_c),  omega = omega_0 + a_i (p - p_c),
//!
//! has (Kuznetsov, Elements of Applied Bifurcation Theory, eq. 3.20, lambda = i omega)
//!
//!   c1 = i/(2 omega) (g20 g11 - 2 |g11|^2 - |g02|^2/3) + g21/2
//!
//! for the eigenvector v_s = (1, -i)/2 (s = z v_s + zb vb_s). It is pushed
//! into velum's form r(q, dq/dt) = 0 on q = (P s, q3) with a nonsymmetric P,
//! an algebraic unknown q3 = phi(s) (M singular, phi with a linear part so
//! that the eigenvector has a q3 component), a nonsymmetric A mixing the
//! equations and a state-dependent factor (1 + kappa q3) that makes the mass
//! matrix depend on q:
//!
//!   r_{1,2} = (1 + kappa q3) A (ds/dt - F(s) - gamma e c),  r_3 = beta e,
//!   e = q3 - phi(s),  s = P^{-1} q_{1,2},
//!
//! whose solutions are those of ds/dt = F(s): the same normal form. The
//! exact directional derivatives come from hyper-dual numbers (three
//! nilpotent units) on the same residual code.

mod common;

use common::{ParamKernel, Toy};
use faer::c64;
use std::ops::{Add, Mul, Sub};
use velum::assembly::{Assembled, Want};
use velum::elements::jet::{Jet, Scalar};
use velum::elements::kernel::{ElemOut, Kernel};
use velum::solvers::continuation::ContinuationSettings;
use velum::solvers::eigen::{tracked_pair, EigenSettings};
use velum::solvers::newton::NewtonSettings;
use velum::solvers::normal_form::{
    directional_derivatives, hopf_normal_form, Criticality, Derivatives, Dir, HopfPoint, NormalFormSettings,
};
use velum::solvers::onset::{onset_newton, OnsetSettings, OnsetStart};
use velum::system::System;

/// Hyper-dual number: component k multiplies the product of the units e_i with bit i of k set.
#[derive(Debug, Clone, Copy)]
struct Hd([f64; 8]);

impl Hd {
    fn c(x: f64) -> Hd {
        let mut v = [0.0; 8];
        v[0] = x;
        Hd(v)
    }
}
impl Add for Hd {
    type Output = Hd;
    fn add(self, o: Hd) -> Hd {
        let mut v = self.0;
        for (a, b) in v.iter_mut().zip(o.0) {
            *a += b;
        }
        Hd(v)
    }
}
impl Sub for Hd {
    type Output = Hd;
    fn sub(self, o: Hd) -> Hd {
        let mut v = self.0;
        for (a, b) in v.iter_mut().zip(o.0) {
            *a -= b;
        }
        Hd(v)
    }
}
impl Mul for Hd {
    type Output = Hd;
    fn mul(self, o: Hd) -> Hd {
        let mut v = [0.0; 8];
        for i in 0..8 {
            for j in 0..8 {
                if i & j == 0 {
                    v[i | j] += self.0[i] * o.0[j];
                }
            }
        }
        Hd(v)
    }
}

trait Num: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn k(x: f64) -> Self;
}
impl Num for f64 {
    fn k(x: f64) -> Self {
        x
    }
}
impl Num for Hd {
    fn k(x: f64) -> Self {
        Hd::c(x)
    }
}
impl Num for Jet {
    fn k(x: f64) -> Self {
        Jet::cst(x)
    }
}

const OMEGA0: f64 = 1.3;
const ALPHA: (f64, f64) = (0.8, 0.25);
const P_C: f64 = 0.6;
const P: [[f64; 2]; 2] = [[1.0, 0.4], [-0.3, 0.9]];
const A: [[f64; 2]; 2] = [[0.7, -0.2], [0.5, 1.1]];
const KAPPA: f64 = 0.6;
const GAMMA: f64 = 0.8;
const BETA: f64 = 1.5;

#[derive(Clone, Copy)]
struct Hopf {
    p: f64,
    /// Whether the kernel offers its residual in Taylor jets (the exact normal form).
    jets: bool,
    g20: c64,
    g11: c64,
    g02: c64,
    g21: c64,
}

fn cm<T: Num>(g: c64, u: (T, T)) -> (T, T) {
    (T::k(g.re) * u.0 - T::k(g.im) * u.1, T::k(g.re) * u.1 + T::k(g.im) * u.0)
}

impl Hopf {
    /// The closed-form c1 (module doc).
    fn c1(&self) -> c64 {
        let i2w = c64::new(0.0, 0.5 / OMEGA0);
        i2w * (self.g20 * self.g11 - 2.0 * self.g11.norm_sqr() - self.g02.norm_sqr() / 3.0) + self.g21 * 0.5
    }
    /// F(s) = (Re f, Im f).
    fn f<T: Num>(&self, x: T, y: T) -> (T, T) {
        let mu = ALPHA.0 * (self.p - P_C);
        let om = OMEGA0 + ALPHA.1 * (self.p - P_C);
        let z2 = (x * x - y * y, T::k(2.0) * x * y);
        let zzb = (x * x + y * y, T::k(0.0));
        let zb2 = (x * x - y * y, T::k(-2.0) * x * y);
        let r2 = x * x + y * y;
        let lin = cm(c64::new(mu, om), (x, y));
        let a = cm(self.g20 * 0.5, z2);
        let b = cm(self.g11, zzb);
        let c = cm(self.g02 * 0.5, zb2);
        let d = cm(self.g21 * 0.5, (r2 * x, r2 * y));
        (lin.0 + a.0 + b.0 + c.0 + d.0, lin.1 + a.1 + b.1 + c.1 + d.1)
    }
    fn phi<T: Num>(x: T, y: T) -> T {
        T::k(0.4) * x - T::k(0.2) * y + T::k(0.5) * x * x + T::k(0.7) * x * y - T::k(0.3) * y * y + T::k(0.2) * x * x * x
    }
    fn residual<T: Num>(&self, q: [T; 3], qd: [T; 3]) -> [T; 3] {
        let det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
        let pi = [[P[1][1] / det, -P[0][1] / det], [-P[1][0] / det, P[0][0] / det]];
        let s = |u: T, v: T| (T::k(pi[0][0]) * u + T::k(pi[0][1]) * v, T::k(pi[1][0]) * u + T::k(pi[1][1]) * v);
        let (x, y) = s(q[0], q[1]);
        let (xd, yd) = s(qd[0], qd[1]);
        let (fx, fy) = self.f(x, y);
        let e = q[2] - Self::phi(x, y);
        let g = (xd - fx - T::k(GAMMA) * e, yd - fy - T::k(0.5 * GAMMA) * e);
        let fac = T::k(1.0) + T::k(KAPPA) * q[2];
        [fac * (T::k(A[0][0]) * g.0 + T::k(A[0][1]) * g.1), fac * (T::k(A[1][0]) * g.0 + T::k(A[1][1]) * g.1), T::k(BETA) * e]
    }
}

impl Kernel for Hopf {
    fn n_local(&self) -> usize {
        3
    }
    fn name(&self) -> &str {
        "hopf"
    }
    fn eval(&self, _e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        let r = self.residual([q[0], q[1], q[2]], [qd[0], qd[1], qd[2]]);
        out.r[..3].copy_from_slice(&r);
        for j in 0..6 {
            let mut hq = [Hd::c(q[0]), Hd::c(q[1]), Hd::c(q[2])];
            let mut hd = [Hd::c(qd[0]), Hd::c(qd[1]), Hd::c(qd[2])];
            if j < 3 {
                hq[j].0[1] = 1.0;
            } else {
                hd[j - 3].0[1] = 1.0;
            }
            let d = self.residual(hq, hd);
            for i in 0..3 {
                if j < 3 {
                    out.k[3 * i + j] = d[i].0[1];
                } else {
                    out.c[3 * i + j - 3] = d[i].0[1];
                }
            }
        }
    }
    fn eval_jet(&self, _e: usize, q: &[Jet], qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        if !self.jets {
            return None;
        }
        r.copy_from_slice(&self.residual([q[0], q[1], q[2]], [qd[0], qd[1], qd[2]]));
        Some(true)
    }
}

/// The Hopf kernel on its three dofs, through the shared toy system.
type Sys = Toy<Hopf>;

impl ParamKernel for Hopf {
    fn p(&self) -> f64 {
        self.p
    }
    fn set_p(&mut self, p: f64) {
        self.p = p;
    }
}

/// A case with the given Re c1 (g20, g11, g02 fixed, Re g21 chosen).
fn hopf(re_c1: f64, p: f64) -> Hopf {
    let (g20, g11, g02) = (c64::new(0.9, -0.6), c64::new(-0.4, 0.7), c64::new(0.5, 0.3));
    // Re c1 = -Im(g20 g11) / (2 omega) + Re g21 / 2
    let re_g21 = 2.0 * (re_c1 + (g20 * g11).im / (2.0 * OMEGA0));
    let h = Hopf { p, jets: true, g20, g11, g02, g21: c64::new(re_g21, 0.4) };
    assert!((h.c1().re - re_c1).abs() < 1e-14);
    h
}

fn system(h: Hopf) -> Sys {
    Toy::new(h, 3)
}

/// The eigenvector of +i omega in q-space: (P v_s, dphi v_s), v_s = (1, -i)/2.
fn v_true() -> [c64; 3] {
    let vs = [c64::new(0.5, 0.0), c64::new(0.0, -0.5)];
    [P[0][0] * vs[0] + P[0][1] * vs[1], P[1][0] * vs[0] + P[1][1] * vs[1], 0.4 * vs[0] - 0.2 * vs[1]]
}

struct Found {
    sys: Sys,
    q: Vec<f64>,
    omega: f64,
    v: Vec<c64>,
    w: Vec<c64>,
    alpha: c64,
    p_c: f64,
}

/// The onset by velum's onset Newton from p_c + 0.03.
fn find_onset(re_c1: f64) -> Found {
    let mut sys = system(hopf(re_c1, P_C + 0.03));
    let mut q = vec![0.0; 3];
    let es = EigenSettings { nev: 2, tol: 1e-12, ..Default::default() };
    let sym = velum::solvers::linear::SymbolicFactor::new(sys.pattern()).unwrap();
    let mut am = Assembled::default();
    sys.assemble(0.0, &q, &[0.0; 3], Want::MATRICES, &mut am).unwrap();
    let s0 = c64::new(ALPHA.0 * 0.03, OMEGA0 + ALPHA.1 * 0.03);
    let tp = tracked_pair(&sym, &am.k, &am.c, s0 + c64::new(0.01, 0.01), None, &[1.0; 3], 0.5, &es, None).unwrap();
    let os = OnsetSettings {
        eigen: es,
        newton: NewtonSettings { tol: 1e-14, step_tol: 1e-15, ..Default::default() },
        cont: ContinuationSettings { initial_step: 0.05, min_step: 1e-8, max_step: 0.1, grow: 1.5, easy_iterations: 4 },
        p_tol: 1e-12,
        max_iter: 30,
        min_overlap: 0.5,
    };
    let start = OnsetStart { lambda: tp.pair.lambda(), vector: Some(tp.pair.vector.clone()), select: None, bracket: None };
    let r = onset_newton(&mut sys, &mut q, start, &[1.0; 3], &os, |_| {}).unwrap();
    assert!(r.converged, "{:?}", r.warnings);
    assert_eq!(r.left.len(), 3, "the onset Newton returns the left eigenvector");
    let last = r.history.last().unwrap();
    Found { omega: r.omega_c, v: r.vector.clone(), w: r.left.clone(), alpha: c64::new(last.dsigma_dp, last.domega_dp), p_c: r.p_c, q, sys }
}

/// |s| with v_n = s v_true (and a check that v_n is parallel to v_true).
fn scale_of(v: &[c64]) -> f64 {
    let vt = v_true();
    let s = v[0] / vt[0];
    for i in 0..3 {
        assert!((v[i] - s * vt[i]).norm() < 1e-10 * s.norm(), "eigenvector component {i}: {} against {}", v[i], s * vt[i]);
    }
    s.norm()
}

#[test]
fn c1_matches_the_closed_form_super_and_subcritical() {
    for re_c1 in [-0.5, 0.35] {
        let f = find_onset(re_c1);
        assert!((f.p_c - P_C).abs() < 1e-10 && (f.omega - OMEGA0).abs() < 1e-10, "onset {} {}", f.p_c, f.omega);
        assert!((f.alpha - c64::new(ALPHA.0, ALPHA.1)).norm() < 1e-7, "alpha {}", f.alpha);
        let pt = HopfPoint { q: &f.q, omega: f.omega, right: &f.v, left: &f.w, alpha: Some(f.alpha), weights: &[] };
        // exact (Taylor jets) and by finite differences of K and C
        let fd = hopf_normal_form(&f.sys, &pt, &NormalFormSettings { derivatives: Derivatives::FiniteDifferences, ..Default::default() })
            .unwrap();
        let nf = hopf_normal_form(&f.sys, &pt, &NormalFormSettings::default()).unwrap();
        assert_eq!((nf.derivatives, fd.derivatives), ("exact (Taylor jets)", "finite differences"));
        // a kernel without jets falls back to the finite differences
        let plain = system(Hopf { jets: false, ..f.sys.k });
        let fb = hopf_normal_form(&plain, &pt, &NormalFormSettings::default()).unwrap();
        assert_eq!((fb.derivatives, fb.c1), ("finite differences", fd.c1));
        let s = scale_of(&nf.v);
        let exact = f.sys.k.c1();
        for (nf, tol) in [(&nf, 1e-10), (&fd, 1e-6)] {
            let c1 = nf.c1() / (s * s);
            println!(
                "Re c1 target {re_c1}, {}: velum {c1} (normalised {:?}), closed form {exact}; scan {:?}",
                nf.derivatives, nf.c1, nf.scan
            );
            assert!((c1 - exact).norm() < tol * exact.norm(), "{}: c1 {c1} against {exact}", nf.derivatives);
            assert!(nf.h20_residual < 1e-12 && nf.h11_residual < 1e-12);
        }
        assert!(fd.step_sensitivity < 1e-4, "step sensitivity {:.2e}", fd.step_sensitivity);
        assert!(nf.step_sensitivity == 0.0 && nf.scan.is_empty() && nf.derivative_note() == "exact derivatives");
        // the three terms agree between the two routes
        for (a, b) in nf.terms.iter().zip(&fd.terms) {
            assert!((c64::new(a[0], a[1]) - c64::new(b[0], b[1])).norm() < 1e-6 * (1.0 + c64::new(a[0], a[1]).norm()));
        }
        assert!(nf.right_residual_rel < 1e-10 && nf.left_residual_rel < 1e-10);
        let want = if re_c1 < 0.0 { Criticality::Supercritical } else { Criticality::Subcritical };
        assert_eq!(nf.criticality, want);
        assert!((nf.l1 - nf.c1[0] / OMEGA0).abs() < 1e-9 * nf.l1.abs());
        // |z|^2 / (p - p_c) = -Re alpha / Re c1 in the solver's normalisation
        let zp = nf.z_sq_per_p.unwrap();
        assert!((zp * s * s - (-ALPHA.0 / exact.re)).abs() < 1e-6 * zp.abs() * s * s);
        // and c1_scaled undoes the normalisation
        assert!((nf.c1_scaled(1.0 / s) - exact).norm() < 1e-6 * exact.norm());
    }
}

#[test]
fn fd_directional_derivatives_match_the_exact_ones() {
    let sys = system(hopf(-0.5, P_C));
    // a point off the steady state and directions with rate parts
    let q0 = [0.07, -0.05, 0.03];
    let d = Dir { q: vec![0.3, -0.8, 0.5], qd: vec![0.6, 0.2, -0.4] };
    let xs = vec![Dir { q: vec![-0.2, 0.5, 0.9], qd: vec![0.1, -0.7, 0.3] }, d.clone()];
    let mut a = Assembled::default();
    sys.assemble(0.0, &q0, &[0.0; 3], Want::MATRICES, &mut a).unwrap();
    let pat = sys.pattern();
    let k0x: Vec<Vec<f64>> = xs
        .iter()
        .map(|x| {
            let mut y = vec![0.0; 3];
            for j in 0..3 {
                for p in pat.col_ptr()[j]..pat.col_ptr()[j + 1] {
                    y[pat.row_idx()[p]] += a.k[p] * x.q[j] + a.c[p] * x.qd[j];
                }
            }
            y
        })
        .collect();
    let fd = directional_derivatives(&sys, &q0, &d, &xs, 1e-4, Some(&k0x)).unwrap();
    for (x, (b, t)) in xs.iter().zip(&fd) {
        // exact: r(q0 + e1 d + e2 d + e3 x): B(d, x) = coefficient of e1 e3, T(d, d, x) of e1 e2 e3
        let mk = |i: usize| {
            let mut v = Hd::c(q0[i]);
            v.0[1] = d.q[i];
            v.0[2] = d.q[i];
            v.0[4] = x.q[i];
            v
        };
        let mkd = |i: usize| {
            let mut v = Hd::c(0.0);
            v.0[1] = d.qd[i];
            v.0[2] = d.qd[i];
            v.0[4] = x.qd[i];
            v
        };
        let r = sys.k.residual([mk(0), mk(1), mk(2)], [mkd(0), mkd(1), mkd(2)]);
        let t = t.as_ref().unwrap();
        for i in 0..3 {
            let (be, te) = (r[i].0[5], r[i].0[7]);
            println!("row {i}: B fd {:.12e} exact {be:.12e}; T fd {:.12e} exact {te:.12e}", b[i], t[i]);
            assert!((b[i] - be).abs() < 1e-7 * (1.0 + be.abs()), "B row {i}: {} against {be}", b[i]);
            assert!((t[i] - te).abs() < 1e-6 * (1.0 + te.abs()), "T row {i}: {} against {te}", t[i]);
        }
    }
}

/// RK4 on the planar flow ds/dt = F(s) (the dynamics of the DAE on its constraint):
/// (mean |s| over the last three periods, |s| at their start); infinite once |s| > 10.
fn peak_after(h: &Hopf, x0: f64, t_end: f64) -> (f64, f64) {
    let dt = 0.02;
    let (mut x, mut y) = (x0, 0.0);
    let steps = (t_end / dt) as usize;
    let period = 2.0 * std::f64::consts::PI / OMEGA0;
    let last = steps - (3.0 * period / dt) as usize;
    let (mut sum, mut count, mut first) = (0.0f64, 0usize, f64::NAN);
    for k in 0..steps {
        let f = |x: f64, y: f64| h.f(x, y);
        let k1 = f(x, y);
        let k2 = f(x + 0.5 * dt * k1.0, y + 0.5 * dt * k1.1);
        let k3 = f(x + 0.5 * dt * k2.0, y + 0.5 * dt * k2.1);
        let k4 = f(x + dt * k3.0, y + dt * k3.1);
        x += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        y += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        if !(x.hypot(y) < 10.0) {
            // escaped: a large oscillation (or blow-up) of the cubic flow
            return (f64::INFINITY, f64::INFINITY);
        }
        if k == last {
            first = x.hypot(y);
        }
        if k >= last {
            sum += x.hypot(y);
            count += 1;
        }
    }
    (sum / count.max(1) as f64, first)
}

#[test]
fn the_sign_convention_matches_the_dynamics() {
    // supercritical: a stable cycle above p_c with |z|^2 = z_sq_per_p (p - p_c) (solver normalisation)
    let f = find_onset(-0.5);
    let pt = HopfPoint { q: &f.q, omega: f.omega, right: &f.v, left: &f.w, alpha: Some(f.alpha), weights: &[] };
    let nf = hopf_normal_form(&f.sys, &pt, &NormalFormSettings::default()).unwrap();
    assert_eq!(nf.criticality, Criticality::Supercritical);
    let s = scale_of(&nf.v);
    let dp = 0.004;
    // |z_true| = |s| |z_solver|; the mean of |z| over a period removes the O(|z|^2) harmonics
    let pred = s * (nf.z_sq_per_p.unwrap() * dp).sqrt();
    let h = Hopf { p: P_C + dp, ..f.sys.k };
    let (mean, _) = peak_after(&h, 0.8 * pred, 3000.0);
    println!("supercritical: cycle |z| {mean:.5}, predicted {pred:.5}");
    assert!((mean - pred).abs() < 0.03 * pred, "cycle {mean} against {pred}");
    // subcritical: below p_c an unstable cycle; starts above it grow, below it decay
    let f = find_onset(0.35);
    let pt = HopfPoint { q: &f.q, omega: f.omega, right: &f.v, left: &f.w, alpha: Some(f.alpha), weights: &[] };
    let nf = hopf_normal_form(&f.sys, &pt, &NormalFormSettings::default()).unwrap();
    assert_eq!(nf.criticality, Criticality::Subcritical);
    let s = scale_of(&nf.v);
    let dp = -0.01;
    let pred = s * (nf.z_sq_per_p.unwrap() * dp).sqrt();
    let h = Hopf { p: P_C + dp, ..f.sys.k };
    let (above, _) = peak_after(&h, 1.25 * pred, 400.0);
    let (below, _) = peak_after(&h, 0.75 * pred, 400.0);
    println!("subcritical: unstable cycle {pred:.5}; after t = 400 from 1.25x: {above:.5}, from 0.75x: {below:.5}");
    assert!(above > 2.0 * pred && below < 0.5 * pred, "above {above}, below {below}, cycle {pred}");
}

#[test]
fn a_degenerate_case_is_not_decisive() {
    let f = find_onset(0.0);
    let pt = HopfPoint { q: &f.q, omega: f.omega, right: &f.v, left: &f.w, alpha: Some(f.alpha), weights: &[] };
    let nf = hopf_normal_form(&f.sys, &pt, &NormalFormSettings::default()).unwrap();
    println!("degenerate: c1 {:?}, relative Re c1 {:.2e}", nf.c1, nf.relative_re_c1);
    assert_eq!(nf.criticality, Criticality::NotDecisive);
    assert!(nf.z_sq_per_p.is_none() && nf.omega_per_p_on_cycle.is_none());
    assert!(nf.relative_re_c1 < 1e-6);
    // bad input is an error, not a panic
    let bad = HopfPoint { q: &f.q, omega: -1.0, right: &f.v, left: &f.w, alpha: None, weights: &[] };
    assert!(hopf_normal_form(&f.sys, &bad, &NormalFormSettings::default()).is_err());
}

/// The beam's case at level 0 with `sets` (tests run from the crate root).
fn beam0(sets: &[String]) -> velum::case::Case {
    let mut s = vec!["mesh.level=0".to_string()];
    s.extend_from_slice(sets);
    velum::case::Case::load(std::path::Path::new("cases/fsi_beam1d.toml"), &s).unwrap()
}

/// The tip trace (t, tip_y) of a midpoint run from the eigenvector at tip amplitude `a0`.
fn beam0_run(re: f64, a0: f64, steps: usize) -> (Vec<f64>, Vec<f64>) {
    use velum::studies::fsi::{run_fsi_with, SnapshotPlan};
    let c = beam0(&[
        format!("flow.re={re}"),
        "fsi.start=base_eigenvector".into(),
        format!("fsi.perturbation={a0}"),
        "time.dt=0.025".into(),
        format!("time.steps={steps}"),
    ]);
    let mut m = velum::models::fsi::Fsi::from_case(&c).unwrap();
    let r = run_fsi_with(&mut m, &c, &velum::io::Silent, SnapshotPlan::default()).unwrap();
    assert!(r.stopped_early.is_none(), "{:?}", r.stopped_early);
    (r.trace.rows.iter().map(|x| x.t).collect(), r.trace.rows.iter().map(|x| x.tip_y).collect())
}

#[test]
#[ignore = "time-domain check of the beam's normal form at level 0, about 2 minutes"]
fn beam_transients_near_the_onset_follow_the_normal_form() {
    use velum::analysis::envelope::{envelope, line_against_a2};
    // the onset and its normal form on level 0 alone
    let mut c = beam0(&[]);
    if let Some(t) = c.track.as_mut() {
        t.accuracy = None;
    }
    let (_, tr) = velum::studies::fsi::onset(&c, &velum::io::Silent).unwrap();
    let re_c = tr.track.onset.as_ref().unwrap().p_c;
    let nf = tr.criticality.unwrap();
    let (c1r, c1i) = (nf.c1_tip[0], nf.c1_tip[1]);
    assert_eq!(nf.criticality, Criticality::Subcritical);
    // 1. at Re_c (sigma = 0) the envelope grows as d ln A/dt = Re c1_tip A^2
    let (t, y) = beam0_run(re_c, 0.04, 16_000);
    let env = envelope(&t, &y, 10.0);
    let (g, w) = line_against_a2(&env, 0.0, 1.0).unwrap();
    println!(
        "Re_c = {re_c:.6}: d ln A/dt = {:.2e} + {:.4} A^2 (predicted 0 + {c1r:.4} A^2); omega = {:.5} + {:.4} A^2 (predicted {:.5} + {c1i:.4} A^2)",
        g.intercept, g.slope, w.intercept, w.slope, nf.normal_form.omega
    );
    assert!(g.intercept.abs() < 1e-4, "growth at A -> 0 at the onset: {}", g.intercept);
    assert!((g.slope / c1r - 1.0).abs() < 0.1, "slope {} against Re c1_tip {c1r}", g.slope);
    // 2. hysteresis 1 % below the onset: the unstable cycle at A_u^2 = -sigma / Re c1_tip
    let re = 0.99 * re_c;
    let sigma = nf.alpha[0] * (re - re_c);
    let a_u = (-sigma / c1r).sqrt();
    let mut ends = Vec::new();
    for f in [0.85, 1.15] {
        let (t, y) = beam0_run(re, f * a_u, 8000);
        let env = envelope(&t, &y, 0.0);
        let (first, last) = (env.first().unwrap().amplitude, env.last().unwrap().amplitude);
        println!(
            "Re = {re:.4}, predicted unstable cycle A_u = {a_u:.4}: start {:.4} -> {first:.4} .. {last:.4} at t = {:.0}",
            f * a_u,
            env.last().unwrap().t
        );
        ends.push((first, last));
    }
    assert!(ends[0].1 < 0.8 * ends[0].0, "a start 15 % below the unstable cycle must decay: {:?}", ends[0]);
    assert!(ends[1].1 > 1.2 * ends[1].0, "a start 15 % above the unstable cycle must grow: {:?}", ends[1]);
}

/// `velum validate criticality` in a short mode: the onset, five transients
/// (too short for the checks to pass), the files, and bad input.
#[test]
fn validate_criticality_writes_its_runs_checks_and_figure() {
    let d = std::env::temp_dir().join(format!("velum-nf-{}-criticality", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let velum = || std::process::Command::new(env!("CARGO_BIN_EXE_velum"));
    let out = velum()
        .args(["validate", "criticality", "cases/fsi_beam1d.toml", "--quiet", "--set", "mesh.level=0"])
        .args(["--onset-periods", "8", "--cycle-periods", "4", "--steps-per-period", "40", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{line} {}", String::from_utf8_lossy(&out.stderr));
    assert!(line.contains("Re_c = 18.6843") && line.contains("subcritical"), "{line}");
    for f in
        ["summary.json", "criticality_runs.csv", "criticality_envelope.csv", "criticality_checks.csv", "criticality.png", "criticality.svg"]
    {
        assert!(d.join(f).is_file(), "{f} missing");
    }
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let r = &s["results"];
    assert!((r["re_c"].as_f64().unwrap() - 18.684333).abs() < 1e-5, "{}", r["re_c"]);
    assert_eq!(r["normal_form"]["criticality"], "subcritical");
    let runs = r["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    // every run to its end; the cycle runs below Re_c (subcritical) at 1 % and 2 %
    for x in runs {
        assert_eq!(x["steps_done"], x["steps"], "{x}");
    }
    let re_c = r["re_c"].as_f64().unwrap();
    assert!((runs[1]["re"].as_f64().unwrap() / re_c - 0.99).abs() < 1e-12 && (runs[3]["re"].as_f64().unwrap() / re_c - 0.98).abs() < 1e-12);
    // the starts as multiples of the predicted unstable cycle sqrt(-k (Re - Re_c))
    let k = r["normal_form"]["tip_amplitude_sq_per_re"].as_f64().unwrap();
    let a_star = (k * (runs[1]["re"].as_f64().unwrap() - re_c)).sqrt();
    assert!((runs[1]["start"].as_f64().unwrap() / a_star - 0.85).abs() < 1e-9);
    assert_eq!(r["checks"].as_array().unwrap().len(), 8);
    let _ = std::fs::remove_dir_all(&d);
    // bad input: exit 2 naming the option's field
    let out =
        velum().args(["validate", "criticality", "cases/fsi_beam1d.toml", "--quiet", "--delta", "0", "--out"]).arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("criticality.delta") && !err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Both plate models at level 0, one level: the exact c1 (Taylor jets through
/// every kernel, the moving mesh and the coupling) against the finite
/// differences of K and C, within ten times their own step sensitivity.
#[test]
fn exact_and_finite_difference_c1_agree_on_both_plate_models() {
    for file in ["cases/fsi_beam1d.toml", "cases/fsi_solid2d.toml"] {
        let nf = |d: &str| {
            let sets = ["mesh.level=0".to_string(), format!("track.normal_form={d}")];
            let mut c = velum::case::Case::load(std::path::Path::new(file), &sets).unwrap();
            if let Some(t) = c.track.as_mut() {
                t.accuracy = None;
            }
            let (_, tr) = velum::studies::fsi::onset(&c, &velum::io::Silent).unwrap();
            tr.criticality.unwrap().normal_form
        };
        let (ex, fd) = (nf("exact"), nf("finite_differences"));
        assert_eq!((ex.derivatives, fd.derivatives), ("exact (Taylor jets)", "finite differences"), "{file}");
        let d = (ex.c1() - fd.c1()).norm() / ex.c1().norm();
        println!(
            "{file}: exact c1 {:?}, finite differences {:?} (step sensitivity {:.1e}): relative difference {d:.2e}",
            ex.c1, fd.c1, fd.step_sensitivity
        );
        assert!(d < 10.0 * fd.step_sensitivity + 1e-7, "{file}: relative difference {d:.2e}");
        assert_eq!(ex.criticality, fd.criticality);
        assert!(ex.assemblies < fd.assemblies);
    }
}
