//! Calibration views: grey frames from images and videos, the board's ChArUco corners
//! detected and refined in each (in parallel), and the views rejected at detection (too
//! few corners, all on one line). Owns [`View`] and [`RejectedView`].

use crate::calib::CalibOptions;
use crate::detect::{self, DetectedMarker};
use crate::io::media::{read_gray, Input};
use crate::io::video::VideoReader;
use crate::model::targets::board::{Board, BoardSpec};
use anyhow::{anyhow, bail, Context, Result};
use opencv::aruco;
use opencv::core::{self, Mat, Point2f, Size, Vector};
use opencv::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// A view (image or video frame) after detection.
#[derive(Debug, Clone)]
pub struct View {
    /// Where it came from: "path" or "path#frame N".
    pub name: String,
    /// ChArUco corner ids.
    pub ids: Vec<i32>,
    /// Their refined pixel positions.
    pub corners_px: Vec<(f32, f32)>,
    /// Number of board markers detected.
    pub markers: usize,
}

/// A view left out of the calibration, with the reason.
#[derive(Debug, Clone, Serialize)]
pub struct RejectedView {
    /// Input name of the view.
    pub input: String,
    /// Why it was rejected.
    pub reason: String,
}

/// Grey frames selected from a video: `every`-th frames, at most `max_views`, evenly
/// spread. Frames are the decoded luma planes ([`crate::io::video`]); frames the decoder
/// flagged damaged are skipped.
pub fn read_video_frames(
    path: &Path,
    every: usize,
    max_views: usize,
) -> Result<(Vec<(usize, Mat)>, Size)> {
    let mut reader = VideoReader::open(path)?;
    let count = reader.frames_announced();
    let every = every.max(1);
    let wanted = wanted_frames(count, every, max_views);
    let (w, h) = reader.size();
    let size = Size::new(w as i32, h as i32);
    let mut frames = Vec::new();
    let mut buf = Vec::new();
    while let Some(info) = reader.next_frame()? {
        let idx = info.index;
        let take = match &wanted {
            Some(w) => {
                if idx > *w.iter().next_back().unwrap_or(&0) {
                    break;
                }
                w.contains(&idx)
            }
            None => idx.is_multiple_of(every),
        };
        if take && !info.damaged {
            reader.luma().copy_compact(&mut buf);
            let gray = Mat::new_rows_cols_with_data(size.height, size.width, buf.as_slice())?
                .try_clone()?;
            frames.push((idx, gray));
        }
    }
    if frames.is_empty() {
        bail!(
            "{}: no frame could be decoded (not a video, or a corrupt one)",
            path.display()
        );
    }
    if wanted.is_none() && frames.len() > max_views {
        let n = frames.len();
        let keep: BTreeSet<usize> = (0..max_views).map(|k| k * n / max_views).collect();
        frames = frames
            .into_iter()
            .enumerate()
            .filter(|(i, _)| keep.contains(i))
            .map(|(_, f)| f)
            .collect();
    }
    Ok((frames, size))
}

/// The frame indices to read from a video of `count` frames (`None` when the count is
/// unknown): every `every`-th, at most `max_views` of them, evenly spread.
fn wanted_frames(count: usize, every: usize, max_views: usize) -> Option<BTreeSet<usize>> {
    (count > 0).then(|| {
        let cands: Vec<usize> = (0..count).step_by(every).collect();
        if cands.len() <= max_views {
            cands.into_iter().collect()
        } else {
            (0..max_views)
                .map(|k| cands[k * cands.len() / max_views])
                .collect()
        }
    })
}

/// Detects the board in one grey view and refines its ChArUco corners.
pub fn detect_view(board: &Board, gray: &Mat, name: &str) -> Result<View> {
    let found = board_markers(board, gray)?;
    let mut corners = Vector::<Vector<Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    for m in &found {
        ids.push(m.id);
        corners.push(
            m.corners_px
                .iter()
                .map(|c| Point2f::new(c.0 as f32, c.1 as f32))
                .collect(),
        );
    }
    if ids.is_empty() {
        return Ok(View {
            name: name.to_string(),
            ids: vec![],
            corners_px: vec![],
            markers: 0,
        });
    }
    let mut cc = Vector::<Point2f>::new();
    let mut ci = Vector::<i32>::new();
    aruco::interpolate_corners_charuco(
        &corners,
        &ids,
        gray,
        &board.cv_board,
        &mut cc,
        &mut ci,
        &core::no_array(),
        &core::no_array(),
        2,
    )?;
    let all_marker_corners: Vec<Point2f> = corners.iter().flat_map(|q| q.to_vec()).collect();
    let mut out_ids = Vec::new();
    let mut out_px = Vec::new();
    for (p, id) in cc.iter().zip(ci.iter()) {
        let flank = flanking_marker_corners(board, &found, &corners, &ids, id);
        let (start, d) = corner_start(p, &flank, &all_marker_corners);
        if let Some(q) = refine_charuco_corner(gray, start, d)? {
            out_ids.push(id);
            out_px.push(q);
        }
    }
    Ok(View {
        name: name.to_string(),
        ids: out_ids,
        corners_px: out_px,
        markers: ids.len(),
    })
}

/// The board's markers in a grey view (inverted ones too when the board is; small
/// markers found; corners refined, none dropped).
fn board_markers(board: &Board, gray: &Mat) -> Result<Vec<DetectedMarker>> {
    let mut det = detect::MarkerDetector::new(
        &board.dictionary,
        detect::DetectorOptions {
            inverted: board.spec.inverted,
            subpixel: true,
            drop_untrusted: false,
            min_perimeter_rate: 0.01,
            half_res_above_px: 2000,
        },
    )?;
    Ok(det.detect(gray, (0, 0))?.to_vec())
}

/// The detected marker corners that flank ChArUco corner `id` (two when both are seen).
fn flanking_marker_corners(
    board: &Board,
    found: &[DetectedMarker],
    corners: &Vector<Vector<Point2f>>,
    ids: &Vector<i32>,
    id: i32,
) -> Vec<(f32, f32)> {
    let marker_corner = |mid: i32, c: usize| -> Option<(f32, f32)> {
        if let Some(m) = found.iter().find(|m| m.id == mid) {
            return Some((m.corners_px[c].0 as f32, m.corners_px[c].1 as f32));
        }
        let k = ids.iter().position(|i| i == mid)?;
        let p = corners.get(k).ok()?.get(c).ok()?;
        Some((p.x, p.y))
    };
    board
        .corner_neighbours
        .get(id as usize)
        .map(|v| {
            v.iter()
                .filter_map(|&(mid, c)| marker_corner(mid, c))
                .collect()
        })
        .unwrap_or_default()
}

/// Where to start refining a ChArUco corner interpolated at `p`, and the distance (px)
/// to the nearest marker corner. Markers sit centred in their squares, so the midpoint of
/// the two marker corners that flank a corner is the chessboard corner (also where lens
/// distortion makes OpenCV's homography interpolation miss by pixels); without both, the
/// interpolated position and its nearest marker corner.
fn corner_start(
    p: Point2f,
    flank: &[(f32, f32)],
    all_marker_corners: &[Point2f],
) -> (Point2f, f64) {
    if flank.len() == 2 {
        let mid = Point2f::new(
            0.5 * (flank[0].0 + flank[1].0),
            0.5 * (flank[0].1 + flank[1].1),
        );
        let d = 0.5 * ((flank[0].0 - flank[1].0) as f64).hypot((flank[0].1 - flank[1].1) as f64);
        (mid, d)
    } else {
        let d = all_marker_corners
            .iter()
            .map(|m| ((m.x - p.x) as f64).hypot((m.y - p.y) as f64))
            .fold(f64::INFINITY, f64::min);
        (p, d)
    }
}

/// Refines a ChArUco corner from `start` with cornerSubPix in a window inside the white
/// margin (half the distance `d` to the flanking marker corners); `None` when it ran away
/// from a wrong start (out of its window).
fn refine_charuco_corner(gray: &Mat, start: Point2f, d: f64) -> Result<Option<(f32, f32)>> {
    let half = ((0.85 * d / std::f64::consts::SQRT_2).floor() as i32).clamp(2, 20);
    let mut one = Vector::<Point2f>::new();
    one.push(start);
    detect::refine_corners(gray, &mut one, half)?;
    let q = one.get(0)?;
    let kept = ((q.x - start.x) as f64).hypot((q.y - start.y) as f64) < (half as f64).max(2.0);
    Ok(kept.then_some((q.x, q.y)))
}

/// The image size of the first view, against which every other view is checked.
#[derive(Default)]
struct SizeCheck(Option<(Size, String)>);

impl SizeCheck {
    /// Records the first size; errors when `s` differs from it.
    fn check(&mut self, s: Size, name: &str) -> Result<()> {
        match &self.0 {
            None => self.0 = Some((s, name.to_string())),
            Some((s0, n0)) if *s0 != s => {
                bail!(
                    "{name}: image size {}x{} differs from {}x{} of {n0}",
                    s.width,
                    s.height,
                    s0.width,
                    s0.height
                )
            }
            _ => {}
        }
        Ok(())
    }
}

/// One detection job: its name, and an image path or an already decoded video frame.
type Job = (String, Option<PathBuf>, Option<Mat>);

/// Reads every input and detects the board in every view, images in parallel.
/// Returns the views, the image size, and the views rejected at detection.
pub fn detect_all(
    spec: &BoardSpec,
    inputs: &[Input],
    opts: &CalibOptions,
) -> Result<(Vec<View>, Size, Vec<RejectedView>)> {
    let mut size = SizeCheck::default();
    let jobs = detection_jobs(inputs, opts, &mut size)?;
    let bar = crate::io::progress::bar(jobs.len() as u64, "detecting board", opts.progress);
    let results: Vec<Result<(View, Size)>> = jobs
        .into_par_iter()
        .map_init(
            || Board::new(spec.clone()),
            |board, (name, path, frame)| {
                let board = board.as_ref().map_err(|e| anyhow!("{e}"))?;
                let gray = match (path, frame) {
                    (Some(p), _) => read_gray(&p)?,
                    (None, Some(f)) => f,
                    _ => unreachable!("a job has a path or a frame"),
                };
                let s = gray.size()?;
                let v = detect_view(board, &gray, &name).with_context(|| name.clone())?;
                bar.inc(1);
                Ok((v, s))
            },
        )
        .collect();
    bar.finish_and_clear();
    let mut views = Vec::new();
    let mut rejected = Vec::new();
    for r in results {
        let (v, s) = r?;
        size.check(s, &v.name)?;
        match rejection(&v, spec, opts.min_corners) {
            Some(why) => rejected.push(why),
            None => views.push(v),
        }
    }
    let size = size
        .0
        .map(|s| s.0)
        .ok_or_else(|| anyhow!("no input views"))?;
    Ok((views, size, rejected))
}

/// The detection jobs of the inputs: images by path, the selected frames of videos
/// decoded (their sizes checked).
fn detection_jobs(inputs: &[Input], opts: &CalibOptions, size: &mut SizeCheck) -> Result<Vec<Job>> {
    let mut jobs: Vec<Job> = Vec::new();
    for inp in inputs {
        match inp {
            Input::Image(p) => jobs.push((p.display().to_string(), Some(p.clone()), None)),
            Input::Video(p) => {
                let (frames, s) = read_video_frames(p, opts.every, opts.max_views)?;
                size.check(s, &p.display().to_string())?;
                for (i, f) in frames {
                    jobs.push((format!("{}#frame {i}", p.display()), None, Some(f)));
                }
            }
        }
    }
    Ok(jobs)
}

/// Why a detected view is left out (fewer than `min_corners` corners, at least 4, or all
/// on one line), or `None` when it is usable.
fn rejection(v: &View, spec: &BoardSpec, min_corners: usize) -> Option<RejectedView> {
    let min = min_corners.max(4);
    if v.ids.len() < min {
        return Some(RejectedView {
            input: v.name.clone(),
            reason: if v.markers == 0 {
                "no board markers found".to_string()
            } else {
                format!(
                    "{} ChArUco corners (from {} markers), fewer than {min}",
                    v.ids.len(),
                    v.markers,
                )
            },
        });
    }
    collinear(v, spec).then(|| RejectedView {
        input: v.name.clone(),
        reason: format!("its {} corners lie on one line", v.ids.len()),
    })
}

/// Whether the view's corners lie on one row or one column of the board.
fn collinear(v: &View, spec: &BoardSpec) -> bool {
    let nx = (spec.squares_x - 1) as i32;
    let rows: BTreeSet<i32> = v.ids.iter().map(|i| i / nx).collect();
    let cols: BTreeSet<i32> = v.ids.iter().map(|i| i % nx).collect();
    rows.len() < 2 || cols.len() < 2
}
