//! Faults a cluster job meets (issue 23, docs/reliability.md), tried on the
//! real binary: a full disk (a small tmpfs, root only; skipped with a message
//! otherwise) and a failing write (in-process stand-in), an output path
//! through a regular file, two processes on one output folder (lock
//! contention, and no stale lock after SIGKILL), SIGTERM / SIGINT to `track`,
//! `boundary` and `validate` (exit 143 / 130, what was finished written, a
//! summary.json saying `"interrupted"`), a second signal that exits at once,
//! and non-finite numbers in summary.json written as null.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn velum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_velum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("velum-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn kill(child: &Child, sig: &str) {
    let st = Command::new("kill").args([&format!("-{sig}"), &child.id().to_string()]).status().unwrap();
    assert!(st.success(), "kill -{sig} failed");
}

/// Wait for `child` at most `limit`; None if it is still running (then killed).
fn wait_for(mut child: Child, limit: Duration) -> Option<Output> {
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Files in `d` (names), temporary ones included.
fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(d).map(|r| r.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

fn temporaries(d: &Path) -> Vec<String> {
    names(d).into_iter().filter(|n| n.starts_with('.') && n.contains(".tmp")).collect()
}

fn summary(d: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
}

/// The beam case at mesh level 0: a quick eigen solve that writes several files.
fn eigen_args(out: &Path) -> Vec<String> {
    ["eigen", "cases/fsi_beam1d.toml", "--set", "mesh.level=0", "--quiet", "--out", out.to_str().unwrap()].map(String::from).to_vec()
}

/// A sweep long enough to be interrupted (400 Re steps at level 0, one level).
fn long_track(out: &Path) -> Vec<String> {
    [
        "track",
        "cases/fsi_beam1d.toml",
        "--one-level",
        "--set",
        "mesh.level=0",
        "--set",
        "track.steps=400",
        "--set",
        "track.re_end=12",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

// ------------------------------------------------------------------ writes

#[test]
fn a_failing_write_leaves_the_old_file_and_no_temporary() {
    let d = tmp("write_with");
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("eigenvalues.csv");
    velum::io::write_atomic(&p, b"good\n").unwrap();
    // the body fails half way, as a write on a full disk does
    let e = velum::io::write_with(&p, |w| {
        use std::io::Write;
        w.write_all(b"half a fi")?;
        Err(std::io::Error::from_raw_os_error(28)) // ENOSPC
    })
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("eigenvalues.csv") && msg.contains("No space left on device"), "{msg}");
    assert_eq!(e.exit_code(), 1);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "good\n", "the good file was replaced");
    assert!(temporaries(&d).is_empty(), "{:?}", names(&d));
    // a CSV, a record table and a VTK grid go through the same path
    velum::io::write_csv_cells(&p, &["a"], &[vec!["1".into()]]).unwrap();
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "a\n1\n");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_path_through_a_regular_file_is_exit_1_naming_it() {
    let d = tmp("through_file");
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("plain.txt");
    std::fs::write(&f, "x").unwrap();
    let out = f.join("sub");
    let o = velum().args(eigen_args(&out)).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("plain.txt/sub") && err.contains("os error"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Mount a tmpfs of `kib` KiB at `at` (root only); false if it cannot.
fn mount_tmpfs(at: &Path, kib: usize) -> bool {
    std::fs::create_dir_all(at).unwrap();
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs", at.to_str().unwrap()])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn umount(at: &Path) {
    let _ = Command::new("umount").arg(at).status();
    let _ = std::fs::remove_dir_all(at);
}

#[test]
fn a_full_disk_is_exit_1_naming_the_file_and_keeps_the_good_files() {
    // a good run on the real disk
    let good = tmp("enospc_good");
    let o = velum().args(eigen_args(&good)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let files: Vec<String> = names(&good).into_iter().filter(|n| !n.starts_with('.')).collect();
    assert!(files.contains(&"summary.json".to_string()) && files.contains(&"eigenvalues.csv".to_string()), "{files:?}");
    let mnt = tmp("enospc_mnt");
    if !mount_tmpfs(&mnt, 1024) {
        eprintln!("SKIPPED a_full_disk_...: cannot mount a tmpfs (needs root); the in-process stand-in a_failing_write_... still runs");
        let _ = std::fs::remove_dir_all(&good);
        return;
    }
    // the good files on the small filesystem, then the rest of it filled
    let out = mnt.join("run");
    std::fs::create_dir_all(&out).unwrap();
    for f in &files {
        std::fs::copy(good.join(f), out.join(f)).unwrap();
    }
    std::fs::write(out.join(".velum.lock"), "1\n").unwrap();
    {
        use std::io::Write;
        let mut fill = std::fs::File::create(mnt.join("filler")).unwrap();
        let block = vec![0u8; 4096];
        while fill.write_all(&block).is_ok() {}
        let _ = fill.sync_all();
    }
    let o = velum().args(eigen_args(&out)).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device") && err.contains(out.to_str().unwrap()), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // every good file is still there, whole; no temporary file is left
    for f in &files {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), std::fs::read(good.join(f)).unwrap(), "{f} changed");
    }
    assert!(temporaries(&out).is_empty(), "{:?}", names(&out));
    umount(&mnt);
    let _ = std::fs::remove_dir_all(&good);
}

// ------------------------------------------------------------------ one folder, one writer

#[test]
fn two_processes_on_one_folder_one_runs_the_other_exits_1_naming_the_holder() {
    let d = tmp("lock");
    let a = velum().args(long_track(&d)).arg("--quiet").stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let b = velum().args(long_track(&d)).arg("--quiet").stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let (pa, pb) = (a.id(), b.id());
    // the loser stops at once
    let t0 = Instant::now();
    let (mut a, mut b) = (Some(a), Some(b));
    let (loser, winner) = loop {
        if let Some(s) = a.as_mut().unwrap().try_wait().unwrap() {
            let _ = s;
            break (a.take().unwrap(), b.take().unwrap());
        }
        if b.as_mut().unwrap().try_wait().unwrap().is_some() {
            break (b.take().unwrap(), a.take().unwrap());
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "neither process stopped");
        std::thread::sleep(Duration::from_millis(10));
    };
    let stopped_after = t0.elapsed();
    let lo = loser.wait_with_output().unwrap();
    let holder = if winner.id() == pa { pa } else { pb };
    let err = stderr(&lo);
    assert_eq!(lo.status.code(), Some(1), "{err}");
    assert!(err.contains("in use by another velum process") && err.contains(&format!("pid {holder}")), "{err}");
    assert!(err.contains(d.to_str().unwrap()), "{err}");
    assert!(stopped_after < Duration::from_secs(5), "the second process waited {stopped_after:?}");
    // the holder is killed (SIGKILL): the kernel drops its lock, a new run is not refused
    let mut winner = winner;
    winner.kill().unwrap();
    let _ = winner.wait();
    let o = velum().args(eigen_args(&d)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "stale lock after SIGKILL: {}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

// ------------------------------------------------------------------ signals

fn interrupted_track(sig: &str, code: i32) {
    let d = tmp(&format!("track_{sig}"));
    let child = velum().args(long_track(&d)).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    kill(&child, sig);
    let o = wait_for(child, Duration::from_secs(60)).expect("no exit within 60 s of the signal");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert!(err.contains(&format!("interrupted by SIG{sig}")), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let s = summary(&d);
    assert_eq!(s["interrupted"], format!("SIG{sig}"), "summary.json must say so");
    assert!(s["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("interrupted")), "{}", s["warnings"]);
    // the finished sweep points are in loci.csv: at least the starting Re of each branch
    let rows = csv::Reader::from_path(d.join("loci.csv")).unwrap().records().count();
    assert!(rows >= 1, "loci.csv is empty");
    assert!(temporaries(&d).is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigterm_stops_track_with_its_sweep_so_far_and_exit_143() {
    interrupted_track("TERM", 143);
}

#[test]
fn sigint_stops_track_with_exit_130() {
    interrupted_track("INT", 130);
}

/// The small boundary of tests/boundary.rs (four points).
fn boundary_args(out: &Path) -> Vec<String> {
    let mut a: Vec<String> =
        ["boundary", "cases/fsi_beam1d.toml", "--param", "fsi.density_ratio", "--values", "60,84.2,110,140", "--chain", "0"]
            .map(String::from)
            .to_vec();
    for s in ["mesh.level=0", "track.steps=3", "track.re_start=8", "track.re_end=30"] {
        a.extend(["--set".to_string(), s.to_string()]);
    }
    a.extend(["--out".to_string(), out.display().to_string()]);
    a
}

fn stored_points(d: &Path) -> usize {
    names(&d.join("points")).iter().filter(|n| !n.starts_with('.')).count()
}

fn wait_points(d: &Path, n: usize) {
    let t0 = Instant::now();
    while stored_points(d) < n {
        assert!(t0.elapsed() < Duration::from_secs(120), "no point stored");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn sigterm_stops_boundary_keeping_the_finished_points_and_a_rerun_completes_it() {
    let d = tmp("boundary_term");
    let child = velum().args(boundary_args(&d)).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    wait_points(&d, 1);
    kill(&child, "TERM");
    let o = wait_for(child, Duration::from_secs(120)).expect("no exit after SIGTERM");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(143), "{err}");
    let kept = stored_points(&d);
    assert!((1..4).contains(&kept), "{kept} points at the signal");
    let s = summary(&d);
    assert_eq!(s["interrupted"], "SIGTERM");
    assert_eq!(s["results"]["totals"]["points"].as_u64().unwrap() as usize, kept, "every stored point is in the summary");
    assert_eq!(csv::Reader::from_path(d.join("boundary.csv")).unwrap().records().count(), kept);
    // the rerun resumes from the store and finishes
    let o = velum().args(boundary_args(&d)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("are kept"));
    let s = summary(&d);
    assert!(s.get("interrupted").is_none());
    assert_eq!(s["results"]["totals"]["resumed"].as_u64().unwrap() as usize, kept);
    assert_eq!(s["results"]["totals"]["points"], 4);
    // the estimate of a boundary counts one model per rayon thread
    assert!(s["memory"]["parallel_models"].as_u64().unwrap() >= 1, "{}", s["memory"]);
    assert!(s["memory"]["estimate_mib"].as_f64().unwrap() > 0.0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_second_signal_ends_the_process_at_once() {
    let d = tmp("boundary_twice");
    let child = velum().args(boundary_args(&d)).arg("--quiet").stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    wait_points(&d, 1);
    // the first asks to finish the point in progress; the second does not wait for it
    kill(&child, "TERM");
    std::thread::sleep(Duration::from_millis(50));
    let t = Instant::now();
    kill(&child, "TERM");
    let o = wait_for(child, Duration::from_secs(60)).expect("no exit after two signals");
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert!(t.elapsed() < Duration::from_secs(2), "took {:?}", t.elapsed());
    assert!(!d.join("summary.json").exists(), "the second signal must not wait for the outputs");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigterm_stops_validate_with_the_finished_levels() {
    let d = tmp("validate_term");
    let child = velum()
        .args(["validate", "onset-convergence", "cases/fsi_beam1d.toml", "--levels", "0,1,2,3", "--set", "track.steps=3"])
        .args(["--set", "track.re_start=8", "--set", "track.re_end=30", "--out", d.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    kill(&child, "TERM");
    let o = wait_for(child, Duration::from_secs(180)).expect("no exit after SIGTERM");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(143), "{err}");
    let s = summary(&d);
    assert_eq!(s["interrupted"], "SIGTERM");
    let levels = s["results"]["levels"].as_array().unwrap().len();
    assert!(levels < 4, "all four levels ran: the signal was not seen");
    assert_eq!(csv::Reader::from_path(d.join("onset_convergence.csv")).unwrap().records().count(), levels);
    let _ = std::fs::remove_dir_all(&d);
}

// ------------------------------------------------------------------ summary numbers

#[test]
fn non_finite_numbers_in_a_summary_are_written_as_null() {
    #[derive(serde::Serialize)]
    struct R {
        a: f64,
        b: f64,
        c: f64,
        fine: f64,
        list: Vec<f64>,
    }
    let r = R { a: f64::NAN, b: f64::INFINITY, c: f64::NEG_INFINITY, fine: 0.1, list: vec![1.0, f64::NAN] };
    let s = velum::io::Summary::new("test", &serde_json::json!({}), Path::new("x.toml"), (), (), (), vec![], r);
    let d = tmp("nan");
    std::fs::create_dir_all(&d).unwrap();
    velum::io::write_json(&d.join("summary.json"), &s).unwrap();
    let text = std::fs::read_to_string(d.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["a", "b", "c"] {
        assert!(v["results"][k].is_null(), "{k}: {}", v["results"][k]);
    }
    assert_eq!(v["results"]["fine"], 0.1);
    assert!(v["results"]["list"][1].is_null());
    assert!(!text.contains("NaN") && !text.contains("nf"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

// ------------------------------------------------------------------ memory

#[test]
fn a_level_that_does_not_fit_in_max_memory_is_refused_before_it_factorises() {
    let d = tmp("memory");
    let t0 = Instant::now();
    let o = velum()
        .args(["eigen", "cases/fsi_solid2d.toml", "--set", "mesh.level=3", "--max-memory", "200M", "--quiet", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for needle in ["not enough memory", "mesh level 3", "unknowns", "MiB", "the limit is 200 MiB", "--max-memory"] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    assert!(t0.elapsed() < Duration::from_secs(60), "refused only after {:?}", t0.elapsed());
    assert!(!d.exists(), "a refused command leaves no output folder");
    // a level far beyond the machine is refused from the extrapolation of levels 1 and 2, before its mesh is built
    let o = velum()
        .args(["eigen", "cases/fsi_solid2d.toml", "--set", "mesh.level=7", "--quiet", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("not enough memory") && err.contains("mesh level 7") && err.contains("extrapolated"), "{err}");
    // a bad size is an input error
    let o =
        velum().args(["eigen", "cases/fsi_beam1d.toml", "--max-memory", "lots", "--quiet", "--out", d.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // a level that fits runs, and its summary holds the estimate and the limit
    let o = velum().args(eigen_args(&d)).args(["--max-memory", "4G"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m = &summary(&d)["memory"];
    assert_eq!(m["limit_source"], "--max-memory");
    assert_eq!(m["limit_mib"], 4096.0);
    let est = m["estimate_mib"].as_f64().unwrap();
    assert!(est > 1.0 && est < 4096.0, "{m}");
    assert!(m["unknowns"].as_u64().unwrap() > 100 && m["lu_entries"].as_u64().is_some(), "{m}");
    let _ = std::fs::remove_dir_all(&d);
}
