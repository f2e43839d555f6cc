//! Singular value decomposition of dynamically sized matrices, by `faer`.
//!
//! nalgebra 0.35's general SVD (`DMatrix::svd`, `try_svd`) sometimes returns factors
//! that do not reproduce the matrix: on 20 000 random 60x9 matrices, 79 had a relative
//! reconstruction error above 1e-12 (worst 2e-8), and on rank-2 3x3 matrices stored as
//! `DMatrix`, 657 in 20 000 (worst 0.9) (nalgebra issue #1172; `docs/decisions.md`, D25).
//! faer's SVD had none above 4e-15 on the same matrices. Every SVD of a dynamically sized
//! matrix in spotcal goes through this module. (nalgebra's fixed-size 2x2 and 3x3 SVDs
//! use closed-form special cases that were accurate in the same test and are kept.)
//!
//! The factors come back as nalgebra types: `A = U diag(s) V^T` with the singular values
//! `s` in non-increasing order. `V^T` is always square (`ncols x ncols`), also for a wide
//! matrix, so its last row spans the null space of a rank-deficient system (the DLT's
//! use); `U` is thin (`nrows x min(nrows, ncols)`) when requested.
//!
//! Corresponds to `cv::SVD::compute` (OpenCV) and `numpy.linalg.svd`.

use nalgebra::{DMatrix, DVector};

use crate::{GeometryError, Result};

/// A singular value decomposition `A = U diag(s) V^T`; see the module docs.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Svd {
    /// Thin left singular vectors (`nrows x min(nrows, ncols)`), when requested.
    pub u: Option<DMatrix<f64>>,
    /// Singular values, non-increasing, `min(nrows, ncols)` of them.
    pub singular_values: DVector<f64>,
    /// Right singular vectors as rows, square `ncols x ncols`.
    pub v_t: DMatrix<f64>,
}

fn to_faer(m: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn from_faer(m: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn check(m: &DMatrix<f64>, what: &'static str) -> Result<()> {
    if m.is_empty() {
        return Err(GeometryError::Degenerate {
            reason: format!("{what}: the matrix is empty"),
        });
    }
    if let Some(index) = m.iter().position(|v| !v.is_finite()) {
        return Err(GeometryError::NonFinite { what, index });
    }
    Ok(())
}

fn did_not_converge(what: &'static str) -> GeometryError {
    GeometryError::DidNotConverge {
        what,
        iterations: 0,
        last_step: f64::NAN,
    }
}

/// The SVD of `m`; `with_u` also returns the thin `U`.
///
/// # Errors
/// [`GeometryError::Degenerate`] for an empty matrix, [`GeometryError::NonFinite`] for a
/// NaN or infinite entry (with its column-major index), [`GeometryError::DidNotConverge`]
/// when faer's iteration fails.
pub fn svd(m: &DMatrix<f64>, with_u: bool) -> Result<Svd> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::svd::{ComputeSvdVectors, svd_scratch};
    check(m, "SVD input")?;
    let (rows, cols) = m.shape();
    let k = rows.min(cols);
    let a = to_faer(m);
    // faer's low-level routine: U only when asked (the DLTs need V alone, which halves
    // the time), V always square (the null space of a wide matrix), sequential.
    let compute_u = if with_u {
        ComputeSvdVectors::Thin
    } else {
        ComputeSvdVectors::No
    };
    let par = faer::Par::Seq;
    let mut s = faer::diag::Diag::<f64>::zeros(k);
    let mut u = with_u.then(|| faer::Mat::<f64>::zeros(rows, k));
    let mut v = faer::Mat::<f64>::zeros(cols, cols);
    let scratch = svd_scratch::<f64>(
        rows,
        cols,
        compute_u,
        ComputeSvdVectors::Full,
        par,
        Default::default(),
    );
    let mut buffer = MemBuffer::new(scratch);
    faer::linalg::svd::svd(
        a.as_ref(),
        s.as_mut(),
        u.as_mut().map(|u| u.as_mut()),
        Some(v.as_mut()),
        par,
        MemStack::new(&mut buffer),
        Default::default(),
    )
    .map_err(|_| did_not_converge("SVD"))?;
    let s = s.column_vector();
    Ok(Svd {
        u: u.map(|u| from_faer(u.as_ref())),
        singular_values: DVector::from_fn(k, |i, _| s[i]),
        v_t: from_faer(v.transpose()),
    })
}

/// The singular values of `m`, non-increasing.
///
/// # Errors
/// As [`svd`].
pub fn singular_values(m: &DMatrix<f64>) -> Result<DVector<f64>> {
    check(m, "SVD input")?;
    let s = to_faer(m)
        .singular_values()
        .map_err(|_| did_not_converge("SVD"))?;
    Ok(DVector::from_vec(s))
}

impl Svd {
    /// The right singular vector of the smallest singular value: the unit `x`
    /// minimising `|A x|` (the last row of `V^T`).
    pub fn null_vector(&self) -> DVector<f64> {
        let last = self.v_t.nrows() - 1;
        self.v_t.row(last).transpose()
    }

    /// The minimum-norm least-squares solution of `A x = b`, ignoring singular values
    /// at or below `rcond * s_max`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] when `U` was not computed,
    /// [`GeometryError::LengthMismatch`] when `b` does not have `nrows` entries.
    pub fn solve(&self, b: &DVector<f64>, rcond: f64) -> Result<DVector<f64>> {
        let Some(u) = &self.u else {
            return Err(GeometryError::InvalidParameter {
                name: "u",
                reason: "solve needs the SVD computed with U".into(),
            });
        };
        if b.len() != u.nrows() {
            return Err(GeometryError::LengthMismatch {
                what: "SVD solve: rows of A, entries of b",
                left: u.nrows(),
                right: b.len(),
            });
        }
        let s = &self.singular_values;
        let cut = rcond.max(0.0) * s.max();
        let utb = u.tr_mul(b);
        let mut x = DVector::zeros(self.v_t.ncols());
        for (i, &si) in s.iter().enumerate() {
            if si > cut {
                x += self.v_t.row(i).transpose() * (utb[i] / si);
            }
        }
        Ok(x)
    }

    /// The Moore-Penrose pseudo-inverse `V diag(1/s) U^T` (`ncols x nrows`), ignoring
    /// singular values at or below `rcond * s_max`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] when `U` was not computed.
    pub fn pseudo_inverse(&self, rcond: f64) -> Result<DMatrix<f64>> {
        let Some(u) = &self.u else {
            return Err(GeometryError::InvalidParameter {
                name: "u",
                reason: "the pseudo-inverse needs the SVD computed with U".into(),
            });
        };
        let s = &self.singular_values;
        let cut = rcond.max(0.0) * s.max();
        let mut p = DMatrix::zeros(self.v_t.ncols(), u.nrows());
        for (i, &si) in s.iter().enumerate() {
            if si > cut {
                p += self.v_t.row(i).transpose() * u.column(i).transpose() / si;
            }
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn reconstruction_error(m: &DMatrix<f64>, d: &Svd) -> f64 {
        let u = d.u.as_ref().unwrap();
        let k = d.singular_values.len();
        let vt = d.v_t.rows(0, k);
        (u * DMatrix::from_diagonal(&d.singular_values) * vt - m).norm() / m.norm()
    }

    #[test]
    fn factors_reproduce_the_matrix_where_nalgebra_did_not() {
        // Shapes the estimators use; rank-deficient 3x3 is the planar Kabsch case.
        let mut rng = ChaCha8Rng::seed_from_u64(25);
        for &(r, c, rank_deficient) in &[(3, 3, true), (9, 6, false), (60, 9, false), (8, 9, false)]
        {
            for _ in 0..2000 {
                let mut m = DMatrix::from_fn(r, c, |_, _| rng.random_range(-1.0..1.0));
                if rank_deficient {
                    let col = m.column(0) + m.column(1);
                    m.set_column(2, &col);
                }
                let d = svd(&m, true).unwrap();
                assert!(reconstruction_error(&m, &d) < 1e-13, "{r}x{c}");
                assert!(
                    d.singular_values
                        .as_slice()
                        .windows(2)
                        .all(|w| w[0] >= w[1])
                );
                let vtv = &d.v_t * d.v_t.transpose() - DMatrix::identity(c, c);
                assert!(vtv.norm() < 1e-13, "{r}x{c}: V not orthogonal");
                let s = singular_values(&m).unwrap();
                assert!((s - &d.singular_values).norm() < 1e-13);
            }
        }
    }

    #[test]
    fn the_well_conditioned_system_nalgebra_solved_to_6e_6() {
        // The hand-eye translation system (9 x 6, condition 4.5) of CI's failing seed:
        // any well-conditioned system must be solved to rounding.
        let mut rng = ChaCha8Rng::seed_from_u64(26);
        for _ in 0..2000 {
            let a = DMatrix::from_fn(9, 6, |_, _| rng.random_range(-1.0..1.0));
            let x = DVector::from_fn(6, |_, _| rng.random_range(-1000.0..1000.0));
            let b = &a * &x;
            let d = svd(&a, true).unwrap();
            let cond = d.singular_values[0] / d.singular_values[5];
            let got = d.solve(&b, 1e-12).unwrap();
            assert!((got - &x).norm() < 1e-13 * cond * x.norm());
        }
    }

    #[test]
    fn pseudo_inverse_of_tall_and_rank_deficient() {
        let mut rng = ChaCha8Rng::seed_from_u64(28);
        let a = DMatrix::from_fn(7, 4, |_, _| rng.random_range(-1.0..1.0));
        let p = svd(&a, true).unwrap().pseudo_inverse(1e-12).unwrap();
        assert!((&p * &a - DMatrix::identity(4, 4)).norm() < 1e-13);
        // Rank 3: the Penrose conditions A P A = A and P A P = P.
        let mut b = a.clone();
        let col = b.column(0) - b.column(1) * 2.0;
        b.set_column(3, &col);
        let p = svd(&b, true).unwrap().pseudo_inverse(1e-12).unwrap();
        assert!((&b * &p * &b - &b).norm() < 1e-13);
        assert!((&p * &b * &p - &p).norm() < 1e-12);
    }

    #[test]
    fn wide_matrix_null_vector() {
        // 8 x 9 (a four-point DLT): V^T is 9 x 9 and its last row is the null vector.
        let mut rng = ChaCha8Rng::seed_from_u64(27);
        let m = DMatrix::from_fn(8, 9, |_, _| rng.random_range(-1.0..1.0));
        let d = svd(&m, false).unwrap();
        assert_eq!(d.v_t.shape(), (9, 9));
        assert_eq!(d.singular_values.len(), 8);
        let v = d.null_vector();
        assert!((&m * &v).norm() < 1e-14);
        assert!((v.norm() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            svd(&DMatrix::zeros(0, 3), true),
            Err(GeometryError::Degenerate { .. })
        ));
        let mut m = DMatrix::identity(3, 3);
        m[(1, 2)] = f64::NAN;
        assert!(matches!(
            svd(&m, true),
            Err(GeometryError::NonFinite { index: 7, .. })
        ));
        let d = svd(&DMatrix::identity(3, 3), false).unwrap();
        assert!(matches!(
            d.solve(&DVector::zeros(3), 0.0),
            Err(GeometryError::InvalidParameter { .. })
        ));
        let d = svd(&DMatrix::identity(3, 3), true).unwrap();
        assert!(matches!(
            d.solve(&DVector::zeros(2), 0.0),
            Err(GeometryError::LengthMismatch { .. })
        ));
    }
}
