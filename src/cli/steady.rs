//! `velum steady <case>`: the steady state of any kind.

use super::turek_hron::{th_name, th_pct};
use super::Job;
use crate::error::Result;
use crate::models::turek_hron::TurekHronScene;
use crate::studies::turek_hron as th;
use crate::studies::{self, channel, Steady};
use crate::system::System;
use serde::Serialize;

#[derive(Serialize)]
struct Seconds {
    total_seconds: f64,
}

#[derive(Serialize)]
struct ChannelTimings {
    total_seconds: f64,
    seconds_per_jacobian: f64,
    seconds_per_lu: f64,
}

#[derive(Serialize)]
struct ChannelDefinitions {
    pressure_drop: &'static str,
    drag_lift: &'static str,
}

#[derive(Serialize)]
struct ChannelResults<'a> {
    steady: &'a channel::SteadyChannel,
    definitions: ChannelDefinitions,
}

#[derive(Serialize)]
struct ContinuationRow {
    re: f64,
    accepted: bool,
    newton_iterations: usize,
}

pub fn run(job: &Job) -> Result<()> {
    let (case, args) = (&job.case, &job.args);
    match studies::steady(case, &job.progress)? {
        Steady::InVacuo { model, result: res } => {
            let out = job.dir()?;
            let shape = model.centreline(&res.state);
            out.write_csv("shape.csv", &["xi", "x", "y"], &shape.iter().map(|p| p.to_vec()).collect::<Vec<_>>())?;
            out.write_csv(
                "increments.csv",
                &["load_factor", "tip_x", "tip_y", "newton_iterations", "residual"],
                &res.increments
                    .iter()
                    .map(|i| vec![i.load_factor, i.tip[0], i.tip[1], i.newton_iterations as f64, i.final_residual])
                    .collect::<Vec<_>>(),
            )?;
            if args.figures {
                use crate::plots::{line_chart, Axes, Series};
                let pts: Vec<(f64, f64)> = shape.iter().map(|p| (p[1], p[2])).collect();
                line_chart(
                    &out.file("shape.png"),
                    &Axes::new("steady centreline", "x", "y"),
                    &[Series::line("velum", pts, 1)],
                    (800, 500),
                )?;
            }
            let mut warnings = vec![];
            if job.vtk() {
                match model.vtk(&res.state)? {
                    Some(g) => job.write_vtk(g, &out.file("steady.vtu"))?,
                    None => warnings.push("--vtk: this model has no VTK output".to_string()),
                }
            }
            out.write_json("summary.json", &job.summary("steady", model.info(), Seconds { total_seconds: res.seconds }, warnings, &res))?;
            println!(
                "tip = ({:.8}, {:.8}), deflection = ({:.4e}, {:.4e}), {} Newton iterations over {} increments",
                res.tip[0],
                res.tip[1],
                res.tip_deflection[0],
                res.tip_deflection[1],
                res.newton_iterations_total,
                res.increments.len()
            );
            Ok(())
        }
        Steady::Channel { model: ch, result: res } => {
            let out = job.dir()?;
            let mut warnings = Vec::new();
            if job.vtk() {
                warnings.push("--vtk: the rigid-plate channel has no VTK output".into());
            }
            out.write_csv(
                "steady.csv",
                &["level", "unknowns", "re", "pressure_drop", "drag", "lift"],
                &[vec![ch.mesh.level as f64, res.unknowns as f64, res.re, res.pressure_drop, res.drag, res.lift]],
            )?;
            out.write_records("plate_reactions.csv", &channel::plate_reactions(&ch, &res.state))?;
            if args.figures {
                crate::figures::channel::flow_figure(&out.file("flow.png"), &ch, &res.state)?;
            }
            let results = ChannelResults {
                steady: &res,
                definitions: ChannelDefinitions {
                    pressure_drop: "line average of p over both inlets (x = 0) minus line average over the outlet (x = L); pressure scale mu U/H",
                    drag_lift: "force of the fluid on the plate (x in [x_c, x_t], all faces) from the consistent reaction: minus the raw fluid momentum residual summed over the plate nodes, clamp-section nodes weighted h_p/(h_s+h_p) with h_s, h_p the adjacent splitter/plate element lengths; force per unit depth on mu U",
                },
            };
            let timings = ChannelTimings {
                total_seconds: res.total_seconds,
                seconds_per_jacobian: res.seconds_per_jacobian,
                seconds_per_lu: res.seconds_per_lu,
            };
            out.write_json("summary.json", &job.summary("steady", ch.info(), timings, warnings, results))?;
            println!(
                "{:?} level {}: {} unknowns, Re = {}: pressure drop {:.8}, plate drag {:.8}, lift {:.3e} ({} Newton iterations, {:.2} s; Jacobian {:.3} s, LU {:.3} s)",
                ch.mesh.variant,
                ch.mesh.level,
                res.unknowns,
                res.re,
                res.pressure_drop,
                res.drag,
                res.lift,
                res.newton_iterations_total,
                res.total_seconds,
                res.seconds_per_jacobian,
                res.seconds_per_lu
            );
            Ok(())
        }
        Steady::Poiseuille { model: pc, result } => {
            let out = job.dir()?;
            let (its, res, umax) =
                (result.newton.iterations, *result.newton.residual_history.last().unwrap_or(&0.0), result.max_axial_velocity);
            out.write_json("summary.json", &job.summary("steady", pc.info(), Seconds { total_seconds: result.seconds }, vec![], &result))?;
            println!("plane Poiseuille base flow: {its} Newton iterations, residual {res:.2e}, max u {umax:.12}");
            Ok(())
        }
        Steady::TurekHron { scene, result } => turek_hron(job, scene, result),
        Steady::Fsi { model: m, result: res } => {
            let out = job.dir()?;
            let rep = &res.continuation;
            out.write_csv("shape.csv", &["xi", "x", "y"], &m.centreline(&res.state).iter().map(|p| p.to_vec()).collect::<Vec<_>>())?;
            out.write_records(
                "continuation.csv",
                &rep.steps
                    .iter()
                    .map(|s| ContinuationRow { re: s.parameter, accepted: s.accepted, newton_iterations: s.newton_iterations })
                    .collect::<Vec<_>>(),
            )?;
            if job.vtk() {
                job.write_vtk(m.fluid_grid(0.0, &res.state, None)?, &out.file("steady.vtu"))?;
                job.write_vtk(m.structure_grid(0.0, &res.state, None)?, &out.file("steady_structure.vtu"))?;
            }
            let warnings = if rep.halvings > 0 { vec![format!("continuation halved its step {} times", rep.halvings)] } else { vec![] };
            out.write_json("summary.json", &job.summary("steady", m.info(), Seconds { total_seconds: rep.seconds }, warnings, &res))?;
            println!(
                "Re = {}: tip ({:.8}, {:.8}), deflection ({:.3e}, {:.3e}), pressure drop {:.6}, {} continuation steps ({} halvings), {} Newton iterations, {:.2} s ({} unknowns)",
                res.re_number,
                res.tip[0],
                res.tip[1],
                res.tip_deflection[0],
                res.tip_deflection[1],
                res.pressure_drop,
                rep.steps.len(),
                rep.halvings,
                rep.newton_iterations,
                rep.seconds,
                m.n_dofs()
            );
            Ok(())
        }
    }
}

/// `velum steady` of a Turek-Hron case: quantities.csv (value, published,
/// value/published - 1); figures: the mesh, the flow (CFD model).
fn turek_hron(job: &Job, scene: TurekHronScene, st: th::SteadyStudy) -> Result<()> {
    let out = job.dir()?;
    out.write_records("quantities.csv", &st.quantities)?;
    let mut warnings = Vec::new();
    if job.vtk() {
        for (suffix, g) in scene.grids(&st.state)? {
            job.write_vtk(g, &out.file(&format!("steady{suffix}.vtu")))?;
        }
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
    if let Some(b) = &st.branch {
        for w in b.warnings() {
            eprintln!("warning: {w}");
            warnings.push(w);
        }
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
                r.published.map(|p| format!(" (published {p:.4e}, {})", th_pct(r.relative_error))).unwrap_or_default()
            )
        })
        .collect();
    let branch = st
        .branch
        .as_ref()
        .map(|b| {
            format!(
                "; branch: uy(A) = {:+.3e} m = {:+.3} h, lift/drag = {:+.3}, {}{}",
                b.uy_a,
                b.deflection_over_thickness,
                b.lift_over_drag,
                if b.symmetric { "near-symmetric" } else { "asymmetric" },
                match (b.refinements.last(), b.jumps.is_empty()) {
                    (Some(r), true) => format!(
                        ", the default path jumped, refined to {} m/s steps: {} state",
                        r.max_step,
                        if b.refined_state_differs { "ANOTHER" } else { "the same" }
                    ),
                    (_, false) => format!(", continuation JUMPED {} times", b.jumps.len()),
                    (None, true) => String::new(),
                }
            )
        })
        .unwrap_or_default();
    println!(
        "{} level {} ({} unknowns): {}{}; {:.2} s",
        th_name(&job.case),
        st.steady.level,
        st.steady.unknowns,
        q.join(", "),
        branch,
        st.steady.solve.seconds
    );
    Ok(())
}
