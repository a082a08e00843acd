//! The simulated stand's truth as a user's files, for the commands to track with.

use omnitrack::sim::stand::StandConfig;
use std::path::{Path, PathBuf};

/// Writes the stand's true camera and floor frame (camera.yaml, ground.yaml) into `dir`.
pub fn write_truth(stand: &StandConfig, dir: &Path) -> (PathBuf, PathBuf) {
    let c = dir.join("camera.yaml");
    let g = dir.join("ground.yaml");
    stand
        .camera()
        .save(&omnitrack::io::OutputSet::at_once(), &c)
        .unwrap();
    stand
        .true_floor_frame()
        .save(&omnitrack::io::OutputSet::at_once(), &g)
        .unwrap();
    (c, g)
}
