//! The calibration: targets identified in every view (verified, `spotcal_planar::
//! identify`), Zhang's closed form, then the bundle adjustment on bias-free features.

use nalgebra::{DMatrix, Isometry3, Point2};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::harker;
use spotcal_geometry::lsq::LevenbergMarquardt;
use spotcal_planar::identify::{self, IdentifyConfig, Observation};
use spotcal_spots::Spot;

use crate::bundle::{Bundle, ViewData};
use crate::model::{DistortionModel, INTRINSIC_BASE, camera_of};
use crate::target::Target;
use crate::{CameraError, Result, zhang};

/// Calibration options. Build by value; defaults: [`DistortionModel::K1K2`], the default
/// [`IdentifyConfig`], 0.05 px for spots without a centre uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// The distortion model.
    pub model: DistortionModel,
    /// How each view's circles are identified (handedness, tolerance).
    pub identify: IdentifyConfig,
    /// Standard deviation of a spot centre without one, px.
    pub fallback_sigma_px: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            model: DistortionModel::K1K2,
            identify: IdentifyConfig::default(),
            fallback_sigma_px: 0.05,
        }
    }
}

impl CalibrationConfig {
    /// Set the distortion model.
    pub fn model(mut self, m: DistortionModel) -> Self {
        self.model = m;
        self
    }
    /// Set the identification options.
    pub fn identify(mut self, i: IdentifyConfig) -> Self {
        self.identify = i;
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
    /// RMS distance between the detected centres and the model's, px.
    pub rms_px: f64,
    /// The target's pose in the camera frame.
    pub camera_from_target: Option<Isometry3<f64>>,
}

/// A camera calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CameraCalibration {
    /// Intrinsics and distortion (with the image size).
    pub camera: Camera,
    /// The model fitted.
    pub model: DistortionModel,
    /// RMS over all used points of the distance between detected and modelled centres, px.
    pub rms_px: f64,
    /// Covariance of (fx, fy, cx, cy, the model's coefficients), from the fit's
    /// residuals (`s^2 (J^T J)^-1`, the poses marginalised).
    pub covariance: DMatrix<f64>,
    /// Per view, in the order given.
    pub views: Vec<ViewReport>,
}

impl CameraCalibration {
    /// Standard deviations of (fx, fy, cx, cy, the model's coefficients).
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
    let layout = target.layout()?;
    let mut views = Vec::with_capacity(images.len());
    for spots in images {
        let obs: Vec<Observation> = spots
            .iter()
            .map(|s| Observation::from_spot(s, s.centre, config.fallback_sigma_px))
            .collect();
        views.push(
            identify::in_image(&obs, &layout, &config.identify)
                .map(|id| ViewData {
                    indices: id.matches.iter().map(|m| m.led).collect(),
                    pixels: id.matches.iter().map(|m| spots[m.spot].centre).collect(),
                })
                .map_err(|e| e.to_string()),
        );
    }
    calibrate_identified(&views, target, image_size, config)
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
        }));
    }
    calibrate_identified(&data, target, image_size, config)
}

fn calibrate_identified(
    views: &[std::result::Result<ViewData, String>],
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
    let mut homographies = Vec::new();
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
            Ok(hm) => {
                used.push(v);
                data.push(d.clone());
                homographies.push(*hm.image_from_plane());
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
    let k0 = zhang::intrinsics(&homographies, centre, scale)?;
    let kmat = nalgebra::Matrix3::new(k0[0], 0.0, k0[2], 0.0, k0[1], k0[3], 0.0, 0.0, 1.0);
    let poses: Vec<Isometry3<f64>> = homographies
        .iter()
        .map(|hm| zhang::pose(hm, &kmat))
        .collect::<Result<_>>()?;
    // Pinhole first (the closed form knows no distortion), then the model from there.
    let lm = LevenbergMarquardt::default();
    let pinhole = Bundle::new(
        &data,
        &target.points,
        target.radius,
        DistortionModel::Pinhole,
    );
    let r0 = lm.solve(&pinhole, pinhole.pack(&k0, &poses))?;
    let start_poses: Vec<Isometry3<f64>> = (0..data.len())
        .map(|v| pinhole.pose(&r0.params, v))
        .collect();
    let bundle = Bundle::new(&data, &target.points, target.radius, config.model);
    let mut intrinsics: Vec<f64> = r0.params.as_slice()[..INTRINSIC_BASE].to_vec();
    intrinsics.extend(std::iter::repeat_n(0.0, config.model.coefficients().len()));
    let report = lm.solve(&bundle, bundle.pack(&intrinsics, &start_poses))?;
    let x = &report.params;
    let camera = camera_of(x.as_slice(), config.model)?.with_image_size(w, h);
    let ni = bundle.intrinsic_count();
    let full = report.covariance()?;
    let covariance = full.view((0, 0), (ni, ni)).into_owned();
    let points: usize = data.iter().map(|d| d.indices.len()).sum();
    let ss: f64 = report.residuals.iter().map(|r| r * r).sum();
    let mut reports: Vec<ViewReport> = views
        .iter()
        .zip(&errors)
        .map(|(v, e)| ViewReport {
            used: false,
            error: e.clone(),
            identified: v.as_ref().map(|d| d.indices.clone()).unwrap_or_default(),
            rms_px: 0.0,
            camera_from_target: None,
        })
        .collect();
    let mut at = 0;
    for (k, &v) in used.iter().enumerate() {
        let n = 2 * data[k].indices.len();
        let vss: f64 = report.residuals.rows(at, n).iter().map(|r| r * r).sum();
        at += n;
        reports[v].used = true;
        reports[v].rms_px = (vss / (n / 2) as f64).sqrt();
        reports[v].camera_from_target = Some(bundle.pose(x, k));
    }
    Ok(CameraCalibration {
        camera,
        model: config.model,
        rms_px: (ss / points as f64).sqrt(),
        covariance,
        views: reports,
    })
}
