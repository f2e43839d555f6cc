//! Direct kinematics in closed form, both assembly modes (Daniali, Zsombor-Murray &
//! Angeles 1993; `shared/spec/methods.md` section 3).
//!
//! With `n_i` the unit normal of rail i and `d_i = n_i . B_i`, the nut point must lie on
//! the rail: `n_i . R^T (P_i - t) = d_i`, i.e. `cos(phi) n_i.P_i + sin(phi) (n_i x P_i)
//! - n_i . X = d_i` with `X = R^T t`: linear in `(cos phi, sin phi, X)`. A left null vector
//! `w` of the 3 x 2 matrix of normals eliminates X and leaves `alpha cos phi + beta sin phi
//! = gamma`: `phi = atan2(beta, alpha) +- acos(gamma / rho)`, `rho = |(alpha, beta)|`. Two
//! assembly modes, one at a direct-kinematic singularity (`|gamma| = rho`), none when the
//! readings are unreachable.

use nalgebra::{Matrix3x2, Vector2, Vector3};
use spotcal_planar::PlanarPose;

use crate::geometry::{Geometry, cross};
use crate::ik::rot;
use crate::{KinematicsError, Result};

/// `|gamma / rho|` within this of 1 is a double root: one solution is returned.
pub const DOUBLE_ROOT_TOLERANCE: f64 = 1e-12;

/// Which root of `alpha cos phi + beta sin phi = gamma`: `phi = atan2(beta, alpha) +
/// sign * acos(gamma / rho)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AssemblyMode {
    /// `sign = +1`.
    Plus,
    /// `sign = -1`.
    Minus,
    /// The double root at a direct-kinematic singularity.
    Singular,
}

/// One direct-kinematic solution.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct DkSolution {
    /// The pose.
    pub pose: PlanarPose,
    /// Its assembly mode.
    pub mode: AssemblyMode,
}

/// The scalar equation `alpha cos phi + beta sin phi = gamma` and what recovers X.
pub(crate) struct Reduced {
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    normals: Matrix3x2<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    d: Vector3<f64>,
}

pub(crate) fn reduce(geometry: &Geometry, q: &[f64; 3]) -> Result<Reduced> {
    let mut normals = Matrix3x2::zeros();
    let mut a = Vector3::zeros();
    let mut b = Vector3::zeros();
    let mut d = Vector3::zeros();
    for (i, l) in geometry.legs.iter().enumerate() {
        let n = Vector2::new(-l.rail.direction.y, l.rail.direction.x);
        let p = l.fixed.point.coords + l.fixed.direction * q[i];
        normals[(i, 0)] = n.x;
        normals[(i, 1)] = n.y;
        a[i] = n.dot(&p);
        b[i] = cross(&n, &p);
        d[i] = n.dot(&l.rail.point.coords);
    }
    // Left null vector of the normals: the cross product of its two columns.
    let w = normals.column(0).cross(&normals.column(1));
    if !(w.norm() > 1e-12) {
        return Err(KinematicsError::Degenerate {
            reason: "the rails are parallel: the pose is not determined".into(),
        });
    }
    Ok(Reduced {
        alpha: w.dot(&a),
        beta: w.dot(&b),
        gamma: w.dot(&d),
        normals,
        a,
        b,
        d,
    })
}

impl Reduced {
    /// `|gamma| / rho` (1 at a direct-kinematic singularity, > 1 unreachable).
    pub(crate) fn ratio(&self) -> f64 {
        self.gamma.abs() / self.alpha.hypot(self.beta)
    }

    fn pose(&self, phi: f64, mode: AssemblyMode) -> Result<DkSolution> {
        let (s, c) = phi.sin_cos();
        // N X = c a + s b - d, least squares over the three legs.
        let rhs = self.a * c + self.b * s - self.d;
        let ntn = self.normals.transpose() * self.normals;
        let x = ntn
            .try_inverse()
            .map(|inv| inv * self.normals.transpose() * rhs)
            .ok_or_else(|| KinematicsError::Degenerate {
                reason: "the rails are parallel: the translation is not determined".into(),
            })?;
        let t = rot(phi) * Vector2::new(x.x, x.y);
        let pose = PlanarPose::new(t.x, t.y, phi).map_err(|e| KinematicsError::Degenerate {
            reason: e.to_string(),
        })?;
        Ok(DkSolution { pose, mode })
    }
}

/// The orientation equation `alpha cos phi + beta sin phi = gamma` of joint values `q`
/// (mm), as `[alpha, beta, gamma]`: `alpha` and `beta` are affine in q, `gamma` is a
/// constant of the geometry; the readings are reachable where `|gamma| <= |(alpha,
/// beta)|`, and that boundary is the direct-kinematic singularity.
///
/// # Errors
/// [`KinematicsError::Degenerate`] for parallel rails.
pub fn orientation_equation(geometry: &Geometry, q: &[f64; 3]) -> Result<[f64; 3]> {
    let r = reduce(geometry, q)?;
    Ok([r.alpha, r.beta, r.gamma])
}

/// Every real direct-kinematic solution for joint values `q` (mm along the fixed edges):
/// two, one at a singularity, none when unreachable.
///
/// # Errors
/// [`KinematicsError::NonFinite`] for non-finite input; [`KinematicsError::Degenerate`]
/// if the geometry's rails are parallel.
pub fn direct_q(geometry: &Geometry, q: &[f64; 3]) -> Result<Vec<DkSolution>> {
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "joint value",
            index: i,
        });
    }
    let red = reduce(geometry, q)?;
    let rho = red.alpha.hypot(red.beta);
    if !(rho > 0.0) {
        return Err(KinematicsError::Degenerate {
            reason: "the orientation is not determined by these joint values".into(),
        });
    }
    let ratio = red.gamma / rho;
    let base = red.beta.atan2(red.alpha);
    if (ratio.abs() - 1.0).abs() <= DOUBLE_ROOT_TOLERANCE {
        return Ok(vec![red.pose(
            base + ratio.clamp(-1.0, 1.0).acos(),
            AssemblyMode::Singular,
        )?]);
    }
    if ratio.abs() > 1.0 {
        return Ok(Vec::new());
    }
    let delta = ratio.acos();
    Ok(vec![
        red.pose(base + delta, AssemblyMode::Plus)?,
        red.pose(base - delta, AssemblyMode::Minus)?,
    ])
}

/// Direct kinematics from motor readings (`q = scale * reading + offset`).
///
/// # Errors
/// As [`direct_q`].
pub fn direct(geometry: &Geometry, readings: &[f64; 3]) -> Result<Vec<DkSolution>> {
    if let Some(i) = readings.iter().position(|v| !v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "reading",
            index: i,
        });
    }
    let mut q = [0.0; 3];
    for (i, l) in geometry.legs.iter().enumerate() {
        q[i] = l.scale * readings[i] + l.offset;
    }
    direct_q(geometry, &q)
}

/// The direct-kinematic solution nearest to `near` (by position plus 100 mm per rad), or
/// `None` when the readings are unreachable.
///
/// # Errors
/// As [`direct`].
pub fn direct_nearest(
    geometry: &Geometry,
    readings: &[f64; 3],
    near: &PlanarPose,
) -> Result<Option<PlanarPose>> {
    let sols = direct(geometry, readings)?;
    let dist = |p: &PlanarPose| {
        let dphi = spotcal_planar::wrap(p.phi - near.phi);
        (p.a - near.a).hypot(p.b - near.b) + 100.0 * dphi.abs()
    };
    Ok(sols
        .into_iter()
        .map(|s| s.pose)
        .min_by(|x, y| dist(x).total_cmp(&dist(y))))
}
