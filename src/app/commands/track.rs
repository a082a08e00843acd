//! `omnitrack track`: x_p, y_p and phi of point P in every frame of a run: a video, a
//! folder of images, or a live camera.

use crate::app::args::{f64_in, given, out, DeviceArgs, Outcome, StandArgs};
use crate::io::outputs::{check_outputs, OutKind, DRAWING_FORMATS};
use crate::model::stand::{Field, Stand};
use crate::report::canvas::WriteOptions;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// `omnitrack track`: x_p, y_p, phi of the robot in every frame of a run.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack track --camera camera.yaml --ground ground.yaml --robot data/robot.toml --out run.csv run.mp4\n  omnitrack track ... --report run.json --tum run.tum --plot run.svg run.mp4\n  omnitrack track ... --fps 30 --out run.csv frames/          # a folder of images\n  omnitrack track ... --device /dev/video0 --out live.csv    # the ELP 4K camera: MJPEG 3840x2160 at 30 frames/s\n  omnitrack track ... --realtime --out run.csv run.mkv       # a recording, paced as the camera delivered it\n  omnitrack track ... --out run.csv --overlay run_overlay.mkv run.mkv   # what the tracker saw, frame by frame\n\nLive runs (--device, --realtime) append each measured row to <out>.partial as it is measured (flushed\nevery quarter second; with a read-out time, one frame later, corrected for the rolling shutter); Ctrl-C ends the run cleanly: run.csv and the report are written with the frames\nso far, and <out>.partial is removed. A second Ctrl-C aborts."
)]
pub struct TrackArgs {
    /// The stand: camera, floor frame and robot files.
    #[command(flatten)]
    pub stand: StandArgs,
    /// Output trajectory (run.csv: frame,time_s,x_p,y_p,phi_deg,residual_mm,sigma_xy_mm,sigma_phi_deg).
    #[arg(long)]
    pub out: PathBuf,
    /// Summary JSON: frames, measured, gaps, flagged jumps, residuals.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// TUM trajectory for evo (timestamp tx ty tz qx qy qz qw).
    #[arg(long)]
    pub tum: Option<PathBuf>,
    /// Plot of the trajectory with heading ticks (.svg, .png or .pdf).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The run's video with what the tracker saw drawn on every frame (.mkv: colour
    /// Motion JPEG with the frames' stamps; the marker's outline, P, the heading, P's
    /// trail, and why a frame was not measured).
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Frame rate for image folders and for videos without time stamps (a video's times
    /// come from its time stamps).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(1e-3, 1e4, "frames/s"))]
    pub fps: Option<f64>,
    /// Exit with an error, writing nothing, if reading had problems: the video ended early
    /// (truncated or corrupt), the decoder flagged damaged frames, or frames were dropped.
    #[arg(long)]
    pub strict: bool,
    /// A live camera instead of a file.
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Read a video no faster than its time stamps, as a camera would deliver it (the live
    /// path on a recording: rows appear in `<out>.partial`, Ctrl-C ends the run cleanly).
    #[arg(long, conflicts_with = "device")]
    pub realtime: bool,
    /// Stop after this many frames.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub max_frames: Option<usize>,
    /// The rolling shutter's read-out time, first row to last (s), overriding camera.yaml's
    /// `readout_s`; 0 = treat the camera as a global shutter. See `omnitrack readout`.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = f64_in(0.0, 1.0, "s"))]
    pub readout_s: Option<f64>,
    /// Video file or folder of images.
    #[arg(required_unless_present = "device", conflicts_with = "device")]
    pub input: Option<PathBuf>,
}

/// The top-level entry point of `omnitrack track`: tracks one run and writes run.csv
/// (and the report, TUM file and plot).
pub fn run(a: &TrackArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = a.stand.inputs();
    inputs.extend(a.input.as_deref().map(|p| ("input", p)));
    let live = a.device.device.is_some() || a.realtime;
    let partial = PathBuf::from(format!("{}.partial", a.out.display()));
    let mut outputs = vec![out("--out", &a.out, OutKind::File)];
    if live {
        outputs.push(out("--out (its live rows)", &partial, OutKind::File));
    }
    outputs.extend(given(&[
        ("--report", &a.report, OutKind::File),
        ("--tum", &a.tum, OutKind::File),
        ("--plot", &a.plot, OutKind::FileAs(DRAWING_FORMATS)),
        ("--overlay", &a.overlay, OutKind::FileAs(&["mkv"])),
    ]));
    check_outputs(&inputs, &outputs)?;
    if live {
        partial_is_ours(&partial)?;
    }
    let stand = Stand::load(&a.stand.files(), Field::PAPER)?;
    let source = frame_source(a)?;
    let opts = crate::track::TrackOptions {
        progress: true,
        fps: a.fps,
        max_frames: a.max_frames,
        realtime: a.realtime,
        live_csv: live.then(|| partial.clone()),
        readout_s: a.readout_s,
        ..Default::default()
    };
    if live {
        crate::io::stop_gracefully_on_signal();
        crate::io::kept_on_abort(&partial, "the live rows so far");
    }
    let set = crate::io::OutputSet::new();
    let mut overlay = a.overlay.as_ref().map(|p| {
        crate::report::overlay_video::OverlayVideo::new(&set, p, &stand, a.fps.unwrap_or(0.0))
    });
    let (samples, report) = track_with_overlay(&source, &stand, &opts, overlay.as_mut())?;
    let problems = report.reading_problems();
    if a.strict && !problems.is_empty() {
        bail!(
            "{}: {} (--strict: nothing written)",
            report.source,
            problems.join("; ")
        );
    }
    write_track_outputs(
        &set,
        a,
        &source,
        &samples,
        &report,
        stand.robot.marker_height_m,
    )?;
    let overlay_frames = overlay.map(|o| o.finish()).transpose()?;
    set.commit()?;
    if let Some(n) = overlay_frames {
        println!("overlay: {n} frames");
    }
    if live {
        // The live rows are in run.csv now, renamed into place with the other outputs.
        let _ = std::fs::remove_file(&partial);
    }
    print_track_summary(&report);
    println!("wrote {}", a.out.display());
    Ok(Outcome::Ok)
}

/// The live rows' file is replaced only when it is one omnitrack wrote and it holds no
/// rows: an earlier live run's file (a run CSV: its first line the header) with rows is
/// the only record of a run that was stopped (a second Ctrl-C says it left it in place),
/// and is kept.
fn partial_is_ours(partial: &Path) -> Result<()> {
    if !partial.exists() {
        return Ok(());
    }
    let bytes = std::fs::read(partial).unwrap_or_default();
    let mut lines = bytes
        .split(|c| *c == b'\n')
        .filter(|l| !l.iter().all(u8::is_ascii_whitespace));
    if lines.next() != Some(crate::model::trajectory::RUN_CSV_HEADER.as_bytes()) {
        bail!(
            "--out: its live rows go to {}, which exists and is not an earlier live run's rows; move it away",
            partial.display()
        );
    }
    let rows = lines.count();
    if rows > 0 {
        bail!(
            "--out: its live rows go to {}, which holds the {rows} rows of an earlier live run that was stopped (its only record); move it away or give another --out",
            partial.display()
        );
    }
    Ok(())
}

/// Tracks the run, drawing every frame into `overlay` when given.
fn track_with_overlay(
    source: &crate::track::FrameSource,
    stand: &Stand,
    opts: &crate::track::TrackOptions,
    overlay: Option<&mut crate::report::overlay_video::OverlayVideo<'_>>,
) -> Result<(
    Vec<crate::model::trajectory::PoseSample>,
    crate::track::TrackReport,
)> {
    let mut hooks = crate::track::RunHooks::default();
    if let Some(o) = overlay {
        let cell = o.nominal_fps_cell();
        hooks.on_open = Some(Box::new(move |r: &mut crate::io::video::VideoReader| {
            let _ = cell.set(r.nominal_fps().unwrap_or(0.0));
            Ok(())
        }));
        hooks.observer = Some(o);
    }
    let run = crate::track::track_run_with(source, stand, opts, hooks)?;
    Ok((run.samples, run.report))
}

/// The frames to track: a device, a folder of images (with --fps) or a video.
fn frame_source(a: &TrackArgs) -> Result<crate::track::FrameSource> {
    Ok(match (a.device.spec(), &a.input) {
        (Some(d), _) => crate::track::FrameSource::Device(d),
        (None, Some(p)) if p.is_dir() => {
            let items = crate::io::media::collect_inputs(std::slice::from_ref(p))?;
            let imgs: Vec<PathBuf> = items
                .into_iter()
                .filter_map(|i| match i {
                    crate::io::media::Input::Image(p) => Some(p),
                    crate::io::media::Input::Video(_) => None,
                })
                .collect();
            if imgs.is_empty() {
                bail!("{}: folder holds no images", p.display());
            }
            let fps = a.fps.ok_or_else(|| {
                anyhow::anyhow!("{}: give --fps for a folder of images", p.display())
            })?;
            crate::track::FrameSource::Images(imgs, fps)
        }
        (None, Some(p)) => crate::track::FrameSource::Video(p.clone()),
        (None, None) => bail!("give a video, a folder of images, or --device"),
    })
}

/// Writes run.csv and the optional report, TUM file and plot of a tracked run into the
/// output set.
fn write_track_outputs(
    set: &crate::io::OutputSet,
    a: &TrackArgs,
    source: &crate::track::FrameSource,
    samples: &[crate::model::trajectory::PoseSample],
    report: &crate::track::TrackReport,
    marker_height_m: f64,
) -> Result<()> {
    crate::model::trajectory::write_run_csv(set, &a.out, samples)?;
    if let Some(r) = &a.report {
        set.write(r, serde_json::to_string_pretty(report)?.as_bytes())?;
    }
    if let Some(t) = &a.tum {
        crate::model::trajectory::write_tum(set, t, samples, marker_height_m)?;
    }
    if let Some(p) = &a.plot {
        let series = crate::report::plot::TrajectorySeries {
            label: source.name(),
            points: samples.iter().map(|s| (s.x_p, s.y_p, s.phi_deg)).collect(),
        };
        crate::report::plot::trajectory_plot(&[series], &format!("Point P: {}", source.name()))
            .write(set, p, &WriteOptions::screen(2.0))?;
    }
    Ok(())
}

/// The one-line summary of a tracked run, and a warning for each kind of frame lost.
fn print_track_summary(report: &crate::track::TrackReport) {
    println!(
        "tracked {}: {} of {} frames measured, {} gaps, {} flagged jumps, mean residual {:.2} mm, {:.0} frames/s",
        report.source,
        report.measured,
        report.frames,
        report.gaps.len(),
        report.flagged_jumps.len(),
        report.mean_residual_mm,
        report.processing_fps
    );
    if let Some(s) = &report.stopped_early {
        eprintln!("omnitrack: warning: {}: {s}", report.source);
    }
    if report.readout_s > 0.0 {
        println!(
            "rolling shutter: readout_s {:.5} s, {} of {} measured frames corrected (time_s = the marker's read-out)",
            report.readout_s, report.rolling_shutter_corrected, report.measured
        );
    }
    if report.dropped_frames > 0 {
        let first = report.time_gaps.first().copied().unwrap_or([0.0, 0.0]);
        eprintln!(
            "omnitrack: warning: {}: {} frames dropped in {} time gaps of the stream's time stamps (the first from {:.3} s to {:.3} s)",
            report.source,
            report.dropped_frames,
            report.time_gaps.len(),
            first[0],
            first[1]
        );
    }
    if report.decode_errors > 0 || !report.damaged_frames.is_empty() {
        eprintln!(
            "omnitrack: warning: {}: {} decoding errors; {} frames damaged and not measured",
            report.source,
            report.decode_errors,
            report.damaged_frames.len()
        );
    }
    if report.untrusted_frames > 0 {
        eprintln!(
            "omnitrack: warning: {}: in {} frames the marker was seen but not measured: its edges could not be trusted (motion blur wider than the marker's border cell, or the marker partly hidden or cut by the image border)",
            report.source, report.untrusted_frames
        );
    }
    if let Some(n) = report
        .corner_noise
        .filter(|n| n.inconsistent_frames > 1 && 100 * n.inconsistent_frames > n.frames)
    {
        eprintln!(
            "omnitrack: warning: {}: {} of {} measured frames fit the marker's square worse than the run's corner noise explains (motion blur wider than a cell, which the blur check cannot see in cells under about 7.5 px; an edge partly hidden): their sigmas are scaled up by how much (run.csv)",
            report.source, n.inconsistent_frames, n.frames
        );
    }
}
