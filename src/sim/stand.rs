//! The simulated stand's geometry: the true camera (intrinsics, lens, pose above the
//! field), the floor, and where calibration boards are held. Defaults follow the paper:
//! a 3000 x 2400 mm field, an ELP 4K camera (3840 x 2160) 4070 mm above it, looking down
//! with a small tilt.
//!
//! # Frames
//! World = floor frame (docs/conventions.md): origin at the bottom-left corner of the field, which
//! is where the reference sheet lies in the ground image; x along the field's 3 m side,
//! y along its 2.4 m side, z up. The camera frame is OpenCV's (x right, y down, z along
//! the optical axis); [`StandConfig::floor_to_camera`] maps floor coordinates into it.

use crate::model::camera::{Camera, LensModel};
use crate::model::stand::{Field, Stand};
use crate::sim::render::{rot_x, rot_y, rot_z, PlanarObject, Pose, Sensor};
use crate::sim::surfaces::FloorSurface;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Geometry and optics of the simulated stand (the `[stand]` table of sim.toml).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StandConfig {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length along x at this resolution (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Distortion k1 k2 p1 p2 k3 (OpenCV standard model).
    pub dist: Vec<f64>,
    /// Field size (m).
    pub field_m: (f64, f64),
    /// Height of the camera's centre above the floor (m).
    pub camera_height_m: f64,
    /// Camera tilt about the floor x axis (deg).
    pub tilt_x_deg: f64,
    /// Camera tilt about the floor y axis (deg).
    pub tilt_y_deg: f64,
    /// Rotation of the image about the vertical (deg): image x is along floor x at 0.
    pub yaw_deg: f64,
    /// Sensor model.
    pub sensor: Sensor,
    /// Samples per axis in pixels crossed by an edge.
    pub samples: usize,
}

impl Default for StandConfig {
    fn default() -> Self {
        StandConfig {
            width: 3840,
            height: 2160,
            fx: 3010.0,
            fy: 3004.0,
            cx: 1931.5,
            cy: 1071.2,
            dist: vec![-0.30, 0.11, 0.0004, -0.0006, -0.02],
            field_m: crate::model::stand::Field::PAPER.size_m(),
            camera_height_m: 4.07,
            tilt_x_deg: 0.8,
            tilt_y_deg: -0.6,
            yaw_deg: 1.2,
            sensor: Sensor::default(),
            samples: 8,
        }
    }
}

impl StandConfig {
    /// How the stand's stills are rendered: its sensor and edge samples, a grey
    /// background where no surface is hit, noise seeded by `seed`.
    pub fn still_options(&self, seed: u64) -> crate::sim::render::StillOptions {
        crate::sim::render::StillOptions {
            samples: self.samples,
            sensor: self.sensor,
            background: 0.3,
            seed,
        }
    }

    /// One grey still of `objects` (in the floor frame) through the stand's sensor.
    pub fn render_still_of(
        &self,
        map: &crate::sim::render::RayMap,
        objects: &[PlanarObject],
        seed: u64,
    ) -> anyhow::Result<opencv::core::Mat> {
        let opts = self.still_options(seed);
        crate::sim::render::render_still(
            &self.camera(),
            map,
            objects,
            &self.floor_to_camera(),
            &opts,
        )
    }

    /// The same stand seen at another resolution (intrinsics scaled; the sensor blur is
    /// scaled with the pixel size).
    pub fn at_resolution(&self, width: u32, height: u32) -> StandConfig {
        let s = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        let mut c = self.clone();
        c.width = width;
        c.height = height;
        c.fx *= s;
        c.fy *= sy;
        c.cx = (self.cx + 0.5) * s - 0.5;
        c.cy = (self.cy + 0.5) * sy - 0.5;
        c.sensor.blur_sigma_px = (self.sensor.blur_sigma_px * s).max(0.5);
        c
    }

    /// The true camera (with the sensor's rolling-shutter read-out time).
    pub fn camera(&self) -> Camera {
        Camera {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            dist: self.dist.clone(),
            model: LensModel::Standard,
            rms_px: 0.0,
            intrinsics_cov: None,
            readout_s: self.sensor.readout_s,
        }
    }

    /// Floor -> camera transform: the camera above the field centre looking down.
    pub fn floor_to_camera(&self) -> Pose {
        // Looking straight down: camera x = floor x, camera y = -floor y, camera z = -floor z.
        let down = Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
        ));
        let r_cam_to_floor =
            rot_z(self.yaw_deg) * rot_x(self.tilt_x_deg) * rot_y(self.tilt_y_deg) * down.inverse();
        let centre = Vector3::new(
            0.5 * self.field_m.0,
            0.5 * self.field_m.1,
            self.camera_height_m,
        );
        Pose::from_parts(centre.into(), r_cam_to_floor).inverse()
    }

    /// The true floor frame, in ground.yaml's terms.
    pub fn true_floor_frame(&self) -> crate::model::floor_frame::FloorFrame {
        let p = self.floor_to_camera();
        crate::model::floor_frame::FloorFrame {
            r_floor_to_camera: p.rotation.into_inner(),
            t_floor_to_camera_m: p.translation.vector,
            reprojection_px: 0.0,
            points: 0,
            images: 0,
            image_reprojection_px: Vec::new(),
            pose_cov: None,
            camera_intrinsics: Some(self.camera().intrinsics_record()),
        }
    }

    /// The true stand as the measurement sees it: the true camera and floor frame, the
    /// `robot`, the field (no files: errors name "the camera file"...).
    pub fn true_stand(&self, robot: &crate::model::targets::robot::RobotSpec) -> Stand {
        let field = Field {
            width_m: self.field_m.0,
            height_m: self.field_m.1,
        };
        Stand::new(self.camera(), self.true_floor_frame(), robot.clone(), field)
    }

    /// The floor with the field's outline taped on it.
    pub fn floor(&self) -> PlanarObject {
        PlanarObject {
            pose: Pose::identity(),
            surface: Arc::new(FloorSurface {
                field_m: self.field_m,
                tape_m: 0.05,
            }),
        }
    }

    /// Poses (board -> camera) at which a board of `size_m` is held under the camera for
    /// calibration: spread over the whole image, including its corners, 1.1-2.2 m from
    /// the camera, tilted up to 35 degrees about each axis. Deterministic from `seed`.
    pub fn calibration_poses(&self, size_m: (f64, f64), n: usize, seed: u64) -> Vec<Pose> {
        let cam = self.camera();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (gx, gy) = (5usize, 4usize);
        (0..n)
            .map(|k| {
                // Target of the board centre: first the four image corners (where the
                // lens model is least constrained), then jittered cells of a grid.
                let (u, v) = if k < 4 {
                    let (a, b) = [(0.1, 0.12), (0.9, 0.12), (0.1, 0.88), (0.9, 0.88)][k];
                    (a * cam.width as f64, b * cam.height as f64)
                } else {
                    let cell = (k - 4) % (gx * gy);
                    let (ci, cj) = (cell % gx, cell / gx);
                    (
                        (ci as f64 + rng.gen_range(0.2..0.8)) / gx as f64 * cam.width as f64,
                        (cj as f64 + rng.gen_range(0.2..0.8)) / gy as f64 * cam.height as f64,
                    )
                };
                let z = rng.gen_range(1.1..2.2);
                let (xn, yn) = undistort_one(&cam, u, v);
                let centre = Vector3::new(xn * z, yn * z, z);
                let tilt_a = rng.gen_range(-35.0..35.0);
                let tilt_b = rng.gen_range(-35.0..35.0);
                let spin = rng.gen_range(-30.0..30.0) + if k % 3 == 1 { 90.0 } else { 0.0 };
                let r = rot_x(tilt_a) * rot_y(tilt_b) * rot_z(spin);
                let half = Vector3::new(0.5 * size_m.0, 0.5 * size_m.1, 0.0);
                Pose::from_parts((centre - r * half).into(), r)
            })
            .collect()
    }
}

/// Undistorts one pixel with the simulator's own lens inversion (for placing objects).
fn undistort_one(cam: &Camera, u: f64, v: f64) -> (f64, f64) {
    super::lens::pixel_to_normalized(cam, u, v)
        .unwrap_or(((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy))
}

/// Renders the board of `layout` held at `board_to_camera` over the stand's floor.
pub fn render_board_view(
    stand: &StandConfig,
    map: &crate::sim::render::RayMap,
    layout: &crate::model::targets::board::BoardLayout,
    board_to_camera: &Pose,
    seed: u64,
) -> anyhow::Result<opencv::core::Mat> {
    stand.render_still_of(
        map,
        &board_view_objects(stand, layout, board_to_camera),
        seed,
    )
}

/// The scene of a calibration view: the stand's floor and the board of `layout` held at
/// `board_to_camera`.
pub fn board_view_objects(
    stand: &StandConfig,
    layout: &crate::model::targets::board::BoardLayout,
    board_to_camera: &Pose,
) -> Vec<PlanarObject> {
    let floor_to_camera = stand.floor_to_camera();
    let board_to_floor = floor_to_camera.inverse() * board_to_camera;
    vec![
        stand.floor(),
        PlanarObject {
            pose: board_to_floor,
            surface: Arc::new(crate::sim::surfaces::BoardSurface {
                layout: layout.clone(),
                margin_m: 0.5 * layout.spec.square_m,
            }),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn camera_looks_down_at_field_centre() {
        let s = StandConfig::default();
        let f2c = s.floor_to_camera();
        let c = s.camera();
        let centre = (f2c * Point3::new(1.5, 1.2, 0.0)).coords;
        assert!((centre.z - 4.07).abs() < 0.01, "{centre:?}");
        let (u, v) = c.project_camera_point(&centre);
        assert!(
            (u - c.cx).abs() < 80.0 && (v - c.cy).abs() < 80.0,
            "{u} {v}"
        );
        // Floor +x runs to the image right, floor +y to the image top.
        let px = c.project_camera_point(&(f2c * Point3::new(2.5, 1.2, 0.0)).coords);
        let py = c.project_camera_point(&(f2c * Point3::new(1.5, 2.2, 0.0)).coords);
        assert!(px.0 > u + 500.0 && py.1 < v - 500.0);
        // The whole field is in view.
        for (x, y) in [(0.0, 0.0), (3.0, 0.0), (0.0, 2.4), (3.0, 2.4)] {
            let (a, b) = c.project_camera_point(&(f2c * Point3::new(x, y, 0.0)).coords);
            assert!(
                a > 0.0 && b > 0.0 && a < c.width as f64 && b < c.height as f64,
                "{x},{y}: {a},{b}"
            );
        }
    }
}
