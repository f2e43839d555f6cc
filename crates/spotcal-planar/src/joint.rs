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

/// One image's identified LEDs: their EE positions (mm), centres (px) with covariances,
/// and the pose to start from.
pub(crate) struct View<'a> {
    pub ee: &'a [Point2<f64>],
    pub centres: &'a [Point2<f64>],
    pub centre_cov: &'a [Matrix2<f64>],
    pub start: PlanarPose,
}

/// The joint estimate: each view's pose, and the map (`ff_from_image` entries,
/// `[2][2] = 1`) with its 8x8 covariance.
pub(crate) struct Joint {
    pub poses: Vec<JointPose>,
    pub map: Matrix3<f64>,
    pub map_covariance: SMatrix<f64, 8, 8>,
}

/// `image_from_ff` and its inverse from the `ff_from_image` entries `t[0..8]`.
fn maps(t: &[f64]) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let g = Matrix3::new(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], 1.0);
    Some((g.try_inverse()?, g))
}

/// Refine `start` and the map `g_cal` (entries, `[2][2] = 1`) with prior covariance
/// `cov_g` on the centres of one image (see [`refine_views`]).
pub(crate) fn refine(
    g_cal: &Matrix3<f64>,
    cov_g: &SMatrix<f64, 8, 8>,
    view: View<'_>,
    radius: f64,
) -> Option<JointPose> {
    refine_views(g_cal, cov_g, &[view], radius)?.poses.pop()
}

/// Refine the map and every view's pose together: the map's prior is `g_cal` with
/// covariance `cov_g` (the calibration images' information, which also fixes the frame),
/// each view adds its centres. `None` when the prior is singular or a step fails (the
/// caller keeps what it had).
pub(crate) fn refine_views(
    g_cal: &Matrix3<f64>,
    cov_g: &SMatrix<f64, 8, 8>,
    views: &[View<'_>],
    radius: f64,
) -> Option<Joint> {
    let prior = cov_g.try_inverse()?;
    let g0: Vec<f64> = (0..8)
        .map(|k| g_cal[(k / 3, k % 3)] / g_cal[(2, 2)])
        .collect();
    let weights: Vec<Matrix2<f64>> = views
        .iter()
        .flat_map(|v| v.centre_cov.iter())
        .map(|c| c.try_inverse())
        .collect::<Option<_>>()?;
    let np = 8 + 3 * views.len();
    let mut t = g0.clone();
    for v in views {
        t.extend([v.start.a, v.start.b, v.start.phi]);
    }
    // Residuals of view `k` (centre minus predicted centre), appended to `out`.
    let view_residuals = |t: &[f64], k: usize, out: &mut Vec<f64>| -> Option<()> {
        let (h, g) = maps(t)?;
        let v = &views[k];
        let pose = PlanarPose::new(t[8 + 3 * k], t[9 + 3 * k], t[10 + 3 * k]).ok()?;
        for (e, c) in v.ee.iter().zip(v.centres) {
            // The centre of the image of the disc at the LED.
            let p = disc_image_centre(&h, Some(&g), &pose.apply(e), radius)?;
            out.extend([c.x - p.x, c.y - p.y]);
        }
        Some(())
    };
    let residuals = |t: &[f64]| -> Option<Vec<f64>> {
        let mut r = Vec::new();
        for k in 0..views.len() {
            view_residuals(t, k, &mut r)?;
        }
        Some(r)
    };
    let offsets: Vec<usize> = views
        .iter()
        .scan(0, |o, v| {
            let here = *o;
            *o += 2 * v.ee.len();
            Some(here)
        })
        .collect();
    let n: usize = views.iter().map(|v| 2 * v.ee.len()).sum();
    // The weighted squares of the residuals `r` at `t`, plus the prior's.
    let objective = |t: &[f64], r: &[f64]| -> f64 {
        let data: f64 = weights
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let v = nalgebra::Vector2::new(r[2 * i], r[2 * i + 1]);
                (v.transpose() * w * v)[0]
            })
            .sum();
        let dg = SMatrix::<f64, 8, 1>::from_iterator((0..8).map(|k| t[k] - g0[k]));
        data + (dg.transpose() * prior * dg)[0]
    };
    let mut normal = DMatrix::zeros(np, np);
    for _ in 0..8 {
        let r0 = residuals(&t)?;
        // d prediction / d t = -(d residual / d t); a pose moves its own view only.
        let mut j = DMatrix::zeros(n, np);
        for p in 0..np {
            let step = 1e-7 * t[p].abs().max(1e-4);
            let (mut tp, mut tm) = (t.clone(), t.clone());
            tp[p] += step;
            tm[p] -= step;
            let (rows, (rp, rm)) = if p < 8 {
                (0..n, (residuals(&tp)?, residuals(&tm)?))
            } else {
                let k = (p - 8) / 3;
                let (mut a, mut b) = (Vec::new(), Vec::new());
                view_residuals(&tp, k, &mut a)?;
                view_residuals(&tm, k, &mut b)?;
                (offsets[k]..offsets[k] + a.len(), (a, b))
            };
            let first = rows.start;
            for i in rows {
                j[(i, p)] = -(rp[i - first] - rm[i - first]) / (2.0 * step);
            }
        }
        // J^T W J and J^T W r with the 2x2 blocks of W.
        normal = DMatrix::zeros(np, np);
        let mut rhs = DVector::zeros(np);
        for (i, w) in weights.iter().enumerate() {
            let rows = j.rows(2 * i, 2);
            let wj = w * rows;
            normal += rows.transpose() * &wj;
            let r = nalgebra::Vector2::new(r0[2 * i], r0[2 * i + 1]);
            rhs += wj.transpose() * r;
        }
        let dg = SMatrix::<f64, 8, 1>::from_iterator((0..8).map(|k| t[k] - g0[k]));
        let pdg = prior * dg;
        for a in 0..8 {
            for b in 0..8 {
                normal[(a, b)] += prior[(a, b)];
            }
            rhs[a] -= pdg[a];
        }
        let step = normal.clone().cholesky()?.solve(&rhs);
        // Take the step, halved until the objective falls: the prior of a calibration
        // from noise-free centres is so sharp that a full Gauss-Newton step can
        // overshoot.
        let before = objective(&t, &r0);
        let mut accepted = false;
        let mut scale = 1.0;
        for _ in 0..12 {
            let cand: Vec<f64> = t
                .iter()
                .zip(step.iter())
                .map(|(a, s)| a + scale * s)
                .collect();
            if let Some(r) = residuals(&cand)
                && objective(&cand, &r) <= before
            {
                t = cand;
                accepted = true;
                break;
            }
            scale *= 0.5;
        }
        if !accepted || step.iter().skip(8).all(|s| (scale * s).abs() < 1e-9) {
            break;
        }
    }
    let cov = normal.cholesky()?.inverse();
    let mut poses = Vec::with_capacity(views.len());
    for k in 0..views.len() {
        let o = 8 + 3 * k;
        let covariance = Matrix3::from_fn(|r, c| cov[(o + r, o + c)]);
        if !covariance.iter().all(|v| v.is_finite()) {
            return None;
        }
        poses.push(JointPose {
            pose: PlanarPose::new(t[o], t[o + 1], t[o + 2]).ok()?,
            covariance,
        });
    }
    let map = Matrix3::new(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], 1.0);
    let map_covariance = SMatrix::<f64, 8, 8>::from_fn(|r, c| cov[(r, c)]);
    Some(Joint {
        poses,
        map,
        map_covariance,
    })
}
