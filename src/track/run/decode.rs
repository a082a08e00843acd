//! The decoding thread of a run and its look-ahead: frames read from the source (videos
//! through FFmpeg's libraries, [`crate::io::video`]: the luma plane only, with the stream's
//! time stamps) and handed over a bounded channel; frame buffers come back to be decoded
//! into again, so memory stays constant whatever the video length. Under `--realtime` a
//! video's frames are paced by their time stamps ([`Pacer`]). Motion-JPEG frames travel
//! encoded, with the region the tracker's search will look at decoded ahead by a pool of
//! workers ([`decode_ahead`]), predicted from the tracker's last state ([`Lookahead`]).

use crate::io::video::VideoReader;
use crate::model::camera::Camera;
use crate::model::stand::size_mismatch;
use crate::track::run::{FrameSource, TrackOptions};
use crate::track::tracker::Tracker;
use anyhow::Result;
use opencv::core::Mat;
use opencv::prelude::*;
use std::path::PathBuf;
use std::sync::mpsc;

/// A frame's pixels: a decoded luma plane (row after row, no padding) or an image.
pub(super) enum Pixels {
    Luma(Vec<u8>),
    /// A decoded frame handed over whole by the decoder (its luma plane is the first
    /// plane, rows `stride` apart): no copy.
    Frame(ffmpeg_next::frame::Video),
    Image(Mat),
    /// A Motion-JPEG frame, still encoded (decoded by the tracker as far as it needs), with
    /// the search region the decoding thread decoded ahead.
    Jpeg(JpegPacket),
}

/// A Motion-JPEG frame and the part of it decoded ahead on the decoding thread: the
/// region where the tracker's search will look, predicted from the last frame it measured
/// ([`Lookahead`]), so that decoding and tracking run on two cores.
pub(super) struct JpegPacket {
    pub(super) data: Vec<u8>,
    /// The rectangle decoded ahead (px), if any.
    pub(super) ahead: Option<crate::io::jpeg::PixelRect>,
    /// Its grey pixels, rows of `ahead.width`.
    pub(super) grey: Vec<u8>,
}

/// The tracker's last search state, published after each frame for the decoding thread:
/// the frame's index and where the tracker will look next.
#[derive(Debug, Clone, Copy)]
struct Lookahead {
    idx: usize,
    prediction: crate::track::tracker::SearchPrediction,
}

/// The shared [`Lookahead`] (`None`: the next frame is searched in full).
type SharedLookahead = std::sync::Arc<std::sync::Mutex<Option<Lookahead>>>;

/// Pixels added around a search region decoded ahead, besides the motion of the frames
/// the decoding thread is ahead by.
const AHEAD_MARGIN_PX: i32 = 16;

/// One frame for the tracker.
pub(super) struct FrameMsg {
    pub(super) idx: usize,
    /// Presentation time stamp (s), when the stream has one.
    pub(super) pts_s: Option<f64>,
    pub(super) damaged: bool,
    pub(super) pixels: Pixels,
    /// When the frame was handed to the tracker (after real-time pacing): its delivery.
    pub(super) delivered: std::time::Instant,
}

/// What the decoding thread sends: a frame, then how reading ended.
pub(super) enum Msg {
    Frame(FrameMsg),
    End {
        read: usize,
        error: Option<String>,
        decode_errors: usize,
        interrupted: bool,
    },
}

/// The decoding thread of a run, seen from the tracker: its frames, the channel returning
/// their buffers, the search state it decodes ahead by, and its handle.
pub(super) struct Decoder {
    /// The frames, then the end message.
    pub(super) frames: mpsc::Receiver<Msg>,
    /// Buffers handed back to be decoded into again.
    returned: mpsc::Sender<Pixels>,
    lookahead: SharedLookahead,
    thread: std::thread::JoinHandle<()>,
}

impl Decoder {
    /// Starts the decoding thread reading `source` (opened as `reader`) for frames of
    /// `camera`'s size.
    pub(super) fn spawn(
        source: &FrameSource,
        reader: Option<VideoReader>,
        opts: &TrackOptions,
        stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
        camera: &Camera,
    ) -> Decoder {
        let (tx, frames) = mpsc::sync_channel::<Msg>(2);
        let (returned, ret_rx) = mpsc::channel::<Pixels>();
        let src = source.clone();
        let limits = (opts.max_frames, opts.realtime);
        let camera = camera.clone();
        let lookahead = SharedLookahead::default();
        let ahead = lookahead.clone();
        let thread = std::thread::spawn(move || {
            decode_loop(src, reader, tx, ret_rx, (limits, stop), camera, ahead)
        });
        Decoder {
            frames,
            returned,
            lookahead,
            thread,
        }
    }

    /// Hands a frame's buffer back to be decoded into again.
    pub(super) fn give_back(&self, pixels: Pixels) {
        let _ = self.returned.send(pixels);
    }

    /// Publishes the tracker's search state after frame `idx` for the decoding thread.
    pub(super) fn publish(&self, idx: usize, tracker: &Tracker) {
        let next = tracker
            .next_search()
            .map(|prediction| Lookahead { idx, prediction });
        *self.lookahead.lock().unwrap_or_else(|e| e.into_inner()) = next;
    }

    /// Waits for the thread to end.
    pub(super) fn join(self) -> Result<()> {
        self.thread
            .join()
            .map_err(|_| anyhow::anyhow!("the decoding thread panicked"))
    }
}

/// The decoding thread: reads the source and sends its frames (at most `max_frames`,
/// paced by their time stamps when `realtime`) until the end, an error, or a graceful stop
/// ([`crate::io::stop_requested`]); then the end message.
fn decode_loop(
    src: FrameSource,
    opened: Option<VideoReader>,
    tx: mpsc::SyncSender<Msg>,
    ret: mpsc::Receiver<Pixels>,
    (limits, stop): (
        (Option<usize>, bool),
        Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    ),
    camera: Camera,
    lookahead: SharedLookahead,
) {
    let mut sink = Sink {
        tx: &tx,
        ret: &ret,
        max_frames: limits.0,
        pacer: limits.1.then(Pacer::default),
        read: 0,
        errors: 0,
        stop,
    };
    let ended = match &src {
        FrameSource::Images(paths, _) => {
            send_images(paths, &tx, &camera, (&mut sink.read, &mut sink.errors))
        }
        FrameSource::Video(_) | FrameSource::Device(_) => {
            let r = match (opened, &src) {
                (Some(r), _) => Ok(r),
                (None, FrameSource::Video(p)) => VideoReader::open(p),
                (None, FrameSource::Device(d)) => VideoReader::open_device(d),
                (None, FrameSource::Images(..)) => unreachable!("handled above"),
            };
            match r {
                Err(e) => Ok(Some(format!("{e:#}"))),
                Ok(r) => send_decoded(r, &mut sink, &camera, &lookahead),
            }
        }
    };
    if let Ok(error) = ended {
        let _ = tx.send(Msg::End {
            read: sink.read,
            error,
            decode_errors: sink.errors,
            interrupted: sink.stopped(),
        });
    }
}

/// Where the decoding thread sends frames, and what it counts.
struct Sink<'a> {
    tx: &'a mpsc::SyncSender<Msg>,
    ret: &'a mpsc::Receiver<Pixels>,
    max_frames: Option<usize>,
    pacer: Option<Pacer>,
    /// Frames sent.
    read: usize,
    /// Decoding errors so far.
    errors: usize,
    /// The caller's stop ([`super::RunHooks::stop`]).
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Sink<'_> {
    /// Whether to stop before the next frame: the frame limit, or a graceful stop.
    fn done(&self) -> bool {
        self.done_after(0)
    }

    /// Whether to stop before reading another frame when `pending` frames read are still
    /// to be sent.
    fn done_after(&self, pending: usize) -> bool {
        self.max_frames.is_some_and(|n| self.read + pending >= n) || self.stopped()
    }

    /// Whether a graceful stop was asked for (by a signal or the caller).
    fn stopped(&self) -> bool {
        crate::io::stop_requested()
            || self
                .stop
                .as_ref()
                .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
    }

    /// Sends a frame (after waiting for its time under real-time pacing).
    fn send(&mut self, pts_s: Option<f64>, damaged: bool, pixels: Pixels) -> Result<(), HungUp> {
        if let (Some(p), Some(t)) = (self.pacer.as_mut(), pts_s) {
            p.wait(t);
        }
        let f = FrameMsg {
            idx: self.read,
            pts_s,
            damaged,
            pixels,
            delivered: std::time::Instant::now(),
        };
        self.tx.send(Msg::Frame(f)).map_err(|_| HungUp)?;
        self.read += 1;
        Ok(())
    }
}

/// Real-time pacing: frame k is handed on no earlier than its time stamp after the first
/// frame's, counted from when the first frame was handed on.
#[derive(Default)]
struct Pacer {
    start: Option<(std::time::Instant, f64)>,
}

impl Pacer {
    fn wait(&mut self, pts_s: f64) {
        let (t0, p0) = *self.start.get_or_insert((std::time::Instant::now(), pts_s));
        let due = t0 + std::time::Duration::from_secs_f64((pts_s - p0).max(0.0));
        let now = std::time::Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// The tracker stopped receiving frames.
struct HungUp;

/// Why a frame of `dims` (width, height) cannot be tracked with `camera`
/// ([`size_mismatch`]); the name is made only then.
fn wrong_size(camera: &Camera, dims: (u32, u32), name: impl FnOnce() -> String) -> Option<String> {
    if dims == (camera.width, camera.height) {
        return None;
    }
    size_mismatch(camera, &name(), "frame", dims)
}

/// Sends the image files in order, counting them in `read`; the error that stopped
/// reading, if any (an image of another size). An image that cannot be read is a damaged
/// frame, as a video's frame that does not decode: counted in `errors`, its place kept
/// (the frame times of a folder come from the frame numbers), and reading goes on.
fn send_images(
    paths: &[PathBuf],
    tx: &mpsc::SyncSender<Msg>,
    camera: &Camera,
    (read, errors): (&mut usize, &mut usize),
) -> Result<Option<String>, HungUp> {
    for p in paths {
        let (m, damaged) = match crate::io::media::read_gray(p) {
            Ok(m) => {
                let dims = (m.cols() as u32, m.rows() as u32);
                if let Some(e) = wrong_size(camera, dims, || p.display().to_string()) {
                    return Ok(Some(e));
                }
                (m, false)
            }
            Err(e) => {
                eprintln!("omnitrack: warning: {e:#}; counted as a damaged frame");
                *errors += 1;
                // A black frame of the camera's size stands in for an observer's view.
                let size = (camera.height as i32, camera.width as i32);
                let black = Mat::zeros(size.0, size.1, opencv::core::CV_8UC1)
                    .and_then(|z| z.to_mat())
                    .unwrap_or_default();
                (black, true)
            }
        };
        let f = FrameMsg {
            idx: *read,
            pts_s: None,
            damaged,
            pixels: Pixels::Image(m),
            delivered: std::time::Instant::now(),
        };
        tx.send(Msg::Frame(f)).map_err(|_| HungUp)?;
        *read += 1;
    }
    Ok(None)
}

/// Sends the decoded frames of a video or camera, their luma planes copied into buffers
/// the tracker returned; the error that stopped reading, if any. Motion JPEG goes to
/// [`send_packets`].
fn send_decoded(
    mut r: VideoReader,
    sink: &mut Sink,
    camera: &Camera,
    lookahead: &SharedLookahead,
) -> Result<Option<String>, HungUp> {
    let name = || r.path().display().to_string();
    let (w, h) = r.size();
    let size = (camera.width as i32, camera.height as i32);
    if let Some(e) = wrong_size(camera, (w as u32, h as u32), name) {
        return Ok(Some(e));
    }
    if r.is_mjpeg() {
        return send_packets(r, sink, size, lookahead);
    }
    loop {
        if sink.done() {
            return Ok(None);
        }
        let next = r.next_frame();
        sink.errors = r.decode_errors();
        let info = match next {
            Ok(Some(i)) => i,
            Ok(None) => return Ok(r.stop_reason().map(str::to_string)),
            Err(e) => return Ok(Some(format!("{e:#}"))),
        };
        // The tracker's returned frames are decoded into again; planes without a luma
        // plane of their own are converted and copied into returned buffers.
        let (spare, mut buf) = match sink.ret.try_recv() {
            Ok(Pixels::Frame(f)) => (f, Vec::new()),
            Ok(Pixels::Luma(b)) => (ffmpeg_next::frame::Video::empty(), b),
            _ => (ffmpeg_next::frame::Video::empty(), Vec::new()),
        };
        let pixels = match r.take_frame(spare) {
            Ok(frame) => Pixels::Frame(frame),
            Err(_) => {
                buf.reserve(w * h);
                r.luma().copy_compact(&mut buf);
                Pixels::Luma(buf)
            }
        };
        sink.send(info.pts_s, info.damaged, pixels)?;
    }
}

/// Motion-JPEG frames being decoded or waiting to be sent at once: enough that both
/// decoding workers always have a frame queued while the tracker works, few enough that
/// the search prediction they decode by stays a handful of frames old.
const JPEG_IN_FLIGHT: usize = 4;

/// Threads decoding Motion-JPEG frames ahead (the machine's cores, at least 2, at most 4).
fn jpeg_workers() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get().clamp(2, 4))
}

/// A Motion-JPEG frame for a decoding worker: the packet, the tracker's state to predict
/// its search region from, and its index.
type JpegJob = (JpegPacket, Option<Lookahead>, usize);

/// Sends the packets of a Motion-JPEG video or camera in buffers the tracker returned,
/// each with the region the tracker's search will look at decoded ahead
/// ([`decode_ahead`]); the tracker decodes anything else it needs. Decoding (the larger
/// part of a frame's work on a camera's 1 MB frames) runs on a pool of workers that take
/// the next frame as soon as they are free, so that no core waits for another's frame;
/// this thread only reads packets and sends the decoded frames in order.
fn send_packets(
    mut r: VideoReader,
    sink: &mut Sink,
    size: (i32, i32),
    lookahead: &SharedLookahead,
) -> Result<Option<String>, HungUp> {
    let (jobs_tx, jobs_rx) = mpsc::channel::<JpegJob>();
    let jobs_rx = std::sync::Mutex::new(jobs_rx);
    let jobs = &jobs_rx;
    // `move`: the job sender ends inside the scope, however it is left, so the workers
    // end and the scope can join them.
    std::thread::scope(move |scope| {
        let (done_tx, done_rx) = mpsc::channel::<(usize, JpegPacket)>();
        for _ in 0..jpeg_workers() {
            let done = done_tx.clone();
            scope.spawn(move || decode_worker(jobs, done, size));
        }
        drop(done_tx);
        let mut flight = InFlight::default();
        let mut end = None;
        loop {
            while end.is_none() && flight.len() < JPEG_IN_FLIGHT && !sink.done_after(flight.len()) {
                match next_jpeg(&mut r, sink) {
                    Ok((p, pts_s)) => {
                        let state = *lookahead.lock().unwrap_or_else(|e| e.into_inner());
                        let idx = sink.read + flight.len();
                        jobs_tx.send((p, state, idx)).map_err(|_| HungUp)?;
                        flight.pts_s.push_back(pts_s);
                    }
                    Err(e) => end = Some(e),
                }
            }
            let Some(pts_s) = flight.pts_s.pop_front() else {
                return Ok(end.flatten());
            };
            let packet = flight.take(sink.read, &done_rx)?;
            sink.send(pts_s, false, Pixels::Jpeg(packet))?;
        }
    })
}

/// The frames handed to the decoding workers and not yet sent: their time stamps in
/// order, and the decoded ones that came back before an earlier frame.
#[derive(Default)]
struct InFlight {
    pts_s: std::collections::VecDeque<Option<f64>>,
    early: Vec<(usize, JpegPacket)>,
}

impl InFlight {
    /// Frames in flight (the one being taken not counted).
    fn len(&self) -> usize {
        self.pts_s.len()
    }

    /// Frame `idx`, decoded: waits for the workers, keeping frames that come back early.
    fn take(
        &mut self,
        idx: usize,
        done: &mpsc::Receiver<(usize, JpegPacket)>,
    ) -> Result<JpegPacket, HungUp> {
        loop {
            if let Some(k) = self.early.iter().position(|(i, _)| *i == idx) {
                return Ok(self.early.swap_remove(k).1);
            }
            self.early.push(done.recv().map_err(|_| HungUp)?);
        }
    }
}

/// A decoding worker: takes the next frame from `jobs`, decodes its search region ahead
/// ([`decode_ahead`]) and hands it to `done`, until the jobs end.
fn decode_worker(
    jobs: &std::sync::Mutex<mpsc::Receiver<JpegJob>>,
    done: mpsc::Sender<(usize, JpegPacket)>,
    size: (i32, i32),
) {
    let mut decoder = crate::io::jpeg::JpegDecoder::new().ok();
    loop {
        let job = jobs
            .lock()
            .map_err(|_| ())
            .and_then(|j| j.recv().map_err(|_| ()));
        let Ok((mut p, state, idx)) = job else { return };
        p.ahead = decode_ahead(decoder.as_mut(), &mut p, state, idx, size);
        if done.send((idx, p)).is_err() {
            return;
        }
    }
}

/// The next Motion-JPEG packet, in a buffer the tracker returned, and its time stamp;
/// `Err` with why reading ended (`None`: the end of the stream).
fn next_jpeg(
    r: &mut VideoReader,
    sink: &mut Sink,
) -> std::result::Result<(JpegPacket, Option<f64>), Option<String>> {
    let mut packet = match sink.ret.try_recv() {
        Ok(Pixels::Jpeg(p)) => p,
        _ => JpegPacket {
            data: Vec::with_capacity(1 << 20),
            ahead: None,
            grey: Vec::new(),
        },
    };
    let next = r.next_packet(&mut packet.data);
    sink.errors = r.decode_errors();
    match next {
        Ok(Some((_, pts_s))) => Ok((packet, pts_s)),
        Ok(None) => Err(r.stop_reason().map(str::to_string)),
        Err(e) => Err(Some(format!("{e:#}"))),
    }
}

/// Decodes the region frame `idx`'s search will look at, predicted from the tracker's
/// state after frame `l.idx` (its motion per frame carried over the frames between, the
/// region grown by that motion and [`AHEAD_MARGIN_PX`]); `None` when the frame does not
/// decode (the tracker then decodes it and reports the damage), and when there is no
/// decoder or no state yet.
fn decode_ahead(
    decoder: Option<&mut crate::io::jpeg::JpegDecoder>,
    packet: &mut JpegPacket,
    l: Option<Lookahead>,
    idx: usize,
    size: (i32, i32),
) -> Option<crate::io::jpeg::PixelRect> {
    let (decoder, l) = (decoder?, l?);
    let p = l.prediction;
    let steps = idx.saturating_sub(l.idx).max(1) as f64;
    let centre = (
        p.centre_px.0 + steps * p.velocity_px.0,
        p.centre_px.1 + steps * p.velocity_px.1,
    );
    let drift = (steps - 1.0) * p.velocity_px.0.hypot(p.velocity_px.1);
    let side = p.side_px + 2 * (drift.ceil() as i32 + AHEAD_MARGIN_PX);
    let rect = crate::track::tracker::search_rect(centre, side, size);
    let want = crate::io::jpeg::PixelRect {
        x: rect.x as usize,
        y: rect.y as usize,
        width: rect.width as usize,
        height: rect.height as usize,
    };
    decoder
        .decode_gray(&packet.data, 1, Some(want), &mut packet.grey)
        .ok()
}
