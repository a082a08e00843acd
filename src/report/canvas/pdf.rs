//! The PDF writer: svg2pdf converts the canvas's SVG, one page at an exact size in points,
//! text as real text in an embedded subset of [`FONT_FAMILY`](super::FONT_FAMILY).

use super::Canvas;
use crate::io::OutputSet;
use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;

impl Canvas {
    /// The canvas as a one-page PDF made by svg2pdf from [`Canvas::to_svg`]: the MediaBox is
    /// width x height x `pt_per_unit` points (72 / 25.4 for millimetres), text is real text
    /// in an embedded subset of [`FONT_FAMILY`](super::FONT_FAMILY), content streams are
    /// compressed.
    pub fn to_pdf(&self, pt_per_unit: f64) -> Result<Vec<u8>> {
        if !(pt_per_unit.is_finite() && pt_per_unit > 0.0) {
            bail!("points per unit must be positive, got {pt_per_unit}");
        }
        let tree = self.usvg_tree(true)?;
        // svg2pdf maps one SVG pixel to 72 / dpi points; one SVG pixel is one user unit.
        let page = svg2pdf::PageOptions {
            dpi: (72.0 / pt_per_unit) as f32,
        };
        svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page)
            .map_err(|e| anyhow!("svg2pdf cannot convert the canvas: {e}"))
    }

    /// Writes a PDF of a millimetre canvas (MediaBox = mm * 72 / 25.4 points) into the output set.
    pub fn write_pdf(&self, set: &OutputSet, path: &Path) -> Result<()> {
        self.write_pdf_scaled(set, path, 72.0 / 25.4)
    }

    /// Writes a PDF with `pt_per_unit` points per user unit into the output set.
    pub fn write_pdf_scaled(&self, set: &OutputSet, path: &Path, pt_per_unit: f64) -> Result<()> {
        self.check_size()
            .with_context(|| format!("{}", path.display()))?;
        let pdf = self
            .to_pdf(pt_per_unit)
            .with_context(|| format!("{}: cannot make the PDF", path.display()))?;
        set.write_with(path, |w| w.write_all(&pdf).map_err(Into::into))
    }
}
