//! The planar calibration file (contract, `spotcal planar calibrate` and `spotcal planar
//! measure`): `ff_from_image`, the layout, the pose, the identified LEDs and the
//! residuals, plus the method, covariance, contour offset and camera when there are, and
//! (written, not read) what each of several calibration images contributed (`views`).

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::homography::Homography;
use spotcal_geometry::nalgebra::SMatrix;
use spotcal_planar::{Calibration, CalibrationMethod, PlanarPose};

use super::intrinsics::IntrinsicsFile;
use super::layout::LayoutFile;
use super::matrix::{from_rows, rows};
use super::{IoError, MAX_MM, bounded, check_covariance, field_err, to_value};

/// Largest magnitude of an entry of `ff_from_image` or of its covariance: the homography
/// maps pixels to millimetres, entries of order 1e-3 to 1e3.
const MAX_HOMOGRAPHY: f64 = 1.0e9;
/// Largest |phi| of the calibration pose, rad.
const MAX_PHI: f64 = 1.0e3;
/// Largest |contour offset|, px: the fitted shift of the half-level contour is a fraction
/// of a pixel; tens of pixels would be a different disc.
const MAX_CONTOUR_OFFSET_PX: f64 = 100.0;

/// The calibration file. `image_from_ff` and `ambiguous` are written for people and
/// other tools but not read: the reader derives them from `ff_from_image` and the
/// layout.
#[derive(Serialize, Deserialize)]
struct CalibrationFile {
    ff_from_image: [[f64; 3]; 3],
    layout: LayoutFile,
    pose: [f64; 3],
    identified: Vec<String>,
    #[serde(default)]
    rms_mm: f64,
    #[serde(default)]
    rms_px: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    method: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    covariance: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    contour_offset_px: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    intrinsics: Option<IntrinsicsFile>,
    #[serde(skip_deserializing)]
    image_from_ff: [[f64; 3]; 3],
    #[serde(skip_deserializing)]
    ambiguous: bool,
    /// Several calibration images: what each contributed (written, not read).
    #[serde(skip_deserializing, skip_serializing_if = "Vec::is_empty")]
    views: Vec<ViewEntry>,
}

#[derive(Serialize, Deserialize)]
struct ViewEntry {
    pose: [f64; 3],
    identified: Vec<String>,
    rms_px: f64,
}

fn method_name(m: CalibrationMethod) -> &'static str {
    match m {
        CalibrationMethod::ClosedForm => "closed_form",
        CalibrationMethod::CentreMl => "centre_ml",
        CalibrationMethod::CameraPose => "camera_pose",
        _ => "contours",
    }
}

impl CalibrationFile {
    fn from_calibration(c: &Calibration) -> Self {
        Self {
            ff_from_image: rows(c.ff_from_image.plane_from_image()),
            layout: LayoutFile::from_layout(&c.layout),
            pose: [c.pose.a, c.pose.b, c.pose.phi],
            identified: c.identified.clone(),
            rms_mm: c.rms_mm,
            rms_px: c.rms_px,
            method: Some(method_name(c.method).to_owned()),
            covariance: c.covariance.as_ref().map(|cov| {
                (0..8)
                    .map(|r| (0..8).map(|k| cov[(r, k)]).collect())
                    .collect()
            }),
            contour_offset_px: c.radius_offset,
            intrinsics: c.camera.as_ref().map(IntrinsicsFile::from_camera),
            image_from_ff: rows(c.ff_from_image.image_from_plane()),
            ambiguous: c.ambiguous,
            views: if c.views.len() > 1 {
                c.views
                    .iter()
                    .map(|v| ViewEntry {
                        pose: [v.pose.a, v.pose.b, v.pose.phi],
                        identified: v.identified.clone(),
                        rms_px: v.rms_px,
                    })
                    .collect()
            } else {
                Vec::new()
            },
        }
    }

    fn into_calibration(self, path: &Path) -> Result<Calibration, IoError> {
        for (r, row) in self.ff_from_image.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                bounded(
                    path,
                    &format!("ff_from_image[{r}][{c}]"),
                    *v,
                    MAX_HOMOGRAPHY,
                )?;
            }
        }
        bounded(path, "pose[0]", self.pose[0], MAX_MM)?;
        bounded(path, "pose[1]", self.pose[1], MAX_MM)?;
        bounded(path, "pose[2]", self.pose[2], MAX_PHI)?;
        for (field, v) in [("rms_mm", self.rms_mm), ("rms_px", self.rms_px)] {
            if !(0.0..=MAX_MM).contains(&v) {
                return Err(field_err(
                    path,
                    field,
                    format!("{v} is not in [0, {MAX_MM:e}]"),
                ));
            }
        }
        if let Some(o) = self.contour_offset_px {
            bounded(path, "contour_offset_px", o, MAX_CONTOUR_OFFSET_PX)?;
        }
        let h = Homography::from_plane_from_image(from_rows(&self.ff_from_image))
            .map_err(|e| field_err(path, "ff_from_image", e))?;
        let layout = self.layout.into_layout(path, "layout")?;
        let pose = PlanarPose::new(self.pose[0], self.pose[1], self.pose[2])
            .map_err(|e| field_err(path, "pose", e))?;
        let method = match self.method.as_deref() {
            None | Some("contours") => CalibrationMethod::Contours,
            Some("centre_ml") => CalibrationMethod::CentreMl,
            Some("closed_form") => CalibrationMethod::ClosedForm,
            Some("camera_pose") => CalibrationMethod::CameraPose,
            Some(other) => {
                return Err(field_err(
                    path,
                    "method",
                    format!("unknown method {other:?}"),
                ));
            }
        };
        let covariance = match self.covariance {
            None => None,
            Some(rows) => {
                if rows.len() != 8 || rows.iter().any(|r| r.len() != 8) {
                    return Err(field_err(path, "covariance", "must be 8 x 8"));
                }
                let m = SMatrix::<f64, 8, 8>::from_fn(|r, c| rows[r][c]);
                check_covariance(path, "covariance", &m, MAX_HOMOGRAPHY)?;
                Some(m)
            }
        };
        let camera = match &self.intrinsics {
            None => None,
            Some(i) => Some(i.to_camera(path, "intrinsics")?),
        };
        Calibration::from_parts(
            h,
            layout,
            pose,
            self.identified,
            self.rms_mm,
            self.rms_px,
            method,
            covariance,
            self.contour_offset_px,
            camera,
        )
        .map_err(|e| field_err(path, "identified", e))
    }
}

/// The calibration file / `spotcal planar calibrate` output.
pub fn calibration_json(c: &Calibration) -> Value {
    to_value(&CalibrationFile::from_calibration(c))
}

/// Read a calibration file written by `spotcal planar calibrate`.
pub fn read_calibration(path: &Path) -> Result<Calibration, IoError> {
    parse_calibration(&super::read_text(path)?, path)
}

/// [`read_calibration`] on the file's text, already read (`path` names it in errors).
pub fn parse_calibration(text: &str, path: &Path) -> Result<Calibration, IoError> {
    let f: CalibrationFile = super::parse_json(text, path)?;
    f.into_calibration(path)
}

#[cfg(test)]
mod tests {
    use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
    use spotcal_geometry::nalgebra::Point2;
    use spotcal_planar::{Led, LedLayout};

    use super::*;
    use crate::io::test_util::scratch;

    fn layout() -> LedLayout {
        let at = |id: &str, x: f64, y: f64| Led {
            id: id.into(),
            position: Point2::new(x, y),
        };
        let leds = vec![
            at("V1", 0.0, 0.0),
            at("V2", 40.0, 0.0),
            at("V3", 0.0, 30.0),
            at("V4", 45.5, 32.25),
        ];
        LedLayout::new(2.5, leds).unwrap()
    }

    #[test]
    fn calibration_round_trips() {
        let m = [
            [0.25, 0.0078125, -80.0],
            [-0.00390625, 0.25, 630.0],
            [0.0, 0.0, 1.0],
        ];
        let h = Homography::from_plane_from_image(from_rows(&m)).unwrap();
        let pose = PlanarPose::new(0.5, 690.0, 0.125).unwrap();
        let ids = vec!["V1".to_owned(), "V2".to_owned(), "V4".to_owned()];
        let cov = SMatrix::<f64, 8, 8>::from_fn(|r, c| if r == c { 0.5 } else { 0.0 });
        let k = Intrinsics::new(543.0, 543.0, 0.0, 320.0, 240.0).unwrap();
        let cam = Camera::new(k, Distortion::from_opencv(&[-0.25, 0.0, 0.0, 0.0]).unwrap())
            .with_image_size(640, 480);
        let bare = Calibration::from_parts(
            h,
            layout(),
            pose,
            ids.clone(),
            0.0625,
            0.125,
            CalibrationMethod::ClosedForm,
            None,
            None,
            None,
        )
        .unwrap();
        let full = Calibration::from_parts(
            h,
            layout(),
            pose,
            ids,
            0.0625,
            0.125,
            CalibrationMethod::Contours,
            Some(cov),
            Some(-0.375),
            Some(cam),
        )
        .unwrap();
        for c in [bare, full] {
            let path = scratch("calibration.json", &calibration_json(&c));
            assert_eq!(read_calibration(&path).unwrap(), c);
        }
    }
}
