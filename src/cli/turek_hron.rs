//! Printing helpers of the Turek-Hron benchmark's verbs (the benchmark's
//! name, relative errors in per cent) and `velum validate
//! turek-hron-convergence` (convergence.csv: the steady quantities or the
//! flutter pair per mesh level, against the published values). The steady,
//! eigen, track and run outputs of the scene are written by the shared verbs.

use super::Job;
use crate::error::Result;
use crate::io::Progress;
use crate::studies::turek_hron as th;
use serde::Serialize;

#[derive(Serialize)]
struct Seconds {
    total_seconds: f64,
}

/// A relative error x as "+1.234 %" ("-" when absent).
pub(super) fn th_pct(x: Option<f64>) -> String {
    x.map(|e| format!("{:+.3} %", 100.0 * e)).unwrap_or_else(|| "-".into())
}

/// The benchmark's name (FSI2, CFD1, ...) of a case.
pub(super) fn th_name(case: &crate::case::Case) -> String {
    case.turek_hron.as_ref().map(|t| format!("{:?}", t.benchmark).to_uppercase()).unwrap_or_default()
}

/// `velum validate turek-hron-convergence`.
pub fn convergence(job: &Job, levels: &[u32], info: crate::models::ModelInfo) -> Result<()> {
    let r = th::convergence(&job.case, levels, &job.progress)?;
    job.progress.finish();
    let out = job.dir()?;
    out.write_records("convergence.csv", &r.levels)?;
    out.write_json(
        "summary.json",
        &job.summary("validate turek-hron-convergence", info, Seconds { total_seconds: r.total_seconds }, vec![], &r),
    )?;
    let name = th_name(&job.case);
    let last = r.levels.last();
    match (r.quantity, last) {
        ("flutter", Some(l)) => println!(
            "{name}: flutter pair at levels {:?}; finest (level {}, {} unknowns): growth {} 1/s, {} Hz; {:.1} s",
            levels,
            l.level,
            l.unknowns,
            l.growth_rate_per_s.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
            l.frequency_hz.map(|x| format!("{x:.4}")).unwrap_or("-".into()),
            r.total_seconds
        ),
        (_, Some(l)) => println!(
            "{name}: levels {:?}; finest (level {}, {} unknowns): ux {}, uy {}, drag {}, lift {} against the published values; {:.1} s",
            levels,
            l.level,
            l.unknowns,
            th_pct(l.rel_ux),
            th_pct(l.rel_uy),
            th_pct(l.rel_drag),
            th_pct(l.rel_lift),
            r.total_seconds
        ),
        _ => println!("{name}: no levels"),
    }
    Ok(())
}
