//! The verbs for cases of kind `turek_hron` (the Turek-Hron benchmark):
//! each resolves nothing itself beyond the job, calls one study of
//! [`crate::studies::turek_hron`], writes summary.json, CSV tables and (with
//! `--figures`) PNG/SVG figures, and prints one line.
//!
//! * steady: quantities.csv (value, published, value/published - 1); figures:
//!   the mesh, the flow (CFD model);
//! * eigen: eigenvalues.csv (sigma, omega in U/D, growth [1/s], f [Hz], flag
//!   energy share, bending shape), in_vacuo.csv, mode_origin.csv (the coupling
//!   homotopy of the dominant pair), eigenvector_dominant.csv (flag centreline);
//!   figure: the dominant mode (flag deflected by Re x, Im x; |Re u'|);
//! * track: loci.csv (U, Re, sigma, omega, growth [1/s], f [Hz]), onset_newton.csv;
//!   exit 3 when no tracked branch changes sign;
//! * run: trace.csv (t [s], ux, uy [m], drag, lift [N/m]), periodic.csv; exit 1
//!   when the run stopped early (trace and summary kept);
//! * validate turek-hron-convergence: convergence.csv.

use super::Job;
use crate::assembly::{Assembled, Want};
use crate::error::Result;
use crate::io::matrix_market::export_eigenproblem;
use crate::io::Progress;
use crate::models::turek_hron::{TurekHronFsi, TurekHronScene, LENGTH_SCALE};
use crate::studies::turek_hron::{self as th, hertz, phase_aligned, ModeKind};
use crate::system::System;
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct Seconds {
    total_seconds: f64,
}

fn pct(x: Option<f64>) -> String {
    x.map(|e| format!("{:+.3} %", 100.0 * e)).unwrap_or_else(|| "-".into())
}

fn test_name(case: &crate::case::Case) -> String {
    case.turek_hron.as_ref().map(|t| format!("{:?}", t.benchmark).to_uppercase()).unwrap_or_default()
}

/// `velum steady`.
pub fn steady(job: &Job, scene: TurekHronScene, st: th::SteadyStudy) -> Result<()> {
    let out = job.dir()?;
    out.write_records("quantities.csv", &st.quantities)?;
    let mut warnings = Vec::new();
    if job.args.vtk {
        warnings.push("--vtk: the turek_hron kind has no VTK output yet".into());
    }
    if job.args.figures {
        crate::figures::turek_hron::mesh_figure(&out, st.steady.level)?;
        if let TurekHronScene::Cfd(m) = &scene {
            crate::figures::turek_hron::flow_figure(&out.file("flow"), m, &st.state)?;
        } else {
            warnings.push("--figures: the mesh is drawn; a flow figure is drawn for the CFD model only".into());
        }
    }
    let halvings = st.steady.solve.continuation.halvings;
    if halvings > 0 {
        warnings.push(format!("continuation halved its step {halvings} times"));
    }
    out.write_json(
        "summary.json",
        &job.summary("steady", scene.info(), Seconds { total_seconds: st.steady.solve.seconds }, warnings, &st),
    )?;
    let q: Vec<String> = st
        .quantities
        .iter()
        .map(|r| {
            format!(
                "{} = {:.6e} {}{}",
                r.quantity,
                r.value,
                r.unit,
                r.published.map(|p| format!(" (published {p:.4e}, {})", pct(r.relative_error))).unwrap_or_default()
            )
        })
        .collect();
    println!(
        "{} level {} ({} unknowns): {}; {:.2} s",
        test_name(&job.case),
        st.steady.level,
        st.steady.unknowns,
        q.join(", "),
        st.steady.solve.seconds
    );
    Ok(())
}

#[derive(Serialize)]
struct EigenTimings {
    base_state_seconds: f64,
    assembly_seconds: f64,
    eigen_seconds: f64,
    mode_origin_seconds: Option<f64>,
    rigid_obstacle_seconds: Option<f64>,
    total_seconds: f64,
}

/// One row of eigenvalues.csv.
#[derive(Serialize)]
struct PairRow<'a> {
    sigma: f64,
    omega: f64,
    growth_rate_per_s: f64,
    frequency_hz: f64,
    residual_rel: f64,
    converged: bool,
    structure_share: f64,
    kind: ModeKind,
    bending_mode: Option<usize>,
    bending_overlap: Option<f64>,
    tip_ratio_ux_uy: Option<f64>,
    label: &'a str,
}

#[derive(Serialize)]
struct PathRow {
    s: f64,
    sigma: f64,
    omega: f64,
}

#[derive(Serialize)]
struct ShapeRow {
    x_m: f64,
    dx_re: f64,
    dy_re: f64,
    dx_im: f64,
    dy_im: f64,
}

/// `velum eigen`.
pub fn eigen(job: &Job, export_dir: Option<&Path>, m: TurekHronFsi, st: th::EigenStudy) -> Result<()> {
    if let Some(dir) = export_dir {
        let mut a = Assembled::default();
        m.assemble(0.0, &st.state, &vec![0.0; st.state.len()], Want::MATRICES, &mut a)?;
        let c = [format!("velum eigen {}, U = {} m/s, lambda in U/D", job.args.case.display(), m.params.u_mean)];
        export_eigenproblem(dir, m.pattern(), &a.k, &a.c, &c)?;
    }
    let out = job.dir()?;
    let rows: Vec<PairRow> = st
        .scan
        .eigenvalues
        .iter()
        .map(|p| PairRow {
            sigma: p.re,
            omega: p.im,
            growth_rate_per_s: p.growth_rate_per_s,
            frequency_hz: p.frequency_hz,
            residual_rel: p.residual_rel,
            converged: p.converged,
            structure_share: p.structure_share,
            kind: p.kind,
            bending_mode: p.bending_mode,
            bending_overlap: p.bending_overlap,
            tip_ratio_ux_uy: p.tip_ratio_ux_uy,
            label: &p.label,
        })
        .collect();
    out.write_records("eigenvalues.csv", &rows)?;
    out.write_records("in_vacuo.csv", &st.in_vacuo)?;
    if let Some(o) = &st.dominant_origin {
        let rows: Vec<PathRow> = o.path.iter().map(|p| PathRow { s: p[0], sigma: p[1], omega: p[2] }).collect();
        out.write_records("mode_origin.csv", &rows)?;
    }
    if let Some(d) = &st.dominant {
        let x = phase_aligned(&m, &d.vector);
        let a = m.point_a_perturbation(&x)[1].norm().max(1e-300);
        let rows: Vec<ShapeRow> = m
            .centreline_perturbation(&x)
            .iter()
            .map(|(xr, p)| ShapeRow {
                x_m: LENGTH_SCALE * xr,
                dx_re: p[0].re / a,
                dy_re: p[1].re / a,
                dx_im: p[0].im / a,
                dy_im: p[1].im / a,
            })
            .collect();
        out.write_records("eigenvector_dominant.csv", &rows)?;
    }
    let mut warnings: Vec<String> = st
        .scan
        .eigenvalues
        .iter()
        .filter(|p| !p.converged)
        .map(|p| format!("eigenvalue {:.6e}{:+.6e}i not converged (residual_rel {:.1e})", p.re, p.im, p.residual_rel))
        .collect();
    if let Some(o) = &st.dominant_origin {
        warnings.extend(o.warnings.iter().cloned());
    }
    if st.dominant.is_none() {
        warnings.push("no converged oscillating eigenvalue; add shifts or raise eigen.nev".into());
    }
    if job.args.figures {
        match &st.dominant {
            Some(d) => crate::figures::turek_hron::eigen_mode_figure(&out, "dominant_mode", &test_name(&job.case), &m, &st.state, d)?,
            None => warnings.push("--figures: no dominant pair to draw".into()),
        }
    }
    if job.args.vtk {
        warnings.push("--vtk: the turek_hron kind has no VTK output yet".into());
    }
    let timings = EigenTimings {
        base_state_seconds: st.base_state.solve.seconds,
        assembly_seconds: st.scan.assembly_seconds,
        eigen_seconds: st.scan.eigen_seconds,
        mode_origin_seconds: st.dominant_origin.as_ref().map(|o| o.seconds),
        rigid_obstacle_seconds: st.rigid_obstacle.as_ref().map(|r| r.seconds),
        total_seconds: st.total_seconds,
    };
    out.write_json("summary.json", &job.summary("eigen", m.info(), timings, warnings, &st))?;
    let name = test_name(&job.case);
    match &st.dominant {
        Some(d) => println!(
            "{name} level {} ({} unknowns), U = {} m/s: {}: lambda = {:.6} {:+.6}i U/D (growth {:+.4} 1/s, {:.4} Hz{}), {}; {}; {:.1} s",
            st.level,
            st.unknowns,
            m.params.u_mean,
            if d.re > 0.0 { "UNSTABLE" } else { "stable" },
            d.re,
            d.im,
            d.growth_rate_per_s,
            d.frequency_hz,
            st.published
                .as_ref()
                .map(|p| format!(
                    "; published uy(A) {} Hz, ux(A) {} Hz",
                    p.uy_frequency,
                    p.ux_frequency.map(|f| f.to_string()).unwrap_or("-".into())
                ))
                .unwrap_or_default(),
            d.label,
            st.dominant_origin.as_ref().map(|o| o.description.as_str()).unwrap_or("origin not traced"),
            st.total_seconds
        ),
        None => println!("{name} level {}: no converged oscillating eigenvalue (see summary.json)", st.level),
    }
    Ok(())
}

#[derive(Serialize)]
struct TrackTimings {
    total_seconds: f64,
    base_seconds: f64,
    eigen_seconds: f64,
}

/// One row of loci.csv.
#[derive(Serialize)]
struct LocusRow<'a> {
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

/// `velum track`.
pub fn track(job: &Job, m: TurekHronFsi, st: th::TrackStudy) -> Result<i32> {
    let out = job.dir()?;
    let nu = st.materials.nu_f;
    let rows: Vec<LocusRow> = st
        .track
        .branches
        .iter()
        .flat_map(|b| {
            b.points.iter().map(move |p| {
                let ts = LENGTH_SCALE / p.p;
                LocusRow {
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
        crate::figures::turek_hron::track_figure(&out, &st, &format!("{} materials, level {}", test_name(&job.case), st.level))?;
    }
    let mut warnings = st.warnings.clone();
    // without a sign change: unstable throughout if a tracked branch starts unstable
    let unstable_at_start = st.track.branches.iter().any(|b| b.points.first().is_some_and(|p| p.re > 0.0));
    let verdict = if unstable_at_start { "unstable throughout" } else { "stable throughout" };
    if st.onset.is_none() {
        warnings.push(format!("no onset: no sign change of Re(lambda) on any tracked branch in the sweep ({verdict})"));
    }
    let timings =
        TrackTimings { total_seconds: st.total_seconds, base_seconds: st.track.seconds_base, eigen_seconds: st.track.seconds_eigen };
    out.write_json("summary.json", &job.summary("track", m.info(), timings, warnings, &st))?;
    match &st.onset {
        Some(o) => println!(
            "{} materials, level {} ({} unknowns): onset U_c = {:.8} m/s (Re_c = {:.6}), f_c = {:.5} Hz (omega_c = {:.6} U/D), branch {}, {}, sweep bracket U in [{:.4}, {:.4}] m/s; {:.1} s",
            test_name(&job.case),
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
            st.total_seconds
        ),
        None => println!(
            "{} materials, level {}: no onset in [{}, {}] (Re): {verdict} ({} branches tracked)",
            test_name(&job.case),
            st.level,
            st.re_values.first().copied().unwrap_or(f64::NAN),
            st.re_values.last().copied().unwrap_or(f64::NAN),
            st.track.branches.len()
        ),
    }
    Ok(if st.onset.is_some() { 0 } else { 3 })
}

#[derive(Serialize)]
struct RunTimings {
    total_seconds: f64,
    seconds_per_step: f64,
    base_state_seconds: f64,
}

/// `velum run`.
pub fn run(job: &Job, m: TurekHronFsi, st: th::RunStudy) -> Result<i32> {
    let out = job.dir()?;
    out.write_records("trace.csv", &st.trace)?;
    out.write_records("periodic.csv", &st.periodic)?;
    if job.args.figures {
        crate::figures::turek_hron::run_figure(
            &out,
            &st,
            &format!("{} level {}, start {}", test_name(&job.case), st.level, st.start.name()),
        )?;
    }
    let mut warnings = Vec::new();
    if let Some(s) = &st.stopped_early {
        warnings.push(format!("run stopped early: {s}"));
    }
    if let Some(g) = &st.growth {
        match &g.fit {
            Some(f) if !f.trustworthy => warnings.push(format!("growth-rate fit not trustworthy: {}", f.reasons.join("; "))),
            None => warnings.push(format!("no growth-rate fit: {}", g.fit_method)),
            _ => {}
        }
    }
    if st.periodic.is_empty() {
        warnings.push("fewer than three mean crossings in the last periods: no periodic statistics".into());
    }
    if !st.periodicity.periodic {
        warnings.push(format!("uy(A) {}: no comparison with the published limit cycle", st.periodicity.verdict));
    }
    if job.args.vtk {
        warnings.push("--vtk: the turek_hron kind has no VTK output yet".into());
    }
    let timings =
        RunTimings { total_seconds: st.total_seconds, seconds_per_step: st.seconds_per_step, base_state_seconds: st.base_state_seconds };
    out.write_json("summary.json", &job.summary("run", m.info(), timings, warnings, &st))?;
    let per = st
        .periodic
        .iter()
        .filter(|p| p.quantity == "uy(A)" || p.quantity == "ux(A)")
        .map(|p| {
            format!(
                "{} {:.4e} +- {:.4e} m [{:.3} Hz]{}",
                p.quantity,
                p.mean,
                p.amplitude,
                p.frequency_hz,
                p.published_amplitude
                    .filter(|_| st.periodicity.periodic)
                    .map(|a| format!(
                        " (published +- {a:.4e} [{}], {})",
                        p.published_frequency_hz.unwrap_or(f64::NAN),
                        pct(p.relative_error_amplitude)
                    ))
                    .unwrap_or_default()
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let growth = st
        .growth
        .as_ref()
        .map(|g| {
            format!(
                "; early growth {} 1/s at {} Hz against the eigenvalue through the stepper {:.4} 1/s, {:.4} Hz",
                g.fit_growth_per_s.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
                g.fit_frequency_hz.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
                g.eigenvalue_discrete[0] * m.params.u_mean / LENGTH_SCALE,
                hertz(g.eigenvalue_discrete[1], LENGTH_SCALE / m.params.u_mean)
            )
        })
        .unwrap_or_default();
    println!(
        "{} level {}, start {}, {} steps of {} s to t = {:.3} s{}: {}{}{}; {:.3} s/step",
        test_name(&job.case),
        st.level,
        st.start.name(),
        st.steps_done,
        st.dt_s,
        st.t_end_s,
        if st.stopped_early.is_some() { " (STOPPED EARLY)" } else { "" },
        if per.is_empty() { "no periodic statistics".to_string() } else { per },
        if st.periodicity.periodic { String::new() } else { format!(" ({})", st.periodicity.verdict) },
        growth,
        st.seconds_per_step
    );
    Ok(super::run::run_exit(st.stopped_early.is_some(), st.interrupted))
}

/// `velum validate turek-hron-convergence`.
pub fn convergence(job: &Job, levels: &[u32], info: crate::models::ModelInfo) -> Result<()> {
    let r = th::convergence(&job.case, levels, &job.progress)?;
    job.progress.finish();
    let out = job.dir()?;
    out.write_records("convergence.csv", &r.levels)?;
    out.write_json(
        "summary.json",
        &job.summary("validate turek-hron-convergence", info, Seconds { total_seconds: r.total_seconds }, vec![], &r),
    )?;
    let name = test_name(&job.case);
    let last = r.levels.last();
    match (r.quantity, last) {
        ("flutter", Some(l)) => println!(
            "{name}: flutter pair at levels {:?}; finest (level {}, {} unknowns): growth {} 1/s, {} Hz; {:.1} s",
            levels,
            l.level,
            l.unknowns,
            l.growth_rate_per_s.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
            l.frequency_hz.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
            r.total_seconds
        ),
        (_, Some(l)) => println!(
            "{name}: levels {:?}; finest (level {}, {} unknowns): ux {}, uy {}, drag {}, lift {} against the published values; {:.1} s",
            levels,
            l.level,
            l.unknowns,
            pct(l.rel_ux),
            pct(l.rel_uy),
            pct(l.rel_drag),
            pct(l.rel_lift),
            r.total_seconds
        ),
        _ => println!("{name}: no levels"),
    }
    Ok(())
}
