//! The live path without a camera: a recording read through the same code at its own
//! frame rate (`track --realtime`). Rows appear in `<out>.partial` while the run goes on,
//! Ctrl-C ends it cleanly with a complete run.csv and report, and a camera that is not
//! there is one clear line.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod small_stand;
    pub mod stand;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::figure::figure;
use common::small_stand::{run_video, stand_folder};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Frames of the recording (30 fps: 2 s).
const FRAMES: usize = 60;

struct Fixture {
    dir: PathBuf,
    video: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let (stand, dir) = stand_folder();
        let video = run_video(&stand, &dir, "run.mp4", 5.0, FRAMES);
        Fixture { dir, video }
    })
}

fn track_args(out: &Path) -> Vec<String> {
    let f = fixture();
    let p = |n: &str| f.dir.join(n).to_string_lossy().into_owned();
    vec![
        "track".into(),
        "--camera".into(),
        p("camera.yaml"),
        "--ground".into(),
        p("ground.yaml"),
        "--robot".into(),
        p("robot.toml"),
        "--out".into(),
        out.to_string_lossy().into_owned(),
        "--report".into(),
        out.with_extension("json").to_string_lossy().into_owned(),
        "--realtime".into(),
        f.video.to_string_lossy().into_owned(),
    ]
}

fn data_rows(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

/// Starts omnitrack with `args` (a live run writing `partial`) and waits until the
/// partial file holds `rows` data rows or 30 s have passed.
fn start_live(args: &[String], partial: &Path, rows: usize) -> std::process::Child {
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while data_rows(partial) < rows && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child
}

#[test]
fn a_live_run_shows_its_rows_as_it_goes_and_ends_cleanly_on_ctrl_c() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run.csv");
    let partial = d.path().join("run.csv.partial");
    let mut child = start_live(&track_args(&out), &partial, 10);
    let seen = data_rows(&partial);
    assert!(seen >= 10, "only {seen} live rows after 30 s");
    assert!(!out.exists(), "run.csv written before the run ended");
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.contains("stopping"), "{err}");
    let rows = data_rows(&out);
    figure(
        "Live input",
        "rows when Ctrl-C came / in run.csv (of 60 frames, 2 s at 30 fps)",
        "track --realtime, 960x540 H.264",
        &format!("{seen} / {rows}"),
    );
    assert!(
        rows >= seen && rows < FRAMES,
        "{rows} rows ({seen} seen live)"
    );
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(rep["interrupted"], true, "{rep}");
    assert!(
        rep["stopped_early"].is_null(),
        "an interrupted run is not a truncated one: {rep}"
    );
    assert_eq!(rep["measured"].as_u64(), Some(rows as u64), "{rep}");
    assert!(!partial.exists(), "the live rows' file is left behind");
    let names: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with(".omnitrack-")),
        "{names:?}"
    );
}

#[test]
fn realtime_reading_follows_the_time_stamps() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run.csv");
    let args = track_args(&out);
    let run = |args: &[String]| {
        let t0 = std::time::Instant::now();
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = omnitrack(&argv);
        assert_eq!(code, 0, "{err}");
        assert_eq!(data_rows(&out), FRAMES);
        t0.elapsed().as_secs_f64()
    };
    // The same run unpaced, just before: what reading and tracking take on this machine.
    let unpaced: Vec<String> = args
        .iter()
        .filter(|a| *a != "--realtime")
        .cloned()
        .collect();
    let unpaced_s = run(&unpaced);
    let wall_s = run(&args);
    // The last frame's time stamp is 59/30 s after the first: not handed on earlier.
    let span_s = (FRAMES - 1) as f64 / 30.0;
    figure(
        "Live input",
        "wall time of a paced 60-frame recording (s)",
        "track --realtime; time stamps span 1.967 s",
        &format!("{wall_s:.2} (unpaced {unpaced_s:.2})"),
    );
    assert!(wall_s >= span_s, "{wall_s} s for {span_s} s of video");
    // Pacing overlaps the tracking: at most the span on top of the unpaced run (waiting
    // twice, or from the wrong start, would add a second span).
    assert!(
        wall_s < unpaced_s + 1.5 * span_s,
        "{wall_s} s paced, {unpaced_s} s unpaced, for {span_s} s of video"
    );
}

#[test]
fn a_camera_that_is_not_there_is_one_line() {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| f.dir.join(n).to_string_lossy().into_owned();
    let out = d.path().join("live.csv");
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        &p("camera.yaml"),
        "--ground",
        &p("ground.yaml"),
        "--robot",
        &p("robot.toml"),
        "--out",
        out.to_str().unwrap(),
        "--device",
        "/dev/video-none",
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/dev/video-none"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_libavdevice_input_is_tracked_like_the_file() {
    // libavdevice's lavfi input reading the recording through a `movie` source: the
    // --device code path (libavdevice, options, the driver's time stamps) without a camera.
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| f.dir.join(n).to_string_lossy().into_owned();
    let run = |out: &Path, source: &[&str]| {
        let mut args = vec![
            "track".to_string(),
            "--camera".into(),
            p("camera.yaml"),
            "--ground".into(),
            p("ground.yaml"),
            "--robot".into(),
            p("robot.toml"),
            "--out".into(),
            out.to_string_lossy().into_owned(),
        ];
        args.extend(source.iter().map(|s| s.to_string()));
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = omnitrack(&argv);
        assert_eq!(code, 0, "{source:?}: {err}");
        omnitrack::model::trajectory::read_run_csv(out).unwrap()
    };
    let movie = format!("movie={}", f.video.display());
    let live = run(
        &d.path().join("live.csv"),
        &["--device", &movie, "--device-format", "lavfi"],
    );
    let file = run(&d.path().join("file.csv"), &[f.video.to_str().unwrap()]);
    assert_eq!(live.len(), FRAMES);
    assert_eq!(live.len(), file.len());
    for (a, b) in live.iter().zip(&file) {
        assert_eq!(a.frame, b.frame);
        assert!((a.time_s - b.time_s).abs() < 1e-6, "{a:?} {b:?}");
        assert!((a.x_p - b.x_p).abs() < 1e-9 && (a.y_p - b.y_p).abs() < 1e-9);
        assert!((a.phi_deg - b.phi_deg).abs() < 1e-9, "{a:?} {b:?}");
    }
}

#[test]
fn live_rows_are_corrected_for_the_rolling_shutter_like_run_csv() {
    // With a read-out time, each live row waits for its next frame and is corrected as
    // run.csv's row will be: the rows seen while the run goes on are run.csv's rows.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run.csv");
    let partial = d.path().join("run.csv.partial");
    let mut args = track_args(&out);
    args.extend(["--readout-s".to_string(), "0.03".to_string()]);
    let mut child = start_live(&args, &partial, 20);
    let mut text = std::fs::read_to_string(&partial).unwrap_or_default();
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    // The snapshot may end inside a row being written.
    text.truncate(text.rfind('\n').map_or(0, |i| i + 1));
    let snapshot = d.path().join("snapshot.csv");
    std::fs::write(&snapshot, &text).unwrap();
    let live = omnitrack::model::trajectory::read_run_csv(&snapshot).unwrap();
    let run = omnitrack::model::trajectory::read_run_csv(&out).unwrap();
    assert!(
        live.len() >= 20 && live.len() <= run.len(),
        "{} / {}",
        live.len(),
        run.len()
    );
    let mut worst_mm = 0.0f64;
    let mut shift_ms = 0.0f64;
    for (a, b) in live.iter().zip(&run) {
        assert_eq!(a.frame, b.frame);
        assert!((a.time_s - b.time_s).abs() < 1e-9, "{a:?} {b:?}");
        assert!((a.phi_deg - b.phi_deg).abs() < 1e-9, "{a:?} {b:?}");
        worst_mm = worst_mm.max(1000.0 * (a.x_p - b.x_p).hypot(a.y_p - b.y_p));
        shift_ms = shift_ms.max(1000.0 * (a.time_s - a.frame as f64 / 30.0));
    }
    figure(
        "Live input",
        "live rows against run.csv's, with --readout-s 0.03 (largest difference)",
        "track --realtime, 960x540 H.264",
        &format!(
            "{} rows: {worst_mm:.1e} mm; time_s up to {shift_ms:.1} ms after the stamp in both",
            live.len()
        ),
    );
    assert!(worst_mm < 1e-6, "{worst_mm}");
    // The rows are corrected: time_s is the marker's read-out, after the stamp.
    assert!(shift_ms > 5.0, "{shift_ms}");
}
