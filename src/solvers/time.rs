//! Time integration of r(q, dq/dt; t) = 0 (first-order form, DAE allowed).
//!
//! Schemes (h = dt):
//! * theta / midpoint:  r(q_theta, (q_{n+1} - q_n)/h; t_n + theta h) = 0 with
//!   q_theta = theta q_{n+1} + (1 - theta) q_n for differential unknowns and
//!   q_theta = q_{n+1} for algebraic ones (pressures act as multipliers of the
//!   step). theta = 1/2 is the implicit midpoint rule: second order,
//!   A-stable, amplification (1 + z/2)/(1 - z/2) with |.| = 1 on the imaginary
//!   axis, i.e. no numerical dissipation; for linear systems it coincides with
//!   the trapezoidal rule / Newmark average acceleration. theta > 1/2
//!   dissipates (theta = 1: backward Euler).
//!   Newton matrix: K diag(w) + C / h, w = theta (differential) or 1 (algebraic).
//! * BDF2: r(q_{n+1}, (3 q_{n+1} - 4 q_n + q_{n-1}) / (2h); t_{n+1}) = 0;
//!   Newton matrix K + 3/(2h) C. The first step is a midpoint step
//!   (second order), so the start is consistent to second order.
//!
//! Each step's nonlinear system is solved by simplified Newton by default
//! (`time.newton`): the factorised Newton matrix is kept across iterations and
//! steps and refactorised only when the contraction rate exceeds
//! `time.refactor_rate`, a step diverges, or the matrix's weights (dt, scheme)
//! change ([`super::newton::solve_kept`]). A step that still fails is retried
//! as 2^k substeps over the same interval (k <= `time.max_splits`).
//! [`StepCounts`] records assemblies, factorisations and solves per run.
//!
//! Error-controlled steps (`time.tol`, midpoint / theta; [`ErrorControl`]):
//! the local error of q_{n+1} is estimated by Milne's device,
//! LTE ~ C h^3/(C h^3 + E) (q_{n+1} - p), C = 1/12, with the predictor p
//! through the last four accepted states exact for quadratics and for the
//! midpoint rule's alternating mode (-1)^n delta (E its error constant on
//! the third derivative, 2 h^3 at a constant step), in the max norm relative
//! to one scale per unit of the fields ([`System::error_unit`]).

use super::linear::SymbolicFactor;
use super::newton::{self, KeptMatrix, NewtonReport, NewtonSettings, Nonlinear, SolveCounts};
use crate::assembly::{Assembled, Want};
use crate::error::{Result, VelumError};
use crate::system::System;
use faer::c64;
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};

/// Time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TimeScheme {
    /// Implicit midpoint (theta = 1/2): second order, A-stable, no numerical
    /// dissipation; identical to trapezoidal / Newmark average acceleration
    /// for linear systems.
    #[default]
    Midpoint,
    /// Theta scheme (evaluate at theta q_{n+1} + (1-theta) q_n); theta > 1/2
    /// dissipates.
    Theta,
    /// Second-order backward differentiation (the paper's fluid scheme); dissipative.
    Bdf2,
}

impl TimeScheme {
    /// The case-file spelling (`time.scheme`).
    pub fn name(self) -> &'static str {
        match self {
            TimeScheme::Midpoint => "midpoint",
            TimeScheme::Theta => "theta",
            TimeScheme::Bdf2 => "bdf2",
        }
    }
}

/// The Newton iteration of a time step (`time.newton`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StepNewton {
    /// Keep the factorised Newton matrix across iterations and steps.
    #[default]
    Simplified,
    /// Assemble and factorise the Newton matrix at every iteration.
    Full,
}

/// Where a fixed time step's Newton iteration starts (`time.predictor`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StepPredictor {
    /// q_n + (h / h_prev)(q_n - q_{n-1}) for the differential unknowns
    /// (q_n at the first step); algebraic ones keep q_n.
    Extrapolate,
    /// q_n.
    #[default]
    Previous,
}

impl StepPredictor {
    /// Whether this is the default (left out of the case echo, so that the
    /// case hash of checkpoints written before the setting existed holds).
    pub(crate) fn is_default(&self) -> bool {
        *self == StepPredictor::default()
    }
}

/// Where the kept Newton matrix came from: the step problem (its key, start
/// time t, size h, q_n and for BDF2 q_{n-1}) and the iterate it was assembled
/// at. From it a restart rebuilds the very same matrix, so a resumed run
/// repeats the uninterrupted one bit for bit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct KeptOrigin {
    pub key: MatrixKey,
    pub t: f64,
    pub h: f64,
    pub qn: Vec<f64>,
    pub qnm1: Option<Vec<f64>>,
    pub q: Vec<f64>,
}

/// Everything of a [`Stepper`] a checkpoint needs besides the state q.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepperState {
    pub t: f64,
    pub dt: f64,
    pub scheme: TimeScheme,
    pub q_prev: Option<Vec<f64>>,
    pub steps_taken: usize,
    pub total_newton_iterations: usize,
    pub counts: StepCounts,
    pub kept: Option<KeptOrigin>,
    /// The initial step size (what the case asked for).
    pub dt0: f64,
    /// The size of the last step.
    pub last_h: f64,
    /// Accepted states before the current one (error control's predictor).
    pub past: Vec<(f64, Vec<f64>)>,
    /// What the error-controlled steps did so far.
    #[serde(default)]
    pub control: ControlStats,
}

/// What the steps of a run cost: assemblies, factorisations and solves, and
/// the steps retried as substeps.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq, Eq)]
pub struct StepCounts {
    pub steps: usize,
    pub newton_iterations: usize,
    #[serde(flatten)]
    pub solve: SolveCounts,
    /// Steps whose Newton iteration failed and that were retried as substeps.
    pub split_steps: usize,
    /// Substeps taken by those retries.
    pub substeps: usize,
    /// Error-controlled steps rejected (error above time.tol, or Newton failed) and retried smaller.
    pub rejected_steps: usize,
}

/// Where the wall time of a run's steps went (this process only: a resumed
/// run counts from its restart).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
pub struct StepSeconds {
    /// Residual-only assemblies.
    pub residual: f64,
    /// Residual + Jacobian assemblies.
    pub jacobian: f64,
    /// Numeric LU factorisations.
    pub factor: f64,
    /// Pairs of triangular solves (with their residual check).
    pub solve: f64,
}

impl StepSeconds {
    /// Add a Newton solve's times.
    pub fn add(&mut self, r: &NewtonReport) {
        self.residual += r.assembly_seconds - r.jacobian_seconds;
        self.jacobian += r.jacobian_seconds;
        self.factor += r.factor_seconds;
        self.solve += r.lu_seconds - r.factor_seconds;
    }

    /// The sum of the parts.
    pub fn total(&self) -> f64 {
        self.residual + self.jacobian + self.factor + self.solve
    }
}

/// Error control of the step size (`time.tol`, midpoint / theta).
///
/// Milne's device with a predictor that knows the midpoint rule's
/// alternating mode. The end values q_{n+1} of the midpoint rule carry a
/// component (-1)^n delta that no step size removes: a constraint evaluated
/// at the midpoint (incompressibility, the node update) gives
/// c(q_{n+1}) = -c(q_n) + O(h^2), so an inconsistent start (the eigenvector
/// start is consistent only to first order) leaves its defect alternating in
/// the end values of the velocities for ever, and stiff undamped modes
/// (amplification -> -1) do the same. delta cancels in the midpoint state
/// (q_n + q_{n+1})/2 where the residual is evaluated, so it does not affect
/// the solution; a quadratic predictor through end values turns it into an
/// h-independent difference 8 delta (Turek-Hron FSI2 drove h to dt_min).
/// So the predictor p is exact for quadratics in t and for (-1)^j: it
/// passes through the last four accepted states (`predictor`; at a constant
/// step p = 2 q_n - 2 q_{n-2} + q_{n-3}), its error on a smooth solution is
/// E y''' with E = 2 h^3 at a constant step (E > 0 for any spacing); the
/// midpoint/trapezoid rule's local error is C h^3 y''' with C = 1/12 (the
/// z^3 term of (1 + z/2)/(1 - z/2) - e^z). So
///
///   LTE ~ C h^3 / (C h^3 + E) (q_{n+1} - p)   (= (q_{n+1} - p)/25 at a constant step),
///
/// measured in the max norm relative to one scale per unit
/// ([`System::error_unit`]): s_u = max_i |q_i| over the differential unknowns
/// of the unit's fields, err = max_i |LTE_i| / (tol s_u(i)). A step with
/// err > 1 (or whose Newton iteration fails) is rejected and retried with
/// h 0.9 err^(-1/3) (at least 0.2 h; 0.25 h after a Newton failure). After an
/// accepted step h grows to h min(2, 0.9 err^(-1/3)) only when that factor is
/// at least 1.5, and otherwise stays: a kept Newton matrix is valid for one h
/// only, so h changes in few, large jumps. The first three steps (too few
/// states for the predictor) are taken at the initial h without an estimate.
/// The predictor is also the Newton iteration's start.
#[derive(Debug, Clone, Copy)]
pub struct ErrorControl {
    pub tol: f64,
    pub h_min: f64,
    pub h_max: f64,
}

/// How far a run goes: `steps` fixed steps, or error-controlled steps to
/// `t_end` (`control`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepPlan {
    pub steps: usize,
    pub t_end: f64,
    pub control: Option<ErrorControl>,
}

impl StepPlan {
    /// Whether the run is over after `i` steps at time t.
    pub fn finished(&self, i: usize, t: f64) -> bool {
        match self.control {
            None => i >= self.steps,
            Some(_) => t >= self.t_end * (1.0 - 1e-12),
        }
    }
}

/// What one error-controlled step did.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct AdaptiveStep {
    pub h: f64,
    /// The estimated local error over the tolerance (0 for the first three steps).
    pub error: f64,
    pub rejected: usize,
    /// The field and the unknown where the estimate is largest (None without one).
    pub field: Option<usize>,
    pub unknown: Option<usize>,
}

/// What the error-controlled steps of a run did (`time.tol`): accepted and
/// rejected steps, the range of the accepted step sizes, and in which field
/// the estimate was largest, step by step.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct ControlStats {
    pub accepted: usize,
    pub rejected: usize,
    pub h_min: f64,
    pub h_max: f64,
    /// Largest estimate (over time.tol) of an accepted step.
    pub error_max: f64,
    /// Accepted steps whose estimate was largest in field f (index as `System::field_names`).
    pub largest_in: Vec<usize>,
}

impl ControlStats {
    fn add(&mut self, s: &AdaptiveStep) {
        if self.accepted == 0 || s.h < self.h_min {
            self.h_min = s.h;
        }
        self.h_max = self.h_max.max(s.h);
        self.accepted += 1;
        self.rejected += s.rejected;
        self.error_max = self.error_max.max(s.error);
        if let Some(f) = s.field {
            if self.largest_in.len() <= f {
                self.largest_in.resize(f + 1, 0);
            }
            self.largest_in[f] += 1;
        }
    }
}

/// [`ControlStats`] as a run reports them: step sizes in the case's time
/// unit (seconds for Turek-Hron), fields by name.
#[derive(Debug, Clone, Serialize)]
pub struct ControlReport {
    pub tol: f64,
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub h_min: f64,
    pub h_max: f64,
    pub h_mean: f64,
    pub error_max_over_tol: f64,
    /// Accepted steps whose estimate was largest in each field.
    pub largest_in: Vec<(String, usize)>,
}

impl ControlReport {
    /// The report of `stats` over a span `span` (stepper time) with the time unit `ts`.
    pub fn new(sys: &dyn System, stats: &ControlStats, tol: f64, span: f64, ts: f64) -> Self {
        let names = sys.field_names();
        ControlReport {
            tol,
            accepted_steps: stats.accepted,
            rejected_steps: stats.rejected,
            h_min: stats.h_min * ts,
            h_max: stats.h_max * ts,
            h_mean: span * ts / stats.accepted.max(1) as f64,
            error_max_over_tol: stats.error_max,
            largest_in: stats
                .largest_in
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(f, c)| (names.get(f).copied().unwrap_or("?").to_string(), *c))
                .collect(),
        }
    }

    /// "N error-controlled steps (time.tol = .., R rejected, h a .. b)".
    pub fn line(&self, unit: &str) -> String {
        format!(
            "{} error-controlled steps (time.tol = {:e}, {} rejected, h {:.3e} .. {:.3e}{unit})",
            self.accepted_steps, self.tol, self.rejected_steps, self.h_min, self.h_max
        )
    }
}

/// How the Newton matrix of a step is formed: the scheme's weights on K and
/// C; a kept factorisation is valid only for the same weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MatrixKey {
    Theta { dt: f64, theta: f64 },
    Bdf2 { dt: f64 },
}

/// Time-stepper settings beyond the scheme (`[time]`).
#[derive(Debug, Clone, Copy)]
pub struct StepSettings {
    pub newton: StepNewton,
    pub refactor_rate: f64,
    pub max_splits: usize,
    /// Relative residual tolerance of a step's Newton iteration (None: the Newton settings' own).
    pub newton_tol: Option<f64>,
    /// Where a fixed step's Newton iteration starts.
    pub predictor: StepPredictor,
    /// Depth of the Anderson acceleration of simplified Newton (0: none).
    pub anderson: usize,
}

impl Default for StepSettings {
    fn default() -> Self {
        StepSettings {
            newton: StepNewton::Simplified,
            refactor_rate: 0.1,
            max_splits: 4,
            newton_tol: None,
            predictor: StepPredictor::Previous,
            anderson: 0,
        }
    }
}

/// A time stepper holding history and the reusable LU.
pub struct Stepper {
    pub scheme: TimeScheme,
    pub theta: f64,
    pub dt: f64,
    pub t: f64,
    /// q_{n-1} (BDF2 history; None before the first step).
    q_prev: Option<Vec<f64>>,
    sym: SymbolicFactor,
    kept: KeptMatrix,
    key: Option<MatrixKey>,
    pub newton: NewtonSettings,
    pub settings: StepSettings,
    pub steps_taken: usize,
    pub total_newton_iterations: usize,
    pub counts: StepCounts,
    /// Wall time per part of the steps (this process).
    pub seconds: StepSeconds,
    /// Why the last split step's full-size attempt failed.
    pub last_split_reason: Option<String>,
    origin: Option<KeptOrigin>,
    /// The initial step size, the last step's size.
    pub dt0: f64,
    pub last_h: f64,
    past: Vec<(f64, Vec<f64>)>,
    /// What the error-controlled steps did so far.
    pub control: ControlStats,
    /// The field of each unknown (Newton's per-block convergence test).
    blocks: std::sync::Arc<[usize]>,
}

impl Stepper {
    pub fn new(sys: &dyn System, scheme: TimeScheme, theta: f64, dt: f64, t0: f64, newton: NewtonSettings) -> Result<Self> {
        Self::with_settings(sys, scheme, theta, dt, t0, newton, StepSettings::default())
    }

    /// A stepper with the case's `[time]` settings (Newton variant, splits).
    pub fn with_settings(
        sys: &dyn System,
        scheme: TimeScheme,
        theta: f64,
        dt: f64,
        t0: f64,
        newton: NewtonSettings,
        settings: StepSettings,
    ) -> Result<Self> {
        let sym = SymbolicFactor::with_kind(sys.pattern(), newton.lu)?;
        let kept = KeptMatrix::new(&sym);
        let newton = NewtonSettings { tol: settings.newton_tol.unwrap_or(newton.tol), ..newton };
        let theta = match scheme {
            TimeScheme::Midpoint => 0.5,
            TimeScheme::Theta => theta,
            TimeScheme::Bdf2 => 0.5,
        };
        Ok(Stepper {
            scheme,
            theta,
            dt,
            t: t0,
            q_prev: None,
            sym,
            kept,
            key: None,
            newton,
            settings,
            steps_taken: 0,
            total_newton_iterations: 0,
            counts: StepCounts::default(),
            seconds: StepSeconds::default(),
            last_split_reason: None,
            origin: None,
            dt0: dt,
            last_h: dt,
            past: Vec::new(),
            control: ControlStats::default(),
            blocks: (0..sys.n_dofs()).map(|j| sys.dof_field(j)).collect::<Vec<_>>().into(),
        })
    }

    /// The stepper's state for a checkpoint.
    pub fn state(&self) -> StepperState {
        StepperState {
            t: self.t,
            dt: self.dt,
            scheme: self.scheme,
            q_prev: self.q_prev.clone(),
            steps_taken: self.steps_taken,
            total_newton_iterations: self.total_newton_iterations,
            counts: self.counts,
            kept: if self.kept.valid { self.origin.clone() } else { None },
            dt0: self.dt0,
            last_h: self.last_h,
            past: self.past.clone(),
            control: self.control.clone(),
        }
    }

    /// Continue from a checkpoint's state: history, counters and the kept
    /// Newton matrix, rebuilt from its origin (the same assembly and
    /// factorisation, so the continued run matches an uninterrupted one).
    pub(crate) fn restore(&mut self, sys: &dyn System, st: StepperState) -> Result<()> {
        if st.scheme != self.scheme || st.dt0.to_bits() != self.dt0.to_bits() {
            return Err(VelumError::case(
                "checkpoint",
                format!(
                    "was written by a {} run with dt = {}, not {} with dt = {}",
                    st.scheme.name(),
                    st.dt0,
                    self.scheme.name(),
                    self.dt0
                ),
            ));
        }
        self.dt = st.dt;
        self.last_h = st.last_h;
        self.past = st.past;
        self.control = st.control;
        if st.q_prev.as_ref().is_some_and(|p| p.len() != sys.n_dofs()) {
            return Err(VelumError::case("checkpoint", "its state does not have this mesh's number of unknowns"));
        }
        self.t = st.t;
        self.q_prev = st.q_prev;
        self.steps_taken = st.steps_taken;
        self.total_newton_iterations = st.total_newton_iterations;
        self.counts = st.counts;
        self.kept.valid = false;
        self.key = None;
        if let Some(o) = st.kept {
            if o.q.len() != sys.n_dofs() || o.qn.len() != sys.n_dofs() {
                return Err(VelumError::case("checkpoint", "its kept matrix origin does not fit this mesh"));
            }
            let mut r = Vec::new();
            let mut rep = NewtonReport::default();
            match (o.key, o.qnm1.as_deref()) {
                (MatrixKey::Bdf2 { dt }, Some(qnm1)) => {
                    let prob = Bdf2Step { sys, blocks: &self.blocks, t: o.t + o.h, dt, qn: &o.qn, qnm1 };
                    newton::refresh(&prob, &o.q, &self.sym, &mut self.kept, &mut r, &mut rep)?;
                }
                (MatrixKey::Theta { dt, theta }, _) => {
                    let prob = ThetaStep { sys, blocks: &self.blocks, t: o.t + theta * o.h, dt, theta, qn: &o.qn };
                    newton::refresh(&prob, &o.q, &self.sym, &mut self.kept, &mut r, &mut rep)?;
                }
                _ => return Err(VelumError::case("checkpoint", "kept BDF2 matrix without its q_{n-1}")),
            }
            self.key = Some(o.key);
            self.origin = Some(o);
        }
        Ok(())
    }

    /// The history a restart needs besides q and t: q_{n-1} (BDF2).
    pub fn history(&self) -> Option<&[f64]> {
        self.q_prev.as_deref()
    }

    /// Restore the history of a checkpoint (q_{n-1}, or None).
    pub fn set_history(&mut self, q_prev: Option<Vec<f64>>) {
        self.q_prev = q_prev;
    }

    /// Solve one step problem with the stepper's Newton variant, keeping the
    /// matrix for `key`.
    fn solve(&mut self, prob: &dyn Nonlinear, key: MatrixKey, q: &mut [f64]) -> Result<NewtonReport> {
        if self.key != Some(key) {
            self.kept.valid = false;
            self.key = Some(key);
        }
        match self.settings.newton {
            StepNewton::Simplified => {
                newton::solve_kept(prob, q, &self.sym, &mut self.kept, &self.newton, self.settings.refactor_rate, self.settings.anderson)
            }
            StepNewton::Full => {
                self.kept.valid = false;
                newton::solve(prob, q, &self.sym, &mut self.kept.lu, &self.newton)
            }
        }
    }

    /// One step of size h from (t, qn) with the scheme (BDF2 when `qnm1` is
    /// the state at t - h), the result in q.
    fn attempt(&mut self, sys: &dyn System, t: f64, h: f64, qn: &[f64], qnm1: Option<&[f64]>, q: &mut [f64]) -> Result<NewtonReport> {
        let key = match qnm1 {
            Some(_) => MatrixKey::Bdf2 { dt: h },
            None => MatrixKey::Theta { dt: h, theta: self.theta },
        };
        let blocks = self.blocks.clone();
        let rep = match qnm1 {
            Some(qnm1) => {
                let prob = Bdf2Step { sys, blocks: &blocks, t: t + h, dt: h, qn, qnm1 };
                self.solve(&prob, key, q)
            }
            None => {
                let prob = ThetaStep { sys, blocks: &blocks, t: t + self.theta * h, dt: h, theta: self.theta, qn };
                self.solve(&prob, key, q)
            }
        };
        // a converged state the system does not admit (an inverted mesh element) fails the step
        let rep = match rep {
            Ok(r) => match sys.inadmissible(q) {
                Some(why) => {
                    self.kept.valid = false;
                    Err(VelumError::not_converged("time step", format!("converged to an inadmissible state: {why}")))
                }
                None => Ok(r),
            },
            e => e,
        };
        // a matrix factorised in this attempt: remember its origin (checkpoints)
        if self.kept.valid && rep.as_ref().is_ok_and(|r| r.counts.factorisations > 0) {
            self.origin = Some(KeptOrigin { key, t, h, qn: qn.to_vec(), qnm1: qnm1.map(|v| v.to_vec()), q: self.kept.origin.clone() });
        }
        rep
    }

    /// Advance q (= q_n on entry, q_{n+1} on exit) by one step of dt.
    ///
    /// A step whose Newton iteration fails is retried as 2^k substeps of the
    /// one-step scheme (midpoint / theta; k = 1 .. `max_splits`) over the same
    /// interval, so the output times do not change; BDF2 resumes after it with
    /// q_n as its q_{n-1}. If every split fails, the first failure is returned.
    pub fn step(&mut self, sys: &dyn System, q: &mut [f64]) -> Result<NewtonReport> {
        let qn = q.to_vec();
        let use_bdf2 = self.scheme == TimeScheme::Bdf2 && self.q_prev.is_some();
        let qnm1 = if use_bdf2 { self.q_prev.clone() } else { None };
        // predictor: the linear extrapolation q_n + (h / h_prev)(q_n - q_{n-1}) of the differential unknowns
        if let (StepPredictor::Extrapolate, Some(p)) = (self.settings.predictor, &self.q_prev) {
            if self.last_h > 0.0 && p.len() == q.len() {
                let w = self.dt / self.last_h;
                // algebraic unknowns (pressures) keep q_n: the midpoint rule's
                // end values of them alternate from step to step
                let alg = sys.algebraic();
                for (i, (qi, pi)) in q.iter_mut().zip(p).enumerate() {
                    if !alg[i] {
                        *qi += w * (*qi - pi);
                    }
                }
            }
        }
        let rep = match self.attempt(sys, self.t, self.dt, &qn, qnm1.as_deref(), q) {
            Ok(rep) => rep,
            Err(first) => {
                q.copy_from_slice(&qn);
                let mut done = None;
                for k in 1..=self.settings.max_splits {
                    let m = 1usize << k;
                    let h = self.dt / m as f64;
                    let mut qs = qn.clone();
                    let mut total = NewtonReport::default();
                    let mut ok = true;
                    for j in 0..m {
                        let qa = qs.clone();
                        match self.attempt(sys, self.t + j as f64 * h, h, &qa, None, &mut qs) {
                            Ok(r) => {
                                total.add_costs(&r);
                                total.converged = true;
                                total.converged_by = r.converged_by;
                                total.initial_residual = total.initial_residual.max(r.initial_residual);
                                total.residual_history.extend(r.residual_history);
                            }
                            Err(_) => {
                                ok = false;
                                break;
                            }
                        }
                    }
                    if ok {
                        self.counts.split_steps += 1;
                        self.counts.substeps += m;
                        self.last_split_reason = Some(format!("t = {:.6}: {first}; done as {m} substeps", self.t));
                        q.copy_from_slice(&qs);
                        done = Some(total);
                        break;
                    }
                }
                match done {
                    Some(r) => r,
                    None => {
                        q.copy_from_slice(&qn);
                        return Err(match first {
                            VelumError::NotConverged { what, detail } => VelumError::NotConverged {
                                what,
                                detail: format!(
                                    "{detail} (also as up to {} substeps){}",
                                    1usize << self.settings.max_splits,
                                    sys.diagnose(&qn).map(|d| format!("; at the step's start, {d}")).unwrap_or_default()
                                ),
                            },
                            e => e,
                        });
                    }
                }
            }
        };
        self.accept(qn, self.dt, &rep);
        Ok(rep)
    }

    /// Book an accepted step of size h from qn: history, time, counts and times.
    fn accept(&mut self, qn: Vec<f64>, h: f64, rep: &NewtonReport) {
        self.q_prev = Some(qn);
        self.t += h;
        self.last_h = h;
        self.steps_taken += 1;
        self.total_newton_iterations += rep.iterations;
        self.counts.steps += 1;
        self.counts.newton_iterations += rep.iterations;
        self.counts.solve.add(&rep.counts);
        self.seconds.add(rep);
    }

    /// The next step of a run's plan: a fixed step, or an error-controlled
    /// one that does not pass the end time.
    pub(crate) fn advance(&mut self, sys: &dyn System, q: &mut [f64], plan: &StepPlan) -> Result<()> {
        match &plan.control {
            None => self.step(sys, q).map(|_| ()),
            Some(ec) => self.step_adaptive(sys, q, ec, plan.t_end - self.t).map(|_| ()),
        }
    }

    /// A rejected error-controlled step: retry with `h`, unless it is below `h_min`.
    fn reject(&mut self, h: f64, ec: &ErrorControl, why: &str) -> Result<()> {
        self.counts.rejected_steps += 1;
        self.dt = h;
        if h < ec.h_min {
            return Err(VelumError::not_converged(
                "error-controlled step",
                format!("at t = {:.6} the step fell below time.dt_min ({:.3e} in the model's time unit) {why}", self.t, ec.h_min),
            ));
        }
        Ok(())
    }

    /// One error-controlled step ([`ErrorControl`]) of at most `h_cap` from
    /// q (= q_n on entry, q_{n+1} on exit); `self.dt` is the step size it
    /// proposes next.
    pub fn step_adaptive(&mut self, sys: &dyn System, q: &mut [f64], ec: &ErrorControl, h_cap: f64) -> Result<AdaptiveStep> {
        if self.scheme == TimeScheme::Bdf2 {
            return Err(VelumError::case("time.tol", "error control is implemented for the midpoint and theta schemes, not bdf2"));
        }
        let qn = q.to_vec();
        let n = qn.len();
        let alg = sys.algebraic().to_vec();
        let nf = sys.field_names().len().max(1);
        let units: Vec<Option<usize>> = (0..nf).map(|f| sys.error_unit(f)).collect();
        let unit_of: Vec<Option<usize>> = (0..n).map(|i| if alg[i] { None } else { units[self.blocks[i].min(nf - 1)] }).collect();
        let unit = |i: usize| unit_of[i];
        let n_units = units.iter().flatten().map(|u| u + 1).max().unwrap_or(0);
        let mut rejected = 0;
        loop {
            let h = self.dt.min(h_cap);
            // predictor through the last (up to) four accepted states
            let mut nodes: Vec<(f64, &[f64])> = self.past.iter().map(|(t, v)| (*t, v.as_slice())).collect();
            nodes.push((self.t, &qn));
            let times: Vec<f64> = nodes.iter().map(|(t, _)| *t).collect();
            let (w, ep) = predictor(&times, self.t + h, h);
            let nodes = &nodes[nodes.len() - w.len()..];
            let mut p = vec![0.0; n];
            for (wa, (_, va)) in w.iter().zip(nodes) {
                for (pi, vi) in p.iter_mut().zip(va.iter()) {
                    *pi += wa * vi;
                }
            }
            let mut qt = p.clone();
            match self.attempt(sys, self.t, h, &qn, None, &mut qt) {
                Err(e) => {
                    rejected += 1;
                    self.reject(0.25 * h, ec, &format!("after a failed Newton iteration: {e}"))?;
                    continue;
                }
                Ok(rep) => {
                    let (err, worst) = match ep {
                        Some(ep) => {
                            let c = h * h * h / 12.0;
                            let fac = c / (c + ep);
                            // one scale per unit: max |q_i| over the differential unknowns of its fields
                            let mut scale = vec![0.0f64; n_units];
                            for (i, qi) in qt.iter().enumerate() {
                                if let Some(u) = unit(i) {
                                    scale[u] = scale[u].max(qi.abs());
                                }
                            }
                            let mut e = 0.0f64;
                            let mut worst = None;
                            for i in 0..n {
                                if let Some(u) = unit(i).filter(|&u| scale[u] > 0.0) {
                                    let ei = (fac * (qt[i] - p[i])).abs() / (ec.tol * scale[u]);
                                    if !(ei <= e) {
                                        e = ei;
                                        worst = Some(i);
                                    }
                                }
                            }
                            (e, worst)
                        }
                        None => (0.0, None),
                    };
                    let field = worst.map(|i| self.blocks[i].min(nf - 1));
                    if !(err <= 1.0) {
                        rejected += 1;
                        let f = if err.is_finite() { (0.9 * err.powf(-1.0 / 3.0)).max(0.2) } else { 0.2 };
                        let names = sys.field_names();
                        let at = match (worst, field) {
                            (Some(i), Some(f)) => format!(", largest at unknown {i}, {}", names.get(f).copied().unwrap_or("?")),
                            _ => String::new(),
                        };
                        self.reject(h * f, ec, &format!("(error {err:.2e} of time.tol{at})"))?;
                        continue;
                    }
                    q.copy_from_slice(&qt);
                    self.past.push((self.t, qn.clone()));
                    if self.past.len() > PREDICTOR_NODES - 1 {
                        self.past.remove(0);
                    }
                    self.accept(qn, h, &rep);
                    let ratio = if ep.is_none() {
                        1.0
                    } else if err > 0.0 {
                        0.9 * err.powf(-1.0 / 3.0)
                    } else {
                        2.0
                    };
                    if h >= self.dt && ratio >= 1.5 {
                        self.dt = (h * ratio.min(2.0)).min(ec.h_max);
                    }
                    let s = AdaptiveStep { h, error: err, rejected, field, unknown: worst };
                    self.control.add(&s);
                    return Ok(s);
                }
            }
        }
    }

    /// The rate dq/dt at the end of the last step as the scheme defines it
    /// (for output; BDF2 formula or backward difference).
    pub fn rate(&self, q: &[f64]) -> Vec<f64> {
        match &self.q_prev {
            None => vec![0.0; q.len()],
            Some(p) => q.iter().zip(p).map(|(a, b)| (a - b) / self.last_h).collect(),
        }
    }
}

/// States an error-controlled step's predictor passes through.
const PREDICTOR_NODES: usize = 4;

/// The predictor of an error-controlled step to t* = t_n + h through the
/// accepted states at `times` (the last one t_n): its weights w_j on the last
/// min(4, len) states, and, with four, the error constant E of the estimate.
///
/// With four states the predictor p = sum_j w_j q_j is exact for quadratics
/// in t and for the midpoint rule's alternating mode (-1)^j (j counting
/// accepted steps): w solves sum_j w_j phi(t_j, j) = phi(t*, 4) for
/// phi = 1, s, s^2, (-1)^j with s = (t - t_n)/h, and E = c(t*) - sum_j w_j
/// c(t_j) with c = (t - t_n)^3/6 is its error on the third derivative y'''
/// (E = 2 h^3 at a constant step, where p = 2 q_n - 2 q_{n-2} + q_{n-3};
/// E > 0 for any spacing). With fewer states (the first steps) the Lagrange
/// extrapolation through them is only the Newton start (E None: no estimate).
fn predictor(times: &[f64], t_star: f64, h: f64) -> (Vec<f64>, Option<f64>) {
    let k0 = times.len().saturating_sub(PREDICTOR_NODES);
    let ts = &times[k0..];
    let tn = ts[ts.len() - 1];
    if ts.len() < PREDICTOR_NODES {
        let w =
            (0..ts.len()).map(|a| (0..ts.len()).filter(|&b| b != a).map(|b| (t_star - ts[b]) / (ts[a] - ts[b])).product::<f64>()).collect();
        return (w, None);
    }
    let s: Vec<f64> = ts.iter().map(|t| (t - tn) / h).collect();
    let ss = (t_star - tn) / h;
    let alt = |j: usize| if j.is_multiple_of(2) { 1.0 } else { -1.0 };
    let a = faer::Mat::<f64>::from_fn(PREDICTOR_NODES, PREDICTOR_NODES, |m, j| match m {
        0 => 1.0,
        1 => s[j],
        2 => s[j] * s[j],
        _ => alt(j),
    });
    let mut w = faer::Mat::<f64>::from_fn(PREDICTOR_NODES, 1, |m, _| match m {
        0 => 1.0,
        1 => ss,
        2 => ss * ss,
        _ => alt(PREDICTOR_NODES),
    });
    a.partial_piv_lu().solve_in_place(w.as_mut());
    let w: Vec<f64> = (0..PREDICTOR_NODES).map(|j| w[(j, 0)]).collect();
    let c = |x: f64| x * x * x / 6.0;
    let e = h * h * h * (c(ss) - w.iter().zip(&s).map(|(wj, sj)| wj * c(*sj)).sum::<f64>());
    (w, Some(e))
}

struct ThetaStep<'a> {
    sys: &'a dyn System,
    blocks: &'a [usize],
    t: f64,
    dt: f64,
    theta: f64,
    qn: &'a [f64],
}

impl ThetaStep<'_> {
    fn states(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        theta_states(q, self.qn, self.dt, self.theta, self.sys.algebraic())
    }
}

/// The state and rate at which the theta rule evaluates its residual over a
/// step of size h from q_n to q: q_theta = theta q + (1 - theta) q_n (the
/// algebraic unknowns, the pressures, at q) and qdot = (q - q_n) / h. The
/// studies evaluate the forces and powers of a step there too.
pub fn theta_states(q: &[f64], qn: &[f64], h: f64, theta: f64, alg: &[bool]) -> (Vec<f64>, Vec<f64>) {
    let qt: Vec<f64> = (0..q.len()).map(|i| if alg[i] { q[i] } else { theta * q[i] + (1.0 - theta) * qn[i] }).collect();
    let qd: Vec<f64> = (0..q.len()).map(|i| (q[i] - qn[i]) / h).collect();
    (qt, qd)
}

impl Nonlinear for ThetaStep<'_> {
    fn n(&self) -> usize {
        self.sys.n_dofs()
    }
    fn blocks(&self) -> Option<&[usize]> {
        Some(self.blocks)
    }
    fn residual(&self, q: &[f64], r: &mut Vec<f64>) -> Result<()> {
        let (qt, qd) = self.states(q);
        let mut a = Assembled::default();
        self.sys.assemble(self.t, &qt, &qd, Want::RESIDUAL, &mut a)?;
        *r = a.r;
        Ok(())
    }
    fn residual_and_jacobian(&self, q: &[f64], r: &mut Vec<f64>, jac: &mut Vec<f64>) -> Result<()> {
        let (qt, qd) = self.states(q);
        let mut a = Assembled::default();
        self.sys.assemble(self.t, &qt, &qd, Want::ALL, &mut a)?;
        let pat = self.sys.pattern();
        let cp = pat.col_ptr();
        let alg = self.sys.algebraic();
        let inv = 1.0 / self.dt;
        jac.clear();
        jac.resize(a.k.len(), 0.0);
        for j in 0..pat.ncols() {
            let w = if alg[j] { 1.0 } else { self.theta };
            for k in cp[j]..cp[j + 1] {
                jac[k] = w * a.k[k] + inv * a.c[k];
            }
        }
        *r = a.r;
        Ok(())
    }
}

struct Bdf2Step<'a> {
    sys: &'a dyn System,
    blocks: &'a [usize],
    t: f64,
    dt: f64,
    qn: &'a [f64],
    qnm1: &'a [f64],
}

impl Bdf2Step<'_> {
    fn rate(&self, q: &[f64]) -> Vec<f64> {
        (0..q.len()).map(|i| (3.0 * q[i] - 4.0 * self.qn[i] + self.qnm1[i]) / (2.0 * self.dt)).collect()
    }
}

impl Nonlinear for Bdf2Step<'_> {
    fn n(&self) -> usize {
        self.sys.n_dofs()
    }
    fn blocks(&self) -> Option<&[usize]> {
        Some(self.blocks)
    }
    fn residual(&self, q: &[f64], r: &mut Vec<f64>) -> Result<()> {
        let qd = self.rate(q);
        let mut a = Assembled::default();
        self.sys.assemble(self.t, q, &qd, Want::RESIDUAL, &mut a)?;
        *r = a.r;
        Ok(())
    }
    fn residual_and_jacobian(&self, q: &[f64], r: &mut Vec<f64>, jac: &mut Vec<f64>) -> Result<()> {
        let qd = self.rate(q);
        let mut a = Assembled::default();
        self.sys.assemble(self.t, q, &qd, Want::ALL, &mut a)?;
        let s = 1.5 / self.dt;
        *jac = a.k.iter().zip(&a.c).map(|(k, c)| k + s * c).collect();
        *r = a.r;
        Ok(())
    }
}

/// Steady problem r(q, 0; t) = 0 as a Newton function.
pub struct SteadyProblem<'a> {
    pub sys: &'a dyn System,
    pub t: f64,
}

impl Nonlinear for SteadyProblem<'_> {
    fn n(&self) -> usize {
        self.sys.n_dofs()
    }
    fn residual(&self, q: &[f64], r: &mut Vec<f64>) -> Result<()> {
        let z = vec![0.0; q.len()];
        let mut a = Assembled::default();
        self.sys.assemble(self.t, q, &z, Want::RESIDUAL, &mut a)?;
        *r = a.r;
        Ok(())
    }
    fn residual_and_jacobian(&self, q: &[f64], r: &mut Vec<f64>, jac: &mut Vec<f64>) -> Result<()> {
        let z = vec![0.0; q.len()];
        let mut a = Assembled::default();
        self.sys.assemble(self.t, q, &z, Want { residual: true, jacobian: true, mass: false }, &mut a)?;
        *jac = a.k;
        *r = a.r;
        Ok(())
    }
}
/// The growth rate a time stepper reproduces for a linear mode exp(lambda t):
/// ln(z)/dt with z the scheme's (principal) amplification factor at lambda dt,
/// theta / midpoint z = (1 + (1 - theta) lambda dt)/(1 - theta lambda dt), BDF2 the
/// principal root of (3/2 - lambda dt) z^2 - 2 z + 1/2 = 0. Midpoint to leading
/// order: sigma (1 - omega^2 dt^2/4), omega (1 - omega^2 dt^2/12) for |sigma| << omega.
pub fn discrete_eigenvalue(lambda: c64, dt: f64, scheme: TimeScheme, theta: f64) -> c64 {
    let z = lambda * dt;
    let one = c64::new(1.0, 0.0);
    let amp = match scheme {
        TimeScheme::Midpoint => (one + z * 0.5) / (one - z * 0.5),
        TimeScheme::Theta => (one + z * (1.0 - theta)) / (one - z * theta),
        TimeScheme::Bdf2 => (c64::new(2.0, 0.0) + (one + z * 2.0).sqrt()) / (c64::new(3.0, 0.0) - z * 2.0),
    };
    amp.ln() / dt
}

#[cfg(test)]
mod tests {
    use super::predictor;

    #[test]
    fn the_predictor_is_exact_for_quadratics_and_the_alternating_mode_with_a_positive_error_constant() {
        // constant step: p = 2 q_n - 2 q_{n-2} + q_{n-3}, E = 2 h^3
        let (w, e) = predictor(&[0.0, 1.0, 2.0, 3.0], 4.0, 1.0);
        for (a, b) in w.iter().zip([1.0, -2.0, 0.0, 2.0]) {
            assert!((a - b).abs() < 1e-12, "{w:?}");
        }
        assert!((e.unwrap() - 2.0).abs() < 1e-12);
        // uneven steps
        let ts = [0.0, 0.3, 0.35, 1.1];
        let h = 0.7;
        let (w, e) = predictor(&ts, 1.1 + h, h);
        let f = |t: f64, j: usize| 0.3 - 1.7 * t + 0.9 * t * t + if j.is_multiple_of(2) { 0.25 } else { -0.25 };
        let p: f64 = w.iter().enumerate().map(|(j, wj)| wj * f(ts[j], j)).sum();
        assert!((p - f(1.1 + h, 4)).abs() < 1e-12, "{p} against {}", f(1.1 + h, 4));
        let c: f64 = w.iter().zip(&ts).map(|(wj, t)| wj * (t - 1.1f64).powi(3) / 6.0).sum();
        assert!((e.unwrap() - (h * h * h / 6.0 - c)).abs() < 1e-12 && e.unwrap() > 0.0);
        // fewer states: the Lagrange extrapolation, no estimate
        let (w, e) = predictor(&[0.0, 1.0], 2.0, 1.0);
        assert!(e.is_none() && (w[0] + 1.0).abs() < 1e-12 && (w[1] - 2.0).abs() < 1e-12);
    }
}
