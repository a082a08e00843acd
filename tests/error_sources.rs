//! The stand's real error sources, each measured on one 4K run of the simulated stand
//! against its exact ground truth: the marker 5 mm off its nominal height, the top plate
//! tilted by 1 deg, the A0 sheet printed 0.5 % too large (for the floor frame and for the
//! check), the camera bumped by 0.1 deg after the ground image, and for reference the
//! same run with everything true (the image-processing floor).
//!
//! Every case prints one line `FIGURE\terror sources\t<case>\t<setting>\t<measured>` and
//! asserts two things: its own figures as a regression guard (bounds about twice what was
//! measured), and that the measured errors are the ones the geometry predicts. The
//! prediction ([`ideal_pose`]) is what a perfect image-processing chain would measure: the
//! marker's corners where they really are, seen along their true rays, intersected with
//! the plane the estimator assumes in the frame it believes is the floor frame, and fitted
//! with a square. It shares no code with the tracker; the measured poses must agree with
//! it frame by frame to about the image-processing floor, so a case fails for a real
//! reason: a wrong error model, or an estimator that reacts to the error differently
//! from the geometry.

mod common {
    pub mod figure;
    pub mod render;
    pub mod ride;
    pub mod stand;
    pub mod truth;
    pub mod video;
}
use common::figure::figure;
use common::render::Scene;
use common::ride::ride;
use common::stand::robot;
use common::truth::{errors_against, timed};
use common::video::render_video;
use nalgebra::{Point3, Rotation3, Vector3};
use omnitrack::check::check_images;
use omnitrack::model::floor_frame::FloorFrame;
use omnitrack::model::stand::Stand;
use omnitrack::model::targets::robot::RobotSpec;
use omnitrack::model::targets::sheet::{marker_corners, SheetSpec};
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::dataset::{render_sheets, sheet_placements, SheetPlacement};
use omnitrack::sim::render::{rot_x, rot_y, rot_z, Pose, RayMap};
use omnitrack::sim::run_video::RobotLook;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::vehicle::TruePose;
use omnitrack::stats::compare::{errors_by_frame, TimedPose, TrajectoryErrors};
use omnitrack::track::{track, FrameSource, TrackOptions};
use std::path::Path;

/// Frames of the run: 20 poses spread over a 45 deg run (each 4K frame costs ~0.2 s).
const FRAMES: usize = 20;

/// Root mean square.
fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (n, s) = v.fold((0usize, 0.0), |(n, s), x| (n + 1, s + x * x));
    (s / n.max(1) as f64).sqrt()
}

/// The run's true poses.
fn truth() -> Vec<TruePose> {
    ride(5, FRAMES)
}

fn sheet() -> SheetSpec {
    SheetSpec::load(Path::new("calib/a0_sheet.toml")).unwrap()
}

/// The sheet at the floor frame's origin, as in the ground image.
const ORIGIN: SheetPlacement = SheetPlacement {
    x_m: 0.0,
    y_m: 0.0,
    yaw_deg: 0.0,
};

/// The sheet's face lies 0.5 mm above the floor (its `thickness_m`, which the renderer
/// and the floor frame both use).
const SHEET_Z_M: f64 = 0.0005;

/// The tracked figures of a case against the truth, and against the geometry's
/// prediction.
#[derive(Debug)]
struct Figures {
    /// P: RMS and worst error against the truth (mm).
    p_rms_mm: f64,
    p_worst_mm: f64,
    /// phi: RMS error against the truth (deg).
    phi_rms_deg: f64,
    /// The same figures of the predicted poses (what a perfect image chain would give).
    pred_p_rms_mm: f64,
    pred_p_worst_mm: f64,
    pred_phi_rms_deg: f64,
    /// RMS of measured - predicted: P (mm) and phi (deg).
    dev_p_mm: f64,
    dev_phi_deg: f64,
}

impl Figures {
    fn measured(&self) -> String {
        format!(
            "P {:.3} mm RMS, worst {:.3} mm; phi {:.4} deg RMS",
            self.p_rms_mm, self.p_worst_mm, self.phi_rms_deg
        )
    }

    /// Prints the FIGURE line: the measurement, then what the geometry predicts.
    fn print(&self, case: &str, setting: &str) {
        figure(
            "error sources",
            case,
            setting,
            &format!(
                "{} (geometry predicts {:.3} / {:.3} mm, {:.4} deg)",
                self.measured(),
                self.pred_p_rms_mm,
                self.pred_p_worst_mm,
                self.pred_phi_rms_deg
            ),
        );
        eprintln!(
            "  {case}: measured - predicted {:.3} mm, {:.4} deg RMS",
            self.dev_p_mm, self.dev_phi_deg
        );
    }

    /// Asserts the regression bounds (P RMS, P worst in mm, phi RMS in deg) and the
    /// agreement with the prediction (RMS of measured - predicted, mm and deg).
    fn assert_within(&self, case: &str, bounds: (f64, f64, f64), agree: (f64, f64)) {
        let (p, w, a) = bounds;
        assert!(
            self.p_rms_mm <= p && self.p_worst_mm <= w && self.phi_rms_deg <= a,
            "{case}: {} beyond the bounds {p} mm RMS, {w} mm worst, {a} deg RMS",
            self.measured()
        );
        assert!(
            self.dev_p_mm <= agree.0 && self.dev_phi_deg <= agree.1,
            "{case}: measured {self:?} disagrees with the geometry by {:.3} mm, {:.4} deg RMS \
             (allowed {} mm, {} deg)",
            self.dev_p_mm,
            self.dev_phi_deg,
            agree.0,
            agree.1
        );
    }
}

/// 2-D rigid fit of the model square `model` (centred) onto `pts`, as docs/conventions.md
/// section 3 states it: (centre x, centre y, yaw in deg).
fn fit_square(model: &[(f64, f64); 4], pts: &[(f64, f64); 4]) -> (f64, f64, f64) {
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / 4.0;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / 4.0;
    let (mut num, mut den) = (0.0, 0.0);
    for (&(a, b), &(x, y)) in model.iter().zip(pts) {
        let (x, y) = (x - mx, y - my);
        num += a * y - b * x;
        den += a * x + b * y;
    }
    (mx, my, num.atan2(den).to_degrees())
}

/// The plate's true pose (body frame at the marker's real height -> floor), tilted about P
/// as `RobotLook` defines it.
fn plate_pose(t: &TruePose, height_m: f64, look: &RobotLook) -> Pose {
    Pose::from_parts(
        Vector3::new(t.x_p, t.y_p, height_m).into(),
        rot_z(t.phi_deg) * rot_x(look.tilt_x_deg) * rot_y(look.tilt_y_deg),
    )
}

/// What a perfect image-processing chain measures (x_p, y_p, phi): the marker's corners
/// where they really are (`plate`, body frame -> floor), seen from the true camera
/// centre `centre`; `to_est` maps the true floor frame into the frame the estimator takes
/// for the floor frame (identity for the true floor frame). Each corner's ray, from
/// `to_est(centre)` through `to_est(corner)`, meets that frame's plane
/// z = `robot.marker_height_m`, and a square is fitted to the four points.
fn ideal_pose(
    robot: &RobotSpec,
    plate: &Pose,
    centre: &Point3<f64>,
    to_est: &dyn Fn(&Point3<f64>) -> Point3<f64>,
) -> (f64, f64, f64) {
    let (mx, my, myaw) = robot.marker_pose(0.0, 0.0, 0.0);
    let body = marker_corners(mx, my, robot.marker_size_m, myaw);
    let c = to_est(centre);
    let h = robot.marker_height_m;
    let seen = body.map(|(u, v)| {
        let d = to_est(&(plate * Point3::new(u, v, 0.0))) - c;
        let s = (h - c.z) / d.z;
        (c.x + s * d.x, c.y + s * d.y)
    });
    let (x, y, yaw) = fit_square(&marker_corners(0.0, 0.0, robot.marker_size_m, 0.0), &seen);
    robot.body_pose(x, y, yaw)
}

/// Tracks `video` with `ground` and the file's robot, and scores it against the truth
/// and against `predicted` (one pose per true frame).
fn score(
    stand: &StandConfig,
    video: &Path,
    ground: &FloorFrame,
    truth: &[TruePose],
    predicted: &[(f64, f64, f64)],
) -> Figures {
    let (samples, report) = track(
        &FrameSource::Video(video.to_path_buf()),
        &Stand {
            floor: ground.clone(),
            ..stand.true_stand(&robot())
        },
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(report.frames, truth.len());
    assert_eq!(report.measured, truth.len(), "gaps: {:?}", report.gaps);
    figures(&samples, truth, predicted)
}

/// The measured samples against the truth and against the predicted poses, and the
/// predicted poses of the measured frames against the truth.
fn figures(samples: &[PoseSample], truth: &[TruePose], predicted: &[(f64, f64, f64)]) -> Figures {
    let measured = errors_against(samples, truth);
    let truth = timed(truth);
    let predicted: Vec<TimedPose> = truth
        .iter()
        .zip(predicted)
        .map(|(t, &(x_p, y_p, phi_deg))| TimedPose {
            time_s: t.time_s,
            x_p,
            y_p,
            phi_deg,
        })
        .collect();
    let deviation = errors_by_frame(samples, &predicted);
    let mut prediction = TrajectoryErrors::default();
    for s in samples {
        let k = s.frame as usize;
        prediction.add(&predicted[k], &truth[k]);
    }
    Figures {
        p_rms_mm: measured.position_rms_mm().unwrap(),
        p_worst_mm: measured.position_max_mm().unwrap(),
        phi_rms_deg: measured.heading_rms_deg().unwrap(),
        pred_p_rms_mm: prediction.position_rms_mm().unwrap(),
        pred_p_worst_mm: prediction.position_max_mm().unwrap(),
        pred_phi_rms_deg: prediction.heading_rms_deg().unwrap(),
        dev_p_mm: deviation.position_rms_mm().unwrap(),
        dev_phi_deg: deviation.heading_rms_deg().unwrap(),
    }
}

/// The predicted poses of a run rendered with the plate at `height_m` and `look`, seen
/// through `to_est`.
fn predict(
    stand: &StandConfig,
    truth: &[TruePose],
    height_m: f64,
    look: &RobotLook,
    to_est: &dyn Fn(&Point3<f64>) -> Point3<f64>,
) -> Vec<(f64, f64, f64)> {
    let centre: Point3<f64> = stand.true_floor_frame().camera_centre_m().into();
    let robot = robot();
    truth
        .iter()
        .map(|t| ideal_pose(&robot, &plate_pose(t, height_m, look), &centre, to_est))
        .collect()
}

/// Renders the run as `scene`.
fn render(stand: &StandConfig, scene: &Scene, truth: &[TruePose], path: &Path) {
    render_video(stand, scene, truth, &|_, _| vec![], path);
}

const SETTING: &str = "4K, 20 frames of a 45 deg run";

#[test]
fn reference_and_sheet_printed_0_5_percent_too_large() {
    let stand = StandConfig::default();
    let cam = stand.camera();
    let truth = truth();
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("true.mp4");
    render(&stand, &Scene::of(&stand), &truth, &video);
    let h = robot().marker_height_m;
    let flat = RobotLook::default();
    let id = |p: &Point3<f64>| *p;

    // 5. Everything true: the image-processing floor.
    let f = score(
        &stand,
        &video,
        &stand.true_floor_frame(),
        &truth,
        &predict(&stand, &truth, h, &flat, &id),
    );
    let case = "image-processing floor: everything true";
    f.print(
        case,
        &format!("{SETTING}; true camera and floor frame, flat plate at marker_height_m"),
    );
    // Measured 0.015 mm RMS, worst 0.031 mm, 0.0096 deg RMS.
    f.assert_within(case, (0.03, 0.07, 0.02), (0.03, 0.02));

    // The floor frame from the true sheet (the stand's own ground image), for comparison
    // with the scaled print below.
    let map = RayMap::new(&cam).unwrap();
    let sheet = sheet();
    let ground_of = |s: &SheetSpec, seed: u64| {
        let img = render_sheets(&stand, &map, &[(s, ORIGIN)], seed).unwrap();
        omnitrack::calib::floor_frame::floor_frame_from_sheet(
            &cam,
            &sheet,
            &[("ground".into(), img)],
        )
        .unwrap()
    };
    let true_sheet_ground = ground_of(&sheet, 1);
    // The sheet file's thickness_m is the renderer's 0.5 mm: the floor frame found is
    // the floor's, and the geometry predicts no error from it.
    assert_eq!(sheet.thickness_m, SHEET_Z_M);
    let f = score(
        &stand,
        &video,
        &true_sheet_ground,
        &truth,
        &predict(&stand, &truth, h, &flat, &id),
    );
    let case = "floor frame from the A0 sheet";
    f.print(
        case,
        &format!("{SETTING}; true camera, floor frame from the ground image of the true sheet"),
    );
    // Measured 0.042 mm RMS, worst 0.059 mm, 0.0090 deg: the floor frame's own error
    // (before the sheet's thickness was modelled, its 0.5 mm lift added 0.094 mm RMS).
    f.assert_within(case, (0.085, 0.12, 0.02), (0.085, 0.02));

    // 3a. The sheet printed 0.5 % too large, used for the floor frame: a print s times
    // too large at distance D looks exactly like the nominal sheet at D / s, so the floor
    // frame found is the true one shrunk by 1/s about the sheet's origin (the camera
    // centre at C / s). Tracking with it puts P at about X / s, 0.5 % of its distance
    // from the sheet's origin (the field's corner) too close to it; phi is unchanged.
    let s = 1.005;
    let scaled = sheet.scaled(s);
    let scaled_ground = ground_of(&scaled, 1);
    // The similarity about the sheet's origin on its face (z = thickness), which a
    // thicker print does not move.
    let shrunk = |p: &Point3<f64>| Point3::new(p.x / s, p.y / s, SHEET_Z_M + (p.z - SHEET_Z_M) / s);
    let f = score(
        &stand,
        &video,
        &scaled_ground,
        &truth,
        &predict(&stand, &truth, h, &flat, &shrunk),
    );
    let case = "A0 sheet printed 0.5 % too large: floor frame, then tracking";
    f.print(
        case,
        &format!("{SETTING}; floor frame from the scaled sheet's ground image"),
    );
    // Measured 10.3 mm RMS, worst 14.3 mm, 0.0090 deg; the prediction within 0.02 mm.
    f.assert_within(case, (21.0, 29.0, 0.02), (0.04, 0.02));
    // The closed form (the sheet's thickness left out): P' - P = -(1 - 1/s) (X + h (X - C) /
    // (C_z - h)), X the marker's floor position, C the camera centre.
    let c = stand.true_floor_frame().camera_centre_m();
    let closed = 1e3
        * rms(truth.iter().map(|t| {
            let k = h / (c.z - h);
            (1.0 - 1.0 / s) * (t.x_p + k * (t.x_p - c.x)).hypot(t.y_p + k * (t.y_p - c.y))
        }));
    eprintln!("  closed form (1 - 1/s) |X + h (X - C) / (C_z - h)|: {closed:.3} mm RMS");
    assert!(
        (f.p_rms_mm - closed).abs() < 0.2,
        "{case}: {} mm RMS against the closed form's {closed} mm",
        f.p_rms_mm
    );

    // 3b. The check of that print, with the floor frame from a true sheet: the best rigid
    // fit of the nominal layout onto a layout s times larger leaves each marker
    // (s - 1) |m - centroid| off, 2.0 mm for the farthest marker (0.40 m from the centroid);
    // no orientation error. With the floor frame from the same scaled sheet, the check
    // measures the sheet exactly at its nominal size (both are shrunk by 1/s): it cannot
    // see the print's scale at all.
    let placements = sheet_placements(&sheet, 6, stand.field_m);
    let images: Vec<(String, opencv::core::Mat)> = placements
        .iter()
        .enumerate()
        .map(|(k, pl)| {
            let img = render_sheets(&stand, &map, &[(&scaled, *pl)], 20 + k as u64).unwrap();
            (format!("scaled_{k}"), img)
        })
        .collect();
    let (cx, cy) = {
        let n = sheet.markers.len() as f64;
        (
            sheet.markers.iter().map(|m| m.x_m).sum::<f64>() / n,
            sheet.markers.iter().map(|m| m.y_m).sum::<f64>() / n,
        )
    };
    let r: Vec<f64> = sheet
        .markers
        .iter()
        .map(|m| (s - 1.0) * (m.x_m - cx).hypot(m.y_m - cy))
        .collect();
    let pred_max_mm = r.iter().cloned().fold(0.0, f64::max) * 1e3;
    let pred_rms_mm = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt() * 1e3;
    for (ground, name, what) in [
        (&true_sheet_ground, "floor frame from a true sheet", "true"),
        (&scaled_ground, "floor frame from the same sheet", "same"),
    ] {
        let rep = check_images(&cam, Some(ground), &sheet, &images, 0.002, 0.1).unwrap();
        assert_eq!(rep.overall.images_measured, 6);
        let e = &rep.overall.errors;
        let (max_mm, rms_mm, ang) = (
            e.pos_err_max_m * 1e3,
            e.pos_err_rms_m * 1e3,
            e.ang_err_max_deg,
        );
        let (pm, pr) = if what == "true" {
            (pred_max_mm, pred_rms_mm)
        } else {
            (0.0, 0.0)
        };
        let case = format!("A0 sheet printed 0.5 % too large: check, {name}");
        figure(
            "error sources",
            &case,
            "4K, 6 placements across the field",
            &format!(
                "position max {max_mm:.3} mm, RMS {rms_mm:.3} mm; orientation max {ang:.4} deg \
                 (geometry predicts {pm:.3} / {pr:.3} mm, 0 deg)"
            ),
        );
        if what == "true" {
            // Measured 2.009 mm max, 1.741 mm RMS, 0.026 deg: the check sees the print's
            // scale, as the geometry says, to 0.03 mm.
            assert!(max_mm <= 4.0 && rms_mm <= 3.5 && ang <= 0.06, "{case}");
            assert!(
                (max_mm - pm).abs() <= 0.1 && (rms_mm - pr).abs() <= 0.1,
                "{case}: {max_mm} / {rms_mm} mm against the geometry's {pm} / {pr} mm"
            );
        } else {
            // Measured 0.021 mm max, 0.026 deg: the check is blind to the scale of the
            // sheet that gave the floor frame (the figure is the check's own floor).
            assert!(max_mm <= 0.05 && rms_mm <= 0.03 && ang <= 0.06, "{case}");
        }
    }
}

#[test]
fn marker_height_5_mm_off() {
    // 1. The marker 5 mm higher than robot.toml says: rendered at 0.355 m, tracked on the
    // plane at 0.350 m. Each corner's ray meets the assumed plane dh / (C_z - h - dh)
    // times its horizontal distance r from the camera's nadir farther out: P moves
    // radially by 5 mm * r / 3.715 m (the camera is 3.72 m above the marker), a
    // homothety about the nadir, so phi is unchanged.
    let stand = StandConfig::default();
    let truth = truth();
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("high.mp4");
    let mut real = robot();
    real.marker_height_m += 0.005;
    let flat = RobotLook::default();
    let scene = Scene {
        robot: real.clone(),
        ..Scene::of(&stand)
    };
    render(&stand, &scene, &truth, &video);
    let id = |p: &Point3<f64>| *p;
    let pred = predict(&stand, &truth, real.marker_height_m, &flat, &id);
    let f = score(&stand, &video, &stand.true_floor_frame(), &truth, &pred);
    let case = "marker height 5 mm off";
    f.print(
        case,
        &format!("{SETTING}; marker at 0.355 m, robot.toml says 0.350 m; true camera"),
    );
    // The closed form: |shift| = 5 mm * r / (C_z - h - dh), r from the nadir.
    let c = stand.true_floor_frame().camera_centre_m();
    let closed = 1e3
        * rms(truth
            .iter()
            .map(|t| 0.005 * (t.x_p - c.x).hypot(t.y_p - c.y) / (c.z - real.marker_height_m)));
    eprintln!("  closed form 5 mm * r / 3.715 m: {closed:.3} mm RMS");
    // Measured 0.931 mm RMS, worst 1.361 mm, 0.0083 deg; the prediction within 0.016 mm.
    f.assert_within(case, (1.9, 2.8, 0.02), (0.05, 0.02));
    assert!(
        (f.p_rms_mm - closed).abs() < 0.05,
        "{case}: {} mm RMS against the closed form's {closed} mm",
        f.p_rms_mm
    );
}

#[test]
fn plate_tilted_1_deg() {
    // 2. The top plate tilted by 1 deg about an axis in the plate through P (body x, then
    // body y). The marker's centre stays where it is, but its edges rise and fall by
    // 75 mm * sin 1 deg = 1.3 mm; seen from a camera at horizontal distance d from the
    // marker, the raised edge shifts away from the nadir and the lowered one towards it:
    // a shear whose rotation part is a yaw error of -sin(1 deg) d_axis / (2 (C_z - h)),
    // d_axis the component of d along the tilt axis (0.13 deg at 1 m). P moves only by
    // sin(1 deg) (75 mm)^2 / (C_z - h) = 0.026 mm.
    let stand = StandConfig::default();
    let truth = truth();
    let dir = tempfile::tempdir().unwrap();
    let r = robot();
    for (axis, look) in [
        (
            "x",
            RobotLook {
                tilt_x_deg: 1.0,
                ..RobotLook::default()
            },
        ),
        (
            "y",
            RobotLook {
                tilt_y_deg: 1.0,
                ..RobotLook::default()
            },
        ),
    ] {
        let video = dir.path().join(format!("tilt_{axis}.mp4"));
        let scene = Scene {
            robot: r.clone(),
            look: look.clone(),
            ..Scene::of(&stand)
        };
        render(&stand, &scene, &truth, &video);
        let id = |p: &Point3<f64>| *p;
        let pred = predict(&stand, &truth, r.marker_height_m, &look, &id);
        let f = score(&stand, &video, &stand.true_floor_frame(), &truth, &pred);
        let case = format!("plate tilted 1 deg about body {axis}");
        f.print(
            &case,
            &format!("{SETTING}; true camera, plate at marker_height_m tilted about P"),
        );
        // Measured (x, y): 0.028 / 0.031 mm RMS, worst 0.052 / 0.054 mm, phi 0.0705 /
        // 0.0702 deg RMS; the prediction within 0.016 mm, 0.015 deg.
        f.assert_within(&case, (0.07, 0.11, 0.15), (0.05, 0.03));
        // The closed form of the yaw error, first order in the tilt.
        let c = stand.true_floor_frame().camera_centre_m();
        let closed = rms(truth.iter().map(|t| {
            let (sn, cs) = t.phi_deg.to_radians().sin_cos();
            let (dx, dy) = (t.x_p - c.x, t.y_p - c.y);
            // The marker's offset from the nadir along the tilt axis (body x or y).
            let along = if axis == "x" {
                cs * dx + sn * dy
            } else {
                -sn * dx + cs * dy
            };
            (-1f64.to_radians().sin() * along / (2.0 * (c.z - r.marker_height_m))).to_degrees()
        }));
        eprintln!("  closed form sin(1 deg) d_axis / (2 (C_z - h)): {closed:.4} deg RMS");
        assert!(
            (f.pred_phi_rms_deg - closed).abs() < 0.05 * closed && f.phi_rms_deg > 0.8 * closed,
            "{case}: phi {} (geometry {}) against the closed form's {closed} deg RMS",
            f.phi_rms_deg,
            f.pred_phi_rms_deg
        );
    }
}

#[test]
fn camera_bumped_0_1_deg_after_the_ground_image() {
    // 4. The camera turned by 0.1 deg about an axis through its centre after the floor
    // frame was found (the true one here): the tracker reads every ray 0.1 deg off.
    // About a horizontal axis (floor x) the marker plane, 3.72 m below, appears shifted by
    // 3.72 m * 0.1 deg = 6.5 mm (more away from the nadir), with almost no yaw error;
    // about the vertical, the field appears turned by 0.1 deg about the nadir: phi is
    // 0.1 deg off and P by r * 0.1 deg, r from the nadir.
    let stand = StandConfig::default();
    let truth = truth();
    let dir = tempfile::tempdir().unwrap();
    let f2c = stand.floor_to_camera();
    let c2f = f2c.inverse();
    let centre = Point3::from(c2f.translation.vector);
    for (axis, bump) in [
        ("floor x (tilt)", rot_x(0.1)),
        ("the vertical (turn)", rot_z(0.1)),
    ] {
        let bumped = Pose::from_parts(c2f.translation, bump * c2f.rotation).inverse();
        let video = dir.path().join(format!("bump_{}.mp4", &axis[..5]));
        let scene = Scene {
            floor_to_camera: bumped,
            ..Scene::of(&stand)
        };
        render(&stand, &scene, &truth, &video);
        // The bumped camera sees X where the camera before the bump saw
        // C + B^-1 (X - C).
        let inv: Rotation3<f64> = bump.inverse();
        let seen_before = move |p: &Point3<f64>| centre + inv * (p - centre);
        let pred = predict(
            &stand,
            &truth,
            robot().marker_height_m,
            &RobotLook::default(),
            &seen_before,
        );
        let f = score(&stand, &video, &stand.true_floor_frame(), &truth, &pred);
        let case = format!("camera bumped 0.1 deg about {axis}");
        f.print(
            &case,
            &format!("{SETTING}; runs from the bumped camera, tracked with the floor frame from before the bump (the true one)"),
        );
        // Closed forms, first order in the bump delta: about floor x a ray (a, b, -1)
        // (a, b the offsets over the height) meets the plane H delta sqrt((1 + b^2)^2 +
        // (a b)^2) away; about the vertical, P turns about the nadir (r delta) and phi by
        // delta.
        let hh = centre.z - robot().marker_height_m;
        let delta = 0.1f64.to_radians();
        let (closed_p, closed_phi) = if axis.starts_with("floor x") {
            let p = rms(truth.iter().map(|t| {
                let (a, b) = ((t.x_p - centre.x) / hh, (t.y_p - centre.y) / hh);
                hh * delta * ((1.0 + b * b).powi(2) + (a * b).powi(2)).sqrt()
            }));
            (p, 0.0)
        } else {
            let p = rms(truth
                .iter()
                .map(|t| delta * (t.x_p - centre.x).hypot(t.y_p - centre.y)));
            (p, 0.1)
        };
        let closed_p = closed_p * 1e3;
        eprintln!("  closed form: {closed_p:.3} mm, {closed_phi:.3} deg RMS");
        assert!(
            (f.p_rms_mm - closed_p).abs() < 0.05 && (f.phi_rms_deg - closed_phi).abs() < 0.02,
            "{case}: {} against the closed form's {closed_p} mm, {closed_phi} deg RMS",
            f.measured()
        );
        // Measured (floor x, vertical): 6.494 / 1.218 mm RMS, worst 6.512 / 1.765 mm, phi
        // 0.0148 / 0.1009 deg RMS; the prediction within 0.014 mm, 0.011 deg.
        let bounds = if axis.starts_with("floor x") {
            (13.0, 14.0, 0.03)
        } else {
            (2.5, 3.6, 0.2)
        };
        f.assert_within(&case, bounds, (0.05, 0.03));
    }
}
