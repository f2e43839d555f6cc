//! Property tests for the homography estimators and the camera model.
//!
//! Inputs are valid by construction: a camera at a random pose above the plane (tilt up
//! to 60 degrees, any roll), four jittered corners of the field (never three collinear)
//! plus random interior points, all of which are in view.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::homography::{self, Homography, MlConfig};

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 200,
        ..ProptestConfig::default()
    }
}

#[derive(Debug, Clone)]
struct Scene {
    truth: Homography,
    image: Vec<Point2<f64>>,
    plane: Vec<Point2<f64>>,
}

/// A view of a 400 mm field: camera 600-1500 mm away, tilted 0-60 degrees about a random
/// in-plane axis, rolled freely; f = 800-1500 px.
fn scene(n: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Scene> {
    let pose = (
        600.0..1500.0f64,
        0.0..60f64,
        0.0..std::f64::consts::TAU,
        0.0..std::f64::consts::TAU,
        800.0..1500.0f64,
    );
    let jitter = prop::collection::vec(-0.1..0.1f64, 8);
    let interior = n.prop_flat_map(|n| prop::collection::vec((-0.8..0.8f64, -0.8..0.8f64), n - 4));
    (pose, jitter, interior).prop_map(|((dist, tilt, axis_angle, roll, f), jit, inner)| {
        let cam = Camera::new(
            Intrinsics::new(f, f, 0.0, 511.5, 383.5).expect("valid intrinsics"),
            Distortion::none(),
        );
        let tilt_axis = Vector3::new(axis_angle.cos(), axis_angle.sin(), 0.0);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll)
            * UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(tilt_axis),
                tilt.to_radians(),
            );
        let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, dist), rot);
        let half = 200.0;
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        let mut plane: Vec<Point2<f64>> = corners
            .iter()
            .enumerate()
            .map(|(i, (x, y))| Point2::new(half * (x + jit[2 * i]), half * (y + jit[2 * i + 1])))
            .collect();
        plane.extend(inner.iter().map(|(x, y)| Point2::new(half * x, half * y)));
        let image = plane
            .iter()
            .map(|q| {
                cam.project(&(pose * Point3::new(q.x, q.y, 0.0)))
                    .expect("in front")
            })
            .collect();
        let r = pose.rotation.to_rotation_matrix();
        let g = cam.intrinsics.matrix()
            * Matrix3::from_columns(&[
                r.matrix().column(0).into_owned(),
                r.matrix().column(1).into_owned(),
                pose.translation.vector,
            ]);
        let truth = Homography::from_image_from_plane(g).expect("a real view is invertible");
        Scene {
            truth,
            image,
            plane,
        }
    })
}

fn rel_err(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a / a.norm() - b / b.norm()).norm()
}

/// Max over the points of the distance between two homographies' plane mappings, mm.
fn transfer_gap(a: &Homography, b: &Homography, image: &[Point2<f64>]) -> f64 {
    image
        .iter()
        .map(|p| (a.to_plane(p).expect("finite") - b.to_plane(p).expect("finite")).norm())
        .fold(0.0, f64::max)
}

/// A similarity `s R p + t` as a 3x3 matrix.
fn similarity(angle: f64, scale: f64, tx: f64, ty: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(
        scale * c,
        -scale * s,
        tx,
        scale * s,
        scale * c,
        ty,
        0.0,
        0.0,
        1.0,
    )
}

fn apply(m: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    let h = m * Vector3::new(p.x, p.y, 1.0);
    Point2::new(h.x / h.z, h.y / h.z)
}

type Estimator = fn(&[Point2<f64>], &[Point2<f64>]) -> spotcal_geometry::Result<Homography>;

fn ml(image: &[Point2<f64>], plane: &[Point2<f64>]) -> spotcal_geometry::Result<Homography> {
    homography::estimate(image, plane).map(|e| e.homography)
}

const ESTIMATORS: [(&str, Estimator); 3] = [
    ("harker", homography::harker),
    ("dlt", homography::dlt),
    ("ml", ml),
];

proptest! {
    #![proptest_config(config())]

    #[test]
    fn exact_recovery_on_noise_free_data(s in scene(4..=50)) {
        for (name, est) in ESTIMATORS {
            let h = est(&s.image, &s.plane).expect("valid configuration");
            let e = rel_err(h.plane_from_image(), s.truth.plane_from_image());
            prop_assert!(e < 1e-9, "{name}: relative error {e:e} at n = {}", s.image.len());
            // And point by point, relative to the 400 mm field.
            let gap = transfer_gap(&h, &s.truth, &s.image);
            prop_assert!(gap < 1e-9 * 400.0, "{name}: transfer gap {gap:e} mm");
        }
    }

    #[test]
    fn invariant_under_similarities_of_either_point_set(
        s in scene(5..=30),
        noise in prop::collection::vec(-1.0..1.0f64, 60),
        img_sim in (0.0..std::f64::consts::TAU, 0.1..10.0f64, -500.0..500.0f64, -500.0..500.0f64),
        pl_sim in (0.0..std::f64::consts::TAU, 0.01..100.0f64, -1e3..1e3f64, -1e3..1e3f64),
    ) {
        // Noisy data: invariance is trivial on exact data.
        let image: Vec<_> = s.image.iter().enumerate()
            .map(|(i, p)| Point2::new(p.x + noise[2 * i], p.y + noise[2 * i + 1]))
            .collect();
        let si = similarity(img_sim.0, img_sim.1, img_sim.2, img_sim.3);
        let sp = similarity(pl_sim.0, pl_sim.1, pl_sim.2, pl_sim.3);
        let image2: Vec<_> = image.iter().map(|p| apply(&si, p)).collect();
        let plane2: Vec<_> = s.plane.iter().map(|p| apply(&sp, p)).collect();
        let sp_inv = sp.try_inverse().expect("similarity");
        for (name, est) in ESTIMATORS {
            let h = est(&image, &s.plane).expect("valid");
            let h2 = est(&image2, &plane2).expect("valid");
            // Map every image point both ways and compare on the original plane.
            let mut gap: f64 = 0.0;
            for (p, p2) in image.iter().zip(&image2) {
                let a = h.to_plane(p).expect("finite");
                let b = apply(&sp_inv, &h2.to_plane(p2).expect("finite"));
                gap = gap.max((a - b).norm());
            }
            prop_assert!(gap < 1e-8 * 400.0, "{name}: gap {gap:e} mm");
        }
    }

    #[test]
    fn ml_with_known_sigma_reports_a_positive_definite_covariance(s in scene(5..=20)) {
        let est = homography::refine_ml(
            &s.truth, &s.image, &s.plane, &MlConfig::default().pixel_sigma(0.5),
        ).expect("valid");
        let cov = est.covariance.expect("sigma given");
        prop_assert!((*cov.image_from_plane()).cholesky().is_some());
        let c = cov.plane_point(&s.image[0], None).expect("finite");
        prop_assert!(c[(0, 0)] > 0.0 && c[(1, 1)] > 0.0 && c.determinant() > 0.0);
    }

    #[test]
    fn unproject_then_project_round_trips_inside_the_image(
        u in 0.0..639.0f64,
        v in 0.0..479.0f64,
        k1 in -0.15..0.15f64,
        k2 in -0.02..0.02f64,
        p1 in -1e-3..1e-3f64,
        p2 in -1e-3..1e-3f64,
        skew in -30.0..30.0f64,
        depth in 10.0..5000.0f64,
    ) {
        let cam = Camera::new(
            Intrinsics::new(543.0, 540.0, skew, 320.0, 240.0).expect("valid"),
            Distortion::from_opencv(&[k1, k2, p1, p2]).expect("valid"),
        ).with_image_size(640, 480);
        let pixel = Point2::new(u, v);
        let ray = cam.unproject(&pixel).expect("inside the image the model is invertible");
        let back = cam.project(&Point3::from(ray * depth)).expect("in front");
        prop_assert!((back - pixel).norm() < 1e-10, "{} px", (back - pixel).norm());
    }
}
