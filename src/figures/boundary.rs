//! The stability-boundary figure of `velum boundary`: Re_c(p) against the
//! swept parameter p, the unstable side (Re > Re_c along the case's path)
//! shaded, one marker colour per critical branch, the changes of critical
//! branch (corners) marked by crosses and the case's own value p_ref by a dashed
//! vertical line; stretches of the boundary where the onset is supercritical
//! (soft: Re c1 < 0) or subcritical (hard: Re c1 > 0) at both ends are drawn
//! as a broad band under the curve (green, orange). A scene that describes
//! its critical modes ([`crate::studies::boundary::ModeInfo`]) may have its own
//! onset quantity drawn instead of Re_c (Turek-Hron: U_c) and a lower panel of
//! the onset frequency (f_c), each point coloured by its critical branch, filled
//! for a mode of the scene's given origin or kind (Turek-Hron: traced back to an
//! in-vacuo flag mode) and open for another (to a mode of the rigid obstacle's flow). The x axis may be the parameter times `x_scale` (Turek-Hron:
//! rho_s / rho_f). Written as PNG (bitmap) and SVG from the same drawing code.

use crate::error::{Result, VelumError};
use crate::plots::{init_fonts, lin_label, log_ticks, palette, tick_label};
use crate::solvers::normal_form::Criticality;
use crate::studies::boundary::{Boundary, BoundaryPoint, PointStatus};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// `$body!(chart)` on the chart built by `$b` with a log x axis (1, 2, 5 x 10^k
/// labels and light 1..9 x 10^k lines, the shared log ticks) or a linear one.
macro_rules! on_x_axis {
    ($body:ident, $b:expr, $log_x:expr, ($x0:expr, $x1:expr), ($y0:expr, $y1:expr)) => {
        if $log_x {
            let (major, minor) = log_ticks($x0, $x1);
            $body!($b
                .build_cartesian_2d(($x0..$x1).log_scale().with_key_points(major).with_light_points(minor), $y0..$y1)
                .map_err(|e| e.to_string())?);
        } else {
            $body!($b.build_cartesian_2d($x0..$x1, $y0..$y1).map_err(|e| e.to_string())?);
        }
    };
}

/// What the figure shows.
pub struct BoundaryFigure<'a> {
    pub boundary: &'a Boundary,
    pub title: String,
    pub xlabel: String,
    pub log_x: bool,
    /// The case's own value of the parameter.
    pub reference: Option<f64>,
    /// The x axis is the parameter times this (1: the parameter itself).
    pub x_scale: f64,
    /// The onset quantity drawn instead of Re_c (a named value of the points' `mode`).
    pub onset: Option<Quantity>,
    /// The lower panel: a named value of the points' `mode` (None: no panel).
    pub frequency: Option<Quantity>,
    /// The `mode.origin` (or, untraced, `mode.kind`) drawn filled in the lower panel (others open).
    pub filled_kind: Option<String>,
}

/// A named value of the points' critical-mode description and its axis label.
pub struct Quantity {
    pub value: String,
    pub label: String,
}

impl<'a> BoundaryFigure<'a> {
    /// Re_c against the parameter (the plate's figure).
    pub fn re_c(boundary: &'a Boundary, title: String, xlabel: String, log_x: bool, reference: Option<f64>) -> Self {
        BoundaryFigure { boundary, title, xlabel, log_x, reference, x_scale: 1.0, onset: None, frequency: None, filled_kind: None }
    }
    fn y(&self, p: &BoundaryPoint) -> Option<f64> {
        match &self.onset {
            Some(q) => p.mode.as_ref().and_then(|m| m.value(&q.value)),
            None => p.re_c,
        }
    }
}

/// The x range (scaled parameter, the reference included, padded) and whether it is logarithmic.
fn x_range(f: &BoundaryFigure) -> (f64, f64, bool) {
    let sx = f.x_scale;
    let mut xs: Vec<f64> = f.boundary.values.iter().map(|v| sx * v).collect();
    if let Some(r) = f.reference {
        xs.push(sx * r);
    }
    let log_x = f.log_x && xs.iter().all(|x| *x > 0.0);
    let (mut x0, mut x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    if !x0.is_finite() || x0 == x1 {
        (x0, x1) = if x0.is_finite() { (x0 - 0.5 * x0.abs().max(1.0), x1 + 0.5 * x1.abs().max(1.0)) } else { (0.0, 1.0) };
    }
    if log_x {
        (x0, x1) = (x0 / 1.1, x1 * 1.1);
    } else {
        let d = x1 - x0;
        (x0, x1) = (x0 - 0.04 * d, x1 + 0.04 * d);
    }
    (x0, x1, log_x)
}

/// The onset panel and, with `f.frequency`, the frequency panel below it.
fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &BoundaryFigure) -> std::result::Result<(), String> {
    match &f.frequency {
        None => draw_onset(area, f),
        Some(q) => {
            area.fill(&WHITE).map_err(|e| e.to_string())?;
            let h = area.dim_in_pixel().1;
            let (top, bottom) = area.split_vertically((h as f64 * 0.62) as u32);
            draw_onset(&top, f)?;
            draw_frequency(&bottom, f, q)
        }
    }
}

/// The lower panel: the named value `q` of each point's critical mode, coloured by branch.
fn draw_frequency<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &BoundaryFigure, q: &Quantity) -> std::result::Result<(), String> {
    let sx = f.x_scale;
    let (x0, x1, log_x) = x_range(f);
    let pts: Vec<(&BoundaryPoint, f64)> = f
        .boundary
        .points
        .iter()
        .filter(|p| p.status == PointStatus::Ok)
        .filter_map(|p| p.mode.as_ref().and_then(|m| m.value(&q.value)).map(|v| (p, v)))
        .collect();
    let (ymin, ymax) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &(_, y)| (a.0.min(y), a.1.max(y)));
    let (y0, y1) = if ymin.is_finite() {
        let pad = 0.15 * (ymax - ymin) + 0.05 * ymax.abs().max(1e-9);
        (0.0f64.max(ymin - pad), ymax + pad)
    } else {
        (0.0, 1.0)
    };
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut b = ChartBuilder::on(area);
    b.margin(14).x_label_area_size(44).y_label_area_size(64);
    // a point's group: its mode's origin ("flag origin") when traced, else its kind ("flag at the onset")
    let group = |p: &BoundaryPoint| {
        p.mode.as_ref().map(|m| match &m.origin {
            Some(o) => format!("{o} origin"),
            None => format!("{} at the onset", m.kind),
        })
    };
    let mut branches: Vec<String> = pts.iter().filter_map(|p| p.0.branch.clone()).collect();
    branches.sort();
    branches.dedup();
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(f.xlabel.as_str())
                .x_label_formatter(&|v: &f64| if log_x { tick_label(*v) } else { lin_label(*v, (x0, x1)) })
                .y_desc(q.label.as_str())
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| e.to_string())?;
            let line: Vec<(f64, f64)> = pts.iter().map(|(p, v)| (sx * p.value, *v)).collect();
            if line.len() >= 2 {
                chart.draw_series(LineSeries::new(line, palette(8).stroke_width(1))).map_err(|e| e.to_string())?;
            }
            for (i, br) in branches.iter().enumerate() {
                let col = palette(1 + (i % 8));
                let mut kinds: Vec<Option<String>> =
                    pts.iter().filter(|(p, _)| p.branch.as_ref() == Some(br)).map(|(p, _)| group(p)).collect();
                kinds.sort();
                kinds.dedup();
                for kind in kinds {
                    let bp: Vec<(f64, f64)> = pts
                        .iter()
                        .filter(|(p, _)| p.branch.as_ref() == Some(br) && group(p) == kind)
                        .map(|(p, v)| (sx * p.value, *v))
                        .collect();
                    let filled = match (&f.filled_kind, &kind) {
                        (None, _) => true,
                        (Some(fk), Some(k)) => k.starts_with(fk.as_str()),
                        (Some(_), None) => false,
                    };
                    let style = if filled { col.filled() } else { col.stroke_width(2) };
                    let what = kind.map(|k| format!(": {k}")).unwrap_or_default();
                    chart
                        .draw_series(bp.iter().map(move |&p| Circle::new(p, 5, style)))
                        .map_err(|e| e.to_string())?
                        .label(format!("{br}{what}"))
                        .legend(move |(x, y)| Circle::new((x + 9, y), 5, style));
                }
            }
            upper_right_legend(&mut chart)?;
        }};
    }
    on_x_axis!(body, b, log_x, (x0, x1), (y0, y1));
    Ok(())
}

/// The legend of a boundary panel: upper right, on a translucent white box.
fn upper_right_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> std::result::Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())
}

fn draw_onset<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &BoundaryFigure) -> std::result::Result<(), String> {
    let sx = f.x_scale;
    let pts: Vec<_> = f.boundary.points.iter().filter(|p| p.status == PointStatus::Ok && f.y(p).is_some()).collect();
    let yv = |p: &BoundaryPoint| f.y(p).unwrap_or(f64::NAN);
    let xy: Vec<(f64, f64)> = pts.iter().map(|p| (sx * p.value, yv(p))).collect();
    let (x0, x1, log_x) = x_range(f);
    let (ymin, ymax) = xy.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &(_, y)| (a.0.min(y), a.1.max(y)));
    // Re_c: padded by 1 besides 30 % of the range; another quantity by 5 % of its largest value
    let abs_pad = if f.onset.is_some() { 0.05 * ymax.abs() } else { 1.0 };
    let (y0, y1) = if ymin.is_finite() {
        (0.0f64.max(ymin - 0.3 * (ymax - ymin) - abs_pad), ymax + 0.3 * (ymax - ymin) + abs_pad)
    } else {
        (0.0, 1.0)
    };
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut b = ChartBuilder::on(area);
    b.caption(&f.title, ("sans-serif", 20)).margin(14).x_label_area_size(44).y_label_area_size(64);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(f.xlabel.as_str())
                .x_label_formatter(&|v: &f64| if log_x { tick_label(*v) } else { lin_label(*v, (x0, x1)) })
                .y_desc(f.onset.as_ref().map(|q| q.label.as_str()).unwrap_or("Re_c (onset along the flow-speed ray)"))
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| e.to_string())?;
            // unstable side: above the curve
            if xy.len() >= 2 {
                let mut poly = xy.clone();
                poly.push((xy[xy.len() - 1].0, y1));
                poly.push((xy[0].0, y1));
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, RGBColor(214, 39, 40).mix(0.15).filled())))
                    .map_err(|e| e.to_string())?
                    .label(if f.onset.is_some() { "unstable (above the onset)" } else { "unstable (Re > Re_c)" })
                    .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], RGBColor(214, 39, 40).mix(0.3).filled()));
            }
            // soft and hard stretches: consecutive points with the same verdict
            for (kind, col, label) in [
                (Criticality::Supercritical, RGBColor(44, 160, 44), "soft onset (supercritical)"),
                (Criticality::Subcritical, RGBColor(255, 127, 14), "hard onset (subcritical)"),
            ] {
                let segs: Vec<[(f64, f64); 2]> = pts
                    .windows(2)
                    .filter(|w| w[0].criticality == Some(kind) && w[1].criticality == Some(kind))
                    .map(|w| [(sx * w[0].value, yv(w[0])), (sx * w[1].value, yv(w[1]))])
                    .collect();
                let lone: Vec<(f64, f64)> = pts.iter().filter(|p| p.criticality == Some(kind)).map(|p| (sx * p.value, yv(p))).collect();
                if lone.is_empty() {
                    continue;
                }
                chart
                    .draw_series(lone.iter().map(|&p| Circle::new(p, 9, col.mix(0.6).stroke_width(3))))
                    .map_err(|e| e.to_string())?
                    .label(label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 3), (x + 18, y + 3)], col.mix(0.6).filled()));
                for s in segs {
                    chart.draw_series(LineSeries::new(s.to_vec(), col.mix(0.6).stroke_width(8))).map_err(|e| e.to_string())?;
                }
            }
            if xy.len() >= 2 {
                chart.draw_series(LineSeries::new(xy.clone(), palette(8).stroke_width(2))).map_err(|e| e.to_string())?;
            }
            let mut branches: Vec<String> = pts.iter().filter_map(|p| p.branch.clone()).collect();
            branches.sort();
            branches.dedup();
            for (i, br) in branches.iter().enumerate() {
                let col = palette(1 + (i % 8));
                let bp: Vec<(f64, f64)> = pts.iter().filter(|p| p.branch.as_ref() == Some(br)).map(|p| (sx * p.value, yv(p))).collect();
                chart
                    .draw_series(bp.iter().map(|&p| Circle::new(p, 4, col.filled())))
                    .map_err(|e| e.to_string())?
                    .label(format!("critical: {br}"))
                    .legend(move |(x, y)| Circle::new((x + 9, y), 4, col.filled()));
            }
            let corners: Vec<(f64, f64)> = pts.iter().filter(|p| p.corner.is_some()).map(|p| (sx * p.value, yv(p))).collect();
            if !corners.is_empty() {
                chart
                    .draw_series(corners.iter().map(|&p| Cross::new(p, 9, BLACK.stroke_width(2))))
                    .map_err(|e| e.to_string())?
                    .label("critical branch changes")
                    .legend(|(x, y)| Cross::new((x + 9, y), 6, BLACK.stroke_width(2)));
            }
            if let Some(r) = f.reference.map(|r| sx * r) {
                chart
                    .draw_series(DashedLineSeries::new(vec![(r, y0), (r, y1)], 6, 4, BLACK.stroke_width(1)))
                    .map_err(|e| e.to_string())?
                    .label(format!("case value {r}"))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1)));
            }
            let failed: Vec<f64> = f.boundary.points.iter().filter(|p| p.status != PointStatus::Ok).map(|p| sx * p.value).collect();
            if !failed.is_empty() {
                chart
                    .draw_series(failed.iter().map(|&x| TriangleMarker::new((x, y0 + 0.03 * (y1 - y0)), 6, palette(2).filled())))
                    .map_err(|e| e.to_string())?
                    .label("failed / no onset")
                    .legend(|(x, y)| TriangleMarker::new((x + 9, y), 5, palette(2).filled()));
            }
            upper_right_legend(&mut chart)?;
        }};
    }
    on_x_axis!(body, b, log_x, (x0, x1), (y0, y1));
    Ok(())
}

/// `<stem>.png` and `<stem>.svg` in `dir`.
pub fn boundary_figure(f: &BoundaryFigure, dir: &Path, stem: &str) -> Result<()> {
    init_fonts();
    let size = (960, 640);
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let err = |p: &Path| {
        let what = p.display().to_string();
        move |e: String| VelumError::Plot { what: what.clone(), detail: e }
    };
    // each file is drawn under a temporary name beside it and renamed when complete
    macro_rules! write_with {
        ($backend:ident, $path:expr) => {{
            let tmp = crate::io::temp_path(&$path);
            let r = (|| {
                let root = $backend::new(&tmp, size).into_drawing_area();
                draw(&root, f).map_err(err(&$path))?;
                root.present().map_err(|e| e.to_string()).map_err(err(&$path))
            })();
            if let Err(e) = r {
                let _ = std::fs::remove_file(&tmp);
                return Err(e);
            }
            crate::io::commit_temp(&tmp, &$path)
        }};
    }
    write_with!(BitMapBackend, png)?;
    write_with!(SVGBackend, svg)
}
