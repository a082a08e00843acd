//! The simulated measurement stand: renderer, scene surfaces, vehicle model, datasets.

pub mod render;
pub mod surfaces;
pub mod vehicle;
