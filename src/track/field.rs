//! The stand's uncertainty over the field (`omnitrack uncertainty`): the standard
//! uncertainty of a measured floor position and heading at every point of the field from
//! the calibration's and the floor frame's covariances, by linear propagation.
//!
//! At a field point, the robot's marker (heading phi = `yaw_offset_deg`, i.e. marker yaw
//! 0, P at the point) is projected into the image with the camera and floor frame as
//! estimated; those corner pixels are then held fixed and measured back (rays, plane
//! z = marker_height_m, rigid fit, P) with perturbed parameters. With theta the
//! intrinsics [fx, fy, cx, cy, dist...] and q the floor pose (a small rotation in the camera
//! frame, R' = exp(\[d\]x) R, and the translation of floor -> camera), the measured (x_p, y_p, phi) = m(theta, q) and
//!
//! ```text
//! G = dm/dtheta + dm/dq . dq/dtheta       (dq/dtheta: the floor frame re-solved from the
//!                                          same sheet with other intrinsics, ground.yaml)
//! cov = G cov(theta) G^T + dm/dq cov(q) dm/dq^T
//! ```
//!
//! the Jacobians by central differences of one standard deviation of each parameter. The
//! calibration's and the sheet images' noise are independent. Not included: the corner
//! noise of the run's own frames (run.csv's per-frame sigmas) and any error of the
//! models themselves (a marker height or a lens model that is wrong).

use crate::model::camera::Camera;
use crate::model::floor_frame::FloorFrame;
use crate::model::targets::robot::RobotSpec;
use crate::track::plane::{marker_model, planar_marker_pose, PlaneProjector};
use anyhow::{bail, Result};
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use serde::Serialize;

/// The uncertainty at one field point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FieldPoint {
    /// Floor x of P (m).
    pub x_m: f64,
    /// Floor y of P (m).
    pub y_m: f64,
    /// Radial standard uncertainty of P (mm): sqrt of the trace of its 2x2 covariance.
    pub sigma_xy_mm: f64,
    /// Standard uncertainty of the heading (deg).
    pub sigma_phi_deg: f64,
}

/// The uncertainty over a grid of the field.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldUncertainty {
    /// How it was propagated.
    pub method: String,
    /// Field size (m).
    pub field_m: (f64, f64),
    /// Grid columns (x) and rows (y); `points` is row by row from y = 0, without the
    /// points the camera does not see.
    pub grid: (usize, usize),
    /// The grid's points where the camera sees the whole marker.
    pub points: Vec<FieldPoint>,
    /// Grid points left out: the marker, with P there, is not wholly in the image (or
    /// behind the camera), so nothing would be measured there.
    pub unseen_points: usize,
    /// The uncertainty at the field's centre itself, when the camera sees it there.
    pub centre: Option<FieldPoint>,
    /// Largest sigma_xy_mm over the grid.
    pub max_sigma_xy_mm: f64,
    /// Largest sigma_phi_deg over the grid.
    pub max_sigma_phi_deg: f64,
}

/// The camera with intrinsic `i` ([fx, fy, cx, cy, dist...]) moved by `d`.
fn camera_moved(cam: &Camera, i: usize, d: f64) -> Camera {
    let mut c = cam.clone();
    match i {
        0 => c.fx += d,
        1 => c.fy += d,
        2 => c.cx += d,
        3 => c.cy += d,
        _ => c.dist[i - 4] += d,
    }
    c
}

/// The floor frame with pose parameter `i` moved by `d`: for i < 3 a rotation by `d` (rad)
/// about camera axis i applied after R (R' = exp([d e_i]x) R), else the translation's
/// component i - 3 (m): the parameters of ground.yaml's `pose_covariance`.
fn ground_moved(g: &FloorFrame, i: usize, d: f64) -> FloorFrame {
    let mut out = g.clone();
    if i < 3 {
        let mut w = Vector3::zeros();
        w[i] = d;
        out.r_floor_to_camera = Rotation3::from_scaled_axis(w).into_inner() * g.r_floor_to_camera;
    } else {
        out.t_floor_to_camera_m[i - 3] += d;
    }
    out
}

/// The linear propagation of a camera's and floor frame's covariances to what the
/// tracker measures: built once, evaluated at many points.
pub struct Propagator {
    cam: Camera,
    ground: FloorFrame,
    robot: RobotSpec,
    cov_int: DMatrix<f64>,
    cov_pose: DMatrix<f64>,
    sensitivity: DMatrix<f64>,
    nominal: PlaneProjector,
    /// For each parameter (intrinsics, then the 6 pose ones): the projectors moved by
    /// +- one standard deviation, and that deviation; `None` for fixed parameters.
    moved: Vec<Option<(PlaneProjector, PlaneProjector, f64)>>,
}

impl Propagator {
    /// A propagator for this camera (its `intrinsics_cov` required), floor frame (its
    /// `pose_cov` required) and robot. The errors say which covariance is missing; the
    /// caller names the file.
    pub fn new(cam: &Camera, ground: &FloorFrame, robot: &RobotSpec) -> Result<Propagator> {
        let Some(cov_int) = cam.intrinsics_cov.clone() else {
            bail!("no `intrinsics_covariance` (a camera.yaml from before omnitrack stored it, or a fisheye camera): calibrate again");
        };
        let Some(gc) = ground.pose_cov.clone() else {
            bail!("no `pose_covariance` (a ground.yaml from before omnitrack stored it, or a fisheye camera): run `omnitrack ground` again");
        };
        let p = cov_int.nrows();
        if gc.intrinsics_sensitivity.ncols() != p {
            bail!(
                "`pose_intrinsics_sensitivity` has {} columns but the camera has {p} intrinsics: the floor frame was made with another camera",
                gc.intrinsics_sensitivity.ncols()
            );
        }
        let mut moved = Vec::with_capacity(p + 6);
        for j in 0..p + 6 {
            let sd = if j < p {
                cov_int[(j, j)].sqrt()
            } else {
                gc.pose[(j - p, j - p)].sqrt()
            };
            if !(sd.is_finite() && sd > 0.0) {
                moved.push(None);
                continue;
            }
            let make = |d: f64| -> Result<PlaneProjector> {
                if j < p {
                    PlaneProjector::new(&camera_moved(cam, j, d), ground)
                } else {
                    PlaneProjector::new(cam, &ground_moved(ground, j - p, d))
                }
            };
            moved.push(Some((make(sd)?, make(-sd)?, sd)));
        }
        Ok(Propagator {
            cam: cam.clone(),
            ground: ground.clone(),
            robot: robot.clone(),
            cov_int,
            cov_pose: gc.pose,
            sensitivity: gc.intrinsics_sensitivity,
            nominal: PlaneProjector::new(cam, ground)?,
            moved,
        })
    }

    /// The covariance of (x_p, y_p, phi) (m², rad²) measured from the marker's corner
    /// pixels `px`.
    pub fn covariance_at_pixels(&mut self, px: &[(f64, f64); 4]) -> Result<Matrix3<f64>> {
        let p = self.cov_int.nrows();
        let mut jac = DMatrix::<f64>::zeros(3, p + 6);
        for (j, v) in self.moved.iter_mut().enumerate() {
            let Some((plus, minus, sd)) = v else { continue };
            let a = measure(plus, &self.robot, px)?;
            let b = measure(minus, &self.robot, px)?;
            let d = Vector3::new(a.x - b.x, a.y - b.y, wrap_rad(a.z - b.z)) / (2.0 * *sd);
            jac.set_column(j, &d);
        }
        let j_int = jac.columns(0, p).into_owned();
        let j_pose = jac.columns(p, 6).into_owned();
        let g = &j_int + &j_pose * &self.sensitivity;
        let cov =
            &g * &self.cov_int * g.transpose() + &j_pose * &self.cov_pose * j_pose.transpose();
        Ok(Matrix3::from_fn(|r, c| cov[(r, c)]))
    }

    /// The uncertainty of P measured at the floor point `p_m` (the marker at yaw 0).
    pub fn at_point(&mut self, p_m: (f64, f64)) -> Result<FieldPoint> {
        let px = marker_pixels(&self.cam, &self.ground, &self.robot, p_m);
        let (sxy, sphi) = crate::track::sigma::sigmas(&self.covariance_at_pixels(&px)?);
        Ok(FieldPoint {
            x_m: p_m.0,
            y_m: p_m.1,
            sigma_xy_mm: sxy,
            sigma_phi_deg: sphi,
        })
    }

    /// (x_p, y_p, phi in rad) measured from `px` with the parameters as estimated.
    pub fn measure(&mut self, px: &[(f64, f64); 4]) -> Result<Vector3<f64>> {
        measure(&mut self.nominal, &self.robot, px)
    }
}

/// Most grid points of a map: 1000 x 1000 (a 3 x 2.4 m field at 5 mm has 289 081).
pub const MAX_GRID_POINTS: usize = 1_000_000;

/// Whether a map's grid of `step_m` over `field_m` can be made: a positive step no
/// larger than the field's smaller side, at most [`MAX_GRID_POINTS`] points.
pub fn check_grid(field_m: (f64, f64), step_m: f64) -> Result<()> {
    if !(step_m > 0.0 && field_m.0 > 0.0 && field_m.1 > 0.0) {
        bail!("the field and the grid step must be positive");
    }
    if step_m > field_m.0.min(field_m.1) {
        bail!(
            "a grid step of {step_m} m does not fit the {} x {} m field: give at most its smaller side",
            field_m.0,
            field_m.1
        );
    }
    let (nx, ny) = (field_m.0 / step_m + 1.0, field_m.1 / step_m + 1.0);
    if nx * ny > MAX_GRID_POINTS as f64 {
        bail!(
            "a grid step of {step_m} m over the {} x {} m field makes {:.0} grid points (at most {MAX_GRID_POINTS}): give a larger step or a smaller field",
            field_m.0,
            field_m.1,
            nx * ny
        );
    }
    Ok(())
}

/// The field's uncertainty on a grid of `step_m` (the field's edges included), from the
/// camera's `intrinsics_cov` and the floor frame's `pose_cov` (see [`Propagator::new`]).
pub fn field_uncertainty(
    cam: &Camera,
    ground: &FloorFrame,
    robot: &RobotSpec,
    field_m: (f64, f64),
    step_m: f64,
) -> Result<FieldUncertainty> {
    check_grid(field_m, step_m)?;
    let mut prop = Propagator::new(cam, ground, robot)?;
    let nx = (field_m.0 / step_m).round() as usize + 1;
    let ny = (field_m.1 / step_m).round() as usize + 1;
    let mut points = Vec::with_capacity(nx * ny);
    let mut unseen_points = 0;
    for iy in 0..ny {
        for ix in 0..nx {
            let x = field_m.0 * ix as f64 / (nx - 1).max(1) as f64;
            let y = field_m.1 * iy as f64 / (ny - 1).max(1) as f64;
            if sees_marker(cam, ground, robot, (x, y)) {
                points.push(prop.at_point((x, y))?);
            } else {
                unseen_points += 1;
            }
        }
    }
    if points.is_empty() {
        bail!(
            "the camera sees the marker at none of the {} grid points of the {} x {} m field: check --field-m and the floor frame",
            nx * ny,
            field_m.0,
            field_m.1
        );
    }
    let mid = (0.5 * field_m.0, 0.5 * field_m.1);
    let centre = if sees_marker(cam, ground, robot, mid) {
        Some(prop.at_point(mid)?)
    } else {
        None
    };
    let max = |f: fn(&FieldPoint) -> f64| points.iter().map(f).fold(0.0, f64::max);
    Ok(FieldUncertainty {
        method: "linear propagation (central differences of one standard deviation)".into(),
        field_m,
        grid: (nx, ny),
        unseen_points,
        centre,
        max_sigma_xy_mm: max(|q| q.sigma_xy_mm),
        max_sigma_phi_deg: max(|q| q.sigma_phi_deg),
        points,
    })
}

/// Whether the whole marker, with P at `p_m`, is in front of the camera and inside its
/// image (a marker cut by the image border is never measured).
pub fn sees_marker(cam: &Camera, ground: &FloorFrame, robot: &RobotSpec, p_m: (f64, f64)) -> bool {
    let (mx, my, _) = robot.marker_pose(p_m.0, p_m.1, robot.yaw_offset_deg);
    let model = marker_model(robot.marker_size_m);
    let (w, h) = (f64::from(cam.width), f64::from(cam.height));
    model.iter().all(|&(a, b)| {
        let f = Vector3::new(mx + a, my + b, robot.marker_height_m);
        let c = ground.r_floor_to_camera * f + ground.t_floor_to_camera_m;
        if c.z <= 1e-6 {
            return false;
        }
        let (u, v) = cam.project_camera_point(&c);
        u.is_finite() && v.is_finite() && u >= 0.0 && v >= 0.0 && u < w && v < h
    })
}

/// The corner pixels of the robot's marker with P at `p_m` (marker yaw 0), through the
/// camera and floor frame as estimated.
pub fn marker_pixels(
    cam: &Camera,
    ground: &FloorFrame,
    robot: &RobotSpec,
    p_m: (f64, f64),
) -> [(f64, f64); 4] {
    let (mx, my, _) = robot.marker_pose(p_m.0, p_m.1, robot.yaw_offset_deg);
    let model = marker_model(robot.marker_size_m);
    model.map(|(a, b)| {
        let f = Vector3::new(mx + a, my + b, robot.marker_height_m);
        cam.project_camera_point(&(ground.r_floor_to_camera * f + ground.t_floor_to_camera_m))
    })
}

/// (x_p, y_p, phi in rad) measured from `px` with `proj`.
fn measure(
    proj: &mut PlaneProjector,
    robot: &RobotSpec,
    px: &[(f64, f64); 4],
) -> Result<Vector3<f64>> {
    let mut buf = Vec::with_capacity(4);
    let m = planar_marker_pose(
        proj,
        px,
        robot.marker_size_m,
        robot.marker_height_m,
        &mut buf,
    )?;
    let (x, y, phi) = robot.body_pose(m.x_m, m.y_m, m.yaw_deg);
    Ok(Vector3::new(x, y, phi.to_radians()))
}

/// An angle difference wrapped to (-pi, pi].
fn wrap_rad(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI {
        w - t
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::camera::LensModel;

    fn robot() -> RobotSpec {
        RobotSpec {
            dictionary: "DICT_4X4_50".into(),
            marker_id: 7,
            marker_size_m: 0.15,
            marker_height_m: 0.35,
            p_offset_m: [0.0, 0.0],
            yaw_offset_deg: 0.0,
            max_speed_m_s: 1.5,
        }
    }

    #[test]
    fn a_principal_point_error_shifts_the_floor_by_depth_over_focal_length() {
        // A pinhole camera 4 m above the field's centre looking straight down, the floor
        // frame known exactly and not re-solved: cx uncertain by 1 px moves every ray by
        // 1/fx, i.e. the marker plane point by (4 - 0.35) / fx along x, and turns nothing.
        let mut cam = crate::model::camera::test_camera_4k(LensModel::Standard, vec![0.0; 5]);
        let mut cov = DMatrix::zeros(9, 9);
        cov[(2, 2)] = 1.0;
        cam.intrinsics_cov = Some(cov);
        let mut g =
            crate::calib::floor_frame::nominal_floor_frame(&cam, (3.0, 2.4), 4.0, 0.0).unwrap();
        let gc = g.pose_cov.as_mut().unwrap();
        gc.intrinsics_sensitivity = DMatrix::zeros(6, 9);
        gc.pose = DMatrix::zeros(6, 6);
        let mut prop = Propagator::new(&cam, &g, &robot()).unwrap();
        let p = prop.at_point((1.5, 1.2)).unwrap();
        let expected_mm = 1000.0 * 3.65 / cam.fx;
        assert!(
            (p.sigma_xy_mm - expected_mm).abs() < 1e-6 * expected_mm,
            "{p:?}"
        );
        assert!(p.sigma_phi_deg < 1e-9, "{p:?}");
        // The floor frame's translation uncertain by 1 mm along camera x (floor x): P by
        // 1 mm too, wherever it is.
        cam.intrinsics_cov = Some(DMatrix::zeros(9, 9));
        g.pose_cov.as_mut().unwrap().pose[(3, 3)] = 1e-6;
        let mut prop = Propagator::new(&cam, &g, &robot()).unwrap();
        for q in [(1.5, 1.2), (0.1, 2.3)] {
            let p = prop.at_point(q).unwrap();
            assert!((p.sigma_xy_mm - 1.0).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn missing_covariances_are_named() {
        let cam = crate::model::camera::test_camera_4k(LensModel::Standard, vec![0.0; 5]);
        let g = crate::calib::floor_frame::nominal_floor_frame(&cam, (3.0, 2.4), 4.0, 0.1).unwrap();
        let e = Propagator::new(&cam, &g, &robot())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no `intrinsics_covariance`"), "{e}");
    }

    #[test]
    fn a_grid_of_more_points_than_a_map_holds_is_refused_before_any_work() {
        let cam = crate::model::camera::test_camera_4k(LensModel::Standard, vec![0.0; 5]);
        let g = crate::calib::floor_frame::nominal_floor_frame(&cam, (3.0, 2.4), 4.0, 0.1).unwrap();
        // 1000 m at 0.5 m: 2001 x 2001 points (the camera's missing covariances would be
        // the next error: the grid is checked first).
        let e = field_uncertainty(&cam, &g, &robot(), (1000.0, 1000.0), 0.5)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("4004001 grid points (at most 1000000)"), "{e}");
        let e = field_uncertainty(&cam, &g, &robot(), (3.0, 2.4), 0.005)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no `intrinsics_covariance`"), "{e}");
    }
}
