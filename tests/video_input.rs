//! Video input through FFmpeg's libraries: every container and codec of real cameras
//! decodes all frames and tracks like the H.264 original, time_s is the stream's time
//! stamps (variable frame timing, dropped frames), and corrupt packets in mid-stream are
//! counted and their frames left unmeasured, never a panic.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod stand;
    pub mod truth;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::drive::Drive;
use common::figure::figure;
use common::render::Scene;
use common::stand::robot;
use common::truth::{errors_against, timed};
use common::truth_files::write_truth;
use common::video::render_video;
use omnitrack::io::video::VideoReader;
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::vehicle::TruePose;
use omnitrack::stats::compare::TrajectoryErrors;
use omnitrack::track::{track, FrameSource, TrackOptions, TrackReport};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Frames of the rendered run (30 fps).
const N: usize = 12;

/// The rendered run: the stand at 1280 x 720, the true poses and the H.264 original, in a
/// folder kept for the whole test binary.
struct Fixture {
    stand: StandConfig,
    truth: Vec<TruePose>,
    dir: PathBuf,
    original: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let stand = StandConfig::default().at_resolution(1280, 720);
        let dir = tempfile::tempdir().unwrap().keep();
        let original = dir.join("original.mp4");
        let truth = Drive {
            from: (1.0, 1.1),
            velocity_m_s: (0.25, 0.05),
            phi0_deg: 20.0,
            yaw_rate_deg_s: 10.0,
            frames: N,
        }
        .poses();
        render_video(
            &stand,
            &Scene::of(&stand),
            &truth,
            &|_, _| vec![],
            &original,
        );
        Fixture {
            stand,
            truth,
            dir,
            original,
        }
    })
}

/// Runs the ffmpeg CLI quietly; panics with its message when it fails.
fn ffmpeg(args: &[&str]) {
    let out = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .output()
        .expect("ffmpeg CLI");
    assert!(
        out.status.success(),
        "ffmpeg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn has_encoder(name: &str) -> bool {
    Command::new("ffmpeg")
        .args(["-hide_banner", "-encoders"])
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .split_whitespace()
                .any(|w| w == name)
        })
        .unwrap_or(false)
}

/// The stream's frame time stamps (s) as ffprobe reports them, in presentation order.
fn ffprobe_pts(path: &Path) -> Vec<f64> {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-show_entries"])
        .args(["frame=best_effort_timestamp_time", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.trim().trim_end_matches(',').parse().ok())
        .collect()
}

/// Re-encodes the original into `name` with the ffmpeg `codec` arguments.
fn reencode(name: &str, codec: &[&str]) -> PathBuf {
    let f = fixture();
    let out = f.dir.join(name);
    let mut args = vec!["-i", f.original.to_str().unwrap()];
    args.extend_from_slice(codec);
    args.push(out.to_str().unwrap());
    ffmpeg(&args);
    out
}

fn track_video(video: &Path) -> (Vec<PoseSample>, TrackReport) {
    let f = fixture();
    track(
        &FrameSource::Video(video.to_path_buf()),
        &f.stand.true_stand(&robot()),
        &TrackOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{}: {e:#}", video.display()))
}

/// RMS position (mm) and heading (deg) errors of `e`'s pairs.
fn rms(e: &TrajectoryErrors) -> (f64, f64) {
    (e.position_rms_mm().unwrap(), e.heading_rms_deg().unwrap())
}

/// The errors of `samples` against the true poses at their times (within half a frame):
/// a frame lost in damage would shift the decoded indices.
fn by_time(samples: &[PoseSample]) -> TrajectoryErrors {
    let mut e = TrajectoryErrors::default();
    e.add_by_time(samples, &timed(&fixture().truth), 0.5 / 30.0);
    e
}

#[test]
fn every_container_and_codec_decodes_and_tracks_like_the_original() {
    let f = fixture();
    let (s0, r0) = track_video(&f.original);
    assert_eq!((r0.frames, r0.measured), (N, N), "{r0:?}");
    assert_eq!(r0.time_source, "stream");
    let (p0, a0) = rms(&errors_against(&s0, &fixture().truth));
    eprintln!("MP4/H.264 original: {N} frames, P {p0:.4} mm, phi {a0:.4} deg RMS");
    let mjpeg = ["-c:v", "mjpeg", "-q:v", "2", "-pix_fmt", "yuvj420p"];
    let h264 = ["-c:v", "libx264", "-crf", "18", "-pix_fmt", "yuv420p"];
    let h265 = [
        "-c:v",
        "libx265",
        "-crf",
        "18",
        "-pix_fmt",
        "yuv420p",
        "-x265-params",
        "log-level=error",
    ];
    let mut cases: Vec<(&str, &str, Vec<&str>)> = vec![
        ("MKV/MJPEG", "mjpeg.mkv", mjpeg.to_vec()),
        ("AVI/MJPEG", "mjpeg.avi", mjpeg.to_vec()),
        ("MP4/H.264", "h264.mp4", h264.to_vec()),
        ("MOV/H.264", "h264.mov", h264.to_vec()),
        ("MKV/FFV1", "ffv1.mkv", vec!["-c:v", "ffv1"]),
        // RGB frames have no luma plane: converted to GRAY8 by swscale.
        (
            "MKV/FFV1 RGB",
            "ffv1_rgb.mkv",
            vec!["-c:v", "ffv1", "-pix_fmt", "bgr0"],
        ),
    ];
    if has_encoder("libx265") {
        cases.push(("MKV/H.265", "h265.mkv", h265.to_vec()));
    } else {
        eprintln!("skipping MKV/H.265: the ffmpeg CLI has no libx265 encoder");
    }
    for (label, name, codec) in cases {
        let video = reencode(name, &codec);
        // The reader alone: every frame, with the stream's time stamps.
        let mut r = VideoReader::open(&video).unwrap();
        assert_eq!(r.size(), (1280, 720), "{label}");
        let fps = r.nominal_fps().unwrap();
        assert!((fps - 30.0).abs() < 0.01, "{label}: nominal fps {fps}");
        let mut decoded = 0;
        let mut first = None;
        while let Some(info) = r.next_frame().unwrap() {
            assert_eq!(info.index, decoded, "{label}");
            assert!(!info.damaged, "{label}: frame {decoded} flagged damaged");
            let t = info.pts_s.expect("time stamp");
            let t0 = *first.get_or_insert(t);
            assert!(
                (t - t0 - decoded as f64 / 30.0).abs() < 1e-3,
                "{label}: frame {decoded} at {t} s"
            );
            let y = r.luma();
            assert_eq!((y.width, y.height), (1280, 720));
            decoded += 1;
        }
        assert_eq!(decoded, N, "{label}: decoded frames");
        assert_eq!(r.decode_errors(), 0, "{label}");
        // Tracking: every frame, within 2x of the original's errors.
        let (s, rep) = track_video(&video);
        let (p, a) = rms(&errors_against(&s, &fixture().truth));
        eprintln!(
            "{label}: {} frames decoded, {} measured, P {p:.4} mm, phi {a:.4} deg RMS",
            rep.frames, rep.measured
        );
        figure(
            "accuracy",
            &format!("P / phi, the same run re-encoded as {label}"),
            "1280 x 720, 12 frames, against the MP4/H.264 original",
            &format!(
                "{} of {N} frames decoded and measured; P {p:.3} mm, phi {a:.3} deg RMS (original {p0:.3} / {a0:.3})",
                rep.measured
            ),
        );
        assert_eq!((rep.frames, rep.measured), (N, N), "{label}: {rep:?}");
        assert_eq!((rep.dropped_frames, rep.decode_errors), (0, 0), "{label}");
        assert!(
            p <= 2.0 * p0.max(0.01) && a <= 2.0 * a0.max(0.005),
            "{label}: P {p} mm, phi {a} deg against the original's {p0} mm, {a0} deg"
        );
        for (k, smp) in s.iter().enumerate() {
            assert!(
                (smp.time_s - k as f64 / 30.0).abs() < 1e-3,
                "{label}: {smp:?}"
            );
        }
    }
}

#[test]
fn time_s_is_the_streams_time_stamps_and_dropped_frames_are_counted() {
    let f = fixture();
    // Frames 3, 4 and 8 dropped, every other frame 4 ms late; the time stamps kept (VFR).
    let video = reencode(
        "vfr.mkv",
        &[
            "-vf",
            "select='not(eq(n,3)+eq(n,4)+eq(n,8))',setpts='PTS+0.004*mod(N,2)/TB'",
            "-fps_mode",
            "passthrough",
            "-enc_time_base",
            "1:1000",
            "-c:v",
            "ffv1",
        ],
    );
    let kept: Vec<usize> = (0..N).filter(|k| ![3, 4, 8].contains(k)).collect();
    let pts = ffprobe_pts(&video);
    assert_eq!(pts.len(), kept.len(), "ffprobe: {pts:?}");
    let (samples, rep) = track_video(&video);
    assert_eq!(rep.frames, kept.len());
    assert_eq!(rep.measured, kept.len(), "{rep:?}");
    assert_eq!(rep.time_source, "stream");
    let mut worst: f64 = 0.0;
    for s in &samples {
        let k = s.frame as usize;
        worst = worst.max((s.time_s - (pts[k] - pts[0])).abs());
    }
    eprintln!(
        "VFR MKV: {} frames, time_s against ffprobe's PTS: worst {:.6} ms; dropped {}, time gaps {:?}",
        rep.frames,
        worst * 1e3,
        rep.dropped_frames,
        rep.time_gaps
    );
    figure(
        "accuracy",
        "time_s against the stream's time stamps (ffprobe)",
        "MKV/FFV1, frames 3, 4 and 8 dropped, every other frame 4 ms late",
        &format!(
            "worst {:.3} ms; dropped_frames {}, {} time gaps",
            worst * 1e3,
            rep.dropped_frames,
            rep.time_gaps.len()
        ),
    );
    assert!(worst < 1e-3, "time_s off the stream's PTS by {worst} s");
    assert_eq!(rep.dropped_frames, 3);
    assert_eq!(rep.time_gaps.len(), 2, "{:?}", rep.time_gaps);
    let want = [
        [2.0 / 30.0, 5.0 / 30.0 + 0.004],
        [7.0 / 30.0 + 0.004, 9.0 / 30.0],
    ];
    for (g, w) in rep.time_gaps.iter().zip(want) {
        assert!(
            (g[0] - w[0]).abs() < 1e-3 && (g[1] - w[1]).abs() < 1e-3,
            "gap {g:?}, expected {w:?}"
        );
    }
    // The poses are those of the frames that were kept.
    let kept_truth: Vec<TruePose> = kept.iter().map(|&k| f.truth[k]).collect();
    let (p, a) = rms(&errors_against(&samples, &kept_truth));
    eprintln!("VFR MKV: P {p:.4} mm, phi {a:.4} deg RMS against the kept frames' poses");
    assert!(p < 1.0 && a < 0.1);

    // The binary: run.json and run.csv say the same, with a warning on stderr.
    let out = f.dir.join("vfr");
    let (cam, ground) = write_truth(&f.stand, &f.dir);
    let csv = out.join("run.csv");
    let json = out.join("run.json");
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        cam.to_str().unwrap(),
        "--ground",
        ground.to_str().unwrap(),
        "--robot",
        "data/robot.toml",
        "--out",
        csv.to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
        video.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("3 frames dropped"), "stderr: {err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(j["dropped_frames"], 3);
    assert_eq!(j["time_gaps"].as_array().unwrap().len(), 2);
    assert_eq!(j["decode_errors"], 0);
    let text = std::fs::read_to_string(&csv).unwrap();
    for (k, line) in text.lines().skip(1).enumerate() {
        let t: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!((t - (pts[k] - pts[0])).abs() < 1e-3, "run.csv line {line}");
    }
}

/// Overwrites `len` bytes at `pos` of `path` with a fixed pattern.
fn damage(path: &Path, pos: usize, len: usize) {
    let mut bytes = std::fs::read(path).unwrap();
    for (i, b) in bytes[pos..pos + len].iter_mut().enumerate() {
        *b = (i as u8).wrapping_mul(37) ^ 0x5a;
    }
    std::fs::write(path, bytes).unwrap();
}

/// Byte position and size of the video packets (in file order) as ffprobe reports them.
fn packets(path: &Path) -> Vec<(usize, usize)> {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-show_entries"])
        .args(["packet=pos,size", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            // ffprobe prints the fields in its own order: size, then pos.
            let mut it = l.split(',');
            let size = it.next()?.trim().parse().ok()?;
            let pos = it.next()?.trim().parse().ok()?;
            Some((pos, size))
        })
        .collect()
}

#[test]
fn corrupt_packets_are_counted_and_their_frames_not_measured() {
    let f = fixture();
    // H.264 with a key frame every 4 frames and no B-frames; packet 5 (a P frame) damaged
    // in its second half: frames 5 to 7 depend on it, frame 8 is a key frame again.
    let video = reencode(
        "corrupt.mkv",
        &[
            "-c:v",
            "libx264",
            "-crf",
            "18",
            "-pix_fmt",
            "yuv420p",
            "-g",
            "4",
            "-keyint_min",
            "4",
            "-sc_threshold",
            "0",
            "-bf",
            "0",
        ],
    );
    let pk = packets(&video);
    assert_eq!(pk.len(), N);
    let (pos, size) = pk[5];
    damage(&video, pos + size / 2, (size / 3).clamp(8, 4000));
    let (samples, rep) = track_video(&video);
    eprintln!(
        "corrupt H.264 MKV: {} frames decoded, {} measured, {} decode errors, damaged frames {:?}, gaps {:?}",
        rep.frames, rep.measured, rep.decode_errors, rep.damaged_frames, rep.gaps
    );
    assert!(rep.decode_errors > 0, "{rep:?}");
    assert!(!rep.damaged_frames.is_empty(), "{rep:?}");
    for s in &samples {
        assert!(
            !rep.damaged_frames.contains(&s.frame),
            "damaged frame {} measured",
            s.frame
        );
    }
    // The frames before the damage and after the next key frame are measured.
    for k in [0u64, 1, 2, 3, 4, 8, 9, 10, 11] {
        assert!(
            samples.iter().any(|s| s.frame == k) || rep.frames < N,
            "frame {k} not measured: {rep:?}"
        );
    }
    // Frames are matched to the truth by their time stamps (a frame lost in the damage
    // would shift the decoded indices).
    let (p, a) = rms(&by_time(&samples));
    eprintln!("corrupt H.264 MKV: P {p:.4} mm, phi {a:.4} deg RMS over the measured frames");
    assert!(p < 1.0 && a < 0.1, "P {p} mm, phi {a} deg");

    // An AVI of MJPEG frames with one frame's entropy-coded data overwritten: no panic,
    // the error counted, every other frame measured.
    let avi = reencode(
        "corrupt.avi",
        &["-c:v", "mjpeg", "-q:v", "2", "-pix_fmt", "yuvj420p"],
    );
    let pk = packets(&avi);
    let (pos, size) = pk[6];
    damage(&avi, pos + size / 3, size / 2);
    let (samples, rep) = track_video(&avi);
    eprintln!(
        "corrupt MJPEG AVI: {} frames decoded, {} measured, {} decode errors, damaged frames {:?}",
        rep.frames, rep.measured, rep.decode_errors, rep.damaged_frames
    );
    for s in &samples {
        assert!(!rep.damaged_frames.contains(&s.frame));
    }
    // The broken frame fails to decode in libjpeg-turbo: one error, the frame kept in the
    // count (its packet was read) and listed damaged, never measured; no time gap.
    assert!(rep.decode_errors > 0, "{rep:?}");
    assert_eq!(
        (rep.frames, rep.measured, rep.dropped_frames),
        (N, N - 1, 0),
        "{rep:?}"
    );
    assert_eq!(rep.damaged_frames, vec![6], "{rep:?}");
    let (p, a) = rms(&by_time(&samples));
    eprintln!("corrupt MJPEG AVI: P {p:.4} mm, phi {a:.4} deg RMS over the measured frames");
    assert!(p < 1.0 && a < 0.1, "P {p} mm, phi {a} deg");

    // The binary: exit 0, the counts in run.json.
    let (cam, ground) = write_truth(&f.stand, &f.dir);
    let json = f.dir.join("corrupt.json");
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        cam.to_str().unwrap(),
        "--ground",
        ground.to_str().unwrap(),
        "--robot",
        "data/robot.toml",
        "--out",
        f.dir.join("corrupt.csv").to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
        video.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(j["decode_errors"].as_u64().unwrap() > 0, "{j}");
    assert!(!j["damaged_frames"].as_array().unwrap().is_empty(), "{j}");
    assert!(err.contains("damaged"), "stderr: {err}");
}
