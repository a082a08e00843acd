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
use opencv::core::{self, Mat, Point2f, Rect, Size, Vector};
use opencv::imgproc;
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

/// Views whose larger side exceeds this (px) are searched for markers at half resolution
/// (corners refined on the full-resolution image), and the board is located first.
const HALF_RES_ABOVE_PX: i32 = 2000;

/// OpenCV's minMarkerPerimeterRate of the search, as a fraction of the view's larger
/// side: small markers are found.
const MIN_PERIMETER_RATE: f64 = 0.01;

/// Margin (px of the view) added around the board's region: more than half of OpenCV's
/// largest adaptive threshold window (23 px at half resolution), so that the threshold
/// around every marker is the one of the whole view.
const REGION_MARGIN_PX: f64 = 32.0;

/// Markers at least this wide (px) keep their pixel-level corners: they only seed the
/// ChArUco corners, and cornerSubPix, whose window grows with the marker, refines those
/// from such a seed as well as from edge-refined corners (same calibration to 0.001 % in
/// fx on 4K views, where this saves 14 % of calibrate's CPU time). Smaller markers'
/// corners are refined: from their pixel-level seeds the calibration's uncertainty at
/// 960x540 was 5x larger.
const UNREFINED_SIDE_PX: f64 = 40.0;

/// The adaptive threshold window (px of the quarter-resolution image) of the search that
/// locates the board: about three cells of a marker 70 px wide in the view.
const LOCATE_WINDOW_PX: i32 = 7;

/// The board's markers in a grey view (inverted ones too when the board is; small
/// markers found; corners refined, none dropped, except that markers of
/// [`UNREFINED_SIDE_PX`] or more keep pixel-level corners).
///
/// In a large view the board is located first ([`board_region`]) and only its region is
/// searched: the same markers as a search of the whole view, in about a fifth of the time
/// (a board fills a tenth of a typical calibration view). The whole view is searched when
/// the board is not located, or when its region yields fewer markers than were located.
fn board_markers(board: &Board, gray: &Mat) -> Result<Vec<DetectedMarker>> {
    let whole = Rect::new(0, 0, gray.cols(), gray.rows());
    if whole.width.max(whole.height) > HALF_RES_ABOVE_PX {
        if let Some((region, located)) = board_region(board, gray)? {
            let found = markers_in(board, gray, region)?;
            if found.len() >= located {
                return Ok(found);
            }
        }
    }
    markers_in(board, gray, whole)
}

/// The markers found in the rectangle `roi` of the view `gray` (the whole view or a region
/// of it with even corners), corners in pixels of the view. A region is searched as the
/// whole view would be: on the same half-resolution grid (for a large view), with the
/// same smallest marker perimeter.
fn markers_in(board: &Board, gray: &Mat, roi: Rect) -> Result<Vec<DetectedMarker>> {
    let side = gray.cols().max(gray.rows());
    let region;
    let img = if roi.width == gray.cols() && roi.height == gray.rows() {
        gray
    } else {
        // A copy: the edge refinement reads continuous images.
        region = Mat::roi(gray, roi)?.try_clone()?;
        &region
    };
    let mut det = detect::MarkerDetector::new(
        &board.dictionary,
        detect::DetectorOptions {
            inverted: board.spec.inverted,
            refine_below_side_px: UNREFINED_SIDE_PX,
            drop_untrusted: false,
            // OpenCV's rate is of the searched image's larger side.
            min_perimeter_rate: MIN_PERIMETER_RATE * side as f64 / roi.width.max(roi.height) as f64,
            half_res_above_px: if side > HALF_RES_ABOVE_PX {
                0
            } else {
                i32::MAX
            },
            ..detect::DetectorOptions::default()
        },
    )?;
    Ok(det.detect(img, (roi.x, roi.y))?.to_vec())
}

/// Where the board lies in a large view, and how many of its markers were found locating
/// it. The markers are searched at quarter resolution (pixel-level corners, one threshold
/// window); the board's outline, a square wider on every side, is projected through the
/// homography of the markers found (lens distortion bends the board by far less than a
/// square between the markers and its edge); the region covers it and the markers with a
/// margin, its corners even (the view's half-resolution grid). `None` (search the whole
/// view) when fewer than two markers are found, the homography does not explain them,
/// the board's outline does not lie in front of the camera, or the region is most of the
/// view.
fn board_region(board: &Board, gray: &Mat) -> Result<Option<(Rect, usize)>> {
    // Halved twice: OpenCV's area resize by 2 is several times faster than by 4.
    let (mut half, mut small) = (Mat::default(), Mat::default());
    let halve = |from: &Mat, to: &mut Mat| {
        imgproc::resize(from, to, Size::new(0, 0), 0.5, 0.5, imgproc::INTER_AREA)
    };
    halve(gray, &mut half)?;
    halve(&half, &mut small)?;
    let mut det = detect::MarkerDetector::new(
        &board.dictionary,
        detect::DetectorOptions {
            inverted: board.spec.inverted,
            refine_below_side_px: 0.0,
            drop_untrusted: false,
            min_perimeter_rate: MIN_PERIMETER_RATE,
            half_res_above_px: i32::MAX,
            ..detect::DetectorOptions::default()
        },
    )?;
    // One adaptive threshold window (OpenCV's default tries three) suffices to locate
    // the board; a view where it does not is searched whole.
    let p = det.params_mut();
    p.set_adaptive_thresh_win_size_min(LOCATE_WINDOW_PX);
    p.set_adaptive_thresh_win_size_max(LOCATE_WINDOW_PX);
    let found = det.detect(&small, (0, 0))?;
    let Some(h) = board_homography(board, found)? else {
        return Ok(None);
    };
    let (bw, bh) = board.spec.size_m();
    let sq = board.spec.square_m;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for (x, y) in [
        (-sq, -sq),
        (bw + sq, -sq),
        (bw + sq, bh + sq),
        (-sq, bh + sq),
    ] {
        let w = h[(2, 0)] * x + h[(2, 1)] * y + h[(2, 2)];
        if w <= 1e-9 {
            return Ok(None);
        }
        pts.push((
            (h[(0, 0)] * x + h[(0, 1)] * y + h[(0, 2)]) / w,
            (h[(1, 0)] * x + h[(1, 1)] * y + h[(1, 2)]) / w,
        ));
    }
    pts.extend(found.iter().flat_map(|m| m.corners_px.map(quarter_to_full)));
    let (cols, rows) = (gray.cols(), gray.rows());
    let lo = |v: f64, max: i32| (((v - REGION_MARGIN_PX).max(0.0) as i32) & !1).min(max);
    let hi = |v: f64, max: i32| ((v + REGION_MARGIN_PX).ceil().min(max as f64) as i32 + 1) & !1;
    let x0 = lo(pts.iter().map(|p| p.0).fold(f64::MAX, f64::min), cols);
    let y0 = lo(pts.iter().map(|p| p.1).fold(f64::MAX, f64::min), rows);
    let x1 = hi(pts.iter().map(|p| p.0).fold(f64::MIN, f64::max), cols).min(cols);
    let y1 = hi(pts.iter().map(|p| p.1).fold(f64::MIN, f64::max), rows).min(rows);
    let area = (x1 - x0) as f64 * (y1 - y0) as f64;
    if x1 <= x0 || y1 <= y0 || area > 0.6 * cols as f64 * rows as f64 {
        return Ok(None);
    }
    Ok(Some((Rect::new(x0, y0, x1 - x0, y1 - y0), found.len())))
}

/// A pixel of the quarter-resolution image in pixels of the view.
fn quarter_to_full(p: (f64, f64)) -> (f64, f64) {
    (4.0 * p.0 + 1.5, 4.0 * p.1 + 1.5)
}

/// The homography from the board plane (m) to the view (px) of markers found at quarter
/// resolution; `None` for fewer than two markers, or when it misses one of their corners
/// by more than a quarter of the markers' mean side (a false marker, a wrong id).
fn board_homography(
    board: &Board,
    found: &[DetectedMarker],
) -> Result<Option<nalgebra::Matrix3<f64>>> {
    let mut on_board = Vector::<Point2f>::new();
    let mut in_view = Vector::<Point2f>::new();
    let s = board.spec.marker_m;
    for m in found {
        let Some(bm) = board.layout.markers.get(m.id as usize) else {
            continue;
        };
        let (x, y) = bm.top_left_m;
        for ((bx, by), c) in [(x, y), (x + s, y), (x + s, y + s), (x, y + s)]
            .into_iter()
            .zip(m.corners_px)
        {
            let (u, v) = quarter_to_full(c);
            on_board.push(Point2f::new(bx as f32, by as f32));
            in_view.push(Point2f::new(u as f32, v as f32));
        }
    }
    if on_board.len() < 8 {
        return Ok(None);
    }
    let hm = opencv::calib3d::find_homography(&on_board, &in_view, &mut core::no_array(), 0, 3.0)?;
    if hm.rows() != 3 || hm.cols() != 3 {
        return Ok(None);
    }
    let h = nalgebra::Matrix3::from_fn(|r, c| {
        *hm.at_2d::<f64>(r as i32, c as i32).unwrap_or(&f64::NAN)
    });
    let side = 4.0 * found.iter().map(|m| m.side_px()).sum::<f64>() / found.len() as f64;
    for (b, q) in on_board.iter().zip(in_view.iter()) {
        let p = h * nalgebra::Vector3::new(b.x as f64, b.y as f64, 1.0);
        let miss = (p.x / p.z - q.x as f64).hypot(p.y / p.z - q.y as f64);
        // NaN (a degenerate homography) fails too.
        if miss.is_nan() || miss > 0.25 * side {
            return Ok(None);
        }
    }
    Ok(Some(h))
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

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::aruco::CharucoBoardTrait;
    use opencv::core::{Scalar, BORDER_CONSTANT};

    /// A 4K grey view of the repository's board, printed 100 px a square on white paper
    /// and seen in perspective in the upper right of a mid-grey scene, slightly blurred.
    fn view_4k(board: &mut Board) -> Mat {
        let mut print = Mat::default();
        board
            .cv_board
            .draw(Size::new(1000, 800), &mut print, 50, 1)
            .unwrap();
        let from: Vector<Point2f> = [(0.0, 0.0), (1000.0, 0.0), (1000.0, 800.0), (0.0, 800.0)]
            .iter()
            .map(|&(x, y)| Point2f::new(x, y))
            .collect();
        let to: Vector<Point2f> = [
            (2300.0, 250.0),
            (3500.0, 420.0),
            (3380.0, 1350.0),
            (2200.0, 1150.0),
        ]
        .iter()
        .map(|&(x, y)| Point2f::new(x, y))
        .collect();
        let h = imgproc::get_perspective_transform(&from, &to, core::DECOMP_LU).unwrap();
        let mut scene = Mat::default();
        imgproc::warp_perspective(
            &print,
            &mut scene,
            &h,
            Size::new(3840, 2160),
            imgproc::INTER_AREA,
            BORDER_CONSTANT,
            Scalar::all(110.0),
        )
        .unwrap();
        let mut out = Mat::default();
        imgproc::gaussian_blur_def(&scene, &mut out, Size::new(5, 5), 0.8).unwrap();
        out
    }

    #[test]
    fn a_large_view_searched_in_the_board_region_finds_what_the_whole_view_search_finds() {
        let mut board = Board::load(Path::new("calib/board.toml")).unwrap();
        let gray = view_4k(&mut board);
        let (region, located) = board_region(&board, &gray).unwrap().expect("board located");
        assert!(located >= 2);
        assert_eq!((region.x % 2, region.y % 2), (0, 0));
        let area = (region.width * region.height) as f64 / (3840.0 * 2160.0);
        assert!(area < 0.3, "region {region:?}");
        let whole = markers_in(&board, &gray, Rect::new(0, 0, 3840, 2160)).unwrap();
        let found = board_markers(&board, &gray).unwrap();
        assert_eq!(found.len(), board.spec.n_markers());
        assert_eq!(found.len(), whole.len());
        for (a, b) in found.iter().zip(&whole) {
            assert_eq!(a.id, b.id);
            for (p, q) in a.corners_px.iter().zip(&b.corners_px) {
                assert!((p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() < 1e-9);
            }
        }
        let v = detect_view(&board, &gray, "4k").unwrap();
        assert_eq!(v.ids.len(), board.spec.n_corners());
    }

    #[test]
    fn a_large_view_without_the_board_is_searched_whole() {
        let board = Board::load(Path::new("calib/board.toml")).unwrap();
        let gray =
            Mat::new_rows_cols_with_default(2160, 3840, core::CV_8UC1, Scalar::all(90.0)).unwrap();
        assert!(board_region(&board, &gray).unwrap().is_none());
        assert!(board_markers(&board, &gray).unwrap().is_empty());
    }
}
