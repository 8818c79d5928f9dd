//! `velum eigen <case>`: eigenvalues about the steady state of any kind.

use super::turek_hron::th_name;
use super::Job;
use crate::assembly::{Assembled, Want};
use crate::case::ProblemKind;
use crate::error::Result;
use crate::io::matrix_market::{export_eigenproblem, scipy_recipe};
use crate::io::OutDir;
use crate::models::fsi::Fsi;
use crate::models::turek_hron::{TurekHronFsi, LENGTH_SCALE};
use crate::models::DofLabel;
use crate::studies::fsi::{label_warning, mode_shape, EigenStudy};
use crate::studies::turek_hron::{self as th, phase_aligned, ModeKind};
use crate::studies::{self, channel, invacuo, Eigen};
use crate::system::System;
use serde::Serialize;
use std::path::Path;

/// The parameter of the base state (its name with units, and its value).
#[derive(Serialize)]
struct ExportParameter {
    name: &'static str,
    value: f64,
}

/// What `--export-matrices` writes beside J.mtx and M.mtx (eigenproblem.json).
#[derive(Serialize)]
struct ExportSidecar {
    velum: &'static str,
    command: String,
    case: String,
    kind: ProblemKind,
    /// Mesh level of the model (where it has one).
    level: Option<u32>,
    /// Reynolds number of the base state (flow problems).
    re: Option<f64>,
    /// The continuation parameter of the base state (where the kind has one).
    parameter: Option<ExportParameter>,
    convention: &'static str,
    /// The unit of the eigenvalues (lambda and the shifts).
    eigenvalue_units: &'static str,
    j: &'static str,
    m: &'static str,
    unknowns: usize,
    nonzeros_j: usize,
    nonzeros_m: usize,
    /// Unknowns whose row of M is zero (pressure, mesh, constraints): M is singular.
    algebraic_unknowns: usize,
    /// dofs.csv: row/column k of J and M (1-based in the .mtx files) is dof k - 1.
    dofs: &'static str,
    dofs_columns: [&'static str; 7],
    /// Number of unknowns of each field.
    fields: std::collections::BTreeMap<&'static str, usize>,
    /// The shifts [sigma, omega] of velum's eigen solve.
    shifts: Vec<[f64; 2]>,
    /// The shift of the SciPy recipe below.
    shift: [f64; 2],
    /// velum's converged eigenvalues [sigma, omega] of this pencil, to check a recipe against.
    eigenvalues: Vec<[f64; 2]>,
    warning: &'static str,
    scipy: String,
}

#[derive(Serialize)]
struct DofRow {
    dof: usize,
    field: &'static str,
    node: usize,
    component: usize,
    /// Reference position of the dof's node (models that give one; empty otherwise).
    x: Option<f64>,
    y: Option<f64>,
    base_state: f64,
}

/// What a kind gives the export besides its system and base state.
struct ExportInfo {
    re: Option<f64>,
    level: Option<u32>,
    parameter: Option<ExportParameter>,
    eigenvalue_units: &'static str,
    labels: Vec<DofLabel>,
    /// Reference positions of the dofs' nodes (the order of `labels`).
    positions: Option<Vec<[f64; 2]>>,
    shifts: Vec<[f64; 2]>,
    /// The SciPy recipe's shift.
    recipe_shift: [f64; 2],
    eigenvalues: Vec<[f64; 2]>,
}

impl ExportInfo {
    /// Labels and converged eigenvalues; no Re, level, parameter or
    /// positions, the recipe's shift 0.05 + 2.7i (the plate's flutter pair).
    fn new(labels: Vec<DofLabel>, eigenvalues: Vec<[f64; 2]>) -> Self {
        ExportInfo {
            re: None,
            level: None,
            parameter: None,
            eigenvalue_units: "the kind's time scale (see docs/case-format.md)",
            labels,
            positions: None,
            shifts: vec![],
            recipe_shift: [0.05, 2.7],
            eigenvalues,
        }
    }
}

/// J = -K and M = C at the state q of `sys` into `dir`, with the sidecar
/// eigenproblem.json and dofs.csv (field, node, component, position and base
/// state of every unknown).
fn export(job: &Job, dir: &Path, sys: &dyn System, q: &[f64], info: ExportInfo) -> Result<()> {
    let mut a = Assembled::default();
    sys.assemble(0.0, q, &vec![0.0; q.len()], Want::MATRICES, &mut a)?;
    let case = job.args.case.display().to_string();
    let mut comments = vec![format!("velum eigen {case}")];
    if let Some(re) = info.re {
        comments.push(format!("Re = {re}"));
    }
    if let Some(p) = &info.parameter {
        comments.push(format!("parameter {} = {}", p.name, p.value));
    }
    comments.push("unknowns: see dofs.csv and eigenproblem.json beside this file".into());
    let (nonzeros_j, nonzeros_m) = export_eigenproblem(dir, sys.pattern(), &a.k, &a.c, &comments)?;
    let pattern = sys.pattern();
    let mut row_has_mass = vec![false; q.len()];
    for j in 0..pattern.ncols() {
        for k in pattern.col_ptr()[j]..pattern.col_ptr()[j + 1] {
            if a.c[k] != 0.0 {
                row_has_mass[pattern.row_idx()[k]] = true;
            }
        }
    }
    let mut fields = std::collections::BTreeMap::new();
    for l in &info.labels {
        *fields.entry(l.field).or_insert(0) += 1;
    }
    let rows: Vec<DofRow> = info
        .labels
        .iter()
        .zip(q)
        .enumerate()
        .map(|(dof, (l, &b))| {
            let p = info.positions.as_ref().and_then(|p| p.get(dof));
            DofRow { dof, field: l.field, node: l.node, component: l.component, x: p.map(|p| p[0]), y: p.map(|p| p[1]), base_state: b }
        })
        .collect();
    crate::io::write_records(&dir.join("dofs.csv"), &rows)?;
    let sidecar = ExportSidecar {
        velum: crate::io::VERSION,
        command: format!("velum eigen {case} {}", job.args.set.iter().map(|s| format!("--set {s}")).collect::<Vec<_>>().join(" ")).trim().to_string(),
        case,
        kind: job.case.problem.kind,
        level: info.level,
        re: info.re,
        parameter: info.parameter,
        convention: crate::studies::CONVENTION,
        eigenvalue_units: info.eigenvalue_units,
        j: "J.mtx",
        m: "M.mtx",
        unknowns: q.len(),
        nonzeros_j,
        nonzeros_m,
        algebraic_unknowns: row_has_mass.iter().filter(|h| !**h).count(),
        dofs: "dofs.csv",
        dofs_columns: ["dof", "field", "node", "component", "x", "y", "base_state"],
        fields,
        shifts: info.shifts,
        shift: info.recipe_shift,
        eigenvalues: info.eigenvalues,
        warning: "M is singular and nonsymmetric: scipy's eigs(J, M=M, sigma=s) assumes M symmetric positive definite and returns wrong eigenvalues; shift-invert by a LinearOperator on (J - s M)^-1 M instead (see scipy)",
        scipy: scipy_recipe(info.recipe_shift),
    };
    crate::io::write_json(&dir.join("eigenproblem.json"), &sidecar)
}

fn converged<'a>(pairs: impl Iterator<Item = (f64, f64, bool)> + 'a) -> Vec<[f64; 2]> {
    pairs.filter(|p| p.2).map(|p| [p.0, p.1]).collect()
}

fn not_converged(pairs: impl Iterator<Item = (f64, f64, f64, bool)>) -> Vec<String> {
    pairs.filter(|p| !p.3).map(|p| format!("eigenvalue {:.6e}{:+.6e}i not converged (residual_rel {:.1e})", p.0, p.1, p.2)).collect()
}

#[derive(Serialize)]
struct EigenTimings {
    assembly_seconds: f64,
    lu_seconds: f64,
    arnoldi_seconds: f64,
    total_seconds: f64,
}

#[derive(Serialize)]
struct FsiTimings {
    base_state_seconds: f64,
    assembly_seconds: f64,
    eigen_seconds: f64,
    total_seconds: f64,
}

/// One row of the FSI eigenvalues.csv.
#[derive(Serialize)]
struct FsiRow {
    sigma: f64,
    omega: f64,
    residual: f64,
    residual_rel: f64,
    converged: bool,
    structure_share: f64,
    invacuo_mode: Option<usize>,
    omega_over_invacuo: Option<f64>,
    shape_mode: Option<usize>,
    shape_overlap: Option<f64>,
    label: String,
}

/// One row of the in-vacuo eigenvalues.csv.
#[derive(Serialize)]
struct InvacuoRow {
    re: f64,
    im: f64,
    residual: f64,
    residual_rel: f64,
    converged: bool,
    kind: String,
    mode: Option<usize>,
    theory_omega: Option<f64>,
    relative_error: Option<f64>,
}

/// One row of a channel eigenvalues.csv.
#[derive(Serialize)]
struct PairRow {
    re: f64,
    im: f64,
    residual_rel: f64,
    converged: bool,
    harmonic: Option<i32>,
}

pub fn run(job: &Job, export_dir: Option<&Path>) -> Result<()> {
    let (case, args) = (&job.case, &job.args);
    match studies::eigen(case, &job.progress)? {
        Eigen::InVacuo { model, result: res } => {
            if let Some(dir) = export_dir {
                let ev = converged(res.eigenvalues.iter().map(|p| (p.re, p.im, p.converged)));
                let info = ExportInfo { shifts: res.shifts.clone(), ..ExportInfo::new(model.dof_labels(), ev) };
                export(job, dir, &*model, &res.base_state, info)?;
            }
            let out = job.dir()?;
            let rows: Vec<InvacuoRow> = res
                .eigenvalues
                .iter()
                .map(|p| InvacuoRow {
                    re: p.re,
                    im: p.im,
                    residual: p.residual,
                    residual_rel: p.residual_rel,
                    converged: p.converged,
                    kind: p.kind.to_string(),
                    mode: p.mode,
                    theory_omega: p.theory_omega,
                    relative_error: p.relative_error,
                })
                .collect();
            out.write_records("eigenvalues.csv", &rows)?;
            let (header, shape_rows, states) = invacuo::mode_shapes(&*model, &res);
            let mut vtk_ok = job.vtk();
            if vtk_ok {
                match model.vtk(&res.base_state)? {
                    Some(g) => job.write_vtk(g, &out.file("eigen_base.vtu"))?,
                    None => vtk_ok = false,
                }
            }
            for (m, qp) in &states {
                if !vtk_ok {
                    break;
                }
                if let Some(mut g) = model.vtk(qp)? {
                    if let Some(p) = res.eigenvalues.iter().find(|p| p.mode == Some(*m)) {
                        g.add_field_numbers("lambda", &[p.re, p.im]);
                    }
                    g.add_field_numbers("mode", &[*m as f64]);
                    g.add_field_text(
                        "convention",
                        "base state + 1e-3 Re(v e^(i phi)) / max|v| (phase phi making the largest entry real); lambda = i omega",
                    );
                    job.write_vtk(g, &out.file(&format!("eigen_mode{m}.vtu")))?;
                }
            }
            let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
            out.write_csv("modes.csv", &hdr, &shape_rows)?;
            let mut warnings = not_converged(res.eigenvalues.iter().map(|p| (p.re, p.im, p.residual_rel, p.converged)));
            if job.vtk() && !vtk_ok {
                warnings.push("--vtk: this model has no VTK output".to_string());
            }
            let timings = EigenTimings {
                assembly_seconds: res.assembly_seconds,
                lu_seconds: res.lu_seconds,
                arnoldi_seconds: res.arnoldi_seconds,
                total_seconds: res.total_seconds,
            };
            out.write_json("summary.json", &job.summary("eigen", model.info(), timings, warnings, &res))?;
            println!("{:>4} {:>22} {:>22} {:>9} {:>9} {:>10} {:>12}", "mode", "re", "im", "resid", "kind", "theory", "rel.err");
            for p in &res.eigenvalues {
                println!(
                    "{:>4} {:>22.14e} {:>22.14e} {:>9.1e} {:>9} {:>10} {:>12}",
                    p.mode.map(|m| m.to_string()).unwrap_or("-".into()),
                    p.re,
                    p.im,
                    p.residual_rel,
                    p.kind.to_string(),
                    p.theory_omega.map(|w| format!("{w:.6}")).unwrap_or_default(),
                    p.relative_error.map(|e| format!("{e:.2e}")).unwrap_or_default()
                );
            }
            println!(
                "assembly {:.3} s, LU {:.3} s, Arnoldi {:.3} s, total {:.3} s",
                res.assembly_seconds, res.lu_seconds, res.arnoldi_seconds, res.total_seconds
            );
            Ok(())
        }
        Eigen::OrrSommerfeld { model: pc, result: st } => {
            if let Some(dir) = export_dir {
                let ev = converged(st.pairs.iter().map(|p| (p.re, p.im, p.converged)));
                let info = ExportInfo { re: Some(pc.model.kernel.re), ..ExportInfo::new(pc.model.dof_labels(), ev) };
                export(job, dir, &pc, &pc.base_flow(), info)?;
            }
            let out = job.dir()?;
            let rows: Vec<PairRow> = st
                .pairs
                .iter()
                .map(|p| PairRow {
                    re: p.re,
                    im: p.im,
                    residual_rel: p.residual_rel,
                    converged: p.converged,
                    harmonic: Some(channel::dominant_harmonic(&pc, &p.vector).0),
                })
                .collect();
            out.write_records("eigenvalues.csv", &rows)?;
            if let Some(c) = &st.critical {
                out.write_records("bisection.csv", &c.steps)?;
            }
            let mode = &st.least_stable;
            let timings = EigenTimings {
                assembly_seconds: mode.assembly_seconds,
                lu_seconds: mode.lu_seconds,
                arnoldi_seconds: mode.arnoldi_seconds,
                total_seconds: st.total_seconds,
            };
            out.write_json("summary.json", &job.summary("eigen", pc.info(), timings, vec![], &st))?;
            if let Some(c) = &st.critical {
                println!(
                    "critical Re at alpha = {}: {:.4} ({} eigen solves){}",
                    c.alpha,
                    c.re_c,
                    c.evaluations,
                    c.relative_error_vs_orszag
                        .map(|e| format!(", Orszag {}: relative error {e:.2e}", channel::ORSZAG_RE_C))
                        .unwrap_or_default()
                );
            }
            println!(
                "Re = {}, alpha = {}: least stable lambda = {:.10} {:+.10}i (harmonic k = {}), c = {:.8} {:+.8}i{}",
                mode.re_number,
                mode.alpha,
                mode.lambda[0],
                mode.lambda[1],
                mode.harmonic,
                mode.c[0],
                mode.c[1],
                st.orszag
                    .as_ref()
                    .map(|o| format!(
                        "; Orszag c = {} {:+}i, error {:.2e} {:+.2e}i",
                        o.c_reference[0], o.c_reference[1], o.error_c_r, o.error_c_i
                    ))
                    .unwrap_or_default()
            );
            Ok(())
        }
        Eigen::Channel { model: ch, result: res } => {
            if let Some(dir) = export_dir {
                let ev = converged(res.eigenvalues.iter().map(|p| (p.re, p.im, p.converged)));
                let info = ExportInfo { re: Some(res.steady.re), level: Some(ch.mesh.level), ..ExportInfo::new(ch.model.dof_labels(), ev) };
                export(job, dir, &ch, &res.steady.state, info)?;
            }
            let out = job.dir()?;
            let rows: Vec<PairRow> = res
                .eigenvalues
                .iter()
                .map(|p| PairRow { re: p.re, im: p.im, residual_rel: p.residual_rel, converged: p.converged, harmonic: None })
                .collect();
            out.write_records("eigenvalues.csv", &rows)?;
            let timings = EigenTimings {
                assembly_seconds: res.assembly_seconds,
                lu_seconds: res.lu_seconds,
                arnoldi_seconds: res.arnoldi_seconds,
                total_seconds: res.steady.total_seconds + res.assembly_seconds + res.lu_seconds + res.arnoldi_seconds,
            };
            let warnings = not_converged(res.eigenvalues.iter().map(|p| (p.re, p.im, p.residual_rel, p.converged)));
            out.write_json("summary.json", &job.summary("eigen", ch.info(), timings, warnings, &res))?;
            for p in &res.eigenvalues {
                println!(
                    "{:>22.14e} {:>22.14e}  resid {:.1e} {}",
                    p.re,
                    p.im,
                    p.residual_rel,
                    if p.converged { "" } else { "(not converged)" }
                );
            }
            Ok(())
        }
        Eigen::TurekHron { model, result } => turek_hron(job, export_dir, model, result),
        Eigen::Fsi { model: m, result: st } => {
            if let Some(dir) = export_dir {
                let ev = converged(st.eigen.eigenvalues.iter().map(|p| (p.re, p.im, p.converged)));
                let info = ExportInfo {
                    re: Some(m.params.re),
                    level: Some(m.mesh.level),
                    parameter: Some(ExportParameter { name: "Re", value: m.params.re }),
                    eigenvalue_units: "U/H (time H/U)",
                    positions: Some(m.dof_positions()),
                    shifts: st.eigen.shifts.clone(),
                    ..ExportInfo::new(m.dof_labels(), ev)
                };
                export(job, dir, &m, &st.state, info)?;
            }
            let out = job.dir()?;
            write_fsi_outputs(&m, &st, &out, job)?;
            let res = &st.eigen;
            if args.figures {
                let title = format!("spectrum, {} at Re = {} (level {}, {} unknowns)", case.name(), m.params.re, m.mesh.level, m.n_dofs());
                crate::figures::fsi::spectrum_figure(res, &out.file("spectrum.png"), &title)?;
            }
            let mut warnings = not_converged(res.eigenvalues.iter().map(|p| (p.re, p.im, p.residual_rel, p.converged)));
            if res.flutter.is_none() {
                warnings.push("no converged structural eigenvalue found; add shifts or raise eigen.nev".into());
            }
            if let Some(w) = res.flutter.as_ref().and_then(label_warning) {
                warnings.push(w);
            }
            let timings = FsiTimings {
                base_state_seconds: st.base_state.continuation.seconds,
                assembly_seconds: res.assembly_seconds,
                eigen_seconds: res.eigen_seconds,
                total_seconds: st.total_seconds,
            };
            out.write_json("summary.json", &job.summary("eigen", m.info(), timings, warnings, &st))?;
            if !args.quiet {
                println!("Re = {}, {} unknowns; {} shifts", m.params.re, m.n_dofs(), res.shifts.len());
                println!("{:>22} {:>22} {:>9} {:>7} {:>26}", "sigma", "omega", "resid", "struct", "label");
                for p in &res.eigenvalues {
                    println!(
                        "{:>22.14e} {:>22.14e} {:>9.1e} {:>7.3} {:>26}{}{}",
                        p.re,
                        p.im,
                        p.residual_rel,
                        p.structure_share,
                        p.label.to_string(),
                        p.omega_over_invacuo.map(|r| format!("  omega/omega_vac = {r:.5}")).unwrap_or_default(),
                        p.shape_mode.zip(p.shape_overlap).map(|(k, o)| format!("  shape: mode {k} ({o:.2})")).unwrap_or_default()
                    );
                }
            }
            match &res.flutter {
                Some(f) => println!(
                    "most unstable structural pair: lambda = {:.10} {:+.10}i ({}, {}{}); base state {:.2} s, eigen {:.2} s",
                    f.re,
                    f.im,
                    f.label,
                    match f.stability {
                        crate::studies::fsi::Stability::Unstable => "UNSTABLE",
                        crate::studies::fsi::Stability::Neutral => "neutral",
                        crate::studies::fsi::Stability::Stable => "stable",
                    },
                    if f.stability == crate::studies::fsi::Stability::Neutral {
                        format!(": |sigma| below its accuracy {:.1e}", f.neutral_tolerance)
                    } else {
                        String::new()
                    },
                    st.base_state.continuation.seconds,
                    res.eigen_seconds
                ),
                None => println!("no converged structural eigenvalue (see warnings in summary.json)"),
            }
            Ok(())
        }
    }
}

/// Eigenvalues CSV, eigenvector CSVs (structure centreline, real and imaginary
/// parts) and VTK: the fluid mode and the structure's mode on its own mesh,
/// each with lambda, Re, the label and the convention in FieldData.
fn write_fsi_outputs(m: &Fsi, st: &EigenStudy, out: &OutDir, job: &Job) -> Result<()> {
    let res = &st.eigen;
    let q = &st.state;
    let rows: Vec<FsiRow> = res
        .eigenvalues
        .iter()
        .map(|p| FsiRow {
            sigma: p.re,
            omega: p.im,
            residual: p.residual,
            residual_rel: p.residual_rel,
            converged: p.converged,
            structure_share: p.structure_share,
            invacuo_mode: p.invacuo_mode,
            omega_over_invacuo: p.omega_over_invacuo,
            shape_mode: p.shape_mode,
            shape_overlap: p.shape_overlap,
            label: p.label.to_string(),
        })
        .collect();
    out.write_records("eigenvalues.csv", &rows)?;
    let base = m.centreline(q);
    for (name, p) in [("leading", &res.leading), ("flutter", &res.flutter)] {
        let Some(p) = p else { continue };
        let (re_part, im_part) = mode_shape(m, q, &p.vector);
        let rows: Vec<Vec<f64>> =
            base.iter().zip(re_part.iter().zip(&im_part)).map(|(b, (r, i))| vec![b[0], b[1], b[2], r[0], r[1], i[0], i[1]]).collect();
        out.write_csv(&format!("eigenvector_{name}.csv"), &["xi", "x", "y", "re_dx", "re_dy", "im_dx", "im_dy"], &rows)?;
        if job.vtk() {
            let grids = [
                (m.fluid_grid(0.0, q, Some(&p.vector))?, format!("eigenvector_{name}.vtu")),
                (m.structure_grid(0.0, q, Some(&p.vector))?, format!("eigenvector_{name}_structure.vtu")),
            ];
            for (mut g, file) in grids {
                g.add_field_numbers("lambda", &[p.re, p.im]);
                g.add_field_numbers("re", &[m.params.re]);
                g.add_field_numbers("structure_share", &[p.structure_share]);
                g.add_field_text("label", &p.label.to_string());
                g.add_field_text("stability", &format!("{:?}", p.stability).to_lowercase());
                g.add_field_text(
                    "convention",
                    &format!("mode field v: q(t) = q0 + Re(v exp(lambda t)), fields *_re/_im = Re v, Im v; {}", crate::studies::CONVENTION),
                );
                job.write_vtk(g, &out.file(&file))?;
            }
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct ThEigenTimings {
    base_state_seconds: f64,
    assembly_seconds: f64,
    eigen_seconds: f64,
    mode_origin_seconds: Option<f64>,
    rigid_obstacle_seconds: Option<f64>,
    total_seconds: f64,
}

/// One row of a Turek-Hron eigenvalues.csv.
#[derive(Serialize)]
struct ThPairRow<'a> {
    sigma: f64,
    omega: f64,
    growth_rate_per_s: f64,
    frequency_hz: f64,
    residual_rel: f64,
    converged: bool,
    structure_share: f64,
    kind: ModeKind,
    bending_mode: Option<usize>,
    bending_overlap: Option<f64>,
    tip_ratio_ux_uy: Option<f64>,
    label: &'a str,
}

#[derive(Serialize)]
struct PathRow {
    s: f64,
    sigma: f64,
    omega: f64,
}

#[derive(Serialize)]
struct ShapeRow {
    x_m: f64,
    dx_re: f64,
    dy_re: f64,
    dx_im: f64,
    dy_im: f64,
}

/// `velum eigen` of a Turek-Hron case: eigenvalues.csv (sigma, omega in U/D,
/// growth [1/s], f [Hz], flag energy share, bending shape), in_vacuo.csv,
/// mode_origin.csv (the coupling homotopy of the dominant pair),
/// eigenvector_dominant.csv (flag centreline); figure: the dominant mode.
fn turek_hron(job: &Job, export_dir: Option<&Path>, m: TurekHronFsi, st: th::EigenStudy) -> Result<()> {
    if let Some(dir) = export_dir {
        let ev = converged(st.scan.eigenvalues.iter().map(|p| (p.re, p.im, p.converged)));
        // the recipe's shift: velum's dominant pair (else the first shift), to two decimals
        let s = st.dominant.as_ref().map(|d| [d.re, d.im]).or(st.scan.shifts.first().copied()).unwrap_or([0.0, 0.0]);
        let info = ExportInfo {
            re: Some(m.groups.re),
            level: Some(m.mesh.level),
            parameter: Some(ExportParameter { name: "U [m/s]", value: m.params.u_mean }),
            eigenvalue_units: "U/D (time D/U; growth [1/s] = sigma U/D, f [Hz] = omega U/(2 pi D), D = 0.1 m)",
            positions: Some(m.dof_positions()),
            shifts: st.scan.shifts.clone(),
            recipe_shift: s.map(|v| (100.0 * v).round() / 100.0),
            ..ExportInfo::new(m.dof_labels(), ev)
        };
        export(job, dir, &m, &st.state, info)?;
    }
    let out = job.dir()?;
    let rows: Vec<ThPairRow> = st
        .scan
        .eigenvalues
        .iter()
        .map(|p| ThPairRow {
            sigma: p.re,
            omega: p.im,
            growth_rate_per_s: p.growth_rate_per_s,
            frequency_hz: p.frequency_hz,
            residual_rel: p.residual_rel,
            converged: p.converged,
            structure_share: p.structure_share,
            kind: p.kind,
            bending_mode: p.bending_mode,
            bending_overlap: p.bending_overlap,
            tip_ratio_ux_uy: p.tip_ratio_ux_uy,
            label: &p.label,
        })
        .collect();
    out.write_records("eigenvalues.csv", &rows)?;
    out.write_records("in_vacuo.csv", &st.in_vacuo)?;
    if let Some(o) = &st.dominant_origin {
        let rows: Vec<PathRow> = o.path.iter().map(|p| PathRow { s: p[0], sigma: p[1], omega: p[2] }).collect();
        out.write_records("mode_origin.csv", &rows)?;
    }
    if let Some(d) = &st.dominant {
        let x = phase_aligned(&m, &d.vector);
        let a = m.point_a_perturbation(&x)[1].norm().max(1e-300);
        let rows: Vec<ShapeRow> = m
            .centreline_perturbation(&x)
            .iter()
            .map(|(xr, p)| ShapeRow {
                x_m: LENGTH_SCALE * xr,
                dx_re: p[0].re / a,
                dy_re: p[1].re / a,
                dx_im: p[0].im / a,
                dy_im: p[1].im / a,
            })
            .collect();
        out.write_records("eigenvector_dominant.csv", &rows)?;
    }
    let mut warnings: Vec<String> = st
        .scan
        .eigenvalues
        .iter()
        .filter(|p| !p.converged)
        .map(|p| format!("eigenvalue {:.6e}{:+.6e}i not converged (residual_rel {:.1e})", p.re, p.im, p.residual_rel))
        .collect();
    if let Some(o) = &st.dominant_origin {
        warnings.extend(o.warnings.iter().cloned());
    }
    if st.dominant.is_none() {
        warnings.push("no converged oscillating eigenvalue; add shifts or raise eigen.nev".into());
    }
    if job.args.figures {
        match &st.dominant {
            Some(d) => crate::figures::turek_hron::eigen_mode_figure(&out, "dominant_mode", &th_name(&job.case), &m, &st.state, d)?,
            None => warnings.push("--figures: no dominant pair to draw".into()),
        }
    }
    if job.vtk() {
        write_th_vtk(job, &out, &m, &st)?;
    }
    let timings = ThEigenTimings {
        base_state_seconds: st.base_state.solve.seconds,
        assembly_seconds: st.scan.assembly_seconds,
        eigen_seconds: st.scan.eigen_seconds,
        mode_origin_seconds: st.dominant_origin.as_ref().map(|o| o.seconds),
        rigid_obstacle_seconds: st.rigid_obstacle.as_ref().map(|r| r.seconds),
        total_seconds: st.total_seconds,
    };
    out.write_json("summary.json", &job.summary("eigen", m.info(), timings, warnings, &st))?;
    let name = th_name(&job.case);
    match &st.dominant {
        Some(d) => println!(
            "{name} level {} ({} unknowns), U = {} m/s: {}: lambda = {:.6} {:+.6}i U/D (growth {:+.4} 1/s, {:.4} Hz{}), {}; {}; {:.1} s",
            st.level,
            st.unknowns,
            m.params.u_mean,
            if d.re > 0.0 { "UNSTABLE" } else { "stable" },
            d.re,
            d.im,
            d.growth_rate_per_s,
            d.frequency_hz,
            st.published
                .as_ref()
                .map(|p| format!(
                    "; published uy(A) {} Hz, ux(A) {} Hz",
                    p.uy_frequency,
                    p.ux_frequency.map(|f| f.to_string()).unwrap_or("-".into())
                ))
                .unwrap_or_default(),
            d.label,
            st.dominant_origin.as_ref().map(|o| o.description.as_str()).unwrap_or("origin not traced"),
            st.total_seconds
        ),
        None => println!("{name} level {}: no converged oscillating eigenvalue (see summary.json)", st.level),
    }
    Ok(())
}

/// `--vtk` of a Turek-Hron eigen solve: the base state (eigen_base.vtu, the
/// fluid; eigen_base_structure.vtu, the flag) and every converged pair with
/// omega >= 0, row k of eigenvalues.csv as eigenvector_k.vtu and
/// eigenvector_k_structure.vtu (the base state's fields and the mode's real
/// and imaginary parts, phase set so that duy(A) is real and positive).
fn write_th_vtk(job: &Job, out: &OutDir, m: &TurekHronFsi, st: &th::EigenStudy) -> Result<()> {
    let tag = |g: &mut crate::io::vtk::UnstructuredGrid| {
        g.add_field_numbers("u_mean_m_per_s", &[m.params.u_mean]);
        g.add_field_numbers("re", &[m.groups.re]);
        g.add_field_numbers("level", &[st.level as f64]);
    };
    for (suffix, mut g) in m.grids(0.0, &st.state, None)? {
        tag(&mut g);
        job.write_vtk(g, &out.file(&format!("eigen_base{suffix}.vtu")))?;
    }
    let dominant = st.dominant.as_ref().map(|d| [d.re, d.im]);
    for (k, p) in st.scan.eigenvalues.iter().enumerate().filter(|(_, p)| p.converged && p.im >= 0.0) {
        let x = phase_aligned(m, &p.vector);
        for (suffix, mut g) in m.grids(0.0, &st.state, Some(&x))? {
            tag(&mut g);
            g.add_field_numbers("lambda", &[p.re, p.im]);
            g.add_field_numbers("growth_rate_per_s", &[p.growth_rate_per_s]);
            g.add_field_numbers("frequency_hz", &[p.frequency_hz]);
            g.add_field_numbers("structure_share", &[p.structure_share]);
            g.add_field_text("label", &p.label);
            g.add_field_text("dominant", if dominant == Some([p.re, p.im]) { "yes" } else { "no" });
            g.add_field_text(
                "convention",
                &format!(
                    "mode field v: q(t) = q0 + Re(v exp(lambda t)), lambda in U/D, fields *_re/_im = Re v, Im v, phase: duy(A) real and positive; {}",
                    crate::studies::CONVENTION
                ),
            );
            job.write_vtk(g, &out.file(&format!("eigenvector_{k}{suffix}.vtu")))?;
        }
    }
    Ok(())
}
