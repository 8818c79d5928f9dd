//! `[turek_hron]`: the Turek-Hron (2006) FSI benchmark (rigid cylinder with an
//! elastic flag in channel flow) in the benchmark's own SI units, per unit depth.
//!
//! Fields (defaults are the benchmark's FSI1 values):
//!   model        "csm" (the flag alone, clamped on the arc, under gravity),
//!                "cfd" (rigid cylinder and flag), "fsi" (monolithic coupling)
//!   benchmark    published test the case reproduces ("csm1", "cfd1", "cfd2",
//!                "fsi1", "fsi2", "fsi3"; "none" for any other parameters)
//!   rho_f [kg/m^3], nu_f [m^2/s]       fluid density and kinematic viscosity
//!   rho_s [kg/m^3], mu_s [Pa], nu_s    solid density, shear modulus, Poisson ratio
//!                                      (St Venant-Kirchhoff, plane strain, E_s = 2 mu_s (1 + nu_s))
//!   u_mean [m/s]   mean inflow velocity U (parabolic profile 1.5 U y (H - y)/(H/2)^2)
//!   gravity [m/s^2] acceleration g acting in -y on the solid
//!   ramp_time [s]  transients: inflow times (1 - cos(pi t / ramp_time))/2 for t < ramp_time (0: none)
//!   outflow        "parallel" (v = 0, axial traction free, the channel scene's
//!                  outflow) or "traction_free" (sigma n = 0)
//!   constitutive   "svk" (the benchmark's) or "neo_hookean"
//!   start          `velum run` of the FSI model: "rest" (the published start: fluid
//!                  at rest, flag undeformed, inflow ramped over ramp_time) or
//!                  "base_eigenvector" (steady state at u_mean plus the unstable
//!                  eigenvector, scaled so that uy(A) starts at `perturbation`, no ramp)
//!   perturbation [m] amplitude of uy(A) of the eigenvector start
//!   structural_shifts  in-vacuo flag modes at whose frequencies `velum eigen` and
//!                  `velum track` add shifts i omega_n (besides `eigen.shifts`, in U/D)
//! For this kind, `[mesh]` takes only `level` (1 ..= 8) and `sequence` ("corner",
//! the default: nested power-law levels towards the flag's corners; "uniform":
//! the old fixed geometric grading), and `[time]` is in seconds.

#![warn(missing_docs)]

use super::{finite, non_negative, positive, Constitutive, MeshSection};
use crate::error::{Result, VelumError};
use serde::{Deserialize, Serialize};

/// Which model of the scene a case builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurekHronModel {
    /// The flag alone, clamped on its arc face, under gravity.
    Csm,
    /// Rigid cylinder and flag in channel flow.
    Cfd,
    /// Monolithic fluid-structure interaction.
    Fsi,
}

/// The published tests of Turek & Hron (2006) velum reproduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TurekHronTest {
    #[default]
    /// No published test: the case's own parameters.
    None,
    /// CSM1: the flag alone under gravity, steady.
    Csm1,
    /// CFD1: the rigid obstacle, Re = 20.
    Cfd1,
    /// CFD2: the rigid obstacle, Re = 100.
    Cfd2,
    /// FSI1: the coupled problem, steady (Re = 20).
    Fsi1,
    /// FSI2: the coupled problem, periodic (rho_s / rho_f = 10, Re = 100).
    Fsi2,
    /// FSI3: the coupled problem, periodic (rho_s / rho_f = 1, Re = 200).
    Fsi3,
}

impl TurekHronTest {
    /// The model a published test needs.
    pub fn model(self) -> Option<TurekHronModel> {
        match self {
            TurekHronTest::None => None,
            TurekHronTest::Csm1 => Some(TurekHronModel::Csm),
            TurekHronTest::Cfd1 | TurekHronTest::Cfd2 => Some(TurekHronModel::Cfd),
            TurekHronTest::Fsi1 | TurekHronTest::Fsi2 | TurekHronTest::Fsi3 => Some(TurekHronModel::Fsi),
        }
    }
}

/// Outflow condition at x = L.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Outflow {
    /// v = 0 and the axial traction -p + 2 du/dx = 0 (parallel outflow).
    #[default]
    Parallel,
    /// sigma n = 0 (both components natural).
    TractionFree,
}

fn d_rho() -> f64 {
    1000.0
}
fn d_nu_f() -> f64 {
    1e-3
}
fn d_mu_s() -> f64 {
    0.5e6
}
fn d_nu_s() -> f64 {
    0.4
}
fn d_u() -> f64 {
    0.2
}

/// How `velum run` starts a transient of the FSI model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TurekHronStart {
    /// The published start: fluid at rest, undeformed flag, inflow ramped over `ramp_time`.
    #[default]
    Rest,
    /// The steady state at `u_mean` plus the unstable eigenvector (uy(A) = `perturbation`), no ramp.
    BaseEigenvector,
}

impl TurekHronStart {
    /// The case-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            TurekHronStart::Rest => "rest",
            TurekHronStart::BaseEigenvector => "base_eigenvector",
        }
    }
}

fn d_perturbation() -> f64 {
    1e-3
}
fn d_structural_shifts() -> usize {
    3
}

/// `[turek_hron]`: the benchmark's parameters (SI units).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurekHronSection {
    /// `"csm"`, `"cfd"` or `"fsi"`.
    pub model: TurekHronModel,
    /// The published test reproduced (it must fit `model`).
    #[serde(default)]
    pub benchmark: TurekHronTest,
    /// Fluid density [kg/m^3].
    #[serde(default = "d_rho")]
    pub rho_f: f64,
    /// Kinematic viscosity of the fluid [m^2/s].
    #[serde(default = "d_nu_f")]
    pub nu_f: f64,
    /// Solid density [kg/m^3].
    #[serde(default = "d_rho")]
    pub rho_s: f64,
    /// Shear modulus of the solid [Pa].
    #[serde(default = "d_mu_s")]
    pub mu_s: f64,
    /// Poisson ratio of the solid, in (-1, 0.5).
    #[serde(default = "d_nu_s")]
    pub nu_s: f64,
    /// Mean inflow speed [m/s].
    #[serde(default = "d_u")]
    pub u_mean: f64,
    /// Gravity g [m/s^2], acting in -y on the solid.
    #[serde(default)]
    pub gravity: f64,
    /// Inflow ramp time of transients [s] (0: none).
    #[serde(default)]
    pub ramp_time: f64,
    /// Outflow condition.
    #[serde(default)]
    pub outflow: Outflow,
    /// Constitutive law of the flag.
    #[serde(default)]
    pub constitutive: Constitutive,
    /// How `velum run` starts.
    #[serde(default)]
    pub start: TurekHronStart,
    /// uy(A) of the eigenvector start [m].
    #[serde(default = "d_perturbation")]
    pub perturbation: f64,
    /// In-vacuo flag modes at whose frequencies `eigen` and `track` add shifts (at most 10).
    #[serde(default = "d_structural_shifts")]
    pub structural_shifts: usize,
}

impl TurekHronSection {
    /// Check every field; `s` names the section in the errors.
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.rho_f"), self.rho_f)?;
        positive(&format!("{s}.nu_f"), self.nu_f)?;
        positive(&format!("{s}.rho_s"), self.rho_s)?;
        positive(&format!("{s}.mu_s"), self.mu_s)?;
        if !(self.nu_s > -1.0 && self.nu_s < 0.5) {
            return Err(VelumError::case(format!("{s}.nu_s"), format!("must lie in (-1, 0.5) (got {})", self.nu_s)));
        }
        match self.model {
            TurekHronModel::Csm => non_negative(&format!("{s}.u_mean"), self.u_mean)?,
            TurekHronModel::Cfd | TurekHronModel::Fsi => positive(&format!("{s}.u_mean"), self.u_mean)?,
        }
        finite(&format!("{s}.gravity"), self.gravity)?;
        non_negative(&format!("{s}.ramp_time"), self.ramp_time)?;
        positive(&format!("{s}.perturbation"), self.perturbation)?;
        if self.structural_shifts > 10 {
            return Err(VelumError::case(format!("{s}.structural_shifts"), format!("at most 10 (got {})", self.structural_shifts)));
        }
        if let Some(m) = self.benchmark.model() {
            if m != self.model {
                return Err(VelumError::case(
                    format!("{s}.benchmark"),
                    format!("{:?} is a test of model {:?}, not {:?}", self.benchmark, m, self.model).to_lowercase(),
                ));
            }
        }
        Ok(())
    }

    /// `[mesh]` of a Turek-Hron case: only `level` and `sequence` apply.
    pub(crate) fn validate_mesh(mesh: &MeshSection) -> Result<()> {
        if let Some(s) = mesh.sequence.as_deref() {
            if crate::mesh::channel::MeshSequence::parse(s).is_none() {
                return Err(VelumError::case("mesh.sequence", format!("must be \"corner\" or \"uniform\" (got \"{s}\")")));
            }
        }
        if let Some(l) = mesh.level {
            if l == 0 || l > 8 {
                return Err(VelumError::case("mesh.level", format!("must be between 1 and 8 (got {l})")));
            }
        }
        for (field, set) in [
            ("elements", mesh.elements.is_some()),
            ("nx", mesh.nx.is_some()),
            ("ny", mesh.ny.is_some()),
            ("grading", mesh.grading.is_some()),
            ("grading_y", mesh.grading_y.is_some()),
        ] {
            if set {
                return Err(VelumError::case(
                    format!("mesh.{field}"),
                    "is not used by problems of kind turek_hron (only mesh.level and mesh.sequence)",
                ));
            }
        }
        Ok(())
    }
}
