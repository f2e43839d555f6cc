//! `cargo bench -p spotcal-geometry --bench pnp`
//!
//! Group `pnp`: `coplanar/n` (no guess: the homography start and both IPPE poses are
//! refined, the best kept) against `guess/n` (one refinement from a start near the
//! truth, what the solver cost before both tilts were tried), n in {4, 7, 36}.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::nalgebra::{
    Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector2,
};
use spotcal_geometry::pnp::{PnpConfig, solve_pnp};

/// The camera, the true pose, the object points and their noisy pixels.
type Scene = (Camera, Isometry3<f64>, Vec<Point3<f64>>, Vec<Point2<f64>>);

/// A 1024 x 768 camera (f = 2048 px) 800 mm from a plate tilted 20 degrees; n points in
/// a 60 x 40 mm field, 0.05 px noise.
fn scene(n: usize, seed: u64) -> Scene {
    let cam = Camera::new(
        Intrinsics::new(2048.0, 2048.0, 0.0, 511.5, 383.5).unwrap(),
        Distortion::none(),
    );
    let pose = Isometry3::from_parts(
        Translation3::new(10.0, -5.0, 800.0),
        UnitQuaternion::from_euler_angles(20f64.to_radians(), 0.0, 0.3),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.05).unwrap();
    let object: Vec<Point3<f64>> = (0..n)
        .map(|_| {
            Point3::new(
                rng.random_range(-30.0..30.0),
                rng.random_range(-20.0..20.0),
                0.0,
            )
        })
        .collect();
    let pixels = object
        .iter()
        .map(|p| {
            let q = cam.project(&(pose * p)).unwrap();
            q + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng))
        })
        .collect();
    (cam, pose, object, pixels)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("pnp");
    for n in [4, 7, 36] {
        let (cam, pose, object, pixels) = scene(n, 7);
        let near = Isometry3::from_parts(
            Translation3::new(11.0, -4.0, 805.0),
            pose.rotation * UnitQuaternion::from_euler_angles(0.02, -0.01, 0.01),
        );
        let guess = PnpConfig::default().initial_guess(near);
        g.bench_with_input(BenchmarkId::new("coplanar", n), &n, |b, _| {
            b.iter(|| {
                solve_pnp(
                    &cam,
                    black_box(&object),
                    black_box(&pixels),
                    &PnpConfig::default(),
                )
                .unwrap()
            })
        });
        g.bench_with_input(BenchmarkId::new("guess", n), &n, |b, _| {
            b.iter(|| solve_pnp(&cam, black_box(&object), black_box(&pixels), &guess).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
