//! Calibration from several images at known poses (`calibrate_views`) on the exact second
//! renderer (`spotcal_testkit::exact_render`, noise-free, 16 bits): the pooled map is as
//! exact as one image's, a symmetric layout's images are relabelled consistently, and an
//! image at a wrong pose is refused by name.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use spotcal_planar::{
    CalibrationConfig, CalibrationView, LedLayout, PlanarError, PlanarPose, calibrate_views,
    measure,
};
use spotcal_spots::{Detector, DetectorConfig, Frame, Spot};
use spotcal_testkit::exact_render::{PlaneDisc, render};
use spotcal_testkit::planar::numbered_layout;
use spotcal_testkit::planar::small_leds::{H, RADIUS, W, image_from_ff, layout};

fn shoot(layout: &LedLayout, pose: &PlanarPose) -> Vec<Spot> {
    let discs: Vec<PlaneDisc> = layout
        .positions()
        .iter()
        .map(|p| PlaneDisc {
            centre: pose.apply(p),
            radius: RADIUS,
            amplitude: 200.0,
        })
        .collect();
    let px: Vec<u16> = render(W, H, &image_from_ff(20.0, 0.4), &discs, 10.0, 0.9)
        .iter()
        .map(|v| (v * 257.0).round() as u16)
        .collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect(&Frame::gray16(W, H, px).unwrap())
        .unwrap()
}

fn pose(a: f64, b: f64, phi: f64) -> PlanarPose {
    PlanarPose::new(a, b, phi).unwrap()
}

fn views<'a>(spots: &'a [Vec<Spot>], poses: &[PlanarPose]) -> Vec<CalibrationView<'a>> {
    spots
        .iter()
        .zip(poses)
        .map(|(s, &pose)| CalibrationView { spots: s, pose })
        .collect()
}

#[test]
fn several_images_calibrate_and_measure_exactly() {
    let layout = layout();
    let poses = [
        pose(0.0, 0.0, 0.0),
        pose(-45.0, 30.0, 1.5),
        pose(50.0, -35.0, -2.0),
        pose(20.0, 45.0, 3.0),
    ];
    let spots: Vec<Vec<Spot>> = poses.iter().map(|p| shoot(&layout, p)).collect();
    let cal = calibrate_views(
        &views(&spots, &poses),
        &layout,
        &CalibrationConfig::default(),
    )
    .unwrap();
    assert_eq!(cal.views.len(), 4);
    assert_eq!(cal.pose, poses[0]);
    for v in &cal.views {
        assert_eq!(v.identified.len(), 7);
        assert!(v.rms_px < 1e-3, "{v:?}");
    }
    let mut worst = [0.0f64; 2];
    for k in 0..5 {
        let k = f64::from(k);
        let truth = pose(-55.0 + 26.0 * k, 50.0 - 24.0 * k, -2.5 + 1.2 * k);
        let m = measure(&shoot(&layout, &truth), &cal, 0.01).unwrap();
        worst[0] = worst[0]
            .max((m.pose.a - truth.a).abs())
            .max((m.pose.b - truth.b).abs());
        worst[1] = worst[1].max(spotcal_planar::wrap(m.pose.phi - truth.phi).abs());
    }
    eprintln!(
        "4 calibration images, noise-free: worst error {:.3} um, {:.2} urad",
        worst[0] * 1e3,
        worst[1] * 1e6
    );
    // Issue 14's deterministic-error target.
    assert!(worst[0] < 0.5e-3 && worst[1] < 10e-6, "{worst:?}");
}

#[test]
fn a_wrong_pose_is_refused_by_name() {
    let layout = layout();
    let truth = [
        pose(0.0, 0.0, 0.0),
        pose(-45.0, 30.0, 1.5),
        pose(50.0, -35.0, -2.0),
        pose(20.0, 45.0, 3.0),
    ];
    let spots: Vec<Vec<Spot>> = truth.iter().map(|p| shoot(&layout, p)).collect();
    for wrong in 0..4 {
        // 0.2 mm off: about 0.35 px, far above these centres' noise and allowance.
        let mut stated = truth;
        stated[wrong] = pose(stated[wrong].a + 0.2, stated[wrong].b, stated[wrong].phi);
        let e = calibrate_views(
            &views(&spots, &stated),
            &layout,
            &CalibrationConfig::default(),
        )
        .unwrap_err();
        match e {
            PlanarError::InView { view, source } => {
                assert_eq!(view, wrong, "{source}");
                assert!(
                    matches!(*source, PlanarError::ViewMismatch { .. }),
                    "{source}"
                );
            }
            e => panic!("{e}"),
        }
    }
    // No images: refused, not a panic.
    assert!(calibrate_views(&[], &layout, &CalibrationConfig::default()).is_err());
}

/// A layout with a 180-degree rotation and two mirror symmetries: each image alone is
/// identified only up to them, but the known poses of several images fit one map only
/// with the true labelling, so the calibration resolves the symmetry; poses that differ
/// by rotations about the symmetry centre alone do not, and the result says so.
#[test]
fn a_symmetric_layout_is_labelled_consistently() {
    let layout = numbered_layout(
        RADIUS,
        &[
            (-30.0, -15.0),
            (0.0, -15.0),
            (30.0, -15.0),
            (-30.0, 15.0),
            (0.0, 15.0),
            (30.0, 15.0),
        ],
    );
    assert!(!layout.symmetries().is_empty());
    let poses = [
        pose(0.0, 0.0, 0.0),
        pose(-40.0, 25.0, 2.9),
        pose(35.0, -30.0, -0.4),
    ];
    let spots: Vec<Vec<Spot>> = poses.iter().map(|p| shoot(&layout, p)).collect();
    let cal = calibrate_views(
        &views(&spots, &poses),
        &layout,
        &CalibrationConfig::default(),
    )
    .unwrap();
    assert!(!cal.ambiguous);
    assert!(cal.rms_px < 1e-3, "{}", cal.rms_px);
    // The map is the true one: a new pose is measured up to nothing.
    let truth = pose(12.0, -20.0, 1.1);
    let m = measure(&shoot(&layout, &truth), &cal, 0.01).unwrap();
    let err = (m.pose.a - truth.a).abs().max((m.pose.b - truth.b).abs());
    let turned = spotcal_planar::wrap(m.pose.phi - truth.phi).abs();
    // (The measurement itself can only be told up to the symmetry: phi or phi + pi.)
    assert!(err < 1e-3 || turned > 3.0, "{m:?}");
    // Two images a half turn apart about the layout's centre (its origin here): the
    // symmetry maps one onto the other, so nothing breaks it.
    let poses = [pose(0.0, 0.0, 0.0), pose(0.0, 0.0, std::f64::consts::PI)];
    let spots: Vec<Vec<Spot>> = poses.iter().map(|p| shoot(&layout, p)).collect();
    let cal = calibrate_views(
        &views(&spots, &poses),
        &layout,
        &CalibrationConfig::default(),
    )
    .unwrap();
    assert!(cal.ambiguous);
}
