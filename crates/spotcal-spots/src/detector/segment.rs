//! Segmentation: per-tile thresholds applied row by row (with vectorised skips of rows
//! and tiles that hold no spot) into 8-connected components, and Otsu's global threshold.

use crate::background::Background;
use crate::components::{Component, Run, label};
use crate::frame::{FrameView, Pixel};

/// Threshold the frame against per-tile thresholds and label it.
pub(super) fn segment<T: Pixel>(
    view: &FrameView<'_, T>,
    bg: &Background,
    thr: &[f64],
) -> Vec<Component> {
    let (w, tile) = (view.width(), bg.tile);
    // Thresholds in the pixels' own integer domain: `v > t` iff `v > floor(t)`. A
    // negative threshold makes every pixel foreground (`None`).
    let thr_px: Vec<Option<T>> = thr.iter().map(|&t| T::floor_of(t)).collect();
    // The lowest threshold of each row of tiles (None if any is negative).
    let row_min: Vec<Option<T>> = (0..bg.rows)
        .map(|ty| {
            let row = &thr_px[ty * bg.cols..(ty + 1) * bg.cols];
            row.iter().try_fold(None, |m: Option<T>, t| {
                t.map(|t| Some(m.map_or(t, |m| m.min(t))))
            })?
        })
        .collect();
    label(view.height(), |y, out| {
        let row = view.row(y);
        let ty = (y / tile).min(bg.rows - 1);
        // Fast path: most rows hold no spot at all; one vectorised max tells.
        if let Some(t) = row_min[ty]
            && seg_max(row).is_none_or(|m| m <= t)
        {
            return;
        }
        let mut start: Option<usize> = None;
        for tx in 0..bg.cols {
            let (x0, x1) = (tx * tile, ((tx + 1) * tile).min(w));
            let seg = &row[x0..x1];
            let t = thr_px[ty * bg.cols + tx];
            // Within a row that holds a spot, skip the tiles that do not.
            if let Some(t) = t
                && start.is_none()
                && seg_max(seg).is_none_or(|m| m <= t)
            {
                continue;
            }
            for (x, &v) in seg.iter().enumerate() {
                let fg = t.is_none_or(|t| v > t);
                match (fg, start) {
                    (true, None) => start = Some(x0 + x),
                    (false, Some(s)) => {
                        out.push(Run {
                            y,
                            x0: s,
                            x1: x0 + x,
                        });
                        start = None;
                    }
                    _ => {}
                }
            }
        }
        if let Some(s) = start {
            out.push(Run { y, x0: s, x1: w });
        }
    })
}

/// Largest value of a slice, in 16 independent lanes so that it vectorises.
#[inline]
fn seg_max<T: Pixel>(seg: &[T]) -> Option<T> {
    let first = *seg.first()?;
    let mut lanes = [first; 16];
    let mut chunks = seg.chunks_exact(16);
    for c in &mut chunks {
        for k in 0..16 {
            lanes[k] = lanes[k].max(c[k]);
        }
    }
    // Fold the lanes pairwise (a fixed tree the compiler keeps in registers), then the tail.
    for half in [8, 4, 2, 1] {
        for k in 0..half {
            lanes[k] = lanes[k].max(lanes[k + half]);
        }
    }
    let mut m = lanes[0];
    for &v in chunks.remainder() {
        m = m.max(v);
    }
    Some(m)
}

/// Otsu's threshold over the sub-sampled pixels (256 bins between their min and max).
pub(super) fn otsu<T: Pixel>(view: &FrameView<'_, T>, step: usize) -> f64 {
    let mut vals = Vec::new();
    for y in (0..view.height()).step_by(step) {
        for x in (0..view.width()).step_by(step) {
            vals.push(view.get(x, y));
        }
    }
    let (lo, hi) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(hi > lo) {
        return hi;
    }
    let bins = 256usize;
    let width = (hi - lo) / bins as f64;
    let mut hist = vec![0f64; bins];
    for v in &vals {
        let b = (((v - lo) / width) as usize).min(bins - 1);
        hist[b] += 1.0;
    }
    let total: f64 = hist.iter().sum();
    let sum_all: f64 = hist.iter().enumerate().map(|(i, c)| i as f64 * c).sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0, 0.0, -1.0, 0usize);
    for (t, c) in hist.iter().enumerate() {
        w0 += c;
        sum0 += t as f64 * c;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    lo + (best_t + 1) as f64 * width
}
