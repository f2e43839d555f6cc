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
    /// A value beyond the physically sensible magnitudes of [`crate::limits`] (checked
    /// where the value enters, so that the kinematics never overflow).
    #[error("{field} = {value:e} is out of range: {range}")]
    OutOfRange {
        /// The offending value's name (`legs[0].offset`, `a`, `readings[2]`, ...).
        field: String,
        /// The value.
        value: f64,
        /// The accepted range, in words (`|offset| <= 1e5 mm`).
        range: String,
    },
    /// A direct-kinematic solution that does not satisfy the loop equations it was
    /// solved from (a numerical breakdown): refused rather than returned.
    #[error(
        "direct kinematics lost accuracy: a solution misses its rail by {residual:.3e} mm \
         (tolerance {tolerance:.3e} mm)"
    )]
    InaccurateSolution {
        /// The largest distance of a nut point from its rail, mm.
        residual: f64,
        /// The tolerance it exceeded, mm.
        tolerance: f64,
    },
    /// Calibration data that repeat too few poses: a repeated pose adds no equation
    /// (its readings differ by noise at most), so the data hold less than their count.
    #[error(
        "the {measurements} measurements hold {distinct} distinct {}: each pose gives 3 \
         equations and repeats add none, so at most {} parameters could be identified; \
         at least {needed} distinct poses are needed",
        if *.distinct == 1 { "pose" } else { "poses" },
        3 * .distinct
    )]
    TooFewDistinctPoses {
        /// Number of measurements given.
        measurements: usize,
        /// Number of distinct poses among them.
        distinct: usize,
        /// Number of distinct poses needed.
        needed: usize,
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
