//! The Hopf normal form at an onset: the first Lyapunov coefficient, which
//! says whether the bifurcation is soft (supercritical) or hard (subcritical).
//!
//! System (velum's convention, [`crate::system::System`]): r(q, dq/dt) = 0, steady
//! state q0 with r(q0, 0) = 0, K = dr/dq, C = dr/d(dq/dt) at (q0, 0), and the
//! eigenproblem J v = lambda M v with J = -K, M = C. Write Y = (u, du/dt) for
//! a perturbation and its rate, and expand the residual in Y:
//!
//!   r(q0 + u, du/dt) = K u + C du/dt + 1/2 B(Y, Y) + 1/6 T(Y, Y, Y) + ...,
//!
//! B and T the symmetric second and third derivatives of r in the combined
//! variable Y (r may depend on q through its rate terms, as the moving mesh's
//! fluid inertia does: those mixed derivatives are part of B and T).
//!
//! At the onset J v = i omega M v, w^H J = i omega w^H M, normalised by
//! ||v||_W = 1 (weights W, the caller's) and w^H M v = 1. Centre-manifold
//! ansatz with the normal form dz/dt = i omega z + c1 z |z|^2:
//!
//!   u = z v + zb vb + 1/2 z^2 h20 + z zb h11 + 1/2 zb^2 h02 + 1/2 z^2 zb h21 + ...,
//!
//! so a monomial z^j zb^k a has the rate i omega (j - k) z^j zb^k a (+ c1 z^2 zb v
//! from dz/dt at third order). In Y the directions are
//!   V = (v, i omega v),  H20 = (h20, 2 i omega h20),  H11 = (h11, 0).
//! Collecting powers:
//!
//!   z:       (K + i omega C) v = 0                              (the eigenproblem),
//!   z^2:     (K + 2 i omega C) h20 = -B(V, V),
//!   z zb:    K h11 = -B(V, Vb),
//!   z^2 zb:  1/2 (K + i omega C) h21 + c1 C v + B(V, H11) + 1/2 B(Vb, H20) + 1/2 T(V, V, Vb) = 0.
//!
//! Multiplying the last by w^H (w^H (K + i omega C) = 0) removes h21:
//!
//!   c1 = -w^H [ B(V, H11) + 1/2 B(Vb, H20) + 1/2 T(V, V, Vb) ] / (w^H C v).
//!
//! In the M dq/dt = R(q) form (R = -r, J = dR/dq, B_R = -B) this is
//! Kuznetsov's c1 = 1/2 w^H [C_R(v, v, vb) + 2 B_R(v, h11) + B_R(vb, h20)] with
//! h11 = -J^{-1} B_R(v, vb), h20 = (2 i omega M - J)^{-1} B_R(v, v), the identity
//! replaced by M. l1 = Re c1 / omega. With dlambda/dp = alpha along the branch
//! the amplitude equation is d|z|/dt = |z| (Re alpha (p - p_c) + Re c1 |z|^2):
//! Re c1 < 0 supercritical (a stable cycle of |z|^2 = -Re alpha (p - p_c) / Re c1
//! where the steady state is unstable), Re c1 > 0 subcritical (an unstable
//! cycle where it is stable). The cycle's frequency is omega + Im alpha (p - p_c)
//! + Im c1 |z|^2. c1 scales with the eigenvector's normalisation: v -> s v gives
//! c1 -> |s|^2 c1 ([`NormalForm::c1_scaled`]); |z| |v| does not change.
//!
//! Exact derivatives (the default, [`Derivatives::Exact`]): when every kernel of
//! the system evaluates its residual in Taylor jets ([`crate::elements::jet`],
//! [`System::residual_jets`]), r is evaluated along the polynomial path
//!
//!   Y(z, zb) = Y0 + z V + zb Vb + 1/2 z^2 H20 + z zb H11,
//!
//! rates included (a monomial z^j zb^k carries i omega (j - k)), in the algebra
//! of polynomials truncated to z^j zb^k, j <= 2, k <= 1. Pass 1 (the line,
//! without H20 and H11) gives B(V, V) (twice the z^2 coefficient), B(V, Vb)
//! (the z zb coefficient) and T(V, V, Vb)/2 (the z^2 zb coefficient); after the
//! h20 and h11 solves, pass 2 (the whole path) gives the z^2 zb coefficient
//! B(V, H11) + B(Vb, H20)/2 + T(V, V, Vb)/2, the bracket of c1, summed inside
//! the arithmetic (no cancellation of differences), and pass 3 (H11 alone) splits
//! it into the three terms. No step, no truncation: c1 to round-off. Cost: three
//! jet residuals, one assembly at Y0, the two LUs below.
//!
//! Finite differences (the fallback for kernels without jets, and a check:
//! [`Derivatives::FiniteDifferences`]): directional derivatives by central differences of K and C (both exact at
//! any (q, dq/dt)) along a real direction d = (d_q, d_qd):
//!
//!   B(d, X)    ~ [Kf(Y0 + h d) X - Kf(Y0 - h d) X] / (2h),
//!   T(d, d, X) ~ [Kf(Y0 + h d) X - 2 Kf(Y0) X + Kf(Y0 - h d) X] / h^2,
//!   Kf(Y) X = K(Y) X_q + C(Y) X_qd,
//!
//! with a = Re V, b = Im V: B(V, V) = B(a, a) - B(b, b) + 2 i B(a, b),
//! B(V, Vb) = B(a, a) + B(b, b), T(V, V, Vb) = T(a, a, a) + T(b, b, a)
//! + i [T(a, a, b) + T(b, b, b)], B(V, H) = B(a, H) + i B(b, H),
//! B(Vb, H) = B(a, H) - i B(b, H) (complex X split in real and imaginary
//! parts). Both truncation errors are O(h^2); h = step (1 + ||q0||_inf) / ||d||_inf.
//! Round-off is ~ eps ||K|| ||X|| / h^2 in T, large on fine meshes (stiff
//! structure, small cells), and the three terms of c1 cancel to 1e-4 of their
//! size on the moving mesh, so the step matters: c1 is evaluated at
//! h_k = step 10^(k/2), k = -1, 0, 1 (step = 10^-2 by default: the plateau
//! between round-off and truncation of both plate models from level 0 to 2;
//! the wider scan 10^-3.5 ... 10^-1 that chose it is in docs/criticality.md), neighbours are
//! combined by Richardson (c1_R = (10 c1(h) - c1(sqrt(10) h)) / 9, O(h^4)), and
//! the reported c1 is the candidate, a c1_R or a raw c1(h_k), that changes least
//! over a decade of steps (c1_R(h_k) against c1_R(h_{k+1}); c1(h_k) against
//! c1(h_{k-1}) and c1(h_{k+1})); that change, relative to |c1|, is the step
//! sensitivity. When that is above `target_sensitivity` (1e-4) with the best
//! value at the largest steps (round-off dominated, the 2-d solid's level 2),
//! the scan is extended by half decades up to `max_step` (by default it is not:
//! max_step = 10^-1.5, the window's top). One step costs 4 evaluations of the
//! element matrices (the 4 perturbed states), and none of them is assembled:
//! [`System::products`] forms Kf(Y) a, Kf(Y) b and K(Y)^T wb, C(Y)^T wb
//! (wb = conj w) element by element, which serves both passes, since the second
//! pass needs only the projections
//!   w^H B(d, H) ~ [ (K+^T wb - K-^T wb) . H_q + (C+^T wb - C-^T wb) . H_qd ] / (2h)
//! for H = H11, H20 not known before the h20, h11 solves; plus one assembly at Y0.
//! Factorisations: one complex LU of K + 2 i omega C (= 2 i omega M - J) and one
//! real LU of K, reused by every step.
//!
//! Not decisive: |Re c1| <= `decisive_tol` |c1| (Re c1 about zero: a Bautin point
//! nearby, the cubic normal form does not decide) or |Re c1| <= 10 times the step
//! scan's change (finite differences only: they do not resolve its sign).

use super::linear::{LuKind, SparseLu, SymbolicFactor};
use crate::assembly::{Assembled, Products, Want};
use crate::error::{Result, VelumError};
use crate::system::System;
use faer::c64;
use faer::sparse::SymbolicSparseColMat;
use serde::Serialize;
use std::time::Instant;

/// Settings of the normal-form computation.
#[derive(Debug, Clone, Copy)]
pub struct NormalFormSettings {
    /// Relative finite-difference step (module doc).
    pub step: f64,
    /// Scan the steps step / sqrt(10) and step sqrt(10) too (the step sensitivity).
    pub scan: bool,
    /// |Re c1| / |c1| below which no verdict is given.
    pub decisive_tol: f64,
    /// While the step sensitivity is above this and the best steps are the largest
    /// scanned, the scan is extended upwards by half decades up to `max_step`.
    pub target_sensitivity: f64,
    pub max_step: f64,
    pub lu: LuKind,
    /// How B and T are evaluated.
    pub derivatives: Derivatives,
}

/// [`NormalForm::derivatives`] of the two routes.
pub const EXACT: &str = "exact (Taylor jets)";
pub const FINITE_DIFFERENCES: &str = "finite differences";

/// How the normal form's second and third derivatives are evaluated (`track.normal_form`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Derivatives {
    /// Exact, by Taylor jets, where every kernel of the system has them; else finite differences.
    #[default]
    Exact,
    /// Finite differences of K and C over the step scan (a check of the exact route).
    FiniteDifferences,
}

impl Derivatives {
    /// Whether this is the default (for `skip_serializing_if`).
    pub fn is_default(&self) -> bool {
        *self == Derivatives::default()
    }
}

impl Default for NormalFormSettings {
    fn default() -> Self {
        NormalFormSettings {
            step: 1e-2,
            scan: true,
            decisive_tol: 1e-3,
            target_sensitivity: 1e-4,
            max_step: 0.031_622_776_601_683_79,
            lu: LuKind::default(),
            derivatives: Derivatives::Exact,
        }
    }
}

/// Soft or hard onset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criticality {
    /// Re c1 < 0: a stable limit cycle grows like sqrt(p - p_c) (soft onset).
    Supercritical,
    /// Re c1 > 0: an unstable cycle below the onset, a jump above it (hard onset, hysteresis).
    Subcritical,
    /// Re c1 too small against its terms or the step scan: the cubic normal form does not decide.
    NotDecisive,
}

impl Criticality {
    pub fn as_str(self) -> &'static str {
        match self {
            Criticality::Supercritical => "supercritical",
            Criticality::Subcritical => "subcritical",
            Criticality::NotDecisive => "not_decisive",
        }
    }
}

/// c1 at one finite-difference step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StepPoint {
    pub step: f64,
    pub c1: [f64; 2],
    /// Richardson with the next step: (10 c1(h) - c1(sqrt(10) h)) / 9.
    pub extrapolated: Option<[f64; 2]>,
}

/// The Hopf normal form at an onset.
#[derive(Debug, Clone, Serialize)]
pub struct NormalForm {
    /// The onset frequency (the eigenvalue i omega).
    pub omega: f64,
    /// c1 = [Re, Im] (normalisation ||v||_W = 1, w^H M v = 1).
    pub c1: [f64; 2],
    /// l1 = Re c1 / omega.
    pub l1: f64,
    pub criticality: Criticality,
    /// The three parts of c1: -w^H T(V, V, Vb)/2, -w^H B(V, H11), -w^H B(Vb, H20)/2.
    pub terms: [[f64; 2]; 3],
    /// |Re c1| / (sum of the terms' magnitudes): how much the three terms cancel
    /// (they do strongly on a moving mesh; not a criterion, see `step_sensitivity`).
    pub relative_re_c1: f64,
    /// dlambda/dp at the onset, if given.
    pub alpha: Option<[f64; 2]>,
    /// |z|^2 / (p - p_c) = -Re alpha / Re c1 on the cycle (positive: the cycle lies at p > p_c).
    pub z_sq_per_p: Option<f64>,
    /// d omega / dp along the cycle: Im alpha - Im c1 Re alpha / Re c1.
    pub omega_per_p_on_cycle: Option<f64>,
    /// How B and T were evaluated: "exact (Taylor jets)" or "finite differences".
    pub derivatives: &'static str,
    /// The step of the reported value (the smaller one of a Richardson pair; 0 when exact).
    pub step: f64,
    /// c1 at the scanned steps.
    pub scan: Vec<StepPoint>,
    /// The reported value's change over a decade of steps, relative to |c1| (NaN without a
    /// scan; 0 with exact derivatives, which have no step).
    pub step_sensitivity: f64,
    /// Relative residuals of the pair: ||(J - i omega M) v||, ||(J - i omega M)^H w|| (scaled as the eigen solver's).
    pub right_residual_rel: f64,
    pub left_residual_rel: f64,
    /// Relative residuals of the h20 and h11 solves (at the reported step).
    pub h20_residual: f64,
    pub h11_residual: f64,
    /// Evaluations of K and C (one assembly at the onset state, the rest element products at perturbed states), and the times.
    pub assemblies: usize,
    pub complex_lu_seconds: f64,
    pub real_lu_seconds: f64,
    pub seconds: f64,
    /// How v and w are normalised.
    pub normalisation: &'static str,
    /// The normalised right eigenvector.
    #[serde(skip)]
    pub v: Vec<c64>,
    #[serde(skip)]
    pub h20: Vec<c64>,
    #[serde(skip)]
    pub h11: Vec<f64>,
}

impl NormalForm {
    pub fn c1(&self) -> c64 {
        c64::new(self.c1[0], self.c1[1])
    }
    /// Whether the derivatives were exact, or the finite differences' step sensitivity.
    pub fn derivative_note(&self) -> String {
        if self.derivatives == EXACT {
            "exact derivatives".into()
        } else {
            format!("step sensitivity {:.1e}", self.step_sensitivity)
        }
    }
    /// c1 for the eigenvector s v (c1 |s|^2).
    pub fn c1_scaled(&self, s: f64) -> c64 {
        self.c1() * (s * s)
    }
}

/// An onset as an onset Newton or a sweep gives it: the steady state q at the
/// onset parameter, the eigenvalue i omega (either sign) with its right
/// eigenvector, and where known the left eigenvector and dlambda/dp.
#[derive(Clone, Copy)]
pub struct Onset<'a> {
    pub q: &'a [f64],
    pub omega: f64,
    pub right: &'a [c64],
    pub left: Option<&'a [c64]>,
    pub alpha: Option<c64>,
}

/// The onset written for +i omega (the normal form's convention): omega > 0,
/// the vectors and alpha conjugated when the given omega is negative.
pub struct PositiveOnset {
    pub omega: f64,
    pub right: Vec<c64>,
    pub left: Option<Vec<c64>>,
    pub alpha: Option<c64>,
}

impl Onset<'_> {
    /// The onset for +i omega.
    pub fn positive(&self) -> PositiveOnset {
        let cj = |x: &[c64]| x.iter().map(|z| z.conj()).collect::<Vec<_>>();
        if self.omega < 0.0 {
            PositiveOnset { omega: -self.omega, right: cj(self.right), left: self.left.map(cj), alpha: self.alpha.map(|a| a.conj()) }
        } else {
            PositiveOnset { omega: self.omega, right: self.right.to_vec(), left: self.left.map(|w| w.to_vec()), alpha: self.alpha }
        }
    }
}

/// The onset the normal form is computed at.
pub struct HopfPoint<'a> {
    /// Steady state (r(q, 0) = 0) at the onset parameter.
    pub q: &'a [f64],
    /// The onset eigenvalue i omega (omega > 0) and its right and left eigenvectors.
    pub omega: f64,
    pub right: &'a [c64],
    pub left: &'a [c64],
    /// dlambda/dp along the branch of steady states, if known.
    pub alpha: Option<c64>,
    /// Weights of the normalisation ||v||_W = 1 (empty: all ones).
    pub weights: &'a [f64],
}

/// A real direction in Y = (u, du/dt).
#[derive(Debug, Clone)]
pub struct Dir {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
}

/// A complex direction in Y.
#[derive(Debug, Clone)]
struct CDir {
    q: Vec<c64>,
    qd: Vec<c64>,
}

impl CDir {
    fn re(&self) -> Dir {
        Dir { q: self.q.iter().map(|z| z.re).collect(), qd: self.qd.iter().map(|z| z.re).collect() }
    }
    fn im(&self) -> Dir {
        Dir { q: self.q.iter().map(|z| z.im).collect(), qd: self.qd.iter().map(|z| z.im).collect() }
    }
}

/// K x + C y on the pattern.
fn kf_apply(pattern: &SymbolicSparseColMat<usize>, k: &[f64], c: &[f64], x: &Dir) -> Vec<f64> {
    let cp = pattern.col_ptr();
    let ri = pattern.row_idx();
    let mut y = vec![0.0; pattern.nrows()];
    for j in 0..pattern.ncols() {
        let (xq, xd) = (x.q[j], x.qd[j]);
        for p in cp[j]..cp[j + 1] {
            y[ri[p]] += k[p] * xq + c[p] * xd;
        }
    }
    y
}

fn mat_of(sys: &dyn System, q: &[f64], qd: &[f64]) -> Result<Assembled> {
    let mut a = Assembled::default();
    sys.assemble(0.0, q, qd, Want::MATRICES, &mut a)?;
    if a.k.iter().chain(&a.c).any(|x| !x.is_finite()) {
        return Err(VelumError::solver("normal form", "non-finite K or C at a perturbed state"));
    }
    Ok(a)
}

fn inf_norm(d: &Dir) -> f64 {
    d.q.iter().chain(&d.qd).fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The absolute step along `d` for the relative `step` at q0.
fn abs_step(q0: &[f64], d: &Dir, step: f64) -> f64 {
    let q0n = q0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    step * (1.0 + q0n) / inf_norm(d).max(1e-300)
}

/// Products with K and C at Y0 + h d and Y0 - h d (Y0 = (q0, 0)), formed
/// element by element without the matrices ([`System::products`]): Kf(Y0 +- h d) X
/// for the forward directions X (first pass) and K(Y0 +- h d)^T wb, C(..)^T wb
/// for wb = conj(w) (the second pass needs only w^H B(d, H) for the H not
/// known yet: w^H Kf(Y) H = (K^T wb) . H_q + (C^T wb) . H_qd).
pub(crate) struct Perturbed {
    plus: Products,
    minus: Products,
    h: f64,
}

fn finite(p: &Products) -> bool {
    p.forward.iter().flatten().chain(p.adjoint.iter().flat_map(|(k, c)| k.iter().chain(c))).all(|x| x.is_finite())
}

impl Perturbed {
    /// The products at Y0 +- h d; `adjoint` holds Re w and Im w (or nothing).
    pub fn new(sys: &dyn System, q0: &[f64], d: &Dir, h: f64, forward: &[Dir], adjoint: &[&[f64]]) -> Result<Self> {
        let shifted = |s: f64| -> (Vec<f64>, Vec<f64>) {
            (q0.iter().zip(&d.q).map(|(a, b)| a + s * b).collect(), d.qd.iter().map(|b| s * b).collect())
        };
        let fw: Vec<(&[f64], &[f64])> = forward.iter().map(|x| (&x.q[..], &x.qd[..])).collect();
        let at = |s: f64| -> Result<Products> {
            let (q, qd) = shifted(s);
            let p = sys.products(0.0, &q, &qd, &fw, adjoint)?;
            if !finite(&p) {
                return Err(VelumError::solver("normal form", "non-finite K or C at a perturbed state"));
            }
            Ok(p)
        };
        Ok(Perturbed { plus: at(h)?, minus: at(-h)?, h })
    }

    /// For each forward direction X: ( B(d, X), T(d, d, X) ), T only when `k0x` = Kf(Y0) X is given.
    pub(crate) fn derivatives(&self, k0x: Option<&[Vec<f64>]>) -> Vec<(Vec<f64>, Option<Vec<f64>>)> {
        let h = self.h;
        self.plus
            .forward
            .iter()
            .zip(&self.minus.forward)
            .enumerate()
            .map(|(i, (p, m))| {
                let b = p.iter().zip(m).map(|(a, b)| (a - b) / (2.0 * h)).collect();
                let t = k0x.map(|k0| p.iter().zip(m).zip(&k0[i]).map(|((a, b), z)| (a - 2.0 * z + b) / (h * h)).collect());
                (b, t)
            })
            .collect()
    }

    /// w^H B(d, X) for a complex direction X = (x_q, x_qd) (needs the adjoint products of Re w, Im w).
    fn projected(&self, xq: &[c64], xd: &[c64]) -> c64 {
        let (pr, pi) = (&self.plus.adjoint[0], &self.plus.adjoint[1]);
        let (mr, mi) = (&self.minus.adjoint[0], &self.minus.adjoint[1]);
        let mut s = c64::new(0.0, 0.0);
        for j in 0..xq.len() {
            // (K^T wb)_j = (K^T Re w)_j - i (K^T Im w)_j, differenced
            let zk = c64::new(pr.0[j] - mr.0[j], -(pi.0[j] - mi.0[j]));
            let zc = c64::new(pr.1[j] - mr.1[j], -(pi.1[j] - mi.1[j]));
            s += zk * xq[j] + zc * xd[j];
        }
        s / (2.0 * self.h)
    }
}

/// Central differences along the real direction `d` at (q0, 0): for each X in
/// `xs`, ( B(d, X), T(d, d, X) ) (module doc), with the absolute step `h`.
/// `k0x` are Kf(Y0) X (needed by T only; None: T is not computed).
pub fn directional_derivatives(
    sys: &dyn System,
    q0: &[f64],
    d: &Dir,
    xs: &[Dir],
    h: f64,
    k0x: Option<&[Vec<f64>]>,
) -> Result<Vec<(Vec<f64>, Option<Vec<f64>>)>> {
    Ok(Perturbed::new(sys, q0, d, h, xs, &[])?.derivatives(k0x))
}

fn wdot(w: &[c64], x: &[c64]) -> c64 {
    w.iter().zip(x).fold(c64::new(0.0, 0.0), |s, (a, b)| s + a.conj() * b)
}

/// h20 = (K + 2 i omega C)^-1 (-B(V, V)) and h11 = K^-1 (-B(V, Vb)) from their
/// right-hand sides, with the relative residuals of the two solves; an error
/// when either is singular (2 i omega or 0 (nearly) an eigenvalue).
fn solve_h(
    lu_c: &mut SparseLu<c64>,
    lu_r: &mut SparseLu<f64>,
    mut h20: Vec<c64>,
    mut h11: Vec<f64>,
) -> Result<(Vec<c64>, Vec<f64>, f64, f64)> {
    let h20_res = lu_c.checked_solve(&mut h20)?;
    let h11_res = lu_r.checked_solve(&mut h11)?;
    if !(h20_res < 1e-8 && h11_res < 1e-8) {
        return Err(VelumError::Singular {
            what: "normal form".into(),
            detail: format!("h20 solve residual {h20_res:.2e}, h11 solve residual {h11_res:.2e}: 2 i omega or 0 is (nearly) an eigenvalue"),
        });
    }
    Ok((h20, h11, h20_res, h11_res))
}

/// One evaluation of c1 at the relative step `step`.
struct AtStep {
    c1: c64,
    terms: [c64; 3],
    h20: Vec<c64>,
    h11: Vec<f64>,
    h20_res: f64,
    h11_res: f64,
}

#[allow(clippy::too_many_arguments)]
fn c1_at_step(
    sys: &dyn System,
    q0: &[f64],
    omega: f64,
    vv: &CDir,
    w: &[c64],
    wcv: c64,
    k0: &Assembled,
    lu_c: &mut SparseLu<c64>,
    lu_r: &mut SparseLu<f64>,
    step: f64,
    assemblies: &mut usize,
) -> Result<AtStep> {
    let pat = sys.pattern();
    let n = q0.len();
    let (a, b) = (vv.re(), vv.im());
    let k0x = vec![kf_apply(pat, &k0.k, &k0.c, &a), kf_apply(pat, &k0.k, &k0.c, &b)];
    let ha = abs_step(q0, &a, step);
    let hb = abs_step(q0, &b, step);
    let xs = [a.clone(), b.clone()];
    // the four perturbed states serve both passes (forward products with a, b;
    // adjoint products with Re w, Im w)
    let wre: Vec<f64> = w.iter().map(|z| z.re).collect();
    let wim: Vec<f64> = w.iter().map(|z| z.im).collect();
    let adj = [&wre[..], &wim[..]];
    let pa = Perturbed::new(sys, q0, &a, ha, &xs, &adj)?;
    let pb = Perturbed::new(sys, q0, &b, hb, &xs, &adj)?;
    *assemblies += 4;
    let da = pa.derivatives(Some(&k0x));
    let db = pb.derivatives(Some(&k0x));
    let (baa, taaa) = (&da[0].0, da[0].1.as_ref().unwrap_or(&da[0].0));
    let (bab, taab) = (&da[1].0, da[1].1.as_ref().unwrap_or(&da[1].0));
    let (bba, tbba) = (&db[0].0, db[0].1.as_ref().unwrap_or(&db[0].0));
    let (bbb, tbbb) = (&db[1].0, db[1].1.as_ref().unwrap_or(&db[1].0));
    // B(V, V), B(V, Vb), T(V, V, Vb)
    let bvv: Vec<c64> = (0..n).map(|i| c64::new(baa[i] - bbb[i], bab[i] + bba[i])).collect();
    let bvvb: Vec<f64> = (0..n).map(|i| baa[i] + bbb[i]).collect();
    let tvvv: Vec<c64> = (0..n).map(|i| c64::new(taaa[i] + tbba[i], taab[i] + tbbb[i])).collect();
    // h20: (K + 2 i omega C) h20 = -B(V, V); h11: K h11 = -B(V, Vb)
    let (h20, h11, h20_res, h11_res) = solve_h(lu_c, lu_r, bvv.iter().map(|z| -z).collect(), bvvb.iter().map(|z| -z).collect())?;
    // second pass, projected on w: w^H B(a, H), w^H B(b, H) for H11 = (h11, 0) and
    // H20 = (h20, 2 i omega h20)
    let zero = vec![c64::new(0.0, 0.0); n];
    let h11c: Vec<c64> = h11.iter().map(|x| c64::new(*x, 0.0)).collect();
    let h20d: Vec<c64> = h20.iter().map(|z| z * c64::new(0.0, 2.0 * omega)).collect();
    // w^H B(V, H11) = w^H B(a, H11) + i w^H B(b, H11)
    let wbvh11 = pa.projected(&h11c, &zero) + c64::new(0.0, 1.0) * pb.projected(&h11c, &zero);
    // w^H B(Vb, H20) = w^H B(a, H20) - i w^H B(b, H20)
    let wbvbh20 = pa.projected(&h20, &h20d) - c64::new(0.0, 1.0) * pb.projected(&h20, &h20d);
    let t1 = -wdot(w, &tvvv) * 0.5 / wcv;
    let t2 = -wbvh11 / wcv;
    let t3 = -wbvbh20 * 0.5 / wcv;
    Ok(AtStep { c1: t1 + t2 + t3, terms: [t1, t2, t3], h20, h11, h20_res, h11_res })
}

/// c1 with exact B and T: the residual in Taylor jets along the line
/// Y0 + z V + zb Vb gives B(V, V) (twice the z^2 coefficient), B(V, Vb) (z zb)
/// and T(V, V, Vb)/2 (z^2 zb); along the path with h20 and h11 added the z^2 zb
/// coefficient is the whole bracket of c1, and with h11 alone it gives B(V, H11)
/// for the split into terms. None when the system has no jet residual.
#[allow(clippy::too_many_arguments)]
fn c1_exact(
    sys: &dyn System,
    q0: &[f64],
    omega: f64,
    v: &[c64],
    w: &[c64],
    wcv: c64,
    lu_c: &mut SparseLu<c64>,
    lu_r: &mut SparseLu<f64>,
    assemblies: &mut usize,
) -> Result<Option<AtStep>> {
    use crate::elements::jet::{Jet, Z1ZB, Z2, Z2ZB};
    let n = q0.len();
    let zero = c64::new(0.0, 0.0);
    let iw = c64::new(0.0, omega);
    // the path q = q0 + z v + zb vb + z^2 h20 / 2 + z zb h11, its rate (dz/dt = i omega z)
    let path = |h20: Option<&[c64]>, h11: Option<&[f64]>| -> (Vec<Jet>, Vec<Jet>) {
        (0..n)
            .map(|i| {
                let (a, b) = (h20.map_or(zero, |h| h[i] * 0.5), h11.map_or(zero, |h| c64::new(h[i], 0.0)));
                let q = Jet::new([c64::new(q0[i], 0.0), v[i], a, v[i].conj(), b, zero]);
                let qd = Jet::new([zero, iw * v[i], iw * a * 2.0, -iw * v[i].conj(), zero, zero]);
                (q, qd)
            })
            .unzip()
    };
    let (q, qd) = path(None, None);
    let Some(r1) = sys.residual_jets(0.0, &q, &qd)? else {
        return Ok(None);
    };
    *assemblies += 1;
    let t_half: Vec<c64> = r1.iter().map(|j| j.0[Z2ZB]).collect();
    let (h20, h11, h20_res, h11_res) =
        solve_h(lu_c, lu_r, r1.iter().map(|j| -j.0[Z2] * 2.0).collect(), r1.iter().map(|j| -j.0[Z1ZB].re).collect())?;
    drop(r1);
    let bracket = |h20: Option<&[c64]>, h11: Option<&[f64]>| -> Result<c64> {
        let (q, qd) = path(h20, h11);
        let r = sys.residual_jets(0.0, &q, &qd)?.ok_or_else(|| VelumError::solver("normal form", "the jet residual vanished"))?;
        let s: Vec<c64> = r.iter().map(|j| j.0[Z2ZB]).collect();
        Ok(wdot(w, &s))
    };
    let full = bracket(Some(&h20), Some(&h11))?;
    let with_h11 = bracket(None, Some(&h11))?;
    *assemblies += 2;
    let wt = wdot(w, &t_half);
    // c1 = -w^H [B(V, H11) + B(Vb, H20)/2 + T(V, V, Vb)/2] / (w^H C v)
    let c1 = -full / wcv;
    let t1 = -wt / wcv;
    let t2 = -(with_h11 - wt) / wcv;
    let t3 = -(full - with_h11) / wcv;
    Ok(Some(AtStep { c1, terms: [t1, t2, t3], h20, h11, h20_res, h11_res }))
}

/// The reported c1 of a step scan (module doc): (index of its step, c1, its change
/// over a decade of steps, the Richardson values of neighbouring steps).
fn pick_step(raw: &[(f64, AtStep)]) -> (usize, c64, f64, Vec<c64>) {
    let rich: Vec<c64> = raw.windows(2).map(|w| (w[0].1.c1 * 10.0 - w[1].1.c1) / 9.0).collect();
    // candidates, each with its change over a decade of steps: a Richardson value
    // (rich_k against rich_{k+1}: steps h_k..h_{k+2}) or a raw value (c1(h_{k+1})
    // against c1(h_k) and c1(h_{k+2})); the one that changes least is reported
    let mut cands: Vec<(usize, c64, f64)> = Vec::new();
    for k in 0..rich.len().saturating_sub(1) {
        cands.push((k, rich[k], (rich[k] - rich[k + 1]).norm()));
    }
    for k in 0..raw.len().saturating_sub(2) {
        let m = raw[k + 1].1.c1;
        cands.push((k + 1, m, (raw[k].1.c1 - m).norm().max((raw[k + 2].1.c1 - m).norm())));
    }
    let (best, c1, spread) = cands.iter().copied().min_by(|a, b| a.2.total_cmp(&b.2)).unwrap_or((0, raw[0].1.c1, f64::NAN));
    (best, c1, spread, rich)
}

/// c1 by finite differences of K and C over the step scan (module doc):
/// (the reported evaluation, c1, its change over a decade of steps, its step, the scan).
#[allow(clippy::too_many_arguments)]
fn fd_scan(
    sys: &dyn System,
    pt: &HopfPoint,
    st: &NormalFormSettings,
    omega: f64,
    v: &[c64],
    w: &[c64],
    wcv: c64,
    k0: &Assembled,
    lu_c: &mut SparseLu<c64>,
    lu_r: &mut SparseLu<f64>,
    assemblies: &mut usize,
) -> Result<(AtStep, c64, f64, f64, Vec<StepPoint>)> {
    let lam = c64::new(0.0, omega);
    let vv = CDir { q: v.to_vec(), qd: v.iter().map(|z| z * lam).collect() };
    // c1 at the steps step 10^(k/2), k = -2..=2; Richardson on neighbours (ratio sqrt(10),
    // O(h^2) error removed); the reported value is the extrapolation of the pair whose
    // extrapolation changes least to the next one (the plateau between round-off and truncation)
    let mut ks: Vec<f64> = if st.scan { vec![-1.0, 0.0, 1.0] } else { vec![0.0] };
    let mut raw = Vec::new();
    for k in &ks {
        let s = st.step * 10f64.powf(0.5 * k);
        let r = c1_at_step(sys, pt.q, omega, &vv, w, wcv, k0, lu_c, lu_r, s, assemblies)?;
        raw.push((s, r));
    }
    let (mut best, mut c1, mut spread, mut rich) = pick_step(&raw);
    // round-off dominated up to the largest step (fine meshes): extend the scan upwards
    while st.scan && spread > st.target_sensitivity * c1.norm() && best + 3 >= raw.len() {
        let k = ks.last().copied().unwrap_or(0.0) + 1.0;
        let s = st.step * 10f64.powf(0.5 * k);
        if s > st.max_step {
            break;
        }
        let r = c1_at_step(sys, pt.q, omega, &vv, w, wcv, k0, lu_c, lu_r, s, assemblies)?;
        ks.push(k);
        raw.push((s, r));
        (best, c1, spread, rich) = pick_step(&raw);
    }
    let mut scan: Vec<StepPoint> = raw.iter().map(|(s, r)| StepPoint { step: *s, c1: [r.c1.re, r.c1.im], extrapolated: None }).collect();
    for (i, r) in rich.iter().enumerate() {
        scan[i].extrapolated = Some([r.re, r.im]);
    }
    let main = raw.swap_remove(best).1;
    let step_used = ks.get(best).map(|k| st.step * 10f64.powf(0.5 * k)).unwrap_or(st.step);
    Ok((main, c1, spread, step_used, scan))
}

/// The Hopf normal form of `sys` at the onset `pt` (module doc).
pub fn hopf_normal_form(sys: &dyn System, pt: &HopfPoint, st: &NormalFormSettings) -> Result<NormalForm> {
    let t0 = Instant::now();
    let n = sys.n_dofs();
    if pt.q.len() != n || pt.right.len() != n || pt.left.len() != n || !(pt.weights.is_empty() || pt.weights.len() == n) {
        return Err(VelumError::solver("normal form", "state, eigenvectors or weights do not match the system size"));
    }
    if !(pt.omega.is_finite() && pt.omega > 0.0) {
        return Err(VelumError::solver("normal form", format!("the onset frequency must be positive (got {})", pt.omega)));
    }
    if !(st.step.is_finite() && st.step > 0.0 && st.step <= st.max_step && st.max_step <= 0.5) {
        return Err(VelumError::solver("normal form", format!("finite-difference step {} outside (0, 0.1)", st.step)));
    }
    let omega = pt.omega;
    let pat = sys.pattern();
    let k0 = mat_of(sys, pt.q, &vec![0.0; n])?;
    let mut assemblies = 1;
    // normalise: ||v||_W = 1, then w^H M v = 1
    let wt = |i: usize| if pt.weights.is_empty() { 1.0 } else { pt.weights[i] };
    let vn = (0..n).map(|i| pt.right[i].norm_sqr() * wt(i)).sum::<f64>().sqrt();
    if !(vn > 0.0 && vn.is_finite()) {
        return Err(VelumError::solver("normal form", "the right eigenvector has zero (weighted) norm"));
    }
    let v: Vec<c64> = pt.right.iter().map(|z| z / vn).collect();
    let wcv = super::eigen::m_form(pat, &k0.c, pt.left, &v);
    if !(wcv.norm() > 0.0 && wcv.re.is_finite()) {
        return Err(VelumError::solver("normal form", "w^H M v = 0: the onset eigenvalue is defective or infinite"));
    }
    let w: Vec<c64> = pt.left.iter().map(|z| z / wcv.conj()).collect();
    let wcv = super::eigen::m_form(pat, &k0.c, &w, &v);
    // residuals of the pair at i omega
    let lam = c64::new(0.0, omega);
    let jn = super::eigen::norm1(pat, &k0.k);
    let mn = super::eigen::norm1(pat, &k0.c);
    let scale = jn + omega * mn;
    let nrm = |x: &[c64]| x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
    let right_res = nrm(&super::eigen::pencil_apply(pat, &k0.k, &k0.c, lam, &v)) / (scale * nrm(&v)).max(1e-300);
    let left_res = nrm(&super::eigen::pencil_apply_adjoint(pat, &k0.k, &k0.c, lam, &w)) / (scale * nrm(&w)).max(1e-300);
    // factorisations: K + 2 i omega C and K
    let sym = SymbolicFactor::with_kind(pat, st.lu)?;
    let tc = Instant::now();
    let mut lu_c = SparseLu::<c64>::new(&sym);
    let vals: Vec<c64> = k0.k.iter().zip(&k0.c).map(|(k, c)| c64::new(*k, 2.0 * omega * c)).collect();
    lu_c.factor(&vals)?;
    drop(vals);
    let complex_lu_seconds = tc.elapsed().as_secs_f64();
    let tr = Instant::now();
    let mut lu_r = SparseLu::<f64>::new(&sym);
    lu_r.factor(&k0.k)?;
    let real_lu_seconds = tr.elapsed().as_secs_f64();
    let exact = if st.derivatives == Derivatives::Exact {
        c1_exact(sys, pt.q, omega, &v, &w, wcv, &mut lu_c, &mut lu_r, &mut assemblies)?
    } else {
        None
    };
    let (derivatives, (main, c1, spread, step_used, scan)) = match exact {
        Some(e) => {
            let c1 = e.c1;
            (EXACT, (e, c1, 0.0, 0.0, Vec::new()))
        }
        None => (FINITE_DIFFERENCES, fd_scan(sys, pt, st, omega, &v, &w, wcv, &k0, &mut lu_c, &mut lu_r, &mut assemblies)?),
    };
    let term_scale = main.terms.iter().map(|t| t.norm()).sum::<f64>();
    let relative_re_c1 = c1.re.abs() / term_scale.max(1e-300);
    let fd_bound = if spread.is_finite() { 10.0 * spread } else { 0.0 };
    let criticality = if !(c1.re.is_finite()) || c1.re.abs() <= st.decisive_tol * c1.norm() || c1.re.abs() <= fd_bound {
        Criticality::NotDecisive
    } else if c1.re < 0.0 {
        Criticality::Supercritical
    } else {
        Criticality::Subcritical
    };
    let decisive = criticality != Criticality::NotDecisive;
    let z_sq_per_p = pt.alpha.filter(|_| decisive).map(|a| -a.re / c1.re);
    let omega_per_p_on_cycle = pt.alpha.filter(|_| decisive).map(|a| a.im - c1.im * a.re / c1.re);
    Ok(NormalForm {
        omega,
        c1: [c1.re, c1.im],
        l1: c1.re / omega,
        criticality,
        terms: main.terms.map(|t| [t.re, t.im]),
        relative_re_c1,
        alpha: pt.alpha.map(|a| [a.re, a.im]),
        z_sq_per_p,
        omega_per_p_on_cycle,
        derivatives,
        step: step_used,
        scan,
        step_sensitivity: spread / c1.norm().max(1e-300),
        right_residual_rel: right_res,
        left_residual_rel: left_res,
        h20_residual: main.h20_res,
        h11_residual: main.h11_res,
        assemblies,
        complex_lu_seconds,
        real_lu_seconds,
        seconds: t0.elapsed().as_secs_f64(),
        normalisation: "||v||_W = 1, w^H M v = 1",
        v,
        h20: main.h20,
        h11: main.h11,
    })
}
