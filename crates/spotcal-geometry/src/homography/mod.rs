//! Homographies between the image and a metric plane.
//!
//! Point correspondences are given as two slices of equal length: `image` (pixels,
//! noisy) and `plane` (metric, exact). Every estimator returns a [`Homography`], which
//! holds both directions, each scaled so that its `[2][2]` entry is 1.
//!
//! | function | method | OpenCV |
//! |---|---|---|
//! | [`harker`] | Harker & O'Leary (BMVC 2005); Neumayr et al. 2011, eqs. 1-16 | `HomographyHO::homographyHO` (calib3d `ippe.cpp`) |
//! | [`dlt`] | normalised DLT (Hartley & Zisserman, MVG alg. 4.2) | `cv::findHomography(.., 0)` before its LM step |
//! | [`refine_ml`], [`estimate`] | ML: image reprojection error, Levenberg-Marquardt (MVG sec. 4.2.6) | `cv::findHomography` refinement (which minimises the error in `dst`) |
//! | `msac` (feature `msac`, on by default) | MSAC (Torr & Zisserman 2000) over 4-point samples | `cv::findHomography(.., RANSAC)` |

mod dlt;
mod harker;
mod ml;
#[cfg(feature = "msac")]
mod robust;

pub use dlt::dlt;
pub use harker::harker;
pub use ml::{HomographyCovariance, MlConfig, MlEstimate, estimate, refine_ml};
#[cfg(feature = "msac")]
pub use robust::{MsacConfig, RobustEstimate, msac};

use nalgebra::{Matrix3, Point2, Vector3};

use crate::error::check_finite;
use crate::normalize::Normalization;
use crate::{GeometryError, Result};

/// A plane-to-image homography, stored in both directions.
///
/// `plane_from_image` maps homogeneous pixel coordinates `(u, v, 1)` to homogeneous
/// plane coordinates; `image_from_plane` is its inverse. Both are scaled so that their
/// `[2][2]` entry is 1 (the spotcal file convention); should that entry vanish (the
/// origin of one frame maps to the other's line at infinity) the matrix is instead scaled
/// to unit Frobenius norm with a positive `[2][2]` sign convention left undefined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    plane_from_image: Matrix3<f64>,
    image_from_plane: Matrix3<f64>,
}

impl Homography {
    /// Build from the `plane_from_image` matrix (any scale). Errors when it is not finite
    /// or is singular (relative determinant below 1e-12).
    pub fn from_plane_from_image(m: Matrix3<f64>) -> Result<Self> {
        let (plane_from_image, image_from_plane) = normalised_pair(m)?;
        Ok(Self {
            plane_from_image,
            image_from_plane,
        })
    }

    /// Build from the `image_from_plane` matrix (any scale).
    pub fn from_image_from_plane(m: Matrix3<f64>) -> Result<Self> {
        let (image_from_plane, plane_from_image) = normalised_pair(m)?;
        Ok(Self {
            plane_from_image,
            image_from_plane,
        })
    }

    /// Homogeneous pixels -> homogeneous plane coordinates.
    pub fn plane_from_image(&self) -> &Matrix3<f64> {
        &self.plane_from_image
    }

    /// Homogeneous plane coordinates -> homogeneous pixels.
    pub fn image_from_plane(&self) -> &Matrix3<f64> {
        &self.image_from_plane
    }

    /// Map a pixel to the plane; `None` if it maps to (or near) the line at infinity.
    #[inline]
    pub fn to_plane(&self, image: &Point2<f64>) -> Option<Point2<f64>> {
        apply(&self.plane_from_image, image)
    }

    /// Map a plane point to the image; `None` if it maps to (or near) the line at infinity.
    #[inline]
    pub fn to_image(&self, plane: &Point2<f64>) -> Option<Point2<f64>> {
        apply(&self.image_from_plane, plane)
    }

    /// RMS over points of the image reprojection distance `|p_i - to_image(P_i)|`, px.
    /// (Per coordinate it is this value over sqrt(2).) Returns `None` if a point maps to
    /// infinity or the slices differ in length.
    pub fn rms_image_error(&self, image: &[Point2<f64>], plane: &[Point2<f64>]) -> Option<f64> {
        if image.len() != plane.len() || image.is_empty() {
            return None;
        }
        let mut ss = 0.0;
        for (p, q) in image.iter().zip(plane) {
            ss += (self.to_image(q)? - p).norm_squared();
        }
        Some((ss / image.len() as f64).sqrt())
    }
}

/// Apply a homography to a point, `None` at (or numerically near) infinity.
#[inline]
pub(crate) fn apply(m: &Matrix3<f64>, p: &Point2<f64>) -> Option<Point2<f64>> {
    let h = m * Vector3::new(p.x, p.y, 1.0);
    let scale = h.x.abs().max(h.y.abs());
    if h.z.abs() <= 1e-14 * scale || !h.z.is_finite() || h.z == 0.0 {
        return None;
    }
    Some(Point2::new(h.x / h.z, h.y / h.z))
}

/// Scale `m` and its inverse so that each `[2][2]` entry is 1 (or unit norm if it vanishes).
fn normalised_pair(m: Matrix3<f64>) -> Result<(Matrix3<f64>, Matrix3<f64>)> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "homography matrix",
            index: m.iter().position(|v| !v.is_finite()).unwrap_or(0),
        });
    }
    let norm = m.norm();
    if norm == 0.0 {
        return Err(GeometryError::Degenerate {
            reason: "homography matrix is zero".into(),
        });
    }
    let m = m / norm;
    if rank_deficiency(&m) < 1e-12 {
        return Err(GeometryError::Degenerate {
            reason: "homography is singular (are the points collinear?)".into(),
        });
    }
    let inv = m.try_inverse().ok_or_else(|| GeometryError::Degenerate {
        reason: "homography is singular".into(),
    })?;
    Ok((scale_22(m), scale_22(inv)))
}

/// |det| of `m` after equilibrating rows and columns to unit norm: 1 for a scaled
/// orthogonal matrix, 0 for a singular one, and unchanged by scaling the coordinates of
/// either frame (a homography between pixels and millimetres has entries of very
/// different sizes, so a plain determinant test would be unit-dependent).
fn rank_deficiency(m: &Matrix3<f64>) -> f64 {
    let mut e = *m;
    for _ in 0..4 {
        for mut r in e.row_iter_mut() {
            let n = r.norm();
            if n > 0.0 {
                r /= n;
            }
        }
        for mut c in e.column_iter_mut() {
            let n = c.norm();
            if n > 0.0 {
                c /= n;
            }
        }
    }
    e.determinant().abs()
}

fn scale_22(m: Matrix3<f64>) -> Matrix3<f64> {
    if m[(2, 2)].abs() > 1e-12 * m.norm() {
        m / m[(2, 2)]
    } else {
        m / m.norm()
    }
}

/// Validated, normalised correspondences shared by the estimators.
#[derive(Debug)]
pub(crate) struct Normalised {
    pub image_t: Normalization,
    pub plane_t: Normalization,
    pub image: Vec<Point2<f64>>,
    pub plane: Vec<Point2<f64>>,
}

/// Validate correspondences: equal lengths, at least 4, finite, no duplicated points,
/// neither set collinear (and, for n = 4, no three collinear). Returns the normalised sets.
pub(crate) fn validate(image: &[Point2<f64>], plane: &[Point2<f64>]) -> Result<Normalised> {
    if image.len() != plane.len() {
        return Err(GeometryError::LengthMismatch {
            what: "image and plane points",
            left: image.len(),
            right: plane.len(),
        });
    }
    if image.len() < 4 {
        return Err(GeometryError::NotEnoughPoints {
            needed: 4,
            got: image.len(),
        });
    }
    check_finite("image points", image)?;
    check_finite("plane points", plane)?;
    check_duplicates("image points", image)?;
    check_duplicates("plane points", plane)?;
    let image_t = Normalization::of("image points", image)?;
    let plane_t = Normalization::of("plane points", plane)?;
    let image_n: Vec<_> = image.iter().map(|p| image_t.apply(p)).collect();
    let plane_n: Vec<_> = plane.iter().map(|p| plane_t.apply(p)).collect();
    check_spread("image points", &image_n)?;
    check_spread("plane points", &plane_n)?;
    if image.len() == 4 {
        check_no_three_collinear("image points", &image_n)?;
        check_no_three_collinear("plane points", &plane_n)?;
    }
    Ok(Normalised {
        image_t,
        plane_t,
        image: image_n,
        plane: plane_n,
    })
}

/// Exact duplicates. O(n^2) for small sets (no allocation), sort-based above.
fn check_duplicates(what: &'static str, pts: &[Point2<f64>]) -> Result<()> {
    let dup = |i: usize, j: usize| GeometryError::Degenerate {
        reason: format!("{what} {i} and {j} coincide"),
    };
    if pts.len() <= 32 {
        for i in 0..pts.len() {
            for j in i + 1..pts.len() {
                if pts[i] == pts[j] {
                    return Err(dup(i, j));
                }
            }
        }
        return Ok(());
    }
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| {
        pts[a]
            .x
            .total_cmp(&pts[b].x)
            .then(pts[a].y.total_cmp(&pts[b].y))
    });
    for w in idx.windows(2) {
        if pts[w[0]] == pts[w[1]] {
            let (i, j) = (w[0].min(w[1]), w[0].max(w[1]));
            return Err(dup(i, j));
        }
    }
    Ok(())
}

/// Collinear sets: the 2x2 scatter of the normalised points is (nearly) singular.
fn check_spread(what: &'static str, pts_n: &[Point2<f64>]) -> Result<()> {
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts_n {
        sxx += p.x * p.x;
        sxy += p.x * p.y;
        syy += p.y * p.y;
    }
    let half_trace = 0.5 * (sxx + syy);
    let det = sxx * syy - sxy * sxy;
    if det <= 1e-12 * half_trace * half_trace {
        return Err(GeometryError::Degenerate {
            reason: format!("{what} are collinear"),
        });
    }
    Ok(())
}

fn check_no_three_collinear(what: &'static str, p: &[Point2<f64>]) -> Result<()> {
    // Only called with n = 4: the four triples are "all but one".
    for skip in 0..p.len().min(4) {
        let mut t = [0usize; 3];
        for (k, i) in (0..4).filter(|&i| i != skip).enumerate() {
            t[k] = i;
        }
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        let cross = (b - a).perp(&(c - a));
        // Normalised points have unit-order coordinates, so an absolute test is relative.
        if cross.abs() < 1e-9 {
            return Err(GeometryError::Degenerate {
                reason: format!(
                    "{what} {}, {} and {} are collinear: 4 points need no three on a line",
                    t[0], t[1], t[2]
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_directions_scaled_and_inverse() {
        let m = Matrix3::new(2.0, 0.1, 3.0, -0.2, 1.5, 4.0, 1e-3, 2e-3, 0.5);
        let h = Homography::from_plane_from_image(m).unwrap();
        assert!((h.plane_from_image()[(2, 2)] - 1.0).abs() < 1e-15);
        assert!((h.image_from_plane()[(2, 2)] - 1.0).abs() < 1e-15);
        let p = Point2::new(10.0, -3.0);
        let q = h.to_plane(&p).unwrap();
        let back = h.to_image(&q).unwrap();
        assert!((back - p).norm() < 1e-12);
    }

    #[test]
    fn singular_and_nonfinite_matrices_are_rejected() {
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            Homography::from_plane_from_image(singular),
            Err(GeometryError::Degenerate { .. })
        ));
        let mut nan = Matrix3::identity();
        nan[(1, 0)] = f64::NAN;
        assert!(matches!(
            Homography::from_image_from_plane(nan),
            Err(GeometryError::NonFinite { .. })
        ));
    }

    #[test]
    fn validation_reports_each_problem() {
        let sq = [
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
        ];
        assert!(validate(&sq, &sq).is_ok());
        assert!(matches!(
            validate(&sq[..3], &sq[..3]),
            Err(GeometryError::NotEnoughPoints { needed: 4, got: 3 })
        ));
        assert!(matches!(
            validate(&sq, &sq[..3]),
            Err(GeometryError::LengthMismatch { .. })
        ));
        let dup = [sq[0], sq[1], sq[2], sq[1]];
        assert!(matches!(
            validate(&dup, &sq),
            Err(GeometryError::Degenerate { .. })
        ));
        let three_on_a_line = [sq[0], sq[1], Point2::new(2.0, 0.0), sq[3]];
        let err = validate(&sq, &three_on_a_line).unwrap_err();
        assert!(err.to_string().contains("collinear"), "{err}");
        let line: Vec<_> = (0..6)
            .map(|i| Point2::new(i as f64, 2.0 * i as f64))
            .collect();
        let other: Vec<_> = (0..6)
            .map(|i| Point2::new(i as f64, (i * i) as f64))
            .collect();
        assert!(validate(&line, &other).is_err());
        let many: Vec<_> = (0..40)
            .map(|i| Point2::new((i % 7) as f64, (i / 7) as f64))
            .collect();
        let mut many_dup = many.clone();
        many_dup[39] = many_dup[3];
        assert!(validate(&many, &many).is_ok());
        let err = validate(&many_dup, &many).unwrap_err();
        assert!(err.to_string().contains("3 and 39"), "{err}");
    }
}
