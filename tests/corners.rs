//! Marker corners against the simulated stand's ground truth: cornerSubPix (the
//! detector's fallback) and the edge fit on the same rendered markers at angles from 0 to
//! 90 deg, and whole markers at the image border (measured, as accurately as in the
//! centre) or cut by it (not measured).

mod common {
    pub mod figure;
    pub mod render;
    pub mod stand;
}
use common::figure::figure;
use common::render::Scene;
use common::stand::robot;
use omnitrack::detect::{refine_corners, DetectorOptions, MarkerDetector};
use omnitrack::model::targets::dictionary::dictionary_by_name;
use omnitrack::model::targets::sheet::marker_corners;
use omnitrack::model::trajectory::wrap_deg;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::{frame_to_mat, RunRenderer};
use omnitrack::sim::stand::StandConfig;
use omnitrack::track::plane::{planar_marker_pose, PlaneProjector};
use omnitrack::track::tracker::Tracker;
use opencv::core::{Point2f, Vector};
use opencv::prelude::*;
use std::sync::Arc;

/// The renderer of the stand's robot on its floor (no video: frames in memory).
fn renderer(stand: &StandConfig) -> RunRenderer {
    let map = Arc::new(RayMap::new(&stand.camera()).unwrap());
    common::render::renderer(stand, &Scene::of(stand), map)
}

/// The image point (px) of the floor-frame point (x, y) at the marker's height.
fn project(stand: &StandConfig, x: f64, y: f64) -> (f64, f64) {
    let h = robot().marker_height_m;
    let p = (stand.floor_to_camera() * nalgebra::Point3::new(x, y, h)).coords;
    stand.camera().project_camera_point(&p)
}

/// The robot's pose (x_p, y_p) that puts its marker's centre at image point `target`
/// (Newton's method on the projection).
fn pose_at_pixel(stand: &StandConfig, target: (f64, f64), phi_deg: f64) -> (f64, f64) {
    let robot = robot();
    let centre = |x: f64, y: f64| {
        let (mx, my, _) = robot.marker_pose(x, y, phi_deg);
        project(stand, mx, my)
    };
    let (mut x, mut y) = (0.5 * stand.field_m.0, 0.5 * stand.field_m.1);
    for _ in 0..20 {
        let e = 1e-4;
        let p = centre(x, y);
        let (px, py) = (centre(x + e, y), centre(x, y + e));
        let (a, b, c, d) = (
            (px.0 - p.0) / e,
            (py.0 - p.0) / e,
            (px.1 - p.1) / e,
            (py.1 - p.1) / e,
        );
        let (r0, r1) = (target.0 - p.0, target.1 - p.1);
        let det = a * d - b * c;
        x += (d * r0 - b * r1) / det;
        y += (a * r1 - c * r0) / det;
    }
    (x, y)
}

#[derive(Debug, Clone, Copy)]
enum Border {
    Top,
    Bottom,
    Left,
    Right,
}

/// How far (px) the marker's black square lies inside the image at the given border: the
/// least distance of its outline (the projected square, 50 points a side, so the curve
/// the lens gives its sides counts) from the image's outer edge at that border; negative
/// when the square is cut by it.
fn inset_px(stand: &StandConfig, border: Border, x_p: f64, y_p: f64, phi_deg: f64) -> f64 {
    let robot = robot();
    let (mx, my, myaw) = robot.marker_pose(x_p, y_p, phi_deg);
    let c = marker_corners(mx, my, robot.marker_size_m, myaw);
    let (w, h) = (stand.width as f64, stand.height as f64);
    let mut least = f64::INFINITY;
    for k in 0..4 {
        let (a, b) = (c[k], c[(k + 1) % 4]);
        for s in 0..50 {
            let t = s as f64 / 50.0;
            let (u, v) = project(stand, a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            let d = match border {
                Border::Top => v + 0.5,
                Border::Bottom => h - 0.5 - v,
                Border::Left => u + 0.5,
                Border::Right => w - 0.5 - u,
            };
            least = least.min(d);
        }
    }
    least
}

/// The robot's pose with its marker's black square `inset` px inside the image at
/// `border` (negative: cut by it), half way along that border, heading `phi_deg`.
fn pose_at_border(stand: &StandConfig, border: Border, inset: f64, phi_deg: f64) -> (f64, f64) {
    let (w, h) = (stand.width as f64, stand.height as f64);
    // From the centre of the image towards the border, by bisection on the marker centre's
    // image position.
    let (from, to) = match border {
        Border::Top => ((0.5 * w, 0.5 * h), (0.5 * w, -0.2 * h)),
        Border::Bottom => ((0.5 * w, 0.5 * h), (0.5 * w, 1.2 * h)),
        Border::Left => ((0.5 * w, 0.5 * h), (-0.2 * w, 0.5 * h)),
        Border::Right => ((0.5 * w, 0.5 * h), (1.2 * w, 0.5 * h)),
    };
    let at = |s: f64| {
        let p = (from.0 + s * (to.0 - from.0), from.1 + s * (to.1 - from.1));
        pose_at_pixel(stand, p, phi_deg)
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        let (x, y) = at(mid);
        if inset_px(stand, border, x, y, phi_deg) > inset {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(0.5 * (lo + hi))
}

/// Tracks one still frame of the robot at (x_p, y_p, phi_deg) with a fresh tracker (a
/// whole-frame search, as on a run's first frame): the position (mm) and heading (deg)
/// errors when it is measured, and whether the frame was counted as untrusted.
fn track_still(
    stand: &StandConfig,
    rr: &mut RunRenderer,
    pose: (f64, f64, f64),
    seed: u64,
) -> (Option<(f64, f64)>, bool) {
    let cam = stand.camera();
    let frame = rr.frame(pose.0, pose.1, pose.2, seed).unwrap();
    let img = frame_to_mat(frame, cam.width, cam.height).unwrap();
    let mut tracker = Tracker::new(&stand.true_stand(&robot()), None).unwrap();
    let m = tracker.process(&img).unwrap();
    let err = m.map(|m| {
        (
            1000.0 * (m.x_p - pose.0).hypot(m.y_p - pose.1),
            wrap_deg(m.phi_deg - pose.2),
        )
    });
    (err, tracker.untrusted_frames > 0)
}

#[test]
fn whole_markers_at_the_image_border_are_measured_cut_ones_are_not() {
    // 4K, the robot's 150 mm marker (about 120 px, 20 px cells): its black square 4 to
    // 30 px inside each border of the image, its white margin (24 px) and plate cut by it.
    let stand = StandConfig::default();
    let mut rr = renderer(&stand);
    let phis = [3.0, 30.0];
    // The same marker in the centre of the image: the reference accuracy.
    let (mut se, mut sa, mut n) = (0.0, 0.0, 0.0);
    for (k, &phi) in phis.iter().enumerate() {
        for seed in 0..6u64 {
            let (x, y) = pose_at_pixel(
                &stand,
                (0.5 * stand.width as f64, 0.5 * stand.height as f64),
                phi,
            );
            let (err, _) = track_still(&stand, &mut rr, (x, y, phi), 10 * k as u64 + seed);
            let (e, a) = err.expect("the marker in the centre is measured");
            se += e * e;
            sa += a * a;
            n += 1.0;
        }
    }
    let (centre_mm, centre_deg) = ((se / n).sqrt(), (sa / n).sqrt());
    figure(
        "corner accuracy",
        "marker in the image centre: P, phi RMS",
        "4K, 150 mm marker, yaw 3 and 30 deg, 12 stills",
        &format!("{centre_mm:.3} mm, {centre_deg:.4} deg"),
    );
    let insets = [4.0, 8.0, 12.0, 20.0, 30.0];
    let (mut worst_mm, mut worst_deg) = (0.0f64, 0.0f64);
    let (mut se, mut sa, mut n) = (0.0, 0.0, 0.0);
    let mut lost = Vec::new();
    // Per inset: sums of squared position (mm) and heading (deg) errors, and the count.
    let mut per_inset = [(0.0, 0.0, 0.0); 5];
    for border in [Border::Top, Border::Bottom, Border::Left, Border::Right] {
        for (k, &phi) in phis.iter().enumerate() {
            for (j, &inset) in insets.iter().enumerate() {
                let (x, y) = pose_at_border(&stand, border, inset, phi);
                let seed = 100 + 10 * k as u64 + j as u64;
                let (err, untrusted) = track_still(&stand, &mut rr, (x, y, phi), seed);
                eprintln!(
                    "{border:?} border, black square {inset} px inside, yaw {phi} deg: {err:?}{}",
                    if untrusted { " (untrusted)" } else { "" }
                );
                let Some((e, a)) = err else {
                    lost.push(format!("{border:?} {inset} px yaw {phi}"));
                    continue;
                };
                worst_mm = worst_mm.max(e);
                worst_deg = worst_deg.max(a.abs());
                se += e * e;
                sa += a * a;
                n += 1.0;
                per_inset[j].0 += e * e;
                per_inset[j].1 += a * a;
                per_inset[j].2 += 1.0;
            }
        }
    }
    for (&inset, &(e, a, n)) in insets.iter().zip(&per_inset) {
        figure(
            "corner accuracy",
            "marker at the image border: P, phi RMS",
            &format!("4K, black square {inset} px inside, 4 borders x yaw 3 and 30 deg"),
            &format!("{:.3} mm, {:.4} deg", (e / n).sqrt(), (a / n).sqrt()),
        );
    }
    assert!(lost.is_empty(), "whole markers not measured: {lost:?}");
    let (border_mm, border_deg) = ((se / n).sqrt(), (sa / n).sqrt());
    figure(
        "corner accuracy",
        "marker 4-30 px from the image border: P, phi RMS (worst)",
        "4K, each border, yaw 3 and 30 deg, 40 stills",
        &format!(
            "{border_mm:.3} mm, {border_deg:.4} deg (worst {worst_mm:.3} mm, {worst_deg:.4} deg)"
        ),
    );
    // Regression guards at about 2x today's figures (RMS 0.016 mm, 0.0128 deg; one
    // still's worst 0.028 mm, 0.0442 deg; the centre's RMS 0.009 mm, 0.0112 deg): errors
    // near the border are larger wherever the marker is there (30 px inside as 4 px),
    // from where it is in the image, not from the border's cut.
    assert!(
        border_mm < 0.032 && border_deg < 0.026,
        "border {border_mm} mm, {border_deg} deg (centre {centre_mm} mm, {centre_deg} deg)"
    );
    assert!(
        worst_mm < 0.056 && worst_deg < 0.09,
        "worst {worst_mm} mm, {worst_deg} deg (centre {centre_mm} mm, {centre_deg} deg)"
    );

    // A black square cut by the border is not measured.
    for border in [Border::Top, Border::Bottom, Border::Left, Border::Right] {
        for &phi in &phis {
            for inset in [-3.0, -12.0] {
                let (x, y) = pose_at_border(&stand, border, inset, phi);
                let (err, untrusted) = track_still(&stand, &mut rr, (x, y, phi), 7);
                eprintln!(
                    "{border:?} border, black square cut by {} px, yaw {phi} deg: {err:?}{}",
                    -inset,
                    if untrusted { " (untrusted)" } else { "" }
                );
                assert!(
                    err.is_none(),
                    "{border:?} border, black square cut by {} px, yaw {phi}: measured",
                    -inset
                );
            }
        }
    }
}

/// Per-angle corner errors of one corner method, summed over stills.
#[derive(Default, Clone, Copy)]
struct CornerErrors {
    /// Sum of the corners' error components along the marker's rotation (px, clockwise
    /// on screen positive): a bias here turns the marker.
    tangential: f64,
    /// Sum of the squared corner errors (px^2).
    squared: f64,
    /// Sum of the yaw errors of the plane-constrained pose (deg).
    yaw: f64,
    corners: usize,
    stills: usize,
}

impl CornerErrors {
    fn add(
        &mut self,
        found: &[(f64, f64); 4],
        truth: &[(f64, f64); 4],
        proj: &mut PlaneProjector,
        phi_deg: f64,
        buf: &mut Vec<(f64, f64)>,
    ) {
        let robot = robot();
        let c = truth.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let c = (c.0 / 4.0, c.1 / 4.0);
        for &f in found {
            // The true corner nearest to the found one.
            let t = *truth
                .iter()
                .min_by(|a, b| {
                    let da = (a.0 - f.0).hypot(a.1 - f.1);
                    let db = (b.0 - f.0).hypot(b.1 - f.1);
                    da.total_cmp(&db)
                })
                .unwrap();
            let (ex, ey) = (f.0 - t.0, f.1 - t.1);
            let (rx, ry) = (t.0 - c.0, t.1 - c.1);
            let r = rx.hypot(ry);
            // Image y points down: (-ry, rx) turns clockwise on screen.
            self.tangential += (-ry * ex + rx * ey) / r;
            self.squared += ex * ex + ey * ey;
            self.corners += 1;
        }
        let pose = planar_marker_pose(proj, found, robot.marker_size_m, robot.marker_height_m, buf)
            .unwrap();
        let (_, _, yaw) = robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
        self.yaw += wrap_deg(yaw - phi_deg);
        self.stills += 1;
    }

    fn bias_px(&self) -> f64 {
        self.tangential / self.corners as f64
    }

    fn rms_px(&self) -> f64 {
        (self.squared / self.corners as f64).sqrt()
    }

    fn yaw_deg(&self) -> f64 {
        self.yaw / self.stills as f64
    }
}

#[test]
fn edge_fit_removes_the_angle_dependent_bias_of_corner_subpix() {
    // 1080p: the robot's marker is about 60 px (10 px cells). The same stills through
    // both corner methods: cornerSubPix as the detector's fallback runs it (from
    // OpenCV's pixel-level quad, half window half a cell) and the edge fit (the
    // detector's default, with the camera).
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let mut rr = renderer(&stand);
    let robot = robot();
    let dict = dictionary_by_name(&robot.dictionary).unwrap();
    let cells = (dict.marker_size() + 2) as f64;
    let mut edge = MarkerDetector::new(&dict, DetectorOptions::default()).unwrap();
    edge.set_camera(&cam).unwrap();
    let raw_opts = DetectorOptions {
        refine_below_side_px: 0.0,
        ..DetectorOptions::default()
    };
    let mut raw = MarkerDetector::new(&dict, raw_opts).unwrap();
    let mut proj = PlaneProjector::new(&cam, &stand.true_floor_frame()).unwrap();
    let mut buf = Vec::new();
    let (mut csp_all, mut edge_all) = (CornerErrors::default(), CornerErrors::default());
    let mut rows = Vec::new();
    for angle in (0..=90).step_by(10) {
        let phi = angle as f64;
        let (mut csp, mut fit) = (CornerErrors::default(), CornerErrors::default());
        for seed in 0..8u64 {
            // Sub-pixel positions spread over the pixel grid, near the image centre.
            let target = (
                960.0 + 0.37 * seed as f64 + 3.0 * (seed % 3) as f64,
                540.0 + 0.61 * seed as f64 - 2.0 * (seed % 2) as f64,
            );
            let (x, y) = pose_at_pixel(&stand, target, phi);
            let truth = rr.true_marker_corners_px(x, y, phi);
            let frame = rr
                .frame(x, y, phi, 1000 + 10 * angle as u64 + seed)
                .unwrap();
            let img = frame_to_mat(frame, cam.width, cam.height).unwrap();
            let m = *raw
                .detect(&img, (0, 0))
                .unwrap()
                .iter()
                .find(|m| m.id == robot.marker_id)
                .unwrap();
            let mut pts: Vector<Point2f> = m
                .corners_px
                .iter()
                .map(|&(u, v)| Point2f::new(u as f32, v as f32))
                .collect();
            let win = ((0.5 * m.side_px() / cells).floor() as i32).clamp(2, 12);
            refine_corners(&img, &mut pts, win).unwrap();
            let mut sub = [(0.0, 0.0); 4];
            for (k, p) in pts.iter().enumerate() {
                sub[k] = (p.x as f64, p.y as f64);
            }
            csp.add(&sub, &truth, &mut proj, phi, &mut buf);
            let e = *edge
                .detect(&img, (0, 0))
                .unwrap()
                .iter()
                .find(|m| m.id == robot.marker_id)
                .unwrap();
            fit.add(&e.corners_px, &truth, &mut proj, phi, &mut buf);
        }
        figure(
            "corner accuracy",
            "rotation bias of the corners (px along the marker's turn), cornerSubPix / edge fit",
            &format!("1080p, 60 px marker at {angle} deg, 8 stills"),
            &format!(
                "{:+.3} px / {:+.3} px (yaw {:+.3} / {:+.3} deg; corner RMS {:.3} / {:.3} px)",
                csp.bias_px(),
                fit.bias_px(),
                csp.yaw_deg(),
                fit.yaw_deg(),
                csp.rms_px(),
                fit.rms_px()
            ),
        );
        rows.push((angle, csp.bias_px(), fit.bias_px()));
        for (all, one) in [(&mut csp_all, csp), (&mut edge_all, fit)] {
            all.tangential += one.tangential.abs();
            all.squared += one.squared;
            all.yaw += one.yaw.abs();
            all.corners += one.corners;
            all.stills += one.stills;
        }
    }
    let worst =
        |f: fn(&(i32, f64, f64)) -> f64| rows.iter().map(f).fold(0.0f64, |m, v| m.max(v.abs()));
    let (csp_worst, edge_worst) = (worst(|r| r.1), worst(|r| r.2));
    figure(
        "corner accuracy",
        "worst rotation bias over angles 0..90 deg, cornerSubPix / edge fit",
        "1080p, 60 px marker, 10 angles x 8 stills",
        &format!(
            "{csp_worst:.3} px / {edge_worst:.3} px (corner RMS {:.3} / {:.3} px)",
            csp_all.rms_px(),
            edge_all.rms_px()
        ),
    );
    // cornerSubPix: about a tenth of a pixel, turning the marker one way at some angles
    // and the other way at others.
    assert!(
        (0.05..0.25).contains(&csp_worst),
        "cornerSubPix bias {csp_worst} px"
    );
    assert!(
        rows.iter().any(|r| r.1 > 0.03) && rows.iter().any(|r| r.1 < -0.03),
        "cornerSubPix bias does not change sign with the angle: {rows:?}"
    );
    // The edge fit: several times smaller, at every angle.
    assert!(
        edge_worst < csp_worst / 3.0,
        "edge fit {edge_worst} px vs cornerSubPix {csp_worst} px"
    );
    assert!(edge_worst < 0.015, "edge fit {edge_worst} px");
    assert!(edge_all.rms_px() < csp_all.rms_px());
}
