//! `omnitrack bench`: calibration and tracking speed against baselines measured in the
//! same run.

use crate::app::args::{parse_resolution, Outcome};
use anyhow::Result;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// `omnitrack bench`: speed against baselines measured in the same run.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples (see the Makefile's bench-calib and bench-track):\n  omnitrack bench calib --python .venv-bench/bin/python --out out/bench-calib\n  omnitrack bench track --python .venv-bench/bin/python --out out/bench-track"
)]
pub struct BenchArgs {
    /// Which benchmark.
    #[arg(value_enum)]
    pub which: BenchWhich,
    /// Python interpreter with opencv-contrib-python.
    #[arg(long, default_value = "python3")]
    pub python: PathBuf,
    /// Folder of the baseline scripts.
    #[arg(long, default_value = "bench")]
    pub scripts: PathBuf,
    /// Working folder (rendered data is reused).
    #[arg(long)]
    pub out: PathBuf,
    /// Resolution WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_resolution, default_value = "3840x2160")]
    pub resolution: (u32, u32),
    /// Images (calib, default 40) or frames (track, default 300).
    #[arg(long)]
    pub count: Option<usize>,
}

/// Which benchmark to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchWhich {
    /// Calibration of rendered board images.
    Calib,
    /// Tracking a rendered run video.
    Track,
    /// The console: a rendered 4K Motion-JPEG run at 30 frames/s as its camera.
    Console,
}

/// The top-level entry point of `omnitrack bench`: runs one benchmark and prints its
/// table.
pub fn run(a: &BenchArgs) -> Result<Outcome> {
    let o = crate::app::bench::BenchOptions {
        python: a.python.clone(),
        scripts: a.scripts.clone(),
        out: a.out.clone(),
        omnitrack: std::env::current_exe()?,
        resolution: a.resolution,
        count: a.count.unwrap_or(match a.which {
            BenchWhich::Calib => 40,
            BenchWhich::Track | BenchWhich::Console => 300,
        }),
    };
    // The benchmarks read back what they write: each file lands at once.
    let set = crate::io::OutputSet::at_once();
    let s = match a.which {
        BenchWhich::Calib => crate::app::bench::bench_calib(&o, &set)?,
        BenchWhich::Track => crate::app::bench::bench_track(&o, &set)?,
        BenchWhich::Console => crate::app::console::bench::bench_console(&o, &set)?,
    };
    print!("{s}");
    Ok(Outcome::Ok)
}
