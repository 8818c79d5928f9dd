//! Channel-flow studies (kinds `channel` and `orr_sommerfeld`).
//!
//! * `channel`: steady flow past the rigid splitter plate (THICK for
//!   channel.thickness > 0, SLIT for 0): a Stokes solve (Re = 0), then natural
//!   continuation in Re ([`crate::solvers::continuation`]: full step first,
//!   halved on failure); pressure drop dp = <p>_inlets - <p>_outlet (line
//!   averages) and the force of the fluid on the plate from the consistent
//!   reaction (fluid momentum residual summed over the plate nodes, clamp
//!   section weighted h_p/(h_s + h_p), see `models::channel`). Transients from
//!   rest with the inflow ramped over `time.ramp_steps` steps; modes about the
//!   steady flow.
//! * `orr_sommerfeld`: streamwise-periodic straight channel y in [-1, 1],
//!   x in [0, 2 pi / alpha], half-width and centreline-velocity units (Re is
//!   Orszag's), plane Poiseuille base flow. The least stable eigenvalue of the
//!   alpha harmonic (eigenvector dominated by exp(+i alpha x)) and
//!   c = i lambda / alpha (perturbations exp(i alpha x + lambda t), so
//!   lambda = -i alpha c: sigma = alpha c_i, omega = -alpha c_r), compared with
//!   Orszag (1971) when (Re, alpha) = (10000, 1); with a `[track]` section the
//!   critical Re by bisection of Re(lambda) = 0 in [re_start, re_end].

use crate::assembly::{Assembled, Want};
use crate::case::{Case, ProblemKind};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::mesh::channel::{Boundary, ChannelMesh};
use crate::models::channel::{mesh_opts, ChannelFlow, ChannelFlowParams, PeriodicChannel, PlateMotion};
use crate::solvers::continuation::{solve_and_continue, solve_here, ContinuationReport, ContinuationSettings};
use crate::solvers::eigen::{EigenPair, EigenSettings};
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::newton::NewtonSettings;
use crate::solvers::time::{StepCounts, StepSettings, Stepper};
use crate::studies::pipeline::{assemble_at, continuation_message, factor_and_scan, scan_assembled};
use crate::studies::settings::OfCase;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::time::Instant;

/// Orszag (1971), PROBLEM.md: least stable c at Re = 10000, alpha = 1.
pub const ORSZAG_C: [f64; 2] = [0.23752649, 0.00373967];
/// Orszag (1971): critical Reynolds number and wavenumber.
pub const ORSZAG_RE_C: f64 = 5772.22;
pub const ORSZAG_ALPHA_C: f64 = 1.02056;

/// The channel mesh of a case.
pub fn channel_mesh(case: &Case) -> Result<ChannelMesh> {
    let sec = case.channel.clone().unwrap_or_default();
    ChannelMesh::from_section(&sec, case.mesh.level.unwrap_or(1), &mesh_opts(case))
}

fn flow_params(case: &Case, ramp_time: f64) -> Result<ChannelFlowParams> {
    let f = case.flow.as_ref().ok_or_else(|| VelumError::case("flow", "section [flow] is required"))?;
    Ok(ChannelFlowParams { re: f.re, st: f.st, u_upper: f.u_upper, u_lower: f.u_lower, ramp_time })
}

/// The rigid-plate channel model of a case.
pub fn build_channel(case: &Case, motion: PlateMotion, ramp_time: f64) -> Result<ChannelFlow> {
    ChannelFlow::new(channel_mesh(case)?, flow_params(case, ramp_time)?, motion)
}

/// A steady channel flow.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyChannel {
    pub re: f64,
    pub unknowns: usize,
    pub pressure_drop: f64,
    pub drag: f64,
    pub lift: f64,
    /// The Stokes start (Re = 0) and the continuation steps to `re`.
    pub continuation: ContinuationReport,
    pub newton_iterations_total: usize,
    /// Wall time of one Jacobian assembly (K and C) at the solution.
    pub seconds_per_jacobian: f64,
    /// Mean wall time of one numeric sparse LU during Newton.
    pub seconds_per_lu: f64,
    pub total_seconds: f64,
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// Continuation settings of the channel: the full step to the target first,
/// halved on failure down to 1e-3 of it, no growth.
pub fn channel_continuation(target: f64) -> ContinuationSettings {
    let t = target.max(1e-12);
    ContinuationSettings { initial_step: t, min_step: 1e-3 * target.max(1.0), max_step: t, grow: 1.0, easy_iterations: 0 }
}

/// Newton for the steady flow at the model's Re: a Stokes solve, then natural
/// continuation in Re.
pub fn steady_channel(ch: &mut ChannelFlow, ns: &NewtonSettings, progress: &dyn Progress) -> Result<SteadyChannel> {
    let t0 = Instant::now();
    let target = ch.params.re;
    let sym = SymbolicFactor::with_kind(ch.pattern(), ns.lu)?;
    let mut q = ch.initial_guess();
    let done = solve_and_continue(
        ch,
        &mut q,
        0.0,
        target,
        &channel_continuation(target),
        ns,
        &sym,
        false,
        continuation_message(progress, target),
    )?;
    let its = done.first_newton_iterations;
    let mut rep = done.merged(0.0, "Stokes");
    ch.set_re(target);
    let z = vec![0.0; q.len()];
    let ta = Instant::now();
    let mut a = Assembled::default();
    ch.assemble(0.0, &q, &z, Want::ALL, &mut a)?;
    let tj = ta.elapsed().as_secs_f64();
    let f = ch.plate_force(0.0, &q, &z);
    let lu_count = rep.newton_iterations.saturating_sub(its);
    rep.seconds = t0.elapsed().as_secs_f64();
    Ok(SteadyChannel {
        re: target,
        unknowns: ch.n_dofs(),
        pressure_drop: ch.pressure_drop(0.0, &q),
        drag: f[0],
        lift: f[1],
        newton_iterations_total: rep.newton_iterations,
        continuation: rep.clone(),
        seconds_per_jacobian: tj,
        seconds_per_lu: if lu_count > 0 { rep.lu_seconds / lu_count as f64 } else { 0.0 },
        total_seconds: t0.elapsed().as_secs_f64(),
        state: q,
    })
}

/// The steady study of a `channel` case.
pub fn steady(case: &Case, progress: &dyn Progress) -> Result<(ChannelFlow, SteadyChannel)> {
    let mut ch = build_channel(case, PlateMotion::Rigid, 0.0)?;
    let res = steady_channel(&mut ch, &NewtonSettings::of(case), progress)?;
    Ok((ch, res))
}

/// The consistent nodal reaction on one plate node: reference position, face
/// and the force of the fluid on the plate there.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PlateReaction {
    pub x: f64,
    pub y: f64,
    /// 0 upper face, 1 tip, 2 lower face.
    pub face: usize,
    pub fx: f64,
    pub fy: f64,
}

/// Nodal reactions along the plate faces.
pub fn plate_reactions(ch: &ChannelFlow, q: &[f64]) -> Vec<PlateReaction> {
    let r = ch.model.raw_residual(0.0, q, &vec![0.0; q.len()]);
    let lay = &ch.model.layout;
    let mut rows = Vec::new();
    for (fi, b) in [Boundary::PlateUpper, Boundary::PlateTip, Boundary::PlateLower].iter().enumerate() {
        for &n in ch.mesh.boundary(*b) {
            let x = ch.mesh.fluid.nodes[n];
            rows.push(PlateReaction { x: x[0], y: x[1], face: fi, fx: -r[lay.vel(n, 0)], fy: -r[lay.vel(n, 1)] });
        }
    }
    rows
}

/// One sample of a channel transient.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ChannelSample {
    pub t: f64,
    pub pressure_drop: f64,
    pub drag: f64,
    pub lift: f64,
    pub newton_iterations: usize,
}

/// A channel transient from rest (or, without a ramp, from the Stokes flow).
#[derive(Debug, Clone, Serialize)]
pub struct ChannelRun {
    pub steps: usize,
    pub ramp_time: f64,
    pub newton_iterations_mean: f64,
    /// Assemblies, factorisations and solves of the run.
    pub counts: StepCounts,
    pub total_seconds: f64,
    pub seconds_per_step: f64,
    #[serde(rename = "final")]
    pub last: ChannelSample,
    #[serde(skip)]
    pub trace: Vec<ChannelSample>,
}

/// `velum run` of a `channel` case: inflow ramped over `time.ramp_steps` steps.
pub fn run(case: &Case, progress: &dyn Progress) -> Result<(ChannelFlow, ChannelRun)> {
    if case.problem.kind != ProblemKind::Channel {
        return Err(VelumError::unsupported("run", case.problem.kind.as_str()));
    }
    let tc = &case.time;
    let ramp = tc.ramp_steps as f64 * tc.dt;
    let ns = NewtonSettings::of(case);
    let mut ch = build_channel(case, PlateMotion::Rigid, ramp)?;
    let mut q = if ramp > 0.0 {
        vec![0.0; ch.n_dofs()]
    } else {
        // impulsive start from the Stokes flow
        let re = ch.params.re;
        ch.set_re(0.0);
        let sym = SymbolicFactor::with_kind(ch.pattern(), ns.lu)?;
        let mut lu = SparseLu::new(&sym);
        let mut q = ch.initial_guess();
        solve_here(&ch, &mut q, &ns, &sym, &mut lu)?;
        ch.set_re(re);
        q
    };
    progress.start("run", tc.steps as u64);
    let mut st = Stepper::with_settings(&ch, tc.scheme, tc.theta, tc.dt, 0.0, ns, StepSettings::from(tc))?;
    let z = vec![0.0; q.len()];
    let f0 = ch.plate_force(0.0, &q, &z);
    let mut trace =
        vec![ChannelSample { t: 0.0, pressure_drop: ch.pressure_drop(0.0, &q), drag: f0[0], lift: f0[1], newton_iterations: 0 }];
    let t0 = Instant::now();
    for i in 1..=tc.steps {
        let rep = st.step(&ch, &mut q)?;
        if i % tc.output_every == 0 || i == tc.steps {
            let qd = st.rate(&q);
            let f = ch.plate_force(st.t, &q, &qd);
            trace.push(ChannelSample {
                t: st.t,
                pressure_drop: ch.pressure_drop(st.t, &q),
                drag: f[0],
                lift: f[1],
                newton_iterations: rep.iterations,
            });
        }
        progress.inc(1);
    }
    progress.finish();
    let total = t0.elapsed().as_secs_f64();
    let last = *trace.last().unwrap_or(&trace[0]);
    let res = ChannelRun {
        steps: tc.steps,
        ramp_time: ramp,
        newton_iterations_mean: st.total_newton_iterations as f64 / tc.steps as f64,
        counts: st.counts,
        total_seconds: total,
        seconds_per_step: total / tc.steps as f64,
        last,
        trace,
    };
    Ok((ch, res))
}

/// Modes about the steady channel flow.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelEigen {
    pub eigenvalues: Vec<EigenPair>,
    pub steady: SteadyChannel,
    pub assembly_seconds: f64,
    pub lu_seconds: f64,
    pub arnoldi_seconds: f64,
}

/// `velum eigen` of a `channel` case.
pub fn eigen(case: &Case) -> Result<(ChannelFlow, ChannelEigen)> {
    let es = EigenSettings::of(case);
    let ns = NewtonSettings::of(case);
    let mut ch = build_channel(case, PlateMotion::Rigid, 0.0)?;
    let st = steady_channel(&mut ch, &ns, &crate::io::Silent)?;
    let q = &st.state;
    let shifts: Vec<c64> = case.eigen.shifts.iter().map(|s| c64::new(s[0], s[1])).collect();
    let sc = factor_and_scan(&ch, q, &shifts, &es, false)?;
    let (ms, assembly_seconds) = (sc.ms, sc.assembly_seconds);
    let res = ChannelEigen {
        lu_seconds: ms.lu_seconds(),
        arnoldi_seconds: ms.arnoldi_seconds(),
        eigenvalues: ms.pairs,
        steady: st,
        assembly_seconds,
    };
    Ok((ch, res))
}

/// The steady plane Poiseuille flow of an `orr_sommerfeld` case, by Newton
/// from the analytic base flow (a check that it is the discrete steady state).
#[derive(Debug, Clone, Serialize)]
pub struct PoiseuilleSteady {
    pub newton: crate::solvers::newton::NewtonReport,
    pub max_axial_velocity: f64,
    #[serde(skip)]
    pub seconds: f64,
}

/// `velum steady` of an `orr_sommerfeld` case: Newton from the analytic base flow.
pub fn poiseuille(case: &Case) -> Result<(PeriodicChannel, PoiseuilleSteady)> {
    let ns = NewtonSettings::of(case);
    let pc = periodic_channel(case)?;
    let mut q = pc.base_flow();
    let sym = SymbolicFactor::with_kind(pc.pattern(), ns.lu)?;
    let mut lu = SparseLu::new(&sym);
    let t0 = Instant::now();
    let rep = crate::solvers::newton::solve(&crate::solvers::time::SteadyProblem { sys: &pc, t: 0.0 }, &mut q, &sym, &mut lu, &ns)?;
    let (raw, _) = pc.model.raw_state(0.0, &q, &vec![0.0; q.len()]);
    let umax = (0..pc.rect.fluid.n_nodes()).map(|n| raw[pc.model.layout.vel(n, 0)]).fold(0.0f64, f64::max);
    let seconds = t0.elapsed().as_secs_f64();
    Ok((pc, PoiseuilleSteady { newton: rep, max_axial_velocity: umax, seconds }))
}

/// The periodic channel of an orr_sommerfeld case (mesh.nx, mesh.ny, mesh.grading).
pub fn periodic_channel(case: &Case) -> Result<PeriodicChannel> {
    let f = case.flow.as_ref().ok_or_else(|| VelumError::case("flow", "section [flow] is required"))?;
    let alpha = f.alpha.ok_or_else(|| VelumError::case("flow.alpha", "is required for kind orr_sommerfeld"))?;
    if f.st != 1.0 {
        return Err(VelumError::case("flow.st", "the Orr-Sommerfeld case uses St = 1"));
    }
    let nx = case.mesh.nx.unwrap_or(24);
    let ny = case.mesh.ny.unwrap_or(64);
    if nx < 2 {
        return Err(VelumError::case("mesh.nx", "needs at least 2 elements along the period"));
    }
    PeriodicChannel::new(f.re, alpha, nx, ny, case.mesh.grading.unwrap_or(6.0))
}

/// The least stable eigenvalue of one harmonic.
#[derive(Debug, Clone, Serialize)]
pub struct OsMode {
    pub re_number: f64,
    pub alpha: f64,
    pub lambda: [f64; 2],
    /// c = i lambda / alpha
    pub c: [f64; 2],
    /// Dominant wavenumber index k (eigenvector ~ exp(i k alpha x)) and its share.
    pub harmonic: i32,
    pub harmonic_share: f64,
    pub residual_rel: f64,
    pub lu_seconds: f64,
    pub arnoldi_seconds: f64,
    pub assembly_seconds: f64,
    pub eigen_seconds: f64,
}

/// Dominant harmonic k of an eigenvector of the periodic channel and its share.
pub fn dominant_harmonic(pc: &PeriodicChannel, v: &[c64]) -> (i32, f64) {
    let wc = pc.wavenumber_content(v, 3);
    let tot: f64 = wc.iter().map(|w| w.1).sum::<f64>().max(1e-300);
    let (k, e) = wc.iter().fold((0, 0.0), |acc, w| if w.1 > acc.1 { (w.0, w.1) } else { acc });
    (k, e / tot)
}

/// Least stable k = +1 eigenvalue of the periodic channel at its Re, shifts `shifts`.
pub fn os_least_stable(pc: &PeriodicChannel, shifts: &[[f64; 2]], es: &EigenSettings) -> Result<(OsMode, Vec<EigenPair>)> {
    let q = pc.base_flow();
    let at = assemble_at(pc, &q, Want::ALL)?;
    let rmax = at.assembled.r.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if rmax > 1e-8 {
        return Err(VelumError::solver("orr_sommerfeld", format!("the Poiseuille base flow has residual {rmax:.2e}")));
    }
    let shifts: Vec<c64> = shifts.iter().map(|s| c64::new(s[0], s[1])).collect();
    let sc = scan_assembled(pc, &at, &shifts, es, false)?;
    let (ms, assembly_seconds, eigen_seconds) = (sc.ms, sc.assembly_seconds, sc.eigen_seconds);
    let pairs = ms.pairs.clone();
    let mut best: Option<(usize, i32, f64)> = None;
    for (i, p) in pairs.iter().enumerate() {
        if !p.converged {
            continue;
        }
        let (k, share) = dominant_harmonic(pc, &p.vector);
        if k == 1 && best.map(|b| p.re > pairs[b.0].re).unwrap_or(true) {
            best = Some((i, k, share));
        }
    }
    let (i, k, share) = best.ok_or_else(|| {
        VelumError::not_converged("orr_sommerfeld eigen", "no converged eigenvalue of the alpha harmonic near the shifts")
    })?;
    let p = &pairs[i];
    let al = pc.alpha;
    let mode = OsMode {
        re_number: pc.model.kernel.re,
        alpha: al,
        lambda: [p.re, p.im],
        c: [-p.im / al, p.re / al],
        harmonic: k,
        harmonic_share: share,
        residual_rel: p.residual_rel,
        lu_seconds: ms.lu_seconds(),
        arnoldi_seconds: ms.arnoldi_seconds(),
        assembly_seconds,
        eigen_seconds,
    };
    Ok((mode, pairs))
}

/// One bisection step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BisectionStep {
    pub re: f64,
    pub sigma: f64,
    pub omega: f64,
}

/// Critical Re at the case's alpha: bisection of Re(lambda) = 0 on [re_start, re_end].
pub fn os_critical(case: &Case, es: &EigenSettings, progress: &dyn Progress) -> Result<(f64, Vec<BisectionStep>)> {
    let tr = case.track.as_ref().ok_or_else(|| VelumError::case("track", "section [track] is required for the critical Re"))?;
    let mut shift = case.eigen.shifts.first().copied().unwrap_or([0.0, 0.0]);
    let mut steps = Vec::new();
    let eval = |re: f64, shift: &mut [f64; 2], steps: &mut Vec<BisectionStep>| -> Result<f64> {
        let mut c = case.clone();
        if let Some(f) = c.flow.as_mut() {
            f.re = re;
        }
        let pc = periodic_channel(&c)?;
        let (m, _) = os_least_stable(&pc, &[*shift], es)?;
        *shift = [0.0, m.lambda[1]];
        steps.push(BisectionStep { re, sigma: m.lambda[0], omega: m.lambda[1] });
        progress.message(&format!("Re {re:.3}"));
        Ok(m.lambda[0])
    };
    let (mut a, mut b) = (tr.re_start, tr.re_end);
    let fa = eval(a, &mut shift, &mut steps)?;
    let fb = eval(b, &mut shift, &mut steps)?;
    if fa * fb > 0.0 {
        return Err(VelumError::case("track.re_start", format!("Re(lambda) has the same sign at {a} ({fa:.3e}) and {b} ({fb:.3e})")));
    }
    let mut fa_sign = fa.signum();
    while (b - a).abs() > tr.re_tol * a.abs().max(b.abs()) {
        let m = 0.5 * (a + b);
        let fm = eval(m, &mut shift, &mut steps)?;
        if fm.signum() == fa_sign {
            a = m;
            fa_sign = fm.signum();
        } else {
            b = m;
        }
    }
    Ok((0.5 * (a + b), steps))
}

/// Orszag's reference beside the computed mode nearest it, when (Re, alpha) are his.
#[derive(Debug, Clone, Serialize)]
pub struct OrszagComparison {
    pub reference: &'static str,
    pub c_reference: [f64; 2],
    /// c of the converged alpha-harmonic pair nearest the reference.
    pub c_nearest: [f64; 2],
    pub error_c_r: f64,
    pub error_c_i: f64,
    /// Whether that pair is also the least stable one.
    pub nearest_is_least_stable: bool,
}

/// The critical Re found by bisection.
#[derive(Debug, Clone, Serialize)]
pub struct OsCritical {
    pub re_c: f64,
    pub alpha: f64,
    pub evaluations: usize,
    pub relative_error_vs_orszag: Option<f64>,
    pub re_c_reference: f64,
    #[serde(skip)]
    pub steps: Vec<BisectionStep>,
}

/// The Orr-Sommerfeld study: least stable mode, Orszag comparison, critical Re.
#[derive(Debug, Clone, Serialize)]
pub struct OsStudy {
    pub least_stable: OsMode,
    pub orszag: Option<OrszagComparison>,
    pub critical: Option<OsCritical>,
    pub convention: &'static str,
    pub units: &'static str,
    pub total_seconds: f64,
    #[serde(skip)]
    pub pairs: Vec<EigenPair>,
}

/// `velum eigen` of an `orr_sommerfeld` case.
pub fn orr_sommerfeld(case: &Case, progress: &dyn Progress) -> Result<(PeriodicChannel, OsStudy)> {
    let t0 = Instant::now();
    let es = EigenSettings::of(case);
    let pc = periodic_channel(case)?;
    let (mode, pairs) = os_least_stable(&pc, &case.eigen.shifts, &es)?;
    let is_ref = (mode.re_number - 10000.0).abs() < 1e-9 && (mode.alpha - 1.0).abs() < 1e-12;
    // compare with the converged alpha-harmonic pair nearest the reference (c = i lambda / alpha)
    let al = mode.alpha;
    let lref = c64::new(al * ORSZAG_C[1], -al * ORSZAG_C[0]);
    let orszag = if is_ref {
        pairs
            .iter()
            .filter(|p| p.converged && dominant_harmonic(&pc, &p.vector).0 == 1)
            .min_by(|a, b| (a.lambda() - lref).norm().total_cmp(&(b.lambda() - lref).norm()))
            .map(|p| {
                let c = [-p.im / al, p.re / al];
                OrszagComparison {
                    reference: "Orszag (1971), docs/problem.md",
                    c_reference: ORSZAG_C,
                    c_nearest: c,
                    error_c_r: c[0] - ORSZAG_C[0],
                    error_c_i: c[1] - ORSZAG_C[1],
                    nearest_is_least_stable: (p.re - mode.lambda[0]).abs() < 1e-14 && (p.im - mode.lambda[1]).abs() < 1e-14,
                }
            })
    } else {
        None
    };
    let critical = if case.track.is_some() {
        progress.start("critical Re", 0);
        let (rec, steps) = os_critical(case, &es, progress)?;
        progress.finish();
        let is_crit = (mode.alpha - ORSZAG_ALPHA_C).abs() < 1e-9;
        Some(OsCritical {
            re_c: rec,
            alpha: mode.alpha,
            evaluations: steps.len(),
            relative_error_vs_orszag: is_crit.then(|| (rec - ORSZAG_RE_C) / ORSZAG_RE_C),
            re_c_reference: ORSZAG_RE_C,
            steps,
        })
    } else {
        None
    };
    let study = OsStudy {
        least_stable: mode,
        orszag,
        critical,
        convention: "perturbations exp(i alpha x + lambda t), lambda = -i alpha c; J x = lambda M x, J = dR/dq, M = -dR/d(dq/dt), R = -(weak residual)",
        units: "half-width and centreline velocity (Re = U_c h / nu)",
        total_seconds: t0.elapsed().as_secs_f64(),
        pairs,
    };
    Ok((pc, study))
}
