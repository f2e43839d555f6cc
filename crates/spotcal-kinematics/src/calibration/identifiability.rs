//! Which of the 24 raw parameters a design identifies: the rank of the column-scaled,
//! whitened identification Jacobian (SVD), a greedy choice in a preferred order, the lost
//! directions by name, and the observability indices of Sun & Hollerbach (1997).

use nalgebra::{DMatrix, DVector, Matrix3};

use super::residuals::{system, weights_at};
use super::{CalibrationConfig, Measurement, check_data};
use crate::Result;
use crate::geometry::{Geometry, PARAMS_PER_LEG};

/// Which raw parameters are identifiable, and how well.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Identifiability {
    /// Rank of the identification Jacobian.
    pub rank: usize,
    /// Indices of the identified parameters (into [`Geometry::params`]), ascending.
    pub selected: Vec<usize>,
    /// Their names.
    pub names: Vec<String>,
    /// Singular values of the column-scaled Jacobian of the selected parameters,
    /// descending.
    pub singular_values: Vec<f64>,
    /// `sigma_max / sigma_min` of the selected parameters.
    pub condition: f64,
    /// O1 = (prod sigma)^(1/n) / sqrt(m).
    pub o1: f64,
    /// O3 = sigma_min.
    pub o3: f64,
    /// O4 = sigma_min^2 / sigma_max (noise amplification index).
    pub o4: f64,
    /// The unidentifiable directions of the 24 raw parameters, each as the parameters
    /// with the largest components (e.g. `leg1.fixed.x 0.71 leg1.offset -0.71`).
    pub lost: Vec<String>,
}

/// Preferred order of selection within a leg: scale, offset, angles, points.
const PREFERENCE: [usize; PARAMS_PER_LEG] = [6, 7, 2, 5, 0, 1, 3, 4];

pub(super) fn scaled_columns(j: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let mut s = j.clone();
    let mut norms = vec![0.0; j.ncols()];
    for (c, mut col) in s.column_iter_mut().enumerate() {
        let n = col.norm();
        norms[c] = n;
        if n > 0.0 {
            col /= n;
        }
    }
    (s, norms)
}

fn analyse(j: &DMatrix<f64>, tol: f64) -> Result<Identifiability> {
    let names = Geometry::param_names();
    let (s, norms) = scaled_columns(j);
    let svd = spotcal_geometry::linalg::svd(&s, false)?;
    let sv = &svd.singular_values;
    let smax = sv.max();
    let rank = sv.iter().filter(|v| **v > tol * smax).count();
    // Lost directions: right singular vectors of (near-)zero singular values. V^T is
    // square, so with fewer rows than parameters its last rows (singular value zero,
    // not stored) are lost directions too.
    let mut lost = Vec::new();
    for k in 0..svd.v_t.nrows() {
        if sv.get(k).is_some_and(|v| *v > tol * smax) {
            continue;
        }
        let row = svd.v_t.row(k);
        let mut comps: Vec<(usize, f64)> = row
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, c)| c.abs() > 0.1)
            .collect();
        comps.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let text: Vec<String> = comps
            .iter()
            .take(6)
            .map(|(i, c)| format!("{} {c:.2}", names[*i]))
            .collect();
        lost.push(text.join(" "));
    }
    // Greedy selection in the preferred order by Gram-Schmidt on the scaled columns.
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut selected = Vec::new();
    for &p in &PREFERENCE {
        for leg in 0..3 {
            let c = leg * PARAMS_PER_LEG + p;
            if !(norms[c] > 0.0) {
                continue;
            }
            let mut v: DVector<f64> = s.column(c).into_owned();
            for b in &basis {
                let d = b.dot(&v);
                v -= b * d;
            }
            let n = v.norm();
            if n > tol.sqrt() && selected.len() < rank {
                basis.push(v / n);
                selected.push(c);
            }
        }
    }
    selected.sort_unstable();
    let sub = DMatrix::from_fn(s.nrows(), selected.len(), |r, c| s[(r, selected[c])]);
    // Non-increasing.
    let ssv: Vec<f64> = if selected.is_empty() {
        Vec::new()
    } else {
        spotcal_geometry::linalg::singular_values(&sub)?
            .iter()
            .copied()
            .collect()
    };
    let n = ssv.len().max(1) as f64;
    let (hi, lo) = (
        ssv.first().copied().unwrap_or(0.0),
        ssv.last().copied().unwrap_or(0.0),
    );
    let o1 = (ssv
        .iter()
        .map(|v| v.max(f64::MIN_POSITIVE).ln())
        .sum::<f64>()
        / n)
        .exp()
        / (s.nrows() as f64).sqrt();
    Ok(Identifiability {
        rank,
        names: selected.iter().map(|&i| names[i].clone()).collect(),
        selected,
        condition: hi / lo,
        o1,
        o3: lo,
        o4: lo * lo / hi,
        singular_values: ssv,
        lost,
    })
}

/// The identifiable parameter set of a design (poses and readings) at `geometry`.
///
/// # Errors
/// [`crate::KinematicsError::NonFinite`], [`crate::KinematicsError::Singular`] for a pose at a leg
/// singularity, [`crate::KinematicsError::InvalidParameter`] for bad options.
pub fn identify(
    geometry: &Geometry,
    data: &[Measurement],
    config: &CalibrationConfig,
) -> Result<Identifiability> {
    Ok(design(geometry, data, config)?.identifiability)
}

/// A design at a geometry: its weights, whitened Jacobian and identifiability (shared by
/// [`identify`], [`calibrate`]'s first pass and [`select_poses`]).
pub(super) struct DesignAnalysis {
    pub(super) identifiability: Identifiability,
    pub(super) weights: Vec<Matrix3<f64>>,
    pub(super) jacobian: DMatrix<f64>,
}

pub(super) fn design(
    geometry: &Geometry,
    data: &[Measurement],
    config: &CalibrationConfig,
) -> Result<DesignAnalysis> {
    config.validate()?;
    check_data(data)?;
    let weights = weights_at(geometry, data, config)?;
    let (_, jacobian) = system(geometry, data, &weights, config.method)?;
    Ok(DesignAnalysis {
        identifiability: analyse(&jacobian, config.rank_tolerance)?,
        weights,
        jacobian,
    })
}
