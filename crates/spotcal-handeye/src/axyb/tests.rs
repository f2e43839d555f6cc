#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::dornaika_horaud::{q_left, w_right};
use super::*;
use nalgebra::{DVector, Point2, Point3, Translation3, UnitQuaternion, Vector4};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::pnp::{PnpConfig, solve_pnp};
use spotcal_geometry::rotation::EulerZyx;

use crate::test_support::{error, random_axis, random_robot, random_rotation};

/// Hu & Chang's ee_from_target: ZYX (-10, -20, -45) deg, T = (50, -20, 70) mm.
fn hu_chang_x() -> Isometry3<f64> {
    let r = EulerZyx::from_degrees(-10.0, -20.0, -45.0).to_rotation();
    Isometry3::from_parts(
        Translation3::new(50.0, -20.0, 70.0),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn true_y() -> Isometry3<f64> {
    let r = EulerZyx::from_degrees(30.0, 10.0, -170.0).to_rotation();
    Isometry3::from_parts(
        Translation3::new(100.0, -50.0, 1500.0),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn truth() -> HandEyeTransforms {
    HandEyeTransforms::new(true_y(), hu_chang_x())
}

fn exact_poses(robot: &[Isometry3<f64>], t: &HandEyeTransforms) -> Vec<HandEyePose> {
    robot
        .iter()
        .map(|a| HandEyePose::new(*a, t.camera_from_target(a)))
        .collect()
}

fn max_error(est: &HandEyeTransforms, truth: &HandEyeTransforms) -> f64 {
    let (ry, ty) = error(&est.camera_from_base, &truth.camera_from_base);
    let (rx, tx) = error(&est.ee_from_target, &truth.ee_from_target);
    ry.max(rx).max(ty / 1000.0).max(tx / 100.0)
}

fn flip(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(-q.into_inner())
}

#[test]
fn quaternion_multiplication_matrices() {
    let p = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9));
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(-1.1, 0.4, 0.2));
    let v = |q: &UnitQuaternion<f64>| Vector4::new(q.w, q.i, q.j, q.k);
    let pq = v(&(p * q));
    assert!((q_left(&v(&p)) * v(&q) - pq).norm() < 1e-15);
    assert!((w_right(&v(&q)) * v(&p) - pq).norm() < 1e-15);
}

fn assert_exact(poses: &[HandEyePose], what: &str) {
    let t = truth();
    let cf = closed_form(poses, &HandEyeConfig::default()).unwrap();
    assert!(
        max_error(&cf, &t) < 1e-9,
        "{what}: closed form {:e}",
        max_error(&cf, &t)
    );
    for frame in [ResidualFrame::Target, ResidualFrame::Camera] {
        let cal = calibrate(poses, &HandEyeConfig::default().residual_frame(frame)).unwrap();
        assert!(
            max_error(&cal.transforms(), &t) < 1e-9,
            "{what} {frame:?}: refined {:e}",
            max_error(&cal.transforms(), &t)
        );
        assert!(
            cal.rms.translation < 1e-9 && cal.rms.rotation_rad < 1e-12,
            "{:?}",
            cal.rms
        );
    }
}

#[test]
fn noise_free_recovery() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for n in [3, 4, 6, 10, 25] {
        let poses = exact_poses(&random_robot(&mut rng, n), &truth());
        assert_exact(&poses, &format!("n = {n}"));
    }
}

#[test]
fn quaternion_signs_do_not_matter() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut poses = exact_poses(&random_robot(&mut rng, 8), &truth());
    for (i, p) in poses.iter_mut().enumerate() {
        if i % 2 == 0 {
            p.base_from_ee.rotation = flip(&p.base_from_ee.rotation);
        }
        if i % 3 == 0 {
            p.camera_from_target.rotation = flip(&p.camera_from_target.rotation);
        }
    }
    assert_exact(&poses, "flipped signs");
}

#[test]
fn relative_rotations_near_180_degrees() {
    // Poses 0 and 1 differ by ~178 deg: their quaternion dot products nearly vanish and
    // must not be used to fix the signs.
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut robot = random_robot(&mut rng, 6);
    robot[1].rotation =
        robot[0].rotation * UnitQuaternion::from_scaled_axis(random_axis(&mut rng) * 3.10);
    assert_exact(&exact_poses(&robot, &truth()), "near 180 deg");
}

/// A random setup (robot poses, camera and target placement) from a seed.
fn random_setup(seed: u64, n: usize) -> (Vec<HandEyePose>, HandEyeTransforms) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let robot = random_robot(&mut rng, n);
    let t = HandEyeTransforms::new(
        Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-500.0..500.0),
                rng.random_range(-500.0..500.0),
                rng.random_range(500.0..2000.0),
            ),
            random_rotation(&mut rng, 0.0, 180.0),
        ),
        Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-100.0..100.0),
                rng.random_range(-100.0..100.0),
                rng.random_range(-100.0..100.0),
            ),
            random_rotation(&mut rng, 0.0, 180.0),
        ),
    );
    (exact_poses(&robot, &t), t)
}

#[test]
fn translations_to_rounding_on_the_seed_ci_found() {
    // nalgebra's SVD solved this setup's well-conditioned translation system (condition
    // 4.5) to 1.9e-6 mm; the closed form now uses faer's (spotcal_geometry::linalg).
    let (poses, t) = random_setup(4322166334647397083, 3);
    let cf = closed_form(&poses, &HandEyeConfig::default()).unwrap();
    assert!(max_error(&cf, &t) < 1e-9, "{:e}", max_error(&cf, &t));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn noise_free_recovery_prop(seed in any::<u64>(), n in 3usize..15) {
        let (poses, t) = random_setup(seed, n);
        let cf = closed_form(&poses, &HandEyeConfig::default()).unwrap();
        prop_assert!(max_error(&cf, &t) < 1e-9, "closed form {:e}", max_error(&cf, &t));
        let cal = calibrate(&poses, &HandEyeConfig::default()).unwrap();
        prop_assert!(max_error(&cal.transforms(), &t) < 1e-9, "refined {:e}",
            max_error(&cal.transforms(), &t));
    }
}

#[test]
fn pose_jacobian_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let poses = exact_poses(&random_robot(&mut rng, 5), &truth());
    let x = DVector::from_vec(vec![
        0.05, -0.02, 0.03, 110.0, -40.0, 1490.0, -0.04, 0.06, 0.02, 45.0, -25.0, 75.0,
    ]);
    for frame in [ResidualFrame::Target, ResidualFrame::Camera] {
        let err = refine::check_pose_jacobian(&poses, &truth(), frame, &x);
        assert!(err < 1e-6, "{frame:?}: {err:e}");
    }
}

/// Camera poses perturbed in the target frame: `B exp(noise)`.
fn noisy_poses(
    rng: &mut ChaCha8Rng,
    robot: &[Isometry3<f64>],
    sigma_rot: f64,
    sigma_t: f64,
) -> Vec<HandEyePose> {
    let nr = Normal::new(0.0, sigma_rot).unwrap();
    let nt = Normal::new(0.0, sigma_t).unwrap();
    exact_poses(robot, &truth())
        .into_iter()
        .map(|mut p| {
            let w = Vector3::from_fn(|_, _| nr.sample(rng));
            let t = Vector3::from_fn(|_, _| nt.sample(rng));
            let e =
                Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(w));
            p.camera_from_target *= e;
            p
        })
        .collect()
}

#[test]
fn refinement_beats_the_closed_form_on_noisy_data() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let robot = random_robot(&mut rng, 10);
    let t = truth();
    let (sigma_rot, sigma_t) = (0.3f64.to_radians(), 0.5);
    let trials = 300;
    // Sums of squared errors: [rot Y, trans Y, rot X, trans X].
    let (mut closed, mut refined) = ([0.0f64; 4], [0.0f64; 4]);
    let mut reported = [0.0f64; 4];
    for _ in 0..trials {
        let poses = noisy_poses(&mut rng, &robot, sigma_rot, sigma_t);
        let cal = calibrate(&poses, &HandEyeConfig::default()).unwrap();
        assert!(cal.converged);
        for (acc, est) in [
            (&mut closed, cal.closed_form),
            (&mut refined, cal.transforms()),
        ] {
            let (ry, ty) = error(&est.camera_from_base, &t.camera_from_base);
            let (rx, tx) = error(&est.ee_from_target, &t.ee_from_target);
            for (a, e) in acc.iter_mut().zip([ry, ty, rx, tx]) {
                *a += e * e;
            }
        }
        let s = cal.std;
        for (a, e) in reported.iter_mut().zip([
            s.camera_from_base.rotation_rad.norm(),
            s.camera_from_base.translation.norm(),
            s.ee_from_target.rotation_rad.norm(),
            s.ee_from_target.translation.norm(),
        ]) {
            *a += e * e;
        }
    }
    let rms = |a: [f64; 4]| a.map(|v| (v / trials as f64).sqrt());
    let (closed, refined, reported) = (rms(closed), rms(refined), rms(reported));
    println!("RMS error [rot Y rad, trans Y mm, rot X rad, trans X mm]");
    println!("  closed form {closed:.5?}");
    println!("  refined     {refined:.5?}");
    println!("  reported    {reported:.5?}");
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
    let sum = |a: [f64; 4]| a[0] * 1000.0 + a[1] + a[2] * 1000.0 + a[3];
    assert!(sum(refined) < sum(closed));
}

#[test]
fn degenerate_data_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let cfg = HandEyeConfig::default();
    let poses = exact_poses(&random_robot(&mut rng, 6), &truth());
    assert!(matches!(
        calibrate(&poses[..2], &cfg),
        Err(HandEyeError::NotEnoughPoints { needed: 3, got: 2 })
    ));
    // All rotations about the base z axis.
    let about_z: Vec<_> = (0..6)
        .map(|i| {
            Isometry3::from_parts(
                Translation3::new(i as f64 * 50.0, -30.0 * i as f64, 400.0 + 10.0 * i as f64),
                UnitQuaternion::from_scaled_axis(Vector3::z() * (0.3 * i as f64 - 0.5)),
            )
        })
        .collect();
    let e = calibrate(&exact_poses(&about_z, &truth()), &cfg).unwrap_err();
    match &e {
        HandEyeError::Degenerate { reason } => {
            assert!(
                reason.contains("one axis") && reason.contains("second"),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }
    // A fixed orientation, only translations.
    let fixed: Vec<_> = (0..6)
        .map(|i| {
            Isometry3::from_parts(
                Translation3::new(i as f64 * 50.0, -30.0, 400.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.1, 0.4)),
            )
        })
        .collect();
    let e = calibrate(&exact_poses(&fixed, &truth()), &cfg).unwrap_err();
    assert!(
        matches!(&e, HandEyeError::Degenerate { reason } if reason.contains("hardly rotates")),
        "{e:?}"
    );
    let mut nan = poses.clone();
    nan[3].camera_from_target.translation.x = f64::NAN;
    assert!(matches!(
        calibrate(&nan, &cfg),
        Err(HandEyeError::NonFinite {
            what: "camera_from_target",
            index: 3
        })
    ));
    assert!(calibrate(&poses, &cfg.rotation_weight(-1.0)).is_err());
}

// ---- Reprojection refinement ----

fn camera() -> Camera {
    Camera::new(
        Intrinsics::new(1200.0, 1198.0, 0.0, 640.0, 480.0).unwrap(),
        Distortion::from_opencv(&[-0.1, 0.03, 2e-4, -3e-4, 0.0]).unwrap(),
    )
    .with_image_size(1280, 960)
}

fn grid() -> Vec<Point3<f64>> {
    let mut v = Vec::new();
    for i in 0..8 {
        for j in 0..6 {
            v.push(Point3::new(
                i as f64 * 30.0 - 105.0,
                j as f64 * 30.0 - 75.0,
                0.0,
            ));
        }
    }
    v
}

/// Robot poses such that the target faces the camera, ~800 mm away, tilted 15-35 deg.
fn facing_robot(rng: &mut ChaCha8Rng, n: usize) -> Vec<Isometry3<f64>> {
    let t = truth();
    let b0 = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 800.0),
        UnitQuaternion::from_scaled_axis(Vector3::x() * std::f64::consts::PI),
    );
    (0..n)
        .map(|_| {
            let jitter = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-80.0..80.0),
                ),
                random_rotation(rng, 15.0, 35.0),
            );
            let b = b0 * jitter;
            t.camera_from_base.inverse() * b * t.ee_from_target.inverse()
        })
        .collect()
}

fn views(
    rng: &mut ChaCha8Rng,
    cam: &Camera,
    robot: &[Isometry3<f64>],
    sigma: f64,
) -> Vec<ReprojectionView> {
    let t = truth();
    let noise = Normal::new(0.0, sigma.max(1e-300)).unwrap();
    robot
        .iter()
        .map(|a| {
            let b = t.camera_from_target(a);
            let pixels = grid()
                .iter()
                .map(|p| {
                    let px = cam.project(&(b * p)).unwrap();
                    assert!(cam.contains(&px));
                    let (du, dv) = if sigma > 0.0 {
                        (noise.sample(rng), noise.sample(rng))
                    } else {
                        (0.0, 0.0)
                    };
                    Some(Point2::new(px.x + du, px.y + dv))
                })
                .collect();
            ReprojectionView::new(*a, pixels)
        })
        .collect()
}

/// PnP per view, then the pose-based calibration.
fn pose_based(cam: &Camera, views: &[ReprojectionView]) -> HandEyeCalibration {
    let pts = grid();
    let poses: Vec<_> = views
        .iter()
        .map(|v| {
            let (obj, px): (Vec<_>, Vec<_>) = pts
                .iter()
                .zip(&v.pixels)
                .filter_map(|(o, p)| p.map(|p| (*o, p)))
                .unzip();
            let pnp = solve_pnp(cam, &obj, &px, &PnpConfig::default()).unwrap();
            HandEyePose::new(v.base_from_ee, pnp.camera_from_object)
        })
        .collect();
    calibrate(&poses, &HandEyeConfig::default()).unwrap()
}

#[test]
fn reprojection_noise_free_recovery_and_jacobian() {
    let cam = camera();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let robot = facing_robot(&mut rng, 8);
    let mut vs = views(&mut rng, &cam, &robot, 0.0);
    // Some points unobserved.
    vs[2].pixels[5] = None;
    vs[4].pixels[0] = None;
    let init = pose_based(&cam, &vs).transforms();
    let perturbed = HandEyeTransforms::new(
        init.camera_from_base
            * Isometry3::new(
                Vector3::new(5.0, -3.0, 8.0),
                Vector3::new(0.01, -0.02, 0.01),
            ),
        init.ee_from_target
            * Isometry3::new(
                Vector3::new(-2.0, 4.0, 1.0),
                Vector3::new(-0.02, 0.01, 0.03),
            ),
    );
    let pts = grid();
    let cal =
        refine_reprojection(&cam, &pts, &vs, &perturbed, &ReprojectionConfig::default()).unwrap();
    assert!(cal.converged);
    assert!(
        max_error(&cal.transforms(), &truth()) < 1e-9,
        "{:e}",
        max_error(&cal.transforms(), &truth())
    );
    assert!(cal.rms_px < 1e-9);
    assert!(cal.residuals[2][5].is_none() && cal.residuals[2][6].is_some());
    // Away from the reference rotations (w != 0) and translations.
    let x = super::refine::Parametrisation::start(&perturbed)
        + DVector::from_vec(vec![
            0.02, -0.01, 0.03, 3.0, -2.0, 5.0, -0.01, 0.02, 0.01, 1.0, -1.0, 2.0,
        ]);
    let err = reprojection::check_reprojection_jacobian(&cam, &pts, &vs, &perturbed, &x);
    assert!(err < 1e-6, "{err:e}");
}

#[test]
fn reprojection_refinement_is_the_ml_estimate() {
    let cam = camera();
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let robot = facing_robot(&mut rng, 10);
    let t = truth();
    let sigma = 0.3;
    let pts = grid();
    let trials = 200;
    let (mut pose_sq, mut ml_sq, mut rep_sq) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
    for _ in 0..trials {
        let vs = views(&mut rng, &cam, &robot, sigma);
        let pb = pose_based(&cam, &vs);
        let ml = refine_reprojection(
            &cam,
            &pts,
            &vs,
            &pb.transforms(),
            &ReprojectionConfig::default().pixel_sigma(sigma),
        )
        .unwrap();
        assert!(ml.converged);
        for (acc, est) in [
            (&mut pose_sq, pb.transforms()),
            (&mut ml_sq, ml.transforms()),
        ] {
            let (ry, ty) = error(&est.camera_from_base, &t.camera_from_base);
            let (rx, tx) = error(&est.ee_from_target, &t.ee_from_target);
            for (a, e) in acc.iter_mut().zip([ry, ty, rx, tx]) {
                *a += e * e;
            }
        }
        let s = ml.std;
        for (a, e) in rep_sq.iter_mut().zip([
            s.camera_from_base.rotation_rad.norm(),
            s.camera_from_base.translation.norm(),
            s.ee_from_target.rotation_rad.norm(),
            s.ee_from_target.translation.norm(),
        ]) {
            *a += e * e;
        }
    }
    let rms = |a: [f64; 4]| a.map(|v| (v / trials as f64).sqrt());
    let (pose, ml, rep) = (rms(pose_sq), rms(ml_sq), rms(rep_sq));
    println!("RMS error [rot Y rad, trans Y mm, rot X rad, trans X mm]");
    println!("  pose-based  {pose:.5?}");
    println!("  reprojection {ml:.5?}");
    println!("  reported     {rep:.5?}");
    for k in 0..4 {
        assert!(ml[k] <= pose[k] * 1.02, "component {k}: {ml:?} vs {pose:?}");
        assert!(
            (rep[k] / ml[k] - 1.0).abs() < 0.2,
            "component {k}: {rep:?} vs {ml:?}"
        );
    }
}

#[test]
fn reprojection_bad_input_is_an_error() {
    let cam = camera();
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let robot = facing_robot(&mut rng, 5);
    let vs = views(&mut rng, &cam, &robot, 0.0);
    let pts = grid();
    let cfg = ReprojectionConfig::default();
    let t = truth();
    assert!(matches!(
        refine_reprojection(&cam, &pts, &vs[..2], &t, &cfg),
        Err(HandEyeError::NotEnoughPoints { needed: 3, got: 2 })
    ));
    assert!(matches!(
        refine_reprojection(&cam, &pts[..10], &vs, &t, &cfg),
        Err(HandEyeError::LengthMismatch { .. })
    ));
    let mut bad = vs.clone();
    bad[1].pixels[3] = Some(Point2::new(f64::NAN, 1.0));
    assert!(matches!(
        refine_reprojection(&cam, &pts, &bad, &t, &cfg),
        Err(HandEyeError::NonFinite {
            what: "pixels",
            index: 1
        })
    ));
    assert!(refine_reprojection(&cam, &pts, &vs, &t, &cfg.pixel_sigma(0.0)).is_err());
}
