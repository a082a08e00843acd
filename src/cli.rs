//! The command-line interface: one argument struct and one top-level function per
//! command. Each function reads its inputs, calls the library, writes its outputs and
//! prints a short summary; errors bubble up to `main`, which prints them as one line.
//! Exit codes: 0 ok, 1 the command ran but its verdict is "no" (e.g. `check` failed),
//! 2 error.

use crate::board::{Board, BoardSpec};
use crate::calibrate::{self, CalibOptions};
use crate::camera::{Camera, LensModel};
use crate::draw::WriteOptions;
use crate::kinematics;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// What a command's run amounts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Done, and (where there is a verdict) it is "yes".
    Ok,
    /// Ran fine but the verdict is "no" (exit code 1).
    Fail,
}

/// `omnitrack board`: a printable ChArUco board.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack board --board calib/board.toml --out board.svg\n  omnitrack board --board calib/board.toml --out board.png --dpi 300\n  omnitrack board --board calib/board.toml --out board.pdf"
)]
pub struct BoardArgs {
    /// Board definition (board.toml).
    #[arg(long, default_value = "calib/board.toml")]
    pub board: PathBuf,
    /// Output file: .svg (millimetres), .png (with its DPI recorded) or .pdf.
    #[arg(long)]
    pub out: PathBuf,
    /// Resolution of PNG output (dots per inch).
    #[arg(long, default_value_t = 300.0)]
    pub dpi: f64,
    /// White margin around the board (mm).
    #[arg(long, default_value_t = 10.0)]
    pub margin_mm: f64,
}

/// Writes a printable board.
pub fn run_board(a: &BoardArgs) -> Result<Outcome> {
    let board = Board::load(&a.board)?;
    if !(a.dpi.is_finite() && a.dpi > 0.0) {
        bail!("--dpi must be positive, got {}", a.dpi);
    }
    let page = board.layout.printable(a.margin_mm)?;
    page.write(&a.out, &WriteOptions::print(a.dpi))?;
    println!(
        "wrote {} ({:.0} x {:.0} mm): {} x {} squares of {:.1} mm, {} markers of {}",
        a.out.display(),
        page.width,
        page.height,
        board.spec.squares_x,
        board.spec.squares_y,
        board.spec.square_m * 1000.0,
        board.spec.n_markers(),
        board.spec.dictionary
    );
    Ok(Outcome::Ok)
}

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
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// At most K frames per video, spread evenly over it.
    #[arg(long, default_value_t = 80)]
    pub max_views: usize,
    /// Reject views with fewer ChArUco corners.
    #[arg(long, default_value_t = 8)]
    pub min_corners: usize,
    /// Folds of the held-out error (0 to skip).
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Images, folders of images, videos.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// Calibrates the camera.
pub fn run_calibrate(a: &CalibrateArgs) -> Result<Outcome> {
    let spec = BoardSpec::load(&a.board)?;
    if a.every == 0 || a.max_views == 0 {
        bail!("--every and --max-views must be at least 1");
    }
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
    let cal = calibrate::calibrate_inputs(&spec, &a.inputs, &opts)?;
    cal.camera.save(&a.out)?;
    if let Some(r) = &a.report {
        cal.report.save(r)?;
    }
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
    for w in &r.warnings {
        println!("  warning: {w}");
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

/// `omnitrack undistort`: undistorted copies of images and videos.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  omnitrack undistort --camera camera.yaml --out undistorted/ field.png run.mp4"
)]
pub struct UndistortArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// 0 = only valid pixels (zoomed), 1 = all source pixels (black borders).
    #[arg(long, default_value_t = 0.0)]
    pub alpha: f64,
    /// Images, folders, videos.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// Undistorts images and videos.
pub fn run_undistort(a: &UndistortArgs) -> Result<Outcome> {
    let cam = Camera::load(&a.camera)?;
    let inputs = calibrate::collect_inputs(&a.inputs)?;
    let written = crate::undistort::undistort_inputs(&cam, &inputs, &a.out, a.alpha)?;
    for w in &written {
        println!("wrote {}", w.display());
    }
    Ok(Outcome::Ok)
}

/// `omnitrack kinematics`: drive speeds <-> trajectory angle (paper eq. 2.1-2.6).
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack kinematics --v13 -100 --v24 50\n  omnitrack kinematics --angle 18.44 --speed 100 --json\n  omnitrack kinematics --table2\n\nSign convention: a negative track speed drives the body forward (+y), as in the paper's Table 2;\nalpha is the direction of motion in the body frame, 0 = sideways (+x), 90 = along the main axis."
)]
pub struct KinematicsArgs {
    /// Speed of tracks 1 and 3 (mm/s).
    #[arg(long, allow_hyphen_values = true, requires = "v24")]
    pub v13: Option<f64>,
    /// Speed of tracks 2 and 4 (mm/s).
    #[arg(long, allow_hyphen_values = true, requires = "v13")]
    pub v24: Option<f64>,
    /// Inverse: trajectory angle alpha (deg).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["v13", "v24"])]
    pub angle: Option<f64>,
    /// Inverse: speed of the body (mm/s).
    #[arg(long, default_value_t = 100.0)]
    pub speed: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Print the paper's Table 2 expected angles beside the exact values.
    #[arg(long)]
    pub table2: bool,
}

/// Forward or inverse kinematics.
pub fn run_kinematics(a: &KinematicsArgs) -> Result<Outcome> {
    if a.table2 {
        print!("{}", crate::report::tables::kinematics_table2_text());
        return Ok(Outcome::Ok);
    }
    let (drives, v) = match (a.v13, a.v24, a.angle) {
        (Some(v13), Some(v24), None) => {
            let d = kinematics::DriveSpeeds {
                v13_mm_s: v13,
                v24_mm_s: v24,
            };
            (None, kinematics::forward(d))
        }
        (None, None, Some(angle)) => {
            if !(a.speed.is_finite() && a.speed > 0.0) {
                bail!("--speed must be a positive speed in mm/s, got {}", a.speed);
            }
            let d = kinematics::inverse(angle, a.speed);
            (Some(d), kinematics::forward(d))
        }
        _ => bail!("give --v13 and --v24 (forward), or --angle and --speed (inverse), or --table2"),
    };
    if a.json {
        let mut obj = serde_json::json!({
            "v_x_mm_s": v.v_x_mm_s, "v_y_mm_s": v.v_y_mm_s, "speed_mm_s": v.speed_mm_s, "alpha_deg": v.alpha_deg,
        });
        if let Some(d) = drives {
            obj["v13_mm_s"] = d.v13_mm_s.into();
            obj["v24_mm_s"] = d.v24_mm_s.into();
        }
        println!("{}", serde_json::to_string_pretty(&obj).context("json")?);
    } else {
        if let Some(d) = drives {
            println!(
                "drive speeds: v13 = {:.3} mm/s, v24 = {:.3} mm/s",
                d.v13_mm_s, d.v24_mm_s
            );
        }
        println!(
            "v_x = {:.3} mm/s, v_y = {:.3} mm/s, speed = {:.3} mm/s, alpha = {:.3} deg",
            v.v_x_mm_s, v.v_y_mm_s, v.speed_mm_s, v.alpha_deg
        );
    }
    Ok(Outcome::Ok)
}
