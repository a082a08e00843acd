//! What the tracker saw, drawn on the camera's image: the field's outline on the floor,
//! the marker's measured outline, point P, the heading (body +y) and P's trail; a frame
//! without a measurement says why. Drawn with OpenCV's imgproc on a BGR image at any
//! scale of the camera's (a preview of 960 px, or the full frame of `track --overlay`).
//!
//! Points of the floor frame are projected with the camera's lens model: X_cam = R X +
//! t, then [`Camera::project_camera_point`]; P and the heading at the marker's height.

use crate::model::camera::Camera;
use crate::model::stand::Stand;
use anyhow::Result;
use opencv::core::{Mat, Point, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::VecDeque;

/// BGR colours of the overlay.
const FIELD_BGR: (f64, f64, f64) = (255.0, 200.0, 0.0);
const MARKER_BGR: (f64, f64, f64) = (0.0, 255.0, 0.0);
const P_BGR: (f64, f64, f64) = (0.0, 0.0, 255.0);
const HEADING_BGR: (f64, f64, f64) = (0.0, 220.0, 255.0);
const TRAIL_BGR: (f64, f64, f64) = (255.0, 0.0, 255.0);
const TEXT_BGR: (f64, f64, f64) = (255.0, 255.0, 255.0);
const WARN_BGR: (f64, f64, f64) = (0.0, 0.0, 255.0);

/// The marker's outline colour (BGR), for checks of a drawn image.
pub const MARKER_OUTLINE_BGR: [u8; 3] = [0, 255, 0];

/// Length of the heading arrow on the floor (m).
const HEADING_ARROW_M: f64 = 0.15;

/// Fixed-point bits of OpenCV's sub-pixel drawing.
const SHIFT: i32 = 4;

/// One frame as the tracker saw it.
#[derive(Debug, Clone, Copy)]
pub enum FrameMark<'a> {
    /// Measured: the marker's corners (px, full scale) and the pose of P.
    Measured {
        /// The marker's four corners (px).
        corners_px: &'a [(f64, f64); 4],
        /// P (m, floor frame).
        x_p: f64,
        /// P (m, floor frame).
        y_p: f64,
        /// Heading (deg).
        phi_deg: f64,
    },
    /// Not measured, and why (e.g. "marker not found").
    NotMeasured(&'a str),
}

/// Draws frames of one stand, keeping P's trail.
pub struct Overlay {
    camera: Camera,
    r: nalgebra::Matrix3<f64>,
    t: nalgebra::Vector3<f64>,
    marker_height_m: f64,
    /// The field's outline (px, full scale), densely sampled (the lens bends it).
    field_px: Vec<(f64, f64)>,
    trail: VecDeque<(f64, f64)>,
    trail_len: usize,
}

impl Overlay {
    /// The overlay of `stand`, keeping the last `trail_len` positions of P.
    pub fn new(stand: &Stand, trail_len: usize) -> Overlay {
        let mut o = Overlay {
            camera: stand.camera.clone(),
            r: stand.floor.r_floor_to_camera,
            t: stand.floor.t_floor_to_camera_m,
            marker_height_m: stand.robot.marker_height_m,
            field_px: Vec::new(),
            trail: VecDeque::with_capacity(trail_len + 1),
            trail_len,
        };
        let (w, h) = stand.field.size_m();
        let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0)];
        for e in corners.windows(2) {
            for k in 0..32 {
                let f = k as f64 / 32.0;
                let p = (
                    e[0].0 + f * (e[1].0 - e[0].0),
                    e[0].1 + f * (e[1].1 - e[0].1),
                );
                if let Some(px) = o.project(p.0, p.1, 0.0) {
                    o.field_px.push(px);
                }
            }
        }
        o
    }

    /// The pixel (full scale) of floor point (x, y, z) (m), if it is in front of the
    /// camera.
    pub fn project(&self, x: f64, y: f64, z: f64) -> Option<(f64, f64)> {
        let c = self.r * nalgebra::Vector3::new(x, y, z) + self.t;
        (c.z > 1e-6).then(|| self.camera.project_camera_point(&c))
    }

    /// Forgets P's trail (a new run).
    pub fn clear_trail(&mut self) {
        self.trail.clear();
    }

    /// Adds P (m) to the trail without drawing (frames not shown).
    pub fn follow(&mut self, x_p: f64, y_p: f64) {
        if let Some(px) = self.project(x_p, y_p, self.marker_height_m) {
            if self.trail.len() == self.trail_len {
                self.trail.pop_front();
            }
            self.trail.push_back(px);
        }
    }

    /// Draws the field, the trail and the frame's mark on `img` (BGR, the camera's image
    /// scaled by `img.cols() / camera.width`), with `label` (frame, time) at the top.
    pub fn draw(&self, img: &mut Mat, mark: &FrameMark, label: &str) -> Result<()> {
        let s = f64::from(img.cols()) / f64::from(self.camera.width);
        polyline(img, &self.field_px, s, FIELD_BGR, false, 2)?;
        let trail: Vec<(f64, f64)> = self.trail.iter().copied().collect();
        polyline(img, &trail, s, TRAIL_BGR, false, 2)?;
        match *mark {
            FrameMark::Measured {
                corners_px,
                x_p,
                y_p,
                phi_deg,
            } => self.draw_pose(img, s, corners_px, (x_p, y_p, phi_deg))?,
            FrameMark::NotMeasured(why) => {
                text(img, &format!("not measured: {why}"), (10, 52), WARN_BGR)?
            }
        }
        text(img, label, (10, 24), TEXT_BGR)
    }

    /// The marker's outline, P and the heading arrow.
    fn draw_pose(
        &self,
        img: &mut Mat,
        s: f64,
        corners_px: &[(f64, f64); 4],
        (x_p, y_p, phi_deg): (f64, f64, f64),
    ) -> Result<()> {
        polyline(img, corners_px, s, MARKER_BGR, true, 2)?;
        let h = self.marker_height_m;
        let a = phi_deg.to_radians();
        let tip = (
            x_p - HEADING_ARROW_M * a.sin(),
            y_p + HEADING_ARROW_M * a.cos(),
        );
        if let (Some(p), Some(q)) = (self.project(x_p, y_p, h), self.project(tip.0, tip.1, h)) {
            imgproc::arrowed_line(
                img,
                fixed(p, s),
                fixed(q, s),
                bgr(HEADING_BGR),
                2,
                imgproc::LINE_AA,
                SHIFT,
                0.25,
            )?;
            imgproc::circle(
                img,
                fixed(p, s),
                5 << SHIFT,
                bgr(P_BGR),
                -1,
                imgproc::LINE_AA,
                SHIFT,
            )?;
        }
        Ok(())
    }
}

fn bgr(c: (f64, f64, f64)) -> Scalar {
    Scalar::new(c.0, c.1, c.2, 0.0)
}

/// A full-scale pixel at scale `s` in OpenCV's fixed point.
fn fixed(p: (f64, f64), s: f64) -> Point {
    let k = f64::from(1 << SHIFT);
    Point::new((p.0 * s * k).round() as i32, (p.1 * s * k).round() as i32)
}

fn polyline(
    img: &mut Mat,
    pts: &[(f64, f64)],
    s: f64,
    colour: (f64, f64, f64),
    closed: bool,
    thickness: i32,
) -> Result<()> {
    if pts.len() < 2 {
        return Ok(());
    }
    let line: Vector<Point> = pts.iter().map(|&p| fixed(p, s)).collect();
    let lines: Vector<Vector<Point>> = std::iter::once(line).collect();
    imgproc::polylines(
        img,
        &lines,
        closed,
        bgr(colour),
        thickness,
        imgproc::LINE_AA,
        SHIFT,
    )?;
    Ok(())
}

/// Text with a dark outline, legible on any image.
fn text(img: &mut Mat, s: &str, at: (i32, i32), colour: (f64, f64, f64)) -> Result<()> {
    let org = Point::new(at.0, at.1);
    for (c, t) in [(bgr((0.0, 0.0, 0.0)), 4), (bgr(colour), 1)] {
        imgproc::put_text(
            img,
            s,
            org,
            imgproc::FONT_HERSHEY_SIMPLEX,
            0.7,
            c,
            t,
            imgproc::LINE_AA,
            false,
        )?;
    }
    Ok(())
}

/// Turns a tracked frame's pixels into a BGR image scaled down by 1, 2, 4 or 8 to at
/// most `max_width` pixels (Motion JPEG scaled in the DCT by libjpeg-turbo: a quarter-size
/// image costs a fraction of a full decode), keeping its buffers between frames.
pub struct FrameImager {
    max_width: u32,
    jpeg: Option<crate::io::jpeg::JpegDecoder>,
    pixels: Vec<u8>,
}

impl FrameImager {
    /// An imager of images at most `max_width` pixels wide.
    pub fn new(max_width: u32) -> FrameImager {
        FrameImager {
            max_width,
            jpeg: None,
            pixels: Vec::new(),
        }
    }

    /// The frame of `width` pixels, scaled, as BGR.
    pub fn bgr(&mut self, width: u32, pixels: crate::track::FramePixels) -> Result<Mat> {
        let mut denom = 1usize;
        while denom < 8 && width as usize / denom > self.max_width as usize {
            denom *= 2;
        }
        match pixels {
            crate::track::FramePixels::Jpeg(data) => {
                let d = match self.jpeg.as_mut() {
                    Some(d) => d,
                    None => self.jpeg.insert(crate::io::jpeg::JpegDecoder::new()?),
                };
                let r = d.decode_bgr(data, denom, &mut self.pixels)?;
                let m = Mat::new_rows_cols_with_data(
                    r.height as i32,
                    (r.width * 3) as i32,
                    &self.pixels,
                )?;
                Ok(m.reshape(3, r.height as i32)?.try_clone()?)
            }
            crate::track::FramePixels::Luma(p) => {
                // SAFETY: the Mat borrows the plane (height rows of width bytes, stride
                // apart) only within this call, read-only.
                let src = unsafe {
                    Mat::new_rows_cols_with_data_unsafe(
                        p.height as i32,
                        p.width as i32,
                        opencv::core::CV_8UC1,
                        p.data.as_ptr() as *mut std::ffi::c_void,
                        p.stride,
                    )?
                };
                let size =
                    opencv::core::Size::new((p.width / denom) as i32, (p.height / denom) as i32);
                let mut small = Mat::default();
                let src = if denom == 1 {
                    src.try_clone()?
                } else {
                    imgproc::resize(&src, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA)?;
                    small
                };
                let mut bgr = Mat::default();
                imgproc::cvt_color_def(&src, &mut bgr, imgproc::COLOR_GRAY2BGR)?;
                Ok(bgr)
            }
        }
    }
}

/// The mark of a frame from what the tracker made of it.
pub fn mark_of<'a>(outcome: &crate::track::FrameOutcome<'a>) -> FrameMark<'a> {
    match *outcome {
        crate::track::FrameOutcome::Measured {
            measurement: m,
            accepted: true,
        } => FrameMark::Measured {
            corners_px: &m.corners_px,
            x_p: m.x_p,
            y_p: m.y_p,
            phi_deg: m.phi_deg,
        },
        other => FrameMark::NotMeasured(other.reason().unwrap_or("not measured")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::stand::Field;

    fn stand() -> Stand {
        let camera = Camera {
            width: 960,
            height: 540,
            fx: 700.0,
            fy: 700.0,
            cx: 480.0,
            cy: 270.0,
            dist: vec![0.0; 5],
            model: crate::model::camera::LensModel::Standard,
            rms_px: 0.0,
            intrinsics_cov: None,
            readout_s: 0.0,
        };
        // Looking straight down from 4 m above the field's centre: floor x to image x,
        // floor y to image -y.
        let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        let c = nalgebra::Vector3::new(1.5, 1.2, 4.0);
        let floor = crate::model::floor_frame::FloorFrame {
            r_floor_to_camera: r,
            t_floor_to_camera_m: -(r * c),
            reprojection_px: 0.0,
            points: 0,
            images: 0,
            image_reprojection_px: Vec::new(),
            pose_cov: None,
            camera_intrinsics: None,
        };
        let robot: crate::model::targets::robot::RobotSpec =
            toml::from_str("dictionary = \"DICT_4X4_50\"\nmarker_id = 0\nmarker_size_m = 0.15\nmarker_height_m = 0.0\n").unwrap();
        Stand::new(camera, floor, robot, Field::PAPER)
    }

    #[test]
    fn the_outline_p_and_heading_land_where_the_camera_sees_them() {
        let st = stand();
        let o = Overlay::new(&st, 10);
        // The field's centre is the image centre.
        let c = o.project(1.5, 1.2, 0.0).unwrap();
        assert!(
            (c.0 - 480.0).abs() < 1e-9 && (c.1 - 270.0).abs() < 1e-9,
            "{c:?}"
        );
        let mut img =
            Mat::new_rows_cols_with_default(540, 960, opencv::core::CV_8UC3, Scalar::all(0.0))
                .unwrap();
        let corners = [
            (450.0, 240.0),
            (510.0, 240.0),
            (510.0, 300.0),
            (450.0, 300.0),
        ];
        let mark = FrameMark::Measured {
            corners_px: &corners,
            x_p: 1.5,
            y_p: 1.2,
            phi_deg: 0.0,
        };
        o.draw(&mut img, &mark, "frame 1").unwrap();
        let px = |x: i32, y: i32| -> [u8; 3] {
            let v = img.at_2d::<opencv::core::Vec3b>(y, x).unwrap();
            [v[0], v[1], v[2]]
        };
        assert_eq!(px(480, 240), MARKER_OUTLINE_BGR, "top edge of the marker");
        assert_eq!(px(480, 270), [0, 0, 255], "P, red");
        // Heading 0: body +y is floor +y, image up: the arrow runs above P.
        let above = px(480, 270 - 20);
        assert!(above[2] > 200 && above[1] > 150, "heading arrow {above:?}");
        assert_eq!(px(480, 330), [0, 0, 0], "nothing below P");
    }
}
