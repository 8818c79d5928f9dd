//! Running the `velum` binary from a test.

/// Run velum with `args` (plus `--quiet --out DIR`) into a fresh directory
/// named after the process and `tag`; the exit code, stdout and stderr, and
/// summary.json (if written). Fails the test if velum panicked.
pub fn velum_cli(tag: &str, args: &[&str]) -> (Option<i32>, String, Option<serde_json::Value>) {
    let d = std::env::temp_dir().join(format!("velum-cli-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_velum")).args(args).args(["--quiet", "--out"]).arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "velum {args:?} panicked: {err}");
    let summary = std::fs::read_to_string(d.join("summary.json")).ok().map(|s| serde_json::from_str(&s).unwrap());
    (out.status.code(), format!("{}{err}", String::from_utf8_lossy(&out.stdout)), summary)
}
