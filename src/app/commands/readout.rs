//! `omnitrack readout`: the rolling shutter's read-out time from run videos in which the
//! robot moves ([`crate::track::rolling::estimate_readout`]), printed with its standard
//! uncertainty and, with `--write`, put into camera.yaml.

use crate::app::args::{given, Outcome, StandArgs};
use crate::io::outputs::{check_outputs, OutKind};
use crate::model::stand::Stand;
use crate::track::readout::estimate_readout_of_runs;
use crate::track::rolling::{MovingRun, ReadoutEstimate};
use crate::track::{FrameSource, TrackOptions};
use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

/// `omnitrack readout`: estimate the camera's rolling-shutter read-out time.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack readout --camera camera.yaml --ground ground.yaml --robot data/robot.toml readout/there.mkv readout/back.mkv\n  omnitrack readout --camera camera.yaml --ground ground.yaml --robot data/robot.toml readout/*.mkv --json readout.json --write\n\nA rolling shutter reads row y at the frame's time stamp plus readout_s * y / (height - 1): a moving marker's square is sheared (motion along the rows) and stretched (along the columns). The marker's own detection at a place (its heading against the pixel grid, the lens) changes its shape too, the same whichever way it moves; so record, with the robot's heading unchanged, a run across the image left to right and one back right to left over the same ground (several headings may be given: each pair is used on its own). The estimate is the readout_s whose correction leaves the shapes of the frames at each place (bins of the path) closest to one another: the scatter of the corners, on the marker's plane after a fit of the square with its own position, rotation and scale (so a wrong marker size or height, or motion blur growing the square, is no read-out), about the place's mean shape. Its standard uncertainty is a jackknife that leaves out one place at a time. A small marker (cells under about 7.5 px, e.g. 960x540) is tracked twice, the second time with edge profiles reaching further into its white margin: the estimate is the mean of the two, and half their difference joins the uncertainty (the edge model's own). Runs that cross too few places both ways are refused, saying so. Record the camera's own Motion JPEG (stream-copied): an inter-frame codec's artefacts (H.264) move with the marker and bias the estimate. The estimate drops frames slower than 20 px/s and the first and last of each stretch. See docs/conventions.md, section 'Rolling shutter'."
)]
pub struct ReadoutArgs {
    /// The stand: camera, floor frame and robot files.
    #[command(flatten)]
    pub stand: StandArgs,
    /// The estimate as JSON: `readout_s`, `readout_std_s`, `edge_model_std_s`, `frames`, `paired_frames`,
    /// `paired_places`, `videos`.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Put the estimate into the --camera file: its `readout_s` line is changed (added at
    /// the end when absent) and every other byte kept, comments and fields of your own
    /// included; YAML camera files only, checked before any tracking.
    #[arg(long)]
    pub write: bool,
    /// Refuse (write nothing) when a video had reading problems (it ended early, frames
    /// did not decode, frames were dropped); without it they are warnings.
    #[arg(long)]
    pub strict: bool,
    /// Run videos in which the robot moves: for each heading, one across the image along
    /// the rows and one back over the same ground.
    #[arg(required = true)]
    pub videos: Vec<PathBuf>,
}

/// What `--json` writes.
#[derive(Debug, serde::Serialize)]
struct ReadoutJson<'a> {
    #[serde(flatten)]
    estimate: ReadoutEstimate,
    videos: &'a [PathBuf],
}

/// Estimates the read-out time and prints it (and writes it with --json / --write).
pub fn run(a: &ReadoutArgs) -> Result<Outcome> {
    let mut inputs = a.stand.inputs();
    inputs.extend(a.videos.iter().map(|v| ("video", v.as_path())));
    check_outputs(&inputs, &given(&[("--json", &a.json, OutKind::File)]))?;
    let stand = Stand::load(&a.stand.files(), crate::model::stand::Field::PAPER)?;
    if a.write {
        // Before minutes of tracking: a file --write cannot update is refused now.
        crate::model::camera::readout_file_text(&a.stand.camera)?;
    }
    let (videos, repeats) = crate::io::media::distinct_files(&a.videos)?;
    for (v, first) in &repeats {
        eprintln!(
            "omnitrack: warning: {}: the same video as {}; used once (twice would count its frames twice)",
            v.display(),
            first.display()
        );
    }
    let est = estimate_readout_of_runs(
        &mut crate::track::plane::PlaneProjector::new(&stand.camera, &stand.floor)?,
        &stand.robot,
        stand.camera.height,
        |outer| moving_runs(a, &videos, &stand, outer),
    )?;
    println!(
        "readout_s = {:.5} s +- {:.5} s (standard uncertainty{}), from {} moving frames of {} video(s), {} of them at the {} places crossed both ways",
        est.readout_s,
        est.readout_std_s,
        if est.edge_model_std_s > 0.0 {
            format!(
                ", of it {:.5} s from two analyses of the small marker's edges",
                est.edge_model_std_s
            )
        } else {
            String::new()
        },
        est.frames,
        videos.len(),
        est.paired_frames,
        est.paired_places
    );
    if est.readout_s < -2.0 * est.readout_std_s {
        eprintln!("omnitrack: warning: the estimate is negative: rows read bottom to top, or the runs barely move");
    }
    let set = crate::io::OutputSet::new();
    if let Some(j) = &a.json {
        let body = ReadoutJson {
            estimate: est,
            videos: &a.videos,
        };
        set.write(j, serde_json::to_string_pretty(&body)?.as_bytes())?;
    }
    let mut cam = stand.camera;
    if a.write {
        cam.readout_s = est.readout_s.max(0.0);
        cam.write_readout_s(&set, &a.stand.camera)?;
    }
    set.commit()?;
    if a.write {
        println!(
            "wrote readout_s = {:.5} s into {}",
            cam.readout_s,
            a.stand.camera.display()
        );
    }
    Ok(Outcome::Ok)
}

/// Tracks each video as a global shutter (with the edge profiles' outer reach `outer`,
/// see [`crate::track::readout`]) and keeps its measured frames' stamps and corners. The
/// videos' warnings are given on the first analysis (`outer` None) only.
fn moving_runs(
    a: &ReadoutArgs,
    videos: &[PathBuf],
    stand: &Stand,
    outer: Option<f64>,
) -> Result<Vec<MovingRun>> {
    let first = outer.is_none();
    if !first {
        eprintln!("the marker's cells are small: tracking the runs again with longer edge profiles outside (a second analysis of its edges)");
    }
    let opts = TrackOptions {
        progress: true,
        readout_s: Some(0.0),
        edge_outer_reach_cells: outer,
        ..TrackOptions::default()
    };
    let mut runs = Vec::with_capacity(videos.len());
    for v in videos {
        if v.is_dir() {
            bail!(
                "{}: give videos (a folder of images has no time stamps of its own)",
                v.display()
            );
        }
        let hooks = crate::track::RunHooks {
            on_open: Some(Box::new(move |r: &mut crate::io::video::VideoReader| {
                if first {
                    warn_if_inter_coded(r);
                }
                Ok(())
            })),
            ..Default::default()
        };
        let run =
            crate::track::track_run_with(&FrameSource::Video(v.clone()), stand, &opts, hooks)?;
        if run.report.fps <= 0.0 {
            bail!("{}: no frame rate known", v.display());
        }
        let problems = run.report.reading_problems();
        if !problems.is_empty() && first {
            if a.strict {
                bail!(
                    "{}: {} (--strict: nothing written)",
                    v.display(),
                    problems.join("; ")
                );
            }
            eprintln!(
                "omnitrack: warning: {}: {}; its frames are used as read",
                v.display(),
                problems.join("; ")
            );
        }
        runs.push(MovingRun {
            stamps_s: run.stamps_s,
            corners: run.corners,
            period_s: 1.0 / run.report.fps,
        });
    }
    Ok(runs)
}

/// Warns when the opened video is not Motion JPEG: an inter-frame codec (H.264 and the
/// like) codes each frame from the last, which moves a marker's edges by hundredths of a
/// pixel the way it moves and reads as a read-out (docs/accuracy.md, "Rolling shutter":
/// the H.264 row). Called on the reader the run opens (the video is opened once).
fn warn_if_inter_coded(r: &crate::io::video::VideoReader) {
    if !r.is_mjpeg() {
        eprintln!(
            "omnitrack: warning: {}: not Motion JPEG: an inter-frame codec's artefacts move with the marker and bias the read-out; record the camera's own Motion-JPEG stream (stream-copied, not re-encoded)",
            r.path().display()
        );
    }
}
