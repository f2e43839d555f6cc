//! `spotcal handeye --poses FILE [--method dornaika]`.

use std::path::PathBuf;

use clap::ValueEnum;
use serde_json::json;
use spotcal::handeye::{HandEyeConfig, HandEyeError, ResidualFrame, calibrate};
use spotcal::io;

use super::Failure;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Method {
    /// Dornaika & Horaud (1998) closed form, then Levenberg-Marquardt on the pose
    /// residuals.
    Dornaika,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum SetupArg {
    /// Camera fixed, target on the hand: `camera_from_target_i = camera_from_base *
    /// base_from_ee_i * ee_from_target` (AX = YB, Dornaika & Horaud).
    EyeToHand,
    /// Camera on the hand, target fixed: `base_from_target = base_from_ee_i *
    /// ee_from_camera * camera_from_target_i` (AX = XB: Park & Martin, then the same
    /// refinement on the poses as measured).
    EyeInHand,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum FrameArg {
    /// `measured^-1 * predicted`: the error of the target origin. Right when
    /// `camera_from_target` is measured directly (PnP of a target on the hand).
    Target,
    /// `predicted * measured^-1`: the error of the camera origin. Right when
    /// `camera_from_target` is the inverse of a measured pose, e.g. eye-in-hand data
    /// fed as `base_from_ee = fMe`, `camera_from_target = cMo^-1`.
    Camera,
}

/// Robot-world-hand-eye calibration AX = YB: `camera_from_target_i = camera_from_base *
/// base_from_ee_i * ee_from_target` (eye-to-hand, target on the hand; eye-in-hand data
/// fit with the camera poses inverted, see docs/handeye.md).
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct Args {
    /// `{"poses": [{"base_from_ee": {rotation, translation}, "camera_from_target":
    /// {rotation, translation}}, ...]}` (mm), at least 3 poses rotating about two axes.
    #[arg(long, value_name = "FILE")]
    poses: PathBuf,
    /// Where the camera is. The input is the same in both: `camera_from_target` as the
    /// camera measures it (OpenCV's rvec/tvec, ViSP's cMo), never inverted.
    #[arg(long, value_enum, default_value = "eye-to-hand")]
    setup: SetupArg,
    /// Solver.
    #[arg(long, value_enum, default_value = "dornaika")]
    method: Method,
    /// Frame of the pose residuals (default `target`: the measured `camera_from_target`'s
    /// own; `camera` for eye-to-hand data fed inverted).
    #[arg(long, value_enum, default_value = "target")]
    residual_frame: FrameArg,
    /// Fixed weight of the rotation residuals, mm/rad (default: estimated from the data
    /// by variance-component estimation).
    #[arg(long, value_name = "MM_PER_RAD")]
    rotation_weight: Option<f64>,
    /// Write the JSON here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub(crate) fn run(a: &Args) -> Result<(), Failure> {
    let poses = io::read_handeye_poses(&a.poses)?;
    let (frame, frame_name) = match a.residual_frame {
        FrameArg::Target => (ResidualFrame::Target, "target"),
        FrameArg::Camera => (ResidualFrame::Camera, "camera"),
    };
    let mut cfg = HandEyeConfig::default().residual_frame(frame);
    if let Some(w) = a.rotation_weight {
        cfg = cfg.rotation_weight(w);
    }
    let context = a.poses.display().to_string();
    let failure = |e: HandEyeError| match e {
        HandEyeError::Geometry(spotcal::geometry::GeometryError::DidNotConverge { .. }) => {
            Failure::Compute(format!("{context}: {e}"))
        }
        HandEyeError::NotEnoughPoints { needed, got } => Failure::Input(format!(
            "{context}: not enough poses: needed {needed}, got {got}"
        )),
        // Degenerate rotations, singular systems, invalid options: the data or options.
        e => Failure::Input(format!("{context}: {e}")),
    };
    let not_converged = |iterations: usize| {
        Failure::Compute(format!(
            "{context}: refinement did not converge in {iterations} iterations"
        ))
    };
    let (mut out, method) = match (a.setup, a.method) {
        (SetupArg::EyeToHand, Method::Dornaika) => {
            let cal = calibrate(&poses, &cfg).map_err(failure)?;
            if !cal.converged {
                return Err(not_converged(cal.iterations));
            }
            (io::handeye_json(&cal), "dornaika")
        }
        (SetupArg::EyeInHand, Method::Dornaika) => {
            let cal = spotcal::handeye::axxb::calibrate(&poses, &cfg).map_err(failure)?;
            if !cal.converged {
                return Err(not_converged(cal.iterations));
            }
            (io::eye_in_hand_json(&cal), "park-martin")
        }
    };
    out["setup"] = json!(match a.setup {
        SetupArg::EyeToHand => "eye-to-hand",
        SetupArg::EyeInHand => "eye-in-hand",
    });
    out["method"] = json!(method);
    out["residual_frame"] = json!(frame_name);
    io::ensure_finite(&out, "output")?;
    io::write_json(&out, a.output.as_deref())?;
    Ok(())
}
