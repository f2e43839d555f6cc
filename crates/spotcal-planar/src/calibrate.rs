//! Camera calibration at the known calibration pose (Neumayr et al. 2011, sec. 4.2):
//! `ff_from_image` from one image of the LED plate, or from several at known poses.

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
    /// Per calibration image, what it contributed ([`calibrate_views`]); empty for a
    /// calibration rebuilt from stored parts.
    pub views: Vec<ViewReport>,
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
            views: Vec::new(),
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
/// may be present); at least 4 must be found. [`calibrate_views`] takes several images.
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
    calibrate_views(&[CalibrationView { spots, pose }], layout, config)
}

/// One calibration image: its spots and the EE's known pose in FF.
#[derive(Debug, Clone, Copy)]
pub struct CalibrationView<'a> {
    /// The image's spots.
    pub spots: &'a [Spot],
    /// The pose `ff_from_ee` at which it was taken.
    pub pose: PlanarPose,
}

/// What one calibration image contributed (see [`Calibration::views`]).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ViewReport {
    /// The image's pose.
    pub pose: PlanarPose,
    /// Ids of its LEDs used.
    pub identified: Vec<String>,
    /// RMS distance between its LEDs' centres and their positions predicted by the
    /// calibration, px.
    pub rms_px: f64,
}

/// An image's identified LEDs.
struct Identified {
    /// Undistorted centres of all its spots.
    centres: Vec<Point2<f64>>,
    obs: Vec<Observation>,
    matches: Vec<Match>,
    ambiguous: bool,
    /// The matches that enter the pooled fit: all but those an earlier image already
    /// holds (the same image listed twice adds no information).
    pooled: Vec<Match>,
}

fn identify_view(
    spots: &[Spot],
    layout: &LedLayout,
    config: &CalibrationConfig,
) -> Result<Identified> {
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
    Ok(Identified {
        centres,
        obs,
        pooled: id.matches.clone(),
        matches: id.matches,
        ambiguous: id.ambiguous,
    })
}

/// The matches of an image relabelled by a layout symmetry's permutation (`None`: as
/// identified).
fn relabelled(matches: &[Match], perm: Option<&[usize]>) -> Vec<Match> {
    let mut out: Vec<Match> = matches
        .iter()
        .map(|m| Match {
            led: perm.map_or(m.led, |p| p[m.led]),
            spot: m.spot,
        })
        .collect();
    out.sort();
    out
}

/// How badly an image's LEDs, labelled by `matches`, fit `image_from_ff`: the sum of
/// squared residuals over the squared noise.
fn misfit(
    view: &Identified,
    matches: &[Match],
    pose: &PlanarPose,
    ee: &[Point2<f64>],
    image_from_ff: &Homography,
) -> f64 {
    matches
        .iter()
        .map(|m| {
            let sigma = identify::effective_sigma(&view.obs[m.spot]);
            image_from_ff
                .to_image(&pose.apply(&ee[m.led]))
                .map_or(f64::INFINITY, |q| {
                    (q - view.centres[m.spot]).norm_squared() / (sigma * sigma)
                })
        })
        .sum()
}

/// A chi-square lead (in units of the centres' variance) by which the best labelling of
/// several images of a symmetric layout must beat every other before it is taken as
/// resolving the symmetry: 100 is a 10-sigma difference.
const SYMMETRY_LEAD: f64 = 100.0;

/// Label the images of a symmetric layout consistently. Each image alone is identified
/// only up to the layout's symmetries; known poses break them unless every relative pose
/// commutes with the symmetry: only the true labelling puts every image's LEDs on one map.
/// For each labelling of the first image, each later image takes the labelling that fits
/// the first image's map best; the first image's labelling with the lowest total wins.
/// Returns whether the result is still ambiguous (another labelling fits within
/// [`SYMMETRY_LEAD`]).
fn label_consistently(
    ids: &mut [Identified],
    views: &[CalibrationView<'_>],
    layout: &LedLayout,
) -> Result<bool> {
    let ee = layout.positions();
    let symmetries = layout.symmetries();
    let perms: Vec<Option<&[usize]>> = std::iter::once(None)
        .chain(symmetries.iter().map(|s| Some(s.permutation.as_slice())))
        .collect();
    // Per labelling of the first image: the total misfit and each image's labelling.
    let mut options: Vec<(f64, Vec<Vec<Match>>)> = Vec::with_capacity(perms.len());
    for p0 in &perms {
        let first = relabelled(&ids[0].matches, *p0);
        let (img, ff): (Vec<_>, Vec<_>) = first
            .iter()
            .map(|m| (ids[0].centres[m.spot], views[0].pose.apply(&ee[m.led])))
            .unzip();
        let h0 = harker(&img, &ff).map_err(|e| in_view(0, views.len(), e.into()))?;
        let mut total = 0.0;
        let mut labels = vec![first];
        for (id, v) in ids.iter().zip(views).skip(1) {
            let (cost, best) = perms
                .iter()
                .map(|p| {
                    let m = relabelled(&id.matches, *p);
                    (misfit(id, &m, &v.pose, &ee, &h0), m)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((f64::INFINITY, id.matches.clone()));
            total += cost;
            labels.push(best);
        }
        options.push((total, labels));
    }
    options.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ambiguous = options
        .get(1)
        .is_some_and(|second| second.0 < options[0].0 + SYMMETRY_LEAD);
    if let Some((_, labels)) = options.into_iter().next() {
        for (id, m) in ids.iter_mut().zip(labels) {
            id.matches = m;
        }
    }
    Ok(ambiguous)
}

/// Keep out of the pool each point that repeats an earlier image's exactly (the same
/// centre at the same FF position): an image listed twice, or a pose whose image
/// coincides with another's.
fn drop_repeats(ids: &mut [Identified], views: &[CalibrationView<'_>], ee: &[Point2<f64>]) {
    let mut seen: std::collections::HashMap<(u64, u64), Point2<f64>> =
        std::collections::HashMap::new();
    for (id, v) in ids.iter_mut().zip(views) {
        let mut pooled = Vec::with_capacity(id.matches.len());
        for m in &id.matches {
            let c = id.centres[m.spot];
            let x = v.pose.apply(&ee[m.led]);
            let key = (c.x.to_bits(), c.y.to_bits());
            match seen.get(&key) {
                Some(y) if (y - x).norm() <= 1e-9 * (1.0 + x.coords.norm()) => {}
                _ => {
                    seen.insert(key, x);
                    pooled.push(*m);
                }
            }
        }
        id.pooled = pooled;
    }
}

fn in_view(view: usize, n: usize, e: PlanarError) -> PlanarError {
    if n == 1 {
        e
    } else {
        PlanarError::InView {
            view,
            source: Box::new(e),
        }
    }
}

/// The map, its covariance, and the bias-corrected centres it was fitted to.
type MlFit = (Homography, Option<SMatrix<f64, 8, 8>>, Vec<Point2<f64>>);

/// Maximum likelihood on the centres modelled as disc-image centres (see
/// [`CalibrationMethod::CentreMl`]): the map, its covariance, and the bias-corrected
/// centres it was fitted to.
fn centre_ml(
    start: &Homography,
    img: &[Point2<f64>],
    ff: &[Point2<f64>],
    noise: &[f64],
    sigma_px: f64,
    radius: f64,
) -> Result<MlFit> {
    let ml = if img.len() > 4 {
        MlConfig::default()
    } else {
        MlConfig::default().pixel_sigma(sigma_px)
    };
    let mut est = refine_ml(start, img, ff, &ml)?;
    let mut img_model = img.to_vec();
    // The centres are the images' centres of the discs, not the images of their
    // centres: off by the perspective bias, about f (R/Z)^2 sin(2 tilt) / 2 px. Fit the
    // map to centres corrected by the bias the current map predicts; it varies slowly
    // with the map, so two rounds leave nothing measurable.
    for _ in 0..2 {
        let corrected = identify::unbiased(img, ff, est.homography.image_from_plane(), radius)
            .ok_or_else(|| PlanarError::Degenerate {
                reason: "an LED's disc has no image".into(),
            })?;
        est = refine_ml(&est.homography, &corrected, ff, &ml)?;
        img_model = corrected;
    }
    // The covariance's noise: the centres' own, or the residuals' when larger (a model
    // error the centres' noise does not hold). The residuals alone are no estimate with
    // 5-6 LEDs: 2-4 degrees of freedom, and a plate whose residual happened to be a sixth
    // of its noise got a pose 7 of its sigmas off.
    if img.len() > 4 {
        let ss: f64 = img_model
            .iter()
            .zip(ff)
            .filter_map(|(p, x)| est.homography.to_image(x).map(|q| (q - p).norm_squared()))
            .sum();
        let residual_sigma = (ss / (2 * img.len() - 8) as f64).sqrt();
        let mut noise = noise.to_vec();
        noise.sort_by(f64::total_cmp);
        let sigma = noise[noise.len() / 2].max(residual_sigma);
        est = refine_ml(&est.homography, &img_model, ff, &ml.pixel_sigma(sigma))?;
    }
    let cov = est.covariance.as_ref().map(|c| c.plane_from_image());
    Ok((est.homography, cov, img_model))
}

/// How far, in units of its own centre noise, a calibration image's RMS residual may lie
/// from the map all images fit before it is refused as inconsistent with the others. The
/// RMS of n >= 4 centres at their noise exceeds 5 sigma with probability below 1e-12.
const VIEW_CONSISTENCY: f64 = 5.0;

/// Calibrate from several images of the plate, each at its known pose (beyond the paper:
/// the pooled LEDs determine the map better than one image's, and poses spread over the
/// workspace constrain its perspective part). Each image is identified on its own; a
/// symmetric layout's images are then labelled so that they fit one map, which known
/// poses allow only for the true labelling unless every relative pose commutes with the
/// symmetry (the result's `ambiguous` says which). The map is then fitted to every image's LEDs
/// at once by the configured method, and an image whose LEDs do not fit the map the
/// others make (a wrong pose, or lens distortion the map cannot absorb) is refused
/// rather than averaged in. `pose` of the result is the first image's.
///
/// # Errors
/// [`PlanarError::InView`] names the image (its index) where one failed; no images is
/// [`PlanarError::NotEnoughLeds`].
///
/// # Example
///
/// ```
/// use spotcal_planar::{CalibrationConfig, CalibrationView, Led, LedLayout, PlanarPose};
/// use spotcal_planar::{calibrate_views, measure};
/// use spotcal_planar::nalgebra::{Matrix3, Point2};
/// use spotcal_render::{PlaneDisc, SpotScene, render};
/// use spotcal_spots::{Detector, DetectorConfig, FrameView, Spot};
/// use rand::SeedableRng;
///
/// let leds = [(0.0, 0.0), (50.0, 5.0), (10.0, 40.0), (45.0, 62.0), (-30.0, 35.0), (70.0, 38.0)]
///     .iter()
///     .enumerate()
///     .map(|(i, &(x, y))| Led { id: format!("V{}", i + 1), position: Point2::new(x, y) })
///     .collect();
/// let layout = LedLayout::new(3.0, leds)?;
/// let image_from_ff = Matrix3::new(2.5, 0.1, 400.0, -0.05, 2.4, -1350.0, 0.0, 0.0002, 1.0);
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let mut shoot = |pose: &PlanarPose| -> Vec<Spot> {
///     let mut scene = SpotScene::new(1024, 768).image_from_plane(image_from_ff);
///     for l in layout.leds() {
///         let centre = pose.apply(&l.position);
///         scene = scene.plane_disc(PlaneDisc { centre, radius: 3.0, amplitude: 200.0 });
///     }
///     let px: Vec<u8> = render(&scene, &mut rng).unwrap().iter().map(|&v| v as u8).collect();
///     let view = FrameView::new(&px, 1024, 768).unwrap();
///     Detector::new(DetectorConfig::default()).unwrap().detect_view(&view).unwrap()
/// };
///
/// // Three calibration images at known poses.
/// let poses = [(0.0, 690.0, 0.0), (-40.0, 700.0, 0.6), (35.0, 680.0, -0.4)]
///     .map(|(a, b, phi)| PlanarPose::new(a, b, phi).unwrap());
/// let spots: Vec<Vec<Spot>> = poses.iter().map(&mut shoot).collect();
/// let views: Vec<CalibrationView> =
///     spots.iter().zip(&poses).map(|(s, &pose)| CalibrationView { spots: s, pose }).collect();
/// let cal = calibrate_views(&views, &layout, &CalibrationConfig::default())?;
/// assert_eq!(cal.views.len(), 3);
///
/// let truth = PlanarPose::new(-12.5, 701.0, 0.25)?;
/// let m = measure(&shoot(&truth), &cal, 0.01)?;
/// assert!((m.pose.a - truth.a).abs() < 5.0 * m.std()[0]);
/// # Ok::<(), spotcal_planar::PlanarError>(())
/// ```
pub fn calibrate_views(
    views: &[CalibrationView<'_>],
    layout: &LedLayout,
    config: &CalibrationConfig,
) -> Result<Calibration> {
    let n_views = views.len();
    let Some(first) = views.first() else {
        return Err(PlanarError::NotEnoughLeds { needed: 4, got: 0 });
    };
    let mut ids: Vec<Identified> = views
        .iter()
        .enumerate()
        .map(|(k, v)| identify_view(v.spots, layout, config).map_err(|e| in_view(k, n_views, e)))
        .collect::<Result<_>>()?;
    let ee = layout.positions();
    let ambiguous = if n_views > 1 && !layout.symmetries().is_empty() {
        label_consistently(&mut ids, views, layout)?
    } else {
        ids[0].ambiguous
    };
    if n_views > 1 {
        drop_repeats(&mut ids, views, &ee);
    }
    let points = |id: &Identified, pose: &PlanarPose| -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
        id.pooled
            .iter()
            .map(|m| (id.centres[m.spot], pose.apply(&ee[m.led])))
            .unzip()
    };
    // The pooled correspondences, and which image each came from.
    let (mut img, mut ff, mut owner) = (Vec::new(), Vec::new(), Vec::new());
    for (k, (id, v)) in ids.iter().zip(views).enumerate() {
        let (i, f) = points(id, &v.pose);
        owner.extend(std::iter::repeat_n(k, i.len()));
        img.extend(i);
        ff.extend(f);
    }
    let matched_obs = || {
        ids.iter()
            .flat_map(|id| id.pooled.iter().map(move |m| &id.obs[m.spot]))
    };
    let closed = harker(&img, &ff)?;
    // The centres' noise when the fit leaves no redundancy to estimate it from.
    let sigma_px = {
        let mut s: Vec<f64> = matched_obs().map(identify::effective_sigma).collect();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    // The centres' noise alone (no systematic allowance: that is the identification's).
    let noise: Vec<f64> = matched_obs().map(|o| o.sigma).collect();
    // Fewer than 5 distinct FF positions do not check a homography (one pose taken
    // twice adds no geometry); counting stops at 5.
    let distinct = {
        let mut d: Vec<Point2<f64>> = Vec::with_capacity(5);
        for x in &ff {
            if d.len() >= 5 {
                break;
            }
            if !d.iter().any(|y| (y - x).norm() < 1e-6) {
                d.push(*x);
            }
        }
        d.len()
    };
    let method = match (&config.camera, distinct) {
        (Some(_), n) if n < 5 => CalibrationMethod::CameraPose,
        _ => config.method,
    };
    let radius = layout.radius();
    // The image points the map is fitted to (bias-corrected centres for `CentreMl`).
    let mut img_model = img.clone();
    let (ff_from_image, covariance, radius_offset) = match method {
        CalibrationMethod::ClosedForm => (closed, None, None),
        CalibrationMethod::CentreMl => {
            let (h, cov, corrected) = centre_ml(&closed, &img, &ff, &noise, sigma_px, radius)?;
            img_model = corrected;
            (h, cov, None)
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
            let mut leds = Vec::new();
            for (id, v) in ids.iter().zip(views) {
                let (_, f) = points(id, &v.pose);
                leds.extend(contours_of(v.spots, &id.pooled, &f, &config.camera)?);
            }
            let r = refine_on_contours(&closed, &leds, radius, &ContourRefineConfig::default())?;
            (r.homography, r.covariance, Some(r.radius_offset))
        }
    };
    if n_views > 1 {
        check_views(&ids, views, layout, config)?;
    }
    let to_infinity = || PlanarError::Degenerate {
        reason: "an LED maps to infinity".into(),
    };
    let (mut ss_mm, mut ss_px) = (0.0, 0.0);
    let mut view_ss = vec![0.0; n_views];
    for ((p, x), &k) in img_model.iter().zip(&ff).zip(&owner) {
        let q = ff_from_image.to_plane(p).ok_or_else(to_infinity)?;
        let r = ff_from_image.to_image(x).ok_or_else(to_infinity)?;
        ss_mm += (q - x).norm_squared();
        ss_px += (r - p).norm_squared();
        view_ss[k] += (r - p).norm_squared();
    }
    let k = img.len() as f64;
    let id_of = |m: &Match| layout.leds()[m.led].id.clone();
    let mut identified: Vec<String> = Vec::new();
    for m in ids.iter().flat_map(|id| id.matches.iter()) {
        let id = id_of(m);
        if !identified.contains(&id) {
            identified.push(id);
        }
    }
    let reports = ids
        .iter()
        .zip(views)
        .zip(&view_ss)
        .map(|((id, v), ss)| ViewReport {
            pose: v.pose,
            identified: id.matches.iter().map(id_of).collect(),
            rms_px: (ss / id.matches.len() as f64).sqrt(),
        })
        .collect();
    Ok(Calibration {
        ff_from_image,
        layout: layout.clone(),
        pose: first.pose,
        identified,
        rms_mm: (ss_mm / k).sqrt(),
        rms_px: (ss_px / k).sqrt(),
        method,
        covariance,
        radius_offset,
        camera: config.camera,
        ambiguous,
        views: reports,
    })
}

/// One calibration image's correspondences for the consistency check.
struct ViewPoints {
    img: Vec<Point2<f64>>,
    ff: Vec<Point2<f64>>,
    /// The centres' noise alone, and with the systematic allowance.
    noise: Vec<f64>,
    sigma: f64,
}

/// Each of `subset`'s views' RMS residual per axis against the map fitted (centre ML) to
/// the subset's pooled centres, in units of its noise.
fn misfits(views: &[ViewPoints], subset: &[usize], radius: f64) -> Result<Vec<(usize, f64, f64)>> {
    let pick = |f: &dyn Fn(&ViewPoints) -> &[Point2<f64>]| -> Vec<Point2<f64>> {
        subset
            .iter()
            .flat_map(|&k| f(&views[k]).iter().copied())
            .collect()
    };
    let img = pick(&|v| &v.img);
    let ff = pick(&|v| &v.ff);
    let noise: Vec<f64> = subset
        .iter()
        .flat_map(|&k| views[k].noise.iter().copied())
        .collect();
    let mut sig: Vec<f64> = subset.iter().map(|&k| views[k].sigma).collect();
    sig.sort_by(f64::total_cmp);
    let closed = harker(&img, &ff)?;
    let (h, _, img_model) = centre_ml(&closed, &img, &ff, &noise, sig[sig.len() / 2], radius)?;
    let mut out = Vec::with_capacity(subset.len());
    let mut at = 0;
    for &k in subset {
        let n = views[k].img.len();
        let mut ss = 0.0;
        for (p, x) in img_model[at..at + n].iter().zip(&ff[at..at + n]) {
            let q = h.to_image(x).ok_or_else(|| PlanarError::Degenerate {
                reason: "an LED maps to infinity".into(),
            })?;
            ss += (q - p).norm_squared() / 2.0;
        }
        at += n;
        let rms = (ss / n.max(1) as f64).sqrt();
        out.push((k, rms, rms / views[k].sigma));
    }
    Ok(out)
}

/// Refuse calibration images whose LEDs do not fit one map (centre ML, whatever the
/// method) within [`VIEW_CONSISTENCY`] times their noise. With three images or more, the
/// one whose removal leaves the others consistent is named; otherwise the worst.
fn check_views(
    ids: &[Identified],
    views: &[CalibrationView<'_>],
    layout: &LedLayout,
    config: &CalibrationConfig,
) -> Result<()> {
    let ee = layout.positions();
    let tolerance = config.identify.tolerance.unwrap_or(0.0);
    let points: Vec<ViewPoints> = ids
        .iter()
        .zip(views)
        .map(|(id, v)| {
            let mut s: Vec<f64> = id
                .matches
                .iter()
                .map(|m| identify::effective_sigma(&id.obs[m.spot]))
                .collect();
            s.sort_by(f64::total_cmp);
            ViewPoints {
                img: id.pooled.iter().map(|m| id.centres[m.spot]).collect(),
                ff: id.pooled.iter().map(|m| v.pose.apply(&ee[m.led])).collect(),
                noise: id.pooled.iter().map(|m| id.obs[m.spot].sigma).collect(),
                sigma: s[s.len() / 2].max(tolerance),
            }
        })
        .collect();
    let radius = layout.radius();
    let all: Vec<usize> = (0..views.len()).collect();
    let fits = misfits(&points, &all, radius)?;
    let worst = |f: &[(usize, f64, f64)]| {
        f.iter()
            .copied()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .unwrap_or((0, 0.0, 0.0))
    };
    let (mut culprit, mut rms, mut ratio) = worst(&fits);
    if ratio <= VIEW_CONSISTENCY {
        return Ok(());
    }
    if views.len() >= 3 {
        // The image whose removal leaves the others most consistent; its misfit against
        // the others' map.
        let mut best: Option<(usize, f64)> = None;
        for k in 0..views.len() {
            let rest: Vec<usize> = all.iter().copied().filter(|&i| i != k).collect();
            // The others alone may not determine a map (too few LEDs left): no verdict.
            let Ok(fits) = misfits(&points, &rest, radius) else {
                continue;
            };
            let (_, _, r) = worst(&fits);
            if best.is_none_or(|(_, b)| r < b) {
                best = Some((k, r));
            }
        }
        if let Some((k, r)) = best
            && r <= VIEW_CONSISTENCY
        {
            culprit = k;
            (_, rms, ratio) = fits[k];
        }
    }
    Err(PlanarError::InView {
        view: culprit,
        source: Box::new(PlanarError::ViewMismatch {
            rms_px: rms,
            noise_px: points[culprit].sigma,
            ratio,
        }),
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
