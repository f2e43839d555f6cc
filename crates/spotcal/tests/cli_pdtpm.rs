#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `spotcal pdtpm ik | dk | calibrate` end to end: the fixture, IK -> DK round trip,
//! unreachable readings, exact calibration, bad input.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_bad_input, json, spotcal};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use spotcal::io;
use spotcal::kinematics::calibration::Measurement;
use spotcal::kinematics::dk::orientation_equation;
use spotcal::kinematics::{Geometry, PlanarPose, direct, inverse, nominal};
use spotcal_testkit::pdtpm::perturbed_truth as truth;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/pdtpm/nominal.json")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-cli-pdtpm-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn the_fixture_is_the_nominal_geometry_and_round_trips() {
    let g = io::read_geometry(&fixture()).unwrap();
    for (a, b) in g.params().iter().zip(nominal().params()) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let dir = tmp("fixture");
    let f = dir.join("g.json");
    io::write_json(&io::geometry_json(&g), Some(&f)).unwrap();
    assert_eq!(io::read_geometry(&f).unwrap().params(), g.params());
    // Directions need not be unit length.
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(fixture()).unwrap()).unwrap();
    v["legs"][0]["fixed"]["direction"] = json!([3.0, 0.0]);
    std::fs::write(&f, v.to_string()).unwrap();
    assert_eq!(
        io::read_geometry(&f).unwrap().legs[0].fixed.direction.x,
        1.0
    );
}

#[test]
fn ik_then_dk_recovers_the_pose() {
    let g = fixture();
    for pose in [[-5.0, 690.0, 0.1], [20.0, 720.0, -0.2], [0.0, 700.0, 0.0]] {
        let text = list(&pose);
        let arg = format!("--pose={text}");
        let ik = json(&spotcal(&["pdtpm", "ik", "--geometry", p(&g), &arg]));
        let ik2 = json(&spotcal(&[
            "pdtpm",
            "ik",
            "--geometry",
            p(&g),
            "--pose",
            &text,
        ]));
        assert_eq!(ik, ik2);
        for k in ["readings", "q", "s"] {
            assert_eq!(ik[k].as_array().unwrap().len(), 3, "{k}");
        }
        assert_eq!(ik["singularity"]["legs"].as_array().unwrap().len(), 3);
        let d = ik["singularity"]["direct"].as_f64().unwrap();
        assert!(d > 0.0 && d <= 1.0, "{d}");
        let m: Vec<f64> = ik["readings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let expect = inverse(
            &nominal(),
            &PlanarPose::new(pose[0], pose[1], pose[2]).unwrap(),
        )
        .unwrap();
        for (got, want) in m.iter().zip(expect.readings) {
            assert!((got - want).abs() < 1e-6);
        }
        let dk = json(&spotcal(&[
            "pdtpm",
            "dk",
            "--geometry",
            p(&g),
            "--readings",
            &list(&m),
        ]));
        let sols = dk["solutions"].as_array().unwrap();
        assert_eq!(sols.len(), 2, "{dk}");
        let modes: Vec<&str> = sols.iter().map(|s| s["mode"].as_str().unwrap()).collect();
        assert_eq!(modes, ["plus", "minus"]);
        let hit = sols.iter().any(|s| {
            (s["a"].as_f64().unwrap() - pose[0]).abs() < 1e-6
                && (s["b"].as_f64().unwrap() - pose[1]).abs() < 1e-6
                && (s["phi"].as_f64().unwrap() - pose[2]).abs() < 1e-6
        });
        assert!(hit, "{pose:?} not among {dk}");
    }
}

/// Readings past the direct-kinematic singularity: `(alpha, beta)` is affine in q, so on
/// the segment from a reachable q0 to the q where `(alpha, beta) = 0` its length shrinks
/// linearly while gamma is constant; stop where it is half of |gamma|.
fn unreachable_readings(g: &Geometry) -> [f64; 3] {
    let q0 = inverse(g, &PlanarPose::new(0.0, 700.0, 0.0).unwrap())
        .unwrap()
        .q;
    let e0 = orientation_equation(g, &q0).unwrap();
    let mut grad = [[0.0; 3]; 2];
    for k in 0..3 {
        let mut q = q0;
        q[k] += 1.0;
        let e = orientation_equation(g, &q).unwrap();
        grad[0][k] = e[0] - e0[0];
        grad[1][k] = e[1] - e0[1];
    }
    // Minimum-norm dq with grad dq = -(alpha0, beta0): dq = G^T (G G^T)^-1 rhs.
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (g00, g01, g11) = (
        dot(&grad[0], &grad[0]),
        dot(&grad[0], &grad[1]),
        dot(&grad[1], &grad[1]),
    );
    let det = g00 * g11 - g01 * g01;
    let (r0, r1) = (-e0[0], -e0[1]);
    let y0 = (g11 * r0 - g01 * r1) / det;
    let y1 = (g00 * r1 - g01 * r0) / det;
    let rho0 = e0[0].hypot(e0[1]);
    assert!(e0[2].abs() < rho0 && e0[2].abs() > 0.0, "{e0:?}");
    let t = 1.0 - 0.5 * e0[2].abs() / rho0;
    let mut m = [0.0; 3];
    let mut q = [0.0; 3];
    for k in 0..3 {
        q[k] = q0[k] + t * (grad[0][k] * y0 + grad[1][k] * y1);
        let l = &g.legs[k];
        m[k] = (q[k] - l.offset) / l.scale;
    }
    let e = orientation_equation(g, &q).unwrap();
    assert!(e[2].abs() > 1.5 * e[0].hypot(e[1]), "{e:?}");
    m
}

#[test]
fn unreachable_readings_give_no_solution() {
    let m = unreachable_readings(&nominal());
    assert!(direct(&nominal(), &m).unwrap().is_empty());
    let text = list(&m);
    let out = spotcal(&[
        "pdtpm",
        "dk",
        "--geometry",
        p(&fixture()),
        "--readings",
        &text,
    ]);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(json(&out), json!({"solutions": []}));
}

use spotcal_testkit::pdtpm::central_poses as poses;

fn measurements(t: &Geometry, poses: &[PlanarPose]) -> Vec<Measurement> {
    poses
        .iter()
        .map(|p| Measurement::new(inverse(t, p).unwrap().readings, *p))
        .collect()
}

fn calibrate(dir: &Path, extra: &[&str]) -> std::process::Output {
    let m = dir.join("measurements.json");
    let g = fixture();
    let mut args = vec![
        "pdtpm",
        "calibrate",
        "--geometry",
        p(&g),
        "--measurements",
        p(&m),
    ];
    args.extend_from_slice(extra);
    spotcal(&args)
}

#[test]
fn calibration_recovers_the_true_predictions() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let t = truth(&mut rng);
    let train = poses(&mut rng, 30);
    let held = poses(&mut rng, 10);
    let dir = tmp("calibrate");
    let mut file = io::measurements_json(&measurements(&t, &train));
    // Per-measurement noise models are accepted.
    file["measurements"][0]["pose_std"] = json!([0.003, 0.003, 3e-5]);
    file["measurements"][1]["pose_covariance"] =
        json!([[4e-6, 1e-7, 0.0], [1e-7, 4e-6, 0.0], [0.0, 0.0, 4e-10]]);
    io::write_json(&file, Some(&dir.join("measurements.json"))).unwrap();
    for method in ["ik", "implicit"] {
        let out_file = dir.join(format!("calibrated-{method}.json"));
        let v = json(&calibrate(&dir, &["-o", p(&out_file), "--method", method]));
        assert_eq!(v["identifiable"], 18, "{v}");
        assert_eq!(v["method"], method);
        assert_eq!(v["parameters"].as_array().unwrap().len(), 18);
        assert_eq!(v["unidentifiable"].as_array().unwrap().len(), 6);
        assert!(v["condition"].as_f64().unwrap() >= 1.0);
        assert!(v["rms_before"]["readings"].as_f64().unwrap() > 1.0, "{v}");
        let after = v["rms_after"]["readings"].as_f64().unwrap();
        assert!(after < 1e-6, "{method}: rms after {after}");
        assert_eq!(v["converged"], true);
        let cal = io::read_geometry(&out_file).unwrap();
        for pose in &held {
            let m = inverse(&t, pose).unwrap().readings;
            let sols = direct(&cal, &m).unwrap();
            let expect = direct(&t, &m).unwrap();
            assert_eq!(sols.len(), expect.len());
            for (s, e) in sols.iter().zip(&expect) {
                let d = (s.pose.a - e.pose.a).hypot(s.pose.b - e.pose.b);
                assert!(
                    d < 1e-6 && (s.pose.phi - e.pose.phi).abs() < 1e-9,
                    "{method}: {d} mm"
                );
            }
        }
    }
    // The options are passed through.
    let v = json(&calibrate(
        &dir,
        &["--pose-std", "0.01,0.01,1e-4", "--reading-std", "0.5"],
    ));
    assert_eq!(v["identifiable"], 18);
    assert_bad_input(
        &calibrate(&dir, &["--reading-std", "-1"]),
        "calibration config",
    );
    assert_bad_input(&calibrate(&dir, &["--pose-std", "0.01,0.01"]), "three");
}

fn edited_geometry(dir: &Path, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(fixture()).unwrap()).unwrap();
    edit(&mut v);
    let f = dir.join("geometry.json");
    std::fs::write(&f, v.to_string()).unwrap();
    f
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tmp("bad");
    let ik = |g: &Path, pose: &str| spotcal(&["pdtpm", "ik", "--geometry", p(g), "--pose", pose]);
    // Two parallel fixed edges.
    let g = edited_geometry(&dir, |v| {
        v["legs"][1]["fixed"]["direction"] = json!([2.0, 0.0])
    });
    assert_bad_input(&ik(&g, "0,700,0"), "legs[1]");
    // A zero direction.
    let g = edited_geometry(&dir, |v| {
        v["legs"][2]["rail"]["direction"] = json!([0.0, 0.0])
    });
    assert_bad_input(&ik(&g, "0,700,0"), "legs[2].rail");
    // Zero scale; two legs; a missing field.
    let g = edited_geometry(&dir, |v| v["legs"][0]["scale"] = json!(0.0));
    assert_bad_input(&ik(&g, "0,700,0"), "legs[0]");
    let g = edited_geometry(&dir, |v| {
        v["legs"].as_array_mut().unwrap().pop();
    });
    assert_bad_input(&ik(&g, "0,700,0"), "3 legs");
    let g = edited_geometry(&dir, |v| {
        v["legs"][1].as_object_mut().unwrap().remove("rail");
    });
    assert_bad_input(&ik(&g, "0,700,0"), "rail");
    assert_bad_input(&ik(&dir.join("nonexistent.json"), "0,700,0"), "nonexistent");
    // A pose at leg 1's singularity: its rail turned onto its fixed edge.
    let l = nominal().legs[0];
    let phi = l.fixed.angle() - l.rail.angle();
    assert_bad_input(&ik(&fixture(), &list(&[0.0, 700.0, phi])), "legs[0]");
    assert_bad_input(&ik(&fixture(), "0,700"), "--pose");
    assert_bad_input(
        &spotcal(&[
            "pdtpm",
            "dk",
            "--geometry",
            p(&fixture()),
            "--readings",
            "1,x,3",
        ]),
        "--readings",
    );

    // Measurements: too few, a NaN (JSON has none: a string), a missing pose.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let t = truth(&mut rng);
    let data = measurements(&t, &poses(&mut rng, 30));
    let write = |v: &Value| io::write_json(v, Some(&dir.join("measurements.json"))).unwrap();
    write(&io::measurements_json(&data[..4]));
    assert_bad_input(&calibrate(&dir, &[]), "not enough measurements");
    let mut v = io::measurements_json(&data);
    v["measurements"][3]["readings"][1] = json!("NaN");
    write(&v);
    assert_bad_input(&calibrate(&dir, &[]), "measurements.json");
    let mut v = io::measurements_json(&data);
    v["measurements"][5].as_object_mut().unwrap().remove("pose");
    write(&v);
    assert_bad_input(&calibrate(&dir, &[]), "pose");
    let mut v = io::measurements_json(&data);
    v["measurements"][2]["pose_std"] = json!([0.1, -0.1, 0.0]);
    write(&v);
    assert_bad_input(&calibrate(&dir, &[]), "measurements[2].pose_std");
    let mut v = io::measurements_json(&data);
    v["measurements"][2]["pose_covariance"] =
        json!([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    write(&v);
    assert_bad_input(&calibrate(&dir, &[]), "measurements[2].pose_covariance");
    // A measured pose at a leg singularity is named.
    let mut v = io::measurements_json(&data);
    v["measurements"][7]["pose"] = json!([0.0, 700.0, phi]);
    write(&v);
    assert_bad_input(&calibrate(&dir, &[]), "measurements[7].pose");
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["ik", "dk", "calibrate"] {
        let out = spotcal(&["pdtpm", sub, "--help"]);
        assert!(out.status.success());
    }
}
