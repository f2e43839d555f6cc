//! Physically sensible magnitudes of the PDTPM's inputs.
//!
//! The kinematics square lengths and multiply joint values by scales: finite inputs of
//! 1e300 overflow to infinity (or to a "solution" at the origin that satisfies nothing).
//! A PDTPM is a bench-top to room-sized machine, so every input is bounded far beyond
//! any real robot and far below overflow; the front doors (geometry and measurement
//! files, command-line options) check these bounds where a value enters and name it.
//! Within them, every intermediate of [`crate::inverse`] and [`crate::direct`] stays
//! below ~1e25.
//!
//! | value | bound |
//! |---|---|
//! | lengths: `fixed.point`, `rail.point`, `offset`, pose `a`, `b` | `|x| <= 1e5` mm (100 m) |
//! | pose `phi` | `|phi| <= 1e3` rad |
//! | `scale` | `1e-9 <= |scale| <= 1e3` mm per step |
//! | joint value `q = scale * reading + offset` | `|q| <= 1e6` mm |
//! | reading | `|m| <= 1e15` steps |

use spotcal_geometry::PlanarPose;

use crate::geometry::{Geometry, Leg};
use crate::{KinematicsError, Result};

/// Largest |length| of a geometry point, an offset or a pose translation, mm.
pub const MAX_LENGTH: f64 = 1e5;
/// Largest |phi| of a pose, rad (it is wrapped to (-pi, pi]; beyond this the input is
/// almost certainly a unit error, and `sin`/`cos` lose precision).
pub const MAX_ANGLE: f64 = 1e3;
/// Smallest |scale|, mm per step.
pub const MIN_SCALE: f64 = 1e-9;
/// Largest |scale|, mm per step.
pub const MAX_SCALE: f64 = 1e3;
/// Largest |joint value| `q = scale * reading + offset`, mm (ten times a length: a nut
/// may travel beyond the drawing, not to another town).
pub const MAX_JOINT: f64 = 1e6;
/// Largest |reading|, steps (`MAX_JOINT / MIN_SCALE`).
pub const MAX_READING: f64 = 1e15;

fn out_of_range(field: impl Into<String>, value: f64, range: &str) -> KinematicsError {
    KinematicsError::OutOfRange {
        field: field.into(),
        value,
        range: range.into(),
    }
}

/// `|value| <= max` and finite, else [`KinematicsError::OutOfRange`] naming `field`.
fn bounded(field: impl Into<String>, value: f64, max: f64, range: &str) -> Result<()> {
    if value.abs() <= max {
        Ok(())
    } else {
        Err(out_of_range(field, value, range))
    }
}

/// Check a geometry's points, scales and offsets; fields are named as in the geometry
/// file (`legs[1].scale`, `legs[0].fixed.point[1]`).
///
/// # Errors
/// [`KinematicsError::OutOfRange`] for the first value out of range.
pub fn check_geometry(g: &Geometry) -> Result<()> {
    check_legs(&g.legs)
}

/// [`check_geometry`] of legs not yet validated by [`Geometry::new`]: check first, so
/// that a point of 1e308 is named as such rather than as the degenerate triangle its
/// overflowing corners make.
///
/// # Errors
/// As [`check_geometry`].
pub fn check_legs(legs: &[Leg; 3]) -> Result<()> {
    for (i, l) in legs.iter().enumerate() {
        for (line, p) in [("fixed", l.fixed.point), ("rail", l.rail.point)] {
            for (k, v) in p.coords.iter().enumerate() {
                bounded(
                    format!("legs[{i}].{line}.point[{k}]"),
                    *v,
                    MAX_LENGTH,
                    "|point| <= 1e5 mm",
                )?;
            }
        }
        let s = l.scale.abs();
        // NaN fails `contains` too.
        if !(MIN_SCALE..=MAX_SCALE).contains(&s) {
            return Err(out_of_range(
                format!("legs[{i}].scale"),
                l.scale,
                "1e-9 <= |scale| <= 1e3 mm per step",
            ));
        }
        bounded(
            format!("legs[{i}].offset"),
            l.offset,
            MAX_LENGTH,
            "|offset| <= 1e5 mm",
        )?;
    }
    Ok(())
}

/// Check a pose's components (`a`, `b`, `phi`) as given, before wrapping `phi`.
///
/// # Errors
/// [`KinematicsError::OutOfRange`] naming `a`, `b` or `phi`.
pub fn check_pose(a: f64, b: f64, phi: f64) -> Result<()> {
    bounded("a", a, MAX_LENGTH, "|a| <= 1e5 mm")?;
    bounded("b", b, MAX_LENGTH, "|b| <= 1e5 mm")?;
    bounded("phi", phi, MAX_ANGLE, "|phi| <= 1e3 rad")
}

/// [`check_pose`] of a built pose.
///
/// # Errors
/// As [`check_pose`].
pub fn check_planar_pose(p: &PlanarPose) -> Result<()> {
    check_pose(p.a, p.b, p.phi)
}

/// Check motor readings without a geometry: finite, `|m| <= MAX_READING`; fields
/// `readings[i]`.
///
/// # Errors
/// [`KinematicsError::OutOfRange`] for the first reading out of range.
pub fn check_readings(readings: &[f64; 3]) -> Result<()> {
    for (i, m) in readings.iter().enumerate() {
        bounded(
            format!("readings[{i}]"),
            *m,
            MAX_READING,
            "|reading| <= 1e15 steps",
        )?;
    }
    Ok(())
}

/// Check motor readings against a geometry: [`check_readings`], and every joint value
/// `q = scale * reading + offset` within `MAX_JOINT` (fields `readings[i]`, the message
/// giving the nut position).
///
/// # Errors
/// [`KinematicsError::OutOfRange`] for the first reading out of range.
pub fn check_joint_readings(g: &Geometry, readings: &[f64; 3]) -> Result<()> {
    check_readings(readings)?;
    for (i, (m, l)) in readings.iter().zip(&g.legs).enumerate() {
        let q = l.scale * m + l.offset;
        if !(q.abs() <= MAX_JOINT) {
            return Err(out_of_range(
                format!("readings[{i}]"),
                *m,
                &format!(
                    "it puts nut {} at q = {q:.3e} mm, beyond |q| <= 1e6 mm",
                    i + 1
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::nominal;

    #[test]
    fn the_nominal_and_its_workspace_are_within_range() {
        let g = nominal();
        check_geometry(&g).unwrap();
        check_pose(12.5, 701.0, 0.1).unwrap();
        check_joint_readings(&g, &[1e4, -2e4, 3e4]).unwrap();
    }

    #[test]
    fn huge_values_are_named() {
        let mut g = nominal();
        g.legs[1].offset = 1e308;
        let e = check_geometry(&g).unwrap_err().to_string();
        assert!(e.contains("legs[1].offset"), "{e}");
        let mut g = nominal();
        g.legs[2].scale = 1e308;
        assert!(
            check_geometry(&g)
                .unwrap_err()
                .to_string()
                .contains("legs[2].scale")
        );
        g.legs[2].scale = 1e-300;
        assert!(check_geometry(&g).is_err());
        assert!(
            check_pose(1e308, 0.0, 0.0)
                .unwrap_err()
                .to_string()
                .starts_with("a =")
        );
        assert!(check_pose(0.0, 0.0, f64::NAN).is_err());
        let e = check_joint_readings(&nominal(), &[1e300, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("readings[0]"), "{e}");
        let e = check_joint_readings(&nominal(), &[0.0, 1e12, 0.0]).unwrap_err();
        assert!(e.to_string().contains("nut 2"), "{e}");
    }
}
