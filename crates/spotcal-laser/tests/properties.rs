#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Property tests: exact recovery on noise-free data for random setups, and invariance
//! of the estimate to the choice of robot base frame.

mod common;

use nalgebra::{Isometry3, Rotation3, Translation3, Vector3};
use proptest::prelude::*;
use spotcal_laser::closed_form::closed_form;
use spotcal_laser::design::validate_design;
use spotcal_laser::{Beam, CalibrationConfig, LaserParams, OutlierRule, Sample, calibrate, refine};

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn noise_free_recovery((truth, seed, distorted) in common::setup()) {
        let (cam, s) = common::setup_data(&truth, seed, distorted);
        let design = validate_design(&s).unwrap();
        let cf = closed_form(&cam, &s, &design).unwrap();
        let e_cf = common::max_error(&cf.params, &truth);
        // Exact up to the conditioning of its DLT and line fits: over 20 000 setups of
        // this strategy the worst was 9.8e-9 (15 above 1e-9); a wrong step gives 1e-3.
        prop_assert!(e_cf < 1e-7, "closed form error {e_cf:e}");
        let cal = calibrate(&cam, &s, &CalibrationConfig::default().outliers(OutlierRule::None)).unwrap();
        let e = common::max_error(&cal.params, &truth);
        prop_assert!(e < 1e-9, "refined error {e:e}");
        prop_assert!(cal.rms_px < 1e-7);
    }

    /// Moving the robot base (every pose and the camera by one rigid motion) moves the
    /// minimum with it and changes nothing else: the refinement of the moved data from the
    /// moved estimate stays there. (The search itself is not exactly invariant, since
    /// Levenberg-Marquardt scales its damping in base coordinates: in 4 of 20 000 stress
    /// setups the two searches ended in different minima, one of them local;
    /// `tests/stress.rs`.)
    #[test]
    fn base_frame_invariance((truth, seed, _d) in common::setup(), rv in prop::array::uniform3(-3.0f64..3.0), t in prop::array::uniform3(-500.0f64..500.0)) {
        let (cam, s) = common::setup_data(&truth, seed, false);
        let noisy = common::perturbed(&s);
        let g = Isometry3::from_parts(Translation3::from(Vector3::from(t)), Rotation3::new(Vector3::from(rv)).into());
        let moved: Vec<Sample> = noisy.iter().map(|x| Sample::new(g * x.base_from_ee, x.pixel)).collect();
        let cfg = CalibrationConfig::default().outliers(OutlierRule::None);
        let a = calibrate(&cam, &noisy, &cfg).unwrap();
        let start = LaserParams::new(g * a.params.base_from_camera, a.params.plane, a.params.beam);
        let b = refine(&cam, &moved, &start, &cfg).unwrap();
        let expect = g * a.params.base_from_camera;
        let dr = expect.rotation.angle_to(&b.params.base_from_camera.rotation);
        let dt = (expect.translation.vector - b.params.base_from_camera.translation.vector).norm();
        // Both fits stop at a relative cost change of 1e-10: ~1e-4 standard deviations.
        prop_assert!(dr < 1e-5 && dt < 1e-2, "rotation {dr:e} translation {dt:e}");
        prop_assert!((a.rms_px - b.rms_px).abs() < 1e-6 * (1.0 + a.rms_px));
        // The same beam line: b's origin moved to a's EE plane (both report the plane
        // the beam crosses most steeply, which a near tie could make differ).
        let axis = a.params.beam.axis;
        let ob = Beam::new(b.params.beam.direction_ee.into_inner(), b.params.beam.origin_ee, axis)
            .unwrap()
            .origin_ee;
        prop_assert!((a.params.beam.origin_ee - ob).norm() < 1e-2, "origin {:e}",
            (a.params.beam.origin_ee - ob).norm());
    }
}
