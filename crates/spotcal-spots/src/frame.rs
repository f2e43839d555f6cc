//! Grayscale frames at their native bit depth.
//!
//! Spots are measured in the digital numbers (DN) of the input: 16-bit images are never
//! crushed to 8 bits. Colour images are converted to luma (Rec. 709 weights, `image`'s
//! `to_luma8` / `to_luma16`), keeping their depth.

use image::DynamicImage;

use crate::{Result, SpotsError};

/// Pixel types the detector works on directly.
pub trait Pixel: Copy + Ord + Into<f64> + Send + Sync + 'static {
    /// Largest representable value (saturation level).
    const MAX: f64;
    /// `MAX - self`: turns dark discs on a bright ground into bright spots.
    fn invert(self) -> Self;
    /// The largest pixel value `<= v` (saturating at 0 and MAX); `None` when `v < 0`.
    /// For integer pixels `p > v` exactly when `p > floor_of(v)`.
    fn floor_of(v: f64) -> Option<Self>;
    /// The `lo`-th and `hi`-th smallest values (0-based, `lo <= hi < values.len()`);
    /// `values` may be reordered. By selection; 8-bit pixels count instead.
    fn order_statistics(values: &mut [Self], lo: usize, hi: usize) -> (Self, Self) {
        let h = *values.select_nth_unstable(hi).1;
        let l = if lo < hi {
            *values[..hi].select_nth_unstable(lo).1
        } else {
            h
        };
        (l, h)
    }
}

impl Pixel for u8 {
    const MAX: f64 = 255.0;
    fn invert(self) -> Self {
        u8::MAX - self
    }
    fn floor_of(v: f64) -> Option<Self> {
        // `as` saturates: values above 255 give 255, NaN gives 0 (and is excluded here).
        (v >= 0.0).then(|| v.floor() as u8)
    }
    fn order_statistics(values: &mut [Self], lo: usize, hi: usize) -> (Self, Self) {
        // A 256-bin count beats selection on the ~64 samples of a background tile.
        let mut counts = [0u32; 256];
        for &v in values.iter() {
            counts[v as usize] += 1;
        }
        let (mut seen, mut l, mut found_l) = (0usize, 0u8, false);
        for (value, &c) in counts.iter().enumerate() {
            seen += c as usize;
            if !found_l && seen > lo {
                l = value as u8;
                found_l = true;
            }
            if seen > hi {
                return (l, value as u8);
            }
        }
        // Unreachable for hi < len: the counts sum to len. Fall back to the maximum.
        (l, u8::MAX)
    }
}

impl Pixel for u16 {
    const MAX: f64 = 65535.0;
    fn invert(self) -> Self {
        u16::MAX - self
    }
    fn floor_of(v: f64) -> Option<Self> {
        (v >= 0.0).then(|| v.floor() as u16)
    }
}

/// A borrowed row-major grayscale image.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a, T: Pixel> {
    data: &'a [T],
    width: usize,
    height: usize,
}

impl<'a, T: Pixel> FrameView<'a, T> {
    /// Wrap a row-major buffer; errors if `data.len() != width * height`.
    pub fn new(data: &'a [T], width: usize, height: usize) -> Result<Self> {
        let expected = width.checked_mul(height).ok_or(SpotsError::BufferSize {
            expected: usize::MAX,
            got: data.len(),
        })?;
        if data.len() != expected {
            return Err(SpotsError::BufferSize {
                expected,
                got: data.len(),
            });
        }
        Ok(Self {
            data,
            width,
            height,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    pub fn data(&self) -> &'a [T] {
        self.data
    }

    /// One row.
    #[inline]
    pub fn row(&self, y: usize) -> &'a [T] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// One pixel as f64.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f64 {
        self.data[y * self.width + x].into()
    }
}

/// An owned grayscale frame, 8 or 16 bits.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Frame {
    /// 8-bit pixels.
    Gray8 {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Row-major pixels.
        data: Vec<u8>,
    },
    /// 16-bit pixels.
    Gray16 {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Row-major pixels.
        data: Vec<u16>,
    },
}

impl Frame {
    /// Decode PNG, TIFF, PGM/PNM, BMP or JPEG bytes (format guessed from the content).
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        if let Some(reason) = truncated_jpeg(bytes) {
            return Err(SpotsError::Decode { reason });
        }
        let img = image::load_from_memory(bytes).map_err(|e| SpotsError::Decode {
            reason: e.to_string(),
        })?;
        Ok(Self::from_dynamic(img))
    }

    /// Convert a decoded image: 8-bit (and colour 8-bit) to `Gray8`, anything deeper to
    /// `Gray16`.
    pub fn from_dynamic(img: DynamicImage) -> Self {
        let (width, height) = (img.width() as usize, img.height() as usize);
        match img {
            DynamicImage::ImageLuma8(b) => Frame::Gray8 {
                width,
                height,
                data: b.into_raw(),
            },
            DynamicImage::ImageLumaA8(_)
            | DynamicImage::ImageRgb8(_)
            | DynamicImage::ImageRgba8(_) => Frame::Gray8 {
                width,
                height,
                data: img.to_luma8().into_raw(),
            },
            DynamicImage::ImageLuma16(b) => Frame::Gray16 {
                width,
                height,
                data: b.into_raw(),
            },
            other => Frame::Gray16 {
                width,
                height,
                data: other.to_luma16().into_raw(),
            },
        }
    }

    /// An 8-bit frame from raw pixels.
    pub fn gray8(width: usize, height: usize, data: Vec<u8>) -> Result<Self> {
        FrameView::new(&data, width, height)?;
        Ok(Frame::Gray8 {
            width,
            height,
            data,
        })
    }

    /// A 16-bit frame from raw pixels.
    pub fn gray16(width: usize, height: usize, data: Vec<u16>) -> Result<Self> {
        FrameView::new(&data, width, height)?;
        Ok(Frame::Gray16 {
            width,
            height,
            data,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        match self {
            Frame::Gray8 { width, .. } | Frame::Gray16 { width, .. } => *width,
        }
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        match self {
            Frame::Gray8 { height, .. } | Frame::Gray16 { height, .. } => *height,
        }
    }

    /// Bits per pixel: 8 or 16.
    pub fn bit_depth(&self) -> u32 {
        match self {
            Frame::Gray8 { .. } => 8,
            Frame::Gray16 { .. } => 16,
        }
    }

    /// Saturation level in DN.
    pub fn max_value(&self) -> f64 {
        match self {
            Frame::Gray8 { .. } => <u8 as Pixel>::MAX,
            Frame::Gray16 { .. } => <u16 as Pixel>::MAX,
        }
    }

    /// Pixel (x, y) in DN, `None` outside the frame.
    pub fn get(&self, x: usize, y: usize) -> Option<f64> {
        if x >= self.width() || y >= self.height() {
            return None;
        }
        let i = y * self.width() + x;
        Some(match self {
            Frame::Gray8 { data, .. } => data[i] as f64,
            Frame::Gray16 { data, .. } => data[i] as f64,
        })
    }
}

/// Why a JPEG stream is incomplete, if it is: its last scan (after the last SOS marker,
/// `FF DA`) must be closed by the end-of-image marker `FF D9`. The decoder fills a
/// truncated scan with grey and reports success (the first 1,500 of 18,750 bytes of a
/// photo decoded to a full 320 x 240 image with four spurious spots); inside entropy-coded
/// data every `FF` is stuffed (`FF 00`) or a restart marker, so `FF D9` after the last SOS
/// is the end of the image. Not a JPEG (no `FF D8` start): `None`.
fn truncated_jpeg(bytes: &[u8]) -> Option<String> {
    if !bytes.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    let Some(sos) = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]) else {
        return Some("JPEG without image data (no start-of-scan marker)".into());
    };
    let closed = bytes[sos..].windows(2).any(|w| w == [0xFF, 0xD9]);
    (!closed).then(|| {
        format!(
            "truncated JPEG: no end-of-image marker after the last scan ({} bytes)",
            bytes.len()
        )
    })
}
