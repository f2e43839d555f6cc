//! # spotcal-laser
//!
//! Laser eye-to-hand-workspace calibration (Hu & Chang 2012): the 8-step closed form,
//! Levenberg-Marquardt over all 13 parameters, and the Dornaika-Horaud (1998) AX=YB
//! baseline.
//!
//! **Status:** skeleton. The implementation is tracked in issue 5; until then this crate
//! only fixes its place in the workspace, its conventions and its error type.
//!
//! # Conventions
//!
//! - Frames: base (robot), ee (end effector), camera; `base_from_camera` maps camera
//!   coordinates to base coordinates.
//! - Units: mm and radians; ZYX Euler `R = Rz(theta) Ry(phi) Rx(psi)` in human-facing text.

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
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}
