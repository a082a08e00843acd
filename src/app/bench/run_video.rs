//! The tracking benchmark's run video: the true poses of a simulated run, rendered as the
//! UVC camera records it (Motion JPEG in Matroska) and re-encoded as H.264.

use crate::model::stand::Stand;
use crate::sim::render::RayMap;
use crate::sim::stand::StandConfig;
use crate::stats::compare::TimedPose;
use anyhow::{bail, Context, Result};
use std::path::Path;
use std::process::Command;

/// Re-encodes the UVC camera's recording as H.264 (x264 CRF 18, as a lab would to save
/// disk), in MP4.
pub fn to_h264(set: &crate::io::OutputSet, video: &Path, out: &Path) -> Result<()> {
    ffmpeg_into(
        set,
        &[],
        video,
        &[
            "-c:v", "libx264", "-crf", "18", "-preset", "veryfast", "-pix_fmt", "yuv420p", "-f",
            "mp4",
        ],
        out,
    )
}

/// Re-encodes the Motion-JPEG `video` as lighter Motion JPEG (FFmpeg's encoder at quality
/// scale 3, 4:2:2 kept) into `out`: smoother frames of about a third of the bytes.
pub fn to_light_mjpeg(set: &crate::io::OutputSet, video: &Path, out: &Path) -> Result<()> {
    ffmpeg_into(
        set,
        &[],
        video,
        &[
            "-c:v", "mjpeg", "-q:v", "3", "-pix_fmt", "yuvj422p", "-f", "matroska",
        ],
        out,
    )
}

/// Runs the ffmpeg command line on `input` (`before` its -i, `after` it) into `out`,
/// written through the output set; its error output in the message when it fails.
pub fn ffmpeg_into(
    set: &crate::io::OutputSet,
    before: &[&str],
    input: &Path,
    after: &[&str],
    out: &Path,
) -> Result<()> {
    let tmp = set.temp_file(out)?;
    let r = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(before)
        .arg("-i")
        .arg(input)
        .args(after)
        .arg(tmp.path())
        .output()
        .context("cannot run ffmpeg")?;
    if !r.status.success() {
        bail!(
            "ffmpeg could not write {} from {}: {}",
            out.display(),
            input.display(),
            String::from_utf8_lossy(&r.stderr).trim()
        );
    }
    tmp.commit()
}

/// The benchmark's run: the first uncorrected run of the 90 deg ride type.
fn benchmark_run() -> Result<crate::sim::vehicle::RunTruth> {
    let ride = &crate::sim::vehicle::paper_ride_types()[3];
    let specs = crate::sim::vehicle::group_run_specs(
        ride,
        false,
        1,
        4,
        &crate::sim::vehicle::GroupOptions::default(),
    );
    crate::sim::vehicle::simulate_run_path(
        &crate::sim::vehicle::VehicleParams::default(),
        &specs[0],
    )
}

/// The renderer's revision, part of every benchmark render's cache key
/// ([`render_key`]): raised whenever the simulator renders the same stand and path into
/// other pixels (2: the motion blur along the integrated path instead of a line between
/// the frames' poses).
pub const RENDER_REVISION: u32 = 2;

/// The cache key of a benchmark render (the first 12 hex digits of a SHA-256): of
/// [`RENDER_REVISION`], the stand (camera, lens, colour chain...) and what is rendered
/// (`what`: the path's poses, the board views' poses), so that a file rendered by an
/// earlier simulator or for another stand is never taken for this one. Renders are named
/// with it, and a stale one is simply not found.
pub fn render_key(stand: &StandConfig, what: &impl serde::Serialize) -> Result<String> {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(RENDER_REVISION.to_le_bytes());
    h.update(serde_json::to_vec(stand)?);
    h.update(serde_json::to_vec(what)?);
    Ok(format!("{:x}", h.finalize())[..12].to_string())
}

/// Where the benchmark's run video of `count` frames at `resolution` rendered from `path`
/// on `stand` lives in `out`: named by its [`render_key`].
pub fn run_video_path(
    out: &Path,
    resolution: (u32, u32),
    count: usize,
    stand: &StandConfig,
    path: &[crate::sim::vehicle::TruePose],
) -> Result<std::path::PathBuf> {
    Ok(out.join(format!(
        "run_{}x{}_{count}_{}.uvc.mkv",
        resolution.0,
        resolution.1,
        render_key(stand, &path)?
    )))
}

/// The true poses of the benchmark's run at its first `count` frames, frame k at k / 30 s
/// (the last pose repeated past the run's end): the first uncorrected run of the 90 deg
/// ride type.
pub fn true_run_poses(count: usize) -> Result<Vec<TimedPose>> {
    let poses = benchmark_run()?.frames;
    Ok((0..count)
        .map(|k| {
            let p = &poses[k.min(poses.len() - 1)];
            TimedPose {
                time_s: k as f64 / 30.0,
                x_p: p.x_p,
                y_p: p.y_p,
                phi_deg: p.phi_deg,
            }
        })
        .collect())
}

/// The integrated path of the benchmark's run (a pose per integration step) over its
/// first `count` frames, standing at its last pose past the run's end: what its video
/// is rendered from, so that the motion blur follows the robot's actual motion and the
/// pose at frame k's time is [`true_run_poses`]'s.
pub fn true_run_path(count: usize) -> Result<Vec<crate::sim::vehicle::TruePose>> {
    let mut path = benchmark_run()?.path;
    let end_s = count.saturating_sub(1) as f64 / 30.0;
    let last = *path.last().context("the benchmark's run has no pose")?;
    if last.time_s < end_s + 1.0 {
        path.push(crate::sim::vehicle::TruePose {
            time_s: end_s + 1.0,
            ..last
        });
    }
    Ok(path)
}

/// Renders the frames of `truth` (their times) of the robot following `path` (its
/// integrated path, [`true_run_path`]) on the stand's floor (the true stand's camera
/// and robot) as the UVC camera records it: its colour chain (the simulator's
/// [`crate::sim::isp`]), Motion JPEG 4:2:2 at quality 89 in Matroska, frame k stamped at
/// k / 30 s (on the 1 ms grid).
pub fn render_run_video(
    set: &crate::io::OutputSet,
    stand: &StandConfig,
    true_stand: &Stand,
    (truth, path): (&[TimedPose], &[crate::sim::vehicle::TruePose]),
    video: &Path,
) -> Result<()> {
    let (camera, robot) = (&true_stand.camera, &true_stand.robot);
    let map = std::sync::Arc::new(RayMap::new(camera)?);
    let mut rr = crate::sim::run_video::RunRenderer::new(
        camera,
        map,
        stand.floor_to_camera(),
        vec![stand.floor()],
        robot,
        &crate::sim::run_video::RobotLook::default(),
        &stand.sensor,
        stand.samples,
    )?;
    let settings = crate::sim::uvc::CameraSettings::uvc(crate::sim::uvc::Recording::MkvMjpeg);
    let size = (camera.width as usize, camera.height as usize);
    let mut isp = crate::sim::isp::Isp::new(
        &settings.isp.unwrap_or_default(),
        &stand.sensor,
        size.0,
        size.1,
        rr.gain(),
    )?;
    let mut vw = crate::sim::uvc::MkvWriter::create(
        set,
        video,
        size,
        30.0,
        settings.jpeg_quality,
        false,
        None,
    )?;
    for (k, p) in truth.iter().enumerate() {
        rr.render_at(path, p.time_s, &[])?;
        let ms = (1000.0 * p.time_s).round() as i64;
        vw.write_frame(isp.process(rr.blurred(), p.time_s, k as u64)?, ms)?;
    }
    vw.finish()?;
    Ok(())
}
