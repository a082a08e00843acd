//! `omnitrack board`: the printable ChArUco board (SVG in mm, PNG with its DPI, PDF).

use crate::app::args::{f64_in, out, Outcome};
use crate::io::outputs::{check_outputs, OutKind, DRAWING_FORMATS};
use crate::io::OutputSet;
use crate::model::targets::board::Board;
use crate::report::canvas::WriteOptions;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `omnitrack board`: a printable ChArUco board.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack board --board calib/board.toml --out board.svg\n  omnitrack board --board calib/board.toml --out board.png --dpi 300\n  omnitrack board --board calib/board.toml --out board.pdf"
)]
pub struct BoardArgs {
    /// Board definition (board.toml).
    #[arg(long, default_value = "calib/board.toml")]
    pub board: PathBuf,
    /// Output file: .svg (millimetres), .png (with its DPI recorded) or .pdf.
    #[arg(long)]
    pub out: PathBuf,
    /// Resolution of PNG output (dots per inch).
    #[arg(long, default_value_t = 300.0, allow_negative_numbers = true, value_parser = f64_in(1.0, 2400.0, "dots per inch"))]
    pub dpi: f64,
    /// White margin around the board (mm).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true, value_parser = f64_in(0.0, 1000.0, "mm"))]
    pub margin_mm: f64,
}

/// The top-level entry point of `omnitrack board`: writes the printable board.
pub fn run(a: &BoardArgs) -> Result<Outcome> {
    check_outputs(
        &[("--board", &a.board)],
        &[out("--out", &a.out, OutKind::FileAs(DRAWING_FORMATS))],
    )?;
    let board = Board::load(&a.board)?;
    let page = crate::report::print::board_page(&board.layout, a.margin_mm)?;
    let set = OutputSet::new();
    page.write(&set, &a.out, &WriteOptions::print(a.dpi))?;
    set.commit()?;
    println!(
        "wrote {} ({:.0} x {:.0} mm): {} x {} squares of {:.1} mm, {} markers of {}",
        a.out.display(),
        page.width,
        page.height,
        board.spec.squares_x,
        board.spec.squares_y,
        board.spec.square_m * 1000.0,
        board.spec.n_markers(),
        board.spec.dictionary
    );
    Ok(Outcome::Ok)
}
