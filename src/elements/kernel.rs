//! The element-kernel interface between physics and assembly.
//!
//! A kernel maps the local values q_e of an element's raw degrees of freedom
//! and their rates dq_e/dt to r_e (length n_local) and, when asked, to
//! K_e = dr_e/dq_e and C_e = dr_e/d(dq_e/dt) (n_local x n_local, row-major);
//! [`fd_check_element`] compares K_e, C_e with central differences of r_e:
//! K_fd[i][j] = (r_i(q + h e_j) - r_i(q - h e_j)) / 2h, h = eps (1 + |q_j|).

/// Output buffers of one element evaluation.
#[derive(Debug, Clone, Default)]
pub struct ElemOut {
    /// Residual r_e (n_local).
    pub r: Vec<f64>,
    /// K_e = dr_e/dq_e, row-major n_local x n_local.
    pub k: Vec<f64>,
    /// C_e = dr_e/d(dq_e/dt), row-major n_local x n_local.
    pub c: Vec<f64>,
    /// Whether K_e and C_e are wanted (kernels may skip them otherwise).
    pub want_mats: bool,
}

impl ElemOut {
    /// Zeroed buffers for an element with `n` local dofs.
    pub fn new(n: usize) -> Self {
        ElemOut { r: vec![0.0; n], k: vec![0.0; n * n], c: vec![0.0; n * n], want_mats: true }
    }
    /// Resize (if needed) and zero.
    pub fn reset(&mut self, n: usize, want_mats: bool) {
        self.want_mats = want_mats;
        if self.r.len() != n {
            self.r.resize(n, 0.0);
            self.k.resize(n * n, 0.0);
            self.c.resize(n * n, 0.0);
        }
        self.r.iter_mut().for_each(|x| *x = 0.0);
        if want_mats {
            self.k.iter_mut().for_each(|x| *x = 0.0);
            self.c.iter_mut().for_each(|x| *x = 0.0);
        }
    }
}

/// An element kernel. `e` is the element's index within its block; kernels
/// keep any per-element data (reference geometry, loads) themselves.
pub trait Kernel: Send + Sync {
    /// Number of local raw dofs per element.
    fn n_local(&self) -> usize;
    /// Fill `out.r` (and `out.k`, `out.c` when `out.want_mats`), which arrive zeroed.
    fn eval(&self, e: usize, q: &[f64], qdot: &[f64], out: &mut ElemOut);
    /// Short name for diagnostics (e.g. "beam", "fluid").
    fn name(&self) -> &str;
}

/// Finite-difference check of one element: compares K_e and C_e with central
/// differences of r_e. Returns (max relative error of K, of C), each relative to
/// the largest entry of the respective matrix.
pub fn fd_check_element(kernel: &dyn Kernel, e: usize, q: &[f64], qdot: &[f64], eps: f64) -> (f64, f64) {
    let n = kernel.n_local();
    let mut out = ElemOut::new(n);
    kernel.eval(e, q, qdot, &mut out);
    let k = out.k.clone();
    let c = out.c.clone();
    let mut kfd = vec![0.0; n * n];
    let mut cfd = vec![0.0; n * n];
    let mut qp = q.to_vec();
    let mut vp = qdot.to_vec();
    let mut op = ElemOut::new(n);
    let mut om = ElemOut::new(n);
    for j in 0..n {
        let h = eps * (1.0 + q[j].abs());
        qp[j] = q[j] + h;
        op.reset(n, false);
        kernel.eval(e, &qp, qdot, &mut op);
        qp[j] = q[j] - h;
        om.reset(n, false);
        kernel.eval(e, &qp, qdot, &mut om);
        qp[j] = q[j];
        for i in 0..n {
            kfd[i * n + j] = (op.r[i] - om.r[i]) / (2.0 * h);
        }
        let h = eps * (1.0 + qdot[j].abs());
        vp[j] = qdot[j] + h;
        op.reset(n, false);
        kernel.eval(e, q, &vp, &mut op);
        vp[j] = qdot[j] - h;
        om.reset(n, false);
        kernel.eval(e, q, &vp, &mut om);
        vp[j] = qdot[j];
        for i in 0..n {
            cfd[i * n + j] = (op.r[i] - om.r[i]) / (2.0 * h);
        }
    }
    let rel = |a: &[f64], b: &[f64]| {
        let scale = a.iter().chain(b.iter()).fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
        a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
    };
    (rel(&k, &kfd), rel(&c, &cfd))
}
