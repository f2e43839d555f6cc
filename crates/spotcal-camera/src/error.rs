//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-camera`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CameraError {
    /// Fewer views than the model needs.
    #[error("not enough views: needed {needed}, got {got}")]
    NotEnoughViews {
        /// Minimum number of usable views.
        needed: usize,
        /// Usable views given.
        got: usize,
    },
    /// A value out of range (target geometry, a view's points).
    #[error("invalid {name}: {reason}")]
    Invalid {
        /// What.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The views do not determine the camera.
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate.
        reason: String,
    },
    /// One view failed (`view` indexes the views given, from 0).
    #[error("view {view}: {source}")]
    InView {
        /// Which view.
        view: usize,
        /// What went wrong with it.
        source: Box<CameraError>,
    },
    /// From the geometry layer.
    #[error(transparent)]
    Geometry(#[from] spotcal_geometry::GeometryError),
    /// From the identification of the target.
    #[error(transparent)]
    Planar(#[from] spotcal_planar::PlanarError),
}

/// Result alias for this crate.
pub type Result<T, E = CameraError> = std::result::Result<T, E>;

impl From<spotcal_geometry::lsq::SolveError<CameraError>> for CameraError {
    fn from(e: spotcal_geometry::lsq::SolveError<CameraError>) -> Self {
        e.into_error()
    }
}
