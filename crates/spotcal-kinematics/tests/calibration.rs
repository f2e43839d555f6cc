#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
//! Kinematic calibration: exact recovery, identifiability, noise, bad input.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_kinematics::calibration::{
    CalibrationConfig, Criterion, Measurement, Method, calibrate, identify, select_poses,
};
use spotcal_kinematics::{Geometry, KinematicsError, PlanarPose, direct_nearest, inverse, nominal};
use spotcal_testkit::pdtpm::perturbed_truth as truth;

fn poses(rng: &mut ChaCha8Rng, n: usize, vary_phi: bool) -> Vec<PlanarPose> {
    (0..n)
        .map(|_| {
            let phi = if vary_phi {
                rng.random_range(-0.35..0.35)
            } else {
                0.0
            };
            PlanarPose::new(
                rng.random_range(-60.0..60.0),
                rng.random_range(640.0..760.0),
                phi,
            )
            .unwrap()
        })
        .collect()
}

fn dk_error(g: &Geometry, truth: &Geometry, held: &[PlanarPose]) -> (f64, f64) {
    let mut worst: (f64, f64) = (0.0, 0.0);
    for p in held {
        let m = inverse(truth, p).unwrap().readings;
        let e = direct_nearest(g, &m, p).unwrap().unwrap();
        worst.0 = worst.0.max((e.a - p.a).hypot(e.b - p.b));
        worst.1 = worst
            .1
            .max(spotcal_geometry::planar_pose::wrap(e.phi - p.phi).abs());
    }
    worst
}

#[test]
fn noise_free_calibration_recovers_the_true_predictions() {
    for seed in 0..6u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t = truth(&mut rng);
        let train = poses(&mut rng, 30, true);
        let held = poses(&mut rng, 20, true);
        let data: Vec<Measurement> = train
            .iter()
            .map(|p| Measurement::new(inverse(&t, p).unwrap().readings, *p))
            .collect();
        for method in [Method::InverseKinematic, Method::Implicit] {
            let cal = calibrate(
                &nominal(),
                &data,
                &CalibrationConfig::default().method(method),
            )
            .unwrap();
            assert_eq!(
                cal.identifiability.rank, 18,
                "{:?}",
                cal.identifiability.lost
            );
            assert_eq!(cal.identifiability.selected.len(), 18);
            assert_eq!(cal.identifiability.lost.len(), 6);
            let (e_pos, e_phi) = dk_error(&cal.geometry, &t, &held);
            assert!(
                e_pos < 1e-9 && e_phi < 1e-12,
                "seed {seed} {method:?}: {e_pos:e} mm {e_phi:e} rad"
            );
            assert!(cal.rms_after.readings < 1e-8);
        }
    }
}

#[test]
fn one_orientation_is_rank_deficient_and_says_so() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let t = truth(&mut rng);
    let train = poses(&mut rng, 30, false);
    let data: Vec<Measurement> = train
        .iter()
        .map(|p| Measurement::new(inverse(&t, p).unwrap().readings, *p))
        .collect();
    let id = identify(&nominal(), &data, &CalibrationConfig::default()).unwrap();
    assert_eq!(id.rank, 9, "{id:?}");
    assert_eq!(id.lost.len(), 24 - 9);
    assert!(id.lost.iter().all(|l| l.contains("leg")));
    // Calibrating the reduced set still fits the data exactly.
    let cal = calibrate(&nominal(), &data, &CalibrationConfig::default()).unwrap();
    assert!(cal.rms_after.readings < 1e-8);
}

#[test]
fn bad_input_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let t = truth(&mut rng);
    let few: Vec<Measurement> = poses(&mut rng, 5, true)
        .iter()
        .map(|p| Measurement::new(inverse(&t, p).unwrap().readings, *p))
        .collect();
    assert!(matches!(
        calibrate(&nominal(), &few, &CalibrationConfig::default()),
        Err(KinematicsError::NotEnoughPoints { .. })
    ));
    let mut bad = few.clone();
    bad[1].readings[2] = f64::NAN;
    assert!(matches!(
        identify(&nominal(), &bad, &CalibrationConfig::default()),
        Err(KinematicsError::NonFinite { index: 1, .. })
    ));
    assert!(
        calibrate(
            &nominal(),
            &few,
            &CalibrationConfig::default().reading_std(-1.0)
        )
        .is_err()
    );
}

/// With quantised readings and measured-pose noise, the held-out DK error falls by more
/// than 20x, and the reported standard deviations match the spread over repeats.
#[test]
fn noisy_calibration_improves_dk_and_reports_honest_std() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let t = truth(&mut rng);
    let train = poses(&mut rng, 40, true);
    let held = poses(&mut rng, 30, true);
    let cfg = CalibrationConfig::default();
    let na = Normal::new(0.0, cfg.pose_std[0]).unwrap();
    let np = Normal::new(0.0, cfg.pose_std[2]).unwrap();
    let trials = 40;
    let mut est: Vec<Vec<f64>> = Vec::new();
    let mut stds: Vec<Vec<f64>> = Vec::new();
    let mut selected = Vec::new();
    let (before, _) = dk_error(&nominal(), &t, &held);
    let mut after_worst: f64 = 0.0;
    for _ in 0..trials {
        let data: Vec<Measurement> = train
            .iter()
            .map(|p| {
                // A fresh sub-step position each repeat, so the quantisation error varies
                // between repeats as the model assumes (a fixed pose would repeat it).
                let p = &PlanarPose::new(
                    p.a + rng.random_range(-0.05..0.05),
                    p.b + rng.random_range(-0.05..0.05),
                    p.phi,
                )
                .unwrap();
                let m = inverse(&t, p).unwrap().readings.map(f64::round);
                let q = PlanarPose::new(
                    p.a + na.sample(&mut rng),
                    p.b + na.sample(&mut rng),
                    p.phi + np.sample(&mut rng),
                )
                .unwrap();
                Measurement::new(m, q)
            })
            .collect();
        let cal = calibrate(&nominal(), &data, &cfg).unwrap();
        selected = cal.identifiability.selected.clone();
        let p = cal.geometry.params();
        est.push(selected.iter().map(|&i| p[i]).collect());
        stds.push(cal.std.clone());
        after_worst = after_worst.max(dk_error(&cal.geometry, &t, &held).0);
        assert!(
            cal.normalised_rms > 0.7 && cal.normalised_rms < 1.3,
            "whitened rms {}",
            cal.normalised_rms
        );
    }
    eprintln!(
        "held-out max DK position error: nominal {before:.4} mm, calibrated (worst of {trials}) {after_worst:.5} mm"
    );
    assert!(before / after_worst > 20.0);
    let mut ratios = Vec::new();
    for k in 0..selected.len() {
        let mean = est.iter().map(|e| e[k]).sum::<f64>() / trials as f64;
        let spread =
            (est.iter().map(|e| (e[k] - mean).powi(2)).sum::<f64>() / (trials - 1) as f64).sqrt();
        let sd = stds.iter().map(|s| s[k]).sum::<f64>() / trials as f64;
        ratios.push(sd / spread);
    }
    eprintln!(
        "reported std / spread: {:?}",
        ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>()
    );
    // 40 repeats: the spread's own sampling error is ~11 %.
    assert!(ratios.iter().all(|r| *r > 0.65 && *r < 1.5), "{ratios:?}");
}

#[test]
fn greedy_pose_selection_beats_random() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cands = poses(&mut rng, 200, true);
    let cfg = CalibrationConfig::default();
    let g = nominal();
    let pick = select_poses(&g, &cands, 12, Criterion::D, &cfg).unwrap();
    let o1 = |idx: &[usize]| {
        let data: Vec<Measurement> = idx
            .iter()
            .map(|&i| Measurement::new(inverse(&g, &cands[i]).unwrap().readings, cands[i]))
            .collect();
        identify(&g, &data, &cfg).unwrap()
    };
    let best = o1(&pick);
    let random: Vec<usize> = (0..12).collect();
    let rnd = o1(&random);
    eprintln!(
        "12 poses: greedy O1 {:.3e} O3 {:.3e} cond {:.1}; first 12 O1 {:.3e} O3 {:.3e} cond {:.1}",
        best.o1, best.o3, best.condition, rnd.o1, rnd.o3, rnd.condition
    );
    assert_eq!(best.rank, 18);
    assert!(best.o1 > rnd.o1);
    let pick_e = select_poses(&g, &cands, 12, Criterion::E, &cfg).unwrap();
    assert!(o1(&pick_e).o3 > rnd.o3);
}
