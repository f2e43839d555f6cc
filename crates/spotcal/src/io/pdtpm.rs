//! Files of `spotcal pdtpm`: the PDTPM geometry, calibration measurements and the
//! kinematic calibration report.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Value, json};
use spotcal_geometry::nalgebra::{Matrix3, Point2, Vector2, Vector3};
use spotcal_kinematics::calibration::{KinematicCalibration, Measurement, Method, Rms};
use spotcal_kinematics::{Geometry, KinematicsError, Leg, Line2, PlanarPose};

use super::{IoError, field_err, matrix3_json, read_json};

#[derive(Deserialize)]
struct GeometryFile {
    legs: Vec<LegEntry>,
}

#[derive(Deserialize)]
struct LegEntry {
    fixed: LineEntry,
    rail: LineEntry,
    scale: f64,
    offset: f64,
}

#[derive(Deserialize)]
struct LineEntry {
    point: [f64; 2],
    direction: [f64; 2],
}

fn kinematics_reason(e: KinematicsError) -> String {
    match e {
        KinematicsError::InvalidGeometry { reason, .. } => reason,
        e => e.to_string(),
    }
}

fn line(path: &Path, field: &str, l: &LineEntry) -> Result<Line2, IoError> {
    Line2::new(
        Point2::new(l.point[0], l.point[1]),
        Vector2::new(l.direction[0], l.direction[1]),
    )
    .map_err(|e| field_err(path, field, kinematics_reason(e)))
}

/// Read a PDTPM geometry file `{"legs": [{"fixed": {"point", "direction"}, "rail":
/// {"point", "direction"}, "scale", "offset"} x 3]}` (directions of any non-zero length;
/// they are normalised), validated by [`Geometry::new`].
pub fn read_geometry(path: &Path) -> Result<Geometry, IoError> {
    let f: GeometryFile = read_json(path)?;
    if f.legs.len() != 3 {
        return Err(field_err(
            path,
            "legs",
            format!("a PDTPM has exactly 3 legs, got {}", f.legs.len()),
        ));
    }
    let mut legs = Vec::with_capacity(3);
    for (i, l) in f.legs.iter().enumerate() {
        let fixed = line(path, &format!("legs[{i}].fixed"), &l.fixed)?;
        let rail = line(path, &format!("legs[{i}].rail"), &l.rail)?;
        legs.push(Leg::new(fixed, rail, l.scale, l.offset));
    }
    let legs: [Leg; 3] = [legs[0], legs[1], legs[2]];
    Geometry::new(legs).map_err(|e| match e {
        KinematicsError::InvalidGeometry { leg, reason } => {
            field_err(path, &format!("legs[{leg}]"), reason)
        }
        e => field_err(path, "legs", e),
    })
}

fn line_json(l: &Line2) -> Value {
    json!({"point": [l.point.x, l.point.y], "direction": [l.direction.x, l.direction.y]})
}

/// A geometry in the geometry-file format (unit directions).
pub fn geometry_json(g: &Geometry) -> Value {
    let legs: Vec<Value> = g
        .legs
        .iter()
        .map(|l| {
            json!({
                "fixed": line_json(&l.fixed),
                "rail": line_json(&l.rail),
                "scale": l.scale,
                "offset": l.offset,
            })
        })
        .collect();
    json!({ "legs": legs })
}

#[derive(Deserialize)]
struct MeasurementsFile {
    measurements: Vec<MeasurementEntry>,
}

#[derive(Deserialize)]
struct MeasurementEntry {
    readings: [f64; 3],
    pose: [f64; 3],
    #[serde(default)]
    pose_covariance: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    pose_std: Option<[f64; 3]>,
}

/// A pose covariance must be symmetric to this (relative to its largest entry).
const SYMMETRY_TOLERANCE: f64 = 1e-9;

fn covariance(path: &Path, field: &str, c: &[[f64; 3]; 3]) -> Result<Matrix3<f64>, IoError> {
    let m = Matrix3::from_fn(|r, k| c[r][k]);
    let scale = m.amax();
    if (m - m.transpose()).amax() > SYMMETRY_TOLERANCE * scale {
        return Err(field_err(path, field, "not symmetric"));
    }
    let ev = m.symmetric_eigenvalues();
    if ev.min() < -SYMMETRY_TOLERANCE * scale {
        return Err(field_err(
            path,
            field,
            "not positive semi-definite (a negative eigenvalue)",
        ));
    }
    Ok(m)
}

/// Read `{"measurements": [{"readings": [m1, m2, m3], "pose": [a, b, phi]}, ...]}`
/// (steps, mm, rad), each optionally with its pose's `"pose_covariance": [[3x3]]` or
/// `"pose_std": [sa, sb, sphi]`.
pub fn read_measurements(path: &Path) -> Result<Vec<Measurement>, IoError> {
    let f: MeasurementsFile = read_json(path)?;
    f.measurements
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let field = |name: &str| format!("measurements[{i}].{name}");
            let pose = PlanarPose::new(m.pose[0], m.pose[1], m.pose[2])
                .map_err(|e| field_err(path, &field("pose"), e))?;
            let cov = match (&m.pose_covariance, &m.pose_std) {
                (Some(_), Some(_)) => {
                    return Err(field_err(
                        path,
                        &field("pose_std"),
                        "give pose_covariance or pose_std, not both",
                    ));
                }
                (Some(c), None) => Some(covariance(path, &field("pose_covariance"), c)?),
                (None, Some(s)) => {
                    if s.iter().any(|v| !(*v >= 0.0)) {
                        return Err(field_err(path, &field("pose_std"), "must be >= 0"));
                    }
                    Some(Matrix3::from_diagonal(&Vector3::from(s.map(|v| v * v))))
                }
                (None, None) => None,
            };
            let out = Measurement::new(m.readings, pose);
            Ok(match cov {
                Some(c) => out.with_covariance(c),
                None => out,
            })
        })
        .collect()
}

/// The measurements file as JSON (for generators); a measurement's own covariance is
/// written as `pose_covariance`.
pub fn measurements_json(data: &[Measurement]) -> Value {
    let list: Vec<Value> = data
        .iter()
        .map(|m| {
            let mut v = json!({
                "readings": m.readings,
                "pose": [m.pose.a, m.pose.b, m.pose.phi],
            });
            if let Some(c) = &m.pose_covariance {
                v["pose_covariance"] = matrix3_json(c);
            }
            v
        })
        .collect();
    json!({ "measurements": list })
}

fn rms_json(r: &Rms) -> Value {
    json!({"readings": r.readings, "implicit_mm": r.implicit_mm})
}

/// The `spotcal pdtpm calibrate` report: residuals before and after, the identifiable
/// set with values and standard deviations, observability and the lost directions.
pub fn kinematic_calibration_json(c: &KinematicCalibration) -> Value {
    let id = &c.identifiability;
    let p = c.geometry.params();
    let parameters: Vec<Value> = id
        .selected
        .iter()
        .zip(&id.names)
        .enumerate()
        .map(|(k, (&i, name))| {
            json!({"name": name, "value": p[i], "std": c.std.get(k).copied().unwrap_or(0.0)})
        })
        .collect();
    let method = match c.method {
        Method::InverseKinematic => "ik",
        Method::Implicit => "implicit",
        _ => "other",
    };
    json!({
        "rms_before": rms_json(&c.rms_before),
        "rms_after": rms_json(&c.rms_after),
        "identifiable": id.rank,
        "condition": id.condition,
        "method": method,
        "parameters": parameters,
        "observability": {"o1": id.o1, "o3": id.o3, "o4": id.o4},
        "singular_values": id.singular_values,
        "unidentifiable": id.lost,
        "normalised_rms": c.normalised_rms,
        "iterations": c.iterations,
        "converged": c.converged,
        "geometry": geometry_json(&c.geometry),
    })
}
