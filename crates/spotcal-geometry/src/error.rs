//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-geometry`.
///
/// Degenerate geometry is reported, never answered with garbage: too few, duplicated,
/// collinear or non-finite points, parallel lines, singular matrices and solvers that
/// did not converge each have their own variant with the facts a caller needs.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// Fewer data than the estimator needs.
    #[error("not enough points: needed {needed}, got {got}")]
    NotEnoughPoints {
        /// Minimum number required.
        needed: usize,
        /// Number supplied.
        got: usize,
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
    /// A NaN or infinite value in the input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the offending element.
        index: usize,
    },
    /// The configuration does not determine the answer (collinear points, coincident
    /// points, parallel lines, ...).
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate, in words a user can act on.
        reason: String,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// An iterative method stopped before meeting its tolerance.
    #[error("{what} did not converge after {iterations} iterations (last step {last_step:e})")]
    DidNotConverge {
        /// Which method.
        what: &'static str,
        /// Iterations spent.
        iterations: usize,
        /// Size of the last update (method-specific units).
        last_step: f64,
    },
    /// A point lies behind the camera or on its principal plane and cannot be projected.
    #[error("point behind the camera (z = {z})")]
    BehindCamera {
        /// Depth of the point in the camera frame.
        z: f64,
    },
}

/// Result alias for this crate.
pub type Result<T, E = GeometryError> = std::result::Result<T, E>;

/// Check that every coordinate of every point is finite.
pub(crate) fn check_finite<const D: usize>(
    what: &'static str,
    points: &[nalgebra::Point<f64, D>],
) -> Result<()> {
    match points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        Some(index) => Err(GeometryError::NonFinite { what, index }),
        None => Ok(()),
    }
}
