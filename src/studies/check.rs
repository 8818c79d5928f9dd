//! Finite-difference checks of the assembled Jacobian K = dr/dq and mass
//! matrix C = dr/d(dq/dt) of every problem kind, at a perturbed state (so that
//! the nonlinear terms are exercised): central differences of the assembled
//! residual per field block ([`crate::solvers::jacobian_check`]).
//!
//! * in vacuo: the initial state under the full load, positions and rates
//!   perturbed by `perturb`;
//! * channel: the plate's control points as free unknowns, deflected (tip
//!   0.1, rotation 0.2) and moving, velocities, pressures and control
//!   velocities perturbed (shape derivatives and mesh-velocity terms);
//! * orr_sommerfeld: the perturbed Poiseuille base flow;
//! * fsi: the undeformed plate under half the start load, every unknown
//!   perturbed; the traction coupling scaled to Q = max(Q, [`COUPLING_Q`]) so
//!   that the fluid-to-structure blocks (proportional to Q, 1e-6 in the
//!   reference) stand above the round-off of the differences (the blocks are
//!   linear in Q, so their correctness does not depend on its value).
//!
//! [`scan_case`] repeats the check at several steps and classifies each
//! block's error: truncation (~eps^2), round-off (~1/eps), or a plateau
//! independent of eps (a wrong entry); a block passes when its smallest error
//! over the steps is below the tolerance.

#![warn(missing_docs)]

use crate::case::{Case, ChannelSection, ProblemKind};
use crate::error::Result;
use crate::mesh::channel::CantileverShape;
use crate::models::channel::PlateMotion;
use crate::models::fsi::Fsi;
use crate::models::turek_hron::TurekHronScene;
use crate::models::ModelInfo;
use crate::solvers::jacobian_check::{check, wiggle, JacobianCheck};
use crate::system::System;
use serde::Serialize;

use super::channel::{build_channel, periodic_channel};

/// The FSI checks raise Q to at least this (see the module doc).
pub const COUPLING_Q: f64 = 1e-2;

/// Default steps of [`scan_case`].
pub const SCAN_EPS: [f64; 4] = [1e-4, 1e-5, 1e-6, 1e-7];

/// Default tolerance of a block's smallest relative error.
pub const CHECK_TOL: f64 = 1e-5;

/// Where and how a check was made.
#[derive(Debug, Clone, Serialize)]
pub struct CheckSettings {
    /// Relative step h of the central differences (h = eps (1 + |q_j|)).
    pub eps: f64,
    /// Size of the random perturbation of the checked state.
    pub perturbation: f64,
    /// How the finite differences were taken.
    pub method: &'static str,
    /// Which state the matrices were checked at.
    pub state: &'static str,
    /// FSI: the Q the coupling blocks were checked at.
    pub coupling_q: Option<f64>,
}

/// Where and how a scan was made.
#[derive(Debug, Clone, Serialize)]
pub struct ScanSettings {
    /// The relative steps of the scan.
    pub eps: Vec<f64>,
    /// The error a block must stay below.
    pub tol: f64,
    /// Size of the random perturbation of the checked state.
    pub perturbation: f64,
    /// How the finite differences were taken.
    pub method: &'static str,
    /// Which state the matrices were checked at.
    pub state: &'static str,
    /// FSI: the Q the coupling blocks were checked at.
    pub coupling_q: Option<f64>,
}

/// [`check_case`] at every step of `eps` with a verdict against `tol`.
pub fn scan_case(
    case: &Case,
    eps: &[f64],
    tol: f64,
    perturb: f64,
) -> Result<(crate::solvers::jacobian_check::JacobianScan, ModelInfo, ScanSettings)> {
    let (sys, q, qd, info, how) = checked_state(case, perturb)?;
    let cols = checked_columns(case);
    let r = crate::solvers::jacobian_check::check_scan(&*sys, 0.0, &q, &qd, eps, tol, cols)?;
    Ok((
        r,
        info,
        ScanSettings { eps: eps.to_vec(), tol, perturbation: perturb, method: how.method, state: how.state, coupling_q: how.coupling_q },
    ))
}

/// The system, state and rates of the check of a case.
fn checked_state(case: &Case, perturb: f64) -> Result<(Box<dyn System>, Vec<f64>, Vec<f64>, ModelInfo, CheckSettings)> {
    let method = "central differences of the assembled residual";
    let how = |state: &'static str, coupling_q: Option<f64>| CheckSettings { eps: 0.0, perturbation: perturb, method, state, coupling_q };
    let wig = |q0: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let q: Vec<f64> = q0.iter().enumerate().map(|(i, v)| v + perturb * wiggle(i, 1)).collect();
        let qd: Vec<f64> = (0..q.len()).map(|i| perturb * wiggle(i, 2)).collect();
        (q, qd)
    };
    match case.problem.kind {
        ProblemKind::InvacuoBeam1d | ProblemKind::InvacuoSolid2d => {
            let mut model = super::invacuo::build(case)?;
            model.set_load_factor(1.0);
            let (q, qd) = wig(&model.initial_state());
            let info = model.info();
            Ok((Box::new(InVacuoSystem(model)), q, qd, info, how("undeformed, full load, perturbed", None)))
        }
        ProblemKind::Channel => {
            let (ch, q, qd) = channel_state(case, perturb)?;
            let info = ch.info();
            Ok((Box::new(ch), q, qd, info, how("plate control points free unknowns, deflected (tip 0.1, rotation 0.2) and moving", None)))
        }
        ProblemKind::OrrSommerfeld => {
            let pc = periodic_channel(case)?;
            let (q, qd) = wig(&pc.base_flow());
            let info = pc.info();
            Ok((Box::new(pc), q, qd, info, how("perturbed base flow", None)))
        }
        ProblemKind::TurekHron => {
            // the inflow profile (CFD, FSI) or the undeformed flag (CSM), perturbed
            // with their own seeds; the FSI traction coupling scaled as the plate's
            let scene = TurekHronScene::from_case(case)?;
            let info = scene.info();
            let wig = |q0: Vec<f64>| -> (Vec<f64>, Vec<f64>) {
                let q: Vec<f64> = q0.iter().enumerate().map(|(i, v)| v + perturb * wiggle(i, 3)).collect();
                let qd: Vec<f64> = (0..q.len()).map(|i| perturb * wiggle(i, 4)).collect();
                (q, qd)
            };
            Ok(match scene {
                TurekHronScene::Csm(m) => {
                    let (q, qd) = wig(m.initial_state());
                    (Box::new(m), q, qd, info, how("undeformed flag under gravity, every unknown and rate perturbed", None))
                }
                TurekHronScene::Cfd(m) => {
                    let (q, qd) = wig(m.initial_guess());
                    (Box::new(m), q, qd, info, how("inflow profile, every unknown and rate perturbed", None))
                }
                TurekHronScene::Fsi(mut m) => {
                    let qc = m.groups.q.max(COUPLING_Q);
                    m.set_coupling_scale(qc);
                    let (q, qd) = wig(m.initial_guess());
                    (Box::new(m), q, qd, info, how("inflow profile in the fluid, flag at rest, every unknown and rate perturbed", Some(qc)))
                }
            })
        }
        ProblemKind::Fsi => {
            let mut m = Fsi::from_case(case)?;
            m.set_load_factor(0.5);
            let qc = m.params.q.max(COUPLING_Q);
            m.set_q_keep_inertia(qc);
            let q0 = m.initial_state();
            let (mut q, qd) = wig(&q0);
            // Structure positions move by perturb times the smallest structural
            // element edge, so that no element strains by more than ~perturb
            // (a random 0.05 H on a corner-graded mesh's 1e-3 H elements would
            // invert them; the stresses then swamp the coupling entries in
            // round-off).
            let (names, hmin) = (m.field_names(), m.structure_min_spacing());
            if let Some(pos) = names.iter().position(|n| *n == "structure position") {
                for (i, v) in q.iter_mut().enumerate() {
                    if m.dof_field(i) == pos {
                        *v = q0[i] + perturb * hmin * wiggle(i, 1);
                    }
                }
            }
            let info = m.info();
            Ok((
                Box::new(m),
                q,
                qd,
                info,
                how("undeformed plate, half the start load, every unknown perturbed (structure positions by perturbation x smallest structural element edge)", Some(qc)),
            ))
        }
    }
}

/// An in-vacuo model as a plain system.
struct InVacuoSystem(Box<dyn crate::models::InVacuoModel>);

impl System for InVacuoSystem {
    fn n_dofs(&self) -> usize {
        self.0.n_dofs()
    }
    fn pattern(&self) -> &faer::sparse::SymbolicSparseColMat<usize> {
        self.0.pattern()
    }
    fn assemble(&self, t: f64, q: &[f64], qdot: &[f64], want: crate::assembly::Want, out: &mut crate::assembly::Assembled) -> Result<()> {
        self.0.assemble(t, q, qdot, want, out)
    }
    fn algebraic(&self) -> &[bool] {
        self.0.algebraic()
    }
    fn field_names(&self) -> Vec<&'static str> {
        self.0.field_names()
    }
    fn dof_field(&self, j: usize) -> usize {
        self.0.dof_field(j)
    }
}

/// How many columns of K the check compares (all of them on small systems).
fn checked_columns(case: &Case) -> usize {
    match case.problem.kind {
        ProblemKind::Channel => 600,
        ProblemKind::OrrSommerfeld => 300,
        _ => 1500,
    }
}

/// Check the case's model at one step `eps`; returns the per-block errors, the model and how.
pub fn check_case(case: &Case, eps: f64, perturb: f64) -> Result<(JacobianCheck, ModelInfo, CheckSettings)> {
    let (sys, q, qd, info, mut how) = checked_state(case, perturb)?;
    let cols = checked_columns(case);
    let r = check(&*sys, 0.0, &q, &qd, eps, cols)?;
    how.eps = eps;
    Ok((r, info, how))
}

/// The channel model with free control points at a deflected, moving plate
/// and its perturbed state and rates.
fn channel_state(case: &Case, perturb: f64) -> Result<(crate::models::channel::ChannelFlow, Vec<f64>, Vec<f64>)> {
    let ch = build_channel(case, PlateMotion::FreeControls, 0.0)?;
    let g: ChannelSection = case.channel.clone().unwrap_or_default();
    let sh = CantileverShape::new(g.splitter, g.y0, g.plate, 0.1, 0.2)?;
    let p = ch.mesh.controls_for_centreline(|xi| sh.eval(xi));
    let q0 = ch.initial_guess();
    let (mut raw, _) = ch.model.raw_state(0.0, &q0, &vec![0.0; q0.len()]);
    let lay = ch.model.layout;
    for (c, pc) in p.iter().enumerate() {
        for k in 0..2 {
            raw[lay.ctrl_pos(c, k)] = pc[k];
            raw[lay.ctrl_vel(c, k)] = 0.2 * wiggle(4 * c + k, 3);
        }
    }
    let mut q = ch.model.restrict(&raw);
    for (i, v) in q.iter_mut().enumerate() {
        if ch.dof_field(i) != 3 {
            *v += perturb * wiggle(i, 1);
        }
    }
    let qd: Vec<f64> = (0..q.len()).map(|i| perturb * wiggle(i, 2)).collect();
    Ok((ch, q, qd))
}

/// Check of the channel model with free control points at a deflected,
/// moving plate (tip deflection 0.1, rotation 0.2); velocities, pressures and
/// control velocities perturbed by `perturb`.
pub fn check_channel(case: &Case, eps: f64, perturb: f64, max_columns: usize) -> Result<(JacobianCheck, ModelInfo)> {
    let (ch, q, qd) = channel_state(case, perturb)?;
    let r = check(&ch, 0.0, &q, &qd, eps, max_columns)?;
    Ok((r, ch.info()))
}
