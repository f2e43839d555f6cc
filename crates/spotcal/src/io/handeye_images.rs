//! Files of `spotcal handeye --target --intrinsics --robot-poses IMAGE...` (contract):
//! the robot poses per image, the report with its `"views"`, and the planning file of
//! `--plan`.

use std::collections::HashSet;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use spotcal_geometry::nalgebra::{Isometry3, SMatrix};

use super::rigid::RigidEntry;
use super::{IoError, bounded, field_err, rigid_json};
use crate::handeye_images::{ImagesCalibration, Plan, Setup};

/// Most robot poses a file may list.
pub const MAX_ROBOT_POSES: usize = 10_000;

#[derive(Serialize, Deserialize)]
struct RobotPosesFile {
    poses: Vec<RobotPoseEntry>,
}

#[derive(Serialize, Deserialize)]
struct RobotPoseEntry {
    image: String,
    base_from_ee: RigidEntry,
}

/// Read `{"poses": [{"image": "img_03.png", "base_from_ee": {rotation, translation}},
/// ...]}`: per image file name, the robot's pose. At most [`MAX_ROBOT_POSES`]; a name
/// listed twice is refused.
pub fn read_robot_poses(path: &Path) -> Result<Vec<(String, Isometry3<f64>)>, IoError> {
    parse_robot_poses(&super::read_text(path)?, path)
}

/// [`read_robot_poses`] on the file's text, already read (`path` names it in errors).
pub fn parse_robot_poses(
    text: &str,
    path: &Path,
) -> Result<Vec<(String, Isometry3<f64>)>, IoError> {
    let f: RobotPosesFile = super::parse_json(text, path)?;
    if f.poses.len() > MAX_ROBOT_POSES {
        return Err(field_err(
            path,
            "poses",
            format!("{} entries, at most {MAX_ROBOT_POSES}", f.poses.len()),
        ));
    }
    let mut seen = HashSet::new();
    f.poses
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if p.image.is_empty() {
                return Err(field_err(path, &format!("poses[{i}].image"), "empty"));
            }
            if !seen.insert(p.image.as_str()) {
                return Err(field_err(
                    path,
                    &format!("poses[{i}].image"),
                    format!("{} is listed twice", p.image),
                ));
            }
            Ok((
                p.image.clone(),
                p.base_from_ee
                    .to_isometry(path, &format!("poses[{i}].base_from_ee"))?,
            ))
        })
        .collect()
}

/// The robot poses file as JSON (for generators).
pub fn robot_poses_json(poses: &[(String, Isometry3<f64>)]) -> Value {
    json!({
        "poses": poses
            .iter()
            .map(|(image, a)| json!({"image": image, "base_from_ee": rigid_json(a)}))
            .collect::<Vec<_>>()
    })
}

/// The names of the two transforms of a setup.
pub fn transform_names(setup: Setup) -> (&'static str, &'static str) {
    match setup {
        Setup::EyeInHand => ("ee_from_camera", "base_from_target"),
        _ => ("camera_from_base", "ee_from_target"),
    }
}

/// The setup's name on the command line and in reports.
pub fn setup_name(setup: Setup) -> &'static str {
    match setup {
        Setup::EyeInHand => "eye-in-hand",
        _ => "eye-to-hand",
    }
}

fn std_entry(cov: &SMatrix<f64, 12, 12>, block: usize) -> Value {
    let s = |k: usize| cov[(k, k)].max(0.0).sqrt();
    let b = 6 * block;
    json!({
        "rotation_rad": [s(b), s(b + 1), s(b + 2)],
        "translation": [s(b + 3), s(b + 4), s(b + 5)],
    })
}

/// The report of a calibration from images (contract): the setup's two transforms with
/// their `std` (each rotation as its right increment, rad; each translation vector's
/// own components, mm; as `spotcal handeye --poses`), `rms` (the PnP poses against the calibration's prediction: `rotation_rad`,
/// `translation`; and `px`, all used centres), `from_poses` (the pose-level start),
/// `variance_factor`, `warnings` and per image `"views"`: `image`, `used`, `reason` when
/// not, `points`, `camera_from_target` (PnP) with its `std`, `pnp_rms_px`, `rms_px`
/// (against the calibration's prediction), `ambiguous`.
pub fn handeye_images_json(c: &ImagesCalibration, names: &[String]) -> Value {
    let (first, second) = transform_names(c.setup);
    // Pose residuals of the used views against the final transforms (target frame).
    let (mut ss_r, mut ss_t, mut n) = (0.0, 0.0, 0usize);
    let views: Vec<Value> = c
        .views
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let mut e = json!({
                "image": names.get(i).cloned().unwrap_or_default(),
                "used": v.used,
                "points": v.points,
                "ambiguous": v.ambiguous,
            });
            if let Some(r) = &v.reason {
                e["reason"] = json!(r);
            }
            if let Some(p) = &v.camera_from_target {
                e["camera_from_target"] = rigid_json(p);
            }
            if let (Some(cov), Some(p)) = (&v.pose_covariance, &v.camera_from_target) {
                // The rotation as a right increment; the translation vector's own (camera
                // frame): t + R v, so R cov_v R^T.
                let r = p.rotation.to_rotation_matrix().into_inner();
                let ct = r * cov.fixed_view::<3, 3>(3, 3) * r.transpose();
                let s = |k: usize| cov[(k, k)].max(0.0).sqrt();
                let st = |k: usize| ct[(k, k)].max(0.0).sqrt();
                e["camera_from_target_std"] = json!({
                    "rotation_rad": [s(0), s(1), s(2)],
                    "translation": [st(0), st(1), st(2)],
                });
            }
            if let Some(r) = v.pnp_rms_px {
                e["pnp_rms_px"] = json!(r);
            }
            if let Some(r) = v.rms_px {
                e["rms_px"] = json!(r);
            }
            e
        })
        .collect();
    for v in &c.views {
        if let (true, Some((w, t))) = (v.used, v.pose_residual) {
            ss_r += w * w;
            ss_t += t * t;
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    let mut out = json!({
        "setup": setup_name(c.setup),
        "rms": {
            "rotation_rad": (ss_r / n).sqrt(),
            "translation": (ss_t / n).sqrt(),
            "px": c.rms_px,
        },
        "from_poses": {
            first: rigid_json(&c.from_poses.0),
            second: rigid_json(&c.from_poses.1),
        },
        "variance_factor": c.variance_factor,
        "iterations": c.iterations,
        "converged": c.converged,
        "warnings": c.warnings,
        "views": views,
    });
    out[first] = rigid_json(&c.first);
    out[second] = rigid_json(&c.second);
    out["std"] = json!({ first: std_entry(&c.covariance, 0), second: std_entry(&c.covariance, 1) });
    out
}

#[derive(Deserialize)]
struct PlanFile {
    #[serde(default)]
    pixel_sigma: Option<f64>,
    poses: Vec<PlanPose>,
    #[serde(flatten)]
    transforms: serde_json::Map<String, Value>,
}

#[derive(Deserialize)]
struct PlanPose {
    base_from_ee: RigidEntry,
}

/// Read the `--plan` file: `{"poses": [{"base_from_ee": {..}}, ...], "<first>": {..},
/// "<second>": {..}, "pixel_sigma": 0.05}` with the setup's transform names
/// (`ee_from_camera` and `base_from_target` eye-in-hand, `camera_from_base` and
/// `ee_from_target` eye-to-hand). At most [`MAX_ROBOT_POSES`] poses.
pub fn read_plan(path: &Path, setup: Setup) -> Result<Plan, IoError> {
    parse_plan(&super::read_text(path)?, path, setup)
}

/// [`read_plan`] on the file's text, already read (`path` names it in errors).
pub fn parse_plan(text: &str, path: &Path, setup: Setup) -> Result<Plan, IoError> {
    let f: PlanFile = super::parse_json(text, path)?;
    if f.poses.len() > MAX_ROBOT_POSES {
        return Err(field_err(
            path,
            "poses",
            format!("{} entries, at most {MAX_ROBOT_POSES}", f.poses.len()),
        ));
    }
    let (a, b) = transform_names(setup);
    let get = |name: &str| -> Result<Isometry3<f64>, IoError> {
        let v = f.transforms.get(name).ok_or_else(|| {
            field_err(
                path,
                name,
                format!("missing (a guess for the {} setup)", setup_name(setup)),
            )
        })?;
        let e: RigidEntry =
            serde_json::from_value(v.clone()).map_err(|e| field_err(path, name, e))?;
        e.to_isometry(path, name)
    };
    let pixel_sigma = match f.pixel_sigma {
        None => 0.05,
        Some(s) => {
            let s = bounded(path, "pixel_sigma", s, 100.0)?;
            if s <= 0.0 {
                return Err(field_err(path, "pixel_sigma", "must be positive"));
            }
            s
        }
    };
    Ok(Plan::new(
        f.poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                p.base_from_ee
                    .to_isometry(path, &format!("poses[{i}].base_from_ee"))
            })
            .collect::<Result<_, _>>()?,
        get(a)?,
        get(b)?,
        pixel_sigma,
    ))
}
