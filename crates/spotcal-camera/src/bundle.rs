//! The bundle adjustment: intrinsics, distortion and every view's pose fitted to the
//! detected circle centres, each modelled as the centre of its circle's image
//! (`crate::model::PlaneMap::circle`), so that the perspective bias of blob centres
//! is part of the model instead of an error (Heikkilä 2000 models it the same way).
//! The problem is block-sparse: each centre depends on the intrinsics and on its own
//! view's pose only, which `crate::solver` uses (a Schur complement over the poses).
//! OpenCV: `calibrateCamera`, which fits the images of the circles' centres instead.

use nalgebra::{
    DVector, Isometry3, Point2, SMatrix, Translation3, UnitQuaternion, Vector2, Vector3,
};
use spotcal_geometry::camera::Distortion;

use crate::model::{
    CircleImage, Fitted, INTRINSIC_BASE, PlaneMap, camera_of, distorted_centre,
    distorted_centre_derivatives,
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
    pub(crate) model: Fitted,
    /// Residual offset of each view's first point.
    offsets: Vec<usize>,
    residuals: usize,
}

impl<'a> Bundle<'a> {
    pub(crate) fn new(
        views: &'a [ViewData],
        points: &'a [Point2<f64>],
        radius: f64,
        model: Fitted,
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
        self.model.intrinsic_count()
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
        pose_from_local(&x.as_slice()[o..o + 6])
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

/// A pose from its six parameters: the rotation vector (rad), then the translation (mm).
pub(crate) fn pose_from_local(v: &[f64]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(v[3], v[4], v[5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(v[0], v[1], v[2])),
    )
}

/// `x` without the pose blocks of the views where `drop` holds (`ni` intrinsics first):
/// the start of a fit to the other views.
pub(crate) fn without_poses(
    x: &DVector<f64>,
    ni: usize,
    drop: impl Fn(usize) -> bool,
) -> DVector<f64> {
    DVector::from_vec(
        x.iter()
            .enumerate()
            .filter(|(i, _)| *i < ni || !drop((*i - ni) / 6))
            .map(|(_, v)| *v)
            .collect(),
    )
}

/// The most intrinsic parameters: fx, fy, cx, cy, five coefficients and the skew.
pub(crate) const MAX_INTRINSICS: usize = INTRINSIC_BASE + 6;

/// One centre's weighted residual and Jacobian blocks: by the intrinsics (2 x
/// [`MAX_INTRINSICS`], the first `intrinsic_count` columns used) and by its view's pose
/// (2 x 6).
pub(crate) struct PointBlock {
    pub(crate) residual: Vector2<f64>,
    pub(crate) by_intrinsics: SMatrix<f64, 2, MAX_INTRINSICS>,
    pub(crate) by_pose: SMatrix<f64, 2, 6>,
}

impl Bundle<'_> {
    pub(crate) fn residual_count(&self) -> usize {
        self.residuals
    }

    pub(crate) fn parameter_count(&self) -> usize {
        self.intrinsic_count() + 6 * self.views.len()
    }

    /// The residuals at `x`, each in units of its centre's noise: (model - detected) /
    /// sigma, x then y per centre, view by view.
    pub(crate) fn residuals(&self, x: &DVector<f64>, out: &mut [f64]) -> Result<()> {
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

    /// Every centre's weighted residual and Jacobian blocks at `x`, view by view, handed
    /// to `each(view, point, block)`. The intrinsics' columns are analytic (the
    /// distortion's), the pose's the chain of the feature's derivatives by the circle's
    /// image (`distorted_centre_derivatives`) and the image's by the pose (central
    /// differences of the conic, cheap next to the distortion).
    pub(crate) fn linearise(
        &self,
        x: &DVector<f64>,
        mut each: impl FnMut(usize, usize, &PointBlock),
    ) -> Result<()> {
        let cam = camera_of(x.as_slice(), self.model)?;
        let coeffs = self.model.coefficients();
        let (fx, fy) = (x[0], x[1]);
        let skew = cam.intrinsics.skew;
        let skew_index = self.model.skew_index();
        // The distortion with each estimated coefficient moved forward (the correction
        // term's derivatives by the coefficients). The step is large next to the
        // correction's rounding (its inner differences leave about 1e-14) and small
        // next to its curvature in the coefficient.
        let current = cam.distortion.to_opencv();
        let mut perturbed = Vec::with_capacity(coeffs.len());
        for &i in coeffs {
            let step = 1e-4;
            let mut d = current;
            d[i] += step;
            perturbed.push((i, step, Distortion::from_opencv(&d)?));
        }
        for (v, data) in self.views.iter().enumerate() {
            let pose = self.pose(x, v);
            let centres = self.centres(v, &pose)?;
            // The conic's derivatives by the pose: each of the six moved both ways.
            let po = self.pose_offset(v);
            let local: [f64; 6] = std::array::from_fn(|p| x[po + p]);
            let mut moved: Vec<(f64, Vec<CircleImage>, Vec<CircleImage>)> = Vec::with_capacity(6);
            for p in 0..6 {
                let step = if p < 3 {
                    1e-7
                } else {
                    1e-7 * local[5].abs().max(1.0)
                };
                let (mut plus, mut minus) = (local, local);
                plus[p] += step;
                minus[p] -= step;
                moved.push((
                    step,
                    self.centres(v, &pose_from_local(&plus))?,
                    self.centres(v, &pose_from_local(&minus))?,
                ));
            }
            for (k, c) in centres.iter().enumerate() {
                let (f, by_centre, by_shape, by_coeffs) =
                    distorted_centre_derivatives(&cam.distortion, c, &perturbed);
                let w = 1.0 / data.sigmas[k];
                let q = cam.intrinsics.pixel_from_normalized(&f);
                let p = data.pixels[k];
                let mut by_intrinsics = SMatrix::<f64, 2, MAX_INTRINSICS>::zeros();
                by_intrinsics[(0, 0)] = f.x;
                by_intrinsics[(1, 1)] = f.y;
                by_intrinsics[(0, 2)] = 1.0;
                by_intrinsics[(1, 3)] = 1.0;
                for (slot, &i) in coeffs.iter().enumerate() {
                    by_intrinsics[(0, INTRINSIC_BASE + slot)] =
                        fx * by_coeffs[(0, i)] + skew * by_coeffs[(1, i)];
                    by_intrinsics[(1, INTRINSIC_BASE + slot)] = fy * by_coeffs[(1, i)];
                }
                if let Some(s) = skew_index {
                    by_intrinsics[(0, s)] = f.y;
                }
                let mut by_pose = SMatrix::<f64, 2, 6>::zeros();
                for (p, (step, plus, minus)) in moved.iter().enumerate() {
                    let dc = (plus[k].centre - minus[k].centre) / (2.0 * step);
                    let ds = (plus[k].shape - minus[k].shape) / (2.0 * step);
                    let d = by_centre * dc
                        + by_shape * Vector3::new(ds[(0, 0)], ds[(0, 1)], ds[(1, 1)]);
                    by_pose[(0, p)] = fx * d.x + skew * d.y;
                    by_pose[(1, p)] = fy * d.y;
                }
                each(
                    v,
                    k,
                    &PointBlock {
                        residual: Vector2::new(w * (q.x - p.x), w * (q.y - p.y)),
                        by_intrinsics: by_intrinsics * w,
                        by_pose: by_pose * w,
                    },
                );
            }
        }
        Ok(())
    }

    /// The dense Jacobian (m x n) from [`Self::linearise`] (for tests and checks).
    #[cfg(test)]
    pub(crate) fn dense_jacobian(&self, x: &DVector<f64>) -> Result<nalgebra::DMatrix<f64>> {
        let mut j = nalgebra::DMatrix::zeros(self.residual_count(), self.parameter_count());
        let ni = self.intrinsic_count();
        self.linearise(x, |v, k, b| {
            let row = self.offsets[v] + 2 * k;
            let po = self.pose_offset(v);
            for r in 0..2 {
                for c in 0..ni {
                    j[(row + r, c)] = b.by_intrinsics[(r, c)];
                }
                for c in 0..6 {
                    j[(row + r, po + c)] = b.by_pose[(r, c)];
                }
            }
        })?;
        Ok(j)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::model::DistortionModel;

    /// The blocks' Jacobian against central differences of the residuals, on a strongly
    /// distorted camera with large discs (the curvature term at its largest).
    #[test]
    fn jacobian_matches_differences() {
        let points: Vec<Point2<f64>> = (0..5)
            .flat_map(|r| (0..6).map(move |c| Point2::new(30.0 * c as f64, 30.0 * r as f64)))
            .collect();
        let poses = [
            Isometry3::from_parts(
                Translation3::new(-60.0, -40.0, 400.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.5, 0.2, 0.1)),
            ),
            Isometry3::from_parts(
                Translation3::new(-90.0, -50.0, 350.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(-0.3, 0.6, -0.2)),
            ),
        ];
        let specs = DistortionModel::ALL
            .iter()
            .flat_map(|&model| [false, true].map(|skew| Fitted { model, skew }));
        for model in specs {
            let views: Vec<ViewData> = (0..2)
                .map(|v| ViewData {
                    indices: (0..points.len()).collect(),
                    pixels: (0..points.len())
                        .map(|i| Point2::new(600.0 + i as f64, 400.0 + v as f64))
                        .collect(),
                    sigmas: (0..points.len()).map(|i| 0.01 + 0.001 * i as f64).collect(),
                })
                .collect();
            let bundle = Bundle::new(&views, &points, 9.0, model);
            let mut intrinsics = vec![1000.0, 990.0, 640.0, 480.0];
            let all = [-0.25, 0.1, 0.002, -0.001, 0.02];
            intrinsics.extend(model.coefficients().iter().map(|&i| all[i]));
            if model.skew {
                intrinsics.push(3.0);
            }
            let x = bundle.pack(&intrinsics, &poses);
            let j = bundle.dense_jacobian(&x).unwrap();
            let (m, n) = (bundle.residual_count(), bundle.parameter_count());
            let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
            for c in 0..n {
                // The coefficients by a large step: the curvature term's own differences
                // leave about 1e-14 of rounding, which a small step would amplify.
                let coefficient = INTRINSIC_BASE..INTRINSIC_BASE + model.coefficients().len();
                let step = if coefficient.contains(&c) {
                    1e-4
                } else {
                    1e-6 * x[c].abs().max(1e-3)
                };
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[c] += step;
                xm[c] -= step;
                bundle.residuals(&xp, &mut rp).unwrap();
                bundle.residuals(&xm, &mut rm).unwrap();
                let scale = (0..m).map(|r| j[(r, c)].abs()).fold(0.0, f64::max);
                for r in 0..m {
                    let fd = (rp[r] - rm[r]) / (2.0 * step);
                    assert!(
                        (fd - j[(r, c)]).abs() <= 1e-5 * scale,
                        "{model:?} column {c} row {r}: {fd} vs {}",
                        j[(r, c)]
                    );
                }
            }
        }
    }
}
