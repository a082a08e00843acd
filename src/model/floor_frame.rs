//! The floor frame as the camera sees it: floor-to-camera extrinsics and ground.yaml.
//!
//! Floor frame (docs/conventions.md): origin at the reference sheet's bottom-left corner,
//! x along its width, y along its height, z up towards the camera, metres.
//! `R_floor_to_camera`, `t_floor_to_camera` map floor coordinates into the camera frame:
//! X_cam = R X_floor + t. Finding it from images is `calib::floor_frame`'s job.

use crate::model::camera::{self, Camera};
use anyhow::{bail, Result};
use nalgebra::{Matrix3, Vector3};
use opencv::core::{self, FileStorage, Mat};
use opencv::prelude::*;
use std::path::Path;

/// Farthest a stand's camera may be from the floor frame's origin (m), along any axis.
pub const MAX_CAMERA_DISTANCE_M: f64 = 100.0;

/// The floor frame as seen by the camera (ground.yaml).
#[derive(Debug, Clone, PartialEq)]
pub struct FloorFrame {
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
    /// RMS reprojection error of each image's points (px), in the order given; empty
    /// when unknown (the true floor frame of the simulator, older files).
    pub image_reprojection_px: Vec<f64>,
    /// The pose's covariance and sensitivity to the intrinsics, from its fit; `None`
    /// when unknown (older files, fisheye cameras, the simulator's true floor frame).
    pub pose_cov: Option<FloorFrameCovariance>,
    /// The camera the floor frame was found with ([`Camera::intrinsics_record`]: width,
    /// height, fx, fy, cx, cy, the distortion coefficients), ground.yaml's
    /// `camera_intrinsics`: the pose absorbs that calibration's errors, so it holds for
    /// that camera only ([`FloorFrame::check_camera`]). `None` in files written before
    /// it was recorded.
    pub camera_intrinsics: Option<Vec<f64>>,
}

/// The uncertainty of a floor frame's pose, parametrised as a small rotation (dx, dy, dz)
/// about the camera's axes applied after R_floor_to_camera (R' = exp(\[d\]x) R) and the
/// translation (tx, ty, tz) of floor -> camera: rad and m.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorFrameCovariance {
    /// Covariance of the pose from the reference points' noise (ground.yaml's
    /// `pose_covariance`, 6 x 6).
    pub pose: nalgebra::DMatrix<f64>,
    /// d(pose)/d(intrinsics [fx, fy, cx, cy, dist...]): how the pose solved from the same
    /// points moves with the intrinsics (`pose_intrinsics_sensitivity`, 6 x (4 + dist)).
    pub intrinsics_sensitivity: nalgebra::DMatrix<f64>,
}

impl FloorFrame {
    /// The camera centre in the floor frame (m).
    pub fn camera_centre_m(&self) -> Vector3<f64> {
        -(self.r_floor_to_camera.transpose() * self.t_floor_to_camera_m)
    }

    /// Checks that `camera` is the camera this floor frame was found with (its recorded
    /// `camera_intrinsics`, each value within a relative 1e-9): a floor frame found with
    /// another calibration of the same camera measures P millimetres off (the pose took up
    /// that calibration's errors) while every sigma says tenths. Files that record no
    /// camera pass. `ground` and `camera` name the files in the error.
    pub fn check_camera(&self, camera: &Camera, ground: &Path, camera_file: &Path) -> Result<()> {
        let Some(rec) = &self.camera_intrinsics else {
            return Ok(());
        };
        let now = camera.intrinsics_record();
        let same = rec.len() == now.len()
            && rec
                .iter()
                .zip(&now)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0));
        if same {
            return Ok(());
        }
        let show = |v: &[f64]| match v {
            [w, h, fx, fy, cx, cy, ..] => {
                format!("{w}x{h}, fx {fx:.3}, fy {fy:.3}, cx {cx:.3}, cy {cy:.3} px")
            }
            _ => format!("{} values", v.len()),
        };
        bail!(
            "{}: field `camera_intrinsics`: the floor frame was found with another camera ({}) than {} ({}{}): a floor frame holds only for the calibration it was found with; run `omnitrack ground` again with {}",
            ground.display(),
            show(rec),
            camera_file.display(),
            show(&now),
            if rec.len() == now.len() { "" } else { ", another lens model" },
            camera_file.display()
        )
    }

    /// Writes ground.yaml through OpenCV's FileStorage, into the output set.
    pub fn save(&self, set: &crate::io::OutputSet, path: &Path) -> Result<()> {
        let tmp = set.temp_file(path)?;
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
            if !self.image_reprojection_px.is_empty() {
                let row: Vec<f64> = self.image_reprojection_px.clone();
                fs.write_mat(
                    "image_reprojection_px",
                    &Mat::from_slice(&row)?.try_clone()?,
                )?;
            }
            if let Some(c) = &self.camera_intrinsics {
                fs.write_mat("camera_intrinsics", &Mat::from_slice(c)?.try_clone()?)?;
            }
            if let Some(c) = &self.pose_cov {
                camera::write_matrix(&mut fs, "pose_covariance", &camera::symmetric(&c.pose))?;
                camera::write_matrix(
                    &mut fs,
                    "pose_intrinsics_sensitivity",
                    &c.intrinsics_sensitivity,
                )?;
            }
            fs.release()?;
        }
        tmp.commit()
    }

    /// Reads ground.yaml; errors name the file and field.
    pub fn load(path: &Path) -> Result<FloorFrame> {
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
        let image_reprojection_px = match camera::node(&fs, "image_reprojection_px")? {
            Some(_) => camera::mat_to_vec(&camera::read_mat(&fs, path, "image_reprojection_px")?),
            None => Vec::new(),
        };
        if !(reprojection_px.is_finite() && (0.0..=1000.0).contains(&reprojection_px)) {
            bail!("{p}: field `reprojection_px`: {reprojection_px} px is not an RMS reprojection error (0 to 1000 px)");
        }
        let frame = FloorFrame {
            r_floor_to_camera: rm,
            t_floor_to_camera_m: Vector3::new(tv[0], tv[1], tv[2]),
            reprojection_px,
            points: count("points")?,
            images: count("images")?,
            image_reprojection_px,
            pose_cov: None,
            camera_intrinsics: match camera::node(&fs, "camera_intrinsics")? {
                Some(_) => Some(camera::mat_to_vec(&camera::read_mat(
                    &fs,
                    path,
                    "camera_intrinsics",
                )?)),
                None => None,
            },
        };
        let centre = frame.camera_centre_m();
        if !(centre.iter().all(|v| v.is_finite()) && centre.amax() <= MAX_CAMERA_DISTANCE_M) {
            bail!(
                "{p}: field `t_floor_to_camera`: puts the camera at ({:.3e}, {:.3e}, {:.3e}) m in the floor frame, more than {MAX_CAMERA_DISTANCE_M} m from its origin: no stand's camera",
                centre.x,
                centre.y,
                centre.z
            );
        }
        if centre.z <= 0.0 {
            bail!(
                "{p}: fields `R_floor_to_camera`, `t_floor_to_camera`: put the camera at z = {:.3} m, not above the floor (z is up, towards the camera)",
                centre.z
            );
        }
        Ok(FloorFrame {
            pose_cov: read_ground_covariance(&fs, path)?,
            ..frame
        })
    }
}

/// ground.yaml's optional `pose_covariance` (6 x 6) and `pose_intrinsics_sensitivity`
/// (6 rows): both or neither.
fn read_ground_covariance(fs: &FileStorage, path: &Path) -> Result<Option<FloorFrameCovariance>> {
    let pose = camera::read_optional_matrix(fs, path, "pose_covariance", 6, 6)?;
    if let Some(c) = &pose {
        // A rotation off by more than a right angle, a position by more than 100 m: no
        // floor frame fit can be.
        let limits = [std::f64::consts::FRAC_PI_2; 3]
            .into_iter()
            .chain([100.0; 3])
            .collect::<Vec<_>>();
        camera::check_covariance(path, "pose_covariance", c, &limits)?;
    }
    let sens = match camera::node(fs, "pose_intrinsics_sensitivity")? {
        Some(_) => {
            let m = camera::read_mat(fs, path, "pose_intrinsics_sensitivity")?;
            if m.rows() != 6 {
                bail!(
                    "{}: field `pose_intrinsics_sensitivity` must have 6 rows, found {}",
                    path.display(),
                    m.rows()
                );
            }
            let cols = m.cols() as usize;
            let v = camera::mat_to_vec(&m);
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                bail!(
                    "{}: field `pose_intrinsics_sensitivity`: {x} is not finite",
                    path.display()
                );
            }
            Some(nalgebra::DMatrix::from_row_slice(6, cols, &v))
        }
        None => None,
    };
    match (pose, sens) {
        (Some(pose), Some(intrinsics_sensitivity)) => Ok(Some(FloorFrameCovariance {
            pose,
            intrinsics_sensitivity,
        })),
        (None, None) => Ok(None),
        _ => bail!(
            "{}: fields `pose_covariance` and `pose_intrinsics_sensitivity` go together; one is missing",
            path.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 4 m above the origin looking down (floor y to camera -y, floor z to -z).
    fn frame() -> FloorFrame {
        FloorFrame {
            r_floor_to_camera: Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
            t_floor_to_camera_m: Vector3::new(0.0, 0.0, 4.0),
            reprojection_px: 0.1,
            points: 24,
            images: 1,
            image_reprojection_px: vec![],
            pose_cov: None,
            camera_intrinsics: None,
        }
    }

    /// A 960x540 pinhole camera with some distortion.
    fn camera() -> Camera {
        Camera {
            width: 960,
            height: 540,
            fx: 700.25,
            fy: 700.5,
            cx: 480.125,
            cy: 270.0625,
            dist: vec![-0.1, 0.01, 0.0, 0.0, 0.0],
            model: camera::LensModel::Standard,
            rms_px: 0.07,
            intrinsics_cov: None,
            readout_s: 0.0,
        }
    }

    #[test]
    fn a_floor_frame_holds_only_for_the_camera_it_was_found_with() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("ground.yaml");
        let cam = camera();
        let found = FloorFrame {
            camera_intrinsics: Some(cam.intrinsics_record()),
            ..frame()
        };
        found.save(&crate::io::OutputSet::at_once(), &p).unwrap();
        let back = FloorFrame::load(&p).unwrap();
        assert_eq!(back.camera_intrinsics, found.camera_intrinsics);
        let (g, c) = (
            Path::new("stand/ground.yaml"),
            Path::new("stand/camera.yaml"),
        );
        back.check_camera(&cam, g, c).unwrap();
        // The same calibration with a read-out time added by `readout --write`: the same.
        let timed = Camera {
            readout_s: 0.03,
            ..cam.clone()
        };
        back.check_camera(&timed, g, c).unwrap();
        // Another calibration of the camera: cx 0.1 px off, or k1 changed.
        for other in [
            Camera {
                cx: 480.225,
                ..cam.clone()
            },
            Camera {
                dist: vec![-0.1001, 0.01, 0.0, 0.0, 0.0],
                ..cam.clone()
            },
        ] {
            let e = back.check_camera(&other, g, c).unwrap_err().to_string();
            assert!(
                e.starts_with("stand/ground.yaml: field `camera_intrinsics`: the floor frame was found with another camera (960x540, fx 700.250, fy 700.500, cx 480.125, cy 270.062 px) than stand/camera.yaml")
                    && e.ends_with("run `omnitrack ground` again with stand/camera.yaml"),
                "{e}"
            );
        }
        // A file from before the record: no camera to check against.
        frame().check_camera(&cam, g, c).unwrap();
    }

    #[test]
    fn a_floor_frame_no_stand_can_have_is_refused_by_field() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("ground.yaml");
        let set = crate::io::OutputSet::at_once();
        frame().save(&set, &p).unwrap();
        assert_eq!(FloorFrame::load(&p).unwrap().camera_centre_m().z, 4.0);
        let cases = [
            (
                Vector3::new(0.0, 0.0, 4e9),
                0.1,
                "more than 100 m from its origin",
            ),
            (
                Vector3::new(0.0, 0.0, -4.0),
                0.1,
                "at z = -4.000 m, not above the floor",
            ),
            (
                Vector3::new(0.0, 0.0, 4.0),
                -3.0,
                "field `reprojection_px`: -3 px",
            ),
        ];
        for (t, rms, want) in cases {
            let f = FloorFrame {
                t_floor_to_camera_m: t,
                reprojection_px: rms,
                ..frame()
            };
            f.save(&set, &p).unwrap();
            let e = FloorFrame::load(&p).unwrap_err().to_string();
            assert!(e.contains("ground.yaml") && e.contains(want), "{want}: {e}");
        }
    }
}
