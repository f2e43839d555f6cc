#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`axyb`]: robot-world-hand-eye calibration `AX = YB` (Dornaika & Horaud 1998):
//!   closed form, refinement on the pose residuals with variance-component weighting and
//!   covariance, maximum-likelihood refinement on the reprojection errors. Its items are
//!   re-exported at the crate root.
//! - [`axxb`]: hand-eye calibration `AX = XB`, eye-in-hand (Park & Martin 1994 closed form,
//!   then refinement on the absolute pose residuals with covariance).
//!
//! # Conventions
//!
//! - **Frames**: `a_from_b` maps coordinates in frame b to frame a, `p_a = R p_b + t`;
//!   `base` (robot), `ee` (end effector), `camera`, `target` (calibration object).
//!   Robot poses are `base_from_ee`, camera measurements `camera_from_target`.
//! - **Units**: mm and radians; covariances in local rotation increments (rad, the
//!   rotation vector on the right of the transform) and translations (mm).
//! - **Residuals** are measured minus predicted, in the frame named by [`ResidualFrame`].

mod checks;

pub use checks::{FEW_POSES, WEAK_ROTATION_SPREAD, motion_warnings};
mod error;
#[cfg(test)]
mod test_support;

pub mod axxb;
pub mod axyb;

pub use axyb::{
    DEFAULT_ROTATION_WEIGHT, HandEyeCalibration, HandEyeConfig, HandEyePose, HandEyeStd,
    HandEyeTransforms, PoseResidual, ReprojectionCalibration, ReprojectionConfig, ReprojectionView,
    ResidualFrame, ResidualRms, TransformStd, calibrate, calibrate_weighted, closed_form,
    pose_residuals, refine_reprojection, rms,
};
pub use error::{HandEyeError, Result};

/// `nalgebra`, re-exported so users name the same types.
pub use nalgebra;
