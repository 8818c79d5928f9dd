//! The fitted window of a transient trace and the fits on it.
//!
//! A tip trace y(t) after a start-up is fitted by a damped sinusoid
//! ([`super::fit::fit_damped_sinusoid`]) on a window [t_s, t_e]:
//!
//! * t_s = 2 t_ramp + k T, T the period from the crossings of the base level
//!   y_base (twice the median spacing of successive crossings), k periods
//!   skipped after the start-up;
//! * t_e = the last sample whose excursion |y - y_base| exceeds
//!   [`FIT_NOISE_REL`] times the largest excursion after t_s (a decaying run
//!   ends in Newton-tolerance noise).
//!
//! [`fit_trace`] falls back to the envelope-normalised trace
//! z = (y - y_base) exp(-sigma_0 (t - t_0)) (sigma_0 the log-linear slope of the
//! peaks) when the trace grows or decays by orders of magnitude per cycle;
//! [`fit_with_halves`] refits both halves of the window and flags a fit
//! whose halves disagree (nonlinear saturation or mode mixing).

use super::fit::{fit_damped_sinusoid, peaks, Fit};
use serde::Serialize;

/// Decaying runs: the window ends where the tip excursion falls below this
/// fraction of its largest value in the window (Newton-tolerance noise below).
pub(crate) const FIT_NOISE_REL: f64 = 1e-6;
/// The growth rates fitted on the two halves of the window must agree within
/// this fraction of |sigma| plus 3 combined standard errors.
pub(crate) const FIT_HALVES_REL: f64 = 0.1;

/// The part of the tip trace that is fitted.
#[derive(Debug, Clone, Serialize)]
pub struct FitWindow {
    pub t_start: f64,
    pub t_end: f64,
    pub samples: usize,
    pub rule: String,
}

/// Period of y(t) from its crossings of `level` at t >= t_from: twice the
/// median spacing of successive crossings (None with fewer than 3 crossings).
pub(crate) fn crossing_period(t: &[f64], y: &[f64], level: f64, t_from: f64) -> Option<f64> {
    let mut c = Vec::new();
    for i in 1..t.len().min(y.len()) {
        if t[i - 1] < t_from {
            continue;
        }
        let (a, b) = (y[i - 1] - level, y[i] - level);
        if (a < 0.0) != (b < 0.0) && a != b {
            c.push(t[i - 1] + (t[i] - t[i - 1]) * a / (a - b));
        }
    }
    if c.len() < 3 {
        return None;
    }
    let mut d: Vec<f64> = c.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    Some(2.0 * d[d.len() / 2])
}

/// The window of the trace that is fitted: from t_s = 2 t_ramp + `skip_periods` T
/// (T the period from the crossings of y_base after 2 t_ramp, or `period_fallback`)
/// to the last sample whose excursion |y - y_base| exceeds FIT_NOISE_REL times
/// the largest excursion after t_s.
pub fn fit_window(t: &[f64], y: &[f64], y_base: f64, t_ramp: f64, skip_periods: f64, period_fallback: f64) -> (usize, usize, FitWindow) {
    let (period, src) = match crossing_period(t, y, y_base, 2.0 * t_ramp) {
        Some(p) => (p, "from the trace's crossings of the base tip position"),
        None => (period_fallback, "of in-vacuo mode 2 (too few crossings)"),
    };
    let ts = 2.0 * t_ramp + skip_periods * period;
    let i0 = t.iter().position(|&x| x >= ts - 1e-12).unwrap_or(t.len());
    let emax = y[i0.min(y.len())..].iter().fold(0.0f64, |a, v| a.max((v - y_base).abs()));
    let mut i1 = t.len();
    if emax > 0.0 {
        if let Some(k) = y.iter().rposition(|v| (v - y_base).abs() > FIT_NOISE_REL * emax) {
            i1 = (k + 1).max(i0);
        }
    }
    let w = FitWindow {
        t_start: t.get(i0).copied().unwrap_or(f64::NAN),
        t_end: if i1 > i0 { t[i1 - 1] } else { f64::NAN },
        samples: i1.saturating_sub(i0),
        rule: format!("t >= 2 t_ramp + {skip_periods} T (T = {period:.5} {src}, t_ramp = {t_ramp:.5}); ends where |tip_y - y_base| < {FIT_NOISE_REL:.0e} x its window maximum"),
    };
    (i0, i1, w)
}

/// Damped-sinusoid fit of y(t) about the base level y_base. The plain fit
/// ([`fit_damped_sinusoid`]) finds its start from crossings of the trace's
/// mean, which a trace growing (or decaying) by orders of magnitude per cycle
/// never crosses; then the trace is divided by its peak envelope,
/// z = (y - y_base) exp(-sigma_0 (t - t_0)) (sigma_0 the log-linear slope of the
/// peaks of |y - y_base|), z is fitted and sigma_0 added back; the second
/// return value says which was used. R^2, envelope curvature and cycles then
/// refer to z (a stricter curvature test: it is relative to sigma - sigma_0).
pub fn fit_trace(t: &[f64], y: &[f64], y_base: f64) -> (Option<Fit>, String) {
    if let Some(f) = fit_damped_sinusoid(t, y) {
        return (Some(f), "damped sinusoid on the tip trace".into());
    }
    let pk = peaks(t, y, y_base);
    if pk.len() < 3 || t.is_empty() {
        return (None, "no fit: fewer than 3 crossings of the mean and fewer than 3 peaks about the base".into());
    }
    let m = pk.len() as f64;
    let (st, sl) = pk.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1.max(1e-300).ln()));
    let (stt, stl) = pk.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 * p.0, a.1 + p.0 * p.1.max(1e-300).ln()));
    let den = m * stt - st * st;
    if !(den.abs() > 0.0) {
        return (None, "no fit: degenerate peak envelope".into());
    }
    let s0 = (m * stl - st * sl) / den;
    let t0 = t[0];
    let z: Vec<f64> = t.iter().zip(y).map(|(&tt, &yy)| (yy - y_base) * (-s0 * (tt - t0)).exp()).collect();
    match fit_damped_sinusoid(t, &z) {
        Some(mut f) => {
            f.growth_rate += s0;
            f.offset += y_base;
            (Some(f), format!("damped sinusoid on the envelope-normalised trace (y - y_base) exp(-sigma_0 t), sigma_0 = {s0:.5} (the trace never crosses its mean three times)"))
        }
        None => (None, "no fit: the envelope-normalised trace has fewer than 3 crossings".into()),
    }
}

/// Fit of a window with the two-halves consistency check added to the reasons
/// (fits by [`fit_trace`]; returns the whole, first-half and second-half fits
/// and the method of the whole).
pub fn fit_with_halves(t: &[f64], y: &[f64], y_base: f64) -> (Option<Fit>, Option<Fit>, Option<Fit>, String) {
    let (mut fit, method) = fit_trace(t, y, y_base);
    if t.len() < 2 {
        return (fit, None, None, method);
    }
    let tm = 0.5 * (t[0] + t[t.len() - 1]);
    let h = t.iter().position(|&x| x >= tm).unwrap_or(t.len());
    let early = fit_trace(&t[..h], &y[..h], y_base).0;
    let late = fit_trace(&t[h..], &y[h..], y_base).0;
    if let (Some(f), Some(e), Some(l)) = (fit.as_mut(), early.as_ref(), late.as_ref()) {
        let tol = FIT_HALVES_REL * f.growth_rate.abs() + 3.0 * e.growth_rate_stderr.hypot(l.growth_rate_stderr);
        let d = (e.growth_rate - l.growth_rate).abs();
        if !(d <= tol) {
            f.reasons.push(format!(
                "growth rate differs between the window's halves ({:.4e} then {:.4e}; allowed {:.1e}): nonlinear saturation or mode mixing",
                e.growth_rate, l.growth_rate, tol
            ));
            f.trustworthy = false;
        }
    }
    (fit, early, late, method)
}
