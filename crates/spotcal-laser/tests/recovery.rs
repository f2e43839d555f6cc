#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Noise-free recovery of all 13 parameters by the closed form and the refinement.

mod common;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_laser::design::validate_design;
use spotcal_laser::{
    CalibrationConfig, OutlierRule, PosePlan, calibrate, closed_form::closed_form, plan_poses,
};

#[test]
fn noise_free_recovery_paper_protocol() {
    for seed in 0..20u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cam = common::camera(seed % 2 == 1);
        let truth = common::paper_params(&mut rng);
        let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
        let s = common::samples(&cam, &truth, &poses);
        let design = validate_design(&s).unwrap();
        let cf = closed_form(&cam, &s, &design).unwrap();
        let e_cf = common::max_error(&cf.params, &truth);
        let cal = calibrate(
            &cam,
            &s,
            &CalibrationConfig::default().outliers(OutlierRule::None),
        )
        .unwrap();
        let e = common::max_error(&cal.params, &truth);
        eprintln!(
            "seed {seed}: closed form {e_cf:.2e} refined {e:.2e} start {:?}",
            cal.start
        );
        assert!(e_cf < 1e-9, "closed form error {e_cf}");
        assert!(e < 1e-9, "refined error {e}");
    }
}

/// Insufficient designs are errors that say what to add, never numbers.
#[test]
fn bad_designs_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cam = common::camera(false);
    let truth = common::paper_params(&mut rng);
    let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
    let s = common::samples(&cam, &truth, &poses);
    let cfg = CalibrationConfig::default();
    assert!(matches!(
        calibrate(&cam, &s[..20], &cfg),
        Err(spotcal_laser::LaserError::NotEnoughOrientations { needed: 3, got: 2 })
    ));
    // One orientation cannot determine the camera rotation about the beam.
    let one = spotcal_laser::plan_precision(&cam, &truth, &poses[..10], 0.5);
    assert!(
        matches!(one, Err(spotcal_laser::LaserError::Degenerate { .. })),
        "{one:?}"
    );
    // The full design is fine, and its bound scales with the noise.
    let a = spotcal_laser::plan_precision(&cam, &truth, &poses, 0.5).unwrap();
    let b = spotcal_laser::plan_precision(&cam, &truth, &poses, 1.0).unwrap();
    for (x, y) in a
        .std
        .base_from_camera_translation
        .iter()
        .zip(b.std.base_from_camera_translation)
    {
        assert!((2.0 * x - y).abs() < 1e-9 * y);
    }
    // A NaN pixel is reported with its index.
    let mut bad = s.clone();
    bad[13].pixel.y = f64::NAN;
    assert!(matches!(
        calibrate(&cam, &bad, &cfg),
        Err(spotcal_laser::LaserError::NonFinite { index: 13, .. })
    ));
}
