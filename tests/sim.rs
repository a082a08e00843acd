//! The simulated stand itself: rendered points land where the camera model projects them,
//! and the same seed gives the same bytes.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod stand;
}
use common::cli::omnitrack;
use common::drive::Drive;
use common::figure::figure;
use common::render::{renderer, Scene};
use nalgebra::{Point3, Vector3};
use omnitrack::model::targets::board::Board;
use omnitrack::sim::dataset::{simulate, SimConfig};
use omnitrack::sim::render::{
    render_still, rot_x, rot_y, PlanarObject, Pose, RayMap, Sensor, StillOptions,
};
use omnitrack::sim::stand::StandConfig;
use omnitrack::stats::compare::TrajectoryErrors;
use std::path::Path;
use std::sync::Arc;

/// A plain checkerboard of `n` x `n` squares of `sq` metres, origin at its top-left.
struct Checker {
    n: i32,
    sq: f64,
}

impl omnitrack::sim::render::Surface for Checker {
    fn shade(&self, u: f64, v: f64) -> Option<f32> {
        let (i, j) = ((u / self.sq).floor() as i32, (v / self.sq).floor() as i32);
        if i < -1 || j < -1 || i > self.n || j > self.n {
            return None;
        }
        let inside = i >= 0 && j >= 0 && i < self.n && j < self.n;
        Some(if inside && (i + j) % 2 == 0 {
            0.04
        } else {
            0.92
        })
    }
}

#[test]
fn rendered_corners_are_where_the_camera_projects_them() {
    use opencv::core::{Point2f, Size, TermCriteria, Vector};
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let checker = Checker { n: 8, sq: 0.05 };
    let mut errs = Vec::new();
    // Boards over the image, including its distorted edges, tilted; a sharp render: a
    // well-focused lens (Gaussian PSF of 0.7 px), no noise, 8 x 8 supersampling where an
    // edge crosses a pixel. OpenCV's cornerSubPix, started half a pixel off, must find the
    // projected corners.
    for (k, (x, y, tilt)) in [
        (-0.45, -0.25, 10.0),
        (0.35, 0.18, -15.0),
        (0.0, 0.0, 5.0),
        (-0.3, 0.25, 20.0),
        (0.5, -0.28, -10.0),
    ]
    .iter()
    .enumerate()
    {
        let r = rot_x(*tilt) * rot_y(0.5 * tilt);
        let pose = Pose::from_parts(
            (Vector3::new(*x, *y, 1.3) - r * Vector3::new(0.2, 0.2, 0.0)).into(),
            r,
        );
        let objects = vec![PlanarObject {
            pose: Pose::identity(),
            surface: Arc::new(Checker {
                n: checker.n,
                sq: checker.sq,
            }),
        }];
        let opts = StillOptions {
            samples: 8,
            sensor: Sensor {
                blur_sigma_px: 0.7,
                ..Sensor::ideal()
            },
            background: 0.3,
            seed: k as u64,
        };
        let img = render_still(&cam, &map, &objects, &pose, &opts).unwrap();
        let mut truth = Vec::new();
        let mut pts = Vector::<Point2f>::new();
        for j in 1..checker.n {
            for i in 1..checker.n {
                let (u, v) = cam.project_camera_point(
                    &(pose * Point3::new(i as f64 * checker.sq, j as f64 * checker.sq, 0.0)).coords,
                );
                truth.push((u, v));
                pts.push(Point2f::new((u + 0.4) as f32, (v - 0.3) as f32));
            }
        }
        let crit = TermCriteria::new(3, 100, 1e-4).unwrap();
        opencv::imgproc::corner_sub_pix(&img, &mut pts, Size::new(12, 12), Size::new(-1, -1), crit)
            .unwrap();
        for (p, t) in pts.iter().zip(&truth) {
            errs.push((p.x as f64 - t.0, p.y as f64 - t.1));
        }
    }
    let n = errs.len() as f64;
    let rms = (errs.iter().map(|e| e.0 * e.0 + e.1 * e.1).sum::<f64>() / n).sqrt();
    let bias = (
        errs.iter().map(|e| e.0).sum::<f64>() / n,
        errs.iter().map(|e| e.1).sum::<f64>() / n,
    );
    figure(
        "simulator",
        "rendered corners against the camera's projection (cornerSubPix)",
        "sharp render",
        &format!(
            "{} corners: RMS {rms:.4} px, mean ({:.4}, {:.4}) px",
            errs.len(),
            bias.0,
            bias.1
        ),
    );
    assert!(
        rms < 0.05,
        "rendered corners are {rms} px RMS from their projections"
    );
    assert!(bias.0.abs() < 0.01 && bias.1.abs() < 0.01, "bias {bias:?}");
}

#[test]
fn charuco_corners_of_a_rendered_board_are_within_a_tenth_of_a_pixel() {
    // The calibration's own detector on the calibration board (its refinement window is
    // limited by the markers inside the white squares).
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let mut se = 0.0;
    let mut n = 0;
    for (k, p) in stand
        .calibration_poses(board.spec.size_m(), 6, 3)
        .iter()
        .enumerate()
    {
        let img =
            omnitrack::sim::stand::render_board_view(&stand, &map, &board.layout, p, k as u64)
                .unwrap();
        let view = omnitrack::calib::detect_view(&board, &img, "v").unwrap();
        for (id, c) in view.ids.iter().zip(&view.corners_px) {
            let (bx, by) = board.spec.corner_m(*id as usize);
            let (u, v) = cam.project_camera_point(&(p * Point3::new(bx, by, 0.0)).coords);
            se += (c.0 as f64 - u).powi(2) + (c.1 as f64 - v).powi(2);
            n += 1;
        }
    }
    let rms = (se / n as f64).sqrt();
    figure(
        "simulator",
        "ChArUco corners of a rendered board (omnitrack's detection)",
        "with sensor noise",
        &format!("{n} corners: RMS {rms:.4} px"),
    );
    assert!(n > 100 && rms < 0.1);
}

#[test]
fn same_seed_same_bytes() {
    let stand = StandConfig::default().at_resolution(640, 360);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let opts = |seed| StillOptions {
        samples: 4,
        sensor: stand.sensor,
        background: 0.3,
        seed,
    };
    let a = render_still(
        &cam,
        &map,
        &[stand.floor()],
        &stand.floor_to_camera(),
        &opts(3),
    )
    .unwrap();
    let b = render_still(
        &cam,
        &map,
        &[stand.floor()],
        &stand.floor_to_camera(),
        &opts(3),
    )
    .unwrap();
    let c = render_still(
        &cam,
        &map,
        &[stand.floor()],
        &stand.floor_to_camera(),
        &opts(4),
    )
    .unwrap();
    use opencv::prelude::*;
    assert_eq!(a.data_bytes().unwrap(), b.data_bytes().unwrap());
    assert_ne!(a.data_bytes().unwrap(), c.data_bytes().unwrap());

    // A whole (tiny) dataset, twice: every file identical, videos included.
    let cfg = SimConfig {
        resolution: (480, 270),
        fps: 4.0,
        runs_per_group: 1,
        calib_views: 2,
        sheet_placements: 1,
        trajectory_angles_deg: vec![90.0],
        ..SimConfig::default()
    };
    let d1 = tempfile::tempdir().unwrap();
    let d2 = tempfile::tempdir().unwrap();
    simulate(&omnitrack::io::OutputSet::at_once(), &cfg, d1.path(), false).unwrap();
    simulate(&omnitrack::io::OutputSet::at_once(), &cfg, d2.path(), false).unwrap();
    let mut files = Vec::new();
    collect(d1.path(), d1.path(), &mut files);
    assert!(files.iter().any(|f| f.ends_with(".mp4")) && files.iter().any(|f| f.ends_with(".csv")));
    for f in &files {
        let (x, y) = (
            std::fs::read(d1.path().join(f)).unwrap(),
            std::fs::read(d2.path().join(f)).unwrap(),
        );
        if f.ends_with("runs.toml") {
            // Manifests name their own folder.
            continue;
        }
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
    let mut cfg2 = cfg.clone();
    cfg2.seed = 2;
    let d3 = tempfile::tempdir().unwrap();
    simulate(
        &omnitrack::io::OutputSet::at_once(),
        &cfg2,
        d3.path(),
        false,
    )
    .unwrap();
    let f = "truth/runs/a90_nc_01.csv";
    assert_ne!(
        std::fs::read(d1.path().join(f)).unwrap(),
        std::fs::read(d3.path().join(f)).unwrap()
    );
}

fn collect(root: &Path, dir: &Path, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            collect(root, &p, out);
        } else {
            out.push(p.strip_prefix(root).unwrap().to_string_lossy().into_owned());
        }
    }
}

/// Packet time stamps of a video's first video stream (ms), as ffprobe reads them.
fn ffprobe_stamps_ms(video: &Path) -> Vec<i64> {
    let out = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-show_entries"])
        .args(["packet=pts_time", "-of", "csv=p=0"])
        .arg(video)
        .output()
        .unwrap();
    assert!(out.status.success(), "ffprobe failed");
    let mut ms: Vec<i64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| (l.trim().parse::<f64>().unwrap() * 1000.0).round() as i64)
        .collect();
    ms.sort_unstable();
    ms
}

#[test]
fn a_4k_uvc_frame_is_about_a_megabyte_of_mjpeg_and_keeps_its_stamp() {
    use omnitrack::sim::isp::Isp;
    use omnitrack::sim::uvc::MkvWriter;
    let cfg = SimConfig::default().with_camera_preset("uvc").unwrap();
    let stand = cfg.stand();
    let cam = stand.camera();
    let (w, h) = (cam.width as usize, cam.height as usize);
    let map = Arc::new(RayMap::new(&stand.camera()).unwrap());
    let mut renderer = renderer(&stand, &Scene::of(&stand), map);
    let mut isp = Isp::new(
        cfg.camera.isp.as_ref().unwrap(),
        &stand.sensor,
        w,
        h,
        renderer.gain(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("run.mkv");
    let set = omnitrack::io::OutputSet::at_once();
    let mut mkv = MkvWriter::create(
        &set,
        &video,
        (w, h),
        30.0,
        cfg.camera.jpeg_quality,
        false,
        None,
    )
    .unwrap();
    let poses = Drive {
        from: (1.0, 1.1),
        velocity_m_s: (0.25, 0.05),
        phi0_deg: 20.0,
        yaw_rate_deg_s: 10.0,
        frames: 12,
    }
    .poses();
    // A drop after the second frame: 0, 34, (67 dropped), 101, 132 ms.
    let stamps = [0i64, 34, 101, 132];
    let (mut t_render, mut t_isp, mut t_jpeg, mut bytes) = (0.0, 0.0, 0.0, 0usize);
    for (k, &ms) in stamps.iter().enumerate() {
        let stamp = ms as f64 / 1000.0;
        let t0 = std::time::Instant::now();
        renderer.render_at(&poses, stamp, &[]).unwrap();
        let t1 = std::time::Instant::now();
        let bgr = isp.process(renderer.blurred(), stamp, k as u64).unwrap();
        let t2 = std::time::Instant::now();
        bytes += mkv.write_frame(bgr, ms).unwrap();
        let t3 = std::time::Instant::now();
        if k > 0 {
            t_render += (t1 - t0).as_secs_f64();
            t_isp += (t2 - t1).as_secs_f64();
            t_jpeg += (t3 - t2).as_secs_f64();
        }
    }
    mkv.finish().unwrap();
    let n = (stamps.len() - 1) as f64;
    let mean_mb = bytes as f64 / stamps.len() as f64 / 1e6;
    figure(
        "simulator",
        "4K UVC frame (MJPEG 4:2:2, colour chain, rolling shutter)",
        &format!("quality {}", cfg.camera.jpeg_quality),
        &format!(
            "{mean_mb:.3} MB/frame; render {:.0} ms, ISP {:.0} ms, JPEG+mux {:.0} ms",
            1e3 * t_render / n,
            1e3 * t_isp / n,
            1e3 * t_jpeg / n
        ),
    );
    assert!((0.7..1.5).contains(&mean_mb), "{mean_mb} MB per frame");
    // The stamps read back are the ones written, the dropped frame a gap.
    assert_eq!(ffprobe_stamps_ms(&video), stamps);
}

/// The stamps (ms) and marker read-out times of a recording's frames.csv.
fn read_frames_csv(path: &Path) -> (Vec<i64>, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,capture,stamp_s,marker_time_s"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let stamp: f64 = f[2].parse().unwrap();
            (
                (stamp * 1000.0).round() as i64,
                f[3].parse::<f64>().unwrap(),
            )
        })
        .unzip()
}

/// Simulates a tiny dataset with `args` (after `simulate --out DIR --config sim.toml`)
/// and, for every run video, checks the stamps ffprobe reads against the truth's and that
/// `omnitrack track` reports the true dropped frames and time gaps; returns the total of
/// dropped frames and of frames stored and measured, and the P and phi RMS (mm, deg).
fn simulate_and_track(sim_toml: &str, args: &[&str]) -> ([usize; 3], f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("in.toml"), sim_toml).unwrap();
    let out = d.join("sim");
    let (o, i) = (out.to_str().unwrap(), d.join("in.toml"));
    let mut all = vec!["simulate", "--out", o, "--config", i.to_str().unwrap()];
    all.extend_from_slice(args);
    let (code, _, err) = omnitrack(&all);
    assert_eq!(code, 0, "{err}");
    let (mut totals, mut errors) = ([0usize; 3], TrajectoryErrors::default());
    for e in std::fs::read_dir(out.join("runs")).unwrap() {
        let video = e.unwrap().path();
        assert_eq!(video.extension().unwrap(), "mkv");
        let stem = video.file_stem().unwrap().to_string_lossy().to_string();
        let truth = out.join("truth/runs");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(truth.join(format!("{stem}.json"))).unwrap())
                .unwrap();
        let (stamps, _) = read_frames_csv(&truth.join(format!("{stem}.frames.csv")));
        assert_eq!(ffprobe_stamps_ms(&video), stamps, "{stem}");
        assert_eq!(stamps[0], 0);
        let (csv, report) = (
            d.join(format!("{stem}.csv")),
            d.join(format!("{stem}.json")),
        );
        let (code, _, err) = omnitrack(&[
            "track",
            "--camera",
            out.join("truth/camera.yaml").to_str().unwrap(),
            "--ground",
            out.join("truth/ground.yaml").to_str().unwrap(),
            "--robot",
            out.join("robot.toml").to_str().unwrap(),
            "--out",
            csv.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            video.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        assert_eq!(r["time_source"], "stream");
        assert_eq!(r["frames"], json["frames"], "{stem}");
        assert_eq!(r["dropped_frames"], json["dropped_frames"], "{stem}");
        let gaps = |v: &serde_json::Value| -> Vec<f64> {
            let a = v
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|g| g.as_array().unwrap().clone());
            a.map(|x| x.as_f64().unwrap()).collect()
        };
        let (tg, rg) = (gaps(&json["time_gaps"]), gaps(&r["time_gaps"]));
        assert_eq!(tg.len(), rg.len(), "{stem}: time gaps {rg:?}, truth {tg:?}");
        assert!(
            tg.iter().zip(&rg).all(|(a, b)| (a - b).abs() < 1e-9),
            "{rg:?} vs {tg:?}"
        );
        let measured = omnitrack::model::trajectory::read_run_csv(&csv).unwrap();
        let truth_rows =
            omnitrack::model::trajectory::read_run_csv(&truth.join(format!("{stem}.csv"))).unwrap();
        for s in &measured {
            let t = &truth_rows[s.frame as usize];
            // truth/camera.yaml carries the read-out time, so the tracker dates each
            // pose at the marker's read-out, as the truth does (the stamp plus up to
            // 30 ms).
            let dt = s.time_s - t.time_s;
            assert!(
                dt.abs() < 5e-4,
                "{stem} frame {}: time_s off by {dt} s",
                s.frame
            );
        }
        errors.add_by_frame_number(&measured, &truth_rows);
        totals[0] += json["dropped_frames"].as_u64().unwrap() as usize;
        totals[1] += stamps.len();
        totals[2] += measured.len();
    }
    let rms = (errors.position_rms_mm(), errors.heading_rms_deg());
    (totals, rms.0.unwrap_or(0.0), rms.1.unwrap_or(0.0))
}

const TINY_SIM: &str = "resolution = [1280, 720]\nfps = 10.0\nruns_per_group = 1\n\
    calib_views = 0\nsheet_placements = 0\ntrajectory_angles_deg = [90.0]\n\
    cruise_speed_mm_s = 280.0\nseed = 3\n";

#[test]
fn simulate_camera_uvc_records_mkv_whose_drops_track_reports_as_the_truth_says() {
    let (n, p_rms, phi_rms) = simulate_and_track(TINY_SIM, &["--camera", "uvc"]);
    figure(
        "simulator",
        "UVC preset at 1280x720, 10 fps, 30 ms read-out (camera.yaml): tracked vs truth",
        &format!("{} frames stored, {} dropped", n[1], n[0]),
        &format!(
            "{} measured, P RMS {p_rms:.2} mm, phi RMS {phi_rms:.3} deg",
            n[2]
        ),
    );
    assert!(n[0] >= 1, "no dropped frame to check");
    // Measured: 0.11 mm, 0.085 deg (0.086 deg with the smear bent at the frames' times).
    assert_tracked(n, (p_rms, phi_rms), (0.25, 0.2));
}

/// At least 90 % of the `n[1]` stored frames measured (`n[2]`), and the RMS errors
/// (mm, deg) within `bounds`.
fn assert_tracked(n: [usize; 3], (p_rms, phi_rms): (f64, f64), bounds: (f64, f64)) {
    assert!(
        n[2] as f64 >= 0.9 * n[1] as f64,
        "{} of {} measured",
        n[2],
        n[1]
    );
    assert!(
        p_rms < bounds.0 && phi_rms < bounds.1,
        "P RMS {p_rms} mm, phi RMS {phi_rms} deg"
    );
}

#[test]
fn h264_from_the_same_frames_keeps_the_stamps_and_the_drops() {
    let toml = format!(
        "{TINY_SIM}[camera]\nrecording = \"mkv-h264\"\njitter_ms = 3.0\ndrop_rate = 0.05\n\
         drop_burst_mean = 2.0\n[camera.isp]\n[stand.sensor]\nreadout_s = 0.03\n"
    );
    let (n, p_rms, phi_rms) = simulate_and_track(&toml.replace("1280, 720", "960, 540"), &[]);
    eprintln!("H.264: {n:?}, P RMS {p_rms:.2} mm, phi RMS {phi_rms:.3} deg");
    assert!(n[0] >= 3, "{} dropped", n[0]);
    // Measured: 0.32 mm, 0.23 deg (960 x 540, x264 CRF 18; 0.33 mm, 0.24 deg with the
    // smear bent at the frames' times).
    assert_tracked(n, (p_rms, phi_rms), (0.7, 0.5));
}

#[test]
fn uvc_recordings_are_reproducible_from_the_seed() {
    let cfg = SimConfig {
        resolution: (480, 270),
        fps: 4.0,
        runs_per_group: 1,
        calib_views: 1,
        sheet_placements: 1,
        trajectory_angles_deg: vec![90.0],
        ..SimConfig::default()
    }
    .with_camera_preset("uvc")
    .unwrap();
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    simulate(&omnitrack::io::OutputSet::at_once(), &cfg, d1.path(), false).unwrap();
    simulate(&omnitrack::io::OutputSet::at_once(), &cfg, d2.path(), false).unwrap();
    let mut files = Vec::new();
    collect(d1.path(), d1.path(), &mut files);
    assert!(files.iter().any(|f| f.ends_with(".mkv")));
    assert!(files.iter().any(|f| f.ends_with(".frames.csv")));
    for f in files.iter().filter(|f| !f.ends_with("runs.toml")) {
        let (x, y) = (
            std::fs::read(d1.path().join(f)).unwrap(),
            std::fs::read(d2.path().join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
}

/// A 1.5 m/s run along floor x (STEP5 ramps of 1 s: up to 2.8 m/s^2) at 1280 x 720 and
/// 10 fps with the shutter open 30 ms, tracked with the true camera: the tracked x of P
/// minus the truth's (mm) at the frames where the robot speeds up or brakes by more than
/// 50 mm/s from one frame to the next, with that change of speed (mm/s).
/// The accelerating run's tracked x - truth (mm) and the speed change (mm/s) of each
/// frame that speeds up or brakes, phi's error over its sigma on every measured frame,
/// and `track`'s stderr.
fn accelerating_run_errors() -> (Vec<(f64, f64)>, Vec<f64>, String) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim_toml = "resolution = [1280, 720]\nfps = 10.0\nruns_per_group = 1\n\
        calib_views = 0\nsheet_placements = 0\nplane_images = 0\n\
        trajectory_angles_deg = [90.0]\ncruise_speed_mm_s = 1500.0\nseed = 3\n\
        [stand.sensor]\nexposure_s = 0.03\n[vehicle]\ntrack_speed_limit_mm_s = 3000.0\n";
    std::fs::write(d.join("in.toml"), sim_toml).unwrap();
    let out = d.join("sim");
    let config = d.join("in.toml");
    let (o, c) = (out.to_str().unwrap(), config.to_str().unwrap());
    let (code, _, err) = omnitrack(&["simulate", "--out", o, "--config", c]);
    assert_eq!(code, 0, "{err}");
    let video = out.join("runs/a90_nc_01.mp4");
    let csv = d.join("a90_nc_01.csv");
    let path = |p: &str| out.join(p).to_str().unwrap().to_string();
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        &path("truth/camera.yaml"),
        "--ground",
        &path("truth/ground.yaml"),
        "--robot",
        &path("robot.toml"),
        "--out",
        csv.to_str().unwrap(),
        video.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let track_err = err;
    let measured = omnitrack::model::trajectory::read_run_csv(&csv).unwrap();
    let truth =
        omnitrack::model::trajectory::read_run_csv(&out.join("truth/runs/a90_nc_01.csv")).unwrap();
    let phi_z: Vec<f64> = measured
        .iter()
        .map(|s| (s.phi_deg - truth[s.frame as usize].phi_deg) / s.sigma_phi_deg.unwrap())
        .collect();
    let speed = |a: usize, b: usize| {
        (truth[b].x_p - truth[a].x_p) / (truth[b].time_s - truth[a].time_s) * 1000.0
    };
    let errors = measured
        .iter()
        .map(|s| s.frame as usize)
        .filter(|&k| k > 0 && k + 1 < truth.len())
        .map(|k| (k, speed(k, k + 1) - speed(k - 1, k)))
        .filter(|&(_, dv)| dv.abs() > 50.0)
        .map(|(k, dv)| {
            let s = measured.iter().find(|s| s.frame as usize == k).unwrap();
            (1000.0 * (s.x_p - truth[k].x_p), dv)
        })
        .collect();
    (errors, phi_z, track_err)
}

#[test]
fn an_accelerating_robot_is_tracked_at_its_pose_at_the_frames_time() {
    let (errors, phi_z, track_err) = accelerating_run_errors();
    assert!(errors.len() >= 8, "{} accelerating frames", errors.len());
    let n = errors.len() as f64;
    let rms = (errors.iter().map(|e| e.0 * e.0).sum::<f64>() / n).sqrt();
    let worst = errors.iter().fold(0f64, |w, e| w.max(e.0.abs()));
    // A smear bent at the frame's time would lie (dv / 1000) * 30 ms / 4 off (mm): the
    // slope of the errors on that, 1 for such a smear, 0 for one along the path.
    let bent: Vec<f64> = errors.iter().map(|e| e.1 * 0.030 / 4.0).collect();
    let slope = errors.iter().zip(&bent).map(|(e, b)| e.0 * b).sum::<f64>()
        / bent.iter().map(|b| b * b).sum::<f64>();
    figure(
        "simulator",
        "1.5 m/s run, 30 ms exposure, 1280x720, 10 fps: tracked x - truth while accelerating",
        &format!("{} frames accelerating or braking", errors.len()),
        &format!(
            "RMS {rms:.3} mm, worst {worst:.3} mm, slope on the bent smear's offset {slope:.2}"
        ),
    );
    // Measured: RMS 0.104 mm, worst 0.156 mm, slope 0.06 (the path's own time-average
    // over 30 ms, a T^2 / 24, is 0.05 of the bent smear's offset here); with the smear
    // bent at the frame's time (before): RMS 1.70 mm, worst 2.46 mm, slope 1.11.
    assert!(
        rms < 0.25 && slope.abs() < 0.2,
        "RMS {rms} mm, slope {slope}: {errors:?}"
    );
    // The marker's cells are under 7.5 px here, too small for the edge fit's blur check:
    // the frames smeared more than a cell are found by their fit instead, left out of the
    // run's noise and their sigmas scaled up. Measured: phi error / sigma RMS 1.16, worst
    // 4.2 (without the scaling also RMS 1.16, the worst frame 4.3; at 960x540 the
    // scaling took such runs from 1.32-1.56 to 0.70-0.88, docs/conventions.md).
    let z_rms = (phi_z.iter().map(|z| z * z).sum::<f64>() / phi_z.len() as f64).sqrt();
    let z_worst = phi_z.iter().fold(0f64, |w, z| w.max(z.abs()));
    figure(
        "simulator",
        "1.5 m/s run, 30 ms exposure, 1280x720, 10 fps: phi error / its sigma, every frame",
        &format!("{} frames, the true camera and floor frame", phi_z.len()),
        &format!("RMS {z_rms:.2}, worst {z_worst:.1}"),
    );
    assert!(z_rms < 2.3 && z_worst < 8.0, "{phi_z:?}");
    assert!(
        track_err.contains("fit the marker's square worse than the run's corner noise explains"),
        "{track_err}"
    );
}
