//! A held-out view's pose with the camera fixed: its residuals are the held-out error.

use nalgebra::{DMatrix, DVector, Isometry3, Point2};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::homography::harker;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem};

use crate::bundle::{ViewData, pose_from_local};
use crate::model::{PlaneMap, distorted_centre};
use crate::target::Target;
use crate::{CameraError, Result, zhang};

struct PoseOnly<'a> {
    camera: &'a Camera,
    view: &'a ViewData,
    target: &'a Target,
}

impl PoseOnly<'_> {
    fn predicted(&self, x: &DVector<f64>) -> Result<Vec<Point2<f64>>> {
        predicted(
            self.camera,
            &pose_from_local(x.as_slice()),
            self.view,
            self.target,
        )
    }
}

/// The centres `camera` predicts for `view`'s circles at `pose`, px.
fn predicted(
    camera: &Camera,
    pose: &Isometry3<f64>,
    view: &ViewData,
    target: &Target,
) -> Result<Vec<Point2<f64>>> {
    let map = PlaneMap::new(pose);
    view.indices
        .iter()
        .map(|&i| {
            let c = map
                .circle(&target.points[i], target.radius)
                .ok_or_else(|| CameraError::Degenerate {
                    reason: "a circle is behind the camera".into(),
                })?;
            Ok(camera
                .intrinsics
                .pixel_from_normalized(&distorted_centre(&camera.distortion, &c)))
        })
        .collect()
}

impl Problem for PoseOnly<'_> {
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
        for (k, (q, p)) in self.predicted(x)?.iter().zip(&self.view.pixels).enumerate() {
            out[2 * k] = q.x - p.x;
            out[2 * k + 1] = q.y - p.y;
        }
        Ok(())
    }

    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        for p in 0..6 {
            let step = if p < 3 {
                1e-7
            } else {
                1e-7 * x[5].abs().max(1.0)
            };
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[p] += step;
            xm[p] -= step;
            let (a, b) = (self.predicted(&xp)?, self.predicted(&xm)?);
            for (k, (qa, qb)) in a.iter().zip(&b).enumerate() {
                out[(2 * k, p)] = (qa.x - qb.x) / (2.0 * step);
                out[(2 * k + 1, p)] = (qa.y - qb.y) / (2.0 * step);
            }
        }
        Ok(())
    }
}

/// The held-out view's sum of squared residuals (px^2) and point count, its pose fitted
/// with `camera` fixed (started from its homography, the distortion ignored).
pub(crate) fn held_out(camera: &Camera, view: &ViewData, target: &Target) -> Result<(f64, usize)> {
    let plane: Vec<Point2<f64>> = view.indices.iter().map(|&i| target.points[i]).collect();
    let h = harker(&view.pixels, &plane)?;
    let start = zhang::pose(h.image_from_plane(), &camera.intrinsics.matrix())?;
    let mut x0 = Vec::with_capacity(6);
    x0.extend(start.rotation.scaled_axis().iter().copied());
    x0.extend(start.translation.vector.iter().copied());
    let problem = PoseOnly {
        camera,
        view,
        target,
    };
    let report = LevenbergMarquardt::default().solve(&problem, DVector::from_vec(x0))?;
    Ok((
        report.residuals.iter().map(|r| r * r).sum(),
        view.indices.len(),
    ))
}

/// Each of `view`'s detected centres minus the centre `camera` predicts at `pose`, px.
pub(crate) fn residuals(
    camera: &Camera,
    pose: &Isometry3<f64>,
    view: &ViewData,
    target: &Target,
) -> Result<Vec<nalgebra::Vector2<f64>>> {
    Ok(predicted(camera, pose, view, target)?
        .iter()
        .zip(&view.pixels)
        .map(|(q, p)| p - q)
        .collect())
}
