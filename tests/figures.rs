//! Every figure function writes a PNG and the SVG beside it (the same drawing
//! code on plotters' bitmap and SVG backends). The cheap registry figures are
//! computed; the FSI figures whose computations take minutes are drawn from
//! small synthetic results (the drawing code is what is tested here), and the
//! speed-accuracy chart from the committed points. To look at them:
//!
//!   VELUM_TEST_FIG_DIR=/tmp/figs cargo test --release --test figures

use std::path::{Path, PathBuf};
use velum::case::TimeScheme;
use velum::io::{OutDir, Silent};
use velum::plots::{line_chart, panels, Axes, Cmap, Colorbar, Note, Series, Style};
use velum::solvers::eigen::EigenPair;
use velum::solvers::normal_form::Criticality;
use velum::solvers::track::{Branch, ModePoint, TrackResult};
use velum::studies::boundary::{Boundary, BoundaryPoint, Method, ParamField, PointStatus, Shard};
use velum::studies::fsi::{FsiEigen, FsiPair, FsiTrack, PairLabel, ShiftSummary, Stability};
use velum::studies::validation::{CrossRow, CrossValidation};

/// Output directory of a test: under $VELUM_TEST_FIG_DIR if set (kept, to look
/// at the figures), else a temporary one (removed by [`done`]).
fn tmp(tag: &str) -> PathBuf {
    let d = match std::env::var_os("VELUM_TEST_FIG_DIR") {
        Some(root) => PathBuf::from(root).join(tag),
        None => std::env::temp_dir().join(format!("velum-figures-{tag}-{}", std::process::id())),
    };
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn done(d: &Path) {
    if std::env::var_os("VELUM_TEST_FIG_DIR").is_none() {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The PNG is a PNG, the SVG beside it an SVG with text and paths, both of some size.
fn assert_png_and_svg(png: &Path) {
    let bytes = std::fs::read(png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert!(bytes.len() > 5_000 && bytes.starts_with(b"\x89PNG"), "{} is not a PNG", png.display());
    let svg = png.with_extension("svg");
    let text = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{} is not a whole SVG", svg.display());
    assert!(
        text.contains("<text") && (text.contains("<polyline") || text.contains("<path") || text.contains("<line")),
        "{}",
        svg.display()
    );
}

#[test]
fn cheap_registry_figures_write_png_and_svg() {
    let d = tmp("registry");
    let opts = velum::figures::FigureOptions { quiet: true, level: None, sets: vec![], progress: &Silent };
    for (name, files) in [
        ("mesh_thick", &["mesh_thick.png"][..]),
        ("mesh_slit", &["mesh_slit.png"][..]),
        ("fig2_static_shapes", &["fig2_static_shapes.png"][..]),
        ("fig5a", &["fig5a_stress.png"][..]),
    ] {
        velum::figures::draw(name, &d, &opts).unwrap();
        for f in files {
            assert_png_and_svg(&d.join(f));
        }
    }
    done(&d);
}

#[test]
fn plot_primitives_write_png_and_svg_with_log_axes_legends_and_colour_bars() {
    let d = tmp("primitives");
    let pts: Vec<(f64, f64)> = (1..200).map(|i| (i as f64, 1e-4 * (i as f64).powf(1.5))).collect();
    let mut ax = Axes::new("log-log", "x (s)", "y (1)");
    ax.logx = true;
    ax.logy = true;
    ax.notes.push(Note::new((10.0, 0.003), "a note", 2));
    line_chart(
        &d.join("loglog.png"),
        &ax,
        &[Series::line("y = x^1.5", pts.clone(), 1), Series::points("points", pts[..9].to_vec(), 2)],
        (700, 450),
    )
    .unwrap();
    assert_png_and_svg(&d.join("loglog.png"));
    let mut ax2 = Axes::new("coloured by a value", "x / H", "y / H");
    ax2.colorbar = Some(Colorbar { range: (0.0, 2.0), label: "t (H/U)".into(), cmap: Cmap::Cyclic });
    let ser: Vec<Series> = (0..6)
        .map(|k| Series {
            name: String::new(),
            points: (0..50).map(|i| (i as f64 / 49.0, (k as f64 + i as f64 / 10.0).sin())).collect(),
            style: Style::Line,
            color: velum::plots::rgb_index(Cmap::Cyclic.color(k as f64 / 6.0)),
        })
        .collect();
    panels(&d.join("panels.png"), (1, 2), (1000, 400), &[(ax2, ser), (Axes::new("empty", "x", "y"), vec![])]).unwrap();
    assert_png_and_svg(&d.join("panels.png"));
    done(&d);
}

fn point(p: f64, re: f64, im: f64) -> ModePoint {
    ModePoint { p, re, im, residual_rel: 1e-12, converged: true, overlap: 1.0 }
}

fn branch(id: usize, k: usize, pts: Vec<ModePoint>) -> Branch {
    Branch { id, label: format!("structure mode {k}"), points: pts, vector: vec![], vectors: vec![] }
}

#[test]
fn fsi_loci_and_sigma_omega_write_png_and_svg() {
    let d = tmp("loci");
    let res: Vec<f64> = vec![6.0, 12.0, 18.0, 24.0, 30.0];
    let b2: Vec<ModePoint> = res.iter().map(|&r| point(r, -0.9 + 0.035 * (r - 6.0), 9.6 - 0.25 * (r - 6.0))).collect();
    let b3: Vec<ModePoint> = res.iter().map(|&r| point(r, -1.0 + 0.03 * (r - 6.0), 29.0 - (r - 6.0))).collect();
    let track = TrackResult {
        branches: vec![branch(0, 2, b2), branch(1, 3, b3)],
        onset: None,
        eigen_solves: 10,
        base_newton_iterations: 0,
        continuation_halvings: 0,
        seconds_base: 0.0,
        seconds_eigen: 0.0,
        warnings: vec![],
        onset_vector: vec![],
        onset_left: vec![],
        onset_state: vec![],
    };
    let t = FsiTrack { re_values: res, track, initial_scan: vec![], total_seconds: 0.0, unknowns: 0, criticality: None };
    let case = velum::case::Case::preset_with("fsi_beam1d", &["mesh.level=1".to_string()]).unwrap();
    let m = velum::models::fsi::Fsi::from_case(&case).unwrap();
    let out = OutDir::create(&d).unwrap();
    velum::figures::fsi::loci_figures_tagged(&t, &m, &out, "synthetic", "syn").unwrap();
    assert_png_and_svg(&d.join("loci_syn.png"));
    assert_png_and_svg(&d.join("sigma_omega_syn.png"));
    done(&d);
}

fn cross_row(re: f64, scheme: TimeScheme, sigma: f64, omega: f64, label: &str) -> CrossRow {
    CrossRow {
        re_number: re,
        scheme,
        dt: 0.01,
        eigen_sigma: sigma,
        eigen_omega: omega,
        eigen_label: label.into(),
        transient_sigma: Some(sigma * 1.01),
        transient_omega: Some(omega * 0.99),
        fit_quality: Some(1.0),
        trustworthy: true,
        reasons: vec![],
        relative_difference: Some(1e-3),
        seconds: 1.0,
    }
}

#[test]
fn cross_validation_and_boundary_figures_write_png_and_svg() {
    let d = tmp("validation");
    let mut rows = Vec::new();
    for (re, s, w, l) in [
        (2.52, -2.36, 144.3, "structure mode 4"),
        (12.0, -0.277, 4.92, "structure mode 2"),
        (16.0, -0.085, 3.79, "structure mode 2"),
        (22.0, 0.072, 2.92, "structure mode 2"),
        (25.2, 0.12, 2.64, "structure mode 2"),
    ] {
        rows.push(cross_row(re, TimeScheme::Midpoint, s, w, l));
        rows.push(cross_row(re, TimeScheme::Bdf2, s, w, l));
    }
    let cv = CrossValidation {
        rows,
        eigen_onset: Some(19.5),
        transient_onset: Some(19.5),
        transient_onset_bdf2: Some(20.0),
        amplitude_ratio_onset: None,
        amplitude_ratio_run_length: None,
    };
    velum::figures::fsi::cross_validation_figure(&cv, &d.join("cv.png"), "synthetic").unwrap();
    assert_png_and_svg(&d.join("cv.png"));
    // the boundary figure of `velum boundary`: two critical branches, a corner, a failed point
    let values: Vec<f64> = (0..9).map(|k| 84.2 * 2f64.powf(k as f64 / 2.0 - 2.0)).collect();
    let points: Vec<BoundaryPoint> = values
        .iter()
        .enumerate()
        .map(|(k, &v)| BoundaryPoint {
            index: k,
            value: v,
            status: if k == 8 { PointStatus::Failed } else { PointStatus::Ok },
            method: if k == 4 { Method::Sweep } else { Method::Continuation },
            re_c: (k != 8).then(|| 90.0 / (1.0 + k as f64)),
            omega_c: (k != 8).then_some(3.0),
            branch: (k != 8).then(|| if k == 0 { "structure mode 3".to_string() } else { "structure mode 2".to_string() }),
            shape_mode: Some(2),
            converged: k != 8,
            corner: (k == 0).then(|| "structure mode 2 -> structure mode 3".to_string()),
            predicted_re_c: None,
            last_update_rel: None,
            eigen_solves: 2,
            newton_iterates: 2,
            seconds: 1.0,
            unknowns: 100,
            others: vec![],
            segment: 0,
            previous: vec![],
            threads: 1,
            warnings: vec![],
            error: (k == 8).then(|| "synthetic failure".to_string()),
            criticality: (k != 8).then_some(if k < 4 { Criticality::Supercritical } else { Criticality::Subcritical }),
            l1: (k != 8).then_some(if k < 4 { -0.1 } else { 0.2 }),
            c1_tip: None,
            mode: None,
        })
        .collect();
    let b = Boundary {
        params: vec![ParamField { field: "fsi.density_ratio".into(), integer: false, base: Some(84.2) }],
        values,
        chain: 0,
        shard: Shard::ALL,
        segments: vec![],
        points,
        resumed: 0,
    };
    let fig = velum::figures::boundary::BoundaryFigure::re_c(&b, "synthetic".into(), "fsi.density_ratio".into(), true, Some(84.2));
    velum::figures::boundary::boundary_figure(&fig, &d, "sb").unwrap();
    let svg = std::fs::read_to_string(d.join("sb.svg")).unwrap();
    assert!(svg.contains("critical branch changes") && svg.contains("failed / no onset"), "legend entries missing");
    assert_png_and_svg(&d.join("sb.png"));
    done(&d);
}

fn pair(re: f64, im: f64, share: f64, label: PairLabel) -> FsiPair {
    FsiPair {
        pair: EigenPair { re, im, residual: 1e-12, residual_rel: 1e-14, converged: true, shift: [0.0, 3.0], vector: vec![] },
        structure_share: share,
        invacuo_mode: None,
        omega_over_invacuo: None,
        shape_mode: None,
        shape_overlap: None,
        label,
        stability: if re > 1e-9 {
            Stability::Unstable
        } else if re < -1e-9 {
            Stability::Stable
        } else {
            Stability::Neutral
        },
        neutral_tolerance: 1e-9,
    }
}

#[test]
fn spectrum_figure_writes_png_and_svg() {
    let d = tmp("spectrum");
    let mut ev = vec![pair(0.12, 2.64, 0.6, PairLabel::Structure(2)), pair(0.12, -2.64, 0.6, PairLabel::Structure(2))];
    ev.push(pair(-0.3, 15.0, 0.3, PairLabel::Structure(3)));
    for k in 0..12 {
        ev.push(pair(-1.0 - 0.3 * k as f64, 0.5 * k as f64, 1e-6, PairLabel::Fluid));
    }
    let per_shift = vec![
        ShiftSummary { shift: [0.0, 3.0], found: 6, converged: 6, radius: 2.5, lu_seconds: 0.0, arnoldi_seconds: 0.0 },
        ShiftSummary { shift: [0.0, 15.0], found: 6, converged: 6, radius: 4.0, lu_seconds: 0.0, arnoldi_seconds: 0.0 },
    ];
    let e = FsiEigen {
        re_number: 25.2,
        eigenvalues: ev,
        shifts: vec![[0.0, 3.0], [0.0, 15.0]],
        per_shift,
        leading: None,
        flutter: None,
        assembly_seconds: 0.0,
        eigen_seconds: 0.0,
    };
    velum::figures::fsi::spectrum_figure(&e, &d.join("spectrum.png"), "synthetic spectrum").unwrap();
    assert_png_and_svg(&d.join("spectrum.png"));
    done(&d);
}

#[test]
fn speed_accuracy_chart_redraws_from_the_committed_points() {
    let d = tmp("speed");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("figures/speed_accuracy_points.jsonl");
    let points: Vec<velum::bench::speed_accuracy::Point> =
        std::fs::read_to_string(src).unwrap().lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
    assert!(points.len() > 20);
    velum::bench::speed_accuracy::write_outputs(&points, &OutDir::create(&d).unwrap(), true).unwrap();
    assert_png_and_svg(&d.join("speed_accuracy.png"));
    // the committed study: both models' onset references by Richardson over three levels, and
    // the multilevel route on the chart with its own estimate beside the actual error
    use velum::bench::speed_accuracy::{chart_rows, references, BenchModel, Method};
    let refs: Vec<_> = [BenchModel::Beam1d, BenchModel::Solid2d].iter().map(|&m| references(&points, m)).collect();
    for r in &refs {
        assert!(r.re_c_order.is_some() && r.re_c_levels.len() == 3, "{r:?}");
    }
    let rows = chart_rows(&points, &refs);
    for m in [BenchModel::Beam1d, BenchModel::Solid2d] {
        assert!(rows.iter().any(|r| r.model == m && r.method == Method::Multilevel && r.estimate.is_some()));
    }
    done(&d);
}
