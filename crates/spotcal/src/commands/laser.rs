//! `spotcal laser calibrate`.

use serde_json::Value;
use spotcal_geometry::camera::Camera;
use spotcal_laser::{CalibrationConfig, LaserError, OutlierRule, Sample, calibrate};

use super::CommandError;
use crate::io;

/// Options of [`laser_calibrate`]; defaults as `spotcal laser calibrate`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LaserOptions {
    /// The outlier rule (default: robust at 4 sigmas).
    pub outliers: OutlierRule,
    /// A known pixel noise, px (default: estimated).
    pub sigma_px: Option<f64>,
}

impl Default for LaserOptions {
    fn default() -> Self {
        Self {
            outliers: OutlierRule::Robust { threshold: 4.0 },
            sigma_px: None,
        }
    }
}

impl LaserOptions {
    /// Set the outlier rule.
    pub fn outliers(mut self, rule: OutlierRule) -> Self {
        self.outliers = rule;
        self
    }
    /// Use a known pixel noise.
    pub fn sigma_px(mut self, s: f64) -> Self {
        self.sigma_px = Some(s);
        self
    }
}

/// `spotcal laser calibrate`.
///
/// # Errors
/// [`CommandError`] with the command's messages, each starting with `context`.
pub fn laser_calibrate(
    camera: &Camera,
    samples: &[Sample],
    options: &LaserOptions,
    context: &str,
) -> Result<Value, CommandError> {
    let mut cfg = CalibrationConfig::default().outliers(options.outliers);
    if let Some(s) = options.sigma_px {
        cfg = cfg.sigma_px(s);
    }
    let cal = calibrate(camera, samples, &cfg).map_err(|e| match e {
        // Non-convergence would be a failed computation; everything the library reports
        // here is about the data or the options.
        LaserError::Geometry(spotcal_geometry::GeometryError::DidNotConverge { .. }) => {
            CommandError::compute(format!("{context}: {e}"))
        }
        e => CommandError::input(format!("{context}: {e}")),
    })?;
    let out = io::laser_calibration_json(&cal);
    io::ensure_finite(&out, "output")?;
    Ok(out)
}
