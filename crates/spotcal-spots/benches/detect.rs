//! `cargo bench -p spotcal-spots --bench detect`
//!
//! `detect/1024x768`: the full default detection (background, threshold, components,
//! deblending, disc fits, contours, ellipses) on a 1024 x 768 8-bit frame with 7 LEDs of
//! radius 4-8 px, single thread. Baselines in the same run: `detect/threshold_only`
//! (one pass comparing every pixel to a constant, the floor of any detector) and
//! `detect/imageproc_ccl` (`imageproc::region_labelling::connected_components`, 8-connected,
//! on the pre-thresholded frame: labelling alone, no measurement).
//!
//! `detect/isolated_262k`: 1024 x 1024, 262,144 one-pixel spots (200 DN on 10 DN, at the
//! odd rows and columns: a lattice every other pixel), `min_area(1)`: the spot count at
//! which each spot's measurement must cost its window and nothing more; measured by the
//! default's threads (one per core) and, as `detect/isolated_262k_one_thread`, by one;
//! `detect/isolated_262k_into` reuses one output vector (`Detector::detect_view_into`). The same frames
//! as PNG for the OpenCV baseline: `cargo run --release -p spotcal-spots --example
//! bench_frames -- DIR`, then `tools/opencv_baseline/detect_baseline.py bench DIR`.

// Benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use image::{GrayImage, Luma};
use imageproc::region_labelling::{Connectivity, connected_components};
use spotcal_spots::{Detector, DetectorConfig, FrameView};

#[path = "../examples/frames/mod.rs"]
mod frames;

fn frame() -> Vec<u8> {
    frames::leds_1024x768()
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
    let lattice = frames::lattice_1024();
    let lattice_view = FrameView::new(&lattice, 1024, 1024).expect("sized");
    let d = Detector::new(DetectorConfig::default().min_area(1)).expect("valid");
    assert_eq!(
        d.detect_view(&lattice_view).expect("detects").len(),
        262_144
    );
    g.sample_size(10);
    g.bench_function("isolated_262k", |b| {
        b.iter(|| d.detect_view(black_box(&lattice_view)))
    });
    // The same on one measuring thread: the baseline of the default's threads.
    let d1 = Detector::new(DetectorConfig::default().min_area(1).threads(1)).expect("valid");
    g.bench_function("isolated_262k_one_thread", |b| {
        b.iter(|| d1.detect_view(black_box(&lattice_view)))
    });
    // Into one reused vector, as a loop over a video's frames would.
    let mut spots = Vec::new();
    g.bench_function("isolated_262k_into", |b| {
        b.iter(|| d.detect_view_into(black_box(&lattice_view), &mut spots))
    });
    g.sample_size(100);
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
