//! Onset of flutter: the structural eigenvalues followed against Re and the
//! first sign change of sigma = Re(lambda) located directly.
//!
//! The base state is continued along the case's path (`fsi.path`: the
//! flow-speed ray moves Q and Lambda^2 with Re) from `track.re_start`; the
//! structural pairs found there (one per in-vacuo mode of `track.modes`) are
//! followed by shift-invert at the predicted eigenvalue and eigenvector
//! overlap ([`crate::solvers::track`]), and the bracket of the first sign change
//! is refined to `track.re_tol` relative.

#![warn(missing_docs)]

use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::models::fsi::Fsi;
use crate::solvers::eigen::{EigenPair, EigenSettings};
use crate::solvers::newton::NewtonSettings;
use crate::solvers::normal_form::Onset;
use crate::solvers::onset::{onset_newton, OnsetIterate, OnsetSettings, OnsetStart};
use crate::solvers::track::{track_until, TrackResult, TrackSettings};
use crate::studies::settings::OfCase;
use crate::system::System;
use serde::Serialize;
use std::time::Instant;

use super::base::{continuation_settings, steady_base};
use super::criticality::{criticality_at, FsiCriticality};
use super::eigen::{fsi_eigen, fsi_shifts, FsiPair};
pub use crate::studies::pipeline::MAX_ORDER;
use crate::studies::pipeline::{
    accuracy_target, case_at_level, level_prefix, refine_levels, richardson_with, sweep_points, Prefixed, Refinement,
};

/// Result of `velum track` for FSI.
#[derive(Debug, Clone, Serialize)]
pub struct FsiTrack {
    /// The Re of the sweep.
    pub re_values: Vec<f64>,
    /// The branches followed and the located onset.
    pub track: TrackResult,
    /// The labelled scan at the sweep's first Re the branches start from.
    pub initial_scan: Vec<FsiPair>,
    /// Wall time of the sweep and the onset.
    pub total_seconds: f64,
    /// Free unknowns of the model.
    pub unknowns: usize,
    /// The Hopf normal form at the onset (None without an onset or when it failed: see the warnings).
    pub criticality: Option<FsiCriticality>,
}

/// The case's onset search (`velum track`): its FSI model, then [`track_fsi`].
pub fn onset(case: &Case, progress: &dyn Progress) -> Result<(Fsi, FsiTrack)> {
    let mut m = Fsi::from_case(case)?;
    let r = track_fsi(&mut m, case, progress)?;
    Ok((m, r))
}

/// Sweep Re and locate the onset.
pub fn track_fsi(m: &mut Fsi, case: &Case, progress: &dyn Progress) -> Result<FsiTrack> {
    let t0 = Instant::now();
    let tr = case
        .track
        .clone()
        .ok_or_else(|| VelumError::case("track", "section [track] (re_start, re_end, steps) is required for velum track"))?;
    let ns = NewtonSettings::of(case);
    let (mut q, _) = steady_base(m, tr.re_start, &ns, progress)?;
    let shifts = fsi_shifts(m, case);
    let scan = fsi_eigen(m, &q, &shifts, &EigenSettings::of(case))?;
    // branches: the structural modes (omega > 0), one per in-vacuo mode, plus the leading fluid mode
    let mut init: Vec<(EigenPair, String)> = Vec::new();
    let mut seen = Vec::new();
    let mut structural: Vec<&FsiPair> = scan.eigenvalues.iter().filter(|p| p.converged && p.is_structural() && p.im > 1e-9).collect();
    structural.sort_by(|a, b| b.re.total_cmp(&a.re));
    for p in structural {
        let k = p.invacuo_mode.unwrap_or(0);
        if seen.contains(&k) || (!tr.modes.is_empty() && !tr.modes.contains(&k)) {
            continue;
        }
        seen.push(k);
        init.push((EigenPair { converged: true, ..p.pair.clone() }, p.label.to_string()));
    }
    if init.is_empty() {
        return Err(VelumError::solver("track", format!("no structural eigenvalue found at Re = {}; add shifts", tr.re_start)));
    }
    let n = tr.steps.max(1);
    let ps = sweep_points(tr.re_start, tr.re_end, n);
    let mut es = EigenSettings::of(case);
    es.nev = es.nev.clamp(3, 6);
    let st = TrackSettings {
        refine: tr.refine,
        eigen: es,
        p_tol: tr.re_tol,
        max_refine: 60,
        cont: continuation_settings(tr.re_end.max(tr.re_start)),
        newton: ns,
        min_overlap: 0.5,
    };
    let w = m.structure_weights();
    let mut res = track_until(m, &mut q, &ps, &init, &w, &st, |msg| progress.message(msg), &|| progress.interrupted())?;
    let criticality = sweep_criticality(m, case, &mut res, progress);
    let mut ps_all = vec![tr.re_start];
    ps_all.extend(ps);
    Ok(FsiTrack {
        re_values: ps_all,
        track: res,
        initial_scan: scan.eigenvalues,
        total_seconds: t0.elapsed().as_secs_f64(),
        unknowns: m.n_dofs(),
        criticality,
    })
}

/// The normal form at a sweep's onset (at its last Newton iterate, or the
/// bracket end of an Illinois refinement); a failure is a warning. The
/// model's Re is unchanged on return.
fn sweep_criticality(m: &mut Fsi, case: &Case, res: &mut TrackResult, progress: &dyn Progress) -> Option<FsiCriticality> {
    let on = res.onset.as_ref()?;
    let (re, omega, alpha) = match on.newton.as_ref().and_then(|h| h.last()) {
        Some(h) => (h.p, h.omega, Some(faer::c64::new(h.dsigma_dp, h.domega_dp))),
        None => (on.p_c, on.omega_c, None),
    };
    let keep = m.params.re;
    m.set_re(re);
    progress.message(&format!("normal form at Re = {re:.8}"));
    let left = if res.onset_left.is_empty() { None } else { Some(&res.onset_left[..]) };
    let r = criticality_at(m, case, &Onset { q: &res.onset_state, omega, right: &res.onset_vector, left, alpha });
    m.set_re(keep);
    match r {
        Ok(c) => Some(c),
        Err(e) => {
            res.warnings.push(format!("normal form at the onset failed: {e}"));
            None
        }
    }
}

// ---------------------------------------------------------------------------
// Accuracy-targeted onset over mesh levels.

/// The onset on one mesh level.
#[derive(Debug, Clone, Serialize)]
pub struct LevelOnset {
    /// The mesh level.
    pub level: u32,
    /// Free unknowns on it.
    pub unknowns: usize,
    /// The onset Re on it.
    pub re_c: f64,
    /// omega at the onset.
    pub omega_c: f64,
    /// Whether the onset Newton converged.
    pub converged: bool,
    /// Eigen solves on this level (the sweep's on the coarse level; one per Newton iterate on the finer).
    pub eigen_solves: usize,
    /// Wall time of the base state on this level.
    pub base_state_seconds: f64,
    /// Wall time of this level.
    pub seconds: f64,
    /// Newton iterates (sigma history) of the onset on this level.
    pub newton: Vec<OnsetIterate>,
    /// The Hopf normal form at this level's onset.
    pub criticality: Option<FsiCriticality>,
}

/// Result of the accuracy-targeted onset (`velum track` with `track.accuracy`).
#[derive(Debug, Clone, Serialize)]
pub struct AccurateOnset {
    /// The finest level's onset.
    pub re_c: f64,
    /// omega at the finest level's onset.
    pub omega_c: f64,
    /// |Re_c - Re_inf| / Re_inf with Re_inf the Richardson extrapolation over
    /// the three finest levels (observed order); None with fewer than three.
    pub error_estimate: Option<f64>,
    /// The order of convergence observed over the three finest levels.
    pub observed_order: Option<f64>,
    /// The order of the error estimate: the observed one, or [`MAX_ORDER`] when it is above.
    pub order_used: Option<f64>,
    /// Re_inf, the Richardson extrapolation of Re_c.
    pub re_c_extrapolated: Option<f64>,
    /// The Richardson extrapolation of omega_c.
    pub omega_c_extrapolated: Option<f64>,
    /// The target relative error and whether the estimate is below it.
    pub target: f64,
    /// Whether the estimate is below `target`.
    pub reached: bool,
    /// Why the estimate is unreliable or the target was not reached.
    pub flags: Vec<String>,
    /// Label of the critical branch.
    pub branch: String,
    /// In-vacuo mode nearest in shape to the critical eigenvector.
    pub shape_mode: Option<usize>,
    /// The onset on every level.
    pub levels: Vec<LevelOnset>,
    /// The normal form on the finest level, and |c1_tip(finest) - c1_tip(level below)| / |c1_tip(finest)|
    /// (the estimate of its discretisation error).
    pub criticality: Option<FsiCriticality>,
    /// |c1_tip(finest) - c1_tip(level below)| / |c1_tip(finest)|.
    pub c1_change: Option<f64>,
    /// Wall time over all levels.
    pub total_seconds: f64,
    /// The sweep of the coarse level.
    pub sweep: FsiTrack,
}

/// Richardson over the last three values of `v` (levels refined by 2):
/// (order, extrapolated value) when the differences decrease monotonically.
fn richardson_last3(v: &[f64]) -> Option<(f64, f64)> {
    let n = v.len();
    if n < 3 {
        return None;
    }
    crate::analysis::extrapolation::richardson(v[n - 3], v[n - 2], v[n - 1])
}

/// The finest level's normal form and the relative change of c1_tip from the level below.
fn level_criticality(levels: &[LevelOnset]) -> (Option<FsiCriticality>, Option<f64>) {
    let n = levels.len();
    let fin = levels.last().and_then(|l| l.criticality.clone());
    let change = match (&fin, n.checked_sub(2).and_then(|i| levels[i].criticality.as_ref())) {
        (Some(a), Some(b)) => {
            let d = (a.c1_tip[0] - b.c1_tip[0]).hypot(a.c1_tip[1] - b.c1_tip[1]);
            Some(d / a.c1_tip[0].hypot(a.c1_tip[1]).max(1e-300))
        }
        _ => None,
    };
    (fin, change)
}

/// The onset to a target accuracy: the sweep and Newton refinement on
/// `track.coarse_level`, then on each finer level the base state at the
/// coarser Re_c, the flutter pair identified by its structural share and shape
/// near the coarser eigenvalue, and Newton on sigma = 0 (a handful of eigen
/// solves); after three levels the Richardson error estimate of the finest,
/// until it is below `tol` or `track.max_level` is reached (flagged).
/// A coarse sweep without a sign change is `VelumError::NoOnset`; use
/// [`accurate_onset_or_sweep`] to keep that sweep.
pub fn accurate_onset(case: &Case, tol: f64, progress: &dyn Progress) -> Result<(Fsi, AccurateOnset)> {
    match accurate_onset_or_sweep(case, tol, progress)? {
        (m, AccurateOutcome::Onset(a)) => Ok((m, *a)),
        (_, AccurateOutcome::NoOnset { what, .. }) => Err(VelumError::NoOnset { what }),
    }
}

/// What the accuracy-targeted onset ends with.
#[derive(Debug, Clone)]
pub enum AccurateOutcome {
    /// The onset over the levels.
    Onset(Box<AccurateOnset>),
    /// The coarse sweep had no sign change (`what` names it): the sweep, for its verdict.
    NoOnset {
        /// The sweep it was (its Re range and level).
        what: String,
        /// The sweep.
        sweep: Box<FsiTrack>,
    },
}

/// [`accurate_onset`], but a coarse sweep without a sign change is a result
/// (with the coarse level's model) instead of an error, so it need not be run again.
pub fn accurate_onset_or_sweep(case: &Case, tol: f64, progress: &dyn Progress) -> Result<(Fsi, AccurateOutcome)> {
    let t0 = Instant::now();
    let tr = case.track.clone().ok_or_else(|| VelumError::case("track", "section [track] is required for velum track"))?;
    let tol = accuracy_target(tol)?;
    let (l0, lmax) = (tr.coarse_level.unwrap_or(1), tr.max_level.unwrap_or(5));
    // the sweep on the coarse level
    let lp = Prefixed::new(progress, level_prefix(l0, l0, lmax));
    lp.message("sweep");
    let c0 = case_at_level(case, l0)?;
    let tl = Instant::now();
    let mut m = Fsi::from_case(&c0)?;
    let sweep = track_fsi(&mut m, &c0, &lp)?;
    if let Some(signal) = progress.interrupted() {
        return Err(VelumError::Interrupted { signal, detail: format!("during the sweep on level {l0}") });
    }
    let Some(on) = sweep.track.onset.clone() else {
        let what = format!("the sweep Re in [{}, {}] on level {l0}", tr.re_start, tr.re_end);
        return Ok((m, AccurateOutcome::NoOnset { what, sweep: Box::new(sweep) }));
    };
    let branch = sweep.track.branches[on.branch].label.clone();
    let shape_mode = {
        let pair = EigenPair {
            re: on.sigma_at_p_c,
            im: on.omega_c,
            residual: 0.0,
            residual_rel: 0.0,
            converged: true,
            shift: [0.0, 0.0],
            vector: sweep.track.onset_vector.clone(),
        };
        super::eigen::label_pair(&m, &sweep.track.onset_state, &pair).shape_mode
    };
    let mut levels = vec![LevelOnset {
        level: l0,
        unknowns: m.n_dofs(),
        re_c: on.p_c,
        omega_c: on.omega_c,
        converged: on.converged,
        eigen_solves: sweep.track.eigen_solves,
        base_state_seconds: sweep.track.seconds_base,
        seconds: tl.elapsed().as_secs_f64(),
        newton: on.newton.clone().unwrap_or_default(),
        criticality: sweep.criticality.clone(),
    }];
    let mut lambda = faer::c64::new(0.0, on.omega_c);
    // the coarser level's base state near its Re_c (the start of the next level's Newton)
    let mut q_prev = sweep.track.onset_state.clone();
    let mut x_prev = sweep.track.onset_vector.clone();
    let ns = NewtonSettings::of(case);
    let mut es = EigenSettings::of(case);
    es.nev = es.nev.clamp(3, 6);
    let refined = refine_levels(progress, [l0, lmax], tol, "Re_c", on.p_c, Vec::new(), |level, lp, flags| {
        let tl = Instant::now();
        let prev = levels.last().cloned().ok_or_else(|| VelumError::solver("onset", "no level"))?;
        lp.message(&format!("Newton from Re = {:.6}", prev.re_c));
        let c = case_at_level(case, level)?;
        let mut mf = Fsi::from_case(&c)?;
        // base state at the coarser Re_c from the coarser state interpolated (nested meshes)
        let (mut q, rep) = super::base::steady_base_from(&mut mf, &m, &q_prev, prev.re_c, &ns, lp)?;
        let base_s = rep.seconds;
        let w = mf.structure_weights();
        let os = OnsetSettings {
            eigen: es,
            newton: ns,
            cont: continuation_settings(prev.re_c),
            p_tol: tr.re_tol.min(1e-8),
            max_iter: 12,
            min_overlap: 0.5,
        };
        let qs = q.clone();
        let select = |pairs: &[EigenPair]| -> Option<usize> {
            pairs
                .iter()
                .enumerate()
                .filter(|(_, p)| p.converged && p.im > 0.0)
                .map(|(i, p)| (i, super::eigen::label_pair(&mf, &qs, p)))
                .filter(|(_, l)| l.is_structural() && (shape_mode.is_none() || l.shape_mode == shape_mode))
                .min_by(|a, b| (a.1.lambda() - lambda).norm().total_cmp(&(b.1.lambda() - lambda).norm()))
                .map(|(i, _)| i)
        };
        // the start vector: the coarser level's eigenvector interpolated (inverse iteration from it)
        let x0 = super::base::prolongated_vector(&m, &x_prev, &mf);
        let start = OnsetStart { lambda, vector: x0, select: Some(&select), bracket: None };
        let mut mw = Fsi::from_case(&c)?;
        mw.set_re(mf.params.re);
        let r = onset_newton(&mut mw, &mut q, start, &w, &os, |s| lp.message(s))?;
        if !r.converged {
            flags.push(format!("level {level}: Newton on sigma = 0 not converged ({})", r.warnings.join("; ")));
        }
        lambda = faer::c64::new(0.0, r.omega_c);
        let criticality = match r.history.last() {
            Some(h) if r.converged => {
                progress.message(&format!("level {level}: normal form at Re = {:.8}", h.p));
                let alpha = faer::c64::new(h.dsigma_dp, h.domega_dp);
                match criticality_at(
                    &mut mw,
                    &c,
                    &Onset { q: &q, omega: h.omega, right: &r.vector, left: Some(&r.left), alpha: Some(alpha) },
                ) {
                    Ok(x) => Some(x),
                    Err(e) => {
                        flags.push(format!("level {level}: normal form failed: {e}"));
                        None
                    }
                }
            }
            _ => None,
        };
        q_prev = q;
        x_prev = r.vector.clone();
        m = mw;
        levels.push(LevelOnset {
            level,
            unknowns: m.n_dofs(),
            re_c: r.p_c,
            omega_c: r.omega_c,
            converged: r.converged,
            eigen_solves: r.eigen_solves,
            base_state_seconds: base_s,
            seconds: tl.elapsed().as_secs_f64(),
            newton: r.history,
            criticality,
        });
        Ok(r.p_c)
    })?;
    let Refinement { estimate, observed, last_monotone, reached, flags } = refined;
    let fin = levels.last().cloned().ok_or_else(|| VelumError::solver("onset", "no level"))?;
    // omega_c extrapolated with Re_c's order (its own when that is below MAX_ORDER)
    let omega_ex = last_monotone.and_then(|(n, p_obs)| {
        let ws: Vec<f64> = levels[..n].iter().map(|l| l.omega_c).collect();
        richardson_last3(&ws).map(|x| if p_obs > MAX_ORDER { richardson_with(MAX_ORDER, ws[n - 2], ws[n - 1]) } else { x.1 })
    });
    let (criticality, c1_change) = level_criticality(&levels);
    let res = AccurateOnset {
        re_c: fin.re_c,
        omega_c: fin.omega_c,
        error_estimate: estimate.map(|e| e.error),
        observed_order: observed.filter(|p| p.is_finite()),
        order_used: estimate.map(|e| e.order).filter(|p| p.is_finite()),
        re_c_extrapolated: estimate.map(|e| e.limit),
        omega_c_extrapolated: omega_ex,
        target: tol,
        reached,
        flags,
        branch,
        shape_mode,
        levels,
        criticality,
        c1_change,
        total_seconds: t0.elapsed().as_secs_f64(),
        sweep,
    };
    Ok((m, AccurateOutcome::Onset(Box::new(res))))
}
