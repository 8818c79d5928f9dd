//! One study per verb for every kind of problem: the case's `problem.kind`
//! picks the scene's study here, in the library, and the result says which
//! one ran (one enum per verb), so a front end only resolves the case, calls
//! [`steady`], [`eigen`] or [`track`] and writes what it gets. A kind a verb
//! does not apply to is `VelumError::Unsupported` (exit 2).
//!
//! | verb | in vacuo | channel | orr_sommerfeld | fsi | turek_hron |
//! |---|---|---|---|---|---|
//! | [`steady`] | [`invacuo::steady`] | [`channel::steady`] | [`channel::poiseuille`] | [`fsi::steady`] | [`turek_hron::steady`] |
//! | [`eigen`] | [`invacuo::eigen`] | [`channel::eigen`] | [`channel::orr_sommerfeld`] | [`fsi::eigen`] | [`turek_hron::eigen`] |
//! | [`track`] | - | - | - | [`fsi::onset`], [`fsi::accurate_onset_or_sweep`] | [`turek_hron::track`] |

use super::{channel, fsi, invacuo, turek_hron};
use crate::case::{Case, ProblemKind};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::models::channel::{ChannelFlow, PeriodicChannel};
use crate::models::fsi::Fsi;
use crate::models::turek_hron::{TurekHronFsi, TurekHronScene};
use crate::models::InVacuoModel;

/// What [`steady`] computed, by kind.
// one value per command, moved once: boxing the larger scenes would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum Steady {
    InVacuo { model: Box<dyn InVacuoModel>, result: invacuo::SteadyResult },
    Channel { model: ChannelFlow, result: channel::SteadyChannel },
    Poiseuille { model: PeriodicChannel, result: channel::PoiseuilleSteady },
    Fsi { model: Fsi, result: fsi::FsiSteady },
    TurekHron { scene: TurekHronScene, result: turek_hron::SteadyStudy },
}

/// The steady state of any case.
pub fn steady(case: &Case, progress: &dyn Progress) -> Result<Steady> {
    Ok(match case.problem.kind {
        ProblemKind::InvacuoBeam1d | ProblemKind::InvacuoSolid2d => {
            let mut model = invacuo::build(case)?;
            progress.start("steady", case.load.increments as u64);
            let result = invacuo::steady(&mut *model, case, progress)?;
            progress.finish();
            Steady::InVacuo { model, result }
        }
        ProblemKind::Channel => {
            progress.start("steady", 0);
            let (model, result) = channel::steady(case, progress)?;
            progress.finish();
            Steady::Channel { model, result }
        }
        ProblemKind::OrrSommerfeld => {
            let (model, result) = channel::poiseuille(case)?;
            Steady::Poiseuille { model, result }
        }
        ProblemKind::Fsi => {
            progress.start("steady", 0);
            let (model, result) = fsi::steady(case, progress)?;
            progress.finish();
            Steady::Fsi { model, result }
        }
        ProblemKind::TurekHron => {
            let (scene, result) = turek_hron::steady(case, progress)?;
            Steady::TurekHron { scene, result }
        }
    })
}

/// What [`eigen`] computed, by kind.
// one value per command, moved once: boxing the larger scenes would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum Eigen {
    InVacuo { model: Box<dyn InVacuoModel>, result: invacuo::EigenResult },
    Channel { model: ChannelFlow, result: channel::ChannelEigen },
    OrrSommerfeld { model: PeriodicChannel, result: channel::OsStudy },
    Fsi { model: Fsi, result: fsi::EigenStudy },
    TurekHron { model: TurekHronFsi, result: turek_hron::EigenStudy },
}

/// Eigenvalues about the steady state of any case.
pub fn eigen(case: &Case, progress: &dyn Progress) -> Result<Eigen> {
    Ok(match case.problem.kind {
        ProblemKind::InvacuoBeam1d | ProblemKind::InvacuoSolid2d => {
            let mut model = invacuo::build(case)?;
            let result = invacuo::eigen(&mut *model, case)?;
            Eigen::InVacuo { model, result }
        }
        ProblemKind::Channel => {
            let (model, result) = channel::eigen(case)?;
            Eigen::Channel { model, result }
        }
        ProblemKind::OrrSommerfeld => {
            let (model, result) = channel::orr_sommerfeld(case, progress)?;
            Eigen::OrrSommerfeld { model, result }
        }
        ProblemKind::Fsi => {
            let (model, result) = fsi::eigen(case, progress)?;
            Eigen::Fsi { model, result }
        }
        ProblemKind::TurekHron => {
            let (model, result) = turek_hron::eigen(case, progress)?;
            Eigen::TurekHron { model, result }
        }
    })
}

/// What [`track`] computed, by kind.
// one value per command, moved once: boxing the larger scenes would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum Track {
    /// The sweep (on `mesh.level`, or the coarse level of an accuracy-targeted
    /// onset) and, with `track.accuracy`, the onset over the levels (None when
    /// the sweep had no sign change: the sweep carries the verdict).
    Fsi {
        model: Fsi,
        sweep: fsi::FsiTrack,
        accuracy: Option<Box<fsi::AccurateOnset>>,
    },
    TurekHron {
        model: TurekHronFsi,
        result: turek_hron::TrackStudy,
    },
}

/// The onset of flutter of a case (`[track]`); with `track.accuracy` over mesh
/// levels to that accuracy. The coarse sweep is run once, also when it has no
/// sign change.
pub fn track(case: &Case, progress: &dyn Progress) -> Result<Track> {
    match case.problem.kind {
        ProblemKind::Fsi => {
            let tr = case
                .track
                .as_ref()
                .ok_or_else(|| VelumError::case("track", "section [track] (re_start, re_end, steps) is required for velum track"))?;
            progress.start("track", 0);
            let out = match tr.accuracy {
                Some(tol) => match fsi::accurate_onset_or_sweep(case, tol, progress)? {
                    (model, fsi::AccurateOutcome::Onset(a)) => Track::Fsi { model, sweep: a.sweep.clone(), accuracy: Some(a) },
                    (model, fsi::AccurateOutcome::NoOnset { sweep, .. }) => Track::Fsi { model, sweep: *sweep, accuracy: None },
                },
                None => {
                    let (model, sweep) = fsi::onset(case, progress)?;
                    Track::Fsi { model, sweep, accuracy: None }
                }
            };
            progress.finish();
            Ok(out)
        }
        ProblemKind::TurekHron => {
            progress.start("track", 0);
            let (model, result) = turek_hron::track(case, progress)?;
            progress.finish();
            Ok(Track::TurekHron { model, result })
        }
        k => Err(VelumError::unsupported("track", k.as_str())),
    }
}
