//! Figures with plotters, self-contained: the bundled DejaVu Sans font is
//! registered once, so no system fonts are needed.
//!
//! Every figure is drawn twice by the same code, into a PNG and into an SVG
//! beside it ([`render`]: the drawing closure receives an [`Area`] on the
//! [`Backend`] enum, which is either plotters' bitmap or its SVG backend).
//!
//! The primitives:
//! * [`line_chart`] / [`panels`] / [`draw_into`]: 2-d line and point charts
//!   ([`Axes`], [`Series`]), legends placed where there is no data (or outside
//!   the plotting area when there is no free corner), log axes with 1, 2, 5 x
//!   10^k ticks ([`log_ticks`]), optional text notes and a colour bar;
//! * [`colorbar`]: a labelled colour bar for a [`Cmap`];
//! * [`draw_legend`], [`legend_size`], [`free_spot`], [`draw_marker`]: the
//!   legend machinery, for hand-made charts.

use crate::error::{Result, VelumError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::{BackendColor, BackendCoord, DrawingErrorKind};
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Register the bundled font (idempotent).
pub fn init_fonts() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, FONT_BYTES);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Italic, FONT_BYTES);
    });
}

// ---------------------------------------------------------------- backends

/// The drawing backend of a figure: PNG (plotters' bitmap backend) or SVG.
/// Every primitive is forwarded, so the SVG gets vector paths, polygons and text.
pub enum Backend<'a> {
    Png(BitMapBackend<'a>),
    Svg(SVGBackend<'a>),
}

/// A drawing area on a [`Backend`], in pixels from its top-left corner.
pub type Area<'a> = DrawingArea<Backend<'a>, Shift>;

/// Error of a [`Backend`] (the message of the underlying backend's error).
#[derive(Debug)]
pub struct BackendError(pub String);

impl std::fmt::Display for BackendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BackendError {}

fn conv<E: std::error::Error + Send + Sync>(e: DrawingErrorKind<E>) -> DrawingErrorKind<BackendError> {
    match e {
        DrawingErrorKind::DrawingError(e) => DrawingErrorKind::DrawingError(BackendError(e.to_string())),
        DrawingErrorKind::FontError(f) => DrawingErrorKind::FontError(f),
    }
}

macro_rules! each {
    ($s:expr, $b:ident => $e:expr) => {
        match $s {
            Backend::Png($b) => $e.map_err(conv),
            Backend::Svg($b) => $e.map_err(conv),
        }
    };
}

impl DrawingBackend for Backend<'_> {
    type ErrorType = BackendError;

    fn get_size(&self) -> (u32, u32) {
        match self {
            Backend::Png(b) => b.get_size(),
            Backend::Svg(b) => b.get_size(),
        }
    }
    fn ensure_prepared(&mut self) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.ensure_prepared())
    }
    fn present(&mut self) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.present())
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_pixel(point, color))
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_line(from, to, style))
    }
    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_rect(upper_left, bottom_right, style, fill))
    }
    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_path(path, style))
    }
    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_circle(center, radius, style, fill))
    }
    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.fill_polygon(vert, style))
    }
    fn draw_text<T: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.draw_text(text, style, pos))
    }
    fn estimate_text_size<T: plotters_backend::BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> std::result::Result<(u32, u32), DrawingErrorKind<BackendError>> {
        each!(self, b => b.estimate_text_size(text, style))
    }
    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> std::result::Result<(), DrawingErrorKind<BackendError>> {
        each!(self, b => b.blit_bitmap(pos, size, src))
    }
}

/// `e.to_string()`, for `map_err` inside drawing closures.
pub fn es<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn perr<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> VelumError + '_ {
    move |e| VelumError::Plot { what: what.to_string(), detail: e.to_string() }
}

/// The SVG written beside a PNG: the same path with extension `svg`.
pub fn svg_path(png: &Path) -> std::path::PathBuf {
    png.with_extension("svg")
}

/// Draw a figure of `size` pixels into `png` and, with the same code, into the
/// SVG beside it ([`svg_path`]). The area is filled white before `draw` runs;
/// `draw` is called once per backend.
pub fn render(png: &Path, size: (u32, u32), mut draw: impl FnMut(&Area) -> std::result::Result<(), String>) -> Result<()> {
    init_fonts();
    let what = png.display().to_string();
    // each file is drawn under a temporary name beside it and renamed when complete
    let tmp = crate::io::temp_path(png);
    let r = (|| {
        let root = Backend::Png(BitMapBackend::new(&tmp, size)).into_drawing_area();
        root.fill(&WHITE).map_err(perr(&what))?;
        draw(&root).map_err(perr(&what))?;
        root.present().map_err(perr(&what))
    })();
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    crate::io::commit_temp(&tmp, png)?;
    let svg = svg_path(png);
    let what = svg.display().to_string();
    let tmp = crate::io::temp_path(&svg);
    let r = (|| {
        let root = Backend::Svg(SVGBackend::new(&tmp, size)).into_drawing_area();
        root.fill(&WHITE).map_err(perr(&what))?;
        draw(&root).map_err(perr(&what))?;
        root.present().map_err(perr(&what))
    })();
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    crate::io::commit_temp(&tmp, &svg)
}

// ---------------------------------------------------------------- colours

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    Dashed,
    Points,
    LinePoints,
    /// A 1-pixel line (for dense traces under their markers or fits).
    Thin,
}

/// One plotted series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry; empty: not in the legend.
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Palette index, or a direct colour from [`rgb_index`].
    pub color: usize,
}

impl Series {
    pub fn line(name: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series { name: name.into(), points, style: Style::Line, color }
    }
    pub fn points(name: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series { name: name.into(), points, style: Style::Points, color }
    }
    pub fn dashed(name: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series { name: name.into(), points, style: Style::Dashed, color }
    }
}

const DIRECT: usize = 1 << 24;

/// A colour index that [`palette`] returns as this colour itself (for series
/// coloured by a value through a [`Cmap`]).
pub fn rgb_index(c: RGBColor) -> usize {
    DIRECT | ((c.0 as usize) << 16) | ((c.1 as usize) << 8) | c.2 as usize
}

/// A colour of the palette (or the colour of an [`rgb_index`]).
pub fn palette(i: usize) -> RGBColor {
    if i & DIRECT != 0 {
        return RGBColor(((i >> 16) & 255) as u8, ((i >> 8) & 255) as u8, (i & 255) as u8);
    }
    const P: [RGBColor; 10] = [
        RGBColor(0, 0, 0),
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// Colour maps on t in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmap {
    /// Viridis-like, dark blue - green - yellow.
    Viridis,
    /// Blue - grey - red.
    Heat,
    /// Blue (t = 0) - white (0.5) - red (1): signed quantities about zero.
    Diverging,
    /// Hue circle (t = 0 and 1 the same colour): phases.
    Cyclic,
}

impl Cmap {
    pub fn color(self, t: f64) -> RGBColor {
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
        match self {
            Cmap::Viridis => {
                const C: [(f64, f64, f64); 6] = [
                    (68.0, 1.0, 84.0),
                    (65.0, 68.0, 135.0),
                    (42.0, 120.0, 142.0),
                    (34.0, 168.0, 132.0),
                    (122.0, 209.0, 81.0),
                    (253.0, 231.0, 37.0),
                ];
                let x = t * (C.len() - 1) as f64;
                let i = (x.floor() as usize).min(C.len() - 2);
                let f = x - i as f64;
                let l = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
                RGBColor(l(C[i].0, C[i + 1].0), l(C[i].1, C[i + 1].1), l(C[i].2, C[i + 1].2))
            }
            Cmap::Heat => {
                let r = (255.0 * (1.5 * t).min(1.0)) as u8;
                let b = (255.0 * (1.5 * (1.0 - t)).min(1.0)) as u8;
                let g = (255.0 * (1.0 - (2.0 * t - 1.0).abs()) * 0.8) as u8;
                RGBColor(r, g, b)
            }
            Cmap::Diverging => {
                let s = 2.0 * t - 1.0;
                let (lo, mid, hi) = ([59.0, 76.0, 192.0], [245.0, 245.0, 245.0], [180.0, 4.0, 38.0]);
                let (a, b, w) = if s < 0.0 { (mid, lo, -s) } else { (mid, hi, s) };
                let c = |k: usize| (a[k] + (b[k] - a[k]) * w).round() as u8;
                RGBColor(c(0), c(1), c(2))
            }
            Cmap::Cyclic => {
                let c = HSLColor(t.fract(), 0.75, 0.45).to_rgba();
                RGBColor(c.0, c.1, c.2)
            }
        }
    }
}

// ---------------------------------------------------------------- ticks

/// Tick marks of a log axis on [lo, hi]: (labelled, light). Labelled ticks are
/// 1, 2, 5 x 10^k over up to 2.5 decades, 10^k up to 7 decades, every n-th
/// decade beyond; light ticks are the 1..9 x 10^k between.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (vec![], vec![]);
    }
    let (l0, l1) = (lo.log10(), hi.log10());
    let decades = l1 - l0;
    let (k0, k1) = (l0.floor() as i32 - 1, l1.ceil() as i32 + 1);
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let pick = |mults: &[f64], every: i32| -> Vec<f64> {
        let mut v = Vec::new();
        for k in k0..=k1 {
            if every > 1 && k.rem_euclid(every) != 0 {
                continue;
            }
            for &m in mults {
                let x = m * 10f64.powi(k);
                if inside(x) {
                    v.push(x);
                }
            }
        }
        v
    };
    let mut major = if decades <= 2.5 {
        pick(&[1.0, 2.0, 5.0], 1)
    } else if decades <= 7.0 {
        pick(&[1.0], 1)
    } else {
        pick(&[1.0], (decades / 6.0).ceil() as i32)
    };
    if major.len() < 2 {
        major = pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], 1);
    }
    let minor = if decades <= 7.0 { pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], 1) } else { pick(&[1.0], 1) };
    (major, minor)
}

/// Label of a log-axis tick (a value with one significant digit): plain
/// decimals between 1e-3 and 1e5, else 1e-4, 2e6 ...
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if (1e-3 * (1.0 - 1e-9)..1e5).contains(&a) {
        let k = a.log10().floor() as i32;
        let dec = (-k).max(0) as usize;
        // a tick such as 0.25 needs one more digit
        let s = format!("{v:.dec$}");
        let back: f64 = s.parse().unwrap_or(v);
        if (back - v).abs() > 1e-9 * a {
            format!("{v:.*}", dec + 1)
        } else {
            s
        }
    } else {
        let s = format!("{v:.0e}");
        if (s.parse::<f64>().unwrap_or(v) - v).abs() > 1e-9 * a {
            format!("{v:.1e}")
        } else {
            s
        }
    }
}

// ---------------------------------------------------------------- legend

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
}

/// What a legend entry shows before its label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Glyph {
    Line {
        color: RGBColor,
        width: u32,
        dashed: bool,
    },
    Marker {
        marker: Marker,
        color: RGBColor,
        filled: bool,
    },
    LineMarker {
        color: RGBColor,
        marker: Marker,
    },
    /// A filled colour patch.
    Patch(RGBColor),
    /// No glyph (a heading or a note).
    None,
}

/// One legend entry.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    pub label: String,
    pub glyph: Glyph,
}

impl LegendEntry {
    pub fn new(label: impl Into<String>, glyph: Glyph) -> Self {
        LegendEntry { label: label.into(), glyph }
    }
}

/// Where the legend of a chart goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPlace {
    /// A corner (or edge middle) of the plotting area with no data under it;
    /// outside to the right if there is none.
    #[default]
    Auto,
    /// Outside the plotting area, to the right.
    Outside,
    /// No legend.
    Hidden,
}

const LEGEND_FONT: u32 = 13;
const GLYPH_W: i32 = 28;

/// Draw a marker of half-size `s` centred at pixel `at` (absolute pixels of `area`'s backend).
pub fn draw_marker(area: &Area, at: (i32, i32), m: Marker, s: i32, color: RGBColor, filled: bool) -> std::result::Result<(), String> {
    let style = if filled { color.filled() } else { color.stroke_width(2) };
    let (x, y) = at;
    let screen = area.use_screen_coord();
    match m {
        Marker::Circle => screen.draw(&Circle::new(at, s as u32, style)).map_err(es),
        Marker::Square => screen.draw(&Rectangle::new([(x - s, y - s), (x + s, y + s)], style)).map_err(es),
        Marker::Triangle | Marker::Diamond => {
            let s = s + 1;
            let pts: Vec<(i32, i32)> = if m == Marker::Triangle {
                vec![(x, y - s), (x + s, y + s * 2 / 3), (x - s, y + s * 2 / 3)]
            } else {
                vec![(x, y - s), (x + s, y), (x, y + s), (x - s, y)]
            };
            if filled {
                screen.draw(&Polygon::new(pts, style)).map_err(es)
            } else {
                let mut p = pts.clone();
                p.push(pts[0]);
                screen.draw(&PathElement::new(p, style)).map_err(es)
            }
        }
        Marker::Cross => screen.draw(&Cross::new(at, s, color.stroke_width(2))).map_err(es),
    }
}

fn draw_glyph(area: &Area, g: &Glyph, x: i32, y: i32) -> std::result::Result<(), String> {
    let screen = area.use_screen_coord();
    let mid = x + GLYPH_W / 2;
    match *g {
        Glyph::Line { color, width, dashed } => {
            if dashed {
                for k in 0..3 {
                    let a = x + 2 + 9 * k;
                    screen.draw(&PathElement::new(vec![(a, y), (a + 6, y)], color.stroke_width(width))).map_err(es)?;
                }
                Ok(())
            } else {
                screen.draw(&PathElement::new(vec![(x + 2, y), (x + GLYPH_W - 2, y)], color.stroke_width(width))).map_err(es)
            }
        }
        Glyph::Marker { marker, color, filled } => draw_marker(area, (mid, y), marker, 4, color, filled),
        Glyph::LineMarker { color, marker } => {
            screen.draw(&PathElement::new(vec![(x + 2, y), (x + GLYPH_W - 2, y)], color.stroke_width(2))).map_err(es)?;
            draw_marker(area, (mid, y), marker, 3, color, true)
        }
        Glyph::Patch(c) => screen.draw(&Rectangle::new([(x + 4, y - 6), (x + GLYPH_W - 4, y + 6)], c.filled())).map_err(es),
        Glyph::None => Ok(()),
    }
}

/// Pixel size (w, h) of a legend box.
pub fn legend_size(area: &Area, entries: &[LegendEntry]) -> (i32, i32) {
    init_fonts();
    let font = TextStyle::from(("sans-serif", LEGEND_FONT).into_font());
    let mut w = 0;
    for e in entries {
        let (tw, _) = area.estimate_text_size(&e.label, &font).unwrap_or((7 * e.label.len() as u32, 13));
        let gw = if e.glyph == Glyph::None { 0 } else { GLYPH_W + 6 };
        w = w.max(tw as i32 + gw);
    }
    (w + 16, entries.len() as i32 * row_h() + 10)
}

fn row_h() -> i32 {
    LEGEND_FONT as i32 + 5
}

/// Draw a legend box with its top-left corner at pixel `at` (absolute pixels).
pub fn draw_legend(area: &Area, at: (i32, i32), entries: &[LegendEntry]) -> std::result::Result<(), String> {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, h) = legend_size(area, entries);
    let screen = area.use_screen_coord();
    screen.draw(&Rectangle::new([at, (at.0 + w, at.1 + h)], WHITE.mix(0.9).filled())).map_err(es)?;
    screen.draw(&Rectangle::new([at, (at.0 + w, at.1 + h)], RGBColor(90, 90, 90).stroke_width(1))).map_err(es)?;
    let font = TextStyle::from(("sans-serif", LEGEND_FONT).into_font());
    for (k, e) in entries.iter().enumerate() {
        let y = at.1 + 5 + k as i32 * row_h() + row_h() / 2;
        let mut x = at.0 + 8;
        if e.glyph != Glyph::None {
            draw_glyph(area, &e.glyph, x, y)?;
            x += GLYPH_W + 6;
        }
        let style = font.clone().pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
        screen.draw(&Text::new(e.label.clone(), (x, y), style)).map_err(es)?;
    }
    Ok(())
}

/// Pixel rectangle [x0, x1) x [y0, y1).
pub type PixelBox = ((i32, i32), (i32, i32));

/// A place for a box of `size` inside the plotting area `plot` (absolute
/// pixels) that covers none of the `data` pixels: the corners first (upper
/// right, upper left, lower right, lower left), then the edge middles.
pub fn free_spot(plot: PixelBox, data: &[(i32, i32)], size: (i32, i32)) -> Option<(i32, i32)> {
    let ((x0, y0), (x1, y1)) = plot;
    let inset = 8;
    let (w, h) = size;
    if w + 2 * inset > x1 - x0 || h + 2 * inset > y1 - y0 {
        return None;
    }
    let (l, r, t, b) = (x0 + inset, x1 - inset - w, y0 + inset, y1 - inset - h);
    let (cx, cy) = ((x0 + x1 - w) / 2, (y0 + y1 - h) / 2);
    let cands = [(r, t), (l, t), (r, b), (l, b), (cx, t), (cx, b), (r, cy), (l, cy)];
    let pad = 5;
    cands.into_iter().find(|&(x, y)| !data.iter().any(|&(px, py)| px >= x - pad && px <= x + w + pad && py >= y - pad && py <= y + h + pad))
}

/// Pixels along a polyline (every 3 pixels) for [`free_spot`].
pub fn sample_polyline(pts: &[(i32, i32)], out: &mut Vec<(i32, i32)>) {
    if pts.len() == 1 {
        out.push(pts[0]);
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 3).clamp(1, 2000);
        for k in 0..=d {
            let f = k as f64 / d as f64;
            out.push(((a.0 as f64 + f * (b.0 - a.0) as f64).round() as i32, (a.1 as f64 + f * (b.1 - a.1) as f64).round() as i32));
        }
    }
}

// ---------------------------------------------------------------- colour bar

/// A colour bar of a chart: the value range, its label (quantity and unit) and the map.
#[derive(Debug, Clone)]
pub struct Colorbar {
    pub range: (f64, f64),
    pub label: String,
    pub cmap: Cmap,
}

/// Draw a colour bar filling `area` (vertical: labels on the left, the label
/// as a caption on top; horizontal: ticks below, the label beneath them).
pub fn colorbar(area: &Area, cb: &Colorbar, vertical: bool) -> std::result::Result<(), String> {
    let (lo, hi) = if cb.range.1 > cb.range.0 { cb.range } else { (cb.range.0 - 1.0, cb.range.0 + 1.0) };
    let span = hi - lo;
    let nb = 128;
    let nl = 7;
    let step = lin_step(span, nl);
    let dec = ((-(step.log10() + 1e-9).floor()).max(0.0) as usize).min(10);
    let fmt = |v: &f64| {
        if v.abs() < 1e-9 * step {
            "0".to_string()
        } else if step < 1e-3 || v.abs() >= 1e5 {
            format!("{v:.1e}")
        } else {
            format!("{v:.dec$}")
        }
    };
    if vertical {
        let mut ch = ChartBuilder::on(area)
            .caption(&cb.label, ("sans-serif", 14))
            .margin_top(6)
            .margin_bottom(12)
            .margin_right(8)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(es)?;
        ch.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(nl)
            .y_label_formatter(&fmt)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(es)?;
        ch.draw_series((0..nb).map(|i| {
            let a = lo + span * i as f64 / nb as f64;
            let b = lo + span * (i + 1) as f64 / nb as f64;
            Rectangle::new([(0.0, a), (1.0, b)], cb.cmap.color((i as f64 + 0.5) / nb as f64).filled())
        }))
        .map_err(es)?;
    } else {
        let mut ch = ChartBuilder::on(area)
            .margin_left(8)
            .margin_right(16)
            .margin_bottom(2)
            .x_label_area_size(38)
            .build_cartesian_2d(lo..hi, 0.0..1.0)
            .map_err(es)?;
        ch.configure_mesh()
            .disable_mesh()
            .disable_y_axis()
            .x_labels(nl)
            .x_label_formatter(&fmt)
            .x_desc(cb.label.as_str())
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(es)?;
        ch.draw_series((0..nb).map(|i| {
            let a = lo + span * i as f64 / nb as f64;
            let b = lo + span * (i + 1) as f64 / nb as f64;
            Rectangle::new([(a, 0.0), (b, 1.0)], cb.cmap.color((i as f64 + 0.5) / nb as f64).filled())
        }))
        .map_err(es)?;
    }
    Ok(())
}

// ---------------------------------------------------------------- line charts

/// A text note at a data point (drawn `offset` pixels right/up of it).
#[derive(Debug, Clone)]
pub struct Note {
    pub at: (f64, f64),
    pub text: String,
    pub color: usize,
    pub offset: (i32, i32),
}

impl Note {
    pub fn new(at: (f64, f64), text: impl Into<String>, color: usize) -> Self {
        Note { at, text: text.into(), color, offset: (6, 6) }
    }
}

/// Axis options of a chart.
#[derive(Debug, Clone)]
pub struct Axes {
    pub title: String,
    pub xlabel: String,
    pub ylabel: String,
    pub xrange: Option<(f64, f64)>,
    pub yrange: Option<(f64, f64)>,
    pub logy: bool,
    pub logx: bool,
    pub legend: LegendPlace,
    /// Entries added after those of the named series.
    pub extra_legend: Vec<LegendEntry>,
    pub notes: Vec<Note>,
    /// A vertical colour bar right of the chart (series coloured through it use [`rgb_index`]).
    pub colorbar: Option<Colorbar>,
}

impl Axes {
    pub fn new(title: &str, xlabel: &str, ylabel: &str) -> Self {
        Axes {
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            xrange: None,
            yrange: None,
            logy: false,
            logx: false,
            legend: LegendPlace::Auto,
            extra_legend: Vec::new(),
            notes: Vec::new(),
            colorbar: None,
        }
    }
}

fn bounds(series: &[Series], ax: &Axes) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            if ax.logy && y <= 0.0 {
                continue;
            }
            if ax.logx && x <= 0.0 {
                continue;
            }
            xr = (xr.0.min(x), xr.1.max(x));
            yr = (yr.0.min(y), yr.1.max(y));
        }
    }
    if !xr.0.is_finite() {
        xr = if ax.logx { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if !yr.0.is_finite() {
        yr = if ax.logy { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    let pad = |r: (f64, f64), log: bool| {
        if log {
            return (r.0 / 1.5, r.1 * 1.5);
        }
        let d = (r.1 - r.0).abs().max(1e-12 * (r.0.abs() + r.1.abs()).max(1e-300));
        (r.0 - 0.05 * d, r.1 + 0.05 * d)
    };
    (ax.xrange.unwrap_or(pad(xr, ax.logx)), ax.yrange.unwrap_or(pad(yr, ax.logy)))
}

/// Draw a 2-d line/point chart into a PNG file and the SVG beside it.
pub fn line_chart(path: &Path, ax: &Axes, series: &[Series], size: (u32, u32)) -> Result<()> {
    render(path, size, |root| draw_into(root, ax, series))
}

fn glyph_of(s: &Series) -> Glyph {
    let color = palette(s.color);
    match s.style {
        Style::Line => Glyph::Line { color, width: 2, dashed: false },
        Style::Thin => Glyph::Line { color, width: 2, dashed: false },
        Style::Dashed => Glyph::Line { color, width: 2, dashed: true },
        Style::Points => Glyph::Marker { marker: Marker::Circle, color, filled: true },
        Style::LinePoints => Glyph::LineMarker { color, marker: Marker::Circle },
    }
}

/// The legend entries of named series (one per distinct name and glyph) and the axes' extras.
pub fn legend_entries(ax: &Axes, series: &[Series]) -> Vec<LegendEntry> {
    let mut v: Vec<LegendEntry> = Vec::new();
    for s in series.iter().filter(|s| !s.name.is_empty()) {
        let g = glyph_of(s);
        if !v.iter().any(|e| e.label == s.name && e.glyph == g) {
            v.push(LegendEntry::new(s.name.clone(), g));
        }
    }
    v.extend(ax.extra_legend.iter().cloned());
    v
}

const CAPTION: u32 = 20;
const MARGIN: u32 = 12;
const XLAB: u32 = 48;
const YLAB: u32 = 76;

fn builder<'a, 'b>(area: &'a Area<'b>, ax: &Axes) -> ChartBuilder<'a, 'b, Backend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.caption(&ax.title, ("sans-serif", CAPTION)).margin(MARGIN).x_label_area_size(XLAB).y_label_area_size(YLAB);
    b
}

/// Plotting-area pixels (absolute) of a chart with `ax`'s caption built on `area`.
fn plot_box(area: &Area, ax: &Axes) -> std::result::Result<PixelBox, String> {
    let (w, h) = area.dim_in_pixel();
    let mut buf = vec![0u8; (w.max(1) * h.max(1) * 3) as usize];
    let (bx, by) = area.get_base_pixel();
    let r = {
        let tmp = Backend::Png(BitMapBackend::with_buffer(&mut buf, (w.max(1), h.max(1)))).into_drawing_area();
        let ch = builder(&tmp, ax).build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(es)?;
        ch.plotting_area().get_pixel_range()
    };
    Ok(((r.0.start + bx, r.1.start + by), (r.0.end + bx, r.1.end + by)))
}

/// Map data to absolute pixels of a plotting area.
fn mapper(pb: PixelBox, xr: (f64, f64), yr: (f64, f64), logx: bool, logy: bool) -> impl Fn(f64, f64) -> Option<(i32, i32)> {
    let f = move |v: f64, r: (f64, f64), log: bool| if log { (v.ln() - r.0.ln()) / (r.1.ln() - r.0.ln()) } else { (v - r.0) / (r.1 - r.0) };
    move |x, y| {
        let (fx, fy) = (f(x, xr, logx), f(y, yr, logy));
        if !(fx.is_finite() && fy.is_finite() && (-0.01..=1.01).contains(&fx) && (-0.01..=1.01).contains(&fy)) {
            return None;
        }
        let ((x0, y0), (x1, y1)) = pb;
        Some(((x0 as f64 + fx * (x1 - x0) as f64).round() as i32, (y1 as f64 - fy * (y1 - y0) as f64).round() as i32))
    }
}

/// Draw a chart into an existing drawing area (for multi-panel figures).
pub fn draw_into(area: &Area, ax: &Axes, series: &[Series]) -> std::result::Result<(), String> {
    init_fonts();
    let (xr, yr) = bounds(series, ax);
    let usable = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!ax.logy || p.1 > 0.0) && (!ax.logx || p.0 > 0.0);
    // colour bar strip
    let (w, _) = area.dim_in_pixel();
    let (chart_area, bar_area) = if let Some(cb) = &ax.colorbar {
        let font = TextStyle::from(("sans-serif", 14).into_font());
        let tw = area.estimate_text_size(&cb.label, &font).map(|s| s.0).unwrap_or(100);
        let (a, b) = area.split_horizontally(w.saturating_sub((tw + 20).max(110)));
        (a, Some(b))
    } else {
        (area.clone(), None)
    };
    // legend: where the data is not
    let entries = if ax.legend == LegendPlace::Hidden { Vec::new() } else { legend_entries(ax, series) };
    let lsize = legend_size(&chart_area, &entries);
    let mut outside = ax.legend == LegendPlace::Outside;
    let mut spot = None;
    if !entries.is_empty() && !outside {
        let pb = plot_box(&chart_area, ax)?;
        let map = mapper(pb, xr, yr, ax.logx, ax.logy);
        let mut px = Vec::new();
        for s in series {
            let pts: Vec<(i32, i32)> = s.points.iter().filter(|p| usable(p)).filter_map(|p| map(p.0, p.1)).collect();
            match s.style {
                Style::Points => px.extend(pts),
                _ => sample_polyline(&pts, &mut px),
            }
        }
        px.extend(ax.notes.iter().filter_map(|n| map(n.at.0, n.at.1)));
        spot = free_spot(pb, &px, lsize);
        outside = spot.is_none();
    }
    let (plot_area, legend_area) = if outside && !entries.is_empty() {
        let (cw, _) = chart_area.dim_in_pixel();
        let (a, b) = chart_area.split_horizontally(cw.saturating_sub(lsize.0 as u32 + 14));
        (a, Some(b))
    } else {
        (chart_area.clone(), None)
    };
    let (xmaj, xmin) = log_ticks(xr.0, xr.1);
    let (ymaj, ymin) = log_ticks(yr.0, yr.1);
    let mut b = builder(&plot_area, ax);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(ax.xlabel.as_str())
                .y_desc(ax.ylabel.as_str())
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .x_label_formatter(&|v: &f64| if ax.logx { tick_label(*v) } else { lin_label(*v, xr) })
                .y_label_formatter(&|v: &f64| if ax.logy { tick_label(*v) } else { lin_label(*v, yr) })
                .bold_line_style(RGBColor(200, 200, 200))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(es)?;
            for s in series {
                let col = palette(s.color);
                let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(usable).collect();
                if pts.is_empty() {
                    continue;
                }
                match s.style {
                    Style::Line | Style::LinePoints | Style::Thin => {
                        let wdt = if s.style == Style::Thin { 1 } else { 2 };
                        chart.draw_series(LineSeries::new(pts.clone(), col.stroke_width(wdt))).map_err(es)?;
                        if s.style == Style::LinePoints {
                            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled()))).map_err(es)?;
                        }
                    }
                    Style::Dashed => {
                        chart.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, col.stroke_width(2))).map_err(es)?;
                    }
                    Style::Points => {
                        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled()))).map_err(es)?;
                    }
                }
            }
            for n in &ax.notes {
                if !usable(&n.at) {
                    continue;
                }
                let (x, y) = chart.backend_coord(&n.at);
                let style = ("sans-serif", 13).into_font().color(&palette(n.color));
                plot_area.use_screen_coord().draw(&Text::new(n.text.clone(), (x + n.offset.0, y - n.offset.1 - 13), style)).map_err(es)?;
            }
            let pr = chart.plotting_area().get_pixel_range();
            ((pr.0.start, pr.1.start), (pr.0.end, pr.1.end))
        }};
    }
    let pb: PixelBox = match (ax.logx, ax.logy) {
        (false, true) => {
            body!(b.build_cartesian_2d(xr.0..xr.1, (yr.0..yr.1).log_scale().with_key_points(ymaj).with_light_points(ymin)).map_err(es)?)
        }
        (true, false) => {
            body!(b.build_cartesian_2d((xr.0..xr.1).log_scale().with_key_points(xmaj).with_light_points(xmin), yr.0..yr.1).map_err(es)?)
        }
        (true, true) => body!(b
            .build_cartesian_2d(
                (xr.0..xr.1).log_scale().with_key_points(xmaj).with_light_points(xmin),
                (yr.0..yr.1).log_scale().with_key_points(ymaj).with_light_points(ymin)
            )
            .map_err(es)?),
        (false, false) => body!(b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(es)?),
    };
    if !entries.is_empty() {
        match (&legend_area, spot) {
            (Some(la), _) => {
                let (bx, _) = la.get_base_pixel();
                draw_legend(la, (bx + 4, pb.0 .1), &entries)?;
            }
            (None, Some(at)) => draw_legend(&plot_area, at, &entries)?,
            (None, None) => {}
        }
    }
    if let (Some(ba), Some(cb)) = (&bar_area, &ax.colorbar) {
        let (_, h) = ba.dim_in_pixel();
        let (bx, by) = ba.get_base_pixel();
        // align the bar with the plotting area
        let top = (pb.0 .1 - by - 24).max(0) as u32;
        let bottom = (by + h as i32 - pb.1 .1).max(0) as u32;
        let (_, rest) = ba.split_vertically(top);
        let (bar, _) = rest.split_vertically(h.saturating_sub(top + bottom).max(20) + 36);
        let _ = bx;
        colorbar(&bar, cb, true)?;
    }
    Ok(())
}

/// Step of plotters' linear key points on a range of `span` with at most
/// `max` points: 1, 2 or 5 x 10^k (its algorithm, up to the alignment of the ends).
fn lin_step(span: f64, max: usize) -> f64 {
    let mut scale = 10f64.powf(span.log10().floor());
    if 1 + (span / scale).floor() as usize > max {
        scale *= 10.0;
    }
    'outer: for _ in 0..40 {
        let old = scale;
        for nxt in [2.0, 5.0, 10.0] {
            if (1.0 + span / old * nxt).round() as usize > max {
                break 'outer;
            }
            scale = old / nxt;
        }
    }
    scale
}

/// Label of a linear-axis tick: the decimals of the axis' tick step, and no "-0".
pub fn lin_label(v: f64, r: (f64, f64)) -> String {
    let span = (r.1 - r.0).abs();
    if !(span > 0.0) || !v.is_finite() {
        return format!("{v}");
    }
    // plotters may place up to about twice as many ticks as 11 steps would
    // give (0.5 where 1 was expected: labels "-1, -1, -2" before), so take
    // the decimals of a finer step and drop the trailing zeros
    let step = lin_step(span, 11);
    let fine = lin_step(span, 40);
    let dec = ((-(fine.log10() + 1e-9).floor()).max(0.0) as usize).min(10);
    if v.abs() < 1e-9 * step {
        return if step < 1.0 { "0.0".into() } else { "0".into() };
    }
    if v.abs() >= 1e6 || step < 1e-5 {
        return format!("{v:.2e}");
    }
    let t = format!("{v:.dec$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// Several panels side by side / stacked into one PNG and the SVG beside it.
pub fn panels(path: &Path, grid: (usize, usize), size: (u32, u32), charts: &[(Axes, Vec<Series>)]) -> Result<()> {
    render(path, size, |root| {
        let areas = root.split_evenly(grid);
        for (a, (ax, s)) in areas.iter().zip(charts) {
            draw_into(a, ax, s)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_are_one_two_five_and_labels_are_plain() {
        let (maj, min) = log_ticks(3.0, 600.0);
        assert_eq!(maj, vec![5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]);
        assert!(min.contains(&400.0) && min.contains(&3.0));
        let labels: Vec<String> = maj.iter().map(|&v| tick_label(v)).collect();
        assert_eq!(labels, ["5", "10", "20", "50", "100", "200", "500"]);
        let (maj, _) = log_ticks(2e-5, 0.3);
        assert_eq!(maj.len(), 4); // 1e-4 .. 0.1
        assert_eq!(tick_label(1e-4), "1e-4");
        assert_eq!(tick_label(0.02), "0.02");
        assert_eq!(tick_label(0.001), "0.001");
        // a narrow range still gets two labelled ticks
        let (maj, _) = log_ticks(0.03, 0.045);
        assert_eq!(maj, vec![0.03, 0.04]);
        assert_eq!(lin_label(-1e-17, (-1.0, 1.0)), "0.0");
        assert_eq!(lin_label(25.0, (0.0, 30.0)), "25");
        assert_eq!(lin_label(0.4, (-0.1, 1.1)), "0.4");
        assert_eq!(lin_label(-1.5, (-5.3, 0.3)), "-1.5");
        assert_eq!(lin_label(-2.0, (-5.3, 0.3)), "-2");
        assert_eq!(lin_label(0.25, (-0.1, 1.1)), "0.25");
    }

    #[test]
    fn free_spot_avoids_data() {
        let plot = ((0, 0), (400, 300));
        // data in the upper right: the legend goes upper left
        let data: Vec<(i32, i32)> = (300..400).map(|x| (x, 20)).collect();
        assert_eq!(free_spot(plot, &data, (100, 50)), Some((8, 8)));
        // data everywhere: none
        let all: Vec<(i32, i32)> = (0..400).step_by(4).flat_map(|x| (0..300).step_by(4).map(move |y| (x, y))).collect();
        assert_eq!(free_spot(plot, &all, (100, 50)), None);
    }

    #[test]
    fn rgb_index_round_trips() {
        let c = RGBColor(12, 200, 7);
        assert_eq!(palette(rgb_index(c)), c);
        assert_eq!(palette(1), RGBColor(31, 119, 180));
    }
}
