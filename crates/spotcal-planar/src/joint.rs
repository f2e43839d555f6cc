//! The pose of one image refined together with the homography (beyond the paper): the
//! measurement image's LED centres constrain five of `ff_from_image`'s eight degrees of
//! freedom as well as the pose, and the calibration image's information on the map enters
//! as its Gaussian prior (the calibration's 8x8 covariance). Minimises
//!
//! ```text
//! sum_k |c_k - c(H, pose(e_k))|^2_{C_k^-1} + |g - g_cal|^2_{P^-1}
//! ```
//!
//! over the map `g` (`ff_from_image`, `[2][2] = 1`) and the pose, with `c(H, x)` the
//! centre of the image of the disc of radius `R` at `x` (`H = g^-1`) and `C_k` each
//! centre's covariance; Gauss-Newton from the sequential estimate. To first order this is
//! the maximum-likelihood estimate from both images at once, whose covariance reaches the
//! per-image Cramér-Rao bound where the sequential estimate (map from the calibration image
//! alone, then the pose) does not (`tests/pipeline_bound.rs`).

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Point2, SMatrix};

use crate::PlanarPose;
use crate::identify::disc_image_centre;

/// A refined pose and its covariance.
pub(crate) struct JointPose {
    pub pose: PlanarPose,
    pub covariance: Matrix3<f64>,
}

/// `image_from_ff` and its inverse from the `ff_from_image` entries `t[0..8]`.
fn maps(t: &[f64]) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let g = Matrix3::new(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], 1.0);
    Some((g.try_inverse()?, g))
}

/// Refine `start` and the map `g_cal` (entries, `[2][2] = 1`) with prior covariance
/// `cov_g` on the centres `centres` (px) of the LEDs at `ee` (EE frame, mm), each with
/// covariance `centre_cov`. `None` when the prior is singular or a step fails (the caller
/// keeps the sequential estimate).
pub(crate) fn refine(
    g_cal: &Matrix3<f64>,
    cov_g: &SMatrix<f64, 8, 8>,
    ee: &[Point2<f64>],
    centres: &[Point2<f64>],
    centre_cov: &[Matrix2<f64>],
    radius: f64,
    start: PlanarPose,
) -> Option<JointPose> {
    let prior = cov_g.try_inverse()?;
    let g0: Vec<f64> = (0..8)
        .map(|k| g_cal[(k / 3, k % 3)] / g_cal[(2, 2)])
        .collect();
    let weights: Vec<Matrix2<f64>> = centre_cov
        .iter()
        .map(|c| c.try_inverse())
        .collect::<Option<_>>()?;
    let mut t = g0.clone();
    t.extend([start.a, start.b, start.phi]);
    let residuals = |t: &[f64]| -> Option<Vec<f64>> {
        let pose = PlanarPose::new(t[8], t[9], t[10]).ok()?;
        let (h, g) = maps(t)?;
        let mut r = Vec::with_capacity(2 * ee.len());
        for (e, c) in ee.iter().zip(centres) {
            // The centre of the image of the disc at the LED.
            let p = disc_image_centre(&h, Some(&g), &pose.apply(e), radius)?;
            r.extend([c.x - p.x, c.y - p.y]);
        }
        Some(r)
    };
    let n = 2 * ee.len();
    let mut normal = DMatrix::zeros(11, 11);
    for _ in 0..6 {
        let r0 = residuals(&t)?;
        let mut j = DMatrix::zeros(n, 11);
        for k in 0..11 {
            let step = 1e-7 * t[k].abs().max(1e-4);
            let (mut tp, mut tm) = (t.clone(), t.clone());
            tp[k] += step;
            tm[k] -= step;
            let (rp, rm) = (residuals(&tp)?, residuals(&tm)?);
            for i in 0..n {
                // d prediction / d t = -(d residual / d t).
                j[(i, k)] = -(rp[i] - rm[i]) / (2.0 * step);
            }
        }
        let mut w = DMatrix::zeros(n, n);
        for (i, wi) in weights.iter().enumerate() {
            for a in 0..2 {
                for b in 0..2 {
                    w[(2 * i + a, 2 * i + b)] = wi[(a, b)];
                }
            }
        }
        let jtw = j.transpose() * &w;
        normal = &jtw * &j;
        let mut rhs = &jtw * DVector::from_vec(r0);
        let dg = DVector::from_iterator(8, (0..8).map(|k| t[k] - g0[k]));
        let pdg = prior * SMatrix::<f64, 8, 1>::from_iterator(dg.iter().copied());
        for a in 0..8 {
            for b in 0..8 {
                normal[(a, b)] += prior[(a, b)];
            }
            rhs[a] -= pdg[a];
        }
        let step = normal.clone().cholesky()?.solve(&rhs);
        for k in 0..11 {
            t[k] += step[k];
        }
        if step.iter().skip(8).all(|s| s.abs() < 1e-9) {
            break;
        }
    }
    let cov = normal.cholesky()?.inverse();
    let pose = PlanarPose::new(t[8], t[9], t[10]).ok()?;
    let covariance = Matrix3::from_fn(|r, c| cov[(8 + r, 8 + c)]);
    covariance
        .iter()
        .all(|v| v.is_finite())
        .then_some(JointPose { pose, covariance })
}
