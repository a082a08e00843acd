//! Motion JPEG in Matroska, written: every frame a JPEG from libjpeg-turbo (grey, or
//! 4:2:2 from BGR), muxed by libavformat at millisecond time stamps, into a temporary
//! file renamed into place when complete. What `undistort` writes videos as, and what
//! the simulator's UVC camera records.

use anyhow::{anyhow, bail, Context, Result};
use ffmpeg_next as ffmpeg;
use std::path::Path;

/// What a finished recording holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct RecordingStats {
    /// Frames stored.
    pub frames: usize,
    /// Bytes of JPEG data in all.
    pub jpeg_bytes: u64,
}

/// A Motion JPEG recording in Matroska (time base 1/1000 s, each packet's time stamp the
/// frame's stamp in ms), bit-exact (no random ids, no dates).
pub struct MjpegWriter<'s> {
    octx: Option<ffmpeg::format::context::Output>,
    out: Option<crate::io::TempOutput<'s>>,
    compressor: turbojpeg::Compressor,
    jpeg: Vec<u8>,
    width: usize,
    height: usize,
    grey: bool,
    last_ms: Option<i64>,
    stats: RecordingStats,
}

impl<'s> MjpegWriter<'s> {
    /// Starts writing `path` (.mkv) into the output set: `width` x `height` frames,
    /// nominally at `fps`, JPEG `quality` (1-100), grey (one-channel JPEG) or colour
    /// (4:2:2 from BGR) frames.
    pub fn create(
        set: &'s crate::io::OutputSet,
        path: &Path,
        size: (usize, usize),
        fps: f64,
        quality: i32,
        grey: bool,
    ) -> Result<MjpegWriter<'s>> {
        MjpegWriter::start(set, path, size, (fps, quality, grey), None)
    }

    /// Like [`MjpegWriter::create`], with `note` in the file's `comment` tag (read back by
    /// [`note_of`]).
    pub fn create_noted(
        set: &'s crate::io::OutputSet,
        path: &Path,
        size: (usize, usize),
        fps: f64,
        quality: i32,
        grey: bool,
        note: &str,
    ) -> Result<MjpegWriter<'s>> {
        MjpegWriter::start(set, path, size, (fps, quality, grey), Some(note))
    }

    fn start(
        set: &'s crate::io::OutputSet,
        path: &Path,
        (width, height): (usize, usize),
        (fps, quality, grey): (f64, i32, bool),
        note: Option<&str>,
    ) -> Result<MjpegWriter<'s>> {
        ffmpeg::init().map_err(|e| anyhow!("FFmpeg: {e}"))?;
        if !(1..=100).contains(&quality) {
            bail!(
                "{}: JPEG quality must be 1-100, got {quality}",
                path.display()
            );
        }
        let out = set.temp_file(path)?;
        let octx = open_mkv(out.path(), (width, height), fps, grey, note)
            .with_context(|| format!("{}: cannot start the Matroska file", path.display()))?;
        let mut compressor = turbojpeg::Compressor::new()?;
        compressor.set_quality(quality)?;
        compressor.set_subsamp(if grey {
            turbojpeg::Subsamp::Gray
        } else {
            turbojpeg::Subsamp::Sub2x1
        })?;
        let cap = compressor.buf_len(width, height)?;
        Ok(MjpegWriter {
            octx: Some(octx),
            out: Some(out),
            compressor,
            jpeg: vec![0; cap],
            width,
            height,
            grey,
            last_ms: None,
            stats: RecordingStats {
                frames: 0,
                jpeg_bytes: 0,
            },
        })
    }

    /// Appends one frame stamped `stamp_ms` (after the previous frame's): `pixels` are
    /// BGR (3 bytes per pixel) for a colour recording, grey (1 byte) for a grey one,
    /// row-major without padding. Returns the JPEG's size (bytes).
    pub fn write_frame(&mut self, pixels: &[u8], stamp_ms: i64) -> Result<usize> {
        let (format, bpp) = if self.grey {
            (turbojpeg::PixelFormat::GRAY, 1)
        } else {
            (turbojpeg::PixelFormat::BGR, 3)
        };
        if pixels.len() != self.width * self.height * bpp {
            bail!(
                "frame has {} bytes, expected {}",
                pixels.len(),
                self.width * self.height * bpp
            );
        }
        if let Some(last) = self.last_ms.filter(|&l| stamp_ms <= l) {
            bail!("time stamp {stamp_ms} ms does not follow {last} ms");
        }
        let image = turbojpeg::Image {
            pixels,
            width: self.width,
            pitch: self.width * bpp,
            height: self.height,
            format,
        };
        let n = self.compressor.compress_to_slice(image, &mut self.jpeg)?;
        let octx = self
            .octx
            .as_mut()
            .ok_or_else(|| anyhow!("recording already finished"))?;
        let mut pkt = ffmpeg::Packet::copy(&self.jpeg[..n]);
        pkt.set_stream(0);
        pkt.set_pts(Some(stamp_ms));
        pkt.set_dts(Some(stamp_ms));
        pkt.set_flags(ffmpeg::codec::packet::Flags::KEY);
        pkt.write_interleaved(octx)
            .map_err(|e| anyhow!("cannot write a frame: {e}"))?;
        self.last_ms = Some(stamp_ms);
        self.stats.frames += 1;
        self.stats.jpeg_bytes += n as u64;
        Ok(n)
    }

    /// Finishes the file and hands it to its output set.
    pub fn finish(self) -> Result<RecordingStats> {
        let (out, stats) = self.finish_uncommitted()?;
        out.commit()?;
        Ok(stats)
    }

    /// Finishes the file but leaves it in its temporary place (for a writer that makes
    /// something else of it, like the simulator's H.264 re-encoding).
    pub fn finish_uncommitted(mut self) -> Result<(crate::io::TempOutput<'s>, RecordingStats)> {
        let mut octx = self
            .octx
            .take()
            .ok_or_else(|| anyhow!("recording already finished"))?;
        octx.write_trailer()
            .map_err(|e| anyhow!("cannot finish the Matroska file: {e}"))?;
        drop(octx);
        let out = self
            .out
            .take()
            .ok_or_else(|| anyhow!("recording already finished"))?;
        Ok((out, self.stats))
    }
}

/// The `comment` tag of a Matroska (or any FFmpeg-readable) file, None when it has none
/// or cannot be opened.
pub fn note_of(path: &Path) -> Option<String> {
    // Quiet: a file that is no video is an answer (None), not a log line.
    crate::io::video::init();
    let ictx = ffmpeg::format::input(&path).ok()?;
    let note = ictx.metadata().get("comment").map(str::to_string);
    note
}

/// Opens a Matroska file with one Motion JPEG stream (time base 1/1000 s, nominal
/// frame rate `fps`; `note` in its `comment` tag), header written; bit-exact (no random
/// ids, no dates).
fn open_mkv(
    path: &Path,
    (width, height): (usize, usize),
    fps: f64,
    grey: bool,
    note: Option<&str>,
) -> Result<ffmpeg::format::context::Output> {
    let mut octx = ffmpeg::format::output_as(&path, "matroska")?;
    if let Some(n) = note {
        let mut tags = ffmpeg::Dictionary::new();
        tags.set("comment", n);
        octx.set_metadata(tags);
    }
    // SAFETY: plain fields of the freshly allocated output context and its new stream's
    // codec parameters, set before the header is written.
    unsafe {
        (*octx.as_mut_ptr()).flags |= ffmpeg::ffi::AVFMT_FLAG_BITEXACT;
    }
    let mut st = octx.add_stream(None::<ffmpeg::Codec>)?;
    st.set_time_base((1, 1000));
    st.set_avg_frame_rate(ffmpeg::Rational::from(fps));
    st.set_rate(ffmpeg::Rational::from(fps));
    unsafe {
        let par = (*st.as_mut_ptr()).codecpar;
        (*par).codec_type = ffmpeg::ffi::AVMediaType::AVMEDIA_TYPE_VIDEO;
        (*par).codec_id = ffmpeg::ffi::AVCodecID::AV_CODEC_ID_MJPEG;
        (*par).width = width as i32;
        (*par).height = height as i32;
        (*par).format = if grey {
            ffmpeg::ffi::AVPixelFormat::AV_PIX_FMT_GRAY8 as i32
        } else {
            ffmpeg::ffi::AVPixelFormat::AV_PIX_FMT_YUVJ422P as i32
        };
        (*par).color_range = ffmpeg::ffi::AVColorRange::AVCOL_RANGE_JPEG;
    }
    octx.write_header()?;
    Ok(octx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_note_is_kept_in_the_comment_tag() {
        let d = tempfile::tempdir().unwrap();
        let set = crate::io::OutputSet::at_once();
        let grey = vec![128u8; 64 * 48];
        for (name, note) in [
            ("noted.mkv", Some("omnitrack test note")),
            ("plain.mkv", None),
        ] {
            let p = d.path().join(name);
            let mut w = match note {
                Some(n) => MjpegWriter::create_noted(&set, &p, (64, 48), 30.0, 90, true, n),
                None => MjpegWriter::create(&set, &p, (64, 48), 30.0, 90, true),
            }
            .unwrap();
            w.write_frame(&grey, 0).unwrap();
            w.write_frame(&grey, 33).unwrap();
            assert_eq!(w.finish().unwrap().frames, 2);
            assert_eq!(note_of(&p).as_deref(), note, "{name}");
        }
        assert_eq!(note_of(&d.path().join("missing.mkv")), None);
    }
}
