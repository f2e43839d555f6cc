//! # spotcal-spots
//!
//! Bright-spot detection for LED markers and laser spots, where every later measurement
//! begins: robust tiled background and noise, an automatic threshold (a multiple of the
//! noise above the background, or Otsu, or a user value), 8-connected components over
//! the whole frame in one pass, and per spot a sub-pixel centre (intensity-weighted
//! centroid; a blurred-disc model fit for high-SNR spots), sub-pixel contour points at
//! the half level, and a direct ellipse fit (Halir & Flusser 1998).
//!
//! ```no_run
//! use spotcal_spots::{Detector, DetectorConfig, Frame};
//! # fn main() -> Result<(), spotcal_spots::SpotsError> {
//! let bytes = std::fs::read("leds.png").map_err(|e| spotcal_spots::SpotsError::Decode { reason: e.to_string() })?;
//! let frame = Frame::decode(&bytes)?;
//! let spots = Detector::new(DetectorConfig::default().min_area(5))?.detect(&frame)?;
//! for s in &spots {
//!     println!("{:.3} {:.3} r = {:.2}", s.centre.x, s.centre.y, s.radius);
//! }
//! # Ok(()) }
//! ```
//!
//! The forward model of spot images the tests are made with is the separate crate
//! `spotcal-render`.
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
mod detector;
mod disc_fit;
mod error;
mod frame;
mod spot;

pub mod contour;
pub mod ellipse;

pub use background::Background;
pub use detector::{CentreChoice, Detector, DetectorConfig, LaserConfig, Polarity, Threshold};
pub use error::{Result, SpotsError};
pub use frame::{Frame, FrameView, Pixel};
pub use spot::{CentreMethod, Spot};
