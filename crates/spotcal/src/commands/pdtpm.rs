//! `spotcal pdtpm ik | dk | calibrate`.

use serde_json::{Value, json};
use spotcal_kinematics::calibration::{CalibrationConfig, Measurement, Method, calibrate};
use spotcal_kinematics::{
    AssemblyMode, Geometry, KinematicsError, PlanarPose, direct, inverse, limits,
};

use super::CommandError;
use crate::io;

fn describe(e: &KinematicsError) -> String {
    match e {
        KinematicsError::Singular { leg, sine } => format!(
            "legs[{leg}]: the rail is parallel to its fixed edge (|sin| = {sine:.2e}): \
             a leg singularity, no unique joint value"
        ),
        e => e.to_string(),
    }
}

fn input(context: &str, e: &KinematicsError) -> CommandError {
    CommandError::input(format!("{context}: {}", describe(e)))
}

/// `spotcal pdtpm ik`: the joint readings at a pose `[a, b, phi]`. `context` names the
/// geometry in errors.
///
/// # Errors
/// [`CommandError`] with the command's messages (`--pose: ...` for the pose).
pub fn pdtpm_ik(g: &Geometry, pose: [f64; 3], context: &str) -> Result<Value, CommandError> {
    let [pa, pb, phi] = pose;
    // Finite is not enough: a = 1e308 overflows the joint values.
    limits::check_pose(pa, pb, phi).map_err(|e| input("--pose", &e))?;
    let pose =
        PlanarPose::new(pa, pb, phi).map_err(|e| CommandError::input(format!("--pose: {e}")))?;
    let j = inverse(g, &pose).map_err(|e| input("--pose", &e))?;
    let m = spotcal_kinematics::singular::measures(g, &pose).map_err(|e| input(context, &e))?;
    Ok(json!({
        "readings": j.readings,
        "q": j.q,
        "s": j.s,
        "singularity": {"legs": m.legs, "direct": m.direct},
    }))
}

/// `spotcal pdtpm dk`: every pose at the joint readings.
///
/// # Errors
/// [`CommandError`] with the command's messages (`--readings: ...`).
pub fn pdtpm_dk(g: &Geometry, readings: [f64; 3]) -> Result<Value, CommandError> {
    // Readings of 1e300 square to infinity in the orientation equation.
    limits::check_joint_readings(g, &readings).map_err(|e| input("--readings", &e))?;
    let sols = direct(g, &readings).map_err(|e| match e {
        // In range but numerically lost: a computation that failed, not bad input.
        KinematicsError::InaccurateSolution { .. } => {
            CommandError::compute(format!("--readings: {}", describe(&e)))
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
    Ok(json!({ "solutions": list }))
}

/// Options of [`pdtpm_calibrate`]; defaults as `spotcal pdtpm calibrate`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PdtpmOptions {
    /// The residuals (default inverse-kinematic).
    pub method: Method,
    /// The poses' noise (mm, mm, rad), for the implicit method.
    pub pose_std: Option<[f64; 3]>,
    /// The readings' noise, steps.
    pub reading_std: Option<f64>,
}

impl Default for PdtpmOptions {
    fn default() -> Self {
        Self {
            method: Method::InverseKinematic,
            pose_std: None,
            reading_std: None,
        }
    }
}

impl PdtpmOptions {
    /// Set the method.
    pub fn method(mut self, m: Method) -> Self {
        self.method = m;
        self
    }
    /// Set the poses' noise.
    pub fn pose_std(mut self, s: [f64; 3]) -> Self {
        self.pose_std = Some(s);
        self
    }
    /// Set the readings' noise.
    pub fn reading_std(mut self, s: f64) -> Self {
        self.reading_std = Some(s);
        self
    }
}

/// Name the first measurement whose pose is at a leg singularity of `g` (the library
/// names only the leg), or whose readings put a nut beyond [`limits::MAX_JOINT`].
fn check_poses(g: &Geometry, context: &str, data: &[Measurement]) -> Result<(), CommandError> {
    for (k, m) in data.iter().enumerate() {
        if let Err(e) = limits::check_joint_readings(g, &m.readings) {
            return Err(input(&format!("{context}: measurements[{k}]"), &e));
        }
        if let Err(e) = inverse(g, &m.pose) {
            return Err(input(&format!("{context}: measurements[{k}].pose"), &e));
        }
    }
    Ok(())
}

/// `spotcal pdtpm calibrate`: the report and the calibrated geometry file. `context` names
/// the measurements in errors.
///
/// # Errors
/// [`CommandError`] with the command's messages.
pub fn pdtpm_calibrate(
    nominal: &Geometry,
    data: &[Measurement],
    options: &PdtpmOptions,
    context: &str,
) -> Result<(Value, Value), CommandError> {
    check_poses(nominal, context, data)?;
    let mut cfg = CalibrationConfig::default().method(options.method);
    if let Some(s) = options.pose_std {
        if s.iter().any(|v| !(*v >= 0.0 && *v <= limits::MAX_LENGTH)) {
            return Err(CommandError::input(format!(
                "--pose-std: {s:?}: invalid calibration config: each pose noise must be \
                 from 0 to 1e5 (mm, mm, rad)"
            )));
        }
        cfg = cfg.pose_std(s);
    }
    if let Some(s) = options.reading_std {
        if !(s > 0.0 && s <= limits::MAX_READING) {
            return Err(CommandError::input(format!(
                "--reading-std: {s}: invalid calibration config: the reading noise must be \
                 > 0 and <= 1e15 steps"
            )));
        }
        cfg = cfg.reading_std(s);
    }
    let cal = calibrate(nominal, data, &cfg).map_err(|e| match e {
        KinematicsError::Geometry(spotcal_geometry::GeometryError::DidNotConverge { .. }) => {
            CommandError::compute(format!("{context}: {e}"))
        }
        e => input(context, &e),
    })?;
    if !cal.converged {
        return Err(CommandError::compute(format!(
            "{context}: the calibration did not converge in {} iterations \
             (rms {:.3e} steps)",
            cal.iterations, cal.rms_after.readings
        )));
    }
    let out = io::kinematic_calibration_json(&cal);
    io::ensure_finite(&out, "output")?;
    Ok((out, io::geometry_json(&cal.geometry)))
}
