//! The camera model and the bias-free feature: where the centre of a circle's image lies.

use nalgebra::{Isometry3, Matrix2, Matrix3, Point2, SMatrix, Vector2, Vector3};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};

use crate::Result;

/// Which distortion coefficients are estimated (OpenCV's order k1, k2, p1, p2, k3; the
/// others are held at 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DistortionModel {
    /// No distortion.
    Pinhole,
    /// k1.
    K1,
    /// k1, k2.
    K1K2,
    /// k1, k2, p1, p2, k3 (OpenCV's default 5-parameter model).
    OpenCv5,
}

impl DistortionModel {
    /// All models, simplest first.
    pub const ALL: [DistortionModel; 4] = [Self::Pinhole, Self::K1, Self::K1K2, Self::OpenCv5];

    /// The model's name in files and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pinhole => "pinhole",
            Self::K1 => "k1",
            Self::K1K2 => "k1k2",
            Self::OpenCv5 => "opencv5",
        }
    }

    /// Indices into (k1, k2, p1, p2, k3) of the estimated coefficients.
    pub fn coefficients(&self) -> &'static [usize] {
        match self {
            Self::Pinhole => &[],
            Self::K1 => &[0],
            Self::K1K2 => &[0, 1],
            Self::OpenCv5 => &[0, 1, 2, 3, 4],
        }
    }
}

/// Intrinsic parameters in the bundle's order: fx, fy, cx, cy, then the model's
/// distortion coefficients, then the skew when it is fitted.
pub(crate) const INTRINSIC_BASE: usize = 4;

/// What the bundle fits besides the poses: a distortion model, and the skew or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Fitted {
    pub(crate) model: DistortionModel,
    pub(crate) skew: bool,
}

impl Fitted {
    pub(crate) fn coefficients(&self) -> &'static [usize] {
        self.model.coefficients()
    }

    /// fx, fy, cx, cy, the coefficients, the skew.
    pub(crate) fn intrinsic_count(&self) -> usize {
        INTRINSIC_BASE + self.coefficients().len() + usize::from(self.skew)
    }

    /// The skew's index in the intrinsics, when fitted.
    pub(crate) fn skew_index(&self) -> Option<usize> {
        self.skew
            .then(|| INTRINSIC_BASE + self.coefficients().len())
    }
}

/// The camera of a parameter vector's intrinsic part.
pub(crate) fn camera_of(x: &[f64], model: Fitted) -> Result<Camera> {
    let skew = model.skew_index().map_or(0.0, |i| x[i]);
    let k = Intrinsics::new(x[0], x[1], skew, x[2], x[3])?;
    let mut d = [0.0; 5];
    for (slot, &i) in model.coefficients().iter().enumerate() {
        d[i] = x[INTRINSIC_BASE + slot];
    }
    Ok(Camera::new(k, Distortion::from_opencv(&d)?))
}

/// The image of a circle in normalised ideal coordinates: the conic's centre and the
/// ellipse's shape `S = M^-1` for `(x - c)^T M (x - c) <= 1` (zero for a point).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CircleImage {
    pub(crate) centre: Point2<f64>,
    pub(crate) shape: Matrix2<f64>,
}

/// Where the detector puts the centre of the distorted image of `image`: the area
/// centroid of the distorted ellipse, to second order the distorted conic centre plus
/// `J S g / 4 + [tr(H_k S)]_k / 8` (`S / 4` is the ellipse's second moment), with `J`,
/// `H_k` the first and second derivatives of the distortion and `g` the gradient of
/// `log |det J|` (both by central differences of the analytic Jacobian). It is
/// `(rho / f)^2`-small, but 0.06 px for 15 px discs at k1 = -0.2. On rendered images
/// (`tests/renders.rs`) the distorted conic centre alone put fx +19 sigma off, the
/// outline's mean (`tr(H_k S) / 4`) +3.6 sigma, the area centroid -0.4 sigma.
pub(crate) fn distorted_centre(d: &Distortion, image: &CircleImage) -> Point2<f64> {
    let base = d.distort(&image.centre);
    if image.shape == Matrix2::zeros() || d.is_none() {
        return base;
    }
    base + Curvature::at(d, &image.centre).correction(&image.shape)
}

/// What the area centroid's second-order term takes from the distortion at a point: its
/// Jacobian `J`, the derivatives of `J` along x and y, and `g`, the gradient of
/// `log |det J|`.
struct Curvature {
    j: Matrix2<f64>,
    dj_dx: Matrix2<f64>,
    dj_dy: Matrix2<f64>,
    g: Vector2<f64>,
}

impl Curvature {
    fn at(d: &Distortion, c: &Point2<f64>) -> Self {
        let h = 1e-5;
        let j = d.distort_jacobian(c);
        let jx = |dx: f64, dy: f64| d.distort_jacobian(&Point2::new(c.x + dx, c.y + dy));
        let (jxp, jxm, jyp, jym) = (jx(h, 0.0), jx(-h, 0.0), jx(0.0, h), jx(0.0, -h));
        let det = j.determinant();
        Self {
            j,
            dj_dx: (jxp - jxm) / (2.0 * h),
            dj_dy: (jyp - jym) / (2.0 * h),
            g: Vector2::new(
                (jxp.determinant() - jxm.determinant()) / (2.0 * h * det),
                (jyp.determinant() - jym.determinant()) / (2.0 * h * det),
            ),
        }
    }

    /// `H_k[i][j] = d J[k][i] / d x_j`.
    fn hessian(&self, k: usize) -> Matrix2<f64> {
        Matrix2::new(
            self.dj_dx[(k, 0)],
            self.dj_dy[(k, 0)],
            self.dj_dx[(k, 1)],
            self.dj_dy[(k, 1)],
        )
    }

    /// `J S g / 4 + [tr(H_k S)]_k / 8`.
    fn correction(&self, s: &Matrix2<f64>) -> Vector2<f64> {
        let second = Vector2::new((self.hessian(0) * s).trace(), (self.hessian(1) * s).trace());
        (self.j * s * self.g) / 4.0 + second / 8.0
    }

    /// The correction's derivative by the shape's (S00, S01 = S10, S11): it is linear
    /// in S.
    fn correction_by_shape(&self) -> SMatrix<f64, 2, 3> {
        let (h0, h1) = (self.hessian(0), self.hessian(1));
        let (j0, j1) = (self.j.column(0), self.j.column(1));
        let (g0, g1) = (self.g[0], self.g[1]);
        let a = j0 * g0 / 4.0 + Vector2::new(h0[(0, 0)], h1[(0, 0)]) / 8.0;
        let b = (j0 * g1 + j1 * g0) / 4.0
            + Vector2::new(h0[(0, 1)] + h0[(1, 0)], h1[(0, 1)] + h1[(1, 0)]) / 8.0;
        let c = j1 * g1 / 4.0 + Vector2::new(h0[(1, 1)], h1[(1, 1)]) / 8.0;
        SMatrix::<f64, 2, 3>::from_columns(&[a, b, c])
    }
}

/// [`distorted_centre`] with its derivatives: by the ideal centre (2 x 2), by the shape's
/// (S00, S01, S11) (2 x 3) and by the coefficients `coeffs` (indices into k1, k2, p1,
/// p2, k3; 2 x 5, unused columns zero). The distortion's own terms are analytic, the
/// shape's exact (the correction is linear in S), the correction's by the centre and
/// the coefficients forward differences (it is `(rho / f)^2`-small: their relative error
/// of about 1e-5 is far below anything the fit resolves).
pub(crate) fn distorted_centre_derivatives(
    d: &Distortion,
    image: &CircleImage,
    perturbed: &[(usize, f64, Distortion)],
) -> (
    Point2<f64>,
    Matrix2<f64>,
    SMatrix<f64, 2, 3>,
    SMatrix<f64, 2, 5>,
) {
    let c = image.centre;
    let base = d.distort(&c);
    let j = d.distort_jacobian(&c);
    let mut by_coeffs = d.distort_jacobian_coeffs(&c);
    if image.shape == Matrix2::zeros() || d.is_none() {
        // A point, or no distortion (J = I, the correction 0 whatever S).
        let by_shape = if d.is_none() {
            SMatrix::<f64, 2, 3>::zeros()
        } else {
            Curvature::at(d, &c).correction_by_shape()
        };
        if image.shape != Matrix2::zeros() {
            // No distortion: the correction's derivatives by the coefficients at 0.
            for (slot, step, dp) in perturbed {
                let corr = Curvature::at(dp, &c).correction(&image.shape);
                by_coeffs.set_column(*slot, &(by_coeffs.column(*slot) + corr / *step));
            }
        }
        return (base, j, by_shape, by_coeffs);
    }
    let here = Curvature::at(d, &c);
    let corr = here.correction(&image.shape);
    let h = 1e-5;
    let mut by_centre = j;
    for axis in 0..2 {
        let mut q = c;
        q[axis] += h;
        let moved = Curvature::at(d, &q).correction(&image.shape);
        by_centre.set_column(axis, &(j.column(axis) + (moved - corr) / h));
    }
    for (slot, step, dp) in perturbed {
        let moved = Curvature::at(dp, &c).correction(&image.shape);
        by_coeffs.set_column(*slot, &(by_coeffs.column(*slot) + (moved - corr) / *step));
    }
    (
        base + corr,
        by_centre,
        here.correction_by_shape(),
        by_coeffs,
    )
}

/// A pose as the map `G = [r1 r2 t]` from the target plane to normalised image
/// coordinates, made once for all of a view's circles. A circle's image centre is the
/// centre of the conic `G^-T Q G^-1`, not the image of the circle's centre (off it by
/// about `(r / Z)^2 sin(2 tilt) / 2`: the perspective bias of blob centres that OpenCV's
/// calibration from circle grids carries, issue #7312).
pub(crate) struct PlaneMap {
    g: Matrix3<f64>,
}

impl PlaneMap {
    pub(crate) fn new(camera_from_target: &Isometry3<f64>) -> Self {
        let rot = camera_from_target.rotation.to_rotation_matrix();
        let m = rot.matrix();
        let t = camera_from_target.translation.vector;
        Self {
            g: Matrix3::from_columns(&[m.column(0).into_owned(), m.column(1).into_owned(), t]),
        }
    }

    /// The image of the circle of radius `r` at `x`: with the circle's dual conic
    /// `C* = [[a^2 - r^2, ab, a], [ab, b^2 - r^2, b], [a, b, 1]]`, the image's is
    /// `D = G C* G^T`, whose normalised last column is the ellipse's centre `c` and whose
    /// upper block gives its shape, `S = c c^T - D[..2, ..2] / D[2][2]`.
    pub(crate) fn circle(&self, x: &Point2<f64>, r: f64) -> Option<CircleImage> {
        let g = &self.g;
        let depth = g[(2, 0)] * x.x + g[(2, 1)] * x.y + g[(2, 2)];
        if !(depth > 0.0) {
            return None;
        }
        if r == 0.0 {
            let p = g * Vector3::new(x.x, x.y, 1.0);
            return Some(CircleImage {
                centre: Point2::new(p.x / p.z, p.y / p.z),
                shape: Matrix2::zeros(),
            });
        }
        let (a, b) = (x.x, x.y);
        let cstar = Matrix3::new(a * a - r * r, a * b, a, a * b, b * b - r * r, b, a, b, 1.0);
        let d = g * cstar * g.transpose();
        let w = d[(2, 2)];
        if !(w.abs() > 0.0) {
            return None;
        }
        let c = Vector2::new(d[(0, 2)] / w, d[(1, 2)] / w);
        let shape =
            c * c.transpose() - Matrix2::new(d[(0, 0)], d[(0, 1)], d[(1, 0)], d[(1, 1)]) / w;
        (c.iter().all(|v| v.is_finite()) && shape.iter().all(|v| v.is_finite())).then(|| {
            CircleImage {
                centre: Point2::from(c),
                shape,
            }
        })
    }
}
