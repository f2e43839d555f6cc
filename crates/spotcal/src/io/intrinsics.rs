//! Camera intrinsics files (contract, "Camera intrinsics file (`--intrinsics FILE`)"):
//! spotcal's JSON `{"image_size", "camera_matrix", "dist_coeffs"}`, written by
//! [`intrinsics_json`] and embedded in the calibration file; and, recognised by content
//! when read, OpenCV FileStorage YAML or JSON and ROS `camera_info` YAML.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::nalgebra::Matrix3;

use super::matrix::{from_rows, rows};
use super::{IoError, field_err, read_text, to_value};

/// spotcal's intrinsics JSON (`dist_coeffs` in OpenCV's order k1, k2, p1, p2[, k3]).
#[derive(Serialize, Deserialize)]
pub(super) struct IntrinsicsFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    image_size: Option<[u32; 2]>,
    camera_matrix: [[f64; 3]; 3],
    dist_coeffs: Vec<f64>,
}

impl IntrinsicsFile {
    /// The file form of a camera.
    pub(super) fn from_camera(c: &Camera) -> Self {
        Self {
            image_size: c.image_size,
            camera_matrix: rows(&c.intrinsics.matrix()),
            dist_coeffs: c.distortion.to_opencv().to_vec(),
        }
    }

    /// The camera, validated; errors name `field.camera_matrix` and `field.dist_coeffs`.
    pub(super) fn to_camera(&self, path: &Path, field: &str) -> Result<Camera, IoError> {
        let km: Vec<f64> = self.camera_matrix.iter().flatten().copied().collect();
        check_ranges(path, &km, &self.dist_coeffs).map_err(|e| match e {
            IoError::Field {
                path,
                field: f,
                reason,
            } => IoError::Field {
                path,
                field: format!("{field}.{f}"),
                reason,
            },
            e => e,
        })?;
        let side = 1..=MAX_IMAGE_SIDE as u32;
        if let Some([w, h]) = self.image_size
            && !(side.contains(&w) && side.contains(&h))
        {
            return Err(field_err(
                path,
                &format!("{field}.image_size"),
                format!("must be two integers from 1 to {MAX_IMAGE_SIDE:e}, got [{w}, {h}]"),
            ));
        }
        let k = Intrinsics::from_matrix(&from_rows(&self.camera_matrix))
            .map_err(|e| field_err(path, &format!("{field}.camera_matrix"), e))?;
        let d = Distortion::from_opencv(&self.dist_coeffs)
            .map_err(|e| field_err(path, &format!("{field}.dist_coeffs"), e))?;
        let cam = Camera::new(k, d);
        Ok(match self.image_size {
            Some([w, h]) => cam.with_image_size(w, h),
            None => cam,
        })
    }
}

/// A camera as spotcal's intrinsics JSON.
pub fn intrinsics_json(c: &Camera) -> Value {
    to_value(&IntrinsicsFile::from_camera(c))
}

/// YAML to JSON (scalars, sequences, mappings with string keys).
fn yaml_to_json(y: &yaml_rust2::Yaml) -> Value {
    use yaml_rust2::Yaml;
    match y {
        Yaml::Real(r) => r.parse::<f64>().map_or(Value::Null, |v| json!(v)),
        Yaml::Integer(i) => json!(*i),
        Yaml::String(s) => json!(s),
        Yaml::Boolean(b) => json!(*b),
        Yaml::Array(a) => Value::Array(a.iter().map(yaml_to_json).collect()),
        Yaml::Hash(h) => Value::Object(
            h.iter()
                .filter_map(|(k, v)| k.as_str().map(|k| (k.to_owned(), yaml_to_json(v))))
                .collect(),
        ),
        _ => Value::Null,
    }
}

/// Refuse YAML with aliases (`*name`). Intrinsics files never need them, and expanding
/// them is exponential: a few hundred bytes of nested aliases (a "billion laughs") took
/// 5.9 GB. The event stream is scanned first, before anything is built.
fn refuse_yaml_aliases(path: &Path, body: &str) -> Result<(), IoError> {
    use yaml_rust2::parser::{Event, Parser};
    let mut parser = Parser::new_from_str(body);
    loop {
        match parser.next_token() {
            Ok((Event::StreamEnd, _)) => return Ok(()),
            Ok((Event::Alias(_), mark)) => {
                return Err(IoError::Parse {
                    path: path.to_owned(),
                    message: format!(
                        "YAML alias at line {}: aliases are not supported in intrinsics files",
                        mark.line()
                    ),
                });
            }
            Ok(_) => {}
            Err(e) => {
                return Err(IoError::Parse {
                    path: path.to_owned(),
                    message: format!("neither JSON nor YAML: {e}"),
                });
            }
        }
    }
}

/// Largest image side accepted, px.
const MAX_IMAGE_SIDE: f64 = 1.0e5;
/// Largest magnitude of a distortion coefficient: far beyond any lens model's (OpenCV's
/// rational model stays within a few hundred), small enough that the distortion
/// polynomial cannot overflow.
const MAX_DISTORTION: f64 = 1.0e4;
/// Largest focal length or principal-point coordinate magnitude, px.
const MAX_PIXELS: f64 = 1.0e7;

/// Range checks of the intrinsics' numbers (the geometry crate checks their consistency).
fn check_ranges(path: &Path, k: &[f64], d: &[f64]) -> Result<(), IoError> {
    if let Some((i, v)) = k.iter().enumerate().find(|(_, v)| !(v.abs() <= MAX_PIXELS)) {
        return Err(field_err(
            path,
            &format!("camera_matrix[{}][{}]", i / 3, i % 3),
            format!(
                "{} is not a number of pixels within +-{MAX_PIXELS:e}",
                super::short(*v)
            ),
        ));
    }
    if let Some((i, v)) = d
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.abs() <= MAX_DISTORTION))
    {
        return Err(field_err(
            path,
            &format!("dist_coeffs[{i}]"),
            format!("{} is outside +-{MAX_DISTORTION:e}", super::short(*v)),
        ));
    }
    Ok(())
}

/// The numbers of an OpenCV / ROS matrix node (`{rows, cols, data}`) or a plain array
/// (of numbers, or of rows).
fn matrix_data(v: &Value) -> Option<Vec<f64>> {
    let data = v.get("data").unwrap_or(v);
    let flat: Vec<&Value> = match data.as_array()? {
        rows if rows.iter().all(|r| r.is_array()) => rows
            .iter()
            .flat_map(|r| r.as_array().into_iter().flatten())
            .collect(),
        a => a.iter().collect(),
    };
    flat.iter().map(|x| x.as_f64()).collect()
}

/// The first present key of an object.
fn any_key<'a>(v: &'a Value, keys: &[&str]) -> Option<&'a Value> {
    keys.iter().find_map(|k| v.get(*k))
}

/// Read a camera intrinsics file, recognised by content: spotcal's JSON
/// (`image_size`, `camera_matrix` rows, `dist_coeffs`), OpenCV FileStorage YAML or JSON
/// (`camera_matrix` / `Camera_Matrix`, `distortion_coefficients` /
/// `Distortion_Coefficients`, `image_width`, `image_height`), or ROS `camera_info` YAML
/// (`distortion_model: plumb_bob`).
pub fn read_intrinsics(path: &Path) -> Result<Camera, IoError> {
    parse_intrinsics(&read_text(path)?, path)
}

/// [`read_intrinsics`] on the file's text, already read (`path` names it in errors).
pub fn parse_intrinsics(text: &str, path: &Path) -> Result<Camera, IoError> {
    // One reader for every dialect: the file is taken as a generic tree and searched for
    // each dialect's keys, so spotcal's JSON is not deserialized into `IntrinsicsFile`
    // here (that would give its own, different, messages and limits).
    let doc: Value = match serde_json::from_str::<Value>(text) {
        Ok(v) => v,
        Err(_) => {
            // OpenCV writes a non-standard "%YAML:1.0" directive: drop it.
            let body = if text.starts_with("%YAML:") {
                text.split_once('\n').map_or("", |(_, rest)| rest)
            } else {
                text
            };
            refuse_yaml_aliases(path, body)?;
            let docs = yaml_rust2::YamlLoader::load_from_str(body).map_err(|e| IoError::Parse {
                path: path.to_owned(),
                message: format!("neither JSON nor YAML: {e}"),
            })?;
            docs.first().map(yaml_to_json).unwrap_or(Value::Null)
        }
    };
    if let Some(model) = doc.get("distortion_model").and_then(|m| m.as_str())
        && model != "plumb_bob"
    {
        return Err(field_err(
            path,
            "distortion_model",
            format!("{model:?} is not supported (plumb_bob only)"),
        ));
    }
    let km = any_key(&doc, &["camera_matrix", "Camera_Matrix"])
        .and_then(matrix_data)
        .filter(|d| d.len() == 9)
        .ok_or_else(|| field_err(path, "camera_matrix", "missing, or not 3 x 3 numbers"))?;
    let dist_field = any_key(
        &doc,
        &[
            "dist_coeffs",
            "distortion_coefficients",
            "Distortion_Coefficients",
        ],
    )
    .and_then(matrix_data)
    .ok_or_else(|| field_err(path, "dist_coeffs", "missing, or not a list of numbers"))?;
    check_ranges(path, &km, &dist_field)?;
    let m = Matrix3::from_row_slice(&km);
    let k = Intrinsics::from_matrix(&m).map_err(|e| field_err(path, "camera_matrix", e))?;
    let d = Distortion::from_opencv(&dist_field).map_err(|e| field_err(path, "dist_coeffs", e))?;
    let cam = Camera::new(k, d);
    let size = match doc.get("image_size").and_then(matrix_data) {
        Some(s) if s.len() == 2 => Some([s[0], s[1]]),
        _ => match (
            doc.get("image_width").and_then(|v| v.as_f64()),
            doc.get("image_height").and_then(|v| v.as_f64()),
        ) {
            (Some(w), Some(h)) => Some([w, h]),
            _ => None,
        },
    };
    Ok(match size {
        Some([w, h])
            if (1.0..=MAX_IMAGE_SIDE).contains(&w)
                && (1.0..=MAX_IMAGE_SIDE).contains(&h)
                && w.fract() == 0.0
                && h.fract() == 0.0 =>
        {
            cam.with_image_size(w as u32, h as u32)
        }
        Some([w, h]) => {
            return Err(field_err(
                path,
                "image_size",
                format!(
                    "must be two integers from 1 to {MAX_IMAGE_SIDE:e}, got [{}, {}]",
                    super::short(w),
                    super::short(h)
                ),
            ));
        }
        None => cam,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::scratch;

    #[test]
    fn intrinsics_round_trip() {
        let k = Intrinsics::new(543.5, 541.25, 0.5, 320.0, 240.75).unwrap();
        let d = Distortion::from_opencv(&[-0.125, 0.0625, 0.001, -0.002, 0.01]).unwrap();
        for cam in [
            Camera::new(k, d),
            Camera::new(k, d).with_image_size(640, 480),
        ] {
            let path = scratch("intrinsics.json", &intrinsics_json(&cam));
            assert_eq!(read_intrinsics(&path).unwrap(), cam);
        }
    }
}
