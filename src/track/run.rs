//! Whole tracking runs: frames decoded on their own thread (videos through FFmpeg's
//! libraries, [`crate::io::video`]: the luma plane only, with the stream's time stamps)
//! and handed over a bounded channel (frame buffers are recycled, so memory stays
//! constant whatever the video length), each measured by the [`Tracker`], the jump gate,
//! heading unwrapping, gaps, dropped frames and the run's report.
//!
//! time_s is the frame's presentation time stamp minus the first frame's; `--fps` gives
//! the times only for image folders and streams without time stamps. A step between
//! consecutive time stamps of more than 1.5 nominal frame periods is a time gap: the
//! frames missing in it are counted as dropped. A frame the decoder flagged damaged is
//! not measured.
//!
//! A measurement that jumps faster than `max_speed_m_s` from the last trusted pose is left
//! out (and flagged in the report). Frames without a measurement get no row: gaps are
//! listed, never filled in.

use crate::io::video::VideoReader;
use crate::model::camera::Camera;
use crate::model::frames::Ground;
use crate::model::targets::robot::RobotSpec;
use crate::model::trajectory::{unwrap_deg, PoseSample};
use crate::track::tracker::{Measurement, Tracker};
use anyhow::{anyhow, bail, Context, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Where frames come from.
#[derive(Debug, Clone)]
pub enum FrameSource {
    /// A video file.
    Video(PathBuf),
    /// Image files in order, at a given frame rate.
    Images(Vec<PathBuf>, f64),
    /// A live camera through libavdevice (V4L2...), with the driver's time stamps.
    Device(crate::io::video::DeviceSpec),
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
            FrameSource::Device(d) => d.path.clone(),
        }
    }
}

/// Options of a tracking run.
#[derive(Debug, Clone, Default)]
pub struct TrackOptions {
    /// Show a progress bar.
    pub progress: bool,
    /// Frame rate for image folders and videos without time stamps (frames per second).
    pub fps: Option<f64>,
    /// Stop after this many frames (live cameras).
    pub max_frames: Option<usize>,
    /// Hand a video's frames to the tracker no faster than their time stamps (a file read
    /// as a camera would deliver it: the live path's test).
    pub realtime: bool,
    /// Append every measured row to this CSV as it is measured, flushed at least every
    /// quarter second (live runs; the final run.csv is written at the end as usual). These
    /// rows are not yet corrected for a rolling shutter; run.csv's are.
    pub live_csv: Option<PathBuf>,
    /// The rolling shutter's read-out time (s), overriding the camera file's `readout_s`;
    /// 0 = a global shutter (no correction).
    pub readout_s: Option<f64>,
}

/// What a caller may add to a run beyond its options: a stop it controls, a look at the
/// opened video before decoding starts (to record it), and an observer of every frame
/// (a live view). None of these changes what is measured.
#[derive(Default)]
pub struct RunHooks<'a> {
    /// Ends the run after the frame in hand when set (as a graceful stop does).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Called once with the opened video or camera, before its first frame is read.
    #[allow(clippy::type_complexity)]
    pub on_open: Option<Box<dyn FnOnce(&mut VideoReader) -> Result<()> + 'a>>,
    /// Sees every frame after it was measured.
    pub observer: Option<&'a mut dyn FrameObserver>,
}

/// A frame's pixels as an observer sees them.
#[derive(Debug, Clone, Copy)]
pub enum FramePixels<'a> {
    /// A Motion-JPEG frame, still encoded.
    Jpeg(&'a [u8]),
    /// The decoded luma plane.
    Luma(crate::io::video::Plane<'a>),
}

/// What the tracker made of a frame.
#[derive(Debug, Clone, Copy)]
pub enum FrameOutcome<'a> {
    /// Measured; `accepted` is false when the jump gate left it out.
    Measured {
        /// The measurement (P, phi, corners, residuals).
        measurement: &'a Measurement,
        /// Whether it became a sample (false: it jumped faster than the robot can move).
        accepted: bool,
    },
    /// The marker was not found.
    NotFound,
    /// The marker was seen, but its edges could not be trusted (motion blur, partly
    /// hidden).
    Untrusted,
    /// The frame was damaged (the decoder flagged it, or it did not decode).
    Damaged,
}

impl FrameOutcome<'_> {
    /// Why the frame gave no sample, in a few words; `None` for an accepted measurement.
    pub fn reason(&self) -> Option<&'static str> {
        match self {
            FrameOutcome::Measured { accepted: true, .. } => None,
            FrameOutcome::Measured {
                accepted: false, ..
            } => Some("jump faster than the robot"),
            FrameOutcome::NotFound => Some("marker not found"),
            FrameOutcome::Untrusted => Some("marker edges not trusted"),
            FrameOutcome::Damaged => Some("damaged frame"),
        }
    }
}

/// One frame as an observer sees it.
#[derive(Debug, Clone, Copy)]
pub struct ObservedFrame<'a> {
    /// 0-based index among the frames read.
    pub index: usize,
    /// Its time (s), as run.csv's time_s before a rolling shutter's correction.
    pub time_s: f64,
    /// The frame's size (px).
    pub size: (u32, u32),
    /// Its pixels, when [`FrameObserver::wants_pixels`] asked for them.
    pub pixels: Option<FramePixels<'a>>,
    /// What the tracker made of it.
    pub outcome: FrameOutcome<'a>,
}

/// Sees the frames of a run as they are measured (on the tracking thread: keep it short).
pub trait FrameObserver {
    /// Whether the next frame's pixels are wanted (handing them is free; looking at them
    /// is the observer's cost).
    fn wants_pixels(&mut self, index: usize) -> bool;
    /// One frame, after it was measured.
    fn frame(&mut self, frame: &ObservedFrame<'_>);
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
    /// Nominal frame rate (the stream's, else `--fps`): the period time gaps are
    /// measured in, and time_s = frame / fps where there are no time stamps.
    pub fps: f64,
    /// Where time_s comes from: "stream" (presentation time stamps minus the first) or
    /// "fps" (frame index / fps).
    pub time_source: String,
    /// Frames missing in the time stamps (round(gap / period) - 1 per time gap).
    pub dropped_frames: usize,
    /// Time gaps [start_s, end_s]: consecutive frames more than 1.5 periods apart.
    pub time_gaps: Vec<[f64; 2]>,
    /// Decoding errors: packets that failed to decode and frames flagged corrupt.
    pub decode_errors: usize,
    /// Frames not measured because the decoder flagged them damaged (or they depend on a
    /// damaged frame, until the next intact key frame).
    pub damaged_frames: Vec<u64>,
    /// Frames the container announced (0 when unknown).
    pub frames_expected: usize,
    /// Set when reading stopped before the announced end (truncated or corrupt video).
    pub stopped_early: Option<String>,
    /// The run was ended by the user (SIGINT/SIGTERM during a live run): complete up to
    /// the last frame read, not truncated.
    pub interrupted: bool,
    /// Frames searched in full rather than in the region of interest.
    pub full_searches: usize,
    /// Frames where the marker was found but its edges could not be trusted (motion blur
    /// wider than the marker's border cell, the marker partly hidden): gaps, not guesses.
    pub untrusted_frames: usize,
    /// The rolling shutter's read-out time the run was corrected with (s; 0 = a global
    /// shutter, no correction): time_s is then the read-out time of the marker's centre.
    pub readout_s: f64,
    /// Frames corrected for the rolling shutter (corners moved to a common time).
    pub rolling_shutter_corrected: usize,
    /// The run's corner noise per side of the marker (px), from which run.csv's
    /// `sigma_xy_mm` and `sigma_phi_deg` come ([`crate::track::sigma`]).
    pub corner_noise: Option<crate::track::sigma::CornerNoise>,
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

/// A frame's pixels: a decoded luma plane (row after row, no padding) or an image.
enum Pixels {
    Luma(Vec<u8>),
    /// A decoded frame handed over whole by the decoder (its luma plane is the first
    /// plane, rows `stride` apart): no copy.
    Frame(ffmpeg_next::frame::Video),
    Image(Mat),
    /// A Motion-JPEG frame, still encoded (decoded by the tracker as far as it needs), with
    /// the search region the decoding thread decoded ahead.
    Jpeg(JpegPacket),
}

/// A Motion-JPEG frame and the part of it decoded ahead on the decoding thread: the
/// region where the tracker's search will look, predicted from the last frame it measured
/// ([`Lookahead`]), so that decoding and tracking run on two cores.
struct JpegPacket {
    data: Vec<u8>,
    /// The rectangle decoded ahead (px), if any.
    ahead: Option<crate::io::jpeg::PixelRect>,
    /// Its grey pixels, rows of `ahead.width`.
    grey: Vec<u8>,
}

/// The tracker's last search state, published after each frame for the decoding thread:
/// the frame's index and where the tracker will look next.
#[derive(Debug, Clone, Copy)]
struct Lookahead {
    idx: usize,
    prediction: crate::track::tracker::SearchPrediction,
}

/// The shared [`Lookahead`] (`None`: the next frame is searched in full).
type SharedLookahead = std::sync::Arc<std::sync::Mutex<Option<Lookahead>>>;

/// Pixels added around a search region decoded ahead, besides the motion of the frames
/// the decoding thread is ahead by.
const AHEAD_MARGIN_PX: i32 = 16;

/// One frame for the tracker.
struct FrameMsg {
    idx: usize,
    /// Presentation time stamp (s), when the stream has one.
    pts_s: Option<f64>,
    damaged: bool,
    pixels: Pixels,
}

enum Msg {
    Frame(FrameMsg),
    End {
        read: usize,
        error: Option<String>,
        decode_errors: usize,
        interrupted: bool,
    },
}

/// Frame times of a run: from the time stamps where there are any, else index / fps;
/// time gaps and dropped frames against the nominal period.
struct Clock {
    /// Frame rate for frames without time stamps.
    fps: Option<f64>,
    /// Nominal period (s) time gaps are measured in.
    period: Option<f64>,
    first_pts: Option<f64>,
    last: Option<f64>,
    from_stream: bool,
    dropped: usize,
    gaps: Vec<[f64; 2]>,
}

impl Clock {
    fn new(fps: Option<f64>, nominal: Option<f64>) -> Self {
        Clock {
            fps,
            period: nominal.or(fps).map(|f| 1.0 / f),
            first_pts: None,
            last: None,
            from_stream: false,
            dropped: 0,
            gaps: Vec::new(),
        }
    }

    /// The report's time source, dropped frames and time gaps.
    fn fill(self, report: &mut TrackReport) {
        report.time_source = if self.from_stream { "stream" } else { "fps" }.to_string();
        report.dropped_frames = self.dropped;
        report.time_gaps = self.gaps;
    }

    /// time_s of frame `idx` with time stamp `pts_s`; `None` when it has neither a time
    /// stamp nor a frame rate to count with.
    fn time(&mut self, idx: usize, pts_s: Option<f64>) -> Option<f64> {
        let t = match (pts_s, self.first_pts) {
            (Some(p), Some(f)) => p - f,
            (Some(p), None) => {
                self.first_pts = Some(p);
                self.from_stream = true;
                0.0
            }
            (None, Some(_)) => self.last? + self.period?,
            (None, None) => idx as f64 / self.fps?,
        };
        if let (Some(l), Some(p)) = (self.last, self.period) {
            let step = t - l;
            if step > 1.5 * p {
                self.dropped += ((step / p).round() as usize).saturating_sub(1);
                self.gaps.push([l, t]);
            }
        }
        self.last = Some(t);
        Some(t)
    }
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
    let run = track_run(source, camera, ground, robot, opts)?;
    Ok((run.samples, run.report))
}

/// A tracked run with what the samples were measured from.
pub struct TrackedRun {
    /// The measured samples (run.csv's rows).
    pub samples: Vec<PoseSample>,
    /// The report (run.json).
    pub report: TrackReport,
    /// Each sample's frame time stamp (s; time_s before a rolling shutter's correction).
    pub stamps_s: Vec<f64>,
    /// Each sample's marker corners as measured (px, before any correction).
    pub corners: Vec<crate::track::rolling::Corners>,
}

/// The decoding thread reading `source` (opened as `reader`): its frames, the channel
/// returning their buffers, and its handle.
fn spawn_decoder(
    source: &FrameSource,
    reader: Option<VideoReader>,
    opts: &TrackOptions,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    camera: &Camera,
    lookahead: &SharedLookahead,
) -> (
    mpsc::Receiver<Msg>,
    mpsc::Sender<Pixels>,
    std::thread::JoinHandle<()>,
) {
    let (tx, rx) = mpsc::sync_channel::<Msg>(2);
    let (ret_tx, ret_rx) = mpsc::channel::<Pixels>();
    let src = source.clone();
    let limits = (opts.max_frames, opts.realtime);
    let size = (camera.width as i32, camera.height as i32);
    let ahead = lookahead.clone();
    let decoder = std::thread::spawn(move || {
        decode_loop(src, reader, tx, ret_rx, (limits, stop), size, ahead)
    });
    (rx, ret_tx, decoder)
}

/// Like [`track`], also giving each sample's time stamp and corners.
pub fn track_run(
    source: &FrameSource,
    camera: &Camera,
    ground: &Ground,
    robot: &RobotSpec,
    opts: &TrackOptions,
) -> Result<TrackedRun> {
    track_run_with(source, camera, ground, robot, opts, RunHooks::default())
}

/// Like [`track_run`], with the caller's [`RunHooks`].
pub fn track_run_with(
    source: &FrameSource,
    camera: &Camera,
    ground: &Ground,
    robot: &RobotSpec,
    opts: &TrackOptions,
    mut hooks: RunHooks,
) -> Result<TrackedRun> {
    let start = std::time::Instant::now();
    // Detection in a small region is faster on one thread than split by OpenCV's own
    // pool, whose threads would compete with the decoder's for the cores.
    let _single = SingleThreadedOpenCv::new()?;
    let mut tracker = Tracker::new(camera, ground, robot)?;
    let mut probe = probe_source(source, opts)?;
    if let (Some(f), Some(r)) = (hooks.on_open.take(), probe.reader.as_mut()) {
        f(r)?;
    }
    let expected = probe.expected;
    let mut clock = Clock::new(probe.fps, probe.nominal_fps);
    let lookahead = SharedLookahead::default();
    let (rx, ret_tx, decoder) = spawn_decoder(
        source,
        probe.reader,
        opts,
        hooks.stop.clone(),
        camera,
        &lookahead,
    );
    let bar = crate::io::progress::bar(probe.progress_len as u64, "tracking", opts.progress);
    let mut run = RunSamples::new(expected);
    let readout_s = opts.readout_s.unwrap_or(camera.readout_s);
    let shutter = crate::track::rolling::RollingShutter {
        readout_s,
        height_px: camera.height,
    };
    // The period run.csv's correction uses, for the live rows' too.
    let period_s = clock.period.unwrap_or(1.0 / 30.0);
    if let Some(p) = &opts.live_csv {
        run.start_live(p, shutter, (camera, ground, robot), period_s)?;
    }
    let mut jpeg = JpegState::default();
    run.announced_duration_s = probe.duration_s;
    let (w, h) = (camera.width as i32, camera.height as i32);
    for msg in rx {
        match msg {
            Msg::Frame(f) => {
                run.frames += 1;
                bar.inc(1);
                let idx = f.idx;
                let Some(t) = clock.time(idx, f.pts_s) else {
                    bail!(
                        "{}: the video has neither time stamps nor a frame rate; give --fps",
                        source.name()
                    );
                };
                run.last_time_s = t;
                if f.damaged {
                    run.damaged.push(idx as u64);
                    observe(
                        &mut hooks,
                        (idx, t, (w, h)),
                        &f.pixels,
                        FrameOutcome::Damaged,
                    );
                    let _ = ret_tx.send(f.pixels);
                    continue;
                }
                let untrusted_before = tracker.untrusted_frames;
                let m = measure(&mut tracker, &mut jpeg, &f.pixels, (w, h))
                    .with_context(|| format!("{}: frame {idx}", source.name()))?;
                publish(&lookahead, idx, &tracker);
                let outcome = match &m {
                    Measured::Pose(m) => FrameOutcome::Measured {
                        measurement: m,
                        accepted: run.add(idx, t, m, robot.max_speed_m_s),
                    },
                    Measured::Nothing if tracker.untrusted_frames > untrusted_before => {
                        FrameOutcome::Untrusted
                    }
                    Measured::Nothing => FrameOutcome::NotFound,
                    Measured::Damaged => {
                        run.damaged.push(idx as u64);
                        run.jpeg_errors += 1;
                        FrameOutcome::Damaged
                    }
                };
                observe(&mut hooks, (idx, t, (w, h)), &f.pixels, outcome);
                let _ = ret_tx.send(f.pixels);
            }
            Msg::End {
                read,
                error,
                decode_errors,
                interrupted,
            } => {
                run.read = read;
                run.end_error = error;
                run.decode_errors = decode_errors;
                run.interrupted = interrupted;
            }
        }
    }
    bar.finish_and_clear();
    run.write_live(run.samples.len());
    decoder
        .join()
        .map_err(|_| anyhow!("the decoding thread panicked"))?;
    run.period_s = clock.period;
    run.decode_errors += run.jpeg_errors;
    run.check_measured(source, robot, &tracker)?;
    let stamps_s: Vec<f64> = run.samples.iter().map(|s| s.time_s).collect();
    let rolling = run.correct_rolling(&shutter, (camera, ground, robot), period_s)?;
    let corner_noise = crate::track::sigma::fill_sigmas(&mut run.samples, &run.residuals, robot);
    let mut report = run.report(
        source,
        &tracker,
        clock.period.map_or(0.0, |p| 1.0 / p),
        expected,
        start,
    );
    clock.fill(&mut report);
    report.corner_noise = corner_noise;
    report.readout_s = readout_s;
    report.rolling_shutter_corrected = rolling.corrected;
    Ok(TrackedRun {
        samples: run.samples,
        report,
        stamps_s,
        corners: run.corners,
    })
}

impl TrackReport {
    /// What went wrong while reading the frames, one phrase each (empty for a clean read):
    /// reading stopped early, frames the decoder flagged as damaged, frames dropped by the
    /// camera (gaps in the time stamps).
    pub fn reading_problems(&self) -> Vec<String> {
        let mut v: Vec<String> = self.stopped_early.iter().cloned().collect();
        if self.decode_errors > 0 || !self.damaged_frames.is_empty() {
            v.push(format!(
                "{} decoder errors, {} damaged frames not measured",
                self.decode_errors,
                self.damaged_frames.len()
            ));
        }
        if self.dropped_frames > 0 {
            v.push(format!(
                "{} frames dropped (gaps in the time stamps)",
                self.dropped_frames
            ));
        }
        v
    }
}

/// Gives a [`NeverMeasured`] error the names of the files it points at; other errors pass
/// unchanged.
pub fn name_inputs(e: anyhow::Error, robot: &Path, ground: &Path, camera: &Path) -> anyhow::Error {
    match e.downcast_ref::<NeverMeasured>() {
        Some(n) => anyhow!("{}", n.naming(robot, ground, camera)),
        None => e,
    }
}

/// The robot's marker was seen and fitted but never measured: its corners do not make the
/// robot file's square on the marker's plane. The likely causes, in order: the robot file's
/// marker size or height, the floor frame (ground file), the camera file.
#[derive(Debug, Clone, PartialEq)]
pub struct NeverMeasured {
    /// The robot's marker id.
    pub marker_id: i32,
    /// Frames read.
    pub frames: usize,
    /// The refused fits.
    pub misfit: crate::track::tracker::Misfit,
    /// The robot file's marker size (mm).
    pub marker_size_mm: f64,
    /// The robot file's marker height (m).
    pub marker_height_m: f64,
}

impl NeverMeasured {
    /// The message, naming the robot, ground and camera files the figures point at.
    pub fn naming(&self, robot: &Path, ground: &Path, camera: &Path) -> String {
        let m = &self.misfit;
        format!(
            "marker {} seen in {} of {} frames but never measured: its corners fit the {:.1} mm square of {} at height {} m only to {:.2} mm RMS at best (limit {:.2} mm), and measure {:.1} mm a side on that plane; check marker_size_m and marker_height_m in {}, then that {} is this stand's floor frame and {} this camera's calibration",
            self.marker_id,
            m.frames,
            self.frames,
            self.marker_size_mm,
            robot.display(),
            self.marker_height_m,
            m.min_residual_mm,
            m.limit_mm,
            m.mean_side_mm,
            robot.display(),
            ground.display(),
            camera.display()
        )
    }
}

impl std::fmt::Display for NeverMeasured {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.naming(
            Path::new("the robot file"),
            Path::new("the ground file"),
            Path::new("the camera file"),
        );
        f.write_str(&s)
    }
}

impl std::error::Error for NeverMeasured {}

/// A run CSV written row by row as the rows are measured, flushed at least every quarter
/// second, so a live run can be followed (and survives a crash up to the last flush).
struct LiveCsv {
    path: PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    flushed: std::time::Instant,
    failed: bool,
}

impl LiveCsv {
    fn create(path: &Path) -> Result<LiveCsv> {
        use std::io::Write;
        let f = std::fs::File::create(path)
            .with_context(|| format!("{}: cannot create the live CSV", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{}", crate::model::trajectory::RUN_CSV_HEADER)
            .and_then(|_| w.flush())
            .with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(LiveCsv {
            path: path.to_path_buf(),
            w,
            flushed: std::time::Instant::now(),
            failed: false,
        })
    }

    /// Stops writing rows, saying why once (the final run.csv is still written).
    fn abandon(&mut self, why: &str) {
        if !self.failed {
            eprintln!(
                "omnitrack: warning: {}: live rows no longer written: {why}",
                self.path.display()
            );
            self.failed = true;
        }
    }

    /// Appends a row; a write error is reported once and the live file abandoned (the
    /// final run.csv is still written).
    fn write(&mut self, s: &PoseSample) {
        use std::io::Write;
        if self.failed {
            return;
        }
        let mut r = crate::model::trajectory::write_run_csv_row(&mut self.w, s);
        if r.is_ok() && self.flushed.elapsed().as_secs_f64() >= 0.25 {
            r = self.w.flush();
            self.flushed = std::time::Instant::now();
        }
        if let Err(e) = r {
            self.abandon(&e.to_string());
        }
    }
}

/// The rolling-shutter correction of live rows: the one run.csv's rows get at the end
/// ([`crate::track::rolling::correct_run`]), applied to each row as soon as its next
/// measured frame is in.
struct LiveShutter {
    shutter: crate::track::rolling::RollingShutter,
    projector: crate::track::plane::PlaneProjector,
    robot: RobotSpec,
    max_gap_s: f64,
    /// The plane fit's scratch space.
    buf: Vec<(f64, f64)>,
}

impl LiveShutter {
    /// Corrects `row`, the window's frame.
    fn correct(&mut self, w: crate::track::rolling::Window, row: &mut PoseSample) -> Result<()> {
        crate::track::rolling::correct_sample(
            &self.shutter,
            &mut self.projector,
            &self.robot,
            self.max_gap_s,
            w,
            row,
            &mut self.buf,
        )
        .map(|_| ())
    }
}

/// What one frame gave.
enum Measured {
    /// The robot's pose.
    Pose(Measurement),
    /// No measurement (not found, not trusted).
    Nothing,
    /// The frame did not decode (a damaged Motion-JPEG frame): not measured, counted.
    Damaged,
}

/// Tracks one frame's pixels of a `size` frame.
fn measure(
    tracker: &mut Tracker,
    jpeg: &mut JpegState,
    pixels: &Pixels,
    size: (i32, i32),
) -> Result<Measured> {
    let m = match pixels {
        Pixels::Image(mat) => tracker.process(mat)?,
        Pixels::Frame(f) => {
            let p = crate::io::video::luma_of(f);
            if (p.width, p.height) != (size.0 as usize, size.1 as usize)
                || p.data.len() < p.stride * (p.height - 1) + p.width
            {
                anyhow::bail!(
                    "a decoded frame of {}x{} for {}x{}",
                    p.width,
                    p.height,
                    size.0,
                    size.1
                );
            }
            // SAFETY: the Mat borrows the frame's plane (checked above to hold height rows of
            // width bytes, stride apart) only while the frame lives, read-only, in this call.
            let mat = unsafe {
                Mat::new_rows_cols_with_data_unsafe(
                    size.1,
                    size.0,
                    opencv::core::CV_8UC1,
                    p.data.as_ptr() as *mut std::ffi::c_void,
                    p.stride,
                )?
            };
            tracker.process(&mat)?
        }
        Pixels::Luma(buf) => {
            let mat = Mat::new_rows_cols_with_data(size.1, size.0, buf.as_slice())?;
            tracker.process(&mat)?
        }
        Pixels::Jpeg(packet) => match jpeg.process(tracker, packet, size) {
            Ok(m) => m,
            Err(JpegOutcome::Damaged) => return Ok(Measured::Damaged),
            Err(JpegOutcome::Failed(e)) => return Err(e),
        },
    };
    Ok(m.map_or(Measured::Nothing, Measured::Pose))
}

/// The Motion-JPEG decoder of a run and its scratch buffer (created on the first frame).
#[derive(Default)]
struct JpegState {
    decoder: Option<crate::io::jpeg::JpegDecoder>,
    scratch: Vec<u8>,
}

/// Why a Motion-JPEG frame gave no measurement and no error of the tracker's.
enum JpegOutcome {
    /// The frame did not decode (damaged): not measured, counted.
    Damaged,
    /// Any other failure.
    Failed(anyhow::Error),
}

impl JpegState {
    /// Tracks one encoded frame, decoding only what the tracker asks for.
    fn process(
        &mut self,
        tracker: &mut Tracker,
        packet: &JpegPacket,
        size: (i32, i32),
    ) -> std::result::Result<Option<Measurement>, JpegOutcome> {
        if self.decoder.is_none() {
            self.decoder = Some(crate::io::jpeg::JpegDecoder::new().map_err(JpegOutcome::Failed)?);
        }
        let mut frame = crate::track::jpeg_frame::JpegFrame {
            data: &packet.data,
            ahead: packet.ahead.map(|r| (r, packet.grey.as_slice())),
            size,
            decoder: self.decoder.as_mut().expect("created above"),
            scratch: &mut self.scratch,
            failed: false,
        };
        match tracker.process_frame(&mut frame) {
            Ok(m) => Ok(m),
            Err(_) if frame.failed => Err(JpegOutcome::Damaged),
            Err(e) => Err(JpegOutcome::Failed(e)),
        }
    }
}

/// What a run gathered from its frames: the accepted samples, the flagged jumps, and how
/// decoding ended.
struct RunSamples {
    samples: Vec<PoseSample>,
    /// The residuals of each sample's fit (for the per-frame standard errors).
    residuals: Vec<crate::track::sigma::FrameResiduals>,
    /// The corners of each sample's marker (for the rolling shutter's correction).
    corners: Vec<crate::track::rolling::Corners>,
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
    /// Frames flagged damaged (not measured).
    damaged: Vec<u64>,
    /// Decoding errors the reader counted.
    decode_errors: usize,
    /// Motion-JPEG frames that failed to decode in the tracker.
    jpeg_errors: usize,
    /// The user ended the run (live).
    interrupted: bool,
    /// Rows written as they are measured (live runs).
    live: Option<LiveCsv>,
    /// The live rows' rolling-shutter correction (a live run with readout_s).
    live_shutter: Option<LiveShutter>,
    /// Samples written to the live rows so far.
    live_written: usize,
    /// Time of the last frame received (s).
    last_time_s: f64,
    /// The duration the container states (s; 0 when unknown).
    announced_duration_s: f64,
    /// The nominal frame period (s), when known.
    period_s: Option<f64>,
}

impl RunSamples {
    /// Room for `expected` frames.
    fn new(expected: usize) -> Self {
        RunSamples {
            samples: Vec::with_capacity(expected.max(16)),
            residuals: Vec::with_capacity(expected.max(16)),
            corners: Vec::with_capacity(expected.max(16)),
            flagged: Vec::new(),
            last_trusted: None,
            last_phi: None,
            frames: 0,
            read: 0,
            end_error: None,
            damaged: Vec::new(),
            jpeg_errors: 0,
            interrupted: false,
            live: None,
            live_shutter: None,
            live_written: 0,
            last_time_s: 0.0,
            announced_duration_s: 0.0,
            period_s: None,
            decode_errors: 0,
        }
    }

    /// Adds the measurement of frame `idx` at time `t` (s), unless it jumped faster than
    /// `max_speed_m_s` from the last accepted one (then it is flagged); the heading is
    /// unwrapped.
    fn add(&mut self, idx: usize, t: f64, m: &Measurement, max_speed_m_s: f64) -> bool {
        if let Some((_, lt, lx, ly)) = self.last_trusted {
            let v = (m.x_p - lx).hypot(m.y_p - ly) / (t - lt).max(1e-9);
            if v > max_speed_m_s {
                self.flagged.push(idx as u64);
                return false;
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
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        });
        self.residuals.push(m.residuals);
        self.corners.push(m.corners_px);
        // With a rolling shutter a row waits for the next measured frame, its neighbour.
        let ready = self.samples.len() - usize::from(self.live_shutter.is_some());
        self.write_live(ready);
        true
    }

    /// Starts the live rows at `path`; with a read-out time in `shutter`, corrected for
    /// the rolling shutter with neighbours up to 2.5 `period_s` apart.
    fn start_live(
        &mut self,
        path: &Path,
        shutter: crate::track::rolling::RollingShutter,
        (camera, ground, robot): (&Camera, &Ground, &RobotSpec),
        period_s: f64,
    ) -> Result<()> {
        self.live = Some(LiveCsv::create(path)?);
        if shutter.readout_s > 0.0 {
            self.live_shutter = Some(LiveShutter {
                shutter,
                projector: crate::track::plane::PlaneProjector::new(camera, ground)?,
                robot: robot.clone(),
                max_gap_s: crate::track::rolling::max_neighbour_gap_s(period_s),
                buf: Vec::with_capacity(4),
            });
        }
        Ok(())
    }

    /// Corrects the run for the rolling shutter (nothing for a global shutter,
    /// readout_s = 0); see [`crate::track::rolling::correct_run`].
    fn correct_rolling(
        &mut self,
        shutter: &crate::track::rolling::RollingShutter,
        (camera, ground, robot): (&Camera, &Ground, &RobotSpec),
        period_s: f64,
    ) -> Result<crate::track::rolling::Correction> {
        if shutter.readout_s <= 0.0 {
            return Ok(crate::track::rolling::Correction::default());
        }
        crate::track::rolling::correct_run(
            shutter,
            &mut crate::track::plane::PlaneProjector::new(camera, ground)?,
            robot,
            period_s,
            &mut self.samples,
            &self.corners,
            &mut self.residuals,
        )
    }

    /// Writes the live rows of samples up to `upto` not yet written, corrected for the
    /// rolling shutter as run.csv's rows will be (from the same neighbours).
    fn write_live(&mut self, upto: usize) {
        let Some(live) = self.live.as_mut() else {
            return;
        };
        while self.live_written < upto {
            let k = self.live_written;
            let mut row = self.samples[k];
            if let Some(ls) = self.live_shutter.as_mut() {
                let (lo, hi) = (k.saturating_sub(1), (k + 2).min(self.samples.len()));
                // The row and its neighbours' stamps (time_s is still the stamp here).
                let mut stamps = [0.0; 3];
                for (t, s) in stamps.iter_mut().zip(&self.samples[lo..hi]) {
                    *t = s.time_s;
                }
                let window = crate::track::rolling::Window {
                    stamps_s: &stamps[..hi - lo],
                    corners: &self.corners[lo..hi],
                    k: k - lo,
                };
                if let Err(e) = ls.correct(window, &mut row) {
                    live.abandon(&format!("rolling-shutter correction: {e}"));
                }
            }
            live.write(&row);
            self.live_written += 1;
        }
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
            let misfit = tracker.misfit;
            if misfit.frames > 0 && misfit.frames >= tracker.untrusted_frames {
                return Err(NeverMeasured {
                    marker_id: robot.marker_id,
                    frames,
                    misfit,
                    marker_size_mm: 1000.0 * robot.marker_size_m,
                    marker_height_m: robot.marker_height_m,
                }
                .into());
            }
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
        if self.interrupted {
            return None;
        }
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
            // No frame count, but a duration: the last frame more than 1.5 periods before
            // its announced end (a frame lasts one period).
            None if expected == 0
                && matches!(source, FrameSource::Video(_))
                && self.announced_duration_s > 0.0
                && self
                    .period_s
                    .is_some_and(|p| self.last_time_s + 2.5 * p < self.announced_duration_s) =>
            {
                Some(format!(
                    "video ended at {:.3} s of {:.3} s announced (truncated or corrupt)",
                    self.last_time_s, self.announced_duration_s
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
            time_source: String::new(),
            dropped_frames: 0,
            time_gaps: Vec::new(),
            decode_errors: self.decode_errors,
            damaged_frames: self.damaged.clone(),
            frames_expected: expected,
            stopped_early,
            interrupted: self.interrupted,
            full_searches: tracker.full_searches,
            untrusted_frames: tracker.untrusted_frames,
            corner_noise: None,
            readout_s: 0.0,
            rolling_shutter_corrected: 0,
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

/// What is known of a source before decoding.
struct Probe {
    /// Frame rate for frames without time stamps (`--fps`, else the stream's).
    fps: Option<f64>,
    /// The stream's nominal frame rate (time gaps), else `--fps`.
    nominal_fps: Option<f64>,
    /// Frames announced (0 when unknown).
    expected: usize,
    /// Duration the container states (s; 0 when unknown or when a frame limit was set).
    duration_s: f64,
    /// Frames for the progress bar (announced or estimated).
    progress_len: usize,
    /// The opened video, which the decoding thread then reads (the file is opened once).
    reader: Option<VideoReader>,
}

/// Frame rates, announced frame count, and (for a video) the opened reader.
fn probe_source(source: &FrameSource, opts: &TrackOptions) -> Result<Probe> {
    Ok(match source {
        FrameSource::Video(p) => {
            let r = VideoReader::open(p)?;
            let nominal = r.nominal_fps();
            Probe {
                fps: opts.fps.or(nominal),
                nominal_fps: nominal.or(opts.fps),
                // A limit the user set is not a truncation.
                expected: match opts.max_frames {
                    Some(n) => r.frames_announced().min(n),
                    None => r.frames_announced(),
                },
                duration_s: match opts.max_frames {
                    Some(_) => 0.0,
                    None => r.duration_s(),
                },
                progress_len: r.frames_estimated(),
                reader: Some(r),
            }
        }
        FrameSource::Images(v, fps) => {
            let f = opts.fps.unwrap_or(*fps);
            Probe {
                fps: Some(f),
                nominal_fps: Some(f),
                expected: v.len(),
                duration_s: 0.0,
                progress_len: v.len(),
                reader: None,
            }
        }
        FrameSource::Device(d) => {
            let r = VideoReader::open_device(d)?;
            let nominal = r.nominal_fps();
            let n = opts.max_frames.unwrap_or(0);
            Probe {
                fps: opts.fps.or(nominal),
                nominal_fps: nominal.or(opts.fps),
                expected: n,
                duration_s: 0.0,
                progress_len: n,
                reader: Some(r),
            }
        }
    })
}

/// The decoding thread: reads the source and sends its frames (at most `max_frames`,
/// paced by their time stamps when `realtime`) until the end, an error, or a graceful stop
/// ([`crate::io::stop_requested`]); then the end message.
fn decode_loop(
    src: FrameSource,
    opened: Option<VideoReader>,
    tx: mpsc::SyncSender<Msg>,
    ret: mpsc::Receiver<Pixels>,
    (limits, stop): (
        (Option<usize>, bool),
        Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    ),
    size: (i32, i32),
    lookahead: SharedLookahead,
) {
    let mut sink = Sink {
        tx: &tx,
        ret: &ret,
        max_frames: limits.0,
        pacer: limits.1.then(Pacer::default),
        read: 0,
        errors: 0,
        stop,
    };
    let ended = match &src {
        FrameSource::Images(paths, _) => send_images(paths, &tx, size, &mut sink.read),
        FrameSource::Video(_) | FrameSource::Device(_) => {
            let r = match (opened, &src) {
                (Some(r), _) => Ok(r),
                (None, FrameSource::Video(p)) => VideoReader::open(p),
                (None, FrameSource::Device(d)) => VideoReader::open_device(d),
                (None, FrameSource::Images(..)) => unreachable!("handled above"),
            };
            match r {
                Err(e) => Ok(Some(format!("{e:#}"))),
                Ok(r) => send_decoded(r, &mut sink, size, &lookahead),
            }
        }
    };
    if let Ok(error) = ended {
        let _ = tx.send(Msg::End {
            read: sink.read,
            error,
            decode_errors: sink.errors,
            interrupted: sink.stopped(),
        });
    }
}

/// Where the decoding thread sends frames, and what it counts.
struct Sink<'a> {
    tx: &'a mpsc::SyncSender<Msg>,
    ret: &'a mpsc::Receiver<Pixels>,
    max_frames: Option<usize>,
    pacer: Option<Pacer>,
    /// Frames sent.
    read: usize,
    /// Decoding errors so far.
    errors: usize,
    /// The caller's stop ([`RunHooks::stop`]).
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Sink<'_> {
    /// Whether to stop before the next frame: the frame limit, or a graceful stop.
    fn done(&self) -> bool {
        self.max_frames.is_some_and(|n| self.read >= n) || self.stopped()
    }

    /// Whether a graceful stop was asked for (by a signal or the caller).
    fn stopped(&self) -> bool {
        crate::io::stop_requested()
            || self
                .stop
                .as_ref()
                .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
    }

    /// Sends a frame (after waiting for its time under real-time pacing).
    fn send(&mut self, pts_s: Option<f64>, damaged: bool, pixels: Pixels) -> Result<(), HungUp> {
        if let (Some(p), Some(t)) = (self.pacer.as_mut(), pts_s) {
            p.wait(t);
        }
        let f = FrameMsg {
            idx: self.read,
            pts_s,
            damaged,
            pixels,
        };
        self.tx.send(Msg::Frame(f)).map_err(|_| HungUp)?;
        self.read += 1;
        Ok(())
    }
}

/// Real-time pacing: frame k is handed on no earlier than its time stamp after the first
/// frame's, counted from when the first frame was handed on.
#[derive(Default)]
struct Pacer {
    start: Option<(std::time::Instant, f64)>,
}

impl Pacer {
    fn wait(&mut self, pts_s: f64) {
        let (t0, p0) = *self.start.get_or_insert((std::time::Instant::now(), pts_s));
        let due = t0 + std::time::Duration::from_secs_f64((pts_s - p0).max(0.0));
        let now = std::time::Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// The tracker stopped receiving frames.
struct HungUp;

/// Why a frame of `m`'s size cannot be tracked with a camera calibrated at `size`.
fn wrong_size(m: &Mat, size: (i32, i32), name: impl FnOnce() -> String) -> Option<String> {
    wrong_dims((m.cols(), m.rows()), size, name)
}

/// Why a frame of `dims` (width, height) cannot be tracked with a camera calibrated at
/// `size`.
fn wrong_dims(dims: (i32, i32), size: (i32, i32), name: impl FnOnce() -> String) -> Option<String> {
    (dims != size).then(|| {
        format!(
            "{}: frame is {}x{}, the camera was calibrated at {}x{}",
            name(),
            dims.0,
            dims.1,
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
                let f = FrameMsg {
                    idx: *read,
                    pts_s: None,
                    damaged: false,
                    pixels: Pixels::Image(m),
                };
                tx.send(Msg::Frame(f)).map_err(|_| HungUp)?;
                *read += 1;
            }
            Err(e) => return Ok(Some(format!("{e:#}"))),
        }
    }
    Ok(None)
}

/// Sends the decoded frames of a video or camera, their luma planes copied into buffers
/// the tracker returned; the error that stopped reading, if any. Motion JPEG goes to
/// [`send_packets`].
fn send_decoded(
    mut r: VideoReader,
    sink: &mut Sink,
    size: (i32, i32),
    lookahead: &SharedLookahead,
) -> Result<Option<String>, HungUp> {
    let name = || r.path().display().to_string();
    let (w, h) = r.size();
    if let Some(e) = wrong_dims((w as i32, h as i32), size, name) {
        return Ok(Some(e));
    }
    if r.is_mjpeg() {
        return send_packets(r, sink, size, lookahead);
    }
    loop {
        if sink.done() {
            return Ok(None);
        }
        let next = r.next_frame();
        sink.errors = r.decode_errors();
        let info = match next {
            Ok(Some(i)) => i,
            Ok(None) => return Ok(r.stop_reason().map(str::to_string)),
            Err(e) => return Ok(Some(format!("{e:#}"))),
        };
        // The tracker's returned frames are decoded into again; planes without a luma
        // plane of their own are converted and copied into returned buffers.
        let (spare, mut buf) = match sink.ret.try_recv() {
            Ok(Pixels::Frame(f)) => (f, Vec::new()),
            Ok(Pixels::Luma(b)) => (ffmpeg_next::frame::Video::empty(), b),
            _ => (ffmpeg_next::frame::Video::empty(), Vec::new()),
        };
        let pixels = match r.take_frame(spare) {
            Ok(frame) => Pixels::Frame(frame),
            Err(_) => {
                buf.reserve(w * h);
                r.luma().copy_compact(&mut buf);
                Pixels::Luma(buf)
            }
        };
        sink.send(info.pts_s, info.damaged, pixels)?;
    }
}

/// Sends the packets of a Motion-JPEG video or camera in buffers the tracker returned,
/// each with the region the tracker's search will look at decoded ahead
/// ([`decode_ahead`]); the tracker decodes anything else it needs. Frames go in pairs:
/// a helper thread decodes the first while this thread decodes the second, so that
/// decoding (the larger part of a frame's work on a camera's 1 MB frames) has both cores
/// while the tracker waits.
fn send_packets(
    mut r: VideoReader,
    sink: &mut Sink,
    size: (i32, i32),
    lookahead: &SharedLookahead,
) -> Result<Option<String>, HungUp> {
    let mut decoder = crate::io::jpeg::JpegDecoder::new().ok();
    std::thread::scope(|scope| {
        let (to_helper, jobs) = mpsc::sync_channel::<(JpegPacket, Option<Lookahead>, usize)>(1);
        let (done, from_helper) = mpsc::sync_channel::<JpegPacket>(1);
        scope.spawn(move || {
            let mut d = crate::io::jpeg::JpegDecoder::new().ok();
            for (mut p, state, idx) in jobs {
                p.ahead = decode_ahead(d.as_mut(), &mut p, state, idx, size);
                if done.send(p).is_err() {
                    break;
                }
            }
        });
        loop {
            if sink.done() {
                return Ok(None);
            }
            let (first, pts_first) = match next_jpeg(&mut r, sink) {
                Ok(p) => p,
                Err(end) => return Ok(end),
            };
            let state = *lookahead.lock().unwrap_or_else(|e| e.into_inner());
            let idx = sink.read;
            to_helper.send((first, state, idx)).map_err(|_| HungUp)?;
            let last = sink.max_frames.is_some_and(|n| idx + 1 >= n) || sink.stopped();
            let second = if last {
                Err(None)
            } else {
                next_jpeg(&mut r, sink)
            };
            let second = second.map(|(mut p, pts)| {
                p.ahead = decode_ahead(decoder.as_mut(), &mut p, state, idx + 1, size);
                (p, pts)
            });
            let first = from_helper.recv().map_err(|_| HungUp)?;
            sink.send(pts_first, false, Pixels::Jpeg(first))?;
            match second {
                Ok((p, pts)) => sink.send(pts, false, Pixels::Jpeg(p))?,
                Err(_) if last => {}
                Err(end) => return Ok(end),
            }
        }
    })
}

/// The next Motion-JPEG packet, in a buffer the tracker returned, and its time stamp;
/// `Err` with why reading ended (`None`: the end of the stream).
fn next_jpeg(
    r: &mut VideoReader,
    sink: &mut Sink,
) -> std::result::Result<(JpegPacket, Option<f64>), Option<String>> {
    let mut packet = match sink.ret.try_recv() {
        Ok(Pixels::Jpeg(p)) => p,
        _ => JpegPacket {
            data: Vec::with_capacity(1 << 20),
            ahead: None,
            grey: Vec::new(),
        },
    };
    let next = r.next_packet(&mut packet.data);
    sink.errors = r.decode_errors();
    match next {
        Ok(Some((_, pts_s))) => Ok((packet, pts_s)),
        Ok(None) => Err(r.stop_reason().map(str::to_string)),
        Err(e) => Err(Some(format!("{e:#}"))),
    }
}

/// Decodes the region frame `idx`'s search will look at, predicted from the tracker's
/// state after frame `l.idx` (its motion per frame carried over the frames between, the
/// region grown by that motion and [`AHEAD_MARGIN_PX`]); `None` when the frame does not
/// decode (the tracker then decodes it and reports the damage), and when there is no
/// decoder or no state yet.
fn decode_ahead(
    decoder: Option<&mut crate::io::jpeg::JpegDecoder>,
    packet: &mut JpegPacket,
    l: Option<Lookahead>,
    idx: usize,
    size: (i32, i32),
) -> Option<crate::io::jpeg::PixelRect> {
    let (decoder, l) = (decoder?, l?);
    let p = l.prediction;
    let steps = idx.saturating_sub(l.idx).max(1) as f64;
    let centre = (
        p.centre_px.0 + steps * p.velocity_px.0,
        p.centre_px.1 + steps * p.velocity_px.1,
    );
    let drift = (steps - 1.0) * p.velocity_px.0.hypot(p.velocity_px.1);
    let side = p.side_px + 2 * (drift.ceil() as i32 + AHEAD_MARGIN_PX);
    let rect = crate::track::tracker::search_rect(centre, side, size);
    let want = crate::io::jpeg::PixelRect {
        x: rect.x as usize,
        y: rect.y as usize,
        width: rect.width as usize,
        height: rect.height as usize,
    };
    decoder
        .decode_gray(&packet.data, 1, Some(want), &mut packet.grey)
        .ok()
}

/// Shows a frame to the hooks' observer, with its pixels when it wants them.
fn observe(
    hooks: &mut RunHooks,
    (index, time_s, (w, h)): (usize, f64, (i32, i32)),
    pixels: &Pixels,
    outcome: FrameOutcome,
) {
    let Some(o) = hooks.observer.as_deref_mut() else {
        return;
    };
    let px = if o.wants_pixels(index) {
        pixels_of(pixels, (w as usize, h as usize))
    } else {
        None
    };
    o.frame(&ObservedFrame {
        index,
        time_s,
        size: (w as u32, h as u32),
        pixels: px,
        outcome,
    });
}

/// A frame's pixels as an observer sees them.
fn pixels_of(pixels: &Pixels, (w, h): (usize, usize)) -> Option<FramePixels<'_>> {
    Some(match pixels {
        Pixels::Jpeg(p) => FramePixels::Jpeg(&p.data),
        Pixels::Frame(f) => FramePixels::Luma(crate::io::video::luma_of(f)),
        Pixels::Luma(buf) => FramePixels::Luma(crate::io::video::Plane {
            data: buf,
            stride: w,
            width: w,
            height: h,
        }),
        Pixels::Image(m) => FramePixels::Luma(crate::io::video::Plane {
            data: m.data_bytes().ok()?,
            stride: m.step1(0).ok()?,
            width: w,
            height: h,
        }),
    })
}

/// Publishes the tracker's search state after frame `idx` for the decoding thread.
fn publish(lookahead: &SharedLookahead, idx: usize, tracker: &Tracker) {
    let next = tracker
        .next_search()
        .map(|prediction| Lookahead { idx, prediction });
    *lookahead.lock().unwrap_or_else(|e| e.into_inner()) = next;
}
