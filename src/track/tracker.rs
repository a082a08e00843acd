//! The per-frame tracker: from one frame to the floor-frame pose of point P, when the
//! robot's marker is measured in it. Whole runs (decoding, jump gate, gaps, report) are
//! [`crate::track::run`]'s.
//!
//! # Per frame (the hot path)
//! 1. Search a square region of interest around the marker's predicted position (last
//!    position plus last motion); only that region is converted to grey. Its side is
//!    2.5 marker sides plus 48 px (at least 96 px) until the marker's motion is known
//!    (found in two frames running), then 1.8 sides plus 48 px plus twice the last
//!    motion (a sixth fewer rows to decode at 4K), OpenCV's search skipping its 3-px
//!    threshold window for a marker whose cells are 8 px or more. When the
//!    marker is not found there (or there is no last position: the first frame, the
//!    frame after a miss), the whole frame is searched, at half resolution for frames
//!    over 2000 px (corners are refined on the full frame either way).
//! 2. Detect the markers of the robot's dictionary and keep the robot's id (seen twice:
//!    ambiguous, neither is used). Its corners come from its four edges
//!    ([`crate::detect::edges`]): edge points located along each side, undistorted, a line
//!    fitted to each side and the corners at their intersections, mapped back into the
//!    image; cornerSubPix only for a marker too small for its edges to be measured. A
//!    marker whose edges cannot be trusted (motion blur wider than its border cell, an
//!    edge hidden) is dropped and counted in [`Tracker::untrusted_frames`].
//! 3. Undistort the four corner points (never the frame), intersect their rays with the
//!    plane z = marker_height_m of the floor frame, and fit the marker's square by a
//!    least-squares 2-D rigid transform ([`crate::track::plane::planar_marker_pose`]).
//! 4. P and phi from the marker pose (robot.toml offsets), phi wrapped to (-180, 180];
//!    the fit's residuals split by side are kept for the run's standard errors
//!    ([`crate::track::sigma`]).
//!
//! A fit whose RMS corner residual exceeds max(2 % of the marker size, 1.5 mm) (a partly
//! hidden or mis-read marker) is not a measurement; the marker's position still guides the
//! next frame's search region.

use crate::detect::{DetectedMarker, DetectorOptions, MarkerDetector};
use crate::model::stand::Stand;
use crate::model::targets::robot::RobotSpec;
use crate::track::plane::{planar_marker_pose, PlaneProjector};
use anyhow::Result;
use opencv::core::{Mat, Rect};
use opencv::imgproc;
use opencv::prelude::*;

/// One measured frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// P and phi in the floor frame.
    pub x_p: f64,
    /// P y (m).
    pub y_p: f64,
    /// Heading (deg), wrapped to (-180, 180].
    pub phi_deg: f64,
    /// Corner fit residual (mm).
    pub residual_mm: f64,
    /// Image position of the marker centre (px).
    pub centre_px: (f64, f64),
    /// The marker's four refined corners (px), for the rolling shutter's correction.
    pub corners_px: crate::track::rolling::Corners,
    /// The marker's scale and the fit's residuals split by side, for the run's corner
    /// noise ([`crate::track::sigma`]).
    pub residuals: crate::track::sigma::FrameResiduals,
}

/// Smallest cell (px) of the robot's marker for which region searches skip OpenCV's
/// 3-px threshold window (see [`MarkerDetector::set_smallest_threshold_window_px`]).
const ROI_LARGE_CELL_PX: f64 = 8.0;

/// The per-frame tracker (state between frames and reusable buffers).
pub struct Tracker {
    robot: RobotSpec,
    projector: PlaneProjector,
    detector: MarkerDetector,
    max_residual_mm: f64,
    /// The robot marker's side (px) at its first detection, which sizes the search
    /// region (0 before).
    marker_side_px: f64,
    /// Whether `velocity_px` was measured (the marker found in the last two frames).
    velocity_known: bool,
    /// Cells per side of the robot's marker, its border included.
    marker_cells: f64,
    last: Option<(f64, f64)>,
    velocity_px: (f64, f64),
    gray_roi: Mat,
    gray_full: Mat,
    plane_buf: Vec<(f64, f64)>,
    ids_seen: std::collections::BTreeSet<i32>,
    /// Frames searched in full (not in the region of interest).
    pub full_searches: usize,
    /// Frames where the robot's marker was found but dropped because its edges could not
    /// be trusted (motion blur wider than the marker's border, the marker partly hidden).
    pub untrusted_frames: usize,
    /// Frames where the robot's marker was found and fitted, but its corners did not fit
    /// the robot file's square on the marker's plane (the fit's residual above the limit).
    pub misfit: Misfit,
}

/// What the frames whose fit was refused for its residual looked like: the evidence for a
/// wrong marker size or height, a wrong floor frame or a wrong camera file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Misfit {
    /// Frames refused.
    pub frames: usize,
    /// Smallest residual among them (mm).
    pub min_residual_mm: f64,
    /// Mean side of the marker's corners projected onto its plane in those frames (mm),
    /// against the robot file's marker size.
    pub mean_side_mm: f64,
    /// The residual limit (mm).
    pub limit_mm: f64,
}

impl Misfit {
    fn add(&mut self, residual_mm: f64, side_mm: f64) {
        let n = self.frames as f64;
        self.mean_side_mm = (self.mean_side_mm * n + side_mm) / (n + 1.0);
        self.min_residual_mm = if self.frames == 0 {
            residual_mm
        } else {
            self.min_residual_mm.min(residual_mm)
        };
        self.frames += 1;
    }
}

impl Tracker {
    /// A tracker for the stand's camera, floor frame and robot; `edge_outer_reach_cells`
    /// as [`DetectorOptions::edge_outer_reach_cells`] (None for measurements).
    pub fn new(stand: &Stand, edge_outer_reach_cells: Option<f64>) -> Result<Tracker> {
        let (camera, ground, robot) = (&stand.camera, &stand.floor, &stand.robot);
        robot.validate()?;
        let dict = crate::model::targets::dictionary::dictionary_by_name(&robot.dictionary)?;
        // Whole-frame searches (first frame, after a gap) of 4K frames run at half resolution;
        // the corners are refined on the full frame either way.
        let opts = DetectorOptions {
            half_res_above_px: 2000,
            edge_outer_reach_cells,
            ..DetectorOptions::default()
        };
        let mut detector = MarkerDetector::new(&dict, opts)?;
        detector.set_camera(camera)?;
        Ok(Tracker {
            robot: robot.clone(),
            projector: PlaneProjector::new(camera, ground)?,
            detector,
            max_residual_mm: (0.02 * robot.marker_size_m * 1000.0).max(1.5),
            marker_side_px: 0.0,
            velocity_known: false,
            marker_cells: (dict.marker_size() + 2) as f64,
            last: None,
            velocity_px: (0.0, 0.0),
            gray_roi: Mat::default(),
            gray_full: Mat::default(),
            plane_buf: Vec::with_capacity(4),
            ids_seen: Default::default(),
            full_searches: 0,
            untrusted_frames: 0,
            misfit: Misfit {
                limit_mm: (0.02 * robot.marker_size_m * 1000.0).max(1.5),
                ..Misfit::default()
            },
        })
    }

    /// Marker ids of the robot's dictionary seen so far (for "not found" errors).
    pub fn ids_seen(&self) -> Vec<i32> {
        self.ids_seen.iter().copied().collect()
    }

    /// Forgets the last position (the next frame is searched in full).
    pub fn reset(&mut self) {
        self.last = None;
        self.velocity_px = (0.0, 0.0);
        self.velocity_known = false;
    }

    /// Processes one frame (BGR or grey, full size); `None` when the marker is not
    /// measured in it.
    pub fn process(
        &mut self,
        frame: &(impl MatTraitConst + opencv::core::ToInputArray),
    ) -> Result<Option<Measurement>> {
        self.process_frame(&mut MatFrame(frame))
    }

    /// Processes one frame that gives its grey pixels on request: the region around the
    /// predicted position first, the whole frame only when the marker is not found there.
    pub fn process_frame(&mut self, frame: &mut impl GrayFrame) -> Result<Option<Measurement>> {
        let (w, h) = frame.size();
        let mut found: Option<DetectedMarker> = None;
        if let Some(p) = self.next_search() {
            let centre = (
                p.centre_px.0 + p.velocity_px.0,
                p.centre_px.1 + p.velocity_px.1,
            );
            let rect = search_rect(centre, p.side_px, (w, h));
            frame.gray_roi(rect, &mut self.gray_roi)?;
            found = self.find(true, (rect.x, rect.y))?;
        }
        let mut untrusted = found.is_none() && self.robot_untrusted();
        if found.is_none() {
            self.full_searches += 1;
            frame.gray_full(&mut self.gray_full)?;
            found = self.find(false, (0, 0))?;
            untrusted |= found.is_none() && self.robot_untrusted();
        }
        let Some(m) = found else {
            self.untrusted_frames += usize::from(untrusted);
            self.last = None;
            return Ok(None);
        };
        let pose = planar_marker_pose(
            &mut self.projector,
            &m.corners_px,
            self.robot.marker_size_m,
            self.robot.marker_height_m,
            &mut self.plane_buf,
        )?;
        let centre = m.centre_px();
        if let Some(l) = self.last {
            self.velocity_px = (centre.0 - l.0, centre.1 - l.1);
            self.velocity_known = true;
        } else {
            self.velocity_px = (0.0, 0.0);
            self.velocity_known = false;
        }
        self.last = Some(centre);
        if self.marker_side_px == 0.0 {
            self.marker_side_px = m.side_px();
        }
        if pose.residual_mm > self.max_residual_mm {
            self.misfit.add(
                pose.residual_mm,
                1000.0 * crate::numeric::polygon_mean_side(&self.plane_buf),
            );
            return Ok(None);
        }
        let (x_p, y_p, phi) = self.robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
        Ok(Some(Measurement {
            x_p,
            y_p,
            phi_deg: crate::model::trajectory::wrap_deg(phi),
            residual_mm: pose.residual_mm,
            centre_px: centre,
            corners_px: m.corners_px,
            residuals: crate::track::sigma::FrameResiduals {
                m_per_px: self.robot.marker_size_m / m.side_px(),
                sides: pose.side_residual_ss_m2,
            },
        }))
    }

    /// Where the next frame's search starts: the marker's last image position and motion
    /// per frame, and the search region's side; `None` when the next frame is searched in
    /// full (no last position).
    pub fn next_search(&self) -> Option<SearchPrediction> {
        match (self.last, self.marker_side_px > 0.0) {
            (Some(c), true) => Some(SearchPrediction {
                centre_px: c,
                velocity_px: self.velocity_px,
                side_px: self.search_side_px(),
            }),
            _ => None,
        }
    }

    /// The search region's side: with the marker's motion known (found in the last two
    /// frames), room for the marker turned by 45 deg (1.41 sides), its edge profiles and
    /// OpenCV's border distance (0.2 side + 24 px each way), and the motion of one frame
    /// each way (a stop, or a dropped frame that doubled the motion measured); without
    /// it, 2.5 sides + 48 px: room for the marker, its corner windows and any motion up
    /// to a fast robot's. Only the region's rows are decoded (and the rows above it
    /// entropy-decoded), so the tighter region is a sixth less decoding on a 4K
    /// Motion-JPEG run.
    fn search_side_px(&self) -> i32 {
        let wide = ((2.5 * self.marker_side_px) as i32 + 48).max(96);
        if !self.velocity_known {
            return wide;
        }
        let motion = self.velocity_px.0.hypot(self.velocity_px.1).ceil() as i32;
        (((1.8 * self.marker_side_px) as i32 + 48 + 2 * motion).max(96)).min(wide)
    }

    /// Whether the last search dropped the robot's marker as untrusted.
    fn robot_untrusted(&self) -> bool {
        self.detector
            .untrusted_ids()
            .contains(&self.robot.marker_id)
    }

    fn find(&mut self, in_roi: bool, offset: (i32, i32)) -> Result<Option<DetectedMarker>> {
        // Around a marker whose cells are at least ROI_LARGE_CELL_PX wide, OpenCV's 3-px
        // threshold window finds nothing the 13 and 23 px ones do not; whole-frame
        // searches (any marker size) keep all three.
        let large = in_roi && self.marker_side_px / self.marker_cells >= ROI_LARGE_CELL_PX;
        self.detector
            .set_smallest_threshold_window_px(if large { 13 } else { 3 });
        let gray = if in_roi {
            &self.gray_roi
        } else {
            &self.gray_full
        };
        let id = self.robot.marker_id;
        let mut hit = None;
        for m in self.detector.detect(gray, offset)? {
            self.ids_seen.insert(m.id);
            if m.id == id {
                if hit.is_some() {
                    // Two markers with the robot's id: ambiguous, trust neither.
                    return Ok(None);
                }
                hit = Some(*m);
            }
        }
        Ok(hit)
    }
}

/// The state a search region is predicted from ([`Tracker::next_search`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchPrediction {
    /// The marker's centre in the last frame (px).
    pub centre_px: (f64, f64),
    /// Its motion from the frame before (px per frame).
    pub velocity_px: (f64, f64),
    /// The search region's side (px).
    pub side_px: i32,
}

/// The square search region of side `side_px` centred on `centre_px`, moved inside a
/// frame of `size` (and no larger than it).
pub fn search_rect(centre_px: (f64, f64), side_px: i32, size: (i32, i32)) -> Rect {
    let (w, h) = size;
    let side = side_px.min(w).min(h);
    let x = ((centre_px.0 as i32) - side / 2).clamp(0, w - side);
    let y = ((centre_px.1 as i32) - side / 2).clamp(0, h - side);
    Rect::new(x, y, side, side)
}

/// A frame as the tracker reads it: its size, and the grey pixels of a rectangle or of the
/// whole frame, produced on request (an encoded frame decodes only what is asked for).
pub trait GrayFrame {
    /// Width and height (px).
    fn size(&self) -> (i32, i32);
    /// The grey pixels of `rect` (inside the frame) into `dst`.
    fn gray_roi(&mut self, rect: Rect, dst: &mut Mat) -> Result<()>;
    /// The whole frame's grey pixels into `dst`.
    fn gray_full(&mut self, dst: &mut Mat) -> Result<()>;
}

/// A decoded frame in memory (BGR or grey).
struct MatFrame<'a, M>(&'a M);

impl<M: MatTraitConst + opencv::core::ToInputArray> GrayFrame for MatFrame<'_, M> {
    fn size(&self) -> (i32, i32) {
        (self.0.cols(), self.0.rows())
    }

    fn gray_roi(&mut self, rect: Rect, dst: &mut Mat) -> Result<()> {
        to_gray(&Mat::roi(self.0, rect)?, dst)
    }

    fn gray_full(&mut self, dst: &mut Mat) -> Result<()> {
        to_gray(self.0, dst)
    }
}

fn to_gray(src: &(impl MatTraitConst + opencv::core::ToInputArray), dst: &mut Mat) -> Result<()> {
    if src.channels() == 1 {
        src.copy_to(dst)?;
    } else {
        imgproc::cvt_color(src, dst, imgproc::COLOR_BGR2GRAY, 0)?;
    }
    Ok(())
}
