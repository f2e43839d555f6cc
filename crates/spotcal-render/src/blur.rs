//! The point-spread function: a separable Gaussian whose taps are pixel integrals,
//! applied locally around each spot (equivalent to a zero-padded full-frame blur).

use crate::erf::{erf, erfc};
use crate::pixel_box::PixelBox;

/// Adds `amplitude * local` (values of the pixels of `bbox`, row-major), blurred with
/// `kernel` (taps `-h..=h`, or no blur), to `image`. Equivalent to a zero-padded
/// full-frame separable convolution of the spot's coverage image.
pub(crate) fn accumulate(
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
pub(crate) fn gaussian_kernel(sigma: f64, max_half: usize) -> Vec<f64> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
