//! Typed errors of velum.
//!
//! Every fallible operation returns `Result<T, VelumError>`. Case-file problems
//! (`VelumError::Case`) name the offending field and the reason and make the CLI
//! exit with code 2; numerical failures (`Solver`, `NotConverged`, `Singular`)
//! and I/O exit with code 1; a command asked of a kind it does not apply to
//! (`Unsupported`) is an input error, code 2. Nothing in the library panics on
//! bad input.

use std::path::PathBuf;

/// All errors velum can report.
#[derive(Debug, thiserror::Error)]
pub enum VelumError {
    /// A case file or a `--set` override is malformed or non-physical.
    #[error("case error in `{field}`: {reason}")]
    Case { field: String, reason: String },

    /// The case file could not be read.
    #[error("cannot read case file {path}: {source}")]
    CaseFile { path: PathBuf, source: std::io::Error },

    /// Reading or writing an output file failed.
    #[error("I/O error on {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },

    /// The command does not apply to problems of this kind (input error).
    #[error("command `{command}` is not available for problems of kind {kind}")]
    Unsupported { command: String, kind: String },

    /// A sweep held no onset (sigma of one sign throughout): exit code 3.
    #[error("no onset in {what}")]
    NoOnset { what: String },

    /// A nonlinear or linear iteration did not converge.
    #[error("{what} did not converge: {detail}")]
    NotConverged { what: String, detail: String },

    /// A factorisation met a (numerically) singular matrix.
    #[error("singular matrix in {what}: {detail}")]
    Singular { what: String, detail: String },

    /// Any other solver failure (bad sizes, invalid state, ...).
    #[error("solver error in {what}: {detail}")]
    Solver { what: String, detail: String },

    /// Figure output failed.
    #[error("plot error in {what}: {detail}")]
    Plot { what: String, detail: String },

    /// Another process holds the output folder's lock (one writer per `--out`).
    #[error("output folder {} is in use by another velum process (pid {}): one writer per folder; wait for it to end or give another --out", dir.display(), pid.map(|p| p.to_string()).unwrap_or_else(|| "unknown".into()))]
    Busy { dir: PathBuf, pid: Option<u32> },

    /// The estimated peak memory of a command exceeds the memory available
    /// (or `--max-memory`): refused before the large allocations.
    #[error("not enough memory: {what} needs about {estimate_mib:.0} MiB (estimated peak), the limit is {limit_mib:.0} MiB ({limit_source}); use a coarser mesh.level or raise --max-memory")]
    Memory { what: String, estimate_mib: f64, limit_mib: f64, limit_source: String },

    /// A signal (`SIGTERM`, `SIGINT`) asked the computation to stop; what was
    /// finished has been kept. Exit code 128 + the signal number.
    #[error("interrupted by {signal} ({detail})")]
    Interrupted { signal: &'static str, detail: String },
}

impl VelumError {
    /// Shorthand for a case error.
    pub fn case(field: impl Into<String>, reason: impl Into<String>) -> Self {
        VelumError::Case { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for a solver error.
    pub fn solver(what: impl Into<String>, detail: impl Into<String>) -> Self {
        VelumError::Solver { what: what.into(), detail: detail.into() }
    }
    /// Shorthand for a non-convergence error.
    pub(crate) fn not_converged(what: impl Into<String>, detail: impl Into<String>) -> Self {
        VelumError::NotConverged { what: what.into(), detail: detail.into() }
    }
    /// Shorthand for an unsupported command/kind pair.
    pub(crate) fn unsupported(command: impl Into<String>, kind: impl Into<String>) -> Self {
        VelumError::Unsupported { command: command.into(), kind: kind.into() }
    }
    /// Shorthand for an I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        VelumError::Io { path: path.into(), source }
    }
    /// Exit code the CLI uses for this error: 2 for input errors, 3 for a sweep
    /// without onset, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            VelumError::Case { .. } | VelumError::CaseFile { .. } | VelumError::Unsupported { .. } => 2,
            VelumError::NoOnset { .. } => 3,
            VelumError::Interrupted { signal: "SIGINT", .. } => 130,
            VelumError::Interrupted { signal: "SIGTERM", .. } => 143,
            _ => 1,
        }
    }
}

/// Result alias used throughout velum.
pub type Result<T> = std::result::Result<T, VelumError>;
