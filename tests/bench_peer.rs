//! `velum bench --peer` on the coarsest plate level: velum's eigen stage and
//! the exact fill of its LU are recorded; the SLEPc + MUMPS peer is run when
//! slepc4py is importable (then both find the same eigenvalue nearest the
//! shift), else the level carries a note saying it was skipped and how to
//! install the peer.

use std::process::Command;

#[test]
fn peer_bench_records_velum_and_the_peer_or_a_skip_note() {
    let d = std::env::temp_dir().join(format!("velum-bench-peer-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out =
        Command::new(env!("CARGO_BIN_EXE_velum")).args(["bench", "--peer", "--levels", "0", "--quiet", "--out"]).arg(&d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("peer.json")).unwrap()).unwrap();
    let l = &j["levels"][0];
    let n = l["unknowns"].as_u64().unwrap();
    assert!(n > 1000, "{n} unknowns");
    // L + U hold at least the matrix's own nonzeros on and below/above the diagonal
    assert!(l["velum_lu_entries"].as_u64().unwrap() >= n);
    assert!(l["velum_eigen_seconds"].as_f64().unwrap() > 0.0);
    assert!(l["velum_lambda"].is_array(), "velum found no converged eigenvalue");
    if l["peer"].is_null() {
        let note = l["note"].as_str().unwrap();
        assert!(note.contains("skipped") && note.contains("python3-slepc4py-complex"), "{note}");
    } else {
        let d = l["eigenvalue_difference"].as_f64().unwrap();
        assert!(d < 1e-7, "velum and SLEPc differ by {d:.1e}");
        assert!(l["peer"]["mumps_factor_entries"].as_u64().unwrap() >= n);
        assert!(l["ratio"].as_f64().unwrap() > 0.0);
    }
    let md = std::fs::read_to_string(d.join("peer.md")).unwrap();
    assert!(md.contains("| 0 |"), "{md}");
    let _ = std::fs::remove_dir_all(&d);
}
