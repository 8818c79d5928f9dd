//! The onset directly: Newton on sigma(p) = Re lambda(p) = 0 with the exact
//! derivative of the tracked eigenvalue.
//!
//! At a parameter p the steady state q(p) solves r(q, 0; p) = 0 and the
//! tracked eigenpair solves J x = lambda M x (J = -K, M = C at (q(p), p)),
//! with left eigenvector w: w^H J = lambda w^H M. Differentiating
//! (J - lambda M) x = 0 along the branch and multiplying by w^H:
//!
//!   dlambda/dp = w^H G' x / (w^H M x),
//!   G(s)       = J(q + s q_p, p + s) - lambda M(q + s q_p, p + s),
//!   q_p        = dq/dp = -K^{-1} dr/dp|_q          (base-state sensitivity),
//!
//! so G' = dJ/dp|_q - lambda dM/dp|_q + (d/dq)(J - lambda M)[q_p]: the last term is
//! the second derivative of the residual in the directions (q_p, x).
//!
//! How the pieces are evaluated:
//! * dr/dp|_q by central differences in p at fixed q: exact (up to round-off)
//!   for residuals at most quadratic in p, which velum's FSI is along its path
//!   (Re St multiplies the fluid inertia, Q ~ Re scales the traction, Lambda^2 ~
//!   Re^2 only the structural mass): step `h = 1e-3 max(|p|, 1)`;
//! * G' x by central differences of the assembled K and C along (q_p, 1):
//!   exact in p as above, second order in the base-state direction (the
//!   third derivatives of r are small: an O(h_2^2) error with h_2 = 1e-4 max(|p|, 1));
//! * x and w by inverse iteration on one complex LU of J - s M at the
//!   predicted eigenvalue ([`super::eigen::tracked_pair`]).
//!
//! Newton: p_{k+1} = p_k - sigma_k / Re(dlambda/dp), the next shift
//! lambda_k + dlambda/dp (p_{k+1} - p_k), the base state continued with the
//! tangent predictor q + q_p dp. Safeguards: when a bracket [a, b] with sigma of
//! opposite signs is known, a Newton step that leaves it (or a zero or
//! non-finite derivative) is replaced by the Illinois regula-falsi point of
//! the bracket; an iterate whose eigenvector overlap with the previous one
//! falls below `min_overlap` means the branch is lost (reported, then the
//! same bracket step is taken from the last good iterate). Converged when the
//! Newton update is below `p_tol |p|`; the history of every iterate (p, sigma,
//! omega, dsigma/dp, residuals, overlap, which step was taken) is returned so
//! its quadratic convergence can be read off.

use super::continuation::{continue_to, solve_here, ContinuationSettings};
use super::eigen::{m_form, tracked_pair, EigenPair, EigenSettings, TrackedPair};
use super::linear::{SparseLu, SymbolicFactor};
use super::newton::NewtonSettings;
use crate::assembly::{Assembled, Want};
use crate::error::{Result, VelumError};
use crate::system::Parametric;
use faer::c64;
use serde::Serialize;

/// The total derivative of a tracked eigenvalue and its parts.
#[derive(Debug, Clone, Copy)]
pub struct EigenDerivative {
    /// dlambda/dp along the branch of steady states.
    pub total: c64,
    /// dlambda/dp at a frozen base state (the dJ/dp|_q and dM/dp|_q terms only).
    pub partial: c64,
    /// ||q_p||_inf.
    pub state_sensitivity: f64,
}

fn assemble_km(sys: &dyn Parametric, q: &[f64]) -> Result<Assembled> {
    let mut a = Assembled::default();
    sys.assemble(0.0, q, &vec![0.0; q.len()], Want::MATRICES, &mut a)?;
    Ok(a)
}

/// (J - lambda M) x = (-K - lambda C) x on the pattern, complex x.
fn g_apply(sys: &dyn Parametric, a: &Assembled, lambda: c64, x: &[c64]) -> Vec<c64> {
    super::eigen::pencil_apply(sys.pattern(), &a.k, &a.c, lambda, x)
}

/// dq/dp = -K^{-1} dr/dp at the converged steady state q of `sys` (its
/// parameter restored on return); `lu` is factorised with K at (q, p) here.
pub fn state_sensitivity(sys: &mut dyn Parametric, q: &[f64], sym: &SymbolicFactor, lu: &mut SparseLu<f64>) -> Result<Vec<f64>> {
    let p = sys.parameter();
    let h = 1e-3 * p.abs().max(1.0);
    let z = vec![0.0; q.len()];
    let mut a = Assembled::default();
    sys.set_parameter(p + h);
    sys.assemble(0.0, q, &z, Want::RESIDUAL, &mut a)?;
    let rp = a.r.clone();
    sys.set_parameter(p - h);
    sys.assemble(0.0, q, &z, Want::RESIDUAL, &mut a)?;
    let rm = a.r.clone();
    sys.set_parameter(p);
    let _ = sym;
    sys.assemble(0.0, q, &z, Want::ALL, &mut a)?;
    lu.factor(&a.k)?;
    let mut qp: Vec<f64> = rp.iter().zip(&rm).map(|(a, b)| -(a - b) / (2.0 * h)).collect();
    let res = lu.checked_solve(&mut qp)?;
    if !(res < 1e-8) {
        return Err(VelumError::Singular {
            what: "base-state sensitivity".into(),
            detail: format!("K q_p = -r_p solved to relative residual {res:.2e}"),
        });
    }
    Ok(qp)
}

/// dlambda/dp of the pair (lambda, x) with left eigenvector w at the steady
/// state q of `sys` (module doc); `q_p` from [`state_sensitivity`].
pub fn eigen_derivative(sys: &mut dyn Parametric, q: &[f64], q_p: &[f64], lambda: c64, x: &[c64], w: &[c64]) -> Result<EigenDerivative> {
    let p = sys.parameter();
    let h = 1e-4 * p.abs().max(1.0);
    let a0 = assemble_km(&*sys, q)?;
    let wmx = m_form(sys.pattern(), &a0.c, w, x);
    if !(wmx.norm() > 0.0) {
        return Err(VelumError::solver("eigenvalue derivative", "w^H M x = 0: the eigenvalue is defective or infinite"));
    }
    let shifted = |s: f64| -> Vec<f64> { q.iter().zip(q_p).map(|(a, b)| a + s * b).collect() };
    // along the branch
    sys.set_parameter(p + h);
    let gp = g_apply(&*sys, &assemble_km(&*sys, &shifted(h))?, lambda, x);
    let gpf = g_apply(&*sys, &assemble_km(&*sys, q)?, lambda, x);
    sys.set_parameter(p - h);
    let gm = g_apply(&*sys, &assemble_km(&*sys, &shifted(-h))?, lambda, x);
    let gmf = g_apply(&*sys, &assemble_km(&*sys, q)?, lambda, x);
    sys.set_parameter(p);
    let form = |a: &[c64], b: &[c64]| -> c64 {
        w.iter().zip(a.iter().zip(b)).fold(c64::new(0.0, 0.0), |s, (wi, (u, v))| s + wi.conj() * (u - v)) / (2.0 * h)
    };
    let total = form(&gp, &gm) / wmx;
    let partial = form(&gpf, &gmf) / wmx;
    Ok(EigenDerivative { total, partial, state_sensitivity: q_p.iter().fold(0.0f64, |m, v| m.max(v.abs())) })
}

/// Settings of the onset Newton.
#[derive(Debug, Clone, Copy)]
pub struct OnsetSettings {
    pub eigen: EigenSettings,
    pub newton: NewtonSettings,
    pub cont: ContinuationSettings,
    /// Converged when the Newton update |dp| <= p_tol |p|.
    pub p_tol: f64,
    pub max_iter: usize,
    /// Below this eigenvector overlap with the previous iterate the branch is lost.
    pub min_overlap: f64,
}

/// How an iterate's next parameter was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// p - sigma / (dsigma/dp).
    Newton,
    /// The Newton step left the bracket (or the derivative was unusable): Illinois point.
    Bracket,
    /// The branch was lost at this iterate: back to the last good one, bracket step.
    Lost,
    /// No step: converged.
    Converged,
}

/// One iterate of the onset Newton.
#[derive(Debug, Clone, Serialize)]
pub struct OnsetIterate {
    pub p: f64,
    pub sigma: f64,
    pub omega: f64,
    pub dsigma_dp: f64,
    pub domega_dp: f64,
    /// The frozen-base-state part of dsigma/dp.
    pub dsigma_dp_partial: f64,
    pub residual_rel: f64,
    pub left_residual_rel: f64,
    pub overlap: f64,
    /// Inverse iterations (or Krylov applications) of the right pair, and of the left.
    pub right_solves: usize,
    pub left_solves: usize,
    pub krylov: bool,
    /// The update that followed: p_next - p.
    pub step: f64,
    pub step_kind: StepKind,
    pub newton_iterations_base: usize,
    pub seconds: f64,
}

/// The result of the onset Newton.
#[derive(Debug, Clone, Serialize)]
pub struct OnsetNewton {
    pub p_c: f64,
    pub omega_c: f64,
    /// sigma at the last eigen solve and |p_c - p_last| (the last Newton update).
    pub sigma_last: f64,
    pub last_update: f64,
    pub converged: bool,
    pub history: Vec<OnsetIterate>,
    /// Eigen solves (complex LUs of J - s M), one per iterate.
    pub eigen_solves: usize,
    pub bracket: Option<[f64; 2]>,
    pub warnings: Vec<String>,
    #[serde(skip)]
    pub vector: Vec<c64>,
    /// The left eigenvector at the last iterate (w^H J = lambda w^H M).
    #[serde(skip)]
    pub left: Vec<c64>,
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// A start for [`onset_newton`].
pub struct OnsetStart<'a> {
    /// Predicted eigenvalue at the current parameter of the system (the shift).
    pub lambda: c64,
    /// The branch's eigenvector from a nearby parameter (same discretisation), if any.
    pub vector: Option<Vec<c64>>,
    /// Without a vector: picks the tracked pair among the Krylov pairs near the shift.
    pub select: Option<&'a dyn Fn(&[EigenPair]) -> Option<usize>>,
    /// (p, sigma) at two parameters with sigma of opposite signs, if known.
    pub bracket: Option<[(f64, f64); 2]>,
}

/// Newton on sigma(p) = 0 from the system's current parameter, whose steady
/// state `q` is converged (module doc). Leaves the system at p_c with `q` its
/// steady state there.
pub fn onset_newton(
    sys: &mut dyn Parametric,
    q: &mut Vec<f64>,
    start: OnsetStart,
    weights: &[f64],
    st: &OnsetSettings,
    mut progress: impl FnMut(&str),
) -> Result<OnsetNewton> {
    let sym = SymbolicFactor::with_kind(sys.pattern(), st.newton.lu)?;
    let mut lu = SparseLu::new(&sym);
    let mut history: Vec<OnsetIterate> = Vec::new();
    let mut warnings = Vec::new();
    let mut bracket = start.bracket;
    let mut shift = start.lambda;
    let mut x_prev = start.vector.clone();
    let mut w_last: Vec<c64> = Vec::new();
    let mut last_good: Option<(f64, Vec<f64>, Vec<c64>, c64)> = None;
    let mut illinois_side = 0i32;
    let mut converged = false;
    let mut p_c = sys.parameter();
    let mut last_update = f64::INFINITY;
    let mut base_its = 0usize;
    for _ in 0..st.max_iter {
        let t0 = std::time::Instant::now();
        let p = sys.parameter();
        let first = history.is_empty() && x_prev.is_none();
        let tp: TrackedPair = {
            let a = assemble_km(&*sys, q)?;
            tracked_pair(
                &sym,
                &a.k,
                &a.c,
                shift,
                x_prev.as_deref(),
                weights,
                st.min_overlap,
                &st.eigen,
                if first { start.select } else { None },
            )?
        };
        let lambda = tp.pair.lambda();
        let lost = tp.overlap < st.min_overlap;
        let qp = state_sensitivity(sys, q, &sym, &mut lu)?;
        let d = eigen_derivative(sys, q, &qp, lambda, &tp.pair.vector, &tp.left)?;
        let sigma = lambda.re;
        // bracket update
        if !lost {
            match bracket {
                Some([(a, fa), (b, fb)]) => {
                    if sigma.signum() == fa.signum() {
                        bracket = Some([(p, sigma), (b, if illinois_side == -1 { 0.5 * fb } else { fb })]);
                        illinois_side = -1;
                    } else if sigma.signum() == fb.signum() {
                        bracket = Some([(a, if illinois_side == 1 { 0.5 * fa } else { fa }), (p, sigma)]);
                        illinois_side = 1;
                    }
                }
                None => {
                    if let Some(h) = history.iter().rev().find(|h| h.step_kind != StepKind::Lost && h.sigma.signum() != sigma.signum()) {
                        bracket = Some([(h.p, h.sigma), (p, sigma)]);
                    }
                }
            }
        }
        let newton_step = -sigma / d.total.re;
        let in_bracket = |x: f64| match bracket {
            Some([(a, _), (b, _)]) => x >= a.min(b) && x <= a.max(b),
            None => true,
        };
        let small = !lost && (sigma == 0.0 || (newton_step.is_finite() && newton_step.abs() <= st.p_tol * p.abs().max(1e-300)));
        let (step_kind, p_next) = if small {
            (StepKind::Newton, p + if sigma == 0.0 { 0.0 } else { newton_step })
        } else if lost {
            warnings.push(format!(
                "branch lost at p = {p} (eigenvector overlap {:.3} < {}); bracket step from the last good iterate",
                tp.overlap, st.min_overlap
            ));
            let pn = match bracket {
                Some([(a, fa), (b, fb)]) => a - fa * (b - a) / (fb - fa),
                None => {
                    return Err(VelumError::not_converged("onset Newton", format!("branch lost at p = {p} and no bracket to fall back on")))
                }
            };
            (StepKind::Lost, pn)
        } else if newton_step.is_finite() && in_bracket(p + newton_step) {
            (StepKind::Newton, p + newton_step)
        } else {
            match bracket {
                Some([(a, fa), (b, fb)]) => (StepKind::Bracket, a - fa * (b - a) / (fb - fa)),
                None => {
                    return Err(VelumError::not_converged(
                        "onset Newton",
                        format!("dsigma/dp = {:.3e} at p = {p}: no usable Newton step and no bracket", d.total.re),
                    ))
                }
            }
        };
        let done = small;
        let newton_step = if sigma == 0.0 { 0.0 } else { newton_step };
        history.push(OnsetIterate {
            p,
            sigma,
            omega: lambda.im,
            dsigma_dp: d.total.re,
            domega_dp: d.total.im,
            dsigma_dp_partial: d.partial.re,
            residual_rel: tp.pair.residual_rel,
            left_residual_rel: tp.left_residual_rel,
            overlap: tp.overlap,
            right_solves: tp.right_iterations,
            left_solves: tp.left_iterations,
            krylov: tp.krylov,
            step: if done { newton_step } else { p_next - p },
            step_kind: if done { StepKind::Converged } else { step_kind },
            newton_iterations_base: base_its,
            seconds: t0.elapsed().as_secs_f64(),
        });
        progress(&format!("onset Newton {}: p = {p:.10}, sigma = {sigma:.3e}, step {:?}", history.len(), step_kind));
        if !lost {
            last_good = Some((p, q.clone(), tp.pair.vector.clone(), lambda));
        }
        if done {
            converged = true;
            p_c = p + newton_step;
            last_update = newton_step.abs();
            x_prev = Some(tp.pair.vector.clone());
            w_last = tp.left.clone();
            break;
        }
        // next iterate: base state from the last good one with the tangent predictor
        let (pg, qg, xg, lg) = last_good.clone().ok_or_else(|| VelumError::not_converged("onset Newton", "no good iterate"))?;
        let dp = p_next - pg;
        sys.set_parameter(pg);
        *q = qg.clone();
        if !lost {
            for (qi, di) in q.iter_mut().zip(&qp) {
                *qi += dp * di;
            }
        }
        sys.set_parameter(p_next);
        base_its = match solve_here(&*sys, q, &st.newton, &sym, &mut lu) {
            Ok(its) => its,
            Err(_) => {
                sys.set_parameter(pg);
                *q = qg;
                continue_to(sys, q, p_next, &st.cont, &st.newton, &sym, &mut lu, |_, _| {})?.newton_iterations
            }
        };
        shift = lg + d.total * dp;
        if lost {
            shift = lg;
        }
        x_prev = Some(xg);
        p_c = p_next;
    }
    let last = history.last().cloned().ok_or_else(|| VelumError::not_converged("onset Newton", "no iterate"))?;
    if !converged {
        warnings.push(format!(
            "onset Newton not converged to {} relative in {} iterations (last update {:.3e})",
            st.p_tol, st.max_iter, last.step
        ));
        last_update = last.step.abs();
    }
    Ok(OnsetNewton {
        p_c,
        omega_c: last.omega + last.domega_dp * (p_c - last.p),
        sigma_last: last.sigma,
        last_update,
        converged,
        eigen_solves: history.len(),
        bracket: bracket.map(|[(a, _), (b, _)]| [a.min(b), a.max(b)]),
        history,
        warnings,
        vector: x_prev.unwrap_or_default(),
        left: w_last,
        state: q.clone(),
    })
}
