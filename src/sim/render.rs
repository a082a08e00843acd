//! The ray-casting renderer of the simulated stand: planar textured surfaces (floor,
//! ChArUco board, A0 sheet, robot top plate) seen through a camera with OpenCV lens
//! distortion, supersampled, then blurred, vignetted and made noisy like a real sensor.
//!
//! # How a pixel is formed
//! Pixel (px, py) covers [px - 0.5, px + 0.5] x [py - 0.5, py + 0.5] (OpenCV: pixel
//! centres at integers). It is sampled on an N x N grid; each sample's viewing ray is the
//! undistorted normalized coordinate (x, y, 1) in the camera frame, interpolated
//! bilinearly from a [`RayMap`] of exact undistortions at the pixel corners (the
//! interpolation error is below 1e-4 px for the stand's lens). The ray is intersected with
//! every surface's plane; the nearest hit inside a surface gives its reflectance. The
//! N x N mean is the linear (pre-sensor) image. The [`Sensor`] then applies a Gaussian
//! optical blur, vignetting (cos^4 of the field angle, scaled), gain, Gaussian noise and
//! 8-bit quantisation. Noise is seeded per image and row: the same seed gives the same
//! bytes regardless of thread count.

use crate::model::camera::Camera;
use anyhow::Result;
use nalgebra::{Matrix3, Rotation3, Vector3};
use opencv::core::{self, Mat, Rect, Size};
use opencv::prelude::*;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use std::sync::Arc;

/// A rigid transform X_b = R X_a + t (maps frame a coordinates into frame b): nalgebra's
/// isometry with its rotation held as a matrix, so composing and applying it is plain
/// matrix arithmetic. `pose * Point3` maps a point, `a * b` composes (b first).
pub type Pose = nalgebra::IsometryMatrix3<f64>;

/// Rotation about z by `deg` degrees (counter-clockwise seen from +z).
pub fn rot_z(deg: f64) -> Rotation3<f64> {
    let (s, c) = deg.to_radians().sin_cos();
    Rotation3::from_matrix_unchecked(Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0))
}

/// Rotation about x by `deg` degrees.
pub fn rot_x(deg: f64) -> Rotation3<f64> {
    let (s, c) = deg.to_radians().sin_cos();
    Rotation3::from_matrix_unchecked(Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c))
}

/// Rotation about y by `deg` degrees.
pub fn rot_y(deg: f64) -> Rotation3<f64> {
    let (s, c) = deg.to_radians().sin_cos();
    Rotation3::from_matrix_unchecked(Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c))
}

/// Reflectance of a planar surface at local coordinates (u, v) in metres; `None` where
/// the surface does not exist (outside its outline), so rays pass on to what lies behind.
pub trait Surface: Send + Sync {
    /// Reflectance in [0, 1] at (u, v), or `None` outside the surface.
    fn shade(&self, u: f64, v: f64) -> Option<f32>;
}

/// A surface placed in the world: its plane is z = 0 of its own frame, `pose` maps the
/// surface frame into the world (floor) frame.
#[derive(Clone)]
pub struct PlanarObject {
    /// Surface frame -> world.
    pub pose: Pose,
    /// What it looks like.
    pub surface: Arc<dyn Surface>,
}

/// Exact undistorted normalized coordinates at every pixel corner of a camera.
pub struct RayMap {
    width: usize,
    height: usize,
    /// (W + 1) x (H + 1) corner grid, row-major, corner (i, j) at pixel (i - 0.5, j - 0.5).
    grid: Vec<[f32; 2]>,
}

impl RayMap {
    /// Computes the map with the simulator's own lens inversion ([`super::lens`]),
    /// converged to ~1e-11 px; points outside the invertible region are NaN.
    pub fn new(cam: &Camera) -> Result<RayMap> {
        let (w, h) = (cam.width as usize, cam.height as usize);
        let rows: Vec<usize> = (0..=h).collect();
        let chunks: Vec<Vec<[f32; 2]>> = rows
            .par_chunks(64)
            .map(|js| {
                let mut row = Vec::with_capacity(w + 1);
                let mut pts = Vec::with_capacity(js.len() * (w + 1));
                for &j in js {
                    row.clear();
                    super::lens::undistort_row(cam, -0.5, j as f64 - 0.5, w + 1, &mut row);
                    pts.extend(row.iter().map(|p| [p[0] as f32, p[1] as f32]));
                }
                pts
            })
            .collect();
        let mut grid = Vec::with_capacity((w + 1) * (h + 1));
        for c in chunks {
            grid.extend(c);
        }
        Ok(RayMap {
            width: w,
            height: h,
            grid,
        })
    }

    /// Normalized ray (x, y) through the image point (px, py), bilinear between the
    /// corners of the pixel cell containing it.
    #[inline]
    pub fn ray(&self, px: f64, py: f64) -> (f64, f64) {
        let gx = (px + 0.5).clamp(0.0, self.width as f64 - 1e-9);
        let gy = (py + 0.5).clamp(0.0, self.height as f64 - 1e-9);
        let (i, j) = (gx as usize, gy as usize);
        let (fx, fy) = (gx - i as f64, gy - j as f64);
        let stride = self.width + 1;
        let a = self.grid[j * stride + i];
        let b = self.grid[j * stride + i + 1];
        let c = self.grid[(j + 1) * stride + i];
        let d = self.grid[(j + 1) * stride + i + 1];
        let lerp = |k: usize| {
            let top = a[k] as f64 + (b[k] as f64 - a[k] as f64) * fx;
            let bot = c[k] as f64 + (d[k] as f64 - c[k] as f64) * fx;
            top + (bot - top) * fy
        };
        (lerp(0), lerp(1))
    }
}

/// A surface prepared for one camera pose: plane and local axes in the camera frame.
struct Prepared {
    n: Vector3<f64>,
    d: f64,
    au: Vector3<f64>,
    bu: f64,
    av: Vector3<f64>,
    bv: f64,
    surface: Arc<dyn Surface>,
}

fn prepare(objects: &[PlanarObject], world_to_camera: &Pose) -> Vec<Prepared> {
    objects
        .iter()
        .map(|o| {
            let oc = world_to_camera * o.pose;
            let (r, t) = (oc.rotation.matrix(), &oc.translation.vector);
            let (ex, ey, ez) = (
                r.column(0).into_owned(),
                r.column(1).into_owned(),
                r.column(2).into_owned(),
            );
            Prepared {
                n: ez,
                d: ez.dot(t),
                au: ex,
                bu: -ex.dot(t),
                av: ey,
                bv: -ey.dot(t),
                surface: o.surface.clone(),
            }
        })
        .collect()
}

/// Reflectance seen along the normalized ray (x, y, 1): the nearest surface hit.
/// Surfaces are shaded nearest first, so a surface hidden behind another is never shaded.
#[inline]
fn trace(prep: &[Prepared], x: f64, y: f64, background: f32) -> f32 {
    let ray = Vector3::new(x, y, 1.0);
    let mut hits = [(f64::INFINITY, 0usize); 8];
    let mut n = 0;
    for (i, p) in prep.iter().enumerate().take(8) {
        let den = p.n.dot(&ray);
        if den.abs() < 1e-12 {
            continue;
        }
        let s = p.d / den;
        if s > 0.0 {
            hits[n] = (s, i);
            n += 1;
        }
    }
    let hits = &mut hits[..n];
    hits.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    for &(s, i) in hits.iter() {
        let p = &prep[i];
        let u = s * p.au.dot(&ray) + p.bu;
        let v = s * p.av.dot(&ray) + p.bv;
        if let Some(r) = p.surface.shade(u, v) {
            return r;
        }
    }
    background
}

/// Renders the linear (pre-sensor) image of `objects` into `out` (row-major f32,
/// `cam.width` x `cam.height`), for the pixels of `roi` only. `world_to_camera` maps world
/// (floor) coordinates into the camera frame.
///
/// Sampling is adaptive: the scene is first sampled at every pixel corner; a pixel whose
/// four corners agree (within 0.02 reflectance: inside one smooth surface) takes their
/// mean, any other pixel (an edge or corner passes through it) is supersampled on an
/// `n` x `n` grid. Edges therefore get the full `n` x `n` area coverage at a fraction of
/// the cost of supersampling every pixel.
pub fn render_linear(
    map: &RayMap,
    objects: &[PlanarObject],
    world_to_camera: &Pose,
    roi: Rect,
    n: usize,
    background: f32,
    out: &mut [f32],
) {
    let prep = prepare(objects, world_to_camera);
    let w = map.width;
    let n = n.max(1);
    let offs: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
    let inv = 1.0 / (n * n) as f32;
    let (x0, x1) = (
        roi.x.max(0) as usize,
        ((roi.x + roi.width).max(0) as usize).min(w),
    );
    let (y0, y1) = (
        roi.y.max(0) as usize,
        ((roi.y + roi.height).max(0) as usize).min(map.height),
    );
    if x1 <= x0 || y1 <= y0 {
        return;
    }
    // Scene values at the pixel corners of the region, (x1 - x0 + 1) x (y1 - y0 + 1).
    let cw = x1 - x0 + 1;
    let mut corners = vec![0f32; cw * (y1 - y0 + 1)];
    corners.par_chunks_mut(cw).enumerate().for_each(|(j, row)| {
        let py = (y0 + j) as f64 - 0.5;
        for (i, c) in row.iter_mut().enumerate() {
            let (x, y) = map.ray((x0 + i) as f64 - 0.5, py);
            *c = trace(&prep, x, y, background);
        }
    });
    out.par_chunks_mut(w)
        .enumerate()
        .skip(y0)
        .take(y1 - y0)
        .for_each(|(py, row)| {
            let top = &corners[(py - y0) * cw..(py - y0 + 1) * cw];
            let bot = &corners[(py - y0 + 1) * cw..(py - y0 + 2) * cw];
            for (k, cell) in row[x0..x1].iter_mut().enumerate() {
                let c = [top[k], top[k + 1], bot[k], bot[k + 1]];
                let lo = c.iter().cloned().fold(f32::INFINITY, f32::min);
                let hi = c.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                if hi - lo < 0.02 {
                    *cell = 0.25 * (c[0] + c[1] + c[2] + c[3]);
                    continue;
                }
                let px = (x0 + k) as f64;
                let mut acc = 0.0f32;
                for dy in &offs {
                    for dx in &offs {
                        let (x, y) = map.ray(px + dx, py as f64 + dy);
                        acc += trace(&prep, x, y, background);
                    }
                }
                *cell = acc * inv;
            }
        });
}

/// The sensor between the linear image and the 8-bit output.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensor {
    /// Standard deviation of the Gaussian optical blur (px); 0 = none.
    pub blur_sigma_px: f64,
    /// Standard deviation of the additive Gaussian noise (8-bit levels); 0 = none.
    pub noise_sigma: f64,
    /// Brightness lost at the image corners relative to the centre (0..1).
    pub vignetting: f64,
    /// Output level of reflectance 0.
    pub black_level: f64,
    /// Output level of reflectance 1 at the image centre.
    pub white_level: f64,
    /// Exposure time (s): the shutter is open from the frame's time minus half of it to
    /// plus half of it, so a moving robot is blurred along its path and its frame-time
    /// pose is the pose at mid-exposure; 0 = an instantaneous shutter.
    pub exposure_s: f64,
    /// Rolling shutter: the time from the first row's exposure to the last row's (s).
    /// Row y (0-based) is exposed around the frame's time stamp plus
    /// `readout_s * y / (height - 1)`; 0 = a global shutter.
    pub readout_s: f64,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            blur_sigma_px: 0.7,
            noise_sigma: 2.0,
            vignetting: 0.25,
            black_level: 12.0,
            white_level: 235.0,
            exposure_s: 0.0,
            readout_s: 0.0,
        }
    }
}

impl Sensor {
    /// A sensor that only quantises: no blur, noise or vignetting.
    pub fn ideal() -> Sensor {
        Sensor {
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
            vignetting: 0.0,
            black_level: 0.0,
            white_level: 255.0,
            exposure_s: 0.0,
            readout_s: 0.0,
        }
    }

    /// Gaussian blur of a linear image region in place (OpenCV GaussianBlur).
    pub fn blur(&self, linear: &mut Mat) -> Result<()> {
        if self.blur_sigma_px > 0.0 {
            let mut tmp = Mat::default();
            let k = (2.0 * (3.0 * self.blur_sigma_px).ceil() + 1.0) as i32;
            opencv::imgproc::gaussian_blur(
                linear,
                &mut tmp,
                Size::new(k, k),
                self.blur_sigma_px,
                self.blur_sigma_px,
                core::BORDER_REPLICATE,
            )?;
            *linear = tmp;
        }
        Ok(())
    }

    /// Per-pixel gain including vignetting, for an image of the given size.
    pub fn gain_map(&self, cam: &Camera) -> Vec<f32> {
        let (w, h) = (cam.width as usize, cam.height as usize);
        let rmax2 = ((w as f64 / 2.0).powi(2) + (h as f64 / 2.0).powi(2)) / (cam.fx * cam.fx);
        let mut g = vec![0f32; w * h];
        g.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                let dx = (x as f64 - cam.cx) / cam.fx;
                let dy = (y as f64 - cam.cy) / cam.fy;
                let r2 = (dx * dx + dy * dy) / rmax2;
                let fall = 1.0 - self.vignetting * r2.min(1.5);
                *v = ((self.white_level - self.black_level) * fall) as f32;
            }
        });
        g
    }

    /// Turns a blurred linear image into 8-bit output: gain, vignetting, seeded noise,
    /// rounding. `out` must hold width x height bytes. The noise of each row is a window
    /// of a fixed table of standard normal samples at an offset drawn from (seed, row),
    /// so a frame costs one table read per pixel and the same seed gives the same bytes.
    pub fn expose(&self, blurred: &[f32], gain: &[f32], width: usize, seed: u64, out: &mut [u8]) {
        let black = self.black_level as f32;
        let sigma = self.noise_sigma as f32;
        let table = noise_table();
        out.par_chunks_mut(width)
            .zip(blurred.par_chunks(width))
            .zip(gain.par_chunks(width))
            .enumerate()
            .for_each(|(y, ((orow, lrow), grow))| {
                let h = splitmix64(seed ^ splitmix64(y as u64 + 1));
                let span = table.len() - width.min(table.len() - 1);
                let start = (h % span as u64) as usize;
                let noise = &table[start..start + orow.len().min(table.len() - start)];
                for (i, ((o, l), g)) in orow.iter_mut().zip(lrow).zip(grow).enumerate() {
                    let z = if sigma > 0.0 {
                        noise.get(i).copied().unwrap_or(0.0)
                    } else {
                        0.0
                    };
                    let v = black + l * g + sigma * z;
                    *o = (v.clamp(0.0, 255.0) + 0.5) as u8;
                }
            });
    }
}

/// SplitMix64: a fast, well-mixed hash of a 64-bit value.
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// 2^21 standard normal samples drawn once from a fixed seed.
pub(crate) fn noise_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0A11_7AC4);
        (0..1 << 21)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect()
    })
}

/// How a still image is rendered.
#[derive(Debug, Clone, Copy)]
pub struct StillOptions {
    /// Samples per axis in pixels crossed by an edge.
    pub samples: usize,
    /// The sensor.
    pub sensor: Sensor,
    /// Reflectance where no surface is hit.
    pub background: f32,
    /// Noise seed.
    pub seed: u64,
}

/// Renders one complete still image (8-bit grey) of `objects`.
pub fn render_still(
    cam: &Camera,
    map: &RayMap,
    objects: &[PlanarObject],
    world_to_camera: &Pose,
    o: &StillOptions,
) -> Result<Mat> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let m = render_still_linear(cam, map, objects, world_to_camera, o)?;
    let gain = o.sensor.gain_map(cam);
    let mut out =
        Mat::new_rows_cols_with_default(h as i32, w as i32, core::CV_8UC1, core::Scalar::all(0.0))?;
    o.sensor.expose(
        m.data_typed::<f32>()?,
        &gain,
        w,
        o.seed,
        out.data_bytes_mut()?,
    );
    Ok(out)
}

/// One complete still's linear image after the optical blur, before exposure (32-bit
/// float, reflectance units): what a camera's own image chain ([`crate::sim::isp`])
/// starts from.
pub fn render_still_linear(
    cam: &Camera,
    map: &RayMap,
    objects: &[PlanarObject],
    world_to_camera: &Pose,
    o: &StillOptions,
) -> Result<Mat> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut lin = vec![0f32; w * h];
    render_linear(
        map,
        objects,
        world_to_camera,
        Rect::new(0, 0, w as i32, h as i32),
        o.samples,
        o.background,
        &mut lin,
    );
    let mut m = Mat::from_slice(&lin)?.reshape(1, h as i32)?.try_clone()?;
    o.sensor.blur(&mut m)?;
    Ok(m)
}
