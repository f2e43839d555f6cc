//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-kinematics`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// Fewer data than needed.
    #[error("not enough measurements: needed {needed}, got {got}")]
    NotEnoughPoints {
        /// Minimum number required.
        needed: usize,
        /// Number supplied.
        got: usize,
    },
    /// An invalid geometry (zero direction, non-finite value, degenerate triangle, zero
    /// scale).
    #[error("invalid geometry: leg {}: {reason}", leg + 1)]
    InvalidGeometry {
        /// The leg, 0-based (messages count legs from 1, as the parameter names do).
        leg: usize,
        /// What is wrong.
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
    /// The pose is at an inverse-kinematic singularity: a rail parallel to its fixed
    /// edge.
    #[error(
        "leg {leg}: the rail is parallel to its fixed edge (|sin| = {sine:.2e}); no unique joint value"
    )]
    Singular {
        /// The leg (0-based).
        leg: usize,
        /// Sine of the angle between rail and edge.
        sine: f64,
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
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}

/// `Result` with [`KinematicsError`].
pub type Result<T> = std::result::Result<T, KinematicsError>;

impl From<spotcal_geometry::lsq::SolveError<KinematicsError>> for KinematicsError {
    fn from(e: spotcal_geometry::lsq::SolveError<KinematicsError>) -> Self {
        e.into_error()
    }
}
