#![doc = include_str!("../README.md")]
//!
//! # Conventions
//!
//! - Pixels: x right (column), y down (row); the centre of the top-left pixel is (0, 0)
//!   (OpenCV's convention), so a pixel covers [x - 0.5, x + 0.5).
//! - Intensities in digital numbers (DN) of the input bit depth (8 or 16 bit): 16-bit
//!   data are never reduced to 8 bits.
//! - Noise figures are standard deviations per pixel, DN.
//! - Polarity: bright spots on a dark ground by default; dark discs on a bright ground
//!   (printed circle grids) are handled by inverting the values (`Polarity::Dark`).

mod background;
mod components;
mod crowded;
mod detector;
mod disc_fit;
mod error;
mod frame;
mod run_index;
mod spot;

pub mod contour;
pub mod ellipse;

pub use background::Background;
pub use detector::{
    CentreChoice, Detector, DetectorConfig, LaserConfig, MAX_THREADS, Polarity, Threshold,
};
pub use error::{Result, SpotsError};
pub use frame::{Frame, FrameView, Pixel};
pub use spot::{CentreMethod, Spot};
