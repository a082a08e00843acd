//! The console's preview, made on a thread of its own so the tracker never waits for it:
//! the tracking thread hands over a copy of a frame's pixels a few times a second (never
//! blocking: when the previous preview is still being made, this one is skipped), and the
//! worker decodes it at reduced scale, draws what the tracker saw
//! ([`crate::report::overlay`]) and encodes a JPEG for the page. Buffers go back and
//! forth, so a preview allocates nothing once the first one is made.

use super::live::{lock, LiveView, Preview, PreviewSettings};
use crate::model::stand::Stand;
use crate::report::overlay::{FrameImager, FrameMark, Overlay};
use crate::track::{FrameOutcome, FramePixels, ObservedFrame};
use opencv::prelude::*;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::sync::Arc;

/// A frame's pixels copied for the worker.
enum Pixels {
    Jpeg(Vec<u8>),
    Luma {
        data: Vec<u8>,
        width: usize,
        height: usize,
    },
}

/// What the tracker made of the frame, owned.
enum Mark {
    Measured {
        corners_px: [(f64, f64); 4],
        x_p: f64,
        y_p: f64,
        phi_deg: f64,
    },
    NotMeasured(&'static str),
}

/// One preview to make.
struct Job {
    frame: usize,
    time_s: f64,
    width: u32,
    pixels: Pixels,
    mark: Mark,
    /// P's positions accepted since the previous job (the trail).
    trail: Vec<(f64, f64)>,
}

/// The tracking thread's end of the preview.
pub struct PreviewFeed {
    jobs: mpsc::SyncSender<Job>,
    spare: mpsc::Receiver<Vec<u8>>,
    trail: Vec<(f64, f64)>,
    worker: Option<std::thread::JoinHandle<()>>,
}

impl PreviewFeed {
    /// Starts the worker for `stand`, writing into `view`.
    pub fn start(view: Arc<LiveView>, stand: &Stand, settings: PreviewSettings) -> PreviewFeed {
        let (jobs, rx) = mpsc::sync_channel::<Job>(1);
        let (give_back, spare) = mpsc::channel::<Vec<u8>>();
        let stand = stand.clone();
        let worker = std::thread::Builder::new()
            .name("preview".into())
            .spawn(move || work(rx, give_back, view, &stand, settings))
            .ok();
        PreviewFeed {
            jobs,
            spare,
            trail: Vec::new(),
            worker,
        }
    }

    /// Notes an accepted P for the trail.
    pub fn follow(&mut self, x_p: f64, y_p: f64) {
        self.trail.push((x_p, y_p));
    }

    /// Offers a frame; skipped when the worker is busy (the trail is kept for the next).
    pub fn offer(&mut self, f: &ObservedFrame, px: FramePixels) {
        let mut buf = self.spare.try_recv().unwrap_or_default();
        let pixels = match px {
            FramePixels::Jpeg(d) => {
                buf.clear();
                buf.extend_from_slice(d);
                Pixels::Jpeg(buf)
            }
            FramePixels::Luma(p) => {
                p.copy_compact(&mut buf);
                Pixels::Luma {
                    data: buf,
                    width: p.width,
                    height: p.height,
                }
            }
        };
        let mark = match f.outcome {
            FrameOutcome::Measured {
                measurement: m,
                accepted: true,
            } => Mark::Measured {
                corners_px: m.corners_px,
                x_p: m.x_p,
                y_p: m.y_p,
                phi_deg: m.phi_deg,
            },
            other => Mark::NotMeasured(other.reason().unwrap_or("not measured")),
        };
        let job = Job {
            frame: f.index,
            time_s: f.time_s,
            width: f.size.0,
            pixels,
            mark,
            trail: std::mem::take(&mut self.trail),
        };
        if let Err(mpsc::TrySendError::Full(job) | mpsc::TrySendError::Disconnected(job)) =
            self.jobs.try_send(job)
        {
            self.trail = job.trail;
        }
    }
}

impl Drop for PreviewFeed {
    fn drop(&mut self) {
        // Closing the channel ends the worker after the preview in hand.
        let (dead, _) = mpsc::sync_channel(1);
        self.jobs = dead;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// The worker: makes every job's preview, counting its thread time.
fn work(
    jobs: mpsc::Receiver<Job>,
    give_back: mpsc::Sender<Vec<u8>>,
    view: Arc<LiveView>,
    stand: &Stand,
    settings: PreviewSettings,
) {
    let mut overlay = Overlay::new(stand, 600);
    let mut imager = FrameImager::new(settings.max_width);
    let mut compressor = None;
    for job in jobs {
        let t0 = super::live::thread_time_ns();
        for (x, y) in &job.trail {
            overlay.follow(*x, *y);
        }
        let made = make(&job, &mut overlay, &mut imager, &mut compressor, settings);
        if let Ok((jpeg, size)) = made {
            let seq = view.seq.fetch_add(1, Ordering::Relaxed) + 1;
            *lock(&view.preview) = Some(Arc::new(Preview {
                seq,
                frame: job.frame,
                jpeg,
                size,
            }));
        }
        let dt = super::live::thread_time_ns().saturating_sub(t0);
        view.preview_ns.fetch_add(dt, Ordering::Relaxed);
        view.last_preview_ns.store(dt, Ordering::Relaxed);
        view.previews.fetch_add(1, Ordering::Relaxed);
        let buf = match job.pixels {
            Pixels::Jpeg(b) | Pixels::Luma { data: b, .. } => b,
        };
        let _ = give_back.send(buf);
    }
}

/// One preview: the JPEG and its size.
fn make(
    job: &Job,
    overlay: &mut Overlay,
    imager: &mut FrameImager,
    compressor: &mut Option<turbojpeg::Compressor>,
    settings: PreviewSettings,
) -> anyhow::Result<(Vec<u8>, (u32, u32))> {
    let px = match &job.pixels {
        Pixels::Jpeg(d) => FramePixels::Jpeg(d),
        Pixels::Luma {
            data,
            width,
            height,
        } => FramePixels::Luma(crate::io::video::Plane {
            data,
            stride: *width,
            width: *width,
            height: *height,
        }),
    };
    let mut img = imager.bgr(job.width, px)?;
    let mark = match &job.mark {
        Mark::Measured {
            corners_px,
            x_p,
            y_p,
            phi_deg,
        } => FrameMark::Measured {
            corners_px,
            x_p: *x_p,
            y_p: *y_p,
            phi_deg: *phi_deg,
        },
        Mark::NotMeasured(why) => FrameMark::NotMeasured(why),
    };
    let label = format!("frame {}  t {:.2} s", job.frame, job.time_s);
    overlay.draw(&mut img, &mark, &label)?;
    let (w, h) = (img.cols() as usize, img.rows() as usize);
    let c = match compressor.as_mut() {
        Some(c) => c,
        None => {
            let mut c = turbojpeg::Compressor::new()?;
            c.set_quality(settings.quality)?;
            c.set_subsamp(turbojpeg::Subsamp::Sub2x2)?;
            compressor.insert(c)
        }
    };
    let jpeg = c.compress_to_vec(turbojpeg::Image {
        pixels: img.data_bytes()?,
        width: w,
        pitch: w * 3,
        height: h,
        format: turbojpeg::PixelFormat::BGR,
    })?;
    Ok((jpeg, (w as u32, h as u32)))
}
