use omnitrack::{robot::RobotSpec, sim::{render::*, run_video::*, stand::*}};
use std::sync::Arc;
fn main() -> anyhow::Result<()> {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let cam = stand.camera();
    let map = Arc::new(RayMap::new(&cam)?);
    let robot = RobotSpec::load(std::path::Path::new("data/robot.toml"))?;
    let mut rr = RunRenderer::new(&cam, map.clone(), stand.floor_to_camera(), vec![stand.floor()], &robot, &RobotLook::default(), &stand.sensor, stand.samples)?;
    let t = std::time::Instant::now();
    for k in 0..100 { rr.frame(1.0 + 0.01 * k as f64, 1.2, 10.0 + k as f64 * 0.1, k)?; }
    println!("{:?} per frame", t.elapsed() / 100);
    Ok(())
}
