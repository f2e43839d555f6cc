//! The least-squares planar pose fit (Neumayr et al. 2011, eq. 22).

use nalgebra::{DMatrix, Matrix3, Point2, Vector2};
use spotcal_geometry::PlanarPose;
use spotcal_geometry::rigid::fit_rigid_2d;

use crate::{PlanarError, Result};

/// A fitted pose with its covariance.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PoseFit {
    /// The pose.
    pub pose: PlanarPose,
    /// Covariance of (a, b, phi), mm^2 / mm rad / rad^2.
    pub covariance: Matrix3<f64>,
    /// RMS distance between fitted and measured FF points, mm.
    pub rms_mm: f64,
}

/// Weighted least-squares planar pose from EE points and their measured FF positions
/// (2-D Procrustes, each point weighted by the inverse of its variance from the diagonal
/// blocks of `cov_ff`), with the covariance propagated from the 2n x 2n covariance
/// `cov_ff` of the FF points (x0, y0, x1, y1, ...): `Cov = A Sigma A^T`,
/// `A = (J^T W J)^-1 J^T W`, `J_j = [I, R'(phi) x_j]`. Needs at least 2 distinct points.
pub fn fit_pose(ee: &[Point2<f64>], ff: &[Point2<f64>], cov_ff: &DMatrix<f64>) -> Result<PoseFit> {
    let n = ee.len();
    if n < 2 || ff.len() != n {
        return Err(PlanarError::NotEnoughLeds {
            needed: 2,
            got: n.min(ff.len()),
        });
    }
    if cov_ff.nrows() != 2 * n || cov_ff.ncols() != 2 * n {
        return Err(PlanarError::Invalid {
            name: "covariance",
            reason: format!(
                "must be {0}x{0}, got {1}x{2}",
                2 * n,
                cov_ff.nrows(),
                cov_ff.ncols()
            ),
        });
    }
    // Weights: each LED by the inverse of its own FF variance (the diagonal blocks of
    // cov_ff), so that a poorly measured LED counts less. With all-zero covariance the
    // fit is unweighted.
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let v = 0.5 * (cov_ff[(2 * k, 2 * k)] + cov_ff[(2 * k + 1, 2 * k + 1)]);
            if v > 0.0 && v.is_finite() {
                1.0 / v
            } else {
                0.0
            }
        })
        .collect();
    let weights = if w.iter().all(|x| *x > 0.0) {
        let m = w.iter().cloned().fold(0.0, f64::max);
        w.iter().map(|x| x / m).collect::<Vec<_>>()
    } else {
        vec![1.0; n]
    };
    let fit = fit_rigid_2d(ee, ff, Some(&weights))?;
    let iso = fit.dst_from_src;
    let pose = PlanarPose::new(iso.translation.x, iso.translation.y, iso.rotation.angle())?;
    let (s, c) = pose.phi.sin_cos();
    let mut j = DMatrix::zeros(2 * n, 3);
    for (k, x) in ee.iter().enumerate() {
        // d/dphi of R(phi) x = R'(phi) x.
        let d = Vector2::new(-s * x.x - c * x.y, c * x.x - s * x.y);
        j[(2 * k, 0)] = 1.0;
        j[(2 * k + 1, 1)] = 1.0;
        j[(2 * k, 2)] = d.x;
        j[(2 * k + 1, 2)] = d.y;
    }
    let wd = DMatrix::from_fn(
        2 * n,
        2 * n,
        |r, c| if r == c { weights[r / 2] } else { 0.0 },
    );
    let jtw = j.transpose() * &wd;
    let jtj = &jtw * &j;
    let inv = jtj.try_inverse().ok_or_else(|| PlanarError::Degenerate {
        reason: "the pose is not determined by the LEDs used (coincident points?)".into(),
    })?;
    // Weighted least squares: d pose = (J^T W J)^-1 J^T W d X.
    let a = &inv * jtw;
    let cov = &a * cov_ff * a.transpose();
    let covariance = Matrix3::from_fn(|r, c| cov[(r, c)]);
    Ok(PoseFit {
        pose,
        covariance,
        rms_mm: fit.rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_pose_and_propagates_isotropic_noise() {
        let ee = [
            Point2::new(0.0, 0.0),
            Point2::new(40.0, 0.0),
            Point2::new(0.0, 30.0),
            Point2::new(25.0, 35.0),
        ];
        let truth = PlanarPose::new(-5.0, 690.0, 0.3).unwrap();
        let ff: Vec<_> = ee.iter().map(|x| truth.apply(x)).collect();
        let s2 = 0.01f64.powi(2);
        let fit = fit_pose(&ee, &ff, &(DMatrix::identity(8, 8) * s2)).unwrap();
        assert!((fit.pose.a - truth.a).abs() < 1e-12 && (fit.pose.phi - truth.phi).abs() < 1e-14);
        // Isotropic noise: var(phi) = s^2 / sum |x_j - mean|^2.
        let mean = ee.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / 4.0;
        let spread: f64 = ee.iter().map(|p| (p.coords - mean).norm_squared()).sum();
        assert!((fit.covariance[(2, 2)] - s2 / spread).abs() < 1e-12 * s2 / spread + 1e-20);
        assert!(fit_pose(&ee[..1], &ff[..1], &DMatrix::identity(2, 2)).is_err());
    }
}
