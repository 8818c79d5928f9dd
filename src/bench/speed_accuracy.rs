//! `velum bench --speed-accuracy`: wall time against accuracy of the flutter
//! onset and of the flutter eigenvalue, for every model and method.
//!
//! Quantities (Re = rho_f U H/mu along the flow-speed ray of the case; mesh
//! level L of the case's default sequence, the corner sequence: nested
//! levels 0-3, h halving, `mesh::channel`):
//!
//! * eigen onset Re_c(L): `velum track` with track.modes = [2] and no
//!   track.accuracy at mesh level L; time = the whole search (base state,
//!   multi-shift scan, sweep, Illinois refinement to 1e-6);
//! * multilevel onset (the main command, `velum track cases/fsi_<model>.toml`):
//!   the case as shipped with track.accuracy = tol for each tol of
//!   [`MULTILEVEL_TARGETS`] (and once to level 4, [`MULTILEVEL_FINE`]): sweep on track.coarse_level, Newton on sigma = 0
//!   on each finer level, until the tool's own Richardson estimate
//!   |R_L - R_inf|/R_inf over its three finest levels is below tol or
//!   track.max_level is reached; time = the whole run (all levels, normal
//!   forms included); the estimate is stored beside the actual error;
//! * flutter eigenvalue lambda(L) = sigma + i omega at Re = 25.2: base state by
//!   continuation plus one shift-invert solve (nev 6, shift i omega_2 of the
//!   in-vacuo mode 2, known before any flow computation);
//! * transient onset (the paper's method): growth rates sigma(Re) fitted to
//!   the tip trace of transients (start: base state plus a mode-2 deflection of
//!   1e-4 H, no eigen solve; the case's step Newton, i.e. simplified Newton
//!   with the kept LU) at two Re values bracketing the onset, and the zero of
//!   their linear interpolation
//!     Re_c = Re_a - sigma_a (Re_b - Re_a) / (sigma_b - sigma_a);
//!   scheme implicit midpoint or BDF2, fixed dt = T_2/N with T_2 = 2 pi/omega_2
//!   (in vacuo, at that Re), 6 periods, the fit skipping the first 2;
//!   time = both runs (base states included); brackets [16, 22] (wide) and
//!   [18, 20] (narrow);
//! * transient eigenvalue at Re = 25.2: sigma + i omega of the fit.
//!
//! Reference per model: Richardson extrapolation over the three finest mesh
//! levels L-2, L-1, L >= 1 (h halving; level 0 is pre-asymptotic), order
//! p = log2(|R_{L-1} - R_{L-2}| / |R_L - R_{L-1}|) and
//! R_inf = R_L + (R_L - R_{L-1})/(2^p - 1) (`analysis::extrapolation::richardson`),
//! applied to Re_c and to Re and Im of lambda separately; if the differences
//! are not monotone the finest level is the reference (flagged). Re_c(L) is
//! the level's onset inside a multilevel run (the same zero of sigma on the
//! same mesh, refined to 1e-8 instead of the single-level track's 1e-6), else
//! the single-level eigen onset ([`onset_by_level`]). Error = |x - x_ref| / |x_ref| (complex modulus
//! for lambda).
//!
//! Every computed point is appended to `speed_accuracy_points.jsonl` in the
//! output directory and reused by later runs (a key per point), so the heavy
//! study can be run in parts (`--parts`, `--models`, `--levels`); the chart
//! `speed_accuracy.png` and table `speed_accuracy.csv` are rebuilt from all
//! stored points. Wall times come from this (possibly shared) machine; the
//! load average at each point is stored with it.

use crate::analysis::extrapolation::{interpolated_zero, richardson};
use crate::analysis::fit::fit_damped_sinusoid;
use crate::bench::{build_fsi, load_average, MeshChoice};
use crate::case::{Case, FsiStart, TimeScheme};
use crate::error::{Result, VelumError};
use crate::io::{OutDir, Silent, VERSION};
use crate::solvers::eigen::EigenSettings;
use crate::solvers::newton::NewtonSettings;
use crate::studies::fsi::{fsi_eigen, steady_base, track_fsi};
use crate::studies::settings::OfCase;
use crate::system::System;
use faer::c64;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Re at which the flutter eigenvalue is compared (the paper's reference).
pub const RE_REF: f64 = 25.2;
/// Periods per transient run and periods skipped before the fit.
pub const PERIODS: f64 = 6.0;
pub const SKIP_PERIODS: f64 = 2.0;
/// Brackets of the transient onset (wide and narrow).
pub const BRACKETS: [[f64; 2]; 2] = [[16.0, 22.0], [18.0, 20.0]];
/// The accuracies the conclusion asks for: which route reaches 1 % and 0.1 % fastest.
pub const ACCURACIES: [f64; 2] = [1e-2, 1e-3];

/// The two FSI models of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum BenchModel {
    /// The 1-d beam (`cases/fsi_beam1d.toml`).
    #[cfg_attr(feature = "cli", value(name = "beam1d"))]
    Beam1d,
    /// The 2-d solid plate (`cases/fsi_solid2d.toml`).
    #[cfg_attr(feature = "cli", value(name = "solid2d"))]
    Solid2d,
}

impl BenchModel {
    /// The spelling in keys, tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BenchModel::Beam1d => "beam1d",
            BenchModel::Solid2d => "solid2d",
        }
    }
    /// The built-in case of the model.
    pub fn preset(self) -> &'static str {
        match self {
            BenchModel::Beam1d => "fsi_beam1d",
            BenchModel::Solid2d => "fsi_solid2d",
        }
    }
}

impl std::fmt::Display for BenchModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The parts of the study to compute (`none`: redraw from the stored points).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum BenchPart {
    /// Eigen onset at each level.
    Eigen,
    /// Flutter eigenvalue at Re = 25.2 at each level.
    Lambda,
    /// Transient growth rates at the bracket ends.
    Transient,
    /// Transient growth rate at Re = 25.2.
    #[cfg_attr(feature = "cli", value(name = "transient25"))]
    Transient25,
    /// The accuracy-targeted onset over the level sequence for each target of
    /// [`MULTILEVEL_TARGETS`] (`velum track` with `track.accuracy`).
    Multilevel,
    /// The multilevel run to level 4 ([`MULTILEVEL_FINE`]), for the reference.
    #[cfg_attr(feature = "cli", value(name = "multilevel-fine"))]
    MultilevelFine,
    /// Nothing: only the chart and tables from the stored points.
    None,
}

/// What a stored point measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointKind {
    EigenOnset,
    EigenLambda,
    TransientSigma,
    /// The accuracy-targeted onset over the level sequence (`track.accuracy`).
    MultilevelOnset,
}

/// The two panels of the chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Panel {
    /// Error of the onset Re_c.
    Onset,
    /// Error of the flutter eigenvalue at Re = 25.2.
    Lambda,
}

/// How a chart row's value was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Eigen,
    Transient,
    /// The accuracy-targeted onset over mesh levels.
    Multilevel,
}

impl std::fmt::Display for Panel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Panel::Onset => "onset",
            Panel::Lambda => "lambda",
        })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Eigen => "eigen",
            Method::Transient => "transient",
            Method::Multilevel => "multilevel",
        })
    }
}

/// One stored point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    pub key: String,
    pub model: BenchModel,
    pub kind: PointKind,
    pub level: u32,
    pub unknowns: usize,
    /// Re of the computation (transients and eigenvalue); onset: the result.
    pub re: f64,
    pub scheme: String,
    /// Steps per period (transients).
    pub per_period: f64,
    pub dt: f64,
    pub re_c: Option<f64>,
    pub omega_c: Option<f64>,
    pub sigma: Option<f64>,
    pub omega: Option<f64>,
    pub trustworthy: bool,
    pub note: String,
    pub seconds: f64,
    pub load_average: f64,
    /// Multilevel onset: the target `track.accuracy`.
    #[serde(default)]
    pub target: Option<f64>,
    /// Multilevel onset: the tool's own error estimate (Richardson over its three finest levels).
    #[serde(default)]
    pub estimate: Option<f64>,
    /// Multilevel onset: the order it observed over its three finest levels.
    #[serde(default)]
    pub observed_order: Option<f64>,
    /// Multilevel onset: the onset on every level it visited.
    #[serde(default)]
    pub levels: Vec<LevelValue>,
}

/// The onset on one level of a multilevel run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LevelValue {
    pub level: u32,
    pub unknowns: usize,
    pub re_c: f64,
    pub omega_c: f64,
    pub converged: bool,
    pub seconds: f64,
}

fn mesh_of(level: u32) -> MeshChoice {
    MeshChoice::Level(level)
}

fn load(model: BenchModel, level: u32, extra: &[String]) -> Result<Case> {
    let mut sets = vec![format!("mesh.level={level}")];
    sets.extend_from_slice(extra);
    Case::preset_with(model.preset(), &sets)
}

fn blank(key: String, model: BenchModel, kind: PointKind, level: u32) -> Point {
    Point {
        key,
        model,
        kind,
        level,
        unknowns: 0,
        re: 0.0,
        scheme: String::new(),
        per_period: 0.0,
        dt: 0.0,
        re_c: None,
        omega_c: None,
        sigma: None,
        omega: None,
        trustworthy: true,
        note: String::new(),
        seconds: 0.0,
        load_average: load_average(),
        target: None,
        estimate: None,
        observed_order: None,
        levels: Vec::new(),
    }
}

/// Eigen onset at one level.
pub fn eigen_onset(model: BenchModel, level: u32) -> Result<Point> {
    let mut p = blank(format!("eigen_onset/{model}/L{level}"), model, PointKind::EigenOnset, level);
    let mut c = load(model, level, &["track.modes=[2]".into()])?;
    if let Some(t) = c.track.as_mut() {
        t.modes = vec![2];
    }
    let t0 = Instant::now();
    let mut m = build_fsi(&c, mesh_of(level))?;
    let r = track_fsi(&mut m, &c, &Silent)?;
    p.seconds = t0.elapsed().as_secs_f64();
    p.unknowns = m.n_dofs();
    let o = r.track.onset.ok_or_else(|| VelumError::solver("speed-accuracy", format!("{model} level {level}: no onset in the sweep")))?;
    p.re = o.p_c;
    p.re_c = Some(o.p_c);
    p.omega_c = Some(o.omega_c);
    p.trustworthy = o.converged;
    p.note = format!("{} eigen solves", r.track.eigen_solves);
    Ok(p)
}

/// Flutter eigenvalue at Re = 25.2 at one level (one shift at i omega_2).
pub fn eigen_lambda(model: BenchModel, level: u32) -> Result<Point> {
    let mut p = blank(format!("eigen_lambda/{model}/L{level}"), model, PointKind::EigenLambda, level);
    let c = load(model, level, &[format!("flow.re={RE_REF}")])?;
    let t0 = Instant::now();
    let mut m = build_fsi(&c, mesh_of(level))?;
    let (q, _) = steady_base(&mut m, RE_REF, &NewtonSettings::of(&c), &Silent)?;
    let es = EigenSettings { nev: 6, tol: 1e-10, ..Default::default() };
    let e = fsi_eigen(&m, &q, &[c64::new(0.0, m.invacuo_omega(2))], &es)?;
    p.seconds = t0.elapsed().as_secs_f64();
    p.unknowns = m.n_dofs();
    p.re = RE_REF;
    let f = e
        .flutter
        .ok_or_else(|| VelumError::solver("speed-accuracy", format!("{model} level {level}: no structural eigenvalue near i omega_2")))?;
    p.sigma = Some(f.re);
    p.omega = Some(f.im);
    p.note = f.label.to_string();
    Ok(p)
}

/// The `track.accuracy` targets of the multilevel route (the case's levels
/// 0-3). Measured: the beam stops at level 2 for 1e-3 (its estimate over
/// levels 0-1-2, order 1.85, is 1.9e-4) and at level 3 for the others
/// (4.2e-6 over 1-2-3); the plate stops at level 2 down to 2e-5 (9.5e-6 over
/// 0-1-2 with the capped order 4; observed 5.3) and at level 3 for 5e-6
/// (2.4e-6 over 1-2-3, order 3.05).
pub const MULTILEVEL_TARGETS: [f64; 4] = [1e-3, 1e-4, 2e-5, 5e-6];

/// The multilevel run that goes one level past the case's `track.max_level`
/// (target, max level): level 4 makes the reference's three finest levels
/// 2-3-4, so that the level-3 points' errors are not their own estimates.
pub const MULTILEVEL_FINE: (f64, u32) = (1e-6, 4);

/// Key of a stored multilevel point (`max_level`: None = the case's).
pub fn multilevel_key(model: BenchModel, target: f64, max_level: Option<u32>) -> String {
    match max_level {
        None => format!("multilevel/{model}/tol{target:e}"),
        Some(l) => format!("multilevel/{model}/tol{target:e}/max{l}"),
    }
}

/// The accuracy-targeted onset of the model's case (the main command, `velum
/// track cases/fsi_<model>.toml`) with `track.accuracy = target` (and
/// `track.max_level` if given): the sweep on `track.coarse_level`, Newton on
/// sigma = 0 on the finer levels, until the Richardson estimate is below the
/// target or the max level is reached. Time = the whole run (every level's
/// model, base state, eigen solves and normal form).
pub fn multilevel_onset(model: BenchModel, target: f64, max_level: Option<u32>) -> Result<Point> {
    let mut p = blank(multilevel_key(model, target, max_level), model, PointKind::MultilevelOnset, 0);
    let mut sets = vec![format!("track.accuracy={target}")];
    if let Some(l) = max_level {
        sets.push(format!("track.max_level={l}"));
    }
    let c = Case::preset_with(model.preset(), &sets)?;
    let t0 = Instant::now();
    let (_, a) = crate::studies::fsi::accurate_onset(&c, target, &Silent)?;
    p.seconds = t0.elapsed().as_secs_f64();
    let fin = a.levels.last().ok_or_else(|| VelumError::solver("speed-accuracy", format!("{model}: multilevel onset without a level")))?;
    p.level = fin.level;
    p.unknowns = fin.unknowns;
    p.re = a.re_c;
    p.re_c = Some(a.re_c);
    p.omega_c = Some(a.omega_c);
    p.trustworthy = a.levels.iter().all(|l| l.converged);
    p.target = Some(target);
    p.estimate = a.error_estimate;
    p.observed_order = a.observed_order;
    p.levels = a
        .levels
        .iter()
        .map(|l| LevelValue {
            level: l.level,
            unknowns: l.unknowns,
            re_c: l.re_c,
            omega_c: l.omega_c,
            converged: l.converged,
            seconds: l.seconds,
        })
        .collect();
    p.note = format!(
        "levels {}; {}{}",
        a.levels.iter().map(|l| l.level.to_string()).collect::<Vec<_>>().join(" "),
        if a.reached { "target reached" } else { "target NOT reached" },
        if a.flags.is_empty() { String::new() } else { format!(" ({})", a.flags.join("; ").replace(',', ";")) }
    );
    Ok(p)
}

/// Growth rate and frequency fitted to one transient.
pub fn transient_sigma(model: BenchModel, level: u32, re: f64, scheme: TimeScheme, per_period: f64) -> Result<Point> {
    let sch = scheme.name();
    let mut p = blank(format!("transient/{model}/L{level}/Re{re}/{sch}/N{per_period}"), model, PointKind::TransientSigma, level);
    let mut c = load(
        model,
        level,
        &[
            format!("flow.re={re}"),
            format!("time.scheme=\"{sch}\""),
            "time.ramp_steps=0".into(),
            "fsi.start=\"base_mode2\"".into(),
            "fsi.perturbation=1e-4".into(),
        ],
    )?;
    let t0 = Instant::now();
    let mut m = build_fsi(&c, mesh_of(level))?;
    let period = 2.0 * std::f64::consts::PI / m.invacuo_omega(2);
    c.time.dt = period / per_period;
    c.time.steps = (PERIODS * per_period).ceil() as usize;
    c.time.output_every = 1;
    debug_assert_eq!(c.fsi.as_ref().map(|f| f.start), Some(FsiStart::BaseMode2));
    let r = crate::studies::fsi::run_fsi(&mut m, &c, &Silent, 0)?;
    p.seconds = t0.elapsed().as_secs_f64();
    p.unknowns = m.n_dofs();
    p.re = re;
    p.scheme = sch.into();
    p.per_period = per_period;
    p.dt = c.time.dt;
    let sel: Vec<_> = r.trace.rows.iter().filter(|row| row.t >= SKIP_PERIODS * period - 1e-12).collect();
    let tt: Vec<f64> = sel.iter().map(|row| row.t).collect();
    let ty: Vec<f64> = sel.iter().map(|row| row.tip_y).collect();
    match fit_damped_sinusoid(&tt, &ty) {
        Some(f) => {
            p.sigma = Some(f.growth_rate);
            p.omega = Some(f.omega);
            p.trustworthy = f.trustworthy;
            p.note = if f.trustworthy { format!("R^2 = {:.6}", f.quality) } else { f.reasons.join("; ").replace(',', ";") };
        }
        None => {
            p.trustworthy = false;
            p.note = "no oscillation in the trace".into();
        }
    }
    Ok(p)
}

/// What to compute.
#[derive(Debug, Clone)]
pub struct Plan {
    pub models: Vec<BenchModel>,
    /// Mesh levels of the eigen onset and eigenvalue (0 = coarse channel).
    pub levels: Vec<u32>,
    /// Mesh levels of the transients.
    pub transient_levels: Vec<u32>,
    /// Any subset of the parts.
    pub parts: Vec<BenchPart>,
}

/// The transient runs of a level: (scheme, steps per period).
pub fn transient_configs(level: u32) -> Vec<(TimeScheme, f64)> {
    if level <= 2 {
        vec![
            (TimeScheme::Midpoint, 12.0),
            (TimeScheme::Midpoint, 25.0),
            (TimeScheme::Midpoint, 50.0),
            (TimeScheme::Bdf2, 12.0),
            (TimeScheme::Bdf2, 25.0),
            (TimeScheme::Bdf2, 50.0),
        ]
    } else {
        vec![(TimeScheme::Midpoint, 25.0), (TimeScheme::Midpoint, 50.0), (TimeScheme::Bdf2, 25.0)]
    }
}

fn read_points(path: &Path) -> Vec<Point> {
    std::fs::read_to_string(path).map(|s| s.lines().filter_map(|l| serde_json::from_str::<Point>(l).ok()).collect()).unwrap_or_default()
}

fn append_point(path: &Path, p: &Point) -> Result<()> {
    use std::io::Write;
    let mut f =
        std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| VelumError::Io { path: path.into(), source: e })?;
    let line = serde_json::to_string(p).map_err(|e| VelumError::solver("speed-accuracy", e.to_string()))?;
    writeln!(f, "{line}").map_err(|e| VelumError::Io { path: path.into(), source: e })
}

/// Reference values of one model from the eigen points.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    pub model: BenchModel,
    pub re_c: Option<f64>,
    pub re_c_order: Option<f64>,
    pub re_c_levels: Vec<u32>,
    pub lambda: Option<[f64; 2]>,
    pub lambda_order: Option<[f64; 2]>,
    pub lambda_levels: Vec<u32>,
    /// Levels whose Re_c comes from a multilevel run (the others: single-level eigen onsets).
    pub re_c_from_multilevel: Vec<u32>,
    /// Largest |Re_c(multilevel) - Re_c(single level)| / Re_c on a level where both were computed.
    pub single_vs_multilevel: Option<f64>,
    pub note: String,
}

/// Richardson over the three finest levels >= 1 (or the finest value).
fn extrapolate(vals: &[(u32, f64)]) -> (Option<f64>, Option<f64>, Vec<u32>, bool) {
    let mut v: Vec<(u32, f64)> = vals.iter().copied().filter(|x| x.0 >= 1).collect();
    v.sort_by_key(|x| x.0);
    v.dedup_by_key(|x| x.0);
    let n = v.len();
    if n >= 3 && v[n - 1].0 == v[n - 2].0 + 1 && v[n - 2].0 == v[n - 3].0 + 1 {
        if let Some((p, r)) = richardson(v[n - 3].1, v[n - 2].1, v[n - 1].1) {
            return (Some(r), Some(p), vec![v[n - 3].0, v[n - 2].0, v[n - 1].0], true);
        }
    }
    (v.last().map(|x| x.1), None, v.last().map(|x| vec![x.0]).unwrap_or_default(), false)
}

/// Re_c per mesh level: the level's onset inside a multilevel run (Newton on
/// sigma = 0 to 1e-8 relative in Re) where one visited it, else the
/// single-level eigen onset (its Illinois refinement stops at track.re_tol =
/// 1e-6, which at level 3 is half the plate's mesh error); the levels taken
/// from multilevel runs, and the largest relative difference between the two
/// where both exist.
pub fn onset_by_level(points: &[Point], model: BenchModel) -> (Vec<(u32, f64)>, Vec<u32>, Option<f64>) {
    let mut on: Vec<(u32, f64)> = Vec::new();
    for p in points.iter().filter(|p| p.model == model && p.kind == PointKind::MultilevelOnset) {
        for l in p.levels.iter().filter(|l| l.converged) {
            if !on.iter().any(|x| x.0 == l.level) {
                on.push((l.level, l.re_c));
            }
        }
    }
    let mut from_multilevel: Vec<u32> = on.iter().map(|x| x.0).collect();
    let mut diff: Option<f64> = None;
    for p in points.iter().filter(|p| p.model == model && p.kind == PointKind::EigenOnset) {
        let Some(r) = p.re_c else { continue };
        match on.iter().find(|x| x.0 == p.level) {
            Some(&(_, m)) => {
                let d = (r - m).abs() / m.abs();
                diff = Some(diff.map_or(d, |x: f64| x.max(d)));
            }
            None => on.push((p.level, r)),
        }
    }
    on.sort_by_key(|x| x.0);
    from_multilevel.sort();
    (on, from_multilevel, diff)
}

pub fn references(points: &[Point], model: BenchModel) -> Reference {
    let (on, from_multilevel, single_vs_multilevel) = onset_by_level(points, model);
    let ls: Vec<(u32, f64)> = points
        .iter()
        .filter(|p| p.model == model && p.kind == PointKind::EigenLambda)
        .filter_map(|p| p.sigma.map(|s| (p.level, s)))
        .collect();
    let lw: Vec<(u32, f64)> = points
        .iter()
        .filter(|p| p.model == model && p.kind == PointKind::EigenLambda)
        .filter_map(|p| p.omega.map(|s| (p.level, s)))
        .collect();
    let (rc, rp, rl, rok) = extrapolate(&on);
    let (s, sp, sl, sok) = extrapolate(&ls);
    let (w, wp, _, wok) = extrapolate(&lw);
    let mut note = Vec::new();
    if !rok {
        note.push("Re_c: finest level used (differences not monotone or fewer than 3 levels)");
    }
    if !(sok && wok) {
        note.push("lambda: finest level used for a part that does not converge monotonically");
    }
    Reference {
        model,
        re_c: rc,
        re_c_order: rp,
        re_c_levels: rl,
        lambda: s.zip(w).map(|(a, b)| [a, b]),
        lambda_order: sp.zip(wp).map(|(a, b)| [a, b]),
        lambda_levels: sl,
        re_c_from_multilevel: from_multilevel,
        single_vs_multilevel,
        note: note.join("; "),
    }
}

/// One row of the chart: (series, label, wall time, relative error).
#[derive(Debug, Clone, Serialize)]
pub struct ChartRow {
    pub panel: Panel,
    pub model: BenchModel,
    pub method: Method,
    pub level: u32,
    pub unknowns: usize,
    pub scheme: String,
    pub per_period: f64,
    pub bracket: String,
    pub value: f64,
    pub value_im: f64,
    pub reference: f64,
    pub reference_im: f64,
    pub relative_error: f64,
    pub seconds: f64,
    pub trustworthy: bool,
    /// Multilevel onset: its `track.accuracy` target.
    pub target: Option<f64>,
    /// Multilevel onset: its own error estimate (to compare with `relative_error`).
    pub estimate: Option<f64>,
}

/// Rows of both panels from the stored points.
pub fn chart_rows(points: &[Point], refs: &[Reference]) -> Vec<ChartRow> {
    let mut rows = Vec::new();
    for r in refs {
        let model = r.model;
        if let Some(rc) = r.re_c {
            // the one-level eigen onsets, then the multilevel runs (whose target and estimate the eigen points lack)
            for (kind, method) in [(PointKind::EigenOnset, Method::Eigen), (PointKind::MultilevelOnset, Method::Multilevel)] {
                for p in points.iter().filter(|p| p.model == model && p.kind == kind) {
                    let Some(v) = p.re_c else { continue };
                    rows.push(ChartRow {
                        panel: Panel::Onset,
                        model,
                        method,
                        level: p.level,
                        unknowns: p.unknowns,
                        scheme: String::new(),
                        per_period: 0.0,
                        bracket: String::new(),
                        value: v,
                        value_im: 0.0,
                        reference: rc,
                        reference_im: 0.0,
                        relative_error: (v - rc).abs() / rc.abs(),
                        seconds: p.seconds,
                        trustworthy: p.trustworthy,
                        target: p.target,
                        estimate: p.estimate,
                    });
                }
            }
            // transient onsets: pairs of runs at the bracket ends
            let mut configs: Vec<(u32, String, f64)> = points
                .iter()
                .filter(|p| p.model == model && p.kind == PointKind::TransientSigma)
                .map(|p| (p.level, p.scheme.clone(), p.per_period))
                .collect();
            configs.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)).then(a.2.total_cmp(&b.2)));
            configs.dedup();
            for (level, scheme, n) in configs {
                for br in BRACKETS {
                    let get = |re: f64| {
                        points.iter().find(|p| {
                            p.model == model
                                && p.kind == PointKind::TransientSigma
                                && p.level == level
                                && p.scheme == scheme
                                && p.per_period == n
                                && (p.re - re).abs() < 1e-9
                        })
                    };
                    let (Some(a), Some(b)) = (get(br[0]), get(br[1])) else { continue };
                    let (Some(sa), Some(sb)) = (a.sigma, b.sigma) else { continue };
                    let Some(z) = interpolated_zero(&[(a.re, sa), (b.re, sb)]) else { continue };
                    rows.push(ChartRow {
                        panel: Panel::Onset,
                        model,
                        method: Method::Transient,
                        level,
                        unknowns: a.unknowns,
                        scheme: scheme.clone(),
                        per_period: n,
                        bracket: format!("{}-{}", br[0], br[1]),
                        value: z,
                        value_im: 0.0,
                        reference: rc,
                        reference_im: 0.0,
                        relative_error: (z - rc).abs() / rc.abs(),
                        seconds: a.seconds + b.seconds,
                        trustworthy: a.trustworthy && b.trustworthy,
                        target: None,
                        estimate: None,
                    });
                }
            }
        }
        if let Some([ls, lw]) = r.lambda {
            let lref = c64::new(ls, lw);
            for p in points.iter().filter(|p| {
                p.model == model
                    && (p.kind == PointKind::EigenLambda || (p.kind == PointKind::TransientSigma && (p.re - RE_REF).abs() < 1e-9))
            }) {
                let (Some(s), Some(w)) = (p.sigma, p.omega) else { continue };
                let l = c64::new(s, w.abs());
                let method = if p.kind == PointKind::EigenLambda { Method::Eigen } else { Method::Transient };
                rows.push(ChartRow {
                    panel: Panel::Lambda,
                    model,
                    method,
                    level: p.level,
                    unknowns: p.unknowns,
                    scheme: p.scheme.clone(),
                    per_period: p.per_period,
                    bracket: String::new(),
                    value: l.re,
                    value_im: l.im,
                    reference: ls,
                    reference_im: lw,
                    relative_error: (l - lref).norm() / lref.norm(),
                    seconds: p.seconds,
                    trustworthy: p.trustworthy,
                    target: None,
                    estimate: None,
                });
            }
        }
    }
    rows
}

/// The fastest row of a panel with error below `tol`.
pub fn fastest_below(rows: &[ChartRow], panel: Panel, tol: f64) -> Option<ChartRow> {
    rows.iter()
        .filter(|r| r.panel == panel && r.trustworthy && r.relative_error < tol)
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
        .cloned()
}

/// `velum bench --speed-accuracy`
pub fn speed_accuracy(plan: &Plan, out: &Path, quiet: bool) -> Result<()> {
    let dir = OutDir::create(out)?;
    let store = dir.file("speed_accuracy_points.jsonl");
    let mut points = read_points(&store);
    let run = |key: String, f: &dyn Fn() -> Result<Point>, points: &mut Vec<Point>| -> Result<()> {
        if points.iter().any(|p| p.key == key) {
            return Ok(());
        }
        let t = Instant::now();
        match f() {
            Ok(p) => {
                if !quiet {
                    eprintln!(
                        "{key}: Re_c {:?} sigma {:?} omega {:?} ({} unknowns, {:.1} s, load {:.1})",
                        p.re_c, p.sigma, p.omega, p.unknowns, p.seconds, p.load_average
                    );
                }
                append_point(&store, &p)?;
                points.push(p);
            }
            Err(e) => {
                if !quiet {
                    eprintln!("{key}: failed after {:.1} s: {e}", t.elapsed().as_secs_f64());
                }
            }
        }
        Ok(())
    };
    let has = |s: BenchPart| plan.parts.contains(&s);
    for &model in &plan.models {
        if has(BenchPart::Multilevel) {
            for tol in MULTILEVEL_TARGETS {
                run(multilevel_key(model, tol, None), &|| multilevel_onset(model, tol, None), &mut points)?;
            }
        }
        if has(BenchPart::MultilevelFine) {
            let (tol, l) = MULTILEVEL_FINE;
            run(multilevel_key(model, tol, Some(l)), &|| multilevel_onset(model, tol, Some(l)), &mut points)?;
        }
        for &l in &plan.levels {
            if has(BenchPart::Eigen) {
                run(format!("eigen_onset/{model}/L{l}"), &|| eigen_onset(model, l), &mut points)?;
            }
            if has(BenchPart::Lambda) {
                run(format!("eigen_lambda/{model}/L{l}"), &|| eigen_lambda(model, l), &mut points)?;
            }
        }
        for &l in &plan.transient_levels {
            for (scheme, n) in transient_configs(l) {
                let sch = scheme.name();
                if has(BenchPart::Transient) {
                    let mut res: Vec<f64> = BRACKETS.iter().flatten().copied().collect();
                    res.sort_by(|a, b| a.total_cmp(b));
                    for re in res {
                        run(
                            format!("transient/{model}/L{l}/Re{re}/{sch}/N{n}"),
                            &|| transient_sigma(model, l, re, scheme, n),
                            &mut points,
                        )?;
                    }
                }
                if has(BenchPart::Transient25) {
                    run(
                        format!("transient/{model}/L{l}/Re{RE_REF}/{sch}/N{n}"),
                        &|| transient_sigma(model, l, RE_REF, scheme, n),
                        &mut points,
                    )?;
                }
            }
        }
    }
    write_outputs(&points, &dir, quiet)
}

/// Chart, CSV and summary from the stored points.
pub fn write_outputs(points: &[Point], dir: &OutDir, quiet: bool) -> Result<()> {
    let mut models: Vec<BenchModel> = points.iter().map(|p| p.model).collect();
    models.sort();
    models.dedup();
    let refs: Vec<Reference> = models.iter().map(|&m| references(points, m)).collect();
    let rows = chart_rows(points, &refs);
    dir.write_csv_str(
        "speed_accuracy.csv",
        &[
            "panel",
            "model",
            "method",
            "level",
            "unknowns",
            "scheme",
            "steps_per_period",
            "bracket",
            "value",
            "value_im",
            "reference",
            "reference_im",
            "relative_error",
            "seconds",
            "trustworthy",
            "target",
            "estimate",
        ],
        &rows
            .iter()
            .map(|r| {
                vec![
                    r.panel.to_string(),
                    r.model.to_string(),
                    r.method.to_string(),
                    r.level.to_string(),
                    r.unknowns.to_string(),
                    r.scheme.clone(),
                    format!("{}", r.per_period),
                    r.bracket.clone(),
                    format!("{:.10e}", r.value),
                    format!("{:.10e}", r.value_im),
                    format!("{:.10e}", r.reference),
                    format!("{:.10e}", r.reference_im),
                    format!("{:.4e}", r.relative_error),
                    format!("{:.3}", r.seconds),
                    r.trustworthy.to_string(),
                    r.target.map(|x| format!("{x:e}")).unwrap_or_default(),
                    r.estimate.map(|x| format!("{x:.4e}")).unwrap_or_default(),
                ]
            })
            .collect::<Vec<_>>(),
    )?;
    let describe = |r: &Option<ChartRow>, tol: f64| {
        r.as_ref()
            .map(|r| {
                format!(
                    "{} {} level {} ({} unknowns{}): error {:.2e} in {:.1} s",
                    r.model,
                    r.method,
                    r.level,
                    r.unknowns,
                    match r.method {
                        Method::Transient => format!(
                            ", {} dt = T/{}{}",
                            r.scheme,
                            r.per_period,
                            if r.bracket.is_empty() { String::new() } else { format!(", bracket {}", r.bracket) }
                        ),
                        Method::Multilevel => format!(
                            ", target {:e}, own estimate {}",
                            r.target.unwrap_or(f64::NAN),
                            r.estimate.map(|e| format!("{e:.2e}")).unwrap_or_else(|| "none".into())
                        ),
                        Method::Eigen => String::new(),
                    },
                    r.relative_error,
                    r.seconds
                )
            })
            .unwrap_or_else(|| format!("none below {tol:e}"))
    };
    let mut conclusion = String::new();
    for tol in ACCURACIES {
        conclusion.push_str(&format!(
            "within {tol:e}: fastest onset {}; fastest flutter eigenvalue at Re = 25.2 {}; ",
            describe(&fastest_below(&rows, Panel::Onset, tol), tol),
            describe(&fastest_below(&rows, Panel::Lambda, tol), tol)
        ));
        // per model and method (each model against its own mesh limit)
        for model in &models {
            for method in [Method::Eigen, Method::Multilevel, Method::Transient] {
                let sub: Vec<ChartRow> = rows.iter().filter(|r| &r.model == model && r.method == method).cloned().collect();
                if sub.is_empty() {
                    continue;
                }
                conclusion.push_str(&format!(
                    "{model} {method}: onset {}, eigenvalue {}; ",
                    describe(&fastest_below(&sub, Panel::Onset, tol), tol),
                    describe(&fastest_below(&sub, Panel::Lambda, tol), tol)
                ));
            }
        }
    }
    let conclusion = conclusion.trim_end_matches("; ").to_string();
    dir.write_json(
        "speed_accuracy.json",
        &serde_json::json!({"velum_version": VERSION, "references": refs, "conclusion": conclusion, "rows": rows,
        "note": "wall times on a machine possibly shared with other work (load_average per point in speed_accuracy_points.jsonl)"}),
    )?;
    chart(&rows, &dir.file("speed_accuracy.png"))?;
    if !quiet {
        for r in &refs {
            println!(
                "reference {}: Re_c {:?} (order {:?}, levels {:?}; from multilevel runs: {:?}; single vs multilevel {:?}), lambda {:?} (order {:?}, levels {:?}) {}",
                r.model,
                r.re_c,
                r.re_c_order,
                r.re_c_levels,
                r.re_c_from_multilevel,
                r.single_vs_multilevel,
                r.lambda,
                r.lambda_order,
                r.lambda_levels,
                r.note
            );
        }
        println!("{conclusion}");
    }
    Ok(())
}

/// Colour of a method in the chart: eigen black, transient midpoint blue, transient BDF2 red.
fn series_colour(method: Method, scheme: &str) -> plotters::style::RGBColor {
    use plotters::style::RGBColor;
    match (method, scheme) {
        (Method::Eigen, _) => RGBColor(20, 20, 20),
        (Method::Multilevel, _) => RGBColor(44, 160, 44),
        (_, "midpoint") => RGBColor(31, 119, 180),
        _ => RGBColor(214, 39, 40),
    }
}

/// Marker of a model: beam circle, plate triangle.
fn model_marker(model: BenchModel) -> crate::plots::Marker {
    match model {
        BenchModel::Beam1d => crate::plots::Marker::Circle,
        BenchModel::Solid2d => crate::plots::Marker::Triangle,
    }
}

/// The chart's legend: colour = method, marker = model, line style = bracket.
fn chart_legend() -> Vec<crate::plots::LegendEntry> {
    use crate::plots::{Glyph, LegendEntry, Marker};
    use plotters::style::RGBColor;
    let grey = RGBColor(110, 110, 110);
    let line = |c: RGBColor, width: u32, dashed: bool| Glyph::Line { color: c, width, dashed };
    vec![
        LegendEntry::new("colour: method", Glyph::None),
        LegendEntry::new("eigen, one level", line(series_colour(Method::Eigen, ""), 2, false)),
        LegendEntry::new("multilevel, track.accuracy", line(series_colour(Method::Multilevel, ""), 2, false)),
        LegendEntry::new("transient, implicit midpoint", line(series_colour(Method::Transient, "midpoint"), 2, false)),
        LegendEntry::new("transient, BDF2", line(series_colour(Method::Transient, "bdf2"), 2, false)),
        LegendEntry::new("marker: model", Glyph::None),
        LegendEntry::new("1-d beam", Glyph::Marker { marker: Marker::Circle, color: grey, filled: true }),
        LegendEntry::new("2-d plate", Glyph::Marker { marker: Marker::Triangle, color: grey, filled: true }),
        LegendEntry::new("open: a fit flagged untrustworthy", Glyph::Marker { marker: Marker::Circle, color: grey, filled: false }),
        LegendEntry::new("transient onset bracket", Glyph::None),
        LegendEntry::new("Re 18-20", line(grey, 1, false)),
        LegendEntry::new("Re 16-22", line(grey, 1, true)),
        LegendEntry::new("1 % and 0.1 % error", line(RGBColor(0, 0, 0), 1, true)),
        LegendEntry::new("labels: mesh level L (multilevel:", Glyph::None),
        LegendEntry::new("target : finest level); a level's", Glyph::None),
        LegendEntry::new("transients joined from dt = T/12", Glyph::None),
        LegendEntry::new("(left) to T/50 (right)", Glyph::None),
    ]
}

/// Log-log chart: two panels (onset, eigenvalue) and a shared legend. Colour =
/// method, marker = model, each point labelled by its mesh level; the eigen
/// points of a model are joined through the levels, the transients of one
/// model, scheme, level (and bracket) through their time steps.
fn chart(rows: &[ChartRow], path: &Path) -> Result<()> {
    use crate::plots::{draw_legend, draw_marker, es, log_ticks, tick_label};
    use plotters::prelude::*;
    let legend = chart_legend();
    crate::plots::render(path, (1800, 680), |root| {
        let lw = crate::plots::legend_size(root, &legend).0 as u32 + 24;
        let (w, _) = root.dim_in_pixel();
        let (left, right) = root.split_horizontally(w - lw);
        let areas = left.split_evenly((1, 2));
        let mut top = 0;
        for (area, (panel, title)) in
            areas.iter().zip([(Panel::Onset, "error of the onset Re_c"), (Panel::Lambda, "error of the flutter eigenvalue at Re = 25.2")])
        {
            let rs: Vec<&ChartRow> = rows.iter().filter(|r| r.panel == panel && r.relative_error > 0.0 && r.seconds > 0.0).collect();
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
            for r in &rs {
                x0 = x0.min(r.seconds);
                x1 = x1.max(r.seconds);
                y0 = y0.min(r.relative_error);
                y1 = y1.max(r.relative_error);
            }
            if rs.is_empty() {
                (x0, x1, y0, y1) = (0.1, 100.0, 1e-6, 1.0);
            }
            let (x0, x1) = (x0 / 1.6, x1 * 1.6);
            let (y0, y1) = ((y0 / 3.0).min(1e-3), (y1 * 3.0).max(0.05));
            let (xmaj, xmin) = log_ticks(x0, x1);
            let (ymaj, ymin) = log_ticks(y0, y1);
            let mut ch = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 18))
                .margin(14)
                .x_label_area_size(48)
                .y_label_area_size(72)
                .build_cartesian_2d(
                    (x0..x1).log_scale().with_key_points(xmaj).with_light_points(xmin),
                    (y0..y1).log_scale().with_key_points(ymaj).with_light_points(ymin),
                )
                .map_err(es)?;
            ch.configure_mesh()
                .x_desc("wall time (s)")
                .y_desc("relative error")
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .x_label_formatter(&|v| tick_label(*v))
                .y_label_formatter(&|v| tick_label(*v))
                .bold_line_style(RGBColor(200, 200, 200))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(es)?;
            top = ch.plotting_area().get_pixel_range().1.start;
            for tol in ACCURACIES {
                if tol > y0 && tol < y1 {
                    ch.draw_series(DashedLineSeries::new(vec![(x0, tol), (x1, tol)], 6, 4, BLACK.stroke_width(1))).map_err(es)?;
                }
            }
            // series: eigen per model (through levels), transient per model/scheme/level/bracket
            let mut keys: Vec<(BenchModel, Method, String, u32, String)> = rs
                .iter()
                .map(|r| (r.model, r.method, r.scheme.clone(), if r.method == Method::Transient { r.level } else { 0 }, r.bracket.clone()))
                .collect();
            keys.sort();
            keys.dedup();
            for (model, method, scheme, level, bracket) in keys.iter() {
                let mut pts: Vec<&ChartRow> = rs
                    .iter()
                    .copied()
                    .filter(|r| {
                        r.model == *model
                            && r.method == *method
                            && &r.scheme == scheme
                            && (*method != Method::Transient || r.level == *level)
                            && &r.bracket == bracket
                    })
                    .collect();
                pts.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
                let col = series_colour(*method, scheme);
                let xy: Vec<(f64, f64)> = pts.iter().map(|r| (r.seconds, r.relative_error)).collect();
                if *method != Method::Transient {
                    ch.draw_series(LineSeries::new(xy, col.stroke_width(2))).map_err(es)?;
                } else if bracket == "16-22" {
                    ch.draw_series(DashedLineSeries::new(xy, 5, 4, col.stroke_width(1))).map_err(es)?;
                } else {
                    ch.draw_series(LineSeries::new(xy, col.stroke_width(1))).map_err(es)?;
                }
                for (k, r) in pts.iter().enumerate() {
                    let at = ch.backend_coord(&(r.seconds, r.relative_error));
                    // multilevel runs of different targets often stop on the same level at the
                    // same error: the labels of one level are stacked (in order of wall time)
                    let same = pts[..k].iter().filter(|q| q.level == r.level).count() as i32;
                    let lift = if *method == Method::Multilevel { 12 * same } else { 0 };
                    draw_marker(area, at, model_marker(*model), 4, col, r.trustworthy)?;
                    let style = ("sans-serif", 11).into_font().color(&col);
                    let label = match r.target {
                        Some(t) if r.method == Method::Multilevel => format!("{t:.0e}:L{}", r.level),
                        _ => format!("L{}", r.level),
                    };
                    area.use_screen_coord().draw(&Text::new(label, (at.0 + 6, at.1 - 15 - lift), style)).map_err(es)?;
                }
            }
        }
        let (bx, _) = right.get_base_pixel();
        draw_legend(&right, (bx + 4, top), &legend)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrapolation_recovers_a_known_limit_and_falls_back_when_not_monotone() {
        // R_L = 2 + 0.3 h^1.5 with h = 2^-L: Richardson over the three finest levels is exact
        let f = |l: u32| 2.0 + 0.3 * 2f64.powi(-(l as i32)).powf(1.5);
        let vals: Vec<(u32, f64)> = (0..=4).map(|l| (l, f(l))).collect();
        let (r, p, levels, ok) = extrapolate(&vals);
        assert!(ok && levels == vec![2, 3, 4]);
        assert!((r.unwrap() - 2.0).abs() < 1e-12 && (p.unwrap() - 1.5).abs() < 1e-12, "{r:?} {p:?}");
        // a non-monotone last difference: the finest level is the reference, flagged
        let bad = [(1, 18.6997), (2, 18.72962), (3, 18.72979), (4, 18.72917)];
        let (r, p, levels, ok) = extrapolate(&bad);
        assert!(!ok && p.is_none() && levels == vec![4] && r == Some(18.72917));
        // a gap in the levels is not extrapolated either
        let (_, _, _, ok) = extrapolate(&[(1, f(1)), (2, f(2)), (4, f(4))]);
        assert!(!ok);
    }

    #[test]
    fn multilevel_levels_fill_the_reference_and_give_their_own_rows() {
        // Re_c(L) = 19 + 0.4 h^3, h = 2^-L: single-level eigen onsets at levels 1, 2 and a
        // multilevel run over levels 0-3 (its level 2 off by 1e-9 relative)
        let f = |l: u32| 19.0 + 0.4 * 2f64.powi(-3 * l as i32);
        let mut e1 = blank("eigen_onset/solid2d/L1".into(), BenchModel::Solid2d, PointKind::EigenOnset, 1);
        e1.re_c = Some(f(1));
        let mut e2 = blank("eigen_onset/solid2d/L2".into(), BenchModel::Solid2d, PointKind::EigenOnset, 2);
        e2.re_c = Some(f(2));
        let mut ml = blank("multilevel/solid2d/tol5e-6".into(), BenchModel::Solid2d, PointKind::MultilevelOnset, 3);
        ml.levels = (0..=3)
            .map(|l| LevelValue {
                level: l,
                unknowns: 100 << (2 * l),
                re_c: if l == 2 { f(2) * (1.0 + 1e-9) } else { f(l) },
                omega_c: 3.0,
                converged: true,
                seconds: 1.0,
            })
            .collect();
        ml.re_c = Some(f(3));
        ml.target = Some(5e-6);
        ml.estimate = Some(1e-5);
        ml.seconds = 4.0;
        let pts = vec![e1, e2, ml];
        let (on, from_ml, diff) = onset_by_level(&pts, BenchModel::Solid2d);
        assert_eq!(on.iter().map(|x| x.0).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
        assert_eq!(from_ml, vec![0, 1, 2, 3]);
        assert!((diff.unwrap() - 1e-9).abs() < 1e-12, "{diff:?}");
        let r = references(&pts, BenchModel::Solid2d);
        assert_eq!(r.re_c_levels, vec![1, 2, 3]);
        // the 1e-9 (1.9e-8 absolute) offset of level 2 moves the limit by about a third of it
        // (1/7 directly, more through the observed order) and the order by about 6e-6
        assert!((r.re_c.unwrap() - 19.0).abs() < 1.9e-8 && (r.re_c_order.unwrap() - 3.0).abs() < 1e-4, "{r:?}");
        let rows = chart_rows(&pts, &[r]);
        let m: Vec<&ChartRow> = rows.iter().filter(|x| x.method == Method::Multilevel).collect();
        assert_eq!(m.len(), 1);
        assert_eq!((m[0].level, m[0].target, m[0].estimate), (3, Some(5e-6), Some(1e-5)));
        assert!((m[0].relative_error - 0.4 / 512.0 / 19.0).abs() < 1e-9);
        // without the multilevel run the reference falls back to the finest level, flagged
        let r2 = references(&pts[..2], BenchModel::Solid2d);
        assert!(r2.re_c_order.is_none() && r2.re_c == Some(f(2)) && !r2.note.is_empty());
    }

    #[test]
    fn fastest_below_ignores_untrustworthy_points() {
        let row = |secs: f64, err: f64, trusted: bool| ChartRow {
            panel: Panel::Onset,
            model: BenchModel::Beam1d,
            method: Method::Transient,
            level: 1,
            unknowns: 1,
            scheme: "midpoint".into(),
            per_period: 25.0,
            bracket: "18-20".into(),
            value: 0.0,
            value_im: 0.0,
            reference: 0.0,
            reference_im: 0.0,
            relative_error: err,
            seconds: secs,
            trustworthy: trusted,
            target: None,
            estimate: None,
        };
        let rows = vec![row(1.0, 1e-3, false), row(5.0, 2e-3, true), row(3.0, 0.02, true)];
        let best = fastest_below(&rows, Panel::Onset, 0.01).unwrap();
        assert_eq!(best.seconds, 5.0);
        assert!(fastest_below(&rows, Panel::Lambda, 0.01).is_none());
    }
}
