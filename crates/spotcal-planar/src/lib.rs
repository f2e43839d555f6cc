//! # spotcal-planar
//!
//! Planar pose of the PDTPM end effector from an LED array (Neumayr, Zsombor-Murray &
//! O'Leary 2011): LED layout, identification, camera calibration at a known pose
//! (`ff_from_image`), pose (a, b, phi) by 2-D Procrustes.
//!
//! **Status:** skeleton. The implementation is tracked in issue 4; until then this crate
//! only fixes its place in the workspace, its conventions and its error type.
//!
//! # Conventions
//!
//! - Frames: FF (fixed frame of the robot), EE (end-effector frame), image (pixels).
//!   `ff_from_ee` is the pose (a, b, phi): `X_ff = R(phi) x_ee + (a, b)`.
//! - Units: mm and radians; pixels with the top-left pixel centre at (0, 0).

use thiserror::Error;

/// Errors of `spotcal-planar`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanarError {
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
