//! Taylor-Hood (Q2-Q1) ALE Navier-Stokes element, paper eqs 8-9.
//!
//! Nondimensional equations (length H, velocity U, time H/U, pressure mu U/H):
//!
//!   Re (St du/dt|_x + (u . grad) u) = div(-p I + grad u + grad u^T) + f,   div u = 0,
//!
//! written on a moving mesh (ALE): with du/dt the rate at a fixed mesh point and
//! x_dot the nodal mesh velocity (in units of U/(H/T) i.e. dx/dt on the time
//! scale of the case), du/dt|_x = du/dt|_mesh - x_dot . grad u, so the weak form
//! per element is
//!
//!   r_u,(a,i) = int [ Re (St du_i/dt - (w . grad) u_i + (u . grad) u_i) phi_a
//!                     + (d_j u_i + d_i u_j) d_j phi_a - p d_i phi_a - f_i phi_a ] dx
//!   r_p,c     = - int psi_c div u dx
//!
//! with w = St x_dot the mesh velocity in velocity units (so that no slip on a
//! moving wall reads u = St dR/dt = w, paper eq. 14), phi_a the nine biquadratic
//! velocity functions, psi_c the four bilinear pressure functions (continuous
//! across elements), and x = sum_a x_a phi_a the isoparametric Q2 geometry. The
//! stress-divergence form makes the natural boundary condition the traction
//! (-p I + grad u + grad u^T) n = 0 (used for the axial component at a parallel
//! outflow). The continuity row carries the MINUS sign, so that the Stokes
//! operator is symmetric (the p-u block is the transpose of the u-p block).
//!
//! Local dofs (n_local = 40): [u_x, u_y] of node a at (2a, 2a+1), a = 3j + i
//! (tensor-product ordering, i along the first reference direction; corners
//! 0, 2, 6, 8); p of corners 0, 2, 6, 8 at 18..22; [x, y] of node a at 22 + 2a,
//! 22 + 2a + 1. q carries (u, p, x); qdot carries (du/dt, dp/dt (unused),
//! dx/dt). Rows of x are zero.
//!
//! K = dr/dq is exact including the shape derivatives d r / d x_b (with
//! delta(d_i phi_a) = -d_k phi_a d_i phi_b and delta(dx) = d_k phi_b dx for a
//! perturbation of x_{b,k}); C = dr/d(qdot) holds the mass Re St M and the
//! derivative of the ALE term with respect to the mesh velocity. When the node
//! positions are not unknowns (rigid or prescribed mesh) the position columns
//! are multiplied by a zero trial map; `shape_derivatives = false` then skips
//! them (both the K columns of x and the C columns of x_dot) to save time.
//! Quadrature: 3 x 3 Gauss.

use crate::elements::hermite::gauss_legendre;
use crate::elements::jet::{Jet, Scalar};
use crate::elements::kernel::{ElemOut, Kernel};

/// Number of local dofs of the element.
pub const N_LOCAL: usize = 40;
/// Local index of velocity component k of node a.
#[inline]
pub const fn lu(a: usize, k: usize) -> usize {
    2 * a + k
}
/// Local index of the pressure of corner c (0..4 <-> nodes 0, 2, 6, 8).
#[inline]
pub const fn lp(c: usize) -> usize {
    18 + c
}
/// Local index of position component k of node a.
#[inline]
pub const fn lx(a: usize, k: usize) -> usize {
    22 + 2 * a + k
}
/// Element-local node numbers of the four corners (pressure nodes), in pressure order.
pub(crate) const CORNERS: [usize; 4] = [0, 2, 6, 8];

use crate::elements::shape::{geometry, q1_shape, q9_shape};

/// Reference tables at the Gauss points.
#[derive(Debug, Clone)]
struct Tables {
    w: Vec<f64>,
    n: Vec<[f64; 9]>,
    dn: Vec<[[f64; 2]; 9]>,
    psi: Vec<[f64; 4]>,
}

impl Tables {
    fn new(order: usize) -> Self {
        let (x, w) = gauss_legendre(order);
        let mut t = Tables { w: vec![], n: vec![], dn: vec![], psi: vec![] };
        for j in 0..order {
            for i in 0..order {
                let (n, dn) = q9_shape(x[i], x[j]);
                t.w.push(w[i] * w[j]);
                t.n.push(n);
                t.dn.push(dn);
                t.psi.push(q1_shape(x[i], x[j]));
            }
        }
        t
    }
}

/// The Taylor-Hood ALE Navier-Stokes kernel. The kernel is the same for every
/// element (the geometry arrives through the position dofs).
#[derive(Debug, Clone)]
pub struct FluidKernel {
    /// Reynolds number.
    pub re: f64,
    /// Strouhal number.
    pub st: f64,
    /// Constant body force f (e.g. the pressure-gradient drive of a periodic channel).
    pub body_force: [f64; 2],
    /// Compute the position columns of K and the mesh-velocity columns of C.
    pub shape_derivatives: bool,
    tab: Tables,
}

impl FluidKernel {
    /// Kernel with Re, St, no body force, shape derivatives on, 3 x 3 Gauss.
    pub fn new(re: f64, st: f64) -> Self {
        FluidKernel { re, st, body_force: [0.0; 2], shape_derivatives: true, tab: Tables::new(3) }
    }
}

/// Nodal values of one element: positions, velocities and their rates, pressures.
struct Nodal<T> {
    x: [[T; 2]; 9],
    u: [[T; 2]; 9],
    ud: [[T; 2]; 9],
    xd: [[T; 2]; 9],
    p: [T; 4],
}

impl<T: Scalar> Nodal<T> {
    fn of(q: &[T], qd: &[T]) -> Self {
        let z = T::cst(0.0);
        let mut n = Nodal { x: [[z; 2]; 9], u: [[z; 2]; 9], ud: [[z; 2]; 9], xd: [[z; 2]; 9], p: [z; 4] };
        for a in 0..9 {
            for k in 0..2 {
                n.x[a][k] = q[lx(a, k)];
                n.u[a][k] = q[lu(a, k)];
                n.ud[a][k] = qd[lu(a, k)];
                n.xd[a][k] = qd[lx(a, k)];
            }
        }
        for c in 0..4 {
            n.p[c] = q[lp(c)];
        }
        n
    }
}

/// The fields at one Gauss point and the momentum integrand F_ai per node.
struct GaussPoint<T> {
    /// dN_a/dx
    gr: [[T; 2]; 9],
    /// det J times the weight
    dv: T,
    /// l[i][j] = d_j u_i
    l: [[T; 2]; 2],
    /// convecting velocity u - w
    cv: [T; 2],
    divu: T,
    pp: T,
    fa: [[T; 2]; 9],
    /// (S G_a)_i, S = grad u + grad u^T
    sg: [[T; 2]; 9],
}

impl<T: Scalar> GaussPoint<T> {
    /// r_(a,i) += dv F_ai, r_c -= dv psi_c div u.
    fn add_residual(&self, tab: &Tables, g: usize, r: &mut [T]) {
        for a in 0..9 {
            for i in 0..2 {
                r[lu(a, i)] += self.dv * self.fa[a][i];
            }
        }
        for c in 0..4 {
            r[lp(c)] -= self.dv * tab.psi[g][c] * self.divu;
        }
    }
}

impl FluidKernel {
    /// The fields at Gauss point g (None: a degenerate element).
    fn point<T: Scalar>(&self, g: usize, nd: &Nodal<T>) -> Option<GaussPoint<T>> {
        let (re, st, f) = (self.re, self.st, self.body_force);
        let nn = &self.tab.n[g];
        let psi = &self.tab.psi[g];
        let (gr, det) = geometry(&nd.x, &self.tab.dn[g])?;
        let dv = det * self.tab.w[g];
        // interpolated fields
        let z = T::cst(0.0);
        let mut uu = [z; 2];
        let mut ww = [z; 2];
        let mut udd = [z; 2];
        let mut l = [[z; 2]; 2]; // l[i][j] = d_j u_i
        for a in 0..9 {
            let na = nn[a];
            for i in 0..2 {
                uu[i] += nd.u[a][i] * na;
                ww[i] += nd.xd[a][i] * na;
                udd[i] += nd.ud[a][i] * na;
                l[i][0] += nd.u[a][i] * gr[a][0];
                l[i][1] += nd.u[a][i] * gr[a][1];
            }
        }
        ww[0] = ww[0] * st;
        ww[1] = ww[1] * st;
        let mut pp = z;
        for c in 0..4 {
            pp += nd.p[c] * psi[c];
        }
        let cv = [uu[0] - ww[0], uu[1] - ww[1]];
        let conv = [cv[0] * l[0][0] + cv[1] * l[0][1], cv[0] * l[1][0] + cv[1] * l[1][1]];
        let s = [[l[0][0] * 2.0, l[0][1] + l[1][0]], [l[0][1] + l[1][0], l[1][1] * 2.0]];
        let divu = l[0][0] + l[1][1];
        // body of the momentum row without the test function: Re(St ud + conv) - f
        let bodyv = [(udd[0] * st + conv[0]) * re - f[0], (udd[1] * st + conv[1]) * re - f[1]];
        // per-node momentum integrand F_ai
        let mut fa = [[z; 2]; 9];
        let mut sg = [[z; 2]; 9];
        for a in 0..9 {
            let ga = gr[a];
            sg[a] = [s[0][0] * ga[0] + s[0][1] * ga[1], s[1][0] * ga[0] + s[1][1] * ga[1]];
            for i in 0..2 {
                fa[a][i] = bodyv[i] * nn[a] + sg[a][i] - pp * ga[i];
            }
        }
        Some(GaussPoint { gr, dv, l, cv, divu, pp, fa, sg })
    }
}

impl Kernel for FluidKernel {
    fn n_local(&self) -> usize {
        N_LOCAL
    }
    fn name(&self) -> &str {
        "fluid"
    }

    fn eval_jet(&self, _e: usize, q: &[Jet], qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        let nodal = Nodal::of(q, qd);
        Some((0..self.tab.w.len()).all(|g| self.point(g, &nodal).map(|pt| pt.add_residual(&self.tab, g, r)).is_some()))
    }

    fn eval(&self, _e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        const N: usize = N_LOCAL;
        let re = self.re;
        let st = self.st;
        let nodal = Nodal::of(q, qd);
        let mats = out.want_mats;
        let shape = mats && self.shape_derivatives;
        for g in 0..self.tab.w.len() {
            let nn = &self.tab.n[g];
            let psi = &self.tab.psi[g];
            let Some(pt) = self.point(g, &nodal) else {
                // degenerate element: poison the residual so Newton rejects the state
                out.r.iter_mut().for_each(|r| *r = f64::NAN);
                return;
            };
            pt.add_residual(&self.tab, g, &mut out.r);
            let GaussPoint { gr, dv, l, cv, divu, pp, fa, sg, .. } = pt;
            let mut ltg = [[0.0; 2]; 9]; // (L^T G_a)_k = sum_j L_jk G_aj
            let mut cg = [0.0; 9]; // c . G_a
            for a in 0..9 {
                let ga = gr[a];
                ltg[a] = [l[0][0] * ga[0] + l[1][0] * ga[1], l[0][1] * ga[0] + l[1][1] * ga[1]];
                cg[a] = cv[0] * ga[0] + cv[1] * ga[1];
            }
            if !mats {
                continue;
            }
            let k = &mut out.k;
            let cm = &mut out.c;
            let rst = re * st;
            for a in 0..9 {
                let na = nn[a] * dv;
                let ga = gr[a];
                let ra = lu(a, 0);
                for b in 0..9 {
                    let nb = nn[b];
                    let gb = gr[b];
                    let gagb = (ga[0] * gb[0] + ga[1] * gb[1]) * dv;
                    let cb = lu(b, 0);
                    // velocity-velocity
                    let diag = re * cg[b] * na + gagb;
                    let nanb = na * nb;
                    for i in 0..2 {
                        let row = (ra + i) * N + cb;
                        for kk in 0..2 {
                            let mut v = re * nanb * l[i][kk] + gb[i] * ga[kk] * dv;
                            if i == kk {
                                v += diag;
                            }
                            k[row + kk] += v;
                        }
                        cm[row + i] += rst * nanb;
                    }
                    if shape {
                        let xb = lx(b, 0);
                        for i in 0..2 {
                            let row = (ra + i) * N + xb;
                            for kk in 0..2 {
                                // d r_ai / d x_bk
                                let v = -re * cg[b] * l[i][kk] * na - l[i][kk] * gagb - gb[i] * ltg[a][kk] * dv - ga[kk] * sg[b][i] * dv
                                    + pp * ga[kk] * gb[i] * dv
                                    + fa[a][i] * gb[kk] * dv;
                                k[row + kk] += v;
                                // d r_ai / d xdot_bk (ALE term, w = St xdot)
                                cm[row + kk] -= rst * nanb * l[i][kk];
                            }
                        }
                    }
                }
                // velocity-pressure
                for c in 0..4 {
                    let pc = psi[c] * dv;
                    for i in 0..2 {
                        k[(ra + i) * N + lp(c)] -= pc * ga[i];
                        k[lp(c) * N + ra + i] -= pc * ga[i];
                    }
                }
            }
            if shape {
                for c in 0..4 {
                    let pc = psi[c] * dv;
                    let row = lp(c) * N;
                    for b in 0..9 {
                        let gb = gr[b];
                        for kk in 0..2 {
                            k[row + lx(b, kk)] += pc * (ltg[b][kk] - divu * gb[kk]);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::kernel::{fd_check_element, jet_check_element};
    use faer::c64;

    #[test]
    fn shape_functions_partition_of_unity() {
        let (n, dn) = q9_shape(0.3, -0.7);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(dn.iter().map(|d| d[0]).sum::<f64>().abs() < 1e-14);
        assert!((q1_shape(0.3, -0.7).iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn element_jacobian_matches_finite_differences() {
        let mut kern = FluidKernel::new(37.0, 1.3);
        kern.body_force = [0.4, -0.2];
        let mut q = vec![0.0; N_LOCAL];
        let mut qd = vec![0.0; N_LOCAL];
        // a curved, distorted element
        for j in 0..3 {
            for i in 0..3 {
                let a = 3 * j + i;
                let (s, t) = (i as f64 - 1.0, j as f64 - 1.0);
                q[lx(a, 0)] = 0.5 + 0.21 * s + 0.05 * t + 0.03 * s * t + 0.02 * t * t;
                q[lx(a, 1)] = 0.3 + 0.17 * t - 0.04 * s + 0.025 * s * s;
                q[lu(a, 0)] = 1.0 + 0.3 * s - 0.2 * t * t + 0.1 * a as f64 / 9.0;
                q[lu(a, 1)] = -0.4 + 0.2 * s * t + 0.15 * t;
                qd[lu(a, 0)] = 0.3 - 0.1 * s;
                qd[lu(a, 1)] = 0.2 * t;
                qd[lx(a, 0)] = 0.11 * s * t - 0.05;
                qd[lx(a, 1)] = 0.07 + 0.04 * s;
            }
        }
        for c in 0..4 {
            q[lp(c)] = 1.5 - 0.7 * c as f64;
        }
        let (ek, ec) = fd_check_element(&kern, 0, &q, &qd, 1e-6);
        assert!(ek < 1e-7, "K error {ek}");
        assert!(ec < 1e-7, "C error {ec}");
        // the jet residual's second and third derivatives against differences of K and C
        let v: Vec<c64> = (0..N_LOCAL).map(|i| c64::new((0.37 * i as f64).sin() * 0.1, (0.71 * i as f64).cos() * 0.1)).collect();
        let vd: Vec<c64> = (0..N_LOCAL).map(|i| c64::new((1.3 * i as f64).cos() * 0.2, (0.9 * i as f64).sin() * 0.2)).collect();
        let ej = jet_check_element(&kern, 0, &q, &qd, &v, &vd, 1e-4).unwrap();
        assert!(ej < 1e-6, "jet error {ej}");
        // and the jet's value part is the residual
        let mut out = ElemOut::new(N_LOCAL);
        kern.eval(0, &q, &qd, &mut out);
        let qj: Vec<Jet> = q.iter().map(|&x| Jet::cst(x)).collect();
        let dj: Vec<Jet> = qd.iter().map(|&x| Jet::cst(x)).collect();
        let mut r = vec![Jet::default(); N_LOCAL];
        assert_eq!(kern.eval_jet(0, &qj, &dj, &mut r), Some(true));
        // (to round-off: a jet divides in complex arithmetic)
        assert!(r.iter().zip(&out.r).all(|(a, b)| (a.0[0].re - b).abs() <= 1e-13 * (1.0 + b.abs())), "the f64 and jet residuals agree");
    }
}
