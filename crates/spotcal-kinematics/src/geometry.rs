//! The geometry of the three PRP legs (the CLI contract's geometry file) and its
//! parameter vector.
//!
//! Leg i: the nut point in FF is `P_i = A_i + q_i u_i` on the fixed edge line (point
//! `A_i`, unit direction `u_i`), with `q_i = k_i m_i + o_i` from the motor reading `m_i`
//! (scale `k_i` mm per step, offset `o_i` mm). The rail is the line through `B_i` along
//! the unit direction `v_i` in the EE frame; the trolley on it carries the revolute joint
//! at `P_i`.

use nalgebra::{Point2, Vector2};

use crate::{KinematicsError, Result};

/// Raw parameters per leg (see [`Geometry::params`]).
pub const PARAMS_PER_LEG: usize = 8;
/// Raw parameters of the 3-leg model.
pub const PARAM_COUNT: usize = 3 * PARAMS_PER_LEG;

/// A line: a point and a unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Line2 {
    /// A point of the line.
    pub point: Point2<f64>,
    /// Unit direction.
    pub direction: Vector2<f64>,
}

impl Line2 {
    /// The line through `point` along `direction` (any non-zero length; normalised).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidGeometry`] (leg 0) for a zero or non-finite direction or
    /// a non-finite point; the caller re-labels the leg.
    pub fn new(point: Point2<f64>, direction: Vector2<f64>) -> Result<Self> {
        let n = direction.norm();
        if !(n > 1e-12) || !n.is_finite() || !point.coords.iter().all(|v| v.is_finite()) {
            return Err(KinematicsError::InvalidGeometry {
                leg: 0,
                reason: "a line has a zero or non-finite direction or point".into(),
            });
        }
        Ok(Self {
            point,
            direction: direction / n,
        })
    }

    /// The direction's angle, rad.
    pub fn angle(&self) -> f64 {
        self.direction.y.atan2(self.direction.x)
    }
}

/// One PRP leg.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Leg {
    /// The fixed edge (ball screw) in FF.
    pub fixed: Line2,
    /// The rail in the EE frame.
    pub rail: Line2,
    /// mm of nut travel per motor step (nominal 0.025).
    pub scale: f64,
    /// mm: `q = scale * reading + offset`.
    pub offset: f64,
}

impl Leg {
    /// A leg from its parts.
    pub fn new(fixed: Line2, rail: Line2, scale: f64, offset: f64) -> Self {
        Self {
            fixed,
            rail,
            scale,
            offset,
        }
    }
}

/// The three legs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Geometry {
    /// Legs 1-3 (index 0-2).
    pub legs: [Leg; 3],
}

/// 2-D cross product `a x b = a.x b.y - a.y b.x`.
pub(crate) fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

impl Geometry {
    /// A validated geometry.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidGeometry`] naming the leg for non-finite values, a zero
    /// or non-finite scale, fixed edges that do not form a proper triangle (two parallel
    /// or all three through one point), or rails that are all parallel (the direct
    /// kinematics is then undetermined).
    pub fn new(legs: [Leg; 3]) -> Result<Self> {
        for (i, l) in legs.iter().enumerate() {
            let vals = [
                l.fixed.point.x,
                l.fixed.point.y,
                l.fixed.direction.x,
                l.fixed.direction.y,
                l.rail.point.x,
                l.rail.point.y,
                l.rail.direction.x,
                l.rail.direction.y,
                l.scale,
                l.offset,
            ];
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(KinematicsError::InvalidGeometry {
                    leg: i,
                    reason: "non-finite value".into(),
                });
            }
            if !(l.scale.abs() > 1e-12) {
                return Err(KinematicsError::InvalidGeometry {
                    leg: i,
                    reason: "zero scale".into(),
                });
            }
            for d in [l.fixed.direction, l.rail.direction] {
                if (d.norm() - 1.0).abs() > 1e-9 {
                    return Err(KinematicsError::InvalidGeometry {
                        leg: i,
                        reason: "direction not normalised (build lines with Line2::new)".into(),
                    });
                }
            }
        }
        // The fixed edges must form a proper triangle: pairwise intersecting, with three
        // distinct corners spanning an area.
        let mut corners = Vec::new();
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let (a, b) = (&legs[i].fixed, &legs[j].fixed);
            let d = cross(&a.direction, &b.direction);
            if d.abs() < 1e-6 {
                return Err(KinematicsError::InvalidGeometry {
                    leg: j,
                    reason: format!(
                        "fixed edges {} and {} are parallel: no triangle",
                        i + 1,
                        j + 1
                    ),
                });
            }
            let t = cross(&(b.point - a.point), &b.direction) / d;
            corners.push(a.point + a.direction * t);
        }
        let area = 0.5 * cross(&(corners[1] - corners[0]), &(corners[2] - corners[0]));
        let scale = (corners[1] - corners[0])
            .norm()
            .max((corners[2] - corners[0]).norm());
        if !(area.abs() > 1e-6 * scale * scale) {
            return Err(KinematicsError::InvalidGeometry {
                leg: 2,
                reason: "the fixed edges meet in one point: no triangle".into(),
            });
        }
        // Rails: at least two non-parallel (otherwise translation along them is free).
        let r = [
            legs[0].rail.direction,
            legs[1].rail.direction,
            legs[2].rail.direction,
        ];
        let spread = cross(&r[0], &r[1])
            .abs()
            .max(cross(&r[1], &r[2]).abs())
            .max(cross(&r[0], &r[2]).abs());
        if spread < 1e-6 {
            return Err(KinematicsError::InvalidGeometry {
                leg: 2,
                reason: "all three rails are parallel".into(),
            });
        }
        Ok(Self { legs })
    }

    /// The raw parameter vector (24): per leg `[A.x, A.y, fixed angle, B.x, B.y, rail
    /// angle, scale, offset]` (mm, rad, mm/step, mm).
    pub fn params(&self) -> [f64; PARAM_COUNT] {
        let mut p = [0.0; PARAM_COUNT];
        for (i, l) in self.legs.iter().enumerate() {
            let k = i * PARAMS_PER_LEG;
            p[k] = l.fixed.point.x;
            p[k + 1] = l.fixed.point.y;
            p[k + 2] = l.fixed.angle();
            p[k + 3] = l.rail.point.x;
            p[k + 4] = l.rail.point.y;
            p[k + 5] = l.rail.angle();
            p[k + 6] = l.scale;
            p[k + 7] = l.offset;
        }
        p
    }

    /// The geometry of a raw parameter vector (inverse of [`Geometry::params`]).
    ///
    /// # Errors
    /// As [`Geometry::new`].
    pub fn from_params(p: &[f64; PARAM_COUNT]) -> Result<Self> {
        let leg = |i: usize| -> Result<Leg> {
            let k = i * PARAMS_PER_LEG;
            let relabel = |e: KinematicsError| match e {
                KinematicsError::InvalidGeometry { reason, .. } => {
                    KinematicsError::InvalidGeometry { leg: i, reason }
                }
                e => e,
            };
            let fixed = Line2::new(
                Point2::new(p[k], p[k + 1]),
                Vector2::new(p[k + 2].cos(), p[k + 2].sin()),
            )
            .map_err(relabel)?;
            let rail = Line2::new(
                Point2::new(p[k + 3], p[k + 4]),
                Vector2::new(p[k + 5].cos(), p[k + 5].sin()),
            )
            .map_err(relabel)?;
            Ok(Leg::new(fixed, rail, p[k + 6], p[k + 7]))
        };
        Self::new([leg(0)?, leg(1)?, leg(2)?])
    }

    /// Names of the raw parameters, in [`Geometry::params`] order
    /// (`leg1.fixed.x`, ..., `leg3.offset`).
    pub fn param_names() -> Vec<String> {
        let mut v = Vec::with_capacity(PARAM_COUNT);
        for i in 1..=3 {
            for n in [
                "fixed.x",
                "fixed.y",
                "fixed.angle",
                "rail.x",
                "rail.y",
                "rail.angle",
                "scale",
                "offset",
            ] {
                v.push(format!("leg{i}.{n}"));
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::nominal;

    #[test]
    fn params_round_trip_and_validation() {
        let g = nominal();
        let g2 = Geometry::from_params(&g.params()).unwrap();
        for (a, b) in g.params().iter().zip(g2.params()) {
            assert!((a - b).abs() < 1e-12);
        }
        let mut legs = g.legs;
        legs[1].fixed = legs[0].fixed;
        assert!(matches!(
            Geometry::new(legs),
            Err(KinematicsError::InvalidGeometry { .. })
        ));
        let mut legs = g.legs;
        legs[2].scale = 0.0;
        assert!(matches!(
            Geometry::new(legs),
            Err(KinematicsError::InvalidGeometry { leg: 2, .. })
        ));
        let mut legs = g.legs;
        for l in &mut legs {
            l.rail = legs_rail_x();
        }
        assert!(Geometry::new(legs).is_err());
        assert!(Line2::new(Point2::origin(), Vector2::zeros()).is_err());
        assert_eq!(Geometry::param_names().len(), PARAM_COUNT);
    }

    fn legs_rail_x() -> Line2 {
        Line2::new(Point2::new(0.0, 1.0), Vector2::x()).unwrap()
    }
}
