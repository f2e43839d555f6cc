//! The Dornaika-Horaud closed form (IEEE T-RA 14(4), 1998).
//!
//! With `Y = camera_from_base`, `A_i = base_from_ee_i`, `X = ee_from_target`,
//! `B_i = camera_from_target_i`, the rotations satisfy `R_Y R_Ai = R_Bi R_Z` with
//! `Z = X^-1` (the paper's `A X = Z B` with its A our B, its X our Z, its Z our Y). In
//! unit quaternions, `q_Y a_i = s_i b_i q_Z`, i.e.
//!
//! ```text
//! W(a_i) q_Y - s_i Q(b_i) q_Z = 0
//! ```
//!
//! with `Q(p) q = p q = W(q) p` the left / right multiplication matrices and `s_i = ±1`
//! the sign each quaternion pair needs (`q` and `-q` are the same rotation, but the
//! equation is linear in them). The least-squares `[q_Y; q_Z]` under the unit-norm
//! constraints is the eigenvector of the smallest eigenvalue of the 8x8 matrix
//!
//! ```text
//! M = sum_i [W_i^T W_i, -s_i W_i^T Q_i; -s_i Q_i^T W_i, Q_i^T Q_i] = [n I, -C; -C^T, n I]
//! ```
//!
//! (`W`, `Q` of unit quaternions are orthogonal), `C = sum_i s_i W(a_i)^T Q(b_i)`; its
//! eigenvalues are `n ± sigma_k(C)`, so this is the paper's 4x4 eigenproblem on
//! `C^T C` in another form. Both halves of the eigenvector are then normalised.
//!
//! **Signs**: eliminating the unknowns, `b_i . b_j = s_i s_j (a_i . a_j)` (the scalar part
//! of `b_i b_j*` is preserved by conjugation with `q_Y`), which fixes every `s_i`
//! relative to `s_0` from the data alone. They are propagated along the maximum spanning
//! tree of `min(|a_i . a_j|, |b_i . b_j|)` (so no relative rotation near 180 degrees,
//! where the dot products vanish, is used), and checked against the solution.
//!
//! **Translations** then solve `R_Y R_Ai t_X + t_Y = t_Bi - R_Y t_Ai` by
//! linear least squares over all poses.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix4, Quaternion, SMatrix, SymmetricEigen, Translation3,
    UnitQuaternion, Vector3, Vector4,
};

use super::{HandEyePose, HandEyeTransforms};
use crate::HandEyeError;

type Matrix8 = SMatrix<f64, 8, 8>;

/// `(w, x, y, z)` of a unit quaternion.
fn wxyz(q: &UnitQuaternion<f64>) -> Vector4<f64> {
    Vector4::new(q.w, q.i, q.j, q.k)
}

/// Left multiplication: `p q = q_left(p) q` (components `(w, x, y, z)`).
pub(super) fn q_left(p: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (p[0], p[1], p[2], p[3]);
    #[rustfmt::skip]
    let m = Matrix4::new(
        w, -x, -y, -z,
        x,  w, -z,  y,
        y,  z,  w, -x,
        z, -y,  x,  w,
    );
    m
}

/// Right multiplication: `p q = w_right(q) p` (components `(w, x, y, z)`).
pub(super) fn w_right(q: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    #[rustfmt::skip]
    let m = Matrix4::new(
        w, -x, -y, -z,
        x,  w,  z, -y,
        y, -z,  w,  x,
        z,  y, -x,  w,
    );
    m
}

fn unit(v: &Vector4<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]))
}

fn degenerate(reason: &str) -> HandEyeError {
    HandEyeError::Degenerate {
        reason: reason.into(),
    }
}

/// The closed form; the caller has validated the input and the rotation spread.
pub(super) fn dornaika_horaud(poses: &[HandEyePose]) -> Result<HandEyeTransforms, HandEyeError> {
    let n = poses.len();
    let a: Vec<Vector4<f64>> = poses
        .iter()
        .map(|p| wxyz(&p.base_from_ee.rotation))
        .collect();
    let b: Vec<Vector4<f64>> = poses
        .iter()
        .map(|p| wxyz(&p.camera_from_target.rotation))
        .collect();
    let mut signs = spanning_tree_signs(&a, &b);
    let wa: Vec<Matrix4<f64>> = a.iter().map(w_right).collect();
    let qb: Vec<Matrix4<f64>> = b.iter().map(q_left).collect();

    let mut solution = None;
    // The data-derived signs are right for consistent data; a pose whose sign disagrees
    // with the solution (a grossly wrong measurement) is flipped and the system re-solved.
    for _ in 0..3 {
        let (q_y, q_z) = solve_rotations(&wa, &qb, &signs, n)?;
        let mut changed = false;
        for i in 0..n {
            let d = (wa[i] * q_y).dot(&(qb[i] * q_z)) * signs[i];
            if d < 0.0 {
                signs[i] = -signs[i];
                changed = true;
            }
        }
        solution = Some((q_y, q_z));
        if !changed {
            break;
        }
    }
    let (q_y, q_z) = solution.ok_or_else(|| degenerate("no rotation solution"))?;
    let rot_y = unit(&q_y);
    let rot_x = unit(&q_z).inverse();

    // Translations: [R_Y R_Ai, I] [t_X; t_Y] = t_Bi - R_Y t_Ai.
    let ry = rot_y.to_rotation_matrix().into_inner();
    let mut m = DMatrix::<f64>::zeros(3 * n, 6);
    let mut rhs = DVector::<f64>::zeros(3 * n);
    for (i, p) in poses.iter().enumerate() {
        let ra = p.base_from_ee.rotation.to_rotation_matrix().into_inner();
        let block = ry * ra;
        let r: Vector3<f64> =
            p.camera_from_target.translation.vector - ry * p.base_from_ee.translation.vector;
        for row in 0..3 {
            for col in 0..3 {
                m[(3 * i + row, col)] = block[(row, col)];
            }
            m[(3 * i + row, 3 + row)] = 1.0;
            rhs[3 * i + row] = r[row];
        }
    }
    // faer's SVD: nalgebra's solved this well-conditioned system (condition 4.5) to only
    // 6e-6 mm on one of CI's random seeds (spotcal_geometry::linalg).
    let svd = spotcal_geometry::linalg::svd(&m, true)?;
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    if !(smin > 1e-10 * smax) {
        return Err(degenerate(
            "the translations are undetermined (the hand rotates about a single axis): \
             add poses rotated about a second, non-parallel axis",
        ));
    }
    let sol = svd.solve(&rhs, 0.0)?;
    let t_x = Vector3::new(sol[0], sol[1], sol[2]);
    let t_y = Vector3::new(sol[3], sol[4], sol[5]);
    Ok(HandEyeTransforms::new(
        Isometry3::from_parts(Translation3::from(t_y), rot_y),
        Isometry3::from_parts(Translation3::from(t_x), rot_x),
    ))
}

/// The smallest-eigenvalue eigenvector of `M`, split and normalised: `(q_Y, q_Z)`.
fn solve_rotations(
    wa: &[Matrix4<f64>],
    qb: &[Matrix4<f64>],
    signs: &[f64],
    n: usize,
) -> Result<(Vector4<f64>, Vector4<f64>), HandEyeError> {
    let mut c = Matrix4::<f64>::zeros();
    for i in 0..n {
        c += wa[i].transpose() * qb[i] * signs[i];
    }
    let mut m = Matrix8::identity() * n as f64;
    m.fixed_view_mut::<4, 4>(0, 4).copy_from(&(-c));
    m.fixed_view_mut::<4, 4>(4, 0).copy_from(&(-c.transpose()));
    let eig = SymmetricEigen::try_new(m, 5.0 * f64::EPSILON, 1000)
        .ok_or_else(|| degenerate("eigen-decomposition of the 8x8 rotation system failed"))?;
    let mut order: Vec<usize> = (0..8).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    if !(l1 - l0 > 1e-12 * n as f64) {
        return Err(degenerate(
            "the rotations are not unique (smallest eigenvalue of the quaternion system is \
             repeated): add poses rotated about a second, non-parallel axis",
        ));
    }
    let v = eig.eigenvectors.column(order[0]);
    let q_y = Vector4::new(v[0], v[1], v[2], v[3]);
    let q_z = Vector4::new(v[4], v[5], v[6], v[7]);
    let (ny, nz) = (q_y.norm(), q_z.norm());
    if !(ny > 1e-6 && nz > 1e-6) {
        return Err(degenerate(
            "the quaternion eigenvector has a vanishing half",
        ));
    }
    Ok((q_y / ny, q_z / nz))
}

/// `s_i` from `b_i . b_j = s_i s_j (a_i . a_j)` along a maximum spanning tree (Prim).
fn spanning_tree_signs(a: &[Vector4<f64>], b: &[Vector4<f64>]) -> Vec<f64> {
    let n = a.len();
    let mut signs = vec![1.0; n];
    let mut in_tree = vec![false; n];
    if n == 0 {
        return signs;
    }
    in_tree[0] = true;
    // best[j] = (weight, parent) of the best edge from the tree to j.
    let edge = |i: usize, j: usize| {
        let (da, db) = (a[i].dot(&a[j]), b[i].dot(&b[j]));
        (da.abs().min(db.abs()), da * db)
    };
    let mut best: Vec<(f64, usize)> = (0..n).map(|j| (edge(0, j).0, 0)).collect();
    for _ in 1..n {
        let mut pick = None;
        for j in 0..n {
            if !in_tree[j] && pick.is_none_or(|k: usize| best[j].0 > best[k].0) {
                pick = Some(j);
            }
        }
        let Some(j) = pick else { break };
        let parent = best[j].1;
        let (_, product) = edge(parent, j);
        signs[j] = if product < 0.0 {
            -signs[parent]
        } else {
            signs[parent]
        };
        in_tree[j] = true;
        for k in 0..n {
            if !in_tree[k] {
                let w = edge(j, k).0;
                if w > best[k].0 {
                    best[k] = (w, j);
                }
            }
        }
    }
    signs
}
