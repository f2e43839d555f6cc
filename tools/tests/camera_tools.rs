//! `spotcal-tools camera-renders` (input for `spotcal camera calibrate`) and the argument
//! checks of `camera-renders` and `study-camera`.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use spotcal::camera::{CalibrationConfig, DistortionModel, calibrate};
use spotcal::spots::{Detector, DetectorConfig, Polarity, Spot};

fn tools(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spotcal-tools"))
        .args(args)
        .output()
        .unwrap()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "spotcal-tools-camera-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn renders(out: &Path, views: &str) {
    let o = tools(&[
        "camera-renders",
        "--views",
        views,
        "--seed",
        "5",
        "--tilt-min",
        "25",
        "--tilt-max",
        "45",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn camera_renders_are_calibration_input_with_their_truth() {
    let out = dir("renders");
    renders(&out, "3");
    let names = ["view-001.png", "view-002.png", "view-003.png"];
    for f in names.iter().chain(&["target.json", "truth.json"]) {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(!out.join("view-004.png").exists());
    // The truth is a valid intrinsics file: the true camera.
    let cam = spotcal::io::read_intrinsics(&out.join("truth.json")).unwrap();
    let k = cam.intrinsics;
    assert_eq!([k.fu, k.fv, k.u0, k.v0], [1100.0, 1100.0, 641.3, 478.2]);
    assert_eq!(cam.distortion.to_opencv(), [-0.2, 0.08, 0.0, 0.0, 0.0]);
    assert_eq!(cam.image_size, Some([1280, 960]));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let views = truth["views"].as_array().unwrap();
    assert_eq!(views.len(), 3);
    for (v, name) in views.iter().zip(names) {
        assert_eq!(v["image"], name);
        let tilt = v["tilt_deg"].as_f64().unwrap();
        assert!((25.0..=45.0).contains(&tilt), "{tilt}");
        assert_eq!(
            v["camera_from_target"]["translation"]
                .as_array()
                .unwrap()
                .len(),
            3
        );
    }
    // The target file is the bright 10 x 7 grid.
    let target = spotcal::io::read_target(&out.join("target.json")).unwrap();
    assert_eq!(target.points.len(), 70);
    assert_eq!(target.radius, 7.0);
    assert!(!target.dark);
    // What `spotcal camera calibrate` does with them: every circle found in every view,
    // the camera back within a few of its sigmas.
    let det = Detector::new(DetectorConfig::default().polarity(Polarity::Bright)).unwrap();
    let spots: Vec<Vec<Spot>> = names
        .iter()
        .map(|n| {
            let frame = spotcal::io::read_frame(&out.join(n)).unwrap();
            assert_eq!(
                (frame.width(), frame.height(), frame.bit_depth()),
                (1280, 960, 8)
            );
            det.detect(&frame).unwrap()
        })
        .collect();
    assert!(spots.iter().all(|s| s.len() == 70));
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let cfg = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    let cal = calibrate(&refs, &target, [1280, 960], &cfg).unwrap();
    assert!(cal.views.iter().all(|v| v.used));
    let (e, sd) = (cal.camera.intrinsics, cal.std());
    for (est, t, s) in [(e.fu, 1100.0, sd[0]), (e.fv, 1100.0, sd[1])] {
        assert!(
            (est - t).abs() < 5.0 * s && (est - t).abs() < 0.5,
            "{est} ({s})"
        );
    }
    // Each view's pose is the truth's, up to the grid's symmetry (a symmetric grid is
    // identified up to its half turn): the grid's centre in the camera frame.
    let centre = nalgebra::Point3::new(112.5, 75.0, 0.0);
    for (v, t) in cal.views.iter().zip(views) {
        let p = v.camera_from_target.unwrap() * centre;
        let row = |i: usize| -> Vec<f64> {
            t["camera_from_target"]["rotation"][i]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let tt = &t["camera_from_target"]["translation"];
        let q: Vec<f64> = (0..3)
            .map(|i| {
                let r = row(i);
                r[0] * centre.x + r[1] * centre.y + tt[i].as_f64().unwrap()
            })
            .collect();
        let d = ((p.x - q[0]).powi(2) + (p.y - q[1]).powi(2) + (p.z - q[2]).powi(2)).sqrt();
        assert!(d < 0.5, "grid centre off by {d} mm");
    }
    // Same seed, same bytes: fewer views are the first views of more.
    let again = dir("renders-2");
    renders(&again, "2");
    for n in &names[..2] {
        assert_eq!(
            std::fs::read(out.join(n)).unwrap(),
            std::fs::read(again.join(n)).unwrap(),
            "{n}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&again);
}

#[test]
fn camera_arguments_are_range_checked() {
    let out = dir("bad");
    let o = out.to_str().unwrap();
    for (bad, name) in [
        (
            vec!["camera-renders", "--views", "0", "--out", o],
            "--views",
        ),
        (
            vec!["camera-renders", "--views", "201", "--out", o],
            "--views",
        ),
        (
            vec![
                "camera-renders",
                "--tilt-min",
                "50",
                "--tilt-max",
                "20",
                "--out",
                o,
            ],
            "--tilt-min",
        ),
        (
            vec!["camera-renders", "--tilt-max", "90", "--out", o],
            "--tilt-max",
        ),
        (
            vec!["camera-renders", "--tilt-min=-5", "--out", o],
            "--tilt-min",
        ),
        (
            vec!["camera-renders", "--noise", "nan", "--out", o],
            "--noise",
        ),
        (
            vec!["camera-renders", "--noise", "1e6", "--out", o],
            "--noise",
        ),
        (
            vec!["study-camera", "--trials", "26", "--out", o],
            "--trials",
        ),
        (vec!["study-camera", "--out"], "--out"),
    ] {
        let r = tools(&bad);
        assert_eq!(r.status.code(), Some(2), "{bad:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{bad:?}: {err}");
        assert!(
            err.starts_with(&format!("spotcal-tools: {name}: ")),
            "{bad:?}: {err}"
        );
    }
    // Nothing rendered for a refused command.
    assert!(!out.join("view-001.png").exists());
}
