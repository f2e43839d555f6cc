#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `camera/calibrate_15x70`: `calibrate_points` on 15 views of 70 circles (k1 k2, no
//! cross-validation): Zhang's closed form, the outlier pass and the bundle adjustments.
//! `camera/calibrate_15x70_auto`: the same with `--model auto` (four models, each
//! cross-validated over the 15 views).
//! OpenCV's `calibrateCamera` on the same points: `tools/opencv_baseline/
//! calibrate_baseline.py` on the output of `cargo run --release -p spotcal-camera
//! --example dump_points`.

use criterion::{Criterion, criterion_group, criterion_main};
use spotcal_camera::{CalibrationConfig, DistortionModel, Target, calibrate_points};

#[path = "support/data.rs"]
mod data;

fn bench(c: &mut Criterion) {
    let (points, radius, views) = data::data();
    let mut target = Target::circle_grid(7, 10, 25.0, 7.0).unwrap();
    target.points = points;
    target.radius = radius;
    let config = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    c.bench_function("camera/calibrate_15x70", |b| {
        b.iter(|| calibrate_points(&views, &target, [data::W, data::H], &config).unwrap())
    });
    // What `spotcal camera calibrate` does by default: every model cross-validated
    // (leave one view out), the best kept.
    let auto = CalibrationConfig::default().auto_model();
    c.bench_function("camera/calibrate_15x70_auto", |b| {
        b.iter(|| calibrate_points(&views, &target, [data::W, data::H], &auto).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
