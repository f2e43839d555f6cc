#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `render/1024x768_7discs`: a noisy 8-bit-range frame of seven blurred discs
//! (radius 8-14 px) with `render`; `render/ideal_1024x768_7discs`: the expected image
//! alone. (Until issue 11 this was a timed unit test that printed its figures.)
//! `render/ideal_plane_7leds` and `render/ideal_plane_7leds_lens`: the expected image of
//! issue 14's plate (seven LEDs of 4.4 px radius, 20 degrees of tilt, PSF 0.9 px), without
//! and through an (undistorting) lens.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, Point2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_render::{Disc, PlaneDisc, SpotScene, render, render_ideal};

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

/// Issue 14's plate: f = 1350 px at 760 mm, tilted 20 degrees and rolled 0.4 rad, seven
/// LEDs of 2.5 mm radius.
fn plate(lens: bool) -> SpotScene {
    let k = Matrix3::new(1350.0, 0.0, 639.5, 0.0, 1350.0, 511.5, 0.0, 0.0, 1.0);
    let (t, roll) = (20f64.to_radians(), 0.4f64);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
    let rz = Matrix3::new(
        roll.cos(),
        -roll.sin(),
        0.0,
        roll.sin(),
        roll.cos(),
        0.0,
        0.0,
        0.0,
        1.0,
    );
    let r = rx * rz;
    let h = k * Matrix3::from_columns(&[
        r.column(0).into(),
        r.column(1).into(),
        Vector3::new(0.0, 0.0, 760.0),
    ]);
    let mut scene = SpotScene::new(1280, 1024)
        .image_from_plane(h)
        .background(10.0)
        .blur_sigma(0.9);
    if lens {
        let ki = Intrinsics::new(1350.0, 1350.0, 0.0, 639.5, 511.5).unwrap();
        scene = scene.lens(Camera::new(ki, Distortion::none()));
    }
    for (x, y) in [
        (0.0, 0.0),
        (42.0, 3.0),
        (-5.0, 38.0),
        (30.0, 47.0),
        (55.0, 30.0),
        (18.0, 20.0),
        (-30.0, 22.0),
    ] {
        scene = scene.plane_disc(PlaneDisc {
            centre: Point2::new(x, y),
            radius: 2.5,
            amplitude: 200.0,
        });
    }
    scene
}

fn bench(c: &mut Criterion) {
    let plain = plate(false);
    c.bench_function("render/ideal_plane_7leds", |b| {
        b.iter(|| render_ideal(&plain).unwrap())
    });
    let lens = plate(true);
    c.bench_function("render/ideal_plane_7leds_lens", |b| {
        b.iter(|| render_ideal(&lens).unwrap())
    });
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
