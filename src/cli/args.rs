//! The command line: `velum <command> <case.toml> [--set a.b=v ...] [--out DIR]`
//! (clap derive). Choices are enums, so a misspelt study, model or part is a
//! clap error (exit 2) that lists the valid names.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(name = "velum", version, about = "Linear stability of a flexible plate in viscous channel flow (FSI)", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Arguments shared by the case-driven commands.
#[derive(Args, Debug, Clone)]
pub struct CaseArgs {
    /// Case file (TOML), e.g. cases/invacuo_beam1d.toml
    pub case: PathBuf,
    /// Override a case field: --set mesh.elements=64 (repeatable)
    #[arg(long = "set", value_name = "SECTION.FIELD=VALUE")]
    pub set: Vec<String>,
    /// Output directory (default: out/<case name>/<command>)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress output
    #[arg(long)]
    pub quiet: bool,
    /// Also write figures (PNG) into the output directory
    #[arg(long)]
    pub figures: bool,
    /// Also write VTK (.vtu) files of the fields
    #[arg(long)]
    pub vtk: bool,
    /// VTK arrays as inline base64 binary instead of ASCII (implies --vtk)
    #[arg(long)]
    pub vtk_binary: bool,
    /// Memory the command may use (512M, 3G, 2048 = MiB; default: MemAvailable):
    /// a command whose estimated peak is above it stops before it factorises
    #[arg(long, value_name = "SIZE")]
    pub max_memory: Option<String>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Steady state (incremental load / continuation) with Newton
    Steady(CaseArgs),
    /// Transient run from the case's initial state
    Run {
        #[command(flatten)]
        args: CaseArgs,
        /// Continue from the checkpoint in the output directory (checkpoint.json:
        /// written every time.checkpoint_every steps / time.checkpoint_seconds and at the end)
        #[arg(long)]
        resume: bool,
    },
    /// Eigenvalues about the steady state (shift-invert Krylov-Schur)
    Eigen {
        #[command(flatten)]
        args: CaseArgs,
        /// Write J and M (Matrix Market) into this directory
        #[arg(long)]
        export_matrices: Option<PathBuf>,
    },
    /// Track the structural eigenvalues against Re and locate the onset
    Track {
        #[command(flatten)]
        args: CaseArgs,
        /// Onset to this relative error (mesh levels upward, Richardson estimate);
        /// the same as --set track.accuracy=TOL
        #[arg(long, value_name = "TOL")]
        accuracy: Option<f64>,
        /// Ignore track.accuracy: the onset on mesh.level alone, without an error estimate
        #[arg(long, conflicts_with = "accuracy")]
        one_level: bool,
    },
    /// Compare the assembled Jacobian and mass matrix with finite differences (exit 1 when a block fails)
    CheckJacobian {
        #[command(flatten)]
        args: CaseArgs,
        /// Relative finite-difference steps scanned (errors ~eps^2: truncation, ~1/eps: round-off, flat: a wrong entry)
        #[arg(long, value_delimiter = ',', default_value = "1e-4,1e-5,1e-6,1e-7")]
        eps: Vec<f64>,
        /// Largest acceptable smallest-over-steps relative error of a block
        #[arg(long, default_value_t = 1e-5)]
        tol: f64,
        /// Perturbation amplitude of the state at which the check is made
        #[arg(long, default_value_t = 0.05)]
        perturb: f64,
    },
    /// Regenerate a figure (a name of `velum plot list`, or all)
    Plot {
        /// Figure name (fig2_static_shapes, loci_fsi_solid2d, ...; `list` prints them; all)
        figure: String,
        /// Output directory
        #[arg(long, default_value = "out/plots")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        /// Channel mesh level of the FSI transient figures (figs 6-11; default 1, the shipped cases' level)
        #[arg(long)]
        level: Option<u32>,
        /// Override a field of the FSI figures' cases: --set mesh.level=1 (repeatable)
        #[arg(long = "set", value_name = "SECTION.FIELD=VALUE")]
        set: Vec<String>,
    },
    /// Stability boundary: Re_c against case field(s) by onset continuation; resumable, sharded (--shard K/N), --merge
    Boundary(BoundaryArgs),
    /// Heavier validation studies of the onset: onset-convergence, cross-validation
    Validate {
        /// The study
        #[arg(value_enum)]
        study: Study,
        #[command(flatten)]
        args: CaseArgs,
        /// Mesh levels (onset-convergence)
        #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
        levels: Vec<u32>,
        /// Reynolds numbers (cross-validation)
        #[arg(long = "re", value_delimiter = ',', default_value = "12,16,22,25.2")]
        re_values: Vec<f64>,
        /// Periods per transient (cross-validation)
        #[arg(long, default_value_t = 8.0)]
        periods: f64,
        #[command(flatten)]
        criticality: CriticalityArgs,
    },
    /// Speed and accuracy benchmark
    Bench {
        /// Small, fast subset (CI smoke test)
        #[arg(long)]
        quick: bool,
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        /// Instead of the stage timings: the speed-accuracy study (wall time against
        /// the error of the onset and of the flutter eigenvalue; resumable)
        #[arg(long)]
        speed_accuracy: bool,
        /// Instead of the stage timings: velum's eigen stage against SLEPc + MUMPS on the
        /// plate per mesh level (--levels; needs Debian's python3-slepc4py-complex)
        #[arg(long, conflicts_with = "speed_accuracy")]
        peer: bool,
        /// Speed-accuracy and --peer: mesh levels of the eigen onset and eigenvalue
        #[arg(long, value_delimiter = ',', default_value = "0,1,2,3")]
        levels: Vec<u32>,
        /// Speed-accuracy: mesh levels of the transient runs
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        transient_levels: Vec<u32>,
        /// Speed-accuracy: models
        #[arg(long, value_enum, value_delimiter = ',', default_value = "beam1d,solid2d")]
        models: Vec<BenchModel>,
        /// Speed-accuracy: parts (none: only redraw the chart from the stored points)
        #[arg(long, value_enum, value_delimiter = ',', default_value = "eigen,lambda,multilevel,multilevel-fine,transient,transient25")]
        parts: Vec<BenchPart>,
    },
}

/// The options of `velum validate criticality` (defaults: `studies::criticality::CriticalitySettings`).
#[derive(Debug, Clone, clap::Args)]
pub struct CriticalityArgs {
    /// criticality: |Re - Re_c| / Re_c of the closest cycle runs (the others at twice it) [default 0.01]
    #[arg(long)]
    pub delta: Option<f64>,
    /// criticality: starts of the cycle runs as multiples of the predicted cycle amplitude [default 0.85,1.15]
    #[arg(long, value_delimiter = ',')]
    pub factors: Option<Vec<f64>>,
    /// criticality: periods of each cycle run [default 100]
    #[arg(long)]
    pub cycle_periods: Option<f64>,
    /// criticality: periods of the run at Re_c [default 200]
    #[arg(long)]
    pub onset_periods: Option<f64>,
    /// criticality: time steps per period [default 75]
    #[arg(long)]
    pub steps_per_period: Option<f64>,
}

/// The validation studies of `velum validate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Study {
    /// Re_c and omega_c at mesh levels, observed order, Richardson limit
    OnsetConvergence,
    /// transient growth rates and frequencies against the eigenvalues
    CrossValidation,
    /// Turek-Hron: the steady quantities (or the flutter eigenvalue) per mesh level (--levels)
    TurekHronConvergence,
    /// soft or hard flutter: transients near the onset against its Hopf normal form
    Criticality,
}

impl Study {
    /// The name as typed on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Study::OnsetConvergence => "onset-convergence",
            Study::CrossValidation => "cross-validation",
            Study::TurekHronConvergence => "turek-hron-convergence",
            Study::Criticality => "criticality",
        }
    }
}

pub use crate::bench::speed_accuracy::{BenchModel, BenchPart};

/// Arguments of `velum boundary`.
#[derive(Args, Debug, Clone)]
pub struct BoundaryArgs {
    /// Case file (TOML); not with --merge
    pub case: Option<PathBuf>,
    /// Case field(s) swept together, comma-separated: --param channel.thickness,solid.thickness
    #[arg(long, value_delimiter = ',')]
    pub param: Vec<String>,
    /// The values, comma-separated: --values 20,42,84.2
    #[arg(long, allow_hyphen_values = true)]
    pub values: Option<String>,
    /// n values from a to b: --range a:b:n (with --log: geometric)
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Geometric spacing of --range
    #[arg(long)]
    pub log: bool,
    /// Override a case field: --set mesh.level=1 (repeatable)
    #[arg(long = "set", value_name = "SECTION.FIELD=VALUE")]
    pub set: Vec<String>,
    /// Output directory and point store (default: out/<case name>/boundary_<field>)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Compute share K of N (1-based): --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT
    #[arg(long)]
    pub shard: Option<String>,
    /// Values per continuation segment (0: one segment); shards split by segment
    #[arg(long, default_value_t = 10)]
    pub chain: usize,
    /// Merge the stores of shard runs into --out
    #[arg(long, num_args = 1..)]
    pub merge: Vec<PathBuf>,
    /// No progress output
    #[arg(long)]
    pub quiet: bool,
    /// Memory the run may use (512M, 3G; default: MemAvailable), see `velum eigen --help`
    #[arg(long, value_name = "SIZE")]
    pub max_memory: Option<String>,
}
