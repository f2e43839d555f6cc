//! Maximum-likelihood homography: exact plane points, noisy image points.
//!
//! Minimises the image reprojection error `sum_i |p_i - pi(G P_i)|^2` over the eight
//! free entries of `G = image_from_plane` (h9 = 1) by Levenberg-Marquardt from a closed
//! form (spec section 1; Hartley & Zisserman, MVG sec. 4.2.6 and result 5.2). The
//! problem is solved in Hartley-normalised coordinates, where h9 = 1 is safe: there h9 is
//! the mean of the points' projective depths, which all share one sign for a real view.
//! A similarity of the pixels scales the cost uniformly, so the minimiser is the same.
//!
//! The normal equations are 8 x 8 and accumulated point by point in fixed-size
//! matrices: no allocation per iteration (see `docs/decisions.md` for why this hot path
//! does not use the generic [`crate::lsq`] solver).

use nalgebra::{Matrix2, Matrix3, Point2, SMatrix, SVector, Vector2, Vector3};

use super::harker::harker_normalised;
use super::{Homography, Normalised, validate};
use crate::{GeometryError, Result};

type Matrix8 = SMatrix<f64, 8, 8>;
type Vector8 = SVector<f64, 8>;

/// Options of the ML refinement. Build by value:
/// `MlConfig::default().max_iterations(30).pixel_sigma(0.5)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MlConfig {
    /// Maximum accepted LM steps. Default 50 (2-4 are typical from the closed form).
    pub max_iterations: usize,
    /// Known image noise, px per coordinate, for the covariance. Default `None`: estimated
    /// from the residuals as `sqrt(SS / (2n - 8))` (no covariance at n = 4).
    pub pixel_sigma: Option<f64>,
}

impl Default for MlConfig {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            pixel_sigma: None,
        }
    }
}

impl MlConfig {
    /// Set the maximum number of accepted steps.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Use a known pixel noise (per coordinate) for the covariance.
    pub fn pixel_sigma(mut self, sigma: f64) -> Self {
        self.pixel_sigma = Some(sigma);
        self
    }
}

/// Result of [`refine_ml`] / [`estimate`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct MlEstimate {
    /// The refined homography.
    pub homography: Homography,
    /// RMS over points of the reprojection distance, px (per coordinate: / sqrt(2)).
    pub rms_px: f64,
    /// Estimated image noise per coordinate, `sqrt(SS / (2n - 8))`, px; `None` at n = 4.
    pub sigma_px: Option<f64>,
    /// Accepted LM steps.
    pub iterations: usize,
    /// Whether a convergence test was met (false: iteration limit or stalled far from
    /// a stationary point).
    pub converged: bool,
    /// Covariance of H and of mapped points; `None` when no noise level is known
    /// (n = 4 without [`MlConfig::pixel_sigma`]).
    pub covariance: Option<HomographyCovariance>,
}

/// First-order covariance of an ML homography, `sigma^2 (J^T J)^-1`, in pixel units.
///
/// Parameters are the eight entries (row-major, `[2][2]` excluded) of the matrix scaled
/// so that `[2][2] = 1`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct HomographyCovariance {
    image_from_plane: Matrix8,
    sigma_px: f64,
    g: Matrix3<f64>,
    h: Matrix3<f64>,
}

impl HomographyCovariance {
    /// 8x8 covariance of the entries of `image_from_plane` (`[2][2] = 1`).
    pub fn image_from_plane(&self) -> &SMatrix<f64, 8, 8> {
        &self.image_from_plane
    }

    /// The pixel noise (per coordinate) the covariance was computed with.
    pub fn sigma_px(&self) -> f64 {
        self.sigma_px
    }

    /// 8x8 covariance of the entries of `plane_from_image` (`[2][2] = 1`), propagated
    /// through the inverse (`dH = -H dG H`).
    pub fn plane_from_image(&self) -> SMatrix<f64, 8, 8> {
        let h = &self.h;
        let h22 = h[(2, 2)];
        let mut a = Matrix8::zeros();
        for k in 0..8 {
            let (r, c) = (k / 3, k % 3);
            // dH = -H E_rc H = -(column r of H)(row c of H)
            let dh = -(h.column(r) * h.row(c));
            let d = dh / h22 - h * (dh[(2, 2)] / (h22 * h22));
            for j in 0..8 {
                a[(j, k)] = d[(j / 3, j % 3)];
            }
        }
        a * self.image_from_plane * a.transpose()
    }

    /// Covariance (px^2) of the predicted image of an exact plane point.
    pub fn image_point(&self, plane: &Point2<f64>) -> Option<Matrix2<f64>> {
        let j = image_point_jacobian(&self.g, plane)?;
        Some(j * self.image_from_plane * j.transpose())
    }

    /// Covariance (plane units^2) of a pixel mapped to the plane, from the homography's
    /// uncertainty plus, optionally, the pixel's own covariance `image_cov` (px^2).
    pub fn plane_point(
        &self,
        image: &Point2<f64>,
        image_cov: Option<&Matrix2<f64>>,
    ) -> Option<Matrix2<f64>> {
        let h = &self.h;
        let y = h * Vector3::new(image.x, image.y, 1.0);
        if y.z.abs() < 1e-300 {
            return None;
        }
        let (x0, x1) = (y.x / y.z, y.y / y.z);
        let pt = [x0, x1, 1.0];
        let mut jg = SMatrix::<f64, 2, 8>::zeros();
        for k in 0..8 {
            let (r, c) = (k / 3, k % 3);
            jg[(0, k)] = -(h[(0, r)] - x0 * h[(2, r)]) * pt[c];
            jg[(1, k)] = -(h[(1, r)] - x1 * h[(2, r)]) * pt[c];
        }
        let mut cov = jg * self.image_from_plane * jg.transpose();
        if let Some(sq) = image_cov {
            let mut jq = Matrix2::zeros();
            for c in 0..2 {
                jq[(0, c)] = (h[(0, c)] - x0 * h[(2, c)]) / y.z;
                jq[(1, c)] = (h[(1, c)] - x1 * h[(2, c)]) / y.z;
            }
            cov += jq * sq * jq.transpose();
        }
        Some(cov)
    }
}

/// d pi(G P) / d g (2 x 8) for G with [2][2] = 1.
fn image_point_jacobian(g: &Matrix3<f64>, p: &Point2<f64>) -> Option<SMatrix<f64, 2, 8>> {
    let w = g[(2, 0)] * p.x + g[(2, 1)] * p.y + g[(2, 2)];
    if w.abs() < 1e-300 {
        return None;
    }
    let u = (g[(0, 0)] * p.x + g[(0, 1)] * p.y + g[(0, 2)]) / w;
    let v = (g[(1, 0)] * p.x + g[(1, 1)] * p.y + g[(1, 2)]) / w;
    let (a, b, c) = (p.x / w, p.y / w, 1.0 / w);
    Some(SMatrix::<f64, 2, 8>::from_row_slice(&[
        a,
        b,
        c,
        0.0,
        0.0,
        0.0,
        -u * a,
        -u * b,
        0.0,
        0.0,
        0.0,
        a,
        b,
        c,
        -v * a,
        -v * b,
    ]))
}

/// The full default estimate: Harker-O'Leary closed form, then ML refinement.
/// Corresponds to OpenCV's `cv::findHomography(src, dst, 0)` (DLT + LM) with the closed
/// form swapped for Harker's.
///
/// # Example
///
/// ```
/// use spotcal_geometry::homography::estimate;
/// use spotcal_geometry::nalgebra::Point2;
///
/// // Five plane points (mm) and where a camera sees them (px), with a little noise.
/// let plane = [(0.0, 0.0), (60.0, 0.0), (0.0, 45.0), (35.0, 70.0), (75.0, 40.0)];
/// let pixel = [(400.0, 300.0), (550.1, 297.0), (404.4, 408.0), (492.0, 467.9), (590.0, 394.0)];
/// let plane: Vec<_> = plane.iter().map(|&(x, y)| Point2::new(x, y)).collect();
/// let image: Vec<_> = pixel.iter().map(|&(x, y)| Point2::new(x, y)).collect();
/// let fit = estimate(&image, &plane)?;
/// // With n > 4 the noise level is estimated and the covariance reported.
/// assert!(fit.sigma_px.is_some() && fit.covariance.is_some());
/// # Ok::<(), spotcal_geometry::GeometryError>(())
/// ```
pub fn estimate(image: &[Point2<f64>], plane: &[Point2<f64>]) -> Result<MlEstimate> {
    // Validate and normalise once for both stages.
    let nd = validate(image, plane)?;
    let hn = harker_normalised(&nd)?;
    let gn = hn.try_inverse().ok_or_else(|| GeometryError::Degenerate {
        reason: "homography is singular (are the points collinear?)".into(),
    })?;
    refine_normalised(&nd, gn, &MlConfig::default())
}

/// Refine `initial` to the maximum-likelihood homography (see the module docs).
///
/// Errors: as the closed forms for invalid input; [`GeometryError::Degenerate`] when the
/// initial homography puts a point behind the camera's horizon or the normal equations
/// are singular.
pub fn refine_ml(
    initial: &Homography,
    image: &[Point2<f64>],
    plane: &[Point2<f64>],
    config: &MlConfig,
) -> Result<MlEstimate> {
    if let Some(s) = config.pixel_sigma
        && !(s.is_finite() && s > 0.0)
    {
        return Err(GeometryError::InvalidParameter {
            name: "pixel_sigma",
            reason: format!("must be finite and positive, got {s}"),
        });
    }
    let nd = validate(image, plane)?;
    // G_n = T_img G T_pl^-1.
    let gn = nd.image_t.matrix() * initial.image_from_plane() * nd.plane_t.inverse_matrix();
    refine_normalised(&nd, gn, config)
}

/// The LM loop on normalised points from `gn = image_n_from_plane_n` (any scale).
fn refine_normalised(nd: &Normalised, gn: Matrix3<f64>, config: &MlConfig) -> Result<MlEstimate> {
    let s_img = nd.image_t.scale;
    if !(gn[(2, 2)].abs() > 1e-8 * gn.norm()) {
        return Err(GeometryError::Degenerate {
            reason: "initial homography maps the plane points' centroid to infinity".into(),
        });
    }
    let gn = gn / gn[(2, 2)];
    let mut g = Vector8::from_row_slice(&[
        gn[(0, 0)],
        gn[(0, 1)],
        gn[(0, 2)],
        gn[(1, 0)],
        gn[(1, 1)],
        gn[(1, 2)],
        gn[(2, 0)],
        gn[(2, 1)],
    ]);
    // Every projective depth starts positive (their mean is h9 = 1) and must stay so:
    // no point may cross the horizon during the iterations.
    let mut sys =
        accumulate(&g, &nd.plane, &nd.image).ok_or_else(|| GeometryError::Degenerate {
            reason: "initial homography puts a plane point at or beyond the horizon".into(),
        })?;

    // Marquardt scaling: the damping term is mu * diag(J^T J), so mu is dimensionless.
    let mut mu = 1e-6;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < config.max_iterations {
        if sys.ss == 0.0 || sys.jtr.amax() <= 1e-15 * (1.0 + sys.ss.sqrt()) {
            converged = true;
            break;
        }
        let mut damped = sys.jtj;
        for k in 0..8 {
            damped[(k, k)] += mu * sys.jtj[(k, k)].max(1e-12);
        }
        let Some(chol) = damped.cholesky() else {
            mu *= nu;
            nu *= 2.0;
            if mu > 1e20 {
                break;
            }
            continue;
        };
        let delta = chol.solve(&(-sys.jtr));
        let g_new = g + delta;
        let candidate = accumulate(&g_new, &nd.plane, &nd.image);
        let predicted = {
            let mut d = delta;
            for k in 0..8 {
                d[k] *= mu * sys.jtj[(k, k)].max(1e-12);
            }
            delta.dot(&(d - sys.jtr))
        };
        match candidate {
            Some(new) if new.ss < sys.ss => {
                let rho = (sys.ss - new.ss) / predicted.max(f64::MIN_POSITIVE);
                mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                let small_step = delta.norm() <= 1e-12 * (g.norm() + 1e-12);
                // Gauss-Newton converges quadratically here: once a step gains less than
                // 1e-10 of the cost it moved the parameters by ~1e-5 of their standard
                // deviation, and the next step would move them by far less.
                let small_gain = sys.ss - new.ss <= 1e-10 * sys.ss;
                g = g_new;
                sys = new;
                iterations += 1;
                if small_step || small_gain {
                    converged = true;
                    break;
                }
            }
            _ => {
                // No decrease: at the minimum to machine precision if the step is tiny.
                if delta.norm() <= 1e-12 * (g.norm() + 1e-12) {
                    converged = true;
                    break;
                }
                mu *= nu;
                nu *= 2.0;
                if mu > 1e20 {
                    converged = true;
                    break;
                }
            }
        }
    }

    let gn = Matrix3::new(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], 1.0);
    let g_pix_raw = nd.image_t.inverse_matrix() * gn * nd.plane_t.matrix();
    let homography = Homography::from_image_from_plane(g_pix_raw)?;

    let n = nd.image.len();
    let rms_px = (sys.ss / n as f64).sqrt() / s_img;
    let sigma_px = (n > 4).then(|| (sys.ss / (2 * n - 8) as f64).sqrt() / s_img);
    let covariance = match config.pixel_sigma.or(sigma_px) {
        Some(sigma) => {
            let inv = sys
                .jtj
                .cholesky()
                .ok_or_else(|| GeometryError::Degenerate {
                    reason: "normal equations of the ML homography are singular".into(),
                })?
                .inverse();
            let sigma_n = sigma * s_img;
            let cov_n = inv * (sigma_n * sigma_n);
            // d g_pix / d g_n for g_pix = vec8(M / M22), M = T_img^-1 G_n T_pl.
            let (ti, tp) = (nd.image_t.inverse_matrix(), nd.plane_t.matrix());
            let m22 = g_pix_raw[(2, 2)];
            let mut a = Matrix8::zeros();
            for k in 0..8 {
                // T_img^-1 E_rc T_pl = (column r of T_img^-1)(row c of T_pl).
                let dm = ti.column(k / 3) * tp.row(k % 3);
                let d = dm / m22 - g_pix_raw * (dm[(2, 2)] / (m22 * m22));
                for j in 0..8 {
                    a[(j, k)] = d[(j / 3, j % 3)];
                }
            }
            let g_pix = g_pix_raw / m22;
            let h = g_pix
                .try_inverse()
                .ok_or_else(|| GeometryError::Degenerate {
                    reason: "homography is singular".into(),
                })?;
            Some(HomographyCovariance {
                image_from_plane: a * cov_n * a.transpose(),
                sigma_px: sigma,
                g: g_pix,
                h,
            })
        }
        None => None,
    };
    Ok(MlEstimate {
        homography,
        rms_px,
        sigma_px,
        iterations,
        converged,
        covariance,
    })
}

struct Normal {
    jtj: Matrix8,
    jtr: Vector8,
    ss: f64,
}

/// Accumulate J^T J, J^T r and the sum of squares; `None` if a depth is not positive.
///
/// Per point, with `q = (X, Y, 1) / w`, the two Jacobian rows are
/// `ju = [q, 0, -u q_xy]` and `jv = [0, q, -v q_xy]`, so `J^T J` has two equal 3x3
/// diagonal blocks `sum q q^T`, a zero off-diagonal block, and 3x2 / 2x2 blocks in the
/// last two columns: about 30 products per point instead of 128 for two dense updates.
#[inline]
fn accumulate(g: &Vector8, plane: &[Point2<f64>], image: &[Point2<f64>]) -> Option<Normal> {
    let mut qq = Matrix3::zeros(); // sum q q^T
    let mut uq = SMatrix::<f64, 3, 2>::zeros(); // sum u q q_xy^T
    let mut vq = SMatrix::<f64, 3, 2>::zeros(); // sum v q q_xy^T
    let mut ww = Matrix2::zeros(); // sum (u^2 + v^2) q_xy q_xy^T
    let mut jtr = Vector8::zeros();
    let mut ss = 0.0;
    for (pt, p) in plane.iter().zip(image) {
        let w = g[6] * pt.x + g[7] * pt.y + 1.0;
        if !(w > 1e-12) {
            return None;
        }
        let iw = 1.0 / w;
        let u = (g[0] * pt.x + g[1] * pt.y + g[2]) * iw;
        let v = (g[3] * pt.x + g[4] * pt.y + g[5]) * iw;
        let (ru, rv) = (u - p.x, v - p.y);
        ss += ru * ru + rv * rv;
        let q = Vector3::new(pt.x * iw, pt.y * iw, iw);
        let qxy = Vector2::new(q.x, q.y);
        qq += q * q.transpose();
        uq += (q * u) * qxy.transpose();
        vq += (q * v) * qxy.transpose();
        ww += qxy * qxy.transpose() * (u * u + v * v);
        let (a, b) = (q * ru, q * rv);
        let c = -(u * ru + v * rv);
        jtr[0] += a.x;
        jtr[1] += a.y;
        jtr[2] += a.z;
        jtr[3] += b.x;
        jtr[4] += b.y;
        jtr[5] += b.z;
        jtr[6] += c * qxy.x;
        jtr[7] += c * qxy.y;
    }
    if !ss.is_finite() {
        return None;
    }
    let mut jtj = Matrix8::zeros();
    jtj.fixed_view_mut::<3, 3>(0, 0).copy_from(&qq);
    jtj.fixed_view_mut::<3, 3>(3, 3).copy_from(&qq);
    jtj.fixed_view_mut::<3, 2>(0, 6).copy_from(&(-uq));
    jtj.fixed_view_mut::<3, 2>(3, 6).copy_from(&(-vq));
    jtj.fixed_view_mut::<2, 3>(6, 0)
        .copy_from(&(-uq.transpose()));
    jtj.fixed_view_mut::<2, 3>(6, 3)
        .copy_from(&(-vq.transpose()));
    jtj.fixed_view_mut::<2, 2>(6, 6).copy_from(&ww);
    Some(Normal { jtj, jtr, ss })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> (Vec<Point2<f64>>, Vec<Point2<f64>>, Homography) {
        let g = Matrix3::new(3.0, 0.4, 320.0, -0.1, 2.5, 240.0, 1e-3, 2e-3, 1.0);
        let h = Homography::from_image_from_plane(g).unwrap();
        let plane: Vec<_> = (0..9)
            .map(|i| Point2::new((i % 3) as f64 * 40.0 - 40.0, (i / 3) as f64 * 30.0 - 30.0))
            .collect();
        let image = plane.iter().map(|q| h.to_image(q).unwrap()).collect();
        (image, plane, h)
    }

    #[test]
    fn exact_data_stays_exact_and_reports_zero_residual() {
        let (image, plane, h) = scene();
        let est = estimate(&image, &plane).unwrap();
        assert!(est.converged);
        assert!(est.rms_px < 1e-9);
        let err = (est.homography.image_from_plane() - h.image_from_plane()).norm();
        assert!(err < 1e-9 * h.image_from_plane().norm());
    }

    #[test]
    fn refines_from_a_perturbed_start_and_covariance_matches_finite_differences() {
        let (mut image, plane, h) = scene();
        // Deterministic "noise".
        for (i, p) in image.iter_mut().enumerate() {
            p.x += 0.3 * ((i * 7 % 5) as f64 - 2.0);
            p.y += 0.2 * ((i * 3 % 4) as f64 - 1.5);
        }
        let mut start = *h.image_from_plane();
        start[(0, 2)] += 5.0;
        start[(2, 0)] += 1e-4;
        let start = Homography::from_image_from_plane(start).unwrap();
        let est = refine_ml(
            &start,
            &image,
            &plane,
            &MlConfig::default().pixel_sigma(1.0),
        )
        .unwrap();
        assert!(est.converged);
        let closed = estimate(&image, &plane).unwrap();
        let diff =
            (est.homography.image_from_plane() - closed.homography.image_from_plane()).norm();
        assert!(diff < 1e-8, "two starts, two minima: {diff}");
        // Covariance of the predicted image point equals J (J^T J)^-1 J^T from the
        // pixel-domain Jacobian: compare with a direct computation in pixel units.
        let cov = est.covariance.unwrap();
        let g = *est.homography.image_from_plane();
        let mut jtj = Matrix8::zeros();
        for q in &plane {
            let j = image_point_jacobian(&g, q).unwrap();
            jtj += j.transpose() * j;
        }
        let direct = jtj.try_inverse().unwrap();
        let rel = (direct - cov.image_from_plane()).norm() / direct.norm();
        assert!(rel < 1e-6, "covariance mismatch {rel}");
        // Plane-point covariance through the inverse agrees with a numerical derivative.
        let pix = Point2::new(300.0, 200.0);
        let c1 = cov.plane_point(&pix, None).unwrap();
        let mut jn = SMatrix::<f64, 2, 8>::zeros();
        for k in 0..8 {
            let mut gp = g;
            let step = 1e-7 * g[(k / 3, k % 3)].abs().max(1e-6);
            gp[(k / 3, k % 3)] += step;
            let mut gm = g;
            gm[(k / 3, k % 3)] -= step;
            let xp = super::super::apply(&gp.try_inverse().unwrap(), &pix).unwrap();
            let xm = super::super::apply(&gm.try_inverse().unwrap(), &pix).unwrap();
            let d = (xp - xm) / (2.0 * step);
            jn[(0, k)] = d.x;
            jn[(1, k)] = d.y;
        }
        let c2 = jn * cov.image_from_plane() * jn.transpose();
        assert!((c1 - c2).norm() < 1e-5 * c2.norm(), "{c1} vs {c2}");
        let _ = cov.plane_from_image();
    }
}
