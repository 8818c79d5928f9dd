//! `velum plot <figure>`: regenerate the paper's figures.

use crate::error::{Result, VelumError};
use std::path::Path;

pub fn cmd_plot(figure: &str, out: &Path, quiet: bool) -> Result<()> {
    let _ = (out, quiet);
    Err(VelumError::solver("plot", format!("unknown figure {figure}")))
}
