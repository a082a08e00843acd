//! The plane-constrained pose of a marker: corner pixels -> rays -> intersection with the
//! plane z = h of the floor frame -> least-squares 2-D rigid fit to the marker's model.

use crate::model::camera::{self, Camera};
use crate::model::floor_frame::FloorFrame;
use anyhow::{bail, Result};
use nalgebra::{Isometry2, Matrix3, Point2, Vector2, Vector3};
use opencv::core::{self, Mat, Point2d, Point2f, Point3f, Vector};

/// Turns pixels into points on horizontal planes of the floor frame.
pub struct PlaneProjector {
    undistorter: crate::detect::rays::PointUndistorter,
    r_cam_to_floor: Matrix3<f64>,
    centre_m: Vector3<f64>,
    src: Vec<Point2d>,
    normalized: Vec<Point2d>,
}

impl PlaneProjector {
    /// A projector for this camera and floor frame.
    pub fn new(camera: &Camera, ground: &FloorFrame) -> Result<PlaneProjector> {
        Ok(PlaneProjector {
            undistorter: crate::detect::rays::PointUndistorter::new(camera)?,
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

/// Applies a planar rigid transform (nalgebra's [`Isometry2`]) to a point given as (x, y).
pub fn apply_2d(t: &Isometry2<f64>, m: (f64, f64)) -> (f64, f64) {
    let q = t * Point2::new(m.0, m.1);
    (q.x, q.y)
}

/// Least-squares 2-D rigid fit of `model` onto `measured` (same order); returns the
/// transform and the RMS residual (m). Closed form (2-D Kabsch).
pub fn fit_rigid_2d(model: &[(f64, f64)], measured: &[(f64, f64)]) -> (Isometry2<f64>, f64) {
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
    let t = Isometry2::new(
        Vector2::new(pm.0 - (c * mm.0 - s * mm.1), pm.1 - (s * mm.0 + c * mm.1)),
        theta,
    );
    let se: f64 = model
        .iter()
        .zip(measured)
        .map(|(m, p)| {
            let q = apply_2d(&t, *m);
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
    /// The fit's corner residuals split by side ([`side_residuals`]): the sums of squares
    /// of the four sides' residual offsets and of their residual tilts (m²).
    pub side_residual_ss_m2: SideResiduals,
}

/// Sums of squares of a square's per-side fit residuals (m²): `offset` of the sides'
/// offsets along their outward normals (2 degrees of freedom left after the fit's
/// translation), `tilt` of their tilts (3 left after its rotation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SideResiduals {
    /// Sum over the 4 sides of the squared residual offset (m²).
    pub offset: f64,
    /// Sum over the 4 sides of the squared residual tilt (m²).
    pub tilt: f64,
    /// The sides' common offset: the mean of the 4 residual offsets (m, outward positive),
    /// the marker's edges found all outside (blurred out) or all inside (eroded) the
    /// printed square; it moves neither the fitted translation nor the rotation.
    pub common_offset: f64,
}

/// The residuals of the rigid fit `fit` of the square `model` (corners in order around
/// it) onto `measured`, split by side: the residual r_i = R^T (p_i - t) - m_i of each
/// corner in the marker frame; for side k (corner k to k + 1, outward normal n_k) its
/// offset (n_k.r_k + n_k.r_k+1) / 2 and tilt (n_k.r_k+1 - n_k.r_k) / 2. The 8 corner
/// coordinates are exactly the 4 offsets and 4 tilts; sum |r_i|² = 2 (offsets² + tilts²).
/// A side's offset moves the fitted translation, its tilt the fitted rotation.
pub fn side_residuals(
    model: &[(f64, f64); 4],
    measured: &[(f64, f64)],
    fit: &Isometry2<f64>,
) -> SideResiduals {
    let inv = fit.inverse();
    let r: Vec<(f64, f64)> = model
        .iter()
        .zip(measured)
        .map(|(m, p)| {
            let q = apply_2d(&inv, *p);
            (q.0 - m.0, q.1 - m.1)
        })
        .collect();
    let mut out = SideResiduals::default();
    for k in 0..4 {
        let (a, b) = (model[k], model[(k + 1) % 4]);
        let len = (b.0 - a.0).hypot(b.1 - a.1).max(f64::MIN_POSITIVE);
        // Outward normal of a clockwise (y up) square: the side's direction turned +90 deg.
        let n = (-(b.1 - a.1) / len, (b.0 - a.0) / len);
        let (ea, eb) = (
            n.0 * r[k].0 + n.1 * r[k].1,
            n.0 * r[(k + 1) % 4].0 + n.1 * r[(k + 1) % 4].1,
        );
        out.offset += (0.5 * (ea + eb)).powi(2);
        out.tilt += (0.5 * (eb - ea)).powi(2);
        out.common_offset += 0.125 * (ea + eb);
    }
    out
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
        x_m: t.translation.x,
        y_m: t.translation.y,
        yaw_deg: t.rotation.angle().to_degrees(),
        residual_mm: rms * 1000.0,
        side_residual_ss_m2: side_residuals(&model, buf, &t),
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
    ground: &FloorFrame,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_fit_recovers_a_known_transform() {
        let model = marker_model(0.15);
        let t = Isometry2::new(Vector2::new(1.2, -0.4), 0.7);
        let meas: Vec<(f64, f64)> = model.iter().map(|m| apply_2d(&t, *m)).collect();
        let (f, rms) = fit_rigid_2d(&model, &meas);
        assert!(
            (f.rotation.angle() - 0.7).abs() < 1e-12
                && (f.translation.x - 1.2).abs() < 1e-12
                && (f.translation.y + 0.4).abs() < 1e-12
        );
        assert!(rms < 1e-12);
        // One corner off by 4 mm along x: centre moves by 1 mm, residual sqrt(12)/4 mm... per corner.
        let mut m2 = meas.clone();
        m2[0].0 += 0.004;
        let (f2, rms2) = fit_rigid_2d(&model, &m2);
        assert!((f2.translation.x - 1.201).abs() < 1e-3 * 0.05 + 1e-4);
        assert!(rms2 > 0.001 && rms2 < 0.002, "{rms2}");
    }

    #[test]
    fn side_residuals_split_the_corner_residuals_exactly() {
        let model = marker_model(0.2);
        let t = Isometry2::new(Vector2::new(0.3, 0.9), -1.1);
        // Top side (corners 0, 1) pushed out by 1 mm: after the fit, offsets of +0.5 mm on
        // top and bottom (the square looks 1 mm taller, the translation takes the rest),
        // no tilt.
        let mut meas: Vec<(f64, f64)> = model.iter().map(|m| apply_2d(&t, (m.0, m.1))).collect();
        for i in [0, 1] {
            let q = apply_2d(&t, (model[i].0, model[i].1 + 0.001));
            meas[i] = q;
        }
        let (f, rms) = fit_rigid_2d(&model, &meas);
        let s = side_residuals(&model, &meas, &f);
        assert!((s.offset - 2.0 * 0.0005f64.powi(2)).abs() < 1e-12, "{s:?}");
        assert!(s.tilt < 1e-12, "{s:?}");
        assert!((2.0 * (s.offset + s.tilt) - 4.0 * rms * rms).abs() < 1e-12);
        // Corner 1 alone moved 1 mm up along the right side... a tilt of the top side and
        // a shift: the split still sums to the corner residuals.
        let mut m2: Vec<(f64, f64)> = model.iter().map(|m| apply_2d(&t, *m)).collect();
        m2[1] = apply_2d(&t, (model[1].0 + 0.0007, model[1].1 - 0.0004));
        let (f2, rms2) = fit_rigid_2d(&model, &m2);
        let s2 = side_residuals(&model, &m2, &f2);
        assert!((2.0 * (s2.offset + s2.tilt) - 4.0 * rms2 * rms2).abs() < 1e-12);
        assert!(s2.offset > 0.0 && s2.tilt > 0.0);
    }
}
