//! `spotcal camera calibrate`.

use serde_json::Value;
use spotcal_camera::{
    CalibrationConfig, CameraCalibration, CameraError, ModelChoice, Target, calibrate,
};
use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity, Spot};

use super::CommandError;
use crate::io;

/// Options of [`camera_calibrate`]; defaults as the command: the model chosen by held-out
/// error, no skew.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CameraOptions {
    /// The distortion model.
    pub model: ModelChoice,
    /// Fit the skew.
    pub skew: bool,
}

impl Default for CameraOptions {
    fn default() -> Self {
        Self {
            model: ModelChoice::Auto,
            skew: false,
        }
    }
}

impl CameraOptions {
    /// Set the model.
    pub fn model(mut self, m: ModelChoice) -> Self {
        self.model = m;
        self
    }
    /// Fit the skew (or not).
    pub fn skew(mut self, on: bool) -> Self {
        self.skew = on;
        self
    }
}

/// `spotcal camera calibrate` on named frames of one size: the report (a valid
/// `--intrinsics` file) and the calibration (for the other formats and the plot).
///
/// # Errors
/// [`CommandError`] with the command's messages.
pub fn camera_calibrate(
    target: &Target,
    images: &[(String, &Frame)],
    options: &CameraOptions,
) -> Result<(Value, CameraCalibration), CommandError> {
    let polarity = if target.dark {
        Polarity::Dark
    } else {
        Polarity::Bright
    };
    let det = Detector::new(DetectorConfig::default().polarity(polarity))
        .map_err(|e| CommandError::input(e.to_string()))?;
    let mut size: Option<[u32; 2]> = None;
    let mut spots: Vec<Vec<Spot>> = Vec::with_capacity(images.len());
    for (name, frame) in images {
        let here = [frame.width() as u32, frame.height() as u32];
        match size {
            None => size = Some(here),
            Some(s) if s != here => {
                return Err(CommandError::input(format!(
                    "{name}: {} x {} px, the first image is {} x {}",
                    here[0], here[1], s[0], s[1]
                )));
            }
            _ => {}
        }
        spots.push(
            det.detect(frame)
                .map_err(|e| CommandError::input(format!("{name}: {e}")))?,
        );
    }
    let size = size.ok_or_else(|| CommandError::input("no images"))?;
    let config = match options.model {
        ModelChoice::Fixed(m) => CalibrationConfig::default().model(m),
        _ => CalibrationConfig::default().auto_model(),
    }
    .skew(options.skew);
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let cal = calibrate(&refs, target, size, &config).map_err(|e| match e {
        CameraError::NotEnoughViews { .. } | CameraError::Degenerate { .. } => {
            CommandError::input(e.to_string())
        }
        e => CommandError::compute(e.to_string()),
    })?;
    let names: Vec<String> = images.iter().map(|(n, _)| n.clone()).collect();
    Ok((io::camera_calibration_json(&cal, &names), cal))
}
