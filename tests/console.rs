//! The operator's console (`omnitrack serve`) in a real browser: Debian's Chromium driven
//! through WebDriver (chromedriver, the fantoccini client) against the console replaying
//! simulated UVC runs (MJPEG in Matroska, so packets can be compared), and once on a
//! lavfi source (raw frames, recorded as FFV1). Two takes in two groups, one kept and one
//! discarded; the kept recording holds the source's packets and stamps, runs.toml has
//! exactly the kept entry, the trajectory equals an offline `track` of the file, the page
//! shows the drift and Table 4 that `stats` computes, and the preview has the marker's
//! outline where the simulator put the marker. Bound to another address, a request
//! without the token is refused. The test writes docs/console.png.

use fantoccini::{Client, ClientBuilder, Locator};
use omnitrack::model::camera::Camera;
use omnitrack::model::floor_frame::FloorFrame;
use omnitrack::model::trajectory::{read_run_csv, PoseSample};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_omnitrack");

/// A simulated UVC stand (960x540, MJPEG MKV at 10 frames/s) with its own calibration and
/// floor frame.
struct Fixture {
    dir: PathBuf,
}

fn run_ok(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "omnitrack {args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let sim = dir.join("sim");
        let cfg = dir.join("sim.toml");
        std::fs::write(
            &cfg,
            "trajectory_angles_deg = [18.44]\ncalib_views = 12\nsheet_placements = 1\n",
        )
        .unwrap();
        let s = |p: &Path| p.to_str().unwrap().to_string();
        run_ok(&[
            "simulate",
            "--out",
            &s(&sim),
            "--config",
            &s(&cfg),
            "--camera",
            "uvc",
            "--resolution",
            "960x540",
            "--runs-per-group",
            "3",
            "--fps",
            "10",
            "--seed",
            "5",
        ]);
        let p = |n: &str| s(&sim.join(n));
        run_ok(&[
            "calibrate",
            "--board",
            &p("board.toml"),
            "--out",
            &p("camera.yaml"),
            &p("calib"),
        ]);
        run_ok(&[
            "ground",
            "--camera",
            &p("camera.yaml"),
            "--sheet",
            &p("sheet.toml"),
            "--out",
            &p("ground.yaml"),
            &p("ground/ground.jpg"),
        ]);
        Fixture { dir: sim }
    })
}

impl Fixture {
    fn p(&self, n: &str) -> String {
        self.dir.join(n).to_str().unwrap().to_string()
    }

    fn stand_args(&self) -> Vec<String> {
        vec![
            "--camera".into(),
            self.p("camera.yaml"),
            "--ground".into(),
            self.p("ground.yaml"),
            "--robot".into(),
            self.p("robot.toml"),
        ]
    }
}

/// A running `omnitrack serve` and the URL it printed.
struct Server {
    child: Child,
    url: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn serve(args: &[String]) -> Server {
    let mut child = Command::new(BIN)
        .arg("serve")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    out.read_line(&mut line).unwrap();
    // Keep reading what the server prints, so it never writes into a closed pipe.
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    let url = line
        .trim()
        .strip_prefix("omnitrack console: ")
        .unwrap_or_else(|| panic!("serve printed {line:?}"))
        .to_string();
    Server { child, url }
}

/// chromedriver on a free port.
struct Driver {
    child: Child,
    port: u16,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn chromedriver() -> Driver {
    let port = free_port();
    let child = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromedriver (Debian's chromium-driver, installed by make deps)");
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    Driver { child, port }
}

async fn browser(driver: &Driver, profile: &Path) -> Client {
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        serde_json::json!({
            "binary": "/usr/bin/chromium",
            "args": [
                "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-quic", "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--window-size=1700,1500",
                "--force-device-scale-factor=1",
                format!("--user-data-dir={}", profile.display()),
            ],
        }),
    );
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{}", driver.port))
        .await
        .expect("a WebDriver session in headless Chromium")
}

async fn text(c: &Client, id: &str) -> String {
    c.find(Locator::Id(id)).await.unwrap().text().await.unwrap()
}

/// Waits (up to `secs`) until `f` holds for the element's text.
async fn wait_text(c: &Client, id: &str, secs: u64, f: impl Fn(&str) -> bool) -> String {
    let t0 = Instant::now();
    loop {
        let t = text(c, id).await;
        if f(&t) {
            return t;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(secs),
            "#{id} is still {t:?} after {secs} s"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

/// Records one take in the selected group: Start, until `frames` frames were seen, Stop,
/// until its verdict is shown; its name.
async fn record_take(c: &Client, frames: usize) -> String {
    start_take(c).await;
    finish_take(c, frames).await
}

/// Clicks Start and waits until the take records (saying why not, if it does not).
async fn start_take(c: &Client) {
    click(c, "start").await;
    let t0 = Instant::now();
    while !text(c, "status").await.starts_with("recording") {
        let msg = text(c, "message").await;
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "not recording: {msg:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The end of [`record_take`]: until `frames` frames were seen, Stop (unless the take
/// already ended: a replayed recording ends by itself), until the verdict is shown; the
/// take's name.
async fn finish_take(c: &Client, frames: usize) -> String {
    let t0 = Instant::now();
    loop {
        let status = text(c, "status").await;
        let seen = text(c, "frames").await.parse::<usize>().unwrap_or(0);
        if status == "idle" {
            break;
        }
        if seen >= frames {
            click(c, "stop").await;
            wait_text(c, "status", 20, |t| t == "idle").await;
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(40),
            "{seen} frames after 40 s"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    wait_text(c, "verdict", 10, |t| !t.is_empty()).await;
    let name = text(c, "take-name").await;
    name.split_whitespace().next().unwrap().to_string()
}

/// Chooses the group with this angle and correction, adding it on the page.
async fn choose_group(c: &Client, angle: &str, correction: bool) {
    let details = c.find(Locator::Id("add")).await.unwrap();
    if details.attr("open").await.unwrap().is_none() {
        c.find(Locator::Css("#add summary"))
            .await
            .unwrap()
            .click()
            .await
            .unwrap();
    }
    let a = c.find(Locator::Id("angle")).await.unwrap();
    a.clear().await.unwrap();
    a.send_keys(angle).await.unwrap();
    let cb = c.find(Locator::Id("correction")).await.unwrap();
    if cb.is_selected().await.unwrap() != correction {
        cb.click().await.unwrap();
    }
    click(c, "add-group").await;
    let want = format!(
        "{angle} deg, {}",
        if correction {
            "with correction"
        } else {
            "no correction"
        }
    );
    let t0 = Instant::now();
    loop {
        let chosen = c
            .execute(
                "const o = document.getElementById('group').selectedOptions[0]; return o ? o.textContent : '';",
                vec![],
            )
            .await
            .unwrap();
        if chosen.as_str().is_some_and(|s| s.contains(&want)) {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "group {want} not chosen: {chosen}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The video packets (data and time stamps) of a recording, by FFmpeg's own reader.
fn packets(video: &Path) -> Vec<(Vec<u8>, Option<f64>)> {
    let mut r = omnitrack::io::video::VideoReader::open(video).unwrap();
    let mut v = Vec::new();
    let mut data = Vec::new();
    while let Some((_, pts)) = r.next_packet(&mut data).unwrap() {
        v.push((data.clone(), pts));
    }
    v
}

fn assert_same_rows(live: &[PoseSample], offline: &[PoseSample]) {
    assert_eq!(live.len(), offline.len());
    for (a, b) in live.iter().zip(offline) {
        assert_eq!(a.frame, b.frame);
        for (x, y) in [
            (a.time_s, b.time_s),
            (a.x_p, b.x_p),
            (a.y_p, b.y_p),
            (a.phi_deg, b.phi_deg),
        ] {
            assert!((x - y).abs() <= 1e-9, "{a:?} {b:?}");
        }
    }
}

/// Where the simulator put the marker's centre in frame `frame` of a run (px): the true
/// pose of P, the robot's offsets, the true camera and floor frame.
fn true_marker_px(f: &Fixture, run: &str, frame: u64) -> (f64, f64) {
    let truth = read_run_csv(&f.dir.join(format!("truth/runs/{run}.csv"))).unwrap();
    let t = truth.iter().find(|s| s.frame == frame).unwrap();
    let robot =
        omnitrack::model::targets::robot::RobotSpec::load(&f.dir.join("robot.toml")).unwrap();
    let cam = Camera::load(&f.dir.join("truth/camera.yaml")).unwrap();
    let g = FloorFrame::load(&f.dir.join("truth/ground.yaml")).unwrap();
    let phi = t.phi_deg.to_radians();
    let [ox, oy] = robot.p_offset_m;
    let (mx, my) = (
        t.x_p - (phi.cos() * ox - phi.sin() * oy),
        t.y_p - (phi.sin() * ox + phi.cos() * oy),
    );
    let c = g.r_floor_to_camera * nalgebra::Vector3::new(mx, my, robot.marker_height_m)
        + g.t_floor_to_camera_m;
    cam.project_camera_point(&c)
}

/// The centroid of the marker outline's green in a PNG screenshot of the preview, in the
/// pixels of the camera's `width_px` wide image.
fn green_centroid(png: &[u8], width_px: u32) -> (f64, f64, usize) {
    let img = image::load_from_memory(png).unwrap().to_rgb8();
    let k = f64::from(width_px) / f64::from(img.width());
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (x, y, p) in img.enumerate_pixels() {
        if p[1] > 180 && p[0] < 90 && p[2] < 90 {
            sx += x as f64;
            sy += y as f64;
            n += 1;
        }
    }
    (k * sx / n.max(1) as f64, k * sy / n.max(1) as f64, n)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn takes_are_recorded_judged_kept_and_discarded_in_the_browser() {
    let f = fixture();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    // The manifest: the group's first three runs, already recorded.
    let runs_toml = w.join("runs.toml");
    std::fs::write(
        &runs_toml,
        format!(
            "[defaults]\ncamera = {:?}\nground = {:?}\nrobot = {:?}\n\n[[group]]\nname = \"a18_nc\"\ntrajectory_angle_deg = 18.44\ncorrection = false\nruns = [{:?}, {:?}, {:?}]\n",
            f.p("camera.yaml"), f.p("ground.yaml"), f.p("robot.toml"),
            f.p("runs/a18_nc_01.mkv"), f.p("runs/a18_nc_02.mkv"), f.p("runs/a18_wc_02.mkv"),
        ),
    )
    .unwrap();
    // Replayed as the camera: two recordings, one per take.
    let replay = w.join("replay");
    std::fs::create_dir(&replay).unwrap();
    std::fs::copy(f.dir.join("runs/a18_nc_03.mkv"), replay.join("1.mkv")).unwrap();
    std::fs::copy(f.dir.join("runs/a18_wc_01.mkv"), replay.join("2.mkv")).unwrap();
    let (server, _) = serve_replaying(&runs_toml, &replay);
    let driver = chromedriver();
    let c = browser(&driver, &w.join("profile")).await;
    c.goto(&server.url).await.unwrap();
    wait_text(&c, "results-state", 60, |t| !t.contains("computing")).await;

    // Take 1, kept: while it records, a second browser watches and closes, and the first
    // reloads the page; the recording goes on undisturbed.
    choose_group(&c, "18.44", false).await;
    let second = browser(&driver, &w.join("profile2")).await;
    second.goto(&server.url).await.unwrap();
    start_take(&c).await;
    wait_text(&second, "frames", 20, |t| {
        t.parse::<usize>().is_ok_and(|n| n >= 5)
    })
    .await;
    second.close().await.unwrap();
    c.refresh().await.unwrap();
    let kept = finish_take(&c, 25).await;
    assert_eq!(kept, "a18_nc_03.mkv", "the next free name of the group");
    let drift_shown = text(&c, "drift").await;
    // The preview shown: the last one of the take, loaded (its number in the src).
    tokio::time::sleep(Duration::from_millis(600)).await;
    let shown = c
        .execute(
            "const i = document.getElementById('preview'); return i.complete && i.currentSrc.endsWith('seq=' + i.dataset.seq) ? i.dataset.frame : null;",
            vec![],
        )
        .await
        .unwrap();
    let preview_frame: u64 = shown.as_str().expect("the preview loaded").parse().unwrap();
    let shot = c
        .find(Locator::Id("preview"))
        .await
        .unwrap()
        .screenshot()
        .await
        .unwrap();
    click(&c, "keep").await;
    wait_text(&c, "results-state", 60, |t| !t.contains("computing")).await;
    wait_text(&c, "table4", 60, |t| t.contains("18.44")).await;
    c.execute("window.scrollTo(0, 0)", vec![]).await.unwrap();
    let png = c.screenshot().await.unwrap();
    std::fs::write(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/console.png"),
        &png,
    )
    .unwrap();
    let table4_shown = text(&c, "table4").await;

    // Take 2, in a new group (18.44 deg with correction), discarded.
    choose_group(&c, "18.44", true).await;
    let discarded = record_take(&c, 15).await;
    assert_eq!(discarded, "a18_wc_01.mkv");
    click(&c, "discard").await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    c.close().await.unwrap();
    drop(server);

    // The kept recording holds the source's packets and stamps.
    let rec = packets(&w.join(&kept));
    let src = packets(&replay.join("1.mkv"));
    assert!(
        rec.len() >= 25 && rec.len() <= src.len(),
        "{} of {}",
        rec.len(),
        src.len()
    );
    assert!(rec == src[..rec.len()], "the packets or stamps differ");
    // runs.toml: exactly the kept entry added; the discarded take moved, not deleted.
    let m = omnitrack::model::manifest::load_manifest(&runs_toml).unwrap();
    assert_eq!(m.groups.len(), 1);
    assert_eq!(m.groups[0].runs.len(), 4);
    assert_eq!(m.groups[0].runs[3], w.join(&kept));
    assert!(w.join("discarded").join(&discarded).is_file());
    assert!(!w.join(&discarded).exists());
    // The live trajectory is an offline track of the file.
    let offline = w.join("offline.csv");
    let mut targs: Vec<String> = vec!["track".into()];
    targs.extend(f.stand_args());
    targs.extend([
        "--out".into(),
        offline.to_str().unwrap().into(),
        w.join(&kept).to_str().unwrap().into(),
    ]);
    run_ok(&targs.iter().map(String::as_str).collect::<Vec<_>>());
    let live = read_run_csv(&w.join("tracks").join(kept.replace(".mkv", ".csv"))).unwrap();
    assert_same_rows(&live, &read_run_csv(&offline).unwrap());
    // The page's drift and Table 4 are the ones stats computes (tracking every run again).
    let t4 = w.join("t4.md");
    let json = w.join("t4.json");
    run_ok(&[
        "stats",
        "--runs",
        runs_toml.to_str().unwrap(),
        "--out",
        t4.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--tracks",
        w.join("tracks-stats").to_str().unwrap(),
    ]);
    // The file lists the warnings under the table; the page shows them apart.
    let file = std::fs::read_to_string(&t4).unwrap();
    let table = file.split("\n\nWarnings (").next().unwrap();
    assert_eq!(table4_shown.trim(), table.trim());
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let run = report["groups"][0]["per_run"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["run"].as_str().unwrap().ends_with(&kept))
        .unwrap()
        .clone();
    let drift = run["drift_deg_per_m"].as_f64().unwrap();
    assert_eq!(drift_shown, format!("{drift:.3}"));
    // The preview shows the marker's outline where the simulator put the marker.
    let (ux, uy) = true_marker_px(f, "a18_nc_03", preview_frame);
    let (gx, gy, n) = green_centroid(&shot, 960);
    let off = (gx - ux).hypot(gy - uy);
    println!(
        "console: preview of frame {preview_frame}: outline centre {off:.2} px from the true marker ({n} px of outline); drift {drift_shown} deg/m"
    );
    assert!(n > 50, "no outline drawn ({n} px)");
    assert!(
        off < 2.0,
        "outline at ({gx:.1}, {gy:.1}), marker at ({ux:.1}, {uy:.1})"
    );
}

#[test]
fn off_loopback_a_request_without_the_token_is_refused() {
    let f = fixture();
    let work = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut args = f.stand_args();
    args.extend([
        "--runs".into(),
        work.path().join("runs.toml").to_str().unwrap().into(),
        "--replay".into(),
        f.p("runs"),
        "--bind".into(),
        format!("0.0.0.0:{port}"),
    ]);
    let server = serve(&args);
    let token = server
        .url
        .split("token=")
        .nth(1)
        .expect("a token in the URL")
        .to_string();
    assert_eq!(token.len(), 32);
    let get = |path: &str, header: Option<&str>| -> (u16, String) {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        let h = header.map(|h| format!("{h}\r\n")).unwrap_or_default();
        write!(
            s,
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{h}Connection: close\r\n\r\n"
        )
        .unwrap();
        let mut r = String::new();
        s.read_to_string(&mut r).unwrap();
        let code = r.split_whitespace().nth(1).unwrap().parse().unwrap();
        (code, r)
    };
    assert_eq!(get("/api/state", None).0, 401);
    assert_eq!(get("/", None).0, 401);
    assert_eq!(
        get("/api/state?token=0123456789abcdef0123456789abcdef", None).0,
        401
    );
    let (code, body) = get(&format!("/?token={token}"), None);
    assert_eq!(code, 200);
    assert!(
        body.contains("omnitrack_token="),
        "the token is kept in a cookie"
    );
    assert_eq!(
        get(
            "/api/state",
            Some(&format!("Cookie: omnitrack_token={token}"))
        )
        .0,
        200
    );
    assert_eq!(
        get("/api/state", Some(&format!("Authorization: token {token}"))).0,
        200
    );
    drop(server);
}

#[test]
fn a_lavfi_source_is_recorded_losslessly_and_tracked_like_the_file() {
    let f = fixture();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let port = free_port();
    let runs_toml = w.join("runs.toml");
    let mut args = f.stand_args();
    args.extend([
        "--runs".into(),
        runs_toml.to_str().unwrap().into(),
        "--device".into(),
        format!("movie={}", f.p("runs/a18_nc_02.mkv")),
        "--device-format".into(),
        "lavfi".into(),
        "--bind".into(),
        format!("127.0.0.1:{port}"),
    ]);
    let server = serve(&args);
    let post = |path: &str, body: &str| -> (u16, String) {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        write!(
            s,
            "POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        let mut r = String::new();
        s.read_to_string(&mut r).unwrap();
        (r.split_whitespace().nth(1).unwrap().parse().unwrap(), r)
    };
    let (code, r) = post(
        "/api/groups",
        r#"{"trajectory_angle_deg": 18.44, "correction": false}"#,
    );
    assert_eq!(code, 200, "{r}");
    let (code, r) = post("/api/start", r#"{"group": 1}"#);
    assert_eq!(code, 200, "{r}");
    // The movie source runs to its end: the take ends by itself.
    let take = w.join("a18_nc_01.mkv");
    let t0 = Instant::now();
    while !w.join("tracks/a18_nc_01.track.json").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the take did not end"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(300));
    // A form post without a JSON body is refused (no cross-site actions).
    let (code, _) = {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        write!(s, "POST /api/keep HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/x-www-form-urlencoded\r\nContent-Length: 4\r\nConnection: close\r\n\r\nx=12").unwrap();
        let mut r = String::new();
        s.read_to_string(&mut r).unwrap();
        (
            r.split_whitespace().nth(1).unwrap().parse::<u16>().unwrap(),
            r,
        )
    };
    assert_eq!(code, 415);
    drop(server);
    // FFV1, with the source's stamps; every frame of the source.
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v",
            "-show_entries",
            "stream=codec_name",
            "-of",
            "csv=p=0",
        ])
        .arg(&take)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "ffv1");
    let stamps =
        |p: &Path| -> Vec<Option<f64>> { packets(p).into_iter().map(|(_, t)| t).collect() };
    let source = stamps(Path::new(&f.p("runs/a18_nc_02.mkv")));
    assert_eq!(stamps(&take), source);
    // The live trajectory is an offline track of the FFV1 file (lossless: the pixels
    // the tracker saw live).
    let offline = w.join("offline.csv");
    let mut targs: Vec<String> = vec!["track".into()];
    targs.extend(f.stand_args());
    targs.extend([
        "--out".into(),
        offline.to_str().unwrap().into(),
        take.to_str().unwrap().into(),
    ]);
    run_ok(&targs.iter().map(String::as_str).collect::<Vec<_>>());
    let live = read_run_csv(&w.join("tracks/a18_nc_01.csv")).unwrap();
    assert_same_rows(&live, &read_run_csv(&offline).unwrap());
    assert_eq!(live.len(), source.len());
}

/// A request to the console on `port`: its status and the whole response.
fn http(port: u16, method: &str, path: &str, body: Option<&str>) -> (u16, String) {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    let b = body.unwrap_or("");
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{b}",
        b.len()
    )
    .unwrap();
    let mut r = String::new();
    s.read_to_string(&mut r).unwrap();
    (r.split_whitespace().nth(1).unwrap().parse().unwrap(), r)
}

/// The JSON body of a response.
fn json_of(response: &str) -> serde_json::Value {
    serde_json::from_str(response.split("\r\n\r\n").nth(1).unwrap()).unwrap()
}

/// Waits (up to `secs`) until the console's state satisfies `f`; the state.
fn wait_state(port: u16, secs: u64, f: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (code, r) = http(port, "GET", "/api/state", None);
        assert_eq!(code, 200, "{r}");
        let v = json_of(&r);
        if f(&v) {
            return v;
        }
        assert!(t0.elapsed() < Duration::from_secs(secs), "state still {v}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn ctrl_c_ends_the_take_cleanly_and_it_waits_for_a_decision() {
    let f = fixture();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let runs_toml = w.join("runs.toml");
    let (mut server, port) = serve_replay(&runs_toml);
    let body = r#"{"trajectory_angle_deg": 18.44, "correction": false}"#;
    assert_eq!(http(port, "POST", "/api/groups", Some(body)).0, 200);
    assert_eq!(
        http(port, "POST", "/api/start", Some(r#"{"group": 1}"#)).0,
        200
    );
    assert_eq!(
        http(port, "POST", "/api/start", Some(r#"{"group": 1}"#)).0,
        409,
        "one take at a time"
    );
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(server.child.id() as i32, libc::SIGINT) };
    let status = server.child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    // The take is whole (its trailer written) and its trajectory saved; not kept.
    let take = w.join("a18_nc_01.mkv");
    let rec = packets(&take);
    let src = packets(&f.dir.join("runs/a18_nc_01.mkv"));
    assert!(
        rec.len() >= 5 && rec.len() < src.len(),
        "{} of {}",
        rec.len(),
        src.len()
    );
    assert!(rec == src[..rec.len()]);
    assert_eq!(
        read_run_csv(&w.join("tracks/a18_nc_01.csv")).unwrap().len(),
        rec.len()
    );
    assert!(!runs_toml.exists(), "nothing was kept");
    // The next console lists it for a decision; keeping it writes runs.toml.
    let (_again, port) = serve_replay(&runs_toml);
    assert_eq!(http(port, "POST", "/api/groups", Some(body)).0, 200);
    let s = wait_state(port, 10, |v| {
        v["undecided"].as_array().is_some_and(|u| !u.is_empty())
    });
    assert_eq!(s["undecided"][0][0]["name"], "a18_nc_01.mkv");
    let (code, r) = http(
        port,
        "POST",
        "/api/keep",
        Some(r#"{"name": "a18_nc_01.mkv"}"#),
    );
    assert_eq!(code, 200, "{r}");
    let m = omnitrack::model::manifest::load_manifest(&runs_toml).unwrap();
    assert_eq!(m.groups[0].runs, vec![take]);
}

#[test]
fn a_take_cut_short_by_a_killed_console_is_not_offered_for_keeping() {
    let work = tempfile::tempdir().unwrap();
    let runs_toml = work.path().join("runs.toml");
    let (mut server, port) = serve_replay(&runs_toml);
    let body = r#"{"trajectory_angle_deg": 18.44, "correction": false}"#;
    assert_eq!(http(port, "POST", "/api/groups", Some(body)).0, 200);
    let (code, r) = http(port, "POST", "/api/start", Some(r#"{"group": 1}"#));
    assert_eq!(code, 200, "{r}");
    std::thread::sleep(Duration::from_millis(1500));
    // Killed during the take (a second Ctrl-C, a crash, the power): SIGKILL, since two
    // SIGINTs sent at once may arrive as one and end the take cleanly.
    server.child.kill().unwrap();
    server.child.wait().unwrap();
    assert!(work.path().join("a18_nc_01.mkv").is_file());
    assert!(!work.path().join("tracks/a18_nc_01.track.json").exists());
    let (_again, port) = serve_replay(&runs_toml);
    assert_eq!(http(port, "POST", "/api/groups", Some(body)).0, 200);
    let s = wait_state(port, 10, |v| {
        v["undecided"].as_array().is_some_and(|u| !u.is_empty())
    });
    let u = &s["undecided"][0][0];
    assert_eq!(u["name"], "a18_nc_01.mkv");
    let why = u["unkeepable"].as_str().unwrap_or("");
    assert!(why.starts_with("the take was not finished"), "{u}");
    let (code, e) = decide(port, "keep", "a18_nc_01.mkv");
    assert_eq!(code, 409);
    assert!(
        e.starts_with("a18_nc_01.mkv: not kept: the take was not finished"),
        "{e}"
    );
    assert!(!runs_toml.exists());
    assert_eq!(decide(port, "discard", "a18_nc_01.mkv").0, 200);
}

#[test]
fn a_camera_that_stops_delivering_ends_the_take_with_a_reading_problem() {
    // A camera over TCP (Motion JPEG, as IP cameras send it) that sends 12 frames and
    // then nothing, keeping the connection open.
    let f = fixture();
    let frames = packets(&f.dir.join("runs/a18_wc_03.mkv"));
    let camera = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let cam_port = camera.local_addr().unwrap().port();
    let sender = std::thread::spawn(move || {
        use std::io::Write;
        let (mut s, _) = camera.accept().unwrap();
        for (jpeg, _) in frames.iter().take(12) {
            s.write_all(jpeg).unwrap();
            std::thread::sleep(Duration::from_millis(100));
        }
        std::thread::sleep(Duration::from_secs(6));
    });
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let port = free_port();
    let mut args = f.stand_args();
    args.extend([
        "--runs".into(),
        w.join("runs.toml").to_str().unwrap().into(),
        "--device".into(),
        format!("tcp://127.0.0.1:{cam_port}"),
        "--device-format".into(),
        "mjpeg".into(),
        "--framerate".into(),
        "10".into(),
        "--stall-s".into(),
        "1".into(),
        "--bind".into(),
        format!("127.0.0.1:{port}"),
    ]);
    let _server = serve(&args);
    let body = r#"{"trajectory_angle_deg": 18.44, "correction": true}"#;
    assert_eq!(http(port, "POST", "/api/groups", Some(body)).0, 200);
    let (code, r) = http(port, "POST", "/api/start", Some(r#"{"group": 1}"#));
    assert_eq!(code, 200, "{r}");
    let s = wait_state(port, 20, |v| !v["last"].is_null());
    let verdict = s["last"]["summary"]["verdict"].to_string();
    println!("console: a camera that stopped: {verdict}");
    assert!(
        verdict.contains("the camera delivered no frame for 1.0 s"),
        "{verdict}"
    );
    // What was recorded is kept: the frames before the camera stopped.
    let rec = packets(&w.join("a18_wc_01.mkv"));
    assert!((10..=12).contains(&rec.len()), "{} frames", rec.len());
    assert_eq!(
        s["last"]["recorded"]["frames"].as_u64(),
        Some(rec.len() as u64)
    );
    sender.join().unwrap();
}

#[test]
fn track_overlay_draws_every_frame_where_the_simulator_put_the_marker() {
    let f = fixture();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let video = f.dir.join("runs/a18_nc_03.mkv");
    let track = |out: &Path, overlay: Option<&Path>| {
        let mut args: Vec<String> = vec!["track".into()];
        args.extend(f.stand_args());
        args.extend(["--out".into(), out.to_str().unwrap().into()]);
        if let Some(o) = overlay {
            args.extend(["--overlay".into(), o.to_str().unwrap().into()]);
        }
        args.extend(["--report".into(), w.join("r.json").to_str().unwrap().into()]);
        args.push(video.to_str().unwrap().into());
        run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    };
    let overlay = w.join("run_overlay.mkv");
    track(&w.join("with.csv"), Some(&overlay));
    track(&w.join("without.csv"), None);
    assert_eq!(
        std::fs::read(w.join("with.csv")).unwrap(),
        std::fs::read(w.join("without.csv")).unwrap(),
        "drawing changes nothing measured"
    );
    // Every frame of the run, with its stamp.
    let src = packets(&video);
    let drawn = packets(&overlay);
    assert_eq!(drawn.len(), src.len());
    assert!(drawn.iter().zip(&src).all(|(a, b)| a.1 == b.1), "stamps");
    // The outline where the simulator put the marker, in the middle of the run.
    let samples = read_run_csv(&w.join("with.csv")).unwrap();
    let k = samples[samples.len() / 2].frame as usize;
    let mut r = omnitrack::io::video::VideoReader::open(&overlay).unwrap();
    for _ in 0..k {
        r.next_frame().unwrap().unwrap();
    }
    r.next_frame().unwrap().unwrap();
    let p = r.bgr().unwrap();
    let mut rgb = image::RgbImage::new(p.width as u32, p.height as u32);
    for (x, y, px) in rgb.enumerate_pixels_mut() {
        let o = y as usize * p.stride + 3 * x as usize;
        *px = image::Rgb([p.data[o + 2], p.data[o + 1], p.data[o]]);
    }
    let mut png = Vec::new();
    rgb.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let (gx, gy, n) = green_centroid(&png, 960);
    let (ux, uy) = true_marker_px(f, "a18_nc_03", k as u64);
    let off = (gx - ux).hypot(gy - uy);
    println!(
        "track --overlay: frame {k}: outline centre {off:.2} px from the true marker ({n} px)"
    );
    assert!(
        n > 50 && off < 0.3,
        "outline at ({gx:.1}, {gy:.1}), marker at ({ux:.1}, {uy:.1})"
    );
}

/// `omnitrack serve` of the fixture's stand on `runs_toml`, replaying its runs; the
/// server and its port.
fn serve_replay(runs_toml: &Path) -> (Server, u16) {
    serve_replaying(runs_toml, &fixture().dir.join("runs"))
}

/// `omnitrack serve` of the fixture's stand on `runs_toml`, replaying the recordings of
/// `replay`; the server and its port.
fn serve_replaying(runs_toml: &Path, replay: &Path) -> (Server, u16) {
    let f = fixture();
    let port = free_port();
    let mut args = f.stand_args();
    args.extend([
        "--runs".into(),
        runs_toml.to_str().unwrap().into(),
        "--replay".into(),
        replay.to_str().unwrap().into(),
        "--bind".into(),
        format!("127.0.0.1:{port}"),
    ]);
    (serve(&args), port)
}

/// A runs.toml of the fixture's stand with these `[[group]]` tables.
fn write_runs_toml(path: &Path, groups: &str) {
    let f = fixture();
    std::fs::write(
        path,
        format!(
            "[defaults]\ncamera = {:?}\nground = {:?}\nrobot = {:?}\n\n{groups}",
            f.p("camera.yaml"),
            f.p("ground.yaml"),
            f.p("robot.toml")
        ),
    )
    .unwrap();
}

/// A POST of `{"name": <name>}` to `/api/<what>`: its status and error (if any).
fn decide(port: u16, what: &str, name: &str) -> (u16, String) {
    let body = serde_json::json!({ "name": name }).to_string();
    let (code, r) = http(port, "POST", &format!("/api/{what}"), Some(&body));
    let e = json_of(&r)["error"].as_str().unwrap_or("").to_string();
    (code, e)
}

/// Records a take of group 1 for `secs` seconds; its name and the finished state.
fn take_for(port: u16, secs: f64) -> (String, serde_json::Value) {
    let (code, r) = http(port, "POST", "/api/start", Some(r#"{"group": 1}"#));
    assert_eq!(code, 200, "{r}");
    let name = json_of(&r)["take"].as_str().unwrap().to_string();
    std::thread::sleep(Duration::from_secs_f64(secs));
    let (code, r) = http(port, "POST", "/api/stop", Some("{}"));
    assert_eq!(code, 200, "{r}");
    let s = wait_state(port, 30, |v| {
        v["recording"].is_null() && v["last"]["name"] == name
    });
    (name, s)
}

#[test]
fn keep_is_refused_for_a_kept_take_a_hand_edited_or_read_only_runs_toml() {
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let runs_toml = w.join("runs.toml");
    // A run a18_nc_01.mp4 of the manifest, with its trajectory.
    std::fs::write(w.join("a18_nc_01.mp4"), b"a run").unwrap();
    std::fs::create_dir(w.join("tracks")).unwrap();
    std::fs::write(w.join("tracks/a18_nc_01.csv"), b"its trajectory\n").unwrap();
    write_runs_toml(
        &runs_toml,
        "[[group]]\ntrajectory_angle_deg = 18.44\ncorrection = false\nruns = [\"a18_nc_01.mp4\"]\n",
    );
    let (server, port) = serve_replay(&runs_toml);
    // Stopped after 5 s, the robot still moves: not "good".
    let (take, s) = take_for(port, 5.0);
    assert_eq!(take, "a18_nc_02.mkv", "the stem of the run a18_nc_01.mp4");
    let verdict = s["last"]["summary"]["verdict"].to_string();
    assert!(
        verdict.contains("not at rest: its end segment has"),
        "{verdict}"
    );
    assert_eq!(
        std::fs::read(w.join("tracks/a18_nc_01.csv")).unwrap(),
        b"its trajectory\n"
    );
    assert!(!read_run_csv(&w.join("tracks/a18_nc_02.csv"))
        .unwrap()
        .is_empty());
    // Kept once; kept again (a double click) and discarded it is refused.
    assert_eq!(decide(port, "keep", &take), (200, String::new()));
    let (code, e) = decide(port, "keep", &take);
    assert_eq!(code, 409);
    assert!(e.starts_with("a18_nc_02.mkv: already kept"), "{e}");
    let (code, e) = decide(port, "discard", &take);
    assert_eq!(code, 409);
    assert!(e.contains("already kept"), "{e}");
    assert!(w.join(&take).is_file() && !w.join("discarded").exists());
    let m = omnitrack::model::manifest::load_manifest(&runs_toml).unwrap();
    assert_eq!(
        m.groups[0].runs,
        [w.join("a18_nc_01.mp4"), w.join("a18_nc_02.mkv")]
    );
    // runs.toml edited by hand while the console runs: not written over.
    let (take, _) = take_for(port, 1.0);
    assert_eq!(take, "a18_nc_03.mkv");
    let edited = format!(
        "{}# edited by hand\n",
        std::fs::read_to_string(&runs_toml).unwrap()
    );
    std::fs::write(&runs_toml, &edited).unwrap();
    let (code, e) = decide(port, "keep", &take);
    assert_eq!(code, 409);
    assert!(
        e.contains("runs.toml changed on disk since the console read it")
            && e.contains("restart the console to use the edited file"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&runs_toml).unwrap(), edited);
    drop(server);
    // Read-only: refused, left read-only and as it was.
    let (_server, port) = serve_replay(&runs_toml);
    let mut perm = std::fs::metadata(&runs_toml).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&runs_toml, perm).unwrap();
    let (code, e) = decide(port, "keep", &take);
    assert_eq!(code, 409);
    assert!(
        e.ends_with("runs.toml: the file is read-only: not replaced"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&runs_toml).unwrap(), edited);
    assert!(std::fs::metadata(&runs_toml)
        .unwrap()
        .permissions()
        .readonly());
}

#[test]
fn an_old_take_of_a_prefix_two_groups_share_is_not_kept_into_either() {
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let runs_toml = w.join("runs.toml");
    for r in ["r1.mp4", "r2.mp4"] {
        std::fs::write(w.join(r), b"a run").unwrap();
    }
    write_runs_toml(
        &runs_toml,
        "[[group]]\ntrajectory_angle_deg = 18.44\ncorrection = false\nruns = [\"r1.mp4\"]\n\n[[group]]\ntrajectory_angle_deg = 18.2\ncorrection = false\nruns = [\"r2.mp4\"]\n",
    );
    let before = std::fs::read(&runs_toml).unwrap();
    std::fs::write(w.join("a18_nc_01.mkv"), b"an old take").unwrap();
    let (_server, port) = serve_replay(&runs_toml);
    let s = wait_state(port, 10, |v| {
        v["groups"].as_array().is_some_and(|g| g.len() == 2)
    });
    assert_eq!(s["groups"][0]["prefix"], "a18_nc_1");
    assert_eq!(s["groups"][1]["prefix"], "a18_nc_2");
    let u = &s["undecided"][0][0];
    assert_eq!(u["name"], "a18_nc_01.mkv");
    assert!(u["group"].is_null(), "{u}");
    assert!(
        u["unkeepable"].as_str().unwrap().contains("a18_nc_<nn>"),
        "{u}"
    );
    let (code, e) = decide(port, "keep", "a18_nc_01.mkv");
    assert_eq!(code, 409);
    assert!(
        e.starts_with("a18_nc_01.mkv: not kept: several groups"),
        "{e}"
    );
    assert_eq!(std::fs::read(&runs_toml).unwrap(), before);
    assert_eq!(decide(port, "discard", "a18_nc_01.mkv").0, 200);
    assert!(w.join("discarded/a18_nc_01.mkv").is_file());
    let (code, r) = http(port, "POST", "/api/start", Some(r#"{"group": 2}"#));
    assert_eq!(code, 200, "{r}");
    assert_eq!(json_of(&r)["take"], "a18_nc_2_01.mkv");
    assert_eq!(http(port, "POST", "/api/stop", Some("{}")).0, 200);
    wait_state(port, 30, |v| v["recording"].is_null());
}

#[test]
fn every_error_is_a_json_line() {
    let work = tempfile::tempdir().unwrap();
    let (_server, port) = serve_replay(&work.path().join("runs.toml"));
    let long = "x".repeat(5000);
    let cases: [(&str, &str, Option<String>, u16); 5] = [
        ("GET", "/nope", None, 404),
        ("GET", "/api/keep", None, 405),
        ("POST", "/api/keep", Some("{bad".into()), 400),
        ("POST", "/api/keep", Some(r#"{"nam": 1}"#.into()), 422),
        (
            "POST",
            "/api/keep",
            Some(serde_json::json!({ "name": long }).to_string()),
            409,
        ),
    ];
    for (method, path, body, want) in cases {
        let (code, r) = http(port, method, path, body.as_deref());
        assert_eq!(code, want, "{method} {path}: {r}");
        let e = json_of(&r)["error"].as_str().unwrap_or("").to_string();
        assert!(!e.is_empty() && e.len() < 300, "{method} {path}: {r}");
    }
    // Over the length limit (2 MB).
    let body = serde_json::json!({ "name": "y".repeat(3 << 20) }).to_string();
    let (code, r) = http(port, "POST", "/api/keep", Some(&body));
    assert_eq!(code, 413, "{}", &r[..r.len().min(300)]);
    assert!(
        json_of(&r)["error"]
            .as_str()
            .unwrap()
            .contains("length limit"),
        "{r}"
    );
}
