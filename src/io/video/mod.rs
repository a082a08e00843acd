//! Video files through FFmpeg's libraries, in process: the luma plane of every decoded
//! frame (no colour conversion; formats without a luma plane are converted to GRAY8 with
//! swscale), its presentation time stamp from the stream, and whether the decoder found it
//! damaged. Colour (BGR24) is converted only on request ([`VideoReader::bgr`]).
//!
//! A frame is damaged when the decoder flags it (AV_FRAME_FLAG_CORRUPT, decode_error_flags:
//! H.264 and H.265 conceal errors and say so), when decoding failed on packets before it
//! and it is not a key frame, and until the next intact key frame after a damaged one.
//! Decoders that do not flag concealment (MJPEG...) run with AV_EF_EXPLODE: their broken
//! frames fail and are missing, counted as decoding errors.
//!
//! Frame threads decode H.264 and H.265 (and any codec that supports them); the decoded
//! frame, the packet, and the conversion buffers are reused, so the hot path allocates
//! nothing beyond what FFmpeg itself does.

use anyhow::{anyhow, bail, Result};
use ffmpeg::codec::packet::Mut as _;
use ffmpeg::codec::threading;
use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::util::frame::Video as AvFrame;
use ffmpeg_next as ffmpeg;
use std::path::{Path, PathBuf};

mod device;

pub use device::DeviceSpec;
use device::{is_again, open_nonblocking, register_devices, Interrupt, AGAIN_WAIT};

/// One decoded frame's description (its pixels are [`VideoReader::luma`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameInfo {
    /// 0-based index among the decoded frames.
    pub index: usize,
    /// Presentation time stamp (s, in the stream's time base; the best-effort time stamp
    /// where the PTS is missing); `None` when the stream has neither.
    pub pts_s: Option<f64>,
    /// The decoder flagged the frame corrupt (AV_FRAME_FLAG_CORRUPT) or concealed errors
    /// in it (decode_error_flags).
    pub corrupt: bool,
    /// Decoding errors (failed packets) since the previous decoded frame.
    pub errors_before: usize,
    /// The frame is not to be measured: corrupt, or it follows a decoding error and is
    /// not a key frame (its references may be damaged), or an earlier damaged frame has
    /// not been followed by an intact key frame yet.
    pub damaged: bool,
}

/// A borrowed 8-bit plane: `height` rows of `width` bytes, `stride` bytes apart.
#[derive(Debug, Clone, Copy)]
pub struct Plane<'a> {
    /// The pixels (at least `stride * (height - 1) + width * bytes_per_pixel` bytes).
    pub data: &'a [u8],
    /// Bytes from one row to the next.
    pub stride: usize,
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl Plane<'_> {
    /// Copies a one-byte-per-pixel plane into `buf` without row padding (`buf` is reused:
    /// no allocation once it has the size).
    pub fn copy_compact(&self, buf: &mut Vec<u8>) {
        let (w, h) = (self.width, self.height);
        buf.resize(w * h, 0);
        if self.stride == w {
            buf.copy_from_slice(&self.data[..w * h]);
        } else {
            for (r, row) in buf.chunks_exact_mut(w).enumerate() {
                let s = r * self.stride;
                row.copy_from_slice(&self.data[s..s + w]);
            }
        }
    }
}

/// The luma plane of a frame handed over by [`VideoReader::take_frame`] (its first
/// plane).
pub fn luma_of(f: &ffmpeg::frame::Video) -> Plane<'_> {
    Plane {
        data: f.data(0),
        stride: f.stride(0),
        width: f.width() as usize,
        height: f.height() as usize,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Reading,
    Draining,
    Done,
}

/// A video file opened for decoding.
pub struct VideoReader {
    path: PathBuf,
    input: ffmpeg::format::context::Input,
    decoder: ffmpeg::decoder::Video,
    stream: usize,
    time_base: f64,
    fps: Option<f64>,
    announced: usize,
    estimated: usize,
    duration_s: f64,
    mjpeg: bool,
    width: usize,
    height: usize,
    packet: ffmpeg::Packet,
    packet_pending: bool,
    frame: AvFrame,
    gray: Option<(scaling::Context, AvFrame)>,
    bgr: Option<(scaling::Context, AvFrame)>,
    decoded: usize,
    errors_pending: usize,
    errors_total: usize,
    tainted: bool,
    read_errors: usize,
    stop_reason: Option<String>,
    /// Motion JPEG: the remains of a frame that came in the previous packet after its
    /// image (its start-of-image marker destroyed), handed out next as a packet of its own.
    tail: Option<Vec<u8>>,
    state: State,
    /// What the stream is, for recording it.
    stream_info: crate::io::record::StreamInfo,
    /// Every packet (or, for a raw stream, every decoded frame) is also recorded here.
    recorder: Option<SharedRecorder>,
    /// With a recorder: time stamps as the recording will have them (1 ms steps).
    restamp: Option<crate::io::record::Stamping>,
    /// Ends a blocked read: a stop request, or a camera that stopped delivering.
    interrupt: Option<Box<Interrupt>>,
}

/// A recording shared by the reader, which writes into it, and whoever finishes it.
pub type SharedRecorder = std::sync::Arc<std::sync::Mutex<crate::io::record::Recorder>>;

impl Drop for VideoReader {
    fn drop(&mut self) {
        // SAFETY: a plain field of the input context, which is dropped after this.
        unsafe {
            (*self.input.as_mut_ptr()).interrupt_callback.callback = None;
            (*self.input.as_mut_ptr()).interrupt_callback.opaque = std::ptr::null_mut();
        }
    }
}

// SAFETY: every FFmpeg object in the reader (format context, decoder, packet, frames,
// swscale contexts) is owned by it alone and never shared; moving the whole reader to
// another thread (the decoding thread) is what FFmpeg allows.
unsafe impl Send for VideoReader {}

/// Consecutive container read errors after which reading gives up.
const MAX_READ_ERRORS: usize = 64;

/// FFmpeg initialised once, its log quiet (below fatal).
pub(crate) fn init() {
    static INIT: std::sync::Once = std::sync::Once::new();
    INIT.call_once(|| {
        let _ = ffmpeg::init();
        // Decoding errors are counted and reported per frame; FFmpeg's own log lines
        // would only repeat them on stderr.
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Fatal);
    });
}

fn rational(r: ffmpeg::Rational) -> Option<f64> {
    (r.numerator() > 0 && r.denominator() > 0).then(|| f64::from(r))
}

/// Pixel formats whose plane 0 is an 8-bit luma plane, one byte per pixel.
fn has_luma_plane(f: Pixel) -> bool {
    matches!(
        f,
        Pixel::GRAY8
            | Pixel::YUV420P
            | Pixel::YUV422P
            | Pixel::YUV444P
            | Pixel::YUV440P
            | Pixel::YUV411P
            | Pixel::YUV410P
            | Pixel::YUVJ420P
            | Pixel::YUVJ422P
            | Pixel::YUVJ444P
            | Pixel::YUVJ440P
            | Pixel::YUVJ411P
            | Pixel::YUVA420P
            | Pixel::YUVA422P
            | Pixel::YUVA444P
            | Pixel::NV12
            | Pixel::NV21
            | Pixel::NV16
    )
}

impl VideoReader {
    /// Opens `path` and its best video stream; errors are one line naming the file.
    pub fn open(path: &Path) -> Result<VideoReader> {
        init();
        if !path.is_file() {
            bail!("{}: no such file", path.display());
        }
        let input = ffmpeg::format::input(&path)
            .map_err(|e| anyhow!("{}: cannot open as a video: {e}", path.display()))?;
        Self::from_input(path, input)
    }

    /// Opens a live camera through libavdevice (e.g. V4L2), asking it for the spec's
    /// options; its time stamps are the driver's.
    pub fn open_device(dev: &DeviceSpec) -> Result<VideoReader> {
        init();
        register_devices().map_err(|e| anyhow!("{}: {e}", dev.path))?;
        let name = std::ffi::CString::new(dev.format.as_str())
            .map_err(|_| anyhow!("{}: bad input format name `{}`", dev.path, dev.format))?;
        // SAFETY: a look-up by a NUL-terminated name in libavformat's static table; the
        // result, when not null, points to a static AVInputFormat.
        let fmt = unsafe { ffmpeg::ffi::av_find_input_format(name.as_ptr()) };
        if fmt.is_null() {
            bail!(
                "{}: libavdevice has no `{}` input on this machine",
                dev.path,
                dev.format
            );
        }
        let mut opts = ffmpeg::Dictionary::new();
        for (k, v) in &dev.options {
            opts.set(k, v);
        }
        let interrupt = Interrupt::new();
        let input = open_nonblocking(&dev.path, fmt, opts, &interrupt)
            .map_err(|e| anyhow!("{}: cannot open the camera: {e}", dev.path))?;
        let mut r = Self::from_input(Path::new(&dev.path), input)?;
        r.interrupt = Some(interrupt);
        Ok(r)
    }

    /// The reader of an opened input's best video stream.
    fn from_input(path: &Path, input: ffmpeg::format::context::Input) -> Result<VideoReader> {
        let name = path.display();
        let st = input
            .streams()
            .best(ffmpeg::media::Type::Video)
            .ok_or_else(|| anyhow!("{name}: cannot open as a video: it holds no video stream"))?;
        let stream = st.index();
        let time_base = rational(st.time_base()).unwrap_or(0.0);
        let fps = rational(st.avg_frame_rate())
            .or_else(|| rational(st.rate()))
            .filter(|f| f.is_finite() && *f > 0.0 && *f < 10_000.0);
        let announced = usize::try_from(st.frames()).unwrap_or(0);
        let duration_s = if st.duration() > 0 {
            st.duration() as f64 * time_base
        } else if input.duration() > 0 {
            input.duration() as f64 / f64::from(ffmpeg::ffi::AV_TIME_BASE)
        } else {
            0.0
        };
        let estimated = if announced > 0 {
            announced
        } else {
            fps.map(|f| (duration_s * f).round().max(0.0) as usize)
                .unwrap_or(0)
        };
        let mut ctx = ffmpeg::codec::context::Context::from_parameters(st.parameters())
            .map_err(|e| anyhow!("{name}: cannot read the video stream's parameters: {e}"))?;
        let codec_id = st.parameters().id();
        if !matches!(codec_id, ffmpeg::codec::Id::H264 | ffmpeg::codec::Id::HEVC) {
            // H.264 and H.265 conceal damaged slices and flag the frame (decode_error_flags);
            // other decoders (MJPEG...) log the error and return a partly decoded frame
            // unflagged, so they are told to fail on it instead: the frame is counted as a
            // decoding error and missing, never measured.
            // SAFETY: setting a plain field of the codec context before it is opened.
            unsafe {
                (*ctx.as_mut_ptr()).err_recognition |= ffmpeg::ffi::AV_EF_EXPLODE;
            }
        }
        ctx.set_threading(threading::Config {
            kind: threading::Type::Frame,
            count: 0,
            ..Default::default()
        });
        let decoder = ctx.decoder().video().map_err(|e| {
            anyhow!("{name}: cannot decode the video stream (no decoder for its codec?): {e}")
        })?;
        let (width, height) = (decoder.width() as usize, decoder.height() as usize);
        if width == 0 || height == 0 {
            bail!("{name}: the video stream has no frame size");
        }
        let stream_info = crate::io::record::StreamInfo {
            parameters: st.parameters(),
            time_base: st.time_base(),
            avg_frame_rate: st.avg_frame_rate(),
        };
        Ok(VideoReader {
            path: path.to_path_buf(),
            input,
            decoder,
            stream,
            time_base,
            fps,
            announced,
            estimated,
            duration_s,
            mjpeg: codec_id == ffmpeg::codec::Id::MJPEG,
            width,
            height,
            packet: ffmpeg::Packet::empty(),
            packet_pending: false,
            frame: AvFrame::empty(),
            gray: None,
            bgr: None,
            decoded: 0,
            errors_pending: 0,
            errors_total: 0,
            tainted: false,
            read_errors: 0,
            stop_reason: None,
            tail: None,
            state: State::Reading,
            stream_info,
            recorder: None,
            restamp: None,
            interrupt: None,
        })
    }

    /// The stream's nominal frame rate (avg_frame_rate, else r_frame_rate).
    pub fn nominal_fps(&self) -> Option<f64> {
        self.fps
    }

    /// Frames the container announces (0 when it does not say).
    pub fn frames_announced(&self) -> usize {
        self.announced
    }

    /// The duration the container or stream states (s), 0 when it states none.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Frames announced, or estimated from the duration and frame rate (progress bars).
    pub fn frames_estimated(&self) -> usize {
        self.estimated
    }

    /// Frame width and height (px) as the stream states them.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Decoding errors counted so far (failed packets and frames flagged corrupt).
    pub fn decode_errors(&self) -> usize {
        self.errors_total
    }

    /// Why reading stopped before the end of the file, if it did (unreadable container).
    pub fn stop_reason(&self) -> Option<&str> {
        self.stop_reason.as_deref()
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What the stream is (codec parameters, time base, nominal frame rate), for
    /// recording it.
    pub fn stream_info(&self) -> &crate::io::record::StreamInfo {
        &self.stream_info
    }

    /// Records every packet read from now on into `recorder` (for a raw stream: every
    /// decoded frame), and gives time stamps as the recording will have them
    /// ([`crate::io::record::Recorder::stamp_s`]), so what is measured live is what a
    /// later reading of the file measures.
    pub fn record_into(&mut self, recorder: SharedRecorder) {
        self.restamp = Some(
            recorder
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .stamping(),
        );
        self.recorder = Some(recorder);
    }

    /// Ends a read that blocks when `stop` is set (or omnitrack is asked to stop), and,
    /// with `stall_s`, when no packet has arrived for that long: the camera stopped
    /// delivering, which ends the stream with that reason.
    pub fn set_interrupt(
        &mut self,
        stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
        stall_s: Option<f64>,
    ) {
        if self.interrupt.is_none() {
            let i = Interrupt::new();
            // SAFETY: the box lives in the reader, at a fixed address, until the callback
            // is cleared in Drop.
            unsafe { i.install(self.input.as_mut_ptr()) };
            self.interrupt = Some(i);
        }
        let i = self.interrupt.as_ref().expect("set above");
        let _ = i.stop.set(stop);
        i.arrived();
        let stall_ns = stall_s.map_or(0, |s| (s.max(0.0) * 1e9) as u64);
        i.stall_ns
            .store(stall_ns, std::sync::atomic::Ordering::Relaxed);
    }

    /// After a failed read: whether the interrupt ended it (then the stream ends, with
    /// the reason when the camera stalled).
    fn interrupted(&mut self) -> bool {
        let Some(i) = self.interrupt.as_ref() else {
            return crate::io::stop_requested();
        };

        if i.stopped() {
            return true;
        }
        if i.stalled() {
            let s = i.stall_ns.load(std::sync::atomic::Ordering::Relaxed) as f64 / 1e9;
            self.stop_reason = Some(format!("the camera delivered no frame for {s:.1} s"));
            return true;
        }
        false
    }

    /// Hands the packet just read to the recorder, and notes its arrival.
    fn record_packet(&mut self) {
        if let Some(i) = &self.interrupt {
            i.arrived();
        }
        if let Some(r) = &self.recorder {
            r.lock()
                .unwrap_or_else(|e| e.into_inner())
                .packet(&self.packet);
        }
    }

    /// A time stamp in the stream's time base, in seconds (as the recording will have it
    /// when one is being made).
    fn seconds(&self, ts: i64) -> Option<f64> {
        match &self.restamp {
            Some(s) => Some(s.stamp_s(ts)),
            None => (self.time_base > 0.0).then_some(ts as f64 * self.time_base),
        }
    }

    /// Whether the video stream is Motion JPEG: every packet is a whole JPEG image, which
    /// [`VideoReader::next_packet`] hands out undecoded (for [`crate::io::jpeg`]).
    pub fn is_mjpeg(&self) -> bool {
        self.mjpeg
    }

    /// The next packet of the video stream, undecoded, copied into `data` (reused);
    /// returns its index among the packets read and its time stamp (s: the presentation
    /// time stamp, else the decoding one), or `None` at the end of the stream. Read
    /// errors are counted as decoding errors; too many in a row end the stream with a
    /// stop reason, as for [`VideoReader::next_frame`].
    ///
    /// A Motion-JPEG packet that holds a second frame after its image (the second's
    /// start-of-image marker was destroyed, so the stream's parser did not split them) is
    /// handed out as two packets, the second without a time stamp: a damaged frame of its
    /// own (it does not decode), not a frame missing from the stream.
    pub fn next_packet(&mut self, data: &mut Vec<u8>) -> Result<Option<(usize, Option<f64>)>> {
        if let Some(tail) = self.tail.take() {
            data.clear();
            data.extend_from_slice(&tail);
            let index = self.decoded;
            self.decoded += 1;
            return Ok(Some((index, None)));
        }
        loop {
            if self.state == State::Done {
                return Ok(None);
            }
            match self.packet.read(&mut self.input) {
                Ok(()) => {
                    self.read_errors = 0;
                    if self.packet.stream() != self.stream {
                        self.unref_packet();
                        continue;
                    }
                }
                Err(ffmpeg::Error::Eof) => {
                    self.state = State::Done;
                    return Ok(None);
                }
                Err(e) => {
                    if self.interrupted() {
                        self.state = State::Done;
                        return Ok(None);
                    }
                    if is_again(&e) {
                        std::thread::sleep(AGAIN_WAIT);
                        continue;
                    }
                    self.read_errors += 1;
                    self.count_error();
                    if self.read_errors >= MAX_READ_ERRORS {
                        self.stop_reason = Some(format!("the container cannot be read: {e}"));
                        self.state = State::Done;
                    }
                    continue;
                }
            }
            data.clear();
            data.extend_from_slice(self.packet.data().unwrap_or(&[]));
            if self.mjpeg {
                if let Some(end) = crate::io::jpeg::image_followed_by_another(data) {
                    self.tail = Some(data.split_off(end));
                }
            }
            self.record_packet();
            let ts = self.packet.pts().or_else(|| self.packet.dts());
            let pts_s = ts.and_then(|t| self.seconds(t));
            self.unref_packet();
            let index = self.decoded;
            self.decoded += 1;
            return Ok(Some((index, pts_s)));
        }
    }

    /// Decodes the next frame; `None` at the end of the stream. Its luma plane is
    /// [`VideoReader::luma`] until the next call.
    pub fn next_frame(&mut self) -> Result<Option<FrameInfo>> {
        let eagain = ffmpeg::Error::Other {
            errno: ffmpeg::util::error::EAGAIN,
        };
        loop {
            if self.state == State::Done {
                return Ok(None);
            }
            match self.decoder.receive_frame(&mut self.frame) {
                Ok(()) => return self.emit().map(Some),
                Err(ffmpeg::Error::Eof) => {
                    self.state = State::Done;
                    return Ok(None);
                }
                Err(e) if e == eagain => {
                    if self.state == State::Draining {
                        self.state = State::Done;
                        return Ok(None);
                    }
                }
                Err(_) => {
                    // A frame that failed to decode (frame threads report here).
                    self.count_error();
                    continue;
                }
            }
            self.feed(eagain);
        }
    }

    fn count_error(&mut self) {
        self.errors_pending += 1;
        self.errors_total += 1;
    }

    /// Sends the next packet of the video stream to the decoder (or the end of stream).
    fn feed(&mut self, eagain: ffmpeg::Error) {
        loop {
            if !self.packet_pending {
                match self.packet.read(&mut self.input) {
                    Ok(()) => {
                        self.read_errors = 0;
                        if self.packet.stream() != self.stream {
                            self.unref_packet();
                            continue;
                        }
                        self.record_packet();
                        // A second frame in the packet (see next_packet) is lost: an error.
                        let data = self.packet.data().unwrap_or(&[]);
                        if self.mjpeg && crate::io::jpeg::image_followed_by_another(data).is_some()
                        {
                            self.count_error();
                        }
                    }
                    Err(ffmpeg::Error::Eof) => {
                        let _ = self.decoder.send_eof();
                        self.state = State::Draining;
                        return;
                    }
                    Err(e) => {
                        if self.interrupted() {
                            let _ = self.decoder.send_eof();
                            self.state = State::Draining;
                            return;
                        }
                        if is_again(&e) {
                            std::thread::sleep(AGAIN_WAIT);
                            continue;
                        }
                        self.read_errors += 1;
                        self.count_error();
                        if self.read_errors >= MAX_READ_ERRORS {
                            self.stop_reason = Some(format!("the container cannot be read: {e}"));
                            let _ = self.decoder.send_eof();
                            self.state = State::Draining;
                            return;
                        }
                        continue;
                    }
                }
            }
            match self.decoder.send_packet(&self.packet) {
                Err(e) if e == eagain => {
                    // Frames must be received first; the packet is sent again next time.
                    self.packet_pending = true;
                    return;
                }
                Err(_) => self.count_error(),
                Ok(()) => {}
            }
            self.packet_pending = false;
            self.unref_packet();
            return;
        }
    }

    fn unref_packet(&mut self) {
        // SAFETY: the packet is owned and valid; unref leaves it blank for av_read_frame.
        unsafe { ffmpeg::ffi::av_packet_unref(self.packet.as_mut_ptr()) }
    }

    /// The description of the frame just received, with the GRAY8 conversion done when
    /// its format has no luma plane.
    fn emit(&mut self) -> Result<FrameInfo> {
        let index = self.decoded;
        self.decoded += 1;
        let ts = self.frame.pts().or_else(|| self.frame.timestamp());
        let pts_s = ts.and_then(|t| self.seconds(t));
        if let Some(r) = &self.recorder {
            r.lock()
                .unwrap_or_else(|e| e.into_inner())
                .frame(&self.frame);
        }
        // SAFETY: reading a plain field of the frame just decoded.
        let error_flags = unsafe { (*self.frame.as_ptr()).decode_error_flags };
        let corrupt = self.frame.is_corrupt() || error_flags != 0;
        if corrupt {
            self.errors_total += 1;
        }
        let errors_before = std::mem::take(&mut self.errors_pending);
        let key = self.frame.is_key();
        if corrupt || (errors_before > 0 && !key) {
            self.tainted = true;
        } else if key {
            self.tainted = false;
        }
        let damaged = corrupt || self.tainted;
        let (w, h) = (self.frame.width(), self.frame.height());
        if w as usize != self.width || h as usize != self.height {
            bail!(
                "{}: frame {index} is {w}x{h}, the stream started at {}x{}",
                self.path.display(),
                self.width,
                self.height
            );
        }
        if !has_luma_plane(self.frame.format()) {
            let fmt = self.frame.format();
            let stale = self
                .gray
                .as_ref()
                .is_none_or(|(s, _)| s.input().format != fmt);
            if stale {
                let sws =
                    scaling::Context::get(fmt, w, h, Pixel::GRAY8, w, h, scaling::Flags::POINT)
                        .map_err(|e| {
                            anyhow!(
                                "{}: cannot convert {fmt:?} frames to grey: {e}",
                                self.path.display()
                            )
                        })?;
                self.gray = Some((sws, AvFrame::empty()));
            }
            if let Some((sws, out)) = self.gray.as_mut() {
                sws.run(&self.frame, out)
                    .map_err(|e| anyhow!("{}: frame {index}: {e}", self.path.display()))?;
            }
        }
        Ok(FrameInfo {
            index,
            pts_s,
            corrupt,
            errors_before,
            damaged,
        })
    }

    /// The luma plane (grey) of the last decoded frame.
    pub fn luma(&self) -> Plane<'_> {
        let f = if has_luma_plane(self.frame.format()) {
            &self.frame
        } else {
            match &self.gray {
                Some((_, g)) => g,
                None => &self.frame,
            }
        };
        Plane {
            data: f.data(0),
            stride: f.stride(0),
            width: f.width() as usize,
            height: f.height() as usize,
        }
    }

    /// Hands over the last decoded frame itself, its luma plane being the frame's first
    /// plane (read it with [`luma_of`]), and keeps `spare` to decode the next frame into;
    /// `Err(spare)` when the frame has no luma plane of its own (it was converted: use
    /// [`VideoReader::luma`]). No pixel is copied.
    pub fn take_frame(
        &mut self,
        spare: ffmpeg::frame::Video,
    ) -> std::result::Result<ffmpeg::frame::Video, ffmpeg::frame::Video> {
        if !has_luma_plane(self.frame.format()) {
            return Err(spare);
        }
        Ok(std::mem::replace(&mut self.frame, spare))
    }

    /// The last decoded frame converted to BGR24 (3 bytes per pixel) with swscale.
    pub fn bgr(&mut self) -> Result<Plane<'_>> {
        let fmt = self.frame.format();
        let (w, h) = (self.frame.width(), self.frame.height());
        let stale = self
            .bgr
            .as_ref()
            .is_none_or(|(s, _)| s.input().format != fmt);
        if stale {
            let sws = scaling::Context::get(fmt, w, h, Pixel::BGR24, w, h, scaling::Flags::BICUBIC)
                .map_err(|e| {
                    anyhow!(
                        "{}: cannot convert {fmt:?} frames to BGR: {e}",
                        self.path.display()
                    )
                })?;
            self.bgr = Some((sws, AvFrame::empty()));
        }
        let (sws, out) = self.bgr.as_mut().expect("set above");
        sws.run(&self.frame, out)
            .map_err(|e| anyhow!("{}: {e}", self.path.display()))?;
        Ok(Plane {
            data: out.data(0),
            stride: out.stride(0),
            width: w as usize,
            height: h as usize,
        })
    }
}
