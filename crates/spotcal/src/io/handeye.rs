//! Files of `spotcal handeye` (contract, `spotcal handeye --poses FILE`): the pose pairs
//! and the calibration report.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::{Isometry3, Vector3};
use spotcal_geometry::rotation::rotation_vector_from_rotation;
use spotcal_handeye::axxb::EyeInHandCalibration;
use spotcal_handeye::{
    HandEyeCalibration, HandEyePose, HandEyeTransforms, PoseResidual, TransformStd,
};

use super::rigid::RigidEntry;
use super::{IoError, to_value};

/// The poses file.
#[derive(Serialize, Deserialize)]
struct PosesFile {
    poses: Vec<PoseEntry>,
}

#[derive(Serialize, Deserialize)]
struct PoseEntry {
    base_from_ee: RigidEntry,
    camera_from_target: RigidEntry,
}

impl PosesFile {
    fn from_poses(poses: &[HandEyePose]) -> Self {
        Self {
            poses: poses
                .iter()
                .map(|p| PoseEntry {
                    base_from_ee: RigidEntry::from_isometry(&p.base_from_ee),
                    camera_from_target: RigidEntry::from_isometry(&p.camera_from_target),
                })
                .collect(),
        }
    }

    fn to_poses(&self, path: &Path) -> Result<Vec<HandEyePose>, IoError> {
        self.poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let b = p
                    .base_from_ee
                    .to_isometry(path, &format!("poses[{i}].base_from_ee"))?;
                let c = p
                    .camera_from_target
                    .to_isometry(path, &format!("poses[{i}].camera_from_target"))?;
                Ok(HandEyePose::new(b, c))
            })
            .collect()
    }
}

/// Read `{"poses": [{"base_from_ee": {rotation, translation}, "camera_from_target":
/// {rotation, translation}}, ...]}` (mm). Rotations must be orthonormal to
/// [`super::ROTATION_FILE_TOLERANCE`].
pub fn read_handeye_poses(path: &Path) -> Result<Vec<HandEyePose>, IoError> {
    parse_handeye_poses(&super::read_text(path)?, path)
}

/// [`read_handeye_poses`] on the file's text, already read (`path` names it in errors).
pub fn parse_handeye_poses(text: &str, path: &Path) -> Result<Vec<HandEyePose>, IoError> {
    let f: PosesFile = super::parse_json(text, path)?;
    f.to_poses(path)
}

/// The poses file as JSON (for generators).
pub fn handeye_poses_json(poses: &[HandEyePose]) -> Value {
    to_value(&PosesFile::from_poses(poses))
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A rigid transform with its rotation vector (axis times angle, rad) beside the matrix.
#[derive(Serialize)]
struct RigidWithVector {
    #[serde(flatten)]
    rigid: RigidEntry,
    rotation_vector: [f64; 3],
}

impl RigidWithVector {
    fn new(iso: &Isometry3<f64>) -> Self {
        Self {
            rigid: RigidEntry::from_isometry(iso),
            rotation_vector: v3(&rotation_vector_from_rotation(
                &iso.rotation.to_rotation_matrix(),
            )),
        }
    }
}

#[derive(Serialize)]
struct TransformsEntry {
    camera_from_base: RigidWithVector,
    ee_from_target: RigidWithVector,
}

impl TransformsEntry {
    fn new(t: &HandEyeTransforms) -> Self {
        Self {
            camera_from_base: RigidWithVector::new(&t.camera_from_base),
            ee_from_target: RigidWithVector::new(&t.ee_from_target),
        }
    }
}

/// A rotation and a translation error: a standard deviation or a residual.
#[derive(Serialize)]
struct ErrorEntry {
    rotation_rad: [f64; 3],
    translation: [f64; 3],
}

impl ErrorEntry {
    fn from_std(s: &TransformStd) -> Self {
        Self {
            rotation_rad: v3(&s.rotation_rad),
            translation: v3(&s.translation),
        }
    }

    fn from_residual(r: &PoseResidual) -> Self {
        Self {
            rotation_rad: v3(&r.rotation_rad),
            translation: v3(&r.translation),
        }
    }
}

#[derive(Serialize)]
struct StdEntry {
    camera_from_base: ErrorEntry,
    ee_from_target: ErrorEntry,
}

#[derive(Serialize)]
struct RmsEntry {
    rotation_rad: f64,
    translation: f64,
}

/// The calibration report.
#[derive(Serialize)]
struct HandEyeReport {
    camera_from_base: RigidWithVector,
    ee_from_target: RigidWithVector,
    rms: RmsEntry,
    closed_form: TransformsEntry,
    std: StdEntry,
    residuals: Vec<ErrorEntry>,
    rotation_weight: f64,
    iterations: usize,
    converged: bool,
    warnings: Vec<String>,
}

/// The `spotcal handeye` output: the contract's `camera_from_base`, `ee_from_target` and
/// `rms`, plus `closed_form`, `std` (rotation in the local increments of the library's
/// module docs, rad; translation, mm), per-pose `residuals`, `rotation_weight` (mm/rad),
/// `iterations` and `converged`. Every rotation matrix has its `rotation_vector` beside it.
pub fn handeye_json(c: &HandEyeCalibration) -> Value {
    to_value(&HandEyeReport {
        camera_from_base: RigidWithVector::new(&c.camera_from_base),
        ee_from_target: RigidWithVector::new(&c.ee_from_target),
        rms: RmsEntry {
            rotation_rad: c.rms.rotation_rad,
            translation: c.rms.translation,
        },
        closed_form: TransformsEntry::new(&c.closed_form),
        std: StdEntry {
            camera_from_base: ErrorEntry::from_std(&c.std.camera_from_base),
            ee_from_target: ErrorEntry::from_std(&c.std.ee_from_target),
        },
        residuals: c.residuals.iter().map(ErrorEntry::from_residual).collect(),
        rotation_weight: c.rotation_weight,
        iterations: c.iterations,
        converged: c.converged,
        warnings: c.warnings.clone(),
    })
}

#[derive(Serialize)]
struct EyeInHandTransformsEntry {
    ee_from_camera: RigidWithVector,
    base_from_target: RigidWithVector,
}

#[derive(Serialize)]
struct EyeInHandStdEntry {
    ee_from_camera: ErrorEntry,
    base_from_target: ErrorEntry,
}

/// The eye-in-hand report.
#[derive(Serialize)]
struct EyeInHandReport {
    ee_from_camera: RigidWithVector,
    base_from_target: RigidWithVector,
    rms: RmsEntry,
    closed_form: EyeInHandTransformsEntry,
    std: EyeInHandStdEntry,
    residuals: Vec<ErrorEntry>,
    rotation_weight: f64,
    iterations: usize,
    converged: bool,
    warnings: Vec<String>,
}

/// The `spotcal handeye --setup eye-in-hand` output (contract: at least `ee_from_camera`,
/// `base_from_target`, `rms`; each transform's standard deviations in `std`), with the
/// same extra fields as [`handeye_json`]; `closed_form` is Park and Martin's.
pub fn eye_in_hand_json(c: &EyeInHandCalibration) -> Value {
    to_value(&EyeInHandReport {
        ee_from_camera: RigidWithVector::new(&c.ee_from_camera),
        base_from_target: RigidWithVector::new(&c.base_from_target),
        rms: RmsEntry {
            rotation_rad: c.rms.rotation_rad,
            translation: c.rms.translation,
        },
        closed_form: EyeInHandTransformsEntry {
            ee_from_camera: RigidWithVector::new(&c.closed_form.ee_from_camera),
            base_from_target: RigidWithVector::new(&c.closed_form.base_from_target),
        },
        std: EyeInHandStdEntry {
            ee_from_camera: ErrorEntry::from_std(&c.std.ee_from_camera),
            base_from_target: ErrorEntry::from_std(&c.std.base_from_target),
        },
        residuals: c.residuals.iter().map(ErrorEntry::from_residual).collect(),
        rotation_weight: c.rotation_weight,
        iterations: c.iterations,
        converged: c.converged,
        warnings: c.warnings.clone(),
    })
}

#[cfg(test)]
mod tests {
    use spotcal_geometry::nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::io::test_util::{close, scratch};

    fn iso(k: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(100.0 * k, -50.5, 800.0 - k),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.4 * k, 1.0 - k, -0.3)),
        )
    }

    fn same(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
        (a.inverse() * b).rotation.angle() < 1e-12
            && close(
                a.translation.vector.as_slice(),
                b.translation.vector.as_slice(),
                1e-12,
            )
    }

    #[test]
    fn poses_round_trip() {
        let poses: Vec<HandEyePose> = (0..3)
            .map(|i| HandEyePose::new(iso(f64::from(i)), iso(f64::from(i) + 0.5)))
            .collect();
        let path = scratch("handeye_poses.json", &handeye_poses_json(&poses));
        let back = read_handeye_poses(&path).unwrap();
        assert_eq!(back.len(), poses.len());
        for (b, p) in back.iter().zip(&poses) {
            assert!(same(&b.base_from_ee, &p.base_from_ee));
            assert!(same(&b.camera_from_target, &p.camera_from_target));
        }
    }
}
