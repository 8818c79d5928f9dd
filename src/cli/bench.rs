//! `velum bench`: stage timings, or (`--speed-accuracy`) the speed-accuracy
//! study, or (`--peer`) the eigen stage against SLEPc + MUMPS per mesh level.

use super::args::{BenchModel, BenchPart};
use crate::bench::speed_accuracy::{speed_accuracy, Plan};
use crate::error::Result;
use std::path::Path;

pub fn run(
    quick: bool,
    out: &Path,
    quiet: bool,
    speed: bool,
    peer: bool,
    levels: Vec<u32>,
    transient_levels: Vec<u32>,
    models: Vec<BenchModel>,
    parts: Vec<BenchPart>,
) -> Result<()> {
    if peer {
        crate::bench::peer::peer_bench(&levels, out, quiet)?;
        println!("peer comparison in {}", out.join("peer.md").display());
    } else if speed {
        speed_accuracy(&Plan { models, levels, transient_levels, parts }, out, quiet)?;
        println!("speed-accuracy chart and tables in {}", out.display());
    } else {
        crate::bench::bench(quick, out, quiet)?;
        println!("bench tables in {}", out.display());
    }
    Ok(())
}
