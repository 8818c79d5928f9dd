//! `velum boundary` on the Turek-Hron scene (issue 22 part 4): three solid
//! densities about FSI2's at mesh level 1 (a short sweep at the root, the two
//! others continued), the files and their columns, the onset in U and in Re
//! and the frequency consistent with each other, the onset falling as the flag
//! gets heavier, the critical pair traced to the flag's in-vacuo mode; bad input (a field the kind lacks, the CFD model, an
//! accuracy target) exits 2 naming it.
//!
//!   cargo test --release --test turek_hron_boundary
//!
//! The committed boundary (docs/turek_hron.md, "Stability boundary in the
//! density ratio") is the command given there, at level 2.

mod common;

use common::cli::velum_cli;
use std::collections::HashMap;

const CASE: &str = "cases/turek_hron_fsi2.toml";

/// D [m] and nu_f [m^2/s] of the case.
const D: f64 = 0.1;
const NU_F: f64 = 1e-3;

fn rows(dir: &std::path::Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("boundary.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records().map(|rec| head.iter().cloned().zip(rec.unwrap().iter().map(String::from)).collect()).collect()
}

fn num(r: &HashMap<String, String>, k: &str) -> f64 {
    r.get(k).unwrap_or_else(|| panic!("no column {k}")).parse().unwrap_or_else(|_| panic!("{k} = `{}` is not a number", r[k]))
}

#[test]
fn boundary_in_the_solid_density_at_level_1() {
    let args = [
        "boundary",
        CASE,
        "--param",
        "turek_hron.rho_s",
        "--values",
        "9000,10000,11000",
        "--chain",
        "0",
        "--set",
        "mesh.level=1",
        "--set",
        "track.re_start=75",
        "--set",
        "track.re_end=55",
        "--set",
        "track.steps=4",
    ];
    let (code, out, summary) = velum_cli("th-boundary", &args);
    assert_eq!(code, Some(0), "{out}");
    let dir = std::env::temp_dir().join(format!("velum-cli-{}-th-boundary", std::process::id()));
    for f in ["boundary.csv", "summary.json", "boundary_turek_hron_rho_s.png", "boundary_turek_hron_rho_s.svg", "store.json"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let svg = std::fs::read_to_string(dir.join("boundary_turek_hron_rho_s.svg")).unwrap();
    assert!(svg.contains("density ratio") && svg.contains("f_c [Hz]") && svg.contains("U_c [m/s]"), "axes of the figure");
    let s = summary.unwrap();
    assert_eq!(s["results"]["totals"]["ok"], 3, "{out}");
    let r = rows(&dir);
    assert_eq!(r.len(), 3);
    let mut last_re = f64::INFINITY;
    for (i, row) in r.iter().enumerate() {
        assert_eq!(row["status"], "ok");
        // the root is the case's own value (10000), the two others continue from it
        assert_eq!(row["method"], if i == 1 { "sweep" } else { "continuation" }, "{row:?}");
        let (re, u, omega, f) = (num(row, "re_c"), num(row, "u_c"), num(row, "omega_c"), num(row, "f_c"));
        assert!((re * NU_F / D - u).abs() < 1e-12 * u, "Re_c = U_c D / nu_f: {re} {u}");
        assert!((f - omega * u / (2.0 * std::f64::consts::PI * D)).abs() < 1e-9 * f, "f_c = omega_c U_c / (2 pi D)");
        assert!((num(row, "density_ratio") - num(row, "turek_hron.rho_s") / 1000.0).abs() < 1e-12);
        // FSI2's level-1 onset is near Re 65 (docs/turek_hron.md); a heavier flag flutters earlier
        assert!(re > 40.0 && re < 90.0, "Re_c = {re}");
        assert!(re < last_re, "Re_c should fall with rho_s: {re} after {last_re}");
        last_re = re;
        assert!(f > 0.5 && f < 5.0, "f_c = {f} Hz");
        let share = num(row, "flag_energy_share");
        assert!(share > 0.0 && share < 1.0);
        assert!(row["mode_kind"] == "flag" || row["mode_kind"] == "fluid");
        assert!(row["mode_label"].starts_with(&row["mode_kind"]));
        // FSI2's critical pair comes from the flag's second in-vacuo mode (docs/turek_hron.md), lowered by the fluid
        assert_eq!(row["mode_origin"], "flag", "{row:?}");
        assert!(num(row, "f_origin") > f, "in-vacuo {} Hz, coupled {f} Hz", row["f_origin"]);
        assert_eq!(row["converged"], "true");
        assert!(["supercritical", "subcritical", "not_decisive"].contains(&row["criticality"].as_str()), "{row:?}");
        // the branch keeps its name along the arm (labelled by kind and bending mode, no start frequency)
        assert_eq!(row["branch"], r[1]["branch"]);
        assert!(!row["branch"].contains("Hz"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_exits_2_naming_it() {
    let base = ["boundary", CASE, "--values", "9000,10000"];
    let expect = |tag: &str, extra: &[&str], needle: &str| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        let (code, out, _) = velum_cli(tag, &a);
        assert_eq!(code, Some(2), "{extra:?}: {out}");
        assert!(out.contains(needle), "{extra:?}: `{needle}` not in {out}");
    };
    expect("th-b-field", &["--param", "turek_hron.no_such_field"], "turek_hron.no_such_field");
    expect("th-b-section", &["--param", "fsi.density_ratio"], "fsi.density_ratio");
    expect("th-b-string", &["--param", "turek_hron.outflow"], "turek_hron.outflow");
    expect("th-b-acc", &["--param", "turek_hron.rho_s", "--set", "track.accuracy=1e-3"], "track.accuracy");
    let (code, out, _) = velum_cli(
        "th-b-cfd",
        &[
            "boundary",
            "cases/turek_hron_cfd1.toml",
            "--param",
            "turek_hron.u_mean",
            "--values",
            "0.1,0.2",
            "--set",
            "track.re_start=20",
            "--set",
            "track.re_end=30",
        ],
    );
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("turek_hron.model") && out.contains("`cfd`"), "{out}");
}
