//! The floor frame from a sheet (or a ChArUco board) lying on the floor: `omnitrack ground`.

use crate::calib::floor_plane::SheetPoints;
use crate::detect::{DetectedMarker, MarkerDetector};
use crate::model::camera::{self, Camera};
use crate::model::floor_frame::FloorFrame;
use crate::model::targets::sheet::SheetSpec;
use anyhow::{bail, Result};
use nalgebra::{Matrix3, Vector3};
use opencv::core::{self, Mat, Point2f, Point3f, Vector};
use opencv::prelude::*;

/// Sheet markers detected in one image, with the image's name.
pub struct SheetDetection {
    /// Image name.
    pub name: String,
    /// Detected markers that belong to the sheet (each id at most once).
    pub markers: Vec<DetectedMarker>,
}

/// Detects the sheet's markers in a grey image: ids not on the sheet are ignored; an id
/// seen twice (two sheets in view, or a marker printed twice) is an error.
pub fn detect_sheet(
    sheet: &SheetSpec,
    det: &mut MarkerDetector,
    gray: &Mat,
    name: &str,
) -> Result<SheetDetection> {
    let found = det.detect(gray, (0, 0))?;
    let mut markers: Vec<DetectedMarker> = Vec::new();
    for m in found {
        if sheet.marker(m.id).is_none() {
            continue;
        }
        if markers.iter().any(|o| o.id == m.id) {
            bail!("{name}: marker {} of the sheet is seen twice (two sheets in view, or a duplicated marker)", m.id);
        }
        markers.push(*m);
    }
    markers.sort_by_key(|m| m.id);
    Ok(SheetDetection {
        name: name.to_string(),
        markers,
    })
}

/// A marker detector for a sheet seen by `cam`: its dictionary, corners refined from the
/// marker edges in the undistorted image.
pub fn sheet_detector(sheet: &SheetSpec, cam: &Camera) -> Result<MarkerDetector> {
    let dict = crate::model::targets::dictionary::dictionary_by_name(&sheet.dictionary)?;
    let mut d = MarkerDetector::new(&dict, crate::detect::DetectorOptions::default())?;
    d.set_camera(cam)?;
    Ok(d)
}

/// Finds the floor frame from images of the sheet lying on the floor (camera and sheet
/// not moved between them): solvePnP over the corners of all sheet markers of all images.
pub fn floor_frame_from_sheet(
    cam: &Camera,
    sheet: &SheetSpec,
    images: &[(String, Mat)],
) -> Result<FloorFrame> {
    Ok(floor_frame_from_sheet_and_planes(cam, sheet, images, &[])?.ground)
}

/// Finds the floor frame from images of the sheet at the floor frame's origin
/// (`reference`, camera and sheet not moved between them) and of the same sheet lying
/// elsewhere on the floor (`planes`): [`crate::calib::floor_plane`]'s joint fit.
pub fn floor_frame_from_sheet_and_planes(
    cam: &Camera,
    sheet: &SheetSpec,
    reference: &[(String, Mat)],
    planes: &[(String, Mat)],
) -> Result<crate::calib::floor_plane::PlaneFit> {
    let mut det = sheet_detector(sheet, cam)?;
    let reference = detect_sheet_points(sheet, &mut det, reference)?;
    let planes = detect_sheet_points(sheet, &mut det, planes)?;
    floor_frame_from_points(cam, &reference, &planes)
}

/// The sheet's marker corners in each of `images` (an image without any is an error).
pub fn detect_sheet_points(
    sheet: &SheetSpec,
    det: &mut MarkerDetector,
    images: &[(String, Mat)],
) -> Result<Vec<SheetPoints>> {
    images
        .iter()
        .map(|(name, gray)| {
            let d = detect_sheet(sheet, det, gray, name)?;
            if d.markers.is_empty() {
                bail!(
                    "{name}: none of the sheet's markers ({}) found",
                    sheet.dictionary
                );
            }
            Ok(sheet_points(sheet, &d.name, &d.markers))
        })
        .collect()
}

/// The joint fit of [`floor_frame_from_sheet_and_planes`] on corners already detected
/// ([`detect_sheet_points`]); at least two markers in the reference images.
pub fn floor_frame_from_points(
    cam: &Camera,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
) -> Result<crate::calib::floor_plane::PlaneFit> {
    let corners: usize = reference.iter().map(|r| r.sheet_m.len()).sum();
    if corners < 8 {
        bail!("only {corners} sheet marker corners found; at least two markers are needed");
    }
    crate::calib::floor_plane::fit_floor_with_planes(cam, reference, planes)
}

/// The pose (R, t) of a frame in the camera as OpenCV's rvec and tvec.
pub fn cv_pose(r: &Matrix3<f64>, t: &Vector3<f64>) -> Result<(Mat, Mat)> {
    let rmat = Mat::from_slice_2d(&[
        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
    ])?;
    let mut rvec = Mat::default();
    opencv::calib3d::rodrigues(&rmat, &mut rvec, &mut core::no_array())?;
    let tvec = Mat::from_slice_2d(&[[t.x], [t.y], [t.z]])?;
    Ok((rvec, tvec))
}

/// The corners of every detected sheet marker of the image `name`: in the sheet frame
/// and in the image.
pub fn sheet_points(sheet: &SheetSpec, name: &str, markers: &[DetectedMarker]) -> SheetPoints {
    let mut p = SheetPoints {
        name: name.to_string(),
        sheet_m: Vec::new(),
        outward: Vec::new(),
        image_px: Vec::new(),
        face_height_m: sheet.thickness_m,
    };
    for m in markers {
        if let Some(def) = sheet.marker(m.id) {
            let half = 0.5 * def.size_m;
            for c in def.corners_m() {
                p.sheet_m.push(c);
                p.outward
                    .push(((c.0 - def.x_m) / half, (c.1 - def.y_m) / half));
            }
            p.image_px.extend(m.corners_px);
        }
    }
    p
}

/// The frame of a sheet seen at an unknown place in one image (its markers already
/// detected), by the same solver as the floor frame: a FloorFrame whose frame is the sheet's.
pub fn sheet_plane(
    cam: &Camera,
    sheet: &SheetSpec,
    markers: &[DetectedMarker],
) -> Result<FloorFrame> {
    let mut points = sheet_points(sheet, "", markers);
    if points.sheet_m.len() < 8 {
        bail!(
            "only {} sheet marker corners; at least two markers are needed",
            points.sheet_m.len()
        );
    }
    // The frame is the sheet's own face.
    points.face_height_m = 0.0;
    Ok(crate::calib::floor_plane::fit_floor_with_planes(cam, &[points], &[])?.ground)
}

/// Finds the floor frame from images of a ChArUco board lying face up on the floor. The
/// floor frame is the board's, turned so that z points up: origin at the board's
/// bottom-left outer corner as printed, x along its columns, y along its rows upwards.
pub fn floor_frame_from_board(
    cam: &Camera,
    board: &crate::model::targets::board::Board,
    images: &[(String, Mat)],
) -> Result<FloorFrame> {
    let (_, h) = board.spec.size_m();
    let mut obj = Vector::<Point3f>::new();
    let mut img = Vector::<Point2f>::new();
    let mut ends = Vec::new();
    for (name, gray) in images {
        let v = crate::calib::detect_view(board, gray, name)?;
        if v.ids.len() < 4 {
            bail!(
                "{name}: only {} ChArUco corners of the board found",
                v.ids.len()
            );
        }
        for (id, p) in v.ids.iter().zip(&v.corners_px) {
            let (x, y) = board.spec.corner_m(*id as usize);
            obj.push(Point3f::new(x as f32, (h - y) as f32, 0.0));
            img.push(Point2f::new(p.0, p.1));
        }
        ends.push(obj.len());
    }
    solve_ground(cam, &obj, &img, &ends)
}

/// The floor frame from reference points `obj` (floor frame, z = 0) seen at `img`, the
/// points of image k ending at `image_ends[k]`: solvePnP, per-image errors, and the
/// pose's covariance ([`crate::calib::covariance`]).
pub fn solve_ground(
    cam: &Camera,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
    image_ends: &[usize],
) -> Result<FloorFrame> {
    let (rvec, tvec) = solve_floor_pose(cam, obj, img)?;
    let mut rmat = Mat::default();
    opencv::calib3d::rodrigues(&rvec, &mut rmat, &mut core::no_array())?;
    let rv = camera::mat_to_vec(&rmat);
    let tv = camera::mat_to_vec(&tvec);
    let r = Matrix3::from_row_slice(&rv);
    let t = Vector3::new(tv[0], tv[1], tv[2]);
    // Reprojection through the camera's own lens model (any model), per image.
    let sq: Vec<f64> = obj
        .iter()
        .zip(img.iter())
        .map(|(o, p)| {
            let q = r * Vector3::new(o.x as f64, o.y as f64, o.z as f64) + t;
            let (u, v) = cam.project_camera_point(&q);
            (u - p.x as f64).powi(2) + (v - p.y as f64).powi(2)
        })
        .collect();
    let rms = |s: &[f64]| (s.iter().sum::<f64>() / s.len().max(1) as f64).sqrt();
    let mut start = 0;
    let image_reprojection_px = image_ends
        .iter()
        .map(|&end| {
            let e = rms(&sq[start..end]);
            start = end;
            e
        })
        .collect();
    let ground = FloorFrame {
        r_floor_to_camera: r,
        t_floor_to_camera_m: t,
        reprojection_px: rms(&sq),
        points: obj.len(),
        images: image_ends.len(),
        image_reprojection_px,
        camera_intrinsics: Some(cam.intrinsics_record()),
        pose_cov: crate::calib::covariance::floor_pose_covariance(
            cam,
            obj,
            img,
            (&rvec, &tvec),
            None,
        )?
        .map(
            |(pose, sens)| crate::model::floor_frame::FloorFrameCovariance {
                pose: nalgebra::DMatrix::from_column_slice(6, 6, pose.as_slice()),
                intrinsics_sensitivity: sens,
            },
        ),
    };
    if ground.camera_centre_m().z <= 0.0 {
        bail!(
            "the floor frame puts the camera below the floor (reprojection {:.2} px): the sheet seen from its back, or images that disagree (the sheet moved between them)",
            ground.reprojection_px
        );
    }
    Ok(ground)
}

/// solvePnP (IPPE, then Levenberg-Marquardt) of the plane's points. OpenCV 4.6's solvePnP
/// knows only the pinhole distortion models: for a fisheye camera the pixels are first
/// undistorted with the fisheye model (`detect::rays`) and solved in normalized
/// coordinates (identity camera matrix, no distortion).
fn solve_floor_pose(
    cam: &Camera,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
) -> Result<(Mat, Mat)> {
    let (k, d, pts) = if cam.model == crate::model::camera::LensModel::Fisheye {
        let px: Vec<core::Point2d> = img
            .iter()
            .map(|p| core::Point2d::new(p.x as f64, p.y as f64))
            .collect();
        let mut n = Vec::new();
        crate::detect::rays::undistort_to_normalized(cam, &px, &mut n)?;
        let eye = Mat::eye(3, 3, core::CV_64F)?.to_mat()?;
        (eye, Mat::default(), Vector::<core::Point2d>::from_iter(n))
    } else {
        let pts = img
            .iter()
            .map(|p| core::Point2d::new(p.x as f64, p.y as f64))
            .collect();
        (cam.camera_matrix()?, cam.dist_coeffs()?, pts)
    };
    let mut rvec = Mat::default();
    let mut tvec = Mat::default();
    opencv::calib3d::solve_pnp(
        obj,
        &pts,
        &k,
        &d,
        &mut rvec,
        &mut tvec,
        false,
        opencv::calib3d::SOLVEPNP_IPPE,
    )?;
    let crit = core::TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        100,
        1e-12,
    )?;
    opencv::calib3d::solve_pnp_refine_lm(obj, &pts, &k, &d, &mut rvec, &mut tvec, crit)?;
    Ok((rvec, tvec))
}

/// The nominal floor frame of a stand whose floor was not measured yet: the camera
/// `height_m` above the centre of a `field_m` field, looking straight down (camera x along
/// floor x), the floor frame at the field's corner; its pose covariance and sensitivity to
/// the intrinsics as if solved from a nominal A0 sheet (20 markers of 0.1 m on a 5 x 4 grid
/// over 1.189 x 0.841 m) at the field's centre with pixel noise `noise_px`.
pub fn nominal_floor_frame(
    cam: &Camera,
    field_m: (f64, f64),
    height_m: f64,
    noise_px: f64,
) -> Result<FloorFrame> {
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    let centre = Vector3::new(0.5 * field_m.0, 0.5 * field_m.1, height_m);
    let t = -(r * centre);
    let (sw, sh) = (1.189, 0.841);
    let mut obj = Vector::<Point3f>::new();
    let mut img = Vector::<Point2f>::new();
    for j in 0..4 {
        for i in 0..5 {
            let x = 0.5 * (field_m.0 - sw) + (i as f64 + 0.5) * sw / 5.0;
            let y = 0.5 * (field_m.1 - sh) + (j as f64 + 0.5) * sh / 4.0;
            for (dx, dy) in [(-0.05, 0.05), (0.05, 0.05), (0.05, -0.05), (-0.05, -0.05)] {
                let f = Vector3::new(x + dx, y + dy, 0.0);
                let (u, v) = cam.project_camera_point(&(r * f + t));
                obj.push(Point3f::new(f.x as f32, f.y as f32, 0.0));
                img.push(Point2f::new(u as f32, v as f32));
            }
        }
    }
    let (rvec, tvec) = cv_pose(&r, &t)?;
    let cov = crate::calib::covariance::floor_pose_covariance(
        cam,
        &obj,
        &img,
        (&rvec, &tvec),
        Some(noise_px),
    )?;
    Ok(FloorFrame {
        r_floor_to_camera: r,
        t_floor_to_camera_m: t,
        reprojection_px: 0.0,
        points: obj.len(),
        images: 0,
        image_reprojection_px: Vec::new(),
        camera_intrinsics: Some(cam.intrinsics_record()),
        pose_cov: cov.map(
            |(pose, sens)| crate::model::floor_frame::FloorFrameCovariance {
                pose: nalgebra::DMatrix::from_column_slice(6, 6, pose.as_slice()),
                intrinsics_sensitivity: sens,
            },
        ),
    })
}
