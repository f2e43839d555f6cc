//! Planning hand poses for a data collection: the paper's recommended procedure
//! (Hu & Chang 2012, sec. 4.1 "Simulations": at each orientation aim the beam at a random
//! place in view, then translate along three directions, three stops each).
//!
//! Given the expected parameters (a rough guess is enough), [`plan_poses`] returns poses
//! whose spots land in the image; with [`crate::plan_precision`] a user can see the
//! standard deviations a design will give before collecting any data.

use nalgebra::{Isometry3, Point2, Rotation3, Translation3, Unit, Vector3};
use rand::{Rng, RngExt};
use spotcal_geometry::camera::Camera;

use crate::design::scatter_eigenvalues;
use crate::model::LaserParams;
use crate::{LaserError, Result};

/// Options of [`plan_poses`]. Build by value: `PosePlan::default().orientations(9)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PosePlan {
    /// Number of hand orientations. Default 5 (the paper's simulation).
    pub orientations: usize,
    /// Translation directions per orientation. Default 3.
    pub directions: usize,
    /// Stops along each direction. Default 3 (so 1 + 3 x 3 = 10 samples per orientation).
    pub stops: usize,
    /// Distance between stops, mm. Default 30.
    pub step_mm: f64,
    /// Distance from the beam origin to the plane along the beam, mm. Default 300.
    pub standoff_mm: f64,
    /// Largest angle between the beam and the plane normal, rad. Default 30 degrees.
    pub max_tilt: f64,
    /// Translation directions mutually orthogonal (better conditioned) instead of the
    /// paper's independent random directions. Default false.
    pub orthogonal: bool,
    /// Image size used to keep the spots in view, pixels; default `None`: the camera's
    /// image size, else `(2 u0 + 1) x (2 v0 + 1)`.
    pub image_size: Option<[u32; 2]>,
    /// Margin kept from the image border, pixels. Default 20.
    pub margin_px: f64,
}

impl Default for PosePlan {
    fn default() -> Self {
        Self {
            orientations: 5,
            directions: 3,
            stops: 3,
            step_mm: 30.0,
            standoff_mm: 300.0,
            max_tilt: 30f64.to_radians(),
            orthogonal: false,
            image_size: None,
            margin_px: 20.0,
        }
    }
}

impl PosePlan {
    /// Set the number of orientations.
    pub fn orientations(mut self, n: usize) -> Self {
        self.orientations = n;
        self
    }
    /// Set directions per orientation and stops per direction.
    pub fn moves(mut self, directions: usize, stops: usize) -> Self {
        self.directions = directions;
        self.stops = stops;
        self
    }
    /// Set the step between stops, mm.
    pub fn step_mm(mut self, s: f64) -> Self {
        self.step_mm = s;
        self
    }
    /// Set the beam length to the plane, mm.
    pub fn standoff_mm(mut self, s: f64) -> Self {
        self.standoff_mm = s;
        self
    }
    /// Set the largest beam tilt from the plane normal, rad.
    pub fn max_tilt(mut self, t: f64) -> Self {
        self.max_tilt = t;
        self
    }
    /// Use orthogonal translation directions.
    pub fn orthogonal(mut self, yes: bool) -> Self {
        self.orthogonal = yes;
        self
    }
    /// Set the image size.
    pub fn image_size(mut self, w: u32, h: u32) -> Self {
        self.image_size = Some([w, h]);
        self
    }

    /// Samples per orientation.
    pub fn per_orientation(&self) -> usize {
        1 + self.directions * self.stops
    }
}

/// A uniformly distributed unit vector (z uniform in [-1, 1), azimuth uniform: Archimedes).
pub fn random_unit<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    let z: f64 = rng.random_range(-1.0..1.0);
    let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).sqrt();
    Vector3::new(s * a.cos(), s * a.sin(), z)
}

/// Hand poses following the paper's procedure for the expected parameters `expected`:
/// per orientation a random spot in view, a random beam tilt up to `max_tilt` from the
/// plane normal and a random spin of the hand about the beam, then `directions` random
/// directions with `stops` stops each. A plan whose spot would leave the image is drawn
/// again (up to 1000 times per orientation), and so is a set of directions whose
/// translations are nearly coplanar (smallest scatter eigenvalue below 1 % of the largest).
///
/// # Errors
/// [`LaserError::InvalidParameter`] for bad options; [`LaserError::Degenerate`] if no
/// orientation keeps its spots in view (the image is too small for the steps).
pub fn plan_poses<R: Rng + ?Sized>(
    camera: &Camera,
    expected: &LaserParams,
    plan: &PosePlan,
    rng: &mut R,
) -> Result<Vec<Isometry3<f64>>> {
    let bad = |name: &'static str, reason: &str| LaserError::InvalidParameter {
        name,
        reason: reason.into(),
    };
    if plan.orientations == 0 || plan.directions == 0 || plan.stops == 0 {
        return Err(bad(
            "orientations / directions / stops",
            "must be at least 1",
        ));
    }
    if !(plan.step_mm > 0.0) || !(plan.standoff_mm > 0.0) || !plan.step_mm.is_finite() {
        return Err(bad("step_mm / standoff_mm", "must be finite and positive"));
    }
    if !(plan.max_tilt >= 0.0) || !(plan.max_tilt < 1.5) {
        return Err(bad("max_tilt", "must be in [0, 1.5) rad"));
    }
    let k = camera.intrinsics;
    let [w, h] = plan.image_size.or(camera.image_size).unwrap_or([
        (2.0 * k.u0 + 1.0).round().max(1.0) as u32,
        (2.0 * k.v0 + 1.0).round().max(1.0) as u32,
    ]);
    let (w, h) = (f64::from(w), f64::from(h));
    let m = plan.margin_px;
    if !(w > 2.0 * m + 1.0) || !(h > 2.0 * m + 1.0) {
        return Err(bad("image_size", "too small for the margin"));
    }
    let inside = |p: &Point2<f64>| {
        p.x >= m - 0.5 && p.x <= w - 0.5 - m && p.y >= m - 0.5 && p.y <= h - 0.5 - m
    };
    let n = expected.plane.normal_camera.into_inner();
    let d = expected.plane.distance;
    let base_from_camera = expected.base_from_camera;
    let u_ee = expected.beam.direction_ee;
    let mut poses = Vec::new();
    for _ in 0..plan.orientations {
        let mut found = None;
        for _ in 0..1000 {
            // A random spot in view and its point on the plane.
            let px = Point2::new(rng.random_range(m..w - m), rng.random_range(m..h - m));
            let Ok(ray) = camera.unproject(&px) else {
                continue;
            };
            let nr = n.dot(&ray);
            if !(nr > 0.0) {
                continue;
            }
            let target_cam = ray * (d / nr);
            // A beam direction (camera frame) within max_tilt of the normal, pointing
            // into the plane.
            let axis = n.cross(&random_unit(rng));
            let tilt = rng.random_range(0.0..=plan.max_tilt);
            let dir_cam = if axis.norm() > 1e-9 {
                Rotation3::from_axis_angle(&Unit::new_normalize(axis), tilt) * n
            } else {
                n
            };
            let dir_base = base_from_camera.rotation * dir_cam;
            let Some(align) = Rotation3::rotation_between(&u_ee, &dir_base) else {
                continue;
            };
            let spin = Rotation3::from_axis_angle(
                &Unit::new_normalize(dir_base),
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            );
            let r_m = spin * align;
            let target_base = base_from_camera * nalgebra::Point3::from(target_cam);
            let origin_base = target_base - dir_base * plan.standoff_mm;
            let t0 = origin_base.coords - r_m * expected.beam.origin_ee.coords;
            let dirs: Vec<Vector3<f64>> = if plan.orthogonal {
                let q =
                    Rotation3::new(random_unit(rng) * rng.random_range(0.0..std::f64::consts::PI));
                (0..plan.directions)
                    .map(|j| q.matrix().column(j % 3).into_owned())
                    .collect()
            } else {
                (0..plan.directions).map(|_| random_unit(rng)).collect()
            };
            let mut group = vec![Isometry3::from_parts(Translation3::from(t0), r_m.into())];
            for dj in &dirs {
                for s in 1..=plan.stops {
                    let t = t0 + dj * (plan.step_mm * s as f64);
                    group.push(Isometry3::from_parts(Translation3::from(t), r_m.into()));
                }
            }
            // The paper draws the directions independently; a draw that is nearly
            // coplanar is drawn again, because such a design fails validation.
            let t: Vec<Vector3<f64>> = group.iter().map(|p| p.translation.vector).collect();
            let ev = scatter_eigenvalues(&t);
            if plan.directions >= 3 && !(ev[2] > 0.01 * ev[0]) {
                continue;
            }
            let ok = group
                .iter()
                .all(|p| expected.predict(camera, p).is_ok_and(|q| inside(&q)));
            if ok {
                found = Some(group);
                break;
            }
        }
        match found {
            Some(g) => poses.extend(g),
            None => {
                return Err(LaserError::Degenerate {
                    reason: "no orientation keeps the spots in view; reduce step_mm or max_tilt"
                        .into(),
                });
            }
        }
    }
    Ok(poses)
}
