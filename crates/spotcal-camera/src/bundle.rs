//! The bundle adjustment: intrinsics, distortion and every view's pose fitted to the
//! detected circle centres, each modelled as the centre of its circle's image
//! (`crate::model::PlaneMap::circle`), so that the perspective bias of blob centres
//! is part of the model instead of an error (Heikkilä 2000 models it the same way).
//! Levenberg-Marquardt (`spotcal_geometry::lsq`); the intrinsic columns of the Jacobian
//! are analytic, each pose's six by central differences on its own view's points.
//! OpenCV: `calibrateCamera`, which fits the images of the circles' centres instead.

use nalgebra::{DMatrix, DVector, Isometry3, Point2, Translation3, UnitQuaternion, Vector3};
use spotcal_geometry::lsq::Problem;

use crate::model::{
    CircleImage, DistortionModel, INTRINSIC_BASE, PlaneMap, camera_of, distorted_centre,
};
use crate::{CameraError, Result};

/// One view's identified circles: target point indices, detected centres (px) and
/// their standard deviations per axis (px; the residuals' weights are their inverses).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ViewData {
    pub(crate) indices: Vec<usize>,
    pub(crate) pixels: Vec<Point2<f64>>,
    pub(crate) sigmas: Vec<f64>,
}

impl ViewData {
    /// The view with only the points where `keep` holds.
    pub(crate) fn filtered(&self, keep: &[bool]) -> Self {
        let pick = |i: usize| keep[i];
        Self {
            indices: (0..self.indices.len())
                .filter(|&i| pick(i))
                .map(|i| self.indices[i])
                .collect(),
            pixels: (0..self.pixels.len())
                .filter(|&i| pick(i))
                .map(|i| self.pixels[i])
                .collect(),
            sigmas: (0..self.sigmas.len())
                .filter(|&i| pick(i))
                .map(|i| self.sigmas[i])
                .collect(),
        }
    }
}

pub(crate) struct Bundle<'a> {
    pub(crate) views: &'a [ViewData],
    pub(crate) points: &'a [Point2<f64>],
    pub(crate) radius: f64,
    pub(crate) model: DistortionModel,
    /// Residual offset of each view's first point.
    offsets: Vec<usize>,
    residuals: usize,
}

impl<'a> Bundle<'a> {
    pub(crate) fn new(
        views: &'a [ViewData],
        points: &'a [Point2<f64>],
        radius: f64,
        model: DistortionModel,
    ) -> Self {
        let mut offsets = Vec::with_capacity(views.len());
        let mut n = 0;
        for v in views {
            offsets.push(n);
            n += 2 * v.indices.len();
        }
        Self {
            views,
            points,
            radius,
            model,
            offsets,
            residuals: n,
        }
    }

    pub(crate) fn intrinsic_count(&self) -> usize {
        INTRINSIC_BASE + self.model.coefficients().len()
    }

    fn pose_offset(&self, view: usize) -> usize {
        self.intrinsic_count() + 6 * view
    }

    /// Parameters from intrinsics (fx, fy, cx, cy, coefficients) and poses.
    pub(crate) fn pack(&self, intrinsics: &[f64], poses: &[Isometry3<f64>]) -> DVector<f64> {
        let mut x = Vec::with_capacity(self.intrinsic_count() + 6 * poses.len());
        x.extend_from_slice(intrinsics);
        for p in poses {
            x.extend(p.rotation.scaled_axis().iter().copied());
            x.extend(p.translation.vector.iter().copied());
        }
        DVector::from_vec(x)
    }

    pub(crate) fn pose(&self, x: &DVector<f64>, view: usize) -> Isometry3<f64> {
        let o = self.pose_offset(view);
        Isometry3::from_parts(
            Translation3::new(x[o + 3], x[o + 4], x[o + 5]),
            UnitQuaternion::from_scaled_axis(Vector3::new(x[o], x[o + 1], x[o + 2])),
        )
    }

    /// The images (normalised, ideal) of view `view`'s circles at pose `pose`.
    fn centres(&self, view: usize, pose: &Isometry3<f64>) -> Result<Vec<CircleImage>> {
        let map = PlaneMap::new(pose);
        self.views[view]
            .indices
            .iter()
            .map(|&i| {
                map.circle(&self.points[i], self.radius)
                    .ok_or_else(|| CameraError::Degenerate {
                        reason: format!("view {view}: a circle is behind the camera"),
                    })
            })
            .collect()
    }
}

impl Problem for Bundle<'_> {
    type Error = CameraError;

    fn residual_count(&self) -> usize {
        self.residuals
    }

    fn parameter_count(&self) -> usize {
        self.intrinsic_count() + 6 * self.views.len()
    }

    fn block_size(&self) -> usize {
        2
    }

    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let cam = camera_of(x.as_slice(), self.model)?;
        for (v, data) in self.views.iter().enumerate() {
            let centres = self.centres(v, &self.pose(x, v))?;
            let o = self.offsets[v];
            for (k, (c, p)) in centres.iter().zip(&data.pixels).enumerate() {
                let q = cam
                    .intrinsics
                    .pixel_from_normalized(&distorted_centre(&cam.distortion, c));
                // Weighted by the centre's own noise: the views' noise differs (exposure,
                // tilt, distance), and one pooled scale misstates each parameter's sigma.
                let w = 1.0 / data.sigmas[k];
                out[o + 2 * k] = w * (q.x - p.x);
                out[o + 2 * k + 1] = w * (q.y - p.y);
            }
        }
        Ok(())
    }

    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        out.fill(0.0);
        let cam = camera_of(x.as_slice(), self.model)?;
        let (fx, fy) = (x[0], x[1]);
        let coeffs = self.model.coefficients();
        for (v, data) in self.views.iter().enumerate() {
            let pose = self.pose(x, v);
            let centres = self.centres(v, &pose)?;
            let o = self.offsets[v];
            for (k, c) in centres.iter().enumerate() {
                let d = distorted_centre(&cam.distortion, c);
                let (rx, ry) = (o + 2 * k, o + 2 * k + 1);
                out[(rx, 0)] = d.x;
                out[(ry, 1)] = d.y;
                out[(rx, 2)] = 1.0;
                out[(ry, 3)] = 1.0;
            }
            // The coefficients: central differences (the feature's curvature term
            // depends on them too).
            for slot in 0..coeffs.len() {
                let col = INTRINSIC_BASE + slot;
                let step = 1e-7;
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[col] += step;
                xm[col] -= step;
                let (cp, cm) = (
                    camera_of(xp.as_slice(), self.model)?,
                    camera_of(xm.as_slice(), self.model)?,
                );
                for (k, c) in centres.iter().enumerate() {
                    let (a, b) = (
                        distorted_centre(&cp.distortion, c),
                        distorted_centre(&cm.distortion, c),
                    );
                    out[(o + 2 * k, col)] = fx * (a.x - b.x) / (2.0 * step);
                    out[(o + 2 * k + 1, col)] = fy * (a.y - b.y) / (2.0 * step);
                }
            }
            // The pose: central differences on this view's points only.
            let po = self.pose_offset(v);
            for p in 0..6 {
                let step = if p < 3 {
                    1e-7
                } else {
                    1e-7 * x[po + 5].abs().max(1.0)
                };
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[po + p] += step;
                xm[po + p] -= step;
                let (cp, cm) = (
                    self.centres(v, &self.pose(&xp, v))?,
                    self.centres(v, &self.pose(&xm, v))?,
                );
                for (k, (a, b)) in cp.iter().zip(&cm).enumerate() {
                    let (qa, qb) = (
                        cam.intrinsics
                            .pixel_from_normalized(&distorted_centre(&cam.distortion, a)),
                        cam.intrinsics
                            .pixel_from_normalized(&distorted_centre(&cam.distortion, b)),
                    );
                    out[(o + 2 * k, po + p)] = (qa.x - qb.x) / (2.0 * step);
                    out[(o + 2 * k + 1, po + p)] = (qa.y - qb.y) / (2.0 * step);
                }
            }
            for (k, sigma) in data.sigmas.iter().enumerate() {
                let w = 1.0 / sigma;
                for r in [o + 2 * k, o + 2 * k + 1] {
                    out.row_mut(r).scale_mut(w);
                }
            }
        }
        Ok(())
    }
}
