//! `omnitrack demo`: the whole pipeline on a simulated stand, as a user would run it,
//! with every result compared against the exact ground truth.
//!
//! Stages: simulate -> calibrate -> ground -> check -> track every run -> statistics,
//! then the measured Table 4 beside the ground-truth Table 4 (computed by the same
//! statistics from the true trajectories), so the only difference is the measurement.

use crate::app::process::{process, write_outputs, ProcessOptions, ProcessOutput, RunData};
use crate::calib::{self, CalibOptions};
use crate::io::OutputSet;
use crate::model::camera::Camera;
use crate::model::floor_frame::FloorFrame;
use crate::model::manifest::load_manifest;
use crate::model::targets::board::BoardSpec;
use crate::model::targets::sheet::SheetSpec;
use crate::model::trajectory::{wrap_deg, PoseSample};
use crate::report::tables;
use crate::sim::dataset::{simulate, start_dataset_dir, SimConfig, TrueSheetImage};
use crate::stats::compare::{same_frames, TrajectoryErrors};
use crate::stats::table4::{compare_table4, paper_table4, Table4};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of the demo.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Output folder (dataset and results).
    pub out: PathBuf,
    /// The paper-scale 4K dataset instead of the reduced one.
    pub full: bool,
    /// Seed.
    pub seed: u64,
    /// Re-simulate even when the dataset in `out` matches the settings.
    pub fresh: bool,
    /// Progress bars.
    pub progress: bool,
    /// Simulation settings instead of the demo's (`--calib-views`; tests use smaller
    /// ones).
    pub config: Option<SimConfig>,
}

/// What the demo measured, beside the truth.
pub struct DemoResult {
    /// Table 4 from the vision pipeline.
    pub measured: Table4,
    /// Table 4 from the true trajectories.
    pub truth: Table4,
    /// Accuracy figures of every stage.
    pub accuracy: DemoAccuracy,
    /// The summary (Markdown), also in `out/results/summary.md`.
    pub summary: String,
}

/// Accuracy of the demo's measurements against the truth.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DemoAccuracy {
    /// Relative focal length error (fx, fy), percent.
    pub focal_err_pct: [f64; 2],
    /// Principal point error (px).
    pub principal_err_px: [f64; 2],
    /// Camera centre error of the floor frame (mm).
    pub camera_centre_err_mm: f64,
    /// Camera centre error of the floor frame from the reference image alone (mm), in
    /// the same run, when plane images were used (None without them).
    pub camera_centre_err_reference_only_mm: Option<f64>,
    /// Plane images fitted with the reference (plane/ of the dataset).
    pub plane_images: usize,
    /// Largest sheet-marker position error against the truth (mm); None (null) when no
    /// checked marker had a true pose to compare with.
    pub sheet_marker_err_max_mm: Option<f64>,
    /// Largest sheet-marker yaw error against the truth (deg); None as above.
    pub sheet_marker_yaw_err_max_deg: Option<f64>,
    /// Largest error of a whole sheet's placement, fitted to its markers' centres,
    /// against the truth: the position of the centroid of its marker centres (mm); None
    /// when no checked image had a placement and a truth.
    pub sheet_placement_err_max_mm: Option<f64>,
    /// Largest yaw error of a whole sheet's placement against the truth (deg); None as
    /// above.
    pub sheet_placement_yaw_err_max_deg: Option<f64>,
    /// RMS position error of P over all tracked frames with a true pose (mm); None
    /// (null) when no frame was compared.
    pub track_pos_rms_mm: Option<f64>,
    /// RMS heading error over the same frames (deg, wrapped into (-180, 180]); None as
    /// above.
    pub track_phi_rms_deg: Option<f64>,
    /// Tracked frames compared with the truth / frames of all true runs.
    pub frames_measured: [usize; 2],
    /// RMS over the compared frames of the tracker's own standard error of P (run.csv's
    /// `sigma_xy_mm`: the corners' noise in that frame; the stand's calibration and floor
    /// frame add the uncertainty map's figure to it); None without such frames.
    pub track_sigma_xy_rms_mm: Option<f64>,
    /// The same for phi (run.csv's `sigma_phi_deg`, deg).
    pub track_sigma_phi_rms_deg: Option<f64>,
}

/// A figure for the log: `v` with `decimals` decimals, "n/a" when there is none.
fn fmt_opt(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => "n/a".into(),
    }
}

/// The demo's log: each stage line, stamped with the time since the start, is printed
/// and kept for the summary.
struct Log {
    /// When the demo started.
    start: Instant,
    /// The lines so far.
    text: String,
}

impl Log {
    /// An empty log starting now.
    fn new() -> Log {
        Log {
            start: Instant::now(),
            text: String::new(),
        }
    }

    /// Prints and keeps one stage line.
    fn stage(&mut self, what: &str) {
        let line = format!("[{:>6.1} s] {what}", self.start.elapsed().as_secs_f64());
        println!("{line}");
        self.text.push_str(&line);
        self.text.push('\n');
    }
}

/// The images in `dir`, read as grey, with their paths.
fn read_images(dir: &Path) -> Result<Vec<(String, opencv::core::Mat)>> {
    let mut v = Vec::new();
    for i in crate::io::media::collect_inputs(&[dir.to_path_buf()])? {
        if let crate::io::media::Input::Image(p) = i {
            v.push((p.display().to_string(), crate::io::media::read_gray(&p)?));
        }
    }
    Ok(v)
}

/// Runs the demo, writing through `set` (at once: each stage reads what the one before
/// wrote).
pub fn run_demo(o: &DemoOptions, set: &OutputSet) -> Result<DemoResult> {
    let mut log = Log::new();
    let cfg = demo_config(o);
    let dir = &o.out;
    let results = dir.join("results");
    ensure_dataset(o, set, &cfg, &mut log)?;
    let truth_cam = Camera::load(&dir.join("truth/camera.yaml"))?;
    let truth_ground = FloorFrame::load(&dir.join("truth/ground.yaml"))?;
    let (camera, focal_err_pct, principal_err_px) = calibrate(o, set, &truth_cam, &mut log)?;
    let sheet = SheetSpec::load(&dir.join("sheet.toml"))?;
    let found = find_ground(set, dir, &camera, &sheet, &truth_ground, &mut log)?;
    let ground = found.ground;
    let sheet_err = check(set, &cfg, dir, &camera, &ground, &sheet, &mut log)?;
    let (measured, truth) = track_and_process(o, set)?;
    let te = tracking_errors(&measured, &truth);
    let acc = DemoAccuracy {
        focal_err_pct,
        principal_err_px,
        camera_centre_err_mm: found.camera_centre_err_mm,
        camera_centre_err_reference_only_mm: found.reference_only_err_mm,
        plane_images: found.plane_images,
        sheet_marker_err_max_mm: sheet_err.marker_m.map(|e| e * 1000.0),
        sheet_marker_yaw_err_max_deg: sheet_err.marker_deg,
        sheet_placement_err_max_mm: sheet_err.placement_m.map(|e| e * 1000.0),
        sheet_placement_yaw_err_max_deg: sheet_err.placement_deg,
        track_pos_rms_mm: te.pos_rms_mm,
        track_phi_rms_deg: te.phi_rms_deg,
        frames_measured: te.frames,
        track_sigma_xy_rms_mm: te.sigma_xy_rms_mm,
        track_sigma_phi_rms_deg: te.sigma_phi_rms_deg,
    };
    log.stage(&format!(
        "track: {} runs ({} tracked now), {} of {} frames measured; P error {} mm RMS (the frames' own sigma {} mm RMS), phi error {} deg RMS (own sigma {} deg) against the truth",
        measured.runs.iter().map(|g| g.len()).sum::<usize>(),
        measured.tracked,
        te.frames[0],
        te.frames[1],
        fmt_opt(acc.track_pos_rms_mm, 2),
        fmt_opt(acc.track_sigma_xy_rms_mm, 2),
        fmt_opt(acc.track_phi_rms_deg, 3),
        fmt_opt(acc.track_sigma_phi_rms_deg, 3)
    ));
    for w in measured.warnings.iter().chain(&truth.warnings) {
        log.stage(&format!("warning: {w}"));
    }
    set.write(
        &results.join("accuracy.json"),
        serde_json::to_string_pretty(&acc)?.as_bytes(),
    )?;
    let s = summary_markdown(&log.text, &measured, &truth, &results)?;
    set.write(&results.join("summary.md"), s.as_bytes())
        .context("summary")?;
    Ok(DemoResult {
        measured: measured.table4,
        truth: truth.table4,
        accuracy: acc,
        summary: s,
    })
}

/// The simulation settings of the demo: the options' own, else the paper-scale or the
/// reduced dataset; seeded with the options' seed.
fn demo_config(o: &DemoOptions) -> SimConfig {
    let mut cfg = match (&o.config, o.full) {
        (Some(c), _) => c.clone(),
        (None, true) => SimConfig::default(),
        (None, false) => SimConfig::demo(),
    };
    cfg.seed = o.seed;
    cfg
}

/// Simulates the dataset into the output folder, unless the one there was simulated
/// with the same settings (and `--fresh` is not given).
fn ensure_dataset(o: &DemoOptions, set: &OutputSet, cfg: &SimConfig, log: &mut Log) -> Result<()> {
    let dir = &o.out;
    let wanted = toml::to_string_pretty(cfg)?;
    let have = std::fs::read_to_string(dir.join("sim.toml")).ok();
    if !o.fresh
        && have.as_deref() == Some(wanted.as_str())
        && dir.join("truth/runs.toml").exists()
        && dir.join("runs.toml").exists()
    {
        log.stage(&format!(
            "reusing the simulated dataset in {} (--fresh to re-simulate)",
            dir.display()
        ));
    } else {
        log.stage(&format!(
            "simulating the stand at {}x{}: {} calibration views, {} sheet placements, {} runs per group ...",
            cfg.resolution.0, cfg.resolution.1, cfg.calib_views, cfg.sheet_placements, cfg.runs_per_group
        ));
        // An earlier dataset there goes, with the demo's results from it: a smaller dataset
        // written over it would leave its extra board views in calib/ to be calibrated.
        start_dataset_dir(set, dir, true)?;
        let s = simulate(set, cfg, dir, o.progress)?;
        log.stage(&format!("simulated {} runs, {} frames", s.runs, s.frames));
    }
    Ok(())
}

/// Stage 1: calibrates the camera from calib/ (writes camera.yaml and
/// results/calibration.json); returns it with its focal length error (fx, fy, percent)
/// and principal point error (px) against `truth`.
fn calibrate(
    o: &DemoOptions,
    set: &OutputSet,
    truth: &Camera,
    log: &mut Log,
) -> Result<(Camera, [f64; 2], [f64; 2])> {
    let dir = &o.out;
    let board = BoardSpec::load(&dir.join("board.toml"))?;
    let copts = CalibOptions {
        progress: o.progress,
        ..CalibOptions::default()
    };
    let cal = calib::calibrate_inputs(&board, &[dir.join("calib")], &copts)?;
    cal.camera.save(set, &dir.join("camera.yaml"))?;
    cal.report
        .save(set, &dir.join("results").join("calibration.json"))?;
    let c = &cal.camera;
    let fe = [
        100.0 * (c.fx / truth.fx - 1.0),
        100.0 * (c.fy / truth.fy - 1.0),
    ];
    let pe = [c.cx - truth.cx, c.cy - truth.cy];
    log.stage(&format!(
        "calibrate: {} views, RMS {:.3} px, held-out {} px; fx {:+.3} %, fy {:+.3} %, cx {:+.2} px, cy {:+.2} px against the truth",
        cal.report.views_used,
        cal.report.rms_px,
        fmt_opt(cal.report.holdout_rms_px, 3),
        fe[0],
        fe[1],
        pe[0],
        pe[1]
    ));
    Ok((cal.camera, fe, pe))
}

/// The floor frame the demo found, and its camera centre errors against the truth.
struct FoundGround {
    ground: FloorFrame,
    camera_centre_err_mm: f64,
    reference_only_err_mm: Option<f64>,
    plane_images: usize,
}

/// Stage 2: the floor frame from the sheet image in ground/ and the plane images in
/// plane/ (`ground --plane`; writes ground.yaml), with the reference image's own floor
/// frame beside it; camera centre errors against the truth (mm).
fn find_ground(
    set: &OutputSet,
    dir: &Path,
    camera: &Camera,
    sheet: &SheetSpec,
    truth: &FloorFrame,
    log: &mut Log,
) -> Result<FoundGround> {
    let ground_imgs = read_images(&dir.join("ground"))?;
    let plane_dir = dir.join("plane");
    let plane_imgs = if plane_dir.is_dir() {
        read_images(&plane_dir)?
    } else {
        Vec::new()
    };
    // Detected once: the reference's corners serve both fits.
    use crate::calib::floor_frame::{detect_sheet_points, floor_frame_from_points};
    let mut det = crate::calib::floor_frame::sheet_detector(sheet, camera)?;
    let reference = detect_sheet_points(sheet, &mut det, &ground_imgs)?;
    let planes = detect_sheet_points(sheet, &mut det, &plane_imgs)?;
    let ground = floor_frame_from_points(camera, &reference, &planes)?.ground;
    ground.save(set, &dir.join("ground.yaml"))?;
    let err_mm = |g: &FloorFrame| (g.camera_centre_m() - truth.camera_centre_m()).norm() * 1000.0;
    let cc_err = err_mm(&ground);
    let reference_only = if plane_imgs.is_empty() {
        None
    } else {
        Some(err_mm(
            &floor_frame_from_points(camera, &reference, &[])?.ground,
        ))
    };
    log.stage(&format!(
        "ground: {} plane image(s), reprojection {:.3} px, camera {:.3} m above the floor (true {:.3}), centre off by {:.2} mm{}",
        plane_imgs.len(),
        ground.reprojection_px,
        ground.camera_centre_m().z,
        truth.camera_centre_m().z,
        cc_err,
        reference_only
            .map(|e| format!(" (reference image alone: {e:.2} mm)"))
            .unwrap_or_default()
    ));
    Ok(FoundGround {
        ground,
        camera_centre_err_mm: cc_err,
        reference_only_err_mm: reference_only,
        plane_images: plane_imgs.len(),
    })
}

/// Stage 3: the accuracy check on the sheet images in check/ (writes
/// results/check.json and results/field_map.svg); returns the largest errors against the
/// true sheet placements.
fn check(
    set: &OutputSet,
    cfg: &SimConfig,
    dir: &Path,
    camera: &Camera,
    ground: &FloorFrame,
    sheet: &SheetSpec,
    log: &mut Log,
) -> Result<SheetErrors> {
    let results = dir.join("results");
    let check_imgs = read_images(&dir.join("check"))?;
    let report = crate::check::check_images(camera, Some(ground), sheet, &check_imgs, 0.002, 0.1)?;
    set.write(
        &results.join("check.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    crate::report::plot::field_map(&report, sheet, cfg.stand.field_m).write(
        set,
        &results.join("field_map.svg"),
        &crate::report::canvas::WriteOptions::screen(2.0),
    )?;
    let truth_sheets: Vec<TrueSheetImage> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth/sheets.json"))?)?;
    let errs = sheet_errors(&report, sheet, &truth_sheets);
    let e = &report.overall.errors;
    log.stage(&format!(
        "check: {} placements, position error max {:.2} mm (rms {:.2}), orientation max {:.3} deg (rms {:.3}): {} at 2 mm / 0.1 deg; markers vs truth: {} mm, {} deg; whole sheets (fitted to their 6 markers) vs truth: {} mm, {} deg",
        report.overall.images_measured,
        e.pos_err_max_m * 1000.0,
        e.pos_err_rms_m * 1000.0,
        e.ang_err_max_deg,
        e.ang_err_rms_deg,
        if report.overall.pass { "PASS" } else { "FAIL" },
        fmt_opt(errs.marker_m.map(|e| e * 1000.0), 2),
        fmt_opt(errs.marker_deg, 3),
        fmt_opt(errs.placement_m.map(|e| e * 1000.0), 2),
        fmt_opt(errs.placement_deg, 4)
    ));
    Ok(errs)
}

/// The largest errors of the sheet check against the true sheet placements; each None
/// when nothing was compared.
#[derive(Debug, Default, PartialEq)]
struct SheetErrors {
    /// Position of a single marker (m).
    marker_m: Option<f64>,
    /// Yaw of a single marker (deg).
    marker_deg: Option<f64>,
    /// Position of a whole sheet, fitted to its markers' centres (m): at the centroid of
    /// its marker centres.
    placement_m: Option<f64>,
    /// Yaw of a whole sheet (deg).
    placement_deg: Option<f64>,
}

/// Keeps the larger of `slot` and `v`.
fn keep_max(slot: &mut Option<f64>, v: f64) {
    *slot = Some(slot.map_or(v, |s| s.max(v)));
}

/// The largest errors of the checked sheet markers and of the sheets' placements against
/// the truth (images without truth, and markers without a true marker of their id, are
/// skipped).
fn sheet_errors(
    report: &crate::check::CheckReport,
    sheet: &SheetSpec,
    truth_sheets: &[TrueSheetImage],
) -> SheetErrors {
    let mut out = SheetErrors::default();
    for img in &report.images {
        let Some(ts) = truth_sheets
            .iter()
            .find(|ts| img.image.ends_with(&ts.image))
        else {
            continue;
        };
        for m in &img.markers {
            if let Some(tm) = ts.markers.iter().find(|tm| tm.id == m.id) {
                keep_max(&mut out.marker_m, (m.x_m - tm.x_m).hypot(m.y_m - tm.y_m));
                keep_max(&mut out.marker_deg, wrap_deg(m.yaw_deg - tm.yaw_deg).abs());
            }
        }
        if let Some(pose) = img.sheet_pose {
            let pl = &ts.placement;
            let (d, a) = crate::check::placement_error(sheet, pose, [pl.x_m, pl.y_m, pl.yaw_deg]);
            keep_max(&mut out.placement_m, d);
            keep_max(&mut out.placement_deg, a.abs());
        }
    }
    out
}

/// Stage 4: tracks every run video and computes the statistics (written to results/),
/// and the same statistics from the true trajectories; returns (measured, truth).
fn track_and_process(o: &DemoOptions, set: &OutputSet) -> Result<(ProcessOutput, ProcessOutput)> {
    let dir = &o.out;
    let results = dir.join("results");
    let popts = ProcessOptions {
        trim: 1,
        ddof: 1,
        tracks_dir: dir.join("tracks"),
        force: false,
        progress: o.progress,
        max_speed_m_s: crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S,
        strict: false,
    };
    let manifest = load_manifest(&dir.join("runs.toml"))?;
    let measured = process(&manifest, &popts)?;
    write_outputs(
        set,
        &measured,
        &results,
        &crate::app::args::manifest_inputs(&manifest),
    )?;
    let truth_manifest = load_manifest(&dir.join("truth/runs.toml"))?;
    let truth = process(
        &truth_manifest,
        &ProcessOptions {
            tracks_dir: results.join("unused"),
            ..popts.clone()
        },
    )?;
    Ok((measured, truth))
}

/// Tracking accuracy over all runs, matched to their true runs by file stem and frame
/// number ([`same_frames`]): RMS position error of P (mm), RMS
/// heading error (deg, each difference wrapped into (-180, 180]: phi is unwrapped, and two
/// unwrappings may differ by turns), [frames compared, frames of all true runs], and the
/// RMS of the compared frames' own sigmas. The RMS figures are None when no frame was
/// compared.
fn tracking_errors(measured: &ProcessOutput, truth: &ProcessOutput) -> TrackingErrors {
    let stem = |p: &str| {
        Path::new(p)
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let truth_runs: std::collections::BTreeMap<String, &RunData> = truth
        .runs
        .iter()
        .flatten()
        .map(|r| (stem(&r.name), r))
        .collect();
    let total = truth_runs.values().map(|r| r.samples.len()).sum();
    let mut errors = TrajectoryErrors::default();
    let mut compared: Vec<&PoseSample> = Vec::new();
    for mr in measured.runs.iter().flatten() {
        let Some(tr) = truth_runs.get(&stem(&mr.name)) else {
            continue;
        };
        for (s, t) in same_frames(&mr.samples, &tr.samples) {
            errors.add(&s.into(), &t.into());
            compared.push(s);
        }
    }
    TrackingErrors {
        pos_rms_mm: errors.position_rms_mm(),
        phi_rms_deg: errors.heading_rms_deg(),
        frames: [errors.compared, total],
        sigma_xy_rms_mm: rms_of(compared.iter().map(|s| s.sigma_xy_mm)),
        sigma_phi_rms_deg: rms_of(compared.iter().map(|s| s.sigma_phi_deg)),
    }
}

/// The tracked frames against the truth (see [`tracking_errors`]).
struct TrackingErrors {
    pos_rms_mm: Option<f64>,
    phi_rms_deg: Option<f64>,
    /// Frames compared, frames of all true runs.
    frames: [usize; 2],
    sigma_xy_rms_mm: Option<f64>,
    sigma_phi_rms_deg: Option<f64>,
}

/// The root mean square of the values that are there; None when none is.
fn rms_of(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let (mut sum_sq, mut n) = (0.0, 0usize);
    for v in values.flatten() {
        sum_sq += v * v;
        n += 1;
    }
    (n > 0).then(|| (sum_sq / n as f64).sqrt())
}

/// The summary (Markdown): the stage log, the measured and true Table 4 and their
/// comparison, the measured Table 2, the paper's Table 4, and where the files are.
fn summary_markdown(
    log: &str,
    measured: &ProcessOutput,
    truth: &ProcessOutput,
    results: &Path,
) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "# omnitrack demo: measured against ground truth\n")?;
    writeln!(s, "```text\n{log}```\n")?;
    writeln!(
        s,
        "## Table 4, measured by the vision pipeline\n\n{}",
        tables::table4_markdown(&measured.table4)
    )?;
    writeln!(
        s,
        "## Table 4 from the true trajectories\n\n{}",
        tables::table4_markdown(&truth.table4)
    )?;
    writeln!(
        s,
        "## Measured against truth\n\n{}",
        tables::table4_comparison_markdown(&compare_table4(&measured.table4, &truth.table4))
    )?;
    writeln!(
        s,
        "## Table 2: trajectory angles, measured\n\n{}",
        tables::table2_markdown(&measured.groups)
    )?;
    writeln!(
        s,
        "## The paper's Table 4, for reference\n\n{}",
        tables::table4_markdown(&paper_table4())
    )?;
    writeln!(s, "Files: {}", results.display())?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{CheckReport, ErrorSummary, ImageCheck, MeasuredMarker, Overall};
    use crate::sim::dataset::{SheetPlacement, TrueMarker};

    #[test]
    fn a_dataset_simulated_again_keeps_none_of_the_old_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("demo");
        let cfg = |calib_views| SimConfig {
            resolution: (320, 180),
            fps: 4.0,
            runs_per_group: 1,
            calib_views,
            sheet_placements: 1,
            plane_images: 0,
            trajectory_angles_deg: vec![90.0],
            ..SimConfig::default()
        };
        let o = DemoOptions {
            out: out.clone(),
            full: false,
            seed: 1,
            fresh: false,
            progress: false,
            config: None,
        };
        let set = OutputSet::at_once();
        let views = || std::fs::read_dir(out.join("calib")).unwrap().count();
        ensure_dataset(&o, &set, &cfg(6), &mut Log::new()).unwrap();
        assert_eq!(views(), 6);
        std::fs::write(out.join("results.txt"), "an old result").unwrap();
        ensure_dataset(&o, &set, &cfg(4), &mut Log::new()).unwrap();
        assert_eq!(views(), 4, "the old dataset's views 4 and 5 are gone");
        assert!(!out.join("results.txt").exists());
        assert!(crate::sim::dataset::is_dataset(&out));
        // A folder of something else is never cleared.
        let other = dir.path().join("mine");
        std::fs::create_dir(&other).unwrap();
        std::fs::write(other.join("notes.txt"), "keep").unwrap();
        let o = DemoOptions {
            out: other.clone(),
            ..o
        };
        let e = ensure_dataset(&o, &set, &cfg(4), &mut Log::new()).unwrap_err();
        assert!(e.to_string().contains("holds no simulated dataset"), "{e}");
        assert!(other.join("notes.txt").exists());
    }

    #[test]
    fn rms_of_the_values_there() {
        // (3^2 + 4^2) / 2 = 12.5; the missing value counts for nothing.
        let r = rms_of([Some(3.0), None, Some(4.0)].into_iter()).unwrap();
        assert!((r - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(rms_of([None, None].into_iter()), None);
    }

    #[test]
    fn figures_for_the_log() {
        assert_eq!(fmt_opt(None, 2), "n/a");
        assert_eq!(fmt_opt(Some(f64::NAN), 2), "n/a");
        assert_eq!(fmt_opt(Some(0.123), 2), "0.12");
    }

    fn image(name: &str, markers: Vec<MeasuredMarker>) -> ImageCheck {
        ImageCheck {
            image: name.into(),
            markers,
            errors: None,
            missing: vec![],
            note: None,
            sheet_pose: None,
        }
    }

    fn marker(id: i32, x: f64, yaw: f64) -> MeasuredMarker {
        MeasuredMarker {
            id,
            x_m: x,
            y_m: 0.0,
            yaw_deg: yaw,
            pos_err_m: 0.0,
            ang_err_deg: 0.0,
            residual_mm: 0.0,
        }
    }

    #[test]
    fn sheet_errors_are_none_without_matching_truth() {
        let report = CheckReport {
            images: vec![
                image("check/a.png", vec![marker(1, 1.001, 179.9)]),
                image("check/b.png", vec![marker(2, 2.0, 0.0)]),
            ],
            overall: Overall {
                errors: ErrorSummary::default(),
                images_measured: 2,
                tol_m: 0.002,
                tol_deg: 0.1,
                pass: true,
            },
        };
        let truth = |image: &str, id: i32| TrueSheetImage {
            image: image.into(),
            placement: SheetPlacement {
                x_m: 0.0,
                y_m: 0.0,
                yaw_deg: 0.0,
            },
            markers: vec![TrueMarker {
                id,
                x_m: 1.0,
                y_m: 0.0,
                yaw_deg: -179.9,
            }],
        };
        // Markers 0 and 1 at (0.2, 0.3) and (0.8, 0.7): their centroid is (0.5, 0.5).
        let sheet = SheetSpec::unit_test_sheet(&[(0.2, 0.3), (0.8, 0.7)]);
        // No truth for any image, or truth without the measured ids: nothing measured.
        assert_eq!(sheet_errors(&report, &sheet, &[]), SheetErrors::default());
        let none = sheet_errors(&report, &sheet, &[truth("a.png", 7)]);
        assert_eq!((none.marker_m, none.marker_deg), (None, None));
        // a.png's marker 1: 1 mm off, yaw 179.9 vs -179.9 is 0.2 deg (wrapped).
        let e = sheet_errors(&report, &sheet, &[truth("a.png", 1)]);
        assert!((e.marker_m.unwrap() - 0.001).abs() < 1e-9);
        assert!((e.marker_deg.unwrap() - 0.2).abs() < 1e-9);
        // No fitted placement in the report: no placement error either.
        assert_eq!((e.placement_m, e.placement_deg), (None, None));
        // A placement 2 mm off along x and turned -0.3 deg (about the origin, so that
        // the centroid (0.5, 0.5) moves as well).
        let mut with_pose = report.clone();
        with_pose.images[0].sheet_pose = Some([0.002, 0.0, -0.3]);
        let e = sheet_errors(&with_pose, &sheet, &[truth("a.png", 1)]);
        let (s, c) = (-0.3f64).to_radians().sin_cos();
        let moved = (0.002 + c * 0.5 - s * 0.5 - 0.5).hypot(s * 0.5 + c * 0.5 - 0.5);
        assert!((e.placement_m.unwrap() - moved).abs() < 1e-12);
        assert!((e.placement_deg.unwrap() - 0.3).abs() < 1e-9);
    }
}
