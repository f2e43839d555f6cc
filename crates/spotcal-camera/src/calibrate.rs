//! The calibration: targets identified in every view (verified, `spotcal_planar::
//! identify`), Zhang's closed form, then the bundle adjustment on bias-free features.

use nalgebra::{DMatrix, Isometry3, Point2, Vector2};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::harker;
use spotcal_geometry::lsq::Loss;
use spotcal_planar::identify::IdentifyConfig;
use spotcal_spots::Spot;

use crate::bundle::{Bundle, ViewData, without_poses};
use crate::model::{DistortionModel, Fitted, INTRINSIC_BASE, camera_of};
use crate::target::Target;
use crate::{CameraError, Result, solver, zhang};

/// Which distortion model is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelChoice {
    /// The model with the lowest leave-one-view-out RMS, a more complex one only when it
    /// improves on a simpler by [`MODEL_GAIN`] (needs more than [`MIN_VIEWS`] views).
    Auto,
    /// This model.
    Fixed(DistortionModel),
}

/// Calibration options. Build by value; defaults: [`ModelChoice::Auto`],
/// cross-validation on, the default [`IdentifyConfig`], 0.05 px for spots without a
/// centre uncertainty, no skew.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// The distortion model.
    pub model: ModelChoice,
    /// Cross-validate a fixed model too (leave one view out; more than [`MIN_VIEWS`]
    /// views).
    pub cross_validate: bool,
    /// How each view's circles are identified (handedness, tolerance).
    pub identify: IdentifyConfig,
    /// Standard deviation of a spot centre without one, px.
    pub fallback_sigma_px: f64,
    /// Fit the skew (`K[0][1]`) too. Off by default: a sensor's pixels are square to
    /// far better than a calibration resolves (OpenCV and mrcal fix it at 0); its
    /// standard deviation is the last of [`CameraCalibration::std`].
    pub skew: bool,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            model: ModelChoice::Auto,
            cross_validate: true,
            identify: IdentifyConfig::default(),
            fallback_sigma_px: 0.05,
            skew: false,
        }
    }
}

impl CalibrationConfig {
    /// Fit this distortion model.
    pub fn model(mut self, m: DistortionModel) -> Self {
        self.model = ModelChoice::Fixed(m);
        self
    }
    /// Choose the model by held-out error.
    pub fn auto_model(mut self) -> Self {
        self.model = ModelChoice::Auto;
        self
    }
    /// Cross-validate (or not) a fixed model.
    pub fn cross_validate(mut self, on: bool) -> Self {
        self.cross_validate = on;
        self
    }
    /// Set the identification options.
    pub fn identify(mut self, i: IdentifyConfig) -> Self {
        self.identify = i;
        self
    }
    /// Fit the skew (or not).
    pub fn skew(mut self, on: bool) -> Self {
        self.skew = on;
        self
    }
}

/// One view of the calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ViewReport {
    /// The view took part in the fit.
    pub used: bool,
    /// Why not, when it did not.
    pub error: Option<String>,
    /// The target's circles identified in it (indices into [`Target::points`]).
    pub identified: Vec<usize>,
    /// The detected centres of [`Self::identified`], in the same order, px.
    pub centres: Vec<Point2<f64>>,
    /// Per identified circle (outliers included), its detected centre minus the
    /// calibrated model's, px; empty when the view was not used.
    pub residuals_px: Vec<Vector2<f64>>,
    /// Those of them left out as outliers (beyond [`OUTLIER_SIGMAS`] robust sigmas).
    pub outliers: Vec<usize>,
    /// The view was identified but left out whole: its residuals are beyond
    /// [`VIEW_OUTLIER_RATIO`] times the views' median (a moved lens, a bent target, a
    /// different camera).
    pub outlier_view: bool,
    /// RMS distance between the detected centres and the model's, px.
    pub rms_px: f64,
    /// The target's pose in the camera frame.
    pub camera_from_target: Option<Isometry3<f64>>,
    /// The view's identification (and so its pose) holds only up to a symmetry of the
    /// target: a symmetric grid seen from the other side of its symmetry fits as well.
    /// The intrinsics do not depend on it; the pose is one of the symmetric poses.
    pub ambiguous: bool,
    /// Covariance (6 x 6) of the pose: its rotation vector (rad), then its translation
    /// (mm), the camera's uncertainty included (the fit's joint covariance, scaled as
    /// [`CameraCalibration::covariance`]).
    pub pose_covariance: Option<nalgebra::Matrix6<f64>>,
    /// Cross-covariance (ni x 6) of the intrinsics (in the order of
    /// [`CameraCalibration::covariance`]) with this view's pose, scaled alike. With the
    /// intrinsics' covariance `C` it completes the joint covariance: two views' poses
    /// covary only through the camera, `cov(p_i, p_j) = X_i^T C^-1 X_j`.
    pub intrinsics_pose_covariance: Option<DMatrix<f64>>,
}

/// A camera calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CameraCalibration {
    /// Intrinsics and distortion (with the image size).
    pub camera: Camera,
    /// The model fitted.
    pub model: DistortionModel,
    /// The skew was fitted (else held at 0).
    pub skew: bool,
    /// RMS over all used points of the distance between detected and modelled centres, px.
    pub rms_px: f64,
    /// Covariance of (fx, fy, cx, cy, the model's coefficients, the skew when fitted): the fit's
    /// ([`Self::fit_covariance`]) times [`Self::variance_inflation`].
    pub covariance: DMatrix<f64>,
    /// The fit's covariance, from its residuals (`s^2 (J^T J)^-1`, the poses
    /// marginalised): right when the centres' errors are independent.
    pub fit_covariance: DMatrix<f64>,
    /// The mean ratio over fx, fy, cx, cy of the cross-validation's jackknife variances to
    /// the fit's, when above 1 (else 1, and 1 without cross-validation): how much more
    /// the estimates move between subsets of the views than independent errors allow.
    pub variance_inflation: f64,
    /// Per view, in the order given.
    pub views: Vec<ViewReport>,
    /// Iterations of the final bundle adjustment (Levenberg-Marquardt steps).
    pub iterations: usize,
    /// The fitted model's leave-one-view-out cross-validation, when run.
    pub cross_validation: Option<CrossValidation>,
    /// With [`ModelChoice::Auto`]: every model's cross-validation, simplest first.
    pub candidates: Vec<CrossValidation>,
}

/// Leave-one-view-out cross-validation: each view in turn is left out, the camera fitted
/// to the others, and the left-out view's pose fitted with that camera; its residuals are
/// the held-out error (what the calibration predicts for a view it has not seen).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CrossValidation {
    /// The model.
    pub model: DistortionModel,
    /// RMS over all held-out points, px.
    pub heldout_rms_px: f64,
    /// Per used view (in the order of the used views), its held-out RMS, px.
    pub per_view_rms_px: Vec<f64>,
    /// Jackknife standard deviations of (fx, fy, cx, cy, coefficients) from the
    /// leave-one-out estimates: an estimate of the spread that holds whatever the noise
    /// model (against the reported covariance, which assumes it).
    pub jackknife_std: Vec<f64>,
}

impl CameraCalibration {
    /// Standard deviations of (fx, fy, cx, cy, the model's coefficients, the skew when
    /// fitted).
    pub fn std(&self) -> Vec<f64> {
        (0..self.covariance.nrows())
            .map(|i| self.covariance[(i, i)].max(0.0).sqrt())
            .collect()
    }
}

/// The views needed: Zhang's closed form with zero skew takes two, but two views leave
/// the distortion and the principal point weakly determined.
pub const MIN_VIEWS: usize = 3;

/// Calibrate from the spots of several images of `target` (`image_size` = width,
/// height, px). Each view's circles are identified and verified; a view that is not is
/// reported unused with the reason, and at least [`MIN_VIEWS`] must be used.
pub fn calibrate(
    images: &[&[Spot]],
    target: &Target,
    image_size: [u32; 2],
    config: &CalibrationConfig,
) -> Result<CameraCalibration> {
    // A bad target is the caller's error, not each view's.
    target.layout()?;
    let mut views = Vec::with_capacity(images.len());
    let mut ambiguous = vec![false; images.len()];
    for (v, spots) in images.iter().enumerate() {
        views.push(
            crate::identify_view(spots, target, config)
                .inspect(|id| ambiguous[v] = id.ambiguous)
                .map(|id| ViewData {
                    indices: id.indices,
                    pixels: id.centres,
                    sigmas: id.sigmas,
                })
                .map_err(|e| e.to_string()),
        );
    }
    calibrate_identified(&views, &ambiguous, target, image_size, config)
}

/// Calibrate from identified points: per view, `(target point indices, detected
/// centres)`, or why the view has none.
pub fn calibrate_points(
    views: &[(Vec<usize>, Vec<Point2<f64>>)],
    target: &Target,
    image_size: [u32; 2],
    config: &CalibrationConfig,
) -> Result<CameraCalibration> {
    let mut data = Vec::with_capacity(views.len());
    for (v, (indices, pixels)) in views.iter().enumerate() {
        if indices.len() != pixels.len() || indices.iter().any(|&i| i >= target.points.len()) {
            return Err(CameraError::InView {
                view: v,
                source: Box::new(CameraError::Invalid {
                    name: "points",
                    reason: "indices and pixels differ in length or index no target point".into(),
                }),
            });
        }
        data.push(Ok(ViewData {
            indices: indices.clone(),
            pixels: pixels.clone(),
            // Unknown noise: equal weights (the fit's scale comes from the residuals).
            sigmas: vec![1.0; pixels.len()],
        }));
    }
    // The caller's ids: no symmetry to report.
    calibrate_identified(&data, &vec![false; views.len()], target, image_size, config)
}

/// A fitted model: the parameter vector and the solver's report.
struct Fit {
    x: nalgebra::DVector<f64>,
    report: solver::Report,
}

/// Fit `model` to `data` from Zhang's closed form (pinhole first: the closed form knows
/// no distortion, then the model from there).
fn fit(
    data: &[ViewData],
    target: &Target,
    centre: (f64, f64),
    scale: f64,
    model: Fitted,
) -> Result<Fit> {
    fit_with(data, target, centre, scale, model, Loss::Squared)
}

/// Refit `model` from a previous solution of the same views (and model).
fn refit(
    data: &[ViewData],
    target: &Target,
    model: Fitted,
    loss: Loss,
    start: &nalgebra::DVector<f64>,
) -> Result<Fit> {
    refit_to(data, target, model, start, &solver::Options::new(loss))
}

/// [`refit`] with the solver's options.
fn refit_to(
    data: &[ViewData],
    target: &Target,
    model: Fitted,
    start: &nalgebra::DVector<f64>,
    options: &solver::Options,
) -> Result<Fit> {
    let bundle = Bundle::new(data, &target.points, target.radius, model);
    let report = solver::solve(&bundle, start.clone(), options)?;
    Ok(Fit {
        x: report.params.clone(),
        report,
    })
}

fn fit_with(
    data: &[ViewData],
    target: &Target,
    centre: (f64, f64),
    scale: f64,
    model: Fitted,
    loss: Loss,
) -> Result<Fit> {
    let homographies: Vec<nalgebra::Matrix3<f64>> = data
        .iter()
        .map(|d| {
            let plane: Vec<Point2<f64>> = d.indices.iter().map(|&i| target.points[i]).collect();
            harker(&d.pixels, &plane).map(|hm| *hm.image_from_plane())
        })
        .collect::<std::result::Result<_, _>>()?;
    let k0 = zhang::intrinsics(&homographies, centre, scale)?;
    let kmat = nalgebra::Matrix3::new(k0[0], 0.0, k0[2], 0.0, k0[1], k0[3], 0.0, 0.0, 1.0);
    let poses: Vec<Isometry3<f64>> = homographies
        .iter()
        .map(|hm| zhang::pose(hm, &kmat))
        .collect::<Result<_>>()?;
    // The model straight from the closed form, its coefficients at 0 (a pinhole stage
    // first took 32 iterations to fit what the distortion then undid).
    let mut options = solver::Options::new(loss);
    if loss != Loss::Squared {
        // The robust fit only finds the outliers: the plain fit after it converges.
        options.tolerance = 1e-2;
    }
    let bundle = Bundle::new(data, &target.points, target.radius, model);
    let mut intrinsics: Vec<f64> = k0.to_vec();
    intrinsics.extend(std::iter::repeat_n(0.0, model.coefficients().len()));
    if model.skew {
        intrinsics.push(0.0);
    }
    let report = solver::solve(&bundle, bundle.pack(&intrinsics, &poses), &options)?;
    Ok(Fit {
        x: report.params.clone(),
        report,
    })
}

/// Leave-one-view-out cross-validation of a model (see [`CrossValidation`]), each fold
/// started from `full`, the model's solution on all the views, without the left-out
/// view's pose (a few iterations, where a start from the closed form took a whole fit).
fn cross_validate(
    data: &[ViewData],
    target: &Target,
    model: Fitted,
    full: &nalgebra::DVector<f64>,
) -> Result<CrossValidation> {
    let n = data.len();
    let ni = model.intrinsic_count();
    let mut per_view = Vec::with_capacity(n);
    let mut estimates: Vec<Vec<f64>> = Vec::with_capacity(n);
    let (mut ss, mut count) = (0.0, 0usize);
    for k in 0..n {
        let rest: Vec<ViewData> = data
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, d)| d.clone())
            .collect();
        let start = without_poses(full, ni, |v| v == k);
        // To 1 % of the fold's sigmas: the held-out error and the jackknife's spread (of
        // the order of a sigma) change by far less than that.
        let mut options = solver::Options::new(Loss::Squared);
        options.tolerance = 1e-2;
        let f = refit_to(&rest, target, model, &start, &options)?;
        estimates.push(f.x.as_slice()[..ni].to_vec());
        let camera = camera_of(f.x.as_slice(), model)?;
        let (vss, vn) = crate::pose_only::held_out(&camera, &data[k], target)?;
        per_view.push((vss / vn as f64).sqrt());
        ss += vss;
        count += vn;
    }
    // The jackknife's standard deviations: sqrt((n - 1) / n sum (e_k - mean)^2).
    let jackknife_std = (0..ni)
        .map(|i| {
            let mean = estimates.iter().map(|e| e[i]).sum::<f64>() / n as f64;
            let s2: f64 = estimates.iter().map(|e| (e[i] - mean).powi(2)).sum();
            ((n as f64 - 1.0) / n as f64 * s2).sqrt()
        })
        .collect();
    Ok(CrossValidation {
        model: model.model,
        heldout_rms_px: (ss / count.max(1) as f64).sqrt(),
        per_view_rms_px: per_view,
        jackknife_std,
    })
}

/// A centre is an outlier when its residual exceeds this many times the robust scale of
/// all residuals (the median residual length over its value for 2-D Gaussian noise,
/// `sqrt(2 ln 2)`).
pub const OUTLIER_SIGMAS: f64 = 5.0;

/// No centre within this distance of the model is an outlier, px.
pub const OUTLIER_FLOOR_PX: f64 = 0.01;

/// A view is an outlier when the median length of its residuals exceeds this many times
/// the median over the views (with equal weights): the views of one camera differ by
/// their noise (1.5x on ViSP's photos, 2x on renders at 0.5-1 DN), a view through a
/// moved lens or of a bent target by far more.
pub const VIEW_OUTLIER_RATIO: f64 = 4.0;

/// What [`reject_outliers`] leaves: the kept views (cleaned), their indices into the
/// views given, per kept view the target indices removed, the views left out whole with
/// the reason, and the last fit's solution (over the kept views).
struct Rejection {
    clean: Vec<ViewData>,
    kept: Vec<usize>,
    removed: Vec<Vec<usize>>,
    dropped: Vec<(usize, String)>,
    x: nalgebra::DVector<f64>,
}

/// Per view, the median length of its residuals (in the residuals' units).
fn view_medians(data: &[ViewData], residuals: &[f64]) -> Vec<f64> {
    let mut at = 0;
    data.iter()
        .map(|d| {
            let n = d.indices.len();
            let mut norms: Vec<f64> = residuals[2 * at..2 * (at + n)]
                .chunks(2)
                .map(|r| (r[0] * r[0] + r[1] * r[1]).sqrt())
                .collect();
            at += n;
            norms.sort_by(f64::total_cmp);
            norms[n / 2]
        })
        .collect()
}

/// Find and remove outlying views and centres: a fit with a Cauchy loss of scale 1 px (a
/// displaced centre barely pulls it); the views whose median residual exceeds
/// [`VIEW_OUTLIER_RATIO`] times the views' median left out (and the robust fit redone
/// without them, while at least [`MIN_VIEWS`] remain); then twice: the residuals' robust
/// scale, the centres beyond [`OUTLIER_SIGMAS`] of it removed, a plain fit on the rest.
fn reject_outliers(
    data: &[ViewData],
    target: &Target,
    centre: (f64, f64),
    scale: f64,
    model: Fitted,
) -> Result<Rejection> {
    // 1 px in the residuals' units (each in units of its centre's noise).
    let unit = {
        let v: Vec<f64> = data.iter().flat_map(|d| d.sigmas.iter().copied()).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let robust = |views: &[ViewData]| {
        fit_with(
            views,
            target,
            centre,
            scale,
            model,
            Loss::Cauchy(1.0 / unit),
        )
    };
    let mut f = robust(data)?;
    let medians = view_medians(data, f.report.residuals.as_slice());
    let typical = {
        let mut m = medians.clone();
        m.sort_by(f64::total_cmp);
        m[m.len() / 2]
    };
    let limit = (VIEW_OUTLIER_RATIO * typical).max(OUTLIER_FLOOR_PX / unit);
    let kept: Vec<usize> = (0..data.len()).filter(|&v| medians[v] <= limit).collect();
    let mut dropped = Vec::new();
    if kept.len() < data.len() && kept.len() >= MIN_VIEWS {
        for (v, m) in medians.iter().enumerate() {
            if *m > limit {
                dropped.push((
                    v,
                    format!(
                        "outlier view: its median residual {:.3} px is {:.1} times the views' median {:.3} px",
                        m * unit,
                        m / typical,
                        typical * unit
                    ),
                ));
            }
        }
    }
    let kept: Vec<usize> = if dropped.is_empty() {
        (0..data.len()).collect()
    } else {
        kept
    };
    let mut clean: Vec<ViewData> = kept.iter().map(|&v| data[v].clone()).collect();
    if !dropped.is_empty() {
        f = robust(&clean)?;
    }
    // Every kept view's centres: each pass judges all of them against the latest fit,
    // so a centre flagged while a displaced neighbour still pulled its view's pose is
    // taken back once that neighbour is out.
    let full = clean.clone();
    let full_bundle = Bundle::new(&full, &target.points, target.radius, model);
    let mut residuals = vec![0.0; full_bundle.residual_count()];
    let mut removed: Vec<Vec<usize>> = vec![Vec::new(); full.len()];
    for _ in 0..3 {
        // Residual lengths in units of each centre's noise.
        full_bundle.residuals(&f.x, &mut residuals)?;
        let norms: Vec<f64> = residuals
            .chunks(2)
            .map(|r| (r[0] * r[0] + r[1] * r[1]).sqrt())
            .collect();
        let point_sigmas: Vec<f64> = full.iter().flat_map(|v| v.sigmas.iter().copied()).collect();
        let mut sorted = norms.clone();
        sorted.sort_by(f64::total_cmp);
        let sigma = sorted[sorted.len() / 2] / (2.0 * std::f64::consts::LN_2).sqrt();
        // Never below 0.01 px: a centre that close fits, whatever the others do (on
        // noise-free data the residuals are the model's own 1e-6 px).
        let limit = |i: usize| (OUTLIER_SIGMAS * sigma).max(OUTLIER_FLOOR_PX / point_sigmas[i]);
        let mut at = 0;
        let mut changed = false;
        for (v, view) in full.iter().enumerate() {
            let n = view.indices.len();
            let mut keep: Vec<bool> = (at..at + n).map(|i| norms[i] <= limit(i)).collect();
            at += n;
            // A view keeps at least the points a homography needs (else it is all
            // outliers, and the pose's fit says nothing).
            if keep.iter().filter(|&&k| k).count() < 4 {
                keep = vec![true; n];
            }
            let out: Vec<usize> = (0..n)
                .filter(|&k| !keep[k])
                .map(|k| view.indices[k])
                .collect();
            if out != removed[v] {
                changed = true;
                removed[v] = out;
                clean[v] = view.filtered(&keep);
            }
        }
        if !changed {
            break;
        }
        f = refit(&clean, target, model, Loss::Squared, &f.x)?;
    }
    // A view that lost more than a third of its centres is off as a whole (through
    // another lens, a bent or moved target): what is left of it is biased too.
    let many = |k: usize| {
        let lost = removed[k].len();
        lost >= 3 && 3 * lost > lost + clean[k].indices.len()
    };
    let off: Vec<usize> = (0..clean.len()).filter(|&k| many(k)).collect();
    let (mut kept, mut clean, mut removed) = (kept, clean, removed);
    if !off.is_empty() && clean.len() - off.len() >= MIN_VIEWS {
        for &k in off.iter().rev() {
            let lost = removed[k].len();
            dropped.push((
                kept[k],
                format!(
                    "outlier view: {lost} of its {} centres are outliers",
                    lost + clean[k].indices.len()
                ),
            ));
            kept.remove(k);
            clean.remove(k);
            removed.remove(k);
        }
        let ni = INTRINSIC_BASE + model.coefficients().len();
        let start = without_poses(&f.x, ni, |v| off.contains(&v));
        f = refit(&clean, target, model, Loss::Squared, &start)?;
    }
    dropped.sort_by_key(|(v, _)| *v);
    Ok(Rejection {
        clean,
        kept,
        removed,
        dropped,
        x: f.x,
    })
}

/// A more complex model is chosen only when it lowers the held-out RMS by this fraction:
/// within it the simpler model predicts new views as well.
pub const MODEL_GAIN: f64 = 0.01;

fn calibrate_identified(
    views: &[std::result::Result<ViewData, String>],
    ambiguous: &[bool],
    target: &Target,
    image_size: [u32; 2],
    config: &CalibrationConfig,
) -> Result<CameraCalibration> {
    let [w, h] = image_size;
    if w == 0 || h == 0 {
        return Err(CameraError::Invalid {
            name: "image_size",
            reason: format!("{w} x {h}"),
        });
    }
    // Views with a homography (4 points or more, in general position).
    let mut used: Vec<usize> = Vec::new();
    let mut data: Vec<ViewData> = Vec::new();
    let mut errors: Vec<Option<String>> = vec![None; views.len()];
    for (v, view) in views.iter().enumerate() {
        let d = match view {
            Ok(d) => d,
            Err(e) => {
                errors[v] = Some(e.clone());
                continue;
            }
        };
        let plane: Vec<Point2<f64>> = d.indices.iter().map(|&i| target.points[i]).collect();
        match harker(&d.pixels, &plane) {
            Ok(_) => {
                used.push(v);
                data.push(d.clone());
            }
            Err(e) => errors[v] = Some(format!("no homography: {e}")),
        }
    }
    if used.len() < MIN_VIEWS {
        return Err(CameraError::NotEnoughViews {
            needed: MIN_VIEWS,
            got: used.len(),
        });
    }
    let centre = (f64::from(w - 1) / 2.0, f64::from(h - 1) / 2.0);
    let scale = f64::from(w.max(h)) / 2.0;
    // Outlying centres out first (a flexible model for auto: it must not call a
    // distortion an outlier).
    let fitted = |model: DistortionModel| Fitted {
        model,
        skew: config.skew,
    };
    let rejection_model = fitted(match config.model {
        ModelChoice::Fixed(m) => m,
        ModelChoice::Auto => DistortionModel::K1K2,
    });
    // Outliers are found at equal weights (the median centre noise): on real photos the
    // centres' own noise is a fraction of what the model leaves (the print, the lens).
    let mut all_sigmas: Vec<f64> = data.iter().flat_map(|d| d.sigmas.iter().copied()).collect();
    all_sigmas.sort_by(f64::total_cmp);
    let median_sigma = all_sigmas[all_sigmas.len() / 2];
    let equal: Vec<ViewData> = data
        .iter()
        .map(|d| ViewData {
            sigmas: vec![median_sigma; d.sigmas.len()],
            ..d.clone()
        })
        .collect();
    let Rejection {
        clean,
        kept,
        removed: outliers,
        dropped,
        x: robust_x,
    } = reject_outliers(&equal, target, centre, scale, rejection_model)?;
    let mut outlier_views = Vec::new();
    for (k, reason) in dropped {
        errors[used[k]] = Some(reason);
        outlier_views.push(used[k]);
    }
    let used: Vec<usize> = kept.iter().map(|&k| used[k]).collect();
    let data: Vec<ViewData> = kept.iter().map(|&k| data[k].clone()).collect();
    // Each centre's weight: its own noise plus the model error the equal-weight fit
    // leaves beyond the centres' noise, `sigma_i^2 + max(0, s^2 - mean sigma^2)`.
    let plain = refit(&clean, target, rejection_model, Loss::Squared, &robust_x)?;
    let dof = (plain.report.residuals.len() as f64 - plain.x.len() as f64).max(1.0);
    let s2 = plain
        .report
        .residuals
        .iter()
        .map(|r| (r * median_sigma).powi(2))
        .sum::<f64>()
        / dof;
    let data: Vec<ViewData> = clean
        .iter()
        .zip(&data)
        .map(|(c, d)| {
            let own: Vec<f64> = c
                .indices
                .iter()
                .map(|i| {
                    d.indices
                        .iter()
                        .position(|j| j == i)
                        .map_or(median_sigma, |k| d.sigmas[k])
                })
                .collect();
            ViewData {
                sigmas: own.iter().map(|s| s * s).collect(),
                ..c.clone()
            }
        })
        .collect();
    let mean_own2 = {
        let v: Vec<f64> = data.iter().flat_map(|d| d.sigmas.iter().copied()).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let model2 = (s2 - mean_own2).max(0.0);
    let data: Vec<ViewData> = data
        .into_iter()
        .map(|d| ViewData {
            sigmas: d.sigmas.iter().map(|v2| (v2 + model2).sqrt()).collect(),
            ..d
        })
        .collect();
    // A model's fit to all the views: from the equal-weight solution when it is of that
    // model (a few iterations), else from the closed form.
    let full_fit = |m: Fitted| {
        if m == rejection_model {
            refit(&data, target, m, Loss::Squared, &plain.x)
        } else {
            fit(&data, target, centre, scale, m)
        }
    };
    // The model: given, or the one that predicts held-out views best.
    let (model, cross_validation, candidates, Fit { x, report }) = match config.model {
        ModelChoice::Fixed(m) => {
            let m = fitted(m);
            let f = full_fit(m)?;
            let cv = if config.cross_validate && data.len() > MIN_VIEWS {
                Some(cross_validate(&data, target, m, &f.x)?)
            } else {
                None
            };
            (m, cv, Vec::new(), f)
        }
        ModelChoice::Auto => {
            if data.len() <= MIN_VIEWS {
                return Err(CameraError::NotEnoughViews {
                    needed: MIN_VIEWS + 1,
                    got: data.len(),
                });
            }
            let mut all = Vec::new();
            let mut fits = Vec::new();
            for m in DistortionModel::ALL {
                let m = fitted(m);
                // A model the views cannot determine is no candidate.
                let Ok(f) = full_fit(m) else { continue };
                if let Ok(cv) = cross_validate(&data, target, m, &f.x) {
                    all.push(cv);
                    fits.push(f);
                }
            }
            let mut best: Option<usize> = None;
            for (i, cv) in all.iter().enumerate() {
                if best
                    .is_none_or(|b| cv.heldout_rms_px < all[b].heldout_rms_px * (1.0 - MODEL_GAIN))
                {
                    best = Some(i);
                }
            }
            let Some(best) = best else {
                return Err(CameraError::Degenerate {
                    reason: "no model could be cross-validated".into(),
                });
            };
            let cv = all[best].clone();
            (fitted(cv.model), Some(cv), all, fits.swap_remove(best))
        }
    };
    let bundle = Bundle::new(&data, &target.points, target.radius, model);
    let x = &x;
    let camera = camera_of(x.as_slice(), model)?.with_image_size(w, h);
    let full = report.covariance()?;
    let fit_covariance = full.intrinsics.clone();
    // The fit's covariance assumes independent centre errors. On real photos they are
    // correlated within a view (the print, the lens), and the leave-one-view-out spread
    // shows it: ViSP's photos give a jackknife sigma(fx) twice the fit's. The covariance
    // is scaled by the mean ratio of the jackknife's to the fit's variances over fx, fy,
    // cx, cy when that exceeds 1.
    let inflation = cross_validation.as_ref().map_or(1.0, |cv| {
        let ratios: Vec<f64> = (0..INTRINSIC_BASE)
            .filter(|&i| fit_covariance[(i, i)] > 0.0)
            .map(|i| cv.jackknife_std[i].powi(2) / fit_covariance[(i, i)])
            .collect();
        (ratios.iter().sum::<f64>() / ratios.len().max(1) as f64).max(1.0)
    });
    let covariance = &fit_covariance * inflation;
    let points: usize = data.iter().map(|d| d.indices.len()).sum();
    // The residuals in px (the fit's are in units of each centre's noise).
    let sigma_rows: Vec<f64> = data
        .iter()
        .flat_map(|d| d.sigmas.iter().flat_map(|s| [*s, *s]))
        .collect();
    let px: Vec<f64> = report
        .residuals
        .iter()
        .zip(&sigma_rows)
        .map(|(r, s)| r * s)
        .collect();
    let ss: f64 = px.iter().map(|r| r * r).sum();
    let mut reports: Vec<ViewReport> = views
        .iter()
        .zip(&errors)
        .map(|(v, e)| ViewReport {
            used: false,
            error: e.clone(),
            identified: v.as_ref().map(|d| d.indices.clone()).unwrap_or_default(),
            centres: v.as_ref().map(|d| d.pixels.clone()).unwrap_or_default(),
            residuals_px: Vec::new(),
            outliers: Vec::new(),
            outlier_view: false,
            rms_px: 0.0,
            camera_from_target: None,
            ambiguous: false,
            pose_covariance: None,
            intrinsics_pose_covariance: None,
        })
        .collect();
    for v in outlier_views {
        reports[v].outlier_view = true;
    }
    let mut at = 0;
    for (k, &v) in used.iter().enumerate() {
        let n = 2 * data[k].indices.len();
        let vss: f64 = px[at..at + n].iter().map(|r| r * r).sum();
        at += n;
        reports[v].used = true;
        reports[v].outliers = outliers[k].clone();
        reports[v].rms_px = (vss / (n / 2) as f64).sqrt();
        reports[v].camera_from_target = Some(bundle.pose(x, k));
        reports[v].ambiguous = ambiguous[v];
        if let Ok(d) = &views[v] {
            reports[v].residuals_px =
                crate::pose_only::residuals(&camera, &bundle.pose(x, k), d, target)?;
        }
        reports[v].pose_covariance = Some(full.poses[k] * inflation);
        reports[v].intrinsics_pose_covariance = Some(&full.cross[k] * inflation);
    }
    Ok(CameraCalibration {
        camera,
        model: model.model,
        skew: model.skew,
        cross_validation,
        candidates,
        rms_px: (ss / points as f64).sqrt(),
        covariance,
        fit_covariance,
        variance_inflation: inflation,
        views: reports,
        iterations: report.iterations,
    })
}
