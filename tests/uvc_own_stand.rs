//! The UVC camera end to end on its own images: the simulated ELP 4K camera (colour chain,
//! MJPEG, rolling shutter, drops) is calibrated from its own board views (colour JPEGs
//! through the same chain), its floor frame taken from its own sheet image, its read-out
//! time given (the runs, all driven one way, cannot give it: `omnitrack readout` refuses
//! them), and its runs tracked with those files
//! only, against the simulator's truth. The true camera and floor frame are used nowhere
//! but in the comparison.

mod common {
    pub mod cli;
    pub mod figure;
}

use common::cli::omnitrack;
use common::figure::figure;
use omnitrack::model::camera::Camera;
use omnitrack::model::floor_frame::FloorFrame;
use omnitrack::model::trajectory::read_run_csv;
use omnitrack::stats::compare::{pose_error, TrajectoryErrors};
use std::path::{Path, PathBuf};

fn run_ok(args: &[&str]) -> String {
    let (code, out, err) = omnitrack(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The runs' videos of the simulated dataset in `sim`, sorted.
fn run_videos(sim: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(sim.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mkv"))
        .collect();
    v.sort();
    v
}

/// Tracks every run with `camera` and `ground`: P and phi errors against the truth (by
/// frame), the largest time_s error against the marker's read-out (ms), frames measured
/// and frames stored.
fn tracked(sim: &Path, camera: &Path, ground: &Path) -> (TrajectoryErrors, f64, usize, usize) {
    let (mut errors, mut dt_max_ms, mut measured, mut frames) =
        (TrajectoryErrors::default(), 0f64, 0, 0);
    for video in run_videos(sim) {
        let stem = video.file_stem().unwrap().to_string_lossy().into_owned();
        let csv = camera.with_file_name(format!(
            "{stem}.{}.csv",
            camera.file_stem().unwrap().to_string_lossy()
        ));
        run_ok(&[
            "track",
            "--camera",
            s(camera),
            "--ground",
            s(ground),
            "--robot",
            s(&sim.join("robot.toml")),
            "--out",
            s(&csv),
            "--report",
            s(&csv.with_extension("json")),
            s(&video),
        ]);
        let m = read_run_csv(&csv).unwrap();
        let truth = read_run_csv(&sim.join(format!("truth/runs/{stem}.csv"))).unwrap();
        for p in &m {
            let t = &truth[p.frame as usize];
            dt_max_ms = dt_max_ms.max(1000.0 * (p.time_s - t.time_s).abs());
        }
        measured += m.len();
        frames += truth.len();
        errors.add_by_frame_number(&m, &truth);
    }
    (errors, dt_max_ms, measured, frames)
}

/// The per-frame sigmas of the runs [`tracked`] with `camera` against their errors: RMS
/// of error / sigma for P and for phi (1 = right), the RMS sigma_xy (mm) and sigma_phi
/// (deg), and the first run's `corner_noise` from its report.
fn sigma_ratios(sim: &Path, camera: &Path) -> ([f64; 4], serde_json::Value) {
    let (mut zp, mut za, mut sp, mut sa, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut noise = serde_json::Value::Null;
    for video in run_videos(sim) {
        let stem = video.file_stem().unwrap().to_string_lossy().into_owned();
        let csv = camera.with_file_name(format!(
            "{stem}.{}.csv",
            camera.file_stem().unwrap().to_string_lossy()
        ));
        if noise.is_null() {
            let report = std::fs::read_to_string(csv.with_extension("json")).unwrap();
            noise =
                serde_json::from_str::<serde_json::Value>(&report).unwrap()["corner_noise"].clone();
        }
        let truth = read_run_csv(&sim.join(format!("truth/runs/{stem}.csv"))).unwrap();
        for m in read_run_csv(&csv).unwrap() {
            let e = pose_error(&(&m).into(), &(&truth[m.frame as usize]).into());
            let (sxy, sphi) = (m.sigma_xy_mm.unwrap(), m.sigma_phi_deg.unwrap());
            zp += (1000.0 * e.position_m / sxy).powi(2);
            za += (e.heading_deg / sphi).powi(2);
            sp += sxy * sxy;
            sa += sphi * sphi;
            n += 1.0;
        }
    }
    let r = |v: f64| (v / n).sqrt();
    ([r(zp), r(za), r(sp), r(sa)], noise)
}

#[test]
fn the_uvc_camera_measured_with_its_own_calibration_and_floor_frame() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = d.join("sim");
    std::fs::write(
        d.join("sim.toml"),
        "trajectory_angles_deg = [18.44]\ncalib_views = 20\nsheet_placements = 2\n",
    )
    .unwrap();
    run_ok(&[
        "simulate",
        "--out",
        s(&sim),
        "--config",
        s(&d.join("sim.toml")),
        "--camera",
        "uvc",
        "--resolution",
        "3840x2160",
        "--runs-per-group",
        "1",
        "--fps",
        "5",
        "--seed",
        "7",
    ]);
    let p = |n: &str| sim.join(n);
    // The camera's own images: colour JPEGs through its chain.
    assert!(p("ground/ground.jpg").is_file() && p("calib/view_00.jpg").is_file());
    let camera = p("camera.yaml");
    run_ok(&[
        "calibrate",
        "--board",
        s(&p("board.toml")),
        "--out",
        s(&camera),
        s(&p("calib")),
    ]);
    // The floor frame from the sheet at the origin and the sheet's 4 plane images, and
    // from the origin's image alone, to compare.
    let ground = p("ground.yaml");
    let ground_alone = p("ground_reference_only.yaml");
    let mut planes: Vec<PathBuf> = std::fs::read_dir(p("plane"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    planes.sort();
    assert_eq!(planes.len(), 4, "{planes:?}");
    let (sheet, reference) = (p("sheet.toml"), p("ground/ground.jpg"));
    let mut printed = String::new();
    for (out, with_planes) in [(&ground, true), (&ground_alone, false)] {
        let mut args = vec!["ground", "--camera", s(&camera), "--sheet"];
        args.extend([s(&sheet), "--out", s(out), s(&reference)]);
        if with_planes {
            args.push("--plane");
            args.extend(planes.iter().map(|v| s(v)));
        }
        printed = run_ok(&args);
    }
    // The edge offsets `ground` found (the reference alone, the last run).
    let edges: Vec<f64> = printed
        .lines()
        .find_map(|l| l.strip_prefix("marker edges found "))
        .expect(&printed)
        .split(' ')
        .filter_map(|w| w.parse().ok())
        .collect();
    let reprojection_px = FloorFrame::load(&ground).unwrap().reprojection_px;
    let true_centre = FloorFrame::load(&p("truth/ground.yaml"))
        .unwrap()
        .camera_centre_m();
    let centre_off_mm =
        |g: &Path| 1000.0 * (FloorFrame::load(g).unwrap().camera_centre_m() - true_centre).norm();
    let (centre_mm, centre_alone_mm) = (centre_off_mm(&ground), centre_off_mm(&ground_alone));
    let (cal, truth) = (
        Camera::load(&camera).unwrap(),
        Camera::load(&p("truth/camera.yaml")).unwrap(),
    );
    let (efx, efy) = (cal.fx / truth.fx - 1.0, cal.fy / truth.fy - 1.0);
    let setting = "4K UVC camera (colour chain, MJPEG, 30 ms read-out, drops), 2 runs at 18.44 deg, 5 fps; camera from its own 20 colour JPEG board views, floor frame from its own sheet image and 4 plane images";
    figure(
        "UVC camera",
        "own calibration from the camera's JPEG views",
        setting,
        &format!(
            "fx {:+.3} %, fy {:+.3} %, cx {:+.2} px, cy {:+.2} px",
            100.0 * efx,
            100.0 * efy,
            cal.cx - truth.cx,
            cal.cy - truth.cy
        ),
    );

    figure(
        "UVC camera",
        "own floor frame from the camera's JPEG sheet image and 4 plane images (`ground --plane`)",
        setting,
        &format!("camera centre {centre_mm:.2} mm off (from the sheet image alone {centre_alone_mm:.2} mm)"),
    );

    figure(
        "UVC camera",
        "sheet markers' edge offset (fitted by `ground`: the camera's blur through its tone curve)",
        setting,
        &format!(
            "edges {:+.3} mm outside the printed squares (the reference image); floor frame reprojection {reprojection_px:.3} px with the offsets fitted",
            edges[0]
        ),
    );
    // Measured -0.433 mm, 0.064 px (0.41 px before the offsets were fitted).
    assert!((-0.9..-0.2).contains(&edges[0]), "{printed}");
    assert!(reprojection_px < 0.13, "{reprojection_px} px");

    // The read-out time as if measured exactly (the true 30 ms in the own camera file).
    let given = p("camera_readout_given.yaml");
    let mut c = cal.clone();
    c.readout_s = truth.readout_s;
    c.save(&omnitrack::io::OutputSet::at_once(), &given)
        .unwrap();
    let (e, dt_ms, measured, frames) = tracked(&sim, &given, &ground);
    let (pos, phi, worst) = (
        e.position_rms_mm().unwrap(),
        e.heading_rms_deg().unwrap(),
        e.position_max_mm().unwrap(),
    );
    figure(
        "UVC camera",
        "P and phi, own calibration and floor frame, read-out time given (30 ms)",
        setting,
        &format!("{measured} of {frames} frames: P {pos:.3} mm RMS (worst {worst:.3}), phi {phi:.4} deg RMS; time_s within {dt_ms:.2} ms of the marker's read-out"),
    );

    // The read-out time cannot be estimated from these runs, as a user might try: the
    // drift runs all drive one way, so nothing tells the rolling shutter's shear from the
    // marker's own detection at each place; refused, saying what to record (the estimate
    // from runs there and back is tests/rolling_shutter.rs's).
    let videos = run_videos(&sim);
    let robot = p("robot.toml");
    let mut args = vec![
        "readout",
        "--camera",
        s(&camera),
        "--ground",
        s(&ground),
        "--robot",
        s(&robot),
    ];
    args.extend(videos.iter().map(|v| s(v)));
    let (code, _, err) = omnitrack(&args);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("both ways") && err.contains("back right to left"),
        "{err}"
    );
    // The per-frame sigmas against the image's own error: the runs tracked with the true
    // camera and floor frame, so that only what the sigmas describe is left.
    let true_camera = p("truth/camera.yaml");
    tracked(&sim, &true_camera, &p("truth/ground.yaml"));
    let ([zp, za, sigma_xy, sigma_phi], noise) = sigma_ratios(&sim, &true_camera);
    let f = |k: &str| noise[k].as_f64().unwrap();
    let (offset_px, edge_px, n) = (f("side_offset_noise_px"), f("edge_offset_px"), f("frames"));
    // The pooled offsets' sum of squares with the common offset's mean put back (sigma.rs).
    let offset_old_px = (((2.0 * n - 1.0) * offset_px * offset_px + 4.0 * n * edge_px * edge_px)
        / (2.0 * n))
        .sqrt();
    figure(
        "UVC camera",
        "per-frame sigmas against the errors (RMS of error / sigma; 1 = right)",
        "4K UVC camera (colour chain, MJPEG, 30 ms read-out, drops), 2 runs at 18.44 deg, 5 fps; true camera and floor frame",
        &format!(
            "P {zp:.2} (sigma {sigma_xy:.4} mm RMS), phi {za:.2} (sigma {sigma_phi:.4} deg RMS); side offset noise {offset_px:.3} px, tilt {:.3} px; edges {edge_px:+.3} px outside the printed square (counted as noise, the side offset noise would be {offset_old_px:.3} px)",
            noise["side_tilt_noise_px"].as_f64().unwrap(),
        ),
    );
    // Measured P 0.81, phi 0.86, edges -0.31 px; the common offset counted as noise made
    // the side offset noise 0.44 px, 20x the 0.022 px it is.
    assert!((0.4..1.6).contains(&zp), "P: RMS error / sigma {zp}");
    assert!((0.45..1.8).contains(&za), "phi: RMS error / sigma {za}");
    assert!((-0.6..-0.15).contains(&edge_px), "edges {edge_px} px");
    // Regression guards at about 2x today's figures: calibration fx +0.003 %, fy +0.005 %,
    // cx -0.01 px, cy +0.11 px; the floor frame's camera centre 0.39 mm off with the plane
    // images (0.55 mm from the sheet image alone; 2.6 and 4.6 mm before the edge offsets
    // were fitted); read-out given: P 0.037 mm RMS (worst 0.084; 0.83 mm before), phi
    // 0.017 deg, time_s within 0.001 ms; every frame measured (the smear along the
    // vehicle's integrated path; 0.036 mm, worst 0.075, phi 0.018 deg with it bent at
    // the frames' times).
    assert!(efx.abs() < 1e-4 && efy.abs() < 1e-4, "{efx} {efy}");
    assert!((cal.cx - truth.cx).abs() < 0.1 && (cal.cy - truth.cy).abs() < 0.25);
    assert!(
        centre_mm < 0.8 && centre_mm < centre_alone_mm,
        "camera centre {centre_mm} mm off ({centre_alone_mm} mm alone)"
    );
    assert_eq!(measured, frames);
    assert!(
        pos < 0.075 && worst < 0.15 && phi < 0.04,
        "{pos} {worst} {phi}"
    );
    assert!(dt_ms < 0.01, "{dt_ms} ms");
}
