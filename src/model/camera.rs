//! The camera model: pinhole intrinsics plus OpenCV lens distortion (standard 5-coefficient,
//! rational 8-coefficient, or fisheye), its camera.yaml file (OpenCV FileStorage, written
//! and read through OpenCV itself), and undistortion of pixel points into normalized rays.
//!
//! # Model
//! A point (X, Y, Z) in the camera frame (x right, y down, z forward along the optical
//! axis) has normalized coordinates x = X/Z, y = Y/Z. The lens maps them to distorted
//! normalized coordinates (x_d, y_d) and the pixel is u = fx x_d + cx, v = fy y_d + cy,
//! with pixel centres at integer coordinates (OpenCV's convention).
//!
//! - standard / rational (coefficients in OpenCV's order k1 k2 p1 p2 k3, then k4 k5 k6):
//!   with r^2 = x^2 + y^2, the radial factor is
//!   (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6), and
//!   x_d = x radial + 2 p1 x y + p2 (r^2 + 2 x^2), y_d = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y.
//! - fisheye: theta = atan(r), and with
//!   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//!   x_d = x theta_d / r, y_d = y theta_d / r.
//!
//! Whole frames are never undistorted in the measurement path: only the detected corner
//! points are, with OpenCV's iterative point undistortion run to convergence.

use anyhow::{anyhow, bail, Context, Result};
use opencv::core::{self, FileStorage, Mat, Vector};
use opencv::prelude::*;
use std::path::Path;

/// Which lens distortion model a camera uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LensModel {
    /// OpenCV's default model: k1 k2 p1 p2 k3.
    Standard,
    /// OpenCV's rational model: k1 k2 p1 p2 k3 k4 k5 k6.
    Rational,
    /// OpenCV's fisheye (equidistant, Kannala-Brandt) model: k1 k2 k3 k4.
    Fisheye,
}

impl LensModel {
    /// The name stored in camera.yaml's `model` key.
    pub fn name(self) -> &'static str {
        match self {
            LensModel::Standard => "standard",
            LensModel::Rational => "rational",
            LensModel::Fisheye => "fisheye",
        }
    }

    /// Number of distortion coefficients of the model.
    pub fn n_coeffs(self) -> usize {
        match self {
            LensModel::Standard => 5,
            LensModel::Rational => 8,
            LensModel::Fisheye => 4,
        }
    }

    /// Parses a model name as stored in camera.yaml.
    pub fn from_name(s: &str) -> Option<LensModel> {
        match s {
            "standard" => Some(LensModel::Standard),
            "rational" => Some(LensModel::Rational),
            "fisheye" => Some(LensModel::Fisheye),
            _ => None,
        }
    }
}

/// A calibrated camera: image size, intrinsics (pixels) and distortion coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Distortion coefficients in OpenCV's order for `model`.
    pub dist: Vec<f64>,
    /// Distortion model.
    pub model: LensModel,
    /// RMS reprojection error of the calibration that produced this camera (px); 0 for a
    /// camera that was not calibrated (e.g. the simulator's true camera).
    pub rms_px: f64,
    /// Covariance of the intrinsics [fx, fy, cx, cy, dist...] from the calibration's
    /// Jacobian (px², ...; fixed parameters have zero rows), camera.yaml's
    /// `intrinsics_covariance`; `None` when unknown (older files, fisheye, the
    /// simulator's true camera).
    pub intrinsics_cov: Option<nalgebra::DMatrix<f64>>,
    /// Rolling shutter: the time from reading the first image row to reading the last
    /// (s), camera.yaml's `readout_s`; 0 (or absent) for a global shutter. Row y is read
    /// `readout_s * y / (height - 1)` after the frame's time stamp.
    pub readout_s: f64,
}

impl Camera {
    /// What a floor frame records of the camera it was found with: width, height, fx, fy,
    /// cx, cy and the distortion coefficients (not `readout_s`, which `readout --write`
    /// may add to the same calibration).
    pub fn intrinsics_record(&self) -> Vec<f64> {
        [
            self.width as f64,
            self.height as f64,
            self.fx,
            self.fy,
            self.cx,
            self.cy,
        ]
        .into_iter()
        .chain(self.dist.iter().copied())
        .collect()
    }

    /// The 3x3 camera matrix as an OpenCV Mat (CV_64F).
    pub fn camera_matrix(&self) -> Result<Mat> {
        Ok(Mat::from_slice_2d(&[
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ])?)
    }

    /// The distortion coefficients as a 1xN OpenCV Mat (CV_64F).
    pub fn dist_coeffs(&self) -> Result<Mat> {
        Ok(Mat::from_slice(&self.dist)?.try_clone()?)
    }

    /// Maps normalized undistorted coordinates (x = X/Z, y = Y/Z) to distorted normalized
    /// coordinates (x_d, y_d) with this camera's lens model.
    pub fn distort_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        let k = |i: usize| self.dist.get(i).copied().unwrap_or(0.0);
        match self.model {
            LensModel::Standard | LensModel::Rational => {
                let r2 = x * x + y * y;
                let r4 = r2 * r2;
                let r6 = r4 * r2;
                let num = 1.0 + k(0) * r2 + k(1) * r4 + k(4) * r6;
                let den = 1.0 + k(5) * r2 + k(6) * r4 + k(7) * r6;
                let radial = num / den;
                let (p1, p2) = (k(2), k(3));
                (
                    x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
                )
            }
            LensModel::Fisheye => {
                let r = (x * x + y * y).sqrt();
                if r < 1e-12 {
                    return (x, y);
                }
                let th = r.atan();
                let t2 = th * th;
                let thd = th * (1.0 + t2 * (k(0) + t2 * (k(1) + t2 * (k(2) + t2 * k(3)))));
                let s = thd / r;
                (x * s, y * s)
            }
        }
    }

    /// Projects normalized undistorted coordinates to a pixel (u, v).
    pub fn project_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        let (xd, yd) = self.distort_normalized(x, y);
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// Projects a point given in the camera frame (metres, z > 0) to a pixel.
    pub fn project_camera_point(&self, p: &nalgebra::Vector3<f64>) -> (f64, f64) {
        self.project_normalized(p.x / p.z, p.y / p.z)
    }

    /// Writes camera.yaml through OpenCV's FileStorage (readable by cv::FileStorage and
    /// Python's cv2.FileStorage), into the output set.
    pub fn save(&self, set: &crate::io::OutputSet, path: &Path) -> Result<()> {
        let tmp = set.temp_file(path)?;
        {
            let name = tmp.path().to_string_lossy().to_string();
            let mut fs = FileStorage::new(&name, core::FileStorage_Mode::WRITE as i32, "")
                .with_context(|| format!("{}: cannot open for writing", path.display()))?;
            fs.write_mat("camera_matrix", &self.camera_matrix()?)?;
            fs.write_mat(
                "distortion_coefficients",
                &Mat::from_slice_2d(&[self.dist.as_slice()])?,
            )?;
            fs.write_i32("image_width", self.width as i32)?;
            fs.write_i32("image_height", self.height as i32)?;
            fs.write_f64("rms_px", self.rms_px)?;
            fs.write_str("model", self.model.name())?;
            if let Some(c) = &self.intrinsics_cov {
                // Symmetric as written (a fit's inverse is so only to rounding).
                write_matrix(&mut fs, "intrinsics_covariance", &symmetric(c))?;
            }
            if self.readout_s != 0.0 {
                fs.write_f64("readout_s", self.readout_s)?;
            }
            fs.release()?;
        }
        tmp.commit()
    }

    /// Writes `readout_s` into the YAML camera file `path` through `set`, changing that
    /// one line (added at the end when absent) and keeping every other byte: comments,
    /// fields omnitrack does not read. The new text is read back before it replaces the
    /// file: refused unless it loads as this camera with the new read-out time.
    pub fn write_readout_s(&self, set: &crate::io::OutputSet, path: &Path) -> Result<()> {
        let text = readout_file_text(path)?;
        let line = format!("readout_s: {:.17e}", self.readout_s);
        let mut found = false;
        let mut out: Vec<String> = text
            .lines()
            .map(|l| {
                if l.starts_with("readout_s:") && !found {
                    found = true;
                    line.clone()
                } else {
                    l.to_string()
                }
            })
            .collect();
        if !found {
            out.push(line);
        }
        let new = out.join("\n") + "\n";
        let check = tempfile::Builder::new()
            .suffix(".yaml")
            .tempfile()
            .with_context(|| format!("{}: cannot check the new text", path.display()))?;
        std::fs::write(check.path(), &new)?;
        let back = Camera::load(check.path()).map_err(|e| {
            anyhow!(
                "{}: the file with readout_s does not read back: {e:#}",
                path.display()
            )
        })?;
        if back.readout_s != self.readout_s || back.intrinsics_record() != self.intrinsics_record()
        {
            bail!(
                "{}: the file with readout_s does not read back as the same camera",
                path.display()
            );
        }
        set.write(path, new.as_bytes())
    }

    /// Reads camera.yaml (OpenCV FileStorage YAML/XML/JSON). Errors name the file and the
    /// missing or malformed field.
    pub fn load(path: &Path) -> Result<Camera> {
        let fs = open_storage(path)?;
        let p = path.display();
        let k = read_mat(&fs, path, "camera_matrix")?;
        if k.rows() != 3 || k.cols() != 3 {
            bail!(
                "{p}: field `camera_matrix` must be 3x3, found {}x{}",
                k.rows(),
                k.cols()
            );
        }
        let dist_m = read_mat(&fs, path, "distortion_coefficients")?;
        let dist: Vec<f64> = mat_to_vec(&dist_m);
        let width = read_int(&fs, path, "image_width")?;
        let height = read_int(&fs, path, "image_height")?;
        let model = match node(&fs, "model")? {
            Some(n) => {
                let s = n.to_string()?;
                LensModel::from_name(&s).ok_or_else(|| {
                    anyhow!("{p}: field `model`: unknown model `{s}` (expected standard, rational or fisheye)")
                })?
            }
            None => match dist.len() {
                4 => LensModel::Fisheye,
                8 | 12 | 14 => LensModel::Rational,
                _ => LensModel::Standard,
            },
        };
        let rms_px = match node(&fs, "rms_px")? {
            Some(n) => n.real()?,
            None => 0.0,
        };
        let readout_s = match node(&fs, "readout_s")? {
            Some(n) => n.real()?,
            None => 0.0,
        };
        let at = |r: usize, c: usize| k_at(&k, r, c);
        let off = [(0, 1), (1, 0), (2, 0), (2, 1)]
            .into_iter()
            .find(|&(r, c)| at(r, c) != 0.0)
            .or((at(2, 2) != 1.0).then_some((2, 2)));
        if let Some((r, c)) = off {
            bail!(
                "{p}: field `camera_matrix`: {} at row {}, column {}: omnitrack's camera has no skew and the last row 0 0 1 (OpenCV's calibration gives none), and would ignore it",
                at(r, c),
                r + 1,
                c + 1
            );
        }
        let cam = Camera {
            width: positive(width, path, "image_width")?,
            height: positive(height, path, "image_height")?,
            fx: at(0, 0),
            fy: at(1, 1),
            cx: at(0, 2),
            cy: at(1, 2),
            dist,
            model,
            rms_px,
            intrinsics_cov: None,
            readout_s,
        };
        let n = 4 + cam.dist.len();
        let cov = read_optional_matrix(&fs, path, "intrinsics_covariance", n, n)?;
        if let Some(c) = &cov {
            // Standard deviations no calibration can have: the image's size for fx, fy,
            // cx, cy (px), 10 for a distortion coefficient.
            let side = f64::from(cam.width.max(cam.height));
            let limits: Vec<f64> = (0..n).map(|i| if i < 4 { side } else { 10.0 }).collect();
            check_covariance(path, "intrinsics_covariance", c, &limits)?;
        }
        let cam = Camera {
            intrinsics_cov: cov,
            ..cam
        };
        cam.validate().with_context(|| format!("{p}"))?;
        Ok(cam)
    }

    /// Checks that the parameters describe a usable camera.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                bail!("field `camera_matrix`: {name} = {v} must be a positive number");
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                bail!("field `camera_matrix`: {name} is not finite");
            }
        }
        if self.dist.iter().any(|v| !v.is_finite()) {
            bail!("field `distortion_coefficients`: contains a non-finite value");
        }
        if !(self.rms_px.is_finite() && (0.0..=1000.0).contains(&self.rms_px)) {
            bail!(
                "field `rms_px`: {} px is not a calibration's RMS reprojection error (0 to 1000 px)",
                self.rms_px
            );
        }
        if !(self.readout_s.is_finite() && (0.0..=1.0).contains(&self.readout_s)) {
            bail!(
                "field `readout_s`: {} s is not a rolling shutter's read-out time (0 to 1 s; 0 = global shutter)",
                self.readout_s
            );
        }
        let n = self.model.n_coeffs();
        let ok = match self.model {
            LensModel::Fisheye => self.dist.len() == 4,
            LensModel::Standard => self.dist.len() >= 4 && self.dist.len() <= 5,
            LensModel::Rational => self.dist.len() == 8,
        };
        if !ok {
            bail!(
                "field `distortion_coefficients`: model `{}` takes {n} coefficients, found {}",
                self.model.name(),
                self.dist.len()
            );
        }
        Ok(())
    }
}

fn k_at(k: &Mat, r: usize, c: usize) -> f64 {
    k.at_2d::<f64>(r as i32, c as i32)
        .copied()
        .unwrap_or(f64::NAN)
}

/// Writes a matrix field (CV_64F) to a FileStorage.
pub fn write_matrix(fs: &mut FileStorage, key: &str, m: &nalgebra::DMatrix<f64>) -> Result<()> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect();
    fs.write_mat(key, &Mat::from_slice_2d(&rows)?)?;
    Ok(())
}

/// Reads an optional `rows` x `cols` matrix field (absent: `None`); a field of another
/// shape or with non-finite values is an error naming the file and the field.
pub fn read_optional_matrix(
    fs: &FileStorage,
    path: &Path,
    key: &str,
    rows: usize,
    cols: usize,
) -> Result<Option<nalgebra::DMatrix<f64>>> {
    if node(fs, key)?.is_none() {
        return Ok(None);
    }
    let m = read_mat(fs, path, key)?;
    if m.rows() as usize != rows || m.cols() as usize != cols {
        bail!(
            "{}: field `{key}` must be {rows}x{cols}, found {}x{}",
            path.display(),
            m.rows(),
            m.cols()
        );
    }
    Ok(Some(nalgebra::DMatrix::from_row_slice(
        rows,
        cols,
        &mat_to_vec(&m),
    )))
}

/// `(c + c^T) / 2`: a covariance computed as an inverse is symmetric only to rounding.
pub fn symmetric(c: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    (c + c.transpose()) * 0.5
}

/// Relative asymmetry a covariance read from a file may have (of sqrt(c_ii c_jj)): what
/// rounding to single precision (7 digits) or a numerically inverted matrix leaves.
const SYMMETRY_TOLERANCE: f64 = 1e-6;

/// Checks a covariance read from `path`'s field `key`: finite, symmetric, positive
/// semi-definite, and each standard deviation at most `max_sigma[i]` (what the quantity
/// could possibly be off by); the error names the file, the field and the entry.
pub fn check_covariance(
    path: &Path,
    key: &str,
    c: &nalgebra::DMatrix<f64>,
    max_sigma: &[f64],
) -> Result<()> {
    let here = || format!("{}: field `{key}`", path.display());
    let n = c.nrows();
    if let Some((k, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        bail!(
            "{}: entry ({}, {}) = {v} is not finite",
            here(),
            k % n,
            k / n
        );
    }
    for i in 0..n {
        let v = c[(i, i)];
        if v < 0.0 {
            bail!("{}: variance ({i}, {i}) = {v} is negative", here());
        }
        if let Some(&m) = max_sigma.get(i) {
            if v.sqrt() > m {
                bail!(
                    "{}: variance ({i}, {i}) = {v:e} is a standard deviation of {:e}, more than any calibration can be off by ({m})",
                    here(),
                    v.sqrt()
                );
            }
        }
        for j in 0..i {
            let (a, b) = (c[(i, j)], c[(j, i)]);
            let scale = (c[(i, i)] * c[(j, j)]).sqrt().max(f64::MIN_POSITIVE);
            if (a - b).abs() > SYMMETRY_TOLERANCE * scale {
                bail!(
                    "{}: not symmetric: ({i}, {j}) = {a} but ({j}, {i}) = {b}",
                    here()
                );
            }
            if a.abs() > scale * (1.0 + SYMMETRY_TOLERANCE) {
                bail!(
                    "{}: ({i}, {j}) = {a} exceeds what the variances allow (correlation above 1): not a covariance",
                    here()
                );
            }
        }
    }
    // Positive semi-definite, to rounding: the smallest eigenvalue of the matrix scaled
    // to unit diagonal (zero rows, fixed parameters, stay zero).
    let d: Vec<f64> = (0..n).map(|i| c[(i, i)].sqrt()).collect();
    let scaled = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        if d[i] > 0.0 && d[j] > 0.0 {
            c[(i, j)] / (d[i] * d[j])
        } else {
            0.0
        }
    });
    let min = scaled
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if min < -1e-6 {
        bail!(
            "{}: not positive semi-definite (an eigenvalue of the correlation matrix is {min:.3e}): not a covariance",
            here()
        );
    }
    Ok(())
}

/// The text of a YAML camera file that `readout --write` can update line by line; XML and
/// JSON files are refused, naming the line to add by hand.
pub fn readout_file_text(path: &Path) -> Result<String> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    if !text.starts_with("%YAML") {
        bail!(
            "{}: --write updates YAML camera files (as calibrate writes them) only; add `readout_s: <seconds>` to this one by hand",
            path.display()
        );
    }
    Ok(text)
}

/// Opens an OpenCV FileStorage for reading, with an error naming the file.
pub fn open_storage(path: &Path) -> Result<FileStorage> {
    if !path.exists() {
        bail!("{}: file not found", path.display());
    }
    let name = path.to_string_lossy().to_string();
    let fs = FileStorage::new(&name, core::FileStorage_Mode::READ as i32, "").map_err(|e| {
        anyhow!(
            "{}: not a readable OpenCV FileStorage (YAML/XML/JSON) file: {}",
            path.display(),
            first_line(&e.message)
        )
    })?;
    if !fs.is_opened()? {
        bail!("{}: cannot open as OpenCV FileStorage", path.display());
    }
    Ok(fs)
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

/// A field of a FileStorage, `None` when absent.
pub fn node(fs: &FileStorage, key: &str) -> Result<Option<core::FileNode>> {
    let n = fs.get(key)?;
    Ok(if n.is_none()? { None } else { Some(n) })
}

/// Reads a matrix field as CV_64F, naming the file and field on error.
pub fn read_mat(fs: &FileStorage, path: &Path, key: &str) -> Result<Mat> {
    let n = node(fs, key)?.ok_or_else(|| anyhow!("{}: missing field `{key}`", path.display()))?;
    let m = n.mat().map_err(|e| {
        anyhow!(
            "{}: field `{key}` is not a matrix: {}",
            path.display(),
            first_line(&e.message)
        )
    })?;
    if m.empty() {
        bail!(
            "{}: field `{key}` is not a matrix (or is empty)",
            path.display()
        );
    }
    let mut out = Mat::default();
    m.convert_to(&mut out, core::CV_64F, 1.0, 0.0)?;
    if out.iter::<f64>()?.any(|(_, v)| !v.is_finite()) {
        bail!(
            "{}: field `{key}` contains a non-finite value",
            path.display()
        );
    }
    Ok(out)
}

/// Reads an integer field, naming the file and field on error.
pub fn read_int(fs: &FileStorage, path: &Path, key: &str) -> Result<i32> {
    let n = node(fs, key)?.ok_or_else(|| anyhow!("{}: missing field `{key}`", path.display()))?;
    if !n.is_int()? {
        bail!("{}: field `{key}` must be an integer", path.display());
    }
    Ok(n.to_i32()?)
}

/// Reads a real-valued field of a FileStorage, naming the file and field on error.
pub fn read_real(fs: &FileStorage, path: &Path, key: &str) -> Result<f64> {
    let n = node(fs, key)?.ok_or_else(|| anyhow!("{}: missing field `{key}`", path.display()))?;
    if !(n.is_real()? || n.is_int()?) {
        bail!("{}: field `{key}` must be a number", path.display());
    }
    let v = n.real()?;
    if !v.is_finite() {
        bail!("{}: field `{key}` is not finite", path.display());
    }
    Ok(v)
}

fn positive(v: i32, path: &Path, key: &str) -> Result<u32> {
    if v <= 0 {
        bail!(
            "{}: field `{key}` must be positive, found {v}",
            path.display()
        );
    }
    Ok(v as u32)
}

/// Copies all elements of a CV_64F Mat in row-major order.
pub fn mat_to_vec(m: &Mat) -> Vec<f64> {
    m.iter::<f64>()
        .map(|it| it.map(|(_, v)| v).collect())
        .unwrap_or_default()
}

/// Converts a Vector of points to plain tuples.
pub fn points_to_vec(v: &Vector<core::Point2f>) -> Vec<(f64, f64)> {
    v.iter().map(|p| (p.x as f64, p.y as f64)).collect()
}

/// A 4K camera of the stand's kind for unit tests (fx 3000, fy 3001, principal point near
/// the centre) with the given lens model and coefficients.
#[cfg(test)]
pub(crate) fn test_camera_4k(model: LensModel, dist: Vec<f64>) -> Camera {
    Camera {
        width: 3840,
        height: 2160,
        fx: 3000.0,
        fy: 3001.0,
        cx: 1925.0,
        cy: 1075.0,
        dist,
        model,
        rms_px: 0.0,
        intrinsics_cov: None,
        readout_s: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readout_write_changes_one_line_and_keeps_the_rest_of_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("camera.yaml");
        let set = crate::io::OutputSet::at_once();
        let c = test_camera_4k(
            LensModel::Standard,
            vec![-0.3, 0.09, 0.0005, -0.0003, -0.01],
        );
        c.save(&set, &p).unwrap();
        // A comment and a field of the lab's own, as a hand-edited file has them.
        let text = std::fs::read_to_string(&p).unwrap().replacen(
            "image_width:",
            "# lens 3, focus taped\nlab_id: \"stand A\"\nimage_width:",
            1,
        );
        std::fs::write(&p, &text).unwrap();
        let timed = Camera {
            readout_s: 0.0301,
            ..c.clone()
        };
        timed.write_readout_s(&set, &p).unwrap();
        let after = std::fs::read_to_string(&p).unwrap();
        assert_eq!(after, format!("{text}readout_s: {:.17e}\n", 0.0301));
        assert_eq!(Camera::load(&p).unwrap().readout_s, 0.0301);
        // Written again: the same line changed, no second one.
        Camera {
            readout_s: 0.029,
            ..c.clone()
        }
        .write_readout_s(&set, &p)
        .unwrap();
        let again = std::fs::read_to_string(&p).unwrap();
        assert_eq!(again.matches("readout_s:").count(), 1);
        assert_eq!(again, format!("{text}readout_s: {:.17e}\n", 0.029));
        // A skewed camera matrix is refused by name, not read as if it had none.
        let skewed = text.replacen(", 0., ", ", 1.5, ", 1);
        assert_ne!(skewed, text);
        std::fs::write(&p, &skewed).unwrap();
        let e = Camera::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("field `camera_matrix`: 1.5 at row 1, column 2"),
            "{e}"
        );
        // An XML camera file: --write says to add the line by hand.
        let x = dir.path().join("camera.xml");
        c.save(&set, &x).unwrap();
        let e = timed.write_readout_s(&set, &x).unwrap_err().to_string();
        assert!(e.contains("updates YAML camera files"), "{e}");
    }

    #[test]
    fn yaml_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("camera.yaml");
        let c = Camera {
            rms_px: 0.21,
            ..test_camera_4k(
                LensModel::Standard,
                vec![-0.3, 0.09, 0.0005, -0.0003, -0.01],
            )
        };
        c.save(&crate::io::OutputSet::at_once(), &p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("%YAML:1.0"), "{text}");
        assert!(text.contains("camera_matrix: !!opencv-matrix"));
        assert_eq!(Camera::load(&p).unwrap(), c);

        std::fs::write(&p, "%YAML:1.0\n---\nimage_width: 10\n").unwrap();
        let e = Camera::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("camera.yaml") && e.contains("camera_matrix"),
            "{e}"
        );
        std::fs::write(&p, "this is not yaml: [").unwrap();
        let e = format!("{:#}", Camera::load(&p).unwrap_err());
        assert!(e.contains("camera.yaml"), "{e}");
        let e = Camera::load(&dir.path().join("nope.yaml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.yaml: file not found"), "{e}");
        // A negative RMS is no calibration's.
        c.save(&crate::io::OutputSet::at_once(), &p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let rms_line = text.lines().find(|l| l.starts_with("rms_px:")).unwrap();
        std::fs::write(&p, text.replace(rms_line, "rms_px: -1.")).unwrap();
        let e = format!("{:#}", Camera::load(&p).unwrap_err());
        assert!(
            e.contains("camera.yaml") && e.contains("field `rms_px`: -1 px"),
            "{e}"
        );
    }

    #[test]
    fn impossible_covariances_are_refused_by_name() {
        // What a fit's inverse leaves (asymmetric in the 8th digit) is a covariance.
        let near = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5 * (1.0 + 3e-8), 1.0]);
        assert!(check_covariance(Path::new("c.yaml"), "k", &near, &[10.0, 10.0]).is_ok());
        assert_eq!(symmetric(&near), symmetric(&near).transpose());
        let p = Path::new("camera.yaml");
        let ok = nalgebra::DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 9.0]);
        assert!(check_covariance(p, "k", &ok, &[10.0, 10.0]).is_ok());
        let zero_row = nalgebra::DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 0.0, 0.0]);
        assert!(check_covariance(p, "k", &zero_row, &[10.0, 10.0]).is_ok());
        for (m, want) in [
            ([-1.0, 0.0, 0.0, 1.0], "is negative"),
            ([1e30, 0.0, 0.0, 1.0], "more than any calibration"),
            ([1.0, 0.5, 0.4, 1.0], "not symmetric"),
            ([1.0, 2.0, 2.0, 1.0], "correlation above 1"),
            ([f64::NAN, 0.0, 0.0, 1.0], "not finite"),
        ] {
            let c = nalgebra::DMatrix::from_row_slice(2, 2, &m);
            let e = check_covariance(p, "k", &c, &[1e6, 1e6])
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("camera.yaml: field `k`") && e.contains(want),
                "{e}"
            );
        }
        let c3 = nalgebra::DMatrix::from_row_slice(
            3,
            3,
            &[1.0, 0.9, -0.9, 0.9, 1.0, 0.9, -0.9, 0.9, 1.0],
        );
        let e = check_covariance(p, "k", &c3, &[10.0; 3])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not positive semi-definite"), "{e}");
    }

    #[test]
    fn intrinsics_covariance_round_trips_and_is_optional() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("camera.yaml");
        let mut c = test_camera_4k(LensModel::Standard, vec![-0.3, 0.09, 0.0005, -0.0003, 0.0]);
        let cov = nalgebra::DMatrix::from_fn(9, 9, |r, k| {
            if r == k {
                0.25 + r as f64
            } else {
                0.01 * (r + k) as f64
            }
        });
        c.intrinsics_cov = Some(cov);
        c.save(&crate::io::OutputSet::at_once(), &p).unwrap();
        let back = Camera::load(&p).unwrap();
        let (a, b) = (c.intrinsics_cov.unwrap(), back.intrinsics_cov.unwrap());
        assert!((a - b).abs().max() < 1e-12);
        // A file without it (older, or the simulator's camera) reads as unknown.
        c.intrinsics_cov = None;
        c.save(&crate::io::OutputSet::at_once(), &p).unwrap();
        assert!(Camera::load(&p).unwrap().intrinsics_cov.is_none());
        // A matrix of the wrong size names the file and the field.
        let text = std::fs::read_to_string(&p).unwrap()
            + "intrinsics_covariance: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n";
        std::fs::write(&p, text).unwrap();
        let e = Camera::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("camera.yaml: field `intrinsics_covariance` must be 9x9, found 2x2"),
            "{e}"
        );
    }
}
