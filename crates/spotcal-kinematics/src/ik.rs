//! Inverse kinematics (unique): intersect each fixed edge line with its moved rail line
//! (Neumayr et al. 2011, sec. 5.4; `shared/spec/methods.md` section 3), and its Jacobian.

use nalgebra::{Matrix3, Rotation2, Vector2};
use spotcal_geometry::PlanarPose;

use crate::geometry::{Geometry, cross};
use crate::{KinematicsError, Result};

/// Below this |sin| between a rail and its fixed edge the pose is called singular.
pub const SINGULAR_SINE: f64 = 1e-9;

/// Joint values of a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct JointValues {
    /// Motor readings (steps): `m = (q - offset) / scale`.
    pub readings: [f64; 3],
    /// Nut positions along the fixed edges from `fixed.point`, mm.
    pub q: [f64; 3],
    /// Trolley positions along the rails from `rail.point`, mm.
    pub s: [f64; 3],
}

pub(crate) fn rot(phi: f64) -> Rotation2<f64> {
    Rotation2::new(phi)
}

/// `J v` for the 90-degree rotation J.
pub(crate) fn perp(v: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// Inverse kinematics: `A_i + q_i u_i = t + R B_i + s_i R v_i`, solved by Cramer's rule.
///
/// # Errors
/// [`KinematicsError::Singular`] if a rail is parallel to its fixed edge at this pose.
///
/// # Example
///
/// ```
/// use spotcal_kinematics::{PlanarPose, inverse, nominal};
///
/// let j = inverse(&nominal(), &PlanarPose::new(12.5, 701.0, 0.1)?)?;
/// // Nominal: 0.025 mm per step, zero offsets.
/// assert!((j.q[0] - 0.025 * j.readings[0]).abs() < 1e-9);
/// # Ok::<(), spotcal_kinematics::KinematicsError>(())
/// ```
pub fn inverse(geometry: &Geometry, pose: &PlanarPose) -> Result<JointValues> {
    let r = rot(pose.phi);
    let t = Vector2::new(pose.a, pose.b);
    let mut out = JointValues {
        readings: [0.0; 3],
        q: [0.0; 3],
        s: [0.0; 3],
    };
    for (i, l) in geometry.legs.iter().enumerate() {
        let u = l.fixed.direction;
        let rv = r * l.rail.direction;
        let d = cross(&u, &rv);
        if !(d.abs() > SINGULAR_SINE) {
            return Err(KinematicsError::Singular {
                leg: i,
                sine: d.abs(),
            });
        }
        let w = t + r * l.rail.point.coords - l.fixed.point.coords;
        // q u - s rv = w: cross with rv gives q, cross with u gives s.
        let q = cross(&w, &rv) / d;
        let s = cross(&w, &u) / d;
        out.q[i] = q;
        out.s[i] = s;
        out.readings[i] = (q - l.offset) / l.scale;
    }
    Ok(out)
}

/// `d readings / d (a, b, phi)` (3 x 3, steps per mm and per rad): the inverse of the
/// direct-kinematic Jacobian.
///
/// # Errors
/// As [`inverse`].
pub fn jacobian(geometry: &Geometry, pose: &PlanarPose) -> Result<Matrix3<f64>> {
    let r = rot(pose.phi);
    let t = Vector2::new(pose.a, pose.b);
    let mut j = Matrix3::zeros();
    for (i, l) in geometry.legs.iter().enumerate() {
        let u = l.fixed.direction;
        let rv = r * l.rail.direction;
        let d = cross(&u, &rv);
        if !(d.abs() > SINGULAR_SINE) {
            return Err(KinematicsError::Singular {
                leg: i,
                sine: d.abs(),
            });
        }
        let rb = r * l.rail.point.coords;
        let w = t + rb - l.fixed.point.coords;
        let q = cross(&w, &rv) / d;
        // dq/dt = (rv.y, -rv.x) / d; dq/dphi from dw = J R B, d rv = J rv.
        let jrv = perp(&rv);
        let dq_dphi = (cross(&perp(&rb), &rv) + cross(&w, &jrv)) / d - q * cross(&u, &jrv) / d;
        j[(i, 0)] = rv.y / d / l.scale;
        j[(i, 1)] = -rv.x / d / l.scale;
        j[(i, 2)] = dq_dphi / l.scale;
    }
    Ok(j)
}
