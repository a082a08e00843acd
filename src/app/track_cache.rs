//! The trajectories `process` and `stats` keep of tracked videos, and what each was made
//! from. A cached trajectory `tracks/<video stem>.csv` is reused only when its record
//! `tracks/<video stem>.track.json` matches, field by field: omnitrack's version, the
//! tracking options, the video's length in bytes and a SHA-256 of its first and last MiB,
//! and SHA-256s of the camera, ground and robot files' contents. Modification times are not
//! trusted (a copy with `cp -p` keeps an old one). The record also keeps the reading
//! problems of the tracking run, so a reused trajectory still reports them.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Bytes hashed at each end of a video.
const END_BYTES: u64 = 1 << 20;

/// What a trajectory was made from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MadeFrom {
    /// omnitrack's version.
    pub omnitrack_version: String,
    /// The tracking options (their debug form).
    pub tracking_options: String,
    /// The video's length (bytes).
    pub video_bytes: u64,
    /// SHA-256 of the video's first and last MiB (hex).
    pub video_ends_sha256: String,
    /// SHA-256 of the camera file (hex).
    pub camera_sha256: String,
    /// SHA-256 of the ground file (hex).
    pub ground_sha256: String,
    /// SHA-256 of the robot file (hex).
    pub robot_sha256: String,
}

/// The record kept beside a cached trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackRecord {
    /// What the trajectory was made from.
    pub made_from: MadeFrom,
    /// The video, as named in the manifest.
    pub video: PathBuf,
    /// Frames read and measured.
    pub frames: usize,
    /// Frames measured.
    pub measured: usize,
    /// The tracking run's reading problems (empty for a clean read).
    pub reading_problems: Vec<String>,
}

/// The record file of a cached trajectory.
pub fn record_path(trajectory: &Path) -> PathBuf {
    trajectory.with_extension("track.json")
}

fn hex(d: impl AsRef<[u8]>) -> String {
    d.as_ref().iter().map(|b| format!("{b:02x}")).collect()
}

fn file_sha256(p: &Path) -> Result<String> {
    let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
    Ok(hex(Sha256::digest(&bytes)))
}

/// Length and SHA-256 of the first and last MiB of a video (the whole file when shorter
/// than 2 MiB).
fn video_ends(p: &Path) -> Result<(u64, String)> {
    let ctx = || format!("{}: cannot read", p.display());
    let mut f = std::fs::File::open(p).with_context(ctx)?;
    let len = f.metadata().with_context(ctx)?.len();
    let mut h = Sha256::new();
    let mut buf = Vec::with_capacity(END_BYTES as usize);
    (&mut f)
        .take(END_BYTES)
        .read_to_end(&mut buf)
        .with_context(ctx)?;
    h.update(&buf);
    if len > END_BYTES {
        let start = (len - END_BYTES).max(END_BYTES);
        f.seek(SeekFrom::Start(start)).with_context(ctx)?;
        buf.clear();
        f.take(END_BYTES).read_to_end(&mut buf).with_context(ctx)?;
        h.update(&buf);
    }
    Ok((len, hex(h.finalize())))
}

/// The part of a [`MadeFrom`] that every video of a group shares: omnitrack's version,
/// the tracking options and the camera, ground and robot files (hashed once per group).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputsKey {
    omnitrack_version: String,
    tracking_options: String,
    camera_sha256: String,
    ground_sha256: String,
    robot_sha256: String,
}

/// The key of tracking with these files and options.
pub fn inputs_key(
    camera: &Path,
    ground: &Path,
    robot: &Path,
    options: &crate::track::TrackOptions,
) -> Result<InputsKey> {
    let options = crate::track::TrackOptions {
        progress: false,
        ..options.clone()
    };
    Ok(InputsKey {
        omnitrack_version: env!("CARGO_PKG_VERSION").to_string(),
        tracking_options: format!("{options:?}"),
        camera_sha256: file_sha256(camera)?,
        ground_sha256: file_sha256(ground)?,
        robot_sha256: file_sha256(robot)?,
    })
}

/// What tracking `video` with the `inputs` would be made from.
pub fn made_from(video: &Path, inputs: &InputsKey) -> Result<MadeFrom> {
    let (video_bytes, video_ends_sha256) = video_ends(video)?;
    let k = inputs.clone();
    Ok(MadeFrom {
        omnitrack_version: k.omnitrack_version,
        tracking_options: k.tracking_options,
        video_bytes,
        video_ends_sha256,
        camera_sha256: k.camera_sha256,
        ground_sha256: k.ground_sha256,
        robot_sha256: k.robot_sha256,
    })
}

/// The record of a cached trajectory, if there is one that can be read (an unreadable or
/// foreign record counts as none: the video is tracked again).
pub fn read_record(trajectory: &Path) -> Option<TrackRecord> {
    let text = std::fs::read_to_string(record_path(trajectory)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Whether the cached trajectory can be reused for something made from `want`.
pub fn is_current(trajectory: &Path, want: &MadeFrom) -> bool {
    trajectory.is_file() && read_record(trajectory).is_some_and(|r| &r.made_from == want)
}

/// Writes a trajectory and its record: the old record goes first, then the trajectory,
/// then the new record, so an interruption at any point leaves no record that vouches for
/// a trajectory it does not describe.
pub fn write_cached(
    set: &crate::io::OutputSet,
    trajectory: &Path,
    samples: &[crate::model::trajectory::PoseSample],
    record: &TrackRecord,
) -> Result<()> {
    let rec = record_path(trajectory);
    match std::fs::remove_file(&rec) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e).with_context(|| format!("{}: cannot remove", rec.display())),
    }
    crate::model::trajectory::write_run_csv(set, trajectory, samples)?;
    set.write(&rec, serde_json::to_string_pretty(record)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(dir: &Path, video: &[u8]) -> [PathBuf; 4] {
        let names = ["run.mkv", "camera.yaml", "ground.yaml", "robot.toml"];
        let p = names.map(|n| dir.join(n));
        std::fs::write(&p[0], video).unwrap();
        for f in &p[1..] {
            std::fs::write(f, b"x: 1\n").unwrap();
        }
        p
    }

    fn key(p: &[PathBuf; 4]) -> MadeFrom {
        let inputs = inputs_key(&p[1], &p[2], &p[3], &Default::default()).unwrap();
        made_from(&p[0], &inputs).unwrap()
    }

    #[test]
    fn the_key_changes_with_any_input_but_not_with_its_mtime() {
        let d = tempfile::tempdir().unwrap();
        let video: Vec<u8> = (0..3_000_000u32).map(|i| (i % 251) as u8).collect();
        let p = files(d.path(), &video);
        let k = key(&p);
        assert_eq!(k.video_bytes, 3_000_000);
        // Same bytes, new mtime: same key.
        std::fs::write(&p[0], &video).unwrap();
        assert_eq!(key(&p), k);
        // One byte changed in the last MiB: another key.
        let mut v2 = video.clone();
        v2[2_999_000] ^= 1;
        std::fs::write(&p[0], &v2).unwrap();
        assert_ne!(key(&p).video_ends_sha256, k.video_ends_sha256);
        std::fs::write(&p[0], &video).unwrap();
        // The robot file's contents.
        std::fs::write(&p[3], b"x: 2\n").unwrap();
        assert_ne!(key(&p).robot_sha256, k.robot_sha256);
    }

    #[test]
    fn a_trajectory_without_a_matching_record_is_not_current() {
        let d = tempfile::tempdir().unwrap();
        let p = files(d.path(), b"video");
        let k = key(&p);
        let traj = d.path().join("tracks/run.csv");
        assert!(!is_current(&traj, &k));
        let rec = TrackRecord {
            made_from: k.clone(),
            video: p[0].clone(),
            frames: 1,
            measured: 1,
            reading_problems: vec![],
        };
        write_cached(&crate::io::OutputSet::at_once(), &traj, &[], &rec).unwrap();
        assert!(is_current(&traj, &k));
        let other = MadeFrom {
            ground_sha256: "0".repeat(64),
            ..k.clone()
        };
        assert!(!is_current(&traj, &other));
        std::fs::write(record_path(&traj), b"{ not json").unwrap();
        assert!(!is_current(&traj, &k));
    }
}
