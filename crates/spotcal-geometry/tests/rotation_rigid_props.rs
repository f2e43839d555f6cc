//! Property tests for `rotation` and `rigid`. Every input is valid by construction: angles
//! are drawn inside their ranges, axes on the sphere from two angles, and point sets
//! always contain three non-collinear anchors scaled to the box.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{
    Isometry2, Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3,
};
use proptest::prelude::*;
use spotcal_geometry::rigid::{fit_rigid_2d, fit_rigid_3d_horn, fit_rigid_3d_svd};
use spotcal_geometry::rotation::{
    EulerZyx, quaternion_from_rotation, rotation_from_quaternion, rotation_from_rotation_vector,
    rotation_vector_from_rotation,
};
use std::f64::consts::PI;

const BOX: f64 = 100.0;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        ..ProptestConfig::default()
    }
}

/// A unit axis on the sphere from polar angle in [0, pi] and azimuth in [0, 2 pi).
fn axis() -> impl Strategy<Value = Vector3<f64>> {
    (0.0..=PI, 0.0..(2.0 * PI)).prop_map(|(polar, azimuth)| {
        Vector3::new(
            polar.sin() * azimuth.cos(),
            polar.sin() * azimuth.sin(),
            polar.cos(),
        )
    })
}

/// Any rotation: axis on the sphere, angle in [0, pi].
fn rotation() -> impl Strategy<Value = Rotation3<f64>> {
    (axis(), 0.0..=PI).prop_map(|(a, angle)| Rotation3::from_scaled_axis(a * angle))
}

fn isometry3() -> impl Strategy<Value = Isometry3<f64>> {
    (rotation(), prop::array::uniform3(-10.0 * BOX..10.0 * BOX)).prop_map(|(r, t)| {
        Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    })
}

/// 3..30 points in the box, always including three non-collinear anchors spanning it.
fn cloud3() -> impl Strategy<Value = Vec<Point3<f64>>> {
    prop::collection::vec(prop::array::uniform3(-BOX..BOX), 0..28).prop_map(|raw| {
        let mut pts = vec![
            Point3::new(BOX, 0.0, 0.0),
            Point3::new(0.0, BOX, 0.0),
            Point3::new(0.0, 0.0, BOX),
        ];
        pts.extend(raw.into_iter().map(|c| Point3::new(c[0], c[1], c[2])));
        pts
    })
}

/// 2..30 points in the square, always including two distinct anchors.
fn cloud2() -> impl Strategy<Value = Vec<Point2<f64>>> {
    prop::collection::vec(prop::array::uniform2(-BOX..BOX), 0..28).prop_map(|raw| {
        let mut pts = vec![Point2::new(BOX, 0.0), Point2::new(0.0, BOX)];
        pts.extend(raw.into_iter().map(|c| Point2::new(c[0], c[1])));
        pts
    })
}

/// A fitting problem: source cloud, true motion, noisy destination and weights.
#[derive(Debug, Clone)]
struct NoisyProblem {
    src: Vec<Point3<f64>>,
    dst: Vec<Point3<f64>>,
    weights: Vec<f64>,
}

/// A cloud, a motion, per-point noise (each coordinate up to 1% of the box) and weights
/// in [0.1, 10].
fn noisy_problem() -> impl Strategy<Value = NoisyProblem> {
    (cloud3(), isometry3(), 0.0..0.01 * BOX).prop_flat_map(|(src, m, sigma)| {
        let n = src.len();
        (
            prop::collection::vec(prop::array::uniform3(-1.0..1.0), n),
            prop::collection::vec(0.1..10.0, n),
        )
            .prop_map(move |(noise, weights)| {
                let dst = src
                    .iter()
                    .zip(noise)
                    .map(|(p, c)| m * p + Vector3::new(c[0], c[1], c[2]) * sigma)
                    .collect();
                NoisyProblem {
                    src: src.clone(),
                    dst,
                    weights,
                }
            })
    })
}

/// |a - b| modulo 2 pi: -pi and pi are the same angle.
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

fn rot_dist(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    (a.to_rotation_matrix().matrix() - b.to_rotation_matrix().matrix()).norm()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn euler_round_trip(theta in -PI..PI, phi in -1.5..1.5f64, psi in -PI..PI) {
        let e = EulerZyx::new(theta, phi, psi);
        let back = EulerZyx::from_rotation(&e.to_rotation());
        prop_assert!(angle_diff(back.theta, theta) < 1e-12, "{e:?} -> {back:?}");
        prop_assert!((back.phi - phi).abs() < 1e-12, "{e:?} -> {back:?}");
        prop_assert!(angle_diff(back.psi, psi) < 1e-12, "{e:?} -> {back:?}");
        for a in [back.theta, back.psi] {
            prop_assert!(a > -PI && a <= PI);
        }
    }

    #[test]
    fn matrix_quaternion_matrix(r in rotation()) {
        let q = quaternion_from_rotation(&r);
        prop_assert!(q.scalar() >= 0.0);
        let back = rotation_from_quaternion(&q);
        prop_assert!((back.matrix() - r.matrix()).norm() < 1e-12);
    }

    #[test]
    fn matrix_rotation_vector_matrix(a in axis(), angle in 0.0..=(PI - 1e-6)) {
        let v = a * angle;
        let r = rotation_from_rotation_vector(&v);
        let back_v = rotation_vector_from_rotation(&r);
        prop_assert!((back_v - v).norm() < 1e-12, "{v:?} -> {back_v:?}");
        let back = rotation_from_rotation_vector(&back_v);
        prop_assert!((back.matrix() - r.matrix()).norm() < 1e-12);
    }

    #[test]
    fn horn_and_kabsch_agree(pb in noisy_problem()) {
        let (src, dst, w) = (&pb.src, &pb.dst, &pb.weights);
        let k = fit_rigid_3d_svd(src, dst, Some(w));
        let h = fit_rigid_3d_horn(src, dst, Some(w));
        prop_assert!(k.is_ok() && h.is_ok(), "{k:?} {h:?}");
        if let (Ok(k), Ok(h)) = (k, h) {
            prop_assert!(rot_dist(&k.dst_from_src.rotation, &h.dst_from_src.rotation) < 1e-9);
            let dt = (k.dst_from_src.translation.vector - h.dst_from_src.translation.vector).norm();
            let scale = k.dst_from_src.translation.vector.norm().max(BOX);
            prop_assert!(dt < 1e-9 * scale, "dt {dt}");
            prop_assert!((k.rms - h.rms).abs() < 1e-9 * BOX);
        }
    }

    #[test]
    fn exact_recovery_3d(src in cloud3(), m in isometry3()) {
        let dst: Vec<_> = src.iter().map(|p| m * p).collect();
        for fit in [fit_rigid_3d_svd, fit_rigid_3d_horn] {
            let f = fit(&src, &dst, None);
            prop_assert!(f.is_ok(), "{f:?}");
            if let Ok(f) = f {
                prop_assert!(rot_dist(&f.dst_from_src.rotation, &m.rotation) < 1e-10);
                let dt = (f.dst_from_src.translation.vector - m.translation.vector).norm();
                prop_assert!(dt < 1e-10 * m.translation.vector.norm().max(BOX), "dt {dt}");
            }
        }
    }

    #[test]
    fn exact_recovery_2d(
        src in cloud2(),
        angle in -PI..PI,
        t in prop::array::uniform2(-10.0 * BOX..10.0 * BOX),
    ) {
        let m = Isometry2::new(Vector2::new(t[0], t[1]), angle);
        let dst: Vec<_> = src.iter().map(|p| m * p).collect();
        let f = fit_rigid_2d(&src, &dst, None);
        prop_assert!(f.is_ok(), "{f:?}");
        if let Ok(f) = f {
            let da = (f.dst_from_src.rotation / m.rotation).angle().abs();
            prop_assert!(da < 1e-10);
            let dt = (f.dst_from_src.translation.vector - m.translation.vector).norm();
            prop_assert!(dt < 1e-10 * m.translation.vector.norm().max(BOX), "dt {dt}");
        }
    }

    #[test]
    fn coordinate_change_invariance(pb in noisy_problem(), q in isometry3()) {
        let (src, dst, w) = (&pb.src, &pb.dst, &pb.weights);
        // src' = q * src, so the fit of (src', dst) must be dst_from_src * q^-1.
        let moved: Vec<_> = src.iter().map(|p| q * p).collect();
        for fit in [fit_rigid_3d_svd, fit_rigid_3d_horn] {
            let (a, b) = (fit(src, dst, Some(w)), fit(&moved, dst, Some(w)));
            prop_assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
            if let (Ok(a), Ok(b)) = (a, b) {
                let expected = a.dst_from_src * q.inverse();
                prop_assert!(rot_dist(&b.dst_from_src.rotation, &expected.rotation) < 1e-9);
                let dt = (b.dst_from_src.translation.vector - expected.translation.vector).norm();
                prop_assert!(dt < 1e-9 * expected.translation.vector.norm().max(10.0 * BOX), "dt {dt}");
                prop_assert!((a.rms - b.rms).abs() < 1e-9 * BOX);
            }
        }
    }

    #[test]
    fn fits_are_proper_rotations(pb in noisy_problem()) {
        // A mirror image of a noisy rigid image: the fit must still be a proper rotation.
        let mirrored: Vec<_> = pb.dst.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        if let Ok(f) = fit_rigid_3d_svd(&pb.src, &mirrored, Some(&pb.weights)) {
            let det = f.dst_from_src.rotation.to_rotation_matrix().matrix().determinant();
            prop_assert!((det - 1.0).abs() < 1e-12);
        }
    }
}
