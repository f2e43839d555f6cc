//! Plane discs blurred without a pixel grid in between. A pixel's expected value is
//! `integral over the disc's image of K(i - x) K(j - y) dx dy`, `K` the pixel-integrated
//! Gaussian (the PSF integrated over the pixel's box), taken over the image ellipse row
//! by row ([`ellipse_rows`]):
//!
//! - Without a lens each row's chord is exact (a quadratic) and its integral of `K` has a
//!   closed form ([`accumulate_plane_conic`]).
//! - Through a distorting lens the integral is taken over the ideal ellipse with the
//!   distortion's Jacobian, each chord by Gauss-Legendre ([`accumulate_plane_conic_lens`]).
//!
//! (Blurring each pixel's covered fraction with pixel-integrated Gaussian taps, as for
//! image discs, is the same model with the disc first averaged over whole pixels: an
//! extra box blur whose effect on a fitted centre depends on the disc's position in the
//! pixel grid: 0.001-0.005 px for a 4.4 px disc under perspective, measured against an
//! exact renderer. This module is what replaced it for plane discs.)

use nalgebra::{Matrix3, Point2};

use crate::erf::erfc;

/// `Phi(x / sigma)`, by erfc (accurate in the left tail; in the right one its absolute
/// error is that of 1).
fn gauss_cdf(x: f64, sigma: f64) -> f64 {
    0.5 * erfc(-x / sigma * std::f64::consts::FRAC_1_SQRT_2)
}

/// `F(x) = integral of Phi(x / sigma) dx = x Phi(x / sigma) + sigma phi(x / sigma)`, whose
/// differences over pixel edges integrate `K` (`M(t) = F(t + 1/2) - F(t - 1/2)` is the
/// integral of `K` up to `t`). `sigma = 0`: `max(x, 0)`.
fn gauss_cdf_integral(x: f64, sigma: f64) -> f64 {
    if sigma <= 0.0 {
        return x.max(0.0);
    }
    let z = x / sigma;
    let density = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    x * gauss_cdf(x, sigma) + sigma * density
}

/// `K(t) = Phi((t + 1/2) / sigma) - Phi((t - 1/2) / sigma)`, the Gaussian integrated over
/// a pixel `t` away, for `t = first - v, first - v + 1, ...` (`out.len()` values), as
/// differences of `Phi` at the pixel edges (each edge computed once). `sigma = 0`: the
/// box.
fn box_gaussian_run(first: f64, v: f64, sigma: f64, out: &mut [f64]) {
    let cdf = |x: f64| {
        if sigma > 0.0 {
            gauss_cdf(x, sigma)
        } else {
            f64::from(u8::from(x >= 0.0))
        }
    };
    let mut left = cdf(first - 0.5 - v);
    for (k, o) in out.iter_mut().enumerate() {
        let right = cdf(first + k as f64 + 0.5 - v);
        *o = right - left;
        left = right;
    }
}

/// The image conic of the plane disc `(centre, radius)` under the map whose inverse is
/// `plane_from_image`: `p^T C p < 0` inside (the disc's conic pulled back to the image).
fn image_conic(plane_from_image: &Matrix3<f64>, centre: &Point2<f64>, radius: f64) -> Matrix3<f64> {
    let q = Matrix3::new(
        1.0,
        0.0,
        -centre.x,
        0.0,
        1.0,
        -centre.y,
        -centre.x,
        -centre.y,
        centre.x * centre.x + centre.y * centre.y - radius * radius,
    );
    plane_from_image.transpose() * q * plane_from_image
}

/// The rows of the ellipse `c` between its horizontal tangents `v_top..v_bottom` at the
/// midpoint nodes of `v = mid + h sin(theta)` (`supersample` per pixel of height): each
/// row's `v`, weight `h cos(theta) d theta` and exact chord `(u1, u2)`. The chord length,
/// `~ h cos(theta)`, and `dv` together make integrands over the ellipse smooth in
/// `theta`. `uniform` (no blur, discontinuous taps): midpoints of `supersample` equal
/// sub-rows per pixel row instead.
fn ellipse_rows(
    c: &Matrix3<f64>,
    (v_top, v_bottom): (f64, f64),
    supersample: usize,
    uniform: bool,
    mut row: impl FnMut(f64, f64, f64, f64),
) {
    let a = c[(0, 0)];
    let (mid, h) = (0.5 * (v_top + v_bottom), 0.5 * (v_bottom - v_top));
    if !(a > 0.0 && h > 0.0 && h.is_finite()) {
        // Not a bounded ellipse: the caller checked the disc is in front of the camera.
        return;
    }
    // Capped: 1e7 rows would take minutes.
    let nodes = ((2.0 * h).ceil() * supersample as f64).clamp(8.0, 1e7) as usize;
    let step = std::f64::consts::PI / nodes as f64;
    // Without blur a row lands in one pixel row only (box taps): rows at the midpoints of
    // `supersample` sub-rows of each pixel row, so that no row straddles a pixel edge.
    let first_row = (v_top + 0.5).floor();
    let sub = 1.0 / supersample as f64;
    let uniform_nodes = (((v_bottom + 0.5).floor() - first_row + 1.0) * supersample as f64)
        .clamp(1.0, 1e7) as usize;
    let count = if uniform { uniform_nodes } else { nodes };
    for k in 0..count {
        let (v, weight) = if uniform {
            (first_row - 0.5 + (k as f64 + 0.5) * sub, sub)
        } else {
            let theta = -std::f64::consts::FRAC_PI_2 + (k as f64 + 0.5) * step;
            (mid + h * theta.sin(), step * h * theta.cos())
        };
        let b = 2.0 * (c[(0, 1)] * v + c[(0, 2)]);
        let d = c[(1, 1)] * v * v + 2.0 * c[(1, 2)] * v + c[(2, 2)];
        let disc = b * b - 4.0 * a * d;
        if !(disc > 0.0) {
            continue;
        }
        // Stable roots of a u^2 + b u + d.
        let qq = -0.5 * (b + b.signum() * disc.sqrt());
        let (r1, r2) = (qq / a, d / qq);
        let (u1, u2) = if r1 < r2 { (r1, r2) } else { (r2, r1) };
        if u1.is_finite() && u2.is_finite() {
            row(v, weight, u1, u2);
        }
    }
}

/// How far a node's blur reaches, px: 4 sigma past the pixel's half-width (the mass
/// beyond is below 4e-5 and is put back by renormalising the taps).
fn reach(sigma: f64) -> f64 {
    if sigma > 0.0 {
        (4.0 * sigma).ceil() + 1.0
    } else {
        1.0
    }
}

/// The taps `K(y - v)` of the sensor's rows `y0..=y1` within reach of `v`, normalised
/// over every row within reach (also those off the sensor, whose light is lost); returns
/// `y0`. `scratch` holds the taps over the whole reach.
fn row_taps(
    v: f64,
    sigma: f64,
    height: usize,
    scratch: &mut Vec<f64>,
    taps: &mut Vec<f64>,
) -> Option<usize> {
    let r = reach(sigma);
    let (full_lo, full_hi) = ((v - r).floor(), (v + r).ceil());
    scratch.clear();
    scratch.resize((full_hi - full_lo) as usize + 1, 0.0);
    box_gaussian_run(full_lo, v, sigma, scratch);
    let total: f64 = scratch.iter().sum();
    let y_lo = full_lo.max(0.0);
    let y_hi = full_hi.min((height - 1) as f64);
    if !(total > 0.0 && y_lo <= y_hi) {
        return None;
    }
    // y_lo, y_hi in [0, height - 1] and within [full_lo, full_hi]: the casts are exact.
    let skip = (y_lo - full_lo) as usize;
    let (y0, y1) = (y_lo as usize, y_hi as usize);
    taps.clear();
    taps.extend(scratch[skip..=skip + (y1 - y0)].iter().map(|k| k / total));
    Some(y0)
}

/// Adds `amplitude` times the blurred image of the plane disc `(centre, radius)` under
/// the map whose inverse is `plane_from_image` to `image`, the image ellipse spanning the
/// rows `v_top..v_bottom` (its horizontal tangents). Along each row of [`ellipse_rows`]
/// the chord's integral of `K` has a closed form; the row's taps `K(y - v)` spread it
/// over the sensor's rows. Exact up to the rows' quadrature: against the exact renderer
/// of `spotcal-testkit` (a different method) the pixels agree to 3e-8 DN of 200.
#[allow(clippy::too_many_arguments)]
pub(crate) fn accumulate_plane_conic(
    plane_from_image: &Matrix3<f64>,
    centre: &Point2<f64>,
    radius: f64,
    rows: (f64, f64),
    supersample: usize,
    amplitude: f64,
    sigma: f64,
    image: &mut [f64],
    width: usize,
    height: usize,
) {
    let c = image_conic(plane_from_image, centre, radius);
    let r = reach(sigma);
    let (mut acc, mut taps, mut scratch) = (Vec::new(), Vec::new(), Vec::new());
    ellipse_rows(&c, rows, supersample, sigma <= 0.0, |v, w, u1, u2| {
        let x_lo = (u1 - r).floor().max(0.0);
        let x_hi = (u2 + r).ceil().min((width - 1) as f64);
        if x_lo > x_hi {
            return;
        }
        let Some(y0) = row_taps(v, sigma, height, &mut scratch, &mut taps) else {
            return;
        };
        // Both in [0, width - 1] (clamped above): the casts are exact.
        let (x0, x1) = (x_lo as usize, x_hi as usize);
        // The chord's integral of K over pixel x: M(x - u1) - M(x - u2), with
        // M(t) = F(t + 1/2) - F(t - 1/2); F at each pixel edge once.
        let edge = |k: usize, u: f64| gauss_cdf_integral(x_lo - 0.5 + k as f64 - u, sigma);
        let (mut f1, mut f2) = (edge(0, u1), edge(0, u2));
        acc.clear();
        for k in 0..=(x1 - x0) {
            let (g1, g2) = (edge(k + 1, u1), edge(k + 1, u2));
            acc.push((g1 - f1) - (g2 - f2));
            (f1, f2) = (g1, g2);
        }
        for (k, &ky) in taps.iter().enumerate() {
            let kw = amplitude * w * ky;
            let start = (y0 + k) * width + x0;
            for (dst, &val) in image[start..start + acc.len()].iter_mut().zip(&acc) {
                *dst += kw * val;
            }
        }
    });
}

/// 4-point Gauss-Legendre nodes and weights on [-1, 1].
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// As [`accumulate_plane_conic`] through a lens: `distort` maps an ideal (undistorted)
/// pixel to the observed one. The integral is taken over the ideal ellipse, whose image
/// under `distort` is the observed spot: `integral over E of K(i - D_x(p)) K(j - D_y(p))
/// |det D'(p)| dp`, rows by [`ellipse_rows`], each chord by 4-point Gauss-Legendre on
/// segments of at most `16 / supersample` px and sigma (the integrand is smooth), each node's mass spread
/// over the pixels by its taps in x and y. `det D'` by central differences.
#[allow(clippy::too_many_arguments)]
pub(crate) fn accumulate_plane_conic_lens(
    plane_from_image: &Matrix3<f64>,
    centre: &Point2<f64>,
    radius: f64,
    rows: (f64, f64),
    supersample: usize,
    amplitude: f64,
    sigma: f64,
    distort: impl Fn(f64, f64) -> Option<Point2<f64>>,
    image: &mut [f64],
    width: usize,
    height: usize,
) {
    let c = image_conic(plane_from_image, centre, radius);
    let (mut tx, mut ty, mut scratch) = (Vec::new(), Vec::new(), Vec::new());
    // Segments no longer than the PSF's sigma (the integrand's scale), nor than
    // `16 / supersample` px.
    let per_px = (supersample as f64 / 16.0)
        .max(1.0 / sigma.max(1e-3))
        .min(1e3);
    ellipse_rows(&c, rows, supersample, sigma <= 0.0, |v, w, u1, u2| {
        let segments = ((u2 - u1) * per_px).ceil().clamp(1.0, 1e6) as usize;
        let len = (u2 - u1) / segments as f64;
        for seg in 0..segments {
            let mid = u1 + (seg as f64 + 0.5) * len;
            for (node, gw) in GL4 {
                let u = mid + 0.5 * len * node;
                let (Some(p), Some(px), Some(mx), Some(py), Some(my)) = (
                    distort(u, v),
                    distort(u + 1e-4, v),
                    distort(u - 1e-4, v),
                    distort(u, v + 1e-4),
                    distort(u, v - 1e-4),
                ) else {
                    continue;
                };
                let (dxu, dyu) = ((px.x - mx.x) / 2e-4, (px.y - mx.y) / 2e-4);
                let (dxv, dyv) = ((py.x - my.x) / 2e-4, (py.y - my.y) / 2e-4);
                let jac = (dxu * dyv - dxv * dyu).abs();
                let mass = amplitude * w * 0.5 * len * gw * jac;
                let Some(y0) = row_taps(p.y, sigma, height, &mut scratch, &mut ty) else {
                    continue;
                };
                let Some(x0) = row_taps(p.x, sigma, width, &mut scratch, &mut tx) else {
                    continue;
                };
                for (k, &ky) in ty.iter().enumerate() {
                    let kw = mass * ky;
                    let start = (y0 + k) * width + x0;
                    for (dst, &kx) in image[start..start + tx.len()].iter_mut().zip(&tx) {
                        *dst += kw * kx;
                    }
                }
            }
        }
    });
}
