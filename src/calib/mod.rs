//! ChArUco camera calibration: gathering views from images, folders and videos, corner
//! detection (in parallel), view rejection, OpenCV calibration with iterative outlier
//! rejection, k-fold held-out error, coverage and the warnings an expert would give.
//!
//! # Pipeline
//! 1. Every view: ArUco markers of the board's dictionary (restricted to the board's ids,
//!    inverted markers allowed when the board is; in images over 2000 px searched at half
//!    resolution, only in the board's region located at quarter resolution, corners
//!    refined on the full image), then interpolateCornersCharuco for
//!    the set of visible corners. Each ChArUco corner is then started at the midpoint of
//!    the two marker corners flanking it (OpenCV 4.6's homography interpolation misses by
//!    pixels where the lens distorts, and its own refinement stops at 0.1 px) and refined
//!    with cornerSubPix to 0.001 px, in a window that stays inside the white margin
//!    between square corner and marker.
//! 2. Views with too few corners, or collinear ones, are rejected with the reason.
//! 3. Calibration (OpenCV calibrateCamera, or fisheye::calibrate), each fit run again from
//!    its own result until the RMS stops falling (OpenCV's optimiser can stop short of the
//!    minimum). Then, repeatedly, the view with the largest per-view RMS is dropped if it
//!    exceeds max(`outlier_factor` x median per-view RMS, median + 0.1 px), and the camera is
//!    recalibrated, so one bad detection cannot ruin the result.
//! 4. k-fold cross-validation: the camera is recalibrated without each fold, and the
//!    held-out views are posed (solvePnP) with those intrinsics; the RMS of their
//!    residuals is the held-out error, the honest estimate of the reprojection error.
//!
//! # Parts
//! - [`views`]: reading views (images, video frames), detecting the board's ChArUco
//!   corners in each, and rejecting views at detection (steps 1 and 2);
//! - [`fit`]: the OpenCV fit, outlier rejection, the k3 choice, and the camera from the
//!   fit (step 3);
//! - [`validate`]: held-out error, pose residuals, coverage and the expert's warnings
//!   (step 4);
//! - [`report`]: what a calibration returns and writes (report.json);
//! - [`covariance`]: the covariances of the intrinsics and of the floor frame, from the
//!   fits' Jacobians (camera.yaml's `intrinsics_covariance`, ground.yaml's
//!   `pose_covariance`);
//! - [`floor_frame`]: the floor frame from a sheet or board;
//! - [`floor_plane`]: the floor frame fitted jointly with sheets lying elsewhere on the
//!   floor (`ground --plane`);
//! - [`undistort`]: undistortion of images and videos.
//!
//! Callers use the re-exports here (`crate::calib::detect_view`, ...). May use `io`,
//! `model` and `detect`.

pub mod covariance;
pub mod fit;
pub mod floor_frame;
pub mod floor_plane;
pub mod report;
pub mod undistort;
pub mod validate;
pub mod views;

pub use fit::{calibrate_inputs, calibrate_views, MIN_VIEWS};
pub use report::{CalibReport, Calibration, StdIntrinsics, ViewReport};
pub use validate::coverage;
pub use views::{detect_all, detect_view, read_video_frames, RejectedView, View};

use crate::model::camera::LensModel;

/// Options of a calibration run.
#[derive(Debug, Clone)]
pub struct CalibOptions {
    /// Lens model to fit.
    pub model: LensModel,
    /// Keep k3 at zero (standard model).
    pub fix_k3: bool,
    /// Use every N-th frame of videos.
    pub every: usize,
    /// At most this many frames per video, spread evenly over it.
    pub max_views: usize,
    /// Views with fewer ChArUco corners are rejected.
    pub min_corners: usize,
    /// Outlier views: per-view RMS above this factor times the median are dropped.
    pub outlier_factor: f64,
    /// Folds of the held-out error (0 = skip).
    pub folds: usize,
    /// Standard model: when k3 comes out unconstrained by the views and fixing it at 0
    /// costs (almost) nothing in RMS, refit with k3 = 0 and say so.
    pub auto_fix_k3: bool,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            model: LensModel::Standard,
            fix_k3: false,
            every: 1,
            max_views: 80,
            min_corners: 8,
            outlier_factor: 3.0,
            folds: 5,
            auto_fix_k3: true,
            progress: false,
        }
    }
}
