//! Messages that tell the truth and send the user the right way: damaged input to
//! `undistort` is announced (and refused under `--strict`), bad camera flags are named at
//! parse time, an unwritable output folder is named first, a damaged Motion-JPEG frame is
//! a decoding error (not a camera drop), an interrupted dataset is recognised by
//! `simulate --force`, and an interrupted live run says what it left. Each case drives
//! the binary: the exit code, the message naming the right file or flag, and the folder's
//! files before and after.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod refusal;
    pub mod render;
    pub mod small_stand;
    pub mod stand;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::refusal::{files_under, is_temporary, refused, snapshot, temporaries};
use common::small_stand::{run_video, stand_folder};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Frames of the stand's run video (30 fps).
const FRAMES: usize = 40;

/// The simulated stand at 960 x 540 (camera.yaml, ground.yaml, robot.toml) and a run
/// video of it (run.mp4, H.264, 40 frames at 30 fps).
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

/// `track` with the fixture's stand files, writing `out`, then `extra`.
fn track_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let f = fixture();
    let mut v: Vec<String> = ["track", "--camera"].map(String::from).to_vec();
    v.push(s(&f.dir.join("camera.yaml")));
    v.push("--ground".into());
    v.push(s(&f.dir.join("ground.yaml")));
    v.push("--robot".into());
    v.push(s(&f.dir.join("robot.toml")));
    v.push("--out".into());
    v.push(s(out));
    v.extend(extra.iter().map(|a| a.to_string()));
    v
}

/// A folder with the simulated stand's camera at 640 x 360 (c.yaml), its floor frame
/// (g.yaml) and the robot file.
fn workspace() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let stand = omnitrack::sim::stand::StandConfig::default().at_resolution(640, 360);
    let set = omnitrack::io::OutputSet::at_once();
    stand.camera().save(&set, &p.join("c.yaml")).unwrap();
    stand
        .true_floor_frame()
        .save(&set, &p.join("g.yaml"))
        .unwrap();
    std::fs::copy("data/robot.toml", p.join("robot.toml")).unwrap();
    d
}

fn ffmpeg(args: &[&str]) {
    let st = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .status()
        .expect("ffmpeg");
    assert!(st.success(), "ffmpeg {args:?}");
}

/// A 640 x 360 Motion-JPEG MKV of 30 test-pattern frames at 30 fps.
fn mjpeg_mkv(path: &Path) {
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=size=640x360:rate=30",
        "-frames:v",
        "30",
        "-c:v",
        "mjpeg",
        "-q:v",
        "3",
        "-pix_fmt",
        "yuvj420p",
        path.to_str().unwrap(),
    ]);
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn damaged_input_to_undistort_is_announced_and_refused_under_strict() {
    let w = workspace();
    let d = w.path();
    let video = d.join("v.mkv");
    mjpeg_mkv(&video);
    let good = d.join("good.jpg");
    ffmpeg(&["-i", &s(&video), "-frames:v", "1", "-q:v", "3", &s(&good)]);
    let jpeg = std::fs::read(&good).unwrap();
    std::fs::create_dir(d.join("in")).unwrap();
    // A JPEG cut in half, one with 200 bytes of its entropy-coded data overwritten (no
    // marker byte among them), and an MKV cut in half.
    std::fs::write(d.join("in/trunc.jpg"), &jpeg[..jpeg.len() / 2]).unwrap();
    let mut huff = jpeg.clone();
    let at = jpeg.len() / 3;
    for (i, b) in huff[at..at + 200].iter_mut().enumerate() {
        *b = ((i as u8).wrapping_mul(37) ^ 0x5a).min(0xfe);
    }
    std::fs::write(d.join("in/huff.jpg"), &huff).unwrap();
    let mkv = std::fs::read(&video).unwrap();
    std::fs::write(d.join("in/cut.mkv"), &mkv[..mkv.len() / 2]).unwrap();
    let und = |file: &str, extra: &[&str]| {
        let mut args = vec![
            "undistort".to_string(),
            "--camera".into(),
            s(&d.join("c.yaml")),
        ];
        args.extend(extra.iter().map(|a| a.to_string()));
        args.extend([
            "--out".into(),
            s(&d.join("ud")),
            s(&d.join("in").join(file)),
        ]);
        omnitrack(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    // The intact files: no warning.
    for f in [&good, &video] {
        let (code, _, err) = und(&s(f), &[]);
        assert_eq!(code, 0, "{err}");
        assert!(!err.contains("warning"), "{err}");
    }
    for (file, problem) in [
        ("trunc.jpg", "Premature end"),
        ("huff.jpg", "Corrupt JPEG data"),
        ("cut.mkv", "announced (truncated or corrupt)"),
    ] {
        // Without --strict: the copy is made, with one warning line naming the file.
        let (code, _, err) = und(file, &[]);
        assert_eq!(code, 0, "{file}: {err}");
        let warning: Vec<&str> = err.lines().filter(|l| l.contains("warning")).collect();
        assert_eq!(warning.len(), 1, "{file}: {err}");
        assert!(
            warning[0].contains(&s(&d.join("in").join(file))) && warning[0].contains(problem),
            "{file}: {err}"
        );
        // --strict: exit 2 naming the file and the problem, nothing written.
        std::fs::remove_dir_all(d.join("ud")).unwrap();
        refused(
            d,
            &[
                "undistort",
                "--camera",
                "c.yaml",
                "--strict",
                "--out",
                "ud/",
                &s(&d.join("in").join(file)),
            ],
            &[file, problem, "--strict"],
        );
        assert!(
            !d.join("ud").exists(),
            "{file}: --out created under --strict"
        );
    }
}

#[test]
fn bad_camera_flags_are_named_at_parse_time() {
    let w = workspace();
    let d = w.path();
    let base = [
        "track",
        "--camera",
        "c.yaml",
        "--ground",
        "g.yaml",
        "--robot",
        "robot.toml",
        "--out",
        "live.csv",
        "--device",
        "/dev/omnitrack-no-such-camera",
    ];
    for (flag, value, form) in [
        ("--video-size", "abc", "WIDTHxHEIGHT"),
        ("--video-size", "0x0", "each 1 to 16384"),
        ("--framerate", "nan", "above 0 and at most 10000"),
        ("--framerate", "-5", "above 0 and at most 10000"),
        ("--framerate", "0", "above 0 and at most 10000"),
    ] {
        let args = [&base[..], &[flag, value]].concat();
        let err = refused(d, &args, &[flag, value, form]);
        assert!(!err.contains("cannot open the camera"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn an_unwritable_output_folder_is_the_first_error() {
    let w = workspace();
    let d = w.path();
    for k in 1..=3 {
        std::fs::write(d.join(format!("r{k}.mp4")), b"a video stand-in").unwrap();
    }
    std::fs::write(
        d.join("runs.toml"),
        "[defaults]\ncamera = \"c.yaml\"\nground = \"g.yaml\"\nrobot = \"robot.toml\"\n\n[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [\"r1.mp4\", \"r2.mp4\", \"r3.mp4\"]\n",
    )
    .unwrap();
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path, m: u32| std::fs::set_permissions(p, std::fs::Permissions::from_mode(m));
    mode(d, 0o755).unwrap();
    mode(&ro, 0o555).unwrap();
    let before = snapshot(d);
    for out in [ro.clone(), ro.join("results")] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_omnitrack"));
        cmd.args([
            "process",
            "--runs",
            &s(&d.join("runs.toml")),
            "--out",
            &s(&out),
        ]);
        // SAFETY: geteuid(2) has no preconditions.
        if unsafe { libc::geteuid() } == 0 {
            // root writes anywhere: run as nobody, for whom the folder is read-only.
            std::os::unix::process::CommandExt::uid(&mut cmd, 65534);
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.contains("--out")
                && first.contains(&s(&out))
                && first.contains("cannot write into the folder")
                && first.contains("ermission denied"),
            "{err}"
        );
        assert!(!err.contains("no group has enough usable runs"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    mode(&ro, 0o755).unwrap();
    assert_eq!(snapshot(d), before);
    assert!(!ro.join("results").exists());
}

/// The position of the `n`-th (0-based) JPEG start-of-image marker followed by a marker.
fn nth_soi(b: &[u8], n: usize) -> usize {
    b.windows(3)
        .enumerate()
        .filter(|(_, w)| w[0] == 0xFF && w[1] == 0xD8 && w[2] == 0xFF)
        .nth(n)
        .unwrap()
        .0
}

#[test]
fn an_mjpeg_frame_without_its_start_marker_is_a_decoding_error_not_a_drop() {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    // A raw Motion-JPEG stream: the demuxer's parser splits it at start-of-image markers,
    // so frame 6 without its marker arrives inside frame 5's packet.
    let mjpeg = d.path().join("run.mjpeg");
    ffmpeg(&[
        "-i",
        &s(&f.video),
        "-c:v",
        "mjpeg",
        "-q:v",
        "2",
        "-pix_fmt",
        "yuvj420p",
        "-f",
        "mjpeg",
        &s(&mjpeg),
    ]);
    let mut bytes = std::fs::read(&mjpeg).unwrap();
    let at = nth_soi(&bytes, 6);
    bytes[at..at + 2].copy_from_slice(&[0, 0]);
    std::fs::write(&mjpeg, &bytes).unwrap();
    let out = d.path().join("run.csv");
    let json = d.path().join("run.json");
    let args = track_args(&out, &["--report", &s(&json), &s(&mjpeg)]);
    let (code, _, err) = omnitrack(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(j["frames"].as_u64(), Some(FRAMES as u64), "{j}");
    assert_eq!(j["damaged_frames"], serde_json::json!([6]), "{j}");
    assert!(j["decode_errors"].as_u64().unwrap() >= 1, "{j}");
    assert_eq!(j["dropped_frames"].as_u64(), Some(0), "{j}");
    let warning = err
        .lines()
        .find(|l| l.contains("warning") && l.contains("damaged"))
        .unwrap_or_else(|| panic!("no warning of the damaged frame: {err}"));
    assert!(warning.contains("run.mjpeg"), "{warning}");
    assert!(!err.contains("dropped"), "{err}");
    // --strict: refused naming the file, nothing written.
    let before = snapshot(d.path());
    let mut strict = args.clone();
    strict.insert(1, "--strict".into());
    let (code, _, err) = omnitrack(&strict.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    let last = err.lines().last().unwrap_or("");
    assert!(
        last.contains("run.mjpeg") && last.contains("damaged") && last.contains("--strict"),
        "{err}"
    );
    assert_eq!(snapshot(d.path()), before);
}

/// Waits until `ready` holds or 60 s have passed; whether it held.
fn wait_for(ready: impl Fn() -> bool) -> bool {
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs() < 60 {
        if ready() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    false
}

/// Sends `signals` SIGINTs to `child` 5 ms apart, waits for it: (exit code, stderr).
fn interrupt(mut child: std::process::Child, signals: usize) -> (Option<i32>, String) {
    for k in 0..signals {
        if k > 0 {
            // A signal sent before the last one is handled would be merged with it.
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    }
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    (status.code(), err)
}

#[test]
fn simulate_force_clears_the_dataset_it_was_interrupted_writing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ds");
    let child = Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(["simulate", "--resolution", "1280x720", "--out", &s(&out)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupted while a file is being written and after one was finished (the first
    // file's temporary alone would leave nothing behind once removed).
    assert!(
        wait_for(|| {
            let files = files_under(&out);
            files.iter().any(|p| is_temporary(p)) && files.iter().any(|p| !is_temporary(p))
        }),
        "no temporary file next to a finished one seen in 60 s"
    );
    let (code, err) = interrupt(child, 1);
    assert_eq!(code, Some(130), "{err}");
    assert!(!out.join("runs.toml").exists(), "the dataset was finished");
    assert!(std::fs::read_dir(&out).unwrap().next().is_some());
    // Without --force: refused, as any folder that is not empty.
    let small = [
        "--resolution",
        "320x180",
        "--runs-per-group",
        "1",
        "--fps",
        "5",
    ];
    let args = |force: bool| {
        let mut a = vec!["simulate".to_string(), "--out".into(), s(&out)];
        a.extend(small.iter().map(|x| x.to_string()));
        if force {
            a.push("--force".into());
        }
        a
    };
    let before = snapshot(d.path());
    let (code, _, err) = omnitrack(&args(false).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(snapshot(d.path()), before);
    // --force: the partial dataset is omnitrack's own, cleared and written anew.
    let (code, _, err) = omnitrack(&args(true).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    assert!(out.join("runs.toml").is_file() && out.join("sim.toml").is_file());
    let sim = std::fs::read_to_string(out.join("sim.toml")).unwrap();
    assert!(sim.contains("320"), "{sim}");
    // Still nothing else is cleared: a folder of the user's own files is refused.
    let mine = d.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), b"mine").unwrap();
    std::fs::write(mine.join("sim.toml"), b"# my settings").unwrap();
    refused(
        d.path(),
        &["simulate", "--force", "--out", &s(&mine)],
        &["holds no simulated dataset"],
    );
}

#[test]
fn a_twice_interrupted_live_run_says_what_it_left() {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run.csv");
    let partial = d.path().join("run.csv.partial");
    let rows = || {
        std::fs::read_to_string(&partial)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    // Two signals back to back: the first asks the run to finish, the second aborts. The
    // run may finish in between (exit 0): tried again until an abort is seen.
    let mut aborted = None;
    for _ in 0..5 {
        let _ = std::fs::remove_file(&partial);
        let _ = std::fs::remove_file(&out);
        let args = track_args(&out, &["--realtime", &s(&f.video)]);
        let child = Command::new(env!("CARGO_BIN_EXE_omnitrack"))
            .args(&args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        assert!(wait_for(|| rows() >= 4), "no live rows in 60 s");
        let (code, err) = interrupt(child, 2);
        if code == Some(130) {
            aborted = Some(err);
            break;
        }
        assert_eq!(code, Some(0), "{err}");
        assert!(!partial.exists(), "{err}");
    }
    let err = aborted.expect("never aborted by the second signal");
    let line = err
        .lines()
        .find(|l| l.contains("interrupted"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        line.contains("left in place") && line.contains(&s(&partial)),
        "{err}"
    );
    assert!(
        partial.is_file(),
        "the message names a file that is not there"
    );
    assert!(!out.exists());
    assert_eq!(temporaries(d.path()), Vec::<PathBuf>::new());
    // The rows left are that run's only record: a new live run into the same --out is
    // refused, naming them, and they are kept byte for byte.
    let kept = std::fs::read(&partial).unwrap();
    let again = Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(track_args(
            &out,
            &["--realtime", "--max-frames", "3", &s(&f.video)],
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&s(&partial)) && err.contains("rows of an earlier live run that was stopped"),
        "{err}"
    );
    assert_eq!(std::fs::read(&partial).unwrap(), kept);
    assert!(!out.exists());
}

#[test]
fn an_unreadable_image_in_a_frame_folder_is_a_damaged_frame_and_the_rest_are_tracked() {
    // 20 frames of a run as PNG files, the 10th emptied (a file the camera never
    // finished): named in a warning, counted as damaged, the 19 others measured; refused
    // under --strict.
    let (stand, dir) = stand_folder();
    let video = run_video(&stand, &dir, "folder_run.mp4", 0.0, 20);
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let pattern = frames.join("f_%03d.png");
    ffmpeg(&["-i", video.to_str().unwrap(), pattern.to_str().unwrap()]);
    let empty = frames.join("f_010.png");
    std::fs::write(&empty, b"").unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let out = dir.join("folder_run.csv");
    let args = |strict: bool| {
        let mut a = vec![
            "track".to_string(),
            "--camera".into(),
            s(&dir.join("camera.yaml")),
            "--ground".into(),
            s(&dir.join("ground.yaml")),
            "--robot".into(),
            s(&dir.join("robot.toml")),
            "--out".into(),
            s(&out),
            "--fps".into(),
            "30".into(),
        ];
        if strict {
            a.push("--strict".into());
        }
        a.push(s(&frames));
        a
    };
    let run =
        |strict: bool| omnitrack(&args(strict).iter().map(String::as_str).collect::<Vec<_>>());
    let (code, _, err) = run(true);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists());
    let (code, stdout, err) = run(false);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(&format!("{}: cannot read as an image", empty.display()))
            && err.contains("counted as a damaged frame"),
        "{err}"
    );
    assert!(stdout.contains("19 of 20 frames measured"), "{stdout}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count() - 1;
    assert_eq!(rows, 19);
}
