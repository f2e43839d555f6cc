//! `spotcal pdtpm ik | dk | calibrate` (contract: `../shared/cli-contract.md`).

use std::path::{Path, PathBuf};

use clap::{Subcommand, ValueEnum};
use serde_json::json;
use spotcal::io;
use spotcal::kinematics::calibration::{CalibrationConfig, Method, calibrate};
use spotcal::kinematics::{
    AssemblyMode, Geometry, KinematicsError, PlanarPose, direct, inverse, limits,
};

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
fn describe(e: &KinematicsError) -> String {
    match e {
        KinematicsError::Singular { leg, sine } => format!(
            "legs[{leg}]: the rail is parallel to its fixed edge (|sin| = {sine:.2e}): \
             a leg singularity, no unique joint value"
        ),
        e => e.to_string(),
    }
}

fn input(context: &str, e: &KinematicsError) -> Failure {
    Failure::Input(format!("{context}: {}", describe(e)))
}

fn run_ik(a: &IkArgs) -> Result<(), Failure> {
    let g = io::read_geometry(&a.geometry)?;
    let [pa, pb, phi] = a.pose;
    // Finite is not enough: a = 1e308 overflows the joint values.
    limits::check_pose(pa, pb, phi).map_err(|e| input("--pose", &e))?;
    let pose = PlanarPose::new(pa, pb, phi).map_err(|e| Failure::Input(format!("--pose: {e}")))?;
    let j = inverse(&g, &pose).map_err(|e| input("--pose", &e))?;
    let m = spotcal::kinematics::singular::measures(&g, &pose)
        .map_err(|e| input(&a.geometry.display().to_string(), &e))?;
    let out = json!({
        "readings": j.readings,
        "q": j.q,
        "s": j.s,
        "singularity": {"legs": m.legs, "direct": m.direct},
    });
    io::write_json(&out, None)?;
    Ok(())
}

fn run_dk(a: &DkArgs) -> Result<(), Failure> {
    let g = io::read_geometry(&a.geometry)?;
    // Readings of 1e300 square to infinity in the orientation equation.
    limits::check_joint_readings(&g, &a.readings).map_err(|e| input("--readings", &e))?;
    let sols = direct(&g, &a.readings).map_err(|e| match e {
        // In range but numerically lost: a computation that failed, not bad input.
        KinematicsError::InaccurateSolution { .. } => {
            Failure::Compute(format!("--readings: {}", describe(&e)))
        }
        e => input("--readings", &e),
    })?;
    let list: Vec<_> = sols
        .iter()
        .map(|s| {
            let mode = match s.mode {
                AssemblyMode::Plus => "plus",
                AssemblyMode::Minus => "minus",
                AssemblyMode::Singular => "singular",
            };
            json!({"a": s.pose.a, "b": s.pose.b, "phi": s.pose.phi, "mode": mode})
        })
        .collect();
    io::write_json(&json!({ "solutions": list }), None)?;
    Ok(())
}

/// Name the first measurement whose pose is at a leg singularity of `g` (the library
/// names only the leg), or whose readings put a nut beyond [`limits::MAX_JOINT`].
fn check_poses(
    g: &Geometry,
    path: &Path,
    data: &[spotcal::kinematics::calibration::Measurement],
) -> Result<(), Failure> {
    for (k, m) in data.iter().enumerate() {
        if let Err(e) = limits::check_joint_readings(g, &m.readings) {
            return Err(input(&format!("{}: measurements[{k}]", path.display()), &e));
        }
        if let Err(e) = inverse(g, &m.pose) {
            return Err(input(
                &format!("{}: measurements[{k}].pose", path.display()),
                &e,
            ));
        }
    }
    Ok(())
}

fn run_calibrate(a: &CalibrateArgs) -> Result<(), Failure> {
    let nominal = io::read_geometry(&a.geometry)?;
    let data = io::read_measurements(&a.measurements)?;
    check_poses(&nominal, &a.measurements, &data)?;
    let mut cfg = CalibrationConfig::default().method(match a.method {
        MethodArg::Ik => Method::InverseKinematic,
        MethodArg::Implicit => Method::Implicit,
    });
    if let Some(s) = a.pose_std {
        if s.iter().any(|v| !(*v >= 0.0 && *v <= limits::MAX_LENGTH)) {
            return Err(Failure::Input(format!(
                "--pose-std: {s:?}: invalid calibration config: each pose noise must be \
                 from 0 to 1e5 (mm, mm, rad)"
            )));
        }
        cfg = cfg.pose_std(s);
    }
    if let Some(s) = a.reading_std {
        if !(s > 0.0 && s <= limits::MAX_READING) {
            return Err(Failure::Input(format!(
                "--reading-std: {s}: invalid calibration config: the reading noise must be \
                 > 0 and <= 1e15 steps"
            )));
        }
        cfg = cfg.reading_std(s);
    }
    let context = a.measurements.display().to_string();
    let cal = calibrate(&nominal, &data, &cfg).map_err(|e| match e {
        KinematicsError::Geometry(spotcal::geometry::GeometryError::DidNotConverge { .. }) => {
            Failure::Compute(format!("{context}: {e}"))
        }
        e => input(&context, &e),
    })?;
    if !cal.converged {
        return Err(Failure::Compute(format!(
            "{context}: the calibration did not converge in {} iterations \
             (rms {:.3e} steps)",
            cal.iterations, cal.rms_after.readings
        )));
    }
    let out = io::kinematic_calibration_json(&cal);
    io::ensure_finite(&out, "output")?;
    if let Some(p) = &a.output {
        io::write_json(&io::geometry_json(&cal.geometry), Some(p))?;
    }
    io::write_json(&out, None)?;
    Ok(())
}
