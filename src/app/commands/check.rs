//! `omnitrack check`: the stand's accuracy from images of the A0 sheet placed across the
//! field, with a verdict (exit code 1 beyond the tolerances) and a field map.

use crate::app::args::{f64_in, given, parse_field, Outcome, PAPER_FIELD_ARG};
use crate::io::outputs::{check_outputs, OutKind, DRAWING_FORMATS};
use crate::io::OutputSet;
use crate::model::camera::Camera;
use crate::report::canvas::WriteOptions;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// `omnitrack check`: the stand's accuracy from images of the A0 sheet.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack check --camera camera.yaml --ground ground.yaml --sheet calib/a0_sheet.toml --json check.json check/*.png\n  omnitrack check --camera camera.yaml --ground ground.yaml --sheet calib/a0_sheet.toml --tol-m 0.002 --tol-deg 0.1 --map field.svg check/\n\nExit code 0: every error within the tolerances; 1: some error beyond them; 2: error."
)]
pub struct CheckArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Floor frame from `ground` (recommended: without it scale cannot be checked).
    #[arg(long)]
    pub ground: Option<PathBuf>,
    /// Sheet definition.
    #[arg(long, default_value = "calib/a0_sheet.toml")]
    pub sheet: PathBuf,
    /// JSON report.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Field map of the errors (.svg, .png, .pdf); needs --ground.
    #[arg(long, requires = "ground")]
    pub map: Option<PathBuf>,
    /// Position tolerance (m); the paper's stand: 0.04.
    #[arg(long, default_value_t = 0.04, allow_negative_numbers = true, value_parser = f64_in(0.0, 10.0, "m"))]
    pub tol_m: f64,
    /// Orientation tolerance (deg); the paper's stand: 1.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = f64_in(0.0, 180.0, "deg"))]
    pub tol_deg: f64,
    /// Size of the measurement field drawn on the map, WIDTHxHEIGHT in metres.
    #[arg(long, value_parser = parse_field, default_value = PAPER_FIELD_ARG)]
    pub field_m: (f64, f64),
    /// Images (or folders) of the sheet.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
}

/// The top-level entry point of `omnitrack check`: measures the sheet in every image and
/// compares it with its printed geometry.
pub fn run(a: &CheckArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--camera", &a.camera), ("--sheet", &a.sheet)];
    inputs.extend(a.ground.as_deref().map(|p| ("--ground", p)));
    inputs.extend(a.images.iter().map(|p| ("image", p.as_path())));
    check_outputs(
        &inputs,
        &given(&[
            ("--json", &a.json, OutKind::File),
            ("--map", &a.map, OutKind::FileAs(DRAWING_FORMATS)),
        ]),
    )?;
    let cam = Camera::load(&a.camera)?;
    let ground = a
        .ground
        .as_ref()
        .map(|g| {
            let f = crate::model::floor_frame::FloorFrame::load(g)?;
            f.check_camera(&cam, g, &a.camera)?;
            Ok::<_, anyhow::Error>(f)
        })
        .transpose()?;
    let sheet = crate::model::targets::sheet::SheetSpec::load(&a.sheet)?;
    let mut paths = Vec::new();
    for i in crate::io::media::collect_inputs(&a.images)? {
        match i {
            crate::io::media::Input::Image(p) => paths.push(p),
            crate::io::media::Input::Video(p) => bail!(
                "{}: check takes images of the sheet, not videos",
                p.display()
            ),
        }
    }
    let (paths, repeats) = crate::io::media::distinct_files(&paths)?;
    for (p, first) in &repeats {
        eprintln!(
            "omnitrack: warning: {}: the same image as {}; used once (twice would count its markers twice in the overall figures)",
            p.display(),
            first.display()
        );
    }
    let mut images = Vec::with_capacity(paths.len());
    for p in &paths {
        images.push((p.display().to_string(), crate::io::media::read_gray(p)?));
    }
    let r = crate::check::check_images(&cam, ground.as_ref(), &sheet, &images, a.tol_m, a.tol_deg)?;
    for i in &r.images {
        match (&i.note, &i.errors) {
            (Some(n), _) => println!("{}: {n}", i.image),
            (None, None) => println!("{}: no marker measured", i.image),
            (None, Some(e)) => println!(
                "{}: {} markers, position error max {:.2} mm (rms {:.2}), orientation max {:.3} deg (rms {:.3}){}{}",
                i.image,
                i.markers.len(),
                e.pos_err_max_m * 1000.0,
                e.pos_err_rms_m * 1000.0,
                e.ang_err_max_deg,
                e.ang_err_rms_deg,
                i.sheet_pose
                    .map(|p| format!("; sheet origin at ({:.4}, {:.4}) m, yaw {:.3} deg", p[0], p[1], p[2]))
                    .unwrap_or_default(),
                if i.missing.is_empty() { String::new() } else { format!(", missing {:?}", i.missing) }
            ),
        }
    }
    let e = &r.overall.errors;
    println!(
        "overall ({} images): position error max {:.2} mm, rms {:.2} mm; orientation max {:.3} deg, rms {:.3} deg -> {} (tolerances {:.1} mm, {:.2} deg)",
        r.overall.images_measured,
        e.pos_err_max_m * 1000.0,
        e.pos_err_rms_m * 1000.0,
        e.ang_err_max_deg,
        e.ang_err_rms_deg,
        if r.overall.pass { "PASS" } else { "FAIL" },
        a.tol_m * 1000.0,
        a.tol_deg
    );
    let set = OutputSet::new();
    if let Some(j) = &a.json {
        set.write(j, serde_json::to_string_pretty(&r)?.as_bytes())?;
    }
    if let Some(m) = &a.map {
        crate::report::plot::field_map(&r, &sheet, a.field_m).write(
            &set,
            m,
            &WriteOptions::screen(2.0),
        )?;
    }
    set.commit()?;
    Ok(if r.overall.pass {
        Outcome::Ok
    } else {
        Outcome::Fail
    })
}
