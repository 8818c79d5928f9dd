//! Block mesh of the channel with the splitter and the plate (PROBLEM.md
//! geometry on H), and its algebraic node update.
//!
//! Geometry: channel [0, L] x [0, H_c]; rigid splitter x in [0, x_c]
//! (x_c = `splitter`); plate x in [x_c, x_t] (x_t = x_c + `plate`); centreline
//! y0. Two variants:
//! * SLIT (1-d beam): splitter and plate are the segment y = y0, x in [0, x_t],
//!   with separate upper and lower fluid nodes on it (the pressure may jump);
//!   the tip (x_t, y0) is a single shared node.
//! * THICK (2-d solid, thickness h): splitter and plate are the rectangle
//!   y in [y_b, y_t] = [y0 - h/2, y0 + h/2], x in [0, x_t]; the fluid mesh
//!   conforms to the plate's top (y = y_t), tip (x = x_t) and bottom (y = y_b)
//!   faces.
//!
//! The mesh is one logical tensor-product grid of nine-node elements: element
//! edges `xs` (splitter | plate | wake | outlet blocks) times `ys` (lower channel
//! | plate thickness (THICK only) | upper channel), with the elements inside the
//! solid removed and (SLIT) the node row y = y0 doubled for x < x_t. Element
//! edges are a fixed map of a uniform parameter in every block; level l
//! multiplies every block's element count by 2^(l-1). Two level sequences
//! (`ChannelMeshOpts::sequence`, case field `mesh.sequence`):
//!
//! * `Corner` (default): power-law (radical) refinement towards the singular
//!   points. A block [a, b] with n elements has edges x_i = x(i/n) with
//!
//!     x(t) = a + rho_a (t/t_a)^p_a                  0 <= t <= t_a
//!          = a + rho_a + k (t - t_a)                 t_a <= t <= 1 - t_b
//!          = b - rho_b ((1 - t)/t_b)^p_b             1 - t_b <= t <= 1
//!
//!   k = (b - a) + (p_a - 1) rho_a + (p_b - 1) rho_b, t_a = p_a rho_a/k,
//!   t_b = p_b rho_b/k (C1: the power-law cores of radius rho join a uniform
//!   middle with the same slope; p = 1 is no refinement), see [`PowerMap`].
//!   The map is the same at every level, so level l+1 splits every element of
//!   level l in two (nested stations; h halves exactly, Richardson with
//!   ratio 2 applies), and level 0 (half the level-1 counts) exists. Defaults
//!   ([`ChannelMeshOpts::corner`], [`CornerGrading`]; level-1 counts
//!   2 | 16 | 16 | 2 in x, 6 | 4 | 6 in y):
//!   p = 3, rho = 0.4 H towards the tip x_t from the plate and the wake side;
//!   p = 2, rho = 0.4 H towards the clamp x_c from both sides; p = 3,
//!   rho = 0.2 H towards the plate faces (SLIT: the centreline) across both
//!   channels; p = 3 over each half of the plate thickness towards both
//!   faces; walls and inlet unrefined; the outlet block x(t) = x_d +
//!   (L - x_d)(2^t - 1) ([`exp_graded`], sizes growing to the outlet).
//!   Why: near a corner of interior angle omega the Stokes velocity behaves
//!   like r^lambda (lambda = 0.5445 at the THICK tip's two 270-degree corners,
//!   0.5 at the SLIT tip, about 0.7 for the solid's clamped corners), so with
//!   a fixed-ratio grading the energy error is O(h^lambda) and the eigenvalue
//!   (Re_c) error O(h^(2 lambda)) ~ h^1.1-1.4 (measured 1.3). A power-p map
//!   gives elements h r^(1 - 1/p) at distance r; for p lambda >= 1.5 the
//!   eigenvalue error is O(h^3) (Q2 optimum h^4 needs p > 2/lambda ~ 4, whose
//!   smallest elements, ~1e-6 H at level 4, put the Newton residual floor at
//!   the tolerance). Measured order of Re_c (sigma) over levels 1-3: about 3.0
//!   (2-d solid) and 3.5 (beam); docs/mesh_sequence.md has the tables.
//!   The 1-d beam gets n_plate 2^(l-1) uniform elements (the fluid's plate
//!   nodes are control points inside beam elements), since EI/le^3 of the
//!   power-law stations would swamp the LU; the 2-d solid splits every fluid
//!   plate element into `solid_split` = [2, 1] elements (x, y; every fluid
//!   plate node stays a solid node), since its bending error along x, not the
//!   fluid, dominates at the plate's element counts.
//! * `Uniform` (the old sequence, levels >= 1): geometric grading with the
//!   ratios `grading_x`, `grading_y` (largest/smallest, default 3) per block,
//!   towards the clamp and the tip along the plate, towards the tip in the
//!   wake, towards the walls and the plate faces across the channels;
//!   level-1 counts 6 | 10 | 8 | 6 and 5 | 2 | 5 ([`ChannelMeshOpts::uniform`],
//!   which is also `ChannelMeshOpts::default()`, so meshes built from
//!   explicit options keep the old grading; cases default to the corner
//!   sequence).
//!
//! Node update (exact, affine): control points P_k are the plate's fluid nodes
//! (SLIT: at the Lagrangian coordinate xi = x - x_c of the stations and their
//! midpoints; THICK: the top, tip and bottom face nodes, by reference
//! position). Every fluid node n is placed at
//!
//!   x_n = c_n + sum_k w_nk P_k           (same scalar weight for x and y)
//!
//! * x_ref < x_c (above/below the splitter) and x_ref >= x_d (far wake): rigid,
//!   w = 0, c = reference position;
//! * x_c <= x_ref <= x_t (above/below the plate, column of plate node k at
//!   Lagrangian xi): x = (1 - s) P_k + s W_k, s = reference fraction of the
//!   distance from the plate face to the wall, W_k = (x_ref - delta(xi), wall)
//!   fixed on the wall with the upstream lean delta = delta_tip (xi/l)^3
//!   (`ChannelMeshOpts::column_lean`, default 0.15): an inextensible plate
//!   shortens, its points move upstream by up to ~0.1 H at 0.4 H tip
//!   deflection, and vertical columns would then cross the plate tangent
//!   near a wall; the reference mesh is the update at the reference controls;
//! * x_t < x_ref < x_d (moving wake block): x = (1 - e) L_j + e (x_d, y_ref),
//!   e = (x_ref - x_t)/(x_d - x_t), with L_j the node of the same row on the
//!   column x_ref = x_t (itself affine in the control points: bottom wall -
//!   tip (SLIT) or bottom wall - tip face nodes - top wall (THICK)). This is
//!   the transfinite (Coons) blend of that left boundary, the fixed right
//!   boundary x = x_d and the straight walls.
//!
//! Since the structure's positions are affine (Hermite interpolation of the
//! beam, node positions of the solid) in structural dofs, the fluid node
//! positions are affine constraints of raw dofs, and the assembler produces
//! the exact shape-derivative coupling.

use crate::case::ChannelSection;
use crate::elements::hermite::gauss_legendre;
use crate::elements::shape::geometry;
use crate::elements::shape::q9_shape;
use crate::error::{Result, VelumError};
use crate::mesh::node_update::{Affine, MovingMesh, NodeUpdate};

/// A mesh of nine-node quadrilaterals with continuous bilinear pressure on the
/// element corners (Taylor-Hood). Local node ordering a = 3j + i (corners 0, 2, 6, 8).
#[derive(Debug, Clone)]
pub struct FluidMesh {
    /// Reference node coordinates.
    pub nodes: Vec<[f64; 2]>,
    /// Nine node indices per element.
    pub elems: Vec<[usize; 9]>,
    /// Pressure index of every node (`usize::MAX` if the node is not an element corner).
    pub pressure: Vec<usize>,
    /// Number of pressure nodes.
    pub n_pressure: usize,
}

impl FluidMesh {
    /// Sub-triangles of the nine-node elements (each element cut into 4 quads,
    /// 8 triangles), for drawing fields.
    pub fn sub_triangles(&self) -> Vec<[usize; 3]> {
        let mut t = Vec::with_capacity(8 * self.elems.len());
        for el in &self.elems {
            for qj in 0..2 {
                for qi in 0..2 {
                    let a = el[3 * qj + qi];
                    let b = el[3 * qj + qi + 1];
                    let c = el[3 * (qj + 1) + qi + 1];
                    let d = el[3 * (qj + 1) + qi];
                    t.push([a, b, c]);
                    t.push([a, c, d]);
                }
            }
        }
        t
    }

    /// Mesh from nodes and elements; the pressure numbering follows the nodes.
    pub fn new(nodes: Vec<[f64; 2]>, elems: Vec<[usize; 9]>) -> Result<Self> {
        let nn = nodes.len();
        let mut pressure = vec![usize::MAX; nn];
        for (e, el) in elems.iter().enumerate() {
            if let Some(&a) = el.iter().find(|&&a| a >= nn) {
                return Err(VelumError::solver("fluid mesh", format!("element {e} refers to node {a} of {nn}")));
            }
            for c in [0, 2, 6, 8] {
                pressure[el[c]] = 0;
            }
        }
        let mut np = 0;
        for p in pressure.iter_mut() {
            if *p == 0 {
                *p = np;
                np += 1;
            }
        }
        Ok(FluidMesh { nodes, elems, pressure, n_pressure: np })
    }
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }
    pub fn n_elems(&self) -> usize {
        self.elems.len()
    }
    /// Pressure index of node n, if it carries pressure.
    pub fn pressure_index(&self, n: usize) -> Option<usize> {
        let p = self.pressure[n];
        (p != usize::MAX).then_some(p)
    }
    /// Node carrying pressure index m.
    pub(crate) fn pressure_nodes(&self) -> Vec<usize> {
        let mut v = vec![0; self.n_pressure];
        for (n, &p) in self.pressure.iter().enumerate() {
            if p != usize::MAX {
                v[p] = n;
            }
        }
        v
    }

    /// Minimum of det(dx/dxi) over all elements at the 3 x 3 Gauss points and
    /// the nine nodes, for node positions `pos`; returns (min det, element).
    /// Also returns the minimum of det / det_reference.
    pub fn min_jacobian(&self, pos: &[[f64; 2]]) -> JacobianStats {
        let (gx, _) = gauss_legendre(3);
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for &t in &gx {
            for &s in &gx {
                pts.push((s, t));
            }
        }
        for t in [-1.0, 0.0, 1.0] {
            for s in [-1.0, 0.0, 1.0] {
                pts.push((s, t));
            }
        }
        let tabs: Vec<[[f64; 2]; 9]> = pts.iter().map(|&(s, t)| q9_shape(s, t).1).collect();
        let mut st = JacobianStats { min_det: f64::INFINITY, min_ratio: f64::INFINITY, element: 0 };
        for (e, el) in self.elems.iter().enumerate() {
            let mut x = [[0.0; 2]; 9];
            let mut x0 = [[0.0; 2]; 9];
            for a in 0..9 {
                x[a] = pos[el[a]];
                x0[a] = self.nodes[el[a]];
            }
            for dn in &tabs {
                let d = geometry(&x, dn).map(|g| g.1).unwrap_or(0.0);
                let d0 = geometry(&x0, dn).map(|g| g.1).unwrap_or(f64::NAN);
                if d < st.min_det {
                    st.min_det = d;
                    st.element = e;
                }
                let r = d / d0;
                if r < st.min_ratio {
                    st.min_ratio = r;
                }
            }
        }
        st
    }
}

/// Result of [`FluidMesh::min_jacobian`].
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct JacobianStats {
    pub min_det: f64,
    /// min over points of det / det at the reference positions
    pub min_ratio: f64,
    pub element: usize,
}

pub use super::grading::{exp_graded, graded, power_graded, Fine, PowerEnd, PowerMap};

/// Exponent of the column lean profile (see [`ChannelMeshOpts::column_lean`]).
pub(crate) const LEAN_POWER: i32 = 3;

/// The two mesh variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChannelVariant {
    /// Zero-thickness splitter and plate (1-d beam).
    Slit,
    /// Splitter and plate of thickness h (2-d solid).
    Thick,
}

impl ChannelVariant {
    /// SLIT for thickness 0, THICK otherwise.
    pub(crate) fn from_thickness(h: f64) -> Self {
        if h == 0.0 {
            ChannelVariant::Slit
        } else {
            ChannelVariant::Thick
        }
    }
}

/// Resolution and grading options (element counts at level 1).
#[derive(Debug, Clone)]
pub struct ChannelMeshOpts {
    /// Elements along the splitter (graded towards the clamp).
    pub n_splitter: usize,
    /// Elements along the plate (graded towards clamp and tip); ignored when
    /// `plate_x_stations` is given.
    pub n_plate: usize,
    /// Elements in the moving wake block [x_t, x_d] (graded towards the tip).
    pub n_wake: usize,
    /// Elements in the rigid outlet block [x_d, L].
    pub n_outlet: usize,
    /// Elements across each of the upper and lower channels (graded towards wall and plate).
    pub n_side: usize,
    /// Elements across the plate thickness (THICK); ignored when `plate_y_stations` is given.
    pub n_thickness: usize,
    /// Length x_d - x_t of the moving wake block.
    pub wake_length: f64,
    /// Grading ratio (largest / smallest element) along the splitter, plate and wake.
    pub grading_x: f64,
    /// Upstream lean delta_tip of the mesh columns above and below the plate:
    /// the column of plate point xi ends on the wall at x_c + xi - delta(xi),
    /// delta = delta_tip (xi/l)^LEAN_POWER. An inextensible plate shortens
    /// (its points move upstream by up to ~0.1 H at 0.4 H tip deflection), so
    /// leaning columns stay clear of the plate tangent near a wall.
    pub column_lean: f64,
    /// Grading ratio across the channels.
    pub grading_y: f64,
    /// Explicit plate x-stations (element edges, absolute x from x_c to x_t); overrides level and n_plate.
    pub plate_x_stations: Option<Vec<f64>>,
    /// Explicit y-stations across the thickness (absolute y from y_b to y_t, THICK).
    pub plate_y_stations: Option<Vec<f64>>,
    /// Level sequence: fixed geometric grading (`Uniform`, the old one) or
    /// power-law refinement at the singular points (`Corner`).
    pub sequence: MeshSequence,
    /// Power-law ends of the `Corner` sequence.
    pub corner: CornerGrading,
    /// THICK: the 2-d solid's elements per fluid plate element in x and in y
    /// (every fluid plate node stays a solid node; 1 = the fluid's stations).
    pub solid_split: [usize; 2],
}

/// The mesh level sequence of the channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshSequence {
    /// Geometric grading with the fixed ratios `grading_x`, `grading_y` in
    /// every block; level l multiplies every count by 2^(l-1) (levels >= 1).
    Uniform,
    /// Power-law maps towards the singular points, fixed in the block
    /// parameter; level l multiplies every count by 2^(l-1) (level 0 halves
    /// them), so level l+1 splits every element of level l in two.
    Corner,
}

impl MeshSequence {
    pub fn name(self) -> &'static str {
        match self {
            MeshSequence::Uniform => "uniform",
            MeshSequence::Corner => "corner",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "uniform" => Some(MeshSequence::Uniform),
            "corner" => Some(MeshSequence::Corner),
            _ => None,
        }
    }
}

/// Power-law ends of the `Corner` sequence (radii in units of H).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerGrading {
    /// x towards the tip x_t, in the plate block and in the wake block.
    pub tip: PowerEnd,
    /// x towards the clamp x_c in the plate block.
    pub clamp: PowerEnd,
    /// x towards the clamp x_c in the splitter block.
    pub splitter: PowerEnd,
    /// y towards the plate faces (THICK) or the centreline (SLIT) in both channels.
    pub face: PowerEnd,
    /// y towards the walls in both channels.
    pub wall: PowerEnd,
    /// y towards both faces inside the plate thickness (THICK).
    pub thickness: PowerEnd,
}

impl Default for CornerGrading {
    /// The default corner sequence (see the module doc): power 3 within 0.4 H
    /// of the tip (plate and wake), 2 within 0.4 H of the clamp (plate and
    /// splitter), 3 within 0.2 H of the plate faces across the channels, 3
    /// towards both faces over each half of the thickness, walls uniform.
    fn default() -> Self {
        CornerGrading {
            tip: PowerEnd::new(3.0, 0.4),
            clamp: PowerEnd::new(2.0, 0.4),
            splitter: PowerEnd::new(2.0, 0.4),
            face: PowerEnd::new(3.0, 0.2),
            wall: PowerEnd::NONE,
            thickness: PowerEnd::new(3.0, 1.0),
        }
    }
}

impl Default for ChannelMeshOpts {
    /// The old (uniform) sequence's options: geometric grading 3 in every
    /// block, level-1 counts 6 | 10 | 8 | 6 in x, 5 | 2 | 5 in y, the solid on
    /// the fluid's plate stations. Code that builds meshes from explicit
    /// options (`..Default::default()`: smoke-test and bench meshes) keeps
    /// these; channel and FSI *cases* get [`ChannelMeshOpts::corner`] unless
    /// `mesh.sequence = "uniform"` (see `models::channel::mesh_opts`).
    fn default() -> Self {
        ChannelMeshOpts {
            n_splitter: 6,
            n_plate: 10,
            n_wake: 8,
            n_outlet: 6,
            n_side: 5,
            n_thickness: 2,
            wake_length: 2.0,
            grading_x: 3.0,
            grading_y: 3.0,
            column_lean: 0.15,
            plate_x_stations: None,
            plate_y_stations: None,
            sequence: MeshSequence::Uniform,
            corner: CornerGrading::default(),
            solid_split: [1, 1],
        }
    }
}

impl ChannelMeshOpts {
    /// The old sequence (`mesh.sequence = "uniform"`); the same as `default()`.
    pub fn uniform() -> Self {
        Self::default()
    }
    /// The corner sequence, the default of channel and FSI cases: level-1
    /// counts 2 | 16 | 16 | 2 in x (splitter | plate | wake | outlet), 6 | 4 | 6
    /// in y, power-law ends [`CornerGrading::default`], the 2-d solid split
    /// twice along x.
    pub fn corner() -> Self {
        ChannelMeshOpts {
            n_splitter: 2,
            n_plate: 16,
            n_wake: 16,
            n_outlet: 2,
            n_side: 6,
            n_thickness: 4,
            sequence: MeshSequence::Corner,
            solid_split: [2, 1],
            ..Self::default()
        }
    }
    /// The options of a sequence.
    pub(crate) fn for_sequence(sequence: MeshSequence) -> Self {
        match sequence {
            MeshSequence::Uniform => Self::uniform(),
            MeshSequence::Corner => Self::corner(),
        }
    }
}

/// Labelled boundary node sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// x = 0 above the splitter (including the corners with the wall and the splitter).
    InletUpper,
    /// x = 0 below the splitter.
    InletLower,
    /// y = H_c.
    WallTop,
    /// y = 0.
    WallBottom,
    /// Upper face of the splitter, x in [0, x_c] (SLIT: the upper node copies; THICK: y = y_t).
    SplitterUpper,
    /// Lower face of the splitter.
    SplitterLower,
    /// Upper face of the plate, x in [x_c, x_t] (THICK: the top face y = y_t; SLIT: upper copies and the tip).
    PlateUpper,
    /// Lower face of the plate (THICK: bottom face y = y_b).
    PlateLower,
    /// Tip face x = x_t, y in [y_b, y_t] (THICK, corners included); SLIT: the tip node.
    PlateTip,
    /// x = L.
    Outlet,
}

/// All boundary labels.
pub const BOUNDARIES: [Boundary; 10] = [
    Boundary::InletUpper,
    Boundary::InletLower,
    Boundary::WallTop,
    Boundary::WallBottom,
    Boundary::SplitterUpper,
    Boundary::SplitterLower,
    Boundary::PlateUpper,
    Boundary::PlateLower,
    Boundary::PlateTip,
    Boundary::Outlet,
];

/// Face of the plate a control point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlateFace {
    /// SLIT: the plate line (upper and lower fluid nodes coincide).
    Slit,
    /// THICK top face (y = y_t), corners included.
    Top,
    /// THICK bottom face (y = y_b), corners included.
    Bottom,
    /// THICK tip face (x = x_t) without its two corners.
    Tip,
}

/// A point of the plate boundary that drives the node update.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ControlPoint {
    /// Reference (undeformed) position.
    pub reference: [f64; 2],
    /// Lagrangian coordinates (x_ref - x_c, y_ref - y0); for SLIT the first is the beam's xi.
    pub lagrangian: [f64; 2],
    pub face: PlateFace,
    /// THICK: lies on the tip face (true also for the two tip corners).
    pub on_tip: bool,
    /// Lies on the clamp section x = x_c.
    pub at_clamp: bool,
}

/// Channel geometry numbers (lengths on H).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ChannelGeom {
    pub length: f64,
    pub height: f64,
    pub x_clamp: f64,
    pub x_tip: f64,
    pub y0: f64,
    pub y_bottom_face: f64,
    pub y_top_face: f64,
    pub x_wake: f64,
}

/// The channel mesh with boundary sets and the node update.
#[derive(Debug, Clone)]
pub struct ChannelMesh {
    pub variant: ChannelVariant,
    pub level: u32,
    pub geom: ChannelGeom,
    pub fluid: FluidMesh,
    /// Element edges in x and y of the logical grid.
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    plate_x: Vec<f64>,
    plate_y: Vec<f64>,
    beam_xi: Vec<f64>,
    solid_x: Vec<f64>,
    solid_y: Vec<f64>,
    boundaries: Vec<Vec<usize>>,
    controls: Vec<ControlPoint>,
    update: NodeUpdate,
    /// Logical grid index (I, J) of every node.
    grid: Vec<(usize, usize)>,
}

impl ChannelMesh {
    /// Build the mesh of `variant` on the geometry `geom` at refinement `level` (>= 1).
    pub fn build(geom: &ChannelSection, variant: ChannelVariant, level: u32, opts: &ChannelMeshOpts) -> Result<Self> {
        geom.validate("channel")?;
        let corner = opts.sequence == MeshSequence::Corner;
        let lmin = if corner { 0 } else { 1 };
        if level < lmin || level > 8 {
            return Err(VelumError::case(
                "mesh.level",
                format!("must be between {lmin} and 8 for mesh.sequence = \"{}\" (got {level})", opts.sequence.name()),
            ));
        }
        // element count of a block at this level: n 2^(level - 1)
        let cnt = |name: &str, n: usize| -> Result<usize> {
            if level == 0 {
                if !n.is_multiple_of(2) {
                    return Err(VelumError::case("mesh.level", format!("level 0 halves the level-1 counts: mesh {name} = {n} is odd")));
                }
                Ok(n / 2)
            } else {
                Ok(n << (level - 1))
            }
        };
        let (len, hc, xc, y0) = (geom.length, geom.height, geom.splitter, geom.y0);
        let xt = xc + geom.plate;
        let hth = match variant {
            ChannelVariant::Slit => 0.0,
            ChannelVariant::Thick => {
                if geom.thickness <= 0.0 {
                    return Err(VelumError::case("channel.thickness", "the THICK mesh needs a thickness > 0"));
                }
                geom.thickness
            }
        };
        let (yb, yt) = (y0 - 0.5 * hth, y0 + 0.5 * hth);
        let xd = xt + opts.wake_length;
        if !(opts.wake_length > 0.0 && xd < len) {
            return Err(VelumError::case(
                "channel.length",
                format!("the moving wake block [{xt}, {xd}] must end inside the channel (length {len})"),
            ));
        }
        for (name, n) in [
            ("n_splitter", opts.n_splitter),
            ("n_plate", opts.n_plate),
            ("n_wake", opts.n_wake),
            ("n_outlet", opts.n_outlet),
            ("n_side", opts.n_side),
            ("n_thickness", opts.n_thickness),
        ] {
            if n == 0 {
                return Err(VelumError::case(format!("mesh.{name}"), "must be at least 1"));
            }
        }
        let gx = opts.grading_x;
        let gy = opts.grading_y;
        if !(gx >= 1.0 && gy >= 1.0 && gx.is_finite() && gy.is_finite()) {
            return Err(VelumError::case("mesh.grading", "grading ratios must be >= 1"));
        }
        let cg = &opts.corner;
        if corner {
            for (name, e) in [
                ("tip", cg.tip),
                ("clamp", cg.clamp),
                ("splitter", cg.splitter),
                ("face", cg.face),
                ("wall", cg.wall),
                ("thickness", cg.thickness),
            ] {
                if !(e.power >= 1.0 && e.power <= 10.0 && e.radius >= 0.0 && e.radius.is_finite()) {
                    return Err(VelumError::case(
                        "mesh.sequence",
                        format!("corner grading `{name}`: power must be in [1, 10] and radius >= 0 (got {} and {})", e.power, e.radius),
                    ));
                }
            }
        }
        let (n_sp, n_pl, n_wk, n_ou, ns) = (
            cnt("n_splitter", opts.n_splitter)?,
            cnt("n_plate", opts.n_plate)?,
            cnt("n_wake", opts.n_wake)?,
            cnt("n_outlet", opts.n_outlet)?,
            cnt("n_side", opts.n_side)?,
        );
        // x stations
        let plate_x = match &opts.plate_x_stations {
            Some(s) => {
                check_stations("plate_x_stations", s, xc, xt)?;
                s.clone()
            }
            None if corner => power_graded(xc, xt, n_pl, cg.clamp, cg.tip),
            None => graded(xc, xt, n_pl, gx, Fine::Both),
        };
        // beam element edges (SLIT): the plate stations, except in the corner
        // sequence, where the power-law stations near the tip would give beam
        // elements so short that EI/le^3 swamps the LU; there the beam has n
        // uniform elements (its control points need not be beam nodes)
        let beam_xi: Vec<f64> = if corner && opts.plate_x_stations.is_none() {
            (0..=n_pl).map(|i| (xt - xc) * i as f64 / n_pl as f64).collect()
        } else {
            plate_x.iter().map(|x| x - xc).collect()
        };
        let plate_y = match variant {
            ChannelVariant::Slit => vec![y0],
            ChannelVariant::Thick => match &opts.plate_y_stations {
                Some(s) => {
                    check_stations("plate_y_stations", s, yb, yt)?;
                    s.clone()
                }
                None if corner => power_graded(yb, yt, cnt("n_thickness", opts.n_thickness)?, cg.thickness, cg.thickness),
                None => graded(yb, yt, cnt("n_thickness", opts.n_thickness)?, 1.0, Fine::Both),
            },
        };
        let mut xs = if corner { power_graded(0.0, xc, n_sp, PowerEnd::NONE, cg.splitter) } else { graded(0.0, xc, n_sp, gx, Fine::End) };
        xs.extend_from_slice(&plate_x[1..]);
        let i_tip_e = xs.len() - 1;
        let wake = if corner { power_graded(xt, xd, n_wk, cg.tip, PowerEnd::NONE) } else { graded(xt, xd, n_wk, gx, Fine::Start) };
        xs.extend_from_slice(&wake[1..]);
        let i_d_e = xs.len() - 1;
        let outl = if corner { exp_graded(xd, len, n_ou, 2.0) } else { graded(xd, len, n_ou, 2.0, Fine::Start) };
        xs.extend_from_slice(&outl[1..]);
        let i_c_e = n_sp;
        let mut ys = if corner { power_graded(0.0, yb, ns, cg.wall, cg.face) } else { graded(0.0, yb, ns, gy, Fine::Both) };
        if variant == ChannelVariant::Thick {
            ys.extend_from_slice(&plate_y[1..]);
        }
        let up = if corner { power_graded(yt, hc, ns, cg.face, cg.wall) } else { graded(yt, hc, ns, gy, Fine::Both) };
        ys.extend_from_slice(&up[1..]);
        let nt_e = plate_y.len() - 1; // 0 for the slit
        let nx = xs.len() - 1;
        let ny = ys.len() - 1;
        // node coordinates of the logical grid (with midpoints)
        let gxn: Vec<f64> = (0..=2 * nx).map(|i| if i % 2 == 0 { xs[i / 2] } else { 0.5 * (xs[i / 2] + xs[i / 2 + 1]) }).collect();
        let gyn: Vec<f64> = (0..=2 * ny).map(|j| if j % 2 == 0 { ys[j / 2] } else { 0.5 * (ys[j / 2] + ys[j / 2 + 1]) }).collect();
        let (ic, it, id) = (2 * i_c_e, 2 * i_tip_e, 2 * i_d_e);
        let jb = 2 * ns;
        let jt = 2 * (ns + nt_e);
        let (nxi, nyj) = (2 * nx + 1, 2 * ny + 1);
        let slit = variant == ChannelVariant::Slit;
        let in_solid = |i: usize, j: usize| !slit && i < it && j > jb && j < jt;
        let doubled = |i: usize, j: usize| slit && j == jb && i < it;
        // node ids: upper copy (or the node) and lower copy
        let mut id_up = vec![usize::MAX; nxi * nyj];
        let mut id_lo = vec![usize::MAX; nxi * nyj];
        let mut nodes = Vec::new();
        let mut grid = Vec::new();
        for j in 0..nyj {
            for i in 0..nxi {
                if in_solid(i, j) {
                    continue;
                }
                let k = j * nxi + i;
                id_up[k] = nodes.len();
                nodes.push([gxn[i], gyn[j]]);
                grid.push((i, j));
                if doubled(i, j) {
                    id_lo[k] = nodes.len();
                    nodes.push([gxn[i], gyn[j]]);
                    grid.push((i, j));
                } else {
                    id_lo[k] = id_up[k];
                }
            }
        }
        let mut elems = Vec::new();
        for ej in 0..ny {
            for ei in 0..nx {
                if !slit && ei < i_tip_e && ej >= ns && ej < ns + nt_e {
                    continue;
                }
                let below = ej < ns;
                let mut el = [0usize; 9];
                for b in 0..3 {
                    for a in 0..3 {
                        let (i, j) = (2 * ei + a, 2 * ej + b);
                        let k = j * nxi + i;
                        el[3 * b + a] = if below { id_lo[k] } else { id_up[k] };
                    }
                }
                elems.push(el);
            }
        }
        let fluid = FluidMesh::new(nodes, elems)?;
        let nn = fluid.n_nodes();
        let up_id = |i: usize, j: usize| id_up[j * nxi + i];
        let lo_id = |i: usize, j: usize| id_lo[j * nxi + i];
        // boundary sets
        let mut bnd: Vec<Vec<usize>> = vec![Vec::new(); BOUNDARIES.len()];
        let bi = |b: Boundary| BOUNDARIES.iter().position(|&x| x == b).unwrap();
        for j in 0..=jb {
            bnd[bi(Boundary::InletLower)].push(lo_id(0, j));
        }
        for j in jt..nyj {
            bnd[bi(Boundary::InletUpper)].push(up_id(0, j));
        }
        for i in 0..nxi {
            bnd[bi(Boundary::WallBottom)].push(up_id(i, 0));
            bnd[bi(Boundary::WallTop)].push(up_id(i, nyj - 1));
        }
        for i in 0..=ic {
            bnd[bi(Boundary::SplitterLower)].push(lo_id(i, jb));
            bnd[bi(Boundary::SplitterUpper)].push(up_id(i, jt));
        }
        for i in ic..=it {
            bnd[bi(Boundary::PlateLower)].push(lo_id(i, jb));
            bnd[bi(Boundary::PlateUpper)].push(up_id(i, jt));
        }
        for j in jb..=jt {
            bnd[bi(Boundary::PlateTip)].push(up_id(it, j));
        }
        for j in 0..nyj {
            bnd[bi(Boundary::Outlet)].push(up_id(nxi - 1, j));
        }
        // control points
        let mut controls = Vec::new();
        let mut node_control = vec![usize::MAX; nn];
        let mut ctrl_at = vec![usize::MAX; nxi * nyj];
        let mut add_ctrl = |i: usize, j: usize, face: PlateFace, controls: &mut Vec<ControlPoint>, node_control: &mut Vec<usize>| {
            let k = controls.len();
            let r = [gxn[i], gyn[j]];
            controls.push(ControlPoint { reference: r, lagrangian: [r[0] - xc, r[1] - y0], face, on_tip: i == it, at_clamp: i == ic });
            node_control[up_id(i, j)] = k;
            node_control[lo_id(i, j)] = k;
            ctrl_at[j * nxi + i] = k;
        };
        if slit {
            for i in ic..=it {
                add_ctrl(i, jb, PlateFace::Slit, &mut controls, &mut node_control);
            }
        } else {
            for i in ic..=it {
                add_ctrl(i, jb, PlateFace::Bottom, &mut controls, &mut node_control);
            }
            for j in jb + 1..jt {
                add_ctrl(it, j, PlateFace::Tip, &mut controls, &mut node_control);
            }
            for i in ic..=it {
                add_ctrl(i, jt, PlateFace::Top, &mut controls, &mut node_control);
            }
        }
        let ctrl = |i: usize, j: usize| ctrl_at[j * nxi + i];
        // node update of the plate block (region B) at grid (i, j), i in [ic, it]
        let lean = |i: usize| opts.column_lean * ((gxn[i] - xc) / (xt - xc)).max(0.0).powi(LEAN_POWER);
        let plate_expr = |i: usize, j: usize| -> Affine {
            if j <= jb {
                if j == jb {
                    return Affine::control(ctrl(i, jb));
                }
                let s = (gyn[jb] - gyn[j]) / gyn[jb];
                Affine::control(ctrl(i, jb)).blend(s, [gxn[i] - lean(i), 0.0])
            } else if j >= jt {
                if j == jt {
                    return Affine::control(ctrl(i, jt));
                }
                let s = (gyn[j] - gyn[jt]) / (hc - gyn[jt]);
                Affine::control(ctrl(i, jt)).blend(s, [gxn[i] - lean(i), hc])
            } else {
                // THICK tip face interior
                Affine::control(ctrl(i, j))
            }
        };
        let mut exprs: Vec<Affine> = Vec::with_capacity(nn);
        for n in 0..nn {
            let (i, j) = grid[n];
            let r = fluid.nodes[n];
            let e = if i < ic || i >= id {
                Affine::constant(r)
            } else if i <= it {
                plate_expr(i, j)
            } else {
                let eta = (gxn[i] - xt) / (xd - xt);
                plate_expr(it, j).blend(eta, [xd, gyn[j]])
            };
            exprs.push(e);
        }
        let update = NodeUpdate::new(&exprs, node_control);
        let solid_x = split_stations(&plate_x, opts.solid_split[0]);
        let solid_y = split_stations(&plate_y, opts.solid_split[1]);
        let mut mesh = ChannelMesh {
            variant,
            level,
            geom: ChannelGeom { length: len, height: hc, x_clamp: xc, x_tip: xt, y0, y_bottom_face: yb, y_top_face: yt, x_wake: xd },
            fluid,
            xs,
            ys,
            plate_x,
            plate_y,
            beam_xi,
            solid_x,
            solid_y,
            boundaries: bnd,
            controls,
            update,
            grid,
        };
        // reference positions of the moving block: the node update at the
        // reference controls (the leaning columns); plate nodes are unchanged
        let p0 = mesh.reference_controls();
        let x0 = mesh.positions(&p0);
        for (n, x) in x0.into_iter().enumerate() {
            if let Some(c) = mesh.node_control(n) {
                if mesh.controls[c].reference != x {
                    return Err(VelumError::solver("channel mesh", format!("node update moves plate node {n}")));
                }
            }
            mesh.fluid.nodes[n] = x;
        }
        let st = mesh.fluid.min_jacobian(&mesh.fluid.nodes);
        if !(st.min_det > 0.0) {
            return Err(VelumError::case("mesh.column_lean", format!("reference mesh has an inverted element ({})", st.element)));
        }
        Ok(mesh)
    }

    /// Mesh from the case's `[channel]` (SLIT if thickness = 0) at `level`.
    pub(crate) fn from_section(sec: &ChannelSection, level: u32, opts: &ChannelMeshOpts) -> Result<Self> {
        Self::build(sec, ChannelVariant::from_thickness(sec.thickness), level, opts)
    }

    /// Plate x-stations: element edges along the plate, absolute x from x_c to x_t.
    pub fn plate_x_stations(&self) -> &[f64] {
        &self.plate_x
    }
    /// The beam's element edges as Lagrangian coordinates xi (0 at the clamp):
    /// the plate stations xi = x - x_c in the uniform sequence (or with
    /// explicit `plate_x_stations`), n_plate 2^(l-1) uniform elements in the
    /// corner sequence (the fluid's plate nodes are then control points inside
    /// beam elements, placed by Hermite interpolation).
    pub fn plate_xi_stations(&self) -> Vec<f64> {
        self.beam_xi.clone()
    }
    /// y-stations across the plate thickness (absolute y from y_b to y_t; [y0] for SLIT).
    pub fn plate_y_stations(&self) -> &[f64] {
        &self.plate_y
    }
    /// THICK: element edges of the 2-d solid along x: every fluid plate element
    /// split into `solid_split[0]` equal parts (its nodes include every fluid plate node).
    pub fn solid_x_stations(&self) -> &[f64] {
        &self.solid_x
    }
    /// THICK: element edges of the 2-d solid across the thickness (`solid_split[1]`).
    pub fn solid_y_stations(&self) -> &[f64] {
        &self.solid_y
    }

    /// Nodes of a labelled boundary.
    pub fn boundary(&self, b: Boundary) -> &[usize] {
        &self.boundaries[BOUNDARIES.iter().position(|&x| x == b).unwrap_or(0)]
    }
    /// Control points of the node update.
    pub fn control_points(&self) -> &[ControlPoint] {
        &self.controls
    }
    /// Control point at a reference position (within tol).
    pub fn find_control(&self, r: [f64; 2], tol: f64) -> Option<usize> {
        self.controls.iter().position(|c| (c.reference[0] - r[0]).abs() <= tol && (c.reference[1] - r[1]).abs() <= tol)
    }
    /// Logical grid index (I, J) of node n (node columns I = 0..=2 nx, rows J = 0..=2 ny).
    pub(crate) fn grid_index(&self, n: usize) -> (usize, usize) {
        self.grid[n]
    }
    /// Number of elements of the logical grid in x and y.
    pub fn grid_size(&self) -> (usize, usize) {
        (self.xs.len() - 1, self.ys.len() - 1)
    }

    /// Control positions of a plate whose centreline (Kirchhoff: sections stay
    /// normal) is given by `shape(xi) -> (R(xi), dR/dxi)`; face points at
    /// Lagrangian (xi, eta) go to R + eta N with N the unit normal (-R'_y, R'_x)/|R'|.
    pub fn controls_for_centreline(&self, shape: impl Fn(f64) -> ([f64; 2], [f64; 2])) -> Vec<[f64; 2]> {
        self.controls
            .iter()
            .map(|c| {
                let (r, d) = shape(c.lagrangian[0]);
                let nd = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-300);
                let nrm = [-d[1] / nd, d[0] / nd];
                let eta = c.lagrangian[1];
                [r[0] + eta * nrm[0], r[1] + eta * nrm[1]]
            })
            .collect()
    }
}

impl MovingMesh for ChannelMesh {
    fn node_update(&self) -> &NodeUpdate {
        &self.update
    }
    fn reference_controls(&self) -> Vec<[f64; 2]> {
        self.controls.iter().map(|c| c.reference).collect()
    }
}

/// Every interval of `s` split into r equal parts (r >= 1). The midpoint of
/// an interval is a node of the split one for any r (a station for even r,
/// the midpoint of the middle part for odd r).
fn split_stations(s: &[f64], r: usize) -> Vec<f64> {
    let r = r.max(1);
    let mut v = Vec::with_capacity(r * s.len());
    for w in s.windows(2) {
        for k in 0..r {
            v.push(w[0] + (w[1] - w[0]) * k as f64 / r as f64);
        }
    }
    if let Some(&l) = s.last() {
        v.push(l);
    }
    v
}

fn check_stations(name: &str, s: &[f64], a: f64, b: f64) -> Result<()> {
    if s.len() < 2 {
        return Err(VelumError::case(format!("mesh.{name}"), "needs at least two stations"));
    }
    if (s[0] - a).abs() > 1e-12 || (s[s.len() - 1] - b).abs() > 1e-12 {
        return Err(VelumError::case(format!("mesh.{name}"), format!("must run from {a} to {b} (got {} .. {})", s[0], s[s.len() - 1])));
    }
    if s.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(VelumError::case(format!("mesh.{name}"), "must be strictly increasing"));
    }
    Ok(())
}

/// A prescribed cantilever-like plate shape for tests and figures: the
/// centreline, parameterised by arc length xi in [0, l], has transverse
/// displacement w(xi) = a xi^2 + b xi^3 with w(l) = `tip_deflection` and
/// dw/dxi(l) = sin(`tip_rotation`), and is inextensible:
/// R(xi) = (x_c + int_0^xi sqrt(1 - w'^2), y0 + w(xi)). Needs |w'| < 1.
#[derive(Debug, Clone, Copy)]
pub struct CantileverShape {
    pub x_clamp: f64,
    pub y0: f64,
    pub length: f64,
    pub a: f64,
    pub b: f64,
}

impl CantileverShape {
    pub fn new(x_clamp: f64, y0: f64, length: f64, tip_deflection: f64, tip_rotation: f64) -> Result<Self> {
        let l = length;
        let (d, t) = (tip_deflection, tip_rotation.sin());
        // a l^2 + b l^3 = d ; 2 a l + 3 b l^2 = t
        let b = (t * l - 2.0 * d) / (l * l * l);
        let a = (d - b * l * l * l) / (l * l);
        let sh = CantileverShape { x_clamp, y0, length, a, b };
        for i in 0..=200 {
            let x = l * i as f64 / 200.0;
            if sh.slope(x).abs() >= 0.999 {
                return Err(VelumError::case(
                    "shape",
                    format!("tip deflection {d} with rotation {tip_rotation} needs |w'| >= 1 (not inextensible)"),
                ));
            }
        }
        Ok(sh)
    }
    fn slope(&self, xi: f64) -> f64 {
        2.0 * self.a * xi + 3.0 * self.b * xi * xi
    }
    /// (R(xi), dR/dxi).
    pub fn eval(&self, xi: f64) -> ([f64; 2], [f64; 2]) {
        let (gx, gw) = gauss_legendre(8);
        let mut x = 0.0;
        for (s, w) in gx.iter().zip(&gw) {
            let z = 0.5 * xi * (s + 1.0);
            let wp = self.slope(z);
            x += 0.5 * xi * w * (1.0 - wp * wp).sqrt();
        }
        let wp = self.slope(xi);
        ([self.x_clamp + x, self.y0 + self.a * xi * xi + self.b * xi * xi * xi], [(1.0 - wp * wp).sqrt(), wp])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graded_two_sided_is_symmetric() {
        let x = graded(0.0, 1.0, 5, 3.0, Fine::Both);
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        assert!((h[0] - h[4]).abs() < 1e-14 && (h[2] / h[0] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn power_map_is_c1_monotone_and_power_law_at_the_ends() {
        let m = PowerMap::new(1.2, 2.8, PowerEnd::new(2.0, 0.4), PowerEnd::new(3.0, 0.4));
        let x = m.edges(64);
        assert!(x.windows(2).all(|w| w[1] > w[0]) && x[0] == 1.2 && x[64] == 2.8);
        // slopes match at the core edges (C1)
        let d = |t: f64| (m.x(t + 1e-7) - m.x(t - 1e-7)) / 2e-7;
        assert!((d(m.ta) - m.k).abs() < 1e-5 * m.k && (d(1.0 - m.tb) - m.k).abs() < 1e-5 * m.k);
        // first / last element shrink by 2^p per doubling
        let y = m.edges(128);
        assert!(((x[1] - x[0]) / (y[1] - y[0]) - 4.0).abs() < 1e-9);
        assert!(((x[64] - x[63]) / (y[128] - y[127]) - 8.0).abs() < 1e-9);
        // no refinement = uniform
        let u = power_graded(0.0, 1.0, 4, PowerEnd::NONE, PowerEnd::new(1.0, 0.3));
        assert!(u.iter().enumerate().all(|(i, &v)| (v - 0.25 * i as f64).abs() < 1e-15));
    }

    #[test]
    fn uniform_sequence_keeps_the_old_stations() {
        let g = ChannelSection::default();
        let m = ChannelMesh::build(&g, ChannelVariant::Thick, 2, &ChannelMeshOpts::uniform()).unwrap();
        let xc = g.splitter;
        assert_eq!(m.plate_x_stations(), &graded(xc, xc + g.plate, 20, 3.0, Fine::Both)[..]);
        assert_eq!(m.solid_x_stations(), m.plate_x_stations());
        assert_eq!(m.fluid.n_elems(), (12 + 20 + 16 + 12) * (10 + 4 + 10) - 32 * 4);
    }

    #[test]
    fn slit_and_thick_basic_counts() {
        let g = ChannelSection::default();
        let o = ChannelMeshOpts::uniform();
        let t = ChannelMesh::build(&g, ChannelVariant::Thick, 1, &o).unwrap();
        let s = ChannelMesh::build(&g, ChannelVariant::Slit, 1, &o).unwrap();
        // slit: the doubled row adds (2 (n_splitter + n_plate)) nodes
        let (nx, ny) = s.grid_size();
        assert_eq!(s.fluid.n_nodes(), (2 * nx + 1) * (2 * ny + 1) + 2 * (6 + 10));
        assert_eq!(s.fluid.n_elems(), nx * ny);
        let (nxt, nyt) = t.grid_size();
        assert_eq!(t.fluid.n_elems(), nxt * nyt - 16 * 2);
        assert_eq!(t.plate_x_stations().len(), 11);
        assert_eq!(t.plate_y_stations().len(), 3);
        assert_eq!(t.control_points().len(), 2 * 21 + 3);
        assert_eq!(s.control_points().len(), 21);
    }
}
