//! Rays, planes, ray-plane intersection and least-squares triangulation of two skew
//! lines.
//!
//! These are the geometric steps of Hu & Chang 2012 (eqs. 12-14): a laser beam and a
//! camera ray that should meet at the laser spot are, with noise, two skew lines, and the
//! spot is estimated as the midpoint of their common perpendicular.

use nalgebra::{Point3, Unit, Vector3};

use crate::error::check_finite;
use crate::{GeometryError, Result};

/// `|n · d|` below which a ray is treated as parallel to a plane.
const PARALLEL_RAY_PLANE: f64 = 1e-12;

/// `|d_a × d_b|^2 = 1 - (d_a · d_b)^2` below which two lines are treated as parallel.
const PARALLEL_LINES: f64 = 1e-12;

/// A half-line (or, with negative parameters allowed, a line) `origin + t * direction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray3 {
    /// A point on the ray (`t = 0`).
    pub origin: Point3<f64>,
    /// Unit direction, so `t` is a signed distance from the origin.
    pub direction: Unit<Vector3<f64>>,
}

impl Ray3 {
    /// A ray from an origin and any non-zero direction (normalised here).
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] if the origin is not finite;
    /// [`GeometryError::Degenerate`] if the direction is zero or not finite.
    pub fn new(origin: Point3<f64>, direction: Vector3<f64>) -> Result<Self> {
        check_finite("ray origin", &[origin])?;
        let direction = unit("ray direction", direction)?;
        Ok(Self { origin, direction })
    }

    /// The point at signed distance `t` along the ray.
    pub fn point_at(&self, t: f64) -> Point3<f64> {
        self.origin + self.direction.into_inner() * t
    }
}

/// The plane of points `x` with `normal · x = distance`.
///
/// With a unit normal, `distance` is the signed distance of the plane from the origin
/// along `normal`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane3 {
    /// Unit normal; its sign defines the positive side for [`Plane3::signed_distance`].
    pub normal: Unit<Vector3<f64>>,
    /// Signed distance of the plane from the coordinate origin along `normal`.
    pub distance: f64,
}

impl Plane3 {
    /// The plane `normal · x = distance`, with `normal` of any non-zero length.
    ///
    /// The equation is rescaled with the normal, so `Plane3::new(2 n, 2 d)` is the same
    /// plane as `Plane3::new(n, d)`.
    ///
    /// # Errors
    /// [`GeometryError::Degenerate`] if the normal is zero or not finite;
    /// [`GeometryError::NonFinite`] if `distance` is not finite.
    pub fn new(normal: Vector3<f64>, distance: f64) -> Result<Self> {
        if !distance.is_finite() {
            return Err(GeometryError::NonFinite {
                what: "plane distance",
                index: 0,
            });
        }
        let n = normal.norm();
        let normal = unit("plane normal", normal)?;
        Ok(Self {
            normal,
            distance: distance / n,
        })
    }

    /// The plane through `point` with the given normal (any non-zero length).
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] if the point is not finite;
    /// [`GeometryError::Degenerate`] if the normal is zero or not finite.
    pub fn from_point_normal(point: Point3<f64>, normal: Vector3<f64>) -> Result<Self> {
        check_finite("plane point", &[point])?;
        let normal = unit("plane normal", normal)?;
        Ok(Self {
            normal,
            distance: normal.dot(&point.coords),
        })
    }

    /// Signed distance of a point from the plane, positive on the side `normal` points to.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.distance
    }
}

/// Where a ray meets a plane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RayPlaneHit {
    /// The intersection point.
    pub point: Point3<f64>,
    /// Signed distance along the ray's unit direction; negative means the plane is met
    /// behind the origin (the line, not the half-line, meets it).
    pub t: f64,
}

/// Intersect a ray's line with a plane: `t = (distance - n · o) / (n · d)`.
///
/// Both signs of `t` are returned; callers that need the half-line check `t >= 0`.
/// OpenCV has no direct counterpart.
///
/// # Errors
/// [`GeometryError::Degenerate`] when the ray is parallel to the plane (`|n · d| <
/// 1e-12`), where there is no intersection or the whole line lies in the plane.
pub fn intersect_ray_plane(ray: &Ray3, plane: &Plane3) -> Result<RayPlaneHit> {
    let denom = plane.normal.dot(&ray.direction);
    if denom.abs() < PARALLEL_RAY_PLANE {
        return Err(GeometryError::Degenerate {
            reason: format!("ray is parallel to the plane (|n·d| = {:e})", denom.abs()),
        });
    }
    let t = -plane.signed_distance(&ray.origin) / denom;
    Ok(RayPlaneHit {
        point: ray.point_at(t),
        t,
    })
}

/// Least-squares "intersection" of two (generally skew) lines.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SkewLinesTriangulation {
    /// The estimate: the midpoint of the common perpendicular, `(on_a + on_b) / 2`.
    pub point: Point3<f64>,
    /// The point of line `a` closest to line `b`.
    pub on_a: Point3<f64>,
    /// The point of line `b` closest to line `a`.
    pub on_b: Point3<f64>,
    /// Signed parameter of `on_a` along `a` (distance from `a.origin`).
    pub t_a: f64,
    /// Signed parameter of `on_b` along `b` (distance from `b.origin`).
    pub t_b: f64,
    /// Distance between the lines, `|on_a - on_b|`: a consistency measure (zero when the
    /// lines truly intersect).
    pub gap: f64,
}

/// Triangulate two lines by the midpoint of their common perpendicular.
///
/// Minimises `|a.origin + t_a d_a - b.origin - t_b d_b|^2` over `(t_a, t_b)`; with unit
/// directions the 2x2 normal equations give, with `w = o_a - o_b`, `c = d_a · d_b`,
/// `p = d_a · w`, `q = d_b · w`:
/// `t_a = (c q - p) / (1 - c^2)`, `t_b = (q - c p) / (1 - c^2)`.
/// `1 - c^2` is evaluated as `|d_a × d_b|^2`, which keeps its relative accuracy for nearly
/// parallel lines. This is the beam-camera ray triangulation of Hu & Chang 2012
/// (eqs. 12-14). Both signs of the parameters are returned (the lines, not the rays).
///
/// OpenCV has no direct counterpart: `cv::triangulatePoints` is the projective (DLT)
/// version for two cameras.
///
/// # Errors
/// [`GeometryError::Degenerate`] when the lines are parallel (`1 - (d_a · d_b)^2 <
/// 1e-12`, i.e. an angle below about `1e-6` rad), where the closest points are not unique.
pub fn triangulate_skew_lines(a: &Ray3, b: &Ray3) -> Result<SkewLinesTriangulation> {
    let (da, db) = (a.direction.into_inner(), b.direction.into_inner());
    let denom = da.cross(&db).norm_squared();
    if denom < PARALLEL_LINES {
        return Err(GeometryError::Degenerate {
            reason: format!("lines are parallel (1 - cos^2 = {denom:e})"),
        });
    }
    let w = a.origin - b.origin;
    let c = da.dot(&db);
    let p = da.dot(&w);
    let q = db.dot(&w);
    let t_a = (c * q - p) / denom;
    let t_b = (q - c * p) / denom;
    let on_a = a.point_at(t_a);
    let on_b = b.point_at(t_b);
    Ok(SkewLinesTriangulation {
        point: nalgebra::center(&on_a, &on_b),
        on_a,
        on_b,
        t_a,
        t_b,
        gap: (on_a - on_b).norm(),
    })
}

/// Normalise a direction, rejecting zero, tiny and non-finite vectors.
fn unit(what: &str, v: Vector3<f64>) -> Result<Unit<Vector3<f64>>> {
    let n = v.norm();
    // `n > 0` alone lets subnormal vectors through, whose normalisation overflows.
    if !(n.is_finite() && n > f64::MIN_POSITIVE) {
        return Err(GeometryError::Degenerate {
            reason: format!("{what} must be finite and non-zero, got {v:?}"),
        });
    }
    Ok(Unit::new_unchecked(v / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_and_plane_constructors_validate() {
        assert!(matches!(
            Ray3::new(Point3::origin(), Vector3::zeros()),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            Ray3::new(Point3::origin(), Vector3::new(f64::NAN, 0.0, 1.0)),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            Ray3::new(Point3::new(f64::INFINITY, 0.0, 0.0), Vector3::z()),
            Err(GeometryError::NonFinite { .. })
        ));
        assert!(matches!(
            Plane3::new(Vector3::zeros(), 1.0),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            Plane3::new(Vector3::z(), f64::NAN),
            Err(GeometryError::NonFinite { .. })
        ));
        assert!(matches!(
            Plane3::from_point_normal(Point3::origin(), Vector3::new(0.0, f64::INFINITY, 0.0)),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn ray_direction_is_normalised() -> Result<()> {
        let r = Ray3::new(Point3::new(1.0, 2.0, 3.0), Vector3::new(0.0, 0.0, -5.0))?;
        assert_eq!(r.direction.into_inner(), Vector3::new(0.0, 0.0, -1.0));
        assert_eq!(r.point_at(2.0), Point3::new(1.0, 2.0, 1.0));
        Ok(())
    }

    #[test]
    fn plane_equation_rescaled_and_signed_distance() -> Result<()> {
        let p = Plane3::new(Vector3::new(0.0, 0.0, 2.0), 6.0)?;
        assert_eq!(p.distance, 3.0);
        assert_eq!(p.signed_distance(&Point3::new(5.0, -1.0, 4.0)), 1.0);
        assert_eq!(p.signed_distance(&Point3::new(0.0, 0.0, 0.0)), -3.0);
        let q = Plane3::from_point_normal(Point3::new(7.0, 8.0, 3.0), Vector3::z())?;
        assert_eq!(q, p);
        Ok(())
    }

    #[test]
    fn ray_hits_plane_in_front_and_behind() -> Result<()> {
        let plane = Plane3::from_point_normal(Point3::new(0.0, 0.0, 10.0), Vector3::z())?;
        let ray = Ray3::new(Point3::new(1.0, 1.0, 0.0), Vector3::new(1.0, 0.0, 1.0))?;
        let hit = intersect_ray_plane(&ray, &plane)?;
        assert!((hit.point - Point3::new(11.0, 1.0, 10.0)).norm() < 1e-12);
        assert!((hit.t - 10.0 * 2f64.sqrt()).abs() < 1e-12);
        assert!(plane.signed_distance(&hit.point).abs() < 1e-12);

        let back = Ray3::new(Point3::new(0.0, 0.0, 20.0), Vector3::z())?;
        let hit = intersect_ray_plane(&back, &plane)?;
        assert!((hit.t + 10.0).abs() < 1e-12);
        Ok(())
    }

    #[test]
    fn parallel_ray_and_plane_is_degenerate() -> Result<()> {
        let plane = Plane3::new(Vector3::z(), 1.0)?;
        let ray = Ray3::new(Point3::origin(), Vector3::new(1.0, 1.0, 1e-14))?;
        assert!(matches!(
            intersect_ray_plane(&ray, &plane),
            Err(GeometryError::Degenerate { .. })
        ));
        Ok(())
    }

    #[test]
    fn intersecting_lines_meet_exactly() -> Result<()> {
        let x = Point3::new(3.0, -2.0, 5.0);
        let a = Ray3::new(Point3::new(0.0, 0.0, 0.0), x.coords)?;
        let b = Ray3::new(Point3::new(10.0, 0.0, 0.0), x - Point3::new(10.0, 0.0, 0.0))?;
        let tri = triangulate_skew_lines(&a, &b)?;
        assert!((tri.point - x).norm() < 1e-12);
        assert!(tri.gap < 1e-12);
        assert!((tri.t_a - x.coords.norm()).abs() < 1e-12);
        Ok(())
    }

    #[test]
    fn skew_lines_midpoint_and_gap() -> Result<()> {
        // a: the x axis; b: parallel to y through (0, 0, 2). Common perpendicular is the
        // z axis segment from (0,0,0) to (0,0,2).
        let a = Ray3::new(Point3::new(-5.0, 0.0, 0.0), Vector3::x())?;
        let b = Ray3::new(Point3::new(0.0, 3.0, 2.0), Vector3::y())?;
        let tri = triangulate_skew_lines(&a, &b)?;
        assert!((tri.on_a - Point3::origin()).norm() < 1e-12);
        assert!((tri.on_b - Point3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
        assert!((tri.point - Point3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        assert!((tri.gap - 2.0).abs() < 1e-12);
        assert!((tri.t_a - 5.0).abs() < 1e-12);
        assert!((tri.t_b + 3.0).abs() < 1e-12);
        // The connecting segment is perpendicular to both lines.
        let seg = tri.on_b - tri.on_a;
        assert!(seg.dot(&a.direction).abs() < 1e-12 && seg.dot(&b.direction).abs() < 1e-12);
        Ok(())
    }

    #[test]
    fn parallel_lines_are_degenerate() -> Result<()> {
        let a = Ray3::new(Point3::origin(), Vector3::x())?;
        let b = Ray3::new(Point3::new(0.0, 1.0, 0.0), Vector3::new(-1.0, 1e-8, 0.0))?;
        assert!(matches!(
            triangulate_skew_lines(&a, &b),
            Err(GeometryError::Degenerate { .. })
        ));
        // Just above the threshold (angle 1e-5 rad) still solves.
        let c = Ray3::new(Point3::new(0.0, 1.0, 1.0), Vector3::new(1.0, 1e-5, 0.0))?;
        assert!(triangulate_skew_lines(&a, &c).is_ok());
        Ok(())
    }
}
