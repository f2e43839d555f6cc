//! `spotcal handeye --poses FILE`, from images, and `--plan`.

use serde_json::{Value, json};
use spotcal_camera::Target;
use spotcal_geometry::camera::Camera;
use spotcal_geometry::nalgebra::Isometry3;
use spotcal_handeye::{HandEyeConfig, HandEyeError, HandEyePose, ResidualFrame, axxb, calibrate};
use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity};

use super::CommandError;
use crate::handeye_images::{ImageView, ImagesConfig, Plan, Setup, calibrate_from_images, predict};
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

/// A failure of the from-images pipeline or the plan: not converging is a computation's
/// failure, the rest the data's.
fn images_failure(context: &str, e: HandEyeError) -> CommandError {
    match e {
        HandEyeError::Geometry(spotcal_geometry::GeometryError::DidNotConverge { .. }) => {
            CommandError::compute(format!("{context}: {e}"))
        }
        e => CommandError::input(format!("{context}: {e}")),
    }
}

/// `spotcal handeye --target --intrinsics --robot-poses IMAGE...`: `images` are (name,
/// frame, the robot's `base_from_ee` when it was taken). `context` names the robot poses
/// in errors.
///
/// # Errors
/// [`CommandError`] with the command's messages.
pub fn handeye_images(
    setup: Setup,
    camera: &Camera,
    target: &Target,
    images: &[(String, &Frame, Isometry3<f64>)],
    context: &str,
) -> Result<Value, CommandError> {
    if images.is_empty() {
        return Err(CommandError::input("no images given"));
    }
    let polarity = if target.dark {
        Polarity::Dark
    } else {
        Polarity::Bright
    };
    let det = Detector::new(DetectorConfig::default().polarity(polarity))
        .map_err(|e| CommandError::input(e.to_string()))?;
    let mut spots = Vec::with_capacity(images.len());
    for (name, frame, _) in images {
        if let Some([w, h]) = camera.image_size
            && [frame.width(), frame.height()] != [w as usize, h as usize]
        {
            return Err(CommandError::input(format!(
                "{name}: {} x {} px, the intrinsics are for {w} x {h}",
                frame.width(),
                frame.height()
            )));
        }
        spots.push(
            det.detect(frame)
                .map_err(|e| CommandError::input(format!("{name}: {e}")))?,
        );
    }
    let views: Vec<ImageView<'_>> = spots
        .iter()
        .zip(images)
        .map(|(s, (_, _, p))| ImageView {
            spots: s,
            base_from_ee: *p,
        })
        .collect();
    let cal = calibrate_from_images(setup, camera, target, &views, &ImagesConfig::default())
        .map_err(|e| images_failure(context, e))?;
    if !cal.converged {
        return Err(CommandError::compute(format!(
            "{context}: the refinement on the pixels did not converge in {} iterations",
            cal.iterations
        )));
    }
    let names: Vec<String> = images.iter().map(|(n, _, _)| n.clone()).collect();
    let out = io::handeye_images_json(&cal, &names);
    io::ensure_finite(&out, "output")?;
    Ok(out)
}

/// `spotcal handeye --plan FILE --target --intrinsics`: the predicted standard deviations
/// of a calibration from images at the planned poses. `context` names the plan in errors.
///
/// # Errors
/// [`CommandError`] with the command's messages.
pub fn handeye_plan(
    setup: Setup,
    camera: &Camera,
    target: &Target,
    plan: &Plan,
    context: &str,
) -> Result<Value, CommandError> {
    let p = predict(setup, camera, target, plan, &HandEyeConfig::default())
        .map_err(|e| images_failure(context, e))?;
    let (first, second) = io::transform_names(setup);
    let s = p.std();
    let mut std = serde_json::Map::new();
    std.insert(
        first.into(),
        json!({"rotation_rad": s[0], "translation": s[1]}),
    );
    std.insert(
        second.into(),
        json!({"rotation_rad": s[2], "translation": s[3]}),
    );
    let out = json!({
        "setup": io::setup_name(setup),
        "pixel_sigma": plan.pixel_sigma,
        "predicted_std": std,
        "visible": p.visible,
        "warnings": p.warnings,
    });
    io::ensure_finite(&out, "output")?;
    Ok(out)
}
