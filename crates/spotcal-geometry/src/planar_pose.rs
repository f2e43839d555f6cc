//! Planar rigid poses `(a, b, phi)`: the pose type shared by planar pose measurement
//! (`spotcal-planar`) and planar kinematics (`spotcal-kinematics`).

use nalgebra::Point2;

use crate::{GeometryError, Result};

/// A planar pose `ff_from_ee`: `X_ff = R(phi) x_ee + (a, b)`, mm and rad,
/// phi in (-pi, pi].
///
/// # Example
///
/// ```
/// use spotcal_geometry::PlanarPose;
/// use spotcal_geometry::nalgebra::Point2;
///
/// let pose = PlanarPose::new(10.0, 700.0, std::f64::consts::FRAC_PI_2)?;
/// let p = pose.apply(&Point2::new(1.0, 0.0));
/// assert!((p.x - 10.0).abs() < 1e-12 && (p.y - 701.0).abs() < 1e-12);
/// # Ok::<(), spotcal_geometry::GeometryError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPose {
    /// Translation along FF x, mm.
    pub a: f64,
    /// Translation along FF y, mm.
    pub b: f64,
    /// Rotation, rad.
    pub phi: f64,
}

impl PlanarPose {
    /// A pose from its components, phi wrapped into (-pi, pi]; errors on non-finite values.
    pub fn new(a: f64, b: f64, phi: f64) -> Result<Self> {
        if !(a.is_finite() && b.is_finite() && phi.is_finite()) {
            return Err(GeometryError::InvalidParameter {
                name: "pose",
                reason: format!("({a}, {b}, {phi}) is not finite"),
            });
        }
        Ok(Self {
            a,
            b,
            phi: wrap(phi),
        })
    }

    /// Map an EE point to FF.
    pub fn apply(&self, x: &Point2<f64>) -> Point2<f64> {
        let (s, c) = self.phi.sin_cos();
        Point2::new(c * x.x - s * x.y + self.a, s * x.x + c * x.y + self.b)
    }
}

/// Wrap an angle into (-pi, pi].
pub fn wrap(phi: f64) -> f64 {
    use std::f64::consts::PI;
    // Angles already in range are returned unchanged (no rounding from rem_euclid).
    if phi > -PI && phi <= PI {
        return phi;
    }
    let tau = std::f64::consts::TAU;
    let mut p = phi.rem_euclid(tau);
    if p > std::f64::consts::PI {
        p -= tau;
    }
    p
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn wraps_and_applies() {
        use std::f64::consts::PI;
        assert!((wrap(3.5 * PI) - (-0.5 * PI)).abs() < 1e-12);
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-15);
        let p = PlanarPose::new(1.0, 2.0, 2.0 * PI + 0.25).unwrap();
        assert!((p.phi - 0.25).abs() < 1e-12);
        assert!(PlanarPose::new(f64::NAN, 0.0, 0.0).is_err());
    }
}
