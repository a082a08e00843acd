//! The true poses of a simulated ride of the paper's 45 deg ride type.

use omnitrack::sim::vehicle::{self, GroupOptions, TruePose, VehicleParams};

/// `frames` poses spread evenly over one simulated run of the 45 deg ride type (30 fps,
/// the poses keep their times), seeded with `seed`.
pub fn ride(seed: u64, frames: usize) -> Vec<TruePose> {
    let ride = &vehicle::paper_ride_types()[1];
    let specs = vehicle::group_run_specs(ride, false, 1, seed, &GroupOptions::default());
    let poses = vehicle::simulate_run(&VehicleParams::default(), &specs[0]).unwrap();
    (0..frames)
        .map(|k| poses[k * (poses.len() - 1) / (frames - 1).max(1)])
        .collect()
}
