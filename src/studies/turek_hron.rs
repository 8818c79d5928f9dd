//! Studies of the Turek-Hron (2006) scene (problem kind `turek_hron`): the
//! steady benchmarks against the published values, the stability of the
//! FSI2/FSI3 steady states, the onset of flutter in the inflow speed, the
//! transients (start from rest with the published ramp, or along the
//! unstable eigenvector) and the per-level convergence tables.
//!
//! Units and symbols (see `models::turek_hron`): length D = 0.1 m, velocity
//! U (mean inflow), time D/U; eigenvalues lambda = sigma + i omega of
//! J x = lambda M x (J = -K, M = C at the steady state) in U/D, reported also
//! as a growth rate sigma U/D [1/s] and a frequency f = omega U / (2 pi D) [Hz];
//! displacements of point A in m, forces on cylinder + flag in N/m.
//!
//! * [`steady`]: the case's steady state, its benchmark quantities beside the
//!   published values and their relative errors value / published - 1.
//! * [`eigen`]: base state, the in-vacuo flag modes (Q9 flag alone, clamped,
//!   no gravity: J x = lambda M x at rest, lambda = i omega_n, time scale
//!   D sqrt(rho_s / E_s)), a multi-shift scan at the case's shifts, at
//!   i omega_n (n = 1..`structural_shifts`, mapped to U/D) and at the published
//!   oscillation frequency; every pair labelled by the share of its
//!   perturbation kinetic energy in the flag,
//!     s = E_s / (E_s + E_f),  E_f = 1/2 rho_f int |u'|^2 dA,  E_s = 1/2 rho_s int |V'|^2 dA_0,
//!   and by the Euler-Bernoulli cantilever shape its centreline deflection is
//!   closest to (overlap o_k = |<w, phi_k>|^2 / (||w||^2 ||phi_k||^2)); the
//!   wake mode of the rigid obstacle (CFD model, same U and mesh) beside.
//! * [`track`]: materials fixed, U swept from `track.re_start` to
//!   `track.re_end` (given as Re = U D / nu_f), the flag branches followed by
//!   [`crate::solvers::track`] and the first sign change of sigma refined by
//!   Newton on sigma(U) = 0 with the exact eigenvalue derivative
//!   ([`crate::solvers::onset::onset_newton`]). With `track.accuracy`: that on
//!   `track.coarse_level`, then on each finer level (nested corner sequence)
//!   the steady state at the coarser U_c and Newton on sigma(U) = 0 from the
//!   pair nearest the coarser i omega_c; from three levels on the Richardson
//!   estimate |U_c - U_inf| / U_inf, U_inf = U_l + (U_l - U_{l-1})/(2^p - 1)
//!   with the observed order p = log2(|U_{l-1} - U_{l-2}| / |U_l - U_{l-1}|)
//!   (capped at 4), until below the target or `track.max_level` (default 4).
//! * [`run`]: time integration (the case's `[time]` in seconds) from rest with
//!   the ramp (1 - cos(pi t / t_r))/2, or from the steady state plus the
//!   eigenvector; the trace ux(A), uy(A), drag, lift; the periodic statistics
//!   of the last periods (mean = (max + min)/2, amplitude = (max - min)/2,
//!   frequency = 1 / period between mean crossings, as the benchmark defines
//!   them) against the published ones; for the eigenvector start the
//!   damped-sinusoid fit of the early, linear part of uy(A) against the
//!   eigenvalue mapped through the time stepper
//!   ([`crate::solvers::time::discrete_eigenvalue`]).
//! * [`convergence`]: per mesh level, the steady quantities (CSM1, CFD1, CFD2,
//!   FSI1) or the flutter eigenvalue (FSI2, FSI3), with unknowns and times.
//! * [`steady_from_case_with_branch`] (`velum steady`, FSI model): which steady
//!   branch the continuation in U returned ([`BranchReport`]: uy(A), the lift,
//!   uy(A) / h, lift / drag, `symmetric` when |uy(A)| < 0.25 h and
//!   |lift| < 0.1 drag) and whether it jumped: the secant-predictor error
//!   check of [`crate::analysis::jumps`] on uy(A) and the lift along the
//!   accepted points (U_k, y_k) ([`continuation_jumps`], [`JumpCheck`]: a step
//!   whose change is more than 10 times what the previous steps predict and
//!   more than 0.02 of the quantity). A path that jumps is solved again
//!   with steps of at most [`REFINED_STEPS`] m/s and the refined state returned.
//!   [`branch_points`] and [`gravity_push`] are the study of docs/turek_hron.md
//!   "Steady branches of FSI3" (states and leading eigenvalues at stations in U;
//!   the flag pushed by a gravity g and released).

#![warn(missing_docs)]

use crate::analysis::fit::Fit;
use crate::analysis::jumps::jumps;
pub use crate::analysis::jumps::JumpCheck;
use crate::analysis::periodic::{periodicity, stats_over_fundamental, Periodicity, PeriodicityTest};
use crate::analysis::window::fit_with_halves;
use crate::assembly::{Assembled, Want};
use crate::case::{Case, TimeScheme, TurekHronModel, TurekHronStart, TurekHronTest};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::mesh::turek_hron::{TurekHronMesh, TurekHronMeshOpts};
use crate::models::turek_hron::{
    published_periodic, published_steady, relative_errors, PublishedPeriodic, PublishedSteady, TurekHronCfd, TurekHronCsm, TurekHronFsi,
    TurekHronGroups, TurekHronObservables, TurekHronParams, TurekHronScene, TurekHronSetup, LENGTH_SCALE,
};
use crate::models::ModelInfo;
use crate::solvers::continuation::{solve_and_continue, solve_here, ContinuationReport, ContinuationSettings};
use crate::solvers::eigen::{EigenPair, EigenSettings};
use crate::solvers::homotopy::{follow_pair, HomotopySettings, PairPath};
use crate::solvers::linear::LuKind;
use crate::solvers::linear::{SparseLu, SymbolicFactor};
use crate::solvers::max_norm;
use crate::solvers::newton::NewtonSettings;
use crate::solvers::normal_form::{hopf_normal_form, HopfPoint, NormalForm, NormalFormSettings, Onset, PositiveOnset};
use crate::solvers::onset::{onset_newton, OnsetNewton, OnsetSettings, OnsetStart};
use crate::solvers::time::{discrete_eigenvalue, theta_states, ErrorControl, StepPlan, StepSettings, Stepper};
use crate::solvers::track::{track as track_branches, TrackResult, TrackSettings};
use crate::studies::boundary::{BoundaryScene, ModeInfo, NamedValue, PointCriticality, RootSweep};
use crate::studies::pipeline::{factor_and_scan, labelled_scan, Prefixed};
use crate::studies::run_control::{run_transient, RunControl, StepRecorder, StepReport};
use crate::studies::settings::OfCase;
use crate::system::Parametric;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

/// A pair whose flag holds at least this share of the perturbation kinetic
/// energy is a flag (structural) mode; below it, a fluid mode.
pub const STRUCTURAL_SHARE: f64 = 0.02;

/// Frequency [Hz] of an angular frequency omega in U/D at time scale D/U = `time_scale` [s].
pub fn hertz(omega: f64, time_scale: f64) -> f64 {
    omega / (2.0 * PI * time_scale)
}

/// omega in U/D of a frequency f [Hz] at time scale D/U [s].
pub fn omega_of_hertz(f: f64, time_scale: f64) -> f64 {
    2.0 * PI * f * time_scale
}

// ---------------------------------------------------------------- steady

/// One benchmark quantity beside its published value.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityRow {
    /// The quantity: ux(A), uy(A), drag or lift.
    pub quantity: &'static str,
    /// Its unit: m or N/m.
    pub unit: &'static str,
    /// The computed value.
    pub value: f64,
    /// The published value (Turek and Hron 2006), if any.
    pub published: Option<f64>,
    /// value / published - 1.
    pub relative_error: Option<f64>,
}

/// `velum steady` of a Turek-Hron case.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyStudy {
    /// The steady solution against the published values.
    #[serde(flatten)]
    pub steady: TurekHronSteady,
    /// The nondimensional groups and scales of the case (Re, Q, Lambda^2, D/U, ...).
    pub groups: TurekHronGroups,
    /// The quantities the model has, with the published values (CSV rows).
    pub quantities: Vec<QuantityRow>,
    /// FSI model: which steady branch the continuation returned, and its jumps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub branch: Option<BranchReport>,
    /// The steady state q (free unknowns).
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// The rows of the benchmark quantities a steady solution has.
pub fn quantity_rows(v: &TurekHronObservables, p: Option<&PublishedSteady>) -> Vec<QuantityRow> {
    let pv = |f: fn(&PublishedSteady) -> Option<f64>| p.and_then(f);
    let mut rows = Vec::new();
    for (name, unit, val, publ) in [
        ("ux(A)", "m", v.ux, pv(|p| p.ux)),
        ("uy(A)", "m", v.uy, pv(|p| p.uy)),
        ("drag", "N/m", v.drag, pv(|p| p.drag)),
        ("lift", "N/m", v.lift, pv(|p| p.lift)),
    ] {
        if let Some(value) = val {
            let relative_error = publ.filter(|b| *b != 0.0).map(|b| value / b - 1.0);
            rows.push(QuantityRow { quantity: name, unit, value, published: publ, relative_error });
        }
    }
    rows
}

/// The case's steady state and its benchmark quantities.
pub fn steady(case: &Case, progress: &dyn Progress) -> Result<(TurekHronScene, SteadyStudy)> {
    progress.start("steady", 0);
    let (scene, q, st, branch) = steady_from_case_with_branch(case)?;
    progress.finish();
    let groups = scene.params().groups();
    let quantities = quantity_rows(&st.values, st.published.as_ref());
    Ok((scene, SteadyStudy { steady: st, groups, quantities, branch, state: q }))
}

// ---------------------------------------------------------------- in-vacuo flag

/// A mode of the flag alone (clamped on the arc, no fluid, no gravity).
#[derive(Debug, Clone, Serialize)]
pub struct InVacuoMode {
    /// 1-based, by frequency.
    pub index: usize,
    /// omega in 1/(D sqrt(rho_s / E_s)).
    pub omega_structural: f64,
    /// Its frequency [Hz].
    pub frequency_hz: f64,
    /// The Euler-Bernoulli cantilever shape the centreline deflection is closest to, and its overlap.
    pub bending_mode: Option<usize>,
    /// Overlap of the centreline deflection with that shape, in [0, 1].
    pub bending_overlap: Option<f64>,
}

/// The first `n` modes of the flag alone at these materials and mesh level:
/// J x = lambda M x of the Q9 flag at rest (shift-invert at 0), lambda = +- i omega_n.
pub fn invacuo_flag_modes(params: &TurekHronParams, level: u32, opts: &TurekHronMeshOpts, n: usize) -> Result<Vec<InVacuoMode>> {
    let p = TurekHronParams { gravity: 0.0, u_mean: 0.0, ..*params };
    let setup_geom = crate::mesh::turek_hron::TurekHronGeometry::benchmark();
    let mut csm = TurekHronCsm::new(p, setup_geom, level, opts)?;
    csm.set_load_factor(0.0);
    let q = csm.initial_state();
    let es = EigenSettings { nev: (2 * n).max(4), tol: 1e-11, ..Default::default() };
    let ms = factor_and_scan(&csm, &q, &[c64::new(0.0, 0.0)], &es, true)?.ms;
    let t_s = LENGTH_SCALE * (params.rho_s / params.young()).sqrt();
    let mut modes: Vec<(f64, Vec<c64>)> = ms.pairs.iter().filter(|p| p.converged && p.im > 0.0).map(|p| (p.im, p.vector.clone())).collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(modes
        .into_iter()
        .take(n)
        .enumerate()
        .map(|(i, (w, x))| {
            let c = csm.centreline_perturbation(&x);
            let s: Vec<f64> = c.iter().map(|p| p.0).collect();
            let wv: Vec<c64> = c.iter().map(|p| p.1[1]).collect();
            let best = crate::models::turek_hron::cantilever_overlaps(&s, &wv)
                .into_iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(k, o)| (k + 1, o));
            InVacuoMode {
                index: i + 1,
                omega_structural: w,
                frequency_hz: w / (2.0 * PI * t_s),
                bending_mode: best.map(|b| b.0),
                bending_overlap: best.map(|b| b.1),
            }
        })
        .collect())
}

// ---------------------------------------------------------------- eigen

/// What kind of mode a pair is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// At least [`STRUCTURAL_SHARE`] of the perturbation kinetic energy in the flag.
    Flag,
    /// Less than that: a mode of the flow (the wake) that moves the flag little.
    Fluid,
}

/// A labelled eigenpair of the FSI model.
#[derive(Debug, Clone, Serialize)]
pub struct ThPair {
    /// The eigenpair: lambda = sigma + i omega [U/D] and its right eigenvector.
    #[serde(flatten)]
    pub pair: EigenPair,
    /// sigma U/D [1/s].
    pub growth_rate_per_s: f64,
    /// omega U / (2 pi D) [Hz].
    pub frequency_hz: f64,
    /// Share of the perturbation kinetic energy in the flag.
    pub structure_share: f64,
    /// Flag or fluid mode, by the flag's share of the perturbation kinetic energy.
    pub kind: ModeKind,
    /// Euler-Bernoulli cantilever shape nearest the centreline deflection, and its overlap.
    pub bending_mode: Option<usize>,
    /// Overlap with that cantilever shape, in [0, 1].
    pub bending_overlap: Option<f64>,
    /// |dux(A)| / |duy(A)| of the eigenvector (the linear mode moves A along x
    /// only through the base-state deflection: the 2f axial motion is nonlinear).
    pub tip_ratio_ux_uy: Option<f64>,
    /// One line: kind, bending mode and overlap, flag energy share.
    pub label: String,
}

impl std::ops::Deref for ThPair {
    type Target = EigenPair;
    fn deref(&self) -> &EigenPair {
        &self.pair
    }
}

fn kind_name(p: &ThPair) -> &'static str {
    match p.kind {
        ModeKind::Flag => "flag",
        ModeKind::Fluid => "fluid",
    }
}

/// Label a pair of `m` at the steady state `q`.
pub fn label_pair(m: &TurekHronFsi, q: &[f64], p: &EigenPair) -> ThPair {
    let share = m.structure_share(q, &p.vector);
    let kind = if share >= STRUCTURAL_SHARE { ModeKind::Flag } else { ModeKind::Fluid };
    let bm = m.bending_mode(&p.vector);
    let a = m.point_a_perturbation(&p.vector);
    let ratio = (a[1].norm() > 0.0).then(|| a[0].norm() / a[1].norm());
    let ts = m.groups.time_scale;
    let label = match (kind, bm) {
        (ModeKind::Flag, Some((k, o))) => format!("flag, bending mode {k} (overlap {o:.2}, flag energy share {share:.2})"),
        (ModeKind::Flag, None) => format!("flag (flag energy share {share:.2})"),
        (ModeKind::Fluid, _) => format!("fluid (flag energy share {share:.1e})"),
    };
    ThPair {
        pair: p.clone(),
        growth_rate_per_s: p.re / ts,
        frequency_hz: hertz(p.im, ts),
        structure_share: share,
        kind,
        bending_mode: bm.map(|b| b.0),
        bending_overlap: bm.map(|b| b.1),
        tip_ratio_ux_uy: ratio,
        label,
    }
}

/// What one shift found (pipeline's [`crate::studies::pipeline::ShiftSummary`]) and its frequency [Hz].
#[derive(Debug, Clone, Serialize)]
pub struct ShiftSummary {
    /// What the shift found (the pipeline's summary, flattened).
    #[serde(flatten)]
    pub found: crate::studies::pipeline::ShiftSummary,
    /// The shift's imaginary part as a frequency [Hz].
    pub shift_hz: f64,
}

/// The multi-shift scan about a steady state.
#[derive(Debug, Clone, Serialize)]
pub struct Scan {
    /// The shifts [Re, Im] in U/D.
    pub shifts: Vec<[f64; 2]>,
    /// What each shift found.
    pub per_shift: Vec<ShiftSummary>,
    /// Every merged pair, labelled.
    pub eigenvalues: Vec<ThPair>,
    /// Converged pair (omega >= 0) of largest real part.
    pub leading: Option<ThPair>,
    /// Converged flag pair (omega > 0) of largest real part: the flutter candidate.
    pub flutter: Option<ThPair>,
    /// Wall time of the assembly of J and M.
    pub assembly_seconds: f64,
    /// Wall time of the shift-invert solves.
    pub eigen_seconds: f64,
}

/// Eigenpairs of the FSI model about q at `shifts` (U/D), labelled.
pub fn scan(m: &TurekHronFsi, q: &[f64], shifts: &[c64], es: &EigenSettings) -> Result<Scan> {
    let ts = m.groups.time_scale;
    let sc = labelled_scan(m, q, shifts, es, |p| label_pair(m, q, p))?;
    let (eigenvalues, assembly_seconds, eigen_seconds) = (sc.pairs, sc.assembly_seconds, sc.eigen_seconds);
    let per_shift = sc.per_shift.into_iter().map(|s| ShiftSummary { shift_hz: hertz(s.shift[1], ts), found: s }).collect();
    let leading = eigenvalues.iter().filter(|p| p.converged && p.im >= 0.0).max_by(|a, b| a.re.total_cmp(&b.re)).cloned();
    let flutter =
        eigenvalues.iter().filter(|p| p.converged && p.kind == ModeKind::Flag && p.im > 0.0).max_by(|a, b| a.re.total_cmp(&b.re)).cloned();
    Ok(Scan {
        shifts: shifts.iter().map(|s| [s.re, s.im]).collect(),
        per_shift,
        eigenvalues,
        leading,
        flutter,
        assembly_seconds,
        eigen_seconds,
    })
}

/// Shifts (U/D) of the case at the model's U: `eigen.shifts`, i omega_n of the
/// first `turek_hron.structural_shifts` in-vacuo flag modes and, for FSI2 and
/// FSI3, i omega of the published uy(A) frequency.
pub fn shifts(case: &Case, m: &TurekHronFsi, invacuo: &[InVacuoMode]) -> Vec<c64> {
    let ts = m.groups.time_scale;
    let mut s: Vec<c64> = case.eigen.shifts.iter().map(|v| c64::new(v[0], v[1])).collect();
    let n = case.turek_hron.as_ref().map(|t| t.structural_shifts).unwrap_or(3);
    for mode in invacuo.iter().take(n) {
        s.push(c64::new(0.0, omega_of_hertz(mode.frequency_hz, ts)));
    }
    if let Some(p) = case.turek_hron.as_ref().and_then(|t| published_periodic(t.benchmark)) {
        s.push(c64::new(0.0, omega_of_hertz(p.uy_frequency, ts)));
    }
    s.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
    s
}

/// The opening of every eigen analysis of the scene: the in-vacuo flag modes
/// of `m`'s materials and mesh (at least three, `turek_hron.structural_shifts`),
/// the case's shifts with theirs ([`shifts`]) and the labelled [`scan`] about
/// the steady state `q`.
pub fn flag_modes_and_scan(case: &Case, m: &TurekHronFsi, q: &[f64]) -> Result<(Vec<InVacuoMode>, Vec<c64>, Scan)> {
    let n = case.turek_hron.as_ref().map(|t| t.structural_shifts).unwrap_or(3).max(3);
    let in_vacuo = invacuo_flag_modes(&m.params, m.mesh.level, &m.mesh.opts, n)?;
    let sh = shifts(case, m, &in_vacuo);
    let sc = scan(m, q, &sh, &EigenSettings::of(case))?;
    Ok((in_vacuo, sh, sc))
}

/// The least stable oscillating pair of the rigid obstacle's flow (CFD model
/// at the same U, mesh and shifts): above its Hopf point the wake's shedding mode.
#[derive(Debug, Clone, Serialize)]
pub struct RigidPair {
    /// Growth rate sigma [U/D].
    pub sigma: f64,
    /// Angular frequency omega [U/D].
    pub omega: f64,
    /// sigma U/D [1/s].
    pub growth_rate_per_s: f64,
    /// omega U / (2 pi D) [Hz].
    pub frequency_hz: f64,
    /// Relative residual of the pair.
    pub residual_rel: f64,
    /// Steady drag on the rigid cylinder and flag [N/m].
    pub drag: f64,
    /// Steady lift on them [N/m].
    pub lift: f64,
    /// Wall time of the CFD solve and its eigen solve.
    pub seconds: f64,
}

/// The least stable oscillating pair of the rigid obstacle's flow at the parameters of `p`.
pub fn rigid_obstacle(
    p: &TurekHronParams,
    level: u32,
    opts: &TurekHronMeshOpts,
    shifts: &[c64],
    es: &EigenSettings,
    ns: &NewtonSettings,
) -> Result<Option<RigidPair>> {
    let t0 = Instant::now();
    let mut cfd = TurekHronCfd::new(*p, TurekHronMesh::build(&crate::mesh::turek_hron::TurekHronGeometry::benchmark(), level, opts)?)?;
    let (q, _) = solve_cfd(&mut cfd, ns)?;
    let f = cfd.steady_forces(&q);
    let ms = factor_and_scan(&cfd, &q, shifts, es, true)?.ms;
    let ts = cfd.groups.time_scale;
    Ok(ms.pairs.iter().filter(|x| x.converged && x.im > 1e-9).max_by(|a, b| a.re.total_cmp(&b.re)).map(|x| RigidPair {
        sigma: x.re,
        omega: x.im,
        growth_rate_per_s: x.re / ts,
        frequency_hz: hertz(x.im, ts),
        residual_rel: x.residual_rel,
        drag: f[0],
        lift: f[1],
        seconds: t0.elapsed().as_secs_f64(),
    }))
}

/// The linear frequency against the benchmark's oscillation frequencies.
#[derive(Debug, Clone, Serialize)]
pub struct FrequencyComparison {
    /// The dominant pair's frequency [Hz].
    pub linear_frequency_hz: f64,
    /// The published frequency of uy(A) [Hz].
    pub published_uy_frequency_hz: f64,
    /// f_linear / f_uy - 1.
    pub relative_difference_uy: f64,
    /// The published frequency of ux(A) [Hz], if any.
    pub published_ux_frequency_hz: Option<f64>,
    /// 2 f_linear / f_ux - 1 (ux oscillates at twice the flag frequency in the limit cycle).
    pub relative_difference_ux_twice_linear: Option<f64>,
    /// f_ux / f_uy of the benchmark (2:1 by symmetry of the flapping).
    pub published_ratio_ux_uy: Option<f64>,
}

/// What a linear analysis about the steady state says of the limit cycle.
#[derive(Debug, Clone, Serialize)]
pub struct LinearScope {
    /// What the linear analysis predicts.
    pub predicts: Vec<&'static str>,
    /// What it does not predict.
    pub does_not_predict: Vec<&'static str>,
}

/// The scope statement of every eigen and track summary.
pub fn linear_scope() -> LinearScope {
    LinearScope {
        predicts: vec![
            "whether the steady state is unstable, and by which mode (flag or wake, its bending shape)",
            "the growth rate sigma U/D [1/s] of small perturbations and their frequency omega U/(2 pi D) [Hz]",
            "the onset (the inflow speed / Re where sigma crosses 0) and the frequency there",
        ],
        does_not_predict: vec![
            "the limit-cycle amplitude (set by nonlinear saturation)",
            "the 2:1 ratio of the ux(A) to the uy(A) frequency (the axial tip motion is quadratic in the deflection; the linear mode moves A along x only through the base-state slope, at the flag frequency)",
            "the mean shift of drag, ux(A) and uy(A) over a cycle (second order in the amplitude)",
            "the limit-cycle frequency itself, which departs from the linear one as the amplitude grows",
        ],
    }
}

/// Where a pair of the coupled problem comes from: the pair followed while
/// the coupling scale s = Q_eff / Q (the factor on the fluid traction in the
/// flag's momentum rows) goes from 1 to 0. At s = 0 the flag feels no fluid
/// and stays straight while the fluid sees it rigid: the spectrum is that of
/// the rigid obstacle's flow plus the undamped in-vacuo flag modes, so the end
/// point names the origin. The pair is followed by
/// [`crate::solvers::homotopy::follow_pair`] (steps from 0.05, at most 0.1; a
/// step whose eigenvector overlap, all unknowns, falls below
/// [`ORIGIN_MIN_OVERLAP`] is halved).
#[derive(Debug, Clone, Serialize)]
pub struct ModeOrigin {
    /// (s, sigma, omega) along the path, sigma and omega in U/D.
    pub path: Vec<[f64; 3]>,
    /// The pair at the end of the path (s = 0 when complete) and its frequency [Hz].
    pub decoupled: [f64; 2],
    /// The frequency of that pair [Hz].
    pub decoupled_frequency_hz: f64,
    /// The s at which the path ended (0 when complete).
    pub s_end: f64,
    /// Flag share of the kinetic energy of the pair at the end (an in-vacuo
    /// flag mode drags the fluid along kinematically, so this is not 1 for it).
    pub decoupled_structure_share: f64,
    /// "flag" (at s = 0 neutral at an in-vacuo frequency, [`ORIGIN_NEUTRAL_TOL`],
    /// [`ORIGIN_FREQUENCY_TOL`]) or "flow" (a mode of the rigid obstacle's flow).
    pub origin: &'static str,
    /// For a flag origin: the in-vacuo mode (1-based) nearest in frequency and its frequency [Hz].
    pub invacuo_mode: Option<usize>,
    /// That in-vacuo mode's frequency [Hz].
    pub invacuo_frequency_hz: Option<f64>,
    /// One line on where the pair comes from.
    pub description: String,
    /// Smallest eigenvector overlap between successive accepted points.
    pub min_overlap: f64,
    /// Accepted steps in s.
    pub steps: usize,
    /// Step halvings.
    pub halvings: usize,
    /// Why the path stopped early, if it did.
    pub warnings: Vec<String>,
    /// Wall time of the homotopy.
    pub seconds: f64,
}

/// Accepted steps of the coupling homotopy keep at least this eigenvector overlap.
pub const ORIGIN_MIN_OVERLAP: f64 = 0.8;
/// At s = 0 a flag mode is neutral (|sigma| below this times 1 + |omega|) ...
pub const ORIGIN_NEUTRAL_TOL: f64 = 1e-6;
/// ... at an in-vacuo frequency (relative difference below this).
pub const ORIGIN_FREQUENCY_TOL: f64 = 1e-4;

/// Follow the pair `p` of `m` at its steady state `q` from s = 1 to s = 0
/// (see [`ModeOrigin`]); `m` is left at s = 1.
pub fn mode_origin(
    m: &mut TurekHronFsi,
    q: &[f64],
    p: &EigenPair,
    invacuo: &[InVacuoMode],
    es: &EigenSettings,
    ns: &NewtonSettings,
) -> Result<ModeOrigin> {
    let t0 = Instant::now();
    let ts = m.groups.time_scale;
    let q_full = m.groups.q;
    let es = EigenSettings { nev: es.nev.clamp(3, 6), ..*es };
    let hs = HomotopySettings::standard("coupling homotopy", ORIGIN_MIN_OVERLAP);
    let set = move |m: &mut TurekHronFsi, s: f64| m.set_coupling_scale(s * q_full);
    let PairPath { path, s_end: s, lambda: lam, vector: x, state: qs, min_overlap: min_ov, steps, halvings, warnings } =
        follow_pair(m, &set, q, p, &hs, &es, ns)?;
    let share = m.structure_share(&qs, &x);
    let f0 = hertz(lam.im, ts);
    // at s = 0 the flag's eigenvalues are exactly +- i omega_n of the flag alone
    let near = invacuo.iter().min_by(|a, c| (a.frequency_hz - f0.abs()).abs().total_cmp(&(c.frequency_hz - f0.abs()).abs()));
    let is_flag = s == 0.0
        && lam.re.abs() < ORIGIN_NEUTRAL_TOL * (1.0 + lam.im.abs())
        && near.is_some_and(|v| (v.frequency_hz - f0.abs()).abs() < ORIGIN_FREQUENCY_TOL * v.frequency_hz);
    let (origin, k, fk) = if is_flag { ("flag", near.map(|v| v.index), near.map(|v| v.frequency_hz)) } else { ("flow", None, None) };
    let at = if s > 0.0 { format!("at s = {s:.3e} (path incomplete)") } else { "at zero coupling".to_string() };
    let description = match origin {
        "flag" => format!(
            "in-vacuo flag mode {} ({:.4} Hz) {at}: the fluid moves it to {:.4} Hz, growth {:+.4} 1/s",
            k.unwrap_or(0),
            fk.unwrap_or(f64::NAN),
            hertz(p.im, ts),
            p.re / ts
        ),
        _ => format!(
            "a mode of the rigid obstacle's flow {at} ({:.4} Hz, growth {:+.4} 1/s): the flexible flag moves it to {:.4} Hz, growth {:+.4} 1/s",
            f0,
            lam.re / ts,
            hertz(p.im, ts),
            p.re / ts
        ),
    };
    Ok(ModeOrigin {
        path,
        decoupled: [lam.re, lam.im],
        decoupled_frequency_hz: f0,
        s_end: s,
        decoupled_structure_share: share,
        origin,
        invacuo_mode: k,
        invacuo_frequency_hz: fk,
        description,
        min_overlap: min_ov,
        steps,
        halvings,
        warnings,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The base state of an eigen or track study.
#[derive(Debug, Clone, Serialize)]
pub struct BaseState {
    /// Mean inflow speed U [m/s].
    pub u_mean: f64,
    /// Re = U D / nu_f.
    pub re_number: f64,
    /// The nondimensional groups and scales at U.
    pub groups: TurekHronGroups,
    /// Point A's displacement [m] and the drag and lift [N/m] of the base state.
    pub values: TurekHronObservables,
    /// What the steady solve did.
    pub solve: SteadyOutcome,
}

/// `velum eigen` of a Turek-Hron FSI case.
#[derive(Debug, Clone, Serialize)]
pub struct EigenStudy {
    /// The benchmark test of the case (FSI2, FSI3, ...).
    pub benchmark: TurekHronTest,
    /// Mesh level.
    pub level: u32,
    /// Free unknowns of the FSI model.
    pub unknowns: usize,
    /// The steady state the eigenvalues are about.
    pub base_state: BaseState,
    /// The in-vacuo flag modes (their frequencies are among the shifts).
    pub in_vacuo: Vec<InVacuoMode>,
    /// The multi-shift scan (flattened).
    #[serde(flatten)]
    pub scan: Scan,
    /// Converged pairs with sigma > 0 (omega >= 0).
    pub unstable: Vec<ThPair>,
    /// The oscillating pair the limit cycle grows from: the unstable pair
    /// (omega > 0) of largest sigma, else the least stable oscillating pair.
    pub dominant: Option<ThPair>,
    /// Where the dominant pair comes from (coupling homotopy s = 1 -> 0).
    pub dominant_origin: Option<ModeOrigin>,
    /// The rigid obstacle's least stable oscillating pair at the same U.
    pub rigid_obstacle: Option<RigidPair>,
    /// The benchmark's published periodic values, if any.
    pub published: Option<PublishedPeriodic>,
    /// The dominant pair's frequency against the published ones.
    pub comparison: Option<FrequencyComparison>,
    /// What a linear analysis says of the limit cycle.
    pub linear_scope: LinearScope,
    /// Wall time of the study.
    pub total_seconds: f64,
    /// The base state q.
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// The oscillating pair (omega > 0) of largest sigma of a scan.
pub fn dominant_pair(sc: &Scan) -> Option<ThPair> {
    sc.eigenvalues.iter().filter(|p| p.converged && p.im > 1e-9).max_by(|a, b| a.re.total_cmp(&b.re)).cloned()
}

/// Compare the dominant pair with the benchmark's frequencies.
pub fn compare_frequency(f: &ThPair, p: &PublishedPeriodic) -> FrequencyComparison {
    let fl = f.frequency_hz;
    FrequencyComparison {
        linear_frequency_hz: fl,
        published_uy_frequency_hz: p.uy_frequency,
        relative_difference_uy: fl / p.uy_frequency - 1.0,
        published_ux_frequency_hz: p.ux_frequency,
        relative_difference_ux_twice_linear: p.ux_frequency.map(|fx| 2.0 * fl / fx - 1.0),
        published_ratio_ux_uy: p.ux_frequency.map(|fx| fx / p.uy_frequency),
    }
}

fn base_state(m: &TurekHronFsi, q: &[f64], solve: SteadyOutcome) -> BaseState {
    let (a, f) = (m.displacement_a(q), m.steady_forces(q));
    BaseState {
        u_mean: m.params.u_mean,
        re_number: m.groups.re,
        groups: m.groups,
        values: TurekHronObservables { ux: Some(a[0]), uy: Some(a[1]), drag: Some(f[0]), lift: Some(f[1]) },
        solve,
    }
}

/// Base state, in-vacuo flag modes, the labelled multi-shift scan and the rigid wake mode.
pub fn eigen(case: &Case, progress: &dyn Progress) -> Result<(TurekHronFsi, EigenStudy)> {
    let t0 = Instant::now();
    let setup = TurekHronSetup::from_case(case)?;
    let mut m = TurekHronFsi::from_case(case)?;
    let ns = NewtonSettings::of(case);
    progress.start("base state", 0);
    let (q, solve) = solve_fsi_reporting(&mut m, &ns, progress)?;
    progress.finish();
    progress.message("eigenvalues");
    let (in_vacuo, sh, sc) = flag_modes_and_scan(case, &m, &q)?;
    let es = EigenSettings::of(case);
    progress.message("rigid wake");
    let wake = rigid_obstacle(&m.params, setup.level, &setup.mesh_opts, &sh, &es, &ns)?;
    let unstable: Vec<ThPair> = sc.eigenvalues.iter().filter(|p| p.converged && p.re > 0.0 && p.im >= 0.0).cloned().collect();
    let dominant = dominant_pair(&sc);
    let published = published_periodic(setup.benchmark);
    let comparison = dominant.as_ref().zip(published.as_ref()).map(|(f, p)| compare_frequency(f, p));
    let dominant_origin = match &dominant {
        Some(d) => {
            progress.message("mode origin (coupling homotopy)");
            Some(mode_origin(&mut m, &q, &d.pair, &in_vacuo, &es, &ns)?)
        }
        None => None,
    };
    let study = EigenStudy {
        benchmark: setup.benchmark,
        level: setup.level,
        unknowns: m.n_dofs(),
        base_state: base_state(&m, &q, solve),
        in_vacuo,
        scan: sc,
        unstable,
        dominant,
        dominant_origin,
        rigid_obstacle: wake,
        published,
        comparison,
        linear_scope: linear_scope(),
        total_seconds: t0.elapsed().as_secs_f64(),
        state: q,
    };
    Ok((m, study))
}

/// The eigenvector of `p` rotated so that duy(A) is real and positive.
pub fn phase_aligned(m: &TurekHronFsi, x: &[c64]) -> Vec<c64> {
    let a = m.point_a_perturbation(x)[1];
    let ph = if a.norm() > 0.0 { a.conj() / a.norm() } else { c64::new(1.0, 0.0) };
    x.iter().map(|z| z * ph).collect()
}

// ---------------------------------------------------------------- track

/// The located onset of flutter.
#[derive(Debug, Clone, Serialize)]
pub struct ThOnset {
    /// Critical mean inflow speed U_c [m/s].
    pub u_c: f64,
    /// Critical Re_c = U_c D / nu_f.
    pub re_c: f64,
    /// omega at the onset, U/D (at U = u_c) and Hz.
    pub omega_c: f64,
    /// f_c = omega_c U_c / (2 pi D) [Hz].
    pub frequency_hz: f64,
    /// Label of the branch that crossed.
    pub branch: String,
    /// The sweep's bracket in U [m/s].
    pub bracket: [f64; 2],
    /// Whether the onset Newton converged.
    pub converged: bool,
    /// Newton iterates on sigma(U) = 0 (one eigen solve each).
    pub newton_iterations: usize,
    /// How p_c was found.
    pub method: &'static str,
}

/// The Hopf normal form of a Turek-Hron onset mapped to the transverse
/// displacement of point A: with v_A the uy(A) component of the right
/// eigenvector `nf.v` (in D, ||v||_W = 1) the amplitude of uy(A) is
/// A = 2 |v_A| |z| D, so dA/dt = A (Re alpha (U - U_c) + Re c1_A A^2) with
/// c1_A = c1 / (4 |v_A|^2 D^2) (A in m, time in the model's units D/U), and
/// the cycle has A^2 = -Re alpha (U - U_c) / Re c1_A.
#[derive(Debug, Clone, Serialize)]
pub struct PointANormalForm {
    /// uy(A) of v (units of D), for the eigenvalue +i omega.
    pub v_a: [f64; 2],
    /// c1 for the amplitude of uy(A) in m.
    pub c1_a: [f64; 2],
    /// A^2 / (U - U_c) of the cycle [m^2 per m/s] (positive: past the onset).
    pub amplitude_sq_per_u: Option<f64>,
}

impl PointANormalForm {
    /// From the normal form and uy(A) of its normalised eigenvector `nf.v`.
    pub fn of(nf: &NormalForm, v_a: c64) -> Option<Self> {
        let s = 4.0 * v_a.norm_sqr() * LENGTH_SCALE * LENGTH_SCALE;
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        let c1_a = [nf.c1[0] / s, nf.c1[1] / s];
        // decisive (z_sq_per_p given) and alpha known
        let amplitude_sq_per_u = nf.z_sq_per_p.and(nf.alpha).map(|a| -a[0] / c1_a[0]);
        Some(PointANormalForm { v_a: [v_a.re, v_a.im], c1_a, amplitude_sq_per_u })
    }
}

/// The Hopf normal form at an onset (for +i omega; c1 for ||v||_W = 1 with
/// the structure weights) and its map to uy(A); `lu` the factorisation variant.
fn point_a_normal_form(m: &TurekHronFsi, case: &Case, at: &Onset, lu: LuKind) -> Result<(NormalForm, Option<PointANormalForm>)> {
    let PositiveOnset { omega, right: v, left, alpha } = at.positive();
    let left = left.filter(|w| w.len() == v.len()).ok_or_else(|| VelumError::solver("normal form", "no left eigenvector at the onset"))?;
    let sw = m.structure_weights();
    let pt = HopfPoint { q: at.q, omega, right: &v, left: &left, alpha, weights: &sw };
    let nf = hopf_normal_form(m, &pt, &NormalFormSettings { lu, ..OfCase::of(case) })?;
    let a = PointANormalForm::of(&nf, m.point_a_perturbation(&nf.v)[1]);
    Ok((nf, a))
}

/// `velum track` of a Turek-Hron FSI case.
#[derive(Debug, Clone, Serialize)]
pub struct TrackStudy {
    /// The benchmark test of the case.
    pub benchmark: TurekHronTest,
    /// Mesh level (with `track.accuracy`: the finest).
    pub level: u32,
    /// Free unknowns on that level.
    pub unknowns: usize,
    /// The materials held fixed (U is the case's; the sweep moves it).
    pub materials: TurekHronParams,
    /// What the sweep moves.
    pub parameter: &'static str,
    /// The sweep's mean inflow speeds [m/s].
    pub u_values: Vec<f64>,
    /// The same as Re = U D / nu_f.
    pub re_values: Vec<f64>,
    /// The labelled scan at the sweep's start the branches start from.
    pub initial_scan: Vec<ThPair>,
    /// The branches followed and the sweep's sign change.
    pub track: TrackResult,
    /// The located onset, if sigma changed sign.
    pub onset: Option<ThOnset>,
    /// The direct Newton refinement (its iterates show the convergence rate).
    pub onset_newton: Option<OnsetNewton>,
    /// The Hopf normal form at the onset (`solvers::normal_form`: c1 for ||v||_W = 1 with the
    /// structure weights, w^H M v = 1; time in the model's units, alpha = dlambda/dU).
    pub normal_form: Option<NormalForm>,
    /// The normal form mapped to the transverse displacement of point A ([`PointANormalForm`]).
    pub point_a: Option<PointANormalForm>,
    /// What went wrong or is uncertain.
    pub warnings: Vec<String>,
    /// What a linear analysis says of the limit cycle.
    pub linear_scope: LinearScope,
    /// Wall time.
    pub total_seconds: f64,
    /// With `track.accuracy`: the onset over the mesh levels (the fields above are the
    /// coarse level's sweep and onset; `level` and `unknowns` are the finest level's).
    pub accuracy: Option<ThAccurateOnset>,
}

/// The onset on one mesh level of [`ThAccurateOnset`].
#[derive(Debug, Clone, Serialize)]
pub struct ThLevelOnset {
    /// Mesh level.
    pub level: u32,
    /// Free unknowns on it.
    pub unknowns: usize,
    /// U_c [m/s] on this level.
    pub u_c: f64,
    /// Re_c on this level.
    pub re_c: f64,
    /// omega at the onset [U/D] and f [Hz].
    pub omega_c: f64,
    /// f_c [Hz] on this level.
    pub frequency_hz: f64,
    /// Whether its onset Newton converged.
    pub converged: bool,
    /// Newton iterates on sigma(U) = 0 (each one eigen solve).
    pub newton_iterations: usize,
    /// Wall time of the level (the coarse level: sweep and Newton).
    pub seconds: f64,
}

/// The accuracy-targeted onset (`track.accuracy`): the sweep and Newton on
/// `track.coarse_level`; on every finer level the steady state at the coarser
/// U_c, the oscillating pair nearest the coarser eigenvalue and Newton on
/// sigma(U) = 0; after three levels the Richardson estimate of the finest U_c
/// (nested corner sequence, h halving), until it is below `target` or
/// `track.max_level` is reached.
#[derive(Debug, Clone, Serialize)]
pub struct ThAccurateOnset {
    /// The finest level's onset.
    pub u_c: f64,
    /// Re_c of the finest level.
    pub re_c: f64,
    /// f_c of the finest level [Hz].
    pub frequency_hz: f64,
    /// |U_c - U_inf| / U_inf with U_inf the Richardson limit of the three finest levels.
    pub error_estimate: Option<f64>,
    /// The order observed over the three finest levels.
    pub observed_order: Option<f64>,
    /// The order of the estimate: the observed one, or `MAX_ORDER` (4) when it is above.
    pub order_used: Option<f64>,
    /// U_inf [m/s], the Richardson limit of U_c.
    pub u_c_extrapolated: Option<f64>,
    /// The same as Re.
    pub re_c_extrapolated: Option<f64>,
    /// The Richardson limit of f_c and |f_c - f_inf| / f_inf (same order as U_c).
    pub frequency_extrapolated_hz: Option<f64>,
    /// |f_c - f_inf| / f_inf.
    pub frequency_error_estimate: Option<f64>,
    /// The target relative error.
    pub target: f64,
    /// Whether the estimate is below the target.
    pub reached: bool,
    /// Why the estimate is unreliable or the target was not reached.
    pub flags: Vec<String>,
    /// The onset on every level.
    pub levels: Vec<ThLevelOnset>,
    /// Wall time over all levels.
    pub total_seconds: f64,
}

/// [`track`] with `track.accuracy = tol`: see [`ThAccurateOnset`].
fn accurate_track(case: &Case, tol: f64, progress: &dyn Progress) -> Result<(TurekHronFsi, TrackStudy)> {
    use crate::studies::pipeline::{accuracy_target, case_at_level, level_prefix, refine_levels, richardson_with, Refinement};
    let t0 = Instant::now();
    let tr = case.track.clone().ok_or_else(|| VelumError::case("track", "section [track] is required for velum track"))?;
    let tol = accuracy_target(tol)?;
    let (l0, lmax) = (tr.coarse_level.unwrap_or(1), tr.max_level.unwrap_or(4));
    if l0 == 0 {
        return Err(VelumError::case("track.coarse_level", "must be at least 1 for kind turek_hron"));
    }
    let at_level = |level: u32| case_at_level(case, level);
    let tl = Instant::now();
    let (mut m, mut study) = track(&at_level(l0)?, &Prefixed::new(progress, level_prefix(l0, l0, lmax)))?;
    let Some(on) = study.onset.clone() else {
        // no sign change on the coarse level: the sweep is the result (exit 3)
        return Ok((m, study));
    };
    let mut flags = Vec::new();
    if !on.converged {
        flags.push(format!("level {l0}: the onset Newton did not converge ({})", on.method));
    }
    let mut levels = vec![ThLevelOnset {
        level: l0,
        unknowns: m.n_dofs(),
        u_c: on.u_c,
        re_c: on.re_c,
        omega_c: on.omega_c,
        frequency_hz: on.frequency_hz,
        converged: on.converged,
        newton_iterations: on.newton_iterations,
        seconds: tl.elapsed().as_secs_f64(),
    }];
    let ns = NewtonSettings::of(case);
    let mut es = EigenSettings::of(case);
    es.nev = es.nev.clamp(3, 6);
    let refined = refine_levels(progress, [l0, lmax], tol, "U_c", on.u_c, flags, |level, lp, flags| {
        let tl = Instant::now();
        let prev = levels.last().cloned().ok_or_else(|| VelumError::solver("onset", "no level"))?;
        lp.message(&format!("steady state at U = {:.8} m/s", prev.u_c));
        let c = at_level(level)?;
        let mut mf = TurekHronFsi::from_case(&c)?;
        mf.set_u_mean(prev.u_c);
        let (mut q, _) = solve_fsi_reporting(&mut mf, &ns, lp)?;
        // the oscillating pair nearest the coarser level's onset eigenvalue i omega_c
        let lambda = c64::new(0.0, prev.omega_c);
        let select = |pairs: &[EigenPair]| -> Option<usize> {
            pairs
                .iter()
                .enumerate()
                .filter(|(_, p)| p.converged && p.im > 0.0)
                .min_by(|a, b| (c64::new(a.1.re, a.1.im) - lambda).norm().total_cmp(&(c64::new(b.1.re, b.1.im) - lambda).norm()))
                .map(|(i, _)| i)
        };
        let os = OnsetSettings {
            eigen: es,
            newton: ns,
            cont: flow_continuation(0.05 * prev.u_c),
            p_tol: tr.re_tol.min(1e-8),
            max_iter: 12,
            min_overlap: 0.5,
        };
        let w = vec![1.0; mf.n_dofs()];
        let start = OnsetStart { lambda, vector: None, select: Some(&select), bracket: None };
        let r = onset_newton(&mut mf, &mut q, start, &w, &os, |msg| lp.message(msg))?;
        if !r.converged {
            flags.push(format!("level {level}: Newton on sigma = 0 not converged ({})", r.warnings.join("; ")));
        }
        let ts = LENGTH_SCALE / r.p_c;
        levels.push(ThLevelOnset {
            level,
            unknowns: mf.n_dofs(),
            u_c: r.p_c,
            re_c: r.p_c * LENGTH_SCALE / mf.params.nu_f,
            omega_c: r.omega_c,
            frequency_hz: hertz(r.omega_c, ts),
            converged: r.converged,
            newton_iterations: r.history.len(),
            seconds: tl.elapsed().as_secs_f64(),
        });
        m = mf;
        Ok(r.p_c)
    })?;
    let Refinement { estimate, observed, reached, flags, .. } = refined;
    let fin = levels.last().cloned().ok_or_else(|| VelumError::solver("onset", "no level"))?;
    // f_c extrapolated with U_c's order (the last difference when U_c's differences changed sign)
    let fs: Vec<f64> = levels.iter().map(|l| l.frequency_hz).collect();
    let f_ex = estimate.map(|e| {
        let n = fs.len();
        if e.order.is_finite() {
            let fl = richardson_with(e.order, fs[n - 2], fs[n - 1]);
            (fl, (fs[n - 1] - fl).abs() / fl.abs())
        } else {
            (fs[n - 1], (fs[n - 1] - fs[n - 2]).abs() / fs[n - 1].abs())
        }
    });
    let nu = m.params.nu_f;
    study.level = fin.level;
    study.unknowns = fin.unknowns;
    study.total_seconds = t0.elapsed().as_secs_f64();
    study.accuracy = Some(ThAccurateOnset {
        u_c: fin.u_c,
        re_c: fin.re_c,
        frequency_hz: fin.frequency_hz,
        error_estimate: estimate.map(|e| e.error),
        observed_order: observed,
        order_used: estimate.map(|e| e.order).filter(|p| p.is_finite()),
        u_c_extrapolated: estimate.map(|e| e.limit),
        re_c_extrapolated: estimate.map(|e| e.limit * LENGTH_SCALE / nu),
        frequency_extrapolated_hz: f_ex.map(|x| x.0),
        frequency_error_estimate: f_ex.map(|x| x.1),
        target: tol,
        reached,
        flags,
        levels,
        total_seconds: t0.elapsed().as_secs_f64(),
    });
    Ok((m, study))
}

/// U [m/s] of a Reynolds number Re = U D / nu_f.
pub fn u_of_re(re: f64, p: &TurekHronParams) -> f64 {
    re * p.nu_f / LENGTH_SCALE
}

/// Sweep U (materials fixed) and locate the onset of flutter.
pub fn track(case: &Case, progress: &dyn Progress) -> Result<(TurekHronFsi, TrackStudy)> {
    track_with(case, progress, BranchSet::Track)
}

/// [`track`] following the branches of `set`.
pub fn track_with(case: &Case, progress: &dyn Progress, set: BranchSet) -> Result<(TurekHronFsi, TrackStudy)> {
    let t0 = Instant::now();
    let setup = TurekHronSetup::from_case(case)?;
    let tr = case.track.clone().ok_or_else(|| {
        VelumError::case("track", "section [track] (re_start, re_end, steps: Re = U D / nu_f) is required for velum track")
    })?;
    // the accuracy-targeted onset: the sweep on track.coarse_level, Newton on the finer levels
    if let Some(tol) = tr.accuracy {
        return accurate_track(case, tol, progress);
    }
    let mut m = TurekHronFsi::from_case(case)?;
    let materials = m.params;
    let ns = NewtonSettings::of(case);
    let (u0, u1) = (u_of_re(tr.re_start, &materials), u_of_re(tr.re_end, &materials));
    m.set_u_mean(u0);
    progress.message(&format!("base state at U = {u0} m/s"));
    let (mut q, _) = solve_fsi_reporting(&mut m, &ns, progress)?;
    let (_, _, sc) = flag_modes_and_scan(case, &m, &q)?;
    let es = EigenSettings::of(case);
    // branches: every unstable oscillating pair, then the least stable flag pair
    // of each bending mode (`track.modes` filters the flag pairs), by decreasing sigma
    let mut cands: Vec<&ThPair> = sc.eigenvalues.iter().filter(|p| p.converged && p.im > 1e-9).collect();
    cands.sort_by(|a, b| b.re.total_cmp(&a.re));
    // (by decreasing sigma, so the unstable pairs come first)
    let mut init: Vec<(EigenPair, String)> = Vec::new();
    let mut seen = Vec::new();
    for p in &cands {
        let k = p.bending_mode.unwrap_or(0);
        let label = if p.re > 0.0 {
            format!("unstable at the start ({:.3} Hz, {})", p.frequency_hz, kind_name(p))
        } else if p.kind == ModeKind::Flag && !seen.contains(&k) && (tr.modes.is_empty() || tr.modes.contains(&k)) {
            seen.push(k);
            format!("flag, bending mode {k} ({:.3} Hz at the start)", p.frequency_hz)
        } else {
            continue;
        };
        init.push((EigenPair { converged: true, ..p.pair.clone() }, label));
    }
    if set == BranchSet::Boundary {
        init = boundary_branches(&sc.eigenvalues, &tr.modes);
    }
    if init.is_empty() {
        return Err(VelumError::solver("track", format!("no unstable or flag eigenvalue found at Re = {}; add shifts", tr.re_start)));
    }
    let n = tr.steps.max(1);
    let us = crate::studies::pipeline::sweep_points(u0, u1, n);
    let mut es_t = es;
    es_t.nev = es_t.nev.clamp(3, 6);
    let cont = ContinuationSettings {
        initial_step: (u1 - u0).abs() / n as f64,
        min_step: 1e-6 * u1.max(u0),
        max_step: (u1 - u0).abs(),
        grow: 1.5,
        easy_iterations: 4,
    };
    let st = TrackSettings {
        refine: crate::solvers::track::Refine::Illinois,
        eigen: es_t,
        p_tol: tr.re_tol,
        max_refine: 0,
        cont,
        newton: ns,
        min_overlap: 0.5,
    };
    // overlap over all unknowns: on this scene the flag parts of neighbouring
    // eigenvectors are alike (overlap > 0.9), their whole vectors are not
    let w = vec![1.0; m.n_dofs()];
    let res = track_branches(&mut m, &mut q, &us, &init, &w, &st, |msg| progress.message(msg))?;
    let mut warnings = res.warnings.clone();
    // the direct refinement: Newton on sigma(U) = 0 from the sweep's bracket
    let (mut onset, mut newton, mut normal_form, mut point_a) = (None, None, None, None);
    if let Some(o) = &res.onset {
        let b = &res.branches[o.branch];
        let th_onset = |u_c: f64, omega_c: f64, (converged, newton_iterations): (bool, usize), method| ThOnset {
            u_c,
            re_c: u_c * LENGTH_SCALE / materials.nu_f,
            omega_c,
            frequency_hz: hertz(omega_c, LENGTH_SCALE / u_c),
            branch: b.label.clone(),
            bracket: o.bracket,
            converged,
            newton_iterations,
            method,
        };
        // the sweep points on either side of the sign change (points are sorted by U)
        let k = b.points.iter().position(|p| p.p >= o.bracket[1] - 1e-12 * o.bracket[1]).unwrap_or(b.points.len() - 1).max(1);
        let (pa, pb) = (&b.points[k - 1], &b.points[k]);
        let t = pa.re / (pa.re - pb.re);
        let u_guess = pa.p + t * (pb.p - pa.p);
        // the branch's eigenvectors are stored in sweep order: the sweep's parameters that the branch reached
        let near_p = if t < 0.5 { pa.p } else { pb.p };
        let mut sweep = vec![u0];
        sweep.extend(us.iter().copied());
        let order: Vec<f64> = sweep.into_iter().filter(|u| b.points.iter().any(|x| x.p == *u)).collect();
        let x_near = order.iter().position(|u| *u == near_p).and_then(|i| b.vectors.get(i)).cloned();
        progress.message(&format!("onset Newton from U = {u_guess:.6} m/s"));
        m.set_u_mean(u_guess);
        let (mut qc, _) = solve_fsi_reporting(&mut m, &ns, progress)?;
        let ost = OnsetSettings { eigen: es_t, newton: ns, cont: st.cont, p_tol: tr.re_tol, max_iter: 20, min_overlap: 0.5 };
        let start = OnsetStart {
            // inverse iteration from the branch's eigenvector at the sweep point nearer the zero
            lambda: c64::new(0.0, pa.im + t * (pb.im - pa.im)),
            vector: x_near,
            select: None,
            bracket: Some([(pa.p, pa.re), (pb.p, pb.re)]),
        };
        match onset_newton(&mut m, &mut qc, start, &w, &ost, |msg| progress.message(msg)) {
            Ok(on) => {
                let method = "Newton on sigma(U) = 0 with the exact eigenvalue derivative (solvers::onset) from the sweep's bracket";
                onset = Some(th_onset(on.p_c, on.omega_c, (on.converged, on.history.len()), method));
                warnings.extend(on.warnings.iter().cloned());
                if let (true, Some(h)) = (on.converged && on.left.len() == qc.len(), on.history.last()) {
                    progress.message(&format!("normal form at U = {:.8} m/s", h.p));
                    let alpha = Some(c64::new(h.dsigma_dp, h.domega_dp));
                    let at = Onset { q: &qc, omega: h.omega, right: &on.vector, left: Some(&on.left), alpha };
                    match point_a_normal_form(&m, case, &at, ns.lu) {
                        Ok((nf, a)) => (normal_form, point_a) = (Some(nf), a),
                        Err(e) => warnings.push(format!("normal form at the onset failed: {e}")),
                    }
                }
                newton = Some(on);
            }
            Err(e) => {
                warnings.push(format!("onset Newton failed ({e}); the onset is the sweep's interpolated zero"));
                let omega = pa.im + t * (pb.im - pa.im);
                onset = Some(th_onset(u_guess, omega, (false, 0), "linear interpolation of sigma between the sweep points"));
            }
        }
    }
    let mut u_values = vec![u0];
    u_values.extend(us);
    let re_values = u_values.iter().map(|u| u * LENGTH_SCALE / materials.nu_f).collect();
    let study = TrackStudy {
        benchmark: setup.benchmark,
        level: setup.level,
        unknowns: m.n_dofs(),
        materials,
        parameter: "U [m/s] (materials fixed: Re, Q and Lambda^2 move together)",
        u_values,
        re_values,
        initial_scan: sc.eigenvalues,
        track: res,
        onset,
        onset_newton: newton,
        normal_form,
        point_a,
        warnings,
        linear_scope: linear_scope(),
        total_seconds: t0.elapsed().as_secs_f64(),
        accuracy: None,
    };
    Ok((m, study))
}

// ---------------------------------------------------------------- run

/// One sample of a transient [SI units: s, m, N/m].
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct TraceRow {
    /// Time [s].
    pub t: f64,
    /// Displacement of point A along x [m].
    pub ux: f64,
    /// Displacement of point A along y [m].
    pub uy: f64,
    /// Drag on cylinder and flag [N/m].
    pub drag: f64,
    /// Lift on cylinder and flag [N/m].
    pub lift: f64,
}

/// Periodic statistics of one quantity over the last period of the cycle, as
/// the benchmark defines them: mean = (max + min)/2, amplitude = (max - min)/2.
/// The period is the fundamental one, that of uy(A) (the time between the
/// first and third of its last three crossings of its window mean), for every
/// quantity: ux(A) and the drag oscillate at twice the frequency with two
/// unequal lobes per cycle, and one of their own half-periods would hold only
/// one lobe. frequency = (up-crossings of the quantity's own mid value in the
/// period) / period, i.e. 2 f for ux(A) and the drag when they are locked to
/// the cycle.
#[derive(Debug, Clone, Serialize)]
pub struct Periodic {
    /// ux(A), uy(A), drag or lift.
    pub quantity: &'static str,
    /// m or N/m.
    pub unit: &'static str,
    /// (max + min) / 2 over the period.
    pub mean: f64,
    /// (max - min) / 2 over the period.
    pub amplitude: f64,
    /// Up-crossings of the quantity's mid value per unit time in the period [Hz].
    pub frequency_hz: f64,
    /// The last period: its start and end [s] (two fields: the struct is a CSV row).
    pub period_start_s: f64,
    /// Its end [s].
    pub period_end_s: f64,
    /// The published mean, if any.
    pub published_mean: Option<f64>,
    /// The published amplitude, if any.
    pub published_amplitude: Option<f64>,
    /// The published frequency [Hz], if any.
    pub published_frequency_hz: Option<f64>,
    /// amplitude / published - 1 (only once the trace is periodic).
    pub relative_error_amplitude: Option<f64>,
    /// frequency / published - 1 (only once the trace is periodic).
    pub relative_error_frequency: Option<f64>,
}

/// The early growth of the eigenvector start against the eigenvalue.
#[derive(Debug, Clone, Serialize)]
pub struct GrowthCheck {
    /// The eigenvalue started along, [sigma, omega] in U/D, and as the time stepper reproduces it at this dt.
    pub eigenvalue: [f64; 2],
    /// The same as the time stepper reproduces it at this dt [U/D].
    pub eigenvalue_discrete: [f64; 2],
    /// Damped-sinusoid fit of uy(A) (nondimensional time) on `window` [s].
    pub fit: Option<Fit>,
    /// How the fit was obtained.
    pub fit_method: String,
    /// The fitted window [s].
    pub window: [f64; 2],
    /// fitted / discrete - 1 of the growth rate and the frequency.
    pub relative_difference_sigma: Option<f64>,
    /// The same for the frequency.
    pub relative_difference_omega: Option<f64>,
    /// The same in SI: growth rates [1/s], frequencies [Hz].
    pub eigen_growth_per_s: f64,
    /// The eigenvalue's frequency [Hz].
    pub eigen_frequency_hz: f64,
    /// The fitted growth rate [1/s].
    pub fit_growth_per_s: Option<f64>,
    /// The fitted frequency [Hz].
    pub fit_frequency_hz: Option<f64>,
}

/// `velum run` of a Turek-Hron FSI case.
#[derive(Debug, Clone, Serialize)]
pub struct RunStudy {
    /// The benchmark test of the case.
    pub benchmark: TurekHronTest,
    /// How the run started: from rest, or along the eigenvector.
    pub start: TurekHronStart,
    /// Mesh level.
    pub level: u32,
    /// Free unknowns.
    pub unknowns: usize,
    /// The time scheme.
    pub scheme: TimeScheme,
    /// Time step [s].
    pub dt_s: f64,
    /// Steps planned.
    pub steps: usize,
    /// Time reached [s].
    pub t_end_s: f64,
    /// How the steps went and what they cost (steps done, stops, resume, checkpoints, counts, times).
    #[serde(flatten)]
    pub stepping: StepReport,
    /// Base state of the eigenvector start.
    pub base: Option<TurekHronObservables>,
    /// The eigenvector start's early growth against the eigenvalue.
    pub growth: Option<GrowthCheck>,
    /// Whether uy(A) has settled to a periodic oscillation (successive periods
    /// agree in amplitude and period); the published comparison is made only then.
    pub periodicity: Periodicity,
    /// Statistics of the last period (window: the last `periodic_window_s` seconds).
    pub periodic: Vec<Periodic>,
    /// Length of the window the last period is sought in [s].
    pub periodic_window_s: f64,
    /// The published periodic values, if any.
    pub published: Option<PublishedPeriodic>,
    /// Where the drag and lift are evaluated in a step.
    pub forces_note: &'static str,
    /// Wall time of the base state and its eigenvector (eigenvector start).
    pub base_state_seconds: f64,
    /// Wall time of the run.
    pub total_seconds: f64,
    /// The trace, every `time.output_every` steps.
    #[serde(skip)]
    pub trace: Vec<TraceRow>,
    /// States (nondimensional time t in D/U, q) for a VTK series: every
    /// `snapshot_every`-th step of [`run_with_snapshots`] and the start (none otherwise).
    #[serde(skip)]
    pub snapshots: Vec<(f64, Vec<f64>)>,
}

impl std::ops::Deref for RunStudy {
    type Target = StepReport;
    fn deref(&self) -> &StepReport {
        &self.stepping
    }
}

/// The largest |uy(A) - uy_base| [m] up to which the eigenvector start's trace
/// counts as linear (for the growth fit): this many times the perturbation.
pub const LINEAR_GROWTH_LIMIT: f64 = 20.0;

/// Integrate the case's transient.
pub fn run(case: &Case, progress: &dyn Progress) -> Result<(TurekHronFsi, RunStudy)> {
    run_controlled(case, progress, &RunControl::default())
}

/// [`run`] with checkpoints, resume and interruption ([`RunControl`]); the
/// checkpoint's payload is the trace so far.
pub fn run_controlled(case: &Case, progress: &dyn Progress, control: &RunControl) -> Result<(TurekHronFsi, RunStudy)> {
    run_with_snapshots(case, progress, control, 0)
}

/// What a Turek-Hron run records per step: point A and the forces
/// (`sample`, from the step's states), the snapshots.
struct ThRecorder<F> {
    sample: F,
    trace: Vec<TraceRow>,
    /// (q_{n-1}, h_{n-1}) before the step in hand, for the forces' average.
    prev: Option<(Vec<f64>, f64)>,
    snapshots: Vec<(f64, Vec<f64>)>,
    output_every: usize,
    snapshot_every: usize,
}

impl<F: Fn(f64, &[f64], Option<(&[f64], f64)>, Option<(&[f64], f64)>) -> TraceRow> StepRecorder for ThRecorder<F> {
    type Payload = Vec<TraceRow>;
    fn before(&mut self, stepper: &Stepper, _q: &[f64]) {
        self.prev = stepper.history().map(|p| (p.to_vec(), stepper.last_h));
    }
    fn after(&mut self, i: usize, q: &[f64], qn: &[f64], stepper: &Stepper, last: bool) -> Result<()> {
        if i.is_multiple_of(self.output_every) || last {
            let prev = self.prev.as_ref().map(|(p, h)| (p.as_slice(), *h));
            self.trace.push((self.sample)(stepper.t, q, Some((qn, stepper.last_h)), prev));
        }
        if self.snapshot_every > 0 && (i.is_multiple_of(self.snapshot_every) || last) {
            self.snapshots.push((stepper.t, q.to_vec()));
        }
        Ok(())
    }
    fn payload(&self) -> Vec<TraceRow> {
        self.trace.clone()
    }
}

/// [`run_controlled`] keeping the state of every `snapshot_every`-th step
/// and the start (0: none; a resumed run keeps those after its restart).
pub fn run_with_snapshots(
    case: &Case,
    progress: &dyn Progress,
    control: &RunControl,
    snapshot_every: usize,
) -> Result<(TurekHronFsi, RunStudy)> {
    let resume = control.resume_as::<Vec<TraceRow>>(case)?;
    let t_all = Instant::now();
    let setup = TurekHronSetup::from_case(case)?;
    let th = case.turek_hron.as_ref().ok_or_else(|| VelumError::case("turek_hron", "section [turek_hron] is required"))?;
    let mut m = TurekHronFsi::from_case(case)?;
    let ns = NewtonSettings::of(case);
    let tc = &case.time;
    let ts = m.groups.time_scale;
    let dt = tc.dt / ts;
    let tb0 = Instant::now();
    let (mut q, base, eig) = match th.start {
        TurekHronStart::Rest => {
            m.set_inflow_ramp(true);
            (m.initial_state(), None, None)
        }
        TurekHronStart::BaseEigenvector => {
            progress.message("base state and eigenvector");
            m.set_inflow_ramp(false);
            let (qb, _) = solve_fsi_reporting(&mut m, &ns, progress)?;
            let (_, _, sc) = flag_modes_and_scan(case, &m, &qb)?;
            // the dominant oscillating pair (as `velum eigen` reports it): on FSI3 it is
            // the wake-coupled pair, not the most unstable flag-labelled one
            let f = dominant_pair(&sc)
                .or(sc.leading.clone())
                .ok_or_else(|| VelumError::solver("run", "no converged eigenvector to start along"))?;
            let x = phase_aligned(&m, &f.vector);
            let re: Vec<f64> = x.iter().map(|z| z.re).collect();
            let duy = m.point_a_perturbation(&x)[1].re * LENGTH_SCALE;
            if !(duy.abs() > 0.0) {
                return Err(VelumError::solver("run", "the eigenvector does not move point A"));
            }
            let s = th.perturbation / duy;
            let q0: Vec<f64> = qb.iter().zip(&re).map(|(a, b)| a + s * b).collect();
            let (a, fo) = (m.displacement_a(&qb), m.steady_forces(&qb));
            (q0, Some(TurekHronObservables { ux: Some(a[0]), uy: Some(a[1]), drag: Some(fo[0]), lift: Some(fo[1]) }), Some(f))
        }
    };
    let base_state_seconds = tb0.elapsed().as_secs_f64();
    let mut stepper = Stepper::with_settings(&m, tc.scheme, tc.theta, dt, 0.0, ns, StepSettings::from(tc))?;
    // Point A at the end of the step. The forces: the midpoint / theta rule
    // evaluates its residual at (t_n + theta h, theta q_{n+1} + (1 - theta)
    // q_n, (q_{n+1} - q_n)/h) with the pressures of q_{n+1} (the step's
    // multipliers), where the inertia term and the pressure belong to the same
    // instant; F_{n+1/2} there. The midpoint rule does not damp the stiff
    // viscous modes (amplification -> -1), so F_{n+1/2} carries a ripple
    // (-1)^n that grows with the mesh level (+-3.5 N/m on FSI2 level 3); the
    // trace holds F_{n+1} = (F_{n-1/2} + F_{n+1/2}) / 2, which removes it and
    // is second order at t_{n+1} (the drag's amplitude is scaled by
    // cos(omega h / 2), 0.9982 at 3.9 Hz and h = 0.005 s). BDF2: at the end of
    // the step with the step's rate.
    let alg = m.algebraic().to_vec();
    let theta_forces = matches!(tc.scheme, crate::case::TimeScheme::Midpoint | crate::case::TimeScheme::Theta);
    let theta = stepper.theta;
    let half_force = |t: f64, q: &[f64], qn: &[f64], h: f64| -> [f64; 2] {
        let (qt, qd) = theta_states(q, qn, h, theta, &alg);
        if theta_forces {
            m.forces(t - (1.0 - theta) * h, &qt, &qd)
        } else {
            m.forces(t, q, &qd)
        }
    };
    // (t, q_{n+1}) with (q_n, h) and, when known, (q_{n-1}, h_prev)
    let sample = |t: f64, q: &[f64], step: Option<(&[f64], f64)>, prev: Option<(&[f64], f64)>| -> TraceRow {
        let a = m.displacement_a(q);
        let f = match step {
            None => m.forces(t, q, &vec![0.0; q.len()]),
            Some((qn, h)) => {
                let f1 = half_force(t, q, qn, h);
                match prev.filter(|_| theta_forces) {
                    Some((qnm1, hp)) => {
                        let f0 = half_force(t - h, qn, qnm1, hp);
                        [0.5 * (f0[0] + f1[0]), 0.5 * (f0[1] + f1[1])]
                    }
                    None => f1,
                }
            }
        };
        TraceRow { t: t * ts, ux: a[0], uy: a[1], drag: f[0], lift: f[1] }
    };
    let mut rec = ThRecorder { sample, trace: vec![], prev: None, snapshots: Vec::new(), output_every: tc.output_every, snapshot_every };
    rec.trace.push((rec.sample)(0.0, &q, None, None));
    if snapshot_every > 0 && resume.as_ref().is_none_or(|c| c.header.step == 0) {
        rec.snapshots.push((0.0, q.clone()));
    }
    progress.start("run", tc.steps as u64);
    // fixed steps, or error-controlled ones to the same end time (time.tol; steps in seconds)
    let control_err =
        crate::studies::settings::error_control(tc).map(|e| ErrorControl { tol: e.tol, h_min: e.h_min / ts, h_max: e.h_max / ts });
    let plan = StepPlan { steps: tc.steps, t_end: tc.steps as f64 * dt, control: control_err };
    let time = |t: f64| format!("{:.5} s", t * ts);
    let restore = |r: &mut ThRecorder<_>, trace| r.trace = trace;
    let stepping = run_transient(&m, &mut stepper, &mut q, &plan, (case, control, resume), progress, (ts, time), &mut rec, restore)?;
    let ThRecorder { trace, snapshots, .. } = rec;
    progress.finish();
    let t_end_s = stepper.t * ts;
    // growth of the eigenvector start (linear part of the trace)
    let growth = eig.as_ref().zip(base.as_ref()).map(|(f, b)| {
        let uyb = b.uy.unwrap_or(0.0);
        let lim = LINEAR_GROWTH_LIMIT * th.perturbation;
        let iend = trace.iter().position(|r| (r.uy - uyb).abs() > lim).unwrap_or(trace.len());
        let tt: Vec<f64> = trace[..iend].iter().map(|r| r.t / ts).collect();
        let yy: Vec<f64> = trace[..iend].iter().map(|r| r.uy / LENGTH_SCALE).collect();
        let (fit, _, _, method) = fit_with_halves(&tt, &yy, uyb / LENGTH_SCALE);
        let lam = c64::new(f.re, f.im);
        let d = discrete_eigenvalue(lam, dt, tc.scheme, stepper.theta);
        GrowthCheck {
            eigenvalue: [lam.re, lam.im],
            eigenvalue_discrete: [d.re, d.im],
            relative_difference_sigma: fit.as_ref().map(|x| x.growth_rate / d.re - 1.0),
            relative_difference_omega: fit.as_ref().map(|x| x.omega / d.im - 1.0),
            eigen_growth_per_s: lam.re / ts,
            eigen_frequency_hz: hertz(lam.im, ts),
            fit_growth_per_s: fit.as_ref().map(|x| x.growth_rate / ts),
            fit_frequency_hz: fit.as_ref().map(|x| hertz(x.omega, ts)),
            window: [tt.first().copied().unwrap_or(0.0) * ts, tt.last().copied().unwrap_or(0.0) * ts],
            fit,
            fit_method: method,
        }
    });
    // periodic statistics over the last periods
    let published = published_periodic(setup.benchmark);
    let period_guess = published.map(|p| 1.0 / p.uy_frequency).unwrap_or(0.5);
    let window = (3.0 * period_guess).min(0.5 * t_end_s);
    let tt: Vec<f64> = trace.iter().map(|r| r.t).collect();
    let uy: Vec<f64> = trace.iter().map(|r| r.uy).collect();
    let periodicity = periodicity(&tt, &uy, PeriodicityTest::default());
    let compare = periodicity.periodic;
    type Published = fn(&PublishedPeriodic) -> [Option<f64>; 3];
    let quantities: [(&'static str, &'static str, fn(&TraceRow) -> f64, Published); 4] = [
        ("ux(A)", "m", |r| r.ux, |p| [p.ux_mean, p.ux_amplitude, p.ux_frequency]),
        ("uy(A)", "m", |r| r.uy, |p| [Some(p.uy_mean), Some(p.uy_amplitude), Some(p.uy_frequency)]),
        ("drag", "N/m", |r| r.drag, |p| [p.drag_mean, p.drag_amplitude, p.drag_frequency]),
        ("lift", "N/m", |r| r.lift, |p| [p.lift_mean, p.lift_amplitude, p.lift_frequency]),
    ];
    let columns: Vec<Vec<f64>> = quantities.iter().map(|q| trace.iter().map(q.2).collect()).collect();
    // over the fundamental period, the last one of uy(A)
    let stats = stats_over_fundamental(&tt, &uy, &columns, window);
    let periodic = quantities
        .iter()
        .zip(stats)
        .filter_map(|(&(quantity, unit, _, publ), st)| {
            let (mean, amplitude, frequency_hz, w) = st?;
            let [pm, pa, pf] = published.as_ref().map(publ).unwrap_or([None; 3]);
            Some(Periodic {
                quantity,
                unit,
                mean,
                amplitude,
                frequency_hz,
                period_start_s: w[0],
                period_end_s: w[1],
                published_mean: pm,
                published_amplitude: pa,
                published_frequency_hz: pf,
                relative_error_amplitude: pa.filter(|_| compare).map(|p| amplitude / p - 1.0),
                relative_error_frequency: pf.filter(|_| compare).map(|p| frequency_hz / p - 1.0),
            })
        })
        .collect();
    let study = RunStudy {
        benchmark: setup.benchmark,
        start: th.start,
        level: setup.level,
        unknowns: m.n_dofs(),
        scheme: tc.scheme,
        dt_s: tc.dt,
        steps: tc.steps,
        t_end_s,
        stepping,
        base,
        growth,
        periodicity,
        periodic,
        periodic_window_s: window,
        published,
        forces_note: if theta_forces {
            "drag and lift F_{n+1} = (F_{n-1/2} + F_{n+1/2})/2 of the forces where the steps' residuals are evaluated (t_n + theta dt, theta q_{n+1} + (1 - theta) q_n with the pressures of q_{n+1}, rate (q_{n+1} - q_n)/dt): second order, free of the midpoint rule's step-to-step ripple"
        } else {
            "drag and lift at the end of each step with the step's rate (q_{n+1} - q_n)/dt in the fluid inertia (first order in dt for that term)"
        },
        base_state_seconds,
        total_seconds: t_all.elapsed().as_secs_f64(),
        trace,
        snapshots,
    };
    Ok((m, study))
}

// ---------------------------------------------------------------- convergence

/// One level of the convergence table.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LevelRow {
    /// Mesh level.
    pub level: u32,
    /// Free unknowns.
    pub unknowns: usize,
    /// ux(A) [m].
    pub ux: Option<f64>,
    /// uy(A) [m].
    pub uy: Option<f64>,
    /// Drag [N/m].
    pub drag: Option<f64>,
    /// Lift [N/m].
    pub lift: Option<f64>,
    /// ux(A) / published - 1 (steady benchmarks).
    pub rel_ux: Option<f64>,
    /// uy(A) / published - 1.
    pub rel_uy: Option<f64>,
    /// drag / published - 1.
    pub rel_drag: Option<f64>,
    /// lift / published - 1.
    pub rel_lift: Option<f64>,
    /// FSI2 / FSI3: the flutter pair (U/D), its growth rate [1/s] and frequency [Hz].
    pub sigma: Option<f64>,
    /// omega of the flutter pair [U/D].
    pub omega: Option<f64>,
    /// Its growth rate [1/s].
    pub growth_rate_per_s: Option<f64>,
    /// Its frequency [Hz].
    pub frequency_hz: Option<f64>,
    /// Its flag share of the perturbation kinetic energy.
    pub structure_share: Option<f64>,
    /// Its cantilever bending shape.
    pub bending_mode: Option<usize>,
    /// Wall time of the level.
    pub seconds: f64,
}

/// The per-level table of a case.
#[derive(Debug, Clone, Serialize)]
pub struct Convergence {
    /// The benchmark test.
    pub benchmark: TurekHronTest,
    /// The model (CSM, CFD or FSI).
    pub model: TurekHronModel,
    /// "steady" (benchmark quantities) or "flutter" (the flutter eigenvalue and the base state).
    pub quantity: &'static str,
    /// One row per level.
    pub levels: Vec<LevelRow>,
    /// The published steady values, if any.
    pub published: Option<PublishedSteady>,
    /// The published periodic values, if any.
    pub published_periodic: Option<PublishedPeriodic>,
    /// Wall time.
    pub total_seconds: f64,
}

/// The case at each of `levels` (`mesh.level` overridden): steady quantities,
/// or for the FSI2/FSI3 parameters the flutter eigenvalue.
pub fn convergence(case: &Case, levels: &[u32], progress: &dyn Progress) -> Result<Convergence> {
    let t0 = Instant::now();
    let setup = TurekHronSetup::from_case(case)?;
    if levels.is_empty() {
        return Err(VelumError::case("levels", "at least one mesh level is needed"));
    }
    let flutter = matches!(setup.benchmark, TurekHronTest::Fsi2 | TurekHronTest::Fsi3);
    let mut rows = Vec::new();
    for &l in levels {
        if l == 0 || l > 8 {
            return Err(VelumError::case("levels", format!("mesh levels must lie in 1..8 (got {l})")));
        }
        progress.message(&format!("level {l}"));
        let mut c = case.clone();
        c.mesh.level = Some(l);
        let tl = Instant::now();
        let row = if flutter {
            let (m, e) = eigen(&c, progress)?;
            let v = e.base_state.values;
            // the dominant oscillating pair, as `velum eigen` reports it
            let f = e.dominant.as_ref();
            LevelRow {
                level: l,
                unknowns: m.n_dofs(),
                ux: v.ux,
                uy: v.uy,
                drag: v.drag,
                lift: v.lift,
                sigma: f.map(|p| p.re),
                omega: f.map(|p| p.im),
                growth_rate_per_s: f.map(|p| p.growth_rate_per_s),
                frequency_hz: f.map(|p| p.frequency_hz),
                structure_share: f.map(|p| p.structure_share),
                bending_mode: f.and_then(|p| p.bending_mode),
                seconds: tl.elapsed().as_secs_f64(),
                ..Default::default()
            }
        } else {
            let (scene, _, st) = steady_from_case(&c)?;
            let (v, r) = (st.values, st.relative_error);
            LevelRow {
                level: l,
                unknowns: scene.system().n_dofs(),
                ux: v.ux,
                uy: v.uy,
                drag: v.drag,
                lift: v.lift,
                rel_ux: r.ux,
                rel_uy: r.uy,
                rel_drag: r.drag,
                rel_lift: r.lift,
                seconds: tl.elapsed().as_secs_f64(),
                ..Default::default()
            }
        };
        rows.push(row);
    }
    Ok(Convergence {
        benchmark: setup.benchmark,
        model: setup.model,
        quantity: if flutter { "flutter" } else { "steady" },
        levels: rows,
        published: published_steady(setup.benchmark),
        published_periodic: published_periodic(setup.benchmark),
        total_seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The scene's model information for a case (summaries of studies that build several models).
pub fn model_info(case: &Case) -> Result<ModelInfo> {
    Ok(TurekHronScene::from_case(case)?.info())
}

// ---------------------------------------------------------------- steady solves

/// What a steady solve did.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyOutcome {
    /// Newton iterations of the first solve (at `start`).
    pub first_newton_iterations: usize,
    /// The continuation in the parameter after the first solve.
    pub continuation: ContinuationReport,
    /// Max-norm of the final residual.
    pub residual: f64,
    /// Wall time.
    pub seconds: f64,
}

/// Steady state by Newton at `start` (from the guess in `q`) and natural
/// continuation in the system's parameter to `target`; `states` (if given)
/// receives every accepted state (p, q), the first solve's included; every
/// continuation step is a progress message ("steady state: U [m/s] 0.4000 of 1.0000").
pub fn steady_by_continuation<S: Parametric>(
    sys: &mut S,
    q: &mut Vec<f64>,
    (start, target): (f64, f64),
    (cs, ns): (&ContinuationSettings, &NewtonSettings),
    mut states: Option<&mut Vec<(f64, Vec<f64>)>>,
    progress: &dyn Progress,
) -> Result<SteadyOutcome> {
    let t0 = std::time::Instant::now();
    let sym = SymbolicFactor::new(sys.pattern())?;
    let observe = states.is_some();
    let name = sys.parameter_name();
    let done = solve_and_continue(sys, q, start, target, cs, ns, &sym, observe, |st, x| {
        let halved = if st.accepted { "" } else { " (halved)" };
        progress.message(&format!("steady state: {name} {:.4} of {target:.4}{halved}", st.parameter));
        if let (Some(v), Some(x)) = (states.as_deref_mut(), x) {
            v.push((st.parameter, x.to_vec()));
        }
    })?;
    let (first, continuation) = (done.first_newton_iterations, done.continuation);
    let mut a = Assembled::default();
    sys.assemble(0.0, q, &vec![0.0; q.len()], Want::RESIDUAL, &mut a)?;
    Ok(SteadyOutcome { first_newton_iterations: first, continuation, residual: max_norm(&a.r), seconds: t0.elapsed().as_secs_f64() })
}

/// Newton settings of the scene (the case files' `[newton]`): a tight
/// residual test (the structure's rows carry the fluid traction times Q,
/// orders of magnitude below the fluid's), convergence normally by the
/// scale-free step test.
pub fn newton_settings() -> NewtonSettings {
    NewtonSettings { tol: 1e-13, step_tol: 1e-12, max_iter: 30, ..Default::default() }
}

/// Steady CSM state under the full gravity in `increments` equal load steps.
/// The residual lives on the stress scale E_s, where the gravity load is
/// |b| = rho_s g D / E_s (about 1e-4 of it), so `ns.tol` is taken relative to
/// |b| (absolute tolerance ns.tol |b|).
pub fn solve_csm(m: &mut TurekHronCsm, increments: usize, ns: &NewtonSettings) -> Result<(Vec<f64>, SteadyOutcome)> {
    let mut q = m.initial_state();
    let n = increments.max(1) as f64;
    let cs = ContinuationSettings { initial_step: 1.0 / n, min_step: 1e-4 / n, max_step: 1.0 / n, grow: 1.0, easy_iterations: 0 };
    let b = m.groups.gravity_body_force.abs();
    let ns = NewtonSettings { tol: ns.tol * if b > 0.0 { b } else { 1.0 }, ..*ns };
    let out = steady_by_continuation(m, &mut q, (0.0, 1.0), (&cs, &ns), None, &crate::io::Silent)?;
    Ok((q, out))
}

/// Continuation settings in U for the flow models: steps of `step` m/s.
fn flow_continuation(step: f64) -> ContinuationSettings {
    ContinuationSettings { initial_step: step, min_step: 1e-4 * step, max_step: 4.0 * step, grow: 1.5, easy_iterations: 4 }
}

/// Mean inflow speed [m/s] at which Re = 20 for these parameters (the start of the continuation).
fn u_start(p: &TurekHronParams) -> f64 {
    20.0 * p.nu_f / LENGTH_SCALE
}

/// Steady flow state at U = `params.u_mean` from the guess `q` (the inflow
/// profile): Newton at min(U, U(Re = 20)), then continuation in U (steps `cs`,
/// default [`flow_continuation`] from the start); `states` and `progress` as in [`steady_by_continuation`].
fn solve_in_u<S: Parametric>(
    m: &mut S,
    params: &TurekHronParams,
    mut q: Vec<f64>,
    cs: Option<&ContinuationSettings>,
    ns: &NewtonSettings,
    (states, progress): (Option<&mut Vec<(f64, Vec<f64>)>>, &dyn Progress),
) -> Result<(Vec<f64>, SteadyOutcome)> {
    let target = params.u_mean;
    let start = target.min(u_start(params));
    let cs = cs.copied().unwrap_or_else(|| flow_continuation(start));
    let out = steady_by_continuation(m, &mut q, (start, target), (&cs, ns), states, progress)?;
    Ok((q, out))
}

/// Steady CFD state at the model's U ([`solve_in_u`] from the inflow profile).
pub fn solve_cfd(m: &mut TurekHronCfd, ns: &NewtonSettings) -> Result<(Vec<f64>, SteadyOutcome)> {
    let (p, q) = (m.params, m.initial_guess());
    solve_in_u(m, &p, q, None, ns, (None, &crate::io::Silent))
}

/// Steady FSI state at the model's U (as [`solve_cfd`]).
pub fn solve_fsi(m: &mut TurekHronFsi, ns: &NewtonSettings) -> Result<(Vec<f64>, SteadyOutcome)> {
    solve_fsi_reporting(m, ns, &crate::io::Silent)
}

/// [`solve_fsi`] with its continuation steps as progress messages.
pub fn solve_fsi_reporting(m: &mut TurekHronFsi, ns: &NewtonSettings, progress: &dyn Progress) -> Result<(Vec<f64>, SteadyOutcome)> {
    let (p, q) = (m.params, m.initial_guess());
    solve_in_u(m, &p, q, None, ns, (None, progress))
}

/// Build the case's model, solve its steady state and compare with the
/// published values (the library function behind `velum steady` for this kind).
pub fn steady_from_case(case: &Case) -> Result<(TurekHronScene, Vec<f64>, TurekHronSteady)> {
    let setup = TurekHronSetup::from_case(case)?;
    let mut scene = TurekHronScene::from_case(case)?;
    let (q, solve) = solve_scene(&mut scene, case.load.increments, &NewtonSettings::from(&case.newton))?;
    let st = steady_result(&setup, &scene, &q, solve);
    Ok((scene, q, st))
}

/// The steady result of a solved scene: its observables against the published values.
fn steady_result(setup: &TurekHronSetup, scene: &TurekHronScene, q: &[f64], solve: SteadyOutcome) -> TurekHronSteady {
    let values = scene.observables(q);
    let published = published_steady(setup.benchmark);
    let relative_error = relative_errors(&values, published.as_ref());
    TurekHronSteady {
        model: setup.model,
        benchmark: setup.benchmark,
        level: setup.level,
        unknowns: scene.system().n_dofs(),
        u_mean: setup.params.u_mean,
        values,
        published,
        relative_error,
        solve,
    }
}

/// Steady state of a scene at the case's parameters (CSM: gravity in `increments` load steps).
pub fn solve_scene(scene: &mut TurekHronScene, increments: usize, ns: &NewtonSettings) -> Result<(Vec<f64>, SteadyOutcome)> {
    match scene {
        TurekHronScene::Csm(m) => solve_csm(m, increments, ns),
        TurekHronScene::Cfd(m) => solve_cfd(m, ns),
        TurekHronScene::Fsi(m) => solve_fsi(m, ns),
    }
}

/// A steady solution of a case against the published values.
#[derive(Debug, Clone, Serialize)]
pub struct TurekHronSteady {
    /// The model (CSM, CFD or FSI).
    pub model: TurekHronModel,
    /// The benchmark test.
    pub benchmark: TurekHronTest,
    /// Mesh level.
    pub level: u32,
    /// Free unknowns.
    pub unknowns: usize,
    /// Mean inflow speed [m/s].
    pub u_mean: f64,
    /// Point A's displacement [m] and the drag and lift [N/m], those the model has.
    pub values: TurekHronObservables,
    /// The published values, if any.
    pub published: Option<PublishedSteady>,
    /// value / published - 1 where both exist.
    pub relative_error: TurekHronObservables,
    /// What the steady solve did.
    pub solve: SteadyOutcome,
}

// ---------------------------------------------------------------- steady branches (issue 22)
//
// Which steady state a continuation in U returned, and whether it jumped.
//
// Branch: uy(A) [m] and the lift L [N/m] of the returned state, and L / drag;
// `symmetric` when |uy(A)| < SYMMETRIC_DEFLECTION h (h the flag thickness,
// 0.02 m) and |L| < SYMMETRIC_LIFT drag. The cylinder sits 0.05 D below the
// channel's axis, so no state is exactly symmetric; below the steady-wake
// transition of FSI3 (docs/turek_hron.md, "Steady branches of FSI3") the
// lift is a few N/m (|L| / drag < 0.02) and the tip within a tenth of a
// thickness of the axis; past it the lift is some 0.6 drag and the tip lifted
// by half a thickness.
//
// Jump check: the secant-predictor error check of `analysis::jumps` on uy(A)
// and on the lift along the accepted points (U_k, y_k).

/// |uy(A)| below this many flag thicknesses (and |lift| < SYMMETRIC_LIFT drag): a near-symmetric state.
pub const SYMMETRIC_DEFLECTION: f64 = 0.25;
/// |lift| / drag below this (and |uy(A)| < SYMMETRIC_DEFLECTION h): a near-symmetric state.
pub const SYMMETRIC_LIFT: f64 = 0.1;

/// One accepted point of a continuation in U.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct PathPoint {
    /// Mean inflow speed [m/s].
    pub u_mean: f64,
    /// Tip deflection uy(A) [m].
    pub uy_a: f64,
    /// Lift on cylinder + flag [N/m].
    pub lift: f64,
}

/// A continuation step whose change the previous steps did not predict.
#[derive(Debug, Clone, Serialize)]
pub struct ContinuationJump {
    /// U [m/s] of the step's end and of its start.
    pub u_mean: f64,
    /// U [m/s] of the step's start.
    pub u_previous: f64,
    /// uy(A) or lift.
    pub quantity: &'static str,
    /// The quantity at the step's start.
    pub previous: f64,
    /// The quantity at its end.
    pub value: f64,
    /// Secant prediction y_pred,k.
    pub predicted: f64,
    /// e_k = |y_k - y_pred,k|.
    pub error: f64,
    /// max(E_k, floor Y_k).
    pub expected_error: f64,
}

/// The jumps of a path of accepted continuation points ([`crate::analysis::jumps`] on uy(A) and the lift).
pub fn continuation_jumps(path: &[PathPoint], check: &JumpCheck) -> Vec<ContinuationJump> {
    let us: Vec<f64> = path.iter().map(|p| p.u_mean).collect();
    let quantities: [(&'static str, fn(&PathPoint) -> f64); 2] = [("uy(A)", |p| p.uy_a), ("lift", |p| p.lift)];
    let mut out = Vec::new();
    for (name, y) in quantities {
        let ys: Vec<f64> = path.iter().map(y).collect();
        out.extend(jumps(&us, &ys, check).into_iter().map(|j| ContinuationJump {
            u_mean: us[j.index],
            u_previous: us[j.index - 1],
            quantity: name,
            previous: ys[j.index - 1],
            value: ys[j.index],
            predicted: j.predicted,
            error: j.error,
            expected_error: j.expected_error,
        }));
    }
    out.sort_by(|a, b| a.u_mean.total_cmp(&b.u_mean));
    out
}

/// Which steady branch `velum steady` returned (FSI model).
#[derive(Debug, Clone, Serialize)]
pub struct BranchReport {
    /// uy(A) [m] and lift [N/m] of the returned state.
    pub uy_a: f64,
    /// Lift [N/m] of the returned state.
    pub lift: f64,
    /// uy(A) / h (h the flag thickness): sign and size of the tip deflection.
    pub deflection_over_thickness: f64,
    /// lift / drag of the returned state.
    pub lift_over_drag: f64,
    /// |uy(A)| < SYMMETRIC_DEFLECTION h and |lift| < SYMMETRIC_LIFT drag.
    pub symmetric: bool,
    /// The accepted continuation points in U (the first solve included).
    pub path: Vec<PathPoint>,
    /// Steps the secant-predictor check flags as jumps (on the returned path).
    pub jumps: Vec<ContinuationJump>,
    /// The jumps of the default continuation, when it had some and the path
    /// was refined (`refinements`); the returned state is the refined path's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub default_path_jumps: Vec<ContinuationJump>,
    /// The re-solves with smaller steps.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub refinements: Vec<PathRefinement>,
    /// A refinement reached a state other than the default path's (uy(A) or lift differ by > 1e-4 relative).
    pub refined_state_differs: bool,
}

/// A re-solve of a path that jumped, with the largest continuation step `max_step`.
#[derive(Debug, Clone, Serialize)]
pub struct PathRefinement {
    /// The largest continuation step [m/s].
    pub max_step: f64,
    /// Accepted points of the re-solved path.
    pub points: usize,
    /// uy(A) [m] of its state.
    pub uy_a: f64,
    /// Lift [N/m] of its state.
    pub lift: f64,
    /// Jumps the check still finds on it.
    pub jumps: usize,
    /// Wall time of the re-solve.
    pub seconds: f64,
    /// The re-solve failed (the default path's state is kept).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Largest steps [m/s] of the re-solves of a path that jumped, in turn (FSI `velum steady`).
pub const REFINED_STEPS: [f64; 2] = [0.05, 0.025];

impl BranchReport {
    /// The report of a path (its last point is the returned state, of drag `drag` [N/m]).
    pub fn of_path(path: Vec<PathPoint>, thickness: f64, drag: f64, check: &JumpCheck) -> Option<Self> {
        let last = *path.last()?;
        let r = last.uy_a / thickness;
        let ld = last.lift / drag;
        let jumps = continuation_jumps(&path, check);
        Some(BranchReport {
            uy_a: last.uy_a,
            lift: last.lift,
            deflection_over_thickness: r,
            lift_over_drag: ld,
            symmetric: r.abs() < SYMMETRIC_DEFLECTION && ld.abs() < SYMMETRIC_LIFT,
            path,
            jumps,
            default_path_jumps: Vec::new(),
            refinements: Vec::new(),
            refined_state_differs: false,
        })
    }
    /// One warning line per jump of the returned path, and one if a refined
    /// path reached another state than the default one, or failed.
    pub fn warnings(&self) -> Vec<String> {
        let mut w: Vec<String> = Vec::new();
        if self.refined_state_differs {
            if let (Some(d), Some(r)) = (self.default_path_jumps.first(), self.refinements.iter().rev().find(|r| r.error.is_none())) {
                w.push(format!(
                    "the default continuation jumped near U = {:.3} m/s to another steady state; the path refined to steps of {} m/s \
                     returns uy(A) = {:.4e} m, lift = {:.4e} N/m",
                    d.u_mean, r.max_step, r.uy_a, r.lift
                ));
            }
        }
        for r in &self.refinements {
            if let Some(e) = &r.error {
                w.push(format!(
                    "the continuation jumped and its refinement to steps of {} m/s failed ({e}): the jumped state is returned",
                    r.max_step
                ));
            }
        }
        w.extend(self.jumps.iter().map(|j| {
            format!(
                "continuation jumped between U = {:.4} and {:.4} m/s: {} went {:.4e} -> {:.4e} against the secant prediction {:.4e} \
                     (error {:.2e}, more than 10x the {:.2e} the previous steps predicted): possibly another steady branch",
                j.u_previous, j.u_mean, j.quantity, j.previous, j.value, j.predicted, j.error, j.expected_error
            )
        }));
        w
    }
}

/// The path point of a converged FSI state.
pub fn path_point(m: &TurekHronFsi, q: &[f64]) -> PathPoint {
    PathPoint { u_mean: m.params.u_mean, uy_a: m.displacement_a(q)[1], lift: m.steady_forces(q)[1] }
}

/// [`solve_fsi`] with the continuation settings `cs` (None: the default
/// steps), recording the path of accepted points.
pub fn solve_fsi_with_path(
    m: &mut TurekHronFsi,
    ns: &NewtonSettings,
    cs: Option<&ContinuationSettings>,
) -> Result<(Vec<f64>, SteadyOutcome, Vec<PathPoint>)> {
    let (p, q0) = (m.params, m.initial_guess());
    let mut states: Vec<(f64, Vec<f64>)> = Vec::new();
    let (q, out) = solve_in_u(m, &p, q0, cs, ns, (Some(&mut states), &crate::io::Silent))?;
    let mut path = Vec::with_capacity(states.len());
    for (u, x) in &states {
        m.set_u_mean(*u);
        path.push(path_point(m, x));
    }
    m.set_u_mean(p.u_mean);
    Ok((q, out, path))
}

/// [`steady_from_case`] with, for the FSI model, the branch it returned.
pub fn steady_from_case_with_branch(case: &Case) -> Result<(TurekHronScene, Vec<f64>, TurekHronSteady, Option<BranchReport>)> {
    let mut scene = TurekHronScene::from_case(case)?;
    if let TurekHronScene::Fsi(m) = &mut scene {
        let setup = TurekHronSetup::from_case(case)?;
        let ns = NewtonSettings::from(&case.newton);
        let h = setup.geometry.flag_thickness * LENGTH_SCALE;
        let check = JumpCheck::default();
        let t0 = Instant::now();
        let (mut q, mut solve, path) = solve_fsi_with_path(m, &ns, None)?;
        let drag = m.steady_forces(&q)[0];
        let mut branch = BranchReport::of_path(path, h, drag, &check);
        // a path that jumped is re-solved with smaller steps; the finest re-solve's state is returned
        if let Some(b0) = branch.take() {
            let (uy0, lift0) = (b0.uy_a, b0.lift);
            let default_path_jumps = b0.jumps.clone();
            let mut refinements = Vec::new();
            let mut best = b0;
            for max_step in REFINED_STEPS {
                if best.jumps.is_empty() {
                    break;
                }
                let t1 = Instant::now();
                let cs =
                    ContinuationSettings { initial_step: max_step, min_step: 1e-4 * max_step, max_step, grow: 1.5, easy_iterations: 4 };
                match solve_fsi_with_path(m, &ns, Some(&cs)) {
                    Ok((q2, s2, p2)) => {
                        let drag = m.steady_forces(&q2)[0];
                        let Some(b2) = BranchReport::of_path(p2, h, drag, &check) else { break };
                        refinements.push(PathRefinement {
                            max_step,
                            points: b2.path.len(),
                            uy_a: b2.uy_a,
                            lift: b2.lift,
                            jumps: b2.jumps.len(),
                            seconds: t1.elapsed().as_secs_f64(),
                            error: None,
                        });
                        (q, solve, best) = (q2, s2, b2);
                    }
                    Err(e) => {
                        m.set_u_mean(setup.params.u_mean);
                        refinements.push(PathRefinement {
                            max_step,
                            points: 0,
                            uy_a: f64::NAN,
                            lift: f64::NAN,
                            jumps: 0,
                            seconds: t1.elapsed().as_secs_f64(),
                            error: Some(e.to_string()),
                        });
                        break;
                    }
                }
            }
            if !refinements.is_empty() {
                let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
                best.refined_state_differs = rel(best.uy_a, uy0) > 1e-4 || rel(best.lift, lift0) > 1e-4;
                best.default_path_jumps = default_path_jumps;
                best.refinements = refinements;
                solve.seconds = t0.elapsed().as_secs_f64();
            }
            branch = Some(best);
        }
        let st = steady_result(&setup, &scene, &q, solve);
        return Ok((scene, q, st, branch));
    }
    let (scene, q, st) = steady_from_case(case)?;
    Ok((scene, q, st, None))
}

/// A station of [`branch_points`]: the steady state at U and its leading eigenvalues.
#[derive(Debug, Clone, Serialize)]
pub struct BranchPoint {
    /// Mean inflow speed [m/s].
    pub u_mean: f64,
    /// Re = U D / nu_f.
    pub re_number: f64,
    /// ux(A) [m].
    pub ux_a: f64,
    /// uy(A) [m].
    pub uy_a: f64,
    /// Drag [N/m].
    pub drag: f64,
    /// Lift [N/m].
    pub lift: f64,
    /// Converged real eigenvalue (|omega| < 1e-8) of largest real part [U/D].
    pub leading_real: Option<f64>,
    /// Converged pair (omega >= 0) of largest real part [U/D], its frequency [Hz].
    pub leading: Option<[f64; 2]>,
    /// Its frequency [Hz].
    pub leading_hz: Option<f64>,
    /// All converged eigenvalues found (omega >= 0) [U/D].
    pub eigenvalues: Vec<[f64; 2]>,
    /// Wall time of the station.
    pub seconds: f64,
}

/// The steady state of `m` (converged in `q` at the model's U) continued to
/// each of `stations` [m/s] in turn (steps `cs`), with the eigenvalues at
/// `shifts` (U/D) when `es` is given; also the accepted continuation points.
pub fn branch_points(
    m: &mut TurekHronFsi,
    q: &mut Vec<f64>,
    stations: &[f64],
    cs: &ContinuationSettings,
    ns: &NewtonSettings,
    eig: Option<(&EigenSettings, &[c64])>,
) -> Result<(Vec<BranchPoint>, Vec<PathPoint>)> {
    let sym = SymbolicFactor::new(m.pattern())?;
    let mut lu = SparseLu::new(&sym);
    let mut states: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut points = Vec::new();
    for &u in stations {
        let t0 = Instant::now();
        if u != m.params.u_mean {
            crate::solvers::continuation::continue_to(m, q, u, cs, ns, &sym, &mut lu, |st, x| {
                if let Some(x) = x {
                    states.push((st.parameter, x.to_vec()));
                }
            })?;
        } else {
            crate::solvers::continuation::solve_here(m, q, ns, &sym, &mut lu)?;
            states.push((u, q.clone()));
        }
        let (a, f) = (m.displacement_a(q), m.steady_forces(q));
        let (mut leading_real, mut leading, mut leading_hz, mut eigenvalues) = (None, None, None, Vec::new());
        if let Some((es, shifts)) = eig {
            let sc = scan(m, q, shifts, es)?;
            let conv: Vec<&ThPair> = sc.eigenvalues.iter().filter(|p| p.converged && p.im >= -1e-8).collect();
            leading_real = conv.iter().filter(|p| p.im.abs() < 1e-8).map(|p| p.re).max_by(f64::total_cmp);
            leading = sc.leading.as_ref().map(|p| [p.re, p.im]);
            leading_hz = sc.leading.as_ref().map(|p| p.frequency_hz);
            eigenvalues = conv.iter().map(|p| [p.re, p.im]).collect();
        }
        points.push(BranchPoint {
            u_mean: u,
            re_number: m.groups.re,
            ux_a: a[0],
            uy_a: a[1],
            drag: f[0],
            lift: f[1],
            leading_real,
            leading,
            leading_hz,
            eigenvalues,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    let u_now = m.params.u_mean;
    let mut path = Vec::with_capacity(states.len());
    for (u, x) in &states {
        m.set_u_mean(*u);
        path.push(path_point(m, x));
    }
    m.set_u_mean(u_now);
    Ok((points, path))
}

/// Set the gravity g [m/s^2] of the FSI model (body force -rho_s g e_y on the flag).
pub fn set_fsi_gravity(m: &mut TurekHronFsi, g: f64) {
    m.params.gravity = g;
    m.groups = m.params.groups();
    m.solid.body_force = [0.0, -m.groups.gravity_body_force];
}

/// Push the flag sideways and let it go: the steady state in `q` (converged
/// at the model's U) continued in the gravity g through the values `gravities`
/// (natural continuation, each leg's step halved on Newton failure down to
/// 1e-3 of it), e.g. [-2, 0]: pushed up by 2 m/s^2, then released. Returns
/// the path (g, uy(A), lift) of accepted points; the model keeps the last g.
pub fn gravity_push(m: &mut TurekHronFsi, q: &mut Vec<f64>, gravities: &[f64], ns: &NewtonSettings) -> Result<Vec<[f64; 3]>> {
    let sym = SymbolicFactor::new(m.pattern())?;
    let mut lu = SparseLu::new(&sym);
    let mut out = Vec::new();
    let mut g = m.params.gravity;
    for &target in gravities {
        let leg = (target - g).abs();
        let mut step = target - g;
        while (target - g).abs() > 1e-14 {
            let gn = if (target - g).abs() <= step.abs() { target } else { g + step };
            set_fsi_gravity(m, gn);
            let mut qn = q.clone();
            match solve_here(m, &mut qn, ns, &sym, &mut lu) {
                Ok(_) => {
                    *q = qn;
                    g = gn;
                    let p = path_point(m, q);
                    out.push([g, p.uy_a, p.lift]);
                }
                Err(e) => {
                    set_fsi_gravity(m, g);
                    step *= 0.5;
                    if step.abs() < 1e-3 * leg {
                        return Err(VelumError::not_converged("gravity push", format!("g = {g} reached towards {target}: {e}")));
                    }
                }
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------- stability boundary (issue 22)
//
// `velum boundary` on this scene ([`ThBoundaryScene`], the boundary study's
// [`BoundaryScene`]): the onset coordinate is the case's `[track]` Re = U D / nu_f,
// the model's parameter U = Re nu_f / D; the root sweep is [`track_with`] with the
// branches of [`BranchSet::Boundary`]; the onset Newton overlaps whole eigenvectors
// (weights 1, as `track`); every oscillating pair may be a branch, its shape the
// cantilever bending mode of a flag pair (none for a fluid pair); the normal form is
// that of `track` (c1_tip: c1 for the amplitude of uy(A) in m, [`PointANormalForm`]);
// the critical mode at the onset is described by [`label_pair`] (flag or fluid by the
// flag's share s of the perturbation kinetic energy, s >= [`STRUCTURAL_SHARE`]) with
// U_c [m/s], f_c = omega_c U_c / (2 pi D) [Hz], s and rho_s / rho_f.

/// Which branches [`track_with`] follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BranchSet {
    /// `velum track`'s: every unstable oscillating pair at the sweep's start, then the
    /// least stable flag pair of each bending mode (labels with the start frequency).
    #[default]
    Track,
    /// The boundary's ([`boundary_branches`]): the same pairs, one per label, plus the
    /// least stable fluid pair, labelled by kind and bending mode only, so that the
    /// labels of two sweeps at different parameters name the same branches.
    Boundary,
}

/// The branches of a boundary's root sweep: the converged oscillating pairs
/// (omega > 0) by decreasing sigma; an unstable pair is always taken, a stable
/// flag pair when its label is new (and its bending mode in `modes`, if given),
/// the first stable fluid pair when no fluid pair was taken. Labels: "flag,
/// bending mode k" or "fluid", with " (2)", " (3)" for repeats.
pub fn boundary_branches(pairs: &[ThPair], modes: &[usize]) -> Vec<(EigenPair, String)> {
    let mut cands: Vec<&ThPair> = pairs.iter().filter(|p| p.converged && p.im > 1e-9).collect();
    cands.sort_by(|a, b| b.re.total_cmp(&a.re));
    let mut names: Vec<String> = Vec::new();
    let mut out = Vec::new();
    let mut fluid = false;
    for p in cands {
        let base = match (p.kind, p.bending_mode) {
            (ModeKind::Flag, Some(k)) => format!("flag, bending mode {k}"),
            (ModeKind::Flag, None) => "flag".to_string(),
            (ModeKind::Fluid, _) => "fluid".to_string(),
        };
        let take = p.re > 0.0
            || match p.kind {
                ModeKind::Flag => !names.contains(&base) && (modes.is_empty() || p.bending_mode.is_some_and(|k| modes.contains(&k))),
                ModeKind::Fluid => !fluid,
            };
        if !take {
            continue;
        }
        fluid |= p.kind == ModeKind::Fluid;
        let n = names.iter().filter(|x| **x == base).count();
        let label = if n == 0 { base.clone() } else { format!("{base} ({})", n + 1) };
        names.push(base);
        out.push((EigenPair { converged: true, ..p.pair.clone() }, label));
    }
    out
}

/// The Turek-Hron FSI scene of `velum boundary` (section above).
pub struct ThBoundaryScene;

impl BoundaryScene for ThBoundaryScene {
    type Model = TurekHronFsi;
    fn model(&self, case: &Case) -> Result<TurekHronFsi> {
        TurekHronFsi::from_case(case)
    }
    fn param_of_re(&self, m: &TurekHronFsi, re: f64) -> f64 {
        u_of_re(re, &m.params)
    }
    fn re_of_param(&self, m: &TurekHronFsi, u: f64) -> f64 {
        u * LENGTH_SCALE / m.params.nu_f
    }
    fn base_state(&self, m: &mut TurekHronFsi, re: f64, ns: &NewtonSettings) -> Result<Vec<f64>> {
        m.set_u_mean(u_of_re(re, &m.params));
        Ok(solve_fsi(m, ns)?.0)
    }
    fn onset_settings(&self, case: &Case, m: &TurekHronFsi, re: f64) -> OnsetSettings {
        let mut es = EigenSettings::of(case);
        es.nev = es.nev.clamp(3, 6);
        let re_tol = case.track.as_ref().map(|t| t.re_tol).unwrap_or(1e-6);
        OnsetSettings {
            eigen: es,
            newton: NewtonSettings::of(case),
            cont: flow_continuation(0.05 * u_of_re(re, &m.params)),
            p_tol: re_tol.sqrt(),
            max_iter: 12,
            min_overlap: 0.5,
        }
    }
    fn weights(&self, m: &TurekHronFsi) -> Vec<f64> {
        vec![1.0; m.n_dofs()]
    }
    fn classify(&self, m: &TurekHronFsi, q: &[f64], p: &EigenPair) -> (bool, Option<usize>) {
        let l = label_pair(m, q, p);
        (true, if l.kind == ModeKind::Flag { l.bending_mode } else { None })
    }
    fn criticality(&self, m: &mut TurekHronFsi, case: &Case, at: &Onset) -> Result<PointCriticality> {
        let (nf, a) = point_a_normal_form(m, case, at, NewtonSettings::default().lu)?;
        Ok(PointCriticality { criticality: nf.criticality, l1: nf.l1, c1_tip: a.map(|a| a.c1_a).unwrap_or([f64::NAN; 2]) })
    }
    fn describe(&self, m: &mut TurekHronFsi, case: &Case, q: &[f64], p: &EigenPair, u_c: f64, omega_c: f64) -> Option<ModeInfo> {
        let l = label_pair(m, q, p);
        let kind = match l.kind {
            ModeKind::Flag => "flag",
            ModeKind::Fluid => "fluid",
        };
        let mut values = vec![
            NamedValue { name: "u_c".into(), value: u_c },
            NamedValue { name: "f_c".into(), value: hertz(omega_c, LENGTH_SCALE / u_c) },
            NamedValue { name: "flag_energy_share".into(), value: l.structure_share },
            NamedValue { name: "density_ratio".into(), value: m.params.rho_s / m.params.rho_f },
        ];
        // where the pair comes from: the coupling homotopy s = 1 -> 0 (as `velum eigen`'s dominant pair)
        let traced = (|| -> Result<ModeOrigin> {
            let n_vac = case.turek_hron.as_ref().map(|t| t.structural_shifts).unwrap_or(3).max(3);
            let invacuo = invacuo_flag_modes(&m.params, m.mesh.level, &m.mesh.opts, n_vac)?;
            mode_origin(m, q, p, &invacuo, &EigenSettings::of(case), &NewtonSettings::of(case))
        })();
        let (origin, origin_description) = match traced {
            Ok(o) => {
                values.push(NamedValue { name: "f_origin".into(), value: o.decoupled_frequency_hz });
                (Some(if o.s_end == 0.0 { o.origin.to_string() } else { "incomplete".to_string() }), Some(o.description))
            }
            Err(e) => (None, Some(format!("coupling homotopy failed: {e}"))),
        };
        values.retain(|v| v.value.is_finite());
        Some(ModeInfo { kind: kind.into(), label: l.label, values, origin, origin_description })
    }
    fn sweep(&self, case: &Case) -> std::result::Result<RootSweep<TurekHronFsi>, (VelumError, usize)> {
        let mut c = case.clone();
        if let Some(t) = c.track.as_mut() {
            t.accuracy = None;
        }
        let (m, st) = track_with(&c, &crate::io::Silent, BranchSet::Boundary).map_err(|e| (e, 0))?;
        let newton_solves = st.onset_newton.as_ref().map(|n| n.eigen_solves).unwrap_or(0);
        // the initial scan: one factorisation per shift
        let scan_solves = {
            let mut shifts: Vec<[f64; 2]> = st.initial_scan.iter().map(|p| p.shift).collect();
            shifts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
            shifts.dedup();
            shifts.len()
        };
        let solves = st.track.eigen_solves + scan_solves + newton_solves;
        let tr = case.track.as_ref().map(|t| (t.re_start, t.re_end)).unwrap_or((0.0, 0.0));
        let (Some(on), Some(bi)) = (st.onset.clone(), st.track.onset.as_ref().map(|o| o.branch)) else {
            return Err((VelumError::NoOnset { what: format!("the sweep Re from {} to {}", tr.0, tr.1) }, solves));
        };
        let mut warnings = st.warnings.clone();
        let (vector, state, sigma, last_update_rel) = match &st.onset_newton {
            Some(n) => (n.vector.clone(), n.state.clone(), n.sigma_last, n.last_update / n.p_c.abs()),
            None => {
                warnings.push("the onset Newton failed: the onset is the sweep's interpolated zero".into());
                (st.track.onset_vector.clone(), st.track.onset_state.clone(), 0.0, f64::NAN)
            }
        };
        let criticality = st.normal_form.as_ref().map(|nf| PointCriticality {
            criticality: nf.criticality,
            l1: nf.l1,
            c1_tip: st.point_a.as_ref().map(|a| a.c1_a).unwrap_or([f64::NAN; 2]),
        });
        Ok(RootSweep {
            model: m,
            branch: bi,
            p_c: on.u_c,
            omega_c: on.omega_c,
            sigma,
            converged: on.converged,
            last_update_rel,
            newton_iterates: on.newton_iterations,
            vector,
            state,
            eigen_solves: solves,
            warnings,
            criticality,
            track: st.track,
        })
    }
}
