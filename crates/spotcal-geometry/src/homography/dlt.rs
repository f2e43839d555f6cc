//! The normalised direct linear transform (Hartley & Zisserman, MVG 2nd ed., alg. 4.2).

use nalgebra::{DMatrix, Matrix3};

use super::{Homography, validate};
use crate::{GeometryError, Result};

/// Estimate `plane_from_image` by the normalised DLT.
///
/// Builds the 2n x 9 system `A h = 0` on Hartley-normalised points and takes the right
/// singular vector of the smallest singular value. At n = 4 the system is 8 x 9 and a
/// *thin* SVD has no null vector, so A is padded with zero rows to at least 9 x 9 and
/// the full set of right singular vectors is used. Corresponds to OpenCV's
/// `cv::findHomography(src, dst, 0)` before its Levenberg-Marquardt step.
///
/// Errors as [`super::harker`]; [`GeometryError::Degenerate`] when the two smallest
/// singular values are both (relatively) zero.
pub fn dlt(image: &[nalgebra::Point2<f64>], plane: &[nalgebra::Point2<f64>]) -> Result<Homography> {
    let nd = validate(image, plane)?;
    let n = image.len();
    let rows = (2 * n).max(9);
    let mut a = DMatrix::<f64>::zeros(rows, 9);
    for (i, (p, q)) in nd.image.iter().zip(&nd.plane).enumerate() {
        let (x, y, xp, yp) = (p.x, p.y, q.x, q.y);
        // x' (h7 x + h8 y + h9) = h1 x + h2 y + h3, and likewise for y'.
        let r0 = [x, y, 1.0, 0.0, 0.0, 0.0, -xp * x, -xp * y, -xp];
        let r1 = [0.0, 0.0, 0.0, x, y, 1.0, -yp * x, -yp * y, -yp];
        for j in 0..9 {
            a[(2 * i, j)] = r0[j];
            a[(2 * i + 1, j)] = r1[j];
        }
    }
    let svd = crate::linalg::svd(&a, false)?;
    // Non-increasing singular values; V^T is 9 x 9 (the padding keeps that explicit).
    let s = &svd.singular_values;
    if !(s[s.len() - 2] > 1e-10 * s[0]) {
        return Err(GeometryError::Degenerate {
            reason: "the correspondences do not determine a unique homography".into(),
        });
    }
    let h = svd.null_vector();
    let h_n = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    Homography::from_plane_from_image(nd.plane_t.inverse_matrix() * h_n * nd.image_t.matrix())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    #[test]
    fn four_points_use_the_full_null_space() {
        let image = [
            Point2::new(0.0, 0.0),
            Point2::new(640.0, 10.0),
            Point2::new(620.0, 470.0),
            Point2::new(15.0, 480.0),
        ];
        let plane = [
            Point2::new(0.0, 0.0),
            Point2::new(100.0, 0.0),
            Point2::new(100.0, 80.0),
            Point2::new(0.0, 80.0),
        ];
        let h = dlt(&image, &plane).unwrap();
        for (p, q) in image.iter().zip(&plane) {
            assert!((h.to_plane(p).unwrap() - q).norm() < 1e-10);
        }
    }
}
