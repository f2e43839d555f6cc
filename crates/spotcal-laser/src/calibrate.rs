//! The full calibration: design checks, starting points (the paper's closed form and
//! plane-first candidates), robust Levenberg-Marquardt, outlier rejection, the final
//! maximum-likelihood fit and its covariance.

use nalgebra::{DMatrix, Vector2};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::lsq::Loss;

use crate::closed_form::{ClosedForm, closed_form, rays};
use crate::design::{assess_design, check_finite};
use crate::model::{LaserParams, PARAMETER_COUNT, Sample};
use crate::plane_first::{Prep, candidate_normals, plane_first};
use crate::precision::{ParameterStd, invert_normal, reported_covariance, std_from_reported};
use crate::refine::{normal_matrix, refine_subset, residuals};
use crate::{LaserError, Result};

/// Median of the norm of a 2-D Gaussian residual with per-coordinate sigma 1:
/// `sqrt(2 ln 2)` (Rayleigh).
const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_6;

/// Samples a fit needs: two residuals each for 13 parameters.
const MIN_SAMPLES: usize = 7;

/// How samples that do not fit are handled.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum OutlierRule {
    /// Plain least squares on every sample.
    None,
    /// Cauchy loss scaled by a robust noise estimate, then rejection of samples whose
    /// residual exceeds `threshold` robust standard deviations (per coordinate; the
    /// residual norm is compared with `threshold * sigma`), then least squares on the rest.
    Robust {
        /// Rejection threshold in sigmas. Default 4.0: a clean sample is rejected with
        /// probability `exp(-threshold^2 / 2)` = 3.4e-4.
        threshold: f64,
    },
    /// The paper's rule (Hu & Chang, real-data test 4): fit all, keep the `count` samples
    /// with the smallest residuals, refit.
    KeepBest {
        /// Samples kept.
        count: usize,
    },
}

/// Options of [`calibrate`]. Build by value:
/// `CalibrationConfig::default().outliers(OutlierRule::None)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Outlier handling. Default `Robust { threshold: 4.0 }`.
    pub outliers: OutlierRule,
    /// Known pixel noise (per coordinate) for the covariance; default `None`: estimated
    /// from the residuals as `SS / (2 N - 13)`.
    pub sigma_px: Option<f64>,
    /// Maximum Levenberg-Marquardt iterations per run. Default 100.
    pub max_iterations: usize,
    /// How many of the best-ranked starting points are refined. Default 3.
    pub starts: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            outliers: OutlierRule::Robust { threshold: 4.0 },
            sigma_px: None,
            max_iterations: 100,
            starts: 3,
        }
    }
}

impl CalibrationConfig {
    /// Set the outlier rule.
    pub fn outliers(mut self, rule: OutlierRule) -> Self {
        self.outliers = rule;
        self
    }
    /// Set a known pixel noise for the covariance.
    pub fn sigma_px(mut self, sigma: f64) -> Self {
        self.sigma_px = Some(sigma);
        self
    }
    /// Set the iteration limit.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Set the number of starting points refined.
    pub fn starts(mut self, n: usize) -> Self {
        self.starts = n;
        self
    }

    fn validate(&self, n_samples: usize) -> Result<()> {
        if let Some(s) = self.sigma_px
            && (!(s > 0.0) || !s.is_finite())
        {
            return Err(LaserError::InvalidParameter {
                name: "sigma_px",
                reason: format!("must be finite and positive, got {s}"),
            });
        }
        match self.outliers {
            OutlierRule::Robust { threshold } if !(threshold > 0.0) || !threshold.is_finite() => {
                Err(LaserError::InvalidParameter {
                    name: "threshold",
                    reason: format!("must be finite and positive, got {threshold}"),
                })
            }
            OutlierRule::KeepBest { count } if count < MIN_SAMPLES || count > n_samples => {
                Err(LaserError::InvalidParameter {
                    name: "count",
                    reason: format!("must be in 7..={n_samples}, got {count}"),
                })
            }
            _ if self.max_iterations == 0 || self.starts == 0 => {
                Err(LaserError::InvalidParameter {
                    name: "max_iterations / starts",
                    reason: "must be at least 1".into(),
                })
            }
            _ => Ok(()),
        }
    }
}

/// Which starting point the refined estimate came from.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Start {
    /// The paper's closed form.
    ClosedForm,
    /// The plane-first initialisation with this candidate normal (camera frame).
    PlaneFirst {
        /// The candidate plane normal.
        normal: [f64; 3],
    },
    /// A starting point given by the caller ([`refine`]).
    Given,
}

/// The result of a laser eye-to-hand-workspace calibration.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct LaserCalibration {
    /// The refined (maximum-likelihood) parameters.
    pub params: LaserParams,
    /// The paper's closed form, or why it failed (it is fragile; the refinement does not
    /// depend on it).
    pub closed_form: std::result::Result<ClosedForm, LaserError>,
    /// The starting point the refinement came from.
    pub start: Start,
    /// Covariance of the local parameters (see [`LaserParams::retract`]), 13 x 13.
    pub covariance: DMatrix<f64>,
    /// Standard deviations in the paper's parameterisation.
    pub std: ParameterStd,
    /// Per sample: `measured - predicted` pixel (None where the model puts no spot).
    pub residuals: Vec<Option<Vector2<f64>>>,
    /// RMS residual distance over the inliers, pixels.
    pub rms_px: f64,
    /// Pixel noise per coordinate used for the covariance (given or estimated).
    pub sigma_px: f64,
    /// Indices of the rejected samples, ascending.
    pub outliers: Vec<usize>,
    /// Levenberg-Marquardt iterations of the final fit.
    pub iterations: usize,
    /// Whether the final fit met its convergence tolerance.
    pub converged: bool,
    /// What was weak about the design (an orientation left out of the closed form and
    /// kept in the refinement) and what to add; the result holds (its covariance says how
    /// well).
    pub warnings: Vec<String>,
}

/// Calibrate from samples grouped by orientation (Hu & Chang 2012, sec. 3; the CLI's
/// `spotcal laser calibrate`).
///
/// 1. Assess the design ([`crate::design::assess_design`]): the strong orientations
///    start the calibration, a weak one (coplanar translations, too few samples) is left
///    out of the starts with a warning and kept in the refinement.
/// 2. Starting points: the paper's closed form ([`closed_form`]) and the plane-first
///    initialisation for candidate normals (the closed form's, the optical axis, then
///    rings of 8 at 15, 30, 45 and 60 degrees of tilt until a ring brings no
///    improvement), ranked by their median reprojection error.
/// 3. Refine the best `starts` of them (Cauchy loss at a robust noise scale unless
///    `outliers` is `None`) and keep the lowest cost.
/// 4. Reject outliers per `outliers`, refit by least squares on the inliers, and
///    compute the covariance `sigma^2 (J^T J)^-1`.
///
/// # Errors
/// The design errors of [`crate::design::assess_design`]; [`LaserError::InvalidParameter`] for bad
/// options; [`LaserError::Degenerate`] if no starting point is valid or the final fit does
/// not determine all 13 parameters.
///
/// # Example
///
/// The [crate-level quick start](crate) plans the paper's protocol, predicts the spots and calibrates all 13 parameters.
pub fn calibrate(
    camera: &Camera,
    samples: &[Sample],
    config: &CalibrationConfig,
) -> Result<LaserCalibration> {
    config.validate(samples.len())?;
    // The starts use the strong orientations; the refinement and its rank check all.
    let assessed = assess_design(samples)?;
    let design = &assessed.strong;
    let x = rays(camera, samples)?;
    let cf = closed_form(camera, samples, design);
    let mut starts: Vec<(f64, LaserParams, Start)> = Vec::new();
    let all: Vec<usize> = (0..samples.len()).collect();
    if let Ok(c) = &cf {
        starts.push((
            score(camera, samples, &c.params),
            c.params,
            Start::ClosedForm,
        ));
    }
    let extra: Vec<_> = cf
        .as_ref()
        .map(|c| vec![c.params.plane.normal_camera.into_inner()])
        .unwrap_or_default();
    // Candidate normals ring by ring (optical axis, then 15, 30, 45, 60 degrees of tilt);
    // stop once a ring improves on nothing, since the true normal is then inside.
    let prep = Prep::new(samples, design)?;
    let mut best_ring = f64::INFINITY;
    for ring in candidate_normals(&extra) {
        let mut ring_best = f64::INFINITY;
        for n in ring {
            if let Ok(p) = plane_first(samples, &x, design, &prep, &n) {
                let start = Start::PlaneFirst {
                    normal: [n.x, n.y, n.z],
                };
                let sc = score(camera, samples, &p);
                ring_best = ring_best.min(sc);
                starts.push((sc, p, start));
            }
        }
        if ring_best >= best_ring {
            break;
        }
        best_ring = best_ring.min(ring_best);
    }
    starts.retain(|s| s.0.is_finite());
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if starts.is_empty() {
        return Err(LaserError::Degenerate {
            reason: "no starting point puts every spot on the plane in front of the camera; \
                     check the intrinsics, the pose units (mm) and the pose direction \
                     (base_from_ee)"
                .into(),
        });
    }
    let robust = !matches!(config.outliers, OutlierRule::None);
    // A short run from each of the best starts decides which basin to finish in.
    let mut best: Option<(f64, LaserParams, Start)> = None;
    let best_score = starts[0].0;
    for (_, p0, start) in starts
        .iter()
        .take(config.starts)
        .filter(|s| s.0 <= SCREEN_RATIO * best_score)
    {
        let Ok(p) = refine_start(camera, samples, &all, p0, robust, SCREEN_ITERATIONS, 1) else {
            continue;
        };
        let s = if robust {
            score(camera, samples, &p)
        } else {
            cost_all(camera, samples, &p)
        };
        if best.as_ref().is_none_or(|b| s < b.0) {
            best = Some((s, p, *start));
        }
    }
    let Some((_, screened, start)) = best else {
        return Err(LaserError::Degenerate {
            reason: "the refinement failed from every starting point".into(),
        });
    };
    let params = refine_start(
        camera,
        samples,
        &all,
        &screened,
        robust,
        config.max_iterations,
        1,
    )?;
    let mut cal = finish(camera, samples, params, start, cf, config)?;
    cal.warnings = assessed.warnings;
    Ok(cal)
}

/// Refine a caller's starting point (no orientation grouping needed: any design whose
/// Jacobian has full rank works), with the same outlier handling and report as
/// [`calibrate`].
///
/// # Errors
/// [`LaserError::NonFinite`], [`LaserError::NotEnoughPoints`] (fewer than 7 samples),
/// [`LaserError::InvalidParameter`], [`LaserError::BeamMissesPlane`] if the start puts no
/// spot for a sample, and [`LaserError::Degenerate`] for a rank-deficient design.
pub fn refine(
    camera: &Camera,
    samples: &[Sample],
    start: &LaserParams,
    config: &CalibrationConfig,
) -> Result<LaserCalibration> {
    check_finite(samples)?;
    if samples.len() < MIN_SAMPLES {
        return Err(LaserError::NotEnoughPoints {
            needed: MIN_SAMPLES,
            got: samples.len(),
        });
    }
    config.validate(samples.len())?;
    // The fit's line model: a calibrated estimate may put a spot behind its origin.
    for (i, s) in samples.iter().enumerate() {
        start
            .pixel_on_line(camera, &s.base_from_ee)
            .map_err(|e| crate::precision::with_index(e, i))?;
    }
    let all: Vec<usize> = (0..samples.len()).collect();
    let robust = !matches!(config.outliers, OutlierRule::None);
    let p = refine_start(
        camera,
        samples,
        &all,
        start,
        robust,
        config.max_iterations,
        2,
    )?;
    let cf = Err(LaserError::Degenerate {
        reason: "not computed: refinement from a given start".into(),
    });
    finish(camera, samples, p, Start::Given, cf, config)
}

/// Robust noise scale (per coordinate) from the median residual norm.
fn robust_sigma(camera: &Camera, samples: &[Sample], used: &[usize], p: &LaserParams) -> f64 {
    sigma_of(&residuals(camera, samples, p), used)
}

/// [`robust_sigma`] from residuals already computed.
fn sigma_of(r: &[Option<Vector2<f64>>], used: &[usize]) -> f64 {
    let mut norms: Vec<f64> = used
        .iter()
        .map(|&i| r[i].map_or(f64::INFINITY, |v| v.norm()))
        .collect();
    median(&mut norms) / RAYLEIGH_MEDIAN
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::INFINITY;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Median residual norm over all samples (infinite if any sample has no spot).
fn score(camera: &Camera, samples: &[Sample], p: &LaserParams) -> f64 {
    let all: Vec<usize> = (0..samples.len()).collect();
    robust_sigma(camera, samples, &all, p) * RAYLEIGH_MEDIAN
}

fn cost_all(camera: &Camera, samples: &[Sample], p: &LaserParams) -> f64 {
    residuals(camera, samples, p)
        .iter()
        .map(|r| r.map_or(f64::INFINITY, |v| v.norm_squared()))
        .sum()
}

/// Starting points whose median residual exceeds the best one's by this factor are not
/// refined.
const SCREEN_RATIO: f64 = 3.0;

/// Iterations of the screening run from each starting point.
const SCREEN_ITERATIONS: usize = 8;

/// Least squares, or `rounds` rounds of Cauchy at the current robust scale (2.5 sigma;
/// at least 0.05 px so that noise-free data do not get a zero scale).
///
/// A start is ranked by its median residual, so it may put a few spots off the plane
/// (the beam parallel to it or the plane behind the origin); each run uses the samples
/// its start predicts, and the next run (or the final fit) re-admits the others.
fn refine_start(
    camera: &Camera,
    samples: &[Sample],
    used: &[usize],
    p0: &LaserParams,
    robust: bool,
    max_iterations: usize,
    rounds: usize,
) -> Result<LaserParams> {
    let mut p = *p0;
    for _ in 0..if robust { rounds } else { 1 } {
        let r = residuals(camera, samples, &p);
        let predicted = predicted_subset(&r, used)?;
        let loss = if robust {
            let s = sigma_of(&r, &predicted);
            let c = (2.5 * s).max(0.05);
            if !c.is_finite() {
                return Err(LaserError::Degenerate {
                    reason: "the start puts no spot for some sample".into(),
                });
            }
            Loss::Cauchy(c)
        } else {
            Loss::Squared
        };
        p = refine_subset(camera, samples, &predicted, &p, loss, max_iterations)?.params;
    }
    Ok(p)
}

/// The samples of `used` that have a residual (a predicted spot); an error when fewer
/// than [`MIN_SAMPLES`] remain.
fn predicted_subset(r: &[Option<Vector2<f64>>], used: &[usize]) -> Result<Vec<usize>> {
    let kept: Vec<usize> = used.iter().copied().filter(|&i| r[i].is_some()).collect();
    if kept.len() < MIN_SAMPLES {
        return Err(LaserError::NotEnoughPoints {
            needed: MIN_SAMPLES,
            got: kept.len(),
        });
    }
    Ok(kept)
}

/// Outlier rejection, the final least-squares fit on the inliers and the report.
fn finish(
    camera: &Camera,
    samples: &[Sample],
    params: LaserParams,
    start: Start,
    closed_form: std::result::Result<ClosedForm, LaserError>,
    config: &CalibrationConfig,
) -> Result<LaserCalibration> {
    let n = samples.len();
    let mut used: Vec<usize> = (0..n).collect();
    let mut p = params;
    let mut fit = None;
    match config.outliers {
        OutlierRule::None => {}
        OutlierRule::KeepBest { count } => {
            let r = residuals(camera, samples, &p);
            used.sort_by(|&a, &b| {
                let ra = r[a].map_or(f64::INFINITY, |v| v.norm());
                let rb = r[b].map_or(f64::INFINITY, |v| v.norm());
                ra.total_cmp(&rb)
            });
            used.truncate(count);
            used.sort_unstable();
        }
        OutlierRule::Robust { threshold } => {
            // Iterate: reject with the robust scale, refit, re-admit samples that fit.
            let mut r = residuals(camera, samples, &p);
            let mut sigma = sigma_of(&r, &used).max(1e-12);
            for round in 0..3 {
                if round > 0 {
                    r = residuals(camera, samples, &p);
                }
                let next: Vec<usize> = (0..n)
                    .filter(|&i| r[i].is_some_and(|v| v.norm() <= threshold * sigma))
                    .collect();
                if next.len() < MIN_SAMPLES {
                    return Err(LaserError::Degenerate {
                        reason: format!(
                            "only {} of {n} samples fit the model; check the data",
                            next.len()
                        ),
                    });
                }
                let refit = refine_subset(
                    camera,
                    samples,
                    &next,
                    &p,
                    Loss::Squared,
                    config.max_iterations,
                )?;
                p = refit.params;
                let changed = next != used;
                used = next;
                let dof = (2 * used.len()) as f64 - PARAMETER_COUNT as f64;
                sigma = (2.0 * refit.cost / dof).sqrt().max(1e-12);
                fit = Some(refit);
                if !changed {
                    break;
                }
            }
        }
    }
    let refit = match fit {
        Some(f) => f,
        None => refine_subset(
            camera,
            samples,
            &used,
            &p,
            Loss::Squared,
            config.max_iterations,
        )?,
    };
    // The origin stays on the EE plane the start chose (the steepest for the start's
    // direction): moving it along the line to another plane can put it past the work
    // plane, where the beam (a ray) no longer reaches the plane.
    let p = refit.params;
    let r = residuals(camera, samples, &p);
    let mut ss = 0.0;
    for &i in &used {
        ss += r[i].map_or(f64::INFINITY, |v| v.norm_squared());
    }
    let dof = (2 * used.len()) as f64 - PARAMETER_COUNT as f64;
    if !(dof > 0.0) {
        return Err(LaserError::NotEnoughPoints {
            needed: MIN_SAMPLES,
            got: used.len(),
        });
    }
    let sigma_px = config.sigma_px.unwrap_or((ss / dof).sqrt());
    let jtj = normal_matrix(camera, samples, &used, &p)?;
    let covariance = invert_normal(&jtj)? * (sigma_px * sigma_px);
    let std = std_from_reported(&reported_covariance(&p, &covariance)?);
    let outliers: Vec<usize> = (0..n).filter(|i| used.binary_search(i).is_err()).collect();
    Ok(LaserCalibration {
        params: p,
        closed_form,
        start,
        covariance,
        std,
        residuals: r,
        rms_px: (ss / used.len() as f64).sqrt(),
        sigma_px,
        outliers,
        iterations: refit.iterations,
        converged: refit.termination.converged(),
        warnings: Vec::new(),
    })
}
