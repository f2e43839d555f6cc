//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-handeye`.
///
/// Insufficient or degenerate data is reported with what to add, never answered with a
/// guess: too few poses, robot rotations about a single axis, singular systems.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum HandEyeError {
    /// Fewer data than needed.
    #[error("not enough points: needed {needed}, got {got}")]
    NotEnoughPoints {
        /// Minimum number required.
        needed: usize,
        /// Number supplied.
        got: usize,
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
    /// An option is out of its valid range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// The data do not determine the answer.
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate, in words a user can act on.
        reason: String,
    },
    /// An error from the geometry layer (camera projection, least squares).
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}

/// `Result` with [`HandEyeError`].
pub type Result<T, E = HandEyeError> = std::result::Result<T, E>;

impl From<spotcal_geometry::lsq::SolveError<HandEyeError>> for HandEyeError {
    fn from(e: spotcal_geometry::lsq::SolveError<HandEyeError>) -> Self {
        e.into_error()
    }
}
