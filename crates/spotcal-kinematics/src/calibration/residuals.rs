//! The residuals of both methods, their Jacobians in the 24 raw parameters, and their
//! whitening by the reading quantisation and the pose covariance.

use nalgebra::{DMatrix, DVector, Matrix3, Vector2};

use super::{CalibrationConfig, Measurement, Method};
use crate::geometry::{Geometry, PARAM_COUNT, PARAMS_PER_LEG, cross};
use crate::ik::{self, perp, rot};
use crate::{KinematicsError, Result};

/// Residuals of one measurement (3), their Jacobians with respect to the 24 raw
/// parameters (only the leg's own 8 columns are non-zero) and to the pose.
pub(super) struct Linearised {
    pub(super) r: [f64; 3],
    /// Per leg: d r_i / d (its 8 parameters).
    dp: [[f64; PARAMS_PER_LEG]; 3],
    /// d r / d (a, b, phi).
    dpose: Matrix3<f64>,
    /// d r_i / d m~_i.
    dm: [f64; 3],
}

pub(super) fn linearise(g: &Geometry, m: &Measurement, method: Method) -> Result<Linearised> {
    let r_phi = rot(m.pose.phi);
    let t = Vector2::new(m.pose.a, m.pose.b);
    let mut out = Linearised {
        r: [0.0; 3],
        dp: [[0.0; PARAMS_PER_LEG]; 3],
        dpose: Matrix3::zeros(),
        dm: [0.0; 3],
    };
    for (i, l) in g.legs.iter().enumerate() {
        let u = l.fixed.direction;
        let ju = perp(&u);
        let rv = r_phi * l.rail.direction;
        let jrv = perp(&rv);
        let rb = r_phi * l.rail.point.coords;
        let rmat = r_phi.matrix();
        match method {
            Method::InverseKinematic => {
                let d = cross(&u, &rv);
                if !(d.abs() > ik::SINGULAR_SINE) {
                    return Err(KinematicsError::Singular {
                        leg: i,
                        sine: d.abs(),
                    });
                }
                let w = t + rb - l.fixed.point.coords;
                let q = cross(&w, &rv) / d;
                let k = l.scale;
                let model = (q - l.offset) / k;
                out.r[i] = m.readings[i] - model;
                // dq/dw = (rv.y, -rv.x) / d.
                let gw = Vector2::new(rv.y, -rv.x) / d;
                let dq_dtheta = -q * cross(&ju, &rv) / d;
                let gb = rmat.transpose() * gw;
                let dq_dpsi = (cross(&w, &jrv) - q * cross(&u, &jrv)) / d;
                let dq = [-gw.x, -gw.y, dq_dtheta, gb.x, gb.y, dq_dpsi];
                for (c, v) in dq.iter().enumerate() {
                    out.dp[i][c] = -v / k;
                }
                out.dp[i][6] = (q - l.offset) / (k * k);
                out.dp[i][7] = 1.0 / k;
                let dq_dphi =
                    (cross(&perp(&rb), &rv) + cross(&w, &jrv)) / d - q * cross(&u, &jrv) / d;
                out.dpose[(i, 0)] = -gw.x / k;
                out.dpose[(i, 1)] = -gw.y / k;
                out.dpose[(i, 2)] = -dq_dphi / k;
                out.dm[i] = 1.0;
            }
            Method::Implicit => {
                let qm = l.scale * m.readings[i] + l.offset;
                let p = l.fixed.point.coords + u * qm;
                let z = p - t - rb;
                out.r[i] = cross(&rv, &z);
                // d(rv x z)/dz = (-rv.y, rv.x).
                let gz = Vector2::new(-rv.y, rv.x);
                let gb = -(rmat.transpose() * gz);
                out.dp[i] = [
                    gz.x,
                    gz.y,
                    gz.dot(&(ju * qm)),
                    gb.x,
                    gb.y,
                    cross(&jrv, &z),
                    gz.dot(&u) * m.readings[i],
                    gz.dot(&u),
                ];
                out.dpose[(i, 0)] = -gz.x;
                out.dpose[(i, 1)] = -gz.y;
                out.dpose[(i, 2)] = cross(&jrv, &z) - cross(&rv, &perp(&rb));
                out.dm[i] = gz.dot(&u) * l.scale;
            }
        }
    }
    Ok(out)
}

/// Whitening matrix `L^-1` (`L L^T` the residual covariance) of one measurement.
fn whitening(lin: &Linearised, m: &Measurement, cfg: &CalibrationConfig) -> Result<Matrix3<f64>> {
    let cp = m.pose_covariance.unwrap_or_else(|| {
        Matrix3::from_diagonal(&nalgebra::Vector3::new(
            cfg.pose_std[0].powi(2),
            cfg.pose_std[1].powi(2),
            cfg.pose_std[2].powi(2),
        ))
    });
    let mut c = lin.dpose * cp * lin.dpose.transpose();
    for i in 0..3 {
        c[(i, i)] += (lin.dm[i] * cfg.reading_std).powi(2);
    }
    let l = c.cholesky().ok_or_else(|| KinematicsError::Degenerate {
        reason: "a measurement's residual covariance is not positive definite".into(),
    })?;
    l.l()
        .try_inverse()
        .ok_or_else(|| KinematicsError::Degenerate {
            reason: "a measurement's residual covariance is singular".into(),
        })
}

/// The whitened residual vector (3N) and Jacobian (3N x 24) at `g`.
pub(super) fn system(
    g: &Geometry,
    data: &[Measurement],
    weights: &[Matrix3<f64>],
    method: Method,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let n = data.len();
    let mut r = DVector::zeros(3 * n);
    let mut j = DMatrix::zeros(3 * n, PARAM_COUNT);
    for (k, m) in data.iter().enumerate() {
        let lin = linearise(g, m, method)?;
        let w = &weights[k];
        let rv = w * nalgebra::Vector3::from(lin.r);
        for i in 0..3 {
            r[3 * k + i] = rv[i];
        }
        for leg in 0..3 {
            for c in 0..PARAMS_PER_LEG {
                let col = leg * PARAMS_PER_LEG + c;
                for i in 0..3 {
                    j[(3 * k + i, col)] += w[(i, leg)] * lin.dp[leg][c];
                }
            }
        }
    }
    Ok((r, j))
}

pub(super) fn weights_at(
    g: &Geometry,
    data: &[Measurement],
    cfg: &CalibrationConfig,
) -> Result<Vec<Matrix3<f64>>> {
    if !cfg.weighted {
        return Ok(vec![Matrix3::identity(); data.len()]);
    }
    data.iter()
        .map(|m| {
            let lin = linearise(g, m, cfg.method)?;
            whitening(&lin, m, cfg)
        })
        .collect()
}
