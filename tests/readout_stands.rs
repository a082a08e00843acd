//! The read-out estimate's honesty over many independent simulated stands: the UVC
//! camera (colour chain, MJPEG, 5 ms exposure, jittered stamps) at 960x540, where a run
//! carries least information, each stand a run along the image rows and the same run
//! back at one of the paper's headings, with its own noise, camera schedule, flicker and
//! path. The estimate's error over its own jackknife sigma should have an RMS near 1.

mod common {
    pub mod drive;
    pub mod figure;
    pub mod render;
    pub mod stand;
    pub mod uvc_record;
}
use common::drive::Drive;
use common::figure::figure;
use common::stand::robot;
use common::uvc_record::record_uvc;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::uvc::{CameraSettings, Recording};
use omnitrack::track::plane::PlaneProjector;
use omnitrack::track::readout::estimate_readout_of_runs;
use omnitrack::track::rolling::{MovingRun, ReadoutEstimate};
use omnitrack::track::{FrameSource, TrackOptions};
use std::path::Path;

/// The paper's trajectory angles (deg): the marker's heading against the image rows.
const HEADINGS_DEG: [f64; 5] = [0.0, 18.43, 45.0, 71.57, 90.0];

/// Stands per heading.
const STANDS: u64 = 10;

/// One stand: the run along the rows from a place of its own and back, at `heading_deg`,
/// estimated with the true camera and floor frame.
fn stand_estimate(readout_s: f64, heading_deg: f64, k: u64, dir: &Path) -> ReadoutEstimate {
    let mut stand = StandConfig::default().at_resolution(960, 540);
    stand.sensor.readout_s = readout_s;
    stand.sensor.exposure_s = 0.005;
    let there = Drive {
        from: (1.25, 0.8 + 0.05 * k as f64),
        velocity_m_s: (0.25, 0.0),
        phi0_deg: -heading_deg,
        yaw_rate_deg_s: 0.0,
        frames: 60,
    };
    let truth = stand.true_stand(&robot());
    let drives = [there.back(), there];
    for (i, drive) in drives.iter().enumerate() {
        let seed = 1000 * (readout_s > 0.0) as u64 + 100 * k + 10 * i as u64 + heading_deg as u64;
        let settings = CameraSettings::uvc(Recording::MkvMjpeg);
        record_uvc(
            &stand,
            &drive.poses(),
            &video(dir, i),
            (&settings, seed),
            |_, _| {},
        );
    }
    // As `omnitrack readout` estimates it: tracked as a global shutter, and a second time
    // with longer edge profiles outside (the marker's cells are about 5 px here).
    let mut proj = PlaneProjector::new(&truth.camera, &truth.floor).unwrap();
    estimate_readout_of_runs(&mut proj, &truth.robot, 540, |outer| {
        let opts = TrackOptions {
            readout_s: Some(0.0),
            edge_outer_reach_cells: outer,
            ..TrackOptions::default()
        };
        (0..drives.len())
            .map(|i| {
                let run =
                    omnitrack::track::track_run(&FrameSource::Video(video(dir, i)), &truth, &opts)?;
                Ok(MovingRun {
                    period_s: 1.0 / run.report.fps,
                    stamps_s: run.stamps_s,
                    corners: run.corners,
                })
            })
            .collect()
    })
    .unwrap()
}

/// The video of run `i` of a stand.
fn video(dir: &Path, i: usize) -> std::path::PathBuf {
    dir.join(format!("run_{i}.mkv"))
}

/// The errors over their sigmas of `STANDS` stands at each heading.
fn z_by_heading(readout_s: f64, headings: &[f64]) -> Vec<(f64, Vec<f64>)> {
    // One test's stands at a time (each stand's rendering and tracking use both cores
    // already), with OpenCV's thread count set once, before any OpenCV call: changing it
    // while another thread is inside OpenCV's parallel code crashes.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let _single = omnitrack::track::SingleThreadedOpenCv::new().unwrap();
    let dir = tempfile::tempdir().unwrap();
    headings
        .iter()
        .map(|&h| {
            let z = (0..STANDS)
                .map(|k| {
                    let e = stand_estimate(readout_s, h, k, dir.path());
                    eprintln!(
                        "heading {h:5.2} deg, stand {k}: {:6.2} +- {:5.2} ms (truth {:.0} ms), {} of {} frames paired",
                        1e3 * e.readout_s,
                        1e3 * e.readout_std_s,
                        1e3 * readout_s,
                        e.paired_frames,
                        e.frames
                    );
                    (e.readout_s - readout_s) / e.readout_std_s
                })
                .collect();
            (h, z)
        })
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|z| z * z).sum::<f64>() / v.len() as f64).sqrt()
}

/// The figure lines of each heading and the assertions common to both shutters: every
/// heading's error / sigma RMS under `max_rms` and mean within `max_mean`, and no stand
/// beyond 3 sigmas; returns the RMS over all stands.
fn judge(what: &str, by: &[(f64, Vec<f64>)], max_rms: f64, max_mean: f64) -> f64 {
    for (h, z) in by {
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        figure(
            "rolling shutter",
            &format!("{what}, error / sigma RMS at heading {h} deg"),
            &format!("960x540 UVC camera, {STANDS} stands, a run along the rows and back"),
            &format!("{:.2} (mean {mean:+.2})", rms(z)),
        );
        assert!(
            rms(z) < max_rms && mean.abs() < max_mean,
            "heading {h}: {z:?}"
        );
    }
    let all: Vec<f64> = by.iter().flat_map(|(_, z)| z.clone()).collect();
    assert!(all.iter().all(|z| z.abs() < 3.0), "{by:?}");
    let r = rms(&all);
    figure(
        "rolling shutter",
        &format!(
            "{what}: read-out error / sigma RMS over {} stands",
            all.len()
        ),
        "960x540 UVC camera, the paper's 5 headings, a run along the rows and back each",
        &format!(
            "{r:.2}; {} of {} stands within 2 sigmas",
            all.iter().filter(|z| z.abs() < 2.0).count(),
            all.len()
        ),
    );
    r
}

#[test]
fn a_global_shutter_over_50_stands_within_its_sigmas_of_no_read_out() {
    let by = z_by_heading(0.0, &HEADINGS_DEG);
    let r = judge("global shutter", &by, 1.6, 1.5);
    // The target: RMS between 0.7 and 1.4.
    assert!((0.7..1.4).contains(&r), "{r}: {by:?}");
}

#[test]
fn a_rolling_shutter_over_50_stands_within_its_sigmas() {
    let by = z_by_heading(0.030, &HEADINGS_DEG);
    let r = judge("30 ms read-out", &by, 1.6, 1.5);
    assert!((0.7..1.4).contains(&r), "{r}: {by:?}");
}
