//! `spotcal camera calibrate` (contract: `../shared/cli-contract.md`; `--plot` is
//! spotcal's own).

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use spotcal::camera::{DistortionModel, ModelChoice};
use spotcal::commands::{CameraOptions, camera_calibrate};
use spotcal::io;
use spotcal::spots::Frame;

use super::Failure;

/// Camera calibration from images of a planar target of circles.
#[derive(Subcommand)]
pub(crate) enum Command {
    /// Intrinsics and distortion from several images of a target (circle grid or layout).
    Calibrate(CalibrateArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ModelArg {
    /// The model with the lowest leave-one-view-out error (a more complex one must gain
    /// 1 %).
    Auto,
    /// No distortion.
    Pinhole,
    /// k1.
    K1,
    /// k1, k2.
    K1k2,
    /// k1, k2, p1, p2, k3.
    Opencv5,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum FormatArg {
    /// spotcal JSON: a valid `--intrinsics` file, with the report.
    Spotcal,
    /// OpenCV FileStorage YAML.
    Opencv,
    /// ROS camera_info YAML.
    Ros,
}

#[derive(clap::Args)]
pub(crate) struct CalibrateArgs {
    /// Target file: `{"kind": "circle-grid", "rows", "cols", "pitch", "radius"}`
    /// (or `asymmetric-circle-grid`; dark by default), or an LED layout file (bright).
    #[arg(long, value_name = "FILE")]
    target: PathBuf,
    /// Images of the target (all of one size).
    #[arg(required = true, value_name = "IMAGE")]
    images: Vec<PathBuf>,
    /// Distortion model.
    #[arg(long, value_enum, default_value = "auto")]
    model: ModelArg,
    /// Write the calibration here (in `--format`); the spotcal report goes to stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Format of the written calibration (stdout without `-o`).
    #[arg(long, value_enum, default_value = "spotcal")]
    format: FormatArg,
    /// Fit the skew `camera_matrix[0][1]` too (else 0, as OpenCV and mrcal).
    #[arg(long)]
    skew: bool,
    /// Write a coverage and residual plot (SVG) here: every view's centres over the
    /// image with their residuals scaled up, outliers, and each view's RMS.
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

pub(crate) fn run(cmd: &Command) -> Result<(), Failure> {
    match cmd {
        Command::Calibrate(a) => run_calibrate(a),
    }
}

fn run_calibrate(a: &CalibrateArgs) -> Result<(), Failure> {
    let target = io::read_target(&a.target)?;
    let frames: Vec<Frame> = a
        .images
        .iter()
        .map(|p| io::read_frame(p))
        .collect::<Result<_, _>>()?;
    let names: Vec<String> = a.images.iter().map(|p| p.display().to_string()).collect();
    let named: Vec<(String, &Frame)> = names.iter().cloned().zip(&frames).collect();
    let model = match a.model {
        ModelArg::Auto => ModelChoice::Auto,
        ModelArg::Pinhole => ModelChoice::Fixed(DistortionModel::Pinhole),
        ModelArg::K1 => ModelChoice::Fixed(DistortionModel::K1),
        ModelArg::K1k2 => ModelChoice::Fixed(DistortionModel::K1K2),
        ModelArg::Opencv5 => ModelChoice::Fixed(DistortionModel::OpenCv5),
    };
    let (report, cal) = camera_calibrate(
        &target,
        &named,
        &CameraOptions::default().model(model).skew(a.skew),
    )?;
    // The plot first: a path it cannot be written to leaves no other output behind.
    if let Some(p) = &a.plot {
        let svg = io::camera_calibration_svg(&cal, &names)?;
        std::fs::write(p, svg)
            .map_err(|e| Failure::Input(format!("{}: cannot write: {e}", p.display())))?;
    }
    let text = match a.format {
        FormatArg::Spotcal => None,
        FormatArg::Opencv => Some(io::opencv_yaml(&cal.camera)),
        FormatArg::Ros => Some(io::ros_yaml(&cal.camera)),
    };
    match (&a.output, text) {
        (Some(p), None) => {
            io::write_json(&report, Some(p))?;
            io::write_json(&report, None)?;
        }
        (Some(p), Some(t)) => {
            std::fs::write(p, t)
                .map_err(|e| Failure::Input(format!("{}: cannot write: {e}", p.display())))?;
            io::write_json(&report, None)?;
        }
        (None, None) => io::write_json(&report, None)?,
        (None, Some(t)) => {
            use std::io::Write as _;
            std::io::stdout()
                .write_all(t.as_bytes())
                .map_err(|e| Failure::Input(format!("<stdout>: cannot write: {e}")))?;
        }
    }
    Ok(())
}
