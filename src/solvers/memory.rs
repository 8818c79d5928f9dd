//! Peak-memory estimate of a command, made after the symbolic LU analysis
//! and before any numeric factorisation, and its check against the memory
//! available.
//!
//! Symbols: n unknowns; a = nnz of the shared pattern of J and M; F from
//! [`SymbolicFactor::fill_bound`] with E = 2F - n the L + U entries: for
//! faer's supernodal LU F is the entries of chol(A^T A) in its column order
//! (L and U are stored on that structure); for the multifrontal LU, E is its
//! fronts' L + U entries before delayed pivots; m the Krylov
//! dimension; k the shift-invert solves that run at once (one per shift, at
//! most one per rayon thread); r the resident memory when the estimate is made
//! (the model, its mesh and pattern, read from /proc/self/status).
//!
//! ```text
//! real LU         R = 8 E + 4 a 8                 values of L, U; A, A^T values, A^T indices, the kept copy
//! complex LU      Z = 16 E + (3 16 + 8) a         the same in c64
//! Krylov basis    K = 16 n (m + 1) + 16 m^2       per concurrent solve
//! assembly        S = 2 8 a + 8 a + 12 8 n        K and C values, their pattern, the state vectors
//! peak            P = r + j (S + R + k (Z + K))
//! ```
//! with j the models solved at once (`boundary`: one point per rayon thread, k = 1).
//! The real LU stays allocated while the complex ones run (its storage is kept
//! for the next Newton step, [`crate::solvers::linear::Spares`]), so the terms add.
//! The limit is `--max-memory` when given, else MemAvailable of /proc/meminfo;
//! above it the command stops with [`VelumError::Memory`] before allocating.
//! Measured against the peak resident size (`/usr/bin/time -v`) in
//! docs/reliability.md.

use crate::error::{Result, VelumError};
use crate::solvers::linear::SymbolicFactor;
use serde::Serialize;

const MIB: f64 = 1024.0 * 1024.0;

/// The estimate of one command (written into summary.json as `memory`).
#[derive(Debug, Clone, Serialize)]
pub struct MemoryEstimate {
    /// What was estimated ("mesh level 3 of plate_fsi").
    pub what: String,
    pub unknowns: usize,
    pub pattern_nonzeros: usize,
    /// Entries of L and U together (E = 2F - n); None without a fill bound.
    pub lu_entries: Option<usize>,
    pub concurrent_complex_solves: usize,
    pub krylov_dim: usize,
    pub parallel_models: usize,
    pub resident_mib: f64,
    pub assembly_mib: f64,
    pub real_lu_mib: f64,
    pub complex_lu_mib: f64,
    pub krylov_mib: f64,
    /// P: the estimated peak.
    pub estimate_mib: f64,
    /// The limit it was checked against, and where it came from.
    pub limit_mib: Option<f64>,
    pub limit_source: String,
}

/// What the command will run at once.
#[derive(Debug, Clone, Copy)]
pub struct Workload {
    /// Complex shift-invert solves at once (0: a real-only command such as `steady`).
    pub concurrent_complex: usize,
    /// Krylov dimension of each.
    pub krylov_dim: usize,
    /// Models solved at once, each with its own factorisations (`boundary`'s
    /// points on the rayon threads); 1 for the other commands.
    pub parallel: usize,
}

/// Resident memory of this process now (VmRSS), bytes; None off Linux.
pub(crate) fn resident_bytes() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    kib_field(&s, "VmRSS:")
}

/// MemAvailable of /proc/meminfo, bytes; None off Linux.
pub(crate) fn available_bytes() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    kib_field(&s, "MemAvailable:")
}

fn kib_field(text: &str, key: &str) -> Option<f64> {
    let l = text.lines().find(|l| l.starts_with(key))?;
    let kib: f64 = l[key.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024.0)
}

/// Parse a memory size: `512M`, `3G`, `3.5GiB`, `2048` (MiB), `1T`; bytes.
pub fn parse_size(s: &str) -> Result<f64> {
    let t = s.trim();
    let bad = || VelumError::case("--max-memory", format!("`{s}` is not a size (e.g. 512M, 3G, 2048 for MiB)"));
    let lower = t.to_ascii_lowercase();
    let num_end = lower.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(lower.len());
    let (num, unit) = lower.split_at(num_end);
    let x: f64 = num.parse().map_err(|_| bad())?;
    let mult = match unit.trim().trim_end_matches("ib").trim_end_matches('b') {
        "" | "m" => MIB,
        "k" => 1024.0,
        "g" => MIB * 1024.0,
        "t" => MIB * 1024.0 * 1024.0,
        _ => return Err(bad()),
    };
    if !(x.is_finite() && x > 0.0) {
        return Err(bad());
    }
    Ok(x * mult)
}

/// The estimate for a system of `n` unknowns on the analysed pattern `sym`.
pub fn estimate(what: &str, sym: &SymbolicFactor, w: Workload) -> MemoryEstimate {
    let n = sym.pattern.nrows();
    let a = sym.pattern.row_idx().len() as f64;
    let nf = n as f64;
    let e = sym.fill_bound().map(|f| (2 * f).saturating_sub(n));
    // without a fill bound (faer's high-level path): the AMD-order fill seen on velum's Jacobians, ~25 a
    let ef = e.map(|e| e as f64).unwrap_or(25.0 * a);
    let real = 8.0 * ef + 4.0 * 8.0 * a;
    let complex = 16.0 * ef + (3.0 * 16.0 + 8.0) * a;
    let m = w.krylov_dim as f64;
    let krylov = 16.0 * nf * (m + 1.0) + 16.0 * m * m;
    let assembly = 3.0 * 8.0 * a + 12.0 * 8.0 * nf;
    let resident = resident_bytes().unwrap_or(0.0);
    let k = w.concurrent_complex as f64;
    let j = w.parallel.max(1) as f64;
    let total = resident + j * (assembly + real + k * (complex + krylov));
    MemoryEstimate {
        what: what.to_string(),
        unknowns: n,
        pattern_nonzeros: a as usize,
        lu_entries: e,
        concurrent_complex_solves: w.concurrent_complex,
        krylov_dim: w.krylov_dim,
        resident_mib: resident / MIB,
        parallel_models: w.parallel.max(1),
        assembly_mib: j * assembly / MIB,
        real_lu_mib: j * real / MIB,
        complex_lu_mib: j * k * complex / MIB,
        krylov_mib: j * k * krylov / MIB,
        estimate_mib: total / MIB,
        limit_mib: None,
        limit_source: String::new(),
    }
}

/// The estimate `up` levels above the one of `e2`, from the growth between
/// the estimates `e1` and `e2` of two consecutive levels (each term grown by
/// its own ratio per level; the resident memory above `base`, the process
/// before any model was built, by the ratio of unknowns). For refusing a
/// level whose mesh alone would not fit, before it is built.
pub fn extrapolate(e1: &MemoryEstimate, e2: &MemoryEstimate, up: u32, base_bytes: f64, what: &str) -> MemoryEstimate {
    let g = |a: f64, b: f64| if a > 0.0 && b > 0.0 { b * (b / a).powi(up as i32) } else { b };
    let gu = |a: usize, b: usize| g(a as f64, b as f64).min(usize::MAX as f64 / 2.0) as usize;
    let base = base_bytes / MIB;
    let n_ratio = (e2.unknowns as f64 / (e1.unknowns.max(1) as f64)).powi(up as i32);
    let resident = base + (e2.resident_mib - base).max(0.0) * n_ratio;
    let (assembly, real, complex, krylov) = (
        g(e1.assembly_mib, e2.assembly_mib),
        g(e1.real_lu_mib, e2.real_lu_mib),
        g(e1.complex_lu_mib, e2.complex_lu_mib),
        g(e1.krylov_mib, e2.krylov_mib),
    );
    MemoryEstimate {
        what: what.to_string(),
        unknowns: gu(e1.unknowns, e2.unknowns),
        pattern_nonzeros: gu(e1.pattern_nonzeros, e2.pattern_nonzeros),
        lu_entries: match (e1.lu_entries, e2.lu_entries) {
            (Some(a), Some(b)) => Some(gu(a, b)),
            _ => None,
        },
        resident_mib: resident,
        assembly_mib: assembly,
        real_lu_mib: real,
        complex_lu_mib: complex,
        krylov_mib: krylov,
        estimate_mib: resident + assembly + real + complex + krylov,
        limit_mib: None,
        limit_source: String::new(),
        ..e2.clone()
    }
}

/// Check `est` against `max_bytes` (`--max-memory`) or, without it,
/// MemAvailable; records the limit in the estimate. [`VelumError::Memory`]
/// when the estimate is above the limit.
pub fn check(est: &mut MemoryEstimate, max_bytes: Option<f64>) -> Result<()> {
    let (limit, source) = match max_bytes {
        Some(b) => (Some(b), "--max-memory".to_string()),
        None => (available_bytes(), "MemAvailable of /proc/meminfo".to_string()),
    };
    est.limit_mib = limit.map(|b| b / MIB);
    est.limit_source = if limit.is_some() { source } else { "none (no /proc/meminfo)".into() };
    if let Some(l) = est.limit_mib {
        if est.estimate_mib > l {
            return Err(VelumError::Memory {
                what: format!("{} ({} unknowns)", est.what, est.unknowns),
                estimate_mib: est.estimate_mib,
                limit_mib: l,
                limit_source: est.limit_source.clone(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_binary_units() {
        assert_eq!(parse_size("512M").unwrap(), 512.0 * MIB);
        assert_eq!(parse_size("3G").unwrap(), 3.0 * 1024.0 * MIB);
        assert_eq!(parse_size("2.5GiB").unwrap(), 2.5 * 1024.0 * MIB);
        assert_eq!(parse_size("2048").unwrap(), 2048.0 * MIB);
        assert_eq!(parse_size("64k").unwrap(), 65536.0);
        for bad in ["", "x", "-1G", "0", "3Q", "nan"] {
            assert_eq!(parse_size(bad).unwrap_err().exit_code(), 2, "{bad}");
        }
    }
}
