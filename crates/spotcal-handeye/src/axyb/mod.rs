//! Simultaneous robot-world and hand-eye calibration, `AX = YB` (Dornaika & Horaud 1998).
//!
//! The model is eye-to-hand with the target carried by the hand:
//!
//! ```text
//! camera_from_target_i = camera_from_base * base_from_ee_i * ee_from_target
//! ```
//!
//! with `base_from_ee_i` from the robot and `camera_from_target_i` from the camera (e.g.
//! [`spotcal_geometry::pnp::solve_pnp`]). The two constant unknowns are
//! `camera_from_base` (Y) and `ee_from_target` (X). An eye-in-hand set fits the same form
//! by inverting the camera poses (see `tests/visp_handeye.rs`).
//!
//! | function | method | OpenCV |
//! |---|---|---|
//! | [`closed_form`] | Dornaika & Horaud, "Simultaneous robot-world and hand-eye calibration", IEEE T-RA 14(4), 1998: rotations as unit quaternions from the eigenvector of a quadratic form in both quaternions jointly, then the translations by linear least squares | none: `cv::calibrateRobotWorldHandEye` offers Shah's and Li's closed forms for the same model; `CALIB_HAND_EYE_HORAUD` of `cv::calibrateHandEye` is Horaud & Dornaika's 1995 AX=XB method |
//! | [`calibrate`] | the closed form, then Levenberg-Marquardt on per-pose residuals of both transforms (the paper's nonlinear alternative, here on SO(3) with local rotation increments) | none (OpenCV's robot-world methods are closed forms only) |
//! | [`refine_pixels`] | the same on the pixels with any model of where a target point appears ([`TargetProjection`], e.g. a circle's image centre) and a sigma per pixel | none |
//! | [`refine_reprojection`] | Levenberg-Marquardt on the pixel reprojection error of the target points in every image (maximum likelihood when the pixels are the noisy measurements and the robot is exact) | none |
//!
//! Rotation parameters are updated on the manifold: `R = R_0 exp([w]x)`, `w` a rotation
//! vector in the frame on the right of the transform (`base` for `camera_from_base`,
//! `target` for `ee_from_target`). Covariances and standard deviations are in those local
//! increments (rad), then the translations (mm).
//!
//! # Degenerate data
//! The rotations are determined only if the hand rotates, between poses, about at least
//! two non-parallel axes; the translations then follow. With the relative rotations
//! `w_j = log(R_ee0^T R_eej)` of the robot, the check is on the singular values of the
//! stacked `w_j`: the second must reach [`HandEyeConfig::min_rotation_spread`].

mod dornaika_horaud;
mod pixels;
mod refine;
mod reprojection;
#[cfg(test)]
mod tests;

pub use pixels::{
    PixelCalibration, PixelObservation, TargetProjection, predict_pixels, refine_pixels,
};
pub use reprojection::{
    ReprojectionCalibration, ReprojectionConfig, ReprojectionView, refine_reprojection,
};

use nalgebra::{Isometry3, SMatrix, Vector3};
use spotcal_geometry::rotation::rotation_vector_from_rotation;

use crate::HandEyeError;
use crate::checks::{check_rotation_spread, finite, validate};

/// Default length-per-radian weight when it cannot be derived from the data, mm/rad.
pub const DEFAULT_ROTATION_WEIGHT: f64 = 100.0;

/// Cap on the variance-component re-weighting steps of [`calibrate`] (3-6 are typical).
const MAX_VARIANCE_COMPONENT_STEPS: usize = 20;

/// One robot pose with the camera's measurement of the target at that pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEyePose {
    /// The robot's pose of its end effector (from the controller / kinematics).
    pub base_from_ee: Isometry3<f64>,
    /// The camera's pose of the target (e.g. from PnP).
    pub camera_from_target: Isometry3<f64>,
}

impl HandEyePose {
    /// A pose pair.
    pub fn new(base_from_ee: Isometry3<f64>, camera_from_target: Isometry3<f64>) -> Self {
        Self {
            base_from_ee,
            camera_from_target,
        }
    }
}

/// The two unknown transforms.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HandEyeTransforms {
    /// Y: the robot base in the camera frame.
    pub camera_from_base: Isometry3<f64>,
    /// X: the target on the end effector.
    pub ee_from_target: Isometry3<f64>,
}

impl HandEyeTransforms {
    /// From the two transforms.
    pub fn new(camera_from_base: Isometry3<f64>, ee_from_target: Isometry3<f64>) -> Self {
        Self {
            camera_from_base,
            ee_from_target,
        }
    }

    /// The predicted `camera_from_target` at a robot pose.
    pub fn camera_from_target(&self, base_from_ee: &Isometry3<f64>) -> Isometry3<f64> {
        self.camera_from_base * base_from_ee * self.ee_from_target
    }
}

/// Which frame the pose residual is expressed in, i.e. whose origin's displacement the
/// translation residual measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ResidualFrame {
    /// `E = measured^-1 * predicted` (`target_from_target`): the rotation residual is
    /// `log(R_m^T R_p)` and the translation residual `R_m^T (t_p - t_m)`, where the
    /// predicted target origin lies in the measured target frame. The default, and the
    /// right choice when `camera_from_target` is measured directly (PnP of the target),
    /// because the target origin's position is what such a measurement gets right and
    /// its error is not coupled to the rotation error by a lever arm.
    #[default]
    Target,
    /// `E = predicted * measured^-1` (`camera_from_camera`): rotation `log(R_p R_m^T)`,
    /// translation `t_p - R_p R_m^T t_m`, the displacement of the camera origin seen
    /// through the two poses. Use when `camera_from_target` is the *inverse* of a
    /// measured pose, e.g. eye-in-hand data written in this form (where the model's
    /// "camera" is the calibration object): then this is the measured object origin's
    /// error. The two choices have the same noise-free solution.
    Camera,
}

/// The misfit of one pose in the chosen [`ResidualFrame`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PoseResidual {
    /// Rotation vector of the error transform, rad.
    pub rotation_rad: Vector3<f64>,
    /// Translation of the error transform, mm.
    pub translation: Vector3<f64>,
}

/// RMS over poses of the residual norms.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ResidualRms {
    /// RMS rotation residual angle, rad.
    pub rotation_rad: f64,
    /// RMS translation residual distance, mm.
    pub translation: f64,
}

/// Standard deviations of one transform.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TransformStd {
    /// Of the local rotation increment (see the module docs), rad.
    pub rotation_rad: Vector3<f64>,
    /// Of the translation, mm.
    pub translation: Vector3<f64>,
}

/// Standard deviations of both transforms, `sqrt(diag(covariance))`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HandEyeStd {
    /// Of `camera_from_base`.
    pub camera_from_base: TransformStd,
    /// Of `ee_from_target`.
    pub ee_from_target: TransformStd,
}

impl HandEyeStd {
    pub(crate) fn from_covariance(c: &SMatrix<f64, 12, 12>) -> Self {
        let s = |k: usize| c[(k, k)].max(0.0).sqrt();
        let v = |k: usize| Vector3::new(s(k), s(k + 1), s(k + 2));
        Self {
            camera_from_base: TransformStd {
                rotation_rad: v(0),
                translation: v(3),
            },
            ee_from_target: TransformStd {
                rotation_rad: v(6),
                translation: v(9),
            },
        }
    }
}

/// Options of [`calibrate`] and [`closed_form`]. Build by value:
/// `HandEyeConfig::default().rotation_weight(200.0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HandEyeConfig {
    /// Length per radian (mm/rad) multiplying the rotation residuals in the refinement,
    /// i.e. the assumed ratio `sigma_translation / sigma_rotation` of the pose errors.
    ///
    /// Default `None`: estimated from the data. It starts as the closed form's RMS
    /// translation residual over its RMS rotation residual, then is re-estimated after
    /// each refinement by variance-component estimation (Förstner's redundancy form:
    /// `sigma_k^2 = SS_k / r_k` per residual group, `r_k` the group's share of the
    /// `6n - 12` degrees of freedom) until it changes by less than 0.1 %. The plain RMS
    /// ratio is biased (the closed form's rotation errors leak into its translation
    /// residuals), which would make the reported covariance wrong. Noise-free data
    /// (residuals below `1e-10`) fall back to [`DEFAULT_ROTATION_WEIGHT`], 100 mm/rad,
    /// where the weight does not matter.
    pub rotation_weight: Option<f64>,
    /// Maximum Levenberg-Marquardt iterations. Default 100.
    pub max_iterations: usize,
    /// Smallest accepted second singular value of the stacked relative robot rotation
    /// vectors, rad (see the module docs). Default 0.01 rad (about 0.6 degrees); useful
    /// data rotate by tens of degrees about several axes.
    pub min_rotation_spread: f64,
    /// Frame of the pose residuals. Default [`ResidualFrame::Target`].
    pub residual_frame: ResidualFrame,
}

impl Default for HandEyeConfig {
    fn default() -> Self {
        Self {
            rotation_weight: None,
            max_iterations: 100,
            min_rotation_spread: 0.01,
            residual_frame: ResidualFrame::Target,
        }
    }
}

impl HandEyeConfig {
    /// Use a fixed length-per-radian weight, mm/rad.
    pub fn rotation_weight(mut self, mm_per_rad: f64) -> Self {
        self.rotation_weight = Some(mm_per_rad);
        self
    }
    /// Set the maximum number of iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Set the degeneracy threshold on the rotation spread, rad.
    pub fn min_rotation_spread(mut self, rad: f64) -> Self {
        self.min_rotation_spread = rad;
        self
    }
    /// Set the frame of the pose residuals.
    pub fn residual_frame(mut self, frame: ResidualFrame) -> Self {
        self.residual_frame = frame;
        self
    }
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct HandEyeCalibration {
    /// Y, refined.
    pub camera_from_base: Isometry3<f64>,
    /// X, refined.
    pub ee_from_target: Isometry3<f64>,
    /// The Dornaika-Horaud closed form the refinement started from.
    pub closed_form: HandEyeTransforms,
    /// Per pose, at the refined transforms.
    pub residuals: Vec<PoseResidual>,
    /// RMS of [`Self::residuals`].
    pub rms: ResidualRms,
    /// Standard deviations from [`Self::covariance`].
    pub std: HandEyeStd,
    /// First-order covariance `s^2 (J^T J)^-1`, 12x12, in the order
    /// (rotation, translation) of `camera_from_base`, then of `ee_from_target`;
    /// `s^2 = SS / (6n - 12)` of the weighted residuals.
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

impl HandEyeCalibration {
    /// The refined transforms.
    pub fn transforms(&self) -> HandEyeTransforms {
        HandEyeTransforms::new(self.camera_from_base, self.ee_from_target)
    }
}

/// The Dornaika-Horaud closed form alone (rotations from quaternions, then translations).
///
/// # Errors
/// [`HandEyeError::NotEnoughPoints`] for fewer than 3 poses, [`HandEyeError::NonFinite`],
/// and [`HandEyeError::Degenerate`] when the robot's rotations do not span two axes (the
/// reason says what to add) or the linear systems are singular.
pub fn closed_form(
    poses: &[HandEyePose],
    config: &HandEyeConfig,
) -> Result<HandEyeTransforms, HandEyeError> {
    validate(poses)?;
    check_rotation_spread(poses.iter().map(|p| &p.base_from_ee), config)?;
    dornaika_horaud::dornaika_horaud(poses)
}

/// Closed form, then Levenberg-Marquardt on the pose residuals (see the module docs).
///
/// Each pose contributes six residuals: the rotation residual (rad) times the
/// length-per-radian weight ([`HandEyeConfig::rotation_weight`]) and the translation
/// residual (mm) of [`PoseResidual`], in [`HandEyeConfig::residual_frame`].
///
/// # Errors
/// As [`closed_form`]; also [`HandEyeError::Degenerate`] when the refined normal equations
/// are singular, and [`HandEyeError::InvalidParameter`] for an invalid weight.
///
/// # Example
///
/// The [crate-level quick start](crate) recovers both transforms from eight poses.
pub fn calibrate(
    poses: &[HandEyePose],
    config: &HandEyeConfig,
) -> Result<HandEyeCalibration, HandEyeError> {
    check_rotation_weight(config)?;
    let initial = closed_form(poses, config)?;
    refine_checked(poses, initial, config)
}

fn check_rotation_weight(config: &HandEyeConfig) -> Result<(), HandEyeError> {
    match config.rotation_weight {
        Some(w) if !(w.is_finite() && w > 0.0) => Err(HandEyeError::InvalidParameter {
            name: "rotation_weight",
            reason: format!("must be finite and positive, got {w}"),
        }),
        _ => Ok(()),
    }
}

/// Levenberg-Marquardt on the pose residuals from `initial` (what [`calibrate`] does
/// after the closed form); [`HandEyeCalibration::closed_form`] holds `initial`.
///
/// # Errors
/// As [`calibrate`].
pub fn refine(
    poses: &[HandEyePose],
    initial: &HandEyeTransforms,
    config: &HandEyeConfig,
) -> Result<HandEyeCalibration, HandEyeError> {
    check_rotation_weight(config)?;
    validate(poses)?;
    check_rotation_spread(poses.iter().map(|p| &p.base_from_ee), config)?;
    if !finite(&initial.camera_from_base) || !finite(&initial.ee_from_target) {
        return Err(HandEyeError::NonFinite {
            what: "initial transforms",
            index: 0,
        });
    }
    refine_checked(poses, *initial, config)
}

/// [`refine`] on inputs that passed its checks (the closed form's are the same).
pub(crate) fn refine_checked(
    poses: &[HandEyePose],
    initial: HandEyeTransforms,
    config: &HandEyeConfig,
) -> Result<HandEyeCalibration, HandEyeError> {
    let frame = config.residual_frame;
    let mut weight = match config.rotation_weight {
        Some(w) => w,
        None => data_weight(&pose_residuals(poses, &initial, frame)),
    };
    let mut refined = refine::refine_poses(poses, &initial, weight, frame, config.max_iterations)?;
    let mut iterations = refined.iterations;
    if config.rotation_weight.is_none() {
        for _ in 0..MAX_VARIANCE_COMPONENT_STEPS {
            let Some(w) =
                refine::variance_component_weight(poses, &refined.transforms, weight, frame)
            else {
                break;
            };
            let settled = (w / weight - 1.0).abs() < 1e-3;
            weight = w;
            refined = refine::refine_poses(
                poses,
                &refined.transforms,
                weight,
                frame,
                config.max_iterations,
            )?;
            iterations += refined.iterations;
            if settled {
                break;
            }
        }
    }
    let residuals = pose_residuals(poses, &refined.transforms, frame);
    let rms = rms(&residuals);
    Ok(HandEyeCalibration {
        camera_from_base: refined.transforms.camera_from_base,
        ee_from_target: refined.transforms.ee_from_target,
        closed_form: initial,
        residuals,
        rms,
        std: HandEyeStd::from_covariance(&refined.covariance),
        covariance: refined.covariance,
        rotation_weight: weight,
        iterations,
        converged: refined.converged,
        warnings: crate::checks::motion_warnings(poses),
    })
}

/// Closed form, then Levenberg-Marquardt on the pose residuals in the target frame, each
/// pose's whitened by its own covariance: the maximum-likelihood estimate for Gaussian
/// pose errors of known covariance (from PnP, e.g. `spotcal_camera::fit_pose`). No
/// length-per-radian weight is needed or estimated ([`HandEyeCalibration::rotation_weight`]
/// holds the poses' mean translation-to-rotation sigma ratio, for information).
///
/// `pose_covariances[i]` (6 x 6) is that of `poses[i].camera_from_target` in right
/// increments `camera_from_target * (exp(w), v)`: the rotation vector `w` (rad), then the
/// translation `v` (mm), both in the target frame. [`HandEyeConfig::residual_frame`] and
/// [`HandEyeConfig::rotation_weight`] are not used. The covariance is `(J^T J)^-1` of the
/// whitened problem, times the variance factor `SS / (6n - 12)` when that is above 1 (the
/// poses scatter more than their covariances say).
///
/// # Errors
/// As [`calibrate`]; [`HandEyeError::LengthMismatch`] when there is not one covariance
/// per pose and [`HandEyeError::InvalidParameter`] for one that is not symmetric positive
/// definite.
pub fn calibrate_weighted(
    poses: &[HandEyePose],
    pose_covariances: &[nalgebra::Matrix6<f64>],
    config: &HandEyeConfig,
) -> Result<HandEyeCalibration, HandEyeError> {
    let whiten = whitening(poses.len(), pose_covariances)?;
    let initial = closed_form(poses, config)?;
    weighted_checked(poses, &whiten, pose_covariances, initial, config)
}

/// The whitening factors `U` (`U^T U = C^-1`) of the poses' covariances.
pub(crate) fn whitening(
    n: usize,
    covariances: &[nalgebra::Matrix6<f64>],
) -> Result<Vec<nalgebra::Matrix6<f64>>, HandEyeError> {
    if covariances.len() != n {
        return Err(HandEyeError::LengthMismatch {
            what: "poses and pose covariances",
            left: n,
            right: covariances.len(),
        });
    }
    covariances
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let bad = |why: &str| HandEyeError::InvalidParameter {
                name: "pose_covariances",
                reason: format!("pose {i}: {why}"),
            };
            if c.iter().any(|v| !v.is_finite()) {
                return Err(bad("not finite"));
            }
            if (c - c.transpose()).amax() > 1e-9 * c.amax() {
                return Err(bad("not symmetric"));
            }
            let info = c
                .cholesky()
                .ok_or_else(|| bad("not positive definite"))?
                .inverse();
            let l = info
                .cholesky()
                .ok_or_else(|| bad("not positive definite"))?
                .l();
            Ok(l.transpose())
        })
        .collect()
}

/// [`calibrate_weighted`] after its checks.
pub(crate) fn weighted_checked(
    poses: &[HandEyePose],
    whiten: &[nalgebra::Matrix6<f64>],
    covariances: &[nalgebra::Matrix6<f64>],
    initial: HandEyeTransforms,
    config: &HandEyeConfig,
) -> Result<HandEyeCalibration, HandEyeError> {
    let (refined, _) = refine::refine_whitened(poses, whiten, &initial, config.max_iterations)?;
    let residuals = pose_residuals(poses, &refined.transforms, ResidualFrame::Target);
    let (mut var_t, mut var_r) = (0.0, 0.0);
    for c in covariances {
        var_r += c[(0, 0)] + c[(1, 1)] + c[(2, 2)];
        var_t += c[(3, 3)] + c[(4, 4)] + c[(5, 5)];
    }
    let ratio = (var_t / var_r).sqrt();
    Ok(HandEyeCalibration {
        camera_from_base: refined.transforms.camera_from_base,
        ee_from_target: refined.transforms.ee_from_target,
        closed_form: initial,
        rms: rms(&residuals),
        residuals,
        std: HandEyeStd::from_covariance(&refined.covariance),
        covariance: refined.covariance,
        rotation_weight: if ratio.is_finite() {
            ratio
        } else {
            DEFAULT_ROTATION_WEIGHT
        },
        iterations: refined.iterations,
        converged: refined.converged,
        warnings: crate::checks::motion_warnings(poses),
    })
}

/// The residual of every pose under the given transforms (see [`ResidualFrame`]).
pub fn pose_residuals(
    poses: &[HandEyePose],
    transforms: &HandEyeTransforms,
    frame: ResidualFrame,
) -> Vec<PoseResidual> {
    poses
        .iter()
        .map(|p| {
            let predicted = transforms.camera_from_target(&p.base_from_ee);
            let e = match frame {
                ResidualFrame::Target => p.camera_from_target.inverse() * predicted,
                ResidualFrame::Camera => predicted * p.camera_from_target.inverse(),
            };
            PoseResidual {
                rotation_rad: rotation_vector_from_rotation(&e.rotation.to_rotation_matrix()),
                translation: e.translation.vector,
            }
        })
        .collect()
}

/// RMS of residual norms.
pub fn rms(residuals: &[PoseResidual]) -> ResidualRms {
    let n = residuals.len().max(1) as f64;
    let (mut r, mut t) = (0.0, 0.0);
    for e in residuals {
        r += e.rotation_rad.norm_squared();
        t += e.translation.norm_squared();
    }
    ResidualRms {
        rotation_rad: (r / n).sqrt(),
        translation: (t / n).sqrt(),
    }
}

/// RMS translation over RMS rotation residual, or the default for noise-free data.
fn data_weight(residuals: &[PoseResidual]) -> f64 {
    let r = rms(residuals);
    if r.rotation_rad > 1e-10 && r.translation > 1e-10 {
        r.translation / r.rotation_rad
    } else {
        DEFAULT_ROTATION_WEIGHT
    }
}
