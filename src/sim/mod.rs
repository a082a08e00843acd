//! The simulated measurement stand: renderer, scene surfaces, vehicle model, the camera
//! (stills, colour chain, recording), datasets. It judges the measurement code, so it
//! shares none of it: it uses `numeric`, `io` and `model` only (tests/architecture.rs).

pub mod dataset;
pub mod isp;
pub mod lens;
pub mod render;
pub mod run_video;
pub mod sheets;
pub mod stand;
pub mod stills;
pub mod surfaces;
pub mod uvc;
pub mod vehicle;
pub mod video;
