//! `omnitrack ground`: the floor frame from the A0 sheet (or a board) lying on the floor.

use crate::app::args::{f64_in, out, Outcome};
use crate::io::outputs::{check_outputs, OutKind};
use crate::io::OutputSet;
use crate::model::camera::Camera;
use crate::model::targets::board::Board;
use anyhow::{bail, Result};
use clap::Args;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// `omnitrack ground`: the floor frame from a sheet (or board) lying on the floor.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack ground --camera camera.yaml --sheet calib/a0_sheet.toml --out ground.yaml ground.png\n  omnitrack ground --camera camera.yaml --sheet calib/a0_sheet.toml --out ground.yaml ground.png --plane far1.png far2.png far3.png\n  omnitrack ground --camera camera.yaml --board calib/board.toml --out ground.yaml floor1.png floor2.png\n\nThe reference image(s) fix the floor frame's origin and axes (the sheet's bottom-left corner and edges). --plane adds images of the same sheet lying flat anywhere else on the floor (camera not moved; the sheet's place and yaw need not be known): fitted together with the reference, they pin the floor's tilt and height far from the reference, where one sheet leaves them loose. Lay it near the field's far corners; `check` then judges placements that were not used here."
)]
pub struct GroundArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// The A0 sheet lying on the floor (its bottom-left corner is the origin).
    #[arg(long, conflicts_with = "board")]
    pub sheet: Option<PathBuf>,
    /// A ChArUco board lying face up on the floor instead (a small board pins the floor's
    /// tilt less well than the A0 sheet: prefer the sheet).
    #[arg(long)]
    pub board: Option<PathBuf>,
    /// Output ground.yaml.
    #[arg(long)]
    pub out: PathBuf,
    /// Largest RMS reprojection error accepted (px); a larger one means the images or
    /// files do not agree (typically 0.02-0.1 px).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = f64_in(0.0, 1e3, "px"))]
    pub max_reprojection_px: f64,
    /// Images of the sheet at the floor frame's origin (camera and sheet not moved
    /// between them).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Images of the same sheet lying flat elsewhere on the floor, one placement each
    /// (needs --sheet).
    #[arg(long, num_args = 1.., value_name = "IMAGE")]
    pub plane: Vec<PathBuf>,
}

/// The top-level entry point of `omnitrack ground`: finds the floor frame and writes
/// ground.yaml.
pub fn run(a: &GroundArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--camera", &a.camera)];
    inputs.extend(a.sheet.as_deref().map(|p| ("--sheet", p)));
    inputs.extend(a.board.as_deref().map(|p| ("--board", p)));
    inputs.extend(a.images.iter().map(|p| ("image", p.as_path())));
    inputs.extend(a.plane.iter().map(|p| ("--plane", p.as_path())));
    check_outputs(&inputs, &[out("--out", &a.out, OutKind::File)])?;
    if !a.plane.is_empty() && a.sheet.is_none() {
        bail!(
            "--plane needs --sheet: plane images are of the A0 sheet lying elsewhere on the floor"
        );
    }
    let cam = Camera::load(&a.camera)?;
    let (reference, planes) = read_images(&cam, &a.images, &a.plane)?;
    let (ground, placements, edge_offset_m) = match (&a.sheet, &a.board) {
        (Some(s), None) => {
            let fit = crate::calib::floor_frame::floor_frame_from_sheet_and_planes(
                &cam,
                &crate::model::targets::sheet::SheetSpec::load(s)?,
                &reference,
                &planes,
            )?;
            (fit.ground, fit.placements, fit.edge_offset_m)
        }
        (None, Some(b)) => (
            crate::calib::floor_frame::floor_frame_from_board(&cam, &Board::load(b)?, &reference)?,
            Vec::new(),
            Vec::new(),
        ),
        _ => bail!("give --sheet or --board: the reference lying on the floor"),
    };
    let names: Vec<PathBuf> = reference
        .iter()
        .chain(&planes)
        .map(|(n, _)| PathBuf::from(n))
        .collect();
    refuse_inconsistent_ground(&ground, &names, a.max_reprojection_px)?;
    let set = OutputSet::new();
    ground.save(&set, &a.out)?;
    set.commit()?;
    for (p, e) in placements
        .iter()
        .zip(&ground.image_reprojection_px[reference.len()..])
    {
        println!(
            "{}: sheet at ({:.4}, {:.4}) m, yaw {:.3} deg, reprojection {e:.3} px",
            p.name, p.x_m, p.y_m, p.yaw_deg
        );
    }
    if let Some(lo) = edge_offset_m.iter().copied().reduce(f64::min) {
        let hi = edge_offset_m.iter().copied().fold(lo, f64::max);
        println!(
            "marker edges found {:+.3} to {:+.3} mm outside the printed squares (fitted per image: the camera's blur through its tone curve)",
            lo * 1e3,
            hi * 1e3
        );
    }
    let c = ground.camera_centre_m();
    println!(
        "floor frame from {} points in {} image(s) ({} plane): reprojection {:.3} px; camera at ({:.3}, {:.3}, {:.3}) m\nwrote {}",
        ground.points,
        ground.images,
        placements.len(),
        ground.reprojection_px,
        c.x,
        c.y,
        c.z,
        a.out.display()
    );
    Ok(Outcome::Ok)
}

/// The reference and plane images, grey, each file once: a reference given twice is used
/// once with a warning, a plane image that is also a reference (or given twice) is refused.
type Images = Vec<(String, opencv::core::Mat)>;
fn read_images(cam: &Camera, refs: &[PathBuf], planes: &[PathBuf]) -> Result<(Images, Images)> {
    let (distinct, repeats) = crate::io::media::distinct_files(refs)?;
    for (p, first) in &repeats {
        eprintln!(
            "omnitrack: warning: {}: the same image as {}; used once (twice would halve the floor frame's covariance)",
            p.display(),
            first.display()
        );
    }
    let all: Vec<PathBuf> = distinct.iter().chain(planes).cloned().collect();
    let (_, repeats) = crate::io::media::distinct_files(&all)?;
    if let Some((p, first)) = repeats.first() {
        bail!(
            "--plane {}: the same image as {}: each plane image must show the sheet at a place of its own",
            p.display(),
            first.display()
        );
    }
    let read = |paths: &[PathBuf]| -> Result<Images> {
        paths
            .iter()
            .map(|p| {
                let g = crate::io::media::read_gray(p)?;
                crate::model::stand::check_size(
                    cam,
                    &p.display().to_string(),
                    "image",
                    (g.cols() as u32, g.rows() as u32),
                )?;
                Ok((p.display().to_string(), g))
            })
            .collect()
    };
    Ok((read(&distinct)?, read(planes)?))
}

/// A floor frame whose points do not fit one plane pose (the sheet moved between images,
/// a wrong sheet definition, a wrong camera file) is refused with what to check.
fn refuse_inconsistent_ground(
    g: &crate::model::floor_frame::FloorFrame,
    images: &[PathBuf],
    max_px: f64,
) -> Result<()> {
    if g.reprojection_px <= max_px {
        return Ok(());
    }
    let worst = g
        .image_reprojection_px
        .iter()
        .zip(images)
        .max_by(|a, b| a.0.total_cmp(b.0))
        .map(|(e, p)| format!("; worst image {} at {e:.2} px", p.display()))
        .unwrap_or_default();
    bail!(
        "floor frame refused: reprojection {:.2} px is above --max-reprojection-px {max_px}{worst}: check that the sheet did not move between the images, that the sheet file matches the print, and that the camera file is this camera's",
        g.reprojection_px
    )
}
