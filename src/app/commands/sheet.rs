//! `omnitrack sheet`: the printable A0 accuracy sheet.

use crate::app::args::{f64_in, out, Outcome};
use crate::io::outputs::{check_outputs, OutKind, DRAWING_FORMATS};
use crate::io::OutputSet;
use crate::report::canvas::WriteOptions;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack sheet`: the printable A0 accuracy sheet.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack sheet --sheet calib/a0_sheet.toml --out sheet.pdf\n  omnitrack sheet --sheet calib/a0_sheet.toml --out sheet.png --dpi 150"
)]
pub struct SheetArgs {
    /// Sheet definition.
    #[arg(long, default_value = "calib/a0_sheet.toml")]
    pub sheet: PathBuf,
    /// Output: .svg (mm), .pdf, or .png (with its DPI recorded).
    #[arg(long)]
    pub out: PathBuf,
    /// PNG resolution (dots per inch).
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true, value_parser = f64_in(1.0, 2400.0, "dots per inch"))]
    pub dpi: f64,
}

/// The top-level entry point of `omnitrack sheet`: writes the printable sheet.
pub fn run(a: &SheetArgs) -> Result<Outcome> {
    check_outputs(
        &[("--sheet", &a.sheet)],
        &[out("--out", &a.out, OutKind::FileAs(DRAWING_FORMATS))],
    )?;
    let sheet = crate::model::targets::sheet::SheetSpec::load(&a.sheet)?;
    let set = OutputSet::new();
    crate::report::print::sheet_page(&sheet)?.write(&set, &a.out, &WriteOptions::print(a.dpi))?;
    set.commit()?;
    println!(
        "wrote {} ({}: {} markers, {:.0} x {:.0} mm)",
        a.out.display(),
        sheet.name,
        sheet.markers.len(),
        sheet.width_m * 1000.0,
        sheet.height_m * 1000.0
    );
    Ok(Outcome::Ok)
}
