//! Runs recorded as the simulated UVC camera records them: rendered, through its colour
//! chain (ISP), JPEG-coded into Matroska at the camera's own schedule.

use super::render::{renderer, Scene};
use omnitrack::io::mkv::RecordingStats;
use omnitrack::sim::isp::Isp;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::RunRenderer;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::uvc::{capture_schedule, CameraSettings, CaptureSchedule, MkvWriter};
use omnitrack::sim::vehicle::TruePose;
use std::path::Path;
use std::sync::Arc;

/// Records `poses` with the camera `settings` into `video` (schedule, noise and flicker
/// from `seed`); `each` sees the renderer after every stored frame with its stamp (s).
/// OpenCV runs on one thread meanwhile ([`omnitrack::track::SingleThreadedOpenCv`]).
pub fn record_uvc(
    stand: &StandConfig,
    poses: &[TruePose],
    video: &Path,
    (settings, seed): (&CameraSettings, u64),
    mut each: impl FnMut(&RunRenderer, f64),
) -> (CaptureSchedule, RecordingStats) {
    // The colour chain runs OpenCV's parallel code; OpenCV's thread count must not change
    // meanwhile (another test's tracking sets it): the guard keeps it set.
    let _single = omnitrack::track::SingleThreadedOpenCv::new().unwrap();
    let cam = stand.camera();
    let map = Arc::new(RayMap::new(&cam).unwrap());
    let mut rr = renderer(stand, &Scene::of(stand), map);
    let (w, h) = (cam.width as usize, cam.height as usize);
    let isp_cfg = settings.isp.as_ref().unwrap();
    let mut isp = Isp::new(isp_cfg, &stand.sensor, w, h, rr.gain()).unwrap();
    isp.set_flicker_phase(seed as f64);
    let schedule = capture_schedule(poses.len(), 30.0, settings, seed);
    let set = omnitrack::io::OutputSet::at_once();
    let quality = settings.jpeg_quality;
    let mut vw = MkvWriter::create(&set, video, (w, h), 30.0, quality, false, None).unwrap();
    for (&ms, &capture) in schedule.stamps_ms.iter().zip(&schedule.captures) {
        let stamp_s = ms as f64 / 1000.0;
        rr.render_at(poses, stamp_s, &[]).unwrap();
        let bgr = isp
            .process(rr.blurred(), stamp_s, seed ^ capture as u64)
            .unwrap();
        vw.write_frame(bgr, ms).unwrap();
        each(&rr, stamp_s);
    }
    let stats = vw.finish().unwrap();
    (schedule, stats)
}
