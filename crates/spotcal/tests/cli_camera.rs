//! `spotcal camera calibrate` against the contract, on the ViSP circle-grid photos
//! (`../shared/realdata/visp-circles/`, read in place; skipped when absent).

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

mod common;
use common::{assert_bad_input, json, spotcal};
use spotcal_testkit::realdata;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-camera-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn target() -> PathBuf {
    let p = dir().join("target.json");
    std::fs::write(
        &p,
        r#"{"kind": "circle-grid", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}"#,
    )
    .unwrap();
    p
}

fn photos() -> Option<Vec<String>> {
    (1..=5)
        .map(|k| {
            realdata(&format!("visp-circles/circles-0{k}.jpg")).map(|p| p.display().to_string())
        })
        .collect()
}

#[test]
fn calibrates_the_visp_photos_in_every_format() {
    let Some(photos) = photos() else {
        return;
    };
    let t = target();
    let out = dir().join("camera.json");
    let mut args: Vec<String> = ["camera", "calibrate", "--model", "k1", "--target"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(t.display().to_string());
    args.extend(photos.iter().cloned());
    args.extend(["-o".into(), out.display().to_string()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = json(&spotcal(&argv));
    for field in [
        "image_size",
        "camera_matrix",
        "dist_coeffs",
        "model",
        "rms_px",
        "std",
        "views",
        "cross_validation",
    ] {
        assert!(!v[field].is_null(), "missing {field}");
    }
    assert_eq!(v["model"], "k1");
    assert_eq!(v["image_size"], serde_json::json!([320, 240]));
    assert!(v["rms_px"].as_f64().unwrap() <= 0.305);
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 5);
    for view in views {
        assert_eq!(view["used"], true);
        assert_eq!(view["points"], 36);
        assert!(view["camera_from_target"]["rotation"].is_array());
        assert!(view["std"]["translation"][2].as_f64().unwrap() > 0.0);
    }
    assert!(v["cross_validation"]["heldout_rms_px"].as_f64().unwrap() > 0.0);
    // The output is an intrinsics file; so are the YAML forms.
    let cam = spotcal::io::read_intrinsics(&out).unwrap();
    assert!((cam.intrinsics.fu - v["camera_matrix"][0][0].as_f64().unwrap()).abs() < 1e-9);
    for format in ["opencv", "ros"] {
        let path = dir().join(format!("camera-{format}.yaml"));
        let mut a = args.clone();
        let n = a.len();
        a[n - 1] = path.display().to_string();
        a.extend(["--format".into(), format.into()]);
        let argv: Vec<&str> = a.iter().map(String::as_str).collect();
        json(&spotcal(&argv));
        let back = spotcal::io::read_intrinsics(&path).unwrap();
        // The YAML reader's float parsing may differ in the last bit.
        let (a, b) = (back.intrinsics.matrix(), cam.intrinsics.matrix());
        assert!((a - b).amax() < 1e-9, "{format}: {a} {b}");
        let (da, db) = (back.distortion.to_opencv(), cam.distortion.to_opencv());
        assert!(
            da.iter().zip(&db).all(|(x, y)| (x - y).abs() < 1e-12),
            "{format}"
        );
        assert_eq!(back.image_size, cam.image_size);
    }
}

#[test]
fn bad_targets_and_images_exit_2_with_one_line() {
    let d = dir();
    let bad = d.join("bad-target.json");
    std::fs::write(
        &bad,
        r#"{"kind": "checkerboard", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}"#,
    )
    .unwrap();
    let img = d.join("tiny.png");
    image::GrayImage::new(8, 8).save(&img).unwrap();
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            bad.to_str().unwrap(),
            img.to_str().unwrap(),
        ]),
        "kind",
    );
    let t = target();
    let other = d.join("other.png");
    image::GrayImage::new(9, 8).save(&other).unwrap();
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
            other.to_str().unwrap(),
        ]),
        "other.png",
    );
    // Blank images: no view has the target.
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
        ]),
        "not enough views",
    );
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
            "--model",
            "fisheye",
        ]),
        "--model",
    );
}
