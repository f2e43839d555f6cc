//! The view models an assignment is fitted with: from layout (EE, mm) coordinates to the
//! observations (image pixels, or FF mm on the plane), each a 3x3 homogeneous map.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Point2, Point3, Vector3};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::homography::{MlConfig, harker, refine_ml};
use spotcal_geometry::linalg::svd;
use spotcal_geometry::pnp::{PnpConfig, solve_pnp};
use spotcal_geometry::rigid::fit_rigid_2d;

/// How the layout may appear among the observations.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ViewModel {
    /// A planar rigid motion (measurement on the plane, `ff_from_image` known): 3
    /// parameters.
    Rigid,
    /// Rotation, uniform scale and translation (a camera looking straight at the plate):
    /// 4 parameters.
    Similarity,
    /// A general affine map (a distant camera): 6 parameters.
    Affine,
    /// The plate's pose in front of a camera of known intrinsics (pixels undistorted):
    /// 6 parameters.
    Camera(Intrinsics),
    /// A general homography (an unknown camera): 8 parameters.
    Homography,
}

impl ViewModel {
    /// Number of parameters.
    pub fn parameters(&self) -> usize {
        match self {
            Self::Rigid => 3,
            Self::Similarity => 4,
            Self::Affine | Self::Camera(_) => 6,
            Self::Homography => 8,
        }
    }

    /// Points a fit needs at least (each gives two equations).
    pub fn minimal_points(&self) -> usize {
        match self {
            Self::Rigid | Self::Similarity => 2,
            Self::Affine => 3,
            // Three points determine a pose only up to a finite set; four make it unique.
            Self::Camera(_) | Self::Homography => 4,
        }
    }
}

/// A fitted map `obs ~ map * (x, y, 1)` with its residuals `predicted - observed`.
#[derive(Debug, Clone)]
pub(crate) struct Fitted {
    pub map: Matrix3<f64>,
    pub residuals: Vec<nalgebra::Vector2<f64>>,
    /// Radius of the layout's discs, when the observations are disc centres: a disc's
    /// image under a projective map is an ellipse whose centre is not the image of the
    /// disc's centre, and the predictions are those ellipse centres.
    pub radius: Option<f64>,
    /// `map^-1`, when a radius is set: every prediction maps a disc's conic through it.
    inverse: Option<Matrix3<f64>>,
}

impl Fitted {
    /// The predicted observation of a layout point (`None` at or behind the horizon): the
    /// centre of the disc's image when a radius is known.
    pub fn predict(&self, x: &Point2<f64>) -> Option<Point2<f64>> {
        match self.radius {
            Some(r) => disc_image_centre(&self.map, self.inverse.as_ref(), x, r),
            None => apply(&self.map, x),
        }
    }

    /// The 2x2 Jacobian of the map at a layout point.
    pub fn jacobian(&self, x: &Point2<f64>) -> Option<Matrix2<f64>> {
        let m = &self.map;
        let w = m[(2, 0)] * x.x + m[(2, 1)] * x.y + m[(2, 2)];
        if !(w.abs() > 1e-12) {
            return None;
        }
        let p = apply(m, x)?;
        Some(Matrix2::new(
            (m[(0, 0)] - p.x * m[(2, 0)]) / w,
            (m[(0, 1)] - p.x * m[(2, 1)]) / w,
            (m[(1, 0)] - p.y * m[(2, 0)]) / w,
            (m[(1, 1)] - p.y * m[(2, 1)]) / w,
        ))
    }
}

/// The centre of the ellipse that a disc of radius `r` centred at `x` maps to: the disc's
/// conic `Q` becomes `H^-T Q H^-1`, whose centre solves its 2x2 linear part. (The image of
/// the centre is off it by about `f (r/Z)^2 sin(2 tilt) / 2`: the perspective bias that
/// a blob detector's centre carries.) Affine maps keep centres: `apply`. `inverse` is
/// `m^-1`, computed once per map by the caller (`None`: `m` is singular).
pub(crate) fn disc_image_centre(
    m: &Matrix3<f64>,
    inverse: Option<&Matrix3<f64>>,
    x: &Point2<f64>,
    r: f64,
) -> Option<Point2<f64>> {
    if m[(2, 0)] == 0.0 && m[(2, 1)] == 0.0 {
        return apply(m, x);
    }
    let q = Matrix3::new(
        1.0,
        0.0,
        -x.x,
        0.0,
        1.0,
        -x.y,
        -x.x,
        -x.y,
        x.x * x.x + x.y * x.y - r * r,
    );
    let hi = inverse?;
    let c = hi.transpose() * q * hi;
    let a = Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
    let centre = -(a.try_inverse()? * nalgebra::Vector2::new(c[(0, 2)], c[(1, 2)]));
    (centre.iter().all(|v| v.is_finite())).then(|| Point2::from(centre))
}

/// `centres` (images of discs of `radius` centred at `ff`) less the perspective bias that
/// `image_from_ff` predicts for each: the images of the discs' centres. `None` when a disc
/// has no finite image.
pub(crate) fn unbiased(
    centres: &[Point2<f64>],
    ff: &[Point2<f64>],
    image_from_ff: &Matrix3<f64>,
    radius: f64,
) -> Option<Vec<Point2<f64>>> {
    let inverse = image_from_ff.try_inverse();
    centres
        .iter()
        .zip(ff)
        .map(|(c, x)| {
            let bias = disc_image_centre(image_from_ff, inverse.as_ref(), x, radius)?
                - apply(image_from_ff, x)?;
            Some(c - bias)
        })
        .collect()
}

pub(crate) fn apply(m: &Matrix3<f64>, x: &Point2<f64>) -> Option<Point2<f64>> {
    let q = m * Vector3::new(x.x, x.y, 1.0);
    (q.z.abs() > 1e-12 && q.iter().all(|v| v.is_finite()))
        .then(|| Point2::new(q.x / q.z, q.y / q.z))
}

/// Weighted least-squares fit of `model` mapping `src` onto `dst` (weights `w`, the
/// inverse variances). With the discs' `radius`, `dst` are disc-image centres: the fit is
/// repeated once on observations corrected for the difference between a disc's image
/// centre and its centre's image at the first fit (it varies slowly with the map, so one
/// round leaves a small fraction of it), and the residuals are against the disc-image
/// centres. `None` when the points do not determine the model.
pub(crate) fn fit(
    model: &ViewModel,
    src: &[Point2<f64>],
    dst: &[Point2<f64>],
    w: &[f64],
    radius: Option<f64>,
) -> Option<Fitted> {
    let first = fit_points(model, src, dst, w)?;
    let Some(r) = radius.filter(|_| matches!(model, ViewModel::Homography | ViewModel::Camera(_)))
    else {
        return Some(first);
    };
    let corrected = unbiased(dst, src, &first.map, r)?;
    let mut second = fit_points(model, src, &corrected, w)?;
    second.radius = Some(r);
    second.inverse = second.map.try_inverse();
    second.residuals = src
        .iter()
        .zip(dst)
        .map(|(x, y)| second.predict(x).map(|p| p - y))
        .collect::<Option<Vec<_>>>()?;
    Some(second)
}

/// The fit of centres' images (no disc correction).
fn fit_points(
    model: &ViewModel,
    src: &[Point2<f64>],
    dst: &[Point2<f64>],
    w: &[f64],
) -> Option<Fitted> {
    if src.len() < model.minimal_points() || src.len() != dst.len() || w.len() != src.len() {
        return None;
    }
    let map = match model {
        ViewModel::Rigid => {
            let f = fit_rigid_2d(src, dst, Some(w)).ok()?;
            let iso = f.dst_from_src;
            let (s, c) = iso.rotation.angle().sin_cos();
            Matrix3::new(
                c,
                -s,
                iso.translation.x,
                s,
                c,
                iso.translation.y,
                0.0,
                0.0,
                1.0,
            )
        }
        ViewModel::Similarity => linear_fit(src, dst, w, true)?,
        ViewModel::Affine => linear_fit(src, dst, w, false)?,
        ViewModel::Homography => {
            let h = harker(dst, src).ok()?;
            let h = if src.len() > 4 {
                refine_ml(&h, dst, src, &MlConfig::default())
                    .map(|e| e.homography)
                    .unwrap_or(h)
            } else {
                h
            };
            *h.image_from_plane()
        }
        ViewModel::Camera(k) => {
            let cam = Camera::new(*k, Distortion::none());
            let object: Vec<Point3<f64>> = src.iter().map(|p| Point3::new(p.x, p.y, 0.0)).collect();
            let sol = solve_pnp(&cam, &object, dst, &PnpConfig::default()).ok()?;
            let r = sol.camera_from_object.rotation.to_rotation_matrix();
            let t = sol.camera_from_object.translation.vector;
            let rt = Matrix3::from_columns(&[
                r.matrix().column(0).into_owned(),
                r.matrix().column(1).into_owned(),
                t,
            ]);
            k.matrix() * rt
        }
    };
    if !map.iter().all(|v| v.is_finite()) {
        return None;
    }
    let residuals = src
        .iter()
        .zip(dst)
        .map(|(x, y)| apply(&map, x).map(|p| p - y))
        .collect::<Option<Vec<_>>>()?;
    Some(Fitted {
        map,
        residuals,
        radius: None,
        inverse: None,
    })
}

/// Weighted linear least squares for an affine map, or a similarity
/// (`[a -b; b a]` + t) when `similarity`.
fn linear_fit(
    src: &[Point2<f64>],
    dst: &[Point2<f64>],
    w: &[f64],
    similarity: bool,
) -> Option<Matrix3<f64>> {
    let n = src.len();
    let cols = if similarity { 4 } else { 6 };
    let mut a = DMatrix::zeros(2 * n, cols);
    let mut b = DVector::zeros(2 * n);
    for (k, ((x, y), &wk)) in src.iter().zip(dst).zip(w).enumerate() {
        let s = wk.max(0.0).sqrt();
        if similarity {
            // u = a x - b y + tx, v = b x + a y + ty.
            a.row_mut(2 * k)
                .copy_from_slice(&[s * x.x, -s * x.y, s, 0.0]);
            a.row_mut(2 * k + 1)
                .copy_from_slice(&[s * x.y, s * x.x, 0.0, s]);
        } else {
            a.row_mut(2 * k)
                .copy_from_slice(&[s * x.x, s * x.y, s, 0.0, 0.0, 0.0]);
            a.row_mut(2 * k + 1)
                .copy_from_slice(&[0.0, 0.0, 0.0, s * x.x, s * x.y, s]);
        }
        b[2 * k] = s * y.x;
        b[2 * k + 1] = s * y.y;
    }
    let d = svd(&a, true).ok()?;
    let sv = &d.singular_values;
    if !(sv.min() > 1e-10 * sv.max()) {
        return None;
    }
    let p = d.solve(&b, 0.0).ok()?;
    Some(if similarity {
        Matrix3::new(p[0], -p[1], p[2], p[1], p[0], p[3], 0.0, 0.0, 1.0)
    } else {
        Matrix3::new(p[0], p[1], p[2], p[3], p[4], p[5], 0.0, 0.0, 1.0)
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn every_model_recovers_its_own_map() {
        let src: Vec<Point2<f64>> = [
            (0.0, 0.0),
            (60.0, 0.0),
            (0.0, 45.0),
            (35.0, 70.0),
            (75.0, 40.0),
        ]
        .iter()
        .map(|&(x, y)| Point2::new(x, y))
        .collect();
        let k = Intrinsics::new(2000.0, 2000.0, 0.0, 512.0, 384.0).unwrap();
        let maps = [
            (
                ViewModel::Rigid,
                Matrix3::new(0.8, -0.6, 5.0, 0.6, 0.8, 690.0, 0.0, 0.0, 1.0),
            ),
            (
                ViewModel::Similarity,
                Matrix3::new(2.0, -1.0, 300.0, 1.0, 2.0, 200.0, 0.0, 0.0, 1.0),
            ),
            (
                ViewModel::Affine,
                Matrix3::new(2.0, 0.3, 300.0, -0.2, 1.7, 200.0, 0.0, 0.0, 1.0),
            ),
            (
                ViewModel::Homography,
                Matrix3::new(2.0, 0.3, 300.0, -0.2, 1.7, 200.0, 1e-4, 2e-4, 1.0),
            ),
            (
                ViewModel::Camera(k),
                k.matrix() * Matrix3::new(1.0, 0.0, -30.0, 0.0, 0.9, -20.0, 0.0, 0.43589, 800.0),
            ),
        ];
        for (model, m) in maps {
            let dst: Vec<Point2<f64>> = src.iter().map(|x| apply(&m, x).unwrap()).collect();
            let f = fit(&model, &src, &dst, &[1.0; 5], None).unwrap();
            for (x, y) in src.iter().zip(&dst) {
                assert!((f.predict(x).unwrap() - y).norm() < 1e-6, "{model:?}");
            }
            assert!(f.residuals.iter().all(|r| r.norm() < 1e-6), "{model:?}");
            let j = f.jacobian(&src[3]).unwrap();
            let h = 1e-6;
            let d = (f.predict(&Point2::new(src[3].x + h, src[3].y)).unwrap()
                - f.predict(&src[3]).unwrap())
                / h;
            assert!((j.column(0) - d).norm() < 1e-4, "{model:?}");
        }
        assert!(
            fit(
                &ViewModel::Homography,
                &src[..3],
                &src[..3],
                &[1.0; 3],
                None
            )
            .is_none()
        );
    }
}
