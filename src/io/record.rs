//! A camera's stream recorded as it arrives, into Matroska. A compressed stream (Motion
//! JPEG, H.264...) is stream-copied packet by packet, never re-encoded, each packet with its
//! own time stamp rescaled to Matroska's 1 ms time base; a raw stream (yuyv422, lavfi's
//! rawvideo) is encoded losslessly with FFV1, frame by frame, with the frames' stamps.
//!
//! The file is created under its final name with `create_new` (an existing file is never
//! replaced) and written as the frames arrive, so a crash keeps what was recorded up to
//! the last packet FFmpeg flushed. [`Stamping::stamp_s`] gives the time stamp a packet
//! will have when the file is read back ([`crate::io::video::VideoReader`] computes
//! `pts * time_base` from the file's own integers), so a trajectory tracked live from the
//! camera is the one a later `track` of the recording gives, to the bit.

use anyhow::{anyhow, bail, Context, Result};
use ffmpeg::format::Pixel;
use ffmpeg_next as ffmpeg;
use std::path::{Path, PathBuf};

/// What an input stream is, for recording it.
#[derive(Clone)]
pub struct StreamInfo {
    /// The stream's codec parameters.
    pub parameters: ffmpeg::codec::Parameters,
    /// Its time base.
    pub time_base: ffmpeg::Rational,
    /// Its nominal frame rate (0/1 when unknown).
    pub avg_frame_rate: ffmpeg::Rational,
}

impl std::fmt::Debug for StreamInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamInfo")
            .field("codec", &self.parameters.id())
            .field("time_base", &self.time_base)
            .field("avg_frame_rate", &self.avg_frame_rate)
            .finish()
    }
}

impl StreamInfo {
    /// Whether the stream carries raw frames (to be encoded), not compressed packets (to
    /// be copied).
    pub fn is_raw(&self) -> bool {
        matches!(
            self.parameters.id(),
            ffmpeg::codec::Id::RAWVIDEO | ffmpeg::codec::Id::WRAPPED_AVFRAME
        )
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RecordStats {
    /// Packets (frames) written.
    pub frames: usize,
    /// Bytes of packet data written.
    pub bytes: u64,
    /// Packets refused by the muxer (a time stamp that did not increase): counted, never
    /// silently dropped.
    pub refused: usize,
}

/// How packets reach the file.
enum Mode {
    /// Stream copy: packets as the camera gave them.
    Copy,
    /// FFV1: raw frames encoded losslessly, converted first when FFV1 cannot store their
    /// pixel format as it is.
    Ffv1(Box<Ffv1>),
}

/// The FFV1 encoder and the conversion of frames into a format it stores.
struct Ffv1 {
    encoder: ffmpeg::encoder::Video,
    /// Packed formats (yuyv422...) are unpacked losslessly into a planar one first.
    convert: Option<(ffmpeg::software::scaling::Context, ffmpeg::frame::Video)>,
    packet: ffmpeg::Packet,
}

/// A recording in progress (see the module doc).
pub struct Recorder {
    octx: Option<ffmpeg::format::context::Output>,
    path: PathBuf,
    mode: Mode,
    in_tb: ffmpeg::Rational,
    out_tb: ffmpeg::Rational,
    last_dts: Option<i64>,
    stats: RecordStats,
    error: Option<String>,
}

// SAFETY: every FFmpeg object of the recorder (output context, encoder, scaler, packet)
// is owned by it alone; the recorder is used by one thread at a time (behind a mutex).
unsafe impl Send for Recorder {}

/// The input's time base and the recording's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamping {
    in_tb: ffmpeg::Rational,
    out_tb: ffmpeg::Rational,
}

impl Stamping {
    /// The time stamp (s) that a packet or frame stamped `ts` in the input's time base
    /// has in the recording, computed as the reader of the file computes it.
    pub fn stamp_s(&self, ts: i64) -> f64 {
        rescale(ts, self.in_tb, self.out_tb) as f64 * rational_f64(self.out_tb)
    }
}

/// Matroska's time base (the muxer sets every stream's to 1 ms).
const MKV_TIME_BASE: (i32, i32) = (1, 1000);

impl Recorder {
    /// Starts recording `stream` into `path` (.mkv), which must not exist.
    pub fn create(path: &Path, stream: &StreamInfo) -> Result<Recorder> {
        ffmpeg::init().map_err(|e| anyhow!("FFmpeg: {e}"))?;
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .with_context(|| format!("{}: cannot create the recording", path.display()))?;
        let r = Self::open(path, stream);
        if r.is_err() {
            let _ = std::fs::remove_file(path);
        }
        r.with_context(|| format!("{}: cannot start the recording", path.display()))
    }

    fn open(path: &Path, stream: &StreamInfo) -> Result<Recorder> {
        let mut octx = ffmpeg::format::output_as(&path, "matroska")?;
        let mode = if stream.is_raw() {
            let ffv1 = Ffv1::new(stream, octx.format().flags())?;
            let mut st = octx.add_stream(None::<ffmpeg::Codec>)?;
            st.set_parameters(&ffv1.encoder);
            set_rates(&mut st, stream);
            Mode::Ffv1(Box::new(ffv1))
        } else {
            let mut st = octx.add_stream(None::<ffmpeg::Codec>)?;
            st.set_parameters(stream.parameters.clone());
            // SAFETY: a plain field of the new stream's parameters, before the header:
            // the input's codec tag has no meaning in Matroska.
            unsafe { (*(*st.as_mut_ptr()).codecpar).codec_tag = 0 };
            set_rates(&mut st, stream);
            Mode::Copy
        };
        octx.write_header()?;
        let out_tb = octx
            .stream(0)
            .map(|s| s.time_base())
            .unwrap_or(MKV_TIME_BASE.into());
        Ok(Recorder {
            octx: Some(octx),
            path: path.to_path_buf(),
            mode,
            in_tb: stream.time_base,
            out_tb,
            last_dts: None,
            stats: RecordStats::default(),
            error: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How the input's time stamps become the recording's.
    pub fn stamping(&self) -> Stamping {
        Stamping {
            in_tb: self.in_tb,
            out_tb: self.out_tb,
        }
    }

    /// Writes a compressed packet (stream copy); ignored in FFV1 mode, where frames are
    /// recorded instead. A failure is kept and reported by [`Recorder::finish`].
    pub fn packet(&mut self, packet: &ffmpeg::Packet) {
        if !matches!(self.mode, Mode::Copy) || self.error.is_some() {
            return;
        }
        let mut p = packet.clone();
        p.set_stream(0);
        p.set_position(-1);
        p.rescale_ts(self.in_tb, self.out_tb);
        self.write(p);
    }

    /// Encodes a raw frame (FFV1 mode); ignored in stream-copy mode. A failure is kept
    /// and reported by [`Recorder::finish`].
    pub fn frame(&mut self, frame: &ffmpeg::frame::Video) {
        if self.error.is_some() {
            return;
        }
        let (in_tb, out_tb) = (self.in_tb, self.out_tb);
        let Mode::Ffv1(ffv1) = &mut self.mode else {
            return;
        };
        let packets = ffv1.encode(frame, in_tb, out_tb);
        match packets {
            Ok(v) => {
                for p in v {
                    self.write(p);
                }
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Hands a packet to the muxer, refusing (and counting) one whose time stamp does not
    /// increase.
    fn write(&mut self, p: ffmpeg::Packet) {
        let dts = p.dts().or(p.pts());
        if let (Some(d), Some(last)) = (dts, self.last_dts) {
            if d <= last {
                self.stats.refused += 1;
                return;
            }
        }
        let n = p.size() as u64;
        let Some(octx) = self.octx.as_mut() else {
            return;
        };
        match p.write_interleaved(octx) {
            Ok(()) => {
                self.last_dts = dts;
                self.stats.frames += 1;
                self.stats.bytes += n;
            }
            Err(e) => self.error = Some(format!("cannot write a packet: {e}")),
        }
    }

    /// Finishes the file (the encoder's last packets, the trailer) and says what it holds;
    /// an error while recording is reported here, the file keeping what was written.
    pub fn finish(mut self) -> Result<RecordStats> {
        let (in_tb, out_tb) = (self.in_tb, self.out_tb);
        if let Mode::Ffv1(ffv1) = &mut self.mode {
            match ffv1.flush(in_tb, out_tb) {
                Ok(v) => {
                    for p in v {
                        self.write(p);
                    }
                }
                Err(e) => self.error = self.error.take().or(Some(format!("{e:#}"))),
            }
        }
        let mut octx = self
            .octx
            .take()
            .ok_or_else(|| anyhow!("recording already finished"))?;
        let trailer = octx.write_trailer();
        drop(octx);
        if let Some(e) = self.error.take() {
            bail!("{}: {e}", self.path.display());
        }
        trailer.map_err(|e| anyhow!("{}: cannot finish the file: {e}", self.path.display()))?;
        Ok(self.stats)
    }
}

/// The stream's nominal frame rate written as the Matroska track's default duration, so
/// the recording announces the frame rate the camera did.
fn set_rates(st: &mut ffmpeg::format::stream::StreamMut, stream: &StreamInfo) {
    st.set_time_base(MKV_TIME_BASE);
    if stream.avg_frame_rate.numerator() > 0 && stream.avg_frame_rate.denominator() > 0 {
        st.set_avg_frame_rate(stream.avg_frame_rate);
        st.set_rate(stream.avg_frame_rate);
    }
}

/// `ts` from time base `from` to `to`, rounded as av_packet_rescale_ts rounds.
fn rescale(ts: i64, from: ffmpeg::Rational, to: ffmpeg::Rational) -> i64 {
    let rnd = ffmpeg::ffi::AVRounding::AV_ROUND_NEAR_INF as u32
        | ffmpeg::ffi::AVRounding::AV_ROUND_PASS_MINMAX as u32;
    // SAFETY: pure arithmetic on plain values.
    unsafe {
        ffmpeg::ffi::av_rescale_q_rnd(
            ts,
            from.into(),
            to.into(),
            std::mem::transmute::<u32, ffmpeg::ffi::AVRounding>(rnd),
        )
    }
}

/// A rational as the video reader turns it into seconds.
fn rational_f64(r: ffmpeg::Rational) -> f64 {
    f64::from(r)
}

impl Ffv1 {
    /// An FFV1 encoder for the stream's frames (in their own pixel format where FFV1
    /// stores it, else unpacked losslessly into a planar format of the same sampling).
    fn new(stream: &StreamInfo, out_flags: ffmpeg::format::Flags) -> Result<Ffv1> {
        let codec = ffmpeg::encoder::find(ffmpeg::codec::Id::FFV1)
            .ok_or_else(|| anyhow!("this FFmpeg has no FFV1 encoder"))?;
        let par = &stream.parameters;
        // SAFETY: reading plain fields of valid codec parameters.
        let (w, h, fmt) = unsafe {
            let p = &*par.as_ptr();
            (p.width as u32, p.height as u32, p.format)
        };
        // SAFETY: the parameters' format is an AVPixelFormat value.
        let input =
            Pixel::from(unsafe { std::mem::transmute::<i32, ffmpeg::ffi::AVPixelFormat>(fmt) });
        let (stored, range) = stored_format(input);
        let mut ctx = ffmpeg::codec::context::Context::new_with_codec(codec)
            .encoder()
            .video()?;
        ctx.set_width(w);
        ctx.set_height(h);
        ctx.set_format(stored);
        ctx.set_time_base(MKV_TIME_BASE);
        if let Some(r) = range {
            ctx.set_color_range(r);
        }
        if out_flags.contains(ffmpeg::format::Flags::GLOBAL_HEADER) {
            ctx.set_flags(ffmpeg::codec::Flags::GLOBAL_HEADER);
        }
        let mut opts = ffmpeg::Dictionary::new();
        opts.set("level", "3");
        opts.set("slicecrc", "1");
        let encoder = ctx
            .open_as_with(codec, opts)
            .map_err(|e| anyhow!("cannot open the FFV1 encoder for {input:?}: {e}"))?;
        let convert = if stored != input && range.is_none() {
            let sws = ffmpeg::software::scaling::Context::get(
                input,
                w,
                h,
                stored,
                w,
                h,
                ffmpeg::software::scaling::Flags::POINT,
            )
            .map_err(|e| anyhow!("cannot convert {input:?} frames for FFV1: {e}"))?;
            Some((sws, ffmpeg::frame::Video::empty()))
        } else {
            None
        };
        Ok(Ffv1 {
            encoder,
            convert,
            packet: ffmpeg::Packet::empty(),
        })
    }

    /// Encodes one frame; the packets it gave, stamped in the file's time base.
    fn encode(
        &mut self,
        frame: &ffmpeg::frame::Video,
        in_tb: ffmpeg::Rational,
        out_tb: ffmpeg::Rational,
    ) -> Result<Vec<ffmpeg::Packet>> {
        let pts = frame.pts().or(frame.timestamp());
        let to_send = match self.convert.as_mut() {
            Some((sws, out)) => {
                sws.run(frame, out)?;
                out.set_pts(pts);
                &*out
            }
            None => frame,
        };
        // The frame's own stamp in the file's time base; the frame is borrowed, so the
        // stamp is set on a shallow copy that shares its buffers.
        let mut f = to_send.clone();
        f.set_pts(pts.map(|t| rescale(t, in_tb, out_tb)));
        if self.convert.is_none() && f.format() != self.encoder.format() {
            // A full-range format (yuvj422p...) stored as its planar twin: same bytes.
            // SAFETY: a plain field of the copy, which owns its own AVFrame struct.
            unsafe {
                (*f.as_mut_ptr()).format =
                    ffmpeg::ffi::AVPixelFormat::from(self.encoder.format()) as i32
            };
        }
        self.encoder.send_frame(&f)?;
        self.drain()
    }

    /// The encoder's remaining packets.
    fn flush(
        &mut self,
        _in: ffmpeg::Rational,
        _out: ffmpeg::Rational,
    ) -> Result<Vec<ffmpeg::Packet>> {
        self.encoder.send_eof()?;
        self.drain()
    }

    fn drain(&mut self) -> Result<Vec<ffmpeg::Packet>> {
        let mut v = Vec::new();
        while self.encoder.receive_packet(&mut self.packet).is_ok() {
            self.packet.set_stream(0);
            v.push(std::mem::replace(&mut self.packet, ffmpeg::Packet::empty()));
        }
        Ok(v)
    }
}

/// The pixel format FFV1 stores `input` as, and (for a full-range twin) the colour range
/// to keep: planar YUV and grey as they are, full-range YUV as its planar twin with the
/// range, packed formats unpacked (yuyv422 to yuv422p, RGB to planar GBR).
fn stored_format(input: Pixel) -> (Pixel, Option<ffmpeg::color::Range>) {
    use ffmpeg::color::Range;
    match input {
        Pixel::YUV420P
        | Pixel::YUV422P
        | Pixel::YUV444P
        | Pixel::YUV411P
        | Pixel::YUV410P
        | Pixel::GRAY8
        | Pixel::GRAY16LE
        | Pixel::YUV420P10LE
        | Pixel::YUV422P10LE
        | Pixel::YUV444P10LE
        | Pixel::GBRP => (input, None),
        Pixel::YUVJ420P => (Pixel::YUV420P, Some(Range::JPEG)),
        Pixel::YUVJ422P => (Pixel::YUV422P, Some(Range::JPEG)),
        Pixel::YUVJ444P => (Pixel::YUV444P, Some(Range::JPEG)),
        Pixel::YUYV422 | Pixel::UYVY422 => (Pixel::YUV422P, None),
        Pixel::NV12 | Pixel::NV21 => (Pixel::YUV420P, None),
        Pixel::RGB24 | Pixel::BGR24 | Pixel::RGBA | Pixel::BGRA | Pixel::ARGB | Pixel::ABGR => {
            (Pixel::GBRP, None)
        }
        _ => (Pixel::YUV444P, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn existing_files_are_never_replaced() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a18_nc_01.mkv");
        std::fs::write(&p, b"the camera's earlier run").unwrap();
        let info = StreamInfo {
            parameters: ffmpeg::codec::Parameters::new(),
            time_base: (1, 1000).into(),
            avg_frame_rate: (30, 1).into(),
        };
        let e = Recorder::create(&p, &info).err().unwrap();
        assert!(
            format!("{e:#}").contains("cannot create the recording"),
            "{e:#}"
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"the camera's earlier run");
    }

    #[test]
    fn stamps_are_rescaled_to_whole_milliseconds_as_the_reader_reads_them() {
        let (us, ms) = (
            ffmpeg::Rational::new(1, 1_000_000),
            ffmpeg::Rational::new(1, 1000),
        );
        assert_eq!(rescale(1_234_567_499, us, ms), 1_234_567);
        assert_eq!(rescale(1_234_567_500, us, ms), 1_234_568);
        assert_eq!(rational_f64(ms), 0.001);
    }
}
