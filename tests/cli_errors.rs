//! Bad input never panics: one clear line naming the file and the problem, exit code 2,
//! and no output file written (an existing one is kept).

mod common {
    pub mod cli;
    pub mod refusal;
}
use common::cli::omnitrack;
use common::refusal::refused;

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs calibrate on `inputs` with `board` into `dir`, where a camera.yaml already is;
/// expects it refused ([`refused`]: the old file kept, no temporary file left) with one
/// error line containing every one of `needles`.
fn expect_calibrate_error(dir: &Path, board: &str, inputs: &[&str], needles: &[&str]) {
    let out = dir.join("camera.yaml");
    std::fs::write(&out, "old").unwrap();
    let mut args = vec!["calibrate", "--board", board, "--out", s(&out)];
    args.extend_from_slice(inputs);
    let stderr = refused(dir, &args, needles);
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one error line expected, got: {stderr}");
    assert!(lines[0].starts_with("omnitrack: error: "), "{stderr}");
}

#[test]
fn missing_input_file() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("nope.png");
    expect_calibrate_error(
        d.path(),
        "calib/board.toml",
        &[s(&missing)],
        &["nope.png", "no such file"],
    );
}

#[test]
fn unreadable_image() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("broken.png");
    std::fs::write(&bad, b"\x89PNG but not really an image").unwrap();
    expect_calibrate_error(
        d.path(),
        "calib/board.toml",
        &[s(&bad)],
        &["broken.png", "cannot read as an image"],
    );
}

#[test]
fn file_that_is_not_a_video() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("notes.mp4");
    std::fs::write(&bad, "these are my notes, not a video\n".repeat(50)).unwrap();
    expect_calibrate_error(
        d.path(),
        "calib/board.toml",
        &[s(&bad)],
        &["notes.mp4", "video"],
    );
}

#[test]
fn board_file_errors() {
    let d = tempfile::tempdir().unwrap();
    let img = d.path().join("x.png");
    std::fs::write(&img, b"x").unwrap();
    let b1 = d.path().join("board1.toml");
    std::fs::write(&b1, "dictionary = \"DICT_9X9_7\"\nsquares_x = 9\nsquares_y = 7\nsquare_m = 0.06\nmarker_m = 0.045\n").unwrap();
    expect_calibrate_error(
        d.path(),
        s(&b1),
        &[s(&img)],
        &["board1.toml", "field `dictionary`", "DICT_9X9_7"],
    );
    let b2 = d.path().join("board2.toml");
    std::fs::write(&b2, "dictionary = \"DICT_5X5_100\"\nsquares_x = 9\nsquares_y = 7\nsquare_m = 0.06\nmarker_m = 0.06\n").unwrap();
    expect_calibrate_error(
        d.path(),
        s(&b2),
        &[s(&img)],
        &["board2.toml", "field `marker_m`", "smaller than the square"],
    );
    let b3 = d.path().join("board3.toml");
    std::fs::write(&b3, "dictionary = \"DICT_5X5_100\"\nsquares_x = 9\nsquares_y = \"seven\"\nsquare_m = 0.06\nmarker_m = 0.045\n").unwrap();
    expect_calibrate_error(d.path(), s(&b3), &[s(&img)], &["board3.toml", "squares_y"]);
}

#[test]
fn folder_without_a_board() {
    use opencv::core::{Mat, Scalar, CV_8UC1};
    let d = tempfile::tempdir().unwrap();
    let shots = d.path().join("shots");
    std::fs::create_dir(&shots).unwrap();
    for i in 0..5 {
        let m = Mat::new_rows_cols_with_default(240, 320, CV_8UC1, Scalar::all(40.0 * i as f64))
            .unwrap();
        omnitrack::io::media::write_image(
            &omnitrack::io::OutputSet::at_once(),
            &shots.join(format!("blank{i}.png")),
            &m,
            95,
        )
        .unwrap();
    }
    expect_calibrate_error(
        d.path(),
        "calib/board.toml",
        &[s(&shots)],
        &["only 0 usable views", "5 rejected: no board markers found"],
    );
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    expect_calibrate_error(
        d.path(),
        "calib/board.toml",
        &[s(&empty)],
        &["empty", "holds no images or videos"],
    );
}

#[test]
fn demo_refuses_too_few_board_views() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("demo");
    let (code, _, stderr) = omnitrack(&["demo", "--calib-views", "3", "--out", s(&out)]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("--calib-views") && stderr.contains("4..=1000"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing simulated");
}

#[test]
fn kinematics_needs_speeds_or_angle() {
    let (code, _, stderr) = omnitrack(&["kinematics"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("give --v13 and --v24"), "{stderr}");
    let (code, stdout, _) = omnitrack(&["kinematics", "--v13", "-100", "--v24", "-50", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!((v["alpha_deg"].as_f64().unwrap() - 71.565_051_177).abs() < 1e-6);
    assert!((v["v_x_mm_s"].as_f64().unwrap() - 25.0).abs() < 1e-9);
}

#[test]
fn kinematics_rejects_flags_it_would_ignore() {
    for args in [
        &[
            "kinematics",
            "--v13",
            "-100",
            "--v24",
            "50",
            "--speed",
            "80",
        ][..],
        &["kinematics", "--table2", "--json"][..],
        &["kinematics", "--table2", "--v13", "-100", "--v24", "50"][..],
    ] {
        let (code, _, stderr) = omnitrack(args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains("cannot be used with") || stderr.contains("required"),
            "{args:?}: {stderr}"
        );
    }
    let (code, _, stderr) = omnitrack(&["kinematics", "--angle", "NaN"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--angle must be a finite angle"),
        "{stderr}"
    );
    let (code, stdout, _) = omnitrack(&["kinematics", "--angle", "45", "--speed", "80", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(
        (v["speed_mm_s"].as_f64().unwrap() - 80.0).abs() < 1e-9,
        "{v}"
    );
}

#[test]
fn missing_arguments_are_named_on_one_line_with_the_subcommand_help() {
    let (code, stdout, stderr) = omnitrack(&["track", "--camera", "camera.yaml"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    for needle in ["--ground", "--robot", "--out", "see omnitrack track --help"] {
        assert!(lines[0].contains(needle), "{needle}: {stderr}");
    }
}

#[test]
fn a_board_file_that_is_not_the_printed_board_is_named_as_the_cause() {
    // The caliscope board with squares_x and squares_y swapped: OpenCV refuses the fit;
    // the one line says to check the board file.
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("data/caliscope/board.toml").unwrap();
    let swapped = text
        .replace("squares_x = 4", "squares_x = @")
        .replace("squares_y = 5", "squares_y = 4")
        .replace("squares_x = @", "squares_x = 5");
    assert_ne!(swapped, text);
    let board = d.path().join("board.toml");
    std::fs::write(&board, swapped).unwrap();
    let video = std::fs::canonicalize("data/caliscope/cam_0.mp4").unwrap();
    expect_calibrate_error(
        d.path(),
        s(&board),
        &[s(&video)],
        &["calibration", "board file", "squares_x, squares_y"],
    );
}
