//! In-vacuo structure studies (beam and 2-d plate): steady (incremental
//! load), run (release from the loaded state and integrate freely), eigen
//! (linear modes about the steady state, labelled and compared with
//! Euler-Bernoulli theory omega_n = b_n^2 h / (l^2 sqrt(12 Lambda^2 f)),
//! f = 1 for the beam and 1 - nu^2 for the plane-strain plate).

use crate::analysis::fit::{fit_damped_sinusoid, Fit};
use crate::analysis::reference::euler_bernoulli_omega;
use crate::case::{Case, LoadKind, ProblemKind, TimeScheme};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::models::beam1d::Beam1d;
use crate::models::{InVacuoModel, ModeKind};
use crate::solvers::eigen::{EigenPair, EigenSettings};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::{self, NewtonSettings};
use crate::solvers::time::{SteadyProblem, StepCounts, StepSettings, Stepper};
use crate::studies::settings::OfCase;
use faer::c64;
use serde::Serialize;
use std::time::Instant;

/// Build the in-vacuo model of a case.
pub fn build(case: &Case) -> Result<Box<dyn InVacuoModel>> {
    match case.problem.kind {
        ProblemKind::InvacuoBeam1d => Ok(Box::new(Beam1d::from_case(case)?)),
        ProblemKind::InvacuoSolid2d => crate::models::build_solid2d_invacuo(case),
        k => Err(VelumError::case("problem.kind", format!("{} is not an in-vacuo structure", k.as_str()))),
    }
}

/// One load increment of a steady solve.
#[derive(Debug, Clone, Serialize)]
pub struct Increment {
    pub load_factor: f64,
    pub tip: [f64; 2],
    pub newton_iterations: usize,
    pub final_residual: f64,
}

/// Result of a steady solve.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyResult {
    pub tip: [f64; 2],
    /// Tip deflection from the undeformed tip (x, y).
    pub tip_deflection: [f64; 2],
    pub increments: Vec<Increment>,
    /// Halvings of increments whose Newton failed.
    pub halvings: usize,
    pub newton_iterations_total: usize,
    pub seconds: f64,
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// Largest number of halvings of one load increment in [`steady`].
pub const MAX_HALVINGS: usize = 10;

/// Apply the case's load in equal increments with Newton (an increment whose
/// Newton fails is halved, see [`MAX_HALVINGS`]).
pub fn steady(model: &mut dyn InVacuoModel, case: &Case, progress: &dyn Progress) -> Result<SteadyResult> {
    let t0 = Instant::now();
    let mut q = model.initial_state();
    let tip0 = model.tip(&q);
    let ns = NewtonSettings::of(case);
    let sym = SymbolicFactor::with_kind(model.pattern(), ns.lu)?;
    let mut lu = SparseLu::new(&sym);
    let ninc = if case.load.kind == LoadKind::None { 1 } else { case.load.increments };
    let mut incs = Vec::new();
    let mut total = 0;
    let mut halvings = 0;
    // the case's increments; an increment whose Newton fails is halved (up
    // to MAX_HALVINGS times) and the state restored, so large loads on thin
    // plates converge with the default increments
    let mut done = 0.0;
    for i in 1..=ninc {
        let target = if case.load.kind == LoadKind::None { 0.0 } else { i as f64 / ninc as f64 };
        let mut step = target - done;
        let mut depth = 0;
        loop {
            let f = if (done + step - target).abs() < 1e-14 { target } else { done + step };
            model.set_load_factor(f);
            let mut trial = q.clone();
            let solved = {
                let prob = SteadyProblem { sys: &*model, t: 0.0 };
                newton::solve(&prob, &mut trial, &sym, &mut lu, &ns)
            };
            match solved {
                Ok(rep) => {
                    q = trial;
                    total += rep.iterations;
                    incs.push(Increment {
                        load_factor: f,
                        tip: model.tip(&q),
                        newton_iterations: rep.iterations,
                        final_residual: *rep.residual_history.last().unwrap_or(&0.0),
                    });
                    done = f;
                    if f == target {
                        break;
                    }
                    // after a success, try the rest of the increment
                    step = target - done;
                }
                Err(e) => {
                    depth += 1;
                    halvings += 1;
                    if depth > MAX_HALVINGS {
                        model.set_load_factor(done);
                        return Err(VelumError::not_converged(
                            "steady load increments",
                            format!("load factor {done} reached, increment to {target} halved {MAX_HALVINGS} times: {e}"),
                        ));
                    }
                    step *= 0.5;
                }
            }
        }
        progress.inc(1);
    }
    let tip = model.tip(&q);
    Ok(SteadyResult {
        tip,
        tip_deflection: [tip[0] - tip0[0], tip[1] - tip0[1]],
        increments: incs,
        halvings,
        newton_iterations_total: total,
        seconds: t0.elapsed().as_secs_f64(),
        state: q,
    })
}

/// Columns of [`RunResult::trace`].
pub const RUN_TRACE_HEADER: [&str; 6] = ["t", "tip_x", "tip_y", "kinetic", "strain", "energy"];

/// Result of a free-oscillation run.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    pub steps: usize,
    /// Steps completed (< steps when a step failed: see `stopped_early`).
    pub steps_done: usize,
    pub stopped_early: Option<String>,
    pub dt: f64,
    pub scheme: TimeScheme,
    pub fit: Option<Fit>,
    /// max |E(t) - E(0)| / E(0) of the total mechanical energy.
    pub energy_drift: f64,
    pub initial_energy: f64,
    pub newton_iterations_mean: f64,
    /// Assemblies, factorisations and solves of the run.
    pub counts: StepCounts,
    pub seconds_per_step: f64,
    pub total_seconds: f64,
    pub initial_tip: [f64; 2],
    /// Rows [t, tip_x, tip_y, kinetic, strain, energy] (header [`RUN_TRACE_HEADER`]).
    #[serde(skip)]
    pub trace: Vec<[f64; 6]>,
    #[serde(skip)]
    pub snapshots: Vec<(f64, Vec<[f64; 3]>)>,
    /// Full states at the snapshot times (for VTK output).
    #[serde(skip)]
    pub snapshot_states: Vec<(f64, Vec<f64>)>,
}

/// Release from the loaded steady state and integrate freely.
pub fn run(model: &mut dyn InVacuoModel, case: &Case, progress: &dyn Progress, n_snapshots: usize) -> Result<RunResult> {
    let st = steady(model, case, &crate::io::Silent)?;
    let mut q = st.state.clone();
    model.set_load_factor(0.0);
    let ns = NewtonSettings::of(case);
    let tc = &case.time;
    let mut stepper = Stepper::with_settings(&*model, tc.scheme, tc.theta, tc.dt, 0.0, ns, StepSettings::from(tc))?;
    let (k0, s0) = model.energy(&q);
    let e0 = k0 + s0;
    let tip0 = model.tip(&q);
    let mut trace = vec![[0.0, tip0[0], tip0[1], k0, s0, k0 + s0]];
    let mut drift = 0.0f64;
    let snap_every = tc.steps.checked_div(n_snapshots).map(|e| e.max(1)).unwrap_or(usize::MAX);
    let mut snaps = vec![(0.0, model.centreline(&q))];
    let mut snap_states = vec![(0.0, q.clone())];
    let mut stopped = None;
    let mut steps_done = 0;
    let t0 = Instant::now();
    for i in 1..=tc.steps {
        if let Err(e) = stepper.step(&*model, &mut q) {
            stopped = Some(format!("step {i} (t = {:.5}) failed: {e}", stepper.t + tc.dt));
            break;
        }
        steps_done = i;
        let (k, s) = model.energy(&q);
        drift = drift.max(((k + s) - e0).abs() / e0.abs().max(1e-300));
        if i % tc.output_every == 0 || i == tc.steps {
            let tip = model.tip(&q);
            trace.push([stepper.t, tip[0], tip[1], k, s, k + s]);
        }
        if i % snap_every == 0 {
            snaps.push((stepper.t, model.centreline(&q)));
            snap_states.push((stepper.t, q.clone()));
        }
        progress.inc(1);
    }
    let total = t0.elapsed().as_secs_f64();
    let tt: Vec<f64> = trace.iter().map(|r| r[0]).collect();
    let ty: Vec<f64> = trace.iter().map(|r| r[2]).collect();
    let fit = fit_damped_sinusoid(&tt, &ty);
    if trace.last().map(|r| r[0]) != Some(stepper.t) {
        let tip = model.tip(&q);
        let (k, s) = model.energy(&q);
        trace.push([stepper.t, tip[0], tip[1], k, s, k + s]);
    }
    Ok(RunResult {
        steps: tc.steps,
        steps_done,
        stopped_early: stopped,
        dt: tc.dt,
        scheme: tc.scheme,
        fit,
        energy_drift: drift,
        initial_energy: e0,
        newton_iterations_mean: stepper.total_newton_iterations as f64 / steps_done.max(1) as f64,
        counts: stepper.counts,
        seconds_per_step: total / steps_done.max(1) as f64,
        total_seconds: total,
        initial_tip: tip0,
        trace,
        snapshots: snaps,
        snapshot_states: snap_states,
    })
}

/// One labelled eigenpair: the solver's pair, bending or axial, and (bending
/// modes with omega > 0, numbered by frequency) the Euler-Bernoulli comparison.
#[derive(Debug, Clone, Serialize)]
pub struct LabelledPair {
    #[serde(flatten)]
    pub pair: EigenPair,
    pub kind: ModeKind,
    pub transverse_share: f64,
    /// Bending mode number matched to Euler-Bernoulli theory (by frequency order).
    pub mode: Option<usize>,
    pub theory_omega: Option<f64>,
    pub relative_error: Option<f64>,
}

impl std::ops::Deref for LabelledPair {
    type Target = EigenPair;
    fn deref(&self) -> &EigenPair {
        &self.pair
    }
}

/// Result of an in-vacuo eigen solve.
#[derive(Debug, Clone, Serialize)]
pub struct EigenResult {
    pub eigenvalues: Vec<LabelledPair>,
    pub shifts: Vec<[f64; 2]>,
    pub lu_seconds: f64,
    pub arnoldi_seconds: f64,
    pub assembly_seconds: f64,
    pub total_seconds: f64,
    pub base_tip: [f64; 2],
    #[serde(skip)]
    pub base_state: Vec<f64>,
}

/// Modes about the steady (loaded) state.
pub fn eigen(model: &mut dyn InVacuoModel, case: &Case) -> Result<EigenResult> {
    let t0 = Instant::now();
    let st = steady(model, case, &crate::io::Silent)?;
    let q = st.state;
    let es = EigenSettings::of(case);
    let shifts: Vec<c64> = case.eigen.shifts.iter().map(|s| c64::new(s[0], s[1])).collect();
    let sc = crate::studies::pipeline::factor_and_scan(&*model, &q, &shifts, &es, false)?;
    let (ms, assembly_seconds) = (sc.ms, sc.assembly_seconds);
    let (l, h, lam, fac) = model.beam_theory();
    // label, then number bending modes with omega > 0 in order of frequency
    let mut lab: Vec<LabelledPair> = ms
        .pairs
        .iter()
        .map(|p| {
            let ml = model.classify(&p.vector);
            LabelledPair {
                pair: p.clone(),
                kind: ml.kind,
                transverse_share: ml.transverse_share,
                mode: None,
                theory_omega: None,
                relative_error: None,
            }
        })
        .collect();
    lab.sort_by(|x, y| x.im.abs().total_cmp(&y.im.abs()).then(y.im.total_cmp(&x.im)));
    let mut nb = 0;
    for p in lab.iter_mut() {
        if p.kind == ModeKind::Bending && p.im > 0.0 {
            nb += 1;
            let w = euler_bernoulli_omega(nb, h, l, lam * fac);
            p.mode = Some(nb);
            p.theory_omega = Some(w);
            p.relative_error = Some((p.im - w) / w);
        }
    }
    Ok(EigenResult {
        eigenvalues: lab,
        shifts: case.eigen.shifts.clone(),
        lu_seconds: ms.lu_seconds(),
        arnoldi_seconds: ms.arnoldi_seconds(),
        assembly_seconds,
        total_seconds: t0.elapsed().as_secs_f64(),
        base_tip: st.tip,
        base_state: q,
    })
}

/// Centreline shapes of the bending modes 1..6 of an eigen result: the
/// transverse displacement of the base state perturbed along each mode
/// (phase making its largest component real), normalised to a largest value
/// of 1. Returns the header (xi, mode1, ...) and rows at the centreline
/// samples, and the perturbed states (for VTK).
pub fn mode_shapes(model: &dyn InVacuoModel, res: &EigenResult) -> (Vec<String>, Vec<Vec<f64>>, Vec<(usize, Vec<f64>)>) {
    let base = model.centreline(&res.base_state);
    let mut rows: Vec<Vec<f64>> = base.iter().map(|p| vec![p[0]]).collect();
    let mut header = vec!["xi".to_string()];
    let mut states = Vec::new();
    for p in &res.eigenvalues {
        let Some(m) = p.mode.filter(|&m| m <= 6) else { continue };
        let v = &p.vector;
        let vmax = v.iter().fold(0.0f64, |a, z| a.max(z.norm()));
        let (ir, _) = v.iter().enumerate().fold((0, 0.0f64), |acc, (i, z)| if z.norm() > acc.1 { (i, z.norm()) } else { acc });
        let ph = v[ir].conj() / v[ir].norm().max(1e-300);
        let eps = 1e-3 / vmax.max(1e-300);
        let qp: Vec<f64> = res.base_state.iter().zip(v).map(|(b, z)| b + eps * (z * ph).re).collect();
        let sh = model.centreline(&qp);
        let amp = sh.iter().zip(&base).fold(0.0f64, |a, (s, b)| a.max((s[2] - b[2]).abs())).max(1e-300);
        for (r, (s, b)) in rows.iter_mut().zip(sh.iter().zip(&base)) {
            r.push((s[2] - b[2]) / amp);
        }
        header.push(format!("mode{m}"));
        states.push((m, qp));
    }
    (header, rows, states)
}
