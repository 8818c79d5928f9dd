//! Structured rectangles of nine-node elements: the streamwise-periodic
//! channel of the Orr-Sommerfeld case and the meshes of the fluid tests.
//!
//! The rectangle [x_0, x_1] x [y_0, y_1] is cut at element edges `xs`, `ys`;
//! node (I, J) of the logical grid (I = 0..=2 nx, J = 0..=2 ny, odd indices at
//! edge midpoints) has id J (2 nx + 1) + I. Boundary sets: left (x = x_0),
//! right, bottom, top. For a periodic box, `periodic_pairs` lists (right node,
//! left node) of the same row.

use super::channel::FluidMesh;
use crate::error::{Result, VelumError};

/// A structured rectangle mesh.
#[derive(Debug, Clone)]
pub struct RectMesh {
    pub fluid: FluidMesh,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub left: Vec<usize>,
    pub right: Vec<usize>,
    pub bottom: Vec<usize>,
    pub top: Vec<usize>,
}

impl RectMesh {
    /// Mesh with element edges `xs` (x) and `ys` (y), both strictly increasing.
    pub fn new(xs: Vec<f64>, ys: Vec<f64>) -> Result<Self> {
        if xs.len() < 2 || ys.len() < 2 || xs.windows(2).any(|w| !(w[1] > w[0])) || ys.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(VelumError::solver("rect mesh", "element edges must be strictly increasing, at least one element per direction"));
        }
        let nx = xs.len() - 1;
        let ny = ys.len() - 1;
        let gx: Vec<f64> = (0..=2 * nx).map(|i| if i % 2 == 0 { xs[i / 2] } else { 0.5 * (xs[i / 2] + xs[i / 2 + 1]) }).collect();
        let gy: Vec<f64> = (0..=2 * ny).map(|j| if j % 2 == 0 { ys[j / 2] } else { 0.5 * (ys[j / 2] + ys[j / 2 + 1]) }).collect();
        let ni = 2 * nx + 1;
        let id = |i: usize, j: usize| j * ni + i;
        let mut nodes = Vec::with_capacity(ni * (2 * ny + 1));
        for &y in &gy {
            for &x in &gx {
                nodes.push([x, y]);
            }
        }
        let elems = super::q9_grid(nx, ny, id);
        let nj = 2 * ny + 1;
        let left = (0..nj).map(|j| id(0, j)).collect();
        let right = (0..nj).map(|j| id(ni - 1, j)).collect();
        let bottom = (0..ni).map(|i| id(i, 0)).collect();
        let top = (0..ni).map(|i| id(i, nj - 1)).collect();
        Ok(RectMesh { fluid: FluidMesh::new(nodes, elems)?, xs, ys, left, right, bottom, top })
    }

    /// Uniform nx x ny mesh of [x0, x1] x [y0, y1].
    pub fn uniform(x0: f64, x1: f64, y0: f64, y1: f64, nx: usize, ny: usize) -> Result<Self> {
        let xs = (0..=nx).map(|i| x0 + (x1 - x0) * i as f64 / nx.max(1) as f64).collect();
        let ys = (0..=ny).map(|j| y0 + (y1 - y0) * j as f64 / ny.max(1) as f64).collect();
        Self::new(xs, ys)
    }

    /// Number of node columns (2 nx + 1).
    pub(crate) fn node_columns(&self) -> usize {
        2 * (self.xs.len() - 1) + 1
    }

    /// (right node, left node) pairs of the same row, for streamwise periodicity.
    pub(crate) fn periodic_pairs(&self) -> Vec<(usize, usize)> {
        self.right.iter().copied().zip(self.left.iter().copied()).collect()
    }

    /// Move the corner nodes (even grid indices) by `f` and put every other
    /// node at the bilinear interpolation of its element's corners (edge
    /// midpoints, element centres): the elements stay straight-sided and the
    /// geometry is bilinear in the reference coordinates.
    pub fn distort_corners(&mut self, f: impl Fn([f64; 2]) -> [f64; 2]) {
        let ni = self.node_columns();
        let nj = 2 * (self.ys.len() - 1) + 1;
        let nodes = &mut self.fluid.nodes;
        for j in (0..nj).step_by(2) {
            for i in (0..ni).step_by(2) {
                nodes[j * ni + i] = f(nodes[j * ni + i]);
            }
        }
        for j in 0..nj {
            for i in 0..ni {
                let (io, jo) = (i % 2 == 1, j % 2 == 1);
                if !io && !jo {
                    continue;
                }
                let mut acc = [0.0; 2];
                let mut cnt = 0.0;
                for di in if io { vec![i - 1, i + 1] } else { vec![i] } {
                    for dj in if jo { vec![j - 1, j + 1] } else { vec![j] } {
                        let p = nodes[dj * ni + di];
                        acc[0] += p[0];
                        acc[1] += p[1];
                        cnt += 1.0;
                    }
                }
                nodes[j * ni + i] = [acc[0] / cnt, acc[1] / cnt];
            }
        }
    }

    /// Move every node by `f` (curved, isoparametric elements).
    pub fn distort_all(&mut self, f: impl Fn([f64; 2]) -> [f64; 2]) {
        for p in self.fluid.nodes.iter_mut() {
            *p = f(*p);
        }
    }
}
