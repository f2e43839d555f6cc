//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-planar`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanarError {
    /// Fewer LEDs than the step needs (4 to calibrate, 2 to measure).
    #[error("not enough LEDs: needed {needed}, got {got}")]
    NotEnoughLeds {
        /// Minimum number required.
        needed: usize,
        /// Number available.
        got: usize,
    },
    /// Two LEDs share an id.
    #[error("duplicate LED id {id:?}")]
    DuplicateId {
        /// The id.
        id: String,
    },
    /// An id that the layout does not have.
    #[error("unknown LED id {id:?}")]
    UnknownId {
        /// The id.
        id: String,
    },
    /// A value out of range (radius, coordinates, pose).
    #[error("invalid {name}: {reason}")]
    Invalid {
        /// What.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The geometry does not determine the answer.
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate.
        reason: String,
    },
    /// The detected spots could not be matched to the layout.
    #[error("not identified: {reason}")]
    Identification {
        /// Why.
        reason: String,
    },
    /// One of several calibration images failed (`view` indexes them, from 0).
    #[error("calibration image {view}: {source}")]
    InView {
        /// Which image.
        view: usize,
        /// What went wrong with it.
        source: Box<PlanarError>,
    },
    /// A calibration image's LEDs do not fit the map that all the images fit (its pose
    /// is wrong, or lens distortion that the map cannot absorb).
    #[error(
        "its LEDs lie {rms_px:.3} px (RMS per axis) from the map the images fit, \
         {ratio:.1}x their noise ({noise_px:.4} px): is its pose right? (lens distortion \
         that one map cannot absorb does this too: give the intrinsics or a model tolerance)"
    )]
    ViewMismatch {
        /// RMS residual per axis, px.
        rms_px: f64,
        /// The centres' noise per axis, px.
        noise_px: f64,
        /// `rms_px / noise_px`.
        ratio: f64,
    },
    /// An error from the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
}

/// Result alias for this crate.
pub type Result<T, E = PlanarError> = std::result::Result<T, E>;

impl From<spotcal_geometry::lsq::SolveError<PlanarError>> for PlanarError {
    fn from(e: spotcal_geometry::lsq::SolveError<PlanarError>) -> Self {
        e.into_error()
    }
}
