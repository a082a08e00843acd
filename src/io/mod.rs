//! File output that never leaves a half-written file and lands as one set: every writer
//! in omnitrack writes through an [`OutputSet`] (temporary file in the same folder,
//! fsync, rename), which renames a command's outputs together once it has succeeded (or
//! each at once, for the simulator, caches and the console); temporary files are removed
//! on SIGINT and SIGTERM ([`install_cleanup_on_signals`]).

//!
//! The layer above `numeric`: files and media with no domain knowledge (the output set,
//! TOML loading, media input in [`media`], video decoding through FFmpeg in [`video`],
//! Motion JPEG writing in [`mkv`], progress bars in [`progress`]); uses nothing of the
//! crate.

pub mod jpeg;
pub mod media;
pub mod mkv;
pub mod output_set;
pub mod outputs;
pub mod progress;
pub mod record;
pub mod video;

mod staging;

pub use output_set::{OutputSet, TempOutput};
pub use staging::{
    install_cleanup_on_signals, kept_on_abort, stop_gracefully_on_signal, stop_requested,
    ChildGuard,
};

use std::path::Path;

use anyhow::{Context, Result};

/// Reads a TOML file into `T`; errors are one line naming the file (and, from the TOML
/// parser, the line and the field).
pub fn load_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: {}",
            path.display(),
            e.to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        )
    })
}
