//! A take: one run recorded from the camera (or a replayed recording) into the runs folder
//! while it is tracked live, on a thread of its own.
//!
//! The recording is made by the video reader itself as it reads ([`crate::io::record`]:
//! compressed packets stream-copied, raw frames as FFV1), and the tracker reads the time
//! stamps the recording will have, so the trajectory measured live is the one `track`
//! gives on the file afterwards. When the take ends (Stop, the end of a replayed file, a
//! camera that stopped delivering, Ctrl-C on the server) the recording is finished, the
//! trajectory goes into the runs folder's `tracks/` with the record `process` and `stats`
//! check before reusing it, and the take is summarised with a verdict
//! ([`super::verdict`]).

use super::live::{lock, LiveObserver, LiveView, PreviewSettings};
use super::verdict::{self, TakeSummary};
use crate::io::record::{RecordStats, Recorder};
use crate::io::video::{DeviceSpec, SharedRecorder, VideoReader};
use crate::model::manifest::ExpectedMotion;
use crate::model::stand::Stand;
use crate::track::{FrameSource, RunHooks, TrackOptions};
use anyhow::{anyhow, Result};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Where a take's frames come from.
#[derive(Debug, Clone)]
pub enum TakeSource {
    /// A live camera through libavdevice (V4L2, or lavfi for a test source).
    Device(DeviceSpec),
    /// A recording played at its own pace, as the camera delivered it.
    Replay(PathBuf),
}

impl TakeSource {
    /// A printable name.
    pub fn name(&self) -> String {
        match self {
            TakeSource::Device(d) => format!("{} ({})", d.path, d.format),
            TakeSource::Replay(p) => format!("replay of {}", p.display()),
        }
    }
}

/// What to record.
#[derive(Debug, Clone)]
pub struct TakeRequest {
    /// The group (its id in the runs folder).
    pub group: u64,
    /// The take's file name (`<group>_<nn>.mkv`).
    pub name: String,
    /// Where it is recorded.
    pub path: PathBuf,
    /// The frames.
    pub source: TakeSource,
    /// The group's expected motion (for the run's statistics).
    pub expected: ExpectedMotion,
    /// Where its trajectory goes (`tracks/` of the runs folder).
    pub tracks_dir: PathBuf,
    /// A device that delivers no frame for this long ends the take (s).
    pub stall_s: f64,
}

/// A finished take, as the page shows it after Stop.
#[derive(Debug, Clone, Serialize)]
pub struct TakeOutcome {
    /// The group (its id).
    pub group: u64,
    /// The take's file name.
    pub name: String,
    /// What the recording holds (none when it could not be made).
    pub recorded: Option<RecordStats>,
    /// The summary and verdict.
    pub summary: TakeSummary,
    /// Frames tracked per second of wall time.
    pub tracked_fps: f64,
}

/// A take being recorded.
pub struct RunningTake {
    /// What is recorded.
    pub request: TakeRequest,
    /// Set to end the take after the frame in hand.
    pub stop: Arc<AtomicBool>,
    /// Its live view.
    pub live: Arc<LiveView>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl RunningTake {
    /// Asks the take to end.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Waits for the take's thread (after it reported its outcome).
    pub fn join(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Starts a take on its own thread; `done` receives its outcome when it ends.
pub fn start(
    request: TakeRequest,
    stand: Stand,
    preview: PreviewSettings,
    done: impl FnOnce(TakeOutcome) + Send + 'static,
) -> Result<RunningTake> {
    let stop = Arc::new(AtomicBool::new(false));
    let live = Arc::new(LiveView::default());
    let (req, s, l) = (request.clone(), stop.clone(), live.clone());
    let handle = std::thread::Builder::new()
        .name(format!("take {}", request.name))
        .spawn(move || done(run(&req, &stand, &s, l, preview)))
        .map_err(|e| anyhow!("cannot start the take's thread: {e}"))?;
    Ok(RunningTake {
        request,
        stop,
        live,
        handle: Some(handle),
    })
}

/// Records and tracks the take until it ends; its outcome.
fn run(
    req: &TakeRequest,
    stand: &Stand,
    stop: &Arc<AtomicBool>,
    live: Arc<LiveView>,
    preview: PreviewSettings,
) -> TakeOutcome {
    let mut observer = LiveObserver::new(live.clone(), stand, preview);
    let nominal = observer.nominal_fps_cell();
    let slot: Arc<Mutex<Option<SharedRecorder>>> = Arc::default();
    let (source, realtime, stall) = match &req.source {
        TakeSource::Device(d) => (FrameSource::Device(d.clone()), false, Some(req.stall_s)),
        TakeSource::Replay(p) => (FrameSource::Video(p.clone()), true, None),
    };
    let on_open = {
        let (slot, stop, path) = (slot.clone(), stop.clone(), req.path.clone());
        move |r: &mut VideoReader| -> Result<()> {
            let rec = Arc::new(Mutex::new(Recorder::create(&path, r.stream_info())?));
            r.record_into(rec.clone());
            r.set_interrupt(stop, stall);
            let _ = nominal.set(r.nominal_fps().unwrap_or(0.0));
            *lock(&slot) = Some(rec);
            Ok(())
        }
    };
    let opts = TrackOptions {
        realtime,
        ..TrackOptions::default()
    };
    let hooks = RunHooks {
        stop: Some(stop.clone()),
        on_open: Some(Box::new(on_open)),
        observer: Some(&mut observer),
    };
    let tracked = crate::track::track_run_with(&source, stand, &opts, hooks);
    let recorded = finish_recording(&slot);
    let user_stopped = stop.load(Ordering::SeqCst) || crate::io::stop_requested();
    let frames = live.figures().frames;
    let (summary, fps) = match tracked {
        Ok(run) => {
            let mut extra = recording_problems(&recorded);
            if matches!(req.source, TakeSource::Device(_))
                && !user_stopped
                && run.report.stopped_early.is_none()
            {
                extra.push(format!(
                    "the camera ended the stream at frame {}",
                    run.report.frames
                ));
            }
            if let Err(e) = save_trajectory(req, stand, &run) {
                extra.push(format!("trajectory not saved: {e:#}"));
            }
            let stats =
                crate::stats::run_stats(&run.samples, &req.expected).map_err(|e| format!("{e:#}"));
            let s = verdict::summarise(&run.report, &run.samples, stats, stand.field, &extra);
            (s, run.report.processing_fps)
        }
        Err(e) => {
            let mut s = verdict::failed(frames, &format!("{e:#}"));
            s.verdict.extend(recording_problems(&recorded));
            (s, 0.0)
        }
    };
    TakeOutcome {
        group: req.group,
        name: req.name.clone(),
        recorded: recorded.ok().flatten(),
        summary,
        tracked_fps: fps,
    }
}

/// Finishes the recording (the reader, which shared it, is gone by now).
fn finish_recording(slot: &Mutex<Option<SharedRecorder>>) -> Result<Option<RecordStats>> {
    let Some(shared) = lock(slot).take() else {
        return Ok(None);
    };
    let rec = Arc::try_unwrap(shared)
        .map_err(|_| anyhow!("the recording is still in use"))?
        .into_inner()
        .unwrap_or_else(|e| e.into_inner());
    rec.finish().map(Some)
}

/// What went wrong with the recording, one phrase each.
fn recording_problems(recorded: &Result<Option<RecordStats>>) -> Vec<String> {
    match recorded {
        Err(e) => vec![format!("recording: {e:#}")],
        Ok(None) => vec!["nothing was recorded".to_string()],
        Ok(Some(s)) if s.refused > 0 => vec![format!(
            "{} frames not recorded (time stamps that did not increase)",
            s.refused
        )],
        Ok(Some(_)) => Vec::new(),
    }
}

/// Writes the take's trajectory into `tracks/` with the record `process` checks, as if
/// `process` had tracked the recording itself (the same options: the default ones).
/// Never over an existing trajectory: the take's name was chosen with a stem no
/// trajectory had, so one there now is another run's.
fn save_trajectory(req: &TakeRequest, stand: &Stand, run: &crate::track::TrackedRun) -> Result<()> {
    let out = crate::app::process::track_path(&req.tracks_dir, &req.path);
    for p in [out.clone(), crate::app::track_cache::record_path(&out)] {
        if p.exists() {
            anyhow::bail!(
                "{}: already exists (another run's trajectory): left as it is",
                p.display()
            );
        }
    }
    let f = &stand.files;
    let key = crate::app::track_cache::inputs_key(
        &f.camera,
        &f.ground,
        &f.robot,
        &TrackOptions::default(),
    )?;
    let made_from = crate::app::track_cache::made_from(&req.path, &key)?;
    std::fs::create_dir_all(&req.tracks_dir)?;
    let record = crate::app::track_cache::TrackRecord {
        made_from,
        video: req.path.clone(),
        frames: run.report.frames,
        measured: run.report.measured,
        reading_problems: run.report.reading_problems(),
        trajectory: None,
        video_check: Some(crate::app::track_cache::video_check(&req.path)?),
    };
    // The console writes as it goes: the take's trajectory is in place at once.
    let set = crate::io::OutputSet::at_once();
    crate::app::track_cache::write_cached(&set, &out, &run.samples, &record)
}
