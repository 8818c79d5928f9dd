//! Soft or hard flutter in the time domain (`velum validate criticality`):
//! transients near an FSI onset against the Hopf normal form computed there
//! ([`crate::studies::fsi::criticality`]).
//!
//! With the tip amplitude A (transverse tip displacement, in H) the normal
//! form reads
//!
//!   dA/dt = A (sigma + Re c1_tip A^2),   omega = omega_c + Im alpha (Re - Re_c) + Im c1_tip A^2,
//!   sigma = Re alpha (Re - Re_c),
//!
//! so a cycle exists where A_*^2 = -sigma / Re c1_tip = k (Re - Re_c),
//! k = `tip_amplitude_sq_per_re`: past the onset and stable when Re c1_tip < 0
//! (supercritical, soft), before it and unstable when Re c1_tip > 0
//! (subcritical, hard: hysteresis). The study finds the onset on the case's
//! level (one level, no accuracy target), then integrates from the base state
//! plus the eigenvector scaled to a given tip amplitude (midpoint rule unless
//! the case says otherwise, dt = T_c / `steps_per_period`):
//!
//! 1. at Re_c from 0.4 A_ref (A_ref = sqrt(|k| delta Re_c)): the envelope's
//!    d ln A/dt against A^2 ([`crate::analysis::envelope`]) is a line through
//!    0 with slope Re c1_tip, and omega against A^2 has slope Im c1_tip
//!    (its error measured against |c1_tip|, since Im c1_tip may be small);
//! 2. at Re_b = Re_c + sign(k) d Re_c for d in {delta, 2 delta}, where the
//!    cycle exists, from f A_*(Re_b) for each f of `factors` (below and above
//!    the cycle): the union of the envelopes at Re_b gives the line
//!    d ln A/dt = a + b A^2 and the measured cycle A_m^2 = -a/b. Subcritical:
//!    the start below the cycle decays and the one above grows (hysteresis),
//!    A_m within 15 % of A_*; supercritical: both converge to the cycle and
//!    A_m^2 / (Re_b - Re_c) within 10 % of k at the closest Re_b.
//!
//! Each check carries its measured and predicted value, relative error,
//! tolerance and verdict; the verdict counts those at Re_c and at the closest
//! cycle point (the criteria); the runs at 2 delta show how far the
//! cubic truncation reaches (quintic terms grow like A^4), and
//! k_0 = 2 k(delta) - k(2 delta), the measured k extrapolated to the onset,
//! removes the O(Re - Re_c) change of the coefficients. A near-degenerate
//! normal form (the cubic not decisive) is refused before any transient is run.

use crate::analysis::envelope::{envelope, line_against_a2, EnvelopePoint, Line};
use crate::case::{Case, FsiStart};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::solvers::normal_form::Criticality;
use crate::studies::fsi::{run_fsi_with, track_fsi, FsiCriticality, SnapshotPlan};
use crate::studies::pipeline::Prefixed;
use crate::studies::validation::CaseSource;
use crate::system::System;
use serde::Serialize;
use std::time::Instant;

/// What the time-domain check runs.
#[derive(Debug, Clone, Serialize)]
pub struct CriticalitySettings {
    /// |Re_b - Re_c| / Re_c of the closest cycle runs (the second is at twice it).
    pub delta: f64,
    /// Starts of the cycle runs as multiples of the predicted cycle amplitude.
    pub factors: Vec<f64>,
    /// Start of the run at Re_c as a multiple of A_ref = sqrt(|k| delta Re_c).
    pub onset_start: f64,
    /// Length of the run at Re_c and of each cycle run, in periods 2 pi / omega_c.
    pub onset_periods: f64,
    pub cycle_periods: f64,
    /// Time steps per period.
    pub steps_per_period: f64,
    /// Half cycles skipped at the start of each envelope (the start relaxing onto the centre manifold), in periods.
    pub skip_periods: f64,
}

impl Default for CriticalitySettings {
    fn default() -> Self {
        CriticalitySettings {
            delta: 0.01,
            factors: vec![0.85, 1.15],
            onset_start: 0.4,
            onset_periods: 200.0,
            cycle_periods: 100.0,
            steps_per_period: 75.0,
            skip_periods: 5.0,
        }
    }
}

impl CriticalitySettings {
    fn validate(&self) -> Result<()> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(self.delta) && self.delta < 0.5) {
            return Err(VelumError::case("criticality.delta", format!("must be in (0, 0.5), got {}", self.delta)));
        }
        if self.factors.is_empty() || self.factors.iter().any(|&f| !pos(f)) {
            return Err(VelumError::case("criticality.factors", "must be positive multiples of the cycle amplitude"));
        }
        for (name, x) in [
            ("onset_start", self.onset_start),
            ("onset_periods", self.onset_periods),
            ("cycle_periods", self.cycle_periods),
            ("steps_per_period", self.steps_per_period),
        ] {
            if !pos(x) {
                return Err(VelumError::case(format!("criticality.{name}"), format!("must be positive and finite, got {x}")));
            }
        }
        if !(self.skip_periods.is_finite() && self.skip_periods >= 0.0) {
            return Err(VelumError::case("criticality.skip_periods", "must be >= 0"));
        }
        Ok(())
    }
}

/// One transient of the check.
#[derive(Debug, Clone, Serialize)]
pub struct CriticalityRun {
    /// "onset" (at Re_c) or "cycle" (where the cycle exists).
    pub role: &'static str,
    pub re: f64,
    /// Requested start: tip amplitude of the eigenvector added to the base state.
    pub start: f64,
    pub dt: f64,
    pub steps: usize,
    pub steps_done: usize,
    pub stopped_early: Option<String>,
    /// Envelope amplitude after the skipped start-up, and at the end.
    pub first_amplitude: Option<f64>,
    pub last_amplitude: Option<f64>,
    /// "grows" or "decays" (last against first amplitude).
    pub outcome: &'static str,
    /// Whether `outcome` holds: a run to its end, or one that stopped early after its
    /// envelope had spanned 10 periods and changed by 5 %.
    pub decided: bool,
    /// d ln A/dt = intercept + slope A^2 and omega = intercept + slope A^2 over this run's envelope.
    pub growth_line: Option<Line>,
    pub omega_line: Option<Line>,
    #[serde(skip)]
    pub envelope: Vec<EnvelopePoint>,
    pub seconds: f64,
}

/// One checked prediction.
#[derive(Debug, Clone, Serialize)]
pub struct CriticalityCheckRow {
    pub name: String,
    pub measured: Option<f64>,
    pub predicted: f64,
    pub relative_error: Option<f64>,
    pub tolerance: f64,
    pub pass: bool,
    /// Part of the verdict (the checks at Re_c and at the closest cycle point); the others
    /// (at 2 delta) show how far the cubic normal form reaches.
    pub required: bool,
}

/// The cycle measured at one Re_b from the union of its runs' envelopes.
#[derive(Debug, Clone, Serialize)]
pub struct CycleAt {
    pub re: f64,
    /// Predicted sigma = Re alpha (Re - Re_c) and cycle amplitude A_*.
    pub sigma_predicted: f64,
    pub amplitude_predicted: f64,
    /// Measured: the line's intercept (sigma) and slope, and A_m = sqrt(-a/b).
    pub sigma_measured: Option<f64>,
    pub slope_measured: Option<f64>,
    pub amplitude_measured: Option<f64>,
    /// Subcritical: the start below decays and the one above grows; supercritical: both approach the cycle.
    pub behaviour_as_predicted: bool,
}

/// The result of `velum validate criticality`.
#[derive(Debug, Clone, Serialize)]
pub struct CriticalityCheck {
    pub level: Option<u32>,
    pub unknowns: usize,
    pub re_c: f64,
    pub omega_c: f64,
    pub normal_form: FsiCriticality,
    pub settings: CriticalitySettings,
    pub runs: Vec<CriticalityRun>,
    pub cycles: Vec<CycleAt>,
    pub checks: Vec<CriticalityCheckRow>,
    /// "subcritical: hysteresis shown, ..." or what failed.
    pub verdict: String,
    pub all_pass: bool,
    pub total_seconds: f64,
}

/// A required check of `measured` against `predicted`, its error relative to `scale`.
fn check_against(name: String, measured: Option<f64>, predicted: f64, scale: f64, tolerance: f64) -> CriticalityCheckRow {
    let relative_error = measured.map(|m| (m - predicted) / scale.max(1e-300));
    let pass = relative_error.is_some_and(|e| e.abs() <= tolerance);
    CriticalityCheckRow { name, measured, predicted, relative_error, tolerance, pass, required: true }
}

/// [`check_against`] relative to the prediction itself.
fn check(name: String, measured: Option<f64>, predicted: f64, tolerance: f64) -> CriticalityCheckRow {
    check_against(name, measured, predicted, predicted.abs(), tolerance)
}

/// The transient of one run and its envelope.
#[allow(clippy::too_many_arguments)]
fn transient(
    src: &dyn CaseSource,
    sets: &[String],
    role: &'static str,
    re: f64,
    start: f64,
    dt: f64,
    steps: usize,
    (skip, period): (f64, f64),
    progress: &dyn Progress,
) -> Result<CriticalityRun> {
    let t0 = Instant::now();
    let mut all = sets.to_vec();
    all.extend([
        format!("flow.re={re}"),
        "fsi.start=\"base_eigenvector\"".into(),
        format!("fsi.perturbation={start}"),
        format!("time.dt={dt}"),
        format!("time.steps={steps}"),
    ]);
    let c = src.load(&all)?;
    debug_assert_eq!(c.fsi.as_ref().map(|f| f.start), Some(FsiStart::BaseEigenvector));
    let mut m = crate::models::fsi::Fsi::from_case(&c)?;
    let label = format!("{role} run, Re {re:.6}, start {start:.4}: ");
    let r = run_fsi_with(&mut m, &c, &Prefixed::new(progress, label.clone()), SnapshotPlan::default())?;
    if let Some(signal) = r.interrupted {
        return Err(VelumError::Interrupted { signal, detail: format!("during the {}", label.trim_end_matches(": ")) });
    }
    // a run that stopped early (the step failed at large amplitude) keeps its trace up to
    // two periods before the failure, where the last steps can no longer disturb the envelope
    let t_keep = match r.stopped_early {
        Some(_) => r.trace.rows.last().map(|x| x.t - 2.0 * period).unwrap_or(0.0),
        None => f64::INFINITY,
    };
    let rows: Vec<_> = r.trace.rows.iter().filter(|x| x.t <= t_keep).collect();
    let t: Vec<f64> = rows.iter().map(|x| x.t).collect();
    let y: Vec<f64> = rows.iter().map(|x| x.tip_y).collect();
    let env = envelope(&t, &y, skip);
    let (first, last) = (env.first().map(|p| p.amplitude), env.last().map(|p| p.amplitude));
    let lines = line_against_a2(&env, 0.0, f64::INFINITY);
    // the fate is known when the envelope spans 10 periods and A changed by 5 % over it
    let span = env.last().zip(env.first()).map(|(b, a)| b.t - a.t).unwrap_or(0.0);
    let decided = span >= 10.0 * period && first.zip(last).is_some_and(|(a, b)| (b / a - 1.0).abs() >= 0.05);
    Ok(CriticalityRun {
        role,
        re,
        start,
        dt,
        steps,
        steps_done: r.steps_done,
        stopped_early: r.stopped_early.clone(),
        first_amplitude: first,
        last_amplitude: last,
        outcome: match (first, last) {
            (Some(a), Some(b)) if b > a => "grows",
            _ => "decays",
        },
        decided: r.stopped_early.is_none() || decided,
        growth_line: lines.map(|l| l.0),
        omega_line: lines.map(|l| l.1),
        envelope: env,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The onset on the case's level and the transients that check its normal form (module doc).
pub fn criticality_check(
    src: &dyn CaseSource,
    sets: &[String],
    st: &CriticalitySettings,
    progress: &dyn Progress,
) -> Result<CriticalityCheck> {
    let t0 = Instant::now();
    st.validate()?;
    let mut case: Case = src.load(sets)?;
    if let Some(t) = case.track.as_mut() {
        t.accuracy = None;
    }
    let level = case.mesh.level;
    let mut m = crate::models::fsi::Fsi::from_case(&case)?;
    let tr = track_fsi(&mut m, &case, &Prefixed::new(progress, "onset: "))?;
    let onset =
        tr.track.onset.as_ref().ok_or_else(|| {
            VelumError::solver("criticality", format!("no onset in the case's sweep on level {level:?}: nothing to check"))
        })?;
    let (re_c, omega_c) = (onset.p_c, onset.omega_c.abs());
    let nf = tr
        .criticality
        .clone()
        .ok_or_else(|| VelumError::solver("criticality", "the normal form at the onset failed (see the track warnings)"))?;
    let k =
        match (nf.criticality, nf.tip_amplitude_sq_per_re) {
            (Criticality::Supercritical | Criticality::Subcritical, Some(k)) if k.is_finite() && k != 0.0 => k,
            _ => {
                return Err(VelumError::solver(
                    "criticality",
                    format!(
                    "the cubic normal form is not decisive at Re_c = {re_c:.6} (c1_tip = {:.3e}{:+.3e}i, {}): no cycle amplitude to check",
                    nf.c1_tip[0], nf.c1_tip[1], nf.normal_form.derivative_note()
                ),
                ))
            }
        };
    let super_ = nf.criticality == Criticality::Supercritical;
    let (c1r, c1i) = (nf.c1_tip[0], nf.c1_tip[1]);
    let period = 2.0 * std::f64::consts::PI / omega_c;
    let dt = period / st.steps_per_period;
    let skip = st.skip_periods * period;
    let steps_of = |periods: f64| (periods * st.steps_per_period).ceil() as usize;
    progress.message(&format!(
        "onset Re_c = {re_c:.6}, omega_c = {omega_c:.6}, {}: c1_tip = {c1r:.4}{c1i:+.4}i, A^2/(Re - Re_c) = {k:.4}; dt = {dt:.5} (T/{})",
        nf.criticality.as_str(),
        st.steps_per_period
    ));
    let deltas = [st.delta, 2.0 * st.delta];
    let n_runs = 1 + deltas.len() * st.factors.len();
    let mut runs = Vec::new();
    let mut checks = Vec::new();
    // 1. at the onset: the envelope's slopes
    let a_ref = (k.abs() * st.delta * re_c).sqrt();
    let p1 = Prefixed::new(progress, format!("run 1/{n_runs}: "));
    let r0 = transient(src, sets, "onset", re_c, st.onset_start * a_ref, dt, steps_of(st.onset_periods), (skip, period), &p1)?;
    progress.message(&format!(
        "run 1/{n_runs} at Re_c: A {:?} -> {:?}, d ln A/dt = {:?}",
        r0.first_amplitude,
        r0.last_amplitude,
        r0.growth_line.map(|l| (l.intercept, l.slope))
    ));
    checks.push(check("d ln A/dt against A^2 at Re_c: slope (Re c1_tip)".into(), r0.growth_line.map(|l| l.slope), c1r, 0.10));
    // relative to |c1_tip|: Im c1_tip can be small beside Re c1_tip (the 2-d plate: 0.027 against 0.44)
    checks.push(check_against(
        "omega against A^2 at Re_c: slope (Im c1_tip; error relative to |c1_tip|)".into(),
        r0.omega_line.map(|l| l.slope),
        c1i,
        c1r.hypot(c1i),
        0.10,
    ));
    // the growth at A -> 0 vanishes at Re_c: against the cubic term at the run's amplitudes
    let a2 = r0.first_amplitude.unwrap_or(0.0).powi(2);
    checks.push(check_against(
        "d ln A/dt at A -> 0 at Re_c, relative to |Re c1_tip| A_first^2".into(),
        r0.growth_line.map(|l| l.intercept),
        0.0,
        c1r.abs() * a2,
        0.10,
    ));
    runs.push(r0);
    // 2. where the cycle exists
    let mut cycles = Vec::new();
    let mut i_run = 1;
    for (i_d, &d) in deltas.iter().enumerate() {
        let required = i_d == 0;
        let re_b = re_c + k.signum() * d * re_c;
        let sigma = nf.alpha[0] * (re_b - re_c);
        let a_star = (k * (re_b - re_c)).sqrt();
        let mut here: Vec<CriticalityRun> = Vec::new();
        for &f in &st.factors {
            i_run += 1;
            let p = Prefixed::new(progress, format!("run {i_run}/{n_runs}: "));
            let r = transient(src, sets, "cycle", re_b, f * a_star, dt, steps_of(st.cycle_periods), (skip, period), &p)?;
            progress.message(&format!(
                "run {i_run}/{n_runs}: Re {re_b:.6}, start {:.4} ({f} x the predicted cycle {a_star:.4}): A {:?} -> {:?}, {}",
                f * a_star,
                r.first_amplitude,
                r.last_amplitude,
                r.outcome
            ));
            here.push(r);
        }
        let union: Vec<EnvelopePoint> = here.iter().filter(|r| r.decided).flat_map(|r| r.envelope.iter().copied()).collect();
        let line = line_against_a2(&union, 0.0, f64::INFINITY).map(|l| l.0);
        let a_m = line.and_then(|l| {
            let a2 = -l.intercept / l.slope;
            (a2 > 0.0).then(|| a2.sqrt())
        });
        // below the cycle: factor < 1; above: factor > 1
        let behaviour = here.iter().zip(&st.factors).all(|(r, &f)| {
            let below = f < 1.0;
            match (super_, below) {
                (false, true) | (true, false) => r.outcome == "decays",
                (false, false) | (true, true) => r.outcome == "grows",
            }
        }) && here.iter().all(|r| r.decided);
        let name_b = format!("{:+.1} %", 100.0 * (re_b - re_c) / re_c);
        let mut c = if super_ {
            check(format!("A_sat^2 / (Re - Re_c) at Re_c {name_b} (k)"), a_m.map(|a| a * a / (re_b - re_c)), k, 0.10)
        } else {
            check(format!("unstable cycle amplitude at Re_c {name_b}"), a_m, a_star, 0.15)
        };
        c.required = required;
        checks.push(c);
        checks.push(CriticalityCheckRow {
            name: format!(
                "{} at Re_c {name_b}",
                if super_ { "starts below and above approach the cycle" } else { "hysteresis: start below decays, above grows" }
            ),
            measured: Some(if behaviour { 1.0 } else { 0.0 }),
            predicted: 1.0,
            relative_error: None,
            tolerance: 0.0,
            pass: behaviour,
            required,
        });
        cycles.push(CycleAt {
            re: re_b,
            sigma_predicted: sigma,
            amplitude_predicted: a_star,
            sigma_measured: line.map(|l| l.intercept),
            slope_measured: line.map(|l| l.slope),
            amplitude_measured: a_m,
            behaviour_as_predicted: behaviour,
        });
        runs.extend(here);
    }
    // k measured at d and 2 d, linearly extrapolated to the onset (k depends on Re at O(Re - Re_c))
    let k_of = |c: &CycleAt| c.amplitude_measured.map(|a| a * a / (c.re - re_c));
    if let [c1, c2] = &cycles[..] {
        let k0 = k_of(c1).zip(k_of(c2)).map(|(a, b)| 2.0 * a - b);
        let mut c = check("A^2 / (Re - Re_c) of the cycle extrapolated to Re_c from both points (k)".into(), k0, k, 0.10);
        c.required = false;
        checks.push(c);
    }
    let req: Vec<&CriticalityCheckRow> = checks.iter().filter(|c| c.required).collect();
    let all_pass = req.iter().all(|c| c.pass);
    let failed: Vec<&str> = req.iter().filter(|c| !c.pass).map(|c| c.name.as_str()).collect();
    let further: Vec<String> = checks
        .iter()
        .filter(|c| !c.required)
        .map(|c| match c.relative_error {
            Some(e) => format!("{} {:+.1} %", c.name, 100.0 * e),
            None => format!("{}: {}", c.name, if c.pass { "yes" } else { "no" }),
        })
        .collect();
    let verdict = format!(
        "{}: {} of {} checks pass{}; beyond the closest point (how far the cubic normal form reaches): {}",
        nf.criticality.as_str(),
        req.len() - failed.len(),
        req.len(),
        if failed.is_empty() { String::new() } else { format!(" (failed: {})", failed.join("; ")) },
        further.join(", ")
    );
    Ok(CriticalityCheck {
        level,
        unknowns: m.n_dofs(),
        re_c,
        omega_c,
        normal_form: nf,
        settings: st.clone(),
        runs,
        cycles,
        checks,
        verdict,
        all_pass,
        total_seconds: t0.elapsed().as_secs_f64(),
    })
}
