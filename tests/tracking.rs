//! Tracking against the simulated stand's ground truth: accuracy at 4K, the comparison
//! with solvePnP, gaps instead of wrong poses, and bad input.

mod common {
    pub mod cli;
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod ride;
    pub mod stand;
    pub mod truth;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::drive::Drive;
use common::figure::figure;
use common::render::Scene;
use common::ride::ride;
use common::stand::robot;
use common::truth::errors_against;
use common::truth_files::write_truth;
use common::video::render_video;
use omnitrack::detect::{DetectorOptions, MarkerDetector};
use omnitrack::model::targets::dictionary::dictionary_by_name;
use omnitrack::model::trajectory::wrap_deg;
use omnitrack::sim::render::{render_still, rot_z, PlanarObject, Pose, RayMap, StillOptions};
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::surfaces::MarkerSurface;
use omnitrack::sim::vehicle::TruePose;
use omnitrack::track::plane::{planar_marker_pose, pnp_marker_pose, PlaneProjector};
use omnitrack::track::{track, FrameSource, TrackOptions};
use std::path::Path;
use std::sync::Arc;

#[test]
fn tracks_a_4k_run_to_hundredths_of_a_millimetre_and_a_degree() {
    let stand = StandConfig::default();
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("run.mp4");
    let truth = ride(5, 30);
    render_video(&stand, &Scene::of(&stand), &truth, &|_, _| vec![], &video);
    let (samples, report) = track(
        &FrameSource::Video(video),
        &stand.true_stand(&robot()),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(report.frames, 30);
    assert_eq!(report.measured, 30, "gaps: {:?}", report.gaps);
    let e = errors_against(&samples, &truth);
    let (pos_rms_mm, phi_rms_deg) = (e.position_rms_mm().unwrap(), e.heading_rms_deg().unwrap());
    let worst_mm = e.position_max_mm().unwrap();
    figure(
        "accuracy",
        "P and phi, tracking a run (image-processing floor)",
        "4K, true camera and floor frame, 30 frames",
        &format!("P {pos_rms_mm:.3} mm RMS (worst {worst_mm:.3} mm), phi {phi_rms_deg:.4} deg RMS"),
    );
    // Regression guards at about 2x today's figures (0.014 mm, worst 0.032 mm, 0.0126 deg).
    assert!(
        pos_rms_mm < 0.03 && phi_rms_deg < 0.025,
        "{pos_rms_mm} mm, {phi_rms_deg} deg"
    );
    assert!(worst_mm < 0.07, "worst position error {worst_mm} mm");
}

#[test]
fn motion_blur_is_measured_at_mid_exposure_or_not_at_all() {
    // The shutter open for the whole frame time at 30 fps, the worst case: at the paper's
    // 0.25 m/s the marker smears over 8 mm (9 px at 4K, under half a marker cell), at
    // 0.5 m/s over 17 mm, at 1 m/s over 33 mm (37 px, nearly two cells).
    let mut stand = StandConfig::default();
    stand.sensor.exposure_s = 1.0 / 30.0;
    let dir = tempfile::tempdir().unwrap();
    let frames = 8;
    // (speed, frames that must be measured, P RMS bound mm, worst P bound mm, phi RMS bound
    // deg): about 2x today's figures (0.25 m/s: 0.032 / 0.061 mm, 0.017 deg; 0.5 m/s:
    // 0.063 / 0.096 mm, 0.050 deg).
    for (speed_m_s, min_measured, pos_max, worst_max, phi_max) in [
        (0.25, frames, 0.06, 0.12, 0.04),
        (0.5, frames, 0.13, 0.2, 0.1),
        // At 1 m/s the marker's edges are refused in nearly every frame (untrusted, not
        // lost); the one of 8 that passes the edge checks today must still be right
        // (0.121 mm, 0.082 deg).
        (1.0, 1, 0.25, 0.25, 0.17),
    ] {
        let truth = Drive {
            from: (1.0, 1.1),
            velocity_m_s: (speed_m_s, 0.2 * speed_m_s),
            phi0_deg: 20.0,
            yaw_rate_deg_s: 30.0,
            frames,
        }
        .poses();
        let video = dir.path().join(format!("blur_{speed_m_s}.mp4"));
        render_video(&stand, &Scene::of(&stand), &truth, &|_, _| vec![], &video);
        let res = track(
            &FrameSource::Video(video),
            &stand.true_stand(&robot()),
            &TrackOptions::default(),
        );
        let (samples, report) = res.unwrap_or_else(|e| panic!("{speed_m_s} m/s: {e:#}"));
        // Every frame is measured or its marker refused as untrusted: none lost unseen.
        assert_eq!(
            report.measured + report.untrusted_frames,
            frames,
            "{speed_m_s} m/s: {report:?}"
        );
        let e = errors_against(&samples, &truth);
        let (pos_mm, phi_deg) = (e.position_rms_mm().unwrap(), e.heading_rms_deg().unwrap());
        let worst_mm = e.position_max_mm().unwrap();
        figure(
            "accuracy",
            "P and phi with motion blur, shutter open the whole frame (1/30 s)",
            &format!("4K, {speed_m_s} m/s"),
            &format!(
                "{}/{} frames, P {pos_mm:.3} mm RMS (worst {worst_mm:.3}), phi {phi_deg:.4} deg RMS",
                report.measured, report.frames
            ),
        );
        assert!(report.measured >= min_measured, "gaps: {:?}", report.gaps);
        // What is measured is right: the mid-exposure pose.
        assert!(
            pos_mm < pos_max && phi_deg < phi_max,
            "{pos_mm} mm, {phi_deg} deg"
        );
        assert!(worst_mm < worst_max, "worst {worst_mm} mm");
    }
}

#[test]
fn plane_constrained_fit_beats_solvepnp() {
    // The same detected corners, two estimators, against the truth.
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let ground = stand.true_floor_frame();
    let map = Arc::new(RayMap::new(&cam).unwrap());
    let robot = robot();
    let dict = dictionary_by_name(&robot.dictionary).unwrap();
    let bits = omnitrack::model::targets::dictionary::marker_bits(&dict, robot.marker_id).unwrap();
    let mut det = MarkerDetector::new(&dict, DetectorOptions::default()).unwrap();
    det.set_camera(&cam).unwrap();
    let mut proj = PlaneProjector::new(&cam, &ground).unwrap();
    let mut buf = Vec::new();
    let (mut plane_pos, mut plane_yaw, mut pnp_pos, mut pnp_yaw, mut pnp_tilt) =
        (0.0, 0.0, 0.0, 0.0, 0.0f64);
    let n = 12;
    for k in 0..n {
        let (x, y, yaw) = (
            0.4 + 0.2 * k as f64,
            0.5 + 0.12 * k as f64,
            -40.0 + 13.0 * k as f64,
        );
        let plate = PlanarObject {
            pose: Pose::from_parts(
                nalgebra::Vector3::new(x, y, robot.marker_height_m).into(),
                rot_z(yaw),
            ),
            surface: Arc::new(MarkerSurface::new(
                (-0.48, -0.525, 0.48, 0.525),
                0.18,
                0.03,
                vec![omnitrack::sim::surfaces::PlacedMarker {
                    centre_m: (0.0, 0.0),
                    size_m: robot.marker_size_m,
                    yaw_deg: 0.0,
                    bits: bits.clone(),
                }],
            )),
        };
        let opts = StillOptions {
            samples: 8,
            sensor: stand.sensor,
            background: 0.3,
            seed: k,
        };
        let img = render_still(
            &cam,
            &map,
            &[stand.floor(), plate],
            &stand.floor_to_camera(),
            &opts,
        )
        .unwrap();
        let m = *det
            .detect(&img, (0, 0))
            .unwrap()
            .iter()
            .find(|m| m.id == robot.marker_id)
            .unwrap();
        let a = planar_marker_pose(
            &mut proj,
            &m.corners_px,
            robot.marker_size_m,
            robot.marker_height_m,
            &mut buf,
        )
        .unwrap();
        let b = pnp_marker_pose(&cam, &ground, &m.corners_px, robot.marker_size_m).unwrap();
        plane_pos += (a.x_m - x).powi(2) + (a.y_m - y).powi(2);
        plane_yaw += wrap_deg(a.yaw_deg - yaw).powi(2);
        pnp_pos += (b.x_m - x).powi(2) + (b.y_m - y).powi(2);
        pnp_yaw += wrap_deg(b.yaw_deg - yaw).powi(2);
        pnp_tilt = pnp_tilt.max(b.tilt_deg);
    }
    let r = |s: f64| (s / n as f64).sqrt();
    figure(
        "accuracy",
        "plane-constrained pose vs solvePnP on the same corners",
        "1080p stills across the field",
        &format!(
            "plane-constrained {:.3} mm, {:.4} deg RMS; solvePnP IPPE_SQUARE {:.3} mm, {:.4} deg RMS, tilt up to {:.2} deg",
            r(plane_pos) * 1000.0,
            r(plane_yaw),
            r(pnp_pos) * 1000.0,
            r(pnp_yaw),
            pnp_tilt
        ),
    );
    // Regression guard at about 2x today's plane-constrained figures (0.034 mm, 0.019 deg).
    assert!(r(plane_pos) < 0.00007 && r(plane_yaw) < 0.04);
    assert!(
        r(plane_pos) < r(pnp_pos),
        "position: plane {} vs PnP {}",
        r(plane_pos),
        r(pnp_pos)
    );
    assert!(
        r(plane_yaw) < r(pnp_yaw),
        "yaw: plane {} vs PnP {}",
        r(plane_yaw),
        r(pnp_yaw)
    );
    assert!(r(plane_pos) < 0.001 && r(plane_yaw) < 0.05);
}

#[test]
fn hidden_or_leaving_marker_gives_gaps_not_wrong_poses() {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let robot = robot();
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("gaps.mp4");
    // Drive straight out of the image along floor +x, heading 0.
    let truth: Vec<omnitrack::sim::vehicle::TruePose> = (0..40)
        .map(|k| omnitrack::sim::vehicle::TruePose {
            time_s: k as f64 / 30.0,
            x_p: 2.9 + 0.04 * k as f64,
            y_p: 1.2,
            phi_deg: 3.0,
        })
        .collect();
    // Frames 5..10: a dark bar over the left part of the marker (as a cable or a hand).
    let occluded = 5..10;
    let h = robot.marker_height_m;
    render_video(
        &stand,
        &Scene::of(&stand),
        &truth,
        &|k, p| {
            if occluded.contains(&k) {
                vec![PlanarObject {
                    pose: Pose::from_parts(
                        nalgebra::Vector3::new(p.x_p - 0.05, p.y_p, h + 0.02).into(),
                        rot_z(0.0),
                    ),
                    surface: Arc::new(MarkerSurface::new(
                        (-0.03, -0.12, 0.03, 0.12),
                        0.05,
                        0.0,
                        vec![],
                    )),
                }]
            } else {
                vec![]
            }
        },
        &video,
    );
    let (samples, report) = track(
        &FrameSource::Video(video),
        &stand.true_stand(&robot),
        &TrackOptions::default(),
    )
    .unwrap();
    eprintln!(
        "measured {} of {}, gaps {:?}",
        report.measured, report.frames, report.gaps
    );
    let cam = stand.camera();
    let rr_corners = |p: &omnitrack::sim::vehicle::TruePose| {
        let (mx, my, myaw) = robot.marker_pose(p.x_p, p.y_p, p.phi_deg);
        omnitrack::model::targets::sheet::marker_corners(mx, my, robot.marker_size_m, myaw).map(
            |(x, y)| {
                cam.project_camera_point(
                    &(stand.floor_to_camera() * nalgebra::Point3::new(x, y, h)).coords,
                )
            },
        )
    };
    for s in &samples {
        let t = &truth[s.frame as usize];
        let e = (s.x_p - t.x_p).hypot(s.y_p - t.y_p);
        assert!(
            e < 0.003 && wrap_deg(s.phi_deg - t.phi_deg).abs() < 0.2,
            "frame {}: wrong pose ({e} m)",
            s.frame
        );
        assert!(
            !occluded.contains(&(s.frame as usize)),
            "frame {} measured through the occluder",
            s.frame
        );
        let inside = rr_corners(t)
            .iter()
            .all(|&(u, v)| u >= 0.0 && v >= 0.0 && u < cam.width as f64 && v < cam.height as f64);
        assert!(
            inside,
            "frame {} measured with the marker partly out of the image",
            s.frame
        );
    }
    assert!(
        samples.iter().any(|s| s.frame < 5) && samples.iter().any(|s| (10..20).contains(&s.frame))
    );
    assert!(
        report.gaps.iter().any(|g| g[0] <= 5 && g[1] >= 9),
        "occlusion gap missing: {:?}",
        report.gaps
    );
    assert_eq!(
        report.gaps.last().unwrap()[1],
        39,
        "the robot leaves the image: the last frames are a gap"
    );
}

#[test]
fn bad_input_is_named_and_nothing_is_half_written() {
    let stand = StandConfig::default().at_resolution(1280, 720);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cam, ground) = write_truth(&stand, d);
    let video = d.join("run.mp4");
    render_video(
        &stand,
        &Scene::of(&stand),
        &ride(9, 30),
        &|_, _| vec![],
        &video,
    );
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let out = d.join("run.csv");
    let args = |video: &Path, robot: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "track",
            "--camera",
            &s(&cam),
            "--ground",
            &s(&ground),
            "--robot",
            robot,
            "--out",
            &s(&out),
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
        a.extend(extra.iter().map(|x| x.to_string()));
        a.push(s(video));
        a
    };
    let run = |a: Vec<String>| omnitrack(&a.iter().map(|x| x.as_str()).collect::<Vec<_>>());

    // A good run.
    let (code, stdout, stderr) = run(args(
        &video,
        "data/robot.toml",
        &["--report", &s(&d.join("run.json"))],
    ));
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("30 of 30 frames measured"), "{stdout}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 31);

    // A marker id never seen.
    let r9 = d.join("robot9.toml");
    std::fs::write(
        &r9,
        std::fs::read_to_string("data/robot.toml")
            .unwrap()
            .replace("marker_id = 7", "marker_id = 9"),
    )
    .unwrap();
    let (code, _, stderr) = run(args(&video, &s(&r9), &[]));
    assert_eq!(code, 2);
    assert!(
        stderr.contains("marker 9 not found in any of 30 frames; ids seen: [7]"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().lines().count(),
        31,
        "the old output must survive"
    );

    // A truncated video: the readable frames are tracked, the cut is reported; --strict fails.
    let bytes = std::fs::read(&video).unwrap();
    let cut = d.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    std::fs::remove_file(&out).unwrap();
    let (code, stdout, stderr) = run(args(&cut, "data/robot.toml", &[]));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("truncated") || stderr.contains("stopped"),
        "{stderr}"
    );
    let n = std::fs::read_to_string(&out).unwrap().lines().count() - 1;
    assert!(n > 5 && n < 30, "{n} rows from a cut video; {stdout}");
    std::fs::remove_file(&out).unwrap();
    let (code, _, stderr) = run(args(&cut, "data/robot.toml", &["--strict"]));
    assert_eq!(code, 2, "{stderr}");
    assert!(!out.exists(), "--strict failure must not leave an output");

    // Malformed files: one line naming the file and the field.
    let bad_cam = d.join("badcam.yaml");
    std::fs::write(
        &bad_cam,
        "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n",
    )
    .unwrap();
    let mut a = args(&video, "data/robot.toml", &[]);
    a[2] = s(&bad_cam);
    let (code, _, stderr) = run(a);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("badcam.yaml: missing field `camera_matrix`"),
        "{stderr}"
    );
    let bad_robot = d.join("badrobot.toml");
    std::fs::write(
        &bad_robot,
        std::fs::read_to_string("data/robot.toml")
            .unwrap()
            .replace("0.150", "\"big\""),
    )
    .unwrap();
    let (code, _, stderr) = run(args(&video, &s(&bad_robot), &[]));
    assert_eq!(code, 2);
    assert!(
        stderr.contains("badrobot.toml") && stderr.contains("marker_size_m"),
        "{stderr}"
    );
    let bad_ground = d.join("badground.yaml");
    std::fs::write(&bad_ground, "%YAML:1.0\n---\nR_floor_to_camera: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 2. ]\n").unwrap();
    let mut a = args(&video, "data/robot.toml", &[]);
    a[4] = s(&bad_ground);
    let (code, _, stderr) = run(a);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("badground.yaml: field `R_floor_to_camera` is not a rotation matrix"),
        "{stderr}"
    );
}

#[test]
fn the_binary_reports_frames_blurred_past_measurement() {
    // 1080p, shutter open the whole frame: four frames standing, then 1 m/s (18 px smear,
    // nearly two border cells): the moving frames are gaps, counted and warned about.
    let mut stand = StandConfig::default().at_resolution(1920, 1080);
    stand.sensor.exposure_s = 1.0 / 30.0;
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("blur.mp4");
    let truth: Vec<TruePose> = (0..10)
        .map(|k| TruePose {
            time_s: k as f64 / 30.0,
            x_p: 1.0 + (k.max(4) - 4) as f64 / 30.0,
            y_p: 1.1,
            phi_deg: 20.0,
        })
        .collect();
    render_video(&stand, &Scene::of(&stand), &truth, &|_, _| vec![], &video);
    let (cam, ground) = write_truth(&stand, dir.path());
    let (csv, json) = (dir.path().join("run.csv"), dir.path().join("run.json"));
    let (code, _, err) = omnitrack(&[
        "track",
        "--camera",
        cam.to_str().unwrap(),
        "--ground",
        ground.to_str().unwrap(),
        "--robot",
        "data/robot.toml",
        "--out",
        csv.to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
        video.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("the marker was seen but not measured"),
        "{err}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let untrusted = report["untrusted_frames"].as_u64().unwrap();
    let measured = report["measured"].as_u64().unwrap();
    eprintln!(
        "blurred run at 1080p: {measured} measured, {untrusted} untrusted, gaps {}",
        report["gaps"]
    );
    // The standing frames are measured (frame 3 opens its shutter still and closes it
    // moving); the frames at 1 m/s are not, and nothing else is lost.
    assert!((3..=4).contains(&measured), "{report}");
    assert_eq!(measured + untrusted, 10, "{report}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    for line in rows.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let t = &truth[f[0] as usize];
        let e_mm = 1000.0 * (f[2] - t.x_p).hypot(f[3] - t.y_p);
        assert!(e_mm < 2.0, "frame {}: {e_mm} mm", f[0]);
    }
}
