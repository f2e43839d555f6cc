//! File formats of the command-line contract (`../shared/cli-contract.md`).
//!
//! One file per format. A format that is read and written has one serde type used in
//! both directions: readers deserialize it, then validate it and convert it to the
//! domain type, with an [`IoError`] that names the file and the field; writers convert
//! the domain value into it. Writers return `serde_json::Value`s (so keys come out
//! sorted and numbers as serde_json writes them) whose numbers are finite (JSON has no
//! NaN); [`write_json`] prints them with [`to_pretty_string`].
//!
//! | file | format |
//! |---|---|
//! | `pretty` | the indented JSON printer |
//! | `image` | image files |
//! | `matrix` | 3x3 matrices as arrays of rows |
//! | `spots` | the `spotcal detect` spot object |
//! | `layout` | the LED layout file |
//! | `calibration` | the planar calibration file |
//! | `intrinsics` | camera intrinsics: spotcal JSON, OpenCV FileStorage, ROS `camera_info` |
//! | `pairs` | the homography pairs file |
//! | `homography` | the `spotcal homography` output |
//! | `rigid` | the rigid transform `{"rotation", "translation"}` |
//! | `laser` | laser samples and the laser calibration report |
//! | `handeye` | hand-eye poses and the hand-eye report |
//! | `pdtpm` | PDTPM geometry, measurements and the kinematic calibration report |

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;
use thiserror::Error;

mod calibration;
mod handeye;
mod homography;
mod image;
mod intrinsics;
mod laser;
mod layout;
mod matrix;
mod pairs;
mod pdtpm;
mod pretty;
mod rigid;
mod spots;

pub use calibration::{calibration_json, read_calibration};
pub use handeye::{handeye_json, handeye_poses_json, read_handeye_poses};
pub use homography::homography_json;
pub use image::read_frame;
pub use intrinsics::{intrinsics_json, read_intrinsics};
pub use laser::{
    laser_calibration_json, laser_params_json, laser_samples_json, read_laser_samples,
};
pub use layout::{layout_json, read_layout};
pub use matrix::matrix3_json;
pub use pairs::{Pairs, pairs_json, read_pairs};
pub use pdtpm::{
    geometry_json, kinematic_calibration_json, measurements_json, read_geometry, read_measurements,
};
pub use pretty::to_pretty_string;
pub use rigid::{ROTATION_FILE_TOLERANCE, rigid_json};
pub use spots::spot_json;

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

fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Read {
        path: path.to_owned(),
        source,
    })
}

/// Read a JSON file into its serde type (readers ignore fields they do not know: the
/// contract lets writers add fields).
fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, IoError> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| IoError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// A file's serde type as a JSON value.
fn to_value<T: Serialize>(value: &T) -> Value {
    // The file types hold numbers, strings, vectors and string-keyed structs, which
    // always serialize (a non-finite number becomes null, which `write_json` rejects);
    // null is only a fallback that cannot be reached.
    serde_json::to_value(value).unwrap_or(Value::Null)
}

fn field_err(path: &Path, field: &str, reason: impl std::fmt::Display) -> IoError {
    IoError::Field {
        path: path.to_owned(),
        field: field.to_owned(),
        reason: reason.to_string(),
    }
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

/// Helpers of the round-trip tests: a scratch file and a tolerance comparison.
#[cfg(test)]
pub(crate) mod test_util {
    use std::ops::Deref;
    use std::path::{Path, PathBuf};

    use serde_json::Value;

    /// A scratch file, removed when dropped; it derefs to its path.
    pub(crate) struct Scratch(PathBuf);

    impl Deref for Scratch {
        type Target = Path;

        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    /// `value` written with [`super::write_json`] to a scratch file of its own (the
    /// process id keeps concurrent test runs apart).
    pub(crate) fn scratch(name: &str, value: &Value) -> Scratch {
        let path =
            std::env::temp_dir().join(format!("spotcal-io-test-{}-{name}", std::process::id()));
        super::write_json(value, Some(&path)).unwrap();
        Scratch(path)
    }

    /// `|a - b| <= tol` entry by entry.
    pub(crate) fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn ensure_finite_finds_nulls() {
        assert!(ensure_finite(&json!({"a": [1.0, 2.0]}), "x").is_ok());
        let err = ensure_finite(&json!({"a": [1.0, null]}), "x").unwrap_err();
        assert!(err.to_string().contains("x.a[1]"));
    }
}
