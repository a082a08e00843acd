//! The A0 accuracy sheet: six ArUco markers of known sizes, positions and orientations
//! (calib/a0_sheet.toml), its validation, marker corner positions in the sheet frame, and
//! the printable sheet.
//!
//! # Sheet frame
//! Origin at the sheet's bottom-left corner, x along the width, y along the height, z out
//! of the printed face (metres). A marker's yaw is counter-clockwise from x viewed from
//! the printed face; yaw 0 = printed upright, the marker image's top edge facing +y.
//! Marker corners are in OpenCV order as printed: 0 top-left, 1 top-right, 2 bottom-right,
//! 3 bottom-left.

use anyhow::{anyhow, bail, Result};
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One marker of the sheet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetMarker {
    /// Marker id in the sheet's dictionary.
    pub id: i32,
    /// Edge of the black square (m).
    pub size_m: f64,
    /// Centre x in the sheet frame (m).
    pub x_m: f64,
    /// Centre y in the sheet frame (m).
    pub y_m: f64,
    /// Counter-clockwise rotation (deg); 0 = upright.
    pub yaw_deg: f64,
}

/// The sheet definition (a0_sheet.toml).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetSpec {
    /// Name printed on the sheet.
    pub name: String,
    /// OpenCV dictionary name.
    pub dictionary: String,
    /// Sheet width (m).
    pub width_m: f64,
    /// Sheet height (m).
    pub height_m: f64,
    /// How far the printed face lies above the floor when the sheet lies on it (m): the
    /// paper's or the card's thickness. The floor frame's z = 0 is the floor under the
    /// sheet, where the robot's wheels are; 0 when absent.
    #[serde(default)]
    pub thickness_m: f64,
    /// The markers.
    #[serde(rename = "marker")]
    pub markers: Vec<SheetMarker>,
}

impl SheetMarker {
    /// The corners of the black square in the sheet frame (m), OpenCV order as printed.
    pub fn corners_m(&self) -> [(f64, f64); 4] {
        marker_corners(self.x_m, self.y_m, self.size_m, self.yaw_deg)
    }
}

/// Corners (OpenCV order as printed) of a square marker of edge `size_m` centred at
/// (x, y), rotated counter-clockwise by `yaw_deg`, in a frame with y up.
pub fn marker_corners(x: f64, y: f64, size_m: f64, yaw_deg: f64) -> [(f64, f64); 4] {
    let h = 0.5 * size_m;
    let (s, c) = yaw_deg.to_radians().sin_cos();
    let f = |a: f64, b: f64| (x + c * a - s * b, y + s * a + c * b);
    [f(-h, h), f(h, h), f(h, -h), f(-h, -h)]
}

impl SheetSpec {
    /// A 1 m x 1 m sheet of 0.1 m DICT_4X4_50 markers, ids 0, 1, ..., upright, centred at
    /// `centres_m`: the unit tests' sheet.
    #[cfg(test)]
    pub fn unit_test_sheet(centres_m: &[(f64, f64)]) -> SheetSpec {
        SheetSpec {
            name: "t".into(),
            dictionary: "DICT_4X4_50".into(),
            width_m: 1.0,
            height_m: 1.0,
            thickness_m: 0.0,
            markers: centres_m
                .iter()
                .enumerate()
                .map(|(k, &(x_m, y_m))| SheetMarker {
                    id: k as i32,
                    size_m: 0.1,
                    x_m,
                    y_m,
                    yaw_deg: 0.0,
                })
                .collect(),
        }
    }

    /// Reads and validates a sheet file; errors name the file, the marker and the field.
    pub fn load(path: &Path) -> Result<SheetSpec> {
        let spec: SheetSpec = crate::io::load_toml(path)?;
        spec.validate()
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        Ok(spec)
    }

    /// Checks the definition: sizes positive, ids unique and in the dictionary, markers
    /// inside the sheet and not overlapping (each keeps a white quiet zone of one cell).
    pub fn validate(&self) -> Result<()> {
        let dict = crate::model::targets::dictionary::dictionary_by_name(&self.dictionary)
            .map_err(|e| anyhow!("field `dictionary`: {e}"))?;
        for (name, v) in [("width_m", self.width_m), ("height_m", self.height_m)] {
            if !(v.is_finite() && v > 0.0) {
                bail!("field `{name}`: must be a positive length in metres, found {v}");
            }
        }
        if !(self.thickness_m.is_finite() && (0.0..=0.05).contains(&self.thickness_m)) {
            bail!(
                "field `thickness_m`: must be 0 to 0.05 m (the sheet's face above the floor), found {}",
                self.thickness_m
            );
        }
        if self.markers.is_empty() {
            bail!("no [[marker]] entries");
        }
        let n = crate::model::targets::dictionary::dictionary_len(&dict) as i32;
        let cells = (dict.marker_size() + 2) as f64;
        for (i, m) in self.markers.iter().enumerate() {
            let what = format!("marker {} (entry {})", m.id, i + 1);
            if m.id < 0 || m.id >= n {
                bail!(
                    "{what}: field `id`: {} has ids 0..{}",
                    self.dictionary,
                    n - 1
                );
            }
            if let Some(j) = self.markers[..i].iter().position(|o| o.id == m.id) {
                bail!(
                    "{what}: field `id`: id {} is used twice (entries {} and {})",
                    m.id,
                    j + 1,
                    i + 1
                );
            }
            for (name, v) in [
                ("size_m", m.size_m),
                ("x_m", m.x_m),
                ("y_m", m.y_m),
                ("yaw_deg", m.yaw_deg),
            ] {
                if !v.is_finite() {
                    bail!("{what}: field `{name}` is not a finite number");
                }
            }
            if m.size_m <= 0.0 {
                bail!("{what}: field `size_m` must be positive");
            }
            for (x, y) in m.corners_m() {
                if x < 0.0 || y < 0.0 || x > self.width_m || y > self.height_m {
                    bail!(
                        "{what}: reaches outside the {:.3} x {:.3} m sheet (corner at {x:.3}, {y:.3} m)",
                        self.width_m,
                        self.height_m
                    );
                }
            }
        }
        for (i, a) in self.markers.iter().enumerate() {
            for b in &self.markers[..i] {
                let quiet = (a.size_m / cells).max(b.size_m / cells);
                if squares_closer_than(a, b, quiet) {
                    bail!(
                        "marker {} overlaps marker {} (or leaves less than one cell, {:.0} mm, of white between them)",
                        a.id,
                        b.id,
                        quiet * 1000.0
                    );
                }
            }
        }
        Ok(())
    }

    /// The marker with this id.
    pub fn marker(&self, id: i32) -> Option<&SheetMarker> {
        self.markers.iter().find(|m| m.id == id)
    }

    /// A copy of the sheet with its printed layout scaled by `factor` about the origin
    /// (positions and sizes), as a mis-scaled print would be.
    pub fn scaled(&self, factor: f64) -> SheetSpec {
        let mut s = self.clone();
        s.width_m *= factor;
        s.height_m *= factor;
        for m in &mut s.markers {
            m.size_m *= factor;
            m.x_m *= factor;
            m.y_m *= factor;
        }
        s
    }
}

/// Whether the squares of two markers come closer than `gap` (separating axis test on
/// the squares grown by `gap / 2`).
fn squares_closer_than(a: &SheetMarker, b: &SheetMarker, gap: f64) -> bool {
    let pa = marker_corners(a.x_m, a.y_m, a.size_m + gap, a.yaw_deg);
    let pb = marker_corners(b.x_m, b.y_m, b.size_m + gap, b.yaw_deg);
    for poly in [&pa, &pb] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let axis = (-(q.1 - p.1), q.0 - p.0);
            let proj = |pts: &[(f64, f64); 4]| {
                let v: Vec<f64> = pts.iter().map(|t| t.0 * axis.0 + t.1 * axis.1).collect();
                (
                    v.iter().cloned().fold(f64::INFINITY, f64::min),
                    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                )
            };
            let (a0, a1) = proj(&pa);
            let (b0, b1) = proj(&pb);
            if a1 < b0 || b1 < a0 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_sheet() -> SheetSpec {
        SheetSpec::load(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/calib/a0_sheet.toml"
        )))
        .unwrap()
    }

    #[test]
    fn default_sheet_is_valid() {
        let s = default_sheet();
        assert_eq!(s.markers.len(), 6);
        let sizes: std::collections::BTreeSet<i64> = s
            .markers
            .iter()
            .map(|m| (m.size_m * 1000.0) as i64)
            .collect();
        assert!(sizes.len() >= 2);
    }

    #[test]
    fn corners_follow_the_frame_convention() {
        // Upright 0.2 m marker at (1, 1): top-left corner up-left of the centre.
        let c = marker_corners(1.0, 1.0, 0.2, 0.0);
        assert_eq!(c[0], (0.9, 1.1));
        assert_eq!(c[2], (1.1, 0.9));
        // Rotated 90 deg counter-clockwise: the top edge now faces -x.
        let c = marker_corners(0.0, 0.0, 2.0, 90.0);
        assert!(
            (c[0].0 + 1.0).abs() < 1e-12 && (c[0].1 + 1.0).abs() < 1e-12,
            "{:?}",
            c[0]
        );
        assert!(
            (c[1].0 + 1.0).abs() < 1e-12 && (c[1].1 - 1.0).abs() < 1e-12,
            "{:?}",
            c[1]
        );
    }

    #[test]
    fn validation_names_the_marker() {
        let mut s = default_sheet();
        s.markers[3].id = s.markers[1].id;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("used twice"), "{e}");
        let mut s = default_sheet();
        s.markers[2].x_m = s.markers[0].x_m + 0.05;
        s.markers[2].y_m = s.markers[0].y_m + 0.05;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("overlaps"), "{e}");
        let mut s = default_sheet();
        s.markers[5].x_m = 0.83;
        let e = s.validate().unwrap_err().to_string();
        assert!(
            e.contains(&format!("marker {}", s.markers[5].id)) && e.contains("outside"),
            "{e}"
        );
        let mut s = default_sheet();
        s.markers[0].id = 50;
        assert!(s.validate().unwrap_err().to_string().contains("field `id`"));
    }
}
