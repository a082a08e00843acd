//! Frames of a simulated run: the robot's top plate with its marker, moving over a static
//! scene. The static scene is rendered once (linear image and its blurred version); each
//! frame re-renders and re-blurs only the robot's neighbourhood, then exposes the whole
//! frame with fresh sensor noise. A 4K frame therefore costs a small region of ray
//! casting plus one pass of noise.

use crate::camera::Camera;
use crate::robot::RobotSpec;
use crate::sim::render::{render_linear, rot_z, PlanarObject, Pose, RayMap, Sensor};
use crate::sim::surfaces::{MarkerSurface, PlacedMarker};
use anyhow::Result;
use nalgebra::Vector3;
use opencv::core::{Mat, Rect};
use opencv::prelude::*;
use std::sync::Arc;

/// What the robot looks like from above.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLook {
    /// Frame length along the body y axis (m), Table 3: 1.050.
    pub frame_length_m: f64,
    /// Frame width along the body x axis (m), Table 3: 0.960.
    pub frame_width_m: f64,
    /// Reflectance of the top plate.
    pub plate: f32,
    /// White margin around the marker (m).
    pub backing_m: f64,
}

impl Default for RobotLook {
    fn default() -> Self {
        RobotLook {
            frame_length_m: 1.050,
            frame_width_m: 0.960,
            plate: 0.18,
            backing_m: 0.03,
        }
    }
}

/// Renders the frames of runs over one static scene.
pub struct RunRenderer {
    cam: Camera,
    map: Arc<RayMap>,
    floor_to_camera: Pose,
    statics: Vec<PlanarObject>,
    plate: Arc<MarkerSurface>,
    robot: RobotSpec,
    look: RobotLook,
    sensor: Sensor,
    samples: usize,
    static_linear: Vec<f32>,
    static_blurred: Vec<f32>,
    frame_linear: Vec<f32>,
    frame_blurred: Vec<f32>,
    gain: Vec<f32>,
    out: Vec<u8>,
    dirty: Option<Rect>,
}

impl RunRenderer {
    /// Prepares the static scene `statics` (floor, sheets...) seen from `floor_to_camera`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cam: &Camera,
        map: Arc<RayMap>,
        floor_to_camera: Pose,
        statics: Vec<PlanarObject>,
        robot: &RobotSpec,
        look: &RobotLook,
        sensor: &Sensor,
        samples: usize,
    ) -> Result<RunRenderer> {
        let (w, h) = (cam.width as usize, cam.height as usize);
        let mut static_linear = vec![0f32; w * h];
        render_linear(
            &map,
            &statics,
            &floor_to_camera,
            Rect::new(0, 0, w as i32, h as i32),
            samples,
            0.3,
            &mut static_linear,
        );
        let mut m = Mat::from_slice(&static_linear)?
            .reshape(1, h as i32)?
            .try_clone()?;
        sensor.blur(&mut m)?;
        let static_blurred = m.data_typed::<f32>()?.to_vec();
        let dict = crate::detect::dictionary_by_name(&robot.dictionary)?;
        let bits = crate::detect::marker_bits(&dict, robot.marker_id)?;
        // The marker in the body frame: centre at -p_offset, rotated by -yaw_offset.
        let marker = PlacedMarker {
            centre_m: (-robot.p_offset_m[0], -robot.p_offset_m[1]),
            size_m: robot.marker_size_m,
            yaw_deg: -robot.yaw_offset_deg,
            bits,
        };
        let (hw, hl) = (0.5 * look.frame_width_m, 0.5 * look.frame_length_m);
        let plate = Arc::new(MarkerSurface::new(
            (-hw, -hl, hw, hl),
            look.plate,
            look.backing_m,
            vec![marker],
        ));
        Ok(RunRenderer {
            cam: cam.clone(),
            map,
            floor_to_camera,
            statics,
            plate,
            robot: robot.clone(),
            look: look.clone(),
            sensor: *sensor,
            samples,
            frame_linear: static_linear.clone(),
            static_linear,
            frame_blurred: static_blurred.clone(),
            static_blurred,
            gain: sensor.gain_map(cam),
            out: vec![0u8; w * h],
            dirty: None,
        })
    }

    /// The plate's pose (plate frame = body frame at the marker height -> floor).
    fn plate_pose(&self, x_p: f64, y_p: f64, phi_deg: f64) -> Pose {
        Pose {
            r: rot_z(phi_deg),
            t: Vector3::new(x_p, y_p, self.robot.marker_height_m),
        }
    }

    /// Pixel bounding box of the plate at this pose, grown by `margin` px and clamped;
    /// `None` when the plate is out of view.
    fn plate_roi(&self, pose: &Pose, margin: i32) -> Option<Rect> {
        let (hw, hl) = (
            0.5 * self.look.frame_width_m,
            0.5 * self.look.frame_length_m,
        );
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let n = 24;
        for k in 0..4 * n {
            let s = (k % n) as f64 / n as f64;
            let (u, v) = match k / n {
                0 => (-hw + 2.0 * hw * s, -hl),
                1 => (hw, -hl + 2.0 * hl * s),
                2 => (hw - 2.0 * hw * s, hl),
                _ => (-hw, hl - 2.0 * hl * s),
            };
            let pc = self
                .floor_to_camera
                .apply(&pose.apply(&Vector3::new(u, v, 0.0)));
            if pc.z <= 0.0 {
                continue;
            }
            let (px, py) = self.cam.project_camera_point(&pc);
            x0 = x0.min(px);
            y0 = y0.min(py);
            x1 = x1.max(px);
            y1 = y1.max(py);
        }
        if !x0.is_finite() {
            return None;
        }
        let r = Rect::new(
            x0.floor() as i32 - margin,
            y0.floor() as i32 - margin,
            (x1 - x0).ceil() as i32 + 2 * margin + 1,
            (y1 - y0).ceil() as i32 + 2 * margin + 1,
        );
        crate::detect::clamp_rect(r, self.cam.width as i32, self.cam.height as i32)
    }

    /// Renders the frame with the robot's point P at (x_p, y_p) heading phi_deg (floor
    /// frame), noise seeded by `seed`; returns the 8-bit grey frame (row-major).
    pub fn frame(&mut self, x_p: f64, y_p: f64, phi_deg: f64, seed: u64) -> Result<&[u8]> {
        self.frame_with(x_p, y_p, phi_deg, &[], seed)
    }

    /// Like [`RunRenderer::frame`], with extra objects in the scene for this frame only
    /// (an occluder over the marker, a second robot...). They must lie within the
    /// robot's neighbourhood (they are rendered in its region of the frame only).
    pub fn frame_with(
        &mut self,
        x_p: f64,
        y_p: f64,
        phi_deg: f64,
        extra: &[PlanarObject],
        seed: u64,
    ) -> Result<&[u8]> {
        let w = self.cam.width as usize;
        let h = self.cam.height as usize;
        let blur_margin = (3.0 * self.sensor.blur_sigma_px).ceil() as i32 + 2;
        // Restore the static scene where the robot was.
        if let Some(d) = self.dirty.take() {
            for y in d.y as usize..(d.y + d.height) as usize {
                let a = y * w + d.x as usize;
                let b = a + d.width as usize;
                self.frame_linear[a..b].copy_from_slice(&self.static_linear[a..b]);
                self.frame_blurred[a..b].copy_from_slice(&self.static_blurred[a..b]);
            }
        }
        let pose = self.plate_pose(x_p, y_p, phi_deg);
        if let Some(roi) = self.plate_roi(&pose, 2) {
            let mut objects = self.statics.clone();
            objects.push(PlanarObject {
                pose,
                surface: self.plate.clone(),
            });
            objects.extend_from_slice(extra);
            render_linear(
                &self.map,
                &objects,
                &self.floor_to_camera,
                roi,
                self.samples,
                0.3,
                &mut self.frame_linear,
            );
            // Blur the region plus a margin, write back the region grown by the blur reach.
            let outer = crate::detect::clamp_rect(
                Rect::new(
                    roi.x - 2 * blur_margin,
                    roi.y - 2 * blur_margin,
                    roi.width + 4 * blur_margin,
                    roi.height + 4 * blur_margin,
                ),
                w as i32,
                h as i32,
            )
            .unwrap_or(roi);
            let inner = crate::detect::clamp_rect(
                Rect::new(
                    roi.x - blur_margin,
                    roi.y - blur_margin,
                    roi.width + 2 * blur_margin,
                    roi.height + 2 * blur_margin,
                ),
                w as i32,
                h as i32,
            )
            .unwrap_or(roi);
            let flat = Mat::from_slice(&self.frame_linear)?;
            let full = flat.reshape(1, h as i32)?;
            let mut region = Mat::roi(&full, outer)?.try_clone()?;
            self.sensor.blur(&mut region)?;
            let data = region.data_typed::<f32>()?;
            for y in inner.y..inner.y + inner.height {
                let ry = (y - outer.y) as usize;
                let src = &data[ry * outer.width as usize + (inner.x - outer.x) as usize..]
                    [..inner.width as usize];
                let a = y as usize * w + inner.x as usize;
                self.frame_blurred[a..a + inner.width as usize].copy_from_slice(src);
            }
            self.dirty = Some(outer);
        }
        self.sensor
            .expose(&self.frame_blurred, &self.gain, w, seed, &mut self.out);
        Ok(&self.out)
    }

    /// The true image position of the marker's corners at a body pose, for tests.
    pub fn true_marker_corners_px(&self, x_p: f64, y_p: f64, phi_deg: f64) -> [(f64, f64); 4] {
        let (mx, my, myaw) = self.robot.marker_pose(x_p, y_p, phi_deg);
        let c = crate::sheet::marker_corners(mx, my, self.robot.marker_size_m, myaw);
        c.map(|(x, y)| {
            let p = self
                .floor_to_camera
                .apply(&Vector3::new(x, y, self.robot.marker_height_m));
            self.cam.project_camera_point(&p)
        })
    }
}

/// Wraps a grey frame buffer as an OpenCV Mat (copied).
pub fn frame_to_mat(gray: &[u8], width: u32, height: u32) -> Result<Mat> {
    if gray.len() != (width * height) as usize {
        anyhow::bail!(
            "frame has {} bytes, expected {width} x {height}",
            gray.len()
        );
    }
    Ok(Mat::from_slice(gray)?
        .reshape(1, height as i32)?
        .try_clone()?)
}
