//! `cargo bench -p spotcal-planar --bench measure`
//!
//! `planar/measure_1024x768`: one frame of pose tracking: spot detection (default
//! configuration), identification on the plane and the pose with its covariance, for the
//! paper-scale scene of the end-to-end tests (7 LEDs of 3 mm, camera tilted 20 degrees).
//! `planar/measure_only`: identification and pose from already detected spots.

// Benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_planar::{CalibrationConfig, LedLayout, PlanarPose, calibrate, measure};
use spotcal_render::{PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView};

use spotcal_testkit::planar as common;

fn layout() -> LedLayout {
    common::layout(3.0)
}

fn frame(pose: &PlanarPose, seed: u64) -> Vec<u8> {
    let mut scene = SpotScene::new(1024, 768).image_from_plane(common::image_from_ff(20.0));
    for l in layout().leds() {
        scene = scene.plane_disc(PlaneDisc {
            centre: pose.apply(&l.position),
            radius: 3.0,
            amplitude: 208.0,
        });
    }
    render(&scene, &mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect()
}

fn bench(c: &mut Criterion) {
    let det = Detector::new(DetectorConfig::default()).unwrap();
    let cal_img = frame(&PlanarPose::new(0.0, 690.0, 0.0).unwrap(), 1);
    let cal_spots = det
        .detect_view(&FrameView::new(&cal_img, 1024, 768).unwrap())
        .unwrap();
    let cal = calibrate(
        &cal_spots,
        &layout(),
        PlanarPose::new(0.0, 690.0, 0.0).unwrap(),
        &CalibrationConfig::default(),
    )
    .unwrap();
    let img = frame(&PlanarPose::new(-12.5, 701.0, 0.25).unwrap(), 2);
    let view = FrameView::new(&img, 1024, 768).unwrap();
    let spots = det.detect_view(&view).unwrap();
    let mut g = c.benchmark_group("planar");
    g.bench_function("measure_1024x768", |b| {
        b.iter(|| {
            let s = det.detect_view(black_box(&view)).unwrap();
            measure(&s, &cal, 0.01).unwrap()
        })
    });
    g.bench_function("measure_only", |b| {
        b.iter(|| measure(black_box(&spots), &cal, 0.01).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
