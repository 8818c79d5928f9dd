//! Large-displacement plane-strain solid: nine-node quadrilateral kernel in
//! total-Lagrangian form (paper eqs 6-7) and a three-node boundary-traction kernel.
//!
//! Symbols (stresses nondimensionalised on E, lengths on the case's length unit):
//!   X0 = reference (undeformed) position, x(X0, t) = deformed position, v = dx/dt,
//!   F = dx/dX0 (2x2, plane strain: F_33 = 1), J = det F, C = F^T F,
//!   Green strain E = (C - I)/2, second Piola-Kirchhoff stress S, P = F S.
//! Constitutive laws (plane strain, lam = nu/((1+nu)(1-2nu)), mu = 1/(2(1+nu))):
//!   St Venant-Kirchhoff:  S = lam tr(E) I + 2 mu E,
//!                         W = lam/2 tr(E)^2 + mu E:E  (E_33 = 0);
//!   compressible neo-Hookean (Simo/Ciarlet form):
//!                         W = mu/2 (tr C - 2) - mu ln J + lam/2 (ln J)^2,
//!                         S = mu (I - C^-1) + lam ln J C^-1,
//!                         dS/dE = lam C^-1 (x) C^-1 + (mu - lam ln J)(C^-1_IK C^-1_JL + C^-1_IL C^-1_JK);
//!   both reduce to linear plane-strain elasticity for small strains. For J <= 0
//!   the neo-Hookean stress is NaN (Newton's step control then halves the step).
//! Weak form in first-order form (one mass matrix), per element, Q9 basis N_a:
//!   kinematic rows (X_a, Y_a):  r = (1/A_e) int N_a (dx/dt - v) dV0
//!   (A_e = element area: the same equations, since sum_e M_e/A_e is SPD, but
//!   without the 1/A_e the rows of small elements (A_e < ~1e-8 H^2, power-law
//!   graded channel meshes) are of order A_e against O(1) fluid and stiffness
//!   rows and are lost in the shift-invert LU: spurious eigenvalues near the shift)
//!   momentum rows (VX_a, VY_a): r = int [Lambda^2 N_a dv/dt + S : dE/dx_a - N_a b] dV0
//!                                 = int [Lambda^2 N_a dv_i/dt + P_iJ dN_a/dX0_J - N_a b_i] dV0
//! with b a dead body force per reference volume (gravity rho_s g on the
//! stress scale over the length scale; zero unless set), which adds nothing to K.
//! (external tractions come from [`EdgeTractionKernel`]). Exact matrices:
//!   C = dr/d(dq/dt): consistent mass M_ab = int N_a N_b dV0 (over A_e) in the
//!   kinematic rows and Lambda^2 M_ab in the momentum rows;
//!   K = dr/dq: -M_ab/A_e (kinematic rows, velocity columns) and the tangent
//!   stiffness int [B_ai^T D B_bk + delta_ik dN_a/dX0 . S dN_b/dX0] dV0, with
//!   B_ai = dE/dx_ai in Voigt form [E11, E22, 2 E12] and D = dS/dE (Voigt).
//! Linearised about the undeformed plate, J = -K, M = C give
//!   lambda^2 Lambda^2 M X = -K_s X (linear plane-strain elastodynamics).
//!
//! Local dofs of the Q9 kernel (n_local = 36): local node a = 3 j + i (i along
//! xi^1, j along xi^2, corners 0, 2, 6, 8, centre 4), dofs [X, Y, VX, VY] at 4a.
//! The element map is isoparametric from [-1, 1]^2 on the reference nodes, so
//! any (curved) nine-node reference geometry is accepted.
//!
//! Edge kernel (n_local = 12): three nodes along an edge (ends 0, 2, midside 1,
//! parameter s in [-1, 1]), dofs [X, Y, VX, VY] at 4a. Contribution to the
//! momentum rows only: r_{V a i} = -f int N_a t_i dGamma with, per edge,
//!   PerDeformedLength:   t fixed in direction and size per deformed length, dGamma = |dx/ds| ds;
//!   PerUndeformedLength: t per undeformed length (dead load), dGamma = |dX0/ds| ds;
//!   Pressure:            t = -p n, n = sign (x'_y, -x'_x)/|x'| (right of the node order times
//!                        `normal_sign`), so t dGamma = -p sign (x'_y, -x'_x) ds (follower load).
//! f is the load factor; t (or p in t[0]) is stored per Gauss point at f = 1.

use crate::case::Constitutive;
use crate::elements::hermite::gauss_legendre;
use crate::elements::jet::{Jet, Scalar};
use crate::elements::kernel::{ElemOut, Kernel};
use crate::error::{Result, VelumError};

/// Number of raw dofs per node of the solid: [X, Y, VX, VY].
pub(crate) const DOFS_PER_NODE: usize = crate::elements::SOLID_DOFS_PER_NODE;
/// Local dofs of the nine-node quadrilateral kernel.
pub(crate) const N_LOCAL_Q9: usize = 36;
/// Local dofs of the three-node edge kernel.
pub(crate) const N_LOCAL_EDGE: usize = 12;

/// Local index of position component k (0 = X, 1 = Y) of local node a.
#[inline]
pub fn pos(a: usize, k: usize) -> usize {
    DOFS_PER_NODE * a + k
}
/// Local index of velocity component k of local node a.
#[inline]
pub fn vel(a: usize, k: usize) -> usize {
    DOFS_PER_NODE * a + 2 + k
}

use crate::elements::shape::{lagrange2, q9_shape};

/// Plane-strain material (stresses on E).
#[derive(Debug, Clone, Copy)]
pub struct Material {
    pub law: Constitutive,
    pub nu: f64,
    /// lam = nu/((1+nu)(1-2nu))
    pub lam: f64,
    /// mu = 1/(2(1+nu))
    pub mu: f64,
}

/// Stress response at one point.
#[derive(Debug, Clone, Copy)]
pub struct Response {
    /// 2nd Piola-Kirchhoff stress, Voigt [S11, S22, S12].
    pub s: [f64; 3],
    /// Out-of-plane S33 (plane strain reaction).
    pub s33: f64,
    /// dS/dE in Voigt form with engineering shear strain (3x3).
    pub d: [[f64; 3]; 3],
    /// Strain energy density per reference volume.
    pub w: f64,
}

impl Material {
    /// Material with Poisson ratio nu in (-1, 0.5).
    pub fn new(law: Constitutive, nu: f64) -> Result<Self> {
        if !(nu > -1.0 && nu < 0.5) {
            return Err(VelumError::case("solid.poisson", format!("must lie in (-1, 0.5) (got {nu})")));
        }
        Ok(Material { law, nu, lam: nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), mu: 0.5 / (1.0 + nu) })
    }

    /// The second Piola-Kirchhoff stress [S11, S22, S12] for the deformation
    /// gradient F (row-major F[i][J]); NaN for J <= 0 (neo-Hookean).
    pub fn pk2<T: Scalar>(&self, f: &[[T; 2]; 2]) -> [T; 3] {
        let [c11, c22, c12] = right_cauchy_green(f);
        let (lam, mu) = (self.lam, self.mu);
        match self.law {
            Constitutive::Svk => {
                let e = [(c11 - 1.0) * 0.5, (c22 - 1.0) * 0.5, c12 * 0.5];
                let tr = e[0] + e[1];
                [tr * lam + e[0] * (2.0 * mu), tr * lam + e[1] * (2.0 * mu), e[2] * (2.0 * mu)]
            }
            Constitutive::NeoHookean => {
                let jac = f[0][0] * f[1][1] - f[0][1] * f[1][0];
                if !(jac.value() > 0.0) {
                    return [T::cst(f64::NAN); 3];
                }
                let detc = jac * jac;
                let (ci00, ci11, ci01) = (c22 / detc, c11 / detc, -c12 / detc);
                let lnj = jac.ln();
                let one = T::cst(1.0);
                [(one - ci00) * mu + lnj * lam * ci00, (one - ci11) * mu + lnj * lam * ci11, (lnj * lam - mu) * ci01]
            }
        }
    }

    /// Stress, tangent and energy density for the deformation gradient F (row-major F[i][J]).
    pub fn response(&self, f: &[[f64; 2]; 2]) -> Response {
        let s = self.pk2(f);
        let [c11, c22, c12] = right_cauchy_green(f);
        let (lam, mu) = (self.lam, self.mu);
        match self.law {
            Constitutive::Svk => {
                let e = [0.5 * (c11 - 1.0), 0.5 * (c22 - 1.0), c12 * 0.5];
                let tr = e[0] + e[1];
                let d = [[lam + 2.0 * mu, lam, 0.0], [lam, lam + 2.0 * mu, 0.0], [0.0, 0.0, mu]];
                let w = 0.5 * lam * tr * tr + mu * (e[0] * e[0] + e[1] * e[1] + 2.0 * e[2] * e[2]);
                Response { s, s33: lam * tr, d, w }
            }
            Constitutive::NeoHookean => {
                let jac = f[0][0] * f[1][1] - f[0][1] * f[1][0];
                if !(jac > 0.0) {
                    return Response { s: [f64::NAN; 3], s33: f64::NAN, d: [[f64::NAN; 3]; 3], w: f64::NAN };
                }
                let detc = jac * jac;
                let ci = [[c22 / detc, -c12 / detc], [-c12 / detc, c11 / detc]];
                let lnj = jac.ln();
                let g = mu - lam * lnj;
                let idx = [(0usize, 0usize), (1, 1), (0, 1)];
                let mut d = [[0.0; 3]; 3];
                for (p, &(i, j)) in idx.iter().enumerate() {
                    for (q, &(k, l)) in idx.iter().enumerate() {
                        d[p][q] = lam * ci[i][j] * ci[k][l] + g * (ci[i][k] * ci[j][l] + ci[i][l] * ci[j][k]);
                    }
                }
                let w = 0.5 * mu * (c11 + c22 - 2.0) - mu * lnj + 0.5 * lam * lnj * lnj;
                Response { s, s33: lam * lnj, d, w }
            }
        }
    }
}

/// C = F^T F as [C11, C22, C12].
#[inline]
fn right_cauchy_green<T: Scalar>(f: &[[T; 2]; 2]) -> [T; 3] {
    [f[0][0] * f[0][0] + f[1][0] * f[1][0], f[0][1] * f[0][1] + f[1][1] * f[1][1], f[0][0] * f[0][1] + f[1][0] * f[1][1]]
}

/// Precomputed data of one Gauss point.
#[derive(Debug, Clone)]
struct GaussData {
    n: [f64; 9],
    /// dN_a/dX0 (reference gradients)
    g: [[f64; 2]; 9],
    /// weight * det(dX0/dxi)
    w: f64,
}

/// Stress and kinematics sampled at one point of an element.
#[derive(Debug, Clone, Copy)]
pub struct StressSample {
    /// Reference position X0.
    pub x0: [f64; 2],
    /// Deformed position x.
    pub x: [f64; 2],
    /// Deformation gradient F[i][J].
    pub f: [[f64; 2]; 2],
    /// 2nd Piola-Kirchhoff stress [S11, S22, S12] (on E).
    pub s: [f64; 3],
    /// Cauchy stress [sxx, syy, sxy] (on E), sigma = F S F^T / J.
    pub sigma: [f64; 3],
    /// Out-of-plane Cauchy stress sigma_zz = S33 / J.
    pub sigma_zz: f64,
    /// Cauchy stress along the deformed material x-fibre: t.sigma.t, t = F e1/|F e1|.
    pub sigma_axial: f64,
    /// det F.
    pub jac: f64,
}

/// The nine-node plane-strain solid kernel.
#[derive(Debug, Clone)]
pub struct SolidKernel {
    pub material: Material,
    pub lambda_sq: f64,
    /// Dead body force b per reference volume (stress units / length unit), default 0.
    pub body_force: [f64; 2],
    /// Reference nodal coordinates per element (local node order 3 j + i).
    pub elems: Vec<[[f64; 2]; 9]>,
    gauss: Vec<Vec<GaussData>>,
    n_gauss: usize,
}

impl SolidKernel {
    /// Kernel for elements with the given reference coordinates, n_gauss x n_gauss Gauss rule.
    pub fn new(material: Material, lambda_sq: f64, elems: Vec<[[f64; 2]; 9]>, n_gauss: usize) -> Result<Self> {
        if !(2..=8).contains(&n_gauss) {
            return Err(VelumError::solver("solid2d kernel", format!("{n_gauss} Gauss points per direction (2..8 allowed)")));
        }
        if !(lambda_sq.is_finite() && lambda_sq >= 0.0) {
            return Err(VelumError::case("solid.lambda_sq", format!("must be >= 0 (got {lambda_sq})")));
        }
        let (gp, gw) = gauss_legendre(n_gauss);
        let mut gauss = Vec::with_capacity(elems.len());
        for (e, x0) in elems.iter().enumerate() {
            let mut v = Vec::with_capacity(n_gauss * n_gauss);
            for (jy, &eta) in gp.iter().enumerate() {
                for (jx, &xi) in gp.iter().enumerate() {
                    let (n, dn) = q9_shape(xi, eta);
                    let mut jm = [[0.0; 2]; 2]; // dX0_I / dxi_J
                    for a in 0..9 {
                        for i in 0..2 {
                            for j in 0..2 {
                                jm[i][j] += x0[a][i] * dn[a][j];
                            }
                        }
                    }
                    let det = jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0];
                    if !(det > 0.0) || !det.is_finite() {
                        return Err(VelumError::solver(
                            "solid2d kernel",
                            format!("element {e}: reference Jacobian {det:.3e} <= 0 (node order must be counter-clockwise, 3 j + i)"),
                        ));
                    }
                    let inv = [[jm[1][1] / det, -jm[0][1] / det], [-jm[1][0] / det, jm[0][0] / det]];
                    let mut g = [[0.0; 2]; 9];
                    for a in 0..9 {
                        for k in 0..2 {
                            g[a][k] = dn[a][0] * inv[0][k] + dn[a][1] * inv[1][k];
                        }
                    }
                    v.push(GaussData { n, g, w: gw[jx] * gw[jy] * det });
                }
            }
            gauss.push(v);
        }
        Ok(SolidKernel { material, lambda_sq, body_force: [0.0; 2], elems, gauss, n_gauss })
    }

    pub fn n_gauss(&self) -> usize {
        self.n_gauss
    }
    pub fn n_elem(&self) -> usize {
        self.elems.len()
    }

    /// (kinetic, strain) energy of element e: int Lambda^2/2 |v|^2 dV0, int W dV0.
    pub fn energy(&self, e: usize, q: &[f64]) -> (f64, f64) {
        let mut kin = 0.0;
        let mut strain = 0.0;
        for gd in &self.gauss[e] {
            let (f, v) = kinematics_fv(gd, q);
            kin += gd.w * 0.5 * self.lambda_sq * (v[0] * v[0] + v[1] * v[1]);
            strain += gd.w * self.material.response(&f).w;
        }
        (kin, strain)
    }

    /// Reference volume (area per unit depth) of element e.
    pub fn volume(&self, e: usize) -> f64 {
        self.gauss[e].iter().map(|g| g.w).sum()
    }

    /// Stress sample at parametric point (xi, eta) of element e with local state q (36).
    pub fn sample(&self, e: usize, q: &[f64], xi: f64, eta: f64) -> StressSample {
        let x0e = &self.elems[e];
        let (n, dn) = q9_shape(xi, eta);
        let mut jm = [[0.0; 2]; 2];
        let mut x0 = [0.0; 2];
        let mut x = [0.0; 2];
        for a in 0..9 {
            for i in 0..2 {
                x0[i] += n[a] * x0e[a][i];
                x[i] += n[a] * q[pos(a, i)];
                for j in 0..2 {
                    jm[i][j] += x0e[a][i] * dn[a][j];
                }
            }
        }
        let det = jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0];
        let inv = [[jm[1][1] / det, -jm[0][1] / det], [-jm[1][0] / det, jm[0][0] / det]];
        let mut f = [[0.0; 2]; 2];
        for a in 0..9 {
            let g = [dn[a][0] * inv[0][0] + dn[a][1] * inv[1][0], dn[a][0] * inv[0][1] + dn[a][1] * inv[1][1]];
            for i in 0..2 {
                for j in 0..2 {
                    f[i][j] += q[pos(a, i)] * g[j];
                }
            }
        }
        let r = self.material.response(&f);
        let sm = [[r.s[0], r.s[2]], [r.s[2], r.s[1]]];
        let jac = f[0][0] * f[1][1] - f[0][1] * f[1][0];
        let mut sig = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let mut acc = 0.0;
                for k in 0..2 {
                    for l in 0..2 {
                        acc += f[i][k] * sm[k][l] * f[j][l];
                    }
                }
                sig[i][j] = acc / jac;
            }
        }
        let t = [f[0][0], f[1][0]];
        let tn = (t[0] * t[0] + t[1] * t[1]).sqrt();
        let t = [t[0] / tn, t[1] / tn];
        let axial = t[0] * (sig[0][0] * t[0] + sig[0][1] * t[1]) + t[1] * (sig[1][0] * t[0] + sig[1][1] * t[1]);
        StressSample { x0, x, f, s: r.s, sigma: [sig[0][0], sig[1][1], sig[0][1]], sigma_zz: r.s33 / jac, sigma_axial: axial, jac }
    }
}

/// F and v at a Gauss point.
#[inline]
fn kinematics_fv<T: Scalar>(gd: &GaussData, q: &[T]) -> ([[T; 2]; 2], [T; 2]) {
    let z = T::cst(0.0);
    let mut f = [[z; 2]; 2];
    let mut v = [z; 2];
    for a in 0..9 {
        for i in 0..2 {
            let xa = q[pos(a, i)];
            f[i][0] += xa * gd.g[a][0];
            f[i][1] += xa * gd.g[a][1];
            v[i] += q[vel(a, i)] * gd.n[a];
        }
    }
    (f, v)
}

/// dE/dx_ai in Voigt form for every local node a and component i.
type Bmat<T> = [[[T; 3]; 2]; 9];

impl SolidKernel {
    /// Add the residual of one Gauss point to r (kinematic rows scaled by `ks`);
    /// F and B there for the matrices.
    fn add_point_residual<T: Scalar>(&self, gd: &GaussData, ks: f64, q: &[T], qd: &[T], r: &mut [T]) -> ([[T; 2]; 2], Bmat<T>) {
        let z = T::cst(0.0);
        let lam2 = self.lambda_sq;
        let w = gd.w;
        let (f, v) = kinematics_fv(gd, q);
        let mut xd = [z; 2];
        let mut vd = [z; 2];
        for a in 0..9 {
            for i in 0..2 {
                xd[i] += qd[pos(a, i)] * gd.n[a];
                vd[i] += qd[vel(a, i)] * gd.n[a];
            }
        }
        let s = self.material.pk2(&f);
        let mut b = [[[z; 3]; 2]; 9];
        for a in 0..9 {
            let g = gd.g[a];
            for i in 0..2 {
                b[a][i] = [f[i][0] * g[0], f[i][1] * g[1], f[i][0] * g[1] + f[i][1] * g[0]];
            }
        }
        for a in 0..9 {
            let na = gd.n[a];
            for i in 0..2 {
                r[pos(a, i)] += (xd[i] - v[i]) * (ks * w * na);
                let bb = &b[a][i];
                r[vel(a, i)] += (vd[i] * lam2 * na + s[0] * bb[0] + s[1] * bb[1] + s[2] * bb[2] - na * self.body_force[i]) * w;
            }
        }
        (f, b)
    }
}

impl Kernel for SolidKernel {
    fn n_local(&self) -> usize {
        N_LOCAL_Q9
    }
    fn name(&self) -> &str {
        "solid2d"
    }

    fn eval_jet(&self, e: usize, q: &[Jet], qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        let ks = 1.0 / self.gauss[e].iter().map(|g| g.w).sum::<f64>();
        for gd in &self.gauss[e] {
            self.add_point_residual(gd, ks, q, qd, r);
        }
        Some(true)
    }

    fn eval(&self, e: usize, q: &[f64], qd: &[f64], out: &mut ElemOut) {
        const N: usize = N_LOCAL_Q9;
        let lam2 = self.lambda_sq;
        // kinematic rows divided by the element area (see the module doc)
        let ks = 1.0 / self.gauss[e].iter().map(|g| g.w).sum::<f64>();
        for gd in &self.gauss[e] {
            let w = gd.w;
            let (f, b) = self.add_point_residual(gd, ks, q, qd, &mut out.r);
            if !out.want_mats {
                continue;
            }
            let resp = self.material.response(&f);
            let s = resp.s;
            let d = &resp.d;
            for a in 0..9 {
                let na = gd.n[a];
                let ga = gd.g[a];
                // S G_a
                let sga = [s[0] * ga[0] + s[2] * ga[1], s[2] * ga[0] + s[1] * ga[1]];
                for i in 0..2 {
                    let bai = &b[a][i];
                    let db = [
                        d[0][0] * bai[0] + d[1][0] * bai[1] + d[2][0] * bai[2],
                        d[0][1] * bai[0] + d[1][1] * bai[1] + d[2][1] * bai[2],
                        d[0][2] * bai[0] + d[1][2] * bai[1] + d[2][2] * bai[2],
                    ];
                    let rp = pos(a, i) * N;
                    let rv = vel(a, i) * N;
                    for bn in 0..9 {
                        let mm = w * na * gd.n[bn];
                        out.c[rp + pos(bn, i)] += ks * mm;
                        out.c[rv + vel(bn, i)] += lam2 * mm;
                        out.k[rp + vel(bn, i)] -= ks * mm;
                        let gb = gd.g[bn];
                        let geo = sga[0] * gb[0] + sga[1] * gb[1];
                        for k in 0..2 {
                            let bbk = &b[bn][k];
                            let mut kk = db[0] * bbk[0] + db[1] * bbk[1] + db[2] * bbk[2];
                            if i == k {
                                kk += geo;
                            }
                            out.k[rv + pos(bn, k)] += w * kk;
                        }
                    }
                }
            }
        }
    }
}

/// How an edge load acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeLoadKind {
    /// Fixed-direction traction per deformed length.
    PerDeformedLength,
    /// Fixed-direction traction per undeformed length (dead load).
    PerUndeformedLength,
    /// Follower pressure p (stored in t[0]) on the side `normal_sign * (x'_y, -x'_x)`.
    Pressure,
}

/// One three-node edge: reference coordinates (ends 0, 2, midside 1) and load kind.
#[derive(Debug, Clone, Copy)]
pub struct EdgeSpec {
    pub x0: [[f64; 2]; 3],
    pub kind: EdgeLoadKind,
    /// Sign of the normal for `Pressure` (+1: to the right of the node order).
    pub normal_sign: f64,
}

/// Boundary-traction kernel on three-node edges.
#[derive(Debug, Clone)]
pub struct EdgeTractionKernel {
    pub edges: Vec<EdgeSpec>,
    gp: Vec<f64>,
    gw: Vec<f64>,
    /// Traction (or pressure in [0]) at each Gauss point of each edge, at load factor 1.
    pub load: Vec<Vec<[f64; 2]>>,
    pub load_factor: f64,
}

impl EdgeTractionKernel {
    pub fn new(edges: Vec<EdgeSpec>, n_gauss: usize) -> Result<Self> {
        if !(2..=12).contains(&n_gauss) {
            return Err(VelumError::solver("edge traction kernel", format!("{n_gauss} Gauss points (2..12 allowed)")));
        }
        let (gp, gw) = gauss_legendre(n_gauss);
        let load = vec![vec![[0.0; 2]; gp.len()]; edges.len()];
        Ok(EdgeTractionKernel { edges, gp, gw, load, load_factor: 0.0 })
    }

    /// Reference position of Gauss point g of edge e.
    pub(crate) fn gauss_position(&self, e: usize, g: usize) -> [f64; 2] {
        let (n, _) = lagrange2(self.gp[g]);
        let x0 = &self.edges[e].x0;
        [n[0] * x0[0][0] + n[1] * x0[1][0] + n[2] * x0[2][0], n[0] * x0[0][1] + n[1] * x0[1][1] + n[2] * x0[2][1]]
    }

    /// Set the load of edge e from a function of the reference position (at factor 1).
    pub(crate) fn set_edge_load(&mut self, e: usize, t: impl Fn([f64; 2]) -> [f64; 2]) {
        for g in 0..self.gp.len() {
            let x = self.gauss_position(e, g);
            self.load[e][g] = t(x);
        }
    }

    /// Zero every load.
    pub fn clear(&mut self) {
        for l in self.load.iter_mut() {
            l.iter_mut().for_each(|t| *t = [0.0; 2]);
        }
    }

    /// Total force (at factor 1) on the undeformed configuration (for checks):
    /// int t |dX0/ds| ds for traction kinds.
    pub fn reference_force(&self, e: usize) -> [f64; 2] {
        let x0 = &self.edges[e].x0;
        let mut fsum = [0.0; 2];
        for (g, &s) in self.gp.iter().enumerate() {
            let (_, dn) = lagrange2(s);
            let t = [dn[0] * x0[0][0] + dn[1] * x0[1][0] + dn[2] * x0[2][0], dn[0] * x0[0][1] + dn[1] * x0[1][1] + dn[2] * x0[2][1]];
            let j = (t[0] * t[0] + t[1] * t[1]).sqrt();
            fsum[0] += self.gw[g] * j * self.load[e][g][0];
            fsum[1] += self.gw[g] * j * self.load[e][g][1];
        }
        fsum
    }

    /// Power of the load on edge e: f int t . v dGamma.
    pub fn power(&self, e: usize, q: &[f64]) -> f64 {
        let mut o = ElemOut::new(N_LOCAL_EDGE);
        o.want_mats = false;
        self.eval(e, q, &[0.0; N_LOCAL_EDGE], &mut o);
        -(0..3).map(|a| o.r[vel(a, 0)] * q[vel(a, 0)] + o.r[vel(a, 1)] * q[vel(a, 1)]).sum::<f64>()
    }
}

impl Kernel for EdgeTractionKernel {
    fn n_local(&self) -> usize {
        N_LOCAL_EDGE
    }
    fn name(&self) -> &str {
        "solid2d_traction"
    }

    fn eval_jet(&self, e: usize, q: &[Jet], _qd: &[Jet], r: &mut [Jet]) -> Option<bool> {
        self.add_residual(e, q, r);
        Some(true)
    }

    fn eval(&self, e: usize, q: &[f64], _qd: &[f64], out: &mut ElemOut) {
        const N: usize = N_LOCAL_EDGE;
        self.add_residual(e, q, &mut out.r);
        let f = self.load_factor;
        if !out.want_mats {
            return;
        }
        let spec = &self.edges[e];
        for (n, dn, w, t) in self.loaded_points(e) {
            match spec.kind {
                EdgeLoadKind::PerUndeformedLength => {}
                EdgeLoadKind::PerDeformedLength => {
                    let d = edge_tangent(&dn, q);
                    let j = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    if j > 0.0 {
                        for a in 0..3 {
                            for i in 0..2 {
                                let row = vel(a, i) * N;
                                for b in 0..3 {
                                    for k in 0..2 {
                                        out.k[row + pos(b, k)] -= f * w * n[a] * t[i] * d[k] * dn[b] / j;
                                    }
                                }
                            }
                        }
                    }
                }
                EdgeLoadKind::Pressure => {
                    let p = t[0];
                    let sg = spec.normal_sign;
                    for a in 0..3 {
                        for b in 0..3 {
                            let c = f * w * n[a] * p * sg * dn[b];
                            // d tv_x / d x_by = -p sg dn_b ; d tv_y / d x_bx = p sg dn_b
                            out.k[vel(a, 0) * N + pos(b, 1)] += c;
                            out.k[vel(a, 1) * N + pos(b, 0)] -= c;
                        }
                    }
                }
            }
        }
    }
}

/// dx/ds of an edge at the point with shape derivatives `dn`.
#[inline]
fn edge_tangent<T: Scalar>(dn: &[f64; 3], q: &[T]) -> [T; 2] {
    let mut d = [T::cst(0.0); 2];
    for a in 0..3 {
        for k in 0..2 {
            d[k] += q[pos(a, k)] * dn[a];
        }
    }
    d
}

impl EdgeTractionKernel {
    /// The Gauss points of edge e that carry a load (none at load factor 0):
    /// (N, dN/ds, weight, t).
    fn loaded_points(&self, e: usize) -> impl Iterator<Item = ([f64; 3], [f64; 3], f64, [f64; 2])> + '_ {
        let on = self.load_factor != 0.0;
        self.gp.iter().enumerate().filter(move |_| on).filter_map(move |(g, &s)| {
            let t = self.load[e][g];
            if t[0] == 0.0 && t[1] == 0.0 {
                return None;
            }
            let (n, dn) = lagrange2(s);
            Some((n, dn, self.gw[g], t))
        })
    }

    /// Add r_(V a i) = -f int N_a t_i dGamma of edge e to r.
    fn add_residual<T: Scalar>(&self, e: usize, q: &[T], r: &mut [T]) {
        let f = self.load_factor;
        let spec = &self.edges[e];
        for (n, dn, w, t) in self.loaded_points(e) {
            match spec.kind {
                EdgeLoadKind::PerUndeformedLength => {
                    let x0 = &spec.x0;
                    let d0 =
                        [dn[0] * x0[0][0] + dn[1] * x0[1][0] + dn[2] * x0[2][0], dn[0] * x0[0][1] + dn[1] * x0[1][1] + dn[2] * x0[2][1]];
                    let j0 = (d0[0] * d0[0] + d0[1] * d0[1]).sqrt();
                    for a in 0..3 {
                        for i in 0..2 {
                            r[vel(a, i)] -= T::cst(f * w * n[a] * t[i] * j0);
                        }
                    }
                }
                EdgeLoadKind::PerDeformedLength => {
                    let d = edge_tangent(&dn, q);
                    let j = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    for a in 0..3 {
                        for i in 0..2 {
                            r[vel(a, i)] -= j * (f * w * n[a] * t[i]);
                        }
                    }
                }
                EdgeLoadKind::Pressure => {
                    let p = t[0];
                    let sg = spec.normal_sign;
                    let d = edge_tangent(&dn, q);
                    // t dGamma = -p sg (d_y, -d_x) ds
                    let tv = [d[1] * (-p * sg), d[0] * (p * sg)];
                    for a in 0..3 {
                        for i in 0..2 {
                            r[vel(a, i)] -= tv[i] * (f * w * n[a]);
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

    fn ref_elem() -> [[f64; 2]; 9] {
        // a curved, non-affine reference element
        let mut x = [[0.0; 2]; 9];
        for j in 0..3 {
            for i in 0..3 {
                let (s, t) = (i as f64 * 0.5, j as f64 * 0.5);
                x[3 * j + i] = [0.2 + 0.3 * s + 0.02 * t * t, -0.05 + 0.1 * t + 0.01 * s * s];
            }
        }
        x
    }

    /// Large, rotated, stretched state with velocities.
    fn state(x0: &[[f64; 2]; 9]) -> (Vec<f64>, Vec<f64>) {
        let th: f64 = 0.7;
        let (c, s) = (th.cos(), th.sin());
        let mut q = vec![0.0; 36];
        let mut qd = vec![0.0; 36];
        for a in 0..9 {
            let (x, y) = (x0[a][0], x0[a][1]);
            let (u, v) = (1.15 * x + 0.05 * y + 0.01 * (a as f64).sin(), 0.92 * y + 0.03 * x * x);
            q[pos(a, 0)] = c * u - s * v + 0.1;
            q[pos(a, 1)] = s * u + c * v - 0.2;
            q[vel(a, 0)] = 0.3 * (a as f64 * 0.7).cos();
            q[vel(a, 1)] = -0.2 + 0.05 * a as f64;
            for k in 0..4 {
                qd[4 * a + k] = 0.1 * ((a * 4 + k) as f64 * 1.3).sin();
            }
        }
        (q, qd)
    }

    #[test]
    fn solid_element_jacobian_matches_fd_both_laws() {
        for law in [Constitutive::Svk, Constitutive::NeoHookean] {
            let m = Material::new(law, 0.3333).unwrap();
            let x0 = ref_elem();
            let k = SolidKernel::new(m, 0.8, vec![x0], 3).unwrap();
            let (q, qd) = state(&x0);
            let (ek, ec) = fd_check_element(&k, 0, &q, &qd, 1e-6);
            eprintln!("{law:?}: FD errors K {ek:.2e}, C {ec:.2e}");
            assert!(ek < 1e-7, "{law:?}: K error {ek}");
            assert!(ec < 1e-7, "{law:?}: C error {ec}");
            let ej = jet_check_element(&k, 0, &q, &qd, &test_direction(36, 0.05), &test_direction(36, 0.3), 1e-4).unwrap();
            eprintln!("{law:?}: jet error {ej:.2e}");
            assert!(ej < 1e-6, "{law:?}: jet error {ej}");
        }
    }

    /// A complex direction with every component set.
    fn test_direction(n: usize, size: f64) -> Vec<faer::c64> {
        (0..n).map(|i| faer::c64::new((0.37 * i as f64 + 0.2).sin() * size, (0.71 * i as f64).cos() * size)).collect()
    }

    #[test]
    fn small_strain_laws_agree() {
        let a = Material::new(Constitutive::Svk, 0.3).unwrap().response(&[[1.0 + 1e-6, 2e-7], [-1e-7, 1.0 - 3e-7]]);
        let b = Material::new(Constitutive::NeoHookean, 0.3).unwrap().response(&[[1.0 + 1e-6, 2e-7], [-1e-7, 1.0 - 3e-7]]);
        for i in 0..3 {
            assert!((a.s[i] - b.s[i]).abs() < 1e-11, "{:?} {:?}", a.s, b.s);
        }
        for i in 0..3 {
            for j in 0..3 {
                assert!((a.d[i][j] - b.d[i][j]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn edge_kernel_jacobian_matches_fd() {
        for kind in [EdgeLoadKind::PerDeformedLength, EdgeLoadKind::PerUndeformedLength, EdgeLoadKind::Pressure] {
            let spec = EdgeSpec { x0: [[0.0, 0.1], [0.12, 0.11], [0.25, 0.1]], kind, normal_sign: -1.0 };
            let mut k = EdgeTractionKernel::new(vec![spec], 4).unwrap();
            k.set_edge_load(0, |x| [0.3 + x[0], -1.0 + 2.0 * x[0] * x[0]]);
            k.load_factor = 0.7;
            let mut q = vec![0.0; 12];
            let qd = vec![0.05; 12];
            for a in 0..3 {
                q[pos(a, 0)] = 0.1 + 0.3 * a as f64 + 0.02 * (a * a) as f64;
                q[pos(a, 1)] = 0.4 - 0.1 * a as f64 + 0.05 * (a as f64).sin();
                q[vel(a, 0)] = 0.2;
                q[vel(a, 1)] = -0.1;
            }
            let mut o = ElemOut::new(12);
            k.eval(0, &q, &qd, &mut o);
            let kmax = o.k.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (ek, ec) = fd_check_element(&k, 0, &q, &qd, 1e-6);
            eprintln!("{kind:?}: FD errors K {ek:.2e}, C {ec:.2e}");
            if kind != EdgeLoadKind::PerUndeformedLength {
                assert!(kmax > 0.0, "{kind:?}: K should not vanish");
            }
            assert!(ek < 1e-7, "{kind:?}: K error {ek}");
            assert!(ec < 1e-7, "{kind:?}: C error {ec}");
            let ej = jet_check_element(&k, 0, &q, &qd, &test_direction(12, 0.05), &test_direction(12, 0.1), 1e-4).unwrap();
            assert!(ej < 1e-6, "{kind:?}: jet error {ej}");
        }
    }
}
