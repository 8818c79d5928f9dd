//! One study per verb for every kind of problem: the case's `problem.kind`
//! picks the scene's study here, in the library, and the result says which
//! one ran (one enum per verb), so a front end only resolves the case, calls
//! [`steady`], [`eigen`], [`track`] or [`run`] and writes what it gets. A kind a verb
//! does not apply to is `VelumError::Unsupported` (exit 2).
//!
//! | verb | in vacuo | channel | orr_sommerfeld | fsi | turek_hron |
//! |---|---|---|---|---|---|
//! | [`steady`] | [`invacuo::steady`] | [`channel::steady`] | [`channel::poiseuille`] | [`fsi::steady`] | [`turek_hron::steady`] |
//! | [`eigen`] | [`invacuo::eigen`] | [`channel::eigen`] | [`channel::orr_sommerfeld`] | [`fsi::eigen`] | [`turek_hron::eigen`] |
//! | [`track`] | - | - | - | [`fsi::onset`], [`fsi::accurate_onset_or_sweep`] | [`turek_hron::track`] |
//! | [`run`] | [`invacuo::run`] | [`channel::run`] | - | [`fsi::run_fsi_controlled`] | [`turek_hron::run_controlled`] |
//!
//! [`memory_estimate`] is the peak-memory estimate of a verb on a case (FSI
//! and Turek-Hron), made before anything is factorised.

#![warn(missing_docs)]

use super::{channel, fsi, invacuo, turek_hron};
use crate::case::{Case, ProblemKind};
use crate::error::{Result, VelumError};
use crate::io::Progress;
use crate::models::channel::{ChannelFlow, PeriodicChannel};
use crate::models::fsi::Fsi;
use crate::models::turek_hron::{TurekHronFsi, TurekHronScene};
use crate::models::InVacuoModel;
use crate::solvers::eigen::EigenSettings;
use crate::solvers::linear::SymbolicFactor;
use crate::solvers::memory::{estimate, extrapolate, resident_bytes, MemoryEstimate, Workload};
use crate::studies::run_control::RunControl;
use crate::studies::settings::OfCase;
use crate::system::System;

/// What [`steady`] computed, by kind.
// one value per command, moved once: boxing the larger scenes would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum Steady {
    /// A beam or 2-d plate in vacuo (`invacuo_beam1d`, `invacuo_solid2d`): incremental load.
    InVacuo {
        /// The model the study built (its mesh, parameters and observables).
        model: Box<dyn InVacuoModel>,
        /// Shape, tip and the load increments.
        result: invacuo::SteadyResult,
    },
    /// The rigid-plate channel (`channel`): Stokes, then continuation in Re.
    Channel {
        /// The model the study built (its mesh, parameters and observables).
        model: ChannelFlow,
        /// Pressure drop, drag, lift and the state.
        result: channel::SteadyChannel,
    },
    /// The periodic channel (`orr_sommerfeld`): the plane Poiseuille base flow.
    Poiseuille {
        /// The model the study built (its mesh, parameters and observables).
        model: PeriodicChannel,
        /// The Newton solve and the largest axial velocity.
        result: channel::PoiseuilleSteady,
    },
    /// The plate in channel flow (`fsi`): continuation in Re along the case's path.
    Fsi {
        /// The model the study built (its mesh, parameters and observables).
        model: Fsi,
        /// Tip, pressure drop, the continuation and the state.
        result: fsi::FsiSteady,
    },
    /// The Turek-Hron benchmark (`turek_hron`): the CSM, CFD or FSI model the case selects.
    TurekHron {
        /// The model the case selects.
        scene: TurekHronScene,
        /// The benchmark quantities against the published values.
        result: turek_hron::SteadyStudy,
    },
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
    /// In vacuo: the labelled modes against Euler-Bernoulli.
    InVacuo {
        /// The model the study built (its mesh, parameters and observables).
        model: Box<dyn InVacuoModel>,
        /// The labelled eigenvalues.
        result: invacuo::EigenResult,
    },
    /// The rigid-plate channel: eigenvalues about the steady flow.
    Channel {
        /// The model the study built (its mesh, parameters and observables).
        model: ChannelFlow,
        /// The eigenvalues.
        result: channel::ChannelEigen,
    },
    /// The periodic channel: the Orr-Sommerfeld eigenvalue.
    OrrSommerfeld {
        /// The model the study built (its mesh, parameters and observables).
        model: PeriodicChannel,
        /// The eigenvalue against Orszag's.
        result: channel::OsStudy,
    },
    /// The plate in channel flow: multi-shift, each pair labelled structural or fluid.
    Fsi {
        /// The model the study built (its mesh, parameters and observables).
        model: Fsi,
        /// Base state, the labelled pairs and the eigenvectors.
        result: fsi::EigenStudy,
    },
    /// The Turek-Hron FSI model: labelled pairs, in-vacuo flag modes, the dominant pair's origin.
    TurekHron {
        /// The model the study built (its mesh, parameters and observables).
        model: TurekHronFsi,
        /// Base state, scan, dominant pair and its origin.
        result: turek_hron::EigenStudy,
    },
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
    /// the sweep had no sign change: the sweep carries the verdict): the plate
    /// in channel flow.
    Fsi {
        /// The model of the sweep's level.
        model: Fsi,
        /// The sweep and its located onset (with its normal form).
        sweep: fsi::FsiTrack,
        /// The onset over mesh levels (with `track.accuracy`).
        accuracy: Option<Box<fsi::AccurateOnset>>,
    },
    /// The Turek-Hron FSI model: materials fixed, the inflow speed swept.
    TurekHron {
        /// The model of the sweep.
        model: TurekHronFsi,
        /// The branches, the onset U_c and its Newton history.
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

/// What [`run`] computed, by kind.
// one value per command, moved once: boxing the larger scenes would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum Run {
    /// In vacuo: the tip trace and its frequency fit.
    InVacuo {
        /// The model the study built (its mesh, parameters and observables).
        model: Box<dyn InVacuoModel>,
        /// Trace, fit, energy drift and snapshots.
        result: invacuo::RunResult,
    },
    /// The rigid-plate channel: the ramped start.
    Channel {
        /// The model the study built (its mesh, parameters and observables).
        model: ChannelFlow,
        /// Trace of pressure drop, drag and lift.
        result: channel::ChannelRun,
    },
    /// The plate in channel flow: trace, growth-rate fit, energies.
    Fsi {
        /// The model the study built (its mesh, parameters and observables).
        model: Fsi,
        /// Trace, fit, work per cycle, periodicity and snapshots.
        result: fsi::FsiRun,
    },
    /// The Turek-Hron FSI model: trace and periodic statistics against the published ones.
    TurekHron {
        /// The model the study built (its mesh, parameters and observables).
        model: TurekHronFsi,
        /// Trace, periodic statistics and the early growth.
        result: turek_hron::RunStudy,
    },
}

/// Whether [`run`] of this case honours a [`RunControl`]'s checkpoints and
/// resume (the FSI and Turek-Hron transients; the others ignore it).
pub fn run_checkpoints(case: &Case) -> bool {
    matches!(case.problem.kind, ProblemKind::Fsi | ProblemKind::TurekHron)
}

/// The transient of any case (`[time]`). `snapshots`: keep the states a VTK
/// series needs (every `time.vtk_every`, else `time.output_every` steps);
/// without, an in-vacuo run keeps 12 and an FSI or Turek-Hron run none. `control`:
/// checkpoints and resume where [`run_checkpoints`] says so.
pub fn run(case: &Case, progress: &dyn Progress, snapshots: bool, control: &RunControl) -> Result<Run> {
    let tc = &case.time;
    Ok(match case.problem.kind {
        ProblemKind::InvacuoBeam1d | ProblemKind::InvacuoSolid2d => {
            let mut model = invacuo::build(case)?;
            progress.start("run", tc.steps as u64);
            let every = tc.vtk_every.unwrap_or(tc.output_every);
            let result = invacuo::run(&mut *model, case, progress, if snapshots { tc.steps / every.max(1) } else { 12 })?;
            progress.finish();
            Run::InVacuo { model, result }
        }
        ProblemKind::Channel | ProblemKind::OrrSommerfeld => {
            let (model, result) = channel::run(case, progress)?;
            Run::Channel { model, result }
        }
        ProblemKind::TurekHron => {
            let every = if snapshots { tc.vtk_every.unwrap_or(tc.output_every) } else { 0 };
            let (model, result) = turek_hron::run_with_snapshots(case, progress, control, every)?;
            Run::TurekHron { model, result }
        }
        ProblemKind::Fsi => {
            let mut model = Fsi::from_case(case)?;
            progress.start("run", tc.steps as u64);
            let every = if snapshots { tc.vtk_every.unwrap_or(tc.output_every) } else { 0 };
            let result = fsi::run_fsi_controlled(&mut model, case, progress, fsi::SnapshotPlan { every, from_time: 0.0 }, control)?;
            progress.finish();
            Run::Fsi { model, result }
        }
    })
}

/// The peak-memory estimate of the verb `command` on `case` (at the finest of
/// `levels` if given, else at the finest level the command reaches), made
/// after a symbolic LU analysis of the model's pattern (levels above 2:
/// extrapolated from the analyses of levels 1 and 2) and before any numeric
/// factorisation. None for the kinds whose matrices are small (all but FSI
/// and Turek-Hron) and for `check-jacobian`.
pub fn memory_estimate(case: &Case, command: &str, levels: &[u32]) -> Result<Option<MemoryEstimate>> {
    let kind = case.problem.kind;
    if !matches!(kind, ProblemKind::Fsi | ProblemKind::TurekHron) || command == "check-jacobian" {
        return Ok(None);
    }
    // the accuracy-targeted onset reaches track.max_level (default 5 for FSI, 4 for Turek-Hron)
    let accurate = command == "track" && case.track.as_ref().is_some_and(|t| t.accuracy.is_some());
    let default_max = if kind == ProblemKind::TurekHron { 4 } else { 5 };
    let level = match levels.iter().max() {
        Some(&l) => Some(l),
        None if accurate => case.track.as_ref().map(|t| t.max_level.unwrap_or(default_max)),
        None => case.mesh.level,
    };
    let base = resident_bytes().unwrap_or(0.0);
    // a level above 2 is extrapolated from the analyses of levels 1 and 2 (4x the
    // unknowns per level; within 1-5 % of the level-3 analysis of both plate models):
    // a level far beyond the memory is refused before its mesh is built, and the
    // check costs the analyses of two small meshes only
    Ok(Some(match level {
        Some(l) if l >= 3 => {
            let e1 = estimate_at(case, command, 1)?;
            let e2 = estimate_at(case, command, 2)?;
            extrapolate(&e1, &e2, l - 2, base, &format!("mesh level {l} of {} (extrapolated from levels 1, 2)", case.name()))
        }
        l => estimate_at(case, command, l.unwrap_or(0))?,
    }))
}

/// The memory estimate of `command` on `case` at mesh `level`: the model
/// built, its pattern analysed (symbolic LU), no numeric factorisation.
fn estimate_at(case: &Case, command: &str, level: u32) -> Result<MemoryEstimate> {
    let mut c = case.clone();
    if c.mesh.level.is_some() || level > 0 {
        c.mesh.level = Some(level);
    }
    c.validate()?;
    let threads = rayon::current_num_threads().max(1);
    let es = EigenSettings::of(&c);
    let nev = if matches!(command, "track" | "boundary" | "validate") { es.nev.clamp(3, 6) } else { es.nev };
    let krylov_dim = if es.max_dim == 0 { (2 * nev + 16).max(28) } else { es.max_dim };
    let eigen = matches!(command, "eigen" | "track" | "boundary" | "validate");
    let what = format!("mesh level {level} of {}", c.name());
    let (sym, shifts) = match c.problem.kind {
        ProblemKind::Fsi => {
            let m = Fsi::from_case(&c)?;
            let shifts = fsi::eigen::fsi_shifts(&m, &c).len();
            (SymbolicFactor::with_kind(System::pattern(&m), c.linear.lu)?, shifts)
        }
        _ => {
            let scene = TurekHronScene::from_case(&c)?;
            (SymbolicFactor::with_kind(scene.system().pattern(), c.linear.lu)?, threads)
        }
    };
    let w = if command == "boundary" {
        Workload { concurrent_complex: 1, krylov_dim, parallel: threads }
    } else {
        Workload { concurrent_complex: if eigen { shifts.clamp(1, threads) } else { 0 }, krylov_dim, parallel: 1 }
    };
    Ok(estimate(&what, &sym, w))
}
