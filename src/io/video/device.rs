//! Live inputs: libavdevice loaded at the first use ([`register_devices`]), a camera's
//! description ([`DeviceSpec`]), opening it non-blocking with an interrupt installed
//! before it is opened ([`open_nonblocking`]), and the interrupt itself ([`Interrupt`]):
//! a stop request, or a camera that stopped delivering, ends a read that would block.
//! Used by [`super::VideoReader`].

use anyhow::{anyhow, Result};
use ffmpeg_next as ffmpeg;

/// What FFmpeg's interrupt callback looks at while a read blocks: a stop request, and how
/// long ago the last packet arrived.
pub(crate) struct Interrupt {
    /// The caller's stop, once set ([`VideoReader::set_interrupt`]).
    pub(crate) stop: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    pub(crate) start: std::time::Instant,
    /// Nanoseconds after `start` at which the last packet arrived.
    pub(crate) last_ns: std::sync::atomic::AtomicU64,
    /// A read blocked longer than this ends the stream (nanoseconds; 0 = no limit).
    pub(crate) stall_ns: std::sync::atomic::AtomicU64,
    /// Set when the callback ended a call because of a stall: FFmpeg may still hand out
    /// a frame it had buffered (which resets the stall clock), and the stream stays ended.
    pub(crate) fired: std::sync::atomic::AtomicBool,
}

impl Interrupt {
    pub(crate) fn new() -> Box<Interrupt> {
        Box::new(Interrupt {
            stop: std::sync::OnceLock::new(),
            start: std::time::Instant::now(),
            last_ns: std::sync::atomic::AtomicU64::new(0),
            stall_ns: std::sync::atomic::AtomicU64::new(0),
            fired: std::sync::atomic::AtomicBool::new(false),
        })
    }

    /// Installs the callback on a format context (before it is opened, for protocols
    /// that copy it, such as TCP).
    ///
    /// # Safety
    /// `ctx` must be a valid format context that this box outlives (or whose callback is
    /// cleared before the box goes).
    pub(crate) unsafe fn install(&self, ctx: *mut ffmpeg::ffi::AVFormatContext) {
        (*ctx).interrupt_callback.callback = Some(interrupt_callback);
        (*ctx).interrupt_callback.opaque = self as *const Interrupt as *mut std::ffi::c_void;
    }

    pub(crate) fn stopped(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        self.stop.get().is_some_and(|s| s.load(Relaxed)) || crate::io::stop_requested()
    }

    pub(crate) fn stalled(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        if self.fired.load(Relaxed) {
            return true;
        }
        let now = self.start.elapsed().as_nanos() as u64;
        let last = self.last_ns.load(Relaxed);
        let stall = self.stall_ns.load(Relaxed);
        let stalled = stall > 0 && now.saturating_sub(last) > stall;
        if stalled {
            self.fired.store(true, Relaxed);
        }
        stalled
    }

    pub(crate) fn arrived(&self) {
        let now = self.start.elapsed().as_nanos() as u64;
        self.last_ns
            .store(now, std::sync::atomic::Ordering::Relaxed);
    }
}

/// FFmpeg's interrupt callback: non-zero ends the blocked call.
extern "C" fn interrupt_callback(opaque: *mut std::ffi::c_void) -> std::ffi::c_int {
    // SAFETY: `opaque` is the reader's boxed Interrupt, which outlives the input context
    // (the reader clears the callback before dropping it).
    let i = unsafe { &*(opaque as *const Interrupt) };
    std::ffi::c_int::from(i.stopped() || i.stalled())
}

/// Registers libavdevice's inputs (V4L2, lavfi...) with libavformat, loading the library
/// at its first use: omnitrack does not link it, because libavdevice and the ~70
/// libraries it links (SDL, X11, PulseAudio...) would cost every command tens of
/// milliseconds at start-up, and only `track --device` needs them. The library's major
/// version is libavformat's (they are released together).
pub(crate) fn register_devices() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<std::result::Result<(), String>> =
        std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(load_and_register_devices)
        .clone()
        .map_err(|e| anyhow!(e))
}

#[cfg(unix)]
fn load_and_register_devices() -> std::result::Result<(), String> {
    // SAFETY: avformat_version only returns a constant.
    let major = unsafe { ffmpeg::ffi::avformat_version() } >> 16;
    let lib = format!("libavdevice.so.{major}");
    let c_lib = std::ffi::CString::new(lib.as_str()).map_err(|e| e.to_string())?;
    // SAFETY: dlopen/dlsym with NUL-terminated names; the symbol is libavdevice's
    // `void avdevice_register_all(void)`, called once (OnceLock), and the library is
    // never closed.
    unsafe {
        let h = libc::dlopen(c_lib.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL);
        if h.is_null() {
            return Err(format!(
                "cannot load {lib} (live input needs FFmpeg's libavdevice: apt-get install libavdevice{major})"
            ));
        }
        let f = libc::dlsym(h, c"avdevice_register_all".as_ptr());
        if f.is_null() {
            return Err(format!("{lib} has no avdevice_register_all"));
        }
        let register: extern "C" fn() = std::mem::transmute(f);
        register();
    }
    Ok(())
}

#[cfg(not(unix))]
fn load_and_register_devices() -> std::result::Result<(), String> {
    Err("live input (libavdevice) is supported on Linux only".into())
}

/// Opens a live input in non-blocking mode (as FFmpeg's own command-line tool opens
/// every input): a read with no frame ready returns EAGAIN instead of blocking, so a
/// camera that stops delivering (V4L2 blocks in VIDIOC_DQBUF otherwise) never hangs the
/// reader: [`VideoReader`] waits and retries, and its interrupt ends the wait.
pub(crate) fn open_nonblocking(
    path: &str,
    fmt: *const ffmpeg::ffi::AVInputFormat,
    opts: ffmpeg::Dictionary,
    interrupt: &Interrupt,
) -> std::result::Result<ffmpeg::format::context::Input, ffmpeg::Error> {
    let c_path = std::ffi::CString::new(path).map_err(|_| ffmpeg::Error::InvalidData)?;
    // SAFETY: the context is allocated here and handed to avformat_open_input, which
    // frees it on failure; on success it is owned by the returned Input. The dictionary
    // is disowned for the call and owned (freed) again after it.
    unsafe {
        let mut ctx = ffmpeg::ffi::avformat_alloc_context();
        if ctx.is_null() {
            return Err(ffmpeg::Error::Other {
                errno: libc::ENOMEM,
            });
        }
        (*ctx).flags |= ffmpeg::ffi::AVFMT_FLAG_NONBLOCK;
        interrupt.install(ctx);
        let mut d = opts.disown();
        let r = ffmpeg::ffi::avformat_open_input(&mut ctx, c_path.as_ptr(), fmt, &mut d);
        ffmpeg::Dictionary::own(d);
        if r < 0 {
            return Err(ffmpeg::Error::from(r));
        }
        let mut input = ffmpeg::format::context::Input::wrap(ctx);
        let r = ffmpeg::ffi::avformat_find_stream_info(ctx, std::ptr::null_mut());
        if r < 0 {
            (*input.as_mut_ptr()).interrupt_callback.callback = None;
            return Err(ffmpeg::Error::from(r));
        }
        Ok(input)
    }
}

/// Whether a read error means "no frame ready yet" (a non-blocking live input).
pub(crate) fn is_again(e: &ffmpeg::Error) -> bool {
    matches!(e, ffmpeg::Error::Other { errno } if *errno == ffmpeg::util::error::EAGAIN)
}

/// How long a non-blocking live input is left before it is asked again.
pub(crate) const AGAIN_WAIT: std::time::Duration = std::time::Duration::from_millis(2);

/// A live camera for libavdevice: the device (`/dev/video0`), its input format (`v4l2`)
/// and the format's options (`video_size`, `framerate`, `input_format`...).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceSpec {
    /// The device's path.
    pub path: String,
    /// libavdevice's input format name.
    pub format: String,
    /// Options of the input format, in order.
    pub options: Vec<(String, String)>,
}
