//! Shared test scene: the paper's simulation parameters (Hu & Chang 2012, sec. 4.1).
#![allow(dead_code)]

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Vector2, Vector3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::rotation::EulerZyx;
use spotcal_laser::{Beam, LaserParams, OriginAxis, PosePlan, Sample, WorkPlane, plan_poses};

pub fn camera(distorted: bool) -> Camera {
    let d = if distorted {
        Distortion::from_opencv(&[-0.25, 0.08, 0.001, -0.0015]).unwrap()
    } else {
        Distortion::none()
    };
    Camera::new(
        Intrinsics::new(543.0, 543.0, 0.05 * 543.0, 320.0, 240.0).unwrap(),
        d,
    )
    .with_image_size(640, 480)
}

/// The paper's true parameters with a plane tilted by random angles in [-5, 5] deg about
/// x then y, about 550 mm in front of the camera.
pub fn paper_params(rng: &mut ChaCha8Rng) -> LaserParams {
    let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
    let base_from_camera = Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
    let u = Beam::direction_from_spherical(21.80f64.to_radians(), 53.39f64.to_radians());
    let beam = Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X).unwrap();
    let ax: f64 = rng.random_range(-5.0f64..5.0).to_radians();
    let ay: f64 = rng.random_range(-5.0f64..5.0).to_radians();
    let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), ay)
        * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), ax);
    let plane = WorkPlane::new(rot * Vector3::z(), 550.0).unwrap();
    LaserParams::new(base_from_camera, plane, beam)
}

pub fn samples(camera: &Camera, p: &LaserParams, poses: &[Isometry3<f64>]) -> Vec<Sample> {
    poses
        .iter()
        .map(|q| Sample::new(*q, p.predict(camera, q).unwrap()))
        .collect()
}

/// Largest relative error over the 13 parameters (rotation in rad, lengths relative to
/// their true norm, or to 1 mm when that is smaller).
pub fn max_error(est: &LaserParams, truth: &LaserParams) -> f64 {
    let r = est
        .base_from_camera
        .rotation
        .angle_to(&truth.base_from_camera.rotation);
    let t = (est.base_from_camera.translation.vector - truth.base_from_camera.translation.vector)
        .norm()
        / truth.base_from_camera.translation.vector.norm().max(1.0);
    let a = (est.plane.nearest_point() - truth.plane.nearest_point()).norm() / truth.plane.distance;
    let u = (est.beam.direction_ee.into_inner() - truth.beam.direction_ee.into_inner()).norm();
    // Relative to the offset, or to 1 mm for an origin on the flange.
    let o = (est.beam.origin_ee - truth.beam.origin_ee).norm()
        / truth.beam.origin_ee.coords.norm().max(1.0);
    r.max(t).max(a).max(u).max(o)
}

/// A valid setup by construction: any camera pose, a plane 400-900 mm in front tilted up
/// to 25 degrees, any beam direction, a beam origin within 100 mm of the flange.
pub fn setup() -> impl Strategy<Value = (LaserParams, u64, bool)> {
    (
        prop::array::uniform3(-3.1f64..3.1),
        prop::array::uniform3(-800.0f64..800.0),
        (0.0f64..25.0, -180.0f64..180.0, 400.0f64..900.0),
        (-3.1f64..3.1, 0.05f64..3.09),
        prop::array::uniform3(-100.0f64..100.0),
        any::<u64>(),
        any::<bool>(),
    )
        .prop_map(|(rv, t, (tilt, az, d), (th, ph), o, seed, distorted)| {
            let r = Rotation3::new(Vector3::from(rv));
            let base_from_camera =
                Isometry3::from_parts(Translation3::from(Vector3::from(t)), r.into());
            let (tilt, az) = (tilt.to_radians(), az.to_radians());
            let n = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
            let plane = WorkPlane::new(n, d).unwrap();
            let u = Beam::direction_from_spherical(th, ph);
            let beam =
                Beam::new(u, Point3::from(Vector3::from(o)), OriginAxis::steepest(&u)).unwrap();
            (
                LaserParams::new(base_from_camera, plane, beam),
                seed,
                distorted,
            )
        })
}

pub fn setup_data(
    p: &LaserParams,
    seed: u64,
    distorted: bool,
) -> (spotcal_geometry::camera::Camera, Vec<Sample>) {
    let cam = camera(distorted);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poses = plan_poses(&cam, p, &PosePlan::default(), &mut rng).unwrap();
    let s = samples(&cam, p, &poses);
    (cam, s)
}

/// A fixed, deterministic perturbation of every spot (up to 0.35 px), so that a fit has a
/// non-zero residual without a random stream.
pub fn perturbed(samples: &[Sample]) -> Vec<Sample> {
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let d = Vector2::new(
                ((i * 7919) % 13) as f64 * 0.05 - 0.3,
                ((i * 104729) % 11) as f64 * 0.05 - 0.25,
            );
            Sample::new(s.base_from_ee, s.pixel + d)
        })
        .collect()
}
