//! `omnitrack process`: tracks every run of a manifest (reusing up-to-date trajectories),
//! then writes Table 4 and Table 2 in every format and the plots.

use crate::app::args::{manifest_inputs, out, print_warnings, GroupStatsArgs, Outcome};
use crate::io::outputs::{check_outputs, OutKind};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack process`: track every run of a manifest, then tables and plots.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  omnitrack process --runs runs.toml --out results/\n\nWrites results/table4.{md,csv,tex,json}, table2.md, trajectories_*.svg, heading_*.svg, drift.svg;\ntrajectories of the videos go to results/tracks/ and are reused while up to date."
)]
pub struct ProcessArgs {
    /// Runs manifest (runs.toml).
    #[arg(long)]
    pub runs: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// How the runs become Table 4.
    #[command(flatten)]
    pub group_stats: GroupStatsArgs,
    /// Re-track every video, replacing files in <out>/tracks that omnitrack did not write
    /// (without it, a CSV there without its `.track.json` record is refused).
    #[arg(long)]
    pub force: bool,
}

/// The top-level entry point of `omnitrack process`: tracks, computes and writes every
/// table and plot of a manifest.
pub fn run(a: &ProcessArgs) -> Result<Outcome> {
    let m = crate::model::manifest::load_manifest(&a.runs)?;
    // The tables' names are known before the work (the plots' are checked as written).
    let tables: Vec<PathBuf> = crate::app::process::TABLE_FILES
        .iter()
        .map(|f| a.out.join(f))
        .collect();
    let mut outputs = vec![out("--out", &a.out, OutKind::Dir)];
    outputs.extend(tables.iter().map(|p| out("--out", p, OutKind::File)));
    check_outputs(&manifest_inputs(&m), &outputs)?;
    let out =
        crate::app::process::process(&m, &a.group_stats.options(a.out.join("tracks"), a.force))?;
    print_warnings(&out.warnings);
    let set = crate::io::OutputSet::new();
    let files = crate::app::process::write_outputs(&set, &out, &a.out, &manifest_inputs(&m))?;
    set.commit()?;
    print!("{}", crate::report::tables::table4_markdown(&out.table4));
    println!(
        "tracked {} videos; wrote {} files to {}",
        out.tracked,
        files.len(),
        a.out.display()
    );
    Ok(Outcome::Ok)
}
