//! Discs on a metric plane seen through a homography: the validated map and the exact
//! image bounds from the dual conic.

use nalgebra::{Matrix3, Vector3};

use crate::error::RenderError;
use crate::scene::PlaneDisc;

/// A validated homography with its inverse.
#[derive(Debug, Clone)]
pub(crate) struct PlaneMap {
    pub(crate) image_from_plane: Matrix3<f64>,
    pub(crate) plane_from_image: Matrix3<f64>,
}

impl PlaneMap {
    pub(crate) fn new(h: &Matrix3<f64>) -> Result<Self, RenderError> {
        if !h.iter().all(|v| v.is_finite()) {
            return Err(RenderError::InvalidHomography {
                reason: "`image_from_plane` has non-finite entries".to_string(),
            });
        }
        // Scale-free: the homography is defined up to scale.
        let norm = h.norm();
        let singular = || RenderError::InvalidHomography {
            reason: "`image_from_plane` is singular".to_string(),
        };
        if !(norm > 0.0) {
            return Err(singular());
        }
        let h = h / norm;
        let inv = h.try_inverse().ok_or_else(singular)?;
        let residual = (h * inv - Matrix3::identity()).amax();
        if !(inv.iter().all(|v| v.is_finite()) && residual < 1e-8) {
            return Err(singular());
        }
        Ok(Self {
            image_from_plane: h,
            plane_from_image: inv,
        })
    }

    /// Exact bounding box `(x_lo, x_hi, y_lo, y_hi)` of the image of the disc, from its
    /// dual conic `H (m m^T - r^2 diag(1, 1, 0)) H^T` (`m` the homogeneous centre):
    /// the lines `x = t` tangent to the image ellipse solve a quadratic in `t`.
    pub(crate) fn disc_image_bounds(
        &self,
        disc: &PlaneDisc,
        index: usize,
    ) -> Result<(f64, f64, f64, f64), RenderError> {
        let h = &self.image_from_plane;
        let r = disc.radius;
        let r2 = r * r;
        let p = h * Vector3::new(disc.centre.x, disc.centre.y, 1.0);
        let g = |i: usize, j: usize| h[(i, 0)] * h[(j, 0)] + h[(i, 1)] * h[(j, 1)];
        let g22 = g(2, 2);
        // The disc stays on one side of the plane's vanishing line (no point with w = 0)
        // iff |w(centre)| > r * |(h31, h32)|; then the dual conic's (2, 2) entry is > 0.
        let d22 = p.z * p.z - r2 * g22;
        if !(p.z.abs() > r * g22.sqrt() && d22 > 0.0) {
            return Err(RenderError::BeyondHorizon { index });
        }
        let tangents = |k: usize| {
            let dk2 = p[k] * p.z - r2 * g(k, 2);
            // dk2^2 - dkk * d22 with the p_k^2 p_z^2 terms cancelled analytically.
            let disc_over_r2 = p.z * p.z * g(k, k) + p[k] * p[k] * g22 - 2.0 * p[k] * p.z * g(k, 2)
                + r2 * (g(k, 2) * g(k, 2) - g(k, k) * g22);
            let root = r * disc_over_r2.max(0.0).sqrt();
            ((dk2 - root) / d22, (dk2 + root) / d22)
        };
        let (x_lo, x_hi) = tangents(0);
        let (y_lo, y_hi) = tangents(1);
        Ok((x_lo, x_hi, y_lo, y_hi))
    }
}
