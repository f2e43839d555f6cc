//! Robust background and noise estimates.
//!
//! The background is the median of each tile (default 64 x 64 px) over a sub-sampled grid
//! (every `step`-th pixel in x and y), so that spots covering less than half of a tile
//! do not move it; vignetting and gradients (star fields, uneven illumination) are
//! followed tile by tile. The noise is one global figure: `1.4826 MAD / sqrt(2)` of the
//! differences of horizontally adjacent pixels on the same grid, which is insensitive to
//! both the spots and smooth background structure (SExtractor's approach, simplified).
//! Tiles that spots crowd, or that lie inside a spot larger than a tile, are estimated
//! again without the spots' samples (`crate::crowded`, D32).

use crate::crowded::{Grid, uncrowd};
use crate::frame::{FrameView, Pixel};

/// A tiled background level and a global noise level, in DN.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Background {
    /// Tile side in pixels.
    pub tile: usize,
    /// Tiles per row.
    pub cols: usize,
    /// Tile rows.
    pub rows: usize,
    /// Median level per tile, row-major.
    pub levels: Vec<f64>,
    /// Robust spread per tile, DN: median minus the 15.87th percentile of the tile's
    /// samples, i.e. pixel noise plus background texture (floor texture, vignetting
    /// within a tile), unaffected by the spots above the background. Thresholds use the
    /// larger of this and [`Background::noise`].
    pub spread: Vec<f64>,
    /// Noise standard deviation per pixel, DN, quantisation included: the RMS of
    /// differences of horizontal neighbours (over sqrt 2) within a robust clipping level
    /// (floored at the quantisation noise 1/sqrt(12)).
    pub noise: f64,
}

impl Background {
    /// Estimate from a frame. `tile` >= 8 (clamped); `step` >= 1 is the sub-sampling.
    pub fn estimate<T: Pixel>(img: &FrameView<'_, T>, tile: usize, step: usize) -> Self {
        let tile = tile.max(8);
        let step = step.clamp(1, tile / 2);
        let (w, h) = (img.width(), img.height());
        let cols = w.div_ceil(tile).max(1);
        let rows = h.div_ceil(tile).max(1);
        let mut levels: Vec<f64> = Vec::with_capacity(cols * rows);
        let mut spread = Vec::with_capacity(cols * rows);
        // Samples stay in the pixel type: selecting integers is cheaper than f64.
        let mut buf: Vec<T> = Vec::with_capacity((tile / step + 1) * (tile / step + 1));
        // Differences of integer pixels are integers: select on i64, not f64.
        let mut diffs: Vec<i64> = Vec::with_capacity(w * h / (step * step) + 1);
        for ty in 0..rows {
            for tx in 0..cols {
                buf.clear();
                let (x0, y0) = (tx * tile, ty * tile);
                let (x1, y1) = ((x0 + tile).min(w), (y0 + tile).min(h));
                let mut y = y0 + step / 2;
                while y < y1 {
                    let row = img.row(y);
                    let mut x = x0 + step / 2;
                    while x < x1 {
                        buf.push(row[x]);
                        // Every fourth sample (about 3000 differences in a 1024 x 768 frame)
                        // is plenty for one global noise figure: its MAD is then good to ~2 %.
                        if x + 1 < w && (x / step + y / step).is_multiple_of(4) {
                            let (v, n): (f64, f64) = (row[x].into(), row[x + 1].into());
                            diffs.push((n - v) as i64);
                        }
                        x += step;
                    }
                    y += step;
                }
                if buf.is_empty() {
                    // A tile smaller than the sampling step: sample its corner.
                    buf.push(img.row(y0)[x0]);
                }
                // Spots only add to the upper side of a tile's histogram, so the spread
                // is read from the lower side: median minus the 15.87th percentile
                // (one sigma for a normal background), valid while spots cover less
                // than half of the tile (dense circle grids cover 30-45 %).
                let mid = buf.len() / 2;
                let k = (buf.len() as f64 * 0.158_7) as usize;
                let (lower, level) = T::order_statistics(&mut buf, k.min(mid), mid);
                let (lower, level): (f64, f64) = (lower.into(), level.into());

                levels.push(level);
                spread.push(level - lower);
            }
        }
        // A tile that spots dominate (a dense circle grid, a large spot) reads too high;
        // like SExtractor's BACK_FILTERSIZE = 3, replace each tile by the median of its
        // 3 x 3 neighbourhood when that is lower: spots only ever raise a tile.
        let levels_f = median_filter_3x3(&levels, cols, rows);
        let spread_f = median_filter_3x3(&spread, cols, rows);
        for i in 0..levels.len() {
            if levels_f[i] < levels[i] {
                levels[i] = levels_f[i];
                spread[i] = spread[i].min(spread_f[i]);
            }
        }
        let noise = if diffs.is_empty() {
            0.0
        } else {
            // The MAD of integer differences is itself an integer (for 1.5 DN of noise it
            // reads 1 and the estimate is 30 % low), so it only sets a clipping level;
            // the noise is the RMS of the differences within it (5 MAD-sigmas: edges and
            // spots are out, the Gaussian core is kept whole).
            let mid = diffs.len() / 2;
            let m = *diffs.select_nth_unstable(mid).1;
            let mut dev: Vec<i64> = diffs.iter().map(|d| (d - m).abs()).collect();
            let mad = *dev.select_nth_unstable(mid).1 as f64;
            let clip = (5.0 * 1.4826 * mad).max(3.0);
            let (mut ss, mut k) = (0.0, 0usize);
            for &d in &diffs {
                let e = (d - m) as f64;
                if e.abs() <= clip {
                    ss += e * e;
                    k += 1;
                }
            }
            (ss / (2 * k.max(1)) as f64).sqrt()
        };
        let noise = noise.max(1.0 / 12f64.sqrt());
        // Spots that crowd a tile or are larger than one: see `crowded`.
        let grid = Grid {
            tile,
            step,
            cols,
            rows,
        };
        uncrowd(img, &grid, &mut levels, &mut spread, noise);
        Self {
            tile,
            cols,
            rows,
            levels,
            spread,
            noise,
        }
    }

    /// Index (into `levels` and `spread`) of the tile containing pixel (x, y).
    #[inline]
    pub fn tile_index(&self, x: usize, y: usize) -> usize {
        let tx = (x / self.tile).min(self.cols - 1);
        let ty = (y / self.tile).min(self.rows - 1);
        ty * self.cols + tx
    }

    /// Background level of the tile containing pixel (x, y).
    #[inline]
    pub fn tile_level(&self, x: usize, y: usize) -> f64 {
        self.levels[self.tile_index(x, y)]
    }

    /// Bilinear interpolation between tile centres at (x, y).
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let t = self.tile as f64;
        let fx = (x / t - 0.5).clamp(0.0, (self.cols - 1) as f64);
        let fy = (y / t - 0.5).clamp(0.0, (self.rows - 1) as f64);
        let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
        let (ix1, iy1) = ((ix + 1).min(self.cols - 1), (iy + 1).min(self.rows - 1));
        let (ax, ay) = (fx - ix as f64, fy - iy as f64);
        let l = |cx: usize, cy: usize| self.levels[cy * self.cols + cx];
        (1.0 - ay) * ((1.0 - ax) * l(ix, iy) + ax * l(ix1, iy))
            + ay * ((1.0 - ax) * l(ix, iy1) + ax * l(ix1, iy1))
    }
}

/// 3 x 3 median filter over a `cols` x `rows` grid (edges use the neighbours they have).
fn median_filter_3x3(v: &[f64], cols: usize, rows: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut nb = Vec::with_capacity(9);
    for r in 0..rows {
        for c in 0..cols {
            nb.clear();
            for rr in r.saturating_sub(1)..(r + 2).min(rows) {
                for cc in c.saturating_sub(1)..(c + 2).min(cols) {
                    nb.push(v[rr * cols + cc]);
                }
            }
            out.push(median(&mut nb));
        }
    }
    out
}

/// Median by selection (the upper median for even lengths); `values` is reordered.
pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_background_with_noise_and_a_spot() {
        let (w, h) = (128usize, 96usize);
        // Deterministic pseudo-noise of std ~1 around 20 DN, plus a bright 10x10 block.
        let mut data = vec![0u8; w * h];
        let mut s: u32 = 12345;
        for (i, v) in data.iter_mut().enumerate() {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            let u = ((s >> 8) % 1000) as f64 / 1000.0;
            let n = if u < 0.25 {
                -1.0
            } else if u < 0.75 {
                0.0
            } else {
                1.0
            };
            *v = (20.0 + n) as u8;
            let (x, y) = (i % w, i / w);
            if (40..50).contains(&x) && (40..50).contains(&y) {
                *v = 200;
            }
        }
        let view = FrameView::new(&data, w, h).unwrap();
        let bg = Background::estimate(&view, 32, 2);
        assert_eq!((bg.cols, bg.rows), (4, 3));
        for l in &bg.levels {
            assert_eq!(*l, 20.0);
        }
        // Differences of two such values: var = 2 * 0.5 -> std of one pixel ~0.71.
        assert!(bg.noise > 0.3 && bg.noise < 1.5, "noise {}", bg.noise);
        assert_eq!(bg.at(63.0, 47.0), 20.0);
    }

    #[test]
    fn tiny_and_uniform_images_do_not_panic() {
        let data = [7u16; 4];
        let view = FrameView::new(&data, 2, 2).unwrap();
        let bg = Background::estimate(&view, 64, 4);
        assert_eq!(bg.levels, vec![7.0]);
        assert!(bg.noise > 0.0);
    }
}
