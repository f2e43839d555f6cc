//! The Park-Martin closed form of `AX = XB` (Park & Martin, "Robot sensor calibration:
//! solving AX = XB on the Euclidean group", IEEE T-RA 10(5), 1994; OpenCV's
//! `CALIB_HAND_EYE_PARK`).
//!
//! With `X = ee_from_camera`, the relative motions of a pose pair `(i, j)`,
//! `A = ee_i_from_ee_j = base_from_ee_i^-1 base_from_ee_j` and
//! `B = camera_i_from_camera_j = camera_from_target_i camera_from_target_j^-1`, satisfy
//! `A X = X B`. For the rotations, `R_A = R_X R_B R_X^T`, so their rotation vectors obey
//! `alpha = R_X beta`: `R_X` is the rotation that best maps the `beta` onto the `alpha`,
//! `nearest_rotation(sum alpha beta^T)` (the paper's `(M^T M)^-1/2 M^T`, eq. 11, in its
//! SVD form). The translation then solves `(R_A - I) t_X = R_X t_B - t_A` by linear
//! least squares over all pairs (eq. 13). The fixed `base_from_target` follows as the
//! mean of `base_from_ee_i X camera_from_target_i` (chordal mean of the rotations).
//!
//! Pairs: every `(i, j)` with `0 < j - i <= MAX_PAIR_GAP`, so the cost stays linear in the
//! number of poses; pairs whose relative rotation is within 1e-3 rad of zero or of pi
//! (where the rotation vector is not defined by the data) are skipped.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use spotcal_geometry::linalg::svd;
use spotcal_geometry::rotation::{nearest_rotation, rotation_vector_from_rotation};

use super::EyeInHandTransforms;
use crate::HandEyeError;
use crate::axyb::HandEyePose;

/// Largest index gap of the pose pairs used.
const MAX_PAIR_GAP: usize = 16;

/// Relative rotations closer than this to 0 or pi (rad) carry no usable axis.
const AXIS_MARGIN: f64 = 1e-3;

fn iso(r: &Matrix3<f64>, t: &Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r)),
    )
}

fn degenerate(reason: &str) -> HandEyeError {
    HandEyeError::Degenerate {
        reason: reason.to_string(),
    }
}

/// The closed form; the caller has validated the poses and their rotation spread.
pub(super) fn park_martin(poses: &[HandEyePose]) -> Result<EyeInHandTransforms, HandEyeError> {
    let n = poses.len();
    let mut motions = Vec::new();
    for i in 0..n {
        for j in i + 1..n.min(i + MAX_PAIR_GAP + 1) {
            let a = poses[i].base_from_ee.inverse() * poses[j].base_from_ee;
            let b = poses[i].camera_from_target * poses[j].camera_from_target.inverse();
            let alpha = rotation_vector_from_rotation(&a.rotation.to_rotation_matrix());
            let beta = rotation_vector_from_rotation(&b.rotation.to_rotation_matrix());
            let angle = alpha.norm();
            if !(AXIS_MARGIN..=std::f64::consts::PI - AXIS_MARGIN).contains(&angle) {
                continue;
            }
            motions.push((a, b, alpha, beta));
        }
    }
    if motions.len() < 2 {
        return Err(degenerate(
            "fewer than two pose pairs with a usable relative rotation: add poses that \
             rotate the end effector by 15-60 deg about at least two different axes",
        ));
    }
    let mut m = Matrix3::zeros();
    for (_, _, alpha, beta) in &motions {
        m += alpha * beta.transpose();
    }
    let r_x = nearest_rotation(&m)
        .ok_or_else(|| degenerate("the SVD of the rotation correlation did not converge"))?;
    // (R_A - I) t_X = R_X t_B - t_A, stacked.
    let rows = 3 * motions.len();
    let mut c = DMatrix::zeros(rows, 3);
    let mut d = DVector::zeros(rows);
    for (k, (a, b, _, _)) in motions.iter().enumerate() {
        let ra = a.rotation.to_rotation_matrix().into_inner();
        let lhs = ra - Matrix3::identity();
        let rhs = r_x * b.translation.vector - a.translation.vector;
        c.fixed_view_mut::<3, 3>(3 * k, 0).copy_from(&lhs);
        d.fixed_rows_mut::<3>(3 * k).copy_from(&rhs);
    }
    let factor = svd(&c, true)?;
    let s = &factor.singular_values;
    if !(s.min() > 1e-9 * s.max()) {
        return Err(degenerate(
            "the translation of ee_from_camera is not determined (all relative rotations \
             about parallel axes): add poses rotated about a second axis",
        ));
    }
    let t_x = factor.solve(&d, 0.0)?;
    let x = iso(&r_x, &Vector3::new(t_x[0], t_x[1], t_x[2]));
    // base_from_target = base_from_ee_i X camera_from_target_i, averaged.
    let (mut rs, mut ts) = (Matrix3::zeros(), Vector3::zeros());
    for p in poses {
        let z = p.base_from_ee * x * p.camera_from_target;
        rs += z.rotation.to_rotation_matrix().into_inner();
        ts += z.translation.vector;
    }
    let r_z = nearest_rotation(&rs)
        .ok_or_else(|| degenerate("the SVD of the target rotations did not converge"))?;
    Ok(EyeInHandTransforms::new(x, iso(&r_z, &(ts / n as f64))))
}
