//! Models: a case turned into kernels, raw dofs, constraints and an assembler.
//! Each model implements [`crate::system::System`] so that every solver can
//! work on it, plus the observables its commands report.

pub mod beam1d;
pub mod channel;
pub mod fields;
pub mod fsi;
pub mod solid2d;
pub mod turek_hron;

use crate::mesh::channel::FluidMesh;
use crate::system::System;
use faer::c64;
use serde::Serialize;

/// The fields of a monolithic FSI system (a fluid on a moving mesh and a
/// structure), in the order of their raw dofs: both scenes' FSI models.
pub(crate) const FSI_FIELDS: [&str; 5] = ["fluid velocity", "fluid pressure", "mesh", "structure position", "structure velocity"];

/// (1 - cos(pi t / tr))/2 for 0 < t < tr and its rate: the inflow ramp of both
/// FSI scenes (1 and 0 for tr = 0 or t >= tr).
pub(crate) fn cosine_ramp(t: f64, tr: f64) -> (f64, f64) {
    if tr <= 0.0 || t >= tr {
        return (1.0, 0.0);
    }
    if t <= 0.0 {
        return (0.0, 0.0);
    }
    let a = std::f64::consts::PI / tr;
    (0.5 * (1.0 - (a * t).cos()), 0.5 * a * (a * t).sin())
}

/// The `System` field methods of a monolithic FSI model (inside its
/// `system_on_assembler!` block): `field_names` ([`FSI_FIELDS`]), `dof_field`
/// through the model's `raw_field` of the raw dof, and `error_unit`
/// ([`fsi_error_unit`]).
macro_rules! fsi_field_methods {
    () => {
        fn field_names(&self) -> Vec<&'static str> {
            $crate::models::FSI_FIELDS.to_vec()
        }
        fn dof_field(&self, j: usize) -> usize {
            self.raw_field(self.asm.map.raw_index(j))
        }
        fn error_unit(&self, field: usize) -> Option<usize> {
            $crate::models::fsi_error_unit(field)
        }
    };
}
pub(crate) use fsi_field_methods;

/// The unit of field `field` of an FSI system in error-controlled steps
/// ([`System::error_unit`]): the fluid's and the structure's velocities share
/// one (no slip makes them one quantity on the interface, and the structure's
/// alone is tiny near a steady state), the structure's positions are their
/// own, the mesh (2) does not count (its unknowns follow the structure's
/// through the node update); the pressure is algebraic and never counts.
pub(crate) fn fsi_error_unit(field: usize) -> Option<usize> {
    match field {
        0 | 4 => Some(0),
        2 => None,
        f => Some(f),
    }
}

/// Why fluid node positions `pos` are not admissible: an inverted element.
pub(crate) fn inverted_element(fluid: &FluidMesh, pos: &[[f64; 2]]) -> Option<String> {
    let st = fluid.min_jacobian(pos);
    if st.min_det > 0.0 {
        None
    } else {
        Some(format!("the fluid mesh's element {} is inverted (det J = {:.3e})", st.element, st.min_det))
    }
}

/// The fluid mesh's worst element at positions `pos`: its det J / det J_0 and whether it is inverted.
pub(crate) fn mesh_quality(fluid: &FluidMesh, pos: &[[f64; 2]]) -> String {
    let st = fluid.min_jacobian(pos);
    format!(
        "fluid mesh: smallest det J / det J_0 = {:.3e} (element {}{})",
        st.min_ratio,
        st.element,
        if st.min_det > 0.0 { "" } else { ", INVERTED" }
    )
}

/// What an unknown is: the field, the node (of the field's own mesh or
/// station list) and the component, for exported matrices.
#[derive(Debug, Clone, Serialize)]
pub struct DofLabel {
    pub field: &'static str,
    pub node: usize,
    pub component: usize,
}

/// What a model reports about its discretisation (in every summary.json).
#[derive(Debug, Clone, Serialize)]
pub struct ModelInfo {
    pub model: String,
    pub mesh: String,
    pub elements: usize,
    pub nodes: usize,
    pub unknowns: usize,
    pub nonzeros: usize,
    pub parameters: ModelParameters,
}

/// The parameters of a model as summary.json reports them.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ModelParameters {
    Beam {
        length: f64,
        thickness: f64,
        lambda_sq: f64,
        gauss_points: usize,
    },
    Solid {
        length: f64,
        thickness: f64,
        poisson: f64,
        lambda_sq: f64,
        constitutive: crate::case::Constitutive,
        gauss_points: usize,
        #[serde(rename = "rigidity_B")]
        rigidity_b: f64,
        nx: usize,
        ny: usize,
        grading: f64,
        grading_y: f64,
    },
    Channel {
        params: channel::ChannelFlowParams,
        geometry: crate::mesh::channel::ChannelGeom,
        variant: crate::mesh::channel::ChannelVariant,
        level: u32,
        plate_x_stations: Vec<f64>,
        plate_y_stations: Vec<f64>,
    },
    Periodic {
        re: f64,
        alpha: f64,
        body_force: [f64; 2],
    },
    Fsi {
        params: fsi::FsiParams,
        geometry: crate::mesh::channel::ChannelGeom,
        level: u32,
        invacuo_omega: [f64; 3],
    },
    TurekHron {
        params: turek_hron::TurekHronParams,
        groups: turek_hron::TurekHronGroups,
        geometry: crate::mesh::turek_hron::TurekHronGeometry,
        level: Option<u32>,
    },
}

/// Whether a structural mode bends or stretches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// More than half of the position amplitude is transverse (y).
    Bending,
    /// Mostly axial (x).
    Axial,
}

impl ModeKind {
    /// Bending when the transverse share exceeds 1/2.
    pub(crate) fn from_share(transverse_share: f64) -> Self {
        if transverse_share > 0.5 {
            ModeKind::Bending
        } else {
            ModeKind::Axial
        }
    }
}

impl std::fmt::Display for ModeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ModeKind::Bending => "bending",
            ModeKind::Axial => "axial",
        })
    }
}

/// Classification of a structural eigenvector.
#[derive(Debug, Clone, Serialize)]
pub struct ModeLabel {
    /// Share of the position amplitude that is transverse (y).
    pub transverse_share: f64,
    pub kind: ModeKind,
}

/// A structure in vacuo (beam or 2-d plate): what the in-vacuo commands need.
pub trait InVacuoModel: System {
    fn info(&self) -> ModelInfo;
    /// The undeformed state at rest.
    fn initial_state(&self) -> Vec<f64>;
    /// Scale the external load (0 = unloaded).
    fn set_load_factor(&mut self, f: f64);
    /// Centreline tip position.
    fn tip(&self, q: &[f64]) -> [f64; 2];
    /// (kinetic, strain) energy.
    fn energy(&self, q: &[f64]) -> (f64, f64);
    /// Centreline samples (xi, x, y).
    fn centreline(&self, q: &[f64]) -> Vec<[f64; 3]>;
    /// Transverse/axial label of an eigenvector (complex, on the free unknowns).
    fn classify(&self, x: &[c64]) -> ModeLabel;
    /// (length l, thickness h, Lambda^2, stiffness factor) for Euler-Bernoulli
    /// theory omega_n = b_n^2 h/(l^2 sqrt(12 Lambda^2 * factor)) (factor = 1 for
    /// the beam, 1 - nu^2 for the plane-strain plate with stresses on E).
    fn beam_theory(&self) -> (f64, f64, f64, f64);
    /// Field, node and component of each unknown (exported matrices).
    fn dof_labels(&self) -> Vec<DofLabel>;
    /// The (deformed) state q as a VTK grid; None when the model has no VTK
    /// output (the default).
    fn vtk(&self, _q: &[f64]) -> crate::error::Result<Option<crate::io::vtk::UnstructuredGrid>> {
        Ok(None)
    }
}

pub use solid2d::build_solid2d_invacuo;
