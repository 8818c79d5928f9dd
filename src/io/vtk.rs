//! VTK XML (.vtu) output of fields on (deformed) meshes, hand-written ASCII.
//!
//! An [`UnstructuredGrid`] holds points (x, y, z), cells (VTK cell type +
//! connectivity in VTK's node order), named point / cell data arrays
//! (scalars, or 3-component vectors) and field data (numbers and strings
//! describing the whole dataset: an eigenvalue, Re, the sign convention).
//! `write` produces a VTK XML UnstructuredGrid file (version 1.0) readable by
//! ParaView, ascii or (`VtkFormat::Binary`) with every array inline in base64
//! (a UInt64 byte count, then the little-endian values);
//! [`write_pvd`] writes a time-series collection of such files.
//!
//! Cell types used by velum: VTK_VERTEX = 1, VTK_LINE = 3, VTK_TRIANGLE = 5,
//! VTK_QUAD = 9, VTK_QUADRATIC_TRIANGLE = 22, VTK_QUADRATIC_QUAD = 23,
//! VTK_BIQUADRATIC_QUAD = 28 (corners counter-clockwise, then the midsides of
//! edges 0-1, 1-2, 2-3, 3-0, then the centre; [`Q9_TO_VTK`] maps velum's
//! tensor-product order 3 j + i to it).

use crate::error::{Result, VelumError};
use std::io::Write;
use std::path::Path;

pub(crate) const VTK_VERTEX: u8 = 1;
pub(crate) const VTK_LINE: u8 = 3;
pub(crate) const VTK_TRIANGLE: u8 = 5;
pub(crate) const VTK_QUAD: u8 = 9;
pub(crate) const VTK_QUADRATIC_TRIANGLE: u8 = 22;
pub(crate) const VTK_QUADRATIC_QUAD: u8 = 23;
pub(crate) const VTK_BIQUADRATIC_QUAD: u8 = 28;

/// VTK_BIQUADRATIC_QUAD node k is velum's Q9 local node Q9_TO_VTK[k] (order 3 j + i).
pub(crate) const Q9_TO_VTK: [usize; 9] = [0, 2, 8, 6, 1, 5, 7, 3, 4];

fn nodes_of(cell_type: u8) -> Option<usize> {
    match cell_type {
        VTK_VERTEX => Some(1),
        VTK_LINE => Some(2),
        VTK_TRIANGLE => Some(3),
        VTK_QUAD => Some(4),
        VTK_QUADRATIC_TRIANGLE => Some(6),
        VTK_QUADRATIC_QUAD => Some(8),
        VTK_BIQUADRATIC_QUAD => Some(9),
        _ => None,
    }
}

/// A data array.
#[derive(Debug, Clone)]
pub enum Field {
    Scalar(Vec<f64>),
    Vector(Vec<[f64; 3]>),
}

impl Field {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(v) => v.len(),
            Field::Vector(v) => v.len(),
        }
    }
}

/// A value of the dataset as a whole (VTK FieldData).
#[derive(Debug, Clone)]
pub enum FieldValue {
    Numbers(Vec<f64>),
    Text(String),
}

/// How arrays are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VtkFormat {
    /// Human-readable numbers.
    #[default]
    Ascii,
    /// Inline base64 of the little-endian values (smaller, exact, faster to read).
    Binary,
}

/// An unstructured grid with point, cell and field data.
#[derive(Debug, Clone, Default)]
pub struct UnstructuredGrid {
    pub points: Vec<[f64; 3]>,
    pub cell_types: Vec<u8>,
    pub connectivity: Vec<usize>,
    pub offsets: Vec<usize>,
    pub point_data: Vec<(String, Field)>,
    pub cell_data: Vec<(String, Field)>,
    pub field_data: Vec<(String, FieldValue)>,
    pub format: VtkFormat,
}

impl UnstructuredGrid {
    /// Grid on the given points (z = 0 for 2-d meshes).
    pub fn new(points: Vec<[f64; 3]>) -> Self {
        UnstructuredGrid { points, ..Default::default() }
    }
    /// Grid on 2-d points.
    pub(crate) fn from_2d(points: &[[f64; 2]]) -> Self {
        Self::new(points.iter().map(|p| [p[0], p[1], 0.0]).collect())
    }
    pub(crate) fn n_cells(&self) -> usize {
        self.cell_types.len()
    }

    /// Add a cell (connectivity in VTK order).
    pub(crate) fn add_cell(&mut self, cell_type: u8, nodes: &[usize]) -> Result<()> {
        let n = nodes_of(cell_type).ok_or_else(|| VelumError::solver("vtk", format!("unsupported cell type {cell_type}")))?;
        if nodes.len() != n {
            return Err(VelumError::solver("vtk", format!("cell type {cell_type} needs {n} nodes, got {}", nodes.len())));
        }
        if let Some(&bad) = nodes.iter().find(|&&i| i >= self.points.len()) {
            return Err(VelumError::solver("vtk", format!("cell node {bad} out of range ({} points)", self.points.len())));
        }
        self.connectivity.extend_from_slice(nodes);
        self.offsets.push(self.connectivity.len());
        self.cell_types.push(cell_type);
        Ok(())
    }

    fn add(list: &mut Vec<(String, Field)>, name: &str, f: Field, n: usize, what: &str) -> Result<()> {
        if f.len() != n {
            return Err(VelumError::solver("vtk", format!("{what} `{name}` has {} values for {n} entries", f.len())));
        }
        list.push((name.to_string(), f));
        Ok(())
    }
    pub(crate) fn add_point_scalar(&mut self, name: &str, v: Vec<f64>) -> Result<()> {
        let n = self.points.len();
        Self::add(&mut self.point_data, name, Field::Scalar(v), n, "point data")
    }
    pub(crate) fn add_point_vector(&mut self, name: &str, v: Vec<[f64; 3]>) -> Result<()> {
        let n = self.points.len();
        Self::add(&mut self.point_data, name, Field::Vector(v), n, "point data")
    }
    /// 2-d vectors are written with z = 0.
    pub(crate) fn add_point_vector2(&mut self, name: &str, v: &[[f64; 2]]) -> Result<()> {
        self.add_point_vector(name, v.iter().map(|p| [p[0], p[1], 0.0]).collect())
    }
    pub fn add_cell_scalar(&mut self, name: &str, v: Vec<f64>) -> Result<()> {
        let n = self.n_cells();
        Self::add(&mut self.cell_data, name, Field::Scalar(v), n, "cell data")
    }
    pub fn add_cell_vector(&mut self, name: &str, v: Vec<[f64; 3]>) -> Result<()> {
        let n = self.n_cells();
        Self::add(&mut self.cell_data, name, Field::Vector(v), n, "cell data")
    }
    /// Numbers describing the whole dataset (FieldData).
    pub fn add_field_numbers(&mut self, name: &str, v: &[f64]) {
        self.field_data.push((name.to_string(), FieldValue::Numbers(v.to_vec())));
    }
    /// A string describing the whole dataset (FieldData).
    pub fn add_field_text(&mut self, name: &str, t: &str) {
        self.field_data.push((name.to_string(), FieldValue::Text(t.to_string())));
    }

    /// The XML text.
    pub fn to_xml(&self) -> String {
        let bin = self.format == VtkFormat::Binary;
        let mut s = String::with_capacity(64 * (self.points.len() + self.connectivity.len()));
        s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
        if !self.field_data.is_empty() {
            s.push_str("<FieldData>\n");
            for (name, v) in &self.field_data {
                match v {
                    FieldValue::Numbers(x) => {
                        array_f64(&mut s, name, 1, x, bin, &format!(" NumberOfTuples=\"{}\"", x.len()));
                    }
                    FieldValue::Text(t) => {
                        // VTK XML string arrays: the bytes of each string, each string ended by 0
                        let codes: Vec<String> = t.bytes().chain(std::iter::once(0)).map(|b| b.to_string()).collect();
                        s.push_str(&format!(
                            "<DataArray type=\"String\" Name=\"{}\" NumberOfTuples=\"1\" format=\"ascii\">\n{}\n</DataArray>\n",
                            xml_escape(name),
                            codes.join(" ")
                        ));
                    }
                }
            }
            s.push_str("</FieldData>\n");
        }
        s.push_str(&format!("<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n", self.points.len(), self.n_cells()));
        write_data(&mut s, "PointData", &self.point_data, bin);
        write_data(&mut s, "CellData", &self.cell_data, bin);
        s.push_str("<Points>\n");
        let pts: Vec<f64> = self.points.iter().flat_map(|p| p.iter().copied()).collect();
        array_f64(&mut s, "", 3, &pts, bin, "");
        s.push_str("</Points>\n<Cells>\n");
        let conn: Vec<i64> = self.connectivity.iter().map(|&i| i as i64).collect();
        let offs: Vec<i64> = self.offsets.iter().map(|&i| i as i64).collect();
        array_i64(&mut s, "connectivity", &conn, bin);
        array_i64(&mut s, "offsets", &offs, bin);
        if bin {
            s.push_str(&format!(
                "<DataArray type=\"UInt8\" Name=\"types\" format=\"binary\">\n{}\n</DataArray>\n",
                encode(&self.cell_types)
            ));
        } else {
            s.push_str("<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
            for t in &self.cell_types {
                s.push_str(&format!("{t}\n"));
            }
            s.push_str("</DataArray>\n");
        }
        s.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
        s
    }

    /// Write the .vtu file (atomically: temporary name, rename).
    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_with(path, |w| w.write_all(self.to_xml().as_bytes()))
    }
}

/// Finite numbers in full precision; non-finite values as NaN (ParaView reads it).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.10e}")
    } else {
        "NaN".into()
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// base64 of a UInt64 byte count followed by the bytes.
fn encode(bytes: &[u8]) -> String {
    use base64::Engine;
    let mut v = (bytes.len() as u64).to_le_bytes().to_vec();
    v.extend_from_slice(bytes);
    base64::engine::general_purpose::STANDARD.encode(v)
}

/// A Float64 DataArray of `ncomp` components (`name` empty: no Name attribute).
fn array_f64(s: &mut String, name: &str, ncomp: usize, v: &[f64], bin: bool, extra: &str) {
    let nm = if name.is_empty() { String::new() } else { format!(" Name=\"{}\"", xml_escape(name)) };
    let nc = if ncomp > 1 || name.is_empty() { format!(" NumberOfComponents=\"{ncomp}\"") } else { String::new() };
    if bin {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        s.push_str(&format!("<DataArray type=\"Float64\"{nm}{nc}{extra} format=\"binary\">\n{}\n</DataArray>\n", encode(&bytes)));
    } else {
        s.push_str(&format!("<DataArray type=\"Float64\"{nm}{nc}{extra} format=\"ascii\">\n"));
        for c in v.chunks(ncomp.max(1)) {
            let line: Vec<String> = c.iter().map(|x| num(*x)).collect();
            s.push_str(&line.join(" "));
            s.push('\n');
        }
        s.push_str("</DataArray>\n");
    }
}

fn array_i64(s: &mut String, name: &str, v: &[i64], bin: bool) {
    if bin {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        s.push_str(&format!("<DataArray type=\"Int64\" Name=\"{name}\" format=\"binary\">\n{}\n</DataArray>\n", encode(&bytes)));
    } else {
        s.push_str(&format!("<DataArray type=\"Int64\" Name=\"{name}\" format=\"ascii\">\n"));
        let line: Vec<String> = v.iter().map(|i| i.to_string()).collect();
        s.push_str(&line.join(" "));
        s.push_str("\n</DataArray>\n");
    }
}

fn write_data(s: &mut String, tag: &str, list: &[(String, Field)], bin: bool) {
    if list.is_empty() {
        return;
    }
    s.push_str(&format!("<{tag}>\n"));
    for (name, f) in list {
        match f {
            Field::Scalar(v) => array_f64(s, name, 1, v, bin, ""),
            Field::Vector(v) => {
                let flat: Vec<f64> = v.iter().flat_map(|p| p.iter().copied()).collect();
                array_f64(s, name, 3, &flat, bin, "");
            }
        }
    }
    s.push_str(&format!("</{tag}>\n"));
}

/// Write a ParaView collection (.pvd): for each time, the files of its parts
/// (names relative to the .pvd; part k of every time is one ParaView block,
/// e.g. part 0 the fluid and part 1 the structure).
pub fn write_pvd(path: &Path, entries: &[(f64, Vec<String>)]) -> Result<()> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
    for (t, files) in entries {
        for (part, f) in files.iter().enumerate() {
            s.push_str(&format!("<DataSet timestep=\"{}\" part=\"{part}\" file=\"{}\"/>\n", num(*t), xml_escape(f)));
        }
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    super::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn writes_a_consistent_grid() {
        let mut g = UnstructuredGrid::from_2d(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        g.add_cell(VTK_QUAD, &[0, 1, 2, 3]).unwrap();
        g.add_point_scalar("a<b", vec![1.0, 2.0, 3.0, f64::NAN]).unwrap();
        g.add_point_vector2("u", &[[0.0; 2]; 4]).unwrap();
        g.add_cell_scalar("c", vec![5.0]).unwrap();
        assert!(g.add_point_scalar("bad", vec![1.0]).is_err());
        assert!(g.add_cell(VTK_QUAD, &[0, 1, 2]).is_err());
        assert!(g.add_cell(VTK_QUAD, &[0, 1, 2, 9]).is_err());
        let x = g.to_xml();
        assert!(x.contains("NumberOfPoints=\"4\" NumberOfCells=\"1\""));
        assert!(x.contains("Name=\"a&lt;b\""));
        assert!(x.contains("NaN"));
        assert_eq!(x.matches("<DataArray").count(), 3 + 1 + 3);
    }

    #[test]
    fn binary_arrays_decode_to_the_values_and_field_data_is_written() {
        use base64::Engine;
        let mut g = UnstructuredGrid::from_2d(&[[0.5, -1.25], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        g.add_cell(VTK_QUAD, &[0, 1, 2, 3]).unwrap();
        g.add_point_scalar("p", vec![1.0, 2.0, 3.0, 4.5]).unwrap();
        g.add_field_numbers("eigenvalue", &[0.1, 2.7]);
        g.add_field_text("convention", "J x = lambda M x");
        g.format = VtkFormat::Binary;
        let x = g.to_xml();
        assert!(x.contains("header_type=\"UInt64\"") && x.contains("format=\"binary\""));
        // the points array: 8-byte length, then 12 little-endian f64
        let start = x.find("<Points>").unwrap();
        let body = x[start..].split('\n').nth(2).unwrap();
        let bytes = base64::engine::general_purpose::STANDARD.decode(body.trim()).unwrap();
        assert_eq!(u64::from_le_bytes(bytes[..8].try_into().unwrap()), 12 * 8);
        let v: Vec<f64> = bytes[8..].chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(&v[..3], &[0.5, -1.25, 0.0]);
        assert!(x.contains("<FieldData>") && x.contains("Name=\"eigenvalue\" NumberOfTuples=\"2\""));
        // the string array: its byte codes, then 0
        assert!(x.contains("74 32 120 32 61"), "J x = ... as byte codes");
    }
}
