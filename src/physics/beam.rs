//! Geometrically nonlinear Kirchhoff-Love beam, first-order form (paper eq. 1).
//!
//! Lagrangian coordinate xi = undeformed arc length (a = 1, straight reference),
//! position R(xi, t), velocity V(xi, t). With A = R'.R', N = (-R'_y, R'_x)/sqrt(A),
//!   gamma = (A - 1)/2,   B = N . R'' = (R'_x R''_y - R'_y R''_x)/sqrt(A),   kappa = -B.
//! Weak form per element (test functions psi_m of the Hermite basis, component k):
//!   kinematic rows:  r_X = int psi_m (dR_k/dt - V_k) dxi
//!   momentum rows:   r_V = int [ Lambda^2 dV_k/dt psi_m + gamma dgamma/dd_km
//!                                + (h^2/12) B dB/dd_km - f sqrt(A) g_k psi_m ] dxi
//! where g = T/h is a fixed-direction traction per deformed length (load
//! factor f). This is eq. 1 divided through by the stretching stiffness; the
//! linearisation about the straight state is Euler-Bernoulli,
//! (h^2/12) w'''' + Lambda^2 w_tt = T_y/h, omega_n = b_n^2 (h/l^2)/sqrt(12 Lambda^2).
//! Mass matrix C = dr/d(dq/dt) is exact: the consistent Hermite mass in the
//! kinematic rows and Lambda^2 times it in the momentum rows.
//!
//! Local dofs (16): for node a in {0, 1}, offset 8a:
//!   [X, X', Y, Y', VX, VX', VY, VY'] (primes: d/dxi).

use crate::elements::hermite::{gauss01, hermite};
use crate::elements::jet::{Jet, Scalar};
use crate::elements::kernel::{ElemOut, Kernel};

/// Local index of the position dof of component k (0 = x, 1 = y) and Hermite function m.
#[inline]
pub fn pos(k: usize, m: usize) -> usize {
    8 * (m / 2) + 2 * k + (m % 2)
}
/// Local index of the velocity dof.
#[inline]
pub fn vel(k: usize, m: usize) -> usize {
    pos(k, m) + 4
}

/// One beam element: start coordinate and length.
#[derive(Debug, Clone, Copy)]
pub struct BeamElem {
    pub xi_a: f64,
    pub le: f64,
}

/// The beam kernel.
#[derive(Debug, Clone)]
pub struct BeamKernel {
    /// Thickness h (in the case's length unit).
    pub h: f64,
    /// Inertia parameter Lambda^2.
    pub lambda_sq: f64,
    pub elems: Vec<BeamElem>,
    gp: Vec<f64>,
    gw: Vec<f64>,
    /// Fixed-direction traction g = T/h per deformed length at each Gauss point of each element, at load factor 1.
    pub load: Vec<Vec<[f64; 2]>>,
    /// Load factor f.
    pub load_factor: f64,
}

impl BeamKernel {
    pub fn new(h: f64, lambda_sq: f64, elems: Vec<BeamElem>, n_gauss: usize) -> Self {
        let (gp, gw) = gauss01(n_gauss);
        let load = vec![vec![[0.0; 2]; gp.len()]; elems.len()];
        BeamKernel { h, lambda_sq, elems, gp, gw, load, load_factor: 0.0 }
    }

    /// Set the distributed load from a function g(xi) = T/h (at load factor 1).
    pub(crate) fn set_load(&mut self, g: impl Fn(f64) -> [f64; 2]) {
        for (e, el) in self.elems.iter().enumerate() {
            for (i, &s) in self.gp.iter().enumerate() {
                self.load[e][i] = g(el.xi_a + s * el.le);
            }
        }
    }

    /// Gauss points (local s in [0,1]) used by the kernel.
    pub(crate) fn gauss_points(&self) -> &[f64] {
        &self.gp
    }

    /// (kinetic, strain) energy of element e: Lambda^2/2 int V.V, int gamma^2/2 + h^2/24 B^2.
    pub fn energy(&self, e: usize, q: &[f64]) -> (f64, f64) {
        let el = self.elems[e];
        let mut kin = 0.0;
        let mut strain = 0.0;
        for (i, &s) in self.gp.iter().enumerate() {
            let hm = hermite(s, el.le);
            let w = self.gw[i] * el.le;
            let mut rp = [0.0; 2];
            let mut rpp = [0.0; 2];
            let mut v = [0.0; 2];
            for k in 0..2 {
                for m in 0..4 {
                    rp[k] += hm.dpsi[m] * q[pos(k, m)];
                    rpp[k] += hm.d2psi[m] * q[pos(k, m)];
                    v[k] += hm.psi[m] * q[vel(k, m)];
                }
            }
            let a = rp[0] * rp[0] + rp[1] * rp[1];
            let g = 0.5 * (a - 1.0);
            let b = (rp[0] * rpp[1] - rp[1] * rpp[0]) / a.sqrt();
            kin += w * 0.5 * self.lambda_sq * (v[0] * v[0] + v[1] * v[1]);
            strain += w * (0.5 * g * g + self.h * self.h / 24.0 * b * b);
        }
        (kin, strain)
    }

    /// Work rate of the external load on element e (f int sqrt(A) g . V).
    pub fn load_power(&self, e: usize, q: &[f64]) -> f64 {
        let el = self.elems[e];
        let mut p = 0.0;
        for (i, &s) in self.gp.iter().enumerate() {
            let hm = hermite(s, el.le);
            let w = self.gw[i] * el.le;
            let mut rp = [0.0; 2];
            let mut v = [0.0; 2];
            for k in 0..2 {
                for m in 0..4 {
                    rp[k] += hm.dpsi[m] * q[pos(k, m)];
                    v[k] += hm.psi[m] * q[vel(k, m)];
                }
            }
            let sa = (rp[0] * rp[0] + rp[1] * rp[1]).sqrt();
            let g = self.load[e][i];
            p += w * self.load_factor * sa * (g[0] * v[0] + g[1] * v[1]);
        }
        p
    }
}

/// Strain measures of one Gauss point and their first variations ([k][m]).
struct BeamPoint<T> {
    /// A = |R'|^2, sqrt(A), gamma = (A - 1)/2, c = R' x R'', B = c / sqrt(A)
    a: T,
    sa: T,
    gam: T,
    c: T,
    b: T,
    dg: [[T; 4]; 2],
    da: [[T; 4]; 2],
    dc: [[T; 4]; 2],
    db: [[T; 4]; 2],
}

impl BeamKernel {
    /// Add the residual of Gauss point ig of element e (Hermite values `hm`) to r.
    fn add_point_residual<T: Scalar>(
        &self,
        e: usize,
        ig: usize,
        hm: &crate::elements::hermite::Hermite,
        q: &[T],
        qd: &[T],
        r: &mut [T],
    ) -> BeamPoint<T> {
        let el = self.elems[e];
        let h2 = self.h * self.h / 12.0;
        let lam = self.lambda_sq;
        let f = self.load_factor;
        let w = self.gw[ig] * el.le;
        let (psi, dpsi, d2psi) = (hm.psi, hm.dpsi, hm.d2psi);
        let z = T::cst(0.0);
        let mut rp = [z; 2];
        let mut rpp = [z; 2];
        let mut xd = [z; 2];
        let mut v = [z; 2];
        let mut vd = [z; 2];
        for k in 0..2 {
            for m in 0..4 {
                rp[k] += q[pos(k, m)] * dpsi[m];
                rpp[k] += q[pos(k, m)] * d2psi[m];
                xd[k] += qd[pos(k, m)] * psi[m];
                v[k] += q[vel(k, m)] * psi[m];
                vd[k] += qd[vel(k, m)] * psi[m];
            }
        }
        let a = rp[0] * rp[0] + rp[1] * rp[1];
        let sa = a.sqrt();
        let gam = (a - 1.0) * 0.5;
        let c = rp[0] * rpp[1] - rp[1] * rpp[0];
        let b = c / sa;
        let g = self.load[e][ig];
        let mut dg = [[z; 4]; 2];
        let mut da = [[z; 4]; 2];
        let mut dc = [[z; 4]; 2];
        let mut db = [[z; 4]; 2];
        for m in 0..4 {
            for k in 0..2 {
                dg[k][m] = rp[k] * dpsi[m];
                da[k][m] = dg[k][m] * 2.0;
            }
            dc[0][m] = rpp[1] * dpsi[m] - rp[1] * d2psi[m];
            dc[1][m] = rp[0] * d2psi[m] - rpp[0] * dpsi[m];
            for k in 0..2 {
                db[k][m] = dc[k][m] / sa - b * da[k][m] / (a * 2.0);
            }
        }
        for k in 0..2 {
            for m in 0..4 {
                r[pos(k, m)] += (xd[k] - v[k]) * (w * psi[m]);
                r[vel(k, m)] += (vd[k] * lam * psi[m] + gam * dg[k][m] + b * h2 * db[k][m] - sa * f * g[k] * psi[m]) * w;
            }
        }
        BeamPoint { a, sa, gam, c, b, dg, da, dc, db }
    }
}

impl Kernel for BeamKernel {
    fn n_local(&self) -> usize {
        16
    }
    fn name(&self) -> &str {
        "beam"
    }

    fn eval_jet(&self, e: usize, q: &[Jet], qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        for (ig, &s) in self.gp.iter().enumerate() {
            let hm = hermite(s, self.elems[e].le);
            self.add_point_residual(e, ig, &hm, q, qd, r);
        }
        Some(true)
    }

    fn eval(&self, e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        const N: usize = 16;
        let el = self.elems[e];
        let h2 = self.h * self.h / 12.0;
        let lam = self.lambda_sq;
        let f = self.load_factor;
        for (ig, &s) in self.gp.iter().enumerate() {
            let hm = hermite(s, el.le);
            let w = self.gw[ig] * el.le;
            let (psi, dpsi, d2psi) = (hm.psi, hm.dpsi, hm.d2psi);
            let BeamPoint { a, sa, gam, c, b, dg, da, dc, db } = self.add_point_residual(e, ig, &hm, q, qd, &mut out.r);
            let g = self.load[e][ig];
            if !out.want_mats {
                continue;
            }
            let a32 = a * sa;
            let a52 = a32 * a;
            for k in 0..2 {
                for m in 0..4 {
                    let rpm = pos(k, m);
                    let rvm = vel(k, m);
                    for n in 0..4 {
                        let mm = w * psi[m] * psi[n];
                        out.c[rpm * N + pos(k, n)] += mm;
                        out.c[rvm * N + vel(k, n)] += lam * mm;
                        out.k[rpm * N + vel(k, n)] -= mm;
                    }
                    for l in 0..2 {
                        for n in 0..4 {
                            let cab = if k == 0 && l == 1 {
                                dpsi[m] * d2psi[n] - d2psi[m] * dpsi[n]
                            } else if k == 1 && l == 0 {
                                dpsi[n] * d2psi[m] - dpsi[m] * d2psi[n]
                            } else {
                                0.0
                            };
                            let aab = if k == l { 2.0 * dpsi[m] * dpsi[n] } else { 0.0 };
                            let d2b = cab / sa - 0.5 * dc[k][m] * da[l][n] / a32 - 0.5 * dc[l][n] * da[k][m] / a32 - 0.5 * c * aab / a32
                                + 0.75 * c * da[k][m] * da[l][n] / a52;
                            let d2g = if k == l { dpsi[m] * dpsi[n] } else { 0.0 };
                            let kk = dg[k][m] * dg[l][n] + gam * d2g + h2 * (db[k][m] * db[l][n] + b * d2b)
                                - f * (da[l][n] / (2.0 * sa)) * g[k] * psi[m];
                            out.k[rvm * N + pos(l, n)] += w * kk;
                        }
                    }
                }
            }
        }
    }
}

/// Point load of fixed direction on one node: residual -f P on the node's
/// momentum rows. Local dofs (2): [VX, VY] of the node (value dofs).
#[derive(Debug, Clone)]
pub struct PointLoad {
    /// (P/E_eff)/h at load factor 1, as a vector.
    pub p: [f64; 2],
    pub load_factor: f64,
}

impl Kernel for PointLoad {
    fn n_local(&self) -> usize {
        2
    }
    fn name(&self) -> &str {
        "point_load"
    }
    fn eval(&self, _e: usize, _q: &[f64], _qd: &[f64], out: &mut ElemOut) {
        out.r[0] -= self.load_factor * self.p[0];
        out.r[1] -= self.load_factor * self.p[1];
    }
    fn eval_jet(&self, _e: usize, _q: &[Jet], _qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        r[0] -= Jet::cst(self.load_factor * self.p[0]);
        r[1] -= Jet::cst(self.load_factor * self.p[1]);
        Some(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::kernel::fd_check_element;

    #[test]
    fn beam_element_jacobian_matches_finite_differences() {
        let mut k = BeamKernel::new(0.05, 0.7, vec![BeamElem { xi_a: 0.3, le: 0.25 }], 5);
        k.set_load(|x| [0.3 * x, 1.0 - x * x]);
        k.load_factor = 0.8;
        // a strongly deformed, stretched, rotated state with velocities
        let mut q = vec![0.0; 16];
        let mut qd = vec![0.0; 16];
        let vals = [0.31, 0.93, 0.02, 0.41, 0.52, 0.71, 0.2, 0.95];
        for a in 0..2 {
            for (i, v) in vals.iter().enumerate() {
                q[8 * a + i] = v * (1.0 + 0.3 * a as f64) + 0.01 * i as f64;
                qd[8 * a + i] = 0.1 * (i as f64 - 3.0) + 0.05 * a as f64;
            }
        }
        let (ek, ec) = fd_check_element(&k, 0, &q, &qd, 1e-6);
        assert!(ek < 1e-7, "K error {ek}");
        assert!(ec < 1e-7, "C error {ec}");
    }
}
