//! Block-structured nine-node mesh of the Turek-Hron (2006) FSI benchmark:
//! a rigid cylinder in a channel with an elastic flag attached behind it,
//! and the matching Q9 mesh of the flag.
//!
//! Geometry (lengths on the cylinder diameter D; [`TurekHronGeometry::benchmark`]):
//! channel [0, L] x [0, H] = [0, 25] x [0, 4.1]; cylinder centre C = (2, 2),
//! radius r = 0.5; flag of thickness h = 0.2 centred on y = 2, from the arc
//! (its left face is the circle, x_a = 2 + sqrt(r^2 - h^2/4) = 2.4899 at its
//! corners) to the tip x_t = 6 (length 3.5 from x = 2.5); point A = (6, 2) is
//! the midpoint of the tip face. The fluid domain is the channel minus the
//! disc minus the flag.
//!
//! Blocks (each a tensor product of Q9 elements; opposite sides share one
//! parameter distribution; element counts at level 1 in [`TurekHronMeshOpts`],
//! level l multiplies every count by 2^(l-1)). The box [0, x_b] x [0, H],
//! x_b = 2 C_x = 4, holds an O-grid around the cylinder: straight spokes run
//! along the rays from the arc to the box corners (angles 46.4, 133.6, 225,
//! 315 degrees); blocks W (inlet), N (top wall), S (bottom wall) lie between
//! the arc and the box sides; NE and SE between the arc, the flag face from
//! its root to x_b, the spoke and the box side x = x_b (above / below the
//! flag). Downstream: FA / FB above / below the flag for x in [x_b, x_t]; the
//! moving wake WA / WT / WB for x in [x_t, x_w] (x_w = x_t + `wake_length`)
//! above the flag, behind its tip face, below it; the rigid outlet blocks
//! OA / OT / OB for x in [x_w, L]. Rows (y): below [0, y_b], flag thickness
//! [y_b, y_t], above [y_t, H], graded towards the flag faces (Q2 holds the
//! parabolic wall profile exactly, the walls need no refinement); the
//! flag x-stations are graded towards its root (= radially towards the
//! cylinder, since the spokes carry the same distribution) on [x_a, x_b] and
//! towards the tip on [x_b, x_t]; the wake towards the tip. The arc edges are
//! curved: every edge node, midside nodes included, lies on the circle (angle
//! linear in the edge parameter), and the element-centre nodes follow from
//! the blend below, so the isoparametric Q9 edges interpolate the circle.
//!
//! Two level sequences ([`TurekHronMeshOpts::sequence`], case field
//! `mesh.sequence`, [`TurekHronMeshOpts::stations`]):
//!
//! * `Uniform` (the old one, `TurekHronMeshOpts::default()`): geometric
//!   grading with fixed ratios (largest / smallest element, `grading_*`) per
//!   block, recomputed for every element count, so the levels are not nested
//!   and the smallest element is proportional to h: near the flag's tip
//!   corners (fluid angle 270 degrees, Stokes velocity ~ r^lambda, lambda =
//!   0.5445) and its clamped root corners (solid angle 78.5 degrees) the
//!   errors fall at about first order.
//! * `Corner` ([`TurekHronMeshOpts::corner`]): every distribution is a fixed
//!   map x(t) of the uniform parameter t = i/n (`mesh::grading::PowerMap`:
//!   x = end +- rho (t/t0)^p in a core of radius rho at a refined end, a C1
//!   uniform middle; [`ThCornerGrading`]): p = 3 within 0.5 D of the tip along
//!   the flag and the wake, p = 2 within 0.5 D of the root along the flag
//!   (and the spokes, from the cylinder), p = 3 within 0.15 D of the flag
//!   faces across the rows (the NE / SE arcs towards the root corners), p = 3
//!   towards both faces across the thickness; the outlet x_w + (L - x_w)(3^t -
//!   1)/2. Level l+1 splits every element of level l in two in each
//!   direction (element vertices nested, h halving exactly), and elements at
//!   distance r from a refined corner are h r^(1 - 1/p): the corner errors
//!   O(h^(2 min(p lambda, 2))) give the observed order ~3 of the steady FSI1
//!   quantities (docs/turek_hron.md). Level-1 counts as `Uniform` but 2
//!   elements across the flag.
//!
//! The blocks are built by `mesh::blocks`: every node is the transfinite
//! (Coons) blend of its block's four sides, kept affine in the control points
//! P_k (the flag's interface nodes: top, tip and bottom faces), so the node
//! update x_n = c_n + sum_k w_nk P_k is exact and affine as in `mesh::channel`.
//! A side here is a fixed curve (walls, inlet, outlet, spokes, arcs), a flag
//! face (its nodes are control points), or an interior straight segment
//! between two corners at least one of which is a flag node. Nodes with no
//! weights (blocks W, N, S and the outlet blocks, the cylinder, walls, inlet,
//! outlet) are fixed; the reference mesh is the update at the reference
//! controls.
//!
//! The flag mesh is the same blend on one block: bottom/top faces y = y_b,
//! y_t with the flag x-stations, tip face x = x_t with the thickness stations
//! and the left face on the circle, so X = x + (1 - s)(x_arc(y) - x_a),
//! s = (x - x_a)/(x_t - x_a), y unchanged (curved isoparametric reference
//! elements; the fluid's flag faces are the solid's face nodes, shared
//! exactly). It is returned as a [`PlateMesh`] (node numbering, faces and
//! raw-dof layout of `mesh::plate`) whose `nodes` carry these curved
//! reference positions; its stations are those of the straight faces and its
//! `locate` is only exact away from the curved first column.

#![warn(missing_docs)]

use crate::error::{Result, VelumError};
use crate::mesh::blocks::{node_fractions, Builder, Side};
use crate::mesh::channel::{exp_graded, graded, power_graded, Fine, FluidMesh, JacobianStats, MeshSequence, PowerEnd};
use crate::mesh::node_update::{MovingMesh, NodeUpdate};
use crate::mesh::plate::PlateMesh;

/// The fluid mesh's blocks (built by `mesh::blocks`).
pub use crate::mesh::blocks::BlockInfo;

/// Benchmark geometry, in the length unit of the model (D = 0.1 m for velum).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TurekHronGeometry {
    /// Channel length L.
    pub length: f64,
    /// Channel height H.
    pub height: f64,
    /// Cylinder centre C.
    pub centre: [f64; 2],
    /// Cylinder radius r.
    pub radius: f64,
    /// Flag length from the rightmost point of the cylinder (x_c + r) to the tip.
    pub flag_length: f64,
    /// Flag thickness h.
    pub flag_thickness: f64,
}

impl TurekHronGeometry {
    /// Turek & Hron (2006) in units of D = 0.1 m: channel 2.5 m x 0.41 m,
    /// cylinder centre (0.2, 0.2) m, radius 0.05 m, flag 0.35 m x 0.02 m.
    pub fn benchmark() -> Self {
        TurekHronGeometry { length: 25.0, height: 4.1, centre: [2.0, 2.0], radius: 0.5, flag_length: 3.5, flag_thickness: 0.2 }
    }
    /// x of the tip face.
    pub fn x_tip(&self) -> f64 {
        self.centre[0] + self.radius + self.flag_length
    }
    /// y of the flag's bottom face.
    pub fn y_bottom_face(&self) -> f64 {
        self.centre[1] - 0.5 * self.flag_thickness
    }
    /// y of the flag's top face.
    pub fn y_top_face(&self) -> f64 {
        self.centre[1] + 0.5 * self.flag_thickness
    }
    /// Angle of the flag's root corners on the circle, asin(h / (2 r)).
    pub(crate) fn theta_attach(&self) -> f64 {
        (0.5 * self.flag_thickness / self.radius).asin()
    }
    /// x of the flag's root corners (on the circle).
    pub fn x_attach(&self) -> f64 {
        self.centre[0] + (self.radius * self.radius - 0.25 * self.flag_thickness * self.flag_thickness).sqrt()
    }
    /// x of the circle at height y (right half).
    pub(crate) fn x_arc(&self, y: f64) -> f64 {
        self.centre[0] + (self.radius * self.radius - (y - self.centre[1]).powi(2)).max(0.0).sqrt()
    }
    /// Right side of the box holding the O-grid, x_b = 2 x_c (the box is symmetric about the centre).
    pub(crate) fn x_box(&self) -> f64 {
        2.0 * self.centre[0]
    }
    /// Point A: midpoint of the tip face.
    pub fn point_a(&self) -> [f64; 2] {
        [self.x_tip(), self.centre[1]]
    }
    /// Exact area of the fluid domain: L H - pi r^2 - (area of the flag outside the disc).
    pub fn fluid_area(&self) -> f64 {
        let (r, a) = (self.radius, 0.5 * self.flag_thickness);
        let cap = a * (r * r - a * a).sqrt() + r * r * (a / r).asin(); // int_{-a}^{a} sqrt(r^2 - s^2) ds
        let flag_outside = (self.x_tip() - self.centre[0]) * self.flag_thickness - cap;
        self.length * self.height - std::f64::consts::PI * r * r - flag_outside
    }
    /// Exact area of the flag (reference configuration).
    pub fn flag_area(&self) -> f64 {
        let (r, a) = (self.radius, 0.5 * self.flag_thickness);
        let cap = a * (r * r - a * a).sqrt() + r * r * (a / r).asin();
        (self.x_tip() - self.centre[0]) * self.flag_thickness - cap
    }
    /// Check the layout the block mesh assumes.
    pub fn validate(&self) -> Result<()> {
        let g = self;
        let all = [g.length, g.height, g.centre[0], g.centre[1], g.radius, g.flag_length, g.flag_thickness];
        if all.iter().any(|v| !v.is_finite()) {
            return Err(VelumError::case("turek_hron.geometry", "every length must be finite"));
        }
        if !(g.radius > 0.0 && g.flag_thickness > 0.0 && g.flag_length > 0.0) {
            return Err(VelumError::case("turek_hron.geometry", "radius, flag length and thickness must be positive"));
        }
        if !(g.flag_thickness < g.radius) {
            return Err(VelumError::case("turek_hron.geometry", "the flag must be thinner than the cylinder radius"));
        }
        if !(g.centre[1] - g.radius > 0.0 && g.centre[1] + g.radius < g.height) {
            return Err(VelumError::case("turek_hron.geometry", "the cylinder must lie inside the channel"));
        }
        if !(g.centre[0] > g.radius) {
            return Err(VelumError::case("turek_hron.geometry", "the cylinder must lie downstream of the inlet"));
        }
        if !(g.x_box() > g.centre[0] + g.radius && g.x_box() < g.x_tip()) {
            return Err(VelumError::case("turek_hron.geometry", format!("the O-grid box side x = {} must cut the flag", g.x_box())));
        }
        if !(g.x_tip() < g.length) {
            return Err(VelumError::case("turek_hron.geometry", "the flag tip must lie inside the channel"));
        }
        Ok(())
    }
}

/// Element counts (at level 1) and grading ratios (largest / smallest element).
#[derive(Debug, Clone, serde::Serialize)]
pub struct TurekHronMeshOpts {
    /// Block W: along the arc (133.6 .. 225 degrees) and the inlet.
    pub n_inlet: usize,
    /// Block N: along the arc (46.4 .. 133.6 degrees) and the top wall over the box.
    pub n_top: usize,
    /// Block S: along the arc (225 .. 315 degrees) and the bottom wall over the box.
    pub n_bottom: usize,
    /// Spokes, and the flag from its root to the box side x_b (graded towards the root).
    pub n_radial: usize,
    /// The flag from x_b to the tip (graded towards the tip).
    pub n_flag: usize,
    /// Rows above the flag (y_t .. H) and the arc of block NE.
    pub n_above: usize,
    /// Rows below the flag (0 .. y_b) and the arc of block SE.
    pub n_below: usize,
    /// Across the flag thickness (tip face, wake behind the tip).
    pub n_thickness: usize,
    /// Moving wake x_t .. x_w (graded towards the tip).
    pub n_wake: usize,
    /// Rigid outlet blocks x_w .. L (graded towards x_w).
    pub n_outlet: usize,
    /// x_w - x_t.
    pub wake_length: f64,
    /// Grading of the flag's root part [x_a, x_b] (and the spokes), towards the root.
    pub grading_radial: f64,
    /// Grading of the flag's tip part [x_b, x_t], towards the tip.
    pub grading_flag: f64,
    /// Rows above and below the flag, towards the flag face.
    pub grading_rows: f64,
    /// Grading of the moving wake, towards the tip.
    pub grading_wake: f64,
    /// Grading of the outlet blocks, towards x_w.
    pub grading_outlet: f64,
    /// Across the flag thickness, towards both faces (used from 3 elements on).
    pub grading_thickness: f64,
    /// Level sequence: the fixed geometric ratios above (`Uniform`, the old
    /// one) or the level-independent power-law maps of `corner` (`Corner`,
    /// nested levels); case field `mesh.sequence`.
    pub sequence: MeshSequence,
    /// Power-law ends of the `Corner` sequence (the `grading_*` ratios are then unused).
    pub corner: ThCornerGrading,
}

/// Power-law ends of the `Corner` sequence (radii in D; [`PowerEnd`],
/// `mesh::grading::PowerMap`): every distribution is the map x(t) of the
/// uniform parameter t = i/n, fixed in the block, so the stations of level l
/// are among those of level l + 1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ThCornerGrading {
    /// Flag x from its root corners on [x_a, x_b] (and the spokes from the cylinder).
    pub root: PowerEnd,
    /// Flag x towards its tip corners on [x_b, x_t].
    pub tip: PowerEnd,
    /// Wake x from the tip on [x_t, x_w].
    pub wake: PowerEnd,
    /// Rows below / above the flag towards its faces (and the NE / SE arcs towards the root corners).
    pub face: PowerEnd,
    /// Across the flag towards both faces (radius clipped to each half).
    pub thickness: PowerEnd,
    /// Outlet [x_w, L]: x = x_w + (L - x_w)(r^t - 1)/(r - 1), sizes growing by r to the outlet.
    pub outlet_ratio: f64,
}

impl Default for ThCornerGrading {
    /// See [`TurekHronMeshOpts::corner`].
    fn default() -> Self {
        ThCornerGrading {
            root: PowerEnd::new(2.0, 0.5),
            tip: PowerEnd::new(3.0, 0.5),
            wake: PowerEnd::new(3.0, 0.5),
            face: PowerEnd::new(3.0, 0.15),
            thickness: PowerEnd::new(3.0, 0.1),
            outlet_ratio: 3.0,
        }
    }
}

impl Default for TurekHronMeshOpts {
    fn default() -> Self {
        TurekHronMeshOpts {
            n_inlet: 4,
            n_top: 4,
            n_bottom: 4,
            n_radial: 4,
            n_flag: 4,
            n_above: 4,
            n_below: 4,
            n_thickness: 1,
            n_wake: 6,
            n_outlet: 6,
            wake_length: 4.0,
            grading_radial: 4.0,
            grading_flag: 4.0,
            grading_rows: 4.0,
            grading_wake: 6.0,
            grading_outlet: 3.0,
            grading_thickness: 2.0,
            sequence: MeshSequence::Uniform,
            corner: ThCornerGrading::default(),
        }
    }
}

impl TurekHronMeshOpts {
    /// The old sequence (`mesh.sequence = "uniform"`): geometric grading with
    /// the fixed ratios, level l multiplying the counts by 2^(l-1); the same as
    /// `default()`.
    pub fn uniform() -> Self {
        Self::default()
    }
    /// The corner sequence (`mesh.sequence = "corner"`): power-law maps
    /// towards the flag's four corners ([`ThCornerGrading::default`]), nested levels.
    pub fn corner() -> Self {
        TurekHronMeshOpts { n_thickness: 2, sequence: MeshSequence::Corner, ..Self::default() }
    }
    /// The options of a sequence.
    pub fn for_sequence(sequence: MeshSequence) -> Self {
        match sequence {
            MeshSequence::Uniform => Self::uniform(),
            MeshSequence::Corner => Self::corner(),
        }
    }

    /// Element edges of every parameter distribution of the mesh at `level`
    /// (absolute coordinates; inlet / top / bottom on [0, 1]).
    pub fn stations(&self, geom: &TurekHronGeometry, level: u32) -> Result<TurekHronStations> {
        geom.validate()?;
        self.validate()?;
        Ok(stations(geom, self, level_factor(level)?))
    }

    /// A very coarse mesh (about a hundred elements) for Jacobian checks.
    pub fn tiny() -> Self {
        TurekHronMeshOpts {
            n_inlet: 2,
            n_top: 2,
            n_bottom: 2,
            n_radial: 2,
            n_flag: 2,
            n_above: 2,
            n_below: 2,
            n_thickness: 1,
            n_wake: 2,
            n_outlet: 1,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<()> {
        let counts = [
            ("n_inlet", self.n_inlet),
            ("n_top", self.n_top),
            ("n_bottom", self.n_bottom),
            ("n_radial", self.n_radial),
            ("n_flag", self.n_flag),
            ("n_above", self.n_above),
            ("n_below", self.n_below),
            ("n_thickness", self.n_thickness),
            ("n_wake", self.n_wake),
            ("n_outlet", self.n_outlet),
        ];
        for (name, n) in counts {
            if n == 0 {
                return Err(VelumError::case(format!("mesh.{name}"), "must be at least 1"));
            }
        }
        let gr = [
            ("grading_radial", self.grading_radial),
            ("grading_flag", self.grading_flag),
            ("grading_rows", self.grading_rows),
            ("grading_wake", self.grading_wake),
            ("grading_outlet", self.grading_outlet),
            ("grading_thickness", self.grading_thickness),
        ];
        for (name, g) in gr {
            if !(g.is_finite() && (1.0..=1000.0).contains(&g)) {
                return Err(VelumError::case(format!("mesh.{name}"), format!("must be a ratio between 1 and 1000 (got {g})")));
            }
        }
        if !(self.wake_length.is_finite() && self.wake_length > 0.0) {
            return Err(VelumError::case("mesh.wake_length", "must be positive"));
        }
        let c = &self.corner;
        for (name, e) in [("root", c.root), ("tip", c.tip), ("wake", c.wake), ("face", c.face), ("thickness", c.thickness)] {
            if !(e.power >= 1.0 && e.power <= 10.0 && e.radius >= 0.0 && e.radius.is_finite()) {
                return Err(VelumError::case(
                    "mesh.sequence",
                    format!("corner grading `{name}`: power must be in [1, 10] and radius >= 0 (got {} and {})", e.power, e.radius),
                ));
            }
        }
        if !(c.outlet_ratio.is_finite() && (1.0..=1000.0).contains(&c.outlet_ratio)) {
            return Err(VelumError::case("mesh.sequence", format!("corner outlet ratio must lie in [1, 1000] (got {})", c.outlet_ratio)));
        }
        Ok(())
    }
}

/// Labelled boundary node sets of the fluid mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThBoundary {
    /// x = 0 (wall corners included).
    Inlet,
    /// y = 0.
    WallBottom,
    /// y = H.
    WallTop,
    /// The fluid part of the circle (the flag's root corners included).
    Cylinder,
    /// Flag faces (reference y = y_b, y_t; tip x = x_t; corners included).
    FlagBottom,
    /// The tip face x = x_t (corners included).
    FlagTip,
    /// The top face y = y_t (corners included).
    FlagTop,
    /// x = L.
    Outlet,
}

/// All boundary labels.
pub(crate) const TH_BOUNDARIES: [ThBoundary; 8] = [
    ThBoundary::Inlet,
    ThBoundary::WallBottom,
    ThBoundary::WallTop,
    ThBoundary::Cylinder,
    ThBoundary::FlagBottom,
    ThBoundary::FlagTip,
    ThBoundary::FlagTop,
    ThBoundary::Outlet,
];

/// Face of the flag a control point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlagFace {
    /// y = y_b, corners included.
    Bottom,
    /// x = x_t without its two corners.
    Tip,
    /// y = y_t, corners included.
    Top,
}

/// A flag interface node: fluid node, solid node and reference position.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct FlagControl {
    /// Reference position.
    pub reference: [f64; 2],
    /// The flag face it lies on.
    pub face: FlagFace,
    /// Node of the flag's [`PlateMesh`].
    pub solid_node: usize,
    /// Node of the fluid mesh.
    pub fluid_node: usize,
    /// On the clamped (arc) face: the flag's root corners.
    pub at_root: bool,
}

/// Element edges of the mesh's parameter distributions at one level.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TurekHronStations {
    /// Flag (and spokes) [x_a, x_b], from the root.
    pub x_root: Vec<f64>,
    /// Flag [x_b, x_t].
    pub x_tip: Vec<f64>,
    /// Across the flag [y_b, y_t].
    pub y: Vec<f64>,
    /// Rows below the flag [0, y_b].
    pub below: Vec<f64>,
    /// Rows above the flag [y_t, H].
    pub above: Vec<f64>,
    /// Moving wake [x_t, x_w].
    pub wake: Vec<f64>,
    /// Outlet [x_w, L].
    pub outlet: Vec<f64>,
    /// Blocks W, N, S along the arc (uniform, on [0, 1]).
    pub inlet: Vec<f64>,
    /// Block N along the arc (uniform, on [0, 1]).
    pub top: Vec<f64>,
    /// Block S along the arc (uniform, on [0, 1]).
    pub bottom: Vec<f64>,
}

fn stations(g: &TurekHronGeometry, o: &TurekHronMeshOpts, m: usize) -> TurekHronStations {
    let (xa, xb, xt, xw) = (g.x_attach(), g.x_box(), g.x_tip(), g.x_tip() + o.wake_length);
    let (yb, yt, h, l) = (g.y_bottom_face(), g.y_top_face(), g.height, g.length);
    let nt = o.n_thickness * m;
    let unit = |n: usize| (0..=n).map(|i| i as f64 / n as f64).collect::<Vec<_>>();
    let none = PowerEnd::NONE;
    let c = &o.corner;
    let (x_root, x_tip, y, below, above, wake, outlet) = match o.sequence {
        MeshSequence::Uniform => {
            let gt = if nt >= 3 { o.grading_thickness } else { 1.0 };
            (
                graded(xa, xb, o.n_radial * m, o.grading_radial, Fine::Start),
                graded(xb, xt, o.n_flag * m, o.grading_flag, Fine::End),
                graded(yb, yt, nt, gt, Fine::Both),
                graded(0.0, yb, o.n_below * m, o.grading_rows, Fine::End),
                graded(yt, h, o.n_above * m, o.grading_rows, Fine::Start),
                graded(xt, xw, o.n_wake * m, o.grading_wake, Fine::Start),
                graded(xw, l, o.n_outlet * m, o.grading_outlet, Fine::Start),
            )
        }
        MeshSequence::Corner => (
            power_graded(xa, xb, o.n_radial * m, c.root, none),
            power_graded(xb, xt, o.n_flag * m, none, c.tip),
            power_graded(yb, yt, nt, c.thickness, c.thickness),
            power_graded(0.0, yb, o.n_below * m, none, c.face),
            power_graded(yt, h, o.n_above * m, c.face, none),
            power_graded(xt, xw, o.n_wake * m, c.wake, none),
            exp_graded(xw, l, o.n_outlet * m, c.outlet_ratio),
        ),
    };
    TurekHronStations {
        x_root,
        x_tip,
        y,
        below,
        above,
        wake,
        outlet,
        inlet: unit(o.n_inlet * m),
        top: unit(o.n_top * m),
        bottom: unit(o.n_bottom * m),
    }
}

fn level_factor(level: u32) -> Result<usize> {
    if level == 0 || level > 8 {
        return Err(VelumError::case("mesh.level", format!("must be between 1 and 8 (got {level})")));
    }
    Ok(1usize << (level - 1))
}

/// The flag's Q9 mesh (curved left face on the circle) at `level`.
pub(crate) fn flag_mesh(geom: &TurekHronGeometry, level: u32, opts: &TurekHronMeshOpts) -> Result<PlateMesh> {
    geom.validate()?;
    opts.validate()?;
    let m = level_factor(level)?;
    let st = stations(geom, opts, m);
    let mut xs = st.x_root.clone();
    xs.extend_from_slice(&st.x_tip[1..]);
    let mut pm = PlateMesh::from_stations(&xs, &st.y)?;
    let (xa, xt) = (geom.x_attach(), geom.x_tip());
    for p in pm.nodes.iter_mut() {
        let s = (p[0] - xa) / (xt - xa);
        p[0] += (1.0 - s) * (geom.x_arc(p[1]) - xa);
    }
    Ok(pm)
}

/// The fluid mesh, the flag mesh, their shared interface and the node update.
#[derive(Debug, Clone)]
pub struct TurekHronMesh {
    /// The geometry it was built on.
    pub geom: TurekHronGeometry,
    /// Mesh level.
    pub level: u32,
    /// The options it was built with.
    pub opts: TurekHronMeshOpts,
    /// The fluid mesh (Q9, curved edges on the circle).
    pub fluid: FluidMesh,
    /// The flag's Q9 mesh.
    pub flag: PlateMesh,
    /// The fluid mesh's blocks.
    pub blocks: Vec<BlockInfo>,
    controls: Vec<FlagControl>,
    update: NodeUpdate,
    boundaries: Vec<Vec<usize>>,
    point_a: usize,
}

impl TurekHronMesh {
    /// The benchmark geometry with the default options at `level`.
    pub fn benchmark(level: u32) -> Result<Self> {
        Self::build(&TurekHronGeometry::benchmark(), level, &TurekHronMeshOpts::default())
    }

    /// Build the meshes on `geom` at refinement `level` (1 ..= 8).
    pub fn build(geom: &TurekHronGeometry, level: u32, opts: &TurekHronMeshOpts) -> Result<Self> {
        let g = *geom;
        let flag = flag_mesh(&g, level, opts)?;
        let m = level_factor(level)?;
        let st = stations(&g, opts, m);
        let (ncol, nrow) = flag.grid();
        let nr = st.x_root.len() - 1; // root-part elements
                                      // control points: bottom face, tip face interior, top face
        let mut controls = Vec::new();
        for c in 0..ncol {
            controls.push((flag.node(c, 0), FlagFace::Bottom, c == 0));
        }
        for r in 1..nrow - 1 {
            controls.push((flag.node(ncol - 1, r), FlagFace::Tip, false));
        }
        for c in 0..ncol {
            controls.push((flag.node(c, nrow - 1), FlagFace::Top, c == 0));
        }
        let refc: Vec<[f64; 2]> = controls.iter().map(|c| flag.coords(c.0)).collect();
        let bottom_ctrl = |c: usize| c;
        let tip_ctrl = |r: usize| {
            if r == 0 {
                ncol - 1
            } else if r == nrow - 1 {
                ncol + nrow - 2 + ncol - 1
            } else {
                ncol + r - 1
            }
        };
        let top_ctrl = |c: usize| ncol + nrow - 2 + c;
        let mut b = Builder::new("turek-hron mesh", refc);
        // vertices
        let (cx, cy, r) = (g.centre[0], g.centre[1], g.radius);
        let (l, h, xb, xt, xw) = (g.length, g.height, g.x_box(), g.x_tip(), g.x_tip() + opts.wake_length);
        let (yb, yt) = (g.y_bottom_face(), g.y_top_face());
        if !(xw < l) {
            return Err(VelumError::case(
                "mesh.wake_length",
                format!("the moving wake [{xt}, {xw}] must end inside the channel (length {l})"),
            ));
        }
        let ang = |p: [f64; 2]| (p[1] - cy).atan2(p[0] - cx);
        let on_circle = |a: f64| [cx + r * a.cos(), cy + r * a.sin()];
        let (a_ne, a_nw) = (ang([xb, h]), ang([0.0, h]));
        let (a_sw, a_se) = (ang([0.0, 0.0]) + 2.0 * std::f64::consts::PI, ang([xb, 0.0]) + 2.0 * std::f64::consts::PI);
        let th = g.theta_attach();
        let p_ne = b.vertex(on_circle(a_ne));
        let p_nw = b.vertex(on_circle(a_nw));
        let p_sw = b.vertex(on_circle(a_sw));
        let p_se = b.vertex(on_circle(a_se));
        let f_b = bottom_ctrl(0);
        let f_t = top_ctrl(0);
        let r_b = bottom_ctrl(2 * nr);
        let r_t = top_ctrl(2 * nr);
        let t_b = bottom_ctrl(ncol - 1);
        let t_t = top_ctrl(ncol - 1);
        let v = |b: &mut Builder<ThBoundary>, x: f64, y: f64| b.vertex([x, y]);
        let (o00, o0h) = (v(&mut b, 0.0, 0.0), v(&mut b, 0.0, h));
        let (ob0, obh) = (v(&mut b, xb, 0.0), v(&mut b, xb, h));
        let (ot0, oth) = (v(&mut b, xt, 0.0), v(&mut b, xt, h));
        let (w0, wb, wt, wh) = (v(&mut b, xw, 0.0), v(&mut b, xw, yb), v(&mut b, xw, yt), v(&mut b, xw, h));
        let (e0, eb, et, eh) = (v(&mut b, l, 0.0), v(&mut b, l, yb), v(&mut b, l, yt), v(&mut b, l, h));
        // parameter distributions
        let f_rad = node_fractions(&st.x_root);
        let f_flag = node_fractions(&st.x_tip);
        let f_thk = node_fractions(&st.y);
        let f_below = node_fractions(&st.below);
        let f_above = node_fractions(&st.above);
        let f_wake = node_fractions(&st.wake);
        let f_out = node_fractions(&st.outlet);
        let (f_in, f_top, f_bot) = (node_fractions(&st.inlet), node_fractions(&st.top), node_fractions(&st.bottom));
        let line = |a: [f64; 2], c: [f64; 2]| move |f: f64| [a[0] + f * (c[0] - a[0]), a[1] + f * (c[1] - a[1])];
        let arc = |a0: f64, a1: f64| move |f: f64| on_circle(a0 + f * (a1 - a0));
        use ThBoundary as B;
        // cylinder arcs (counter-clockwise)
        b.edge(f_t, p_ne, f_above.clone(), Side::Curve(&arc(th, a_ne)), Some(B::Cylinder))?;
        b.edge(p_ne, p_nw, f_top.clone(), Side::Curve(&arc(a_ne, a_nw)), Some(B::Cylinder))?;
        b.edge(p_nw, p_sw, f_in.clone(), Side::Curve(&arc(a_nw, a_sw)), Some(B::Cylinder))?;
        b.edge(p_sw, p_se, f_bot.clone(), Side::Curve(&arc(a_sw, a_se)), Some(B::Cylinder))?;
        b.edge(p_se, f_b, f_below.clone(), Side::Curve(&arc(a_se, 2.0 * std::f64::consts::PI - th)), Some(B::Cylinder))?;
        // spokes (radial, from the arc)
        for (p, c) in [(p_ne, obh), (p_nw, o0h), (p_sw, o00), (p_se, ob0)] {
            let (pa, pc) = (b.reference(p), b.reference(c));
            b.edge(p, c, f_rad.clone(), Side::Curve(&line(pa, pc)), None)?;
        }
        // box sides
        b.edge(obh, o0h, f_top.clone(), Side::Curve(&line([xb, h], [0.0, h])), Some(B::WallTop))?;
        b.edge(o0h, o00, f_in.clone(), Side::Curve(&line([0.0, h], [0.0, 0.0])), Some(B::Inlet))?;
        b.edge(o00, ob0, f_bot.clone(), Side::Curve(&line([0.0, 0.0], [xb, 0.0])), Some(B::WallBottom))?;
        b.edge(ob0, r_b, f_below.clone(), Side::Interp, None)?;
        b.edge(r_t, obh, f_above.clone(), Side::Interp, None)?;
        // flag faces
        let bot_nodes = |c0: usize, c1: usize| (c0..=c1).map(bottom_ctrl).collect::<Vec<_>>();
        let top_nodes = |c0: usize, c1: usize| (c0..=c1).map(top_ctrl).collect::<Vec<_>>();
        b.edge(f_b, r_b, f_rad.clone(), Side::Nodes(bot_nodes(0, 2 * nr)), Some(B::FlagBottom))?;
        b.edge(r_b, t_b, f_flag.clone(), Side::Nodes(bot_nodes(2 * nr, ncol - 1)), Some(B::FlagBottom))?;
        b.edge(f_t, r_t, f_rad.clone(), Side::Nodes(top_nodes(0, 2 * nr)), Some(B::FlagTop))?;
        b.edge(r_t, t_t, f_flag.clone(), Side::Nodes(top_nodes(2 * nr, ncol - 1)), Some(B::FlagTop))?;
        b.edge(t_b, t_t, f_thk.clone(), Side::Nodes((0..nrow).map(tip_ctrl).collect()), Some(B::FlagTip))?;
        // beside the flag, x_b .. x_t
        b.edge(ob0, ot0, f_flag.clone(), Side::Curve(&line([xb, 0.0], [xt, 0.0])), Some(B::WallBottom))?;
        b.edge(obh, oth, f_flag.clone(), Side::Curve(&line([xb, h], [xt, h])), Some(B::WallTop))?;
        b.edge(ot0, t_b, f_below.clone(), Side::Interp, None)?;
        b.edge(t_t, oth, f_above.clone(), Side::Interp, None)?;
        // moving wake
        b.edge(ot0, w0, f_wake.clone(), Side::Curve(&line([xt, 0.0], [xw, 0.0])), Some(B::WallBottom))?;
        b.edge(oth, wh, f_wake.clone(), Side::Curve(&line([xt, h], [xw, h])), Some(B::WallTop))?;
        b.edge(t_b, wb, f_wake.clone(), Side::Interp, None)?;
        b.edge(t_t, wt, f_wake.clone(), Side::Interp, None)?;
        b.edge(w0, wb, f_below.clone(), Side::Curve(&line([xw, 0.0], [xw, yb])), None)?;
        b.edge(wb, wt, f_thk.clone(), Side::Curve(&line([xw, yb], [xw, yt])), None)?;
        b.edge(wt, wh, f_above.clone(), Side::Curve(&line([xw, yt], [xw, h])), None)?;
        // outlet blocks
        b.edge(w0, e0, f_out.clone(), Side::Curve(&line([xw, 0.0], [l, 0.0])), Some(B::WallBottom))?;
        b.edge(wh, eh, f_out.clone(), Side::Curve(&line([xw, h], [l, h])), Some(B::WallTop))?;
        b.edge(wb, eb, f_out.clone(), Side::Curve(&line([xw, yb], [l, yb])), None)?;
        b.edge(wt, et, f_out.clone(), Side::Curve(&line([xw, yt], [l, yt])), None)?;
        b.edge(e0, eb, f_below.clone(), Side::Curve(&line([l, 0.0], [l, yb])), Some(B::Outlet))?;
        b.edge(eb, et, f_thk.clone(), Side::Curve(&line([l, yb], [l, yt])), Some(B::Outlet))?;
        b.edge(et, eh, f_above.clone(), Side::Curve(&line([l, yt], [l, h])), Some(B::Outlet))?;
        // blocks: corners c00, c10, c11, c01
        b.block("W", [p_nw, p_sw, o00, o0h])?;
        b.block("N", [p_ne, p_nw, o0h, obh])?;
        b.block("S", [p_sw, p_se, ob0, o00])?;
        b.block("NE", [f_t, p_ne, obh, r_t])?;
        b.block("SE", [p_se, f_b, r_b, ob0])?;
        b.block("FB", [ob0, ot0, t_b, r_b])?;
        b.block("FA", [r_t, t_t, oth, obh])?;
        b.block("WB", [ot0, w0, wb, t_b])?;
        b.block("WT", [t_b, wb, wt, t_t])?;
        b.block("WA", [t_t, wt, wh, oth])?;
        b.block("OB", [w0, e0, eb, wb])?;
        b.block("OT", [wb, eb, et, wt])?;
        b.block("OA", [wt, et, eh, wh])?;
        // assemble
        let nn = b.exprs.len();
        let nodes: Vec<[f64; 2]> = (0..nn).map(|n| b.reference(n)).collect();
        let used = {
            let mut u = vec![false; nn];
            for el in &b.elems {
                for &a in el {
                    u[a] = true;
                }
            }
            u
        };
        if let Some(n) = used.iter().position(|u| !u) {
            return Err(VelumError::solver("turek-hron mesh", format!("node {n} belongs to no element")));
        }
        let fluid = FluidMesh::new(nodes, b.elems.clone())?;
        let mut boundaries = vec![Vec::new(); TH_BOUNDARIES.len()];
        for ed in &b.edges {
            if let Some(tag) = ed.tag {
                let set = &mut boundaries[TH_BOUNDARIES.iter().position(|&x| x == tag).unwrap_or(0)];
                for &n in &ed.nodes {
                    if !set.contains(&n) {
                        set.push(n);
                    }
                }
            }
        }
        let controls: Vec<FlagControl> = controls
            .iter()
            .enumerate()
            .map(|(k, &(sn, face, root))| FlagControl { reference: flag.coords(sn), face, solid_node: sn, fluid_node: k, at_root: root })
            .collect();
        let mut node_control = vec![usize::MAX; nn];
        for (k, c) in controls.iter().enumerate() {
            node_control[c.fluid_node] = k;
        }
        let update = NodeUpdate::new(&b.exprs, node_control);
        let pa = flag.node(ncol - 1, (nrow - 1) / 2);
        if (flag.coords(pa)[1] - cy).abs() > 1e-12 || (flag.coords(pa)[0] - xt).abs() > 1e-12 {
            return Err(VelumError::solver("turek-hron mesh", format!("no flag node at point A (nearest {:?})", flag.coords(pa))));
        }
        let mesh =
            TurekHronMesh { geom: g, level, opts: opts.clone(), fluid, flag, blocks: b.blocks, controls, update, boundaries, point_a: pa };
        let stat = mesh.fluid.min_jacobian(&mesh.fluid.nodes);
        if !(stat.min_det > 0.0) {
            return Err(VelumError::solver("turek-hron mesh", format!("reference mesh has an inverted element ({})", stat.element)));
        }
        Ok(mesh)
    }

    /// Nodes of a labelled boundary.
    pub fn boundary(&self, b: ThBoundary) -> &[usize] {
        &self.boundaries[TH_BOUNDARIES.iter().position(|&x| x == b).unwrap_or(0)]
    }
    /// Fluid nodes of the rigid and the elastic obstacle (cylinder and flag faces), each once:
    /// the nodes of the drag and lift sums.
    pub(crate) fn body_nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = Vec::new();
        for b in [ThBoundary::Cylinder, ThBoundary::FlagBottom, ThBoundary::FlagTip, ThBoundary::FlagTop] {
            for &n in self.boundary(b) {
                if !v.contains(&n) {
                    v.push(n);
                }
            }
        }
        v
    }
    /// Control points of the node update (the flag's interface nodes).
    pub fn control_points(&self) -> &[FlagControl] {
        &self.controls
    }
    /// Control positions for a displacement field of the flag, P_k = X_k + u(X_k).
    pub fn controls_for_displacement(&self, u: impl Fn([f64; 2]) -> [f64; 2]) -> Vec<[f64; 2]> {
        self.controls
            .iter()
            .map(|c| {
                let d = u(c.reference);
                [c.reference[0] + d[0], c.reference[1] + d[1]]
            })
            .collect()
    }
    /// Mesh quality of the node update at control positions `p`.
    pub fn jacobian_at(&self, p: &[[f64; 2]]) -> JacobianStats {
        self.fluid.min_jacobian(&self.positions(p))
    }
    /// Flag node at point A (tip-face midpoint).
    pub fn point_a_node(&self) -> usize {
        self.point_a
    }
    /// Number of fluid nodes that move with the flag.
    pub fn n_moving_nodes(&self) -> usize {
        self.update.n_moving()
    }
    /// Sum of the element areas for fluid node positions `pos` (3 x 3 Gauss, exact for Q9 geometry).
    pub fn fluid_area(&self, pos: &[[f64; 2]]) -> f64 {
        element_area_sum(&self.fluid.elems, pos)
    }
    /// Sum of the flag's element areas (reference).
    pub fn flag_area(&self) -> f64 {
        let elems: Vec<[usize; 9]> = self.flag.elements.clone();
        element_area_sum(&elems, &self.flag.nodes)
    }
}

impl MovingMesh for TurekHronMesh {
    fn node_update(&self) -> &NodeUpdate {
        &self.update
    }
    fn reference_controls(&self) -> Vec<[f64; 2]> {
        self.controls.iter().map(|c| c.reference).collect()
    }
}

/// Sum of the areas of nine-node elements, int det(dx/dxi) by 3 x 3 Gauss
/// (exact: det is bicubic for a biquadratic map).
pub(crate) fn element_area_sum(elems: &[[usize; 9]], pos: &[[f64; 2]]) -> f64 {
    let (gx, gw) = crate::elements::hermite::gauss_legendre(3);
    let mut total = 0.0;
    for el in elems {
        let mut x = [[0.0; 2]; 9];
        for a in 0..9 {
            x[a] = pos[el[a]];
        }
        for (j, &t) in gx.iter().enumerate() {
            for (i, &s) in gx.iter().enumerate() {
                let (_, dn) = crate::elements::shape::q9_shape(s, t);
                let mut jm = [[0.0; 2]; 2];
                for a in 0..9 {
                    for k in 0..2 {
                        jm[k][0] += x[a][k] * dn[a][0];
                        jm[k][1] += x[a][k] * dn[a][1];
                    }
                }
                total += gw[i] * gw[j] * (jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0]);
            }
        }
    }
    total
}
