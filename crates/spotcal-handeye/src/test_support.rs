//! Random robot poses and error measures shared by the unit tests.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

pub(crate) fn random_axis(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A rotation about a random axis by an angle of magnitude in [lo, hi] degrees.
pub(crate) fn random_rotation(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> UnitQuaternion<f64> {
    let sign = if rng.random_range(0.0..1.0) < 0.5 {
        -1.0
    } else {
        1.0
    };
    let angle = sign * rng.random_range(lo..hi).to_radians();
    UnitQuaternion::from_scaled_axis(random_axis(rng) * angle)
}

/// Robot poses with random axes, angles within ±15..±60 deg, random translations.
pub(crate) fn random_robot(rng: &mut ChaCha8Rng, n: usize) -> Vec<Isometry3<f64>> {
    (0..n)
        .map(|_| {
            Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-300.0..300.0),
                    rng.random_range(-300.0..300.0),
                    rng.random_range(300.0..700.0),
                ),
                random_rotation(rng, 15.0, 60.0),
            )
        })
        .collect()
}

/// (rotation error rad, translation error mm) of one transform.
pub(crate) fn error(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let d = truth.inverse() * est;
    (
        d.rotation.angle(),
        (est.translation.vector - truth.translation.vector).norm(),
    )
}
