//! The 2-d plate in vacuo (issue 3). Placeholder.

use super::InVacuoModel;
use crate::case::Case;
use crate::error::{Result, VelumError};

/// Build the in-vacuo 2-d plate model of a case.
pub fn build_solid2d_invacuo(_case: &Case) -> Result<Box<dyn InVacuoModel>> {
    Err(VelumError::solver("invacuo_solid2d", "the 2-d solid model is not built yet"))
}
