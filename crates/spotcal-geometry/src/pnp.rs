//! Camera pose from 3-D / 2-D point correspondences (perspective-n-point).
//!
//! [`solve_pnp`] is Bouguet's `compute_extrinsic` (Camera Calibration Toolbox for
//! Matlab) and OpenCV's `cv::solvePnP` with `SOLVEPNP_ITERATIVE`:
//!
//! 1. The pixels are undistorted to normalised coordinates `x = (X/Z, Y/Z)`
//!    ([`Camera::normalized_from_pixel`]).
//! 2. Initialisation, chosen from the shape of the object points:
//!    - **non-coplanar** (at least 6 points): the normalised DLT of the 3x4 matrix
//!      `P ~ [R | t]` (Hartley & Zisserman, MVG 2nd ed., sec. 7.1 with the
//!      normalisation of sec. 4.4.4), the sign of `P` chosen so that the points lie in
//!      front, and its left 3x3 block projected onto SO(3) by the SVD;
//!    - **coplanar** (at least 4 points; the out-of-plane singular value of the centred
//!      points below `1e-3` of the in-plane ones, Bouguet's test): the plane-to-image
//!      homography `H ~ [r1 r2 t]` (Zhang 2000, "A flexible new technique for camera
//!      calibration", sec. 3.1 and appendix C), completed with `r3 = r1 x r2` and
//!      projected onto SO(3);
//!    - or a caller's guess ([`PnpConfig::initial_guess`], OpenCV's
//!      `useExtrinsicGuess`).
//! 3. Levenberg-Marquardt ([`crate::lsq`]) on the pixel reprojection error
//!    `sum_i |pi(R X_i + t) - p_i|^2` with analytic Jacobians; the rotation is updated
//!    on the manifold as `R = R_0 exp([w]x)` with `w` a rotation vector in the object
//!    frame, the translation directly.
//! 4. Coplanar points: a plane seen under weak perspective has a second pose, its tilt
//!    mirrored about the line of sight, that fits nearly as well (Collins & Bartoli 2014,
//!    IPPE). Both IPPE poses are refined too and the best minimum kept;
//!    [`PnpSolution::alternative_rms_px`] tells how close the other came. (OpenCV's
//!    `SOLVEPNP_ITERATIVE` refines one start only; `SOLVEPNP_IPPE` returns both.)
//!
//! With exact object points and Gaussian pixel noise this is the maximum-likelihood pose,
//! and [`PnpSolution::covariance`] is its first-order covariance `s^2 (J^T J)^-1`.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix2, Matrix3, Matrix3x4, Matrix6, Point2, Point3,
    SymmetricEigen, Translation3, UnitQuaternion, Vector2, Vector3, Vector4, Vector6,
};

use crate::camera::Camera;
use crate::error::check_finite;
use crate::lsq::{LevenbergMarquardt, Problem, Report};
use crate::normalize::Normalization;
use crate::rotation::{nearest_rotation, right_jacobian, rotation_from_rotation_vector, skew};
use crate::{GeometryError, Result, homography};

/// Out-of-plane over smallest in-plane singular value of the centred object points below
/// which they are treated as coplanar (Bouguet's `compute_extrinsic_init` threshold).
const PLANAR_RATIO: f64 = 1e-3;

/// Second over largest singular value below which the object points are collinear.
const COLLINEAR_RATIO: f64 = 1e-6;

/// Spread (RMS distance to the centroid) relative to the centroid's magnitude below
/// which the object points coincide.
const COINCIDENT_RELATIVE: f64 = 1e-12;

/// Convergence tolerance and iteration cap of the small eigen- and SVD solvers.
const EIGEN_EPS: f64 = 5.0 * f64::EPSILON;
const EIGEN_MAX_ITERATIONS: usize = 1000;

/// Options of [`solve_pnp`]. Build by value:
/// `PnpConfig::default().pixel_sigma(0.3).max_iterations(50)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PnpConfig {
    /// Maximum Levenberg-Marquardt iterations. Default 100 (5-10 are typical).
    pub max_iterations: usize,
    /// Known pixel noise, px per coordinate, for the covariance. Default `None`: the
    /// noise is estimated from the residuals as `s^2 = SS / (2n - 6)`.
    pub pixel_sigma: Option<f64>,
    /// A start pose instead of the closed-form initialisation (OpenCV's
    /// `useExtrinsicGuess`). Default `None`.
    pub initial_guess: Option<Isometry3<f64>>,
}

impl Default for PnpConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            pixel_sigma: None,
            initial_guess: None,
        }
    }
}

impl PnpConfig {
    /// Set the maximum number of iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Use a known pixel noise (per coordinate) for the covariance.
    pub fn pixel_sigma(mut self, sigma: f64) -> Self {
        self.pixel_sigma = Some(sigma);
        self
    }
    /// Start the refinement from this `camera_from_object` instead of the closed form.
    pub fn initial_guess(mut self, camera_from_object: Isometry3<f64>) -> Self {
        self.initial_guess = Some(camera_from_object);
        self
    }
}

/// How [`solve_pnp`] initialised the refinement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PnpInit {
    /// Normalised DLT of `[R | t]` (non-coplanar points).
    Dlt,
    /// Plane-to-image homography (coplanar points).
    Homography,
    /// [`PnpConfig::initial_guess`].
    Guess,
}

/// The result of [`solve_pnp`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PnpSolution {
    /// The pose: `X_camera = camera_from_object * X_object`.
    pub camera_from_object: Isometry3<f64>,
    /// RMS over points of the reprojection distance, px (per coordinate: / sqrt(2)).
    pub rms_px: f64,
    /// Per point, predicted minus observed pixel.
    pub residuals: Vec<Vector2<f64>>,
    /// First-order covariance, 6x6, of `(w, t)`: `w` the rotation vector of the error
    /// `R_true = R exp([w]x)` (object frame, rad), then the translation (length unit of
    /// the object points). `sigma^2 (J^T J)^-1` with [`PnpConfig::pixel_sigma`], else
    /// `s^2 (J^T J)^-1` with `s^2 = SS / (2n - 6)`.
    pub covariance: Matrix6<f64>,
    /// Levenberg-Marquardt iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
    /// How the refinement was started.
    pub init: PnpInit,
    /// Coplanar points without a guess: the RMS reprojection error, px, of the other
    /// local minimum, the plane's tilt mirrored about the line of sight (both are
    /// refined, the better returned). Close to [`Self::rms_px`], the pose's tilt is
    /// weakly determined (a small or distant plane). `None` otherwise.
    pub alternative_rms_px: Option<f64>,
}

impl PnpSolution {
    /// Standard deviations `sqrt(diag(covariance))`: rotation (rad), then translation.
    pub fn std(&self) -> Vector6<f64> {
        self.covariance.diagonal().map(|v| v.max(0.0).sqrt())
    }
}

/// Estimate `camera_from_object` from object points and their observed pixels.
///
/// See the module docs for the method. Corresponds to OpenCV's `cv::solvePnP` with
/// `SOLVEPNP_ITERATIVE` (which also starts from the DLT or a homography, and refines by
/// LM on the reprojection error).
///
/// # Errors
/// - [`GeometryError::LengthMismatch`] if `object` and `pixels` differ in length.
/// - [`GeometryError::NotEnoughPoints`]: fewer than 4 points, or fewer than 6 for
///   non-coplanar points without a guess.
/// - [`GeometryError::NonFinite`] for NaN / infinite input;
///   [`GeometryError::InvalidParameter`] for a bad `pixel_sigma`.
/// - [`GeometryError::Degenerate`] when the object points coincide or are collinear, the
///   correspondences do not determine the pose (e.g. a plane seen edge-on), or
///   `J^T J` is singular at the solution.
/// - [`GeometryError::BehindCamera`] when the best closed-form pose (or the guess) puts
///   an object point on or behind the camera's principal plane.
/// - Undistortion errors of [`Camera::normalized_from_pixel`].
pub fn solve_pnp(
    camera: &Camera,
    object: &[Point3<f64>],
    pixels: &[Point2<f64>],
    config: &PnpConfig,
) -> Result<PnpSolution> {
    if object.len() != pixels.len() {
        return Err(GeometryError::LengthMismatch {
            what: "object points and pixels",
            left: object.len(),
            right: pixels.len(),
        });
    }
    let n = object.len();
    if n < 4 {
        return Err(GeometryError::NotEnoughPoints { needed: 4, got: n });
    }
    check_finite("object points", object)?;
    check_finite("pixels", pixels)?;
    if let Some(s) = config.pixel_sigma
        && !(s.is_finite() && s > 0.0)
    {
        return Err(GeometryError::InvalidParameter {
            name: "pixel_sigma",
            reason: format!("must be finite and positive, got {s}"),
        });
    }
    let shape = Shape::of(object)?;
    // The homography of the planar start (normalised image from centred plane
    // coordinates), kept for the IPPE poses.
    let mut homography = None;
    let (initial, init) = match config.initial_guess {
        Some(g) => {
            let t = g.translation.vector;
            let q = g.rotation.coords;
            if t.iter().chain(q.iter()).any(|v| !v.is_finite()) {
                return Err(GeometryError::NonFinite {
                    what: "initial guess",
                    index: 0,
                });
            }
            (g, PnpInit::Guess)
        }
        None => {
            let normalized = pixels
                .iter()
                .map(|p| camera.normalized_from_pixel(p))
                .collect::<Result<Vec<_>>>()?;
            if shape.planar {
                let (start, h) = init_homography(object, &normalized, &shape)?;
                homography = Some(h);
                (start, PnpInit::Homography)
            } else if n < 6 {
                return Err(GeometryError::NotEnoughPoints { needed: 6, got: n });
            } else {
                (init_dlt(object, &normalized)?, PnpInit::Dlt)
            }
        }
    };
    if let Some(z) = object.iter().map(|p| (initial * p).z).find(|z| !(*z > 0.0)) {
        return Err(GeometryError::BehindCamera { z });
    }

    let (problem, report) = refine(camera, object, pixels, &initial, config)?;
    // A plane seen under weak perspective has two poses that fit nearly as well, its tilt
    // mirrored about the line of sight (Collins & Bartoli 2014, IPPE; OpenCV's
    // `SOLVEPNP_IPPE` returns both). The homography start falls in either basin (the worse
    // one in 39 of 300 4-point draws of a 25 x 20 mm plate at 800 mm, f = 2048 px, with
    // 0.1 px noise), so both IPPE poses are refined as well and the best minimum kept.
    let mut alternative_rms_px = None;
    let (problem, report) = if let Some(h) = &homography {
        let mut best = (problem, report);
        for start in ippe_poses(h, &shape).into_iter().flatten() {
            if !object.iter().all(|p| (start * p).z > 0.0) {
                continue;
            }
            let Ok((p2, r2)) = refine(camera, object, pixels, &start, config) else {
                continue;
            };
            let pose = p2.pose(&r2.params);
            let same = pose
                .rotation
                .angle_to(&best.0.pose(&best.1.params).rotation)
                < SAME_MINIMUM_RAD;
            if r2.cost < best.1.cost {
                if !same {
                    alternative_rms_px = Some(rms(&best.1.residuals, n));
                }
                best = (p2, r2);
            } else if !same {
                let r = rms(&r2.residuals, n);
                alternative_rms_px = Some(alternative_rms_px.map_or(r, |a: f64| a.min(r)));
            }
        }
        best
    } else {
        (problem, report)
    };
    let camera_from_object = problem.pose(&report.params);
    let covariance = covariance(&report, config.pixel_sigma)?;
    let residuals: Vec<Vector2<f64>> = (0..n)
        .map(|i| Vector2::new(report.residuals[2 * i], report.residuals[2 * i + 1]))
        .collect();
    let rms_px = rms(&report.residuals, n);
    Ok(PnpSolution {
        camera_from_object,
        rms_px,
        residuals,
        covariance,
        iterations: report.iterations,
        converged: report.termination.converged(),
        init,
        alternative_rms_px,
    })
}

/// The 6x6 covariance at the solution, in the local rotation increment there.
///
/// The solver's parameter is `w` in `R = R_0 exp([w]x)`; an increment `dw` at the
/// solution `w*` is the local rotation `J_r(w*) dw`, so the covariance is mapped by
/// `diag(J_r(w*), I)`.
fn covariance(report: &Report, sigma: Option<f64>) -> Result<Matrix6<f64>> {
    let cov = match sigma {
        Some(s) => report.covariance_with_sigma(s)?,
        None => report.covariance()?,
    };
    let w = Vector3::new(report.params[0], report.params[1], report.params[2]);
    let mut t = Matrix6::identity();
    t.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&right_jacobian(&w));
    let c = Matrix6::from_fn(|r, c| cov[(r, c)]);
    Ok(t * c * t.transpose())
}

/// Two refined poses closer than this (rad) are the same local minimum.
const SAME_MINIMUM_RAD: f64 = 1e-4;

fn rms(residuals: &DVector<f64>, n: usize) -> f64 {
    (residuals.norm_squared() / n as f64).sqrt()
}

/// Levenberg-Marquardt from `initial`.
fn refine<'a>(
    camera: &'a Camera,
    object: &'a [Point3<f64>],
    pixels: &'a [Point2<f64>],
    initial: &Isometry3<f64>,
    config: &PnpConfig,
) -> Result<(PnpProblem<'a>, Report)> {
    let problem = PnpProblem {
        camera,
        object,
        pixels,
        rotation0: initial.rotation.to_rotation_matrix().into_inner(),
    };
    let t0 = initial.translation.vector;
    let x0 = DVector::from_vec(vec![0.0, 0.0, 0.0, t0.x, t0.y, t0.z]);
    let report = LevenbergMarquardt::default()
        .max_iterations(config.max_iterations)
        .solve(&problem, x0)?;
    Ok((problem, report))
}

/// The two IPPE poses (Collins & Bartoli 2014, "Infinitesimal Plane-Based Pose
/// Estimation", sec. 4) of the plane-to-image homography at the points' centroid: the
/// plane's two tilts that agree to first order there. `None` when the homography does
/// not give them (degenerate Jacobian).
///
/// With `G` the homography from centred plane coordinates `u` to normalised image
/// points, `v` the image of the centroid and `J` the Jacobian of `u -> v` there: with
/// `R_v` any rotation taking `e_z` to the ray of `v`, `[I | -v] R_v = [B | 0]`, and the
/// upper-left 2x2 block of `R_v^T R` is `A / gamma`, `A = B^-1 J`, `gamma` the larger
/// singular value of `A`. The third row's first two entries complete its columns to
/// unit length, with either sign: the two poses. The depth of the centroid is `1 / gamma`.
fn ippe_poses(g: &Matrix3<f64>, shape: &Shape) -> [Option<Isometry3<f64>>; 2] {
    ippe_pair(g, shape).unwrap_or([None, None])
}

fn ippe_pair(g: &Matrix3<f64>, shape: &Shape) -> Option<[Option<Isometry3<f64>>; 2]> {
    let g = *g;
    if g[(2, 2)].abs() < f64::EPSILON {
        return None;
    }
    let v = Vector2::new(g[(0, 2)] / g[(2, 2)], g[(1, 2)] / g[(2, 2)]);
    let j = Matrix2::from_fn(|r, c| (g[(r, c)] - v[r] * g[(2, c)]) / g[(2, 2)]);
    let ray = Vector3::new(v.x, v.y, 1.0).normalize();
    let rv = UnitQuaternion::rotation_between(&Vector3::z(), &ray)?
        .to_rotation_matrix()
        .into_inner();
    let m = nalgebra::Matrix2x3::new(1.0, 0.0, -v.x, 0.0, 1.0, -v.y) * rv;
    let b = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let a = b.try_inverse()? * j;
    let gamma = a.svd(false, false).singular_values.max();
    if !(gamma > 0.0 && gamma.is_finite()) {
        return None;
    }
    let rt = a / gamma;
    let b0 = (1.0 - rt[(0, 0)].powi(2) - rt[(1, 0)].powi(2))
        .max(0.0)
        .sqrt();
    let mut b1 = (1.0 - rt[(0, 1)].powi(2) - rt[(1, 1)].powi(2))
        .max(0.0)
        .sqrt();
    if rt[(0, 0)] * rt[(0, 1)] + rt[(1, 0)] * rt[(1, 1)] > 0.0 {
        b1 = -b1;
    }
    let t = Vector3::new(v.x, v.y, 1.0) / gamma;
    let plane_from_object = shape.plane_from_object();
    let pose = |sign: f64| {
        let c0 = Vector3::new(rt[(0, 0)], rt[(1, 0)], sign * b0);
        let c1 = Vector3::new(rt[(0, 1)], rt[(1, 1)], sign * b1);
        let r = nearest_rotation(&Matrix3::from_columns(&[c0, c1, c0.cross(&c1)]))?;
        Some(isometry(&(rv * r), &t) * plane_from_object)
    };
    Some([pose(1.0), pose(-1.0)])
}

/// The shape of the object point set: centroid, principal axes, coplanarity.
struct Shape {
    centroid: Point3<f64>,
    /// Principal axes, largest spread first, right-handed (columns).
    axes: Matrix3<f64>,
    planar: bool,
}

impl Shape {
    /// Centred plane coordinates `E^T (X - c)` as a rigid map (z = 0 on the plane).
    fn plane_from_object(&self) -> Isometry3<f64> {
        let et = self.axes.transpose();
        isometry(&et, &(-(et * self.centroid.coords)))
    }

    fn of(points: &[Point3<f64>]) -> Result<Self> {
        let n = points.len() as f64;
        let centroid = Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n);
        let mut scatter = Matrix3::zeros();
        for p in points {
            let d = p - centroid;
            scatter += d * d.transpose();
        }
        let rms = (scatter.trace() / n).sqrt();
        let magnitude = centroid.coords.norm().max(rms);
        if !(rms > COINCIDENT_RELATIVE * magnitude) || rms == 0.0 {
            return Err(GeometryError::Degenerate {
                reason: "all object points coincide".into(),
            });
        }
        let eig =
            SymmetricEigen::try_new(scatter, EIGEN_EPS, EIGEN_MAX_ITERATIONS).ok_or_else(|| {
                GeometryError::Degenerate {
                    reason: "eigen-decomposition of the object points' scatter did not converge"
                        .into(),
                }
            })?;
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
        let s: Vec<f64> = order
            .iter()
            .map(|&k| eig.eigenvalues[k].max(0.0).sqrt())
            .collect();
        if !(s[1] > COLLINEAR_RATIO * s[0]) {
            return Err(GeometryError::Degenerate {
                reason: "the object points are collinear: the rotation about their line is \
                         undetermined; use points spanning a plane or a volume"
                    .into(),
            });
        }
        let e1: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();
        let e2: Vector3<f64> = eig.eigenvectors.column(order[1]).into_owned();
        let e3 = e1.cross(&e2);
        Ok(Self {
            centroid,
            axes: Matrix3::from_columns(&[e1, e2, e3]),
            planar: s[2] < PLANAR_RATIO * s[1],
        })
    }
}

/// Normalised DLT of `P ~ [R | t]` from non-coplanar points.
fn init_dlt(object: &[Point3<f64>], normalized: &[Point2<f64>]) -> Result<Isometry3<f64>> {
    let n = object.len();
    let t2 = Normalization::of("normalised image points", normalized)?;
    // 3-D isotropic normalisation: centroid to the origin, RMS distance sqrt(3).
    let c = object.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
    let rms = (object
        .iter()
        .map(|p| (p.coords - c).norm_squared())
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let s3 = 3f64.sqrt() / rms;
    let mut a = DMatrix::<f64>::zeros(2 * n, 12);
    for (i, (p, x)) in object.iter().zip(normalized).enumerate() {
        let q = (p.coords - c) * s3;
        let xh = [q.x, q.y, q.z, 1.0];
        let u = t2.apply(x);
        // u (p3 . X) - p1 . X = 0 and v (p3 . X) - p2 . X = 0.
        for k in 0..4 {
            a[(2 * i, k)] = -xh[k];
            a[(2 * i, 8 + k)] = u.x * xh[k];
            a[(2 * i + 1, 4 + k)] = -xh[k];
            a[(2 * i + 1, 8 + k)] = u.y * xh[k];
        }
    }
    let svd = crate::linalg::svd(&a, false)?;
    let sv = &svd.singular_values;
    if !(sv[sv.len() - 2] > 1e-10 * sv[0]) {
        return Err(GeometryError::Degenerate {
            reason: "the correspondences do not determine a unique projection matrix".into(),
        });
    }
    let h = svd.null_vector();
    let pn = Matrix3x4::from_fn(|r, k| h[4 * r + k]);
    // Undo the normalisations: P = T2^-1 P_n T3.
    let mut t3 = nalgebra::Matrix4::<f64>::identity() * s3;
    t3[(3, 3)] = 1.0;
    t3.fixed_view_mut::<3, 1>(0, 3).copy_from(&(-c * s3));
    let mut p = t2.inverse_matrix() * pn * t3;
    // Sign: most points in front (positive projective depth).
    let front: isize = object
        .iter()
        .map(|x| {
            let d = p.row(2).dot(&Vector4::new(x.x, x.y, x.z, 1.0).transpose());
            if d > 0.0 { 1 } else { -1 }
        })
        .sum();
    if front < 0 {
        p = -p;
    }
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let r = nearest_rotation(&m).ok_or_else(|| GeometryError::Degenerate {
        reason: "SVD of the DLT rotation block did not converge".into(),
    })?;
    let scale = (r.transpose() * m).trace() / 3.0;
    if !(scale > 0.0) {
        return Err(GeometryError::Degenerate {
            reason: "the DLT projection matrix has no positive-scale rotation part".into(),
        });
    }
    let t = p.column(3) / scale;
    Ok(isometry(&r, &t))
}

/// Zhang's homography initialisation for coplanar points: the start, and the homography
/// (normalised image from centred plane coordinates) it came from.
fn init_homography(
    object: &[Point3<f64>],
    normalized: &[Point2<f64>],
    shape: &Shape,
) -> Result<(Isometry3<f64>, Matrix3<f64>)> {
    // Plane coordinates: p_plane = E^T (X - c), E the principal axes.
    let e = shape.axes;
    let plane: Vec<Point2<f64>> = object
        .iter()
        .map(|p| {
            let q = e.transpose() * (p - shape.centroid);
            Point2::new(q.x, q.y)
        })
        .collect();
    let h = *homography::dlt(normalized, &plane)?.image_from_plane();
    let (h1, h2, h3) = (h.column(0), h.column(1), h.column(2));
    let mut lambda = 2.0 / (h1.norm() + h2.norm());
    // The centroid (plane origin) must be in front.
    if h3.z < 0.0 {
        lambda = -lambda;
    }
    let (r1, r2) = (h1 * lambda, h2 * lambda);
    let m = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let r = nearest_rotation(&m).ok_or_else(|| GeometryError::Degenerate {
        reason: "SVD of the homography rotation block did not converge".into(),
    })?;
    let t: Vector3<f64> = h3 * lambda;
    // camera_from_object = camera_from_plane * plane_from_object.
    let camera_from_plane = isometry(&r, &t);
    Ok((camera_from_plane * shape.plane_from_object(), h))
}

fn isometry(r: &Matrix3<f64>, t: &Vector3<f64>) -> Isometry3<f64> {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    Isometry3::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// LM problem: parameters `(w, t)`, `R = R_0 exp([w]x)`.
struct PnpProblem<'a> {
    camera: &'a Camera,
    object: &'a [Point3<f64>],
    pixels: &'a [Point2<f64>],
    rotation0: Matrix3<f64>,
}

impl PnpProblem<'_> {
    fn rotation(&self, x: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
        let w = Vector3::new(x[0], x[1], x[2]);
        (
            self.rotation0 * rotation_from_rotation_vector(&w).into_inner(),
            w,
        )
    }

    fn pose(&self, x: &DVector<f64>) -> Isometry3<f64> {
        let (r, _) = self.rotation(x);
        // Re-orthonormalise through the quaternion: R_0 exp(w) is a rotation to rounding.
        // (`from_matrix` iterates from the identity and can fail near 180 degrees.)
        let q =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
        Isometry3::from_parts(Translation3::new(x[3], x[4], x[5]), q)
    }
}

impl Problem for PnpProblem<'_> {
    type Error = GeometryError;
    fn residual_count(&self) -> usize {
        2 * self.object.len()
    }
    fn parameter_count(&self) -> usize {
        6
    }
    fn block_size(&self) -> usize {
        2
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let (r, _) = self.rotation(x);
        let t = Vector3::new(x[3], x[4], x[5]);
        for (i, (p, obs)) in self.object.iter().zip(self.pixels).enumerate() {
            let pc = Point3::from(r * p.coords + t);
            let px = self.camera.project(&pc)?;
            out[2 * i] = px.x - obs.x;
            out[2 * i + 1] = px.y - obs.y;
        }
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        let (r, w) = self.rotation(x);
        let jr = right_jacobian(&w);
        let t = Vector3::new(x[3], x[4], x[5]);
        for (i, p) in self.object.iter().enumerate() {
            let pc = Point3::from(r * p.coords + t);
            let j = self.camera.project_with_jacobians(&pc)?.wrt_point;
            // d(R_0 exp(w) X)/dw = -R [X]x J_r(w).
            let d_rot = j * (-r * skew(&p.coords) * jr);
            for k in 0..3 {
                out[(2 * i, k)] = d_rot[(0, k)];
                out[(2 * i + 1, k)] = d_rot[(1, k)];
                out[(2 * i, 3 + k)] = j[(0, k)];
                out[(2 * i + 1, 3 + k)] = j[(1, k)];
            }
        }
        Ok(())
    }
}

/// The rotation vector of `a^T b` (the local error of `b` relative to `a`).
#[cfg(test)]
fn rotation_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Vector3<f64> {
    crate::rotation::rotation_vector_from_rotation(
        &(a.rotation.inverse() * b.rotation).to_rotation_matrix(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Distortion, Intrinsics};
    use crate::rotation::EulerZyx;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn camera() -> Camera {
        Camera::new(
            Intrinsics::new(1200.0, 1195.0, 2.0, 640.0, 480.0).unwrap(),
            Distortion::from_opencv(&[-0.2, 0.07, 8e-4, -5e-4, -0.01]).unwrap(),
        )
        .with_image_size(1280, 960)
    }

    fn pose() -> Isometry3<f64> {
        let r = EulerZyx::from_degrees(25.0, -15.0, 160.0).to_rotation();
        Isometry3::from_parts(
            Translation3::new(30.0, -20.0, 700.0),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    fn volume_points(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| {
                Point3::new(
                    rng.random_range(-150.0..150.0),
                    rng.random_range(-120.0..120.0),
                    rng.random_range(-80.0..80.0),
                )
            })
            .collect()
    }

    fn grid_points() -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        for i in 0..7 {
            for j in 0..5 {
                v.push(Point3::new(
                    i as f64 * 40.0 - 100.0,
                    j as f64 * 40.0 - 60.0,
                    0.0,
                ));
            }
        }
        v
    }

    fn project(cam: &Camera, pose: &Isometry3<f64>, pts: &[Point3<f64>]) -> Vec<Point2<f64>> {
        pts.iter()
            .map(|p| cam.project(&(pose * p)).unwrap())
            .collect()
    }

    fn assert_exact(sol: &PnpSolution, truth: &Isometry3<f64>) {
        let dr = rotation_error(truth, &sol.camera_from_object).norm();
        let dt = (sol.camera_from_object.translation.vector - truth.translation.vector).norm();
        assert!(
            dr < 1e-9 && dt < 1e-9,
            "rotation {dr:e} rad, translation {dt:e}"
        );
        assert!(sol.rms_px < 1e-9, "{}", sol.rms_px);
        assert!(sol.converged);
    }

    #[test]
    fn exact_recovery_non_coplanar_with_distortion() {
        let cam = camera();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let truth = pose();
        for n in [6, 10, 40] {
            let obj = volume_points(&mut rng, n);
            let px = project(&cam, &truth, &obj);
            let sol = solve_pnp(&cam, &obj, &px, &PnpConfig::default()).unwrap();
            assert_eq!(sol.init, PnpInit::Dlt);
            assert_exact(&sol, &truth);
        }
    }

    #[test]
    fn exact_recovery_coplanar_with_distortion() {
        let cam = camera();
        let truth = pose();
        let obj = grid_points();
        let px = project(&cam, &truth, &obj);
        let sol = solve_pnp(&cam, &obj, &px, &PnpConfig::default()).unwrap();
        assert_eq!(sol.init, PnpInit::Homography);
        assert_exact(&sol, &truth);
        // A tilted plane off the origin, 4 points.
        let tilt = isometry(
            EulerZyx::from_degrees(10.0, 35.0, -20.0)
                .to_rotation()
                .matrix(),
            &Vector3::new(40.0, 10.0, -30.0),
        );
        let obj: Vec<_> = [(0.0, 0.0), (120.0, 0.0), (110.0, 90.0), (-10.0, 80.0)]
            .iter()
            .map(|&(a, b)| tilt * Point3::new(a, b, 0.0))
            .collect();
        let px = project(&cam, &truth, &obj);
        let sol = solve_pnp(&cam, &obj, &px, &PnpConfig::default()).unwrap();
        assert_eq!(sol.init, PnpInit::Homography);
        assert_exact(&sol, &truth);
    }

    /// Small plates far away (weak perspective): the two tilt minima fit nearly alike,
    /// and the homography start falls in the worse one for some draws (39 of 300 here).
    /// The returned pose fits at least as well as the minimum of the true pose's basin in
    /// every draw.
    #[test]
    fn planar_pose_is_the_better_of_the_two_tilt_minima() {
        let cam = Camera::new(
            Intrinsics::new(2048.0, 2048.0, 0.0, 511.5, 383.5).unwrap(),
            Distortion::none(),
        );
        let noise = Normal::new(0.0, 0.1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut single_start_worse = 0;
        for _ in 0..300 {
            let truth = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-50.0..50.0),
                    800.0,
                ),
                UnitQuaternion::from_euler_angles(
                    rng.random_range(0.17..0.52),
                    0.0,
                    rng.random_range(0.0..6.0),
                ),
            );
            // One point in each quadrant of a 50 x 40 mm plate: well spread by
            // construction (three points bunched near a line are a different problem).
            let object: Vec<Point3<f64>> = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .iter()
                .map(|&(sx, sy)| {
                    Point3::new(
                        sx * rng.random_range(4.0..12.5),
                        sy * rng.random_range(3.0..10.0),
                        0.0,
                    )
                })
                .collect();
            let px: Vec<Point2<f64>> = project(&cam, &truth, &object)
                .iter()
                .map(|p| p + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)))
                .collect();
            let Ok(shape) = Shape::of(&object) else {
                continue;
            };
            let Ok(sol) = solve_pnp(&cam, &object, &px, &PnpConfig::default()) else {
                continue;
            };
            // The minimum of the true pose's basin: the answer is at least as good.
            let best = solve_pnp(
                &cam,
                &object,
                &px,
                &PnpConfig::default().initial_guess(truth),
            )
            .unwrap()
            .rms_px;
            assert!(sol.rms_px <= best + 1e-9, "{} > {best}", sol.rms_px);
            // Both tilts are tried; when they end in different minima, the other is
            // reported and is not better.
            if let Some(alt) = sol.alternative_rms_px {
                assert!(alt >= sol.rms_px);
            }
            // What the homography start alone would have returned.
            let normalized: Vec<Point2<f64>> = px
                .iter()
                .map(|p| cam.normalized_from_pixel(p).unwrap())
                .collect();
            let (init, _) = init_homography(&object, &normalized, &shape).unwrap();
            let (_, single) = refine(&cam, &object, &px, &init, &PnpConfig::default()).unwrap();
            single_start_worse += usize::from(rms(&single.residuals, 4) > sol.rms_px + 1e-9);
        }
        assert!(
            single_start_worse > 0,
            "the draws do not exercise the ambiguity"
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let cam = camera();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let obj = volume_points(&mut rng, 8);
        let truth = pose();
        let px = project(&cam, &truth, &obj);
        let problem = PnpProblem {
            camera: &cam,
            object: &obj,
            pixels: &px,
            rotation0: *truth.rotation.to_rotation_matrix().matrix(),
        };
        let x = DVector::from_vec(vec![0.05, -0.03, 0.04, 25.0, -10.0, 710.0]);
        let check = crate::lsq::check_jacobian(&problem, &x, 1e-6).unwrap();
        assert!(check.max_relative_error < 1e-6, "{check:?}");
    }

    /// Reported standard deviations against the Monte Carlo spread.
    #[test]
    fn covariance_matches_monte_carlo() {
        let cam = camera();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let truth = pose();
        let sigma = 0.5;
        let noise = Normal::new(0.0, sigma).unwrap();
        for planar in [false, true] {
            let obj = if planar {
                grid_points()
            } else {
                volume_points(&mut rng, 20)
            };
            let clean = project(&cam, &truth, &obj);
            let trials = 500;
            let mut sum_sq = Vector6::<f64>::zeros();
            let mut reported = Vector6::<f64>::zeros();
            let mut reported_estimated = Vector6::<f64>::zeros();
            for _ in 0..trials {
                let px: Vec<_> = clean
                    .iter()
                    .map(|p| {
                        Point2::new(p.x + noise.sample(&mut rng), p.y + noise.sample(&mut rng))
                    })
                    .collect();
                let known =
                    solve_pnp(&cam, &obj, &px, &PnpConfig::default().pixel_sigma(sigma)).unwrap();
                let est = solve_pnp(&cam, &obj, &px, &PnpConfig::default()).unwrap();
                assert!(known.converged);
                // Error in the solution's own parametrisation: R_true = R exp(w).
                let w = rotation_error(&known.camera_from_object, &truth);
                let dt = truth.translation.vector - known.camera_from_object.translation.vector;
                let e = Vector6::new(w.x, w.y, w.z, dt.x, dt.y, dt.z);
                sum_sq += e.component_mul(&e);
                reported += known.std();
                reported_estimated += est.std();
            }
            let mc = (sum_sq / trials as f64).map(f64::sqrt);
            let rep = reported / trials as f64;
            let rep_est = reported_estimated / trials as f64;
            let ratio = rep.component_div(&mc);
            let ratio_est = rep_est.component_div(&mc);
            println!("planar {planar}: reported/MC std, known sigma {ratio:?}");
            println!("planar {planar}: reported/MC std, estimated sigma {ratio_est:?}");
            for k in 0..6 {
                assert!(
                    (ratio[k] - 1.0).abs() < 0.15,
                    "planar {planar} k {k}: {ratio:?}"
                );
                assert!(
                    (ratio_est[k] - 1.0).abs() < 0.15,
                    "planar {planar} k {k}: {ratio_est:?}"
                );
            }
        }
    }

    #[test]
    fn guess_is_used_and_refined() {
        let cam = camera();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let obj = volume_points(&mut rng, 5);
        let truth = pose();
        let px = project(&cam, &truth, &obj);
        // 5 non-coplanar points: no DLT, but a guess works.
        assert!(matches!(
            solve_pnp(&cam, &obj, &px, &PnpConfig::default()),
            Err(GeometryError::NotEnoughPoints { needed: 6, got: 5 })
        ));
        let guess = Isometry3::from_parts(
            Translation3::new(20.0, -10.0, 650.0),
            truth.rotation * UnitQuaternion::from_scaled_axis(Vector3::new(0.05, -0.04, 0.03)),
        );
        let sol = solve_pnp(&cam, &obj, &px, &PnpConfig::default().initial_guess(guess)).unwrap();
        assert_eq!(sol.init, PnpInit::Guess);
        assert_exact(&sol, &truth);
    }

    #[test]
    fn bad_input_is_an_error() {
        let cam = camera();
        let truth = pose();
        let obj = grid_points();
        let px = project(&cam, &truth, &obj);
        let cfg = PnpConfig::default();
        assert!(matches!(
            solve_pnp(&cam, &obj[..5], &px[..4], &cfg),
            Err(GeometryError::LengthMismatch { .. })
        ));
        assert!(matches!(
            solve_pnp(&cam, &obj[..3], &px[..3], &cfg),
            Err(GeometryError::NotEnoughPoints { needed: 4, got: 3 })
        ));
        let mut nan = px.clone();
        nan[2].x = f64::NAN;
        assert!(matches!(
            solve_pnp(&cam, &obj, &nan, &cfg),
            Err(GeometryError::NonFinite { .. })
        ));
        assert!(matches!(
            solve_pnp(&cam, &obj, &px, &cfg.pixel_sigma(-1.0)),
            Err(GeometryError::InvalidParameter { .. })
        ));
        // Coincident object points.
        let same = vec![Point3::new(1.0, 2.0, 3.0); 8];
        assert!(matches!(
            solve_pnp(&cam, &same, &px[..8], &cfg),
            Err(GeometryError::Degenerate { .. })
        ));
        // Collinear object points.
        let line: Vec<_> = (0..8)
            .map(|i| Point3::new(i as f64 * 10.0, i as f64 * 5.0, 0.0))
            .collect();
        let lpx = project(&cam, &truth, &line);
        assert!(matches!(
            solve_pnp(&cam, &line, &lpx, &cfg),
            Err(GeometryError::Degenerate { .. })
        ));
        // A plane seen edge-on (it contains the camera centre): all pixels collinear.
        let edge = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 700.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0)),
        );
        let flat: Vec<_> = obj.iter().map(|p| Point3::new(p.x, p.y, 0.0)).collect();
        let epx: Vec<_> = flat
            .iter()
            .map(|p| {
                let q = edge * p;
                cam.intrinsics
                    .pixel_from_normalized(&Point2::new(q.x / q.z, 0.0))
            })
            .collect();
        let nodist = Camera::new(cam.intrinsics, Distortion::none());
        assert!(matches!(
            solve_pnp(&nodist, &flat, &epx, &cfg),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn points_behind_the_camera_are_an_error() {
        // A pinhole "sees" points behind it through x = X/Z: such pixels have no pose
        // with every point in front.
        let cam = Camera::new(camera().intrinsics, Distortion::none());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let obj = volume_points(&mut rng, 12);
        let truth = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 40.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.2, 0.0)),
        );
        let px: Vec<_> = obj
            .iter()
            .map(|p| {
                let q = truth * p;
                cam.intrinsics
                    .pixel_from_normalized(&Point2::new(q.x / q.z, q.y / q.z))
            })
            .collect();
        assert!(obj.iter().any(|p| (truth * p).z < 0.0));
        assert!(matches!(
            solve_pnp(&cam, &obj, &px, &PnpConfig::default()),
            Err(GeometryError::BehindCamera { .. })
        ));
    }
}
