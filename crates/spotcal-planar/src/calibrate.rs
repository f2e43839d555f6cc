//! Camera calibration at the known calibration pose (Neumayr et al. 2011, sec. 4.2):
//! `ff_from_image` from one image of the LED plate.

use nalgebra::{Point2, SMatrix};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::{Homography, MlConfig, harker, refine_ml};
use spotcal_spots::Spot;

use crate::PlanarPose;
use crate::contour_refine::{ContourRefineConfig, LedContour, refine_on_contours};
use crate::identify::{self, Match};
use crate::layout::LedLayout;
use crate::{PlanarError, Result};

/// How `ff_from_image` is estimated after the Harker-O'Leary closed form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CalibrationMethod {
    /// The closed form on the blob centres only.
    ClosedForm,
    /// Maximum likelihood on the blob centres (image reprojection error).
    CentreMl,
    /// Neumayr eqs. 17-21: the LEDs' sub-pixel contours fitted to the known circles
    /// (free of the perspective bias of blob centres). The default.
    Contours,
}

/// Calibration options. Build by value; defaults: `Contours`, no camera model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Estimator after the closed form.
    pub method: CalibrationMethod,
    /// Known intrinsics and distortion: centres and contours are undistorted first.
    pub camera: Option<Camera>,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            method: CalibrationMethod::Contours,
            camera: None,
        }
    }
}

impl CalibrationConfig {
    /// Set the method.
    pub fn method(mut self, m: CalibrationMethod) -> Self {
        self.method = m;
        self
    }
    /// Use known intrinsics (undistort before the homography).
    pub fn camera(mut self, c: Camera) -> Self {
        self.camera = Some(c);
        self
    }
}

/// A camera calibration: the image-to-fixed-frame homography and what it was made from.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Calibration {
    /// Homogeneous (undistorted) pixels -> FF mm, and back.
    pub ff_from_image: Homography,
    /// The layout.
    pub layout: LedLayout,
    /// The calibration pose of the EE in FF.
    pub pose: PlanarPose,
    /// Ids of the LEDs used.
    pub identified: Vec<String>,
    /// RMS distance between each identified LED's detected centre mapped to FF and its
    /// FF position, mm.
    pub rms_mm: f64,
    /// RMS distance between each LED's FF position mapped to the image and its detected
    /// centre, px.
    pub rms_px: f64,
    /// The method used.
    pub method: CalibrationMethod,
    /// 8x8 covariance of the entries of `ff_from_image` (`[2][2] = 1`), when estimated.
    pub covariance: Option<SMatrix<f64, 8, 8>>,
    /// Contour method: the fitted shift of the half-level contours along their outward
    /// normals onto the disc edges, px (see `contour_refine`).
    pub radius_offset: Option<f64>,
    /// The camera model used for undistortion, if any.
    pub camera: Option<Camera>,
    /// The identification was ambiguous (symmetric layout): ids hold up to a symmetry.
    pub ambiguous: bool,
}

impl Calibration {
    /// Rebuild a calibration from stored parts (a calibration file); the residuals are
    /// taken as stored.
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        ff_from_image: Homography,
        layout: LedLayout,
        pose: PlanarPose,
        identified: Vec<String>,
        rms_mm: f64,
        rms_px: f64,
        method: CalibrationMethod,
        covariance: Option<SMatrix<f64, 8, 8>>,
        radius_offset: Option<f64>,
        camera: Option<Camera>,
    ) -> Result<Self> {
        for id in &identified {
            if layout.index_of(id).is_none() {
                return Err(PlanarError::UnknownId { id: id.clone() });
            }
        }
        Ok(Self {
            ff_from_image,
            ambiguous: !layout.symmetries().is_empty(),
            layout,
            pose,
            identified,
            rms_mm,
            rms_px,
            method,
            covariance,
            radius_offset,
            camera,
        })
    }
}

/// Undistort a pixel when a camera is given.
pub(crate) fn undistort(camera: &Option<Camera>, p: &Point2<f64>) -> Result<Point2<f64>> {
    match camera {
        Some(c) => Ok(c.undistort_pixel(p)?),
        None => Ok(*p),
    }
}

/// Calibrate from the spots of one image taken at the calibration pose `pose`.
/// LEDs are identified automatically (order unknown, some may be missing, stray spots
/// may be present); at least 4 must be found.
///
/// # Example
///
/// The [crate-level quick start](crate) renders a plate at a known pose, calibrates and measures a new pose.
pub fn calibrate(
    spots: &[Spot],
    layout: &LedLayout,
    pose: PlanarPose,
    config: &CalibrationConfig,
) -> Result<Calibration> {
    let centres: Vec<Point2<f64>> = spots
        .iter()
        .map(|s| undistort(&config.camera, &s.centre))
        .collect::<Result<_>>()?;
    let id = identify::in_image(&centres, layout, 4)?;
    let ee = layout.positions();
    let img: Vec<_> = id.matches.iter().map(|m| centres[m.spot]).collect();
    let ff: Vec<_> = id.matches.iter().map(|m| pose.apply(&ee[m.led])).collect();
    let closed = harker(&img, &ff)?;
    let (ff_from_image, covariance, radius_offset) = match config.method {
        CalibrationMethod::ClosedForm => (closed, None, None),
        CalibrationMethod::CentreMl => {
            let est = refine_ml(&closed, &img, &ff, &MlConfig::default())?;
            let cov = est.covariance.as_ref().map(|c| c.plane_from_image());
            (est.homography, cov, None)
        }
        CalibrationMethod::Contours => {
            let leds = contours_of(spots, &id.matches, &ff, &config.camera)?;
            let r = refine_on_contours(
                &closed,
                &leds,
                layout.radius(),
                &ContourRefineConfig::default(),
            )?;
            (r.homography, r.covariance, Some(r.radius_offset))
        }
    };
    let (mut ss_mm, mut ss_px) = (0.0, 0.0);
    for (p, x) in img.iter().zip(&ff) {
        let q = ff_from_image
            .to_plane(p)
            .ok_or_else(|| PlanarError::Degenerate {
                reason: "an LED maps to infinity".into(),
            })?;
        let r = ff_from_image
            .to_image(x)
            .ok_or_else(|| PlanarError::Degenerate {
                reason: "an LED maps to infinity".into(),
            })?;
        ss_mm += (q - x).norm_squared();
        ss_px += (r - p).norm_squared();
    }
    let k = img.len() as f64;
    Ok(Calibration {
        ff_from_image,
        layout: layout.clone(),
        pose,
        identified: id
            .matches
            .iter()
            .map(|m| layout.leds()[m.led].id.clone())
            .collect(),
        rms_mm: (ss_mm / k).sqrt(),
        rms_px: (ss_px / k).sqrt(),
        method: config.method,
        covariance,
        radius_offset,
        camera: config.camera,
        ambiguous: id.ambiguous,
    })
}

fn contours_of(
    spots: &[Spot],
    matches: &[Match],
    ff: &[Point2<f64>],
    camera: &Option<Camera>,
) -> Result<Vec<LedContour>> {
    matches
        .iter()
        .zip(ff)
        .map(|(m, x)| {
            let s = &spots[m.spot];
            let contour_px = s
                .contour
                .iter()
                .map(|p| undistort(camera, p))
                .collect::<Result<Vec<_>>>()?;
            Ok(LedContour {
                centre_ff: *x,
                contour_px,
                centre_px: Some(undistort(camera, &s.centre)?),
            })
        })
        .collect()
}
