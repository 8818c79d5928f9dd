//! `velum validate <study> <case>`: the heavy validation studies of the onset.

use super::args::{CriticalityArgs, Study};
use super::{CaseArgs, Job};
use crate::error::Result;
use crate::figures::fsi::cross_validation_figure;
use crate::io::Progress;
use crate::models::fsi::Fsi;
use crate::studies::criticality::{criticality_check, CriticalitySettings};
use crate::studies::validation::{cross_validation, onset_convergence, ONSET_CHANGE_TOL};
use serde::Serialize;
use std::time::Instant;

#[derive(Serialize)]
struct Seconds {
    total_seconds: f64,
}

/// One row of cross_validation.csv.
#[derive(Serialize)]
struct CrossCsvRow {
    re: f64,
    scheme: &'static str,
    dt: f64,
    eigen_sigma: f64,
    eigen_omega: f64,
    transient_sigma: Option<f64>,
    transient_omega: Option<f64>,
    fit_quality: Option<f64>,
    trustworthy: bool,
    relative_difference: Option<f64>,
}

/// One row of onset_convergence.csv.
#[derive(Serialize)]
struct LevelRow {
    level: u32,
    unknowns: usize,
    re_c: f64,
    omega_c: f64,
    eigen_solves: usize,
    seconds: f64,
}

/// One row of criticality_runs.csv.
#[derive(Serialize)]
struct CriticalityCsvRow {
    role: &'static str,
    re: f64,
    start: f64,
    dt: f64,
    steps_done: usize,
    first_amplitude: Option<f64>,
    last_amplitude: Option<f64>,
    outcome: &'static str,
    growth_intercept: Option<f64>,
    growth_slope: Option<f64>,
    omega_intercept: Option<f64>,
    omega_slope: Option<f64>,
    seconds: f64,
}

/// One row of criticality_envelope.csv.
#[derive(Serialize)]
struct EnvelopeCsvRow {
    run: usize,
    re: f64,
    t: f64,
    amplitude: f64,
    growth: f64,
    omega: f64,
}

fn criticality_settings(a: &CriticalityArgs) -> CriticalitySettings {
    let mut s = CriticalitySettings::default();
    if let Some(x) = a.delta {
        s.delta = x;
    }
    if let Some(x) = &a.factors {
        s.factors = x.clone();
    }
    if let Some(x) = a.cycle_periods {
        s.cycle_periods = x;
    }
    if let Some(x) = a.onset_periods {
        s.onset_periods = x;
    }
    if let Some(x) = a.steps_per_period {
        s.steps_per_period = x;
    }
    s
}

pub fn run(study: Study, args: &CaseArgs, levels: &[u32], re_values: &[f64], periods: f64, crit: &CriticalityArgs) -> Result<()> {
    let mut job = Job::new(args, &format!("validate-{}", study.name()))?;
    if job.args.out.is_none() {
        job.out = std::path::PathBuf::from("out").join(job.case.name()).join(format!("validate-{}", study.name()));
    }
    job.claim()?;
    match study {
        Study::TurekHronConvergence => {}
        // at the case's level
        Study::Criticality => job.preflight("validate", &[])?,
        _ => job.preflight("validate", levels)?,
    }
    let t0 = Instant::now();
    let name = job.case.name().to_string();
    let info = match study {
        Study::TurekHronConvergence => crate::studies::turek_hron::model_info(&job.case)?,
        _ => Fsi::from_case(&job.case)?.info(),
    };
    let command = format!("validate {}", study.name());
    job.progress.start(study.name(), 0);
    match study {
        Study::TurekHronConvergence => super::turek_hron::convergence(&job, levels, info)?,
        Study::OnsetConvergence => {
            let r = onset_convergence(&args.case, &args.set, levels, &job.progress)?;
            job.progress.finish();
            let dir = job.dir()?;
            let rows: Vec<LevelRow> = r
                .levels
                .iter()
                .map(|l| LevelRow {
                    level: l.level,
                    unknowns: l.unknowns,
                    re_c: l.re_c,
                    omega_c: l.omega_c,
                    eigen_solves: l.eigen_solves,
                    seconds: l.seconds,
                })
                .collect();
            dir.write_records("onset_convergence.csv", &rows)?;
            dir.write_json(
                "summary.json",
                &job.summary(&command, info, Seconds { total_seconds: t0.elapsed().as_secs_f64() }, vec![], &r),
            )?;
            if !args.quiet {
                println!("{:>6} {:>9} {:>16} {:>14} {:>8}", "level", "unknowns", "Re_c", "omega_c", "seconds");
                for l in &r.levels {
                    println!("{:>6} {:>9} {:>16.8} {:>14.8} {:>8.1}", l.level, l.unknowns, l.re_c, l.omega_c, l.seconds);
                }
            }
            println!(
                "observed order {:?}, extrapolated Re_c {:?}, finest level error {:?}",
                r.observed_order, r.re_c_extrapolated, r.finest_relative_error
            );
            match &r.unconverged_reason {
                Some(w) => println!("UNCONVERGED: {w}"),
                None => println!("mesh-converged: finest level-to-level change below {:.0} %", 100.0 * ONSET_CHANGE_TOL),
            }
        }
        Study::Criticality => {
            let r = criticality_check(&args.case, &args.set, &criticality_settings(crit), &job.progress)?;
            job.progress.finish();
            let dir = job.dir()?;
            let rows: Vec<CriticalityCsvRow> = r
                .runs
                .iter()
                .map(|x| CriticalityCsvRow {
                    role: x.role,
                    re: x.re,
                    start: x.start,
                    dt: x.dt,
                    steps_done: x.steps_done,
                    first_amplitude: x.first_amplitude,
                    last_amplitude: x.last_amplitude,
                    outcome: x.outcome,
                    growth_intercept: x.growth_line.map(|l| l.intercept),
                    growth_slope: x.growth_line.map(|l| l.slope),
                    omega_intercept: x.omega_line.map(|l| l.intercept),
                    omega_slope: x.omega_line.map(|l| l.slope),
                    seconds: x.seconds,
                })
                .collect();
            dir.write_records("criticality_runs.csv", &rows)?;
            let env: Vec<EnvelopeCsvRow> = r
                .runs
                .iter()
                .enumerate()
                .flat_map(|(i, x)| {
                    x.envelope.iter().map(move |p| EnvelopeCsvRow {
                        run: i + 1,
                        re: x.re,
                        t: p.t,
                        amplitude: p.amplitude,
                        growth: p.growth,
                        omega: p.omega,
                    })
                })
                .collect();
            dir.write_records("criticality_envelope.csv", &env)?;
            dir.write_records("criticality_checks.csv", &r.checks)?;
            crate::figures::criticality::criticality_figure(&r, &dir.file("criticality.png"), &name)?;
            dir.write_json(
                "summary.json",
                &job.summary(&command, info, Seconds { total_seconds: t0.elapsed().as_secs_f64() }, vec![], &r),
            )?;
            if !args.quiet {
                for c in &r.checks {
                    println!(
                        "{:<4} {}: measured {:?}, predicted {:.5}, relative error {:?} (tolerance {})",
                        match (c.pass, c.required) {
                            (true, _) => "ok",
                            (false, true) => "FAIL",
                            (false, false) => "off",
                        },
                        c.name,
                        c.measured,
                        c.predicted,
                        c.relative_error,
                        c.tolerance
                    );
                }
            }
            println!(
                "Re_c = {:.6} (level {:?}, {} unknowns), c1_tip = {:.4}{:+.4}i: {}",
                r.re_c, r.level, r.unknowns, r.normal_form.c1_tip[0], r.normal_form.c1_tip[1], r.verdict
            );
        }
        Study::CrossValidation => {
            let r = cross_validation(&args.case, &args.set, re_values, periods, &job.progress)?;
            job.progress.finish();
            let dir = job.dir()?;
            let rows: Vec<CrossCsvRow> = r
                .rows
                .iter()
                .map(|x| CrossCsvRow {
                    re: x.re_number,
                    scheme: x.scheme.name(),
                    dt: x.dt,
                    eigen_sigma: x.eigen_sigma,
                    eigen_omega: x.eigen_omega,
                    transient_sigma: x.transient_sigma,
                    transient_omega: x.transient_omega,
                    fit_quality: x.fit_quality,
                    trustworthy: x.trustworthy,
                    relative_difference: x.relative_difference,
                })
                .collect();
            dir.write_records("cross_validation.csv", &rows)?;
            cross_validation_figure(&r, &dir.file("cross_validation.png"), &name)?;
            dir.write_json(
                "summary.json",
                &job.summary(&command, info, Seconds { total_seconds: t0.elapsed().as_secs_f64() }, vec![], &r),
            )?;
            println!(
                "eigen onset (interpolated between sweep points) {:?}, transient onset (paper's method, midpoint) {:?}, with BDF2 at dt = T/12 {:?}",
                r.eigen_onset, r.transient_onset, r.transient_onset_bdf2
            );
            println!(
                "paper's estimate reconstructed (amplitude ratio over a {:?}-long run interpolated between the end Re values): {:?}",
                r.amplitude_ratio_run_length, r.amplitude_ratio_onset
            );
        }
    }
    Ok(())
}
