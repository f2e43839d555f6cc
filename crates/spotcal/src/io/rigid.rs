//! The rigid transform of every pose-carrying file (contract, "General rules"):
//! `{"rotation": [[3x3]], "translation": [x, y, z]}`, `a_from_b` maps frame b to frame a.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::{Isometry3, Translation3};
use spotcal_geometry::rotation::rotation_from_matrix;

use super::matrix::{from_rows, rows};
use super::{IoError, MAX_MM, bounded, field_err, to_value};

/// Rotation matrices in files must be orthonormal to this (max deviation of `R^T R`
/// from I); they are then projected onto SO(3).
pub const ROTATION_FILE_TOLERANCE: f64 = 1e-6;

/// A rigid transform in a file.
#[derive(Serialize, Deserialize)]
pub(super) struct RigidEntry {
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
}

impl RigidEntry {
    /// The file form of a transform.
    pub(super) fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        Self {
            rotation: rows(iso.rotation.to_rotation_matrix().matrix()),
            translation: [t.x, t.y, t.z],
        }
    }

    /// The transform, its rotation orthonormal to [`ROTATION_FILE_TOLERANCE`] and then
    /// projected onto SO(3); errors name `field`.
    pub(super) fn to_isometry(&self, path: &Path, field: &str) -> Result<Isometry3<f64>, IoError> {
        let m = from_rows(&self.rotation);
        if m.iter().any(|v| !v.is_finite()) {
            return Err(field_err(path, &format!("{field}.rotation"), "not finite"));
        }
        for (k, v) in self.translation.iter().enumerate() {
            bounded(path, &format!("{field}.translation[{k}]"), *v, MAX_MM)?;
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
    to_value(&RigidEntry::from_isometry(iso))
}

#[cfg(test)]
mod tests {
    use spotcal_geometry::nalgebra::{UnitQuaternion, Vector3};

    use super::*;
    use crate::io::test_util::close;

    #[test]
    fn rigid_round_trips_and_names_a_bad_rotation() {
        let iso = Isometry3::from_parts(
            Translation3::new(12.5, -300.0, 1.25),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.2, 2.0)),
        );
        let v = rigid_json(&iso);
        let back: RigidEntry = serde_json::from_value(v).unwrap();
        let got = back.to_isometry(Path::new("f.json"), "pose").unwrap();
        assert!((got.inverse() * iso).rotation.angle() < 1e-12);
        let (a, b) = (got.translation.vector, iso.translation.vector);
        assert!(close(a.as_slice(), b.as_slice(), 1e-12));

        let mut bad = RigidEntry::from_isometry(&iso);
        bad.rotation[0][0] += 1e-3;
        let err = bad.to_isometry(Path::new("f.json"), "pose").unwrap_err();
        assert!(
            err.to_string().starts_with("f.json: field pose.rotation: "),
            "{err}"
        );
    }
}
