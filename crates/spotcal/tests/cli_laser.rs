#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `spotcal laser calibrate` end to end: contract fields, exact recovery, outliers, bad
//! input.

mod common;

use common::{assert_bad_input, json, spotcal};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::nalgebra::{Isometry3, Point3, Translation3, Vector2, Vector3};
use spotcal::geometry::rotation::EulerZyx;
use spotcal::io;
use spotcal::laser::{Beam, LaserParams, OriginAxis, PosePlan, Sample, WorkPlane, plan_poses};

fn setup(dir: &std::path::Path, outliers: &[usize], orientations: usize) -> LaserParams {
    let cam = Camera::new(
        Intrinsics::new(543.0, 543.0, 27.15, 320.0, 240.0).unwrap(),
        Distortion::from_opencv(&[-0.1, 0.02, 0.0, 0.0]).unwrap(),
    )
    .with_image_size(640, 480);
    let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
    let bfc = Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
    let u = Beam::direction_from_spherical(21.8f64.to_radians(), 53.39f64.to_radians());
    let beam = Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X).unwrap();
    let truth = LaserParams::new(
        bfc,
        WorkPlane::new(Vector3::new(0.05, 0.02, 1.0), 550.0).unwrap(),
        beam,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let poses = plan_poses(
        &cam,
        &truth,
        &PosePlan::default().orientations(orientations),
        &mut rng,
    )
    .unwrap();
    let mut s: Vec<Sample> = poses
        .iter()
        .map(|q| Sample::new(*q, truth.predict(&cam, q).unwrap()))
        .collect();
    for &i in outliers {
        s[i].pixel += Vector2::new(25.0, -30.0);
    }
    io::write_json(&io::laser_samples_json(&s), Some(&dir.join("samples.json"))).unwrap();
    io::write_json(
        &io::intrinsics_json(&cam),
        Some(&dir.join("intrinsics.json")),
    )
    .unwrap();
    truth
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-cli-laser-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let i = dir.join("intrinsics.json");
    let s = dir.join("samples.json");
    let mut args = vec![
        "laser",
        "calibrate",
        "--intrinsics",
        i.to_str().unwrap(),
        "--samples",
        s.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    spotcal(&args)
}

#[test]
fn recovers_the_truth_with_the_contract_fields() {
    let dir = tmp("exact");
    let truth = setup(&dir, &[], 5);
    let v = json(&run(&dir, &["--outliers", "none"]));
    let t = &v["base_from_camera"]["translation"];
    let tt = truth.base_from_camera.translation.vector;
    for k in 0..3 {
        assert!((t[k].as_f64().unwrap() - tt[k]).abs() < 1e-6, "{t}");
    }
    let o = &v["laser"]["origin_ee"];
    assert_eq!(o[0].as_f64().unwrap(), 0.0);
    assert!(
        (o[1].as_f64().unwrap() + 10.0).abs() < 1e-6
            && (o[2].as_f64().unwrap() - 30.0).abs() < 1e-6
    );
    assert!((v["plane"]["distance"].as_f64().unwrap() - truth.plane.distance).abs() < 1e-6);
    assert!(v["plane"]["normal_camera"][2].as_f64().unwrap() > 0.0);
    assert!(v["rms_px"].as_f64().unwrap() < 1e-6);
    // A strong design: nothing to warn about (contract "Laser design warnings").
    assert_eq!(v["warnings"], serde_json::json!([]));
    for key in [
        "base_from_camera_rotation_rad",
        "base_from_camera_translation",
        "direction_ee_rad",
        "origin_ee",
        "plane",
    ] {
        assert!(v["std"][key].is_array(), "std.{key}");
    }
    assert!(v["closed_form"]["base_from_camera"]["rotation"].is_array());
    assert_eq!(v["outliers"].as_array().unwrap().len(), 0);
    assert_eq!(v["residuals_px"].as_array().unwrap().len(), 50);
}

#[test]
fn rejects_gross_outliers() {
    let dir = tmp("outliers");
    setup(&dir, &[4, 17, 33], 5);
    let v = json(&run(&dir, &["--sigma", "0.5"]));
    let out: Vec<u64> = v["outliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(out, vec![4, 17, 33]);
    assert!(v["rms_px"].as_f64().unwrap() < 1e-6);
    // The paper's rule keeps the best N.
    let k = json(&run(&dir, &["--outliers", "keep-best", "--keep", "40"]));
    assert_eq!(k["outliers"].as_array().unwrap().len(), 10);
}

#[test]
fn bad_input_exits_2() {
    let dir = tmp("bad");
    setup(&dir, &[], 2);
    assert_bad_input(&run(&dir, &[]), "orientations");
    setup(&dir, &[], 5);
    assert_bad_input(&run(&dir, &["--outliers", "keep-best"]), "--keep");
    assert_bad_input(&run(&dir, &["--threshold", "-1"]), "threshold");
    let text = std::fs::read_to_string(dir.join("samples.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["samples"][2]["base_from_ee"]["rotation"][0][0] = serde_json::json!(2.0);
    std::fs::write(dir.join("samples.json"), v.to_string()).unwrap();
    assert_bad_input(&run(&dir, &[]), "samples[2].base_from_ee.rotation");
    let missing = spotcal(&[
        "laser",
        "calibrate",
        "--intrinsics",
        "/nonexistent.json",
        "--samples",
        "/nonexistent.json",
    ]);
    assert_bad_input(&missing, "nonexistent");
}

/// Contract "Laser design warnings": one orientation whose translations are coplanar is
/// left out of the closed form with a warning and the calibration exits 0 with the truth.
#[test]
fn a_weak_orientation_is_a_warning() {
    let d = tmp("weak");
    let truth = setup(&d, &[], 5);
    // Put orientation 1's translations (samples 10-19) on one plane and rewrite the file.
    let text = std::fs::read_to_string(d.join("samples.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let samples = v["samples"].as_array_mut().unwrap();
    let t = |s: &serde_json::Value| -> Vector3<f64> {
        let a = &s["base_from_ee"]["translation"];
        Vector3::new(
            a[0].as_f64().unwrap(),
            a[1].as_f64().unwrap(),
            a[2].as_f64().unwrap(),
        )
    };
    let ts: Vec<Vector3<f64>> = samples[10..20].iter().map(t).collect();
    let mean = ts.iter().fold(Vector3::zeros(), |a, b| a + b) / 10.0;
    let mut scatter = spotcal::geometry::nalgebra::Matrix3::zeros();
    for x in &ts {
        scatter += (x - mean) * (x - mean).transpose();
    }
    let eig = scatter.symmetric_eigen();
    let n = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    let cam = Camera::new(
        Intrinsics::new(543.0, 543.0, 27.15, 320.0, 240.0).unwrap(),
        Distortion::from_opencv(&[-0.1, 0.02, 0.0, 0.0]).unwrap(),
    );
    for s in &mut samples[10..20] {
        let x = t(s);
        let flat = x - n * (x - mean).dot(&n);
        s["base_from_ee"]["translation"] = serde_json::json!([flat.x, flat.y, flat.z]);
        let r = &s["base_from_ee"]["rotation"];
        let m = spotcal::geometry::nalgebra::Matrix3::from_fn(|i, j| r[i][j].as_f64().unwrap());
        let pose = Isometry3::from_parts(
            Translation3::from(flat),
            spotcal::geometry::nalgebra::UnitQuaternion::from_matrix(&m),
        );
        let p = truth.predict(&cam, &pose).unwrap();
        s["pixel"] = serde_json::json!([p.x, p.y]);
    }
    std::fs::write(d.join("samples.json"), v.to_string()).unwrap();
    let out = run(&d, &["--outliers", "none"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let w = r["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].as_str()
            .unwrap()
            .starts_with("orientation 1: the translations are (nearly) coplanar")
    );
    assert!(r["rms_px"].as_f64().unwrap() < 1e-6);
    assert!((r["plane"]["distance"].as_f64().unwrap() - truth.plane.distance).abs() < 1e-6);
}
