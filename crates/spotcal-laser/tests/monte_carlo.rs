#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Seeded Monte Carlo on the paper's protocol: the refined estimate against the
//! Cramér-Rao bound, and the reported standard deviations against the spread.

mod common;

use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_laser::precision::reported_values;
use spotcal_laser::{
    CalibrationConfig, OutlierRule, PosePlan, Sample, calibrate, plan_poses, plan_precision,
};

fn wrap(a: f64) -> f64 {
    a - std::f64::consts::TAU * (a / std::f64::consts::TAU).round()
}

struct Stats {
    rms_over_crb: Vec<f64>,
    std_over_spread: Vec<f64>,
}

fn run(sigma: f64, trials: usize, seed: u64, rule: OutlierRule) -> Stats {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cam = common::camera(false);
    let truth = common::paper_params(&mut rng);
    let poses = plan_poses(&cam, &truth, &PosePlan::default(), &mut rng).unwrap();
    let clean = common::samples(&cam, &truth, &poses);
    let crb = plan_precision(&cam, &truth, &poses, sigma).unwrap();
    let crb_std = spotcal_laser::precision::std_from_reported(
        &spotcal_laser::precision::reported_covariance(&truth, &crb.covariance).unwrap(),
    );
    let flat = |s: &spotcal_laser::ParameterStd| -> Vec<f64> {
        let mut v = s.base_from_camera_rotation_rad.to_vec();
        v.extend(s.base_from_camera_translation);
        v.extend(s.direction_ee_rad);
        v.extend(s.origin_ee);
        v.extend(s.plane);
        v
    };
    let crb_v = flat(&crb_std);
    let tv = reported_values(&truth);
    let normal = Normal::new(0.0, sigma).unwrap();
    let mut sq = [0.0; 13];
    let mut mean_std = [0.0; 13];
    for _ in 0..trials {
        let noisy: Vec<Sample> = clean
            .iter()
            .map(|s| {
                let p = Point2::new(
                    s.pixel.x + normal.sample(&mut rng),
                    s.pixel.y + normal.sample(&mut rng),
                );
                Sample::new(s.base_from_ee, p)
            })
            .collect();
        let cal = calibrate(&cam, &noisy, &CalibrationConfig::default().outliers(rule)).unwrap();
        let ev = reported_values(&cal.params);
        for i in 0..13 {
            let d = if i < 3 || i == 6 {
                wrap(ev[i] - tv[i])
            } else {
                ev[i] - tv[i]
            };
            sq[i] += d * d;
        }
        for (i, s) in flat(&cal.std).iter().enumerate() {
            mean_std[i] += s / trials as f64;
        }
    }
    let rms: Vec<f64> = sq.iter().map(|s| (s / trials as f64).sqrt()).collect();
    Stats {
        rms_over_crb: rms.iter().zip(&crb_v).map(|(a, b)| a / b).collect(),
        std_over_spread: mean_std.iter().zip(&rms).map(|(a, b)| a / b).collect(),
    }
}

#[test]
fn refined_estimate_is_at_the_cramer_rao_bound() {
    for (sigma, seed) in [(0.5, 11u64), (1.0, 12)] {
        let s = run(sigma, 200, seed, OutlierRule::None);
        eprintln!(
            "sigma {sigma}: rms/crb {:?}",
            s.rms_over_crb
                .iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
        );
        eprintln!(
            "sigma {sigma}: std/spread {:?}",
            s.std_over_spread
                .iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
        );
        // 200 trials: the sampling spread of an RMS ratio is ~5 %, so +-15 % is ~3
        // standard errors; a biased or inefficient estimator (or a wrong Jacobian in the
        // covariance) breaks it.
        for (i, r) in s.rms_over_crb.iter().enumerate() {
            assert!(
                *r > 0.85 && *r < 1.15,
                "sigma {sigma} param {i}: rms/crb {r}"
            );
        }
        for (i, r) in s.std_over_spread.iter().enumerate() {
            assert!(
                *r > 0.85 && *r < 1.15,
                "sigma {sigma} param {i}: std/spread {r}"
            );
        }
    }
}
