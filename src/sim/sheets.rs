//! The A0 sheet on the simulated floor: where it lies (the check placements and the
//! `ground --plane` placements), its rendering, and the true poses of its markers.
//! Uses the renderer and the stand only; shares nothing with what it judges.

use crate::model::targets::sheet::SheetSpec;
use crate::sim::render::{rot_z, PlanarObject, Pose, RayMap};
use crate::sim::stand::StandConfig;
use crate::sim::surfaces::{MarkerSurface, PlacedMarker, PAPER};
use anyhow::Result;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A sheet placement: the sheet frame's origin and yaw in the floor frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SheetPlacement {
    /// Origin x (m).
    pub x_m: f64,
    /// Origin y (m).
    pub y_m: f64,
    /// Yaw (deg).
    pub yaw_deg: f64,
}

impl SheetPlacement {
    /// Sheet frame -> floor frame, the printed face `thickness_m` above the floor.
    pub fn pose(&self, thickness_m: f64) -> Pose {
        Pose::from_parts(
            Vector3::new(self.x_m, self.y_m, thickness_m).into(),
            rot_z(self.yaw_deg),
        )
    }

    /// A point of the sheet frame in the floor frame (x, y).
    pub fn to_floor(&self, p: (f64, f64)) -> (f64, f64) {
        let q = self.pose(0.0) * Point3::new(p.0, p.1, 0.0);
        (q.x, q.y)
    }
}

/// Placements of the sheet across the field: centres on a 3 x 2 grid, various yaws.
pub fn sheet_placements(sheet: &SheetSpec, n: usize, field_m: (f64, f64)) -> Vec<SheetPlacement> {
    let yaws = [0.0, 90.0, 15.0, -20.0, 180.0, 45.0, -75.0, 120.0];
    (0..n)
        .map(|k| {
            let (i, j) = (k % 3, (k / 3) % 2);
            let c = (
                field_m.0 * (0.2 + 0.3 * i as f64),
                field_m.1 * (0.3 + 0.4 * j as f64),
            );
            let yaw: f64 = yaws[k % yaws.len()] + 3.0 * (k / 6) as f64;
            centred_at(sheet, c, yaw)
        })
        .collect()
}

/// The placement of the sheet with its centre at `centre_m` (floor frame) and yaw
/// `yaw_deg`: its origin (bottom-left corner) is the centre - R (w/2, h/2).
fn centred_at(sheet: &SheetSpec, centre_m: (f64, f64), yaw_deg: f64) -> SheetPlacement {
    let (s, co) = yaw_deg.to_radians().sin_cos();
    let (hw, hh) = (0.5 * sheet.width_m, 0.5 * sheet.height_m);
    SheetPlacement {
        x_m: centre_m.0 - (co * hw - s * hh),
        y_m: centre_m.1 - (s * hw + co * hh),
        yaw_deg,
    }
}

/// Placements of the sheet for the floor frame's plane images: near the field's corners
/// away from the origin, then its middle (centres as fractions of the field, chosen so that
/// the sheet stays inside it), none of them a check placement.
pub fn plane_placements(sheet: &SheetSpec, n: usize, field_m: (f64, f64)) -> Vec<SheetPlacement> {
    let centres = [
        (0.78, 0.23, 180.0),
        (0.2, 0.77, 5.0),
        (0.78, 0.77, -8.0),
        (0.5, 0.5, 90.0),
        (0.5, 0.2, 0.0),
        (0.5, 0.8, 180.0),
    ];
    (0..n)
        .map(|k| {
            let (fx, fy, yaw) = centres[k % centres.len()];
            let yaw: f64 = yaw + 2.0 * (k / centres.len()) as f64;
            centred_at(sheet, (field_m.0 * fx, field_m.1 * fy), yaw)
        })
        .collect()
}

/// The sheet as a renderable surface.
pub fn sheet_object(sheet: &SheetSpec, placement: &SheetPlacement) -> Result<PlanarObject> {
    let dict = crate::model::targets::dictionary::dictionary_by_name(&sheet.dictionary)?;
    let markers = sheet
        .markers
        .iter()
        .map(|m| {
            Ok(PlacedMarker {
                centre_m: (m.x_m, m.y_m),
                size_m: m.size_m,
                yaw_deg: m.yaw_deg,
                bits: crate::model::targets::dictionary::marker_bits(&dict, m.id)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(PlanarObject {
        pose: placement.pose(sheet.thickness_m),
        surface: Arc::new(MarkerSurface::new(
            (0.0, 0.0, sheet.width_m, sheet.height_m),
            PAPER,
            0.0,
            markers,
        )),
    })
}

/// The scene of sheets lying on the stand's floor (each printed as `sheet`, at its
/// placement).
pub fn sheet_objects(
    stand: &StandConfig,
    sheets: &[(&SheetSpec, SheetPlacement)],
) -> Result<Vec<PlanarObject>> {
    let mut objects = vec![stand.floor()];
    for (s, pl) in sheets {
        objects.push(sheet_object(s, pl)?);
    }
    Ok(objects)
}

/// Renders sheets lying on the stand's floor (each printed as `sheet`, at its placement).
pub fn render_sheets(
    stand: &StandConfig,
    map: &RayMap,
    sheets: &[(&SheetSpec, SheetPlacement)],
    seed: u64,
) -> Result<opencv::core::Mat> {
    stand.render_still_of(map, &sheet_objects(stand, sheets)?, seed)
}

/// True pose of one sheet marker in the floor frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrueMarker {
    /// Id.
    pub id: i32,
    /// Centre x (m).
    pub x_m: f64,
    /// Centre y (m).
    pub y_m: f64,
    /// Yaw (deg).
    pub yaw_deg: f64,
}

/// Ground truth of one sheet image.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrueSheetImage {
    /// Image path relative to the dataset.
    pub image: String,
    /// Where the sheet lay.
    pub placement: SheetPlacement,
    /// Its markers in the floor frame.
    pub markers: Vec<TrueMarker>,
}

/// The true floor-frame poses of the markers of `sheet` lying at `pl`.
pub fn true_sheet(sheet: &SheetSpec, pl: &SheetPlacement, image: &str) -> TrueSheetImage {
    TrueSheetImage {
        image: image.to_string(),
        placement: *pl,
        markers: sheet
            .markers
            .iter()
            .map(|m| {
                let (x, y) = pl.to_floor((m.x_m, m.y_m));
                TrueMarker {
                    id: m.id,
                    x_m: x,
                    y_m: y,
                    yaw_deg: crate::model::trajectory::wrap_deg(m.yaw_deg + pl.yaw_deg),
                }
            })
            .collect(),
    }
}
