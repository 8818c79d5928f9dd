//! Prolongation of nodal fields from a coarse to a finer nested mesh of
//! nine-node rectangles (the channel's logical grid, the plate's stations).
//!
//! Elements are axis-aligned rectangles [x_0, x_1] x [y_0, y_1] with midside
//! nodes at the mid-stations, so the isoparametric map is affine:
//! xi = 2 (x - x_0)/(x_1 - x_0) - 1, eta likewise. A Q9 field (velocity,
//! displacement) at a point is
//!
//!   f(x, y) = sum_{i,j = 0..2} f_{3 j + i} L_i(xi) L_j(eta),
//!   L_0(t) = t (t - 1)/2,  L_1(t) = 1 - t^2,  L_2(t) = t (t + 1)/2,
//!
//! and a Q4 field (the Taylor-Hood pressure on the corners 0, 2, 6, 8) uses
//! the linear weights (1 - t)/2, (1 + t)/2. On nested meshes (every coarse
//! element a union of fine ones) this is the exact embedding of the coarse
//! finite-element space: the prolongated field is the coarse one, sampled at
//! the fine nodes.

use crate::mesh::channel::ChannelMesh;
use std::collections::HashMap;

/// Quadratic Lagrange weights at the nodes -1, 0, 1.
pub(crate) fn quadratic_weights(t: f64) -> [f64; 3] {
    [0.5 * t * (t - 1.0), 1.0 - t * t, 0.5 * t * (t + 1.0)]
}

/// Linear weights at the nodes -1, 1.
pub(crate) fn linear_weights(t: f64) -> [f64; 2] {
    [0.5 * (1.0 - t), 0.5 * (1.0 + t)]
}

/// Intervals of the stations `s` that contain v (two when v is a station
/// shared by two intervals, up to a relative 1e-12), with the parametric
/// coordinate in [-1, 1]; none when v lies outside.
fn intervals(s: &[f64], v: f64) -> Vec<(usize, f64)> {
    let n = s.len().saturating_sub(1);
    if n == 0 {
        return vec![];
    }
    let tol = 1e-12 * (s[n] - s[0]).abs().max(1e-300);
    if v < s[0] - tol || v > s[n] + tol {
        return vec![];
    }
    let k = s.partition_point(|&t| t <= v).saturating_sub(1).min(n - 1);
    let par = |k: usize| (2.0 * (v - s[k]) / (s[k + 1] - s[k]) - 1.0).clamp(-1.0, 1.0);
    let mut out = vec![(k, par(k))];
    if k > 0 && (v - s[k]).abs() <= tol {
        out.push((k - 1, 1.0));
    }
    if k + 1 < n && (s[k + 1] - v).abs() <= tol {
        out.push((k + 1, -1.0));
    }
    out
}

/// Locates reference points in the fluid elements of a channel mesh.
#[derive(Debug, Clone)]
pub(crate) struct ChannelLocator {
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Fluid element of the logical grid cell (ei, ej) (cells inside the solid have none).
    cell: HashMap<(usize, usize), usize>,
}

impl ChannelLocator {
    pub fn new(mesh: &ChannelMesh) -> Self {
        let mut cell = HashMap::new();
        for (e, el) in mesh.fluid.elems.iter().enumerate() {
            let (i, j) = mesh.grid_index(el[0]);
            cell.entry((i / 2, j / 2)).or_insert(e);
        }
        ChannelLocator { xs: mesh.xs.clone(), ys: mesh.ys.clone(), cell }
    }

    /// A fluid element containing the reference point p and its parametric
    /// coordinates (xi, eta); None outside the fluid.
    pub(crate) fn locate(&self, p: [f64; 2]) -> Option<(usize, f64, f64)> {
        for (ei, xi) in intervals(&self.xs, p[0]) {
            for &(ej, eta) in &intervals(&self.ys, p[1]) {
                if let Some(&e) = self.cell.get(&(ei, ej)) {
                    return Some((e, xi, eta));
                }
            }
        }
        None
    }
}

/// The Q9 field with nodal values `f(node)` of element `el` at (xi, eta).
pub(crate) fn q9_value(el: &[usize; 9], xi: f64, eta: f64, f: impl Fn(usize) -> f64) -> f64 {
    let (wx, wy) = (quadratic_weights(xi), quadratic_weights(eta));
    let mut v = 0.0;
    for j in 0..3 {
        for i in 0..3 {
            v += f(el[3 * j + i]) * wx[i] * wy[j];
        }
    }
    v
}

/// The Q4 field on the corners (local nodes 0, 2, 6, 8) of element `el` at (xi, eta).
pub(crate) fn q4_value(el: &[usize; 9], xi: f64, eta: f64, f: impl Fn(usize) -> f64) -> f64 {
    let (wx, wy) = (linear_weights(xi), linear_weights(eta));
    f(el[0]) * wx[0] * wy[0] + f(el[2]) * wx[1] * wy[0] + f(el[6]) * wx[0] * wy[1] + f(el[8]) * wx[1] * wy[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_interpolate_polynomials() {
        // quadratic weights reproduce t^2, linear weights t
        for &t in &[-1.0, -0.3, 0.0, 0.7, 1.0] {
            let w = quadratic_weights(t);
            let q: f64 = w.iter().zip([1.0, 0.0, 1.0]).map(|(a, b)| a * b).sum();
            assert!((q - t * t).abs() < 1e-15);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            let l = linear_weights(t);
            assert!((l[1] - l[0] - t).abs() < 1e-15);
        }
    }

    #[test]
    fn intervals_at_shared_stations() {
        let s = [0.0, 0.5, 2.0];
        assert_eq!(intervals(&s, 0.25), vec![(0, 0.0)]);
        let two = intervals(&s, 0.5);
        assert_eq!(two.len(), 2);
        assert!(two.contains(&(1, -1.0)) && two.contains(&(0, 1.0)));
        assert!(intervals(&s, 2.5).is_empty());
        assert_eq!(intervals(&s, 2.0), vec![(1, 1.0)]);
    }
}
