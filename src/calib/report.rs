//! What a calibration returns: the camera with its report (report.json): the fit's
//! figures, every view used and rejected, the held-out error, coverage and warnings.

use crate::calib::fit::Fit;
use crate::calib::views::{RejectedView, View};
use crate::calib::CalibOptions;
use crate::model::camera::{mat_to_vec, Camera, LensModel};
use anyhow::Result;
use serde::Serialize;
use std::path::Path;

/// Per-view figures of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct ViewReport {
    /// Input name.
    pub input: String,
    /// Corners used.
    pub corners: usize,
    /// RMS reprojection error of this view (px).
    pub rms_px: f64,
}

/// Everything `calibrate` reports (report.json).
#[derive(Debug, Clone, Serialize)]
pub struct CalibReport {
    /// Image width (px).
    pub image_width: u32,
    /// Image height (px).
    pub image_height: u32,
    /// Lens model.
    pub model: LensModel,
    /// Camera matrix, rows.
    pub camera_matrix: [[f64; 3]; 3],
    /// Distortion coefficients (OpenCV order).
    pub dist_coeffs: Vec<f64>,
    /// RMS reprojection error over all used corners (px).
    pub rms_px: f64,
    /// Number of views used.
    pub views_used: usize,
    /// Views left out, with reasons.
    pub views_rejected: Vec<RejectedView>,
    /// Per-view RMS of the used views.
    pub per_view: Vec<ViewReport>,
    /// Standard deviations of fx, fy, cx, cy (px) and of the distortion coefficients, from
    /// OpenCV's covariance estimate (absent for the fisheye model).
    pub std_intrinsics: Option<StdIntrinsics>,
    /// Held-out (k-fold cross-validated) reprojection error (px).
    pub holdout_rms_px: Option<f64>,
    /// Folds used for the held-out error.
    pub holdout_folds: usize,
    /// Share of the cells of an 8 x 6 grid over the image that hold corners (0..1).
    pub coverage: f64,
    /// What a calibration expert would point out.
    pub warnings: Vec<String>,
    /// The standard uncertainty this calibration gives a measured position and heading
    /// at the field's centre and corners (filled by `omnitrack calibrate --report`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stand_uncertainty: Option<StandUncertainty>,
}

/// The stand's uncertainty from a calibration: at the field's centre and corners, for an
/// assumed floor frame and marker.
#[derive(Debug, Clone, Serialize)]
pub struct StandUncertainty {
    /// The floor frame assumed: a ground.yaml, or the nominal stand.
    pub floor_frame: String,
    /// The marker assumed (size and height).
    pub marker: String,
    /// Centre first, then the corners (0, 0), (w, 0), (w, h), (0, h).
    pub points: Vec<PointUncertainty>,
}

/// The standard uncertainty of P measured at one floor point.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PointUncertainty {
    /// Floor x (m).
    pub x_m: f64,
    /// Floor y (m).
    pub y_m: f64,
    /// Radial standard uncertainty of the position (mm).
    pub sigma_xy_mm: f64,
    /// Standard uncertainty of the heading (deg).
    pub sigma_phi_deg: f64,
}

/// Standard deviations of the intrinsics.
#[derive(Debug, Clone, Serialize)]
pub struct StdIntrinsics {
    /// Std of fx (px).
    pub fx: f64,
    /// Std of fy (px).
    pub fy: f64,
    /// Std of cx (px).
    pub cx: f64,
    /// Std of cy (px).
    pub cy: f64,
    /// Std of each distortion coefficient.
    pub dist: Vec<f64>,
}

/// Result of a calibration: the camera and its report.
pub struct Calibration {
    /// The calibrated camera.
    pub camera: Camera,
    /// The report.
    pub report: CalibReport,
}

/// The report of the final fit `f` of the `used` views (camera from that fit), without
/// warnings.
pub(crate) fn calib_report(
    camera: &Camera,
    f: &Fit,
    used: &[&View],
    rejected: Vec<RejectedView>,
    holdout: Option<f64>,
    coverage: f64,
    opts: &CalibOptions,
) -> CalibReport {
    let kv = mat_to_vec(&f.k);
    let n_coeffs = opts.model.n_coeffs();
    let std_intrinsics = f.std_int.as_ref().map(|s| StdIntrinsics {
        fx: s[0],
        fy: s[1],
        cx: s[2],
        cy: s[3],
        dist: s[4..4 + n_coeffs.min(s.len().saturating_sub(4))].to_vec(),
    });
    CalibReport {
        image_width: camera.width,
        image_height: camera.height,
        model: opts.model,
        camera_matrix: [
            [kv[0], kv[1], kv[2]],
            [kv[3], kv[4], kv[5]],
            [kv[6], kv[7], kv[8]],
        ],
        dist_coeffs: camera.dist.clone(),
        rms_px: f.rms,
        views_used: used.len(),
        views_rejected: rejected,
        per_view: used
            .iter()
            .zip(&f.per_view_rms)
            .map(|(v, &r)| ViewReport {
                input: v.name.clone(),
                corners: v.ids.len(),
                rms_px: r,
            })
            .collect(),
        std_intrinsics,
        holdout_rms_px: holdout,
        holdout_folds: if holdout.is_some() { opts.folds } else { 0 },
        coverage,
        warnings: vec![],
        stand_uncertainty: None,
    }
}

impl CalibReport {
    /// Writes report.json into the output set.
    pub fn save(&self, set: &crate::io::OutputSet, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        set.write(path, text.as_bytes())
    }
}
