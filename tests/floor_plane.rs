//! The floor frame fitted with plane images (`ground ... REFERENCE --plane IMAGE...`):
//! the sheet lying elsewhere on the floor pins the floor's tilt and height, the placements
//! come out where the simulator laid the sheet, the pose covariance is the scatter of the
//! estimate, and `check` judges placements that were not used for the plane.

mod common {
    pub mod cli;
    pub mod figure;
}
use common::cli::omnitrack;
use common::figure::figure;
use nalgebra::{Matrix3, Vector3};
use omnitrack::calib::floor_frame::{floor_frame_from_sheet, floor_frame_from_sheet_and_planes};
use omnitrack::check::{check_images, placement_error};
use omnitrack::model::floor_frame::FloorFrame;
use omnitrack::model::targets::sheet::SheetSpec;
use omnitrack::model::trajectory::wrap_deg;
use omnitrack::sim::dataset::{
    plane_placements, render_sheets, sheet_placements, true_sheet, SheetPlacement,
};
use omnitrack::sim::render::RayMap;
use omnitrack::sim::stand::StandConfig;
use opencv::core::Mat;
use std::path::Path;

const ORIGIN: SheetPlacement = SheetPlacement {
    x_m: 0.0,
    y_m: 0.0,
    yaw_deg: 0.0,
};

fn sheet() -> SheetSpec {
    SheetSpec::load(Path::new("calib/a0_sheet.toml")).unwrap()
}

/// The camera centre's error against the truth (m) and its covariance from the floor
/// frame's pose covariance: c = -R^T t, so dc = -R^T [t]x d_rot - R^T d_t.
fn centre_error(g: &FloorFrame, truth: &FloorFrame) -> (Vector3<f64>, Matrix3<f64>) {
    let err = g.camera_centre_m() - truth.camera_centre_m();
    let rt = g.r_floor_to_camera.transpose();
    let j = nalgebra::SMatrix::<f64, 3, 6>::from_fn(|r, c| {
        if c < 3 {
            (-rt * g.t_floor_to_camera_m.cross_matrix())[(r, c)]
        } else {
            -rt[(r, c - 3)]
        }
    });
    let cov = g.pose_cov.as_ref().expect("pose covariance").pose.clone();
    let cov = nalgebra::SMatrix::<f64, 6, 6>::from_fn(|r, c| cov[(r, c)]);
    (err, j * cov * j.transpose())
}

/// Largest position (m) and yaw (deg) error of the checked markers against the truth.
fn check_against_truth(
    report: &omnitrack::check::CheckReport,
    sheet: &SheetSpec,
    placements: &[SheetPlacement],
) -> [f64; 4] {
    let (mut worst_m, mut worst_deg) = (0.0f64, 0.0f64);
    let (mut sheet_m, mut sheet_deg) = (0.0f64, 0.0f64);
    for (img, pl) in report.images.iter().zip(placements) {
        let pose = img.sheet_pose.expect("a measured sheet has a placement");
        let (d, a) = placement_error(sheet, pose, [pl.x_m, pl.y_m, pl.yaw_deg]);
        sheet_m = sheet_m.max(d);
        sheet_deg = sheet_deg.max(a.abs());
        let truth = true_sheet(sheet, pl, "");
        assert!(img.missing.is_empty(), "{}: {:?}", img.image, img.missing);
        for m in &img.markers {
            let t = truth.markers.iter().find(|t| t.id == m.id).unwrap();
            worst_m = worst_m.max((m.x_m - t.x_m).hypot(m.y_m - t.y_m));
            worst_deg = worst_deg.max(wrap_deg(m.yaw_deg - t.yaw_deg).abs());
        }
    }
    [worst_m, worst_deg, sheet_m, sheet_deg]
}

struct Draws {
    err_mm: Vec<f64>,
    z2: Vec<f64>,
}

impl Draws {
    fn rms(v: &[f64]) -> f64 {
        (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
    }
    /// RMS of error / sigma per axis: sqrt(mean Mahalanobis² / 3).
    fn z_rms(&self) -> f64 {
        (self.z2.iter().sum::<f64>() / (3 * self.z2.len()) as f64).sqrt()
    }
}

#[test]
fn plane_images_pin_the_floor_frame_and_say_how_well() {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let truth = stand.true_floor_frame();
    let map = RayMap::new(&cam).unwrap();
    let sheet = sheet();
    let planes = plane_placements(&sheet, 4, stand.field_m);
    let (mut alone, mut joint) = (
        Draws {
            err_mm: vec![],
            z2: vec![],
        },
        Draws {
            err_mm: vec![],
            z2: vec![],
        },
    );
    let (mut place_mm, mut place_deg) = (0.0f64, 0.0f64);
    let mut first: Option<(FloorFrame, FloorFrame)> = None;
    // Independent draws of the images' noise: the same stand, other seeds.
    for seed in 0..8u64 {
        let render = |pl: SheetPlacement, s: u64| -> Mat {
            render_sheets(&stand, &map, &[(&sheet, pl)], 1000 * seed + s).unwrap()
        };
        let reference = vec![("ground".to_string(), render(ORIGIN, 1))];
        let plane_imgs: Vec<(String, Mat)> = planes
            .iter()
            .enumerate()
            .map(|(k, pl)| (format!("plane_{k}"), render(*pl, 10 + k as u64)))
            .collect();
        let g0 = floor_frame_from_sheet(&cam, &sheet, &reference).unwrap();
        let fit = floor_frame_from_sheet_and_planes(&cam, &sheet, &reference, &plane_imgs).unwrap();
        for (p, t) in fit.placements.iter().zip(&planes) {
            place_mm = place_mm.max((p.x_m - t.x_m).hypot(p.y_m - t.y_m) * 1e3);
            place_deg = place_deg.max(wrap_deg(p.yaw_deg - t.yaw_deg).abs());
        }
        for (g, d) in [(&g0, &mut alone), (&fit.ground, &mut joint)] {
            let (e, cov) = centre_error(g, &truth);
            d.err_mm.push(e.norm() * 1e3);
            d.z2.push((e.transpose() * cov.try_inverse().unwrap() * e)[0]);
        }
        assert_eq!(fit.ground.images, 5);
        assert_eq!(fit.ground.image_reprojection_px.len(), 5);
        first.get_or_insert((g0, fit.ground));
    }
    let (a, j) = (Draws::rms(&alone.err_mm), Draws::rms(&joint.err_mm));
    eprintln!(
        "camera centre: reference alone {:?} mm, with planes {:?} mm",
        alone.err_mm, joint.err_mm
    );
    figure(
        "accuracy",
        "floor frame with 4 plane images (`ground --plane`) against the reference image alone",
        "1080p, true camera, 8 noise draws",
        &format!(
            "camera centre {j:.2} mm RMS (reference alone {a:.2} mm); error/sigma RMS {:.2} (alone {:.2}); placements within {place_mm:.3} mm, {place_deg:.4} deg",
            joint.z_rms(),
            alone.z_rms()
        ),
    );
    // Measured: 0.12 mm with planes, 0.77 mm alone.
    assert!(j < 0.25 && j < 0.35 * a, "with planes {j} mm, alone {a} mm");
    // The covariance against the scatter (8 draws of 3 axes): measured 0.51 with planes,
    // 0.65 alone. It over-states: sigma² comes from the residuals, which carry the
    // corners' systematic offsets (each detected square a little off its printed size),
    // and those move the pose far less than independent noise of that size would.
    for d in [&alone, &joint] {
        assert!(
            (0.25..1.3).contains(&d.z_rms()),
            "error/sigma RMS {}",
            d.z_rms()
        );
    }
    // Measured 0.068 mm, 0.0022 deg.
    assert!(
        place_mm < 0.15 && place_deg < 0.005,
        "{place_mm} mm, {place_deg} deg"
    );

    // `check` on placements not used for the plane, with either floor frame.
    let (g0, g1) = first.unwrap();
    let checks = sheet_placements(&sheet, 6, stand.field_m);
    let imgs: Vec<(String, Mat)> = checks
        .iter()
        .enumerate()
        .map(|(k, pl)| {
            let img = render_sheets(&stand, &map, &[(&sheet, *pl)], 77 + k as u64).unwrap();
            (format!("check_{k}"), img)
        })
        .collect();
    let r0 = check_images(&cam, Some(&g0), &sheet, &imgs, 0.002, 0.1).unwrap();
    let r1 = check_images(&cam, Some(&g1), &sheet, &imgs, 0.002, 0.1).unwrap();
    let [m0, d0, s0, a0] = check_against_truth(&r0, &sheet, &checks);
    let [m1, d1, s1, a1] = check_against_truth(&r1, &sheet, &checks);
    figure(
        "accuracy",
        "sheet markers against the truth, floor frame with 4 plane images",
        "1080p, true camera, 6 check placements (none used for the plane)",
        &format!(
            "{:.3} mm, {:.4} deg max (reference image alone {:.3} mm, {:.4} deg)",
            m1 * 1e3,
            d1,
            m0 * 1e3,
            d0
        ),
    );
    // Measured 0.065 mm, 0.035 deg (0.092 mm, 0.034 deg alone): the yaw is each
    // marker's own, which the floor frame barely moves.
    assert!(m1 < 0.13e-3 && m1 <= m0, "{m1} m with planes, {m0} m alone");
    assert!(d1 < 0.07, "{d1} deg");
    figure(
        "accuracy",
        "whole sheet placements against the truth (rigid fit of the 6 marker centres), floor frame with 4 plane images",
        "1080p, true camera, 6 check placements (none used for the plane)",
        &format!(
            "{:.3} mm, {:.4} deg max (reference image alone {:.3} mm, {:.4} deg)",
            s1 * 1e3,
            a1,
            s0 * 1e3,
            a0
        ),
    );
    // Measured 0.043 mm, 0.0013 deg (0.078 mm, 0.0022 deg alone): the whole sheet's
    // placement, fitted to its six centres, is the figure the plane images improve.
    assert!(s1 < 0.09e-3 && a1 < 0.003 && s1 < s0, "{s1} m, {a1} deg");
}

/// `ground --plane` as a user runs it: prints each plane image's placement (where the
/// simulator laid the sheet), refuses a plane image that repeats the reference, and
/// refuses --plane without a sheet.
#[test]
fn ground_with_plane_images_from_the_command_line() {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let map = RayMap::new(&stand.camera()).unwrap();
    let sheet = sheet();
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let set = omnitrack::io::OutputSet::at_once();
    stand
        .camera()
        .save(&set, Path::new(&p("camera.yaml")))
        .unwrap();
    let planes = plane_placements(&sheet, 2, stand.field_m);
    let write = |name: &str, pl: SheetPlacement, seed: u64| {
        let img = render_sheets(&stand, &map, &[(&sheet, pl)], seed).unwrap();
        let params = opencv::core::Vector::<i32>::new();
        assert!(opencv::imgcodecs::imwrite(p(name).as_str(), &img, &params).unwrap());
    };
    write("ground.png", ORIGIN, 1);
    write("far0.png", planes[0], 2);
    write("far1.png", planes[1], 3);
    let base = |extra: &[String]| -> (i32, String, String) {
        let mut args: Vec<String> = ["ground", "--camera"].map(String::from).to_vec();
        args.extend([
            p("camera.yaml"),
            "--sheet".into(),
            "calib/a0_sheet.toml".into(),
        ]);
        args.extend(["--out".into(), p("ground.yaml"), p("ground.png")]);
        args.extend(extra.iter().cloned());
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        omnitrack(&refs)
    };
    let (code, out, err) = base(&["--plane".into(), p("far0.png"), p("far1.png")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("in 3 image(s) (2 plane)"), "{out}");
    for (k, t) in planes.iter().enumerate() {
        let line = out
            .lines()
            .find(|l| l.contains(&format!("far{k}.png: sheet at (")))
            .unwrap_or_else(|| panic!("no placement line for far{k}: {out}"));
        // "far0.png: sheet at (x, y) m, yaw Y deg, reprojection E px"
        let nums: Vec<f64> = line
            .split_once("sheet at (")
            .unwrap()
            .1
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .filter_map(|w| w.parse().ok())
            .collect();
        let (x, y, yaw) = (nums[0], nums[1], nums[2]);
        assert!((x - t.x_m).hypot(y - t.y_m) < 0.5e-3, "{line} vs {t:?}");
        assert!(wrap_deg(yaw - t.yaw_deg).abs() < 0.02, "{line} vs {t:?}");
    }
    let saved = FloorFrame::load(Path::new(&p("ground.yaml"))).unwrap();
    assert_eq!((saved.images, saved.image_reprojection_px.len()), (3, 3));
    assert!(saved.pose_cov.is_some());

    // The reference again as a plane image: refused, naming both files.
    let (code, _, err) = base(&["--plane".into(), p("ground.png")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the same image as") && err.contains("ground.png"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    // A plane image of the sheet lying on a box 100 mm high: refused, naming the file.
    let mut on_a_box = sheet.clone();
    on_a_box.thickness_m = 0.1;
    let img = render_sheets(&stand, &map, &[(&on_a_box, planes[1])], 4).unwrap();
    let params = opencv::core::Vector::<i32>::new();
    assert!(opencv::imgcodecs::imwrite(p("box.png").as_str(), &img, &params).unwrap());
    let (code, _, err) = base(&["--plane".into(), p("far0.png"), p("box.png")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("box.png") && err.contains("off the reference's floor"),
        "{err}"
    );

    // --plane needs --sheet: with a board it is a usage error.
    let (code, _, err) = omnitrack(&[
        "ground",
        "--camera",
        &p("camera.yaml"),
        "--board",
        "calib/board.toml",
        "--out",
        &p("g2.yaml"),
        &p("ground.png"),
        "--plane",
        &p("far0.png"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sheet"), "{err}");
}
