//! The 960 x 540 simulated stand as a user's folder (its true camera.yaml and ground.yaml,
//! data/robot.toml) and run videos of it: the robot driving at 0.25 m/s from
//! (1.0, 1.1) m, heading 20 deg. The fixture of the tests that drive the binary.

use super::drive::Drive;
use super::render::Scene;
use super::truth_files::write_truth;
use super::video::render_video;
use omnitrack::sim::stand::StandConfig;
use std::path::{Path, PathBuf};

/// The stand, and a new folder (kept for the test process) holding its files.
pub fn stand_folder() -> (StandConfig, PathBuf) {
    let stand = StandConfig::default().at_resolution(960, 540);
    let dir = tempfile::tempdir().unwrap().keep();
    write_truth(&stand, &dir);
    std::fs::copy("data/robot.toml", dir.join("robot.toml")).unwrap();
    (stand, dir)
}

/// The drive: from (1.0, 1.1) m at 0.25 m/s, heading 20 deg turning at `yaw_rate_deg_s`
/// ([`Drive::back`] for the same drive back).
pub fn drive(yaw_rate_deg_s: f64, frames: usize) -> Drive {
    Drive {
        from: (1.0, 1.1),
        velocity_m_s: (0.25, 0.05),
        phi0_deg: 20.0,
        yaw_rate_deg_s,
        frames,
    }
}

/// Renders `dir/name` (H.264, 30 fps): `frames` frames of the drive turning at
/// `yaw_rate_deg_s`.
pub fn run_video(
    stand: &StandConfig,
    dir: &Path,
    name: &str,
    yaw_rate_deg_s: f64,
    frames: usize,
) -> PathBuf {
    render_drive(stand, &dir.join(name), &drive(yaw_rate_deg_s, frames))
}

/// Renders `video` (H.264, 30 fps) of `drive` on `stand`'s scene; returns its path.
pub fn render_drive(stand: &StandConfig, video: &Path, drive: &Drive) -> PathBuf {
    let none = |_: usize, _: &_| vec![];
    render_video(stand, &Scene::of(stand), &drive.poses(), &none, video);
    video.to_path_buf()
}
