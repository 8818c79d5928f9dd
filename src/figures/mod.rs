//! Figures: the paper's figures and velum's own, computed from the shipped
//! cases (built in, [`crate::case::Case::preset`], so they draw from any
//! directory) and drawn with [`crate::plots`]. Each module lists the names it
//! draws; [`draw`] dispatches by name and `all` draws every one.

pub mod beam;
pub mod boundary;
pub mod channel;
pub mod criticality;
pub mod fsi;
pub mod fsi_transient;
pub mod solid;
pub mod turek_hron;

use crate::error::{Result, VelumError};
use crate::io::{OutDir, Progress};
use std::path::Path;

/// How figures are computed.
pub struct FigureOptions<'a> {
    /// No notes on stderr.
    pub quiet: bool,
    /// Channel mesh level of the FSI transient figures (figs 6-11; default 2).
    pub level: Option<u32>,
    /// `section.field=value` overrides for the cases of the FSI figures.
    pub sets: Vec<String>,
    pub progress: &'a dyn Progress,
}

type Drawer = fn(&str, &Path, &FigureOptions) -> Result<()>;

fn registry() -> Vec<(&'static [&'static str], Drawer)> {
    vec![
        (beam::FIGURES, beam::draw as Drawer),
        (solid::FIGURES, solid::draw as Drawer),
        (channel::FIGURES, channel::draw as Drawer),
        (fsi::FIGURES, fsi::draw as Drawer),
        (fsi_transient::FIGURES, fsi_transient::draw as Drawer),
        (turek_hron::FIGURES, turek_hron::draw as Drawer),
    ]
}

/// All figure names.
pub fn all_figures() -> Vec<&'static str> {
    registry().iter().flat_map(|(n, _)| n.iter().copied()).collect()
}

/// Draw one figure (or `all`) into `out`.
pub fn draw(figure: &str, out: &Path, opts: &FigureOptions) -> Result<()> {
    let dir = OutDir::create(out)?;
    let reg = registry();
    if figure == "all" {
        for (names, f) in &reg {
            for n in names.iter() {
                if !opts.quiet {
                    eprintln!("drawing {n}");
                }
                f(n, &dir.path, opts)?;
            }
        }
        return Ok(());
    }
    for (names, f) in &reg {
        if names.contains(&figure) {
            return f(figure, &dir.path, opts);
        }
    }
    Err(VelumError::case("figure", format!("unknown figure `{figure}`; known: {}, all", all_figures().join(", "))))
}

/// Points along the boundary of a nine-node element at node positions `pos`
/// (its curved Q2 edges, 6 points per edge, closed), times `scale`.
pub(crate) fn element_outline(el: &[usize; 9], pos: &[[f64; 2]], scale: f64) -> Vec<(f64, f64)> {
    let mut pts = Vec::with_capacity(25);
    for &(s0, t0, ds, dt) in &[(-1.0, -1.0, 1.0, 0.0), (1.0, -1.0, 0.0, 1.0), (1.0, 1.0, -1.0, 0.0), (-1.0, 1.0, 0.0, -1.0)] {
        for k in 0..6 {
            let a = 2.0 * k as f64 / 6.0;
            let (n, _) = crate::elements::shape::q9_shape(s0 + a * ds, t0 + a * dt);
            let mut x = [0.0; 2];
            for b in 0..9 {
                x[0] += n[b] * pos[el[b]][0];
                x[1] += n[b] * pos[el[b]][1];
            }
            pts.push((scale * x[0], scale * x[1]));
        }
    }
    pts.push(pts[0]);
    pts
}

/// The look of a field panel's axes ([`axes_panel`]): caption size, label area
/// sizes, axis descriptions and their font size (None: the default).
pub(crate) struct PanelStyle {
    pub caption: u32,
    pub x_area: u32,
    pub y_area: u32,
    pub x_desc: &'static str,
    pub y_desc: &'static str,
    pub axis_desc: Option<u32>,
}

/// A chart on x, y ranges ([`axes_panel`]).
pub(crate) type PanelResult<'a, DB> = std::result::Result<
    plotters::chart::ChartContext<
        'a,
        DB,
        plotters::coord::cartesian::Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    String,
>;

/// A panel of a field figure (both scenes' mesh and field plots): the chart on
/// [xr] x [yr] with its title, the axes drawn without grid lines.
pub(crate) fn axes_panel<'a, DB: plotters::prelude::DrawingBackend>(
    area: &'a plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xr: (f64, f64),
    yr: (f64, f64),
    st: &PanelStyle,
) -> PanelResult<'a, DB> {
    let mut chart = plotters::prelude::ChartBuilder::on(area)
        .caption(title, ("sans-serif", st.caption))
        .margin(10)
        .x_label_area_size(st.x_area)
        .y_label_area_size(st.y_area)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh().x_desc(st.x_desc).y_desc(st.y_desc).label_style(("sans-serif", 14));
    if let Some(size) = st.axis_desc {
        mesh.axis_desc_style(("sans-serif", size));
    }
    mesh.draw().map_err(|e| e.to_string())?;
    Ok(chart)
}
