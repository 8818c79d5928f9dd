//! `velum boundary <case.toml> --param f[,g...] (--values v1,v2,... | --range a:b:n [--log])
//! [--set ...] [--out DIR] [--shard K/N] [--chain L]` and
//! `velum boundary --merge DIR1 DIR2 ... --out DIR`.
//!
//! Resolves the case and the swept fields, opens the point store in DIR
//! ([`crate::io::store`]: finished points are kept, a changed case is refused),
//! calls [`crate::studies::boundary::boundary`] on the case's scene (kind `fsi`:
//! the channel's; kind `turek_hron`, model `fsi`: the Turek-Hron scene, whose
//! figure shows U_c and f_c, against rho_s / rho_f when the field is
//! `turek_hron.rho_s`) with each finished point saved
//! as it completes, and writes `boundary.csv` (one row per value of this
//! share, in value order), `summary.json` and `boundary_<param>.{png,svg}`.
//! Exit codes: 0 every point has an onset; 1 some point failed (its error is
//! in the CSV and the summary), or a merge misses points; 2 bad input; 3 no
//! failure but some sweep without onset.

use super::args::{BoundaryArgs, CaseArgs};
use super::progress::Reporter;
use super::Job;
use crate::case::{ProblemKind, TurekHronModel};
use crate::error::{Result, VelumError};
use crate::figures::boundary::{boundary_figure, BoundaryFigure, Quantity};
use crate::io::store::PointStore;
use crate::io::{write_atomic, write_json_atomic, Summary};
use crate::models::fsi::Fsi;
use crate::studies::boundary::{
    boundary, boundary_hash, check_values, parse_range, parse_values, plan, resolve_params, Boundary, BoundaryPoint, BoundarySpec, Method,
    ParamField, PlateScene, PointStatus, Segment, Shard,
};
use crate::studies::turek_hron::ThBoundaryScene;
use crate::studies::SolverInfo;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What store.json records besides the hash (enough to merge without the case file).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Meta {
    params: Vec<ParamField>,
    values: Vec<f64>,
    chain: usize,
    case_file: String,
    case: serde_json::Value,
    model: serde_json::Value,
    solver: serde_json::Value,
}

#[derive(Serialize)]
struct Totals {
    points: usize,
    ok: usize,
    failed: usize,
    no_onset: usize,
    missing: usize,
    corners: usize,
    computed: usize,
    resumed: usize,
    eigen_solves: usize,
    eigen_solves_per_point: f64,
    sweeps: usize,
    continued: usize,
    fallbacks: usize,
    seconds_per_point: f64,
    wall_seconds: f64,
}

#[derive(Serialize)]
struct Corner {
    index: usize,
    value: f64,
    change: String,
}

#[derive(Serialize)]
struct Results<'a> {
    params: &'a [ParamField],
    values: &'a [f64],
    chain: usize,
    shard: Shard,
    hash: &'a str,
    reference: Option<f64>,
    totals: Totals,
    corners: Vec<Corner>,
    segments: &'a [Segment],
    points: &'a [BoundaryPoint],
}

fn fmt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// boundary.csv: the field values, re_c, omega_c, branch, shape_mode, converged, eigen_solves, seconds, then status, method,
/// corner, error, criticality (supercritical / subcritical / not_decisive: Re c1 < 0 / > 0 / too small), l1 = Re c1 / omega_c.
fn write_csv(dir: &Path, b: &Boundary) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head: Vec<String> = b.params.iter().map(|p| p.field.clone()).collect();
    head.extend(
        [
            "re_c",
            "omega_c",
            "branch",
            "shape_mode",
            "converged",
            "eigen_solves",
            "seconds",
            "status",
            "method",
            "corner",
            "error",
            "criticality",
            "l1",
        ]
        .map(String::from),
    );
    let path = dir.join("boundary.csv");
    let ioe = |e: csv::Error| VelumError::Io { path: path.clone(), source: std::io::Error::other(e) };
    // the scene's description of the critical mode (Turek-Hron: u_c, f_c, ...), when it gives one
    let mode_names: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for m in b.points.iter().filter_map(|p| p.mode.as_ref()) {
            for nv in &m.values {
                if !v.contains(&nv.name) {
                    v.push(nv.name.clone());
                }
            }
        }
        v
    };
    let with_mode = b.points.iter().any(|p| p.mode.is_some());
    if with_mode {
        head.extend(mode_names.iter().cloned());
        head.extend(["mode_kind".to_string(), "mode_origin".to_string(), "mode_label".to_string()]);
    }
    w.write_record(&head).map_err(ioe)?;
    for p in &b.points {
        let mut r: Vec<String> =
            b.params.iter().map(|f| if f.integer { format!("{}", p.value as i64) } else { p.value.to_string() }).collect();
        let status = match p.status {
            PointStatus::Ok => "ok",
            PointStatus::Failed => "failed",
            PointStatus::NoOnset => "no_onset",
        };
        let method = match p.method {
            Method::Sweep => "sweep",
            Method::Continuation => "continuation",
            Method::SweepFallback => "sweep_fallback",
            Method::None => "none",
        };
        r.extend([
            fmt(p.re_c),
            fmt(p.omega_c),
            p.branch.clone().unwrap_or_default(),
            p.shape_mode.map(|k| k.to_string()).unwrap_or_default(),
            p.converged.to_string(),
            p.eigen_solves.to_string(),
            format!("{:.3}", p.seconds),
            status.into(),
            method.into(),
            p.corner.clone().unwrap_or_default(),
            p.error.clone().unwrap_or_default(),
            p.criticality.map(|c| c.as_str().to_string()).unwrap_or_default(),
            fmt(p.l1),
        ]);
        if with_mode {
            let m = p.mode.as_ref();
            r.extend(mode_names.iter().map(|n| fmt(m.and_then(|m| m.value(n)))));
            r.extend([
                m.map(|m| m.kind.clone()).unwrap_or_default(),
                m.and_then(|m| m.origin.clone()).unwrap_or_default(),
                m.map(|m| m.label.clone()).unwrap_or_default(),
            ]);
        }
        w.write_record(&r).map_err(ioe)?;
    }
    let bytes = w.into_inner().map_err(|e| VelumError::Io { path: path.clone(), source: std::io::Error::other(e.to_string()) })?;
    write_atomic(&path, &bytes)
}

fn stem(params: &[ParamField]) -> String {
    format!("boundary_{}", params.first().map(|p| p.field.replace('.', "_")).unwrap_or_default())
}

/// boundary.csv, summary.json and the figure; the exit code of the points.
fn write_outputs(
    dir: &Path,
    b: &Boundary,
    meta: &Meta,
    hash: &str,
    command: &str,
    wall: f64,
    mut warnings: Vec<String>,
    memory: Option<&crate::solvers::memory::MemoryEstimate>,
) -> Result<i32> {
    std::fs::create_dir_all(dir).map_err(|e| VelumError::io(dir, e))?;
    write_csv(dir, b)?;
    let count = |s: PointStatus| b.points.iter().filter(|p| p.status == s).count();
    let computed: Vec<&BoundaryPoint> = b.points.iter().collect();
    let solves: usize = computed.iter().map(|p| p.eigen_solves).sum();
    let expected = b
        .segments
        .iter()
        .filter(|s| s.id % b.shard.n == b.shard.k - 1)
        .map(|s| 1 + s.arms.iter().map(Vec::len).sum::<usize>())
        .sum::<usize>();
    let missing = expected.saturating_sub(b.points.len());
    let corners: Vec<Corner> =
        b.points.iter().filter_map(|p| p.corner.as_ref().map(|c| Corner { index: p.index, value: p.value, change: c.clone() })).collect();
    for p in b.points.iter().filter(|p| p.status != PointStatus::Ok) {
        warnings.push(format!("value {}: {}", p.value, p.error.clone().unwrap_or_default()));
    }
    let n = b.points.len().max(1) as f64;
    let totals = Totals {
        points: b.points.len(),
        ok: count(PointStatus::Ok),
        failed: count(PointStatus::Failed),
        no_onset: count(PointStatus::NoOnset),
        missing,
        corners: corners.len(),
        computed: b.points.len() - b.resumed,
        resumed: b.resumed,
        eigen_solves: solves,
        eigen_solves_per_point: solves as f64 / n,
        sweeps: b.points.iter().filter(|p| p.method == Method::Sweep).count(),
        continued: b.points.iter().filter(|p| p.method == Method::Continuation).count(),
        fallbacks: b.points.iter().filter(|p| p.method == Method::SweepFallback).count(),
        seconds_per_point: b.points.iter().map(|p| p.seconds).sum::<f64>() / n,
        wall_seconds: wall,
    };
    let reference = meta.params.first().and_then(|p| p.base);
    let (failed, no_onset) = (totals.failed, totals.no_onset);
    let res = Results {
        params: &b.params,
        values: &b.values,
        chain: b.chain,
        shard: b.shard,
        hash,
        reference,
        totals,
        corners,
        segments: &b.segments,
        points: &b.points,
    };
    #[derive(Serialize)]
    struct Timings {
        wall_seconds: f64,
    }
    let mut s = Summary::new(
        command,
        &meta.case,
        Path::new(&meta.case_file),
        &meta.model,
        &meta.solver,
        Timings { wall_seconds: wall },
        warnings,
        &res,
    );
    // a signal stopped the run: these are the finished points (all in the store)
    s.interrupted = super::progress::signal();
    s.memory = memory.and_then(|m| serde_json::to_value(m).ok());
    write_json_atomic(&dir.join("summary.json"), &s)?;
    let name = meta.case.pointer("/problem/name").and_then(|v| v.as_str()).unwrap_or("case").to_string();
    let level = meta.case.pointer("/mesh/level").and_then(|v| v.as_u64()).map(|l| format!(", level {l}")).unwrap_or_default();
    let fields: Vec<&str> = b.params.iter().map(|p| p.field.as_str()).collect();
    let mut fig = BoundaryFigure::re_c(
        b,
        format!("stability boundary of {name}{level}"),
        fields.join(" = "),
        b.values.iter().all(|v| *v > 0.0) && {
            let (lo, hi) = b.values.iter().fold((f64::INFINITY, 0.0f64), |a, &v| (a.0.min(v), a.1.max(v)));
            hi / lo > 4.0
        },
        reference,
    );
    if meta.case.pointer("/problem/kind").and_then(|v| v.as_str()) == Some("turek_hron") {
        // U_c and f_c of the critical mode; the solid density as the density ratio rho_s / rho_f
        fig.onset = Some(Quantity { value: "u_c".into(), label: "U_c [m/s] (mean inflow at the onset)".into() });
        fig.frequency = Some(Quantity { value: "f_c".into(), label: "f_c [Hz]".into() });
        fig.filled_kind = Some("flag".into());
        let rho_f = meta.case.pointer("/turek_hron/rho_f").and_then(|v| v.as_f64());
        if let (["turek_hron.rho_s"], Some(rho_f)) = (fields.as_slice(), rho_f) {
            fig.x_scale = 1.0 / rho_f;
            fig.xlabel = format!("density ratio rho_s / rho_f (turek_hron.rho_s / {rho_f})");
        }
    }
    boundary_figure(&fig, dir, &stem(&b.params))?;
    let ok: Vec<&BoundaryPoint> = b.points.iter().filter(|p| p.status == PointStatus::Ok).collect();
    let rng = |f: fn(&BoundaryPoint) -> Option<f64>| {
        let v: Vec<f64> = ok.iter().filter_map(|p| f(p)).collect();
        (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
    };
    let (rlo, rhi) = rng(|p| p.re_c);
    println!(
        "boundary: {} of {} values of {} (shard {}/{}): Re_c in [{rlo:.6}, {rhi:.6}], {} corner(s), {:.2} eigen solves and {:.2} s per point, {} failed, {} without onset{}",
        b.points.len(),
        b.values.len(),
        fields.join(","),
        b.shard.k,
        b.shard.n,
        res.totals.corners,
        res.totals.eigen_solves_per_point,
        res.totals.seconds_per_point,
        failed,
        no_onset,
        if missing > 0 { format!(", {missing} missing") } else { String::new() }
    );
    Ok(if failed > 0 || missing > 0 {
        1
    } else if no_onset > 0 {
        3
    } else {
        0
    })
}

fn point_line(p: &BoundaryPoint, fields: &str, n: usize) -> String {
    match p.status {
        PointStatus::Ok => format!(
            "boundary {}/{n}: {fields} = {}: Re_c = {:.8}, omega_c = {:.6}{} ({}{}), {} eigen solves, {:.1} s [{}]",
            p.index + 1,
            p.value,
            p.re_c.unwrap_or(f64::NAN),
            p.omega_c.unwrap_or(f64::NAN),
            p.mode
                .as_ref()
                .map(|m| format!(
                    ", U_c = {:.6} m/s, f_c = {:.5} Hz, {} at the onset{}",
                    m.value("u_c").unwrap_or(f64::NAN),
                    m.value("f_c").unwrap_or(f64::NAN),
                    m.kind,
                    m.origin.as_ref().map(|o| format!(", {o} origin")).unwrap_or_default()
                ))
                .unwrap_or_default(),
            p.branch.clone().unwrap_or_default(),
            p.corner.as_ref().map(|c| format!(", corner {c}")).unwrap_or_default(),
            p.eigen_solves,
            p.seconds,
            match p.method {
                Method::Sweep => "sweep",
                Method::Continuation => "continuation",
                Method::SweepFallback => "fallback sweep",
                Method::None => "-",
            }
        ),
        _ => format!("boundary {}/{n}: {fields} = {}: FAILED: {}", p.index + 1, p.value, p.error.clone().unwrap_or_default()),
    }
}

pub fn run(a: &BoundaryArgs) -> Result<i32> {
    if !a.merge.is_empty() {
        return merge(a);
    }
    let t0 = Instant::now();
    let case_path = a.case.clone().ok_or_else(|| VelumError::case("case", "velum boundary needs a case file (or --merge DIR ...)"))?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let values = match (&a.values, &a.range) {
        (Some(v), None) => {
            if a.log {
                return Err(VelumError::case("--log", "applies to --range only"));
            }
            parse_values(v)?
        }
        (None, Some(r)) => parse_range(r, a.log)?,
        (Some(_), Some(_)) => return Err(VelumError::case("--values", "give either --values or --range, not both")),
        (None, None) => return Err(VelumError::case("--values", "give the values: --values v1,v2,... or --range a:b:n")),
    };
    let ca = CaseArgs {
        case: case_path.clone(),
        set: a.set.clone(),
        out: a.out.clone(),
        quiet: a.quiet,
        figures: false,
        vtk: false,
        vtk_binary: false,
        max_memory: a.max_memory.clone(),
    };
    let mut job = Job::new(&ca, "boundary")?;
    match job.case.problem.kind {
        ProblemKind::Fsi => {}
        ProblemKind::TurekHron => {
            let model = job.case.turek_hron.as_ref().map(|t| t.model);
            if model != Some(TurekHronModel::Fsi) {
                let name = model.map(|m| format!("{m:?}").to_lowercase()).unwrap_or_default();
                return Err(VelumError::case(
                    "turek_hron.model",
                    format!("velum boundary needs the fsi model (the onset of flutter), not `{name}`"),
                ));
            }
            if job.case.track.as_ref().is_some_and(|t| t.accuracy.is_some()) {
                return Err(VelumError::case(
                    "track.accuracy",
                    "is not used by velum boundary (every point is an onset on the case's mesh level); remove it",
                ));
            }
        }
        k => return Err(VelumError::unsupported("boundary", k.as_str())),
    }
    if job.case.track.is_none() {
        return Err(VelumError::case("track", "section [track] is required by velum boundary (the sweep of each segment's root)"));
    }
    let params = resolve_params(&case_path, &a.set, &a.param)?;
    check_values(&params, &values)?;
    if a.out.is_none() {
        job.out = PathBuf::from("out").join(job.case.name()).join(stem(&params));
    }
    job.claim()?;
    job.preflight("boundary", &[])?;
    let spec = BoundarySpec { params: params.clone(), values: values.clone(), chain: a.chain };
    let hash = boundary_hash(&job.case, &spec);
    let model = match job.case.problem.kind {
        ProblemKind::TurekHron => crate::studies::turek_hron::model_info(&job.case)?,
        _ => Fsi::from_case(&job.case)?.info(),
    };
    let meta = Meta {
        params: params.clone(),
        values: values.clone(),
        chain: a.chain,
        case_file: case_path.display().to_string(),
        case: job.case.to_json(),
        model: serde_json::to_value(&model).unwrap_or_default(),
        solver: serde_json::to_value(SolverInfo::of(&job.case)).unwrap_or_default(),
    };
    let store = PointStore::open(&job.out, &hash, serde_json::to_value(&meta).unwrap_or_default())?;
    let done = store.load::<BoundaryPoint>()?;
    let fields = params.iter().map(|p| p.field.as_str()).collect::<Vec<_>>().join(",");
    let progress = Reporter::new(a.quiet);
    let n = values.len();
    if !a.quiet && !done.is_empty() {
        progress.line(&format!("boundary: {} finished point(s) in {} are kept", done.len(), job.out.display()));
    }
    let on_point = |p: &BoundaryPoint| -> Result<()> {
        store.save(p.index, p)?;
        if !a.quiet {
            progress.line(&point_line(p, &fields, n));
        }
        Ok(())
    };
    let b = match job.case.problem.kind {
        ProblemKind::TurekHron => boundary(&ThBoundaryScene, &case_path, &a.set, &spec, shard, &done, &on_point, &progress)?,
        _ => boundary(&PlateScene, &case_path, &a.set, &spec, shard, &done, &on_point, &progress)?,
    };
    if b.points.is_empty() {
        progress.line(&format!(
            "boundary: shard {}/{} has no points ({} segment(s) of --chain {}): use a smaller --chain for more shards",
            shard.k,
            shard.n,
            b.segments.len(),
            a.chain
        ));
    }
    let command = match &a.shard {
        Some(s) => format!("boundary --shard {s}"),
        None => "boundary".to_string(),
    };
    write_outputs(&job.out, &b, &meta, &hash, &command, t0.elapsed().as_secs_f64(), Vec::new(), job.memory.as_ref())
}

fn merge(a: &BoundaryArgs) -> Result<i32> {
    let t0 = Instant::now();
    if a.case.is_some() {
        return Err(VelumError::case("--merge", "takes store directories, not a case file"));
    }
    let out = a.out.clone().ok_or_else(|| VelumError::case("--out", "velum boundary --merge needs --out DIR"))?;
    let stores: Vec<PointStore> = a.merge.iter().map(|d| PointStore::read(d)).collect::<Result<_>>()?;
    let hash = stores[0].head.hash.clone();
    for s in &stores[1..] {
        if s.head.hash != hash {
            return Err(VelumError::case(
                format!("--merge {}", s.dir.display()),
                format!("holds points of another boundary (hash {}, {} has {hash})", s.head.hash, stores[0].dir.display()),
            ));
        }
    }
    let meta: Meta = serde_json::from_value(stores[0].head.meta.clone())
        .map_err(|e| VelumError::case(stores[0].dir.join("store.json").display().to_string(), format!("unreadable store head: {e}")))?;
    let mut all: std::collections::BTreeMap<usize, BoundaryPoint> = Default::default();
    for s in &stores {
        for (i, p) in s.load::<BoundaryPoint>()? {
            if let Some(q) = all.get(&i) {
                if !q.same_result(&p) {
                    return Err(VelumError::solver(
                        "boundary --merge",
                        format!("point {i} (value {}) differs between the stores (different thread counts or builds?)", p.value),
                    ));
                }
                continue;
            }
            all.insert(i, p);
        }
    }
    let dest = PointStore::open(&out, &hash, stores[0].head.meta.clone())?;
    for (i, p) in &all {
        dest.save(*i, p)?;
    }
    let mut warnings = Vec::new();
    let missing: Vec<f64> = (0..meta.values.len()).filter(|i| !all.contains_key(i)).map(|i| meta.values[i]).collect();
    if !missing.is_empty() {
        warnings.push(format!("{} value(s) missing from the stores: {missing:?}", missing.len()));
        if !a.quiet {
            eprintln!("[velum] boundary --merge: {} value(s) missing: {missing:?}", missing.len());
        }
    }
    let threads: std::collections::BTreeSet<usize> = all.values().map(|p| p.threads).collect();
    if threads.len() > 1 {
        warnings
            .push(format!("the points were computed with different rayon thread counts {threads:?}: last digits may differ from one run"));
    }
    let reference = meta.params.first().and_then(|p| p.base);
    let b = Boundary {
        params: meta.params.clone(),
        values: meta.values.clone(),
        chain: meta.chain,
        shard: Shard::ALL,
        segments: plan(&meta.values, reference, meta.chain),
        points: all.into_values().collect(),
        resumed: 0,
    };
    let b = Boundary { resumed: b.points.len(), ..b };
    write_outputs(&out, &b, &meta, &hash, "boundary --merge", t0.elapsed().as_secs_f64(), warnings, None)
}
