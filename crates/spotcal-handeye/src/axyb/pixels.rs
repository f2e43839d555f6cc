//! Maximum-likelihood refinement of both transforms on the detected pixels of every
//! image, for any model of where a target point appears (a circle's image centre, a
//! corner, a distorted point).
//!
//! For observation k of target point `j` in image i, with `camera_from_target_i =
//! Y A_i X`, the residual is `(project(camera_from_target_i, j) - pixel_k) / sigma_k`.
//! With the robot exact and the pixels the noisy measurements this is the
//! maximum-likelihood estimate; unlike [`super::refine_reprojection`] it takes the
//! projection as a [`TargetProjection`] and a sigma per pixel.

use nalgebra::{DMatrix, DVector, Isometry3, Point2, SMatrix, Vector2};
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem};

use super::refine::Parametrisation;
use super::{HandEyeConfig, HandEyeStd, HandEyeTransforms};
use crate::HandEyeError;
use crate::checks::{check_rotation_spread, finite};

/// Where target point `point` appears in the image with the target at
/// `camera_from_target`, px; `None` when it cannot (behind the camera).
pub trait TargetProjection {
    /// The predicted pixel.
    fn project(&self, camera_from_target: &Isometry3<f64>, point: usize) -> Option<Point2<f64>>;
}

/// One detected target point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelObservation {
    /// The image (index into the robot poses).
    pub view: usize,
    /// The target point (as [`TargetProjection::project`] numbers them).
    pub point: usize,
    /// Where it was detected, px.
    pub pixel: Point2<f64>,
    /// Its standard deviation, px per coordinate.
    pub sigma: f64,
}

/// The result of [`refine_pixels`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PixelCalibration {
    /// The refined transforms.
    pub transforms: HandEyeTransforms,
    /// Per observation (in the order given), detected minus predicted pixel, px.
    pub residuals_px: Vec<Vector2<f64>>,
    /// Per view, the RMS distance between detected and predicted pixels, px (0 for a
    /// view without observations).
    pub view_rms_px: Vec<f64>,
    /// `sum((residual / sigma)^2) / (2m - 12)`: 1 when the pixels scatter as their
    /// sigmas say.
    pub variance_factor: f64,
    /// Standard deviations from [`Self::covariance`].
    pub std: HandEyeStd,
    /// First-order covariance, 12 x 12, ordered as [`super::HandEyeCalibration::covariance`]:
    /// `(J^T J)^-1` of the whitened residuals, times [`Self::variance_factor`] when that is
    /// above 1.
    pub covariance: SMatrix<f64, 12, 12>,
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
}

/// Refine `initial` on the pixels `observations` of the target in the images taken at
/// the robot poses `base_from_ee` (the `A_i` of `camera_from_target_i = Y A_i X`).
///
/// # Errors
/// - [`HandEyeError::NotEnoughPoints`]: fewer than 3 poses or 7 observations.
/// - [`HandEyeError::InvalidParameter`]: an observation of a view that does not exist or
///   with a sigma that is not positive.
/// - [`HandEyeError::NonFinite`] in the poses, pixels or `initial`.
/// - [`HandEyeError::Degenerate`] when the robot rotations do not span two axes, a point
///   cannot be projected, or the normal equations are singular at the solution.
pub fn refine_pixels(
    projection: &dyn TargetProjection,
    base_from_ee: &[Isometry3<f64>],
    observations: &[PixelObservation],
    initial: &HandEyeTransforms,
    config: &HandEyeConfig,
) -> Result<PixelCalibration, HandEyeError> {
    check_inputs(base_from_ee, observations)?;
    if !finite(&initial.camera_from_base) || !finite(&initial.ee_from_target) {
        return Err(HandEyeError::NonFinite {
            what: "initial transforms",
            index: 0,
        });
    }
    check_rotation_spread(base_from_ee.iter(), config)?;
    let problem = PixelProblem {
        projection,
        robot: base_from_ee,
        obs: observations,
        param: Parametrisation::new(initial),
    };
    let report = LevenbergMarquardt::default()
        .max_iterations(config.max_iterations)
        .solve(&problem, Parametrisation::start(initial))?;
    let transforms = problem.param.transforms(&report.params);
    let m = observations.len();
    let variance_factor = report.residuals.norm_squared() / (2 * m - 12) as f64;
    let covariance = problem.param.covariance(&report, Some(1.0))? * variance_factor.max(1.0);
    let residuals_px: Vec<Vector2<f64>> = observations
        .iter()
        .enumerate()
        .map(|(k, o)| -Vector2::new(report.residuals[2 * k], report.residuals[2 * k + 1]) * o.sigma)
        .collect();
    let mut ss = vec![(0.0, 0usize); base_from_ee.len()];
    for (o, r) in observations.iter().zip(&residuals_px) {
        ss[o.view].0 += r.norm_squared();
        ss[o.view].1 += 1;
    }
    Ok(PixelCalibration {
        transforms,
        residuals_px,
        view_rms_px: ss
            .iter()
            .map(|&(s, n)| if n == 0 { 0.0 } else { (s / n as f64).sqrt() })
            .collect(),
        variance_factor,
        std: HandEyeStd::from_covariance(&covariance),
        covariance,
        iterations: report.iterations,
        converged: report.termination.converged(),
    })
}

/// The covariance that [`refine_pixels`] would report for a planned set of robot poses
/// (a planning aid): `(J^T J)^-1` of the whitened residuals at `nominal`, with the
/// pixels where `nominal` predicts them (their `pixel` is not used; each observation
/// says which point is expected in which view and with what sigma). Ordered as
/// [`super::HandEyeCalibration::covariance`].
///
/// # Errors
/// As [`refine_pixels`]; [`HandEyeError::Degenerate`] when the plan does not determine
/// both transforms.
pub fn predict_pixels(
    projection: &dyn TargetProjection,
    base_from_ee: &[Isometry3<f64>],
    observations: &[PixelObservation],
    nominal: &HandEyeTransforms,
    config: &HandEyeConfig,
) -> Result<SMatrix<f64, 12, 12>, HandEyeError> {
    // The same checks as the refinement (the pixels are replaced, so any finite value).
    let placed: Vec<PixelObservation> = observations
        .iter()
        .map(|o| PixelObservation {
            pixel: Point2::origin(),
            ..*o
        })
        .collect();
    check_inputs(base_from_ee, &placed)?;
    check_rotation_spread(base_from_ee.iter(), config)?;
    let problem = PixelProblem {
        projection,
        robot: base_from_ee,
        obs: &placed,
        param: Parametrisation::new(nominal),
    };
    let x = Parametrisation::start(nominal);
    let mut j = DMatrix::zeros(problem.residual_count(), 12);
    problem.jacobian(&x, &mut j)?;
    let cov = spotcal_geometry::lsq::inverse_spd(&j.tr_mul(&j)).map_err(|_| {
        HandEyeError::Degenerate {
            reason: "the planned poses do not determine both transforms".into(),
        }
    })?;
    // At the nominal the local increments are the parameters (J_r(0) = I).
    Ok(SMatrix::<f64, 12, 12>::from_fn(|r, c| cov[(r, c)]))
}

/// The checks [`refine_pixels`] and [`predict_pixels`] share: enough poses and
/// observations, finite robot poses and pixels, existing views, positive sigmas.
fn check_inputs(
    base_from_ee: &[Isometry3<f64>],
    observations: &[PixelObservation],
) -> Result<(), HandEyeError> {
    if base_from_ee.len() < 3 {
        return Err(HandEyeError::NotEnoughPoints {
            needed: 3,
            got: base_from_ee.len(),
        });
    }
    if observations.len() < 7 {
        return Err(HandEyeError::NotEnoughPoints {
            needed: 7,
            got: observations.len(),
        });
    }
    if let Some(i) = base_from_ee.iter().position(|a| !finite(a)) {
        return Err(HandEyeError::NonFinite {
            what: "base_from_ee",
            index: i,
        });
    }
    for (k, o) in observations.iter().enumerate() {
        if o.view >= base_from_ee.len() {
            return Err(HandEyeError::InvalidParameter {
                name: "observations",
                reason: format!(
                    "observation {k} is of view {}, which does not exist",
                    o.view
                ),
            });
        }
        if !(o.pixel.x.is_finite() && o.pixel.y.is_finite()) {
            return Err(HandEyeError::NonFinite {
                what: "pixels",
                index: k,
            });
        }
        if !(o.sigma.is_finite() && o.sigma > 0.0) {
            return Err(HandEyeError::InvalidParameter {
                name: "observations",
                reason: format!("observation {k}: sigma {} is not positive", o.sigma),
            });
        }
    }
    Ok(())
}

struct PixelProblem<'a> {
    projection: &'a dyn TargetProjection,
    robot: &'a [Isometry3<f64>],
    obs: &'a [PixelObservation],
    param: Parametrisation,
}

impl Problem for PixelProblem<'_> {
    type Error = HandEyeError;
    fn residual_count(&self) -> usize {
        2 * self.obs.len()
    }
    fn parameter_count(&self) -> usize {
        12
    }
    fn block_size(&self) -> usize {
        2
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), HandEyeError> {
        let t = self.param.transforms(x);
        let poses: Vec<Isometry3<f64>> =
            self.robot.iter().map(|a| t.camera_from_target(a)).collect();
        for (k, o) in self.obs.iter().enumerate() {
            let p = self
                .projection
                .project(&poses[o.view], o.point)
                .ok_or_else(|| HandEyeError::Degenerate {
                    reason: format!(
                        "target point {} cannot be projected in view {}",
                        o.point, o.view
                    ),
                })?;
            out[2 * k] = (p.x - o.pixel.x) / o.sigma;
            out[2 * k + 1] = (p.y - o.pixel.y) / o.sigma;
        }
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), HandEyeError> {
        // Central differences: the projection is the caller's, without derivatives; 24
        // evaluations of every observation per iteration.
        let m = self.residual_count();
        let (mut a, mut b) = (DVector::zeros(m), DVector::zeros(m));
        for p in 0..12 {
            let step = if p % 6 < 3 {
                1e-6
            } else {
                1e-6 * x[p].abs().max(100.0)
            };
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[p] += step;
            xm[p] -= step;
            self.residuals(&xp, &mut a)?;
            self.residuals(&xm, &mut b)?;
            for k in 0..m {
                out[(k, p)] = (a[k] - b[k]) / (2.0 * step);
            }
        }
        Ok(())
    }
}
