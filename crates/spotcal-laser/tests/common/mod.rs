//! Shared test scene: the paper's simulation parameters (Hu & Chang 2012, sec. 4.1).
#![allow(dead_code)]

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::rotation::EulerZyx;
use spotcal_laser::{Beam, LaserParams, OriginAxis, Sample, WorkPlane};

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
/// their true norm).
pub fn max_error(est: &LaserParams, truth: &LaserParams) -> f64 {
    let r = est
        .base_from_camera
        .rotation
        .angle_to(&truth.base_from_camera.rotation);
    let t = (est.base_from_camera.translation.vector - truth.base_from_camera.translation.vector)
        .norm()
        / truth.base_from_camera.translation.vector.norm();
    let a = (est.plane.nearest_point() - truth.plane.nearest_point()).norm() / truth.plane.distance;
    let u = (est.beam.direction_ee.into_inner() - truth.beam.direction_ee.into_inner()).norm();
    let o = (est.beam.origin_ee - truth.beam.origin_ee).norm() / truth.beam.origin_ee.coords.norm();
    r.max(t).max(a).max(u).max(o)
}
