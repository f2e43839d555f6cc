//! End-to-end tests of `spotcal handeye` against the contract
//! (`../shared/cli-contract.md`): the real ViSP eye-in-hand set, bad input, and
//! noise-free synthetic poses.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Output;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use spotcal::geometry::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use spotcal::handeye::HandEyePose;

mod common;
use common::{json, spotcal};

/// The contract's bad-input check, and no panic message.
fn assert_bad_input(out: &Output, needle: &str) {
    common::assert_bad_input(out, needle);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

fn tmp(name: &str, value: &Value) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spotcal-handeye-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, value.to_string()).unwrap();
    p
}

fn vector(v: &Value) -> Vector3<f64> {
    let a = v.as_array().expect("array");
    assert_eq!(a.len(), 3);
    Vector3::new(
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    )
}

/// A `{rotation, translation}` object of the output, with its rotation vector checked
/// against the matrix.
fn rigid(v: &Value) -> Isometry3<f64> {
    let rows = v["rotation"].as_array().expect("rotation rows");
    let m = spotcal::geometry::nalgebra::Matrix3::from_fn(|r, c| {
        rows[r].as_array().unwrap()[c].as_f64().unwrap()
    });
    let rot = UnitQuaternion::from_matrix(&m);
    let rv = vector(&v["rotation_vector"]);
    assert!(
        (UnitQuaternion::from_scaled_axis(rv).angle_to(&rot)) < 1e-9,
        "rotation_vector does not match the matrix"
    );
    let t = vector(&v["translation"]);
    Isometry3::from_parts(Translation3::from(t), rot)
}

fn diff(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

fn poses_file(name: &str, poses: &[HandEyePose]) -> PathBuf {
    tmp(name, &spotcal::io::handeye_poses_json(poses))
}

// ---------------------------------------------------------------- real ViSP data

use spotcal_testkit::visp::published_emc;

#[test]
fn visp_eye_in_hand_matches_the_published_emc() {
    let Some(set) = spotcal_testkit::visp::handeye_set() else {
        return;
    };
    // Eye-in-hand fMe_i eMc cMo_i = fMo, fed as base_from_ee = fMe_i,
    // camera_from_target = cMo_i^-1: then ee_from_target = eMc.
    let poses: Vec<HandEyePose> = set
        .iter()
        .map(|(fme, cmo)| HandEyePose::new(*fme, cmo.inverse()))
        .collect();
    let file = poses_file("visp.json", &poses);
    let file_s = file.to_str().unwrap();
    let published = published_emc();

    let v = json(&spotcal(&[
        "handeye",
        "--poses",
        file_s,
        "--residual-frame",
        "camera",
    ]));
    let emc = rigid(&v["ee_from_target"]);
    let fmo = rigid(&v["camera_from_base"]).inverse();
    // OpenCV's Park fMo on the same data (../shared/realdata/README.md).
    let park_fmo = Isometry3::from_parts(
        Translation3::new(367.0, -123.8, 91.1),
        UnitQuaternion::from_scaled_axis(Vector3::new(-2.2024, -2.2340, 0.0059)),
    );
    let (dtf, drf) = diff(&fmo, &park_fmo);
    println!(
        "fMo t {:?} mm, θu {:?} rad; {dtf:.3} mm {drf:.5} rad from OpenCV Park",
        fmo.translation.vector.as_slice(),
        fmo.rotation.scaled_axis().as_slice()
    );
    assert!(dtf < 5.0 && drf < 0.01, "fMo: {dtf} mm, {drf} rad");
    let closed = rigid(&v["closed_form"]["ee_from_target"]);
    let (dt, dr) = diff(&emc, &published);
    let (dtc, drc) = diff(&closed, &published);
    let residuals = v["residuals"].as_array().unwrap();
    let norms: Vec<f64> = residuals
        .iter()
        .map(|r| vector(&r["translation"]).norm())
        .collect();
    let rms_t = v["rms"]["translation"].as_f64().unwrap();
    let rms_r = v["rms"]["rotation_rad"].as_f64().unwrap();
    println!(
        "camera frame: eMc t {:?} mm, θu {:?} rad; {dt:.3} mm {dr:.5} rad from published \
         (closed form {dtc:.3} mm {drc:.5} rad); rms {rms_t:.3} mm {:.3} deg; per pose {:.3}..{:.3} mm; \
         weight {:.1} mm/rad, {} iterations",
        emc.translation.vector.as_slice(),
        emc.rotation.scaled_axis().as_slice(),
        rms_r.to_degrees(),
        norms.iter().cloned().fold(f64::INFINITY, f64::min),
        norms.iter().cloned().fold(0.0, f64::max),
        v["rotation_weight"].as_f64().unwrap(),
        v["iterations"]
    );
    println!(
        "std eMc: rot {} rad, t {} mm",
        v["std"]["ee_from_target"]["rotation_rad"], v["std"]["ee_from_target"]["translation"]
    );
    assert!(dt < 1.5 && dr < 0.01, "eMc: {dt} mm, {dr} rad");
    assert_eq!(residuals.len(), 8);
    assert!((1.0..5.0).contains(&rms_t), "rms {rms_t} mm");
    assert_eq!(v["converged"], json!(true));
    assert_eq!(v["residual_frame"], json!("camera"));
    for field in ["camera_from_base", "ee_from_target"] {
        for part in ["rotation_rad", "translation"] {
            let s = vector(&v["std"][field][part]);
            assert!(s.iter().all(|x| *x > 0.0), "std {field}.{part}");
        }
    }

    // The default target-frame residuals: within 3 mm.
    let v = json(&spotcal(&["handeye", "--poses", file_s]));
    let (dt, dr) = diff(&rigid(&v["ee_from_target"]), &published);
    println!(
        "target frame: {dt:.3} mm {dr:.5} rad from published; rms {:.3} mm; weight {:.1} mm/rad",
        v["rms"]["translation"].as_f64().unwrap(),
        v["rotation_weight"].as_f64().unwrap()
    );
    assert!(
        dt < 3.0 && dr < 0.01,
        "eMc, target frame: {dt} mm, {dr} rad"
    );
    assert_eq!(v["residuals"].as_array().unwrap().len(), 8);
}

/// Issue 16: the ViSP eye-in-hand set fed as ViSP gives it (`fMe_i`, `cMo_i`) with
/// `--setup eye-in-hand` and default options: eMc within 1.5 mm and 0.3 degrees of the
/// published value, the outputs named for the setup, each with its std.
#[test]
fn visp_eye_in_hand_as_given() {
    let Some(set) = spotcal_testkit::visp::handeye_set() else {
        return;
    };
    let poses: Vec<HandEyePose> = set
        .iter()
        .map(|(fme, cmo)| HandEyePose::new(*fme, *cmo))
        .collect();
    let file = poses_file("visp-as-given.json", &poses);
    let v = json(&spotcal(&[
        "handeye",
        "--setup",
        "eye-in-hand",
        "--poses",
        file.to_str().unwrap(),
    ]));
    let (dt, dr) = diff(&rigid(&v["ee_from_camera"]), &published_emc());
    println!(
        "eye-in-hand as given: eMc {dt:.3} mm {:.4} deg from published; rms {:.3} mm",
        dr.to_degrees(),
        v["rms"]["translation"].as_f64().unwrap()
    );
    assert!(dt < 1.5 && dr.to_degrees() < 0.3, "eMc: {dt} mm, {dr} rad");
    println!("warnings: {}", v["warnings"]);
    // Eight poses rotating tens of degrees about several axes: nothing weak.
    assert_eq!(v["warnings"], json!([]));
    assert_eq!(v["setup"], json!("eye-in-hand"));
    assert_eq!(v["converged"], json!(true));
    assert!(v.get("camera_from_base").is_none());
    for field in ["ee_from_camera", "base_from_target"] {
        assert!(v[field]["rotation"].is_array(), "{field}");
        for part in ["rotation_rad", "translation"] {
            let s = vector(&v["std"][field][part]);
            assert!(s.iter().all(|x| *x > 0.0), "std {field}.{part}");
        }
    }
    assert_eq!(v["residuals"].as_array().unwrap().len(), 8);
}

// ---------------------------------------------------------------- bad input

fn random_pose(rng: &mut ChaCha8Rng, reach: f64, min_deg: f64, max_deg: f64) -> Isometry3<f64> {
    let axis = loop {
        let a = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n: f64 = a.norm();
        if (0.1..=1.0).contains(&n) {
            break a / n;
        }
    };
    let angle = rng.random_range(min_deg..max_deg).to_radians();
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(-reach..reach),
            rng.random_range(-reach..reach),
            rng.random_range(-reach..reach),
        ),
        UnitQuaternion::from_scaled_axis(axis * angle),
    )
}

/// Noise-free poses: camera_from_target = Y * base_from_ee * X.
fn synthetic(seed: u64, n: usize) -> (Vec<HandEyePose>, Isometry3<f64>, Isometry3<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let y = random_pose(&mut rng, 800.0, 20.0, 170.0);
    let x = random_pose(&mut rng, 150.0, 20.0, 170.0);
    let poses = (0..n)
        .map(|_| {
            let b = random_pose(&mut rng, 400.0, 15.0, 60.0);
            HandEyePose::new(b, y * b * x)
        })
        .collect();
    (poses, y, x)
}

#[test]
fn bad_input_exits_2_with_one_line() {
    assert_bad_input(
        &spotcal(&["handeye", "--poses", "/nonexistent/poses.json"]),
        "cannot read",
    );

    let (poses, _, _) = synthetic(7, 6);
    let mut v = spotcal::io::handeye_poses_json(&poses);
    v["poses"][1]["base_from_ee"]["rotation"][0][0] = json!(1.5);
    let p = tmp("skewed.json", &v);
    assert_bad_input(
        &spotcal(&["handeye", "--poses", p.to_str().unwrap()]),
        "poses[1].base_from_ee.rotation",
    );

    let p = poses_file("two.json", &poses[..2]);
    assert_bad_input(
        &spotcal(&["handeye", "--poses", p.to_str().unwrap()]),
        "not enough poses: needed 3, got 2",
    );

    // The hand only translates: the rotations are undetermined.
    let same: Vec<HandEyePose> = poses
        .iter()
        .map(|p| {
            let mut b = p.base_from_ee;
            b.rotation = poses[0].base_from_ee.rotation;
            HandEyePose::new(b, p.camera_from_target)
        })
        .collect();
    let p = poses_file("same.json", &same);
    assert_bad_input(
        &spotcal(&["handeye", "--poses", p.to_str().unwrap()]),
        "degenerate",
    );

    let p = poses_file("good.json", &poses);
    assert_bad_input(
        &spotcal(&[
            "handeye",
            "--poses",
            p.to_str().unwrap(),
            "--method",
            "tsai",
        ]),
        "tsai",
    );
    assert_bad_input(
        &spotcal(&[
            "handeye",
            "--poses",
            p.to_str().unwrap(),
            "--rotation-weight",
            "-1",
        ]),
        "rotation_weight",
    );
}

// ---------------------------------------------------------------- synthetic

#[test]
fn noise_free_poses_recover_both_transforms() {
    let (poses, y, x) = synthetic(42, 6);
    let p = poses_file("exact.json", &poses);
    let out = dir_output("exact-out.json");
    let run = spotcal(&[
        "handeye",
        "--poses",
        p.to_str().unwrap(),
        "--method",
        "dornaika",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.stdout.is_empty());
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for (key, truth) in [("camera_from_base", y), ("ee_from_target", x)] {
        for t in [&v[key], &v["closed_form"][key]] {
            let (dt, dr) = diff(&rigid(t), &truth);
            assert!(dt < 1e-6 && dr < 1e-6, "{key}: {dt} mm, {dr} rad");
        }
    }
    assert!(v["rms"]["translation"].as_f64().unwrap() < 1e-6);
    assert!(v["rms"]["rotation_rad"].as_f64().unwrap() < 1e-6);
    assert_eq!(v["residuals"].as_array().unwrap().len(), 6);
    assert_eq!(v["method"], json!("dornaika"));
    assert_eq!(v["converged"], json!(true));

    // A fixed weight is echoed and the answer does not change.
    let v = json(&spotcal(&[
        "handeye",
        "--poses",
        p.to_str().unwrap(),
        "--rotation-weight",
        "250",
        "--residual-frame",
        "camera",
    ]));
    assert_eq!(v["rotation_weight"].as_f64(), Some(250.0));
    let (dt, dr) = diff(&rigid(&v["ee_from_target"]), &x);
    assert!(dt < 1e-6 && dr < 1e-6, "{dt} mm, {dr} rad");
}

fn dir_output(name: &str) -> PathBuf {
    let p = tmp(name, &json!(null));
    std::fs::remove_file(&p).unwrap();
    p
}
