//! Loads of the paper: the mode-n load of eq. 16 and the linear cantilever modes.
//!
//! Euler-Bernoulli cantilever (clamped at 0, free at l) modes:
//!   phi_n(x) = cosh(b x/l) - cos(b x/l) - s_n (sinh(b x/l) - sin(b x/l)),
//!   s_n = (cosh b + cos b)/(sinh b + sin b),  cos(b) cosh(b) = -1.
//! The load B phi_n''''(x) = B (b/l)^4 phi_n(x) deflects a linear beam into
//! phi_n exactly (eq. 16). velum normalises phi_n to tip value 1, so a load of
//! amplitude eta0 gives a linear tip deflection eta0.

/// n-th root of cos(b) cosh(b) = -1 (n >= 1), by Newton from (2n-1) pi/2.
pub fn cantilever_root(n: usize) -> f64 {
    let mut b = (2.0 * n as f64 - 1.0) * std::f64::consts::FRAC_PI_2;
    if n == 1 {
        b = 1.875;
    }
    for _ in 0..100 {
        let f = b.cos() * b.cosh() + 1.0;
        let df = -b.sin() * b.cosh() + b.cos() * b.sinh();
        let d = f / df;
        b -= d;
        if d.abs() < 1e-15 * b {
            break;
        }
    }
    b
}

/// Unnormalised mode phi_n(x) for a cantilever of length l.
fn phi_raw(n: usize, x: f64, l: f64) -> f64 {
    let b = cantilever_root(n);
    let s = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
    let z = b * x / l;
    z.cosh() - z.cos() - s * (z.sinh() - z.sin())
}

/// Mode n normalised to tip value 1.
pub fn cantilever_mode(n: usize, x: f64, l: f64) -> f64 {
    phi_raw(n, x, l) / phi_raw(n, l, l)
}

/// Slope d phi_n / dx of the normalised mode.
pub fn cantilever_mode_slope(n: usize, x: f64, l: f64) -> f64 {
    let b = cantilever_root(n);
    let s = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
    let z = b * x / l;
    (b / l) * (z.sinh() + z.sin() - s * (z.cosh() - z.cos())) / phi_raw(n, l, l)
}

/// Transverse traction per unit length divided by h (the g of the beam
/// kernel) that makes a linear beam of thickness h deflect into
/// amplitude * phi_n: g = (h^2/12) (b/l)^4 amplitude phi_n(x).
pub(crate) fn mode_load(n: usize, amplitude: f64, x: f64, l: f64, h: f64) -> f64 {
    let b = cantilever_root(n);
    h * h / 12.0 * (b / l).powi(4) * amplitude * cantilever_mode(n, x, l)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn roots_match_problem_md() {
        let refs = [1.87510406871, 4.69409113297, 7.85475743824, 10.9955407349, 14.1371683910];
        for (i, r) in refs.iter().enumerate() {
            assert!((cantilever_root(i + 1) - r).abs() < 1e-9, "root {} = {}", i + 1, cantilever_root(i + 1));
        }
    }
    #[test]
    fn mode_is_clamped_and_normalised() {
        for n in 1..=5 {
            assert!(cantilever_mode(n, 0.0, 1.6).abs() < 1e-12);
            assert!(cantilever_mode_slope(n, 0.0, 1.6).abs() < 1e-10);
            assert!((cantilever_mode(n, 1.6, 1.6) - 1.0).abs() < 1e-12);
        }
    }
}
