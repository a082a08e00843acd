//! `omnitrack bench calib`: `omnitrack calibrate` against bench/calib_baseline.py on the
//! same rendered 4K ChArUco images (PNG, and the same views as JPEG), alternately, best of
//! [`CALIB_RUNS`] each; the focal length of each against the rendered truth.

use crate::app::bench::timing::{json_line, run_timed_alternately};
use crate::app::bench::{BenchOptions, CALIB_RUNS};
use crate::model::targets::board::Board;
use crate::sim::render::RayMap;
use crate::sim::stand::{render_board_view, StandConfig};
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The calibration benchmark, writing through `set` (at once: it reads back what it
/// writes); returns the printed report.
pub fn bench_calib(o: &BenchOptions, set: &crate::io::OutputSet) -> Result<String> {
    let stand = StandConfig::default().at_resolution(o.resolution.0, o.resolution.1);
    let board_file = o.out.join("board.toml");
    set.write(
        &board_file,
        crate::sim::dataset::DEFAULT_BOARD_TOML.as_bytes(),
    )?;
    let board = Board::load(&board_file)?;
    let poses = stand.calibration_poses(board.spec.size_m(), o.count, 2024);
    let pose_values: Vec<Vec<f64>> = poses
        .iter()
        .map(|p| p.to_homogeneous().as_slice().to_vec())
        .collect();
    let key = super::run_video::render_key(&stand, &(&board.spec, &pose_values))?;
    let dir = o.out.join(format!("calib_{key}"));
    let images: Vec<PathBuf> = (0..o.count)
        .map(|k| dir.join(format!("view_{k:02}.png")))
        .collect();
    if images.iter().any(|p| !p.exists()) {
        eprintln!(
            "rendering {} board images at {}x{} ...",
            o.count, o.resolution.0, o.resolution.1
        );
        let map = RayMap::new(&stand.camera())?;
        for (k, (p, pose)) in images.iter().zip(&poses).enumerate() {
            let img = render_board_view(&stand, &map, &board.layout, pose, 500 + k as u64)?;
            crate::io::media::write_image(set, p, &img, 95)?;
        }
    }
    // The same views as a camera writes photos: JPEG, quality 95.
    let jpegs: Vec<PathBuf> = images
        .iter()
        .map(|p| {
            o.out
                .join(format!("calib-jpeg_{key}"))
                .join(p.with_extension("jpg").file_name().unwrap())
        })
        .collect();
    for (png, jpg) in images.iter().zip(&jpegs) {
        if !jpg.exists() {
            let img = crate::io::media::read_image(png)?;
            crate::io::media::write_image(set, jpg, &img, 95)?;
        }
    }
    let truth = stand.camera();
    let mut s = calib_table(o, &board_file, &images, &truth, "PNG")?;
    s.push('\n');
    s += &calib_table(o, &board_file, &jpegs, &truth, "JPEG (quality 95)")?;
    set.write(&o.out.join("bench-calib.md"), s.as_bytes())?;
    Ok(s)
}

/// Calibrates from `images` with omnitrack and with the Python script; the report's
/// table for these images (`format` names their file format).
fn calib_table(
    o: &BenchOptions,
    board_file: &Path,
    images: &[PathBuf],
    truth: &crate::model::camera::Camera,
    format: &str,
) -> Result<String> {
    let cam_out = o.out.join("camera.yaml");
    let mut ours = Command::new(&o.omnitrack);
    ours.arg("calibrate")
        .arg("--board")
        .arg(board_file)
        .arg("--out")
        .arg(&cam_out)
        .arg("--report")
        .arg(o.out.join("report.json"))
        .args(images);
    let mut python = Command::new(&o.python);
    python
        .arg(o.scripts.join("calib_baseline.py"))
        .arg("--board")
        .arg(board_file)
        .args(images);
    let ((ours_s, _), (py_s, py_out)) = run_timed_alternately(
        (&mut ours, "omnitrack calibrate"),
        (&mut python, "bench/calib_baseline.py"),
        CALIB_RUNS,
    )?;
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.out.join("report.json"))?)?;
    let ours_cam = crate::model::camera::Camera::load(&cam_out)?;
    let py = json_line(&py_out, "calib_baseline.py")?;
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let mut s = String::new();
    use std::fmt::Write;
    writeln!(
        s,
        "calibration of {} rendered {}x{} ChArUco images, {format} (2 cores, best of {CALIB_RUNS} runs each, alternating)",
        images.len(),
        o.resolution.0,
        o.resolution.1
    )?;
    writeln!(
        s,
        "| pipeline | wall time [s] | views used | RMS [px] | fx error [%] | held-out [px] |"
    )?;
    writeln!(s, "|---|---:|---:|---:|---:|---:|")?;
    writeln!(
        s,
        "| omnitrack calibrate | {ours_s:.2} | {} | {:.3} | {:+.3} | {:.3} |",
        report["views_used"],
        f(&report, "rms_px"),
        100.0 * (ours_cam.fx / truth.fx - 1.0),
        f(&report, "holdout_rms_px")
    )?;
    writeln!(
        s,
        "| Python opencv-contrib-python {} | {py_s:.2} | {} | {:.3} | {:+.3} | - |",
        py["opencv"].as_str().unwrap_or("?"),
        py["views_used"],
        f(&py, "rms_px"),
        100.0 * (f(&py, "fx") / truth.fx - 1.0)
    )?;
    // Like with like: the RMS columns are over different view sets (omnitrack drops
    // outlier views, the script keeps all), so the comparison both can be scored on is
    // the focal length against the rendered truth.
    writeln!(
        s,
        "speed-up: {:.2}x (target >= 2x); |fx error| omnitrack {:.3} %, Python {:.3} % (RMS columns are over each pipeline's own views)",
        py_s / ours_s,
        100.0 * (ours_cam.fx / truth.fx - 1.0).abs(),
        100.0 * (f(&py, "fx") / truth.fx - 1.0).abs()
    )?;
    Ok(s)
}
