//! FSI figures: eigenvalue loci coloured by Re, sigma(Re) and omega(Re) of the
//! tracked branches with the onset marked, the flutter mode shape, the
//! spectrum of one eigen solve with its shifts ([`spectrum_figure`]); and the
//! `velum plot` entries that compute them from the shipped cases:
//! loci_fsi_beam1d / loci_fsi_solid2d (`velum track` on the case at its mesh
//! level), cross_validation_beam1d (level 1, see `studies::validation`).
//! Stability boundaries are drawn by `velum boundary` ([`super::boundary`]).

use super::FigureOptions;
use crate::case::{Case, TimeScheme};
use crate::error::{Result, VelumError};
use crate::io::OutDir;
use crate::models::fsi::Fsi;
use crate::plots::{
    colorbar, draw_legend, draw_marker, es, free_spot, init_fonts, legend_size, lin_label, line_chart, panels, render, sample_polyline,
    Area, Axes, Cmap, Colorbar, Glyph, LegendEntry, Marker, Note, Series, Style,
};
use crate::studies::fsi::{mode_shape, track_fsi, FsiEigen, FsiTrack, PairLabel};
use crate::studies::validation::{cross_validation, CrossRow, CrossValidation, Preset};
use crate::system::System;
use plotters::prelude::*;
use std::path::Path;

/// Colour for a value t in [0, 1] (blue -> red).
pub fn heat(t: f64) -> RGBColor {
    Cmap::Heat.color(t)
}

/// "structure mode 2" -> "mode 2" (other labels as they are).
fn short_label(label: &str) -> String {
    label.strip_prefix("structure ").unwrap_or(label).to_string()
}

/// loci_<tag>.png (complex plane, points coloured by Re), sigma_omega_<tag>.png and
/// flutter_mode_<tag>.png into `out`.
pub fn loci_figures(res: &FsiTrack, m: &Fsi, out: &OutDir, title: &str) -> Result<()> {
    loci_figures_tagged(res, m, out, title, "track")
}

/// Text centred at an absolute pixel.
fn centred_text(area: &Area, at: (i32, i32), text: &str, size: u32, color: RGBColor) -> std::result::Result<(), String> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let style = ("sans-serif", size).into_font().color(&color).pos(Pos::new(HPos::Center, VPos::Center));
    area.use_screen_coord().draw(&Text::new(text.to_string(), at, style)).map_err(es)
}

/// The eigenvalue loci in the complex plane: every tracked point coloured by
/// Re (colour bar), each branch joined in order of Re and labelled at its
/// low-Re end, the onset marked.
pub fn loci_chart(res: &FsiTrack, path: &Path, title: &str) -> Result<()> {
    let (remin, remax) = res.re_values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &r| (a.0.min(r), a.1.max(r)));
    let (remin, remax) = if remin.is_finite() && remax > remin { (remin, remax) } else { (0.0, 1.0) };
    let pts: Vec<(f64, f64, f64)> = res.track.branches.iter().flat_map(|b| b.points.iter().map(|p| (p.re, p.im, p.p))).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y, _) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, 0.0, 1.0);
    }
    let dx = (x1 - x0).abs().max(1e-6);
    let dy = (y1 - y0).abs().max(1e-6);
    let (x0, x1) = ((x0 - 0.12 * dx).min(-0.05 * dx), (x1 + 0.12 * dx).max(0.05 * dx));
    let (y0, y1) = (y0 - 0.1 * dy, y1 + 0.1 * dy);
    let cb = Colorbar { range: (remin, remax), label: "Re".into(), cmap: Cmap::Heat };
    render(path, (1000, 650), |root| {
        let (main, bar) = root.split_horizontally(900);
        let mut chart = ChartBuilder::on(&main)
            .caption(format!("eigenvalue loci, {title}"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(es)?;
        chart
            .configure_mesh()
            .x_desc("sigma = Re(lambda) (U/H)")
            .y_desc("omega = Im(lambda) (U/H)")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_label_formatter(&|v| lin_label(*v, (x0, x1)))
            .y_label_formatter(&|v| lin_label(*v, (y0, y1)))
            .bold_line_style(RGBColor(200, 200, 200))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(es)?;
        chart.draw_series(LineSeries::new(vec![(0.0, y0), (0.0, y1)], BLACK.stroke_width(1))).map_err(es)?;
        let mut data_px: Vec<(i32, i32)> = Vec::new();
        for b in &res.track.branches {
            let mut ordered: Vec<_> = b.points.iter().collect();
            ordered.sort_by(|a, c| a.p.total_cmp(&c.p));
            chart
                .draw_series(LineSeries::new(ordered.iter().map(|p| (p.re, p.im)), RGBColor(160, 160, 160).stroke_width(1)))
                .map_err(es)?;
            let px: Vec<(i32, i32)> = ordered.iter().map(|p| chart.backend_coord(&(p.re, p.im))).collect();
            sample_polyline(&px, &mut data_px);
        }
        chart
            .draw_series(pts.iter().map(|&(x, y, r)| Circle::new((x, y), 4, cb.cmap.color((r - remin) / (remax - remin)).filled())))
            .map_err(es)?;
        // branch labels beyond the low-Re end, away from the branch
        for b in &res.track.branches {
            let mut ordered: Vec<_> = b.points.iter().collect();
            ordered.sort_by(|a, c| a.p.total_cmp(&c.p));
            let Some(first) = ordered.first() else { continue };
            let p0 = chart.backend_coord(&(first.re, first.im));
            let (mut vx, mut vy) = (0.0, -1.0);
            if let Some(second) = ordered.get(1) {
                let p1 = chart.backend_coord(&(second.re, second.im));
                let (ax, ay) = ((p0.0 - p1.0) as f64, (p0.1 - p1.1) as f64);
                let n = ax.hypot(ay);
                if n > 0.0 {
                    (vx, vy) = (ax / n, ay / n);
                }
            }
            let at = (p0.0 + (vx * 30.0) as i32, p0.1 + (vy * 16.0) as i32);
            centred_text(&main, at, &short_label(&b.label), 15, BLACK)?;
            data_px.push(at);
        }
        let mut entries = vec![
            LegendEntry::new(
                "tracked eigenvalue (colour: Re)",
                Glyph::Marker { marker: Marker::Circle, color: cb.cmap.color(0.5), filled: true },
            ),
            LegendEntry::new("branch, in order of Re", Glyph::Line { color: RGBColor(160, 160, 160), width: 1, dashed: false }),
        ];
        if let Some(o) = &res.track.onset {
            chart.draw_series(std::iter::once(Cross::new((0.0, o.omega_c), 9, BLACK.stroke_width(2)))).map_err(es)?;
            data_px.push(chart.backend_coord(&(0.0, o.omega_c)));
            entries.push(LegendEntry::new(
                format!("onset: Re_c = {:.4}, omega_c = {:.4}", o.p_c, o.omega_c),
                Glyph::Marker { marker: Marker::Cross, color: BLACK, filled: false },
            ));
        }
        for &(x, y, _) in &pts {
            data_px.push(chart.backend_coord(&(x, y)));
        }
        let pr = chart.plotting_area().get_pixel_range();
        let pb = ((pr.0.start, pr.1.start), (pr.0.end, pr.1.end));
        let size = legend_size(&main, &entries);
        let at = free_spot(pb, &data_px, size).unwrap_or((pr.0.end - size.0 - 8, pr.1.end - size.1 - 8));
        draw_legend(&main, at, &entries)?;
        let (bw, bh) = bar.dim_in_pixel();
        let (_, rest) = bar.split_vertically(20);
        let (strip, _) = rest.split_vertically(bh.saturating_sub(20 + 40));
        let _ = bw;
        colorbar(&strip, &cb, true)
    })
}

/// The flutter mode at onset: real and imaginary parts of the transverse
/// displacement, its envelope and the shape at six further phases.
pub fn flutter_mode_chart(m: &Fsi, res: &FsiTrack, path: &Path, title: &str) -> Result<()> {
    let (re_p, im_p) = mode_shape(m, &res.track.onset_state, &res.track.onset_vector);
    let base = m.centreline(&res.track.onset_state);
    let xi: Vec<f64> = base.iter().map(|b| b[0]).collect();
    let mut ser = Vec::new();
    for k in [1usize, 3, 5, 7] {
        let ph = std::f64::consts::PI * k as f64 / 4.0;
        let (c, s) = (ph.cos(), ph.sin());
        ser.push(Series {
            name: "shape at phases pi/4, 3pi/4, 5pi/4, 7pi/4".into(),
            points: xi.iter().zip(re_p.iter().zip(&im_p)).map(|(x, (r, i))| (*x, c * r[1] - s * i[1])).collect(),
            style: Style::Thin,
            color: 8,
        });
    }
    let env: Vec<(f64, f64)> = xi.iter().zip(re_p.iter().zip(&im_p)).map(|(x, (r, i))| (*x, r[1].hypot(i[1]))).collect();
    ser.push(Series::dashed("envelope +-|dy| (largest excursion over a cycle)", env.clone(), 0));
    ser.push(Series::dashed("", env.iter().map(|&(x, y)| (x, -y)).collect(), 0));
    ser.push(Series::line("real part (phase 0)", xi.iter().zip(&re_p).map(|(x, r)| (*x, r[1])).collect(), 1));
    ser.push(Series::line("imaginary part (shape at phase -pi/2)", xi.iter().zip(&im_p).map(|(x, i)| (*x, i[1])).collect(), 2));
    let mut ax = Axes::new(
        &format!("flutter mode at onset (transverse displacement), {title}"),
        "xi: distance along the plate from the clamp (H)",
        "dy (normalised)",
    );
    ax.yrange = Some((-1.12, 1.12));
    line_chart(path, &ax, &ser, (1000, 520))
}

/// As [`loci_figures`], with the file-name tag.
pub fn loci_figures_tagged(res: &FsiTrack, m: &Fsi, out: &OutDir, title: &str, tag: &str) -> Result<()> {
    init_fonts();
    loci_chart(res, &out.file(&format!("loci_{tag}.png")), title)?;
    let (remin, remax) = res.re_values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &r| (a.0.min(r), a.1.max(r)));
    // sigma(Re), omega(Re)
    let mut s1 = Vec::new();
    let mut s2 = Vec::new();
    for (i, b) in res.track.branches.iter().enumerate() {
        let mut ordered: Vec<_> = b.points.iter().collect();
        ordered.sort_by(|a, c| a.p.total_cmp(&c.p));
        s1.push(Series {
            name: b.label.clone(),
            points: ordered.iter().map(|p| (p.p, p.re)).collect(),
            style: Style::LinePoints,
            color: i + 1,
        });
        s2.push(Series {
            name: b.label.clone(),
            points: ordered.iter().map(|p| (p.p, p.im)).collect(),
            style: Style::LinePoints,
            color: i + 1,
        });
    }
    s1.push(Series::dashed("", vec![(remin, 0.0), (remax, 0.0)], 0));
    if let Some(o) = &res.track.onset {
        s1.push(Series { name: format!("onset Re_c = {:.5}", o.p_c), points: vec![(o.p_c, 0.0)], style: Style::Points, color: 0 });
        s2.push(Series { name: format!("omega_c = {:.5}", o.omega_c), points: vec![(o.p_c, o.omega_c)], style: Style::Points, color: 0 });
    }
    panels(
        &out.file(&format!("sigma_omega_{tag}.png")),
        (2, 1),
        (900, 900),
        &[
            (Axes::new(&format!("growth rate against Re, {title}"), "Re", "sigma (U/H)"), s1),
            (Axes::new("frequency against Re", "Re", "omega (U/H)"), s2),
        ],
    )?;
    // flutter mode shape at onset
    if !res.track.onset_vector.is_empty() {
        flutter_mode_chart(m, res, &out.file(&format!("flutter_mode_{tag}.png")), title)?;
    }
    Ok(())
}

/// Clip a polyline to the box [x0, x1] x [y0, y1]: the runs of points inside.
fn clip_runs(pts: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for p in pts {
        if inside(p) {
            cur.push(*p);
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs.into_iter().filter(|r| r.len() >= 2).collect()
}

/// `velum eigen --figures` of an FSI case: the computed spectrum, sigma
/// against omega, each eigenvalue coloured by the share of its kinetic energy
/// in the structure (colour bar), structural modes labelled (in-vacuo mode by
/// frequency), the shifts marked with their coverage discs |lambda - s| < r
/// (every eigenvalue inside a disc was found; `per_shift[k].radius`).
pub fn spectrum_figure(eigen: &FsiEigen, path: &Path, title: &str) -> Result<()> {
    let ev: Vec<&crate::studies::fsi::FsiPair> = eigen.eigenvalues.iter().filter(|p| p.re.is_finite() && p.im.is_finite()).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in &ev {
        x0 = x0.min(p.re);
        x1 = x1.max(p.re);
        y0 = y0.min(p.im);
        y1 = y1.max(p.im);
    }
    for s in &eigen.shifts {
        x0 = x0.min(s[0]);
        x1 = x1.max(s[0]);
        y0 = y0.min(s[1]);
        y1 = y1.max(s[1]);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let (dx, dy) = ((x1 - x0).abs().max(1e-6), (y1 - y0).abs().max(1e-6));
    let xr = ((x0 - 0.08 * dx).min(-0.05 * dx), (x1 + 0.08 * dx).max(0.05 * dx));
    let yr = (y0 - 0.08 * dy, y1 + 0.08 * dy);
    let cb = Colorbar { range: (0.0, 1.0), label: "structure share".into(), cmap: Cmap::Viridis };
    render(path, (1100, 760), |root| {
        let (main, bar) = root.split_horizontally(960);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(es)?;
        chart
            .configure_mesh()
            .x_desc("sigma = Re(lambda) (U/H)")
            .y_desc("omega = Im(lambda) (U/H)")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_label_formatter(&|v| lin_label(*v, xr))
            .y_label_formatter(&|v| lin_label(*v, yr))
            .bold_line_style(RGBColor(200, 200, 200))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(es)?;
        chart.draw_series(LineSeries::new(vec![(0.0, yr.0), (0.0, yr.1)], BLACK.stroke_width(1))).map_err(es)?;
        chart.draw_series(LineSeries::new(vec![(xr.0, 0.0), (xr.1, 0.0)], RGBColor(150, 150, 150).stroke_width(1))).map_err(es)?;
        let mut data_px: Vec<(i32, i32)> = Vec::new();
        let disc_col = RGBColor(120, 120, 120);
        for (k, s) in eigen.shifts.iter().enumerate() {
            let r = eigen.per_shift.get(k).map(|p| p.radius).unwrap_or(0.0);
            if r > 0.0 && r.is_finite() {
                let circ: Vec<(f64, f64)> = (0..=240)
                    .map(|i| {
                        let t = 2.0 * std::f64::consts::PI * i as f64 / 240.0;
                        (s[0] + r * t.cos(), s[1] + r * t.sin())
                    })
                    .collect();
                for run in clip_runs(&circ, xr, yr) {
                    let px: Vec<(i32, i32)> = run.iter().map(|p| chart.backend_coord(p)).collect();
                    sample_polyline(&px, &mut data_px);
                    chart.draw_series(DashedLineSeries::new(run, 5, 4, disc_col.stroke_width(1))).map_err(es)?;
                }
            }
            let at = chart.backend_coord(&(s[0], s[1]));
            data_px.push(at);
            draw_marker(&main, at, Marker::Cross, 6, BLACK, false)?;
        }
        // fluid modes first, structural ones on top
        let mut order: Vec<&&crate::studies::fsi::FsiPair> = ev.iter().collect();
        order.sort_by(|a, b| a.structure_share.total_cmp(&b.structure_share));
        for p in order {
            let at = chart.backend_coord(&(p.re, p.im));
            data_px.push(at);
            let c = cb.cmap.color(p.structure_share);
            draw_marker(&main, at, if p.converged { Marker::Circle } else { Marker::Square }, 4, c, p.converged)?;
        }
        for p in ev.iter().filter(|p| p.is_structural() && p.im > 0.0) {
            let lab = match p.label {
                PairLabel::Structure(k) => format!("mode {k}"),
                PairLabel::StructureStatic(k) => format!("static, near mode {k}"),
                PairLabel::Fluid => continue,
            };
            let at = chart.backend_coord(&(p.re, p.im));
            let pos = (at.0 + 10, at.1 - 10);
            let style = ("sans-serif", 14).into_font().color(&BLACK);
            main.use_screen_coord().draw(&Text::new(lab, (pos.0, pos.1 - 10), style)).map_err(es)?;
            data_px.push(pos);
        }
        let entries = vec![
            LegendEntry::new(
                "converged eigenvalue (colour: structure share)",
                Glyph::Marker { marker: Marker::Circle, color: cb.cmap.color(0.6), filled: true },
            ),
            LegendEntry::new("not converged", Glyph::Marker { marker: Marker::Square, color: cb.cmap.color(0.6), filled: false }),
            LegendEntry::new("shift s", Glyph::Marker { marker: Marker::Cross, color: BLACK, filled: false }),
            LegendEntry::new("coverage |lambda - s| < r: all found", Glyph::Line { color: disc_col, width: 1, dashed: true }),
        ];
        let pr = chart.plotting_area().get_pixel_range();
        let pb = ((pr.0.start, pr.1.start), (pr.0.end, pr.1.end));
        let size = legend_size(&main, &entries);
        let at = free_spot(pb, &data_px, size).unwrap_or((pr.0.start + 8, pr.1.start + 8));
        draw_legend(&main, at, &entries)?;
        let (_, bh) = bar.dim_in_pixel();
        let (_, rest) = bar.split_vertically(20);
        let (strip, _) = rest.split_vertically(bh.saturating_sub(20 + 40));
        colorbar(&strip, &cb, true)
    })
}

pub const FIGURES: &[&str] = &["loci_fsi_beam1d", "loci_fsi_solid2d", "cross_validation_beam1d", "cross_validation_solid2d"];

pub fn draw(name: &str, out: &Path, opts: &FigureOptions) -> Result<()> {
    let dir = OutDir::create(out)?;
    match name {
        "loci_fsi_beam1d" | "loci_fsi_solid2d" => {
            let case = Case::preset_with(&name[5..], &opts.sets)?;
            let mut m = Fsi::from_case(&case)?;
            let res = track_fsi(&mut m, &case, opts.progress)?;
            let title = format!("{} (level {}, {} unknowns)", case.name(), m.mesh.level, m.n_dofs());
            loci_figures_tagged(&res, &m, &dir, &title, &name[5..])?;
            let mut rows = Vec::new();
            for b in &res.track.branches {
                for p in &b.points {
                    rows.push(vec![b.id as f64, p.p, p.re, p.im, p.residual_rel, p.overlap]);
                }
            }
            dir.write_csv(&format!("loci_{}.csv", &name[5..]), &["branch", "re", "sigma", "omega", "residual_rel", "overlap"], &rows)?;
            Ok(())
        }
        "cross_validation_beam1d" | "cross_validation_solid2d" => {
            let model = &name[17..];
            let mut sets = vec!["mesh.level=1".to_string()];
            sets.extend(opts.sets.iter().cloned());
            let r = cross_validation(&Preset(&format!("fsi_{model}")), &sets, &[2.52, 12.0, 16.0, 22.0, 25.2], 8.0, opts.progress)?;
            cross_validation_figure(&r, &dir.file(&format!("{name}.png")), &format!("fsi_{model} (level 1)"))?;
            dir.write_json(&format!("{name}.json"), &r)?;
            Ok(())
        }
        _ => Err(VelumError::case("figure", format!("unknown FSI figure `{name}`"))),
    }
}

/// Transient against eigenvalue: sigma(Re) and omega(Re) (log axis). The
/// eigenvalue is joined only between Re values where it is the same mode (the
/// flutter candidate can change mode with Re); a mode other than the most
/// frequent one is drawn in its own colour and labelled.
pub fn cross_validation_figure(r: &CrossValidation, path: &Path, name: &str) -> Result<()> {
    let mid: Vec<&CrossRow> = r.rows.iter().filter(|x| x.scheme == TimeScheme::Midpoint).collect();
    let bdf: Vec<&CrossRow> = r.rows.iter().filter(|x| x.scheme == TimeScheme::Bdf2).collect();
    // modes by frequency of occurrence: the commonest black, the others in colours
    let mut modes: Vec<(String, usize)> = Vec::new();
    for x in &mid {
        match modes.iter_mut().find(|m| m.0 == x.eigen_label) {
            Some(m) => m.1 += 1,
            None => modes.push((x.eigen_label.clone(), 1)),
        }
    }
    modes.sort_by_key(|m| std::cmp::Reverse(m.1));
    let colour_of = |label: &str| -> usize {
        match modes.iter().position(|m| m.0 == label) {
            Some(0) | None => 0,
            Some(k) => [6, 5, 9, 7][(k - 1) % 4],
        }
    };
    // runs of consecutive rows of one mode
    let mut runs: Vec<Vec<&CrossRow>> = Vec::new();
    for x in &mid {
        match runs.last_mut() {
            Some(run) if run[0].eigen_label == x.eigen_label => run.push(x),
            _ => runs.push(vec![x]),
        }
    }
    let several = modes.len() > 1;
    let eigen_series = |value: &dyn Fn(&CrossRow) -> f64| -> Vec<Series> {
        let mut named: Vec<String> = Vec::new();
        runs.iter()
            .map(|run| {
                let label = &run[0].eigen_label;
                let first = !named.contains(label);
                if first {
                    named.push(label.clone());
                }
                let text = if label.is_empty() { "eigenvalue".to_string() } else { format!("eigenvalue ({})", short_label(label)) };
                Series {
                    name: if first { text } else { String::new() },
                    points: run.iter().map(|x| (x.re_number, value(x))).collect(),
                    style: Style::LinePoints,
                    color: colour_of(label),
                }
            })
            .collect()
    };
    let notes = |value: &dyn Fn(&CrossRow) -> f64| -> Vec<Note> {
        if !several {
            return Vec::new();
        }
        runs.iter()
            .filter(|run| colour_of(&run[0].eigen_label) != 0)
            .map(|run| Note::new((run[0].re_number, value(run[0])), short_label(&run[0].eigen_label), colour_of(&run[0].eigen_label)))
            .collect()
    };
    let sig = |x: &CrossRow| x.eigen_sigma;
    let omg = |x: &CrossRow| x.eigen_omega;
    // the transient fits of both schemes as points
    let fits = |s: &mut Vec<Series>, value: fn(&CrossRow) -> Option<f64>, dts: [&str; 2]| {
        for (k, (rows, scheme)) in [(&mid, "midpoint"), (&bdf, "BDF2")].into_iter().enumerate() {
            s.push(Series {
                name: format!("transient, {scheme}{}", dts[k]),
                points: rows.iter().filter_map(|x| value(x).map(|v| (x.re_number, v))).collect(),
                style: Style::Points,
                color: 1 + k,
            });
        }
    };
    let mut s1 = eigen_series(&sig);
    fits(&mut s1, |x| x.transient_sigma, [" dt = T/50", " dt = T/12"]);
    s1.push(Series::dashed(
        "",
        vec![(mid.first().map(|x| x.re_number).unwrap_or(0.0), 0.0), (mid.last().map(|x| x.re_number).unwrap_or(1.0), 0.0)],
        8,
    ));
    let mut s2 = eigen_series(&omg);
    fits(&mut s2, |x| x.transient_omega, ["", ""]);
    let mut a1 = Axes::new(&format!("growth rate: transient fit against eigenvalue, {name}"), "Re", "sigma (U/H)");
    a1.notes = notes(&sig);
    let mut a2 = Axes::new("frequency (log axis)", "Re", "omega (U/H)");
    a2.logy = true;
    a2.notes = notes(&omg);
    panels(path, (2, 1), (900, 900), &[(a1, s1), (a2, s2)])
}
