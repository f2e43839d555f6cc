#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `pdtpm/ik`, `pdtpm/dk` (both assembly modes), `pdtpm/calibrate_50` (50 measured poses,
//! IK residuals, 18 parameters).

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_kinematics::calibration::{CalibrationConfig, Measurement, calibrate};
use spotcal_kinematics::{PlanarPose, direct, inverse, nominal};
use spotcal_testkit::pdtpm::perturbed_truth as perturbed;

fn bench(c: &mut Criterion) {
    let g = nominal();
    let pose = PlanarPose::new(12.5, 701.0, 0.1).unwrap();
    let m = inverse(&g, &pose).unwrap().readings;
    c.bench_function("pdtpm/ik", |b| {
        b.iter(|| inverse(std::hint::black_box(&g), std::hint::black_box(&pose)).unwrap())
    });
    c.bench_function("pdtpm/dk", |b| {
        b.iter(|| direct(std::hint::black_box(&g), std::hint::black_box(&m)).unwrap())
    });
    let mut rng = ChaCha8Rng::seed_from_u64(50);
    let truth = perturbed(&mut rng);
    let data: Vec<Measurement> = (0..50)
        .map(|_| {
            let p = PlanarPose::new(
                rng.random_range(-60.0..60.0),
                rng.random_range(640.0..760.0),
                rng.random_range(-0.3..0.3),
            )
            .unwrap();
            let r = inverse(&truth, &p).unwrap().readings;
            Measurement::new([r[0].round(), r[1].round(), r[2].round()], p)
        })
        .collect();
    let cfg = CalibrationConfig::default();
    c.bench_function("pdtpm/calibrate_50", |b| {
        b.iter(|| calibrate(&g, &data, &cfg).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
