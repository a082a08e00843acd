//! `omnitrack stats`: Table 4 (drift statistics) and Table 2 from a runs manifest, as
//! Markdown, JSON, CSV and LaTeX; videos are tracked (or taken from their cached
//! trajectory) first.

use crate::app::args::{given, manifest_inputs, out, print_warnings, GroupStatsArgs, Outcome};
use crate::io::outputs::{check_outputs, OutKind};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack stats`: Table 4 and Table 2 from a runs manifest.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack stats --runs runs.toml --out table4.md\n  omnitrack stats --runs runs.toml --out table4.md --json t4.json --csv t4.csv --latex t4.tex --trim 1\n\n`omnitrack stats --help` prints the exact definitions of every figure."
)]
pub struct StatsArgs {
    /// Runs manifest (runs.toml).
    #[arg(long)]
    pub runs: PathBuf,
    /// Table 4 in Markdown.
    #[arg(long)]
    pub out: PathBuf,
    /// Also as JSON (groups with per-run figures).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Also as LaTeX (booktabs).
    #[arg(long)]
    pub latex: Option<PathBuf>,
    /// Table 2 check (expected vs obtained trajectory angle) in Markdown.
    #[arg(long)]
    pub table2: Option<PathBuf>,
    /// How the runs become Table 4.
    #[command(flatten)]
    pub group_stats: GroupStatsArgs,
    /// Where trajectories of video runs are kept (tracked when missing, outdated or
    /// damaged); a file there that omnitrack did not write (a CSV without its
    /// `.track.json` record) is refused unless --force.
    #[arg(long)]
    pub tracks: Option<PathBuf>,
    /// Re-track every video, replacing files in the tracks folder that omnitrack did not
    /// write.
    #[arg(long)]
    pub force: bool,
    /// Also print every run's drift rate with its standard error (and whether it was kept).
    #[arg(long)]
    pub per_run: bool,
}

/// The top-level entry point of `omnitrack stats`: computes Table 4 (and Table 2) of a
/// manifest and writes them.
pub fn run(a: &StatsArgs) -> Result<Outcome> {
    let m = crate::model::manifest::load_manifest(&a.runs)?;
    let mut outputs = vec![out("--out", &a.out, OutKind::File)];
    outputs.extend(given(&[
        ("--json", &a.json, OutKind::File),
        ("--csv", &a.csv, OutKind::File),
        ("--latex", &a.latex, OutKind::File),
        ("--table2", &a.table2, OutKind::File),
        ("--tracks", &a.tracks, OutKind::Dir),
    ]));
    check_outputs(&manifest_inputs(&m), &outputs)?;
    let tracks = a.tracks.clone().unwrap_or_else(|| {
        a.out
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("tracks")
    });
    let out = crate::app::process::process(&m, &a.group_stats.options(tracks, a.force))?;
    print_warnings(&out.warnings);
    let md = crate::report::tables::table4_markdown(&out.table4);
    let set = crate::io::OutputSet::new();
    let file = md.clone() + &crate::app::process::warnings_markdown(&out.warnings);
    set.write(&a.out, file.as_bytes())?;
    if let Some(p) = &a.json {
        set.write(p, crate::app::process::report_json(&out)?.as_bytes())?;
    }
    if let Some(p) = &a.csv {
        set.write(p, crate::report::tables::table4_csv(&out.table4).as_bytes())?;
    }
    if let Some(p) = &a.latex {
        set.write(
            p,
            crate::report::tables::table4_latex(&out.table4).as_bytes(),
        )?;
    }
    if let Some(p) = &a.table2 {
        set.write(
            p,
            crate::report::tables::table2_markdown(&out.groups).as_bytes(),
        )?;
    }
    set.commit()?;
    print!("{md}");
    if a.per_run {
        println!();
        print!("{}", crate::report::tables::per_run_markdown(&out.groups));
    }
    println!("wrote {}", a.out.display());
    Ok(Outcome::Ok)
}
