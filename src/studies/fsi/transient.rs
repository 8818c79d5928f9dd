//! FSI transients: the case's start, time integration of the very residual
//! whose Jacobian the eigen solves use, the growth rate and frequency fitted to
//! the tip trace, and the energy balance of the plate.
//!
//! Starts (`fsi.start`): `paper` (mode-n deflection by an incremental steady
//! load in fluid at rest, released, inflow ramped over `time.ramp_steps`),
//! `base_mode2` (steady base flow plus a small mode-2 deflection) and
//! `base_eigenvector` (base flow plus `fsi.perturbation` times the flutter
//! eigenvector, phase-aligned so that the tip starts at its extreme).
//!
//! Energy: the fluid power P = -sum_j F_j V_j (F the fluid's, Q-scaled,
//! contribution to the structure's momentum rows) at the scheme's collocation
//! state; E_{n+1} - E_n = P dt closes exactly for the midpoint rule.

use crate::analysis::fit::Fit;
use crate::analysis::periodic::{periodicity, Periodicity, PeriodicityTest};
use crate::analysis::window::{fit_trace, fit_window, fit_with_halves, FitWindow};
use crate::case::{Case, FsiStart, TimeScheme};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::models::fsi::Fsi;
use crate::physics::loads::{cantilever_mode, cantilever_mode_slope};
use crate::solvers::eigen::EigenSettings;
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::NewtonSettings;
use crate::solvers::time::{discrete_eigenvalue, theta_states, StepPlan, StepSettings, Stepper};
use crate::studies::run_control::{run_transient, RunControl, StepRecorder, StepReport};
use crate::studies::settings::OfCase;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::time::Instant;

use super::base::steady_base;
use super::eigen::{fsi_eigen, fsi_shifts, FsiPair};

/// Fit window rule (see [`fit_window`]): oscillation periods skipped after the
/// start-up of the paper start and the mode-2 start (whose shapes are not the
/// coupled eigenvector; their other modal content decays within about a
/// period at Re = 25.2). The eigenvector start skips none.
pub const FIT_SKIP_PERIODS: f64 = 1.0;
/// One sample of a transient: time, centreline tip, structure energies
/// (structural units) and the fluid's work and power on the plate.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct TraceRow {
    pub t: f64,
    pub tip_x: f64,
    pub tip_y: f64,
    pub structure_kinetic: f64,
    pub structure_strain: f64,
    pub fluid_work: f64,
    pub fluid_power: f64,
}

/// The sampled history of a transient.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub rows: Vec<TraceRow>,
}

impl Trace {
    /// The times.
    pub fn t(&self) -> Vec<f64> {
        self.rows.iter().map(|r| r.t).collect()
    }
    /// Any quantity of the rows.
    pub fn column(&self, f: impl Fn(&TraceRow) -> f64) -> Vec<f64> {
        self.rows.iter().map(f).collect()
    }
    /// Linear interpolation of `f` at time t (clamped to the ends).
    pub fn at(&self, t: f64, f: impl Fn(&TraceRow) -> f64) -> f64 {
        let k = self.rows.partition_point(|r| r.t < t);
        if k == 0 {
            return f(&self.rows[0]);
        }
        if k >= self.rows.len() {
            return f(&self.rows[self.rows.len() - 1]);
        }
        let (a, b) = (&self.rows[k - 1], &self.rows[k]);
        let s = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 1.0 };
        f(a) + s * (f(b) - f(a))
    }
    /// The rows as numeric CSV rows (the field order of [`TraceRow`]).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        self.rows
            .iter()
            .map(|r| vec![r.t, r.tip_x, r.tip_y, r.structure_kinetic, r.structure_strain, r.fluid_work, r.fluid_power])
            .collect()
    }
    /// CSV header matching [`Trace::to_rows`].
    pub const HEADER: [&'static str; 7] = ["t", "tip_x", "tip_y", "structure_kinetic", "structure_strain", "fluid_work", "fluid_power"];
}

/// Result of an FSI transient.
#[derive(Debug, Clone, Serialize)]
pub struct FsiRun {
    pub start: FsiStart,
    pub scheme: TimeScheme,
    pub dt: f64,
    pub steps: usize,
    /// How the steps went and what they cost (steps done, stops, resume, checkpoints, counts, times).
    #[serde(flatten)]
    pub stepping: StepReport,
    /// Whether the transverse tip motion has settled to a limit cycle.
    pub periodicity: Periodicity,
    /// Damped-sinusoid fit of the transverse tip position on `fit_window`;
    /// `trustworthy` also requires the two halves of the window to agree.
    pub fit: Option<Fit>,
    pub fit_window: FitWindow,
    /// How `fit` was obtained ([`fit_trace`]).
    pub fit_method: String,
    /// Fits of the first and second half of the window (saturation / mode-mixing check).
    pub fit_early: Option<Fit>,
    pub fit_late: Option<Fit>,
    /// Fit of the whole trace after 2 x the ramp time (no start-up skip), for comparison.
    pub fit_all: Option<Fit>,
    /// Eigenvalue the run was started along (start = base_eigenvector), [sigma, omega].
    pub start_eigenvalue: Option<[f64; 2]>,
    /// The same as the time stepper reproduces it at this dt ([`discrete_eigenvalue`]).
    pub start_eigenvalue_discrete: Option<[f64; 2]>,
    pub tip_initial: [f64; 2],
    pub tip_base: [f64; 2],
    /// Largest |tip_y - tip_base_y| over the run (initial state included), in H and in plate lengths.
    pub tip_excursion_max: f64,
    pub tip_excursion_max_over_length: f64,
    /// Work of the fluid on the plate over the last fitted period (structural units).
    pub fluid_work_per_cycle: Option<f64>,
    /// Change of the structure's mechanical energy over the same period.
    pub structure_energy_change_per_cycle: Option<f64>,
    /// Linear prediction of that work from the fit: E_p(t_end) (1 - exp(-2 sigma T)),
    /// E_p = E - E_base the perturbation energy.
    pub fluid_work_per_cycle_linear: Option<f64>,
    /// Work of the fluid over the whole run.
    pub fluid_work_total: f64,
    pub structure_energy_initial: f64,
    pub structure_energy_final: f64,
    /// Structure energy of the base state (steady flow, or the undeformed plate for the paper start).
    pub structure_energy_base: f64,
    /// |(E_final - E_initial) - W| / max(E_initial, E_final): the discrete energy
    /// balance d(structure energy)/dt = fluid power over the run.
    pub energy_balance_error: f64,
    /// (E_final - E_initial) - W (structural units).
    pub energy_balance_residual: f64,
    pub total_seconds: f64,
    pub base_state_seconds: f64,
    pub unknowns: usize,
    #[serde(skip)]
    pub trace: Trace,
    #[serde(skip)]
    pub snapshots: Vec<(f64, Vec<f64>)>,
}

impl std::ops::Deref for FsiRun {
    type Target = StepReport;
    fn deref(&self) -> &StepReport {
        &self.stepping
    }
}

/// Start of a transient.
pub struct StartState {
    pub q: Vec<f64>,
    pub q_base: Vec<f64>,
    pub seconds: f64,
    /// The eigenvalue perturbed along (base_eigenvector start).
    pub eigenvalue: Option<c64>,
}

/// Set up the initial state of a run (and the model's inflow / load state).
pub fn initial_state(m: &mut Fsi, case: &Case, ns: &NewtonSettings, progress: &dyn Progress) -> Result<StartState> {
    let fsi = case.fsi.as_ref().ok_or_else(|| VelumError::case("fsi", "section [fsi] is required"))?;
    let re = case.flow.as_ref().map(|f| f.re).unwrap_or(25.2);
    let t0 = Instant::now();
    m.ramp_time = 0.0;
    m.inflow_scale = 1.0;
    m.set_load_factor(0.0);
    let mut eigenvalue = None;
    let (q0, qbase) = match fsi.start {
        FsiStart::Paper => {
            // deflect with no flow (fluid at rest, mesh follows), incremental load
            m.set_re(re);
            m.inflow_scale = 0.0;
            let sym = SymbolicFactor::with_kind(m.pattern(), ns.lu)?;
            let mut lu = SparseLu::new(&sym);
            let mut q = m.initial_state();
            let n = case.load.increments.max(1);
            for i in 1..=n {
                progress.message(&format!("start load {i}/{n}"));
                m.set_load_factor(i as f64 / n as f64);
                crate::solvers::continuation::solve_here(&*m, &mut q, ns, &sym, &mut lu)?;
            }
            m.set_load_factor(0.0);
            m.inflow_scale = 1.0;
            m.ramp_time = case.time.ramp_steps as f64 * case.time.dt;
            let qb = m.initial_state();
            (q, qb)
        }
        FsiStart::BaseMode2 | FsiStart::BaseEigenvector => {
            let (qb, _) = steady_base(m, re, ns, progress)?;
            let dq = if fsi.start == FsiStart::BaseMode2 {
                let (l, _) = m.plate_dims();
                m.structure_displacement(|xi| (cantilever_mode(2, xi, l), cantilever_mode_slope(2, xi, l)))
            } else {
                let shifts = fsi_shifts(m, case);
                let e = fsi_eigen(m, &qb, &shifts, &EigenSettings::of(case))?;
                // the flutter candidate (structural, omega > 0, largest sigma); near-ties
                // (Q = 0: every structural mode neutral) go to the one nearest omega_vac,2
                let w2 = m.invacuo_omega(2);
                let structural: Vec<&FsiPair> = e.eigenvalues.iter().filter(|p| p.converged && p.is_structural() && p.im > 0.0).collect();
                let smax = structural.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
                let tie = |p: &&&FsiPair| p.re >= smax - 1e-6 * (1.0 + smax.abs());
                let pick =
                    structural.iter().filter(tie).min_by(|a, b| (a.im - w2).abs().total_cmp(&(b.im - w2).abs())).map(|p| (*p).clone());
                let f = pick
                    .or(e.flutter.clone())
                    .or(e.leading.clone())
                    .ok_or_else(|| VelumError::solver("run", "no eigenvector to perturb along"))?;
                eigenvalue = Some(c64::new(f.re, f.im));
                // rotate the phase so that the tip's transverse displacement is real and
                // largest: the real part then starts the mode at its tip extreme
                let tb = m.tip(&qb);
                let tip_of = |v: &[f64]| {
                    let eps = 1e-6 / v.iter().fold(0.0f64, |a, x| a.max(x.abs())).max(1e-300);
                    let p: Vec<f64> = qb.iter().zip(v).map(|(a, b)| a + eps * b).collect();
                    (m.tip(&p)[1] - tb[1]) / eps
                };
                let re_part: Vec<f64> = f.vector.iter().map(|z| z.re).collect();
                let im_part: Vec<f64> = f.vector.iter().map(|z| z.im).collect();
                let c = c64::new(tip_of(&re_part), tip_of(&im_part));
                let ph = if c.norm() > 0.0 { c.conj() / c.norm() } else { c64::new(1.0, 0.0) };
                f.vector.iter().map(|z| (z * ph).re).collect()
            };
            // scale to the requested tip amplitude
            let tb = m.tip(&qb);
            let probe: Vec<f64> = qb.iter().zip(&dq).map(|(a, b)| a + 1e-6 * b).collect();
            let tp = m.tip(&probe);
            let unit = ((tp[0] - tb[0]).hypot(tp[1] - tb[1]) / 1e-6).max(1e-300);
            let s = fsi.perturbation / unit;
            let q: Vec<f64> = qb.iter().zip(&dq).map(|(a, b)| a + s * b).collect();
            (q, qb)
        }
    };
    Ok(StartState { q: q0, q_base: qbase, seconds: t0.elapsed().as_secs_f64(), eigenvalue })
}

/// Snapshot selection of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct SnapshotPlan {
    /// Keep every n-th step (0 = none; the initial state is kept whenever n > 0).
    pub every: usize,
    /// Keep only steps at times >= this.
    pub from_time: f64,
}

/// Integrate the case's transient with `n_snapshots` evenly spaced snapshots.
pub fn run_fsi(m: &mut Fsi, case: &Case, progress: &dyn Progress, n_snapshots: usize) -> Result<FsiRun> {
    let every = case.time.steps.checked_div(n_snapshots).map(|e| e.max(1)).unwrap_or(0);
    run_fsi_with(m, case, progress, SnapshotPlan { every, from_time: 0.0 })
}

/// Integrate the case's transient.
///
/// Energy: the fluid power P = -sum_j F_j V_j (F the fluid's, Q-scaled,
/// contribution to the structure's momentum rows) is evaluated where the
/// scheme enforces the residual: midpoint / theta at q_theta (pressures at
/// q_{n+1}), rate (q_{n+1} - q_n)/dt, time t_n + theta dt, work += P dt (with
/// these the midpoint rule's discrete balance E_{n+1} - E_n = P dt is exact
/// for quadratic structure energy); BDF2 at q_{n+1} with the BDF2 rate,
/// trapezoid in time (BDF2 dissipates, so its balance is approximate).
/// A step that fails ends the run early (`stopped_early`); the trace so far is kept.
pub fn run_fsi_with(m: &mut Fsi, case: &Case, progress: &dyn Progress, plan: SnapshotPlan) -> Result<FsiRun> {
    run_fsi_controlled(m, case, progress, plan, &RunControl::default())
}

/// What an FSI run's checkpoint holds besides the stepper and q.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct FsiRunPayload {
    pub rows: Vec<TraceRow>,
    pub work: f64,
    pub p_end_prev: f64,
    pub q_nm1: Option<Vec<f64>>,
}

/// A row of the trace.
fn row(t: f64, tip: [f64; 2], k: f64, s: f64, work: f64, power: f64) -> TraceRow {
    TraceRow { t, tip_x: tip[0], tip_y: tip[1], structure_kinetic: k, structure_strain: s, fluid_work: work, fluid_power: power }
}

/// What an FSI run records per step: the fluid power and its work on the
/// structure (at the instant the step's residual is evaluated; BDF2: at the
/// step's end), the tip and energy trace, the snapshots.
struct FsiRecorder<'a> {
    m: &'a Fsi,
    alg: &'a [bool],
    theta: f64,
    scheme: TimeScheme,
    output_every: usize,
    plan: SnapshotPlan,
    trace: Trace,
    work: f64,
    p_end_prev: f64,
    q_nm1: Option<Vec<f64>>,
    snaps: Vec<(f64, Vec<f64>)>,
}

impl StepRecorder for FsiRecorder<'_> {
    type Payload = FsiRunPayload;
    fn after(&mut self, i: usize, q: &[f64], qn: &[f64], stepper: &Stepper, last: bool) -> Result<()> {
        let (m, theta) = (self.m, self.theta);
        let h = stepper.last_h;
        let t1 = stepper.t;
        let p = match self.q_nm1.as_ref().filter(|_| self.scheme == TimeScheme::Bdf2) {
            Some(qm1) => {
                let qd: Vec<f64> = (0..q.len()).map(|j| (3.0 * q[j] - 4.0 * qn[j] + qm1[j]) / (2.0 * h)).collect();
                let pe = m.fluid_power(t1, q, &qd)?;
                self.work += 0.5 * h * (self.p_end_prev + pe);
                self.p_end_prev = pe;
                pe
            }
            None => {
                let (qt, qd) = theta_states(q, qn, h, theta, self.alg);
                let pm = m.fluid_power(t1 - (1.0 - theta) * h, &qt, &qd)?;
                self.work += pm * h;
                if self.scheme == TimeScheme::Bdf2 {
                    self.p_end_prev = m.fluid_power(t1, q, &qd)?;
                }
                pm
            }
        };
        self.q_nm1 = Some(qn.to_vec());
        if i.is_multiple_of(self.output_every) || last {
            let tip = m.tip(q);
            let (k, s) = m.structure_energy(q);
            self.trace.rows.push(row(t1, tip, k, s, self.work, p));
        }
        if self.plan.every > 0 && i.is_multiple_of(self.plan.every) && t1 >= self.plan.from_time - 1e-12 {
            self.snaps.push((t1, q.to_vec()));
        }
        Ok(())
    }
    fn payload(&self) -> FsiRunPayload {
        FsiRunPayload { rows: self.trace.rows.clone(), work: self.work, p_end_prev: self.p_end_prev, q_nm1: self.q_nm1.clone() }
    }
}

/// [`run_fsi_with`] with checkpoints, resume and interruption ([`RunControl`]).
pub fn run_fsi_controlled(m: &mut Fsi, case: &Case, progress: &dyn Progress, plan: SnapshotPlan, control: &RunControl) -> Result<FsiRun> {
    let resume = control.resume_as::<FsiRunPayload>(case)?;
    let ns = NewtonSettings::from(&case.newton);
    let st = initial_state(m, case, &ns, progress)?;
    let (mut q, qbase) = (st.q, st.q_base);
    let tc = &case.time;
    let dt = tc.dt;
    let mut stepper = Stepper::with_settings(&*m, tc.scheme, tc.theta, dt, 0.0, ns, StepSettings::from(tc))?;
    let theta = stepper.theta;
    let alg = m.algebraic();
    let tip_base = m.tip(&qbase);
    let tip0 = m.tip(&q);
    let (k0, s0) = m.structure_energy(&q);
    let (kb, sb) = m.structure_energy(&qbase);
    let zeros = vec![0.0; q.len()];
    let p_end_prev = m.fluid_power(0.0, &q, &zeros)?;
    let trace = Trace { rows: vec![row(0.0, tip0, k0, s0, 0.0, p_end_prev)] };
    let mut snaps = Vec::new();
    if plan.every > 0 && plan.from_time <= 0.0 {
        snaps.push((0.0, q.clone()));
    }
    let mut rec = FsiRecorder {
        m: &*m,
        alg,
        theta,
        scheme: tc.scheme,
        output_every: tc.output_every,
        plan,
        trace,
        work: 0.0,
        p_end_prev,
        q_nm1: None,
        snaps,
    };
    let restore = |r: &mut FsiRecorder, p: FsiRunPayload| {
        (r.trace.rows, r.work, r.p_end_prev, r.q_nm1) = (p.rows, p.work, p.p_end_prev, p.q_nm1);
        r.snaps.clear();
    };
    let t0 = Instant::now();
    // fixed steps, or error-controlled ones to the same end time (time.tol)
    let plan_steps = StepPlan { steps: tc.steps, t_end: tc.steps as f64 * dt, control: crate::studies::settings::error_control(tc) };
    let time = |t: f64| format!("{t:.5}");
    let stepping =
        run_transient(&*m, &mut stepper, &mut q, &plan_steps, (case, control, resume), progress, (1.0, time), &mut rec, restore)?;
    let FsiRecorder { mut trace, work, snaps, .. } = rec;
    if trace.rows.last().map(|r| r.t) != Some(stepper.t) {
        let tip = m.tip(&q);
        let (k, s) = m.structure_energy(&q);
        trace.rows.push(row(stepper.t, tip, k, s, work, f64::NAN));
    }
    let total = t0.elapsed().as_secs_f64();
    // fits of the transverse tip motion
    let tt: Vec<f64> = trace.t();
    let ty: Vec<f64> = trace.column(|r| r.tip_y);
    let period2 = 2.0 * std::f64::consts::PI / m.invacuo_omega(2);
    let skip = if case.fsi.as_ref().map(|f| f.start) == Some(FsiStart::BaseEigenvector) { 0.0 } else { FIT_SKIP_PERIODS };
    let (i0, i1, window) = fit_window(&tt, &ty, tip_base[1], m.ramp_time, skip, period2);
    let (fit, fit_early, fit_late, fit_method) = if i1 > i0 {
        fit_with_halves(&tt[i0..i1], &ty[i0..i1], tip_base[1])
    } else {
        (None, None, None, "no fit: empty window".to_string())
    };
    let periodicity = periodicity(&tt, &ty, PeriodicityTest::default());
    let ia = tt.iter().position(|&x| x >= 2.0 * m.ramp_time).unwrap_or(tt.len());
    let fit_all = fit_trace(&tt[ia..], &ty[ia..], tip_base[1]).0;
    // over the whole run, the initial state included
    let excursion = ty.iter().fold(0.0f64, |a, v| a.max((v - tip_base[1]).abs()));
    let (kf, sf) = m.structure_energy(&q);
    let e_init = k0 + s0;
    let e_fin = kf + sf;
    let e_base = kb + sb;
    let residual = (e_fin - e_init) - work;
    let balance = residual.abs() / e_init.abs().max(e_fin.abs()).max(1e-300);
    // energy over the last fitted period
    let tend = stepper.t;
    let per_cycle = fit.as_ref().filter(|f| f.omega > 0.0).map(|f| 2.0 * std::f64::consts::PI / f.omega).filter(|&p| p <= tend);
    let energy = |t: f64| trace.at(t, |r| r.structure_kinetic) + trace.at(t, |r| r.structure_strain);
    let work_per_cycle = per_cycle.map(|p| trace.at(tend, |r| r.fluid_work) - trace.at(tend - p, |r| r.fluid_work));
    let de_per_cycle = per_cycle.map(|p| energy(tend) - energy(tend - p));
    let work_linear = per_cycle.zip(fit.as_ref()).map(|(p, f)| (e_fin - e_base) * (1.0 - (-2.0 * f.growth_rate * p).exp()));
    Ok(FsiRun {
        start: case.fsi.as_ref().map(|f| f.start).unwrap_or_default(),
        scheme: tc.scheme,
        dt,
        steps: tc.steps,
        stepping,
        periodicity,
        fit,
        fit_window: window,
        fit_method,
        fit_early,
        fit_late,
        fit_all,
        start_eigenvalue: st.eigenvalue.map(|z| [z.re, z.im]),
        start_eigenvalue_discrete: st.eigenvalue.map(|z| {
            let d = discrete_eigenvalue(z, dt, tc.scheme, theta);
            [d.re, d.im]
        }),
        tip_initial: tip0,
        tip_base,
        tip_excursion_max: excursion,
        tip_excursion_max_over_length: excursion / m.plate_dims().0,
        fluid_work_per_cycle: work_per_cycle,
        structure_energy_change_per_cycle: de_per_cycle,
        fluid_work_per_cycle_linear: work_linear,
        fluid_work_total: work,
        structure_energy_initial: e_init,
        structure_energy_final: e_fin,
        structure_energy_base: e_base,
        energy_balance_error: balance,
        energy_balance_residual: residual,
        total_seconds: total,
        base_state_seconds: st.seconds,
        unknowns: m.n_dofs(),
        trace,
        snapshots: snaps,
    })
}
