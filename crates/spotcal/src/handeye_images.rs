//! Hand-eye calibration from images of a known target, for both setups: the pipeline
//! that joins `spotcal-camera` (identification, PnP with covariance, the circles' image
//! model) and `spotcal-handeye` (closed form, weighted refinement, pixel ML).
//!
//! 1. In each image the target is identified (verified) and its pose fitted by PnP on
//!    the bias-free circle centres, with its 6 x 6 covariance
//!    ([`spotcal_camera::fit_pose`]). A view that fails is kept out, with the reason.
//! 2. A symmetric target's pose holds only up to its symmetry; each ambiguous view's pose
//!    is chosen among the symmetric ones so that its motion relative to a reference view
//!    turns by the robot's angle (`AX = XB` keeps rotation angles). A view that this
//!    cannot decide is kept out, with the reason.
//! 3. The hand-eye closed form (Dornaika-Horaud or Park-Martin), then the refinement on
//!    the poses whitened by their covariances ([`spotcal_handeye::calibrate_weighted`]);
//!    a view whose pose disagrees with the others beyond its covariance (a wrong robot
//!    pose, a moved target) is kept out, with its Mahalanobis distance.
//! 4. The joint maximum-likelihood refinement on every detected centre of every used
//!    image ([`spotcal_handeye::axyb::refine_pixels`]), the robot poses as given.
//!
//! OpenCV's counterpart is `findCirclesGrid` + `solvePnP` per image, then
//! `calibrateHandEye` on the poses: no covariance, no weighting, no pixel refinement.

use spotcal_camera::{CalibrationConfig, Target, TargetPose, TargetView, fit_pose, identify_view};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::nalgebra::{
    Isometry3, Matrix3, Matrix6, Point2, Point3, SMatrix, Vector2, Vector6,
};
use spotcal_geometry::rotation::skew;
use spotcal_handeye::axyb::{PixelObservation, TargetProjection};
use spotcal_handeye::{HandEyeConfig, HandEyeError, HandEyePose, axxb, axyb};
use spotcal_spots::Spot;

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Setup {
    /// Camera fixed, target on the hand: `camera_from_target_i = camera_from_base *
    /// base_from_ee_i * ee_from_target`.
    EyeToHand,
    /// Camera on the hand, target fixed: `camera_from_target_i = ee_from_camera^-1 *
    /// base_from_ee_i^-1 * base_from_target`.
    EyeInHand,
}

/// One image: its spots and the robot's pose when it was taken.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    /// The spots detected in the image (polarity of the target).
    pub spots: &'a [Spot],
    /// The robot's pose of its end effector.
    pub base_from_ee: Isometry3<f64>,
}

/// Options. Build by value; defaults: the camera crate's identification and the
/// hand-eye defaults, views kept out beyond a Mahalanobis distance of
/// [`Self::max_pose_distance`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ImagesConfig {
    /// Identification (and the fallback centre sigma).
    pub camera: CalibrationConfig,
    /// Hand-eye options (iterations, rotation-spread threshold).
    pub handeye: HandEyeConfig,
    /// Largest accepted Mahalanobis distance (6 degrees of freedom, the variance factor
    /// of the others divided out) of a view's pose from the hand-eye prediction.
    /// Default 6 (a chi-square tail of 1e-5).
    pub max_pose_distance: f64,
}

impl Default for ImagesConfig {
    fn default() -> Self {
        Self {
            camera: CalibrationConfig::default(),
            handeye: HandEyeConfig::default(),
            max_pose_distance: 6.0,
        }
    }
}

impl ImagesConfig {
    /// Set the identification options.
    pub fn camera(mut self, c: CalibrationConfig) -> Self {
        self.camera = c;
        self
    }
    /// Set the hand-eye options.
    pub fn handeye(mut self, h: HandEyeConfig) -> Self {
        self.handeye = h;
        self
    }
    /// Set the largest accepted Mahalanobis distance of a view's pose.
    pub fn max_pose_distance(mut self, d: f64) -> Self {
        self.max_pose_distance = d;
        self
    }
}

/// What happened to one image.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ViewOutcome {
    /// The view took part in the calibration.
    pub used: bool,
    /// Why not, when it did not.
    pub reason: Option<String>,
    /// Circles identified.
    pub points: usize,
    /// The target's pose by PnP (after the symmetry was resolved).
    pub camera_from_target: Option<Isometry3<f64>>,
    /// Its covariance, right increments (rotation, then translation, target frame).
    pub pose_covariance: Option<Matrix6<f64>>,
    /// RMS of the detected centres against the PnP pose, px.
    pub pnp_rms_px: Option<f64>,
    /// RMS against the final calibration's prediction (robot pose and both transforms),
    /// px; for views kept out too, where they could be predicted.
    pub rms_px: Option<f64>,
    /// The identification held only up to the target's symmetry (resolved from the
    /// robot's motion when used).
    pub ambiguous: bool,
    /// The PnP pose against the calibration's prediction, `measured^-1 * predicted`:
    /// its rotation angle (rad) and translation (mm).
    pub pose_residual: Option<(f64, f64)>,
}

/// The result of [`calibrate_from_images`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ImagesCalibration {
    /// The setup.
    pub setup: Setup,
    /// The first transform: `camera_from_base` (eye-to-hand) or `ee_from_camera`
    /// (eye-in-hand).
    pub first: Isometry3<f64>,
    /// The second: `ee_from_target` (eye-to-hand) or `base_from_target` (eye-in-hand).
    pub second: Isometry3<f64>,
    /// Covariance 12 x 12: rotation (rad, right increments) and translation (mm, the
    /// translation vector's own components) of the first transform, then of the second.
    pub covariance: SMatrix<f64, 12, 12>,
    /// The pose-level calibration (weighted by the PnP covariances) the pixel refinement
    /// started from: first, second.
    pub from_poses: (Isometry3<f64>, Isometry3<f64>),
    /// RMS over all used centres, px.
    pub rms_px: f64,
    /// `sum((residual / sigma)^2) / (2m - 12)` of the pixel refinement.
    pub variance_factor: f64,
    /// Per image, in the order given.
    pub views: Vec<ViewOutcome>,
    /// What is weak (motions, dropped views); the result holds, its std says how well.
    pub warnings: Vec<String>,
    /// Iterations of the pixel refinement.
    pub iterations: usize,
    /// Whether the pixel refinement converged.
    pub converged: bool,
}

impl ImagesCalibration {
    /// Standard deviations: rotation (rad) and translation (mm) of the first transform,
    /// then of the second.
    pub fn std(&self) -> [[f64; 3]; 4] {
        std_of(&self.covariance)
    }
}

/// `sqrt(diag)` of a 12 x 12 covariance in blocks of three.
fn std_of(c: &SMatrix<f64, 12, 12>) -> [[f64; 3]; 4] {
    let s = |k: usize| c[(k, k)].max(0.0).sqrt();
    [
        [s(0), s(1), s(2)],
        [s(3), s(4), s(5)],
        [s(6), s(7), s(8)],
        [s(9), s(10), s(11)],
    ]
}

/// The projection of the target's circles for the pixel refinement.
struct CircleProjection<'a> {
    camera: &'a Camera,
    target: &'a Target,
}

impl TargetProjection for CircleProjection<'_> {
    fn project(&self, camera_from_target: &Isometry3<f64>, point: usize) -> Option<Point2<f64>> {
        self.target
            .predicted_centre(self.camera, camera_from_target, point)
    }
}

/// Views needed after every check.
const MIN_USED: usize = 3;

/// Hand-eye calibration from images of `target` seen by `camera` (see the module docs).
///
/// # Errors
/// [`HandEyeError::NotEnoughPoints`] or [`HandEyeError::Degenerate`] when fewer than 3
/// views survive (the reason lists each view's), and the hand-eye errors of the
/// survivors (degenerate motions, no convergence).
pub fn calibrate_from_images(
    setup: Setup,
    camera: &Camera,
    target: &Target,
    images: &[ImageView<'_>],
    config: &ImagesConfig,
) -> Result<ImagesCalibration, HandEyeError> {
    if !(config.max_pose_distance.is_finite() && config.max_pose_distance > 0.0) {
        return Err(HandEyeError::InvalidParameter {
            name: "max_pose_distance",
            reason: format!(
                "must be finite and positive, got {}",
                config.max_pose_distance
            ),
        });
    }
    let mut views: Vec<ViewOutcome> = Vec::with_capacity(images.len());
    let mut fitted: Vec<Option<(TargetView, TargetPose)>> = Vec::with_capacity(images.len());
    for im in images {
        let mut out = ViewOutcome {
            used: false,
            reason: None,
            points: 0,
            camera_from_target: None,
            pose_covariance: None,
            pnp_rms_px: None,
            rms_px: None,
            ambiguous: false,
            pose_residual: None,
        };
        let fit = identify_view(im.spots, target, &config.camera).and_then(|v| {
            out.points = v.indices.len();
            out.ambiguous = v.ambiguous;
            fit_pose(camera, target, &v).map(|p| (v, p))
        });
        match fit {
            Ok((v, p)) => {
                out.used = true;
                out.camera_from_target = Some(p.camera_from_target);
                out.pose_covariance = Some(p.covariance);
                out.pnp_rms_px = Some(p.rms_px);
                fitted.push(Some((v, p)));
            }
            Err(e) => {
                out.reason = Some(format!("target not found or not verified: {e}"));
                fitted.push(None);
            }
        }
        views.push(out);
    }
    let mut warnings = Vec::new();
    let symmetries = target
        .rotations()
        .map_err(|e| HandEyeError::InvalidParameter {
            name: "target",
            reason: e.to_string(),
        })?;
    if !symmetries.is_empty() {
        resolve_symmetry(setup, target, images, &symmetries, &mut fitted, &mut views);
    }
    // Pose level: closed form and the weighted refinement, dropping views whose pose
    // disagrees beyond its covariance (the worst first, one at a time).
    let (pose_first, pose_second, motion_warnings) = loop {
        let used: Vec<usize> = (0..views.len()).filter(|&i| views[i].used).collect();
        if used.len() < MIN_USED {
            return Err(too_few(&views));
        }
        let poses: Vec<HandEyePose> = used
            .iter()
            .map(|&i| {
                HandEyePose::new(
                    images[i].base_from_ee,
                    fitted[i]
                        .as_ref()
                        .map_or(Isometry3::identity(), |f| f.1.camera_from_target),
                )
            })
            .collect();
        let covs: Vec<Matrix6<f64>> = used
            .iter()
            .map(|&i| {
                fitted[i]
                    .as_ref()
                    .map_or(Matrix6::identity(), |f| f.1.covariance)
            })
            .collect();
        let (first, second, residuals, motion_warnings) = match setup {
            Setup::EyeToHand => {
                let c = spotcal_handeye::calibrate_weighted(&poses, &covs, &config.handeye)?;
                (
                    c.camera_from_base,
                    c.ee_from_target,
                    c.residuals,
                    c.warnings,
                )
            }
            Setup::EyeInHand => {
                let c = axxb::calibrate_weighted(&poses, &covs, &config.handeye)?;
                (
                    c.ee_from_camera,
                    c.base_from_target,
                    c.residuals,
                    c.warnings,
                )
            }
        };
        // Mahalanobis distance of each pose residual (target frame, as the covariance).
        let d2: Vec<f64> = residuals
            .iter()
            .zip(&covs)
            .map(|(r, c)| {
                let e = Vector6::new(
                    r.rotation_rad.x,
                    r.rotation_rad.y,
                    r.rotation_rad.z,
                    r.translation.x,
                    r.translation.y,
                    r.translation.z,
                );
                c.cholesky()
                    .map_or(f64::INFINITY, |ch| (e.transpose() * ch.solve(&e))[(0, 0)])
            })
            .collect();
        // The scale the others need (their median over the chi-square's, 5.35), at least 1.
        let mut sorted = d2.clone();
        sorted.sort_by(f64::total_cmp);
        let scale = (sorted[sorted.len() / 2] / 5.35).max(1.0);
        let (worst, dmax) = d2
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, d)| (k, (d / scale).sqrt()))
            .unwrap_or((0, 0.0));
        if dmax > config.max_pose_distance && used.len() > MIN_USED {
            let i = used[worst];
            views[i].used = false;
            views[i].reason = Some(format!(
                "its pose disagrees with the other views' by {dmax:.1} sigma (beyond {}): a \
                 wrong robot pose for this image, or the target moved",
                config.max_pose_distance
            ));
            continue;
        }
        break (first, second, motion_warnings);
    };
    // The pixel refinement over every used view's centres.
    let used: Vec<usize> = (0..views.len()).filter(|&i| views[i].used).collect();
    let robot: Vec<Isometry3<f64>> = used.iter().map(|&i| images[i].base_from_ee).collect();
    let mut obs = Vec::new();
    for (k, &i) in used.iter().enumerate() {
        if let Some((v, _)) = &fitted[i] {
            for ((&point, pixel), &sigma) in v.indices.iter().zip(&v.centres).zip(&v.sigmas) {
                obs.push(PixelObservation {
                    view: k,
                    point,
                    pixel: *pixel,
                    sigma,
                });
            }
        }
    }
    let projection = CircleProjection { camera, target };
    let (first, second, covariance, variance_factor, iterations, converged, rms_px) = match setup {
        Setup::EyeToHand => {
            let start = spotcal_handeye::HandEyeTransforms::new(pose_first, pose_second);
            let r = axyb::refine_pixels(&projection, &robot, &obs, &start, &config.handeye)?;
            let rms = rms(&r.residuals_px);
            (
                r.transforms.camera_from_base,
                r.transforms.ee_from_target,
                r.covariance,
                r.variance_factor,
                r.iterations,
                r.converged,
                rms,
            )
        }
        Setup::EyeInHand => {
            let start = axxb::EyeInHandTransforms::new(pose_first, pose_second);
            let r = axxb::refine_pixels(&projection, &robot, &obs, &start, &config.handeye)?;
            let rms = rms(&r.residuals_px);
            (
                r.transforms.ee_from_camera,
                r.transforms.base_from_target,
                r.covariance,
                r.variance_factor,
                r.iterations,
                r.converged,
                rms,
            )
        }
    };
    // Every identified view's RMS against the final prediction (kept-out ones too).
    for (i, v) in views.iter_mut().enumerate() {
        let Some((tv, _)) = &fitted[i] else { continue };
        let predicted = camera_from_target(setup, &first, &second, &images[i].base_from_ee);
        let mut ss = 0.0;
        let mut n = 0usize;
        for (&point, pixel) in tv.indices.iter().zip(&tv.centres) {
            if let Some(q) = target.predicted_centre(camera, &predicted, point) {
                ss += (q - pixel).norm_squared();
                n += 1;
            }
        }
        v.rms_px = (n > 0).then(|| (ss / n as f64).sqrt());
        if let Some(b) = &v.camera_from_target {
            let e = b.inverse() * predicted;
            v.pose_residual = Some((e.rotation.angle(), e.translation.vector.norm()));
        }
    }
    warnings.extend(motion_warnings);
    let dropped = views.iter().filter(|v| !v.used).count();
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} of {} images kept out (see \"views\" for why)",
            views.len()
        ));
    }
    Ok(ImagesCalibration {
        setup,
        first,
        second,
        covariance,
        from_poses: (pose_first, pose_second),
        rms_px,
        variance_factor,
        views,
        warnings,
        iterations,
        converged,
    })
}

fn rms(r: &[Vector2<f64>]) -> f64 {
    (r.iter().map(|v| v.norm_squared()).sum::<f64>() / r.len().max(1) as f64).sqrt()
}

/// The predicted pose of the target in the camera at a robot pose.
fn camera_from_target(
    setup: Setup,
    first: &Isometry3<f64>,
    second: &Isometry3<f64>,
    base_from_ee: &Isometry3<f64>,
) -> Isometry3<f64> {
    match setup {
        Setup::EyeToHand => spotcal_handeye::HandEyeTransforms::new(*first, *second)
            .camera_from_target(base_from_ee),
        Setup::EyeInHand => {
            axxb::EyeInHandTransforms::new(*first, *second).camera_from_target(base_from_ee)
        }
    }
}

fn too_few(views: &[ViewOutcome]) -> HandEyeError {
    let reasons: Vec<String> = views
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.reason.as_ref().map(|r| format!("image {i}: {r}")))
        .collect();
    HandEyeError::Degenerate {
        reason: format!(
            "fewer than {MIN_USED} usable images of {}{}",
            views.len(),
            if reasons.is_empty() {
                String::new()
            } else {
                format!(" ({})", reasons.join("; "))
            }
        ),
    }
}

/// Choose each ambiguous view's pose among `B * S` so that its rotation relative to the
/// reference view turns by the robot's relative angle. With `M_i` the robot's pose
/// (eye-to-hand) or its inverse (eye-in-hand), `angle(M_r M_j^-1) = angle(B_r B_j^-1)`
/// for any hand-eye transforms. The ids are relabelled to match.
fn resolve_symmetry(
    setup: Setup,
    target: &Target,
    images: &[ImageView<'_>],
    symmetries: &[Isometry3<f64>],
    fitted: &mut [Option<(TargetView, TargetPose)>],
    views: &mut [ViewOutcome],
) {
    let Some(r) = (0..views.len()).find(|&i| views[i].used) else {
        return;
    };
    let motion = |i: usize| match setup {
        Setup::EyeToHand => images[i].base_from_ee,
        Setup::EyeInHand => images[i].base_from_ee.inverse(),
    };
    let Some((_, pr)) = &fitted[r] else { return };
    let br = pr.camera_from_target;
    let mr = motion(r);
    // How far apart two rotations' angles a symmetric alternative must be to be told
    // apart: well beyond PnP's rotation noise (mrad) and the robot's.
    const DECIDE: f64 = 0.02;
    for j in 0..views.len() {
        if j == r || !views[j].used || !views[j].ambiguous {
            continue;
        }
        let Some((tv, pose)) = &fitted[j] else {
            continue;
        };
        let robot_angle = (mr * motion(j).inverse()).rotation.angle();
        let mut candidates: Vec<(f64, Option<usize>)> = vec![(
            ((br * pose.camera_from_target.inverse()).rotation.angle() - robot_angle).abs(),
            None,
        )];
        for (k, s) in symmetries.iter().enumerate() {
            let bj = pose.camera_from_target * s;
            candidates.push((
                ((br * bj.inverse()).rotation.angle() - robot_angle).abs(),
                Some(k),
            ));
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (best, choice) = candidates[0];
        let second = candidates.get(1).map_or(f64::INFINITY, |c| c.0);
        if !(second - best > DECIDE && best < DECIDE) {
            views[j].used = false;
            views[j].reason = Some(format!(
                "the target's symmetry leaves its pose ambiguous and the robot's motion \
                 does not decide it (angle mismatch {:.3} rad for the best pose, {:.3} for \
                 the next); move the robot so that its rotation from the first image \
                 differs more",
                best, second
            ));
            continue;
        }
        let Some(k) = choice else { continue };
        let s = symmetries[k];
        let (tv, pose) = (tv.clone(), pose.clone());
        // Relabel: the spot labelled i is the point S^-1 P_i.
        let inv = s.inverse();
        let relabel: Option<Vec<usize>> = tv
            .indices
            .iter()
            .map(|&i| {
                let p = inv * Point3::new(target.points[i].x, target.points[i].y, 0.0);
                target.points.iter().position(|q| {
                    (q.coords - p.coords.xy()).norm() < 1e-6 * (1.0 + q.coords.norm())
                })
            })
            .collect();
        let Some(indices) = relabel else {
            views[j].used = false;
            views[j].reason = Some("its symmetric relabelling failed".into());
            continue;
        };
        let new_pose = pose.camera_from_target * s;
        let covariance = adjoint_inverse(&s) * pose.covariance * adjoint_inverse(&s).transpose();
        let mut tv2 = tv;
        tv2.indices = indices;
        let mut pose2 = pose;
        pose2.camera_from_target = new_pose;
        pose2.covariance = covariance;
        views[j].camera_from_target = Some(new_pose);
        views[j].pose_covariance = Some(covariance);
        fitted[j] = Some((tv2, pose2));
    }
}

/// The map of right increments `(w, v)` of `B` to those of `B S`:
/// `w' = R^T w`, `v' = R^T (v + w x t)` for `S = (R, t)`.
fn adjoint_inverse(s: &Isometry3<f64>) -> Matrix6<f64> {
    let rt: Matrix3<f64> = s.rotation.to_rotation_matrix().into_inner().transpose();
    let t = s.translation.vector;
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-rt * skew(&t)));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
    m
}

/// What a planned set of robot poses would give (see [`predict`]).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlanPrediction {
    /// The predicted covariance of the two transforms, ordered as
    /// [`ImagesCalibration::covariance`].
    pub covariance: SMatrix<f64, 12, 12>,
    /// Per planned pose, the target's circles expected in the image.
    pub visible: Vec<usize>,
    /// Poses whose image would not show the target well enough to identify it, and
    /// weak motions.
    pub warnings: Vec<String>,
}

impl PlanPrediction {
    /// Predicted standard deviations, as [`ImagesCalibration::std`].
    pub fn std(&self) -> [[f64; 3]; 4] {
        std_of(&self.covariance)
    }
}

/// A planned set of robot poses with guesses of the two transforms.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Plan {
    /// The planned robot poses.
    pub base_from_ee: Vec<Isometry3<f64>>,
    /// The guess of the first transform (as [`ImagesCalibration::first`]).
    pub first: Isometry3<f64>,
    /// The guess of the second.
    pub second: Isometry3<f64>,
    /// The expected centre noise, px per coordinate.
    pub pixel_sigma: f64,
}

impl Plan {
    /// A plan from its parts.
    pub fn new(
        base_from_ee: Vec<Isometry3<f64>>,
        first: Isometry3<f64>,
        second: Isometry3<f64>,
        pixel_sigma: f64,
    ) -> Self {
        Self {
            base_from_ee,
            first,
            second,
            pixel_sigma,
        }
    }
}

/// Circles a view needs for its identification to count on it (the identification
/// verifies what it finds; with fewer the pose is weak).
pub const MIN_VISIBLE: usize = 6;

/// A planning aid: the standard deviations [`calibrate_from_images`] would report for
/// images taken at the planned robot poses, given guesses of the two transforms and the
/// centres' noise (px per coordinate; spotcal's detector gives 0.01-0.05 px on good
/// images), all in `plan`. Circles outside `camera`'s image (its size is needed) or behind it do not
/// count; a pose that sees fewer than [`MIN_VISIBLE`] is left out with a warning.
///
/// # Errors
/// [`HandEyeError::InvalidParameter`] for a camera without an image size or a bad sigma;
/// [`HandEyeError::Degenerate`] when the usable poses do not determine both transforms
/// (too few, rotations about one axis).
pub fn predict(
    setup: Setup,
    camera: &Camera,
    target: &Target,
    plan: &Plan,
    config: &HandEyeConfig,
) -> Result<PlanPrediction, HandEyeError> {
    let (first, second, pixel_sigma) = (&plan.first, &plan.second, plan.pixel_sigma);
    let base_from_ee = &plan.base_from_ee;
    if camera.image_size.is_none() {
        return Err(HandEyeError::InvalidParameter {
            name: "camera",
            reason: "the planning aid needs the image size (image_size in the intrinsics)".into(),
        });
    }
    if !(pixel_sigma.is_finite() && pixel_sigma > 0.0) {
        return Err(HandEyeError::InvalidParameter {
            name: "pixel_sigma",
            reason: format!("must be finite and positive, got {pixel_sigma}"),
        });
    }
    let mut warnings = Vec::new();
    let mut visible = Vec::with_capacity(base_from_ee.len());
    let mut robot = Vec::new();
    let mut obs = Vec::new();
    for (i, a) in base_from_ee.iter().enumerate() {
        let b = camera_from_target(setup, first, second, a);
        let seen: Vec<usize> = (0..target.points.len())
            .filter(|&k| {
                target
                    .predicted_centre(camera, &b, k)
                    .is_some_and(|p| camera.contains(&p))
            })
            .collect();
        visible.push(seen.len());
        if seen.len() < MIN_VISIBLE {
            warnings.push(format!(
                "planned pose {i}: only {} of the target's {} circles in the image; left out",
                seen.len(),
                target.points.len()
            ));
            continue;
        }
        let view = robot.len();
        robot.push(*a);
        obs.extend(seen.into_iter().map(|point| PixelObservation {
            view,
            point,
            pixel: Point2::origin(),
            sigma: pixel_sigma,
        }));
    }
    let projection = CircleProjection { camera, target };
    let covariance = match setup {
        Setup::EyeToHand => axyb::predict_pixels(
            &projection,
            &robot,
            &obs,
            &spotcal_handeye::HandEyeTransforms::new(*first, *second),
            config,
        )?,
        Setup::EyeInHand => axxb::predict_pixels(
            &projection,
            &robot,
            &obs,
            &axxb::EyeInHandTransforms::new(*first, *second),
            config,
        )?,
    };
    let poses: Vec<HandEyePose> = robot
        .iter()
        .map(|a| HandEyePose::new(*a, camera_from_target(setup, first, second, a)))
        .collect();
    warnings.extend(spotcal_handeye::motion_warnings(&poses));
    Ok(PlanPrediction {
        covariance,
        visible,
        warnings,
    })
}
