//! The check's field map: each sheet placement coloured by its largest error.

use crate::check::CheckReport;
use crate::model::targets::sheet::SheetSpec;
use crate::track::plane::apply_2d;
use nalgebra::{Isometry2, Vector2};

/// The field map: each measured placement's sheet outline (floor frame) coloured by its
/// largest position error.
pub fn field_map(
    report: &CheckReport,
    sheet: &SheetSpec,
    field_m: (f64, f64),
) -> crate::report::canvas::Canvas {
    let placements: Vec<crate::report::plot::Placement> = report
        .images
        .iter()
        .filter_map(|i| {
            let [x, y, yaw] = i.sheet_pose?;
            let t = Isometry2::new(Vector2::new(x, y), yaw.to_radians());
            let (w, h) = (sheet.width_m, sheet.height_m);
            let label = std::path::Path::new(&i.image)
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            Some(crate::report::plot::Placement {
                label,
                corners_m: [
                    apply_2d(&t, (0.0, 0.0)),
                    apply_2d(&t, (w, 0.0)),
                    apply_2d(&t, (w, h)),
                    apply_2d(&t, (0.0, h)),
                ],
                value: i.errors.as_ref()?.pos_err_max_m * 1000.0,
            })
        })
        .collect();
    crate::report::plot::field_map(
        field_m.0,
        field_m.1,
        &placements,
        report.overall.tol_m * 1000.0,
        "Largest marker position error per sheet placement (mm)",
    )
}
