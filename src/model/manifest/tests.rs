//! The manifest's tests: parsing and path resolution, one-line errors, tolerances, the
//! round trip through write_manifest.

use super::*;

/// A directory with run files a.csv, b.csv, c.mp4 under runs/ and a manifest.
fn setup(manifest: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("runs")).unwrap();
    for f in ["a.csv", "b.csv", "c.mp4"] {
        std::fs::write(dir.path().join("runs").join(f), b"x").unwrap();
    }
    let p = dir.path().join("runs.toml");
    std::fs::write(&p, manifest).unwrap();
    (dir, p)
}

fn err(manifest: &str) -> String {
    let (_d, p) = setup(manifest);
    let e = load_manifest(&p).unwrap_err().to_string();
    assert!(e.starts_with(&p.display().to_string()), "{e}");
    assert!(!e.contains('\n'), "{e}");
    e
}

const GOOD: &str = r#"
[defaults]
camera = "out/camera.yaml"
ground = "out/ground.yaml"
robot = "data/robot.toml"

[[group]]
trajectory_angle_deg = 18.44
correction = false
runs = ["runs/a.csv", "runs/c.mp4"]

[[group]]
name = "b"
v13 = -100
v24 = 50
trajectory_angle_deg = 18.44
correction = true
robot = "other/robot.toml"
runs = ["./runs/../runs/b.csv"]
"#;

const EMPTY_GROUP: &str = "\n[[group]]\ntrajectory_angle_deg = 90\ncorrection = false\nruns = []\n";

#[test]
fn parse_and_resolve() {
    let (d, p) = setup(GOOD);
    let m = load_manifest(&p).unwrap();
    assert_eq!(m.groups.len(), 2);
    assert_eq!(
        m.defaults.camera.as_deref(),
        Some(d.path().join("out/camera.yaml").as_path())
    );
    let g = &m.groups[0];
    assert_eq!(g.label(), "18.44 deg, no correction");
    assert_eq!(
        g.runs,
        vec![d.path().join("runs/a.csv"), d.path().join("runs/c.mp4")]
    );
    assert_eq!(run_kind(&g.runs[0]), RunKind::Trajectory);
    assert_eq!(run_kind(&g.runs[1]), RunKind::Video);
    let e = g.expected_motion().unwrap();
    assert_eq!(
        e,
        ExpectedMotion {
            trajectory_angle_deg: 18.44,
            speed_m_s: None
        }
    );
    let g = &m.groups[1];
    assert_eq!(g.label(), "b (18.44 deg, with correction)");
    assert_eq!(g.runs, vec![d.path().join("runs/b.csv")]);
    assert_eq!(
        g.drives,
        Some(DriveSpeeds {
            v13_mm_s: -100.0,
            v24_mm_s: 50.0
        })
    );
    // From the kinematics: atan2(25, 75) and |(75, 25)| mm/s.
    let e = g.expected_motion().unwrap();
    assert!((e.trajectory_angle_deg - 18.434_948_822_922).abs() < 1e-9);
    assert!((e.speed_m_s.unwrap() - 0.079_056_941_504).abs() < 1e-9);
    assert_eq!(
        g.robot.as_deref(),
        Some(d.path().join("other/robot.toml").as_path())
    );
    // Tracking inputs: the files must exist.
    let e = m.tracking_inputs(0).unwrap_err().to_string();
    assert!(
        e.contains("group 1 (18.44 deg, no correction): camera file") && e.contains("not found"),
        "{e}"
    );
    for f in [
        "out/camera.yaml",
        "out/ground.yaml",
        "other/robot.toml",
        "data/robot.toml",
    ] {
        let f = d.path().join(f);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(&f, b"x").unwrap();
    }
    let t = m.tracking_inputs(1).unwrap();
    assert_eq!(t.robot, d.path().join("other/robot.toml"));
    assert_eq!(t.camera, d.path().join("out/camera.yaml"));
    assert_eq!(
        m.tracking_inputs(0).unwrap().robot,
        d.path().join("data/robot.toml")
    );
}

#[test]
fn paths_resolve_against_the_manifest_directory() {
    let (d, _p) = setup(
        "[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nruns = [\"runs/a.csv\"]\n",
    );
    let sub = d.path().join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    std::fs::write(
        sub.join("m.toml"),
        "[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nruns = [\"../runs/a.csv\"]\n",
    )
    .unwrap();
    let m = load_manifest(&sub.join("m.toml")).unwrap();
    assert_eq!(m.groups[0].runs, vec![d.path().join("runs/a.csv")]);
    assert_eq!(m.groups[0].label(), "45 deg, no correction");
}

#[test]
fn errors_are_one_line_and_named() {
    let e = err(&format!("{GOOD}{EMPTY_GROUP}"));
    assert!(
        e.ends_with("group 3 (90 deg, no correction): field `runs` is empty"),
        "{e}"
    );
    let e =
        err("[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nrunz = [\"runs/a.csv\"]\n");
    assert!(e.contains("line 4 (group 1): unknown field `runz`"), "{e}");
    let e = err("[defaults]\ncamra = \"c.yaml\"\n");
    assert!(e.contains("line 2: unknown field `camra`"), "{e}");
    let e = err("[[groups]]\ncorrection = false\n");
    assert!(e.contains("unknown field `groups`"), "{e}");
    let e =
        err("[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nruns = [\"runs/zz.mp4\"]\n");
    assert!(
        e.contains("group 1 (45 deg, no correction): run file `runs/zz.mp4` not found"),
        "{e}"
    );
    let e = err("[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nruns = [\"runs/a.csv\", \"runs/./a.csv\"]\n");
    assert!(
        e.contains("group 1 (45 deg, no correction): run `runs/./a.csv` is listed twice"),
        "{e}"
    );
    let e = err("[[group]]\ntrajectory_angle_deg = 45\ncorrection = false\nruns = [\"runs/a.csv\"]\n[[group]]\ntrajectory_angle_deg = 45\ncorrection = true\nruns = [\"runs/b.csv\", \"runs/a.csv\"]\n");
    assert!(
        e.contains(
            "group 2 (45 deg, with correction): run `runs/a.csv` is already listed in group 1"
        ),
        "{e}"
    );
    // 45.1 vs the kinematic 45 deg of (-100, 0): more than 0.05 deg apart.
    let e = err("[[group]]\nname = \"g45\"\ntrajectory_angle_deg = 45.1\nv13 = -100\nv24 = 0\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    assert!(
        e.contains(
            "group 1 (g45 (45.1 deg, no correction)): trajectory_angle_deg = 45.1 disagrees"
        ),
        "{e}"
    );
    let e = err("[[group]]\nv13 = -100\nv24 = 0\nspeed_mm_s = 100\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    assert!(
        e.contains("speed_mm_s = 100 disagrees") && e.contains("70.71 mm/s"),
        "{e}"
    );
    let e = err("[[group]]\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    assert!(
        e.contains("group 1 (no angle, no correction): give `trajectory_angle_deg`"),
        "{e}"
    );
    let e = err("[[group]]\nv13 = -100\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    assert!(e.contains("group 1: `v13` is given without `v24`"), "{e}");
    let e = err("[[group]]\ntrajectory_angle_deg = 45\nruns = [\"runs/a.csv\"]\n");
    assert!(
        e.ends_with("line 1 (group 1): missing field `correction`"),
        "{e}"
    );
    let e =
        err("[[group]]\ntrajectory_angle_deg = nan\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    assert!(
        e.contains("`trajectory_angle_deg` = NaN is not a finite number"),
        "{e}"
    );
    let e = err(
        "[[group]]\ntrajectory_angle_deg = \"x\"\ncorrection = false\nruns = [\"runs/a.csv\"]\n",
    );
    assert!(e.contains("line 2 (group 1): invalid type"), "{e}");
    let e = err("# nothing\n");
    assert!(e.ends_with(": no [[group]] with runs"), "{e}");
    let e = load_manifest(Path::new("/nonexistent/runs.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/runs.toml: cannot read"), "{e}");
}

#[test]
fn angles_within_tolerance_are_accepted() {
    // 18.44 printed vs 18.435 exact: 0.005 deg apart.
    let (_d, p) = setup("[[group]]\ntrajectory_angle_deg = 18.44\nv13 = -100\nv24 = 50\ncorrection = false\nruns = [\"runs/a.csv\"]\n");
    let m = load_manifest(&p).unwrap();
    assert_eq!(m.groups[0].table_angle_deg(), Some(18.44));
}

#[test]
fn write_then_load_round_trip() {
    let (d, p) = setup("");
    let _ = p;
    let m = Manifest {
        source: PathBuf::new(),
        defaults: Defaults {
            camera: Some(d.path().join("out/camera.yaml")),
            ground: Some(d.path().join("out/ground.yaml")),
            robot: None,
        },
        groups: vec![
            Group {
                name: Some("nc \"18\"".into()),
                trajectory_angle_deg: Some(18.44),
                drives: Some(DriveSpeeds {
                    v13_mm_s: -100.0,
                    v24_mm_s: 50.0,
                }),
                correction: false,
                runs: vec![d.path().join("runs/a.csv"), d.path().join("runs/c.mp4")],
                robot: Some(d.path().join("robot.toml")),
                ..Default::default()
            },
            Group {
                trajectory_angle_deg: Some(90.0),
                speed_mm_s: Some(120.5),
                correction: true,
                runs: vec![d.path().join("runs/b.csv")],
                ..Default::default()
            },
        ],
    };
    let out = d.path().join("sim/runs.toml");
    write_manifest(&crate::io::OutputSet::at_once(), &out, &m).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("camera = \"../out/camera.yaml\"\n"), "{text}");
    assert!(text.contains("    \"../runs/a.csv\",\n"), "{text}");
    assert!(text.contains("v13 = -100.0"), "{text}");
    let back = load_manifest(&out).unwrap();
    assert_eq!(back.defaults, m.defaults);
    assert_eq!(back.groups, m.groups);
    assert_eq!(back.groups[1].label(), "90 deg, with correction");
}

#[test]
fn helpers() {
    assert_eq!(fmt_angle_deg(18.44), "18.44");
    assert_eq!(fmt_angle_deg(45.0), "45");
    assert_eq!(fmt_angle_deg(18.434_948), "18.43");
    assert_eq!(fmt_angle_deg(71.5), "71.5");
    assert_eq!(fmt_angle_deg(-0.001), "0");
    assert_eq!(normalize(Path::new("a/./b/../c")), PathBuf::from("a/c"));
    assert_eq!(normalize(Path::new("../a/..")), PathBuf::from(".."));
    assert_eq!(
        relative_to(Path::new("/x/y/z.csv"), Path::new("/x/w")).unwrap(),
        PathBuf::from("../y/z.csv")
    );
    assert_eq!(
        relative_to(Path::new("/x/y"), Path::new("/x/y")).unwrap(),
        PathBuf::from(".")
    );
    // A manifest given by a relative path: its runs stay relative to the current dir.
    assert_eq!(manifest_dir(Path::new("runs.toml")), PathBuf::from("."));
    assert_eq!(
        resolve(&manifest_dir(Path::new("runs.toml")), "runs/a.csv"),
        PathBuf::from("runs/a.csv")
    );
    let dir = manifest_dir(Path::new("data/sim/runs.toml"));
    assert_eq!(
        resolve(&dir, "../../out/camera.yaml"),
        PathBuf::from("out/camera.yaml")
    );
    assert_eq!(resolve(&dir, "/abs/x.mp4"), PathBuf::from("/abs/x.mp4"));
}
