//! Zhang's closed form (Zhang 2000, "A flexible new technique for camera calibration",
//! sec. 3.1 and appendix B): the intrinsics from the homographies of three or more views
//! of a plane, each view's pose from its homography. OpenCV: `initIntrinsicParams2D`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use spotcal_geometry::linalg;

use crate::{CameraError, Result};

/// `fx, fy, cx, cy` (zero skew) from homographies `image_from_plane` (pixels from mm).
/// The pixel coordinates are centred on `centre` and scaled by `scale` first, so that
/// the linear system is well conditioned (Hartley's normalisation).
pub(crate) fn intrinsics(
    homographies: &[Matrix3<f64>],
    centre: (f64, f64),
    scale: f64,
) -> Result<[f64; 4]> {
    if homographies.len() < 2 {
        return Err(CameraError::NotEnoughViews {
            needed: 2,
            got: homographies.len(),
        });
    }
    let t = Matrix3::new(
        1.0 / scale,
        0.0,
        -centre.0 / scale,
        0.0,
        1.0 / scale,
        -centre.1 / scale,
        0.0,
        0.0,
        1.0,
    );
    // Rows v12 and v11 - v22 per view, and the zero-skew row b12 = 0 (weight 1: the
    // others are of order 1 after the normalisation).
    let mut rows: Vec<[f64; 6]> = Vec::with_capacity(2 * homographies.len() + 1);
    for h in homographies {
        let h = t * h;
        let h = h / h.norm();
        let v = |i: usize, j: usize| {
            [
                h[(0, i)] * h[(0, j)],
                h[(0, i)] * h[(1, j)] + h[(1, i)] * h[(0, j)],
                h[(1, i)] * h[(1, j)],
                h[(2, i)] * h[(0, j)] + h[(0, i)] * h[(2, j)],
                h[(2, i)] * h[(1, j)] + h[(1, i)] * h[(2, j)],
                h[(2, i)] * h[(2, j)],
            ]
        };
        let (v12, v11, v22) = (v(0, 1), v(0, 0), v(1, 1));
        rows.push(v12);
        let mut d = [0.0; 6];
        for k in 0..6 {
            d[k] = v11[k] - v22[k];
        }
        rows.push(d);
    }
    rows.push([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let a = nalgebra::DMatrix::from_fn(rows.len(), 6, |r, c| rows[r][c]);
    let b = linalg::svd(&a, false)?.null_vector();
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let degenerate = || CameraError::Degenerate {
        reason: "the views' homographies do not determine the intrinsics (too few views, or \
                 the target seen from one direction only: tilt it differently in each view)"
            .into(),
    };
    let den = b11 * b22 - b12 * b12;
    if !(den.abs() > 0.0 && b11 != 0.0) {
        return Err(degenerate());
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return Err(degenerate());
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let gamma = -b12 * alpha2 * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha2 / lambda;
    let k = [
        alpha * scale,
        beta * scale,
        u0 * scale + centre.0,
        v0 * scale + centre.1,
    ];
    if !k.iter().all(|v| v.is_finite()) {
        return Err(degenerate());
    }
    Ok(k)
}

/// A view's pose `camera_from_target` from its homography and the intrinsics (Zhang
/// sec. 3.1, the rotation made orthonormal by its SVD).
pub(crate) fn pose(h: &Matrix3<f64>, k: &Matrix3<f64>) -> Result<Isometry3<f64>> {
    let ki = k.try_inverse().ok_or_else(|| CameraError::Degenerate {
        reason: "singular camera matrix".into(),
    })?;
    let m = ki * h;
    let n = m.column(0).norm();
    if !(n > 0.0) {
        return Err(CameraError::Degenerate {
            reason: "a view's homography is singular".into(),
        });
    }
    let mut lambda = 1.0 / n;
    // The target is in front of the camera.
    if m[(2, 2)] * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1: Vector3<f64> = m.column(0) * lambda;
    let r2: Vector3<f64> = m.column(1) * lambda;
    let t: Vector3<f64> = m.column(2) * lambda;
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(CameraError::Degenerate {
            reason: "a view's rotation has no SVD".into(),
        });
    };
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    Ok(Isometry3::from_parts(Translation3::from(t), q))
}
