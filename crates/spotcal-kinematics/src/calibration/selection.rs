//! Greedy D- or E-optimal choice of calibration poses from candidates.

use nalgebra::DMatrix;
use spotcal_geometry::PlanarPose;

use super::identifiability::{DesignAnalysis, design, scaled_columns};
use super::{CalibrationConfig, Measurement};
use crate::geometry::Geometry;
use crate::ik;
use crate::{KinematicsError, Result};

/// How [`select_poses`] scores a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Criterion {
    /// Maximise `log det(J^T J)` (D-optimal; O1).
    D,
    /// Maximise the smallest eigenvalue of `J^T J` (E-optimal; O3).
    E,
}

/// Pick `count` of the candidate poses, greedily, to maximise an observability index of
/// the identifiable parameters (at `geometry`, with readings from its IK and the
/// config's noise model).
///
/// # Errors
/// [`KinematicsError::InvalidParameter`] if `count` exceeds the candidates;
/// [`KinematicsError::Singular`] if a candidate is at a leg singularity.
pub fn select_poses(
    geometry: &Geometry,
    candidates: &[PlanarPose],
    count: usize,
    criterion: Criterion,
    config: &CalibrationConfig,
) -> Result<Vec<usize>> {
    if count > candidates.len() || count == 0 {
        return Err(KinematicsError::InvalidParameter {
            name: "count",
            reason: format!("must be in 1..={}, got {count}", candidates.len()),
        });
    }
    let data: Vec<Measurement> = candidates
        .iter()
        .map(|p| Ok(Measurement::new(ik::inverse(geometry, p)?.readings, *p)))
        .collect::<Result<_>>()?;
    let DesignAnalysis {
        identifiability: ident,
        jacobian: j,
        ..
    } = design(geometry, &data, config)?;
    let (s, _) = scaled_columns(&j);
    let cols = &ident.selected;
    let n = cols.len();
    let block = |k: usize| DMatrix::from_fn(3, n, |r, c| s[(3 * k + r, cols[c])]);
    let mut info = DMatrix::<f64>::identity(n, n) * 1e-9;
    let mut chosen: Vec<usize> = Vec::with_capacity(count);
    for _ in 0..count {
        let mut best: Option<(f64, usize)> = None;
        for k in 0..candidates.len() {
            if chosen.contains(&k) {
                continue;
            }
            let b = block(k);
            let m = &info + b.transpose() * &b;
            let score = match criterion {
                Criterion::D => m.clone().cholesky().map_or(f64::NEG_INFINITY, |c| {
                    2.0 * c.l().diagonal().iter().map(|v| v.ln()).sum::<f64>()
                }),
                Criterion::E => m.symmetric_eigenvalues().min(),
            };
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, k));
            }
        }
        if let Some((_, k)) = best {
            info += block(k).transpose() * block(k);
            chosen.push(k);
        }
    }
    Ok(chosen)
}
