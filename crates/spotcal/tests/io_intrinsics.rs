//! The contract's camera intrinsics files, recognised by content: spotcal's JSON,
//! OpenCV FileStorage YAML and JSON (both spellings), ROS camera_info YAML.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use spotcal::io::{IoError, read_intrinsics};

fn file(name: &str, text: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-intrinsics-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn every_contract_format_reads_the_same_camera() {
    let spotcal = file(
        "spotcal.json",
        r#"{"image_size": [640, 480],
            "camera_matrix": [[543.0, 27.15, 320.0], [0.0, 543.0, 240.0], [0.0, 0.0, 1.0]],
            "dist_coeffs": [0.1, -0.2, 0.001, 0.002]}"#,
    );
    let opencv_yaml = file(
        "opencv.yml",
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 543., 27.15, 320., 0., 543., 240., 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0.1, -0.2, 1.0000000000000000e-03, 2.0e-03 ]\n",
    );
    let opencv_caps = file(
        "opencv-caps.yml",
        "%YAML:1.0\nimage_width: 640\nimage_height: 480\nCamera_Matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 543., 27.15, 320., 0, 543., 240., 0, 0, 1 ]\nDistortion_Coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0.1, -0.2, 0.001, 0.002 ]\n",
    );
    let opencv_json = file(
        "opencv.json",
        r#"{"image_width": 640, "image_height": 480,
            "camera_matrix": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
                              "data": [543.0, 27.15, 320.0, 0.0, 543.0, 240.0, 0.0, 0.0, 1.0]},
            "distortion_coefficients": {"type_id": "opencv-matrix", "rows": 1, "cols": 4, "dt": "d",
                                        "data": [0.1, -0.2, 0.001, 0.002]}}"#,
    );
    let ros = file(
        "ros.yaml",
        "image_width: 640\nimage_height: 480\ncamera_name: narrow_stereo\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [543.0, 27.15, 320.0, 0.0, 543.0, 240.0, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.1, -0.2, 0.001, 0.002, 0.0]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n",
    );
    let reference = read_intrinsics(&spotcal).unwrap();
    assert_eq!(reference.image_size, Some([640, 480]));
    assert_eq!(reference.intrinsics.skew, 27.15);
    assert_eq!(
        reference.distortion.to_opencv(),
        [0.1, -0.2, 0.001, 0.002, 0.0]
    );
    for p in [opencv_yaml, opencv_caps, opencv_json, ros] {
        let c = read_intrinsics(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(c, reference, "{}", p.display());
    }
}

#[test]
fn bad_intrinsics_files_name_the_field() {
    let cases = [
        (
            "model.yaml",
            "camera_matrix:\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\ndistortion_model: equidistant\ndistortion_coefficients:\n  data: [0, 0, 0, 0]\n",
            "distortion_model",
        ),
        (
            "nok.json",
            r#"{"dist_coeffs": [0, 0, 0, 0]}"#,
            "camera_matrix",
        ),
        (
            "two.json",
            r#"{"camera_matrix": [[1, 0], [0, 1]], "dist_coeffs": [0, 0, 0, 0]}"#,
            "camera_matrix",
        ),
        (
            "lower.json",
            r#"{"camera_matrix": [[500, 0, 320], [1, 500, 240], [0, 0, 1]], "dist_coeffs": [0, 0, 0, 0]}"#,
            "camera_matrix",
        ),
        (
            "nodist.json",
            r#"{"camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]]}"#,
            "dist_coeffs",
        ),
        (
            "short.json",
            r#"{"camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]], "dist_coeffs": [0.1]}"#,
            "dist_coeffs",
        ),
        (
            "size.json",
            r#"{"image_size": [0, 480], "camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]], "dist_coeffs": [0, 0, 0, 0]}"#,
            "image_size",
        ),
    ];
    for (name, text, field) in cases {
        let err = read_intrinsics(&file(name, text)).unwrap_err();
        assert!(matches!(err, IoError::Field { .. }), "{name}: {err}");
        assert!(err.to_string().contains(field), "{name}: {err}");
    }
    let garbage = read_intrinsics(&file("garbage.txt", "{{{ not: [valid")).unwrap_err();
    assert!(
        matches!(garbage, IoError::Parse { .. } | IoError::Field { .. }),
        "{garbage}"
    );
}
