//! `omnitrack simulate`: a simulated stand dataset with exact ground truth.

use crate::app::args::{f64_in, out, parse_resolution, Outcome};
use crate::io::outputs::{check_outputs, OutKind};
use crate::sim::dataset::start_dataset_dir;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack simulate`: a simulated stand dataset with exact ground truth.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack simulate --out sim/                      # paper scale: 4K, 10 runs per group\n  omnitrack simulate --out sim/ --resolution 1920x1080 --runs-per-group 5 --fps 10\n  omnitrack simulate --out sim/ --config sim.toml --seed 7\n  omnitrack simulate --out sim/ --camera uvc                 # MJPEG MKV like the ELP 4K USB camera"
)]
pub struct SimulateArgs {
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Simulation settings (sim.toml); defaults when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replace an earlier simulated dataset in --out (the folder is cleared first).
    #[arg(long)]
    pub force: bool,
    /// Seed of all random draws.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Resolution WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Runs per group.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
    pub runs_per_group: Option<usize>,
    /// Video frame rate (0.1 to 1000 frames/s).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(0.1, 1000.0, "frames/s"))]
    pub fps: Option<f64>,
    /// Camera preset: ideal (the default camera: grey frames, global shutter, H.264 MP4),
    /// uvc (the ELP 4K USB camera: 30 ms rolling shutter, colour chain, MJPEG in
    /// Matroska with jittered time stamps and dropped frames), uvc-h264 (the same frames
    /// and time stamps as H.264 in Matroska).
    #[arg(long, value_parser = ["ideal", "uvc", "uvc-h264"])]
    pub camera: Option<String>,
}

/// The simulation settings from a file and command-line overrides.
pub fn sim_config(a: &SimulateArgs) -> Result<crate::sim::dataset::SimConfig> {
    let mut cfg = match &a.config {
        Some(p) => crate::sim::dataset::SimConfig::load(p)?,
        None => crate::sim::dataset::SimConfig::default(),
    };
    if let Some(c) = &a.camera {
        cfg = cfg.with_camera_preset(c)?;
    }
    if let Some(s) = a.seed {
        cfg.seed = s;
    }
    if let Some(r) = a.resolution {
        cfg.resolution = r;
    }
    if let Some(n) = a.runs_per_group {
        cfg.runs_per_group = n;
    }
    if let Some(f) = a.fps {
        cfg.fps = f;
    }
    Ok(cfg)
}

/// The top-level entry point of `omnitrack simulate`: writes a simulated dataset.
pub fn run(a: &SimulateArgs) -> Result<Outcome> {
    check_outputs(
        &a.config
            .iter()
            .map(|p| ("--config", p.as_path()))
            .collect::<Vec<_>>(),
        &[out("--out", &a.out, OutKind::Dir)],
    )?;
    let cfg = sim_config(a)?;
    // The simulator renames file by file (an interrupted run leaves whole files).
    let set = crate::io::OutputSet::at_once();
    start_dataset_dir(&set, &a.out, a.force)?;
    let s = crate::sim::dataset::simulate(&set, &cfg, &a.out, true)?;
    println!(
        "simulated {}x{}: {} calibration images, {} sheet images, {} plane images, {} runs ({} frames) in {:.0} s -> {}",
        cfg.resolution.0,
        cfg.resolution.1,
        s.calib_images,
        s.check_images,
        s.plane_images,
        s.runs,
        s.frames,
        s.elapsed_s,
        s.dir.display()
    );
    Ok(Outcome::Ok)
}
