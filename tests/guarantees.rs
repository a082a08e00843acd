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
    // Three runs of the same path, each its own file (the residuals differ: identical
    // files would be one run used once).
    for r in 1..=3 {
        let mut csv = String::from("frame,time_s,x_p,y_p,phi_deg,residual_mm\n");
        for k in 0..60 {
            let x = 0.5 + 0.02 * k.clamp(10, 50) as f64;
            csv.push_str(&format!(
                "{k},{:.3},{x:.4},1.0,0.0,0.{r}\n",
                k as f64 / 10.0
            ));
        }
        std::fs::write(p.join(format!("r{r}.csv")), &csv).unwrap();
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
    // The floor frame holds for the camera it was found with: another calibration of the
    // camera (cx 0.5 px off) is refused by every command that measures with both.
    let mut other = stand.camera();
    other.cx += 0.5;
    other
        .save(&omnitrack::io::OutputSet::at_once(), &p.join("c2.yaml"))
        .unwrap();
    let check = |cam: &str| {
        omnitrack(&[
            "check",
            "--camera",
            &s(cam),
            "--ground",
            &s("g.yaml"),
            "--json",
            &s("check.json"),
            &s("a.png"),
        ])
    };
    let (code, _, err) = check("c.yaml");
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = check("c2.yaml");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "g.yaml: field `camera_intrinsics`: the floor frame was found with another camera"
        ) && err.contains("run `omnitrack ground` again with"),
        "{err}"
    );
    let (code, _, err) = omnitrack(&[
        "uncertainty",
        "--camera",
        &s("c2.yaml"),
        "--ground",
        &s("g.yaml"),
        "--robot",
        "data/robot.toml",
        "--out",
        &s("map.png"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("field `camera_intrinsics`"), "{err}");
}

/// `name` made a link to `target` (relative to `dir`).
#[cfg(unix)]
fn link(dir: &Path, name: &str, target: &str) {
    std::os::unix::fs::symlink(target, dir.join(name)).unwrap();
}

#[test]
fn an_output_inside_a_folder_given_as_input_never_replaces_its_files() {
    let w = workspace();
    let d = w.path();
    for (dir, files) in [
        ("shots", &["view_00.png", "view_05.png"][..]),
        ("chk", &["sheet_01.png"][..]),
        ("frames", &["f0.jpg", "f1.jpg"][..]),
    ] {
        std::fs::create_dir(d.join(dir)).unwrap();
        for f in files {
            std::fs::write(d.join(dir).join(f), format!("{dir}/{f}: an image stand-in")).unwrap();
        }
    }
    let calibrate = ["calibrate", "--board", "calib/board.toml"];
    refused(
        d,
        &[&calibrate[..], &["--out", "shots/view_00.png", "shots/"]].concat(),
        &[
            "--out",
            "view_00.png",
            "is also the input",
            "read from the folder",
        ],
    );
    refused(
        d,
        &[
            &calibrate[..],
            &[
                "--out",
                "c2.yaml",
                "--report",
                "shots/view_05.png",
                "shots/",
            ],
        ]
        .concat(),
        &["--report", "view_05.png", "is also the input", "shots"],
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
            "chk/sheet_01.png",
            "chk/",
        ],
        &["--map", "sheet_01.png", "is also the input", "chk"],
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
            "--fps",
            "1",
            "--out",
            "frames/f0.jpg",
            "frames/",
        ],
        &["--out", "f0.jpg", "is also the input", "frames"],
    );
}

#[test]
fn a_file_omnitrack_did_not_write_is_never_replaced_without_force() {
    let w = workspace();
    let d = w.path();
    // undistort: the camera's recording ud/clip.mkv under the name of clip.mp4's copy, and a
    // PNG under the name of a BMP's copy.
    std::fs::create_dir(d.join("ud")).unwrap();
    std::fs::write(d.join("ud/clip.mp4"), b"a video stand-in").unwrap();
    std::fs::write(d.join("ud/clip.mkv"), b"the camera's own recording").unwrap();
    let und = ["undistort", "--camera", "c.yaml", "--out"];
    refused(
        d,
        &[&und[..], &["ud/", "ud/clip.mp4"]].concat(),
        &["--out", "clip.mkv", "not an undistorted copy", "--force"],
    );
    std::fs::create_dir(d.join("dd")).unwrap();
    image::RgbImage::from_pixel(640, 360, image::Rgb([40, 80, 120]))
        .save(d.join("dd/a.bmp"))
        .unwrap();
    std::fs::write(d.join("dd/a.png"), b"the user's own a.png").unwrap();
    refused(
        d,
        &[&und[..], &["dd/", "dd/a.bmp"]].concat(),
        &["--out", "a.png", "not an undistorted copy", "--force"],
    );
    // With --force it is replaced; an earlier copy is replaced without it.
    let s = |p: &str| d.join(p).to_string_lossy().into_owned();
    let undistort = |extra: &[&str]| {
        let mut args = vec!["undistort".to_string(), "--camera".into(), s("c.yaml")];
        args.extend(extra.iter().map(|a| a.to_string()));
        args.extend(["--out".into(), s("dd"), s("dd/a.bmp")]);
        omnitrack(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let (code, _, err) = undistort(&["--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(omnitrack::calib::undistort::is_undistorted_copy(
        &d.join("dd/a.png")
    ));
    let before = snapshot(d);
    let (code, _, err) = undistort(&[]);
    assert_eq!(code, 0, "an earlier copy is omnitrack's: {err}");
    assert_eq!(snapshot(d), before, "the same copy again");
    // stats and process: a trajectory in the tracks folder without its record.
    std::fs::write(
        d.join("vids.toml"),
        "[defaults]\ncamera = \"c.yaml\"\nground = \"g.yaml\"\nrobot = \"robot.toml\"\n\n[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [\"run.mp4\"]\n",
    )
    .unwrap();
    std::fs::create_dir(d.join("mytracks")).unwrap();
    std::fs::copy(d.join("r1.csv"), d.join("mytracks/run.csv")).unwrap();
    refused(
        d,
        &[
            "stats",
            "--runs",
            "vids.toml",
            "--out",
            "t.md",
            "--tracks",
            "mytracks",
        ],
        &["mytracks/run.csv", "omnitrack did not write it", "--force"],
    );
    std::fs::create_dir_all(d.join("res/tracks")).unwrap();
    std::fs::copy(d.join("r1.csv"), d.join("res/tracks/run.csv")).unwrap();
    refused(
        d,
        &["process", "--runs", "vids.toml", "--out", "res/"],
        &[
            "res/tracks/run.csv",
            "omnitrack did not write it",
            "--force",
        ],
    );
    // A file named with --out is what the user asked to replace.
    std::fs::write(d.join("b.svg"), b"the user's old drawing").unwrap();
    let (code, _, err) = omnitrack(&["board", "--board", "calib/board.toml", "--out", &s("b.svg")]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(d.join("b.svg"))
        .unwrap()
        .starts_with("<?xml"));
}

#[cfg(unix)]
#[test]
fn a_write_through_a_link_goes_to_its_target_and_the_link_stays() {
    let w = workspace();
    let d = w.path();
    std::fs::create_dir(d.join("real")).unwrap();
    std::fs::write(d.join("real/t.md"), b"an older table").unwrap();
    std::fs::write(d.join("real/b.svg"), b"an older board").unwrap();
    link(d, "t_link.md", "real/t.md");
    link(d, "b_link.svg", "real/b.svg");
    let before = snapshot(d);
    let s = |p: &str| d.join(p).to_string_lossy().into_owned();
    let (code, _, err) = omnitrack(&[
        "stats",
        "--runs",
        &s("runs.toml"),
        "--trim",
        "0",
        "--out",
        &s("t_link.md"),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = omnitrack(&[
        "board",
        "--board",
        "calib/board.toml",
        "--out",
        &s("b_link.svg"),
    ]);
    assert_eq!(code, 0, "{err}");
    for (l, target) in [("t_link.md", "real/t.md"), ("b_link.svg", "real/b.svg")] {
        let m = std::fs::symlink_metadata(d.join(l)).unwrap();
        assert!(m.file_type().is_symlink(), "{l} is no longer a link");
        assert_eq!(
            std::fs::read_link(d.join(l)).unwrap(),
            Path::new(target),
            "{l}"
        );
    }
    assert!(std::fs::read_to_string(d.join("real/t.md"))
        .unwrap()
        .contains("| "));
    // Every other file as it was, nothing else added (no temporary file left).
    let after = snapshot(d);
    let changed: Vec<_> = after
        .keys()
        .filter(|p| before.get(*p) != after.get(*p))
        .map(|p| p.strip_prefix(d).unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        changed,
        ["b_link.svg", "real/b.svg", "real/t.md", "t_link.md"],
        "{changed:?}"
    );
}
