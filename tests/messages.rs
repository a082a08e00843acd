//! Messages that tell the truth and send the user the right way: damaged input to
//! `undistort` is announced (and refused under `--strict`), bad camera flags are named at
//! parse time, an unwritable output folder is named first, a damaged Motion-JPEG frame is
//! a decoding error (not a camera drop), an interrupted dataset is recognised by
//! `simulate --force`, and an interrupted live run says what it left. Each case drives
//! the binary: the exit code, the message naming the right file or flag, and the folder's
//! files before and after.

mod common {
    pub mod cli;
    pub mod refusal;
}
use common::cli::omnitrack;
use common::refusal::refused;
use std::path::Path;
use std::process::Command;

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
