//! The `spotcal` command line (see `../shared/cli-contract.md`).
//!
//! Each subcommand is a thin layer: parse, call one library function, print.
//! Exit status: 0 success, 2 bad input, 1 a computation that failed; always one line on
//! stderr for an error, never a panic.

mod camera;
mod detect;
mod handeye;
mod homography;
mod laser;
mod pdtpm;
mod planar;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Single-camera planar metrology and camera-aided robot calibration.
#[derive(Parser)]
#[command(name = "spotcal", version, about, allow_negative_numbers = true)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Detect bright (or dark) spots with sub-pixel centres, contours and ellipses.
    Detect(detect::Args),
    /// Estimate the image <-> plane homography from point pairs.
    Homography(homography::Args),
    /// Camera calibration and pose measurement with an LED plate.
    #[command(subcommand)]
    Planar(planar::Command),
    /// Laser eye-to-hand-workspace calibration (Hu & Chang 2012).
    #[command(subcommand)]
    Laser(laser::Command),
    /// Robot-world-hand-eye calibration AX = YB (Dornaika & Horaud 1998).
    Handeye(handeye::Args),
    /// PDTPM inverse and direct kinematics and kinematic calibration.
    #[command(subcommand)]
    Pdtpm(pdtpm::Command),
    /// Camera calibration from a target of circles (intrinsics and distortion).
    #[command(subcommand)]
    Camera(camera::Command),
}

/// A failure, classified by exit status.
pub(crate) enum Failure {
    /// Bad input: exit 2.
    Input(String),
    /// A computation that failed: exit 1.
    Compute(String),
}

impl From<spotcal::commands::CommandError> for Failure {
    fn from(e: spotcal::commands::CommandError) -> Self {
        match e {
            spotcal::commands::CommandError::Compute { message } => Failure::Compute(message),
            e => Failure::Input(e.to_string()),
        }
    }
}

impl From<spotcal::io::IoError> for Failure {
    fn from(e: spotcal::io::IoError) -> Self {
        match e {
            spotcal::io::IoError::NonFiniteOutput { .. } | spotcal::io::IoError::Plot { .. } => {
                Failure::Compute(e.to_string())
            }
            _ => Failure::Input(e.to_string()),
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprint!("{e}");
                return ExitCode::from(2);
            }
            eprintln!("spotcal: {}", one_line(&e));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Detect(args) => detect::run(&args),
        Command::Homography(args) => homography::run(&args),
        Command::Planar(cmd) => planar::run(&cmd),
        Command::Laser(cmd) => laser::run(&cmd),
        Command::Handeye(args) => handeye::run(&args),
        Command::Pdtpm(cmd) => pdtpm::run(&cmd),
        Command::Camera(cmd) => camera::run(&cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("spotcal: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Compute(msg)) => {
            eprintln!("spotcal: {msg}");
            ExitCode::from(1)
        }
    }
}

/// A clap error as the contract's one line: the offending option first when clap names
/// one (`--noise: invalid value ...`), then clap's message up to its usage block, folded.
fn one_line(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    let text = e.to_string();
    let head = text.split("\n\n").next().unwrap_or("invalid arguments");
    let line = head.split_whitespace().collect::<Vec<_>>().join(" ");
    let line = line.trim_start_matches("error: ");
    match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(arg)) => {
            // `--pose <A,B,PHI>` -> `--pose`.
            let name = arg.split_whitespace().next().unwrap_or(arg);
            format!("{name}: {line}")
        }
        _ => line.to_owned(),
    }
}
