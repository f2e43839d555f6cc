#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Issue 13, "every front door hardened", for `spotcal pdtpm`: readings, poses and
//! geometry fields beyond the physically sensible magnitudes of
//! `spotcal::kinematics::limits` are refused where they are read (exit 2, one line
//! naming the option or field), every DK solution printed satisfies the IK, and
//! calibration data that repeat too few poses are refused.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_bad_input, json, spotcal};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use spotcal::io;
use spotcal::kinematics::calibration::Measurement;
use spotcal::kinematics::{Geometry, PlanarPose, direct, inverse, nominal};
use spotcal_testkit::pdtpm::{central_poses, perturbed_truth};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/pdtpm/nominal.json")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "spotcal-hardening-pdtpm-{name}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Bad input, and no panic either.
fn assert_refused(out: &std::process::Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("spotcal: "), "{err}");
    assert_bad_input(out, needle);
}

/// An edit of a JSON file, for the table-driven cases.
type Edit = Box<dyn FnOnce(&mut Value)>;

fn dk(g: &Path, readings: &str) -> std::process::Output {
    spotcal(&[
        "pdtpm",
        "dk",
        "--geometry",
        p(g),
        &format!("--readings={readings}"),
    ])
}

fn ik(g: &Path, pose: &str) -> std::process::Output {
    spotcal(&["pdtpm", "ik", "--geometry", p(g), &format!("--pose={pose}")])
}

#[test]
fn dk_readings_beyond_range_are_refused() {
    let g = fixture();
    // Used to exit 0 with two "solutions" at (0, 0, 0): alpha * alpha overflowed.
    assert_refused(&dk(&g, "1e300,0,0"), "--readings: readings[0]");
    assert_refused(&dk(&g, "-1e300,0,0"), "--readings: readings[0]");
    // Within the reading bound but putting nut 3 a thousand km away.
    assert_refused(&dk(&g, "0,0,1e11"), "nut 3");
    // The separate-argument form of a negative vector is accepted too.
    let out = spotcal(&[
        "pdtpm",
        "dk",
        "--geometry",
        p(&g),
        "--readings",
        "-1e300,0,0",
    ]);
    assert_refused(&out, "--readings");
}

#[test]
fn every_dk_solution_satisfies_the_ik() {
    let g = nominal();
    let file = fixture();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut readings: Vec<[f64; 3]> = central_poses(&mut rng, 5)
        .iter()
        .map(|pose| inverse(&g, pose).unwrap().readings)
        .collect();
    // Large but legal: nuts far along their edges (most of these are unreachable).
    readings.push([3.9e7, -3.9e7, 1e7]);
    readings.push([-1e7, 2e6, 3e7]);
    readings.push([1.0, 2.0, 3.0]);
    for m in &readings {
        let s = format!("{},{},{}", m[0], m[1], m[2]);
        let v = json(&dk(&file, &s));
        for sol in v["solutions"].as_array().unwrap() {
            let pose = PlanarPose::new(
                sol["a"].as_f64().unwrap(),
                sol["b"].as_f64().unwrap(),
                sol["phi"].as_f64().unwrap(),
            )
            .unwrap();
            let back = inverse(&g, &pose).unwrap().readings;
            for k in 0..3 {
                // Steps of 0.025 mm: 1e-6 relative is far below a step at these sizes.
                let tol = 1e-6 * (1.0 + m[k].abs());
                assert!(
                    (back[k] - m[k]).abs() <= tol,
                    "{s}: solution {sol} gives readings {back:?}"
                );
            }
        }
    }
    // The library itself never returns an unverified root, whatever the finite input:
    // beyond the limits it refuses.
    for m in [[1e300, 0.0, 0.0], [1e200, -1e200, 5.0]] {
        assert!(direct(&g, &m).is_err(), "{m:?}");
    }
    // Random readings near the workspace and out to the joint limit (1e6 mm = 4e7
    // steps): every root returned inverts.
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut checked = 0;
    for k in 0..4000 {
        use rand::RngExt;
        let r = if k % 2 == 0 { 3e3 } else { 4e7 };
        let m = [0, 1, 2].map(|_| rng.random_range(-r..r));
        if let Ok(sols) = direct(&g, &m) {
            for s in &sols {
                checked += 1;
                let back = inverse(&g, &s.pose).unwrap().readings;
                for k in 0..3 {
                    assert!((back[k] - m[k]).abs() <= 1e-6 * (1.0 + m[k].abs()), "{m:?}");
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} roots checked");
}

#[test]
fn ik_poses_beyond_range_are_refused() {
    let g = fixture();
    // Used to exit 1, "output field output.readings[0] is not finite", naming no input.
    assert_refused(&ik(&g, "1e308,701,0.1"), "--pose: a");
    assert_refused(&ik(&g, "0,-1e308,0.1"), "--pose: b");
    assert_refused(&ik(&g, "0,701,1e10"), "--pose: phi");
    // Large legal poses give finite output.
    let v = json(&ik(&g, "-5,690,0.1"));
    assert!(v["readings"][0].as_f64().unwrap().is_finite());
    let v = json(&ik(&g, "99999,-99999,999"));
    assert!(v["readings"][0].as_f64().unwrap().is_finite());
}

fn edited_geometry(dir: &Path, name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(fixture()).unwrap()).unwrap();
    edit(&mut v);
    let f = dir.join(format!("{name}.json"));
    std::fs::write(&f, v.to_string()).unwrap();
    f
}

#[test]
fn geometry_fields_beyond_range_are_named() {
    let dir = tmp("geometry");
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "offset",
            Box::new(|v| v["legs"][1]["offset"] = json!(1e308)),
            "legs[1].offset",
        ),
        (
            "scale",
            Box::new(|v| v["legs"][0]["scale"] = json!(1e308)),
            "legs[0].scale",
        ),
        (
            "tiny-scale",
            Box::new(|v| v["legs"][2]["scale"] = json!(1e-300)),
            "legs[2].scale",
        ),
        (
            "point",
            Box::new(|v| v["legs"][2]["fixed"]["point"][0] = json!(1e308)),
            "legs[2].fixed.point[0]",
        ),
        (
            "rail-point",
            Box::new(|v| v["legs"][0]["rail"]["point"][1] = json!(-1e200)),
            "legs[0].rail.point[1]",
        ),
    ];
    for (name, edit, field) in cases {
        let g = edited_geometry(&dir, name, edit);
        // Used to exit 1 with "output field ... is not finite".
        assert_refused(&ik(&g, "0,701,0.1"), field);
        assert_refused(&dk(&g, "0,0,0"), field);
    }
}

fn write_measurements(dir: &Path, name: &str, data: &[Measurement]) -> PathBuf {
    let f = dir.join(format!("{name}.json"));
    io::write_json(&io::measurements_json(data), Some(&f)).unwrap();
    f
}

fn measurements(t: &Geometry, poses: &[PlanarPose]) -> Vec<Measurement> {
    poses
        .iter()
        .map(|p| {
            let r = inverse(t, p).unwrap().readings;
            Measurement::new(r.map(f64::round), *p)
        })
        .collect()
}

fn calibrate(m: &Path, extra: &[&str]) -> std::process::Output {
    let g = fixture();
    let mut args = vec![
        "pdtpm",
        "calibrate",
        "--geometry",
        p(&g),
        "--measurements",
        p(m),
    ];
    args.extend_from_slice(extra);
    spotcal(&args)
}

#[test]
fn calibration_refuses_repeated_poses() {
    let dir = tmp("repeats");
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let t = perturbed_truth(&mut rng);
    let data = measurements(&t, &central_poses(&mut rng, 40));
    // Used to exit 0 and write a "calibrated" geometry (3 parameters fitted exactly).
    let same = write_measurements(&dir, "same", &vec![data[0]; 40]);
    let out_file = dir.join("calibrated.json");
    let out = calibrate(&same, &["-o", p(&out_file)]);
    assert_refused(&out, "the 40 measurements hold 1 distinct pose");
    assert!(String::from_utf8_lossy(&out.stderr).contains("same.json"));
    assert!(!out_file.exists(), "no geometry written");
    // Two poses, twenty times each; six distinct (one short).
    let two: Vec<Measurement> = (0..40).map(|k| data[k % 2]).collect();
    let two = write_measurements(&dir, "two", &two);
    assert_refused(&calibrate(&two, &[]), "2 distinct poses");
    let six: Vec<Measurement> = (0..42).map(|k| data[k % 6]).collect();
    let six = write_measurements(&dir, "six", &six);
    assert_refused(&calibrate(&six, &[]), "6 distinct poses");
    // Repeats of the same pose with noise-different readings still count once.
    let mut noisy = vec![data[0]; 40];
    for (k, m) in noisy.iter_mut().enumerate() {
        m.readings[0] += (k % 3) as f64;
    }
    let noisy = write_measurements(&dir, "noisy", &noisy);
    assert_refused(&calibrate(&noisy, &[]), "1 distinct pose");
    // The legitimate data still calibrate, all 18 parameters.
    let all = write_measurements(&dir, "all", &data);
    let v = json(&calibrate(&all, &[]));
    assert_eq!(v["identifiable"], 18, "{v}");
}

#[test]
fn measurement_fields_beyond_range_are_named() {
    let dir = tmp("measurements");
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let t = perturbed_truth(&mut rng);
    let data = measurements(&t, &central_poses(&mut rng, 10));
    let base = io::measurements_json(&data);
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "pose-a",
            Box::new(|v| v["measurements"][3]["pose"][0] = json!(1e308)),
            "measurements[3].pose.a",
        ),
        (
            "pose-phi",
            Box::new(|v| v["measurements"][4]["pose"][2] = json!(-1e10)),
            "measurements[4].pose.phi",
        ),
        (
            "readings",
            Box::new(|v| v["measurements"][5]["readings"][1] = json!(1e300)),
            "measurements[5].readings[1]",
        ),
        (
            "nut",
            Box::new(|v| v["measurements"][6]["readings"][2] = json!(1e12)),
            "measurements[6]",
        ),
        (
            "pose-std",
            Box::new(|v| v["measurements"][2]["pose_std"] = json!([1e300, 0.0, 0.0])),
            "measurements[2].pose_std",
        ),
        (
            "covariance",
            Box::new(|v| {
                v["measurements"][1]["pose_covariance"] =
                    json!([[1e300, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            }),
            "measurements[1].pose_covariance",
        ),
    ];
    for (name, edit, field) in cases {
        let mut v = base.clone();
        edit(&mut v);
        let f = dir.join(format!("{name}.json"));
        io::write_json(&v, Some(&f)).unwrap();
        assert_refused(&calibrate(&f, &[]), field);
    }
    let good = dir.join("good.json");
    io::write_json(&base, Some(&good)).unwrap();
    assert_refused(
        &calibrate(&good, &["--reading-std", "1e300"]),
        "--reading-std",
    );
    assert_refused(&calibrate(&good, &["--reading-std=-1"]), "--reading-std");
    assert_refused(&calibrate(&good, &["--pose-std=-1,0,0"]), "--pose-std");
    assert_refused(
        &calibrate(&good, &["--pose-std", "1e300,0,0"]),
        "--pose-std",
    );
}
