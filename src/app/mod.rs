//! The application layer: the commands ([`commands`], one module each, with the flag
//! groups and value parsers they share in [`args`]), `process` (track every run of a
//! manifest, then the tables and plots), the trajectory cache, the demo on a simulated
//! stand and the benchmarks. The only layer that may use everything, the simulator
//! included.

pub mod args;
pub mod bench;
pub mod commands;
pub mod console;
pub mod demo;
pub mod process;
pub mod track_cache;
