#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `handeye/axyb_10`: Dornaika-Horaud closed form + pose-residual refinement (with
//! variance-component weighting and covariance) on 10 noise-free poses (until issue 11
//! this was `laser/handeye_10`).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Rotation3, Translation3, Vector3};
use spotcal_geometry::rotation::EulerZyx;
use spotcal_handeye::{HandEyeConfig, HandEyePose};

fn handeye_poses() -> Vec<HandEyePose> {
    let y = Isometry3::from_parts(
        Translation3::new(100.0, -50.0, 800.0),
        Rotation3::new(Vector3::new(0.3, -2.0, 0.5)).into(),
    );
    let x = Isometry3::from_parts(
        Translation3::new(50.0, -20.0, 70.0),
        EulerZyx::from_degrees(-10.0, -20.0, -45.0)
            .to_rotation()
            .into(),
    );
    (0..10)
        .map(|k| {
            let k = k as f64;
            let b = Isometry3::from_parts(
                Translation3::new(300.0 + 20.0 * k.sin(), 40.0 * k.cos(), 200.0 + 5.0 * k),
                Rotation3::new(Vector3::new(0.2 * k.sin(), 0.25 * (1.3 * k).cos(), 0.1 * k)).into(),
            );
            HandEyePose::new(b, y * b * x)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let he = handeye_poses();
    let hc = HandEyeConfig::default();
    c.bench_function("handeye/axyb_10", |b| {
        b.iter(|| spotcal_handeye::calibrate(&he, &hc).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
