//! The figure of `velum validate criticality` ([`crate::studies::criticality`]):
//!
//! * left: tip amplitude A against Re, the bifurcation diagram. The steady
//!   state (A = 0) stable below Re_c, unstable past it; the normal form's cycle
//!   A = sqrt(k (Re - Re_c)) (solid: stable, supercritical; dashed: unstable,
//!   subcritical); each transient's start (its amplitude after the start-up)
//!   coloured by whether it grew or decayed (grey: a run that stopped before
//!   its fate was clear), and the cycle amplitudes the
//!   transients give, A_m = sqrt(-a/b) from d ln A/dt = a + b A^2.
//! * right: the envelopes' d ln A/dt against A^2 per Re with the normal form's
//!   lines sigma(Re) + Re c1_tip A^2 (dashed).

use crate::error::Result;
use crate::plots::{panels, Axes, Series, Style};
use crate::studies::criticality::CriticalityCheck;
use std::path::Path;

/// Draw the two panels into `path` (PNG, and the SVG beside it).
pub fn criticality_figure(r: &CriticalityCheck, path: &Path, name: &str) -> Result<()> {
    let k = r.normal_form.tip_amplitude_sq_per_re.unwrap_or(0.0);
    let stable_cycle = k > 0.0;
    let re_c = r.re_c;
    let d_max = 2.5 * r.settings.delta * re_c;
    let (lo, hi) = (re_c - d_max, re_c + d_max);
    let mut s1 = vec![
        Series::line("steady state, stable", vec![(lo, 0.0), (re_c, 0.0)], 0),
        Series::dashed("steady state, unstable", vec![(re_c, 0.0), (hi, 0.0)], 0),
    ];
    let branch: Vec<(f64, f64)> = (0..=60)
        .map(|i| {
            let d = d_max * i as f64 / 60.0;
            (re_c + k.signum() * d, (k.abs() * d).sqrt())
        })
        .collect();
    s1.push(Series {
        name: format!("normal form: {} cycle", if stable_cycle { "stable" } else { "unstable" }),
        points: branch,
        style: if stable_cycle { Style::Line } else { Style::Dashed },
        color: 1,
    });
    let starts = |outcome: &str| -> Vec<(f64, f64)> {
        r.runs.iter().filter(|x| x.decided && x.outcome == outcome).filter_map(|x| x.first_amplitude.map(|a| (x.re, a))).collect()
    };
    s1.push(Series::points("transient start that grows", starts("grows"), 2));
    s1.push(Series::points("transient start that decays", starts("decays"), 3));
    let undecided: Vec<(f64, f64)> = r.runs.iter().filter(|x| !x.decided).map(|x| (x.re, x.start)).collect();
    if !undecided.is_empty() {
        s1.push(Series::points("start whose run stopped undecided (requested amplitude)", undecided, 8));
    }
    s1.push(Series::points(
        "cycle from the transients' envelopes",
        r.cycles.iter().filter_map(|c| c.amplitude_measured.map(|a| (c.re, a))).collect(),
        4,
    ));
    let mut a1 = Axes::new(
        &format!("{}: {} onset, tip amplitude against Re", name, r.normal_form.criticality.as_str()),
        "Re",
        "A (tip amplitude / H)",
    );
    a1.xrange = Some((lo, hi));
    // the right panel: one colour per Re
    let mut res: Vec<f64> = Vec::new();
    for x in &r.runs {
        if !res.iter().any(|&y| (y - x.re).abs() <= 1e-12 * y.abs()) {
            res.push(x.re);
        }
    }
    let mut s2 = Vec::new();
    for (i, &re) in res.iter().enumerate() {
        let color = [0, 5, 6, 9, 7][i % 5];
        let pts: Vec<(f64, f64)> = r
            .runs
            .iter()
            .filter(|x| x.decided && (x.re - re).abs() <= 1e-12 * re.abs())
            .flat_map(|x| x.envelope.iter().map(|p| (p.amplitude * p.amplitude, p.growth)))
            .collect();
        let x_max = pts.iter().fold(0.0f64, |a, p| a.max(p.0));
        let sigma = r.normal_form.alpha[0] * (re - re_c);
        let c1r = r.normal_form.c1_tip[0];
        let tag = if (re - re_c).abs() <= 1e-12 * re_c { "Re_c".to_string() } else { format!("Re_c {:+.1} %", 100.0 * (re - re_c) / re_c) };
        s2.push(Series::points(&format!("envelope at {tag}"), pts, color));
        s2.push(Series::dashed("", vec![(0.0, sigma), (x_max, sigma + c1r * x_max)], color));
    }
    s2.push(Series::dashed("normal form sigma + Re c1_tip A^2", vec![], 8));
    let a2 = Axes::new("growth of the envelope against A^2", "A^2", "d ln A / dt (U/H)");
    panels(path, (1, 2), (1400, 600), &[(a1, s1), (a2, s2)])
}
