//! Rotations: ZYX Euler angles, rotation matrices, unit quaternions and rotation vectors.
//!
//! The Euler convention is the one of Hu & Chang 2012 and the spotcal papers,
//! `R = Rz(theta) Ry(phi) Rx(psi)` (see [`EulerZyx`]). Rotation vectors are axis times
//! angle with the angle in `[0, pi]`, as returned by OpenCV's `cv::Rodrigues`.
//!
//! Conversions to and from rotation vectors go through unit quaternions, because the
//! quaternion extraction (Shepperd's method, nalgebra's `from_rotation_matrix`) stays
//! accurate for every angle, whereas formulas built on `acos((trace - 1) / 2)` lose half
//! the significant digits near 0 and near pi.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::{GeometryError, Result};

/// Below this value of `cos(phi)` (relative to the unit norm of a rotation's columns)
/// [`EulerZyx::from_rotation`] treats the rotation as gimbal-locked.
const GIMBAL_LOCK_COS: f64 = 1e-12;

/// ZYX Euler angles in radians: `R = Rz(theta) * Ry(phi) * Rx(psi)`.
///
/// This is the convention of Hu & Chang 2012 and of the spotcal papers: first rotate by
/// `psi` about x, then by `phi` about y, then by `theta` about z, all about the fixed
/// axes of the outer frame (equivalently z, y', x'' about the moving axes).
///
/// nalgebra's [`Rotation3::from_euler_angles`]`(roll, pitch, yaw)` builds the same
/// product with `roll = psi`, `pitch = phi`, `yaw = theta`; note the reversed argument
/// order. OpenCV has no Euler-angle function (`cv::RQDecomp3x3` returns the
/// decomposition in a different order).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EulerZyx {
    /// Rotation about z (yaw), applied last.
    pub theta: f64,
    /// Rotation about y (pitch), applied second.
    pub phi: f64,
    /// Rotation about x (roll), applied first.
    pub psi: f64,
}

impl EulerZyx {
    /// Angles in radians.
    pub fn new(theta: f64, phi: f64, psi: f64) -> Self {
        Self { theta, phi, psi }
    }

    /// Angles in degrees (the unit of most configuration files and of the papers'
    /// tables), converted to radians.
    pub fn from_degrees(theta: f64, phi: f64, psi: f64) -> Self {
        Self {
            theta: theta.to_radians(),
            phi: phi.to_radians(),
            psi: psi.to_radians(),
        }
    }

    /// The angles in degrees, in the order `[theta, phi, psi]`.
    pub fn to_degrees(&self) -> [f64; 3] {
        [
            self.theta.to_degrees(),
            self.phi.to_degrees(),
            self.psi.to_degrees(),
        ]
    }

    /// The rotation `Rz(theta) * Ry(phi) * Rx(psi)`.
    pub fn to_rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.psi, self.phi, self.theta)
    }

    /// Decompose a rotation into ZYX Euler angles.
    ///
    /// Returns `phi` in `[-pi/2, pi/2]` and `theta`, `psi` in `(-pi, pi]`; with that range
    /// the decomposition is unique except at gimbal lock.
    ///
    /// **Gimbal lock**: when `|cos(phi)| < 1e-12` (phi = ±pi/2) only `theta - psi`
    /// (phi = +pi/2) or `theta + psi` (phi = -pi/2) is determined. Then `psi` is set to 0
    /// and the whole in-plane rotation is put into `theta`, so `to_rotation` of the result
    /// still reproduces the input (to about `1e-12`, the size of the neglected
    /// `cos(phi)` terms).
    ///
    /// `psi` is computed from `Rz(-theta) * R = Ry(phi) Rx(psi)` rather than from
    /// `R[2][1], R[2][2]` alone: near gimbal lock those two entries are tiny and their
    /// rounding would leave `theta` and `psi` mutually inconsistent; this way the angles
    /// always reproduce the matrix to rounding, even when `theta` itself is
    /// ill-determined.
    pub fn from_rotation(r: &Rotation3<f64>) -> Self {
        let m = r.matrix();
        // cos(phi) >= 0 by the choice phi in [-pi/2, pi/2].
        let cos_phi = m[(0, 0)].hypot(m[(1, 0)]);
        if cos_phi < GIMBAL_LOCK_COS {
            // With psi = 0 both branches (sin(phi) = ±1) reduce to
            // R[0][1] = -sin(theta), R[1][1] = cos(theta).
            let theta = wrap_pi(f64::atan2(-m[(0, 1)], m[(1, 1)]));
            let phi = f64::atan2(-m[(2, 0)], cos_phi);
            return Self {
                theta,
                phi,
                psi: 0.0,
            };
        }
        let theta = wrap_pi(f64::atan2(m[(1, 0)], m[(0, 0)]));
        let (s, c) = theta.sin_cos();
        // Rows 0 and 1 of Rz(-theta) * R = Ry(phi) Rx(psi).
        let m00 = c * m[(0, 0)] + s * m[(1, 0)];
        let m11 = -s * m[(0, 1)] + c * m[(1, 1)];
        let m12 = -s * m[(0, 2)] + c * m[(1, 2)];
        let phi = f64::atan2(-m[(2, 0)], m00);
        let psi = wrap_pi(f64::atan2(-m12, m11));
        Self { theta, phi, psi }
    }
}

/// Map an `atan2` result from `[-pi, pi]` to `(-pi, pi]`: `atan2(-0.0, x < 0)` is `-pi`.
fn wrap_pi(a: f64) -> f64 {
    if a <= -std::f64::consts::PI {
        a + 2.0 * std::f64::consts::PI
    } else {
        a
    }
}

/// Rotation from a rotation vector (axis times angle in radians): Rodrigues' formula.
///
/// Corresponds to OpenCV's `cv::Rodrigues` (vector to matrix). The zero vector gives the
/// identity; any angle is accepted (it is taken modulo 2 pi).
pub fn rotation_from_rotation_vector(v: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_scaled_axis(*v)
}

/// Rotation vector (axis times angle) of a rotation, with the angle in `[0, pi]`.
///
/// Corresponds to OpenCV's `cv::Rodrigues` (matrix to vector). Computed from the unit
/// quaternion `q = (w, v)` with `w >= 0` as `2 atan2(|v|, w) v / |v|`, which is accurate
/// for every angle: near 0 the factor tends smoothly to `2 / w`, and near pi `atan2`
/// does not lose digits the way `acos` of the trace does.
///
/// At exactly pi the axis sign is ambiguous (both `±pi * axis` are the same rotation);
/// the sign is chosen so that the axis' largest-magnitude component is positive, which
/// makes the output deterministic.
pub fn rotation_vector_from_rotation(r: &Rotation3<f64>) -> Vector3<f64> {
    let q = quaternion_from_rotation(r);
    let w = q.scalar();
    let imag = q.imag();
    let n = imag.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    // Below this |v| the series 2/w * (1 + n^2/3 ...) matches the exact factor to
    // rounding; the exact form would divide two tiny numbers.
    let factor = if n < 1e-8 {
        2.0 / w
    } else {
        2.0 * n.atan2(w) / n
    };
    let mut out = imag * factor;
    if w == 0.0 {
        let i = out.iamax();
        if out[i] < 0.0 {
            out = -out;
        }
    }
    out
}

/// Unit quaternion of a rotation, on the hemisphere `w >= 0`.
///
/// Uses Shepperd's method (nalgebra's `UnitQuaternion::from_rotation_matrix`), which picks
/// the numerically largest of the four components to divide by. `q` and `-q` are the same
/// rotation; fixing `w >= 0` makes the result unique except at angle pi.
pub fn quaternion_from_rotation(r: &Rotation3<f64>) -> UnitQuaternion<f64> {
    let q = UnitQuaternion::from_rotation_matrix(r);
    if q.scalar() < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    }
}

/// Rotation matrix of a unit quaternion.
pub fn rotation_from_quaternion(q: &UnitQuaternion<f64>) -> Rotation3<f64> {
    q.to_rotation_matrix()
}

/// The rotation nearest (in the Frobenius norm) to a 3x3 matrix, refusing matrices that
/// are not close to a rotation.
///
/// This is the validator for rotations read from files: a matrix written with a few
/// decimals is slightly off orthonormal, and is snapped to `U diag(1, 1, det(U V^T)) V^T`
/// from its SVD `m = U S V^T` (the orthogonal Procrustes solution; Higham 1989, with the
/// determinant fix of Umeyama 1991 so a reflection is never returned).
///
/// `tol` is the largest accepted Frobenius distance `|m - R|_F` between the input and the
/// result: a matrix printed to 6 decimals is within about `1e-6`; `1e-3` is lenient.
///
/// # Errors
/// - [`GeometryError::InvalidParameter`] if `tol` is negative or not finite.
/// - [`GeometryError::Degenerate`] if `m` has a non-finite entry, the SVD fails, or the
///   distance to the nearest rotation exceeds `tol` (e.g. a reflection, a scaled or a
///   singular matrix).
pub fn rotation_from_matrix(m: &Matrix3<f64>, tol: f64) -> Result<Rotation3<f64>> {
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(GeometryError::InvalidParameter {
            name: "tol",
            reason: format!("must be finite and >= 0, got {tol}"),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(GeometryError::Degenerate {
            reason: "rotation matrix has a non-finite entry".to_string(),
        });
    }
    let r = nearest_rotation(m).ok_or_else(|| GeometryError::Degenerate {
        reason: "SVD of the rotation matrix did not converge".to_string(),
    })?;
    let dist = (m - r).norm();
    if dist.is_nan() || dist > tol {
        return Err(GeometryError::Degenerate {
            reason: format!(
                "matrix is not a rotation: Frobenius distance {dist:e} to the nearest rotation exceeds {tol:e}"
            ),
        });
    }
    Ok(Rotation3::from_matrix_unchecked(r))
}

/// `U diag(1, 1, det(U V^T)) V^T` with the sign flip on the smallest singular value:
/// the rotation maximising `trace(R^T m)` (Umeyama 1991, lemma), i.e. the rotation-only
/// Kabsch fit when `m = sum b c^T`. `None` if the SVD fails.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    // Bounded iterations: an overflowing input must fail, not loop.
    let svd = m.try_svd_unordered(true, true, 5.0 * f64::EPSILON, 1000)?;
    let u = svd.u?;
    let v_t = svd.v_t?;
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        // nalgebra does not promise an order here; flip the truly smallest one.
        let k = svd.singular_values.imin();
        d[(k, k)] = -1.0;
    }
    Some(u * d * v_t)
}

/// Cross-product (skew-symmetric) matrix: `skew(v) * w == v.cross(&w)`.
///
/// The derivative of a rotation `R exp(skew(dw))` with respect to a small rotation
/// vector `dw` is built from it (e.g. `d(R x)/d(dw) = -R skew(x)`).
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The right Jacobian of SO(3) at the rotation vector `v`:
/// `exp(v + dv) = exp(v) exp(right_jacobian(v) dv)` to first order in `dv`.
///
/// `J_r(v) = I - (1 - cos a) / a^2 [v]x + (a - sin a) / a^3 [v]x^2` with `a = |v|`
/// (see e.g. Chirikjian, "Stochastic models, information theory, and Lie groups",
/// vol. 2, 2011; Barfoot, "State estimation for robotics", 2017). It maps an increment of a rotation-vector
/// parameter to the local (body-frame) rotation it causes, which is what an on-manifold
/// least-squares update `R exp(dw)` needs when the parameter is not at zero. The
/// coefficients use their Taylor series below `a = 0.1`, so the result is accurate to
/// rounding at every angle below pi.
pub fn right_jacobian(v: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = v.norm_squared();
    let a = a2.sqrt();
    // (1 - cos a) / a^2 = 2 sin^2(a/2) / a^2 has no cancellation.
    let c1 = if a < 0.1 {
        0.5 - a2 / 24.0 + a2 * a2 / 720.0 - a2 * a2 * a2 / 40320.0
    } else {
        let s = (0.5 * a).sin();
        2.0 * s * s / a2
    };
    let c2 = if a < 0.1 {
        1.0 / 6.0 - a2 / 120.0 + a2 * a2 / 5040.0 - a2 * a2 * a2 / 362_880.0
    } else {
        (a - a.sin()) / (a2 * a)
    };
    let k = skew(v);
    Matrix3::identity() - k * c1 + k * k * c2
}

/// Inverse of [`right_jacobian`]:
/// `J_r^-1(v) = I + [v]x / 2 + (1 / a^2 - (1 + cos a) / (2 a sin a)) [v]x^2`, `a = |v|`.
///
/// `d log(R exp(dw)) / d dw = J_r^-1(log R)`: the derivative of a rotation-vector
/// residual with respect to a local rotation increment. Singular at `a = 2 pi`; accurate
/// for the angles in `[0, pi]` that [`rotation_vector_from_rotation`] returns (series
/// below `a = 0.1`).
pub fn right_jacobian_inverse(v: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = v.norm_squared();
    let a = a2.sqrt();
    let c = if a < 0.1 {
        1.0 / 12.0 + a2 / 720.0 + a2 * a2 / 30240.0 + a2 * a2 * a2 / 1_209_600.0
    } else {
        // (1 + cos a) / sin a = cot(a / 2).
        1.0 / a2 - 1.0 / ((0.5 * a).tan() * 2.0 * a)
    };
    let k = skew(v);
    Matrix3::identity() + k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
        (a - b).norm() <= tol
    }

    #[test]
    fn theta_90_maps_x_to_y() {
        let r = EulerZyx::from_degrees(90.0, 0.0, 0.0).to_rotation();
        let y = r * Vector3::x();
        assert!((y - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn phi_90_maps_z_to_x_and_psi_90_maps_y_to_z() {
        let r = EulerZyx::from_degrees(0.0, 90.0, 0.0).to_rotation();
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
        let r = EulerZyx::from_degrees(0.0, 0.0, 90.0).to_rotation();
        assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn euler_is_rz_ry_rx_product() {
        let e = EulerZyx::new(0.3, -0.7, 1.9);
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), e.theta);
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), e.phi);
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), e.psi);
        let prod = rz * ry * rx;
        assert!(close(prod.matrix(), e.to_rotation().matrix(), 1e-15));
    }

    #[test]
    fn euler_round_trip() {
        let e = EulerZyx::new(-2.9, 1.2, 3.1);
        let back = EulerZyx::from_rotation(&e.to_rotation());
        assert!((back.theta - e.theta).abs() < 1e-13);
        assert!((back.phi - e.phi).abs() < 1e-13);
        assert!((back.psi - e.psi).abs() < 1e-13);
    }

    #[test]
    fn degrees_round_trip() {
        let e = EulerZyx::from_degrees(10.0, -20.0, 30.0);
        let d = e.to_degrees();
        assert!((d[0] - 10.0).abs() < 1e-12);
        assert!((d[1] + 20.0).abs() < 1e-12);
        assert!((d[2] - 30.0).abs() < 1e-12);
    }

    #[test]
    fn gimbal_lock_puts_everything_into_theta() {
        for phi in [FRAC_PI_2, -FRAC_PI_2] {
            let e = EulerZyx::new(0.4, phi, 0.9);
            let r = e.to_rotation();
            let back = EulerZyx::from_rotation(&r);
            assert_eq!(back.psi, 0.0);
            assert!((back.phi - phi).abs() < 1e-7);
            assert!(close(back.to_rotation().matrix(), r.matrix(), 1e-14));
            let expected = if phi > 0.0 { 0.4 - 0.9 } else { 0.4 + 0.9 };
            assert!((back.theta - expected).abs() < 1e-14);
        }
    }

    #[test]
    fn near_gimbal_lock_still_reproduces_matrix() {
        for eps in [1e-6, 1e-9, 1e-11, 1e-13] {
            let e = EulerZyx::new(2.0, FRAC_PI_2 - eps, -1.0);
            let r = e.to_rotation();
            let back = EulerZyx::from_rotation(&r);
            // Inside the lock threshold psi = 0 moves entries of size cos(phi) < 1e-12.
            let tol = if eps < GIMBAL_LOCK_COS { 2e-12 } else { 1e-14 };
            assert!(
                close(back.to_rotation().matrix(), r.matrix(), tol),
                "eps {eps}"
            );
        }
    }

    #[test]
    fn angles_in_range_at_pi() {
        let r = EulerZyx::new(PI, 0.0, PI).to_rotation();
        let back = EulerZyx::from_rotation(&r);
        for a in [back.theta, back.psi] {
            assert!(a > -PI && a <= PI);
        }
        assert!(close(back.to_rotation().matrix(), r.matrix(), 1e-14));
    }

    #[test]
    fn rotation_vector_zero_and_small() {
        assert_eq!(
            rotation_vector_from_rotation(&Rotation3::identity()),
            Vector3::zeros()
        );
        let v = Vector3::new(1e-12, -2e-12, 3e-13);
        let back = rotation_vector_from_rotation(&rotation_from_rotation_vector(&v));
        assert!((back - v).norm() < 1e-20);
    }

    #[test]
    fn rotation_vector_near_pi() {
        let axis = Vector3::new(1.0, 2.0, -2.0) / 3.0;
        for angle in [PI - 1e-6, PI - 1e-9, PI - 1e-12] {
            let v = axis * angle;
            let r = rotation_from_rotation_vector(&v);
            let back = rotation_vector_from_rotation(&r);
            assert!((back.norm() - angle).abs() < 1e-14, "angle {angle}");
            assert!((back - v).norm() < 1e-14, "angle {angle}: {back:?}");
        }
    }

    #[test]
    fn rotation_vector_exactly_pi() {
        // Diagonal matrices: the rounding-free pi rotations about the axes.
        let rx = Rotation3::from_matrix_unchecked(Matrix3::from_diagonal(&Vector3::new(
            1.0, -1.0, -1.0,
        )));
        let v = rotation_vector_from_rotation(&rx);
        assert!((v - Vector3::x() * PI).norm() < 1e-15);
        let rz = Rotation3::from_matrix_unchecked(Matrix3::from_diagonal(&Vector3::new(
            -1.0, -1.0, 1.0,
        )));
        let v = rotation_vector_from_rotation(&rz);
        assert!((v - Vector3::z() * PI).norm() < 1e-15);
        // A negative-axis pi rotation is reported with the positive axis: the same rotation.
        let r = rotation_from_rotation_vector(&(Vector3::new(0.0, -1.0, 0.0) * PI));
        let v = rotation_vector_from_rotation(&r);
        assert!((v.norm() - PI).abs() < 1e-15);
        assert!(close(
            rotation_from_rotation_vector(&v).matrix(),
            r.matrix(),
            1e-15
        ));
    }

    #[test]
    fn quaternion_round_trip_and_hemisphere() {
        let r = EulerZyx::new(3.0, 0.2, -3.0).to_rotation();
        let q = quaternion_from_rotation(&r);
        assert!(q.scalar() >= 0.0);
        assert!(close(
            rotation_from_quaternion(&q).matrix(),
            r.matrix(),
            1e-15
        ));
    }

    #[test]
    fn rotation_from_matrix_snaps_and_validates() {
        let r = EulerZyx::new(0.1, 0.2, 0.3).to_rotation();
        let mut m = *r.matrix();
        m[(0, 1)] += 1e-7;
        let snapped = rotation_from_matrix(&m, 1e-6);
        assert!(matches!(snapped, Ok(ref s) if close(s.matrix(), r.matrix(), 2e-7)));
        let det = snapped.map(|s| s.matrix().determinant()).unwrap_or(0.0);
        assert!((det - 1.0).abs() < 1e-14);

        // A reflection is far from every rotation.
        let refl = -*r.matrix();
        assert!(matches!(
            rotation_from_matrix(&refl, 1e-3),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            rotation_from_matrix(&(r.matrix() * 2.0), 1e-3),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            rotation_from_matrix(&Matrix3::zeros(), 1e-3),
            Err(GeometryError::Degenerate { .. })
        ));
        let mut nan = *r.matrix();
        nan[(2, 2)] = f64::NAN;
        assert!(matches!(
            rotation_from_matrix(&nan, 1e-3),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            rotation_from_matrix(&(r.matrix() * 1e300), 1e-3),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            rotation_from_matrix(r.matrix(), -1.0),
            Err(GeometryError::InvalidParameter { name: "tol", .. })
        ));
    }

    #[test]
    fn nearest_rotation_of_reflection_has_det_one() {
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let r = nearest_rotation(&m).unwrap_or_else(Matrix3::zeros);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn skew_is_cross_product() {
        let v = Vector3::new(1.0, -2.0, 0.5);
        let w = Vector3::new(0.3, 4.0, -1.0);
        assert!((skew(&v) * w - v.cross(&w)).norm() < 1e-15);
        assert!((skew(&v) + skew(&v).transpose()).norm() == 0.0);
    }

    #[test]
    fn right_jacobians_match_finite_differences_and_invert() {
        for v in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-9, -2e-9, 5e-10),
            Vector3::new(0.03, -0.05, 0.02),
            Vector3::new(0.06, 0.05, -0.04),
            Vector3::new(0.5, -1.0, 0.7),
            Vector3::new(-2.0, 1.5, 1.0),
        ] {
            let jr = right_jacobian(&v);
            let jri = right_jacobian_inverse(&v);
            assert!((jr * jri - Matrix3::identity()).norm() < 1e-14, "{v:?}");
            let r = rotation_from_rotation_vector(&v);
            let h = 1e-6;
            for c in 0..3 {
                let mut dv = Vector3::zeros();
                dv[c] = h;
                let plus = rotation_from_rotation_vector(&(v + dv));
                let minus = rotation_from_rotation_vector(&(v - dv));
                // Local increments r^T exp(v +- dv), differenced.
                let wp = rotation_vector_from_rotation(&(r.inverse() * plus));
                let wm = rotation_vector_from_rotation(&(r.inverse() * minus));
                let d = (wp - wm) / (2.0 * h);
                assert!((d - jr.column(c)).norm() < 1e-8, "{v:?} column {c}");
            }
            // d log(R exp(dw)) / d dw = J_r^-1(log R).
            for c in 0..3 {
                let mut dw = Vector3::zeros();
                dw[c] = h;
                let plus = rotation_vector_from_rotation(&(r * rotation_from_rotation_vector(&dw)));
                let minus =
                    rotation_vector_from_rotation(&(r * rotation_from_rotation_vector(&-dw)));
                let d = (plus - minus) / (2.0 * h);
                assert!(
                    (d - jri.column(c)).norm() < 1e-8,
                    "{v:?} inverse column {c}"
                );
            }
        }
    }
}
