//! Frames of a simulated run: the robot's top plate with its marker, moving over a static
//! scene. The static scene is rendered once (linear image and its blurred version); each
//! frame re-renders and re-blurs only the robot's neighbourhood, then exposes the whole
//! frame with fresh sensor noise. A 4K frame therefore costs a small region of ray
//! casting plus one pass of noise. With a non-zero exposure time the robot's region is
//! the average of renders along its path during the exposure (motion blur).
//!
//! The path is the run's poses as given (`&[TruePose]`, ascending in time), linear
//! between them: pass the vehicle's whole integrated path
//! ([`crate::sim::vehicle::RunTruth::path`], a pose per millisecond), not only its poses
//! at the frames, and the smear follows the robot's actual motion, accelerations
//! included; the pose at a frame's time is then exactly the frame's true pose. Linear
//! interpolation between poses a frame apart would bend the path at the frames, in the
//! middle of their exposures, moving an accelerating robot's smear off its pose at the
//! frame's time.

use crate::model::camera::Camera;
use crate::model::targets::robot::RobotSpec;
use crate::sim::render::{render_linear, rot_x, rot_y, rot_z, PlanarObject, Pose, RayMap, Sensor};
use crate::sim::surfaces::{MarkerSurface, PlacedMarker};
use crate::sim::vehicle::TruePose;
use anyhow::Result;
use nalgebra::{Point3, Vector3};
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
    /// Tilt of the top plate about the body x axis (deg), through P at the marker
    /// height: positive raises the plate's +y end (a right-handed rotation about +x).
    /// 0 = flat, the plane z = `marker_height_m` the tracker assumes.
    pub tilt_x_deg: f64,
    /// Tilt of the top plate about the body y axis (deg), applied after `tilt_x_deg`
    /// (plate -> body rotation `rot_x(tilt_x) * rot_y(tilt_y)`): positive lowers the
    /// plate's +x side. 0 = flat.
    pub tilt_y_deg: f64,
}

impl Default for RobotLook {
    fn default() -> Self {
        RobotLook {
            frame_length_m: 1.050,
            frame_width_m: 0.960,
            plate: 0.18,
            backing_m: 0.03,
            tilt_x_deg: 0.0,
            tilt_y_deg: 0.0,
        }
    }
}

/// A pose of the robot on the floor: P's x_p and y_p (m) and phi (deg), floor frame.
pub type BodyPose = (f64, f64, f64);

/// Most renders averaged for one motion-blurred frame.
const MAX_EXPOSURE_SAMPLES: usize = 64;

/// The robot's pose at time `t_s`, linearly interpolated between the run's poses
/// (`poses` ascending in time) and extrapolated at constant velocity beyond its first and
/// last poses. At a pose's own time it is that pose exactly.
pub fn pose_at(poses: &[TruePose], t_s: f64) -> BodyPose {
    if poses.len() < 2 {
        let p = &poses[0];
        return (p.x_p, p.y_p, p.phi_deg);
    }
    let i = poses
        .partition_point(|q| q.time_s <= t_s)
        .clamp(1, poses.len() - 1);
    let (a, b) = (&poses[i - 1], &poses[i]);
    let dt = b.time_s - a.time_s;
    let w = if dt > 0.0 { (t_s - a.time_s) / dt } else { 0.0 };
    (
        a.x_p + w * (b.x_p - a.x_p),
        a.y_p + w * (b.y_p - a.y_p),
        a.phi_deg + w * (b.phi_deg - a.phi_deg),
    )
}

/// The robot's poses at the opening and the closing of a shutter open from
/// `t_s - exposure_s / 2` to `t_s + exposure_s / 2` ([`pose_at`] both).
pub fn span_at(poses: &[TruePose], t_s: f64, exposure_s: f64) -> (BodyPose, BodyPose) {
    let h = 0.5 * exposure_s.max(0.0);
    (pose_at(poses, t_s - h), pose_at(poses, t_s + h))
}

/// The robot's poses at the opening and the closing of the shutter for frame `k` of a
/// run (`poses` ascending in time): [`span_at`] the frame's time, for
/// [`RunRenderer::frame_moving`] (constant velocity between them, so frame `k`'s pose is
/// the mid-exposure pose only if the robot's velocity does not change over the
/// exposure; [`RunRenderer::frame_at`] follows the path instead). With `exposure_s` 0
/// both are frame `k`'s pose exactly.
pub fn exposure_span(poses: &[TruePose], k: usize, exposure_s: f64) -> (BodyPose, BodyPose) {
    let p = &poses[k];
    if exposure_s <= 0.0 || poses.len() < 2 {
        let b = (p.x_p, p.y_p, p.phi_deg);
        return (b, b);
    }
    span_at(poses, p.time_s, exposure_s)
}

/// Largest motion of the robot's image during one read-out between two rows of a band
/// (px): the rolling shutter is rendered in bands of rows sharing one time, small enough
/// that the image moves no more than this from one band to the next.
const BAND_MOTION_PX: f64 = 0.02;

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
    exposure_sum: Vec<f32>,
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
        let dict = crate::model::targets::dictionary::dictionary_by_name(&robot.dictionary)?;
        let bits = crate::model::targets::dictionary::marker_bits(&dict, robot.marker_id)?;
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
            exposure_sum: Vec::new(),
            dirty: None,
        })
    }

    /// The plate's pose (plate frame -> floor): the body frame at the marker height,
    /// tilted by the look's plate tilt about P. A flat plate's pose is exactly
    /// `rot_z(phi)` (no product with an identity tilt), so flat renders stay bit-exact.
    fn plate_pose(&self, x_p: f64, y_p: f64, phi_deg: f64) -> Pose {
        let (tx, ty) = (self.look.tilt_x_deg, self.look.tilt_y_deg);
        let r = if tx == 0.0 && ty == 0.0 {
            rot_z(phi_deg)
        } else {
            rot_z(phi_deg) * rot_x(tx) * rot_y(ty)
        };
        Pose::from_parts(Vector3::new(x_p, y_p, self.robot.marker_height_m).into(), r)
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
            let pc = (self.floor_to_camera * (pose * Point3::new(u, v, 0.0))).coords;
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
        in_image(r, self.cam.width as i32, self.cam.height as i32)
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
        let p = (x_p, y_p, phi_deg);
        self.frame_moving(p, p, extra, seed)
    }

    /// Like [`RunRenderer::frame_with`] for a robot moving during the exposure, from
    /// `open` (shutter opens) to `close` (shutter closes) at constant velocity: the
    /// robot's region is the mean of renders at the centres of equal time slices, two
    /// per pixel of the plate's motion in the image (at most 64). With `open` equal to
    /// `close` it is one render, the same as a still robot.
    pub fn frame_moving(
        &mut self,
        open: BodyPose,
        close: BodyPose,
        extra: &[PlanarObject],
        seed: u64,
    ) -> Result<&[u8]> {
        self.restore_static();
        let poses = self.exposure_poses(open, close);
        if let Some(roi) = self.exposure_roi(&poses) {
            self.render_exposure(roi, &poses, extra);
            self.blur_region(roi)?;
        }
        let w = self.cam.width as usize;
        self.sensor
            .expose(&self.frame_blurred, &self.gain, w, seed, &mut self.out);
        Ok(&self.out)
    }

    /// Renders the frame whose time stamp is `stamp_s`, the robot following the run's
    /// `poses` ([`pose_at`]; the vehicle's whole path for an exact smear, see the module
    /// docs): each row exposed for the sensor's `exposure_s` around its own time, the
    /// stamp plus `readout_s * y / (height - 1)` for row y (a rolling shutter; with
    /// `readout_s` 0 every row at the stamp), as the mean of renders at the path's poses
    /// at the centres of equal time slices of the exposure. Returns the 8-bit grey frame.
    pub fn frame_at(
        &mut self,
        poses: &[TruePose],
        stamp_s: f64,
        extra: &[PlanarObject],
        seed: u64,
    ) -> Result<&[u8]> {
        self.render_at(poses, stamp_s, extra)?;
        let w = self.cam.width as usize;
        self.sensor
            .expose(&self.frame_blurred, &self.gain, w, seed, &mut self.out);
        Ok(&self.out)
    }

    /// Leaves the frame of [`RunRenderer::frame_at`] in the linear, blurred image
    /// ([`RunRenderer::blurred`]) without exposing it (for a camera's own image chain).
    pub fn render_at(
        &mut self,
        poses: &[TruePose],
        stamp_s: f64,
        extra: &[PlanarObject],
    ) -> Result<()> {
        self.restore_static();
        let (exposure, readout) = (self.sensor.exposure_s, self.sensor.readout_s);
        let h = 0.5 * exposure.max(0.0);
        if readout <= 0.0 {
            let ex = self.path_poses(poses, stamp_s - h, stamp_s + h);
            if let Some(roi) = self.exposure_roi(&ex) {
                self.render_exposure(roi, &ex, extra);
                self.blur_region(roi)?;
            }
            return Ok(());
        }
        let reach = self.path_poses(poses, stamp_s - h, stamp_s + readout + h);
        let Some(roi) = self.exposure_roi(&reach) else {
            return Ok(());
        };
        let rows = self.band_rows(poses, stamp_s);
        let mut y = roi.y;
        while y < roi.y + roi.height {
            let band = Rect::new(roi.x, y, roi.width, rows.min(roi.y + roi.height - y));
            let mid_row = band.y as f64 + 0.5 * (band.height - 1) as f64;
            let t = self.row_time_s(stamp_s, mid_row);
            let ex = self.path_poses(poses, t - h, t + h);
            self.render_exposure(band, &ex, extra);
            y += band.height;
        }
        self.blur_region(roi)?;
        Ok(())
    }

    /// The frame's linear image after the optical blur, before exposure (row-major,
    /// reflectance units): what a camera's own image chain starts from.
    pub fn blurred(&self) -> &[f32] {
        &self.frame_blurred
    }

    /// The per-pixel gain of the sensor (white level minus black level, vignetting).
    pub fn gain(&self) -> &[f32] {
        &self.gain
    }

    /// The rolling shutter's time of image row `row` (px, may be fractional) in the frame
    /// stamped `stamp_s`.
    pub fn row_time_s(&self, stamp_s: f64, row: f64) -> f64 {
        stamp_s + self.sensor.readout_s * row / (self.cam.height as f64 - 1.0)
    }

    /// The time the rolling shutter reads the marker's centre in the frame stamped
    /// `stamp_s`, and the robot's pose then: the truth a rolling-shutter measurement is
    /// compared with (the stamp and the stamp's pose for a global shutter).
    pub fn marker_readout(&self, poses: &[TruePose], stamp_s: f64) -> (f64, BodyPose) {
        let mut t = stamp_s;
        for _ in 0..4 {
            let (x, y, phi) = pose_at(poses, t);
            let (mx, my, _) = self.robot.marker_pose(x, y, phi);
            let pc =
                (self.floor_to_camera * Point3::new(mx, my, self.robot.marker_height_m)).coords;
            let (_, row) = self.cam.project_camera_point(&pc);
            t = self.row_time_s(stamp_s, row);
        }
        (t, pose_at(poses, t))
    }

    /// Rows per band of the rolling shutter's render: the image of the robot moves at
    /// most [`BAND_MOTION_PX`] between bands.
    fn band_rows(&self, poses: &[TruePose], stamp_s: f64) -> i32 {
        let a = pose_at(poses, stamp_s);
        let b = pose_at(poses, stamp_s + self.sensor.readout_s);
        let motion = self.motion_px(a, b);
        let rows = BAND_MOTION_PX * (self.cam.height as f64 - 1.0) / motion.max(1e-9);
        rows.floor().clamp(1.0, 64.0) as i32
    }

    /// Restores the static scene (linear and blurred) where the robot was drawn last.
    fn restore_static(&mut self) {
        let w = self.cam.width as usize;
        if let Some(d) = self.dirty.take() {
            for y in d.y as usize..(d.y + d.height) as usize {
                let a = y * w + d.x as usize;
                let b = a + d.width as usize;
                self.frame_linear[a..b].copy_from_slice(&self.static_linear[a..b]);
                self.frame_blurred[a..b].copy_from_slice(&self.static_blurred[a..b]);
            }
        }
    }

    /// The plate's poses at the centres of the exposure's equal time slices, from `open`
    /// to `close` at constant velocity (one pose for a still robot).
    fn exposure_poses(&self, open: BodyPose, close: BodyPose) -> Vec<Pose> {
        let n = self.exposure_samples(open, close);
        (0..n)
            .map(|j| {
                let s = (j as f64 + 0.5) / n as f64;
                self.plate_pose(
                    open.0 + s * (close.0 - open.0),
                    open.1 + s * (close.1 - open.1),
                    open.2 + s * (close.2 - open.2),
                )
            })
            .collect()
    }

    /// The plate's poses along the run's `poses` ([`pose_at`]) at the centres of equal
    /// time slices of the exposure from `open_s` to `close_s`, as many as
    /// [`RunRenderer::exposure_samples`] gives for the motion from the opening's pose to
    /// the closing's (one pose, at mid-exposure, for a still robot or a zero exposure).
    fn path_poses(&self, poses: &[TruePose], open_s: f64, close_s: f64) -> Vec<Pose> {
        let n = self.exposure_samples(pose_at(poses, open_s), pose_at(poses, close_s));
        (0..n)
            .map(|j| {
                let s = (j as f64 + 0.5) / n as f64;
                let (x, y, phi) = pose_at(poses, open_s + s * (close_s - open_s));
                self.plate_pose(x, y, phi)
            })
            .collect()
    }

    /// The pixel region the plate covers at any of `poses` (the union of their boxes);
    /// `None` when it is out of view at all of them.
    fn exposure_roi(&self, poses: &[Pose]) -> Option<Rect> {
        poses
            .iter()
            .filter_map(|p| self.plate_roi(p, 2))
            .reduce(|a, b| {
                let (x0, y0) = (a.x.min(b.x), a.y.min(b.y));
                let x1 = (a.x + a.width).max(b.x + b.width);
                let y1 = (a.y + a.height).max(b.y + b.height);
                Rect::new(x0, y0, x1 - x0, y1 - y0)
            })
    }

    /// Renders the linear image of `roi` with the plate at each of `poses` (and `extra`
    /// in the scene), leaving the mean of the renders in the frame's linear image.
    fn render_exposure(&mut self, roi: Rect, poses: &[Pose], extra: &[PlanarObject]) {
        let n = poses.len();
        let (rw, rh) = (roi.width as usize, roi.height as usize);
        if n > 1 {
            self.exposure_sum.clear();
            self.exposure_sum.resize(rw * rh, 0.0);
        }
        // The scene once per frame; only the plate's pose changes between renders.
        let plate = self.statics.len();
        let mut objects = self.statics.clone();
        objects.push(PlanarObject {
            pose: poses[0],
            surface: self.plate.clone(),
        });
        objects.extend_from_slice(extra);
        for pose in poses {
            objects[plate].pose = *pose;
            render_linear(
                &self.map,
                &objects,
                &self.floor_to_camera,
                roi,
                self.samples,
                0.3,
                &mut self.frame_linear,
            );
            if n > 1 {
                self.accumulate_exposure(roi);
            }
        }
        if n > 1 {
            self.average_exposure(roi, n);
        }
    }

    /// Adds the frame's linear image in `roi` to the exposure sum.
    fn accumulate_exposure(&mut self, roi: Rect) {
        let w = self.cam.width as usize;
        let (rx, ry) = (roi.x as usize, roi.y as usize);
        let rw = roi.width as usize;
        for y in 0..roi.height as usize {
            let a = (ry + y) * w + rx;
            let row = &self.frame_linear[a..a + rw];
            for (acc, v) in self.exposure_sum[y * rw..(y + 1) * rw].iter_mut().zip(row) {
                *acc += *v;
            }
        }
    }

    /// Writes the exposure sum over `n` renders, as their mean, into the frame's linear
    /// image in `roi`.
    fn average_exposure(&mut self, roi: Rect, n: usize) {
        let w = self.cam.width as usize;
        let (rx, ry) = (roi.x as usize, roi.y as usize);
        let rw = roi.width as usize;
        let inv = 1.0 / n as f32;
        for y in 0..roi.height as usize {
            let a = (ry + y) * w + rx;
            for (v, acc) in self.frame_linear[a..a + rw]
                .iter_mut()
                .zip(&self.exposure_sum[y * rw..(y + 1) * rw])
            {
                *v = *acc * inv;
            }
        }
    }

    /// Blurs the frame's linear image around `roi` (plus a margin) into its blurred
    /// image, writing back `roi` grown by the blur's reach; marks the blurred region
    /// dirty for the next frame.
    fn blur_region(&mut self, roi: Rect) -> Result<()> {
        let w = self.cam.width as usize;
        let h = self.cam.height as usize;
        let blur_margin = (3.0 * self.sensor.blur_sigma_px).ceil() as i32 + 2;
        let grown = |m: i32| {
            in_image(
                Rect::new(roi.x - m, roi.y - m, roi.width + 2 * m, roi.height + 2 * m),
                w as i32,
                h as i32,
            )
            .unwrap_or(roi)
        };
        let outer = grown(2 * blur_margin);
        let inner = grown(blur_margin);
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
        Ok(())
    }

    /// How many renders one exposure from `open` to `close` averages: two per pixel the
    /// plate's corners move in the image, 1 for a still robot, at most 64.
    fn exposure_samples(&self, open: BodyPose, close: BodyPose) -> usize {
        if open == close {
            return 1;
        }
        ((2.0 * self.motion_px(open, close)).ceil() as usize).clamp(1, MAX_EXPOSURE_SAMPLES)
    }

    /// Largest image motion of the plate's corners from pose `a` to pose `b` (px).
    fn motion_px(&self, a: BodyPose, b: BodyPose) -> f64 {
        let (a, b) = (
            self.plate_pose(a.0, a.1, a.2),
            self.plate_pose(b.0, b.1, b.2),
        );
        let (hw, hl) = (
            0.5 * self.look.frame_width_m,
            0.5 * self.look.frame_length_m,
        );
        let mut motion_px = 0.0f64;
        for (u, v) in [(-hw, -hl), (hw, -hl), (hw, hl), (-hw, hl)] {
            let c = Point3::new(u, v, 0.0);
            let pa = (self.floor_to_camera * (a * c)).coords;
            let pb = (self.floor_to_camera * (b * c)).coords;
            if pa.z > 0.0 && pb.z > 0.0 {
                let (xa, ya) = self.cam.project_camera_point(&pa);
                let (xb, yb) = self.cam.project_camera_point(&pb);
                motion_px = motion_px.max((xb - xa).hypot(yb - ya));
            }
        }
        motion_px
    }

    /// The true image position of the marker's corners at a body pose, for tests (a
    /// flat plate: the look's tilt is not applied).
    pub fn true_marker_corners_px(&self, x_p: f64, y_p: f64, phi_deg: f64) -> [(f64, f64); 4] {
        let (mx, my, myaw) = self.robot.marker_pose(x_p, y_p, phi_deg);
        let c =
            crate::model::targets::sheet::marker_corners(mx, my, self.robot.marker_size_m, myaw);
        c.map(|(x, y)| {
            let p = (self.floor_to_camera * Point3::new(x, y, self.robot.marker_height_m)).coords;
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

/// The part of `r` inside a `width` x `height` image (OpenCV's rectangle intersection);
/// `None` if nothing is left.
fn in_image(r: Rect, width: i32, height: i32) -> Option<Rect> {
    let c = r & Rect::new(0, 0, width, height);
    (c.width > 0 && c.height > 0).then_some(c)
}

#[cfg(test)]
mod tests;
