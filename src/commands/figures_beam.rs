//! Figures (figures_beam). Placeholder.
use crate::error::Result;
use std::path::Path;
/// Names of the figures this module draws.
pub const FIGURES: &[&str] = &[];
/// Draw figure `name` into `out`.
pub fn draw(name: &str, out: &Path, quiet: bool) -> Result<()> { let _ = (name, out, quiet); Ok(()) }
