//! `omnitrack check`: the stand's accuracy from images of the A0 sheet placed across the
//! field. Every marker's pose is measured with the same plane-constrained method as
//! tracking and compared with the sheet definition.
//!
//! # What is compared
//! With `--ground`, the sheet lies on the floor: every marker is measured on the plane
//! z = `thickness_m` (the sheet's face) of the floor frame. Without it, the sheet's plane is first fitted to all its
//! marker corners (solvePnP), and markers are measured on that plane. (Without a known
//! floor, the sheet's scale is not observable: a sheet printed 1 % too large, 1 % closer,
//! gives the same image. Use `--ground` to check scale.) The sheet's plane comes from the
//! same solver as the floor frame (`calib::floor_frame`).
//!
//! May use `io`, `model`, `detect`, `calib` and `track` (the plane-constrained pose).
//!
//! Per image, the definition's marker centres are fitted onto the measured ones by a best
//! rigid 2-D transform; each marker's position error is its residual after that fit and
//! its orientation error is measured yaw - (defined yaw + fitted rotation). Every pairwise
//! centre distance and relative orientation is compared as well. The verdict holds the
//! largest position and orientation errors against the tolerances.
//!
//! That fit is also where the sheet lay (`sheet_pose`, printed per image): with centres
//! spread over the whole sheet its yaw is pinned many times better than any one marker's
//! own (the sheet rows of docs/accuracy.md), so a sheet laid at a known place and angle
//! checks the stand's heading to that precision ([`placement_error`]).

use crate::model::camera::Camera;
use crate::model::floor_frame::FloorFrame;
use crate::model::targets::sheet::{SheetMarker, SheetSpec};
use crate::model::trajectory::wrap_deg;
use crate::track::plane::{apply_2d, fit_rigid_2d, PlanarMarkerPose, PlaneProjector};
use anyhow::{bail, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use serde::Serialize;

/// A measured sheet marker.
#[derive(Debug, Clone, Serialize)]
pub struct MeasuredMarker {
    /// Id.
    pub id: i32,
    /// Centre x (m): floor frame with a ground, else the fitted sheet frame.
    pub x_m: f64,
    /// Centre y (m).
    pub y_m: f64,
    /// Yaw (deg).
    pub yaw_deg: f64,
    /// Position error after the best rigid fit of the sheet (m).
    pub pos_err_m: f64,
    /// Orientation error after the fit (deg).
    pub ang_err_deg: f64,
    /// Corner-fit residual of the marker's square (mm).
    pub residual_mm: f64,
}

/// Errors of one image (or of all images).
#[derive(Debug, Clone, Serialize, Default)]
pub struct ErrorSummary {
    /// Largest position error (m).
    pub pos_err_max_m: f64,
    /// RMS position error (m).
    pub pos_err_rms_m: f64,
    /// Largest orientation error (deg).
    pub ang_err_max_deg: f64,
    /// RMS orientation error (deg).
    pub ang_err_rms_deg: f64,
    /// Largest error of a pairwise centre distance (m).
    pub pair_dist_err_max_m: f64,
    /// Largest error of a pairwise relative orientation (deg).
    pub pair_ang_err_max_deg: f64,
}

/// The check of one image.
#[derive(Debug, Clone, Serialize)]
pub struct ImageCheck {
    /// Image name.
    pub image: String,
    /// Measured markers.
    pub markers: Vec<MeasuredMarker>,
    /// Error figures; None when the sheet was not measured (see `note`): in JSON the
    /// same keys, null.
    #[serde(flatten, serialize_with = "errors_or_nulls")]
    pub errors: Option<ErrorSummary>,
    /// Sheet markers not found.
    pub missing: Vec<i32>,
    /// Set when the sheet was not found in the image.
    pub note: Option<String>,
    /// Where the sheet lay: the fitted transform sheet frame -> measurement frame
    /// (x_m, y_m, yaw_deg).
    pub sheet_pose: Option<[f64; 3]>,
}

/// Serializes an image's error figures, or the same keys with null values when there are
/// none (never zeros for a sheet that was not measured).
fn errors_or_nulls<S: serde::Serializer>(
    e: &Option<ErrorSummary>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Nulls {
        pos_err_max_m: Option<f64>,
        pos_err_rms_m: Option<f64>,
        ang_err_max_deg: Option<f64>,
        ang_err_rms_deg: Option<f64>,
        pair_dist_err_max_m: Option<f64>,
        pair_ang_err_max_deg: Option<f64>,
    }
    match e {
        Some(e) => e.serialize(s),
        None => Nulls {
            pos_err_max_m: None,
            pos_err_rms_m: None,
            ang_err_max_deg: None,
            ang_err_rms_deg: None,
            pair_dist_err_max_m: None,
            pair_ang_err_max_deg: None,
        }
        .serialize(s),
    }
}

/// The whole check (report.json).
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// Per image.
    pub images: Vec<ImageCheck>,
    /// Over all images, and the verdict.
    pub overall: Overall,
}

/// Overall figures and verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Overall {
    /// Error figures over all markers of all images.
    #[serde(flatten)]
    pub errors: ErrorSummary,
    /// Images in which the sheet was measured.
    pub images_measured: usize,
    /// Position tolerance (m).
    pub tol_m: f64,
    /// Orientation tolerance (deg).
    pub tol_deg: f64,
    /// Whether every error is within the tolerances.
    pub pass: bool,
}

/// Measures the sheet in one grey image.
pub fn check_image(
    cam: &Camera,
    ground: Option<&FloorFrame>,
    sheet: &SheetSpec,
    det: &mut crate::detect::MarkerDetector,
    gray: &Mat,
    name: &str,
) -> Result<ImageCheck> {
    let d = crate::calib::floor_frame::detect_sheet(sheet, det, gray, name)?;
    let missing: Vec<i32> = sheet
        .markers
        .iter()
        .map(|m| m.id)
        .filter(|id| !d.markers.iter().any(|m| m.id == *id))
        .collect();
    if d.markers.len() < 2 {
        return Ok(ImageCheck {
            image: name.to_string(),
            markers: vec![],
            errors: None,
            missing,
            note: Some(if d.markers.is_empty() {
                "sheet not found".into()
            } else {
                "only one sheet marker found".into()
            }),
            sheet_pose: None,
        });
    }
    // The plane to measure on, as a FloorFrame (floor frame or fitted sheet frame), and
    // the sheet's face above it.
    let (plane, face_m) = match ground {
        Some(g) => (g.clone(), sheet.thickness_m),
        None => (
            crate::calib::floor_frame::sheet_plane(cam, sheet, &d.markers)?,
            0.0,
        ),
    };
    let mut proj = PlaneProjector::new(cam, &plane)?;
    let mut buf = Vec::new();
    let mut measured = Vec::new();
    for m in &d.markers {
        let Some(def) = sheet.marker(m.id) else {
            continue;
        };
        let p = crate::track::plane::planar_marker_pose(
            &mut proj,
            &m.corners_px,
            def.size_m,
            face_m,
            &mut buf,
        )?;
        measured.push((def.clone(), p));
    }
    // Best rigid fit of the definition onto the measurement.
    let model: Vec<(f64, f64)> = measured.iter().map(|(d, _)| (d.x_m, d.y_m)).collect();
    let meas: Vec<(f64, f64)> = measured.iter().map(|(_, p)| (p.x_m, p.y_m)).collect();
    let (fit, _) = fit_rigid_2d(&model, &meas);
    let rot_deg = fit.rotation.angle().to_degrees();
    let markers: Vec<MeasuredMarker> = measured
        .iter()
        .map(|(d, p)| {
            let q = apply_2d(&fit, (d.x_m, d.y_m));
            MeasuredMarker {
                id: d.id,
                x_m: p.x_m,
                y_m: p.y_m,
                yaw_deg: p.yaw_deg,
                pos_err_m: (p.x_m - q.0).hypot(p.y_m - q.1),
                ang_err_deg: wrap_deg(p.yaw_deg - (d.yaw_deg + rot_deg)),
                residual_mm: p.residual_mm,
            }
        })
        .collect();
    let (pair_d, pair_a) = pair_errors(&measured);
    let errors = summarize(markers.iter()).map(|e| ErrorSummary {
        pair_dist_err_max_m: pair_d,
        pair_ang_err_max_deg: pair_a,
        ..e
    });
    Ok(ImageCheck {
        image: name.to_string(),
        markers,
        errors,
        missing,
        note: None,
        sheet_pose: Some([fit.translation.x, fit.translation.y, rot_deg]),
    })
}

/// The centroid of the sheet's marker centres in the frame a placement puts the sheet
/// in (`pose`: sheet frame -> that frame, as [`ImageCheck::sheet_pose`]: x_m, y_m,
/// yaw_deg): the point of the sheet that a rigid fit of its markers pins best.
pub fn sheet_centre_m(sheet: &SheetSpec, pose: [f64; 3]) -> (f64, f64) {
    let n = sheet.markers.len().max(1) as f64;
    let (sx, sy) = sheet
        .markers
        .iter()
        .fold((0.0, 0.0), |a, m| (a.0 + m.x_m, a.1 + m.y_m));
    let (cx, cy) = (sx / n, sy / n);
    let (s, c) = pose[2].to_radians().sin_cos();
    (pose[0] + c * cx - s * cy, pose[1] + s * cx + c * cy)
}

/// How far a measured sheet placement is from a known one (both as
/// [`ImageCheck::sheet_pose`]): the distance (m) between where they put the centroid of
/// the sheet's marker centres, and the difference of their yaws (deg, wrapped).
pub fn placement_error(sheet: &SheetSpec, measured: [f64; 3], known: [f64; 3]) -> (f64, f64) {
    let (a, b) = (
        sheet_centre_m(sheet, measured),
        sheet_centre_m(sheet, known),
    );
    (
        (a.0 - b.0).hypot(a.1 - b.1),
        wrap_deg(measured[2] - known[2]),
    )
}

/// Largest errors over all pairs of measured markers of their distance (m) and of their
/// relative yaw (deg), against the sheet's definition.
fn pair_errors(measured: &[(SheetMarker, PlanarMarkerPose)]) -> (f64, f64) {
    let (mut pair_d, mut pair_a) = (0.0f64, 0.0f64);
    for i in 0..measured.len() {
        for j in 0..i {
            let (di, pi) = &measured[i];
            let (dj, pj) = &measured[j];
            let dd = (di.x_m - dj.x_m).hypot(di.y_m - dj.y_m);
            let dm = (pi.x_m - pj.x_m).hypot(pi.y_m - pj.y_m);
            pair_d = pair_d.max((dm - dd).abs());
            let ad = wrap_deg(di.yaw_deg - dj.yaw_deg);
            let am = wrap_deg(pi.yaw_deg - pj.yaw_deg);
            pair_a = pair_a.max(wrap_deg(am - ad).abs());
        }
    }
    (pair_d, pair_a)
}

/// Largest and RMS position and orientation errors of `markers` (pair errors 0, filled in
/// by the caller); None for no markers: an RMS over nothing is no figure, not 0.
fn summarize<'a>(markers: impl Iterator<Item = &'a MeasuredMarker>) -> Option<ErrorSummary> {
    let (mut n, mut sp, mut sa, mut mp, mut ma) = (0usize, 0.0, 0.0, 0.0f64, 0.0f64);
    for m in markers {
        n += 1;
        sp += m.pos_err_m * m.pos_err_m;
        sa += m.ang_err_deg * m.ang_err_deg;
        mp = mp.max(m.pos_err_m);
        ma = ma.max(m.ang_err_deg.abs());
    }
    if n == 0 {
        return None;
    }
    let n = n as f64;
    Some(ErrorSummary {
        pos_err_max_m: mp,
        pos_err_rms_m: (sp / n).sqrt(),
        ang_err_max_deg: ma,
        ang_err_rms_deg: (sa / n).sqrt(),
        pair_dist_err_max_m: 0.0,
        pair_ang_err_max_deg: 0.0,
    })
}

/// Checks all images and gives the verdict.
pub fn check_images(
    cam: &Camera,
    ground: Option<&FloorFrame>,
    sheet: &SheetSpec,
    images: &[(String, Mat)],
    tol_m: f64,
    tol_deg: f64,
) -> Result<CheckReport> {
    if !(tol_m > 0.0 && tol_deg > 0.0) {
        bail!("tolerances must be positive (--tol-m {tol_m}, --tol-deg {tol_deg})");
    }
    let mut det = crate::calib::floor_frame::sheet_detector(sheet, cam)?;
    let mut out = Vec::new();
    for (name, gray) in images {
        let dims = (gray.cols() as u32, gray.rows() as u32);
        crate::model::stand::check_size(cam, name, "image", dims)?;
        out.push(check_image(cam, ground, sheet, &mut det, gray, name)?);
    }
    let measured: Vec<&ImageCheck> = out.iter().filter(|i| i.note.is_none()).collect();
    if measured.is_empty() {
        bail!(
            "the sheet ({}) was not found in any of the {} images",
            sheet.name,
            images.len()
        );
    }
    let Some(mut errors) = summarize(measured.iter().flat_map(|i| i.markers.iter())) else {
        bail!(
            "no marker of the sheet ({}) was measured in the {} images",
            sheet.name,
            images.len()
        );
    };
    let per_image = || measured.iter().filter_map(|i| i.errors.as_ref());
    errors.pair_dist_err_max_m = per_image()
        .map(|e| e.pair_dist_err_max_m)
        .fold(0.0, f64::max);
    errors.pair_ang_err_max_deg = per_image()
        .map(|e| e.pair_ang_err_max_deg)
        .fold(0.0, f64::max);
    let pass = errors.pos_err_max_m <= tol_m && errors.ang_err_max_deg <= tol_deg;
    Ok(CheckReport {
        overall: Overall {
            errors,
            images_measured: measured.len(),
            tol_m,
            tol_deg,
            pass,
        },
        images: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn marker(pos_err_m: f64, ang_err_deg: f64) -> MeasuredMarker {
        MeasuredMarker {
            id: 1,
            x_m: 0.0,
            y_m: 0.0,
            yaw_deg: 0.0,
            pos_err_m,
            ang_err_deg,
            residual_mm: 0.0,
        }
    }

    #[test]
    fn placement_error_is_taken_at_the_markers_centroid() {
        let sheet = SheetSpec::unit_test_sheet(&[(0.2, 0.2), (0.6, 0.2), (0.4, 0.8)]);
        // Centroid (0.4, 0.4); turned 90 deg about the origin it lies at (-0.4, 0.4).
        let c = sheet_centre_m(&sheet, [1.0, 2.0, 90.0]);
        assert!(
            (c.0 - 0.6).abs() < 1e-12 && (c.1 - 2.4).abs() < 1e-12,
            "{c:?}"
        );
        // A turn about the centroid moves the origin but not the centroid.
        let turned = 0.01f64;
        let (s, co) = turned.to_radians().sin_cos();
        let origin = (0.4 - (co * 0.4 - s * 0.4), 0.4 - (s * 0.4 + co * 0.4));
        let (d, a) = placement_error(&sheet, [origin.0, origin.1, turned], [0.0, 0.0, 0.0]);
        assert!(d < 1e-12 && (a - turned).abs() < 1e-12, "{d} {a}");
        // A whole turn is no turn: only the 5 mm shift remains.
        let (d, a) = placement_error(&sheet, [0.003, -0.004, 360.0], [0.0, 0.0, 0.0]);
        assert!((d - 0.005).abs() < 1e-12 && a.abs() < 1e-9, "{d} {a}");
        // Yaws either side of 180 deg: 0.2 deg apart, about the same centroid.
        let about = |yaw: f64| {
            let (s, c) = yaw.to_radians().sin_cos();
            [0.4 - (c * 0.4 - s * 0.4), 0.4 - (s * 0.4 + c * 0.4), yaw]
        };
        let (d, a) = placement_error(&sheet, about(179.9), about(-179.9));
        assert!(d < 1e-12 && (a + 0.2).abs() < 1e-9, "{d} {a}");
    }

    #[test]
    fn no_markers_give_no_figures_not_zeros() {
        assert!(summarize(std::iter::empty()).is_none());
        let m = [marker(0.003, -0.4), marker(0.004, 0.3)];
        let e = summarize(m.iter()).unwrap();
        assert_eq!((e.pos_err_max_m, e.ang_err_max_deg), (0.004, 0.4));
        assert!((e.pos_err_rms_m - (12.5e-6f64).sqrt()).abs() < 1e-12);
        assert!((e.ang_err_rms_deg - (0.125f64).sqrt()).abs() < 1e-12);
        // An image whose sheet was not found: the error keys are there, null.
        let img = ImageCheck {
            image: "a.png".into(),
            markers: vec![],
            errors: None,
            missing: vec![1, 2],
            note: Some("sheet not found".into()),
            sheet_pose: None,
        };
        let v = serde_json::to_value(&img).unwrap();
        for k in [
            "pos_err_max_m",
            "pos_err_rms_m",
            "ang_err_max_deg",
            "ang_err_rms_deg",
        ] {
            assert!(v.as_object().unwrap().contains_key(k), "{k} missing: {v}");
            assert!(v[k].is_null(), "{k}: {v}");
        }
        let v = serde_json::to_value(ImageCheck {
            errors: Some(e),
            ..img
        })
        .unwrap();
        assert_eq!(v["pos_err_max_m"], 0.004);
    }
}
