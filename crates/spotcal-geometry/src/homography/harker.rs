//! The Harker-O'Leary closed form (Harker & O'Leary, "Computation of homographies",
//! BMVC 2005; Neumayr, Zsombor-Murray & O'Leary 2011, eqs. 1-16).
//!
//! The affine part of H is eliminated by projecting onto the orthogonal complement of
//! the (mean-free) source points, which leaves a 3x3 symmetric eigenproblem for the
//! vanishing line `g3 = (h7, h8, h9)`, `|g3| = 1` ("the principal component", eq. 16);
//! the other six entries follow by back-substitution. Cost: one O(n) pass plus a 3x3
//! eigenproblem, against the 2n x 9 SVD of the DLT.

use nalgebra::{Matrix2, Matrix2x3, Matrix3, SymmetricEigen, Vector2, Vector3};

use super::{Homography, Normalised, validate};
use crate::{GeometryError, Result};

/// Estimate `plane_from_image` with the Harker-O'Leary closed form (spec section 1,
/// steps 1-7).
///
/// `image[i]` (pixels) corresponds to `plane[i]` (metric); n >= 4, no duplicates, neither
/// set collinear. Exact on noise-free data. Corresponds to OpenCV's
/// `HomographyHO::homographyHO` (calib3d, `ippe.cpp`).
///
/// Errors: [`GeometryError::NotEnoughPoints`], [`GeometryError::LengthMismatch`],
/// [`GeometryError::NonFinite`], and [`GeometryError::Degenerate`] when the points do
/// not determine a unique homography (the eigenproblem has a double smallest root).
pub fn harker(
    image: &[nalgebra::Point2<f64>],
    plane: &[nalgebra::Point2<f64>],
) -> Result<Homography> {
    let nd = validate(image, plane)?;
    let h_n = harker_normalised(&nd)?;
    // Step 7: denormalise, plane_from_image = T_pl^-1 H~ T_img.
    Homography::from_plane_from_image(nd.plane_t.inverse_matrix() * h_n * nd.image_t.matrix())
}

/// Steps 2-6 on validated, normalised points: `plane_n_from_image_n`, `|g3| = 1`.
pub(crate) fn harker_normalised(nd: &Normalised) -> Result<Matrix3<f64>> {
    let n = nd.image.len() as f64;

    // Step 2-3: accumulate every sum the 2n x 3 matrix D needs, without forming it.
    // Source p = (x, y) normalised image points; target (x', y') normalised plane points.
    // c1 = -x'x, c2 = -x'y, c3 = -y'x, c4 = -y'y; Mx = [c1 - m1, c2 - m2, -x'].
    let mut ptp = Matrix2::zeros(); // P^T P
    let mut ptmx = Matrix2x3::zeros(); // P^T Mx (means drop out: P is mean-free)
    let mut ptmy = Matrix2x3::zeros();
    let mut mxtmx = Matrix3::zeros(); // sum of raw outer products, centred below
    let mut mytmy = Matrix3::zeros();
    let mut sum_x = Vector3::zeros(); // sums of the raw columns of Mx (c1, c2, -x')
    let mut sum_y = Vector3::zeros();
    for (p, q) in nd.image.iter().zip(&nd.plane) {
        let (x, y, xp, yp) = (p.x, p.y, q.x, q.y);
        let rx = Vector3::new(-xp * x, -xp * y, -xp);
        let ry = Vector3::new(-yp * x, -yp * y, -yp);
        let pv = Vector2::new(x, y);
        ptp += pv * pv.transpose();
        ptmx += pv * rx.transpose();
        ptmy += pv * ry.transpose();
        mxtmx += rx * rx.transpose();
        mytmy += ry * ry.transpose();
        sum_x += rx;
        sum_y += ry;
    }
    let mean_x = sum_x / n;
    let mean_y = sum_y / n;
    // Centre the first two columns only; the third (-x', -y') is already mean-free.
    let centre = |m: &mut Matrix3<f64>, mean: &Vector3<f64>, sum: &Vector3<f64>| {
        let c = Vector3::new(mean.x, mean.y, 0.0);
        *m -= c * sum.transpose() + sum * c.transpose() - n * c * c.transpose();
    };
    centre(&mut mxtmx, &mean_x, &sum_x);
    centre(&mut mytmy, &mean_y, &sum_y);

    // Step 4-5: D^T D = Mx^T (I - P P+) Mx + My^T (I - P P+) My.
    let ptp_inv = ptp.try_inverse().ok_or_else(|| GeometryError::Degenerate {
        reason: "image points are collinear".into(),
    })?;
    let dtd =
        (mxtmx - ptmx.transpose() * ptp_inv * ptmx) + (mytmy - ptmy.transpose() * ptp_inv * ptmy);
    let eig = SymmetricEigen::new(dtd);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (lmin, lmid, lmax) = (
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        eig.eigenvalues[order[2]],
    );
    // A double smallest root means a family of solutions: the points do not fix H.
    if !(lmid > 1e-14 * lmax) || !lmin.is_finite() {
        return Err(GeometryError::Degenerate {
            reason: "the correspondences do not determine a unique homography".into(),
        });
    }
    let g3: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();

    // Step 6: back-substitution.
    let h12 = -(ptp_inv * ptmx * g3);
    let h45 = -(ptp_inv * ptmy * g3);
    let h3 = -(mean_x.x * g3.x + mean_x.y * g3.y);
    let h6 = -(mean_y.x * g3.x + mean_y.y * g3.y);
    Ok(Matrix3::new(
        h12.x, h12.y, h3, h45.x, h45.y, h6, g3.x, g3.y, g3.z,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    #[test]
    fn recovers_a_known_homography_exactly() {
        let truth = Matrix3::new(0.8, 0.1, -20.0, -0.05, 1.1, 15.0, 1e-4, -2e-4, 1.0);
        let h_true = Homography::from_plane_from_image(truth).unwrap();
        let image: Vec<_> = [
            (10.0, 20.0),
            (600.0, 40.0),
            (580.0, 450.0),
            (30.0, 470.0),
            (300.0, 250.0),
            (150.0, 390.0),
        ]
        .iter()
        .map(|&(u, v)| Point2::new(u, v))
        .collect();
        let plane: Vec<_> = image.iter().map(|p| h_true.to_plane(p).unwrap()).collect();
        for n in 4..=6 {
            let h = harker(&image[..n], &plane[..n]).unwrap();
            let err = (h.plane_from_image() - h_true.plane_from_image()).norm()
                / h_true.plane_from_image().norm();
            assert!(err < 1e-12, "n = {n}: relative error {err}");
        }
    }
}
