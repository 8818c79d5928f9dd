//! Lagrange shape functions of the nine-node quadrilateral (one copy for the
//! fluid and the solid).
//!
//! On the reference square (s, t) in [-1, 1]^2 with local nodes a = 3 j + i
//! (i along s, j along t; corners 0, 2, 6, 8, centre 4):
//!
//!   l_0(s) = s (s - 1)/2,  l_1(s) = 1 - s^2,  l_2(s) = s (s + 1)/2,
//!   N_a(s, t) = l_i(s) l_j(t)                         (biquadratic, Q2 / Q9),
//!   psi_k(s, t) = (1 -+ s)(1 -+ t)/4 on the corners   (bilinear, Q1: pressure).
//!
//! The isoparametric map x(s, t) = sum_a x_a N_a(s, t) has the Jacobian
//! J_km = sum_a x_a,k dN_a/ds_m; [`geometry`] gives det J and the physical
//! gradients dN_a/dx_k = sum_m dN_a/ds_m (J^-1)_mk.

use super::jet::Scalar;

/// 1-d quadratic Lagrange functions on [-1, 1] (nodes -1, 0, 1) and their derivatives.
#[inline]
pub(crate) fn lagrange2(s: f64) -> ([f64; 3], [f64; 3]) {
    ([0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)], [s - 0.5, -2.0 * s, s + 0.5])
}

/// Biquadratic shape functions N_a(s, t) (a = 3 j + i) and their reference
/// derivatives [dN/ds, dN/dt].
#[inline]
pub(crate) fn q9_shape(s: f64, t: f64) -> ([f64; 9], [[f64; 2]; 9]) {
    let (ls, ds) = lagrange2(s);
    let (lt, dt) = lagrange2(t);
    let mut n = [0.0; 9];
    let mut dn = [[0.0; 2]; 9];
    for j in 0..3 {
        for i in 0..3 {
            n[3 * j + i] = ls[i] * lt[j];
            dn[3 * j + i] = [ds[i] * lt[j], ls[i] * dt[j]];
        }
    }
    (n, dn)
}

/// Bilinear functions of the corners, in the order 0, 2, 6, 8.
#[inline]
pub(crate) fn q1_shape(s: f64, t: f64) -> [f64; 4] {
    let (a0, a1) = (0.5 * (1.0 - s), 0.5 * (1.0 + s));
    let (b0, b1) = (0.5 * (1.0 - t), 0.5 * (1.0 + t));
    [a0 * b0, a1 * b0, a0 * b1, a1 * b1]
}

/// Reference coordinates (s, t) of the nine local nodes.
#[inline]
pub(crate) fn q9_node_param(a: usize) -> [f64; 2] {
    [(a % 3) as f64 - 1.0, (a / 3) as f64 - 1.0]
}

/// Geometry of an element at a reference point: shape values, physical
/// gradients and det J. `None` for a degenerate element.
#[inline]
pub fn geometry<T: Scalar>(x: &[[T; 2]; 9], dn: &[[f64; 2]; 9]) -> Option<([[T; 2]; 9], T)> {
    let z = T::cst(0.0);
    let mut j = [[z; 2]; 2];
    for a in 0..9 {
        for k in 0..2 {
            j[k][0] += x[a][k] * dn[a][0];
            j[k][1] += x[a][k] * dn[a][1];
        }
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    if det.value() == 0.0 || !det.value().is_finite() {
        return None;
    }
    let id = T::cst(1.0) / det;
    // inverse of J: [[j11, -j01], [-j10, j00]] / det ; G_a,k = sum_m dn_a,m Jinv[m][k]
    let inv = [[j[1][1] * id, -j[0][1] * id], [-j[1][0] * id, j[0][0] * id]];
    let mut g = [[z; 2]; 9];
    for a in 0..9 {
        g[a][0] = inv[0][0] * dn[a][0] + inv[1][0] * dn[a][1];
        g[a][1] = inv[0][1] * dn[a][0] + inv[1][1] * dn[a][1];
    }
    Some((g, det))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q9_partition_of_unity_and_nodality() {
        for a in 0..9 {
            let p = q9_node_param(a);
            let (n, d) = q9_shape(p[0], p[1]);
            for b in 0..9 {
                assert!((n[b] - if a == b { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
            assert!((d.iter().map(|x| x[0]).sum::<f64>()).abs() < 1e-13);
        }
    }
}
