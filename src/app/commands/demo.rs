//! `omnitrack demo`: the whole pipeline on a simulated stand, against its ground truth.

use crate::app::args::Outcome;
use crate::sim::dataset::SimConfig;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack demo`: the whole pipeline on a simulated stand, against ground truth.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack demo                 # reduced dataset, about 6 minutes on 2 cores (30 s once simulated; its log times each step)\n  omnitrack demo --full          # the paper-scale 4K dataset (long)\n  omnitrack demo --calib-views 24 --seed 3 --out out/demo-24   # the same stand calibrated from fewer board views"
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
    /// Board views to calibrate from, instead of the dataset's own (`SimConfig::demo`,
    /// or `SimConfig::default` with --full).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(crate::calib::fit::MIN_VIEWS as u64..=1000))]
    pub calib_views: Option<usize>,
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
            config: config_of(a),
        },
        &set,
    )?;
    println!("\n{}", r.summary);
    Ok(Outcome::Ok)
}

/// The simulation settings `a` asks for beyond the dataset's own: None without
/// `--calib-views`, else the reduced (or, with `--full`, the paper-scale) dataset with
/// that many board views.
fn config_of(a: &DemoArgs) -> Option<SimConfig> {
    let base = if a.full {
        SimConfig::default()
    } else {
        SimConfig::demo()
    };
    a.calib_views.map(|n| SimConfig {
        calib_views: n,
        ..base
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calib_views_change_only_the_board_views_of_the_chosen_dataset() {
        let args = |full, calib_views| DemoArgs {
            out: PathBuf::from("out/demo"),
            full,
            seed: 1,
            fresh: false,
            calib_views,
        };
        assert!(config_of(&args(false, None)).is_none());
        // Everything but the view count is the chosen dataset's own.
        let same = |c: SimConfig, base: SimConfig| {
            let views = c.calib_views;
            let c = SimConfig {
                calib_views: base.calib_views,
                ..c
            };
            (
                views,
                toml::to_string(&c).unwrap() == toml::to_string(&base).unwrap(),
            )
        };
        let demo = config_of(&args(false, Some(24))).unwrap();
        assert_eq!(same(demo, SimConfig::demo()), (24, true));
        let full = config_of(&args(true, Some(60))).unwrap();
        assert_eq!(same(full, SimConfig::default()), (60, true));
    }
}
