//! A second look at the background tiles that spots crowd.
//!
//! A tile's median and lower-side spread hold while spots cover well under half of it.
//! Two real cases break that: a printed circle grid photographed close up (the dark discs
//! of `visp-circles` cover 35-45 % of a 64-px tile, and with the paper's edge or a map
//! beside the sheet the median lands on the discs' blurred edges: the spread reads 30-50
//! DN where the paper's is 5, and the threshold leaves the frame), and a spot larger than
//! a tile (the HeNe beam of `laserbeamsize/t-hene.pgm`, 260 px across, whose tiles read
//! the beam as background).
//!
//! Both are bumps on the background at a scale the tiles cannot see. The lower envelope
//! of the tile grid, a grey-level opening (a minimum then a maximum filter over a square
//! of `2r + 1` tiles), follows gradients and vignetting (it returns a linear ramp exactly
//! away from the grid's edges, and lowers a curved sky by its curvature times `r^2 / 2`)
//! but not bumps narrower than the square. Every tile's samples are then compared with the envelope: a sample more
//! than [`BUMP_SIGMAS`] envelope sigmas above it is a spot, not background. A tile with
//! at least a quarter of its samples so marked is *crowded*; its level and spread are
//! estimated again from the unmarked samples alone, or, when fewer than a quarter of them
//! are left (a tile inside a large spot), taken from the envelope. Tiles that are not
//! crowded keep their values, so that a frame with sparse spots is measured exactly as
//! before; the only cost there is one comparison per background sample.

use crate::background::median;
use crate::frame::{FrameView, Pixel};

/// A sample this many envelope sigmas above the envelope belongs to a spot (the
/// detector's default threshold: what it would detect there).
pub(crate) const BUMP_SIGMAS: f64 = 5.0;

/// The tile grid and its sampling, as the first estimate used them.
pub(crate) struct Grid {
    pub tile: usize,
    pub step: usize,
    pub cols: usize,
    pub rows: usize,
}

/// Radius of the envelope's square, in tiles: a quarter of the shorter side of the grid
/// (at least 1), so that spots up to about half the frame's shorter side stay spots.
pub(crate) fn envelope_radius(cols: usize, rows: usize) -> usize {
    (cols.min(rows) / 4).max(1)
}

/// Running minimum (`take_min`) or maximum over `2r + 1` tiles along rows, then columns
/// (the square filter, separably; the grid's edges use the tiles they have).
fn square_filter(v: &[f64], cols: usize, rows: usize, r: usize, take_min: bool) -> Vec<f64> {
    let pick = |a: f64, b: f64| if take_min { a.min(b) } else { a.max(b) };
    let mut along_rows = vec![0.0; v.len()];
    for y in 0..rows {
        for x in 0..cols {
            let (a, b) = (x.saturating_sub(r), (x + r).min(cols - 1));
            along_rows[y * cols + x] = v[y * cols + a..=y * cols + b]
                .iter()
                .copied()
                .fold(v[y * cols + x], pick);
        }
    }
    let mut out = vec![0.0; v.len()];
    for y in 0..rows {
        for x in 0..cols {
            let (a, b) = (y.saturating_sub(r), (y + r).min(rows - 1));
            out[y * cols + x] = (a..=b)
                .map(|yy| along_rows[yy * cols + x])
                .fold(along_rows[y * cols + x], pick);
        }
    }
    out
}

/// The grey-level opening of a tile grid: the lower envelope of its bumps narrower than
/// `2r + 1` tiles.
pub(crate) fn lower_envelope(v: &[f64], cols: usize, rows: usize, r: usize) -> Vec<f64> {
    let eroded = square_filter(v, cols, rows, r, true);
    square_filter(&eroded, cols, rows, r, false)
}

/// Re-estimate the crowded tiles of `levels` and `spread` (see the module docs). `noise`
/// floors the envelope's sigma.
pub(crate) fn uncrowd<T: Pixel>(
    img: &FrameView<'_, T>,
    grid: &Grid,
    levels: &mut [f64],
    spread: &mut [f64],
    noise: f64,
) {
    let Grid {
        tile,
        step,
        cols,
        rows,
    } = *grid;
    if levels.len() != cols * rows || spread.len() != cols * rows {
        return;
    }
    let r = envelope_radius(cols, rows);
    let env = lower_envelope(levels, cols, rows, r);
    // The envelope's sigma: the median spread of the frame's tiles (the spreads of the
    // tiles next to a crowded one are raised by the same crowding).
    let mut spreads = spread.to_vec();
    let sigma = median(&mut spreads).max(noise);
    let (w, h) = (img.width(), img.height());
    let mut kept: Vec<T> = Vec::new();
    for ty in 0..rows {
        for tx in 0..cols {
            let i = ty * cols + tx;
            let cut = env[i] + BUMP_SIGMAS * sigma;
            kept.clear();
            let mut total = 0usize;
            let (x0, y0) = (tx * tile, ty * tile);
            let (x1, y1) = ((x0 + tile).min(w), (y0 + tile).min(h));
            for y in (y0 + step / 2..y1).step_by(step) {
                let row = img.row(y);
                for &v in row[(x0 + step / 2).min(x1)..x1].iter().step_by(step) {
                    total += 1;
                    if Into::<f64>::into(v) <= cut {
                        kept.push(v);
                    }
                }
            }
            let marked = total - kept.len();
            if 4 * marked < total || total == 0 {
                continue;
            }
            if 4 * kept.len() < total {
                // Inside a large spot: the envelope is the background.
                if env[i] < levels[i] {
                    levels[i] = env[i];
                    spread[i] = sigma;
                }
                continue;
            }
            let mid = kept.len() / 2;
            let k = (kept.len() as f64 * 0.158_7) as usize;
            let (lower, level) = T::order_statistics(&mut kept, k.min(mid), mid);
            let (lower, level): (f64, f64) = (lower.into(), level.into());
            if level < levels[i] {
                levels[i] = level;
                spread[i] = level - lower;
            } else {
                spread[i] = spread[i].min(level - lower);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_a_ramp_and_drops_a_bump() {
        let (cols, rows) = (9usize, 7usize);
        let ramp: Vec<f64> = (0..cols * rows).map(|i| 10.0 + (i % cols) as f64).collect();
        // Exact away from the edges; a ramp rising into an edge is lowered there by up to
        // r tiles' rise (the square is clipped).
        let env = lower_envelope(&ramp, cols, rows, 2);
        for i in 0..cols * rows {
            if i % cols + 2 < cols {
                assert_eq!(env[i], ramp[i]);
            } else {
                assert!(env[i] < ramp[i] && env[i] >= ramp[i] - 2.0);
            }
        }
        let mut bump = vec![5.0; cols * rows];
        for y in 2..5 {
            for x in 3..6 {
                bump[y * cols + x] = 100.0;
            }
        }
        assert!(
            lower_envelope(&bump, cols, rows, 2)
                .iter()
                .all(|&v| v == 5.0)
        );
    }
}
