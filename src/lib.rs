//! velum: linear stability of a flexible cantilevered plate in viscous channel
//! flow (the soft-palate analogue of Elliott, Lucey & Heil).
//!
//! Rooms and the direction of their imports (an arrow points to what a room
//! may use; no cycles):
//!
//! ```text
//!   cli (feature "cli": the velum binary's verbs)
//!    |        \
//!    v         v
//!   bench    figures          (feature "plots")
//!     \        |
//!      v       v
//!       studies               the library API: case in, typed result out
//!          |
//!          v
//!   models  solvers  analysis
//!      |   \    |
//!      v    v   v
//!   physics  mesh  assembly   kernels, block meshes, dof maps and scatter
//!
//!   case, error, io, plots: leaves used from anywhere above them
//! ```
//!
//! Physics kernels compute element residuals r_e, K_e = dr_e/dq_e and
//! C_e = dr_e/d(dq_e/dt) and know nothing of assembly; the assembler knows
//! nothing of physics; solvers see only [`system::System`]. Cases are data
//! ([`case::Case`]); parameters travel as typed structs. [`studies`] is the
//! entry point for library users.

pub mod analysis;
pub mod assembly;
pub mod case;
pub mod elements;
pub mod error;
pub mod io;
pub mod mesh;
pub mod models;
pub mod physics;
pub mod solvers;
pub mod studies;
pub mod system;

#[cfg(feature = "plots")]
pub mod bench;
#[cfg(feature = "plots")]
pub mod figures;
#[cfg(feature = "plots")]
pub mod plots;

#[cfg(feature = "cli")]
pub mod cli;

pub use error::{Result, VelumError};
