#![doc = include_str!("../README.md")]
//!
//! # Conventions
//!
//! - Frames: FF (fixed frame of the robot, mm), EE (end-effector frame, mm), image
//!   (pixels, x right, y down, top-left pixel centre at (0, 0)).
//! - A pose `(a, b, phi)` is `ff_from_ee`: `X_ff = R(phi) x_ee + (a, b)`, phi in (-pi, pi].
//! - `ff_from_image` maps homogeneous (undistorted) pixels to homogeneous FF coordinates.
//! - Units: mm and radians; standard deviations in the same units.

mod calibrate;
pub mod contour_refine;
mod error;
pub mod identify;
mod joint;
mod layout;
mod measure;
mod measure_joint;
mod pose;
pub mod stats;

pub use calibrate::{
    Calibration, CalibrationConfig, CalibrationMethod, CalibrationView, ViewReport, calibrate,
    calibrate_views,
};
pub use error::{PlanarError, Result};
pub use layout::{Led, LedLayout, Symmetry};
pub use measure::{PoseMeasurement, measure};
pub use measure_joint::{JointMeasurement, measure_joint};
pub use pose::{PoseFit, fit_pose};
pub use spotcal_geometry::planar_pose::{PlanarPose, wrap};

/// `nalgebra`, re-exported so users name the same types.
pub use spotcal_geometry::nalgebra;
