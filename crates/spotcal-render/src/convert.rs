//! Rendered frames to 8- and 16-bit images.

use crate::error::{RenderError, invalid};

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
