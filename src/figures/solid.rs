//! Figures of the 2-d plate in vacuo (issue 3), drawn from fresh computations:
//!
//! * `fig5a` -> fig5a_stress.png: axial Cauchy stress t.sigma.t (t = F e1/|F e1|,
//!   the deformed material x-fibre; on E) in the plate deformed by the mode-2 load
//!   of eq. 16 (eta0 = 0.2), compressive blue to tensile red, on the deformed
//!   mesh (true aspect ratio). The colour range is the largest |stress| for
//!   x0 > 0.05 l; the clamped-corner peak beyond it is clipped (stated in the title).
//! * `fig5b` -> fig5b_mesh.png: the graded mesh near the clamp (deformed, same
//!   colours), element edges and nodes.
//! * `fig2_solid2d` -> fig2_solid2d_static_shapes.png: mode-2 static centrelines
//!   y/eta0 against x for eta0 = 0.04, 0.1, 0.2, 0.4 with linear theory phi_2,
//!   1-d beam (left) and 2-d plate (right, beam dashed for comparison).
//! * `fig4_solid2d` -> fig4_solid2d_frequency.png: omega/omega_n of free
//!   oscillations (`run`, implicit midpoint, 100 steps per linear period, whose
//!   phase error lowers omega by (omega dt)^2/12 = 3.3e-4) against eta0 for
//!   modes 2 and 4, beam and plate, each against its own Euler-Bernoulli value
//!   omega_n; the eigenvalues are the eta0 = 0 points. The frequency is fitted
//!   to the modal coordinate p(t) = X_n^T C (q(t) - q(0)) rather than the tip
//!   trace: the eq.-16 load is the Euler-Bernoulli mode, and its static 2-d
//!   response carries the plate's lower modes (amplified by (b_n/b_1)^4), which
//!   spoil a single-sinusoid fit of the tip (the tip-trace fit is in the CSV).
//!   Fits the fit module does not trust for omega (R^2 < 0.99, < 3 cycles) are
//!   drawn grey.
//!
//! Every figure also writes its numbers as CSV beside the PNG. The cases are
//! the shipped ones (compiled in) with overrides; fig4 uses a cheaper 2-d mesh
//! (32 x 2, grading 8) so that the eight transient runs take about a minute.

use crate::analysis::reference::euler_bernoulli_omega;
use crate::case::Case;
use crate::elements::shape::q9_shape;
use crate::error::{Result, VelumError};
use crate::io::{OutDir, Silent};
use crate::models::beam1d::Beam1d;
use crate::models::solid2d::Solid2d;
use crate::models::InVacuoModel;
use crate::physics::loads::cantilever_mode;
use crate::plots::{colorbar, es, init_fonts, lin_label, panels, render, Axes, Cmap, Colorbar, Glyph, LegendEntry, Series, Style};
use crate::studies::invacuo::{eigen, run, steady};
use plotters::prelude::*;
use std::path::Path;

/// Names of the figures this module draws.
pub const FIGURES: &[&str] = &["fig5a", "fig5b", "fig2_solid2d", "fig4_solid2d"];

const SOLID_CASE: &str = include_str!("../../cases/invacuo_solid2d.toml");
const BEAM_CASE: &str = include_str!("../../cases/invacuo_beam1d.toml");

/// Draw figure `name` into `out`.
pub fn draw(name: &str, out: &Path, opts: &super::FigureOptions) -> Result<()> {
    let quiet = opts.quiet;
    let dir = OutDir::create(out)?;
    match name {
        "fig5a" => fig5(&dir, quiet, false),
        "fig5b" => fig5(&dir, quiet, true),
        "fig2_solid2d" => fig2(&dir, quiet),
        "fig4_solid2d" => fig4(&dir, quiet),
        _ => Err(VelumError::case("figure", format!("unknown figure `{name}` (figures_solid knows {})", FIGURES.join(", ")))),
    }
}

fn case_of(text: &str, origin: &str, sets: &[String]) -> Result<Case> {
    Case::from_toml_str(text, origin, sets)
}
fn solid_case(sets: &[String]) -> Result<Case> {
    case_of(SOLID_CASE, "cases/invacuo_solid2d.toml", sets)
}
fn beam_case(sets: &[String]) -> Result<Case> {
    case_of(BEAM_CASE, "cases/invacuo_beam1d.toml", sets)
}

fn note(quiet: bool, s: &str) {
    if !quiet {
        eprintln!("{s}");
    }
}

/// Diverging colour map on t in [-1, 1]: blue (compressive) - white - red (tensile).
pub fn diverging(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(-1.0, 1.0) } else { 0.0 };
    Cmap::Diverging.color(0.5 * (t + 1.0))
}

/// A coloured sub-cell of an element in the deformed configuration.
struct Patch {
    pts: Vec<(f64, f64)>,
    value: f64,
    x0: f64,
}

/// Deformed position at parametric (xi, eta) of element e.
fn position(loc: &[f64; 36], xi: f64, eta: f64) -> (f64, f64) {
    let (n, _) = q9_shape(xi, eta);
    let mut x = (0.0, 0.0);
    for a in 0..9 {
        x.0 += n[a] * loc[4 * a];
        x.1 += n[a] * loc[4 * a + 1];
    }
    x
}

fn stress_patches(m: &Solid2d, raw: &[f64], sub: usize) -> Vec<Patch> {
    let mut out = Vec::new();
    for e in 0..m.mesh.n_elements() {
        let loc = m.local(raw, e);
        for j in 0..sub {
            for i in 0..sub {
                let p = |a: usize, b: usize| (-1.0 + 2.0 * a as f64 / sub as f64, -1.0 + 2.0 * b as f64 / sub as f64);
                let corners = [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)];
                let pts = corners.iter().map(|&(a, b)| position(&loc, a, b)).collect();
                let (xc, yc) = (-1.0 + (2.0 * i as f64 + 1.0) / sub as f64, -1.0 + (2.0 * j as f64 + 1.0) / sub as f64);
                let s = m.solid.sample(e, &loc, xc, yc);
                out.push(Patch { pts, value: s.sigma_axial, x0: s.x0[0] });
            }
        }
    }
    out
}

/// Element edges as polylines (deformed), 8 segments each.
fn element_edges(m: &Solid2d, raw: &[f64], e: usize) -> Vec<Vec<(f64, f64)>> {
    let loc = m.local(raw, e);
    let k = 8;
    let t = |i: usize| -1.0 + 2.0 * i as f64 / k as f64;
    vec![
        (0..=k).map(|i| position(&loc, t(i), -1.0)).collect(),
        (0..=k).map(|i| position(&loc, 1.0, t(i))).collect(),
        (0..=k).map(|i| position(&loc, t(i), 1.0)).collect(),
        (0..=k).map(|i| position(&loc, -1.0, t(i))).collect(),
    ]
}

/// The mode-2 deformed plate of fig 5 (shipped mesh, eta0 = 0.2).
fn fig5_state(quiet: bool) -> Result<(Solid2d, Vec<f64>, f64)> {
    let eta0 = 0.2;
    let case = solid_case(&[format!("load.amplitude={eta0}"), "load.increments=10".into()])?;
    let mut m = Solid2d::from_case(&case)?;
    note(quiet, &format!("fig5: steady mode-2 load, eta0 = {eta0}, {}", m.info().mesh));
    let st = steady(&mut m, &case, &Silent)?;
    let raw = m.raw(&st.state);
    Ok((m, raw, eta0))
}

fn fig5(dir: &OutDir, quiet: bool, mesh_view: bool) -> Result<()> {
    init_fonts();
    let (m, raw, eta0) = fig5_state(quiet)?;
    let patches = stress_patches(&m, &raw, if mesh_view { 6 } else { 4 });
    let smax = patches.iter().filter(|p| p.x0 > 0.05 * m.params.length).fold(0.0f64, |a, p| a.max(p.value.abs())).max(1e-300);
    let speak = patches.iter().fold(0.0f64, |a, p| a.max(p.value.abs()));
    // view box
    let (vx0, vx1) = if mesh_view { (-0.012, 0.10) } else { (-0.03, 1.03) };
    let inside: Vec<&Patch> = patches.iter().filter(|p| p.pts.iter().any(|q| q.0 >= vx0 && q.0 <= vx1)).collect();
    let ymin = inside.iter().flat_map(|p| p.pts.iter().map(|q| q.1)).fold(f64::INFINITY, f64::min);
    let ymax = inside.iter().flat_map(|p| p.pts.iter().map(|q| q.1)).fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.08 * (ymax - ymin) + 0.01 * (vx1 - vx0);
    let (vy0, vy1) = (ymin - pad, ymax + pad);
    // equal aspect: plot width wp pixels -> height
    let wp = if mesh_view { 1300.0 } else { 1500.0 };
    let hp = (wp * (vy1 - vy0) / (vx1 - vx0)).clamp(150.0, 1100.0);
    let (ml, mr, mt, mb, bar) = (80u32, 30u32, 60u32, 60u32, 130u32);
    let size = (ml + wp as u32 + mr + bar, mt + hp as u32 + mb);
    let name = if mesh_view { "fig5b_mesh.png" } else { "fig5a_stress.png" };
    let path = dir.file(name);
    render(&path, size, |root| {
        let (main, cbar) = root.split_horizontally(size.0 - bar);
        let title = if mesh_view {
            format!(
                "Fig 5b: graded mesh at the clamp ({} x {} Q9, x-grading {}, y-grading {}), axial stress",
                m.mesh.nx, m.mesh.ny, m.grading[0], m.grading[1]
            )
        } else {
            format!(
                "Fig 5a: axial stress (Cauchy, on E) in the mode-2 deformed plate, eta0 = {eta0}, h/l = 1/{:.0}",
                1.0 / m.params.thickness
            )
        };
        let mut ch = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 20))
            .margin_left(10)
            .margin_right(mr)
            .margin_top(10)
            .x_label_area_size(mb - 10)
            .y_label_area_size(ml - 10)
            .build_cartesian_2d(vx0..vx1, vy0..vy1)
            .map_err(es)?;
        ch.configure_mesh()
            .disable_mesh()
            .x_desc("x / l")
            .y_desc("y / l")
            .x_label_formatter(&|v| lin_label(*v, (vx0, vx1)))
            .y_label_formatter(&|v| lin_label(*v, (vy0, vy1)))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(es)?;
        // the clamp
        ch.draw_series(std::iter::once(Rectangle::new(
            [(vx0, m.mesh.y_stations[0] - 0.6 * m.params.thickness), (0.0, m.mesh.y_stations[m.mesh.ny] + 0.6 * m.params.thickness)],
            RGBColor(150, 150, 150).filled(),
        )))
        .map_err(es)?;
        ch.draw_series(inside.iter().map(|p| Polygon::new(p.pts.clone(), diverging(p.value / smax).filled()))).map_err(es)?;
        if mesh_view {
            for e in 0..m.mesh.n_elements() {
                for edge in element_edges(&m, &raw, e) {
                    if edge.iter().all(|q| q.0 > vx1 + 0.01) {
                        continue;
                    }
                    ch.draw_series(std::iter::once(PathElement::new(edge, BLACK.stroke_width(1)))).map_err(es)?;
                }
            }
            let nodes: Vec<(f64, f64)> = (0..m.mesh.n_nodes()).map(|i| (raw[4 * i], raw[4 * i + 1])).filter(|q| q.0 <= vx1).collect();
            ch.draw_series(nodes.into_iter().map(|q| Circle::new(q, 2, BLACK.filled()))).map_err(es)?;
        } else {
            // outline of the plate
            let top: Vec<(f64, f64)> = m.mesh.top_face().iter().map(|&i| (raw[4 * i], raw[4 * i + 1])).collect();
            let bot: Vec<(f64, f64)> = m.mesh.bottom_face().iter().map(|&i| (raw[4 * i], raw[4 * i + 1])).collect();
            let tip: Vec<(f64, f64)> = m.mesh.tip_face().iter().map(|&i| (raw[4 * i], raw[4 * i + 1])).collect();
            for l in [top, bot, tip] {
                ch.draw_series(std::iter::once(PathElement::new(l, BLACK.stroke_width(1)))).map_err(es)?;
            }
        }
        // colour bar
        let (_, bh) = cbar.dim_in_pixel();
        let (_, rest) = cbar.split_vertically(mt - 30);
        let (bar, _) = rest.split_vertically(bh - mt + 30 - mb + 12);
        colorbar(&bar, &Colorbar { range: (-smax, smax), label: "axial stress / E".into(), cmap: Cmap::Diverging }, true)?;
        let foot = format!("colour range +-{smax:.3e} (largest |stress| for x0 > 0.05 l); peak at the clamped corners {speak:.3e} clipped");
        root.draw(&Text::new(foot, (ml as i32, (size.1 - 18) as i32), ("sans-serif", 13))).map_err(es)?;
        Ok(())
    })?;
    // numbers: stress along top and bottom faces
    let mut rows = Vec::new();
    let (nc, nr) = m.mesh.grid();
    let st = m.nodal_stress(&raw);
    for c in 0..nc {
        let b = m.mesh.node(c, 0);
        let t = m.mesh.node(c, nr - 1);
        rows.push(vec![m.mesh.nodes[b][0], st[b].sigma_axial, st[t].sigma_axial, st[b].sigma[0], st[t].sigma[0]]);
    }
    dir.write_csv(&name.replace(".png", ".csv"), &["x0", "axial_bottom", "axial_top", "cauchy_xx_bottom", "cauchy_xx_top"], &rows)?;
    note(quiet, &format!("wrote {}", path.display()));
    Ok(())
}

/// Static mode-2 centreline (x, y) of a model at amplitude eta0.
fn static_shape(model: &mut dyn InVacuoModel, case: &Case) -> Result<Vec<[f64; 3]>> {
    let st = steady(model, case, &Silent)?;
    Ok(model.centreline(&st.state))
}

fn fig2(dir: &OutDir, quiet: bool) -> Result<()> {
    let amps: [f64; 4] = [0.04, 0.1, 0.2, 0.4];
    let lin: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let x = i as f64 / 200.0;
            (x, cantilever_mode(2, x, 1.0))
        })
        .collect();
    let mut beam_s = vec![Series::line("linear theory", lin.clone(), 0)];
    let mut plate_s = vec![Series::line("linear theory", lin, 0)];
    let mut rows = Vec::new();
    for (k, &a) in amps.iter().enumerate() {
        let inc = ((a / 0.02).ceil() as usize).max(4);
        let sets = vec![format!("load.amplitude={a}"), format!("load.increments={inc}")];
        note(quiet, &format!("fig2: eta0 = {a} ({inc} increments)"));
        let bc = beam_case(&sets)?;
        let mut b = Beam1d::from_case(&bc)?;
        let bs = static_shape(&mut b, &bc)?;
        let sc = solid_case(&sets)?;
        let mut p = Solid2d::from_case(&sc)?;
        let ps = static_shape(&mut p, &sc)?;
        let bp: Vec<(f64, f64)> = bs.iter().map(|s| (s[1], s[2] / a)).collect();
        let pp: Vec<(f64, f64)> = ps.iter().map(|s| (s[1], s[2] / a)).collect();
        let name = format!("eta0 = {a}");
        beam_s.push(Series::line(&name, bp.clone(), k + 1));
        plate_s.push(Series::line(&name, pp.clone(), k + 1));
        plate_s.push(Series { name: String::new(), points: bp, style: Style::Dashed, color: k + 1 });
        for s in &bs {
            rows.push(vec![1.0, a, s[0], s[1], s[2]]);
        }
        for s in &ps {
            rows.push(vec![2.0, a, s[0], s[1], s[2]]);
        }
    }
    let path = dir.file("fig2_solid2d_static_shapes.png");
    let mut ax1 = Axes::new("1-d beam (Kirchhoff-Love, 64 Hermite elements)", "x / l", "y / eta0");
    let mut ax2 = Axes::new("2-d plate (plane strain, Q9, shipped mesh); dashed: 1-d beam", "x / l", "y / eta0");
    ax1.yrange = Some((-1.0, 1.9));
    ax2.yrange = Some((-1.0, 1.9));
    ax2.extra_legend.push(LegendEntry::new("1-d beam (same colours)", Glyph::Line { color: RGBColor(90, 90, 90), width: 2, dashed: true }));
    panels(&path, (1, 2), (1500, 560), &[(ax1, beam_s), (ax2, plate_s)])?;
    dir.write_csv("fig2_solid2d_static_shapes.csv", &["model(1=beam,2=plate)", "eta0", "x0", "x", "y"], &rows)?;
    note(quiet, &format!("wrote {}", path.display()));
    Ok(())
}

/// Frequency of a free oscillation measured on the modal coordinate
/// p(t) = X_n^T C (q(t) - q(0)) (X_n = position part of the n-th bending
/// eigenvector about the unloaded state, C the consistent mass), which filters
/// the other modes the eq.-16 release excites. Returns (omega/omega_n of the
/// modal fit, its trust flag, omega/omega_n of the tip-trace fit).
fn run_ratio(
    model: &mut dyn InVacuoModel,
    unloaded: &mut dyn InVacuoModel,
    case: &Case,
    case0: &Case,
    n: usize,
) -> Result<(Option<(f64, bool)>, Option<f64>)> {
    use crate::assembly::{spmv, Assembled, Want};
    let (l, h, lam, fac) = model.beam_theory();
    let w = euler_bernoulli_omega(n, h, l, lam * fac);
    let e = eigen(unloaded, case0)?;
    let k = e
        .eigenvalues
        .iter()
        .position(|p| p.mode == Some(n))
        .ok_or_else(|| VelumError::solver("fig4", format!("bending mode {n} not found")))?;
    let v = &e.eigenvalues[k].vector;
    let (imax, _) = v.iter().enumerate().fold((0, 0.0f64), |acc, (i, z)| if z.norm() > acc.1 { (i, z.norm()) } else { acc });
    let ph = v[imax].conj() / v[imax].norm();
    let xpos: Vec<f64> = v.iter().enumerate().map(|(j, z)| if model.dof_field(j) == 0 { (z * ph).re } else { 0.0 }).collect();
    let q0 = model.initial_state();
    let mut a = Assembled::default();
    model.assemble(0.0, &q0, &vec![0.0; q0.len()], Want::MATRICES, &mut a)?;
    let mut cx = vec![0.0; xpos.len()];
    // C^T X (C is not symmetric in first-order form; X^T C d = (C^T X) . d)
    {
        let pat = model.pattern();
        let (cp, ri) = (pat.col_ptr(), pat.row_idx());
        for j in 0..pat.ncols() {
            for kk in cp[j]..cp[j + 1] {
                cx[j] += a.c[kk] * xpos[ri[kk]];
            }
        }
        let _ = spmv;
    }
    let steps = case.time.steps;
    let r = run(model, case, &Silent, steps)?;
    let qs = &r.snapshot_states;
    let (t, p): (Vec<f64>, Vec<f64>) =
        qs.iter().map(|(t, q)| (*t, q.iter().zip(&q0).zip(&cx).map(|((a, b), c)| (a - b) * c).sum::<f64>())).unzip();
    let fit = crate::analysis::fit::fit_damped_sinusoid(&t, &p);
    Ok((fit.map(|f| (f.omega / w, f.omega_trustworthy)), r.fit.map(|f| f.omega / w)))
}

fn eigen_ratio(model: &mut dyn InVacuoModel, case: &Case, n: usize) -> Result<f64> {
    let r = eigen(model, case)?;
    let p = r
        .eigenvalues
        .iter()
        .find(|p| p.mode == Some(n))
        .ok_or_else(|| VelumError::solver("fig4", format!("bending mode {n} not found")))?;
    Ok(p.im / p.theory_omega.unwrap_or(f64::NAN))
}

fn fig4(dir: &OutDir, quiet: bool) -> Result<()> {
    let mesh: Vec<String> = vec!["mesh.nx=32".into(), "mesh.ny=2".into(), "mesh.grading=8.0".into(), "mesh.grading_y=1.0".into()];
    let mut charts = Vec::new();
    let mut rows = Vec::new();
    let none = vec!["load.kind=\"none\"".to_string()];
    let bc0 = beam_case(&none)?;
    let mut sets0 = none.clone();
    sets0.extend(mesh.iter().cloned());
    let sc0 = solid_case(&sets0)?;
    for (n, amps) in [(2usize, vec![0.01, 0.05, 0.1, 0.2]), (4usize, vec![0.001, 0.0025, 0.005, 0.01, 0.02])] {
        // time step: 100 steps per linear period, 4 periods
        let b = crate::physics::loads::cantilever_root(n);
        let w = b * b / 32.0 / (12.0f64).sqrt();
        let dt = 2.0 * std::f64::consts::PI / w / 100.0;
        let common = |a: f64| -> Vec<String> {
            vec![
                format!("load.mode={n}"),
                format!("load.amplitude={a}"),
                format!("load.increments={}", ((a * n as f64 * n as f64 / 0.08).ceil() as usize).max(4)),
                format!("time.dt={dt}"),
                "time.steps=400".into(),
                "time.output_every=1".into(),
            ]
        };
        let mut series = [Vec::new(), Vec::new()];
        let mut untrusted = Vec::new();
        let mut bad = Vec::new();
        let eb = eigen_ratio(&mut Beam1d::from_case(&bc0)?, &bc0, n)?;
        let ep = eigen_ratio(&mut Solid2d::from_case(&sc0)?, &sc0, n)?;
        rows.push(vec![n as f64, 1.0, 0.0, eb, 1.0, f64::NAN]);
        rows.push(vec![n as f64, 2.0, 0.0, ep, 1.0, f64::NAN]);
        for &a in &amps {
            note(quiet, &format!("fig4: mode {n}, eta0 = {a}"));
            for model in 1..=2 {
                let (res, tipfit) = if model == 1 {
                    let bc = beam_case(&common(a))?;
                    run_ratio(&mut Beam1d::from_case(&bc)?, &mut Beam1d::from_case(&bc0)?, &bc, &bc0, n)?
                } else {
                    let mut sets = common(a);
                    sets.extend(mesh.iter().cloned());
                    let sc = solid_case(&sets)?;
                    run_ratio(&mut Solid2d::from_case(&sc)?, &mut Solid2d::from_case(&sc0)?, &sc, &sc0, n)?
                };
                match res {
                    Some((r, ok)) => {
                        rows.push(vec![n as f64, model as f64, a, r, if ok { 1.0 } else { 0.0 }, tipfit.unwrap_or(f64::NAN)]);
                        if ok {
                            series[model - 1].push((a, r));
                        } else {
                            untrusted.push((a, r));
                            bad.push(format!("{} eta0 {a}", if model == 1 { "beam" } else { "plate" }));
                        }
                    }
                    None => bad.push(format!("{} eta0 {a} (no fit)", if model == 1 { "beam" } else { "plate" })),
                }
            }
        }
        if !bad.is_empty() {
            note(quiet, &format!("fig4 mode {n}: fits not trusted (R^2 < 0.99 or < 3 cycles, grey): {}", bad.join(", ")));
        }
        let amax = amps.iter().cloned().fold(0.0, f64::max);
        let [sb, sp] = series;
        let s = vec![
            Series { name: "1-d beam, run".into(), points: sb, style: Style::LinePoints, color: 1 },
            Series { name: "2-d plate, run".into(), points: sp, style: Style::LinePoints, color: 2 },
            Series::points("eigenvalues (eta0 = 0)", vec![(0.0, eb), (0.0, ep)], 0),
            Series::points(if untrusted.is_empty() { "" } else { "fit not trusted (R^2 < 0.99)" }, untrusted, 8),
            Series::dashed("", vec![(0.0, 1.0), (amax, 1.0)], 8),
        ];
        charts.push((
            Axes::new(
                &format!("mode {n}: free-oscillation frequency against amplitude"),
                "eta0 / l",
                "omega / omega_n (own Euler-Bernoulli value)",
            ),
            s,
        ));
    }
    let path = dir.file("fig4_solid2d_frequency.png");
    panels(&path, (1, 2), (1500, 560), &charts)?;
    dir.write_csv(
        "fig4_solid2d_frequency.csv",
        &["mode", "model(1=beam,2=plate)", "eta0", "omega_over_omega_n(modal)", "fit_trustworthy", "omega_over_omega_n(tip_trace)"],
        &rows,
    )?;
    note(quiet, &format!("wrote {}", path.display()));
    Ok(())
}
