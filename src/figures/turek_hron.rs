//! Figures of the Turek-Hron scene (PNG and SVG, with their numbers as CSV):
//! * turek_hron_mesh: the level-2 mesh, whole channel and a zoom on the
//!   cylinder and the flag (fluid elements grey with their curved edges, flag blue);
//! * turek_hron_flow: steady CFD2 (rigid obstacle, U = 1 m/s, Re = 100) at
//!   level 2: speed |u| [m/s] with a colour bar, whole channel and zoom;
//! * turek_hron_flutter_mode: FSI2 and FSI3 at level 2: the dominant unstable
//!   eigenvector about the steady state, the flag's real and imaginary parts
//!   (scaled so that |duy(A)| is 0.5 D) and the fluid velocity perturbation
//!   |Re u'| (normalised by its maximum, colour bar) on the steady mesh.
//! Also the charts the CLI verbs draw with `--figures`: the mesh of a steady
//! solve (and its flow, CFD model), the dominant mode of an eigen solve, the
//! tip trace of a run and sigma, f against Re of a track. Lengths are drawn in metres.

use super::FigureOptions;
use crate::case::Case;
use crate::error::{Result, VelumError};
use crate::figures::channel::colormap;
use crate::io::{OutDir, Progress};
use crate::mesh::turek_hron::TurekHronMesh;
use crate::models::turek_hron::{TurekHronCfd, TurekHronFsi, LENGTH_SCALE};
use crate::plots::{panels, render, Axes, Series, Style};
use crate::solvers::newton::NewtonSettings;
use crate::studies::settings::OfCase;
use crate::studies::turek_hron::{dominant_pair, flag_modes_and_scan, hertz, phase_aligned, RunStudy, ThPair, TrackStudy};
use crate::studies::turek_hron::{solve_cfd, solve_fsi};
use faer::c64;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Names of the figures this module draws.
pub const FIGURES: &[&str] = &["turek_hron_mesh", "turek_hron_flow", "turek_hron_flutter_mode"];

/// Mesh level of the figures (`velum plot --level` overrides).
pub const FIGURE_LEVEL: u32 = 2;

type Area<DB> = DrawingArea<DB, Shift>;

/// The scene's panels in metres.
const PANEL: super::PanelStyle =
    super::PanelStyle { caption: 20, x_area: 38, y_area: 55, x_desc: "x [m]", y_desc: "y [m]", axis_desc: None };

/// Draw figure `name` into `out`.
pub fn draw(name: &str, out: &Path, opts: &FigureOptions) -> Result<()> {
    let dir = OutDir::create(out)?;
    let level = opts.level.unwrap_or(FIGURE_LEVEL);
    match name {
        "turek_hron_mesh" => mesh_figure(&dir, level),
        "turek_hron_flow" => flow_figure_of_case(&dir, level, &opts.sets, opts.progress),
        "turek_hron_flutter_mode" => flutter_mode_figure(&dir, level, &opts.sets, opts.progress),
        _ => Ok(()),
    }
}

/// Points along the boundary of a nine-node element (curved edges), in metres.
fn outline(el: &[usize; 9], pos: &[[f64; 2]]) -> Vec<(f64, f64)> {
    super::element_outline(el, pos, LENGTH_SCALE)
}

fn mesh_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    fluid: &[Vec<(f64, f64)>],
    flag: &[Vec<(f64, f64)>],
    xr: (f64, f64),
    yr: (f64, f64),
) -> std::result::Result<(), String> {
    let mut ch = super::axes_panel(area, title, xr, yr, &PANEL)?;
    ch.draw_series(fluid.iter().map(|p| PathElement::new(p.clone(), RGBColor(110, 110, 110).stroke_width(1))))
        .map_err(|e| e.to_string())?;
    ch.draw_series(flag.iter().map(|p| Polygon::new(p.clone(), RGBColor(120, 170, 230).filled()))).map_err(|e| e.to_string())?;
    ch.draw_series(flag.iter().map(|p| PathElement::new(p.clone(), RGBColor(20, 60, 160).stroke_width(1)))).map_err(|e| e.to_string())?;
    Ok(())
}

#[derive(Serialize)]
struct MeshRow {
    block: &'static str,
    moving: bool,
    elements: usize,
}

/// turek_hron_mesh: the mesh of `level`.
pub fn mesh_figure(dir: &OutDir, level: u32) -> Result<()> {
    let m = TurekHronMesh::benchmark(level)?;
    let pos = &m.fluid.nodes;
    let fluid: Vec<Vec<(f64, f64)>> = m.fluid.elems.iter().map(|e| outline(e, pos)).collect();
    let fpos: Vec<[f64; 2]> = (0..m.flag.n_nodes()).map(|i| m.flag.coords(i)).collect();
    let flag: Vec<Vec<(f64, f64)>> = m.flag.elements.iter().map(|e| outline(e, &fpos)).collect();
    let title = format!("Turek-Hron mesh, level {level}: {} fluid Q9 elements, flag {} x {}", m.fluid.n_elems(), m.flag.nx, m.flag.ny);
    render(&dir.file("turek_hron_mesh.png"), (1600, 1150), |root| {
        let (a, b) = root.split_vertically(330);
        mesh_panel(&a, &title, &fluid, &flag, (0.0, 2.5), (0.0, 0.41))?;
        mesh_panel(&b, "zoom: cylinder (D = 0.1 m) and flag (0.35 x 0.02 m)", &fluid, &flag, (0.1, 0.7), (0.08, 0.33))
    })?;
    let rows: Vec<MeshRow> = m.blocks.iter().map(|b| MeshRow { block: b.name, moving: b.moving, elements: b.ns * b.nt }).collect();
    dir.write_records("turek_hron_mesh.csv", &rows)?;
    Ok(())
}

/// A scalar field on the sub-triangles with a colour bar.
#[allow(clippy::too_many_arguments)]
fn field_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    bar_label: &str,
    pos: &[[f64; 2]],
    tris: &[[usize; 3]],
    f: &[f64],
    range: (f64, f64),
    solid: &[Vec<(f64, f64)>],
    xr: (f64, f64),
    yr: (f64, f64),
) -> std::result::Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let (main, bar) = area.split_horizontally(w.saturating_sub(130));
    let mut ch = super::axes_panel(&main, title, xr, yr, &PANEL)?;
    let span = (range.1 - range.0).max(1e-300);
    let inside = |p: &[f64; 2]| {
        let (x, y) = (LENGTH_SCALE * p[0], LENGTH_SCALE * p[1]);
        x >= xr.0 - 0.05 && x <= xr.1 + 0.05 && y >= yr.0 - 0.05 && y <= yr.1 + 0.05
    };
    ch.draw_series(tris.iter().filter(|t| t.iter().any(|&n| inside(&pos[n]))).map(|t| {
        let v = (f[t[0]] + f[t[1]] + f[t[2]]) / 3.0;
        let pts: Vec<(f64, f64)> = t.iter().map(|&n| (LENGTH_SCALE * pos[n][0], LENGTH_SCALE * pos[n][1])).collect();
        Polygon::new(pts, colormap((v - range.0) / span).filled())
    }))
    .map_err(|e| e.to_string())?;
    for poly in solid {
        ch.draw_series(std::iter::once(Polygon::new(poly.clone(), RGBColor(150, 150, 150).filled()))).map_err(|e| e.to_string())?;
    }
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(45)
        .margin_right(10)
        .y_label_area_size(75)
        .caption(bar_label, ("sans-serif", 14))
        .build_cartesian_2d(0.0..1.0, range.0..range.1)
        .map_err(|e| e.to_string())?;
    cb.configure_mesh().disable_mesh().disable_x_axis().y_labels(6).label_style(("sans-serif", 13)).draw().map_err(|e| e.to_string())?;
    let nb = 100;
    cb.draw_series((0..nb).map(|i| {
        let a = range.0 + span * i as f64 / nb as f64;
        let b = range.0 + span * (i + 1) as f64 / nb as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colormap((i as f64 + 0.5) / nb as f64).filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// The cylinder disc as a polygon [m].
fn cylinder(m: &TurekHronMesh) -> Vec<(f64, f64)> {
    let g = m.geom;
    (0..=96)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 96.0;
            (LENGTH_SCALE * (g.centre[0] + g.radius * a.cos()), LENGTH_SCALE * (g.centre[1] + g.radius * a.sin()))
        })
        .collect()
}

#[derive(Serialize)]
struct FlowRow {
    case: &'static str,
    level: u32,
    unknowns: usize,
    u_mean: f64,
    re: f64,
    drag: f64,
    lift: f64,
    published_drag: f64,
    published_lift: f64,
    max_speed: f64,
}

fn flow_figure_of_case(dir: &OutDir, level: u32, sets: &[String], progress: &dyn Progress) -> Result<()> {
    let mut s = vec![format!("mesh.level={level}")];
    s.extend(sets.iter().cloned());
    let case = Case::preset_with("turek_hron_cfd2", &s)?;
    let setup = crate::models::turek_hron::TurekHronSetup::from_case(&case)?;
    progress.message("CFD2 steady state");
    let mut m = TurekHronCfd::new(setup.params, TurekHronMesh::build(&setup.geometry, setup.level, &setup.mesh_opts)?)?;
    let (q, _) = solve_cfd(&mut m, &NewtonSettings::of(&case))?;
    let f = m.steady_forces(&q);
    let smax = flow_figure(&dir.file("turek_hron_flow"), &m, &q)?;
    dir.write_records(
        "turek_hron_flow.csv",
        &[FlowRow {
            case: "turek_hron_cfd2",
            level: setup.level,
            unknowns: crate::system::System::n_dofs(&m),
            u_mean: m.params.u_mean,
            re: m.groups.re,
            drag: f[0],
            lift: f[1],
            published_drag: 136.7,
            published_lift: 10.53,
            max_speed: smax,
        }],
    )?;
    Ok(())
}

/// Speed |u| [m/s] of a steady CFD state, whole channel and zoom, into
/// `<stem>.png` and `<stem>.svg`; returns the largest speed.
pub fn flow_figure(stem: &Path, m: &TurekHronCfd, q: &[f64]) -> Result<f64> {
    let (raw, _) = m.raw_state(0.0, q, &vec![0.0; q.len()]);
    let lay = &m.model.layout;
    let mesh = &m.mesh;
    let u = m.params.u_mean;
    let speed: Vec<f64> = (0..mesh.fluid.n_nodes()).map(|n| u * (raw[lay.vel(n, 0)].powi(2) + raw[lay.vel(n, 1)].powi(2)).sqrt()).collect();
    let smax = speed.iter().cloned().fold(0.0, f64::max);
    let tris = mesh.fluid.sub_triangles();
    let fpos: Vec<[f64; 2]> = (0..mesh.flag.n_nodes()).map(|i| mesh.flag.coords(i)).collect();
    let mut solid: Vec<Vec<(f64, f64)>> = mesh.flag.elements.iter().map(|e| outline(e, &fpos)).collect();
    solid.push(cylinder(mesh));
    let dir = OutDir::create(stem.parent().unwrap_or(Path::new(".")))?;
    let name = stem.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "flow".into());
    let title = format!("steady flow, U = {u} m/s (Re = {:.0}), rigid cylinder and flag, level {}: speed |u|", m.groups.re, mesh.level);
    let pos = &mesh.fluid.nodes;
    render(&dir.file(&format!("{name}.png")), (1700, 1000), |root| {
        let (a, b) = root.split_vertically(360);
        field_panel(&a, &title, "|u| [m/s]", pos, &tris, &speed, (0.0, smax), &solid, (0.0, 2.5), (0.0, 0.41))?;
        field_panel(
            &b,
            "zoom: cylinder, flag and near wake",
            "|u| [m/s]",
            pos,
            &tris,
            &speed,
            (0.0, smax),
            &solid,
            (0.05, 1.0),
            (0.0, 0.41),
        )
    })?;
    Ok(smax)
}

#[derive(Serialize)]
struct ModeShapeRow {
    case: &'static str,
    x_m: f64,
    dx_re: f64,
    dy_re: f64,
    dx_im: f64,
    dy_im: f64,
}

#[derive(Serialize)]
struct ModeRow {
    case: &'static str,
    level: u32,
    unknowns: usize,
    sigma: f64,
    omega: f64,
    growth_rate_per_s: f64,
    frequency_hz: f64,
    structure_share: f64,
    bending_mode: Option<usize>,
    bending_overlap: Option<f64>,
    label: String,
}

/// The dominant eigenpair of an FSI case at its steady state (no homotopy, no rigid obstacle).
fn dominant_of(case: &Case) -> Result<(TurekHronFsi, Vec<f64>, ThPair)> {
    let mut m = TurekHronFsi::from_case(case)?;
    let (q, _) = solve_fsi(&mut m, &NewtonSettings::of(case))?;
    let (_, _, sc) = flag_modes_and_scan(case, &m, &q)?;
    let d = dominant_pair(&sc).ok_or_else(|| VelumError::solver("flutter mode figure", "no converged oscillating eigenpair"))?;
    Ok((m, q, d))
}

fn flutter_mode_figure(dir: &OutDir, level: u32, sets: &[String], progress: &dyn Progress) -> Result<()> {
    let mut modes = Vec::new();
    let mut rows = Vec::new();
    let mut shape_rows = Vec::new();
    for (name, tag) in [("turek_hron_fsi2", "FSI2"), ("turek_hron_fsi3", "FSI3")] {
        progress.message(&format!("{tag}: steady state and eigenvalues"));
        let mut s = vec![format!("mesh.level={level}")];
        s.extend(sets.iter().cloned());
        let case = Case::preset_with(name, &s)?;
        let (m, q, d) = dominant_of(&case)?;
        rows.push(ModeRow {
            case: name,
            level,
            unknowns: crate::system::System::n_dofs(&m),
            sigma: d.re,
            omega: d.im,
            growth_rate_per_s: d.growth_rate_per_s,
            frequency_hz: d.frequency_hz,
            structure_share: d.structure_share,
            bending_mode: d.bending_mode,
            bending_overlap: d.bending_overlap,
            label: d.label.clone(),
        });
        let x = phase_aligned(&m, &d.vector);
        let a = m.point_a_perturbation(&x)[1].norm().max(1e-300);
        for (xr, p) in m.centreline_perturbation(&x) {
            shape_rows.push(ModeShapeRow {
                case: name,
                x_m: LENGTH_SCALE * xr,
                dx_re: p[0].re / a,
                dy_re: p[1].re / a,
                dx_im: p[0].im / a,
                dy_im: p[1].im / a,
            });
        }
        modes.push((tag, m, q, d, x));
    }
    render(&dir.file("turek_hron_flutter_mode.png"), (1700, 1250), |root| {
        let areas = root.split_evenly((2, 1));
        for (area, (tag, m, q, d, x)) in areas.iter().zip(&modes) {
            mode_panel(area, tag, m, q, d, x)?;
        }
        Ok(())
    })?;
    dir.write_records("turek_hron_flutter_mode.csv", &rows)?;
    dir.write_records("turek_hron_flutter_mode_shape.csv", &shape_rows)?;
    Ok(())
}

/// `velum eigen --figures`: the dominant eigenpair `d` of `m` about the steady
/// state `q` as one panel of the flutter-mode figure, into `<stem>.png/.svg`.
pub fn eigen_mode_figure(dir: &OutDir, stem: &str, tag: &str, m: &TurekHronFsi, q: &[f64], d: &ThPair) -> Result<()> {
    let x = phase_aligned(m, &d.vector);
    render(&dir.file(&format!("{stem}.png")), (1700, 625), |root| mode_panel(root, tag, m, q, d, &x))
}

/// One case of the flutter-mode figure: |Re u'| normalised, the steady flag
/// (grey) and the flag deflected by Re x and Im x (|duy(A)| = 0.5 D).
fn mode_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    tag: &str,
    m: &TurekHronFsi,
    q: &[f64],
    d: &ThPair,
    x: &[c64],
) -> std::result::Result<(), String> {
    let pos = m.fluid_positions(q);
    let re: Vec<f64> = x.iter().map(|z| z.re).collect();
    let dr = m.raw_perturbation(&re);
    let nn = m.mesh.fluid.n_nodes();
    let sp: Vec<f64> = (0..nn).map(|n| dr[m.lay.vel(n, 0)].hypot(dr[m.lay.vel(n, 1)])).collect();
    let smax = sp.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let f: Vec<f64> = sp.iter().map(|v| v / smax).collect();
    let tris = m.mesh.fluid.sub_triangles();
    let raw = m.raw(0.0, q);
    let a = m.point_a_perturbation(x)[1].norm().max(1e-300);
    let amp = 0.5 / a;
    let flag_at = |part: Option<bool>| -> Vec<Vec<(f64, f64)>> {
        let pm = &m.mesh.flag;
        let im: Vec<f64> = x.iter().map(|z| z.im).collect();
        let di = m.raw_perturbation(&im);
        let p: Vec<[f64; 2]> = (0..pm.n_nodes())
            .map(|i| {
                let (ix, iy) = (crate::mesh::plate::PlateMesh::raw_dof(m.base, i, 0), crate::mesh::plate::PlateMesh::raw_dof(m.base, i, 1));
                let (ddx, ddy) = match part {
                    None => (0.0, 0.0),
                    Some(false) => (dr[ix], dr[iy]),
                    Some(true) => (di[ix], di[iy]),
                };
                [raw[ix] + amp * ddx, raw[iy] + amp * ddy]
            })
            .collect();
        pm.elements.iter().map(|e| outline(e, &p)).collect()
    };
    let base_flag = flag_at(None);
    let mut solid = base_flag.clone();
    solid.push(cylinder(&m.mesh));
    let title = format!(
        "{tag}: lambda = {:.4} {:+.4}i U/D (growth {:+.3} 1/s, {:.3} Hz), {}",
        d.re, d.im, d.growth_rate_per_s, d.frequency_hz, d.label
    );
    let (xr, yr) = ((0.1, 1.3), (0.0, 0.41));
    field_panel(area, &title, "|Re u'| / max", &pos, &tris, &f, (0.0, 1.0), &solid, xr, yr)?;
    // the deflected flag on top (same chart coordinates)
    let (w, _) = area.dim_in_pixel();
    let (main, _) = area.split_horizontally(w.saturating_sub(130));
    let mut ch = ChartBuilder::on(&main)
        .caption(" ", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(55)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    for (part, col, label) in [(false, RGBColor(214, 39, 40), "Re x"), (true, RGBColor(255, 255, 255), "Im x")] {
        let polys = flag_at(Some(part));
        ch.draw_series(polys.iter().map(|p| PathElement::new(p.clone(), col.stroke_width(2))))
            .map_err(|e| e.to_string())?
            .label(format!("flag + {label} (|duy(A)| = 0.5 D)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3)));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(RGBColor(60, 60, 60).mix(0.6))
        .label_font(("sans-serif", 14).into_font().color(&WHITE))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// `velum run --figures`: ux(A), uy(A), drag and lift against t.
pub fn run_figure(dir: &OutDir, r: &RunStudy, title: &str) -> Result<()> {
    let t: Vec<f64> = r.trace.iter().map(|x| x.t).collect();
    let ser = |f: fn(&crate::studies::turek_hron::TraceRow) -> f64, c: usize, n: &str| {
        vec![Series {
            name: n.into(),
            points: t.iter().zip(r.trace.iter().map(f)).map(|(a, b)| (*a, b)).collect(),
            style: Style::Line,
            color: c,
        }]
    };
    let charts = [
        (Axes::new(&format!("{title}: uy(A)"), "t [s]", "uy(A) [m]"), ser(|x| x.uy, 1, "uy(A)")),
        (Axes::new("ux(A)", "t [s]", "ux(A) [m]"), ser(|x| x.ux, 2, "ux(A)")),
        (Axes::new("drag on cylinder + flag", "t [s]", "drag [N/m]"), ser(|x| x.drag, 3, "drag")),
        (Axes::new("lift on cylinder + flag", "t [s]", "lift [N/m]"), ser(|x| x.lift, 4, "lift")),
    ];
    panels(&dir.file("tip_trace.png"), (4, 1), (1200, 1300), &charts)
}

/// `velum track --figures`: sigma [1/s] and f [Hz] of the tracked branches against Re.
pub fn track_figure(dir: &OutDir, r: &TrackStudy, title: &str) -> Result<()> {
    let nu = r.materials.nu_f;
    let re = |u: f64| u * LENGTH_SCALE / nu;
    let (mut s1, mut s2) = (Vec::new(), Vec::new());
    for (i, b) in r.track.branches.iter().enumerate() {
        let mut pts: Vec<_> = b.points.iter().collect();
        pts.sort_by(|a, c| a.p.total_cmp(&c.p));
        let ts = |u: f64| LENGTH_SCALE / u;
        s1.push(Series {
            name: b.label.clone(),
            points: pts.iter().map(|p| (re(p.p), p.re / ts(p.p))).collect(),
            style: Style::LinePoints,
            color: i + 1,
        });
        s2.push(Series {
            name: b.label.clone(),
            points: pts.iter().map(|p| (re(p.p), hertz(p.im, ts(p.p)))).collect(),
            style: Style::LinePoints,
            color: i + 1,
        });
    }
    let (r0, r1) = r.re_values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    s1.push(Series::dashed("", vec![(r0, 0.0), (r1, 0.0)], 0));
    if let Some(o) = &r.onset {
        s1.push(Series { name: format!("onset Re_c = {:.3}", o.re_c), points: vec![(o.re_c, 0.0)], style: Style::Points, color: 2 });
        s2.push(Series {
            name: format!("f_c = {:.3} Hz", o.frequency_hz),
            points: vec![(o.re_c, o.frequency_hz)],
            style: Style::Points,
            color: 2,
        });
    }
    let charts = [
        (Axes::new(&format!("growth rate against Re, {title}"), "Re = U D / nu_f", "sigma U/D [1/s]"), s1),
        (Axes::new("frequency against Re", "Re = U D / nu_f", "f [Hz]"), s2),
    ];
    panels(&dir.file("sigma_frequency.png"), (2, 1), (1000, 1000), &charts)
}
