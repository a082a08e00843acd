//! Whole tracking runs: frames decoded on their own thread and handed over a bounded
//! channel (frame buffers are recycled, so memory stays constant whatever the video
//! length), each measured by the [`Tracker`], the jump gate, heading unwrapping, gaps and
//! the run's report.
//!
//! A measurement that jumps faster than `max_speed_m_s` from the last trusted pose is left
//! out (and flagged in the report). Frames without a measurement get no row: gaps are
//! listed, never filled in.

use crate::model::camera::Camera;
use crate::model::frames::Ground;
use crate::model::targets::robot::RobotSpec;
use crate::model::trajectory::{unwrap_deg, PoseSample};
use crate::track::tracker::{Measurement, Tracker};
use anyhow::{anyhow, bail, Context, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio;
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
    let mut run = RunSamples::new(expected);
    for msg in rx {
        match msg {
            Msg::Frame(idx, mat) => {
                run.frames += 1;
                let m = tracker
                    .process(&mat)
                    .with_context(|| format!("{}: frame {idx}", source.name()))?;
                let _ = ret_tx.send(mat);
                bar.inc(1);
                if let Some(m) = m {
                    run.add(idx, &m, fps, robot.max_speed_m_s);
                }
            }
            Msg::End { read, error } => {
                run.read = read;
                run.end_error = error;
            }
        }
    }
    bar.finish_and_clear();
    decoder
        .join()
        .map_err(|_| anyhow!("the decoding thread panicked"))?;
    run.check_measured(source, robot, &tracker)?;
    let report = run.report(source, &tracker, fps, expected, start);
    Ok((run.samples, report))
}

/// What a run gathered from its frames: the accepted samples, the flagged jumps, and how
/// decoding ended.
struct RunSamples {
    samples: Vec<PoseSample>,
    flagged: Vec<u64>,
    /// Frame, time (s), x_p and y_p of the last accepted sample.
    last_trusted: Option<(u64, f64, f64, f64)>,
    /// Unwrapped heading of the last accepted sample (deg).
    last_phi: Option<f64>,
    /// Frames received.
    frames: usize,
    /// Frames the decoder read.
    read: usize,
    /// Why decoding stopped, if not at the end.
    end_error: Option<String>,
}

impl RunSamples {
    /// Room for `expected` frames.
    fn new(expected: usize) -> Self {
        RunSamples {
            samples: Vec::with_capacity(expected.max(16)),
            flagged: Vec::new(),
            last_trusted: None,
            last_phi: None,
            frames: 0,
            read: 0,
            end_error: None,
        }
    }

    /// Adds the measurement of frame `idx`, unless it jumped faster than `max_speed_m_s`
    /// from the last accepted one (then it is flagged); the heading is unwrapped.
    fn add(&mut self, idx: usize, m: &Measurement, fps: f64, max_speed_m_s: f64) {
        let t = idx as f64 / fps;
        if let Some((_, lt, lx, ly)) = self.last_trusted {
            let v = (m.x_p - lx).hypot(m.y_p - ly) / (t - lt).max(1e-9);
            if v > max_speed_m_s {
                self.flagged.push(idx as u64);
                return;
            }
        }
        let phi = match self.last_phi {
            Some(p) => unwrap_deg(p, m.phi_deg),
            None => m.phi_deg,
        };
        self.last_phi = Some(phi);
        self.last_trusted = Some((idx as u64, t, m.x_p, m.y_p));
        self.samples.push(PoseSample {
            frame: idx as u64,
            time_s: t,
            x_p: m.x_p,
            y_p: m.y_p,
            phi_deg: phi,
            residual_mm: m.residual_mm,
        });
    }

    /// Errors when no frame was read, or the marker was never measured (saying whether it
    /// was seen but untrusted, or which ids were seen).
    fn check_measured(
        &self,
        source: &FrameSource,
        robot: &RobotSpec,
        tracker: &Tracker,
    ) -> Result<()> {
        let frames = self.frames;
        if let Some(e) = &self.end_error {
            if frames == 0 {
                bail!("{}: {e}", source.name());
            }
        }
        if frames == 0 {
            bail!("{}: no frame could be read", source.name());
        }
        if self.samples.is_empty() {
            if tracker.untrusted_frames > 0 {
                bail!(
                    "marker {} seen in {} of {frames} frames but never measured: its edges could not be trusted (motion blur wider than the marker's border cell, or the marker partly hidden or cut by the image border); shorten the exposure or drive slower",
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
        Ok(())
    }

    /// Why reading stopped before the end: a decoding error, or a video shorter than the
    /// `expected` frames its container announced.
    fn stopped_early(&self, source: &FrameSource, expected: usize) -> Option<String> {
        let read_total = self.read;
        match &self.end_error {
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
        }
    }

    /// The run's report (at least one sample); the wall time counts from `start`.
    fn report(
        &self,
        source: &FrameSource,
        tracker: &Tracker,
        fps: f64,
        expected: usize,
        start: std::time::Instant,
    ) -> TrackReport {
        let frames = self.frames;
        let stopped_early = self.stopped_early(source, expected);
        let gaps = gaps_of(&self.samples, frames as u64);
        let res: Vec<f64> = self.samples.iter().map(|s| s.residual_mm).collect();
        let elapsed = start.elapsed().as_secs_f64();
        TrackReport {
            source: source.name(),
            frames,
            measured: self.samples.len(),
            gaps,
            flagged_jumps: self.flagged.clone(),
            mean_residual_mm: res.iter().sum::<f64>() / res.len() as f64,
            max_residual_mm: res.iter().cloned().fold(0.0, f64::max),
            fps,
            frames_expected: expected,
            stopped_early,
            full_searches: tracker.full_searches,
            untrusted_frames: tracker.untrusted_frames,
            elapsed_s: elapsed,
            processing_fps: frames as f64 / elapsed.max(1e-9),
        }
    }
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

/// The decoding thread: sends every frame of `src` (checked against the calibrated
/// `size`), then how reading ended; stops quietly when the tracker hangs up.
fn decode_loop(
    src: FrameSource,
    opened: Option<videoio::VideoCapture>,
    tx: mpsc::SyncSender<Msg>,
    ret: mpsc::Receiver<Mat>,
    max_frames: Option<usize>,
    size: (i32, i32),
) {
    let mut read = 0usize;
    let ended = match &src {
        FrameSource::Images(paths, _) => send_images(paths, &tx, size, &mut read),
        FrameSource::Video(_) | FrameSource::Device(_) => match open_capture(&src, opened) {
            Err(e) => Ok(Some(format!("{e:#}"))),
            Ok(cap) => send_captured(cap, &src, &tx, &ret, max_frames, size, &mut read),
        },
    };
    if let Ok(error) = ended {
        let _ = tx.send(Msg::End { read, error });
    }
}

/// The tracker stopped receiving frames.
struct HungUp;

/// Why a frame of `m`'s size cannot be tracked with a camera calibrated at `size`.
fn wrong_size(m: &Mat, size: (i32, i32), name: impl FnOnce() -> String) -> Option<String> {
    (m.cols() != size.0 || m.rows() != size.1).then(|| {
        format!(
            "{}: frame is {}x{}, the camera was calibrated at {}x{}",
            name(),
            m.cols(),
            m.rows(),
            size.0,
            size.1
        )
    })
}

/// Sends the image files in order, counting them in `read`; the error that stopped
/// reading, if any.
fn send_images(
    paths: &[PathBuf],
    tx: &mpsc::SyncSender<Msg>,
    size: (i32, i32),
    read: &mut usize,
) -> Result<Option<String>, HungUp> {
    for p in paths {
        match crate::io::media::read_gray(p) {
            Ok(m) => {
                if let Some(e) = wrong_size(&m, size, || p.display().to_string()) {
                    return Ok(Some(e));
                }
                tx.send(Msg::Frame(*read, m)).map_err(|_| HungUp)?;
                *read += 1;
            }
            Err(e) => return Ok(Some(format!("{e:#}"))),
        }
    }
    Ok(None)
}

/// The capture of a video or camera device (`opened` when the video is already open).
fn open_capture(
    src: &FrameSource,
    opened: Option<videoio::VideoCapture>,
) -> Result<videoio::VideoCapture> {
    match (src, opened) {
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
        (FrameSource::Images(..), None) => unreachable!("images are not captured"),
    }
}

/// Sends the frames of a capture (at most `max_frames`) in buffers the tracker returned
/// over `ret`, counting them in `read`; the error that stopped reading, if any.
fn send_captured(
    mut cap: videoio::VideoCapture,
    src: &FrameSource,
    tx: &mpsc::SyncSender<Msg>,
    ret: &mpsc::Receiver<Mat>,
    max_frames: Option<usize>,
    size: (i32, i32),
    read: &mut usize,
) -> Result<Option<String>, HungUp> {
    loop {
        if max_frames.is_some_and(|n| *read >= n) {
            return Ok(None);
        }
        let mut m = ret.try_recv().unwrap_or_default();
        match cap.read(&mut m) {
            Ok(true) if !m.empty() => {}
            Ok(_) => return Ok(None),
            Err(e) => return Ok(Some(e.message)),
        }
        if let Some(e) = wrong_size(&m, size, || src.name()) {
            return Ok(Some(e));
        }
        tx.send(Msg::Frame(*read, m)).map_err(|_| HungUp)?;
        *read += 1;
    }
}
