//! `cargo bench -p spotcal-geometry --bench homography`
//!
//! Group `homography`: `harker` (closed form), `dlt` (normalised DLT), `ml` (the full
//! default estimate: Harker, then ML refinement), each at n in {4, 7, 10, 50}.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::homography;
use spotcal_geometry::nalgebra::{
    Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3,
};

/// A 1024 x 768 camera 1 m from a plane tilted 30 degrees; n points in a 400 mm field,
/// 0.5 px noise.
fn scene(n: usize, seed: u64) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
    let cam = Camera::new(
        Intrinsics::new(1100.0, 1100.0, 0.0, 511.5, 383.5).expect("valid intrinsics"),
        Distortion::none(),
    );
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1000.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians()),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.5).expect("valid sigma");
    let mut image = Vec::new();
    let mut plane = Vec::new();
    for _ in 0..n {
        let q = Point2::new(
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
        );
        let p = cam
            .project(&(pose * Point3::new(q.x, q.y, 0.0)))
            .expect("in front of the camera");
        image.push(Point2::new(
            p.x + noise.sample(&mut rng),
            p.y + noise.sample(&mut rng),
        ));
        plane.push(q);
    }
    (image, plane)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("homography");
    for n in [4usize, 7, 10, 50] {
        let (image, plane) = scene(n, n as u64);
        group.bench_with_input(BenchmarkId::new("harker", n), &n, |b, _| {
            b.iter(|| homography::harker(black_box(&image), black_box(&plane)))
        });
        group.bench_with_input(BenchmarkId::new("dlt", n), &n, |b, _| {
            b.iter(|| homography::dlt(black_box(&image), black_box(&plane)))
        });
        group.bench_with_input(BenchmarkId::new("ml", n), &n, |b, _| {
            b.iter(|| homography::estimate(black_box(&image), black_box(&plane)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
