//! The case parser and `--set` under a fuzzer (issue 23): every shipped case
//! file mutated (deleted, duplicated and swapped lines, random bytes, a cut
//! at a random byte, numbers replaced by 0, -1, nan, inf, 1e308, huge
//! integers, values of the wrong type, random `--set` overrides), in process
//! through `Case::from_toml_str`, as `velum` loads a case. Each variant must
//! give either a valid case (whose numbers are all finite) or a
//! `VelumError::Case` naming a field or a line (the CLI's exit 2); no panic
//! (`catch_unwind`) and no hang (each variant timed, at most 2 s).
//! Deterministic (a fixed xorshift seed); the count and the time are printed.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};
use velum::case::Case;
use velum::VelumError;

/// xorshift64*: reproducible without a crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Values that stress a field: zero, negatives, non-finite, huge, wrong types.
const NASTY: &[&str] = &[
    "0",
    "-1",
    "-0.0",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "99999999999999999999",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "18446744073709551615",
    "\"text\"",
    "\"\"",
    "true",
    "[]",
    "[1, 2]",
    "[nan]",
    "[-1, 1e308]",
    "{ a = 1 }",
    "1979-05-27",
    "0x10",
    "1_000",
];

/// Spans of the numbers in a line (after a `=` or inside `[...]`).
fn number_spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let Some(eq) = line.find('=') else { return vec![] };
    let mut v = Vec::new();
    let mut i = eq + 1;
    while i < b.len() {
        if b[i] == b'#' {
            break;
        }
        if b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b"._+-".contains(&b[i])) {
                i += 1;
            }
            v.push((s, i));
        } else {
            i += 1;
        }
    }
    v
}

/// The `section.field` keys of a case text (for `--set`).
fn keys(text: &str) -> Vec<String> {
    let mut sec = String::new();
    let mut out = Vec::new();
    for l in text.lines() {
        let l = l.trim();
        if l.starts_with('[') && l.ends_with(']') {
            sec = l.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((k, _)) = l.split_once('=') {
            if !l.starts_with('#') && !sec.is_empty() {
                out.push(format!("{sec}.{}", k.trim()));
            }
        }
    }
    out
}

/// One mutated variant: (text, overrides, what was done).
fn mutate(rng: &mut Rng, text: &str, keys: &[String]) -> (String, Vec<String>, String) {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len().max(1);
    let mut sets = Vec::new();
    let what;
    match rng.below(9) {
        0 => {
            let i = rng.below(n);
            what = format!("delete line {}", i + 1);
            if i < lines.len() {
                lines.remove(i);
            }
        }
        1 => {
            let i = rng.below(n);
            what = format!("duplicate line {}", i + 1);
            if i < lines.len() {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
        }
        2 => {
            let (i, j) = (rng.below(n), rng.below(n));
            what = format!("swap lines {} and {}", i + 1, j + 1);
            if i < lines.len() && j < lines.len() {
                lines.swap(i, j);
            }
        }
        3 => {
            // random bytes (as chars) into a random line
            let i = rng.below(n);
            let k = 1 + rng.below(4);
            let junk: String = (0..k).map(|_| char::from((rng.next() % 128) as u8)).collect();
            what = format!("insert {junk:?} into line {}", i + 1);
            if let Some(l) = lines.get_mut(i) {
                let mut p = rng.below(l.len() + 1);
                while !l.is_char_boundary(p) {
                    p -= 1;
                }
                l.insert_str(p, &junk);
            }
        }
        4 => {
            let full = lines.join("\n");
            let mut p = rng.below(full.len() + 1);
            while !full.is_char_boundary(p) {
                p -= 1;
            }
            what = format!("cut at byte {p}");
            lines = full[..p].lines().map(String::from).collect();
        }
        5 | 6 => {
            // a number replaced by a nasty value
            let cands: Vec<(usize, (usize, usize))> =
                lines.iter().enumerate().flat_map(|(i, l)| number_spans(l).into_iter().map(move |s| (i, s))).collect();
            let v = *rng.pick(NASTY);
            if cands.is_empty() {
                what = "no number".into();
            } else {
                let (i, (a, b)) = *rng.pick(&cands);
                what = format!("line {}: {} -> {v}", i + 1, &lines[i][a..b]);
                lines[i].replace_range(a..b, v);
            }
        }
        7 => {
            // a whole value replaced (wrong type, non-finite, ...)
            let cands: Vec<usize> =
                lines.iter().enumerate().filter(|(_, l)| l.contains('=') && !l.trim_start().starts_with('#')).map(|(i, _)| i).collect();
            let v = *rng.pick(NASTY);
            if cands.is_empty() {
                what = "no value".into();
            } else {
                let i = *rng.pick(&cands);
                let k = lines[i].split_once('=').map(|(k, _)| k.to_string()).unwrap_or_default();
                what = format!("line {}: {} = {v}", i + 1, k.trim());
                lines[i] = format!("{k}= {v}");
            }
        }
        _ => {
            // one to three --set overrides of existing (or mangled) fields
            for _ in 0..1 + rng.below(3) {
                let k = if keys.is_empty() || rng.below(8) == 0 { "mesh.nosuch".to_string() } else { rng.pick(keys).clone() };
                let v = *rng.pick(NASTY);
                let s = match rng.below(10) {
                    0 => k.clone(),
                    1 => format!("{k}.sub={v}"),
                    2 => format!(".{k}={v}"),
                    _ => format!("{k}={v}"),
                };
                sets.push(s);
            }
            what = format!("--set {sets:?}");
        }
    }
    (lines.join("\n") + "\n", sets, what)
}

/// The first non-finite number in a resolved case, with its path.
fn non_finite(case: &Case) -> Option<String> {
    fn walk(v: &toml::Value, path: &str) -> Option<String> {
        match v {
            toml::Value::Float(x) if !x.is_finite() => Some(format!("{path} = {x}")),
            toml::Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| walk(x, &format!("{path}[{i}]"))),
            toml::Value::Table(t) => t.iter().find_map(|(k, x)| walk(x, &format!("{path}.{k}"))),
            _ => None,
        }
    }
    match toml::Value::try_from(case) {
        Ok(v) => walk(&v, "case"),
        Err(e) => Some(format!("the resolved case does not serialise: {e}")),
    }
}

#[test]
fn mutated_case_files_load_or_fail_with_a_case_error() {
    let mut files: Vec<_> =
        std::fs::read_dir("cases").unwrap().flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    files.sort();
    assert!(files.len() >= 10, "{files:?}");
    // the detector of accepted non-finite numbers sees one
    let mut c = Case::load(std::path::Path::new("cases/fsi_beam1d.toml"), &[]).unwrap();
    assert!(non_finite(&c).is_none());
    if let Some(t) = c.track.as_mut() {
        t.re_tol = f64::NAN;
    }
    assert!(non_finite(&c).is_some_and(|s| s.contains("re_tol")), "{:?}", non_finite(&c));
    let per_file = 10_000 / files.len() + 1;
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let t0 = Instant::now();
    let (mut n, mut valid, mut slowest) = (0usize, 0usize, Duration::ZERO);
    let mut failures = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let ks = keys(&text);
        // the file itself loads
        Case::from_toml_str(&text, &f.display().to_string(), &[]).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        for _ in 0..per_file {
            let (t, sets, what) = mutate(&mut rng, &text, &ks);
            let tv = Instant::now();
            let r = catch_unwind(AssertUnwindSafe(|| Case::from_toml_str(&t, "fuzz.toml", &sets)));
            let dt = tv.elapsed();
            slowest = slowest.max(dt);
            n += 1;
            let bad = match r {
                Err(p) => Some(format!(
                    "PANIC {}",
                    p.downcast_ref::<String>().cloned().or(p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()
                )),
                Ok(Ok(c)) => {
                    valid += 1;
                    non_finite(&c).map(|l| format!("accepted a non-finite number: {l}"))
                }
                Ok(Err(VelumError::Case { field, reason })) => {
                    if field.trim().is_empty() || reason.trim().is_empty() {
                        Some(format!("case error without field or reason: `{field}`: `{reason}`"))
                    } else {
                        None
                    }
                }
                Ok(Err(e)) => Some(format!("not a case error (exit {}): {e}", e.exit_code())),
            };
            if dt > Duration::from_secs(2) {
                failures.push(format!("{} [{what}]: took {dt:?}", f.display()));
            }
            if let Some(b) = bad {
                failures.push(format!("{} [{what}]: {b}", f.display()));
            }
        }
    }
    let el = t0.elapsed();
    eprintln!(
        "fuzz: {n} variants of {} case files in {el:.2?} ({valid} valid, slowest {slowest:?}), {} failures",
        files.len(),
        failures.len()
    );
    assert!(n >= 10_000);
    assert!(
        failures.is_empty(),
        "{} of {n} variants failed, e.g.:\n{}",
        failures.len(),
        failures.iter().take(15).cloned().collect::<Vec<_>>().join("\n")
    );
}

/// Counts a typo or a fuzzed value makes absurd (they loaded as valid before
/// and then panicked on a capacity overflow or looped for ever) are case errors.
#[test]
fn absurd_counts_are_case_errors_naming_the_field() {
    for (case, field) in [
        ("fsi_beam1d", "track.steps"),
        ("fsi_beam1d", "eigen.nev"),
        ("fsi_beam1d", "eigen.max_dim"),
        ("fsi_beam1d", "eigen.max_restarts"),
        ("fsi_beam1d", "newton.max_iter"),
        ("fsi_beam1d", "time.steps"),
        ("invacuo_solid2d", "mesh.nx"),
        ("invacuo_solid2d", "load.increments"),
    ] {
        let p = format!("cases/{case}.toml");
        let e = Case::load(std::path::Path::new(&p), &[format!("{field}=9223372036854775807")]).unwrap_err();
        match e {
            VelumError::Case { field: f, reason } => assert!(f == field && reason.contains("at most"), "{field}: `{f}`: {reason}"),
            e => panic!("{field}: {e}"),
        }
    }
}
