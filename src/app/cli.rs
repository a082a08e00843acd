//! The command-line interface: one argument struct and one top-level function per
//! command. Each function reads its inputs, calls the library, writes its outputs and
//! prints a short summary; errors bubble up to `main`, which prints them as one line.
//! Exit codes: 0 ok, 1 the command ran but its verdict is "no" (e.g. `check` failed),
//! 2 error.

use crate::calib::{self, CalibOptions};
use crate::io::outputs::{check_outputs, OutKind, Output, DRAWING_FORMATS};
use crate::model::camera::{Camera, LensModel};
use crate::model::kinematics;
use crate::model::targets::board::{Board, BoardSpec};
use crate::report::canvas::WriteOptions;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use opencv::prelude::*;
use std::path::{Path, PathBuf};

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
    check_outputs(
        &[("--board", &a.board)],
        &[out("--out", &a.out, OutKind::FileAs(DRAWING_FORMATS))],
    )?;
    in_range("--margin-mm", a.margin_mm, 0.0, 1000.0, "mm")?;
    in_range("--dpi", a.dpi, 1.0, 2400.0, "dots per inch")?;
    let board = Board::load(&a.board)?;
    let page = crate::report::print::board_page(&board.layout, a.margin_mm)?;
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
    #[arg(long, default_value_t = 4.0)]
    pub camera_height_m: f64,
    /// Size of the field for the stand's uncertainty, WIDTHxHEIGHT in metres.
    #[arg(long, value_parser = parse_field, default_value = "3.0x2.4")]
    pub field_m: (f64, f64),
    /// Images, folders of images, videos.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// Calibrates the camera.
pub fn run_calibrate(a: &CalibrateArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--board", &a.board)];
    inputs.extend(a.ground.as_deref().map(|p| ("--ground", p)));
    inputs.extend(a.robot.as_deref().map(|p| ("--robot", p)));
    inputs.extend(a.inputs.iter().map(|p| ("input", p.as_path())));
    in_range("--camera-height-m", a.camera_height_m, 0.1, 100.0, "m")?;
    let mut outputs = vec![out("--out", &a.out, OutKind::File)];
    outputs.extend(given(&[("--report", &a.report, OutKind::File)]));
    check_outputs(&inputs, &outputs)?;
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
    let mut cal = calib::calibrate_inputs(&spec, &a.inputs, &opts)?;
    cal.camera.save(&a.out)?;
    if let Some(r) = &a.report {
        cal.report.stand_uncertainty = crate::app::uncertainty::calibration_stand_uncertainty(
            &cal.camera,
            a.ground.as_deref(),
            a.robot.as_deref(),
            a.camera_height_m,
            a.field_m,
        )?;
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
    after_help = "Example:\n  omnitrack undistort --camera camera.yaml --out undistorted/ field.png run.mp4\n\nPNG and JPEG images keep their names (other image formats become <name>.png); videos become\n<name>.mkv, colour Motion JPEG (quality 95) with the source's time stamps."
)]
pub struct UndistortArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Output folder (created if missing).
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
    check_outputs(
        &[("--camera", &a.camera)],
        &[out("--out", &a.out, OutKind::Dir)],
    )?;
    let cam = Camera::load(&a.camera)?;
    let inputs = crate::io::media::collect_inputs(&a.inputs)?;
    undistort_targets_are_new(&inputs, &a.out)?;
    in_range("--alpha", a.alpha, 0.0, 1.0, "")?;
    let written = crate::calib::undistort::undistort_inputs(&cam, &inputs, &a.out, a.alpha)?;
    for w in &written {
        println!("wrote {}", w.display());
    }
    Ok(Outcome::Ok)
}

/// Each undistorted copy is written to [`crate::calib::undistort::output_path`]: none may
/// be an input, and no two inputs may have the same copy (the second would replace the
/// first).
fn undistort_targets_are_new(inputs: &[crate::io::media::Input], out_dir: &Path) -> Result<()> {
    let paths: Vec<&Path> = inputs
        .iter()
        .map(|i| match i {
            crate::io::media::Input::Image(p) | crate::io::media::Input::Video(p) => p.as_path(),
        })
        .collect();
    let mut targets: Vec<(PathBuf, &Path)> = Vec::new();
    for (inp, p) in inputs.iter().zip(&paths) {
        let t = crate::calib::undistort::output_path(inp, out_dir)?;
        if let Some(q) = paths.iter().find(|q| crate::io::outputs::same_file(&t, q)) {
            bail!("--out {}: the undistorted copy of {} would replace the input {}; choose another folder", out_dir.display(), p.display(), q.display());
        }
        if let Some((_, first)) = targets.iter().find(|(u, _)| *u == t) {
            bail!(
                "{} and {} would have the same undistorted copy {}",
                first.display(),
                p.display(),
                t.display()
            );
        }
        targets.push((t, p));
    }
    Ok(())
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
    /// Inverse: speed of the body (mm/s) [default: 100].
    #[arg(long, requires = "angle", conflicts_with_all = ["v13", "v24"])]
    pub speed: Option<f64>,
    /// Print JSON.
    #[arg(long, conflicts_with = "table2")]
    pub json: bool,
    /// Print the paper's Table 2 expected angles beside the exact values.
    #[arg(long, conflicts_with_all = ["v13", "v24", "angle", "speed"])]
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
            for (name, v) in [("--v13", v13), ("--v24", v24)] {
                if !v.is_finite() {
                    bail!("{name} must be a finite speed in mm/s, got {v}");
                }
            }
            let d = kinematics::DriveSpeeds {
                v13_mm_s: v13,
                v24_mm_s: v24,
            };
            (None, kinematics::forward(d))
        }
        (None, None, Some(angle)) => {
            let speed = a.speed.unwrap_or(100.0);
            if !angle.is_finite() {
                bail!("--angle must be a finite angle in degrees, got {angle}");
            }
            in_range("--angle", angle, -360.0, 360.0, "deg")?;
            in_range("--speed", speed, 1e-3, 1e5, "mm/s")?;
            let d = kinematics::inverse(angle, speed);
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
    #[arg(long)]
    pub fps: Option<f64>,
    /// Camera preset: ideal (the default camera: grey frames, global shutter, H.264 MP4),
    /// uvc (the ELP 4K USB camera: 30 ms rolling shutter, colour chain, MJPEG in
    /// Matroska with jittered time stamps and dropped frames), uvc-h264 (the same frames
    /// and time stamps as H.264 in Matroska).
    #[arg(long, value_parser = ["ideal", "uvc", "uvc-h264"])]
    pub camera: Option<String>,
}

pub(crate) fn parse_field(s: &str) -> std::result::Result<(f64, f64), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT in metres, e.g. 3.0x2.4"))?;
    let w: f64 = w.trim().parse().map_err(|_| format!("`{s}`: bad width"))?;
    let h: f64 = h.trim().parse().map_err(|_| format!("`{s}`: bad height"))?;
    if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
        return Err(format!("`{s}`: the field must have a positive size"));
    }
    Ok((w, h))
}

fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 1920x1080"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("`{s}`: bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("`{s}`: bad height"))?;
    if w < 64 || h < 64 {
        return Err(format!("`{s}`: too small"));
    }
    Ok((w, h))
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
        in_range("--fps", f, 0.1, 1000.0, "frames/s")?;
        cfg.fps = f;
    }
    Ok(cfg)
}

/// Writes a simulated dataset.
pub fn run_simulate(a: &SimulateArgs) -> Result<Outcome> {
    check_outputs(
        &a.config
            .iter()
            .map(|p| ("--config", p.as_path()))
            .collect::<Vec<_>>(),
        &[out("--out", &a.out, OutKind::Dir)],
    )?;
    let cfg = sim_config(a)?;
    prepare_dataset_dir(&a.out, a.force)?;
    let s = crate::sim::dataset::simulate(&cfg, &a.out, true)?;
    println!(
        "simulated {}x{}: {} calibration images, {} sheet images, {} runs ({} frames) in {:.0} s -> {}",
        cfg.resolution.0,
        cfg.resolution.1,
        s.calib_images,
        s.check_images,
        s.runs,
        s.frames,
        s.elapsed_s,
        s.dir.display()
    );
    Ok(Outcome::Ok)
}

/// A dataset goes into an empty folder, so files of an older dataset are never mixed with
/// the new one; `--force` clears a folder that holds an earlier simulated dataset (one
/// with sim.toml and runs.toml) first, and nothing else.
fn prepare_dataset_dir(dir: &Path, force: bool) -> Result<()> {
    let Ok(mut entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    if entries.next().is_none() {
        return Ok(());
    }
    let is_dataset = dir.join("sim.toml").is_file() && dir.join("runs.toml").is_file();
    match (force, is_dataset) {
        (false, _) => bail!(
            "--out {}: folder is not empty; give an empty or new folder, or --force to replace an earlier dataset there",
            dir.display()
        ),
        (true, false) => bail!(
            "--out {}: folder is not empty and holds no simulated dataset (sim.toml, runs.toml); refusing to clear it",
            dir.display()
        ),
        (true, true) => std::fs::remove_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("--out {}: cannot clear the folder: {e}", dir.display())),
    }
}

/// `omnitrack ground`: the floor frame from a sheet (or board) lying on the floor.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack ground --camera camera.yaml --sheet calib/a0_sheet.toml --out ground.yaml ground.png\n  omnitrack ground --camera camera.yaml --board calib/board.toml --out ground.yaml floor1.png floor2.png"
)]
pub struct GroundArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// The A0 sheet lying on the floor (its bottom-left corner is the origin).
    #[arg(long, conflicts_with = "board")]
    pub sheet: Option<PathBuf>,
    /// A ChArUco board lying face up on the floor instead (a small board pins the floor's
    /// tilt less well than the A0 sheet: prefer the sheet).
    #[arg(long)]
    pub board: Option<PathBuf>,
    /// Output ground.yaml.
    #[arg(long)]
    pub out: PathBuf,
    /// Largest RMS reprojection error accepted (px); a larger one means the images or
    /// files do not agree (typically 0.02-0.1 px).
    #[arg(long, default_value_t = 1.0)]
    pub max_reprojection_px: f64,
    /// Images of the sheet on the floor (camera and sheet not moved between them).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
}

/// Finds the floor frame.
pub fn run_ground(a: &GroundArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--camera", &a.camera)];
    inputs.extend(a.sheet.as_deref().map(|p| ("--sheet", p)));
    inputs.extend(a.board.as_deref().map(|p| ("--board", p)));
    inputs.extend(a.images.iter().map(|p| ("image", p.as_path())));
    check_outputs(&inputs, &[out("--out", &a.out, OutKind::File)])?;
    in_range(
        "--max-reprojection-px",
        a.max_reprojection_px,
        0.0,
        1e3,
        "px",
    )?;
    let cam = Camera::load(&a.camera)?;
    let mut images = Vec::new();
    for p in &a.images {
        let g = crate::io::media::read_gray(p)?;
        let dims = (g.cols() as u32, g.rows() as u32);
        crate::model::stand::check_size(&cam, &p.display().to_string(), "image", dims)?;
        images.push((p.display().to_string(), g));
    }
    let ground = match (&a.sheet, &a.board) {
        (Some(s), None) => crate::calib::floor::ground_from_sheet(
            &cam,
            &crate::model::targets::sheet::SheetSpec::load(s)?,
            &images,
        )?,
        (None, Some(b)) => crate::calib::floor::ground_from_board(&cam, &Board::load(b)?, &images)?,
        _ => bail!("give --sheet or --board: the reference lying on the floor"),
    };
    refuse_inconsistent_ground(&ground, &a.images, a.max_reprojection_px)?;
    ground.save(&a.out)?;
    let c = ground.camera_centre_m();
    println!(
        "floor frame from {} points in {} image(s): reprojection {:.3} px; camera at ({:.3}, {:.3}, {:.3}) m\nwrote {}",
        ground.points,
        ground.images,
        ground.reprojection_px,
        c.x,
        c.y,
        c.z,
        a.out.display()
    );
    Ok(Outcome::Ok)
}

/// A floor frame whose points do not fit one plane pose (the sheet moved between images,
/// a wrong sheet definition, a wrong camera file) is refused with what to check.
fn refuse_inconsistent_ground(
    g: &crate::model::frames::Ground,
    images: &[PathBuf],
    max_px: f64,
) -> Result<()> {
    if g.reprojection_px <= max_px {
        return Ok(());
    }
    let worst = g
        .image_reprojection_px
        .iter()
        .zip(images)
        .max_by(|a, b| a.0.total_cmp(b.0))
        .map(|(e, p)| format!("; worst image {} at {e:.2} px", p.display()))
        .unwrap_or_default();
    bail!(
        "floor frame refused: reprojection {:.2} px is above --max-reprojection-px {max_px}{worst}: check that the sheet did not move between the images, that the sheet file matches the print, and that the camera file is this camera's",
        g.reprojection_px
    )
}

/// `omnitrack track`: x_p, y_p, phi of the robot in every frame of a run.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack track --camera camera.yaml --ground ground.yaml --robot data/robot.toml --out run.csv run.mp4\n  omnitrack track ... --report run.json --tum run.tum --plot run.svg run.mp4\n  omnitrack track ... --fps 30 --out run.csv frames/          # a folder of images\n  omnitrack track ... --device /dev/video0 --out live.csv    # the ELP 4K camera: MJPEG 3840x2160 at 30 frames/s\n  omnitrack track ... --realtime --out run.csv run.mkv       # a recording, paced as the camera delivered it\n\nLive runs (--device, --realtime) append each measured row to <out>.partial as it is measured (flushed\nevery quarter second; with a read-out time, one frame later, corrected for the rolling shutter); Ctrl-C ends the run cleanly: run.csv and the report are written with the frames\nso far, and <out>.partial is removed. A second Ctrl-C aborts."
)]
pub struct TrackArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Floor frame from `ground`.
    #[arg(long)]
    pub ground: PathBuf,
    /// Robot marker definition (robot.toml).
    #[arg(long)]
    pub robot: PathBuf,
    /// Output trajectory (run.csv: frame,time_s,x_p,y_p,phi_deg,residual_mm,sigma_xy_mm,sigma_phi_deg).
    #[arg(long)]
    pub out: PathBuf,
    /// Summary JSON: frames, measured, gaps, flagged jumps, residuals.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// TUM trajectory for evo (timestamp tx ty tz qx qy qz qw).
    #[arg(long)]
    pub tum: Option<PathBuf>,
    /// Plot of the trajectory with heading ticks (.svg, .png or .pdf).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Frame rate for image folders and for videos without time stamps (a video's times
    /// come from its time stamps).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Exit with an error, writing nothing, if reading had problems: the video ended early
    /// (truncated or corrupt), the decoder flagged damaged frames, or frames were dropped.
    #[arg(long)]
    pub strict: bool,
    /// Track a live camera (e.g. /dev/video0) through libavdevice instead of a file.
    #[arg(long, conflicts_with = "input")]
    pub device: Option<String>,
    /// The camera's frame size (with --device).
    #[arg(long, default_value = "3840x2160", requires = "device")]
    pub video_size: String,
    /// The camera's frame rate (with --device).
    #[arg(long, default_value = "30", requires = "device")]
    pub framerate: String,
    /// The camera's pixel format (with --device): mjpeg, yuyv422, h264...
    #[arg(long, default_value = "mjpeg", requires = "device")]
    pub input_format: String,
    /// libavdevice's input for --device (v4l2 on Linux).
    #[arg(long, default_value = "v4l2", requires = "device")]
    pub device_format: String,
    /// Read a video no faster than its time stamps, as a camera would deliver it (the live
    /// path on a recording: rows appear in `<out>.partial`, Ctrl-C ends the run cleanly).
    #[arg(long, conflicts_with = "device")]
    pub realtime: bool,
    /// Stop after this many frames.
    #[arg(long)]
    pub max_frames: Option<usize>,
    /// The rolling shutter's read-out time, first row to last (s), overriding camera.yaml's
    /// `readout_s`; 0 = treat the camera as a global shutter. See `omnitrack readout`.
    #[arg(long, value_name = "S")]
    pub readout_s: Option<f64>,
    /// Video file or folder of images.
    #[arg(required_unless_present = "device")]
    pub input: Option<PathBuf>,
}

/// Tracks one run.
pub fn run_track(a: &TrackArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--camera", &a.camera),
        ("--ground", &a.ground),
        ("--robot", &a.robot),
    ];
    inputs.extend(a.input.as_deref().map(|p| ("input", p)));
    let live = a.device.is_some() || a.realtime;
    let partial = PathBuf::from(format!("{}.partial", a.out.display()));
    let mut outputs = vec![out("--out", &a.out, OutKind::File)];
    if live {
        outputs.push(out("--out (its live rows)", &partial, OutKind::File));
    }
    outputs.extend(given(&[
        ("--report", &a.report, OutKind::File),
        ("--tum", &a.tum, OutKind::File),
        ("--plot", &a.plot, OutKind::FileAs(DRAWING_FORMATS)),
    ]));
    check_outputs(&inputs, &outputs)?;
    if let Some(f) = a.fps {
        in_range("--fps", f, 1e-3, 1e4, "frames/s")?;
    }
    if a.max_frames == Some(0) {
        bail!("--max-frames must be at least 1");
    }
    if let Some(r) = a.readout_s {
        in_range("--readout-s", r, 0.0, 1.0, "s")?;
    }
    let files = crate::model::stand::StandFiles {
        camera: a.camera.clone(),
        ground: a.ground.clone(),
        robot: a.robot.clone(),
    };
    let stand = crate::model::stand::Stand::load(&files, Default::default())?;
    let source = frame_source(a)?;
    let opts = crate::track::TrackOptions {
        progress: true,
        fps: a.fps,
        max_frames: a.max_frames,
        realtime: a.realtime,
        live_csv: live.then(|| partial.clone()),
        readout_s: a.readout_s,
    };
    if live {
        crate::io::stop_gracefully_on_signal();
    }
    let (samples, report) = crate::track::track(&source, &stand, &opts)?;
    let problems = report.reading_problems();
    if a.strict && !problems.is_empty() {
        bail!(
            "{}: {} (--strict: nothing written)",
            report.source,
            problems.join("; ")
        );
    }
    write_track_outputs(a, &source, &samples, &report, stand.robot.marker_height_m)?;
    if live {
        // The live rows are in run.csv now (renamed into place with the other outputs).
        let _ = std::fs::remove_file(&partial);
    }
    print_track_summary(&report);
    println!("wrote {}", a.out.display());
    Ok(Outcome::Ok)
}

/// The frames to track: a device, a folder of images (with --fps) or a video.
fn frame_source(a: &TrackArgs) -> Result<crate::track::FrameSource> {
    Ok(match (&a.device, &a.input) {
        (Some(d), _) => crate::track::FrameSource::Device(crate::io::video::DeviceSpec {
            path: d.clone(),
            format: a.device_format.clone(),
            options: vec![
                ("video_size".into(), a.video_size.clone()),
                ("framerate".into(), a.framerate.clone()),
                ("input_format".into(), a.input_format.clone()),
            ],
        }),
        (None, Some(p)) if p.is_dir() => {
            let items = crate::io::media::collect_inputs(std::slice::from_ref(p))?;
            let imgs: Vec<PathBuf> = items
                .into_iter()
                .filter_map(|i| match i {
                    crate::io::media::Input::Image(p) => Some(p),
                    crate::io::media::Input::Video(_) => None,
                })
                .collect();
            if imgs.is_empty() {
                bail!("{}: folder holds no images", p.display());
            }
            let fps = a.fps.ok_or_else(|| {
                anyhow::anyhow!("{}: give --fps for a folder of images", p.display())
            })?;
            crate::track::FrameSource::Images(imgs, fps)
        }
        (None, Some(p)) => crate::track::FrameSource::Video(p.clone()),
        (None, None) => bail!("give a video, a folder of images, or --device"),
    })
}

/// Writes run.csv and the optional report, TUM file and plot of a tracked run.
fn write_track_outputs(
    a: &TrackArgs,
    source: &crate::track::FrameSource,
    samples: &[crate::model::trajectory::PoseSample],
    report: &crate::track::TrackReport,
    marker_height_m: f64,
) -> Result<()> {
    crate::model::trajectory::write_run_csv(&a.out, samples)?;
    if let Some(r) = &a.report {
        crate::io::write_atomic(r, serde_json::to_string_pretty(report)?.as_bytes())?;
    }
    if let Some(t) = &a.tum {
        crate::model::trajectory::write_tum(t, samples, marker_height_m)?;
    }
    if let Some(p) = &a.plot {
        let series = crate::report::plot::TrajectorySeries {
            label: source.name(),
            points: samples.iter().map(|s| (s.x_p, s.y_p, s.phi_deg)).collect(),
        };
        crate::report::plot::trajectory_plot(&[series], &format!("Point P: {}", source.name()))
            .write(p, &WriteOptions::screen(2.0))?;
    }
    Ok(())
}

/// The one-line summary of a tracked run, and a warning for each kind of frame lost.
fn print_track_summary(report: &crate::track::TrackReport) {
    println!(
        "tracked {}: {} of {} frames measured, {} gaps, {} flagged jumps, mean residual {:.2} mm, {:.0} frames/s",
        report.source,
        report.measured,
        report.frames,
        report.gaps.len(),
        report.flagged_jumps.len(),
        report.mean_residual_mm,
        report.processing_fps
    );
    if let Some(s) = &report.stopped_early {
        eprintln!("omnitrack: warning: {}: {s}", report.source);
    }
    if report.readout_s > 0.0 {
        println!(
            "rolling shutter: readout_s {:.5} s, {} of {} measured frames corrected (time_s = the marker's read-out)",
            report.readout_s, report.rolling_shutter_corrected, report.measured
        );
    }
    if report.dropped_frames > 0 {
        let first = report.time_gaps.first().copied().unwrap_or([0.0, 0.0]);
        eprintln!(
            "omnitrack: warning: {}: {} frames dropped in {} time gaps of the stream's time stamps (the first from {:.3} s to {:.3} s)",
            report.source,
            report.dropped_frames,
            report.time_gaps.len(),
            first[0],
            first[1]
        );
    }
    if report.decode_errors > 0 || !report.damaged_frames.is_empty() {
        eprintln!(
            "omnitrack: warning: {}: {} decoding errors; {} frames damaged and not measured",
            report.source,
            report.decode_errors,
            report.damaged_frames.len()
        );
    }
    if report.untrusted_frames > 0 {
        eprintln!(
            "omnitrack: warning: {}: in {} frames the marker was seen but not measured: its edges could not be trusted (motion blur wider than the marker's border cell, or the marker partly hidden or cut by the image border)",
            report.source, report.untrusted_frames
        );
    }
}

/// `omnitrack sheet`: the printable A0 accuracy sheet.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack sheet --sheet calib/a0_sheet.toml --out sheet.pdf\n  omnitrack sheet --sheet calib/a0_sheet.toml --out sheet.png --dpi 150"
)]
pub struct SheetArgs {
    /// Sheet definition.
    #[arg(long, default_value = "calib/a0_sheet.toml")]
    pub sheet: PathBuf,
    /// Output: .svg (mm), .pdf, or .png (with its DPI recorded).
    #[arg(long)]
    pub out: PathBuf,
    /// PNG resolution (dots per inch).
    #[arg(long, default_value_t = 150.0)]
    pub dpi: f64,
}

/// Writes the printable sheet.
pub fn run_sheet(a: &SheetArgs) -> Result<Outcome> {
    check_outputs(
        &[("--sheet", &a.sheet)],
        &[out("--out", &a.out, OutKind::FileAs(DRAWING_FORMATS))],
    )?;
    in_range("--dpi", a.dpi, 1.0, 2400.0, "dots per inch")?;
    let sheet = crate::model::targets::sheet::SheetSpec::load(&a.sheet)?;
    crate::report::print::sheet_page(&sheet)?.write(&a.out, &WriteOptions::print(a.dpi))?;
    println!(
        "wrote {} ({}: {} markers, {:.0} x {:.0} mm)",
        a.out.display(),
        sheet.name,
        sheet.markers.len(),
        sheet.width_m * 1000.0,
        sheet.height_m * 1000.0
    );
    Ok(Outcome::Ok)
}

/// `omnitrack check`: the stand's accuracy from images of the A0 sheet.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack check --camera camera.yaml --ground ground.yaml --sheet calib/a0_sheet.toml --json check.json check/*.png\n  omnitrack check --camera camera.yaml --ground ground.yaml --sheet calib/a0_sheet.toml --tol-m 0.002 --tol-deg 0.1 --map field.svg check/\n\nExit code 0: every error within the tolerances; 1: some error beyond them; 2: error."
)]
pub struct CheckArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Floor frame from `ground` (recommended: without it scale cannot be checked).
    #[arg(long)]
    pub ground: Option<PathBuf>,
    /// Sheet definition.
    #[arg(long, default_value = "calib/a0_sheet.toml")]
    pub sheet: PathBuf,
    /// JSON report.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Field map of the errors (.svg, .png, .pdf); needs --ground.
    #[arg(long, requires = "ground")]
    pub map: Option<PathBuf>,
    /// Position tolerance (m); the paper's stand: 0.04.
    #[arg(long, default_value_t = 0.04)]
    pub tol_m: f64,
    /// Orientation tolerance (deg); the paper's stand: 1.
    #[arg(long, default_value_t = 1.0)]
    pub tol_deg: f64,
    /// Size of the measurement field drawn on the map, WIDTHxHEIGHT in metres.
    #[arg(long, value_parser = parse_field, default_value = "3.0x2.4")]
    pub field_m: (f64, f64),
    /// Images (or folders) of the sheet.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
}

/// Checks the stand's accuracy.
pub fn run_check(a: &CheckArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--camera", &a.camera), ("--sheet", &a.sheet)];
    inputs.extend(a.ground.as_deref().map(|p| ("--ground", p)));
    inputs.extend(a.images.iter().map(|p| ("image", p.as_path())));
    check_outputs(
        &inputs,
        &given(&[
            ("--json", &a.json, OutKind::File),
            ("--map", &a.map, OutKind::FileAs(DRAWING_FORMATS)),
        ]),
    )?;
    in_range("--tol-m", a.tol_m, 0.0, 10.0, "m")?;
    in_range("--tol-deg", a.tol_deg, 0.0, 180.0, "deg")?;
    in_range("--field-m (width)", a.field_m.0, 1e-3, 1e3, "m")?;
    in_range("--field-m (height)", a.field_m.1, 1e-3, 1e3, "m")?;
    let cam = Camera::load(&a.camera)?;
    let ground = a
        .ground
        .as_ref()
        .map(|g| crate::model::frames::Ground::load(g))
        .transpose()?;
    let sheet = crate::model::targets::sheet::SheetSpec::load(&a.sheet)?;
    let mut images = Vec::new();
    for i in crate::io::media::collect_inputs(&a.images)? {
        match i {
            crate::io::media::Input::Image(p) => {
                images.push((p.display().to_string(), crate::io::media::read_gray(&p)?))
            }
            crate::io::media::Input::Video(p) => bail!(
                "{}: check takes images of the sheet, not videos",
                p.display()
            ),
        }
    }
    let r = crate::check::check_images(&cam, ground.as_ref(), &sheet, &images, a.tol_m, a.tol_deg)?;
    for i in &r.images {
        match (&i.note, &i.errors) {
            (Some(n), _) => println!("{}: {n}", i.image),
            (None, None) => println!("{}: no marker measured", i.image),
            (None, Some(e)) => println!(
                "{}: {} markers, position error max {:.2} mm (rms {:.2}), orientation max {:.3} deg (rms {:.3}){}",
                i.image,
                i.markers.len(),
                e.pos_err_max_m * 1000.0,
                e.pos_err_rms_m * 1000.0,
                e.ang_err_max_deg,
                e.ang_err_rms_deg,
                if i.missing.is_empty() { String::new() } else { format!(", missing {:?}", i.missing) }
            ),
        }
    }
    let e = &r.overall.errors;
    println!(
        "overall ({} images): position error max {:.2} mm, rms {:.2} mm; orientation max {:.3} deg, rms {:.3} deg -> {} (tolerances {:.1} mm, {:.2} deg)",
        r.overall.images_measured,
        e.pos_err_max_m * 1000.0,
        e.pos_err_rms_m * 1000.0,
        e.ang_err_max_deg,
        e.ang_err_rms_deg,
        if r.overall.pass { "PASS" } else { "FAIL" },
        a.tol_m * 1000.0,
        a.tol_deg
    );
    if let Some(j) = &a.json {
        crate::io::write_atomic(j, serde_json::to_string_pretty(&r)?.as_bytes())?;
    }
    if let Some(m) = &a.map {
        crate::report::field_map::field_map(&r, &sheet, a.field_m)
            .write(m, &WriteOptions::screen(2.0))?;
    }
    Ok(if r.overall.pass {
        Outcome::Ok
    } else {
        Outcome::Fail
    })
}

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
    /// Runs dropped at each end of the drift ranking (the paper: 1).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub trim: usize,
    /// Delta degrees of freedom of the variance (1 = sample variance).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub ddof: usize,
    /// Where trajectories of video runs are kept (tracked when missing or outdated).
    #[arg(long)]
    pub tracks: Option<PathBuf>,
    /// Fastest plausible speed of P (m/s): faster steps between rows are outliers.
    #[arg(long, default_value_t = crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S)]
    pub max_speed: f64,
    /// Refuse (write nothing) when a run's video had reading problems: it ended early,
    /// the decoder flagged damaged frames, or frames were dropped. Without it they are
    /// warnings and listed per run in the JSON report.
    #[arg(long)]
    pub strict: bool,
    /// Also print every run's drift rate with its standard error (and whether it was kept).
    #[arg(long)]
    pub per_run: bool,
}

/// `v` as the value of `flag` if it is finite and within [min, max], else a one-line error.
pub(crate) fn in_range(flag: &str, v: f64, min: f64, max: f64, unit: &str) -> Result<f64> {
    if !(v.is_finite() && v >= min && v <= max) {
        bail!("{flag} must be between {min} and {max} {unit}, got {v}");
    }
    Ok(v)
}

/// An output for [`check_outputs`].
fn out<'a>(flag: &'a str, path: &'a Path, kind: OutKind) -> Output<'a> {
    Output { flag, path, kind }
}

/// The optional outputs that were given.
pub(crate) fn given<'a>(list: &[(&'a str, &'a Option<PathBuf>, OutKind)]) -> Vec<Output<'a>> {
    list.iter()
        .filter_map(|(flag, p, kind)| p.as_deref().map(|p| out(flag, p, *kind)))
        .collect()
}

/// Every file a manifest reads: its own file, the camera, ground and robot files and the
/// runs.
fn manifest_inputs(m: &crate::model::manifest::Manifest) -> Vec<(&'static str, &Path)> {
    let d = &m.defaults;
    let mut v: Vec<(&'static str, &Path)> = vec![("--runs", m.source.as_path())];
    let files = [&d.camera, &d.ground, &d.robot].into_iter().chain(
        m.groups
            .iter()
            .flat_map(|g| [&g.camera, &g.ground, &g.robot]),
    );
    v.extend(
        files
            .flatten()
            .map(|p| ("a file of the manifest", p.as_path())),
    );
    for g in &m.groups {
        v.extend(
            g.runs
                .iter()
                .map(|r| ("a run of the manifest", r.as_path())),
        );
    }
    v
}

fn print_warnings(w: &[String]) {
    for w in w {
        eprintln!("omnitrack: warning: {w}");
    }
}

/// Computes the statistics of a manifest.
pub fn run_stats(a: &StatsArgs) -> Result<Outcome> {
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
    in_range("--max-speed", a.max_speed, 1e-3, 100.0, "m/s")?;
    let tracks = a.tracks.clone().unwrap_or_else(|| {
        a.out
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("tracks")
    });
    let out = crate::app::process::process(
        &m,
        &crate::app::process::ProcessOptions {
            trim: a.trim,
            ddof: a.ddof,
            tracks_dir: tracks,
            force: false,
            progress: true,
            max_speed_m_s: a.max_speed,
            strict: a.strict,
        },
    )?;
    print_warnings(&out.warnings);
    let md = crate::report::tables::table4_markdown(&out.table4);
    crate::io::write_atomic(&a.out, md.as_bytes())?;
    if let Some(p) = &a.json {
        crate::io::write_atomic(p, crate::app::process::report_json(&out)?.as_bytes())?;
    }
    if let Some(p) = &a.csv {
        crate::io::write_atomic(p, crate::report::tables::table4_csv(&out.table4).as_bytes())?;
    }
    if let Some(p) = &a.latex {
        crate::io::write_atomic(
            p,
            crate::report::tables::table4_latex(&out.table4).as_bytes(),
        )?;
    }
    if let Some(p) = &a.table2 {
        crate::io::write_atomic(
            p,
            crate::report::tables::table2_markdown(&out.groups).as_bytes(),
        )?;
    }
    print!("{md}");
    if a.per_run {
        println!();
        print!("{}", crate::report::tables::per_run_markdown(&out.groups));
    }
    println!("wrote {}", a.out.display());
    Ok(Outcome::Ok)
}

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
    /// Runs dropped at each end of the drift ranking.
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub trim: usize,
    /// Delta degrees of freedom of the variance.
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub ddof: usize,
    /// Re-track every video.
    #[arg(long)]
    pub force: bool,
    /// Fastest plausible speed of P (m/s): faster steps between rows are outliers.
    #[arg(long, default_value_t = crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S)]
    pub max_speed: f64,
    /// Refuse (write nothing) when a run's video had reading problems: it ended early,
    /// the decoder flagged damaged frames, or frames were dropped. Without it they are
    /// warnings and listed per run in the JSON report.
    #[arg(long)]
    pub strict: bool,
}

/// Processes a manifest.
pub fn run_process(a: &ProcessArgs) -> Result<Outcome> {
    let m = crate::model::manifest::load_manifest(&a.runs)?;
    check_outputs(&manifest_inputs(&m), &[out("--out", &a.out, OutKind::Dir)])?;
    in_range("--max-speed", a.max_speed, 1e-3, 100.0, "m/s")?;
    let out = crate::app::process::process(
        &m,
        &crate::app::process::ProcessOptions {
            trim: a.trim,
            ddof: a.ddof,
            tracks_dir: a.out.join("tracks"),
            force: a.force,
            progress: true,
            max_speed_m_s: a.max_speed,
            strict: a.strict,
        },
    )?;
    print_warnings(&out.warnings);
    let files = crate::app::process::write_outputs(&out, &a.out)?;
    print!("{}", crate::report::tables::table4_markdown(&out.table4));
    println!(
        "tracked {} videos; wrote {} files to {}",
        out.tracked,
        files.len(),
        a.out.display()
    );
    Ok(Outcome::Ok)
}

/// `omnitrack demo`: the whole pipeline on a simulated stand, against ground truth.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack demo                 # reduced dataset, about 3 minutes on 2 cores\n  omnitrack demo --full          # the paper-scale 4K dataset (long)"
)]
pub struct DemoArgs {
    /// Output folder.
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

/// Runs the demo.
pub fn run_demo(a: &DemoArgs) -> Result<Outcome> {
    let r = crate::app::demo::run_demo(&crate::app::demo::DemoOptions {
        out: a.out.clone(),
        full: a.full,
        seed: a.seed,
        fresh: a.fresh,
        progress: true,
        config: None,
    })?;
    println!("\n{}", r.summary);
    Ok(Outcome::Ok)
}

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
}

/// Runs a benchmark.
pub fn run_bench(a: &BenchArgs) -> Result<Outcome> {
    let o = crate::app::bench::BenchOptions {
        python: a.python.clone(),
        scripts: a.scripts.clone(),
        out: a.out.clone(),
        omnitrack: std::env::current_exe()?,
        resolution: a.resolution,
        count: a.count.unwrap_or(match a.which {
            BenchWhich::Calib => 40,
            BenchWhich::Track => 300,
        }),
    };
    let s = match a.which {
        BenchWhich::Calib => crate::app::bench::bench_calib(&o)?,
        BenchWhich::Track => crate::app::bench::bench_track(&o)?,
    };
    print!("{s}");
    Ok(Outcome::Ok)
}
