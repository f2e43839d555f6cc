//! `spotcal pdtpm ik | dk | calibrate` (contract: `../shared/cli-contract.md`).

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use spotcal::commands::{PdtpmOptions, pdtpm_calibrate, pdtpm_dk, pdtpm_ik};
use spotcal::io;
use spotcal::kinematics::calibration::Method;

use super::Failure;

/// Kinematics and kinematic calibration of the PDTPM (three PRP legs).
#[derive(Subcommand)]
pub(crate) enum Command {
    /// Inverse kinematics: motor readings, nut and trolley positions of a pose.
    Ik(IkArgs),
    /// Direct kinematics: every pose (assembly mode) of the motor readings.
    Dk(DkArgs),
    /// Kinematic calibration of the geometry from measured poses and readings.
    Calibrate(CalibrateArgs),
}

/// Exactly three comma-separated finite numbers; may start with a minus sign.
fn parse3(s: &str) -> Result<[f64; 3], String> {
    match io::parse_numbers(s)?[..] {
        [a, b, c] => Ok([a, b, c]),
        _ => Err(format!("expected three comma-separated numbers, got {s:?}")),
    }
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct IkArgs {
    /// PDTPM geometry file.
    #[arg(long, value_name = "FILE")]
    geometry: PathBuf,
    /// EE pose in FF: A,B,PHI (mm, mm, rad; |A|, |B| <= 1e5, |PHI| <= 1e3).
    #[arg(long, value_parser = parse3, allow_hyphen_values = true, value_name = "A,B,PHI")]
    pose: [f64; 3],
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct DkArgs {
    /// PDTPM geometry file.
    #[arg(long, value_name = "FILE")]
    geometry: PathBuf,
    /// Motor readings: M1,M2,M3 (steps; each nut position `scale * M + offset` within
    /// 1e6 mm).
    #[arg(long, value_parser = parse3, allow_hyphen_values = true, value_name = "M1,M2,M3")]
    readings: [f64; 3],
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum MethodArg {
    /// Inverse-kinematic residuals in motor steps (Zhuang et al. 1998).
    Ik,
    /// The implicit loop model in mm (Wampler et al. 1995).
    Implicit,
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct CalibrateArgs {
    /// Nominal geometry file (the starting point; unidentifiable parameters keep it).
    #[arg(long, value_name = "NOMINAL")]
    geometry: PathBuf,
    /// `{"measurements": [{"readings": [m1, m2, m3], "pose": [a, b, phi]}, ...]}`, each
    /// optionally with `pose_covariance` [[3x3]] or `pose_std` [3].
    #[arg(long, value_name = "FILE")]
    measurements: PathBuf,
    /// Write the calibrated geometry (geometry-file format) here.
    #[arg(short, long, value_name = "CALIBRATED")]
    output: Option<PathBuf>,
    /// Residual model.
    #[arg(long, value_enum, default_value = "ik")]
    method: MethodArg,
    /// Pose noise A,B,PHI (mm, mm, rad) for measurements without their own
    /// (default 0.002,0.002,2e-5; each from 0 to 1e5).
    #[arg(long, value_parser = parse3, allow_hyphen_values = true, value_name = "A,B,PHI")]
    pose_std: Option<[f64; 3]>,
    /// Reading noise, steps (default 1/sqrt(12): quantisation; > 0 and <= 1e15).
    #[arg(long, value_name = "STEPS")]
    reading_std: Option<f64>,
}

pub(crate) fn run(cmd: &Command) -> Result<(), Failure> {
    match cmd {
        Command::Ik(a) => run_ik(a),
        Command::Dk(a) => run_dk(a),
        Command::Calibrate(a) => run_calibrate(a),
    }
}

/// A leg singularity as the file's leg index (`legs[i]`); the rest as is.
fn run_ik(a: &IkArgs) -> Result<(), Failure> {
    let g = io::read_geometry(&a.geometry)?;
    let out = pdtpm_ik(&g, a.pose, &a.geometry.display().to_string())?;
    io::write_json(&out, None)?;
    Ok(())
}

fn run_dk(a: &DkArgs) -> Result<(), Failure> {
    let g = io::read_geometry(&a.geometry)?;
    io::write_json(&pdtpm_dk(&g, a.readings)?, None)?;
    Ok(())
}

fn run_calibrate(a: &CalibrateArgs) -> Result<(), Failure> {
    let nominal = io::read_geometry(&a.geometry)?;
    let data = io::read_measurements(&a.measurements)?;
    let mut options = PdtpmOptions::default().method(match a.method {
        MethodArg::Ik => Method::InverseKinematic,
        MethodArg::Implicit => Method::Implicit,
    });
    if let Some(s) = a.pose_std {
        options = options.pose_std(s);
    }
    if let Some(s) = a.reading_std {
        options = options.reading_std(s);
    }
    let (out, geometry) = pdtpm_calibrate(
        &nominal,
        &data,
        &options,
        &a.measurements.display().to_string(),
    )?;
    if let Some(p) = &a.output {
        io::write_json(&geometry, Some(p))?;
    }
    io::write_json(&out, None)?;
    Ok(())
}
