//! The simulated measurement stand: renderer, scene surfaces, vehicle model, datasets.

pub mod dataset;
pub mod isp;
pub mod lens;
pub mod render;
pub mod run_video;
pub mod stand;
pub mod stills;
pub mod surfaces;
pub mod uvc;
pub mod vehicle;
pub mod video;
