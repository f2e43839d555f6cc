#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::test_support::{error, random_axis, random_robot};

fn truth() -> EyeInHandTransforms {
    EyeInHandTransforms::new(
        Isometry3::new(
            Vector3::new(40.0, -25.0, 90.0),
            Vector3::new(0.3, -1.9, 0.4),
        ),
        Isometry3::new(
            Vector3::new(650.0, -80.0, 10.0),
            Vector3::new(2.9, 0.2, -0.3),
        ),
    )
}

fn exact(robot: &[Isometry3<f64>], t: &EyeInHandTransforms) -> Vec<HandEyePose> {
    robot
        .iter()
        .map(|a| HandEyePose::new(*a, t.camera_from_target(a)))
        .collect()
}

fn max_error(est: &EyeInHandTransforms, t: &EyeInHandTransforms) -> f64 {
    let (rx, tx) = error(&est.ee_from_camera, &t.ee_from_camera);
    let (rz, tz) = error(&est.base_from_target, &t.base_from_target);
    rx.max(rz).max(tx / 100.0).max(tz / 1000.0)
}

#[test]
fn the_chain_closes_for_the_truth() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let t = truth();
    for p in exact(&random_robot(&mut rng, 5), &t) {
        let z = p.base_from_ee * t.ee_from_camera * p.camera_from_target;
        assert!(error(&z, &t.base_from_target).1 < 1e-9);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn noise_free_recovery_prop(seed in any::<u64>(), n in 3usize..15) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t = truth();
        let poses = exact(&random_robot(&mut rng, n), &t);
        let cf = closed_form(&poses, &HandEyeConfig::default()).unwrap();
        prop_assert!(max_error(&cf, &t) < 1e-9, "closed form {:e}", max_error(&cf, &t));
        let cal = calibrate(&poses, &HandEyeConfig::default()).unwrap();
        prop_assert!(max_error(&cal.transforms(), &t) < 1e-9, "refined {:e}", max_error(&cal.transforms(), &t));
        prop_assert!(cal.rms.translation < 1e-8 && cal.rms.rotation_rad < 1e-11);
    }
}

/// Measured camera poses with independent rotation and translation noise on the right.
fn noisy(rng: &mut ChaCha8Rng, robot: &[Isometry3<f64>], s_rot: f64, s_t: f64) -> Vec<HandEyePose> {
    let (nr, nt) = (
        Normal::new(0.0, s_rot).unwrap(),
        Normal::new(0.0, s_t).unwrap(),
    );
    exact(robot, &truth())
        .into_iter()
        .map(|mut p| {
            let w = Vector3::from_fn(|_, _| nr.sample(rng));
            let d = Vector3::from_fn(|_, _| nt.sample(rng));
            p.camera_from_target *=
                Isometry3::from_parts(Translation3::from(d), UnitQuaternion::from_scaled_axis(w));
            p
        })
        .collect()
}

#[test]
fn refinement_is_accurate_and_its_std_is_honest() {
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let robot = random_robot(&mut rng, 12);
    let t = truth();
    let trials = 300;
    // Squared errors and reported variances: [rot X, trans X, rot Z, trans Z].
    let (mut closed, mut refined, mut reported) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
    for _ in 0..trials {
        let poses = noisy(&mut rng, &robot, 0.2f64.to_radians(), 0.4);
        let cal = calibrate(&poses, &HandEyeConfig::default()).unwrap();
        assert!(cal.converged);
        for (acc, est) in [
            (&mut closed, cal.closed_form),
            (&mut refined, cal.transforms()),
        ] {
            let (rx, tx) = error(&est.ee_from_camera, &t.ee_from_camera);
            let (rz, tz) = error(&est.base_from_target, &t.base_from_target);
            for (a, e) in acc.iter_mut().zip([rx, tx, rz, tz]) {
                *a += e * e;
            }
        }
        let s = cal.std;
        for (a, e) in reported.iter_mut().zip([
            s.ee_from_camera.rotation_rad.norm(),
            s.ee_from_camera.translation.norm(),
            s.base_from_target.rotation_rad.norm(),
            s.base_from_target.translation.norm(),
        ]) {
            *a += e * e;
        }
    }
    let rms = |a: [f64; 4]| a.map(|v| (v / trials as f64).sqrt());
    let (closed, refined, reported) = (rms(closed), rms(refined), rms(reported));
    println!("eye-in-hand RMS [rot X rad, trans X mm, rot Z rad, trans Z mm]");
    println!(
        "  closed form {closed:.5?}\n  refined     {refined:.5?}\n  reported    {reported:.5?}"
    );
    for k in 0..4 {
        assert!(
            refined[k] <= closed[k] * 1.02,
            "component {k}: {refined:?} vs {closed:?}"
        );
        assert!(
            (reported[k] / refined[k] - 1.0).abs() < 0.2,
            "component {k}: reported {reported:?} vs Monte Carlo {refined:?}"
        );
    }
}

#[test]
fn covariance_conversion_matches_finite_differences() {
    // Perturb camera_from_ee by a small right increment and translation; the inverse must
    // move by the linear map used in `from_axyb_covariance`.
    let y = truth().ee_from_camera.inverse();
    let r0 = y.rotation.to_rotation_matrix().into_inner();
    let v = r0.transpose() * y.translation.vector;
    let (w, dt) = (
        Vector3::new(1e-6, -2e-6, 0.5e-6),
        Vector3::new(3e-6, 1e-6, -2e-6),
    );
    let moved = Isometry3::from_parts(
        Translation3::from(y.translation.vector + dt),
        y.rotation * UnitQuaternion::from_scaled_axis(w),
    );
    let (x0, x1) = (y.inverse(), moved.inverse());
    let dw = (x0.rotation.inverse() * x1.rotation).scaled_axis();
    let dtx = x1.translation.vector - x0.translation.vector;
    assert!((dw - (-r0 * w)).norm() < 1e-11, "{dw:?}");
    assert!(
        (dtx - (-skew(&v) * w - r0.transpose() * dt)).norm() < 1e-9,
        "{dtx:?}"
    );
}

#[test]
fn rotations_about_one_axis_are_refused() {
    let axis = random_axis(&mut ChaCha8Rng::seed_from_u64(33));
    let robot: Vec<Isometry3<f64>> = (0..6)
        .map(|k| {
            Isometry3::from_parts(
                Translation3::new(10.0 * k as f64, 300.0, 400.0),
                UnitQuaternion::from_scaled_axis(axis * (0.3 * k as f64)),
            )
        })
        .collect();
    let e = calibrate(&exact(&robot, &truth()), &HandEyeConfig::default()).unwrap_err();
    assert!(
        matches!(&e, HandEyeError::Degenerate { reason } if reason.contains("one axis")),
        "{e}"
    );
    assert!(matches!(
        closed_form(&exact(&robot[..2], &truth()), &HandEyeConfig::default()),
        Err(HandEyeError::NotEnoughPoints { needed: 3, got: 2 })
    ));
}
