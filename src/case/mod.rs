//! Case files: the problem as data.
//!
//! A case is a TOML file (see `cases/`). It is parsed into [`Case`], a tree of
//! typed sections with `deny_unknown_fields`, after `--set a.b=value` overrides
//! have been applied to the raw TOML table. Every failure names the field:
//!
//! * missing file            -> `VelumError::CaseFile`
//! * malformed TOML          -> `VelumError::Case { field: <file>, .. }`
//! * unknown key, wrong type -> `VelumError::Case { field: "mesh.elemnts", .. }`
//! * non-physical value      -> `VelumError::Case { field: "beam.thickness", .. }`
//!
//! Units follow PROBLEM.md: in-vacuo cases use length l_flexible and time
//! l sqrt(rho_s/E_eff) (so Lambda^2 = 1); channel and FSI cases use length H,
//! velocity U, time H/U and fluid pressure mu U/H.

mod presets;
mod sections;
mod turek_hron;
pub use presets::{preset_text, PRESETS};
pub use sections::*;
pub use turek_hron::*;

use crate::error::{Result, VelumError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The kind of problem a case describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProblemKind {
    /// Geometrically nonlinear Kirchhoff-Love beam in vacuo (paper eqs 1-5).
    InvacuoBeam1d,
    /// Large-displacement 2-d solid plate in vacuo (paper eqs 6-7).
    InvacuoSolid2d,
    /// Channel flow past a rigid splitter plate (no structure dofs).
    Channel,
    /// Streamwise-periodic straight channel (Orr-Sommerfeld validation).
    OrrSommerfeld,
    /// Monolithic fluid-structure interaction: plate in channel flow.
    Fsi,
    /// The Turek-Hron (2006) benchmark: cylinder with an elastic flag (`[turek_hron]`, SI units).
    TurekHron,
}

impl ProblemKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            ProblemKind::InvacuoBeam1d => "invacuo_beam1d",
            ProblemKind::InvacuoSolid2d => "invacuo_solid2d",
            ProblemKind::Channel => "channel",
            ProblemKind::OrrSommerfeld => "orr_sommerfeld",
            ProblemKind::Fsi => "fsi",
            ProblemKind::TurekHron => "turek_hron",
        }
    }
}

/// `[problem]`: what is solved.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSection {
    pub kind: ProblemKind,
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
}

/// A whole case file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub problem: ProblemSection,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beam: Option<BeamSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solid: Option<SolidSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow: Option<FlowSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel: Option<ChannelSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fsi: Option<FsiSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turek_hron: Option<TurekHronSection>,
    #[serde(default)]
    pub mesh: MeshSection,
    #[serde(default)]
    pub load: LoadSection,
    #[serde(default)]
    pub time: TimeSection,
    #[serde(default)]
    pub eigen: EigenSection,
    #[serde(default)]
    pub newton: NewtonSection,
    #[serde(default)]
    pub linear: LinearSection,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<TrackSection>,
}

impl Case {
    /// Read, override and validate a case file.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Case> {
        let text = std::fs::read_to_string(path).map_err(|e| VelumError::CaseFile { path: path.to_path_buf(), source: e })?;
        Self::from_toml_str(&text, &path.display().to_string(), overrides)
    }

    /// Parse a case from TOML text (`origin` names the source in errors).
    pub fn from_toml_str(text: &str, origin: &str, overrides: &[String]) -> Result<Case> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                format!(" at line {line}")
            });
            VelumError::case(origin, format!("malformed TOML{}: {}", at.unwrap_or_default(), e.message().trim().replace('\n', " ")))
        })?;
        for ov in overrides {
            apply_override(&mut table, ov)?;
        }
        let value = toml::Value::Table(table);
        let case: Case = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let field = if path.is_empty() || path == "." { origin.to_string() } else { path };
            let msg = e.into_inner().to_string();
            // toml appends "in `section`" lines; the field path already says where
            let msg: Vec<&str> = msg.lines().filter(|l| !l.trim_start().starts_with("in `")).collect();
            VelumError::case(field, msg.join(" ").trim().to_string())
        })?;
        case.validate()?;
        Ok(case)
    }

    /// Check physical admissibility of every section present, and that the
    /// sections the kind needs are there.
    pub fn validate(&self) -> Result<()> {
        let kind = self.problem.kind;
        match kind {
            ProblemKind::InvacuoBeam1d => {
                let b = self.beam.as_ref().ok_or_else(|| VelumError::case("beam", "section [beam] is required for kind invacuo_beam1d"))?;
                b.validate("beam")?;
                self.mesh.validate_beam()?;
            }
            ProblemKind::InvacuoSolid2d => {
                let s =
                    self.solid.as_ref().ok_or_else(|| VelumError::case("solid", "section [solid] is required for kind invacuo_solid2d"))?;
                s.validate("solid")?;
                self.mesh.validate_solid()?;
            }
            ProblemKind::Channel | ProblemKind::OrrSommerfeld | ProblemKind::Fsi => {
                let f = self
                    .flow
                    .as_ref()
                    .ok_or_else(|| VelumError::case("flow", format!("section [flow] is required for kind {}", kind.as_str())))?;
                f.validate("flow")?;
                if let Some(c) = &self.channel {
                    c.validate("channel")?;
                }
                if kind == ProblemKind::Fsi {
                    let fsi = self.fsi.as_ref().ok_or_else(|| VelumError::case("fsi", "section [fsi] is required for kind fsi"))?;
                    fsi.validate("fsi")?;
                    match fsi.structure {
                        StructureModel::Beam1d => {
                            self.beam
                                .as_ref()
                                .ok_or_else(|| VelumError::case("beam", "fsi.structure = \"beam1d\" needs a [beam] section"))?
                                .validate("beam")?;
                        }
                        StructureModel::Solid2d => {
                            self.solid
                                .as_ref()
                                .ok_or_else(|| VelumError::case("solid", "fsi.structure = \"solid2d\" needs a [solid] section"))?
                                .validate("solid")?;
                        }
                    }
                }
                self.mesh.validate_channel()?;
            }
            ProblemKind::TurekHron => {
                let t = self
                    .turek_hron
                    .as_ref()
                    .ok_or_else(|| VelumError::case("turek_hron", "section [turek_hron] is required for kind turek_hron"))?;
                t.validate("turek_hron")?;
                TurekHronSection::validate_mesh(&self.mesh)?;
            }
        }
        self.load.validate()?;
        self.time.validate()?;
        self.eigen.validate()?;
        self.newton.validate()?;
        if let Some(t) = &self.track {
            t.validate("track")?;
        }
        Ok(())
    }

    /// The case's name, falling back to its kind.
    pub fn name(&self) -> &str {
        if self.problem.name.is_empty() {
            self.problem.kind.as_str()
        } else {
            &self.problem.name
        }
    }

    /// The resolved case as JSON (written into every summary.json).
    pub(crate) fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

/// Apply one `a.b.c=value` override to a raw TOML table. The value is parsed
/// as a TOML value (`64`, `0.2`, `"bdf2"`, `[1, 2]`, `true`); anything that
/// does not parse is taken as a bare string (`--set time.scheme=bdf2`).
pub(crate) fn apply_override(table: &mut toml::Table, ov: &str) -> Result<()> {
    let (path, raw) = ov.split_once('=').ok_or_else(|| VelumError::case(ov, "override must look like section.field=value"))?;
    let path = path.trim();
    let raw = raw.trim();
    if path.is_empty() || path.split('.').any(|p| p.is_empty()) {
        return Err(VelumError::case(ov, "override path must be like section.field"));
    }
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        if i + 1 == parts.len() {
            cur.insert(part.to_string(), value);
            return Ok(());
        }
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(VelumError::case(parts[..=i].join("."), "is a value, not a section; cannot set a field inside it")),
        };
    }
    Ok(())
}

/// Helpers for validation messages.
pub(crate) fn positive(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(VelumError::case(field, format!("must be a positive finite number (got {v})")));
    }
    Ok(())
}
pub(crate) fn non_negative(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(VelumError::case(field, format!("must be a finite number >= 0 (got {v})")));
    }
    Ok(())
}
pub(crate) fn finite(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(VelumError::case(field, format!("must be finite (got {v})")));
    }
    Ok(())
}
/// A count in `[min, max]`: the upper bounds stop a typo or a fuzzed value
/// (9223372036854775807 steps) before it allocates or loops for ever.
pub(crate) fn count_in(field: &str, v: usize, min: usize, max: usize) -> Result<()> {
    at_least(field, v, min)?;
    if v > max {
        return Err(VelumError::case(field, format!("must be at most {max} (got {v})")));
    }
    Ok(())
}
pub(crate) fn at_least(field: &str, v: usize, min: usize) -> Result<()> {
    if v < min {
        return Err(VelumError::case(field, format!("must be at least {min} (got {v})")));
    }
    Ok(())
}
