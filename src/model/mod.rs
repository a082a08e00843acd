//! The model of the stand: what is measured and with what, with no image processing.
//!
//! Owns the camera (intrinsics, lens models, forward projection, camera.yaml), the floor
//! frame (floor-to-camera extrinsics, ground.yaml), the targets (ChArUco board, A0 sheet,
//! robot marker and the ArUco dictionaries they are drawn from: definitions and validation
//! only), the kinematics of the omni-tracked vehicle (eq. 2.1-2.6), trajectories (pose
//! samples, run CSV, TUM, the speed gate and the cleaning of trajectories by it), the stand
//! (camera, floor frame, robot, field and their files) and run-set manifests. May use `io`
//! only. Detection, the measurement, the simulator and reports all build on it; it knows
//! none of them.
//!
//! Deviation from a layering with `io` above `model`: `io` has no domain knowledge
//! (atomic writes, TOML loading, media paths), and the model's own files are read and
//! written through it, so `io` is below it (only `numeric` is lower).

pub mod camera;
pub mod floor_frame;
pub mod kinematics;
pub mod manifest;
pub mod stand;
pub mod targets;
pub mod trajectory;
