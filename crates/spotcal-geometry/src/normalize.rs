//! Isotropic point normalisation (Hartley 1997, "In defense of the eight-point algorithm").
//!
//! Every homography estimator here first moves each point set's centroid to the origin
//! and scales it so that the RMS distance to the origin is sqrt(2). This makes the
//! algebraic estimators invariant to similarity changes of either point set and keeps
//! the linear systems well conditioned.

use nalgebra::{Matrix3, Point2};

use crate::error::check_finite;
use crate::{GeometryError, Result};

/// The similarity `normalised_from_original`: `p_n = scale * (p - centroid)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Normalization {
    /// Centroid of the original points.
    pub centroid: Point2<f64>,
    /// Isotropic scale applied after centring.
    pub scale: f64,
}

impl Normalization {
    /// Compute the normalisation of a point set.
    ///
    /// Errors: [`GeometryError::NotEnoughPoints`] for an empty set,
    /// [`GeometryError::NonFinite`], and [`GeometryError::Degenerate`] when all points
    /// coincide (no scale can be defined).
    pub fn of(what: &'static str, points: &[Point2<f64>]) -> Result<Self> {
        if points.is_empty() {
            return Err(GeometryError::NotEnoughPoints { needed: 1, got: 0 });
        }
        check_finite(what, points)?;
        let n = points.len() as f64;
        let (mut sx, mut sy) = (0.0, 0.0);
        for p in points {
            sx += p.x;
            sy += p.y;
        }
        let centroid = Point2::new(sx / n, sy / n);
        let mut ss = 0.0;
        for p in points {
            ss += (p - centroid).norm_squared();
        }
        let rms = (ss / n).sqrt();
        // Relative test: points that agree to ~1e-12 of their magnitude are coincident.
        let magnitude = centroid.coords.norm().max(rms);
        if !(rms > 1e-12 * magnitude) || rms == 0.0 {
            return Err(GeometryError::Degenerate {
                reason: format!("all {what} coincide"),
            });
        }
        Ok(Self {
            centroid,
            scale: std::f64::consts::SQRT_2 / rms,
        })
    }

    /// Apply to one point.
    #[inline]
    pub fn apply(&self, p: &Point2<f64>) -> Point2<f64> {
        Point2::from((p - self.centroid) * self.scale)
    }

    /// The 3x3 matrix `normalised_from_original`.
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = self.scale;
        Matrix3::new(
            s,
            0.0,
            -s * self.centroid.x,
            0.0,
            s,
            -s * self.centroid.y,
            0.0,
            0.0,
            1.0,
        )
    }

    /// The 3x3 matrix `original_from_normalised`.
    pub fn inverse_matrix(&self) -> Matrix3<f64> {
        let s = 1.0 / self.scale;
        Matrix3::new(
            s,
            0.0,
            self.centroid.x,
            0.0,
            s,
            self.centroid.y,
            0.0,
            0.0,
            1.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_points_have_zero_mean_and_rms_sqrt2() {
        let pts = [
            Point2::new(10.0, 3.0),
            Point2::new(-4.0, 7.0),
            Point2::new(100.0, -20.0),
        ];
        let t = Normalization::of("points", &pts).unwrap();
        let q: Vec<_> = pts.iter().map(|p| t.apply(p)).collect();
        let mean = q
            .iter()
            .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords)
            / 3.0;
        assert!(mean.norm() < 1e-14);
        let rms = (q.iter().map(|p| p.coords.norm_squared()).sum::<f64>() / 3.0).sqrt();
        assert!((rms - std::f64::consts::SQRT_2).abs() < 1e-14);
        assert!((t.matrix() * t.inverse_matrix() - Matrix3::identity()).norm() < 1e-14);
    }

    #[test]
    fn coincident_points_are_degenerate() {
        let pts = [Point2::new(1.0, 1.0); 5];
        assert!(matches!(
            Normalization::of("points", &pts),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            Normalization::of("points", &[]),
            Err(GeometryError::NotEnoughPoints { .. })
        ));
        assert!(matches!(
            Normalization::of("points", &[Point2::new(f64::NAN, 0.0)]),
            Err(GeometryError::NonFinite { index: 0, .. })
        ));
    }
}
