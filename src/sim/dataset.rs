//! `omnitrack simulate`: a complete dataset of the simulated stand with exact ground truth.
//!
//! ```text
//! DIR/board.toml, sheet.toml, robot.toml   definitions the pipeline reads
//! DIR/calib/view_NN.png                     ChArUco board held under the camera
//! DIR/ground/ground.png                     the A0 sheet at the floor frame's origin
//! DIR/plane/plane_NN.png                    the sheet lying elsewhere (`ground --plane`)
//! DIR/check/sheet_NN.png                    the A0 sheet at several places in the field
//!                                           (.jpg in colour for a camera with a colour
//!                                           chain: `--camera uvc`)
//! DIR/runs/<group>_NN.mp4                   run videos (H.264)
//! DIR/runs.toml                             manifest of the videos (for `process`)
//! DIR/truth/camera.yaml, ground.yaml        the true camera and floor frame
//! DIR/truth/sheets.json                     true sheet placements and marker poses
//! DIR/truth/plane_sheets.json               true placements of the plane images' sheet
//! DIR/truth/runs/<group>_NN.csv             true P and phi of every frame (run.csv format)
//! DIR/truth/runs.toml                       manifest of the true trajectories
//! ```

use crate::io::OutputSet;
use crate::model::manifest::{Defaults, Group, Manifest};
use crate::model::targets::board::{Board, BoardSpec};
use crate::model::targets::robot::RobotSpec;
use crate::model::targets::sheet::SheetSpec;
use crate::model::trajectory::PoseSample;
use crate::sim::isp::Isp;
use crate::sim::render::RayMap;
use crate::sim::run_video::{RobotLook, RunRenderer};
use crate::sim::stand::{board_view_objects, StandConfig};
use crate::sim::stills::StillCamera;
use crate::sim::uvc::{capture_schedule, CameraSettings, MkvWriter, Recording};
use crate::sim::vehicle::{self, GroupOptions, VehicleParams};
use crate::sim::video::{VideoSettings, VideoWriter};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use crate::sim::sheets::{
    plane_placements, render_sheets, sheet_object, sheet_objects, sheet_placements, true_sheet,
    SheetPlacement, TrueMarker, TrueSheetImage,
};

/// The default board, sheet and robot files (the same as calib/ and data/).
pub const DEFAULT_BOARD_TOML: &str = include_str!("../../calib/board.toml");
/// The default A0 sheet.
pub const DEFAULT_SHEET_TOML: &str = include_str!("../../calib/a0_sheet.toml");
/// The default robot.
pub const DEFAULT_ROBOT_TOML: &str = include_str!("../../data/robot.toml");

/// Everything `simulate` can be told (sim.toml); every field has a default.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Seed of every random draw (poses, disturbances, noise).
    pub seed: u64,
    /// Output resolution (px); the stand's optics are scaled to it.
    pub resolution: (u32, u32),
    /// Video frame rate.
    pub fps: f64,
    /// Runs per group (trajectory angle x correction).
    pub runs_per_group: usize,
    /// Calibration images.
    pub calib_views: usize,
    /// A0 sheet images across the field (check/, for `check`).
    pub sheet_placements: usize,
    /// Images of the sheet lying elsewhere on the floor for the floor frame's plane
    /// (plane/, for `ground --plane`), at places of their own (not the check's).
    pub plane_images: usize,
    /// Cruise speed of the runs (mm/s); the ride types' own when absent.
    pub cruise_speed_mm_s: Option<f64>,
    /// Trajectory angles to simulate (deg); the paper's four when empty.
    pub trajectory_angles_deg: Vec<f64>,
    /// The stand at 4K (scaled to `resolution`).
    pub stand: StandConfig,
    /// Video encoder.
    pub video: VideoSettings,
    /// The vehicle model.
    pub vehicle: VehicleParams,
    /// Scale of the printed sheet as rendered (1.0 = true; 1.01 renders a sheet printed
    /// 1 % too large, which the accuracy check must catch).
    pub sheet_print_scale: f64,
    /// The camera's image chain and recording (`[camera]`): the ideal grey camera with
    /// H.264 MP4 at the nominal frame times by default (and then not written into a
    /// dataset's sim.toml, which stays as it was before the camera could be chosen).
    #[serde(skip_serializing_if = "CameraSettings::is_ideal")]
    pub camera: CameraSettings,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            seed: 1,
            resolution: (3840, 2160),
            fps: 30.0,
            runs_per_group: 10,
            calib_views: 40,
            sheet_placements: 6,
            plane_images: 4,
            cruise_speed_mm_s: None,
            trajectory_angles_deg: vec![],
            stand: StandConfig::default(),
            video: VideoSettings::default(),
            vehicle: VehicleParams::default(),
            sheet_print_scale: 1.0,
            camera: CameraSettings::default(),
        }
    }
}

impl SimConfig {
    /// The reduced dataset of `omnitrack demo`: 1920 x 1080, 10 fps, 5 runs per group,
    /// videos encoded for speed and size (x264 ultrafast, CRF 23: about 100 MB in all).
    ///
    /// 48 board views: the calibration's error is what limits the sheet check with the
    /// stand's own calibration and floor frame. Over seeds 1 to 5 the whole sheets came out
    /// 0.09 to 0.20 mm (0.0019 to 0.0063 deg) off with 24 views, 0.03 to 0.10 mm (0.0018
    /// to 0.0052 deg) with 48 (`omnitrack demo --seed N --calib-views 24`; the figure is
    /// the log's `check` line).
    pub fn demo() -> SimConfig {
        SimConfig {
            video: VideoSettings { crf: 23, preset: 0 },
            resolution: (1920, 1080),
            fps: 10.0,
            runs_per_group: 5,
            calib_views: 48,
            sheet_placements: 6,
            cruise_speed_mm_s: Some(250.0),
            ..SimConfig::default()
        }
    }

    /// Reads sim.toml (missing fields take their defaults).
    pub fn load(path: &Path) -> Result<SimConfig> {
        crate::io::load_toml(path)
    }

    /// Applies a camera preset of `simulate --camera`: "ideal" (the defaults: grey
    /// frames, global shutter, MP4), "uvc" (the ELP 4K USB camera: rolling shutter with a
    /// 30 ms read-out, 5 ms exposure, the colour chain, MJPEG in Matroska at about 1 MB a
    /// 4K frame, 2 ms time-stamp jitter, dropped frames) or "uvc-h264" (the same frames
    /// and time stamps stored as H.264 in Matroska).
    pub fn with_camera_preset(mut self, name: &str) -> Result<SimConfig> {
        let (camera, readout_s, exposure_s) = match name {
            "ideal" => (CameraSettings::default(), 0.0, 0.0),
            "uvc" => (CameraSettings::uvc(Recording::MkvMjpeg), 0.030, 0.005),
            "uvc-h264" => (CameraSettings::uvc(Recording::MkvH264), 0.030, 0.005),
            _ => bail!("camera preset `{name}`: expected ideal, uvc or uvc-h264"),
        };
        self.camera = camera;
        self.stand.sensor.readout_s = readout_s;
        self.stand.sensor.exposure_s = exposure_s;
        Ok(self)
    }

    /// The stand at the configured resolution.
    pub fn stand(&self) -> StandConfig {
        self.stand
            .at_resolution(self.resolution.0, self.resolution.1)
    }
}

/// What `simulate` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetSummary {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Calibration images.
    pub calib_images: usize,
    /// Check images.
    pub check_images: usize,
    /// Plane images (`ground --plane`).
    pub plane_images: usize,
    /// Run videos.
    pub runs: usize,
    /// Video frames rendered.
    pub frames: usize,
    /// Wall time (s).
    pub elapsed_s: f64,
}

/// Group file-name stem, e.g. "a18_nc".
pub fn group_stem(angle_deg: f64, correction: bool) -> String {
    format!(
        "a{}_{}",
        angle_deg.round() as i64,
        if correction { "wc" } else { "nc" }
    )
}

/// The file that marks a folder as a simulated dataset (written before anything else,
/// so that an interrupted dataset is recognised too).
const DATASET_MARK: &str = ".simulated-by-omnitrack";

/// What the mark holds.
const DATASET_MARK_TEXT: &str =
    "omnitrack simulate: a simulated dataset (simulate --force may clear this folder)\n";

/// Whether `dir` holds a simulated dataset, whole (sim.toml and runs.toml) or interrupted
/// (its [`DATASET_MARK`]).
pub fn is_dataset(dir: &Path) -> bool {
    let marked = std::fs::read(dir.join(DATASET_MARK))
        .is_ok_and(|b| b.starts_with(DATASET_MARK_TEXT.as_bytes()));
    marked || (dir.join("sim.toml").is_file() && dir.join("runs.toml").is_file())
}

/// Readies `dir` (`--out`) for a new dataset and marks it, the mark first so that a
/// dataset interrupted part-way is still recognised as one. A dataset goes into an empty
/// folder, so that no file of an older dataset (views beyond the new count, an old run,
/// results made from it) is mixed with the new one: with `replace` a folder holding an
/// earlier dataset ([`is_dataset`]) is cleared first; any other folder that is not empty
/// is refused and left as it is.
pub fn start_dataset_dir(set: &OutputSet, dir: &Path, replace: bool) -> Result<()> {
    let empty = std::fs::read_dir(dir).map_or(true, |mut e| e.next().is_none());
    if !empty {
        match (replace, is_dataset(dir)) {
            (false, _) => bail!(
                "--out {}: folder is not empty; give an empty or new folder, or --force to replace an earlier dataset there",
                dir.display()
            ),
            (true, false) => bail!(
                "--out {}: folder is not empty and holds no simulated dataset (sim.toml, runs.toml); refusing to clear it",
                dir.display()
            ),
            (true, true) => std::fs::remove_dir_all(dir).map_err(|e| {
                anyhow::anyhow!("--out {}: cannot clear the folder: {e}", dir.display())
            })?,
        }
    }
    set.write(&dir.join(DATASET_MARK), DATASET_MARK_TEXT.as_bytes())
}

/// Writes the whole dataset into `dir` through the output set (at once, for the
/// simulator: each file in place when complete).
pub fn simulate(
    set: &OutputSet,
    cfg: &SimConfig,
    dir: &Path,
    progress: bool,
) -> Result<DatasetSummary> {
    let start = std::time::Instant::now();
    if cfg.runs_per_group == 0 || !cfg.fps.is_finite() || cfg.fps <= 0.0 {
        bail!("sim config: `runs_per_group` and `fps` must be positive");
    }
    cfg.camera.validate()?;
    let stand = cfg.stand();
    let board_spec: BoardSpec = toml::from_str(DEFAULT_BOARD_TOML)?;
    let sheet: SheetSpec = toml::from_str(DEFAULT_SHEET_TOML)?;
    let robot: RobotSpec = toml::from_str(DEFAULT_ROBOT_TOML)?;
    let board = Board::new(board_spec)?;
    write_definitions(set, cfg, &stand, dir)?;
    let map = Arc::new(RayMap::new(&stand.camera())?);
    let mut stills = StillCamera::new(&stand, &cfg.camera)?;
    let scene = (&stand, map.as_ref(), &mut stills);
    let calib_images = render_calibration_views((set, dir), cfg, scene, &board, progress)?;
    let scene = (&stand, map.as_ref(), &mut stills);
    let (check_images, plane_images) = render_sheet_images((set, dir), cfg, scene, &sheet)?;
    let runs = render_runs(set, cfg, &stand, map, &robot, dir, progress)?;
    write_manifests(set, dir, runs.video_groups, runs.truth_groups)?;
    Ok(DatasetSummary {
        dir: dir.to_path_buf(),
        calib_images,
        check_images,
        plane_images,
        runs: runs.runs,
        frames: runs.frames,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// Creates `dir` and writes the definitions the pipeline reads (board, sheet, robot),
/// sim.toml, and the true camera and floor frame.
fn write_definitions(
    set: &OutputSet,
    cfg: &SimConfig,
    stand: &StandConfig,
    dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    set.write(&dir.join("board.toml"), DEFAULT_BOARD_TOML.as_bytes())?;
    set.write(&dir.join("sheet.toml"), DEFAULT_SHEET_TOML.as_bytes())?;
    set.write(&dir.join("robot.toml"), DEFAULT_ROBOT_TOML.as_bytes())?;
    set.write(
        &dir.join("sim.toml"),
        toml::to_string_pretty(cfg)?.as_bytes(),
    )?;
    stand.camera().save(set, &dir.join("truth/camera.yaml"))?;
    stand
        .true_floor_frame()
        .save(set, &dir.join("truth/ground.yaml"))?;
    Ok(())
}

/// Renders the calibration views (calib/view_NN.png, .jpg through a colour chain);
/// returns how many.
fn render_calibration_views(
    (set, dir): (&OutputSet, &Path),
    cfg: &SimConfig,
    (stand, map, stills): (&StandConfig, &RayMap, &mut StillCamera),
    board: &Board,
    progress: bool,
) -> Result<usize> {
    let poses = stand.calibration_poses(board.spec.size_m(), cfg.calib_views, cfg.seed ^ 0xCA1B);
    let bar = crate::io::progress::bar(poses.len() as u64, "calibration views", progress);
    for (k, p) in poses.iter().enumerate() {
        let objects = board_view_objects(stand, &board.layout, p);
        let img = stills.shoot(stand, map, &objects, cfg.seed.wrapping_mul(1000) + k as u64)?;
        stills.write(set, &dir.join(format!("calib/view_{k:02}")), &img)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(poses.len())
}

/// Renders the sheet at the origin of the floor frame (ground/ground.png, .jpg through a
/// colour chain), then across the field (check/sheet_NN.png), then at the plane images'
/// places (plane/plane_NN.png), and writes their truth (truth/sheets.json,
/// truth/plane_sheets.json); returns the numbers of check and plane images.
fn render_sheet_images(
    (set, dir): (&OutputSet, &Path),
    cfg: &SimConfig,
    (stand, map, stills): (&StandConfig, &RayMap, &mut StillCamera),
    sheet: &SheetSpec,
) -> Result<(usize, usize)> {
    let printed = sheet.scaled(cfg.sheet_print_scale);
    let origin = SheetPlacement {
        x_m: 0.0,
        y_m: 0.0,
        yaw_deg: 0.0,
    };
    let mut shoot = |pl: SheetPlacement, stem: String, seed: u64| -> Result<String> {
        let img = stills.shoot(stand, map, &sheet_objects(stand, &[(&printed, pl)])?, seed)?;
        stills.write(set, &dir.join(&stem), &img)?;
        Ok(format!("{stem}.{}", stills.extension()))
    };
    let name = shoot(origin, "ground/ground".into(), cfg.seed ^ 0x6120)?;
    let mut truth_sheets = vec![true_sheet(&printed, &origin, &name)];
    let placements = sheet_placements(sheet, cfg.sheet_placements, stand.field_m);
    for (k, pl) in placements.iter().enumerate() {
        let seed = cfg.seed ^ (0x5EE7 + k as u64);
        let name = shoot(*pl, format!("check/sheet_{k:02}"), seed)?;
        truth_sheets.push(true_sheet(&printed, pl, &name));
    }
    set.write(
        &dir.join("truth/sheets.json"),
        serde_json::to_string_pretty(&truth_sheets)?.as_bytes(),
    )?;
    let mut truth_planes = Vec::new();
    for (k, pl) in plane_placements(sheet, cfg.plane_images, stand.field_m)
        .iter()
        .enumerate()
    {
        let name = shoot(
            *pl,
            format!("plane/plane_{k:02}"),
            cfg.seed ^ (0x91A7 + k as u64),
        )?;
        truth_planes.push(true_sheet(&printed, pl, &name));
    }
    set.write(
        &dir.join("truth/plane_sheets.json"),
        serde_json::to_string_pretty(&truth_planes)?.as_bytes(),
    )?;
    Ok((placements.len(), truth_planes.len()))
}

/// The ride types to simulate: the paper's, narrowed to `trajectory_angles_deg` when
/// given, at `cruise_speed_mm_s` when given.
fn ride_types(cfg: &SimConfig) -> Result<Vec<vehicle::RideType>> {
    let mut rides = vehicle::paper_ride_types();
    if !cfg.trajectory_angles_deg.is_empty() {
        rides.retain(|r| {
            cfg.trajectory_angles_deg
                .iter()
                .any(|a| (a - r.alpha_deg).abs() < 0.05)
        });
        if rides.is_empty() {
            bail!("sim config: `trajectory_angles_deg` names none of the ride types 18.44, 45, 71.56, 90");
        }
    }
    if let Some(v) = cfg.cruise_speed_mm_s {
        for r in &mut rides {
            r.cruise_speed_mm_s = v;
        }
    }
    Ok(rides)
}

/// The run videos and true trajectories of a dataset, by group.
struct RenderedRuns {
    /// Groups of run videos (runs.toml).
    video_groups: Vec<Group>,
    /// The same groups of true trajectories (truth/runs.toml).
    truth_groups: Vec<Group>,
    /// Runs rendered.
    runs: usize,
    /// Video frames rendered.
    frames: usize,
}

/// Simulates and renders every run of every group (ride type x correction): the videos
/// (runs/) and their true trajectories (truth/runs/).
fn render_runs(
    set: &OutputSet,
    cfg: &SimConfig,
    stand: &StandConfig,
    map: Arc<RayMap>,
    robot: &RobotSpec,
    dir: &Path,
    progress: bool,
) -> Result<RenderedRuns> {
    let rides = ride_types(cfg)?;
    let gopts = GroupOptions {
        fps: cfg.fps,
        ..GroupOptions::default()
    };
    let cam = stand.camera();
    let mut renderer = RunRenderer::new(
        &cam,
        map,
        stand.floor_to_camera(),
        vec![stand.floor()],
        robot,
        &RobotLook::default(),
        &stand.sensor,
        stand.samples,
    )?;
    let mut isp = match &cfg.camera.isp {
        Some(s) => Some(Isp::new(
            s,
            &stand.sensor,
            cam.width as usize,
            cam.height as usize,
            renderer.gain(),
        )?),
        None => None,
    };
    let ext = match cfg.camera.recording {
        Recording::Mp4 => "mp4",
        Recording::MkvMjpeg | Recording::MkvH264 => "mkv",
    };
    let mut out = RenderedRuns {
        video_groups: Vec::new(),
        truth_groups: Vec::new(),
        runs: 0,
        frames: 0,
    };
    let n_runs = rides.len() * 2 * cfg.runs_per_group;
    let bar = crate::io::progress::bar(n_runs as u64, "run videos", progress);
    for (ri, ride) in rides.iter().enumerate() {
        for correction in [false, true] {
            let specs = vehicle::group_run_specs(
                ride,
                correction,
                cfg.runs_per_group,
                cfg.seed.wrapping_add(ri as u64 * 7919),
                &gopts,
            );
            let stem = group_stem(ride.alpha_deg, correction);
            let mut videos = Vec::new();
            let mut truths = Vec::new();
            for (k, spec) in specs.iter().enumerate() {
                let name = format!("{stem}_{:02}", k + 1);
                let video = dir.join(format!("runs/{name}.{ext}"));
                let truth = dir.join(format!("truth/runs/{name}.csv"));
                let run = RunOutput {
                    set,
                    video: &video,
                    truth_csv: &truth,
                    run_index: out.runs,
                };
                out.frames += match cfg.camera.recording {
                    Recording::Mp4 => render_run(cfg, stand, &mut renderer, spec, &run)?,
                    _ => render_run_mkv(cfg, &mut renderer, isp.as_mut(), spec, &run)?,
                };
                videos.push(video);
                truths.push(truth);
                out.runs += 1;
                bar.inc(1);
            }
            out.video_groups
                .push(run_group(&stem, ride, correction, videos));
            out.truth_groups
                .push(run_group(&stem, ride, correction, truths));
        }
    }
    bar.finish_and_clear();
    Ok(out)
}

/// Where one run's files go.
struct RunOutput<'a> {
    /// The dataset's output set.
    set: &'a OutputSet,
    /// The video.
    video: &'a Path,
    /// The true trajectory (run.csv format); beside it `<name>.frames.csv` and
    /// `<name>.json` for recordings with time stamps of their own.
    truth_csv: &'a Path,
    /// The run's index in the dataset (seeds).
    run_index: usize,
}

/// The truth of a recording's time line (`truth/runs/<name>.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RecordingTruth {
    /// Nominal frame rate.
    pub fps: f64,
    /// Frames captured.
    pub captures: usize,
    /// Frames stored in the video.
    pub frames: usize,
    /// Capture indices (0-based) of the dropped frames.
    pub dropped: Vec<usize>,
    /// Frames missing in the time stamps: the dropped frames.
    pub dropped_frames: usize,
    /// The bursts of drops as time gaps [stamp before, stamp after] (s).
    pub time_gaps: Vec<[f64; 2]>,
    /// Mean size of a stored frame's JPEG (bytes; before any re-encoding to H.264).
    pub mean_jpeg_bytes: f64,
}

/// Simulates the run `spec` as the camera records it (Matroska, time stamps from the
/// capture schedule: jitter and drops): every stored frame rendered at exactly its
/// stamp (ms), through the colour chain when there is one. Writes the video, the true
/// trajectory of the stored frames (frame = index among them, time_s = the marker's
/// read-out time, the pose then), `<name>.frames.csv` (frame, capture, stamp_s,
/// marker_time_s) and `<name>.json` ([`RecordingTruth`]); returns the frames stored.
fn render_run_mkv(
    cfg: &SimConfig,
    renderer: &mut RunRenderer,
    mut isp: Option<&mut Isp>,
    spec: &vehicle::RunSpec,
    run: &RunOutput,
) -> Result<usize> {
    let cam = &cfg.camera;
    let truth = vehicle::simulate_run_path(&cfg.vehicle, spec)?;
    let run_seed = crate::sim::render::splitmix64(cfg.seed ^ ((run.run_index as u64) << 40));
    let schedule = capture_schedule(truth.frames.len(), cfg.fps, cam, run_seed ^ 0x7141_4E67);
    if let Some(isp) = isp.as_deref_mut() {
        let phase = (run_seed >> 11) as f64 / (1u64 << 53) as f64;
        isp.set_flicker_phase(2.0 * std::f64::consts::PI * phase);
    }
    let h264 = (cam.recording == Recording::MkvH264).then_some(cfg.video);
    let size = (cfg.resolution.0 as usize, cfg.resolution.1 as usize);
    let mut vw = MkvWriter::create(
        run.set,
        run.video,
        size,
        cfg.fps,
        cam.jpeg_quality,
        isp.is_none(),
        h264,
    )?;
    let mut samples = Vec::with_capacity(schedule.stamps_ms.len());
    let mut frames_csv = String::from("frame,capture,stamp_s,marker_time_s\n");
    for (f, (&ms, &capture)) in schedule
        .stamps_ms
        .iter()
        .zip(&schedule.captures)
        .enumerate()
    {
        let stamp = ms as f64 / 1000.0;
        let seed = cfg.seed ^ ((run.run_index as u64) << 32) ^ capture as u64;
        match isp.as_deref_mut() {
            Some(isp) => {
                renderer.render_at(&truth.path, stamp, &[])?;
                vw.write_frame(isp.process(renderer.blurred(), stamp, seed)?, ms)?;
            }
            None => {
                vw.write_frame(renderer.frame_at(&truth.path, stamp, &[], seed)?, ms)?;
            }
        }
        let row = readout_row(renderer, &truth.path, stamp, f);
        frames_csv.push_str(&format!("{f},{capture},{stamp:.3},{}\n", row.time_s));
        samples.push(row);
    }
    let stats = vw.finish()?;
    crate::model::trajectory::write_run_csv(run.set, run.truth_csv, &samples)?;
    run.set.write(
        &run.truth_csv.with_extension("frames.csv"),
        frames_csv.as_bytes(),
    )?;
    let summary = RecordingTruth {
        fps: cfg.fps,
        captures: truth.frames.len(),
        frames: stats.frames,
        dropped_frames: schedule.dropped.len(),
        time_gaps: schedule.time_gaps_s(),
        dropped: schedule.dropped,
        mean_jpeg_bytes: stats.jpeg_bytes as f64 / stats.frames.max(1) as f64,
    };
    run.set.write(
        &run.truth_csv.with_extension("json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(stats.frames)
}

/// The truth row of stored frame `frame`, stamped `stamp_s`: the time the camera read
/// the marker's centre and the pose then, on the run's integrated `path`.
fn readout_row(
    renderer: &RunRenderer,
    path: &[vehicle::TruePose],
    stamp_s: f64,
    frame: usize,
) -> PoseSample {
    let (time_s, (x_p, y_p, phi_deg)) = renderer.marker_readout(path, stamp_s);
    PoseSample {
        frame: frame as u64,
        time_s,
        x_p,
        y_p,
        phi_deg,
        residual_mm: 0.0,
        sigma_xy_mm: None,
        sigma_phi_deg: None,
    }
}

/// Simulates the run `spec`, writes its video to `video` (noise seeded by the dataset's
/// seed, `run_index` and the frame) and its true trajectory to `truth` (run.csv
/// format: for every stored frame the time the camera read the marker's centre and the
/// pose then; with a global shutter the frame's time stamp and its pose); returns the
/// number of frames written.
fn render_run(
    cfg: &SimConfig,
    stand: &StandConfig,
    renderer: &mut RunRenderer,
    spec: &vehicle::RunSpec,
    run: &RunOutput,
) -> Result<usize> {
    let (video, truth_csv, run_index) = (run.video, run.truth_csv, run.run_index);
    let truth = vehicle::simulate_run_path(&cfg.vehicle, spec)?;
    let stamps: Vec<f64> = truth.frames.iter().map(|p| p.time_s).collect();
    let mut vw = VideoWriter::create(
        run.set,
        video,
        stand.width,
        stand.height,
        cfg.fps,
        &cfg.video,
    )?;
    let mut samples = Vec::with_capacity(stamps.len());
    for (f, &stamp) in stamps.iter().enumerate() {
        let seed = cfg.seed ^ ((run_index as u64) << 32) ^ f as u64;
        vw.write_frame(renderer.frame_at(&truth.path, stamp, &[], seed)?)?;
        samples.push(readout_row(renderer, &truth.path, stamp, f));
    }
    let frames = vw.finish()?;
    crate::model::trajectory::write_run_csv(run.set, truth_csv, &samples)?;
    Ok(frames)
}

/// The manifest group of one ride type and correction setting, listing `runs`.
fn run_group(stem: &str, ride: &vehicle::RideType, correction: bool, runs: Vec<PathBuf>) -> Group {
    Group {
        name: Some(stem.to_string()),
        trajectory_angle_deg: Some(ride.alpha_deg),
        drives: None,
        speed_mm_s: Some(ride.cruise_speed_mm_s),
        correction,
        runs,
        ..Group::default()
    }
}

/// Writes the manifests of the run videos (runs.toml, with the pipeline's camera,
/// floor frame and robot as defaults) and of the true trajectories (truth/runs.toml).
fn write_manifests(
    set: &OutputSet,
    dir: &Path,
    video_groups: Vec<Group>,
    truth_groups: Vec<Group>,
) -> Result<()> {
    let videos = Manifest {
        source: dir.join("runs.toml"),
        defaults: Defaults {
            camera: Some(dir.join("camera.yaml")),
            ground: Some(dir.join("ground.yaml")),
            robot: Some(dir.join("robot.toml")),
        },
        groups: video_groups,
    };
    crate::model::manifest::write_manifest(set, &dir.join("runs.toml"), &videos)?;
    let truths = Manifest {
        source: dir.join("truth/runs.toml"),
        defaults: Defaults::default(),
        groups: truth_groups,
    };
    crate::model::manifest::write_manifest(set, &dir.join("truth/runs.toml"), &truths)
}
