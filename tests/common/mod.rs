//! Helpers shared by the integration tests: rendering short runs on the simulated stand.
#![allow(dead_code)]

use omnitrack::model::targets::robot::RobotSpec;
use omnitrack::sim::render::{PlanarObject, Pose, RayMap};
use omnitrack::sim::run_video::{RobotLook, RunRenderer};
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::vehicle::{self, GroupOptions, TruePose, VehicleParams};
use omnitrack::sim::video::{VideoSettings, VideoWriter};
use std::path::Path;
use std::sync::Arc;

/// The robot of data/robot.toml.
pub fn robot() -> RobotSpec {
    RobotSpec::load(Path::new("data/robot.toml")).unwrap()
}

/// The true poses of one simulated run of the 45 deg ride type (30 fps).
pub fn run_poses(seed: u64) -> Vec<TruePose> {
    let ride = &vehicle::paper_ride_types()[1];
    let specs = vehicle::group_run_specs(ride, false, 1, seed, &GroupOptions::default());
    vehicle::simulate_run(&VehicleParams::default(), &specs[0]).unwrap()
}

/// A straight run through the middle of the field at `speed_m_s` along floor x, turning
/// at `yaw_rate_deg_s`: `n` frames at 30 fps.
pub fn straight_run(speed_m_s: f64, yaw_rate_deg_s: f64, n: usize) -> Vec<TruePose> {
    (0..n)
        .map(|k| {
            let t = k as f64 / 30.0;
            TruePose {
                time_s: t,
                x_p: 1.0 + speed_m_s * t,
                y_p: 1.1 + 0.2 * speed_m_s * t,
                phi_deg: 20.0 + yaw_rate_deg_s * t,
            }
        })
        .collect()
}

/// The renderer of the stand's robot (data/robot.toml, default look) on its floor, seen
/// by the stand's camera and sensor.
pub fn stand_renderer(stand: &StandConfig) -> RunRenderer {
    stand_renderer_with(stand, Arc::new(RayMap::new(&stand.camera()).unwrap()))
}

/// Like [`stand_renderer`], with the camera's ray map already made.
pub fn stand_renderer_with(stand: &StandConfig, map: Arc<RayMap>) -> RunRenderer {
    RunRenderer::new(
        &stand.camera(),
        map,
        stand.floor_to_camera(),
        vec![stand.floor()],
        &robot(),
        &RobotLook::default(),
        &stand.sensor,
        stand.samples,
    )
    .unwrap()
}

/// `n` frames at 30 fps of P driving at 0.25 m/s from (x0, y0) (m) in direction
/// `dir_deg` (floor frame), the heading `phi0_deg` turning at `yaw_rate_deg_s`.
pub fn drive(
    (x0, y0): (f64, f64),
    dir_deg: f64,
    n: usize,
    phi0_deg: f64,
    yaw_rate_deg_s: f64,
) -> Vec<TruePose> {
    let (s, c) = dir_deg.to_radians().sin_cos();
    (0..n)
        .map(|k| {
            let t = k as f64 / 30.0;
            TruePose {
                time_s: t,
                x_p: x0 + 0.25 * c * t,
                y_p: y0 + 0.25 * s * t,
                phi_deg: phi0_deg + yaw_rate_deg_s * t,
            }
        })
        .collect()
}

/// `n` poses spread evenly over a run.
pub fn spread(poses: &[TruePose], n: usize) -> Vec<TruePose> {
    (0..n)
        .map(|k| poses[k * (poses.len() - 1) / (n - 1).max(1)])
        .collect()
}

/// Renders the poses (with per-frame extra objects) into an H.264 video whose frame rate
/// matches the poses' times; the robot is motion-blurred over the stand's exposure time
/// and, with the stand's `readout_s`, read out row by row (a rolling shutter).
pub fn render_video(
    stand: &StandConfig,
    poses: &[TruePose],
    extra: &dyn Fn(usize, &TruePose) -> Vec<PlanarObject>,
    path: &Path,
) {
    render_video_as(
        stand,
        &stand.floor_to_camera(),
        &robot(),
        &RobotLook::default(),
        poses,
        extra,
        path,
    );
}

/// Like [`render_video`], with the camera at `floor_to_camera` (a camera bumped after the
/// ground image...) and the robot rendered as `robot` and `look` (its real marker height,
/// a tilted plate...), which may differ from what the tracker is told.
pub fn render_video_as(
    stand: &StandConfig,
    floor_to_camera: &Pose,
    robot: &RobotSpec,
    look: &RobotLook,
    poses: &[TruePose],
    extra: &dyn Fn(usize, &TruePose) -> Vec<PlanarObject>,
    path: &Path,
) {
    let fps = (poses.len() - 1) as f64 / (poses[poses.len() - 1].time_s - poses[0].time_s);
    let cam = stand.camera();
    let map = Arc::new(RayMap::new(&cam).unwrap());
    let mut rr = RunRenderer::new(
        &cam,
        map,
        *floor_to_camera,
        vec![stand.floor()],
        robot,
        look,
        &stand.sensor,
        stand.samples,
    )
    .unwrap();
    let mut vw =
        VideoWriter::create(path, cam.width, cam.height, fps, &VideoSettings::default()).unwrap();
    for (k, p) in poses.iter().enumerate() {
        let ex = extra(k, p);
        vw.write_frame(rr.frame_at(poses, p.time_s, &ex, 77 + k as u64).unwrap())
            .unwrap();
    }
    vw.finish().unwrap();
}

/// Writes the stand's true camera and floor frame next to each other.
pub fn write_truth(stand: &StandConfig, dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let c = dir.join("camera.yaml");
    let g = dir.join("ground.yaml");
    stand.camera().save(&c).unwrap();
    stand.true_ground().save(&g).unwrap();
    (c, g)
}

/// Angle difference wrapped to (-180, 180].
pub fn dang(a: f64, b: f64) -> f64 {
    omnitrack::model::trajectory::wrap_deg(a - b)
}

/// Runs the omnitrack binary: (exit code, stdout, stderr).
pub fn omnitrack(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Prints one measured figure for `make accuracy` (bench/accuracy.py turns these lines
/// into docs/accuracy.md and README's tables): the table it belongs to, what was
/// measured, under which setting, and the measurement, tagged with the test's name.
pub fn figure(table: &str, what: &str, setting: &str, measured: &str) {
    let test = std::thread::current()
        .name()
        .unwrap_or("unnamed")
        .to_string();
    eprintln!("FIGURE\t{table}\t{what}\t{setting}\t{measured}\t{test}");
}

/// Tracks `video` with the stand's true camera (and its `readout_s`), or with the given
/// read-out time, and floor frame.
pub fn tracked_with_readout(
    stand: &StandConfig,
    video: &Path,
    readout_s: Option<f64>,
) -> (
    Vec<omnitrack::model::trajectory::PoseSample>,
    omnitrack::track::TrackReport,
) {
    let opts = omnitrack::track::TrackOptions {
        readout_s,
        ..omnitrack::track::TrackOptions::default()
    };
    omnitrack::track::track(
        &omnitrack::track::FrameSource::Video(video.to_path_buf()),
        &stand.true_stand(&robot()),
        &opts,
    )
    .unwrap()
}

/// What `omnitrack readout --json` said.
pub struct Readout {
    /// Its stdout.
    pub stdout: String,
    /// The JSON it wrote.
    pub json: serde_json::Value,
    /// `readout_s`, `readout_std_s` (s) and `frames`.
    pub readout_s: f64,
    pub readout_std_s: f64,
    pub frames: u64,
}

/// Runs `omnitrack readout` on `videos` with the camera and ground files (`extra` flags
/// before the videos), asserts it succeeded, and prints its figure for `table` against
/// the true read-out `true_s`.
pub fn run_readout(
    camera: &Path,
    ground: &Path,
    extra: &[&str],
    videos: &[std::path::PathBuf],
    (table, setting, true_s): (&str, &str, f64),
) -> Readout {
    let json_path = camera.with_file_name("readout.json");
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let mut args: Vec<String> = ["readout", "--camera", &p(camera), "--ground", &p(ground)]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(["--robot", "data/robot.toml", "--json"].map(String::from));
    args.push(p(&json_path));
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(videos.iter().map(|v| p(v)));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, stdout, stderr) = omnitrack(&args);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    let (r, sd) = (
        json["readout_s"].as_f64().unwrap(),
        json["readout_std_s"].as_f64().unwrap(),
    );
    let frames = json["frames"].as_u64().unwrap();
    figure(
        table,
        "read-out time estimated by omnitrack readout",
        setting,
        &format!(
            "{:.2} ms +- {:.2} ms (error {:+.2} ms, {:.1} %), {frames} moving frames",
            1000.0 * r,
            1000.0 * sd,
            1000.0 * (r - true_s),
            100.0 * (r - true_s).abs() / true_s
        ),
    );
    Readout {
        stdout,
        json,
        readout_s: r,
        readout_std_s: sd,
        frames,
    }
}
