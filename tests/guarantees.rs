//! What omnitrack guarantees about the user's files, whatever they type: no output
//! overwrites an input or another output, every output is checked before any work,
//! out-of-range numbers are refused with a line naming them, and a dataset folder is never
//! a mixture. Each case drives the binary and checks the exit code, that the message
//! names the right flag or file, and that no file in the folder changed.

mod common {
    pub mod cli;
    pub mod refusal;
}
use common::cli::omnitrack;
use common::refusal::{refused, snapshot};
use std::path::Path;

/// A folder with a camera, floor frame, robot, video stand-in and a stats manifest.
fn workspace() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let stand = omnitrack::sim::stand::StandConfig::default().at_resolution(640, 360);
    stand
        .camera()
        .save(&omnitrack::io::OutputSet::at_once(), &p.join("c.yaml"))
        .unwrap();
    stand
        .true_floor_frame()
        .save(&omnitrack::io::OutputSet::at_once(), &p.join("g.yaml"))
        .unwrap();
    std::fs::copy("data/robot.toml", p.join("robot.toml")).unwrap();
    std::fs::write(
        p.join("run.mp4"),
        b"not really a video, but an input all the same",
    )
    .unwrap();
    std::fs::write(p.join("img.png"), b"an image stand-in").unwrap();
    let mut csv = String::from("frame,time_s,x_p,y_p,phi_deg,residual_mm\n");
    for k in 0..60 {
        let x = 0.5 + 0.02 * k.clamp(10, 50) as f64;
        csv.push_str(&format!("{k},{:.3},{x:.4},1.0,0.0,0.1\n", k as f64 / 10.0));
    }
    for k in 1..=3 {
        std::fs::write(p.join(format!("r{k}.csv")), &csv).unwrap();
    }
    std::fs::write(
        p.join("runs.toml"),
        "[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [\"r1.csv\", \"r2.csv\", \"r3.csv\"]\n",
    )
    .unwrap();
    d
}

#[test]
fn an_output_never_overwrites_an_input_or_another_output() {
    let w = workspace();
    let d = w.path();
    let base = [
        "--camera",
        "c.yaml",
        "--ground",
        "g.yaml",
        "--robot",
        "robot.toml",
    ];
    let mut track = vec!["track"];
    track.extend(base);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            [track.clone(), vec!["--out", "run.mp4", "run.mp4"]].concat(),
            vec!["--out", "run.mp4", "is also the input"],
        ),
        (
            [track.clone(), vec!["--out", "g.yaml", "run.mp4"]].concat(),
            vec!["--out", "g.yaml", "--ground"],
        ),
        (
            [
                track.clone(),
                vec!["--out", "a.csv", "--report", "a.csv", "run.mp4"],
            ]
            .concat(),
            vec!["--out", "--report", "same file"],
        ),
        (
            vec!["stats", "--runs", "runs.toml", "--out", "runs.toml"],
            vec!["--out", "runs.toml", "--runs"],
        ),
        (
            vec![
                "stats",
                "--runs",
                "runs.toml",
                "--out",
                "t.md",
                "--csv",
                "r2.csv",
            ],
            vec!["--csv", "r2.csv", "a run of the manifest"],
        ),
        (
            vec![
                "ground",
                "--camera",
                "c.yaml",
                "--sheet",
                "calib/a0_sheet.toml",
                "--out",
                "c.yaml",
                "img.png",
            ],
            vec!["--out", "c.yaml", "--camera"],
        ),
        (
            vec![
                "calibrate",
                "--board",
                "calib/board.toml",
                "--out",
                "x.yaml",
                "--report",
                "x.yaml",
                "img.png",
            ],
            vec!["--out", "--report", "same file"],
        ),
    ];
    for (args, needles) in cases {
        refused(d, &args, &needles);
    }
    // undistort: a copy onto its original (images keep their name), and two videos whose
    // copies are both <stem>.mkv.
    std::fs::write(d.join("run.avi"), b"another video stand-in").unwrap();
    let und = ["undistort", "--camera", "c.yaml", "--out"];
    refused(
        d,
        &[&und[..], &["./", "img.png"]].concat(),
        &["img.png", "would replace the input"],
    );
    refused(
        d,
        &[&und[..], &["und/", "run.mp4", "run.avi"]].concat(),
        &["run.mp4", "run.avi", "same undistorted copy", "run.mkv"],
    );
    // Through a link, too.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(d.join("run.mp4"), d.join("link.csv")).unwrap();
        refused(
            d,
            &[track.clone(), vec!["--out", "link.csv", "run.mp4"]].concat(),
            &["--out", "is also the input"],
        );
    }
}

#[test]
fn every_output_is_checked_before_any_work() {
    let w = workspace();
    let d = w.path();
    std::fs::create_dir(d.join("adir")).unwrap();
    let base = [
        "--camera",
        "c.yaml",
        "--ground",
        "g.yaml",
        "--robot",
        "robot.toml",
    ];
    let mut track = vec!["track"];
    track.extend(base);
    refused(
        d,
        &[
            track.clone(),
            vec!["--out", "o.csv", "--plot", "x.gif", "run.mp4"],
        ]
        .concat(),
        &["--plot", "x.gif", "unknown format `.gif`"],
    );
    refused(
        d,
        &[
            track.clone(),
            vec!["--out", "o.csv", "--report", "adir", "run.mp4"],
        ]
        .concat(),
        &["--report", "is a folder"],
    );
    refused(
        d,
        &[
            "check",
            "--camera",
            "c.yaml",
            "--ground",
            "g.yaml",
            "--sheet",
            "calib/a0_sheet.toml",
            "--map",
            "m.txt",
            "img.png",
        ],
        &["--map", "m.txt", "unknown format"],
    );
    refused(
        d,
        &["process", "--runs", "runs.toml", "--out", "r1.csv"],
        &["--out", "is a file, not a folder"],
    );
    refused(
        d,
        &["stats", "--runs", "runs.toml", "--out", "run.mp4/t.md"],
        &["--out", "is a file, not a folder"],
    );
}

#[test]
fn out_of_range_numbers_are_refused_with_their_name() {
    let w = workspace();
    let d = w.path();
    refused(
        d,
        &[
            "stats",
            "--runs",
            "runs.toml",
            "--out",
            "t.md",
            "--trim",
            "9223372036854775808",
        ],
        &["--trim"],
    );
    refused(
        d,
        &[
            "stats",
            "--runs",
            "runs.toml",
            "--out",
            "t.md",
            "--ddof",
            "18446744073709551615",
        ],
        &["--ddof"],
    );
    refused(
        d,
        &[
            "track",
            "--camera",
            "c.yaml",
            "--ground",
            "g.yaml",
            "--robot",
            "robot.toml",
            "--out",
            "o.csv",
            "--fps",
            "0",
            "run.mp4",
        ],
        &["--fps must be between"],
    );
    refused(
        d,
        &[
            "board",
            "--board",
            "calib/board.toml",
            "--out",
            "b.svg",
            "--margin-mm=-50",
        ],
        &["--margin-mm must be between"],
    );
    refused(
        d,
        &["kinematics", "--angle", "NaN"],
        &["--angle must be a finite angle"],
    );
    std::fs::write(
        d.join("bad.toml"),
        "[[group]]\ntrajectory_angle_deg = 1000.0\ncorrection = false\nruns = [\"r1.csv\", \"r2.csv\", \"r3.csv\"]\n",
    )
    .unwrap();
    refused(
        d,
        &["stats", "--runs", "bad.toml", "--out", "t.md"],
        &["trajectory_angle_deg", "1000"],
    );
}

#[test]
fn a_dataset_folder_is_never_a_mixture() {
    let w = workspace();
    let d = w.path();
    let args = |force: bool| {
        let mut v = vec![
            "simulate",
            "--out",
            "",
            "--resolution",
            "320x180",
            "--runs-per-group",
            "1",
        ];
        if force {
            v.push("--force");
        }
        v
    };
    // A folder with other files: refused, with or without --force, and left as it was.
    let s = d.to_string_lossy().into_owned();
    for force in [false, true] {
        let mut a = args(force);
        a[2] = &s;
        let before = snapshot(d);
        let (code, _, err) = omnitrack(&a);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("folder is not empty"), "{err}");
        assert_eq!(snapshot(d), before);
    }
}

#[test]
fn physically_impossible_rows_are_named_and_dropped() {
    let w = workspace();
    let d = w.path();
    let s = |p: &str| d.join(p).to_string_lossy().into_owned();
    let json = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap()
    };
    let (code, _, err) = omnitrack(&[
        "stats",
        "--runs",
        &s("runs.toml"),
        "--trim",
        "0",
        "--out",
        &s("clean.md"),
        "--json",
        &s("clean.json"),
    ]);
    assert_eq!(code, 0, "{err}");
    // One row 100 m away: dropped with a warning naming the file and line; the figures are
    // those of the clean run.
    let csv = std::fs::read_to_string(d.join("r2.csv")).unwrap();
    let mut rows: Vec<&str> = csv.lines().collect();
    rows[31] = "30,3.000,100.0,1.0,0.0,0.1";
    std::fs::write(d.join("r2.csv"), rows.join("\n") + "\n").unwrap();
    let (code, _, err) = omnitrack(&[
        "stats",
        "--runs",
        &s("runs.toml"),
        "--trim",
        "0",
        "--out",
        &s("wild.md"),
        "--json",
        &s("wild.json"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("r2.csv: line 32:") && err.contains("row dropped as an outlier"),
        "{err}"
    );
    let (a, b) = (json("clean.json"), json("wild.json"));
    let path = |v: &serde_json::Value| v["groups"][0]["per_run"][1]["path_length_m"].as_f64();
    assert!(path(&a).is_some(), "{a}");
    assert!(
        (path(&a).unwrap() - path(&b).unwrap()).abs() < 0.02,
        "{a} {b}"
    );
    // Time running backwards is an error naming the line and field.
    rows[31] = "30,0.500,1.1,1.0,0.0,0.1";
    std::fs::write(d.join("r2.csv"), rows.join("\n") + "\n").unwrap();
    refused(
        d,
        &[
            "stats",
            "--runs",
            "runs.toml",
            "--trim",
            "0",
            "--out",
            "t.md",
        ],
        &["r2.csv", "line 32", "time_s", "does not increase"],
    );
}

#[test]
fn an_inconsistent_floor_frame_is_refused_and_per_image_errors_are_kept() {
    use omnitrack::sim::dataset::{render_sheets, SheetPlacement};
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let stand = omnitrack::sim::stand::StandConfig::default().at_resolution(1920, 1080);
    let map = omnitrack::sim::render::RayMap::new(&stand.camera()).unwrap();
    let sheet = omnitrack::model::targets::sheet::SheetSpec::load(Path::new("calib/a0_sheet.toml"))
        .unwrap();
    stand
        .camera()
        .save(&omnitrack::io::OutputSet::at_once(), &p.join("c.yaml"))
        .unwrap();
    for (name, x_m, seed) in [("a.png", 0.2, 1), ("b.png", 0.2, 2), ("moved.png", 1.4, 3)] {
        let pl = SheetPlacement {
            x_m,
            y_m: 0.3,
            yaw_deg: 0.0,
        };
        let img = render_sheets(&stand, &map, &[(&sheet, pl)], seed).unwrap();
        omnitrack::io::media::write_image(
            &omnitrack::io::OutputSet::at_once(),
            &p.join(name),
            &img,
            95,
        )
        .unwrap();
    }
    let s = |f: &str| p.join(f).to_string_lossy().into_owned();
    let ground = |out: &str, imgs: &[&str]| {
        let mut args = vec![
            "ground".to_string(),
            "--camera".into(),
            s("c.yaml"),
            "--sheet".into(),
            "calib/a0_sheet.toml".into(),
            "--out".into(),
            s(out),
        ];
        args.extend(imgs.iter().map(|i| s(i)));
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        omnitrack(&argv)
    };
    // The same sheet twice: accepted, each image's error in ground.yaml.
    let (code, _, err) = ground("g.yaml", &["a.png", "b.png"]);
    assert_eq!(code, 0, "{err}");
    let g = omnitrack::model::floor_frame::FloorFrame::load(&p.join("g.yaml")).unwrap();
    assert_eq!(g.image_reprojection_px.len(), 2);
    assert!(g.image_reprojection_px.iter().all(|e| *e < 0.2), "{g:?}");
    // The sheet moved between the images: refused, naming the worst image; nothing written.
    let (code, _, err) = ground("bad.yaml", &["a.png", "moved.png"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("moved") || err.contains("did not move"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!p.join("bad.yaml").exists());
    // A threshold below what good images give: refused with the flag and the worst image.
    let args = [
        "ground",
        "--camera",
        &s("c.yaml"),
        "--sheet",
        "calib/a0_sheet.toml",
        "--max-reprojection-px",
        "0.0001",
        "--out",
        &s("t.yaml"),
        &s("a.png"),
        &s("b.png"),
    ];
    let (code, _, err) = omnitrack(&args);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("floor frame refused")
            && err.contains("--max-reprojection-px 0.0001")
            && err.contains("worst image"),
        "{err}"
    );
    assert!(!p.join("t.yaml").exists());
}
