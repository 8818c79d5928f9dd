//! Checkpoints and interruption of long transients.
//!
//! A run writes its state every `every_steps` steps or `every_seconds` of
//! wall time (whichever comes first; 0 disables either) through a caller's
//! sink (the CLI writes `checkpoint.json` atomically: temporary file and
//! rename). The state is the study's own [`Checkpoint`]: a header that
//! identifies the velum version and the case (FNV-1a hash of the resolved
//! case without `time.steps` and the step-solving and checkpoint settings, so
//! a resumed run may go further, or be solved differently), the
//! stepper's state (t, history, counters and the origin of the kept Newton
//! matrix, from which the identical factorisation is rebuilt) and the trace so
//! far. A run resumed from it continues to the same trace as an uninterrupted
//! one, bit for bit at a fixed step. A checkpoint of another velum version or
//! another case is refused as bad input (exit 2) before anything is written.
//!
//! When the progress sink reports a signal ([`crate::io::Progress::interrupted`])
//! the run finishes the step in hand, writes a checkpoint and returns its
//! partial result marked `interrupted`.
//!
//! `run_transient` is what every scene's transient shares around its own
//! start state and record: the resume (state, stepper, the record so far),
//! the step loop and the [`StepReport`] of the run. The step loop, `run_steps`:
//! the interruption check and its checkpoint, the step, the failed step that ends
//! the run (the state stays at the last accepted step), the study's own record
//! of each step ([`StepRecorder`]: traces, powers, snapshots) and the
//! checkpoints when due and at the end.

#![warn(missing_docs)]

use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::solvers::time::{ControlReport, StepCounts, StepPlan, StepSeconds, Stepper, StepperState};
use crate::system::System;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The checkpoint format version (bumped when the layout changes).
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Identifies what a checkpoint is a checkpoint of.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct CheckpointHeader {
    /// [`CHECKPOINT_FORMAT`] when written.
    pub format: u32,
    /// The velum version that wrote it.
    pub velum_version: String,
    /// FNV-1a of the resolved case without `time.steps`.
    pub case_hash: String,
    /// Steps done when it was written.
    pub step: usize,
}

impl CheckpointHeader {
    /// The header of a checkpoint of `case` after `step` steps.
    pub fn of(case: &Case, step: usize) -> Self {
        CheckpointHeader { format: CHECKPOINT_FORMAT, velum_version: env!("CARGO_PKG_VERSION").into(), case_hash: case_hash(case), step }
    }

    /// Refuse a checkpoint of another format, velum version or case.
    pub fn check(&self, case: &Case) -> Result<()> {
        if self.format != CHECKPOINT_FORMAT {
            return Err(VelumError::case("--resume", format!("checkpoint format {} is not this velum's {CHECKPOINT_FORMAT}", self.format)));
        }
        if self.velum_version != env!("CARGO_PKG_VERSION") {
            return Err(VelumError::case(
                "--resume",
                format!("checkpoint written by velum {}, this is velum {}", self.velum_version, env!("CARGO_PKG_VERSION")),
            ));
        }
        let h = case_hash(case);
        if self.case_hash != h {
            return Err(VelumError::case(
                "--resume",
                format!("checkpoint is of another case (hash {}, this case {h}); only time.steps and the step-solving and checkpoint settings may change on a resume", self.case_hash),
            ));
        }
        Ok(())
    }
}

/// FNV-1a (64 bit) of the resolved case's JSON with `time.steps` zeroed and
/// the settings that decide only how steps are solved and saved (Newton
/// variant and tolerance, refactor rate, splits, checkpoint intervals) reset:
/// a resume may change those.
pub fn case_hash(case: &Case) -> String {
    let mut c = case.clone();
    c.time.steps = 0;
    let d = crate::case::TimeSection::default();
    c.time.newton = d.newton;
    c.time.newton_tol = None;
    c.time.refactor_rate = d.refactor_rate;
    c.time.max_splits = d.max_splits;
    c.time.predictor = d.predictor;
    c.time.anderson = d.anderson;
    c.time.checkpoint_every = 0;
    c.time.checkpoint_seconds = d.checkpoint_seconds;
    let s = serde_json::to_string(&c).unwrap_or_default();
    format!("{:016x}", crate::studies::boundary::fnv1a(s.as_bytes()))
}

/// A study's checkpoint: header, stepper, state and the study's own payload.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint<T> {
    /// What it is a checkpoint of.
    pub header: CheckpointHeader,
    /// The time stepper's state (t, history, counters, kept matrix's origin).
    pub stepper: StepperState,
    /// The state q at the checkpoint.
    pub q: Vec<f64>,
    /// The study's own record so far (its trace).
    pub payload: T,
}

/// Where checkpoints go and when (the caller decides the file; the study only
/// hands over bytes).
#[derive(Default)]
pub struct RunControl<'a> {
    /// A checkpoint every this many steps (0: none by count).
    pub every_steps: usize,
    /// A checkpoint every this many seconds of wall time (0: none by time).
    pub every_seconds: f64,
    /// Receives each checkpoint as JSON bytes.
    pub sink: Option<&'a (dyn Fn(&[u8]) -> Result<()> + Sync)>,
    /// A checkpoint to continue from (JSON bytes of the study's type).
    pub resume: Option<Vec<u8>>,
}

impl RunControl<'_> {
    /// Parse the resume checkpoint (if any) as the study's type and check it against the case.
    pub fn resume_as<T: for<'de> Deserialize<'de>>(&self, case: &Case) -> Result<Option<Checkpoint<T>>> {
        let Some(b) = &self.resume else { return Ok(None) };
        let c: Checkpoint<T> =
            serde_json::from_slice(b).map_err(|e| VelumError::case("--resume", format!("not a checkpoint of this kind of run: {e}")))?;
        c.header.check(case)?;
        Ok(Some(c))
    }
}

/// Decides when the next checkpoint is due.
pub struct CheckpointClock {
    every_steps: usize,
    every_seconds: f64,
    last: Instant,
    /// Checkpoints handed to the sink so far.
    pub written: usize,
}

impl CheckpointClock {
    /// The clock of `c`'s intervals, started now.
    pub fn new(c: &RunControl) -> Self {
        CheckpointClock { every_steps: c.every_steps, every_seconds: c.every_seconds, last: Instant::now(), written: 0 }
    }
    /// Whether a checkpoint is due after step `i`.
    pub fn due(&self, i: usize) -> bool {
        (self.every_steps > 0 && i.is_multiple_of(self.every_steps))
            || (self.every_seconds > 0.0 && self.last.elapsed().as_secs_f64() >= self.every_seconds)
    }
    /// Hand a checkpoint to the sink (if there is one) and restart the clock.
    pub fn write<T: Serialize>(&mut self, c: &RunControl, ck: &Checkpoint<T>) -> Result<()> {
        if let Some(sink) = c.sink {
            let bytes = serde_json::to_vec(ck).map_err(|e| VelumError::solver("checkpoint", e.to_string()))?;
            sink(&bytes)?;
            self.written += 1;
        }
        self.last = Instant::now();
        Ok(())
    }
}

/// What a study records of its run, step by step ([`run_steps`]).
pub(crate) trait StepRecorder {
    /// What a checkpoint holds besides the stepper and the state.
    type Payload: Serialize;
    /// Before a step from the state `q`.
    fn before(&mut self, _stepper: &Stepper, _q: &[f64]) {}
    /// After step `i` from `qn` to `q` (at `stepper.t`); `last`: the run's last step.
    fn after(&mut self, i: usize, q: &[f64], qn: &[f64], stepper: &Stepper, last: bool) -> Result<()>;
    /// The checkpoint payload now.
    fn payload(&self) -> Self::Payload;
}

/// How the step loop of [`run_steps`] ended.
#[derive(Debug, Clone, Default)]
pub(crate) struct StepLoop {
    /// The last step completed.
    pub steps_done: usize,
    /// Why the run ended before its plan: a failed step or a signal.
    pub stopped: Option<String>,
    /// The signal that stopped the run (a checkpoint was written).
    pub interrupted: Option<&'static str>,
}

/// The steps of `plan` from step `start` (module doc); `time(t)` writes a
/// stepper time for the messages.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_steps<R: StepRecorder>(
    sys: &dyn System,
    stepper: &mut Stepper,
    q: &mut Vec<f64>,
    (plan, start): (&StepPlan, usize),
    (case, control, clock): (&Case, &RunControl, &mut CheckpointClock),
    progress: &dyn Progress,
    time: impl Fn(f64) -> String,
    rec: &mut R,
) -> Result<StepLoop> {
    let checkpoint = |i: usize, q: &[f64], stepper: &Stepper, rec: &R| Checkpoint {
        header: CheckpointHeader::of(case, i),
        stepper: stepper.state(),
        q: q.to_vec(),
        payload: rec.payload(),
    };
    let mut out = StepLoop { steps_done: start, ..Default::default() };
    let mut i = start;
    while !plan.finished(i, stepper.t) {
        i += 1;
        if let Some(sig) = progress.interrupted() {
            out.interrupted = Some(sig);
            out.stopped = Some(format!("interrupted by {sig} after {} steps (t = {})", i - 1, time(stepper.t)));
            clock.write(control, &checkpoint(i - 1, q, stepper, rec))?;
            break;
        }
        let qn = q.clone();
        rec.before(stepper, q);
        if let Err(e) = stepper.advance(sys, q, plan) {
            *q = qn;
            out.stopped = Some(format!("step {i} (t = {}) failed: {e}", time(stepper.t + stepper.dt)));
            break;
        }
        out.steps_done = i;
        let last = plan.finished(i, stepper.t);
        rec.after(i, q, &qn, stepper, last)?;
        if clock.due(i) || last {
            clock.write(control, &checkpoint(i, q, stepper, rec))?;
        }
        progress.inc(1);
    }
    Ok(out)
}

/// How a run's steps went and what they cost: the part of every scene's run
/// summary that `run_transient` decides (the summaries dereference to it).
#[derive(Debug, Clone, Serialize)]
pub struct StepReport {
    /// Steps completed (< steps if a step failed: see `stopped_early`).
    pub steps_done: usize,
    /// Why the run ended before its plan: a failed step or a signal.
    pub stopped_early: Option<String>,
    /// The signal that stopped the run (a checkpoint was written), if any.
    pub interrupted: Option<&'static str>,
    /// The step the run was resumed from (`--resume`), if any.
    pub resumed_from_step: Option<usize>,
    /// Checkpoints written.
    pub checkpoints_written: usize,
    /// Newton iterations per step.
    pub newton_iterations_mean: f64,
    /// Assemblies, factorisations and solves of the run.
    pub counts: StepCounts,
    /// The error-controlled steps (`time.tol`; step sizes in the case's time unit), if any.
    pub error_control: Option<ControlReport>,
    /// Wall time of the steps by part: residual assemblies, Jacobian
    /// assemblies, factorisations, solves (this process; s).
    pub step_seconds: StepSeconds,
    /// The last step that had to be split into substeps, and why.
    pub last_split: Option<String>,
    /// Wall time of the step loop per step this process took.
    pub seconds_per_step: f64,
}

/// The transient of `sys` from `q` with `stepper` at its start: the resume
/// from `resume` (the state, the stepper and, through `restore`, the record so
/// far; the progress advanced to its step), the steps of `plan` ([`run_steps`])
/// and their [`StepReport`]. `ts`: the case's time unit in stepper time (the
/// error control's step sizes are reported in it); `time(t)` writes a stepper time.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_transient<R: StepRecorder>(
    sys: &dyn System,
    stepper: &mut Stepper,
    q: &mut Vec<f64>,
    plan: &StepPlan,
    (case, control, resume): (&Case, &RunControl, Option<Checkpoint<R::Payload>>),
    progress: &dyn Progress,
    (ts, time): (f64, impl Fn(f64) -> String),
    rec: &mut R,
    restore: impl FnOnce(&mut R, R::Payload),
) -> Result<StepReport> {
    let resumed_from_step = resume.as_ref().map(|c| c.header.step);
    let mut start = 0;
    if let Some(c) = resume {
        if c.q.len() != q.len() {
            return Err(VelumError::case("--resume", "the checkpoint's state does not have this mesh's number of unknowns"));
        }
        stepper.restore(sys, c.stepper)?;
        *q = c.q;
        restore(rec, c.payload);
        start = c.header.step;
        progress.inc(start as u64);
    }
    let mut clock = CheckpointClock::new(control);
    let t0 = Instant::now();
    let done = run_steps(sys, stepper, q, (plan, start), (case, control, &mut clock), progress, time, rec)?;
    let steps_run = done.steps_done - resumed_from_step.unwrap_or(0);
    Ok(StepReport {
        steps_done: done.steps_done,
        stopped_early: done.stopped,
        interrupted: done.interrupted,
        resumed_from_step,
        checkpoints_written: clock.written,
        newton_iterations_mean: stepper.total_newton_iterations as f64 / done.steps_done.max(1) as f64,
        counts: stepper.counts,
        error_control: plan.control.map(|e| ControlReport::new(sys, &stepper.control, e.tol, stepper.t, ts)),
        step_seconds: stepper.seconds,
        last_split: stepper.last_split_reason.clone(),
        seconds_per_step: t0.elapsed().as_secs_f64() / steps_run.max(1) as f64,
    })
}
