//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-spots`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SpotsError {
    /// The bytes are not an image in a supported format, or are truncated.
    #[error("cannot decode image: {reason}")]
    Decode {
        /// The decoder's message.
        reason: String,
    },
    /// The image is too small to analyse.
    #[error("image is {width}x{height}: at least {min}x{min} pixels are needed")]
    TooSmall {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Minimum side length.
        min: usize,
    },
    /// Pixel buffer length does not match width x height.
    #[error("pixel buffer has {got} values, expected {expected}")]
    BufferSize {
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A configuration value is out of range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// No spot was found where one is required (laser mode).
    #[error("no spot found: {reason}")]
    NoSpot {
        /// What was looked for.
        reason: String,
    },
}

/// Result alias for this crate.
pub type Result<T, E = SpotsError> = std::result::Result<T, E>;
