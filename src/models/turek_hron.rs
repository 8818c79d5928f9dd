//! The Turek-Hron (2006) benchmark scene: the flag alone (CSM), the rigid
//! cylinder and flag in channel flow (CFD) and the monolithic FSI, built from
//! the benchmark's SI parameters in velum's nondimensional form; observables
//! are converted back to metres and newtons per metre (per unit depth).
//!
//! Scales (D = 0.1 m, the cylinder diameter; U = mean inflow velocity):
//!   length D, velocity U, time D/U, fluid stress mu_f U/D (mu_f = rho_f nu_f),
//!   solid stress E_s = 2 mu_s (1 + nu_s), so that
//!   Re = U D / nu_f,  St = 1,  Q = mu_f U / (E_s D),
//!   Lambda^2 = (rho_s/rho_f) Re St^2 Q = rho_s U^2 / E_s,
//!   b = -(rho_s g D / E_s) e_y   (gravity per reference volume on the solid scale).
//! The CSM model alone uses time D sqrt(rho_s/E_s) (Lambda^2 = 1) and the same b.
//!
//! Equations (all in first-order form r(q, dq/dt) = 0, see `physics::fluid`,
//! `physics::solid2d` and `models::fsi`, whose coupling this model repeats on
//! the benchmark's mesh `mesh::turek_hron`):
//! * fluid, ALE Taylor-Hood: Re (St du/dt|_x + (u . grad) u) = div(-p I + grad u + grad u^T), div u = 0;
//!   inflow u = (6 y (H - y)/H^2, 0) (mean 1; times (1 - cos(pi t / t_r))/2 for
//!   t < t_r in transients, once `set_inflow_ramp(true)`: steady and eigen
//!   solves use the full inflow), no slip on the walls and the cylinder, outflow
//!   `parallel` (v = 0, -p + 2 du/dx = 0) or `traction_free` (sigma n = 0);
//! * solid, Q9 total Lagrangian, plane strain, St Venant-Kirchhoff on E_s:
//!   Lambda^2 dv/dt = Div(F S) + b, dX/dt = v; clamped on its arc face;
//! * coupling (FSI): fluid node positions x_n = c_n + sum_k w_nk X_k (the
//!   node update of the flag's interface nodes X_k), no slip u_n = St V_k on
//!   the flag faces, and the fluid momentum residual of those nodes added to
//!   the structure's momentum rows times Q (a runtime group scale), i.e. the
//!   consistent weak traction. K = dr/dq and C = dr/d(dq/dt) are exact,
//!   including the shape derivatives; J = -K and M = C about a steady state
//!   give the linear stability problem J x = lambda M x (lambda in U/D).
//!
//! Observables: the displacement of point A (tip-face midpoint, a flag node),
//! u_A = D (X_A - X_A,0) [m]; drag and lift on cylinder + flag by the
//! consistent reaction F = -sum_n r_u(n) over the fluid nodes of the cylinder
//! and the flag faces (r_u the raw fluid momentum residual, which is
//! int (sigma n_fluid) phi_n ds at a converged state), F [N/m] = mu_f U F*.
//! Continuation parameter: the inflow speed U [m/s] (materials fixed: Re, Q
//! and Lambda^2 move together), or the gravity load factor for the CSM model.

#![warn(missing_docs)]

use crate::assembly::{Assembled, Assembler, DofMapBuilder, Offsets, Want};
use crate::case::{Case, Constitutive, Outflow, ProblemKind, TurekHronModel, TurekHronSection, TurekHronTest};
use crate::elements::kernel::Kernel;
use crate::elements::shape::q9_shape;
use crate::error::{Result, VelumError};
use crate::mesh::channel::MeshSequence;
use crate::mesh::node_update::MovingMesh;
use crate::mesh::plate::PlateMesh;
use crate::mesh::turek_hron::{flag_mesh, ThBoundary, TurekHronGeometry, TurekHronMesh, TurekHronMeshOpts};
use crate::models::channel::{
    connectivity, fix_positions, fluid_residual_raw, poiseuille, set_pressure_algebraic, FluidLayout, FluidModel,
};
use crate::models::fsi::GROUP_TRACTION;
use crate::models::solid2d::{clamp_upstream_face, plate_block, plate_kernel, Solid2d, Solid2dParams};
use crate::models::{ModelInfo, ModelParameters};
use crate::physics::fluid::FluidKernel;
use crate::physics::solid2d::SolidKernel;
use crate::system::Parametric;
use crate::system::System;
use serde::Serialize;
use std::borrow::Cow;

/// Length scale D [m] (the cylinder diameter).
pub(crate) const LENGTH_SCALE: f64 = 0.1;

/// Physical parameters (SI units, per unit depth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TurekHronParams {
    /// Fluid density [kg/m^3].
    pub rho_f: f64,
    /// Kinematic viscosity [m^2/s].
    pub nu_f: f64,
    /// Solid density [kg/m^3].
    pub rho_s: f64,
    /// Shear modulus [Pa].
    pub mu_s: f64,
    /// Poisson ratio.
    pub nu_s: f64,
    /// Mean inflow velocity U [m/s].
    pub u_mean: f64,
    /// Gravity g [m/s^2], acting in -y on the solid.
    pub gravity: f64,
    /// Inflow ramp time [s] (0: none).
    pub ramp_time: f64,
    /// Outflow condition (traction-free or parallel flow).
    pub outflow: Outflow,
    /// Constitutive law of the flag (SVK or neo-Hookean).
    pub law: Constitutive,
}

/// Nondimensional groups and scales at the current parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TurekHronGroups {
    /// Re = U D / nu_f.
    pub re: f64,
    /// Strouhal number of the time scale D/U (1).
    pub st: f64,
    /// Q = mu_f U / (E_s D): the fluid traction on the flag's stress scale.
    pub q: f64,
    /// Lambda^2 = rho_s U^2 / E_s: the flag's inertia on its stress scale.
    pub lambda_sq: f64,
    /// rho_s / rho_f.
    pub density_ratio: f64,
    /// |b| = rho_s g D / E_s (acts in -y).
    pub gravity_body_force: f64,
    /// E_s [Pa].
    pub young: f64,
    /// D [m].
    pub length_scale: f64,
    /// D/U [s] (FSI and CFD; infinite at U = 0).
    pub time_scale: f64,
    /// mu_f U [N/m]: force per unit depth of one nondimensional unit.
    pub force_scale: f64,
}

impl TurekHronParams {
    /// The published parameter set of a test (None for `TurekHronTest::None`).
    pub fn benchmark(t: TurekHronTest) -> Option<Self> {
        let base = TurekHronParams {
            rho_f: 1000.0,
            nu_f: 1e-3,
            rho_s: 1000.0,
            mu_s: 0.5e6,
            nu_s: 0.4,
            u_mean: 0.2,
            gravity: 0.0,
            ramp_time: 0.0,
            outflow: Outflow::Parallel,
            law: Constitutive::Svk,
        };
        Some(match t {
            TurekHronTest::None => return None,
            TurekHronTest::Csm1 => TurekHronParams { u_mean: 0.0, gravity: 2.0, ..base },
            TurekHronTest::Cfd1 | TurekHronTest::Fsi1 => base,
            TurekHronTest::Cfd2 => TurekHronParams { u_mean: 1.0, ..base },
            TurekHronTest::Fsi2 => TurekHronParams { rho_s: 1e4, u_mean: 1.0, ramp_time: 2.0, ..base },
            TurekHronTest::Fsi3 => TurekHronParams { mu_s: 2e6, u_mean: 2.0, ramp_time: 2.0, ..base },
        })
    }
    /// From a case section.
    pub(crate) fn from_section(s: &TurekHronSection) -> Self {
        TurekHronParams {
            rho_f: s.rho_f,
            nu_f: s.nu_f,
            rho_s: s.rho_s,
            mu_s: s.mu_s,
            nu_s: s.nu_s,
            u_mean: s.u_mean,
            gravity: s.gravity,
            ramp_time: s.ramp_time,
            outflow: s.outflow,
            law: s.constitutive,
        }
    }
    /// Dynamic viscosity mu_f = rho_f nu_f [Pa s].
    pub(crate) fn mu_f(&self) -> f64 {
        self.rho_f * self.nu_f
    }
    /// Young's modulus E_s = 2 mu_s (1 + nu_s) [Pa].
    pub fn young(&self) -> f64 {
        2.0 * self.mu_s * (1.0 + self.nu_s)
    }
    /// The groups at these parameters.
    pub fn groups(&self) -> TurekHronGroups {
        let d = LENGTH_SCALE;
        let e = self.young();
        let re = self.u_mean * d / self.nu_f;
        let q = self.mu_f() * self.u_mean / (e * d);
        TurekHronGroups {
            re,
            st: 1.0,
            q,
            lambda_sq: self.rho_s * self.u_mean * self.u_mean / e,
            density_ratio: self.rho_s / self.rho_f,
            gravity_body_force: self.rho_s * self.gravity * d / e,
            young: e,
            length_scale: d,
            time_scale: d / self.u_mean,
            force_scale: self.mu_f() * self.u_mean,
        }
    }
    fn check(&self) -> Result<()> {
        let all = [self.rho_f, self.nu_f, self.rho_s, self.mu_s, self.nu_s, self.u_mean, self.gravity, self.ramp_time];
        if all.iter().any(|v| !v.is_finite()) || !(self.rho_f > 0.0 && self.nu_f > 0.0 && self.rho_s > 0.0 && self.mu_s > 0.0) {
            return Err(VelumError::case("turek_hron", "densities, viscosity and shear modulus must be positive and finite"));
        }
        if !(self.u_mean >= 0.0 && self.ramp_time >= 0.0) {
            return Err(VelumError::case("turek_hron.u_mean", "u_mean and ramp_time must be >= 0"));
        }
        Ok(())
    }
}

/// Published steady values (Turek & Hron 2006): displacement of A [m], drag and lift [N/m].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PublishedSteady {
    /// ux(A) [m].
    pub ux: Option<f64>,
    /// uy(A) [m].
    pub uy: Option<f64>,
    /// Drag on cylinder + flag [N/m].
    pub drag: Option<f64>,
    /// Lift on cylinder + flag [N/m].
    pub lift: Option<f64>,
}

/// Published periodic values: mean +- amplitude [frequency in Hz] of the
/// tip displacement, drag and lift (only the entries velum's documentation
/// quotes: FSI2's four from the benchmark table copied into pyfsi/coconut's
/// `evaluate_benchmark.py`; FSI3's uy(A) and ux frequency as the brief gives
/// them, not found in a second source).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PublishedPeriodic {
    /// ux(A): mean [m] ...
    pub ux_mean: Option<f64>,
    /// ... amplitude [m] ...
    pub ux_amplitude: Option<f64>,
    /// ... frequency [Hz].
    pub ux_frequency: Option<f64>,
    /// uy(A): mean [m] ...
    pub uy_mean: f64,
    /// ... amplitude [m] ...
    pub uy_amplitude: f64,
    /// ... frequency [Hz].
    pub uy_frequency: f64,
    /// The drag [N/m] on cylinder + flag: mean ...
    pub drag_mean: Option<f64>,
    /// ... amplitude ...
    pub drag_amplitude: Option<f64>,
    /// ... frequency [Hz].
    pub drag_frequency: Option<f64>,
    /// The lift [N/m]: mean ...
    pub lift_mean: Option<f64>,
    /// ... amplitude ...
    pub lift_amplitude: Option<f64>,
    /// ... frequency [Hz].
    pub lift_frequency: Option<f64>,
}

/// Steady reference values of a test (CSM1, CFD1, CFD2, FSI1).
pub fn published_steady(t: TurekHronTest) -> Option<PublishedSteady> {
    match t {
        TurekHronTest::Csm1 => Some(PublishedSteady { ux: Some(-7.187e-3), uy: Some(-6.610e-2), drag: None, lift: None }),
        TurekHronTest::Cfd1 => Some(PublishedSteady { ux: None, uy: None, drag: Some(14.29), lift: Some(1.119) }),
        TurekHronTest::Cfd2 => Some(PublishedSteady { ux: None, uy: None, drag: Some(136.7), lift: Some(10.53) }),
        TurekHronTest::Fsi1 => Some(PublishedSteady { ux: Some(2.2700e-5), uy: Some(8.2090e-4), drag: Some(14.295), lift: Some(0.7638) }),
        _ => None,
    }
}

/// Periodic reference values of a test (FSI2, FSI3).
pub(crate) fn published_periodic(t: TurekHronTest) -> Option<PublishedPeriodic> {
    match t {
        TurekHronTest::Fsi2 => Some(PublishedPeriodic {
            ux_mean: Some(-1.458e-2),
            ux_amplitude: Some(1.244e-2),
            ux_frequency: Some(3.8),
            uy_mean: 1.23e-3,
            uy_amplitude: 8.06e-2,
            uy_frequency: 2.0,
            drag_mean: Some(208.83),
            drag_amplitude: Some(73.75),
            drag_frequency: Some(3.8),
            lift_mean: Some(0.88),
            lift_amplitude: Some(234.2),
            lift_frequency: Some(2.0),
        }),
        TurekHronTest::Fsi3 => Some(PublishedPeriodic {
            ux_mean: None,
            ux_amplitude: None,
            ux_frequency: Some(10.9),
            uy_mean: 1.48e-3,
            uy_amplitude: 3.438e-2,
            uy_frequency: 5.3,
            drag_mean: None,
            drag_amplitude: None,
            drag_frequency: None,
            lift_mean: None,
            lift_amplitude: None,
            lift_frequency: None,
        }),
        _ => None,
    }
}

/// The scene's parts of a case: parameters, published test and mesh level.
#[derive(Debug, Clone)]
pub struct TurekHronSetup {
    /// The physical parameters.
    pub params: TurekHronParams,
    /// Which model: CSM, CFD or FSI.
    pub model: TurekHronModel,
    /// The published test (FSI2, CFD1, ...).
    pub benchmark: TurekHronTest,
    /// Mesh level (`mesh.level`, default 1).
    pub level: u32,
    /// The benchmark geometry.
    pub geometry: TurekHronGeometry,
    /// Mesh options (`mesh.sequence`).
    pub mesh_opts: TurekHronMeshOpts,
}

impl TurekHronSetup {
    /// From a case of kind `turek_hron`.
    pub fn from_case(case: &Case) -> Result<Self> {
        if case.problem.kind != ProblemKind::TurekHron {
            return Err(VelumError::case("problem.kind", format!("{} is not turek_hron", case.problem.kind.as_str())));
        }
        let s = case.turek_hron.as_ref().ok_or_else(|| VelumError::case("turek_hron", "section [turek_hron] is required"))?;
        s.validate("turek_hron")?;
        Ok(TurekHronSetup {
            params: TurekHronParams::from_section(s),
            model: s.model,
            benchmark: s.benchmark,
            level: case.mesh.level.unwrap_or(1),
            geometry: TurekHronGeometry::benchmark(),
            mesh_opts: mesh_opts(case),
        })
    }
    /// The materials and the mesh of a case whose model must be `model` (`why` the error otherwise).
    fn params_and_mesh(case: &Case, model: TurekHronModel, why: &'static str) -> Result<(TurekHronParams, TurekHronMesh)> {
        let s = TurekHronSetup::from_case(case)?;
        if s.model != model {
            return Err(VelumError::case("turek_hron.model", why));
        }
        Ok((s.params, TurekHronMesh::build(&s.geometry, s.level, &s.mesh_opts)?))
    }
}

/// The level sequence of Turek-Hron cases without `mesh.sequence`.
pub const DEFAULT_SEQUENCE: MeshSequence = MeshSequence::Corner;

/// Mesh options of a Turek-Hron case: `mesh.sequence` ("corner", the
/// default [`DEFAULT_SEQUENCE`], or "uniform", the old fixed geometric
/// grading; validated by the case reader).
pub fn mesh_opts(case: &Case) -> TurekHronMeshOpts {
    let sequence = case.mesh.sequence.as_deref().and_then(MeshSequence::parse).unwrap_or(DEFAULT_SEQUENCE);
    TurekHronMeshOpts::for_sequence(sequence)
}

/// No slip on the walls and the cylinder (fluid nodes that are not flag
/// controls when `flag_moves`; all flag nodes too otherwise), the inflow
/// profile at the inlet and the outflow condition. Returns the inflow raw dofs
/// with their full values.
fn apply_bcs(db: &mut DofMapBuilder, mesh: &TurekHronMesh, lay: &FluidLayout, outflow: Outflow, flag_moves: bool) -> Vec<(usize, f64)> {
    let h = mesh.geom.height;
    let nn = mesh.fluid.n_nodes();
    let mut noslip = vec![false; nn];
    for b in [ThBoundary::WallBottom, ThBoundary::WallTop, ThBoundary::Cylinder] {
        for &n in mesh.boundary(b) {
            noslip[n] = true;
        }
    }
    for b in [ThBoundary::FlagBottom, ThBoundary::FlagTip, ThBoundary::FlagTop] {
        for &n in mesh.boundary(b) {
            noslip[n] = !flag_moves;
        }
    }
    if outflow == Outflow::Parallel {
        for &n in mesh.boundary(ThBoundary::Outlet) {
            db.fix(lay.vel(n, 1), 0.0);
        }
    }
    crate::models::channel::fix_inflow_and_noslip(db, lay, &mesh.fluid.nodes, &[(mesh.boundary(ThBoundary::Inlet), [0.0, h, 1.0])], &noslip)
}

/// The inflow ramp's length t_r / (D/U) in nondimensional time (0: ramp off or none).
fn ramp_length(on: bool, params: &TurekHronParams, groups: &TurekHronGroups) -> f64 {
    if on && params.ramp_time > 0.0 {
        params.ramp_time / groups.time_scale
    } else {
        0.0
    }
}

/// Offsets with the inflow ramped at nondimensional time t (ramp `tr`, same units).
fn ramped<'a>(base: &'a Offsets, inflow: &[(usize, f64)], t: f64, tr: f64) -> Cow<'a, Offsets> {
    let (r, dr) = super::cosine_ramp(t, tr);
    if r == 1.0 && dr == 0.0 {
        return Cow::Borrowed(base);
    }
    let mut o = base.clone();
    for &(a, v) in inflow {
        o.value[a] = v * r;
        o.rate[a] = v * dr;
    }
    Cow::Owned(o)
}

/// Consistent-reaction force F* = -sum_n r_u(n) over `body` (nondimensional).
fn body_force_sum(body: &[usize], lay: &FluidLayout, r: &[f64]) -> [f64; 2] {
    let mut f = [0.0; 2];
    for &n in body {
        f[0] -= r[lay.vel(n, 0)];
        f[1] -= r[lay.vel(n, 1)];
    }
    f
}

/// int |f|^2 dA over a nine-node element with node positions x and nodal
/// values f (3 x 3 Gauss, exact for the biquadratic map's area).
fn q9_square_integral(x: &[[f64; 2]; 9], f: &[[f64; 2]; 9]) -> f64 {
    let g = [-(0.6f64).sqrt(), 0.0, (0.6f64).sqrt()];
    let w = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
    let mut s = 0.0;
    for (j, &t) in g.iter().enumerate() {
        for (i, &r) in g.iter().enumerate() {
            let (n, dn) = q9_shape(r, t);
            let mut jac = [[0.0; 2]; 2];
            let mut v = [0.0; 2];
            for a in 0..9 {
                for k in 0..2 {
                    jac[k][0] += x[a][k] * dn[a][0];
                    jac[k][1] += x[a][k] * dn[a][1];
                    v[k] += n[a] * f[a][k];
                }
            }
            let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
            s += w[i] * w[j] * det.abs() * (v[0] * v[0] + v[1] * v[1]);
        }
    }
    s
}

/// The overlaps of a complex transverse deflection w sampled at the stations
/// x (increasing, the clamped root first) with the cantilever shapes
/// ([`crate::analysis::shapes`], length x_last - x_0).
pub(crate) fn cantilever_overlaps(x: &[f64], w: &[faer::c64]) -> Vec<f64> {
    let Some((&x0, &x1)) = x.first().zip(x.last()) else { return Vec::new() };
    let s: Vec<f64> = x.iter().map(|p| p - x0).collect();
    crate::analysis::shapes::cantilever_overlaps(&s, x1 - x0, w)
}

// ---------------------------------------------------------------- CSM

/// The flag alone, clamped on its arc face, under gravity (CSM tests).
pub struct TurekHronCsm {
    /// The benchmark geometry.
    pub geometry: TurekHronGeometry,
    /// Mesh level.
    pub level: u32,
    /// The physical parameters.
    pub params: TurekHronParams,
    /// Their groups and scales.
    pub groups: TurekHronGroups,
    /// The flag's Q9 plane-strain model.
    pub solid: Solid2d,
    /// Gravity load factor (continuation parameter; 1 = the case's gravity).
    pub load_factor: f64,
    point_a: usize,
}

impl TurekHronCsm {
    /// Build on the flag mesh of `level`.
    pub fn new(params: TurekHronParams, geometry: TurekHronGeometry, level: u32, opts: &TurekHronMeshOpts) -> Result<Self> {
        params.check()?;
        let pm = flag_mesh(&geometry, level, opts)?;
        let sp = Solid2dParams {
            length: geometry.x_tip() - geometry.x_attach(),
            thickness: geometry.flag_thickness,
            poisson: params.nu_s,
            lambda_sq: 1.0,
            law: params.law,
            n_gauss: 3,
        };
        let (nc, nr) = pm.grid();
        let point_a = pm.node(nc - 1, (nr - 1) / 2);
        let solid = Solid2d::new(sp, pm)?;
        let groups = params.groups();
        let mut m = TurekHronCsm { geometry, level, params, groups, solid, load_factor: 1.0, point_a };
        m.set_load_factor(1.0);
        Ok(m)
    }
    /// From a case with `turek_hron.model = "csm"`.
    pub fn from_case(case: &Case) -> Result<Self> {
        let s = TurekHronSetup::from_case(case)?;
        if s.model != TurekHronModel::Csm {
            return Err(VelumError::case("turek_hron.model", "must be \"csm\" for the flag alone"));
        }
        Self::new(s.params, s.geometry, s.level, &s.mesh_opts)
    }
    /// Gravity scaled by f (the body force is f b).
    pub fn set_load_factor(&mut self, f: f64) {
        self.load_factor = f;
        self.solid.solid.body_force = [0.0, -f * self.groups.gravity_body_force];
    }
    /// The undeformed flag at rest.
    pub fn initial_state(&self) -> Vec<f64> {
        self.solid.state_from_displacement(|_| [0.0, 0.0])
    }
    /// Displacement perturbation [dX, dY] (units of D, complex) of the
    /// centreline nodes (mid-thickness row) for a vector x, with their reference x.
    pub(crate) fn centreline_perturbation(&self, x: &[faer::c64]) -> Vec<(f64, [faer::c64; 2])> {
        let z = vec![0.0; self.solid.asm.map.n_raw];
        let re: Vec<f64> = x.iter().map(|v| v.re).collect();
        let im: Vec<f64> = x.iter().map(|v| v.im).collect();
        let (dr, di) = (self.solid.asm.map.expand(&re, Some(&z)), self.solid.asm.map.expand(&im, Some(&z)));
        let pm = &self.solid.mesh;
        let (nc, nr) = pm.grid();
        (0..nc)
            .map(|c| {
                let n = pm.node(c, (nr - 1) / 2);
                let (a, b) = (PlateMesh::raw_dof(0, n, 0), PlateMesh::raw_dof(0, n, 1));
                (pm.coords(n)[0], [faer::c64::new(dr[a], di[a]), faer::c64::new(dr[b], di[b])])
            })
            .collect()
    }
    /// Displacement of point A [m].
    pub fn displacement_a(&self, q: &[f64]) -> [f64; 2] {
        let raw = self.solid.raw(q);
        let x0 = self.solid.mesh.coords(self.point_a);
        let d = LENGTH_SCALE;
        [d * (raw[4 * self.point_a] - x0[0]), d * (raw[4 * self.point_a + 1] - x0[1])]
    }
    pub(crate) fn info(&self) -> ModelInfo {
        let m = &self.solid.mesh;
        ModelInfo {
            model: "turek_hron csm: Q9 plane-strain large-displacement flag clamped on the cylinder arc, under gravity".into(),
            mesh: format!("flag level {}: {} x {} Q9 elements (curved first column)", self.level, m.nx, m.ny),
            elements: m.n_elements(),
            nodes: m.n_nodes(),
            unknowns: self.solid.asm.n(),
            nonzeros: self.solid.asm.nnz(),
            parameters: ModelParameters::TurekHron { params: self.params, groups: self.groups, geometry: self.geometry, level: None },
        }
    }
}

crate::system::delegate_system!(TurekHronCsm, solid);

impl Parametric for TurekHronCsm {
    fn parameter(&self) -> f64 {
        self.load_factor
    }
    fn set_parameter(&mut self, p: f64) {
        self.set_load_factor(p)
    }
    fn parameter_name(&self) -> &'static str {
        "load factor"
    }
}

/// `Parametric` in the mean inflow speed U [m/s] (`params.u_mean`,
/// `set_u_mean`): the continuation parameter of both flow models.
macro_rules! parametric_in_u {
    ($t:ty) => {
        impl Parametric for $t {
            fn parameter(&self) -> f64 {
                self.params.u_mean
            }
            fn set_parameter(&mut self, p: f64) {
                self.set_u_mean(p)
            }
            fn parameter_name(&self) -> &'static str {
                "U [m/s]"
            }
        }
    };
}

// ---------------------------------------------------------------- CFD

/// The rigid cylinder and flag in channel flow (CFD tests).
pub struct TurekHronCfd {
    /// The fluid mesh (the flag's faces are walls).
    pub mesh: TurekHronMesh,
    /// Taylor-Hood Navier-Stokes on it.
    pub model: FluidModel,
    /// The physical parameters.
    pub params: TurekHronParams,
    /// Their groups and scales.
    pub groups: TurekHronGroups,
    /// Inflow raw dofs with their full values.
    pub inflow: Vec<(usize, f64)>,
    /// Inflow ramp of `params.ramp_time` on (transients from rest); off for steady and eigen solves.
    pub ramp: bool,
    body: Vec<usize>,
}

impl TurekHronCfd {
    /// Build on `mesh` (positions fixed at the reference, no slip on the flag).
    pub fn new(params: TurekHronParams, mesh: TurekHronMesh) -> Result<Self> {
        params.check()?;
        let lay = FluidLayout::new(0, &mesh.fluid, 0);
        let mut db = DofMapBuilder::new(lay.n_raw());
        fix_positions(&mut db, &mesh.fluid, &lay);
        let inflow = apply_bcs(&mut db, &mesh, &lay, params.outflow, false);
        set_pressure_algebraic(&mut db, &lay);
        let groups = params.groups();
        let mut kernel = FluidKernel::new(groups.re, groups.st);
        kernel.shape_derivatives = false;
        let model = FluidModel::new(mesh.fluid.clone(), lay, kernel, db, None)?;
        let body = mesh.body_nodes();
        Ok(TurekHronCfd { mesh, model, params, groups, inflow, ramp: false, body })
    }
    /// From a case with `turek_hron.model = "cfd"`.
    pub fn from_case(case: &Case) -> Result<Self> {
        let (params, mesh) = TurekHronSetup::params_and_mesh(case, TurekHronModel::Cfd, "must be \"cfd\" for the rigid obstacle")?;
        Self::new(params, mesh)
    }
    /// Move along the flow-speed path (Re = U D / nu_f).
    pub(crate) fn set_u_mean(&mut self, u: f64) {
        self.params.u_mean = u;
        self.groups = self.params.groups();
        self.model.kernel.re = self.groups.re;
    }
    /// Switch the inflow ramp (1 - cos(pi t / t_r))/2, t_r = `params.ramp_time`, on (transients) or off.
    pub fn set_inflow_ramp(&mut self, on: bool) {
        self.ramp = on;
    }
    /// Ramp time in the nondimensional time D/U (0: no ramp).
    fn ramp_nondim(&self) -> f64 {
        ramp_length(self.ramp, &self.params, &self.groups)
    }
    /// Offsets (inflow ramp) at nondimensional time t.
    pub fn offsets_at(&self, t: f64) -> Cow<'_, Offsets> {
        ramped(&self.model.offsets, &self.inflow, t, self.ramp_nondim())
    }
    /// Initial guess: the inflow profile everywhere, p = 0.
    pub fn initial_guess(&self) -> Vec<f64> {
        let h = self.mesh.geom.height;
        self.model.state_from(|x| [poiseuille(x[1], 0.0, h, 1.0), 0.0], |_| 0.0)
    }
    /// Raw values and rates at time t.
    pub fn raw_state(&self, t: f64, q: &[f64], qdot: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let off = self.offsets_at(t);
        (self.model.asm.map.expand(q, Some(&off.value)), self.model.asm.map.expand(qdot, Some(&off.rate)))
    }
    /// Drag and lift on cylinder + flag [N/m] (consistent reaction).
    pub fn forces(&self, t: f64, q: &[f64], qdot: &[f64]) -> [f64; 2] {
        let (raw, rate) = self.raw_state(t, q, qdot);
        let r = fluid_residual_raw(&self.model.kernel, &self.mesh.fluid, &self.model.layout, &raw, &rate);
        let f = body_force_sum(&self.body, &self.model.layout, &r);
        [f[0] * self.groups.force_scale, f[1] * self.groups.force_scale]
    }
    /// Steady drag and lift [N/m].
    pub fn steady_forces(&self, q: &[f64]) -> [f64; 2] {
        self.forces(0.0, q, &vec![0.0; q.len()])
    }
    pub(crate) fn info(&self) -> ModelInfo {
        ModelInfo {
            model: "turek_hron cfd: Taylor-Hood Navier-Stokes around the rigid cylinder and flag".into(),
            mesh: format!(
                "Turek-Hron block mesh level {}: {} fluid elements, {} nodes",
                self.mesh.level,
                self.mesh.fluid.n_elems(),
                self.mesh.fluid.n_nodes()
            ),
            elements: self.mesh.fluid.n_elems(),
            nodes: self.mesh.fluid.n_nodes(),
            unknowns: self.model.asm.n(),
            nonzeros: self.model.asm.nnz(),
            parameters: ModelParameters::TurekHron {
                params: self.params,
                groups: self.groups,
                geometry: self.mesh.geom,
                level: Some(self.mesh.level),
            },
        }
    }
}

crate::system::system_on_assembler!(TurekHronCfd, |m, t| { asm: m.model.asm, kernels: [&m.model.kernel as &dyn Kernel], offsets: m.offsets_at(t) }, {
    fn field_names(&self) -> Vec<&'static str> {
        self.model.field_names()
    }
    fn dof_field(&self, j: usize) -> usize {
        self.model.dof_field(j)
    }
});

parametric_in_u!(TurekHronCfd);

// ---------------------------------------------------------------- FSI

/// The monolithic FSI model of the benchmark.
pub struct TurekHronFsi {
    /// The fluid and flag meshes with their node update.
    pub mesh: TurekHronMesh,
    /// Raw-dof layout of the fluid (velocity, pressure, positions).
    pub lay: FluidLayout,
    /// Raw dof of the first structural dof (flag node i owns base + 4 i + [X, Y, VX, VY]).
    pub base: usize,
    /// The ALE Navier-Stokes kernel.
    pub fluid: FluidKernel,
    /// The flag's Q9 plane-strain kernel.
    pub solid: SolidKernel,
    /// The monolithic assembler (coupling and node update as constraints).
    pub asm: Assembler,
    /// Values and rates of the constrained raw dofs (the inflow).
    pub offsets: Offsets,
    /// Inflow raw dofs with their full values.
    pub inflow: Vec<(usize, f64)>,
    /// The physical parameters.
    pub params: TurekHronParams,
    /// Their groups and scales.
    pub groups: TurekHronGroups,
    /// Fluid traction on the flag on (false: Q = 0 in the coupling, the flag keeps moving the mesh).
    pub traction: bool,
    /// Inflow ramp of `params.ramp_time` on (transients from rest); off for steady and eigen solves.
    pub ramp: bool,
    body: Vec<usize>,
}

impl TurekHronFsi {
    /// Build on `mesh`.
    pub fn new(params: TurekHronParams, mesh: TurekHronMesh) -> Result<Self> {
        params.check()?;
        let groups = params.groups();
        let nc = mesh.control_points().len();
        let lay = FluidLayout::new(0, &mesh.fluid, nc);
        let base = lay.end();
        let pm: &PlateMesh = &mesh.flag;
        let mut db = DofMapBuilder::new(base + pm.n_raw());
        // node update: x_n = c_n + sum_k w_nk P_k
        for n in 0..mesh.fluid.n_nodes() {
            let (w, c) = mesh.update_weights(n);
            for k in 0..2 {
                if w.is_empty() {
                    db.fix(lay.pos(n, k), c[k]);
                } else {
                    db.constrain(lay.pos(n, k), w.iter().map(|&(cp, wk)| (lay.ctrl_pos(cp, k), wk)).collect(), c[k], vec![]);
                }
            }
        }
        let inflow = apply_bcs(&mut db, &mesh, &lay, params.outflow, true);
        // no slip on the flag, u = St V, momentum rows onto V (then onto the structure, times Q)
        for (c, cp) in mesh.control_points().iter().enumerate() {
            for k in 0..2 {
                db.constrain(lay.vel(cp.fluid_node, k), vec![(lay.ctrl_vel(c, k), groups.st)], 0.0, vec![(lay.ctrl_vel(c, k), 1.0)]);
                db.constrain(lay.ctrl_pos(c, k), vec![(PlateMesh::raw_dof(base, cp.solid_node, k), 1.0)], 0.0, vec![]);
                let v = PlateMesh::raw_dof(base, cp.solid_node, 2 + k);
                db.constrain_grouped(lay.ctrl_vel(c, k), vec![(v, 1.0)], 0.0, vec![(v, 1.0)], GROUP_TRACTION);
            }
        }
        set_pressure_algebraic(&mut db, &lay);
        clamp_upstream_face(&mut db, pm, base);
        let sp = Solid2dParams {
            length: mesh.geom.x_tip() - mesh.geom.x_attach(),
            thickness: mesh.geom.flag_thickness,
            poisson: params.nu_s,
            lambda_sq: groups.lambda_sq,
            law: params.law,
            n_gauss: 3,
        };
        let mut solid = plate_kernel(pm, &sp)?;
        solid.body_force = [0.0, -groups.gravity_body_force];
        let blocks = vec![connectivity(&mesh.fluid, &lay)?, plate_block(pm, base)];
        let map = db.build()?;
        let mut asm = Assembler::new(map, blocks)?;
        asm.set_group_scale(GROUP_TRACTION, groups.q);
        let offsets = Offsets::from_map(&asm.map);
        let fluid = FluidKernel::new(groups.re, groups.st);
        let body = mesh.body_nodes();
        Ok(TurekHronFsi { mesh, lay, base, fluid, solid, asm, offsets, inflow, params, groups, traction: true, ramp: false, body })
    }
    /// From a case with `turek_hron.model = "fsi"`.
    pub fn from_case(case: &Case) -> Result<Self> {
        let (params, mesh) = TurekHronSetup::params_and_mesh(case, TurekHronModel::Fsi, "must be \"fsi\" for the coupled problem")?;
        Self::new(params, mesh)
    }
    /// Move along the flow-speed path, materials fixed: Re, Q and Lambda^2 follow U.
    pub(crate) fn set_u_mean(&mut self, u: f64) {
        self.params.u_mean = u;
        self.groups = self.params.groups();
        self.fluid.re = self.groups.re;
        self.solid.lambda_sq = self.groups.lambda_sq;
        self.asm.set_group_scale(GROUP_TRACTION, if self.traction { self.groups.q } else { 0.0 });
    }
    /// Switch the fluid traction on the flag on or off (Q = 0 in the coupling).
    pub fn set_traction(&mut self, on: bool) {
        self.traction = on;
        self.asm.set_group_scale(GROUP_TRACTION, if on { self.groups.q } else { 0.0 });
    }
    /// Override the coupling scale Q (keeping Re and Lambda^2), e.g. for checks of the coupling blocks.
    pub(crate) fn set_coupling_scale(&mut self, q: f64) {
        self.asm.set_group_scale(GROUP_TRACTION, q);
    }
    /// Switch the inflow ramp (1 - cos(pi t / t_r))/2, t_r = `params.ramp_time`, on (transients) or off.
    pub fn set_inflow_ramp(&mut self, on: bool) {
        self.ramp = on;
    }
    /// Ramp time in the nondimensional time D/U (0: no ramp).
    fn ramp_nondim(&self) -> f64 {
        ramp_length(self.ramp, &self.params, &self.groups)
    }
    /// Offsets (inflow ramp) at nondimensional time t.
    pub fn offsets_at(&self, t: f64) -> Cow<'_, Offsets> {
        ramped(&self.offsets, &self.inflow, t, self.ramp_nondim())
    }
    /// Raw values at time t.
    pub fn raw(&self, t: f64, q: &[f64]) -> Vec<f64> {
        self.asm.map.expand(q, Some(&self.offsets_at(t).value))
    }
    /// The undeformed flag at rest, the fluid at rest (inflow values from the offsets).
    pub fn initial_state(&self) -> Vec<f64> {
        let mut raw = self.offsets.value.clone();
        for i in 0..self.mesh.flag.n_nodes() {
            let x = self.mesh.flag.coords(i);
            raw[PlateMesh::raw_dof(self.base, i, 0)] = x[0];
            raw[PlateMesh::raw_dof(self.base, i, 1)] = x[1];
        }
        self.asm.map.restrict(&raw)
    }
    /// Initial guess: undeformed flag, the inflow profile in the fluid, p = 0.
    pub fn initial_guess(&self) -> Vec<f64> {
        let mut raw = self.asm.map.expand(&self.initial_state(), None);
        let h = self.mesh.geom.height;
        for n in 0..self.mesh.fluid.n_nodes() {
            raw[self.lay.vel(n, 0)] = poiseuille(self.mesh.fluid.nodes[n][1], 0.0, h, 1.0);
        }
        self.asm.map.restrict(&raw)
    }
    /// Displacement of point A [m].
    pub fn displacement_a(&self, q: &[f64]) -> [f64; 2] {
        let raw = self.raw(0.0, q);
        let a = self.mesh.point_a_node();
        let x0 = self.mesh.flag.coords(a);
        let d = LENGTH_SCALE;
        [d * (raw[PlateMesh::raw_dof(self.base, a, 0)] - x0[0]), d * (raw[PlateMesh::raw_dof(self.base, a, 1)] - x0[1])]
    }
    /// Drag and lift on cylinder + flag [N/m] (consistent reaction of the fluid residual).
    pub fn forces(&self, t: f64, q: &[f64], qdot: &[f64]) -> [f64; 2] {
        let off = self.offsets_at(t);
        let raw = self.asm.map.expand(q, Some(&off.value));
        let rate = self.asm.map.expand(qdot, Some(&off.rate));
        let r = fluid_residual_raw(&self.fluid, &self.mesh.fluid, &self.lay, &raw, &rate);
        let f = body_force_sum(&self.body, &self.lay, &r);
        [f[0] * self.groups.force_scale, f[1] * self.groups.force_scale]
    }
    /// Steady drag and lift [N/m].
    pub fn steady_forces(&self, q: &[f64]) -> [f64; 2] {
        self.forces(0.0, q, &vec![0.0; q.len()])
    }
    /// Fluid node positions of state q (the node update of the flag's nodes).
    pub(crate) fn fluid_positions(&self, q: &[f64]) -> Vec<[f64; 2]> {
        let raw = self.raw(0.0, q);
        (0..self.mesh.fluid.n_nodes()).map(|n| [raw[self.lay.pos(n, 0)], raw[self.lay.pos(n, 1)]]).collect()
    }
    /// The raw perturbation of a free vector v: the affine map without its
    /// offsets (constrained dofs follow their constraints, fixed ones are 0).
    pub(crate) fn raw_perturbation(&self, v: &[f64]) -> Vec<f64> {
        self.asm.map.expand(v, Some(&vec![0.0; self.asm.map.n_raw]))
    }
    /// Kinetic energies of a complex perturbation x about the state q,
    /// (fluid, flag), in units of rho_f U^2 D^2 per unit depth:
    /// E_f = 1/2 int |u'|^2 dA over the fluid at q, E_s = 1/2 (rho_s/rho_f) int |V'|^2 dA_0
    /// over the flag's reference area (real and imaginary parts added).
    pub(crate) fn kinetic_energies(&self, q: &[f64], x: &[faer::c64]) -> (f64, f64) {
        let raw = self.raw(0.0, q);
        let pos: Vec<[f64; 2]> = (0..self.mesh.fluid.n_nodes()).map(|n| [raw[self.lay.pos(n, 0)], raw[self.lay.pos(n, 1)]]).collect();
        let (mut ef, mut es) = (0.0, 0.0);
        for part in 0..2 {
            let v: Vec<f64> = x.iter().map(|z| if part == 0 { z.re } else { z.im }).collect();
            let d = self.raw_perturbation(&v);
            for el in &self.mesh.fluid.elems {
                let xe: [[f64; 2]; 9] = std::array::from_fn(|a| pos[el[a]]);
                let fe: [[f64; 2]; 9] = std::array::from_fn(|a| [d[self.lay.vel(el[a], 0)], d[self.lay.vel(el[a], 1)]]);
                ef += 0.5 * q9_square_integral(&xe, &fe);
            }
            let pm = &self.mesh.flag;
            for el in &pm.elements {
                let xe: [[f64; 2]; 9] = std::array::from_fn(|a| pm.coords(el[a]));
                let fe: [[f64; 2]; 9] =
                    std::array::from_fn(|a| [d[PlateMesh::raw_dof(self.base, el[a], 2)], d[PlateMesh::raw_dof(self.base, el[a], 3)]]);
                es += 0.5 * self.groups.density_ratio * q9_square_integral(&xe, &fe);
            }
        }
        (ef, es)
    }
    /// Share of the kinetic energy of the perturbation x in the flag, E_s / (E_s + E_f).
    pub fn structure_share(&self, q: &[f64], x: &[faer::c64]) -> f64 {
        let (ef, es) = self.kinetic_energies(q, x);
        es / (es + ef).max(1e-300)
    }
    /// Nodes of the flag's centreline (the node row at mid-thickness, from the clamped arc to point A).
    pub(crate) fn centreline_nodes(&self) -> Vec<usize> {
        let pm = &self.mesh.flag;
        let (nc, nr) = pm.grid();
        (0..nc).map(|c| pm.node(c, (nr - 1) / 2)).collect()
    }
    /// Displacement perturbations [dX, dY] (units of D, complex) of the flag nodes `nodes` for the eigenvector x.
    fn flag_node_perturbations(&self, x: &[faer::c64], nodes: &[usize]) -> Vec<[faer::c64; 2]> {
        let re: Vec<f64> = x.iter().map(|z| z.re).collect();
        let im: Vec<f64> = x.iter().map(|z| z.im).collect();
        let (dr, di) = (self.raw_perturbation(&re), self.raw_perturbation(&im));
        let at = |n: usize, c: usize| {
            let i = PlateMesh::raw_dof(self.base, n, c);
            faer::c64::new(dr[i], di[i])
        };
        nodes.iter().map(|&n| [at(n, 0), at(n, 1)]).collect()
    }
    /// Displacement perturbation [dX, dY] of the flag centreline nodes for the
    /// eigenvector x, with their reference x.
    pub(crate) fn centreline_perturbation(&self, x: &[faer::c64]) -> Vec<(f64, [faer::c64; 2])> {
        let nodes = self.centreline_nodes();
        let p = self.flag_node_perturbations(x, &nodes);
        nodes.iter().zip(p).map(|(&n, d)| (self.mesh.flag.coords(n)[0], d)).collect()
    }
    /// Displacement perturbation of point A, [dux, duy] (units of D, complex).
    pub(crate) fn point_a_perturbation(&self, x: &[faer::c64]) -> [faer::c64; 2] {
        self.flag_node_perturbations(x, &[self.mesh.point_a_node()])[0]
    }
    /// Overlaps of the transverse centreline perturbation w(s) of x (s from the
    /// centreline's root at the arc, length l = 6 - x_root) with the
    /// Euler-Bernoulli cantilever shapes phi_k, k = 1..6 (orthogonal in L2(0, l)):
    /// o_k = |<w, phi_k>|^2 / (||w||^2 ||phi_k||^2), trapezoidal rule on the
    /// centreline nodes. Empty for a flag at rest.
    pub(crate) fn bending_overlaps(&self, x: &[faer::c64]) -> Vec<f64> {
        let c = self.centreline_perturbation(x);
        let s: Vec<f64> = c.iter().map(|p| p.0).collect();
        let w: Vec<faer::c64> = c.iter().map(|p| p.1[1]).collect();
        cantilever_overlaps(&s, &w)
    }
    /// The Euler-Bernoulli bending mode (1-based) the flag part of x is closest
    /// to, with its overlap ([`Self::bending_overlaps`]); None for a flag at rest.
    pub(crate) fn bending_mode(&self, x: &[faer::c64]) -> Option<(usize, f64)> {
        self.bending_overlaps(x).into_iter().enumerate().map(|(k, o)| (k + 1, o)).max_by(|a, b| a.1.total_cmp(&b.1))
    }
    /// Free-vector weights selecting the structure's unknowns (eigenvector overlap).
    pub fn structure_weights(&self) -> Vec<f64> {
        (0..self.asm.n()).map(|j| if self.asm.map.raw_index(j) >= self.base { 1.0 } else { 0.0 }).collect()
    }
    /// Max-norm of the residual over the structure's rows and over the fluid's rows at a steady state.
    pub fn residual_split(&self, q: &[f64]) -> Result<(f64, f64)> {
        let mut a = Assembled::default();
        self.assemble(0.0, q, &vec![0.0; q.len()], Want::RESIDUAL, &mut a)?;
        let (mut rs, mut rf) = (0.0f64, 0.0f64);
        for (j, r) in a.r.iter().enumerate() {
            if self.asm.map.raw_index(j) >= self.base {
                rs = rs.max(r.abs())
            } else {
                rf = rf.max(r.abs())
            }
        }
        Ok((rs, rf))
    }
    pub(crate) fn info(&self) -> ModelInfo {
        let pm = &self.mesh.flag;
        ModelInfo {
            model: "turek_hron fsi: Taylor-Hood ALE Navier-Stokes + Q9 plane-strain large-displacement flag, monolithic".into(),
            mesh: format!(
                "Turek-Hron block mesh level {}: {} fluid elements, {} fluid nodes, {} control points; flag {} x {} Q9 elements",
                self.mesh.level,
                self.mesh.fluid.n_elems(),
                self.mesh.fluid.n_nodes(),
                self.mesh.control_points().len(),
                pm.nx,
                pm.ny
            ),
            elements: self.mesh.fluid.n_elems() + pm.n_elements(),
            nodes: self.mesh.fluid.n_nodes() + pm.n_nodes(),
            unknowns: self.asm.n(),
            nonzeros: self.asm.nnz(),
            parameters: ModelParameters::TurekHron {
                params: self.params,
                groups: self.groups,
                geometry: self.mesh.geom,
                level: Some(self.mesh.level),
            },
        }
    }
    fn raw_field(&self, a: usize) -> usize {
        if a >= self.base {
            if (a - self.base) % 4 >= 2 {
                4
            } else {
                3
            }
        } else {
            self.lay.fsi_field(a)
        }
    }
}

crate::system::system_on_assembler!(TurekHronFsi, |m, t| { asm: m.asm, kernels: [&m.fluid as &dyn Kernel, &m.solid as &dyn Kernel], offsets: m.offsets_at(t) }, {
    super::fsi_field_methods!();
    fn inadmissible(&self, q: &[f64]) -> Option<String> {
        super::inverted_element(&self.mesh.fluid, &self.fluid_positions(q))
    }
    fn diagnose(&self, q: &[f64]) -> Option<String> {
        Some(super::mesh_quality(&self.mesh.fluid, &self.fluid_positions(q)))
    }
});

parametric_in_u!(TurekHronFsi);

// ---------------------------------------------------------------- the scene of a case

/// One of the scene's three models, as a case selects it.
pub enum TurekHronScene {
    /// The flag alone (`model = "csm"`).
    Csm(TurekHronCsm),
    /// The rigid obstacle's flow (`model = "cfd"`).
    Cfd(TurekHronCfd),
    /// The coupled problem (`model = "fsi"`).
    Fsi(TurekHronFsi),
}

/// Observables of a state (SI units; None where the model has no such quantity).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TurekHronObservables {
    /// Displacement of point A [m].
    pub ux: Option<f64>,
    /// Displacement of point A along y [m].
    pub uy: Option<f64>,
    /// Force on cylinder + flag per unit depth [N/m].
    pub drag: Option<f64>,
    /// Lift [N/m].
    pub lift: Option<f64>,
}

impl TurekHronScene {
    /// The model a case of kind `turek_hron` selects (mesh level `mesh.level`, default 1).
    pub fn from_case(case: &Case) -> Result<Self> {
        let s = TurekHronSetup::from_case(case)?;
        Ok(match s.model {
            TurekHronModel::Csm => TurekHronScene::Csm(TurekHronCsm::new(s.params, s.geometry, s.level, &s.mesh_opts)?),
            TurekHronModel::Cfd => {
                TurekHronScene::Cfd(TurekHronCfd::new(s.params, TurekHronMesh::build(&s.geometry, s.level, &s.mesh_opts)?)?)
            }
            TurekHronModel::Fsi => {
                TurekHronScene::Fsi(TurekHronFsi::new(s.params, TurekHronMesh::build(&s.geometry, s.level, &s.mesh_opts)?)?)
            }
        })
    }
    /// The assembled system (for Newton, time stepping, eigen solves, Jacobian checks).
    pub fn system(&self) -> &dyn System {
        match self {
            TurekHronScene::Csm(m) => m,
            TurekHronScene::Cfd(m) => m,
            TurekHronScene::Fsi(m) => m,
        }
    }
    /// The system with its continuation parameter (U [m/s], or the gravity load factor for CSM).
    pub fn parametric(&mut self) -> &mut dyn Parametric {
        match self {
            TurekHronScene::Csm(m) => m,
            TurekHronScene::Cfd(m) => m,
            TurekHronScene::Fsi(m) => m,
        }
    }
    /// Which of the three models it is.
    pub fn model(&self) -> TurekHronModel {
        match self {
            TurekHronScene::Csm(_) => TurekHronModel::Csm,
            TurekHronScene::Cfd(_) => TurekHronModel::Cfd,
            TurekHronScene::Fsi(_) => TurekHronModel::Fsi,
        }
    }
    /// Its physical parameters.
    pub fn params(&self) -> TurekHronParams {
        match self {
            TurekHronScene::Csm(m) => m.params,
            TurekHronScene::Cfd(m) => m.params,
            TurekHronScene::Fsi(m) => m.params,
        }
    }
    pub(crate) fn info(&self) -> ModelInfo {
        match self {
            TurekHronScene::Csm(m) => m.info(),
            TurekHronScene::Cfd(m) => m.info(),
            TurekHronScene::Fsi(m) => m.info(),
        }
    }
    /// Observables of a steady state.
    pub(crate) fn observables(&self, q: &[f64]) -> TurekHronObservables {
        match self {
            TurekHronScene::Csm(m) => {
                let a = m.displacement_a(q);
                TurekHronObservables { ux: Some(a[0]), uy: Some(a[1]), drag: None, lift: None }
            }
            TurekHronScene::Cfd(m) => {
                let f = m.steady_forces(q);
                TurekHronObservables { ux: None, uy: None, drag: Some(f[0]), lift: Some(f[1]) }
            }
            TurekHronScene::Fsi(m) => {
                let (a, f) = (m.displacement_a(q), m.steady_forces(q));
                TurekHronObservables { ux: Some(a[0]), uy: Some(a[1]), drag: Some(f[0]), lift: Some(f[1]) }
            }
        }
    }
}

/// Relative errors value / published - 1 (positive: too large in magnitude)
/// of `v` against published `p` where both exist.
pub(crate) fn relative_errors(v: &TurekHronObservables, p: Option<&PublishedSteady>) -> TurekHronObservables {
    let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => Some(a / b - 1.0),
        _ => None,
    };
    match p {
        None => TurekHronObservables { ux: None, uy: None, drag: None, lift: None },
        Some(p) => TurekHronObservables { ux: rel(v.ux, p.ux), uy: rel(v.uy, p.uy), drag: rel(v.drag, p.drag), lift: rel(v.lift, p.lift) },
    }
}

// ---------------------------------------------------------------- VTK grids and dof labels

impl TurekHronFsi {
    /// Fields of state q at time t (the inflow of time t).
    pub fn sample_fields(&self, t: f64, q: &[f64]) -> super::fields::FieldSample {
        self.sample_raw(&self.raw(t, q))
    }
    /// Fields of a perturbation v (an eigenvector part), linear in v:
    /// positions are displacement perturbations.
    pub fn sample_perturbation(&self, v: &[f64]) -> super::fields::FieldSample {
        self.sample_raw(&self.raw_perturbation(v))
    }
    fn sample_raw(&self, raw: &[f64]) -> super::fields::FieldSample {
        super::fields::FieldSample::default().fluid(&self.mesh.fluid, &self.lay, raw).solid(&self.mesh.flag, self.base, raw)
    }
    /// VTK grid of the fluid on the moved mesh (velocity, pressure; with an
    /// eigenvector, eigen_{velocity,pressure,displacement}_{re,im}).
    pub fn fluid_grid(&self, t: f64, q: &[f64], eig: Option<&[faer::c64]>) -> Result<crate::io::vtk::UnstructuredGrid> {
        let mode = super::fields::mode_samples(eig, |v| self.sample_perturbation(v));
        super::fields::fluid_grid(&self.mesh.fluid.elems, self.sample_fields(t, q), mode)
    }
    /// VTK grid of the flag's Q9 mesh on its current configuration
    /// (displacement, velocity; with an eigenvector, mode_{displacement,velocity}_{re,im}).
    pub fn flag_grid(&self, t: f64, q: &[f64], eig: Option<&[faer::c64]>) -> Result<crate::io::vtk::UnstructuredGrid> {
        let mode = super::fields::mode_samples(eig, |v| self.sample_perturbation(v));
        super::fields::structure_grid(self.sample_fields(t, q), mode)
    }
    /// Both grids with the file-name suffix of each ("" the fluid, "_structure" the flag).
    pub fn grids(&self, t: f64, q: &[f64], eig: Option<&[faer::c64]>) -> Result<Vec<(&'static str, crate::io::vtk::UnstructuredGrid)>> {
        Ok(vec![("", self.fluid_grid(t, q, eig)?), ("_structure", self.flag_grid(t, q, eig)?)])
    }
    /// The field, node and component of each unknown (free dof) in order:
    /// fluid_velocity (fluid node, x|y), pressure (pressure node), and the flag
    /// [X, Y, VX, VY] per flag node (component 0..3); the mesh positions and
    /// the node update's control points are slaved to the flag.
    pub fn dof_labels(&self) -> Vec<super::DofLabel> {
        super::fields::fsi_dof_labels(&self.asm.map, &self.lay, |a| {
            let s = a - self.base;
            super::DofLabel { field: "flag", node: s / 4, component: s % 4 }
        })
    }
    /// Reference position (x, y in D) of the node of each unknown (the order of [`Self::dof_labels`]).
    pub fn dof_positions(&self) -> Vec<[f64; 2]> {
        let controls: Vec<[f64; 2]> = self.mesh.control_points().iter().map(|c| c.reference).collect();
        super::fields::fsi_dof_positions(&self.asm.map, &self.lay, &self.mesh.fluid, &controls, |a| {
            self.mesh.flag.coords((a - self.base) / 4)
        })
    }
}

impl TurekHronCfd {
    /// VTK grid of the fluid around the rigid cylinder and flag (velocity, pressure).
    pub fn fluid_grid(&self, q: &[f64]) -> Result<crate::io::vtk::UnstructuredGrid> {
        let (raw, _) = self.raw_state(0.0, q, &vec![0.0; q.len()]);
        let f = super::fields::FieldSample::default().fluid(&self.mesh.fluid, &self.model.layout, &raw);
        super::fields::fluid_grid(&self.mesh.fluid.elems, f, None)
    }
}

impl TurekHronScene {
    /// The VTK grids of a steady state with their file-name suffixes: the
    /// fluid ("") and the flag ("_structure") of the FSI model, the fluid of
    /// the CFD model, the flag of the CSM model (the in-vacuo plate's grid,
    /// with its stresses on the scale E_s).
    pub fn grids(&self, q: &[f64]) -> Result<Vec<(&'static str, crate::io::vtk::UnstructuredGrid)>> {
        Ok(match self {
            TurekHronScene::Csm(m) => vec![("_structure", m.solid.vtk_grid(q)?)],
            TurekHronScene::Cfd(m) => vec![("", m.fluid_grid(q)?)],
            TurekHronScene::Fsi(m) => m.grids(0.0, q, None)?,
        })
    }
}
