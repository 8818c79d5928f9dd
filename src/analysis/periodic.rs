//! Is a sampled trace periodic yet? Period-by-period amplitude and frequency.
//!
//! A trace y(t_i) is cut into periods at its upward crossings of a reference
//! level y_ref (the mean of the last half of the trace), located by linear
//! interpolation: t_c^(1) < t_c^(2) < ... For the k-th full period
//! [t_c^(k), t_c^(k+1)]:
//!
//!   T_k = t_c^(k+1) - t_c^(k),   A_k = (max y - min y) / 2 over the period.
//!
//! Over the last `periods` full periods (default 3) the changes from one
//! period to the next are
//!
//!   dA = max_k |A_k - A_{k-1}| / A_k,   dT = max_k |T_k - T_{k-1}| / T_k,
//!
//! and the trace counts as periodic when both are at most `tol` (default 1 %).
//! A trace with fewer crossings is "not periodic yet" by definition. Periodic
//! statistics of a transient (mean, amplitude, frequency compared with
//! published limit cycles) are meaningful only under a periodic verdict.
//!
//! [`periodic_stats`] finds the last period of a trace (crossings of the mean
//! of a window) and [`stats_over_period`] takes a quantity's mean, amplitude and
//! frequency (interpolated up-crossings of its mid value) over a given period,
//! the fundamental one of another quantity for a second harmonic.

use serde::Serialize;

/// The periodicity test's settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PeriodicityTest {
    /// Full periods compared (>= 2).
    pub periods: usize,
    /// Largest relative change of amplitude and of period between successive periods.
    pub tol: f64,
}

impl Default for PeriodicityTest {
    fn default() -> Self {
        PeriodicityTest { periods: 3, tol: 0.01 }
    }
}

/// The verdict on one trace.
#[derive(Debug, Clone, Serialize)]
pub struct Periodicity {
    pub periodic: bool,
    /// Full periods found in the trace.
    pub periods_found: usize,
    /// Largest relative change of the amplitude between successive periods of the last `periods` (None: too few periods).
    pub amplitude_change_per_period: Option<f64>,
    /// The same for the period.
    pub period_change_per_period: Option<f64>,
    /// Amplitude and period of the last full period.
    pub last_amplitude: Option<f64>,
    pub last_period: Option<f64>,
    pub tol: f64,
    /// One line: "periodic: ..." or "not periodic yet: ...".
    pub verdict: String,
}

/// Upward crossings of `level` by linear interpolation.
fn up_crossings(t: &[f64], y: &[f64], level: f64) -> Vec<(f64, usize)> {
    (1..y.len())
        .filter(|&i| y[i - 1] < level && y[i] >= level)
        .map(|i| {
            let (a, b) = (y[i - 1] - level, y[i] - level);
            let s = if b != a { -a / (b - a) } else { 0.0 };
            (t[i - 1] + s * (t[i] - t[i - 1]), i)
        })
        .collect()
}

/// Test whether `y(t)` has settled to a periodic oscillation.
pub(crate) fn periodicity(t: &[f64], y: &[f64], test: PeriodicityTest) -> Periodicity {
    let n = t.len().min(y.len());
    let periods = test.periods.max(2);
    let none = |found: usize, why: String| Periodicity {
        periodic: false,
        periods_found: found,
        amplitude_change_per_period: None,
        period_change_per_period: None,
        last_amplitude: None,
        last_period: None,
        tol: test.tol,
        verdict: why,
    };
    if n < 4 || y[..n].iter().any(|v| !v.is_finite()) {
        return none(0, "not periodic yet: too few (finite) samples".into());
    }
    let half = &y[n / 2..n];
    let level = half.iter().sum::<f64>() / half.len() as f64;
    let cr = up_crossings(&t[..n], &y[..n], level);
    let found = cr.len().saturating_sub(1);
    if found < periods {
        return none(found, format!("not periodic yet: {found} full periods found, {periods} needed"));
    }
    let mut amp = Vec::new();
    let mut per = Vec::new();
    for w in cr.windows(2) {
        let (ta, ia) = w[0];
        let (tb, ib) = w[1];
        let seg = &y[ia - 1..=ib.min(n - 1)];
        let (mx, mn) = seg.iter().fold((f64::NEG_INFINITY, f64::INFINITY), |m, &v| (m.0.max(v), m.1.min(v)));
        amp.push(0.5 * (mx - mn));
        per.push(tb - ta);
    }
    let k0 = amp.len() - periods;
    let rel = |v: &[f64]| (k0 + 1..v.len()).map(|k| (v[k] - v[k - 1]).abs() / v[k].abs().max(1e-300)).fold(0.0f64, f64::max);
    let da = rel(&amp);
    let dp = rel(&per);
    let periodic = da <= test.tol && dp <= test.tol;
    let verdict = if periodic {
        format!("periodic: the last {periods} periods agree within {:.2} % in amplitude and {:.2} % in period", 100.0 * da, 100.0 * dp)
    } else if da > test.tol {
        format!("not periodic yet: amplitude still changing {:.1} % per period", 100.0 * da)
    } else {
        format!("not periodic yet: period still changing {:.1} % per period", 100.0 * dp)
    };
    Periodicity {
        periodic,
        periods_found: found,
        amplitude_change_per_period: Some(da),
        period_change_per_period: Some(dp),
        last_amplitude: amp.last().copied(),
        last_period: per.last().copied(),
        tol: test.tol,
        verdict,
    }
}

/// The benchmark statistics of `y(t)` over the period `[ta, tb]`: (mean,
/// amplitude, frequency) with mean = (max + min)/2, amplitude = (max - min)/2
/// of the samples in the period and frequency = (up-crossings of the mean in
/// [ta, tb)) / (tb - ta), the crossing times interpolated between samples (so
/// that a crossing next to either end of the period is counted once); None
/// without a sample or a crossing in it.
pub fn stats_over_period(t: &[f64], y: &[f64], [ta, tb]: [f64; 2]) -> Option<(f64, f64, f64)> {
    let (mx, mn) =
        (0..t.len()).filter(|&i| t[i] >= ta && t[i] <= tb).fold((f64::NEG_INFINITY, f64::INFINITY), |m, i| (m.0.max(y[i]), m.1.min(y[i])));
    if !(mx >= mn) || tb <= ta {
        return None;
    }
    let mid = 0.5 * (mx + mn);
    let ups = (1..t.len())
        .filter(|&i| y[i - 1] < mid && y[i] >= mid)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (mid - y[i - 1]) / (y[i] - y[i - 1]))
        .filter(|&tc| tc >= ta && tc < tb)
        .count();
    (ups > 0).then(|| (mid, 0.5 * (mx - mn), ups as f64 / (tb - ta)))
}

/// The last period of `y(t)` (crossings of the mean of the last `window`
/// seconds) and the benchmark statistics over it: (mean, amplitude, 1/period,
/// period); None with fewer than three crossings.
pub fn periodic_stats(t: &[f64], y: &[f64], window: f64) -> Option<(f64, f64, f64, [f64; 2])> {
    let tend = *t.last()?;
    let i0 = t.iter().position(|&x| x >= tend - window)?;
    let (tw, yw) = (&t[i0..], &y[i0..]);
    let ym = yw.iter().sum::<f64>() / yw.len() as f64;
    let cross: Vec<usize> = (1..yw.len()).filter(|&i| (yw[i - 1] < ym) != (yw[i] < ym)).collect();
    if cross.len() < 3 {
        return None;
    }
    let (a, b) = (cross[cross.len() - 3], cross[cross.len() - 1]);
    let per = &yw[a..=b];
    let (mx, mn) = per.iter().fold((f64::NEG_INFINITY, f64::INFINITY), |m, &v| (m.0.max(v), m.1.min(v)));
    let interp = |i: usize| {
        let (y0, y1) = (yw[i - 1] - ym, yw[i] - ym);
        tw[i - 1] + (tw[i] - tw[i - 1]) * y0 / (y0 - y1)
    };
    let (ta, tb) = (interp(a), interp(b));
    Some((0.5 * (mx + mn), 0.5 * (mx - mn), 1.0 / (tb - ta), [ta, tb]))
}

/// The benchmark statistics of each column of a trace over one period of the
/// fundamental: the last period of `reference` ([`periodic_stats`] over the
/// last `window`), so that a column locked at twice the frequency holds both
/// its lobes; without such a period, each column's own last period. Per
/// column: (mean, amplitude, frequency, period) or None ([`stats_over_period`]).
pub fn stats_over_fundamental(t: &[f64], reference: &[f64], columns: &[Vec<f64>], window: f64) -> Vec<Option<(f64, f64, f64, [f64; 2])>> {
    let base = periodic_stats(t, reference, window).map(|(_, _, _, w)| w);
    columns
        .iter()
        .map(|y| match base {
            Some(w) => stats_over_period(t, y, w).map(|(m, a, f)| (m, a, f, w)),
            None => periodic_stats(t, y, window),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_column_is_taken_over_the_reference_period() {
        let t: Vec<f64> = (0..=4000).map(|i| i as f64 * 0.0025).collect();
        let reference: Vec<f64> = t.iter().map(|x| (2.0 * std::f64::consts::PI * x).sin()).collect();
        let double: Vec<f64> = t.iter().map(|x| 0.5 + 2.0 * (4.0 * std::f64::consts::PI * x).cos()).collect();
        let st = stats_over_fundamental(&t, &reference, &[reference.clone(), double], 3.0);
        let (m0, a0, f0, w0) = st[0].unwrap();
        let (m1, a1, f1, w1) = st[1].unwrap();
        assert_eq!(w0, w1);
        assert!((w0[1] - w0[0] - 1.0).abs() < 1e-3, "{w0:?}");
        assert!(m0.abs() < 1e-3 && (a0 - 1.0).abs() < 1e-3 && (f0 - 1.0).abs() < 1e-3, "{m0} {a0} {f0}");
        assert!((m1 - 0.5).abs() < 1e-2 && (a1 - 2.0).abs() < 1e-2 && (f1 - 2.0).abs() < 1e-3, "{m1} {a1} {f1}");
    }

    fn sample(f: impl Fn(f64) -> f64, t_end: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
        let y = t.iter().map(|&x| f(x)).collect();
        (t, y)
    }

    #[test]
    fn a_sine_is_periodic_with_its_amplitude_and_period() {
        let (t, y) = sample(|x| 0.3 + 2.0 * (2.0 * std::f64::consts::PI * x / 0.7).sin(), 7.0, 7000);
        let p = periodicity(&t, &y, PeriodicityTest::default());
        assert!(p.periodic, "{}", p.verdict);
        assert!((p.last_amplitude.unwrap() - 2.0).abs() < 1e-4);
        assert!((p.last_period.unwrap() - 0.7).abs() < 1e-6);
    }

    #[test]
    fn a_growing_oscillation_is_not_periodic_and_says_how_fast_it_grows() {
        // growth exp(sigma t) with sigma T = ln(1.04): 4 % per period
        let per: f64 = 0.5;
        let sigma = 1.04f64.ln() / per;
        let (t, y) = sample(|x| (sigma * x).exp() * (2.0 * std::f64::consts::PI * x / per).sin(), 5.0, 20000);
        let p = periodicity(&t, &y, PeriodicityTest::default());
        assert!(!p.periodic);
        let da = p.amplitude_change_per_period.unwrap();
        assert!((da - 0.04 / 1.04).abs() < 3e-3, "{da}");
        assert!(p.verdict.contains("amplitude still changing 3.8 %"), "{}", p.verdict);
    }

    #[test]
    fn too_short_a_trace_is_not_periodic_yet() {
        let (t, y) = sample(|x| x.sin(), 8.0, 800);
        let p = periodicity(&t, &y, PeriodicityTest::default());
        assert!(!p.periodic);
        assert!(p.verdict.starts_with("not periodic yet"), "{}", p.verdict);
    }

    /// ux(A)-like: twice the frequency with two unequal lobes per cycle,
    /// y = cos(2 w t) + 0.1 cos(w t): maxima 1.1 and 0.9, minima -1.0025.
    #[test]
    fn statistics_of_a_second_harmonic_use_the_fundamental_period() {
        let (f, n) = (5.0, 4000);
        let w = 2.0 * std::f64::consts::PI * f;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3 / 2.0).collect();
        let uy: Vec<f64> = t.iter().map(|&t| (w * t).sin()).collect();
        let ux: Vec<f64> = t.iter().map(|&t| (2.0 * w * t).cos() + 0.1 * (w * t).cos()).collect();
        let (_, a_uy, f_uy, period) = periodic_stats(&t, &uy, 0.6).unwrap();
        assert!((a_uy - 1.0).abs() < 1e-4 && (f_uy / f - 1.0).abs() < 1e-3, "{a_uy} {f_uy}");
        // the fundamental itself over its own period, whatever the phase of the period's ends
        // against the samples (a crossing next to an end is counted once)
        for shift in [0.0, 1e-4, 2.5e-4, 4.9e-4] {
            let p = [period[0] + shift, period[1] + shift];
            let (_, a, fr) = stats_over_period(&t, &uy, p).unwrap();
            assert!((a - 1.0).abs() < 1e-4 && (fr / f - 1.0).abs() < 1e-3, "shift {shift}: {a} {fr}");
        }
        let (_, amp, freq) = stats_over_period(&t, &ux, period).unwrap();
        // the minimum of cos(2x) + 0.1 cos(x) is -1 - 0.1^2/8 at cos(x) = -0.025
        let (mx, mn) = (1.1, -1.0 - 0.01 / 8.0);
        assert!((amp - 0.5 * (mx - mn)).abs() < 1e-4, "amplitude {amp}");
        assert!((freq / (2.0 * f) - 1.0).abs() < 1e-3, "frequency {freq}");
    }
}
