//! The two singularity measures, as functions a user can plot over the workspace.
//!
//! - **Inverse-kinematic (leg) singularity**: rail i parallel to its fixed edge; the
//!   measure is `sin` of the angle between them, `u_i x R v_i` (0 at the singularity).
//! - **Direct-kinematic singularity**: the two assembly modes meet (the double root of
//!   `alpha cos phi + beta sin phi = gamma`); the measure is `sqrt(1 - (gamma / rho)^2)`,
//!   the sine of the half-angle between the two modes' orientations (0 at the
//!   singularity, 1 when the modes are opposite). At such a pose the mechanism gains a
//!   freedom: `det` of the IK Jacobian's inverse vanishes.

use spotcal_geometry::PlanarPose;

use crate::Result;
use crate::dk::reduce;
use crate::geometry::{Geometry, cross};
use crate::ik::{inverse, rot};

/// Both singularity measures at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SingularityMeasures {
    /// Per leg: `u_i x R v_i` (signed sine; 0 = rail parallel to the fixed edge).
    pub legs: [f64; 3],
    /// `sqrt(1 - (gamma / rho)^2)` (0 = the assembly modes coincide); `None` where the
    /// pose is at a leg singularity (no joint values).
    pub direct: Option<f64>,
}

/// Leg sines at a pose (always defined).
pub fn leg_sines(geometry: &Geometry, pose: &PlanarPose) -> [f64; 3] {
    let r = rot(pose.phi);
    let mut s = [0.0; 3];
    for (i, l) in geometry.legs.iter().enumerate() {
        s[i] = cross(&l.fixed.direction, &(r * l.rail.direction));
    }
    s
}

/// The direct-kinematic measure for joint values `q` (mm); `None` if unreachable.
///
/// # Errors
/// [`crate::KinematicsError::Degenerate`] for parallel rails.
pub fn direct_measure(geometry: &Geometry, q: &[f64; 3]) -> Result<Option<f64>> {
    let red = reduce(geometry, q)?;
    let r = red.ratio();
    Ok(if r <= 1.0 {
        Some((1.0 - r * r).max(0.0).sqrt())
    } else {
        None
    })
}

/// Both measures at a pose.
///
/// # Errors
/// [`crate::KinematicsError::Degenerate`] for parallel rails.
pub fn measures(geometry: &Geometry, pose: &PlanarPose) -> Result<SingularityMeasures> {
    let legs = leg_sines(geometry, pose);
    let direct = match inverse(geometry, pose) {
        Ok(j) => direct_measure(geometry, &j.q)?,
        Err(_) => None,
    };
    Ok(SingularityMeasures { legs, direct })
}

/// Is the pose within `tolerance` of either singularity?
///
/// # Errors
/// As [`measures`].
pub fn is_singular(geometry: &Geometry, pose: &PlanarPose, tolerance: f64) -> Result<bool> {
    let m = measures(geometry, pose)?;
    Ok(m.legs.iter().any(|s| s.abs() < tolerance) || m.direct.is_none_or(|d| d < tolerance))
}
