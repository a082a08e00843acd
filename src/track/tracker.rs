//! Robot tracking: from a run video (or image folder, or live camera) to the floor-frame
//! pose of point P in every frame where the robot's marker is seen.
//!
//! # Per frame (the hot path)
//! 1. Search a fixed-size region of interest around the marker's predicted position
//!    (last position plus last motion); only that region is converted to grey. When the
//!    marker is not found there (or on the first frame), the whole frame is searched.
//! 2. Detect the robot's marker id only, refine its corners with cornerSubPix on the
//!    original pixels.
//! 3. Undistort the four corner points (never the frame), intersect their rays with the
//!    plane z = marker_height_m of the floor frame, and fit the marker's square by a
//!    least-squares 2-D rigid transform ([`crate::track::plane::planar_marker_pose`]).
//! 4. P and phi from the marker pose (robot.toml offsets); phi unwrapped.
//!
//! A fit whose corner residual exceeds a few millimetres (a partly hidden or mis-read
//! marker) is not a measurement; neither is a jump faster than `max_speed_m_s` from the
//! last trusted pose (it is flagged in the report). Frames without a measurement get no
//! row: gaps are listed, never filled in.
//!
//! Decoding runs on its own thread and hands frames over a bounded channel; frame
//! buffers are recycled, so memory stays constant whatever the video length.

use crate::detect::{DetectedMarker, DetectorOptions, MarkerDetector};
use crate::model::camera::Camera;
use crate::model::frames::Ground;
use crate::model::targets::robot::RobotSpec;
use crate::model::trajectory::{unwrap_deg, PoseSample};
use crate::track::plane::{planar_marker_pose, PlaneProjector};
use anyhow::{anyhow, bail, Context, Result};
use opencv::core::{Mat, Rect};
use opencv::prelude::*;
use opencv::{imgproc, videoio};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::mpsc;

/// Where frames come from.
#[derive(Debug, Clone)]
pub enum FrameSource {
    /// A video file.
    Video(PathBuf),
    /// Image files in order, at a given frame rate.
    Images(Vec<PathBuf>, f64),
    /// A camera device index (live).
    Device(i32),
}

impl FrameSource {
    /// A printable name.
    pub fn name(&self) -> String {
        match self {
            FrameSource::Video(p) => p.display().to_string(),
            FrameSource::Images(v, _) => v
                .first()
                .map(|p| p.parent().unwrap_or(p).display().to_string())
                .unwrap_or_default(),
            FrameSource::Device(i) => format!("camera device {i}"),
        }
    }
}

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
}

/// The per-frame tracker (state between frames and reusable buffers).
pub struct Tracker {
    robot: RobotSpec,
    projector: PlaneProjector,
    detector: MarkerDetector,
    max_residual_mm: f64,
    roi_side: i32,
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
}

impl Tracker {
    /// A tracker for this camera, floor frame and robot.
    pub fn new(camera: &Camera, ground: &Ground, robot: &RobotSpec) -> Result<Tracker> {
        robot.validate()?;
        let dict = crate::model::targets::dictionary::dictionary_by_name(&robot.dictionary)?;
        // Whole-frame searches (first frame, after a gap) of 4K frames run at half resolution;
        // the corners are refined on the full frame either way.
        let opts = DetectorOptions {
            half_res_above_px: 2000,
            ..DetectorOptions::default()
        };
        let mut detector = MarkerDetector::new(&dict, opts)?;
        detector.set_camera(camera)?;
        Ok(Tracker {
            robot: robot.clone(),
            projector: PlaneProjector::new(camera, ground)?,
            detector,
            max_residual_mm: (0.02 * robot.marker_size_m * 1000.0).max(1.5),
            roi_side: 0,
            last: None,
            velocity_px: (0.0, 0.0),
            gray_roi: Mat::default(),
            gray_full: Mat::default(),
            plane_buf: Vec::with_capacity(4),
            ids_seen: Default::default(),
            full_searches: 0,
            untrusted_frames: 0,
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
    }

    /// Processes one frame (BGR or grey, full size); `None` when the marker is not
    /// measured in it.
    pub fn process(&mut self, frame: &Mat) -> Result<Option<Measurement>> {
        let (w, h) = (frame.cols(), frame.rows());
        let mut found: Option<DetectedMarker> = None;
        if let (Some(c), true) = (self.last, self.roi_side > 0) {
            let (px, py) = (c.0 + self.velocity_px.0, c.1 + self.velocity_px.1);
            let side = self.roi_side.min(w).min(h);
            let x = ((px as i32) - side / 2).clamp(0, w - side);
            let y = ((py as i32) - side / 2).clamp(0, h - side);
            let rect = Rect::new(x, y, side, side);
            let roi = Mat::roi(frame, rect)?;
            to_gray(&roi, &mut self.gray_roi)?;
            found = self.find(true, (x, y))?;
        }
        let mut untrusted = found.is_none() && self.robot_untrusted();
        if found.is_none() {
            self.full_searches += 1;
            to_gray(frame, &mut self.gray_full)?;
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
        } else {
            self.velocity_px = (0.0, 0.0);
        }
        self.last = Some(centre);
        if self.roi_side == 0 {
            // Room for the marker, its corner windows and a fast motion between frames.
            self.roi_side = ((2.5 * m.side_px()) as i32 + 48).max(96);
        }
        if pose.residual_mm > self.max_residual_mm {
            return Ok(None);
        }
        let (x_p, y_p, phi) = self.robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
        Ok(Some(Measurement {
            x_p,
            y_p,
            phi_deg: crate::model::trajectory::wrap_deg(phi),
            residual_mm: pose.residual_mm,
            centre_px: centre,
        }))
    }

    /// Whether the last search dropped the robot's marker as untrusted.
    fn robot_untrusted(&self) -> bool {
        self.detector
            .untrusted_ids()
            .contains(&self.robot.marker_id)
    }

    fn find(&mut self, in_roi: bool, offset: (i32, i32)) -> Result<Option<DetectedMarker>> {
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

fn to_gray(src: &(impl MatTraitConst + opencv::core::ToInputArray), dst: &mut Mat) -> Result<()> {
    if src.channels() == 1 {
        src.copy_to(dst)?;
    } else {
        imgproc::cvt_color(src, dst, imgproc::COLOR_BGR2GRAY, 0)?;
    }
    Ok(())
}

/// Options of a tracking run.
#[derive(Debug, Clone, Default)]
pub struct TrackOptions {
    /// Show a progress bar.
    pub progress: bool,
    /// Frame rate for image folders, or to override a video's (frames per second).
    pub fps: Option<f64>,
    /// Stop after this many frames (live cameras).
    pub max_frames: Option<usize>,
}

/// Summary of a tracking run (run.json).
#[derive(Debug, Clone, Serialize)]
pub struct TrackReport {
    /// The source.
    pub source: String,
    /// Frames read.
    pub frames: usize,
    /// Frames with a measurement.
    pub measured: usize,
    /// Frame ranges [first, last] without a measurement.
    pub gaps: Vec<[u64; 2]>,
    /// Frames whose measurement jumped faster than max_speed_m_s (left out).
    pub flagged_jumps: Vec<u64>,
    /// Mean corner-fit residual (mm).
    pub mean_residual_mm: f64,
    /// Largest corner-fit residual (mm).
    pub max_residual_mm: f64,
    /// Frame rate used for time_s.
    pub fps: f64,
    /// Frames the container announced (0 when unknown).
    pub frames_expected: usize,
    /// Set when reading stopped before the announced end (truncated or corrupt video).
    pub stopped_early: Option<String>,
    /// Frames searched in full rather than in the region of interest.
    pub full_searches: usize,
    /// Frames where the marker was found but its edges could not be trusted (motion blur
    /// wider than the marker's border cell, the marker partly hidden): gaps, not guesses.
    pub untrusted_frames: usize,
    /// Wall time (s) and processing rate (frames per second).
    pub elapsed_s: f64,
    /// Frames processed per second of wall time.
    pub processing_fps: f64,
}

/// Keeps OpenCV's thread count at 1 while any guard is alive, and restores it when the
/// last one goes. OpenCV's setNumThreads must not run while another thread is inside
/// OpenCV's parallel code, so the count only changes on the first and last guard (under a
/// lock); callers that track several videos at once take a guard before starting them.
pub struct SingleThreadedOpenCv(());

static OPENCV_THREADS: std::sync::Mutex<(usize, i32)> = std::sync::Mutex::new((0, 0));

impl SingleThreadedOpenCv {
    /// Takes a guard.
    pub fn new() -> Result<Self> {
        let mut g = OPENCV_THREADS
            .lock()
            .map_err(|_| anyhow!("OpenCV thread guard poisoned"))?;
        if g.0 == 0 {
            g.1 = opencv::core::get_num_threads()?;
            opencv::core::set_num_threads(1)?;
        }
        g.0 += 1;
        Ok(SingleThreadedOpenCv(()))
    }
}

impl Drop for SingleThreadedOpenCv {
    fn drop(&mut self) {
        if let Ok(mut g) = OPENCV_THREADS.lock() {
            g.0 -= 1;
            if g.0 == 0 {
                let _ = opencv::core::set_num_threads(g.1);
            }
        }
    }
}

enum Msg {
    Frame(usize, Mat),
    End { read: usize, error: Option<String> },
}

/// Tracks a whole source. Returns the measured samples and the report; errors when the
/// source cannot be read or the marker is never seen.
pub fn track(
    source: &FrameSource,
    camera: &Camera,
    ground: &Ground,
    robot: &RobotSpec,
    opts: &TrackOptions,
) -> Result<(Vec<PoseSample>, TrackReport)> {
    let start = std::time::Instant::now();
    // Detection in a small region is faster on one thread than split by OpenCV's own
    // pool, whose threads would compete with the decoder's for the cores.
    let _single = SingleThreadedOpenCv::new()?;
    let mut tracker = Tracker::new(camera, ground, robot)?;
    let (fps, expected, opened) = probe_source(source, opts)?;
    let (tx, rx) = mpsc::sync_channel::<Msg>(2);
    let (ret_tx, ret_rx) = mpsc::channel::<Mat>();
    let src = source.clone();
    let max_frames = opts.max_frames;
    let size = (camera.width as i32, camera.height as i32);
    let decoder =
        std::thread::spawn(move || decode_loop(src, opened, tx, ret_rx, max_frames, size));
    let bar = crate::io::progress::bar(expected as u64, "tracking", opts.progress);
    let mut samples: Vec<PoseSample> = Vec::with_capacity(expected.max(16));
    let mut flagged = Vec::new();
    let mut last_trusted: Option<(u64, f64, f64, f64)> = None;
    let mut last_phi: Option<f64> = None;
    let mut frames = 0usize;
    let mut end_error = None;
    let mut read_total = 0usize;
    for msg in rx {
        match msg {
            Msg::Frame(idx, mat) => {
                frames += 1;
                let m = tracker
                    .process(&mat)
                    .with_context(|| format!("{}: frame {idx}", source.name()))?;
                let _ = ret_tx.send(mat);
                bar.inc(1);
                let Some(m) = m else { continue };
                let t = idx as f64 / fps;
                if let Some((_, lt, lx, ly)) = last_trusted {
                    let v = (m.x_p - lx).hypot(m.y_p - ly) / (t - lt).max(1e-9);
                    if v > robot.max_speed_m_s {
                        flagged.push(idx as u64);
                        continue;
                    }
                }
                let phi = match last_phi {
                    Some(p) => unwrap_deg(p, m.phi_deg),
                    None => m.phi_deg,
                };
                last_phi = Some(phi);
                last_trusted = Some((idx as u64, t, m.x_p, m.y_p));
                samples.push(PoseSample {
                    frame: idx as u64,
                    time_s: t,
                    x_p: m.x_p,
                    y_p: m.y_p,
                    phi_deg: phi,
                    residual_mm: m.residual_mm,
                });
            }
            Msg::End { read, error } => {
                read_total = read;
                end_error = error;
            }
        }
    }
    bar.finish_and_clear();
    decoder
        .join()
        .map_err(|_| anyhow!("the decoding thread panicked"))?;
    if let Some(e) = &end_error {
        if frames == 0 {
            bail!("{}: {e}", source.name());
        }
    }
    if frames == 0 {
        bail!("{}: no frame could be read", source.name());
    }
    if samples.is_empty() {
        if tracker.untrusted_frames > 0 {
            bail!(
                "marker {} seen in {} of {frames} frames but never measured: its edges could not be trusted (motion blur wider than the marker's border cell, or the marker partly hidden); shorten the exposure or drive slower",
                robot.marker_id,
                tracker.untrusted_frames
            );
        }
        bail!(
            "marker {} not found in any of {frames} frames; ids seen: {:?}",
            robot.marker_id,
            tracker.ids_seen()
        );
    }
    let stopped_early = match end_error {
        Some(e) => Some(format!("reading stopped at frame {read_total}: {e}")),
        None if expected > 0
            && read_total + 1 < expected
            && matches!(source, FrameSource::Video(_)) =>
        {
            Some(format!(
                "video ended at frame {read_total} of {expected} announced (truncated or corrupt)"
            ))
        }
        None => None,
    };
    let gaps = gaps_of(&samples, frames as u64);
    let res: Vec<f64> = samples.iter().map(|s| s.residual_mm).collect();
    let elapsed = start.elapsed().as_secs_f64();
    let report = TrackReport {
        source: source.name(),
        frames,
        measured: samples.len(),
        gaps,
        flagged_jumps: flagged,
        mean_residual_mm: res.iter().sum::<f64>() / res.len() as f64,
        max_residual_mm: res.iter().cloned().fold(0.0, f64::max),
        fps,
        frames_expected: expected,
        stopped_early,
        full_searches: tracker.full_searches,
        untrusted_frames: tracker.untrusted_frames,
        elapsed_s: elapsed,
        processing_fps: frames as f64 / elapsed.max(1e-9),
    };
    Ok((samples, report))
}

/// Frame ranges without a measurement in 0..frames.
fn gaps_of(samples: &[PoseSample], frames: u64) -> Vec<[u64; 2]> {
    let mut gaps = Vec::new();
    let mut next = 0u64;
    for s in samples {
        if s.frame > next {
            gaps.push([next, s.frame - 1]);
        }
        next = s.frame + 1;
    }
    if next < frames {
        gaps.push([next, frames - 1]);
    }
    gaps
}

/// Frame rate, announced frame count, and (for a video) the already opened capture, which
/// the decoding thread then reads (the file is opened once).
fn probe_source(
    source: &FrameSource,
    opts: &TrackOptions,
) -> Result<(f64, usize, Option<videoio::VideoCapture>)> {
    Ok(match source {
        FrameSource::Video(p) => {
            let cap = crate::io::media::open_video(p)?;
            let fps = opts
                .fps
                .unwrap_or_else(|| cap.get(videoio::CAP_PROP_FPS).unwrap_or(0.0));
            if !(fps.is_finite() && fps > 0.0) {
                bail!(
                    "{}: the video does not state its frame rate; give --fps",
                    p.display()
                );
            }
            let n = cap
                .get(videoio::CAP_PROP_FRAME_COUNT)
                .unwrap_or(0.0)
                .max(0.0) as usize;
            (fps, n, Some(cap))
        }
        FrameSource::Images(v, fps) => (opts.fps.unwrap_or(*fps), v.len(), None),
        FrameSource::Device(_) => (opts.fps.unwrap_or(30.0), opts.max_frames.unwrap_or(0), None),
    })
}

fn decode_loop(
    src: FrameSource,
    opened: Option<videoio::VideoCapture>,
    tx: mpsc::SyncSender<Msg>,
    ret: mpsc::Receiver<Mat>,
    max_frames: Option<usize>,
    size: (i32, i32),
) {
    let check = |m: &Mat, name: &str| -> Option<String> {
        (m.cols() != size.0 || m.rows() != size.1).then(|| {
            format!(
                "{name}: frame is {}x{}, the camera was calibrated at {}x{}",
                m.cols(),
                m.rows(),
                size.0,
                size.1
            )
        })
    };
    let mut read = 0usize;
    let error: Option<String> = match src {
        FrameSource::Images(paths, _) => {
            let mut err = None;
            for p in paths {
                match crate::io::media::read_gray(&p) {
                    Ok(m) => {
                        if let Some(e) = check(&m, &p.display().to_string()) {
                            err = Some(e);
                            break;
                        }
                        if tx.send(Msg::Frame(read, m)).is_err() {
                            return;
                        }
                        read += 1;
                    }
                    Err(e) => {
                        err = Some(format!("{e:#}"));
                        break;
                    }
                }
            }
            err
        }
        FrameSource::Video(_) | FrameSource::Device(_) => {
            let cap = match (&src, opened) {
                (_, Some(c)) => Ok(c),
                (FrameSource::Video(p), None) => crate::io::media::open_video(p),
                (FrameSource::Device(i), None) => videoio::VideoCapture::new(*i, videoio::CAP_ANY)
                    .map_err(|e| anyhow!("camera device {i}: {}", e.message))
                    .and_then(|c| {
                        if c.is_opened().unwrap_or(false) {
                            Ok(c)
                        } else {
                            Err(anyhow!("camera device {i} cannot be opened"))
                        }
                    }),
                (FrameSource::Images(..), None) => unreachable!("handled above"),
            };
            match cap {
                Err(e) => Some(format!("{e:#}")),
                Ok(mut cap) => {
                    let mut err = None;
                    loop {
                        if max_frames.is_some_and(|n| read >= n) {
                            break;
                        }
                        let mut m = ret.try_recv().unwrap_or_default();
                        match cap.read(&mut m) {
                            Ok(true) if !m.empty() => {}
                            Ok(_) => break,
                            Err(e) => {
                                err = Some(e.message);
                                break;
                            }
                        }
                        if let Some(e) = check(&m, &src.name()) {
                            err = Some(e);
                            break;
                        }
                        if tx.send(Msg::Frame(read, m)).is_err() {
                            return;
                        }
                        read += 1;
                    }
                    err
                }
            }
        }
    };
    let _ = tx.send(Msg::End { read, error });
}
