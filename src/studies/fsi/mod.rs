//! FSI studies (problem kind `fsi`): the plate in channel flow.
//!
//! * [`base`]: steady base states by natural continuation in Re;
//! * [`eigen`]: the multi-shift eigen scan about a base state, labelled pairs;
//! * [`transient`]: time integration from the case's start, fitted growth
//!   rate and frequency, energy balance;
//! * [`onset`]: the structural eigenvalues tracked against Re and the onset
//!   Re_c located directly;
//! * [`criticality`]: the Hopf normal form at the onset (soft or hard flutter).
//!
//! Each takes a [`crate::case::Case`] and a [`crate::io::Progress`] and returns
//! the model it built with a typed, serialisable result.

pub mod base;
pub mod criticality;
pub mod eigen;
pub mod onset;
pub mod transient;

pub use base::{continuation_settings, steady, steady_base, FsiSteady, RE_START};
pub use criticality::{criticality_at, FsiCriticality, SIGN_CONVENTION};
pub use eigen::{
    eigen, fsi_eigen, fsi_shifts, label_pair, label_pair_tol, label_warning, mode_shape, neutral_tolerance, stability, EigenStudy,
    FsiEigen, FsiPair, PairLabel, ShiftSummary, Stability, STRUCTURAL_SHARE,
};
pub use onset::{accurate_onset, accurate_onset_or_sweep, onset, track_fsi, AccurateOnset, AccurateOutcome, FsiTrack, LevelOnset};
pub use transient::{
    initial_state, run_fsi, run_fsi_controlled, run_fsi_with, FsiRun, FsiRunPayload, SnapshotPlan, StartState, Trace, TraceRow,
    FIT_SKIP_PERIODS,
};
