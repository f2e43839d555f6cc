//! # spotcal-laser
//!
//! Laser eye-to-hand-workspace calibration (Hu & Chang 2012): the 8-step closed form,
//! Levenberg-Marquardt over all 13 parameters, and the Dornaika-Horaud (1998) AX=YB
//! baseline.
//!
//! - [`handeye`]: simultaneous robot-world / hand-eye calibration `camera_from_target_i =
//!   camera_from_base * base_from_ee_i * ee_from_target` (Dornaika & Horaud 1998): the
//!   quaternion closed form, Levenberg-Marquardt on pose residuals, and the
//!   maximum-likelihood refinement on the target points' reprojection error.
//!
//! **Status:** the Hu & Chang laser calibration is tracked in issue 5; [`handeye`] is its
//! AX=YB baseline.
//!
//! # Conventions
//!
//! - Frames: base (robot), ee (end effector), camera; `base_from_camera` maps camera
//!   coordinates to base coordinates.
//! - Units: mm and radians; ZYX Euler `R = Rz(theta) Ry(phi) Rx(psi)` in human-facing text.

pub mod handeye;

use thiserror::Error;

/// Errors of `spotcal-laser`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LaserError {
    /// Fewer data than needed.
    #[error("not enough points: needed {needed}, got {got}")]
    NotEnoughPoints {
        /// Minimum number required.
        needed: usize,
        /// Number supplied.
        got: usize,
    },
    /// The data do not determine the answer.
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate.
        reason: String,
    },
    /// A NaN or infinite value in the input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the offending element.
        index: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("length mismatch: {what} ({left} vs {right})")]
    LengthMismatch {
        /// Which inputs.
        what: &'static str,
        /// Length of the first.
        left: usize,
        /// Length of the second.
        right: usize,
    },
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}
