//! The monolithic FSI model: the plate (1-d beam or 2-d solid) in channel flow.
//!
//! One residual r(q, dq/dt; t) for fluid, structure and mesh (paper eqs 1/6,
//! 8-15), all in the FSI scales (length H, velocity U, time H/U, fluid stress
//! mu U/H, solid stress E_eff (beam) or E (solid)):
//!
//! * fluid: Taylor-Hood ALE Navier-Stokes (`physics::fluid`) on the channel mesh
//!   (`mesh::channel`), SLIT variant for the beam, THICK (conforming) for the solid;
//! * structure in first-order form (positions X and velocities V unknowns,
//!   dX/dt = V), so that one mass matrix M = -dR/d(dq/dt) exists:
//!   beam: `physics::beam` with Lambda^2 = (rho_s/rho_f) Re St^2 Q_1d,
//!   solid: `physics::solid2d` with Lambda^2 = (rho_s/rho_f) Re St^2 Q;
//! * mesh: every fluid node x_n = c_n + sum_k w_nk P_k (algebraic node update),
//!   the control points P_k being affine in structural dofs: the beam's Hermite
//!   interpolation R(xi_k) = sum_m psi_m(xi_k) d_m, or the solid's face nodes;
//! * no slip on the plate u = St dR/dt = St V(xi_k) (the control velocity);
//! * traction: the fluid momentum residual of the plate nodes is added to the
//!   structure's momentum equations with the test map delta u_n = delta R(xi_k),
//!   times Q_1d/h (beam: eq. 1 is divided by the stretching stiffness E_eff h) or
//!   Q (solid, eq. 6). By Green's formula this residual is int (p n - tau n) . delta R
//!   over both faces (eq. 10) or the wetted boundary (eq. 12): the weak,
//!   consistent form of the paper's traction, exact for the discrete Jacobian.
//!   Q is a runtime group scale of the assembler, so continuation can move it.
//!
//! All of this is affine constraints of raw dofs (`crate::assembly`), so the
//! assembled K = dr/dq contains every coupling block (traction with respect to
//! fluid and structural dofs, shape derivatives of the fluid equations with
//! respect to the structural dofs through the node update) exactly, and
//! C = dr/d(dq/dt) contains the fluid mass Re St M_f, the ALE term's mesh-velocity
//! derivative, the structural consistent masses and the fluid mass of the plate
//! nodes (added mass) in the structure's rows. The time steppers and the eigen
//! problem J x = lambda M x (J = -K, M = C) use exactly this residual.
//!
//! Moving along Re: path `ray` (change U, materials fixed): Q = Q_ref Re/Re_ref,
//! Lambda^2 = Lambda^2_ref (Re/Re_ref)^2; path `fixed`: Q and Lambda^2 fixed.
//! Q_1d = Q (1 - nu^2) for the beam (PROBLEM.md).

use crate::assembly::{Assembled, Assembler, BlockConn, DofMapBuilder, Offsets, Want};
use crate::case::{Case, ChannelSection, LoadKind, RePath, StructureModel};
use crate::elements::hermite::{gauss_legendre, hermite};
use crate::elements::kernel::{ElemOut, Kernel};
use crate::elements::shape::geometry;
use crate::elements::shape::q9_shape;
use crate::error::{Result, VelumError};
use crate::io::vtk::UnstructuredGrid;
use crate::mesh::channel::{ChannelMesh, ChannelVariant, PlateFace};
use crate::mesh::plate::{Face, PlateMesh};
use crate::models::channel::{
    apply_channel_bcs, connectivity, constrain_plate_velocity_to_controls, constrain_positions_to_controls, mesh_opts,
    set_pressure_algebraic, FluidLayout,
};
use crate::models::solid2d::{clamp_upstream_face, edge_block, face_edge_specs, plate_block, plate_kernel, Solid2dParams};
use crate::models::{fields, ModelInfo, ModelParameters};
use crate::physics::beam::{BeamElem, BeamKernel};
use crate::physics::fluid::FluidKernel;
use crate::physics::loads::{cantilever_mode, cantilever_root, mode_load};
use crate::physics::solid2d::{EdgeLoadKind, EdgeTractionKernel, SolidKernel};
use crate::system::Parametric;
use faer::c64;
use serde::Serialize;

/// Test-scale group of the fluid-to-structure traction (scale Q_1d or Q).
pub(crate) const GROUP_TRACTION: u8 = 1;
/// Raw dofs per beam node: [X, X', Y, Y', VX, VX', VY, VY'].
pub(crate) const BEAM_DOFS: usize = 8;

/// Coupling and flow parameters at the current Re.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FsiParams {
    pub re: f64,
    pub st: f64,
    /// FSI parameter Q = mu U/(E H) (2-d definition) at `re`.
    pub q: f64,
    /// Q used in the coupling: Q (1 - nu^2) for the beam, Q for the solid.
    pub q_structure: f64,
    pub lambda_sq: f64,
    pub density_ratio: f64,
    pub path: RePath,
    pub re_ref: f64,
    pub q_ref: f64,
    pub poisson: f64,
}

/// The structure part.
pub enum Structure {
    Beam {
        kernel: BeamKernel,
        /// Node coordinates xi (0 at the clamp).
        xi: Vec<f64>,
        h: f64,
        length: f64,
    },
    Solid {
        kernel: SolidKernel,
        /// Top-face traction (the mode-n start load).
        traction: EdgeTractionKernel,
        mesh: PlateMesh,
        h: f64,
        length: f64,
    },
}

/// A kernel that contributes nothing (to assemble one block alone).
struct Zero(usize);
impl Kernel for Zero {
    fn n_local(&self) -> usize {
        self.0
    }
    fn eval(&self, _e: usize, _q: &[f64], _qd: &[f64], _out: &mut ElemOut) {}
    fn name(&self) -> &str {
        "zero"
    }
    fn eval_jet(
        &self,
        _e: usize,
        _q: &[crate::elements::jet::Jet],
        _qd: &[crate::elements::jet::Jet],
        _r: &mut [crate::elements::jet::Jet],
    ) -> Option<bool> {
        Some(true)
    }
}

/// The FSI model.
pub struct Fsi {
    pub name: String,
    pub mesh: ChannelMesh,
    pub lay: FluidLayout,
    pub fluid: FluidKernel,
    pub structure: Structure,
    /// Raw dof of the first structural dof.
    pub base: usize,
    pub asm: Assembler,
    pub offsets: Offsets,
    /// Inflow raw dofs with their full (Poiseuille) values.
    pub inflow: Vec<(usize, f64)>,
    pub params: FsiParams,
    /// Inflow scale (0 = no flow) and ramp time (0 = no ramp): inflow(t) = scale ramp(t) profile.
    pub inflow_scale: f64,
    pub ramp_time: f64,
    /// Fluid traction on the plate on (false: the paper's Q = 0 run, inertia kept).
    pub traction: bool,
    /// Raw momentum-row dofs of the structure (for the fluid power).
    struct_vel_free: Vec<usize>,
}

impl Fsi {
    /// Build from a case of kind `fsi`.
    pub fn from_case(case: &Case) -> Result<Self> {
        Self::from_case_opts(case, None)
    }

    /// Build with explicit channel-mesh options (element counts at level 1;
    /// None: the defaults with the case's grading).
    pub fn from_case_opts(case: &Case, opts: Option<crate::mesh::channel::ChannelMeshOpts>) -> Result<Self> {
        let fsi = case.fsi.as_ref().ok_or_else(|| VelumError::case("fsi", "section [fsi] is required"))?;
        let flow = case.flow.as_ref().ok_or_else(|| VelumError::case("flow", "section [flow] is required"))?;
        let mut sec: ChannelSection = case.channel.clone().unwrap_or_default();
        let level = case.mesh.level.unwrap_or(1);
        let (poisson, h, length) = match fsi.structure {
            StructureModel::Beam1d => {
                let b = case.beam.as_ref().ok_or_else(|| VelumError::case("beam", "fsi.structure = \"beam1d\" needs [beam]"))?;
                if b.lambda_sq.is_some() {
                    return Err(VelumError::case(
                        "beam.lambda_sq",
                        "is derived from fsi.density_ratio, flow.re and fsi.q in FSI cases; remove it",
                    ));
                }
                if sec.thickness != 0.0 {
                    return Err(VelumError::case(
                        "channel.thickness",
                        "must be 0 (slit) for the 1-d beam; the bending thickness is beam.thickness",
                    ));
                }
                (b.poisson, b.thickness, b.length)
            }
            StructureModel::Solid2d => {
                let s = case.solid.as_ref().ok_or_else(|| VelumError::case("solid", "fsi.structure = \"solid2d\" needs [solid]"))?;
                if s.lambda_sq.is_some() {
                    return Err(VelumError::case(
                        "solid.lambda_sq",
                        "is derived from fsi.density_ratio, flow.re and fsi.q in FSI cases; remove it",
                    ));
                }
                if (sec.thickness - s.thickness).abs() > 1e-12 {
                    if case.channel.is_some() {
                        return Err(VelumError::case(
                            "channel.thickness",
                            format!("must equal solid.thickness = {} for the 2-d solid", s.thickness),
                        ));
                    }
                    sec.thickness = s.thickness;
                }
                (s.poisson, s.thickness, s.length)
            }
        };
        if (sec.plate - length).abs() > 1e-12 {
            return Err(VelumError::case("channel.plate", format!("must equal the structure length {length}")));
        }
        let mut opts = opts.unwrap_or_else(|| mesh_opts(case));
        if let (StructureModel::Solid2d, Some(ny)) = (fsi.structure, case.mesh.ny) {
            opts.n_thickness = ny;
        }
        let mesh = ChannelMesh::from_section(&sec, level, &opts)?;
        let expected = match fsi.structure {
            StructureModel::Beam1d => ChannelVariant::Slit,
            StructureModel::Solid2d => ChannelVariant::Thick,
        };
        if mesh.variant != expected {
            return Err(VelumError::solver("fsi", "channel mesh variant does not match the structure model"));
        }
        let q_struct = |q: f64| match fsi.structure {
            StructureModel::Beam1d => q * (1.0 - poisson * poisson),
            StructureModel::Solid2d => q,
        };
        let re_ref = fsi.re_ref.unwrap_or(flow.re);
        let q_here = if fsi.path == RePath::Ray { fsi.q * flow.re / re_ref } else { fsi.q };
        let qs = q_struct(q_here);
        let params = FsiParams {
            re: flow.re,
            st: flow.st,
            q: q_here,
            q_structure: qs,
            lambda_sq: fsi.density_ratio * flow.re * flow.st * flow.st * qs,
            density_ratio: fsi.density_ratio,
            path: fsi.path,
            re_ref,
            q_ref: fsi.q,
            poisson,
        };
        let law = case.solid.as_ref().map(|s| s.constitutive).unwrap_or_default();
        let n_gauss_beam = case.beam.as_ref().map(|b| b.quadrature).unwrap_or(5);
        let mut m =
            Self::build(case.name().to_string(), mesh, fsi.structure, params, h, length, law, n_gauss_beam, flow.u_upper, flow.u_lower)?;
        m.traction = fsi.traction;
        m.asm.set_group_scale(GROUP_TRACTION, if m.traction { m.params.q_structure } else { 0.0 });
        m.set_start_load(case)?;
        Ok(m)
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        name: String,
        mesh: ChannelMesh,
        model: StructureModel,
        params: FsiParams,
        h: f64,
        length: f64,
        law: crate::case::Constitutive,
        n_gauss_beam: usize,
        u_upper: f64,
        u_lower: f64,
    ) -> Result<Self> {
        let nc = mesh.control_points().len();
        let lay = FluidLayout::new(0, &mesh.fluid, nc);
        let base = lay.end();
        let g = mesh.geom;
        // structure mesh and kernel
        let (structure, n_struct_raw) = match model {
            StructureModel::Beam1d => {
                let xi = mesh.plate_xi_stations();
                let elems: Vec<BeamElem> = xi.windows(2).map(|w| BeamElem { xi_a: w[0], le: w[1] - w[0] }).collect();
                let kernel = BeamKernel::new(h, params.lambda_sq, elems, n_gauss_beam);
                let n = BEAM_DOFS * xi.len();
                (Structure::Beam { kernel, xi, h, length }, n)
            }
            StructureModel::Solid2d => {
                let pm = PlateMesh::from_stations(mesh.solid_x_stations(), mesh.solid_y_stations())?;
                let sp = Solid2dParams { length, thickness: h, poisson: params.poisson, lambda_sq: params.lambda_sq, law, n_gauss: 3 };
                let kernel = plate_kernel(&pm, &sp)?;
                let traction = EdgeTractionKernel::new(face_edge_specs(&pm, Face::Top, EdgeLoadKind::PerDeformedLength), 3)?;
                let n = pm.n_raw();
                (Structure::Solid { kernel, traction, mesh: pm, h, length }, n)
            }
        };
        let mut db = DofMapBuilder::new(base + n_struct_raw);
        constrain_positions_to_controls(&mut db, &mesh, &lay);
        let inflow = apply_channel_bcs(&mut db, &mesh, &lay, u_upper, u_lower);
        constrain_plate_velocity_to_controls(&mut db, &mesh, &lay, params.st, true);
        set_pressure_algebraic(&mut db, &lay);
        let mut blocks = vec![connectivity(&mesh.fluid, &lay)?];
        match &structure {
            Structure::Beam { kernel, xi, h, .. } => {
                // clamp: X = x_c, Y = y0, Y' = 0 and their rates; X' free
                for (k, v) in [(0, g.x_clamp), (2, g.y0), (3, 0.0), (4, 0.0), (6, 0.0), (7, 0.0)] {
                    db.fix(base + k, v);
                }
                for (c, cp) in mesh.control_points().iter().enumerate() {
                    if cp.face != PlateFace::Slit {
                        return Err(VelumError::solver("fsi", "beam coupling needs slit control points"));
                    }
                    let x = cp.lagrangian[0];
                    let e = element_of(xi, x);
                    let le = xi[e + 1] - xi[e];
                    let s = ((x - xi[e]) / le).clamp(0.0, 1.0);
                    let hm = hermite(s, le);
                    for k in 0..2 {
                        let dof = |m: usize| base + BEAM_DOFS * (e + m / 2) + 2 * k + (m % 2);
                        let tp: Vec<(usize, f64)> = (0..4).map(|m| (dof(m), hm.psi[m])).filter(|p| p.1 != 0.0).collect();
                        let tv: Vec<(usize, f64)> = (0..4).map(|m| (dof(m) + 4, hm.psi[m])).filter(|p| p.1 != 0.0).collect();
                        let sv: Vec<(usize, f64)> = tv.iter().map(|&(a, w)| (a, w / h)).collect();
                        db.constrain(lay.ctrl_pos(c, k), tp, 0.0, vec![]);
                        db.constrain_grouped(lay.ctrl_vel(c, k), tv, 0.0, sv, GROUP_TRACTION);
                    }
                }
                let ne = kernel.elems.len();
                let mut raw = Vec::with_capacity(16 * ne);
                for e in 0..ne {
                    for a in 0..2 {
                        for k in 0..BEAM_DOFS {
                            raw.push(base + BEAM_DOFS * (e + a) + k);
                        }
                    }
                }
                blocks.push(BlockConn { n_local: 16, raw });
            }
            Structure::Solid { mesh: pm, .. } => {
                clamp_upstream_face(&mut db, pm, base);
                for (c, cp) in mesh.control_points().iter().enumerate() {
                    let n = (0..pm.n_nodes())
                        .find(|&i| {
                            let x = pm.coords(i);
                            (x[0] - cp.reference[0]).abs() < 1e-9 && (x[1] - cp.reference[1]).abs() < 1e-9
                        })
                        .ok_or_else(|| {
                            VelumError::solver("fsi", format!("control point {c} at {:?} matches no solid node", cp.reference))
                        })?;
                    for k in 0..2 {
                        db.constrain(lay.ctrl_pos(c, k), vec![(PlateMesh::raw_dof(base, n, k), 1.0)], 0.0, vec![]);
                        let v = PlateMesh::raw_dof(base, n, 2 + k);
                        db.constrain_grouped(lay.ctrl_vel(c, k), vec![(v, 1.0)], 0.0, vec![(v, 1.0)], GROUP_TRACTION);
                    }
                }
                blocks.push(plate_block(pm, base));
                blocks.push(edge_block(&pm.face_edges(Face::Top), base));
            }
        }
        let map = db.build()?;
        let mut asm = Assembler::new(map, blocks)?;
        asm.set_group_scale(GROUP_TRACTION, params.q_structure);
        let offsets = Offsets::from_map(&asm.map);
        // free unknowns of the structural momentum rows (velocity raw dofs)
        let mut struct_vel_free = Vec::new();
        for a in base..base + n_struct_raw {
            let is_vel = match model {
                StructureModel::Beam1d => (a - base) % BEAM_DOFS >= 4,
                StructureModel::Solid2d => (a - base) % 4 >= 2,
            };
            if is_vel {
                if let Some(j) = asm.map.free_index(a) {
                    struct_vel_free.push(j);
                }
            }
        }
        let fluid = FluidKernel::new(params.re, params.st);
        Ok(Fsi {
            name,
            mesh,
            lay,
            fluid,
            structure,
            base,
            asm,
            offsets,
            inflow,
            params,
            inflow_scale: 1.0,
            ramp_time: 0.0,
            traction: true,
            struct_vel_free,
        })
    }

    /// Load of the paper's start (mode-n deflection `load.amplitude`, in H) at factor 1.
    pub(crate) fn set_start_load(&mut self, case: &Case) -> Result<()> {
        let ld = &case.load;
        match &mut self.structure {
            Structure::Beam { kernel, h, length, .. } => {
                let (l, hh) = (*length, *h);
                match ld.kind {
                    LoadKind::None => kernel.set_load(|_| [0.0, 0.0]),
                    LoadKind::Mode => {
                        let (n, a) = (ld.mode, ld.amplitude);
                        kernel.set_load(|x| [0.0, mode_load(n, a, x, l, hh)]);
                    }
                    k => return Err(VelumError::case("load.kind", format!("{k:?} is not supported in FSI cases (use mode or none)"))),
                }
                kernel.load_factor = 0.0;
            }
            Structure::Solid { traction, h, length, .. } => {
                let (l, hh, nu) = (*length, *h, self.params.poisson);
                let x_c = self.mesh.geom.x_clamp;
                traction.clear();
                match ld.kind {
                    LoadKind::None => {}
                    LoadKind::Mode => {
                        let (n, a) = (ld.mode, ld.amplitude);
                        let b = hh.powi(3) / (12.0 * (1.0 - nu * nu));
                        let beta = cantilever_root(n);
                        for e in 0..traction.edges.len() {
                            traction.set_edge_load(e, |x| [0.0, b * (beta / l).powi(4) * a * cantilever_mode(n, x[0] - x_c, l)]);
                        }
                    }
                    k => return Err(VelumError::case("load.kind", format!("{k:?} is not supported in FSI cases (use mode or none)"))),
                }
                traction.load_factor = 0.0;
            }
        }
        Ok(())
    }

    /// Factor of the start load (0 = released).
    pub fn set_load_factor(&mut self, f: f64) {
        match &mut self.structure {
            Structure::Beam { kernel, .. } => kernel.load_factor = f,
            Structure::Solid { traction, .. } => traction.load_factor = f,
        }
    }

    /// Set Re and move Q and Lambda^2 along the case's path.
    pub fn set_re(&mut self, re: f64) {
        let p = &mut self.params;
        p.re = re;
        if p.path == RePath::Ray {
            p.q = p.q_ref * re / p.re_ref;
        }
        p.q_structure = match self.structure {
            Structure::Beam { .. } => p.q * (1.0 - p.poisson * p.poisson),
            Structure::Solid { .. } => p.q,
        };
        p.lambda_sq = p.density_ratio * re * p.st * p.st * p.q_structure;
        self.fluid.re = re;
        match &mut self.structure {
            Structure::Beam { kernel, .. } => kernel.lambda_sq = p.lambda_sq,
            Structure::Solid { kernel, .. } => kernel.lambda_sq = p.lambda_sq,
        }
        let t = if self.traction { p.q_structure } else { 0.0 };
        self.asm.set_group_scale(GROUP_TRACTION, t);
    }

    /// Override Q (keeping Re), e.g. Q = 0 to decouple the structure from the fluid.
    /// Lambda^2 is kept (the structure keeps its inertia).
    pub(crate) fn set_q_keep_inertia(&mut self, q: f64) {
        let p = &mut self.params;
        p.q = q;
        p.q_ref = q * p.re_ref / p.re;
        p.q_structure = match self.structure {
            Structure::Beam { .. } => q * (1.0 - p.poisson * p.poisson),
            Structure::Solid { .. } => q,
        };
        let t = if self.traction { p.q_structure } else { 0.0 };
        self.asm.set_group_scale(GROUP_TRACTION, t);
    }

    fn kernels_owned(&self) -> Vec<&dyn Kernel> {
        let mut k: Vec<&dyn Kernel> = vec![&self.fluid];
        match &self.structure {
            Structure::Beam { kernel, .. } => k.push(kernel),
            Structure::Solid { kernel, traction, .. } => {
                k.push(kernel);
                k.push(traction);
            }
        }
        k
    }

    /// Offsets at time t (inflow scale and ramp).
    pub fn offsets_at(&self, t: f64) -> std::borrow::Cow<'_, Offsets> {
        let (r, dr) = super::cosine_ramp(t, self.ramp_time);
        if self.inflow_scale == 1.0 && r == 1.0 && dr == 0.0 {
            return std::borrow::Cow::Borrowed(&self.offsets);
        }
        let mut o = self.offsets.clone();
        for &(a, v) in &self.inflow {
            o.value[a] = v * self.inflow_scale * r;
            o.rate[a] = v * self.inflow_scale * dr;
        }
        std::borrow::Cow::Owned(o)
    }

    /// Raw state at time t.
    pub fn raw(&self, t: f64, q: &[f64]) -> Vec<f64> {
        let o = self.offsets_at(t);
        self.asm.map.expand(q, Some(&o.value))
    }

    /// The undeformed plate, fluid at rest (inflow Dirichlet values from the offsets).
    pub fn initial_state(&self) -> Vec<f64> {
        let mut raw = self.offsets.value.clone();
        let g = self.mesh.geom;
        match &self.structure {
            Structure::Beam { xi, .. } => {
                for (i, &x) in xi.iter().enumerate() {
                    let b = self.base + BEAM_DOFS * i;
                    raw[b] = g.x_clamp + x;
                    raw[b + 1] = 1.0;
                    raw[b + 2] = g.y0;
                    raw[b + 3] = 0.0;
                }
            }
            Structure::Solid { mesh, .. } => {
                for i in 0..mesh.n_nodes() {
                    let x = mesh.coords(i);
                    raw[PlateMesh::raw_dof(self.base, i, 0)] = x[0];
                    raw[PlateMesh::raw_dof(self.base, i, 1)] = x[1];
                }
            }
        }
        self.asm.map.restrict(&raw)
    }

    /// Structure length and (bending) thickness.
    pub fn plate_dims(&self) -> (f64, f64) {
        match &self.structure {
            Structure::Beam { h, length, .. } | Structure::Solid { h, length, .. } => (*length, *h),
        }
    }

    /// In-vacuo linear frequency of cantilever mode n in FSI units (U/H):
    /// omega_n = b_n^2 h/(l^2 sqrt(12 Lambda^2 f)), f = 1 (beam), 1 - nu^2 (solid).
    pub fn invacuo_omega(&self, n: usize) -> f64 {
        let (l, h) = self.plate_dims();
        let f = match self.structure {
            Structure::Beam { .. } => 1.0,
            Structure::Solid { .. } => 1.0 - self.params.poisson.powi(2),
        };
        let b = cantilever_root(n);
        b * b * h / (l * l * (12.0 * self.params.lambda_sq * f).sqrt())
    }

    /// Centreline tip position.
    pub fn tip(&self, q: &[f64]) -> [f64; 2] {
        let raw = self.raw(0.0, q);
        match &self.structure {
            Structure::Beam { xi, .. } => {
                let b = self.base + BEAM_DOFS * (xi.len() - 1);
                [raw[b], raw[b + 2]]
            }
            Structure::Solid { mesh, .. } => {
                let tf = mesh.tip_face();
                let n = tf[tf.len() / 2];
                [raw[PlateMesh::raw_dof(self.base, n, 0)], raw[PlateMesh::raw_dof(self.base, n, 1)]]
            }
        }
    }

    /// Deformed centreline samples (xi, x, y).
    pub fn centreline(&self, q: &[f64]) -> Vec<[f64; 3]> {
        let raw = self.raw(0.0, q);
        match &self.structure {
            Structure::Beam { xi, .. } => {
                let mut out = Vec::new();
                for e in 0..xi.len() - 1 {
                    for j in 0..4 {
                        if j == 0 && e > 0 {
                            continue;
                        }
                        let le = xi[e + 1] - xi[e];
                        let s = j as f64 / 3.0;
                        let hm = hermite(s, le);
                        let mut r = [0.0; 2];
                        for k in 0..2 {
                            for m in 0..4 {
                                r[k] += hm.psi[m] * raw[self.base + BEAM_DOFS * (e + m / 2) + 2 * k + (m % 2)];
                            }
                        }
                        out.push([xi[e] + s * le, r[0], r[1]]);
                    }
                }
                out
            }
            Structure::Solid { mesh, .. } => {
                let (nc, nr) = mesh.grid();
                let r = nr / 2;
                let x_c = self.mesh.geom.x_clamp;
                (0..nc)
                    .map(|c| {
                        let n = mesh.node(c, r);
                        [mesh.coords(n)[0] - x_c, raw[PlateMesh::raw_dof(self.base, n, 0)], raw[PlateMesh::raw_dof(self.base, n, 1)]]
                    })
                    .collect()
            }
        }
    }

    /// (kinetic, strain) energy of the structure, in structural units.
    pub(crate) fn structure_energy(&self, q: &[f64]) -> (f64, f64) {
        let raw = self.raw(0.0, q);
        self.structure_energy_raw(&raw)
    }

    fn structure_energy_raw(&self, raw: &[f64]) -> (f64, f64) {
        let (mut k, mut s) = (0.0, 0.0);
        match &self.structure {
            Structure::Beam { kernel, .. } => {
                for e in 0..kernel.elems.len() {
                    let loc = &raw[self.base + BEAM_DOFS * e..self.base + BEAM_DOFS * (e + 2)];
                    let (a, b) = kernel.energy(e, loc);
                    k += a;
                    s += b;
                }
            }
            Structure::Solid { kernel, mesh, .. } => {
                let conn = plate_block(mesh, self.base);
                for e in 0..conn.n_elem() {
                    let loc: Vec<f64> = conn.raw[36 * e..36 * (e + 1)].iter().map(|&a| raw[a]).collect();
                    let (a, b) = kernel.energy(e, &loc);
                    k += a;
                    s += b;
                }
            }
        }
        (k, s)
    }

    /// Fluid kinetic energy (Re St/2) int |u|^2 dA, in fluid units, at raw state `raw`.
    pub(crate) fn fluid_kinetic_raw(&self, raw: &[f64], vel: &dyn Fn(usize, usize) -> f64) -> f64 {
        let (gx, gw) = gauss_legendre(3);
        let mut e2 = 0.0;
        for el in &self.mesh.fluid.elems {
            let mut x = [[0.0; 2]; 9];
            for a in 0..9 {
                x[a] = [raw[self.lay.pos(el[a], 0)], raw[self.lay.pos(el[a], 1)]];
            }
            for (j, &t) in gx.iter().enumerate() {
                for (i, &s) in gx.iter().enumerate() {
                    let (n, dn) = q9_shape(s, t);
                    let Some((_, det)) = geometry(&x, &dn) else { continue };
                    let mut u = [0.0; 2];
                    for a in 0..9 {
                        for k in 0..2 {
                            u[k] += n[a] * vel(el[a], k);
                        }
                    }
                    e2 += gw[i] * gw[j] * det * (u[0] * u[0] + u[1] * u[1]);
                }
            }
        }
        0.5 * self.params.re * self.params.st * e2
    }

    /// Power of the fluid on the structure (structural units): -sum_j F_j V_j over
    /// the structural momentum rows, F the fluid block's (Q-scaled) contribution.
    pub fn fluid_power(&self, t: f64, q: &[f64], qdot: &[f64]) -> Result<f64> {
        let off = self.offsets_at(t);
        let z1 = Zero(16);
        let z2 = Zero(36);
        let z3 = Zero(12);
        let ks: Vec<&dyn Kernel> = match &self.structure {
            Structure::Beam { .. } => vec![&self.fluid, &z1],
            Structure::Solid { .. } => vec![&self.fluid, &z2, &z3],
        };
        let mut a = Assembled::default();
        self.asm.assemble(&ks, &off, q, qdot, Want::RESIDUAL, &mut a)?;
        let raw = self.asm.map.expand(q, Some(&off.value));
        let mut p = 0.0;
        for &j in &self.struct_vel_free {
            p -= a.r[j] * raw[self.asm.map.raw_index(j)];
        }
        Ok(p)
    }

    /// Share of the kinetic energy of an eigenvector x (about the base state q)
    /// in the structure: E_s = Lambda^2/2 int |V|^2 over the structure,
    /// E_f = (Re St/2) int |u|^2 dA on the base-state mesh, brought to structural
    /// units by the coupling scale (Q_1d/h or Q); share = E_s/(E_s + E_f).
    pub fn structure_share(&self, q: &[f64], x: &[c64]) -> f64 {
        let n = x.len();
        let base = self.raw(0.0, q);
        let (_, h) = self.plate_dims();
        let scale = match self.structure {
            Structure::Beam { .. } => self.params.q_structure / h,
            Structure::Solid { .. } => self.params.q_structure,
        };
        let mut es = 0.0;
        let mut ef = 0.0;
        for part in 0..2 {
            let v: Vec<f64> = (0..n).map(|i| if part == 0 { x[i].re } else { x[i].im }).collect();
            let raw = self.asm.map.expand(&v, Some(&vec![0.0; self.asm.map.n_raw]));
            // structure: kinetic energy of the perturbation velocities only
            let mut sr = base.clone();
            let b = self.base;
            sr[b..].copy_from_slice(&raw[b..]);
            let (k, _) = self.structure_energy_raw(&sr);
            es += k;
            ef += scale * self.fluid_kinetic_raw(&base, &|node, k| raw[self.lay.vel(node, k)]);
        }
        es / (es + ef).max(1e-300)
    }

    /// Which in-vacuo cantilever mode the structural part of the eigenvector
    /// x looks like: the transverse centreline perturbation w(xi) (complex,
    /// w = y(q + Re x) - y(q) + i (y(q + Im x) - y(q))) projected on the
    /// Euler-Bernoulli shapes phi_k (k = 1..6, orthogonal in L2(0, l)):
    /// overlap_k = |<w, phi_k>|^2 / (||w||^2 ||phi_k||^2) (trapezoidal rule on
    /// the centreline samples). Returns the k of largest overlap and that
    /// overlap (1 = exactly that shape); None for a structure at rest.
    pub fn shape_mode(&self, q: &[f64], x: &[c64]) -> Option<(usize, f64)> {
        let (l, _) = self.plate_dims();
        let c0 = self.centreline(q);
        let part = |im: bool| {
            let qp: Vec<f64> = q.iter().zip(x).map(|(a, z)| a + if im { z.im } else { z.re }).collect();
            self.centreline(&qp).iter().zip(&c0).map(|(a, b)| a[2] - b[2]).collect::<Vec<f64>>()
        };
        let (wr, wi) = (part(false), part(true));
        let xs: Vec<f64> = c0.iter().map(|c| c[0]).collect();
        let w: Vec<c64> = wr.iter().zip(&wi).map(|(a, b)| c64::new(*a, *b)).collect();
        crate::analysis::shapes::nearest_cantilever_mode(&xs, l, &w)
    }
    /// The smallest element edge of the structure mesh (beam: element length;
    /// solid: smallest station spacing along or across the plate), in H.
    pub(crate) fn structure_min_spacing(&self) -> f64 {
        let min_gap = |s: &[f64]| s.windows(2).map(|w| (w[1] - w[0]).abs()).fold(f64::INFINITY, f64::min);
        match &self.structure {
            Structure::Beam { xi, .. } => min_gap(xi),
            Structure::Solid { mesh, .. } => min_gap(&mesh.x_stations).min(min_gap(&mesh.y_stations)),
        }
    }

    /// Free-vector weights selecting the structure's unknowns (eigenvector overlap).
    pub fn structure_weights(&self) -> Vec<f64> {
        (0..self.asm.n()).map(|j| if self.asm.map.raw_index(j) >= self.base { 1.0 } else { 0.0 }).collect()
    }

    /// A free vector with the structure displaced by `dy(xi)` transversally
    /// (mode shape perturbation), fluid unknowns zero.
    pub fn structure_displacement(&self, dy: impl Fn(f64) -> (f64, f64)) -> Vec<f64> {
        let mut raw = vec![0.0; self.asm.map.n_raw];
        let x_c = self.mesh.geom.x_clamp;
        match &self.structure {
            Structure::Beam { xi, .. } => {
                for (i, &x) in xi.iter().enumerate() {
                    let (w, dw) = dy(x);
                    raw[self.base + BEAM_DOFS * i + 2] = w;
                    raw[self.base + BEAM_DOFS * i + 3] = dw;
                }
            }
            Structure::Solid { mesh, .. } => {
                for i in 0..mesh.n_nodes() {
                    let x = mesh.coords(i);
                    let (w, dw) = dy(x[0] - x_c);
                    // Kirchhoff kinematics: sections rotate with the slope
                    let eta = x[1] - mesh.centre_y();
                    raw[PlateMesh::raw_dof(self.base, i, 0)] = -eta * dw;
                    raw[PlateMesh::raw_dof(self.base, i, 1)] = w;
                }
            }
        }
        self.asm.map.restrict(&raw)
    }

    pub(crate) fn info(&self) -> ModelInfo {
        let (nse, snodes) = match &self.structure {
            Structure::Beam { kernel, xi, .. } => (kernel.elems.len(), xi.len()),
            Structure::Solid { mesh, .. } => (mesh.n_elements(), mesh.n_nodes()),
        };
        ModelInfo {
            model: match self.structure {
                Structure::Beam { .. } => "fsi: Taylor-Hood ALE Navier-Stokes + Kirchhoff-Love Hermite beam, monolithic".into(),
                Structure::Solid { .. } => {
                    "fsi: Taylor-Hood ALE Navier-Stokes + Q9 plane-strain large-displacement solid, monolithic".into()
                }
            },
            mesh: format!(
                "{:?} channel mesh level {}: {} fluid elements, {} fluid nodes, {} control points; structure {} elements, {} nodes",
                self.mesh.variant,
                self.mesh.level,
                self.mesh.fluid.n_elems(),
                self.mesh.fluid.n_nodes(),
                self.mesh.control_points().len(),
                nse,
                snodes
            ),
            elements: self.mesh.fluid.n_elems() + nse,
            nodes: self.mesh.fluid.n_nodes() + snodes,
            unknowns: self.asm.n(),
            nonzeros: self.asm.nnz(),
            parameters: ModelParameters::Fsi {
                params: self.params,
                geometry: self.mesh.geom,
                level: self.mesh.level,
                invacuo_omega: [self.invacuo_omega(1), self.invacuo_omega(2), self.invacuo_omega(3)],
            },
        }
    }

    /// Field of a raw dof for diagnostics.
    fn raw_field(&self, a: usize) -> usize {
        if a >= self.base {
            let r = a - self.base;
            let vel = match self.structure {
                Structure::Beam { .. } => r % BEAM_DOFS >= 4,
                Structure::Solid { .. } => r % 4 >= 2,
            };
            if vel {
                4
            } else {
                3
            }
        } else {
            self.lay.fsi_field(a)
        }
    }
}

fn element_of(xi: &[f64], x: f64) -> usize {
    let n = xi.len() - 1;
    for e in 0..n {
        if x <= xi[e + 1] + 1e-12 {
            return e;
        }
    }
    n - 1
}

crate::system::system_on_assembler!(Fsi, |m, t| { asm: m.asm, kernels: m.kernels_owned(), offsets: m.offsets_at(t) }, {
    super::fsi_field_methods!();
    fn inadmissible(&self, q: &[f64]) -> Option<String> {
        super::inverted_element(&self.mesh.fluid, &self.sample_fields(0.0, q).pos)
    }
    fn diagnose(&self, q: &[f64]) -> Option<String> {
        let quality = super::mesh_quality(&self.mesh.fluid, &self.sample_fields(0.0, q).pos);
        // how near the plate's centreline comes to the walls y = 0, y = height
        let h = self.mesh.geom.height;
        let gap = self.centreline(q).iter().map(|p| p[2].min(h - p[2])).fold(f64::INFINITY, f64::min);
        let tip = self.tip(q);
        Some(format!("{quality}; plate centreline {gap:.3} H from the nearest wall at its closest (tip at y = {:.3} H)", tip[1]))
    }
});

impl Parametric for Fsi {
    fn parameter(&self) -> f64 {
        self.params.re
    }
    fn set_parameter(&mut self, p: f64) {
        self.set_re(p)
    }
    fn parameter_name(&self) -> &'static str {
        "Re"
    }
}

pub use super::fields::FieldSample;

impl Fsi {
    /// Fields of state q at time t (the inflow offsets of time t, so a ramped
    /// paper-start run shows its inflow at that time).
    pub fn sample_fields(&self, t: f64, q: &[f64]) -> FieldSample {
        self.sample_raw(&self.raw(t, q))
    }

    /// Fields of a perturbation v (a real or imaginary eigenvector part): the
    /// raw vector expanded with zero offsets, so positions are displacement
    /// perturbations and every field is linear in v.
    pub fn sample_perturbation(&self, v: &[f64]) -> FieldSample {
        self.sample_raw(&self.asm.map.expand(v, Some(&vec![0.0; self.asm.map.n_raw])))
    }

    fn sample_raw(&self, raw: &[f64]) -> FieldSample {
        let f = FieldSample::default().fluid(&self.mesh.fluid, &self.lay, raw);
        match &self.structure {
            Structure::Beam { xi, .. } => {
                let g = self.mesh.geom;
                let b = |i: usize| self.base + BEAM_DOFS * i;
                FieldSample {
                    structure_ref: xi.iter().map(|&x| [g.x_clamp + x, g.y0]).collect(),
                    structure_pos: (0..xi.len()).map(|i| [raw[b(i)], raw[b(i) + 2]]).collect(),
                    structure_vel: (0..xi.len()).map(|i| [raw[b(i) + 4], raw[b(i) + 6]]).collect(),
                    ..f
                }
            }
            Structure::Solid { mesh, .. } => f.solid(mesh, self.base, raw),
        }
    }
}

impl Fsi {
    /// VTK grid of the fluid mesh (deformed, the inflow of time t) with
    /// velocity and pressure; with an eigenvector v, its real and imaginary
    /// parts of velocity, pressure and mesh displacement
    /// (eigen_{velocity,pressure,displacement}_{re,im}).
    pub fn fluid_grid(&self, t: f64, q: &[f64], eig: Option<&[c64]>) -> Result<UnstructuredGrid> {
        let mode = fields::mode_samples(eig, |v| self.sample_perturbation(v));
        fields::fluid_grid(&self.mesh.fluid.elems, self.sample_fields(t, q), mode)
    }

    /// VTK grid of the structure's own mesh on its deformed configuration: the
    /// 2-d solid's Q9 elements, or the beam's nodes joined by lines; point data
    /// displacement R - r and velocity V.
    /// With an eigenvector v, also the structure's mode on its own mesh:
    /// mode_displacement_{re,im} (perturbation of R) and mode_velocity_{re,im}.
    pub fn structure_grid(&self, t: f64, q: &[f64], eig: Option<&[c64]>) -> Result<UnstructuredGrid> {
        let mode = fields::mode_samples(eig, |v| self.sample_perturbation(v));
        fields::structure_grid(self.sample_fields(t, q), mode)
    }
}

impl Fsi {
    /// The field, node and component of each unknown (free dof) in order:
    /// fluid velocity u (node, x|y), mesh position x (node, x|y) where not
    /// slaved to the node update, pressure p (pressure node), control-point
    /// position and velocity of the node update, and the structure: beam
    /// [X, X', Y, Y', VX, VX', VY, VY'] per station (component 0..7) or solid
    /// [X, Y, VX, VY] per node.
    pub fn dof_labels(&self) -> Vec<super::DofLabel> {
        fields::fsi_dof_labels(&self.asm.map, &self.lay, |a| {
            let s = a - self.base;
            let (field, node, component) = match &self.structure {
                Structure::Beam { .. } => ("beam", s / BEAM_DOFS, s % BEAM_DOFS),
                Structure::Solid { .. } => ("solid", s / 4, s % 4),
            };
            super::DofLabel { field, node, component }
        })
    }
    /// Reference position (x, y in H) of the node of each unknown (the order
    /// of [`Self::dof_labels`]): fluid, pressure and control nodes, the beam's
    /// stations on the clamp line, the solid's nodes.
    pub fn dof_positions(&self) -> Vec<[f64; 2]> {
        let controls: Vec<[f64; 2]> = self.mesh.control_points().iter().map(|c| c.reference).collect();
        fields::fsi_dof_positions(&self.asm.map, &self.lay, &self.mesh.fluid, &controls, |a| {
            let s = a - self.base;
            match &self.structure {
                Structure::Beam { xi, .. } => [self.mesh.geom.x_clamp + xi[s / BEAM_DOFS], self.mesh.geom.y0],
                Structure::Solid { mesh, .. } => mesh.coords(s / 4),
            }
        })
    }
}
