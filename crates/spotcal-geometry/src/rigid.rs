//! Weighted rigid (and similarity) fits between corresponding point sets.
//!
//! Every fit minimises `sum_i w_i |dst_i - (R src_i + t)|^2` (times `s` for the
//! similarity), so the result maps source coordinates to destination coordinates and is
//! named `dst_from_src`.
//!
//! OpenCV's nearest relatives are `cv::estimateAffine3D` (a general affine map, or with
//! `force_rotation` a similarity, inside RANSAC, unweighted) and
//! `cv::estimateAffinePartial2D` (a 4-dof similarity inside RANSAC); neither is a
//! weighted least-squares rigid fit, so results differ.

use nalgebra::{
    Isometry2, Isometry3, Matrix3, Matrix4, Point2, Point3, SymmetricEigen, Translation2,
    Translation3, UnitComplex, UnitQuaternion, Vector2, Vector3,
};

use crate::error::check_finite;
use crate::{GeometryError, Result};

/// The scatter eigenvalue ratio `lambda_2 / lambda_1` below which a 3-D point set counts
/// as collinear (the point spread across the line is below `1e-5` of the spread along
/// it). The rotation about that line is then determined only by noise.
const COLLINEAR_RATIO: f64 = 1e-10;

/// Relative size (of the largest coordinate) below which the spread of a point set is
/// rounding noise, i.e. the points coincide.
const COINCIDENT_RELATIVE: f64 = 1e-12;

/// Convergence tolerance of the 3x3 / 4x4 SVD and eigen-solvers (nalgebra's default).
const EIGEN_EPS: f64 = 5.0 * f64::EPSILON;

/// Iteration cap for those solvers: they converge in a few dozen sweeps on finite input;
/// the cap turns a pathological input into an error instead of an endless loop.
const MAX_ITERATIONS: usize = 1000;

fn overflow() -> GeometryError {
    GeometryError::Degenerate {
        reason: "coordinates too large: the point moments overflow".to_string(),
    }
}

/// A weighted rigid fit in 3-D.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RigidFit3 {
    /// The fitted motion: `dst ≈ dst_from_src * src`.
    pub dst_from_src: Isometry3<f64>,
    /// Weighted RMS residual distance `sqrt(sum w_i |r_i|^2 / sum w_i)`, in the input's
    /// length unit.
    pub rms: f64,
}

/// A weighted similarity fit in 3-D: `dst ≈ scale * (R src) + t`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SimilarityFit3 {
    /// Rotation and translation: `dst ≈ scale * (dst_from_src.rotation * src) +
    /// dst_from_src.translation`. Use [`SimilarityFit3::transform_point`] to apply it.
    pub dst_from_src: Isometry3<f64>,
    /// The scale factor, > 0.
    pub scale: f64,
    /// Weighted RMS residual distance `sqrt(sum w_i |r_i|^2 / sum w_i)`.
    pub rms: f64,
}

impl SimilarityFit3 {
    /// Apply the fitted similarity to a source point.
    pub fn transform_point(&self, p: &Point3<f64>) -> Point3<f64> {
        let rotated = self.dst_from_src.rotation * p.coords * self.scale;
        Point3::from(rotated + self.dst_from_src.translation.vector)
    }
}

/// A weighted rigid fit in 2-D.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RigidFit2 {
    /// The fitted motion: `dst ≈ dst_from_src * src`; its angle is in `(-pi, pi]`.
    pub dst_from_src: Isometry2<f64>,
    /// Weighted RMS residual distance `sqrt(sum w_i |r_i|^2 / sum w_i)`.
    pub rms: f64,
}

/// Weighted rigid fit `dst ≈ R src + t` by the SVD of the cross-covariance
/// (Kabsch 1976; Umeyama 1991, eqs. 40-41, with `S = diag(1, 1, sign(det U det V))` so a
/// reflection is never returned).
///
/// `weights` (one per pair, default all 1) must be finite, `>= 0` and have a positive
/// sum; a zero weight removes its pair from the fit.
///
/// # Errors
/// [`GeometryError::LengthMismatch`], [`GeometryError::NotEnoughPoints`] (fewer than 3),
/// [`GeometryError::NonFinite`], [`GeometryError::InvalidParameter`] (bad weights), and
/// [`GeometryError::Degenerate`] when the weighted source or destination points are
/// coincident or collinear (their scatter's second eigenvalue is below `1e-10` of the
/// largest), because the rotation about that line is then undetermined.
pub fn fit_rigid_3d_svd(
    src: &[Point3<f64>],
    dst: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<RigidFit3> {
    let m = Moments3::new(src, dst, weights)?;
    let (rotation, _) = m.umeyama_rotation()?;
    Ok(m.finish_rigid(src, dst, weights, rotation))
}

/// Weighted rigid fit `dst ≈ R src + t` by Horn's closed-form unit quaternion
/// (Horn 1987, "Closed-form solution of absolute orientation using unit quaternions",
/// section 4): the rotation is the eigenvector of the largest eigenvalue of the
/// symmetric 4x4 matrix `N` built from the weighted cross-covariance.
///
/// Gives the same answer as [`fit_rigid_3d_svd`] (both maximise `trace(R^T H)` over
/// rotations); it is kept as an independent check and because its quaternion form is
/// what later refinement steps parametrise. Inputs, weights and errors are as for
/// [`fit_rigid_3d_svd`].
///
/// # Errors
/// As [`fit_rigid_3d_svd`]; also [`GeometryError::Degenerate`] if the largest eigenvalue
/// of `N` is not separated from the next one (the rotation is then not unique).
pub fn fit_rigid_3d_horn(
    src: &[Point3<f64>],
    dst: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<RigidFit3> {
    let m = Moments3::new(src, dst, weights)?;
    // Horn's S_ab = sum w a_src b_dst, i.e. the transpose of our H = sum w dst src^T.
    let s = m.cross.transpose();
    let (sxx, sxy, sxz) = (s[(0, 0)], s[(0, 1)], s[(0, 2)]);
    let (syx, syy, syz) = (s[(1, 0)], s[(1, 1)], s[(1, 2)]);
    let (szx, szy, szz) = (s[(2, 0)], s[(2, 1)], s[(2, 2)]);
    #[rustfmt::skip]
    let n = Matrix4::new(
        sxx + syy + szz, syz - szy,        szx - sxz,        sxy - syx,
        syz - szy,       sxx - syy - szz,  sxy + syx,        szx + sxz,
        szx - sxz,       sxy + syx,        -sxx + syy - szz, syz + szy,
        sxy - syx,       szx + sxz,        syz + szy,        -sxx - syy + szz,
    );
    let eig = SymmetricEigen::try_new(n, EIGEN_EPS, MAX_ITERATIONS).ok_or_else(|| {
        GeometryError::Degenerate {
            reason: "eigen-decomposition of Horn's N matrix did not converge".to_string(),
        }
    })?;
    let k = eig.eigenvalues.imax();
    let largest = eig.eigenvalues[k];
    let second = eig
        .eigenvalues
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != k)
        .map(|(_, &l)| l)
        .fold(f64::NEG_INFINITY, f64::max);
    // The eigenvalues of N are ±σ1 ±σ2 ±σ3 combinations of H's singular values, so their
    // gap is on the scale of |H|; a gap at rounding level means a non-unique rotation.
    let scale = eig.eigenvalues.amax();
    let gap = largest - second;
    if gap.is_nan() || gap <= 1e-12 * scale {
        return Err(GeometryError::Degenerate {
            reason: "Horn's N matrix has a repeated largest eigenvalue: the rotation is not unique"
                .to_string(),
        });
    }
    let v = eig.eigenvectors.column(k);
    let q = nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]);
    let rotation = UnitQuaternion::from_quaternion(q);
    Ok(m.finish_rigid(src, dst, weights, rotation))
}

/// Weighted similarity fit `dst ≈ s R src + t` (Umeyama 1991, eqs. 40-42:
/// `s = trace(D S) / sigma_src^2`).
///
/// Inputs, weights and errors are as for [`fit_rigid_3d_svd`]. The returned `scale` is
/// positive because the source and destination spreads are both checked to be
/// non-degenerate.
///
/// # Errors
/// As [`fit_rigid_3d_svd`].
pub fn fit_similarity_3d(
    src: &[Point3<f64>],
    dst: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<SimilarityFit3> {
    let m = Moments3::new(src, dst, weights)?;
    let (rotation, trace_ds) = m.umeyama_rotation()?;
    let scale = trace_ds / m.src_variance;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(GeometryError::Degenerate {
            reason: format!("similarity scale is not positive ({scale:e})"),
        });
    }
    let t = m.mean_dst.coords - rotation * m.mean_src.coords * scale;
    let dst_from_src = Isometry3::from_parts(Translation3::from(t), rotation);
    let fit = SimilarityFit3 {
        dst_from_src,
        scale,
        rms: 0.0,
    };
    let rms = weighted_rms(
        src.iter()
            .zip(dst)
            .map(|(s, d)| (fit.transform_point(s) - d).norm_squared()),
        weights,
        m.weight_sum,
    );
    Ok(SimilarityFit3 { rms, ..fit })
}

/// Weighted rigid fit `dst ≈ R(angle) src + t` in the plane, in closed form:
/// `angle = atan2(sum w (x × y'), sum w (x · y'))` on the centred points `x` (source) and
/// `y'` (destination) — the 2-D Procrustes solution (Neumayr et al. 2011, eq. 22).
///
/// `weights` as for [`fit_rigid_3d_svd`]. The angle is in `(-pi, pi]`.
///
/// # Errors
/// [`GeometryError::LengthMismatch`], [`GeometryError::NotEnoughPoints`] (fewer than 2),
/// [`GeometryError::NonFinite`], [`GeometryError::InvalidParameter`] (bad weights), and
/// [`GeometryError::Degenerate`] when the weighted source or destination points all
/// coincide, or the weighted cross-covariance vanishes (no rotation is preferred).
pub fn fit_rigid_2d(
    src: &[Point2<f64>],
    dst: &[Point2<f64>],
    weights: Option<&[f64]>,
) -> Result<RigidFit2> {
    let weight_sum = validate(src, dst, weights, 2)?;
    let mean_src = weighted_mean(src, weights, weight_sum);
    let mean_dst = weighted_mean(dst, weights, weight_sum);
    let (mut cross, mut dot, mut var_src, mut var_dst) = (0.0, 0.0, 0.0, 0.0);
    for (i, (s, d)) in src.iter().zip(dst).enumerate() {
        let w = weight(weights, i);
        let x = s - mean_src;
        let y = d - mean_dst;
        cross += w * (x.x * y.y - x.y * y.x);
        dot += w * x.dot(&y);
        var_src += w * x.norm_squared();
        var_dst += w * y.norm_squared();
    }
    if ![cross, dot, var_src, var_dst].iter().all(|x| x.is_finite()) {
        return Err(overflow());
    }
    check_spread_2d("source", src, var_src / weight_sum)?;
    check_spread_2d("destination", dst, var_dst / weight_sum)?;
    if cross.hypot(dot) <= COINCIDENT_RELATIVE * (var_src * var_dst).sqrt() {
        return Err(GeometryError::Degenerate {
            reason: "weighted 2-D cross-covariance vanishes: source and destination are uncorrelated, the rotation is undetermined".to_string(),
        });
    }
    let angle = f64::atan2(cross, dot);
    // atan2 gives -pi for (-0.0, negative); the documented range is (-pi, pi].
    let angle = if angle <= -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        angle
    };
    let rotation = UnitComplex::new(angle);
    let t: Vector2<f64> = mean_dst.coords - rotation * mean_src.coords;
    let dst_from_src = Isometry2::from_parts(Translation2::from(t), rotation);
    let rms = weighted_rms(
        src.iter()
            .zip(dst)
            .map(|(s, d)| (dst_from_src * s - d).norm_squared()),
        weights,
        weight_sum,
    );
    Ok(RigidFit2 { dst_from_src, rms })
}

/// Weighted first and second moments shared by the 3-D fits.
struct Moments3 {
    weight_sum: f64,
    mean_src: Point3<f64>,
    mean_dst: Point3<f64>,
    /// `H = sum w (dst - mean_dst)(src - mean_src)^T / sum w` (Umeyama's Sigma_xy).
    cross: Matrix3<f64>,
    /// `sum w |src - mean_src|^2 / sum w` (Umeyama's sigma_x^2).
    src_variance: f64,
}

impl Moments3 {
    fn new(src: &[Point3<f64>], dst: &[Point3<f64>], weights: Option<&[f64]>) -> Result<Self> {
        let weight_sum = validate(src, dst, weights, 3)?;
        let mean_src = weighted_mean(src, weights, weight_sum);
        let mean_dst = weighted_mean(dst, weights, weight_sum);
        let mut cross = Matrix3::zeros();
        let mut scatter_src = Matrix3::zeros();
        let mut scatter_dst = Matrix3::zeros();
        for (i, (s, d)) in src.iter().zip(dst).enumerate() {
            let w = weight(weights, i);
            let x = s - mean_src;
            let y = d - mean_dst;
            cross += y * x.transpose() * w;
            scatter_src += x * x.transpose() * w;
            scatter_dst += y * y.transpose() * w;
        }
        cross /= weight_sum;
        scatter_src /= weight_sum;
        scatter_dst /= weight_sum;
        // Finite inputs can still overflow when squared (|x| > ~1e154).
        if [cross, scatter_src, scatter_dst]
            .iter()
            .any(|m| m.iter().any(|x| !x.is_finite()))
        {
            return Err(overflow());
        }
        check_spread_3d("source", src, &scatter_src)?;
        check_spread_3d("destination", dst, &scatter_dst)?;
        Ok(Self {
            weight_sum,
            mean_src,
            mean_dst,
            cross,
            src_variance: scatter_src.trace(),
        })
    }

    /// Umeyama's `R = U S V^T` and `trace(D S)` (the latter for the similarity scale).
    fn umeyama_rotation(&self) -> Result<(UnitQuaternion<f64>, f64)> {
        let svd = self
            .cross
            .try_svd_unordered(true, true, EIGEN_EPS, MAX_ITERATIONS);
        let Some((u, v_t, sv)) = svd.and_then(|d| Some((d.u?, d.v_t?, d.singular_values))) else {
            return Err(GeometryError::Degenerate {
                reason: "SVD of the cross-covariance did not converge".to_string(),
            });
        };
        // nalgebra's unordered SVD promises no order; rank the singular values here.
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
        let [k_max, k_mid, k_min] = order;
        let mut s = Vector3::repeat(1.0);
        if u.determinant() * v_t.determinant() < 0.0 {
            s[k_min] = -1.0;
        }
        // The optimum is unique iff sigma_mid + s_min sigma_min > 0 (Umeyama 1991,
        // section III); this also catches rank(H) < 2, i.e. uncorrelated data.
        if sv[k_mid] + s[k_min] * sv[k_min] <= 1e-12 * sv[k_max] {
            return Err(GeometryError::Degenerate {
                reason: "cross-covariance has rank < 2 or a reflection with repeated singular values: the rotation is not unique".to_string(),
            });
        }
        let r = u * Matrix3::from_diagonal(&s) * v_t;
        let trace_ds = sv.dot(&s);
        let rotation =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
        Ok((rotation, trace_ds))
    }

    fn finish_rigid(
        &self,
        src: &[Point3<f64>],
        dst: &[Point3<f64>],
        weights: Option<&[f64]>,
        rotation: UnitQuaternion<f64>,
    ) -> RigidFit3 {
        let t = self.mean_dst.coords - rotation * self.mean_src.coords;
        let dst_from_src = Isometry3::from_parts(Translation3::from(t), rotation);
        let rms = weighted_rms(
            src.iter()
                .zip(dst)
                .map(|(s, d)| (dst_from_src * s - d).norm_squared()),
            weights,
            self.weight_sum,
        );
        RigidFit3 { dst_from_src, rms }
    }
}

/// Check lengths, count, finiteness and weights; return the weight sum.
fn validate<const D: usize>(
    src: &[nalgebra::Point<f64, D>],
    dst: &[nalgebra::Point<f64, D>],
    weights: Option<&[f64]>,
    needed: usize,
) -> Result<f64> {
    if src.len() != dst.len() {
        return Err(GeometryError::LengthMismatch {
            what: "src and dst",
            left: src.len(),
            right: dst.len(),
        });
    }
    if let Some(w) = weights
        && w.len() != src.len()
    {
        return Err(GeometryError::LengthMismatch {
            what: "points and weights",
            left: src.len(),
            right: w.len(),
        });
    }
    if src.len() < needed {
        return Err(GeometryError::NotEnoughPoints {
            needed,
            got: src.len(),
        });
    }
    check_finite("src", src)?;
    check_finite("dst", dst)?;
    let Some(w) = weights else {
        // Exact: a usize count is far below 2^53.
        return Ok(src.len() as f64);
    };
    if let Some(i) = w.iter().position(|x| !x.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "weights",
            index: i,
        });
    }
    if let Some(i) = w.iter().position(|&x| x < 0.0) {
        return Err(GeometryError::InvalidParameter {
            name: "weights",
            reason: format!("weight {i} is negative ({})", w[i]),
        });
    }
    let sum: f64 = w.iter().sum();
    if !(sum > 0.0 && sum.is_finite()) {
        return Err(GeometryError::InvalidParameter {
            name: "weights",
            reason: format!("weights must have a positive finite sum, got {sum}"),
        });
    }
    Ok(sum)
}

/// Weight of pair `i` (1 without weights). Only called with `i < src.len()` after
/// [`validate`] has checked `weights.len() == src.len()`, so the index is in bounds.
fn weight(weights: Option<&[f64]>, i: usize) -> f64 {
    weights.map_or(1.0, |w| w[i])
}

fn weighted_mean<const D: usize>(
    points: &[nalgebra::Point<f64, D>],
    weights: Option<&[f64]>,
    weight_sum: f64,
) -> nalgebra::Point<f64, D> {
    let sum = points
        .iter()
        .enumerate()
        .fold(nalgebra::SVector::<f64, D>::zeros(), |acc, (i, p)| {
            acc + p.coords * weight(weights, i)
        });
    nalgebra::Point::from(sum / weight_sum)
}

fn weighted_rms(
    squared: impl Iterator<Item = f64>,
    weights: Option<&[f64]>,
    weight_sum: f64,
) -> f64 {
    let total: f64 = squared
        .enumerate()
        .map(|(i, r2)| weight(weights, i) * r2)
        .sum();
    (total / weight_sum).sqrt()
}

/// Largest absolute coordinate: the scale against which a spread is rounding noise.
fn coordinate_scale<const D: usize>(points: &[nalgebra::Point<f64, D>]) -> f64 {
    points
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0_f64, |m, c| m.max(c.abs()))
}

fn check_spread_3d(which: &str, points: &[Point3<f64>], scatter: &Matrix3<f64>) -> Result<()> {
    let eig = SymmetricEigen::try_new(*scatter, EIGEN_EPS, MAX_ITERATIONS).ok_or_else(|| {
        GeometryError::Degenerate {
            reason: format!("eigen-decomposition of the {which} scatter did not converge"),
        }
    })?;
    let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    // In bounds: a 3x3 matrix has exactly three eigenvalues.
    let (l1, l2) = (ev[0], ev[1]);
    let noise = COINCIDENT_RELATIVE * coordinate_scale(points);
    if l1 <= noise * noise {
        return Err(GeometryError::Degenerate {
            reason: format!("the weighted {which} points coincide"),
        });
    }
    if l2 <= COLLINEAR_RATIO * l1 {
        return Err(GeometryError::Degenerate {
            reason: format!(
                "the weighted {which} points are collinear (scatter eigenvalue ratio {:e}); the rotation about their line is undetermined",
                l2 / l1
            ),
        });
    }
    Ok(())
}

fn check_spread_2d(which: &str, points: &[Point2<f64>], variance: f64) -> Result<()> {
    let noise = COINCIDENT_RELATIVE * coordinate_scale(points);
    if variance <= noise * noise {
        return Err(GeometryError::Degenerate {
            reason: format!("the weighted {which} points coincide"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::EulerZyx;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| {
                Point3::new(
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-50.0..50.0),
                )
            })
            .collect()
    }

    fn motion() -> Isometry3<f64> {
        let r = EulerZyx::new(0.7, -0.4, 2.5).to_rotation();
        Isometry3::from_parts(
            Translation3::new(10.0, -20.0, 300.0),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    type Fit3 = fn(&[Point3<f64>], &[Point3<f64>], Option<&[f64]>) -> Result<RigidFit3>;
    const FITS: [Fit3; 2] = [fit_rigid_3d_svd, fit_rigid_3d_horn];

    #[test]
    fn exact_recovery_3d() -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let src = cloud(&mut rng, 10);
        let m = motion();
        let dst: Vec<_> = src.iter().map(|p| m * p).collect();
        for fit in FITS {
            let f = fit(&src, &dst, None)?;
            assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-10);
            assert!(f.rms < 1e-10);
        }
        Ok(())
    }

    #[test]
    fn exact_recovery_minimal_three_points() -> Result<()> {
        let src = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let m = motion();
        let dst: Vec<_> = src.iter().map(|p| m * p).collect();
        for fit in FITS {
            let f = fit(&src, &dst, None)?;
            assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-10);
        }
        Ok(())
    }

    #[test]
    fn zero_weight_ignores_outlier() -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let src = cloud(&mut rng, 8);
        let m = motion();
        let mut dst: Vec<_> = src.iter().map(|p| m * p).collect();
        dst[3] += Vector3::new(500.0, -300.0, 80.0);
        let mut w = vec![1.0; 8];
        w[3] = 0.0;
        for fit in FITS {
            let f = fit(&src, &dst, Some(&w))?;
            assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-10);
            assert!(f.rms < 1e-10);
            let unweighted = fit(&src, &dst, None)?;
            assert!(unweighted.rms > 1.0);
        }
        Ok(())
    }

    #[test]
    fn weights_scale_invariant_and_rms_matches_definition() -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let src = cloud(&mut rng, 12);
        let m = motion();
        let dst: Vec<_> = src
            .iter()
            .map(|p| m * p + Vector3::new(rng.random_range(-1.0..1.0), 0.3, -0.2))
            .collect();
        let w: Vec<f64> = (0..12).map(|i| 1.0 + i as f64).collect();
        let w10: Vec<f64> = w.iter().map(|x| x * 10.0).collect();
        let a = fit_rigid_3d_svd(&src, &dst, Some(&w))?;
        let b = fit_rigid_3d_svd(&src, &dst, Some(&w10))?;
        assert!((a.dst_from_src.to_matrix() - b.dst_from_src.to_matrix()).norm() < 1e-10);
        let num: f64 = src
            .iter()
            .zip(&dst)
            .zip(&w)
            .map(|((s, d), wi)| wi * (a.dst_from_src * s - d).norm_squared())
            .sum();
        let expected = (num / w.iter().sum::<f64>()).sqrt();
        assert!((a.rms - expected).abs() < 1e-12);
        Ok(())
    }

    #[test]
    fn reflection_never_returned() -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let src = cloud(&mut rng, 9);
        // dst is a mirror image: the best proper rotation is still a rotation.
        let dst: Vec<_> = src.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        for fit in FITS {
            let f = fit(&src, &dst, None)?;
            let det = f
                .dst_from_src
                .rotation
                .to_rotation_matrix()
                .matrix()
                .determinant();
            assert!((det - 1.0).abs() < 1e-12);
            assert!(f.rms > 1.0);
        }
        let a = fit_rigid_3d_svd(&src, &dst, None)?;
        let b = fit_rigid_3d_horn(&src, &dst, None)?;
        assert!((a.rms - b.rms).abs() < 1e-9);
        Ok(())
    }

    #[test]
    fn similarity_recovers_scale() -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let src = cloud(&mut rng, 7);
        let m = motion();
        let dst: Vec<_> = src
            .iter()
            .map(|p| Point3::from(m.rotation * p.coords * 2.5 + m.translation.vector))
            .collect();
        let f = fit_similarity_3d(&src, &dst, None)?;
        assert!((f.scale - 2.5).abs() < 1e-12);
        assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-10);
        assert!(f.rms < 1e-10);
        assert!((f.transform_point(&src[0]) - dst[0]).norm() < 1e-10);
        Ok(())
    }

    #[test]
    fn degeneracies_3d() {
        let line: Vec<_> = (0..5)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, -(i as f64)))
            .collect();
        let good = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 1.0, 1.0),
        ];
        let same = [Point3::new(3.0, 4.0, 5.0); 5];
        for fit in FITS {
            assert!(matches!(
                fit(&line, &good, None),
                Err(GeometryError::Degenerate { .. })
            ));
            assert!(matches!(
                fit(&same, &good, None),
                Err(GeometryError::Degenerate { .. })
            ));
            assert!(matches!(
                fit(&good, &line, None),
                Err(GeometryError::Degenerate { .. })
            ));
            // Weighting away all but collinear points is collinear too.
            let w = [0.0, 1.0, 1.0, 0.0, 0.0];
            assert!(matches!(
                fit(&good, &good, Some(&w)),
                Err(GeometryError::Degenerate { .. })
            ));
        }
        // Octahedron and its mirror image: H = diag(c, c, -c), every rotation about z
        // fits equally well.
        let octa: Vec<_> = [1.0, -1.0]
            .iter()
            .flat_map(|&s| [Vector3::x() * s, Vector3::y() * s, Vector3::z() * s])
            .map(Point3::from)
            .collect();
        let mirror: Vec<_> = octa.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        for fit in FITS {
            assert!(matches!(
                fit(&octa, &mirror, None),
                Err(GeometryError::Degenerate { .. })
            ));
            // Isotropic but proper: unique (the identity) although H's singular values tie.
            assert!(fit(&octa, &octa, None).is_ok_and(|f| f.rms < 1e-14));
        }
        assert!(matches!(
            fit_similarity_3d(&line, &good, None),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn overflowing_coordinates_are_reported() {
        let p = [
            Point3::new(1e200, 0.0, 0.0),
            Point3::new(0.0, 1e200, 0.0),
            Point3::new(0.0, 0.0, 1e200),
        ];
        for fit in FITS {
            assert!(matches!(
                fit(&p, &p, None),
                Err(GeometryError::Degenerate { .. })
            ));
        }
        let q = [Point2::new(1e200, 0.0), Point2::new(0.0, 1e200)];
        assert!(matches!(
            fit_rigid_2d(&q, &q, None),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn validation_errors() {
        let p = [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        for fit in FITS {
            assert!(matches!(
                fit(&p, &p[..2], None),
                Err(GeometryError::LengthMismatch {
                    left: 3,
                    right: 2,
                    ..
                })
            ));
            assert!(matches!(
                fit(&p[..2], &p[..2], None),
                Err(GeometryError::NotEnoughPoints { needed: 3, got: 2 })
            ));
            let mut bad = p;
            bad[1].y = f64::NAN;
            assert!(matches!(
                fit(&p, &bad, None),
                Err(GeometryError::NonFinite {
                    what: "dst",
                    index: 1
                })
            ));
            assert!(matches!(
                fit(&p, &p, Some(&[1.0, 1.0])),
                Err(GeometryError::LengthMismatch { .. })
            ));
            assert!(matches!(
                fit(&p, &p, Some(&[1.0, -1.0, 1.0])),
                Err(GeometryError::InvalidParameter {
                    name: "weights",
                    ..
                })
            ));
            assert!(matches!(
                fit(&p, &p, Some(&[0.0, 0.0, 0.0])),
                Err(GeometryError::InvalidParameter {
                    name: "weights",
                    ..
                })
            ));
            assert!(matches!(
                fit(&p, &p, Some(&[1.0, f64::INFINITY, 1.0])),
                Err(GeometryError::NonFinite {
                    what: "weights",
                    index: 1
                })
            ));
        }
    }

    #[test]
    fn exact_recovery_2d() -> Result<()> {
        let src = [
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(3.0, 7.0),
            Point2::new(-4.0, 2.0),
        ];
        for angle in [0.0, 0.5, -2.0, std::f64::consts::PI] {
            let m = Isometry2::new(Vector2::new(5.0, -3.0), angle);
            let dst: Vec<_> = src.iter().map(|p| m * p).collect();
            let f = fit_rigid_2d(&src, &dst, None)?;
            assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-12);
            let a = f.dst_from_src.rotation.angle();
            assert!(a > -std::f64::consts::PI && a <= std::f64::consts::PI);
            assert!(f.rms < 1e-12);
        }
        Ok(())
    }

    #[test]
    fn two_points_suffice_in_2d_and_zero_weight_ignores_outlier() -> Result<()> {
        let m = Isometry2::new(Vector2::new(1.0, 2.0), 1.0);
        let src = [
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(4.0, -1.0),
        ];
        let mut dst: Vec<_> = src.iter().map(|p| m * p).collect();
        let f = fit_rigid_2d(&src[..2], &dst[..2], None)?;
        assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-12);
        dst[2].x += 100.0;
        let f = fit_rigid_2d(&src, &dst, Some(&[1.0, 2.0, 0.0]))?;
        assert!((f.dst_from_src.to_matrix() - m.to_matrix()).norm() < 1e-12);
        Ok(())
    }

    #[test]
    fn degeneracies_2d() {
        let same = [Point2::new(1.0, 1.0); 3];
        let good = [
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(0.0, 2.0),
        ];
        assert!(matches!(
            fit_rigid_2d(&same, &good, None),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            fit_rigid_2d(&good, &same, None),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            fit_rigid_2d(&good[..1], &good[..1], None),
            Err(GeometryError::NotEnoughPoints { needed: 2, got: 1 })
        ));
        // A point-symmetric set and its mirror image: the centred cross-covariance is
        // exactly zero, so every rotation fits equally well.
        let a = [
            Point2::new(1.0, 0.0),
            Point2::new(-1.0, 0.0),
            Point2::new(0.0, 1.0),
            Point2::new(0.0, -1.0),
        ];
        let b: Vec<_> = a.iter().map(|p| Point2::new(p.x, -p.y)).collect();
        assert!(matches!(
            fit_rigid_2d(&a, &b, None),
            Err(GeometryError::Degenerate { .. })
        ));
    }
}
