//! The A0 six-marker accuracy check on the simulated stand at 4K: the true sheet passes
//! at the project's precision everywhere in the field, a sheet printed 1 % too large is
//! caught, and bad images are reported, not crashed on.

mod common {
    pub mod figure;
}
use common::figure::figure;
use omnitrack::check::{check_images, placement_error};
use omnitrack::model::targets::sheet::SheetSpec;
use omnitrack::sim::dataset::{render_sheets, sheet_placements, true_sheet, SheetPlacement};
use omnitrack::sim::render::RayMap;
use omnitrack::sim::stand::StandConfig;
use std::path::Path;

fn sheet() -> SheetSpec {
    SheetSpec::load(Path::new("calib/a0_sheet.toml")).unwrap()
}

#[test]
fn sheet_check_at_4k_across_the_field() {
    let stand = StandConfig::default();
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let sheet = sheet();
    let origin = SheetPlacement {
        x_m: 0.0,
        y_m: 0.0,
        yaw_deg: 0.0,
    };
    // The floor frame from the true sheet at the origin, through the true camera.
    let ground_img = render_sheets(&stand, &map, &[(&sheet, origin)], 1).unwrap();
    let ground = omnitrack::calib::floor_frame::floor_frame_from_sheet(
        &cam,
        &sheet,
        &[("ground".into(), ground_img)],
    )
    .unwrap();
    let cc = (ground.camera_centre_m() - stand.true_floor_frame().camera_centre_m()).norm();
    figure(
        "accuracy",
        "floor frame from the A0 sheet",
        "4K, true camera",
        &format!(
            "camera centre {:.2} mm off, reprojection {:.3} px",
            cc * 1e3,
            ground.reprojection_px
        ),
    );
    // About 2x today's 0.38 mm (0.50 mm before the sheet's thickness was modelled).
    assert!(cc < 0.0008, "camera centre off by {cc} m");

    let placements = sheet_placements(&sheet, 6, stand.field_m);
    let scaled = sheet.scaled(1.01);
    let mut true_imgs = Vec::new();
    let mut scaled_imgs = Vec::new();
    for (k, pl) in placements.iter().enumerate() {
        true_imgs.push((
            format!("true_{k}"),
            render_sheets(&stand, &map, &[(&sheet, *pl)], 10 + k as u64).unwrap(),
        ));
        scaled_imgs.push((
            format!("scaled_{k}"),
            render_sheets(&stand, &map, &[(&scaled, *pl)], 20 + k as u64).unwrap(),
        ));
    }
    // An image without the sheet is listed, not fatal.
    let mut with_empty = true_imgs.clone();
    with_empty.push((
        "empty".into(),
        render_sheets(&stand, &map, &[], 99).unwrap(),
    ));

    let r = check_images(&cam, Some(&ground), &sheet, &with_empty, 0.002, 0.1).unwrap();
    let e = &r.overall.errors;
    figure(
        "accuracy",
        "A0 sheet check, 6 placements",
        "4K, floor frame from the ground image",
        &format!(
            "position max {:.3} mm (RMS {:.3}), orientation max {:.4} deg (RMS {:.4})",
            e.pos_err_max_m * 1e3,
            e.pos_err_rms_m * 1e3,
            e.ang_err_max_deg,
            e.ang_err_rms_deg
        ),
    );
    assert!(r.overall.pass);
    // Regression guards at about 2x today's figures (0.034 mm, 0.031 deg).
    assert!(e.pos_err_max_m <= 0.00007 && e.ang_err_max_deg <= 0.06);
    assert_eq!(r.overall.images_measured, 6);
    let empty = r.images.iter().find(|i| i.image == "empty").unwrap();
    assert_eq!(empty.note.as_deref(), Some("sheet not found"));
    assert_eq!(empty.missing.len(), 6);
    // The reported marker poses agree with the truth to the same precision.
    let (mut worst_m, mut worst_deg) = (0.0f64, 0.0f64);
    for (k, pl) in placements.iter().enumerate() {
        let truth = true_sheet(&sheet, pl, "");
        let img = &r.images[k];
        assert!(
            img.missing.is_empty(),
            "{}: missing {:?}",
            img.image,
            img.missing
        );
        for m in &img.markers {
            let t = truth.markers.iter().find(|t| t.id == m.id).unwrap();
            worst_m = worst_m.max((m.x_m - t.x_m).hypot(m.y_m - t.y_m));
            worst_deg =
                worst_deg.max(omnitrack::model::trajectory::wrap_deg(m.yaw_deg - t.yaw_deg).abs());
        }
    }
    figure(
        "accuracy",
        "sheet markers against the truth",
        "4K, 6 placements",
        &format!("{:.3} mm, {:.4} deg max", worst_m * 1e3, worst_deg),
    );
    // Regression guards at about 2x today's figures (0.081 mm, 0.029 deg).
    assert!(worst_m <= 0.00016 && worst_deg <= 0.06);
    // The whole sheet, fitted to its six markers' centres, against its true placement.
    let (mut sheet_m, mut sheet_deg) = (0.0f64, 0.0f64);
    for (k, pl) in placements.iter().enumerate() {
        let pose = r.images[k]
            .sheet_pose
            .expect("a measured sheet has a placement");
        let (d, a) = placement_error(&sheet, pose, [pl.x_m, pl.y_m, pl.yaw_deg]);
        sheet_m = sheet_m.max(d);
        sheet_deg = sheet_deg.max(a.abs());
    }
    figure(
        "accuracy",
        "whole sheet placements against the truth (rigid fit of the 6 marker centres)",
        "4K, 6 placements",
        &format!("{:.3} mm, {:.4} deg max", sheet_m * 1e3, sheet_deg),
    );
    // Regression guards at about 2x today's figures (0.059 mm, 0.0013 deg): six
    // centres half a metre apart pin the sheet's yaw 20 times better than one marker's.
    assert!(
        sheet_m <= 0.00012 && sheet_deg <= 0.003,
        "{sheet_m} m, {sheet_deg} deg"
    );

    // The true sheet passes at 3 mm / 0.3 deg; the 1 % scaled print fails.
    assert!(
        check_images(&cam, Some(&ground), &sheet, &true_imgs, 0.003, 0.3)
            .unwrap()
            .overall
            .pass
    );
    let s = check_images(&cam, Some(&ground), &sheet, &scaled_imgs, 0.003, 0.3).unwrap();
    figure(
        "accuracy",
        "sheet printed 1 % too large",
        "4K, tolerance 3 mm / 0.3 deg",
        &format!(
            "position max {:.2} mm: fails (the true sheet passes)",
            s.overall.errors.pos_err_max_m * 1e3
        ),
    );
    assert!(!s.overall.pass, "a 1 % scaled print must fail");

    // Two sheets in one image: a clear message.
    let other = SheetPlacement {
        x_m: 1.6,
        y_m: 0.9,
        yaw_deg: 30.0,
    };
    let two = render_sheets(&stand, &map, &[(&sheet, placements[0]), (&sheet, other)], 5).unwrap();
    let err = check_images(
        &cam,
        Some(&ground),
        &sheet,
        &[("two_sheets.png".into(), two)],
        0.002,
        0.1,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("two_sheets.png") && err.contains("seen twice"),
        "{err}"
    );
}

#[test]
fn check_command_exit_codes_and_sheet_errors() {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let sheet = sheet();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    cam.save(&omnitrack::io::OutputSet::at_once(), &d.join("camera.yaml"))
        .unwrap();
    stand
        .true_floor_frame()
        .save(&omnitrack::io::OutputSet::at_once(), &d.join("ground.yaml"))
        .unwrap();
    let pl = sheet_placements(&sheet, 2, stand.field_m);
    for (k, p) in pl.iter().enumerate() {
        let img = render_sheets(&stand, &map, &[(&sheet, *p)], k as u64).unwrap();
        omnitrack::io::media::write_image(
            &omnitrack::io::OutputSet::at_once(),
            &d.join(format!("s{k}.png")),
            &img,
            95,
        )
        .unwrap();
    }
    let run = |sheet_file: &str, tol_mm: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
            .args(["check", "--camera"])
            .arg(d.join("camera.yaml"))
            .arg("--ground")
            .arg(d.join("ground.yaml"))
            .args(["--sheet", sheet_file, "--tol-m", tol_mm, "--json"])
            .arg(d.join("check.json"))
            .arg("--map")
            .arg(d.join("field.svg"))
            .arg(d.join("s0.png"))
            .arg(d.join("s1.png"))
            .output()
            .unwrap();
        (
            out.status.code().unwrap(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stdout, stderr) = run("calib/a0_sheet.toml", "0.04");
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("PASS"));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("check.json")).unwrap()).unwrap();
    assert_eq!(j["images"].as_array().unwrap().len(), 2);
    assert!(j["overall"]["pass"].as_bool().unwrap());
    for k in [
        "pos_err_max_m",
        "pos_err_rms_m",
        "ang_err_max_deg",
        "ang_err_rms_deg",
    ] {
        assert!(j["overall"][k].as_f64().unwrap() >= 0.0, "{k}");
        assert!(j["images"][0][k].is_number(), "{k}");
    }
    assert!(
        j["images"][0]["markers"][0]["x_m"].is_number() && j["images"][0]["missing"].is_array()
    );
    assert!(
        std::fs::read_to_string(d.join("field.svg"))
            .unwrap()
            .starts_with("<svg")
            || std::fs::read_to_string(d.join("field.svg"))
                .unwrap()
                .contains("<svg")
    );
    // An impossible tolerance: the verdict is "no", exit code 1.
    let (code, stdout, _) = run("calib/a0_sheet.toml", "0.00000001");
    assert_eq!(code, 1, "{stdout}");
    assert!(stdout.contains("FAIL"));
    // A sheet file with overlapping markers is rejected on load, naming the markers.
    let bad = d.join("bad_sheet.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string("calib/a0_sheet.toml")
            .unwrap()
            .replace("x_m = 0.620\ny_m = 0.250", "x_m = 0.300\ny_m = 0.250"),
    )
    .unwrap();
    let (code, _, stderr) = run(bad.to_str().unwrap(), "0.04");
    assert_eq!(code, 2);
    assert!(
        stderr.contains("bad_sheet.toml") && stderr.contains("marker 1 overlaps marker 0"),
        "{stderr}"
    );
    // The same image given again (a copy): used once, with a warning naming both.
    std::fs::copy(d.join("s0.png"), d.join("s0_again.png")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(["check", "--camera"])
        .arg(d.join("camera.yaml"))
        .arg("--ground")
        .arg(d.join("ground.yaml"))
        .args([
            "--sheet",
            "calib/a0_sheet.toml",
            "--tol-m",
            "0.04",
            "--json",
        ])
        .arg(d.join("check.json"))
        .arg(d.join("s0.png"))
        .arg(d.join("s1.png"))
        .arg(d.join("s0_again.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("s0_again.png: the same image as") && stderr.contains("used once"),
        "{stderr}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("check.json")).unwrap()).unwrap();
    assert_eq!(j["images"].as_array().unwrap().len(), 2);
}

#[test]
fn floor_frame_from_a_board_lying_on_the_floor() {
    use omnitrack::sim::render::{render_still, PlanarObject, Pose, StillOptions};
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let board =
        omnitrack::model::targets::board::Board::load(Path::new("calib/board.toml")).unwrap();
    let (_, h) = board.spec.size_m();
    // Face up in the middle of the field, its bottom-left outer corner at (x0, y0): board x
    // along floor x, board y (down the printed rows) along floor -y, board z into the floor.
    let (x0, y0) = (1.2, 1.0);
    let board_to_floor = Pose::from_parts(
        nalgebra::Vector3::new(x0, y0 + h, 0.0005).into(),
        nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
        )),
    );
    let objects = vec![
        stand.floor(),
        PlanarObject {
            pose: board_to_floor,
            surface: std::sync::Arc::new(omnitrack::sim::surfaces::BoardSurface {
                layout: board.layout.clone(),
                margin_m: 0.02,
            }),
        },
    ];
    let opts = StillOptions {
        samples: 8,
        sensor: stand.sensor,
        background: 0.3,
        seed: 8,
    };
    let img = render_still(&cam, &map, &objects, &stand.floor_to_camera(), &opts).unwrap();
    let g = omnitrack::calib::floor_frame::floor_frame_from_board(
        &cam,
        &board,
        &[("board_on_floor.png".into(), img)],
    )
    .unwrap();
    let truth = stand.true_floor_frame();
    // The board's floor frame is the true one shifted to (x0, y0).
    let centre_err = (g.camera_centre_m()
        - (truth.camera_centre_m() - nalgebra::Vector3::new(x0, y0, 0.0)))
    .norm();
    let rot_err = (g.r_floor_to_camera - truth.r_floor_to_camera).abs().max();
    figure(
        "accuracy",
        "floor frame from a 0.54 m board instead of the sheet",
        "1920 x 1080",
        &format!(
            "camera centre {:.1} mm off, rotation {rot_err:.2e}, reprojection {:.3} px: prefer the sheet",
            centre_err * 1e3,
            g.reprojection_px
        ),
    );
    // A 0.54 m board seen face on from 4 m pins its tilt only to a few tenths of a degree
    // (0.05 px of corner noise over 200 px), which moves the camera centre by centimetres;
    // the larger A0 sheet with edge-fitted corners does 10x better (see the 4K test).
    assert!(g.reprojection_px < 0.2);
    assert!(
        centre_err < 0.05 && rot_err < 0.01,
        "centre {centre_err} m, rotation {rot_err}"
    );
}
