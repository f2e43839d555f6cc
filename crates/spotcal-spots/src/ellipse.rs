//! Direct least-squares ellipse fit.
//!
//! [`fit_ellipse`] is the ellipse-specific direct least-squares fit of Fitzgibbon, Pilu &
//! Fisher ("Direct least square fitting of ellipses", IEEE TPAMI 21(5), 1999) in the
//! numerically stable form of Halír & Flusser ("Numerically stable direct least squares
//! fitting of ellipses", WSCG 1998). It is the counterpart of OpenCV's
//! `cv::fitEllipseDirect`. The fit minimises the algebraic distance of the points to a conic
//! under the constraint `4ac - b^2 = 1`, which makes the answer an ellipse whatever the data;
//! it is closed-form (one 3x3 eigenproblem), exact on noise-free points and biased towards
//! smaller ellipses under noise.
//!
//! # Conventions
//!
//! Image coordinates: x right, y down, the centre of the top-left pixel at (0, 0). Conics are
//! `[a, b, c, d, e, f]` for `a x^2 + b xy + c y^2 + d x + e y + f = 0`.

use nalgebra::{Matrix3, Point2, Schur, SymmetricEigen, Vector2, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};
use thiserror::Error;

/// Errors of the ellipse fit and of [`Ellipse::from_conic`].
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EllipseError {
    /// Fewer points than needed.
    #[error("not enough points: needed {needed}, got {got}")]
    NotEnoughPoints {
        /// Minimum number required.
        needed: usize,
        /// Number supplied.
        got: usize,
    },
    /// The data do not determine an ellipse.
    #[error("degenerate configuration: {reason}")]
    Degenerate {
        /// What is degenerate.
        reason: String,
    },
}

fn degenerate(reason: &str) -> EllipseError {
    EllipseError::Degenerate {
        reason: reason.to_owned(),
    }
}

/// Ellipse in centre form: centre, semi-axes a >= b > 0, angle of the major axis from +x in
/// (-pi/2, pi/2] (image coords, y down).
///
/// The angle is measured from +x towards +y, which on screen (y down) is clockwise. For a
/// circle (a == b) the angle is arbitrary; [`Ellipse::from_conic`] returns 0 then. This is
/// the form of OpenCV's `cv::RotatedRect` returned by `cv::fitEllipseDirect`, except that
/// OpenCV gives full axis lengths and an angle in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Ellipse {
    /// Centre, in pixel coordinates.
    pub centre: Point2<f64>,
    /// Semi-major axis a (pixels), `a >= b`.
    pub semi_major: f64,
    /// Semi-minor axis b (pixels), `b > 0`.
    pub semi_minor: f64,
    /// Angle of the major axis from +x towards +y, radians, in (-pi/2, pi/2].
    pub angle: f64,
}

impl Ellipse {
    /// Ratio of the semi-axes b / a, in (0, 1] (1 for a circle).
    pub fn axis_ratio(&self) -> f64 {
        self.semi_minor / self.semi_major
    }

    /// Area pi a b.
    pub fn area(&self) -> f64 {
        PI * self.semi_major * self.semi_minor
    }

    /// Unit vectors along the major and the minor axis.
    fn axes(&self) -> (Vector2<f64>, Vector2<f64>) {
        let (s, c) = self.angle.sin_cos();
        (Vector2::new(c, s), Vector2::new(-s, c))
    }

    /// Conic coefficients before normalisation, scaled by a^2 b^2 (so that nothing overflows
    /// for small axes).
    fn raw_conic(&self) -> [f64; 6] {
        let (a2, b2) = (self.semi_major.powi(2), self.semi_minor.powi(2));
        let (s, c) = self.angle.sin_cos();
        let qa = b2 * c * c + a2 * s * s;
        let qb = 2.0 * c * s * (b2 - a2);
        let qc = a2 * c * c + b2 * s * s;
        let (x0, y0) = (self.centre.x, self.centre.y);
        let qd = -2.0 * qa * x0 - qb * y0;
        let qe = -qb * x0 - 2.0 * qc * y0;
        let qf = qa * x0 * x0 + qb * x0 * y0 + qc * y0 * y0 - a2 * b2;
        [qa, qb, qc, qd, qe, qf]
    }

    /// The implicit form `a x^2 + b xy + c y^2 + d x + e y + f = 0`, normalised to unit
    /// Euclidean norm, with the sign chosen so that the polynomial is negative inside the
    /// ellipse and positive outside (`a + c > 0`).
    pub fn conic(&self) -> [f64; 6] {
        let raw = self.raw_conic();
        let norm = raw.iter().map(|v| v * v).sum::<f64>().sqrt();
        raw.map(|v| v / norm)
    }

    /// The ellipse of a conic `a x^2 + b xy + c y^2 + d x + e y + f = 0` (any scale and sign).
    ///
    /// Errors with [`EllipseError::Degenerate`] when a coefficient is not finite, when the
    /// conic is not an ellipse (`4ac - b^2 <= 0`: hyperbola, parabola, line pair; or too
    /// elongated to be resolved in floating point) or when it is an ellipse without real points
    /// (imaginary ellipse, or a single point).
    pub fn from_conic(c: &[f64; 6]) -> Result<Self, EllipseError> {
        if !c.iter().all(|v| v.is_finite()) {
            return Err(degenerate("non-finite conic coefficient"));
        }
        let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(scale > 0.0) {
            return Err(degenerate("all conic coefficients are zero"));
        }
        let [qa, qb, qc, qd, qe, qf] = c.map(|v| v / scale);
        let disc = 4.0 * qa * qc - qb * qb;
        // Relative to the size of the quadratic part: 4 * lambda_min * lambda_max against
        // (lambda_min + lambda_max)^2, about 4 (b/a)^2; below this the shape is lost in
        // rounding.
        if !(disc > 1e-13 * (qa * qa + 0.5 * qb * qb + qc * qc)) {
            return Err(degenerate("conic is not an ellipse (4ac - b^2 <= 0)"));
        }
        let x0 = (qb * qe - 2.0 * qc * qd) / disc;
        let y0 = (qb * qd - 2.0 * qa * qe) / disc;
        // Value of the polynomial at the centre.
        let mut f0 = qf + 0.5 * (qd * x0 + qe * y0);
        let (mut qa, mut qb, mut qc) = (qa, qb, qc);
        if qa + qc < 0.0 {
            (qa, qb, qc, f0) = (-qa, -qb, -qc, -f0);
        }
        if !(f0 < 0.0) {
            return Err(degenerate(
                "conic is an imaginary ellipse or a single point (no real points)",
            ));
        }
        // Eigenvalues of [[a, b/2], [b/2, c]], the small one from the determinant (stable).
        let lambda_max = 0.5 * (qa + qc) + (0.5 * (qa - qc)).hypot(0.5 * qb);
        let lambda_min = 0.25 * disc / lambda_max;
        let semi_major = (-f0 / lambda_min).sqrt();
        let mut semi_minor = (-f0 / lambda_max).sqrt();
        if semi_minor > semi_major {
            // Rounding for a circle.
            semi_minor = semi_major;
        }
        // a = lmin c^2 + lmax s^2 etc. with (c, s) the major axis: tan 2theta = -b / (c - a)
        // with the signs of sin 2theta and cos 2theta.
        let mut angle = 0.5 * (-qb).atan2(qc - qa);
        if angle <= -FRAC_PI_2 {
            angle += PI;
        }
        let e = Ellipse {
            centre: Point2::new(x0, y0),
            semi_major,
            semi_minor,
            angle,
        };
        if [x0, y0, semi_major, semi_minor, angle]
            .iter()
            .all(|v| v.is_finite())
            && semi_minor > 0.0
        {
            Ok(e)
        } else {
            Err(degenerate("conic gives a non-finite ellipse"))
        }
    }

    /// Algebraic distance of `p`: the value at `p` of the unit-norm polynomial of
    /// [`Ellipse::conic`], negative inside, zero on the ellipse, positive outside.
    ///
    /// It is what [`fit_ellipse`] minimises (in normalised coordinates). It is computed in the
    /// ellipse's own frame, which avoids the cancellation of evaluating the coefficients far
    /// from the origin.
    pub fn algebraic_distance(&self, p: Point2<f64>) -> f64 {
        let raw = self.raw_conic();
        let norm = raw.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (major, minor) = self.axes();
        let d = p - self.centre;
        let (u, v) = (d.dot(&major), d.dot(&minor));
        let (a2, b2) = (self.semi_major.powi(2), self.semi_minor.powi(2));
        (b2 * u * u + a2 * v * v - a2 * b2) / norm
    }

    /// Point of parameter `t` (radians): `centre + a cos(t) u + b sin(t) v`, with u the unit
    /// vector of the major axis (angle `angle` from +x) and v = u turned by +pi/2 (towards +y).
    ///
    /// t = 0 is the end of the major axis at `angle`; increasing t runs counter-clockwise in
    /// the (x, y) frame, clockwise as displayed with y down.
    pub fn point_at(&self, t: f64) -> Point2<f64> {
        let (major, minor) = self.axes();
        let (s, c) = t.sin_cos();
        self.centre + major * (self.semi_major * c) + minor * (self.semi_minor * s)
    }
}

/// Direct least-squares ellipse fit to `points` (Halír & Flusser 1998, the numerically stable
/// form of Fitzgibbon, Pilu & Fisher 1999; OpenCV's `cv::fitEllipseDirect`).
///
/// The points are first centred on their mean and scaled to unit RMS distance from it; the
/// conic is fitted in those coordinates and the normalisation is then undone (exactly, on the
/// centre and axes of the ellipse, which is the same as undoing it on the conic but keeps the
/// precision for spots far from the image origin). In normalised coordinates, with
/// D1 = [x^2, xy, y^2] and D2 = [x, y, 1] the two halves of the design matrix, the scatter
/// matrices S1 = D1'D1, S2 = D1'D2, S3 = D2'D2 give T = -S3^-1 S2' and the reduced scatter
/// matrix S1 + S2 T; the quadratic part a1 of the conic is the eigenvector of
/// M = C1^-1 (S1 + S2 T), with C1 the constraint matrix of 4ac - b^2, that satisfies
/// 4ac - b^2 > 0, and the linear part is a2 = T a1. The eigenvectors of the non-symmetric M
/// are taken from its real Schur form's eigenvalues, each as the null vector of M - lambda I
/// (the largest cross product of two of its rows). Should several satisfy the constraint
/// (only possible through rounding), the one with the smallest algebraic residual is kept.
///
/// The fit is exact on noise-free points of an ellipse (at least five in general position);
/// with noise it is biased towards smaller ellipses, like every algebraic fit.
///
/// # Errors
///
/// - [`EllipseError::NotEnoughPoints`] `{ needed: 5, got }` for fewer than five points.
/// - [`EllipseError::Degenerate`] for non-finite coordinates; all points (nearly) identical;
///   collinear points; points that do not determine a unique conic (fewer than five distinct
///   points in general position); or no eigenvector meeting the ellipse constraint.
pub fn fit_ellipse(points: &[Point2<f64>]) -> Result<Ellipse, EllipseError> {
    const NEEDED: usize = 5;
    if points.len() < NEEDED {
        return Err(EllipseError::NotEnoughPoints {
            needed: NEEDED,
            got: points.len(),
        });
    }
    if !points.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
        return Err(degenerate("non-finite point coordinate"));
    }

    // Normalisation: mean and RMS distance from it.
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector2::zeros(), |acc: Vector2<f64>, p| acc + p.coords)
        / n;
    let spread = (points
        .iter()
        .map(|p| (p.coords - mean).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if !(mean.x.is_finite() && mean.y.is_finite() && spread.is_finite()) {
        return Err(degenerate("coordinates too large to fit"));
    }
    if !(spread > 1e-12 * mean.amax()) || !(spread > 0.0) {
        return Err(degenerate("all points coincide"));
    }
    let inv = 1.0 / spread;

    // Scatter matrices in normalised coordinates.
    let mut s1 = Matrix3::<f64>::zeros();
    let mut s2 = Matrix3::<f64>::zeros();
    let mut s3 = Matrix3::<f64>::zeros();
    for p in points {
        let q = (p.coords - mean) * inv;
        let d1 = Vector3::new(q.x * q.x, q.x * q.y, q.y * q.y);
        let d2 = Vector3::new(q.x, q.y, 1.0);
        s1 += d1 * d1.transpose();
        s2 += d1 * d2.transpose();
        s3 += d2 * d2.transpose();
    }

    // Collinear points: the 2x2 second-moment block is singular (its trace is n).
    let (sxx, sxy, syy) = (s3[(0, 0)], s3[(0, 1)], s3[(1, 1)]);
    let small = 0.5 * (sxx + syy) - (0.5 * (sxx - syy)).hypot(sxy);
    if !(small > 1e-12 * (sxx + syy)) {
        return Err(degenerate("points are collinear"));
    }
    let Some(chol) = s3.cholesky() else {
        return Err(degenerate("points are collinear"));
    };
    let t = -chol.solve(&s2.transpose());
    let reduced = s1 + s2 * t;
    let reduced = 0.5 * (reduced + reduced.transpose());
    if !reduced.iter().all(|v| v.is_finite()) {
        return Err(degenerate("non-finite scatter matrix"));
    }

    // rank(reduced) = rank(design matrix) - 3: a unique conic needs rank 5, i.e. at most one
    // (near) zero eigenvalue of the positive semi-definite reduced matrix.
    let Some(sym) = SymmetricEigen::try_new(reduced, f64::EPSILON, 1000) else {
        return Err(degenerate("eigen-decomposition did not converge"));
    };
    let mut ev = sym.eigenvalues;
    ev.as_mut_slice().sort_by(f64::total_cmp);
    if !(ev[1] > 1e-12 * ev[2]) {
        return Err(degenerate(
            "points do not determine a unique conic (fewer than five in general position)",
        ));
    }

    // M = C1^-1 reduced, C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]].
    let m = Matrix3::from_rows(&[reduced.row(2) * 0.5, -reduced.row(1), reduced.row(0) * 0.5]);
    let Some(schur) = Schur::try_new(m, f64::EPSILON, 1000) else {
        return Err(degenerate("eigen-decomposition did not converge"));
    };
    let m_scale = m.amax();
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for lambda in schur.complex_eigenvalues().iter() {
        // The eigenvalues are real in exact arithmetic (M is similar to a symmetric matrix
        // when the reduced matrix is definite); allow rounding in the imaginary part.
        if !(lambda.im.abs() <= 1e-8 * m_scale) {
            continue;
        }
        let Some(a1) = null_vector(&(m - Matrix3::identity() * lambda.re)) else {
            continue;
        };
        let constraint = 4.0 * a1[0] * a1[2] - a1[1] * a1[1];
        if !(constraint > 0.0) {
            continue;
        }
        // Algebraic residual a' S a under 4ac - b^2 = 1.
        let residual = (a1.transpose() * reduced * a1)[(0, 0)] / constraint;
        if best.is_none_or(|(r, _)| residual < r) {
            best = Some((residual, a1));
        }
    }
    let Some((_, a1)) = best else {
        return Err(degenerate(
            "no eigenvector satisfies the ellipse constraint",
        ));
    };
    let a2 = t * a1;
    let normalised = Ellipse::from_conic(&[a1[0], a1[1], a1[2], a2[0], a2[1], a2[2]])?;

    // Undo the normalisation: x = mean + spread * q.
    let e = Ellipse {
        centre: Point2::from(mean + normalised.centre.coords * spread),
        semi_major: normalised.semi_major * spread,
        semi_minor: normalised.semi_minor * spread,
        angle: normalised.angle,
    };
    if e.semi_minor > 0.0 && e.semi_major.is_finite() {
        Ok(e)
    } else {
        Err(degenerate("fitted ellipse is not finite"))
    }
}

/// Unit null vector of a rank-2 3x3 matrix: the largest cross product of two of its rows.
/// `None` when the rank is below 2 (a repeated eigenvalue: no unique eigenvector).
fn null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let r: [Vector3<f64>; 3] = [0, 1, 2].map(|i| a.row(i).transpose());
    let candidates = [r[0].cross(&r[1]), r[0].cross(&r[2]), r[1].cross(&r[2])];
    let best = candidates
        .into_iter()
        .max_by(|u, v| u.norm_squared().total_cmp(&v.norm_squared()))?;
    let norm = best.norm();
    let rows = r.iter().map(|v| v.norm_squared()).fold(0.0, f64::max);
    if norm > 1e-14 * rows && norm.is_finite() {
        Some(best / norm)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn sample(e: &Ellipse, t0: f64, span: f64, n: usize) -> Vec<Point2<f64>> {
        (0..n)
            .map(|i| e.point_at(t0 + span * i as f64 / (n - 1) as f64))
            .collect()
    }

    fn angle_diff(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(PI);
        d.min(PI - d)
    }

    #[test]
    fn circle() {
        let e = Ellipse {
            centre: Point2::new(312.25, 87.5),
            semi_major: 6.5,
            semi_minor: 6.5,
            angle: 0.3,
        };
        let pts = sample(&e, 0.1, 2.0 * PI * 0.95, 40);
        let f = fit_ellipse(&pts).unwrap();
        assert!((f.centre - e.centre).norm() < 1e-9);
        assert!((f.semi_major - 6.5).abs() < 1e-9);
        assert!((f.semi_minor - 6.5).abs() < 1e-9);
        assert!(f.axis_ratio() <= 1.0 && f.axis_ratio() > 1.0 - 1e-9);
        assert!((f.area() - PI * 6.5 * 6.5).abs() < 1e-7);
    }

    #[test]
    fn five_points_are_enough() {
        let e = Ellipse {
            centre: Point2::new(-3.0, 4.0),
            semi_major: 3.0,
            semi_minor: 1.0,
            angle: -0.7,
        };
        let pts = sample(&e, 0.0, 4.0, 5);
        let f = fit_ellipse(&pts).unwrap();
        assert!((f.centre - e.centre).norm() < 1e-10);
        assert!((f.semi_major - 3.0).abs() < 1e-10);
        assert!((f.semi_minor - 1.0).abs() < 1e-10);
        assert!(angle_diff(f.angle, -0.7) < 1e-10);
    }

    #[test]
    fn conic_round_trip_and_distance() {
        let e = Ellipse {
            centre: Point2::new(12.0, -7.5),
            semi_major: 4.0,
            semi_minor: 2.5,
            angle: 1.2,
        };
        let c = e.conic();
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-14);
        assert!(c[0] + c[2] > 0.0);
        let back = Ellipse::from_conic(&c).unwrap();
        assert!((back.centre - e.centre).norm() < 1e-10);
        assert!((back.semi_major - 4.0).abs() < 1e-10);
        assert!((back.semi_minor - 2.5).abs() < 1e-10);
        assert!((back.angle - 1.2).abs() < 1e-10);
        // Any scale and sign.
        let neg = c.map(|v| -1e5 * v);
        assert!((Ellipse::from_conic(&neg).unwrap().semi_major - 4.0).abs() < 1e-10);
        // The algebraic distance is the conic's value.
        for p in [
            Point2::new(0.0, 0.0),
            Point2::new(13.0, -6.0),
            e.point_at(0.4),
        ] {
            let v = c[0] * p.x * p.x
                + c[1] * p.x * p.y
                + c[2] * p.y * p.y
                + c[3] * p.x
                + c[4] * p.y
                + c[5];
            assert!((e.algebraic_distance(p) - v).abs() < 1e-12);
        }
        assert!(e.algebraic_distance(e.point_at(2.0)).abs() < 1e-14);
        assert!(e.algebraic_distance(e.centre) < 0.0);
        assert!(e.algebraic_distance(Point2::new(30.0, 0.0)) > 0.0);
        // Angle convention: major axis along +y is +pi/2, not -pi/2.
        let vertical = Ellipse::from_conic(&[4.0, 0.0, 1.0, 0.0, 0.0, -4.0]).unwrap();
        assert!((vertical.angle - FRAC_PI_2).abs() < 1e-15);
        assert!((vertical.semi_major - 2.0).abs() < 1e-15);
        assert!((vertical.semi_minor - 1.0).abs() < 1e-15);
        // Axis from +x towards +y (down on screen) is a positive angle.
        let diag = Ellipse::from_conic(
            &Ellipse {
                centre: Point2::origin(),
                semi_major: 2.0,
                semi_minor: 1.0,
                angle: 0.5,
            }
            .conic(),
        )
        .unwrap();
        assert!((diag.angle - 0.5).abs() < 1e-12);
        let p = diag.point_at(0.0);
        assert!(p.x > 0.0 && p.y > 0.0);
    }

    #[test]
    fn from_conic_rejects_non_ellipses() {
        let bad = [
            [1.0, 0.0, -1.0, 0.0, 0.0, -1.0], // hyperbola
            [1.0, 0.0, 0.0, 0.0, -1.0, 0.0],  // parabola
            [1.0, 0.0, 1.0, 0.0, 0.0, 1.0],   // imaginary
            [1.0, 0.0, 1.0, 0.0, 0.0, 0.0],   // a point
            [0.0; 6],
            [1.0, 0.0, 1.0, 0.0, 0.0, f64::NAN],
            [1.0, 2.0, 1.0, 0.0, 0.0, -1.0], // parallel lines
        ];
        for c in bad {
            assert!(
                matches!(
                    Ellipse::from_conic(&c),
                    Err(EllipseError::Degenerate { .. })
                ),
                "{c:?}"
            );
        }
    }

    #[test]
    fn noisy_points_stay_close() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let e = Ellipse {
            centre: Point2::new(640.3, 411.8),
            semi_major: 12.0,
            semi_minor: 7.0,
            angle: 0.4,
        };
        for _ in 0..50 {
            let pts: Vec<_> = sample(&e, 0.0, 2.0 * PI, 60)
                .into_iter()
                .map(|p| {
                    p + Vector2::new(rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05))
                })
                .collect();
            let f = fit_ellipse(&pts).unwrap();
            assert!((f.centre - e.centre).norm() < 0.02, "{f:?}");
            assert!((f.semi_major - 12.0).abs() < 0.03, "{f:?}");
            assert!((f.semi_minor - 7.0).abs() < 0.03, "{f:?}");
            assert!(angle_diff(f.angle, 0.4) < 0.01, "{f:?}");
        }
    }

    #[test]
    fn degenerate_inputs_give_errors() {
        let p = |x: f64, y: f64| Point2::new(x, y);
        assert_eq!(
            fit_ellipse(&[p(0.0, 0.0), p(1.0, 0.0), p(0.0, 1.0), p(1.0, 1.0)]),
            Err(EllipseError::NotEnoughPoints { needed: 5, got: 4 })
        );
        assert_eq!(
            fit_ellipse(&[]),
            Err(EllipseError::NotEnoughPoints { needed: 5, got: 0 })
        );
        let cases: Vec<Vec<Point2<f64>>> = vec![
            vec![p(0.1, 0.7); 10],
            vec![p(1e6 + 0.1, -3e5); 7],
            (0..10).map(|i| p(i as f64, 2.0 * i as f64 + 1.0)).collect(),
            (0..10).map(|i| p(3.0, i as f64)).collect(),
            vec![
                p(0.0, 0.0),
                p(1.0, 0.0),
                p(0.0, 1.0),
                p(1.0, 1.0),
                p(f64::NAN, 0.0),
            ],
            vec![
                p(0.0, 0.0),
                p(1.0, 0.0),
                p(0.0, 1.0),
                p(1.0, 1.0),
                p(f64::INFINITY, 0.0),
            ],
            // Four distinct points (one repeated): a pencil of conics, no unique fit.
            vec![
                p(0.0, 0.0),
                p(2.0, 0.0),
                p(0.0, 1.0),
                p(2.0, 1.0),
                p(2.0, 1.0),
            ],
            vec![
                p(1e308, 1e308),
                p(-1e308, 1e308),
                p(0.0, 0.0),
                p(1.0, 5.0),
                p(3.0, 2.0),
            ],
        ];
        for pts in cases {
            assert!(
                matches!(fit_ellipse(&pts), Err(EllipseError::Degenerate { .. })),
                "{pts:?} -> {:?}",
                fit_ellipse(&pts)
            );
        }
    }

    #[test]
    fn random_garbage_never_panics() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..2000 {
            let n = rng.random_range(0..12);
            let pts: Vec<_> = (0..n)
                .map(|_| {
                    let q = |rng: &mut ChaCha8Rng| match rng.random_range(0..10) {
                        0 => 0.0,
                        1 => 1.0,
                        2 => rng.random_range(-1e300..1e300),
                        _ => rng.random_range(-3.0..3.0f64).round(),
                    };
                    Point2::new(q(&mut rng), q(&mut rng))
                })
                .collect();
            if let Ok(e) = fit_ellipse(&pts) {
                assert!(e.semi_major >= e.semi_minor && e.semi_minor > 0.0);
                assert!(e.angle > -FRAC_PI_2 && e.angle <= FRAC_PI_2);
            }
        }
    }

    fn rel(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / scale
    }

    proptest! {
        #[test]
        fn exact_recovery(
            cx in -500.0..2000.0f64,
            cy in -500.0..2000.0f64,
            a in 1.0..200.0f64,
            ratio in 0.2..=1.0f64,
            angle in -FRAC_PI_2..FRAC_PI_2,
            t0 in 0.0..(2.0 * PI),
            span in PI..(1.95 * PI),
            n in 5usize..200,
        ) {
            let e = Ellipse { centre: Point2::new(cx, cy), semi_major: a, semi_minor: a * ratio, angle };
            let pts = sample(&e, t0, span, n);
            let f = fit_ellipse(&pts);
            prop_assert!(f.is_ok(), "{:?}", f);
            let f = f.unwrap();
            prop_assert!(rel(f.centre.x, cx, a) < 1e-8, "{:?} vs {:?}", f, e);
            prop_assert!(rel(f.centre.y, cy, a) < 1e-8, "{:?} vs {:?}", f, e);
            prop_assert!(rel(f.semi_major, a, a) < 1e-8, "{:?} vs {:?}", f, e);
            prop_assert!(rel(f.semi_minor, e.semi_minor, e.semi_minor) < 1e-8, "{:?} vs {:?}", f, e);
            if ratio <= 0.95 {
                prop_assert!(angle_diff(f.angle, angle) < 1e-8, "{:?} vs {:?}", f, e);
            }
            prop_assert!(f.angle > -FRAC_PI_2 && f.angle <= FRAC_PI_2);
        }
    }
}
