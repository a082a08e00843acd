//! `omnitrack serve`: the stand's console in the browser ([`crate::app::console`]).

use crate::app::args::{f64_in, DeviceArgs, Outcome, StandArgs};
use crate::app::console::{Console, ConsoleOptions, Source};
use crate::model::stand::{Field, Stand};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// `omnitrack serve`: record, watch and judge every run in the browser.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack serve --camera camera.yaml --ground ground.yaml --robot data/robot.toml --runs runs/runs.toml --device /dev/video0\n  omnitrack serve ... --runs runs/runs.toml --replay recordings/          # without a camera: recordings at their own pace\n  omnitrack serve ... --runs runs/runs.toml --device movie=run.mkv --device-format lavfi --input-format '' --video-size '' --framerate ''\n  omnitrack serve ... --bind 0.0.0.0:8090                                 # from another machine: needs the printed token\n\nOpen the printed URL. Takes are recorded into the folder of --runs as <group>_<nn>.mkv (the camera's\nMJPEG stream-copied with its time stamps; raw streams as FFV1), tracked live, and kept into runs.toml\nor moved into discarded/. Ctrl-C ends the take being recorded cleanly, then the server."
)]
pub struct ServeArgs {
    /// The stand: camera, floor frame and robot files.
    #[command(flatten)]
    pub stand: StandArgs,
    /// The runs manifest (created with the first kept take); takes are recorded in its
    /// folder.
    #[arg(long)]
    pub runs: PathBuf,
    /// The camera.
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Without a camera: play the recordings (.mkv, .mp4, .avi) of this folder, one per
    /// take in name order, at their own pace.
    #[arg(long, conflicts_with = "device", required_unless_present = "device")]
    pub replay: Option<PathBuf>,
    /// Address to listen on; any other than the loopback address needs the printed
    /// access token.
    #[arg(long, default_value = "127.0.0.1:8090")]
    pub bind: std::net::SocketAddr,
    /// The access token (default: a random one, printed; none on the loopback address).
    #[arg(long)]
    pub token: Option<String>,
    /// Preview images per second at most (0: no preview); fewer when one preview costs
    /// so much that they would take more than --preview-core-share of a core.
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true, value_parser = f64_in(0.0, 30.0, "images/s"))]
    pub preview_fps: f64,
    /// The largest share of one core the preview may take.
    #[arg(long, default_value_t = 0.08, allow_negative_numbers = true, value_parser = f64_in(0.01, 1.0, ""))]
    pub preview_core_share: f64,
    /// A camera that delivers no frame for this long ends the take with a reading problem
    /// (s).
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true, value_parser = f64_in(0.1, 60.0, "s"))]
    pub stall_s: f64,
}

/// The top-level entry point of `omnitrack serve`: starts the console and serves it until
/// Ctrl-C.
pub fn run(a: &ServeArgs) -> Result<Outcome> {
    let stand = Stand::load(&a.stand.files(), Field::PAPER)?;
    let source = match (&a.device.spec(), &a.replay) {
        (Some(d), _) => Source::Device(d.clone()),
        (None, Some(dir)) => Source::Replay(recordings(dir)?),
        (None, None) => bail!("give --device or --replay"),
    };
    if let Some(t) = &a.token {
        if t.len() < 16 || !t.chars().all(|c| c.is_ascii_alphanumeric()) {
            bail!("--token must be at least 16 letters and digits");
        }
    }
    let console = Console::new(
        stand,
        ConsoleOptions {
            runs_toml: a.runs.clone(),
            source,
            preview: crate::app::console::live::PreviewSettings {
                fps: a.preview_fps,
                max_core_share: a.preview_core_share,
                ..Default::default()
            },
            stall_s: a.stall_s,
        },
    )?;
    crate::io::stop_gracefully_on_signal();
    let access = crate::app::console::server::Access::new(a.bind, a.token.clone());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the server's runtime")?;
    rt.block_on(serve(console, access))?;
    Ok(Outcome::Ok)
}

/// Serves until a graceful stop (Ctrl-C), which first ends the take being recorded.
async fn serve(
    console: std::sync::Arc<Console>,
    access: crate::app::console::server::Access,
) -> Result<()> {
    let listener = tokio::net::TcpListener::bind(access.bind)
        .await
        .map_err(|e| anyhow!("--bind {}: cannot listen: {e}", access.bind))?;
    let local = listener.local_addr()?;
    say(&format!("omnitrack console: {}", access.url(local)));
    say(&format!("  runs folder: {}", console_dir(&console)));
    let app = crate::app::console::server::router(console.clone(), access);
    let stopping = async move {
        while !crate::io::stop_requested() {
            tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        }
        let c = console.clone();
        if let Ok(Some(name)) = tokio::task::spawn_blocking(move || c.stop_and_wait()).await {
            say(&format!(
                "stopped: {name} recorded; keep or discard it in the console next time"
            ));
        }
    };
    axum::serve(listener, app)
        .with_graceful_shutdown(stopping)
        .await
        .map_err(|e| anyhow!("the server stopped: {e}"))
}

/// A line on stdout; a closed stdout (the terminal went away) does not stop the console.
fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}").and_then(|_| out.flush());
}

fn console_dir(c: &Console) -> String {
    c.runs_dir().display().to_string()
}

/// The recordings of a replay folder, in name order.
fn recordings(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("--replay {}: cannot read the folder", dir.display()))?;
    let mut v: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                    ["mkv", "mp4", "avi", "mov"].contains(&e.to_ascii_lowercase().as_str())
                })
        })
        .collect();
    v.sort();
    if v.is_empty() {
        bail!(
            "--replay {}: no recordings (.mkv, .mp4, .avi, .mov) in the folder",
            dir.display()
        );
    }
    Ok(v)
}
