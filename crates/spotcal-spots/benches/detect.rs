//! `cargo bench -p spotcal-spots --bench detect`
//!
//! `detect/1024x768`: the full default detection (background, threshold, components,
//! deblending, disc fits, contours, ellipses) on a 1024 x 768 8-bit frame with 7 LEDs of
//! radius 4-8 px, single thread. Baselines in the same run: `detect/threshold_only`
//! (one pass comparing every pixel to a constant, the floor of any detector) and
//! `detect/imageproc_ccl` (`imageproc::region_labelling::connected_components`, 8-connected,
//! on the pre-thresholded frame: labelling alone, no measurement).

// Benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use image::{GrayImage, Luma};
use imageproc::region_labelling::{Connectivity, connected_components};
use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_render::{Disc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView};

fn frame() -> Vec<u8> {
    let leds = [
        (200.3, 150.7, 6.0),
        (420.8, 180.2, 5.0),
        (610.5, 140.9, 7.0),
        (300.1, 400.4, 4.0),
        (520.6, 420.3, 8.0),
        (760.2, 380.8, 6.5),
        (880.9, 600.1, 5.5),
    ];
    let mut scene = SpotScene::new(1024, 768);
    for (x, y, r) in leds {
        scene = scene.disc(Disc {
            centre: Point2::new(x, y),
            radius: r,
            amplitude: 208.0,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    render(&scene, &mut rng)
        .expect("valid scene")
        .iter()
        .map(|&v| v as u8)
        .collect()
}

fn bench(c: &mut Criterion) {
    let img = frame();
    let view = FrameView::new(&img, 1024, 768).expect("sized");
    let detector = Detector::new(DetectorConfig::default()).expect("valid");
    assert_eq!(detector.detect_view(&view).expect("detects").len(), 7);
    let mut g = c.benchmark_group("detect");
    g.bench_function("1024x768", |b| {
        b.iter(|| detector.detect_view(black_box(&view)))
    });
    for (name, cfg) in [
        ("no_deblend", DetectorConfig::default().deblend(false)),
        ("no_contours", DetectorConfig::default().contours(false)),
        (
            "centroid_only",
            DetectorConfig::default().centre(spotcal_spots::CentreChoice::Centroid),
        ),
        (
            "bare",
            DetectorConfig::default()
                .deblend(false)
                .contours(false)
                .centre(spotcal_spots::CentreChoice::Centroid),
        ),
    ] {
        let d = Detector::new(cfg).expect("valid");
        g.bench_function(name, |b| b.iter(|| d.detect_view(black_box(&view))));
    }
    g.bench_function("background", |b| {
        b.iter(|| spotcal_spots::Background::estimate(black_box(&view), 64, 8))
    });
    g.bench_function("threshold_only", |b| {
        b.iter(|| black_box(&img).iter().filter(|&&v| v > 20).count())
    });
    let binary = GrayImage::from_fn(1024, 768, |x, y| {
        Luma([if img[(y * 1024 + x) as usize] > 20 {
            255
        } else {
            0
        }])
    });
    g.bench_function("imageproc_ccl", |b| {
        b.iter(|| connected_components(black_box(&binary), Connectivity::Eight, Luma([0u8])))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
