//! Which cantilever bending shape a sampled deflection is: the overlaps
//!
//!   o_k = |<w, phi_k>|^2 / (||w||^2 ||phi_k||^2),   k = 1..6,
//!
//! of a complex transverse deflection w(s), sampled at the stations s
//! (increasing, measured from the clamped root, length l), with the
//! Euler-Bernoulli cantilever shapes phi_k
//! ([`crate::physics::loads::cantilever_mode`], orthogonal in L2(0, l)); the
//! inner products by the trapezoidal rule on the stations. o_k lies in [0, 1]
//! and sums to at most 1 over all k (Bessel), so the largest names the shape.

use crate::physics::loads::cantilever_mode;
use faer::c64;

/// The overlaps o_1 .. o_6 of `w` sampled at `s` on a cantilever of length `l`
/// (module docs); empty when w = 0 or the samples do not match.
pub fn cantilever_overlaps(s: &[f64], l: f64, w: &[c64]) -> Vec<f64> {
    if s.len() < 2 || w.len() != s.len() {
        return Vec::new();
    }
    let trap = |f: &dyn Fn(usize) -> f64| (1..s.len()).map(|i| 0.5 * (f(i) + f(i - 1)) * (s[i] - s[i - 1])).sum::<f64>();
    let ww = trap(&|i| w[i].norm_sqr());
    if !(ww > 0.0 && l > 0.0) {
        return Vec::new();
    }
    (1..=6)
        .map(|k| {
            let phi: Vec<f64> = s.iter().map(|&z| cantilever_mode(k, z, l)).collect();
            let pp = trap(&|i| phi[i] * phi[i]);
            let (cr, ci) = (trap(&|i| w[i].re * phi[i]), trap(&|i| w[i].im * phi[i]));
            (cr * cr + ci * ci) / (ww * pp)
        })
        .collect()
}

/// The shape (1-based) of largest overlap and its overlap; None when w = 0.
pub fn nearest_cantilever_mode(s: &[f64], l: f64, w: &[c64]) -> Option<(usize, f64)> {
    cantilever_overlaps(s, l, w).into_iter().enumerate().map(|(k, o)| (k + 1, o)).max_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sampled_cantilever_shape_is_recognised() {
        let l = 2.0;
        let s: Vec<f64> = (0..=400).map(|i| l * i as f64 / 400.0).collect();
        for k in 1..=4 {
            let w: Vec<c64> = s.iter().map(|&z| c64::new(0.3, -0.7) * cantilever_mode(k, z, l)).collect();
            let (best, o) = nearest_cantilever_mode(&s, l, &w).unwrap();
            assert_eq!(best, k);
            assert!((o - 1.0).abs() < 1e-4, "mode {k}: overlap {o}");
        }
        assert!(cantilever_overlaps(&s, l, &vec![c64::new(0.0, 0.0); s.len()]).is_empty());
    }
}
