//! Benchmarks (`omnitrack bench calib|track`, behind `make bench-calib` and
//! `make bench-track`): each renders its data on the simulated stand, then times
//! omnitrack and its baselines on the same files in the same run (best of three runs each),
//! and prints the figures and their ratios. Speed is measured here, never in tests.
//!
//! - calib: `omnitrack calibrate` (a child process, end to end: reading, detection,
//!   outlier rejection, calibration, held-out error, writing) against
//!   bench/calib_baseline.py, a plain opencv-contrib-python script (detect, interpolate,
//!   calibrate) on the same rendered 4K board images.
//! - track: decoding the 4K 30 fps H.264 run video alone with OpenCV (the same OpenCV
//!   library omnitrack links), `omnitrack track` on it (a child process), and
//!   bench/track_baseline.py, a Python loop running ArucoDetector on every full frame;
//!   both are also scored against the run's true poses (the Python corners go through
//!   omnitrack's plane-constrained fit, so only the corners differ).
//!   It also times libavcodec's H.264 decoder alone (`ffmpeg -f null`, no pixel
//!   conversion) with one thread and with all cores: the ceiling no reader of every
//!   frame can pass on this machine, and so the bound on any ratio against the loop.
//!   Last, the peak memory of `omnitrack track` on the video and on the same video four
//!   times over (stream copy, no re-encoding), to show memory does not grow with length.

use crate::model::targets::board::Board;
use crate::sim::render::RayMap;
use crate::sim::stand::{render_board_view, StandConfig};
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Options shared by the benchmarks.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Python interpreter with opencv-contrib-python.
    pub python: PathBuf,
    /// Folder of the baseline scripts.
    pub scripts: PathBuf,
    /// Working folder (data is reused when present).
    pub out: PathBuf,
    /// The omnitrack binary to time.
    pub omnitrack: PathBuf,
    /// Image or video resolution.
    pub resolution: (u32, u32),
    /// Number of images (calib) or frames (track).
    pub count: usize,
}

/// Runs of each contender; the best (fastest) run is reported, as the one least disturbed
/// by the rest of the machine.
pub const RUNS: usize = 3;

/// Runs of each calibration contender, alternating between the two: a run takes
/// seconds, and this machine's wall times move by up to 20 % between runs of seconds
/// (best of 3 gave 1.15-1.41 s for the same calibration).
pub const CALIB_RUNS: usize = 5;

/// The best wall time (s) of [`RUNS`] runs of `cmd`, and that run's standard output.
fn run_timed(cmd: &mut Command, what: &str) -> Result<(f64, String)> {
    run_timed_n(cmd, what, RUNS)
}

/// The best wall time (s) of `runs` runs of `cmd`, and that run's standard output.
fn run_timed_n(cmd: &mut Command, what: &str, runs: usize) -> Result<(f64, String)> {
    let mut best: Option<(f64, String)> = None;
    for _ in 0..runs {
        let run = time_once(cmd, what)?;
        if best.as_ref().is_none_or(|b| run.0 < b.0) {
            best = Some(run);
        }
    }
    best.ok_or_else(|| anyhow!("{what}: no run"))
}

/// The best wall times (s) of two commands run alternately, `runs` times each (a, b,
/// a, b...), so that a slow spell of the machine falls on both; with their best runs'
/// standard outputs.
fn run_timed_alternately(
    (a, what_a): (&mut Command, &str),
    (b, what_b): (&mut Command, &str),
    runs: usize,
) -> Result<((f64, String), (f64, String))> {
    let mut best: [Option<(f64, String)>; 2] = [None, None];
    for _ in 0..runs {
        for (k, (cmd, what)) in [(&mut *a, what_a), (&mut *b, what_b)]
            .into_iter()
            .enumerate()
        {
            let run = time_once(cmd, what)?;
            if best[k].as_ref().is_none_or(|b| run.0 < b.0) {
                best[k] = Some(run);
            }
        }
    }
    let [Some(ba), Some(bb)] = best else {
        bail!("{what_a}, {what_b}: no run");
    };
    Ok((ba, bb))
}

/// One run of `cmd`: its wall time (s) and standard output; an error with its standard
/// error when it fails.
fn time_once(cmd: &mut Command, what: &str) -> Result<(f64, String)> {
    let t = Instant::now();
    let out = cmd.output().with_context(|| format!("cannot run {what}"))?;
    let secs = t.elapsed().as_secs_f64();
    if !out.status.success() {
        bail!(
            "{what} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok((secs, String::from_utf8_lossy(&out.stdout).into_owned()))
}

/// Runs a command to completion, its output discarded; returns the wall time in seconds
/// and the peak resident memory of that process in MiB (from `wait4`).
#[cfg(unix)]
fn run_peak_rss(cmd: &mut Command, what: &str) -> Result<(f64, f64)> {
    use std::process::Stdio;
    let t = Instant::now();
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot run {what}"))?;
    let pid = libc::pid_t::try_from(child.id()).context("process id out of range")?;
    let mut status: libc::c_int = 0;
    // SAFETY: rusage is plain old data, filled by the kernel; `pid` is our own child, not
    // yet waited for (std's Child is only dropped, which neither waits nor kills).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let secs = t.elapsed().as_secs_f64();
    if r != pid {
        bail!("{what}: wait4 failed: {}", std::io::Error::last_os_error());
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        bail!("{what} failed (wait status {status})");
    }
    // Linux reports ru_maxrss in KiB.
    Ok((secs, usage.ru_maxrss as f64 / 1024.0))
}

fn json_line(stdout: &str, what: &str) -> Result<serde_json::Value> {
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .ok_or_else(|| anyhow!("{what}: no JSON output"))?;
    serde_json::from_str(line).with_context(|| format!("{what}: bad JSON"))
}

/// The calibration benchmark; returns the printed report.
pub fn bench_calib(o: &BenchOptions) -> Result<String> {
    let stand = StandConfig::default().at_resolution(o.resolution.0, o.resolution.1);
    let board_file = o.out.join("board.toml");
    crate::io::write_atomic(
        &board_file,
        crate::sim::dataset::DEFAULT_BOARD_TOML.as_bytes(),
    )?;
    let board = Board::load(&board_file)?;
    let dir = o.out.join("calib");
    let images: Vec<PathBuf> = (0..o.count)
        .map(|k| dir.join(format!("view_{k:02}.png")))
        .collect();
    if images.iter().any(|p| !p.exists()) {
        eprintln!(
            "rendering {} board images at {}x{} ...",
            o.count, o.resolution.0, o.resolution.1
        );
        let map = RayMap::new(&stand.camera())?;
        for (k, (p, pose)) in images
            .iter()
            .zip(stand.calibration_poses(board.spec.size_m(), o.count, 2024))
            .enumerate()
        {
            let img = render_board_view(&stand, &map, &board.layout, &pose, 500 + k as u64)?;
            crate::io::media::write_image(p, &img, 95)?;
        }
    }
    // The same views as a camera writes photos: JPEG, quality 95.
    let jpegs: Vec<PathBuf> = images
        .iter()
        .map(|p| {
            o.out
                .join("calib-jpeg")
                .join(p.with_extension("jpg").file_name().unwrap())
        })
        .collect();
    for (png, jpg) in images.iter().zip(&jpegs) {
        if !jpg.exists() {
            let img = crate::io::media::read_image(png)?;
            crate::io::media::write_image(jpg, &img, 95)?;
        }
    }
    let truth = stand.camera();
    let mut s = calib_table(o, &board_file, &images, &truth, "PNG")?;
    s.push('\n');
    s += &calib_table(o, &board_file, &jpegs, &truth, "JPEG (quality 95)")?;
    crate::io::write_atomic(&o.out.join("bench-calib.md"), s.as_bytes())?;
    Ok(s)
}

/// Calibrates from `images` with omnitrack and with the Python script; the report's
/// table for these images (`format` names their file format).
fn calib_table(
    o: &BenchOptions,
    board_file: &Path,
    images: &[PathBuf],
    truth: &crate::model::camera::Camera,
    format: &str,
) -> Result<String> {
    let cam_out = o.out.join("camera.yaml");
    let mut ours = Command::new(&o.omnitrack);
    ours.arg("calibrate")
        .arg("--board")
        .arg(board_file)
        .arg("--out")
        .arg(&cam_out)
        .arg("--report")
        .arg(o.out.join("report.json"))
        .args(images);
    let mut python = Command::new(&o.python);
    python
        .arg(o.scripts.join("calib_baseline.py"))
        .arg("--board")
        .arg(board_file)
        .args(images);
    let ((ours_s, _), (py_s, py_out)) = run_timed_alternately(
        (&mut ours, "omnitrack calibrate"),
        (&mut python, "bench/calib_baseline.py"),
        CALIB_RUNS,
    )?;
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.out.join("report.json"))?)?;
    let ours_cam = crate::model::camera::Camera::load(&cam_out)?;
    let py = json_line(&py_out, "calib_baseline.py")?;
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let mut s = String::new();
    use std::fmt::Write;
    writeln!(
        s,
        "calibration of {} rendered {}x{} ChArUco images, {format} (2 cores, best of {CALIB_RUNS} runs each, alternating)",
        images.len(),
        o.resolution.0,
        o.resolution.1
    )?;
    writeln!(
        s,
        "| pipeline | wall time [s] | views used | RMS [px] | fx error [%] | held-out [px] |"
    )?;
    writeln!(s, "|---|---:|---:|---:|---:|---:|")?;
    writeln!(
        s,
        "| omnitrack calibrate | {ours_s:.2} | {} | {:.3} | {:+.3} | {:.3} |",
        report["views_used"],
        f(&report, "rms_px"),
        100.0 * (ours_cam.fx / truth.fx - 1.0),
        f(&report, "holdout_rms_px")
    )?;
    writeln!(
        s,
        "| Python opencv-contrib-python {} | {py_s:.2} | {} | {:.3} | {:+.3} | - |",
        py["opencv"].as_str().unwrap_or("?"),
        py["views_used"],
        f(&py, "rms_px"),
        100.0 * (f(&py, "fx") / truth.fx - 1.0)
    )?;
    // Like with like: the RMS columns are over different view sets (omnitrack drops
    // outlier views, the script keeps all), so the comparison both can be scored on is
    // the focal length against the rendered truth.
    writeln!(
        s,
        "speed-up: {:.2}x (target >= 2x); |fx error| omnitrack {:.3} %, Python {:.3} % (RMS columns are over each pipeline's own views)",
        py_s / ours_s,
        100.0 * (ours_cam.fx / truth.fx - 1.0).abs(),
        100.0 * (f(&py, "fx") / truth.fx - 1.0).abs()
    )?;
    Ok(s)
}

/// Decodes a video with OpenCV's VideoCapture (BGR frames) and nothing else; returns
/// (frames, seconds). The baseline omnitrack's own reader is compared with, run as the
/// `omnitrack-opencv-decode` binary beside this one (omnitrack itself reads videos
/// through [`crate::io::video`] and does not link OpenCV's videoio).
pub fn decode_only(video: &Path) -> Result<(usize, f64)> {
    let exe = std::env::current_exe()?.with_file_name("omnitrack-opencv-decode");
    if !exe.is_file() {
        bail!(
            "{}: not found (the OpenCV baseline; `cargo build --release` builds it)",
            exe.display()
        );
    }
    let out = Command::new(&exe).arg(video).output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut words = text.split_whitespace();
    match (
        out.status.success(),
        words.next().map(str::parse),
        words.next().map(str::parse),
    ) {
        (true, Some(Ok(frames)), Some(Ok(seconds))) => Ok((frames, seconds)),
        _ => bail!(
            "{}: {}",
            exe.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ),
    }
}

/// Decodes a video with omnitrack's own reader (luma planes, no conversion) and nothing
/// else; returns (frames, seconds).
pub fn decode_only_luma(video: &Path) -> Result<(usize, f64)> {
    let t = Instant::now();
    let mut r = crate::io::video::VideoReader::open(video)?;
    let mut n = 0;
    while r.next_frame()?.is_some() {
        n += 1;
    }
    Ok((n, t.elapsed().as_secs_f64()))
}

/// RMS position (mm) and heading (deg) errors of measured poses (frame, x_p, y_p, phi)
/// against the true poses of their frames; NaN when nothing was measured.
fn score(
    measured: impl Iterator<Item = (usize, f64, f64, f64)>,
    truth: &[(f64, f64, f64)],
) -> (f64, f64) {
    let (mut se, mut sa, mut n) = (0.0, 0.0, 0usize);
    for (k, x, y, phi) in measured {
        let Some(t) = truth.get(k) else { continue };
        se += (x - t.0).powi(2) + (y - t.1).powi(2);
        sa += crate::model::trajectory::wrap_deg(phi - t.2).powi(2);
        n += 1;
    }
    let n = n as f64;
    ((se / n).sqrt() * 1000.0, (sa / n).sqrt())
}

/// The robot's poses (frame, x_p, y_p, phi) from the Python baseline's corners CSV
/// (frame,x0,y0,...,y3), through the same plane-constrained fit omnitrack uses, so that
/// only the corners differ.
fn python_poses(
    path: &Path,
    camera: &crate::model::camera::Camera,
    ground: &crate::model::frames::Ground,
    robot: &crate::model::targets::robot::RobotSpec,
) -> Result<Vec<(usize, f64, f64, f64)>> {
    let mut proj = crate::track::plane::PlaneProjector::new(camera, ground)?;
    let mut buf = Vec::with_capacity(4);
    let mut out = Vec::new();
    let mut rd =
        csv::Reader::from_path(path).with_context(|| format!("{}: cannot read", path.display()))?;
    for (line, rec) in rd.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}", path.display(), line + 2))?;
        let v: Vec<f64> = rec
            .iter()
            .map(|f| f.parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: line {}: not a number", path.display(), line + 2))?;
        if v.len() != 9 {
            bail!("{}: line {}: expected 9 fields", path.display(), line + 2);
        }
        let c = [(v[1], v[2]), (v[3], v[4]), (v[5], v[6]), (v[7], v[8])];
        let pose = crate::track::plane::planar_marker_pose(
            &mut proj,
            &c,
            robot.marker_size_m,
            robot.marker_height_m,
            &mut buf,
        )?;
        let (x, y, phi) = robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
        out.push((v[0] as usize, x, y, phi));
    }
    Ok(out)
}

/// Decodes a video with the ffmpeg command line and discards the frames (`-f null`: no
/// pixel conversion, no output); `threads` 0 lets libavcodec use every core. Returns the
/// best wall time of [`RUNS`] runs, in seconds.
pub fn ffmpeg_decode_s(video: &Path, threads: usize) -> Result<f64> {
    let (secs, _) = run_timed(
        Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-threads"])
            .arg(threads.to_string())
            .arg("-i")
            .arg(video)
            .args(["-f", "null", "-"]),
        "ffmpeg (decoder ceiling)",
    )?;
    Ok(secs)
}

/// The `omnitrack track` command on `video` with the camera, floor frame and robot
/// `files`, writing the trajectory to `csv` in the working folder.
fn track_command(o: &BenchOptions, files: &[&PathBuf; 3], video: &Path, csv: &str) -> Command {
    let mut cmd = Command::new(&o.omnitrack);
    cmd.arg("track")
        .arg("--camera")
        .arg(files[0])
        .arg("--ground")
        .arg(files[1])
        .arg("--robot")
        .arg(files[2])
        .arg("--out")
        .arg(o.out.join(csv))
        .arg("--report")
        .arg(o.out.join(csv).with_extension("json"))
        .arg(video);
    cmd
}

/// Peak memory of `omnitrack track` on `video` and on a copy four times as long:
/// (MiB on the video, frames of the long copy, MiB on it, its frames per second), or
/// None where peak memory cannot be read (not unix).
fn track_memory(
    o: &BenchOptions,
    video: &Path,
    files: &[&PathBuf; 3],
) -> Result<Option<(f64, usize, f64, f64)>> {
    #[cfg(unix)]
    {
        let ext = video
            .extension()
            .map_or("mp4".into(), |e| e.to_string_lossy());
        let long = video.with_extension(format!("x4.{ext}"));
        let format = if ext == "mkv" { "matroska" } else { "mp4" };
        if !long.exists() {
            ffmpeg_into(
                &["-stream_loop", "3"],
                video,
                &["-c", "copy", "-f", format],
                &long,
            )?;
        }
        let track = |v: &Path, csv: &str| {
            run_peak_rss(
                &mut track_command(o, files, v, csv),
                "omnitrack track (memory)",
            )
        };
        let (_, short_mib) = track(video, "run_memory.csv")?;
        let (long_s, long_mib) = track(&long, "run_x4.csv")?;
        let long_frames = decoded_frames(&o.out.join("run_x4.json"))?;
        Ok(Some((
            short_mib,
            long_frames,
            long_mib,
            long_frames as f64 / long_s,
        )))
    }
    #[cfg(not(unix))]
    {
        let _ = (o, video, files);
        Ok(None)
    }
}

/// Number of frames `omnitrack track` decoded, from its run.json (`frames`): what was
/// read, not what the container announces.
#[cfg(unix)]
fn decoded_frames(report: &Path) -> Result<usize> {
    let text = std::fs::read_to_string(report)
        .with_context(|| format!("{}: cannot read the track report", report.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", report.display()))?;
    v["frames"]
        .as_u64()
        .map(|n| n as usize)
        .ok_or_else(|| anyhow!("{}: no `frames` count", report.display()))
}

/// The tracking benchmark; returns the printed report.
pub fn bench_track(o: &BenchOptions) -> Result<String> {
    let stand = StandConfig::default().at_resolution(o.resolution.0, o.resolution.1);
    let robot: crate::model::targets::robot::RobotSpec =
        toml::from_str(crate::sim::dataset::DEFAULT_ROBOT_TOML)?;
    let robot_file = o.out.join("robot.toml");
    crate::io::write_atomic(
        &robot_file,
        crate::sim::dataset::DEFAULT_ROBOT_TOML.as_bytes(),
    )?;
    let cam_file = o.out.join("camera.yaml");
    let ground_file = o.out.join("ground.yaml");
    let (camera, ground) = (stand.camera(), stand.true_ground());
    camera.save(&cam_file)?;
    ground.save(&ground_file)?;
    // The run as the UVC camera records it (colour chain, Motion JPEG 4:2:2 at about
    // 1 MB a 4K frame, in Matroska; a global shutter and no drops, so that every
    // contender sees the same frames at k / 30 s), and H.264 from the same frames.
    let mjpeg = o.out.join(format!(
        "run_{}x{}_{}.uvc.mkv",
        o.resolution.0, o.resolution.1, o.count
    ));
    let video = mjpeg.with_extension("h264.mp4");
    // The run's true poses (deterministic: also when the video is already there).
    let truth = true_run_poses(o.count)?;
    if !mjpeg.exists() {
        eprintln!(
            "rendering a {}-frame {}x{} 30 fps run as the UVC camera records it ...",
            o.count, o.resolution.0, o.resolution.1
        );
        render_run_video(&stand, &camera, &robot, &truth, &mjpeg)?;
    }
    if !video.exists() {
        to_h264(&mjpeg, &video)?;
    }
    let files = [&cam_file, &ground_file, &robot_file];
    let run = TrackRun {
        video: &video,
        files: &files,
        camera: &camera,
        ground: &ground,
        robot: &robot,
        truth: &truth,
    };
    let figures = measure_track(o, &run)?;
    let mbit = std::fs::metadata(&video)?.len() as f64 * 8.0 / 1e6 / (o.count as f64 / 30.0);
    let mut s = track_report(o, &figures, &format!("H.264 ({mbit:.0} Mbit/s)"))?;
    let frame_kib = std::fs::metadata(&mjpeg)?.len() as f64 / 1024.0 / o.count as f64;
    let figures = measure_track(
        o,
        &TrackRun {
            video: &mjpeg,
            ..run
        },
    )?;
    s.push('\n');
    s += &track_report(
        o,
        &figures,
        &format!(
            "Motion-JPEG 4:2:2 of the UVC camera's colour chain (MKV, {frame_kib:.0} KiB a frame)"
        ),
    )?;
    crate::io::write_atomic(&o.out.join("bench-track.md"), s.as_bytes())?;
    Ok(s)
}

/// Re-encodes the UVC camera's recording as H.264 (x264 CRF 18, as a lab would to save
/// disk), in MP4.
fn to_h264(video: &Path, out: &Path) -> Result<()> {
    ffmpeg_into(
        &[],
        video,
        &[
            "-c:v", "libx264", "-crf", "18", "-preset", "veryfast", "-pix_fmt", "yuv420p", "-f",
            "mp4",
        ],
        out,
    )
}

/// Runs the ffmpeg command line on `input` (`before` its -i, `after` it) into `out`,
/// written atomically; its error output in the message when it fails.
fn ffmpeg_into(before: &[&str], input: &Path, after: &[&str], out: &Path) -> Result<()> {
    let tmp = crate::io::temp_path_for(out)?;
    let r = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(before)
        .arg("-i")
        .arg(input)
        .args(after)
        .arg(tmp.path())
        .output()
        .context("cannot run ffmpeg")?;
    if !r.status.success() {
        bail!(
            "ffmpeg could not write {} from {}: {}",
            out.display(),
            input.display(),
            String::from_utf8_lossy(&r.stderr).trim()
        );
    }
    tmp.commit()
}

/// The true poses (x_p, y_p, phi) of the benchmark's run at its first `count` frames
/// (the last pose repeated past the run's end): the first uncorrected run of the 90 deg
/// ride type.
pub(crate) fn true_run_poses(count: usize) -> Result<Vec<(f64, f64, f64)>> {
    let ride = &crate::sim::vehicle::paper_ride_types()[3];
    let specs = crate::sim::vehicle::group_run_specs(
        ride,
        false,
        1,
        4,
        &crate::sim::vehicle::GroupOptions::default(),
    );
    let poses = crate::sim::vehicle::simulate_run(
        &crate::sim::vehicle::VehicleParams::default(),
        &specs[0],
    )?;
    Ok((0..count)
        .map(|k| {
            let p = &poses[k.min(poses.len() - 1)];
            (p.x_p, p.y_p, p.phi_deg)
        })
        .collect())
}

/// Renders the run of the robot at the poses `truth` on the stand's floor as the UVC
/// camera records it: its colour chain (the simulator's [`crate::sim::isp`]), Motion JPEG
/// 4:2:2 at quality 89 in Matroska, frame k stamped at k / 30 s (on the 1 ms grid).
pub(crate) fn render_run_video(
    stand: &StandConfig,
    camera: &crate::model::camera::Camera,
    robot: &crate::model::targets::robot::RobotSpec,
    truth: &[(f64, f64, f64)],
    video: &Path,
) -> Result<()> {
    let map = std::sync::Arc::new(RayMap::new(camera)?);
    let mut rr = crate::sim::run_video::RunRenderer::new(
        camera,
        map,
        stand.floor_to_camera(),
        vec![stand.floor()],
        robot,
        &crate::sim::run_video::RobotLook::default(),
        &stand.sensor,
        stand.samples,
    )?;
    let settings = crate::sim::uvc::CameraSettings::uvc(crate::sim::uvc::Recording::MkvMjpeg);
    let size = (camera.width as usize, camera.height as usize);
    let mut isp = crate::sim::isp::Isp::new(
        &settings.isp.unwrap_or_default(),
        &stand.sensor,
        size.0,
        size.1,
        rr.gain(),
    )?;
    let mut vw =
        crate::sim::uvc::MkvWriter::create(video, size, 30.0, settings.jpeg_quality, false, None)?;
    let poses: Vec<crate::sim::vehicle::TruePose> = truth
        .iter()
        .enumerate()
        .map(|(k, p)| crate::sim::vehicle::TruePose {
            time_s: k as f64 / 30.0,
            x_p: p.0,
            y_p: p.1,
            phi_deg: p.2,
        })
        .collect();
    for (k, p) in poses.iter().enumerate() {
        rr.render_at(&poses, p.time_s, &[])?;
        let ms = (1000.0 * p.time_s).round() as i64;
        vw.write_frame(isp.process(rr.blurred(), p.time_s, k as u64)?, ms)?;
    }
    vw.finish()?;
    Ok(())
}

/// The run video of the tracking benchmark and what it is tracked and scored with.
#[derive(Clone, Copy)]
struct TrackRun<'a> {
    /// The run video.
    video: &'a Path,
    /// The camera, floor frame and robot files of `omnitrack track`.
    files: &'a [&'a PathBuf; 3],
    /// The true camera.
    camera: &'a crate::model::camera::Camera,
    /// The true floor frame.
    ground: &'a crate::model::frames::Ground,
    /// The robot.
    robot: &'a crate::model::targets::robot::RobotSpec,
    /// True poses (x_p, y_p, phi) of every frame.
    truth: &'a [(f64, f64, f64)],
}

/// What the tracking benchmark measured.
struct TrackFigures {
    /// Frames OpenCV decoded.
    frames: usize,
    /// Best OpenCV decoding time (s).
    decode_s: f64,
    /// Best decoding time of omnitrack's own reader, luma planes only (s).
    luma_s: f64,
    /// Best `omnitrack track` wall time (s).
    ours_s: f64,
    /// The report of `omnitrack track` (run.json).
    ours_report: serde_json::Value,
    /// RMS P (mm) and phi (deg) errors of omnitrack.
    ours_acc: (f64, f64),
    /// The Python baseline's JSON output line.
    py: serde_json::Value,
    /// RMS P (mm) and phi (deg) errors of the Python baseline.
    py_acc: (f64, f64),
    /// Best libavcodec decoding time with one thread (s).
    ceiling_1_s: f64,
    /// Best libavcodec decoding time on all cores (s).
    ceiling_s: f64,
    /// Peak memory figures (see [`track_memory`]).
    memory: Option<(f64, usize, f64, f64)>,
}

/// Times every contender on the run video (best of [`RUNS`] each), scores omnitrack
/// and the Python baseline against the true poses, and measures peak memory.
fn measure_track(o: &BenchOptions, run: &TrackRun) -> Result<TrackFigures> {
    let video = run.video;
    // Warm the file cache so no contender pays for the first read; best of RUNS.
    let _ = decode_only(video)?;
    let mut runs = Vec::new();
    for _ in 0..RUNS {
        runs.push(decode_only(video)?);
    }
    let (frames, decode_s) = runs
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| anyhow!("no decode run"))?;
    let luma_s = (0..RUNS)
        .map(|_| decode_only_luma(video).map(|r| r.1))
        .collect::<Result<Vec<f64>>>()?
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let (ours_s, _) = run_timed(
        // track_command writes the report beside the CSV: run.json.
        &mut track_command(o, run.files, video, "run.csv"),
        "omnitrack track",
    )?;
    let ours_report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.out.join("run.json"))?)?;
    let (_, py_out) = run_timed(
        Command::new(&o.python)
            .arg(o.scripts.join("track_baseline.py"))
            .arg("--dictionary")
            .arg(&run.robot.dictionary)
            .arg("--id")
            .arg(run.robot.marker_id.to_string())
            .arg("--corners")
            .arg(o.out.join("python_corners.csv"))
            .arg(video),
        "bench/track_baseline.py",
    )?;
    let py = json_line(&py_out, "track_baseline.py")?;
    let ours_acc = score(
        crate::model::trajectory::read_run_csv(&o.out.join("run.csv"))?
            .iter()
            .map(|s| (s.frame as usize, s.x_p, s.y_p, s.phi_deg)),
        run.truth,
    );
    let py_acc = score(
        python_poses(
            &o.out.join("python_corners.csv"),
            run.camera,
            run.ground,
            run.robot,
        )?
        .into_iter(),
        run.truth,
    );
    let ceiling_1_s = ffmpeg_decode_s(video, 1)?;
    let ceiling_s = ffmpeg_decode_s(video, 0)?;
    let memory = track_memory(o, video, run.files)?;
    Ok(TrackFigures {
        frames,
        decode_s,
        luma_s,
        ours_s,
        ours_report,
        ours_acc,
        py,
        py_acc,
        ceiling_1_s,
        ceiling_s,
        memory,
    })
}

/// The tracking benchmark's report (Markdown table, ratios, memory) from its figures.
fn track_report(o: &BenchOptions, f: &TrackFigures, codec: &str) -> Result<String> {
    let frames = f.frames;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let dec_fps = frames as f64 / f.decode_s;
    let luma_fps = frames as f64 / f.luma_s;
    let ceiling_fps = frames as f64 / f.ceiling_s;
    let ceiling_1_fps = frames as f64 / f.ceiling_1_s;
    let ours_fps = frames as f64 / f.ours_s;
    let py_fps = frames as f64 / f.py["loop_s"].as_f64().unwrap_or(f64::NAN);
    let mut s = String::new();
    use std::fmt::Write;
    writeln!(
        s,
        "tracking a {frames}-frame {}x{} 30 fps {codec} run video ({cores} cores)",
        o.resolution.0, o.resolution.1
    )?;
    writeln!(s)?;
    writeln!(
        s,
        "| contender | frames/s | measured frames | P error RMS (mm) | phi error RMS (deg) |"
    )?;
    writeln!(s, "|---|---:|---:|---:|---:|")?;
    writeln!(
        s,
        "| libavcodec decoding alone, 1 thread, no conversion (ffmpeg -f null) | {ceiling_1_fps:.1} | - | - | - |"
    )?;
    writeln!(
        s,
        "| libavcodec decoding alone, all cores, no conversion (the ceiling) | {ceiling_fps:.1} | - | - | - |"
    )?;
    writeln!(
        s,
        "| OpenCV decoding alone, VideoCapture to BGR (baseline) | {dec_fps:.1} | - | - | - |"
    )?;
    writeln!(
        s,
        "| omnitrack's reader alone (FFmpeg in process, luma planes, io/video.rs) | {luma_fps:.1} | - | - | - |"
    )?;
    writeln!(
        s,
        "| omnitrack track (whole process, wall time) | {ours_fps:.1} | {} | {:.3} | {:.4} |",
        f.ours_report["measured"], f.ours_acc.0, f.ours_acc.1
    )?;
    writeln!(
        s,
        "| Python ArucoDetector on every full frame (opencv-contrib-python {}), corners through omnitrack's plane fit | {py_fps:.1} | {} | {:.3} | {:.4} |",
        f.py["opencv"].as_str().unwrap_or("?"),
        f.py["found"],
        f.py_acc.0,
        f.py_acc.1
    )?;
    // The targets: H.264 1.25x OpenCV's decode-only and 0.85x FFmpeg alone; Motion JPEG
    // 6x OpenCV's decode-only and 8x the Python loop.
    let (t_dec, t_ff, t_py) = if codec.starts_with("H.264") {
        ("1.25x", "0.85x", "none")
    } else {
        ("6x", "none", "8x")
    };
    writeln!(
        s,
        "track / OpenCV decode-only: {:.2}x (target {t_dec}); track / FFmpeg decoding alone: {:.2}x (target {t_ff}); track / Python: {:.2}x (target {t_py})",
        ours_fps / dec_fps,
        ours_fps / ceiling_fps,
        ours_fps / py_fps
    )?;
    writeln!(
        s,
        "one libavcodec decoding thread needs {:.1} ms of CPU per frame ({:.1} ms per frame on {cores} cores at best)",
        1e3 / ceiling_1_fps,
        1e3 / ceiling_1_fps / cores as f64,
    )?;
    if let Some((short_mib, long_frames, long_mib, long_fps)) = f.memory {
        writeln!(
            s,
            "peak memory of omnitrack track: {short_mib:.0} MiB on {frames} frames, {long_mib:.0} MiB on {long_frames} frames ({long_fps:.1} frames/s)"
        )?;
    }
    Ok(s)
}
