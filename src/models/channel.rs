//! Fluid models: the Taylor-Hood ALE Navier-Stokes kernel on a nine-node mesh,
//! raw-dof layout, boundary conditions as affine constraints, and the channel
//! with the (rigid, prescribed-motion or free-control) plate.
//!
//! Raw dofs of a fluid mesh with N nodes, P pressure nodes and C control points,
//! starting at `base` inside a possibly larger raw vector ([`FluidLayout`]):
//!
//!   base + 4n + k          velocity u_k of node n       (k = 0, 1)
//!   base + 4n + 2 + k      position x_k of node n
//!   base + 4N + m          pressure of pressure node m (algebraic)
//!   base + 4N + P + 4c + k position P_k of control point c
//!   base + 4N + P + 4c+2+k velocity V_k of control point c
//!
//! Constraints (deal.II-style affine, see `crate::assembly`):
//! * node positions: x_n = c_n + sum_c w_nc P_c (the mesh's node update), a
//!   trial map onto the control-position raw dofs, no test rows;
//! * no slip on the plate: u_n = St V_c for the control point c under node n
//!   (trial), test map onto V_c (so that in an FSI the fluid momentum residual
//!   of the plate nodes, i.e. the consistent traction, lands on the structure);
//! * Poiseuille inflow, no slip on walls and splitter, v = 0 at the outlet
//!   (parallel traction-free outflow; the axial traction condition is natural);
//! * pressures algebraic; no pressure pin when there is an outflow.
//!
//! The control raw dofs are fixed (rigid plate), fixed with time-dependent
//! offsets (prescribed motion: offsets x_n(t) = c_n + sum w_nc P_c(t), rates
//! sum w_nc dP_c/dt, plate velocities St dP_c/dt), or free (check of the shape
//! derivatives; the FSI constrains them to structural dofs instead).
//!
//! Observables: the pressure drop dp = <p>_inlets - <p>_outlet (line averages
//! of the bilinear pressure over both inlets together and over the outlet),
//! and the force of the fluid on the plate from the consistent reaction
//! F = - sum_n g_n r_u(n), r_u the raw momentum residual of node n (which is
//! int (sigma n_fluid) phi_n ds at a converged state), g_n = 1 on the plate
//! faces and h_p/(h_s + h_p) on the clamp section, where the plate meets the
//! splitter (h_s, h_p the adjacent splitter and plate element lengths: the
//! weight function g_h then integrates exactly to the plate's share of the
//! two elements, so the splitter/plate split of the wall shear is O(h^2)).
//! Drag = F_x, lift = F_y.

use crate::assembly::{Assembler, BlockConn, DofMapBuilder, Offsets};
use crate::case::Case;
use crate::elements::hermite::gauss_legendre;
use crate::elements::kernel::{ElemOut, Kernel};
use crate::elements::shape::{q1_shape, q9_shape};
use crate::error::{Result, VelumError};
use crate::mesh::channel::ChannelMeshOpts;
use crate::mesh::channel::MeshSequence;
use crate::mesh::channel::{Boundary, ChannelMesh, FluidMesh};
use crate::mesh::node_update::MovingMesh;
use crate::mesh::rect::RectMesh;
use crate::models::{ModelInfo, ModelParameters};
use crate::physics::fluid::{lp, lu, lx, FluidKernel, CORNERS, N_LOCAL};
use crate::system::System;

/// Mesh options of a channel case: `mesh.sequence` (default "corner"; "uniform"
/// is the old geometric grading, and `mesh.grading` sets both of its ratios).
pub fn mesh_opts(case: &Case) -> ChannelMeshOpts {
    // explicit mesh.sequence, else `grading` implies the old geometric sequence
    let sequence = match case.mesh.sequence.as_deref().and_then(MeshSequence::parse) {
        Some(q) => q,
        None if case.mesh.grading.is_some() => MeshSequence::Uniform,
        None => MeshSequence::Corner,
    };
    let mut o = ChannelMeshOpts::for_sequence(sequence);
    if let Some(g) = case.mesh.grading {
        o.grading_x = g;
        o.grading_y = g;
    }
    o
}

/// Raw-dof layout of one fluid mesh (see the module doc).
#[derive(Debug, Clone, Copy)]
pub struct FluidLayout {
    pub base: usize,
    pub n_nodes: usize,
    pub n_pressure: usize,
    pub n_control: usize,
}

impl FluidLayout {
    pub fn new(base: usize, mesh: &FluidMesh, n_control: usize) -> Self {
        FluidLayout { base, n_nodes: mesh.n_nodes(), n_pressure: mesh.n_pressure, n_control }
    }
    #[inline]
    pub fn vel(&self, n: usize, k: usize) -> usize {
        self.base + 4 * n + k
    }
    #[inline]
    pub fn pos(&self, n: usize, k: usize) -> usize {
        self.base + 4 * n + 2 + k
    }
    #[inline]
    pub fn pres(&self, m: usize) -> usize {
        self.base + 4 * self.n_nodes + m
    }
    #[inline]
    pub fn ctrl_pos(&self, c: usize, k: usize) -> usize {
        self.base + 4 * self.n_nodes + self.n_pressure + 4 * c + k
    }
    #[inline]
    pub fn ctrl_vel(&self, c: usize, k: usize) -> usize {
        self.ctrl_pos(c, k) + 2
    }
    /// Number of raw dofs of the layout.
    pub fn n_raw(&self) -> usize {
        4 * self.n_nodes + self.n_pressure + 4 * self.n_control
    }
    /// One past the last raw dof.
    pub fn end(&self) -> usize {
        self.base + self.n_raw()
    }
    /// Field of a raw dof: 0 velocity, 1 pressure, 2 position, 3 control position, 4 control velocity (None outside).
    pub fn field(&self, a: usize) -> Option<usize> {
        if a < self.base || a >= self.end() {
            return None;
        }
        let r = a - self.base;
        if r < 4 * self.n_nodes {
            Some(if r % 4 < 2 { 0 } else { 2 })
        } else if r < 4 * self.n_nodes + self.n_pressure {
            Some(1)
        } else {
            let c = r - 4 * self.n_nodes - self.n_pressure;
            Some(if c % 4 < 2 { 3 } else { 4 })
        }
    }
    /// The FSI field index ([`crate::models::FSI_FIELDS`]) of fluid raw dof a:
    /// velocity 0, pressure 1, anything else (node positions) the mesh, 2.
    pub fn fsi_field(&self, a: usize) -> usize {
        match self.field(a) {
            Some(0) => 0,
            Some(1) => 1,
            _ => 2,
        }
    }
}

impl FluidLayout {
    /// Field, node and component of a raw dof of the layout (None outside):
    /// fluid_velocity / mesh_position (mesh node, x|y), pressure (pressure
    /// node), control_position / control_velocity (control point, x|y).
    pub fn label(&self, a: usize) -> Option<super::DofLabel> {
        let f = self.field(a)?;
        let r = a - self.base;
        let (node, component) = match f {
            0 | 2 => (r / 4, r % 2),
            1 => (r - 4 * self.n_nodes, 0),
            _ => ((r - 4 * self.n_nodes - self.n_pressure) / 4, (r - 4 * self.n_nodes - self.n_pressure) % 2),
        };
        let field = ["fluid_velocity", "pressure", "mesh_position", "control_position", "control_velocity"][f];
        Some(super::DofLabel { field, node, component })
    }
}

/// Field names matching [`FluidLayout::field`].
pub(crate) const FLUID_FIELDS: [&str; 5] = ["velocity", "pressure", "position", "control position", "control velocity"];

/// Element connectivity of the fluid kernel (local order of `physics::fluid`).
pub(crate) fn connectivity(mesh: &FluidMesh, lay: &FluidLayout) -> Result<BlockConn> {
    let mut raw = Vec::with_capacity(mesh.n_elems() * N_LOCAL);
    for (e, el) in mesh.elems.iter().enumerate() {
        let start = raw.len();
        raw.resize(start + N_LOCAL, 0);
        let loc = &mut raw[start..];
        for a in 0..9 {
            for k in 0..2 {
                loc[lu(a, k)] = lay.vel(el[a], k);
                loc[lx(a, k)] = lay.pos(el[a], k);
            }
        }
        for (c, &a) in CORNERS.iter().enumerate() {
            let m = mesh
                .pressure_index(el[a])
                .ok_or_else(|| VelumError::solver("fluid connectivity", format!("corner {a} of element {e} has no pressure")))?;
            loc[lp(c)] = lay.pres(m);
        }
    }
    Ok(BlockConn { n_local: N_LOCAL, raw })
}

/// Mean-velocity-`mean` Poiseuille profile on y in [a, b].
pub fn poiseuille(y: f64, a: f64, b: f64, mean: f64) -> f64 {
    let h = b - a;
    if h <= 0.0 {
        return 0.0;
    }
    6.0 * mean * (y - a) * (b - y) / (h * h)
}

/// Fix every node position at its reference coordinate.
pub fn fix_positions(db: &mut DofMapBuilder, mesh: &FluidMesh, lay: &FluidLayout) {
    for (n, x) in mesh.nodes.iter().enumerate() {
        db.fix(lay.pos(n, 0), x[0]);
        db.fix(lay.pos(n, 1), x[1]);
    }
}

/// Mark all pressure raw dofs algebraic.
pub fn set_pressure_algebraic(db: &mut DofMapBuilder, lay: &FluidLayout) {
    for m in 0..lay.n_pressure {
        db.set_algebraic(lay.pres(m), true);
    }
}

/// Node positions as the node update of the control points:
/// x_n,k = c_n,k + sum_c w_nc P_c,k (trial onto the control-position raw dofs).
pub fn constrain_positions_to_controls(db: &mut DofMapBuilder, mesh: &ChannelMesh, lay: &FluidLayout) {
    for n in 0..mesh.fluid.n_nodes() {
        let (w, c) = mesh.update_weights(n);
        for k in 0..2 {
            let trial: Vec<(usize, f64)> = w.iter().map(|&(cp, wk)| (lay.ctrl_pos(cp, k), wk)).collect();
            if trial.is_empty() {
                db.fix(lay.pos(n, k), c[k]);
            } else {
                db.constrain(lay.pos(n, k), trial, c[k], vec![]);
            }
        }
    }
}

/// No slip on the plate: u_n = St V_c for every plate node n on control point
/// c; the momentum rows go to V_c when `test_to_controls` (else they are dropped).
pub(crate) fn constrain_plate_velocity_to_controls(
    db: &mut DofMapBuilder,
    mesh: &ChannelMesh,
    lay: &FluidLayout,
    st: f64,
    test_to_controls: bool,
) {
    for n in 0..mesh.fluid.n_nodes() {
        if let Some(c) = mesh.node_control(n) {
            for k in 0..2 {
                let test = if test_to_controls { vec![(lay.ctrl_vel(c, k), 1.0)] } else { vec![] };
                db.constrain(lay.vel(n, k), vec![(lay.ctrl_vel(c, k), st)], 0.0, test);
            }
        }
    }
}

/// Channel boundary conditions except on the plate: parallel outflow (v = 0),
/// Poiseuille inflow of means `u_upper`, `u_lower` (v = 0), no slip on the walls
/// and the splitter faces. Returns the inflow raw dofs with their full values
/// (for ramping the inflow in time).
pub(crate) fn apply_channel_bcs(
    db: &mut DofMapBuilder,
    mesh: &ChannelMesh,
    lay: &FluidLayout,
    u_upper: f64,
    u_lower: f64,
) -> Vec<(usize, f64)> {
    let g = mesh.geom;
    for &n in mesh.boundary(Boundary::Outlet) {
        db.fix(lay.vel(n, 1), 0.0);
    }
    let mut noslip = vec![false; mesh.fluid.n_nodes()];
    for b in [Boundary::WallTop, Boundary::WallBottom, Boundary::SplitterUpper, Boundary::SplitterLower] {
        for &n in mesh.boundary(b) {
            noslip[n] = true;
        }
    }
    let inlets = [
        (mesh.boundary(Boundary::InletUpper), [g.y_top_face, g.height, u_upper]),
        (mesh.boundary(Boundary::InletLower), [0.0, g.y_bottom_face, u_lower]),
    ];
    fix_inflow_and_noslip(db, lay, &mesh.fluid.nodes, &inlets, &noslip)
}

/// The Poiseuille inflow u = poiseuille(y; lo, hi, mean), v = 0 on each inlet
/// `(nodes, [lo, hi, mean])` (its no-slip nodes left out), then u = v = 0 on
/// the nodes marked `noslip`. Returns the inflow raw dofs with their full
/// values (for ramping the inflow in time).
pub(crate) fn fix_inflow_and_noslip(
    db: &mut DofMapBuilder,
    lay: &FluidLayout,
    nodes: &[[f64; 2]],
    inlets: &[(&[usize], [f64; 3])],
    noslip: &[bool],
) -> Vec<(usize, f64)> {
    let mut inflow = Vec::new();
    for &(inlet, [lo, hi, mean]) in inlets {
        for &n in inlet {
            if noslip[n] {
                continue;
            }
            let v = poiseuille(nodes[n][1], lo, hi, mean);
            db.fix(lay.vel(n, 0), v);
            db.fix(lay.vel(n, 1), 0.0);
            inflow.push((lay.vel(n, 0), v));
        }
    }
    for (n, &ns) in noslip.iter().enumerate() {
        if ns {
            db.fix(lay.vel(n, 0), 0.0);
            db.fix(lay.vel(n, 1), 0.0);
        }
    }
    inflow
}

/// The fluid element residuals summed into the raw rows of `lay` (no
/// constraints): at a converged state the momentum entry of a Dirichlet node
/// is its consistent reaction int (sigma n_fluid) phi_n ds. `raw`, `rate` are
/// full raw vectors (values and rates); the result has length `raw.len()`.
pub(crate) fn fluid_residual_raw(kernel: &FluidKernel, mesh: &FluidMesh, lay: &FluidLayout, raw: &[f64], rate: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; raw.len()];
    let mut ql = [0.0; N_LOCAL];
    let mut vl = [0.0; N_LOCAL];
    let mut eo = ElemOut::new(N_LOCAL);
    for (e, el) in mesh.elems.iter().enumerate() {
        let mut loc = [0usize; N_LOCAL];
        for a in 0..9 {
            for k in 0..2 {
                loc[lu(a, k)] = lay.vel(el[a], k);
                loc[lx(a, k)] = lay.pos(el[a], k);
            }
        }
        for (c, &a) in CORNERS.iter().enumerate() {
            loc[lp(c)] = lay.pres(mesh.pressure[el[a]]);
        }
        for (j, &a) in loc.iter().enumerate() {
            ql[j] = raw[a];
            vl[j] = rate[a];
        }
        eo.reset(N_LOCAL, false);
        kernel.eval(e, &ql, &vl, &mut eo);
        for (j, &a) in loc.iter().enumerate() {
            r[a] += eo.r[j];
        }
    }
    r
}

/// Pressure drop <p>_inlets - <p>_outlet: line averages (trapezoidal, exact for
/// the piecewise linear boundary trace of the bilinear pressure) over both
/// inlets together and over the outlet, from a raw vector.
pub fn pressure_drop(mesh: &ChannelMesh, lay: &FluidLayout, raw: &[f64]) -> f64 {
    let line = |b: Boundary| -> (f64, f64) {
        let mut pts: Vec<(f64, f64)> =
            mesh.boundary(b).iter().filter_map(|&n| mesh.fluid.pressure_index(n).map(|m| (raw[lay.pos(n, 1)], raw[lay.pres(m)]))).collect();
        pts.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
        let mut int = 0.0;
        let mut len = 0.0;
        for w in pts.windows(2) {
            let dy = w[1].0 - w[0].0;
            int += 0.5 * (w[0].1 + w[1].1) * dy;
            len += dy;
        }
        (int, len)
    };
    let (iu, lu_) = line(Boundary::InletUpper);
    let (il, ll) = line(Boundary::InletLower);
    let (io, lo) = line(Boundary::Outlet);
    (iu + il) / (lu_ + ll) - io / lo
}

/// (node, weight) pairs of the plate force sum: the union of the plate faces;
/// the clamp-section node, shared with the splitter face, is weighted
/// h_p / (h_s + h_p) (h_s, h_p: lengths of the adjacent splitter and plate
/// elements), which makes the weight function integrate exactly to the
/// plate's share of those two elements.
pub(crate) fn plate_force_weights(mesh: &ChannelMesh) -> Vec<(usize, f64)> {
    let xs = &mesh.xs;
    let ic = xs.iter().position(|&x| x == mesh.geom.x_clamp).unwrap_or(1).max(1);
    let (hs, hp) = (xs[ic] - xs[ic - 1], xs[(ic + 1).min(xs.len() - 1)] - xs[ic]);
    let wc = hp / (hs + hp);
    let mut out: Vec<(usize, f64)> = Vec::new();
    for b in [Boundary::PlateUpper, Boundary::PlateLower, Boundary::PlateTip] {
        for &n in mesh.boundary(b) {
            if out.iter().any(|p| p.0 == n) {
                continue;
            }
            let at_clamp = mesh.node_control(n).map(|c| mesh.control_points()[c].at_clamp).unwrap_or(false);
            out.push((n, if at_clamp { wc } else { 1.0 }));
        }
    }
    out
}

/// Force of the fluid on the plate from a raw residual `r` of
/// [`fluid_residual_raw`]: F = - sum_n g_n r_u(n).
pub fn plate_force(weights: &[(usize, f64)], lay: &FluidLayout, r: &[f64]) -> [f64; 2] {
    let mut f = [0.0; 2];
    for &(n, w) in weights {
        f[0] -= w * r[lay.vel(n, 0)];
        f[1] -= w * r[lay.vel(n, 1)];
    }
    f
}

/// Offsets of a linear inflow ramp: the inflow raw dofs `inflow` (full values)
/// are scaled by min(t / ramp_time, 1) (with the matching rate).
pub(crate) fn ramp_offsets(inflow: Vec<(usize, f64)>, ramp_time: f64) -> impl Fn(f64, &mut Offsets) + Send + Sync + Clone {
    move |t: f64, o: &mut Offsets| {
        if ramp_time > 0.0 {
            let (f, fd) = if t < ramp_time { (t.max(0.0) / ramp_time, if t >= 0.0 { 1.0 / ramp_time } else { 0.0 }) } else { (1.0, 0.0) };
            for &(a, v) in &inflow {
                o.value[a] = f * v;
                o.rate[a] = fd * v;
            }
        }
    }
}

/// Time-dependent offsets: called with (t, offsets) on a copy of the built offsets.
pub type OffsetFn = Box<dyn Fn(f64, &mut Offsets) + Send + Sync>;

/// A fluid mesh with its kernel and assembler: a [`System`].
pub struct FluidModel {
    pub mesh: FluidMesh,
    pub layout: FluidLayout,
    pub kernel: FluidKernel,
    pub asm: Assembler,
    /// Offsets of the built map (time-independent part).
    pub offsets: Offsets,
    /// Time-dependent offsets (prescribed motion, inflow ramp).
    pub time_offsets: Option<OffsetFn>,
}

impl std::fmt::Debug for FluidModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FluidModel(nodes {}, unknowns {})", self.mesh.n_nodes(), self.asm.n())
    }
}

impl FluidModel {
    /// Field, node and component of each unknown (exported matrices).
    pub fn dof_labels(&self) -> Vec<super::DofLabel> {
        (0..self.asm.map.n_free)
            .map(|j| {
                let a = self.asm.map.raw_index(j);
                self.layout.label(a).unwrap_or(super::DofLabel { field: "other", node: a, component: 0 })
            })
            .collect()
    }
    /// Build from a dof-map builder holding the constraints (its raw space must be the layout's).
    pub fn new(
        mesh: FluidMesh,
        layout: FluidLayout,
        kernel: FluidKernel,
        db: DofMapBuilder,
        time_offsets: Option<OffsetFn>,
    ) -> Result<Self> {
        if db.n_raw() != layout.end() {
            return Err(VelumError::solver("fluid model", format!("dof map has {} raw dofs, layout needs {}", db.n_raw(), layout.end())));
        }
        let map = db.build()?;
        let conn = connectivity(&mesh, &layout)?;
        let asm = Assembler::new(map, vec![conn])?;
        let offsets = Offsets::from_map(&asm.map);
        Ok(FluidModel { mesh, layout, kernel, asm, offsets, time_offsets })
    }

    /// Offsets at time t.
    pub fn offsets_at(&self, t: f64) -> std::borrow::Cow<'_, Offsets> {
        match &self.time_offsets {
            None => std::borrow::Cow::Borrowed(&self.offsets),
            Some(f) => {
                let mut o = self.offsets.clone();
                f(t, &mut o);
                std::borrow::Cow::Owned(o)
            }
        }
    }

    /// Raw values and raw rates at time t.
    pub fn raw_state(&self, t: f64, q: &[f64], qdot: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let off = self.offsets_at(t);
        (self.asm.map.expand(q, Some(&off.value)), self.asm.map.expand(qdot, Some(&off.rate)))
    }

    /// Free state from a raw vector (constrained entries ignored).
    pub fn restrict(&self, raw: &[f64]) -> Vec<f64> {
        self.asm.map.restrict(raw)
    }

    /// Free state from nodal velocity and pressure functions (positions from the built offsets).
    pub fn state_from(&self, u: impl Fn([f64; 2]) -> [f64; 2], p: impl Fn([f64; 2]) -> f64) -> Vec<f64> {
        let mut raw = self.offsets.value.clone();
        for n in 0..self.mesh.n_nodes() {
            let x = [raw[self.layout.pos(n, 0)], raw[self.layout.pos(n, 1)]];
            let v = u(x);
            raw[self.layout.vel(n, 0)] = v[0];
            raw[self.layout.vel(n, 1)] = v[1];
            if let Some(m) = self.mesh.pressure_index(n) {
                raw[self.layout.pres(m)] = p(x);
            }
        }
        self.restrict(&raw)
    }

    /// Node positions (from raw values).
    pub fn node_positions(&self, raw: &[f64]) -> Vec<[f64; 2]> {
        (0..self.mesh.n_nodes()).map(|n| [raw[self.layout.pos(n, 0)], raw[self.layout.pos(n, 1)]]).collect()
    }

    /// Element residuals summed into raw rows (no constraints applied): the
    /// raw momentum residual at a Dirichlet node is its consistent reaction.
    pub(crate) fn raw_residual(&self, t: f64, q: &[f64], qdot: &[f64]) -> Vec<f64> {
        let (raw, rate) = self.raw_state(t, q, qdot);
        fluid_residual_raw(&self.kernel, &self.mesh, &self.layout, &raw, &rate)
    }

    /// L2 errors of velocity and pressure (pressure up to a constant) against
    /// exact fields, with 5 x 5 Gauss on the current geometry.
    pub fn l2_errors(&self, t: f64, q: &[f64], uex: impl Fn([f64; 2]) -> [f64; 2], pex: impl Fn([f64; 2]) -> f64) -> (f64, f64) {
        let (raw, _) = self.raw_state(t, q, &vec![0.0; q.len()]);
        let (gx, gw) = gauss_legendre(5);
        let lay = &self.layout;
        let (mut eu, mut dp, mut dp2, mut area) = (0.0, 0.0, 0.0, 0.0);
        for el in &self.mesh.elems {
            let mut x = [[0.0; 2]; 9];
            for a in 0..9 {
                x[a] = [raw[lay.pos(el[a], 0)], raw[lay.pos(el[a], 1)]];
            }
            for (j, &t2) in gx.iter().enumerate() {
                for (i, &s) in gx.iter().enumerate() {
                    let (n, dn) = q9_shape(s, t2);
                    let psi = q1_shape(s, t2);
                    let det = match crate::elements::shape::geometry(&x, &dn) {
                        Some(g) => g.1,
                        None => continue,
                    };
                    let w = gw[i] * gw[j] * det;
                    let mut xp = [0.0; 2];
                    let mut uh = [0.0; 2];
                    for a in 0..9 {
                        for k in 0..2 {
                            xp[k] += n[a] * x[a][k];
                            uh[k] += n[a] * raw[lay.vel(el[a], k)];
                        }
                    }
                    let mut ph = 0.0;
                    for (c, &a) in CORNERS.iter().enumerate() {
                        ph += psi[c] * raw[lay.pres(self.mesh.pressure[el[a]])];
                    }
                    let ue = uex(xp);
                    eu += w * ((uh[0] - ue[0]).powi(2) + (uh[1] - ue[1]).powi(2));
                    let d = ph - pex(xp);
                    dp += w * d;
                    dp2 += w * d * d;
                    area += w;
                }
            }
        }
        (eu.sqrt(), (dp2 - dp * dp / area).max(0.0).sqrt())
    }
}

crate::system::system_on_assembler!(FluidModel, |m, t| { asm: m.asm, kernels: [&m.kernel as &dyn Kernel], offsets: m.offsets_at(t) }, {
    fn field_names(&self) -> Vec<&'static str> {
        FLUID_FIELDS.to_vec()
    }
    fn dof_field(&self, j: usize) -> usize {
        self.layout.field(self.asm.map.raw_index(j)).unwrap_or(0)
    }
});

/// How the plate moves.
pub enum PlateMotion {
    /// Plate at its reference position, at rest.
    Rigid,
    /// Control positions P(t), rates dP/dt and accelerations d2P/dt2.
    Prescribed(Box<dyn Fn(f64) -> [Vec<[f64; 2]>; 3] + Send + Sync>),
    /// Control positions and velocities are free unknowns (no equations of
    /// their own): for checks of the shape-derivative coupling.
    FreeControls,
}

/// Flow parameters of a channel model.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ChannelFlowParams {
    pub re: f64,
    pub st: f64,
    pub u_upper: f64,
    pub u_lower: f64,
    /// Inflow ramp: the inflow is multiplied by min(t / ramp_time, 1) (0: no ramp).
    pub ramp_time: f64,
}

/// The channel with the plate.
pub struct ChannelFlow {
    pub mesh: ChannelMesh,
    pub model: FluidModel,
    pub params: ChannelFlowParams,
    /// Inflow raw dofs with full values.
    pub inflow: Vec<(usize, f64)>,
    /// (node, weight) of the plate force sum.
    pub plate_nodes: Vec<(usize, f64)>,
    pub free_controls: bool,
}

impl ChannelFlow {
    /// Build the channel model on `mesh`.
    pub fn new(mesh: ChannelMesh, params: ChannelFlowParams, motion: PlateMotion) -> Result<Self> {
        let nc = mesh.control_points().len();
        let lay = FluidLayout::new(0, &mesh.fluid, nc);
        let mut db = DofMapBuilder::new(lay.n_raw());
        let free = matches!(motion, PlateMotion::FreeControls);
        constrain_positions_to_controls(&mut db, &mesh, &lay);
        let inflow = apply_channel_bcs(&mut db, &mesh, &lay, params.u_upper, params.u_lower);
        constrain_plate_velocity_to_controls(&mut db, &mesh, &lay, params.st, true);
        set_pressure_algebraic(&mut db, &lay);
        if !free {
            for (c, cp) in mesh.control_points().iter().enumerate() {
                for k in 0..2 {
                    db.fix(lay.ctrl_pos(c, k), cp.reference[k]);
                    db.fix(lay.ctrl_vel(c, k), 0.0);
                }
            }
        }
        let mut kernel = FluidKernel::new(params.re, params.st);
        kernel.shape_derivatives = free;
        // time-dependent offsets
        let ramp = params.ramp_time;
        let ramp_fn = ramp_offsets(inflow.clone(), ramp);
        let time_offsets: Option<OffsetFn> = match motion {
            PlateMotion::Prescribed(pf) => {
                // precompute the update and the plate nodes
                let upd: Vec<(Vec<(usize, f64)>, [f64; 2])> = (0..mesh.fluid.n_nodes())
                    .map(|n| {
                        let (w, c) = mesh.update_weights(n);
                        (w.to_vec(), c)
                    })
                    .collect();
                let plate: Vec<(usize, usize)> = (0..mesh.fluid.n_nodes()).filter_map(|n| mesh.node_control(n).map(|c| (n, c))).collect();
                let st = params.st;
                Some(Box::new(move |t: f64, o: &mut Offsets| {
                    let [p, pd, pdd] = pf(t);
                    for (c, (pc, pdc)) in p.iter().zip(&pd).enumerate() {
                        for k in 0..2 {
                            o.value[lay.ctrl_pos(c, k)] = pc[k];
                            o.rate[lay.ctrl_pos(c, k)] = pdc[k];
                            o.value[lay.ctrl_vel(c, k)] = pdc[k];
                            o.rate[lay.ctrl_vel(c, k)] = pdd[c][k];
                        }
                    }
                    for (n, (w, cn)) in upd.iter().enumerate() {
                        for k in 0..2 {
                            let mut v = cn[k];
                            let mut r = 0.0;
                            for &(c, wk) in w {
                                v += wk * p[c][k];
                                r += wk * pd[c][k];
                            }
                            o.value[lay.pos(n, k)] = v;
                            o.rate[lay.pos(n, k)] = r;
                        }
                    }
                    for &(n, c) in &plate {
                        for k in 0..2 {
                            o.value[lay.vel(n, k)] = st * pd[c][k];
                            o.rate[lay.vel(n, k)] = st * pdd[c][k];
                        }
                    }
                    ramp_fn(t, o);
                }))
            }
            _ => {
                if ramp > 0.0 {
                    Some(Box::new(ramp_fn))
                } else {
                    None
                }
            }
        };
        let model = FluidModel::new(mesh.fluid.clone(), lay, kernel, db, time_offsets)?;
        let plate_nodes = plate_force_weights(&mesh);
        Ok(ChannelFlow { mesh, model, params, inflow, plate_nodes, free_controls: free })
    }

    /// Set Re (and St) of the kernel (continuation).
    pub fn set_re(&mut self, re: f64) {
        self.params.re = re;
        self.model.kernel.re = re;
    }

    /// Discretisation summary.
    pub(crate) fn info(&self) -> ModelInfo {
        let m = &self.mesh;
        ModelInfo {
            model: "channel (Taylor-Hood Q2-Q1 ALE Navier-Stokes, stress-divergence form)".into(),
            mesh: format!(
                "{:?} channel mesh, level {}, {} elements, {} control points",
                m.variant,
                m.level,
                m.fluid.n_elems(),
                m.control_points().len()
            ),
            elements: m.fluid.n_elems(),
            nodes: m.fluid.n_nodes(),
            unknowns: self.n_dofs(),
            nonzeros: self.model.asm.nnz(),
            parameters: ModelParameters::Channel {
                params: self.params,
                geometry: m.geom,
                variant: m.variant,
                level: m.level,
                plate_x_stations: m.plate_x_stations().to_vec(),
                plate_y_stations: m.plate_y_stations().to_vec(),
            },
        }
    }

    /// Initial guess: the inflow profiles carried downstream (upper/lower
    /// channel profile above/below the plate, a single Poiseuille profile of
    /// the total flux downstream), p = 0.
    pub fn initial_guess(&self) -> Vec<f64> {
        let g = self.mesh.geom;
        let (uu, ul) = (self.params.u_upper, self.params.u_lower);
        let flux = uu * (g.height - g.y_top_face) + ul * g.y_bottom_face;
        self.model.state_from(
            |x| {
                if x[0] <= g.x_tip {
                    if x[1] >= g.y_top_face {
                        [poiseuille(x[1], g.y_top_face, g.height, uu), 0.0]
                    } else if x[1] <= g.y_bottom_face {
                        [poiseuille(x[1], 0.0, g.y_bottom_face, ul), 0.0]
                    } else {
                        [0.0, 0.0]
                    }
                } else {
                    [poiseuille(x[1], 0.0, g.height, flux / g.height), 0.0]
                }
            },
            |_| 0.0,
        )
    }

    /// Pressure drop <p>_inlets - <p>_outlet (line averages), see [`pressure_drop`].
    pub fn pressure_drop(&self, t: f64, q: &[f64]) -> f64 {
        let (raw, _) = self.model.raw_state(t, q, &vec![0.0; q.len()]);
        pressure_drop(&self.mesh, &self.model.layout, &raw)
    }

    /// Force of the fluid on the plate [F_x, F_y] from the consistent reaction, see [`plate_force`].
    pub fn plate_force(&self, t: f64, q: &[f64], qdot: &[f64]) -> [f64; 2] {
        let r = self.model.raw_residual(t, q, qdot);
        plate_force(&self.plate_nodes, &self.model.layout, &r)
    }
}

impl crate::system::Parametric for ChannelFlow {
    fn parameter(&self) -> f64 {
        self.params.re
    }
    fn set_parameter(&mut self, p: f64) {
        self.set_re(p)
    }
}

crate::system::delegate_system!(ChannelFlow, model);

/// Streamwise-periodic straight channel y in [-1, 1], x in [0, 2 pi / alpha]
/// (half-width and centreline-velocity units), plane Poiseuille base flow
/// U = 1 - y^2 driven by the body force f = (2, 0) (the mean pressure gradient
/// of Re (u . grad) u = -grad p + div(grad u + grad u^T) + f). Velocity and
/// pressure of the right boundary are linked to the left; one pressure pinned.
pub struct PeriodicChannel {
    pub rect: RectMesh,
    pub model: FluidModel,
    pub alpha: f64,
}

impl PeriodicChannel {
    /// Discretisation summary.
    pub(crate) fn info(&self) -> ModelInfo {
        ModelInfo {
            model: "streamwise-periodic channel (Taylor-Hood Q2-Q1 Navier-Stokes), half-width / centreline-velocity units".into(),
            mesh: format!(
                "{} x {} elements on [0, 2 pi/alpha] x [-1, 1], graded towards the walls",
                self.rect.xs.len() - 1,
                self.rect.ys.len() - 1
            ),
            elements: self.rect.fluid.n_elems(),
            nodes: self.rect.fluid.n_nodes(),
            unknowns: self.n_dofs(),
            nonzeros: self.model.asm.nnz(),
            parameters: ModelParameters::Periodic { re: self.model.kernel.re, alpha: self.alpha, body_force: self.model.kernel.body_force },
        }
    }

    /// nx x ny elements, grading ratio g towards both walls.
    pub fn new(re: f64, alpha: f64, nx: usize, ny: usize, g: f64) -> Result<Self> {
        if !(alpha > 0.0 && alpha.is_finite()) {
            return Err(VelumError::case("flow.alpha", "must be positive"));
        }
        let lx_ = 2.0 * std::f64::consts::PI / alpha;
        let xs: Vec<f64> = (0..=nx.max(1)).map(|i| lx_ * i as f64 / nx.max(1) as f64).collect();
        let ys = crate::mesh::grading::graded(-1.0, 1.0, ny.max(1), g, crate::mesh::grading::Fine::Both);
        let rect = RectMesh::new(xs, ys)?;
        let lay = FluidLayout::new(0, &rect.fluid, 0);
        let mut db = DofMapBuilder::new(lay.n_raw());
        fix_positions(&mut db, &rect.fluid, &lay);
        for (r, l) in rect.periodic_pairs() {
            for k in 0..2 {
                db.link(lay.vel(r, k), lay.vel(l, k));
            }
            if let (Some(mr), Some(ml)) = (rect.fluid.pressure_index(r), rect.fluid.pressure_index(l)) {
                db.link(lay.pres(mr), lay.pres(ml));
            }
        }
        for &n in rect.bottom.iter().chain(&rect.top) {
            for k in 0..2 {
                db.fix(lay.vel(n, k), 0.0);
            }
        }
        set_pressure_algebraic(&mut db, &lay);
        let pin =
            rect.fluid.pressure_index(rect.left[0]).ok_or_else(|| VelumError::solver("periodic channel", "no pressure at the corner"))?;
        db.fix(lay.pres(pin), 0.0);
        let mut kernel = FluidKernel::new(re, 1.0);
        kernel.body_force = [2.0, 0.0];
        kernel.shape_derivatives = false;
        let model = FluidModel::new(rect.fluid.clone(), lay, kernel, db, None)?;
        Ok(PeriodicChannel { rect, model, alpha })
    }

    /// The exact base flow U = 1 - y^2, p = 0.
    pub(crate) fn base_flow(&self) -> Vec<f64> {
        self.model.state_from(|x| [1.0 - x[1] * x[1], 0.0], |_| 0.0)
    }

    /// Fourier content of an eigenvector: |sum over the node columns of
    /// v exp(-i k alpha x)|^2 for k = -kmax..=kmax (velocity components, all rows).
    pub(crate) fn wavenumber_content(&self, x: &[faer::c64], kmax: i32) -> Vec<(i32, f64)> {
        let map = &self.model.asm.map;
        let lay = &self.model.layout;
        let ni = self.rect.node_columns();
        let mut out = Vec::new();
        for k in -kmax..=kmax {
            let mut e = 0.0;
            for j in 0..self.rect.fluid.n_nodes() / ni {
                for comp in 0..2 {
                    let mut s = faer::c64::new(0.0, 0.0);
                    for i in 0..ni - 1 {
                        let n = j * ni + i;
                        let a = lay.vel(n, comp);
                        let v = map.trial(a).fold(faer::c64::new(0.0, 0.0), |acc, (jj, c)| acc + x[jj] * c);
                        let ph = -(k as f64) * self.alpha * self.rect.fluid.nodes[n][0];
                        s += v * faer::c64::new(ph.cos(), ph.sin());
                    }
                    e += s.norm_sqr();
                }
            }
            out.push((k, e));
        }
        out
    }
}

crate::system::delegate_system!(PeriodicChannel, model);
