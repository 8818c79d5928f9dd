//! The envelope of every `summary.json`.
//!
//! ```text
//! { velum_version, command, case_file, case (the resolved case: every field,
//!   defaults filled in, overrides applied), model (mesh, unknowns, nonzeros,
//!   parameters), solver (settings and tolerances in effect), timings,
//!   warnings, results, interrupted? }
//! ```
//! `interrupted` ("SIGTERM", "SIGINT") is present only when a signal stopped
//! the command early: the results are then those of the finished steps.
//! Numbers are finite or null: serde_json writes a NaN or an infinity as
//! `null` (tested in tests/reliability.rs).
//! `model`, `solver`, `timings` and `results` are typed by the command that
//! writes them; all four only need to be serialisable.

use serde::Serialize;
use std::path::Path;

/// velum's version (Cargo.toml).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The common envelope of every summary.json.
#[derive(Debug, Serialize)]
pub struct Summary<M: Serialize, S: Serialize, T: Serialize, R: Serialize> {
    pub velum_version: &'static str,
    pub command: String,
    pub case_file: String,
    pub case: serde_json::Value,
    pub model: M,
    pub solver: S,
    pub timings: T,
    pub warnings: Vec<String>,
    pub results: R,
    /// The command's peak-memory estimate and the limit it was checked
    /// against (`crate::solvers::memory`), where the command makes one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory: Option<serde_json::Value>,
    /// The signal that stopped the command early, if one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<&'static str>,
}

impl<M: Serialize, S: Serialize, T: Serialize, R: Serialize> Summary<M, S, T, R> {
    /// The head every `summary.json` shares: version, command, case file and
    /// the resolved case (any serialisable value), then the model, solver
    /// settings, timings, warnings and the command's results.
    pub fn new(
        command: &str,
        case: &impl Serialize,
        case_file: &Path,
        model: M,
        solver: S,
        timings: T,
        warnings: Vec<String>,
        results: R,
    ) -> Self {
        Summary {
            velum_version: VERSION,
            command: command.into(),
            case_file: case_file.display().to_string(),
            case: serde_json::to_value(case).unwrap_or(serde_json::Value::Null),
            model,
            solver,
            timings,
            warnings,
            results,
            memory: None,
            interrupted: None,
        }
    }
}
