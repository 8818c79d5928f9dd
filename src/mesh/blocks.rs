//! Multi-block structured nine-node (Q9) meshes with an algebraic node
//! update: the generic builder behind the Turek-Hron fluid mesh
//! (`mesh::turek_hron`), for any scene whose domain is a union of
//! four-sided blocks.
//!
//! Nodes are kept as affine expressions (`mesh::node_update::Affine`) in
//! the control points P_k (nodes 0 .. nc, the moving interface):
//!
//!   x_n = c_n + sum_k w_nk P_k              (same scalar weight for x and y),
//!
//! so every node position, and hence the node update of a moving mesh, is
//! algebraic in the controls; a fixed node has no weights. The reference
//! mesh is the expressions evaluated at the reference controls.
//!
//! Edges join two vertices and carry the node parameters f_0 = 0 < f_1 <
//! ... < f_m = 1 (element vertices and midpoints, m even; `node_fractions`
//! of the element stations) and an optional boundary tag. An edge is
//!
//! * a fixed curve c(f) through both end vertices (nodes c(f_i), constant),
//! * existing nodes (e.g. the control points of an interface face), or
//! * a straight segment between its end vertices that moves with them:
//!   x_i = (1 - f_i) x_a + f_i x_b.
//!
//! Each edge is stored once; a block reads its four sides from the shared
//! edges (reversed when traversed backwards, f -> 1 - f), so neighbouring
//! blocks share their side nodes and the mesh conforms. Opposite sides of a
//! block must have the same parameters s_i (bottom, top) and t_j (left,
//! right); the interior nodes are the discrete transfinite (Coons)
//! interpolation of the four sides,
//!
//!   x(s, t) = (1 - t) x_bot(s) + t x_top(s) + (1 - s) x_left(t) + s x_right(t)
//!           - (1 - s)(1 - t) x_00 - s (1 - t) x_10 - (1 - s) t x_01 - s t x_11,
//!
//! x_00 ... x_11 the block corners, evaluated on the expressions (so it is
//! affine in P_k as well). The elements of a block are its ns x nt tensor
//! product cells in row order (s fastest), local node 3 b + a at grid node
//! (2 e_s + a, 2 e_t + b), and counter-clockwise: if the signed area of the
//! block's boundary ring (bottom, right, top reversed, left reversed) at the
//! reference controls, A = 1/2 sum_k (x_k y_(k+1) - x_(k+1) y_k), is
//! negative, the local s order is reversed in every element (a -> 2 - a).

#![warn(missing_docs)]

use crate::error::{Result, VelumError};
use crate::mesh::node_update::Affine;
use std::collections::HashMap;

/// A block of the mesh.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BlockInfo {
    /// The block's name (in figures and errors).
    pub name: &'static str,
    /// Elements first .. first + ns * nt of the mesh.
    pub first_element: usize,
    /// Elements along s (bottom side) ...
    pub ns: usize,
    /// ... and along t (left side).
    pub nt: usize,
    /// Some node of the block moves with the control points (the flag, for Turek-Hron).
    pub moving: bool,
}

/// A block side: its nodes from the start vertex to the end vertex and their parameters.
#[derive(Debug, Clone)]
pub(crate) struct Edge<T> {
    pub(crate) frac: Vec<f64>,
    pub(crate) nodes: Vec<usize>,
    pub(crate) tag: Option<T>,
}

/// How an edge's nodes between its end vertices are made.
pub(crate) enum Side<'a> {
    /// A fixed curve c(f), f in [0, 1], through both end vertices.
    Curve(&'a dyn Fn(f64) -> [f64; 2]),
    /// Existing nodes (e.g. control points: the flag faces), ends included.
    Nodes(Vec<usize>),
    /// Straight segment between the end vertices (moves with them).
    Interp,
}

/// A block mesh under construction: node expressions, edges, elements, blocks.
pub(crate) struct Builder<T> {
    /// Error context ("<scene> mesh").
    context: &'static str,
    /// Node expressions in the control points (nodes 0 .. nc are the controls).
    pub(crate) exprs: Vec<Affine>,
    reference_controls: Vec<[f64; 2]>,
    pub(crate) edges: Vec<Edge<T>>,
    edge_of: HashMap<(usize, usize), usize>,
    pub(crate) elems: Vec<[usize; 9]>,
    pub(crate) blocks: Vec<BlockInfo>,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl<T> Builder<T> {
    /// Nodes 0 .. nc are the control points; errors name `context`.
    pub(crate) fn new(context: &'static str, reference_controls: Vec<[f64; 2]>) -> Self {
        let exprs = (0..reference_controls.len()).map(Affine::control).collect();
        Builder { context, exprs, reference_controls, edges: vec![], edge_of: HashMap::new(), elems: vec![], blocks: vec![] }
    }
    /// Reference position of node n.
    pub(crate) fn reference(&self, n: usize) -> [f64; 2] {
        self.exprs[n].eval(&self.reference_controls)
    }
    /// A new fixed node at p.
    pub(crate) fn vertex(&mut self, p: [f64; 2]) -> usize {
        self.exprs.push(Affine::constant(p));
        self.exprs.len() - 1
    }
    /// Edge from vertex a to vertex b with node parameters `frac`.
    pub(crate) fn edge(&mut self, a: usize, b: usize, frac: Vec<f64>, side: Side<'_>, tag: Option<T>) -> Result<()> {
        let context = self.context;
        let err = |m: String| Err(VelumError::solver(context, m));
        if frac.len() < 3 || frac.len().is_multiple_of(2) || frac[0] != 0.0 || frac[frac.len() - 1] != 1.0 {
            return err(format!("edge {a}-{b}: bad parameter list (length {})", frac.len()));
        }
        if self.edge_of.contains_key(&(a, b)) || self.edge_of.contains_key(&(b, a)) {
            return err(format!("edge {a}-{b} defined twice"));
        }
        let m = frac.len();
        let mut nodes = vec![a];
        match side {
            Side::Curve(c) => {
                let tol = 1e-12 * (1.0 + dist(self.reference(a), self.reference(b)));
                if dist(c(0.0), self.reference(a)) > tol || dist(c(1.0), self.reference(b)) > tol {
                    return err(format!("edge {a}-{b}: the curve misses an end vertex"));
                }
                for &f in &frac[1..m - 1] {
                    nodes.push(self.vertex(c(f)));
                }
            }
            Side::Nodes(list) => {
                if list.len() != m || list[0] != a || list[m - 1] != b {
                    return err(format!("edge {a}-{b}: {} nodes for {m} parameters", list.len()));
                }
                nodes = list[..m - 1].to_vec();
            }
            Side::Interp => {
                let (ea, eb) = (self.exprs[a].clone(), self.exprs[b].clone());
                for &f in &frac[1..m - 1] {
                    let mut e = Affine::default();
                    e.add(&ea, 1.0 - f);
                    e.add(&eb, f);
                    e.compact();
                    self.exprs.push(e);
                    nodes.push(self.exprs.len() - 1);
                }
            }
        }
        nodes.push(b);
        self.edge_of.insert((a, b), self.edges.len());
        self.edges.push(Edge { frac, nodes, tag });
        Ok(())
    }
    /// Side from a to b: nodes and parameters in that direction.
    fn side(&self, a: usize, b: usize) -> Result<(Vec<usize>, Vec<f64>)> {
        if let Some(&e) = self.edge_of.get(&(a, b)) {
            return Ok((self.edges[e].nodes.clone(), self.edges[e].frac.clone()));
        }
        if let Some(&e) = self.edge_of.get(&(b, a)) {
            let ed = &self.edges[e];
            return Ok((ed.nodes.iter().rev().copied().collect(), ed.frac.iter().rev().map(|f| 1.0 - f).collect()));
        }
        Err(VelumError::solver(self.context, format!("no edge between vertices {a} and {b}")))
    }
    /// Block with corners c00, c10, c11, c01 (s from c00 to c10, t from c00 to c01).
    pub(crate) fn block(&mut self, name: &'static str, c: [usize; 4]) -> Result<()> {
        let [c00, c10, c11, c01] = c;
        let (bot, sb) = self.side(c00, c10)?;
        let (top, st) = self.side(c01, c11)?;
        let (left, tl) = self.side(c00, c01)?;
        let (right, tr) = self.side(c10, c11)?;
        let same = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        if !same(&sb, &st) || !same(&tl, &tr) {
            return Err(VelumError::solver(self.context, format!("block {name}: opposite sides have different parameters")));
        }
        let (ni, nj) = (sb.len(), tl.len());
        let mut grid = vec![usize::MAX; ni * nj];
        for i in 0..ni {
            grid[i] = bot[i];
            grid[(nj - 1) * ni + i] = top[i];
        }
        for j in 0..nj {
            grid[j * ni] = left[j];
            grid[j * ni + ni - 1] = right[j];
        }
        let corners = [self.exprs[c00].clone(), self.exprs[c10].clone(), self.exprs[c01].clone(), self.exprs[c11].clone()];
        for j in 1..nj - 1 {
            for i in 1..ni - 1 {
                let (s, t) = (sb[i], tl[j]);
                let mut e = Affine::default();
                e.add(&self.exprs[bot[i]].clone(), 1.0 - t);
                e.add(&self.exprs[top[i]].clone(), t);
                e.add(&self.exprs[left[j]].clone(), 1.0 - s);
                e.add(&self.exprs[right[j]].clone(), s);
                e.add(&corners[0], -(1.0 - s) * (1.0 - t));
                e.add(&corners[1], -s * (1.0 - t));
                e.add(&corners[2], -(1.0 - s) * t);
                e.add(&corners[3], -s * t);
                e.compact();
                self.exprs.push(e);
                grid[j * ni + i] = self.exprs.len() - 1;
            }
        }
        // orientation from the signed area of the boundary polygon
        let mut ring: Vec<usize> = bot.clone();
        ring.extend(right[1..].iter());
        ring.extend(top.iter().rev().skip(1));
        ring.extend(left.iter().rev().skip(1));
        let pts: Vec<[f64; 2]> = ring.iter().map(|&n| self.reference(n)).collect();
        let area: f64 = (0..pts.len())
            .map(|k| {
                let (p, q) = (pts[k], pts[(k + 1) % pts.len()]);
                p[0] * q[1] - q[0] * p[1]
            })
            .sum::<f64>()
            * 0.5;
        let flip = area < 0.0;
        let (ns, nt) = ((ni - 1) / 2, (nj - 1) / 2);
        let first = self.elems.len();
        for ej in 0..nt {
            for ei in 0..ns {
                let mut el = [0usize; 9];
                for b in 0..3 {
                    for a in 0..3 {
                        let ia = if flip { 2 - a } else { a };
                        el[3 * b + a] = grid[(2 * ej + b) * ni + 2 * ei + ia];
                    }
                }
                self.elems.push(el);
            }
        }
        let moving = grid.iter().any(|&n| !self.exprs[n].w.is_empty());
        self.blocks.push(BlockInfo { name, first_element: first, ns, nt, moving });
        Ok(())
    }
}

/// Node parameters (vertices and midpoints) of stations st, as fractions of [st_0, st_n].
pub(crate) fn node_fractions(st: &[f64]) -> Vec<f64> {
    let (a, b) = (st[0], st[st.len() - 1]);
    let f = |x: f64| (x - a) / (b - a);
    let mut v = vec![0.0];
    for w in st.windows(2) {
        v.push(f(0.5 * (w[0] + w[1])));
        v.push(f(w[1]));
    }
    let n = v.len();
    v[n - 1] = 1.0;
    v
}
