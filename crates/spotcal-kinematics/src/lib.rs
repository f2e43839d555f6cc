#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`geometry`]: the legs (fixed edge lines, rails, reading scale and offset), validated,
//!   and their 24 raw parameters.
//! - [`ik`]: inverse kinematics (unique) and its Jacobian.
//! - [`limits`]: the physically sensible magnitudes of lengths, angles, scales and
//!   readings, checked at the front doors (files, options) so the kinematics never
//!   overflow.
//! - [`dk`]: direct kinematics in closed form, both assembly modes.
//! - [`singular`]: the leg and direct-kinematic singularity measures.
//! - [`workspace`]: the constant-orientation workspace polygon.
//! - [`calibration`]: kinematic calibration from measured poses and readings by
//!   inverse-kinematic residuals (Zhuang et al. 1998) or the implicit model (Wampler,
//!   Hollerbach & Arai 1995), on the identifiable parameter set, with observability
//!   indices, standard deviations and pose selection.
//!
//! # Conventions
//!
//! - **Frames**: FF (fixed frame of the base triangle), EE (the moving triangle). A pose
//!   `(a, b, phi)` is `ff_from_ee`: `X_ff = R(phi) x_ee + (a, b)`, phi in (-pi, pi]
//!   (`spotcal_geometry::PlanarPose`).
//! - **Units**: mm and radians; motor readings in steps, `q = scale * reading + offset`
//!   (nominal 0.025 mm per step: a 200 step/rev motor on a 5 mm pitch screw).
//! - **Directions** in the geometry are unit vectors (normalised on input).

pub mod calibration;
pub mod dk;
mod error;
pub mod geometry;
pub mod ik;
pub mod limits;
pub mod singular;
pub mod workspace;

pub use dk::{AssemblyMode, DkSolution, DkSolutions, direct, direct_nearest};
pub use error::{KinematicsError, Result};
pub use geometry::{Geometry, Leg, Line2};
pub use ik::{JointValues, inverse};
pub use spotcal_geometry::PlanarPose;

use nalgebra::{Point2, Vector2};

/// A nominal PDTPM of the paper's size: the fixed edges are tangent lines at 500 mm from
/// (0, 700) mm at 0, 120 and 240 degrees; the rails are tangent lines at 180, 200 and
/// 230 mm from the EE origin, turned 60, 70 and 50 degrees from their edges; 0.025 mm
/// per step, zero offsets. The EE at (0, 700, 0) is well inside its workspace. (A fully
/// symmetric design, equal distances and angles, is a special case: its orientation
/// equation's `(alpha, beta)` moves on a line and its direct kinematics may never reach
/// a double root.)
pub fn nominal() -> Geometry {
    let centre = Vector2::new(0.0, 700.0);
    let leg = |i: usize| {
        let th = (i as f64) * 120f64.to_radians();
        let u = Vector2::new(th.cos(), th.sin());
        let a = Point2::from(centre + Vector2::new(-u.y, u.x) * -500.0);
        let ps = th + [60f64, 70.0, 50.0][i].to_radians();
        let v = Vector2::new(ps.cos(), ps.sin());
        let b = Point2::from(Vector2::new(-v.y, v.x) * -[180.0, 200.0, 230.0][i]);
        // Both lines are built from unit directions: they cannot fail.
        Leg::new(
            Line2 {
                point: a,
                direction: u,
            },
            Line2 {
                point: b,
                direction: v,
            },
            0.025,
            0.0,
        )
    };
    Geometry {
        legs: [leg(0), leg(1), leg(2)],
    }
}
