//! Sub-pixel centre of a high-SNR spot by fitting a blurred-disc model.
//!
//! An LED is a uniform disc, blurred by the optics and integrated by the pixel; seen at
//! a tilt its image is an ellipse. Near its edge that is, to a very good approximation, a
//! step smoothed by a Gaussian of width `s`:
//!
//! ```text
//! mu(p) = b + A * Phi((R - rho(p - c)) / s),
//! rho(q)^2 = [(1 + e1) qx^2 + 2 e2 qx qy + (1 - e1) qy^2] / sqrt(1 - e1^2 - e2^2)
//! ```
//!
//! with centre c, mean radius R, amplitude A, background b, the standard normal CDF Phi
//! and the ellipticity (e1, e2) (a unit-determinant shape: (0, 0) is a circle). Without
//! the ellipticity, the residuals of a tilted LED are dominated by the shape mismatch,
//! which inflates the reported uncertainty several times (20 degrees of tilt: 5-7x).
//! Least squares over the pixels of a band around the edge (where the position
//! information is) is the maximum-likelihood estimate under Gaussian read noise, and it
//! reaches the Cramér-Rao bound where the intensity-weighted centroid, which also sums the
//! noise of the flat interior and of the background, does not (see the spots tests).
//! Model errors are radially symmetric, so they change R and s, not c. Saturated pixels
//! carry no information and are left out. OpenCV has no counterpart (`SimpleBlobDetector`
//! returns centroids).

use nalgebra::{Matrix2, Point2, SMatrix, SVector};

/// Parameters: cx, cy, R, A, b, s, e1, e2.
const NP: usize = 8;
type Matrix6 = SMatrix<f64, NP, NP>;
type Vector6 = SVector<f64, NP>;

/// Pixels of a window: coordinates and values in DN.
#[derive(Debug, Default)]
pub(crate) struct Samples {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub v: Vec<f64>,
}

/// Starting values.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DiscStart {
    pub centre: Point2<f64>,
    pub radius: f64,
    pub amplitude: f64,
    pub background: f64,
    pub edge_width: f64,
}

/// A converged fit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DiscFit {
    pub centre: Point2<f64>,
    pub radius: f64,
    pub amplitude: f64,
    pub background: f64,
    pub edge_width: f64,
    /// Covariance of the centre, px^2: `noise^2 (J^T J)^-1` at the estimate.
    pub centre_cov: Matrix2<f64>,
}

/// Standard normal CDF and density with one `exp`: Abramowitz & Stegun 7.1.26 for
/// `erfc` (absolute error < 1.5e-7, i.e. < 3e-5 DN on a 208 DN spot: far below the read
/// noise), whose `exp(-x^2)` is also the density's.
#[inline]
fn phi_cdf_pdf(z: f64) -> (f64, f64) {
    let x = z.abs() * std::f64::consts::FRAC_1_SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let e = (-x * x).exp(); // = exp(-z^2 / 2)
    let tail = 0.5 * poly * e; // Phi(-|z|)
    let cdf = if z >= 0.0 { 1.0 - tail } else { tail };
    (cdf, e * 0.398_942_280_401_432_7)
}

struct Normal6 {
    jtj: Matrix6,
    jtr: Vector6,
    ss: f64,
}

/// `np` = 6 fits a circle (the ellipticity stays 0), 8 an ellipse.
fn accumulate(s: &Samples, th: &Vector6, np: usize) -> Option<Normal6> {
    let (cx, cy, r, a, b, w, e1, e2) = (th[0], th[1], th[2], th[3], th[4], th[5], th[6], th[7]);
    let k2 = 1.0 - e1 * e1 - e2 * e2;
    if !(w > 0.05 && r > 0.0 && k2 > 0.04) {
        return None;
    }
    let k = k2.sqrt();
    let (ik, ik3) = (1.0 / k, 1.0 / (k * k2));
    let iw = 1.0 / w;
    let mut jtj = Matrix6::zeros();
    let mut jtr = Vector6::zeros();
    let mut ss = 0.0;
    for i in 0..s.v.len() {
        let (qx, qy) = (s.x[i] - cx, s.y[i] - cy);
        let sq = (1.0 + e1) * qx * qx + 2.0 * e2 * qx * qy + (1.0 - e1) * qy * qy;
        let rho = (sq * ik).sqrt().max(1e-9);
        let z = (r - rho) * iw;
        let (cdf, pdf) = phi_cdf_pdf(z);
        let res = b + a * cdf - s.v[i];
        ss += res * res;
        let g = a * pdf * iw;
        let i2r = 0.5 / rho;
        // d rho / d(cx, cy, e1, e2).
        let drx = -((1.0 + e1) * qx + e2 * qy) * ik / rho;
        let dry = -(e2 * qx + (1.0 - e1) * qy) * ik / rho;
        let (de1, de2) = if np == NP {
            (
                ((qx * qx - qy * qy) * ik + sq * e1 * ik3) * i2r,
                (2.0 * qx * qy * ik + sq * e2 * ik3) * i2r,
            )
        } else {
            (0.0, 0.0)
        };
        let j = [-g * drx, -g * dry, g, cdf, 1.0, -g * z, -g * de1, -g * de2];
        // Upper triangle only; mirrored below.
        for r in 0..np {
            for c in r..np {
                jtj[(r, c)] += j[r] * j[c];
            }
            jtr[r] += j[r] * res;
        }
    }
    // Unused parameters get a unit diagonal and no gradient: their step is 0.
    for k in np..NP {
        jtj[(k, k)] = 1.0;
    }
    for r in 0..np {
        for c in 0..r {
            jtj[(r, c)] = jtj[(c, r)];
        }
    }
    ss.is_finite().then_some(Normal6 { jtj, jtr, ss })
}

/// Levenberg-Marquardt fit; `None` if it fails or wanders off (then the caller keeps the
/// centroid).
pub(crate) fn fit_disc(
    s: &Samples,
    start: DiscStart,
    noise: f64,
    elliptical: bool,
) -> Option<DiscFit> {
    let np = if elliptical { NP } else { 6 };
    let m = s.v.len();
    if m < 12 {
        return None;
    }
    let mut th = Vector6::from([
        start.centre.x,
        start.centre.y,
        start.radius,
        start.amplitude,
        start.background,
        start.edge_width,
        0.0,
        0.0,
    ]);
    let mut sys = accumulate(s, &th, np)?;
    let mut mu = 1e-3;
    let mut nu = 2.0;
    let mut converged = false;
    for _ in 0..50 {
        let mut damped = sys.jtj;
        for k in 0..NP {
            damped[(k, k)] += mu * sys.jtj[(k, k)].max(1e-12);
        }
        let Some(chol) = damped.cholesky() else {
            mu *= nu;
            nu *= 2.0;
            continue;
        };
        let delta = chol.solve(&(-sys.jtr));
        let cand = th + delta;
        // In the Gauss-Newton regime (small damping) a centre step below 1e-4 px leaves
        // a next step of order 1e-8 px: take it without another evaluation. The
        // covariance then comes from J at the previous point, which differs by O(1e-4).
        if mu < 1e-2 && delta[0].abs().max(delta[1].abs()) < 1e-4 {
            th = cand;
            converged = true;
            break;
        }
        match accumulate(s, &cand, np) {
            Some(new) if new.ss < sys.ss => {
                let gain = sys.ss - new.ss;
                // 1e-5 px is a few thousandths of the centre's standard deviation even
                // for the brightest spots (>= 0.002 px at 8 bits): stopping there costs
                // nothing measurable and saves the last, quadratically tiny steps.
                let small = delta[0].abs().max(delta[1].abs()) < 1e-5 || gain <= 1e-10 * sys.ss;
                th = cand;
                sys = new;
                mu = (mu / 3.0).max(1e-12);
                nu = 2.0;
                if small {
                    converged = true;
                    break;
                }
            }
            _ => {
                if delta[0].abs().max(delta[1].abs()) < 1e-9 {
                    converged = true;
                    break;
                }
                mu *= nu;
                nu *= 2.0;
                if mu > 1e12 {
                    break;
                }
            }
        }
    }
    let moved = ((th[0] - start.centre.x).powi(2) + (th[1] - start.centre.y).powi(2)).sqrt();
    if !converged || moved > 2.0 || !(th[2] > 0.0) || !(th[3] > 0.0) || !(th[5] > 0.05) {
        return None;
    }
    let inv = sys.jtj.cholesky()?.inverse();
    // The Cramér-Rao bound at the estimate with the frame's measured pixel noise. (The
    // residual variance would also count the model's small shape mismatch, which made the
    // reported uncertainty 10-35 % conservative.)
    let s2 = noise * noise;
    let centre_cov = inv.fixed_view::<2, 2>(0, 0) * s2;
    Some(DiscFit {
        centre: Point2::new(th[0], th[1]),
        radius: th[2],
        amplitude: th[3],
        background: th[4],
        edge_width: th[5],
        centre_cov,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_cdf_is_accurate() {
        for (z, want) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_542_9),
            (-2.0, 0.022_750_131_948_179_2),
        ] {
            let (c, _) = phi_cdf_pdf(z);
            assert!((c - want).abs() < 1.5e-7, "{z}: {c}");
        }
        let (_, p) = phi_cdf_pdf(1.0);
        assert!((p - 0.241_970_724_519_143_4).abs() < 1e-15);
    }

    #[test]
    fn fits_its_own_model_exactly() {
        let (c, r, a, b, w) = (Point2::new(20.3, 19.6), 6.2, 150.0, 10.0, 0.9);
        let mut s = Samples {
            x: vec![],
            y: vec![],
            v: vec![],
        };
        for y in 8..32 {
            for x in 8..32 {
                let rho = ((x as f64 - c.x).powi(2) + (y as f64 - c.y).powi(2)).sqrt();
                s.x.push(x as f64);
                s.y.push(y as f64);
                s.v.push(b + a * phi_cdf_pdf((r - rho) / w).0);
            }
        }
        let start = DiscStart {
            centre: Point2::new(20.0, 20.0),
            radius: 5.0,
            amplitude: 120.0,
            background: 12.0,
            edge_width: 1.2,
        };
        // Exact data: ss = 0 makes the covariance 0/0; add a tiny ripple.
        for (i, v) in s.v.iter_mut().enumerate() {
            *v += 1e-6 * ((i % 3) as f64 - 1.0);
        }
        let f = fit_disc(&s, start, 1e-6, false).unwrap();
        assert!((f.centre - c).norm() < 1e-6, "{:?}", f.centre);
        assert!((f.radius - r).abs() < 1e-6 && (f.edge_width - w).abs() < 1e-6);
    }
}
