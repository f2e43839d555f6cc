//! Discs on a metric plane seen through a homography: the exact image bounds from the
//! dual conic, and coverage by supersampling the pixels that are not provably inside or
//! outside.

use nalgebra::{Matrix3, Point2, Vector3};

use crate::error::RenderError;
use crate::pixel_box::PixelBox;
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

/// Homogeneous plane point of a pixel position and its squared distance from `centre`
/// (`inf` if the point is at infinity).
fn preimage(inv: &Matrix3<f64>, u: f64, v: f64, centre: &Point2<f64>) -> (Vector3<f64>, f64) {
    let q = inv * Vector3::new(u, v, 1.0);
    let dx = q.x - centre.x * q.z;
    let dy = q.y - centre.y * q.z;
    let d2 = if q.z != 0.0 {
        (dx * dx + dy * dy) / (q.z * q.z)
    } else {
        f64::INFINITY
    };
    (q, d2)
}

/// Fills `out` with the covered fraction of each pixel of `bbox` by the image of a plane
/// disc (row-major). With `classify`, pixels provably inside or outside skip sampling.
pub(crate) fn plane_disc_coverage(
    map: &PlaneMap,
    disc: &PlaneDisc,
    bbox: &PixelBox,
    supersample: usize,
    classify: bool,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let inv = &map.plane_from_image;
    let centre = &disc.centre;
    let r = disc.radius;
    let r2 = r * r;

    // Preimages of the pixel corners, two rows at a time:
    // (plane point, squared distance from the centre, w > 0).
    let corner_row = |cj: usize, row: &mut Vec<(Point2<f64>, f64, bool)>| {
        row.clear();
        let v = (bbox.y0 + cj) as f64 - 0.5;
        for ci in 0..=bbox.width {
            let u = (bbox.x0 + ci) as f64 - 0.5;
            let (q, d2) = preimage(inv, u, v, centre);
            let point = if q.z != 0.0 {
                Point2::new(q.x / q.z, q.y / q.z)
            } else {
                Point2::new(f64::INFINITY, f64::INFINITY)
            };
            row.push((point, d2, q.z > 0.0));
        }
    };
    let mut upper = Vec::with_capacity(bbox.width + 1);
    let mut lower = Vec::with_capacity(bbox.width + 1);
    corner_row(0, &mut lower);

    let n = supersample as f64;
    let inv_n = 1.0 / n;
    let samples = inv_n * inv_n;
    for row in 0..bbox.height {
        std::mem::swap(&mut upper, &mut lower);
        corner_row(row + 1, &mut lower);
        for col in 0..bbox.width {
            let quad = [upper[col], upper[col + 1], lower[col], lower[col + 1]];
            if classify {
                // All corners on one side of the vanishing line: the pixel's preimage is
                // the convex quadrilateral spanned by the corners' preimages.
                let one_side = quad.iter().all(|c| c.2 == quad[0].2)
                    && quad.iter().all(|c| c.0.x.is_finite() && c.0.y.is_finite());
                if one_side {
                    if quad.iter().all(|c| c.1 < r2) {
                        // A convex quadrilateral with its corners in the (convex) disc.
                        out[row * bbox.width + col] = 1.0;
                        continue;
                    }
                    let mut diameter2: f64 = 0.0;
                    for a in 0..4 {
                        for b in a + 1..4 {
                            diameter2 = diameter2.max((quad[a].0 - quad[b].0).norm_squared());
                        }
                    }
                    let nearest = quad
                        .iter()
                        .map(|c| c.1)
                        .fold(f64::INFINITY, f64::min)
                        .sqrt();
                    if nearest > r + diameter2.sqrt() {
                        // Every point of the quadrilateral is within its diameter of
                        // each corner, so farther than r from the centre.
                        continue;
                    }
                }
            }
            let i = (bbox.x0 + col) as f64;
            let j = (bbox.y0 + row) as f64;
            let mut inside = 0usize;
            for sj in 0..supersample {
                let v = j - 0.5 + (sj as f64 + 0.5) * inv_n;
                for si in 0..supersample {
                    let u = i - 0.5 + (si as f64 + 0.5) * inv_n;
                    let q = inv * Vector3::new(u, v, 1.0);
                    let dx = q.x - centre.x * q.z;
                    let dy = q.y - centre.y * q.z;
                    if dx * dx + dy * dy < r2 * q.z * q.z {
                        inside += 1;
                    }
                }
            }
            out[row * bbox.width + col] = inside as f64 * samples;
        }
    }
}
