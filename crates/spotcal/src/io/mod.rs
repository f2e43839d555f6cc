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
//! | `camera` | the target file and the camera calibration's outputs |
//! | `camera_plot` | the camera calibration's coverage and residual plot (SVG) |
//! | `calibration_images` | several calibration images at known poses |
//! | `intrinsics` | camera intrinsics: spotcal JSON, OpenCV FileStorage, ROS `camera_info` |
//! | `pairs` | the homography pairs file |
//! | `homography` | the `spotcal homography` output |
//! | `rigid` | the rigid transform `{"rotation", "translation"}` |
//! | `laser` | laser samples and the laser calibration report |
//! | `handeye` | hand-eye poses and the hand-eye report |
//! | `handeye_images` | robot poses per image, the from-images report, the `--plan` file |
//! | `pdtpm` | PDTPM geometry, measurements and the kinematic calibration report |

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;
use thiserror::Error;

mod calibration;
mod calibration_images;
mod camera;
mod camera_plot;
mod handeye;
mod handeye_images;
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

pub use calibration::{calibration_json, parse_calibration, read_calibration};
pub use calibration_images::{
    CalibrationImage, MAX_CALIBRATION_IMAGES, calibration_images_json, read_calibration_images,
};
pub use camera::{camera_calibration_json, opencv_yaml, parse_target, read_target, ros_yaml};
pub use camera_plot::camera_calibration_svg;
pub use handeye::{
    eye_in_hand_json, handeye_json, handeye_poses_json, parse_handeye_poses, read_handeye_poses,
};
pub use handeye_images::{
    MAX_ROBOT_POSES, handeye_images_json, parse_plan, parse_robot_poses, read_plan,
    read_robot_poses, robot_poses_json, setup_name, transform_names,
};
pub use homography::homography_json;
pub use image::read_frame;
pub use intrinsics::{intrinsics_json, parse_intrinsics, read_intrinsics};
pub use laser::{
    laser_calibration_json, laser_params_json, laser_samples_json, parse_laser_samples,
    read_laser_samples,
};
pub use layout::{layout_json, parse_layout, read_layout};
pub use matrix::matrix3_json;
pub use pairs::{Pairs, pairs_json, read_pairs};
pub use pdtpm::{
    geometry_json, kinematic_calibration_json, measurements_json, parse_geometry,
    parse_measurements, read_geometry, read_measurements,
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
    /// The file is larger than the input cap ([`max_input_bytes`]).
    #[error(
        "{path}: larger than the input limit of {limit} bytes (set SPOTCAL_MAX_INPUT_BYTES to raise it)"
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The cap, bytes.
        limit: u64,
    },
    /// A value to be written is not finite.
    #[error("output field {field} is not finite")]
    NonFiniteOutput {
        /// The field.
        field: String,
    },
    /// A plot could not be drawn.
    #[error("cannot draw the plot: {reason}")]
    Plot {
        /// The drawing library's error.
        reason: String,
    },
}

/// The default cap on an input file's size, bytes (512 MiB): far above any image or
/// JSON file of the contract, far below what would exhaust memory.
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 512 * 1024 * 1024;

/// The cap on an input file's size, bytes: `SPOTCAL_MAX_INPUT_BYTES` if set to a positive
/// integer, else [`DEFAULT_MAX_INPUT_BYTES`]. Files are read through it, so a device
/// (`/dev/zero`) or a huge file is refused instead of filling memory.
pub fn max_input_bytes() -> u64 {
    std::env::var("SPOTCAL_MAX_INPUT_BYTES")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&v| v > 0)
        .unwrap_or(DEFAULT_MAX_INPUT_BYTES)
}

/// Read a whole file, at most [`max_input_bytes`] of it (a larger file is an error).
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let limit = max_input_bytes();
    let read_err = |source| IoError::Read {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    // A regular file says its size up front; a device or pipe is read up to the cap.
    if file
        .metadata()
        .is_ok_and(|m| m.is_file() && m.len() > limit)
    {
        return Err(IoError::TooLarge {
            path: path.to_owned(),
            limit,
        });
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    if bytes.len() as u64 > limit {
        return Err(IoError::TooLarge {
            path: path.to_owned(),
            limit,
        });
    }
    Ok(bytes)
}

fn read_text(path: &Path) -> Result<String, IoError> {
    String::from_utf8(read_bytes(path)?).map_err(|e| IoError::Parse {
        path: path.to_owned(),
        message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

/// Read a JSON file into its serde type (readers ignore fields they do not know: the
/// contract lets writers add fields).
fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, IoError> {
    parse_json(&read_text(path)?, path)
}

/// [`read_json`] on text already read; `path` names it in errors.
fn parse_json<T: for<'de> Deserialize<'de>>(text: &str, path: &Path) -> Result<T, IoError> {
    serde_json::from_str(text).map_err(|e| IoError::Parse {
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

/// Largest magnitude of a length read from a file, mm (100 m: every rig of the contract
/// fits; squares and products of such numbers stay far from overflow).
pub(crate) const MAX_MM: f64 = 1.0e5;

/// Largest magnitude of a pixel coordinate read from a file (a 100,000 px image and far
/// beyond its border).
pub(crate) const MAX_PX: f64 = 1.0e7;

/// A number from `field` of `path`, finite and within `+-max_abs`.
pub(crate) fn bounded(path: &Path, field: &str, v: f64, max_abs: f64) -> Result<f64, IoError> {
    if v.abs() <= max_abs {
        Ok(v)
    } else {
        Err(field_err(
            path,
            field,
            format!("{} is not a finite number within +-{max_abs:e}", short(v)),
        ))
    }
}

/// A number for a message: exponent form when it is very large or very small (1e308
/// written out has 309 digits).
pub(crate) fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A covariance matrix from `field` of `path`: finite entries within `+-max_abs`,
/// symmetric and positive semi-definite (to rounding), since a pose's or a homography's
/// uncertainty is propagated through it.
pub(crate) fn check_covariance<const N: usize>(
    path: &Path,
    field: &str,
    m: &spotcal_geometry::nalgebra::SMatrix<f64, N, N>,
    max_abs: f64,
) -> Result<(), IoError> {
    for r in 0..N {
        for c in 0..N {
            bounded(path, &format!("{field}[{r}][{c}]"), m[(r, c)], max_abs)?;
        }
    }
    let scale = m.amax().max(f64::MIN_POSITIVE);
    for r in 0..N {
        for c in 0..r {
            if (m[(r, c)] - m[(c, r)]).abs() > 1e-9 * scale {
                return Err(field_err(
                    path,
                    field,
                    format!(
                        "not symmetric: [{r}][{c}] = {} but [{c}][{r}] = {}",
                        short(m[(r, c)]),
                        short(m[(c, r)])
                    ),
                ));
            }
        }
    }
    let dm = spotcal_geometry::nalgebra::DMatrix::from_fn(N, N, |r, c| m[(r, c)]);
    let eig = spotcal_geometry::nalgebra::SymmetricEigen::new(dm).eigenvalues;
    let min = eig.min();
    if min < -1e-9 * scale {
        return Err(field_err(
            path,
            field,
            format!("not positive semi-definite (eigenvalue {min:e})"),
        ));
    }
    Ok(())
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
            // A failed write (a full disk, a closed pipe) is an error, never a silent exit 0.
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(|source| IoError::Write {
                    path: PathBuf::from("<stdout>"),
                    source,
                })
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
