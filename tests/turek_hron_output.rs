//! The Turek-Hron scene's files: `--vtk` of `velum steady`, `eigen` and `run`
//! (fluid and flag grids whose sizes are the model's meshes, finite fields,
//! the modes' complex parts) and `velum eigen --export-matrices` (J.mtx and
//! M.mtx of the model's size, one unique dofs.csv label per unknown, the
//! sidecar; the exported J and M are the in-memory ones at the base state, and
//! the sidecar's dominant eigenvalue with velum's eigenvector solves the
//! exported pencil). Level 1 (2,054 unknowns): seconds.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use velum::assembly::{Assembled, Want};
use velum::case::Case;
use velum::models::turek_hron::TurekHronFsi;
use velum::system::System;

fn load(name: &str, sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(&Path::new("cases").join(name), &s).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Run velum with `args` into a fresh directory (returned); it must exit 0.
fn velum(tag: &str, args: &[&str], extra: &[&Path]) -> PathBuf {
    let d = std::env::temp_dir().join(format!("velum-thout-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_velum")).args(args).args(extra).args(["--quiet", "--out"]).arg(&d).output().unwrap();
    assert!(out.status.success(), "velum {args:?}: {}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    d
}

/// The parts of an ASCII .vtu that the tests read.
struct Vtu {
    points: usize,
    cells: usize,
    arrays: HashMap<String, Vec<f64>>,
    texts: HashMap<String, String>,
    connectivity: Vec<usize>,
    types: Vec<u8>,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let k = format!(" {name}=\"");
    let i = tag.find(&k)? + k.len();
    Some(tag[i..i + tag[i..].find('"')?].to_string())
}

fn read_vtu(path: &Path) -> Vtu {
    let xml = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(xml.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\""), "{}", path.display());
    assert!(xml.trim_end().ends_with("</VTKFile>"), "{}: not closed", path.display());
    let piece = &xml[xml.find("<Piece ").unwrap()..];
    let piece = &piece[..piece.find('>').unwrap()];
    let n = |k: &str| attr(piece, k).unwrap().parse::<usize>().unwrap();
    let mut v = Vtu {
        points: n("NumberOfPoints"),
        cells: n("NumberOfCells"),
        arrays: HashMap::new(),
        texts: HashMap::new(),
        connectivity: vec![],
        types: vec![],
    };
    let mut rest = xml.as_str();
    while let Some(i) = rest.find("<DataArray ") {
        rest = &rest[i..];
        let head_end = rest.find('>').unwrap();
        let head = &rest[..head_end];
        let body_end = rest.find("</DataArray>").unwrap();
        let body = &rest[head_end + 1..body_end];
        assert_eq!(attr(head, "format").as_deref(), Some("ascii"), "{head}");
        let name = attr(head, "Name").unwrap_or_default();
        match (attr(head, "type").unwrap().as_str(), name.as_str()) {
            ("String", _) => {
                let bytes: Vec<u8> = body.split_whitespace().map(|t| t.parse().unwrap()).take_while(|b| *b != 0).collect();
                v.texts.insert(name, String::from_utf8(bytes).unwrap());
            }
            ("Int64", "connectivity") => v.connectivity = body.split_whitespace().map(|t| t.parse().unwrap()).collect(),
            ("UInt8", "types") => v.types = body.split_whitespace().map(|t| t.parse().unwrap()).collect(),
            ("Float64", _) => {
                let x: Vec<f64> = body.split_whitespace().map(|t| if t == "NaN" { f64::NAN } else { t.parse().unwrap() }).collect();
                v.arrays.insert(if name.is_empty() { "points".into() } else { name }, x);
            }
            _ => {}
        }
        rest = &rest[body_end..];
    }
    assert_eq!(v.arrays["points"].len(), 3 * v.points);
    assert_eq!(v.types.len(), v.cells);
    assert!(v.connectivity.iter().all(|&i| i < v.points), "{}: a cell node out of range", path.display());
    v
}

impl Vtu {
    /// A point array: `comps` components per point, all finite; its range.
    fn field(&self, name: &str, comps: usize) -> (f64, f64) {
        let x = self.arrays.get(name).unwrap_or_else(|| panic!("no array `{name}`"));
        assert_eq!(x.len(), comps * self.points, "{name}");
        assert!(x.iter().all(|v| v.is_finite()), "{name}: not finite");
        (x.iter().copied().fold(f64::INFINITY, f64::min), x.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    }
    /// The grid is the fluid mesh (Q9 cells) of `m`.
    fn is_fluid_of(&self, m: &TurekHronFsi) {
        assert_eq!((self.points, self.cells), (m.mesh.fluid.n_nodes(), m.mesh.fluid.n_elems()));
        assert!(self.types.iter().all(|&t| t == 28) && self.connectivity.len() == 9 * self.cells);
    }
    /// The grid is the flag mesh (Q9 cells) of `m`.
    fn is_flag_of(&self, m: &TurekHronFsi) {
        assert_eq!((self.points, self.cells), (m.mesh.flag.n_nodes(), m.mesh.flag.n_elements()));
        assert!(self.types.iter().all(|&t| t == 28) && self.connectivity.len() == 9 * self.cells);
    }
}

#[test]
fn steady_vtk_of_the_three_models() {
    let m = TurekHronFsi::from_case(&load("turek_hron_fsi1.toml", &["mesh.level=1"])).unwrap();
    let d = velum("steady", &["steady", "cases/turek_hron_fsi1.toml", "--set", "mesh.level=1", "--vtk"], &[]);
    let f = read_vtu(&d.join("steady.vtu"));
    f.is_fluid_of(&m);
    let (p0, p1) = f.field("pressure", 1);
    assert!(p1 - p0 > 1.0, "pressure range [{p0}, {p1}] (mu U/D)");
    let (u0, u1) = f.field("velocity", 3);
    assert!(u1 > 1.5 && u0 < 0.0, "velocity range [{u0}, {u1}]: the inflow peak 1.5 U and the recirculation");
    // the moved mesh: points are the node update of the deflected flag, not the reference nodes
    let moved = f.arrays["points"].chunks(3).zip(&m.mesh.fluid.nodes).map(|(p, r)| (p[0] - r[0]).hypot(p[1] - r[1])).fold(0.0, f64::max);
    assert!(moved > 1e-3 && moved < 0.1, "largest mesh displacement {moved} D");
    let s = read_vtu(&d.join("steady_structure.vtu"));
    s.is_flag_of(&m);
    // FSI1: uy(A) = 8.2e-4 m = 8.2e-3 D, the largest displacement
    let (_, dy) = s.field("displacement", 3);
    assert!(dy > 5e-3 && dy < 1.2e-2, "largest displacement component {dy} D");
    // the CFD model: the fluid alone on the reference mesh; the CSM model: the flag with its stresses
    let d = velum("steady_cfd", &["steady", "cases/turek_hron_cfd1.toml", "--set", "mesh.level=1", "--vtk"], &[]);
    let c = read_vtu(&d.join("steady.vtu"));
    c.is_fluid_of(&m);
    assert!(c.field("pressure", 1).1 > 1.0);
    assert!(!d.join("steady_structure.vtu").exists());
    let d = velum("steady_csm", &["steady", "cases/turek_hron_csm1.toml", "--set", "mesh.level=1", "--vtk"], &[]);
    let s = read_vtu(&d.join("steady_structure.vtu"));
    s.is_flag_of(&m);
    let (dmin, _) = s.field("displacement", 3);
    assert!(dmin < -0.5, "CSM1 sags by uy(A) = -0.066 m = -0.66 D: {dmin}");
    s.field("von_mises", 1);
    assert!(!d.join("steady.vtu").exists());
}

/// Row k of a matrix-market file as (row, col, value), 0-based, with its size.
fn read_mtx(path: &Path) -> (usize, Vec<(usize, usize, f64)>) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("%%MatrixMarket matrix coordinate real general"));
    let mut lines = text.lines().filter(|l| !l.starts_with('%'));
    let size: Vec<usize> = lines.next().unwrap().split_whitespace().map(|t| t.parse().unwrap()).collect();
    assert_eq!(size[0], size[1]);
    let e: Vec<(usize, usize, f64)> = lines
        .map(|l| {
            let t: Vec<&str> = l.split_whitespace().collect();
            (t[0].parse::<usize>().unwrap() - 1, t[1].parse::<usize>().unwrap() - 1, t[2].parse().unwrap())
        })
        .collect();
    assert_eq!(e.len(), size[2]);
    (size[0], e)
}

/// y = A x for triplets.
fn apply<T: Copy + std::ops::Mul<f64, Output = T> + std::ops::AddAssign + Default>(a: &[(usize, usize, f64)], x: &[T]) -> Vec<T> {
    let mut y = vec![T::default(); x.len()];
    for &(i, j, v) in a {
        y[i] += x[j] * v;
    }
    y
}

#[test]
fn eigen_vtk_and_export_of_fsi2_level_1() {
    let case = load("turek_hron_fsi2.toml", &["mesh.level=1"]);
    let (m, st) = velum::studies::turek_hron::eigen(&case, &velum::io::Silent).unwrap();
    let mm = std::env::temp_dir().join(format!("velum-thout-{}-mm", std::process::id()));
    let _ = std::fs::remove_dir_all(&mm);
    let d =
        velum("eigen", &["eigen", "cases/turek_hron_fsi2.toml", "--set", "mesh.level=1", "--vtk", "--export-matrices"], &[mm.as_path()]);
    // the base state and every converged pair with omega >= 0 (row k of eigenvalues.csv)
    read_vtu(&d.join("eigen_base.vtu")).is_fluid_of(&m);
    read_vtu(&d.join("eigen_base_structure.vtu")).is_flag_of(&m);
    let dom = st.dominant.as_ref().expect("a dominant pair at level 1");
    let mut written = 0;
    for (k, p) in st.scan.eigenvalues.iter().enumerate() {
        let file = d.join(format!("eigenvector_{k}.vtu"));
        assert_eq!(file.exists(), p.converged && p.im >= 0.0, "{}", file.display());
        if !file.exists() {
            continue;
        }
        written += 1;
        if (p.re, p.im) != (dom.re, dom.im) {
            continue;
        }
        let f = read_vtu(&file);
        f.is_fluid_of(&m);
        let l = &f.arrays["lambda"];
        assert!((l[0] - p.re).abs() < 1e-10 && (l[1] - p.im).abs() < 1e-9, "lambda {l:?}, ASCII to 11 digits");
        assert_eq!(f.texts["dominant"], "yes");
        for part in ["re", "im"] {
            let (a, b) = f.field(&format!("eigen_pressure_{part}"), 1);
            assert!(b - a > 0.0, "eigen_pressure_{part}: zero range");
            f.field(&format!("eigen_velocity_{part}"), 3);
            f.field(&format!("eigen_displacement_{part}"), 3);
        }
        let s = read_vtu(&d.join(format!("eigenvector_{k}_structure.vtu")));
        s.is_flag_of(&m);
        // phase: duy(A) real and positive, so the flag's real part moves and its imaginary part is smaller at A
        let (lo, hi) = s.field("mode_displacement_re", 3);
        assert!(hi > 0.0 && hi - lo > 0.0);
        s.field("mode_displacement_im", 3);
        s.field("mode_velocity_re", 3);
    }
    assert!(written >= 3, "{written} mode files");

    // the export: sizes, labels, the sidecar
    let n = m.n_dofs();
    let (nj, j) = read_mtx(&mm.join("J.mtx"));
    let (nm, mmat) = read_mtx(&mm.join("M.mtx"));
    assert_eq!((nj, nm), (n, n));
    let mut rdr = csv::Reader::from_path(mm.join("dofs.csv")).unwrap();
    assert_eq!(rdr.headers().unwrap().iter().collect::<Vec<_>>(), ["dof", "field", "node", "component", "x", "y", "base_state"]);
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), n);
    let labels: HashSet<(String, String, String)> = rows.iter().map(|r| (r[1].to_string(), r[2].to_string(), r[3].to_string())).collect();
    assert_eq!(labels.len(), n, "labels not unique");
    let fields: HashSet<&str> = rows.iter().map(|r| &r[1]).collect();
    assert_eq!(fields, HashSet::from(["fluid_velocity", "pressure", "flag"]));
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[0].parse::<usize>().unwrap(), k);
        let (x, y): (f64, f64) = (r[4].parse().unwrap(), r[5].parse().unwrap());
        assert!((0.0..=25.0).contains(&x) && (0.0..=4.1).contains(&y), "dof {k} at ({x}, {y})");
    }
    // the flag's unknowns sit on the flag's nodes (x from the cylinder's arc to the tip at 6 D)
    assert!(rows.iter().filter(|r| &r[1] == "flag").all(|r| r[4].parse::<f64>().unwrap() > 2.2));
    let side: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(mm.join("eigenproblem.json")).unwrap()).unwrap();
    assert_eq!(side["unknowns"].as_u64(), Some(n as u64));
    assert_eq!(side["level"].as_u64(), Some(1));
    assert_eq!(side["kind"], "turek_hron");
    assert_eq!(side["parameter"]["value"].as_f64(), Some(1.0));
    assert_eq!(side["re"].as_f64(), Some(100.0));
    assert_eq!(side["nonzeros_j"].as_u64(), Some(j.len() as u64));
    assert_eq!(side["shifts"].as_array().unwrap().len(), st.scan.shifts.len());
    let total: u64 = side["fields"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(total as usize, n);
    let shift = [side["shift"][0].as_f64().unwrap(), side["shift"][1].as_f64().unwrap()];
    assert!((shift[0] - dom.re).abs() <= 0.005 && (shift[1] - dom.im).abs() <= 0.005, "recipe shift {shift:?}");
    assert!(side["scipy"].as_str().unwrap().contains(&format!("s = {} + {}j", shift[0], shift[1])));

    // the base state of dofs.csv is the study's; at it, the exported J = -K and M = C
    let q: Vec<f64> = rows.iter().map(|r| r[6].parse().unwrap()).collect();
    assert!(q.iter().zip(&st.state).all(|(a, b)| a == b), "dofs.csv base_state differs from the steady state");
    let mut a = Assembled::default();
    m.assemble(0.0, &q, &vec![0.0; n], Want::MATRICES, &mut a).unwrap();
    let pat = m.pattern();
    let x: Vec<f64> = (0..n).map(|i| ((i * 7919) % 1013) as f64 / 1013.0 - 0.5).collect();
    let (mut kx, mut cx) = (vec![0.0; n], vec![0.0; n]);
    for c in 0..n {
        for k in pat.col_ptr()[c]..pat.col_ptr()[c + 1] {
            kx[pat.row_idx()[k]] += a.k[k] * x[c];
            cx[pat.row_idx()[k]] += a.c[k] * x[c];
        }
    }
    let (jx, mx) = (apply(&j, &x), apply(&mmat, &x));
    let err = |u: &[f64], v: &[f64]| {
        u.iter().zip(v).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / v.iter().map(|b| b.abs()).fold(0.0, f64::max)
    };
    let ej = err(&jx, &kx.iter().map(|v| -v).collect::<Vec<_>>());
    let em = err(&mx, &cx);
    println!("exported against in-memory: J x {ej:.1e}, M x {em:.1e} (relative max-norm)");
    assert!(ej < 1e-15 && em < 1e-15, "J x against -K x: {ej:.1e}, M x against C x: {em:.1e}");

    // the sidecar's eigenvalue nearest the dominant pair, with velum's eigenvector, on the exported pencil
    let lam = side["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| faer::c64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .min_by(|a, b| (a - faer::c64::new(dom.re, dom.im)).norm().total_cmp(&(b - faer::c64::new(dom.re, dom.im)).norm()))
        .unwrap();
    let v = &dom.vector;
    let (jv, mv) = (apply(&j, v), apply(&mmat, v));
    let r: f64 = jv.iter().zip(&mv).map(|(a, b)| (a - lam * b).norm_sqr()).sum::<f64>().sqrt();
    let jn: f64 = jv.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
    println!("lambda = {lam}: ||J v - lambda M v|| / ||J v|| = {:.1e} on the exported pencil", r / jn);
    assert!(r / jn < 1e-8, "||J v - lambda M v|| / ||J v|| = {:.1e}", r / jn);
    let _ = std::fs::remove_dir_all(&mm);
}

#[test]
fn run_vtk_writes_a_series_of_fluid_and_flag_grids() {
    let m = TurekHronFsi::from_case(&load("turek_hron_fsi2.toml", &["mesh.level=1"])).unwrap();
    let d = velum(
        "run",
        &[
            "run",
            "cases/turek_hron_fsi2.toml",
            "--set",
            "mesh.level=1",
            "--set",
            "time.steps=4",
            "--set",
            "time.dt=0.01",
            "--set",
            "time.vtk_every=2",
            "--vtk",
        ],
        &[],
    );
    let pvd = std::fs::read_to_string(d.join("run.pvd")).unwrap();
    // the start and steps 2 and 4, each a fluid and a flag part
    assert_eq!(pvd.matches("<DataSet ").count(), 6, "{pvd}");
    for (k, t) in [(0, 0.0), (1, 0.02), (2, 0.04)] {
        let f = read_vtu(&d.join(format!("run_{k:04}.vtu")));
        f.is_fluid_of(&m);
        assert!((f.arrays["time"][0] - t).abs() < 1e-12);
        f.field("velocity", 3);
        // from rest with the ramp (1 - cos(pi t / 2 s))/2 of the inflow u = 6 y (H - y)/H^2 (mean 1, H = 4.1 D)
        let ramp = 0.5 * (1.0 - (std::f64::consts::PI * t / 2.0).cos());
        let (pts, vel) = (&f.arrays["points"], &f.arrays["velocity"]);
        let inlet: Vec<usize> = (0..f.points).filter(|&i| pts[3 * i] == 0.0).collect();
        assert!(inlet.len() > 5);
        for i in inlet {
            let y = pts[3 * i + 1];
            assert!((vel[3 * i] - ramp * 6.0 * y * (4.1 - y) / (4.1 * 4.1)).abs() < 1e-12, "t = {t}: inflow at y = {y}");
        }
        f.field("pressure", 1);
        read_vtu(&d.join(format!("run_{k:04}_structure.vtu"))).is_flag_of(&m);
        assert!(pvd.contains(&format!("file=\"run_{k:04}_structure.vtu\"")));
    }
}

/// The mode fields of the grids are the linearisation of the state's fields:
/// sample(q0 + v) - sample(q0) = sample_perturbation(v) for the fluid's
/// positions (the node update of the flag), velocities and pressure and the
/// flag's positions and velocities.
#[test]
fn mode_fields_are_the_linearised_state_fields() {
    let m = TurekHronFsi::from_case(&load("turek_hron_fsi2.toml", &["mesh.level=1"])).unwrap();
    let q0 = m.initial_guess();
    let v: Vec<f64> = (0..q0.len()).map(|i| 1e-3 * ((i as f64) * 0.7).sin()).collect();
    let q1: Vec<f64> = q0.iter().zip(&v).map(|(a, b)| a + b).collect();
    let (s0, s1, dv) = (m.sample_fields(0.0, &q0), m.sample_fields(0.0, &q1), m.sample_perturbation(&v));
    let diff = |a: &[[f64; 2]], b: &[[f64; 2]], d: &[[f64; 2]]| {
        assert!(d.iter().any(|z| z[0].abs() + z[1].abs() > 1e-6), "a zero perturbation");
        a.iter().zip(b).zip(d).fold(0.0f64, |e, ((x, y), z)| e.max((y[0] - x[0] - z[0]).abs()).max((y[1] - x[1] - z[1]).abs()))
    };
    assert!(diff(&s0.pos, &s1.pos, &dv.pos) < 1e-14, "positions");
    assert!(diff(&s0.vel, &s1.vel, &dv.vel) < 1e-14, "velocities");
    assert!(diff(&s0.structure_pos, &s1.structure_pos, &dv.structure_pos) < 1e-14, "flag positions");
    assert!(diff(&s0.structure_vel, &s1.structure_vel, &dv.structure_vel) < 1e-14, "flag velocities");
    let dp = s0.pressure.iter().zip(&s1.pressure).zip(&dv.pressure).fold(0.0f64, |e, ((x, y), z)| e.max((y - x - z).abs()));
    assert!(dp < 1e-14 && dv.pressure.iter().any(|p| p.abs() > 1e-6), "pressure {dp}");
    assert_eq!(s0.structure_ref, (0..m.mesh.flag.n_nodes()).map(|i| m.mesh.flag.coords(i)).collect::<Vec<_>>());
}
