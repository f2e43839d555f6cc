//! Files of `spotcal handeye`: the pose pairs and the calibration report.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Value, json};
use spotcal_geometry::nalgebra::{Isometry3, Vector3};
use spotcal_geometry::rotation::rotation_vector_from_rotation;
use spotcal_handeye::{
    HandEyeCalibration, HandEyePose, HandEyeTransforms, PoseResidual, TransformStd,
};

use super::laser::RigidEntry;
use super::{IoError, read_json, rigid_json};

#[derive(Deserialize)]
struct PosesFile {
    poses: Vec<PoseEntry>,
}

#[derive(Deserialize)]
struct PoseEntry {
    base_from_ee: RigidEntry,
    camera_from_target: RigidEntry,
}

/// Read `{"poses": [{"base_from_ee": {rotation, translation}, "camera_from_target":
/// {rotation, translation}}, ...]}` (mm). Rotations must be orthonormal to
/// [`super::ROTATION_FILE_TOLERANCE`].
pub fn read_handeye_poses(path: &Path) -> Result<Vec<HandEyePose>, IoError> {
    let f: PosesFile = read_json(path)?;
    f.poses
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

/// The poses file as JSON (for generators).
pub fn handeye_poses_json(poses: &[HandEyePose]) -> Value {
    let list: Vec<Value> = poses
        .iter()
        .map(|p| {
            json!({
                "base_from_ee": rigid_json(&p.base_from_ee),
                "camera_from_target": rigid_json(&p.camera_from_target),
            })
        })
        .collect();
    json!({ "poses": list })
}

fn v3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// A rigid transform with its rotation vector (axis times angle, rad) beside the matrix.
fn rigid_with_vector(iso: &Isometry3<f64>) -> Value {
    let mut v = rigid_json(iso);
    v["rotation_vector"] = v3(&rotation_vector_from_rotation(
        &iso.rotation.to_rotation_matrix(),
    ));
    v
}

fn transforms_json(t: &HandEyeTransforms) -> Value {
    json!({
        "camera_from_base": rigid_with_vector(&t.camera_from_base),
        "ee_from_target": rigid_with_vector(&t.ee_from_target),
    })
}

fn std_json(s: &TransformStd) -> Value {
    json!({"rotation_rad": v3(&s.rotation_rad), "translation": v3(&s.translation)})
}

fn residual_json(r: &PoseResidual) -> Value {
    json!({"rotation_rad": v3(&r.rotation_rad), "translation": v3(&r.translation)})
}

/// The `spotcal handeye` output: the contract's `camera_from_base`, `ee_from_target` and
/// `rms`, plus `closed_form`, `std` (rotation in the local increments of the library's
/// module docs, rad; translation, mm), per-pose `residuals`, `rotation_weight` (mm/rad),
/// `iterations` and `converged`. Every rotation matrix has its `rotation_vector` beside it.
pub fn handeye_json(c: &HandEyeCalibration) -> Value {
    json!({
        "camera_from_base": rigid_with_vector(&c.camera_from_base),
        "ee_from_target": rigid_with_vector(&c.ee_from_target),
        "rms": {"rotation_rad": c.rms.rotation_rad, "translation": c.rms.translation},
        "closed_form": transforms_json(&c.closed_form),
        "std": {
            "camera_from_base": std_json(&c.std.camera_from_base),
            "ee_from_target": std_json(&c.std.ee_from_target),
        },
        "residuals": c.residuals.iter().map(residual_json).collect::<Vec<_>>(),
        "rotation_weight": c.rotation_weight,
        "iterations": c.iterations,
        "converged": c.converged,
    })
}
