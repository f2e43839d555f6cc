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

use nalgebra::{DMatrix, DVector, Matrix3, Vector2};
use spotcal_geometry::PlanarPose;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem};

use crate::geometry::{Geometry, PARAM_COUNT, PARAMS_PER_LEG, cross};
use crate::ik::{self, perp, rot};
use crate::{KinematicsError, Result};

/// Fewer measurements than this cannot determine the 18 identifiable parameters of the
/// full model (3 residuals each).
pub const MIN_MEASUREMENTS: usize = 7;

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

/// Residuals of one measurement (3), their Jacobians with respect to the 24 raw
/// parameters (only the leg's own 8 columns are non-zero) and to the pose.
struct Linearised {
    r: [f64; 3],
    /// Per leg: d r_i / d (its 8 parameters).
    dp: [[f64; PARAMS_PER_LEG]; 3],
    /// d r / d (a, b, phi).
    dpose: Matrix3<f64>,
    /// d r_i / d m~_i.
    dm: [f64; 3],
}

fn linearise(g: &Geometry, m: &Measurement, method: Method) -> Result<Linearised> {
    let r_phi = rot(m.pose.phi);
    let t = Vector2::new(m.pose.a, m.pose.b);
    let mut out = Linearised {
        r: [0.0; 3],
        dp: [[0.0; PARAMS_PER_LEG]; 3],
        dpose: Matrix3::zeros(),
        dm: [0.0; 3],
    };
    for (i, l) in g.legs.iter().enumerate() {
        let u = l.fixed.direction;
        let ju = perp(&u);
        let rv = r_phi * l.rail.direction;
        let jrv = perp(&rv);
        let rb = r_phi * l.rail.point.coords;
        let rmat = r_phi.matrix();
        match method {
            Method::InverseKinematic => {
                let d = cross(&u, &rv);
                if !(d.abs() > ik::SINGULAR_SINE) {
                    return Err(KinematicsError::Singular {
                        leg: i,
                        sine: d.abs(),
                    });
                }
                let w = t + rb - l.fixed.point.coords;
                let q = cross(&w, &rv) / d;
                let k = l.scale;
                let model = (q - l.offset) / k;
                out.r[i] = m.readings[i] - model;
                // dq/dw = (rv.y, -rv.x) / d.
                let gw = Vector2::new(rv.y, -rv.x) / d;
                let dq_dtheta = -q * cross(&ju, &rv) / d;
                let gb = rmat.transpose() * gw;
                let dq_dpsi = (cross(&w, &jrv) - q * cross(&u, &jrv)) / d;
                let dq = [-gw.x, -gw.y, dq_dtheta, gb.x, gb.y, dq_dpsi];
                for (c, v) in dq.iter().enumerate() {
                    out.dp[i][c] = -v / k;
                }
                out.dp[i][6] = (q - l.offset) / (k * k);
                out.dp[i][7] = 1.0 / k;
                let dq_dphi =
                    (cross(&perp(&rb), &rv) + cross(&w, &jrv)) / d - q * cross(&u, &jrv) / d;
                out.dpose[(i, 0)] = -gw.x / k;
                out.dpose[(i, 1)] = -gw.y / k;
                out.dpose[(i, 2)] = -dq_dphi / k;
                out.dm[i] = 1.0;
            }
            Method::Implicit => {
                let qm = l.scale * m.readings[i] + l.offset;
                let p = l.fixed.point.coords + u * qm;
                let z = p - t - rb;
                out.r[i] = cross(&rv, &z);
                // d(rv x z)/dz = (-rv.y, rv.x).
                let gz = Vector2::new(-rv.y, rv.x);
                let gb = -(rmat.transpose() * gz);
                out.dp[i] = [
                    gz.x,
                    gz.y,
                    gz.dot(&(ju * qm)),
                    gb.x,
                    gb.y,
                    cross(&jrv, &z),
                    gz.dot(&u) * m.readings[i],
                    gz.dot(&u),
                ];
                out.dpose[(i, 0)] = -gz.x;
                out.dpose[(i, 1)] = -gz.y;
                out.dpose[(i, 2)] = cross(&jrv, &z) - cross(&rv, &perp(&rb));
                out.dm[i] = gz.dot(&u) * l.scale;
            }
        }
    }
    Ok(out)
}

/// Whitening matrix `L^-1` (`L L^T` the residual covariance) of one measurement.
fn whitening(lin: &Linearised, m: &Measurement, cfg: &CalibrationConfig) -> Result<Matrix3<f64>> {
    let cp = m.pose_covariance.unwrap_or_else(|| {
        Matrix3::from_diagonal(&nalgebra::Vector3::new(
            cfg.pose_std[0].powi(2),
            cfg.pose_std[1].powi(2),
            cfg.pose_std[2].powi(2),
        ))
    });
    let mut c = lin.dpose * cp * lin.dpose.transpose();
    for i in 0..3 {
        c[(i, i)] += (lin.dm[i] * cfg.reading_std).powi(2);
    }
    let l = c.cholesky().ok_or_else(|| KinematicsError::Degenerate {
        reason: "a measurement's residual covariance is not positive definite".into(),
    })?;
    l.l()
        .try_inverse()
        .ok_or_else(|| KinematicsError::Degenerate {
            reason: "a measurement's residual covariance is singular".into(),
        })
}

/// The whitened residual vector (3N) and Jacobian (3N x 24) at `g`.
fn system(
    g: &Geometry,
    data: &[Measurement],
    weights: &[Matrix3<f64>],
    method: Method,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let n = data.len();
    let mut r = DVector::zeros(3 * n);
    let mut j = DMatrix::zeros(3 * n, PARAM_COUNT);
    for (k, m) in data.iter().enumerate() {
        let lin = linearise(g, m, method)?;
        let w = &weights[k];
        let rv = w * nalgebra::Vector3::from(lin.r);
        for i in 0..3 {
            r[3 * k + i] = rv[i];
        }
        for leg in 0..3 {
            for c in 0..PARAMS_PER_LEG {
                let col = leg * PARAMS_PER_LEG + c;
                for i in 0..3 {
                    j[(3 * k + i, col)] += w[(i, leg)] * lin.dp[leg][c];
                }
            }
        }
    }
    Ok((r, j))
}

fn weights_at(
    g: &Geometry,
    data: &[Measurement],
    cfg: &CalibrationConfig,
) -> Result<Vec<Matrix3<f64>>> {
    if !cfg.weighted {
        return Ok(vec![Matrix3::identity(); data.len()]);
    }
    data.iter()
        .map(|m| {
            let lin = linearise(g, m, cfg.method)?;
            whitening(&lin, m, cfg)
        })
        .collect()
}

/// Which raw parameters are identifiable, and how well.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Identifiability {
    /// Rank of the identification Jacobian.
    pub rank: usize,
    /// Indices of the identified parameters (into [`Geometry::params`]), ascending.
    pub selected: Vec<usize>,
    /// Their names.
    pub names: Vec<String>,
    /// Singular values of the column-scaled Jacobian of the selected parameters,
    /// descending.
    pub singular_values: Vec<f64>,
    /// `sigma_max / sigma_min` of the selected parameters.
    pub condition: f64,
    /// O1 = (prod sigma)^(1/n) / sqrt(m).
    pub o1: f64,
    /// O3 = sigma_min.
    pub o3: f64,
    /// O4 = sigma_min^2 / sigma_max (noise amplification index).
    pub o4: f64,
    /// The unidentifiable directions of the 24 raw parameters, each as the parameters
    /// with the largest components (e.g. `leg1.fixed.x 0.71 leg1.offset -0.71`).
    pub lost: Vec<String>,
}

/// Preferred order of selection within a leg: scale, offset, angles, points.
const PREFERENCE: [usize; PARAMS_PER_LEG] = [6, 7, 2, 5, 0, 1, 3, 4];

fn scaled_columns(j: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let mut s = j.clone();
    let mut norms = vec![0.0; j.ncols()];
    for (c, mut col) in s.column_iter_mut().enumerate() {
        let n = col.norm();
        norms[c] = n;
        if n > 0.0 {
            col /= n;
        }
    }
    (s, norms)
}

fn analyse(j: &DMatrix<f64>, tol: f64) -> Result<Identifiability> {
    let names = Geometry::param_names();
    let (s, norms) = scaled_columns(j);
    let svd = spotcal_geometry::linalg::svd(&s, false)?;
    let sv = &svd.singular_values;
    let smax = sv.max();
    let rank = sv.iter().filter(|v| **v > tol * smax).count();
    // Lost directions: right singular vectors of (near-)zero singular values. V^T is
    // square, so with fewer rows than parameters its last rows (singular value zero,
    // not stored) are lost directions too.
    let mut lost = Vec::new();
    for k in 0..svd.v_t.nrows() {
        if sv.get(k).is_some_and(|v| *v > tol * smax) {
            continue;
        }
        let row = svd.v_t.row(k);
        let mut comps: Vec<(usize, f64)> = row
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, c)| c.abs() > 0.1)
            .collect();
        comps.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let text: Vec<String> = comps
            .iter()
            .take(6)
            .map(|(i, c)| format!("{} {c:.2}", names[*i]))
            .collect();
        lost.push(text.join(" "));
    }
    // Greedy selection in the preferred order by Gram-Schmidt on the scaled columns.
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut selected = Vec::new();
    for &p in &PREFERENCE {
        for leg in 0..3 {
            let c = leg * PARAMS_PER_LEG + p;
            if !(norms[c] > 0.0) {
                continue;
            }
            let mut v: DVector<f64> = s.column(c).into_owned();
            for b in &basis {
                let d = b.dot(&v);
                v -= b * d;
            }
            let n = v.norm();
            if n > tol.sqrt() && selected.len() < rank {
                basis.push(v / n);
                selected.push(c);
            }
        }
    }
    selected.sort_unstable();
    let sub = DMatrix::from_fn(s.nrows(), selected.len(), |r, c| s[(r, selected[c])]);
    // Non-increasing.
    let ssv: Vec<f64> = if selected.is_empty() {
        Vec::new()
    } else {
        spotcal_geometry::linalg::singular_values(&sub)?
            .iter()
            .copied()
            .collect()
    };
    let n = ssv.len().max(1) as f64;
    let (hi, lo) = (
        ssv.first().copied().unwrap_or(0.0),
        ssv.last().copied().unwrap_or(0.0),
    );
    let o1 = (ssv
        .iter()
        .map(|v| v.max(f64::MIN_POSITIVE).ln())
        .sum::<f64>()
        / n)
        .exp()
        / (s.nrows() as f64).sqrt();
    Ok(Identifiability {
        rank,
        names: selected.iter().map(|&i| names[i].clone()).collect(),
        selected,
        condition: hi / lo,
        o1,
        o3: lo,
        o4: lo * lo / hi,
        singular_values: ssv,
        lost,
    })
}

fn check_data(data: &[Measurement]) -> Result<()> {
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

/// The identifiable parameter set of a design (poses and readings) at `geometry`.
///
/// # Errors
/// [`KinematicsError::NonFinite`], [`KinematicsError::Singular`] for a pose at a leg
/// singularity, [`KinematicsError::InvalidParameter`] for bad options.
pub fn identify(
    geometry: &Geometry,
    data: &[Measurement],
    config: &CalibrationConfig,
) -> Result<Identifiability> {
    Ok(design(geometry, data, config)?.identifiability)
}

/// A design at a geometry: its weights, whitened Jacobian and identifiability (shared by
/// [`identify`], [`calibrate`]'s first pass and [`select_poses`]).
struct DesignAnalysis {
    identifiability: Identifiability,
    weights: Vec<Matrix3<f64>>,
    jacobian: DMatrix<f64>,
}

fn design(
    geometry: &Geometry,
    data: &[Measurement],
    config: &CalibrationConfig,
) -> Result<DesignAnalysis> {
    config.validate()?;
    check_data(data)?;
    let weights = weights_at(geometry, data, config)?;
    let (_, jacobian) = system(geometry, data, &weights, config.method)?;
    Ok(DesignAnalysis {
        identifiability: analyse(&jacobian, config.rank_tolerance)?,
        weights,
        jacobian,
    })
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
/// parameter count; [`KinematicsError::Degenerate`] when fewer than 18 parameters are
/// identifiable is *not* an error (the reduced set is calibrated and reported), but a rank
/// of 0 is; plus the errors of [`identify`].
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

/// How [`select_poses`] scores a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Criterion {
    /// Maximise `log det(J^T J)` (D-optimal; O1).
    D,
    /// Maximise the smallest eigenvalue of `J^T J` (E-optimal; O3).
    E,
}

/// Pick `count` of the candidate poses, greedily, to maximise an observability index of
/// the identifiable parameters (at `geometry`, with readings from its IK and the
/// config's noise model).
///
/// # Errors
/// [`KinematicsError::InvalidParameter`] if `count` exceeds the candidates;
/// [`KinematicsError::Singular`] if a candidate is at a leg singularity.
pub fn select_poses(
    geometry: &Geometry,
    candidates: &[PlanarPose],
    count: usize,
    criterion: Criterion,
    config: &CalibrationConfig,
) -> Result<Vec<usize>> {
    if count > candidates.len() || count == 0 {
        return Err(KinematicsError::InvalidParameter {
            name: "count",
            reason: format!("must be in 1..={}, got {count}", candidates.len()),
        });
    }
    let data: Vec<Measurement> = candidates
        .iter()
        .map(|p| Ok(Measurement::new(ik::inverse(geometry, p)?.readings, *p)))
        .collect::<Result<_>>()?;
    let DesignAnalysis {
        identifiability: ident,
        jacobian: j,
        ..
    } = design(geometry, &data, config)?;
    let (s, _) = scaled_columns(&j);
    let cols = &ident.selected;
    let n = cols.len();
    let block = |k: usize| DMatrix::from_fn(3, n, |r, c| s[(3 * k + r, cols[c])]);
    let mut info = DMatrix::<f64>::identity(n, n) * 1e-9;
    let mut chosen: Vec<usize> = Vec::with_capacity(count);
    for _ in 0..count {
        let mut best: Option<(f64, usize)> = None;
        for k in 0..candidates.len() {
            if chosen.contains(&k) {
                continue;
            }
            let b = block(k);
            let m = &info + b.transpose() * &b;
            let score = match criterion {
                Criterion::D => m.clone().cholesky().map_or(f64::NEG_INFINITY, |c| {
                    2.0 * c.l().diagonal().iter().map(|v| v.ln()).sum::<f64>()
                }),
                Criterion::E => m.symmetric_eigenvalues().min(),
            };
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, k));
            }
        }
        if let Some((_, k)) = best {
            info += block(k).transpose() * block(k);
            chosen.push(k);
        }
    }
    Ok(chosen)
}
