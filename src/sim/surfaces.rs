//! What the simulated stand is made of: the textures of the floor, the ChArUco board, the
//! A0 marker sheet and the robot's top plate, each a [`Surface`] in its own plane frame.

use crate::model::targets::board::BoardLayout;
use crate::sim::render::Surface;

/// Reflectance of black ink.
pub const INK: f32 = 0.04;
/// Reflectance of white paper.
pub const PAPER: f32 = 0.92;

/// The printed ChArUco board with a paper margin, in the board frame (OpenCV's: origin at
/// the top-left outer corner, x right, y down, metres).
pub struct BoardSurface {
    /// The layout to draw.
    pub layout: BoardLayout,
    /// Paper margin around the squares (m).
    pub margin_m: f64,
}

impl Surface for BoardSurface {
    fn shade(&self, u: f64, v: f64) -> Option<f32> {
        let (w, h) = self.layout.spec.size_m();
        let m = self.margin_m;
        if u < -m || v < -m || u > w + m || v > h + m {
            return None;
        }
        let black = match self.layout.is_black(u, v) {
            Some(b) => b,
            None => self.layout.spec.inverted,
        };
        Some(if black { INK } else { PAPER })
    }
}

/// A marker printed on a surface.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedMarker {
    /// Centre in the surface frame (m).
    pub centre_m: (f64, f64),
    /// Edge of the black square (m).
    pub size_m: f64,
    /// Counter-clockwise rotation from the surface x axis (deg); 0 = upright: the marker
    /// image's top edge faces the surface's +y.
    pub yaw_deg: f64,
    /// Full grid including the border, row 0 at the top, `true` = black.
    pub bits: Vec<Vec<bool>>,
}

/// A rectangle of uniform reflectance with markers on it, in a frame with x right and
/// y up (the sheet frame, or the robot's body frame for its top plate).
pub struct MarkerSurface {
    /// Extent of the rectangle: (u_min, v_min, u_max, v_max) in metres.
    pub extent_m: (f64, f64, f64, f64),
    /// Reflectance of the rectangle outside the markers.
    pub base: f32,
    /// White backing square drawn behind each marker, as a margin around it (m); 0 = none.
    pub backing_margin_m: f64,
    /// The markers.
    pub markers: Vec<PlacedMarker>,
    cache: Vec<(f64, f64, f64)>,
}

impl MarkerSurface {
    /// A rectangle with markers.
    pub fn new(
        extent_m: (f64, f64, f64, f64),
        base: f32,
        backing_margin_m: f64,
        markers: Vec<PlacedMarker>,
    ) -> Self {
        let cache = markers
            .iter()
            .map(|m| {
                let (s, c) = m.yaw_deg.to_radians().sin_cos();
                (c, s, 0.5 * m.size_m + backing_margin_m)
            })
            .collect();
        MarkerSurface {
            extent_m,
            base,
            backing_margin_m,
            markers,
            cache,
        }
    }
}

impl Surface for MarkerSurface {
    fn shade(&self, u: f64, v: f64) -> Option<f32> {
        let (u0, v0, u1, v1) = self.extent_m;
        if u < u0 || v < v0 || u > u1 || v > v1 {
            return None;
        }
        for (m, &(c, s, reach)) in self.markers.iter().zip(&self.cache) {
            let (du, dv) = (u - m.centre_m.0, v - m.centre_m.1);
            if du.abs() > reach * 1.5 || dv.abs() > reach * 1.5 {
                continue;
            }
            // Into the marker's own frame: a to the right, b up.
            let a = c * du + s * dv;
            let b = -s * du + c * dv;
            let half = 0.5 * m.size_m;
            if a.abs() < half && b.abs() < half {
                let n = m.bits.len();
                let col = (((a + half) / m.size_m * n as f64) as usize).min(n - 1);
                let row = (((half - b) / m.size_m * n as f64) as usize).min(n - 1);
                return Some(if m.bits[row][col] { INK } else { PAPER });
            }
            if a.abs() < reach && b.abs() < reach {
                return Some(PAPER);
            }
        }
        Some(self.base)
    }
}

/// The stand's floor: mid-grey with a faint smooth mottling and light tape marking the
/// outline of the measurement field, in the floor frame (m).
pub struct FloorSurface {
    /// Field size (m): the tape runs just outside [0, w] x [0, h].
    pub field_m: (f64, f64),
    /// Tape width (m); 0 = no tape.
    pub tape_m: f64,
}

impl Surface for FloorSurface {
    fn shade(&self, u: f64, v: f64) -> Option<f32> {
        let (w, h) = self.field_m;
        let t = self.tape_m;
        if t > 0.0 {
            let in_x = u > -t && u < w + t;
            let in_y = v > -t && v < h + t;
            let on_tape = in_x && in_y && (u < 0.0 || u > w || v < 0.0 || v > h);
            if on_tape {
                return Some(0.75);
            }
        }
        Some(0.40 + mottle(u, v))
    }
}

/// A faint smooth mottling of the floor (+-0.03 reflectance): bilinear interpolation in a
/// fixed 10 cm grid of hashed values, cheap enough to evaluate per sample.
fn mottle(u: f64, v: f64) -> f32 {
    let (gu, gv) = (u * 10.0, v * 10.0);
    let (i, j) = (gu.floor(), gv.floor());
    let (fu, fv) = ((gu - i) as f32, (gv - j) as f32);
    let h = |a: f64, b: f64| -> f32 {
        let mut z = (a as i64 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (b as i64 as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        z ^= z >> 29;
        z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z ^= z >> 32;
        (z & 0xFFFF) as f32 / 65535.0 * 0.06 - 0.03
    };
    let (a, b, c, d) = (h(i, j), h(i + 1.0, j), h(i, j + 1.0), h(i + 1.0, j + 1.0));
    let top = a + (b - a) * fu;
    let bot = c + (d - c) * fu;
    top + (bot - top) * fv
}
