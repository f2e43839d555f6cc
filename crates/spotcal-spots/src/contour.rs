//! placeholder (helper delivers)
#![allow(missing_docs, unused)]
use nalgebra::Point2;
pub struct Contour {
    pub points: Vec<Point2<f64>>,
    pub closed: bool,
}
pub fn iso_contours(
    values: &[f64],
    width: usize,
    height: usize,
    level: f64,
    origin: Point2<f64>,
) -> Vec<Contour> {
    Vec::new()
}
