//! The forward model: the 13 parameters, a robot pose, and the laser spot's pixel
//! (Hu & Chang 2012, eqs. 1-2, 7-8 and 35).
//!
//! For a hand pose `base_from_ee = (R_m, t)` the beam leaves the point
//! `R_m o_E + t` along `R_m u_E` (base frame). In the camera frame
//! (`camera_from_base = base_from_camera^-1`) it meets the plane `a . X = a . a`
//! (`a = d n`, the plane's point nearest to the camera) at
//! `X = o + s u`, `s = (a.a - a.o) / (a.u)`, and the camera projects `X` with its
//! intrinsics and distortion. OpenCV has no counterpart; `cv::projectPoints` is the last
//! step.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, SMatrix, Translation3, Unit, Vector3};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::rotation::{right_jacobian, rotation_from_rotation_vector, skew};

use crate::{LaserError, Result};

/// Number of calibrated parameters.
pub const PARAMETER_COUNT: usize = 13;

/// Which coordinate of the beam origin (EE frame) is fixed at zero.
///
/// The origin is any point of the beam; it is made unique by taking the point where the
/// beam crosses one coordinate plane of the EE frame. The best-conditioned choice is the
/// plane the beam crosses most steeply: the axis of the beam direction's largest
/// component ([`OriginAxis::steepest`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OriginAxis {
    /// `o_E = (0, y, z)`: the beam crosses the EE's x = 0 plane (the paper's choice).
    X,
    /// `o_E = (x, 0, z)`.
    Y,
    /// `o_E = (x, y, 0)`.
    Z,
}

impl OriginAxis {
    /// Index of the zero coordinate (0, 1, 2).
    pub fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }

    /// The axis of the largest component of `direction`: the EE coordinate plane the
    /// beam crosses most steeply.
    pub fn steepest(direction: &Vector3<f64>) -> Self {
        let a = direction.abs();
        if a.x >= a.y && a.x >= a.z {
            Self::X
        } else if a.y >= a.z {
            Self::Y
        } else {
            Self::Z
        }
    }

    /// Indices of the two free coordinates.
    pub fn free(self) -> [usize; 2] {
        match self {
            Self::X => [1, 2],
            Self::Y => [0, 2],
            Self::Z => [0, 1],
        }
    }
}

/// The laser beam in the EE frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Beam {
    /// Unit direction `u_E`, pointing from the pointer towards the plane.
    pub direction_ee: Unit<Vector3<f64>>,
    /// A point of the beam, with coordinate `axis` equal to zero.
    pub origin_ee: Point3<f64>,
    /// Which coordinate of `origin_ee` is zero.
    pub axis: OriginAxis,
}

impl Beam {
    /// The beam through `point` along `direction` (any non-zero length), represented by
    /// its crossing with the EE plane `axis = 0`.
    ///
    /// # Errors
    /// [`LaserError::Degenerate`] if the direction is zero or not finite, or (nearly)
    /// parallel to that plane (component below 1e-6 of its length).
    pub fn new(direction: Vector3<f64>, point: Point3<f64>, axis: OriginAxis) -> Result<Self> {
        let norm = direction.norm();
        if !(norm > 0.0) || !norm.is_finite() || !point.coords.iter().all(|v| v.is_finite()) {
            return Err(LaserError::Degenerate {
                reason: "beam direction or point is zero or not finite".into(),
            });
        }
        let u = direction / norm;
        let i = axis.index();
        if u[i].abs() < 1e-6 {
            return Err(LaserError::Degenerate {
                reason: format!("the beam is parallel to the EE plane {axis:?} = 0"),
            });
        }
        let s = -point[i] / u[i];
        let mut origin = point + u * s;
        origin[i] = 0.0;
        Ok(Self {
            direction_ee: Unit::new_unchecked(u),
            origin_ee: origin,
            axis,
        })
    }

    /// The paper's spherical angles `(theta, phi)` of the direction:
    /// `u_E = (cos theta sin phi, sin theta sin phi, cos phi)`, theta in (-pi, pi],
    /// phi in [0, pi].
    pub fn spherical(&self) -> [f64; 2] {
        let u = self.direction_ee;
        [u.y.atan2(u.x), u.z.clamp(-1.0, 1.0).acos()]
    }

    /// The direction from the paper's spherical angles `(theta, phi)`.
    pub fn direction_from_spherical(theta: f64, phi: f64) -> Vector3<f64> {
        Vector3::new(theta.cos() * phi.sin(), theta.sin() * phi.sin(), phi.cos())
    }

    /// The same beam with its origin on another EE coordinate plane.
    ///
    /// # Errors
    /// As [`Beam::new`].
    pub fn with_axis(&self, axis: OriginAxis) -> Result<Self> {
        Self::new(self.direction_ee.into_inner(), self.origin_ee, axis)
    }
}

/// The working plane in the camera frame: `normal . X = distance`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct WorkPlane {
    /// Unit normal pointing away from the camera.
    pub normal_camera: Unit<Vector3<f64>>,
    /// Distance from the camera centre, > 0.
    pub distance: f64,
}

impl WorkPlane {
    /// The plane `normal . X = distance`; the normal is normalised and its sign chosen so
    /// that it points away from the camera.
    ///
    /// # Errors
    /// [`LaserError::Degenerate`] if the normal is zero or not finite, or the plane passes
    /// through the camera centre.
    pub fn new(normal: Vector3<f64>, distance: f64) -> Result<Self> {
        let norm = normal.norm();
        if !(norm > 0.0) || !norm.is_finite() || !distance.is_finite() {
            return Err(LaserError::Degenerate {
                reason: "plane normal is zero or not finite".into(),
            });
        }
        let (n, d) = (normal / norm, distance / norm);
        if !(d.abs() > 0.0) {
            return Err(LaserError::Degenerate {
                reason: "the plane passes through the camera centre".into(),
            });
        }
        let (n, d) = if d < 0.0 { (-n, -d) } else { (n, d) };
        Ok(Self {
            normal_camera: Unit::new_unchecked(n),
            distance: d,
        })
    }

    /// The plane's point nearest to the camera, `a = d n` (the paper's parameters).
    pub fn nearest_point(&self) -> Vector3<f64> {
        self.normal_camera.into_inner() * self.distance
    }
}

/// The 13 parameters of the laser eye-to-hand-workspace model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LaserParams {
    /// The camera in the robot base (6 parameters).
    pub base_from_camera: Isometry3<f64>,
    /// The working plane in the camera frame (3).
    pub plane: WorkPlane,
    /// The beam in the EE frame (2 + 2).
    pub beam: Beam,
}

/// One observation: a hand pose and the laser spot's pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Sample {
    /// The robot's reported hand pose.
    pub base_from_ee: Isometry3<f64>,
    /// The spot centre, pixels (centre of the top-left pixel is (0, 0)).
    pub pixel: Point2<f64>,
}

impl Sample {
    /// A sample from its parts.
    pub fn new(base_from_ee: Isometry3<f64>, pixel: Point2<f64>) -> Self {
        Self {
            base_from_ee,
            pixel,
        }
    }
}

/// A predicted spot with the Jacobian of its pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Prediction {
    /// The predicted pixel.
    pub pixel: Point2<f64>,
    /// The spot in the camera frame.
    pub spot_camera: Point3<f64>,
    /// Distance from the beam origin to the spot along the beam (mm, > 0).
    pub beam_length: f64,
    /// `d pixel / d delta` (2 x 13) with respect to the local parameters of
    /// [`LaserParams::retract`] at `delta = 0`.
    pub jacobian: SMatrix<f64, 2, PARAMETER_COUNT>,
}

impl LaserParams {
    /// The parameters from their parts.
    pub fn new(base_from_camera: Isometry3<f64>, plane: WorkPlane, beam: Beam) -> Self {
        Self {
            base_from_camera,
            plane,
            beam,
        }
    }

    /// The local (minimal) parameters `delta` (13) around `self`:
    ///
    /// | index | meaning |
    /// |---|---|
    /// | 0-2 | rotation vector `w`: `R = R_self Exp(w)` (rad, about the camera axes) |
    /// | 3-5 | `T` (mm): the camera centre in the base |
    /// | 6-8 | `a = d n` (mm): the plane's nearest point, camera frame |
    /// | 9-10 | beam direction tangent `(alpha, beta)`: `u = normalise(u_self + alpha e1 + beta e2)` |
    /// | 11-12 | the beam origin's two free coordinates (mm) |
    ///
    /// `e1, e2` are [`tangent_basis`] of the current direction. Every component is
    /// additive except the rotation, so the map is exact (no linearisation).
    ///
    /// # Errors
    /// [`LaserError::Degenerate`] if the result is not a valid model (zero plane point,
    /// zero direction, beam parallel to its origin plane).
    pub fn retract(&self, delta: &[f64; PARAMETER_COUNT]) -> Result<Self> {
        let r = self.base_from_camera.rotation.to_rotation_matrix()
            * rotation_from_rotation_vector(&Vector3::new(delta[0], delta[1], delta[2]));
        let t =
            self.base_from_camera.translation.vector + Vector3::new(delta[3], delta[4], delta[5]);
        let a = self.plane.nearest_point() + Vector3::new(delta[6], delta[7], delta[8]);
        let d = a.norm();
        let plane = WorkPlane::new(a, d * d)?;
        let [e1, e2] = tangent_basis(&self.beam.direction_ee);
        let u = self.beam.direction_ee.into_inner() + e1 * delta[9] + e2 * delta[10];
        let [i, j] = self.beam.axis.free();
        let mut o = self.beam.origin_ee;
        o[i] += delta[11];
        o[j] += delta[12];
        let beam = Beam::new(u, o, self.beam.axis)?;
        Ok(Self {
            base_from_camera: Isometry3::from_parts(Translation3::from(t), r.into()),
            plane,
            beam,
        })
    }

    /// The spot's pixel for a hand pose (eq. 35's `pi`).
    ///
    /// # Errors
    /// [`LaserError::BeamMissesPlane`] (index 0) if the beam is parallel to the plane, the
    /// plane is behind the beam, or the spot is behind the camera.
    pub fn predict(&self, camera: &Camera, base_from_ee: &Isometry3<f64>) -> Result<Point2<f64>> {
        let spot = self.spot_camera(base_from_ee)?;
        Ok(camera.project(&spot.0)?)
    }

    /// The spot in the camera frame and its distance along the beam.
    ///
    /// # Errors
    /// As [`LaserParams::predict`].
    pub fn spot_camera(&self, base_from_ee: &Isometry3<f64>) -> Result<(Point3<f64>, f64)> {
        let g = Local::new(self, &[0.0; PARAMETER_COUNT])?.spot(base_from_ee)?;
        forwards(g.s)?;
        Ok((Point3::from(g.x), g.s))
    }

    /// The pixel where the beam's *line* meets the plane, as the fit models it (the spot
    /// may lie behind the origin; see `intersect`).
    pub(crate) fn pixel_on_line(
        &self,
        camera: &Camera,
        base_from_ee: &Isometry3<f64>,
    ) -> Result<Point2<f64>> {
        Local::new(self, &[0.0; PARAMETER_COUNT])?.pixel(camera, base_from_ee)
    }

    /// The prediction with its Jacobian at `delta = 0` (see [`LaserParams::retract`]).
    ///
    /// # Errors
    /// As [`LaserParams::predict`].
    pub fn predict_with_jacobian(
        &self,
        camera: &Camera,
        base_from_ee: &Isometry3<f64>,
    ) -> Result<Prediction> {
        let p = Local::new(self, &[0.0; PARAMETER_COUNT])?.predict(camera, base_from_ee)?;
        forwards(p.beam_length)?;
        Ok(p)
    }
}

/// The public predictions model a ray: the spot must lie ahead of the origin.
fn forwards(s: f64) -> Result<()> {
    if s > 0.0 {
        Ok(())
    } else {
        Err(LaserError::BeamMissesPlane {
            index: 0,
            reason: "the plane is behind the beam's origin",
        })
    }
}

/// The paper's error measures of an estimate (Hu & Chang 2012, sec. 4.1): relative
/// Frobenius norms of the `base_from_camera` errors, as fractions (x 100 for percent).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RelativeErrors {
    /// `|R_est - R|_F / |R|_F`.
    pub rotation: f64,
    /// `|T_est - T| / |T|`.
    pub translation: f64,
}

impl RelativeErrors {
    /// The errors of `estimate` against `truth`.
    pub fn of(estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> Self {
        let re = estimate.rotation.to_rotation_matrix().into_inner();
        let rt = truth.rotation.to_rotation_matrix().into_inner();
        let te = estimate.translation.vector;
        let tt = truth.translation.vector;
        Self {
            rotation: (re - rt).norm() / rt.norm(),
            translation: (te - tt).norm() / tt.norm().max(f64::MIN_POSITIVE),
        }
    }
}

/// `s` with `a . (o + s u) = a . a`: where the beam's line meets the plane.
///
/// `s` may be negative. Only the line is identifiable (the origin is wherever it crosses
/// an EE coordinate plane, which need not be near the emitter), so the fit models a
/// line; [`LaserParams::predict`] and [`LaserParams::spot_camera`] model a ray and reject
/// `s <= 0`. A fit that required `s > 0` failed when the start's origin plane lay past
/// the work plane for some poses (the beam nearly parallel to two EE planes).
fn intersect(a: &Vector3<f64>, o: &Vector3<f64>, u: &Vector3<f64>) -> Result<f64> {
    let au = a.dot(u);
    let aa = a.dot(a);
    // A beam within ~1e-9 rad of the plane hits it at a distance of 1e9 plane distances:
    // no camera sees that spot.
    if !(au.abs() > 1e-9 * aa.sqrt() * u.norm()) {
        return Err(LaserError::BeamMissesPlane {
            index: 0,
            reason: "the beam is parallel to the plane",
        });
    }
    Ok((aa - a.dot(o)) / au)
}

/// A right-handed orthonormal pair `(e1, e2)` perpendicular to `u`, a smooth function of
/// `u` away from `-z` (the basis the beam's local parameters use).
pub fn tangent_basis(u: &Unit<Vector3<f64>>) -> [Vector3<f64>; 2] {
    // Pick the helper axis least aligned with u, so the cross product is well scaled.
    let a = u.abs();
    let helper = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let e1 = u.cross(&helper).normalize();
    let e2 = u.cross(&e1);
    [e1, e2]
}

/// The model at `reference` retracted by `delta`, with everything the per-sample
/// Jacobian needs that does not depend on the sample (computed once per evaluation).
pub(crate) struct Local {
    r_ref_t: Matrix3<f64>,
    rt: Matrix3<f64>,
    t: Vector3<f64>,
    a: Vector3<f64>,
    u_ee: Vector3<f64>,
    du_ee: SMatrix<f64, 3, 2>,
    o_ee: Vector3<f64>,
    free: [usize; 2],
    /// `Exp(-w) ... J_r(-w)`: `d (Exp(-w) z) / d w = rot_w [z]x jr`.
    rot_w: Matrix3<f64>,
    jr: Matrix3<f64>,
}

impl Local {
    pub(crate) fn new(reference: &LaserParams, delta: &[f64; PARAMETER_COUNT]) -> Result<Self> {
        let w = Vector3::new(delta[0], delta[1], delta[2]);
        let r_ref = reference.base_from_camera.rotation.to_rotation_matrix();
        let exp_w = rotation_from_rotation_vector(&w);
        let r = r_ref * exp_w;
        let t = reference.base_from_camera.translation.vector
            + Vector3::new(delta[3], delta[4], delta[5]);
        let a = reference.plane.nearest_point() + Vector3::new(delta[6], delta[7], delta[8]);
        if !(a.norm() > 0.0) {
            return Err(LaserError::Degenerate {
                reason: "the plane passes through the camera centre".into(),
            });
        }
        // Beam direction: u = v / |v|, v = u_ref + alpha e1 + beta e2.
        let [e1, e2] = tangent_basis(&reference.beam.direction_ee);
        let v = reference.beam.direction_ee.into_inner() + e1 * delta[9] + e2 * delta[10];
        let vn = v.norm();
        if !(vn > 0.0) || !vn.is_finite() {
            return Err(LaserError::Degenerate {
                reason: "zero beam direction".into(),
            });
        }
        let u_ee = v / vn;
        let du_dv = (Matrix3::identity() - u_ee * u_ee.transpose()) / vn;
        let du_ee = du_dv * SMatrix::<f64, 3, 2>::from_columns(&[e1, e2]);
        let free = reference.beam.axis.free();
        let mut o_ee = reference.beam.origin_ee.coords;
        o_ee[free[0]] += delta[11];
        o_ee[free[1]] += delta[12];
        Ok(Self {
            r_ref_t: r_ref.matrix().transpose(),
            rt: r.matrix().transpose(),
            t,
            a,
            u_ee,
            du_ee,
            o_ee,
            free,
            rot_w: exp_w.matrix().transpose(),
            jr: right_jacobian(&(-w)),
        })
    }

    /// The spot (camera frame) and the beam length for a hand pose, with the beam's
    /// base-frame origin and direction.
    fn spot(&self, pose: &Isometry3<f64>) -> Result<SpotGeometry> {
        let r_m = pose.rotation.to_rotation_matrix();
        let p_base = r_m * self.o_ee + pose.translation.vector;
        let v_base = r_m * self.u_ee;
        let o = self.rt * (p_base - self.t);
        let u = self.rt * v_base;
        let s = intersect(&self.a, &o, &u)?;
        let x = o + u * s;
        if !(x.z > 0.0) {
            return Err(LaserError::BeamMissesPlane {
                index: 0,
                reason: "the spot is behind the camera",
            });
        }
        Ok(SpotGeometry {
            r_m: *r_m.matrix(),
            p_base,
            v_base,
            u,
            s,
            x,
        })
    }

    /// The predicted pixel only.
    pub(crate) fn pixel(&self, camera: &Camera, pose: &Isometry3<f64>) -> Result<Point2<f64>> {
        let g = self.spot(pose)?;
        Ok(camera.project(&Point3::from(g.x))?)
    }

    /// The prediction with its exact Jacobian with respect to `delta`.
    pub(crate) fn predict(&self, camera: &Camera, pose: &Isometry3<f64>) -> Result<Prediction> {
        let SpotGeometry {
            r_m,
            p_base,
            v_base,
            u,
            s,
            x,
        } = self.spot(pose)?;
        let proj = camera.project_with_jacobians(&Point3::from(x))?;
        let a = self.a;
        let au = a.dot(&u);
        let jp = proj.wrt_point;
        // Oblique projection along the beam onto the plane's direction space:
        // dx/do = G = I - u a^T / au, dx/du = s G. Every block below is a 2-row product
        // (d pixel / d x = jp on the left), grouped so that no 3 x 3 product is formed.
        let jo = jp - (jp * u) * (a.transpose() / au);
        // o = Exp(-w) R_ref^T (p - T), u = Exp(-w) R_ref^T v: with z = R_ref^T (X - T) at
        // the spot X = p + s v, jo do/dw + s jo du/dw = jo Exp(-w) [z]x J_r(-w).
        let z = self.r_ref_t * (p_base + v_base * s - self.t);
        let jo_rw = jo * self.rot_w;
        let jo_rt = jo * self.rt;
        // jo R^T R_m: the hand-frame directions of the origin and the beam.
        let jo_rtm = jo_rt * r_m;
        let mut jac = SMatrix::<f64, 2, PARAMETER_COUNT>::zeros();
        jac.fixed_view_mut::<2, 3>(0, 0)
            .copy_from(&(jo_rw * skew(&z) * self.jr));
        jac.fixed_view_mut::<2, 3>(0, 3).copy_from(&(-jo_rt));
        // dx/da = u (2a - x)^T / au.
        jac.fixed_view_mut::<2, 3>(0, 6)
            .copy_from(&((jp * u) * ((a * 2.0 - x).transpose() / au)));
        jac.fixed_view_mut::<2, 2>(0, 9)
            .copy_from(&(jo_rtm * self.du_ee * s));
        jac.fixed_view_mut::<2, 1>(0, 11)
            .copy_from(&jo_rtm.column(self.free[0]));
        jac.fixed_view_mut::<2, 1>(0, 12)
            .copy_from(&jo_rtm.column(self.free[1]));
        Ok(Prediction {
            pixel: proj.pixel,
            spot_camera: Point3::from(x),
            beam_length: s,
            jacobian: jac,
        })
    }
}

struct SpotGeometry {
    r_m: Matrix3<f64>,
    p_base: Vector3<f64>,
    v_base: Vector3<f64>,
    u: Vector3<f64>,
    s: f64,
    x: Vector3<f64>,
}

/// Prediction and exact Jacobian with respect to `delta` at any `delta`.
#[cfg(test)]
pub(crate) fn predict_local(
    camera: &Camera,
    reference: &LaserParams,
    delta: &[f64; PARAMETER_COUNT],
    base_from_ee: &Isometry3<f64>,
) -> Result<Prediction> {
    Local::new(reference, delta)?.predict(camera, base_from_ee)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::Rotation3;
    use spotcal_geometry::camera::{Distortion, Intrinsics};
    use spotcal_geometry::rotation::EulerZyx;

    pub(crate) fn paper_params() -> LaserParams {
        let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
        let base_from_camera =
            Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
        let u = Beam::direction_from_spherical(21.80f64.to_radians(), 53.39f64.to_radians());
        let beam = Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X).unwrap();
        let plane = WorkPlane::new(Vector3::new(0.03, -0.05, 1.0), 550.0).unwrap();
        LaserParams::new(base_from_camera, plane, beam)
    }

    fn camera() -> Camera {
        Camera::new(
            Intrinsics::new(543.0, 543.0, 0.05 * 543.0, 320.0, 240.0).unwrap(),
            Distortion::from_opencv(&[-0.2, 0.05, 0.001, -0.002]).unwrap(),
        )
    }

    /// A hand pose that puts the spot near the camera's optical axis.
    fn pose(p: &LaserParams, tilt: Vector3<f64>) -> Isometry3<f64> {
        let r_m = Rotation3::new(tilt);
        // Beam in base must point along the camera's optical axis roughly: pick the EE
        // position so the spot lands 500 mm along the beam from a point in front.
        let v = r_m * p.beam.direction_ee.into_inner();
        let target = p.base_from_camera * Point3::new(20.0, -10.0, p.plane.distance);
        let origin = target - v * 300.0;
        let t = origin.coords - r_m * p.beam.origin_ee.coords;
        Isometry3::from_parts(Translation3::from(t), r_m.into())
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let p = paper_params();
        // The laser must point at the plane: orient the EE so the beam goes along the
        // camera's optical axis (base frame), then tilt.
        let cam_z = p.base_from_camera.rotation * Vector3::z();
        let rot = Rotation3::rotation_between(&p.beam.direction_ee.into_inner(), &cam_z).unwrap();
        let cam = camera();
        for tilt in [Vector3::zeros(), Vector3::new(0.1, -0.05, 0.2)] {
            let r_m = Rotation3::new(tilt) * rot;
            let pose = pose(&p, r_m.scaled_axis());
            let delta0 = [
                0.01, -0.02, 0.015, 1.0, -2.0, 0.5, 3.0, -2.0, 1.0, 0.01, -0.02, 1.0, -0.5,
            ];
            for delta in [[0.0; PARAMETER_COUNT], delta0] {
                let pr = predict_local(&cam, &p, &delta, &pose).unwrap();
                for k in 0..PARAMETER_COUNT {
                    let h = 1e-4;
                    let mut dp = delta;
                    dp[k] += h;
                    let mut dm = delta;
                    dm[k] -= h;
                    let up = predict_local(&cam, &p, &dp, &pose).unwrap().pixel;
                    let um = predict_local(&cam, &p, &dm, &pose).unwrap().pixel;
                    let fd = (up - um) / (2.0 * h);
                    let an = pr.jacobian.column(k);
                    let err = (fd - an).norm();

                    assert!(err < 1e-5 * (1.0 + fd.norm()), "param {k}: fd {fd} an {an}");
                }
                // retract agrees with the local prediction.
                let q = p.retract(&delta).unwrap();
                let direct = q.predict(&cam, &pose).unwrap();
                assert!((direct - pr.pixel).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn beam_origin_moves_to_its_plane() {
        let b = Beam::new(
            Vector3::new(1.0, 0.2, 0.3),
            Point3::new(5.0, 1.0, 2.0),
            OriginAxis::X,
        )
        .unwrap();
        assert_eq!(b.origin_ee.x, 0.0);
        // The point (5, 1, 2) is still on the beam.
        let d = Point3::new(5.0, 1.0, 2.0) - b.origin_ee;
        assert!(d.cross(&b.direction_ee).norm() < 1e-12);
        assert!(Beam::new(Vector3::new(0.0, 1.0, 0.0), Point3::origin(), OriginAxis::X).is_err());
        assert_eq!(
            OriginAxis::steepest(&Vector3::new(0.1, -0.9, 0.3)),
            OriginAxis::Y
        );
        let [th, ph] = b.spherical();
        let u = Beam::direction_from_spherical(th, ph);
        assert!((u - b.direction_ee.into_inner()).norm() < 1e-12);
    }

    #[test]
    fn misses_are_errors() {
        let p = paper_params();
        let cam = camera();
        // A beam pointing away from the plane.
        let cam_z = p.base_from_camera.rotation * Vector3::z();
        let rot =
            Rotation3::rotation_between(&p.beam.direction_ee.into_inner(), &(-cam_z)).unwrap();
        let pose = Isometry3::from_parts(Translation3::new(500.0, 150.0, 300.0), rot.into());
        assert!(matches!(
            p.predict(&cam, &pose),
            Err(LaserError::BeamMissesPlane { .. })
        ));
    }
}
