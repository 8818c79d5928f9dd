//! The 2-d plate in vacuo (paper eqs 6-7, Fig 5): nine-node plane-strain
//! large-displacement solid, clamped on its upstream face, free elsewhere.
//!
//! Units: length l_flexible, stresses on E, time l sqrt(rho_s/E), so Lambda^2 = 1.
//! Plate [0, l] x [-h/2, h/2] (centreline y = 0). Raw dofs: node i of the
//! [`PlateMesh`] owns base + 4 i + [X, Y, VX, VY] (base = 0 here); every node of
//! the clamped face x = 0 has X, Y fixed at its reference position and VX = VY = 0.
//! Blocks: 0 = Q9 solid kernel ([`SolidKernel`]), 1 = edge tractions
//! ([`EdgeTractionKernel`]) on the top face (fixed direction per deformed length)
//! followed by the tip face (per undeformed length).
//!
//! Loads, with B = h^3/(12 (1 - nu^2)) the plane-strain flexural rigidity on E:
//! * `mode`:    top-face transverse traction B (b_n/l)^4 eta0 phi_n(x) (paper eq. 16,
//!              phi_n with tip value 1), so linear theory gives a centreline tip
//!              deflection eta0;
//! * `uniform`: top-face traction q = value B / l^3 in `load.direction`;
//! * `tip`:     total tip force P = value B / l^2 in `load.direction`, distributed
//!              parabolically over the tip face, t = (3 P/(2 h)) (1 - 4 y^2/h^2)
//!              (the traction of the St Venant / Timoshenko-Goodier end-shear solution).
//!
//! Observables: tip() = deformed position of the tip-face midpoint (x = l, y = 0),
//! centreline() = (x0, x, y) of the deformed mid-thickness line at every node
//! column, classify() = share of |x|^2 in the Y positions, beam_theory() =
//! (l, h, Lambda^2, 1 - nu^2) so omega_n = b_n^2 h/(l^2 sqrt(12 Lambda^2 (1 - nu^2))).
//!
//! Mesh choice (graded structured mesh instead of the paper's quad-tree
//! adaptivity, Fig 5b): the stress concentration sits at a fixed place (the
//! clamped corners) and the rest of the plate carries smooth bending stresses,
//! so a geometric grading of the element lengths towards the clamp resolves it
//! at no cost in generality; a fixed structured mesh keeps one sparsity
//! pattern for all Newton steps, time steps and eigen shifts (one symbolic LU),
//! needs no projection between meshes in transients, and gives the node-by-node
//! face lists the conforming FSI mesh is built on. The clamped corners carry a
//! weak stress singularity, so the mesh is also graded across the thickness
//! towards both faces (`mesh.grading_y`). The shipped mesh
//! (cases/invacuo_solid2d.toml: 48 x 4 elements, grading 8 along x, 4 across;
//! 3456 unknowns) gives omega_n/omega_EB = 1.000165, 0.995220, 0.987498, 0.976645
//! for modes 1-4 against 1.000037, 0.995044, 0.987209, 0.976163 on 640 x 8
//! (errors 1.3e-4, 1.8e-4, 2.9e-4, 4.8e-4; tests/solid2d.rs, study_mesh_convergence
//! and study_thickness_gap), at 22 ms per Newton step and 0.1 s per eigen solve.
//!
//! Also here: [`timoshenko_cantilever_omega`], the Timoshenko-beam frequency of a
//! plane-strain clamped-free strip (shear coefficient kappa, rotary inertia):
//! with moment M = E'I psi' and shear force Q = kappa G A (w' - psi),
//!   w' = psi + Q/(kappa G A), psi' = M/(E'I), M' = -Q - rho I w^2 psi, Q' = -rho A w^2 w,
//! w = psi = 0 at x = 0, M = Q = 0 at x = l, E' = 1/(1 - nu^2), G = 1/(2 (1 + nu)),
//! solved by shooting (RK4) and bisection on the frequency determinant.

use super::{InVacuoModel, ModeKind, ModeLabel, ModelInfo, ModelParameters};
use crate::assembly::{Assembler, BlockConn, DofMapBuilder, Offsets};
use crate::case::{Case, Constitutive, LoadKind, LoadSection};
use crate::elements::kernel::Kernel;
use crate::elements::shape::{q9_node_param, q9_shape};
use crate::error::{Result, VelumError};
use crate::io::vtk::{UnstructuredGrid, Q9_TO_VTK, VTK_BIQUADRATIC_QUAD};
use crate::mesh::plate::{Face, PlateMesh};
use crate::physics::loads::{cantilever_mode, cantilever_root};
use crate::physics::solid2d::{EdgeLoadKind, EdgeSpec, EdgeTractionKernel, Material, SolidKernel, StressSample, DOFS_PER_NODE};
use faer::c64;

/// Physical parameters of the plate.
#[derive(Debug, Clone, Copy)]
pub struct Solid2dParams {
    pub length: f64,
    pub thickness: f64,
    pub poisson: f64,
    pub lambda_sq: f64,
    pub law: Constitutive,
    /// Gauss points per direction of the Q9 kernel (3 = full integration).
    pub n_gauss: usize,
}

impl Solid2dParams {
    /// Plane-strain flexural rigidity B = h^3/(12 (1 - nu^2)) (on E, per unit depth).
    pub fn rigidity(&self) -> f64 {
        self.thickness.powi(3) / (12.0 * (1.0 - self.poisson * self.poisson))
    }
}

/// Block of Q9 elements of a plate embedded at raw-dof `base` (36 dofs per element).
pub fn plate_block(mesh: &PlateMesh, base: usize) -> BlockConn {
    BlockConn { n_local: 36, raw: mesh.element_raw_dofs(base) }
}

/// Block of three-node edges embedded at raw-dof `base` (12 dofs per edge).
pub fn edge_block(edges: &[[usize; 3]], base: usize) -> BlockConn {
    BlockConn { n_local: 12, raw: PlateMesh::edge_raw_dofs(edges, base) }
}

/// Clamp the face x = x_0 of a plate at raw-dof `base`: X, Y at the reference position, V = 0.
pub fn clamp_upstream_face(db: &mut DofMapBuilder, mesh: &PlateMesh, base: usize) {
    for n in mesh.clamped_face() {
        let x0 = mesh.coords(n);
        db.fix(PlateMesh::raw_dof(base, n, 0), x0[0]);
        db.fix(PlateMesh::raw_dof(base, n, 1), x0[1]);
        db.fix(PlateMesh::raw_dof(base, n, 2), 0.0);
        db.fix(PlateMesh::raw_dof(base, n, 3), 0.0);
    }
}

/// Q9 kernel for a plate mesh.
pub(crate) fn plate_kernel(mesh: &PlateMesh, p: &Solid2dParams) -> Result<SolidKernel> {
    let mat = Material::new(p.law, p.poisson)?;
    SolidKernel::new(mat, p.lambda_sq, (0..mesh.n_elements()).map(|e| mesh.element_coords(e)).collect(), p.n_gauss)
}

/// Edge specs of a face (reference coordinates from the mesh).
pub(crate) fn face_edge_specs(mesh: &PlateMesh, face: Face, kind: EdgeLoadKind) -> Vec<EdgeSpec> {
    // outward normal to the right of the node order: bottom (+x order) and
    // tip (+y order) have it to the right, top and clamped face to the left.
    let sign = match face {
        Face::Bottom | Face::Tip => 1.0,
        Face::Top | Face::Clamped => -1.0,
    };
    mesh.face_edges(face)
        .into_iter()
        .map(|ed| EdgeSpec { x0: [mesh.coords(ed[0]), mesh.coords(ed[1]), mesh.coords(ed[2])], kind, normal_sign: sign })
        .collect()
}

/// The in-vacuo plate model.
pub struct Solid2d {
    pub params: Solid2dParams,
    pub mesh: PlateMesh,
    pub solid: SolidKernel,
    /// Top-face edges (0 .. n_top) then tip-face edges.
    pub traction: EdgeTractionKernel,
    pub n_top_edges: usize,
    pub asm: Assembler,
    pub offsets: Offsets,
    pub grading: [f64; 2],
}

impl Solid2d {
    /// Build from a case of kind `invacuo_solid2d`.
    pub fn from_case(case: &Case) -> Result<Self> {
        let s = case.solid.as_ref().ok_or_else(|| VelumError::case("solid", "missing [solid] section"))?;
        let nx = case.mesh.nx.ok_or_else(|| VelumError::case("mesh.nx", "is required"))?;
        let ny = case.mesh.ny.ok_or_else(|| VelumError::case("mesh.ny", "is required"))?;
        let g = case.mesh.grading.unwrap_or(1.0);
        let gy = case.mesh.grading_y.unwrap_or(1.0);
        let p = Solid2dParams {
            length: s.length,
            thickness: s.thickness,
            poisson: s.poisson,
            lambda_sq: s.lambda_sq(),
            law: s.constitutive,
            n_gauss: 3,
        };
        let mesh = PlateMesh::graded_xy(s.length, s.thickness, nx, ny, g, gy)?;
        let mut m = Self::new(p, mesh)?;
        m.grading = [g, gy];
        m.set_load(&case.load)?;
        Ok(m)
    }

    /// Model on a given mesh (clamped at its face x = x_0).
    pub fn new(params: Solid2dParams, mesh: PlateMesh) -> Result<Self> {
        let solid = plate_kernel(&mesh, &params)?;
        let mut edges = face_edge_specs(&mesh, Face::Top, EdgeLoadKind::PerDeformedLength);
        let n_top_edges = edges.len();
        edges.extend(face_edge_specs(&mesh, Face::Tip, EdgeLoadKind::PerUndeformedLength));
        let traction = EdgeTractionKernel::new(edges, 4)?;
        let mut db = DofMapBuilder::new(mesh.n_raw());
        clamp_upstream_face(&mut db, &mesh, 0);
        let map = db.build()?;
        let mut face_edges = mesh.face_edges(Face::Top);
        face_edges.extend(mesh.face_edges(Face::Tip));
        let blocks = vec![plate_block(&mesh, 0), edge_block(&face_edges, 0)];
        let asm = Assembler::new(map, blocks)?;
        let offsets = Offsets::from_map(&asm.map);
        Ok(Solid2d { params, mesh, solid, traction, n_top_edges, asm, offsets, grading: [f64::NAN; 2] })
    }

    /// Set the load distribution of a `[load]` section (at factor 1).
    pub(crate) fn set_load(&mut self, ld: &LoadSection) -> Result<()> {
        let (l, h) = (self.params.length, self.params.thickness);
        let bend = self.params.rigidity();
        let x_c = self.mesh.x_stations[0];
        let yc = self.mesh.centre_y();
        let dn = (ld.direction[0].powi(2) + ld.direction[1].powi(2)).sqrt();
        if !(dn.is_finite() && dn > 0.0) {
            return Err(VelumError::case("load.direction", "must be a non-zero finite 2-vector"));
        }
        let dir = [ld.direction[0] / dn, ld.direction[1] / dn];
        self.traction.clear();
        let nt = self.n_top_edges;
        let ne = self.traction.edges.len();
        match ld.kind {
            LoadKind::None => {}
            LoadKind::Mode => {
                let (n, amp) = (ld.mode, ld.amplitude);
                let b = cantilever_root(n);
                let c = bend * (b / l).powi(4) * amp;
                for e in 0..nt {
                    self.traction.set_edge_load(e, |x| [0.0, c * cantilever_mode(n, x[0] - x_c, l)]);
                }
            }
            LoadKind::Uniform => {
                let q = ld.value * bend / l.powi(3);
                for e in 0..nt {
                    self.traction.set_edge_load(e, |_| [q * dir[0], q * dir[1]]);
                }
            }
            LoadKind::Tip => {
                let p = ld.value * bend / (l * l);
                for e in nt..ne {
                    self.traction.set_edge_load(e, |x| {
                        let s = 1.5 * p / h * (1.0 - 4.0 * (x[1] - yc).powi(2) / (h * h));
                        [s * dir[0], s * dir[1]]
                    });
                }
            }
        }
        Ok(())
    }

    fn kernels(&self) -> [&dyn Kernel; 2] {
        [&self.solid, &self.traction]
    }

    /// Raw state (all nodes) from free unknowns.
    pub fn raw(&self, q: &[f64]) -> Vec<f64> {
        self.asm.map.expand(q, Some(&self.offsets.value))
    }

    /// Local 36-vector of element e from a raw state.
    pub fn local(&self, raw: &[f64], e: usize) -> [f64; 36] {
        let mut l = [0.0; 36];
        for (a, &n) in self.mesh.elements[e].iter().enumerate() {
            for k in 0..DOFS_PER_NODE {
                l[DOFS_PER_NODE * a + k] = raw[DOFS_PER_NODE * n + k];
            }
        }
        l
    }

    /// Free state at rest from a displacement field u(X0) (clamped nodes keep u = 0).
    pub(crate) fn state_from_displacement(&self, u: impl Fn([f64; 2]) -> [f64; 2]) -> Vec<f64> {
        let mut raw = vec![0.0; self.asm.map.n_raw];
        for (i, x0) in self.mesh.nodes.iter().enumerate() {
            let d = u(*x0);
            raw[DOFS_PER_NODE * i] = x0[0] + d[0];
            raw[DOFS_PER_NODE * i + 1] = x0[1] + d[1];
        }
        self.asm.map.restrict(&raw)
    }

    /// Deformed position (and velocity) at reference point (x0, y0), interpolated.
    pub(crate) fn eval_at(&self, raw: &[f64], x0: f64, y0: f64) -> ([f64; 2], [f64; 2]) {
        let (e, xi, eta) = self.mesh.locate(x0, y0);
        let (n, _) = q9_shape(xi, eta);
        let mut x = [0.0; 2];
        let mut v = [0.0; 2];
        for (a, &nd) in self.mesh.elements[e].iter().enumerate() {
            for k in 0..2 {
                x[k] += n[a] * raw[DOFS_PER_NODE * nd + k];
                v[k] += n[a] * raw[DOFS_PER_NODE * nd + 2 + k];
            }
        }
        (x, v)
    }

    /// Stress sample at reference point (x0, y0).
    pub fn stress_at(&self, raw: &[f64], x0: f64, y0: f64) -> StressSample {
        let (e, xi, eta) = self.mesh.locate(x0, y0);
        self.solid.sample(e, &self.local(raw, e), xi, eta)
    }

    /// Stress samples at every node, averaged over the elements sharing it.
    pub(crate) fn nodal_stress(&self, raw: &[f64]) -> Vec<StressSample> {
        let nn = self.mesh.n_nodes();
        let mut acc: Vec<Option<StressSample>> = vec![None; nn];
        let mut cnt = vec![0usize; nn];
        for e in 0..self.mesh.n_elements() {
            let loc = self.local(raw, e);
            for (a, &nd) in self.mesh.elements[e].iter().enumerate() {
                let p = q9_node_param(a);
                let s = self.solid.sample(e, &loc, p[0], p[1]);
                cnt[nd] += 1;
                acc[nd] = Some(match acc[nd] {
                    None => s,
                    Some(mut t) => {
                        for k in 0..3 {
                            t.s[k] += s.s[k];
                            t.sigma[k] += s.sigma[k];
                        }
                        for i in 0..2 {
                            for j in 0..2 {
                                t.f[i][j] += s.f[i][j];
                            }
                        }
                        t.sigma_zz += s.sigma_zz;
                        t.sigma_axial += s.sigma_axial;
                        t.jac += s.jac;
                        t
                    }
                });
            }
        }
        acc.into_iter()
            .zip(cnt)
            .map(|(s, c)| {
                let mut t = s.expect("every node belongs to an element");
                let w = 1.0 / c as f64;
                for k in 0..3 {
                    t.s[k] *= w;
                    t.sigma[k] *= w;
                }
                for i in 0..2 {
                    for j in 0..2 {
                        t.f[i][j] *= w;
                    }
                }
                t.sigma_zz *= w;
                t.sigma_axial *= w;
                t.jac *= w;
                t
            })
            .collect()
    }

    /// The VTK grid of a state (deformed points, Q9 cells, displacement, velocity, stresses).
    pub fn vtk_grid(&self, q: &[f64]) -> Result<UnstructuredGrid> {
        let raw = self.raw(q);
        let nn = self.mesh.n_nodes();
        let pts: Vec<[f64; 2]> = (0..nn).map(|i| [raw[4 * i], raw[4 * i + 1]]).collect();
        let mut g = UnstructuredGrid::from_2d(&pts);
        for el in &self.mesh.elements {
            let c: Vec<usize> = Q9_TO_VTK.iter().map(|&a| el[a]).collect();
            g.add_cell(VTK_BIQUADRATIC_QUAD, &c)?;
        }
        let u: Vec<[f64; 2]> = (0..nn).map(|i| [raw[4 * i] - self.mesh.nodes[i][0], raw[4 * i + 1] - self.mesh.nodes[i][1]]).collect();
        g.add_point_vector2("displacement", &u)?;
        g.add_point_vector2("velocity", &(0..nn).map(|i| [raw[4 * i + 2], raw[4 * i + 3]]).collect::<Vec<_>>())?;
        g.add_point_vector2("reference_position", &self.mesh.nodes)?;
        let st = self.nodal_stress(&raw);
        g.add_point_scalar("cauchy_xx", st.iter().map(|s| s.sigma[0]).collect())?;
        g.add_point_scalar("cauchy_yy", st.iter().map(|s| s.sigma[1]).collect())?;
        g.add_point_scalar("cauchy_xy", st.iter().map(|s| s.sigma[2]).collect())?;
        g.add_point_scalar("cauchy_zz", st.iter().map(|s| s.sigma_zz).collect())?;
        g.add_point_scalar("axial_stress", st.iter().map(|s| s.sigma_axial).collect())?;
        g.add_point_scalar("pk2_11", st.iter().map(|s| s.s[0]).collect())?;
        g.add_point_scalar("pk2_22", st.iter().map(|s| s.s[1]).collect())?;
        g.add_point_scalar("pk2_12", st.iter().map(|s| s.s[2]).collect())?;
        g.add_point_scalar(
            "von_mises",
            st.iter()
                .map(|s| {
                    let (a, b, c, d) = (s.sigma[0], s.sigma[1], s.sigma_zz, s.sigma[2]);
                    (0.5 * ((a - b).powi(2) + (b - c).powi(2) + (c - a).powi(2)) + 3.0 * d * d).sqrt()
                })
                .collect(),
        )?;
        g.add_point_scalar("det_F", st.iter().map(|s| s.jac).collect())?;
        Ok(g)
    }
}

crate::system::system_on_assembler!(Solid2d, |m, _t| { asm: m.asm, kernels: m.kernels(), offsets: m.offsets }, {
    fn field_names(&self) -> Vec<&'static str> {
        vec!["solid position", "solid velocity"]
    }
    fn dof_field(&self, j: usize) -> usize {
        if self.asm.map.raw_index(j) % DOFS_PER_NODE < 2 {
            0
        } else {
            1
        }
    }
});

impl InVacuoModel for Solid2d {
    fn info(&self) -> ModelInfo {
        let (dmin, dmax) = self.mesh.dx_range();
        let p = &self.params;
        ModelInfo {
            model: format!("solid2d (plane strain, total Lagrangian, Q9, {:?}, first-order form)", p.law).to_lowercase(),
            mesh: format!(
                "{} x {} Q9 elements on [{}, {}] x [{}, {}], dx {dmin:.4e} .. {dmax:.4e}, dy {:.4e} .. {:.4e}",
                self.mesh.nx,
                self.mesh.ny,
                self.mesh.x_stations[0],
                self.mesh.x_stations[self.mesh.nx],
                self.mesh.y_stations[0],
                self.mesh.y_stations[self.mesh.ny],
                self.mesh.y_stations.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min),
                self.mesh.y_stations.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
            ),
            elements: self.mesh.n_elements(),
            nodes: self.mesh.n_nodes(),
            unknowns: self.asm.n(),
            nonzeros: self.asm.nnz(),
            parameters: ModelParameters::Solid {
                length: p.length,
                thickness: p.thickness,
                poisson: p.poisson,
                lambda_sq: p.lambda_sq,
                constitutive: p.law,
                gauss_points: p.n_gauss * p.n_gauss,
                rigidity_b: p.rigidity(),
                nx: self.mesh.nx,
                ny: self.mesh.ny,
                grading: self.grading[0],
                grading_y: self.grading[1],
            },
        }
    }
    fn initial_state(&self) -> Vec<f64> {
        self.state_from_displacement(|_| [0.0, 0.0])
    }
    fn set_load_factor(&mut self, f: f64) {
        self.traction.load_factor = f;
    }
    fn tip(&self, q: &[f64]) -> [f64; 2] {
        let raw = self.raw(q);
        self.eval_at(&raw, self.mesh.x_stations[self.mesh.nx], self.mesh.centre_y()).0
    }
    fn energy(&self, q: &[f64]) -> (f64, f64) {
        let raw = self.raw(q);
        let mut k = 0.0;
        let mut s = 0.0;
        for e in 0..self.mesh.n_elements() {
            let (a, b) = self.solid.energy(e, &self.local(&raw, e));
            k += a;
            s += b;
        }
        (k, s)
    }
    fn centreline(&self, q: &[f64]) -> Vec<[f64; 3]> {
        let raw = self.raw(q);
        let yc = self.mesh.centre_y();
        let (nc, _) = self.mesh.grid();
        (0..nc)
            .map(|c| {
                let x0 = self.mesh.nodes[self.mesh.node(c, 0)][0];
                let (x, _) = self.eval_at(&raw, x0, yc);
                [x0, x[0], x[1]]
            })
            .collect()
    }
    fn classify(&self, x: &[c64]) -> ModeLabel {
        let mut ax = 0.0;
        let mut tr = 0.0;
        for i in 0..self.mesh.n_nodes() {
            if let Some(j) = self.asm.map.free_index(DOFS_PER_NODE * i) {
                ax += x[j].norm_sqr();
            }
            if let Some(j) = self.asm.map.free_index(DOFS_PER_NODE * i + 1) {
                tr += x[j].norm_sqr();
            }
        }
        let share = tr / (ax + tr).max(1e-300);
        ModeLabel { transverse_share: share, kind: ModeKind::from_share(share) }
    }
    fn beam_theory(&self) -> (f64, f64, f64, f64) {
        let p = &self.params;
        (p.length, p.thickness, p.lambda_sq, 1.0 - p.poisson * p.poisson)
    }
    fn dof_labels(&self) -> Vec<super::DofLabel> {
        (0..self.asm.map.n_free)
            .map(|j| {
                let a = self.asm.map.raw_index(j);
                super::DofLabel { field: "solid", node: a / DOFS_PER_NODE, component: a % DOFS_PER_NODE }
            })
            .collect()
    }
    fn vtk(&self, q: &[f64]) -> Result<Option<UnstructuredGrid>> {
        Ok(Some(self.vtk_grid(q)?))
    }
}

/// Build the in-vacuo 2-d plate model of a case.
pub fn build_solid2d_invacuo(case: &Case) -> Result<Box<dyn InVacuoModel>> {
    Ok(Box::new(Solid2d::from_case(case)?))
}

/// n-th bending frequency of a clamped-free Timoshenko beam with the
/// plane-strain strip's properties (per unit depth, stresses on E): E'I =
/// h^3/(12 (1 - nu^2)), kappa G A = kappa h/(2 (1 + nu)), rho A = Lambda^2 h,
/// rho I = Lambda^2 h^3/12. Found by shooting (RK4, 4000 steps) and bisection
/// on the frequency determinant, searched in [0.75, 1.01] x the Euler-Bernoulli
/// value (NaN if no root there).
pub fn timoshenko_cantilever_omega(n: usize, l: f64, h: f64, nu: f64, lambda_sq: f64, kappa: f64) -> f64 {
    let ei = h.powi(3) / (12.0 * (1.0 - nu * nu));
    let kga = kappa * h / (2.0 * (1.0 + nu));
    let ra = lambda_sq * h;
    let ri = lambda_sq * h.powi(3) / 12.0;
    // well-scaled first-order form: y = [w, psi, m = M/(E'I), s = Q/(E'I)],
    //   w' = psi + (E'I/kGA) s,  psi' = m,  m' = -s - (rho I w^2/E'I) psi,  s' = -(rho A w^2/E'I) w,
    // w = psi = 0 at 0; the determinant of (m, s)(l) over the two shots vanishes at a frequency.
    let det = |w: f64| -> f64 {
        let w2 = w * w;
        let (c1, c2, c3) = (ei / kga, ri * w2 / ei, ra * w2 / ei);
        let rhs = |y: [f64; 4]| -> [f64; 4] { [y[1] + c1 * y[3], y[2], -y[3] - c2 * y[1], -c3 * y[0]] };
        let shoot = |y0: [f64; 4]| -> [f64; 4] {
            let steps = 4000;
            let dx = l / steps as f64;
            let mut y = y0;
            for _ in 0..steps {
                let k1 = rhs(y);
                let k2 = rhs(std::array::from_fn(|i| y[i] + 0.5 * dx * k1[i]));
                let k3 = rhs(std::array::from_fn(|i| y[i] + 0.5 * dx * k2[i]));
                let k4 = rhs(std::array::from_fn(|i| y[i] + dx * k3[i]));
                for i in 0..4 {
                    y[i] += dx / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            y
        };
        let a = shoot([0.0, 0.0, 1.0, 0.0]);
        let b = shoot([0.0, 0.0, 0.0, 1.0]);
        a[2] * b[3] - a[3] * b[2]
    };
    // bracket around the Euler-Bernoulli value (Timoshenko lies below it)
    let b = cantilever_root(n);
    let web = b * b * (ei / (ra * l.powi(4))).sqrt();
    // (previous modes lie below 0.61 omega_n; the thickness drop is a few percent)
    let w0 = 0.75 * web;
    let mut lo = w0;
    let steps = 200;
    let mut dlo = det(lo);
    for k in 1..=steps {
        let hi = w0 + (1.01 * web - w0) * k as f64 / steps as f64;
        let dhi = det(hi);
        if dlo.signum() != dhi.signum() {
            let (mut a, mut c, mut fa) = (lo, hi, dlo);
            for _ in 0..100 {
                let m = 0.5 * (a + c);
                let fm = det(m);
                if fm.signum() == fa.signum() {
                    a = m;
                    fa = fm;
                } else {
                    c = m;
                }
                if (c - a) < 1e-15 * web {
                    break;
                }
            }
            return 0.5 * (a + c);
        }
        lo = hi;
        dlo = dhi;
    }
    f64::NAN
}
