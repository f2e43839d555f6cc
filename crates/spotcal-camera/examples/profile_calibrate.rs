//! Runs the `camera/calibrate_15x70` bench's calibration 20 times (for a profiler); with
//! the argument `auto`, that of `camera/calibrate_15x70_auto`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../benches/support/data.rs"]
mod data;

use spotcal_camera::{CalibrationConfig, DistortionModel, Target, calibrate_points};

fn main() {
    let (points, radius, views) = data::data();
    let mut target = Target::circle_grid(7, 10, 25.0, 7.0).unwrap();
    target.points = points;
    target.radius = radius;
    // `profile_calibrate auto`: the default `--model auto` (every model cross-validated).
    let config = if std::env::args().nth(1).as_deref() == Some("auto") {
        CalibrationConfig::default().auto_model()
    } else {
        CalibrationConfig::default()
            .model(DistortionModel::K1K2)
            .cross_validate(false)
    };
    for _ in 0..20 {
        std::hint::black_box(
            calibrate_points(&views, &target, [data::W, data::H], &config).unwrap(),
        );
    }
}
