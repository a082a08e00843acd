//! Sub-pixel marker corners from the marker's four edges: the edge is located at many
//! points along each side (by the area under the intensity profile across it), a line
//! is fitted to each side, and the corners are the intersections of adjacent lines.
//!
//! cornerSubPix, which OpenCV's aruco offers, looks only at a small square window around
//! each corner; on the L-shaped outer corner of a marker that is rotated in the image it
//! is biased (by ~0.1 px, a rotation error of ~0.2 deg on a 55 px marker that changes
//! sign with the marker's angle). An edge is measured along its whole length instead,
//! and the area under a profile across a step edge fixes the step's position exactly for
//! pixel-area sampling and any symmetric blur.
//!
//! A moving robot smears its marker over the exposure: an edge across the motion becomes
//! a ramp whose centre is the edge's mid-exposure position, which the area method finds as
//! long as the profile holds the whole ramp. The final pass therefore checks that every
//! profile is flat at both ends; where too many are not (blur wider than the profile can
//! hold, or an edge crossed by something), the marker is [`EdgeFit::Untrusted`] and is
//! not used, rather than measured wrong.
//!
//! With a camera, the edge points are undistorted before the lines are fitted (a straight
//! edge is curved in the distorted image by up to a few tenths of a pixel over a marker),
//! and the corners are mapped back into the distorted image.

use crate::detect::rays::PointUndistorter;
use anyhow::Result;
use opencv::core::{Mat, Point2d};
use opencv::prelude::*;

/// What the edge refinement made of a marker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeFit {
    /// The refined corners (pixels of the image given, OpenCV order).
    Corners([(f64, f64); 4]),
    /// The marker is too small in the image (or the image is not 8-bit grey) for its
    /// edges to be measured: another refinement may be used.
    Unmeasurable,
    /// The edges were measured but cannot be trusted: too few edge points (an edge hidden,
    /// out of the image or too close to its border to be measured), profiles not flat at
    /// their ends (blur wider than a profile, something crossing the edge), a corner
    /// moved by more than a cell, or a corner outside the image (the black square cut by
    /// the image border). The marker should not be used.
    Untrusted,
}

/// Largest difference between the means of a profile's last three samples and of the
/// three before them (at either end), as a fraction of the edge contrast, for the profile
/// to count as flat there: the whole edge ramp lies inside the profile.
const END_FLATNESS: f64 = 0.05;

/// Profiles shorter than this on each side of the edge (px) are too short to tell a
/// clipped ramp from the optical blur of a sharp edge, and are not checked (markers with
/// cells under 7.5 px: the check works from 1080p for the stand's robot marker).
const MIN_CHECKED_REACH_PX: f64 = 3.0;

/// Largest fraction of a side's profiles that may fail the end-flatness check.
const MAX_CLIPPED_FRACTION: f64 = 0.25;

/// Where the image border cuts a profile on its outer side (a whole marker next to the
/// border, its white margin cut), the profile is used up to the border if it still
/// reaches this far (px) beyond the side (or its full reach, if shorter): room for the
/// blurred edge ramp and the flat end the check needs (about 2 px at the stand's 0.7 px
/// optical blur, and 1.5 px).
const MIN_OUTER_REACH_PX: f64 = 2.5;

/// Whether a marker of `cells` cells a side, `side_px` long, has edge profiles too short
/// for the flat-end check (under `MIN_CHECKED_REACH_PX` each side): the markers whose
/// profiles may not hold the whole blurred edge ramp, and the only ones
/// [`EdgeRefiner::set_outer_reach_cells`] lengthens.
pub fn profiles_are_short(side_px: f64, cells: usize) -> bool {
    inner_reach_px(side_px / cells.max(1) as f64) < MIN_CHECKED_REACH_PX
}

/// How far (px) the edge profiles of a marker with `cell_px` cells reach into it from
/// each side (and, unless lengthened, beyond it): 0.4 of a cell, within 1.5-8 px.
fn inner_reach_px(cell_px: f64) -> f64 {
    (0.4 * cell_px).clamp(1.5, 8.0)
}

/// Reusable buffers of the edge refinement (no allocation per frame once warm).
#[derive(Default)]
pub struct EdgeRefiner {
    /// The profiles' reach beyond the side (cells) where they are short (see
    /// [`profiles_are_short`]); None: as far as inside (0.4 of a cell).
    outer_reach_cells: Option<f64>,
    points: Vec<Point2d>,
    counts: [usize; 4],
    normalized: Vec<Point2d>,
    profile: Vec<f64>,
}

/// Total least squares line through points: (centroid, unit direction).
fn fit_line(p: &[Point2d]) -> Option<((f64, f64), (f64, f64))> {
    if p.len() < 3 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q.x, a.1 + q.y));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in p {
        let (dx, dy) = (q.x - mx, q.y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(((mx, my), (theta.cos(), theta.sin())))
}

fn intersect(a: ((f64, f64), (f64, f64)), b: ((f64, f64), (f64, f64))) -> Option<(f64, f64)> {
    let ((px, py), (dx, dy)) = a;
    let ((qx, qy), (ex, ey)) = b;
    let den = dx * ey - dy * ex;
    if den.abs() < 1e-9 {
        return None;
    }
    let t = ((qx - px) * ey - (qy - py) * ex) / den;
    Some((px + t * dx, py + t * dy))
}

/// An 8-bit grey image without row padding, sampled bilinearly.
struct Grey<'a> {
    data: &'a [u8],
    w: usize,
    h: usize,
}

impl Grey<'_> {
    /// The bilinear sample at (x, y); `None` outside the image (beyond the centres of its
    /// last column and row).
    #[inline]
    fn sample(&self, x: f64, y: f64) -> Option<f64> {
        self.holds((x, y)).then(|| self.sample_inside((x, y)))
    }

    /// Whether [`Grey::sample`] gives a value at `p`.
    #[inline]
    fn holds(&self, p: (f64, f64)) -> bool {
        self.w >= 2
            && self.h >= 2
            && (0.0..=(self.w - 1) as f64).contains(&p.0)
            && (0.0..=(self.h - 1) as f64).contains(&p.1)
    }

    /// [`Grey::sample`] at a point it [`Grey::holds`] (the same value, no range checks).
    #[inline]
    fn sample_inside(&self, (x, y): (f64, f64)) -> f64 {
        let (w, h) = (self.w, self.h);
        let (i, j) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
        let (fx, fy) = (x - i as f64, y - j as f64);
        let row = &self.data[j * w + i..(j + 1) * w + i + 2];
        let (a, b) = (row[0] as f64, row[1] as f64);
        let (c, d) = (row[w] as f64, row[w + 1] as f64);
        (a + (b - a) * fx) * (1.0 - fy) + (c + (d - c) * fx) * fy
    }
}

/// What one intensity profile across a side says about its edge.
enum Across {
    /// Too little contrast between its ends: no edge (not counted).
    NoEdge,
    /// Not flat at an end: the edge ramp may be clipped (counted, not used).
    Clipped,
    /// The edge at this offset (px) along the outward normal.
    At(f64),
}

impl EdgeRefiner {
    /// Lets the profiles of markers whose profiles are short (see [`profiles_are_short`])
    /// reach `cells` of a cell beyond the side, into the white margin, instead of the 0.4
    /// they reach inside (None: symmetric, the default). The read-out estimate compares
    /// both (docs/conventions.md, "Rolling shutter").
    pub fn set_outer_reach_cells(&mut self, cells: Option<f64>) {
        self.outer_reach_cells = cells;
    }

    /// Refines the four corners (pixels of `gray`, OpenCV order, clockwise on screen) of
    /// a marker whose printed grid has `cells` cells per side including the border.
    /// `offset` is the position of `gray` in the full image and `camera` (if given)
    /// undistorts the edge points. With `check_ends` (a pass started from corners already
    /// on the edges), profiles that are not flat at both ends are left out, and a side
    /// losing more than a quarter of them makes the fit untrusted.
    ///
    /// Next to the image border (a whole marker, its white margin cut), the profiles of
    /// the side facing the border end at the border: they are used as long as they reach
    /// `MIN_OUTER_REACH_PX` beyond the side, and checked like the others.
    pub fn refine(
        &mut self,
        gray: &Mat,
        corners: &[(f64, f64); 4],
        cells: usize,
        offset: (i32, i32),
        camera: Option<&PointUndistorter>,
        check_ends: bool,
    ) -> Result<EdgeFit> {
        let (w, h) = (gray.cols() as usize, gray.rows() as usize);
        if !gray.is_continuous() || gray.typ() != opencv::core::CV_8UC1 {
            return Ok(EdgeFit::Unmeasurable);
        }
        let img = Grey {
            data: gray.data_bytes()?,
            w,
            h,
        };
        self.points.clear();
        for k in 0..4 {
            let start = self.points.len();
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let Some((measured, clipped)) = self.side_points(&img, a, b, cells, offset, check_ends)
            else {
                return Ok(EdgeFit::Unmeasurable);
            };
            self.counts[k] = self.points.len() - start;
            if self.counts[k] < 5 || clipped as f64 > MAX_CLIPPED_FRACTION * measured as f64 {
                return Ok(EdgeFit::Untrusted);
            }
        }
        self.corners_from_points(corners, cells, offset, camera, (w, h))
    }

    /// Locates the edge of the side from corner `a` to corner `b` at every pixel along it
    /// (away from the corners) and appends the edge points (full-image pixels) to
    /// `points`. Returns the profiles measured and those clipped, or `None` when the side
    /// is too short for its edge to be measured.
    fn side_points(
        &mut self,
        img: &Grey,
        a: (f64, f64),
        b: (f64, f64),
        cells: usize,
        offset: (i32, i32),
        check_ends: bool,
    ) -> Option<(usize, usize)> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        let cell = len / cells as f64;
        if len < 12.0 || cell < 2.0 {
            return None;
        }
        let (ux, uy) = (dx / len, dy / len);
        // Outward normal of a clockwise (on screen) polygon.
        let (nx, ny) = (uy, -ux);
        let reach = inner_reach_px(cell);
        let outer = match self.outer_reach_cells {
            Some(f) if reach < MIN_CHECKED_REACH_PX => (f * cell).clamp(reach, 8.0),
            _ => reach,
        };
        let margin = 0.8 * cell;
        let n_prof = ((reach + outer) / 0.25) as usize + 1;
        // A profile cut by the image border on its outer side is used if it still holds
        // the whole inner reach and MIN_OUTER_REACH_PX beyond the side.
        let n_min = ((reach + MIN_OUTER_REACH_PX.min(outer)) / 0.25) as usize + 1;
        let check = check_ends && reach >= MIN_CHECKED_REACH_PX;
        let (mut measured, mut clipped) = (0usize, 0usize);
        let mut t = margin;
        while t <= len - margin {
            let (px, py) = (a.0 + ux * t, a.1 + uy * t);
            t += 1.0;
            let n = self.sample_profile(img, (px, py), (nx, ny), reach, n_prof);
            if n < n_min {
                // The inside (the marker) or too much of the outside is out of the image.
                continue;
            }
            let end = -reach + 0.25 * (n - 1) as f64;
            match edge_across(&self.profile, reach, check) {
                Across::NoEdge => {}
                Across::Clipped => {
                    measured += 1;
                    clipped += 1;
                }
                Across::At(e) => {
                    measured += 1;
                    if e > -reach + 0.5 && e < end - 0.5 {
                        self.points.push(Point2d::new(
                            px + nx * e + offset.0 as f64,
                            py + ny * e + offset.1 as f64,
                        ));
                    }
                }
            }
        }
        Some((measured, clipped))
    }

    /// Samples up to `n_prof` points every 0.25 px along the normal `n` through `p`,
    /// from -`reach`, into `profile`, stopping where the profile leaves the image;
    /// returns the number sampled (0 when its inner end is out of the image).
    fn sample_profile(
        &mut self,
        img: &Grey,
        p: (f64, f64),
        n: (f64, f64),
        reach: f64,
        n_prof: usize,
    ) -> usize {
        self.profile.clear();
        let at = |s: usize| {
            let o = -reach + 0.25 * s as f64;
            (p.0 + n.0 * o, p.1 + n.1 * o)
        };
        if n_prof > 0 && img.holds(at(0)) && img.holds(at(n_prof - 1)) {
            // Both ends inside: so is every sample between them (each coordinate is
            // monotone in s, rounding included), and none needs its bounds checked.
            self.profile
                .extend((0..n_prof).map(|s| img.sample_inside(at(s))));
            return n_prof;
        }
        for s in 0..n_prof {
            let (x, y) = at(s);
            match img.sample(x, y) {
                Some(v) => self.profile.push(v),
                None => break,
            }
        }
        self.profile.len()
    }

    /// The corners from the edge points of the four sides (`counts` of `points` each):
    /// lines fitted in undistorted coordinates (with a camera), intersected, and mapped
    /// back into pixels of the image given (`size` wide and high). A corner moved by more
    /// than a cell from `corners`, or outside the image, makes the fit untrusted.
    fn corners_from_points(
        &mut self,
        corners: &[(f64, f64); 4],
        cells: usize,
        offset: (i32, i32),
        camera: Option<&PointUndistorter>,
        size: (usize, usize),
    ) -> Result<EdgeFit> {
        // Into undistorted coordinates, where the edges are straight.
        let pts: &[Point2d] = match camera {
            Some(cam) => {
                cam.undistort(&self.points, &mut self.normalized)?;
                &self.normalized
            }
            None => &self.points,
        };
        let mut lines = [((0.0, 0.0), (0.0, 0.0)); 4];
        let mut s = 0;
        for (k, line) in lines.iter_mut().enumerate() {
            let seg = &pts[s..s + self.counts[k]];
            s += self.counts[k];
            let Some(l) = fit_line(seg) else {
                return Ok(EdgeFit::Untrusted);
            };
            *line = l;
        }
        let mut out = [(0.0, 0.0); 4];
        for k in 0..4 {
            // Corner k joins side k-1 (corner k-1 -> k) and side k (corner k -> k+1).
            let Some(p) = intersect(lines[(k + 3) % 4], lines[k]) else {
                return Ok(EdgeFit::Untrusted);
            };
            let px = match camera {
                Some(cam) => cam.camera().project_normalized(p.0, p.1),
                None => p,
            };
            out[k] = (px.0 - offset.0 as f64, px.1 - offset.1 as f64);
        }
        // A refinement that moved a corner by more than a cell is not trusted.
        for k in 0..4 {
            let side = (corners[(k + 1) % 4].0 - corners[k].0)
                .hypot(corners[(k + 1) % 4].1 - corners[k].1);
            if (out[k].0 - corners[k].0).hypot(out[k].1 - corners[k].1) > side / cells as f64 {
                return Ok(EdgeFit::Untrusted);
            }
        }
        // A corner beyond the image's outer edge: the black square is cut by the border
        // (its sides' lines may still meet there, but the marker is not whole).
        let (w, h) = (size.0 as f64 - 0.5, size.1 as f64 - 0.5);
        if out
            .iter()
            .any(|&(x, y)| !(-0.5..=w).contains(&x) || !(-0.5..=h).contains(&y))
        {
            return Ok(EdgeFit::Untrusted);
        }
        Ok(EdgeFit::Corners(out))
    }
}

/// The edge in a profile sampled every 0.25 px from -`reach` (to +`reach`, or less where
/// the image border cuts it): none when its ends differ by less than 20 grey levels;
/// with `check_ends`, clipped when an end is not flat.
///
/// Area method: for a step from `inside` to `outside` at offset e, the integral of the
/// normalised profile over [-reach, end] is end - e. It is exact for pixel-area sampling
/// and any symmetric blur (unlike interpolating the 50 % crossing, which is biased by the
/// sub-pixel phase).
fn edge_across(profile: &[f64], reach: f64, check_ends: bool) -> Across {
    let m = profile.len();
    let inside = (profile[0] + profile[1] + profile[2]) / 3.0;
    let outside = (profile[m - 1] + profile[m - 2] + profile[m - 3]) / 3.0;
    if (outside - inside).abs() < 20.0 {
        return Across::NoEdge;
    }
    if check_ends {
        let next_in = (profile[3] + profile[4] + profile[5]) / 3.0;
        let next_out = (profile[m - 4] + profile[m - 5] + profile[m - 6]) / 3.0;
        let span = (outside - inside).abs();
        if (next_in - inside).abs() > END_FLATNESS * span
            || (next_out - outside).abs() > END_FLATNESS * span
        {
            return Across::Clipped;
        }
    }
    let span = outside - inside;
    let mut area = 0.0;
    for s in 0..m - 1 {
        let q0 = (profile[s] - inside) / span;
        let q1 = (profile[s + 1] - inside) / span;
        area += 0.125 * (q0 + q1);
    }
    let end = -reach + 0.25 * (m - 1) as f64;
    Across::At(end - area)
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{self, Size, Vector};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Grey levels of the synthetic edges: the black square and the white margin.
    const INK: f64 = 40.0;
    const PAPER: f64 = 200.0;

    /// How a synthetic edge image is degraded after pixel-area sampling.
    #[derive(Clone, Copy)]
    struct Degrade {
        blur_sigma_px: f64,
        noise_sigma: f64,
        /// JPEG quality (imencode/imdecode); 0 = none.
        jpeg_quality: i32,
        seed: u64,
    }

    const CLEAN: Degrade = Degrade {
        blur_sigma_px: 0.0,
        noise_sigma: 0.0,
        jpeg_quality: 0,
        seed: 0,
    };

    /// A `w` x `h` 8-bit image of a straight edge, ink left of the line x = x0 + slope *
    /// (y - h / 2), paper right of it: each pixel is the mean over its square (exact
    /// across the line, 64 sub-rows along it), then blurred, noisy and JPEG-compressed
    /// as `d` says.
    fn edge_image(w: usize, h: usize, x0: f64, slope: f64, d: Degrade) -> Mat {
        let mut lin = vec![0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let mut ink = 0.0;
                for s in 0..64 {
                    let y = j as f64 - 0.5 + (s as f64 + 0.5) / 64.0;
                    let xe = x0 + slope * (y - 0.5 * h as f64);
                    ink += (xe - (i as f64 - 0.5)).clamp(0.0, 1.0);
                }
                ink /= 64.0;
                lin[j * w + i] = (PAPER + (INK - PAPER) * ink) as f32;
            }
        }
        let mut m = Mat::from_slice(&lin)
            .unwrap()
            .reshape(1, h as i32)
            .unwrap()
            .try_clone()
            .unwrap();
        if d.blur_sigma_px > 0.0 {
            let k = (2.0 * (3.0 * d.blur_sigma_px).ceil() + 1.0) as i32;
            let mut b = Mat::default();
            opencv::imgproc::gaussian_blur(
                &m,
                &mut b,
                Size::new(k, k),
                d.blur_sigma_px,
                d.blur_sigma_px,
                core::BORDER_REPLICATE,
            )
            .unwrap();
            m = b;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(d.seed);
        let noise = Normal::new(0.0, d.noise_sigma.max(1e-12)).unwrap();
        let bytes: Vec<u8> = m
            .data_typed::<f32>()
            .unwrap()
            .iter()
            .map(|&v| {
                let n = if d.noise_sigma > 0.0 {
                    noise.sample(&mut rng)
                } else {
                    0.0
                };
                (v as f64 + n).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let img = Mat::from_slice(&bytes)
            .unwrap()
            .reshape(1, h as i32)
            .unwrap()
            .try_clone()
            .unwrap();
        if d.jpeg_quality == 0 {
            return img;
        }
        let mut buf = Vector::<u8>::new();
        let params = Vector::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, d.jpeg_quality]);
        assert!(opencv::imgcodecs::imencode(".jpg", &img, &mut buf, &params).unwrap());
        opencv::imgcodecs::imdecode(&buf, opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap()
    }

    /// The edge points of the image's edge as the refinement finds them along a side of
    /// a marker with 20 px cells (profiles reaching 8 px to each side), started from a
    /// guess 0.4 px off the true line: their signed distances (px) from the true line,
    /// and the profiles measured and clipped.
    fn located(img: &Mat, x0: f64, slope: f64, check_ends: bool) -> (Vec<f64>, usize, usize) {
        let (w, h) = (img.cols() as usize, img.rows() as usize);
        let grey = Grey {
            data: img.data_bytes().unwrap(),
            w,
            h,
        };
        let hc = 0.5 * h as f64;
        // The side runs downwards (its outward normal points to +x, into the paper).
        let guess = |y: f64| (x0 + 0.4 + slope * (y - hc), y);
        let (a, b) = (guess(hc - 60.0), guess(hc + 60.0));
        let mut r = EdgeRefiner::default();
        let (measured, clipped) = r
            .side_points(&grey, a, b, 6, (0, 0), check_ends)
            .expect("a side long enough");
        let norm = slope.hypot(1.0);
        let d = r
            .points
            .iter()
            .map(|p| (p.x - (x0 + slope * (p.y - hc))) / norm)
            .collect();
        (d, measured, clipped)
    }

    fn mean_rms(d: &[f64]) -> (f64, f64) {
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        (mean, (d.iter().map(|e| e * e).sum::<f64>() / n).sqrt())
    }

    fn figure(what: &str, setting: &str, measured: &str) {
        let test = std::thread::current()
            .name()
            .unwrap_or("unnamed")
            .to_string();
        eprintln!("FIGURE\tcorner accuracy\t{what}\t{setting}\t{measured}\t{test}");
    }

    /// Fractional edge positions: tenths of a pixel.
    fn phases() -> impl Iterator<Item = f64> {
        (0..10).map(|k| 0.1 * k as f64)
    }

    #[test]
    fn area_method_is_exact_for_pixel_area_sampled_edges_at_any_phase() {
        // Clean and blurred (the stand's optics), upright and at 20 deg, at every tenth
        // of a pixel of sub-pixel phase: the worst edge point and the worst line bias (the
        // mean over a side's points).
        for slope_deg in [0.0f64, 20.0] {
            let slope = slope_deg.to_radians().tan();
            for blur in [0.0, 0.7] {
                let (mut worst_point, mut worst_bias) = (0.0f64, 0.0f64);
                for f in phases() {
                    let x0 = 40.0 + f;
                    let d = Degrade {
                        blur_sigma_px: blur,
                        ..CLEAN
                    };
                    let img = edge_image(80, 160, x0, slope, d);
                    let (e, measured, clipped) = located(&img, x0, slope, true);
                    assert!(e.len() > 80 && clipped == 0, "{measured} {clipped}");
                    worst_point = e.iter().fold(worst_point, |m, v| m.max(v.abs()));
                    worst_bias = worst_bias.max(mean_rms(&e).0.abs());
                }
                figure(
                    "edge point error, worst; line bias, worst (area method)",
                    &format!(
                        "pixel-area step edge at {slope_deg} deg, phases 0..0.9 px, blur {blur} px, 8-bit"
                    ),
                    &format!("{worst_point:.4} px; {worst_bias:.4} px"),
                );
                // Upright: exact to the 8-bit rounding; slanted, the bilinear samples
                // along the normal err by a few hundredths that cancel along the side.
                let point_bound = if slope_deg == 0.0 { 0.015 } else { 0.08 };
                assert!(
                    worst_point < point_bound && worst_bias < 0.015,
                    "{slope_deg} deg, blur {blur}: {worst_point} {worst_bias}"
                );
            }
        }
    }

    #[test]
    fn area_method_under_noise_and_jpeg_has_no_phase_bias() {
        // Blur 0.7 px, noise of 2 levels, JPEG at quality 90 and 75 (and none): the RMS
        // error of one edge point, and the worst bias of a side's line (the mean over its
        // points) over the phases, upright and at 20 deg, four noise seeds each.
        // (quality, bound on the worst bias): about 2x today's 0.025, 0.035, 0.048 px.
        for (quality, bias_max) in [(0, 0.05), (90, 0.07), (75, 0.1)] {
            let (mut all, mut worst_bias) = (Vec::new(), 0.0f64);
            for (s, f) in phases().enumerate() {
                for slope_deg in [0.0f64, 20.0] {
                    let slope = slope_deg.to_radians().tan();
                    for seed in 0..4 {
                        let x0 = 40.0 + f;
                        let d = Degrade {
                            blur_sigma_px: 0.7,
                            noise_sigma: 2.0,
                            jpeg_quality: quality,
                            seed: 10 * s as u64 + seed,
                        };
                        let img = edge_image(80, 160, x0, slope, d);
                        let (e, measured, clipped) = located(&img, x0, slope, true);
                        // JPEG ringing may leave a profile not quite flat at an end.
                        assert!(e.len() > 80 && clipped <= 2, "{measured} {clipped}");
                        worst_bias = worst_bias.max(mean_rms(&e).0.abs());
                        all.extend(e);
                    }
                }
            }
            let (_, rms) = mean_rms(&all);
            let jpeg = match quality {
                0 => "no JPEG".to_string(),
                q => format!("JPEG quality {q}"),
            };
            figure(
                "edge point error RMS; line bias, worst",
                &format!("blur 0.7 px, noise 2 levels, {jpeg}, 0 and 20 deg, 80 sides"),
                &format!("{rms:.4} px; {worst_bias:.4} px"),
            );
            // RMS today 0.099, 0.088, 0.079 px.
            assert!(
                rms < 0.2 && worst_bias < bias_max,
                "{jpeg}: {rms} {worst_bias}"
            );
        }
    }

    #[test]
    fn an_edge_next_to_the_image_border_is_located_from_the_part_in_the_image() {
        // The paper side cut by the image border 4 to 9 px beyond the edge (profiles
        // reach 8 px): every profile is used up to the border, as accurately as a whole
        // one; an edge under 2.5 px from the last pixel's centre is not measured.
        let mut worst = 0.0f64;
        for inset in [4.0, 6.0, 8.0] {
            for f in phases() {
                // The edge `inset + f` px inside the image's outer edge.
                let w = 60usize;
                let x0 = w as f64 - 0.5 - inset - f;
                let d = Degrade {
                    blur_sigma_px: 0.7,
                    ..CLEAN
                };
                let img = edge_image(w, 160, x0, 0.0, d);
                let (e, measured, clipped) = located(&img, x0, 0.0, true);
                assert!(
                    e.len() > 80 && clipped == 0,
                    "{inset} px: {measured} {clipped}"
                );
                worst = e.iter().fold(worst, |m, v| m.max(v.abs()));
            }
        }
        figure(
            "edge point error next to the image border, worst",
            "edge 4-9 px inside the image, profiles cut there, blur 0.7 px, 8-bit",
            &format!("{worst:.4} px"),
        );
        assert!(worst < 0.02, "{worst}");
        let img = edge_image(
            60,
            160,
            60.0 - 0.5 - 2.0,
            0.0,
            Degrade {
                blur_sigma_px: 0.7,
                ..CLEAN
            },
        );
        let (e, _, _) = located(&img, 57.5, 0.0, true);
        assert!(e.is_empty(), "{} points 2 px from the border", e.len());
    }
}
