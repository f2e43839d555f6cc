//! Synthetic spot images: the forward model of a camera frame showing bright discs.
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
//! 4. **Read noise** ([`render`] only). Independent Gaussian noise of standard deviation
//!    [`SpotScene::noise_sigma`] (DN), drawn from the caller's random number generator,
//!    one draw per pixel in row-major order.
//! 5. **Quantisation and saturation** ([`render`] only). Each value is rounded to the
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

use nalgebra::{Matrix3, Point2, Vector3};
use rand::{Rng, RngExt};
use rand_distr::Normal;
use thiserror::Error;

/// Largest number of pixels (`width * height`) a scene may have: 2^26.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Largest accepted [`SpotScene::supersample`] (sample points per axis and pixel).
pub const MAX_SUPERSAMPLE: usize = 1024;

/// Largest accepted magnitude of a spot's centre coordinates and radius (in the units of
/// its coordinate system: pixels for a [`Disc`], plane units for a [`PlaneDisc`]).
pub const MAX_COORDINATE: f64 = 1e12;

/// Errors of the renderer.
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
        /// Index of the disc in [`SpotScene::plane_discs`].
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

/// A uniform disc in image coordinates (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre in pixel coordinates.
    pub centre: Point2<f64>,
    /// Radius in pixels (`>= 0`).
    pub radius: f64,
    /// Intensity in DN above the background of a fully covered pixel (`>= 0`).
    pub amplitude: f64,
}

/// A uniform disc on a metric plane, imaged through [`SpotScene::image_from_plane`].
///
/// Its image is the region bounded by an ellipse (a perspective-distorted circle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneDisc {
    /// Centre in plane coordinates.
    pub centre: Point2<f64>,
    /// Radius in plane units (`>= 0`).
    pub radius: f64,
    /// Intensity in DN above the background of a fully covered pixel (`>= 0`).
    pub amplitude: f64,
}

/// Everything needed to render a synthetic spot image.
///
/// Build it with [`SpotScene::new`] and the by-value builder methods; the fields are
/// public for reading and adjusting. All parameters are checked when rendering.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SpotScene {
    /// Image width in pixels (`> 0`).
    pub width: u32,
    /// Image height in pixels (`> 0`; `width * height <= 2^26`).
    pub height: u32,
    /// Constant background in DN (`>= 0`). Default 12.0.
    pub background: f64,
    /// Standard deviation of the Gaussian point-spread function in pixels (`>= 0`,
    /// 0 = no blur). Default 0.8.
    pub blur_sigma: f64,
    /// Standard deviation of the Gaussian read noise in DN (`>= 0`). Default 1.5.
    pub noise_sigma: f64,
    /// Saturation ceiling in DN (`> 0`); [`render`] clamps to `floor(max_value)`.
    /// Default 255.0.
    pub max_value: f64,
    /// Discs given in image coordinates. Default empty.
    pub discs: Vec<Disc>,
    /// Discs given on the plane of [`SpotScene::image_from_plane`]. Default empty.
    pub plane_discs: Vec<PlaneDisc>,
    /// Homography from plane to image coordinates, required when
    /// [`SpotScene::plane_discs`] is not empty. Default `None`.
    pub image_from_plane: Option<Matrix3<f64>>,
    /// Sample points per axis for the boundary pixels of plane discs
    /// (`1..=1024`). Default 16.
    pub supersample: usize,
    /// Lens distortion for plane discs: `image_from_plane` then maps to the *ideal*
    /// (undistorted) pixels of this camera, and every sample point of the rendered,
    /// distorted image is undistorted (`Camera::undistort_pixel`) before it is mapped to
    /// the plane. Default `None` (a pinhole).
    pub lens: Option<spotcal_geometry::camera::Camera>,
}

impl SpotScene {
    /// A `width x height` scene without spots, with the default parameters: background
    /// 12 DN, blur sigma 0.8 px, read noise 1.5 DN, ceiling 255 DN, supersample 16.
    #[must_use]
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            background: 12.0,
            blur_sigma: 0.8,
            noise_sigma: 1.5,
            max_value: 255.0,
            discs: Vec::new(),
            plane_discs: Vec::new(),
            image_from_plane: None,
            lens: None,
            supersample: 16,
        }
    }

    /// Sets the constant background (DN).
    #[must_use]
    pub fn background(mut self, background: f64) -> Self {
        self.background = background;
        self
    }

    /// Sets the standard deviation of the Gaussian PSF (px; 0 disables the blur).
    #[must_use]
    pub fn blur_sigma(mut self, blur_sigma: f64) -> Self {
        self.blur_sigma = blur_sigma;
        self
    }

    /// Sets the standard deviation of the read noise (DN).
    #[must_use]
    pub fn noise_sigma(mut self, noise_sigma: f64) -> Self {
        self.noise_sigma = noise_sigma;
        self
    }

    /// Sets the saturation ceiling (DN).
    #[must_use]
    pub fn max_value(mut self, max_value: f64) -> Self {
        self.max_value = max_value;
        self
    }

    /// Adds a disc given in image coordinates.
    #[must_use]
    pub fn disc(mut self, disc: Disc) -> Self {
        self.discs.push(disc);
        self
    }

    /// Distort the plane discs with this camera's Brown-Conrady model (see
    /// [`SpotScene::lens`]).
    pub fn lens(mut self, camera: spotcal_geometry::camera::Camera) -> Self {
        self.lens = Some(camera);
        self
    }

    /// Adds a disc given on the plane of [`SpotScene::image_from_plane`].
    #[must_use]
    pub fn plane_disc(mut self, disc: PlaneDisc) -> Self {
        self.plane_discs.push(disc);
        self
    }

    /// Sets the plane-to-image homography used for plane discs.
    #[must_use]
    pub fn image_from_plane(mut self, image_from_plane: Matrix3<f64>) -> Self {
        self.image_from_plane = Some(image_from_plane);
        self
    }

    /// Sets the number of sample points per axis for boundary pixels of plane discs.
    #[must_use]
    pub fn supersample(mut self, supersample: usize) -> Self {
        self.supersample = supersample;
        self
    }
}

/// The noise-free, unquantised expected image of `scene`: row-major, `width * height`
/// values in DN (see the [module documentation](crate::render) for the model).
///
/// # Errors
///
/// [`RenderError::InvalidParameter`] for an invalid scene parameter or spot,
/// [`RenderError::InvalidHomography`] if there are plane discs but no homography, or the
/// homography is non-finite or singular, and [`RenderError::BeyondHorizon`] if the image
/// of a plane disc is not bounded.
pub fn render_ideal(scene: &SpotScene) -> Result<Vec<f64>, RenderError> {
    let plane_map = validate(scene)?;
    let width = scene.width as usize;
    let height = scene.height as usize;
    let mut image = vec![0.0; width * height];

    let kernel = if scene.blur_sigma > 0.0 {
        Some(gaussian_kernel(scene.blur_sigma, width.max(height) - 1))
    } else {
        None
    };
    let kernel = kernel.as_deref();

    let mut local = Vec::new();
    for disc in &scene.discs {
        if disc.radius == 0.0 || disc.amplitude == 0.0 {
            continue;
        }
        let Some(bbox) = PixelBox::covering(
            disc.centre.x - disc.radius,
            disc.centre.x + disc.radius,
            disc.centre.y - disc.radius,
            disc.centre.y + disc.radius,
            scene.width,
            scene.height,
        ) else {
            continue;
        };
        disc_coverage(disc, &bbox, &mut local);
        accumulate(
            &local,
            &bbox,
            disc.amplitude,
            kernel,
            &mut image,
            width,
            height,
        );
    }

    if let Some(map) = &plane_map {
        for (index, disc) in scene.plane_discs.iter().enumerate() {
            if disc.radius == 0.0 || disc.amplitude == 0.0 {
                continue;
            }
            let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = map.disc_image_bounds(disc, index)?;
            if let Some(cam) = &scene.lens {
                // The distorted outline: 64 points of the ideal one, distorted; 2 px of
                // margin for the curvature between them.
                (x_lo, x_hi, y_lo, y_hi) = distorted_bounds(map, disc, cam);
                (x_lo, x_hi, y_lo, y_hi) = (x_lo - 1.0, x_hi + 1.0, y_lo - 1.0, y_hi + 1.0);
            }
            let Some(bbox) = PixelBox::covering(
                x_lo - 1.0,
                x_hi + 1.0,
                y_lo - 1.0,
                y_hi + 1.0,
                scene.width,
                scene.height,
            ) else {
                continue;
            };
            match &scene.lens {
                None => plane_disc_coverage(map, disc, &bbox, scene.supersample, true, &mut local),
                Some(cam) => {
                    lens_disc_coverage(map, disc, cam, &bbox, scene.supersample, &mut local)
                }
            }
            accumulate(
                &local,
                &bbox,
                disc.amplitude,
                kernel,
                &mut image,
                width,
                height,
            );
        }
    }

    if scene.background != 0.0 {
        for value in &mut image {
            *value += scene.background;
        }
    }
    Ok(image)
}

/// A noisy, quantised frame of `scene`: [`render_ideal`] plus Gaussian read noise drawn
/// from `rng` (one draw per pixel, row-major; none if `noise_sigma` is 0), rounded to the
/// nearest integer and clamped to `[0, floor(max_value)]`. The values are integers
/// stored as `f64`.
///
/// # Errors
///
/// As [`render_ideal`].
pub fn render<R: Rng + ?Sized>(scene: &SpotScene, rng: &mut R) -> Result<Vec<f64>, RenderError> {
    let mut image = render_ideal(scene)?;
    let ceiling = scene.max_value.floor();
    if scene.noise_sigma > 0.0 {
        let normal = Normal::new(0.0, scene.noise_sigma).map_err(|e| invalid("noise_sigma", e))?;
        for value in &mut image {
            let noise: f64 = rng.sample(normal);
            *value = (*value + noise).round().clamp(0.0, ceiling);
        }
    } else {
        for value in &mut image {
            *value = value.round().clamp(0.0, ceiling);
        }
    }
    Ok(image)
}

/// Converts a rendered frame to an 8-bit grey image.
///
/// # Errors
///
/// [`RenderError::LengthMismatch`] if `pixels.len() != width * height`, and
/// [`RenderError::InvalidPixel`] for a value that is not an integer in `0..=255`.
pub fn to_gray8(pixels: &[f64], width: u32, height: u32) -> Result<image::GrayImage, RenderError> {
    check_length(pixels, width, height)?;
    let mut data = Vec::with_capacity(pixels.len());
    for (index, &value) in pixels.iter().enumerate() {
        if !(0.0..=255.0).contains(&value) {
            return Err(RenderError::InvalidPixel {
                index,
                value,
                reason: "outside 0..=255",
            });
        }
        if value.fract() != 0.0 {
            return Err(RenderError::InvalidPixel {
                index,
                value,
                reason: "not an integer",
            });
        }
        // In 0..=255 and integral (checked above): the cast is exact.
        data.push(value as u8);
    }
    image::GrayImage::from_raw(width, height, data).ok_or(RenderError::LengthMismatch {
        expected: pixels.len(),
        got: pixels.len(),
    })
}

/// Converts a frame to a 16-bit grey image: each value is multiplied by `scale`
/// (e.g. 257 to turn 8-bit data into 16-bit data), rounded to the nearest integer and
/// clamped to `0..=65535`.
///
/// # Errors
///
/// [`RenderError::LengthMismatch`] if `pixels.len() != width * height`,
/// [`RenderError::InvalidParameter`] if `scale` is not finite and positive, and
/// [`RenderError::InvalidPixel`] for a non-finite value.
pub fn to_gray16(
    pixels: &[f64],
    width: u32,
    height: u32,
    scale: f64,
) -> Result<image::ImageBuffer<image::Luma<u16>, Vec<u16>>, RenderError> {
    check_length(pixels, width, height)?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(invalid("scale", format!("{scale} must be finite and > 0")));
    }
    let mut data = Vec::with_capacity(pixels.len());
    for (index, &value) in pixels.iter().enumerate() {
        if !value.is_finite() {
            return Err(RenderError::InvalidPixel {
                index,
                value,
                reason: "not finite",
            });
        }
        // Clamped to 0..=65535 and rounded: the cast is exact.
        data.push((value * scale).round().clamp(0.0, 65535.0) as u16);
    }
    image::ImageBuffer::from_raw(width, height, data).ok_or(RenderError::LengthMismatch {
        expected: pixels.len(),
        got: pixels.len(),
    })
}

// ---------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------

fn invalid(name: &'static str, reason: impl ToString) -> RenderError {
    RenderError::InvalidParameter {
        name,
        reason: reason.to_string(),
    }
}

fn check_length(pixels: &[f64], width: u32, height: u32) -> Result<(), RenderError> {
    let expected = u64::from(width) * u64::from(height);
    if expected != pixels.len() as u64 {
        return Err(RenderError::LengthMismatch {
            expected: usize::try_from(expected).unwrap_or(usize::MAX),
            got: pixels.len(),
        });
    }
    Ok(())
}

fn check_non_negative(name: &'static str, value: f64) -> Result<(), RenderError> {
    if !(value.is_finite() && value >= 0.0) {
        return Err(invalid(name, format!("{value} must be finite and >= 0")));
    }
    Ok(())
}

fn check_spot(
    kind: &'static str,
    index: usize,
    centre: &Point2<f64>,
    radius: f64,
    amplitude: f64,
) -> Result<(), RenderError> {
    let (centre_name, radius_name, amplitude_name) = if kind == "disc" {
        ("disc.centre", "disc.radius", "disc.amplitude")
    } else {
        (
            "plane_disc.centre",
            "plane_disc.radius",
            "plane_disc.amplitude",
        )
    };
    if !(centre.x.abs() <= MAX_COORDINATE && centre.y.abs() <= MAX_COORDINATE) {
        return Err(invalid(
            centre_name,
            format!(
                "{kind} {index}: ({}, {}) must be finite with |coordinates| <= {MAX_COORDINATE:e}",
                centre.x, centre.y
            ),
        ));
    }
    if !(0.0..=MAX_COORDINATE).contains(&radius) {
        return Err(invalid(
            radius_name,
            format!("{kind} {index}: {radius} must be in [0, {MAX_COORDINATE:e}]"),
        ));
    }
    if !(amplitude.is_finite() && amplitude >= 0.0) {
        return Err(invalid(
            amplitude_name,
            format!("{kind} {index}: {amplitude} must be finite and >= 0"),
        ));
    }
    Ok(())
}

/// Checks every parameter; returns the prepared homography if plane discs are present.
fn validate(scene: &SpotScene) -> Result<Option<PlaneMap>, RenderError> {
    if scene.width == 0 {
        return Err(invalid("width", "must be > 0"));
    }
    if scene.height == 0 {
        return Err(invalid("height", "must be > 0"));
    }
    let pixels = u64::from(scene.width) * u64::from(scene.height);
    if pixels > MAX_PIXELS {
        return Err(invalid(
            "width",
            format!(
                "{} x {} = {pixels} pixels exceeds the limit of {MAX_PIXELS}",
                scene.width, scene.height
            ),
        ));
    }
    check_non_negative("background", scene.background)?;
    check_non_negative("blur_sigma", scene.blur_sigma)?;
    check_non_negative("noise_sigma", scene.noise_sigma)?;
    if !(scene.max_value.is_finite() && scene.max_value > 0.0) {
        return Err(invalid(
            "max_value",
            format!("{} must be finite and > 0", scene.max_value),
        ));
    }
    if scene.supersample == 0 || scene.supersample > MAX_SUPERSAMPLE {
        return Err(invalid(
            "supersample",
            format!("{} must be in 1..={MAX_SUPERSAMPLE}", scene.supersample),
        ));
    }
    for (index, d) in scene.discs.iter().enumerate() {
        check_spot("disc", index, &d.centre, d.radius, d.amplitude)?;
    }
    for (index, d) in scene.plane_discs.iter().enumerate() {
        check_spot("plane disc", index, &d.centre, d.radius, d.amplitude)?;
    }
    match (&scene.image_from_plane, scene.plane_discs.is_empty()) {
        (Some(h), _) => {
            let map = PlaneMap::new(h)?;
            Ok((!scene.plane_discs.is_empty()).then_some(map))
        }
        (None, true) => Ok(None),
        (None, false) => Err(RenderError::InvalidHomography {
            reason: "plane discs need `image_from_plane`".to_string(),
        }),
    }
}

// ---------------------------------------------------------------------------------------
// Pixel boxes and blurring
// ---------------------------------------------------------------------------------------

/// An inclusive, non-empty box of pixels inside the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PixelBox {
    x0: usize,
    y0: usize,
    width: usize,
    height: usize,
}

impl PixelBox {
    /// The pixels whose squares meet `[x_lo, x_hi] x [y_lo, y_hi]`, clipped to the image;
    /// `None` if none (or a bound is NaN).
    fn covering(
        x_lo: f64,
        x_hi: f64,
        y_lo: f64,
        y_hi: f64,
        width: u32,
        height: u32,
    ) -> Option<Self> {
        let (x0, x1) = pixel_range(x_lo, x_hi, width)?;
        let (y0, y1) = pixel_range(y_lo, y_hi, height)?;
        Some(Self {
            x0,
            y0,
            width: x1 - x0 + 1,
            height: y1 - y0 + 1,
        })
    }
}

/// Indices of the pixels `[i - 0.5, i + 0.5)` meeting `[lo, hi]`, clipped to `0..n`.
fn pixel_range(lo: f64, hi: f64, n: u32) -> Option<(usize, usize)> {
    let last = f64::from(n) - 1.0;
    let first_index = (lo + 0.5).floor().max(0.0);
    let last_index = (hi + 0.5).floor().min(last);
    // NaN bounds fail these comparisons.
    if !(first_index <= last_index) {
        return None;
    }
    // Both are integers in [0, n - 1] (checked above): the casts are exact.
    Some((first_index as usize, last_index as usize))
}

/// Adds `amplitude * local` (values of the pixels of `bbox`, row-major), blurred with
/// `kernel` (taps `-h..=h`, or no blur), to `image`. Equivalent to a zero-padded
/// full-frame separable convolution of the spot's coverage image.
fn accumulate(
    local: &[f64],
    bbox: &PixelBox,
    amplitude: f64,
    kernel: Option<&[f64]>,
    image: &mut [f64],
    width: usize,
    height: usize,
) {
    let Some(kernel) = kernel else {
        for r in 0..bbox.height {
            let src = &local[r * bbox.width..(r + 1) * bbox.width];
            let start = (bbox.y0 + r) * width + bbox.x0;
            for (dst, &v) in image[start..start + bbox.width].iter_mut().zip(src) {
                *dst += amplitude * v;
            }
        }
        return;
    };
    let half = kernel.len() / 2;
    // Output box: the input box grown by the kernel half-width, clipped to the image.
    let ox0 = bbox.x0.saturating_sub(half);
    let ox1 = (bbox.x0 + bbox.width - 1 + half).min(width - 1);
    let oy0 = bbox.y0.saturating_sub(half);
    let oy1 = (bbox.y0 + bbox.height - 1 + half).min(height - 1);
    let out_width = ox1 - ox0 + 1;

    // Horizontal pass: rows of the input box, columns of the output box.
    let mut rows = vec![0.0; bbox.height * out_width];
    for r in 0..bbox.height {
        let src = &local[r * bbox.width..(r + 1) * bbox.width];
        let dst = &mut rows[r * out_width..(r + 1) * out_width];
        for (c, &v) in src.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            let v = v * amplitude;
            // Image column of tap t: bbox.x0 + c + t - half.
            let centre = bbox.x0 + c;
            let t_lo = (ox0 + half).saturating_sub(centre);
            let t_hi = (ox1 + half - centre).min(2 * half);
            for t in t_lo..=t_hi {
                dst[centre + t - half - ox0] += v * kernel[t];
            }
        }
    }

    // Vertical pass into the image.
    for r in 0..bbox.height {
        let src = &rows[r * out_width..(r + 1) * out_width];
        if src.iter().all(|&v| v == 0.0) {
            continue;
        }
        let centre = bbox.y0 + r;
        let t_lo = (oy0 + half).saturating_sub(centre);
        let t_hi = (oy1 + half - centre).min(2 * half);
        for (offset, &k) in kernel[t_lo..=t_hi].iter().enumerate() {
            let start = (centre + t_lo + offset - half) * width + ox0;
            for (dst, &v) in image[start..start + out_width].iter_mut().zip(src) {
                *dst += k * v;
            }
        }
    }
}

/// Discrete Gaussian kernel of standard deviation `sigma > 0`: taps `-h..=h` with
/// `h = min(ceil(4 sigma), max_half)`, tap `m` = integral of the Gaussian over
/// `[m - 0.5, m + 0.5]`, normalised so that the taps of the untruncated `ceil(4 sigma)`
/// kernel sum to 1. (`max_half` is the largest shift that can still land on the image;
/// further taps are never used.)
fn gaussian_kernel(sigma: f64, max_half: usize) -> Vec<f64> {
    let full_half = (4.0 * sigma).ceil();
    let capped = full_half > max_half as f64;
    // Either max_half or an integer in [1, max_half]: the cast is exact.
    let half = if capped { max_half } else { full_half as usize };
    let scale = std::f64::consts::FRAC_1_SQRT_2 / sigma;
    let mut kernel = vec![0.0; 2 * half + 1];
    kernel[half] = erf(0.5 * scale);
    for m in 1..=half {
        let m_f = m as f64;
        // erfc differences: accurate in the tails.
        let tap = 0.5 * (erfc((m_f - 0.5) * scale) - erfc((m_f + 0.5) * scale));
        kernel[half + m] = tap;
        kernel[half - m] = tap;
    }
    let total = if capped {
        erf((full_half + 0.5) * scale)
    } else {
        // Sum from the smallest taps up, for accuracy.
        let mut total = kernel[half];
        for m in (1..=half).rev() {
            total += 2.0 * kernel[half + m];
        }
        total
    };
    for tap in &mut kernel {
        *tap /= total;
    }
    kernel
}

// ---------------------------------------------------------------------------------------
// Exact coverage of image-space discs
// ---------------------------------------------------------------------------------------

/// Fills `out` with the covered fraction of each pixel of `bbox` (row-major).
fn disc_coverage(disc: &Disc, bbox: &PixelBox, out: &mut Vec<f64>) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let r = disc.radius;
    let r2 = r * r;
    for row in 0..bbox.height {
        let y0 = (bbox.y0 + row) as f64 - 0.5 - disc.centre.y;
        let y1 = y0 + 1.0;
        let (ny, fy) = nearest_farthest(y0, y1);
        for col in 0..bbox.width {
            let x0 = (bbox.x0 + col) as f64 - 0.5 - disc.centre.x;
            let x1 = x0 + 1.0;
            let (nx, fx) = nearest_farthest(x0, x1);
            let value = if fx * fx + fy * fy <= r2 {
                1.0
            } else if nx * nx + ny * ny >= r2 {
                0.0
            } else {
                circle_rect_area(x0, x1, y0, y1, r).clamp(0.0, 1.0)
            };
            out[row * bbox.width + col] = value;
        }
    }
}

/// Nearest and farthest distance of `[lo, hi]` from 0, per axis.
fn nearest_farthest(lo: f64, hi: f64) -> (f64, f64) {
    let nearest = if lo > 0.0 {
        lo
    } else if hi < 0.0 {
        -hi
    } else {
        0.0
    };
    (nearest, lo.abs().max(hi.abs()))
}

/// Area of the disc of radius `r` centred at the origin intersected with the rectangle
/// `[x0, x1] x [y0, y1]` (`x0 <= x1`, `y0 <= y1`).
///
/// The rectangle is split along the axes, each part is reflected into the first
/// quadrant and its area is an inclusion-exclusion of four [`corner_cap`] areas. All
/// terms are small near the circle, so the error is a few ulps of the pixel area, not of
/// `r^2`.
fn circle_rect_area(x0: f64, x1: f64, y0: f64, y1: f64, r: f64) -> f64 {
    let xs = split_at_zero(x0, x1);
    let ys = split_at_zero(y0, y1);
    let mut area = 0.0;
    for &(a, b) in xs.iter().flatten() {
        for &(c, d) in ys.iter().flatten() {
            area += corner_cap(a, c, r) - corner_cap(b, c, r) - corner_cap(a, d, r)
                + corner_cap(b, d, r);
        }
    }
    area
}

/// `[lo, hi]` split at 0 and reflected into `[0, inf)`: at most two intervals.
fn split_at_zero(lo: f64, hi: f64) -> [Option<(f64, f64)>; 2] {
    if lo >= 0.0 {
        [Some((lo, hi)), None]
    } else if hi <= 0.0 {
        [Some((-hi, -lo)), None]
    } else {
        [Some((0.0, -lo)), Some((0.0, hi))]
    }
}

/// Area of `{X >= x, Y >= y}` inside the circle of radius `r` about the origin, for
/// `x, y >= 0`: the right triangle with vertices `(x, y)`, `(x, sqrt(r²-x²))`,
/// `(sqrt(r²-y²), y)` plus the circular segment cut off by its hypotenuse. Continuously
/// differentiable in `x` and `y`; zero (with zero derivatives) on the circle.
fn corner_cap(x: f64, y: f64, r: f64) -> f64 {
    let excess = r * r - x * x - y * y;
    if !(excess > 0.0) {
        return 0.0;
    }
    let sx = ((r - x) * (r + x)).sqrt();
    let sy = ((r - y) * (r + y)).sqrt();
    // Legs of the triangle without cancellation: sx - y and sy - x.
    let leg_y = excess / (sx + y);
    let leg_x = excess / (sy + x);
    let chord = (leg_x * leg_x + leg_y * leg_y).sqrt();
    let angle = 2.0 * (0.5 * chord / r).min(1.0).asin();
    0.5 * r * r * angle_minus_sin(angle) + 0.5 * leg_x * leg_y
}

/// `t - sin(t)` without cancellation for small `t >= 0`.
fn angle_minus_sin(t: f64) -> f64 {
    if t > 0.5 {
        return t - t.sin();
    }
    // Taylor series t^3/3! - t^5/5! + ...; for t <= 0.5 the terms through t^19 leave a
    // relative error below 1e-20.
    let t2 = t * t;
    let mut term = t * t2 / 6.0;
    let mut sum = term;
    let mut n = 3.0;
    while n < 19.0 {
        term *= -t2 / ((n + 1.0) * (n + 2.0));
        sum += term;
        n += 2.0;
    }
    sum
}

// ---------------------------------------------------------------------------------------
// Plane discs through a homography
// ---------------------------------------------------------------------------------------

/// A validated homography with its inverse.
#[derive(Debug, Clone)]
struct PlaneMap {
    image_from_plane: Matrix3<f64>,
    plane_from_image: Matrix3<f64>,
}

impl PlaneMap {
    fn new(h: &Matrix3<f64>) -> Result<Self, RenderError> {
        if !h.iter().all(|v| v.is_finite()) {
            return Err(RenderError::InvalidHomography {
                reason: "`image_from_plane` has non-finite entries".to_string(),
            });
        }
        // Scale-free: the homography is defined up to scale.
        let norm = h.norm();
        let singular = || RenderError::InvalidHomography {
            reason: "`image_from_plane` is singular".to_string(),
        };
        if !(norm > 0.0) {
            return Err(singular());
        }
        let h = h / norm;
        let inv = h.try_inverse().ok_or_else(singular)?;
        let residual = (h * inv - Matrix3::identity()).amax();
        if !(inv.iter().all(|v| v.is_finite()) && residual < 1e-8) {
            return Err(singular());
        }
        Ok(Self {
            image_from_plane: h,
            plane_from_image: inv,
        })
    }

    /// Exact bounding box `(x_lo, x_hi, y_lo, y_hi)` of the image of the disc, from its
    /// dual conic `H (m m^T - r^2 diag(1, 1, 0)) H^T` (`m` the homogeneous centre):
    /// the lines `x = t` tangent to the image ellipse solve a quadratic in `t`.
    fn disc_image_bounds(
        &self,
        disc: &PlaneDisc,
        index: usize,
    ) -> Result<(f64, f64, f64, f64), RenderError> {
        let h = &self.image_from_plane;
        let r = disc.radius;
        let r2 = r * r;
        let p = h * Vector3::new(disc.centre.x, disc.centre.y, 1.0);
        let g = |i: usize, j: usize| h[(i, 0)] * h[(j, 0)] + h[(i, 1)] * h[(j, 1)];
        let g22 = g(2, 2);
        // The disc stays on one side of the plane's vanishing line (no point with w = 0)
        // iff |w(centre)| > r * |(h31, h32)|; then the dual conic's (2, 2) entry is > 0.
        let d22 = p.z * p.z - r2 * g22;
        if !(p.z.abs() > r * g22.sqrt() && d22 > 0.0) {
            return Err(RenderError::BeyondHorizon { index });
        }
        let tangents = |k: usize| {
            let dk2 = p[k] * p.z - r2 * g(k, 2);
            // dk2^2 - dkk * d22 with the p_k^2 p_z^2 terms cancelled analytically.
            let disc_over_r2 = p.z * p.z * g(k, k) + p[k] * p[k] * g22 - 2.0 * p[k] * p.z * g(k, 2)
                + r2 * (g(k, 2) * g(k, 2) - g(k, k) * g22);
            let root = r * disc_over_r2.max(0.0).sqrt();
            ((dk2 - root) / d22, (dk2 + root) / d22)
        };
        let (x_lo, x_hi) = tangents(0);
        let (y_lo, y_hi) = tangents(1);
        Ok((x_lo, x_hi, y_lo, y_hi))
    }
}

/// Bounding box of the distorted image of a plane disc (from 64 outline points).
fn distorted_bounds(
    map: &PlaneMap,
    disc: &PlaneDisc,
    cam: &spotcal_geometry::camera::Camera,
) -> (f64, f64, f64, f64) {
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for k in 0..64 {
        let t = std::f64::consts::TAU * k as f64 / 64.0;
        let q = map.image_from_plane
            * Vector3::new(
                disc.centre.x + disc.radius * t.cos(),
                disc.centre.y + disc.radius * t.sin(),
                1.0,
            );
        let ideal = Point2::new(q.x / q.z, q.y / q.z);
        let x = cam.intrinsics.normalized_from_pixel(&ideal);
        let p = cam
            .intrinsics
            .pixel_from_normalized(&cam.distortion.distort(&x));
        x_lo = x_lo.min(p.x);
        x_hi = x_hi.max(p.x);
        y_lo = y_lo.min(p.y);
        y_hi = y_hi.max(p.y);
    }
    (x_lo, x_hi, y_lo, y_hi)
}

/// Coverage of a plane disc seen through a distorting lens: every sample point of every
/// pixel of `bbox` is undistorted, mapped to the plane and tested (no shortcuts: the
/// pixel preimages are no longer the homography's convex quadrilaterals). A sample whose
/// undistortion fails counts as outside.
fn lens_disc_coverage(
    map: &PlaneMap,
    disc: &PlaneDisc,
    cam: &spotcal_geometry::camera::Camera,
    bbox: &PixelBox,
    supersample: usize,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let inv = &map.plane_from_image;
    let r2 = disc.radius * disc.radius;
    let inv_n = 1.0 / supersample as f64;
    for row in 0..bbox.height {
        for col in 0..bbox.width {
            let (i, j) = ((bbox.x0 + col) as f64, (bbox.y0 + row) as f64);
            let mut inside = 0usize;
            for sj in 0..supersample {
                let v = j - 0.5 + (sj as f64 + 0.5) * inv_n;
                for si in 0..supersample {
                    let u = i - 0.5 + (si as f64 + 0.5) * inv_n;
                    let Ok(ideal) = cam.undistort_pixel(&Point2::new(u, v)) else {
                        continue;
                    };
                    let q = inv * Vector3::new(ideal.x, ideal.y, 1.0);
                    let dx = q.x - disc.centre.x * q.z;
                    let dy = q.y - disc.centre.y * q.z;
                    if dx * dx + dy * dy < r2 * q.z * q.z {
                        inside += 1;
                    }
                }
            }
            out[row * bbox.width + col] = inside as f64 * inv_n * inv_n;
        }
    }
}

/// Homogeneous plane point of a pixel position and its squared distance from `centre`
/// (`inf` if the point is at infinity).
fn preimage(inv: &Matrix3<f64>, u: f64, v: f64, centre: &Point2<f64>) -> (Vector3<f64>, f64) {
    let q = inv * Vector3::new(u, v, 1.0);
    let dx = q.x - centre.x * q.z;
    let dy = q.y - centre.y * q.z;
    let d2 = if q.z != 0.0 {
        (dx * dx + dy * dy) / (q.z * q.z)
    } else {
        f64::INFINITY
    };
    (q, d2)
}

/// Fills `out` with the covered fraction of each pixel of `bbox` by the image of a plane
/// disc (row-major). With `classify`, pixels provably inside or outside skip sampling.
fn plane_disc_coverage(
    map: &PlaneMap,
    disc: &PlaneDisc,
    bbox: &PixelBox,
    supersample: usize,
    classify: bool,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let inv = &map.plane_from_image;
    let centre = &disc.centre;
    let r = disc.radius;
    let r2 = r * r;

    // Preimages of the pixel corners, two rows at a time:
    // (plane point, squared distance from the centre, w > 0).
    let corner_row = |cj: usize, row: &mut Vec<(Point2<f64>, f64, bool)>| {
        row.clear();
        let v = (bbox.y0 + cj) as f64 - 0.5;
        for ci in 0..=bbox.width {
            let u = (bbox.x0 + ci) as f64 - 0.5;
            let (q, d2) = preimage(inv, u, v, centre);
            let point = if q.z != 0.0 {
                Point2::new(q.x / q.z, q.y / q.z)
            } else {
                Point2::new(f64::INFINITY, f64::INFINITY)
            };
            row.push((point, d2, q.z > 0.0));
        }
    };
    let mut upper = Vec::with_capacity(bbox.width + 1);
    let mut lower = Vec::with_capacity(bbox.width + 1);
    corner_row(0, &mut lower);

    let n = supersample as f64;
    let inv_n = 1.0 / n;
    let samples = inv_n * inv_n;
    for row in 0..bbox.height {
        std::mem::swap(&mut upper, &mut lower);
        corner_row(row + 1, &mut lower);
        for col in 0..bbox.width {
            let quad = [upper[col], upper[col + 1], lower[col], lower[col + 1]];
            if classify {
                // All corners on one side of the vanishing line: the pixel's preimage is
                // the convex quadrilateral spanned by the corners' preimages.
                let one_side = quad.iter().all(|c| c.2 == quad[0].2)
                    && quad.iter().all(|c| c.0.x.is_finite() && c.0.y.is_finite());
                if one_side {
                    if quad.iter().all(|c| c.1 < r2) {
                        // A convex quadrilateral with its corners in the (convex) disc.
                        out[row * bbox.width + col] = 1.0;
                        continue;
                    }
                    let mut diameter2: f64 = 0.0;
                    for a in 0..4 {
                        for b in a + 1..4 {
                            diameter2 = diameter2.max((quad[a].0 - quad[b].0).norm_squared());
                        }
                    }
                    let nearest = quad
                        .iter()
                        .map(|c| c.1)
                        .fold(f64::INFINITY, f64::min)
                        .sqrt();
                    if nearest > r + diameter2.sqrt() {
                        // Every point of the quadrilateral is within its diameter of
                        // each corner, so farther than r from the centre.
                        continue;
                    }
                }
            }
            let i = (bbox.x0 + col) as f64;
            let j = (bbox.y0 + row) as f64;
            let mut inside = 0usize;
            for sj in 0..supersample {
                let v = j - 0.5 + (sj as f64 + 0.5) * inv_n;
                for si in 0..supersample {
                    let u = i - 0.5 + (si as f64 + 0.5) * inv_n;
                    let q = inv * Vector3::new(u, v, 1.0);
                    let dx = q.x - centre.x * q.z;
                    let dy = q.y - centre.y * q.z;
                    if dx * dx + dy * dy < r2 * q.z * q.z {
                        inside += 1;
                    }
                }
            }
            out[row * bbox.width + col] = inside as f64 * samples;
        }
    }
}

// ---------------------------------------------------------------------------------------
// Error function (W. J. Cody, "Rational Chebyshev approximations for the error
// function", Math. Comp. 23 (1969); SPECFUN CALERF). Relative error ~1e-16.
// ---------------------------------------------------------------------------------------

// The coefficients are transcribed digit for digit from CALERF (more digits than an f64
// holds, as published).
#[allow(clippy::excessive_precision)]
const ERF_A: [f64; 5] = [
    3.16112374387056560e00,
    1.13864154151050156e02,
    3.77485237685302021e02,
    3.20937758913846947e03,
    1.85777706184603153e-1,
];
#[allow(clippy::excessive_precision)]
const ERF_B: [f64; 4] = [
    2.36012909523441209e01,
    2.44024637934444173e02,
    1.28261652607737228e03,
    2.84423683343917062e03,
];
#[allow(clippy::excessive_precision)]
const ERF_C: [f64; 9] = [
    5.64188496988670089e-1,
    8.88314979438837594e00,
    6.61191906371416295e01,
    2.98635138197400131e02,
    8.81952221241769090e02,
    1.71204761263407058e03,
    2.05107837782607147e03,
    1.23033935479799725e03,
    2.15311535474403846e-8,
];
#[allow(clippy::excessive_precision)]
const ERF_D: [f64; 8] = [
    1.57449261107098347e01,
    1.17693950891312499e02,
    5.37181101862009858e02,
    1.62138957456669019e03,
    3.29079923573345963e03,
    4.36261909014324716e03,
    3.43936767414372164e03,
    1.23033935480374942e03,
];
#[allow(clippy::excessive_precision)]
const ERF_P: [f64; 6] = [
    3.05326634961232344e-1,
    3.60344899949804439e-1,
    1.25781726111229246e-1,
    1.60837851487422766e-2,
    6.58749161529837803e-4,
    1.63153871373020978e-2,
];
#[allow(clippy::excessive_precision)]
const ERF_Q: [f64; 5] = [
    2.56852019228982242e00,
    1.87295284992346047e00,
    5.27905102951428412e-1,
    6.05183413124413191e-2,
    2.33520497626869185e-3,
];
/// 1 / sqrt(pi).
#[allow(clippy::excessive_precision)]
const FRAC_1_SQRT_PI: f64 = 5.6418958354775628695e-1;

/// `erf(|x|)` for `|x| <= 0.46875`.
fn erf_small(y: f64) -> f64 {
    let ysq = y * y;
    let mut num = ERF_A[4] * ysq;
    let mut den = ysq;
    for i in 0..3 {
        num = (num + ERF_A[i]) * ysq;
        den = (den + ERF_B[i]) * ysq;
    }
    y * (num + ERF_A[3]) / (den + ERF_B[3])
}

/// `erfc(y)` for `y > 0.46875`.
fn erfc_large(y: f64) -> f64 {
    if y >= 26.543 {
        return 0.0;
    }
    let ratio = if y <= 4.0 {
        let mut num = ERF_C[8] * y;
        let mut den = y;
        for i in 0..7 {
            num = (num + ERF_C[i]) * y;
            den = (den + ERF_D[i]) * y;
        }
        (num + ERF_C[7]) / (den + ERF_D[7])
    } else {
        let ysq = 1.0 / (y * y);
        let mut num = ERF_P[5] * ysq;
        let mut den = ysq;
        for i in 0..4 {
            num = (num + ERF_P[i]) * ysq;
            den = (den + ERF_Q[i]) * ysq;
        }
        let r = ysq * (num + ERF_P[4]) / (den + ERF_Q[4]);
        (FRAC_1_SQRT_PI - r) / y
    };
    // exp(-y^2) as exp(-ysq^2) exp(-(y - ysq)(y + ysq)) with ysq = y rounded down to
    // 1/16: avoids the rounding error of y^2.
    let ysq = (y * 16.0).trunc() / 16.0;
    let del = (y - ysq) * (y + ysq);
    (-ysq * ysq).exp() * (-del).exp() * ratio
}

/// The error function.
fn erf(x: f64) -> f64 {
    let y = x.abs();
    if y <= 0.46875 {
        return x.signum() * erf_small(y);
    }
    let e = (0.5 - erfc_large(y)) + 0.5;
    if x < 0.0 { -e } else { e }
}

/// The complementary error function `1 - erf(x)`, accurate in the tail.
fn erfc(x: f64) -> f64 {
    let y = x.abs();
    if y <= 0.46875 {
        return 1.0 - x.signum() * erf_small(y);
    }
    let c = erfc_large(y);
    if x < 0.0 { 2.0 - c } else { c }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::PI;

    fn disc(cx: f64, cy: f64, radius: f64, amplitude: f64) -> Disc {
        Disc {
            centre: Point2::new(cx, cy),
            radius,
            amplitude,
        }
    }

    /// Ideal image of one disc with amplitude 1, no blur, no background.
    fn coverage_image(width: u32, height: u32, d: Disc) -> Vec<f64> {
        let scene = SpotScene::new(width, height)
            .background(0.0)
            .blur_sigma(0.0)
            .disc(Disc {
                amplitude: 1.0,
                ..d
            });
        render_ideal(&scene).unwrap()
    }

    /// Compensated sum (the tests compare sums to 1e-10).
    fn kahan_sum(values: &[f64]) -> f64 {
        let (mut sum, mut c) = (0.0, 0.0);
        for &v in values {
            let y = v - c;
            let t = sum + y;
            c = (t - sum) - y;
            sum = t;
        }
        sum
    }

    /// Midpoint-rule coverage of pixel (i, j) with n x n samples.
    fn brute_force(d: &Disc, i: usize, j: usize, n: usize) -> f64 {
        let mut inside = 0usize;
        let r2 = d.radius * d.radius;
        for sj in 0..n {
            let y = j as f64 - 0.5 + (sj as f64 + 0.5) / n as f64 - d.centre.y;
            for si in 0..n {
                let x = i as f64 - 0.5 + (si as f64 + 0.5) / n as f64 - d.centre.x;
                if x * x + y * y < r2 {
                    inside += 1;
                }
            }
        }
        inside as f64 / (n * n) as f64
    }

    #[test]
    fn erf_matches_reference_values() {
        let cases = [
            (0.0, 0.0),
            (1e-10, 1.128_379_167_095_512_6e-10),
            (0.1, 0.112_462_916_018_284_9),
            (0.46875, 0.492_613_473_217_938_3),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (3.5, 0.999_999_256_901_627_7),
        ];
        for (x, want) in cases {
            assert!((erf(x) - want).abs() < 1e-15, "erf({x}) = {}", erf(x));
            assert!((erf(-x) + want).abs() < 1e-15);
            assert!((erfc(x) - (1.0 - want)).abs() < 1e-15);
        }
        let tails = [
            (3.0, 2.209_049_699_858_544e-5),
            (5.0, 1.537_459_794_428_034_8e-12),
            (10.0, 2.088_487_583_762_545e-45),
        ];
        for (x, want) in tails {
            assert!(
                ((erfc(x) - want) / want).abs() < 1e-13,
                "erfc({x}) = {}",
                erfc(x)
            );
            assert!((erfc(-x) - (2.0 - want)).abs() < 1e-15);
        }
        assert_eq!(erf(f64::INFINITY), 1.0);
        assert_eq!(erfc(f64::INFINITY), 0.0);
        assert_eq!(erf(40.0), 1.0);
    }

    #[test]
    fn corner_cap_limits() {
        let r = 3.0;
        assert!((corner_cap(0.0, 0.0, r) - PI * r * r / 4.0).abs() < 1e-13);
        assert_eq!(corner_cap(3.0, 0.0, r), 0.0);
        assert_eq!(corner_cap(2.5, 2.5, r), 0.0);
        // Half the quadrant beyond x = r/sqrt(2)... symmetric in x and y.
        assert!((corner_cap(0.7, 1.9, r) - corner_cap(1.9, 0.7, r)).abs() < 1e-14);
        // Against the integral of sqrt(r^2 - X^2) - y: closed form.
        let (x, y) = (0.7_f64, 1.9_f64);
        let a = (r * r - y * y).sqrt();
        let g = |t: f64| 0.5 * (t * (r * r - t * t).sqrt() + r * r * (t / r).asin());
        let want = g(a) - g(x) - y * (a - x);
        assert!((corner_cap(x, y, r) - want).abs() < 1e-13);
    }

    #[test]
    fn total_area_of_interior_discs_is_pi_r2() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let r = rng.random_range(0.05..12.0);
            let cx = rng.random_range(14.0..26.0);
            let cy = rng.random_range(14.0..26.0);
            let img = coverage_image(41, 41, disc(cx, cy, r, 1.0));
            let sum = kahan_sum(&img);
            assert!(
                (sum - PI * r * r).abs() < 1e-10,
                "r {r}: {sum} vs {}",
                PI * r * r
            );
            assert!(img.iter().all(|&v| (0.0..=1.0).contains(&v)));
        }
        // Large disc: still exact.
        let r = 180.0;
        let img = coverage_image(400, 400, disc(200.3, 199.8, r, 1.0));
        let sum = kahan_sum(&img);
        assert!((sum - PI * r * r).abs() < 1e-9, "{}", sum - PI * r * r);
    }

    #[test]
    fn small_disc_inside_one_pixel() {
        let d = disc(3.1, 4.2, 0.25, 1.0);
        let img = coverage_image(8, 8, d);
        assert!((img[4 * 8 + 3] - PI * 0.0625).abs() < 1e-15);
        assert_eq!(img.iter().filter(|&&v| v != 0.0).count(), 1);
    }

    #[test]
    fn straddling_pixels_match_brute_force() {
        // Generic sub-pixel centres (centres on the sample lattice's symmetry points
        // make the 1000 x 1000 midpoint rule itself err by up to 2e-5; those cases are
        // checked against closed forms in `symmetric_configurations`).
        let cases = [
            disc(5.123, 4.987, 2.345, 1.0),
            disc(6.013, 5.0271, 0.5, 1.0),
            disc(4.77, 6.31, 3.9, 1.0),
            disc(5.4711, 5.5293, 1.0137, 1.0),
            disc(5.2137, 4.9071, 0.7093, 1.0),
        ];
        let mut worst: f64 = 0.0;
        for d in cases {
            let img = coverage_image(12, 12, d);
            for (i, j) in [(5, 5), (4, 5), (6, 6), (3, 4), (7, 5), (5, 8), (2, 6)] {
                let want = brute_force(&d, i, j, 1000);
                let got = img[j * 12 + i];
                worst = worst.max((got - want).abs());
                assert!(
                    (got - want).abs() < 1e-5,
                    "{d:?} pixel ({i},{j}): {got} vs {want}"
                );
            }
        }
        println!("largest difference to the 1000 x 1000 midpoint rule: {worst:.2e}");
    }

    /// Coverage of pixel (i, j) by quadrature: x = cx + r sin(t) makes the chord
    /// length smooth between its kinks, where composite Simpson converges fast.
    fn quadrature(d: &Disc, i: usize, j: usize) -> f64 {
        let (cx, cy, r) = (d.centre.x, d.centre.y, d.radius);
        let (x0, x1) = ((i as f64 - 0.5).max(cx - r), (i as f64 + 0.5).min(cx + r));
        let (y0, y1) = (j as f64 - 0.5, j as f64 + 0.5);
        if x0 >= x1 {
            return 0.0;
        }
        let angle = |x: f64| ((x - cx) / r).clamp(-1.0, 1.0).asin();
        let (t0, t1) = (angle(x0), angle(x1));
        let mut cuts = vec![t0, t1];
        for y in [y0, y1] {
            if (y - cy).abs() < r {
                let t = ((y - cy).abs() / r).acos();
                cuts.extend([t, -t]);
            }
        }
        cuts.retain(|t| *t >= t0 && *t <= t1);
        cuts.sort_by(f64::total_cmp);
        let f = |t: f64| {
            let s = r * t.cos();
            ((cy + s).min(y1) - (cy - s).max(y0)).max(0.0) * s
        };
        let n = 2000;
        let mut total = 0.0;
        for w in cuts.windows(2) {
            let h = (w[1] - w[0]) / n as f64;
            let mut acc = f(w[0]) + f(w[1]);
            for k in 1..n {
                acc += f(w[0] + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            total += acc * h / 3.0;
        }
        total
    }

    #[test]
    fn coverage_matches_quadrature_to_1e12() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let d = disc(
                rng.random_range(8.0..9.0),
                rng.random_range(8.0..9.0),
                rng.random_range(0.1..6.0),
                1.0,
            );
            let img = coverage_image(18, 18, d);
            for j in 0..18 {
                for i in 0..18 {
                    let err = (img[j * 18 + i] - quadrature(&d, i, j)).abs();
                    worst = worst.max(err);
                    assert!(err < 1e-12, "{d:?} ({i},{j}): {err:e}");
                }
            }
        }
        println!("largest difference to quadrature: {worst:.2e}");
    }

    #[test]
    fn symmetric_configurations() {
        // Centre on a pixel centre: 8-fold symmetry.
        let img = coverage_image(21, 21, disc(10.0, 10.0, 4.3, 1.0));
        for j in 0..21usize {
            for i in 0..21usize {
                let v = img[j * 21 + i];
                for (a, b) in [(20 - i, j), (i, 20 - j), (j, i)] {
                    assert!((v - img[b * 21 + a]).abs() < 1e-13);
                }
            }
        }
        // Centre on a pixel corner: the four pixels around it are equal.
        let img = coverage_image(20, 20, disc(9.5, 9.5, 0.8, 1.0));
        let v = img[9 * 20 + 9];
        for idx in [9 * 20 + 10, 10 * 20 + 9, 10 * 20 + 10] {
            assert!((img[idx] - v).abs() < 1e-15);
        }
        assert!((4.0 * v - PI * 0.64).abs() < 1e-13);
    }

    /// Length of the chord of `d` on the segment `{x} x [y0, y1]`.
    fn edge_length(d: &Disc, x: f64, y0: f64, y1: f64) -> f64 {
        let h2 = d.radius * d.radius - (x - d.centre.x).powi(2);
        if h2 <= 0.0 {
            return 0.0;
        }
        let s = h2.sqrt();
        ((d.centre.y + s).min(y1) - (d.centre.y - s).max(y0)).max(0.0)
    }

    /// Exact d(coverage)/d(cx) of every pixel: L(x0) - L(x1) over the pixel's left and
    /// right edges (moving the disc right is moving the pixel left).
    fn coverage_dx(width: usize, height: usize, d: &Disc) -> Vec<f64> {
        let mut out = vec![0.0; width * height];
        for j in 0..height {
            for i in 0..width {
                let (x0, y0) = (i as f64 - 0.5, j as f64 - 0.5);
                out[j * width + i] =
                    edge_length(d, x0, y0, y0 + 1.0) - edge_length(d, x0 + 1.0, y0, y0 + 1.0);
            }
        }
        out
    }

    #[test]
    fn centre_derivative_is_smooth_and_exact() {
        let step = 1e-4;
        // Circles kept >= 0.13 px from tangency with pixel edges, where the area is only
        // C^1 (its second derivative has a square-root singularity).
        for base in [
            disc(7.21, 6.77, 3.13, 1.0),
            disc(7.0, 7.0, 2.37, 1.0),
            disc(6.52, 7.49, 0.83, 1.0),
        ] {
            let plus = coverage_image(
                15,
                15,
                Disc {
                    centre: base.centre + nalgebra::Vector2::new(step, 0.0),
                    ..base
                },
            );
            let minus = coverage_image(
                15,
                15,
                Disc {
                    centre: base.centre - nalgebra::Vector2::new(step, 0.0),
                    ..base
                },
            );
            let want = coverage_dx(15, 15, &base);
            for (idx, w) in want.iter().enumerate() {
                let fd = (plus[idx] - minus[idx]) / (2.0 * step);
                assert!((fd - w).abs() < 1e-6, "{base:?} pixel {idx}: {fd} vs {w}");
            }
        }
    }

    #[test]
    fn blurred_image_derivative_by_finite_differences() {
        // What the Fisher-information code does: central differences of render_ideal.
        let (w, h, amp, step) = (24usize, 20usize, 200.0, 1e-4);
        let base = disc(11.3, 9.71, 3.95, amp); // >= 0.15 px from tangency
        let scene = |d: Disc| SpotScene::new(w as u32, h as u32).disc(d);
        let shift = nalgebra::Vector2::new(step, 0.0);
        let plus = render_ideal(&scene(Disc {
            centre: base.centre + shift,
            ..base
        }))
        .unwrap();
        let minus = render_ideal(&scene(Disc {
            centre: base.centre - shift,
            ..base
        }))
        .unwrap();
        let dcov: Vec<f64> = coverage_dx(w, h, &base).iter().map(|v| amp * v).collect();
        let want = full_frame_blur(&dcov, w, h, &gaussian_kernel(0.8, 1000));
        let mut worst: f64 = 0.0;
        for (idx, wv) in want.iter().enumerate() {
            let fd = (plus[idx] - minus[idx]) / (2.0 * step);
            worst = worst.max((fd - wv).abs());
        }
        println!("blurred derivative, largest FD error: {worst:.2e} DN/px (amplitude {amp})");
        assert!(worst < 1e-6 * amp);
    }

    #[test]
    fn partially_outside_disc_is_clipped() {
        // Disc centred on the top-left pixel centre: only the part with x >= -0.5 and
        // y >= -0.5 is on the sensor.
        let d = disc(0.0, 0.0, 3.0, 1.0);
        let img = coverage_image(10, 10, d);
        let sum = kahan_sum(&img);
        let want = circle_rect_area(-0.5, 20.0, -0.5, 20.0, 3.0);
        assert!((sum - want).abs() < 1e-12);
        // Far outside: nothing, no panic.
        let img = coverage_image(10, 10, disc(-50.0, 4.0, 3.0, 1.0));
        assert!(img.iter().all(|&v| v == 0.0));
        let img = coverage_image(10, 10, disc(1e11, -1e11, 1e3, 1.0));
        assert!(img.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn kernel_is_normalised_and_symmetric() {
        for sigma in [0.3, 0.8, 1.7, 5.0] {
            let k = gaussian_kernel(sigma, 1000);
            let half = (4.0 * sigma).ceil() as usize;
            assert_eq!(k.len(), 2 * half + 1);
            assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            for m in 0..=half {
                assert_eq!(k[half + m], k[half - m]);
            }
            // Pixel integral of the Gaussian.
            let total = erf((half as f64 + 0.5) / (sigma * 2f64.sqrt()));
            let want = erf(0.5 / (sigma * 2f64.sqrt())) / total;
            assert!((k[half] - want).abs() < 1e-15);
        }
        // Capped kernel (tiny image) keeps the true taps.
        let k = gaussian_kernel(3.0, 2);
        let full = gaussian_kernel(3.0, 1000);
        assert_eq!(k.len(), 5);
        for m in 0..5 {
            assert!((k[m] - full[12 - 2 + m]).abs() < 1e-15);
        }
    }

    #[test]
    fn blur_preserves_flux_far_from_border() {
        for sigma in [0.5, 0.8, 2.3] {
            let (r, amp) = (4.2, 100.0);
            let scene = SpotScene::new(64, 48)
                .background(0.0)
                .blur_sigma(sigma)
                .disc(disc(30.37, 22.81, r, amp));
            let img = render_ideal(&scene).unwrap();
            let sum = kahan_sum(&img);
            assert!(
                (sum - amp * PI * r * r).abs() < 1e-9,
                "sigma {sigma}: {}",
                sum - amp * PI * r * r
            );
        }
    }

    /// Zero-padded full-frame separable convolution, for reference.
    fn full_frame_blur(src: &[f64], width: usize, height: usize, kernel: &[f64]) -> Vec<f64> {
        let half = kernel.len() as isize / 2;
        let mut tmp = vec![0.0; src.len()];
        for y in 0..height {
            for x in 0..width {
                let mut acc = 0.0;
                for t in -half..=half {
                    let xs = x as isize - t;
                    if xs >= 0 && (xs as usize) < width {
                        acc += kernel[(t + half) as usize] * src[y * width + xs as usize];
                    }
                }
                tmp[y * width + x] = acc;
            }
        }
        let mut out = vec![0.0; src.len()];
        for y in 0..height {
            for x in 0..width {
                let mut acc = 0.0;
                for t in -half..=half {
                    let ys = y as isize - t;
                    if ys >= 0 && (ys as usize) < height {
                        acc += kernel[(t + half) as usize] * tmp[ys as usize * width + x];
                    }
                }
                out[y * width + x] = acc;
            }
        }
        out
    }

    #[test]
    fn local_blur_equals_full_frame_blur() {
        let (w, h) = (30usize, 20usize);
        let discs = [
            disc(1.2, 2.7, 3.3, 50.0),
            disc(27.9, 18.4, 2.1, 80.0),
            disc(15.0, 10.0, 4.0, 20.0),
            disc(16.0, 12.0, 1.5, 30.0),
        ];
        for sigma in [0.8, 1.9] {
            let mut scene = SpotScene::new(w as u32, h as u32)
                .background(5.0)
                .blur_sigma(sigma);
            let mut coverage = vec![0.0; w * h];
            for d in discs {
                scene = scene.disc(d);
                let c = coverage_image(w as u32, h as u32, d);
                for (acc, v) in coverage.iter_mut().zip(c) {
                    *acc += d.amplitude * v;
                }
            }
            let want = full_frame_blur(&coverage, w, h, &gaussian_kernel(sigma, 1000));
            let got = render_ideal(&scene).unwrap();
            for (g, wv) in got.iter().zip(&want) {
                assert!((g - 5.0 - wv).abs() < 1e-11);
            }
        }
    }

    #[test]
    fn no_blur_is_amplitude_times_coverage_plus_background() {
        let d = disc(6.3, 5.8, 2.7, 40.0);
        let img = render_ideal(
            &SpotScene::new(14, 12)
                .blur_sigma(0.0)
                .background(12.0)
                .disc(d),
        )
        .unwrap();
        let cov = coverage_image(14, 12, d);
        for (v, c) in img.iter().zip(&cov) {
            assert!((v - (12.0 + 40.0 * c)).abs() < 1e-12);
        }
    }

    fn perspective() -> Matrix3<f64> {
        // Camera looking obliquely at a plane in millimetres.
        Matrix3::new(
            800.0, 120.0, 20_000.0, -60.0, 700.0, 15_000.0, 0.05, 0.12, 100.0,
        )
    }

    #[test]
    fn plane_disc_under_similarity_matches_image_disc() {
        // image = 4 * plane + (10, 12): a plane disc of radius 2 is an image disc of
        // radius 8 centred at 4 * (3, 2) + (10, 12).
        let h = Matrix3::new(4.0, 0.0, 10.0, 0.0, 4.0, 12.0, 0.0, 0.0, 1.0);
        let scene = SpotScene::new(48, 40)
            .background(0.0)
            .blur_sigma(0.0)
            .supersample(64)
            .image_from_plane(h)
            .plane_disc(PlaneDisc {
                centre: Point2::new(3.0, 2.0),
                radius: 2.0,
                amplitude: 1.0,
            });
        let got = render_ideal(&scene).unwrap();
        let want = coverage_image(48, 40, disc(22.0, 20.0, 8.0, 1.0));
        let sum = kahan_sum(&got);
        assert!((sum - PI * 64.0).abs() < 0.02, "{sum}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 0.02);
            assert_eq!(*w == 1.0, *g == 1.0);
        }
        // Neither the sign nor the scale of the homography matters.
        let mut flipped = scene.clone();
        flipped.image_from_plane = Some(-h);
        assert_eq!(render_ideal(&flipped).unwrap(), got);
        flipped.image_from_plane = Some(h * 3e-3);
        let scaled = render_ideal(&flipped).unwrap();
        let changed = scaled.iter().zip(&got).filter(|(a, b)| a != b).count();
        assert!(changed <= 2, "{changed}");
    }

    fn shoelace_area(h: &Matrix3<f64>, d: &PlaneDisc, n: usize) -> (f64, Vec<Point2<f64>>) {
        let pts: Vec<Point2<f64>> = (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                let p = h * Vector3::new(
                    d.centre.x + d.radius * t.cos(),
                    d.centre.y + d.radius * t.sin(),
                    1.0,
                );
                Point2::new(p.x / p.z, p.y / p.z)
            })
            .collect();
        let mut area = 0.0;
        for k in 0..n {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            area += a.x * b.y - b.x * a.y;
        }
        (0.5 * area.abs(), pts)
    }

    #[test]
    fn perspective_plane_disc_area_and_bounds() {
        let h = perspective();
        let d = PlaneDisc {
            centre: Point2::new(5.0, 3.0),
            radius: 3.0,
            amplitude: 1.0,
        };
        let (want_area, boundary) = shoelace_area(&h, &d, 20_000);
        let map = PlaneMap::new(&h).unwrap();
        let (x_lo, x_hi, y_lo, y_hi) = map.disc_image_bounds(&d, 0).unwrap();
        let eps = 1e-9 * (x_hi - x_lo);
        for p in &boundary {
            assert!(
                p.x >= x_lo - eps && p.x <= x_hi + eps && p.y >= y_lo - eps && p.y <= y_hi + eps
            );
        }
        // The box is tight.
        let max_x = boundary.iter().map(|p| p.x).fold(f64::MIN, f64::max);
        let min_y = boundary.iter().map(|p| p.y).fold(f64::MAX, f64::min);
        assert!((max_x - x_hi).abs() < 1e-4 && (min_y - y_lo).abs() < 1e-4);

        let scene = SpotScene::new(400, 300)
            .background(0.0)
            .blur_sigma(0.0)
            .supersample(32)
            .image_from_plane(h)
            .plane_disc(d);
        let img = render_ideal(&scene).unwrap();
        let sum = kahan_sum(&img);
        assert!(want_area > 100.0);
        assert!(
            (sum - want_area).abs() < 2e-3 * want_area,
            "{sum} vs {want_area}"
        );
        // Nothing outside the padded box.
        for (idx, &v) in img.iter().enumerate() {
            if v != 0.0 {
                let (i, j) = ((idx % 400) as f64, (idx / 400) as f64);
                assert!(i + 0.5 >= x_lo && i - 0.5 <= x_hi && j + 0.5 >= y_lo && j - 0.5 <= y_hi);
            }
        }
    }

    #[test]
    fn plane_fast_path_matches_full_supersampling() {
        let h = perspective();
        let map = PlaneMap::new(&h).unwrap();
        for d in [
            PlaneDisc {
                centre: Point2::new(5.0, 3.0),
                radius: 3.0,
                amplitude: 1.0,
            },
            PlaneDisc {
                centre: Point2::new(-20.0, 15.0),
                radius: 0.4,
                amplitude: 1.0,
            },
        ] {
            let (x_lo, x_hi, y_lo, y_hi) = map.disc_image_bounds(&d, 0).unwrap();
            let bbox = PixelBox::covering(x_lo - 1.0, x_hi + 1.0, y_lo - 1.0, y_hi + 1.0, 400, 300)
                .unwrap();
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            plane_disc_coverage(&map, &d, &bbox, 16, true, &mut fast);
            plane_disc_coverage(&map, &d, &bbox, 16, false, &mut slow);
            assert_eq!(fast, slow);
            assert!(fast.iter().any(|&v| v > 0.0));
        }
    }

    #[test]
    fn plane_disc_errors() {
        let pd = PlaneDisc {
            centre: Point2::new(0.0, 0.0),
            radius: 1.0,
            amplitude: 10.0,
        };
        let base = SpotScene::new(32, 32).plane_disc(pd);
        assert!(matches!(
            render_ideal(&base),
            Err(RenderError::InvalidHomography { .. })
        ));
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            render_ideal(&base.clone().image_from_plane(singular)),
            Err(RenderError::InvalidHomography { .. })
        ));
        let mut nan = Matrix3::identity();
        nan[(0, 1)] = f64::NAN;
        assert!(matches!(
            render_ideal(&base.clone().image_from_plane(nan)),
            Err(RenderError::InvalidHomography { .. })
        ));
        // The vanishing line x = 0.5 of the plane cuts the disc.
        let horizon = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -0.5);
        assert_eq!(
            render_ideal(&base.clone().image_from_plane(horizon)),
            Err(RenderError::BeyondHorizon { index: 0 })
        );
        // Moving the disc away from the vanishing line fixes it.
        let far = SpotScene::new(32, 32)
            .image_from_plane(horizon)
            .plane_disc(PlaneDisc {
                centre: Point2::new(3.0, 0.0),
                ..pd
            });
        assert!(render_ideal(&far).is_ok());
    }

    #[test]
    fn parameter_validation() {
        let ok = SpotScene::new(16, 16).disc(disc(8.0, 8.0, 2.0, 50.0));
        assert!(render_ideal(&ok).is_ok());
        let bad = [
            SpotScene::new(0, 16),
            SpotScene::new(16, 0),
            SpotScene::new(1 << 14, (1 << 12) + 1),
            ok.clone().background(-1.0),
            ok.clone().background(f64::NAN),
            ok.clone().blur_sigma(-0.1),
            ok.clone().blur_sigma(f64::INFINITY),
            ok.clone().noise_sigma(f64::NAN),
            ok.clone().max_value(0.0),
            ok.clone().max_value(f64::INFINITY),
            ok.clone().supersample(0),
            ok.clone().disc(disc(1.0, 1.0, -1.0, 1.0)),
            ok.clone().disc(disc(1.0, 1.0, f64::NAN, 1.0)),
            ok.clone().disc(disc(1.0, 1.0, 1.0, -3.0)),
            ok.clone().disc(disc(f64::INFINITY, 1.0, 1.0, 3.0)),
            ok.clone().plane_disc(PlaneDisc {
                centre: Point2::new(0.0, 0.0),
                radius: -1.0,
                amplitude: 1.0,
            }),
        ];
        for scene in bad {
            let err = render_ideal(&scene).unwrap_err();
            assert!(matches!(err, RenderError::InvalidParameter { .. }), "{err}");
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            assert!(render(&scene, &mut rng).is_err());
        }
        // 2^26 pixels exactly is allowed (not rendered here: just validated).
        assert!(validate(&SpotScene::new(1 << 13, 1 << 13)).is_ok());
    }

    #[test]
    fn same_seed_same_frame() {
        let scene = SpotScene::new(64, 48)
            .disc(disc(20.3, 17.9, 5.0, 120.0))
            .disc(disc(44.0, 30.1, 3.0, 80.0));
        let a = render(&scene, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
        let b = render(&scene, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
        let c = render(&scene, &mut ChaCha8Rng::seed_from_u64(43)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(
            a.iter()
                .all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v))
        );
    }

    #[test]
    fn saturation_and_clamping() {
        let scene = SpotScene::new(40, 40)
            .background(3.0)
            .noise_sigma(5.0)
            .disc(disc(20.0, 20.0, 8.0, 1000.0));
        let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        assert_eq!(img[20 * 40 + 20], 255.0);
        assert!(img.iter().filter(|&&v| v == 255.0).count() > 100);
        assert!(img.contains(&0.0), "background 3 with noise 5 clamps at 0");
        assert!(
            img.iter()
                .all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v))
        );
        // A fractional ceiling is rounded down.
        let img = render(
            &scene.clone().max_value(100.7),
            &mut ChaCha8Rng::seed_from_u64(5),
        )
        .unwrap();
        assert_eq!(img.iter().copied().fold(0.0, f64::max), 100.0);
        // Without noise, render is the rounded ideal image.
        let quiet = scene.noise_sigma(0.0).max_value(4095.0);
        let ideal = render_ideal(&quiet).unwrap();
        let img = render(&quiet, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        for (a, b) in img.iter().zip(&ideal) {
            assert_eq!(*a, b.round());
        }
    }

    #[test]
    fn noise_statistics() {
        let scene = SpotScene::new(200, 200).background(100.0).noise_sigma(3.0);
        let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
        let n = img.len() as f64;
        let mean = img.iter().sum::<f64>() / n;
        let var = img.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        // Rounding adds 1/12 DN^2 of variance.
        let want_var = 9.0 + 1.0 / 12.0;
        assert!((mean - 100.0).abs() < 0.05, "{mean}");
        assert!((var / want_var - 1.0).abs() < 0.03, "{var}");
    }

    #[test]
    fn gray_conversions() {
        let scene = SpotScene::new(33, 21).disc(disc(16.2, 10.7, 6.0, 300.0));
        let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let g8 = to_gray8(&img, 33, 21).unwrap();
        let g16 = to_gray16(&img, 33, 21, 257.0).unwrap();
        assert_eq!((g16.width(), g16.height()), (33, 21));
        for (idx, v) in img.iter().enumerate() {
            let (x, y) = ((idx % 33) as u32, (idx / 33) as u32);
            assert_eq!(f64::from(g8.get_pixel(x, y)[0]), *v);
            assert_eq!(f64::from(g16.get_pixel(x, y)[0]), v * 257.0);
        }
        assert!(matches!(
            to_gray8(&img, 33, 20),
            Err(RenderError::LengthMismatch {
                expected: 660,
                got: 693
            })
        ));
        assert!(matches!(
            to_gray8(&[1.5], 1, 1),
            Err(RenderError::InvalidPixel { index: 0, .. })
        ));
        assert!(matches!(
            to_gray8(&[0.0, 256.0], 2, 1),
            Err(RenderError::InvalidPixel { index: 1, .. })
        ));
        assert!(matches!(
            to_gray8(&[f64::NAN], 1, 1),
            Err(RenderError::InvalidPixel { .. })
        ));
        assert!(to_gray16(&[1.0], 1, 1, 0.0).is_err());
        assert!(to_gray16(&[f64::INFINITY], 1, 1, 1.0).is_err());
        let g = to_gray16(&[-3.0, 1e9, 2.4], 3, 1, 1.0).unwrap();
        assert_eq!(g.into_raw(), vec![0, 65535, 2]);
    }

    #[test]
    fn timing_1024x768_seven_discs() {
        let mut scene = SpotScene::new(1024, 768);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for k in 0..7 {
            scene = scene.disc(disc(
                100.0 + 130.0 * k as f64 + rng.random_range(0.0..1.0),
                200.0 + 50.0 * k as f64 + rng.random_range(0.0..1.0),
                8.0 + k as f64,
                150.0,
            ));
        }
        let runs = 10;
        let start = std::time::Instant::now();
        for _ in 0..runs {
            std::hint::black_box(render(&scene, &mut rng).unwrap());
        }
        let per_frame = start.elapsed() / runs;
        let start = std::time::Instant::now();
        for _ in 0..runs {
            std::hint::black_box(render_ideal(&scene).unwrap());
        }
        let ideal = start.elapsed() / runs;
        println!("1024x768, 7 discs: render {per_frame:?}, render_ideal {ideal:?} per frame");
    }
}

#[cfg(test)]
mod lens_tests {
    use super::*;
    use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};

    fn scene(lens: Option<Camera>) -> SpotScene {
        let h = Matrix3::new(2.5, 0.1, 300.0, -0.05, 2.4, 200.0, 1e-5, 2e-5, 1.0);
        let mut s = SpotScene::new(640, 480)
            .image_from_plane(h)
            .plane_disc(PlaneDisc {
                centre: Point2::new(100.0, 90.0),
                radius: 3.0,
                amplitude: 200.0,
            });
        if let Some(c) = lens {
            s = s.lens(c);
        }
        s
    }

    #[test]
    fn an_undistorting_lens_changes_nothing_and_a_distorting_one_moves_the_disc() {
        let k = Intrinsics::new(800.0, 800.0, 0.0, 319.5, 239.5).unwrap();
        let plain = render_ideal(&scene(None)).unwrap();
        let none = render_ideal(&scene(Some(Camera::new(k, Distortion::none())))).unwrap();
        let diff = plain
            .iter()
            .zip(&none)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-9, "{diff}");
        let barrel = Distortion::from_opencv(&[-0.3, 0.0, 0.0, 0.0]).unwrap();
        let bent = render_ideal(&scene(Some(Camera::new(k, barrel)))).unwrap();
        // Barrel distortion pulls the disc towards the principal point; flux is kept to
        // within the area change of the distortion.
        let centroid = |img: &[f64]| {
            let (mut s, mut sx) = (0.0, 0.0);
            for (i, v) in img.iter().enumerate() {
                let v = v - 12.0;
                s += v;
                sx += v * (i % 640) as f64;
            }
            sx / s
        };
        let (c0, c1) = (centroid(&plain), centroid(&bent));
        // At ~(560, 410) px, r^2 ~ 0.13: a shift of about -0.3 * 0.13 * 240 = -10 px.
        assert!(c1 < c0 - 5.0 && (c0 - c1) < 20.0, "{c0} -> {c1}");
    }
}
