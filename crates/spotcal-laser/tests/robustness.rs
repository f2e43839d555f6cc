#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Convergence from the initialisation and robustness to gross outliers, seeded.

mod common;

use nalgebra::{Point2, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_laser::{
    CalibrationConfig, OutlierRule, PosePlan, RelativeErrors, Sample, calibrate, plan_poses, refine,
};

fn noisy(clean: &[Sample], sigma: f64, rng: &mut ChaCha8Rng) -> Vec<Sample> {
    let normal = Normal::new(0.0, sigma).unwrap();
    clean
        .iter()
        .map(|s| {
            let p = Point2::new(
                s.pixel.x + normal.sample(rng),
                s.pixel.y + normal.sample(rng),
            );
            Sample::new(s.base_from_ee, p)
        })
        .collect()
}

/// The initialisation is good enough in every seeded trial: the refinement started from
/// it reaches the minimum that a refinement started from the truth reaches.
#[test]
fn initialisation_reaches_the_global_minimum() {
    let cam = common::camera(false);
    let ls = CalibrationConfig::default().outliers(OutlierRule::None);
    let mut cf_ok = 0;
    let trials = 1000;
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(10_000 + trial);
        let sigma = if trial % 2 == 0 { 0.5 } else { 1.0 };
        let truth = common::paper_params(&mut rng);
        let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
        let s = noisy(&common::samples(&cam, &truth, &poses), sigma, &mut rng);
        let cal = calibrate(&cam, &s, &ls).unwrap();
        let reference = refine(&cam, &s, &truth, &ls).unwrap();
        let ss = |c: &spotcal_laser::LaserCalibration| c.rms_px;
        let d = common::max_error(&cal.params, &reference.params);
        assert!(
            (ss(&cal) - ss(&reference)).abs() <= 1e-8 * ss(&reference) && d < 1e-4,
            "trial {trial}: rms {} vs {} from the truth, parameter difference {d:e}, start {:?}",
            ss(&cal),
            ss(&reference),
            cal.start
        );
        // How often the paper's closed form alone would have been enough.
        if let Ok(cf) = &cal.closed_form
            && let Ok(r) = refine(&cam, &s, &cf.params, &ls)
            && (r.rms_px - reference.rms_px).abs() <= 1e-8 * reference.rms_px
        {
            cf_ok += 1;
        }
    }
    eprintln!(
        "refined from the paper's closed form alone: {cf_ok} of {trials} reach the global minimum"
    );
}

/// 10 % of the samples replaced by gross outliers 20-50 px off: the robust estimate stays
/// within 1.5x of the clean-data error; the paper's keep-the-best rule for comparison.
#[test]
fn robust_to_gross_outliers() {
    let cam = common::camera(false);
    let trials = 60;
    let mut clean_sq = [0.0; 2];
    let mut robust_sq = [0.0; 2];
    let mut keep_sq = [0.0; 2];
    let mut caught = 0;
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(20_000 + trial);
        let truth = common::paper_params(&mut rng);
        let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
        let clean = noisy(&common::samples(&cam, &truth, &poses), 0.5, &mut rng);
        let mut bad = clean.clone();
        let mut idx: Vec<usize> = (0..bad.len()).collect();
        for k in 0..bad.len() / 10 {
            let j = rng.random_range(k..idx.len());
            idx.swap(k, j);
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let r: f64 = rng.random_range(20.0..50.0);
            bad[idx[k]].pixel += Vector2::new(a.cos(), a.sin()) * r;
        }
        let mut out: Vec<usize> = idx[..bad.len() / 10].to_vec();
        out.sort_unstable();
        let e = |c: &spotcal_laser::LaserCalibration| {
            RelativeErrors::of(&c.params.base_from_camera, &truth.base_from_camera)
        };
        let c0 = calibrate(
            &cam,
            &clean,
            &CalibrationConfig::default().outliers(OutlierRule::None),
        )
        .unwrap();
        let c1 = calibrate(&cam, &bad, &CalibrationConfig::default()).unwrap();
        let c2 = calibrate(
            &cam,
            &bad,
            &CalibrationConfig::default().outliers(OutlierRule::KeepBest { count: 40 }),
        )
        .unwrap();
        if c1.outliers == out {
            caught += 1;
        }
        for (acc, c) in [
            (&mut clean_sq, &c0),
            (&mut robust_sq, &c1),
            (&mut keep_sq, &c2),
        ] {
            let r = e(c);
            acc[0] += r.rotation * r.rotation;
            acc[1] += r.translation * r.translation;
        }
    }
    let rms = |a: [f64; 2]| [(a[0] / trials as f64).sqrt(), (a[1] / trials as f64).sqrt()];
    let (c, r, k) = (rms(clean_sq), rms(robust_sq), rms(keep_sq));
    eprintln!(
        "clean {c:?} robust {r:?} keep-best-40 {k:?}; outlier set found exactly in {caught}/{trials}"
    );
    assert!(
        r[0] <= 1.5 * c[0] && r[1] <= 1.5 * c[1],
        "robust {r:?} vs clean {c:?}"
    );
    assert!(caught >= trials * 9 / 10);
}

/// The property test's case that failed with "the refinement failed from every starting
/// point": the closed form is poor (827 px median residual) and the two best plane-first
/// starts put a few spots behind their beam origins, which stopped Levenberg-Marquardt at
/// its first evaluation. Fixed twice over, each fix alone passing this test: the fit
/// models the beam as a line (`model::intersect`), and each run refines on the spots its
/// start predicts.
#[test]
fn starts_that_miss_some_spots_still_refine() {
    use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
    use spotcal_laser::{Beam, LaserParams, OriginAxis, WorkPlane};
    let q = UnitQuaternion::from_quaternion(Quaternion::new(
        -0.07562744042986695,
        0.6026694336322104,
        0.7943991717137283,
        0.0,
    ));
    let plane = WorkPlane::new(
        Vector3::new(-0.180403183508571, 0.2896262989242014, 0.939984733041682),
        871.1256727562393,
    )
    .unwrap();
    let beam = Beam::new(
        Vector3::new(0.92772081117467, 0.0, -0.3732748270556325),
        Point3::origin(),
        OriginAxis::X,
    )
    .unwrap();
    let truth = LaserParams::new(
        Isometry3::from_parts(Translation3::identity(), q),
        plane,
        beam,
    );
    let cam = common::camera(false);
    let mut rng = ChaCha8Rng::seed_from_u64(16614419133497261488);
    let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
    let samples = common::perturbed(&common::samples(&cam, &truth, &poses));
    let ls = CalibrationConfig::default().outliers(OutlierRule::None);
    let cal = calibrate(&cam, &samples, &ls).unwrap();
    let from_truth = refine(&cam, &samples, &truth, &ls).unwrap();
    assert!((cal.rms_px - from_truth.rms_px).abs() < 1e-9 * from_truth.rms_px);
    assert!(cal.rms_px < 0.3, "{}", cal.rms_px);
    let robust = calibrate(&cam, &samples, &CalibrationConfig::default()).unwrap();
    assert!((robust.rms_px - from_truth.rms_px).abs() < 1e-9 * from_truth.rms_px);
}
