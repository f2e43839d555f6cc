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
//! ideal(i, j) = background + [ G_sigma * sum_k amplitude_k * coverage_k ](i, j)
//! ```
//!
//! 1. **Coverage.** `coverage_k(i, j)` is the fraction of the pixel square covered by spot
//!    `k` (pixel area 1). For a [`Disc`] given in image coordinates it is computed
//!    analytically (area of a circle intersected with a rectangle, closed form with
//!    `asin`), exact to a few ulps of the pixel area and a continuously differentiable
//!    function of the centre and the radius, so central differences of [`render_ideal`]
//!    with steps of about `1e-4` px are accurate. (Like the true area, it is only C¹
//!    where the circle is tangent to a pixel edge: within ~`1e-3` px of such a tangency
//!    the finite-difference error grows like the square root of the step.) For a
//!    [`PlaneDisc`] (a disc on a metric plane seen through
//!    the homography [`SpotScene::image_from_plane`]) it is the fraction of a
//!    `supersample x supersample` grid of sample points, placed at the centres of the
//!    sub-pixels, whose preimage on the plane lies inside the circle; pixels that are
//!    provably fully inside or fully outside the disc get exactly 1 or 0.
//! 2. **Point-spread function.** The coverage image (without the background) is blurred
//!    by a separable Gaussian of standard deviation [`SpotScene::blur_sigma`]. The
//!    discrete kernel has half-width `ceil(4 sigma)` and its taps are the integrals of the
//!    Gaussian over each pixel (differences of `erf`), normalised to sum to 1. The border
//!    is zero-padded: light blurred past the edge of the sensor is lost, and only the part
//!    of a disc that lies on the sensor is blurred. `blur_sigma = 0` disables the blur.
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
