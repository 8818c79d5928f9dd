//! Figures of the channel (issue 4):
//! * mesh_thick, mesh_slit: the channel mesh undeformed, with a prescribed
//!   large plate deflection (inextensible cubic centreline, tip deflection
//!   0.4 H, tip rotation 45 degrees; the node update), and a zoom on the plate;
//! * rigid_plate_flow: steady flow past the rigid THICK plate at Re = 25.2
//!   (`cases/channel_rigid_plate.toml`, mesh level 2): speed |u| with
//!   streamlines (contours of the stream function psi = int (u dy - v dx)
//!   along the mesh columns from the bottom wall), and the pressure.
//! Each figure writes its key numbers as CSV beside the PNG.

use crate::case::{Case, ChannelSection};
use crate::error::Result;
use crate::io::{OutDir, Silent};
use crate::mesh::channel::{CantileverShape, ChannelMesh, ChannelMeshOpts, ChannelVariant, FluidMesh};
use crate::mesh::node_update::MovingMesh;
use crate::models::channel::{ChannelFlow, PlateMotion};
use crate::plots::{colorbar, render, Area, Cmap, Colorbar};
use crate::solvers::newton::NewtonSettings;
use crate::studies::channel::{build_channel, steady_channel};
use crate::studies::settings::OfCase;
use plotters::prelude::*;
use std::path::Path;

/// Names of the figures this module draws.
pub const FIGURES: &[&str] = &["mesh_thick", "mesh_slit", "rigid_plate_flow"];

/// Draw figure `name` into `out`.
pub fn draw(name: &str, out: &Path, opts: &super::FigureOptions) -> Result<()> {
    let quiet = opts.quiet;
    let dir = OutDir::create(out)?;
    match name {
        "mesh_thick" => mesh_figure(&dir, ChannelVariant::Thick, quiet),
        "mesh_slit" => mesh_figure(&dir, ChannelVariant::Slit, quiet),
        "rigid_plate_flow" => {
            let case = Case::preset_with("channel_rigid_plate", &["mesh.level=2".to_string()])?;
            let mut ch = build_channel(&case, PlateMotion::Rigid, 0.0)?;
            let st = steady_channel(&mut ch, &NewtonSettings::of(&case), &Silent)?;
            dir.write_csv(
                "rigid_plate_flow.csv",
                &["level", "unknowns", "re", "pressure_drop", "drag", "lift"],
                &[vec![ch.mesh.level as f64, st.unknowns as f64, st.re, st.pressure_drop, st.drag, st.lift]],
            )?;
            if !quiet {
                eprintln!("rigid plate, level 2: pressure drop {:.6}, drag {:.6}", st.pressure_drop, st.drag);
            }
            flow_figure(&dir.file("rigid_plate_flow.png"), &ch, &st.state)
        }
        _ => Ok(()),
    }
}

/// Viridis-like colour map on t in [0, 1].
pub fn colormap(t: f64) -> RGBColor {
    Cmap::Viridis.color(t)
}

/// A panel of the channel in x / H, y / H with its axes drawn (mesh and field figures).
fn panel<'a, 'b>(area: &'a Area<'b>, title: &str, xr: (f64, f64), yr: (f64, f64)) -> super::PanelResult<'a, crate::plots::Backend<'b>> {
    super::axes_panel(
        area,
        title,
        xr,
        yr,
        &super::PanelStyle { caption: 22, x_area: 44, y_area: 62, x_desc: "x / H", y_desc: "y / H", axis_desc: Some(15) },
    )
}

fn draw_mesh(
    area: &Area,
    title: &str,
    mesh: &FluidMesh,
    pos: &[[f64; 2]],
    xr: (f64, f64),
    yr: (f64, f64),
    solid: &[Vec<(f64, f64)>],
) -> std::result::Result<(), String> {
    let mut chart = panel(area, title, xr, yr)?;
    for poly in solid {
        chart.draw_series(std::iter::once(Polygon::new(poly.clone(), RGBColor(190, 190, 190).filled()))).map_err(|e| e.to_string())?;
    }
    let col = RGBColor(31, 90, 160);
    chart
        .draw_series(mesh.elems.iter().map(|el| PathElement::new(super::element_outline(el, pos, 1.0), col.stroke_width(1))))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Outline of the solid (splitter + plate) for the current control positions.
fn solid_outline(mesh: &ChannelMesh, p: &[[f64; 2]]) -> Vec<Vec<(f64, f64)>> {
    let g = mesh.geom;
    let cp = mesh.control_points();
    match mesh.variant {
        ChannelVariant::Thick => {
            // splitter rectangle, then the plate: bottom face (clamp -> tip), tip, top face (tip -> clamp)
            let mut plate: Vec<(f64, f64)> = Vec::new();
            for (c, q) in cp.iter().zip(p) {
                if c.face == crate::mesh::channel::PlateFace::Bottom {
                    plate.push((q[0], q[1]));
                }
            }
            for (c, q) in cp.iter().zip(p) {
                if c.face == crate::mesh::channel::PlateFace::Tip {
                    plate.push((q[0], q[1]));
                }
            }
            let mut top: Vec<(f64, f64)> =
                cp.iter().zip(p).filter(|(c, _)| c.face == crate::mesh::channel::PlateFace::Top).map(|(_, q)| (q[0], q[1])).collect();
            top.reverse();
            plate.extend(top);
            let split = vec![(0.0, g.y_bottom_face), (g.x_clamp, g.y_bottom_face), (g.x_clamp, g.y_top_face), (0.0, g.y_top_face)];
            vec![split, plate]
        }
        ChannelVariant::Slit => {
            // a thin band around the slit for visibility
            let w = 0.006;
            let mut band: Vec<(f64, f64)> = vec![(0.0, g.y0 - w)];
            band.extend(p.iter().map(|q| (q[0], q[1] - w)));
            band.extend(p.iter().rev().map(|q| (q[0], q[1] + w)));
            band.push((0.0, g.y0 + w));
            vec![band]
        }
    }
}

fn mesh_figure(dir: &OutDir, variant: ChannelVariant, quiet: bool) -> Result<()> {
    let mut g = ChannelSection::default();
    if variant == ChannelVariant::Slit {
        g.thickness = 0.0;
    }
    let mesh = ChannelMesh::build(&g, variant, 1, &ChannelMeshOpts::corner())?;
    let (d, th) = (0.4, 45.0f64.to_radians());
    let sh = CantileverShape::new(g.splitter, g.y0, g.plate, d, th)?;
    let p = mesh.controls_for_centreline(|xi| sh.eval(xi));
    let x = mesh.positions(&p);
    let p0 = mesh.reference_controls();
    let stats = mesh.fluid.min_jacobian(&x);
    let name = match variant {
        ChannelVariant::Thick => "mesh_thick",
        ChannelVariant::Slit => "mesh_slit",
    };
    let path = dir.file(&format!("{name}.png"));
    render(&path, (1800, 1480), |root| {
        let (top, rest) = root.split_vertically(320);
        let (mid, bottom) = rest.split_vertically(320);
        let vname = match variant {
            ChannelVariant::Thick => "thick plate (h = 0.05)",
            ChannelVariant::Slit => "slit (1-d beam)",
        };
        let xr = (0.0, g.length);
        draw_mesh(
            &top,
            &format!("{vname}: level-1 mesh, {} elements, undeformed", mesh.fluid.n_elems()),
            &mesh.fluid,
            &mesh.fluid.nodes,
            xr,
            (0.0, 1.0),
            &solid_outline(&mesh, &p0),
        )?;
        draw_mesh(
            &mid,
            &format!("node update: tip deflection {d} H, tip rotation 45 deg (min det J / det J_ref = {:.3})", stats.min_ratio),
            &mesh.fluid,
            &x,
            xr,
            (0.0, 1.0),
            &solid_outline(&mesh, &p),
        )?;
        draw_mesh(&bottom, "zoom on the deformed plate", &mesh.fluid, &x, (0.9, 4.4), (0.0, 1.0), &solid_outline(&mesh, &p))
    })?;
    dir.write_csv(
        &format!("{name}.csv"),
        &["tip_deflection", "tip_rotation_deg", "elements", "min_det", "min_det_ratio"],
        &[vec![d, 45.0, mesh.fluid.n_elems() as f64, stats.min_det, stats.min_ratio]],
    )?;
    if !quiet {
        eprintln!("{name}: min det J ratio {:.3}", stats.min_ratio);
    }
    Ok(())
}

/// Stream function at the nodes of a channel flow: psi = int (u dy - v dx)
/// along each mesh column from the bottom wall (exact for the Q2 fields along
/// the straight or curved column edges, 3-point Gauss), constant across the plate.
pub fn stream_function(ch: &ChannelFlow, raw: &[f64]) -> Vec<f64> {
    let mesh = &ch.mesh;
    let lay = &ch.model.layout;
    let nn = mesh.fluid.n_nodes();
    let (nx, _) = mesh.grid_size();
    let mut cols: Vec<Vec<(usize, usize)>> = vec![Vec::new(); 2 * nx + 1];
    for n in 0..nn {
        let (i, j) = mesh.grid_index(n);
        cols[i].push((j, n));
    }
    let mut psi = vec![0.0; nn];
    let gp = [-(0.6f64).sqrt(), 0.0, (0.6f64).sqrt()];
    let gw = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
    let val = |n: usize| -> ([f64; 2], [f64; 2]) { ([raw[lay.pos(n, 0)], raw[lay.pos(n, 1)]], [raw[lay.vel(n, 0)], raw[lay.vel(n, 1)]]) };
    for col in cols.iter_mut() {
        // by row; at the SLIT's doubled row the lower copy (created second) comes first
        col.sort_by_key(|&(j, n)| (j, std::cmp::Reverse(n)));
        let mut last_even: Option<(usize, usize)> = None; // (row, node)
        for k in 0..col.len() {
            let (j, n) = col[k];
            match last_even {
                None => psi[n] = 0.0,
                Some((je, ne)) => {
                    if j == je {
                        psi[n] = psi[ne]; // upper copy of the slit: no flux through the plate
                    } else if j == je + 1 {
                        if let Some(&(_, n2)) = col[k + 1..].iter().find(|&&(jj, _)| jj == j + 1) {
                            psi[n] = psi[ne] + edge_flux(&val(ne), &val(n), &val(n2), -1.0, 0.0, &gp, &gw);
                        }
                    } else if j == je + 2 && k > 0 && col[k - 1].0 == je + 1 {
                        let nm = col[k - 1].1;
                        psi[n] = psi[ne] + edge_flux(&val(ne), &val(nm), &val(n), -1.0, 1.0, &gp, &gw);
                    } else {
                        psi[n] = psi[ne]; // across the THICK plate
                    }
                }
            }
            if j % 2 == 0 {
                last_even = Some((j, n));
            }
        }
    }
    psi
}

/// int_{s0}^{s1} (u dy/ds - v dx/ds) ds along the quadratic edge (a, m, b).
fn edge_flux(
    a: &([f64; 2], [f64; 2]),
    m: &([f64; 2], [f64; 2]),
    b: &([f64; 2], [f64; 2]),
    s0: f64,
    s1: f64,
    gp: &[f64; 3],
    gw: &[f64; 3],
) -> f64 {
    let mut f = 0.0;
    for (g, w) in gp.iter().zip(gw) {
        let s = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * g;
        let (l, dl) = crate::elements::shape::lagrange2(s);
        let mut x = [0.0; 2];
        let mut u = [0.0; 2];
        for (c, node) in [a, m, b].iter().enumerate() {
            for k in 0..2 {
                x[k] += dl[c] * node.0[k];
                u[k] += l[c] * node.1[k];
            }
        }
        f += 0.5 * (s1 - s0) * w * (u[0] * x[1] - u[1] * x[0]);
    }
    f
}

fn draw_field(
    area: &Area,
    title: &str,
    pos: &[[f64; 2]],
    tris: &[[usize; 3]],
    f: &[f64],
    range: (f64, f64),
    label: &str,
    contours: Option<(&[f64], &[f64])>,
    solid: &[Vec<(f64, f64)>],
    xr: (f64, f64),
) -> std::result::Result<(), String> {
    let (main, bar) = area.split_vertically(area.dim_in_pixel().1 - 64);
    let mut chart = panel(&main, title, xr, (0.0, 1.0))?;
    let span = (range.1 - range.0).max(1e-300);
    chart
        .draw_series(tris.iter().map(|t| {
            let v = (f[t[0]] + f[t[1]] + f[t[2]]) / 3.0;
            let pts: Vec<(f64, f64)> = t.iter().map(|&n| (pos[n][0], pos[n][1])).collect();
            Polygon::new(pts, colormap((v - range.0) / span).filled())
        }))
        .map_err(|e| e.to_string())?;
    for poly in solid {
        chart.draw_series(std::iter::once(Polygon::new(poly.clone(), RGBColor(120, 120, 120).filled()))).map_err(|e| e.to_string())?;
    }
    if let Some((psi, levels)) = contours {
        let mut segs = Vec::new();
        for t in tris {
            for &lv in levels {
                let mut cut = Vec::new();
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    let (fa, fb) = (psi[a] - lv, psi[b] - lv);
                    if (fa < 0.0) != (fb < 0.0) {
                        let s = fa / (fa - fb);
                        cut.push((pos[a][0] + s * (pos[b][0] - pos[a][0]), pos[a][1] + s * (pos[b][1] - pos[a][1])));
                    }
                }
                if cut.len() == 2 {
                    segs.push(cut);
                }
            }
        }
        chart.draw_series(segs.into_iter().map(|s| PathElement::new(s, WHITE.stroke_width(1)))).map_err(|e| e.to_string())?;
    }
    // colour bar, left part of the strip under the chart
    let (bw, _) = bar.dim_in_pixel();
    let (_, right) = bar.split_horizontally(54);
    let (strip, _) = right.split_horizontally((bw / 2).saturating_sub(54));
    colorbar(&strip, &Colorbar { range, label: label.to_string(), cmap: Cmap::Viridis }, false)
}

/// Speed with streamlines and pressure of a channel flow state `q`.
pub fn flow_figure(path: &Path, ch: &ChannelFlow, q: &[f64]) -> Result<()> {
    let (raw, _) = ch.model.raw_state(0.0, q, &vec![0.0; q.len()]);
    let lay = &ch.model.layout;
    let mesh = &ch.mesh.fluid;
    let pos = ch.model.node_positions(&raw);
    let nn = mesh.n_nodes();
    let speed: Vec<f64> = (0..nn).map(|n| (raw[lay.vel(n, 0)].powi(2) + raw[lay.vel(n, 1)].powi(2)).sqrt()).collect();
    // pressure at every node: bilinear interpolation of the corner pressures
    let mut pres = vec![0.0; nn];
    for el in &mesh.elems {
        let pc: Vec<f64> = [0usize, 2, 6, 8].iter().map(|&a| raw[lay.pres(mesh.pressure[el[a]])]).collect();
        for j in 0..3 {
            for i in 0..3 {
                let psi = crate::elements::shape::q1_shape(i as f64 - 1.0, j as f64 - 1.0);
                pres[el[3 * j + i]] = psi.iter().zip(&pc).map(|(a, b)| a * b).sum();
            }
        }
    }
    let psi = stream_function(ch, &raw);
    let qtot = psi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let levels: Vec<f64> = (0..20).map(|k| qtot * (k as f64 + 0.5) / 20.0).collect();
    let tris = mesh.sub_triangles();
    let smax = speed.iter().cloned().fold(0.0, f64::max);
    let (pmin, pmax) = pres.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, &p| (m.0.min(p), m.1.max(p)));
    let p0 = ch.mesh.reference_controls();
    let solid = solid_outline(&ch.mesh, &p0);
    render(path, (1800, 1300), |root| {
        let (a, rest) = root.split_vertically(345);
        let (b, c) = rest.split_vertically(345);
        let t = format!("rigid plate, Re = {}, {:?} level {}: speed |u| and streamlines", ch.params.re, ch.mesh.variant, ch.mesh.level);
        draw_field(&a, &t, &pos, &tris, &speed, (0.0, smax), "|u| / U", Some((&psi, &levels)), &solid, (0.0, ch.mesh.geom.length))?;
        draw_field(&b, "pressure p", &pos, &tris, &pres, (pmin, pmax), "p / (mu U/H)", None, &solid, (0.0, ch.mesh.geom.length))?;
        draw_field(
            &c,
            "zoom: speed and streamlines around the plate and its wake",
            &pos,
            &tris,
            &speed,
            (0.0, smax),
            "|u| / U",
            Some((&psi, &levels)),
            &solid,
            (0.9, 4.4),
        )
    })
}
