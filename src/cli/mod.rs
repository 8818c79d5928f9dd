//! The `velum` binary's verbs. Each verb resolves the case, calls one study
//! of [`crate::studies`], writes `summary.json`, CSV tables and (on request)
//! figures and VTK files, and prints a one-line result.
//!
//! Exit codes: 0 a result; 1 a failure (Newton divergence, singular matrix,
//! I/O); 2 bad input (case file, override, arguments; a command that does not
//! apply to the case's kind); 3 a sweep without onset; 130 / 143 stopped by
//! SIGINT / SIGTERM after writing what was finished.
//!
//! Faults (docs/reliability.md): the output folder is locked for the whole
//! command ([`crate::io::lock`]: a second process on it exits 1 at once); every
//! file is written under a temporary name and renamed; a first SIGTERM or
//! SIGINT sets a flag that [`progress::Reporter`]'s `interrupted()` reports,
//! the long loops (`track`, `boundary`, `validate`) stop between steps, write
//! what they have with `"interrupted": "SIGTERM"` in summary.json, and the
//! command exits 143 / 130; a second signal ends the process at once.

pub mod args;
pub mod boundary;
pub mod progress;

mod bench;
mod check;
mod eigen;
mod plot;
mod run;
mod steady;
mod track;
mod turek_hron;
mod validate;

pub use args::{CaseArgs, Cli, Command};

use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::io::lock::{holds_no_output, OutLock};
use crate::io::{OutDir, Summary};
use crate::models::ModelInfo;
use crate::solvers::memory::MemoryEstimate;
use crate::studies::SolverInfo;
use progress::Reporter;
use serde::Serialize;
use std::path::PathBuf;

/// The case of a command and where its output goes (created only when the
/// command has something to write, so a failed run leaves no empty folder).
pub struct Job {
    pub case: Case,
    pub args: CaseArgs,
    pub out: PathBuf,
    pub progress: Reporter,
    /// The lock of a default output folder (a folder named by `--out` is
    /// locked by [`dispatch`] before the case is read).
    pub lock: Option<OutLock>,
    /// The peak-memory estimate made before the command ran ([`Job::preflight`]).
    pub memory: Option<MemoryEstimate>,
}

impl Job {
    /// Load the case (with `--set`) of a command.
    pub fn new(args: &CaseArgs, command: &str) -> Result<Self> {
        let case = Case::load(&args.case, &args.set)?;
        let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(case.name()).join(command));
        Ok(Job { case, args: args.clone(), out, progress: Reporter::new(args.quiet), lock: None, memory: None })
    }
    /// Lock the output folder `self.out` (created now) unless `--out` named
    /// it (then [`dispatch`] holds its lock): call once the folder is final.
    pub fn claim(&mut self) -> Result<()> {
        if self.args.out.is_none() && self.lock.is_none() {
            self.lock = Some(OutLock::acquire(&self.out)?);
        }
        Ok(())
    }
    /// [`Job::new`], [`Job::claim`] and [`Job::preflight`].
    pub fn claimed(args: &CaseArgs, command: &str) -> Result<Self> {
        let mut j = Self::new(args, command)?;
        j.claim()?;
        j.preflight(command, &[])?;
        Ok(j)
    }
    /// The peak-memory estimate of `command` on this case (at the finest of
    /// `levels` if given, else at the finest level the command reaches), made
    /// after a symbolic LU analysis of the model's pattern (levels above 2:
    /// extrapolated from the analyses of levels 1 and 2) and before any
    /// numeric factorisation, and checked against `--max-memory` or
    /// MemAvailable: [`VelumError::Memory`] (exit 1) when it does not fit.
    /// FSI and Turek-Hron cases only (the others are small).
    pub fn preflight(&mut self, command: &str, levels: &[u32]) -> Result<()> {
        let max = self.args.max_memory.as_deref().map(crate::solvers::memory::parse_size).transpose()?;
        let Some(mut est) = crate::studies::memory_estimate(&self.case, command, levels)? else {
            return Ok(());
        };
        let r = crate::solvers::memory::check(&mut est, max);
        self.memory = Some(est);
        r
    }
    /// Whether VTK files are asked for (--vtk or --vtk-binary).
    pub fn vtk(&self) -> bool {
        self.args.vtk || self.args.vtk_binary
    }
    /// Write a VTK grid in the format asked for (--vtk-binary: base64 arrays).
    pub fn write_vtk(&self, mut g: crate::io::vtk::UnstructuredGrid, path: &std::path::Path) -> Result<()> {
        g.format = if self.args.vtk_binary { crate::io::vtk::VtkFormat::Binary } else { crate::io::vtk::VtkFormat::Ascii };
        g.write(path)
    }
    /// The output directory (created now).
    pub fn dir(&self) -> Result<OutDir> {
        OutDir::create(&self.out)
    }
    /// The summary.json envelope with this job's case.
    pub fn summary<T: Serialize, R: Serialize>(
        &self,
        command: &str,
        model: ModelInfo,
        timings: T,
        warnings: Vec<String>,
        results: R,
    ) -> Summary<ModelInfo, SolverInfo, T, R> {
        let mut s = Summary::new(command, &self.case, &self.args.case, model, SolverInfo::of(&self.case), timings, warnings, results);
        s.interrupted = crate::io::Progress::interrupted(&self.progress);
        s.memory = self.memory.as_ref().and_then(|m| serde_json::to_value(m).ok());
        s
    }
}

/// Whether a command polls [`crate::io::Progress::interrupted`] between its
/// steps (`track`, `boundary`, `validate`, `run`): only these get the
/// SIGTERM/SIGINT flag; the others keep the default action of the signals
/// (they end at once), so that a first Ctrl-C is never ignored until the end
/// of a command that does not look at it.
pub fn polls_signals(c: &Command) -> bool {
    matches!(c, Command::Track { .. } | Command::Boundary(_) | Command::Validate { .. } | Command::Run { .. })
}

/// The output directory a command names on its command line (`--out`), if any.
fn named_out(c: &Command) -> Option<PathBuf> {
    match c {
        Command::Steady(a) | Command::Run { args: a, .. } => a.out.clone(),
        Command::Eigen { args, .. } | Command::Track { args, .. } | Command::CheckJacobian { args, .. } => args.out.clone(),
        Command::Validate { args, .. } => args.out.clone(),
        Command::Boundary(a) => a.out.clone(),
        Command::Plot { out, .. } | Command::Bench { out, .. } => Some(out.clone()),
    }
}

/// Run a parsed command line; returns the exit code of a result (0, or 3 for
/// a sweep without onset). The folder `--out` names is locked first (a second
/// process on it fails at once, [`VelumError::Busy`]). A command that fails
/// leaves no empty output folder behind (one it created and wrote nothing into
/// is removed). After a SIGTERM or SIGINT the command has written what it
/// finished and the result becomes [`VelumError::Interrupted`] (exit 143 / 130).
pub fn dispatch(cli: Cli) -> Result<i32> {
    let out = named_out(&cli.command);
    let existed = out.as_ref().is_some_and(|d| d.exists());
    let lock = match &out {
        Some(d) => Some(OutLock::acquire(d)?),
        None => None,
    };
    let r = dispatch_inner(cli);
    if let (Err(_), Some(d), false) = (&r, &out, existed) {
        if d.is_dir() && holds_no_output(d) {
            let _ = std::fs::remove_dir_all(d);
        }
    }
    drop(lock);
    match (progress::signal(), r) {
        (Some(signal), Ok(_)) | (Some(signal), Err(VelumError::NoOnset { .. })) => Err(VelumError::Interrupted {
            signal,
            detail: match &out {
                Some(d) => format!("what was finished is written in {}", d.display()),
                None => "what was finished is written in the output folder".into(),
            },
        }),
        (_, r) => r,
    }
}

fn dispatch_inner(cli: Cli) -> Result<i32> {
    match cli.command {
        Command::Steady(a) => steady::run(&Job::claimed(&a, "steady")?).map(|_| 0),
        Command::Run { args, resume } => run::run(&Job::claimed(&args, "run")?, resume),
        Command::Eigen { args, export_matrices } => eigen::run(&Job::claimed(&args, "eigen")?, export_matrices.as_deref()).map(|_| 0),
        Command::Track { args, accuracy, one_level } => {
            let mut a = args.clone();
            if let Some(t) = accuracy {
                a.set.push(format!("track.accuracy={t:e}"));
            }
            let mut job = Job::new(&a, "track")?;
            if one_level {
                if let Some(t) = job.case.track.as_mut() {
                    t.accuracy = None;
                }
            }
            job.claim()?;
            job.preflight("track", &[])?;
            track::run(&job)
        }
        Command::CheckJacobian { args, eps, tol, perturb } => check::run(&Job::claimed(&args, "check-jacobian")?, &eps, tol, perturb),
        Command::Plot { figure, out, quiet, level, set } => plot::run(&figure, &out, quiet, level, &set).map(|_| 0),
        Command::Boundary(a) => boundary::run(&a),
        Command::Validate { study, args, levels, re_values, periods, criticality } => {
            validate::run(study, &args, &levels, &re_values, periods, &criticality).map(|_| 0)
        }
        Command::Bench { quick, out, quiet, speed_accuracy, peer, levels, transient_levels, models, parts } => {
            bench::run(quick, &out, quiet, speed_accuracy, peer, levels, transient_levels, models, parts).map(|_| 0)
        }
    }
}
