//! The algebraic node update both moving meshes share (the channel's plate
//! block and the Turek-Hron flag's blocks).
//!
//! Every fluid node n moves as an affine function of the control points P_k
//! (the interface nodes of the plate or the flag):
//!
//!   x_n(P) = c_n + sum_k w_nk P_k,        dx_n/dt = sum_k w_nk dP_k/dt,
//!
//! with the weights w_nk of the block's transfinite interpolation (a fixed
//! node has none). [`NodeUpdate`] stores the rows (w_n., c_n) and the control
//! point a node sits on; a mesh implements [`MovingMesh`] by handing out its
//! update and the reference positions X_k of its controls, and gets the node
//! positions, rates and weights from it.

/// An affine expression c + sum w_k P_k of the control points.
#[derive(Debug, Clone, Default)]
pub(crate) struct Affine {
    pub w: Vec<(usize, f64)>,
    pub c: [f64; 2],
}

impl Affine {
    pub fn constant(c: [f64; 2]) -> Self {
        Affine { w: vec![], c }
    }
    pub fn control(k: usize) -> Self {
        Affine { w: vec![(k, 1.0)], c: [0.0; 2] }
    }
    /// (1 - s) self + s * point
    pub(crate) fn blend(&self, s: f64, pt: [f64; 2]) -> Self {
        Affine {
            w: self.w.iter().map(|&(k, w)| (k, (1.0 - s) * w)).filter(|p| p.1 != 0.0).collect(),
            c: [(1.0 - s) * self.c[0] + s * pt[0], (1.0 - s) * self.c[1] + s * pt[1]],
        }
    }
    /// self += s other
    pub fn add(&mut self, other: &Affine, s: f64) {
        if s == 0.0 {
            return;
        }
        self.c[0] += s * other.c[0];
        self.c[1] += s * other.c[1];
        for &(k, w) in &other.w {
            match self.w.iter_mut().find(|p| p.0 == k) {
                Some(p) => p.1 += s * w,
                None => self.w.push((k, s * w)),
            }
        }
    }
    /// Drop weights cancelled to round-off, sort by control.
    pub(crate) fn compact(&mut self) {
        self.w.retain(|p| p.1.abs() > 1e-14);
        self.w.sort_by_key(|p| p.0);
    }
    pub fn eval(&self, p: &[[f64; 2]]) -> [f64; 2] {
        let mut x = self.c;
        for &(k, w) in &self.w {
            x[0] += w * p[k][0];
            x[1] += w * p[k][1];
        }
        x
    }
}

/// The rows x_n = c_n + sum_k w_nk P_k of every node (compressed by node).
#[derive(Debug, Clone)]
pub struct NodeUpdate {
    ptr: Vec<usize>,
    w: Vec<(usize, f64)>,
    c: Vec<[f64; 2]>,
    /// The control point a node sits on (usize::MAX: none).
    node_control: Vec<usize>,
}

impl NodeUpdate {
    /// The update of one expression per node; `node_control[n]` the control
    /// point node n sits on (usize::MAX: none).
    pub(crate) fn new(exprs: &[Affine], node_control: Vec<usize>) -> Self {
        let mut ptr = vec![0usize];
        let mut w = Vec::new();
        let mut c = Vec::with_capacity(exprs.len());
        for e in exprs {
            w.extend_from_slice(&e.w);
            ptr.push(w.len());
            c.push(e.c);
        }
        NodeUpdate { ptr, w, c, node_control }
    }
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.c.len()
    }
    /// Row of node n: (weights, c).
    pub fn weights(&self, n: usize) -> (&[(usize, f64)], [f64; 2]) {
        (&self.w[self.ptr[n]..self.ptr[n + 1]], self.c[n])
    }
    /// The control point node n sits on.
    pub fn node_control(&self, n: usize) -> Option<usize> {
        let k = self.node_control[n];
        (k != usize::MAX).then_some(k)
    }
    /// Number of nodes that move with the controls.
    pub fn n_moving(&self) -> usize {
        (0..self.n_nodes()).filter(|&n| self.ptr[n + 1] > self.ptr[n]).count()
    }
    /// sum_k w_nk v_k (+ c_n when `affine`) for every node.
    fn apply(&self, v: &[[f64; 2]], affine: bool) -> Vec<[f64; 2]> {
        (0..self.n_nodes())
            .map(|n| {
                let (w, c) = self.weights(n);
                let mut x = if affine { c } else { [0.0; 2] };
                for &(k, wk) in w {
                    x[0] += wk * v[k][0];
                    x[1] += wk * v[k][1];
                }
                x
            })
            .collect()
    }
}

/// A mesh whose nodes follow control points through a [`NodeUpdate`].
pub trait MovingMesh {
    /// The node update.
    fn node_update(&self) -> &NodeUpdate;
    /// Reference positions X_k of the control points.
    fn reference_controls(&self) -> Vec<[f64; 2]>;
    /// Node update of node n: x_n = c + sum_(k, w) w P_k. Returns (weights, c).
    fn update_weights(&self, n: usize) -> (&[(usize, f64)], [f64; 2]) {
        self.node_update().weights(n)
    }
    /// The control point a node sits on.
    fn node_control(&self, n: usize) -> Option<usize> {
        self.node_update().node_control(n)
    }
    /// Node positions for control positions `p` (the node update).
    fn positions(&self, p: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.node_update().apply(p, true)
    }
    /// Rates of the node positions for control rates `pd` (linear part of the update).
    fn position_rates(&self, pd: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.node_update().apply(pd, false)
    }
}
