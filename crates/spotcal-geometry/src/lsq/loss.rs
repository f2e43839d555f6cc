//! Robust losses applied to residual-block norms, by iteratively reweighted least squares.

use nalgebra::DVector;

use crate::{GeometryError, Result};

/// A robust loss `rho(s)` of the squared block norm `s = |r_b|^2`.
///
/// Costs are `1/2 sum rho(s_b)`; the IRLS weight of a block is `rho'(s_b)`.
/// These are Ceres' `HuberLoss` and `CauchyLoss` with scale `k` in residual units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Loss {
    /// Plain least squares: `rho(s) = s`.
    Squared,
    /// Huber with threshold k: `s` for `s <= k^2`, `2 k sqrt(s) - k^2` beyond.
    Huber(f64),
    /// Cauchy with scale c: `c^2 ln(1 + s / c^2)`.
    Cauchy(f64),
}

impl Loss {
    pub(crate) fn validate(&self) -> Result<()> {
        match *self {
            Loss::Squared => Ok(()),
            Loss::Huber(k) | Loss::Cauchy(k) if k.is_finite() && k > 0.0 => Ok(()),
            Loss::Huber(k) | Loss::Cauchy(k) => Err(GeometryError::InvalidParameter {
                name: "loss scale",
                reason: format!("must be finite and positive, got {k}"),
            }),
        }
    }

    /// `rho(s)`.
    pub fn rho(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => s,
            Loss::Huber(k) => {
                if s <= k * k {
                    s
                } else {
                    2.0 * k * s.sqrt() - k * k
                }
            }
            Loss::Cauchy(c) => c * c * (s / (c * c)).ln_1p(),
        }
    }

    /// `rho'(s)`, the IRLS weight.
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber(k) => {
                if s <= k * k {
                    1.0
                } else {
                    k / s.sqrt()
                }
            }
            Loss::Cauchy(c) => 1.0 / (1.0 + s / (c * c)),
        }
    }

    /// Total cost `1/2 sum rho(|r_b|^2)`; writes each block's weight into `w`.
    pub(crate) fn cost(&self, r: &DVector<f64>, bs: usize, w: &mut DVector<f64>) -> f64 {
        let mut total = 0.0;
        for (b, chunk) in r.as_slice().chunks(bs).enumerate() {
            let s: f64 = chunk.iter().map(|v| v * v).sum();
            total += self.rho(s);
            w[b] = self.weight(s);
        }
        0.5 * total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_derivatives_of_rho() {
        for loss in [Loss::Squared, Loss::Huber(1.5), Loss::Cauchy(0.7)] {
            for s in [0.1, 1.0, 2.0, 9.0, 100.0] {
                let h = 1e-6 * s;
                let d = (loss.rho(s + h) - loss.rho(s - h)) / (2.0 * h);
                assert!((d - loss.weight(s)).abs() < 1e-6, "{loss:?} at {s}");
            }
        }
    }
}
