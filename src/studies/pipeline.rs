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
//! * The progress line of a steady continuation, [`continuation_message`]
//!   (the continuation itself, Newton at the start then natural continuation
//!   in the parameter, is [`crate::solvers::continuation::solve_and_continue`],
//!   since the models' own steady solves use it too).

#![warn(missing_docs)]

use crate::assembly::{Assembled, Want};
use crate::error::Result;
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
pub fn continuation_message(progress: &dyn Progress, target: f64) -> impl FnMut(&ContinuationStep) + '_ {
    move |s| progress.message(&format!("base state Re {:.3} of {target:.3}{}", s.parameter, if s.accepted { "" } else { " (halved)" }))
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
