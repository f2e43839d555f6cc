//! placeholder until the contour refinement lands (see calibrate.rs)
#![allow(missing_docs, unused)]
use nalgebra::Point2;
use spotcal_geometry::homography::Homography;
pub struct LedContour { pub centre_ff: Point2<f64>, pub contour_px: Vec<Point2<f64>>, pub centre_px: Option<Point2<f64>> }
#[derive(Default)]
pub struct ContourRefineConfig {}
pub struct ContourRefinement { pub homography: Homography, pub radius_offset: f64, pub rms_mm: f64, pub iterations: usize, pub points_used: usize, pub covariance: Option<nalgebra::SMatrix<f64, 8, 8>> }
pub fn refine_on_contours(initial: &Homography, leds: &[LedContour], radius: f64, config: &ContourRefineConfig) -> crate::Result<ContourRefinement> {
    Err(crate::PlanarError::Degenerate { reason: "contour refinement not available yet".into() })
}
