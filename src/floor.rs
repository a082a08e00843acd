//! The floor frame: finding it from a sheet (or ChArUco board) lying on the floor
//! (`omnitrack ground`), its ground.yaml file, and the plane-constrained pose of a marker:
//! corner pixels -> rays -> intersection with the plane z = h of the floor frame -> least
//! squares 2-D rigid fit to the marker's model.
//!
//! # Frames
//! Floor frame (domain.md): origin at the reference sheet's bottom-left corner, x along
//! its width, y along its height, z up towards the camera, metres. `R_floor_to_camera`,
//! `t_floor_to_camera` map floor coordinates into the camera frame:
//! X_cam = R X_floor + t.
//!
//! # Why the plane-constrained fit
//! A marker on the robot moves in a plane of known height. A full 6-DoF pose of one small
//! marker (solvePnP) must also find its distance and tilt from four corners, which it does
//! poorly: tilt errors of a degree or more and depth errors of centimetres are typical, and
//! they leak into x, y and yaw. Intersecting the corner rays with the known plane leaves
//! only x, y and yaw to estimate from eight numbers, so the noise of the corners is
//! averaged instead of amplified, and no pose ambiguity (IPPE's two solutions) can flip.

use crate::camera::{self, Camera};
use crate::detect::{DetectedMarker, MarkerDetector};
use crate::sheet::SheetSpec;
use anyhow::{anyhow, bail, Result};
use nalgebra::{Matrix3, Vector3};
use opencv::core::{self, FileStorage, Mat, Point2d, Point2f, Point3f, Vector};
use opencv::prelude::*;
use std::path::Path;

/// The floor frame as seen by the camera (ground.yaml).
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// Rotation floor -> camera.
    pub r_floor_to_camera: Matrix3<f64>,
    /// Translation floor -> camera (m): the floor origin in the camera frame.
    pub t_floor_to_camera_m: Vector3<f64>,
    /// RMS reprojection error of the reference points (px).
    pub reprojection_px: f64,
    /// Number of reference points used.
    pub points: usize,
    /// Number of images combined.
    pub images: usize,
}

impl Ground {
    /// The camera centre in the floor frame (m).
    pub fn camera_centre_m(&self) -> Vector3<f64> {
        -(self.r_floor_to_camera.transpose() * self.t_floor_to_camera_m)
    }

    /// Writes ground.yaml through OpenCV's FileStorage, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let tmp = crate::io::temp_path_for(path)?;
        {
            let mut fs = FileStorage::new(tmp.path(), core::FileStorage_Mode::WRITE as i32, "")?;
            let r = &self.r_floor_to_camera;
            let rows = [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ];
            fs.write_mat("R_floor_to_camera", &Mat::from_slice_2d(&rows)?)?;
            let t = &self.t_floor_to_camera_m;
            fs.write_mat(
                "t_floor_to_camera",
                &Mat::from_slice_2d(&[[t.x], [t.y], [t.z]])?,
            )?;
            fs.write_f64("reprojection_px", self.reprojection_px)?;
            fs.write_i32("points", self.points as i32)?;
            fs.write_i32("images", self.images as i32)?;
            fs.write_f64("camera_height_m", self.camera_centre_m().z)?;
            fs.release()?;
        }
        tmp.commit()
    }

    /// Reads ground.yaml; errors name the file and field.
    pub fn load(path: &Path) -> Result<Ground> {
        let fs = camera::open_storage(path)?;
        let p = path.display();
        let r = camera::read_mat(&fs, path, "R_floor_to_camera")?;
        if r.rows() != 3 || r.cols() != 3 {
            bail!("{p}: field `R_floor_to_camera` must be 3x3");
        }
        let rv = camera::mat_to_vec(&r);
        let rm = Matrix3::from_row_slice(&rv);
        let ortho = (rm * rm.transpose() - Matrix3::identity()).abs().max();
        if ortho > 1e-6 || (rm.determinant() - 1.0).abs() > 1e-6 {
            bail!("{p}: field `R_floor_to_camera` is not a rotation matrix");
        }
        let t = camera::read_mat(&fs, path, "t_floor_to_camera")?;
        if t.total() != 3 {
            bail!("{p}: field `t_floor_to_camera` must hold 3 numbers");
        }
        let tv = camera::mat_to_vec(&t);
        let reprojection_px = camera::read_real(&fs, path, "reprojection_px")?;
        let count = |k: &str| -> Result<usize> {
            Ok(match camera::node(&fs, k)? {
                Some(n) => n.to_i32()?.max(0) as usize,
                None => 0,
            })
        };
        Ok(Ground {
            r_floor_to_camera: rm,
            t_floor_to_camera_m: Vector3::new(tv[0], tv[1], tv[2]),
            reprojection_px,
            points: count("points")?,
            images: count("images")?,
        })
    }
}

/// Turns pixels into points on horizontal planes of the floor frame.
pub struct PlaneProjector {
    undistorter: camera::PointUndistorter,
    r_cam_to_floor: Matrix3<f64>,
    centre_m: Vector3<f64>,
    src: Vec<Point2d>,
    normalized: Vec<Point2d>,
}

impl PlaneProjector {
    /// A projector for this camera and floor frame.
    pub fn new(camera: &Camera, ground: &Ground) -> Result<PlaneProjector> {
        Ok(PlaneProjector {
            undistorter: camera::PointUndistorter::new(camera)?,
            r_cam_to_floor: ground.r_floor_to_camera.transpose(),
            centre_m: ground.camera_centre_m(),
            src: Vec::with_capacity(64),
            normalized: Vec::with_capacity(64),
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        self.undistorter.camera()
    }

    /// Intersects the rays through `pixels` with the plane z = `z_m` of the floor frame;
    /// `out` receives (x, y) in metres. Pixels whose ray does not reach the plane in front
    /// of the camera give an error.
    pub fn pixels_to_plane(
        &mut self,
        pixels: &[(f64, f64)],
        z_m: f64,
        out: &mut Vec<(f64, f64)>,
    ) -> Result<()> {
        self.src.clear();
        self.src
            .extend(pixels.iter().map(|&(x, y)| Point2d::new(x, y)));
        self.undistorter
            .undistort(&self.src, &mut self.normalized)?;
        out.clear();
        for n in &self.normalized {
            let d = self.r_cam_to_floor * Vector3::new(n.x, n.y, 1.0);
            let s = (z_m - self.centre_m.z) / d.z;
            if !(s.is_finite() && s > 0.0) {
                bail!("a ray does not meet the plane z = {z_m} m in front of the camera");
            }
            out.push((self.centre_m.x + s * d.x, self.centre_m.y + s * d.y));
        }
        Ok(())
    }
}

/// A planar rigid transform p = R(theta) m + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid2 {
    /// Rotation (rad, counter-clockwise).
    pub theta_rad: f64,
    /// Translation x (m).
    pub tx_m: f64,
    /// Translation y (m).
    pub ty_m: f64,
}

impl Rigid2 {
    /// Applies the transform.
    pub fn apply(&self, m: (f64, f64)) -> (f64, f64) {
        let (s, c) = self.theta_rad.sin_cos();
        (c * m.0 - s * m.1 + self.tx_m, s * m.0 + c * m.1 + self.ty_m)
    }
}

/// Least-squares 2-D rigid fit of `model` onto `measured` (same order); returns the
/// transform and the RMS residual (m). Closed form (2-D Kabsch).
pub fn fit_rigid_2d(model: &[(f64, f64)], measured: &[(f64, f64)]) -> (Rigid2, f64) {
    let n = model.len().min(measured.len()).max(1) as f64;
    let mean = |v: &[(f64, f64)]| {
        let (sx, sy) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        (sx / n, sy / n)
    };
    let (mm, pm) = (mean(model), mean(measured));
    let (mut sc, mut ss) = (0.0, 0.0);
    for (m, p) in model.iter().zip(measured) {
        let (a, b) = (m.0 - mm.0, m.1 - mm.1);
        let (x, y) = (p.0 - pm.0, p.1 - pm.1);
        sc += a * x + b * y;
        ss += a * y - b * x;
    }
    let theta = ss.atan2(sc);
    let (s, c) = theta.sin_cos();
    let t = Rigid2 {
        theta_rad: theta,
        tx_m: pm.0 - (c * mm.0 - s * mm.1),
        ty_m: pm.1 - (s * mm.0 + c * mm.1),
    };
    let se: f64 = model
        .iter()
        .zip(measured)
        .map(|(m, p)| {
            let q = t.apply(*m);
            (q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)
        })
        .sum();
    (t, (se / n).sqrt())
}

/// A marker's pose on a horizontal plane of the floor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarMarkerPose {
    /// Centre x (m).
    pub x_m: f64,
    /// Centre y (m).
    pub y_m: f64,
    /// Yaw of the marker's x axis from floor x, counter-clockwise (deg), in (-180, 180].
    pub yaw_deg: f64,
    /// RMS distance between the fitted model corners and the measured ones (mm).
    pub residual_mm: f64,
}

/// Model corners of a marker of edge `size_m` in its own frame (x right, y up), OpenCV
/// order as printed.
pub fn marker_model(size_m: f64) -> [(f64, f64); 4] {
    let h = 0.5 * size_m;
    [(-h, h), (h, h), (h, -h), (-h, -h)]
}

/// The plane-constrained pose of a marker of edge `size_m` lying in the plane z = `z_m`,
/// from its four refined corner pixels.
pub fn planar_marker_pose(
    proj: &mut PlaneProjector,
    corners_px: &[(f64, f64); 4],
    size_m: f64,
    z_m: f64,
    buf: &mut Vec<(f64, f64)>,
) -> Result<PlanarMarkerPose> {
    proj.pixels_to_plane(corners_px, z_m, buf)?;
    let model = marker_model(size_m);
    let (t, rms) = fit_rigid_2d(&model, buf);
    Ok(PlanarMarkerPose {
        x_m: t.tx_m,
        y_m: t.ty_m,
        yaw_deg: t.theta_rad.to_degrees(),
        residual_mm: rms * 1000.0,
    })
}

/// A marker pose from a full 6-DoF solvePnP, expressed in the floor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PnpMarkerPose {
    /// Centre x (m).
    pub x_m: f64,
    /// Centre y (m).
    pub y_m: f64,
    /// Centre height above the floor (m).
    pub z_m: f64,
    /// Yaw of the marker's x axis from floor x (deg).
    pub yaw_deg: f64,
    /// Angle between the marker's normal and the floor's vertical (deg).
    pub tilt_deg: f64,
}

/// The marker's pose from solvePnP (IPPE_SQUARE) of its four corners, in the floor
/// frame: the alternative to [`planar_marker_pose`], kept for comparison (see the module
/// notes for why it is not the default).
pub fn pnp_marker_pose(
    cam: &Camera,
    ground: &Ground,
    corners_px: &[(f64, f64); 4],
    size_m: f64,
) -> Result<PnpMarkerPose> {
    let h = 0.5 * size_m as f32;
    // IPPE_SQUARE's object points, in the marker frame (y up): the printed corner order.
    let obj: Vector<Point3f> = [(-h, h), (h, h), (h, -h), (-h, -h)]
        .iter()
        .map(|&(x, y)| Point3f::new(x, y, 0.0))
        .collect();
    let img: Vector<Point2f> = corners_px
        .iter()
        .map(|&(x, y)| Point2f::new(x as f32, y as f32))
        .collect();
    let mut rvec = Mat::default();
    let mut tvec = Mat::default();
    opencv::calib3d::solve_pnp(
        &obj,
        &img,
        &cam.camera_matrix()?,
        &cam.dist_coeffs()?,
        &mut rvec,
        &mut tvec,
        false,
        opencv::calib3d::SOLVEPNP_IPPE_SQUARE,
    )?;
    let mut r = Mat::default();
    opencv::calib3d::rodrigues(&rvec, &mut r, &mut core::no_array())?;
    let r_mc = Matrix3::from_row_slice(&camera::mat_to_vec(&r));
    let tv = camera::mat_to_vec(&tvec);
    let t_mc = Vector3::new(tv[0], tv[1], tv[2]);
    let r_cf = ground.r_floor_to_camera.transpose();
    let centre = r_cf * (t_mc - ground.t_floor_to_camera_m);
    let r_mf = r_cf * r_mc;
    let x_axis = r_mf * Vector3::new(1.0, 0.0, 0.0);
    let normal = r_mf * Vector3::new(0.0, 0.0, 1.0);
    Ok(PnpMarkerPose {
        x_m: centre.x,
        y_m: centre.y,
        z_m: centre.z,
        yaw_deg: x_axis.y.atan2(x_axis.x).to_degrees(),
        tilt_deg: normal.z.abs().clamp(0.0, 1.0).acos().to_degrees(),
    })
}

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
    let dict = crate::detect::dictionary_by_name(&sheet.dictionary)?;
    let mut d = MarkerDetector::new(&dict, crate::detect::DetectorOptions::default())?;
    d.set_camera(cam)?;
    Ok(d)
}

/// Finds the floor frame from images of the sheet lying on the floor (camera and sheet
/// not moved between them): solvePnP over the corners of all sheet markers of all images.
pub fn ground_from_sheet(
    cam: &Camera,
    sheet: &SheetSpec,
    images: &[(String, Mat)],
) -> Result<Ground> {
    let mut det = sheet_detector(sheet, cam)?;
    let mut obj = Vector::<Point3f>::new();
    let mut img = Vector::<Point2f>::new();
    let mut used_images = 0;
    for (name, gray) in images {
        let d = detect_sheet(sheet, &mut det, gray, name)?;
        if d.markers.is_empty() {
            bail!(
                "{name}: none of the sheet's markers ({}) found",
                sheet.dictionary
            );
        }
        used_images += 1;
        for m in &d.markers {
            let sm = sheet
                .marker(m.id)
                .ok_or_else(|| anyhow!("marker {} not on the sheet", m.id))?;
            for (c, p) in sm.corners_m().iter().zip(&m.corners_px) {
                obj.push(Point3f::new(c.0 as f32, c.1 as f32, 0.0));
                img.push(Point2f::new(p.0 as f32, p.1 as f32));
            }
        }
    }
    if obj.len() < 8 {
        bail!(
            "only {} sheet marker corners found; at least two markers are needed",
            obj.len()
        );
    }
    solve_ground(cam, &obj, &img, used_images)
}

/// Finds the floor frame from images of a ChArUco board lying face up on the floor. The
/// floor frame is the board's, turned so that z points up: origin at the board's
/// bottom-left outer corner as printed, x along its columns, y along its rows upwards.
pub fn ground_from_board(
    cam: &Camera,
    board: &crate::board::Board,
    images: &[(String, Mat)],
) -> Result<Ground> {
    let (_, h) = board.spec.size_m();
    let mut obj = Vector::<Point3f>::new();
    let mut img = Vector::<Point2f>::new();
    for (name, gray) in images {
        let v = crate::calibrate::detect_view(board, gray, name)?;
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
    }
    solve_ground(cam, &obj, &img, images.len())
}

fn solve_ground(
    cam: &Camera,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
    images: usize,
) -> Result<Ground> {
    let k = cam.camera_matrix()?;
    let d = cam.dist_coeffs()?;
    let mut rvec = Mat::default();
    let mut tvec = Mat::default();
    if cam.model == crate::camera::LensModel::Fisheye {
        bail!("ground: the fisheye model is not supported for the floor frame yet; calibrate with the standard or rational model");
    }
    opencv::calib3d::solve_pnp(
        obj,
        img,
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
    opencv::calib3d::solve_pnp_refine_lm(obj, img, &k, &d, &mut rvec, &mut tvec, crit)?;
    let mut proj = Vector::<Point2f>::new();
    opencv::calib3d::project_points(
        obj,
        &rvec,
        &tvec,
        &k,
        &d,
        &mut proj,
        &mut core::no_array(),
        0.0,
    )?;
    let se: f64 = proj
        .iter()
        .zip(img.iter())
        .map(|(a, b)| ((a.x - b.x) as f64).powi(2) + ((a.y - b.y) as f64).powi(2))
        .sum();
    let mut rmat = Mat::default();
    opencv::calib3d::rodrigues(&rvec, &mut rmat, &mut core::no_array())?;
    let rv = camera::mat_to_vec(&rmat);
    let tv = camera::mat_to_vec(&tvec);
    let ground = Ground {
        r_floor_to_camera: Matrix3::from_row_slice(&rv),
        t_floor_to_camera_m: Vector3::new(tv[0], tv[1], tv[2]),
        reprojection_px: (se / obj.len() as f64).sqrt(),
        points: obj.len(),
        images,
    };
    if ground.camera_centre_m().z <= 0.0 {
        bail!("the floor frame puts the camera below the floor: the sheet was seen from its back?");
    }
    Ok(ground)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_fit_recovers_a_known_transform() {
        let model = marker_model(0.15);
        let t = Rigid2 {
            theta_rad: 0.7,
            tx_m: 1.2,
            ty_m: -0.4,
        };
        let meas: Vec<(f64, f64)> = model.iter().map(|m| t.apply(*m)).collect();
        let (f, rms) = fit_rigid_2d(&model, &meas);
        assert!(
            (f.theta_rad - 0.7).abs() < 1e-12
                && (f.tx_m - 1.2).abs() < 1e-12
                && (f.ty_m + 0.4).abs() < 1e-12
        );
        assert!(rms < 1e-12);
        // One corner off by 4 mm along x: centre moves by 1 mm, residual sqrt(12)/4 mm... per corner.
        let mut m2 = meas.clone();
        m2[0].0 += 0.004;
        let (f2, rms2) = fit_rigid_2d(&model, &m2);
        assert!((f2.tx_m - 1.201).abs() < 1e-3 * 0.05 + 1e-4);
        assert!(rms2 > 0.001 && rms2 < 0.002, "{rms2}");
    }
}
