//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-laser`.
///
/// Insufficient or degenerate data is reported with what to add, never answered with a
/// guess: too few samples or orientations, coplanar translations, translations that do
/// not move the spot, a beam that misses the plane.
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
    /// Fewer distinct robot orientations than the method needs.
    #[error(
        "not enough orientations: needed {needed}, got {got} (samples that share a rotation \
         to 1e-9 form one orientation; add poses with different hand rotations)"
    )]
    NotEnoughOrientations {
        /// Minimum number of orientation groups.
        needed: usize,
        /// Number found.
        got: usize,
    },
    /// One orientation group has too few translations.
    #[error(
        "orientation {orientation} has {got} samples, needs at least {needed} \
         (add translations at that orientation)"
    )]
    NotEnoughTranslations {
        /// Index of the orientation group (order of first appearance).
        orientation: usize,
        /// Minimum number of samples per orientation.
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
    /// The beam does not meet the plane in front of the camera for some pose.
    #[error("sample {index}: {reason}")]
    BeamMissesPlane {
        /// Index of the sample (or pose).
        index: usize,
        /// What happened (parallel to the plane, behind the beam origin, behind the camera).
        reason: &'static str,
    },
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}

/// `Result` with [`LaserError`].
pub type Result<T> = std::result::Result<T, LaserError>;

impl From<spotcal_geometry::lsq::SolveError<LaserError>> for LaserError {
    fn from(e: spotcal_geometry::lsq::SolveError<LaserError>) -> Self {
        e.into_error()
    }
}
