//! `spotcal handeye --poses FILE`.

use serde_json::{Value, json};
use spotcal_handeye::{HandEyeConfig, HandEyeError, HandEyePose, ResidualFrame, axxb, calibrate};

use super::CommandError;
use crate::handeye_images::Setup;
use crate::io;

/// Options of [`handeye_poses`]; defaults as `spotcal handeye`: eye-to-hand, residuals in
/// the target frame, the rotation weight estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HandEyeOptions {
    /// Where the camera is.
    pub setup: Setup,
    /// The frame of the pose residuals.
    pub residual_frame: ResidualFrame,
    /// A fixed rotation weight, mm/rad.
    pub rotation_weight: Option<f64>,
}

impl Default for HandEyeOptions {
    fn default() -> Self {
        Self {
            setup: Setup::EyeToHand,
            residual_frame: ResidualFrame::Target,
            rotation_weight: None,
        }
    }
}

impl HandEyeOptions {
    /// Set the setup.
    pub fn setup(mut self, s: Setup) -> Self {
        self.setup = s;
        self
    }
    /// Set the residual frame.
    pub fn residual_frame(mut self, f: ResidualFrame) -> Self {
        self.residual_frame = f;
        self
    }
    /// Use a fixed rotation weight, mm/rad.
    pub fn rotation_weight(mut self, w: f64) -> Self {
        self.rotation_weight = Some(w);
        self
    }
}

/// A hand-eye failure: not converging is a computation's failure, the rest the data's.
pub(crate) fn handeye_failure(context: &str, e: HandEyeError) -> CommandError {
    match e {
        HandEyeError::Geometry(spotcal_geometry::GeometryError::DidNotConverge { .. }) => {
            CommandError::compute(format!("{context}: {e}"))
        }
        HandEyeError::NotEnoughPoints { needed, got } => CommandError::input(format!(
            "{context}: not enough poses: needed {needed}, got {got}"
        )),
        // Degenerate rotations, singular systems, invalid options: the data or options.
        e => CommandError::input(format!("{context}: {e}")),
    }
}

/// `spotcal handeye --poses FILE` on the pose pairs.
///
/// # Errors
/// [`CommandError`] with the command's messages, each starting with `context`.
pub fn handeye_poses(
    poses: &[HandEyePose],
    options: &HandEyeOptions,
    context: &str,
) -> Result<Value, CommandError> {
    let frame_name = match options.residual_frame {
        ResidualFrame::Camera => "camera",
        _ => "target",
    };
    let mut cfg = HandEyeConfig::default().residual_frame(options.residual_frame);
    if let Some(w) = options.rotation_weight {
        cfg = cfg.rotation_weight(w);
    }
    let failure = |e| handeye_failure(context, e);
    let not_converged = |iterations: usize| {
        CommandError::compute(format!(
            "{context}: refinement did not converge in {iterations} iterations"
        ))
    };
    let (mut out, method) = match options.setup {
        Setup::EyeInHand => {
            let cal = axxb::calibrate(poses, &cfg).map_err(failure)?;
            if !cal.converged {
                return Err(not_converged(cal.iterations));
            }
            (io::eye_in_hand_json(&cal), "park-martin")
        }
        _ => {
            let cal = calibrate(poses, &cfg).map_err(failure)?;
            if !cal.converged {
                return Err(not_converged(cal.iterations));
            }
            (io::handeye_json(&cal), "dornaika")
        }
    };
    out["setup"] = json!(io::setup_name(options.setup));
    out["method"] = json!(method);
    out["residual_frame"] = json!(frame_name);
    io::ensure_finite(&out, "output")?;
    Ok(out)
}
