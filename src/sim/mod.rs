//! The simulated measurement stand: renderer, scene surfaces, vehicle model, datasets.

pub mod render;
pub mod stand;
pub mod surfaces;
pub mod vehicle;
