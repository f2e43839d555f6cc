//! The target file (contract, "Target file (`--target FILE`)") and the output of
//! `spotcal camera calibrate`: spotcal JSON (a valid `--intrinsics` file with the
//! calibration's report), OpenCV FileStorage YAML and ROS `camera_info` YAML.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Value, json};
use spotcal_camera::{CameraCalibration, Target};
use spotcal_geometry::camera::Camera;

use super::layout::LayoutFile;
use super::{IoError, MAX_MM, bounded, field_err};

/// Largest number of rows or columns of a grid target.
const MAX_GRID_SIDE: usize = 1000;

#[derive(Deserialize)]
#[serde(untagged)]
enum TargetFile {
    Grid {
        kind: String,
        rows: usize,
        cols: usize,
        pitch: f64,
        radius: f64,
        #[serde(default)]
        polarity: Option<String>,
    },
    Layout {
        #[serde(flatten)]
        layout: LayoutFile,
        #[serde(default)]
        polarity: Option<String>,
    },
}

fn polarity(path: &Path, p: Option<&str>, default_dark: bool) -> Result<bool, IoError> {
    match p {
        None => Ok(default_dark),
        Some("dark") => Ok(true),
        Some("bright") => Ok(false),
        Some(other) => Err(field_err(
            path,
            "polarity",
            format!("{other:?} is not \"dark\" or \"bright\""),
        )),
    }
}

/// Read a target file: a circle grid (`kind` `circle-grid` or `asymmetric-circle-grid`,
/// dark by default) or a layout file (bright by default).
pub fn read_target(path: &Path) -> Result<Target, IoError> {
    parse_target(&super::read_text(path)?, path)
}

/// [`read_target`] on the file's text, already read (`path` names it in errors).
pub fn parse_target(text: &str, path: &Path) -> Result<Target, IoError> {
    let f: TargetFile = super::parse_json(text, path)?;
    match f {
        TargetFile::Grid {
            kind,
            rows,
            cols,
            pitch,
            radius,
            polarity: p,
        } => {
            for (field, n) in [("rows", rows), ("cols", cols)] {
                if !(2..=MAX_GRID_SIDE).contains(&n) {
                    return Err(field_err(
                        path,
                        field,
                        format!("{n} is not in 2..={MAX_GRID_SIDE}"),
                    ));
                }
            }
            bounded(path, "pitch", pitch, MAX_MM)?;
            bounded(path, "radius", radius, MAX_MM)?;
            let t = match kind.as_str() {
                "circle-grid" => Target::circle_grid(rows, cols, pitch, radius),
                "asymmetric-circle-grid" => {
                    Target::asymmetric_circle_grid(rows, cols, pitch, radius)
                }
                other => {
                    return Err(field_err(
                        path,
                        "kind",
                        format!("{other:?} is not \"circle-grid\" or \"asymmetric-circle-grid\""),
                    ));
                }
            }
            .map_err(|e| field_err(path, "target", e))?;
            Ok(t.dark(polarity(path, p.as_deref(), true)?))
        }
        TargetFile::Layout {
            layout,
            polarity: p,
        } => {
            let layout = layout.into_layout(path, "")?;
            Ok(Target::from_layout(&layout).dark(polarity(path, p.as_deref(), false)?))
        }
    }
}

/// The `spotcal camera calibrate` report: the intrinsics file's fields, the model, the
/// residual, standard deviations, per-view results (`images` names the views) and the
/// cross-validation.
pub fn camera_calibration_json(c: &CameraCalibration, images: &[String]) -> Value {
    let mut out = super::intrinsics_json(&c.camera);
    let sd = c.std();
    let coeffs = c.model.coefficients();
    let mut dist_std = [0.0; 5];
    for (slot, &i) in coeffs.iter().enumerate() {
        dist_std[i] = sd[4 + slot];
    }
    let views: Vec<Value> = c
        .views
        .iter()
        .zip(images)
        .map(|(v, name)| {
            let mut e = json!({
                "image": name,
                "used": v.used,
                "points": v.identified.len(),
                "rms_px": v.rms_px,
                "outliers": v.outliers,
                "outlier_view": v.outlier_view,
            });
            if v.used {
                e["ambiguous"] = json!(v.ambiguous);
            }
            if let Some(p) = &v.camera_from_target {
                e["camera_from_target"] = super::rigid_json(p);
            }
            if let Some(c) = &v.pose_covariance {
                let sd: Vec<f64> = (0..6).map(|i| c[(i, i)].max(0.0).sqrt()).collect();
                e["std"] = json!({"rotation_rad": &sd[..3], "translation": &sd[3..]});
            }
            if let Some(err) = &v.error {
                e["error"] = json!(err);
            }
            e
        })
        .collect();
    if let Some(obj) = out.as_object_mut() {
        obj.insert("model".into(), json!(c.model.name()));
        obj.insert("rms_px".into(), json!(c.rms_px));
        let mut std =
            json!({"fx": sd[0], "fy": sd[1], "cx": sd[2], "cy": sd[3], "dist_coeffs": dist_std});
        if c.skew {
            std["skew"] = json!(sd[4 + coeffs.len()]);
        }
        obj.insert("std".into(), std);
        obj.insert("skew_fitted".into(), json!(c.skew));
        obj.insert("variance_inflation".into(), json!(c.variance_inflation));
        obj.insert("iterations".into(), json!(c.iterations));
        obj.insert("views".into(), Value::Array(views));
        if let Some(cv) = &c.cross_validation {
            let candidates: Vec<Value> = c
                .candidates
                .iter()
                .map(|k| json!({"model": k.model.name(), "heldout_rms_px": k.heldout_rms_px}))
                .collect();
            obj.insert(
                "cross_validation".into(),
                json!({
                    "heldout_rms_px": cv.heldout_rms_px,
                    "per_view_rms_px": cv.per_view_rms_px,
                    "jackknife_std": {"fx": cv.jackknife_std[0], "fy": cv.jackknife_std[1],
                                      "cx": cv.jackknife_std[2], "cy": cv.jackknife_std[3]},
                    "candidates": candidates,
                }),
            );
        }
    }
    out
}

fn yaml_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// OpenCV FileStorage YAML (`cv::FileStorage` reads it; so does `--intrinsics`).
pub fn opencv_yaml(c: &Camera) -> String {
    let k = c.intrinsics.matrix();
    let kv: Vec<f64> = (0..9).map(|i| k[(i / 3, i % 3)]).collect();
    let [w, h] = c.image_size.unwrap_or([0, 0]);
    format!(
        "%YAML:1.0\n---\nimage_width: {w}\nimage_height: {h}\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ {} ]\n",
        yaml_list(&kv),
        yaml_list(&c.distortion.to_opencv())
    )
}

/// ROS `camera_info` YAML (`camera_calibration_parsers`; `--intrinsics` reads it).
pub fn ros_yaml(c: &Camera) -> String {
    let k = c.intrinsics.matrix();
    let kv: Vec<f64> = (0..9).map(|i| k[(i / 3, i % 3)]).collect();
    let [w, h] = c.image_size.unwrap_or([0, 0]);
    let p = [
        kv[0], kv[1], kv[2], 0.0, kv[3], kv[4], kv[5], 0.0, 0.0, 0.0, 1.0, 0.0,
    ];
    format!(
        "image_width: {w}\nimage_height: {h}\ncamera_name: spotcal\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{}]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{}]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{}]\n",
        yaml_list(&kv),
        yaml_list(&c.distortion.to_opencv()),
        yaml_list(&p)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::scratch;

    #[test]
    fn targets_are_read_with_their_polarity() {
        let g = scratch(
            "target-grid.json",
            &json!({"kind": "circle-grid", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}),
        );
        let t = read_target(&g).unwrap();
        assert_eq!(t.points.len(), 36);
        assert!(t.dark);
        let a = scratch(
            "target-asym.json",
            &json!({"kind": "asymmetric-circle-grid", "rows": 4, "cols": 11, "pitch": 40.0, "radius": 5.0, "polarity": "bright"}),
        );
        let t = read_target(&a).unwrap();
        assert_eq!(t.points.len(), 44);
        assert!(!t.dark);
        let l = scratch(
            "target-layout.json",
            &json!({"radius": 3.0, "leds": [{"id": "a", "x": 0.0, "y": 0.0}, {"id": "b", "x": 10.0, "y": 0.0}, {"id": "c", "x": 0.0, "y": 12.0}, {"id": "d", "x": 9.0, "y": 14.0}]}),
        );
        let t = read_target(&l).unwrap();
        assert_eq!(t.points.len(), 4);
        assert!(!t.dark);
        for (bad, field) in [
            (
                json!({"kind": "checkerboard", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}),
                "kind",
            ),
            (
                json!({"kind": "circle-grid", "rows": 1, "cols": 6, "pitch": 34.0, "radius": 11.4}),
                "rows",
            ),
            (
                json!({"kind": "circle-grid", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 20.0}),
                "radius",
            ),
            (
                json!({"kind": "circle-grid", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 1.0, "polarity": "grey"}),
                "polarity",
            ),
        ] {
            let p = scratch("target-bad.json", &bad);
            let e = read_target(&p).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }

    #[test]
    fn yaml_outputs_are_read_back_as_intrinsics() {
        let k =
            spotcal_geometry::camera::Intrinsics::new(543.25, 540.5, 0.0, 320.75, 240.25).unwrap();
        let d =
            spotcal_geometry::camera::Distortion::from_opencv(&[-0.25, 0.125, 0.001, -0.002, 0.03])
                .unwrap();
        let cam = Camera::new(k, d).with_image_size(640, 480);
        for (name, text) in [
            ("cam-opencv.yaml", opencv_yaml(&cam)),
            ("cam-ros.yaml", ros_yaml(&cam)),
        ] {
            let p =
                std::env::temp_dir().join(format!("spotcal-io-test-{}-{name}", std::process::id()));
            std::fs::write(&p, text).unwrap();
            let back = super::super::read_intrinsics(&p).unwrap();
            let _ = std::fs::remove_file(&p);
            // The YAML reader's float parsing may differ in the last bit.
            let (a, b) = (back.intrinsics.matrix(), cam.intrinsics.matrix());
            assert!((a - b).amax() < 1e-9, "{name}");
            let (da, db) = (back.distortion.to_opencv(), cam.distortion.to_opencv());
            assert!(
                da.iter().zip(&db).all(|(x, y)| (x - y).abs() < 1e-15),
                "{name}"
            );
            assert_eq!(back.image_size, cam.image_size);
        }
    }
}
