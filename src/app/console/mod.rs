//! `omnitrack serve`: the stand's console, in the browser. While the robot drives, the
//! operator sees what the tracker sees (the camera image with the marker's outline, P,
//! the heading and the field drawn on it, and the field map with the trajectory so far)
//! and the live figures; each run is a take recorded into the runs folder, tracked live,
//! judged at once (drift, path length, final orientation error, verdict) and kept into
//! runs.toml or moved to `discarded/`; Table 4 so far is updated after every kept take,
//! with the numbers `stats` gives on the same manifest.
//!
//! Parts: [`runs`] (the runs folder and its manifest), [`take`] (recording and tracking a
//! take), [`live`] (the live view and preview), [`verdict`] (a take's summary),
//! [`server`] (HTTP: the page, its assets, the API, server-sent events, the access
//! token). This module holds the console's state, shared by the server's handlers and
//! the take's thread.

pub mod bench;
pub mod live;
pub mod preview;
pub mod runs;
pub mod server;
pub mod take;
pub mod verdict;

use crate::model::stand::Stand;
use anyhow::{anyhow, bail, Result};
use live::{lock, LiveView, PreviewSettings};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use take::{RunningTake, TakeOutcome, TakeRequest, TakeSource};

/// Where takes come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// A live camera (or a lavfi source) through libavdevice.
    Device(crate::io::video::DeviceSpec),
    /// Recordings in a folder, played one per take, in name order, at their own pace.
    Replay(Vec<PathBuf>),
}

/// How the console runs.
#[derive(Debug, Clone)]
pub struct ConsoleOptions {
    /// runs.toml (created with the first kept take when missing).
    pub runs_toml: PathBuf,
    /// The frames.
    pub source: Source,
    /// The preview.
    pub preview: PreviewSettings,
    /// A camera that delivers no frame for this long ends the take (s).
    pub stall_s: f64,
}

/// Table 4 so far, as `stats` computes it on the manifest.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ResultsView {
    /// Being computed now.
    pub computing: bool,
    /// Table 4 in Markdown (`stats --out`).
    pub table4_md: Option<String>,
    /// Every run's drift (`stats --per-run`).
    pub per_run_md: Option<String>,
    /// The groups with their per-run figures (`stats --json`).
    pub report: Option<serde_json::Value>,
    /// Why there is no table (too few runs...).
    pub error: Option<String>,
    /// Runs or groups left out, and why.
    pub warnings: Vec<String>,
}

/// The state the handlers and the take share.
struct State {
    runs: runs::RunsFolder,
    recording: Option<RunningTake>,
    /// This session's finished takes, by file name.
    outcomes: BTreeMap<String, TakeOutcome>,
    /// The latest finished take.
    last: Option<String>,
    /// The live view of the current or the latest take.
    live: Option<Arc<LiveView>>,
    /// The next recording to replay.
    replay_next: usize,
    results: ResultsView,
}

/// The console.
pub struct Console {
    /// The stand.
    pub stand: Stand,
    options: ConsoleOptions,
    state: Mutex<State>,
    /// Increases whenever the state the page shows changes.
    version: AtomicU64,
    /// The stand's uncertainty over the field (the field map's background).
    pub uncertainty: Option<crate::track::field::FieldUncertainty>,
    /// OpenCV single-threaded for the console's whole life: the preview thread works in
    /// OpenCV while takes start and end, and the thread count must not change under it
    /// (each take's own guard then only counts up and down).
    _single_threaded_opencv: crate::track::SingleThreadedOpenCv,
}

/// The state as the page reads it.
#[derive(Debug, Serialize)]
pub struct StateView {
    /// See [`Console::version`].
    pub version: u64,
    /// Where takes come from.
    pub source: String,
    /// The camera's image size (px) and the field (m).
    pub image_px: (u32, u32),
    /// The field (m).
    pub field_m: (f64, f64),
    /// The groups.
    pub groups: Vec<runs::GroupView>,
    /// The take being recorded: its name and group.
    pub recording: Option<(String, u64)>,
    /// The latest finished take.
    pub last: Option<TakeOutcome>,
    /// Takes in the folder neither kept nor discarded, with their outcome when known.
    pub undecided: Vec<(runs::Undecided, Option<TakeOutcome>)>,
    /// Table 4 so far.
    pub results: ResultsView,
}

impl Console {
    /// The console of `stand` with its runs folder.
    pub fn new(stand: Stand, options: ConsoleOptions) -> Result<Arc<Console>> {
        let runs = runs::RunsFolder::open(&options.runs_toml, &stand.files)?;
        if let Source::Replay(v) = &options.source {
            if v.is_empty() {
                bail!("--replay: the folder holds no recordings (.mkv, .mp4, .avi)");
            }
        }
        let uncertainty = (stand.camera.intrinsics_cov.is_some() && stand.floor.pose_cov.is_some())
            .then(|| {
                crate::track::field::field_uncertainty(
                    &stand.camera,
                    &stand.floor,
                    &stand.robot,
                    stand.field.size_m(),
                    0.1,
                )
                .ok()
            })
            .flatten();
        let single = crate::track::SingleThreadedOpenCv::new()?;
        let c = Arc::new(Console {
            stand,
            options,
            state: Mutex::new(State {
                runs,
                recording: None,
                outcomes: BTreeMap::new(),
                last: None,
                live: None,
                replay_next: 0,
                results: ResultsView::default(),
            }),
            version: AtomicU64::new(1),
            uncertainty,
            _single_threaded_opencv: single,
        });
        c.refresh_results();
        Ok(c)
    }

    /// The state's version (see [`StateView::version`]).
    pub fn version(&self) -> u64 {
        self.version.load(Ordering::SeqCst)
    }

    fn changed(&self) {
        self.version.fetch_add(1, Ordering::SeqCst);
    }

    /// The state as the page reads it.
    pub fn view(&self) -> StateView {
        let s = lock(&self.state);
        let undecided = s
            .runs
            .undecided()
            .into_iter()
            .filter(|u| {
                s.recording
                    .as_ref()
                    .is_none_or(|r| r.request.name != u.name)
            })
            .map(|mut u| {
                let o = s.outcomes.get(&u.name).cloned();
                // Finished in this session: its group is known, it can be kept.
                if let Some(o) = &o {
                    u.group = Some(o.group);
                    u.unkeepable = None;
                }
                (u, o)
            })
            .collect();
        StateView {
            version: self.version(),
            source: match &self.options.source {
                Source::Device(d) => format!("camera {} ({})", d.path, d.format),
                Source::Replay(v) => format!("replay of {} recordings", v.len()),
            },
            image_px: (self.stand.camera.width, self.stand.camera.height),
            field_m: self.stand.field.size_m(),
            groups: s.runs.groups(),
            recording: s
                .recording
                .as_ref()
                .map(|r| (r.request.name.clone(), r.request.group)),
            last: s.last.as_ref().and_then(|n| s.outcomes.get(n).cloned()),
            undecided,
            results: s.results.clone(),
        }
    }

    /// The runs folder.
    pub fn runs_dir(&self) -> PathBuf {
        lock(&self.state).runs.dir.clone()
    }

    /// The live view of the current or the latest take.
    pub fn live(&self) -> Option<Arc<LiveView>> {
        lock(&self.state).live.clone()
    }

    /// Adds a group (trajectory angle, correction); its id.
    pub fn add_group(&self, angle_deg: f64, correction: bool) -> Result<u64> {
        let id = lock(&self.state).runs.add_group(angle_deg, correction)?;
        self.changed();
        Ok(id)
    }

    /// Starts a take in group `group`; its file name.
    pub fn start(self: &Arc<Self>, group: u64) -> Result<String> {
        let mut s = lock(&self.state);
        if let Some(r) = &s.recording {
            bail!("{} is being recorded: stop it first", r.request.name);
        }
        let g = s.runs.group(group)?.clone();
        let expected = g.expected_motion()?;
        let name = s.runs.next_take_name(group)?;
        let source = match &self.options.source {
            Source::Device(d) => TakeSource::Device(d.clone()),
            Source::Replay(v) => {
                let p = v[s.replay_next % v.len()].clone();
                s.replay_next += 1;
                TakeSource::Replay(p)
            }
        };
        let request = TakeRequest {
            group,
            path: s.runs.take_path(&name)?,
            name: name.clone(),
            source,
            expected,
            tracks_dir: s.runs.dir.join("tracks"),
            stall_s: self.options.stall_s,
        };
        let me = Arc::clone(self);
        let running = take::start(
            request,
            self.stand.clone(),
            self.options.preview,
            move |o| me.finished(o),
        )?;
        s.live = Some(running.live.clone());
        s.recording = Some(running);
        drop(s);
        self.changed();
        Ok(name)
    }

    /// A take's thread ended with `outcome`.
    fn finished(&self, outcome: TakeOutcome) {
        let mut s = lock(&self.state);
        s.recording = None;
        s.last = Some(outcome.name.clone());
        s.outcomes.insert(outcome.name.clone(), outcome);
        drop(s);
        self.changed();
    }

    /// Asks the take being recorded to stop; its name.
    pub fn stop(&self) -> Result<String> {
        let s = lock(&self.state);
        let r = s
            .recording
            .as_ref()
            .ok_or_else(|| anyhow!("no take is being recorded"))?;
        r.request_stop();
        Ok(r.request.name.clone())
    }

    /// Stops the take being recorded (if any) and waits until it has ended (Ctrl-C on
    /// the server); its name.
    pub fn stop_and_wait(&self) -> Option<String> {
        let name = self.stop().ok()?;
        while lock(&self.state).recording.is_some() {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        Some(name)
    }

    /// A take waiting for a decision (finished in this session, or undecided from an
    /// earlier one) with its group; an error for a take being recorded or already kept.
    fn waiting_take(&self, s: &State, name: &str) -> Result<runs::Undecided> {
        let shown = runs::shown(name);
        if s.recording.as_ref().is_some_and(|r| r.request.name == name) {
            bail!("{shown} is being recorded: stop it first");
        }
        s.runs.check_not_kept(name)?;
        if let Some(o) = s.outcomes.get(name) {
            return Ok(runs::Undecided {
                name: name.to_string(),
                group: Some(o.group),
                unkeepable: None,
            });
        }
        s.runs
            .undecided()
            .into_iter()
            .find(|u| u.name == name)
            .ok_or_else(|| anyhow!("{shown}: no such take waiting for a decision"))
    }

    /// Keeps a take: adds it to runs.toml and updates Table 4.
    pub fn keep(self: &Arc<Self>, name: &str) -> Result<()> {
        {
            let mut s = lock(&self.state);
            let take = self.waiting_take(&s, name)?;
            let why = take.unkeepable.as_deref();
            let group = take.group.filter(|_| why.is_none()).ok_or_else(|| {
                anyhow!(
                    "{}: not kept: {}",
                    runs::shown(name),
                    why.unwrap_or("its group is not known")
                )
            })?;
            s.runs.keep(group, name)?;
        }
        self.changed();
        self.refresh_results();
        Ok(())
    }

    /// Discards a take: moves it into `discarded/`.
    pub fn discard(&self, name: &str) -> Result<PathBuf> {
        let to = {
            let mut s = lock(&self.state);
            self.waiting_take(&s, name)?;
            let to = s.runs.discard(name)?;
            s.outcomes.remove(name);
            if s.last.as_deref() == Some(name) {
                s.last = None;
            }
            to
        };
        self.changed();
        Ok(to)
    }

    /// Recomputes Table 4 from the manifest on a thread of its own (as `stats` does:
    /// videos without an up-to-date trajectory are tracked first).
    pub fn refresh_results(self: &Arc<Self>) {
        let (manifest, tracks_dir) = {
            let mut s = lock(&self.state);
            if s.runs.manifest.groups.is_empty() {
                s.results = ResultsView {
                    error: Some("no run kept yet".into()),
                    ..ResultsView::default()
                };
                return;
            }
            s.results.computing = true;
            (s.runs.manifest.clone(), s.runs.dir.join("tracks"))
        };
        self.changed();
        let me = Arc::clone(self);
        std::thread::spawn(move || {
            let r = compute_results(&manifest, tracks_dir);
            lock(&me.state).results = r;
            me.changed();
        });
    }

    /// The SVG plot of a run of the manifest, by file name.
    pub fn run_plot(&self, name: &str) -> Result<String> {
        let traj = {
            let s = lock(&self.state);
            s.runs
                .run_trajectory(name, &s.runs.dir.join("tracks"))
                .ok_or_else(|| anyhow!("{name}: not a run of the manifest"))?
        };
        let samples = crate::model::trajectory::read_run_csv(&traj)?;
        let series = crate::report::plot::TrajectorySeries {
            label: name.to_string(),
            points: samples.iter().map(|s| (s.x_p, s.y_p, s.phi_deg)).collect(),
        };
        Ok(
            crate::report::plot::trajectory_plot(&[series], &format!("Point P: {name}"))
                .to_svg("px"),
        )
    }
}

/// Table 4 of `manifest` with its trajectories kept in `tracks_dir`, as `stats` computes
/// it with its default options.
fn compute_results(
    manifest: &crate::model::manifest::Manifest,
    tracks_dir: PathBuf,
) -> ResultsView {
    let opts = crate::app::process::ProcessOptions {
        trim: 1,
        ddof: 1,
        tracks_dir,
        force: false,
        progress: false,
        max_speed_m_s: crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S,
        strict: false,
    };
    match crate::app::process::process(manifest, &opts) {
        Ok(out) => ResultsView {
            computing: false,
            table4_md: Some(crate::report::tables::table4_markdown(&out.table4)),
            per_run_md: Some(crate::report::tables::per_run_markdown(&out.groups)),
            report: crate::app::process::report_json(&out)
                .ok()
                .and_then(|j| serde_json::from_str(&j).ok()),
            error: None,
            warnings: out.warnings,
        },
        Err(e) => ResultsView {
            computing: false,
            error: Some(format!("{e:#}")),
            ..ResultsView::default()
        },
    }
}
