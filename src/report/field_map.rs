//! The check's field map: each sheet placement coloured by its largest error.

use crate::check::CheckReport;
use crate::model::targets::sheet::SheetSpec;
use crate::track::plane::Rigid2;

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
            let t = Rigid2 {
                theta_rad: yaw.to_radians(),
                tx_m: x,
                ty_m: y,
            };
            let (w, h) = (sheet.width_m, sheet.height_m);
            let label = std::path::Path::new(&i.image)
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            Some(crate::report::plot::Placement {
                label,
                corners_m: [
                    t.apply((0.0, 0.0)),
                    t.apply((w, 0.0)),
                    t.apply((w, h)),
                    t.apply((0.0, h)),
                ],
                value: i.errors.pos_err_max_m * 1000.0,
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
