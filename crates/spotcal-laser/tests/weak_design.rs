#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Issue 16: a design with one weak orientation (its translations coplanar) is calibrated
//! from the others' closed form, the weak one kept in the refinement and named in a
//! warning; it is refused only when too few orientations are left to start from.

mod common;

use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_laser::precision::reported_values;
use spotcal_laser::{
    CalibrationConfig, LaserError, OutlierRule, ParameterStd, PosePlan, Sample, calibrate,
    plan_poses, plan_precision,
};

/// Put the translations of poses `range` (one orientation) on their best-fitting plane.
fn flatten(poses: &mut [Isometry3<f64>], range: std::ops::Range<usize>) {
    let t: Vec<Vector3<f64>> = poses[range.clone()]
        .iter()
        .map(|p| p.translation.vector)
        .collect();
    let mean = t.iter().fold(Vector3::zeros(), |a, b| a + b) / t.len() as f64;
    let mut s = Matrix3::zeros();
    for x in &t {
        s += (x - mean) * (x - mean).transpose();
    }
    let eig = s.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let n = eig.eigenvectors.column(k).into_owned();
    for p in &mut poses[range] {
        let v = p.translation.vector;
        p.translation = Translation3::from(v - n * (v - mean).dot(&n));
    }
}

fn std_array(s: &ParameterStd) -> Vec<f64> {
    let mut v = Vec::with_capacity(13);
    v.extend(s.base_from_camera_rotation_rad);
    v.extend(s.base_from_camera_translation);
    v.extend(s.direction_ee_rad);
    v.extend(s.origin_ee);
    v.extend(s.plane);
    v
}

#[test]
fn one_coplanar_orientation_is_a_warning_not_a_refusal() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let cam = common::camera(false);
    let truth = common::paper_params(&mut rng);
    let mut poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
    // Orientation 2 (samples 20-29): its translations on one plane.
    flatten(&mut poses, 20..30);
    let s = common::samples(&cam, &truth, &poses);
    let ls = CalibrationConfig::default().outliers(OutlierRule::None);
    let cal = calibrate(&cam, &s, &ls).unwrap();
    eprintln!("warnings: {:?}", cal.warnings);
    assert_eq!(cal.warnings.len(), 1);
    assert!(cal.warnings[0].starts_with("orientation 2: the translations are (nearly) coplanar"));
    // Noise-free: exact.
    let e = common::max_error(&cal.params, &truth);
    assert!(e < 1e-9, "noise-free error {e}");
    // 0.5 px of noise: the errors against the design's Cramer-Rao bound (40 trials).
    let bound = std_array(&plan_precision(&cam, &truth, &poses, 0.5).unwrap().std);
    let t = reported_values(&truth);
    let normal = Normal::new(0.0, 0.5).unwrap();
    let trials = 40;
    let mut ss = [0.0; 13];
    let mut reported = [0.0; 13];
    for _ in 0..trials {
        let noisy: Vec<Sample> = s
            .iter()
            .map(|x| {
                let mut p = x.pixel;
                p.x += normal.sample(&mut rng);
                p.y += normal.sample(&mut rng);
                Sample::new(x.base_from_ee, p)
            })
            .collect();
        let c = calibrate(&cam, &noisy, &ls).unwrap();
        assert_eq!(c.warnings.len(), 1);
        let v = reported_values(&c.params);
        for i in 0..13 {
            let mut d = v[i] - t[i];
            if i < 3 || i == 6 || i == 7 {
                // Angles: the nearest turn.
                d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
            }
            ss[i] += d * d;
        }
        for (r, s) in reported.iter_mut().zip(std_array(&c.std)) {
            *r += s / trials as f64;
        }
    }
    let ratios: Vec<f64> = (0..13)
        .map(|i| (ss[i] / trials as f64).sqrt() / bound[i])
        .collect();
    let pooled = (ratios.iter().map(|r| r * r).sum::<f64>() / 13.0).sqrt();
    let honest: Vec<f64> = (0..13)
        .map(|i| reported[i] / (ss[i] / trials as f64).sqrt())
        .collect();
    eprintln!(
        "error / bound per parameter {ratios:.2?}, pooled {pooled:.2}; reported sigma / spread {honest:.2?}"
    );
    assert!(pooled <= 1.2, "pooled {pooled}");
    assert!(ratios.iter().all(|r| *r <= 1.5), "{ratios:?}");
}

#[test]
fn too_few_strong_orientations_are_refused_with_the_reason() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let cam = common::camera(false);
    let truth = common::paper_params(&mut rng);
    let plan = PosePlan::default().orientations(3);
    let mut poses = plan_poses(&cam, &truth, &plan, &mut rng).unwrap();
    flatten(&mut poses, 10..20);
    let s = common::samples(&cam, &truth, &poses);
    match calibrate(&cam, &s, &CalibrationConfig::default()) {
        Err(LaserError::Degenerate { reason }) => {
            eprintln!("{reason}");
            assert!(reason.contains("2 of 3 orientations can start the calibration"));
            assert!(reason.contains("orientation 1: the translations are (nearly) coplanar"));
        }
        other => panic!("{other:?}"),
    }
}
