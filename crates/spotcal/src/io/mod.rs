//! File formats of the command-line contract (`../shared/cli-contract.md`).
//!
//! Readers return typed values and an [`IoError`] that names the file and the field;
//! writers produce `serde_json::Value`s whose numbers are finite (JSON has no NaN).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::{Value, json};
use spotcal_geometry::homography::Homography;
use spotcal_geometry::nalgebra::{Matrix3, Point2};
use thiserror::Error;

mod handeye;
pub use handeye::{handeye_json, handeye_poses_json, read_handeye_poses};
mod laser;
pub use laser::{
    ROTATION_FILE_TOLERANCE, laser_calibration_json, laser_params_json, laser_samples_json,
    read_laser_samples, rigid_json,
};
mod pdtpm;
pub use pdtpm::{
    geometry_json, kinematic_calibration_json, measurements_json, read_geometry, read_measurements,
};

/// Errors reading or writing contract files.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid JSON of the expected shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column.
        message: String,
    },
    /// A field has an invalid value.
    #[error("{path}: field {field}: {reason}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `pairs[3].image`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A value to be written is not finite.
    #[error("output field {field} is not finite")]
    NonFiniteOutput {
        /// The field.
        field: String,
    },
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, IoError> {
    let text = std::fs::read_to_string(path).map_err(|source| IoError::Read {
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| IoError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// Parse a comma-separated list of finite numbers (`--pose A,B,PHI` and the like; a
/// leading minus sign is fine).
pub fn parse_numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{x:?} is not a finite number"))
        })
        .collect()
}

/// Read and decode an image file (PNG, TIFF, PGM, BMP, JPEG; 8 or 16 bit; colour is
/// converted to gray).
pub fn read_frame(path: &Path) -> Result<spotcal_spots::Frame, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Read {
        path: path.to_owned(),
        source,
    })?;
    spotcal_spots::Frame::decode(&bytes).map_err(|e| IoError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// One spot as the `spotcal detect` output object: the contract's `x, y, area, peak,
/// saturated` plus extras; contour points only when `with_contour`.
pub fn spot_json(s: &spotcal_spots::Spot, with_contour: bool) -> Value {
    let method = match s.method {
        spotcal_spots::CentreMethod::Centroid => "centroid",
        spotcal_spots::CentreMethod::DiscFit => "disc_fit",
        spotcal_spots::CentreMethod::Laser => "laser",
        _ => "other",
    };
    let mut v = json!({
        "x": s.centre.x, "y": s.centre.y, "area": s.area, "peak": s.peak,
        "saturated": s.saturated, "touches_border": s.touches_border,
        "method": method, "radius": s.radius, "background": s.background,
        "amplitude": s.amplitude, "flux": s.flux,
        "centroid": [s.centroid.x, s.centroid.y], "bbox": s.bbox,
    });
    if let Some(obj) = v.as_object_mut() {
        if let Some(std) = s.centre_std {
            obj.insert("std".into(), json!(std));
        }
        if let Some(e) = &s.ellipse {
            obj.insert(
                "ellipse".into(),
                json!({"centre": [e.centre.x, e.centre.y], "semi_major": e.semi_major,
                       "semi_minor": e.semi_minor, "angle": e.angle}),
            );
        }
        if with_contour {
            let pts: Vec<[f64; 2]> = s.contour.iter().map(|p| [p.x, p.y]).collect();
            obj.insert("contour".into(), json!(pts));
        }
    }
    v
}

#[derive(Deserialize)]
struct LayoutFile {
    radius: f64,
    leds: Vec<LedEntry>,
}

#[derive(Deserialize)]
struct LedEntry {
    id: String,
    x: f64,
    y: f64,
}

fn field_err(path: &Path, field: &str, reason: impl std::fmt::Display) -> IoError {
    IoError::Field {
        path: path.to_owned(),
        field: field.to_owned(),
        reason: reason.to_string(),
    }
}

fn layout_from(
    path: &Path,
    f: LayoutFile,
    field: &str,
) -> Result<spotcal_planar::LedLayout, IoError> {
    let leds = f
        .leds
        .into_iter()
        .map(|l| spotcal_planar::Led {
            id: l.id,
            position: Point2::new(l.x, l.y),
        })
        .collect();
    spotcal_planar::LedLayout::new(f.radius, leds).map_err(|e| field_err(path, field, e))
}

/// Read an LED layout file `{"radius": r, "leds": [{"id", "x", "y"}, ...]}`.
pub fn read_layout(path: &Path) -> Result<spotcal_planar::LedLayout, IoError> {
    let f: LayoutFile = read_json(path)?;
    layout_from(path, f, "leds")
}

/// A layout as JSON.
pub fn layout_json(l: &spotcal_planar::LedLayout) -> Value {
    let leds: Vec<Value> = l
        .leds()
        .iter()
        .map(|x| json!({"id": x.id, "x": x.position.x, "y": x.position.y}))
        .collect();
    json!({"radius": l.radius(), "leds": leds})
}

fn method_name(m: spotcal_planar::CalibrationMethod) -> &'static str {
    match m {
        spotcal_planar::CalibrationMethod::ClosedForm => "closed_form",
        spotcal_planar::CalibrationMethod::CentreMl => "centre_ml",
        _ => "contours",
    }
}

/// The calibration file / `spotcal planar calibrate` output.
pub fn calibration_json(c: &spotcal_planar::Calibration) -> Value {
    let mut v = json!({
        "ff_from_image": matrix3_json(c.ff_from_image.plane_from_image()),
        "image_from_ff": matrix3_json(c.ff_from_image.image_from_plane()),
        "layout": layout_json(&c.layout),
        "pose": [c.pose.a, c.pose.b, c.pose.phi],
        "identified": c.identified,
        "rms_mm": c.rms_mm,
        "rms_px": c.rms_px,
        "method": method_name(c.method),
        "ambiguous": c.ambiguous,
    });
    if let Some(obj) = v.as_object_mut() {
        if let Some(cov) = &c.covariance {
            let rows: Vec<Vec<f64>> = (0..8)
                .map(|r| (0..8).map(|k| cov[(r, k)]).collect())
                .collect();
            obj.insert("covariance".into(), json!(rows));
        }
        if let Some(d) = c.radius_offset {
            obj.insert("contour_offset_px".into(), json!(d));
        }
        if let Some(cam) = &c.camera {
            obj.insert("intrinsics".into(), intrinsics_json(cam));
        }
    }
    v
}

#[derive(Deserialize)]
struct CalibrationFile {
    ff_from_image: [[f64; 3]; 3],
    layout: LayoutFile,
    pose: [f64; 3],
    identified: Vec<String>,
    #[serde(default)]
    rms_mm: f64,
    #[serde(default)]
    rms_px: f64,
    #[serde(default)]
    method: Option<String>,
    #[serde(default)]
    covariance: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    contour_offset_px: Option<f64>,
    #[serde(default)]
    intrinsics: Option<IntrinsicsFile>,
}

/// Read a calibration file written by `spotcal planar calibrate`.
pub fn read_calibration(path: &Path) -> Result<spotcal_planar::Calibration, IoError> {
    let f: CalibrationFile = read_json(path)?;
    let m = Matrix3::from_fn(|r, c| f.ff_from_image[r][c]);
    let h =
        Homography::from_plane_from_image(m).map_err(|e| field_err(path, "ff_from_image", e))?;
    let layout = layout_from(path, f.layout, "layout")?;
    let pose = spotcal_planar::PlanarPose::new(f.pose[0], f.pose[1], f.pose[2])
        .map_err(|e| field_err(path, "pose", e))?;
    let method = match f.method.as_deref() {
        None | Some("contours") => spotcal_planar::CalibrationMethod::Contours,
        Some("centre_ml") => spotcal_planar::CalibrationMethod::CentreMl,
        Some("closed_form") => spotcal_planar::CalibrationMethod::ClosedForm,
        Some(other) => {
            return Err(field_err(
                path,
                "method",
                format!("unknown method {other:?}"),
            ));
        }
    };
    let covariance = match f.covariance {
        None => None,
        Some(rows) => {
            if rows.len() != 8 || rows.iter().any(|r| r.len() != 8) {
                return Err(field_err(path, "covariance", "must be 8 x 8"));
            }
            Some(spotcal_geometry::nalgebra::SMatrix::<f64, 8, 8>::from_fn(
                |r, c| rows[r][c],
            ))
        }
    };
    spotcal_planar::Calibration::from_parts(
        h,
        layout,
        pose,
        f.identified,
        f.rms_mm,
        f.rms_px,
        method,
        covariance,
        f.contour_offset_px,
        match f.intrinsics {
            None => None,
            Some(i) => {
                let m = Matrix3::from_fn(|r, c| i.camera_matrix[r][c]);
                let k = spotcal_geometry::camera::Intrinsics::from_matrix(&m)
                    .map_err(|e| field_err(path, "intrinsics.camera_matrix", e))?;
                let d = spotcal_geometry::camera::Distortion::from_opencv(&i.dist_coeffs)
                    .map_err(|e| field_err(path, "intrinsics.dist_coeffs", e))?;
                let cam = spotcal_geometry::camera::Camera::new(k, d);
                Some(match i.image_size {
                    Some([w, h]) => cam.with_image_size(w, h),
                    None => cam,
                })
            }
        },
    )
    .map_err(|e| field_err(path, "identified", e))
}

#[derive(Deserialize)]
struct IntrinsicsFile {
    image_size: Option<[u32; 2]>,
    camera_matrix: [[f64; 3]; 3],
    dist_coeffs: Vec<f64>,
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
pub fn read_intrinsics(path: &Path) -> Result<spotcal_geometry::camera::Camera, IoError> {
    let text = std::fs::read_to_string(path).map_err(|source| IoError::Read {
        path: path.to_owned(),
        source,
    })?;
    let doc: Value = match serde_json::from_str::<Value>(&text) {
        Ok(v) => v,
        Err(_) => {
            // OpenCV writes a non-standard "%YAML:1.0" directive: drop it.
            let body = if text.starts_with("%YAML:") {
                text.split_once('\n').map_or("", |(_, rest)| rest)
            } else {
                &text
            };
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
    let m = Matrix3::from_row_slice(&km);
    let k = spotcal_geometry::camera::Intrinsics::from_matrix(&m)
        .map_err(|e| field_err(path, "camera_matrix", e))?;
    let dist = any_key(
        &doc,
        &[
            "dist_coeffs",
            "distortion_coefficients",
            "Distortion_Coefficients",
        ],
    )
    .and_then(matrix_data)
    .ok_or_else(|| field_err(path, "dist_coeffs", "missing, or not a list of numbers"))?;
    let d = spotcal_geometry::camera::Distortion::from_opencv(&dist)
        .map_err(|e| field_err(path, "dist_coeffs", e))?;
    let cam = spotcal_geometry::camera::Camera::new(k, d);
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
        Some([w, h]) if w >= 1.0 && h >= 1.0 && w.fract() == 0.0 && h.fract() == 0.0 => {
            cam.with_image_size(w as u32, h as u32)
        }
        Some(_) => {
            return Err(field_err(
                path,
                "image_size",
                "must be two positive integers",
            ));
        }
        None => cam,
    })
}

/// A camera as spotcal's intrinsics JSON.
pub fn intrinsics_json(c: &spotcal_geometry::camera::Camera) -> Value {
    let mut v = json!({
        "camera_matrix": matrix3_json(&c.intrinsics.matrix()),
        "dist_coeffs": c.distortion.to_opencv(),
    });
    if let (Some(obj), Some(size)) = (v.as_object_mut(), c.image_size) {
        obj.insert("image_size".into(), json!(size));
    }
    v
}

/// Point correspondences of a homography pairs file.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Pairs {
    /// Image points, px.
    pub image: Vec<Point2<f64>>,
    /// Plane points, mm.
    pub plane: Vec<Point2<f64>>,
}

impl Pairs {
    /// Pairs from two equally long point lists (`None` if their lengths differ).
    pub fn new(image: Vec<Point2<f64>>, plane: Vec<Point2<f64>>) -> Option<Self> {
        (image.len() == plane.len()).then_some(Self { image, plane })
    }
}

// Readers ignore fields they do not know (the contract lets writers add fields).
#[derive(Deserialize)]
struct PairsFile {
    pairs: Vec<PairEntry>,
}

#[derive(Deserialize)]
struct PairEntry {
    image: [f64; 2],
    plane: [f64; 2],
}

/// Read `{"pairs": [{"image": [u, v], "plane": [x, y]}, ...]}`.
pub fn read_pairs(path: &Path) -> Result<Pairs, IoError> {
    let file: PairsFile = read_json(path)?;
    let mut image = Vec::with_capacity(file.pairs.len());
    let mut plane = Vec::with_capacity(file.pairs.len());
    for (i, p) in file.pairs.iter().enumerate() {
        for (name, v) in [("image", p.image), ("plane", p.plane)] {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(IoError::Field {
                    path: path.to_owned(),
                    field: format!("pairs[{i}].{name}"),
                    reason: "not finite".into(),
                });
            }
        }
        image.push(Point2::new(p.image[0], p.image[1]));
        plane.push(Point2::new(p.plane[0], p.plane[1]));
    }
    Ok(Pairs { image, plane })
}

/// The pairs file as JSON (for generators).
pub fn pairs_json(pairs: &Pairs) -> Value {
    let list: Vec<Value> = pairs
        .image
        .iter()
        .zip(&pairs.plane)
        .map(|(i, p)| json!({"image": [i.x, i.y], "plane": [p.x, p.y]}))
        .collect();
    json!({ "pairs": list })
}

/// A 3x3 matrix as an array of rows.
pub fn matrix3_json(m: &Matrix3<f64>) -> Value {
    json!([
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]]
    ])
}

/// Check that every number in a JSON value is finite (serde_json writes NaN as null).
pub fn ensure_finite(value: &Value, field: &str) -> Result<(), IoError> {
    match value {
        Value::Number(n) if n.as_f64().is_some_and(|v| !v.is_finite()) => {
            Err(IoError::NonFiniteOutput {
                field: field.to_owned(),
            })
        }
        Value::Null => Err(IoError::NonFiniteOutput {
            field: field.to_owned(),
        }),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| ensure_finite(v, &format!("{field}[{i}]"))),
        Value::Object(o) => o
            .iter()
            .try_for_each(|(k, v)| ensure_finite(v, &format!("{field}.{k}"))),
        _ => Ok(()),
    }
}

/// The `spotcal homography` output object (contract fields plus extras).
pub fn homography_json(h: &Homography, rms_px: f64, method: &str, refine: &str) -> Value {
    json!({
        "plane_from_image": matrix3_json(h.plane_from_image()),
        "image_from_plane": matrix3_json(h.image_from_plane()),
        "rms_px": rms_px,
        "method": method,
        "refine": refine,
    })
}

/// Write JSON to a file, or to stdout when `path` is `None`.
pub fn write_json(value: &Value, path: Option<&Path>) -> Result<(), IoError> {
    ensure_finite(value, "output")?;
    let text = to_pretty_string(value) + "\n";
    match path {
        Some(p) => std::fs::write(p, text).map_err(|source| IoError::Write {
            path: p.to_owned(),
            source,
        }),
        None => {
            use std::io::Write;
            // A closed stdout (e.g. `| head`) is not worth a panic.
            let _ = std::io::stdout().write_all(text.as_bytes());
            Ok(())
        }
    }
}

/// Indented JSON with short arrays of numbers (vectors, matrix rows) kept on one line.
pub fn to_pretty_string(value: &Value) -> String {
    let mut text = String::new();
    pretty(value, 0, &mut text);
    text
}

fn is_flat(v: &Value) -> bool {
    match v {
        Value::Array(a) => a.iter().all(|x| !x.is_array() && !x.is_object()),
        _ => true,
    }
}

fn pretty(value: &Value, indent: usize, out: &mut String) {
    let pad = |n: usize| "  ".repeat(n);
    match value {
        Value::Array(a) if is_flat(value) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&x.to_string());
            }
            out.push(']');
        }
        Value::Array(a) if a.len() <= 4 && a.iter().all(|x| x.is_array() && is_flat(x)) => {
            // A small matrix: one row per line.
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(",\n");
                    out.push_str(&pad(indent + 1));
                }
                pretty(x, indent + 1, out);
            }
            out.push(']');
        }
        Value::Array(a) => {
            out.push_str("[\n");
            for (i, x) in a.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                pretty(x, indent + 1, out);
                out.push_str(if i + 1 < a.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        Value::Object(o) if o.is_empty() => out.push_str("{}"),
        Value::Object(o) => {
            out.push_str("{\n");
            for (i, (k, x)) in o.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&Value::String(k.clone()).to_string());
                out.push_str(": ");
                pretty(x, indent + 1, out);
                out.push_str(if i + 1 < o.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn pretty_output_is_valid_json_with_rows_on_lines() {
        let v = json!({"m": [[1.0, 2.0], [3.0, 4.0]], "v": [1, 2, 3], "s": "x", "o": {"a": []},
                       "list": [{"a": 1}, {"b": [0.5]}]});
        let text = to_pretty_string(&v);
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
        assert!(text.contains("[[1.0, 2.0],\n"), "{text}");
    }

    use super::*;

    #[test]
    fn ensure_finite_finds_nulls() {
        assert!(ensure_finite(&json!({"a": [1.0, 2.0]}), "x").is_ok());
        let err = ensure_finite(&json!({"a": [1.0, null]}), "x").unwrap_err();
        assert!(err.to_string().contains("x.a[1]"));
    }
}
