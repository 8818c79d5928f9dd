//! Natural-parameter continuation of steady states r(q, 0; p) = 0.
//!
//! From a converged (q_k, p_k), step to p_{k+1} = p_k + dp with the secant
//! predictor q_pred = q_k + (q_k - q_{k-1}) dp/dp_prev and correct with Newton.
//! On Newton failure the step is halved (and reported); after an easy solve
//! (<= `easy_iterations`) it grows by `grow` up to `max_step`. The parameter is
//! whatever the system exposes through [`crate::system::Parametric`] (Re for the FSI models,
//! with Q and Lambda^2 moving along the case's path).

use super::linear::{SparseLu, SymbolicFactor};
use super::newton::{self, NewtonSettings};
use super::time::SteadyProblem;
use crate::error::{Result, VelumError};
use crate::system::{Parametric, System};
use serde::Serialize;

/// Step control.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ContinuationSettings {
    pub initial_step: f64,
    pub min_step: f64,
    pub max_step: f64,
    pub grow: f64,
    pub easy_iterations: usize,
}

impl Default for ContinuationSettings {
    fn default() -> Self {
        ContinuationSettings { initial_step: 5.0, min_step: 1e-3, max_step: 50.0, grow: 1.5, easy_iterations: 4 }
    }
}

/// One accepted or rejected continuation step.
#[derive(Debug, Clone, Serialize)]
pub struct ContinuationStep {
    pub parameter: f64,
    pub accepted: bool,
    pub newton_iterations: usize,
    pub note: String,
}

/// What a continuation did.
#[derive(Debug, Clone, Serialize, Default)]
pub struct ContinuationReport {
    pub steps: Vec<ContinuationStep>,
    pub halvings: usize,
    pub newton_iterations: usize,
    /// Wall time of the numeric LU factorisations of all Newton iterations.
    pub lu_seconds: f64,
    pub seconds: f64,
}

/// Solve at the system's current parameter from the guess in `q`.
pub fn solve_here(sys: &dyn System, q: &mut [f64], ns: &NewtonSettings, sym: &SymbolicFactor, lu: &mut SparseLu<f64>) -> Result<usize> {
    let prob = SteadyProblem { sys, t: 0.0 };
    Ok(newton::solve(&prob, q, sym, lu, ns)?.iterations)
}

/// Continue the steady state in `q` (converged at the current parameter, or
/// a guess if `first_solve`) to `target`, with every step passed to `on_step`
/// and the converged state of an accepted one (`Some(q)`; `None` for a rejected step).
#[allow(clippy::too_many_arguments)]
pub fn continue_to(
    sys: &mut dyn Parametric,
    q: &mut Vec<f64>,
    target: f64,
    s: &ContinuationSettings,
    ns: &NewtonSettings,
    sym: &SymbolicFactor,
    lu: &mut SparseLu<f64>,
    mut on_step: impl FnMut(&ContinuationStep, Option<&[f64]>),
) -> Result<ContinuationReport> {
    let t0 = std::time::Instant::now();
    let mut rep = ContinuationReport::default();
    let mut p = sys.parameter();
    let mut prev: Option<(Vec<f64>, f64)> = None;
    let dir = if target >= p { 1.0 } else { -1.0 };
    let mut step = s.initial_step.min(s.max_step);
    while (target - p) * dir > 1e-14 * target.abs().max(1.0) {
        let dp = (step * dir).clamp(-(target - p).abs(), (target - p).abs());
        let pn = if ((p + dp) - target).abs() < 1e-12 * target.abs().max(1.0) { target } else { p + dp };
        let mut qn = q.clone();
        if let Some((qp, pp)) = &prev {
            let f = (pn - p) / (p - pp);
            if f.is_finite() && f.abs() < 4.0 {
                for i in 0..qn.len() {
                    qn[i] += f * (q[i] - qp[i]);
                }
            }
        }
        sys.set_parameter(pn);
        let solved = newton::solve(&SteadyProblem { sys: &*sys, t: 0.0 }, &mut qn, sym, lu, ns);
        match solved.map(|r| (r.iterations, r.lu_seconds)) {
            Ok((its, lu_s)) => {
                rep.newton_iterations += its;
                rep.lu_seconds += lu_s;
                let st = ContinuationStep { parameter: pn, accepted: true, newton_iterations: its, note: String::new() };
                on_step(&st, Some(&qn));
                rep.steps.push(st);
                prev = Some((std::mem::replace(q, qn), p));
                p = pn;
                if its <= s.easy_iterations {
                    step = (step * s.grow).min(s.max_step);
                }
            }
            Err(e) => {
                let st = ContinuationStep { parameter: pn, accepted: false, newton_iterations: 0, note: format!("{e}; halving the step") };
                on_step(&st, None);
                rep.steps.push(st);
                rep.halvings += 1;
                sys.set_parameter(p);
                step *= 0.5;
                if step < s.min_step {
                    rep.seconds = t0.elapsed().as_secs_f64();
                    return Err(VelumError::not_converged(
                        "continuation",
                        format!("{} = {p} reached, step below {} towards {target}: {e}", sys.parameter_name(), s.min_step),
                    ));
                }
            }
        }
    }
    rep.seconds = t0.elapsed().as_secs_f64();
    Ok(rep)
}

/// What [`solve_and_continue`] did: the first Newton solve at the start and the continuation after it.
#[derive(Debug, Clone, Default)]
pub(crate) struct SolveAndContinue {
    /// Newton iterations of the first solve (at the start value).
    pub first_newton_iterations: usize,
    /// The continuation from the start to the target (empty when they are equal).
    pub continuation: ContinuationReport,
}

impl SolveAndContinue {
    /// One report: the first solve as a step at `start` labelled `note`, then the continuation's steps
    /// (iterations of both; halvings, LU and wall time of the continuation).
    pub fn merged(&self, start: f64, note: &str) -> ContinuationReport {
        let c = &self.continuation;
        let mut steps =
            vec![ContinuationStep { parameter: start, accepted: true, newton_iterations: self.first_newton_iterations, note: note.into() }];
        steps.extend(c.steps.iter().cloned());
        ContinuationReport {
            steps,
            halvings: c.halvings,
            newton_iterations: self.first_newton_iterations + c.newton_iterations,
            lu_seconds: c.lu_seconds,
            seconds: c.seconds,
        }
    }
}

/// The steady state at `target`: Newton at p = `start` from the guess in `q`,
/// then [`continue_to`] `target` (skipped when `target == start`). Every steady
/// solve of velum that starts away from its target (Stokes flow, the flow at
/// rest, no load) goes through here. `on_step` sees every continuation step
/// with the converged state of an accepted one (as in [`continue_to`]), and,
/// with `report_start`, the first solve as an accepted step at `start`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_and_continue(
    sys: &mut dyn Parametric,
    q: &mut Vec<f64>,
    start: f64,
    target: f64,
    s: &ContinuationSettings,
    ns: &NewtonSettings,
    sym: &SymbolicFactor,
    report_start: bool,
    mut on_step: impl FnMut(&ContinuationStep, Option<&[f64]>),
) -> Result<SolveAndContinue> {
    let mut lu = SparseLu::new(sym);
    sys.set_parameter(start);
    let first_newton_iterations = solve_here(&*sys, q, ns, sym, &mut lu)?;
    if report_start {
        on_step(
            &ContinuationStep { parameter: start, accepted: true, newton_iterations: first_newton_iterations, note: "start".into() },
            Some(q),
        );
    }
    let continuation =
        if target != start { continue_to(sys, q, target, s, ns, sym, &mut lu, on_step)? } else { ContinuationReport::default() };
    Ok(SolveAndContinue { first_newton_iterations, continuation })
}
