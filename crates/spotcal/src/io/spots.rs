//! The spot object of the `spotcal detect` output (contract, `spotcal detect`): the
//! contract's `x, y, area, peak, saturated` plus the detector's extras.

use serde::Serialize;
use serde_json::Value;
use spotcal_spots::{CentreMethod, Spot};

use super::to_value;

/// One detected spot.
#[derive(Serialize)]
struct SpotEntry {
    x: f64,
    y: f64,
    area: usize,
    peak: f64,
    saturated: bool,
    touches_border: bool,
    method: &'static str,
    radius: f64,
    background: f64,
    amplitude: f64,
    flux: f64,
    centroid: [f64; 2],
    bbox: [usize; 4],
    #[serde(skip_serializing_if = "Option::is_none")]
    std: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ellipse: Option<EllipseEntry>,
    #[serde(skip_serializing_if = "Option::is_none")]
    contour: Option<Vec<[f64; 2]>>,
}

/// The ellipse fitted to a spot's contour.
#[derive(Serialize)]
struct EllipseEntry {
    centre: [f64; 2],
    semi_major: f64,
    semi_minor: f64,
    angle: f64,
}

fn method_name(m: CentreMethod) -> &'static str {
    match m {
        CentreMethod::Centroid => "centroid",
        CentreMethod::DiscFit => "disc_fit",
        CentreMethod::Laser => "laser",
        _ => "other",
    }
}

/// One spot as the `spotcal detect` output object: the contract's `x, y, area, peak,
/// saturated` plus extras; contour points only when `with_contour`.
pub fn spot_json(s: &Spot, with_contour: bool) -> Value {
    to_value(&SpotEntry {
        x: s.centre.x,
        y: s.centre.y,
        area: s.area,
        peak: s.peak,
        saturated: s.saturated,
        touches_border: s.touches_border,
        method: method_name(s.method),
        radius: s.radius,
        background: s.background,
        amplitude: s.amplitude,
        flux: s.flux,
        centroid: [s.centroid.x, s.centroid.y],
        bbox: s.bbox,
        std: s.centre_std,
        ellipse: s.ellipse.as_ref().map(|e| EllipseEntry {
            centre: [e.centre.x, e.centre.y],
            semi_major: e.semi_major,
            semi_minor: e.semi_minor,
            angle: e.angle,
        }),
        contour: with_contour.then(|| s.contour.iter().map(|p| [p.x, p.y]).collect()),
    })
}
