//! The calibration images file (contract, "Several images: `planar calibrate --poses
//! FILE`"): `{"images": [{"image": "cal_1.png", "pose": [a, b, phi]}, ...]}`, image paths
//! relative to the file's directory, poses `ff_from_ee` in mm and rad.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_planar::PlanarPose;

use super::{IoError, MAX_MM, bounded, field_err, read_json, to_value};

/// Largest |phi| of a pose, rad (as the calibration file's).
const MAX_PHI: f64 = 1.0e3;

/// Most images a file may list: each is read and detected, so a file of a few megabytes
/// could otherwise ask for hours of work.
pub const MAX_CALIBRATION_IMAGES: usize = 10_000;

#[derive(Serialize, Deserialize)]
struct ImagesFile {
    images: Vec<ImageEntry>,
}

#[derive(Serialize, Deserialize)]
struct ImageEntry {
    image: String,
    pose: [f64; 3],
}

/// One calibration image: where it is (resolved against the file's directory) and the
/// EE's pose when it was taken.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CalibrationImage {
    /// The image file.
    pub image: PathBuf,
    /// Its pose `ff_from_ee`.
    pub pose: PlanarPose,
}

/// Read a calibration images file: 1 to [`MAX_CALIBRATION_IMAGES`] images; relative image
/// paths are taken relative to the file's directory.
pub fn read_calibration_images(path: &Path) -> Result<Vec<CalibrationImage>, IoError> {
    let f: ImagesFile = read_json(path)?;
    if f.images.is_empty() {
        return Err(field_err(path, "images", "lists no image"));
    }
    if f.images.len() > MAX_CALIBRATION_IMAGES {
        return Err(field_err(
            path,
            "images",
            format!(
                "lists {} images, more than the limit of {MAX_CALIBRATION_IMAGES}",
                f.images.len()
            ),
        ));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    f.images
        .into_iter()
        .enumerate()
        .map(|(i, e)| {
            if e.image.is_empty() {
                return Err(field_err(path, &format!("images[{i}].image"), "is empty"));
            }
            let a = bounded(path, &format!("images[{i}].pose[0]"), e.pose[0], MAX_MM)?;
            let b = bounded(path, &format!("images[{i}].pose[1]"), e.pose[1], MAX_MM)?;
            let phi = bounded(path, &format!("images[{i}].pose[2]"), e.pose[2], MAX_PHI)?;
            let pose = PlanarPose::new(a, b, phi)
                .map_err(|err| field_err(path, &format!("images[{i}].pose"), err))?;
            Ok(CalibrationImage {
                image: dir.join(&e.image),
                pose,
            })
        })
        .collect()
}

/// The calibration images file for `images` (paths written as given).
pub fn calibration_images_json(images: &[(String, PlanarPose)]) -> Value {
    to_value(&ImagesFile {
        images: images
            .iter()
            .map(|(image, p)| ImageEntry {
                image: image.clone(),
                pose: [p.a, p.b, p.phi],
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::io::test_util::scratch;

    #[test]
    fn round_trips_with_paths_relative_to_the_file() {
        let poses = vec![
            (
                "cal_1.png".to_owned(),
                PlanarPose::new(0.5, 690.0, 0.125).unwrap(),
            ),
            (
                "sub/cal_2.png".to_owned(),
                PlanarPose::new(-40.0, 700.0, -1.5).unwrap(),
            ),
        ];
        let path = scratch("calibration-images.json", &calibration_images_json(&poses));
        let read = read_calibration_images(&path).unwrap();
        let dir = path.parent().unwrap();
        assert_eq!(read.len(), 2);
        for (r, (name, pose)) in read.iter().zip(&poses) {
            assert_eq!(r.image, dir.join(name));
            assert_eq!(r.pose, *pose);
        }
    }

    #[test]
    fn bad_files_name_the_field() {
        for (value, field) in [
            (json!({"images": []}), "images"),
            (
                json!({"images": vec![json!({"image": "a.png", "pose": [0, 0, 0]}); MAX_CALIBRATION_IMAGES + 1]}),
                "more than the limit",
            ),
            (
                json!({"images": [{"image": "", "pose": [0, 0, 0]}]}),
                "images[0].image",
            ),
            (
                json!({"images": [{"image": "a.png", "pose": [0, 1e300, 0]}]}),
                "images[0].pose[1]",
            ),
            (
                json!({"images": [{"image": "a.png", "pose": [0, 0, 0]}, {"image": "b.png", "pose": [0, 0, 1e9]}]}),
                "images[1].pose[2]",
            ),
        ] {
            let path = scratch("calibration-images-bad.json", &value);
            let e = read_calibration_images(&path).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
