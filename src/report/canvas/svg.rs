//! The SVG writer: one element per item, numbers trimmed, text in [`FONT_FAMILY`]; and
//! the canvas's SVG parsed by usvg, from which the PNG and PDF are made.

use super::font::font;
use super::{Anchor, Canvas, Item, Stroke, FONT_FAMILY};
use crate::io::OutputSet;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

/// `font-family` written into the SVG: the font, then a generic family for other viewers.
const SVG_FONT_FAMILY: &str = "'DejaVu Sans', sans-serif";

impl Canvas {
    /// The canvas as an SVG document: `width`/`height` carry `unit` ("mm" for print, "px"
    /// for plots) and the viewBox is in user units, so one user unit is one `unit`.
    /// Items with non-finite coordinates are skipped.
    pub fn to_svg(&self, unit: &str) -> String {
        self.svg_document(unit, true)
    }

    /// [`Canvas::to_svg`], with or without the background rectangle (rasters paint the
    /// background as their paper instead: one pass fewer over every pixel).
    pub(super) fn svg_document(&self, unit: &str, with_background: bool) -> String {
        let mut s = String::with_capacity(256 + 120 * self.items.len());
        let _ = writeln!(
            s,
            r#"<?xml version="1.0" encoding="UTF-8" standalone="no"?>"#
        );
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}{unit}" height="{h}{unit}" viewBox="0 0 {w} {h}">"#,
            w = num(self.width),
            h = num(self.height),
        );
        if let Some(bg) = self.background.filter(|_| with_background) {
            let _ = writeln!(
                s,
                r#"<rect x="0" y="0" width="{}" height="{}" fill="{}"/>"#,
                num(self.width),
                num(self.height),
                bg.hex()
            );
        }
        for item in self.items.iter().filter(|i| i.is_finite()) {
            svg_item(&mut s, item);
        }
        s.push_str("</svg>\n");
        s
    }

    /// Writes [`Canvas::to_svg`] to `path` into the output set.
    pub fn write_svg(&self, set: &OutputSet, path: &Path, unit: &str) -> Result<()> {
        self.check_size()
            .with_context(|| format!("{}", path.display()))?;
        let svg = self.to_svg(unit);
        set.write_with(path, |w| w.write_all(svg.as_bytes()).map_err(Into::into))
    }

    /// The canvas's SVG ([`Canvas::to_svg`] with one user unit per SVG pixel, so the tree
    /// needs no unit conversion; the background rectangle only `with_background`) parsed by
    /// usvg, text resolved against [`FONT_FAMILY`].
    pub(super) fn usvg_tree(&self, with_background: bool) -> Result<usvg::Tree> {
        self.check_size()?;
        let font = font()?;
        let opt = usvg::Options {
            font_family: FONT_FAMILY.to_string(),
            fontdb: Arc::clone(&font.db),
            ..usvg::Options::default()
        };
        usvg::Tree::from_str(&self.svg_document("px", with_background), &opt)
            .context("usvg cannot parse the canvas's own SVG")
    }
}

/// Appends one item's SVG element to `s` (empty paths and polylines are left out).
fn svg_item(s: &mut String, item: &Item) {
    match item {
        Item::Polygon {
            rings,
            fill,
            stroke,
        } => {
            let mut d = String::new();
            for r in rings.iter().filter(|r| r.len() >= 2) {
                for (i, p) in r.iter().enumerate() {
                    let _ = write!(
                        d,
                        "{}{} {} ",
                        if i == 0 { "M" } else { "L" },
                        num(p.0),
                        num(p.1)
                    );
                }
                d.push_str("Z ");
            }
            if d.is_empty() {
                return;
            }
            let _ = writeln!(
                s,
                r#"<path d="{}" fill="{}" fill-rule="evenodd"{}/>"#,
                d.trim_end(),
                fill.map_or("none".to_string(), |f| f.hex()),
                svg_stroke(stroke)
            );
        }
        Item::Polyline { points, stroke } => {
            if points.len() < 2 {
                return;
            }
            let pts: Vec<String> = points
                .iter()
                .map(|p| format!("{},{}", num(p.0), num(p.1)))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none"{}/>"#,
                pts.join(" "),
                svg_stroke(&Some(*stroke))
            );
        }
        Item::Circle {
            centre,
            radius,
            fill,
            stroke,
        } => {
            let _ = writeln!(
                s,
                r#"<circle cx="{}" cy="{}" r="{}" fill="{}"{}/>"#,
                num(centre.0),
                num(centre.1),
                num(radius.abs()),
                fill.map_or("none".to_string(), |f| f.hex()),
                svg_stroke(stroke)
            );
        }
        Item::Text(t) => {
            let anchor = match t.anchor {
                Anchor::Start => "start",
                Anchor::Middle => "middle",
                Anchor::End => "end",
            };
            let rot = if t.rotation_deg != 0.0 {
                format!(
                    r#" transform="rotate({} {} {})""#,
                    num(-t.rotation_deg),
                    num(t.pos.0),
                    num(t.pos.1)
                )
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" font-family="{}" font-size="{}" text-anchor="{}" fill="{}"{}>{}</text>"#,
                num(t.pos.0),
                num(t.pos.1),
                SVG_FONT_FAMILY,
                num(t.size),
                anchor,
                t.colour.hex(),
                rot,
                xml_escape(&t.text)
            );
        }
    }
}

/// A number for SVG: at most 4 decimals, no trailing zeros.
pub(super) fn num(v: f64) -> String {
    trim_num(format!("{v:.4}"))
}

/// A number for PDF: at most 3 decimals, no trailing zeros.
fn trim_num(s: String) -> String {
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

fn svg_stroke(stroke: &Option<Stroke>) -> String {
    match stroke {
        None => r#" stroke="none""#.to_string(),
        Some(s) => format!(
            r#" stroke="{}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round""#,
            s.colour.hex(),
            num(s.width)
        ),
    }
}

fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}
