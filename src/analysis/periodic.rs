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

#[cfg(test)]
mod tests {
    use super::*;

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
}
