//! Finding markers in images: ArUco detection (OpenCV 4.6 contrib aruco) with a reusable
//! detector that keeps its output buffers between calls so per-frame detection does not
//! allocate, sub-pixel corners from the marker's edges ([`edges`]), and pixels to rays
//! through OpenCV's point undistortion ([`rays`]). May use `io` and `model`.

pub mod edges;
pub mod rays;

use crate::detect::edges::{EdgeFit, EdgeRefiner};
use anyhow::Result;
use opencv::aruco::{self, DetectorParameters, Dictionary};
use opencv::core::{self, Mat, Point2f, Ptr, Rect, Size, TermCriteria, Vector};
use opencv::prelude::*;

/// One detected marker: id and its four corners in pixels of the full image, in OpenCV
/// order (0 top-left, 1 top-right, 2 bottom-right, 3 bottom-left as printed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedMarker {
    /// Marker id in its dictionary.
    pub id: i32,
    /// Corner pixels (x, y) in the full image.
    pub corners_px: [(f64, f64); 4],
}

impl DetectedMarker {
    /// Mean of the four corners (px).
    pub fn centre_px(&self) -> (f64, f64) {
        let (mut x, mut y) = (0.0, 0.0);
        for c in &self.corners_px {
            x += c.0;
            y += c.1;
        }
        (x / 4.0, y / 4.0)
    }

    /// Mean edge length (px).
    pub fn side_px(&self) -> f64 {
        mean_side_px(&self.corners_px)
    }
}

/// Options of [`MarkerDetector`].
#[derive(Debug, Clone, Copy)]
pub struct DetectorOptions {
    /// Also detect markers printed with black and white swapped.
    pub inverted: bool,
    /// Markers whose pixel-level quad has a mean side below this (px of the full image)
    /// get sub-pixel corners: from the marker's edges (see [`crate::detect::edges`]),
    /// falling back to cornerSubPix for a marker too small for its edges to be measured
    /// (and, see `drop_untrusted`, for one whose edges cannot be trusted). Larger ones
    /// keep pixel-level corners. Infinite (the default): every marker refined; 0: none.
    /// A finite threshold is for calibration, whose marker corners only seed the ChArUco
    /// corners: a large marker's pixel-level corners seed them as well as refined ones, a
    /// small one's do not (at 960x540 they made the calibration's uncertainty 5x larger).
    pub refine_below_side_px: f64,
    /// Images whose larger side exceeds this many pixels are searched for markers at half
    /// resolution (4x less work); corners are then refined on the full-resolution image.
    pub half_res_above_px: i32,
    /// Drop a marker whose edges cannot be trusted ([`EdgeFit::Untrusted`]: blurred past
    /// what its border can hold, partly hidden) instead of refining its corners with
    /// cornerSubPix. On for measurements. (Calibration needs only the markers' ids and
    /// pixel-level corners to find the ChArUco corners, and does not refine them.)
    pub drop_untrusted: bool,
    /// Smallest marker perimeter as a fraction of the image's larger side (OpenCV
    /// minMarkerPerimeterRate); lower finds smaller markers, at some cost.
    pub min_perimeter_rate: f64,
    /// How far the edge profiles of small markers reach beyond their sides, into the
    /// white margin (cells; see [`crate::detect::edges::EdgeRefiner::set_outer_reach_cells`]);
    /// None (the default): as far as inside.
    pub edge_outer_reach_cells: Option<f64>,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        DetectorOptions {
            inverted: false,
            refine_below_side_px: f64::INFINITY,
            drop_untrusted: true,
            min_perimeter_rate: 0.02,
            half_res_above_px: i32::MAX,
            edge_outer_reach_cells: None,
        }
    }
}

/// An ArUco detector for one dictionary with reusable buffers.
pub struct MarkerDetector {
    dict: Ptr<Dictionary>,
    params: Ptr<DetectorParameters>,
    opts: DetectorOptions,
    corners: Vector<Vector<Point2f>>,
    ids: Vector<i32>,
    rejected: Vector<Vector<Point2f>>,
    refine_pts: Vector<Point2f>,
    small: Mat,
    edges: EdgeRefiner,
    camera: Option<crate::detect::rays::PointUndistorter>,
    out: Vec<DetectedMarker>,
    untrusted: Vec<i32>,
}

impl MarkerDetector {
    /// A detector for (a copy of) `dict` with the given options.
    pub fn new(dict: &Ptr<Dictionary>, opts: DetectorOptions) -> Result<Self> {
        let dict = Ptr::new(Dictionary::copy(dict)?);
        let mut params = DetectorParameters::create()?;
        params.set_detect_inverted_marker(opts.inverted);
        params.set_corner_refinement_method(aruco::CORNER_REFINE_NONE);
        params.set_min_marker_perimeter_rate(opts.min_perimeter_rate);
        let mut edges = EdgeRefiner::default();
        edges.set_outer_reach_cells(opts.edge_outer_reach_cells);
        Ok(MarkerDetector {
            dict,
            params,
            opts,
            corners: Vector::new(),
            ids: Vector::new(),
            rejected: Vector::new(),
            refine_pts: Vector::new(),
            small: Mat::default(),
            edges,
            camera: None,
            out: Vec::new(),
            untrusted: Vec::new(),
        })
    }

    /// The dictionary this detector reads.
    pub fn dictionary(&self) -> &Ptr<Dictionary> {
        &self.dict
    }

    /// Refines corners from the marker edges in the undistorted image of `camera` (see
    /// [`crate::detect::edges`]); without a camera the edges are fitted in the raw image.
    pub fn set_camera(&mut self, camera: &crate::model::camera::Camera) -> Result<()> {
        self.camera = Some(crate::detect::rays::PointUndistorter::new(camera)?);
        Ok(())
    }

    /// Ids of the markers the last [`MarkerDetector::detect`] found but dropped because
    /// their edges could not be trusted (see [`EdgeFit::Untrusted`]).
    pub fn untrusted_ids(&self) -> &[i32] {
        &self.untrusted
    }

    /// Sets the smallest adaptive threshold window OpenCV's search tries (px, odd, at least
    /// 3: OpenCV's default; the largest stays at 23, in steps of 10). A 3-px window only
    /// finds markers whose cells are a few pixels wide; where the marker's size is known
    /// to be larger, 13 saves a third of the thresholding and contour search.
    pub fn set_smallest_threshold_window_px(&mut self, px: i32) {
        self.params
            .set_adaptive_thresh_win_size_min(px.clamp(3, 23) | 1);
    }

    /// Mutable access to OpenCV's detector parameters, for callers that tune them.
    pub fn params_mut(&mut self) -> &mut Ptr<DetectorParameters> {
        &mut self.params
    }

    /// Detects markers in the 8-bit grey image `gray` (a full frame or a region of one),
    /// refines their corners and returns them with corners in full-image pixels, where
    /// `offset` is the position of `gray`'s top-left pixel in the full image.
    pub fn detect(&mut self, gray: &Mat, offset: (i32, i32)) -> Result<&[DetectedMarker]> {
        self.corners.clear();
        self.ids.clear();
        self.untrusted.clear();
        let half = self.find_quads(gray)?;
        self.out.clear();
        let cells = (self.dict.marker_size() + 2) as f64;
        for i in 0..self.ids.len() {
            let id = self.ids.get(i)?;
            let quad = self.corners.get(i)?;
            let mut c = [(0.0, 0.0); 4];
            for (k, p) in quad.iter().enumerate().take(4) {
                let q = scale_up(p, half);
                c[k] = (q.x as f64, q.y as f64);
            }
            if mean_side_px(&c) < self.opts.refine_below_side_px {
                match self.edge_corners(gray, c, cells, offset)? {
                    EdgeFit::Corners(e) => c = e,
                    // Blurred past what the edges can hold, or an edge hidden: not used.
                    EdgeFit::Untrusted if self.opts.drop_untrusted => {
                        self.untrusted.push(id);
                        continue;
                    }
                    EdgeFit::Untrusted | EdgeFit::Unmeasurable => {
                        c = self.subpix_corners(gray, &quad, half, cells)?;
                    }
                }
            }
            for p in &mut c {
                p.0 += offset.0 as f64;
                p.1 += offset.1 as f64;
            }
            self.out.push(DetectedMarker { id, corners_px: c });
        }
        Ok(&self.out)
    }

    /// OpenCV's marker search (pixel-level quads into `corners`, `ids`), at half
    /// resolution when `gray` is larger than `half_res_above_px`; returns whether it was.
    fn find_quads(&mut self, gray: &Mat) -> Result<bool> {
        let half = gray.cols().max(gray.rows()) > self.opts.half_res_above_px;
        let search = if half {
            opencv::imgproc::resize(
                gray,
                &mut self.small,
                Size::new(0, 0),
                0.5,
                0.5,
                opencv::imgproc::INTER_AREA,
            )?;
            &self.small
        } else {
            gray
        };
        aruco::detect_markers(
            search,
            &self.dict,
            &mut self.corners,
            &mut self.ids,
            &self.params,
            &mut self.rejected,
        )?;
        Ok(half)
    }

    /// Corners from the marker's edges, from the pixel-level quad `c` (pixels of `gray`)
    /// of a marker with `cells` cells per side.
    ///
    /// The first pass starts from OpenCV's pixel-level quad; then passes centred on the
    /// edges found by the one before, until the corners settle (two passes as a rule; a
    /// few more where blur put the start far off). Profiles are checked for flat ends once
    /// a pass starts on the edges, and only a checked pass gives the corners.
    fn edge_corners(
        &mut self,
        gray: &Mat,
        c: [(f64, f64); 4],
        cells: f64,
        offset: (i32, i32),
    ) -> Result<EdgeFit> {
        let mut from = c;
        let mut moved = f64::INFINITY;
        let mut fit = EdgeFit::Untrusted;
        for pass in 0..MAX_EDGE_PASSES {
            let check = moved < NEAR_EDGE_PX;
            let (off, cam) = if pass == 0 {
                ((0, 0), None)
            } else {
                (offset, self.camera.as_ref())
            };
            fit = self
                .edges
                .refine(gray, &from, cells as usize, off, cam, check)?;
            let EdgeFit::Corners(e) = fit else { break };
            moved = from
                .iter()
                .zip(&e)
                .map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1))
                .fold(0.0, f64::max);
            from = e;
            if check && moved < SETTLED_PX {
                break;
            }
            if !check && pass + 1 == MAX_EDGE_PASSES {
                fit = EdgeFit::Untrusted;
            }
        }
        Ok(fit)
    }

    /// Corners refined with cornerSubPix from OpenCV's `quad` (found at half resolution
    /// when `half`), in a window inside the border cell so the inner bits' edges stay out.
    fn subpix_corners(
        &mut self,
        gray: &Mat,
        quad: &Vector<Point2f>,
        half: bool,
        cells: f64,
    ) -> Result<[(f64, f64); 4]> {
        self.refine_pts.clear();
        for p in quad.iter() {
            self.refine_pts.push(scale_up(p, half));
        }
        let side = quad_side(&self.refine_pts);
        let win = ((0.5 * side / cells).floor() as i32).clamp(2, 12);
        refine_corners(gray, &mut self.refine_pts, win)?;
        let mut c = [(0.0, 0.0); 4];
        for (k, p) in self.refine_pts.iter().enumerate().take(4) {
            c[k] = (p.x as f64, p.y as f64);
        }
        Ok(c)
    }
}

/// A point found at half resolution (when `half`) in pixels of the full image.
fn scale_up(p: Point2f, half: bool) -> Point2f {
    if half {
        Point2f::new(2.0 * p.x + 0.5, 2.0 * p.y + 0.5)
    } else {
        p
    }
}

/// Corner movement (px) of a checked pass below which the edge refinement has settled
/// (the pass after a move this small changes the corners by hundredths of a pixel).
const SETTLED_PX: f64 = 0.1;

/// Corner movement (px) of the previous pass below which a pass counts as started on the
/// edges, and its profiles are checked for flat ends (OpenCV's pixel-level corners are
/// typically 1-2 px off; a blurred marker's several).
const NEAR_EDGE_PX: f64 = 3.0;

/// Most edge refinement passes for one marker.
const MAX_EDGE_PASSES: usize = 6;

fn quad_side(q: &Vector<Point2f>) -> f64 {
    let mut s = 0.0;
    for i in 0..4 {
        let (a, b) = (
            q.get(i).unwrap_or_default(),
            q.get((i + 1) % 4).unwrap_or_default(),
        );
        s += ((a.x - b.x) as f64).hypot((a.y - b.y) as f64);
    }
    s / 4.0
}

/// Refines corner points in place with OpenCV's cornerSubPix, half window `half_win` px,
/// iterating until the update is below 0.001 px.
pub fn refine_corners(gray: &Mat, pts: &mut Vector<Point2f>, half_win: i32) -> Result<()> {
    if pts.is_empty() {
        return Ok(());
    }
    let crit = TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        100,
        0.001,
    )?;
    opencv::imgproc::corner_sub_pix(
        gray,
        pts,
        Size::new(half_win, half_win),
        Size::new(-1, -1),
        crit,
    )?;
    Ok(())
}

/// Clamps a rectangle to the image bounds; `None` if nothing is left.
pub fn clamp_rect(r: Rect, width: i32, height: i32) -> Option<Rect> {
    let x0 = r.x.max(0);
    let y0 = r.y.max(0);
    let x1 = (r.x + r.width).min(width);
    let y1 = (r.y + r.height).min(height);
    (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}

/// The mean side (px) of a quad.
pub fn mean_side_px(c: &[(f64, f64); 4]) -> f64 {
    crate::numeric::polygon_mean_side(c)
}
