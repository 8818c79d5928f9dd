//! `velum track <case>`: the flutter onset of an FSI case, with a verdict.
//!
//! One level (`mesh.level`): the sweep and the refined onset. With
//! `track.accuracy` (or `--accuracy TOL`): levels upward from
//! `track.coarse_level` until the Richardson error estimate is below TOL.
//! Verdict: `onset` (exit 0), `stable_throughout` or `unstable_throughout`
//! (no sign change of sigma on any tracked branch in the sweep: exit 3).
//! Every onset carries its Hopf normal form (docs/criticality.md): the result
//! line ends with the criticality and the tip-normalised c1, summary.json's
//! `onset` holds `criticality`, `l1`, `normal_form`, `c1_change` and the
//! `sign_convention`.

use super::turek_hron::th_name;
use super::Job;
use crate::error::Result;
use crate::io::OutDir;
use crate::models::turek_hron::{TurekHronFsi, LENGTH_SCALE};
use crate::studies::fsi::{AccurateOnset, FsiTrack};
use crate::studies::turek_hron::{self as th, hertz};
use crate::studies::{self, Track};
use crate::system::System;
use serde::Serialize;

#[derive(Serialize)]
struct TrackTimings {
    total_seconds: f64,
    base_seconds: f64,
    eigen_seconds: f64,
}

/// What the sweep says about stability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// sigma changes sign on a tracked branch: the onset was located.
    Onset,
    /// Every tracked eigenvalue has sigma < 0 at every point of the sweep.
    StableThroughout,
    /// A tracked eigenvalue has sigma > 0 at every point of the sweep.
    UnstableThroughout,
}

/// The located onset as summary.json reports it.
#[derive(Serialize)]
struct OnsetSummary {
    re_c: f64,
    omega_c: f64,
    bracket: [f64; 2],
    solves: usize,
    converged: bool,
    sigma_at_re_c: f64,
    branch: String,
    /// The accuracy-targeted onset's error estimate (None on one level).
    error_estimate: Option<f64>,
    /// supercritical / subcritical / not_decisive (None: the normal form failed, see warnings).
    criticality: Option<&'static str>,
    l1: Option<f64>,
    /// The Hopf normal form on the finest level (sign convention inside).
    normal_form: Option<crate::studies::fsi::FsiCriticality>,
    /// Relative change of the tip-normalised c1 from the level below (accuracy-targeted only).
    c1_change: Option<f64>,
    sign_convention: &'static str,
}

#[derive(Serialize)]
struct TrackResults<'a> {
    verdict: Verdict,
    onset: Option<OnsetSummary>,
    track: &'a FsiTrack,
    /// The levels, estimate and flags of the accuracy-targeted onset.
    #[serde(skip_serializing_if = "Option::is_none")]
    accuracy: Option<&'a AccurateOnset>,
}

/// One row of loci.csv.
#[derive(Serialize)]
struct LocusRow<'a> {
    branch: usize,
    label: &'a str,
    re: f64,
    sigma: f64,
    omega: f64,
    residual_rel: f64,
    overlap: f64,
}

/// Verdict of a sweep from its branches.
fn verdict(t: &FsiTrack) -> Verdict {
    if t.track.onset.is_some() {
        return Verdict::Onset;
    }
    let first_max = t.track.branches.iter().filter_map(|b| b.points.first().map(|p| p.re)).fold(f64::NEG_INFINITY, f64::max);
    if first_max > 0.0 {
        Verdict::UnstableThroughout
    } else {
        Verdict::StableThroughout
    }
}

/// Decimal places that show a bracket's width: two digits beyond its first.
fn digits(lo: f64, hi: f64) -> usize {
    let w = (hi - lo).abs();
    if !(w > 0.0) {
        return 10;
    }
    ((-(w.log10())).ceil() as i64 + 2).clamp(2, 15) as usize
}

fn write_loci(out: &OutDir, t: &FsiTrack) -> Result<()> {
    let rows: Vec<LocusRow> = t
        .track
        .branches
        .iter()
        .flat_map(|b| {
            b.points.iter().map(move |p| LocusRow {
                branch: b.id,
                label: &b.label,
                re: p.p,
                sigma: p.re,
                omega: p.im,
                residual_rel: p.residual_rel,
                overlap: p.overlap,
            })
        })
        .collect();
    out.write_records("loci.csv", &rows)?;
    Ok(())
}

pub fn run(job: &Job) -> Result<i32> {
    let (case, args) = (&job.case, &job.args);
    let (m, res, acc) = match studies::track(case, &job.progress)? {
        Track::TurekHron { model, result } => return turek_hron(job, model, result),
        Track::Fsi { model, sweep, accuracy } => (model, sweep, accuracy),
    };
    let out = job.dir()?;
    write_loci(&out, &res)?;
    if args.figures {
        crate::figures::fsi::loci_figures(&res, &m, &out, &format!("{} (level {})", case.name(), m.mesh.level))?;
    }
    let v = verdict(&res);
    let timings = TrackTimings {
        total_seconds: acc.as_ref().map(|a| a.total_seconds).unwrap_or(res.total_seconds),
        base_seconds: res.track.seconds_base,
        eigen_seconds: res.track.seconds_eigen,
    };
    let onset_summary = match (&acc, &res.track.onset) {
        (Some(a), Some(o)) => Some(OnsetSummary {
            re_c: a.re_c,
            omega_c: a.omega_c,
            bracket: o.bracket,
            solves: a.levels.last().map(|l| l.eigen_solves).unwrap_or(o.solves),
            converged: a.levels.iter().all(|l| l.converged),
            sigma_at_re_c: a.levels.last().and_then(|l| l.newton.last().map(|h| h.sigma)).unwrap_or(o.sigma_at_p_c),
            branch: a.branch.clone(),
            error_estimate: a.error_estimate,
            criticality: a.criticality.as_ref().map(|c| c.criticality.as_str()),
            l1: a.criticality.as_ref().map(|c| c.l1),
            normal_form: a.criticality.clone(),
            c1_change: a.c1_change,
            sign_convention: crate::studies::fsi::SIGN_CONVENTION,
        }),
        (None, Some(o)) => Some(OnsetSummary {
            re_c: o.p_c,
            omega_c: o.omega_c,
            bracket: o.bracket,
            solves: o.solves,
            converged: o.converged,
            sigma_at_re_c: o.sigma_at_p_c,
            branch: res.track.branches[o.branch].label.clone(),
            error_estimate: None,
            criticality: res.criticality.as_ref().map(|c| c.criticality.as_str()),
            l1: res.criticality.as_ref().map(|c| c.l1),
            normal_form: res.criticality.clone(),
            c1_change: None,
            sign_convention: crate::studies::fsi::SIGN_CONVENTION,
        }),
        _ => None,
    };
    let mut warnings = res.track.warnings.clone();
    if let Some(a) = &acc {
        warnings.extend(a.flags.iter().cloned());
    }
    let (lo, hi) = (res.re_values.first().copied().unwrap_or(f64::NAN), res.re_values.last().copied().unwrap_or(f64::NAN));
    match v {
        Verdict::StableThroughout => {
            warnings.push(format!("no onset in [{lo}, {hi}]: every tracked eigenvalue is stable (sigma < 0) throughout the sweep"))
        }
        Verdict::UnstableThroughout => {
            warnings.push(format!("no onset in [{lo}, {hi}]: a tracked eigenvalue is unstable (sigma > 0) throughout the sweep"))
        }
        Verdict::Onset => {}
    }
    out.write_json(
        "summary.json",
        &job.summary(
            "track",
            m.info(),
            timings,
            warnings,
            TrackResults { verdict: v, onset: onset_summary, track: &res, accuracy: acc.as_deref() },
        ),
    )?;
    match (&acc, &res.track.onset) {
        (Some(a), Some(_)) => {
            let lv: Vec<String> = a.levels.iter().map(|l| l.level.to_string()).collect();
            let fin = a.levels.last();
            println!(
                "onset: Re_c = {:.8}, omega_c = {:.8} ({}), estimated error {} (levels {}, {}), target {:.1e} {}; {} eigen solves on the finest level ({} unknowns), {:.1} s; {}",
                a.re_c,
                a.omega_c,
                a.branch,
                a.error_estimate.map(|e| format!("{e:.1e}")).unwrap_or("none".into()),
                lv.join(","),
                match (a.observed_order, a.order_used) {
                    (Some(p), Some(u)) if (p - u).abs() > 1e-12 => format!("observed order {p:.2}, estimated with {u}"),
                    (Some(p), _) => format!("observed order {p:.2}"),
                    _ => "no order".into(),
                },
                a.target,
                if a.reached { "reached" } else { "NOT reached" },
                fin.map(|l| l.eigen_solves).unwrap_or(0),
                fin.map(|l| l.unknowns).unwrap_or(0),
                a.total_seconds,
                match &a.criticality {
                    Some(c) => format!(
                        "{}{}",
                        c.brief(),
                        a.c1_change.map(|d| format!(", c1 change from the level below {d:.1e}")).unwrap_or_default()
                    ),
                    None => "normal form not computed (see summary.json warnings)".into(),
                }
            );
        }
        (_, Some(o)) => {
            let d = digits(o.bracket[0], o.bracket[1]).max(8);
            println!(
                "onset: Re_c = {:.8}, omega_c = {:.8} (branch {}), bracket [{:.d$}, {:.d$}], {} refinement solves, {} eigen solves in all, {:.1} s, {} unknowns; {}",
                o.p_c,
                o.omega_c,
                res.track.branches[o.branch].label,
                o.bracket[0],
                o.bracket[1],
                o.solves,
                res.track.eigen_solves,
                res.total_seconds,
                res.unknowns,
                res.criticality.as_ref().map(|c| c.brief()).unwrap_or_else(|| "normal form not computed (see summary.json warnings)".into())
            );
        }
        (_, None) => {
            let what = if v == Verdict::UnstableThroughout { "unstable throughout" } else { "stable throughout" };
            println!("no onset in [{lo}, {hi}]: {what} ({} tracked branches, {} unknowns)", res.track.branches.len(), m.n_dofs());
            return Ok(3);
        }
    }
    Ok(0)
}

/// One row of a Turek-Hron loci.csv.
#[derive(Serialize)]
struct ThLocusRow<'a> {
    branch: usize,
    label: &'a str,
    u_mean: f64,
    re: f64,
    sigma: f64,
    omega: f64,
    growth_rate_per_s: f64,
    frequency_hz: f64,
    residual_rel: f64,
    overlap: f64,
}

/// `velum track` of a Turek-Hron case: loci.csv (U, Re, sigma, omega, growth
/// [1/s], f [Hz]), onset_newton.csv; exit 3 when no tracked branch changes sign.
fn turek_hron(job: &Job, m: TurekHronFsi, st: th::TrackStudy) -> Result<i32> {
    let out = job.dir()?;
    let nu = st.materials.nu_f;
    let rows: Vec<ThLocusRow> = st
        .track
        .branches
        .iter()
        .flat_map(|b| {
            b.points.iter().map(move |p| {
                let ts = LENGTH_SCALE / p.p;
                ThLocusRow {
                    branch: b.id,
                    label: &b.label,
                    u_mean: p.p,
                    re: p.p * LENGTH_SCALE / nu,
                    sigma: p.re,
                    omega: p.im,
                    growth_rate_per_s: p.re / ts,
                    frequency_hz: hertz(p.im, ts),
                    residual_rel: p.residual_rel,
                    overlap: p.overlap,
                }
            })
        })
        .collect();
    out.write_records("loci.csv", &rows)?;
    if let Some(n) = &st.onset_newton {
        out.write_records("onset_newton.csv", &n.history)?;
    }
    if job.args.figures {
        crate::figures::turek_hron::track_figure(&out, &st, &format!("{} materials, level {}", th_name(&job.case), st.level))?;
    }
    let mut warnings = st.warnings.clone();
    // without a sign change: unstable throughout if a tracked branch starts unstable
    let unstable_at_start = st.track.branches.iter().any(|b| b.points.first().is_some_and(|p| p.re > 0.0));
    let verdict = if unstable_at_start { "unstable throughout" } else { "stable throughout" };
    if st.onset.is_none() {
        warnings.push(format!("no onset: no sign change of Re(lambda) on any tracked branch in the sweep ({verdict})"));
    }
    if let Some(a) = &st.accuracy {
        out.write_records("onset_levels.csv", &a.levels)?;
        warnings.extend(a.flags.iter().cloned());
    }
    let timings =
        TrackTimings { total_seconds: st.total_seconds, base_seconds: st.track.seconds_base, eigen_seconds: st.track.seconds_eigen };
    out.write_json("summary.json", &job.summary("track", m.info(), timings, warnings, &st))?;
    if let Some(a) = &st.accuracy {
        let levels: Vec<String> = a.levels.iter().map(|l| format!("{}: {:.8}", l.level, l.u_c)).collect();
        println!(
            "{} materials, accuracy-targeted onset over levels [{}] (U_c [m/s]): U_c = {:.8} m/s (Re_c = {:.6}), f_c = {:.5} Hz at level {} ({} unknowns); estimate {} (order {}), limit U_c = {}, f_c = {}; target {:e} {}; {:.1} s",
            th_name(&job.case),
            levels.join(", "),
            a.u_c,
            a.re_c,
            a.frequency_hz,
            st.level,
            st.unknowns,
            a.error_estimate.map(|e| format!("{e:.2e}")).unwrap_or_else(|| "-".into()),
            a.observed_order.map(|p| format!("{p:.2}")).unwrap_or_else(|| "-".into()),
            a.u_c_extrapolated.map(|u| format!("{u:.8} m/s")).unwrap_or_else(|| "-".into()),
            a.frequency_extrapolated_hz
                .map(|f| format!("{f:.5} Hz (+- {:.1e})", a.frequency_error_estimate.unwrap_or(f64::NAN)))
                .unwrap_or_else(|| "-".into()),
            a.target,
            if a.reached { "reached" } else { "NOT reached" },
            st.total_seconds
        );
        return Ok(0);
    }
    match &st.onset {
        Some(o) => println!(
            "{} materials, level {} ({} unknowns): onset U_c = {:.8} m/s (Re_c = {:.6}), f_c = {:.5} Hz (omega_c = {:.6} U/D), branch {}, {}, sweep bracket U in [{:.4}, {:.4}] m/s; {:.1} s{}",
            th_name(&job.case),
            st.level,
            st.unknowns,
            o.u_c,
            o.re_c,
            o.frequency_hz,
            o.omega_c,
            o.branch,
            if o.converged { format!("Newton converged in {} iterates", o.newton_iterations) } else { "NOT converged".into() },
            o.bracket[0],
            o.bracket[1],
            st.total_seconds,
            match (&st.normal_form, &st.point_a) {
                (Some(nf), Some(a)) => format!(
                    "; {}, c1 = {:.4e}{:+.4e}i, uy(A) of the cycle: A^2 = {} (U - U_c)",
                    nf.criticality.as_str(),
                    nf.c1[0],
                    nf.c1[1],
                    a.amplitude_sq_per_u.map(|k| format!("{k:.4e} m^2 s/m")).unwrap_or_else(|| "-".into())
                ),
                (Some(nf), None) => format!("; {}", nf.criticality.as_str()),
                _ => String::new(),
            }
        ),
        None => println!(
            "{} materials, level {}: no onset in [{}, {}] (Re): {verdict} ({} branches tracked)",
            th_name(&job.case),
            st.level,
            st.re_values.first().copied().unwrap_or(f64::NAN),
            st.re_values.last().copied().unwrap_or(f64::NAN),
            st.track.branches.len()
        ),
    }
    Ok(if st.onset.is_some() { 0 } else { 3 })
}
