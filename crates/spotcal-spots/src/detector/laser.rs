//! Laser mode: one dominant, possibly speckled and blurred spot.
//!
//! Speckle makes the raw intensity useless for a local model, so the frame is smoothed
//! with a Gaussian first; the spot is the connected region around the smoothed maximum
//! above `background + fraction * (peak - background)`, and its centre the
//! background-subtracted centroid of the smoothed image over that region (the same rule
//! as the ISO 11146 practice of a centroid above a fraction of the maximum). A stripe or
//! gradient below that level does not enter.

use nalgebra::Point2;

use super::DetectorConfig;
use super::LaserConfig;
use crate::background::{Background, median};
use crate::contour::Placement;
use crate::frame::{FrameView, Pixel};
use crate::spot::{CentreMethod, Spot};

/// Separable Gaussian smoothing into an f64 buffer (edges clamped).
fn smooth<T: Pixel>(view: &FrameView<'_, T>, sigma: f64) -> Vec<f64> {
    let (w, h) = (view.width(), view.height());
    let src: Vec<f64> = view.data().iter().map(|&v| v.into()).collect();
    if sigma <= 0.0 {
        return src;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * src[y * w + clamp(x as isize + j as isize - r, w)];
            }
            tmp[y * w + x] = acc;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * tmp[clamp(y as isize + j as isize - r, h) * w + x];
            }
            out[y * w + x] = acc;
        }
    }
    out
}

pub(super) fn detect<T: Pixel>(
    view: &FrameView<'_, T>,
    bg: &Background,
    cfg: &DetectorConfig,
    laser: &LaserConfig,
) -> Option<Spot> {
    let (w, h) = (view.width(), view.height());
    let mut levels = bg.levels.clone();
    let background = median(&mut levels);
    let sm = smooth(view, laser.smoothing_sigma);
    let (imax, peak) = sm
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, &v)| {
            if v > bv { (i, v) } else { (bi, bv) }
        });
    let amplitude = peak - background;
    let k = match cfg.threshold {
        super::Threshold::Auto { k_sigma } => k_sigma,
        _ => 5.0,
    };
    // Smoothing lowers the noise; compare against the raw noise to stay conservative.
    if !(amplitude > k * bg.noise) {
        return None;
    }
    let level = background + laser.fraction * amplitude;
    // Flood fill (8-connected) from the peak.
    let mut inside = vec![false; w * h];
    let mut stack = vec![imax];
    inside[imax] = true;
    let (mut area, mut sw, mut sx, mut sy) = (0usize, 0.0, 0.0, 0.0);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    let mut saturated = false;
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        area += 1;
        let d = sm[i] - background;
        sw += d;
        sx += d * x as f64;
        sy += d * y as f64;
        saturated |= view.get(x, y) >= T::MAX;
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        for dy in -1isize..=1 {
            for dx in -1isize..=1 {
                let (nx, ny) = (x as isize + dx, y as isize + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if !inside[j] && sm[j] > level {
                    inside[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    if area < cfg.min_area || area > cfg.max_area || !(sw > 0.0) {
        return None;
    }
    let centre = Point2::new(sx / sw, sy / sw);
    let touches_border = x0 == 0 || y0 == 0 || x1 == w - 1 || y1 == h - 1;
    let (contour, ellipse) = if cfg.contours {
        let (ww, wh) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut sub = Vec::with_capacity(ww * wh);
        for y in y0..=y1 {
            sub.extend(sm[y * w + x0..=y * w + x1].iter().map(|v| v - background));
        }
        super::half_level_outline(
            &sub,
            Placement {
                width: ww,
                height: wh,
                stride: ww,
                offset: [0, 0],
                origin: Point2::new(x0 as f64, y0 as f64),
            },
            0.5 * amplitude,
            &mut super::Outline::default(),
        )
    } else {
        (Vec::new(), None)
    };
    let radius = ellipse
        .as_ref()
        .map(|e| (e.semi_major * e.semi_minor).sqrt())
        .unwrap_or_else(|| (area as f64 / std::f64::consts::PI).sqrt());
    Some(Spot {
        centre,
        centre_std: None,
        method: CentreMethod::Laser,
        centroid: centre,
        area,
        bbox: [x0, y0, x1, y1],
        peak: view.get(imax % w, imax / w),
        background,
        amplitude,
        flux: sw,
        radius,
        edge_width: None,
        saturated,
        touches_border,
        contour,
        ellipse,
    })
}
