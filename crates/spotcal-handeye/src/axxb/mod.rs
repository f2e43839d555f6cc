//! Hand-eye calibration `AX = XB`, eye-in-hand: the camera rides on the hand and looks at
//! a target fixed in the world (the OpenCV `cv::calibrateHandEye`, easy_handeye and MoveIt
//! case).
//!
//! ```text
//! base_from_target = base_from_ee_i * ee_from_camera * camera_from_target_i
//! ```
//!
//! with `base_from_ee_i` from the robot and `camera_from_target_i` measured by the camera
//! (OpenCV's rvec/tvec, ViSP's `cMo`), as given, never inverted by the user. The unknowns
//! are `ee_from_camera` (X, the hand-eye transform) and `base_from_target` (the target in
//! the world).
//!
//! | function | method | OpenCV |
//! |---|---|---|
//! | [`closed_form`] | Park & Martin, "Robot sensor calibration: solving AX = XB on the Euclidean group", IEEE T-RA 10(5), 1994: rotation by the orthogonal Procrustes fit of the relative motions' rotation vectors (eq. 11), translation by linear least squares (eq. 13); then `base_from_target` by averaging | `cv::calibrateHandEye(..., CALIB_HAND_EYE_PARK)` |
//! | [`calibrate`] | the closed form, then Levenberg-Marquardt on the per-pose residuals of the absolute poses, `camera_from_target_i` measured against `ee_from_camera^-1 base_from_ee_i^-1 base_from_target`, with the length-per-radian weight by variance-component estimation and the 12x12 covariance | none: OpenCV's methods are closed forms on relative motions |
//!
//! The refinement works on absolute poses, not on the relative motions `A_ij`, `B_ij`:
//! each measured pose then enters once, so the residuals are independent and the
//! least-squares solution is the maximum-likelihood one for independent pose errors
//! (relative motions share poses, and their errors are correlated). It is the `AX = YB`
//! refinement of [`crate::axyb`] on the same data written as
//! `camera_from_target_i = camera_from_ee * ee_from_base_i * base_from_target`.
//!
//! Rotation increments are on the right of each transform (`camera` for
//! `ee_from_camera`, `target` for `base_from_target`); covariances and standard
//! deviations are in those increments (rad), then the translations (mm).
//!
//! # Degenerate data
//! As for `AX = YB`: the hand must rotate between poses about at least two non-parallel
//! axes ([`HandEyeConfig::min_rotation_spread`]).

mod park_martin;
#[cfg(test)]
mod tests;

use nalgebra::{Isometry3, Matrix3, SMatrix};
use spotcal_geometry::rotation::skew;

use crate::HandEyeError;
use crate::axyb::{
    self, HandEyeConfig, HandEyePose, HandEyeStd, HandEyeTransforms, PoseResidual, ResidualRms,
    TransformStd,
};
use crate::checks::{check_rotation_spread, validate};

/// The two unknown transforms of the eye-in-hand setup.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct EyeInHandTransforms {
    /// X: the camera on the end effector.
    pub ee_from_camera: Isometry3<f64>,
    /// The target in the robot base frame.
    pub base_from_target: Isometry3<f64>,
}

impl EyeInHandTransforms {
    /// From the two transforms.
    pub fn new(ee_from_camera: Isometry3<f64>, base_from_target: Isometry3<f64>) -> Self {
        Self {
            ee_from_camera,
            base_from_target,
        }
    }

    /// The predicted `camera_from_target` at a robot pose.
    pub fn camera_from_target(&self, base_from_ee: &Isometry3<f64>) -> Isometry3<f64> {
        self.ee_from_camera.inverse() * base_from_ee.inverse() * self.base_from_target
    }

    /// The same transforms in the `AX = YB` form on inverted robot poses:
    /// `camera_from_base` is `camera_from_ee`, `ee_from_target` is `base_from_target`.
    fn as_axyb(&self) -> HandEyeTransforms {
        HandEyeTransforms::new(self.ee_from_camera.inverse(), self.base_from_target)
    }
}

/// Standard deviations of both eye-in-hand transforms, `sqrt(diag(covariance))`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct EyeInHandStd {
    /// Of `ee_from_camera`.
    pub ee_from_camera: TransformStd,
    /// Of `base_from_target`.
    pub base_from_target: TransformStd,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EyeInHandCalibration {
    /// X, refined.
    pub ee_from_camera: Isometry3<f64>,
    /// The target in the base frame, refined.
    pub base_from_target: Isometry3<f64>,
    /// The Park-Martin closed form the refinement started from.
    pub closed_form: EyeInHandTransforms,
    /// Per pose, at the refined transforms, in [`HandEyeConfig::residual_frame`]
    /// (`Target`: `measured^-1 * predicted` of `camera_from_target`).
    pub residuals: Vec<PoseResidual>,
    /// RMS of [`Self::residuals`].
    pub rms: ResidualRms,
    /// Standard deviations from [`Self::covariance`].
    pub std: EyeInHandStd,
    /// First-order covariance, 12x12: (rotation, translation) of `ee_from_camera`, then
    /// of `base_from_target`; scaled by `s^2 = SS / (6n - 12)` of the weighted residuals.
    pub covariance: SMatrix<f64, 12, 12>,
    /// The length-per-radian weight used, mm/rad (see [`HandEyeConfig::rotation_weight`]).
    pub rotation_weight: f64,
    /// Levenberg-Marquardt iterations, summed over the re-weighting steps.
    pub iterations: usize,
    /// Whether a convergence test was met (in the last refinement).
    pub converged: bool,
    /// What is weak about the robot's motions and what to add (few poses, rotations
    /// nearly about one axis); the result holds, its std says how well.
    pub warnings: Vec<String>,
}

impl EyeInHandCalibration {
    /// The refined transforms.
    pub fn transforms(&self) -> EyeInHandTransforms {
        EyeInHandTransforms::new(self.ee_from_camera, self.base_from_target)
    }
}

/// The Park-Martin closed form alone.
///
/// # Errors
/// [`HandEyeError::NotEnoughPoints`] for fewer than 3 poses, [`HandEyeError::NonFinite`],
/// and [`HandEyeError::Degenerate`] when the robot's rotations do not span two axes (the
/// reason says what to add).
///
/// # Example
///
/// ```
/// use spotcal_handeye::axxb::closed_form;
/// use spotcal_handeye::nalgebra::{Isometry3, Vector3};
/// use spotcal_handeye::{HandEyeConfig, HandEyePose};
///
/// let ee_from_camera = Isometry3::new(Vector3::new(30.0, -10.0, 60.0), Vector3::new(0.1, 0.2, -1.4));
/// let base_from_target = Isometry3::new(Vector3::new(600.0, 50.0, -20.0), Vector3::new(0.0, 3.0, 0.1));
/// let poses: Vec<HandEyePose> = (0..6)
///     .map(|k| {
///         let k = k as f64;
///         let base_from_ee = Isometry3::new(
///             Vector3::new(400.0 + 30.0 * k.cos(), 20.0 * k, 300.0),
///             Vector3::new(0.4 * k.sin(), 2.8 + 0.3 * k.cos(), 0.2 * k),
///         );
///         let camera_from_target = (base_from_ee * ee_from_camera).inverse() * base_from_target;
///         HandEyePose::new(base_from_ee, camera_from_target)
///     })
///     .collect();
/// let x = closed_form(&poses, &HandEyeConfig::default())?;
/// assert!((x.ee_from_camera.translation.vector - ee_from_camera.translation.vector).norm() < 1e-6);
/// # Ok::<(), spotcal_handeye::HandEyeError>(())
/// ```
pub fn closed_form(
    poses: &[HandEyePose],
    config: &HandEyeConfig,
) -> Result<EyeInHandTransforms, HandEyeError> {
    validate(poses)?;
    check_rotation_spread(poses.iter().map(|p| &p.base_from_ee), config)?;
    park_martin::park_martin(poses)
}

/// Closed form, then Levenberg-Marquardt on the absolute pose residuals (see the module
/// docs), with the covariance of both transforms.
///
/// # Errors
/// As [`closed_form`]; also [`HandEyeError::Degenerate`] when the refined normal equations
/// are singular and [`HandEyeError::InvalidParameter`] for an invalid weight.
pub fn calibrate(
    poses: &[HandEyePose],
    config: &HandEyeConfig,
) -> Result<EyeInHandCalibration, HandEyeError> {
    let initial = closed_form(poses, config)?;
    // The closed form checked the poses; the inverted ones pass the same checks.
    let r = axyb::refine_checked(&inverted(poses), initial.as_axyb(), config)?;
    Ok(from_axyb(initial, r, poses))
}

/// The poses in the `AX = YB` form: `base_from_ee` inverted, the camera's as measured.
fn inverted(poses: &[HandEyePose]) -> Vec<HandEyePose> {
    poses
        .iter()
        .map(|p| HandEyePose::new(p.base_from_ee.inverse(), p.camera_from_target))
        .collect()
}

/// The eye-in-hand result from the `AX = YB` refinement on [`inverted`] poses.
fn from_axyb(
    initial: EyeInHandTransforms,
    r: axyb::HandEyeCalibration,
    poses: &[HandEyePose],
) -> EyeInHandCalibration {
    let camera_from_ee = r.camera_from_base;
    let covariance = from_axyb_covariance(&camera_from_ee, &r.covariance);
    let std = HandEyeStd::from_covariance(&covariance);
    EyeInHandCalibration {
        ee_from_camera: camera_from_ee.inverse(),
        base_from_target: r.ee_from_target,
        closed_form: initial,
        residuals: r.residuals,
        rms: r.rms,
        std: EyeInHandStd {
            ee_from_camera: std.camera_from_base,
            base_from_target: std.ee_from_target,
        },
        covariance,
        rotation_weight: r.rotation_weight,
        iterations: r.iterations,
        converged: r.converged,
        warnings: crate::checks::motion_warnings(poses),
    }
}

/// [`calibrate`] with each pose's residual whitened by its measured covariance (see
/// [`axyb::calibrate_weighted`]: the same covariance convention for
/// `camera_from_target`, which eye-in-hand uses as measured).
///
/// # Errors
/// As [`calibrate`] and [`axyb::calibrate_weighted`].
pub fn calibrate_weighted(
    poses: &[HandEyePose],
    pose_covariances: &[nalgebra::Matrix6<f64>],
    config: &HandEyeConfig,
) -> Result<EyeInHandCalibration, HandEyeError> {
    let whiten = axyb::whitening(poses.len(), pose_covariances)?;
    let initial = closed_form(poses, config)?;
    let r = axyb::weighted_checked(
        &inverted(poses),
        &whiten,
        pose_covariances,
        initial.as_axyb(),
        config,
    )?;
    Ok(from_axyb(initial, r, poses))
}

/// The result of [`refine_pixels`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EyeInHandPixelCalibration {
    /// The refined transforms.
    pub transforms: EyeInHandTransforms,
    /// Per observation (in the order given), detected minus predicted pixel, px.
    pub residuals_px: Vec<nalgebra::Vector2<f64>>,
    /// Per view, the RMS distance between detected and predicted pixels, px.
    pub view_rms_px: Vec<f64>,
    /// `sum((residual / sigma)^2) / (2m - 12)`.
    pub variance_factor: f64,
    /// Standard deviations from [`Self::covariance`].
    pub std: EyeInHandStd,
    /// First-order covariance, 12 x 12, ordered as [`EyeInHandCalibration::covariance`].
    pub covariance: SMatrix<f64, 12, 12>,
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
}

/// Maximum-likelihood refinement of both eye-in-hand transforms on the pixels of every
/// image ([`axyb::refine_pixels`] on `camera_from_target_i = ee_from_camera^-1
/// base_from_ee_i^-1 base_from_target`, the robot poses as given).
///
/// # Errors
/// As [`axyb::refine_pixels`].
pub fn refine_pixels(
    projection: &dyn axyb::TargetProjection,
    base_from_ee: &[Isometry3<f64>],
    observations: &[axyb::PixelObservation],
    initial: &EyeInHandTransforms,
    config: &HandEyeConfig,
) -> Result<EyeInHandPixelCalibration, HandEyeError> {
    let inverted: Vec<Isometry3<f64>> = base_from_ee.iter().map(|a| a.inverse()).collect();
    let r = axyb::refine_pixels(
        projection,
        &inverted,
        observations,
        &initial.as_axyb(),
        config,
    )?;
    let camera_from_ee = r.transforms.camera_from_base;
    let covariance = from_axyb_covariance(&camera_from_ee, &r.covariance);
    let std = HandEyeStd::from_covariance(&covariance);
    Ok(EyeInHandPixelCalibration {
        transforms: EyeInHandTransforms::new(camera_from_ee.inverse(), r.transforms.ee_from_target),
        residuals_px: r.residuals_px,
        view_rms_px: r.view_rms_px,
        variance_factor: r.variance_factor,
        std: EyeInHandStd {
            ee_from_camera: std.camera_from_base,
            base_from_target: std.ee_from_target,
        },
        covariance,
        iterations: r.iterations,
        converged: r.converged,
    })
}

/// The covariance [`refine_pixels`] would report for planned robot poses (see
/// [`axyb::predict_pixels`]), ordered as [`EyeInHandCalibration::covariance`].
///
/// # Errors
/// As [`axyb::predict_pixels`].
pub fn predict_pixels(
    projection: &dyn axyb::TargetProjection,
    base_from_ee: &[Isometry3<f64>],
    observations: &[axyb::PixelObservation],
    nominal: &EyeInHandTransforms,
    config: &HandEyeConfig,
) -> Result<SMatrix<f64, 12, 12>, HandEyeError> {
    let inverted: Vec<Isometry3<f64>> = base_from_ee.iter().map(|a| a.inverse()).collect();
    let nominal = nominal.as_axyb();
    let cov = axyb::predict_pixels(projection, &inverted, observations, &nominal, config)?;
    Ok(from_axyb_covariance(&nominal.camera_from_base, &cov))
}

/// The covariance of `(ee_from_camera, base_from_target)` from that of
/// `(camera_from_ee, base_from_target)`. With `camera_from_ee = (R, t)`,
/// `R = R_0 exp([w]x)`, the inverse `(R^T, -R^T t)` has the right increment `-R_0 w` and
/// the translation change `-[v]x w - R_0^T dt`, `v = R_0^T t_0` (first order).
fn from_axyb_covariance(
    camera_from_ee: &Isometry3<f64>,
    cov: &SMatrix<f64, 12, 12>,
) -> SMatrix<f64, 12, 12> {
    let r0: Matrix3<f64> = camera_from_ee.rotation.to_rotation_matrix().into_inner();
    let v = r0.transpose() * camera_from_ee.translation.vector;
    let mut j = SMatrix::<f64, 12, 12>::identity();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-r0));
    j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-skew(&v)));
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-r0.transpose()));
    j * cov * j.transpose()
}
