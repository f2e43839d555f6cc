//! 3x3 matrices in files (contract, "General rules": matrices are arrays of rows).

use serde_json::Value;
use spotcal_geometry::nalgebra::Matrix3;

use super::to_value;

/// A 3x3 matrix as the rows a file holds.
pub(super) fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

/// The 3x3 matrix of a file's rows.
pub(super) fn from_rows(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, k| r[i][k])
}

/// A 3x3 matrix as an array of rows.
pub fn matrix3_json(m: &Matrix3<f64>) -> Value {
    to_value(&rows(m))
}
