//! Exact coverage of image-space discs: the area of a circle intersected with each
//! pixel square, in closed form.

use crate::pixel_box::PixelBox;
use crate::scene::Disc;

/// Fills `out` with the covered fraction of each pixel of `bbox` (row-major).
pub(crate) fn disc_coverage(disc: &Disc, bbox: &PixelBox, out: &mut Vec<f64>) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let r = disc.radius;
    let r2 = r * r;
    for row in 0..bbox.height {
        let y0 = (bbox.y0 + row) as f64 - 0.5 - disc.centre.y;
        let y1 = y0 + 1.0;
        let (ny, fy) = nearest_farthest(y0, y1);
        for col in 0..bbox.width {
            let x0 = (bbox.x0 + col) as f64 - 0.5 - disc.centre.x;
            let x1 = x0 + 1.0;
            let (nx, fx) = nearest_farthest(x0, x1);
            let value = if fx * fx + fy * fy <= r2 {
                1.0
            } else if nx * nx + ny * ny >= r2 {
                0.0
            } else {
                circle_rect_area(x0, x1, y0, y1, r).clamp(0.0, 1.0)
            };
            out[row * bbox.width + col] = value;
        }
    }
}

/// Nearest and farthest distance of `[lo, hi]` from 0, per axis.
fn nearest_farthest(lo: f64, hi: f64) -> (f64, f64) {
    let nearest = if lo > 0.0 {
        lo
    } else if hi < 0.0 {
        -hi
    } else {
        0.0
    };
    (nearest, lo.abs().max(hi.abs()))
}

/// Area of the disc of radius `r` centred at the origin intersected with the rectangle
/// `[x0, x1] x [y0, y1]` (`x0 <= x1`, `y0 <= y1`).
///
/// The rectangle is split along the axes, each part is reflected into the first
/// quadrant and its area is an inclusion-exclusion of four [`corner_cap`] areas. All
/// terms are small near the circle, so the error is a few ulps of the pixel area, not of
/// `r^2`.
pub(crate) fn circle_rect_area(x0: f64, x1: f64, y0: f64, y1: f64, r: f64) -> f64 {
    let xs = split_at_zero(x0, x1);
    let ys = split_at_zero(y0, y1);
    let mut area = 0.0;
    for &(a, b) in xs.iter().flatten() {
        for &(c, d) in ys.iter().flatten() {
            area += corner_cap(a, c, r) - corner_cap(b, c, r) - corner_cap(a, d, r)
                + corner_cap(b, d, r);
        }
    }
    area
}

/// `[lo, hi]` split at 0 and reflected into `[0, inf)`: at most two intervals.
fn split_at_zero(lo: f64, hi: f64) -> [Option<(f64, f64)>; 2] {
    if lo >= 0.0 {
        [Some((lo, hi)), None]
    } else if hi <= 0.0 {
        [Some((-hi, -lo)), None]
    } else {
        [Some((0.0, -lo)), Some((0.0, hi))]
    }
}

/// Area of `{X >= x, Y >= y}` inside the circle of radius `r` about the origin, for
/// `x, y >= 0`: the right triangle with vertices `(x, y)`, `(x, sqrt(r²-x²))`,
/// `(sqrt(r²-y²), y)` plus the circular segment cut off by its hypotenuse. Continuously
/// differentiable in `x` and `y`; zero (with zero derivatives) on the circle.
fn corner_cap(x: f64, y: f64, r: f64) -> f64 {
    let excess = r * r - x * x - y * y;
    if !(excess > 0.0) {
        return 0.0;
    }
    let sx = ((r - x) * (r + x)).sqrt();
    let sy = ((r - y) * (r + y)).sqrt();
    // Legs of the triangle without cancellation: sx - y and sy - x.
    let leg_y = excess / (sx + y);
    let leg_x = excess / (sy + x);
    let chord = (leg_x * leg_x + leg_y * leg_y).sqrt();
    let angle = 2.0 * (0.5 * chord / r).min(1.0).asin();
    0.5 * r * r * angle_minus_sin(angle) + 0.5 * leg_x * leg_y
}

/// `t - sin(t)` without cancellation for small `t >= 0`.
fn angle_minus_sin(t: f64) -> f64 {
    if t > 0.5 {
        return t - t.sin();
    }
    // Taylor series t^3/3! - t^5/5! + ...; for t <= 0.5 the terms through t^19 leave a
    // relative error below 1e-20.
    let t2 = t * t;
    let mut term = t * t2 / 6.0;
    let mut sum = term;
    let mut n = 3.0;
    while n < 19.0 {
        term *= -t2 / ((n + 1.0) * (n + 2.0));
        sum += term;
        n += 2.0;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn corner_cap_limits() {
        let r = 3.0;
        assert!((corner_cap(0.0, 0.0, r) - PI * r * r / 4.0).abs() < 1e-13);
        assert_eq!(corner_cap(3.0, 0.0, r), 0.0);
        assert_eq!(corner_cap(2.5, 2.5, r), 0.0);
        // Half the quadrant beyond x = r/sqrt(2)... symmetric in x and y.
        assert!((corner_cap(0.7, 1.9, r) - corner_cap(1.9, 0.7, r)).abs() < 1e-14);
        // Against the integral of sqrt(r^2 - X^2) - y: closed form.
        let (x, y) = (0.7_f64, 1.9_f64);
        let a = (r * r - y * y).sqrt();
        let g = |t: f64| 0.5 * (t * (r * r - t * t).sqrt() + r * r * (t / r).asin());
        let want = g(a) - g(x) - y * (a - x);
        assert!((corner_cap(x, y, r) - want).abs() < 1e-13);
    }
}
