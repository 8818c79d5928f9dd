//! Studies: velum's library API. Case in, typed result out.
//!
//! Every study takes a [`crate::case::Case`] (from a file, a string, or a
//! preset: [`crate::case::Case::preset`]) and a [`crate::io::Progress`] sink
//! and returns the model it built together with a serialisable result;
//! nothing here parses arguments or writes files (the CLI verbs do that).
//! [`steady`], [`eigen`], [`track`] and [`run`] pick the study of the case's kind and
//! return one enum per verb ([`Steady`], [`Eigen`], [`Track`], [`Run`]); the steps the
//! scenes share are in [`pipeline`].
//!
//! | study | kind | function |
//! |---|---|---|
//! | steady state | in vacuo | [`invacuo::steady`] (incremental load) |
//! | | channel | [`channel::steady`] (Stokes, then continuation in Re) |
//! | | fsi | [`fsi::steady`] (continuation in Re along the case's path) |
//! | eigenvalues | in vacuo | [`invacuo::eigen`] (labelled, against Euler-Bernoulli) |
//! | | channel, Orr-Sommerfeld | [`channel::eigen`], [`channel::orr_sommerfeld`] |
//! | | fsi | [`fsi::eigen`] (multi-shift, labelled structural / fluid) |
//! | transient | in vacuo, channel, fsi | [`invacuo::run`], [`channel::run`], [`fsi::run_fsi`] |
//! | onset | fsi | [`fsi::onset`] (eigenvalues tracked against Re, Re_c located) |
//! | Jacobian check | all | [`check::check_case`] |
//! | mesh convergence of the onset | fsi | [`validation::onset_convergence`] |
//! | transients against eigenvalues | fsi | [`validation::cross_validation`] |
//! | transients against the Hopf normal form | fsi | [`criticality::criticality_check`] |
//! | stability boundary | fsi, turek_hron | [`boundary::boundary`] (Re_c against any parameter, by continuation; the scenes: [`boundary::PlateScene`], [`turek_hron::ThBoundaryScene`]) |
//! | steady, eigen, onset, transient, convergence | turek_hron | [`turek_hron::steady`], [`turek_hron::eigen`], [`turek_hron::track`], [`turek_hron::run`], [`turek_hron::convergence`] |
//!
//! The onset of the reference 2-d plate in a few lines (`examples/onset.rs`):
//!
//! ```no_run
//! let case = velum::case::Case::preset("fsi_solid2d")?;
//! let (_model, track) = velum::studies::fsi::onset(&case, &velum::io::Silent)?;
//! let onset = track.track.onset.expect("an onset in the sweep");
//! println!("Re_c = {:.6}, omega_c = {:.6}", onset.p_c, onset.omega_c);
//! # Ok::<(), velum::VelumError>(())
//! ```

pub mod boundary;
pub mod channel;
pub mod check;
pub mod criticality;
pub mod fsi;
pub mod invacuo;
mod kinds;
pub mod pipeline;
pub mod run_control;
pub mod settings;
pub mod turek_hron;
pub mod validation;

pub use kinds::{eigen, memory_estimate, run, run_checkpoints, steady, track, Eigen, Run, Steady, Track};

use crate::case::{Case, KrylovMethod, LuKind};
use serde::Serialize;

/// The solver settings a study ran with (the `solver` block of summary.json).
/// All of them come from the case (`[newton]`, `[linear]`, `[eigen]`), which
/// summary.json also records in full.
#[derive(Debug, Clone, Serialize)]
#[warn(missing_docs)]
pub struct SolverInfo {
    /// `[newton]`.
    pub newton: NewtonInfo,
    /// `[linear]`.
    pub linear: LinearInfo,
    /// `[eigen]`.
    pub eigen: EigenInfo,
    /// `[time]`.
    pub time: TimeInfo,
    /// How steady states are continued in the parameter.
    pub continuation: &'static str,
}

/// The time stepper (transients).
#[derive(Debug, Clone, Copy, Serialize)]
#[warn(missing_docs)]
pub struct TimeInfo {
    /// `time.scheme`.
    pub scheme: crate::case::TimeScheme,
    /// `time.theta` (theta scheme).
    pub theta: f64,
    /// `time.dt`.
    pub dt: f64,
    /// `time.steps`.
    pub steps: usize,
    /// `time.ramp_steps`.
    pub ramp_steps: usize,
}

/// Newton's tolerances.
#[derive(Debug, Clone, Copy, Serialize)]
#[warn(missing_docs)]
pub struct NewtonInfo {
    /// `newton.tol` (relative residual).
    pub tol: f64,
    /// `newton.step_tol` (relative step).
    pub step_tol: f64,
    /// `newton.max_iter`.
    pub max_iter: usize,
}

/// The sparse direct solver.
#[derive(Debug, Clone, Copy, Serialize)]
#[warn(missing_docs)]
pub struct LinearInfo {
    /// The sparse LU.
    pub library: &'static str,
    /// Its fill-reducing ordering.
    pub ordering: &'static str,
    /// `linear.lu`.
    pub lu: LuKind,
    /// Whether one symbolic factorisation serves every numeric one.
    pub symbolic_reused: bool,
}

/// The eigen solver.
#[derive(Debug, Clone, Serialize)]
#[warn(missing_docs)]
pub struct EigenInfo {
    /// `eigen.method`.
    pub method: KrylovMethod,
    /// The operator the Krylov-Schur iteration runs on.
    pub operator: &'static str,
    /// `eigen.nev`.
    pub nev: usize,
    /// `eigen.tol`.
    pub tol: f64,
    /// `eigen.shifts` [Re, Im].
    pub shifts: Vec<[f64; 2]>,
    /// `eigen.reuse_lu`.
    pub reuse_lu: bool,
    /// [`CONVENTION`].
    pub convention: &'static str,
}

/// The convention of every eigenvalue velum reports.
pub const CONVENTION: &str = "J x = lambda M x, J = dR/dq, M = -dR/d(dq/dt), R = -(weak residual); perturbations grow as exp(lambda t), sigma = Re(lambda) > 0 unstable";

impl SolverInfo {
    /// The settings of a case.
    pub fn of(case: &Case) -> Self {
        SolverInfo {
            newton: NewtonInfo { tol: case.newton.tol, step_tol: case.newton.step_tol, max_iter: case.newton.max_iter },
            linear: LinearInfo {
                library: "faer sparse LU",
                ordering: case.linear.lu.ordering(),
                lu: case.linear.lu,
                symbolic_reused: true,
            },
            eigen: EigenInfo {
                method: case.eigen.method,
                operator: "shift-invert (J - s M)^-1 M, Krylov-Schur, complex shifts",
                nev: case.eigen.nev,
                tol: case.eigen.tol,
                shifts: case.eigen.shifts.clone(),
                reuse_lu: case.eigen.reuse_lu,
                convention: CONVENTION,
            },
            time: TimeInfo {
                scheme: case.time.scheme,
                theta: case.time.theta,
                dt: case.time.dt,
                steps: case.time.steps,
                ramp_steps: case.time.ramp_steps,
            },
            continuation: "natural parameter in Re, secant predictor, step halving on Newton failure",
        }
    }
}
