//! Progress on stderr: a bar on a terminal, plain log lines otherwise.
//!
//! On a terminal (stderr is a tty) an indicatif bar shows the stage, the
//! current message, steps done and the ETA. In a batch log (stderr redirected
//! to a file or a pipe) the same information comes as plain lines
//! `[velum] <stage>: <message> | 40 % (12/30) | 7.1 s elapsed | eta 10.6 s`,
//! at most one line every [`PLAIN_INTERVAL_S`] seconds per stage, plus a line
//! at the start and the end of each stage. `--quiet` hides progress only; the
//! one-line result on stdout stays.
//!
//! Signals: [`install_signal_handlers`] (called by `main`) registers SIGTERM
//! and SIGINT through signal-hook's flag API: the first one stores its number
//! in a flag, which [`Reporter::interrupted`] (the `Progress` hook long
//! studies poll between steps) and [`signal`] report; a second one of either
//! ends the process at once with 128 + its number (143, 130).

use crate::io::Progress;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// The number of the first stopping signal that arrived (0: none yet).
static SIGNAL: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Register the SIGTERM and SIGINT flags (once per process; later calls do
/// nothing). Before it, signals have their default action.
#[cfg(unix)]
pub fn install_signal_handlers() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    if SIGNAL.get().is_some() {
        return Ok(());
    }
    let which = Arc::new(AtomicUsize::new(0));
    let armed = Arc::new(AtomicBool::new(false));
    for sig in [SIGTERM, SIGINT] {
        // order matters: the shutdown is tested before the first signal arms it
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))?;
        signal_hook::flag::register(sig, Arc::clone(&armed))?;
        signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize)?;
    }
    let _ = SIGNAL.set(which);
    Ok(())
}

/// No signal handling off Unix.
#[cfg(not(unix))]
pub fn install_signal_handlers() -> std::io::Result<()> {
    Ok(())
}

/// The first stopping signal that arrived, if any.
pub fn signal() -> Option<&'static str> {
    let n = SIGNAL.get()?.load(Ordering::Relaxed);
    use signal_hook::consts::{SIGINT, SIGTERM};
    match n {
        n if n == SIGTERM as usize => Some("SIGTERM"),
        n if n == SIGINT as usize => Some("SIGINT"),
        _ => None,
    }
}

/// Seconds between two plain progress lines.
pub const PLAIN_INTERVAL_S: f64 = 5.0;

struct Plain {
    stage: String,
    len: u64,
    pos: u64,
    msg: String,
    started: Instant,
    last_line: Option<Instant>,
}

/// Where the CLI's progress goes.
pub struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    plain: Option<Mutex<Plain>>,
    /// Whether the arrival of a signal has been announced.
    announced: AtomicBool,
}

impl Reporter {
    /// Silent with `quiet`, else a bar on a terminal or plain lines.
    pub fn new(quiet: bool) -> Self {
        Self::with_mode(quiet, std::io::stderr().is_terminal())
    }

    /// Explicit mode (tests: `terminal = false` forces plain lines).
    pub fn with_mode(quiet: bool, terminal: bool) -> Self {
        if quiet {
            return Reporter { bar: None, plain: None, announced: AtomicBool::new(false) };
        }
        if terminal {
            let bar = indicatif::ProgressBar::new(0);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{prefix:>12} {msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            return Reporter { bar: Some(bar), plain: None, announced: AtomicBool::new(false) };
        }
        let p = Plain { stage: String::new(), len: 0, pos: 0, msg: String::new(), started: Instant::now(), last_line: None };
        Reporter { bar: None, plain: Some(Mutex::new(p)), announced: AtomicBool::new(false) }
    }

    /// One line of its own (a finished point): above the bar on a terminal,
    /// `[velum] <msg>` in a log, nothing with `--quiet`.
    pub fn line(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.println(msg);
        }
        if self.plain.is_some() {
            eprintln!("[velum] {msg}");
        }
    }

    fn plain_line(p: &mut Plain, force: bool) {
        let now = Instant::now();
        if !force && p.last_line.is_some_and(|t| now.duration_since(t).as_secs_f64() < PLAIN_INTERVAL_S) {
            return;
        }
        p.last_line = Some(now);
        let el = now.duration_since(p.started).as_secs_f64();
        let mut s = format!("[velum] {}", if p.stage.is_empty() { "run" } else { &p.stage });
        if !p.msg.is_empty() {
            s.push_str(&format!(": {}", p.msg));
        }
        if p.len > 0 {
            let f = p.pos as f64 / p.len as f64;
            s.push_str(&format!(" | {:.0} % ({}/{})", 100.0 * f, p.pos, p.len));
            s.push_str(&format!(" | {el:.1} s elapsed"));
            if p.pos > 0 && p.pos < p.len {
                s.push_str(&format!(" | eta {:.1} s", el * (1.0 - f) / f));
            }
        } else {
            s.push_str(&format!(" | {el:.1} s elapsed"));
        }
        eprintln!("{s}");
    }
}

impl Progress for Reporter {
    /// The signal that arrived ([`signal`]); the first call that sees it says
    /// on stderr (even with `--quiet`) that the command is stopping.
    fn interrupted(&self) -> Option<&'static str> {
        let s = signal()?;
        if !self.announced.swap(true, Ordering::Relaxed) {
            let msg = format!("[velum] {s}: finishing the current step and writing what is done (a second signal stops at once)");
            match &self.bar {
                Some(b) => b.println(msg),
                None => eprintln!("{msg}"),
            }
        }
        Some(s)
    }
    fn start(&self, stage: &str, len: u64) {
        if let Some(b) = &self.bar {
            b.reset();
            b.set_length(len);
            b.set_prefix(stage.to_string());
        }
        if let Some(p) = &self.plain {
            if let Ok(mut p) = p.lock() {
                *p = Plain { stage: stage.to_string(), len, pos: 0, msg: String::new(), started: Instant::now(), last_line: None };
                Self::plain_line(&mut p, true);
            }
        }
    }
    fn inc(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
        if let Some(p) = &self.plain {
            if let Ok(mut p) = p.lock() {
                p.pos += n;
                Self::plain_line(&mut p, false);
            }
        }
    }
    fn message(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.set_message(msg.to_string());
        }
        if let Some(p) = &self.plain {
            if let Ok(mut p) = p.lock() {
                p.msg = msg.to_string();
                Self::plain_line(&mut p, false);
            }
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if let Some(p) = &self.plain {
            if let Ok(mut p) = p.lock() {
                if !p.stage.is_empty() {
                    p.msg = "done".into();
                    Self::plain_line(&mut p, true);
                }
            }
        }
    }
}
