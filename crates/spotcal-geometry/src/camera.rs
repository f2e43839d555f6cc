//! Pinhole camera with skew and Brown-Conrady distortion, in OpenCV's order and formulas.
//!
//! For a point `X_c = (X, Y, Z)` in the camera frame (z forward, Z > 0):
//!
//! ```text
//! x = X / Z, y = Y / Z, r^2 = x^2 + y^2
//! x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//! y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
//! u = fu x_d + s y_d + u0,  v = fv y_d + v0
//! ```
//!
//! This is OpenCV's `cv::projectPoints` model with five coefficients (k1, k2, p1, p2, k3)
//! plus Bouguet's skew `s = alpha_c fu` (Hu & Chang 2012, eqs. 1-2). Undistortion is
//! Newton's method on the 2x2 system, which converges where OpenCV's fixed-point
//! `cv::undistortPoints` iteration may not, and reports when it does not.

use nalgebra::{Matrix2, Matrix3, Point2, Point3, SMatrix, Vector2, Vector3};

use crate::{GeometryError, Result};

/// Intrinsic matrix `[fu, s, u0; 0, fv, v0; 0, 0, 1]`, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Intrinsics {
    /// Focal length along x, px.
    pub fu: f64,
    /// Focal length along y, px.
    pub fv: f64,
    /// Skew, px (`alpha_c * fu` in Bouguet's notation).
    pub skew: f64,
    /// Principal point x, px.
    pub u0: f64,
    /// Principal point y, px.
    pub v0: f64,
}

impl Intrinsics {
    /// Build and validate (finite, positive focal lengths).
    pub fn new(fu: f64, fv: f64, skew: f64, u0: f64, v0: f64) -> Result<Self> {
        let k = Self {
            fu,
            fv,
            skew,
            u0,
            v0,
        };
        k.validate()?;
        Ok(k)
    }

    /// From a 3x3 camera matrix (must be upper triangular with `[2][2] = 1`).
    pub fn from_matrix(m: &Matrix3<f64>) -> Result<Self> {
        let lower = [m[(1, 0)], m[(2, 0)], m[(2, 1)]];
        if lower.iter().any(|v| *v != 0.0) || m[(2, 2)] != 1.0 {
            return Err(GeometryError::InvalidParameter {
                name: "camera_matrix",
                reason: "must be [[fu, s, u0], [0, fv, v0], [0, 0, 1]]".into(),
            });
        }
        Self::new(m[(0, 0)], m[(1, 1)], m[(0, 1)], m[(0, 2)], m[(1, 2)])
    }

    /// The 3x3 camera matrix K.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fu, self.skew, self.u0, 0.0, self.fv, self.v0, 0.0, 0.0, 1.0,
        )
    }

    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("fu", self.fu),
            ("fv", self.fv),
            ("skew", self.skew),
            ("u0", self.u0),
            ("v0", self.v0),
        ] {
            if !v.is_finite() {
                return Err(GeometryError::InvalidParameter {
                    name,
                    reason: format!("must be finite, got {v}"),
                });
            }
        }
        for (name, v) in [("fu", self.fu), ("fv", self.fv)] {
            if v <= 0.0 {
                return Err(GeometryError::InvalidParameter {
                    name,
                    reason: format!("focal length must be positive, got {v}"),
                });
            }
        }
        Ok(())
    }

    /// Normalised image coordinates (distorted) -> pixels.
    #[inline]
    pub fn pixel_from_normalized(&self, xd: &Point2<f64>) -> Point2<f64> {
        Point2::new(
            self.fu * xd.x + self.skew * xd.y + self.u0,
            self.fv * xd.y + self.v0,
        )
    }

    /// Pixels -> normalised (distorted) image coordinates: `K^-1`.
    #[inline]
    pub fn normalized_from_pixel(&self, p: &Point2<f64>) -> Point2<f64> {
        let y = (p.y - self.v0) / self.fv;
        let x = (p.x - self.u0 - self.skew * y) / self.fu;
        Point2::new(x, y)
    }
}

/// Brown-Conrady distortion coefficients in OpenCV's order (k1, k2, p1, p2, k3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Distortion {
    /// Radial, r^2.
    pub k1: f64,
    /// Radial, r^4.
    pub k2: f64,
    /// Tangential.
    pub p1: f64,
    /// Tangential.
    pub p2: f64,
    /// Radial, r^6.
    pub k3: f64,
}

impl Distortion {
    /// No distortion.
    pub fn none() -> Self {
        Self::default()
    }

    /// From OpenCV's coefficient vector: 4 (k1, k2, p1, p2) or 5 (.., k3) entries; a
    /// longer vector is accepted only if the extra (rational/thin-prism) terms are zero.
    pub fn from_opencv(coeffs: &[f64]) -> Result<Self> {
        if coeffs.len() < 4 {
            return Err(GeometryError::InvalidParameter {
                name: "dist_coeffs",
                reason: format!("needs 4 or 5 entries, got {}", coeffs.len()),
            });
        }
        if let Some(i) = coeffs.iter().position(|c| !c.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: "dist_coeffs",
                index: i,
            });
        }
        if coeffs.len() > 5 && coeffs[5..].iter().any(|c| *c != 0.0) {
            return Err(GeometryError::InvalidParameter {
                name: "dist_coeffs",
                reason: "only k1, k2, p1, p2, k3 are supported (entries 6+ must be 0)".into(),
            });
        }
        Ok(Self {
            k1: coeffs[0],
            k2: coeffs[1],
            p1: coeffs[2],
            p2: coeffs[3],
            k3: coeffs.get(4).copied().unwrap_or(0.0),
        })
    }

    /// OpenCV's 5-vector (k1, k2, p1, p2, k3).
    pub fn to_opencv(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// True when every coefficient is zero.
    pub fn is_none(&self) -> bool {
        self.to_opencv().iter().all(|c| *c == 0.0)
    }

    /// Distort normalised coordinates (the formulas in the module docs).
    #[inline]
    pub fn distort(&self, x: &Point2<f64>) -> Point2<f64> {
        let (xx, yy) = (x.x, x.y);
        let r2 = xx * xx + yy * yy;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        Point2::new(
            xx * radial + 2.0 * self.p1 * xx * yy + self.p2 * (r2 + 2.0 * xx * xx),
            yy * radial + self.p1 * (r2 + 2.0 * yy * yy) + 2.0 * self.p2 * xx * yy,
        )
    }

    /// Jacobian of [`Self::distort`] with respect to the undistorted point.
    #[inline]
    pub fn distort_jacobian(&self, x: &Point2<f64>) -> Matrix2<f64> {
        let (xx, yy) = (x.x, x.y);
        let r2 = xx * xx + yy * yy;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d r2
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let (drx, dry) = (2.0 * xx * dr, 2.0 * yy * dr);
        Matrix2::new(
            radial + xx * drx + 2.0 * self.p1 * yy + 6.0 * self.p2 * xx,
            xx * dry + 2.0 * self.p1 * xx + 2.0 * self.p2 * yy,
            yy * drx + 2.0 * self.p1 * xx + 2.0 * self.p2 * yy,
            radial + yy * dry + 6.0 * self.p1 * yy + 2.0 * self.p2 * xx,
        )
    }

    /// Jacobian of [`Self::distort`] with respect to (k1, k2, p1, p2, k3).
    pub fn distort_jacobian_coeffs(&self, x: &Point2<f64>) -> SMatrix<f64, 2, 5> {
        let (xx, yy) = (x.x, x.y);
        let r2 = xx * xx + yy * yy;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        SMatrix::<f64, 2, 5>::new(
            xx * r2,
            xx * r4,
            2.0 * xx * yy,
            r2 + 2.0 * xx * xx,
            xx * r6,
            yy * r2,
            yy * r4,
            r2 + 2.0 * yy * yy,
            2.0 * xx * yy,
            yy * r6,
        )
    }

    /// Invert [`Self::distort`] by Newton's method from `xd`, to `1e-15` in normalised
    /// units (about 1e-12 px), at most 50 steps.
    ///
    /// Errors: [`GeometryError::DidNotConverge`] (strong distortion outside the model's
    /// monotonic range) or [`GeometryError::Degenerate`] for a singular Jacobian.
    pub fn undistort(&self, xd: &Point2<f64>) -> Result<Point2<f64>> {
        if self.is_none() {
            return Ok(*xd);
        }
        let mut x = *xd;
        let mut last = f64::INFINITY;
        for _ in 0..50 {
            let r: Vector2<f64> = self.distort(&x) - xd;
            let j = self.distort_jacobian(&x);
            let step = j.try_inverse().ok_or_else(|| GeometryError::Degenerate {
                reason: "distortion Jacobian is singular (outside the model's valid range)".into(),
            })? * r;
            x -= step;
            last = step.norm();
            if !last.is_finite() {
                break;
            }
            if last <= 1e-15 * (1.0 + x.coords.norm()) {
                // Accept only a true inverse (Newton can converge to a fold).
                if (self.distort(&x) - xd).norm() <= 1e-12 * (1.0 + xd.coords.norm()) {
                    return Ok(x);
                }
                break;
            }
        }
        Err(GeometryError::DidNotConverge {
            what: "undistortion",
            iterations: 50,
            last_step: last,
        })
    }
}

/// A calibrated camera: intrinsics, distortion, optional image size.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Camera {
    /// Intrinsic parameters.
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
    /// Image width and height in pixels, if known.
    pub image_size: Option<[u32; 2]>,
}

/// Jacobians of a projection (see [`Camera::project_with_jacobians`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ProjectionJacobians {
    /// The projected pixel.
    pub pixel: Point2<f64>,
    /// d pixel / d point (camera frame), 2 x 3.
    pub wrt_point: SMatrix<f64, 2, 3>,
    /// d pixel / d (fu, fv, skew, u0, v0), 2 x 5.
    pub wrt_intrinsics: SMatrix<f64, 2, 5>,
    /// d pixel / d (k1, k2, p1, p2, k3), 2 x 5.
    pub wrt_distortion: SMatrix<f64, 2, 5>,
}

impl Camera {
    /// A camera from its parts.
    pub fn new(intrinsics: Intrinsics, distortion: Distortion) -> Self {
        Self {
            intrinsics,
            distortion,
            image_size: None,
        }
    }

    /// Set the image size.
    pub fn with_image_size(mut self, width: u32, height: u32) -> Self {
        self.image_size = Some([width, height]);
        self
    }

    /// Whether a pixel lies inside the image (pixel centres 0..w-1; `true` if the size
    /// is unknown).
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        match self.image_size {
            Some([w, h]) => {
                p.x >= -0.5 && p.y >= -0.5 && p.x <= w as f64 - 0.5 && p.y <= h as f64 - 0.5
            }
            None => true,
        }
    }

    /// Project a camera-frame point to pixels (OpenCV `cv::projectPoints` with identity
    /// pose). Errors with [`GeometryError::BehindCamera`] when Z <= 0.
    pub fn project(&self, p: &Point3<f64>) -> Result<Point2<f64>> {
        if !(p.z > 0.0) {
            return Err(GeometryError::BehindCamera { z: p.z });
        }
        let x = Point2::new(p.x / p.z, p.y / p.z);
        Ok(self
            .intrinsics
            .pixel_from_normalized(&self.distortion.distort(&x)))
    }

    /// Undistorted normalised coordinates `(x, y)` of a pixel (the ray is `(x, y, 1)`);
    /// OpenCV `cv::undistortPoints` without R and P.
    pub fn normalized_from_pixel(&self, pixel: &Point2<f64>) -> Result<Point2<f64>> {
        let xd = self.intrinsics.normalized_from_pixel(pixel);
        self.distortion.undistort(&xd)
    }

    /// The viewing ray of a pixel as `(x, y, 1)` in the camera frame.
    pub fn unproject(&self, pixel: &Point2<f64>) -> Result<Vector3<f64>> {
        let x = self.normalized_from_pixel(pixel)?;
        Ok(Vector3::new(x.x, x.y, 1.0))
    }

    /// Remove distortion from a pixel: the pixel an ideal pinhole with the same K sees.
    pub fn undistort_pixel(&self, pixel: &Point2<f64>) -> Result<Point2<f64>> {
        let x = self.normalized_from_pixel(pixel)?;
        Ok(self.intrinsics.pixel_from_normalized(&x))
    }

    /// Project with analytic Jacobians with respect to the point, the intrinsics and
    /// the distortion coefficients.
    pub fn project_with_jacobians(&self, p: &Point3<f64>) -> Result<ProjectionJacobians> {
        if !(p.z > 0.0) {
            return Err(GeometryError::BehindCamera { z: p.z });
        }
        let k = &self.intrinsics;
        let iz = 1.0 / p.z;
        let x = Point2::new(p.x * iz, p.y * iz);
        let xd = self.distortion.distort(&x);
        let pixel = k.pixel_from_normalized(&xd);
        // d pixel / d xd
        let kk = Matrix2::new(k.fu, k.skew, 0.0, k.fv);
        // d x / d p
        let dx_dp = SMatrix::<f64, 2, 3>::new(iz, 0.0, -x.x * iz, 0.0, iz, -x.y * iz);
        let wrt_point = kk * self.distortion.distort_jacobian(&x) * dx_dp;
        let wrt_intrinsics =
            SMatrix::<f64, 2, 5>::new(xd.x, 0.0, xd.y, 1.0, 0.0, 0.0, xd.y, 0.0, 0.0, 1.0);
        let wrt_distortion = kk * self.distortion.distort_jacobian_coeffs(&x);
        Ok(ProjectionJacobians {
            pixel,
            wrt_point,
            wrt_intrinsics,
            wrt_distortion,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::new(
            Intrinsics::new(543.0, 540.0, 27.15, 320.0, 240.0).unwrap(),
            Distortion::from_opencv(&[-0.25, 0.08, 1e-3, -5e-4, -0.01]).unwrap(),
        )
        .with_image_size(640, 480)
    }

    #[test]
    fn intrinsics_validation() {
        assert!(Intrinsics::new(0.0, 1.0, 0.0, 0.0, 0.0).is_err());
        assert!(Intrinsics::new(1.0, f64::NAN, 0.0, 0.0, 0.0).is_err());
        let k = camera().intrinsics;
        assert_eq!(Intrinsics::from_matrix(&k.matrix()).unwrap(), k);
        let p = Point2::new(12.5, 400.25);
        let back = k.pixel_from_normalized(&k.normalized_from_pixel(&p));
        assert!((back - p).norm() < 1e-12);
        assert!(Distortion::from_opencv(&[0.1, 0.0, 0.0]).is_err());
        assert!(Distortion::from_opencv(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0]).is_err());
    }

    #[test]
    fn matches_opencv_formula_on_a_hand_value() {
        // x = 0.2, y = -0.1: r2 = 0.05.
        let d = Distortion::from_opencv(&[0.1, 0.01, 0.001, 0.002, 0.0001]).unwrap();
        let r2: f64 = 0.05;
        let radial = 1.0 + 0.1 * r2 + 0.01 * r2 * r2 + 0.0001 * r2.powi(3);
        let xd = 0.2 * radial + 2.0 * 0.001 * 0.2 * -0.1 + 0.002 * (r2 + 2.0 * 0.04);
        let yd = -0.1 * radial + 0.001 * (r2 + 2.0 * 0.01) + 2.0 * 0.002 * 0.2 * -0.1;
        let got = d.distort(&Point2::new(0.2, -0.1));
        assert!((got.x - xd).abs() < 1e-15 && (got.y - yd).abs() < 1e-15);
    }

    #[test]
    fn jacobians_match_central_differences() {
        let cam = camera();
        let p = Point3::new(120.0, -80.0, 600.0);
        let j = cam.project_with_jacobians(&p).unwrap();
        let h = 1e-4;
        for c in 0..3 {
            let mut a = p;
            a[c] += h;
            let mut b = p;
            b[c] -= h;
            let d = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
            assert!(
                (d - j.wrt_point.column(c)).norm() < 1e-7,
                "point column {c}"
            );
        }
        let params = |c: &Camera| {
            let k = c.intrinsics;
            [k.fu, k.fv, k.skew, k.u0, k.v0]
        };
        for c in 0..5 {
            let shift = |s: f64| {
                let mut q = params(&cam);
                q[c] += s;
                let mut cc = cam;
                cc.intrinsics = Intrinsics::new(q[0], q[1], q[2], q[3], q[4]).unwrap();
                cc.project(&p).unwrap()
            };
            let d = (shift(h) - shift(-h)) / (2.0 * h);
            assert!(
                (d - j.wrt_intrinsics.column(c)).norm() < 1e-7,
                "intrinsic {c}"
            );
        }
        for c in 0..5 {
            let shift = |s: f64| {
                let mut q = cam.distortion.to_opencv();
                q[c] += s;
                let mut cc = cam;
                cc.distortion = Distortion::from_opencv(&q).unwrap();
                cc.project(&p).unwrap()
            };
            let d = (shift(1e-6) - shift(-1e-6)) / 2e-6;
            assert!(
                (d - j.wrt_distortion.column(c)).norm() < 1e-5,
                "distortion {c}"
            );
        }
    }

    #[test]
    fn behind_camera_and_nonconvergence_are_errors() {
        let cam = camera();
        assert!(matches!(
            cam.project(&Point3::new(0.0, 0.0, -1.0)),
            Err(GeometryError::BehindCamera { .. })
        ));
        // Strong barrel distortion folds over beyond r ~ 1: no inverse out there.
        let d = Distortion::from_opencv(&[-0.5, 0.0, 0.0, 0.0]).unwrap();
        assert!(d.undistort(&Point2::new(3.0, 3.0)).is_err());
    }
}
