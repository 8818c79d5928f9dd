//! The solver settings of a case: the `[newton]`, `[eigen]`, `[linear]` and
//! `[time]` sections turned into the solvers' own settings (the solvers never
//! see a [`Case`]).
//!
//! * normal form: the derivatives of `track.normal_form`, the LU variant;
//! * Newton: tol, atol, step_tol, max_iter from `[newton]`, the LU variant
//!   from `linear.lu` ([`OfCase`] for [`NewtonSettings`]);
//! * eigen: nev, tol, max_dim, max_restarts, method, reuse_lu from `[eigen]`,
//!   accept_tol = max(100 tol, 1e-8), the LU variant from `linear.lu`;
//! * time steps: the step Newton, refactor rate, splits, predictor and
//!   Anderson depth from `[time]`, and the error control of `time.tol`
//!   (h_min = dt_min or 1e-6 dt, h_max = dt_max or 64 dt).

#![warn(missing_docs)]

use crate::case::{Case, EigenSection, NewtonSection, TimeSection};
use crate::solvers::eigen::EigenSettings;
use crate::solvers::newton::NewtonSettings;
use crate::solvers::normal_form::NormalFormSettings;
use crate::solvers::time::{ErrorControl, StepSettings};

/// Settings built from a whole case.
pub trait OfCase {
    /// The settings of `case`.
    fn of(case: &Case) -> Self;
}

impl OfCase for NewtonSettings {
    /// The case's `[newton]` settings with its `[linear]` LU variant.
    fn of(case: &Case) -> Self {
        NewtonSettings { lu: case.linear.lu, ..NewtonSettings::from(&case.newton) }
    }
}

impl OfCase for EigenSettings {
    /// The case's `[eigen]` settings with its `[linear]` LU variant.
    fn of(case: &Case) -> Self {
        EigenSettings { lu: case.linear.lu, ..EigenSettings::from(&case.eigen) }
    }
}

impl OfCase for NormalFormSettings {
    /// The derivatives of `track.normal_form` with the case's `[linear]` LU variant.
    fn of(case: &Case) -> Self {
        let derivatives = case.track.as_ref().map(|t| t.normal_form).unwrap_or_default();
        NormalFormSettings { lu: case.linear.lu, derivatives, ..NormalFormSettings::default() }
    }
}

impl From<&NewtonSection> for NewtonSettings {
    fn from(s: &NewtonSection) -> Self {
        NewtonSettings { tol: s.tol, atol: s.atol, step_tol: s.step_tol, max_iter: s.max_iter, ..Default::default() }
    }
}

impl From<&EigenSection> for EigenSettings {
    fn from(s: &EigenSection) -> Self {
        EigenSettings {
            nev: s.nev,
            tol: s.tol,
            max_dim: s.max_dim,
            max_restarts: s.max_restarts,
            accept_tol: (100.0 * s.tol).max(1e-8),
            seed: 12345,
            method: s.method,
            reuse_lu: s.reuse_lu,
            lu: crate::solvers::linear::LuKind::default(),
        }
    }
}

impl From<&TimeSection> for StepSettings {
    fn from(t: &TimeSection) -> Self {
        StepSettings {
            newton: t.newton,
            refactor_rate: t.refactor_rate,
            max_splits: t.max_splits,
            newton_tol: t.newton_tol,
            predictor: t.predictor,
            anderson: t.anderson,
        }
    }
}

/// The error control of `time.tol` (None: fixed steps of `time.dt`).
pub fn error_control(t: &TimeSection) -> Option<ErrorControl> {
    t.tol.map(|tol| ErrorControl { tol, h_min: t.dt_min.unwrap_or(t.dt * 1e-6), h_max: t.dt_max.unwrap_or(t.dt * 64.0) })
}
