//! Levenberg-Marquardt on the pose residuals of [`super::PoseResidual`].
//!
//! Parameters `(w_Y, t_Y, w_X, t_X)` with `R_Y = R_Y0 exp([w_Y]x)`, `R_X = R_X0 exp([w_X]x)`;
//! `t^ = R_Y (R_A t_X + t_A) + t_Y` is the predicted translation of pose i and `k` the
//! length-per-radian weight.
//!
//! [`ResidualFrame::Target`], `E = B^-1 B^`: with `R_E = R_B^T R_Y R_A R_X`, `r = log(R_E)`:
//!
//! ```text
//! rotation residual     k r,      translation residual  R_B^T (t^ - t_B)
//! d r / d w_Y = J_r^-1(r) (R_A R_X)^T J_r(w_Y),   d r / d w_X = J_r^-1(r) J_r(w_X)
//! d t / d w_Y = -R_B^T R_Y [R_A t_X + t_A]x J_r(w_Y),
//! d t / d t_Y = R_B^T,   d t / d t_X = R_B^T R_Y R_A
//! ```
//!
//! [`ResidualFrame::Camera`], `E = B^ B^-1`: with `R_E = R_Y R_A R_X R_B^T`:
//!
//! ```text
//! rotation residual     k r,      translation residual  t^ - R_E t_B
//! d r / d w_Y = J_r^-1(r) (R_A R_X R_B^T)^T J_r(w_Y),   d r / d w_X = J_r^-1(r) R_B J_r(w_X)
//! d t / d w_Y = R_Y ([R_A R_X R_B^T t_B]x - [R_A t_X + t_A]x) J_r(w_Y),
//! d t / d w_X = R_Y R_A R_X [R_B^T t_B]x J_r(w_X),
//! d t / d t_Y = I,   d t / d t_X = R_Y R_A
//! ```

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, SMatrix, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem, Report};
use spotcal_geometry::rotation::{
    right_jacobian, right_jacobian_inverse, rotation_from_rotation_vector,
    rotation_vector_from_rotation, skew,
};

use super::{HandEyePose, HandEyeTransforms, ResidualFrame};
use crate::HandEyeError;

/// A refined pair with its covariance.
pub(super) struct Refined {
    pub transforms: HandEyeTransforms,
    pub covariance: SMatrix<f64, 12, 12>,
    pub iterations: usize,
    pub converged: bool,
}

/// The current transforms from the 12 parameters around a fixed reference rotation pair.
pub(super) struct Parametrisation {
    pub ry0: Matrix3<f64>,
    pub rx0: Matrix3<f64>,
}

/// The unpacked state: rotations, translations and the parameter rotation vectors.
pub(super) struct State {
    pub ry: Matrix3<f64>,
    pub ty: Vector3<f64>,
    pub rx: Matrix3<f64>,
    pub tx: Vector3<f64>,
    pub jr_y: Matrix3<f64>,
    pub jr_x: Matrix3<f64>,
}

impl Parametrisation {
    pub fn new(initial: &HandEyeTransforms) -> Self {
        Self {
            ry0: initial
                .camera_from_base
                .rotation
                .to_rotation_matrix()
                .into_inner(),
            rx0: initial
                .ee_from_target
                .rotation
                .to_rotation_matrix()
                .into_inner(),
        }
    }

    pub fn start(initial: &HandEyeTransforms) -> DVector<f64> {
        let ty = initial.camera_from_base.translation.vector;
        let tx = initial.ee_from_target.translation.vector;
        DVector::from_vec(vec![
            0.0, 0.0, 0.0, ty.x, ty.y, ty.z, 0.0, 0.0, 0.0, tx.x, tx.y, tx.z,
        ])
    }

    pub fn state(&self, x: &DVector<f64>) -> State {
        let wy = Vector3::new(x[0], x[1], x[2]);
        let wx = Vector3::new(x[6], x[7], x[8]);
        State {
            ry: self.ry0 * rotation_from_rotation_vector(&wy).into_inner(),
            ty: Vector3::new(x[3], x[4], x[5]),
            rx: self.rx0 * rotation_from_rotation_vector(&wx).into_inner(),
            tx: Vector3::new(x[9], x[10], x[11]),
            jr_y: right_jacobian(&wy),
            jr_x: right_jacobian(&wx),
        }
    }

    pub fn transforms(&self, x: &DVector<f64>) -> HandEyeTransforms {
        let s = self.state(x);
        let iso = |r: &Matrix3<f64>, t: &Vector3<f64>| {
            // `from_matrix` iterates from the identity and can land on the wrong
            // quaternion for rotations near 180 degrees; the closed form cannot.
            Isometry3::from_parts(
                Translation3::from(*t),
                UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                    *r,
                )),
            )
        };
        HandEyeTransforms::new(iso(&s.ry, &s.ty), iso(&s.rx, &s.tx))
    }

    /// Covariance of the local increments at the solution from the report's, which is in
    /// the parameters: `dw_local = J_r(w*) dw`.
    pub fn covariance(
        &self,
        report: &Report,
        sigma: Option<f64>,
    ) -> Result<SMatrix<f64, 12, 12>, HandEyeError> {
        let cov = match sigma {
            Some(s) => report.covariance_with_sigma(s)?,
            None => report.covariance()?,
        };
        let s = self.state(&report.params);
        let mut t = SMatrix::<f64, 12, 12>::identity();
        t.fixed_view_mut::<3, 3>(0, 0).copy_from(&s.jr_y);
        t.fixed_view_mut::<3, 3>(6, 6).copy_from(&s.jr_x);
        let c = SMatrix::<f64, 12, 12>::from_fn(|r, k| cov[(r, k)]);
        Ok(t * c * t.transpose())
    }
}

/// `(R_A, t_A, R_B, t_B)` of one pose.
type PoseData = (Matrix3<f64>, Vector3<f64>, Matrix3<f64>, Vector3<f64>);

struct PoseProblem<'a> {
    poses: &'a [HandEyePose],
    /// Per pose, `U` with `U^T U` the inverse of its covariance: the residuals are
    /// `U r` (whitened; `weight` is then 1).
    whiten: Option<&'a [Matrix6<f64>]>,
    weight: f64,
    frame: ResidualFrame,
    param: Parametrisation,
    /// Per pose `(R_A, t_A, R_B, t_B)`.
    data: Vec<PoseData>,
}

impl Problem for PoseProblem<'_> {
    type Error = HandEyeError;
    fn residual_count(&self) -> usize {
        6 * self.poses.len()
    }
    fn parameter_count(&self) -> usize {
        12
    }
    fn block_size(&self) -> usize {
        6
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), HandEyeError> {
        let s = self.param.state(x);
        for (i, (ra, ta, rb, tb)) in self.data.iter().enumerate() {
            let t_hat = s.ry * (ra * s.tx + ta) + s.ty;
            let (re, t) = match self.frame {
                ResidualFrame::Target => (
                    rb.transpose() * s.ry * ra * s.rx,
                    rb.transpose() * (t_hat - tb),
                ),
                ResidualFrame::Camera => {
                    let re = s.ry * ra * s.rx * rb.transpose();
                    (re, t_hat - re * tb)
                }
            };
            let r = rotation_vector_from_rotation(&nalgebra::Rotation3::from_matrix_unchecked(re));
            let mut e = Vector6::zeros();
            for k in 0..3 {
                e[k] = self.weight * r[k];
                e[3 + k] = t[k];
            }
            if let Some(u) = self.whiten {
                e = u[i] * e;
            }
            out.fixed_rows_mut::<6>(6 * i).copy_from(&e);
        }
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), HandEyeError> {
        let s = self.param.state(x);
        out.fill(0.0);
        for (i, (ra, ta, rb, tb)) in self.data.iter().enumerate() {
            let rarx = ra * s.rx;
            let v = ra * s.tx + ta;
            // Blocks: rotation residual wrt (w_Y, w_X); translation wrt (w_Y, t_Y, w_X, t_X).
            let (re, dr_wy, dr_wx, dt_wy, dt_ty, dt_wx, dt_tx) = match self.frame {
                ResidualFrame::Target => (
                    rb.transpose() * s.ry * rarx,
                    rarx.transpose(),
                    Matrix3::identity(),
                    -rb.transpose() * s.ry * skew(&v),
                    rb.transpose(),
                    Matrix3::zeros(),
                    rb.transpose() * s.ry * ra,
                ),
                ResidualFrame::Camera => {
                    let m = rarx * rb.transpose();
                    let u = rb.transpose() * tb;
                    (
                        s.ry * m,
                        m.transpose(),
                        *rb,
                        s.ry * (skew(&(m * tb)) - skew(&v)),
                        Matrix3::identity(),
                        s.ry * rarx * skew(&u),
                        s.ry * ra,
                    )
                }
            };
            let r = rotation_vector_from_rotation(&nalgebra::Rotation3::from_matrix_unchecked(re));
            let jinv = right_jacobian_inverse(&r) * self.weight;
            let blocks = [
                (0, 0, jinv * dr_wy * s.jr_y),
                (0, 6, jinv * dr_wx * s.jr_x),
                (3, 0, dt_wy * s.jr_y),
                (3, 3, dt_ty),
                (3, 6, dt_wx * s.jr_x),
                (3, 9, dt_tx),
            ];
            for (r0, c0, m) in blocks {
                for row in 0..3 {
                    for col in 0..3 {
                        out[(6 * i + r0 + row, c0 + col)] = m[(row, col)];
                    }
                }
            }
            if let Some(u) = self.whiten {
                let block = u[i] * out.fixed_rows::<6>(6 * i);
                out.fixed_rows_mut::<6>(6 * i).copy_from(&block);
            }
        }
        Ok(())
    }
}

fn parts(t: &Isometry3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        t.rotation.to_rotation_matrix().into_inner(),
        t.translation.vector,
    )
}

/// Refine from `initial` with the given length-per-radian weight.
pub(super) fn refine_poses(
    poses: &[HandEyePose],
    initial: &HandEyeTransforms,
    weight: f64,
    frame: ResidualFrame,
    max_iterations: usize,
) -> Result<Refined, HandEyeError> {
    let problem = pose_problem(poses, initial, weight, frame);
    let report = LevenbergMarquardt::default()
        .max_iterations(max_iterations)
        .solve(&problem, Parametrisation::start(initial))?;
    Ok(Refined {
        transforms: problem.param.transforms(&report.params),
        covariance: problem.param.covariance(&report, None)?,
        iterations: report.iterations,
        converged: report.termination.converged(),
    })
}

/// Refine from `initial` on the residuals in the target frame whitened by each pose's
/// covariance (`whiten[i]^T whiten[i]` its inverse). The covariance is the unscaled
/// `(J^T J)^-1`, times the variance factor `SS / (6n - 12)` when that is above 1; the
/// factor is returned too.
pub(super) fn refine_whitened(
    poses: &[HandEyePose],
    whiten: &[Matrix6<f64>],
    initial: &HandEyeTransforms,
    max_iterations: usize,
) -> Result<(Refined, f64), HandEyeError> {
    let mut problem = pose_problem(poses, initial, 1.0, ResidualFrame::Target);
    problem.whiten = Some(whiten);
    let report = LevenbergMarquardt::default()
        .max_iterations(max_iterations)
        .solve(&problem, Parametrisation::start(initial))?;
    let dof = (6 * poses.len()).saturating_sub(12).max(1) as f64;
    let factor = report.residuals.norm_squared() / dof;
    Ok((
        Refined {
            transforms: problem.param.transforms(&report.params),
            covariance: problem.param.covariance(&report, Some(1.0))? * factor.max(1.0),
            iterations: report.iterations,
            converged: report.termination.converged(),
        },
        factor,
    ))
}

/// One variance-component step: the length-per-radian weight `sigma_t / sigma_r` with
/// each group's variance `SS_k / r_k`, `r_k` the sum of the redundancy numbers
/// `1 - h_ii` of its residuals (`h_ii` the diagonal of `J (J^T J)^-1 J^T` at `weight`).
/// `None` when either group's residuals vanish (noise-free data) or `J^T J` is singular.
pub(super) fn variance_component_weight(
    poses: &[HandEyePose],
    at: &HandEyeTransforms,
    weight: f64,
    frame: ResidualFrame,
) -> Option<f64> {
    let problem = pose_problem(poses, at, weight, frame);
    let x = Parametrisation::start(at);
    let (m, n) = (problem.residual_count(), problem.parameter_count());
    let mut r = DVector::zeros(m);
    let mut j = DMatrix::zeros(m, n);
    problem.residuals(&x, &mut r).ok()?;
    problem.jacobian(&x, &mut j).ok()?;
    let inv = j.tr_mul(&j).try_inverse()?;
    let (mut ss_r, mut red_r, mut ss_t, mut red_t) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..m {
        let row = j.row(i);
        let h = (row * &inv * row.transpose())[(0, 0)];
        if i % 6 < 3 {
            ss_r += (r[i] / weight).powi(2);
            red_r += 1.0 - h;
        } else {
            ss_t += r[i] * r[i];
            red_t += 1.0 - h;
        }
    }
    let var_r = ss_r / red_r;
    let var_t = ss_t / red_t;
    let w = (var_t / var_r).sqrt();
    (red_r > 1e-6 && red_t > 1e-6 && var_r > 1e-24 && var_t > 1e-20 && w.is_finite()).then_some(w)
}

fn pose_problem<'a>(
    poses: &'a [HandEyePose],
    at: &HandEyeTransforms,
    weight: f64,
    frame: ResidualFrame,
) -> PoseProblem<'a> {
    let data = poses
        .iter()
        .map(|p| {
            let (ra, ta) = parts(&p.base_from_ee);
            let (rb, tb) = parts(&p.camera_from_target);
            (ra, ta, rb, tb)
        })
        .collect();
    PoseProblem {
        poses,
        whiten: None,
        weight,
        frame,
        param: Parametrisation::new(at),
        data,
    }
}

#[cfg(test)]
pub(super) fn check_pose_jacobian(
    poses: &[HandEyePose],
    initial: &HandEyeTransforms,
    frame: ResidualFrame,
    x: &DVector<f64>,
) -> f64 {
    let problem = pose_problem(poses, initial, 150.0, frame);
    spotcal_geometry::lsq::check_jacobian(&problem, x, 1e-6)
        .map(|c| c.max_relative_error)
        .unwrap_or(f64::INFINITY)
}
