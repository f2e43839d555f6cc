#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The demo on a small configuration: its tables come from the computation and agree
//! with the simulation's truth.

use spotcal_tools::demo::{DemoConfig, format, run};

#[test]
fn small_demo_recovers_the_truth() {
    let out = std::env::temp_dir().join(format!("spotcal-demo-test-{}", std::process::id()));
    let mut cfg = DemoConfig::default();
    cfg.poses = 14;
    cfg.held_out = 8;
    cfg.images = false;
    cfg.progress = false;
    let r = run(&cfg, &out).unwrap();
    // Camera-measured poses: micrometres.
    assert!(
        r.pose_measurement.a[0] < 0.01 && r.pose_measurement.b[0] < 0.01,
        "{:?}",
        r.pose_measurement
    );
    // Kinematic calibration: the held-out DK error falls by more than 20x.
    assert_eq!(r.identifiable, 18);
    assert!(
        r.before.a[1].hypot(r.before.b[1]) > 20.0 * r.after.a[1].hypot(r.after.b[1]),
        "{:?} {:?}",
        r.before,
        r.after
    );
    assert!(r.before.phi[1] > 20.0 * r.after.phi[1]);
    // Laser: every refined parameter within 5 reported sigmas of the truth.
    assert_eq!(r.laser.len(), 13);
    for l in &r.laser {
        assert!(
            (l.refined - l.truth).abs() <= 5.0 * l.std + 1e-9,
            "{}: {} vs {} (sigma {})",
            l.name,
            l.refined,
            l.truth,
            l.std
        );
    }
    assert!(r.laser_rms_px > 0.3 && r.laser_rms_px < 1.0);
    // The printed tables are these numbers.
    let text = format(&r);
    assert!(text.contains(&format!("{:.4}", r.after.a[1])));
    for l in &r.laser {
        assert!(text.contains(&format!("{:.3}", l.refined)), "{}", l.name);
    }
    for f in &r.files {
        assert!(f.exists(), "{}", f.display());
    }
    // And the files hold the same results.
    let cal = spotcal::io::read_geometry(&out.join("pdtpm_calibrated.json")).unwrap();
    let truth = spotcal::io::read_geometry(&out.join("pdtpm_truth.json")).unwrap();
    let p = spotcal::kinematics::PlanarPose::new(10.0, 700.0, 0.1).unwrap();
    let m = spotcal::kinematics::inverse(&truth, &p).unwrap().readings;
    let e = spotcal::kinematics::direct_nearest(&cal, &m, &p)
        .unwrap()
        .unwrap();
    assert!((e.a - p.a).hypot(e.b - p.b) < 0.02);
}
