//! Files of `spotcal pdtpm` (contract, "PDTPM geometry file (`--geometry FILE`)" and
//! `spotcal pdtpm calibrate`): the geometry, the calibration measurements and the
//! kinematic calibration report.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::{Matrix3, Point2, Vector2, Vector3};
use spotcal_kinematics::calibration::{KinematicCalibration, Measurement, Method, Rms};
use spotcal_kinematics::{Geometry, KinematicsError, Leg, Line2, PlanarPose, limits};

use super::matrix::{from_rows, rows};
use super::{IoError, field_err, to_value};

/// The geometry file (also the `geometry` of the calibration report).
#[derive(Serialize, Deserialize)]
struct GeometryFile {
    legs: Vec<LegEntry>,
}

#[derive(Serialize, Deserialize)]
struct LegEntry {
    fixed: LineEntry,
    rail: LineEntry,
    scale: f64,
    offset: f64,
}

#[derive(Serialize, Deserialize)]
struct LineEntry {
    point: [f64; 2],
    direction: [f64; 2],
}

/// A [`limits`] violation as a field error of `path`: `prefix` + the limit's own field
/// name (`legs[0].offset`, `measurements[3].pose` + `.phi`).
fn range_err(path: &Path, prefix: &str, e: KinematicsError) -> IoError {
    match e {
        KinematicsError::OutOfRange {
            field,
            value,
            range,
        } => field_err(
            path,
            &format!("{prefix}{field}"),
            format!("{value:e} is out of range: {range}"),
        ),
        e => field_err(path, prefix.trim_end_matches('.'), e),
    }
}

fn kinematics_reason(e: KinematicsError) -> String {
    match e {
        KinematicsError::InvalidGeometry { reason, .. } => reason,
        e => e.to_string(),
    }
}

impl LineEntry {
    fn from_line(l: &Line2) -> Self {
        Self {
            point: [l.point.x, l.point.y],
            direction: [l.direction.x, l.direction.y],
        }
    }

    fn to_line(&self, path: &Path, field: &str) -> Result<Line2, IoError> {
        Line2::new(
            Point2::new(self.point[0], self.point[1]),
            Vector2::new(self.direction[0], self.direction[1]),
        )
        .map_err(|e| field_err(path, field, kinematics_reason(e)))
    }
}

impl GeometryFile {
    fn from_geometry(g: &Geometry) -> Self {
        Self {
            legs: g
                .legs
                .iter()
                .map(|l| LegEntry {
                    fixed: LineEntry::from_line(&l.fixed),
                    rail: LineEntry::from_line(&l.rail),
                    scale: l.scale,
                    offset: l.offset,
                })
                .collect(),
        }
    }

    fn to_geometry(&self, path: &Path) -> Result<Geometry, IoError> {
        if self.legs.len() != 3 {
            return Err(field_err(
                path,
                "legs",
                format!("a PDTPM has exactly 3 legs, got {}", self.legs.len()),
            ));
        }
        let mut legs = Vec::with_capacity(3);
        for (i, l) in self.legs.iter().enumerate() {
            let fixed = l.fixed.to_line(path, &format!("legs[{i}].fixed"))?;
            let rail = l.rail.to_line(path, &format!("legs[{i}].rail"))?;
            legs.push(Leg::new(fixed, rail, l.scale, l.offset));
        }
        let legs: [Leg; 3] = [legs[0], legs[1], legs[2]];
        // Finite is not enough: an offset or scale of 1e308 overflows the kinematics.
        // Checked first, so that a huge point is named rather than its broken triangle.
        limits::check_legs(&legs).map_err(|e| range_err(path, "", e))?;
        Geometry::new(legs).map_err(|e| match e {
            KinematicsError::InvalidGeometry { leg, reason } => {
                field_err(path, &format!("legs[{leg}]"), reason)
            }
            e => field_err(path, "legs", e),
        })
    }
}

/// Read a PDTPM geometry file `{"legs": [{"fixed": {"point", "direction"}, "rail":
/// {"point", "direction"}, "scale", "offset"} x 3]}` (directions of any non-zero length;
/// they are normalised), validated by [`Geometry::new`] and within
/// [`spotcal_kinematics::limits`] (`|point|, |offset| <= 1e5` mm, `1e-9 <= |scale| <=
/// 1e3` mm per step).
pub fn read_geometry(path: &Path) -> Result<Geometry, IoError> {
    parse_geometry(&super::read_text(path)?, path)
}

/// [`read_geometry`] on the file's text, already read (`path` names it in errors).
pub fn parse_geometry(text: &str, path: &Path) -> Result<Geometry, IoError> {
    let f: GeometryFile = super::parse_json(text, path)?;
    f.to_geometry(path)
}

/// A geometry in the geometry-file format (unit directions).
pub fn geometry_json(g: &Geometry) -> Value {
    to_value(&GeometryFile::from_geometry(g))
}

/// The measurements file.
#[derive(Serialize, Deserialize)]
struct MeasurementsFile {
    measurements: Vec<MeasurementEntry>,
}

#[derive(Serialize, Deserialize)]
struct MeasurementEntry {
    readings: [f64; 3],
    pose: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pose_covariance: Option<[[f64; 3]; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pose_std: Option<[f64; 3]>,
}

/// A pose covariance must be symmetric to this (relative to its largest entry).
const SYMMETRY_TOLERANCE: f64 = 1e-9;

fn covariance(path: &Path, field: &str, c: &[[f64; 3]; 3]) -> Result<Matrix3<f64>, IoError> {
    let m = from_rows(c);
    // A variance is a squared length: bounded like one (and finite, for the eigenvalues).
    if !(m.amax() <= limits::MAX_LENGTH * limits::MAX_LENGTH) {
        return Err(field_err(
            path,
            field,
            "entries must be finite with |entry| <= 1e10 (mm^2, rad^2)",
        ));
    }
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

impl MeasurementEntry {
    /// The file form of a measurement: its own covariance, if any, as `pose_covariance`.
    fn from_measurement(m: &Measurement) -> Self {
        Self {
            readings: m.readings,
            pose: [m.pose.a, m.pose.b, m.pose.phi],
            pose_covariance: m.pose_covariance.as_ref().map(rows),
            pose_std: None,
        }
    }

    /// The measurement; errors name `measurements[i].<field>`.
    fn to_measurement(&self, path: &Path, i: usize) -> Result<Measurement, IoError> {
        let field = |name: &str| format!("measurements[{i}].{name}");
        let [pa, pb, phi] = self.pose;
        limits::check_pose(pa, pb, phi).map_err(|e| range_err(path, &field("pose."), e))?;
        limits::check_readings(&self.readings)
            .map_err(|e| range_err(path, &format!("measurements[{i}]."), e))?;
        let pose = PlanarPose::new(pa, pb, phi).map_err(|e| field_err(path, &field("pose"), e))?;
        let cov = match (&self.pose_covariance, &self.pose_std) {
            (Some(_), Some(_)) => {
                return Err(field_err(
                    path,
                    &field("pose_std"),
                    "give pose_covariance or pose_std, not both",
                ));
            }
            (Some(c), None) => Some(covariance(path, &field("pose_covariance"), c)?),
            (None, Some(s)) => {
                // Squared below: bounded like a length so that the variance is finite.
                if s.iter().any(|v| !(*v >= 0.0 && *v <= limits::MAX_LENGTH)) {
                    return Err(field_err(
                        path,
                        &field("pose_std"),
                        "must be >= 0 and <= 1e5 (mm, mm, rad)",
                    ));
                }
                Some(Matrix3::from_diagonal(&Vector3::from(s.map(|v| v * v))))
            }
            (None, None) => None,
        };
        let out = Measurement::new(self.readings, pose);
        Ok(match cov {
            Some(c) => out.with_covariance(c),
            None => out,
        })
    }
}

/// Read `{"measurements": [{"readings": [m1, m2, m3], "pose": [a, b, phi]}, ...]}`
/// (steps, mm, rad), each optionally with its pose's `"pose_covariance": [[3x3]]` or
/// `"pose_std": [sa, sb, sphi]`. Poses and readings must be within
/// [`spotcal_kinematics::limits`] (`|a|, |b| <= 1e5` mm, `|phi| <= 1e3` rad, `|reading|
/// <= 1e15` steps).
pub fn read_measurements(path: &Path) -> Result<Vec<Measurement>, IoError> {
    parse_measurements(&super::read_text(path)?, path)
}

/// [`read_measurements`] on the file's text, already read (`path` names it in errors).
pub fn parse_measurements(text: &str, path: &Path) -> Result<Vec<Measurement>, IoError> {
    let f: MeasurementsFile = super::parse_json(text, path)?;
    f.measurements
        .iter()
        .enumerate()
        .map(|(i, m)| m.to_measurement(path, i))
        .collect()
}

/// The measurements file as JSON (for generators); a measurement's own covariance is
/// written as `pose_covariance`.
pub fn measurements_json(data: &[Measurement]) -> Value {
    to_value(&MeasurementsFile {
        measurements: data
            .iter()
            .map(MeasurementEntry::from_measurement)
            .collect(),
    })
}

/// The calibration report.
#[derive(Serialize)]
struct KinematicReport<'a> {
    rms_before: RmsEntry,
    rms_after: RmsEntry,
    identifiable: usize,
    condition: f64,
    method: &'static str,
    parameters: Vec<ParameterEntry<'a>>,
    observability: ObservabilityEntry,
    singular_values: &'a [f64],
    unidentifiable: &'a [String],
    normalised_rms: f64,
    iterations: usize,
    converged: bool,
    geometry: GeometryFile,
}

#[derive(Serialize)]
struct RmsEntry {
    readings: f64,
    implicit_mm: f64,
}

impl RmsEntry {
    fn new(r: &Rms) -> Self {
        Self {
            readings: r.readings,
            implicit_mm: r.implicit_mm,
        }
    }
}

/// One identified parameter.
#[derive(Serialize)]
struct ParameterEntry<'a> {
    name: &'a str,
    value: f64,
    std: f64,
}

#[derive(Serialize)]
struct ObservabilityEntry {
    o1: f64,
    o3: f64,
    o4: f64,
}

/// The `spotcal pdtpm calibrate` report: residuals before and after, the identifiable
/// set with values and standard deviations, observability and the lost directions.
pub fn kinematic_calibration_json(c: &KinematicCalibration) -> Value {
    let id = &c.identifiability;
    let p = c.geometry.params();
    let parameters = id
        .selected
        .iter()
        .zip(&id.names)
        .enumerate()
        .map(|(k, (&i, name))| ParameterEntry {
            name,
            value: p[i],
            std: c.std.get(k).copied().unwrap_or(0.0),
        })
        .collect();
    let method = match c.method {
        Method::InverseKinematic => "ik",
        Method::Implicit => "implicit",
        _ => "other",
    };
    to_value(&KinematicReport {
        rms_before: RmsEntry::new(&c.rms_before),
        rms_after: RmsEntry::new(&c.rms_after),
        identifiable: id.rank,
        condition: id.condition,
        method,
        parameters,
        observability: ObservabilityEntry {
            o1: id.o1,
            o3: id.o3,
            o4: id.o4,
        },
        singular_values: &id.singular_values,
        unidentifiable: &id.lost,
        normalised_rms: c.normalised_rms,
        iterations: c.iterations,
        converged: c.converged,
        geometry: GeometryFile::from_geometry(&c.geometry),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::{close, scratch};

    #[test]
    fn geometry_round_trips() {
        let g = spotcal_kinematics::nominal();
        let path = scratch("geometry.json", &geometry_json(&g));
        let back = read_geometry(&path).unwrap();
        assert!(close(&back.params(), &g.params(), 1e-12));
    }

    #[test]
    fn measurements_round_trip() {
        let pose = PlanarPose::new(-5.0, 690.0, 0.125).unwrap();
        let cov = Matrix3::new(4e-6, 1e-6, 0.0, 1e-6, 4e-6, 0.0, 0.0, 0.0, 1e-10);
        let data = vec![
            Measurement::new([100.0, -200.5, 300.0], pose),
            Measurement::new([1.0, 2.0, 3.0], pose).with_covariance(cov),
        ];
        let path = scratch("measurements.json", &measurements_json(&data));
        assert_eq!(read_measurements(&path).unwrap(), data);
    }
}
