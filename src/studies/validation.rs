//! Validation studies of the flutter onset (`velum validate <study> <case>`;
//! heavy, not run in CI):
//!
//! * `onset-convergence`: Re_c and omega_c by eigenvalue tracking at mesh
//!   levels `--levels` (default 1, 2, 3); observed order
//!   p = log2(|R1 - R2| / |R2 - R3|) and the Richardson extrapolation
//!   R_inf = R3 + (R3 - R2)/(2^p - 1). The mesh is flagged as unconverged
//!   when the relative level-to-level change |R_L - R_{L-1}| / R_L of the
//!   finest pair exceeds `ONSET_CHANGE_TOL` (1 %) ([`level_change_flags`]).
//! * `cross-validation`: at each Re of `--re` (default: 4 values
//!   around the onset and the reference Re), the eigenvalue of the monolithic
//!   J, M against the growth rate and frequency fitted to a transient started
//!   on the base state plus a small multiple of the eigenvector, with the
//!   midpoint rule (dt = T/50) and BDF2 at a coarse step (dt = T/12); the
//!   relative difference |lambda_transient - lambda_eigen| / |lambda_eigen|;
//!   and the paper's onset estimate (linear interpolation of transient growth
//!   rates between the two runs that bracket sigma = 0) beside the eigen onset.
//!
//! The former `stability-boundary` study is now `velum boundary`
//! ([`crate::studies::boundary`]).

use crate::analysis::extrapolation::{interpolated_zero, richardson};
use crate::case::{Case, FsiStart, TimeScheme};
use crate::error::{Result, VelumError};
use crate::io::{Progress, Silent};
use crate::models::fsi::Fsi;
use crate::solvers::eigen::EigenSettings;
use crate::solvers::newton::NewtonSettings;
use crate::studies::fsi::{fsi_eigen, fsi_shifts, run_fsi, steady_base, track_fsi};
use crate::studies::settings::OfCase;
use crate::system::System;
use serde::Serialize;
use std::time::Instant;

/// One mesh level of the onset convergence study.
#[derive(Debug, Clone, Serialize)]
pub struct OnsetLevel {
    pub level: u32,
    pub unknowns: usize,
    pub re_c: f64,
    pub omega_c: f64,
    pub converged: bool,
    pub eigen_solves: usize,
    pub seconds: f64,
}

/// The onset convergence table.
#[derive(Debug, Clone, Serialize)]
pub struct OnsetConvergence {
    pub levels: Vec<OnsetLevel>,
    pub observed_order: Option<f64>,
    pub re_c_extrapolated: Option<f64>,
    pub omega_c_extrapolated: Option<f64>,
    /// |R_finest - R_extrapolated| / R_extrapolated.
    pub finest_relative_error: Option<f64>,
    /// |R_L - R_{L-1}| / R_L for each level (None for the first).
    pub level_changes: Vec<Option<f64>>,
    /// The finest level-to-level change is below `ONSET_CHANGE_TOL`.
    pub mesh_converged: bool,
    /// Why the onset counts as unconverged in the mesh (None if converged).
    pub unconverged_reason: Option<String>,
}

// ---- mesh-convergence flag of the onset (level-to-level change) ----

/// Largest relative level-to-level change of Re_c for a mesh-converged onset.
pub const ONSET_CHANGE_TOL: f64 = 0.01;

/// Relative changes |R_L - R_{L-1}| / R_L along the levels, whether the
/// finest change is below `tol`, and the reason if not (fewer than two
/// levels: unconverged, nothing to compare).
pub fn level_change_flags(levels: &[OnsetLevel], tol: f64) -> (Vec<Option<f64>>, bool, Option<String>) {
    let mut ch = vec![None];
    for w in levels.windows(2) {
        ch.push(Some((w[1].re_c - w[0].re_c).abs() / w[1].re_c.abs().max(1e-300)));
    }
    ch.truncate(levels.len());
    let n = levels.len();
    if n < 2 {
        return (ch, false, Some("one mesh level only: convergence of the onset cannot be judged".into()));
    }
    let last = ch[n - 1].unwrap_or(f64::INFINITY);
    if last <= tol {
        (ch, true, None)
    } else {
        let reason = format!(
            "Re_c changes by {:.2} % from level {} ({} unknowns) to level {} ({} unknowns), more than {:.2} %: refine the mesh",
            100.0 * last,
            levels[n - 2].level,
            levels[n - 2].unknowns,
            levels[n - 1].level,
            levels[n - 1].unknowns,
            100.0 * tol
        );
        (ch, false, Some(reason))
    }
}

/// Onset at one level with explicit channel-mesh options (None: the case's defaults).
pub fn onset_at_level_opts(
    case_path: &dyn CaseSource,
    sets: &[String],
    level: u32,
    opts: Option<crate::mesh::channel::ChannelMeshOpts>,
) -> Result<OnsetLevel> {
    let t0 = Instant::now();
    let c = with_sets(case_path, sets, &[format!("mesh.level={level}")])?;
    let mut m = crate::models::fsi::Fsi::from_case_opts(&c, opts)?;
    let r = track_fsi(&mut m, &c, &Silent)?;
    let o = r.track.onset.ok_or_else(|| VelumError::solver("onset-convergence", format!("no onset found at level {level}")))?;
    Ok(OnsetLevel {
        level,
        unknowns: m.n_dofs(),
        re_c: o.p_c,
        omega_c: o.omega_c,
        converged: o.converged,
        eigen_solves: r.track.eigen_solves,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

// ---- end of the mesh-convergence flag ----

/// Where a study's case comes from: a case file or a built-in preset; each
/// point of a study loads it afresh with its own overrides.
pub trait CaseSource: Sync {
    /// The case with `section.field=value` overrides applied.
    fn load(&self, sets: &[String]) -> Result<Case>;
}

impl CaseSource for std::path::PathBuf {
    fn load(&self, sets: &[String]) -> Result<Case> {
        Case::load(self, sets)
    }
}

/// A built-in case by name ([`Case::preset`]).
#[derive(Debug, Clone, Copy)]
pub struct Preset<'a>(pub &'a str);

impl CaseSource for Preset<'_> {
    fn load(&self, sets: &[String]) -> Result<Case> {
        Case::preset_with(self.0, sets)
    }
}

fn with_sets(src: &dyn CaseSource, sets: &[String], extra: &[String]) -> Result<Case> {
    let mut all = sets.to_vec();
    all.extend_from_slice(extra);
    src.load(&all)
}

/// Onset by tracking at one mesh level (the case's [track] sweep and modes).
pub fn onset_at_level(case_path: &dyn CaseSource, sets: &[String], level: u32) -> Result<OnsetLevel> {
    onset_at_level_opts(case_path, sets, level, None)
}

pub fn onset_convergence(case_path: &dyn CaseSource, sets: &[String], levels: &[u32], progress: &dyn Progress) -> Result<OnsetConvergence> {
    let mut out = Vec::new();
    for &l in levels {
        // a stop request: the finished levels are the result
        if progress.interrupted().is_some() {
            break;
        }
        let r = onset_at_level(case_path, sets, l)?;
        progress
            .message(&format!("level {l}: {} unknowns, Re_c = {:.8}, omega_c = {:.8}, {:.1} s", r.unknowns, r.re_c, r.omega_c, r.seconds));
        out.push(r);
    }
    let (mut p, mut rex, mut wex, mut err) = (None, None, None, None);
    if out.len() >= 3 {
        let n = out.len();
        if let Some((pp, r)) = richardson(out[n - 3].re_c, out[n - 2].re_c, out[n - 1].re_c) {
            p = Some(pp);
            rex = Some(r);
            err = Some((out[n - 1].re_c - r).abs() / r);
            // omega with the same order
            let (a, b, c) = (out[n - 3].omega_c, out[n - 2].omega_c, out[n - 1].omega_c);
            wex = Some(c + (c - b) / (2f64.powf(pp) - 1.0));
            let _ = a;
        }
    }
    let (level_changes, mesh_converged, unconverged_reason) = level_change_flags(&out, ONSET_CHANGE_TOL);
    Ok(OnsetConvergence {
        levels: out,
        observed_order: p,
        re_c_extrapolated: rex,
        omega_c_extrapolated: wex,
        finest_relative_error: err,
        level_changes,
        mesh_converged,
        unconverged_reason,
    })
}

/// One row of the transient-eigenvalue cross-validation.
#[derive(Debug, Clone, Serialize)]
pub struct CrossRow {
    pub re_number: f64,
    pub scheme: TimeScheme,
    pub dt: f64,
    pub eigen_sigma: f64,
    pub eigen_omega: f64,
    /// What the eigenvalue is (e.g. "structure mode 2": the flutter candidate
    /// can change mode between Re values; the figure does not join them).
    pub eigen_label: String,
    pub transient_sigma: Option<f64>,
    pub transient_omega: Option<f64>,
    pub fit_quality: Option<f64>,
    pub trustworthy: bool,
    pub reasons: Vec<String>,
    /// |lambda_t - lambda_e| / |lambda_e|
    pub relative_difference: Option<f64>,
    pub seconds: f64,
}

/// The cross-validation study.
#[derive(Debug, Clone, Serialize)]
pub struct CrossValidation {
    pub rows: Vec<CrossRow>,
    pub eigen_onset: Option<f64>,
    /// The paper's method: interpolated zero of the transient growth rates (midpoint runs).
    pub transient_onset: Option<f64>,
    pub transient_onset_bdf2: Option<f64>,
    /// The paper's estimate reconstructed: linear interpolation, between the
    /// lowest and highest Re of the study, of the AMPLITUDE RATIO
    /// A(T)/A(0) = exp(sigma T) over a run of length T = ln(20)/sigma(Re_max)
    /// (the paper's reference run grows about 20-fold), to the value 1.
    pub amplitude_ratio_onset: Option<f64>,
    pub amplitude_ratio_run_length: Option<f64>,
}

pub fn cross_validation(
    case_path: &dyn CaseSource,
    sets: &[String],
    res: &[f64],
    periods: f64,
    progress: &dyn Progress,
) -> Result<CrossValidation> {
    let mut rows = Vec::new();
    for &re in res {
        // a stop request: the finished Re values are the result
        if progress.interrupted().is_some() {
            break;
        }
        // eigenvalue at this Re
        let c = with_sets(case_path, sets, &[format!("flow.re={re}")])?;
        let mut m = Fsi::from_case(&c)?;
        let ns = NewtonSettings::of(&c);
        let (q, _) = steady_base(&mut m, re, &ns, &Silent)?;
        let e = fsi_eigen(&m, &q, &fsi_shifts(&m, &c), &EigenSettings::of(&c))?;
        let f =
            e.flutter.clone().ok_or_else(|| VelumError::solver("cross-validation", format!("no structural eigenvalue at Re = {re}")))?;
        let period = 2.0 * std::f64::consts::PI / f.im.abs();
        for (scheme, per_period) in [(TimeScheme::Midpoint, 50.0), (TimeScheme::Bdf2, 12.0)] {
            let t0 = Instant::now();
            let dt = period / per_period;
            let steps = (periods * per_period).ceil() as usize;
            let sch = scheme.name();
            let c2 = with_sets(
                case_path,
                sets,
                &[
                    format!("flow.re={re}"),
                    format!("time.scheme={sch}"),
                    format!("time.dt={dt}"),
                    format!("time.steps={steps}"),
                    "time.ramp_steps=0".into(),
                    "fsi.start=\"base_eigenvector\"".into(),
                    "fsi.perturbation=1e-4".into(),
                    // full Newton: at a 1e-4 perturbation the step's residual test sits at the
                    // base state's round-off floor, where a kept matrix's linear convergence stops
                    // a few 1e-6 short in the growth rate (quadratic steps overshoot below it)
                    "time.newton=\"full\"".into(),
                ],
            )?;
            let mut m2 = Fsi::from_case(&c2)?;
            debug_assert_eq!(c2.fsi.as_ref().unwrap().start, FsiStart::BaseEigenvector);
            let r = run_fsi(&mut m2, &c2, &Silent, 0)?;
            let lam = (f.re * f.re + f.im * f.im).sqrt();
            let row = CrossRow {
                re_number: re,
                scheme,
                dt,
                eigen_sigma: f.re,
                eigen_omega: f.im.abs(),
                eigen_label: f.label.to_string(),
                transient_sigma: r.fit.as_ref().map(|x| x.growth_rate),
                transient_omega: r.fit.as_ref().map(|x| x.omega),
                fit_quality: r.fit.as_ref().map(|x| x.quality),
                trustworthy: r.fit.as_ref().map(|x| x.trustworthy).unwrap_or(false),
                reasons: r.fit.as_ref().map(|x| x.reasons.clone()).unwrap_or_else(|| vec!["no oscillation found".into()]),
                relative_difference: r.fit.as_ref().map(|x| ((x.growth_rate - f.re).powi(2) + (x.omega - f.im.abs()).powi(2)).sqrt() / lam),
                seconds: t0.elapsed().as_secs_f64(),
            };
            progress.message(&format!(
                "Re {re}: {sch} dt {dt:.4}: eigen {:.6} {:+.6}i, transient {:?} {:?}, rel. diff {:?}, trustworthy {} ({:.1} s)",
                row.eigen_sigma,
                row.eigen_omega,
                row.transient_sigma,
                row.transient_omega,
                row.relative_difference,
                row.trustworthy,
                row.seconds
            ));
            rows.push(row);
        }
    }
    // eigen onset from the eigenvalues of the sweep (interpolated) and the transients' (the paper's method)
    let eig: Vec<(f64, f64)> = rows.iter().filter(|r| r.scheme == TimeScheme::Midpoint).map(|r| (r.re_number, r.eigen_sigma)).collect();
    let tr: Vec<(f64, f64)> =
        rows.iter().filter(|r| r.scheme == TimeScheme::Midpoint).filter_map(|r| r.transient_sigma.map(|s| (r.re_number, s))).collect();
    let tb: Vec<(f64, f64)> =
        rows.iter().filter(|r| r.scheme == TimeScheme::Bdf2).filter_map(|r| r.transient_sigma.map(|s| (r.re_number, s))).collect();
    let (aro, arl) = amplitude_ratio_onset(&tr);
    Ok(CrossValidation {
        rows,
        eigen_onset: interpolated_zero(&eig),
        transient_onset: interpolated_zero(&tr),
        transient_onset_bdf2: interpolated_zero(&tb),
        amplitude_ratio_onset: aro,
        amplitude_ratio_run_length: arl,
    })
}

/// The paper's onset estimate from (Re, sigma) of its two end runs: the
/// amplitude ratio exp(sigma T) over T = ln(20)/sigma_max interpolated
/// linearly in Re to 1. Returns (Re estimate, T).
pub fn amplitude_ratio_onset(pts: &[(f64, f64)]) -> (Option<f64>, Option<f64>) {
    let mut v: Vec<(f64, f64)> = pts.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (Some(lo), Some(hi)) = (v.first().copied(), v.last().copied()) else { return (None, None) };
    if !(hi.1 > 0.0 && lo.1 < 0.0) {
        return (None, None);
    }
    let t = 20f64.ln() / hi.1;
    let (rl, rh) = ((lo.1 * t).exp(), (hi.1 * t).exp());
    (Some(lo.0 + (1.0 - rl) * (hi.0 - lo.0) / (rh - rl)), Some(t))
}
