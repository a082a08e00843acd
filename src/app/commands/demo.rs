//! `omnitrack demo`: the whole pipeline on a simulated stand, against its ground truth.

use crate::app::args::Outcome;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack demo`: the whole pipeline on a simulated stand, against ground truth.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack demo                 # reduced dataset, about 6 minutes on 2 cores (30 s once simulated; its log times each step)\n  omnitrack demo --full          # the paper-scale 4K dataset (long)"
)]
pub struct DemoArgs {
    /// Output folder: new, empty, or an earlier demo's (a simulated dataset).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Paper scale: 4K, 30 fps, 10 runs per group.
    #[arg(long)]
    pub full: bool,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Re-simulate even if the dataset is already there.
    #[arg(long)]
    pub fresh: bool,
}

/// The top-level entry point of `omnitrack demo`: simulates (or reuses) a stand, runs
/// every command on it and prints the comparison with the truth.
pub fn run(a: &DemoArgs) -> Result<Outcome> {
    // Each stage reads what the one before wrote: every file lands at once.
    let set = crate::io::OutputSet::at_once();
    let r = crate::app::demo::run_demo(
        &crate::app::demo::DemoOptions {
            out: a.out.clone(),
            full: a.full,
            seed: a.seed,
            fresh: a.fresh,
            progress: true,
            config: None,
        },
        &set,
    )?;
    println!("\n{}", r.summary);
    Ok(Outcome::Ok)
}
