//! `omnitrack bench track`: decoding alone (OpenCV, omnitrack's reader, libavcodec),
//! `omnitrack track` and the Python ArucoDetector loop on the same 4K run video (H.264,
//! then the UVC camera's Motion JPEG), both trackers scored against the run's true poses
//! ([`crate::stats::compare`]), and the peak memory of `omnitrack track`.

use crate::app::bench::decoders::{decode_only, decode_only_luma, ffmpeg_decode_s};
use crate::app::bench::run_video::{
    ffmpeg_into, render_run_video, to_h264, to_light_mjpeg, true_run_path, true_run_poses,
};
use crate::app::bench::timing::{json_line, run_peak_rss, run_timed, time_once};
use crate::app::bench::{BenchOptions, RUNS};
use crate::model::stand::Stand;
use crate::model::trajectory::PoseSample;
use crate::sim::stand::StandConfig;
use crate::stats::compare::{errors_by_frame, TimedPose};
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The robot's poses from the Python baseline's corners CSV (frame,x0,y0,...,y3), through
/// the same plane-constrained fit omnitrack uses, so that only the corners differ; frame
/// k is at k / 30 s.
fn python_poses(path: &Path, stand: &Stand) -> Result<Vec<PoseSample>> {
    let robot = &stand.robot;
    let mut proj = crate::track::plane::PlaneProjector::new(&stand.camera, &stand.floor)?;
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
        let (x_p, y_p, phi_deg) = robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
        let frame = v[0] as u64;
        out.push(PoseSample {
            frame,
            time_s: frame as f64 / 30.0,
            x_p,
            y_p,
            phi_deg,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        });
    }
    Ok(out)
}

/// RMS position (mm) and heading (deg) errors of `measured` against the true poses of
/// their frames; NaN when nothing was measured.
fn rms_errors(measured: &[PoseSample], truth: &[TimedPose]) -> (f64, f64) {
    let e = errors_by_frame(measured, truth);
    (
        e.position_rms_mm().unwrap_or(f64::NAN),
        e.heading_rms_deg().unwrap_or(f64::NAN),
    )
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

/// The long run: `omnitrack track` on a copy of the video four times as long.
struct LongRun {
    /// Peak memory on the video itself (MiB).
    short_mib: f64,
    /// Frames of the long copy.
    frames: usize,
    /// Peak memory on the long copy (MiB).
    mib: f64,
    /// Its frames per second at the best of [`RUNS`] runs.
    fps: f64,
    /// OpenCV's decode-only rate on the video (frames/s, best of [`RUNS`]), each run
    /// right after one of the long runs: its baseline, measured alongside it.
    decode_fps: f64,
}

/// Peak memory of `omnitrack track` on `video` and the [`LongRun`], or None where peak
/// memory cannot be read (not unix).
fn track_memory(
    o: &BenchOptions,
    set: &crate::io::OutputSet,
    video: &Path,
    files: &[&PathBuf; 3],
) -> Result<Option<LongRun>> {
    #[cfg(unix)]
    {
        let ext = video
            .extension()
            .map_or("mp4".into(), |e| e.to_string_lossy());
        let long = video.with_extension(format!("x4.{ext}"));
        let format = if ext == "mkv" { "matroska" } else { "mp4" };
        if !long.exists() {
            ffmpeg_into(
                set,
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
        // Best time of RUNS, as for every other contender (one run of seconds moves by
        // up to 20 % on this machine); the peak memory of the largest.
        let mut long_s = f64::INFINITY;
        let mut long_mib = 0.0f64;
        let mut decode = (0, f64::INFINITY);
        for _ in 0..RUNS {
            let (s, mib) = track(&long, "run_x4.csv")?;
            long_s = long_s.min(s);
            long_mib = long_mib.max(mib);
            let d = decode_only(video)?;
            if d.1 < decode.1 {
                decode = d;
            }
        }
        let long_frames = decoded_frames(&o.out.join("run_x4.json"))?;
        Ok(Some(LongRun {
            short_mib,
            frames: long_frames,
            mib: long_mib,
            fps: long_frames as f64 / long_s,
            decode_fps: decode.0 as f64 / decode.1,
        }))
    }
    #[cfg(not(unix))]
    {
        let _ = (o, set, video, files);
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

/// The tracking benchmark, writing through `set` (at once: it reads back what it
/// writes); returns the printed report.
pub fn bench_track(o: &BenchOptions, set: &crate::io::OutputSet) -> Result<String> {
    let stand = StandConfig::default().at_resolution(o.resolution.0, o.resolution.1);
    let robot: crate::model::targets::robot::RobotSpec =
        toml::from_str(crate::sim::dataset::DEFAULT_ROBOT_TOML)?;
    let robot_file = o.out.join("robot.toml");
    set.write(
        &robot_file,
        crate::sim::dataset::DEFAULT_ROBOT_TOML.as_bytes(),
    )?;
    let cam_file = o.out.join("camera.yaml");
    let ground_file = o.out.join("ground.yaml");
    let true_stand = stand.true_stand(&robot);
    true_stand.camera.save(set, &cam_file)?;
    true_stand.floor.save(set, &ground_file)?;
    // The run as the UVC camera records it (colour chain, Motion JPEG 4:2:2 at about
    // 1 MB a 4K frame, in Matroska; a global shutter and no drops, so that every
    // contender sees the same frames at k / 30 s), and H.264 from the same frames.
    // The run's true poses (deterministic: also when the video is already there), and
    // the video named by what it was rendered from.
    let truth = true_run_poses(o.count)?;
    let path = true_run_path(o.count)?;
    let mjpeg = super::run_video::run_video_path(&o.out, o.resolution, o.count, &stand, &path)?;
    let video = mjpeg.with_extension("h264.mp4");
    if !mjpeg.exists() {
        eprintln!(
            "rendering a {}-frame {}x{} 30 fps run as the UVC camera records it ...",
            o.count, o.resolution.0, o.resolution.1
        );
        render_run_video(set, &stand, &true_stand, (&truth, &path), &mjpeg)?;
    }
    if !video.exists() {
        to_h264(set, &mjpeg, &video)?;
    }
    let files = [&cam_file, &ground_file, &robot_file];
    let run = TrackRun {
        set,
        video: &video,
        files: &files,
        stand: &true_stand,
        truth: &truth,
    };
    let figures = measure_track(o, &run)?;
    let mbit = std::fs::metadata(&video)?.len() as f64 * 8.0 / 1e6 / (o.count as f64 / 30.0);
    let mut s = track_report(o, &figures, &format!("H.264 ({mbit:.0} Mbit/s)"))?;
    // Lighter Motion JPEG of the same frames (re-encoded at quality scale 3: smoother,
    // a third of the bytes), so the rate is measured on more than one kind of footage.
    let light = mjpeg.with_extension("q3.mkv");
    if !light.exists() {
        to_light_mjpeg(set, &mjpeg, &light)?;
    }
    let clips = [
        (&mjpeg, "Motion-JPEG 4:2:2 of the UVC camera's colour chain"),
        (&light, "Motion-JPEG 4:2:2 re-encoded by FFmpeg at -q:v 3"),
    ];
    for (clip, what) in clips {
        let frame_kib = std::fs::metadata(clip)?.len() as f64 / 1024.0 / o.count as f64;
        let figures = measure_track(o, &TrackRun { video: clip, ..run })?;
        s.push('\n');
        s += &track_report(
            o,
            &figures,
            &format!("{what} (MKV, {frame_kib:.0} KiB a frame)"),
        )?;
    }
    set.write(&o.out.join("bench-track.md"), s.as_bytes())?;
    Ok(s)
}

/// The run video of the tracking benchmark and what it is tracked and scored with.
#[derive(Clone, Copy)]
struct TrackRun<'a> {
    /// Where the benchmark's files go.
    set: &'a crate::io::OutputSet,
    /// The run video.
    video: &'a Path,
    /// The camera, floor frame and robot files of `omnitrack track`.
    files: &'a [&'a PathBuf; 3],
    /// The true stand: camera, floor frame, robot.
    stand: &'a Stand,
    truth: &'a [TimedPose],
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
    memory: Option<LongRun>,
}

/// Times every contender on the run video (best of [`RUNS`] each), scores omnitrack
/// and the Python baseline against the true poses, and measures peak memory.
fn measure_track(o: &BenchOptions, run: &TrackRun) -> Result<TrackFigures> {
    let video = run.video;
    // Warm the file cache so no contender pays for the first read.
    let _ = decode_only(video)?;
    // The headline pair, OpenCV's decode-only baseline and `omnitrack track`, alternately
    // (best of RUNS each), so that a slow spell of the machine falls on both.
    let (mut frames, mut decode_s, mut ours_s) = (0, f64::INFINITY, f64::INFINITY);
    for _ in 0..RUNS {
        let (n, s) = decode_only(video)?;
        if s < decode_s {
            (frames, decode_s) = (n, s);
        }
        // track_command writes the report beside the CSV: run.json.
        let (s, _) = time_once(
            &mut track_command(o, run.files, video, "run.csv"),
            "omnitrack track",
        )?;
        ours_s = ours_s.min(s);
    }
    let luma_s = (0..RUNS)
        .map(|_| decode_only_luma(video).map(|r| r.1))
        .collect::<Result<Vec<f64>>>()?
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let ours_report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.out.join("run.json"))?)?;
    let (_, py_out) = run_timed(
        Command::new(&o.python)
            .arg(o.scripts.join("track_baseline.py"))
            .arg("--dictionary")
            .arg(&run.stand.robot.dictionary)
            .arg("--id")
            .arg(run.stand.robot.marker_id.to_string())
            .arg("--corners")
            .arg(o.out.join("python_corners.csv"))
            .arg(video),
        "bench/track_baseline.py",
    )?;
    let py = json_line(&py_out, "track_baseline.py")?;
    let ours_acc = rms_errors(
        &crate::model::trajectory::read_run_csv(&o.out.join("run.csv"))?,
        run.truth,
    );
    let py_acc = rms_errors(
        &python_poses(&o.out.join("python_corners.csv"), run.stand)?,
        run.truth,
    );
    let ceiling_1_s = ffmpeg_decode_s(video, 1)?;
    let ceiling_s = ffmpeg_decode_s(video, 0)?;
    let memory = track_memory(o, run.set, video, run.files)?;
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
        "| OpenCV decoding alone, VideoCapture to BGR (baseline, runs alternating with omnitrack track's) | {dec_fps:.1} | - | - | - |"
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
    if let Some(l) = &f.memory {
        writeln!(
            s,
            "peak memory of omnitrack track: {:.0} MiB on {frames} frames, {:.0} MiB on {} frames ({:.1} frames/s)",
            l.short_mib, l.mib, l.frames, l.fps
        )?;
        // The headline: the long run's rate (the run looped four times) against OpenCV's
        // decode-only rate per frame on the clip, measured between the long runs (this
        // machine's speed drifts over a bench).
        writeln!(
            s,
            "the long run ({} frames): {:.1} frames/s, {:.2}x OpenCV decode-only measured alongside ({:.1} frames/s; target {t_dec})",
            l.frames,
            l.fps,
            l.fps / l.decode_fps,
            l.decode_fps
        )?;
    }
    Ok(s)
}
