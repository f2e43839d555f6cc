//! Maximum-likelihood refinement of both transforms on the pixel reprojection error.
//!
//! For target point `P_k` seen in image i at pixel `p_ik`:
//!
//! ```text
//! X_c = R_Y (R_A (R_X P_k + t_X) + t_A) + t_Y,     residual = pi(X_c) - p_ik
//! d X_c / d w_X = -R_Y R_A R_X [P_k]x J_r(w_X),   d X_c / d t_X = R_Y R_A
//! d X_c / d w_Y = -R_Y [R_A (R_X P_k + t_X) + t_A]x J_r(w_Y),   d X_c / d t_Y = I
//! ```
//!
//! with `pi` the camera's projection ([`Camera::project_with_jacobians`]). The robot
//! poses are taken as exact and the pixels as the noisy measurements, so with Gaussian
//! pixel noise this is the maximum-likelihood estimate of both transforms (unlike the
//! pose-residual refinement, which needs an assumed length-per-radian weight).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point2, Point3, SMatrix, Vector2, Vector3};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem};
use spotcal_geometry::rotation::skew;

use super::refine::Parametrisation;
use super::{HandEyeConfig, HandEyeStd, HandEyeTransforms};
use crate::HandEyeError;
use crate::checks::{check_rotation_spread, finite};

/// One image: the robot pose and the target points' pixels in it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReprojectionView {
    /// The robot's pose of its end effector.
    pub base_from_ee: Isometry3<f64>,
    /// Per target point (same order and length as `target_points`), its observed pixel,
    /// or `None` where it was not detected.
    pub pixels: Vec<Option<Point2<f64>>>,
}

impl ReprojectionView {
    /// A view from its parts.
    pub fn new(base_from_ee: Isometry3<f64>, pixels: Vec<Option<Point2<f64>>>) -> Self {
        Self {
            base_from_ee,
            pixels,
        }
    }
}

/// Options of [`refine_reprojection`]. Build by value:
/// `ReprojectionConfig::default().pixel_sigma(0.2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ReprojectionConfig {
    /// Maximum Levenberg-Marquardt iterations. Default 100.
    pub max_iterations: usize,
    /// Known pixel noise, px per coordinate, for the covariance. Default `None`:
    /// estimated as `s^2 = SS / (2m - 12)` over the m observations.
    pub pixel_sigma: Option<f64>,
    /// Degeneracy threshold on the robot rotation spread, rad (as
    /// [`HandEyeConfig::min_rotation_spread`]). Default 0.01.
    pub min_rotation_spread: f64,
}

impl Default for ReprojectionConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            pixel_sigma: None,
            min_rotation_spread: HandEyeConfig::default().min_rotation_spread,
        }
    }
}

impl ReprojectionConfig {
    /// Set the maximum number of iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Use a known pixel noise (per coordinate) for the covariance.
    pub fn pixel_sigma(mut self, sigma: f64) -> Self {
        self.pixel_sigma = Some(sigma);
        self
    }
    /// Set the degeneracy threshold on the rotation spread, rad.
    pub fn min_rotation_spread(mut self, rad: f64) -> Self {
        self.min_rotation_spread = rad;
        self
    }
}

/// The result of [`refine_reprojection`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ReprojectionCalibration {
    /// Y, refined.
    pub camera_from_base: Isometry3<f64>,
    /// X, refined.
    pub ee_from_target: Isometry3<f64>,
    /// RMS over all observations of the reprojection distance, px (per coordinate:
    /// / sqrt(2)).
    pub rms_px: f64,
    /// Per view and target point, predicted minus observed pixel (`None` where not
    /// observed).
    pub residuals: Vec<Vec<Option<Vector2<f64>>>>,
    /// Standard deviations from [`Self::covariance`].
    pub std: HandEyeStd,
    /// First-order covariance, 12x12, ordered as [`super::HandEyeCalibration::covariance`].
    pub covariance: SMatrix<f64, 12, 12>,
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
}

impl ReprojectionCalibration {
    /// The refined transforms.
    pub fn transforms(&self) -> HandEyeTransforms {
        HandEyeTransforms::new(self.camera_from_base, self.ee_from_target)
    }
}

/// Refine `initial` (e.g. from [`super::calibrate`] on per-image PnP poses) on the pixel
/// reprojection error of `target_points` (target frame, mm, exact) in every view.
///
/// # Errors
/// - [`HandEyeError::NotEnoughPoints`]: fewer than 3 views, or fewer than 6 observations.
/// - [`HandEyeError::LengthMismatch`]: a view's `pixels` differs in length from
///   `target_points`.
/// - [`HandEyeError::NonFinite`] in the points, pixels, robot poses or `initial`.
/// - [`HandEyeError::Degenerate`] when the robot rotations do not span two axes or the
///   normal equations are singular at the solution.
/// - [`HandEyeError::Geometry`]: a bad `pixel_sigma`; a target point behind the camera at
///   the start.
pub fn refine_reprojection(
    camera: &Camera,
    target_points: &[Point3<f64>],
    views: &[ReprojectionView],
    initial: &HandEyeTransforms,
    config: &ReprojectionConfig,
) -> Result<ReprojectionCalibration, HandEyeError> {
    if views.len() < 3 {
        return Err(HandEyeError::NotEnoughPoints {
            needed: 3,
            got: views.len(),
        });
    }
    if let Some(index) = target_points
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        return Err(HandEyeError::NonFinite {
            what: "target points",
            index,
        });
    }
    let mut obs = Vec::new();
    for (i, v) in views.iter().enumerate() {
        if v.pixels.len() != target_points.len() {
            return Err(HandEyeError::LengthMismatch {
                what: "view pixels and target points",
                left: v.pixels.len(),
                right: target_points.len(),
            });
        }
        if !finite(&v.base_from_ee) {
            return Err(HandEyeError::NonFinite {
                what: "base_from_ee",
                index: i,
            });
        }
        for (k, p) in v.pixels.iter().enumerate() {
            if let Some(p) = p {
                if !(p.x.is_finite() && p.y.is_finite()) {
                    return Err(HandEyeError::NonFinite {
                        what: "pixels",
                        index: i,
                    });
                }
                obs.push(Observation {
                    view: i,
                    point: k,
                    pixel: *p,
                });
            }
        }
    }
    if obs.len() < 6 {
        return Err(HandEyeError::NotEnoughPoints {
            needed: 6,
            got: obs.len(),
        });
    }
    if !finite(&initial.camera_from_base) || !finite(&initial.ee_from_target) {
        return Err(HandEyeError::NonFinite {
            what: "initial transforms",
            index: 0,
        });
    }
    if let Some(s) = config.pixel_sigma
        && !(s.is_finite() && s > 0.0)
    {
        return Err(HandEyeError::InvalidParameter {
            name: "pixel_sigma",
            reason: format!("must be finite and positive, got {s}"),
        });
    }
    let spread = HandEyeConfig::default().min_rotation_spread(config.min_rotation_spread);
    check_rotation_spread(views.iter().map(|v| &v.base_from_ee), &spread)?;

    let robot = views
        .iter()
        .map(|v| {
            (
                v.base_from_ee.rotation.to_rotation_matrix().into_inner(),
                v.base_from_ee.translation.vector,
            )
        })
        .collect();
    let problem = ReprojectionProblem {
        camera,
        points: target_points,
        obs: &obs,
        robot,
        param: Parametrisation::new(initial),
    };
    let report = LevenbergMarquardt::default()
        .max_iterations(config.max_iterations)
        .solve(&problem, Parametrisation::start(initial))?;
    let transforms = problem.param.transforms(&report.params);
    let covariance = problem.param.covariance(&report, config.pixel_sigma)?;
    let mut residuals: Vec<Vec<Option<Vector2<f64>>>> =
        views.iter().map(|v| vec![None; v.pixels.len()]).collect();
    for (j, o) in obs.iter().enumerate() {
        residuals[o.view][o.point] = Some(Vector2::new(
            report.residuals[2 * j],
            report.residuals[2 * j + 1],
        ));
    }
    Ok(ReprojectionCalibration {
        camera_from_base: transforms.camera_from_base,
        ee_from_target: transforms.ee_from_target,
        rms_px: (report.residuals.norm_squared() / obs.len() as f64).sqrt(),
        residuals,
        std: HandEyeStd::from_covariance(&covariance),
        covariance,
        iterations: report.iterations,
        converged: report.termination.converged(),
    })
}

struct Observation {
    view: usize,
    point: usize,
    pixel: Point2<f64>,
}

struct ReprojectionProblem<'a> {
    camera: &'a Camera,
    points: &'a [Point3<f64>],
    obs: &'a [Observation],
    robot: Vec<(Matrix3<f64>, Vector3<f64>)>,
    param: Parametrisation,
}

impl Problem for ReprojectionProblem<'_> {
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
        let s = self.param.state(x);
        for (j, o) in self.obs.iter().enumerate() {
            let (ra, ta) = &self.robot[o.view];
            let p = self.points[o.point].coords;
            let pc = s.ry * (ra * (s.rx * p + s.tx) + ta) + s.ty;
            let px = self.camera.project(&Point3::from(pc))?;
            out[2 * j] = px.x - o.pixel.x;
            out[2 * j + 1] = px.y - o.pixel.y;
        }
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), HandEyeError> {
        let s = self.param.state(x);
        for (j, o) in self.obs.iter().enumerate() {
            let (ra, ta) = &self.robot[o.view];
            let p = self.points[o.point].coords;
            let q = ra * (s.rx * p + s.tx) + ta;
            let pc = s.ry * q + s.ty;
            let jp = self
                .camera
                .project_with_jacobians(&Point3::from(pc))?
                .wrt_point;
            let ryra = s.ry * ra;
            let blocks = [
                jp * (-s.ry * skew(&q) * s.jr_y),
                jp,
                jp * (-ryra * s.rx * skew(&p) * s.jr_x),
                jp * ryra,
            ];
            for (b, m) in blocks.iter().enumerate() {
                for k in 0..3 {
                    out[(2 * j, 3 * b + k)] = m[(0, k)];
                    out[(2 * j + 1, 3 * b + k)] = m[(1, k)];
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(super) fn check_reprojection_jacobian(
    camera: &Camera,
    target_points: &[Point3<f64>],
    views: &[ReprojectionView],
    initial: &HandEyeTransforms,
    x: &DVector<f64>,
) -> f64 {
    let mut obs = Vec::new();
    for (i, v) in views.iter().enumerate() {
        for (k, p) in v.pixels.iter().enumerate() {
            if let Some(p) = p {
                obs.push(Observation {
                    view: i,
                    point: k,
                    pixel: *p,
                });
            }
        }
    }
    let problem = ReprojectionProblem {
        camera,
        points: target_points,
        obs: &obs,
        robot: views
            .iter()
            .map(|v| {
                (
                    v.base_from_ee.rotation.to_rotation_matrix().into_inner(),
                    v.base_from_ee.translation.vector,
                )
            })
            .collect(),
        param: Parametrisation::new(initial),
    };
    spotcal_geometry::lsq::check_jacobian(&problem, x, 1e-6)
        .map(|c| c.max_relative_error)
        .unwrap_or(f64::INFINITY)
}
