//! Sampled fields of the FSI models' states and their VTK grids, shared by
//! both scenes (the plate in channel flow, `models::fsi`, and the Turek-Hron
//! flag, `models::turek_hron`), and the labels of their unknowns.
//!
//! A raw vector r (the values of all raw dofs, offsets included) gives on the
//! fluid mesh the node positions x_n, velocities u_n and the pressure p:
//! Taylor-Hood p lives on the corner nodes and is interpolated to the midside
//! and centre nodes with the bilinear shape functions
//! psi_k(s, t) = (1 +- s)(1 +- t)/4 of each Q9 element; on a 2-d structure
//! mesh (Q9, raw dofs base + 4 i + [X, Y, VX, VY]) the reference positions
//! X_0, current positions X and velocities V = dX/dt. A perturbation v (the
//! real or imaginary part of an eigenvector) expanded with zero offsets gives
//! the same fields, linear in v: positions become displacement perturbations.
//!
//! Grids: the fluid's Q9 elements (VTK_BIQUADRATIC_QUAD) on the moved mesh
//! with `velocity` and `pressure`, and for a mode v = v_re + i v_im
//! `eigen_{velocity,pressure,displacement}_{re,im}`; the structure's Q9
//! elements (or a line through the beam's nodes) on its current
//! configuration with `displacement` X - X_0 and `velocity` V, and for a mode
//! `mode_{displacement,velocity}_{re,im}`.

use super::channel::FluidLayout;
use super::DofLabel;
use crate::assembly::DofMap;
use crate::error::Result;
use crate::io::vtk::{UnstructuredGrid, Q9_TO_VTK, VTK_BIQUADRATIC_QUAD, VTK_LINE};
use crate::mesh::channel::FluidMesh;
use crate::mesh::plate::PlateMesh;
use faer::c64;

/// Sampled fields of a state for figures and VTK.
///
/// Nodal values on the deformed fluid mesh: positions x_n, velocities u_n and
/// the pressure p; the structure's own nodes (2-d solid: its Q9 mesh; beam:
/// its Hermite nodes) with reference position, current position R and
/// velocity V = dR/dt. A model without a fluid (or a structure) leaves its
/// vectors empty.
#[derive(Debug, Clone, Default)]
pub struct FieldSample {
    pub pos: Vec<[f64; 2]>,
    pub vel: Vec<[f64; 2]>,
    pub pressure: Vec<f64>,
    pub structure_ref: Vec<[f64; 2]>,
    pub structure_pos: Vec<[f64; 2]>,
    pub structure_vel: Vec<[f64; 2]>,
    /// Q9 elements of the 2-d solid (local order 3 j + i); empty for the beam.
    pub structure_elems: Vec<[usize; 9]>,
}

impl FieldSample {
    /// The fluid part of `raw` (layout `lay` on `fluid`).
    pub(crate) fn fluid(mut self, fluid: &FluidMesh, lay: &FluidLayout, raw: &[f64]) -> Self {
        let nn = fluid.n_nodes();
        self.pos = (0..nn).map(|n| [raw[lay.pos(n, 0)], raw[lay.pos(n, 1)]]).collect();
        self.vel = (0..nn).map(|n| [raw[lay.vel(n, 0)], raw[lay.vel(n, 1)]]).collect();
        let mut p = vec![f64::NAN; nn];
        for (n, pn) in p.iter_mut().enumerate() {
            if let Some(pi) = fluid.pressure_index(n) {
                *pn = raw[lay.pres(pi)];
            }
        }
        for el in &fluid.elems {
            let c = [p[el[0]], p[el[2]], p[el[6]], p[el[8]]];
            for a in 0..9 {
                if p[el[a]].is_nan() {
                    let (s, t) = ((a % 3) as f64 - 1.0, (a / 3) as f64 - 1.0);
                    let psi = [
                        0.25 * (1.0 - s) * (1.0 - t),
                        0.25 * (1.0 + s) * (1.0 - t),
                        0.25 * (1.0 - s) * (1.0 + t),
                        0.25 * (1.0 + s) * (1.0 + t),
                    ];
                    p[el[a]] = (0..4).map(|k| psi[k] * c[k]).sum();
                }
            }
        }
        self.pressure = p;
        self
    }

    /// The structure part of `raw`: a 2-d solid on `mesh` whose node i owns
    /// raw dofs base + 4 i + [X, Y, VX, VY].
    pub(crate) fn solid(mut self, mesh: &PlateMesh, base: usize, raw: &[f64]) -> Self {
        let dof = |i: usize, k: usize| raw[PlateMesh::raw_dof(base, i, k)];
        self.structure_ref = (0..mesh.n_nodes()).map(|i| mesh.coords(i)).collect();
        self.structure_pos = (0..mesh.n_nodes()).map(|i| [dof(i, 0), dof(i, 1)]).collect();
        self.structure_vel = (0..mesh.n_nodes()).map(|i| [dof(i, 2), dof(i, 3)]).collect();
        self.structure_elems = mesh.elements.clone();
        self
    }
}

/// The real and imaginary parts of a complex vector.
pub(crate) fn eigen_parts(v: &[c64]) -> [Vec<f64>; 2] {
    [v.iter().map(|z| z.re).collect(), v.iter().map(|z| z.im).collect()]
}

const PARTS: [&str; 2] = ["re", "im"];

/// VTK grid of the fluid's Q9 elements `elems` on the positions of `f` with
/// velocity and pressure; with the samples of a mode's real and imaginary
/// parts, eigen_{velocity,pressure,displacement}_{re,im}.
pub(crate) fn fluid_grid(elems: &[[usize; 9]], f: FieldSample, mode: Option<[FieldSample; 2]>) -> Result<UnstructuredGrid> {
    let mut g = UnstructuredGrid::from_2d(&f.pos);
    for el in elems {
        let nodes: Vec<usize> = Q9_TO_VTK.iter().map(|&a| el[a]).collect();
        g.add_cell(VTK_BIQUADRATIC_QUAD, &nodes)?;
    }
    g.add_point_vector2("velocity", &f.vel)?;
    g.add_point_scalar("pressure", f.pressure)?;
    for (name, s) in PARTS.iter().zip(mode.into_iter().flatten()) {
        g.add_point_vector2(&format!("eigen_velocity_{name}"), &s.vel)?;
        g.add_point_scalar(&format!("eigen_pressure_{name}"), s.pressure)?;
        g.add_point_vector2(&format!("eigen_displacement_{name}"), &s.pos)?;
    }
    Ok(g)
}

/// VTK grid of the structure of `f` on its current configuration: its Q9
/// elements, or (none: a beam) its nodes joined by lines; displacement and
/// velocity, and with a mode's parts mode_{displacement,velocity}_{re,im}.
pub(crate) fn structure_grid(f: FieldSample, mode: Option<[FieldSample; 2]>) -> Result<UnstructuredGrid> {
    let mut g = UnstructuredGrid::from_2d(&f.structure_pos);
    if f.structure_elems.is_empty() {
        for i in 1..f.structure_pos.len() {
            g.add_cell(VTK_LINE, &[i - 1, i])?;
        }
    } else {
        for el in &f.structure_elems {
            let nodes: Vec<usize> = Q9_TO_VTK.iter().map(|&a| el[a]).collect();
            g.add_cell(VTK_BIQUADRATIC_QUAD, &nodes)?;
        }
    }
    let disp: Vec<[f64; 2]> = f.structure_pos.iter().zip(&f.structure_ref).map(|(p, r)| [p[0] - r[0], p[1] - r[1]]).collect();
    g.add_point_vector2("displacement", &disp)?;
    g.add_point_vector2("velocity", &f.structure_vel)?;
    for (name, s) in PARTS.iter().zip(mode.into_iter().flatten()) {
        g.add_point_vector2(&format!("mode_displacement_{name}"), &s.structure_pos)?;
        g.add_point_vector2(&format!("mode_velocity_{name}"), &s.structure_vel)?;
    }
    Ok(g)
}

/// The samples of a mode's real and imaginary parts by `sample` (a model's
/// perturbation sampler), for [`fluid_grid`] and [`structure_grid`].
pub(crate) fn mode_samples(eig: Option<&[c64]>, sample: impl Fn(&[f64]) -> FieldSample) -> Option<[FieldSample; 2]> {
    eig.map(|v| eigen_parts(v).map(|p| sample(&p)))
}

/// The labels of the free unknowns of an FSI model: the fluid layout's
/// (fluid_velocity, pressure, mesh_position, control_position,
/// control_velocity) and, past it, `structure(raw dof)`.
pub(crate) fn fsi_dof_labels(map: &DofMap, lay: &FluidLayout, structure: impl Fn(usize) -> DofLabel) -> Vec<DofLabel> {
    (0..map.n_free)
        .map(|j| {
            let a = map.raw_index(j);
            lay.label(a).unwrap_or_else(|| structure(a))
        })
        .collect()
}

/// The reference position of the node of each free unknown of an FSI model:
/// fluid nodes, pressure nodes and the node update's control points
/// (`controls`, reference positions) of the layout and, past it,
/// `structure(raw dof)`.
pub(crate) fn fsi_dof_positions(
    map: &DofMap,
    lay: &FluidLayout,
    fluid: &FluidMesh,
    controls: &[[f64; 2]],
    structure: impl Fn(usize) -> [f64; 2],
) -> Vec<[f64; 2]> {
    let pressure_nodes = fluid.pressure_nodes();
    (0..map.n_free)
        .map(|j| {
            let a = map.raw_index(j);
            match (lay.field(a), lay.label(a)) {
                (Some(0 | 2), Some(l)) => fluid.nodes[l.node],
                (Some(1), Some(l)) => fluid.nodes[pressure_nodes[l.node]],
                (Some(_), Some(l)) => controls[l.node],
                _ => structure(a),
            }
        })
        .collect()
}
