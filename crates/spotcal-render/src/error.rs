//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `spotcal-render`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A scene parameter or function argument is out of its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// The plane-to-image homography is missing, non-finite or singular.
    #[error("invalid homography: {reason}")]
    InvalidHomography {
        /// What is wrong with it.
        reason: String,
    },
    /// The image of a plane disc crosses the horizon (the image of the plane's line at
    /// infinity), so it is not a bounded region of the image.
    #[error("the image of plane disc {index} crosses the horizon")]
    BeyondHorizon {
        /// Index of the disc in [`crate::SpotScene::plane_discs`].
        index: usize,
    },
    /// A pixel buffer does not have `width * height` values.
    #[error("pixel buffer has {got} values, expected {expected}")]
    LengthMismatch {
        /// `width * height`.
        expected: usize,
        /// Length of the buffer.
        got: usize,
    },
    /// A pixel value cannot be converted to the requested image type.
    #[error("pixel {index} has value {value}, which is {reason}")]
    InvalidPixel {
        /// Row-major index of the pixel.
        index: usize,
        /// Its value.
        value: f64,
        /// Why it cannot be converted.
        reason: &'static str,
    },
}

/// `Result` with [`RenderError`].
pub type Result<T, E = RenderError> = std::result::Result<T, E>;

pub(crate) fn invalid(name: &'static str, reason: impl ToString) -> RenderError {
    RenderError::InvalidParameter {
        name,
        reason: reason.to_string(),
    }
}
