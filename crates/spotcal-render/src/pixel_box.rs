//! Boxes of whole pixels covering a region of the image.

/// An inclusive, non-empty box of pixels inside the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelBox {
    pub(crate) x0: usize,
    pub(crate) y0: usize,
    pub(crate) width: usize,
    pub(crate) height: usize,
}

impl PixelBox {
    /// The pixels whose squares meet `[x_lo, x_hi] x [y_lo, y_hi]`, clipped to the image;
    /// `None` if none (or a bound is NaN).
    pub(crate) fn covering(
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
