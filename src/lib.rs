//! velum: linear stability of a flexible cantilevered plate in viscous channel
//! flow (the soft-palate analogue of Elliott, Lucey & Heil).
//!
//! Architecture (arrows point to what a layer may use):
//!
//! ```text
//!   cli, commands  ->  models  ->  physics (kernels), mesh
//!        |               |  \
//!        v               v   -> assembly (dof maps, constraints, pattern, scatter)
//!   output, plots     solvers (System trait: newton, time, eigen, continuation)
//!                     analysis (fits, reference solutions)
//! ```
//!
//! Physics kernels compute element residuals r_e, K_e = dr_e/dq_e and
//! C_e = dr_e/d(dq_e/dt) and know nothing of assembly; the assembler knows
//! nothing of physics; solvers see only [`solvers::System`]. Cases are data
//! ([`case::Case`]); parameters travel as typed structs.

pub mod analysis;
pub mod assembly;
pub mod case;
pub mod cli;
pub mod commands;
pub mod error;
pub mod mesh;
pub mod models;
pub mod output;
pub mod physics;
pub mod plots;
pub mod solvers;
pub mod vtk;

pub use error::{Result, VelumError};
