//! # spotcal-spots
//!
//! Bright-spot detection for LED markers and laser spots: robust background and noise,
//! automatic threshold, 8-connected components, sub-pixel centres, sub-pixel contour
//! points and direct ellipse fits.
//!
//! **Status:** skeleton. The implementation is tracked in issue 3; until then this crate
//! only fixes its place in the workspace, its conventions and its error type.
//!
//! # Conventions
//!
//! - Pixels: x right, y down, the centre of the top-left pixel is (0, 0) (OpenCV).
//! - Intensities in digital numbers (DN) of the input bit depth (8 or 16 bit).

use thiserror::Error;

/// Errors of `spotcal-spots`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SpotsError {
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
