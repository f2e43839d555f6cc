//! `cargo bench -p spotcal-planar --bench measure`
//!
//! `planar/measure_1024x768`: one frame of pose tracking: spot detection (default
//! configuration), identification on the plane and the pose with its covariance, for the
//! paper-scale scene of the end-to-end tests (7 LEDs of 3 mm, camera tilted 20 degrees).
//! `planar/measure_only`: identification and pose from already detected spots;
//! `planar/measure_5k_strays`: the same among 5000 stray spots.

// Benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_planar::{CalibrationConfig, LedLayout, PlanarPose, calibrate, measure};
use spotcal_render::{PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView, Spot};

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
    // The plate among 5000 detected stray spots (a frame full of reflections): the
    // identification's spatial index keeps it near the cost of the plate alone.
    let crowd = with_strays(&spots, 5000, 3);
    g.bench_function("measure_5k_strays", |b| {
        b.iter(|| measure(black_box(&crowd), &cal, 0.01).unwrap())
    });
    g.finish();
}

/// `spots` plus `n` strays: copies of the plate's spots moved to random places of a
/// 1024 x 768 frame (at least 20 px from every plate LED, so that the plate stays
/// measurable).
fn with_strays(spots: &[Spot], n: usize, seed: u64) -> Vec<Spot> {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = spots.to_vec();
    while out.len() < spots.len() + n {
        let mut s = spots[rng.random_range(0..spots.len())].clone();
        let c = nalgebra::Point2::new(rng.random_range(0.0..1024.0), rng.random_range(0.0..768.0));
        if spots.iter().any(|p| (p.centre - c).norm() < 20.0) {
            continue;
        }
        let d = c - s.centre;
        s.centre = c;
        s.centroid += d;
        for p in &mut s.contour {
            *p += d;
        }
        if let Some(e) = &mut s.ellipse {
            e.centre += d;
        }
        out.push(s);
    }
    out
}

criterion_group!(benches, bench);
criterion_main!(benches);
