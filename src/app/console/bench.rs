//! `omnitrack bench console` (`make bench-console`): the UVC camera's 4K Motion JPEG at
//! 30 frames/s through the console, as at the stand: the recording replayed at its own
//! pace as the take's camera, recorded by stream copy and tracked live, the HTTP server
//! running, and a client reading the live events and fetching every preview as the page
//! does. Run twice in the same process, with the preview off and on, so the preview's cost
//! is measured against a baseline of the same run.
//!
//! Reported: frames delivered, recorded and tracked; frames tracked late (more than three
//! frame periods after the camera delivered them) and the largest lag; the process's CPU
//! time per second of the take; the preview's own thread time (decoding at 1/4 scale,
//! drawing, JPEG) as a share of one core, and the difference in process CPU between the
//! two runs.

use super::{Console, ConsoleOptions, Source};
use crate::app::bench::BenchOptions;
use crate::model::stand::{Field, Stand, StandFiles};
use anyhow::{anyhow, Context, Result};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What one run of the take measured.
#[derive(Debug, Clone)]
struct TakeFigures {
    preview_fps: f64,
    delivered: usize,
    recorded: usize,
    tracked: usize,
    late: usize,
    max_lag_s: f64,
    wall_s: f64,
    cpu_s: f64,
    preview_thread_s: f64,
    previews_made: u64,
    previews_fetched: usize,
}

/// The process's CPU time (user + system, s).
fn process_cpu_s() -> f64 {
    // SAFETY: getrusage fills a local struct.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Runs the benchmark, writing through `set` (at once: it reads back what it writes);
/// its report (Markdown), also written to bench-console.md.
pub fn bench_console(o: &BenchOptions, set: &crate::io::OutputSet) -> Result<String> {
    std::fs::create_dir_all(&o.out)?;
    let stand_cfg =
        crate::sim::stand::StandConfig::default().at_resolution(o.resolution.0, o.resolution.1);
    let files = StandFiles {
        camera: o.out.join("camera.yaml"),
        ground: o.out.join("ground.yaml"),
        robot: o.out.join("robot.toml"),
    };
    let robot_toml = crate::sim::dataset::DEFAULT_ROBOT_TOML;
    set.write(&files.robot, robot_toml.as_bytes())?;
    let robot: crate::model::targets::robot::RobotSpec = toml::from_str(robot_toml)?;
    let true_stand = stand_cfg.true_stand(&robot);
    true_stand.camera.save(set, &files.camera)?;
    true_stand.floor.save(set, &files.ground)?;
    let path = crate::app::bench::run_video::true_run_path(o.count)?;
    let video = crate::app::bench::run_video::run_video_path(
        &o.out,
        o.resolution,
        o.count,
        &stand_cfg,
        &path,
    )?;
    if !video.exists() {
        eprintln!(
            "rendering a {}-frame {}x{} 30 fps run as the UVC camera records it ...",
            o.count, o.resolution.0, o.resolution.1
        );
        let truth = crate::app::bench::run_video::true_run_poses(o.count)?;
        crate::app::bench::run_video::render_run_video(
            set,
            &stand_cfg,
            &true_stand,
            (&truth, &path),
            &video,
        )?;
    }
    let stand = Stand::load(&files, Field::PAPER)?;
    let mut runs = Vec::new();
    for fps in [0.0, 4.0] {
        eprintln!("the take through the console, preview at {fps} images/s ...");
        runs.push(run_take(o, &stand, &video, fps)?);
    }
    let s = report(o, &video, &runs)?;
    set.write(&o.out.join("bench-console.md"), s.as_bytes())?;
    Ok(s)
}

/// One take of `video` through a console with the preview at `preview_fps`.
fn run_take(
    o: &BenchOptions,
    stand: &Stand,
    video: &Path,
    preview_fps: f64,
) -> Result<TakeFigures> {
    let dir = o.out.join(format!("console-preview-{preview_fps}"));
    if dir.exists() {
        std::fs::remove_dir_all(&dir)
            .with_context(|| format!("{}: cannot clear", dir.display()))?;
    }
    std::fs::create_dir_all(&dir)?;
    let console = Console::new(
        stand.clone(),
        ConsoleOptions {
            runs_toml: dir.join("runs.toml"),
            source: Source::Replay(vec![video.to_path_buf()]),
            preview: super::live::PreviewSettings {
                fps: preview_fps,
                ..Default::default()
            },
            stall_s: 2.0,
        },
    )?;
    let (port, done) = serve_in_background(console.clone())?;
    let fetched = Arc::new(AtomicUsize::new(0));
    let client = {
        let (fetched, done) = (fetched.clone(), done.clone());
        std::thread::spawn(move || watch_like_a_page(port, &fetched, &done))
    };
    let group = console.add_group(18.44, false)?;
    let cpu0 = process_cpu_s();
    let t0 = Instant::now();
    console.start(group)?;
    while console.view().recording.is_some() {
        std::thread::sleep(Duration::from_millis(20));
    }
    let (wall_s, cpu_s) = (t0.elapsed().as_secs_f64(), process_cpu_s() - cpu0);
    done.store(true, Ordering::SeqCst);
    let _ = client.join();
    let last = console
        .view()
        .last
        .ok_or_else(|| anyhow!("the take left no outcome"))?;
    let live = console.live().ok_or_else(|| anyhow!("no live view"))?;
    let fig = live.figures();
    let (previews_made, preview_thread_s) = live.preview_cost();
    Ok(TakeFigures {
        preview_fps,
        delivered: count_packets(video)?,
        recorded: last.recorded.map_or(0, |r| r.frames),
        tracked: fig.frames,
        late: fig.late_frames,
        max_lag_s: fig.max_lag_s,
        wall_s,
        cpu_s,
        preview_thread_s,
        previews_made,
        previews_fetched: fetched.load(Ordering::SeqCst),
    })
}

/// The console's HTTP server on a free loopback port, on a runtime of its own; the port,
/// and a flag that ends the page-like client.
fn serve_in_background(console: Arc<Console>) -> Result<(u16, Arc<AtomicBool>)> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    let port = listener.local_addr()?.port();
    listener.set_nonblocking(true)?;
    let access = super::server::Access::new(listener.local_addr()?, None);
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build();
        if let Ok(rt) = rt {
            rt.block_on(async move {
                if let Ok(l) = tokio::net::TcpListener::from_std(listener) {
                    let _ = axum::serve(l, super::server::router(console, access)).await;
                }
            });
        }
    });
    Ok((port, Arc::new(AtomicBool::new(false))))
}

/// Reads the live events as the page does and fetches every new preview; counts them.
fn watch_like_a_page(port: u16, fetched: &AtomicUsize, done: &AtomicBool) {
    let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", port)) else {
        return;
    };
    let _ = write!(
        s,
        "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n"
    );
    let _ = s.set_read_timeout(Some(Duration::from_millis(500)));
    let mut r = BufReader::new(s);
    let mut last = None;
    let mut line = String::new();
    while !done.load(Ordering::SeqCst) {
        line.clear();
        if r.read_line(&mut line).is_err() {
            continue;
        }
        let Some(data) = line.trim().strip_prefix("data: ") else {
            continue;
        };
        let seq = serde_json::from_str::<serde_json::Value>(data)
            .ok()
            .and_then(|v| v["preview"]["seq"].as_u64());
        if seq.is_some() && seq != last {
            last = seq;
            if fetch(port, &format!("/api/preview.jpg?seq={}", seq.unwrap_or(0))) > 0 {
                fetched.fetch_add(1, Ordering::SeqCst);
            }
        }
    }
}

/// GETs `path`; the bytes of the response.
fn fetch(port: u16, path: &str) -> usize {
    let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", port)) else {
        return 0;
    };
    let _ = write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    );
    let mut v = Vec::new();
    let _ = s.read_to_end(&mut v);
    if v.starts_with(b"HTTP/1.1 200") {
        v.len()
    } else {
        0
    }
}

/// Packets of the video stream.
fn count_packets(video: &Path) -> Result<usize> {
    let mut r = crate::io::video::VideoReader::open(video)?;
    let mut data = Vec::new();
    let mut n = 0;
    while r.next_packet(&mut data)?.is_some() {
        n += 1;
    }
    Ok(n)
}

/// The benchmark's table.
fn report(o: &BenchOptions, video: &Path, runs: &[TakeFigures]) -> Result<String> {
    use std::fmt::Write as _;
    let kib = std::fs::metadata(video)?.len() as f64 / 1024.0 / o.count as f64;
    let mut s = String::new();
    writeln!(
        s,
        "## Console: {}x{} Motion JPEG at 30 frames/s ({} frames, {kib:.0} KiB a frame), replayed as the camera\n",
        o.resolution.0, o.resolution.1, o.count
    )?;
    s.push_str("| Preview | Delivered | Recorded | Tracked | Tracked live (late) | Largest lag (delivery to measurement) | Process CPU | Preview thread | Previews made / fetched |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in runs {
        let live = r.tracked.saturating_sub(r.late);
        writeln!(
            s,
            "| {} | {} | {} | {} | {} ({}) | {:.1} ms | {:.0} % of a core | {:.1} % of a core | {} / {} |",
            if r.preview_fps > 0.0 { format!("{} images/s", r.preview_fps) } else { "off".into() },
            r.delivered,
            r.recorded,
            r.tracked,
            live,
            r.late,
            1000.0 * r.max_lag_s,
            100.0 * r.cpu_s / r.wall_s,
            100.0 * r.preview_thread_s / r.wall_s,
            r.previews_made,
            r.previews_fetched
        )?;
    }
    if let [off, on] = runs {
        writeln!(
            s,
            "\nThe preview costs {:.1} % of one core on its own thread ({:.1} ms a preview); the whole process uses {:+.1} % of a core more with it than without (HTTP and the page's fetches included). Target: every frame tracked live at 30 frames/s, the preview under 10 % of one core (the console spaces previews to keep within `--preview-core-share`, 8 % by default).",
            100.0 * on.preview_thread_s / on.wall_s,
            1000.0 * on.preview_thread_s / (on.previews_made.max(1) as f64),
            100.0 * (on.cpu_s / on.wall_s - off.cpu_s / off.wall_s)
        )?;
    }
    Ok(s)
}
