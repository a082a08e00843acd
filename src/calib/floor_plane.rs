//! The floor frame fitted jointly with sheets lying elsewhere on the floor:
//! `omnitrack ground ... REFERENCE --plane IMAGE...`.
//!
//! The reference image(s) fix the origin and the axes (the sheet's corner and edges, as in
//! [`super::floor_frame`]). Each plane image shows the same sheet lying flat somewhere else
//! on the floor, at an unknown place (x, y) and yaw. One least-squares fit (Levenberg-
//! Marquardt) runs over the floor pose (6: a small rotation about the camera's axes,
//! R' = exp(\[d\]x) R, and the translation of floor -> camera) and every plane image's
//! (x, y, yaw) (3 each), minimising all corners' reprojection errors through the camera's
//! own lens model. The far sheets pin the plane's tilt and height, which one sheet at the
//! origin leaves loose (the floor frame's uncertainty grows with the distance from it).
//!
//! Every image also has an edge offset e (m): each marker's square is fitted as grown by
//! e on every side (its corners moved 2 e along the diagonals). A real camera's blur
//! through a non-linear tone curve and sharpening moves a dark square's edges by a
//! fraction of a pixel, the same on every side: it leaves a marker's centre and yaw alone
//! but not its corners, and unmodelled it biases the floor's height (on the simulated UVC
//! camera at 4K, by millimetres). The sheet's
//! layout (its markers' centres) fixes the scale; e only takes up the squares' size.
//!
//! The pose covariance is the floor pose's marginal of sigma² (J^T J)^-1 (the placements'
//! uncertainty included), sigma² the residuals' sum of squares / (2 N - parameters); its
//! sensitivity to the intrinsics is the first six rows of -(J^T J)^-1 J^T J_i (the whole fit
//! re-solved with other intrinsics): both as in [`super::covariance`], which they reduce
//! to without plane images.
//!
//! May use `model` and `calib`'s own parts.

use crate::model::camera::{Camera, LensModel};
use crate::model::floor_frame::{FloorFrame, FloorFrameCovariance};
use anyhow::{bail, Result};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use opencv::core::{Point2f, Point3f, Vector};

/// The corners of one image of the sheet: in the sheet's frame (m, z = 0) and in the
/// image (px), the same order.
#[derive(Debug, Clone)]
pub struct SheetPoints {
    /// Image name (for messages).
    pub name: String,
    /// Corners in the sheet frame (m).
    pub sheet_m: Vec<(f64, f64)>,
    /// Per corner, how it moves when its marker's square grows by 2 m a side: its offset
    /// from the marker's centre over half the marker's size (R(yaw) (+-1, +-1)).
    pub outward: Vec<(f64, f64)>,
    /// The same corners in the image (px).
    pub image_px: Vec<(f64, f64)>,
    /// The sheet's face above the floor frame's z = 0 (m): its thickness.
    pub face_height_m: f64,
}

/// Where a plane image's sheet lies on the floor, as the joint fit found it.
#[derive(Debug, Clone)]
pub struct Placement {
    /// Image name.
    pub name: String,
    /// The sheet frame's origin in the floor frame (m).
    pub x_m: f64,
    /// The sheet frame's origin in the floor frame (m).
    pub y_m: f64,
    /// The sheet's x axis against the floor's (deg, counter-clockwise).
    pub yaw_deg: f64,
}

/// The floor frame and the plane images' placements.
#[derive(Debug, Clone)]
pub struct PlaneFit {
    /// The floor frame (its images: the references, then the plane images).
    pub ground: FloorFrame,
    /// One per plane image, in the order given.
    pub placements: Vec<Placement>,
    /// Every image's edge offset (m; references first, then plane images): how far each
    /// marker's edges were found outside the printed square (negative: inside), the
    /// camera's blur through its tone curve and sharpening moving the dark-light edges.
    pub edge_offset_m: Vec<f64>,
}

/// Largest tilt (deg) and height (m) of a plane image's sheet against the reference's
/// floor, solved on its own, before the joint fit: beyond them the sheet is not lying on
/// the same floor (or the camera file is another camera's).
const MAX_TILT_DEG: f64 = 3.0;
const MAX_HEIGHT_M: f64 = 0.03;

/// The current estimate: floor pose, placements (x m, y m, yaw rad) and every image's
/// edge offset (m; references first, then plane images).
#[derive(Clone)]
struct State {
    r: Matrix3<f64>,
    t: Vector3<f64>,
    placements: Vec<[f64; 3]>,
    edge_offset_m: Vec<f64>,
}

impl State {
    fn params(&self) -> usize {
        6 + 3 * self.placements.len() + self.edge_offset_m.len()
    }

    /// The state moved by `d` (local rotation, translation, placement increments, edge
    /// offset increments).
    fn moved(&self, d: &DVector<f64>) -> State {
        let rot = Rotation3::from_scaled_axis(Vector3::new(d[0], d[1], d[2])).into_inner();
        let off = 6 + 3 * self.placements.len();
        State {
            r: rot * self.r,
            t: self.t + Vector3::new(d[3], d[4], d[5]),
            placements: self
                .placements
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    [
                        p[0] + d[6 + 3 * k],
                        p[1] + d[7 + 3 * k],
                        p[2] + d[8 + 3 * k],
                    ]
                })
                .collect(),
            edge_offset_m: self
                .edge_offset_m
                .iter()
                .enumerate()
                .map(|(i, e)| e + d[off + i])
                .collect(),
        }
    }
}

/// A corner of `img` with its marker's square grown by `edge_offset_m` on each side.
fn grown(img: &SheetPoints, i: usize, edge_offset_m: f64) -> (f64, f64) {
    let (p, o) = (img.sheet_m[i], img.outward[i]);
    (p.0 + edge_offset_m * o.0, p.1 + edge_offset_m * o.1)
}

/// A sheet-frame point in the floor frame, the sheet's face `z_m` above the floor:
/// `placement` None for the reference.
fn to_floor(p: (f64, f64), placement: Option<&[f64; 3]>, z_m: f64) -> Vector3<f64> {
    match placement {
        None => Vector3::new(p.0, p.1, z_m),
        Some(&[x, y, yaw]) => {
            let (s, c) = yaw.sin_cos();
            Vector3::new(x + c * p.0 - s * p.1, y + s * p.0 + c * p.1, z_m)
        }
    }
}

/// Every image with its placement index (None: a reference).
fn images<'a>(
    reference: &'a [SheetPoints],
    planes: &'a [SheetPoints],
) -> impl Iterator<Item = (&'a SheetPoints, Option<usize>)> {
    reference
        .iter()
        .map(|r| (r, None))
        .chain(planes.iter().enumerate().map(|(k, p)| (p, Some(k))))
}

/// Residuals (projection - image, px; u and v interleaved) of every corner of every image.
fn residuals(
    cam: &Camera,
    s: &State,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
    out: &mut Vec<f64>,
) {
    out.clear();
    for (n, (img, k)) in images(reference, planes).enumerate() {
        let pl = k.map(|k| &s.placements[k]);
        for (i, q) in img.image_px.iter().enumerate() {
            let p = grown(img, i, s.edge_offset_m[n]);
            let x = s.r * to_floor(p, pl, img.face_height_m) + s.t;
            let (u, v) = cam.project_camera_point(&x);
            out.push(u - q.0);
            out.push(v - q.1);
        }
    }
}

/// The Jacobian of [`residuals`] over the local parameters at `s` (central differences of
/// 1e-6 rad and m).
fn jacobian(
    cam: &Camera,
    s: &State,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
    rows: usize,
) -> DMatrix<f64> {
    let n = s.params();
    let h = 1e-6;
    let mut j = DMatrix::<f64>::zeros(rows, n);
    let (mut a, mut b) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
    for c in 0..n {
        let mut d = DVector::<f64>::zeros(n);
        d[c] = h;
        residuals(cam, &s.moved(&d), reference, planes, &mut a);
        d[c] = -h;
        residuals(cam, &s.moved(&d), reference, planes, &mut b);
        for r in 0..rows {
            j[(r, c)] = (a[r] - b[r]) / (2.0 * h);
        }
    }
    j
}

/// Levenberg-Marquardt from `start` until the cost stops falling; the solution and its
/// residuals.
fn minimise(
    cam: &Camera,
    start: State,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
) -> (State, Vec<f64>) {
    let mut s = start;
    let mut res = Vec::new();
    residuals(cam, &s, reference, planes, &mut res);
    let mut cost: f64 = res.iter().map(|r| r * r).sum();
    let mut lambda = 1e-3;
    let mut trial = Vec::new();
    for _ in 0..100 {
        let j = jacobian(cam, &s, reference, planes, res.len());
        let jt = j.transpose();
        let g = &jt * DVector::from_column_slice(&res);
        let n = &jt * &j;
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = n.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * n[(i, i)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let next = s.moved(&step);
            residuals(cam, &next, reference, planes, &mut trial);
            let c: f64 = trial.iter().map(|r| r * r).sum();
            if c < cost {
                let rel = (cost - c) / cost.max(1e-300);
                s = next;
                std::mem::swap(&mut res, &mut trial);
                cost = c;
                lambda = (lambda * 0.1).max(1e-12);
                improved = rel > 1e-12;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (s, res)
}

/// The starting placement of a plane image: the sheet solved on its own (as `check` does
/// without a floor), expressed in the reference's floor frame; refused when it is not lying
/// on that floor.
fn start_placement(cam: &Camera, floor: &FloorFrame, img: &SheetPoints) -> Result<[f64; 3]> {
    let (obj, px) = cv_points(img, None, 0.0, 0.0);
    if obj.len() < 8 {
        bail!(
            "{}: only {} sheet marker corners found; a plane image needs at least two markers",
            img.name,
            obj.len()
        );
    }
    let own = super::floor_frame::solve_ground(cam, &obj, &px, &[obj.len()])?;
    let r = floor.r_floor_to_camera.transpose() * own.r_floor_to_camera;
    let t =
        floor.r_floor_to_camera.transpose() * (own.t_floor_to_camera_m - floor.t_floor_to_camera_m);
    let tilt_deg = r[(2, 2)].clamp(-1.0, 1.0).acos().to_degrees();
    if tilt_deg > MAX_TILT_DEG || (t.z - img.face_height_m).abs() > MAX_HEIGHT_M {
        bail!(
            "{}: the sheet is tilted {tilt_deg:.1} deg and lies {:.0} mm off the reference's floor: a plane image must show the sheet lying flat on the same floor, the camera not moved",
            img.name,
            (t.z - img.face_height_m) * 1000.0
        );
    }
    Ok([t.x, t.y, r[(1, 0)].atan2(r[(0, 0)])])
}

/// OpenCV points of one image, its corners placed on the floor by `placement` (None: as
/// they are), `z_m` above it, their markers grown by `edge_offset_m` a side.
fn cv_points(
    img: &SheetPoints,
    placement: Option<&[f64; 3]>,
    z_m: f64,
    edge_offset_m: f64,
) -> (Vector<Point3f>, Vector<Point2f>) {
    let obj = (0..img.sheet_m.len())
        .map(|i| {
            let f = to_floor(grown(img, i, edge_offset_m), placement, z_m);
            Point3f::new(f.x as f32, f.y as f32, f.z as f32)
        })
        .collect();
    let px = img
        .image_px
        .iter()
        .map(|q| Point2f::new(q.0 as f32, q.1 as f32))
        .collect();
    (obj, px)
}

/// Fits the floor frame to the reference image(s) (the sheet at the floor frame's origin)
/// and the plane images (the sheet lying elsewhere on the floor) together, with every
/// image's edge offset; started from the reference's solvePnP.
pub fn fit_floor_with_planes(
    cam: &Camera,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
) -> Result<PlaneFit> {
    let mut obj = Vector::<Point3f>::new();
    let mut px = Vector::<Point2f>::new();
    let mut ends = Vec::new();
    for r in reference {
        let (o, p) = cv_points(r, None, r.face_height_m, 0.0);
        obj.extend(o);
        px.extend(p);
        ends.push(obj.len());
    }
    let floor = super::floor_frame::solve_ground(cam, &obj, &px, &ends)?;
    let start = State {
        r: floor.r_floor_to_camera,
        t: floor.t_floor_to_camera_m,
        placements: planes
            .iter()
            .map(|p| start_placement(cam, &floor, p))
            .collect::<Result<_>>()?,
        edge_offset_m: vec![0.0; reference.len() + planes.len()],
    };
    let (s, res) = minimise(cam, start, reference, planes);
    let ground = floor_frame_of(cam, &s, reference, planes, &res)?;
    let placements = planes
        .iter()
        .zip(&s.placements)
        .map(|(p, q)| Placement {
            name: p.name.clone(),
            x_m: q[0],
            y_m: q[1],
            yaw_deg: q[2].to_degrees(),
        })
        .collect();
    Ok(PlaneFit {
        ground,
        placements,
        edge_offset_m: s.edge_offset_m,
    })
}

/// The floor frame of the solution `s`: per-image errors and the covariance.
fn floor_frame_of(
    cam: &Camera,
    s: &State,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
    res: &[f64],
) -> Result<FloorFrame> {
    let rms =
        |r: &[f64]| (r.iter().map(|e| e * e).sum::<f64>() / (r.len() / 2).max(1) as f64).sqrt();
    let mut image_reprojection_px = Vec::new();
    let mut start = 0;
    for (img, _) in images(reference, planes) {
        let end = start + 2 * img.sheet_m.len();
        image_reprojection_px.push(rms(&res[start..end]));
        start = end;
    }
    let ground = FloorFrame {
        r_floor_to_camera: s.r,
        t_floor_to_camera_m: s.t,
        reprojection_px: rms(res),
        points: res.len() / 2,
        images: reference.len() + planes.len(),
        image_reprojection_px,
        pose_cov: pose_covariance(cam, s, reference, planes, res)?,
        camera_intrinsics: Some(cam.intrinsics_record()),
    };
    if ground.camera_centre_m().z <= 0.0 {
        bail!(
            "the floor frame puts the camera below the floor (reprojection {:.2} px): a sheet seen from its back, or images that disagree",
            ground.reprojection_px
        );
    }
    Ok(ground)
}

/// The floor pose's covariance (its marginal over the placements) and its sensitivity to
/// the intrinsics; None for the fisheye model (no intrinsics Jacobian in OpenCV 4.6) or a
/// degenerate fit.
fn pose_covariance(
    cam: &Camera,
    s: &State,
    reference: &[SheetPoints],
    planes: &[SheetPoints],
    res: &[f64],
) -> Result<Option<FloorFrameCovariance>> {
    let dof = res.len() as f64 - s.params() as f64;
    if cam.model == LensModel::Fisheye || dof <= 0.0 {
        return Ok(None);
    }
    let j = jacobian(cam, s, reference, planes, res.len());
    let Some(ni) = (j.transpose() * &j).try_inverse() else {
        return Ok(None);
    };
    let var = res.iter().map(|r| r * r).sum::<f64>() / dof;
    // d(projections)/d(intrinsics) at the solution: every corner placed on the floor.
    let mut obj = Vector::<Point3f>::new();
    let mut px = Vector::<Point2f>::new();
    for (n, (img, k)) in images(reference, planes).enumerate() {
        let pl = k.map(|k| &s.placements[k]);
        let (o, p) = cv_points(img, pl, img.face_height_m, s.edge_offset_m[n]);
        obj.extend(o);
        px.extend(p);
    }
    let (rvec, tvec) = super::floor_frame::cv_pose(&s.r, &s.t)?;
    let (jp, _) = super::covariance::projection_jacobian(cam, &obj, &px, &rvec, &tvec)?;
    let ji = jp.columns(6, jp.ncols() - 6).into_owned();
    let sens = -(&ni * j.transpose() * ji);
    Ok(Some(FloorFrameCovariance {
        pose: ni.view((0, 0), (6, 6)) * var,
        intrinsics_sensitivity: sens.rows(0, 6).into_owned(),
    }))
}
