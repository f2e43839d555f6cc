//! One view of a target with the camera known: the verified identification, then the
//! target's pose by PnP on the bias-free circle centres, with its covariance.
//!
//! OpenCV's counterpart is `cv::findCirclesGrid` + `cv::solvePnP`, which fits the images
//! of the circles' centres to the blob centres (biased on tilted views, issue #7312) and
//! returns no covariance.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix6, Point2, Translation3, UnitQuaternion, Vector2, Vector3,
};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::harker;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem, inverse_spd};
use spotcal_planar::identify::{self, Observation};
use spotcal_spots::Spot;

use crate::model::{PlaneMap, distorted_centre};
use crate::target::Target;
use crate::{CalibrationConfig, CameraError, Result, zhang};

/// The target's circles identified in one image.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct TargetView {
    /// Indices into [`Target::points`] of the circles found.
    pub indices: Vec<usize>,
    /// Their detected centres, px, in the same order.
    pub centres: Vec<Point2<f64>>,
    /// Their centres' standard deviations, px per coordinate (the detector's, else
    /// [`CalibrationConfig::fallback_sigma_px`]).
    pub sigmas: Vec<f64>,
    /// The ids hold only up to a symmetry of the target ([`Target::rotations`] gives the
    /// other poses that fit as well).
    pub ambiguous: bool,
}

impl TargetView {
    /// A view from identified centres (sigmas in px per coordinate).
    ///
    /// # Errors
    /// [`CameraError::Invalid`] when the lengths differ or a sigma is not positive.
    pub fn new(indices: Vec<usize>, centres: Vec<Point2<f64>>, sigmas: Vec<f64>) -> Result<Self> {
        if indices.len() != centres.len() || indices.len() != sigmas.len() {
            return Err(CameraError::Invalid {
                name: "view",
                reason: "indices, centres and sigmas differ in length".into(),
            });
        }
        if let Some(s) = sigmas.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(CameraError::Invalid {
                name: "sigmas",
                reason: format!("must be finite and positive, got {s}"),
            });
        }
        Ok(Self {
            indices,
            centres,
            sigmas,
            ambiguous: false,
        })
    }
}

/// Identify `target` among one image's spots, verified as in [`crate::calibrate`] (its
/// `identify` and `fallback_sigma_px` options).
///
/// # Errors
/// [`CameraError::Planar`] when the target is not found or its identification is not
/// verified (the reason says why).
pub fn identify_view(
    spots: &[Spot],
    target: &Target,
    config: &CalibrationConfig,
) -> Result<TargetView> {
    let layout = target.layout()?;
    let obs: Vec<Observation> = spots
        .iter()
        .map(|s| Observation::from_spot(s, s.centre, config.fallback_sigma_px))
        .collect();
    let id = identify::in_image(&obs, &layout, &config.identify)?;
    Ok(TargetView {
        indices: id.matches.iter().map(|m| m.led).collect(),
        centres: id.matches.iter().map(|m| spots[m.spot].centre).collect(),
        sigmas: id
            .matches
            .iter()
            .map(|m| {
                spots[m.spot]
                    .centre_std
                    .map_or(config.fallback_sigma_px, |s| 0.5 * (s[0] + s[1]))
                    .max(1e-4)
            })
            .collect(),
        ambiguous: id.ambiguous,
    })
}

/// A target's pose in one view.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct TargetPose {
    /// The target in the camera frame.
    pub camera_from_target: Isometry3<f64>,
    /// Covariance (6 x 6) of the pose in right increments,
    /// `camera_from_target * (exp(w), v)`: the rotation vector `w` (rad) then the
    /// translation `v` (mm), both in the target's frame; from the centres' sigmas, scaled
    /// by [`Self::variance_factor`] when that is above 1.
    pub covariance: Matrix6<f64>,
    /// `sum((residual / sigma)^2) / (2n - 6)`: 1 when the centres scatter as their
    /// sigmas say.
    pub variance_factor: f64,
    /// RMS distance between detected and predicted centres, px.
    pub rms_px: f64,
    /// Per circle, detected minus predicted centre, px.
    pub residuals_px: Vec<Vector2<f64>>,
}

impl Target {
    /// Where the circle `index` appears (the centre of its distorted image, as a detector
    /// measures it) with the target at `camera_from_target`; `None` when the circle is
    /// behind the camera or `index` is not a circle of the target.
    pub fn predicted_centre(
        &self,
        camera: &Camera,
        camera_from_target: &Isometry3<f64>,
        index: usize,
    ) -> Option<Point2<f64>> {
        let map = PlaneMap::new(camera_from_target);
        self.predict(camera, &map, index)
    }

    fn predict(&self, camera: &Camera, map: &PlaneMap, index: usize) -> Option<Point2<f64>> {
        let c = map.circle(self.points.get(index)?, self.radius)?;
        let p = camera
            .intrinsics
            .pixel_from_normalized(&distorted_centre(&camera.distortion, &c));
        (p.x.is_finite() && p.y.is_finite()).then_some(p)
    }

    /// The target's rotational symmetries other than the identity, as rigid motions of
    /// its frame `S` (about the z axis through the points' centroid): if a view's ids hold
    /// only up to a symmetry, `camera_from_target * S` for each `S` fits that view as
    /// well. Empty for a target without (a symmetric grid has the half turn; a square one
    /// the quarter turns too). Reflections are left out: they would put the camera behind
    /// the target.
    ///
    /// # Errors
    /// [`CameraError::Planar`] for a target that is not a valid layout (fewer than 4
    /// circles).
    pub fn rotations(&self) -> Result<Vec<Isometry3<f64>>> {
        let layout = self.layout()?;
        let n = self.points.len() as f64;
        let c = self
            .points
            .iter()
            .fold(Vector2::zeros(), |a, p| a + p.coords)
            / n;
        let centre = Vector3::new(c.x, c.y, 0.0);
        Ok(layout
            .symmetries()
            .iter()
            .filter(|s| !s.reflection && s.angle.sin().abs() + (1.0 - s.angle.cos()).abs() > 1e-9)
            .map(|s| {
                let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.angle);
                // p -> c + R (p - c)
                Isometry3::from_parts(Translation3::from(centre - r * centre), r)
            })
            .collect())
    }
}

/// The pose of `target` in `view`, seen by `camera`: a start from the homography of the
/// undistorted centres, then Levenberg-Marquardt on the centres weighted by their sigmas
/// (each centre modelled as the centre of its circle's distorted image: no perspective
/// bias), and the covariance at the solution.
///
/// # Errors
/// - [`CameraError::Invalid`]: fewer than 4 circles, an index that is not the target's,
///   lengths that differ, a centre not finite or a sigma not positive.
/// - [`CameraError::Degenerate`] when the pose is not determined (collinear circles) or a
///   circle falls behind the camera.
/// - [`CameraError::Geometry`] from the homography or the undistortion.
pub fn fit_pose(camera: &Camera, target: &Target, view: &TargetView) -> Result<TargetPose> {
    if view.indices.len() < 4 {
        return Err(CameraError::Invalid {
            name: "view",
            reason: format!(
                "a pose needs at least 4 circles, got {}",
                view.indices.len()
            ),
        });
    }
    if view.indices.iter().any(|&i| i >= target.points.len())
        || view.indices.len() != view.centres.len()
        || view.indices.len() != view.sigmas.len()
    {
        return Err(CameraError::Invalid {
            name: "view",
            reason: "an index is not the target's, or the lengths differ".into(),
        });
    }
    if view
        .centres
        .iter()
        .any(|p| !(p.x.is_finite() && p.y.is_finite()))
        || view.sigmas.iter().any(|s| !(s.is_finite() && *s > 0.0))
    {
        return Err(CameraError::Invalid {
            name: "view",
            reason: "centres must be finite and sigmas finite and positive".into(),
        });
    }
    let normalized: Vec<Point2<f64>> = view
        .centres
        .iter()
        .map(|p| camera.normalized_from_pixel(p))
        .collect::<std::result::Result<_, _>>()?;
    let plane: Vec<Point2<f64>> = view.indices.iter().map(|&i| target.points[i]).collect();
    let h = harker(&normalized, &plane)?;
    let mut pose = zhang::pose(h.image_from_plane(), &nalgebra::Matrix3::identity())?;
    // Two passes: the second re-linearises at the first's solution, so the covariance is
    // that of increments about the pose returned.
    for _ in 0..2 {
        let problem = PoseProblem {
            camera,
            target,
            view,
            at: pose,
        };
        let report = LevenbergMarquardt::default().solve(&problem, DVector::zeros(6))?;
        pose = problem.pose(&report.params);
    }
    let problem = PoseProblem {
        camera,
        target,
        view,
        at: pose,
    };
    let zero = DVector::zeros(6);
    let m = problem.residual_count();
    let (mut r, mut j) = (DVector::zeros(m), DMatrix::zeros(m, 6));
    problem.residuals(&zero, &mut r)?;
    problem.jacobian(&zero, &mut j)?;
    let dof = (m as f64 - 6.0).max(1.0);
    let variance_factor = r.norm_squared() / dof;
    let cov = inverse_spd(&j.tr_mul(&j)).map_err(|_| CameraError::Degenerate {
        reason: "the circles do not determine the pose (collinear?)".into(),
    })? * variance_factor.max(1.0);
    let residuals_px: Vec<Vector2<f64>> = r
        .as_slice()
        .chunks(2)
        .zip(&view.sigmas)
        .map(|(c, s)| -Vector2::new(c[0], c[1]) * *s)
        .collect();
    let rms_px = (residuals_px.iter().map(|v| v.norm_squared()).sum::<f64>()
        / residuals_px.len() as f64)
        .sqrt();
    Ok(TargetPose {
        camera_from_target: pose,
        covariance: Matrix6::from_fn(|a, b| cov[(a, b)]),
        variance_factor,
        rms_px,
        residuals_px,
    })
}

/// The pose as right increments `(w, v)` about `at`, residuals `(predicted - detected) /
/// sigma`.
struct PoseProblem<'a> {
    camera: &'a Camera,
    target: &'a Target,
    view: &'a TargetView,
    at: Isometry3<f64>,
}

impl PoseProblem<'_> {
    fn pose(&self, x: &DVector<f64>) -> Isometry3<f64> {
        self.at
            * Isometry3::from_parts(
                Translation3::new(x[3], x[4], x[5]),
                UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2])),
            )
    }
}

impl Problem for PoseProblem<'_> {
    type Error = CameraError;

    fn residual_count(&self) -> usize {
        2 * self.view.indices.len()
    }

    fn parameter_count(&self) -> usize {
        6
    }

    fn block_size(&self) -> usize {
        2
    }

    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let map = PlaneMap::new(&self.pose(x));
        for (k, (&i, (p, s))) in self
            .view
            .indices
            .iter()
            .zip(self.view.centres.iter().zip(&self.view.sigmas))
            .enumerate()
        {
            let q = self.target.predict(self.camera, &map, i).ok_or_else(|| {
                CameraError::Degenerate {
                    reason: "a circle is behind the camera".into(),
                }
            })?;
            out[2 * k] = (q.x - p.x) / s;
            out[2 * k + 1] = (q.y - p.y) / s;
        }
        Ok(())
    }

    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        // Central differences: the centre of a distorted conic has no compact derivative
        // in the pose, and six columns cost twelve evaluations of the view.
        let m = self.residual_count();
        let (mut a, mut b) = (DVector::zeros(m), DVector::zeros(m));
        let scale = self.at.translation.vector.norm().max(1.0);
        for p in 0..6 {
            let step = if p < 3 { 1e-6 } else { 1e-6 * scale };
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[p] += step;
            xm[p] -= step;
            self.residuals(&xp, &mut a)?;
            self.residuals(&xm, &mut b)?;
            for k in 0..m {
                out[(k, p)] = (a[k] - b[k]) / (2.0 * step);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spotcal_geometry::camera::{Distortion, Intrinsics};

    fn camera() -> Camera {
        Camera::new(
            Intrinsics::new(1100.0, 1100.0, 0.0, 640.0, 480.0).unwrap(),
            Distortion::from_opencv(&[-0.2, 0.08, 0.0, 0.0, 0.0]).unwrap(),
        )
    }

    fn truth() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(-100.0, -60.0, 700.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.5, -0.3, 0.2)),
        )
    }

    #[test]
    fn exact_centres_give_the_pose_and_a_covariance_that_matches_the_scatter() {
        let target = Target::asymmetric_circle_grid(7, 5, 40.0, 8.0).unwrap();
        let cam = camera();
        let indices: Vec<usize> = (0..target.points.len()).collect();
        let centres: Vec<Point2<f64>> = indices
            .iter()
            .map(|&i| target.predicted_centre(&cam, &truth(), i).unwrap())
            .collect();
        let view = TargetView::new(indices.clone(), centres.clone(), vec![0.05; 35]).unwrap();
        let fit = fit_pose(&cam, &target, &view).unwrap();
        let e = truth().inverse() * fit.camera_from_target;
        assert!(e.translation.vector.norm() < 1e-7, "{e}");
        assert!(e.rotation.angle() < 1e-10);
        assert!(fit.rms_px < 1e-8);

        // The covariance against the scatter of 200 noisy refits (seeded).
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
        let noise = Normal::new(0.0, 0.05).unwrap();
        let mut errors = Vec::new();
        let mut cov = Matrix6::zeros();
        for _ in 0..200 {
            let noisy: Vec<Point2<f64>> = centres
                .iter()
                .map(|p| p + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)))
                .collect();
            let v = TargetView::new(indices.clone(), noisy, vec![0.05; 35]).unwrap();
            let f = fit_pose(&cam, &target, &v).unwrap();
            let d = truth().inverse() * f.camera_from_target;
            let mut e = nalgebra::Vector6::zeros();
            e.fixed_rows_mut::<3>(0)
                .copy_from(&d.rotation.scaled_axis());
            e.fixed_rows_mut::<3>(3).copy_from(&d.translation.vector);
            errors.push(e);
            cov = f.covariance;
        }
        let info = cov.try_inverse().unwrap();
        let z2: f64 = errors
            .iter()
            .map(|e| (e.transpose() * info * e)[(0, 0)])
            .sum::<f64>()
            / errors.len() as f64;
        // E[z^2] = 6 for a right covariance; 200 trials: sd of the mean about 0.24.
        assert!((4.8..7.5).contains(&z2), "mean Mahalanobis^2 {z2}");
    }

    #[test]
    fn a_symmetric_grid_has_its_half_turn() {
        let target = Target::circle_grid(6, 8, 30.0, 8.0).unwrap();
        let rots = target.rotations().unwrap();
        assert_eq!(rots.len(), 1);
        let s = rots[0];
        // The half turn maps the grid onto itself.
        for p in &target.points {
            let q = s * nalgebra::Point3::new(p.x, p.y, 0.0);
            assert!(target.points.iter().any(|r| (r - q.xy()).norm() < 1e-9));
        }
        assert!(
            Target::asymmetric_circle_grid(7, 5, 40.0, 8.0)
                .unwrap()
                .rotations()
                .unwrap()
                .is_empty()
        );
        assert_eq!(
            Target::circle_grid(5, 5, 30.0, 8.0)
                .unwrap()
                .rotations()
                .unwrap()
                .len(),
            3
        );
    }
}
