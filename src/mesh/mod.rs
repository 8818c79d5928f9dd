//! Structured meshes of the scene: the beam line, the plate block and the
//! channel blocks, with their algebraic node updates.

pub mod channel;
pub mod grading;
pub mod node_update;
pub mod plate;
pub mod prolong;
pub mod rect;
pub mod turek_hron;
