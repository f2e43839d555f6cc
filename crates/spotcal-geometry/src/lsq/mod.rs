//! Nonlinear least squares: Levenberg-Marquardt with analytic Jacobians.
//!
//! Every later spotcal crate (laser calibration, hand-eye refinement, kinematic
//! calibration) states its problem as a [`Problem`] and calls [`LevenbergMarquardt::solve`].
//! The solver is Marquardt's damped Gauss-Newton with diagonal scaling and Nielsen's
//! damping update (Madsen, Nielsen & Tingleff, "Methods for non-linear least squares
//! problems", 2004, alg. 3.16), robust losses by iteratively reweighted least squares,
//! a termination report and the parameter covariance `s^2 (J^T J)^-1`. Why this is
//! written here instead of wrapping the `levenberg-marquardt` crate is recorded in
//! `docs/decisions.md`. Corresponds to OpenCV's `cv::LMSolver` and to MINPACK `lmder`.

mod check;
mod loss;

pub use check::{JacobianCheck, check_jacobian};
pub use loss::Loss;

use nalgebra::{DMatrix, DVector};

use crate::{GeometryError, Result};

/// A least-squares problem `min_x 1/2 sum_b rho(|r_b(x)|^2)` over residual blocks `r_b`.
///
/// The problem reports points outside its model's domain in its own error type, which
/// [`LevenbergMarquardt::solve`] hands back unchanged in [`SolveError::Problem`]: a
/// kinematic or laser model's errors stay typed through the solver.
pub trait Problem {
    /// The problem's error: what `residuals` and `jacobian` return outside the domain.
    type Error;
    /// Number of residuals m.
    fn residual_count(&self) -> usize;
    /// Number of parameters n.
    fn parameter_count(&self) -> usize;
    /// Residuals at `x` into `out` (length m). An error means `x` is outside the model's
    /// domain; the solver then rejects the step (or fails if it is the start point).
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), Self::Error>;
    /// Jacobian `d r / d x` at `x` into `out` (m x n).
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), Self::Error>;
    /// Residuals per robust-loss block (e.g. 2 for an image point). Default 1.
    /// `residual_count` must be a multiple of it.
    fn block_size(&self) -> usize {
        1
    }
}

/// An error of [`LevenbergMarquardt::solve`]: the solver's own, or the problem's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError<E> {
    /// The solver refused the problem or its start (lengths, loss, non-finite residuals).
    #[error(transparent)]
    Solver(#[from] GeometryError),
    /// The problem's own error (the start point outside its domain).
    #[error(transparent)]
    Problem(E),
}

impl<E: From<GeometryError>> SolveError<E> {
    /// One error type for the caller: the problem's error as it is, the solver's
    /// converted by `From` (every spotcal error wraps [`GeometryError`]).
    pub fn into_error(self) -> E {
        match self {
            SolveError::Solver(e) => e.into(),
            SolveError::Problem(e) => e,
        }
    }
}

impl From<SolveError<GeometryError>> for GeometryError {
    fn from(e: SolveError<GeometryError>) -> Self {
        e.into_error()
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Termination {
    /// The gradient's largest component fell below `gradient_tolerance`.
    Gradient,
    /// The relative step fell below `step_tolerance`.
    Step,
    /// The relative cost reduction fell below `cost_tolerance`.
    Cost,
    /// The residuals are zero.
    ZeroResidual,
    /// `max_iterations` reached: not converged.
    MaxIterations,
    /// The damping grew without bound: no step decreases the cost. Not converged.
    Stalled,
}

impl Termination {
    /// True for the convergence criteria.
    pub fn converged(self) -> bool {
        matches!(
            self,
            Self::Gradient | Self::Step | Self::Cost | Self::ZeroResidual
        )
    }
}

/// Solver options. Build by value: `LevenbergMarquardt::default().loss(Loss::Huber(2.0))`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LevenbergMarquardt {
    /// Maximum iterations (Jacobian evaluations). Default 200.
    pub max_iterations: usize,
    /// Stop when `|dx| <= step_tolerance (|x| + step_tolerance)`. Default 1e-12.
    pub step_tolerance: f64,
    /// Stop when the relative cost reduction is below this. Default 1e-15.
    pub cost_tolerance: f64,
    /// Stop when `max |J^T r| <= gradient_tolerance`. Default 1e-14.
    pub gradient_tolerance: f64,
    /// Initial damping `mu` of the scaled system `J^T J + mu diag(J^T J)`. Default 1e-4.
    pub initial_damping: f64,
    /// Robust loss on block norms. Default [`Loss::Squared`].
    pub loss: Loss,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            step_tolerance: 1e-12,
            cost_tolerance: 1e-15,
            gradient_tolerance: 1e-14,
            initial_damping: 1e-4,
            loss: Loss::Squared,
        }
    }
}

/// The solver's report.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Report {
    /// The solution.
    pub params: DVector<f64>,
    /// Residuals at the solution (unweighted).
    pub residuals: DVector<f64>,
    /// Robust weight of each block at the solution (all 1 for [`Loss::Squared`]).
    pub weights: DVector<f64>,
    /// Final cost `1/2 sum rho`.
    pub cost: f64,
    /// Initial cost.
    pub initial_cost: f64,
    /// Iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Weighted `J^T J` at the solution.
    pub jtj: DMatrix<f64>,
}

impl Report {
    /// Degrees of freedom `m - n` (counting weighted-out blocks as residuals).
    pub fn dof(&self) -> isize {
        self.residuals.len() as isize - self.params.len() as isize
    }

    /// The a-posteriori variance factor `s^2 = sum w r^2 / (m - n)`.
    pub fn variance_factor(&self) -> Result<f64> {
        let dof = self.dof();
        if dof <= 0 {
            return Err(GeometryError::NotEnoughPoints {
                needed: self.params.len() + 1,
                got: self.residuals.len(),
            });
        }
        let bs = self.residuals.len() / self.weights.len().max(1);
        let mut ss = 0.0;
        for (i, r) in self.residuals.iter().enumerate() {
            ss += self.weights[i / bs.max(1)] * r * r;
        }
        Ok(ss / dof as f64)
    }

    /// Parameter covariance `s^2 (J^T J)^-1` with `s^2` from [`Self::variance_factor`].
    pub fn covariance(&self) -> Result<DMatrix<f64>> {
        let s2 = self.variance_factor()?;
        Ok(self.unscaled_covariance()? * s2)
    }

    /// Parameter covariance for a known residual standard deviation `sigma`:
    /// `sigma^2 (J^T J)^-1` (the Cramér-Rao bound when the model is right).
    pub fn covariance_with_sigma(&self, sigma: f64) -> Result<DMatrix<f64>> {
        Ok(self.unscaled_covariance()? * (sigma * sigma))
    }

    /// `(J^T J)^-1`, or [`GeometryError::Degenerate`] when some parameter combination is
    /// not identifiable (relative eigenvalue below 1e-14).
    pub fn unscaled_covariance(&self) -> Result<DMatrix<f64>> {
        inverse_spd(&self.jtj)
    }
}

/// Inverse of a symmetric positive (semi)definite matrix with a rank check: a normal
/// matrix's inverse (the covariance), or [`GeometryError::Degenerate`] when some parameter
/// combination is not identifiable (relative eigenvalue below 1e-14).
pub fn inverse_spd(m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let eig = m.clone().symmetric_eigen();
    let max = eig.eigenvalues.amax();
    let min = eig.eigenvalues.min();
    if !(min > 1e-14 * max) {
        return Err(GeometryError::Degenerate {
            reason: format!(
                "parameters not identifiable: J^T J has eigenvalue {min:e} vs largest {max:e}"
            ),
        });
    }
    let inv_vals = eig.eigenvalues.map(|v| 1.0 / v);
    Ok(&eig.eigenvectors * DMatrix::from_diagonal(&inv_vals) * eig.eigenvectors.transpose())
}

impl LevenbergMarquardt {
    /// Set the maximum number of iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Set the relative step tolerance.
    pub fn step_tolerance(mut self, t: f64) -> Self {
        self.step_tolerance = t;
        self
    }
    /// Set the relative cost-reduction tolerance.
    pub fn cost_tolerance(mut self, t: f64) -> Self {
        self.cost_tolerance = t;
        self
    }
    /// Set the gradient tolerance.
    pub fn gradient_tolerance(mut self, t: f64) -> Self {
        self.gradient_tolerance = t;
        self
    }
    /// Set the initial relative damping.
    pub fn initial_damping(mut self, d: f64) -> Self {
        self.initial_damping = d;
        self
    }
    /// Set the robust loss.
    pub fn loss(mut self, loss: Loss) -> Self {
        self.loss = loss;
        self
    }

    /// Minimise from `x0`.
    ///
    /// Errors ([`SolveError::Solver`]): [`GeometryError::LengthMismatch`] if `x0` has the
    /// wrong length or the block size does not divide m; [`GeometryError::NotEnoughPoints`]
    /// if m < n; [`GeometryError::NonFinite`] if the start produces non-finite residuals.
    /// [`SolveError::Problem`]: the problem's own error if the start point (or the
    /// accepted solution, when its Jacobian is evaluated) is outside its domain.
    /// Non-convergence is not an error: see [`Report::termination`].
    pub fn solve<P: Problem + ?Sized>(
        &self,
        problem: &P,
        x0: DVector<f64>,
    ) -> Result<Report, SolveError<P::Error>> {
        let (m, n) = (problem.residual_count(), problem.parameter_count());
        if x0.len() != n {
            return Err(GeometryError::LengthMismatch {
                what: "start point and parameter count",
                left: x0.len(),
                right: n,
            }
            .into());
        }
        let bs = problem.block_size().max(1);
        if m % bs != 0 {
            return Err(GeometryError::LengthMismatch {
                what: "residual count and block size",
                left: m,
                right: bs,
            }
            .into());
        }
        if m < n {
            return Err(GeometryError::NotEnoughPoints { needed: n, got: m }.into());
        }
        self.loss.validate()?;
        let blocks = m / bs;
        let mut x = x0;
        let mut r = DVector::zeros(m);
        problem.residuals(&x, &mut r).map_err(SolveError::Problem)?;
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: "residuals at the start point",
                index: i,
            }
            .into());
        }
        let mut evaluations = 1;
        let mut w = DVector::from_element(blocks, 1.0);
        let mut cost = self.loss.cost(&r, bs, &mut w);
        let initial_cost = cost;
        let mut j = DMatrix::zeros(m, n);
        let mut r_new = DVector::zeros(m);
        let mut w_new = w.clone();
        let mut mu = -1.0;
        let mut nu = 2.0;
        let mut iterations = 0;
        let (jtj, termination) = loop {
            problem.jacobian(&x, &mut j).map_err(SolveError::Problem)?;
            iterations += 1;
            let (jtj, g) = weighted_normal_equations(&j, &r, &w, bs);
            if cost == 0.0 {
                break (jtj, Termination::ZeroResidual);
            }
            if g.amax() <= self.gradient_tolerance {
                break (jtj, Termination::Gradient);
            }
            if iterations > self.max_iterations {
                break (jtj, Termination::MaxIterations);
            }
            let diag: DVector<f64> = {
                let d = jtj.diagonal();
                let floor = 1e-12 * d.amax().max(f64::MIN_POSITIVE);
                d.map(|v| v.max(floor))
            };
            if mu < 0.0 {
                // The damping term is mu * diag(J^T J) (Marquardt's scaling), so mu is
                // dimensionless: scaling it by the largest diagonal as well (Nielsen's
                // rule for the unscaled mu * I) would damp every parameter with a small
                // diagonal by that ratio, 1e6 and more for mixed units.
                mu = self.initial_damping.max(f64::MIN_POSITIVE);
            }
            // Inner loop: increase damping until a step lowers the cost.
            let outcome = loop {
                let mut a = jtj.clone();
                for k in 0..n {
                    a[(k, k)] += mu * diag[k];
                }
                let step = a.cholesky().map(|c| c.solve(&(-&g)));
                let Some(dx) = step else {
                    mu *= nu;
                    nu *= 2.0;
                    if !mu.is_finite() || mu > 1e30 {
                        break None;
                    }
                    continue;
                };
                let small_step =
                    dx.norm() <= self.step_tolerance * (x.norm() + self.step_tolerance);
                let x_new = &x + &dx;
                let ok = problem.residuals(&x_new, &mut r_new).is_ok()
                    && r_new.iter().all(|v| v.is_finite());
                evaluations += 1;
                let cost_new = if ok {
                    self.loss.cost(&r_new, bs, &mut w_new)
                } else {
                    f64::INFINITY
                };
                if cost_new < cost {
                    // Gain ratio: actual over predicted reduction.
                    let predicted = 0.5 * dx.dot(&(dx.component_mul(&diag) * mu - &g));
                    let rho = (cost - cost_new) / predicted.max(f64::MIN_POSITIVE);
                    mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                    nu = 2.0;
                    let small_cost = cost - cost_new <= self.cost_tolerance * cost;
                    x = x_new;
                    std::mem::swap(&mut r, &mut r_new);
                    std::mem::swap(&mut w, &mut w_new);
                    cost = cost_new;
                    break Some(if small_step {
                        Some(Termination::Step)
                    } else if small_cost {
                        Some(Termination::Cost)
                    } else {
                        None
                    });
                }
                if small_step {
                    // No decrease from a negligible step: at the minimum to precision.
                    break Some(Some(Termination::Step));
                }
                mu *= nu;
                nu *= 2.0;
                if !mu.is_finite() || mu > 1e30 {
                    break None;
                }
            };
            match outcome {
                None => break (jtj, Termination::Stalled),
                Some(Some(t)) => {
                    // Recompute J^T J at the accepted point for the covariance.
                    problem.jacobian(&x, &mut j).map_err(SolveError::Problem)?;
                    let (jtj, _) = weighted_normal_equations(&j, &r, &w, bs);
                    break (jtj, t);
                }
                Some(None) => {}
            }
        };
        Ok(Report {
            params: x,
            residuals: r,
            weights: w,
            cost,
            initial_cost,
            iterations,
            evaluations,
            termination,
            jtj,
        })
    }
}

/// `J^T W J` and `J^T W r` with one weight per block.
fn weighted_normal_equations(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    w: &DVector<f64>,
    bs: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    // `transpose() * j` goes through nalgebra's gemm (matrixmultiply for these sizes),
    // several times faster than `tr_mul`'s column dot products for tall Jacobians, and
    // 1.5x faster than accumulating one triangle row by row (laser/calibrate_90: 1.84 vs
    // 2.84 ms, measured 2026-12-13).
    if w.iter().all(|v| *v == 1.0) {
        let jt = j.transpose();
        return (&jt * j, &jt * r);
    }
    // Weight the columns of J^T (contiguous) rather than the rows of J (strided).
    let sw = DVector::from_fn(r.len(), |i, _| w[i / bs].sqrt());
    let mut jt = j.transpose();
    for (mut col, s) in jt.column_iter_mut().zip(sw.iter()) {
        col *= *s;
    }
    let rw = r.component_mul(&sw);
    (&jt * jt.transpose(), &jt * rw)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fit y = a exp(b t) (a classic small nonlinear problem).
    struct Exp {
        t: Vec<f64>,
        y: Vec<f64>,
    }

    impl Problem for Exp {
        type Error = GeometryError;
        fn residual_count(&self) -> usize {
            self.t.len()
        }
        fn parameter_count(&self) -> usize {
            2
        }
        fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
            for (i, (&t, &y)) in self.t.iter().zip(&self.y).enumerate() {
                out[i] = x[0] * (x[1] * t).exp() - y;
            }
            Ok(())
        }
        fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
            for (i, &t) in self.t.iter().enumerate() {
                let e = (x[1] * t).exp();
                out[(i, 0)] = e;
                out[(i, 1)] = x[0] * t * e;
            }
            Ok(())
        }
    }

    fn data(outlier: bool) -> Exp {
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
        let mut y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, &t)| 2.0 * (-1.3 * t).exp() + 1e-3 * ((i * 7 % 5) as f64 - 2.0))
            .collect();
        if outlier {
            y[5] += 1.0;
        }
        Exp { t, y }
    }

    #[test]
    fn converges_and_reports() {
        let p = data(false);
        let rep = LevenbergMarquardt::default()
            .solve(&p, DVector::from_vec(vec![1.0, 0.0]))
            .unwrap();
        assert!(rep.termination.converged(), "{:?}", rep.termination);
        assert!((rep.params[0] - 2.0).abs() < 5e-3 && (rep.params[1] + 1.3).abs() < 5e-3);
        let cov = rep.covariance().unwrap();
        assert!(cov[(0, 0)] > 0.0 && cov[(1, 1)] > 0.0);
        let check = check_jacobian(&p, &rep.params, 1e-6).unwrap();
        assert!(check.max_relative_error < 1e-6, "{check:?}");
    }

    #[test]
    fn robust_loss_downweights_the_outlier() {
        let p = data(true);
        let x0 = DVector::from_vec(vec![1.0, 0.0]);
        let plain = LevenbergMarquardt::default().solve(&p, x0.clone()).unwrap();
        for loss in [Loss::Huber(0.01), Loss::Cauchy(0.01)] {
            let robust = LevenbergMarquardt::default()
                .loss(loss)
                .solve(&p, x0.clone())
                .unwrap();
            let err = |r: &Report| (r.params[0] - 2.0).abs() + (r.params[1] + 1.3).abs();
            assert!(
                err(&robust) < 0.2 * err(&plain),
                "{loss:?}: {} vs {}",
                err(&robust),
                err(&plain)
            );
            assert!(robust.weights[5] < 0.1);
        }
    }

    #[test]
    fn normal_equations_match_the_dense_products() {
        // Blocks of 2 residuals with per-block weights, some zero Jacobian entries.
        let (m, n) = (14, 5);
        let j = DMatrix::from_fn(m, n, |r, c| {
            if (r + c) % 4 == 0 {
                0.0
            } else {
                ((r * 7 + c * 3) % 11) as f64 - 5.0
            }
        });
        let r = DVector::from_fn(m, |i, _| (i as f64).sin());
        let w = DVector::from_fn(m / 2, |i, _| 0.25 + i as f64);
        let wd = DMatrix::from_diagonal(&DVector::from_fn(m, |i, _| w[i / 2]));
        let (jtj, g) = weighted_normal_equations(&j, &r, &w, 2);
        assert!((jtj - j.transpose() * &wd * &j).norm() < 1e-12);
        assert!((g - j.transpose() * &wd * &r).norm() < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = data(false);
        assert!(
            LevenbergMarquardt::default()
                .solve(&p, DVector::zeros(3))
                .is_err()
        );
        let tiny = Exp {
            t: vec![0.0],
            y: vec![1.0],
        };
        assert!(matches!(
            LevenbergMarquardt::default().solve(&tiny, DVector::zeros(2)),
            Err(SolveError::Solver(GeometryError::NotEnoughPoints { .. }))
        ));
        assert!(
            LevenbergMarquardt::default()
                .loss(Loss::Huber(-1.0))
                .solve(&p, DVector::zeros(2))
                .is_err()
        );
    }
}
