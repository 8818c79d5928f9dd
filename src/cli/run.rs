//! `velum run <case>`: a transient of any kind.

use super::turek_hron::{th_name, th_pct};
use super::Job;
use crate::analysis::reference::euler_bernoulli_omega;
use crate::case::TimeScheme;
use crate::error::Result;
use crate::io::vtk::write_pvd;
use crate::models::fsi::FsiParams;
use crate::models::turek_hron::{TurekHronFsi, LENGTH_SCALE};
use crate::studies::fsi::{FsiRun, Trace};
use crate::studies::invacuo::{RunResult, RUN_TRACE_HEADER};
use crate::studies::run_control::RunControl;
use crate::studies::turek_hron::{self as th, hertz};
use crate::studies::{self, Run};
use serde::Serialize;

#[derive(Serialize)]
struct RunTimings {
    total_seconds: f64,
    seconds_per_step: f64,
}

#[derive(Serialize)]
struct FsiRunTimings {
    total_seconds: f64,
    seconds_per_step: f64,
    base_state_seconds: f64,
}

#[derive(Serialize)]
struct InvacuoRunResults<'a> {
    run: &'a RunResult,
    omega_over_linear_theory: Option<f64>,
    linear_theory_omega: f64,
}

#[derive(Serialize)]
struct FsiRunResults<'a> {
    run: &'a FsiRun,
    invacuo_omega_mode2: f64,
    omega_over_invacuo_mode2: Option<f64>,
    params: FsiParams,
    conventions: &'static str,
}

/// The checkpoint file of a run in its output directory.
pub const CHECKPOINT: &str = "checkpoint.json";

/// Checkpoints of `velum run` go to `<out>/checkpoint.json`, atomically.
pub(super) fn checkpoint_sink(out: &std::path::Path) -> impl Fn(&[u8]) -> Result<()> + Sync + '_ {
    move |bytes: &[u8]| {
        std::fs::create_dir_all(out).map_err(|e| crate::VelumError::io(out, e))?;
        crate::io::write_atomic(&out.join(CHECKPOINT), bytes)
    }
}

/// The checkpoint to resume from (`--resume`): exit 2 when there is none.
pub(super) fn resume_bytes(out: &std::path::Path, resume: bool) -> Result<Option<Vec<u8>>> {
    if !resume {
        return Ok(None);
    }
    let p = out.join(CHECKPOINT);
    std::fs::read(&p)
        .map(Some)
        .map_err(|e| crate::VelumError::case("--resume", format!("no checkpoint to resume from at {}: {e}", p.display())))
}

/// Exit code of a finished run: 1 when a step failed, 130 / 143 when a signal stopped it.
pub(super) fn run_exit(stopped: bool, interrupted: Option<&'static str>) -> i32 {
    match interrupted {
        Some("SIGINT") => 130,
        Some(_) => 143,
        None if stopped => 1,
        None => 0,
    }
}

/// Exit code 1 when a step failed (the trace so far and the summary are written).
pub fn run(job: &Job, resume: bool) -> Result<i32> {
    let (case, args) = (&job.case, &job.args);
    let sink = checkpoint_sink(&job.out);
    let control = RunControl {
        every_steps: case.time.checkpoint_every,
        every_seconds: case.time.checkpoint_seconds,
        sink: Some(&sink),
        resume: if studies::run_checkpoints(case) { resume_bytes(&job.out, resume)? } else { None },
    };
    match studies::run(case, &job.progress, job.vtk(), &control)? {
        Run::InVacuo { model, result: res } => {
            let out = job.dir()?;
            out.write_csv("trace.csv", &RUN_TRACE_HEADER, &res.trace.iter().map(|r| r.to_vec()).collect::<Vec<_>>())?;
            let mut warnings = Vec::new();
            let (l, h, lam, fac) = model.beam_theory();
            let omega2 = euler_bernoulli_omega(case.load.mode, h, l, lam * fac);
            if let Some(f) = &res.fit {
                if !f.omega_trustworthy {
                    warnings.push(format!("frequency fit not trustworthy: {}", f.reasons.join("; ")));
                }
            } else {
                warnings.push("no oscillation found in the tip trace (fit impossible)".into());
            }
            if job.vtk() {
                let mut entries = Vec::new();
                for (k, (t, q)) in res.snapshot_states.iter().enumerate() {
                    let name = format!("run_{k:04}.vtu");
                    let Some(mut g) = model.vtk(q)? else {
                        warnings.push("--vtk: this model has no VTK output".to_string());
                        break;
                    };
                    g.add_field_numbers("time", &[*t]);
                    job.write_vtk(g, &out.file(&name))?;
                    entries.push((*t, vec![name]));
                }
                if !entries.is_empty() {
                    write_pvd(&out.file("run.pvd"), &entries)?;
                }
            }
            if args.figures {
                use crate::plots::{line_chart, Axes, Series};
                let pts: Vec<(f64, f64)> = res.trace.iter().map(|r| (r[0], r[2])).collect();
                line_chart(
                    &out.file("tip_trace.png"),
                    &Axes::new("tip trace", "t", "tip y"),
                    &[Series::line("tip y", pts, 1)],
                    (900, 450),
                )?;
            }
            let results = InvacuoRunResults {
                run: &res,
                omega_over_linear_theory: res.fit.as_ref().map(|f| f.omega / omega2),
                linear_theory_omega: omega2,
            };
            let timings = RunTimings { total_seconds: res.total_seconds, seconds_per_step: res.seconds_per_step };
            if let Some(s) = &res.stopped_early {
                warnings.push(format!("run stopped early: {s}"));
            }
            out.write_json("summary.json", &job.summary("run", model.info(), timings, warnings, results))?;
            if let Some(s) = &res.stopped_early {
                println!("stopped early after {} of {} steps: {s}", res.steps_done, res.steps);
                return Ok(1);
            }
            match &res.fit {
                Some(f) => println!(
                    "omega = {:.8} (linear theory mode {}: {:.8}, ratio {:.6}), growth rate {:.3e}, energy drift {:.2e}, {:.2} ms/step",
                    f.omega,
                    case.load.mode,
                    omega2,
                    f.omega / omega2,
                    f.growth_rate,
                    res.energy_drift,
                    1e3 * res.seconds_per_step
                ),
                None => println!("no fit; energy drift {:.2e}", res.energy_drift),
            }
            Ok(0)
        }
        Run::Channel { model: ch, result: res } => {
            let out = job.dir()?;
            out.write_records("trace.csv", &res.trace)?;
            let mut warnings = Vec::new();
            if job.vtk() {
                warnings.push("--vtk: the rigid-plate channel has no VTK output".into());
            }
            let timings = RunTimings { total_seconds: res.total_seconds, seconds_per_step: res.seconds_per_step };
            out.write_json("summary.json", &job.summary("run", ch.info(), timings, warnings, &res))?;
            let l = &res.last;
            println!(
                "t = {:.4}: pressure drop {:.6}, drag {:.6}, lift {:.3e} ({:.2} ms/step)",
                l.t,
                l.pressure_drop,
                l.drag,
                l.lift,
                1e3 * res.seconds_per_step
            );
            Ok(0)
        }
        Run::TurekHron { model, result } => turek_hron(job, model, result),
        Run::Fsi { model: m, result: res } => {
            let out = job.dir()?;
            out.write_csv("trace.csv", &Trace::HEADER, &res.trace.to_rows())?;
            if job.vtk() {
                let mut entries = Vec::new();
                for (k, (t, q)) in res.snapshots.iter().enumerate() {
                    let name = format!("run_{k:04}.vtu");
                    let sname = format!("run_{k:04}_structure.vtu");
                    for (mut g, file) in [(m.fluid_grid(*t, q, None)?, &name), (m.structure_grid(*t, q, None)?, &sname)] {
                        g.add_field_numbers("time", &[*t]);
                        g.add_field_numbers("re", &[m.params.re]);
                        job.write_vtk(g, &out.file(file))?;
                    }
                    entries.push((*t, vec![name, sname]));
                }
                write_pvd(&out.file("run.pvd"), &entries)?;
            }
            let mut warnings = Vec::new();
            if let Some(s) = &res.stopped_early {
                warnings.push(format!("run stopped early: {s}"));
            }
            match &res.fit {
                Some(f) if !f.trustworthy => warnings.push(format!("growth-rate fit not trustworthy: {}", f.reasons.join("; "))),
                None => warnings.push("no oscillation found in the fit window of the tip trace".into()),
                _ => {}
            }
            if case.time.scheme == TimeScheme::Bdf2 {
                warnings
                    .push("BDF2 damps oscillations by about (omega dt)^4/(4 dt): the fitted growth rate is biased low at coarse dt".into());
            }
            let w2 = m.invacuo_omega(2);
            let results = FsiRunResults {
                run: &res,
                invacuo_omega_mode2: w2,
                omega_over_invacuo_mode2: res.fit.as_ref().map(|f| f.omega / w2),
                params: m.params,
                conventions: "tip trace y(t) = c + exp(sigma tau) (a cos omega tau + b sin omega tau), sigma and omega in U/H (angular); energies and work in structural units (beam: E_eff h H, solid: E H^2 per unit depth); fluid power = work rate of the fluid on the plate",
            };
            let timings = FsiRunTimings {
                total_seconds: res.total_seconds,
                seconds_per_step: res.seconds_per_step,
                base_state_seconds: res.base_state_seconds,
            };
            out.write_json("summary.json", &job.summary("run", m.info(), timings, warnings, results))?;
            if let Some(s) = &res.stopped_early {
                println!("stopped early after {} of {} steps: {s}", res.steps_done, res.steps);
                return Ok(run_exit(true, res.interrupted));
            }
            match &res.fit {
                Some(f) => println!(
                    "growth rate {:.6e} +- {:.1e}, omega {:.6} ({:.4} of in-vacuo mode 2 = {:.6}), quality {:.6}, {}; fluid work per cycle {:.3e} (energy change {:.3e}); tip motion {}; {}{} ({} unknowns)",
                    f.growth_rate,
                    f.growth_rate_stderr,
                    f.omega,
                    f.omega / w2,
                    w2,
                    f.quality,
                    if f.trustworthy { "trustworthy".to_string() } else { format!("NOT trustworthy: {}", f.reasons.join("; ")) },
                    res.fluid_work_per_cycle.unwrap_or(f64::NAN),
                    res.structure_energy_change_per_cycle.unwrap_or(f64::NAN),
                    res.periodicity.verdict,
                    res.error_control.as_ref().map(|c| format!("{}; ", c.line(""))).unwrap_or_default(),
                    step_time(res.seconds_per_step, res.steps_done, res.resumed_from_step),
                    res.unknowns
                ),
                None => println!(
                    "no fit of the tip trace ({}, tip motion {}, {})",
                    res.error_control.as_ref().map(|c| c.line("")).unwrap_or_else(|| format!("{} steps", res.steps_done)),
                    res.periodicity.verdict,
                    step_time(res.seconds_per_step, res.steps_done, res.resumed_from_step)
                ),
            }
            Ok(0)
        }
    }
}

/// `velum run` of a Turek-Hron case: trace.csv (t [s], ux, uy [m], drag, lift
/// [N/m]), periodic.csv; exit 1 when the run stopped early (trace and summary kept).
fn turek_hron(job: &Job, m: TurekHronFsi, st: th::RunStudy) -> Result<i32> {
    let out = job.dir()?;
    out.write_records("trace.csv", &st.trace)?;
    out.write_records("periodic.csv", &st.periodic)?;
    if job.args.figures {
        crate::figures::turek_hron::run_figure(
            &out,
            &st,
            &format!("{} level {}, start {}", th_name(&job.case), st.level, st.start.name()),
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
    if job.vtk() {
        let mut entries = Vec::new();
        for (k, (t, q)) in st.snapshots.iter().enumerate() {
            let t_s = t * m.groups.time_scale;
            let mut files = Vec::new();
            for (suffix, mut g) in m.grids(*t, q, None)? {
                g.add_field_numbers("time", &[t_s]);
                g.add_field_numbers("u_mean_m_per_s", &[m.params.u_mean]);
                let name = format!("run_{k:04}{suffix}.vtu");
                job.write_vtk(g, &out.file(&name))?;
                files.push(name);
            }
            entries.push((t_s, files));
        }
        write_pvd(&out.file("run.pvd"), &entries)?;
    }
    let timings =
        FsiRunTimings { total_seconds: st.total_seconds, seconds_per_step: st.seconds_per_step, base_state_seconds: st.base_state_seconds };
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
                        th_pct(p.relative_error_amplitude)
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
        "{} level {}, start {}, {} to t = {:.3} s{}: {}{}{}; {}",
        th_name(&job.case),
        st.level,
        st.start.name(),
        match &st.error_control {
            Some(c) => c.line(" s"),
            None => format!("{} steps of {} s", st.steps_done, st.dt_s),
        },
        st.t_end_s,
        if st.stopped_early.is_some() { " (STOPPED EARLY)" } else { "" },
        if per.is_empty() { "no periodic statistics".to_string() } else { per },
        if st.periodicity.periodic { String::new() } else { format!(" ({})", st.periodicity.verdict) },
        growth,
        step_time(st.seconds_per_step, st.steps_done, st.resumed_from_step)
    );
    Ok(run_exit(st.stopped_early.is_some(), st.interrupted))
}

/// "0.123 s/step", or that a resumed run took no step (its checkpoint was at the end).
fn step_time(seconds_per_step: f64, steps_done: usize, resumed_from: Option<usize>) -> String {
    match resumed_from {
        Some(r) if r >= steps_done => format!("no step taken (resumed at step {r}, the end)"),
        _ => format!("{seconds_per_step:.3} s/step"),
    }
}
