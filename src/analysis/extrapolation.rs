//! Extrapolation and interpolation of sequences of results.
//!
//! * Richardson: from R_1, R_2, R_3 on meshes refined by a factor r (r = 2:
//!   h halving), the observed order p = log_r(|R_2 - R_1| / |R_3 - R_2|) and the
//!   limit R_inf = R_3 + (R_3 - R_2)/(r^p - 1); only for differences of one sign.
//! * The first zero of a sampled function by linear interpolation between the
//!   two samples that bracket it.

/// Richardson extrapolation of three levels with h halving: (observed order, limit).
pub(crate) fn richardson(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let d1 = b - a;
    let d2 = c - b;
    if d1 == 0.0 || d2 == 0.0 || d1.signum() != d2.signum() {
        return None;
    }
    let p = (d1 / d2).abs().log2();
    if !(p.is_finite() && p > 0.0) {
        return None;
    }
    Some((p, c + d2 / (2f64.powf(p) - 1.0)))
}

/// Linear interpolation of the first sign change of y(x) (points sorted by x first).
pub fn interpolated_zero(pts: &[(f64, f64)]) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = pts.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.windows(2).find(|w| w[0].1.signum() != w[1].1.signum()).map(|w| w[0].0 - w[0].1 * (w[1].0 - w[0].0) / (w[1].1 - w[0].1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_and_interpolated_zero_on_known_data() {
        // R(h) = 19.5 - 0.8 h^2, h = 1, 1/2, 1/4
        let (p, r) = richardson(19.5 - 0.8, 19.5 - 0.2, 19.5 - 0.05).unwrap();
        assert!((p - 2.0).abs() < 1e-12 && (r - 19.5).abs() < 1e-12);
        assert!(richardson(1.0, 2.0, 1.5).is_none(), "oscillating differences are not extrapolated");
        // sigma(Re) = 0.02 (Re - 19.3): the zero of the interpolation through any bracket
        let pts: Vec<(f64, f64)> = [22.0, 16.0, 18.0, 20.0].iter().map(|&re| (re, 0.02 * (re - 19.3))).collect();
        assert!((interpolated_zero(&pts).unwrap() - 19.3).abs() < 1e-12);
        assert!(interpolated_zero(&[(1.0, -1.0), (2.0, -0.5)]).is_none(), "no sign change, no onset");
    }
}
