//! The in-vacuo 1-d beam model (paper eqs 1-5, Figs 2-4).
//!
//! Raw dofs per node i (offset 8i): [X, X', Y, Y', VX, VX', VY, VY'] with
//! X, Y the Hermite position values, primes their xi-derivatives and V the
//! velocities (first-order form: dX/dt = V). Clamp at xi = 0: X = 0, Y = 0,
//! Y' = 0 and their rates (X' stays free, so the clamp does not forbid axial
//! stretching). Loads: the mode-n load of eq. 16 and uniform loads act per
//! deformed length in a fixed direction; the tip load is a dead point load.
//! Load magnitudes: mode: linear tip deflection `amplitude` (units of l);
//! tip: P l^2/B; uniform: q l^3/B, with B = E_eff h^3/12 per unit depth.

use super::{InVacuoModel, ModeKind, ModeLabel, ModelInfo, ModelParameters};
use crate::assembly::{Assembler, BlockConn, DofMapBuilder, Offsets};
use crate::case::{Case, LoadKind};
use crate::elements::hermite::hermite;
use crate::elements::kernel::Kernel;
use crate::error::{Result, VelumError};
use crate::mesh::grading::{graded, Fine};
use crate::physics::beam::{BeamElem, BeamKernel, PointLoad};
use crate::physics::loads::mode_load;
use faer::c64;

pub(crate) const DOFS_PER_NODE: usize = 8;

/// The beam in vacuo.
pub struct Beam1d {
    pub length: f64,
    pub h: f64,
    pub lambda_sq: f64,
    pub nodes: Vec<f64>,
    pub beam: BeamKernel,
    pub tip_load: PointLoad,
    pub asm: Assembler,
    pub offsets: Offsets,
}

impl Beam1d {
    /// Build from a case of kind `invacuo_beam1d`.
    pub fn from_case(case: &Case) -> Result<Self> {
        let b = case.beam.as_ref().ok_or_else(|| VelumError::case("beam", "missing [beam] section"))?;
        let ne = case.mesh.elements.ok_or_else(|| VelumError::case("mesh.elements", "is required"))?;
        let g = case.mesh.grading.unwrap_or(1.0);
        let mut m = Self::new(b.length, b.thickness, b.lambda_sq(), ne, g, b.quadrature)?;
        m.set_load(case)?;
        Ok(m)
    }

    /// Beam of length l, thickness h, inertia Lambda^2 with `ne` elements graded by g towards the clamp.
    pub fn new(l: f64, h: f64, lambda_sq: f64, ne: usize, g: f64, n_gauss: usize) -> Result<Self> {
        let nodes = graded(0.0, l, ne, g, Fine::Start);
        let elems: Vec<BeamElem> = nodes.windows(2).map(|w| BeamElem { xi_a: w[0], le: w[1] - w[0] }).collect();
        let beam = BeamKernel::new(h, lambda_sq, elems, n_gauss);
        let nn = nodes.len();
        let mut db = DofMapBuilder::new(DOFS_PER_NODE * nn);
        // clamp: X = 0, Y = 0, Y' = 0 and velocities
        for (k, v) in [(0, 0.0), (2, 0.0), (3, 0.0), (4, 0.0), (6, 0.0), (7, 0.0)] {
            db.fix(k, v);
        }
        let map = db.build()?;
        let mut raw = Vec::with_capacity(ne * 16);
        for e in 0..ne {
            for a in 0..2 {
                for k in 0..8 {
                    raw.push(DOFS_PER_NODE * (e + a) + k);
                }
            }
        }
        let tipn = nn - 1;
        let blocks =
            vec![BlockConn { n_local: 16, raw }, BlockConn { n_local: 2, raw: vec![DOFS_PER_NODE * tipn + 4, DOFS_PER_NODE * tipn + 6] }];
        let asm = Assembler::new(map, blocks)?;
        let offsets = Offsets::from_map(&asm.map);
        Ok(Beam1d { length: l, h, lambda_sq, nodes, beam, tip_load: PointLoad { p: [0.0, 0.0], load_factor: 0.0 }, asm, offsets })
    }

    /// Set the load distribution of the case's `[load]` (at factor 1).
    pub(crate) fn set_load(&mut self, case: &Case) -> Result<()> {
        let ld = &case.load;
        let (l, h) = (self.length, self.h);
        let dn = (ld.direction[0].powi(2) + ld.direction[1].powi(2)).sqrt();
        let dir = [ld.direction[0] / dn, ld.direction[1] / dn];
        self.beam.set_load(|_| [0.0, 0.0]);
        self.tip_load.p = [0.0, 0.0];
        match ld.kind {
            LoadKind::None => {}
            LoadKind::Mode => {
                let (n, amp) = (ld.mode, ld.amplitude);
                self.beam.set_load(|x| [0.0, mode_load(n, amp, x, l, h)]);
            }
            LoadKind::Uniform => {
                let q = h * h / 12.0 * ld.value / l.powi(3);
                self.beam.set_load(|_| [q * dir[0], q * dir[1]]);
            }
            LoadKind::Tip => {
                let p = h * h / 12.0 * ld.value / (l * l);
                self.tip_load.p = [p * dir[0], p * dir[1]];
            }
        }
        Ok(())
    }

    fn kernels(&self) -> [&dyn Kernel; 2] {
        [&self.beam, &self.tip_load]
    }

    /// Raw state vector (all nodes) from free unknowns.
    pub fn raw(&self, q: &[f64]) -> Vec<f64> {
        self.asm.map.expand(q, Some(&self.offsets.value))
    }

    /// Free state from a function giving (X, X', Y, Y') at xi, at rest.
    pub(crate) fn state_from_shape(&self, f: impl Fn(f64) -> [f64; 4]) -> Vec<f64> {
        let mut raw = vec![0.0; self.asm.map.n_raw];
        for (i, &x) in self.nodes.iter().enumerate() {
            let s = f(x);
            for k in 0..4 {
                raw[DOFS_PER_NODE * i + k] = s[k];
            }
        }
        self.asm.map.restrict(&raw)
    }

    /// Position and slope at xi (evaluated with the Hermite interpolation).
    pub(crate) fn eval_at(&self, raw: &[f64], xi: f64) -> ([f64; 2], [f64; 2]) {
        let e = match self.nodes.iter().position(|&x| x > xi) {
            Some(0) => 0,
            Some(i) => i - 1,
            None => self.nodes.len() - 2,
        };
        let el = self.beam.elems[e];
        let s = ((xi - el.xi_a) / el.le).clamp(0.0, 1.0);
        let hm = hermite(s, el.le);
        let mut r = [0.0; 2];
        let mut d = [0.0; 2];
        for k in 0..2 {
            for m in 0..4 {
                let idx = DOFS_PER_NODE * (e + m / 2) + 2 * k + (m % 2);
                r[k] += hm.psi[m] * raw[idx];
                d[k] += hm.dpsi[m] * raw[idx];
            }
        }
        (r, d)
    }
}

crate::system::system_on_assembler!(Beam1d, |m, _t| { asm: m.asm, kernels: m.kernels(), offsets: m.offsets }, {
    fn field_names(&self) -> Vec<&'static str> {
        vec!["beam position", "beam velocity"]
    }
    fn dof_field(&self, j: usize) -> usize {
        if self.asm.map.raw_index(j) % DOFS_PER_NODE < 4 {
            0
        } else {
            1
        }
    }
});

impl InVacuoModel for Beam1d {
    fn dof_labels(&self) -> Vec<super::DofLabel> {
        (0..self.asm.map.n_free)
            .map(|j| {
                let a = self.asm.map.raw_index(j);
                super::DofLabel { field: "beam", node: a / 8, component: a % 8 }
            })
            .collect()
    }
    fn info(&self) -> ModelInfo {
        let ne = self.beam.elems.len();
        let hmin = self.beam.elems.iter().map(|e| e.le).fold(f64::INFINITY, f64::min);
        let hmax = self.beam.elems.iter().map(|e| e.le).fold(0.0, f64::max);
        ModelInfo {
            model: "beam1d (Kirchhoff-Love, 2-node Hermite, first-order form)".into(),
            mesh: format!("{ne} elements on [0, {}], element length {hmin:.4e} .. {hmax:.4e}", self.length),
            elements: ne,
            nodes: self.nodes.len(),
            unknowns: self.asm.n(),
            nonzeros: self.asm.nnz(),
            parameters: ModelParameters::Beam {
                length: self.length,
                thickness: self.h,
                lambda_sq: self.lambda_sq,
                gauss_points: self.beam.gauss_points().len(),
            },
        }
    }
    fn initial_state(&self) -> Vec<f64> {
        self.state_from_shape(|x| [x, 1.0, 0.0, 0.0])
    }
    fn set_load_factor(&mut self, f: f64) {
        self.beam.load_factor = f;
        self.tip_load.load_factor = f;
    }
    fn tip(&self, q: &[f64]) -> [f64; 2] {
        let raw = self.raw(q);
        let i = DOFS_PER_NODE * (self.nodes.len() - 1);
        [raw[i], raw[i + 2]]
    }
    fn energy(&self, q: &[f64]) -> (f64, f64) {
        let raw = self.raw(q);
        let mut k = 0.0;
        let mut s = 0.0;
        for e in 0..self.beam.elems.len() {
            let loc = &raw[DOFS_PER_NODE * e..DOFS_PER_NODE * (e + 2)];
            let (a, b) = self.beam.energy(e, loc);
            k += a;
            s += b;
        }
        (k, s)
    }
    fn centreline(&self, q: &[f64]) -> Vec<[f64; 3]> {
        let raw = self.raw(q);
        let mut out = Vec::new();
        for (e, el) in self.beam.elems.iter().enumerate() {
            for j in 0..4 {
                if j == 0 && e > 0 {
                    continue;
                }
                let xi = el.xi_a + el.le * j as f64 / 3.0;
                let _ = e;
                let (r, _) = self.eval_at(&raw, xi);
                out.push([xi, r[0], r[1]]);
            }
        }
        out
    }
    fn classify(&self, x: &[c64]) -> ModeLabel {
        let mut ax = 0.0;
        let mut tr = 0.0;
        for i in 0..self.nodes.len() {
            for (k, acc) in [(0usize, &mut ax), (2usize, &mut tr)] {
                if let Some(j) = self.asm.map.free_index(DOFS_PER_NODE * i + k) {
                    *acc += x[j].norm_sqr();
                }
            }
        }
        let share = tr / (ax + tr).max(1e-300);
        ModeLabel { transverse_share: share, kind: ModeKind::from_share(share) }
    }
    fn beam_theory(&self) -> (f64, f64, f64, f64) {
        (self.length, self.h, self.lambda_sq, 1.0)
    }
}
