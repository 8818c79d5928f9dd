//! The steps every scene's studies share, written once.
//!
//! * The opening of an eigen analysis, [`factor_and_scan`]: assemble
//!   J = dR/dq = -K and M = -dR/d(dq/dt) = C at the steady state (q, qdot = 0),
//!   the symbolic LU of the pattern, shift-invert Krylov-Schur at every shift s,
//!   (J - s M)^-1 M x = nu x with lambda = s + 1/nu, merged over the shifts
//!   ([`crate::solvers::eigen::multi_shift`]).
//! * The labelled multi-shift scan, [`labelled_scan`]: that opening, the
//!   covering radius of each shift (every eigenvalue with |lambda - s| < r_s
//!   was found, r_s the distance of the farthest converged one) and each pair
//!   labelled by the scene's own rule (structural share, mode shape).
//! * The accuracy-targeted refinement over mesh levels, [`refine_levels`]:
//!   after the coarse level's onset p_c(l0), the scene computes the onset on
//!   each finer level (Newton from the coarser one); after three levels the
//!   Richardson estimate |p(L) - p_inf| / p_inf over the three finest (h
//!   halving; the order capped at [`MAX_ORDER`], the last difference when the
//!   differences change sign), until it is below the target or `max_level`.
//! * The progress line of a steady continuation, [`continuation_message`]
//!   (the continuation itself, Newton at the start then natural continuation
//!   in the parameter, is [`crate::solvers::continuation::solve_and_continue`],
//!   since the models' own steady solves use it too).
//!
//! Shared steps that live in their own rooms, so that a new scene brings only
//! its mesh, model and case section to them: the block mesh with its
//! algebraic node update (`mesh::blocks`, `mesh::node_update`), the transient
//! around a scene's start state and record
//! ([`crate::studies::run_control`]: resume, step loop, checkpoints, the
//! [`crate::studies::run_control::StepReport`]), a pair followed along a
//! homotopy of the model ([`crate::solvers::homotopy`]), the jump check of a
//! continuation path ([`crate::analysis::jumps`]), the cantilever shape of a
//! deflection ([`crate::analysis::shapes`]) and the periodic statistics of a
//! trace ([`crate::analysis::periodic`]).

#![warn(missing_docs)]

use crate::assembly::{Assembled, Want};
use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::solvers::continuation::ContinuationStep;
use crate::solvers::eigen::{multi_shift, EigenPair, EigenSettings, MultiShift};
use crate::solvers::linear::SymbolicFactor;
use crate::system::System;
use faer::c64;
use serde::Serialize;
use std::time::Instant;

/// J and M at a state (what [`assemble_at`] assembled) and the time it took.
pub struct AtState {
    /// r, K = -J and C = M at the state.
    pub assembled: Assembled,
    /// Wall time of the assembly.
    pub assembly_seconds: f64,
}

/// Assemble `want` (J and M, or everything) at (q, qdot = 0).
pub fn assemble_at(m: &dyn System, q: &[f64], want: Want) -> Result<AtState> {
    let ta = Instant::now();
    let mut a = Assembled::default();
    m.assemble(0.0, q, &vec![0.0; q.len()], want, &mut a)?;
    Ok(AtState { assembled: a, assembly_seconds: ta.elapsed().as_secs_f64() })
}

/// An eigen opening: the merged multi-shift result and its times.
pub struct ShiftScan {
    /// The pairs of every shift, merged, and each shift's own result.
    pub ms: MultiShift,
    /// Wall time of the assembly of J and M.
    pub assembly_seconds: f64,
    /// Wall time of the shift-invert solves (after the symbolic factorisation).
    pub eigen_seconds: f64,
}

/// The multi-shift solve on matrices already assembled (`es.lu` the LU variant;
/// `conjugates` completes complex pairs by their conjugates).
pub fn scan_assembled(m: &dyn System, at: &AtState, shifts: &[c64], es: &EigenSettings, conjugates: bool) -> Result<ShiftScan> {
    let sym = SymbolicFactor::with_kind(m.pattern(), es.lu)?;
    let te = Instant::now();
    let ms = multi_shift(&sym, &at.assembled.k, &at.assembled.c, shifts, es, conjugates)?;
    Ok(ShiftScan { ms, assembly_seconds: at.assembly_seconds, eigen_seconds: te.elapsed().as_secs_f64() })
}

/// Assemble J, M at (q, 0), factor, multi-shift: the opening of every eigen analysis.
pub fn factor_and_scan(m: &dyn System, q: &[f64], shifts: &[c64], es: &EigenSettings, conjugates: bool) -> Result<ShiftScan> {
    let at = assemble_at(m, q, Want::MATRICES)?;
    scan_assembled(m, &at, shifts, es, conjugates)
}

/// What one shift found.
#[derive(Debug, Clone, Serialize)]
pub struct ShiftSummary {
    /// The shift [Re, Im].
    pub shift: [f64; 2],
    /// Pairs the shift returned.
    pub found: usize,
    /// Of those, the converged ones.
    pub converged: usize,
    /// Shift-invert returns the eigenvalues nearest the shift: every eigenvalue
    /// with |lambda - shift| < radius was found (radius = distance of the
    /// farthest converged one). The union of these discs is what the scan covers.
    pub radius: f64,
    /// Wall time of the factorisation of J - s M.
    pub lu_seconds: f64,
    /// Wall time of the Krylov-Schur iteration.
    pub arnoldi_seconds: f64,
}

/// A labelled multi-shift scan: the pairs as the scene labels them.
pub struct LabelledScan<P> {
    /// The merged pairs, labelled.
    pub pairs: Vec<P>,
    /// What each shift found.
    pub per_shift: Vec<ShiftSummary>,
    /// Wall time of the assembly of J and M.
    pub assembly_seconds: f64,
    /// Wall time of the shift-invert solves.
    pub eigen_seconds: f64,
}

/// [`factor_and_scan`] with conjugates, each shift's cover and every merged
/// pair labelled by `label`.
pub fn labelled_scan<P>(
    m: &dyn System,
    q: &[f64],
    shifts: &[c64],
    es: &EigenSettings,
    label: impl Fn(&EigenPair) -> P,
) -> Result<LabelledScan<P>> {
    let sc = factor_and_scan(m, q, shifts, es, true)?;
    let per_shift = sc
        .ms
        .per_shift
        .iter()
        .map(|r| {
            let s = c64::new(r.shift[0], r.shift[1]);
            ShiftSummary {
                shift: r.shift,
                found: r.pairs.len(),
                converged: r.pairs.iter().filter(|p| p.converged).count(),
                radius: r.pairs.iter().filter(|p| p.converged).map(|p| (p.lambda() - s).norm()).fold(0.0, f64::max),
                lu_seconds: r.lu_seconds,
                arnoldi_seconds: r.arnoldi_seconds,
            }
        })
        .collect();
    let pairs = sc.ms.pairs.iter().map(label).collect();
    Ok(LabelledScan { pairs, per_shift, assembly_seconds: sc.assembly_seconds, eigen_seconds: sc.eigen_seconds })
}

/// The progress line of a continuation step towards `target`: "base state Re 12.500 of 25.200"
/// (" (halved)" for a rejected step).
pub fn continuation_message(progress: &dyn Progress, target: f64) -> impl FnMut(&ContinuationStep, Option<&[f64]>) + '_ {
    move |s, _| progress.message(&format!("base state Re {:.3} of {target:.3}{}", s.parameter, if s.accepted { "" } else { " (halved)" }))
}

/// A progress sink that puts `prefix` before every message of `inner` (a
/// study's stage, e.g. "level 2 of at most 4: "), so a log line says where in
/// the plan a step is.
pub struct Prefixed<'a> {
    inner: &'a dyn Progress,
    prefix: String,
}

impl<'a> Prefixed<'a> {
    /// `inner` with `prefix` before its messages.
    pub fn new(inner: &'a dyn Progress, prefix: impl Into<String>) -> Self {
        Prefixed { inner, prefix: prefix.into() }
    }
}

impl Progress for Prefixed<'_> {
    fn start(&self, stage: &str, len: u64) {
        self.inner.start(stage, len)
    }
    fn inc(&self, n: u64) {
        self.inner.inc(n)
    }
    fn message(&self, msg: &str) {
        self.inner.message(&format!("{}{msg}", self.prefix))
    }
    fn finish(&self) {
        self.inner.finish()
    }
    fn interrupted(&self) -> Option<&'static str> {
        self.inner.interrupted()
    }
}

/// The largest order of convergence of an eigenvalue the Taylor-Hood Q2/Q1
/// and Q9 elements can give (h^(2k), k = 2). A larger observed order over three
/// levels is pre-asymptotic (the corner sequence's levels 0-1-2 give 5.3 for the
/// plate, while levels 1-2-3 give 3.1): the error estimate then uses this order,
/// which is the less optimistic choice, and says so.
pub const MAX_ORDER: f64 = 4.0;

/// Richardson limit with order `p` of the last two values b, c (h halving).
pub fn richardson_with(p: f64, b: f64, c: f64) -> f64 {
    c + (c - b) / (2f64.powf(p) - 1.0)
}

/// The n points of a sweep after p0 towards p1: geometric when the range spans
/// more than a factor 3 (eigenvalues scale with powers of the flow speed),
/// else even.
pub fn sweep_points(p0: f64, p1: f64, n: usize) -> Vec<f64> {
    let geometric = p1 / p0 > 3.0 || p0 / p1 > 3.0;
    (1..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            if geometric {
                p0 * (p1 / p0).powf(t)
            } else {
                p0 + (p1 - p0) * t
            }
        })
        .collect()
}

/// "level L (k of at most n): ", the progress prefix of level L of l0..=lmax.
pub fn level_prefix(level: u32, l0: u32, lmax: u32) -> String {
    format!("level {level} ({} of at most {}): ", level - l0 + 1, lmax.saturating_sub(l0) + 1)
}

/// The error estimate of [`refine_levels`].
#[derive(Debug, Clone, Copy)]
pub struct LevelEstimate {
    /// The order used (NaN: the differences changed sign; the last difference is the estimate).
    pub order: f64,
    /// The Richardson limit (the finest value when the differences changed sign).
    pub limit: f64,
    /// |p(finest) - limit| / |limit|.
    pub error: f64,
}

/// What [`refine_levels`] ends with.
#[derive(Debug, Clone)]
pub struct Refinement {
    /// The estimate over the three finest levels (None: fewer than three).
    pub estimate: Option<LevelEstimate>,
    /// The order observed over the three finest levels when they were monotone.
    pub observed: Option<f64>,
    /// The number of levels and the observed order of the last monotone triple.
    pub last_monotone: Option<(usize, f64)>,
    /// Whether the estimate is below the target.
    pub reached: bool,
    /// Why the estimate is unreliable or the target was not reached.
    pub flags: Vec<String>,
}

/// `tol` as the target of an accuracy-targeted computation (`track.accuracy`): a relative error in (0, 1).
pub fn accuracy_target(tol: f64) -> Result<f64> {
    if tol.is_finite() && tol > 0.0 && tol < 1.0 {
        Ok(tol)
    } else {
        Err(VelumError::case("track.accuracy", format!("must be a relative error in (0, 1) (got {tol})")))
    }
}

/// The case of one level of an accuracy-targeted computation: `mesh.level`
/// set, `track.accuracy` cleared (the level is computed alone), validated again.
pub fn case_at_level(case: &Case, level: u32) -> Result<Case> {
    let mut c = case.clone();
    c.mesh.level = Some(level);
    if let Some(t) = c.track.as_mut() {
        t.accuracy = None;
    }
    c.validate()?;
    Ok(c)
}

/// The accuracy-targeted refinement (module doc). `p0` is the onset on the
/// coarse level `l0`; `onset(level, progress, flags)` computes the next level's
/// onset and returns its p_c (it keeps its own level rows and state); `what`
/// names p in the flags ("Re_c", "U_c").
pub fn refine_levels(
    progress: &dyn Progress,
    [l0, lmax]: [u32; 2],
    tol: f64,
    what: &str,
    p0: f64,
    mut flags: Vec<String>,
    mut onset: impl FnMut(u32, &Prefixed, &mut Vec<String>) -> Result<f64>,
) -> Result<Refinement> {
    let (mut ps, mut lv) = (vec![p0], vec![l0]);
    let (mut estimate, mut observed, mut last_monotone) = (None, None, None);
    for level in l0 + 1..=lmax {
        if let Some(sig) = progress.interrupted() {
            flags.push(format!("interrupted by {sig} before level {level}"));
            break;
        }
        let lp = Prefixed::new(progress, level_prefix(level, l0, lmax));
        ps.push(onset(level, &lp, &mut flags)?);
        lv.push(level);
        let n = ps.len();
        if n < 3 {
            continue;
        }
        let levels = format!("levels {}-{}", lv[n - 3], lv[n - 1]);
        match crate::analysis::extrapolation::richardson(ps[n - 3], ps[n - 2], ps[n - 1]) {
            Some((p_obs, lim_obs)) => {
                observed = Some(p_obs);
                last_monotone = Some((n, p_obs));
                let (p, lim) = if p_obs > MAX_ORDER {
                    flags.push(format!(
                        "{levels}: observed order {p_obs:.2} above {MAX_ORDER} (pre-asymptotic); the error is estimated with order {MAX_ORDER}"
                    ));
                    (MAX_ORDER, richardson_with(MAX_ORDER, ps[n - 2], ps[n - 1]))
                } else {
                    (p_obs, lim_obs)
                };
                let error = (ps[n - 1] - lim).abs() / lim.abs();
                estimate = Some(LevelEstimate { order: p, limit: lim, error });
                if error < tol {
                    break;
                }
            }
            None => {
                let error = (ps[n - 1] - ps[n - 2]).abs() / ps[n - 1].abs();
                flags.push(format!(
                    "{levels}: {what} differences {:.3e}, {:.3e} not monotone; error estimated by the last difference {error:.2e}",
                    ps[n - 2] - ps[n - 3],
                    ps[n - 1] - ps[n - 2]
                ));
                estimate = Some(LevelEstimate { order: f64::NAN, limit: ps[n - 1], error });
            }
        }
    }
    let reached = estimate.is_some_and(|e| e.error < tol);
    let finest = lv.last().copied().unwrap_or(l0);
    if !reached {
        flags.push(match estimate {
            Some(e) => {
                format!("target {tol:.1e} not reached by level {finest} (track.max_level = {lmax}): estimated error {:.2e}", e.error)
            }
            None => format!("target {tol:.1e}: fewer than three levels, no error estimate (track.max_level = {lmax})"),
        });
    }
    if let Some(p) = estimate.map(|e| e.order).filter(|p| p.is_finite() && *p < 1.0) {
        flags.push(format!("observed order {p:.2} below 1: the levels may not be in the asymptotic range"));
    }
    Ok(Refinement { estimate, observed, last_monotone, reached, flags })
}
