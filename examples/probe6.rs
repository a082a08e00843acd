use omnitrack::{sheet::*, sim::{render::*, stand::*, dataset::*}, floor::*, detect::*};
use std::sync::Arc;
fn main() -> anyhow::Result<()> {
    let w: u32 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1920);
    let noise: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let stand = StandConfig::default().at_resolution(w, w * 9 / 16);
    let cam = stand.camera();
    let map = Arc::new(RayMap::new(&cam)?);
    let ground = stand.true_ground();
    let mut det = MarkerDetector::new(&dictionary_by_name("DICT_4X4_50")?, DetectorOptions::default())?;
    if std::env::var("CAM").is_ok() { det.set_camera(&cam); }
    let mut proj = PlaneProjector::new(&cam, &ground)?;
    let mut buf = vec![];
    let mut sensor = stand.sensor; sensor.noise_sigma = noise;
    for k in 0..10 {
        let th = k as f64 * 9.3;
        let sheet = SheetSpec { name: "t".into(), dictionary: "DICT_4X4_50".into(), width_m: 0.4, height_m: 0.4, markers: vec![SheetMarker { id: 3, size_m: 0.15, x_m: 0.2, y_m: 0.2, yaw_deg: th }] };
        let pl = SheetPlacement { x_m: 1.3, y_m: 1.0, yaw_deg: 0.0 };
        let img = render_still(&cam, &map, &[stand.floor(), sheet_object(&sheet, &pl)?], &stand.floor_to_camera(), &StillOptions { samples: 8, sensor, background: 0.3, seed: k })?;
        let ms = det.detect(&img, (0, 0))?.to_vec();
        let m = ms.iter().find(|m| m.id == 3).unwrap();
        let p = planar_marker_pose(&mut proj, &m.corners_px, 0.15, 0.0005, &mut buf)?;
        println!("theta {th:5.1}: yaw err {:+.4} deg pos err ({:+.3}, {:+.3}) mm resid {:.3}", omnitrack::trajectory::wrap_deg(p.yaw_deg - th), (p.x_m - 1.5) * 1000.0, (p.y_m - 1.2) * 1000.0, p.residual_mm);
    }
    Ok(())
}
