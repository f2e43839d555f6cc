//! End-to-end tests of `spotcal homography` against the contract
//! (`../shared/cli-contract.md`) and the golden fixture in `fixtures/homography/`.

// Tests and benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

mod common;
use common::{json, spotcal};

/// The contract's bad-input check, and no panic message.
fn assert_bad_input(out: &Output, needle: &str) {
    common::assert_bad_input(out, needle);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/homography")
        .join(name)
}

fn matrix(v: &Value) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in v.as_array().expect("rows").iter().enumerate() {
        for (c, x) in row.as_array().expect("row").iter().enumerate() {
            m[r][c] = x.as_f64().expect("number");
        }
    }
    m
}

fn map(m: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
    [
        (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w,
        (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w,
    ]
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spotcal-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn golden_fixture_matches_the_truth_for_every_method() {
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("truth.json")).expect("truth"))
            .expect("json");
    let truth_pfi = matrix(&truth["plane_from_image"]);
    let pairs = fixture("pairs.json");
    let pairs_s = pairs.to_str().expect("utf-8 path");
    // Compare the mappings at the measured pixels (inside the points' hull). With 12
    // points, 0.5 px noise and ~0.9 mm/px, the ML error there is ~0.35 mm RMS.
    let pairs_v: Value =
        serde_json::from_str(&std::fs::read_to_string(&pairs).expect("pairs")).expect("json");
    let probes: Vec<[f64; 2]> = pairs_v["pairs"]
        .as_array()
        .expect("pairs")
        .iter()
        .map(|p| {
            [
                p["image"][0].as_f64().expect("u"),
                p["image"][1].as_f64().expect("v"),
            ]
        })
        .collect();
    for (method, refine, tol_mm) in [
        ("harker", "ml", 1.0),
        ("dlt", "ml", 1.0),
        ("harker", "none", 1.5),
        ("dlt", "none", 1.5),
    ] {
        let v = json(&spotcal(&[
            "homography",
            "--pairs",
            pairs_s,
            "--method",
            method,
            "--refine",
            refine,
        ]));
        assert_eq!(v["method"], method);
        assert_eq!(v["refine"], refine);
        let pfi = matrix(&v["plane_from_image"]);
        let ifp = matrix(&v["image_from_plane"]);
        assert_eq!(pfi[2][2], 1.0);
        assert_eq!(ifp[2][2], 1.0);
        for &p in &probes {
            let a = map(&pfi, p);
            let b = map(&truth_pfi, p);
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!(d < tol_mm, "{method}/{refine}: {d} mm at {p:?}");
            let back = map(&ifp, a);
            assert!((back[0] - p[0]).abs() < 1e-6 && (back[1] - p[1]).abs() < 1e-6);
        }
        // 12 points with 0.5 px noise: RMS distance ~ 0.5 sqrt(2 (1 - 4/12)) = 0.58 px.
        let rms = v["rms_px"].as_f64().expect("rms_px");
        assert!((0.2..1.0).contains(&rms), "{method}/{refine}: rms {rms}");
    }
    // ML with either start gives the same minimum.
    let a = json(&spotcal(&["homography", "--pairs", pairs_s]));
    let b = json(&spotcal(&[
        "homography",
        "--pairs",
        pairs_s,
        "--method",
        "dlt",
    ]));
    let (ma, mb) = (
        matrix(&a["plane_from_image"]),
        matrix(&b["plane_from_image"]),
    );
    for &p in &probes {
        let (x, y) = (map(&ma, p), map(&mb, p));
        assert!((x[0] - y[0]).abs() < 1e-6 && (x[1] - y[1]).abs() < 1e-6);
    }
}

#[test]
fn robust_mode_reports_inliers_and_is_seeded() {
    let text = std::fs::read_to_string(fixture("pairs.json")).expect("pairs");
    let mut v: Value = serde_json::from_str(&text).expect("json");
    // Two gross outliers.
    for (i, shift) in [(3usize, 40.0), (8, -35.0)] {
        let u = v["pairs"][i]["image"][0].as_f64().expect("u");
        v["pairs"][i]["image"][0] = (u + shift).into();
    }
    let p = tmp("outliers.json", &v.to_string());
    let ps = p.to_str().expect("utf-8");
    let out = json(&spotcal(&[
        "homography",
        "--pairs",
        ps,
        "--robust",
        "--seed",
        "5",
    ]));
    let inliers: Vec<u64> = out["inliers"]
        .as_array()
        .expect("inliers")
        .iter()
        .map(|x| x.as_u64().expect("index"))
        .collect();
    assert_eq!(inliers, vec![0, 1, 2, 4, 5, 6, 7, 9, 10, 11]);
    assert!(out["rms_px"].as_f64().expect("rms") < 1.0);
    let again = json(&spotcal(&[
        "homography",
        "--pairs",
        ps,
        "--robust",
        "--seed",
        "5",
    ]));
    assert_eq!(out, again);
}

#[test]
fn writes_to_a_file_with_dash_o() {
    let dir = std::env::temp_dir().join(format!("spotcal-cli-o-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let target = dir.join("h.json");
    let pairs = fixture("pairs.json");
    let out = spotcal(&[
        "homography",
        "--pairs",
        pairs.to_str().expect("utf-8"),
        "-o",
        target.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&target).expect("written")).expect("json");
    assert!(v["plane_from_image"].is_array());
}

#[test]
fn bad_input_exits_2_with_one_line() {
    assert_bad_input(
        &spotcal(&["homography", "--pairs", "/no/such/file.json"]),
        "/no/such/file.json",
    );
    let p = tmp("garbage.json", "{not json");
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "garbage.json",
    );
    let p = tmp("missing.json", r#"{"points": []}"#);
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "pairs",
    );
    let p = tmp("short.json", r#"{"pairs": [{"image": [1, 2]}]}"#);
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "plane",
    );
    let p = tmp(
        "three.json",
        r#"{"pairs": [{"image": [0, 0], "plane": [0, 0]}, {"image": [1, 0], "plane": [1, 0]},
                      {"image": [0, 1], "plane": [0, 1]}]}"#,
    );
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "not enough points",
    );
    let p = tmp(
        "collinear.json",
        r#"{"pairs": [{"image": [0, 0], "plane": [0, 0]}, {"image": [1, 1], "plane": [1, 0]},
                      {"image": [2, 2], "plane": [0, 1]}, {"image": [3, 3], "plane": [1, 1]},
                      {"image": [4, 4], "plane": [2, 1]}]}"#,
    );
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "collinear",
    );
    let p = tmp(
        "dup.json",
        r#"{"pairs": [{"image": [0, 0], "plane": [0, 0]}, {"image": [10, 0], "plane": [1, 0]},
                      {"image": [0, 10], "plane": [0, 1]}, {"image": [10, 0], "plane": [1, 0]},
                      {"image": [12, 13], "plane": [1.2, 1.1]}]}"#,
    );
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "coincide",
    );
    let p = tmp(
        "huge.json",
        r#"{"pairs": [{"image": [1e400, 0], "plane": [0, 0]}]}"#,
    );
    assert_bad_input(
        &spotcal(&["homography", "--pairs", p.to_str().expect("utf-8")]),
        "huge.json",
    );
    let pairs = fixture("pairs.json");
    let ps = pairs.to_str().expect("utf-8");
    assert_bad_input(
        &spotcal(&["homography", "--pairs", ps, "--method", "magic"]),
        "--method",
    );
    assert_bad_input(
        &spotcal(&["homography", "--pairs", ps, "--robust", "--threshold", "-1"]),
        "threshold",
    );
    assert_bad_input(&spotcal(&["homography"]), "--pairs");
}

#[test]
fn help_exits_0() {
    let out = spotcal(&["homography", "--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--pairs"));
    assert!(spotcal(&["--help"]).status.success());
}
