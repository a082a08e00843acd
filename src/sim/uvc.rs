//! The simulated camera's recording, as a USB (UVC) camera and its capture program store
//! it: capture timing (nominal rate, Gaussian jitter of the time stamps, dropped frames in
//! bursts), every frame a JPEG (libjpeg-turbo, 4:2:2 from BGR) muxed into Matroska with
//! libavformat at millisecond time stamps, or the same frames re-encoded as H.264 in
//! Matroska with the time stamps kept (ffmpeg, `-fps_mode passthrough`). Written to a
//! temporary file renamed into place when complete, like [`super::video::VideoWriter`].
//!
//! The `[camera]` table of sim.toml is [`CameraSettings`]; its defaults are the ideal
//! camera of earlier datasets (grey frames, H.264 MP4 at the nominal frame times), and
//! [`CameraSettings::uvc`] is the ELP 4K camera of `simulate --camera uvc`.

use crate::sim::isp::IspSettings;
use crate::sim::video::VideoSettings;
use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::{Command, Stdio};

/// How the run videos are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recording {
    /// H.264 in MP4 (x264, the `[video]` settings) at the nominal frame times, no time
    /// stamps of its own: the ideal camera (default).
    #[default]
    Mp4,
    /// Motion JPEG (4:2:2) in Matroska with millisecond time stamps: a UVC camera's
    /// recording.
    MkvMjpeg,
    /// The same frames and time stamps re-encoded as H.264 (x264, the `[video]`
    /// settings) in Matroska.
    MkvH264,
}

/// The simulated camera (the `[camera]` table of sim.toml). The defaults are the ideal
/// camera: grey frames from the sensor model, MP4, no jitter, no drops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSettings {
    /// How runs are stored: "mp4" (default), "mkv-mjpeg" or "mkv-h264". Jitter and
    /// drops need a Matroska recording (time stamps of its own).
    pub recording: Recording,
    /// JPEG quality (1-100) of the Motion JPEG frames. Default 89: about 1 MB for a
    /// noisy 4K colour frame of the stand, like the ELP camera's.
    pub jpeg_quality: i32,
    /// Capture jitter: standard deviation of each time stamp around its nominal time
    /// k / fps (ms); the first frame's stamp is exactly 0. Default 0.
    pub jitter_ms: f64,
    /// Chance that a burst of dropped frames starts at a capture (0..1); the first and
    /// the last capture are always stored. Default 0.
    pub drop_rate: f64,
    /// Mean length of a burst of dropped frames (>= 1; geometric). Default 1.
    pub drop_burst_mean: f64,
    /// The colour chain (`[camera.isp]`): Bayer mosaic, white balance, demosaicing,
    /// tone curve, sharpening, flicker, uneven light. Absent (default) = the grey
    /// sensor model of `[stand.sensor]`.
    pub isp: Option<IspSettings>,
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings {
            recording: Recording::Mp4,
            jpeg_quality: 89,
            jitter_ms: 0.0,
            drop_rate: 0.0,
            drop_burst_mean: 1.0,
            isp: None,
        }
    }
}

impl CameraSettings {
    /// The ELP 4K UVC camera: MJPEG in Matroska (or H.264 from the same frames), 2 ms
    /// time-stamp jitter, drops (1 % of captures start a burst of mean length 2), the
    /// full colour chain.
    pub fn uvc(recording: Recording) -> CameraSettings {
        CameraSettings {
            recording,
            jpeg_quality: 89,
            jitter_ms: 2.0,
            drop_rate: 0.01,
            drop_burst_mean: 2.0,
            isp: Some(IspSettings::default()),
        }
    }

    /// Whether these are the defaults: the ideal camera.
    pub fn is_ideal(&self) -> bool {
        *self == CameraSettings::default()
    }

    /// Checks the settings (one line naming the field on error).
    pub fn validate(&self) -> Result<()> {
        if !(1..=100).contains(&self.jpeg_quality) {
            bail!("sim config [camera]: `jpeg_quality` must be 1 to 100");
        }
        if !(self.jitter_ms.is_finite() && self.jitter_ms >= 0.0) {
            bail!("sim config [camera]: `jitter_ms` must be 0 or more");
        }
        if !(0.0..1.0).contains(&self.drop_rate) {
            bail!("sim config [camera]: `drop_rate` must be in [0, 1)");
        }
        if !(self.drop_burst_mean.is_finite() && self.drop_burst_mean >= 1.0) {
            bail!("sim config [camera]: `drop_burst_mean` must be 1 or more");
        }
        if self.recording == Recording::Mp4 && (self.jitter_ms > 0.0 || self.drop_rate > 0.0) {
            bail!("sim config [camera]: `jitter_ms` and `drop_rate` need a recording with time stamps (recording = \"mkv-mjpeg\" or \"mkv-h264\")");
        }
        Ok(())
    }
}

/// When the frames of a run were captured and which were stored.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaptureSchedule {
    /// Time stamp of every stored frame (ms, on the recording's 1 ms grid; the first 0,
    /// strictly increasing).
    pub stamps_ms: Vec<i64>,
    /// Capture index (0-based, nominal time index / fps) of every stored frame.
    pub captures: Vec<usize>,
    /// Capture indices of the dropped frames.
    pub dropped: Vec<usize>,
}

impl CaptureSchedule {
    /// The bursts of dropped frames as time gaps [stamp before, stamp after] (s).
    pub fn time_gaps_s(&self) -> Vec<[f64; 2]> {
        self.captures
            .windows(2)
            .zip(self.stamps_ms.windows(2))
            .filter(|(c, _)| c[1] > c[0] + 1)
            .map(|(_, t)| [t[0] as f64 / 1000.0, t[1] as f64 / 1000.0])
            .collect()
    }
}

/// The capture schedule of a run of `captures` frames at `fps`: capture k nominally at
/// k / fps plus Gaussian jitter of `jitter_ms` (capture 0 at exactly 0), rounded to the
/// millisecond and kept strictly increasing; bursts of drops start at each capture with
/// chance `drop_rate`, of geometric length with mean `drop_burst_mean`, never covering
/// the first or the last capture. Deterministic from `seed`.
pub fn capture_schedule(
    captures: usize,
    fps: f64,
    s: &CameraSettings,
    seed: u64,
) -> CaptureSchedule {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut keep = vec![true; captures];
    let q = 1.0 / s.drop_burst_mean.max(1.0);
    let mut k = 1;
    while s.drop_rate > 0.0 && k + 1 < captures {
        if rng.gen::<f64>() < s.drop_rate {
            let u: f64 = rng.gen::<f64>().max(1e-300);
            let extra = if q < 1.0 {
                (u.ln() / (1.0 - q).ln()).floor() as usize
            } else {
                0
            };
            let end = (k + 1 + extra).min(captures - 1);
            keep[k..end].fill(false);
            k = end + 1;
        } else {
            k += 1;
        }
    }
    let mut out = CaptureSchedule {
        stamps_ms: Vec::new(),
        captures: Vec::new(),
        dropped: Vec::new(),
    };
    let mut last = -1i64;
    for (k, &kept) in keep.iter().enumerate() {
        let z: f64 = rng.sample(StandardNormal);
        let t_ms = if k == 0 {
            0.0
        } else {
            1000.0 * k as f64 / fps + s.jitter_ms * z
        };
        if !kept {
            out.dropped.push(k);
            continue;
        }
        let ms = (t_ms.round() as i64).max(last + 1);
        out.stamps_ms.push(ms);
        out.captures.push(k);
        last = ms;
    }
    out
}

pub use crate::io::mkv::RecordingStats;

/// A run recorded as Motion JPEG in Matroska ([`crate::io::mkv::MjpegWriter`]),
/// optionally re-encoded to H.264 when finished.
pub struct MkvWriter<'s> {
    mjpeg: crate::io::mkv::MjpegWriter<'s>,
    h264: Option<(crate::io::TempOutput<'s>, VideoSettings)>,
}

impl<'s> MkvWriter<'s> {
    /// Starts writing `path` (.mkv) into the output set: `width` x `height` frames,
    /// nominally at `fps`, JPEG `quality`, grey (one-channel JPEG) or colour (4:2:2 from BGR) frames; with `h264`
    /// the finished MJPEG recording is re-encoded to H.264 with those settings.
    pub fn create(
        set: &'s crate::io::OutputSet,
        path: &Path,
        size: (usize, usize),
        fps: f64,
        quality: i32,
        grey: bool,
        h264: Option<VideoSettings>,
    ) -> Result<MkvWriter<'s>> {
        let h264 = match h264 {
            Some(v) => {
                if !crate::sim::video::ffmpeg_available() {
                    bail!("ffmpeg not found: it encodes the simulated H.264 videos (apt-get install ffmpeg, or `make deps`)");
                }
                Some((set.temp_file(path)?, v))
            }
            None => None,
        };
        let mjpeg = crate::io::mkv::MjpegWriter::create(set, path, size, fps, quality, grey)?;
        Ok(MkvWriter { mjpeg, h264 })
    }

    /// Appends one frame stamped `stamp_ms` (after the previous frame's): `pixels` are
    /// BGR (3 bytes per pixel) for a colour recording, grey (1 byte) for a grey one,
    /// row-major without padding. Returns the JPEG's size (bytes).
    pub fn write_frame(&mut self, pixels: &[u8], stamp_ms: i64) -> Result<usize> {
        self.mjpeg.write_frame(pixels, stamp_ms)
    }

    /// Finishes the recording (re-encoding it to H.264 if asked) and hands it to its
    /// output set.
    pub fn finish(self) -> Result<RecordingStats> {
        match self.h264 {
            None => self.mjpeg.finish(),
            Some((out, v)) => {
                let (mjpeg, stats) = self.mjpeg.finish_uncommitted()?;
                transcode_h264(mjpeg.path(), out.path(), &v)?;
                out.commit()?;
                Ok(stats)
            }
        }
    }
}

/// Re-encodes the MJPEG Matroska file `src` to H.264 in Matroska at `dst`, every frame
/// kept with its time stamp (`-fps_mode passthrough`, the encoder on the 1 ms time
/// base: otherwise ffmpeg snaps the stamps to the nominal frame rate), bit-exact.
fn transcode_h264(src: &Path, dst: &Path, v: &VideoSettings) -> Result<()> {
    let preset = crate::sim::video::preset_name(v.preset);
    let child = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y", "-i"])
        .arg(src)
        .args(["-map", "0:v:0", "-c:v", "libx264", "-preset", preset])
        .args(["-crf", &v.crf.to_string(), "-pix_fmt", "yuv420p"])
        .args(["-fps_mode", "passthrough", "-enc_time_base:v", "1:1000"])
        .args(["-fflags", "+bitexact"])
        .args([
            "-flags:v",
            "+bitexact",
            "-map_metadata",
            "-1",
            "-f",
            "matroska",
        ])
        .arg(dst)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("{}: cannot start ffmpeg", dst.display()))?;
    let _guard = crate::io::ChildGuard::new(child.id());
    let out = child.wait_with_output()?;
    if !out.status.success() {
        bail!(
            "ffmpeg (H.264 from the MJPEG recording) failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capture_schedule_starts_at_zero_jitters_and_drops_in_bursts() {
        let s = CameraSettings {
            recording: Recording::MkvMjpeg,
            jitter_ms: 2.0,
            drop_rate: 0.05,
            drop_burst_mean: 3.0,
            ..CameraSettings::default()
        };
        let n = 3000;
        let c = capture_schedule(n, 30.0, &s, 5);
        assert_eq!(c.stamps_ms[0], 0);
        assert_eq!(c.captures[0], 0);
        assert_eq!(*c.captures.last().unwrap(), n - 1);
        assert_eq!(c.captures.len() + c.dropped.len(), n);
        assert!(c.stamps_ms.windows(2).all(|w| w[1] > w[0]));
        // Jitter: stamp minus nominal time, standard deviation ~2 ms (rounding adds
        // 1/12 ms^2).
        let dev: Vec<f64> = c
            .captures
            .iter()
            .zip(&c.stamps_ms)
            .skip(1)
            .map(|(&k, &ms)| ms as f64 - 1000.0 * k as f64 / 30.0)
            .collect();
        let sd = (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt();
        assert!((sd - 2.02).abs() < 0.15, "jitter sd {sd} ms");
        // Drops: bursts start at ~5 % of the stored captures, mean length ~3.
        let bursts = c.time_gaps_s().len();
        let mean_len = c.dropped.len() as f64 / bursts as f64;
        eprintln!(
            "{} dropped in {bursts} bursts (mean {mean_len:.2}), jitter {sd:.3} ms",
            c.dropped.len()
        );
        assert!((100..=190).contains(&bursts), "{bursts} bursts");
        assert!((mean_len - 3.0).abs() < 0.5, "mean burst {mean_len}");
        // What the tracker counts from the stamps: round(gap / period) - 1 per gap.
        let counted: usize = c
            .stamps_ms
            .windows(2)
            .map(|w| ((w[1] - w[0]) as f64 / (1000.0 / 30.0)).round() as usize - 1)
            .sum();
        assert_eq!(counted, c.dropped.len());
        // Without jitter and drops: the nominal times rounded to the millisecond.
        let ideal = capture_schedule(4, 30.0, &CameraSettings::default(), 5);
        assert_eq!(ideal.stamps_ms, vec![0, 33, 67, 100]);
        assert!(ideal.dropped.is_empty());
    }

    #[test]
    fn mjpeg_recording_keeps_the_millisecond_stamps_and_the_nominal_rate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mkv");
        let (w, h) = (320, 240);
        let set = crate::io::OutputSet::at_once();
        let mut wr = MkvWriter::create(&set, &path, (w, h), 30.0, 85, false, None).unwrap();
        let stamps = [0i64, 34, 66, 133, 167, 201];
        let mut bgr = vec![0u8; w * h * 3];
        for (k, &ms) in stamps.iter().enumerate() {
            for (i, v) in bgr.iter_mut().enumerate() {
                *v = ((i * 7 + k * 13) % 251) as u8;
            }
            wr.write_frame(&bgr, ms).unwrap();
        }
        let stats = wr.finish().unwrap();
        assert_eq!(stats.frames, 6);
        let mut r = crate::io::video::VideoReader::open(&path).unwrap();
        assert!(r.is_mjpeg());
        assert_eq!(r.size(), (w, h));
        assert_eq!(r.nominal_fps(), Some(30.0));
        let mut data = Vec::new();
        let mut read = Vec::new();
        while let Some((_, pts)) = r.next_packet(&mut data).unwrap() {
            read.push((pts.unwrap() * 1000.0).round() as i64);
            // 4:2:2: the JPEG's luma sampling factors are 2 x 1 (SOF0 component 1).
            let sof = data.windows(2).position(|m| m == [0xFF, 0xC0]).unwrap();
            assert_eq!(data[sof + 11], 0x21);
        }
        assert_eq!(read, stamps);
        // Nothing left beside the file.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
