//! Camera calibration at the known calibration pose (Neumayr et al. 2011, sec. 4.2):
//! `ff_from_image` from one image of the LED plate.

use nalgebra::{Point2, SMatrix};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::{Homography, MlConfig, harker, refine_ml};
use spotcal_spots::Spot;

use crate::PlanarPose;
use crate::contour_refine::{ContourRefineConfig, LedContour, refine_on_contours};
use crate::identify::{self, IdentifyConfig, Match, Observation, ViewModel};
use crate::layout::LedLayout;
use crate::{PlanarError, Result};

/// How `ff_from_image` is estimated after the Harker-O'Leary closed form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CalibrationMethod {
    /// The closed form on the blob centres only.
    ClosedForm,
    /// Maximum likelihood on the blob centres (image reprojection error), each centre
    /// modelled as the centre of its disc's image (the perspective bias). The default: on
    /// noise-free renders by an exact second renderer its pose error is 0.01-0.04 um
    /// where the contour method's is 1-3 um (`docs/planar.md`).
    CentreMl,
    /// Neumayr eqs. 17-21: the LEDs' sub-pixel contours fitted to the known circles, as
    /// in the paper. Its edge model (a half-level contour at one offset from the circle)
    /// does not describe a small blurred disc exactly: 1-3 um of deterministic error at
    /// the paper's scale.
    Contours,
    /// The plate's pose in front of the given camera (PnP on the blob centres, 6
    /// parameters instead of the homography's 8). Used whenever fewer than 5 LEDs are
    /// identified and a camera is known: the centres of 4 LEDs fit any homography
    /// exactly, and a homography from 4 contours rests on their shape alone.
    CameraPose,
}

/// Calibration options. Build by value; defaults: `CentreMl`, no camera model, the
/// default [`IdentifyConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Estimator after the closed form.
    pub method: CalibrationMethod,
    /// Known intrinsics and distortion: centres and contours are undistorted first, and
    /// the identification's view model becomes the camera's (a 4-LED plate can then be
    /// verified: its pose has 6 parameters, a homography 8).
    pub camera: Option<Camera>,
    /// How the spots are identified (handedness, image frame, model tolerance).
    pub identify: IdentifyConfig,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            method: CalibrationMethod::CentreMl,
            camera: None,
            identify: IdentifyConfig::default(),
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
    /// Set the identification options.
    pub fn identify(mut self, i: IdentifyConfig) -> Self {
        self.identify = i;
        self
    }
}

/// Fallback standard deviation of a spot centre without one, px.
pub(crate) const FALLBACK_SIGMA_PX: f64 = 0.05;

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
    let obs: Vec<Observation> = spots
        .iter()
        .zip(&centres)
        .map(|(s, c)| Observation::from_spot(s, *c, FALLBACK_SIGMA_PX))
        .collect();
    let mut id_config = config.identify;
    if let (Some(cam), ViewModel::Homography) = (&config.camera, id_config.model) {
        id_config.model = ViewModel::Camera(cam.intrinsics);
    }
    let id = identify::in_image(&obs, layout, &id_config)?;
    let ee = layout.positions();
    let img: Vec<_> = id.matches.iter().map(|m| centres[m.spot]).collect();
    let ff: Vec<_> = id.matches.iter().map(|m| pose.apply(&ee[m.led])).collect();
    let closed = harker(&img, &ff)?;
    // The centres' noise when the fit leaves no redundancy to estimate it from.
    let sigma_px = {
        let mut s: Vec<f64> = id
            .matches
            .iter()
            .map(|m| identify::effective_sigma(&obs[m.spot]))
            .collect();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let method = match (&config.camera, img.len()) {
        (Some(_), n) if n < 5 => CalibrationMethod::CameraPose,
        _ => config.method,
    };
    // The image points the map is fitted to (bias-corrected centres for `CentreMl`).
    let mut img_model = img.clone();
    let (ff_from_image, covariance, radius_offset) = match method {
        CalibrationMethod::ClosedForm => (closed, None, None),
        CalibrationMethod::CentreMl => {
            let ml = if img.len() > 4 {
                MlConfig::default()
            } else {
                MlConfig::default().pixel_sigma(sigma_px)
            };
            let mut est = refine_ml(&closed, &img, &ff, &ml)?;
            // The centres are the images' centres of the discs, not the images of their
            // centres: off by the perspective bias, about f (R/Z)^2 sin(2 tilt) / 2 px.
            // Fit the map to centres corrected by the bias the current map predicts; it
            // varies slowly with the map, so two rounds leave nothing measurable.
            for _ in 0..2 {
                let corrected = identify::unbiased(
                    &img,
                    &ff,
                    est.homography.image_from_plane(),
                    layout.radius(),
                )
                .ok_or_else(|| PlanarError::Degenerate {
                    reason: "an LED's disc has no image".into(),
                })?;
                est = refine_ml(&est.homography, &corrected, &ff, &ml)?;
                img_model = corrected;
            }
            // The covariance's noise: the centres' own, or the residuals' when larger (a
            // model error the centres' noise does not hold). The residuals alone are no
            // estimate with 5-6 LEDs: 2-4 degrees of freedom, and a plate whose residual
            // happened to be a sixth of its noise got a pose 7 of its sigmas off.
            if img.len() > 4 {
                let ss: f64 = img_model
                    .iter()
                    .zip(&ff)
                    .filter_map(|(p, x)| est.homography.to_image(x).map(|q| (q - p).norm_squared()))
                    .sum();
                let residual_sigma = (ss / (2 * img.len() - 8) as f64).sqrt();
                // The centres' noise alone (no systematic allowance: that is the
                // identification's).
                let mut noise: Vec<f64> = id.matches.iter().map(|m| obs[m.spot].sigma).collect();
                noise.sort_by(f64::total_cmp);
                let sigma = noise[noise.len() / 2].max(residual_sigma);
                est = refine_ml(&est.homography, &img_model, &ff, &ml.pixel_sigma(sigma))?;
            }
            let cov = est.covariance.as_ref().map(|c| c.plane_from_image());
            (est.homography, cov, None)
        }
        CalibrationMethod::CameraPose => {
            // Only reached with a camera (see `method` above).
            let cam = config.camera.ok_or_else(|| PlanarError::Invalid {
                name: "method",
                reason: "camera_pose needs a camera".into(),
            })?;
            let (h, cov) = camera_pose_homography(&cam, &img, &ff, sigma_px)?;
            (h, Some(cov), None)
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
    for (p, x) in img_model.iter().zip(&ff) {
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
        method,
        covariance,
        radius_offset,
        camera: config.camera,
        ambiguous: id.ambiguous,
    })
}

/// `ff_from_image` of the plate's pose by PnP (undistorted centres, the camera's
/// intrinsics), and the 8x8 covariance of its entries propagated from the pose's
/// covariance at the known centre noise (central differences of the entries).
fn camera_pose_homography(
    cam: &Camera,
    img: &[Point2<f64>],
    ff: &[Point2<f64>],
    sigma_px: f64,
) -> Result<(Homography, SMatrix<f64, 8, 8>)> {
    use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
    use spotcal_geometry::camera::Distortion;
    use spotcal_geometry::pnp::{PnpConfig, solve_pnp};
    let pinhole = Camera::new(cam.intrinsics, Distortion::none());
    let object: Vec<Point3<f64>> = ff.iter().map(|p| Point3::new(p.x, p.y, 0.0)).collect();
    let sol = solve_pnp(
        &pinhole,
        &object,
        img,
        &PnpConfig::default().pixel_sigma(sigma_px),
    )?;
    let k = cam.intrinsics.matrix();
    let entries = |pose: &Isometry3<f64>| -> Option<[f64; 8]> {
        let r = pose.rotation.to_rotation_matrix();
        let m = k * Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            pose.translation.vector,
        ]);
        let g = m.try_inverse()?;
        let g = g / g[(2, 2)];
        Some([
            g[(0, 0)],
            g[(0, 1)],
            g[(0, 2)],
            g[(1, 0)],
            g[(1, 1)],
            g[(1, 2)],
            g[(2, 0)],
            g[(2, 1)],
        ])
    };
    let pose = sol.camera_from_object;
    let singular = || PlanarError::Degenerate {
        reason: "the plate's pose gives a singular homography".into(),
    };
    let e0 = entries(&pose).ok_or_else(singular)?;
    // d entries / d (w, t): w the rotation increment on the right (the PnP covariance's).
    let mut jac = SMatrix::<f64, 8, 6>::zeros();
    for c in 0..6 {
        let step = if c < 3 {
            1e-7
        } else {
            1e-6 * pose.translation.vector.norm().max(1.0)
        };
        let moved = |sgn: f64| {
            let mut d = [0.0; 6];
            d[c] = sgn * step;
            Isometry3::from_parts(
                Translation3::from(pose.translation.vector + Vector3::new(d[3], d[4], d[5])),
                pose.rotation * UnitQuaternion::from_scaled_axis(Vector3::new(d[0], d[1], d[2])),
            )
        };
        let (ep, em) = (
            entries(&moved(1.0)).ok_or_else(singular)?,
            entries(&moved(-1.0)).ok_or_else(singular)?,
        );
        for r in 0..8 {
            jac[(r, c)] = (ep[r] - em[r]) / (2.0 * step);
        }
    }
    let cov = jac * sol.covariance * jac.transpose();
    let g = Matrix3::new(e0[0], e0[1], e0[2], e0[3], e0[4], e0[5], e0[6], e0[7], 1.0);
    Ok((Homography::from_plane_from_image(g)?, cov))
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
