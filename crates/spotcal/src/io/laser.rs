//! Files of `spotcal laser calibrate` (contract, `spotcal laser calibrate` and "Laser
//! design warnings"): the samples file and the calibration report.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::Point2;
use spotcal_geometry::rotation::EulerZyx;
use spotcal_laser::{LaserCalibration, LaserParams, OriginAxis, Sample, Start};

use super::rigid::RigidEntry;
use super::{IoError, MAX_PX, bounded, to_value};

/// The samples file.
#[derive(Serialize, Deserialize)]
struct SamplesFile {
    samples: Vec<SampleEntry>,
}

#[derive(Serialize, Deserialize)]
struct SampleEntry {
    base_from_ee: RigidEntry,
    pixel: [f64; 2],
}

impl SamplesFile {
    fn from_samples(samples: &[Sample]) -> Self {
        Self {
            samples: samples
                .iter()
                .map(|s| SampleEntry {
                    base_from_ee: RigidEntry::from_isometry(&s.base_from_ee),
                    pixel: [s.pixel.x, s.pixel.y],
                })
                .collect(),
        }
    }

    fn to_samples(&self, path: &Path) -> Result<Vec<Sample>, IoError> {
        self.samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let pose = s
                    .base_from_ee
                    .to_isometry(path, &format!("samples[{i}].base_from_ee"))?;
                for (k, v) in s.pixel.iter().enumerate() {
                    bounded(path, &format!("samples[{i}].pixel[{k}]"), *v, MAX_PX)?;
                }
                Ok(Sample::new(pose, Point2::new(s.pixel[0], s.pixel[1])))
            })
            .collect()
    }
}

/// Read `{"samples": [{"base_from_ee": {rotation, translation}, "pixel": [u, v]}, ...]}`.
pub fn read_laser_samples(path: &Path) -> Result<Vec<Sample>, IoError> {
    parse_laser_samples(&super::read_text(path)?, path)
}

/// [`read_laser_samples`] on the file's text, already read (`path` names it in errors).
pub fn parse_laser_samples(text: &str, path: &Path) -> Result<Vec<Sample>, IoError> {
    let f: SamplesFile = super::parse_json(text, path)?;
    f.to_samples(path)
}

/// The samples file as JSON (for generators).
pub fn laser_samples_json(samples: &[Sample]) -> Value {
    to_value(&SamplesFile::from_samples(samples))
}

/// The 13 parameters: the contract's `base_from_camera`, `laser` and `plane`.
#[derive(Serialize)]
struct ParamsEntry {
    base_from_camera: CameraEntry,
    laser: BeamEntry,
    plane: PlaneEntry,
}

/// `base_from_camera` with its rotation as ZYX Euler angles in degrees beside it.
#[derive(Serialize)]
struct CameraEntry {
    #[serde(flatten)]
    rigid: RigidEntry,
    euler_zyx_deg: [f64; 3],
}

#[derive(Serialize)]
struct BeamEntry {
    direction_ee: [f64; 3],
    origin_ee: [f64; 3],
    origin_axis: &'static str,
    theta_phi_deg: [f64; 2],
}

#[derive(Serialize)]
struct PlaneEntry {
    normal_camera: [f64; 3],
    distance: f64,
}

fn axis_name(a: OriginAxis) -> &'static str {
    match a {
        OriginAxis::X => "x",
        OriginAxis::Y => "y",
        OriginAxis::Z => "z",
    }
}

impl ParamsEntry {
    fn from_params(p: &LaserParams) -> Self {
        let u = p.beam.direction_ee;
        let o = p.beam.origin_ee;
        let n = p.plane.normal_camera;
        let e = EulerZyx::from_rotation(&p.base_from_camera.rotation.to_rotation_matrix());
        let [th, ph] = p.beam.spherical();
        Self {
            base_from_camera: CameraEntry {
                rigid: RigidEntry::from_isometry(&p.base_from_camera),
                euler_zyx_deg: e.to_degrees(),
            },
            laser: BeamEntry {
                direction_ee: [u.x, u.y, u.z],
                origin_ee: [o.x, o.y, o.z],
                origin_axis: axis_name(p.beam.axis),
                theta_phi_deg: [th.to_degrees(), ph.to_degrees()],
            },
            plane: PlaneEntry {
                normal_camera: [n.x, n.y, n.z],
                distance: p.plane.distance,
            },
        }
    }
}

/// The 13 parameters as the contract's objects (`base_from_camera`, `laser`, `plane`),
/// with the human-facing angles in degrees beside them.
pub fn laser_params_json(p: &LaserParams) -> Value {
    to_value(&ParamsEntry::from_params(p))
}

/// The calibration report.
#[derive(Serialize)]
struct CalibrationReport {
    #[serde(flatten)]
    params: ParamsEntry,
    rms_px: f64,
    sigma_px: f64,
    std: StdEntry,
    closed_form: ClosedFormEntry,
    start: StartEntry,
    outliers: Vec<usize>,
    residuals_px: Vec<Vec<f64>>,
    iterations: usize,
    converged: bool,
    /// Contract "Laser design warnings": what was weak and what to add.
    warnings: Vec<String>,
}

/// Standard deviations of the 13 parameters (see `spotcal_laser::ParameterStd`).
#[derive(Serialize)]
struct StdEntry {
    base_from_camera_rotation_rad: [f64; 3],
    base_from_camera_translation: [f64; 3],
    direction_ee_rad: [f64; 2],
    origin_ee: [f64; 2],
    plane: [f64; 3],
}

/// The closed form's parameters, or why it failed.
#[derive(Serialize)]
#[serde(untagged)]
enum ClosedFormEntry {
    Params(Box<ParamsEntry>),
    Error { error: String },
}

/// The starting point of the refinement: a name, or `{"plane_first": normal}`.
#[derive(Serialize)]
#[serde(rename_all = "snake_case")]
enum StartEntry {
    ClosedForm,
    PlaneFirst([f64; 3]),
    Given,
    Other,
}

/// The `spotcal laser calibrate` output (contract fields plus residuals and diagnostics).
///
/// `residuals_px[i]` is sample i's `measured - predicted` pixel, or `[]` where the model
/// puts no spot for it.
pub fn laser_calibration_json(c: &LaserCalibration) -> Value {
    let s = &c.std;
    to_value(&CalibrationReport {
        params: ParamsEntry::from_params(&c.params),
        rms_px: c.rms_px,
        sigma_px: c.sigma_px,
        std: StdEntry {
            base_from_camera_rotation_rad: s.base_from_camera_rotation_rad,
            base_from_camera_translation: s.base_from_camera_translation,
            direction_ee_rad: s.direction_ee_rad,
            origin_ee: s.origin_ee,
            plane: s.plane,
        },
        closed_form: match &c.closed_form {
            Ok(cf) => ClosedFormEntry::Params(Box::new(ParamsEntry::from_params(&cf.params))),
            Err(e) => ClosedFormEntry::Error {
                error: e.to_string(),
            },
        },
        start: match c.start {
            Start::ClosedForm => StartEntry::ClosedForm,
            Start::PlaneFirst { normal } => StartEntry::PlaneFirst(normal),
            Start::Given => StartEntry::Given,
            _ => StartEntry::Other,
        },
        outliers: c.outliers.clone(),
        residuals_px: c
            .residuals
            .iter()
            .map(|r| r.map_or(Vec::new(), |r| vec![r.x, r.y]))
            .collect(),
        iterations: c.iterations,
        converged: c.converged,
        warnings: c.warnings.clone(),
    })
}

#[cfg(test)]
mod tests {
    use spotcal_geometry::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::io::test_util::{close, scratch};

    #[test]
    fn samples_round_trip() {
        let samples: Vec<Sample> = (0..4)
            .map(|i| {
                let k = f64::from(i);
                let pose = Isometry3::from_parts(
                    Translation3::new(400.0 + k, -20.0 * k, 300.5),
                    UnitQuaternion::from_scaled_axis(Vector3::new(0.1 * k, -0.2, 3.0)),
                );
                Sample::new(pose, Point2::new(320.25 + k, 240.5 - k))
            })
            .collect();
        let path = scratch("laser_samples.json", &laser_samples_json(&samples));
        let back = read_laser_samples(&path).unwrap();
        assert_eq!(back.len(), samples.len());
        for (b, s) in back.iter().zip(&samples) {
            assert_eq!(b.pixel, s.pixel);
            assert!((b.base_from_ee.inverse() * s.base_from_ee).rotation.angle() < 1e-12);
            let (x, y) = (
                b.base_from_ee.translation.vector,
                s.base_from_ee.translation.vector,
            );
            assert!(close(x.as_slice(), y.as_slice(), 1e-12));
        }
    }
}
