//! The JSON commands of the contract (`cli-contract.md`) as library functions: typed
//! inputs in, the command's JSON out. The `spotcal` binary reads the files, calls one of
//! these and prints; the Python bindings (`spotcal-py`) call the same functions, so a
//! result's `to_dict()` is the command's JSON to the bit.
//!
//! Each function names its inputs in its errors by the `context` it is given (the CLI
//! passes file paths, Python the argument's name).

mod camera;
mod detect;
mod handeye;
mod homography;
mod laser;
mod pdtpm;
mod planar;

pub use camera::{CameraOptions, camera_calibrate};
pub use detect::{detect_image_json, parse_threshold};
pub use handeye::{HandEyeOptions, handeye_images, handeye_plan, handeye_poses};
pub use homography::{HomographyMethod, HomographyOptions, HomographyRefine, homography};
pub use laser::{LaserOptions, laser_calibrate};
pub use pdtpm::{PdtpmOptions, pdtpm_calibrate, pdtpm_dk, pdtpm_ik};
pub use planar::{PlanarOptions, planar_calibrate, planar_measure};

use thiserror::Error;

/// Why a command failed: the contract's two exit statuses.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum CommandError {
    /// Bad input (exit 2): a malformed value, too few or degenerate data.
    #[error("{message}")]
    Input {
        /// One line naming the input and what is wrong.
        message: String,
    },
    /// A computation that failed for another reason (exit 1), e.g. no convergence.
    #[error("{message}")]
    Compute {
        /// One line saying what failed.
        message: String,
    },
}

impl CommandError {
    /// Bad input.
    pub fn input(message: impl Into<String>) -> Self {
        Self::Input {
            message: message.into(),
        }
    }
    /// A failed computation.
    pub fn compute(message: impl Into<String>) -> Self {
        Self::Compute {
            message: message.into(),
        }
    }
}

impl From<crate::io::IoError> for CommandError {
    fn from(e: crate::io::IoError) -> Self {
        use crate::io::IoError;
        match e {
            IoError::NonFiniteOutput { .. } | IoError::Plot { .. } => Self::compute(e.to_string()),
            _ => Self::input(e.to_string()),
        }
    }
}

/// A geometry error: non-convergence is a failed computation, the rest bad input.
pub(crate) fn geometry_failure(context: &str, e: spotcal_geometry::GeometryError) -> CommandError {
    use spotcal_geometry::GeometryError as G;
    match e {
        G::DidNotConverge { .. } => CommandError::compute(format!("{context}: {e}")),
        _ => CommandError::input(format!("{context}: {e}")),
    }
}
