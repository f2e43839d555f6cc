//! The `spotcal homography` output (contract, `spotcal homography`): both matrices,
//! scaled so that their [2][2] entry is 1, the rms and the methods used.

use serde::Serialize;
use serde_json::Value;
use spotcal_geometry::homography::Homography;

use super::matrix::rows;
use super::to_value;

/// The output object.
#[derive(Serialize)]
struct HomographyOutput<'a> {
    plane_from_image: [[f64; 3]; 3],
    image_from_plane: [[f64; 3]; 3],
    rms_px: f64,
    method: &'a str,
    refine: &'a str,
}

/// The `spotcal homography` output object (contract fields plus extras).
pub fn homography_json(h: &Homography, rms_px: f64, method: &str, refine: &str) -> Value {
    to_value(&HomographyOutput {
        plane_from_image: rows(h.plane_from_image()),
        image_from_plane: rows(h.image_from_plane()),
        rms_px,
        method,
        refine,
    })
}
