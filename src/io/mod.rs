//! Output: run directories, `summary.json`, CSV tables, VTK files, Matrix
//! Market exports and progress reporting. A leaf of the crate: it knows
//! nothing of models, solvers or studies, only how to write what they produce.
//!
//! * [`OutDir`]: the output directory of one run; JSON and CSV writers.
//! * [`summary::Summary`]: the envelope of every `summary.json` (velum
//!   version, command, the resolved case, model, solver settings, timings,
//!   warnings, typed results).
//! * [`progress::Progress`]: where long computations report their progress
//!   (the CLI draws a bar on a terminal and plain lines in a log).
//! * [`vtk`]: VTK XML unstructured grids and ParaView collections.
//! * [`matrix_market`]: J and M in Matrix Market coordinate format.
//! * [`store`]: a resumable store of a study's points (one atomic JSON file each).
//!
//! Every file is written atomically ([`write_with`]): into a temporary name
//! beside it, fsynced, then renamed, so a full disk, a kill or a crash never
//! leaves a truncated file where a good one was (or would be); a failure is
//! [`VelumError::Io`] naming the file and the OS error.
//!
//! CSV goes through the `csv` crate: a cell holding a comma or a quote is
//! quoted, so a label such as "structure (static, near mode 2)" stays one
//! column. Floating-point cells of numeric tables keep 13 significant digits
//! (`{:.12e}`).

pub mod lock;
pub mod matrix_market;
pub mod progress;
pub mod store;
pub mod summary;
pub mod vtk;

pub use progress::{Progress, Silent};
pub use summary::{Summary, VERSION};

use crate::error::{Result, VelumError};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// An output directory.
#[derive(Debug, Clone)]
pub struct OutDir {
    pub path: PathBuf,
}

impl OutDir {
    /// Create the directory (and its parents).
    pub fn create(path: &Path) -> Result<Self> {
        std::fs::create_dir_all(path).map_err(|e| VelumError::io(path, e))?;
        Ok(OutDir { path: path.to_path_buf() })
    }
    /// The path of a file in the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Write a serialisable value as pretty JSON.
    pub fn write_json<T: Serialize>(&self, name: &str, v: &T) -> Result<PathBuf> {
        let p = self.file(name);
        write_json(&p, v)?;
        Ok(p)
    }

    /// Write a CSV file with a header and numeric rows (cells `{:.12e}`).
    pub fn write_csv(&self, name: &str, header: &[&str], rows: &[Vec<f64>]) -> Result<PathBuf> {
        let p = self.file(name);
        let cells: Vec<Vec<String>> = rows.iter().map(|r| r.iter().map(|x| format!("{x:.12e}")).collect()).collect();
        write_csv_cells(&p, header, &cells)?;
        Ok(p)
    }

    /// Write a CSV file with string cells (quoted where they need it).
    pub fn write_csv_str(&self, name: &str, header: &[&str], rows: &[Vec<String>]) -> Result<PathBuf> {
        let p = self.file(name);
        write_csv_cells(&p, header, rows)?;
        Ok(p)
    }

    /// Write a CSV file of typed records: one row per record, the header from
    /// the field names (integers as integers, booleans as true/false, `None` empty).
    pub fn write_records<T: Serialize>(&self, name: &str, records: &[T]) -> Result<PathBuf> {
        let p = self.file(name);
        write_records(&p, records)?;
        Ok(p)
    }
}

/// Pretty JSON into `path` (atomically, [`write_with`]).
pub fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<()> {
    write_json_atomic(path, v)
}

/// Pretty JSON into `path`, atomically: written to a temporary file beside it
/// and renamed, so a reader (or a killed writer) never sees half a file.
pub(crate) fn write_json_atomic<T: Serialize>(path: &Path, v: &T) -> Result<()> {
    let s = serde_json::to_string_pretty(v).map_err(|e| VelumError::Io { path: path.to_path_buf(), source: std::io::Error::other(e) })?;
    write_atomic(path, s.as_bytes())
}

/// Bytes into `path` atomically (temporary file in the same directory, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    write_with(path, |w| w.write_all(bytes))
}

/// A fresh temporary name beside `path` for this process:
/// `.<stem>.tmp<pid>-<n>.<ext>` (the extension kept, so writers that choose
/// the format by it, such as plotters' PNG encoder, still see it). Names that
/// start with `.` and hold `.tmp` are what [`store`] clears on reopening.
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match path.extension() {
        Some(e) => format!(".{stem}.tmp{}-{n}.{}", std::process::id(), e.to_string_lossy()),
        None => format!(".{stem}.tmp{}-{n}", std::process::id()),
    };
    path.with_file_name(name)
}

/// Move a finished temporary file onto `path` (fsync first, so a full disk is
/// reported here and not after the rename; delayed allocation can defer
/// ENOSPC to the flush). On failure the temporary file is removed and `path`
/// keeps what it held.
pub fn commit_temp(tmp: &Path, path: &Path) -> Result<()> {
    let r = std::fs::File::open(tmp)
        .and_then(|f| f.sync_all())
        .map_err(|e| VelumError::io(path, e))
        .and_then(|_| std::fs::rename(tmp, path).map_err(|e| VelumError::io(path, e)));
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// Write `path` through `body` atomically: into a temporary file beside it
/// ([`temp_path`]), flushed, fsynced and renamed onto `path`. Any failure
/// (ENOSPC, a parent that is a regular file or missing, permissions) is
/// [`VelumError::Io`] naming `path` and the OS error; the temporary file is
/// removed and a file already at `path` is left as it was.
pub fn write_with(path: &Path, body: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>) -> Result<()> {
    use std::io::Write;
    let tmp = temp_path(path);
    let f = std::fs::File::create(&tmp).map_err(|e| VelumError::io(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    let r = body(&mut w)
        .and_then(|_| w.flush())
        .and_then(|_| w.into_inner().map_err(|e| e.into_error()))
        .and_then(|f| f.sync_all())
        .and_then(|_| std::fs::rename(&tmp, path));
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(VelumError::io(path, e));
    }
    Ok(())
}

/// A `csv::Error` as the I/O error under it (or a generic one).
fn csv_io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        k => std::io::Error::other(format!("{k:?}")),
    }
}

/// A CSV file of string cells under a header (atomically).
pub fn write_csv_cells(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    write_with(path, |f| {
        let mut w = csv::Writer::from_writer(f);
        w.write_record(header).map_err(csv_io)?;
        for r in rows {
            w.write_record(r).map_err(csv_io)?;
        }
        w.flush()
    })
}

/// A CSV file of serialisable records (header from the field names; atomically).
pub fn write_records<T: Serialize>(path: &Path, records: &[T]) -> Result<()> {
    write_with(path, |f| {
        let mut w = csv::Writer::from_writer(f);
        for r in records {
            w.serialize(r).map_err(csv_io)?;
        }
        w.flush()
    })
}

/// Print a line to stderr unless quiet.
pub fn note(quiet: bool, msg: &str) {
    if !quiet {
        eprintln!("{msg}");
    }
}
