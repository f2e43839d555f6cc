//! ViSP's real eye-in-hand set (`realdata/visp-handeye-2018/`): 8 Franka Panda poses
//! `fMe_i` and 8 chessboard poses `cMo_i` as `vpPoseVector` YAML files, with ViSP's
//! published hand-eye result `eMc`.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use yaml_rust2::{Yaml, YamlLoader};

/// A `vpPoseVector` file: `rows: 6`, `cols: 1`, `data:` a list of six one-element lists,
/// `tx ty tz` in metres and the θu rotation vector in rad. Returned with the translation
/// in mm.
///
/// # Errors
/// The file cannot be read, is not YAML, or does not hold six finite numbers.
pub fn read_pose_vector(path: &Path) -> Result<Isometry3<f64>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let docs = YamlLoader::load_from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let number = |y: &Yaml| match y {
        Yaml::Real(s) => s.parse::<f64>().ok(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let values: Vec<f64> = docs
        .first()
        .and_then(|d| d["data"].as_vec())
        .map(|rows| {
            rows.iter()
                .filter_map(|r| r.as_vec().and_then(|c| c.first()).and_then(number))
                .collect()
        })
        .unwrap_or_default();
    if values.len() != 6 || values.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{}: not six finite numbers under data",
            path.display()
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(values[0] * 1e3, values[1] * 1e3, values[2] * 1e3),
        UnitQuaternion::from_scaled_axis(Vector3::new(values[3], values[4], values[5])),
    ))
}

/// The 8 pose pairs `(fMe_i, cMo_i)` (mm), or `None` (with a printed reason) when the
/// folder is absent.
pub fn handeye_set() -> Option<Vec<(Isometry3<f64>, Isometry3<f64>)>> {
    let dir = crate::realdata("visp-handeye-2018")?;
    Some(
        (1..=8)
            .map(|i| {
                let read = |name: String| read_pose_vector(&dir.join(name)).unwrap();
                (
                    read(format!("pose_fPe_{i}.yaml")),
                    read(format!("pose_cPo_{i}.yaml")),
                )
            })
            .collect(),
    )
}

/// ViSP's published `eMc` for this set (mm, rad).
pub fn published_emc() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(53.45567035, -9.516983454, -45.10223842),
        UnitQuaternion::from_scaled_axis(Vector3::new(-0.0234728216, -0.07938837693, 1.574587196)),
    )
}
