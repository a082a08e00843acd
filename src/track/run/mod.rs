//! Whole tracking runs: frames decoded on their own thread (`decode.rs`) and handed over a
//! bounded channel, each measured by the [`Tracker`] (`measure.rs`), timed by the run's
//! clock (`clock.rs`), gathered with the speed gate, heading unwrapping and gaps
//! (`samples.rs`), written as live rows (`live.rs`) and reported (`report.rs`); where the
//! frames come from is `source.rs`'s.
//!
//! time_s is the frame's presentation time stamp minus the first frame's; `--fps` gives
//! the times only for image folders and streams without time stamps. A step between
//! consecutive time stamps of more than 1.5 nominal frame periods is a time gap: the
//! frames missing in it are counted as dropped. A frame the decoder flagged damaged is
//! not measured.
//!
//! A measurement that jumps faster than the robot's `max_speed_m_s` from the last trusted
//! pose is left out (and flagged in the report;
//! [`crate::model::trajectory::impossible_step`]). Frames without a measurement get no
//! row: gaps are listed, never filled in.

mod clock;
mod decode;
mod hooks;
mod live;
mod measure;
mod report;
mod samples;
mod source;

pub use hooks::{FrameObserver, FrameOutcome, FramePixels, ObservedFrame, RunHooks};
pub use report::{NeverMeasured, TrackReport};
pub use source::FrameSource;

use crate::model::stand::Stand;
use crate::model::trajectory::PoseSample;
use crate::track::tracker::Tracker;
use anyhow::{anyhow, bail, Context, Result};
use clock::Clock;
use decode::{Decoder, Msg};
use measure::{measure, JpegState, Measured};
use samples::RunSamples;
use std::path::PathBuf;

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
    /// How far a small marker's edge profiles reach beyond its sides (cells;
    /// [`crate::detect::DetectorOptions::edge_outer_reach_cells`]): None for measurements;
    /// the read-out estimate's second analysis sets it.
    pub edge_outer_reach_cells: Option<f64>,
}

/// Keeps OpenCV's thread count at 1 while any guard is alive, and restores it when the
/// last one goes. OpenCV's setNumThreads must not run while another thread is inside
/// OpenCV's parallel code, so the count only changes on the first and last guard (under a
/// lock); callers that track several videos at once take a guard before starting them,
/// and the console, whose preview thread uses OpenCV while takes start and end, holds
/// one for its whole life.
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

/// Tracks a whole source on `stand`. Returns the measured samples and the report; errors
/// when the source cannot be read or the marker is never seen.
pub fn track(
    source: &FrameSource,
    stand: &Stand,
    opts: &TrackOptions,
) -> Result<(Vec<PoseSample>, TrackReport)> {
    let run = track_run(source, stand, opts)?;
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

/// Like [`track`], also giving each sample's time stamp and corners.
pub fn track_run(source: &FrameSource, stand: &Stand, opts: &TrackOptions) -> Result<TrackedRun> {
    track_run_with(source, stand, opts, RunHooks::default())
}

/// Like [`track_run`], with the caller's [`RunHooks`].
pub fn track_run_with(
    source: &FrameSource,
    stand: &Stand,
    opts: &TrackOptions,
    mut hooks: RunHooks,
) -> Result<TrackedRun> {
    crate::numeric::single_threaded_blas();
    let start = std::time::Instant::now();
    // Detection in a small region is faster on one thread than split by OpenCV's own
    // pool, whose threads would compete with the decoder's for the cores.
    let _single = SingleThreadedOpenCv::new()?;
    let camera = &stand.camera;
    let tracker = Tracker::new(stand, opts.edge_outer_reach_cells)?;
    let mut probe = source::probe_source(source, opts)?;
    if let (Some(f), Some(r)) = (hooks.on_open.take(), probe.reader.as_mut()) {
        f(r)?;
    }
    let expected = probe.expected;
    let clock = Clock::new(probe.fps, probe.nominal_fps);
    let decoder = Decoder::spawn(source, probe.reader, opts, hooks.stop.clone(), camera);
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
        run.live = Some(live::LiveRows::start(p, shutter, stand, period_s)?);
    }
    run.announced_duration_s = probe.duration_s;
    let mut frames = FrameLoop {
        source,
        max_speed_m_s: stand.robot.max_speed_m_s,
        size: (camera.width as i32, camera.height as i32),
        tracker,
        jpeg: JpegState::default(),
        clock,
    };
    frames.receive(&decoder, &mut run, &bar, &mut hooks)?;
    bar.finish_and_clear();
    run.write_live();
    decoder.join()?;
    let FrameLoop { tracker, clock, .. } = frames;
    run.period_s = clock.period;
    run.decode_errors += run.jpeg_errors;
    run.check_measured(source, stand, &tracker)?;
    let stamps_s: Vec<f64> = run.samples.iter().map(|s| s.time_s).collect();
    let rolling = run.correct_rolling(&shutter, stand, period_s)?;
    let corner_noise =
        crate::track::sigma::fill_sigmas(&mut run.samples, &run.residuals, &stand.robot);
    let fps = clock.period.map_or(0.0, |p| 1.0 / p);
    let mut report = run.report(source, &tracker, fps, expected, start);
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

/// What measures a run's frames as they arrive: the tracker, the Motion-JPEG decoder, the
/// frame clock.
struct FrameLoop<'a> {
    source: &'a FrameSource,
    /// The robot's fastest plausible speed (m/s): the speed gate.
    max_speed_m_s: f64,
    /// The camera's frame size (px).
    size: (i32, i32),
    tracker: Tracker,
    jpeg: JpegState,
    clock: Clock,
}

impl FrameLoop<'_> {
    /// Measures every frame the decoder sends into `run`, until its end message; each
    /// frame's buffer goes back to the decoder once measured.
    fn receive(
        &mut self,
        decoder: &Decoder,
        run: &mut RunSamples,
        bar: &indicatif::ProgressBar,
        hooks: &mut RunHooks,
    ) -> Result<()> {
        for msg in decoder.frames.iter() {
            match msg {
                Msg::Frame(f) => {
                    run.frames += 1;
                    bar.inc(1);
                    let idx = f.idx;
                    let Some(t) = self.clock.time(idx, f.pts_s) else {
                        bail!(
                            "{}: the video has neither time stamps nor a frame rate; give --fps",
                            self.source.name()
                        );
                    };
                    run.last_time_s = t;
                    let at = (idx, t, self.size);
                    if f.damaged {
                        run.damaged.push(idx as u64);
                        hooks::observe(hooks, at, f.delivered, &f.pixels, FrameOutcome::Damaged);
                        decoder.give_back(f.pixels);
                        continue;
                    }
                    let untrusted_before = self.tracker.untrusted_frames;
                    let m = measure(&mut self.tracker, &mut self.jpeg, &f.pixels, self.size)
                        .with_context(|| format!("{}: frame {idx}", self.source.name()))?;
                    decoder.publish(idx, &self.tracker);
                    let outcome = match &m {
                        Measured::Pose(m) => FrameOutcome::Measured {
                            measurement: m,
                            accepted: run.add(idx, t, m, self.max_speed_m_s),
                        },
                        Measured::Nothing if self.tracker.untrusted_frames > untrusted_before => {
                            FrameOutcome::Untrusted
                        }
                        Measured::Nothing => FrameOutcome::NotFound,
                        Measured::Damaged => {
                            run.damaged.push(idx as u64);
                            run.jpeg_errors += 1;
                            FrameOutcome::Damaged
                        }
                    };
                    hooks::observe(hooks, at, f.delivered, &f.pixels, outcome);
                    decoder.give_back(f.pixels);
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
        Ok(())
    }
}
