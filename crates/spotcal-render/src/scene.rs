//! The scene: spots in image or plane coordinates, the camera's blur, noise and
//! ceiling, with the checks every parameter passes before anything is rendered.

use nalgebra::{Matrix3, Point2};

use crate::error::{RenderError, invalid};
use crate::plane::PlaneMap;

/// Largest number of pixels (`width * height`) a scene may have: 2^26.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Largest accepted [`SpotScene::supersample`] (quadrature rows per pixel).
pub const MAX_SUPERSAMPLE: usize = 1024;

/// Largest accepted magnitude of a spot's centre coordinates and radius (in the units of
/// its coordinate system: pixels for a [`Disc`], plane units for a [`PlaneDisc`]).
pub const MAX_COORDINATE: f64 = 1e12;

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
    /// Saturation ceiling in DN (`> 0`); [`crate::render`] clamps to `floor(max_value)`.
    /// Default 255.0.
    pub max_value: f64,
    /// Discs given in image coordinates. Default empty.
    pub discs: Vec<Disc>,
    /// Discs given on the plane of [`SpotScene::image_from_plane`]. Default empty.
    pub plane_discs: Vec<PlaneDisc>,
    /// Homography from plane to image coordinates, required when
    /// [`SpotScene::plane_discs`] is not empty. Default `None`.
    pub image_from_plane: Option<Matrix3<f64>>,
    /// Quadrature density for plane discs (`1..=1024`): rows per pixel of the image
    /// ellipse's height, and (through a lens) Gauss-Legendre segments of at most
    /// `16 / supersample` px (and the PSF's sigma) along each row. Default 16 (the pixels' error was measured at
    /// 1e-8 of the amplitude and less, `spotcal-testkit`'s `renderers_agree` test).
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

    /// Sets the quadrature density for plane discs (see [`SpotScene::supersample`]).
    #[must_use]
    pub fn supersample(mut self, supersample: usize) -> Self {
        self.supersample = supersample;
        self
    }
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
pub(crate) fn validate(scene: &SpotScene) -> Result<Option<PlaneMap>, RenderError> {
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
