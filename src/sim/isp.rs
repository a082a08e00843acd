//! A colour camera's image chain, from the renderer's blurred linear image (reflectance
//! units) to the 8-bit BGR frame a UVC camera's ISP hands its JPEG encoder: the scene lit
//! by a coloured, unevenly spread and flickering room light, a Bayer mosaic (RGGB) with
//! per-photosite shot and read noise, an imperfect white balance, demosaicing, a tone
//! curve (gamma) and ISP sharpening (an unsharp mask, with its halos at edges).
//!
//! # What it owns and may use
//! This module owns the simulated camera's colour processing and nothing else. Like the
//! rest of `sim` it may use OpenCV's image functions (demosaicing, Gaussian blur, weighted
//! sums), the renderer's noise table and `crate::io` / `crate::model`; it must not use
//! omnitrack's measurement code (`detect`, `track`, `calib`, nor `io::jpeg`'s decoding):
//! the simulator judges that code and must not share it.
//!
//! # How a frame is formed
//! Photosite (x, y) of colour c collects `S = l * g * u * light_c * f_y` (8-bit levels
//! above black): `l` the linear image, `g` the sensor's gain map (white minus black level,
//! vignetting), `u` the room light's large-scale unevenness, `light_c` the light's colour
//! and `f_y` row y's flicker gain: the light `1 + depth cos(2 pi f t + phase)` averaged
//! over that row's exposure, centred on the row's rolling-shutter time, so the bands move
//! from frame to frame. Noise is Gaussian with variance `read^2 + S * (white - black) /
//! full_well`, drawn from the renderer's seeded table (same seed, same bytes). The ISP
//! multiplies each site by its white-balance gain (the light's exact inverse times the
//! set error), demosaics (OpenCV's bilinear Bayer to BGR on 16 bits), maps through the
//! tone curve `255 ((black + v) / 255)^(1 / gamma)` and sharpens `(1 + a) x - a blur(x)`.
//! Every buffer is allocated once; a frame allocates nothing large.

use crate::sim::render::{noise_table, splitmix64, Sensor};
use anyhow::{bail, Result};
use opencv::core::{self, Mat, Size};
use opencv::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The colour chain's settings (the `[camera.isp]` table of sim.toml). Every effect can
/// be switched off on its own: `bayer = false`, `light_rgb` and `wb_error_rgb` all 1,
/// `full_well_e` and `read_noise_dn` 0, `gamma` 1, `sharpen_amount` 0, `flicker_depth` 0,
/// `uneven_light` 0. The defaults are the ELP 4K UVC camera's (`simulate --camera uvc`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IspSettings {
    /// An RGGB Bayer mosaic, one colour per photosite, demosaiced by the ISP (OpenCV's
    /// bilinear Bayer to BGR); false = every pixel sees all three colours. Default true.
    pub bayer: bool,
    /// The room light's colour, relative R, G, B. Default [1.0, 0.92, 0.75] (warm).
    pub light_rgb: [f64; 3],
    /// White-balance error: the ISP's gains are the light's exact inverse times these
    /// (R, G, B), so a grey patch comes out with these channel ratios (before the tone
    /// curve); [1, 1, 1] = perfect. Default [1.04, 1.0, 0.95].
    pub wb_error_rgb: [f64; 3],
    /// Photosite charge at the white level (electrons), giving shot noise; 0 = none.
    /// Default 4000 (small 4K pixels).
    pub full_well_e: f64,
    /// Read noise (standard deviation, levels of the 8-bit scale before the tone curve);
    /// 0 = none. Default 1.5.
    pub read_noise_dn: f64,
    /// Tone curve: output = 255 ((black + v) / 255)^(1 / gamma); 1 = linear. Default 2.2.
    pub gamma: f64,
    /// ISP sharpening (unsharp mask) amount a: (1 + a) x - a blur(x); 0 = none.
    /// Default 0.8.
    pub sharpen_amount: f64,
    /// Standard deviation of the unsharp mask's Gaussian (px). Default 1.0.
    pub sharpen_sigma_px: f64,
    /// Relative amplitude of the light's flicker: its intensity is
    /// 1 + depth cos(2 pi flicker_hz t + phase), the phase drawn per run; 0 = a steady
    /// light. Each row sees it averaged over its exposure (the sensor's `exposure_s`),
    /// so the bands' depth is depth * sinc(pi flicker_hz exposure_s). Default 0.15.
    pub flicker_depth: f64,
    /// Flicker frequency (Hz): twice the mains frequency. Default 100.
    pub flicker_hz: f64,
    /// Uneven room light: the light falls from 1 under the lamp (upper left of the
    /// image) smoothly to 1 - uneven_light at the farthest corner; 0 = even.
    /// Default 0.3.
    pub uneven_light: f64,
}

impl Default for IspSettings {
    fn default() -> Self {
        IspSettings {
            bayer: true,
            light_rgb: [1.0, 0.92, 0.75],
            wb_error_rgb: [1.04, 1.0, 0.95],
            full_well_e: 4000.0,
            read_noise_dn: 1.5,
            gamma: 2.2,
            sharpen_amount: 0.8,
            sharpen_sigma_px: 1.0,
            flicker_depth: 0.15,
            flicker_hz: 100.0,
            uneven_light: 0.3,
        }
    }
}

impl IspSettings {
    /// A chain that changes nothing: no mosaic, white light, perfect white balance, no
    /// noise, linear tone curve, no sharpening, a steady and even light (the starting
    /// point of tests that switch one effect on).
    pub fn neutral() -> IspSettings {
        IspSettings {
            bayer: false,
            light_rgb: [1.0; 3],
            wb_error_rgb: [1.0; 3],
            full_well_e: 0.0,
            read_noise_dn: 0.0,
            gamma: 1.0,
            sharpen_amount: 0.0,
            sharpen_sigma_px: 1.0,
            flicker_depth: 0.0,
            flicker_hz: 100.0,
            uneven_light: 0.0,
        }
    }

    fn validate(&self) -> Result<()> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let ok = self.light_rgb.iter().all(|v| pos(*v))
            && self.wb_error_rgb.iter().all(|v| pos(*v))
            && self.full_well_e.is_finite()
            && self.full_well_e >= 0.0
            && self.read_noise_dn.is_finite()
            && self.read_noise_dn >= 0.0
            && pos(self.gamma)
            && self.sharpen_amount.is_finite()
            && self.sharpen_amount >= 0.0
            && pos(self.sharpen_sigma_px)
            && (0.0..1.0).contains(&self.flicker_depth)
            && pos(self.flicker_hz)
            && (0.0..1.0).contains(&self.uneven_light);
        if !ok {
            bail!("sim config [camera.isp]: light_rgb, wb_error_rgb, gamma, sharpen_sigma_px and flicker_hz must be positive, full_well_e, read_noise_dn and sharpen_amount not negative, flicker_depth and uneven_light in [0, 1)");
        }
        Ok(())
    }
}

/// The colour chain of one camera, with its buffers (reused from frame to frame).
pub struct Isp {
    s: IspSettings,
    width: usize,
    height: usize,
    black: f32,
    readout_s: f64,
    exposure_s: f64,
    /// Per pixel: the sensor's gain times the room light's unevenness.
    pre: Vec<f32>,
    /// The light's colour (R, G, B).
    light: [f32; 3],
    /// The ISP's white-balance gains (R, G, B).
    wb: [f32; 3],
    /// Shot-noise variance per level of signal (levels per electron).
    levels_per_e: f32,
    row_gain: Vec<f32>,
    flicker_phase: f64,
    lut: Vec<u8>,
    raw: Mat,
    bgr16: Mat,
    bgr8: Mat,
    soft: Mat,
    sharp: Mat,
}

impl Isp {
    /// The chain for frames of `width` x `height` from a sensor with gain map `gain`
    /// (per pixel white minus black level with vignetting: [`Sensor::gain_map`]); the
    /// sensor's black level, exposure and read-out times are taken from `sensor`.
    pub fn new(
        settings: &IspSettings,
        sensor: &Sensor,
        width: usize,
        height: usize,
        gain: &[f32],
    ) -> Result<Isp> {
        settings.validate()?;
        if gain.len() != width * height || width < 2 || height < 2 {
            bail!(
                "ISP: gain map of {} values for {width} x {height}",
                gain.len()
            );
        }
        let s = settings.clone();
        let mut pre = uneven_field(width, height, s.uneven_light);
        pre.par_iter_mut().zip(gain).for_each(|(p, g)| *p *= g);
        let light = s.light_rgb.map(|v| v as f32);
        let wb = [0, 1, 2].map(|c| (s.light_rgb[1] / s.light_rgb[c] * s.wb_error_rgb[c]) as f32);
        let white = (sensor.white_level - sensor.black_level).max(1.0);
        let levels_per_e = if s.full_well_e > 0.0 {
            (white / s.full_well_e) as f32
        } else {
            0.0
        };
        let black = sensor.black_level as f32;
        let lut = tone_lut(black, s.gamma);
        let (w, h) = (width as i32, height as i32);
        let zeros = |t: i32| Mat::new_rows_cols_with_default(h, w, t, core::Scalar::all(0.0));
        Ok(Isp {
            width,
            height,
            black,
            readout_s: sensor.readout_s,
            exposure_s: sensor.exposure_s,
            pre,
            light,
            wb,
            levels_per_e,
            row_gain: vec![1.0; height],
            flicker_phase: 0.0,
            lut,
            raw: zeros(core::CV_16UC1)?,
            bgr16: zeros(core::CV_16UC3)?,
            bgr8: zeros(core::CV_8UC3)?,
            soft: zeros(core::CV_8UC3)?,
            sharp: zeros(core::CV_8UC3)?,
            s,
        })
    }

    /// Sets the flicker's phase at time 0 (rad): the mains phase relative to a run's
    /// clock, drawn per run.
    pub fn set_flicker_phase(&mut self, phase_rad: f64) {
        self.flicker_phase = phase_rad;
    }

    /// The flicker gain of every row of the last frame processed.
    pub fn row_gain(&self) -> &[f32] {
        &self.row_gain
    }

    /// Processes the frame stamped `stamp_s` whose linear, optically blurred image is
    /// `linear` (row-major, width x height, reflectance units); noise seeded by `seed`.
    /// Returns the 8-bit BGR frame (row-major, 3 bytes per pixel, no padding).
    pub fn process(&mut self, linear: &[f32], stamp_s: f64, seed: u64) -> Result<&[u8]> {
        if linear.len() != self.width * self.height {
            bail!("ISP: linear image of {} values", linear.len());
        }
        self.flicker_rows(stamp_s);
        if self.s.bayer {
            self.form_mosaic(linear, seed)?;
            let code = opencv::imgproc::COLOR_BayerBG2BGR;
            opencv::imgproc::cvt_color(&self.raw, &mut self.bgr16, code, 0)?;
        } else {
            self.form_colour(linear, seed)?;
        }
        self.tone()?;
        if self.s.sharpen_amount <= 0.0 {
            return Ok(self.bgr8.data_bytes()?);
        }
        let (a, sigma) = (self.s.sharpen_amount, self.s.sharpen_sigma_px);
        opencv::imgproc::gaussian_blur(
            &self.bgr8,
            &mut self.soft,
            Size::new(0, 0),
            sigma,
            sigma,
            core::BORDER_REPLICATE,
        )?;
        core::add_weighted(
            &self.bgr8,
            1.0 + a,
            &self.soft,
            -a,
            0.0,
            &mut self.sharp,
            -1,
        )?;
        Ok(self.sharp.data_bytes()?)
    }

    /// Each row's gain from the flickering light: its intensity averaged over the row's
    /// exposure, centred on the row's rolling-shutter time.
    fn flicker_rows(&mut self, stamp_s: f64) {
        let d = self.s.flicker_depth;
        if d <= 0.0 {
            self.row_gain.fill(1.0);
            return;
        }
        let w = 2.0 * std::f64::consts::PI * self.s.flicker_hz;
        let u = 0.5 * w * self.exposure_s;
        let sinc = if u.abs() < 1e-9 { 1.0 } else { u.sin() / u };
        let rows = (self.height - 1) as f64;
        for (y, g) in self.row_gain.iter_mut().enumerate() {
            let t = stamp_s + self.readout_s * y as f64 / rows;
            *g = (1.0 + d * sinc * (w * t + self.flicker_phase).cos()) as f32;
        }
    }

    /// The noise model: (read noise variance, shot-noise variance per level).
    fn noise(&self) -> (f32, f32) {
        let r = self.s.read_noise_dn as f32;
        (r * r, self.levels_per_e)
    }

    /// The white-balanced mosaic (16 bits, 256 per level): each photosite's signal of
    /// its colour (RGGB), with noise, times its white-balance gain.
    fn form_mosaic(&mut self, linear: &[f32], seed: u64) -> Result<()> {
        let (w, (read2, shot)) = (self.width, self.noise());
        let (light, wb, pre, rows) = (self.light, self.wb, &self.pre, &self.row_gain);
        let table = noise_table();
        let raw = self.raw.data_typed_mut::<u16>()?;
        raw.par_chunks_mut(w)
            .zip(linear.par_chunks(w))
            .zip(pre.par_chunks(w))
            .enumerate()
            .for_each(|(y, ((out, lin), pre))| {
                let z = noise_window(table, seed, y, w);
                // RGGB: even rows R G R G..., odd rows G B G B...
                let (c0, c1) = if y % 2 == 0 { (0, 1) } else { (1, 2) };
                let site_l = [light[c0] * rows[y], light[c1] * rows[y]];
                let site_wb = [wb[c0] * 256.0, wb[c1] * 256.0];
                for (x, o) in out.iter_mut().enumerate() {
                    let k = x & 1;
                    let s = lin[x] * pre[x] * site_l[k];
                    let sd = (read2 + shot * s.max(0.0)).sqrt();
                    *o = ((s + sd * z[x]) * site_wb[k] + 0.5).clamp(0.0, 65535.0) as u16;
                }
            });
        Ok(())
    }

    /// Without a mosaic: every pixel's three colours (BGR, 16 bits), each with its own
    /// noise, times its white-balance gain.
    fn form_colour(&mut self, linear: &[f32], seed: u64) -> Result<()> {
        let (w, (read2, shot)) = (self.width, self.noise());
        let (light, wb, pre, rows) = (self.light, self.wb, &self.pre, &self.row_gain);
        let table = noise_table();
        let bgr = self.bgr16.data_typed_mut::<core::Vec3w>()?;
        bgr.par_chunks_mut(w)
            .zip(linear.par_chunks(w))
            .zip(pre.par_chunks(w))
            .enumerate()
            .for_each(|(y, ((out, lin), pre))| {
                let z = noise_window(table, seed, y, 3 * w);
                for (x, o) in out.iter_mut().enumerate() {
                    let base = lin[x] * pre[x] * rows[y];
                    for (k, c) in [2usize, 1, 0].into_iter().enumerate() {
                        let s = base * light[c];
                        let sd = (read2 + shot * s.max(0.0)).sqrt();
                        let v = (s + sd * z[3 * x + k]) * wb[c] * 256.0;
                        o[k] = (v + 0.5).clamp(0.0, 65535.0) as u16;
                    }
                }
            });
        Ok(())
    }

    /// The tone curve, 16-bit BGR to 8-bit BGR through a look-up table.
    fn tone(&mut self) -> Result<()> {
        let lut = &self.lut;
        let row = 3 * self.width;
        let src = as_u16(self.bgr16.data_bytes()?)?;
        let dst = self.bgr8.data_bytes_mut()?;
        dst.par_chunks_mut(row)
            .zip(src.par_chunks(row))
            .for_each(|(d, s)| {
                for (o, v) in d.iter_mut().zip(s) {
                    *o = lut[*v as usize];
                }
            });
        Ok(())
    }

    /// The black level added before the tone curve (8-bit levels).
    pub fn black_level(&self) -> f32 {
        self.black
    }
}

/// A 16-bit image's bytes as its samples (OpenCV's buffers are aligned).
fn as_u16(bytes: &[u8]) -> Result<&[u16]> {
    // SAFETY: any two bytes are a valid u16; align_to only reinterprets the aligned part.
    let (head, mid, tail) = unsafe { bytes.align_to::<u16>() };
    if !head.is_empty() || !tail.is_empty() {
        bail!("ISP: unaligned 16-bit image");
    }
    Ok(mid)
}

/// `len` standard normal samples for row `y` of a frame seeded `seed`: a window of the
/// renderer's table at an offset drawn from (seed, row).
fn noise_window(table: &[f32], seed: u64, y: usize, len: usize) -> &[f32] {
    let h = splitmix64(seed ^ 0x15B0_C0DE ^ splitmix64(y as u64 + 1));
    let span = table.len() - len;
    let start = (h % span as u64) as usize;
    &table[start..start + len]
}

/// The tone curve's table: 16-bit linear (256 per level) to 8-bit output,
/// 255 ((black + v) / 255)^(1 / gamma).
fn tone_lut(black: f32, gamma: f64) -> Vec<u8> {
    (0..65536u32)
        .map(|v| {
            let x = ((black as f64 + v as f64 / 256.0) / 255.0).clamp(0.0, 1.0);
            (255.0 * x.powf(1.0 / gamma) + 0.5) as u8
        })
        .collect()
}

/// The room light's large-scale unevenness: a broad Gaussian pool of light from a lamp
/// above the upper left of the image, scaled to run from 1 (brightest) to
/// 1 - `uneven` (darkest pixel).
fn uneven_field(width: usize, height: usize, uneven: f64) -> Vec<f32> {
    if uneven <= 0.0 {
        return vec![1.0; width * height];
    }
    let (lx, ly) = (0.3 * width as f64, 0.3 * height as f64);
    let s2 = 2.0 * (0.6 * width as f64).powi(2);
    let f = |x: f64, y: f64| (-((x - lx).powi(2) + (y - ly).powi(2)) / s2).exp();
    // The peak is at the lamp, the minimum at the farthest corner.
    let (hi, lo) = (f(lx, ly), f((width - 1) as f64, (height - 1) as f64));
    let mut out = vec![0f32; width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, v) in row.iter_mut().enumerate() {
            let t = (f(x as f64, y as f64) - lo) / (hi - lo);
            *v = (1.0 - uneven + uneven * t) as f32;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sensor with black 0, white 255, the given exposure and read-out.
    fn sensor(exposure_s: f64, readout_s: f64) -> Sensor {
        Sensor {
            exposure_s,
            readout_s,
            ..Sensor::ideal()
        }
    }

    fn isp(s: &IspSettings, sensor: &Sensor, w: usize, h: usize) -> Isp {
        Isp::new(s, sensor, w, h, &vec![255.0; w * h]).unwrap()
    }

    /// Mean of channel `c` (0 B, 1 G, 2 R) over a rectangle of a BGR frame.
    fn mean(bgr: &[u8], w: usize, c: usize, x: (usize, usize), y: (usize, usize)) -> f64 {
        let mut s = 0.0;
        for yy in y.0..y.1 {
            for xx in x.0..x.1 {
                s += bgr[3 * (yy * w + xx) + c] as f64;
            }
        }
        s / ((x.1 - x.0) * (y.1 - y.0)) as f64
    }

    #[test]
    fn white_balance_error_shows_as_the_ratio_of_channel_means_on_a_grey_patch() {
        let (w, h) = (256, 256);
        let s = IspSettings {
            bayer: true,
            light_rgb: [1.0, 0.9, 0.7],
            wb_error_rgb: [1.05, 1.0, 0.94],
            full_well_e: 4000.0,
            read_noise_dn: 1.5,
            ..IspSettings::neutral()
        };
        let mut isp = isp(&s, &sensor(0.0, 0.0), w, h);
        let grey = vec![0.5f32; w * h];
        let bgr = isp.process(&grey, 0.0, 7).unwrap();
        let m = |c| mean(bgr, w, c, (8, 248), (8, 248));
        let (r, g) = (m(2) / m(1), m(0) / m(1));
        eprintln!("grey patch: R/G {r:.4} B/G {g:.4} (set 1.05, 0.94)");
        // The mosaic is RGGB as OpenCV demosaics it: a swapped pattern would swap R, B.
        assert!((r - 1.05).abs() < 0.002, "R/G {r}");
        assert!((g - 0.94).abs() < 0.002, "B/G {g}");
        // Through the tone curve the ratio is the set one to the power 1 / gamma.
        let mut isp = self::isp(&IspSettings { gamma: 2.2, ..s }, &sensor(0.0, 0.0), w, h);
        let bgr = isp.process(&grey, 0.0, 7).unwrap();
        let m = |c| mean(bgr, w, c, (8, 248), (8, 248));
        let expect = 1.05f64.powf(1.0 / 2.2);
        assert!(
            (m(2) / m(1) - expect).abs() < 0.006,
            "{} vs {expect}",
            m(2) / m(1)
        );
        // Green: 255 (0.5 * 0.9)^(1 / 2.2) = 177.3.
        assert!((m(1) - 177.3).abs() < 1.0, "G {}", m(1));
    }

    /// Amplitude and phase of the 100 Hz-style modulation of `r` (relative row means)
    /// at frequency `f` in row time `t`.
    fn fourier(r: &[f64], t: &[f64], f: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI * f;
        let (mut a, mut b) = (0.0, 0.0);
        for (v, t) in r.iter().zip(t) {
            a += v * (w * t).cos();
            b += v * (w * t).sin();
        }
        let n = r.len() as f64;
        ((2.0 * a / n).hypot(2.0 * b / n), (-b).atan2(a))
    }

    #[test]
    fn flicker_bands_have_the_set_depth_and_the_100_hz_period_in_row_time() {
        let (w, h) = (64, 600);
        let (exposure, readout) = (0.005, 0.030);
        let s = IspSettings {
            flicker_depth: 0.2,
            full_well_e: 4000.0,
            read_noise_dn: 1.5,
            ..IspSettings::neutral()
        };
        let mut isp = isp(&s, &sensor(exposure, readout), w, h);
        isp.set_flicker_phase(0.7);
        let grey = vec![0.5f32; w * h];
        let times: Vec<f64> = (0..h)
            .map(|y| readout * y as f64 / (h - 1) as f64)
            .collect();
        let mut bands = |stamp: f64| {
            let bgr = isp.process(&grey, stamp, 3).unwrap();
            let rows: Vec<f64> = (0..h)
                .map(|y| mean(bgr, w, 1, (0, w), (y, y + 1)))
                .collect();
            let m = rows.iter().sum::<f64>() / h as f64;
            rows.iter().map(|v| v / m - 1.0).collect::<Vec<f64>>()
        };
        let r0 = bands(0.0);
        // Depth: 0.2 * sinc(pi * 100 * 0.005) = 0.1273 (three periods in the read-out).
        let expect = 0.2 * (0.5 * std::f64::consts::PI).sin() / (0.5 * std::f64::consts::PI);
        let (amp, phase0) = fourier(&r0, &times, 100.0);
        eprintln!("flicker: depth {amp:.4} (expected {expect:.4})");
        assert!((amp - expect).abs() < 0.003, "depth {amp} vs {expect}");
        // The period: of 80..120 Hz in 1 Hz steps, 100 Hz fits best.
        let best = (80..=120)
            .map(|f: i32| (f, fourier(&r0, &times, f as f64).0))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!((best.0 - 100).abs() <= 2, "best fit {} Hz", best.0);
        // One frame later (1/30 s) the bands have moved by 100/30 periods: a third.
        let (_, phase1) = fourier(&bands(1.0 / 30.0), &times, 100.0);
        let moved = (phase1 - phase0).rem_euclid(2.0 * std::f64::consts::PI);
        let third = 2.0 * std::f64::consts::PI / 3.0;
        assert!((moved - third).abs() < 0.1, "bands moved {moved} rad");
    }

    #[test]
    fn sharpening_overshoots_at_an_edge() {
        let (w, h) = (64, 16);
        // A dark-to-bright step at x = 32 (reflectance 0.2 -> 0.6).
        let step: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 32 { 0.2 } else { 0.6 })
            .collect();
        let run = |amount: f64| {
            let s = IspSettings {
                sharpen_amount: amount,
                sharpen_sigma_px: 1.0,
                ..IspSettings::neutral()
            };
            let mut isp = isp(&s, &sensor(0.0, 0.0), w, h);
            let bgr = isp.process(&step, 0.0, 1).unwrap();
            let row: Vec<i32> = (0..w).map(|x| bgr[3 * (8 * w + x) + 1] as i32).collect();
            let hi = row[w - 4];
            let lo = row[3];
            let over = row.iter().max().unwrap() - hi;
            let under = lo - row.iter().min().unwrap();
            (lo, hi, over, under)
        };
        let (lo, hi, over, under) = run(0.8);
        eprintln!("sharpening 0.8: plateaus {lo} {hi}, overshoot {over}, undershoot {under}");
        assert_eq!((lo, hi), (51, 153));
        // A hard step of 102 levels: the halo is ~0.8 * 102 * 0.31 = 25 levels either side.
        assert!(
            (15..=40).contains(&over) && (15..=40).contains(&under),
            "{over} {under}"
        );
        let (_, _, over0, under0) = run(0.0);
        assert_eq!((over0, under0), (0, 0));
    }

    #[test]
    fn uneven_light_spans_the_set_range() {
        let (w, h) = (320, 180);
        let s = IspSettings {
            uneven_light: 0.3,
            ..IspSettings::neutral()
        };
        let mut isp = isp(&s, &sensor(0.0, 0.0), w, h);
        let bgr = isp.process(&vec![0.8f32; w * h], 0.0, 1).unwrap();
        let g: Vec<u8> = bgr.iter().skip(1).step_by(3).copied().collect();
        let (lo, hi) = (*g.iter().min().unwrap(), *g.iter().max().unwrap());
        // 0.8 * 255 = 204 under the lamp, 0.7 of it (142.8) at the far corner.
        assert_eq!(hi, 204);
        assert!((lo as f64 - 142.8).abs() <= 1.0, "{lo}");
        assert!(
            g[0] > g[w * h - 1] && g[w * h - 1] == lo,
            "darkest at the far corner"
        );
    }
}
