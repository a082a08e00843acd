//! `omnitrack calibrate`: the camera's intrinsics and their covariance from ChArUco
//! views (images, folders, videos), with held-out folds and the stand's uncertainty.

use crate::app::args::{f64_in, given, out, parse_field, Outcome, PAPER_FIELD_ARG};
use crate::calib::{self, CalibOptions};
use crate::io::outputs::{check_outputs, OutKind};
use crate::io::OutputSet;
use crate::model::camera::LensModel;
use crate::model::targets::board::BoardSpec;
use anyhow::Result;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// Lens model choice on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// k1 k2 p1 p2 k3 (OpenCV default).
    Standard,
    /// k1 k2 p1 p2 k3 k4 k5 k6.
    Rational,
    /// Fisheye k1 k2 k3 k4.
    Fisheye,
}

/// `omnitrack calibrate`: camera calibration from ChArUco views.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack calibrate --board calib/board.toml --out camera.yaml shots/\n  omnitrack calibrate --board data/caliscope/board.toml --out cam.yaml --report cam.json data/caliscope/cam_2.mp4\n  omnitrack calibrate --board calib/board.toml --out cam.yaml --every 10 --max-views 60 calib.mp4"
)]
pub struct CalibrateArgs {
    /// Board definition (board.toml).
    #[arg(long, default_value = "calib/board.toml")]
    pub board: PathBuf,
    /// Output camera file (OpenCV FileStorage YAML).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a JSON report (per-view errors, held-out error, coverage, warnings).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Lens model.
    #[arg(long, value_enum, default_value_t = ModelArg::Standard)]
    pub model: ModelArg,
    /// Keep k3 = 0 (standard model).
    #[arg(long)]
    pub fix_k3: bool,
    /// Keep k3 free even when the views do not constrain it.
    #[arg(long, conflicts_with = "fix_k3")]
    pub free_k3: bool,
    /// Use every N-th frame of videos.
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
    pub every: usize,
    /// At most K frames per video, spread evenly over it.
    #[arg(long, default_value_t = 80, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
    pub max_views: usize,
    /// Reject views with fewer ChArUco corners (at least 4: a view's pose needs them).
    #[arg(long, default_value_t = 8, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(4..=100_000))]
    pub min_corners: usize,
    /// Folds of the held-out error (0 to skip).
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=100))]
    pub folds: usize,
    /// With --report: the floor frame (ground.yaml with its covariance) for the stand's
    /// uncertainty at the field's centre and corners; without it, a nominal stand (the
    /// camera --camera-height-m above the field's centre, looking straight down).
    #[arg(long, requires = "report")]
    pub ground: Option<PathBuf>,
    /// With --report: the robot (marker size and height) for the stand's uncertainty;
    /// without it a 0.15 m marker 0.35 m above the floor.
    #[arg(long, requires = "report")]
    pub robot: Option<PathBuf>,
    /// Height of the nominal stand's camera above the floor (m), without --ground.
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true, value_parser = f64_in(0.1, 100.0, "m"))]
    pub camera_height_m: f64,
    /// Size of the field for the stand's uncertainty, WIDTHxHEIGHT in metres.
    #[arg(long, value_parser = parse_field, default_value = PAPER_FIELD_ARG)]
    pub field_m: (f64, f64),
    /// Images, folders of images, videos.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// The top-level entry point of `omnitrack calibrate`: calibrates the camera and writes
/// camera.yaml (and the report).
pub fn run(a: &CalibrateArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--board", &a.board)];
    inputs.extend(a.ground.as_deref().map(|p| ("--ground", p)));
    inputs.extend(a.robot.as_deref().map(|p| ("--robot", p)));
    inputs.extend(a.inputs.iter().map(|p| ("input", p.as_path())));
    let mut outputs = vec![out("--out", &a.out, OutKind::File)];
    outputs.extend(given(&[("--report", &a.report, OutKind::File)]));
    check_outputs(&inputs, &outputs)?;
    let spec = BoardSpec::load(&a.board)?;
    crate::numeric::keep_large_freed_buffers();
    let opts = CalibOptions {
        model: match a.model {
            ModelArg::Standard => LensModel::Standard,
            ModelArg::Rational => LensModel::Rational,
            ModelArg::Fisheye => LensModel::Fisheye,
        },
        fix_k3: a.fix_k3,
        auto_fix_k3: !a.free_k3,
        every: a.every,
        max_views: a.max_views,
        min_corners: a.min_corners,
        folds: a.folds,
        progress: true,
        ..CalibOptions::default()
    };
    let mut cal = calib::calibrate_inputs(&spec, &a.inputs, &opts)?;
    let set = OutputSet::new();
    cal.camera.save(&set, &a.out)?;
    if let Some(r) = &a.report {
        cal.report.stand_uncertainty = super::uncertainty::calibration_stand_uncertainty(
            &cal.camera,
            a.ground.as_deref(),
            a.robot.as_deref(),
            a.camera_height_m,
            a.field_m,
        )?;
        cal.report.save(&set, r)?;
    }
    set.commit()?;
    let c = &cal.camera;
    let r = &cal.report;
    println!(
        "calibrated {}x{} ({} model) from {} views ({} rejected): RMS {:.3} px{}",
        c.width,
        c.height,
        c.model.name(),
        r.views_used,
        r.views_rejected.len(),
        r.rms_px,
        r.holdout_rms_px
            .map(|h| format!(", held-out {h:.3} px"))
            .unwrap_or_default()
    );
    println!(
        "  fx {:.2}  fy {:.2}  cx {:.2}  cy {:.2} px",
        c.fx, c.fy, c.cx, c.cy
    );
    println!(
        "  distortion {:?}",
        c.dist.iter().map(|d| format!("{d:.5}")).collect::<Vec<_>>()
    );
    println!("  coverage {:.0} % of the image", 100.0 * r.coverage);
    if let Some(u) = &r.stand_uncertainty {
        println!("  stand uncertainty ({}; {}):", u.floor_frame, u.marker);
        for p in &u.points {
            println!(
                "    at ({:.2}, {:.2}) m: position {:.3} mm, heading {:.4} deg",
                p.x_m, p.y_m, p.sigma_xy_mm, p.sigma_phi_deg
            );
        }
    }
    for w in &r.warnings {
        eprintln!("omnitrack: warning: {w}");
    }
    println!(
        "wrote {}{}",
        a.out.display(),
        a.report
            .as_ref()
            .map(|r| format!(", {}", r.display()))
            .unwrap_or_default()
    );
    Ok(Outcome::Ok)
}
