//! Finite-difference check of analytic Jacobians (for tests).

use nalgebra::{DMatrix, DVector};

use super::Problem;

/// Outcome of [`check_jacobian`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct JacobianCheck {
    /// Largest absolute difference between analytic and numerical entries.
    pub max_absolute_error: f64,
    /// Largest difference relative to `max(|analytic|, |numerical|, 1e-3 * |J|_max)`.
    pub max_relative_error: f64,
    /// Row of the worst relative entry.
    pub worst_row: usize,
    /// Column of the worst relative entry.
    pub worst_col: usize,
}

/// Compare the problem's analytic Jacobian at `x` with central differences of step
/// `relative_step * max(|x_j|, 1)`.
///
/// # Errors
/// The problem's own error when `x` or a differenced point is outside its domain.
pub fn check_jacobian<P: Problem + ?Sized>(
    problem: &P,
    x: &DVector<f64>,
    relative_step: f64,
) -> Result<JacobianCheck, P::Error> {
    let (m, n) = (problem.residual_count(), problem.parameter_count());
    let mut analytic = DMatrix::zeros(m, n);
    problem.jacobian(x, &mut analytic)?;
    let scale = analytic.amax().max(f64::MIN_POSITIVE);
    let (mut rp, mut rm) = (DVector::zeros(m), DVector::zeros(m));
    let mut out = JacobianCheck {
        max_absolute_error: 0.0,
        max_relative_error: 0.0,
        worst_row: 0,
        worst_col: 0,
    };
    for c in 0..n {
        let h = relative_step * x[c].abs().max(1.0);
        let mut xp = x.clone();
        xp[c] += h;
        let mut xm = x.clone();
        xm[c] -= h;
        problem.residuals(&xp, &mut rp)?;
        problem.residuals(&xm, &mut rm)?;
        for r in 0..m {
            let num = (rp[r] - rm[r]) / (2.0 * h);
            let ana = analytic[(r, c)];
            let abs = (num - ana).abs();
            let rel = abs / ana.abs().max(num.abs()).max(1e-3 * scale);
            out.max_absolute_error = out.max_absolute_error.max(abs);
            if rel > out.max_relative_error {
                out.max_relative_error = rel;
                out.worst_row = r;
                out.worst_col = c;
            }
        }
    }
    Ok(out)
}
