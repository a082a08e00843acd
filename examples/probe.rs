use omnitrack::{robot::RobotSpec, sim::{render::*, run_video::*, stand::*, vehicle::*, video::*}, track::*};
use std::sync::Arc;
fn main() -> anyhow::Result<()> {
    let w: u32 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1920);
    let stand = StandConfig::default().at_resolution(w, w * 9 / 16);
    let cam = stand.camera();
    let map = Arc::new(RayMap::new(&cam)?);
    let robot = RobotSpec::load(std::path::Path::new("data/robot.toml"))?;
    let ride = &paper_ride_types()[1];
    let mut go = GroupOptions::default(); go.fps = 30.0;
    let specs = group_run_specs(ride, false, 1, 3, &go);
    let truth = simulate_run(&VehicleParams::default(), &specs[0])?;
    let n = truth.len().min(std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(90));
    let t = std::time::Instant::now();
    let mut rr = RunRenderer::new(&cam, map.clone(), stand.floor_to_camera(), vec![stand.floor()], &robot, &RobotLook::default(), &stand.sensor, stand.samples)?;
    println!("static {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let mut vw = VideoWriter::create(std::path::Path::new("/tmp/run.mp4"), cam.width, cam.height, 30.0, &VideoSettings::default())?;
    let mut rt = 0.0;
    for (k, p) in truth.iter().take(n).enumerate() {
        let t0 = std::time::Instant::now();
        let f = rr.frame(p.x_p, p.y_p, p.phi_deg, 1000 + k as u64)?;
        rt += t0.elapsed().as_secs_f64();
        vw.write_frame(f)?;
    }
    vw.finish()?;
    println!("render only {:.3} s", rt);
    println!("render+encode {n} frames {:?} ({:.1} fps)", t.elapsed(), n as f64 / t.elapsed().as_secs_f64());
    {
        use opencv::prelude::*;
        let t = std::time::Instant::now();
        let mut cap = opencv::videoio::VideoCapture::from_file("/tmp/run.mp4", opencv::videoio::CAP_FFMPEG)?;
        let mut m = opencv::core::Mat::default(); let mut k = 0;
        while cap.read(&mut m)? { k += 1; }
        println!("decode only {k} frames {:?} ({:.1} fps)", t.elapsed(), k as f64 / t.elapsed().as_secs_f64());
    }
    let (samples, rep) = track(&FrameSource::Video("/tmp/run.mp4".into()), &cam, &stand.true_ground(), &robot, &TrackOptions::default())?;
    println!("tracked {} of {} frames, {:.1} fps, full searches {}", rep.measured, rep.frames, rep.processing_fps, rep.full_searches);
    let (mut se, mut sa, mut mx) = (0.0, 0.0, 0.0f64);
    for s in &samples {
        let tp = &truth[s.frame as usize];
        let e = (s.x_p - tp.x_p).hypot(s.y_p - tp.y_p);
        se += e * e; sa += (s.phi_deg - tp.phi_deg).powi(2); mx = mx.max(e);
    }
    let n = samples.len() as f64;
    println!("pos rms {:.3} mm max {:.3} mm, phi rms {:.4} deg, mean resid {:.3} mm", (se / n).sqrt() * 1000.0, mx * 1000.0, (sa / n).sqrt(), rep.mean_residual_mm);
    Ok(())
}
#[allow(dead_code)]
fn decode_only() {}
