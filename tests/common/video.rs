//! Run videos rendered on the simulated stand.

use super::render::{renderer, Scene};
use omnitrack::sim::render::{PlanarObject, RayMap};
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::vehicle::TruePose;
use omnitrack::sim::video::{VideoSettings, VideoWriter};
use std::path::Path;
use std::sync::Arc;

/// Renders the poses of `scene`'s robot (with per-frame extra objects) into an H.264 video
/// whose frame rate matches the poses' times; the robot is motion-blurred over the
/// stand's exposure time and, with the stand's `readout_s`, read out row by row (a
/// rolling shutter).
pub fn render_video(
    stand: &StandConfig,
    scene: &Scene,
    poses: &[TruePose],
    extra: &dyn Fn(usize, &TruePose) -> Vec<PlanarObject>,
    path: &Path,
) {
    render_video_with(stand, scene, poses, extra, path, &VideoSettings::default());
}

/// Like [`render_video`], lossless (x264 CRF 0): every frame as rendered, no inter-frame
/// coding artefact.
#[allow(dead_code)]
pub fn render_video_lossless(stand: &StandConfig, poses: &[TruePose], path: &Path) {
    let lossless = VideoSettings {
        crf: 0,
        ..VideoSettings::default()
    };
    let none = |_: usize, _: &TruePose| vec![];
    render_video_with(stand, &Scene::of(stand), poses, &none, path, &lossless);
}

/// Like [`render_video`], with the encoder's `settings`.
fn render_video_with(
    stand: &StandConfig,
    scene: &Scene,
    poses: &[TruePose],
    extra: &dyn Fn(usize, &TruePose) -> Vec<PlanarObject>,
    path: &Path,
    settings: &VideoSettings,
) {
    let fps = (poses.len() - 1) as f64 / (poses[poses.len() - 1].time_s - poses[0].time_s);
    let cam = stand.camera();
    let mut rr = renderer(stand, scene, Arc::new(RayMap::new(&cam).unwrap()));
    let set = omnitrack::io::OutputSet::at_once();
    let mut vw = VideoWriter::create(&set, path, cam.width, cam.height, fps, settings).unwrap();
    for (k, p) in poses.iter().enumerate() {
        let ex = extra(k, p);
        vw.write_frame(rr.frame_at(poses, p.time_s, &ex, 77 + k as u64).unwrap())
            .unwrap();
    }
    vw.finish().unwrap();
}
