//! placeholder (helper delivers)
#![allow(missing_docs, unused)]
use nalgebra::Point2;
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub centre: Point2<f64>,
    pub semi_major: f64,
    pub semi_minor: f64,
    pub angle: f64,
}
impl Ellipse {
    pub fn axis_ratio(&self) -> f64 {
        self.semi_minor / self.semi_major
    }
}
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EllipseError {
    #[error("x")]
    Degenerate { reason: String },
}
pub fn fit_ellipse(points: &[Point2<f64>]) -> Result<Ellipse, EllipseError> {
    Err(EllipseError::Degenerate {
        reason: String::new(),
    })
}
