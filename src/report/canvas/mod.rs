//! A small vector drawing layer with ONE drawing path, used both for plots and for
//! printable documents at exact physical scale: a [`Canvas`] is written as SVG by the
//! writer in `svg.rs`, and PNG and PDF are made from that same SVG by maintained
//! libraries (usvg parses it; resvg on tiny-skia rasterises it; svg2pdf converts it), so
//! the three formats cannot disagree about geometry or text.
//!
//! A [`Canvas`] holds items in user units with the origin at the top-left corner and y
//! pointing down, as on a page. For printables the user unit is the millimetre: the SVG
//! gets `width="...mm"` and a `viewBox` in millimetres, the PDF page a MediaBox of exactly
//! width x height x [`WriteOptions::pt_per_unit`] points (`mm * 72 / 25.4`), and the PNG a
//! pHYs chunk with the print resolution, so every output prints at 1:1. For plots the user
//! unit is the CSS pixel.
//!
//! Text is set in DejaVu Sans (Debian package `fonts-dejavu-core`, installed by
//! `make deps`), read once from its font file into a font database that holds only that
//! font. The SVG names it in `font-family`, resvg fills its glyph outlines in the PNG and
//! svg2pdf embeds a subset of it in the PDF, so everything the font covers (`°`, `±`, `µ`,
//! `×`, Greek) appears as written. [`text_width`] shapes with the same font (rustybuzz, as
//! usvg does) for layout. Without the font file, PNG and PDF output fail with an error
//! naming the file; SVG output still works and [`text_width`] falls back to 0.6 em per
//! character.
//!
//! PNG: the SVG is parsed once and rendered in horizontal strips of at most
//! [`STRIP_PIXELS`] pixels (32 MB of tiny-skia RGBA), each streamed into the `png` encoder,
//! so memory stays bounded (writing an A0 sheet at 300 dpi, 9933 x 14043 px, peaks at
//! ~115 MB for the whole command).
//! The background is the strip's paper colour rather than a rectangle painted over it. The
//! `png` crate writes the pHYs chunk (tiny-skia's own encoder does not). A canvas whose
//! colours are all grey is written single-channel. tiny-skia anti-aliases by pixel
//! coverage (4 sub-rows per pixel), so an edge located by its grey levels lies on the true
//! outline to about 1/8 px: 0.012 mm at most at 300 dpi in the tests, rotated markers
//! included. PDF: svg2pdf keeps the geometry in user units under one scale to points.
//!
//! Seams: filled areas are even-odd multi-ring paths ([`Item::Polygon`]). A marker is drawn
//! as ONE path whose rings are the outline of the union of its black cells (see
//! `crate::report::print`), never as abutting squares, so no viewer or rasteriser can show a
//! hairline seam between adjacent black cells (anti-aliasing two abutting edges separately
//! leaves a light line; one outline has no interior edges). No `shape-rendering` hints are
//! needed, so rotated markers stay anti-aliased on screen.
//!
//! Files: this one holds the drawing model ([`Canvas`], its items and colours) and
//! [`Canvas::write`], which picks the format by extension; `svg.rs` writes the SVG,
//! `raster.rs` the PNG (and [`Canvas::rasterise`]), `pdf.rs` the PDF, `font.rs` loads the
//! font and measures text ([`text_width`]). Uses only `io` (atomic writes).

mod font;
mod pdf;
mod raster;
mod svg;
#[cfg(test)]
mod tests;

pub use font::{text_width, FONT_FAMILY, FONT_FILE};
pub use raster::{RasterImage, STRIP_PIXELS};

use crate::io::OutputSet;
use anyhow::{bail, Result};
use std::path::Path;

/// A point in user units (x right, y down).
pub type Pt = (f64, f64);

/// An opaque RGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Pure black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Pure white.
    pub const WHITE: Rgb = Rgb(255, 255, 255);

    /// A neutral grey of level `v` (0 black, 255 white).
    pub const fn grey(v: u8) -> Rgb {
        Rgb(v, v, v)
    }

    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    /// True when red, green and blue are equal.
    pub fn is_grey(self) -> bool {
        self.0 == self.1 && self.1 == self.2
    }

    /// Linear interpolation from `self` (t = 0) to `other` (t = 1); t is clamped to [0, 1].
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let f = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
        Rgb(f(self.0, other.0), f(self.1, other.1), f(self.2, other.2))
    }
}

/// A stroke: colour and line width in user units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stroke {
    /// Line colour.
    pub colour: Rgb,
    /// Line width in user units.
    pub width: f64,
}

impl Stroke {
    /// A stroke of `width` user units in `colour`.
    pub fn new(colour: Rgb, width: f64) -> Stroke {
        Stroke { colour, width }
    }
}

/// Horizontal alignment of a text relative to its position (which lies on the baseline).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Anchor {
    /// The text starts at the position.
    #[default]
    Start,
    /// The text is centred on the position.
    Middle,
    /// The text ends at the position.
    End,
}

/// A single-line text item.
#[derive(Clone, Debug, PartialEq)]
pub struct Text {
    /// Anchor point on the baseline, user units.
    pub pos: Pt,
    /// The text (one line, set in [`FONT_FAMILY`] in every format; any character the font
    /// covers, `°`, `±`, `µ`, `×` and Greek included). Runs of white space collapse to one
    /// space, as SVG does.
    pub text: String,
    /// Font size (em height) in user units; capital letters are ~0.73 of it.
    pub size: f64,
    /// Horizontal alignment.
    pub anchor: Anchor,
    /// Fill colour.
    pub colour: Rgb,
    /// Rotation about `pos`, counter-clockwise as viewed, degrees.
    pub rotation_deg: f64,
}

impl Text {
    /// Black, start-anchored, unrotated text of `size` user units at `pos`.
    pub fn new(pos: Pt, text: impl Into<String>, size: f64) -> Text {
        Text {
            pos,
            text: text.into(),
            size,
            anchor: Anchor::Start,
            colour: Rgb::BLACK,
            rotation_deg: 0.0,
        }
    }

    /// Sets the anchor.
    pub fn anchor(mut self, anchor: Anchor) -> Text {
        self.anchor = anchor;
        self
    }

    /// Sets the colour.
    pub fn colour(mut self, colour: Rgb) -> Text {
        self.colour = colour;
        self
    }

    /// Sets the rotation (counter-clockwise as viewed, degrees).
    pub fn rotation_deg(mut self, rotation_deg: f64) -> Text {
        self.rotation_deg = rotation_deg;
        self
    }
}

/// One drawing item, in user units.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A filled (and/or stroked) area bounded by one or more closed rings, filled with the
    /// even-odd rule (a ring inside another is a hole). Rings need not repeat their first
    /// point.
    Polygon {
        /// Closed rings.
        rings: Vec<Vec<Pt>>,
        /// Fill colour, or none.
        fill: Option<Rgb>,
        /// Outline, or none.
        stroke: Option<Stroke>,
    },
    /// An open polyline.
    Polyline {
        /// Vertices in order.
        points: Vec<Pt>,
        /// Line style.
        stroke: Stroke,
    },
    /// A circle.
    Circle {
        /// Centre.
        centre: Pt,
        /// Radius in user units.
        radius: f64,
        /// Fill colour, or none.
        fill: Option<Rgb>,
        /// Outline, or none.
        stroke: Option<Stroke>,
    },
    /// A text line.
    Text(Text),
}

impl From<Text> for Item {
    fn from(t: Text) -> Item {
        Item::Text(t)
    }
}

impl Item {
    /// True when every coordinate and size is finite; the back-ends skip other items.
    fn is_finite(&self) -> bool {
        let pts_ok = |p: &[Pt]| p.iter().all(|q| q.0.is_finite() && q.1.is_finite());
        let stroke_ok = |s: &Option<Stroke>| s.is_none_or(|s| s.width.is_finite());
        match self {
            Item::Polygon { rings, stroke, .. } => {
                rings.iter().all(|r| pts_ok(r)) && stroke_ok(stroke)
            }
            Item::Polyline { points, stroke } => pts_ok(points) && stroke.width.is_finite(),
            Item::Circle {
                centre,
                radius,
                stroke,
                ..
            } => {
                centre.0.is_finite()
                    && centre.1.is_finite()
                    && radius.is_finite()
                    && stroke_ok(stroke)
            }
            Item::Text(t) => {
                t.pos.0.is_finite()
                    && t.pos.1.is_finite()
                    && t.size.is_finite()
                    && t.rotation_deg.is_finite()
            }
        }
    }
}

/// Output settings for [`Canvas::write`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// Unit written on the SVG's width and height ("mm" or "px").
    pub svg_unit: &'static str,
    /// PNG pixels per user unit.
    pub px_per_unit: f64,
    /// PNG print resolution recorded in the pHYs chunk, or none.
    pub dpi: Option<f64>,
    /// PDF points per user unit.
    pub pt_per_unit: f64,
}

impl WriteOptions {
    /// For printables in millimetres: SVG in mm, PNG at `dpi` with the DPI recorded, PDF at
    /// 72 / 25.4 points per millimetre.
    pub fn print(dpi: f64) -> WriteOptions {
        WriteOptions {
            svg_unit: "mm",
            px_per_unit: dpi / 25.4,
            dpi: Some(dpi),
            pt_per_unit: 72.0 / 25.4,
        }
    }

    /// For plots in CSS pixels: SVG in px, PNG at `px_per_unit` (2 for a sharp image),
    /// PDF at 0.75 pt per px (96 px per inch).
    pub fn screen(px_per_unit: f64) -> WriteOptions {
        WriteOptions {
            svg_unit: "px",
            px_per_unit,
            dpi: None,
            pt_per_unit: 0.75,
        }
    }
}

/// A drawing: size and items in user units, origin top-left, y down.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Canvas {
    /// Width in user units.
    pub width: f64,
    /// Height in user units.
    pub height: f64,
    /// Background fill; none leaves the page blank (white in PNG).
    pub background: Option<Rgb>,
    /// Items, drawn in order (later items on top).
    pub items: Vec<Item>,
}

impl Canvas {
    /// An empty canvas of `width` x `height` user units with no background.
    pub fn new(width: f64, height: f64) -> Canvas {
        Canvas {
            width,
            height,
            background: None,
            items: Vec::new(),
        }
    }

    /// Adds any item.
    pub fn push(&mut self, item: impl Into<Item>) {
        self.items.push(item.into());
    }

    /// Adds a single-ring polygon.
    pub fn polygon(&mut self, points: Vec<Pt>, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Polygon {
            rings: vec![points],
            fill,
            stroke,
        });
    }

    /// Adds a multi-ring even-odd polygon.
    pub fn rings(&mut self, rings: Vec<Vec<Pt>>, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Polygon {
            rings,
            fill,
            stroke,
        });
    }

    /// Adds an axis-aligned rectangle with top-left corner (x, y).
    pub fn rect(
        &mut self,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<Rgb>,
        stroke: Option<Stroke>,
    ) {
        self.polygon(
            vec![(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            fill,
            stroke,
        );
    }

    /// Adds an open polyline.
    pub fn polyline(&mut self, points: Vec<Pt>, stroke: Stroke) {
        self.items.push(Item::Polyline { points, stroke });
    }

    /// Adds a straight line from `a` to `b`.
    pub fn line(&mut self, a: Pt, b: Pt, stroke: Stroke) {
        self.polyline(vec![a, b], stroke);
    }

    /// Adds a circle.
    pub fn circle(&mut self, centre: Pt, radius: f64, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Circle {
            centre,
            radius,
            fill,
            stroke,
        });
    }

    /// Adds an unrotated text line.
    pub fn text(
        &mut self,
        pos: Pt,
        text: impl Into<String>,
        size: f64,
        anchor: Anchor,
        colour: Rgb,
    ) {
        self.push(Text::new(pos, text, size).anchor(anchor).colour(colour));
    }

    /// True when every colour on the canvas is grey (the PNG is then single-channel).
    pub fn is_greyscale(&self) -> bool {
        let s_ok = |s: &Option<Stroke>| s.is_none_or(|s| s.colour.is_grey());
        let f_ok = |f: &Option<Rgb>| f.is_none_or(|f| f.is_grey());
        f_ok(&self.background)
            && self.items.iter().all(|it| match it {
                Item::Polygon { fill, stroke, .. } => f_ok(fill) && s_ok(stroke),
                Item::Polyline { stroke, .. } => stroke.colour.is_grey(),
                Item::Circle { fill, stroke, .. } => f_ok(fill) && s_ok(stroke),
                Item::Text(t) => t.colour.is_grey(),
            })
    }

    /// An error unless the canvas's size is finite and positive.
    fn check_size(&self) -> Result<()> {
        if !(self.width.is_finite()
            && self.height.is_finite()
            && self.width > 0.0
            && self.height > 0.0)
        {
            bail!(
                "canvas size {} x {} is not positive",
                self.width,
                self.height
            );
        }
        Ok(())
    }

    /// Writes the canvas in the format given by the extension of `path` (.svg, .png, .pdf,
    /// case-insensitive), into the output set.
    pub fn write(&self, set: &OutputSet, path: &Path, opts: &WriteOptions) -> Result<()> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "svg" => self.write_svg(set, path, opts.svg_unit),
            "png" => self.write_png(set, path, opts.px_per_unit, opts.dpi),
            "pdf" => self.write_pdf_scaled(set, path, opts.pt_per_unit),
            "" => bail!(
                "{}: no file extension; use .svg, .png or .pdf",
                path.display()
            ),
            other => bail!(
                "{}: unsupported output format `.{other}`; use .svg, .png or .pdf",
                path.display()
            ),
        }
    }
}
