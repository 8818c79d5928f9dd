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
//!   bench    figures          (feature "plots"; both use plots)
//!     \        |
//!      v       v
//!       studies               the library API: case in, typed result out;
//!      /   |    \              solver settings from the case (studies::settings)
//!     v    v     v
//!  models analysis |          models: meshes + kernels + constraints per scene
//!   |   \   |      |
//!   v    v  v      |
//!  mesh  physics   |          block meshes and node updates; element kernels
//!    \    /        |
//!     v  v         v
//!     case ----> solvers      case names the solvers' option enums (LuKind, ...)
//!                  |
//!                  v
//!   (models) --> system       the System and Parametric traits
//!                  |
//!                  v
//!   (models) --> assembly     dofs, constraints, pattern, scatter
//!                  |
//!                  v
//!   (mesh, physics) --> elements   shape functions, quadrature, kernel interface,
//!                                  the f64 / Taylor-jet number type of the kernels
//!
//!   error, io: leaves used from anywhere; plots uses io
//! ```
//!
//! Physics kernels compute element residuals r_e, K_e = dr_e/dq_e and
//! C_e = dr_e/d(dq_e/dt) (and r_e in Taylor jets, for the exact second and
//! third derivatives of the Hopf normal form) and know nothing of assembly; the assembler knows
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
