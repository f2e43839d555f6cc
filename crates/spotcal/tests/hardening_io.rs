//! Issue 13, "Every front door hardened": the file readers and writers of the facade.
//! One test per row of the issue's table that the `io` module guards; each asserts the
//! contract's bad-input answer (exit 2, one line naming the file and field) and no panic.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use serde_json::{Value, json};

mod common;
use common::spotcal;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-hardening-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Exit 2, one line containing every needle, no panic.
fn refused(out: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err:?}");
    }
}

/// Seven pairs of a plane seen from 1 m (a valid `spotcal homography` input).
fn pairs() -> Value {
    let pts = [
        ([100.0, 120.0], [-150.0, -100.0]),
        ([900.0, 130.0], [150.0, -100.0]),
        ([880.0, 700.0], [150.0, 100.0]),
        ([120.0, 690.0], [-150.0, 100.0]),
        ([500.0, 400.0], [0.0, 0.0]),
        ([300.0, 260.0], [-75.0, -50.0]),
        ([700.0, 560.0], [75.0, 50.0]),
    ];
    json!({"pairs": pts.iter().map(|(i, p)| json!({"image": i, "plane": p})).collect::<Vec<_>>()})
}

fn intrinsics(k1: f64, size: Value) -> Value {
    json!({
        "image_size": size,
        "camera_matrix": [[2048.0, 0.0, 511.5], [0.0, 2048.0, 383.5], [0.0, 0.0, 1.0]],
        "dist_coeffs": [k1, 0.0, 0.0, 0.0, 0.0],
    })
}

#[test]
fn yaml_alias_bomb_is_refused_before_expansion() {
    let d = dir("yaml");
    // The "billion laughs": nine levels of nine aliases, 306 bytes, 9^9 leaves.
    let mut text = String::from(
        "a: &a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]\n",
    );
    for (prev, name) in ["a", "b", "c", "d", "e", "f", "g", "h"]
        .iter()
        .zip(["b", "c", "d", "e", "f", "g", "h", "i"])
    {
        text += &format!(
            "{name}: &{name} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
        );
    }
    let bomb = write(&d, "bomb.yaml", &text);
    let t = std::time::Instant::now();
    let e = spotcal::io::read_intrinsics(&bomb).unwrap_err().to_string();
    assert!(e.contains("alias"), "{e}");
    assert!(t.elapsed().as_secs() < 5, "took {:?}", t.elapsed());
    let samples = write(&d, "samples.json", r#"{"samples": []}"#);
    refused(
        &spotcal(&[
            "laser",
            "calibrate",
            "--intrinsics",
            bomb.to_str().unwrap(),
            "--samples",
            samples.to_str().unwrap(),
        ]),
        &["bomb.yaml", "alias"],
    );
    // An OpenCV YAML without aliases still reads.
    let ok = write(
        &d,
        "ok.yaml",
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [500., 0., 320., 0., 500., 240., 0., 0., 1.]\ndistortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 5\n  dt: d\n  data: [0.1, 0., 0., 0., 0.]\n",
    );
    assert_eq!(
        spotcal::io::read_intrinsics(&ok).unwrap().image_size,
        Some([640, 480])
    );
}

#[test]
fn reads_are_capped_dev_zero_included() {
    let d = dir("cap");
    let big = write(&d, "pairs.json", &pairs().to_string());
    // The cap is configurable: 100 bytes refuses this 600-byte file, naming it.
    let out = Command::new(env!("CARGO_BIN_EXE_spotcal"))
        .args(["homography", "--pairs", big.to_str().unwrap()])
        .env("SPOTCAL_MAX_INPUT_BYTES", "100")
        .output()
        .unwrap();
    refused(&out, &["pairs.json", "input limit of 100 bytes"]);
    // A device is read up to the cap, not until memory runs out.
    if std::path::Path::new("/dev/zero").exists() {
        let t = std::time::Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_spotcal"))
            .args(["detect", "/dev/zero"])
            .env("SPOTCAL_MAX_INPUT_BYTES", "10000000")
            .output()
            .unwrap();
        refused(&out, &["/dev/zero", "input limit"]);
        assert!(t.elapsed().as_secs() < 20);
    }
    // Under the default cap the same file is read.
    assert!(
        spotcal(&["homography", "--pairs", big.to_str().unwrap()])
            .status
            .success()
    );
}

#[test]
fn truncated_jpeg_is_an_error() {
    let d = dir("jpeg");
    // A 320 x 240 photo-like frame: a gradient with dark discs.
    let img = image::GrayImage::from_fn(320, 240, |x, y| {
        let (cx, cy) = ((x % 40) as f64 - 20.0, (y % 40) as f64 - 20.0);
        let v = if cx * cx + cy * cy < 64.0 {
            30
        } else {
            150 + (x / 8) as u8
        };
        image::Luma([v])
    });
    let full = d.join("full.jpg");
    img.save(&full).unwrap();
    let bytes = std::fs::read(&full).unwrap();
    assert!(
        spotcal(&["detect", "--polarity", "dark", full.to_str().unwrap()])
            .status
            .success()
    );
    for keep in [bytes.len() / 12, bytes.len() / 2, bytes.len() - 2] {
        let cut = d.join(format!("cut-{keep}.jpg"));
        std::fs::write(&cut, &bytes[..keep]).unwrap();
        refused(
            &spotcal(&["detect", cut.to_str().unwrap()]),
            &[cut.file_name().unwrap().to_str().unwrap(), "JPEG"],
        );
    }
}

#[test]
fn a_failed_write_to_stdout_is_an_error() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return;
    };
    let d = dir("stdout");
    let p = write(&d, "pairs.json", &pairs().to_string());
    let out = Command::new(env!("CARGO_BIN_EXE_spotcal"))
        .args(["homography", "--pairs", p.to_str().unwrap()])
        .stdout(Stdio::from(full))
        .output()
        .unwrap();
    refused(&out, &["<stdout>", "cannot write"]);
}

#[test]
fn intrinsics_out_of_range_name_the_field() {
    let d = dir("intr");
    let samples = write(&d, "samples.json", r#"{"samples": []}"#);
    for (name, value, field) in [
        (
            "k1.json",
            intrinsics(1e300, json!([1024, 768])),
            "dist_coeffs[0]",
        ),
        (
            "size.json",
            intrinsics(0.0, json!([1e20, 480])),
            "image_size",
        ),
    ] {
        let p = write(&d, name, &value.to_string());
        refused(
            &spotcal(&[
                "laser",
                "calibrate",
                "--intrinsics",
                p.to_str().unwrap(),
                "--samples",
                samples.to_str().unwrap(),
            ]),
            &[name, field],
        );
    }
}

#[test]
fn intrinsics_of_another_image_size_are_refused() {
    let d = dir("size");
    let img = image::GrayImage::from_pixel(1024, 768, image::Luma([10]));
    let frame = d.join("frame.png");
    img.save(&frame).unwrap();
    let layout =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/planar/layout.json");
    let k = write(
        &d,
        "k640.json",
        &intrinsics(0.0, json!([640, 480])).to_string(),
    );
    refused(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            layout.to_str().unwrap(),
            "--pose",
            "0,690,0",
            "--intrinsics",
            k.to_str().unwrap(),
            frame.to_str().unwrap(),
        ]),
        &["--intrinsics", "640 x 480", "1024 x 768"],
    );
}

#[test]
fn homography_point_far_out_names_the_pair() {
    let d = dir("far");
    let mut v = pairs();
    v["pairs"][3]["image"][0] = json!(1e200);
    let p = write(&d, "pairs.json", &v.to_string());
    refused(
        &spotcal(&["homography", "--pairs", p.to_str().unwrap()]),
        &["pairs.json", "pairs[3].image[0]"],
    );
}

#[test]
fn handeye_translation_far_out_names_the_pose() {
    let d = dir("handeye");
    let rigid = |t: [f64; 3]| json!({"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "translation": t});
    let poses: Vec<Value> = (0..4)
        .map(|i| {
            let t = if i == 2 {
                [1e6, 0.0, 0.0]
            } else {
                [10.0 * i as f64, 0.0, 0.0]
            };
            json!({"base_from_ee": rigid(t), "camera_from_target": rigid([0.0, 0.0, 500.0])})
        })
        .collect();
    let p = write(&d, "poses.json", &json!({ "poses": poses }).to_string());
    refused(
        &spotcal(&["handeye", "--poses", p.to_str().unwrap()]),
        &["poses.json", "poses[2].base_from_ee.translation[0]"],
    );
}

/// A calibration file as `planar calibrate` writes it (from the library, so the test
/// needs no image), then edited.
fn calibration_file(d: &std::path::Path, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/planar/layout.json");
    let layout = spotcal::io::read_layout(&path).unwrap();
    let h = spotcal::geometry::homography::Homography::from_image_from_plane(
        spotcal::geometry::nalgebra::Matrix3::new(
            2.5, 0.1, 360.0, -0.05, -2.4, 2100.0, 0.0, 2e-5, 1.0,
        ),
    )
    .unwrap();
    let pose = spotcal::planar::PlanarPose::new(0.0, 690.0, 0.0).unwrap();
    let mut v = json!({
        "ff_from_image": spotcal::io::matrix3_json(h.plane_from_image()),
        "layout": spotcal::io::layout_json(&layout),
        "pose": [pose.a, pose.b, pose.phi],
        "identified": layout.leds().iter().map(|l| l.id.clone()).collect::<Vec<_>>(),
        "rms_mm": 0.01, "rms_px": 0.02, "method": "centre_ml",
        "covariance": (0..8).map(|r| (0..8).map(|c| if r == c { 1e-8 } else { 0.0 }).collect::<Vec<f64>>()).collect::<Vec<_>>(),
        "contour_offset_px": 0.1,
    });
    edit(&mut v);
    let p = d.join("calibration.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

#[test]
fn calibration_file_covariance_and_offset_are_checked() {
    let d = dir("cal");
    let img = image::GrayImage::from_pixel(64, 64, image::Luma([10]));
    let frame = d.join("frame.png");
    img.save(&frame).unwrap();
    // The unedited file is accepted (the image has no plate: that error is per image).
    let ok = calibration_file(&d, |_| {});
    assert!(spotcal::io::read_calibration(&ok).is_ok());
    type Edit = Box<dyn FnOnce(&mut Value)>;
    let cases: [(&str, Edit); 4] = [
        (
            "covariance[0][0]",
            Box::new(|v| v["covariance"][0][0] = json!(1e308)),
        ),
        (
            "positive semi-definite",
            Box::new(|v| v["covariance"][1][1] = json!(-1.0)),
        ),
        (
            "not symmetric",
            Box::new(|v| v["covariance"][0][3] = json!(1e-9)),
        ),
        (
            "contour_offset_px",
            Box::new(|v| v["contour_offset_px"] = json!(1e308)),
        ),
    ];
    for (needle, edit) in cases {
        let p = calibration_file(&d, edit);
        refused(
            &spotcal(&[
                "planar",
                "measure",
                "--calibration",
                p.to_str().unwrap(),
                frame.to_str().unwrap(),
            ]),
            &["calibration.json", needle],
        );
    }
}

#[test]
fn clap_errors_are_one_line_naming_the_option() {
    let layout =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/planar/layout.json");
    let out = spotcal(&[
        "planar",
        "calibrate",
        "--layout",
        layout.to_str().unwrap(),
        "--pose",
        "0,690,zero",
        "x.png",
    ]);
    refused(&out, &["--pose: ", "zero"]);
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("spotcal: --pose: "));
    refused(
        &spotcal(&["detect", "--no-such-option", "x.png"]),
        &["--no-such-option"],
    );
}
