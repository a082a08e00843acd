//! The simulator's own lens inversion agrees with OpenCV's point undistortion (the
//! measurement's) to 1e-6 px on the three lens models, over the whole 4K image.

use omnitrack::detect::rays::undistort_to_normalized;
use omnitrack::model::camera::{Camera, LensModel};
use omnitrack::sim::lens::pixel_to_normalized;
use opencv::core::Point2d;

fn cam(model: LensModel, dist: Vec<f64>) -> Camera {
    Camera {
        width: 3840,
        height: 2160,
        fx: 2900.0,
        fy: 2903.0,
        cx: 1915.0,
        cy: 1082.0,
        dist,
        model,
        rms_px: 0.0,
        intrinsics_cov: None,
        readout_s: 0.0,
    }
}

#[test]
fn sim_inversion_matches_opencv_to_1e6_px() {
    for c in [
        cam(
            LensModel::Standard,
            vec![-0.32, 0.11, 0.0006, -0.0004, -0.02],
        ),
        cam(
            LensModel::Rational,
            vec![-0.3, 0.09, 0.0005, -0.0003, -0.01, 0.01, 0.002, 0.0],
        ),
        cam(LensModel::Fisheye, vec![-0.05, 0.012, -0.002, 0.0003]),
    ] {
        let mut px = Vec::new();
        for j in 0..=18 {
            for i in 0..=32 {
                let u = i as f64 / 32.0 * (c.width as f64 - 1.0);
                let v = j as f64 / 18.0 * (c.height as f64 - 1.0);
                px.push(Point2d::new(u, v));
            }
        }
        let mut cv = Vec::new();
        undistort_to_normalized(&c, &px, &mut cv).unwrap();
        let mut worst: f64 = 0.0;
        for (p, o) in px.iter().zip(&cv) {
            let (x, y) = pixel_to_normalized(&c, p.x, p.y).expect("converges");
            // Compare in pixels of the undistorted image (normalized * focal length).
            worst = worst.max(((x - o.x) * c.fx).hypot((y - o.y) * c.fy));
        }
        assert!(worst < 1e-6, "{:?}: {worst:e} px", c.model);
    }
}
