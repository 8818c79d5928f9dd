//! Channel-flow commands (kinds `channel` and `orr_sommerfeld`, issue 4). Placeholder.

use crate::case::Case;
use crate::cli::CaseArgs;
use crate::error::{Result, VelumError};
use crate::output::OutDir;

pub fn cmd_steady(case: &Case, _args: &CaseArgs, _out: &OutDir) -> Result<()> {
    Err(VelumError::solver("steady", format!("not available for kind {} yet", case.problem.kind.as_str())))
}
pub fn cmd_run(case: &Case, _args: &CaseArgs, _out: &OutDir) -> Result<()> {
    Err(VelumError::solver("run", format!("not available for kind {} yet", case.problem.kind.as_str())))
}
pub fn cmd_eigen(case: &Case, _args: &CaseArgs, _out: &OutDir, _export: Option<&std::path::Path>) -> Result<()> {
    Err(VelumError::solver("eigen", format!("not available for kind {} yet", case.problem.kind.as_str())))
}
pub fn cmd_check_jacobian(case: &Case, _args: &CaseArgs, _out: &OutDir, _eps: f64, _perturb: f64) -> Result<()> {
    Err(VelumError::solver("check-jacobian", format!("not available for kind {} yet", case.problem.kind.as_str())))
}
