//! The envelope of an oscillating trace: amplitude A(t), its instantaneous
//! growth rate d ln A / dt and frequency omega(t), and their lines against
//! A^2, the time-domain counterpart of the Hopf normal form
//!
//!   dA/dt = A (sigma + Re c1_tip A^2),   omega = omega_0 + Im c1_tip A^2
//!
//! (sigma = Re alpha (Re - Re_c), c1_tip for the amplitude A of the sampled
//! signal; [`crate::solvers::normal_form`]).
//!
//! Extrema y_k at times t_k are located by a parabola through the three samples
//! around each sign change of the first difference; the half-cycle amplitude
//! between consecutive extrema is a_k = |y_k - y_{k-1}| / 2 (a mean shift and
//! even harmonics cancel in it) at the mid time. Over 2K half cycles (K = 4)
//!
//!   g_k = ln(a_{k+K} / a_{k-K}) / (t_{k+K} - t_{k-K}),
//!   omega_k = pi 2K / (t^e_{k+K} - t^e_{k-K})   (t^e the extremum times),
//!
//! attributed to A_k = a_k. [`line_against_a2`] fits g and omega against A^2
//! by least squares over an amplitude range.
//!
//! A uniformly sampled trace is first filtered by y~_i = (y_{i-1} + 2 y_i + y_{i+1}) / 4,
//! which removes the step-to-step (-1)^i jitter of an undamped scheme (the
//! midpoint rule) exactly; at large amplitude that jitter puts extra extrema
//! near each turning point. The filter scales a sampled cosine of frequency
//! omega by cos^2(omega h / 2) (h the sample spacing; 0.17 % at 75 samples per
//! period), which the amplitudes are divided by again.

use serde::Serialize;

/// One envelope sample.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EnvelopePoint {
    pub t: f64,
    pub amplitude: f64,
    /// d ln A / dt over 2K half cycles.
    pub growth: f64,
    /// Angular frequency over the same half cycles.
    pub omega: f64,
}

/// Interpolated extrema (t, y) of a uniformly or non-uniformly sampled trace.
pub(crate) fn extrema(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 1..y.len().saturating_sub(1) {
        let (d0, d1) = (y[i] - y[i - 1], y[i + 1] - y[i]);
        if d0 * d1 < 0.0 || (d0 != 0.0 && d1 == 0.0) {
            // parabola through the three samples (local coordinate s in steps)
            let a = 0.5 * (y[i + 1] - 2.0 * y[i] + y[i - 1]);
            let b = 0.5 * (y[i + 1] - y[i - 1]);
            let h = 0.5 * (t[i + 1] - t[i - 1]);
            if a != 0.0 {
                let s = (-b / (2.0 * a)).clamp(-1.0, 1.0);
                out.push((t[i] + s * h, y[i] + b * s + a * s * s));
            } else {
                out.push((t[i], y[i]));
            }
        }
    }
    out
}

/// The envelope of (t, y) (module doc); samples whose 2K half cycles begin before `t_min` are skipped.
pub fn envelope(t: &[f64], y: &[f64], t_min: f64) -> Vec<EnvelopePoint> {
    const K: usize = 4;
    let n = t.len().min(y.len());
    let h = if n >= 3 { (t[n - 1] - t[0]) / (n - 1) as f64 } else { 0.0 };
    let uniform = h > 0.0 && t[..n].windows(2).all(|w| ((w[1] - w[0]) - h).abs() <= 1e-6 * h);
    let (ext, h) = if uniform {
        let ys: Vec<f64> = (1..n - 1).map(|i| 0.25 * (y[i - 1] + 2.0 * y[i] + y[i + 1])).collect();
        (extrema(&t[1..n - 1], &ys), h)
    } else {
        (extrema(&t[..n], &y[..n]), 0.0)
    };
    let half: Vec<(f64, f64)> = (1..ext.len()).map(|k| (0.5 * (ext[k].0 + ext[k - 1].0), 0.5 * (ext[k].1 - ext[k - 1].1).abs())).collect();
    let mut out = Vec::new();
    for k in K..half.len().saturating_sub(K) {
        let ((t0, a0), (t1, a1)) = (half[k - K], half[k + K]);
        // the whole window after t_min (a start-up transient must not enter the first samples)
        if t0 < t_min || !(a0 > 0.0 && a1 > 0.0) || t1 <= t0 {
            continue;
        }
        // the extremum times around half cycle k: ext[k - K] .. ext[k + K]
        let span = ext[k + K].0 - ext[k - K].0;
        let omega = std::f64::consts::PI * (2 * K) as f64 / span;
        // undo the filter's cos^2(omega h / 2) (h = 0: no filter)
        let gain = (0.5 * omega * h).cos().powi(2);
        out.push(EnvelopePoint { t: half[k].0, amplitude: half[k].1 / gain, growth: (a1 / a0).ln() / (t1 - t0), omega });
    }
    out
}

/// A least-squares line y = intercept + slope x.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Line {
    pub intercept: f64,
    pub slope: f64,
    pub points: usize,
}

fn line(xy: &[(f64, f64)]) -> Option<Line> {
    let n = xy.len() as f64;
    if xy.len() < 3 {
        return None;
    }
    let (sx, sy) = xy.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxx, sxy) = xy.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + (x - mx) * (x - mx), b + (x - mx) * (y - my)));
    if !(sxx > 0.0) {
        return None;
    }
    let slope = sxy / sxx;
    Some(Line { intercept: my - slope * mx, slope, points: xy.len() })
}

/// The growth rate's and the frequency's lines against A^2 over the samples
/// with a_min <= A <= a_max: (d ln A/dt = sigma + s_g A^2, omega = omega_0 + s_w A^2).
pub fn line_against_a2(env: &[EnvelopePoint], a_min: f64, a_max: f64) -> Option<(Line, Line)> {
    let sel: Vec<&EnvelopePoint> = env.iter().filter(|p| p.amplitude >= a_min && p.amplitude <= a_max).collect();
    let g: Vec<(f64, f64)> = sel.iter().map(|p| (p.amplitude * p.amplitude, p.growth)).collect();
    let w: Vec<(f64, f64)> = sel.iter().map(|p| (p.amplitude * p.amplitude, p.omega)).collect();
    Some((line(&g)?, line(&w)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_amplitude_law() {
        // A(t) solves dA/dt = A (sigma + c A^2) exactly; omega = w0 + d A^2
        let (sigma, c, w0, d) = (0.01, 0.5, 3.0, -0.3);
        let a0: f64 = 0.01;
        let amp = |t: f64| {
            let e = (2.0 * sigma * t).exp();
            (sigma * a0 * a0 * e / (sigma + c * a0 * a0 * (1.0 - e))).sqrt()
        };
        let dt = 0.01;
        let n = 40_000;
        let mut phase = 0.0f64;
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for i in 0..n {
            let ti = i as f64 * dt;
            let a = amp(ti);
            t.push(ti);
            y.push(0.3 + a * phase.cos() + 0.2 * a * a * (2.0 * phase).cos());
            phase += (w0 + d * a * a) * dt;
        }
        let check = |y: &[f64]| {
            let env = envelope(&t, y, 10.0);
            let (g, w) = line_against_a2(&env, 0.01, 0.08).unwrap();
            assert!((g.intercept - sigma).abs() < 2e-4, "{g:?}");
            assert!((g.slope / c - 1.0).abs() < 0.03, "{g:?}");
            assert!((w.intercept - w0).abs() < 2e-3 && (w.slope / d - 1.0).abs() < 0.05, "{w:?}");
            // the amplitude itself, with the filter's gain undone
            let p = env[env.len() / 2];
            assert!((p.amplitude / amp(p.t) - 1.0).abs() < 2e-3, "{} against {}", p.amplitude, amp(p.t));
            env.len()
        };
        let clean = check(&y);
        // the midpoint rule's step-to-step jitter: many more extrema without the filter
        let jittered: Vec<f64> = y.iter().enumerate().map(|(i, v)| v + if i % 2 == 0 { 2e-5 } else { -2e-5 }).collect();
        assert!(extrema(&t, &jittered).len() > 2 * extrema(&t, &y).len());
        assert_eq!(check(&jittered), clean);
    }
}
