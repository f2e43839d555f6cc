#![doc = include_str!("../README.md")]
//!
//! The renderer produces the images the detector is tested on, and the expected images
//! that Cramér-Rao bounds are computed from, so the expected image is computed exactly
//! rather than approximately wherever that is possible.
//!
//! # Image-formation model
//!
//! For a [`SpotScene`] the expected value of pixel `(i, j)` is
//!
//! ```text
//! ideal(i, j) = background + sum_k amplitude_k * integral over spot k of K(i - x) K(j - y) dx dy
//! ```
//!
//! with `K(t) = Phi((t + 1/2) / sigma) - Phi((t - 1/2) / sigma)` the Gaussian PSF of
//! standard deviation [`SpotScene::blur_sigma`] integrated over a pixel's box. How the
//! integral is taken depends on the spot:
//!
//! 1. **Plane discs** ([`PlaneDisc`], a disc on a metric plane seen through the
//!    homography [`SpotScene::image_from_plane`]): the image is an ellipse, integrated
//!    row by row between its horizontal tangents with `v = mid + h sin(theta)` (which
//!    makes the integrand smooth), [`SpotScene::supersample`] rows per pixel of height;
//!    each row's chord is exact and its integral of `K` closed-form. Through a distorting
//!    [`SpotScene::lens`] the integral is taken over the ideal ellipse with the
//!    distortion's Jacobian, each chord by 4-point Gauss-Legendre on segments no
//!    longer than `sigma` or `16 / supersample` px. Both agree with the exact renderer of `spotcal-testkit` (a
//!    different method: the PSF by chord integrals in the ellipse's axes, the pixel by
//!    Gauss-Legendre) to 1e-5 DN or better of a 200 DN disc (PSF 0.5-1.6 px, tilt
//!    5-45 degrees, with and without an undistorting lens), and the detector's centres on either renderer's images agree to
//!    1e-4 px. Light from parts of a disc off the sensor is included.
//! 2. **Image discs** ([`Disc`], a circle in pixel coordinates): the covered fraction of
//!    each pixel is computed analytically (area of a circle intersected with a
//!    rectangle, closed form with `asin`), exact to a few ulps and a continuously
//!    differentiable function of the centre and the radius, so central differences of
//!    [`render_ideal`] with steps of about `1e-4` px are accurate (within ~`1e-3` px of
//!    a tangency of the circle to a pixel edge the finite-difference error grows like
//!    the square root of the step). The coverage image is then blurred by a separable
//!    discrete kernel whose taps are `K` at whole-pixel offsets (half-width
//!    `ceil(4 sigma)`, normalised to sum to 1; the border zero-padded, so only the part
//!    of the disc on the sensor is blurred). That is `K` applied to the disc averaged
//!    over whole pixels: one more pixel box than the model above (variance `1/12` px^2
//!    more blur), which keeps a circle's centre but not its profile; it is kept because
//!    the spot-level tests and Cramér-Rao bounds are defined on it. `blur_sigma = 0`
//!    disables the blur.
//! 3. **Background.** A constant [`SpotScene::background`] (DN) is added to every pixel.
//! 4. **Read noise** ([`render()`] only). Independent Gaussian noise of standard deviation
//!    [`SpotScene::noise_sigma`] (DN), drawn from the caller's random number generator,
//!    one draw per pixel in row-major order.
//! 5. **Quantisation and saturation** ([`render()`] only). Each value is rounded to the
//!    nearest integer (halves away from zero) and clamped to `[0, floor(max_value)]`;
//!    a bright spot saturates at `max_value`.
//!
//! There is no shot noise and no pixel response non-uniformity.
//!
//! # Conventions
//!
//! - x to the right, y down; the centre of the top-left pixel is `(0, 0)`.
//! - Pixel `(i, j)` (column `i`, row `j`) covers `[i - 0.5, i + 0.5) x [j - 0.5, j + 0.5)`.
//! - Images are row-major `Vec<f64>` of `width * height` values, index `j * width + i`.
//! - Intensities are in digital numbers (DN); `amplitude` is DN above the background for
//!   a pixel fully covered by the spot (before blurring).
//! - The homography `image_from_plane` maps homogeneous plane coordinates `(X, Y, 1)` to
//!   homogeneous pixel coordinates; it is defined up to scale, and its sign does not
//!   matter.

mod blur;
mod conic_blur;
mod convert;
mod coverage;
mod erf;
mod error;
mod lens;
mod pipeline;
mod pixel_box;
mod plane;
mod scene;
#[cfg(test)]
mod tests;

pub use convert::{to_gray8, to_gray16};
pub use error::{RenderError, Result};
pub use pipeline::{render, render_ideal};
pub use scene::{Disc, MAX_COORDINATE, MAX_PIXELS, MAX_SUPERSAMPLE, PlaneDisc, SpotScene};

/// `nalgebra`, re-exported so users name the same types.
pub use nalgebra;
