//! The commands: argument structs and their `run_*` functions ([`cli`]), `process` (track
//! every run of a manifest, then tables and plots), `uncertainty` (the stand's uncertainty
//! map), `readout` (the rolling shutter's read-out time), the demo on a simulated stand and the
//! benchmarks. The only layer that may use everything, the simulator included.

pub mod bench;
pub mod cli;
pub mod demo;
pub mod process;
pub mod readout;
pub mod track_cache;
pub mod uncertainty;
