//! # spotcal-planar
//!
//! Planar pose of a planar parallel robot's end effector from one camera and an LED array
//! (Neumayr, Zsombor-Murray & O'Leary 2011): the LED layout, identification of detected
//! spots, camera calibration at a known pose (`ff_from_image`, by the Harker-O'Leary closed
//! form refined on the LEDs' contours, eqs. 17-21), and pose measurement `(a, b, phi)` by
//! 2-D Procrustes (eq. 22) with its covariance. No hand-eye calibration is needed: the
//! homography maps the image straight to the robot's fixed frame.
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
mod layout;
mod measure;
mod pose;
pub mod stats;

pub use calibrate::{Calibration, CalibrationConfig, CalibrationMethod, calibrate};
pub use error::{PlanarError, Result};
pub use layout::{Led, LedLayout, Symmetry};
pub use measure::{PoseMeasurement, measure};
pub use pose::{PoseFit, fit_pose};
pub use spotcal_geometry::planar_pose::{PlanarPose, wrap};
