#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `render/1024x768_7discs`: a noisy 8-bit-range frame of seven blurred discs
//! (radius 8-14 px) with `render`; `render/ideal_1024x768_7discs`: the expected image
//! alone. (Until issue 11 this was a timed unit test that printed its figures.)

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_render::{Disc, SpotScene, render, render_ideal};

fn scene() -> SpotScene {
    let mut scene = SpotScene::new(1024, 768);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for k in 0..7 {
        scene = scene.disc(Disc {
            centre: Point2::new(
                100.0 + 130.0 * k as f64 + rng.random_range(0.0..1.0),
                200.0 + 50.0 * k as f64 + rng.random_range(0.0..1.0),
            ),
            radius: 8.0 + k as f64,
            amplitude: 150.0,
        });
    }
    scene
}

fn bench(c: &mut Criterion) {
    let s = scene();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    c.bench_function("render/1024x768_7discs", |b| {
        b.iter(|| render(&s, &mut rng).unwrap())
    });
    c.bench_function("render/ideal_1024x768_7discs", |b| {
        b.iter(|| render_ideal(&s).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
