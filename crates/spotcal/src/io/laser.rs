//! Files of `spotcal laser calibrate` and `spotcal handeye`: rigid transforms, laser
//! samples and the calibration report.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Value, json};
use spotcal_geometry::nalgebra::{Isometry3, Matrix3, Point2, Translation3};
use spotcal_geometry::rotation::{EulerZyx, rotation_from_matrix};
use spotcal_laser::{LaserCalibration, LaserParams, OriginAxis, Sample, Start};

use super::{IoError, field_err, matrix3_json, read_json};

/// A rigid transform in a file: `{"rotation": [[3x3]], "translation": [x, y, z]}`.
#[derive(Deserialize)]
pub(crate) struct RigidEntry {
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
}

/// Rotation matrices in files must be orthonormal to this (max deviation of `R^T R`
/// from I); they are then projected onto SO(3).
pub const ROTATION_FILE_TOLERANCE: f64 = 1e-6;

impl RigidEntry {
    pub(crate) fn to_isometry(&self, path: &Path, field: &str) -> Result<Isometry3<f64>, IoError> {
        let r = &self.rotation;
        let m = Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        );
        if m.iter()
            .chain(self.translation.iter())
            .any(|v| !v.is_finite())
        {
            return Err(field_err(path, field, "not finite"));
        }
        let rot = rotation_from_matrix(&m, ROTATION_FILE_TOLERANCE)
            .map_err(|e| field_err(path, &format!("{field}.rotation"), e))?;
        let t = self.translation;
        Ok(Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            rot.into(),
        ))
    }
}

/// A rigid transform as `{"rotation": [[..]], "translation": [..]}`.
pub fn rigid_json(iso: &Isometry3<f64>) -> Value {
    let t = iso.translation.vector;
    json!({
        "rotation": matrix3_json(iso.rotation.to_rotation_matrix().matrix()),
        "translation": [t.x, t.y, t.z],
    })
}

#[derive(Deserialize)]
struct SamplesFile {
    samples: Vec<SampleEntry>,
}

#[derive(Deserialize)]
struct SampleEntry {
    base_from_ee: RigidEntry,
    pixel: [f64; 2],
}

/// Read `{"samples": [{"base_from_ee": {rotation, translation}, "pixel": [u, v]}, ...]}`.
pub fn read_laser_samples(path: &Path) -> Result<Vec<Sample>, IoError> {
    let f: SamplesFile = read_json(path)?;
    f.samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let pose = s
                .base_from_ee
                .to_isometry(path, &format!("samples[{i}].base_from_ee"))?;
            if s.pixel.iter().any(|v| !v.is_finite()) {
                return Err(field_err(
                    path,
                    &format!("samples[{i}].pixel"),
                    "not finite",
                ));
            }
            Ok(Sample::new(pose, Point2::new(s.pixel[0], s.pixel[1])))
        })
        .collect()
}

/// The samples file as JSON (for generators).
pub fn laser_samples_json(samples: &[Sample]) -> Value {
    let list: Vec<Value> = samples
        .iter()
        .map(|s| json!({"base_from_ee": rigid_json(&s.base_from_ee), "pixel": [s.pixel.x, s.pixel.y]}))
        .collect();
    json!({ "samples": list })
}

fn axis_name(a: OriginAxis) -> &'static str {
    match a {
        OriginAxis::X => "x",
        OriginAxis::Y => "y",
        OriginAxis::Z => "z",
    }
}

/// The 13 parameters as the contract's objects (`base_from_camera`, `laser`, `plane`),
/// with the human-facing angles in degrees beside them.
pub fn laser_params_json(p: &LaserParams) -> Value {
    let u = p.beam.direction_ee;
    let o = p.beam.origin_ee;
    let n = p.plane.normal_camera;
    let e = EulerZyx::from_rotation(&p.base_from_camera.rotation.to_rotation_matrix()).to_degrees();
    let [th, ph] = p.beam.spherical();
    let mut bfc = rigid_json(&p.base_from_camera);
    bfc["euler_zyx_deg"] = json!(e);
    json!({
        "base_from_camera": bfc,
        "laser": {
            "direction_ee": [u.x, u.y, u.z],
            "origin_ee": [o.x, o.y, o.z],
            "origin_axis": axis_name(p.beam.axis),
            "theta_phi_deg": [th.to_degrees(), ph.to_degrees()],
        },
        "plane": {"normal_camera": [n.x, n.y, n.z], "distance": p.plane.distance},
    })
}

/// The `spotcal laser calibrate` output (contract fields plus residuals and diagnostics).
///
/// `residuals_px[i]` is sample i's `measured - predicted` pixel, or `[]` where the model
/// puts no spot for it.
pub fn laser_calibration_json(c: &LaserCalibration) -> Value {
    let mut v = laser_params_json(&c.params);
    let s = &c.std;
    v["rms_px"] = json!(c.rms_px);
    v["sigma_px"] = json!(c.sigma_px);
    v["std"] = json!({
        "base_from_camera_rotation_rad": s.base_from_camera_rotation_rad,
        "base_from_camera_translation": s.base_from_camera_translation,
        "direction_ee_rad": s.direction_ee_rad,
        "origin_ee": s.origin_ee,
        "plane": s.plane,
    });
    v["closed_form"] = match &c.closed_form {
        Ok(cf) => laser_params_json(&cf.params),
        Err(e) => json!({"error": e.to_string()}),
    };
    v["start"] = match c.start {
        Start::ClosedForm => json!("closed_form"),
        Start::PlaneFirst { normal } => json!({"plane_first": normal}),
        Start::Given => json!("given"),
        _ => json!("other"),
    };
    v["outliers"] = json!(c.outliers);
    v["residuals_px"] = c
        .residuals
        .iter()
        .map(|r| r.map_or(json!([]), |r| json!([r.x, r.y])))
        .collect();
    v["iterations"] = json!(c.iterations);
    v["converged"] = json!(c.converged);
    v
}
