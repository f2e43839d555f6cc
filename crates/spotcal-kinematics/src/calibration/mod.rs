//! Kinematic calibration from measured poses and motor readings (Neumayr et al. 2011,
//! sec. 4.4, eqs. 23-26):
//!
//! - [`Method::InverseKinematic`]: residuals `m~ - m(T, k)` in motor steps (Zhuang, Yan &
//!   Masory 1998; eq. 24);
//! - [`Method::Implicit`]: residuals `f(m~, T, k) = (R v_i) x (P_i(m~) - t - R B_i)`, the
//!   signed distance in mm of the nut point from its rail (Wampler, Hollerbach & Arai
//!   1995; eqs. 25-26).
//!
//! Each measurement's three residuals are whitened with their covariance: reading
//! quantisation (`reading_std`, default one step / sqrt(12)) plus the pose measurement's
//! covariance propagated through the residual's pose Jacobian (they are correlated
//! across legs). The weights are computed at the starting geometry and once more at the
//! first solution.
//!
//! Of the 24 raw parameters only a subset is identifiable (18 for poses that vary phi: a
//! fixed point slides along its edge with the offset, a rail point along its rail
//! without effect). [`identify`] finds it from the rank of the column-scaled, whitened
//! identification Jacobian (SVD), picks the parameters greedily in a preferred order
//! (scale, offset, angles, points), names the lost directions, and reports the
//! observability indices of Sun & Hollerbach (1997): O1 = (prod sigma)^(1/n) / sqrt(m),
//! O3 = sigma_min, O4 = sigma_min^2 / sigma_max, with the condition number.

mod identifiability;
mod residuals;
mod selection;

pub use identifiability::{Identifiability, identify};
pub use selection::{Criterion, select_poses};

use nalgebra::{DMatrix, DVector, Matrix3};
use spotcal_geometry::PlanarPose;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem};

use crate::geometry::{Geometry, PARAM_COUNT};
use crate::{KinematicsError, Result};
use identifiability::design;
use residuals::{linearise, system, weights_at};

/// Fewer measurements than this cannot determine the 18 identifiable parameters of the
/// full model (3 residuals each).
pub const MIN_MEASUREMENTS: usize = 7;

/// Two measured poses closer than this in `a` and `b` (mm) and ...
pub const SAME_POSE_MM: f64 = 1e-6;
/// ... in `phi` (rad) are the same pose: far below any pose measurement's noise
/// (the planar pipeline's is ~2e-3 mm, 2e-5 rad), so a repeat adds no information.
pub const SAME_POSE_RAD: f64 = 1e-9;

/// The number of distinct poses in `data` (within [`SAME_POSE_MM`], [`SAME_POSE_RAD`]),
/// counted up to `cap`: a greedy clustering, `O(len * cap)`.
fn distinct_poses(data: &[Measurement], cap: usize) -> usize {
    let mut seen: Vec<PlanarPose> = Vec::with_capacity(cap);
    for m in data {
        let p = m.pose;
        let same = |q: &PlanarPose| {
            (p.a - q.a).abs() <= SAME_POSE_MM
                && (p.b - q.b).abs() <= SAME_POSE_MM
                && spotcal_geometry::planar_pose::wrap(p.phi - q.phi).abs() <= SAME_POSE_RAD
        };
        if !seen.iter().any(same) {
            seen.push(p);
            if seen.len() >= cap {
                break;
            }
        }
    }
    seen.len()
}

/// One calibration measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Measurement {
    /// Motor readings, steps.
    pub readings: [f64; 3],
    /// The measured pose (e.g. from `spotcal-planar`).
    pub pose: PlanarPose,
    /// The pose's covariance (a, b, phi); `None`: the config's `pose_std`.
    pub pose_covariance: Option<Matrix3<f64>>,
}

impl Measurement {
    /// A measurement without its own covariance.
    pub fn new(readings: [f64; 3], pose: PlanarPose) -> Self {
        Self {
            readings,
            pose,
            pose_covariance: None,
        }
    }
    /// With the pose's covariance.
    pub fn with_covariance(mut self, c: Matrix3<f64>) -> Self {
        self.pose_covariance = Some(c);
        self
    }
}

/// The residual model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Method {
    /// Inverse-kinematic residuals in motor steps (Zhuang et al. 1998).
    InverseKinematic,
    /// The implicit loop model in mm (Wampler et al. 1995).
    Implicit,
}

/// Options. Build by value: `CalibrationConfig::default().method(Method::Implicit)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Residual model. Default [`Method::InverseKinematic`].
    pub method: Method,
    /// Reading noise, steps. Default `1 / sqrt(12)` (quantisation to one motor step).
    pub reading_std: f64,
    /// Pose noise `(a, b, phi)` for measurements without a covariance. Default
    /// `(0.002 mm, 0.002 mm, 2e-5 rad)` (the planar pipeline's measured precision).
    pub pose_std: [f64; 3],
    /// Relative singular value below which a direction is unidentifiable. Default 1e-8.
    pub rank_tolerance: f64,
    /// Levenberg-Marquardt iterations. Default 100.
    pub max_iterations: usize,
    /// Whiten the residuals with their covariance (default true). Unweighted, the IK
    /// residuals are in steps and the implicit ones in mm, and the covariance is scaled
    /// by the estimated variance factor.
    pub weighted: bool,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            method: Method::InverseKinematic,
            reading_std: 1.0 / 12f64.sqrt(),
            pose_std: [0.002, 0.002, 2e-5],
            rank_tolerance: 1e-8,
            max_iterations: 100,
            weighted: true,
        }
    }
}

impl CalibrationConfig {
    /// Set the residual model.
    pub fn method(mut self, m: Method) -> Self {
        self.method = m;
        self
    }
    /// Set the reading noise (steps).
    pub fn reading_std(mut self, s: f64) -> Self {
        self.reading_std = s;
        self
    }
    /// Set the default pose noise.
    pub fn pose_std(mut self, s: [f64; 3]) -> Self {
        self.pose_std = s;
        self
    }
    /// Weight by the residual covariance (true) or not.
    pub fn weighted(mut self, w: bool) -> Self {
        self.weighted = w;
        self
    }
    /// Set the rank tolerance.
    pub fn rank_tolerance(mut self, t: f64) -> Self {
        self.rank_tolerance = t;
        self
    }

    fn validate(&self) -> Result<()> {
        let ok = self.reading_std > 0.0
            && self.reading_std.is_finite()
            && self.pose_std.iter().all(|s| *s >= 0.0 && s.is_finite())
            && self.rank_tolerance > 0.0
            && self.rank_tolerance < 1.0
            && self.max_iterations > 0;
        if ok {
            Ok(())
        } else {
            Err(KinematicsError::InvalidParameter {
                name: "calibration config",
                reason:
                    "reading_std > 0, pose_std >= 0, 0 < rank_tolerance < 1, max_iterations >= 1"
                        .into(),
            })
        }
    }
}

pub(super) fn check_data(data: &[Measurement]) -> Result<()> {
    for (k, m) in data.iter().enumerate() {
        let ok = m.readings.iter().all(|v| v.is_finite())
            && m.pose_covariance
                .is_none_or(|c| c.iter().all(|v| v.is_finite()));
        if !ok {
            return Err(KinematicsError::NonFinite {
                what: "measurement",
                index: k,
            });
        }
    }
    Ok(())
}

/// RMS residuals of a geometry on the measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Rms {
    /// Inverse-kinematic residuals `m~ - m(T)`, steps.
    pub readings: f64,
    /// Implicit residuals (nut point to rail), mm.
    pub implicit_mm: f64,
}

/// RMS residuals of `geometry` on `data` (both measures).
///
/// # Errors
/// [`KinematicsError::Singular`] for a pose at a leg singularity.
pub fn rms(geometry: &Geometry, data: &[Measurement]) -> Result<Rms> {
    let mut s = [0.0; 2];
    for m in data {
        let a = linearise(geometry, m, Method::InverseKinematic)?;
        let b = linearise(geometry, m, Method::Implicit)?;
        s[0] += a.r.iter().map(|v| v * v).sum::<f64>();
        s[1] += b.r.iter().map(|v| v * v).sum::<f64>();
    }
    let n = (3 * data.len()).max(1) as f64;
    Ok(Rms {
        readings: (s[0] / n).sqrt(),
        implicit_mm: (s[1] / n).sqrt(),
    })
}

/// The result of a kinematic calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct KinematicCalibration {
    /// The calibrated geometry (unidentified parameters keep their nominal values).
    pub geometry: Geometry,
    /// The residual model used.
    pub method: Method,
    /// The identifiable set and observability at the start.
    pub identifiability: Identifiability,
    /// Standard deviations of the identified parameters (same order as
    /// `identifiability.selected`), from the whitened `(J^T J)^-1`.
    pub std: Vec<f64>,
    /// Residuals before (nominal) and after.
    pub rms_before: Rms,
    /// Residuals after calibration.
    pub rms_after: Rms,
    /// Whitened RMS residual after calibration (1 when the noise model is right).
    pub normalised_rms: f64,
    /// Levenberg-Marquardt iterations (last pass).
    pub iterations: usize,
    /// Whether the last pass converged.
    pub converged: bool,
}

struct SubProblem<'a> {
    base: [f64; PARAM_COUNT],
    selected: &'a [usize],
    data: &'a [Measurement],
    weights: &'a [Matrix3<f64>],
    method: Method,
}

impl SubProblem<'_> {
    fn geometry(&self, x: &DVector<f64>) -> Result<Geometry> {
        let mut p = self.base;
        for (k, &i) in self.selected.iter().enumerate() {
            p[i] = x[k];
        }
        Geometry::from_params(&p)
    }
}

impl Problem for SubProblem<'_> {
    type Error = KinematicsError;
    fn residual_count(&self) -> usize {
        3 * self.data.len()
    }
    fn parameter_count(&self) -> usize {
        self.selected.len()
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let g = self.geometry(x)?;
        let (r, _) = system(&g, self.data, self.weights, self.method)?;
        out.copy_from(&r);
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        let g = self.geometry(x)?;
        let (_, j) = system(&g, self.data, self.weights, self.method)?;
        for (k, &i) in self.selected.iter().enumerate() {
            // Residuals are measured minus model: the solver wants d r / d x.
            out.set_column(k, &j.column(i));
        }
        Ok(())
    }
}

/// Calibrate `nominal` from measurements: identify the parameter set, then
/// Levenberg-Marquardt on the whitened residuals of `config.method` (two passes, the
/// weights recomputed at the first solution).
///
/// # Errors
/// [`KinematicsError::NotEnoughPoints`] when `3 N` does not exceed the identified
/// parameter count; [`KinematicsError::TooFewDistinctPoses`] when the measurements hold
/// fewer than [`MIN_MEASUREMENTS`] distinct poses, or too few for the identified set
/// (40 copies of one pose identify 3 parameters of the 24 exactly, with zero residual:
/// a "calibration" that fits anything); [`KinematicsError::Degenerate`] when fewer than
/// 18 parameters are identifiable is *not* an error (the reduced set is calibrated and
/// reported), but a rank of 0 is; plus the errors of [`identify`].
///
/// # Example
///
/// The [crate-level quick start](crate) calibrates a perturbed robot from poses measured at known readings.
pub fn calibrate(
    nominal: &Geometry,
    data: &[Measurement],
    config: &CalibrationConfig,
) -> Result<KinematicCalibration> {
    if data.len() < MIN_MEASUREMENTS {
        return Err(KinematicsError::NotEnoughPoints {
            needed: MIN_MEASUREMENTS,
            got: data.len(),
        });
    }
    // Repeats add rows to the Jacobian but not rank: the rank test below sees 3 per
    // distinct pose and would calibrate that many parameters with no redundancy. Count
    // the distinct poses (enough of them: 9 exceed every identified set of the 24).
    let cap = MIN_MEASUREMENTS.max(PARAM_COUNT / 3 + 1);
    let distinct = distinct_poses(data, cap);
    if distinct < MIN_MEASUREMENTS {
        return Err(KinematicsError::TooFewDistinctPoses {
            measurements: data.len(),
            distinct,
            needed: MIN_MEASUREMENTS,
        });
    }
    let start = design(nominal, data, config)?;
    let ident = start.identifiability;
    let n = ident.selected.len();
    if n == 0 {
        return Err(KinematicsError::Degenerate {
            reason: "no parameter is identifiable from these measurements".into(),
        });
    }
    if 3 * data.len() <= n {
        return Err(KinematicsError::NotEnoughPoints {
            needed: n / 3 + 1,
            got: data.len(),
        });
    }
    if 3 * distinct <= n {
        return Err(KinematicsError::TooFewDistinctPoses {
            measurements: data.len(),
            distinct,
            needed: n / 3 + 1,
        });
    }
    let rms_before = rms(nominal, data)?;
    let mut g = *nominal;
    let mut last = None;
    let mut weights = start.weights;
    for pass in 0..2 {
        if pass > 0 {
            weights = weights_at(&g, data, config)?;
        }
        let base = g.params();
        let problem = SubProblem {
            base,
            selected: &ident.selected,
            data,
            weights: &weights,
            method: config.method,
        };
        let x0 = DVector::from_iterator(n, ident.selected.iter().map(|&i| base[i]));
        let report = LevenbergMarquardt::default()
            .max_iterations(config.max_iterations)
            .solve(&problem, x0)?;
        g = problem.geometry(&report.params)?;
        // Invert J^T J with its columns scaled to a unit diagonal: the raw parameters
        // mix mm, rad and mm/step, so the unscaled matrix spans ~14 decades.
        let inv = scaled_inverse(&report.jtj)?;
        let cov = if config.weighted {
            inv
        } else {
            inv * report.variance_factor()?
        };
        let std: Vec<f64> = (0..n).map(|k| cov[(k, k)].max(0.0).sqrt()).collect();
        let dof = (3 * data.len() - n) as f64;
        let normalised = (report.residuals.norm_squared() / dof).sqrt();
        last = Some((
            std,
            report.iterations,
            report.termination.converged(),
            normalised,
        ));
    }
    let Some((std, iterations, converged, normalised_rms)) = last else {
        return Err(KinematicsError::Degenerate {
            reason: "no pass ran".into(),
        });
    };
    Ok(KinematicCalibration {
        geometry: g,
        method: config.method,
        identifiability: ident,
        std,
        rms_before,
        rms_after: rms(&g, data)?,
        normalised_rms,
        iterations,
        converged,
    })
}

/// `(J^T J)^-1` through the unit-diagonal scaling `D^-1 (D^-1 A D^-1)^-1 D^-1`.
fn scaled_inverse(a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let d: Vec<f64> = (0..n).map(|i| a[(i, i)].max(0.0).sqrt()).collect();
    if d.iter().any(|v| !(*v > 0.0)) {
        return Err(KinematicsError::Degenerate {
            reason: "a selected parameter has no effect".into(),
        });
    }
    let s = DMatrix::from_fn(n, n, |i, j| a[(i, j)] / (d[i] * d[j]));
    let inv = s.try_inverse().ok_or_else(|| KinematicsError::Degenerate {
        reason: "the identified parameters are not independent".into(),
    })?;
    Ok(DMatrix::from_fn(n, n, |i, j| inv[(i, j)] / (d[i] * d[j])))
}
