//! Planar pose through a distorting lens: rendered with `render-leds`' forward model
//! (Brown-Conrady k1 = -0.2, k2 = 0.05 at the paper's scale), calibrated and measured with
//! the known intrinsics (centres and contours undistorted first), and without them.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal::geometry::camera::Distortion;
use spotcal::planar::{CalibrationConfig, PlanarPose, calibrate, measure};
use spotcal::spots::{Detector, DetectorConfig, FrameView};
use spotcal_tools::led_scene::LedCamera;
use spotcal_tools::planar_study::study_layout;

fn spots(cam: &LedCamera, pose: &PlanarPose, rng: &mut ChaCha8Rng) -> Vec<spotcal::spots::Spot> {
    let layout = study_layout().unwrap();
    let px: Vec<u8> = cam
        .render(&layout, pose, &[], 0, rng)
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect_view(&FrameView::new(&px, cam.width as usize, cam.height as usize).unwrap())
        .unwrap()
}

#[test]
fn known_intrinsics_remove_the_distortion() {
    let mut cam = LedCamera::default();
    cam.distortion = Distortion::from_opencv(&[-0.2, 0.05, 0.0, 0.0]).unwrap();
    let layout = study_layout().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0).unwrap();
    let cal_spots = spots(&cam, &cal_pose, &mut rng);
    let with = calibrate(
        &cal_spots,
        &layout,
        cal_pose,
        &CalibrationConfig::default().camera(cam.camera().unwrap()),
    )
    .unwrap();
    let without = calibrate(&cal_spots, &layout, cal_pose, &CalibrationConfig::default()).unwrap();
    let (mut e_with, mut e_without) = (Vec::new(), Vec::new());
    for _ in 0..8 {
        let truth = PlanarPose::new(
            rng.random_range(-40.0..40.0),
            720.0 + rng.random_range(-40.0..40.0),
            rng.random_range(-0.5..0.5),
        )
        .unwrap();
        let s = spots(&cam, &truth, &mut rng);
        for (cal, out) in [(&with, &mut e_with), (&without, &mut e_without)] {
            let m = measure(&s, cal, 0.01).unwrap();
            out.push([
                (m.pose.a - truth.a).abs(),
                (m.pose.b - truth.b).abs(),
                (m.pose.phi - truth.phi).abs(),
            ]);
        }
    }
    let stat = |e: &Vec<[f64; 3]>, k: usize| {
        let mean = e.iter().map(|x| x[k]).sum::<f64>() / e.len() as f64;
        let max = e.iter().map(|x| x[k]).fold(0.0, f64::max);
        (mean, max)
    };
    for (k, name) in ["a", "b", "phi"].iter().enumerate() {
        let (mw, xw) = stat(&e_with, k);
        let (mo, xo) = stat(&e_without, k);
        eprintln!(
            "{name}: with intrinsics mean {mw:.2e} max {xw:.2e}; without mean {mo:.2e} max {xo:.2e}"
        );
    }
    let (ma, xa) = stat(&e_with, 0);
    let (mb, xb) = stat(&e_with, 1);
    let (mp, xp) = stat(&e_with, 2);
    assert!(
        ma <= 0.005 && mb <= 0.005 && xa <= 0.02 && xb <= 0.02,
        "position errors with intrinsics"
    );
    assert!(mp <= 5e-5 && xp <= 2e-4, "angle errors with intrinsics");
    // Ignoring the distortion is measurably worse.
    assert!(stat(&e_without, 0).1.max(stat(&e_without, 1).1) > 2.0 * xa.max(xb));
}
