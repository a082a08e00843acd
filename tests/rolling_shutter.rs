//! The rolling shutter on the simulated stand: runs rendered row by row over a 30 ms
//! read-out, tracked with and without the correction, and the read-out time estimated
//! from them by `omnitrack readout`; then the real camera's footage at 4K: the ELP-like
//! UVC camera with a 30 ms rolling shutter, its colour chain (Bayer mosaic, white
//! balance, demosaicing, sharpening, 100 Hz flicker, uneven light), Motion JPEG at about
//! 1 MB a frame in Matroska with millisecond time stamps, capture jitter and dropped
//! frames; the robot driving at 0.25 m/s. Two runs: along the image rows, and at 135 deg
//! to them.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod stand;
    pub mod truth_files;
    pub mod uvc_record;
    pub mod video;
}
use common::cli::omnitrack;
use common::drive::Drive;
use common::figure::figure;
use common::render::Scene;
use common::stand::robot;
use common::truth_files::write_truth;
use common::uvc_record::record_uvc;
use common::video::{render_video, render_video_lossless};
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::{BodyPose, RobotLook, RunRenderer};
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::uvc::{CameraSettings, CaptureSchedule, Recording};
use omnitrack::sim::vehicle::TruePose;
use omnitrack::stats::compare::{errors_by_frame, TimedPose};
use omnitrack::track::{track, FrameSource, TrackOptions, TrackReport};
use std::path::Path;
use std::sync::Arc;

const READOUT_S: f64 = 0.030;

/// Tracks `video` with the stand's true camera (and its `readout_s`), or with the given
/// read-out time, and floor frame.
fn tracked_with_readout(
    stand: &StandConfig,
    video: &Path,
    readout_s: Option<f64>,
) -> (Vec<PoseSample>, TrackReport) {
    let opts = TrackOptions {
        readout_s,
        ..TrackOptions::default()
    };
    track(
        &FrameSource::Video(video.to_path_buf()),
        &stand.true_stand(&robot()),
        &opts,
    )
    .unwrap()
}

/// What `omnitrack readout --json` said.
struct Readout {
    /// Its stdout.
    stdout: String,
    /// Its stderr.
    stderr: String,
    /// The JSON it wrote.
    json: serde_json::Value,
    /// `readout_s` (s).
    readout_s: f64,
    /// `readout_std_s` (s).
    readout_std_s: f64,
    /// `frames`.
    frames: u64,
}

/// Runs `omnitrack readout` on `videos` with the camera and ground files (`extra` flags
/// before the videos), asserts it succeeded, and prints its figure for `table` against
/// the true read-out `true_s`.
fn run_readout(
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
            "{:.2} ms +- {:.2} ms (error {:+.2} ms{}), {frames} moving frames",
            1000.0 * r,
            1000.0 * sd,
            1000.0 * (r - true_s),
            if true_s > 0.0 {
                format!(", {:.1} %", 100.0 * (r - true_s).abs() / true_s)
            } else {
                String::new()
            }
        ),
    );
    Readout {
        stdout,
        stderr,
        json,
        readout_s: r,
        readout_std_s: sd,
        frames,
    }
}

/// The 1080p stand with a 30 ms rolling shutter.
fn rolling_stand() -> StandConfig {
    let mut stand = StandConfig::default().at_resolution(1920, 1080);
    stand.sensor.readout_s = READOUT_S;
    stand
}

/// For each frame, the time the camera reads the marker's centre and the pose then.
fn truth_at_readout(stand: &StandConfig, poses: &[TruePose]) -> Vec<(f64, BodyPose)> {
    let cam = stand.camera();
    let rr = RunRenderer::new(
        &cam,
        Arc::new(RayMap::new(&cam).unwrap()),
        stand.floor_to_camera(),
        vec![],
        &robot(),
        &RobotLook::default(),
        &stand.sensor,
        1,
    )
    .unwrap();
    poses
        .iter()
        .map(|p| rr.marker_readout(poses, p.time_s))
        .collect()
}

/// RMS errors of P (mm), phi (deg) and time_s (ms) against `truth` (time, pose) per frame.
fn errors(samples: &[PoseSample], truth: &[(f64, BodyPose)]) -> (f64, f64, f64) {
    let truth: Vec<TimedPose> = truth
        .iter()
        .map(|&(time_s, (x_p, y_p, phi_deg))| TimedPose {
            time_s,
            x_p,
            y_p,
            phi_deg,
        })
        .collect();
    let e = errors_by_frame(samples, &truth);
    (
        e.position_rms_mm().unwrap(),
        e.heading_rms_deg().unwrap(),
        e.time_rms_ms().unwrap(),
    )
}

#[test]
fn the_correction_removes_the_shear_and_times_each_pose_at_its_read_out() {
    let stand = rolling_stand();
    let dir = tempfile::tempdir().unwrap();
    // Along floor x (along the image rows: shear) and along floor y (along the columns:
    // stretch), 40 frames each.
    let mut measured = Vec::new();
    for (name, dir_deg) in [("rows", 0.0), ("columns", 90.0)] {
        let n = 40;
        // At 0.25 m/s, heading 20 deg.
        let poses = {
            let (s, c) = f64::to_radians(dir_deg).sin_cos();
            Drive {
                velocity_m_s: (0.25 * c, 0.25 * s),
                frames: n,
                ..rows_drive()
            }
            .poses()
        };
        let video = dir.path().join(format!("{name}.mp4"));
        render_video(&stand, &Scene::of(&stand), &poses, &|_, _| vec![], &video);
        let truth = truth_at_readout(&stand, &poses);
        let stamps: Vec<(f64, BodyPose)> = poses
            .iter()
            .map(|p| (p.time_s, (p.x_p, p.y_p, p.phi_deg)))
            .collect();
        let (fixed, report) = tracked_with_readout(&stand, &video, None);
        let (plain, _) = tracked_with_readout(&stand, &video, Some(0.0));
        assert_eq!(report.measured, n, "{name}: gaps {:?}", report.gaps);
        assert_eq!(report.readout_s, READOUT_S);
        assert_eq!(report.rolling_shutter_corrected, n);
        let with = errors(&fixed, &truth);
        let without = errors(&plain, &stamps);
        let without_at_readout = errors(&plain, &truth);
        figure(
            "rolling shutter",
            &format!("driving along the image {name} at 0.25 m/s, 30 ms read-out"),
            "1080p, corrected (readout_s known)",
            &format!(
                "P {:.3} mm, phi {:.4} deg, time {:.3} ms RMS",
                with.0, with.1, with.2
            ),
        );
        figure(
            "rolling shutter",
            &format!("driving along the image {name} at 0.25 m/s, 30 ms read-out"),
            "1080p, not corrected (global-shutter setting)",
            &format!(
                "P {:.3} mm, phi {:.4} deg RMS against the stamp's pose (against the read-out's: P {:.3} mm, phi {:.4} deg)",
                without.0, without.1, without_at_readout.0, without_at_readout.1
            ),
        );
        measured.push((name, with, without, without_at_readout));
    }
    for (name, with, without, at_readout) in &measured {
        // Corrected: the 1080p noise floor (about 2x today's 0.056 / 0.043 mm,
        // 0.027 / 0.022 deg); each time within 0.01 ms of the marker's read-out.
        assert!(with.0 < 0.12 && with.1 < 0.05, "{name}: corrected {with:?}");
        assert!(with.2 < 0.01, "{name}: time error {} ms", with.2);
        // Not corrected: labelled with the stamp, P is where it was 15 ms later (3.8 mm at
        // 0.25 m/s), and its position is right only at the read-out time.
        assert!(without.0 > 3.0, "{name}: {without:?}");
        assert!(
            (at_readout.0 - with.0).abs() < 0.05,
            "{name}: {at_readout:?}"
        );
    }
    // Along the rows the shear turns the square: 0.09 deg uncorrected, a third of that
    // corrected. Along the columns the stretch leaves the heading alone.
    let (rows, columns) = (&measured[0], &measured[1]);
    assert!(rows.2 .1 > 0.06 && rows.2 .1 > 2.5 * rows.1 .1, "{rows:?}");
    assert!(columns.2 .1 < 0.05, "{columns:?}");
    estimate_from_the_two_runs(&stand, dir.path());
}

/// The 1080p drive along the image rows (floor x) at 0.25 m/s, heading 20 deg, 40 frames.
fn rows_drive() -> Drive {
    Drive {
        from: (1.2, 0.9),
        velocity_m_s: (0.25, 0.0),
        phi0_deg: 20.0,
        yaw_rate_deg_s: 0.0,
        frames: 40,
    }
}

/// `omnitrack readout` on the rows run and the same run back: an estimate, its
/// uncertainty, and `--write` putting it into camera.yaml; runs that go one way only are
/// refused.
fn estimate_from_the_two_runs(stand: &StandConfig, dir: &Path) {
    let (camera, ground) = write_truth(stand, dir);
    // The camera file as calibrate writes it: no read-out time.
    let mut cam = stand.camera();
    cam.readout_s = 0.0;
    cam.save(&omnitrack::io::OutputSet::at_once(), &camera)
        .unwrap();
    // Lossless: H.264's inter-frame coding at 1080p moves the marker's edges by
    // hundredths of a pixel the way it moves, which reads as a read-out (below).
    let videos = [dir.join("rows_ll.mp4"), dir.join("rows_back_ll.mp4")];
    render_video_lossless(stand, &rows_drive().poses(), &videos[0]);
    render_video_lossless(stand, &rows_drive().back().poses(), &videos[1]);
    let setting =
        "1080p, lossless, a run of 40 frames at 0.25 m/s along the rows and back, true 30 ms";
    let out = run_readout(
        &camera,
        &ground,
        &["--write"],
        &videos,
        ("rolling shutter", setting, READOUT_S),
    );
    let (r, sd, frames, v) = (out.readout_s, out.readout_std_s, out.frames, &out.json);
    assert!(out.stdout.contains("readout_s = 0.0"), "{}", out.stdout);
    // The target: within 2 of its sigmas (today 30.30 +- 0.41 ms). Guards at
    // about 2x today's error and sigma.
    assert!((r - READOUT_S).abs() < 2.0 * sd, "{r} +- {sd}");
    assert!(
        (r - READOUT_S).abs() < 0.0008 && sd > 0.2e-3 && sd < 0.9e-3,
        "{r} +- {sd}"
    );
    // The same runs as H.264 (CRF 18): the codec's artefacts read as a shorter read-out.
    let h264 = [dir.join("rows.mp4"), dir.join("rows_back.mp4")];
    let back = rows_drive().back().poses();
    render_video(stand, &Scene::of(stand), &back, &|_, _| vec![], &h264[1]);
    let coded = run_readout(
        &camera,
        &ground,
        &[],
        &h264,
        (
            "rolling shutter",
            "1080p, H.264 (CRF 18), a run of 40 frames at 0.25 m/s along the rows and back, true 30 ms",
            READOUT_S,
        ),
    );
    // Each H.264 video is named in a warning, once.
    for v in &h264 {
        let warning = format!("{}: not Motion JPEG", v.display());
        assert_eq!(
            coded.stderr.matches(&warning).count(),
            1,
            "{}",
            coded.stderr
        );
    }
    // Today 23.6 +- 1.0 ms, six of its sigmas off: a guard at about 2x today's error.
    let coded_err = (coded.readout_s - READOUT_S).abs();
    assert!(
        coded_err < 0.013,
        "{} +- {}",
        coded.readout_s,
        coded.readout_std_s
    );
    assert!(v["paired_places"].as_u64().unwrap() >= 8, "{v}");
    // Both runs' 40 frames less their first and last (no velocity from two sides).
    assert_eq!(frames, 76);
    // Runs that go one way only (along the rows, along the columns) cannot tell the
    // shear from the marker's own shape at each place: refused, saying what to record.
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let (code, _, err) = omnitrack(&[
        "readout",
        "--camera",
        &p(&camera),
        "--ground",
        &p(&ground),
        "--robot",
        "data/robot.toml",
        &p(&dir.join("rows.mp4")),
        &p(&dir.join("columns.mp4")),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("both ways") && err.contains("back right to left"),
        "{err}"
    );
    let written = omnitrack::model::camera::Camera::load(&camera).unwrap();
    assert!(
        (written.readout_s - r).abs() < 1e-12,
        "{}",
        written.readout_s
    );
}

// The UVC camera at 4K.

const CAPTURES: usize = 120;

/// One stored frame's truth: its stamp, the marker's read-out time, the pose then.
struct FrameTruth {
    stamp_s: f64,
    /// The pose at the stamp.
    stamp_pose: BodyPose,
    marker_time_s: f64,
    /// The pose at the marker's read-out.
    pose: BodyPose,
}

/// The 4K stand seen by the UVC camera: 30 ms read-out, 5 ms exposure.
fn uvc_stand() -> StandConfig {
    let mut stand = StandConfig::default();
    stand.sensor.readout_s = READOUT_S;
    stand.sensor.exposure_s = 0.005;
    stand
}

/// Records `poses` as the UVC camera would (its schedule from `seed`) into `video`.
fn record(
    stand: &StandConfig,
    poses: &[TruePose],
    video: &Path,
    seed: u64,
) -> (CaptureSchedule, Vec<FrameTruth>) {
    let settings = CameraSettings {
        drop_rate: 0.03,
        ..CameraSettings::uvc(Recording::MkvMjpeg)
    };
    let mut truth = Vec::new();
    let (schedule, stats) = record_uvc(stand, poses, video, (&settings, seed), |rr, stamp_s| {
        let (marker_time_s, pose) = rr.marker_readout(poses, stamp_s);
        truth.push(FrameTruth {
            stamp_s,
            stamp_pose: omnitrack::sim::run_video::pose_at(poses, stamp_s),
            marker_time_s,
            pose,
        });
    });
    let mb = stats.jpeg_bytes as f64 / stats.frames as f64 / 1e6;
    assert!((0.7..1.5).contains(&mb), "{mb} MB a frame");
    (schedule, truth)
}

/// RMS errors of P (mm) and phi (deg), and the largest time_s error (ms), of `samples`
/// against the truth at `time` of each frame (the stamp, or the marker's read-out).
fn uvc_errors(samples: &[PoseSample], truth: &[FrameTruth], at_readout: bool) -> (f64, f64, f64) {
    let truth: Vec<TimedPose> = truth
        .iter()
        .map(|f| {
            let (time_s, (x_p, y_p, phi_deg)) = if at_readout {
                (f.marker_time_s, f.pose)
            } else {
                (f.stamp_s, f.stamp_pose)
            };
            TimedPose {
                time_s,
                x_p,
                y_p,
                phi_deg,
            }
        })
        .collect();
    let e = errors_by_frame(samples, &truth);
    (
        e.position_rms_mm().unwrap(),
        e.heading_rms_deg().unwrap(),
        e.time_max_ms().unwrap(),
    )
}

/// A 4K run from (`x0`, `y0`) m at 0.25 m/s towards `dir_deg`, heading 30 deg turning at
/// 3 deg/s, [`CAPTURES`] frames.
fn uvc_drive(x0: f64, y0: f64, dir_deg: f64) -> Drive {
    let (s, c) = f64::to_radians(dir_deg).sin_cos();
    Drive {
        from: (x0, y0),
        velocity_m_s: (0.25 * c, 0.25 * s),
        phi0_deg: 30.0,
        yaw_rate_deg_s: 3.0,
        frames: CAPTURES,
    }
}

/// The 4K runs: name, start (m), direction (deg), the camera schedule's seed.
const UVC_RUNS: [(&str, f64, f64, f64, u64); 2] = [
    ("rows", 0.8, 1.0, 0.0, 11u64),
    ("diagonal", 2.2, 0.6, 135.0, 12),
];

#[test]
fn the_uvc_camera_at_4k_every_frame_measured_to_tenths_of_a_millimetre_and_hundredths_of_a_degree()
{
    let stand = uvc_stand();
    let dir = tempfile::tempdir().unwrap();
    let (mut videos, mut measured) = (Vec::new(), Vec::new());
    for (name, x0, y0, dir_deg, seed) in UVC_RUNS {
        let poses = uvc_drive(x0, y0, dir_deg).poses();
        let video = dir.path().join(format!("{name}.mkv"));
        let (schedule, truth) = record(&stand, &poses, &video, seed);
        let (fixed, report) = tracked_with_readout(&stand, &video, None);
        let (plain, _) = tracked_with_readout(&stand, &video, Some(0.0));
        // Every stored frame measured; the drops found where the camera made them.
        assert_eq!(report.frames, truth.len(), "{name}");
        assert_eq!(
            report.measured,
            truth.len(),
            "{name}: gaps {:?}",
            report.gaps
        );
        assert!(
            !schedule.dropped.is_empty(),
            "{name}: no drops in this schedule"
        );
        assert_eq!(report.dropped_frames, schedule.dropped.len(), "{name}");
        let gaps = schedule.time_gaps_s();
        assert_eq!(report.time_gaps.len(), gaps.len(), "{name}");
        for (a, b) in report.time_gaps.iter().zip(&gaps) {
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        let with = uvc_errors(&fixed, &truth, true);
        let without = uvc_errors(&plain, &truth, false);
        let at_readout = uvc_errors(&plain, &truth, true);
        let setting = format!("4K UVC camera, 30 ms read-out, driving along {name} at 0.25 m/s, {} frames ({} dropped); the true camera and floor frame", truth.len(), schedule.dropped.len());
        figure(
            "UVC camera",
            "P, phi and time_s with readout_s known (corrected)",
            &setting,
            &format!(
                "P {:.3} mm, phi {:.4} deg RMS; time_s within {:.4} ms of the marker's read-out",
                with.0, with.1, with.2
            ),
        );
        figure(
            "UVC camera",
            "P, phi and time_s as a global shutter (not corrected)",
            &setting,
            &format!(
                "time_s within {:.4} ms of the stream's stamps; against the stamp's pose P {:.2} mm, phi {:.4} deg RMS; against the read-out's P {:.3} mm, phi {:.4} deg",
                without.2, without.0, without.1, at_readout.0, at_readout.1
            ),
        );
        // The targets: P within 0.3 mm, heading within 0.03 deg, time_s within
        // 1 ms; the bounds guard today's figures (rows: 0.022 mm, 0.0186 deg, 0.002 ms;
        // diagonal: 0.026 mm, 0.0206 deg, 0.003 ms) at about 2x.
        assert!(
            with.0 < 0.05 && with.1 < 0.04 && with.2 < 0.01,
            "{name}: {with:?}"
        );
        // As a global shutter, time_s is the stream's stamp to the microsecond...
        assert!(without.2 < 1e-3, "{name}: {without:?}");
        // ... where the marker is not: it was read 15-22 ms later, 4.4-4.6 mm on.
        assert!(without.0 > 3.0, "{name}: {without:?}");
        measured.push((name, with, at_readout));
        videos.push(video);
    }
    // The shear along the rows turns the uncorrected heading by 0.084 deg, 0.061 deg on
    // the diagonal; corrected, what is left is the 4K noise floor.
    let (rows, diagonal) = (&measured[0], &measured[1]);
    assert!(rows.2 .1 > 0.06 && rows.2 .1 > 3.0 * rows.1 .1, "{rows:?}");
    assert!(
        diagonal.2 .1 > 0.04 && diagonal.2 .1 > 2.0 * diagonal.1 .1,
        "{diagonal:?}"
    );
    readout_from_the_two_runs(&stand, dir.path(), &videos);
}

/// `omnitrack readout` on the two recordings and each of them driven back: within 5 % of
/// the true 30 ms.
fn readout_from_the_two_runs(stand: &StandConfig, dir: &Path, videos: &[std::path::PathBuf]) {
    let (camera, ground) = write_truth(stand, dir);
    let mut all = videos.to_vec();
    for (name, x0, y0, dir_deg, seed) in UVC_RUNS {
        let back = dir.join(format!("{name}_back.mkv"));
        record(
            stand,
            &uvc_drive(x0, y0, dir_deg).back().poses(),
            &back,
            seed + 10,
        );
        all.push(back);
    }
    let setting = "4K UVC camera, the two runs (rows, diagonal) and each back, true 30 ms";
    let out = run_readout(
        &camera,
        &ground,
        &[],
        &all,
        ("UVC camera", setting, READOUT_S),
    );
    let (r, sd, frames) = (out.readout_s, out.readout_std_s, out.frames);
    // The target: within 5 % and 2 of its sigmas (today 30.12 +- 0.24 ms, 0.4 %;
    // it was 30.84 +- 0.47 ms from the two runs one way). Guards at about 2x today's sigma.
    assert!((r - READOUT_S).abs() < 0.05 * READOUT_S, "{r} +- {sd}");
    assert!((r - READOUT_S).abs() < 2.0 * sd, "{r} +- {sd}");
    assert!(sd > 0.1e-3 && sd < 0.5e-3, "{sd}");
    assert!(frames > 400, "{frames}");
}

#[test]
fn a_global_shutter_is_read_as_about_no_read_out() {
    // The 1080p runs there and back of the test above, from a camera without a rolling
    // shutter.
    let mut stand = StandConfig::default().at_resolution(1920, 1080);
    stand.sensor.readout_s = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let mut videos = Vec::new();
    for (name, drive) in [("rows", rows_drive()), ("rows_back", rows_drive().back())] {
        let video = dir.path().join(format!("{name}.mp4"));
        render_video_lossless(&stand, &drive.poses(), &video);
        videos.push(video);
    }
    let (camera, ground) = write_truth(&stand, dir.path());
    let setting =
        "1080p, lossless, global shutter (true 0 ms), a run of 40 frames at 0.25 m/s along the rows and back";
    let out = run_readout(
        &camera,
        &ground,
        &[],
        &videos,
        ("rolling shutter", setting, 0.0),
    );
    let (r, sd) = (out.readout_s, out.readout_std_s);
    figure(
        "rolling shutter",
        "global shutter: read-out estimate in its own sigmas",
        setting,
        &format!("{:+.2} sigma", r / sd),
    );
    // The target: within 2 of its sigmas of 0 (today -0.04 +- 0.42 ms; it was
    // -6.2 +- 1.4 ms, -4.6 sigmas, from H.264 runs one way along the rows and the
    // columns). Guards at about 2x today's sigma.
    assert!(r.abs() < 2.0 * sd, "{r} +- {sd}");
    assert!(sd > 0.1e-3 && sd < 0.9e-3, "{r} +- {sd}");
}
