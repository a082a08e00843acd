//! The font every text is set in ([`FONT_FAMILY`], read once from [`FONT_FILE`]) and the
//! width of a text set in it ([`text_width`]), shaped as usvg shapes.

use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The font family every text is set in, in every format.
pub const FONT_FAMILY: &str = "DejaVu Sans";
/// The font file read for [`FONT_FAMILY`] (Debian package `fonts-dejavu-core`).
pub const FONT_FILE: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// Advance per character assumed by [`text_width`] when the font cannot be loaded, em
/// (typical of DejaVu Sans: digits are 0.636 em, lower case 0.28 to 0.98 em).
const FALLBACK_ADVANCE_EM: f64 = 0.6;

/// The loaded font: a font database holding only [`FONT_FAMILY`] (shared by every usvg
/// tree, so resvg and svg2pdf use it) and the same face for shaping in [`text_width`].
pub(super) struct Font {
    pub(super) db: Arc<usvg::fontdb::Database>,
    pub(super) face: rustybuzz::Face<'static>,
}

/// The font, read from [`FONT_FILE`] on first use (the outcome, error included, is kept).
pub(super) fn font() -> Result<&'static Font> {
    static FONT: OnceLock<std::result::Result<Font, String>> = OnceLock::new();
    FONT.get_or_init(|| load_font(Path::new(FONT_FILE)).map_err(|e| format!("{e:#}")))
        .as_ref()
        .map_err(|e| anyhow!("{e}"))
}

pub(super) fn load_font(path: &Path) -> Result<Font> {
    let data = std::fs::read(path).with_context(|| {
        format!(
            "cannot read the font file {} ({FONT_FAMILY}, needed for PNG and PDF output): \
             install the Debian package fonts-dejavu-core (`make deps`)",
            path.display()
        )
    })?;
    // Read once and kept for the whole run, so the shaping face may borrow it.
    let data: &'static [u8] = Box::leak(data.into_boxed_slice());
    let face = rustybuzz::Face::from_slice(data, 0)
        .ok_or_else(|| anyhow!("{}: not a readable TrueType font", path.display()))?;
    let mut db = usvg::fontdb::Database::new();
    db.load_font_source(usvg::fontdb::Source::Binary(Arc::new(data)));
    if !db
        .faces()
        .any(|f| f.families.iter().any(|(name, _)| name == FONT_FAMILY))
    {
        bail!("{}: the font is not {FONT_FAMILY}", path.display());
    }
    db.set_sans_serif_family(FONT_FAMILY);
    Ok(Font {
        db: Arc::new(db),
        face,
    })
}

/// The text as SVG lays it out (default `xml:space`): ASCII white space and control
/// characters become spaces, runs of them collapse to one, leading and trailing ones go.
pub(super) fn collapse_white_space(text: &str) -> String {
    let mut o = String::with_capacity(text.len());
    for word in text
        .split(|c: char| c == ' ' || (c as u32) < 0x20)
        .filter(|w| !w.is_empty())
    {
        if !o.is_empty() {
            o.push(' ');
        }
        o.push_str(word);
    }
    o
}

/// Width of `text` set in [`FONT_FAMILY`] at `size` user units, for layout: the sum of the
/// glyph advances after shaping with the font (rustybuzz, as usvg shapes, kerning
/// included), white space collapsed as SVG does, so it is the width every format draws.
/// When the font cannot be loaded (PNG and PDF output then fail with an error naming the
/// font file; SVG output does not need it), 0.6 em per character.
pub fn text_width(text: &str, size: f64) -> f64 {
    let text = collapse_white_space(text);
    match font() {
        Ok(f) => {
            let mut buf = rustybuzz::UnicodeBuffer::new();
            buf.push_str(&text);
            buf.guess_segment_properties();
            let glyphs = rustybuzz::shape(&f.face, &[], buf);
            let advance: i64 = glyphs
                .glyph_positions()
                .iter()
                .map(|p| p.x_advance as i64)
                .sum();
            advance as f64 / f.face.units_per_em() as f64 * size
        }
        Err(_) => text.chars().count() as f64 * FALLBACK_ADVANCE_EM * size,
    }
}
