//! Property-based tests of everything a user types or hands in: random bytes and mangled
//! copies of valid files for every reader (YAML camera and floor-frame files, TOML robot,
//! board, sheet and manifest files, run CSVs) never panic and fail with one line naming
//! the file; random invalid values of every numeric command-line argument give exit
//! status 2 with one line naming the argument; `readout` on random and mangled copies of
//! a recorded run never panics and fails with one error line.

mod common {
    pub mod cli;
}
use common::cli::omnitrack;
use omnitrack::model::camera::Camera;
use omnitrack::model::floor_frame::FloorFrame;
use omnitrack::model::targets::{board::BoardSpec, robot::RobotSpec, sheet::SheetSpec};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A folder with one valid file of each kind, and the readers' valid contents.
struct Files {
    dir: PathBuf,
}

fn files() -> &'static Files {
    static F: OnceLock<Files> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let stand = omnitrack::sim::stand::StandConfig::default().at_resolution(640, 360);
        stand.camera().save(&omnitrack::io::OutputSet::at_once(), &dir.join("camera.yaml")).unwrap();
        stand.true_floor_frame().save(&omnitrack::io::OutputSet::at_once(), &dir.join("ground.yaml")).unwrap();
        // The same with the covariances calibrate and ground write (the uncertainty map's
        // inputs), so that mangling reaches their fields.
        let mut cam = stand.camera();
        let n = 4 + cam.dist.len();
        cam.intrinsics_cov = Some(nalgebra::DMatrix::from_fn(n, n, |r, k| {
            if r == k { 0.25 + r as f64 * 1e-3 } else { 1e-3 }
        }));
        cam.save(&omnitrack::io::OutputSet::at_once(), &dir.join("camera_cov.yaml")).unwrap();
        let g = omnitrack::calib::floor_frame::nominal_floor_frame(&cam, (3.0, 2.4), 4.07, 0.1).unwrap();
        assert!(g.pose_cov.is_some());
        g.save(&omnitrack::io::OutputSet::at_once(), &dir.join("ground_cov.yaml")).unwrap();
        std::fs::copy("data/robot.toml", dir.join("robot.toml")).unwrap();
        std::fs::copy("calib/board.toml", dir.join("board.toml")).unwrap();
        std::fs::copy("calib/a0_sheet.toml", dir.join("sheet.toml")).unwrap();
        let mut csv = String::from("frame,time_s,x_p,y_p,phi_deg,residual_mm\n");
        for k in 0..30 {
            let x = 0.5 + 0.02 * k as f64;
            csv.push_str(&format!("{k},{:.3},{x:.4},1.0,0.0,0.1\n", k as f64 / 10.0));
        }
        for name in ["run.csv", "run2.csv", "run3.csv"] {
            std::fs::write(dir.join(name), &csv).unwrap();
        }
        std::fs::write(
            dir.join("runs.toml"),
            "[defaults]\ncamera = \"camera.yaml\"\n\n[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [\"run.csv\", \"run2.csv\", \"run3.csv\"]\n",
        )
        .unwrap();
        std::fs::write(dir.join("img.png"), b"not an image").unwrap();
        std::fs::write(dir.join("run.mp4"), b"not a video").unwrap();
        Files { dir }
    })
}

/// Reads `path` with the reader for its kind; Ok(()) when it was accepted.
fn read(kind: &str, path: &Path) -> anyhow::Result<()> {
    match kind {
        "camera.yaml" | "camera_cov.yaml" => Camera::load(path).map(drop),
        "ground.yaml" | "ground_cov.yaml" => FloorFrame::load(path).map(drop),
        "robot.toml" => RobotSpec::load(path).map(drop),
        "board.toml" => BoardSpec::load(path).map(drop),
        "sheet.toml" => SheetSpec::load(path).map(drop),
        "runs.toml" => omnitrack::model::manifest::load_manifest(path).map(drop),
        "run.csv" => omnitrack::model::trajectory::read_run_csv_lines(path).map(drop),
        _ => unreachable!(),
    }
}

const KINDS: [&str; 9] = [
    "camera.yaml",
    "camera_cov.yaml",
    "ground.yaml",
    "ground_cov.yaml",
    "robot.toml",
    "board.toml",
    "sheet.toml",
    "runs.toml",
    "run.csv",
];

/// Writes `bytes` as a file of `kind` (beside the valid files, so a manifest's relative
/// paths still resolve) and reads it: accepted, or one line naming the file.
fn check_reader(kind: &str, bytes: &[u8], case: u64) -> Result<(), TestCaseError> {
    let p = files().dir.join(format!("case-{case}-{kind}"));
    std::fs::write(&p, bytes).unwrap();
    let r = std::panic::catch_unwind(|| read(kind, &p));
    let _ = std::fs::remove_file(&p);
    let r = r.map_err(|_| TestCaseError::fail(format!("{kind}: panicked on {bytes:?}")))?;
    if let Err(e) = r {
        let msg = format!("{e:#}");
        prop_assert!(!msg.contains('\n'), "{kind}: more than one line: {msg}");
        prop_assert!(
            msg.contains(&p.file_name().unwrap().to_string_lossy().to_string()),
            "{kind}: the message does not name the file: {msg}"
        );
    }
    Ok(())
}

/// A valid file of `kind` with a span replaced by other text: a number turned into an
/// odd one, a line cut, random bytes inserted.
fn mangled(kind: &'static str) -> impl Strategy<Value = Vec<u8>> {
    let valid = std::fs::read(files().dir.join(kind)).unwrap();
    let n = valid.len();
    let odd = prop_oneof![
        Just(b"nan".to_vec()),
        Just(b"-1".to_vec()),
        Just(b"1e400".to_vec()),
        Just(b"0".to_vec()),
        Just(b"-0.0".to_vec()),
        Just(b"18446744073709551616".to_vec()),
        Just(b"\"x\"".to_vec()),
        Just(b"\n".to_vec()),
        Just(Vec::new()),
        prop::collection::vec(any::<u8>(), 1..12),
    ];
    (0..n, 0usize..16, odd).prop_map(move |(at, len, with)| {
        let end = (at + len).min(n);
        let mut v = valid[..at].to_vec();
        v.extend_from_slice(&with);
        v.extend_from_slice(&valid[end..]);
        v
    })
}

/// `cases` cases from a fixed seed: the same cases on every run, so a CI run is
/// reproducible (random seeds with PROPTEST_CASES=400 passed when this was written).
fn fixed_seed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(12),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(fixed_seed(48))]

    #[test]
    fn readers_never_panic_on_random_bytes(
        kind in prop::sample::select(KINDS.to_vec()),
        bytes in prop::collection::vec(any::<u8>(), 0..600),
        case in any::<u64>(),
    ) {
        check_reader(kind, &bytes, case)?;
    }

    #[test]
    fn readers_refuse_mangled_files_in_one_line(
        (kind, bytes) in prop::sample::select(KINDS.to_vec())
            .prop_flat_map(|k| (Just(k), mangled(k))),
        case in any::<u64>(),
    ) {
        check_reader(kind, &bytes, case)?;
    }
}

/// A numeric argument: the command line it is given on (paths relative to the files'
/// folder), and its valid range.
struct NumericArg {
    args: &'static [&'static str],
    flag: &'static str,
    min: f64,
    max: f64,
    integer: bool,
}

/// `uncertainty` on the files with covariances.
const UNCERTAINTY: &[&str] = &[
    "uncertainty",
    "--camera",
    "camera_cov.yaml",
    "--ground",
    "ground_cov.yaml",
    "--robot",
    "robot.toml",
    "--out",
    "o/map.svg",
];

/// Command lines shared by several numeric arguments.
const CALIBRATE: &[&str] = &[
    "calibrate",
    "--board",
    "board.toml",
    "--out",
    "o/c.yaml",
    "img.png",
];
const TRACK: &[&str] = &[
    "track",
    "--camera",
    "camera.yaml",
    "--ground",
    "ground.yaml",
    "--robot",
    "robot.toml",
    "--out",
    "o/r.csv",
    "run.mp4",
];
const CHECK: &[&str] = &[
    "check",
    "--camera",
    "camera.yaml",
    "--ground",
    "ground.yaml",
    "--sheet",
    "sheet.toml",
    "img.png",
];
const STATS: &[&str] = &["stats", "--runs", "runs.toml", "--out", "o/t.md"];
const SIMULATE: &[&str] = &["simulate", "--out", "o/sim"];

const NUMERIC_ARGS: &[NumericArg] = &[
    NumericArg {
        args: &["board", "--board", "board.toml", "--out", "o/b.png"],
        flag: "--dpi",
        min: 1.0,
        max: 2400.0,
        integer: false,
    },
    NumericArg {
        args: &["board", "--board", "board.toml", "--out", "o/b.svg"],
        flag: "--margin-mm",
        min: 0.0,
        max: 1000.0,
        integer: false,
    },
    NumericArg {
        args: &["sheet", "--sheet", "sheet.toml", "--out", "o/s.png"],
        flag: "--dpi",
        min: 1.0,
        max: 2400.0,
        integer: false,
    },
    NumericArg {
        args: CALIBRATE,
        flag: "--every",
        min: 1.0,
        max: 100000.0,
        integer: true,
    },
    NumericArg {
        args: CALIBRATE,
        flag: "--max-views",
        min: 1.0,
        max: 100000.0,
        integer: true,
    },
    NumericArg {
        args: CALIBRATE,
        flag: "--min-corners",
        min: 4.0,
        max: 100000.0,
        integer: true,
    },
    NumericArg {
        args: CALIBRATE,
        flag: "--folds",
        min: 0.0,
        max: 100.0,
        integer: true,
    },
    NumericArg {
        args: &[
            "undistort",
            "--camera",
            "camera.yaml",
            "--out",
            "o/u",
            "img.png",
        ],
        flag: "--alpha",
        min: 0.0,
        max: 1.0,
        integer: false,
    },
    NumericArg {
        args: &[
            "ground",
            "--camera",
            "camera.yaml",
            "--sheet",
            "sheet.toml",
            "--out",
            "o/g.yaml",
            "img.png",
        ],
        flag: "--max-reprojection-px",
        min: 1e-3,
        max: 1e4,
        integer: false,
    },
    NumericArg {
        args: TRACK,
        flag: "--fps",
        min: 1e-3,
        max: 1e4,
        integer: false,
    },
    NumericArg {
        args: TRACK,
        flag: "--readout-s",
        min: 0.0,
        max: 1.0,
        integer: false,
    },
    NumericArg {
        args: TRACK,
        flag: "--max-frames",
        min: 1.0,
        max: 1e12,
        integer: true,
    },
    NumericArg {
        args: &["kinematics"],
        flag: "--angle",
        min: -1e6,
        max: 1e6,
        integer: false,
    },
    NumericArg {
        args: &["kinematics", "--angle", "30"],
        flag: "--speed",
        min: 1e-3,
        max: 1e5,
        integer: false,
    },
    NumericArg {
        args: CHECK,
        flag: "--tol-m",
        min: 0.0,
        max: 10.0,
        integer: false,
    },
    NumericArg {
        args: CHECK,
        flag: "--tol-deg",
        min: 0.0,
        max: 180.0,
        integer: false,
    },
    NumericArg {
        args: STATS,
        flag: "--trim",
        min: 0.0,
        max: 1000.0,
        integer: true,
    },
    NumericArg {
        args: STATS,
        flag: "--ddof",
        min: 0.0,
        max: 1000.0,
        integer: true,
    },
    NumericArg {
        args: STATS,
        flag: "--max-speed",
        min: 1e-3,
        max: 100.0,
        integer: false,
    },
    NumericArg {
        args: &["process", "--runs", "runs.toml", "--out", "o/p"],
        flag: "--max-speed",
        min: 1e-3,
        max: 100.0,
        integer: false,
    },
    NumericArg {
        args: UNCERTAINTY,
        flag: "--step-m",
        min: 0.005,
        max: 10.0,
        integer: false,
    },
    NumericArg {
        args: SIMULATE,
        flag: "--runs-per-group",
        min: 1.0,
        max: 1000.0,
        integer: true,
    },
    NumericArg {
        args: SIMULATE,
        flag: "--fps",
        min: 0.1,
        max: 1000.0,
        integer: false,
    },
    NumericArg {
        args: SIMULATE,
        flag: "--seed",
        min: 0.0,
        max: 1.8446744073709552e19,
        integer: true,
    },
];

/// A value outside [min, max] (or not a number, or a fraction for an integer argument).
fn invalid_value(min: f64, max: f64, integer: bool) -> impl Strategy<Value = String> {
    let fraction = if integer {
        Just(format!("{}.5", min.max(0.0) as u64 + 1)).boxed()
    } else {
        Just("NaN".to_string()).boxed()
    };
    prop_oneof![
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e999".to_string()),
        Just(String::new()),
        "[a-z]{1,6}",
        "[0-9]{1,3},[0-9]{1,3}",
        fraction,
        (1.0f64..1e6).prop_map(move |d| format!("{}", min - d)),
        (1.001f64..1e3)
            .prop_map(move |k| format!("{}", if max > 0.0 { max * k + 1.0 } else { max + k })),
        Just("99999999999999999999999".to_string()),
    ]
    .prop_filter("must be invalid", move |s| match s.parse::<f64>() {
        Ok(v) => !(v.is_finite() && v >= min && v <= max) || (integer && s.contains('.')),
        Err(_) => true,
    })
}

proptest! {
    #![proptest_config(fixed_seed(64))]

    #[test]
    fn invalid_numbers_are_refused_in_one_line_naming_the_argument(
        (i, value) in (0..NUMERIC_ARGS.len())
            .prop_flat_map(|i| {
                let a = &NUMERIC_ARGS[i];
                (Just(i), invalid_value(a.min, a.max, a.integer))
            })
    ) {
        let a = &NUMERIC_ARGS[i];
        let dir = &files().dir;
        let mut argv: Vec<String> = a
            .args
            .iter()
            .map(|s| {
                if s.starts_with('-') || s.parse::<f64>().is_ok() || *s == a.args[0] {
                    s.to_string()
                } else {
                    dir.join(s).to_string_lossy().into_owned()
                }
            })
            .collect();
        argv.push(format!("{}={value}", a.flag));
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let (code, _, err) = omnitrack(&argv);
        prop_assert_eq!(code, 2, "{:?}: {}", argv, err);
        prop_assert_eq!(err.lines().count(), 1, "{:?}: {}", argv, err);
        prop_assert!(err.contains(a.flag), "{:?}: the message does not name {}: {}", argv, a.flag, err);
        prop_assert!(!dir.join("o").exists(), "{:?} wrote output", argv);
    }
}

/// A simulated UVC run (480x270 Motion JPEG in Matroska, 4 frames/s) with its true
/// camera and floor frame: `readout`'s inputs.
fn uvc_run() -> &'static PathBuf {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let dir = files().dir.join("uvc");
        let cfg = omnitrack::sim::dataset::SimConfig {
            resolution: (480, 270),
            fps: 4.0,
            runs_per_group: 1,
            calib_views: 1,
            sheet_placements: 1,
            trajectory_angles_deg: vec![18.44],
            ..omnitrack::sim::dataset::SimConfig::default()
        }
        .with_camera_preset("uvc")
        .unwrap();
        omnitrack::sim::dataset::simulate(&omnitrack::io::OutputSet::at_once(), &cfg, &dir, false)
            .unwrap();
        dir
    })
}

/// `readout` on `bytes` as a run video: exit 0 or 2, never a panic; a refusal is one error
/// line (warnings before it name what was damaged).
fn check_readout(bytes: &[u8], case: u64) -> Result<(), TestCaseError> {
    let dir = uvc_run();
    let video = dir.join(format!("case-{case}.mkv"));
    std::fs::write(&video, bytes).unwrap();
    let p = |n: &str| dir.join(n).to_string_lossy().into_owned();
    let (code, _, err) = omnitrack(&[
        "readout",
        "--camera",
        &p("truth/camera.yaml"),
        "--ground",
        &p("truth/ground.yaml"),
        "--robot",
        &p("robot.toml"),
        &video.to_string_lossy(),
    ]);
    let _ = std::fs::remove_file(&video);
    prop_assert!(code == 0 || code == 2, "exit {}: {}", code, err);
    prop_assert!(!err.contains("panicked"), "{}", err);
    let errors: Vec<&str> = err
        .lines()
        .filter(|l| !l.starts_with("omnitrack: warning:"))
        .collect();
    if code == 2 {
        prop_assert_eq!(errors.len(), 1, "{}", err);
        prop_assert!(errors[0].starts_with("omnitrack: error: "), "{}", err);
    }
    Ok(())
}

proptest! {
    #![proptest_config(fixed_seed(24))]

    #[test]
    fn readout_never_panics_on_damaged_videos(
        (at, len, with) in (0usize..1 << 20, 1usize..4096, prop::collection::vec(any::<u8>(), 0..64)),
        keep in 0usize..1 << 20,
        case in any::<u64>(),
    ) {
        let valid = std::fs::read(uvc_run().join("runs/a18_nc_01.mkv")).unwrap();
        let n = valid.len();
        // Bytes overwritten somewhere, then the file perhaps cut short.
        let (at, keep) = (at % n, n - keep % (n / 2));
        let mut v = valid[..at].to_vec();
        v.extend_from_slice(&with);
        v.extend_from_slice(&valid[(at + len).min(n)..]);
        v.truncate(keep);
        check_readout(&v, case)?;
    }

    #[test]
    fn readout_never_panics_on_random_bytes(
        bytes in prop::collection::vec(any::<u8>(), 0..2000),
        case in any::<u64>(),
    ) {
        check_readout(&bytes, case)?;
    }
}
