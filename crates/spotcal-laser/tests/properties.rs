#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Property tests: exact recovery on noise-free data for random setups, and invariance
//! of the estimate to the choice of robot base frame.

mod common;

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_laser::closed_form::closed_form;
use spotcal_laser::design::validate_design;
use spotcal_laser::{
    Beam, CalibrationConfig, LaserParams, OriginAxis, OutlierRule, PosePlan, Sample, WorkPlane,
    calibrate, plan_poses,
};

/// A valid setup by construction: any camera pose, a plane 400-900 mm in front tilted up
/// to 25 degrees, any beam direction, a beam origin within 100 mm of the flange.
fn setup() -> impl Strategy<Value = (LaserParams, u64, bool)> {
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

fn data(
    p: &LaserParams,
    seed: u64,
    distorted: bool,
) -> (spotcal_geometry::camera::Camera, Vec<Sample>) {
    let cam = common::camera(distorted);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poses = plan_poses(&cam, p, &PosePlan::default(), &mut rng).unwrap();
    let s = common::samples(&cam, p, &poses);
    (cam, s)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn noise_free_recovery((truth, seed, distorted) in setup()) {
        let (cam, s) = data(&truth, seed, distorted);
        let design = validate_design(&s).unwrap();
        let cf = closed_form(&cam, &s, &design).unwrap();
        let e_cf = common::max_error(&cf.params, &truth);
        prop_assert!(e_cf < 1e-9, "closed form error {e_cf:e}");
        let cal = calibrate(&cam, &s, &CalibrationConfig::default().outliers(OutlierRule::None)).unwrap();
        let e = common::max_error(&cal.params, &truth);
        prop_assert!(e < 1e-9, "refined error {e:e}");
        prop_assert!(cal.rms_px < 1e-7);
    }

    /// Moving the robot base (every pose and the camera by one rigid motion) moves the
    /// estimate with it and changes nothing else.
    #[test]
    fn base_frame_invariance((truth, seed, _d) in setup(), rv in prop::array::uniform3(-3.0f64..3.0), t in prop::array::uniform3(-500.0f64..500.0)) {
        let (cam, s) = data(&truth, seed, false);
        let noisy: Vec<Sample> = s.iter().enumerate().map(|(i, x)| {
            let mut x = *x;
            x.pixel.x += ((i * 7919) % 13) as f64 * 0.05 - 0.3;
            x.pixel.y += ((i * 104729) % 11) as f64 * 0.05 - 0.25;
            x
        }).collect();
        let g = Isometry3::from_parts(Translation3::from(Vector3::from(t)), Rotation3::new(Vector3::from(rv)).into());
        let moved: Vec<Sample> = noisy.iter().map(|x| Sample::new(g * x.base_from_ee, x.pixel)).collect();
        let cfg = CalibrationConfig::default().outliers(OutlierRule::None);
        let a = calibrate(&cam, &noisy, &cfg).unwrap();
        let b = calibrate(&cam, &moved, &cfg).unwrap();
        let expect = g * a.params.base_from_camera;
        let dr = expect.rotation.angle_to(&b.params.base_from_camera.rotation);
        let dt = (expect.translation.vector - b.params.base_from_camera.translation.vector).norm();
        // Both fits stop at a relative cost change of 1e-10: ~1e-4 standard deviations.
        prop_assert!(dr < 1e-5 && dt < 1e-2, "rotation {dr:e} translation {dt:e}");
        prop_assert!((a.rms_px - b.rms_px).abs() < 1e-6 * (1.0 + a.rms_px));
        prop_assert!((a.params.beam.origin_ee - b.params.beam.origin_ee).norm() < 1e-2);
    }
}
