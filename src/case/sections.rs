//! The typed sections of a case file. Each section validates itself and names
//! the offending field as `section.field`.

use super::{at_least, count_in, finite, non_negative, positive};
use crate::error::{Result, VelumError};
/// The solver options a case names are the solvers' own types.
pub use crate::solvers::eigen::KrylovMethod;
pub use crate::solvers::linear::LuKind;
pub use crate::solvers::normal_form::Derivatives;
pub use crate::solvers::time::{StepNewton, StepPredictor, TimeScheme};
pub use crate::solvers::track::Refine;
use serde::{Deserialize, Serialize};

fn d_one() -> f64 {
    1.0
}
fn d_beam_thickness() -> f64 {
    1.0 / 32.0
}
fn d_poisson() -> f64 {
    0.3333
}
fn d_quad() -> usize {
    5
}

/// `[beam]`: geometrically nonlinear Kirchhoff-Love beam (paper eq. 1).
/// Lengths in the case's length unit (in vacuo: l_flexible, FSI: H).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamSection {
    /// Undeformed length l of the flexible part.
    #[serde(default = "d_one")]
    pub length: f64,
    /// Thickness h (enters the bending stiffness h^2/12 relative to stretching).
    #[serde(default = "d_beam_thickness")]
    pub thickness: f64,
    /// Poisson ratio nu (only used to convert to/from the 2-d plate: E_eff = E/(1-nu^2)).
    #[serde(default = "d_poisson")]
    pub poisson: f64,
    /// Inertia parameter Lambda^2 (eq. 5). In vacuo 1. In FSI cases it is
    /// derived from `[fsi]` and must not be given here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda_sq: Option<f64>,
    /// Gauss points per element.
    #[serde(default = "d_quad")]
    pub quadrature: usize,
}

impl BeamSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.length"), self.length)?;
        positive(&format!("{s}.thickness"), self.thickness)?;
        if self.thickness >= self.length {
            return Err(VelumError::case(format!("{s}.thickness"), "must be smaller than the length"));
        }
        finite(&format!("{s}.poisson"), self.poisson)?;
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(VelumError::case(format!("{s}.poisson"), format!("must lie in (-1, 0.5) (got {})", self.poisson)));
        }
        if let Some(l) = self.lambda_sq {
            non_negative(&format!("{s}.lambda_sq"), l)?;
        }
        if !(2..=12).contains(&self.quadrature) {
            return Err(VelumError::case(
                format!("{s}.quadrature"),
                format!("must be between 2 and 12 Gauss points (got {})", self.quadrature),
            ));
        }
        Ok(())
    }
    /// Lambda^2 (1 when not given).
    pub fn lambda_sq(&self) -> f64 {
        self.lambda_sq.unwrap_or(1.0)
    }
}

/// Constitutive law of the 2-d solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Constitutive {
    /// St Venant-Kirchhoff: S = lambda tr(E) I + 2 mu E (linear in Green strain).
    #[default]
    Svk,
    /// Compressible neo-Hookean.
    NeoHookean,
}

/// `[solid]`: 2-d large-displacement plate (paper eq. 6), plane strain,
/// stresses on E.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidSection {
    #[serde(default = "d_one")]
    pub length: f64,
    #[serde(default = "d_beam_thickness")]
    pub thickness: f64,
    #[serde(default = "d_poisson")]
    pub poisson: f64,
    /// Inertia parameter Lambda^2 (eq. 7); derived from `[fsi]` in FSI cases.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda_sq: Option<f64>,
    #[serde(default)]
    pub constitutive: Constitutive,
}

impl SolidSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.length"), self.length)?;
        positive(&format!("{s}.thickness"), self.thickness)?;
        if self.thickness >= self.length {
            return Err(VelumError::case(format!("{s}.thickness"), "must be smaller than the length"));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(VelumError::case(format!("{s}.poisson"), format!("must lie in (-1, 0.5) (got {})", self.poisson)));
        }
        if let Some(l) = self.lambda_sq {
            non_negative(&format!("{s}.lambda_sq"), l)?;
        }
        Ok(())
    }
    pub fn lambda_sq(&self) -> f64 {
        self.lambda_sq.unwrap_or(1.0)
    }
}

/// `[mesh]`: resolution. Which fields apply depends on the problem kind.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Number of beam elements (1-d beam).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elements: Option<usize>,
    /// Elements along the plate (2-d solid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nx: Option<usize>,
    /// Elements across the thickness (2-d solid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ny: Option<usize>,
    /// Grading ratio (largest / smallest element), >= 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grading: Option<f64>,
    /// 2-d solid: grading across the thickness (largest / smallest element),
    /// symmetric towards both faces; needs an even `ny` when > 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grading_y: Option<f64>,
    /// Refinement level of the channel mesh (1 = coarsest); each level doubles
    /// the elements in both directions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<u32>,
    /// Channel mesh level sequence: "corner" (default; power-law refinement
    /// at the plate's tip and clamp, levels 0..8) or "uniform" (the old
    /// fixed geometric grading `grading`, default 3, levels 1..8). Without
    /// this field, giving `grading` selects "uniform". Turek-Hron: "corner"
    /// (default; towards the flag's corners, levels 1..8) or "uniform".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<String>,
}

impl MeshSection {
    fn reject(&self, field: &str, set: bool, kind: &str) -> Result<()> {
        if set {
            return Err(VelumError::case(format!("mesh.{field}"), format!("is not used by problems of kind {kind}")));
        }
        Ok(())
    }
    pub(crate) fn validate_beam(&self) -> Result<()> {
        let n = self.elements.ok_or_else(|| VelumError::case("mesh.elements", "is required for the 1-d beam"))?;
        at_least("mesh.elements", n, 1)?;
        if n > 100_000 {
            return Err(VelumError::case("mesh.elements", format!("{n} is unreasonably many beam elements")));
        }
        if let Some(g) = self.grading {
            grading_ok(g)?;
        }
        self.reject("nx", self.nx.is_some(), "invacuo_beam1d")?;
        self.reject("ny", self.ny.is_some(), "invacuo_beam1d")?;
        self.reject("grading_y", self.grading_y.is_some(), "invacuo_beam1d")?;
        self.reject("level", self.level.is_some(), "invacuo_beam1d")?;
        self.reject("sequence", self.sequence.is_some(), "invacuo_beam1d")?;
        Ok(())
    }
    pub(crate) fn validate_solid(&self) -> Result<()> {
        let nx = self.nx.ok_or_else(|| VelumError::case("mesh.nx", "is required for the 2-d solid"))?;
        let ny = self.ny.ok_or_else(|| VelumError::case("mesh.ny", "is required for the 2-d solid"))?;
        count_in("mesh.nx", nx, 1, 10_000)?;
        count_in("mesh.ny", ny, 1, 10_000)?;
        if let Some(g) = self.grading {
            grading_ok(g)?;
        }
        if let Some(g) = self.grading_y {
            grading_ok(g).map_err(|_| VelumError::case("mesh.grading_y", format!("must be a ratio between 1 and 1000 (got {g})")))?;
            if g > 1.0 && ny % 2 != 0 {
                return Err(VelumError::case("mesh.grading_y", format!("needs an even mesh.ny (got {ny})")));
            }
        }
        self.reject("elements", self.elements.is_some(), "invacuo_solid2d")?;
        self.reject("level", self.level.is_some(), "invacuo_solid2d")?;
        self.reject("sequence", self.sequence.is_some(), "invacuo_solid2d")?;
        Ok(())
    }
    pub(crate) fn validate_channel(&self) -> Result<()> {
        let uniform = match self.sequence.as_deref() {
            None => self.grading.is_some(),
            Some("corner") => {
                if self.grading.is_some() {
                    return Err(VelumError::case(
                        "mesh.grading",
                        "applies to mesh.sequence = \"uniform\" only (the corner sequence has fixed power-law grading)",
                    ));
                }
                false
            }
            Some("uniform") => true,
            Some(s) => return Err(VelumError::case("mesh.sequence", format!("must be \"corner\" or \"uniform\" (got \"{s}\")"))),
        };
        if let Some(l) = self.level {
            let lmin = if uniform { 1 } else { 0 };
            if l < lmin || l > 8 {
                return Err(VelumError::case(
                    "mesh.level",
                    format!(
                        "must be between {lmin} and 8 for mesh.sequence = \"{}\" (got {l})",
                        if uniform { "uniform" } else { "corner" }
                    ),
                ));
            }
        }
        if let Some(n) = self.elements {
            count_in("mesh.elements", n, 1, 100_000)?;
        }
        if let Some(n) = self.nx {
            count_in("mesh.nx", n, 1, 100_000)?;
        }
        if let Some(n) = self.ny {
            count_in("mesh.ny", n, 1, 100_000)?;
        }
        if let Some(g) = self.grading {
            grading_ok(g)?;
        }
        Ok(())
    }
}

fn grading_ok(g: f64) -> Result<()> {
    if !(g.is_finite() && (1.0..=1000.0).contains(&g)) {
        return Err(VelumError::case("mesh.grading", format!("must be a ratio between 1 and 1000 (got {g})")));
    }
    Ok(())
}

/// Kind of external load used for steady (pre-)deformation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LoadKind {
    #[default]
    None,
    /// Mode-n load of paper eq. 16 (linear theory gives the n-th cantilever
    /// mode with tip amplitude `amplitude`).
    Mode,
    /// Tip point load of fixed direction, magnitude `value` = P l^2 / B.
    Tip,
    /// Uniform transverse load of fixed direction, `value` = q l^3 / B.
    Uniform,
}

fn d_mode() -> usize {
    2
}
fn d_incr() -> usize {
    1
}
fn d_dir() -> [f64; 2] {
    [0.0, 1.0]
}

/// `[load]`: the steady load and how it is applied.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSection {
    #[serde(default)]
    pub kind: LoadKind,
    /// Mode number n (1..5) for `kind = "mode"`.
    #[serde(default = "d_mode")]
    pub mode: usize,
    /// Tip amplitude eta0 / l of the linear mode shape (`kind = "mode"`).
    #[serde(default)]
    pub amplitude: f64,
    /// Load magnitude for `tip` (P l^2/B) and `uniform` (q l^3/B).
    #[serde(default)]
    pub value: f64,
    /// Direction of `tip` and `uniform` loads (normalised).
    #[serde(default = "d_dir")]
    pub direction: [f64; 2],
    /// Number of equal load increments (continuation steps).
    #[serde(default = "d_incr")]
    pub increments: usize,
}

impl Default for LoadSection {
    fn default() -> Self {
        LoadSection { kind: LoadKind::None, mode: 2, amplitude: 0.0, value: 0.0, direction: [0.0, 1.0], increments: 1 }
    }
}

impl LoadSection {
    pub fn validate(&self) -> Result<()> {
        if !(1..=5).contains(&self.mode) {
            return Err(VelumError::case("load.mode", format!("must be 1..5 (got {})", self.mode)));
        }
        finite("load.amplitude", self.amplitude)?;
        finite("load.value", self.value)?;
        count_in("load.increments", self.increments, 1, 1_000_000)?;
        let n = (self.direction[0].powi(2) + self.direction[1].powi(2)).sqrt();
        if !(n.is_finite() && n > 0.0) {
            return Err(VelumError::case("load.direction", "must be a non-zero finite 2-vector"));
        }
        Ok(())
    }
}

fn d_theta() -> f64 {
    0.5
}
fn d_dt() -> f64 {
    0.01
}
fn d_steps() -> usize {
    100
}
fn d_ramp() -> usize {
    0
}

/// `[time]`: transient runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    #[serde(default)]
    pub scheme: TimeScheme,
    #[serde(default = "d_theta")]
    pub theta: f64,
    #[serde(default = "d_dt")]
    pub dt: f64,
    #[serde(default = "d_steps")]
    pub steps: usize,
    /// Steps over which the inflow is ramped up from zero (FSI, the paper's 20).
    #[serde(default = "d_ramp")]
    pub ramp_steps: usize,
    /// Write every n-th step to the trace.
    #[serde(default = "d_one_usize")]
    pub output_every: usize,
    /// With `--vtk`: write the fields every n-th step (default: `output_every`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vtk_every: Option<usize>,
    /// Newton iteration of a step: `simplified` (the LU of the Newton matrix is
    /// kept across iterations and steps, refactorised when the contraction
    /// rate exceeds `refactor_rate`) or `full` (a fresh LU every iteration).
    #[serde(default)]
    pub newton: StepNewton,
    /// Residual contraction rate per simplified-Newton iteration above which
    /// the Newton matrix is refactorised at the current iterate.
    #[serde(default = "d_refactor_rate")]
    pub refactor_rate: f64,
    /// Relative residual tolerance of a time step's Newton iteration (default:
    /// `newton.tol`). A step's Newton error is about this times the step's
    /// change of state, so 1e-8 already lies far below the local truncation
    /// error of any useful dt, while `newton.tol` also serves steady solves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_tol: Option<f64>,
    /// Start of a fixed step's Newton iteration: `previous` (q_n, the
    /// default) or `extrapolate` (the linear extrapolation 2 q_n - q_{n-1} of
    /// the differential unknowns, error O(dt^2): fewer iterations, but a
    /// residual test relative to a smaller initial residual).
    #[serde(default, skip_serializing_if = "StepPredictor::is_default")]
    pub predictor: StepPredictor,
    /// Depth of the Anderson acceleration of the simplified Newton iteration
    /// (the last `anderson` steps combined; 0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub anderson: usize,
    /// A step whose Newton iteration fails is retried as 2, 4, ... substeps
    /// covering the same interval, at most 2^max_splits of them, before the run
    /// is declared stopped.
    #[serde(default = "d_max_splits")]
    pub max_splits: usize,
    /// Error-controlled steps: the local error estimate per field relative to
    /// the field's scale is kept below this (midpoint / theta; none: fixed steps
    /// of `dt`). `dt` is then the first step and `steps * dt` the end time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Smallest and largest step of error control (default dt/1e6 and 64 dt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    /// `velum run` writes a checkpoint every n steps (0: not by steps) ...
    #[serde(default)]
    pub checkpoint_every: usize,
    /// ... and every this many seconds of wall time (0: not by time).
    #[serde(default = "d_checkpoint_seconds")]
    pub checkpoint_seconds: f64,
}
fn is_zero(n: &usize) -> bool {
    *n == 0
}
fn d_checkpoint_seconds() -> f64 {
    300.0
}
fn d_one_usize() -> usize {
    1
}
fn d_refactor_rate() -> f64 {
    0.1
}
fn d_max_splits() -> usize {
    4
}

impl Default for TimeSection {
    fn default() -> Self {
        TimeSection {
            scheme: TimeScheme::Midpoint,
            theta: 0.5,
            dt: 0.01,
            steps: 100,
            ramp_steps: 0,
            output_every: 1,
            vtk_every: None,
            newton: StepNewton::default(),
            refactor_rate: d_refactor_rate(),
            max_splits: d_max_splits(),
            newton_tol: None,
            predictor: StepPredictor::default(),
            anderson: 0,
            tol: None,
            dt_min: None,
            dt_max: None,
            checkpoint_every: 0,
            checkpoint_seconds: d_checkpoint_seconds(),
        }
    }
}

impl TimeSection {
    pub fn validate(&self) -> Result<()> {
        positive("time.dt", self.dt)?;
        count_in("time.steps", self.steps, 1, 100_000_000)?;
        count_in("time.anderson", self.anderson, 0, 50)?;
        if !(self.refactor_rate > 0.0 && self.refactor_rate < 1.0) {
            return Err(VelumError::case("time.refactor_rate", format!("must lie in (0, 1) (got {})", self.refactor_rate)));
        }
        crate::case::non_negative("time.checkpoint_seconds", self.checkpoint_seconds)?;
        if let Some(t) = self.tol {
            positive("time.tol", t)?;
            if self.scheme == TimeScheme::Bdf2 {
                return Err(VelumError::case("time.tol", "error control needs time.scheme = \"midpoint\" or \"theta\" (not bdf2)"));
            }
        }
        if let Some(v) = self.newton_tol {
            positive("time.newton_tol", v)?;
        }
        if let Some(v) = self.dt_min {
            positive("time.dt_min", v)?;
        }
        if let Some(v) = self.dt_max {
            positive("time.dt_max", v)?;
        }
        if self.max_splits > 20 {
            return Err(VelumError::case("time.max_splits", format!("at most 20 (2^20 substeps; got {})", self.max_splits)));
        }
        at_least("time.output_every", self.output_every, 1)?;
        if let Some(v) = self.vtk_every {
            at_least("time.vtk_every", v, 1)?;
        }
        if !(self.theta >= 0.5 && self.theta <= 1.0) {
            return Err(VelumError::case("time.theta", format!("must lie in [0.5, 1] for stability (got {})", self.theta)));
        }
        Ok(())
    }
}

/// `[linear]`: the sparse direct solver (faer's LU; fill-reducing ordering by `lu`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct LinearSection {
    #[serde(default)]
    pub lu: LuKind,
}

fn d_nev() -> usize {
    6
}
fn d_tol() -> f64 {
    1e-10
}
fn d_shifts() -> Vec<[f64; 2]> {
    vec![[0.0, 0.0]]
}

/// `[eigen]`: shift-invert Krylov-Schur parameters.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EigenSection {
    /// Eigenvalues wanted per shift.
    #[serde(default = "d_nev")]
    pub nev: usize,
    /// Shifts [re, im] (lambda units of the case).
    #[serde(default = "d_shifts")]
    pub shifts: Vec<[f64; 2]>,
    /// Relative convergence tolerance (on the shift-inverted spectrum, scaled by |nu_max|).
    #[serde(default = "d_tol")]
    pub tol: f64,
    /// Krylov subspace size (0: automatic, max(2 nev + 16, 28) for velum's Krylov-Schur).
    #[serde(default)]
    pub max_dim: usize,
    /// Krylov-Schur restarts.
    #[serde(default = "d_restarts")]
    pub max_restarts: usize,
    /// Krylov-Schur implementation: "velum" (default) or "faer".
    #[serde(default)]
    pub method: KrylovMethod,
    /// Reuse the numeric LU storage between shift-invert solves on one pattern.
    #[serde(default = "d_true")]
    pub reuse_lu: bool,
}
fn d_restarts() -> usize {
    1000
}

impl Default for EigenSection {
    fn default() -> Self {
        EigenSection { nev: 6, shifts: d_shifts(), tol: 1e-10, max_dim: 0, max_restarts: 1000, method: KrylovMethod::Velum, reuse_lu: true }
    }
}

impl EigenSection {
    pub fn validate(&self) -> Result<()> {
        count_in("eigen.nev", self.nev, 1, 1_000)?;
        count_in("eigen.max_dim", self.max_dim, 0, 100_000)?;
        count_in("eigen.max_restarts", self.max_restarts, 0, 1_000_000)?;
        if self.shifts.is_empty() {
            return Err(VelumError::case("eigen.shifts", "needs at least one shift [re, im]"));
        }
        for (i, s) in self.shifts.iter().enumerate() {
            if !(s[0].is_finite() && s[1].is_finite()) {
                return Err(VelumError::case(format!("eigen.shifts[{i}]"), "must be finite"));
            }
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return Err(VelumError::case("eigen.tol", format!("must lie in (0, 1) (got {})", self.tol)));
        }
        if self.max_dim != 0 && self.max_dim < self.nev + 2 {
            return Err(VelumError::case("eigen.max_dim", "must exceed nev + 1 (or be 0 for automatic)"));
        }
        Ok(())
    }
}

fn d_ntol() -> f64 {
    1e-10
}
fn d_nit() -> usize {
    25
}

/// `[newton]`: nonlinear solver.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonSection {
    /// Converged when the max-norm of the residual is below `tol` times that of
    /// the initial guess (relative: the load increment, the time step's imbalance) ...
    #[serde(default = "d_ntol")]
    pub tol: f64,
    /// ... or below `atol` (absolute; 0 = off) ...
    #[serde(default)]
    pub atol: f64,
    /// ... or the max-norm of the update is below `step_tol` (relative to the
    /// state) with the residual down by at least sqrt(tol).
    #[serde(default = "d_steptol")]
    pub step_tol: f64,
    #[serde(default = "d_nit")]
    pub max_iter: usize,
}
fn d_steptol() -> f64 {
    1e-12
}

impl Default for NewtonSection {
    fn default() -> Self {
        NewtonSection { tol: 1e-10, atol: 0.0, step_tol: 1e-12, max_iter: 25 }
    }
}

impl NewtonSection {
    pub fn validate(&self) -> Result<()> {
        positive("newton.tol", self.tol)?;
        if !(self.tol < 1.0) {
            return Err(VelumError::case("newton.tol", format!("is relative to the initial residual: must be below 1 (got {})", self.tol)));
        }
        non_negative("newton.atol", self.atol)?;
        positive("newton.step_tol", self.step_tol)?;
        count_in("newton.max_iter", self.max_iter, 1, 100_000)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Fluid, channel, FSI and tracking sections.

fn d_re() -> f64 {
    25.2
}

/// `[flow]`: nondimensional flow parameters (scales H, U, H/U, mu U/H).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// Reynolds number Re = rho_f U H / mu.
    #[serde(default = "d_re")]
    pub re: f64,
    /// Strouhal number St (1 in the paper).
    #[serde(default = "d_one")]
    pub st: f64,
    /// Mean velocity of inlet 1 (upper), in units of U.
    #[serde(default = "d_one")]
    pub u_upper: f64,
    /// Mean velocity of inlet 2 (lower), in units of U.
    #[serde(default = "d_one")]
    pub u_lower: f64,
    /// Streamwise wavenumber of the periodic channel (orr_sommerfeld only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
}

impl FlowSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.re"), self.re)?;
        positive(&format!("{s}.st"), self.st)?;
        finite(&format!("{s}.u_upper"), self.u_upper)?;
        finite(&format!("{s}.u_lower"), self.u_lower)?;
        if let Some(a) = self.alpha {
            positive(&format!("{s}.alpha"), a)?;
        }
        Ok(())
    }
}

fn d_len() -> f64 {
    8.1
}
fn d_split() -> f64 {
    1.2
}
fn d_plate() -> f64 {
    1.6
}
fn d_h() -> f64 {
    0.05
}
fn d_y0() -> f64 {
    0.5
}

/// `[channel]`: channel geometry on H (PROBLEM.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSection {
    #[serde(default = "d_len")]
    pub length: f64,
    #[serde(default = "d_one")]
    pub height: f64,
    /// Rigid splitter length from the inlet.
    #[serde(default = "d_split")]
    pub splitter: f64,
    /// Flexible (or, for kind channel, rigid) plate length.
    #[serde(default = "d_plate")]
    pub plate: f64,
    /// Splitter / plate thickness: 0 for the slit of the 1-d beam.
    #[serde(default = "d_h")]
    pub thickness: f64,
    /// Centreline height of splitter and plate.
    #[serde(default = "d_y0")]
    pub y0: f64,
}

impl Default for ChannelSection {
    fn default() -> Self {
        ChannelSection { length: 8.1, height: 1.0, splitter: 1.2, plate: 1.6, thickness: 0.05, y0: 0.5 }
    }
}

impl ChannelSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.length"), self.length)?;
        positive(&format!("{s}.height"), self.height)?;
        positive(&format!("{s}.splitter"), self.splitter)?;
        positive(&format!("{s}.plate"), self.plate)?;
        non_negative(&format!("{s}.thickness"), self.thickness)?;
        if self.splitter + self.plate >= self.length {
            return Err(VelumError::case(format!("{s}.plate"), "splitter + plate must be shorter than the channel"));
        }
        if !(self.y0 - self.thickness / 2.0 > 0.0 && self.y0 + self.thickness / 2.0 < self.height) {
            return Err(VelumError::case(format!("{s}.y0"), "the plate must lie inside the channel"));
        }
        Ok(())
    }
}

/// Structural model coupled to the fluid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructureModel {
    Beam1d,
    Solid2d,
}

/// How Q and Lambda^2 move when Re changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RePath {
    /// Change U with materials and geometry fixed: Q/Re and Lambda^2/Re^2 fixed (PROBLEM.md).
    #[default]
    Ray,
    /// Hold Q and Lambda^2 fixed and vary Re alone.
    Fixed,
}

fn d_q() -> f64 {
    1.05e-6
}
fn d_ratio() -> f64 {
    84.2
}

/// `[fsi]`: coupling parameters, given at the reference Reynolds number
/// `re_ref` (default: `flow.re`). With `path = "ray"` an operating point
/// `flow.re` other than `re_ref` moves along the flow-speed ray:
/// Q = q flow.re/re_ref, Lambda^2 = ratio flow.re St^2 Q.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FsiSection {
    pub structure: StructureModel,
    /// FSI parameter Q = mu U / (E H) (2-d definition; the beam uses
    /// Q_1d = Q (1 - nu^2)), at `re_ref`.
    #[serde(default = "d_q")]
    pub q: f64,
    /// Reynolds number at which `q` is given (default: `flow.re`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub re_ref: Option<f64>,
    /// Solid-to-fluid density ratio rho_s / rho_f; Lambda^2 = ratio Re St^2 Q.
    #[serde(default = "d_ratio")]
    pub density_ratio: f64,
    /// Path in parameter space when Re changes.
    #[serde(default)]
    pub path: RePath,
    /// How `velum run` starts (see [`FsiStart`]).
    #[serde(default)]
    pub start: FsiStart,
    /// Tip amplitude (units of H) of the perturbation of the base state for
    /// `start = "base_mode2"` / `"base_eigenvector"`.
    #[serde(default = "d_pert")]
    pub perturbation: f64,
    /// Whether the fluid traction acts on the plate. `false` is the paper's
    /// "Q = 0" run: the plate does not feel the fluid (it only moves the fluid
    /// mesh), while its inertia Lambda^2 still follows from `q`.
    #[serde(default = "d_true")]
    pub traction: bool,
    /// Number of in-vacuo structural modes at whose frequencies `velum eigen`
    /// and `velum track` place extra shifts i omega_n (besides `eigen.shifts`).
    #[serde(default = "d_struct_shifts")]
    pub structural_shifts: usize,
}

fn d_pert() -> f64 {
    1e-3
}
fn d_true() -> bool {
    true
}
fn d_struct_shifts() -> usize {
    3
}

/// Initial state of an FSI transient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FsiStart {
    /// The paper's start: mode-n deflection `load.amplitude` by an incremental
    /// steady load with no flow, release, inflow ramped over `time.ramp_steps`.
    Paper,
    /// Steady base flow at `flow.re` plus a small mode-2 deflection of the plate.
    #[default]
    BaseMode2,
    /// Steady base flow plus `perturbation` times the leading eigenvector (real part).
    BaseEigenvector,
}

impl FsiStart {
    /// The case-file spelling (`fsi.start`).
    pub fn name(self) -> &'static str {
        match self {
            FsiStart::Paper => "paper",
            FsiStart::BaseMode2 => "base_mode2",
            FsiStart::BaseEigenvector => "base_eigenvector",
        }
    }
}

impl FsiSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        non_negative(&format!("{s}.q"), self.q)?;
        positive(&format!("{s}.density_ratio"), self.density_ratio)?;
        if let Some(r) = self.re_ref {
            positive(&format!("{s}.re_ref"), r)?;
        }
        finite(&format!("{s}.perturbation"), self.perturbation)?;
        if self.structural_shifts > 10 {
            return Err(VelumError::case(format!("{s}.structural_shifts"), "at most 10"));
        }
        Ok(())
    }
}

fn d_refine() -> f64 {
    1e-6
}
fn d_tsteps() -> usize {
    8
}

/// `[track]`: eigenvalue tracking against Re.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSection {
    pub re_start: f64,
    pub re_end: f64,
    #[serde(default = "d_tsteps")]
    pub steps: usize,
    /// Relative tolerance on the onset Re.
    #[serde(default = "d_refine")]
    pub re_tol: f64,
    /// In-vacuo mode numbers whose structural branches are tracked (empty: all found).
    #[serde(default)]
    pub modes: Vec<usize>,
    /// How the bracket of the onset is refined: "newton" (default) or "illinois".
    #[serde(default)]
    pub refine: Refine,
    /// Accuracy-targeted onset: the relative error of Re_c (estimated by
    /// Richardson extrapolation over the mesh levels) to reach; the sweep runs
    /// on `coarse_level`, finer levels by Newton from the coarser onset, until
    /// the estimate is below it or `max_level` is reached. Absent: one level
    /// (`mesh.level`), no estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<f64>,
    /// Mesh level of the sweep of the accuracy-targeted onset (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse_level: Option<u32>,
    /// Finest mesh level the accuracy-targeted onset may use (default 5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_level: Option<u32>,
    /// How the normal form at the onset takes its second and third derivatives:
    /// "exact" (default: Taylor jets where the kernels have them) or
    /// "finite_differences" (of K and C over a step scan, a check).
    #[serde(default, skip_serializing_if = "Derivatives::is_default")]
    pub normal_form: Derivatives,
}

impl TrackSection {
    pub fn validate(&self, s: &str) -> Result<()> {
        positive(&format!("{s}.re_start"), self.re_start)?;
        positive(&format!("{s}.re_end"), self.re_end)?;
        count_in(&format!("{s}.steps"), self.steps, 1, 100_000)?;
        positive(&format!("{s}.re_tol"), self.re_tol)?;
        if let Some(a) = self.accuracy {
            if !(a.is_finite() && a > 0.0 && a < 1.0) {
                return Err(VelumError::case(format!("{s}.accuracy"), format!("must be a relative error in (0, 1) (got {a})")));
            }
        }
        let (lo, hi) = (self.coarse_level.unwrap_or(1), self.max_level.unwrap_or(5));
        if self.accuracy.is_some() && !(0..=8).contains(&lo) {
            return Err(VelumError::case(
                format!("{s}.coarse_level"),
                format!("must be between 0 (corner mesh sequence) and 8 (got {lo})"),
            ));
        }
        if self.accuracy.is_some() && !(lo..=8).contains(&hi) {
            return Err(VelumError::case(format!("{s}.max_level"), format!("must be between coarse_level = {lo} and 8 (got {hi})")));
        }
        if self.accuracy.is_some() && hi < lo + 2 {
            return Err(VelumError::case(
                format!("{s}.max_level"),
                format!("an error estimate needs three levels: max_level must be at least coarse_level + 2 = {} (got {hi})", lo + 2),
            ));
        }
        Ok(())
    }
}
