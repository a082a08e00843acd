//! The ChArUco calibration board: its definition file (board.toml), validation, the exact
//! layout of squares and markers (shared by the OpenCV board object, the printable board
//! and the simulator's renderer, so all three agree), and the OpenCV `CharucoBoard`.
//!
//! # Board frame
//! As in OpenCV 4.6: origin at the board's top-left outer corner as printed, x to the
//! right along the `squares_x` columns, y down along the `squares_y` rows, metres. The
//! top-left square is black. ChArUco corner `k` is the inner corner
//! ((i + 1) square_m, (j + 1) square_m) with k = j (squares_x - 1) + i.
//!
//! `legacy_pattern = true` reproduces boards made by OpenCV before 4.6 with an even number
//! of rows, whose top-left square is white (markers shifted by one square).

use anyhow::{anyhow, bail, Result};
use opencv::aruco::{CharucoBoard, Dictionary};
use opencv::core::{Point3f, Ptr, Vector};
use opencv::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// A ChArUco board definition as read from board.toml.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoardSpec {
    /// OpenCV predefined dictionary name, e.g. "DICT_5X5_100".
    pub dictionary: String,
    /// Squares along x (columns).
    pub squares_x: u32,
    /// Squares along y (rows).
    pub squares_y: u32,
    /// Edge of one chessboard square (m).
    pub square_m: f64,
    /// Edge of one marker's black square (m).
    pub marker_m: f64,
    /// Printed with black and white swapped.
    #[serde(default)]
    pub inverted: bool,
    /// Board made by OpenCV before 4.6 with an even number of rows.
    #[serde(default)]
    pub legacy_pattern: bool,
}

/// A marker of the board layout.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardMarker {
    /// Marker id.
    pub id: i32,
    /// Top-left corner of the marker's black square in the board frame (m).
    pub top_left_m: (f64, f64),
    /// Full marker grid including the border, row 0 at the top, `true` = black.
    pub bits: Vec<Vec<bool>>,
}

/// The printed layout of a board: plain data, shared by printing and rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardLayout {
    /// The definition it was built from.
    pub spec: BoardSpec,
    /// Markers in id order.
    pub markers: Vec<BoardMarker>,
    /// Marker index of each square in row-major order, -1 for a square without a marker.
    pub square_marker: Vec<i32>,
}

/// A validated board with its layout and OpenCV objects.
pub struct Board {
    /// The definition it was built from.
    pub spec: BoardSpec,
    /// The printed layout.
    pub layout: BoardLayout,
    /// Dictionary restricted to the board's marker ids.
    pub dictionary: Ptr<Dictionary>,
    /// The OpenCV ChArUco board with this layout.
    pub cv_board: Ptr<CharucoBoard>,
    /// The same markers as a plain OpenCV marker board (for refineDetectedMarkers).
    pub cv_marker_board: Ptr<opencv::aruco::Board>,
    /// For each ChArUco corner, the adjacent markers and which of their corners touches
    /// it: (marker id, corner index) pairs. The ChArUco corner is the midpoint of the two.
    pub corner_neighbours: Vec<Vec<(i32, usize)>>,
}

impl BoardSpec {
    /// Reads and validates board.toml; errors name the file and field.
    pub fn load(path: &Path) -> Result<BoardSpec> {
        let spec: BoardSpec = crate::io::load_toml(path)?;
        spec.validate()
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        Ok(spec)
    }

    /// Checks the definition; the error names the offending field.
    pub fn validate(&self) -> Result<()> {
        let d = crate::model::targets::dictionary::dictionary_by_name(&self.dictionary)
            .map_err(|e| anyhow!("field `dictionary`: {e}"))?;
        if self.squares_x < 2 || self.squares_y < 2 {
            bail!("fields `squares_x`, `squares_y`: a ChArUco board needs at least 2 x 2 squares");
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            bail!(
                "field `square_m`: must be a positive length in metres, found {}",
                self.square_m
            );
        }
        if !(self.marker_m.is_finite() && self.marker_m > 0.0) {
            bail!(
                "field `marker_m`: must be a positive length in metres, found {}",
                self.marker_m
            );
        }
        if self.marker_m >= self.square_m {
            bail!(
                "field `marker_m`: the marker ({} m) must be smaller than the square (`square_m` = {} m)",
                self.marker_m,
                self.square_m
            );
        }
        let n = self.n_markers();
        if n > crate::model::targets::dictionary::dictionary_len(&d) {
            bail!(
                "field `dictionary`: {} has {} markers, the board needs {n}",
                self.dictionary,
                crate::model::targets::dictionary::dictionary_len(&d)
            );
        }
        Ok(())
    }

    /// Number of markers on the board.
    pub fn n_markers(&self) -> usize {
        (self.squares_x * self.squares_y / 2) as usize
    }

    /// Number of inner (ChArUco) corners.
    pub fn n_corners(&self) -> usize {
        ((self.squares_x - 1) * (self.squares_y - 1)) as usize
    }

    /// Whether square (i, j) (column, row from the top) holds a marker.
    pub fn has_marker(&self, i: u32, j: u32) -> bool {
        let shifted = self.legacy_pattern && self.squares_y.is_multiple_of(2);
        ((i + j) % 2 == 1) != shifted
    }

    /// Board size (m): (width, height).
    pub fn size_m(&self) -> (f64, f64) {
        (
            self.squares_x as f64 * self.square_m,
            self.squares_y as f64 * self.square_m,
        )
    }

    /// Position of ChArUco corner `id` in the board frame (m).
    pub fn corner_m(&self, id: usize) -> (f64, f64) {
        let nx = (self.squares_x - 1) as usize;
        let (i, j) = (id % nx, id / nx);
        (
            (i + 1) as f64 * self.square_m,
            (j + 1) as f64 * self.square_m,
        )
    }
}

impl Board {
    /// Builds the layout and OpenCV board for a validated definition.
    pub fn new(spec: BoardSpec) -> Result<Board> {
        spec.validate()?;
        let base = crate::model::targets::dictionary::dictionary_by_name(&spec.dictionary)?;
        let dictionary =
            crate::model::targets::dictionary::sub_dictionary(&base, spec.n_markers())?;
        let diff = 0.5 * (spec.square_m - spec.marker_m);
        let mut markers = Vec::with_capacity(spec.n_markers());
        let mut square_marker = Vec::with_capacity((spec.squares_x * spec.squares_y) as usize);
        for j in 0..spec.squares_y {
            for i in 0..spec.squares_x {
                if !spec.has_marker(i, j) {
                    square_marker.push(-1);
                } else {
                    let id = markers.len() as i32;
                    square_marker.push(id);
                    markers.push(BoardMarker {
                        id,
                        top_left_m: (
                            i as f64 * spec.square_m + diff,
                            j as f64 * spec.square_m + diff,
                        ),
                        bits: crate::model::targets::dictionary::marker_bits(&dictionary, id)?,
                    });
                }
            }
        }
        let mut cv_board = CharucoBoard::create(
            spec.squares_x as i32,
            spec.squares_y as i32,
            spec.square_m as f32,
            spec.marker_m as f32,
            &dictionary,
        )?;
        // Set the marker layout explicitly (OpenCV 4.6 has no legacy flag) and the
        // nearest-marker tables that corner interpolation relies on.
        let mut obj = Vector::<Vector<Point3f>>::new();
        for m in &markers {
            let (x, y) = m.top_left_m;
            let s = spec.marker_m;
            let quad: Vector<Point3f> = [(x, y), (x + s, y), (x + s, y + s), (x, y + s)]
                .iter()
                .map(|&(a, b)| Point3f::new(a as f32, b as f32, 0.0))
                .collect();
            obj.push(quad);
        }
        let cv_marker_board = opencv::aruco::Board::create(
            &obj,
            &dictionary,
            &Vector::<i32>::from_iter(0..markers.len() as i32),
        )?;
        cv_board.set_obj_points(obj);
        cv_board.set_ids((0..markers.len() as i32).collect());
        let (near_idx, near_corner) = nearest_markers(&spec, &markers);
        let corner_neighbours = near_idx
            .iter()
            .zip(near_corner.iter())
            .map(|(ids, cs)| {
                ids.iter()
                    .zip(cs.iter())
                    .map(|(m, c)| (m, c as usize))
                    .collect()
            })
            .collect();
        cv_board.set_nearest_marker_idx(near_idx);
        cv_board.set_nearest_marker_corners(near_corner);
        Ok(Board {
            layout: BoardLayout {
                spec: spec.clone(),
                markers,
                square_marker,
            },
            spec,
            dictionary,
            cv_board,
            cv_marker_board,
            corner_neighbours,
        })
    }

    /// Loads board.toml and builds the board.
    pub fn load(path: &Path) -> Result<Board> {
        Board::new(BoardSpec::load(path)?)
    }
}

impl BoardLayout {
    /// Whether the printed board is black at (u, v) in the board frame (m); `None` outside
    /// the squares. Accounts for `inverted`.
    pub fn is_black(&self, u: f64, v: f64) -> Option<bool> {
        let s = &self.spec;
        let (w, h) = s.size_m();
        if !(0.0..w).contains(&u) || !(0.0..h).contains(&v) {
            return None;
        }
        let i = (u / s.square_m) as u32;
        let j = (v / s.square_m) as u32;
        let id = self.square_marker[(j * s.squares_x + i) as usize];
        let black = if id >= 0 {
            let diff = 0.5 * (s.square_m - s.marker_m);
            let (du, dv) = (
                u - i as f64 * s.square_m - diff,
                v - j as f64 * s.square_m - diff,
            );
            if du >= 0.0 && dv >= 0.0 && du < s.marker_m && dv < s.marker_m {
                let bits = &self.markers[id as usize].bits;
                let n = bits.len() as f64;
                let c = ((du / s.marker_m * n) as usize).min(bits.len() - 1);
                let r = ((dv / s.marker_m * n) as usize).min(bits.len() - 1);
                bits[r][c]
            } else {
                false
            }
        } else {
            true
        };
        Some(black != s.inverted)
    }
}

/// For each ChArUco corner, the markers adjacent to it and which of their corners is
/// nearest (the tables OpenCV's `interpolateCornersCharuco` uses).
fn nearest_markers(
    spec: &BoardSpec,
    markers: &[BoardMarker],
) -> (Vector<Vector<i32>>, Vector<Vector<i32>>) {
    let mut idx = Vector::<Vector<i32>>::new();
    let mut corners = Vector::<Vector<i32>>::new();
    let half = 0.5 * spec.marker_m;
    for k in 0..spec.n_corners() {
        let (cx, cy) = spec.corner_m(k);
        let dists: Vec<f64> = markers
            .iter()
            .map(|m| (m.top_left_m.0 + half - cx).hypot(m.top_left_m.1 + half - cy))
            .collect();
        let min = dists.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut vi = Vector::<i32>::new();
        let mut vc = Vector::<i32>::new();
        for (mi, m) in markers.iter().enumerate() {
            if dists[mi] <= min + 1e-6 * spec.square_m {
                let (x, y) = m.top_left_m;
                let s = spec.marker_m;
                let quad = [(x, y), (x + s, y), (x + s, y + s), (x, y + s)];
                let best = (0..4)
                    .min_by(|&a, &b| {
                        let da = (quad[a].0 - cx).hypot(quad[a].1 - cy);
                        let db = (quad[b].0 - cx).hypot(quad[b].1 - cy);
                        da.total_cmp(&db)
                    })
                    .unwrap_or(0);
                vi.push(mi as i32);
                vc.push(best as i32);
            }
        }
        idx.push(vi);
        corners.push(vc);
    }
    (idx, corners)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(sx: u32, sy: u32, legacy: bool) -> BoardSpec {
        BoardSpec {
            dictionary: "DICT_4X4_50".into(),
            squares_x: sx,
            squares_y: sy,
            square_m: 0.06,
            marker_m: 0.045,
            inverted: false,
            legacy_pattern: legacy,
        }
    }

    #[test]
    fn layout_matches_opencv_46() {
        // OpenCV's own CharucoBoard::create, untouched, for comparison.
        for (sx, sy) in [(9, 7), (4, 5), (5, 4)] {
            let s = spec(sx, sy, false);
            let b = Board::new(s.clone()).unwrap();
            let d = crate::model::targets::dictionary::sub_dictionary(
                &crate::model::targets::dictionary::dictionary_by_name("DICT_4X4_50").unwrap(),
                s.n_markers(),
            )
            .unwrap();
            let cv = CharucoBoard::create(sx as i32, sy as i32, 0.06, 0.045, &d).unwrap();
            let op = cv.obj_points();
            assert_eq!(op.len(), b.layout.markers.len());
            for (m, q) in b.layout.markers.iter().zip(op.iter()) {
                let c0 = q.get(0).unwrap();
                assert!(
                    (c0.x as f64 - m.top_left_m.0).abs() < 1e-6
                        && (c0.y as f64 - m.top_left_m.1).abs() < 1e-6
                );
            }
            assert_eq!(cv.nearest_marker_idx().len(), s.n_corners());
            for (k, (a, b2)) in cv
                .nearest_marker_idx()
                .iter()
                .zip(b.cv_board.nearest_marker_idx().iter())
                .enumerate()
            {
                assert_eq!(a.to_vec(), b2.to_vec(), "corner {k}");
            }
            for (a, b2) in cv
                .nearest_marker_corners()
                .iter()
                .zip(b.cv_board.nearest_marker_corners().iter())
            {
                assert_eq!(a.to_vec(), b2.to_vec());
            }
            for (k, p) in cv.chessboard_corners().iter().enumerate() {
                let (x, y) = s.corner_m(k);
                assert!((p.x as f64 - x).abs() < 1e-6 && (p.y as f64 - y).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn legacy_pattern_shifts_even_rows_only() {
        assert!(!spec(5, 4, false).has_marker(0, 0));
        assert!(spec(5, 4, true).has_marker(0, 0));
        assert!(!spec(5, 5, true).has_marker(0, 0));
        let b = Board::new(spec(5, 4, true)).unwrap();
        assert_eq!(b.layout.markers[0].top_left_m, (0.0075, 0.0075));
        // Top-left square is white with a marker, so its centre region is a marker bit.
        assert_eq!(b.layout.is_black(0.001, 0.001), Some(false));
        let n = Board::new(spec(5, 4, false)).unwrap();
        assert_eq!(n.layout.is_black(0.001, 0.001), Some(true));
    }

    #[test]
    fn validation_names_fields() {
        let mut s = spec(9, 7, false);
        s.marker_m = 0.07;
        assert!(s
            .validate()
            .unwrap_err()
            .to_string()
            .contains("field `marker_m`"));
        let mut s = spec(9, 7, false);
        s.dictionary = "DICT_FOO".into();
        assert!(s
            .validate()
            .unwrap_err()
            .to_string()
            .contains("unknown dictionary `DICT_FOO`"));
        let mut s = spec(20, 20, false);
        s.dictionary = "DICT_4X4_50".into();
        assert!(s.validate().unwrap_err().to_string().contains("needs 200"));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.toml");
        std::fs::write(&p, "dictionary = \"DICT_4X4_50\"\nsquares_x = 5\n").unwrap();
        let e = BoardSpec::load(&p).unwrap_err().to_string();
        assert!(e.contains("b.toml") && e.contains("squares_y"), "{e}");
    }
}
