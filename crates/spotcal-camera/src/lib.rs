#![doc = include_str!("../README.md")]
//!
//! # Conventions
//!
//! - The target's circles lie in its plane z = 0, mm; `camera_from_target` maps target
//!   coordinates to the camera frame (`p_c = R p_t + t`), z along the optical axis.
//! - Pixels: x right, y down, the centre of the top-left pixel at (0, 0).
//! - Intrinsics `[fx, 0, cx; 0, fy, cy; 0, 0, 1]` (zero skew); distortion Brown-Conrady in
//!   OpenCV's order (k1, k2, p1, p2, k3), on normalised coordinates.
//! - A detected circle centre is modelled as the centre of the circle's image (the conic),
//!   distorted: not as the image of the circle's centre.

mod bundle;
mod calibrate;
mod error;
mod model;
mod pose_only;
mod solver;
mod target;
mod target_pose;
mod zhang;

pub use calibrate::{
    CalibrationConfig, CameraCalibration, CrossValidation, MIN_VIEWS, MODEL_GAIN, ModelChoice,
    OUTLIER_FLOOR_PX, OUTLIER_SIGMAS, VIEW_OUTLIER_RATIO, ViewReport, calibrate, calibrate_points,
};
pub use error::{CameraError, Result};
pub use model::DistortionModel;
pub use target::{MAX_TARGET_POINTS, Target};
pub use target_pose::{TargetPose, TargetView, fit_pose, identify_view};
