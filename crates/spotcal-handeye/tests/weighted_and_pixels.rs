//! `calibrate_weighted` (poses whitened by their covariances), `refine_pixels` and the
//! planning aid `predict_pixels`, both setups, on seeded simulations written here.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{
    Cholesky, Isometry3, Matrix6, Point2, Point3, SMatrix, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_handeye::axyb::{PixelObservation, TargetProjection, predict_pixels, refine_pixels};
use spotcal_handeye::{
    HandEyeConfig, HandEyeError, HandEyePose, HandEyeTransforms, axxb, calibrate_weighted,
};

type Rng = rand_chacha::ChaCha8Rng;

fn y() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(-80.0, 60.0, 900.0),
        Vector3::new(2.9, 0.2, -0.3),
    )
}
fn x() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(20.0, -35.0, 110.0),
        Vector3::new(0.3, -0.2, 0.7),
    )
}

fn robot(rng: &mut Rng, n: usize) -> Vec<Isometry3<f64>> {
    (0..n)
        .map(|_| {
            Isometry3::new(
                Vector3::new(
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-40.0..40.0),
                ),
                Vector3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.8..0.8),
                ),
            )
        })
        .collect()
}

/// A PnP-like covariance: rotation about the view axis well determined, tilts poorly,
/// depth worst; correlated tilt and lateral translation, all in the target frame.
fn pnp_covariance(rng: &mut Rng) -> Matrix6<f64> {
    let mut a = Matrix6::zeros();
    let s = [4e-4, 4e-4, 1e-4, 0.05, 0.05, 0.3];
    for i in 0..6 {
        a[(i, i)] = s[i] * rng.random_range(0.6..1.6);
    }
    a[(3, 1)] = 0.8 * a[(3, 3)];
    a[(4, 0)] = -0.8 * a[(4, 4)];
    a * a.transpose()
}

/// `pose * (exp(w), v)` with `(w, v) ~ N(0, cov)`.
fn perturb(rng: &mut Rng, pose: &Isometry3<f64>, cov: &Matrix6<f64>) -> Isometry3<f64> {
    let l = Cholesky::new(*cov).unwrap().l();
    let z = Vector6::from_fn(|_, _| StandardNormal.sample(rng));
    let e = l * z;
    pose * Isometry3::from_parts(
        Translation3::new(e[3], e[4], e[5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(e[0], e[1], e[2])),
    )
}

/// The 12 errors of `est` about `truth` in the covariance's coordinates (first transform,
/// then second): the rotation as a right increment, the translation vector's own change.
fn increments(est: &HandEyeTransforms, truth: &HandEyeTransforms) -> SMatrix<f64, 12, 1> {
    let mut e = SMatrix::<f64, 12, 1>::zeros();
    for (k, (a, b)) in [
        (est.camera_from_base, truth.camera_from_base),
        (est.ee_from_target, truth.ee_from_target),
    ]
    .iter()
    .enumerate()
    {
        let d = b.inverse() * a;
        e.fixed_rows_mut::<3>(6 * k)
            .copy_from(&d.rotation.scaled_axis());
        e.fixed_rows_mut::<3>(6 * k + 3)
            .copy_from(&(a.translation.vector - b.translation.vector));
    }
    e
}

#[test]
fn weighted_poses_are_exact_noise_free_and_honest_with_noise() {
    let mut rng = spotcal_testkit::rng(1601);
    let truth = HandEyeTransforms::new(y(), x());
    let a = robot(&mut rng, 12);
    let covs: Vec<Matrix6<f64>> = (0..12).map(|_| pnp_covariance(&mut rng)).collect();
    let exact: Vec<HandEyePose> = a
        .iter()
        .map(|a| HandEyePose::new(*a, y() * a * x()))
        .collect();
    let c = calibrate_weighted(&exact, &covs, &HandEyeConfig::default()).unwrap();
    let e = increments(&c.transforms(), &truth);
    assert!(e.amax() < 1e-8, "{e}");

    // 200 noisy sets: the error against the reported covariance (Mahalanobis, 12 dof),
    // and the weighted fit at least as good as the unweighted one.
    let (mut d2, mut ss_w, mut ss_u) = (0.0, 0.0, 0.0);
    let trials = 200;
    for _ in 0..trials {
        let noisy: Vec<HandEyePose> = a
            .iter()
            .zip(&covs)
            .map(|(a, c)| HandEyePose::new(*a, perturb(&mut rng, &(y() * a * x()), c)))
            .collect();
        let w = calibrate_weighted(&noisy, &covs, &HandEyeConfig::default()).unwrap();
        let u = spotcal_handeye::calibrate(&noisy, &HandEyeConfig::default()).unwrap();
        let ew = increments(&w.transforms(), &truth);
        let eu = increments(&u.transforms(), &truth);
        d2 += (ew.transpose() * w.covariance.try_inverse().unwrap() * ew)[(0, 0)];
        ss_w += ew.fixed_rows::<3>(3).norm_squared();
        ss_u += eu.fixed_rows::<3>(3).norm_squared();
    }
    let mean = d2 / trials as f64;
    // E = 12 when the covariance is right (up to the variance factor's max(1, .)).
    assert!((10.0..15.0).contains(&mean), "mean Mahalanobis^2 {mean}");
    assert!(ss_w <= 1.02 * ss_u, "weighted {ss_w} vs unweighted {ss_u}");
}

#[test]
fn weighted_refuses_bad_covariances() {
    let mut rng = spotcal_testkit::rng(1602);
    let a = robot(&mut rng, 5);
    let poses: Vec<HandEyePose> = a
        .iter()
        .map(|a| HandEyePose::new(*a, y() * a * x()))
        .collect();
    let good: Vec<Matrix6<f64>> = (0..5).map(|_| pnp_covariance(&mut rng)).collect();
    assert!(matches!(
        calibrate_weighted(&poses, &good[..4], &HandEyeConfig::default()),
        Err(HandEyeError::LengthMismatch { .. })
    ));
    let mut bad = good.clone();
    bad[2] = Matrix6::zeros();
    assert!(matches!(
        calibrate_weighted(&poses, &bad, &HandEyeConfig::default()),
        Err(HandEyeError::InvalidParameter { .. })
    ));
    bad[2] = good[2];
    bad[3][(0, 0)] = f64::NAN;
    assert!(matches!(
        axxb::calibrate_weighted(&poses, &bad, &HandEyeConfig::default()),
        Err(HandEyeError::InvalidParameter { .. })
    ));
}

struct Points {
    camera: Camera,
    points: Vec<Point3<f64>>,
}

impl TargetProjection for Points {
    fn project(&self, camera_from_target: &Isometry3<f64>, point: usize) -> Option<Point2<f64>> {
        self.camera
            .project(&(camera_from_target * self.points[point]))
            .ok()
    }
}

fn points() -> Points {
    Points {
        camera: Camera::new(
            Intrinsics::new(1000.0, 1000.0, 0.0, 640.0, 480.0).unwrap(),
            Distortion::from_opencv(&[-0.1, 0.01, 0.0, 0.0, 0.0]).unwrap(),
        ),
        points: (0..30)
            .map(|k| {
                Point3::new(
                    30.0 * (k % 6) as f64 - 75.0,
                    30.0 * (k / 6) as f64 - 60.0,
                    0.0,
                )
            })
            .collect(),
    }
}

#[test]
fn pixels_refine_to_the_truth_and_the_plan_predicts_their_spread() {
    let mut rng = spotcal_testkit::rng(1603);
    let proj = points();
    let a = robot(&mut rng, 8);
    let truth = HandEyeTransforms::new(y(), x());
    let sigma = 0.1;
    let template: Vec<PixelObservation> = (0..8)
        .flat_map(|v| {
            (0..30).map(move |k| PixelObservation {
                view: v,
                point: k,
                pixel: Point2::origin(),
                sigma,
            })
        })
        .collect();
    let cfg = HandEyeConfig::default();
    let predicted = predict_pixels(&proj, &a, &template, &truth, &cfg).unwrap();
    let start = HandEyeTransforms::new(
        y() * Isometry3::new(Vector3::new(2.0, -1.0, 3.0), Vector3::new(0.01, 0.0, -0.01)),
        x() * Isometry3::new(Vector3::new(-1.0, 2.0, 0.0), Vector3::new(0.0, 0.01, 0.01)),
    );
    let observe = |rng: &mut Rng, noise: f64| -> Vec<PixelObservation> {
        template
            .iter()
            .map(|o| {
                let p = proj.project(&(y() * a[o.view] * x()), o.point).unwrap();
                let n: f64 = StandardNormal.sample(rng);
                let m: f64 = StandardNormal.sample(rng);
                PixelObservation {
                    pixel: p + nalgebra::Vector2::new(n, m) * noise,
                    ..*o
                }
            })
            .collect()
    };
    let exact = refine_pixels(&proj, &a, &observe(&mut rng, 0.0), &start, &cfg).unwrap();
    assert!(increments(&exact.transforms, &truth).amax() < 1e-7);
    // The spread of 100 noisy refinements against the plan's covariance.
    let info = predicted.try_inverse().unwrap();
    let mut d2 = 0.0;
    for _ in 0..100 {
        let r = refine_pixels(&proj, &a, &observe(&mut rng, sigma), &start, &cfg).unwrap();
        let e = increments(&r.transforms, &truth);
        d2 += (e.transpose() * info * e)[(0, 0)];
        // The reported covariance is the plan's at the noise level (to the variance factor).
        let ratio = r.std.camera_from_base.translation.x / predicted[(3, 3)].sqrt();
        assert!((0.85..1.2).contains(&ratio), "{ratio}");
    }
    let mean = d2 / 100.0;
    assert!((9.5..14.5).contains(&mean), "mean Mahalanobis^2 {mean}");

    // Eye-in-hand: the same data read as camera-on-hand poses.
    let inverted: Vec<Isometry3<f64>> = a.iter().map(|a| a.inverse()).collect();
    let eih_truth = axxb::EyeInHandTransforms::new(y().inverse(), x());
    let obs = observe(&mut rng, 0.0);
    let eih_start =
        axxb::EyeInHandTransforms::new(start.camera_from_base.inverse(), start.ee_from_target);
    let r = axxb::refine_pixels(&proj, &inverted, &obs, &eih_start, &cfg).unwrap();
    let d = eih_truth.ee_from_camera.inverse() * r.transforms.ee_from_camera;
    assert!(d.translation.vector.norm() < 1e-6 && d.rotation.angle() < 1e-9);
    let p = axxb::predict_pixels(&proj, &inverted, &template, &eih_truth, &cfg).unwrap();
    assert!(p[(3, 3)] > 0.0 && p.iter().all(|v| v.is_finite()));
}
