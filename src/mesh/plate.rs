//! Structured nine-node mesh of the 2-d plate (tensor product of stations).
//!
//! Element edges lie at the stations x_0 < ... < x_nx (along the plate) and
//! y_0 < ... < y_ny (across the thickness); each element is a nine-node
//! rectangle with midside nodes at the mid-stations. Nodes form a grid of
//! (2 nx + 1) columns by (2 ny + 1) rows:
//!
//!   node(c, r) = c (2 ny + 1) + r,    c = 0 .. 2 nx (x),  r = 0 .. 2 ny (y)
//!
//! (column-major: consecutive nodes run across the thickness, which keeps the
//! natural bandwidth small).
//!
//! Element (ex, ey) is number ey nx + ex; its local node 3 j + i (i along x, j
//! along y, the Q9 kernel's order) is node(2 ex + i, 2 ey + j).
//! Faces (node lists include the corners):
//!   bottom  r = 0,      ordered by increasing x
//!   top     r = 2 ny,   ordered by increasing x
//!   tip     c = 2 nx,   ordered by increasing y
//!   clamped c = 0,      ordered by increasing y
//! Raw-dof layout for any model that embeds the plate: node i owns the raw
//! dofs base + 4 i + [0, 1, 2, 3] = [X, Y, VX, VY] (see
//! [`PlateMesh::element_raw_dofs`] / [`PlateMesh::edge_raw_dofs`]).
//!
//! The graded constructor puts a geometric sequence of element lengths along
//! x (ratio `grading` = largest / smallest, smallest at the clamp x = x_0) and
//! uniform stations across the thickness, centred on y = 0; `graded_xy` also
//! grades across the thickness, symmetrically towards both faces.

use crate::elements::SOLID_DOFS_PER_NODE as DOFS_PER_NODE;
use crate::error::{Result, VelumError};
use crate::mesh::grading::{graded, Fine};

/// A face of the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    Bottom,
    Top,
    Tip,
    Clamped,
}

/// The plate mesh.
#[derive(Debug, Clone)]
pub struct PlateMesh {
    pub x_stations: Vec<f64>,
    pub y_stations: Vec<f64>,
    pub nx: usize,
    pub ny: usize,
    /// Reference coordinates of every node.
    pub nodes: Vec<[f64; 2]>,
    /// Nine node indices per element (local order 3 j + i).
    pub elements: Vec<[usize; 9]>,
}

fn check_stations(name: &str, s: &[f64]) -> Result<()> {
    if s.len() < 2 {
        return Err(VelumError::case(format!("mesh.{name}"), format!("needs at least 2 stations (got {})", s.len())));
    }
    for w in s.windows(2) {
        if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
            return Err(VelumError::case(
                format!("mesh.{name}"),
                format!("stations must be finite and strictly increasing ({} then {})", w[0], w[1]),
            ));
        }
    }
    Ok(())
}

impl PlateMesh {
    /// Mesh from explicit element-edge stations in x (along) and y (across).
    pub fn from_stations(x_stations: &[f64], y_stations: &[f64]) -> Result<Self> {
        check_stations("x_stations", x_stations)?;
        check_stations("y_stations", y_stations)?;
        let nx = x_stations.len() - 1;
        let ny = y_stations.len() - 1;
        let fine = |s: &[f64]| {
            let mut v = Vec::with_capacity(2 * s.len() - 1);
            for w in s.windows(2) {
                v.push(w[0]);
                v.push(0.5 * (w[0] + w[1]));
            }
            v.push(*s.last().unwrap());
            v
        };
        let xs = fine(x_stations);
        let ys = fine(y_stations);
        let mut nodes = Vec::with_capacity(xs.len() * ys.len());
        for &x in &xs {
            for &y in &ys {
                nodes.push([x, y]);
            }
        }
        let nr = 2 * ny + 1;
        let elements = super::q9_grid(nx, ny, |i, j| i * nr + j);
        Ok(PlateMesh { x_stations: x_stations.to_vec(), y_stations: y_stations.to_vec(), nx, ny, nodes, elements })
    }

    /// Plate [0, length] x [-thickness/2, thickness/2], nx elements along (graded
    /// towards x = 0 with ratio `grading` >= 1), ny uniform elements across.
    pub fn graded(length: f64, thickness: f64, nx: usize, ny: usize, grading: f64) -> Result<Self> {
        Self::graded_xy(length, thickness, nx, ny, grading, 1.0)
    }

    /// As [`PlateMesh::graded`], and across the thickness graded symmetrically
    /// towards both faces with ratio `grading_y` (largest / smallest; ny even
    /// when grading_y > 1). Refining at the faces and the clamp resolves the
    /// weak stress singularity of the clamped corners.
    pub(crate) fn graded_xy(length: f64, thickness: f64, nx: usize, ny: usize, grading: f64, grading_y: f64) -> Result<Self> {
        if nx == 0 {
            return Err(VelumError::case("mesh.nx", "must be at least 1"));
        }
        if ny == 0 {
            return Err(VelumError::case("mesh.ny", "must be at least 1"));
        }
        if !(grading.is_finite() && grading >= 1.0) {
            return Err(VelumError::case("mesh.grading", format!("must be >= 1 (got {grading})")));
        }
        if !(grading_y.is_finite() && grading_y >= 1.0) {
            return Err(VelumError::case("mesh.grading_y", format!("must be >= 1 (got {grading_y})")));
        }
        if !(length > 0.0 && thickness > 0.0) {
            return Err(VelumError::case("solid.length", "length and thickness must be positive"));
        }
        let xs = graded(0.0, length, nx, grading, Fine::Start);
        let ys: Vec<f64> = if grading_y > 1.0 {
            if !ny.is_multiple_of(2) {
                return Err(VelumError::case("mesh.grading_y", format!("needs an even mesh.ny (got {ny})")));
            }
            let half = graded(0.0, 0.5 * thickness, ny / 2, grading_y, Fine::End);
            let mut ys: Vec<f64> = half.iter().rev().map(|y| -y).collect();
            ys.extend(half.iter().skip(1));
            ys
        } else {
            (0..=ny).map(|j| -0.5 * thickness + thickness * j as f64 / ny as f64).collect()
        };
        Self::from_stations(&xs, &ys)
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// Node columns (2 nx + 1) and rows (2 ny + 1).
    pub fn grid(&self) -> (usize, usize) {
        (2 * self.nx + 1, 2 * self.ny + 1)
    }
    /// Node index of grid column c, row r.
    pub fn node(&self, c: usize, r: usize) -> usize {
        c * (2 * self.ny + 1) + r
    }
    /// Element index of element column ex, row ey.
    pub fn element(&self, ex: usize, ey: usize) -> usize {
        ey * self.nx + ex
    }
    /// Reference coordinates of node i.
    pub fn coords(&self, i: usize) -> [f64; 2] {
        self.nodes[i]
    }
    /// Reference coordinates of the nine nodes of element e (local order).
    pub(crate) fn element_coords(&self, e: usize) -> [[f64; 2]; 9] {
        let mut x = [[0.0; 2]; 9];
        for (a, &n) in self.elements[e].iter().enumerate() {
            x[a] = self.nodes[n];
        }
        x
    }
    /// Plate length x_nx - x_0 and thickness y_ny - y_0.
    pub fn length(&self) -> f64 {
        self.x_stations[self.nx] - self.x_stations[0]
    }
    pub fn thickness(&self) -> f64 {
        self.y_stations[self.ny] - self.y_stations[0]
    }
    /// Mid-thickness coordinate (y_0 + y_ny)/2.
    pub(crate) fn centre_y(&self) -> f64 {
        0.5 * (self.y_stations[0] + self.y_stations[self.ny])
    }

    /// Ordered node indices of a face (see module doc).
    pub(crate) fn face_nodes(&self, face: Face) -> Vec<usize> {
        let (nc, nr) = self.grid();
        match face {
            Face::Bottom => (0..nc).map(|c| self.node(c, 0)).collect(),
            Face::Top => (0..nc).map(|c| self.node(c, nr - 1)).collect(),
            Face::Tip => (0..nr).map(|r| self.node(nc - 1, r)).collect(),
            Face::Clamped => (0..nr).map(|r| self.node(0, r)).collect(),
        }
    }
    pub fn top_face(&self) -> Vec<usize> {
        self.face_nodes(Face::Top)
    }
    pub fn bottom_face(&self) -> Vec<usize> {
        self.face_nodes(Face::Bottom)
    }
    pub fn tip_face(&self) -> Vec<usize> {
        self.face_nodes(Face::Tip)
    }
    pub fn clamped_face(&self) -> Vec<usize> {
        self.face_nodes(Face::Clamped)
    }

    /// Three-node edges of a face, [end, midside, end], in the face's node order.
    pub fn face_edges(&self, face: Face) -> Vec<[usize; 3]> {
        let n = self.face_nodes(face);
        (0..(n.len() - 1) / 2).map(|k| [n[2 * k], n[2 * k + 1], n[2 * k + 2]]).collect()
    }
    /// Element adjacent to edge k of a face.
    pub fn face_element(&self, face: Face, k: usize) -> usize {
        match face {
            Face::Bottom => self.element(k, 0),
            Face::Top => self.element(k, self.ny - 1),
            Face::Tip => self.element(self.nx - 1, k),
            Face::Clamped => self.element(0, k),
        }
    }

    /// Raw dof of component k (0 X, 1 Y, 2 VX, 3 VY) of node i for a plate block starting at `base`.
    pub(crate) fn raw_dof(base: usize, node: usize, k: usize) -> usize {
        base + DOFS_PER_NODE * node + k
    }
    /// Raw dofs of all elements for the Q9 kernel (36 per element), block base `base`.
    pub(crate) fn element_raw_dofs(&self, base: usize) -> Vec<usize> {
        let mut raw = Vec::with_capacity(self.n_elements() * 36);
        for el in &self.elements {
            for &n in el {
                for k in 0..DOFS_PER_NODE {
                    raw.push(Self::raw_dof(base, n, k));
                }
            }
        }
        raw
    }
    /// Raw dofs of edges for the edge kernel (12 per edge).
    pub(crate) fn edge_raw_dofs(edges: &[[usize; 3]], base: usize) -> Vec<usize> {
        let mut raw = Vec::with_capacity(edges.len() * 12);
        for ed in edges {
            for &n in ed {
                for k in 0..DOFS_PER_NODE {
                    raw.push(Self::raw_dof(base, n, k));
                }
            }
        }
        raw
    }
    /// Number of raw dofs of the plate block.
    pub fn n_raw(&self) -> usize {
        DOFS_PER_NODE * self.n_nodes()
    }

    /// Element containing reference point (x, y) and its parametric coordinates
    /// (elements are axis-aligned rectangles with midside nodes at mid-stations,
    /// so the map is affine). Points outside are clamped to the mesh.
    pub(crate) fn locate(&self, x: f64, y: f64) -> (usize, f64, f64) {
        let find = |s: &[f64], v: f64| -> (usize, f64) {
            let n = s.len() - 1;
            let mut k = s.partition_point(|&t| t <= v).saturating_sub(1);
            if k >= n {
                k = n - 1;
            }
            let p = (2.0 * (v - s[k]) / (s[k + 1] - s[k]) - 1.0).clamp(-1.0, 1.0);
            (k, p)
        };
        let (ex, xi) = find(&self.x_stations, x);
        let (ey, eta) = find(&self.y_stations, y);
        (self.element(ex, ey), xi, eta)
    }

    /// Smallest and largest element length along x.
    pub(crate) fn dx_range(&self) -> (f64, f64) {
        self.x_stations.windows(2).map(|w| w[1] - w[0]).fold((f64::INFINITY, 0.0), |(a, b), d| (a.min(d), b.max(d)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn faces_and_numbering() {
        let m = PlateMesh::from_stations(&[0.0, 0.1, 0.3, 1.0], &[-0.02, 0.0, 0.02]).unwrap();
        assert_eq!(m.n_nodes(), 7 * 5);
        assert_eq!(m.n_elements(), 6);
        let top = m.top_face();
        assert_eq!(top.len(), 7);
        assert!(top.windows(2).all(|w| m.nodes[w[1]][0] > m.nodes[w[0]][0]));
        assert!(top.iter().all(|&n| (m.nodes[n][1] - 0.02).abs() < 1e-15));
        let tip = m.tip_face();
        assert_eq!(tip.len(), 5);
        assert!(tip.iter().all(|&n| (m.nodes[n][0] - 1.0).abs() < 1e-15));
        assert!(tip.windows(2).all(|w| m.nodes[w[1]][1] > m.nodes[w[0]][1]));
        assert!((m.nodes[m.node(3, 0)][0] - 0.2).abs() < 1e-15, "midside at the mid-station");
        let el = m.elements[m.element(1, 1)];
        assert_eq!(m.nodes[el[0]], [0.1, 0.0]);
        assert_eq!(m.nodes[el[8]], [0.3, 0.02]);
        let (e, xi, eta) = m.locate(0.2, 0.01);
        assert_eq!(e, m.element(1, 1));
        assert!(xi.abs() < 1e-14 && eta.abs() < 1e-14);
        assert!(PlateMesh::from_stations(&[0.0, 0.0, 1.0], &[0.0, 1.0]).is_err());
    }
}
