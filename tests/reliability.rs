//! No stale cache, no damaged run entering the tables unannounced, no misleading message,
//! no leftovers: `stats`/`process` and `track` on rendered run videos, driving the binary.
//!
//! The videos: the simulated stand at 960 x 540, 40 frames at 30 fps, P moving at
//! 0.25 m/s; one run turning at 20 deg/s (78.4 deg/m), one not turning at all, so a
//! trajectory reused for the wrong video shows in the drift at once.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod refusal;
    pub mod render;
    pub mod small_stand;
    pub mod stand;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::figure::figure;
use common::refusal::{refused, snapshot, temporaries};
use common::small_stand::{drive, render_drive, run_video, stand_folder};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FRAMES: usize = 40;
const TURN_DEG_S: f64 = 20.0;

struct Fixture {
    dir: PathBuf,
    turning: PathBuf,
    straight: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let (stand, dir) = stand_folder();
        let turning = run_video(&stand, &dir, "turning.mp4", TURN_DEG_S, FRAMES);
        let straight = run_video(&stand, &dir, "straight.mp4", 0.0, FRAMES);
        Fixture {
            dir,
            turning,
            straight,
        }
    })
}

/// A fresh folder with the stand's camera, ground and robot files, the `videos` copied in
/// under the given names, and a manifest of one group of them.
fn workdir(videos: &[(&str, &Path)]) -> tempfile::TempDir {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    for n in ["camera.yaml", "ground.yaml", "robot.toml"] {
        std::fs::copy(f.dir.join(n), d.path().join(n)).unwrap();
    }
    write_manifest(d.path(), "runs.toml", videos);
    d
}

/// Makes the MP4 `path` a file of its own with the same frames: appends an MP4 `free`
/// box naming it (demuxers skip it). Byte-identical runs would be one run used once.
fn make_distinct(path: &Path) {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.ends_with(".mp4"),
        "{name}: only MP4 copies can be told apart"
    );
    let mut bytes = std::fs::read(path).unwrap();
    bytes.extend(((8 + name.len()) as u32).to_be_bytes());
    bytes.extend(b"free");
    bytes.extend(name.as_bytes());
    std::fs::write(path, bytes).unwrap();
}

/// Copies the videos into `dir` and writes a manifest `name` of one group of them. A
/// video given again is made another file with the same frames ([`make_distinct`]).
fn write_manifest(dir: &Path, name: &str, videos: &[(&str, &Path)]) {
    let mut runs = Vec::new();
    for (k, (n, src)) in videos.iter().enumerate() {
        let dst = dir.join(n);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::copy(src, &dst).unwrap();
        if videos[..k].iter().any(|(_, s)| s == src) {
            make_distinct(&dst);
        }
        runs.push(format!("\"{n}\""));
    }
    let camera = if dir.join("camera.yaml").exists() {
        "camera.yaml"
    } else {
        "../camera.yaml"
    };
    let files = |f: &str| camera.replace("camera.yaml", f);
    std::fs::write(
        dir.join(name),
        format!(
            "[defaults]\ncamera = \"{}\"\nground = \"{}\"\nrobot = \"{}\"\n\n[[group]]\ntrajectory_angle_deg = 11.31\ncorrection = false\nruns = [{}]\n",
            files("camera.yaml"),
            files("ground.yaml"),
            files("robot.toml"),
            runs.join(", ")
        ),
    )
    .unwrap();
}

/// `omnitrack stats` on `manifest` with --trim 0, writing table.md and table.json beside
/// it: (exit code, stderr, the JSON's per-run drift rates by run name).
fn stats(manifest: &Path, extra: &[&str]) -> (i32, String, Vec<(String, f64)>) {
    let dir = manifest.parent().unwrap();
    let json = dir.join("table.json");
    let _ = std::fs::remove_file(&json);
    let mut args = vec![
        "stats",
        "--runs",
        manifest.to_str().unwrap(),
        "--trim",
        "0",
        "--out",
    ];
    let out = dir.join("table.md");
    args.push(out.to_str().unwrap());
    args.extend(["--json", json.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let (code, _, err) = omnitrack(&args);
    let drifts = match std::fs::read_to_string(&json) {
        Ok(text) => {
            let j: serde_json::Value = serde_json::from_str(&text).unwrap();
            j["groups"][0]["per_run"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| {
                    (
                        r["run"].as_str().unwrap().to_string(),
                        r["drift_deg_per_m"].as_f64().unwrap(),
                    )
                })
                .collect()
        }
        Err(_) => Vec::new(),
    };
    (code, err, drifts)
}

fn drift_of(drifts: &[(String, f64)], run: &str) -> f64 {
    drifts
        .iter()
        .find(|(n, _)| n.ends_with(run))
        .unwrap_or_else(|| panic!("{run} not in {drifts:?}"))
        .1
}

/// Sets a file's modification time `age_s` into the past (as `cp -p` from a camera's card
/// would leave it).
fn make_old(p: &Path, age_s: u64) {
    let t = std::time::SystemTime::now() - std::time::Duration::from_secs(age_s);
    std::fs::File::options()
        .write(true)
        .open(p)
        .unwrap()
        .set_modified(t)
        .unwrap();
}

#[test]
fn a_cached_trajectory_is_reused_only_for_the_same_video_and_files() {
    let f = fixture();
    let w = workdir(&[
        ("a.mp4", &f.turning),
        ("b.mp4", &f.straight),
        ("c.mp4", &f.straight),
    ]);
    let m = w.path().join("runs.toml");
    let (code, err, d1) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    let turning = drift_of(&d1, "a.mp4");
    let straight = drift_of(&d1, "b.mp4");
    figure(
        "Reliability",
        "drift of the rendered runs (deg/m)",
        "turning 20 deg/s at 0.25 m/s / straight",
        &format!("{turning:.2} / {straight:.4}"),
    );
    assert!(
        (turning - 78.4).abs() < 4.0,
        "turning run: {turning} deg/m (true 78.4)"
    );
    assert!(straight.abs() < 0.5, "straight run: {straight} deg/m");
    // Another video under a.mp4's name, older than the cached trajectory.
    let a = w.path().join("a.mp4");
    std::fs::copy(&f.straight, &a).unwrap();
    make_distinct(&a);
    make_old(&a, 86_400);
    let (code, err, d2) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(
        drift_of(&d2, "a.mp4").abs() < 0.5,
        "the old trajectory was reused for a new video: {d2:?}"
    );
    // A changed robot file (another marker height) invalidates every trajectory.
    let robot = w.path().join("robot.toml");
    let text = std::fs::read_to_string(&robot).unwrap();
    std::fs::write(&robot, format!("{text}\n# edited\n")).unwrap();
    make_old(&robot, 86_400);
    let rec = w.path().join("tracks/b.track.json");
    let before = std::fs::read_to_string(&rec).unwrap();
    let (code, err, _) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    let after = std::fs::read_to_string(&rec).unwrap();
    assert_ne!(
        before, after,
        "b.mp4 not tracked again after robot.toml changed"
    );
    assert!(after.contains("robot_sha256"), "{after}");
    // A second manifest in the same folder (same tracks/ folder) with the same video names
    // for other videos: its own runs, not the first manifest's.
    let sub = w.path().join("other");
    std::fs::create_dir_all(&sub).unwrap();
    write_manifest(
        &sub,
        "runs.toml",
        &[
            ("a.mp4", &f.turning),
            ("b.mp4", &f.turning),
            ("c.mp4", &f.turning),
        ],
    );
    let tracks = w.path().join("tracks");
    let (code, err, d3) = stats(
        &sub.join("runs.toml"),
        &["--tracks", tracks.to_str().unwrap()],
    );
    assert_eq!(code, 0, "{err}");
    for r in ["a.mp4", "b.mp4", "c.mp4"] {
        let d = drift_of(&d3, r);
        assert!((d - turning).abs() < 1e-9, "{r}: {d} against {turning}");
    }
}

#[test]
fn a_damaged_run_is_named_in_the_summary_and_refused_under_strict() {
    let f = fixture();
    let w = workdir(&[("b.mp4", &f.straight), ("c.mp4", &f.straight)]);
    // A truncated MKV: the container states 1.333 s (no frame count), the file holds the
    // first 17 frames.
    let full = w.path().join("full.mkv");
    let st = std::process::Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y", "-i"])
        .arg(&f.turning)
        .args(["-c", "copy"])
        .arg(&full)
        .status()
        .unwrap();
    assert!(st.success());
    let bytes = std::fs::read(&full).unwrap();
    let cut = w.path().join("cut-source.mkv");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    write_manifest(
        w.path(),
        "runs.toml",
        &[
            ("cut.mkv", &cut),
            ("b.mp4", &f.straight),
            ("c.mp4", &f.straight),
        ],
    );
    let m = w.path().join("runs.toml");
    let (code, err, drifts) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(drifts.len(), 3, "{drifts:?}: {err}");
    let warning = err
        .lines()
        .find(|l| l.contains("cut.mkv") && l.contains("reading problems"))
        .unwrap_or_else(|| panic!("no warning naming cut.mkv: {err}"));
    assert!(warning.contains("of 1.333 s announced"), "{warning}");
    let json = std::fs::read_to_string(w.path().join("table.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&json).unwrap();
    let cut = j["groups"][0]["per_run"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["run"].as_str().unwrap().ends_with("cut.mkv"))
        .unwrap();
    let problems = cut["reading_problems"].as_array().unwrap();
    assert!(
        problems
            .iter()
            .any(|p| p.as_str().unwrap().contains("announced")),
        "{cut}"
    );
    // The second time the trajectory comes from the cache: the problem is still reported,
    // in the warnings and in the per-run table.
    let out = w.path().join("table.md");
    let (code, stdout, err) = omnitrack(&[
        "stats",
        "--runs",
        m.to_str().unwrap(),
        "--trim",
        "0",
        "--per-run",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("cut.mkv") && err.contains("reading problems"),
        "{err}"
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with('|') && l.contains("cut.mkv"))
        .unwrap_or_else(|| panic!("no per-run row of cut.mkv: {stdout}"));
    assert!(row.contains("of 1.333 s announced"), "{row}");
    assert!(
        stdout
            .lines()
            .filter(|l| l.starts_with('|') && (l.contains("b.mp4") || l.contains("c.mp4")))
            .all(|l| l.ends_with("| none |")),
        "{stdout}"
    );
    // --strict: exit 2 naming the run, and the earlier tables are left as they were.
    let md = std::fs::read(w.path().join("table.md")).unwrap();
    let (code, err, _) = stats(&m, &["--strict"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("--strict") && err.contains("cut.mkv"),
        "{err}"
    );
    assert!(
        !w.path().join("table.json").exists(),
        "--json written under a refusal"
    );
    assert_eq!(std::fs::read(w.path().join("table.md")).unwrap(), md);
    // Tracked under --strict: the message says what it kept (the new caches, with their
    // records), and no table is written.
    let tracks = w.path().join("tracks");
    std::fs::remove_dir_all(&tracks).unwrap();
    let (code, err, _) = stats(&m, &["--strict"]);
    assert_eq!(code, 2, "{err}");
    let line = err.lines().last().unwrap();
    assert!(
        line.contains("--strict")
            && line.contains("cut.mkv")
            && line.contains("no table written; kept: the 3 trajectories tracked now")
            && line.contains(tracks.to_str().unwrap()),
        "{err}"
    );
    for n in ["cut", "b", "c"] {
        assert!(tracks.join(format!("{n}.csv")).is_file(), "{n}.csv");
        assert!(
            tracks.join(format!("{n}.track.json")).is_file(),
            "{n}.track.json"
        );
    }
    assert!(!w.path().join("table.json").exists());
    assert_eq!(std::fs::read(w.path().join("table.md")).unwrap(), md);
    assert_eq!(temporaries(w.path()), Vec::<PathBuf>::new());
}

#[test]
fn a_damaged_cache_is_tracked_again_with_a_warning() {
    let f = fixture();
    let w = workdir(&[
        ("a.mp4", &f.turning),
        ("b.mp4", &f.straight),
        ("c.mp4", &f.straight),
    ]);
    let m = w.path().join("runs.toml");
    let (code, err, d1) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    // a.csv cut to 60 % of its rows (as a full disk or a bad copy would leave it).
    let csv = w.path().join("tracks/a.csv");
    let full = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = full.lines().collect();
    let keep = 1 + (rows.len() - 1) * 6 / 10;
    std::fs::write(&csv, rows[..keep].join("\n") + "\n").unwrap();
    let (code, err, d2) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    let warning = err
        .lines()
        .find(|l| l.contains("damaged cache"))
        .unwrap_or_else(|| panic!("no warning of the damaged cache: {err}"));
    assert!(
        warning.starts_with("omnitrack: warning: ")
            && warning.contains(csv.to_str().unwrap())
            && warning.contains("bytes where its record says")
            && warning.contains("tracking")
            && warning.contains("a.mp4 again"),
        "{warning}"
    );
    assert_eq!(
        drift_of(&d2, "a.mp4"),
        drift_of(&d1, "a.mp4"),
        "the cut trajectory was used"
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), full);
    // One value edited, same length: damaged too. Then current again: no warning.
    std::fs::write(&csv, full.replacen(',', ";", 1)).unwrap();
    let (code, err, _) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("damaged cache") && err.contains("SHA-256"),
        "{err}"
    );
    let (code, err, d3) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("damaged"), "{err}");
    assert_eq!(d3, d1);
    // A trajectory the user put in the tracks folder (no record beside it): refused,
    // every file left as it was; --force replaces it.
    let c = w.path().join("tracks/c.csv");
    let mine = full.replace("frame,", "frame ,");
    std::fs::write(&c, &mine).unwrap();
    std::fs::remove_file(w.path().join("tracks/c.track.json")).unwrap();
    let s = |p: &str| w.path().join(p).to_string_lossy().into_owned();
    let args = [
        "stats".to_string(),
        "--runs".into(),
        s("runs.toml"),
        "--trim".into(),
        "0".into(),
        "--out".into(),
        s("table.md"),
    ];
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        w.path(),
        &argv,
        &[c.to_str().unwrap(), "omnitrack did not write it", "--force"],
    );
    let (code, err, d4) = stats(&m, &["--force"]);
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read_to_string(&c).unwrap(), mine);
    assert!(w.path().join("tracks/c.track.json").is_file());
    assert_eq!(d4, d1);
}

#[test]
fn a_failed_process_renames_no_output_and_keeps_the_caches_its_workers_wrote() {
    let f = fixture();
    // Two runs: tracked in parallel, then too few for a group at --trim 1: the command
    // fails after the tracking.
    let w = workdir(&[("a.mp4", &f.turning), ("b.mp4", &f.straight)]);
    let res = w.path().join("res");
    std::fs::create_dir(&res).unwrap();
    std::fs::write(res.join("table4.md"), b"an earlier table").unwrap();
    let (code, _, err) = omnitrack(&[
        "process",
        "--runs",
        w.path().join("runs.toml").to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no group has enough usable runs"), "{err}");
    let files: Vec<String> = snapshot(&res)
        .keys()
        .map(|p| p.strip_prefix(&res).unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        files,
        [
            "table4.md",
            "tracks/a.csv",
            "tracks/a.track.json",
            "tracks/b.csv",
            "tracks/b.track.json"
        ],
        "no table or plot renamed into place, the caches kept"
    );
    assert_eq!(
        std::fs::read(res.join("table4.md")).unwrap(),
        b"an earlier table"
    );
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("tracks/a.track.json")).unwrap())
            .unwrap();
    assert_eq!(
        rec["trajectory"]["bytes"].as_u64(),
        Some(std::fs::metadata(res.join("tracks/a.csv")).unwrap().len())
    );
}

#[cfg(unix)]
#[test]
fn readout_write_through_a_link_updates_its_target() {
    use std::os::unix::fs::MetadataExt;
    let f = fixture();
    let w = workdir(&[]);
    let d = w.path();
    std::fs::rename(d.join("camera.yaml"), d.join("cam_target.yaml")).unwrap();
    std::os::unix::fs::symlink("cam_target.yaml", d.join("cam_link.yaml")).unwrap();
    let inode = std::fs::metadata(d.join("cam_target.yaml")).unwrap().ino();
    // The straight run and the same run back (what `readout` needs), outside the folder.
    let back_dir = tempfile::tempdir().unwrap();
    let stand = omnitrack::sim::stand::StandConfig::default().at_resolution(960, 540);
    let back = render_drive(
        &stand,
        &back_dir.path().join("back.mp4"),
        &drive(0.0, FRAMES).back(),
    );
    let before = snapshot(d);
    let (code, stdout, err) = omnitrack(&[
        "readout",
        "--camera",
        d.join("cam_link.yaml").to_str().unwrap(),
        "--ground",
        d.join("ground.yaml").to_str().unwrap(),
        "--robot",
        d.join("robot.toml").to_str().unwrap(),
        "--write",
        f.straight.to_str().unwrap(),
        back.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("wrote readout_s"), "{stdout}");
    let link = std::fs::symlink_metadata(d.join("cam_link.yaml")).unwrap();
    assert!(link.file_type().is_symlink(), "the link became a file");
    assert_ne!(
        std::fs::metadata(d.join("cam_target.yaml")).unwrap().ino(),
        inode,
        "the target was not rewritten"
    );
    let cam = omnitrack::model::camera::Camera::load(&d.join("cam_target.yaml")).unwrap();
    let written: f64 = stdout
        .split("wrote readout_s = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(
        (cam.readout_s - written).abs() < 1e-5,
        "{} {stdout}",
        cam.readout_s
    );
    // Nothing else changed or added.
    let after = snapshot(d);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>()
    );
    for (p, b) in &before {
        if !p.ends_with("cam_target.yaml") && !p.ends_with("cam_link.yaml") {
            assert_eq!(after.get(p), Some(b), "{}", p.display());
        }
    }
}

#[test]
fn a_marker_seen_but_never_measured_names_the_robot_file_and_why() {
    let f = fixture();
    let w = workdir(&[]);
    let robot = w.path().join("robot.toml");
    let text = std::fs::read_to_string(&robot).unwrap();
    let size_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("marker_size_m"))
        .unwrap();
    std::fs::write(&robot, text.replace(size_line, "marker_size_m = 0.12")).unwrap();
    let out = w.path().join("run.csv");
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        w.path().join("camera.yaml").to_str().unwrap(),
        "--ground",
        w.path().join("ground.yaml").to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        f.straight.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    let line = err.lines().last().unwrap();
    figure(
        "Reliability",
        "wrong marker size (120 mm for 150 mm)",
        "message",
        line,
    );
    for needle in [
        "never measured",
        "120.0 mm square",
        "robot.toml",
        "marker_size_m",
        "ground.yaml",
        "camera.yaml",
    ] {
        assert!(line.contains(needle), "`{needle}` not in: {line}");
    }
    // The side it measures on the marker's plane: the printed 150 mm.
    let side: f64 = line
        .split(" mm a side")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no side in: {line}"));
    assert!(
        (side - 150.0).abs() < 1.0,
        "measured side {side} mm: {line}"
    );
    assert!(!out.exists());
}

#[test]
fn a_frame_limit_the_user_set_is_not_a_truncation() {
    let f = fixture();
    let w = workdir(&[]);
    let out = w.path().join("run.csv");
    let (code, stdout, err) = omnitrack(&[
        "track",
        "--camera",
        w.path().join("camera.yaml").to_str().unwrap(),
        "--ground",
        w.path().join("ground.yaml").to_str().unwrap(),
        "--robot",
        w.path().join("robot.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--max-frames",
        "5",
        "--strict",
        f.straight.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("truncated"), "{err}");
    assert!(stdout.contains("5 of 5 frames"), "{stdout}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 6, "header + 5 rows");
}

#[test]
fn an_interrupted_command_leaves_no_temporary_file() {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("ds");
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
            .args(["simulate", "--resolution", "1280x720", "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Wait until it is writing (a temporary file exists), then interrupt it.
        // (Seen once is enough: the file may be renamed into place a moment later.)
        let t0 = std::time::Instant::now();
        let mut seen = false;
        while !seen && t0.elapsed().as_secs() < 60 {
            seen = out.exists() && !temporaries(&out).is_empty();
            if !seen {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        }
        assert!(seen, "no temporary file seen in 60 s");
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(child.id() as i32, signal) };
        let status = child.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(130), "signal {signal}: {err}");
        assert!(err.contains("interrupted"), "{err}");
        assert_eq!(temporaries(&out), Vec::<PathBuf>::new(), "signal {signal}");
    }
}

#[test]
fn force_never_tracks_over_a_run_of_the_manifest() {
    // tracks/c.csv is both a run of the manifest (a trajectory kept there) and where
    // tracking c.mp4 would write: refused even with --force, the run kept byte for byte.
    let f = fixture();
    let w = workdir(&[("a.mp4", &f.turning), ("c.mp4", &f.straight)]);
    let run = w.path().join("tracks/c.csv");
    std::fs::create_dir(w.path().join("tracks")).unwrap();
    let mine = b"frame,time_s,x_p,y_p,phi_deg,residual_mm\n0,0.0,1.0,1.0,0.0,0.1\n";
    std::fs::write(&run, mine).unwrap();
    let m = w.path().join("runs.toml");
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(
        &m,
        text.replace("\"c.mp4\"]", "\"c.mp4\", \"tracks/c.csv\"]"),
    )
    .unwrap();
    let (code, err, _) = stats(&m, &["--force"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(run.to_str().unwrap())
            && err.contains("where the trajectory of")
            && err.contains("c.mp4 goes, and also a run of the manifest"),
        "{err}"
    );
    assert_eq!(std::fs::read(&run).unwrap(), mine);
    assert!(!w.path().join("tracks/c.track.json").exists());
    assert!(!w.path().join("table.md").exists());
}

#[test]
fn a_video_that_cannot_be_tracked_fails_strict_and_is_named_in_the_table() {
    let f = fixture();
    let w = workdir(&[
        ("a.mp4", &f.turning),
        ("b.mp4", &f.straight),
        ("c.mp4", &f.straight),
    ]);
    // c.mp4 emptied (a recording that never started).
    let c = w.path().join("c.mp4");
    std::fs::write(&c, b"").unwrap();
    let m = w.path().join("runs.toml");
    let (code, err, _) = stats(&m, &["--strict"]);
    assert_eq!(code, 2, "{err}");
    let line = err.lines().last().unwrap();
    assert!(
        line.contains("--strict")
            && line.contains("c.mp4: tracking failed")
            && line.contains("no table written"),
        "{err}"
    );
    assert!(!w.path().join("table.md").exists());
    // Without --strict: the table of the two others, and its file says what is missing.
    let (code, err, drifts) = stats(&m, &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(drifts.len(), 2, "{drifts:?}");
    let md = std::fs::read_to_string(w.path().join("table.md")).unwrap();
    let note = md
        .lines()
        .find(|l| l.starts_with("- ") && l.contains("c.mp4"))
        .unwrap_or_else(|| panic!("no warning line for c.mp4 in the table's file:\n{md}"));
    assert!(
        note.contains("left out") && note.contains("tracking failed"),
        "{note}"
    );
}
