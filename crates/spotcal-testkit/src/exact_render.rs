//! A second renderer of discs on a plane, written for the tests so that no estimator is
//! judged only on the images of the renderer it was developed with (`spotcal-render`).
//!
//! It shares no code and no method with `spotcal-render`. A disc of radius `r` on the
//! plane maps to an exact ellipse in the image (the conic `H^-T Q H^-1`). The image is
//! `background + amplitude * (box * Gaussian * ellipse)`: at a point `p`, the Gaussian
//! blur of the ellipse's indicator is the probability that `p + sigma Z` lies inside it,
//! a one-dimensional integral over the ellipse's chords. With `x = a sin t` along the
//! major axis the chord's half length is `b cos t`, so
//!
//! ```text
//! P(p) = int_{-pi/2}^{pi/2} phi((a sin t - u) / s) / s
//!          [Phi((b cos t - v) / s) - Phi((-b cos t - v) / s)] a cos t dt
//! ```
//!
//! (`(u, v)` = `p` in the ellipse's axes), which is smooth in `t`: Gauss-Legendre with 64
//! nodes. The blurred image is smooth, so the pixel's box is integrated by 6 x 6
//! Gauss-Legendre nodes. `spotcal-render` instead computes exact disc coverage of each
//! pixel and blurs the pixel grid; its quadrature errors are ~1e-7 of the amplitude (the tests).

use nalgebra::{Matrix2, Matrix3, Point2, SymmetricEigen, Vector2};

/// One disc on the plane.
#[derive(Debug, Clone, Copy)]
pub struct PlaneDisc {
    /// Centre on the plane, mm.
    pub centre: Point2<f64>,
    /// Radius, mm.
    pub radius: f64,
    /// Amplitude above the background, DN.
    pub amplitude: f64,
}

/// The image ellipse of a disc: centre, semi-axes `a >= b` and the unit major axis.
fn image_ellipse(
    image_from_plane: &Matrix3<f64>,
    d: &PlaneDisc,
) -> (Vector2<f64>, f64, f64, Vector2<f64>) {
    let (c, r) = (d.centre, d.radius);
    let q = Matrix3::new(
        1.0,
        0.0,
        -c.x,
        0.0,
        1.0,
        -c.y,
        -c.x,
        -c.y,
        c.x * c.x + c.y * c.y - r * r,
    );
    let hi = image_from_plane.try_inverse().unwrap();
    let m = hi.transpose() * q * hi;
    let a2 = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let l = Vector2::new(m[(0, 2)], m[(1, 2)]);
    let centre = -(a2.try_inverse().unwrap() * l);
    // x^T A x + 2 l^T x + f = 0  ->  (x - c)^T A (x - c) = c^T A c - f.
    let k = (centre.transpose() * a2 * centre)[0] - m[(2, 2)];
    let eig = SymmetricEigen::new(a2 / k);
    let (i_min, i_max) = if eig.eigenvalues[0] < eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let a = 1.0 / eig.eigenvalues[i_min].sqrt();
    let b = 1.0 / eig.eigenvalues[i_max].sqrt();
    let axis = eig.eigenvectors.column(i_min).into_owned();
    (centre, a, b, axis)
}

/// The Legendre polynomial `P_n(x)` and its derivative (the three-term recurrence).
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            let (_, dp) = legendre(n, x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The centre of the image of `disc` under `image_from_plane` (the centre of its conic),
/// px: where a detector should place that disc.
pub fn disc_image_centre(image_from_plane: &Matrix3<f64>, disc: &PlaneDisc) -> Point2<f64> {
    Point2::from(image_ellipse(image_from_plane, disc).0)
}

/// `p` in the axes of the ellipse centred at `c` with unit major axis `axis`.
fn in_axes(p: &Vector2<f64>, c: &Vector2<f64>, axis: &Vector2<f64>) -> (f64, f64) {
    let q = p - c;
    (q.dot(axis), axis.x * q.y - axis.y * q.x)
}

/// The inclusive pixel box `[x0, y0, x1, y1]` where a disc image centred at `c` with
/// semi-major axis `a` differs from the background: six PSF sigmas and a pixel beyond.
fn window(c: &Vector2<f64>, a: f64, psf_sigma: f64, width: usize, height: usize) -> [usize; 4] {
    let reach = a + 6.0 * psf_sigma + 1.0;
    [
        (c.x - reach).floor().max(0.0) as usize,
        (c.y - reach).floor().max(0.0) as usize,
        ((c.x + reach).ceil() as usize).min(width - 1),
        ((c.y + reach).ceil() as usize).min(height - 1),
    ]
}

fn big_phi(z: f64) -> f64 {
    0.5 * libm::erfc(-z * std::f64::consts::FRAC_1_SQRT_2)
}

/// The blurred indicator of the ellipse (semi-axes `a`, `b`) at `(u, v)` in its axes.
fn blurred(u: f64, v: f64, a: f64, b: f64, s: f64, nodes: &[(f64, f64)]) -> f64 {
    let half = std::f64::consts::FRAC_PI_2;
    let norm = 1.0 / (s * (2.0 * std::f64::consts::PI).sqrt());
    nodes
        .iter()
        .map(|&(x, w)| {
            let t = half * x;
            let (st, ct) = t.sin_cos();
            let g = ((a * st - u) / s).powi(2);
            let chord = big_phi((b * ct - v) / s) - big_phi((-b * ct - v) / s);
            w * half * norm * (-0.5 * g).exp() * chord * a * ct
        })
        .sum()
}

/// Render `discs` on the plane through `image_from_plane` into a `width x height` image
/// (row-major, DN as f64), with a Gaussian PSF of `psf_sigma` px (> 0) and a constant
/// `background`. No noise, no quantisation.
pub fn render(
    width: usize,
    height: usize,
    image_from_plane: &Matrix3<f64>,
    discs: &[PlaneDisc],
    background: f64,
    psf_sigma: f64,
) -> Vec<f64> {
    let t_nodes = gauss_legendre(64);
    let px_nodes = gauss_legendre(6);
    let mut img = vec![background; width * height];
    for d in discs {
        let (c, a, b, axis) = image_ellipse(image_from_plane, d);
        let [x0, y0, x1, y1] = window(&c, a, psf_sigma, width, height);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let mut acc = 0.0;
                for &(gx, wx) in &px_nodes {
                    for &(gy, wy) in &px_nodes {
                        let p = Vector2::new(x as f64 + 0.5 * gx, y as f64 + 0.5 * gy);
                        let (u, v) = in_axes(&p, &c, &axis);
                        acc += 0.25 * wx * wy * blurred(u, v, a, b, psf_sigma, &t_nodes);
                    }
                }
                img[y * width + x] += d.amplitude * acc;
            }
        }
    }
    img
}

/// The derivatives of [`render`]'s pixels with respect to a shift `(du, dv)` of every
/// disc's image (px): `-d/dx` of the blurred image integrated over the pixel, i.e. the
/// difference of the blurred indicator along the pixel's right and left (bottom and top)
/// edges, integrated along the edge by Gauss-Legendre. What the Fisher information of a
/// spot's image position is made of.
pub fn render_shift_gradients(
    width: usize,
    height: usize,
    image_from_plane: &Matrix3<f64>,
    discs: &[PlaneDisc],
    psf_sigma: f64,
) -> (Vec<f64>, Vec<f64>) {
    let t_nodes = gauss_legendre(64);
    let px_nodes = gauss_legendre(6);
    let (mut gu, mut gv) = (vec![0.0; width * height], vec![0.0; width * height]);
    for d in discs {
        let (c, a, b, axis) = image_ellipse(image_from_plane, d);
        let at = |x: f64, y: f64| {
            let (u, v) = in_axes(&Vector2::new(x, y), &c, &axis);
            blurred(u, v, a, b, psf_sigma, &t_nodes)
        };
        let [x0, y0, x1, y1] = window(&c, a, psf_sigma, width, height);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (xf, yf) = (x as f64, y as f64);
                let (mut du, mut dv) = (0.0, 0.0);
                for &(g, w) in &px_nodes {
                    let w = 0.5 * w;
                    du -= w * (at(xf + 0.5, yf + 0.5 * g) - at(xf - 0.5, yf + 0.5 * g));
                    dv -= w * (at(xf + 0.5 * g, yf + 0.5) - at(xf + 0.5 * g, yf - 0.5));
                }
                gu[y * width + x] += d.amplitude * du;
                gv[y * width + x] += d.amplitude * dv;
            }
        }
    }
    (gu, gv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legendre_integrates_polynomials() {
        let n = gauss_legendre(6);
        let i: f64 = n.iter().map(|&(x, w)| w * x.powi(10)).sum();
        assert!((i - 2.0 / 11.0).abs() < 1e-13, "{i}");
    }

    /// The shift gradients are the finite differences of shifted renders.
    #[test]
    fn shift_gradients_match_finite_differences() {
        let h = Matrix3::new(3.0, 0.2, 30.0, -0.1, 2.9, 28.0, 1e-3, 5e-4, 1.0);
        let d = PlaneDisc {
            centre: Point2::new(2.0, 1.0),
            radius: 2.0,
            amplitude: 100.0,
        };
        let (gu, gv) = render_shift_gradients(64, 64, &h, &[d], 0.9);
        let e = 1e-4;
        let shifted = |du: f64, dv: f64| {
            let t = Matrix3::new(1.0, 0.0, du, 0.0, 1.0, dv, 0.0, 0.0, 1.0);
            render(64, 64, &(t * h), &[d], 0.0, 0.9)
        };
        let (pu, mu) = (shifted(e, 0.0), shifted(-e, 0.0));
        let (pv, mv) = (shifted(0.0, e), shifted(0.0, -e));
        let worst = (0..64 * 64)
            .map(|i| {
                let fu = (pu[i] - mu[i]) / (2.0 * e);
                let fv = (pv[i] - mv[i]) / (2.0 * e);
                (fu - gu[i]).abs().max((fv - gv[i]).abs())
            })
            .fold(0.0, f64::max);
        let scale = gu.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-4 * scale, "{worst} of {scale}");
    }

    /// A large unblurred-looking disc: the flux is its area; far inside it is 1.
    #[test]
    fn flux_is_the_ellipse_area_and_the_plateau_is_one() {
        let h = Matrix3::new(2.0, 0.3, 40.0, -0.1, 1.8, 35.0, 1e-3, -5e-4, 1.0);
        let d = PlaneDisc {
            centre: Point2::new(3.0, 2.0),
            radius: 6.0,
            amplitude: 1.0,
        };
        let img = render(100, 90, &h, &[d], 0.0, 0.8);
        let (c, a, b, _) = image_ellipse(&h, &d);
        let flux: f64 = img.iter().sum();
        let area = std::f64::consts::PI * a * b;
        assert!((flux - area).abs() < 1e-6 * area, "{flux} vs {area}");
        let at = img[c.y.round() as usize * 100 + c.x.round() as usize];
        assert!((at - 1.0).abs() < 1e-6, "{at}");
    }
}
