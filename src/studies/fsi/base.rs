//! Steady base states of the FSI model by natural continuation in Re.
//!
//! r(q, 0; Re) = 0 is solved by Newton at Re_0 = min(1, Re) from the
//! undeformed plate in fluid at rest (Stokes-like, one or two iterations),
//! then continued to the target Re with the secant predictor and step
//! halving of [`crate::solvers::continuation`]; Q and Lambda^2 move with Re
//! along the case's path (`fsi.path`).

use crate::case::Case;
use crate::error::Result;
use crate::io::Progress;
use crate::models::channel::pressure_drop as channel_pressure_drop;
use crate::models::fsi::Fsi;
use crate::solvers::continuation::{solve_and_continue, ContinuationReport, ContinuationSettings};
use crate::solvers::linear::SymbolicFactor;
use crate::solvers::newton::NewtonSettings;
use crate::solvers::System;
use crate::studies::pipeline::continuation_message;
use serde::Serialize;
use std::time::Instant;

/// Re from which continuation starts (Stokes-like flow, one or two Newton steps).
pub const RE_START: f64 = 1.0;

/// Continuation settings used for base states up to `target`.
pub fn continuation_settings(target: f64) -> ContinuationSettings {
    ContinuationSettings {
        initial_step: (0.25 * target).max(1.0),
        min_step: 1e-4 * target.max(1.0),
        max_step: (0.5 * target).max(5.0),
        grow: 1.5,
        easy_iterations: 5,
    }
}

/// Steady base state at `re` by natural continuation from Re = min(1, re).
pub fn steady_base(m: &mut Fsi, re: f64, ns: &NewtonSettings, progress: &dyn Progress) -> Result<(Vec<f64>, ContinuationReport)> {
    let sym = SymbolicFactor::with_kind(m.pattern(), ns.lu)?;
    let re0 = RE_START.min(re);
    m.set_re(re0);
    let mut q = m.initial_state();
    let t0 = Instant::now();
    let done = solve_and_continue(m, &mut q, re0, re, &continuation_settings(re), ns, &sym, continuation_message(progress, re))?;
    let mut rep = done.merged(re0, "start");
    rep.seconds = t0.elapsed().as_secs_f64();
    Ok((q, rep))
}

/// Result of a steady FSI solve (`velum steady`).
#[derive(Debug, Clone, Serialize)]
pub struct FsiSteady {
    pub re_number: f64,
    pub tip: [f64; 2],
    pub tip_deflection: [f64; 2],
    pub continuation: ContinuationReport,
    /// Inlet-average minus outlet-average pressure (line averages of the
    /// bilinear pressure, [`crate::models::channel::pressure_drop`]).
    pub pressure_drop: f64,
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// The case's steady base state at `flow.re`.
pub fn steady(case: &Case, progress: &dyn Progress) -> Result<(Fsi, FsiSteady)> {
    let mut m = Fsi::from_case(case)?;
    let re = m.params.re;
    let ns = NewtonSettings::of(case);
    let (q, rep) = steady_base(&mut m, re, &ns, progress)?;
    let tip0 = m.tip(&m.initial_state());
    let tip = m.tip(&q);
    let raw = m.raw(0.0, &q);
    let dp = channel_pressure_drop(&m.mesh, &m.lay, &raw);
    let res = FsiSteady {
        re_number: re,
        tip,
        tip_deflection: [tip[0] - tip0[0], tip[1] - tip0[1]],
        continuation: rep,
        pressure_drop: dp,
        state: q,
    };
    Ok((m, res))
}
