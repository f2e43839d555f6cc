//! The constant-orientation workspace: at a fixed phi, every leg's nut position `q_i` and
//! trolley position `s_i` are affine in the translation t, so stroke and rail limits are
//! half-planes and the workspace is their intersection, a convex polygon (computed by
//! clipping, Sutherland-Hodgman).

use nalgebra::{Point2, Vector2};

use crate::geometry::{Geometry, cross};
use crate::ik::rot;
use crate::{KinematicsError, Result};

/// Travel limits of one leg, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LegLimits {
    /// Nut positions `q` allowed along the fixed edge: `[min, max]`.
    pub stroke: [f64; 2],
    /// Trolley positions `s` allowed along the rail: `[min, max]`.
    pub rail: [f64; 2],
}

impl LegLimits {
    /// Limits from their parts.
    pub fn new(stroke: [f64; 2], rail: [f64; 2]) -> Self {
        Self { stroke, rail }
    }
}

/// The workspace polygon (counter-clockwise vertices of the EE origin's reachable
/// translations) at orientation `phi`; empty when nothing is reachable.
///
/// # Errors
/// [`KinematicsError::InvalidParameter`] for empty or non-finite limits;
/// [`KinematicsError::Singular`] if a rail is parallel to its fixed edge at this phi (the
/// joint value is then not a function of the pose).
pub fn constant_orientation(
    geometry: &Geometry,
    limits: &[LegLimits; 3],
    phi: f64,
) -> Result<Vec<Point2<f64>>> {
    let r = rot(phi);
    // Half-planes g . t <= h.
    let mut planes: Vec<(Vector2<f64>, f64)> = Vec::new();
    for (i, (l, lim)) in geometry.legs.iter().zip(limits).enumerate() {
        for pair in [lim.stroke, lim.rail] {
            if !(pair[0] <= pair[1]) || !pair[0].is_finite() || !pair[1].is_finite() {
                return Err(KinematicsError::InvalidParameter {
                    name: "limits",
                    reason: format!("leg {i}: {pair:?} is not an interval"),
                });
            }
        }
        let u = l.fixed.direction;
        let rv = r * l.rail.direction;
        let d = cross(&u, &rv);
        if !(d.abs() > crate::ik::SINGULAR_SINE) {
            return Err(KinematicsError::Singular {
                leg: i,
                sine: d.abs(),
            });
        }
        let c = r * l.rail.point.coords - l.fixed.point.coords;
        // q = cross(t + c, rv) / d = gq . t + q0; s = cross(t + c, u) / d.
        let gq = Vector2::new(rv.y, -rv.x) / d;
        let q0 = cross(&c, &rv) / d;
        let gs = Vector2::new(u.y, -u.x) / d;
        let s0 = cross(&c, &u) / d;
        planes.push((gq, lim.stroke[1] - q0));
        planes.push((-gq, q0 - lim.stroke[0]));
        planes.push((gs, lim.rail[1] - s0));
        planes.push((-gs, s0 - lim.rail[0]));
    }
    // Start from a square that contains every bounded answer: the limits bound q and s,
    // so |t| is at most the largest corner distance plus the limits.
    let big = 1e7;
    let mut poly = vec![
        Point2::new(-big, -big),
        Point2::new(big, -big),
        Point2::new(big, big),
        Point2::new(-big, big),
    ];
    for (g, h) in planes {
        poly = clip(&poly, &g, h);
        if poly.is_empty() {
            break;
        }
    }
    Ok(poly)
}

fn clip(poly: &[Point2<f64>], g: &Vector2<f64>, h: f64) -> Vec<Point2<f64>> {
    let inside = |p: &Point2<f64>| g.dot(&p.coords) <= h;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let a = poly[k];
        let b = poly[(k + 1) % poly.len()];
        let (ia, ib) = (inside(&a), inside(&b));
        if ia {
            out.push(a);
        }
        if ia != ib {
            let fa = g.dot(&a.coords) - h;
            let fb = g.dot(&b.coords) - h;
            let t = fa / (fa - fb);
            out.push(a + (b - a) * t);
        }
    }
    out
}
