//! The element-kernel interface between physics and assembly.
//!
//! A kernel maps the local values q_e of an element's raw degrees of freedom
//! and their rates dq_e/dt to r_e (length n_local) and, when asked, to
//! K_e = dr_e/dq_e and C_e = dr_e/d(dq_e/dt) (n_local x n_local, row-major);
//! [`fd_check_element`] compares K_e, C_e with central differences of r_e:
//! K_fd[i][j] = (r_i(q + h e_j) - r_i(q - h e_j)) / 2h, h = eps (1 + |q_j|);
//! [`jet_check_element`] compares a kernel's Taylor-jet residual with central
//! differences of its exact K_e and C_e along the real and imaginary parts of
//! a complex direction (the second and third derivatives B and T).

use super::jet::Jet;
use faer::c64;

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
    /// Add r_e(q_e, dq_e/dt) in Taylor-jet arithmetic ([`crate::elements::jet`])
    /// to `r` (zeroed on entry): Some(true) done, Some(false) a degenerate element
    /// at the jets' values, None (the default) not implemented.
    fn eval_jet(&self, _e: usize, _q: &[Jet], _qdot: &[Jet], _r: &mut [Jet]) -> Option<bool> {
        None
    }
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

/// Check of a kernel's jet residual ([`Kernel::eval_jet`]) at (q, qdot) along
/// the complex direction V = (v, vdot): the z^2, z zb and z^2 zb coefficients
/// of r_e(Y0 + z V + zb Vb) against B(V, V)/2, B(V, Vb) and T(V, V, Vb)/2 from
/// central differences of K_e x + C_e xdot with step h along Re V and Im V.
/// Returns the largest difference relative to the largest coefficient, or None
/// when the kernel has no jets.
pub fn jet_check_element(kernel: &dyn Kernel, e: usize, q: &[f64], qdot: &[f64], v: &[c64], vdot: &[c64], h: f64) -> Option<f64> {
    use super::jet::{Z1ZB, Z2, Z2ZB};
    let n = kernel.n_local();
    let zero = c64::new(0.0, 0.0);
    let qj: Vec<Jet> = (0..n).map(|i| Jet::new([c64::new(q[i], 0.0), v[i], zero, v[i].conj(), zero, zero])).collect();
    let dj: Vec<Jet> = (0..n).map(|i| Jet::new([c64::new(qdot[i], 0.0), vdot[i], zero, vdot[i].conj(), zero, zero])).collect();
    let mut r = vec![Jet::default(); n];
    if kernel.eval_jet(e, &qj, &dj, &mut r) != Some(true) {
        return None;
    }
    // Kf(Y0 + s d) x for the real direction d and vector x
    let kf = |d: (&[f64], &[f64]), s: f64, x: (&[f64], &[f64])| -> Vec<f64> {
        let qp: Vec<f64> = (0..n).map(|i| q[i] + s * d.0[i]).collect();
        let vp: Vec<f64> = (0..n).map(|i| qdot[i] + s * d.1[i]).collect();
        let mut o = ElemOut::new(n);
        kernel.eval(e, &qp, &vp, &mut o);
        (0..n).map(|i| (0..n).map(|j| o.k[i * n + j] * x.0[j] + o.c[i * n + j] * x.1[j]).sum()).collect()
    };
    let (a, ad): (Vec<f64>, Vec<f64>) = (v.iter().map(|z| z.re).collect(), vdot.iter().map(|z| z.re).collect());
    let (b, bd): (Vec<f64>, Vec<f64>) = (v.iter().map(|z| z.im).collect(), vdot.iter().map(|z| z.im).collect());
    // (B(d, x), T(d, d, x)) by central differences
    let bt = |d: (&[f64], &[f64]), x: (&[f64], &[f64])| -> (Vec<f64>, Vec<f64>) {
        let (p, m, z) = (kf(d, h, x), kf(d, -h, x), kf(d, 0.0, x));
        ((0..n).map(|i| (p[i] - m[i]) / (2.0 * h)).collect(), (0..n).map(|i| (p[i] - 2.0 * z[i] + m[i]) / (h * h)).collect())
    };
    let (ra, rb) = ((&a[..], &ad[..]), (&b[..], &bd[..]));
    let (baa, taaa) = bt(ra, ra);
    let (bab, taab) = bt(ra, rb);
    let (bba, tbba) = bt(rb, ra);
    let (bbb, tbbb) = bt(rb, rb);
    let mut err = 0.0f64;
    let mut scale = 0.0f64;
    for i in 0..n {
        let want = [
            c64::new(baa[i] - bbb[i], bab[i] + bba[i]) * 0.5,
            c64::new(baa[i] + bbb[i], 0.0),
            c64::new(taaa[i] + tbba[i], taab[i] + tbbb[i]) * 0.5,
        ];
        let got = [r[i].0[Z2], r[i].0[Z1ZB], r[i].0[Z2ZB]];
        for k in 0..3 {
            err = err.max((want[k] - got[k]).norm());
            scale = scale.max(got[k].norm());
        }
    }
    Some(err / scale.max(1e-300))
}
