//! The centre-ML method under strong perspective: large LEDs close to a tilted camera
//! (6 mm discs at 350 mm, 35 degrees, f = 1350 px: discs of ~23 px radius whose image
//! centres lie up to 0.4 px from the images of their centres, by an amount that changes
//! across the plate). Blob centres are the images' centres of the discs; a homography
//! fitted to them and poses mapped through it are off by tens of micrometres away from
//! the calibration pose (57 um before the bias was modelled), unless each centre is
//! corrected by the bias the map predicts. Noise-free renders, so what is left is the
//! method's deterministic error.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_planar::{
    CalibrationConfig, CalibrationMethod, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal_render::{PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, Frame, Spot};
use spotcal_testkit::planar::numbered_layout;

const RADIUS: f64 = 6.0;
const W: usize = 1280;
const H: usize = 1024;

fn layout() -> LedLayout {
    numbered_layout(
        RADIUS,
        &[
            (0.0, 0.0),
            (60.0, 5.0),
            (-8.0, 55.0),
            (45.0, 62.0),
            (70.0, 40.0),
            (25.0, 28.0),
            (-40.0, 30.0),
        ],
    )
}

/// `image_from_ff`: f = 1350 px, the plate 350 mm away, tilted 35 degrees about x.
fn image_from_ff() -> Matrix3<f64> {
    let k = Matrix3::new(1350.0, 0.0, 639.5, 0.0, 1350.0, 511.5, 0.0, 0.0, 1.0);
    let t = 35f64.to_radians();
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
    k * Matrix3::from_columns(&[
        r.column(0).into(),
        r.column(1).into(),
        Vector3::new(-15.0, -25.0, 350.0),
    ])
}

fn shoot(layout: &LedLayout, pose: &PlanarPose) -> Vec<Spot> {
    let mut scene = SpotScene::new(W as u32, H as u32)
        .image_from_plane(image_from_ff())
        .background(10.0)
        .blur_sigma(0.9)
        .noise_sigma(0.0)
        .max_value(1e9);
    for p in layout.positions() {
        scene = scene.plane_disc(PlaneDisc {
            centre: pose.apply(&p),
            radius: RADIUS,
            amplitude: 200.0,
        });
    }
    // 16 bits: no visible quantisation.
    let px: Vec<u16> = render(&scene, &mut ChaCha8Rng::seed_from_u64(1))
        .unwrap()
        .iter()
        .map(|v| (v * 257.0).round() as u16)
        .collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect(&Frame::gray16(W, H, px).unwrap())
        .unwrap()
}

#[test]
fn centre_ml_models_the_perspective_bias() {
    let layout = layout();
    let cal_pose = PlanarPose::new(0.0, 0.0, 0.0).unwrap();
    let cfg = CalibrationConfig::default().method(CalibrationMethod::CentreMl);
    let cal = calibrate(&shoot(&layout, &cal_pose), &layout, cal_pose, &cfg).unwrap();
    let mut worst = 0.0f64;
    for k in 0..8 {
        let k = f64::from(k);
        let pose = PlanarPose::new(-30.0 + 8.0 * k, 25.0 - 6.0 * k, -1.0 + 0.3 * k).unwrap();
        let m = measure(&shoot(&layout, &pose), &cal, 0.01).unwrap();
        worst = worst.max((m.pose.a - pose.a).abs().max((m.pose.b - pose.b).abs()));
    }
    eprintln!(
        "centre-ml under strong perspective: calibration rms {:.4} px, worst pose error {:.2} um",
        cal.rms_px,
        worst * 1e3
    );
    // Measured 0.60 um (57 um without the bias model); the model's own residual is
    // 0.001 px.
    assert!(worst < 1.5e-3, "worst pose error {worst} mm");
    assert!(cal.rms_px < 0.005, "calibration rms {} px", cal.rms_px);
}
