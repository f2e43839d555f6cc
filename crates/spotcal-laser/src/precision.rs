//! Parameter standard deviations: from a fit's covariance, and before any data exist,
//! from a planned set of hand poses (the Cramér-Rao bound `sigma^2 (J^T J)^-1` at the
//! expected parameters: a planning aid).

use nalgebra::{DMatrix, Isometry3};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::rotation::EulerZyx;

use crate::model::{LaserParams, PARAMETER_COUNT, Sample};
use crate::refine::normal_matrix;
use crate::{LaserError, Result};

/// Standard deviations of the 13 parameters in the paper's parameterisation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ParameterStd {
    /// `base_from_camera` rotation as ZYX Euler angles `(theta, phi, psi)`, rad
    /// (`R = Rz(theta) Ry(phi) Rx(psi)`).
    pub base_from_camera_rotation_rad: [f64; 3],
    /// `base_from_camera` translation `T`, mm.
    pub base_from_camera_translation: [f64; 3],
    /// Beam direction as the paper's spherical angles `(theta, phi)`, rad.
    pub direction_ee_rad: [f64; 2],
    /// The beam origin's two free coordinates (in order, skipping the zero one), mm.
    pub origin_ee: [f64; 2],
    /// The plane's nearest point `a = d n` in the camera frame, mm.
    pub plane: [f64; 3],
}

/// The 13 reported quantities of a parameter set, in [`ParameterStd`]'s order.
pub fn reported_values(p: &LaserParams) -> [f64; PARAMETER_COUNT] {
    let e = EulerZyx::from_rotation(&p.base_from_camera.rotation.to_rotation_matrix());
    let t = p.base_from_camera.translation.vector;
    let [th, ph] = p.beam.spherical();
    let [fi, fj] = p.beam.axis.free();
    let a = p.plane.nearest_point();
    [
        e.theta,
        e.phi,
        e.psi,
        t.x,
        t.y,
        t.z,
        th,
        ph,
        p.beam.origin_ee[fi],
        p.beam.origin_ee[fj],
        a.x,
        a.y,
        a.z,
    ]
}

fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * (a / two_pi).round()
}

/// Covariance of the reported quantities from the covariance of the local parameters
/// (first order, central differences of [`reported_values`] through
/// [`LaserParams::retract`]).
///
/// # Errors
/// [`LaserError::Degenerate`] if the parameters sit on a singularity of the reported
/// parameterisation's map.
pub fn reported_covariance(p: &LaserParams, local: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let mut jac = DMatrix::zeros(PARAMETER_COUNT, PARAMETER_COUNT);
    let h = 1e-6;
    for k in 0..PARAMETER_COUNT {
        let mut dp = [0.0; PARAMETER_COUNT];
        dp[k] = h;
        let mut dm = [0.0; PARAMETER_COUNT];
        dm[k] = -h;
        let vp = reported_values(&p.retract(&dp)?);
        let vm = reported_values(&p.retract(&dm)?);
        for i in 0..PARAMETER_COUNT {
            let diff = if i < 3 || i == 6 {
                wrap(vp[i] - vm[i])
            } else {
                vp[i] - vm[i]
            };
            jac[(i, k)] = diff / (2.0 * h);
        }
    }
    Ok(&jac * local * jac.transpose())
}

/// Standard deviations from a covariance of the reported quantities.
pub fn std_from_reported(cov: &DMatrix<f64>) -> ParameterStd {
    let s = |i: usize| cov[(i, i)].max(0.0).sqrt();
    ParameterStd {
        base_from_camera_rotation_rad: [s(0), s(1), s(2)],
        base_from_camera_translation: [s(3), s(4), s(5)],
        direction_ee_rad: [s(6), s(7)],
        origin_ee: [s(8), s(9)],
        plane: [s(10), s(11), s(12)],
    }
}

/// Inverse of `J^T J` with a rank check that names the weakest direction.
pub(crate) fn invert_normal(jtj: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    // Scale to unit diagonal so the rank test does not depend on units.
    let n = jtj.nrows();
    let d: Vec<f64> = (0..n).map(|i| jtj[(i, i)].max(0.0).sqrt()).collect();
    if let Some(i) = d.iter().position(|v| !(*v > 0.0)) {
        return Err(LaserError::Degenerate {
            reason: format!("local parameter {i} does not affect any spot"),
        });
    }
    let scaled = DMatrix::from_fn(n, n, |i, j| jtj[(i, j)] / (d[i] * d[j]));
    let eig = nalgebra::SymmetricEigen::new(scaled);
    let (mut kmin, mut kmax) = (0, 0);
    for i in 0..n {
        if eig.eigenvalues[i] < eig.eigenvalues[kmin] {
            kmin = i;
        }
        if eig.eigenvalues[i] > eig.eigenvalues[kmax] {
            kmax = i;
        }
    }
    if !(eig.eigenvalues[kmin] > 1e-12 * eig.eigenvalues[kmax]) {
        let v = eig.eigenvectors.column(kmin);
        let mut worst = 0;
        for i in 0..n {
            if v[i].abs() > v[worst].abs() {
                worst = i;
            }
        }
        return Err(LaserError::Degenerate {
            reason: format!(
                "the design does not determine all 13 parameters (weakest: local parameter \
                 {worst}, see LaserParams::retract); add orientations that tilt the beam \
                 differently and translations across the beam"
            ),
        });
    }
    let inv = DMatrix::from_fn(n, n, |i, j| {
        let mut s = 0.0;
        for k in 0..n {
            s += eig.eigenvectors[(i, k)] * eig.eigenvectors[(j, k)] / eig.eigenvalues[k];
        }
        s / (d[i] * d[j])
    });
    Ok(inv)
}

/// Predicted precision of a planned design: the Cramér-Rao bound of every parameter for
/// hand poses `poses`, expected parameters `expected` and pixel noise `sigma_px` (per
/// coordinate).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlannedPrecision {
    /// Standard deviations in the paper's parameterisation.
    pub std: ParameterStd,
    /// Covariance of the local parameters (see [`LaserParams::retract`]).
    pub covariance: DMatrix<f64>,
    /// Predicted spot pixel of each pose.
    pub pixels: Vec<nalgebra::Point2<f64>>,
}

/// The Cramér-Rao bound of a planned design (a planning aid: run it before collecting
/// data).
///
/// # Errors
/// [`LaserError::InvalidParameter`] for a bad `sigma_px`; [`LaserError::BeamMissesPlane`]
/// (with the pose index) if a pose puts no spot in front of the camera;
/// [`LaserError::Degenerate`] if the design does not determine all parameters.
pub fn plan_precision(
    camera: &Camera,
    expected: &LaserParams,
    poses: &[Isometry3<f64>],
    sigma_px: f64,
) -> Result<PlannedPrecision> {
    if !(sigma_px > 0.0) || !sigma_px.is_finite() {
        return Err(LaserError::InvalidParameter {
            name: "sigma_px",
            reason: format!("must be finite and positive, got {sigma_px}"),
        });
    }
    if 2 * poses.len() < PARAMETER_COUNT + 1 {
        return Err(LaserError::NotEnoughPoints {
            needed: PARAMETER_COUNT / 2 + 1,
            got: poses.len(),
        });
    }
    let mut pixels = Vec::with_capacity(poses.len());
    for (i, pose) in poses.iter().enumerate() {
        let p = expected
            .predict(camera, pose)
            .map_err(|e| with_index(e, i))?;
        pixels.push(p);
    }
    let samples: Vec<Sample> = poses
        .iter()
        .zip(&pixels)
        .map(|(p, px)| Sample::new(*p, *px))
        .collect();
    let used: Vec<usize> = (0..samples.len()).collect();
    let jtj = normal_matrix(camera, &samples, &used, expected)?;
    let covariance = invert_normal(&jtj)? * (sigma_px * sigma_px);
    let std = std_from_reported(&reported_covariance(expected, &covariance)?);
    Ok(PlannedPrecision {
        std,
        covariance,
        pixels,
    })
}

/// Put a sample index into a [`LaserError::BeamMissesPlane`].
pub(crate) fn with_index(e: LaserError, index: usize) -> LaserError {
    match e {
        LaserError::BeamMissesPlane { reason, .. } => LaserError::BeamMissesPlane { index, reason },
        e => e,
    }
}
