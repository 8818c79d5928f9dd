//! Progress of long computations.
//!
//! Studies report through a [`Progress`] sink: a stage name, a length (0 when
//! unknown), increments, and free-text messages ("Re 19.61", "level 3").
//! [`Silent`] discards everything; the CLI implements the trait with a
//! terminal bar and, when stderr is not a terminal, plain log lines.
//!
//! A sink also carries the request to stop: [`Progress::interrupted`] names
//! the signal (`"SIGTERM"`, `"SIGINT"`) once one has arrived, and long
//! studies poll it between steps, write what they have and return
//! [`crate::VelumError::Interrupted`].

/// Where progress goes.
pub trait Progress: Sync {
    /// Start a stage of `len` steps (0: unknown length).
    fn start(&self, _stage: &str, _len: u64) {}
    /// `n` more steps of the current stage done.
    fn inc(&self, _n: u64) {}
    /// What is being done now.
    fn message(&self, _msg: &str) {}
    /// The current stage is over.
    fn finish(&self) {}
    /// The signal that asked the computation to stop, if one has arrived.
    fn interrupted(&self) -> Option<&'static str> {
        None
    }
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}
