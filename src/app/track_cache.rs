//! The trajectories `process` and `stats` keep of tracked videos, and what each was made
//! from. A cached trajectory `tracks/<video stem>.csv` is reused only when its record
//! `tracks/<video stem>.track.json` matches, field by field: omnitrack's version, the
//! tracking options, the video's length in bytes and a SHA-256 of its first and last MiB,
//! and SHA-256s of the camera, ground and robot files' contents; and the SHA-256 of the
//! whole video with the video's modification time when it was hashed: a video whose
//! modification time is not the recorded one is hashed again, and reused only if its
//! contents are the same (an edit inside a video keeps its length and ends; a copy, with
//! or without `cp -p`, keeps its contents). The record also keeps the reading
//! problems of the tracking run, so a reused trajectory still reports them, and the
//! trajectory file's own length and SHA-256: a trajectory that does not match them (cut,
//! edited) is damaged and tracked again with a warning ([`cache_state`]).
//!
//! Its own earlier outputs: a trajectory with a record beside it, and a record. A
//! trajectory file without a record, or a file under a record's name that is not one, was
//! not written by omnitrack: [`CacheState::Foreign`], which `process` and `stats` refuse to
//! replace unless `--force`.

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

/// A file's length and SHA-256, as written.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileCheck {
    /// Length (bytes).
    pub bytes: u64,
    /// SHA-256 (hex).
    pub sha256: String,
}

impl FileCheck {
    /// The check of these bytes.
    pub fn of(bytes: &[u8]) -> FileCheck {
        FileCheck {
            bytes: bytes.len() as u64,
            sha256: hex(Sha256::digest(bytes)),
        }
    }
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
    /// The trajectory file as written (set by [`write_cached`]); a record without it (an
    /// older omnitrack's) vouches for no trajectory.
    #[serde(default)]
    pub trajectory: Option<FileCheck>,
    /// The whole video as it was tracked ([`video_check`]); a record without it (an older
    /// omnitrack's) vouches for no video.
    #[serde(default)]
    pub video_check: Option<VideoCheck>,
}

/// The whole video as it was tracked: its SHA-256 and its modification time then.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VideoCheck {
    /// Modification time (ns since the Unix epoch) when it was hashed.
    pub modified_ns: u64,
    /// SHA-256 of the whole file (hex).
    pub sha256: String,
}

/// A video's modification time (ns since the Unix epoch).
fn modified_ns(p: &Path) -> Result<u64> {
    let t = std::fs::metadata(p)
        .and_then(|m| m.modified())
        .with_context(|| format!("{}: cannot read its modification time", p.display()))?;
    let d = t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    Ok(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// SHA-256 of a whole file, read in blocks.
fn streamed_sha256(p: &Path) -> Result<String> {
    let ctx = || format!("{}: cannot read", p.display());
    let mut f = std::fs::File::open(p).with_context(ctx)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).with_context(ctx)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(h.finalize()))
}

/// The check of `video` as it is now: its modification time, then its SHA-256 (read
/// after the time, so a change while it is read shows as a later time).
pub fn video_check(video: &Path) -> Result<VideoCheck> {
    let modified_ns = modified_ns(video)?;
    Ok(VideoCheck {
        modified_ns,
        sha256: streamed_sha256(video)?,
    })
}

/// Whether `video` is still what `check` saw: the same modification time, or, when that
/// changed, the same contents.
fn video_unchanged(video: &Path, check: &VideoCheck) -> bool {
    match modified_ns(video) {
        Ok(t) if t == check.modified_ns => true,
        Ok(_) => streamed_sha256(video).is_ok_and(|h| h == check.sha256),
        Err(_) => false,
    }
}

/// What a cached trajectory is worth for something made from a given [`MadeFrom`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheState {
    /// Reusable as it is.
    Current,
    /// No trajectory (perhaps a record alone): to track.
    Missing,
    /// Made from something else, or with a record that vouches for no trajectory: to
    /// track again.
    Outdated,
    /// The trajectory does not match its record's length and SHA-256: to track again,
    /// with this warning.
    Damaged(String),
    /// A file there that omnitrack did not write (a trajectory without a record, or a
    /// record that is not one): not to be replaced unless forced. Why.
    Foreign(String),
}

/// The record file of a cached trajectory.
pub fn record_path(trajectory: &Path) -> PathBuf {
    trajectory.with_extension("track.json")
}

fn hex(d: impl AsRef<[u8]>) -> String {
    d.as_ref().iter().map(|b| format!("{b:02x}")).collect()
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
        camera_sha256: streamed_sha256(camera)?,
        ground_sha256: streamed_sha256(ground)?,
        robot_sha256: streamed_sha256(robot)?,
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

/// Whether the file at a record's name is one of omnitrack's records (perhaps an older
/// omnitrack's, with other fields): a JSON object with `made_from` and `video`.
fn is_a_record(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text)
        .is_ok_and(|v| v.get("made_from").is_some() && v.get("video").is_some())
}

/// What the cached `trajectory` of `video` is worth for something made from `want` (see
/// [`CacheState`]).
pub fn cache_state(trajectory: &Path, video: &Path, want: &MadeFrom) -> CacheState {
    let rec = record_path(trajectory);
    let text = match std::fs::read_to_string(&rec) {
        Ok(t) => Some(t),
        Err(_) if rec.exists() => {
            return CacheState::Foreign(format!(
                "{}: cannot be read as a trajectory's record",
                rec.display()
            ))
        }
        Err(_) => None,
    };
    let record = text
        .as_deref()
        .and_then(|t| serde_json::from_str::<TrackRecord>(t).ok());
    match (&text, &record) {
        (Some(t), None) if !is_a_record(t) => {
            return CacheState::Foreign(format!(
                "{}: is not a record omnitrack wrote",
                rec.display()
            ))
        }
        (None, _) if trajectory.exists() => {
            return CacheState::Foreign(format!(
                "{}: omnitrack did not write it (no record {} beside it)",
                trajectory.display(),
                rec.display()
            ))
        }
        _ => {}
    }
    if !trajectory.exists() {
        return CacheState::Missing;
    }
    let Some(record) = record.filter(|r| &r.made_from == want) else {
        return CacheState::Outdated;
    };
    let (Some(check), Some(seen)) = (&record.trajectory, &record.video_check) else {
        return CacheState::Outdated;
    };
    if !video_unchanged(video, seen) {
        return CacheState::Outdated;
    }
    let found = match std::fs::read(trajectory) {
        Ok(bytes) => FileCheck::of(&bytes),
        Err(e) => {
            return CacheState::Damaged(format!("{}: cannot read: {e}", trajectory.display()))
        }
    };
    if &found != check {
        let what = if found.bytes != check.bytes {
            format!(
                "{} bytes where its record says {}",
                found.bytes, check.bytes
            )
        } else {
            "its SHA-256 differs from its record's".to_string()
        };
        return CacheState::Damaged(format!(
            "{}: damaged cache: {what} ({})",
            trajectory.display(),
            rec.display()
        ));
    }
    CacheState::Current
}

/// Whether the cached trajectory of `video` can be reused for something made from `want`.
pub fn is_current(trajectory: &Path, video: &Path, want: &MadeFrom) -> bool {
    cache_state(trajectory, video, want) == CacheState::Current
}

/// After [`cache_state`] found a cache current: when its video's modification time is no
/// longer the record's (a copy, a `touch`: the contents were hashed again and are the
/// same), the record is rewritten with the new time, so that the next run does not hash
/// the whole video again.
pub fn refresh_video_time(trajectory: &Path, video: &Path) -> Result<()> {
    let Some(mut rec) = read_record(trajectory) else {
        return Ok(());
    };
    let Some(check) = rec.video_check.as_mut() else {
        return Ok(());
    };
    let now = modified_ns(video)?;
    if now == check.modified_ns {
        return Ok(());
    }
    check.modified_ns = now;
    let set = crate::io::OutputSet::at_once();
    set.write(
        &record_path(trajectory),
        serde_json::to_string_pretty(&rec)?.as_bytes(),
    )
}

/// Writes a trajectory and its record (with the trajectory's length and SHA-256) through
/// the output set: the record first, then the trajectory, so an interruption between the
/// two leaves a record whose trajectory is missing or does not match it (tracked again),
/// never a trajectory without a record.
pub fn write_cached(
    set: &crate::io::OutputSet,
    trajectory: &Path,
    samples: &[crate::model::trajectory::PoseSample],
    record: &TrackRecord,
) -> Result<()> {
    let csv = crate::model::trajectory::run_csv_bytes(trajectory, samples)?;
    let record = TrackRecord {
        trajectory: Some(FileCheck::of(&csv)),
        ..record.clone()
    };
    let rec = record_path(trajectory);
    set.write(&rec, serde_json::to_string_pretty(&record)?.as_bytes())?;
    set.write(trajectory, &csv)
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

    /// The record of a clean tracking of `frames` frames of the video `p[0]` made from `k`.
    fn record(p: &[PathBuf; 4], k: &MadeFrom, frames: usize) -> TrackRecord {
        TrackRecord {
            made_from: k.clone(),
            video: p[0].clone(),
            frames,
            measured: frames,
            reading_problems: vec![],
            trajectory: None,
            video_check: Some(video_check(&p[0]).unwrap()),
        }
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
        assert!(!is_current(&traj, &p[0], &k));
        let rec = record(&p, &k, 1);
        write_cached(&crate::io::OutputSet::at_once(), &traj, &[], &rec).unwrap();
        assert!(is_current(&traj, &p[0], &k));
        let other = MadeFrom {
            ground_sha256: "0".repeat(64),
            ..k.clone()
        };
        assert!(!is_current(&traj, &p[0], &other));
        std::fs::write(record_path(&traj), b"{ not json").unwrap();
        assert!(!is_current(&traj, &p[0], &k));
    }

    fn sample(frame: u64) -> crate::model::trajectory::PoseSample {
        crate::model::trajectory::PoseSample {
            frame,
            time_s: frame as f64 / 30.0,
            x_p: 1.0,
            y_p: 1.0,
            phi_deg: 0.0,
            residual_mm: 0.1,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        }
    }

    #[test]
    fn a_damaged_or_foreign_cache_is_told_apart() {
        let d = tempfile::tempdir().unwrap();
        let p = files(d.path(), b"video");
        let k = key(&p);
        let traj = d.path().join("tracks/run.csv");
        let set = crate::io::OutputSet::at_once();
        // A trajectory the user put there: foreign.
        std::fs::create_dir(d.path().join("tracks")).unwrap();
        std::fs::write(&traj, b"frame,time_s\n").unwrap();
        let CacheState::Foreign(why) = cache_state(&traj, &p[0], &k) else {
            panic!("{:?}", cache_state(&traj, &p[0], &k))
        };
        assert!(
            why.contains("run.csv") && why.contains("no record"),
            "{why}"
        );
        let rec = record(&p, &k, 5);
        let samples: Vec<_> = (0..5).map(sample).collect();
        write_cached(&set, &traj, &samples, &rec).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Current);
        // Cut to 3 rows: damaged, and the message says how.
        let text = std::fs::read_to_string(&traj).unwrap();
        let cut: Vec<&str> = text.lines().take(4).collect();
        std::fs::write(&traj, cut.join("\n") + "\n").unwrap();
        let CacheState::Damaged(why) = cache_state(&traj, &p[0], &k) else {
            panic!("{:?}", cache_state(&traj, &p[0], &k))
        };
        assert!(
            why.contains("run.csv") && why.contains("bytes where its record says"),
            "{why}"
        );
        // Same length, one digit changed.
        std::fs::write(&traj, text.replacen("1.000000", "1.000001", 1)).unwrap();
        assert!(
            matches!(cache_state(&traj, &p[0], &k), CacheState::Damaged(w) if w.contains("SHA-256"))
        );
        // A record of an older omnitrack (no trajectory check): outdated, never foreign.
        let mut old: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(record_path(&traj)).unwrap()).unwrap();
        old.as_object_mut().unwrap().remove("trajectory");
        std::fs::write(record_path(&traj), old.to_string()).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Outdated);
        old.as_object_mut().unwrap().remove("reading_problems");
        std::fs::write(record_path(&traj), old.to_string()).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Outdated);
        // Another file under the record's name: foreign.
        std::fs::write(record_path(&traj), b"[1, 2]").unwrap();
        assert!(
            matches!(cache_state(&traj, &p[0], &k), CacheState::Foreign(w) if w.contains("not a record"))
        );
        std::fs::remove_file(&traj).unwrap();
        assert!(matches!(
            cache_state(&traj, &p[0], &k),
            CacheState::Foreign(_)
        ));
        std::fs::remove_file(record_path(&traj)).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Missing);
    }

    #[test]
    fn a_video_edited_inside_is_tracked_again_and_a_copy_is_not() {
        let d = tempfile::tempdir().unwrap();
        let video: Vec<u8> = (0..5_000_000u32).map(|i| (i % 253) as u8).collect();
        let p = files(d.path(), &video);
        let k = key(&p);
        let traj = d.path().join("tracks/run.csv");
        let rec = record(&p, &k, 5);
        let samples: Vec<_> = (0..5).map(sample).collect();
        write_cached(&crate::io::OutputSet::at_once(), &traj, &samples, &rec).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Current);
        let set_time = |secs: u64| {
            let f = std::fs::File::options().write(true).open(&p[0]).unwrap();
            f.set_modified(std::time::UNIX_EPOCH + std::time::Duration::from_secs(secs))
                .unwrap();
        };
        // The same bytes written again (a copy without -p): a new time, the same contents.
        std::fs::write(&p[0], &video).unwrap();
        set_time(1_000_000);
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Current);
        // The record takes the new time: the next look needs no hash.
        refresh_video_time(&traj, &p[0]).unwrap();
        let seen = read_record(&traj).unwrap().video_check.unwrap();
        assert_eq!(seen.modified_ns, 1_000_000 * 1_000_000_000);
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Current);
        // 20 kB changed in the middle: the same length and ends, so the same key, but not
        // the same video.
        let mut edited = video.clone();
        for b in &mut edited[2_000_000..2_020_000] {
            *b ^= 0x5a;
        }
        std::fs::write(&p[0], &edited).unwrap();
        set_time(2_000_000);
        assert_eq!(key(&p), k);
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Outdated);
        // A record from before the whole-video check vouches for no video.
        let mut old: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(record_path(&traj)).unwrap()).unwrap();
        old.as_object_mut().unwrap().remove("video_check");
        std::fs::write(record_path(&traj), old.to_string()).unwrap();
        std::fs::write(&p[0], &video).unwrap();
        assert_eq!(cache_state(&traj, &p[0], &k), CacheState::Outdated);
    }
}
