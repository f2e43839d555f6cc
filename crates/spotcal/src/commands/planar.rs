//! `spotcal planar calibrate | measure [--joint]`.

use serde_json::{Value, json};
use spotcal_geometry::camera::Camera;
use spotcal_planar::identify::{Handedness, IdentifyConfig};
use spotcal_planar::{
    Calibration, CalibrationConfig, CalibrationMethod, CalibrationView, LedLayout, PlanarError,
    PlanarPose, PoseMeasurement, calibrate_views, measure, measure_joint,
};
use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity, Spot};

use super::CommandError;
use crate::io;

/// Options of [`planar_calibrate`] and [`planar_measure`]; defaults as the commands:
/// bright spots, centre ML, image handedness, the default model tolerance, no intrinsics.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlanarOptions {
    /// The spots' polarity.
    pub polarity: Polarity,
    /// The calibration method.
    pub method: CalibrationMethod,
    /// The identification's handedness.
    pub handedness: Handedness,
    /// The identification's model tolerance, px.
    pub model_tolerance: Option<f64>,
    /// Intrinsics, with the name to give them in errors.
    pub camera: Option<(String, Camera)>,
    /// `measure`: one joint fit over all images (`--joint`).
    pub joint: bool,
}

impl Default for PlanarOptions {
    fn default() -> Self {
        Self {
            polarity: Polarity::Bright,
            method: CalibrationMethod::CentreMl,
            handedness: Handedness::Image,
            model_tolerance: None,
            camera: None,
            joint: false,
        }
    }
}

impl PlanarOptions {
    /// Set the polarity.
    pub fn polarity(mut self, p: Polarity) -> Self {
        self.polarity = p;
        self
    }
    /// Set the method.
    pub fn method(mut self, m: CalibrationMethod) -> Self {
        self.method = m;
        self
    }
    /// Set the handedness.
    pub fn handedness(mut self, h: Handedness) -> Self {
        self.handedness = h;
        self
    }
    /// Set the model tolerance, px.
    pub fn model_tolerance(mut self, t: f64) -> Self {
        self.model_tolerance = Some(t);
        self
    }
    /// Use intrinsics (`name` for errors).
    pub fn camera(mut self, name: impl Into<String>, c: Camera) -> Self {
        self.camera = Some((name.into(), c));
        self
    }
    /// Fit all images jointly (`measure --joint`).
    pub fn joint(mut self, on: bool) -> Self {
        self.joint = on;
        self
    }
}

fn detector(p: Polarity) -> Result<Detector, CommandError> {
    Detector::new(DetectorConfig::default().polarity(p))
        .map_err(|e| CommandError::input(e.to_string()))
}

fn same_size(camera: &Camera, frame: &Frame) -> Result<(), String> {
    match camera.image_size {
        Some([w, h]) if (w as usize, h as usize) != (frame.width(), frame.height()) => {
            Err(format!(
                "intrinsics for a {w} x {h} image, the image is {} x {}",
                frame.width(),
                frame.height()
            ))
        }
        _ => Ok(()),
    }
}

/// `spotcal planar calibrate`: `images` are (name, frame, pose) with at least one; returns
/// the calibration file's JSON (with the command's `image`, `spots` and per-view fields)
/// and whether the layout is symmetric (the command warns on stderr).
///
/// # Errors
/// [`CommandError`] with the command's messages (`not identified: NAME: ...`).
pub fn planar_calibrate(
    layout: &LedLayout,
    images: &[(String, &Frame, PlanarPose)],
    options: &PlanarOptions,
) -> Result<(Value, bool), CommandError> {
    if images.is_empty() {
        return Err(CommandError::input(
            "give --pose A,B,PHI and an IMAGE, or --poses FILE",
        ));
    }
    let det = detector(options.polarity)?;
    let mut identify = IdentifyConfig::default().handedness(options.handedness);
    if let Some(t) = options.model_tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(CommandError::input(format!(
                "--model-tolerance: must be a positive number of pixels, got {t}"
            )));
        }
        identify = identify.tolerance(t);
    }
    let mut cfg = CalibrationConfig::default()
        .method(options.method)
        .identify(identify);
    let mut spots: Vec<Vec<Spot>> = Vec::with_capacity(images.len());
    for (name, frame, _) in images {
        if let Some((p, c)) = &options.camera {
            same_size(c, frame)
                .map_err(|e| CommandError::input(format!("--intrinsics {p}: {e} ({name})")))?;
        }
        spots.push(
            det.detect(frame)
                .map_err(|e| CommandError::input(format!("{name}: {e}")))?,
        );
    }
    if let Some((_, c)) = &options.camera {
        cfg = cfg.camera(*c);
    }
    let views: Vec<CalibrationView<'_>> = spots
        .iter()
        .zip(images)
        .map(|(s, (_, _, pose))| CalibrationView {
            spots: s,
            pose: *pose,
        })
        .collect();
    let cal = calibrate_views(&views, layout, &cfg).map_err(|e| {
        // Which image: the single one, or the one the error names.
        let (name, e) = match e {
            PlanarError::InView { view, source } => {
                (&images[view.min(images.len() - 1)].0, *source)
            }
            e => (&images[0].0, e),
        };
        match e {
            // The contract's refusal: the line says `not identified:` first, then where.
            PlanarError::Identification { reason } => {
                CommandError::input(format!("not identified: {name}: {reason}"))
            }
            e => CommandError::input(format!("{name}: {e}")),
        }
    })?;
    let mut out = io::calibration_json(&cal);
    if let Some(obj) = out.as_object_mut() {
        obj.insert("image".into(), json!(images[0].0));
        obj.insert("spots".into(), json!(spots[0].len()));
        if let Some(Value::Array(views)) = obj.get_mut("views") {
            for ((v, (name, _, _)), s) in views.iter_mut().zip(images).zip(&spots) {
                if let Some(v) = v.as_object_mut() {
                    v.insert("image".into(), json!(name));
                    v.insert("spots".into(), json!(s.len()));
                }
            }
        }
    }
    Ok((out, !layout.symmetries().is_empty()))
}

/// `spotcal planar measure [--joint]`: `images` are (name, the frame or why it could not
/// be read). Returns `{"poses": [..]}` and, with `joint`, the refined calibration's file.
///
/// # Errors
/// [`CommandError::Input`] when no image could be measured, or the joint fit fails.
pub fn planar_measure(
    calibration: &Calibration,
    images: &[(String, Result<&Frame, String>)],
    options: &PlanarOptions,
) -> Result<(Value, Option<Value>), CommandError> {
    let det = detector(options.polarity)?;
    let detected: Vec<Result<Vec<Spot>, String>> = images
        .iter()
        .map(|(_, f)| {
            f.clone()
                .and_then(|f| match &calibration.camera {
                    Some(c) => same_size(c, f)
                        .map(|()| f)
                        .map_err(|e| format!("the calibration's camera: {e}")),
                    None => Ok(f),
                })
                .and_then(|f| det.detect(f).map_err(|e| e.to_string()))
        })
        .collect();
    // The spots' own centre uncertainties are used; 0.01 px where a spot has none.
    let (results, refined): (Vec<Result<PoseMeasurement, String>>, Option<Calibration>) =
        if options.joint {
            let spots: Vec<&[Spot]> = detected
                .iter()
                .filter_map(|d| d.as_ref().ok().map(Vec::as_slice))
                .collect();
            let joint = measure_joint(&spots, calibration, 0.01)
                .map_err(|e| CommandError::input(format!("--joint: {e}")))?;
            let mut each = joint.poses.into_iter();
            let results = detected
                .iter()
                .map(|d| match d {
                    Ok(_) => each
                        .next()
                        .unwrap_or_else(|| {
                            Err(PlanarError::Degenerate {
                                reason: "not measured".into(),
                            })
                        })
                        .map_err(|e| e.to_string()),
                    Err(e) => Err(e.clone()),
                })
                .collect();
            (results, Some(joint.calibration))
        } else {
            let results = detected
                .iter()
                .map(|d| {
                    d.as_ref().map_err(Clone::clone).and_then(|spots| {
                        measure(spots, calibration, 0.01).map_err(|e| e.to_string())
                    })
                })
                .collect();
            (results, None)
        };
    let mut poses = Vec::new();
    let mut measured = 0;
    let mut last_error = String::new();
    for ((name, _), result) in images.iter().zip(results) {
        match result {
            Ok(m) => {
                measured += 1;
                let sd = m.std();
                poses.push(json!({
                    "image": name, "a": m.pose.a, "b": m.pose.b, "phi": m.pose.phi,
                    "leds": m.leds, "rms_mm": m.rms_mm,
                    "std": {"a": sd[0], "b": sd[1], "phi": sd[2]},
                }));
            }
            Err(e) => {
                last_error = format!("{name}: {e}");
                poses.push(json!({"image": name, "error": e}));
            }
        }
    }
    if measured == 0 {
        return Err(CommandError::input(format!(
            "no image could be measured ({last_error})"
        )));
    }
    Ok((
        json!({ "poses": poses }),
        refined.as_ref().map(io::calibration_json),
    ))
}
