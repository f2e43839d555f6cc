//! `spotcal laser calibrate --intrinsics FILE --samples FILE`.

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use spotcal::commands::{LaserOptions, laser_calibrate};
use spotcal::io;
use spotcal::laser::OutlierRule;

use super::Failure;

/// Laser eye-to-hand-workspace calibration (Hu & Chang 2012).
#[derive(Subcommand)]
pub(crate) enum Command {
    /// All 13 parameters from hand poses and laser-spot pixels.
    Calibrate(CalibrateArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum OutliersArg {
    /// Robust loss, rejection beyond --threshold robust sigmas, least squares on the rest.
    Robust,
    /// Plain least squares on every sample.
    None,
    /// The paper's rule: keep the --keep samples with the smallest residuals, refit.
    KeepBest,
}

/// Calibrate the camera in the robot base, the plane in the camera and the beam in the
/// hand.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct CalibrateArgs {
    /// Camera intrinsics (spotcal JSON, OpenCV YAML/JSON, ROS camera_info).
    #[arg(long, value_name = "FILE")]
    intrinsics: PathBuf,
    /// `{"samples": [{"base_from_ee": {rotation, translation}, "pixel": [u, v]}, ...]}`
    /// (mm); samples sharing a rotation form one orientation.
    #[arg(long, value_name = "FILE")]
    samples: PathBuf,
    /// Outlier handling.
    #[arg(long, value_enum, default_value = "robust")]
    outliers: OutliersArg,
    /// Rejection threshold for --outliers robust, in robust standard deviations.
    #[arg(long, default_value_t = 4.0, value_name = "SIGMAS")]
    threshold: f64,
    /// Samples kept by --outliers keep-best.
    #[arg(long, value_name = "N")]
    keep: Option<usize>,
    /// Known pixel noise per coordinate for the standard deviations (default: estimated
    /// from the residuals).
    #[arg(long, value_name = "PX")]
    sigma: Option<f64>,
    /// Write the JSON here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub(crate) fn run(cmd: &Command) -> Result<(), Failure> {
    match cmd {
        Command::Calibrate(a) => run_calibrate(a),
    }
}

fn run_calibrate(a: &CalibrateArgs) -> Result<(), Failure> {
    let camera = io::read_intrinsics(&a.intrinsics)?;
    let samples = io::read_laser_samples(&a.samples)?;
    let rule = match a.outliers {
        OutliersArg::Robust => OutlierRule::Robust {
            threshold: a.threshold,
        },
        OutliersArg::None => OutlierRule::None,
        OutliersArg::KeepBest => OutlierRule::KeepBest {
            count: a
                .keep
                .ok_or_else(|| Failure::Input("--outliers keep-best needs --keep N".into()))?,
        },
    };
    let mut options = LaserOptions::default().outliers(rule);
    if let Some(s) = a.sigma {
        options = options.sigma_px(s);
    }
    let out = laser_calibrate(
        &camera,
        &samples,
        &options,
        &a.samples.display().to_string(),
    )?;
    io::write_json(&out, a.output.as_deref())?;
    Ok(())
}
