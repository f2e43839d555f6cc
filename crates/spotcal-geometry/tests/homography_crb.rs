//! Seeded Monte Carlo: the ML homography reaches the Cramér-Rao bound.
//!
//! Scene: 1024 x 768 camera, f = 1100 px, 1 m from a plane tilted 60 degrees (strong
//! perspective), n = 7 exact plane points in a 400 mm field, Gaussian image noise
//! sigma = 0.5 px per coordinate. The bound is `sigma^2 (J^T J)^-1` with J the Jacobian
//! of the n projected points with respect to the eight entries of `image_from_plane`
//! (h9 = 1), taken by central differences of the model so that it does not share code
//! with the estimator.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Point2, Point3, Translation3, UnitQuaternion, Vector3,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::homography::{self, Homography, MlConfig};

const N: usize = 7;
const SIGMA: f64 = 0.5;
const TRIALS: usize = 10_000;

struct Setup {
    truth: Homography,
    plane: Vec<Point2<f64>>,
    image: Vec<Point2<f64>>,
}

fn setup() -> Setup {
    let cam = Camera::new(
        Intrinsics::new(1100.0, 1100.0, 0.0, 511.5, 383.5).expect("valid"),
        Distortion::none(),
    )
    .with_image_size(1024, 768);
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1000.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 60f64.to_radians()),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let mut plane = Vec::new();
    let mut image = Vec::new();
    while plane.len() < N {
        let q = Point2::new(
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
        );
        let p = cam
            .project(&(pose * Point3::new(q.x, q.y, 0.0)))
            .expect("in front");
        if cam.contains(&p) {
            plane.push(q);
            image.push(p);
        }
    }
    let r = pose.rotation.to_rotation_matrix();
    let g = cam.intrinsics.matrix()
        * Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            pose.translation.vector,
        ]);
    Setup {
        truth: Homography::from_image_from_plane(g).expect("invertible"),
        plane,
        image,
    }
}

fn params(h: &Homography) -> [f64; 8] {
    let g = h.image_from_plane();
    [
        g[(0, 0)],
        g[(0, 1)],
        g[(0, 2)],
        g[(1, 0)],
        g[(1, 1)],
        g[(1, 2)],
        g[(2, 0)],
        g[(2, 1)],
    ]
}

fn from_params(p: &[f64; 8]) -> Homography {
    Homography::from_image_from_plane(Matrix3::new(
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], 1.0,
    ))
    .expect("near the truth")
}

/// d (projected points) / d params, 2n x 8, by central differences.
fn jacobian(s: &Setup) -> DMatrix<f64> {
    let p0 = params(&s.truth);
    let mut j = DMatrix::zeros(2 * N, 8);
    for k in 0..8 {
        // h7, h8 multiply plane coordinates of ~200 mm and may be exactly 0 here.
        let h = if k < 6 {
            1e-6 * p0[k].abs().max(1.0)
        } else {
            1e-10
        };
        let (mut a, mut b) = (p0, p0);
        a[k] += h;
        b[k] -= h;
        let (ha, hb) = (from_params(&a), from_params(&b));
        for (i, q) in s.plane.iter().enumerate() {
            let d = (ha.to_image(q).expect("finite") - hb.to_image(q).expect("finite")) / (2.0 * h);
            j[(2 * i, k)] = d.x;
            j[(2 * i + 1, k)] = d.y;
        }
    }
    j
}

#[test]
fn ml_reaches_the_cramer_rao_bound_and_the_residual_law() {
    let s = setup();
    let j = jacobian(&s);
    let crb = (j.transpose() * &j).try_inverse().expect("identifiable") * (SIGMA * SIGMA);
    // Bound on the fitted image points: trace(J C J^T) / 2n = 8 sigma^2 / 2n.
    let crb_points = (&j * &crb * j.transpose()).trace() / (2 * N) as f64;

    let truth = params(&s.truth);
    let noise = Normal::new(0.0, SIGMA).expect("valid");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut sq_param = [0.0; 8];
    let mut sq_param_harker = [0.0; 8];
    let mut reported_var = [0.0; 8];
    let mut sq_points = 0.0;
    let mut sq_resid = 0.0;
    for _ in 0..TRIALS {
        let image: Vec<_> = s
            .image
            .iter()
            .map(|p| Point2::new(p.x + noise.sample(&mut rng), p.y + noise.sample(&mut rng)))
            .collect();
        let closed = homography::harker(&image, &s.plane).expect("valid");
        let est =
            homography::refine_ml(&closed, &image, &s.plane, &MlConfig::default()).expect("valid");
        assert!(est.converged);
        let p = params(&est.homography);
        let ph = params(&closed);
        let cov = est.covariance.expect("n > 4: sigma is estimated");
        for k in 0..8 {
            sq_param[k] += (p[k] - truth[k]).powi(2);
            sq_param_harker[k] += (ph[k] - truth[k]).powi(2);
            reported_var[k] += cov.image_from_plane()[(k, k)];
        }
        for q in &s.plane {
            let d =
                est.homography.to_image(q).expect("finite") - s.truth.to_image(q).expect("finite");
            sq_points += d.norm_squared();
        }
        // rms_px is per point; per coordinate it is rms_px / sqrt(2).
        sq_resid += est.rms_px * est.rms_px / 2.0;
    }
    let t = TRIALS as f64;
    let mut worst: f64 = 0.0;
    for k in 0..8 {
        let ratio = (sq_param[k] / t).sqrt() / crb[(k, k)].sqrt();
        let harker = (sq_param_harker[k] / t).sqrt() / crb[(k, k)].sqrt();
        let reported = (reported_var[k] / t).sqrt() / crb[(k, k)].sqrt();
        eprintln!(
            "h{}: ML RMS / CRB = {ratio:.4}, Harker / CRB = {harker:.4}, reported std / CRB = {reported:.4}",
            k + 1
        );
        worst = worst.max((ratio - 1.0).abs());
        assert!(
            (reported - 1.0).abs() < 0.05,
            "h{}: reported std / CRB = {reported}",
            k + 1
        );
    }
    let points = (sq_points / (t * (2 * N) as f64)).sqrt() / crb_points.sqrt();
    let resid = (sq_resid / t).sqrt() / (SIGMA * (1.0 - 4.0 / N as f64).sqrt());
    eprintln!(
        "worst |ML/CRB - 1| = {worst:.4}; point error / bound = {points:.4}; residual / (sigma sqrt(1-4/n)) = {resid:.4}"
    );
    assert!(worst < 0.05, "an ML parameter is {worst} off the CRB");
    assert!((points - 1.0).abs() < 0.05, "point error / CRB = {points}");
    assert!((resid - 1.0).abs() < 0.05, "residual law: {resid}");
}
