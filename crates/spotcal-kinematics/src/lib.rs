//! # spotcal-kinematics
//!
//! Kinematics of the Planar Double Triangular Parallel Manipulator (three PRP legs):
//! inverse and direct kinematics (both assembly modes), singularities, workspace and
//! kinematic calibration (IK residuals and the implicit model).
//!
//! **Status:** skeleton. The implementation is tracked in issue 6; until then this crate
//! only fixes its place in the workspace, its conventions and its error type.
//!
//! # Conventions
//!
//! - Frames: FF (fixed), EE (moving triangle); pose (a, b, phi) is `ff_from_ee`.
//! - Units: mm and radians; motor readings in steps (25 um per step nominal).

use thiserror::Error;

/// Errors of `spotcal-kinematics`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KinematicsError {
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
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}
