//! The image-formation pipeline: coverage of every spot, blurred and accumulated, plus
//! the background ([`render_ideal`]); read noise, quantisation and saturation on top
//! ([`render`]).

use nalgebra::Point2;
use rand::{Rng, RngExt};
use rand_distr::Normal;

use crate::blur::{accumulate, gaussian_kernel};
use crate::conic_blur::{accumulate_plane_conic, accumulate_plane_conic_lens};
use crate::coverage::disc_coverage;
use crate::error::{RenderError, invalid};
use crate::lens::distorted_bounds;
use crate::pixel_box::PixelBox;
use crate::scene::{SpotScene, validate};

/// The noise-free, unquantised expected image of `scene`: row-major, `width * height`
/// values in DN (see the [crate documentation](crate) for the model).
///
/// # Errors
///
/// [`RenderError::InvalidParameter`] for an invalid scene parameter or spot,
/// [`RenderError::InvalidHomography`] if there are plane discs but no homography, or the
/// homography is non-finite or singular, and [`RenderError::BeyondHorizon`] if the image
/// of a plane disc is not bounded.
///
/// # Example
///
/// The [crate-level quick start](crate) renders a disc and checks its flux.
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
        // Plane discs: the blurred ellipse integrated row by row (`conic_blur`), light
        // from parts of a disc off the sensor included.
        let reach = 4.0 * scene.blur_sigma + 2.0;
        let on_sensor = |x_lo: f64, x_hi: f64, y_lo: f64, y_hi: f64| {
            x_hi + reach >= -0.5
                && x_lo - reach <= width as f64 - 0.5
                && y_hi + reach >= -0.5
                && y_lo - reach <= height as f64 - 0.5
        };
        for (index, disc) in scene.plane_discs.iter().enumerate() {
            if disc.radius == 0.0 || disc.amplitude == 0.0 {
                continue;
            }
            let (x_lo, x_hi, y_lo, y_hi) = map.disc_image_bounds(disc, index)?;
            match &scene.lens {
                None => {
                    if !on_sensor(x_lo, x_hi, y_lo, y_hi) {
                        continue;
                    }
                    accumulate_plane_conic(
                        &map.plane_from_image,
                        &disc.centre,
                        disc.radius,
                        (y_lo, y_hi),
                        scene.supersample,
                        disc.amplitude,
                        scene.blur_sigma,
                        &mut image,
                        width,
                        height,
                    );
                }
                Some(cam) => {
                    let (dx_lo, dx_hi, dy_lo, dy_hi) = distorted_bounds(map, disc, cam);
                    // 2 px of margin for the outline's curvature between its 64 points.
                    if !on_sensor(dx_lo - 2.0, dx_hi + 2.0, dy_lo - 2.0, dy_hi + 2.0) {
                        continue;
                    }
                    let distort = |u: f64, v: f64| {
                        let x = cam.intrinsics.normalized_from_pixel(&Point2::new(u, v));
                        let p = cam
                            .intrinsics
                            .pixel_from_normalized(&cam.distortion.distort(&x));
                        (p.x.is_finite() && p.y.is_finite()).then_some(p)
                    };
                    accumulate_plane_conic_lens(
                        &map.plane_from_image,
                        &disc.centre,
                        disc.radius,
                        (y_lo, y_hi),
                        scene.supersample,
                        disc.amplitude,
                        scene.blur_sigma,
                        distort,
                        &mut image,
                        width,
                        height,
                    );
                }
            }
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
///
/// # Example
///
/// The [crate-level quick start](crate) renders a noisy 8-bit frame from a seed.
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
