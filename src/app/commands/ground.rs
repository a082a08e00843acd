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
    after_help = "Examples:\n  omnitrack ground --camera camera.yaml --sheet calib/a0_sheet.toml --out ground.yaml ground.png\n  omnitrack ground --camera camera.yaml --board calib/board.toml --out ground.yaml floor1.png floor2.png"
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
    /// Images of the sheet on the floor (camera and sheet not moved between them).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
}

/// The top-level entry point of `omnitrack ground`: finds the floor frame and writes
/// ground.yaml.
pub fn run(a: &GroundArgs) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--camera", &a.camera)];
    inputs.extend(a.sheet.as_deref().map(|p| ("--sheet", p)));
    inputs.extend(a.board.as_deref().map(|p| ("--board", p)));
    inputs.extend(a.images.iter().map(|p| ("image", p.as_path())));
    check_outputs(&inputs, &[out("--out", &a.out, OutKind::File)])?;
    let cam = Camera::load(&a.camera)?;
    let (distinct, repeats) = crate::io::media::distinct_files(&a.images)?;
    for (p, first) in &repeats {
        eprintln!(
            "omnitrack: warning: {}: the same image as {}; used once (twice would halve the floor frame's covariance)",
            p.display(),
            first.display()
        );
    }
    let mut images = Vec::new();
    for p in &distinct {
        let g = crate::io::media::read_gray(p)?;
        crate::model::stand::check_size(
            &cam,
            &p.display().to_string(),
            "image",
            (g.cols() as u32, g.rows() as u32),
        )?;
        images.push((p.display().to_string(), g));
    }
    let ground = match (&a.sheet, &a.board) {
        (Some(s), None) => crate::calib::floor_frame::floor_frame_from_sheet(
            &cam,
            &crate::model::targets::sheet::SheetSpec::load(s)?,
            &images,
        )?,
        (None, Some(b)) => {
            crate::calib::floor_frame::floor_frame_from_board(&cam, &Board::load(b)?, &images)?
        }
        _ => bail!("give --sheet or --board: the reference lying on the floor"),
    };
    refuse_inconsistent_ground(&ground, &distinct, a.max_reprojection_px)?;
    let set = OutputSet::new();
    ground.save(&set, &a.out)?;
    set.commit()?;
    let c = ground.camera_centre_m();
    println!(
        "floor frame from {} points in {} image(s): reprojection {:.3} px; camera at ({:.3}, {:.3}, {:.3}) m\nwrote {}",
        ground.points,
        ground.images,
        ground.reprojection_px,
        c.x,
        c.y,
        c.z,
        a.out.display()
    );
    Ok(Outcome::Ok)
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
