//! A plane-first initialisation, robust where the closed form is fragile
//! (`shared/spec/methods.md`, section 4, "What the closed form is worth").
//!
//! For a candidate plane normal `n` (camera frame) put the plane at distance 1: each spot
//! is then known up to the plane's unknown distance `d`, `X = d X1`, `X1 = x / (n . x)`.
//! Per orientation the spots are an affine image of the hand translations,
//! `X1 = A_m w + b_m`, whose right null vector is the beam direction in the base frame,
//! `v_m = R_m u_E` (a translation along the beam does not move the spot). With the beam
//! directions known, `R X + T` lies on the beam: `v_m x (d R X1 + T - R_m o_E - t) = 0`,
//! which is linear in `B = d R [e1 e2]` (the plane's in-plane axes), `c = d R n + T` and
//! the two free coordinates of `o_E`. The polar factor of `B` gives `R` and `d`. Wrong
//! normals make the maps projective instead of affine and the rotation inconsistent, so
//! the caller tries several and keeps the one that reprojects best.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, Unit, Vector3};
use spotcal_geometry::rotation::skew;

use crate::closed_form::solve_lsq;
use crate::design::Design;
use crate::model::{Beam, LaserParams, OriginAxis, Sample, WorkPlane, tangent_basis};
use crate::{LaserError, Result};

/// What does not depend on the candidate normal: per orientation the pseudo-inverse of
/// the centred translations `[w - mean, 1]` (K x 4), so that each candidate's affine fit
/// is one product.
pub(crate) struct Prep {
    pinv: Vec<DMatrix<f64>>,
}

impl Prep {
    pub(crate) fn new(samples: &[Sample], design: &Design) -> Result<Self> {
        let mut pinv = Vec::with_capacity(design.orientations.len());
        for g in &design.orientations {
            let k = g.samples.len();
            let mean: Vector3<f64> = g
                .samples
                .iter()
                .map(|&i| samples[i].base_from_ee.translation.vector)
                .fold(Vector3::zeros(), |s, t| s + t)
                / k as f64;
            let mut a = DMatrix::zeros(k, 4);
            for (r, &i) in g.samples.iter().enumerate() {
                let t = samples[i].base_from_ee.translation.vector - mean;
                for c in 0..3 {
                    a[(r, c)] = t[c];
                }
                a[(r, 3)] = 1.0;
            }
            pinv.push(spotcal_geometry::linalg::svd(&a, true)?.pseudo_inverse(1e-12)?);
        }
        Ok(Self { pinv })
    }
}

/// Initial parameters for the candidate plane normal `normal` (camera frame, pointing
/// away from the camera), from the normalised rays `x` of the samples.
///
/// # Errors
/// [`LaserError::Degenerate`] if a ray is parallel to the candidate plane or a linear
/// step is rank-deficient.
pub(crate) fn plane_first(
    samples: &[Sample],
    rays: &[Vector3<f64>],
    design: &Design,
    prep: &Prep,
    normal: &Unit<Vector3<f64>>,
) -> Result<LaserParams> {
    let n = normal.into_inner();
    let mut x1 = Vec::with_capacity(rays.len());
    for x in rays {
        let nx = n.dot(x);
        if !(nx > 1e-6 * x.norm()) {
            return Err(LaserError::Degenerate {
                reason: "a camera ray does not meet the candidate plane".into(),
            });
        }
        x1.push(x / nx);
    }
    // Per orientation: the affine map w -> X1 and its null vector.
    let mut ue = Vector3::zeros();
    for (g, pinv) in design.orientations.iter().zip(&prep.pinv) {
        let k = g.samples.len();
        let mut b = DMatrix::zeros(k, 3);
        for (r, &i) in g.samples.iter().enumerate() {
            for c in 0..3 {
                b[(r, c)] = x1[i][c];
            }
        }
        let coef = pinv * b;
        // X1 = A w + b with A (3x3) = coef[0..3, :]^T.
        let am: Matrix3<f64> = coef.fixed_view::<3, 3>(0, 0).transpose();
        let s = am.svd(false, true);
        let Some(vt) = s.v_t else {
            return Err(LaserError::Degenerate {
                reason: "plane-first: SVD failed".into(),
            });
        };
        let mut kmin = 0;
        for i in 1..3 {
            if s.singular_values[i] < s.singular_values[kmin] {
                kmin = i;
            }
        }
        let v: Vector3<f64> = vt.row(kmin).transpose();
        let mut u = g.rotation.inverse() * v;
        if ue.norm() > 0.0 && u.dot(&ue) < 0.0 {
            u = -u;
        }
        ue += u;
    }
    if !(ue.norm() > 0.0) {
        return Err(LaserError::Degenerate {
            reason: "plane-first: no beam direction".into(),
        });
    }
    let mut ue = ue.normalize();
    let axis = OriginAxis::steepest(&ue);
    let [fi, fj] = axis.free();
    let v_m: Vec<Vector3<f64>> = design
        .orientations
        .iter()
        .map(|g| g.rotation * ue)
        .collect();
    let nu = Unit::new_normalize(n);
    let [e1, e2] = tangent_basis(&nu);
    // v x (b1 y1 + b2 y2 + c - R_m E o' - t) = 0; unknowns b1 (3), b2 (3), c (3), o' (2).
    let rows = 3 * samples.len();
    let mut a = DMatrix::zeros(rows, 11);
    let mut rhs = DVector::zeros(rows);
    let mut row = 0;
    for (m, g) in design.orientations.iter().enumerate() {
        let vx = skew(&v_m[m]);
        let rmo = vx * g.rotation.matrix();
        for &i in &g.samples {
            let y1 = e1.dot(&x1[i]);
            let y2 = e2.dot(&x1[i]);
            let t = samples[i].base_from_ee.translation.vector;
            let vt = vx * t;
            for k in 0..3 {
                for c in 0..3 {
                    a[(row + k, c)] = vx[(k, c)] * y1;
                    a[(row + k, 3 + c)] = vx[(k, c)] * y2;
                    a[(row + k, 6 + c)] = vx[(k, c)];
                }
                a[(row + k, 9)] = -rmo[(k, fi)];
                a[(row + k, 10)] = -rmo[(k, fj)];
                rhs[row + k] = vt[k];
            }
            row += 3;
        }
    }
    let sol = solve_lsq(a, rhs, "plane-first (rotation and beam)")?;
    let bm = DMatrix::from_row_slice(3, 2, &[sol[0], sol[3], sol[1], sol[4], sol[2], sol[5]]);
    let svd = spotcal_geometry::linalg::svd(&bm, true)?;
    let Some(u) = &svd.u else {
        return Err(LaserError::Degenerate {
            reason: "plane-first: SVD without U".into(),
        });
    };
    // The orthonormal 3x2 nearest to B (its polar factor).
    let q = u * &svd.v_t;
    let d = 0.5 * (svd.singular_values[0] + svd.singular_values[1]);
    let q0 = Vector3::new(q[(0, 0)], q[(1, 0)], q[(2, 0)]);
    let q1 = Vector3::new(q[(0, 1)], q[(1, 1)], q[(2, 1)]);
    let r = Matrix3::from_columns(&[q0, q1, q0.cross(&q1)])
        * Matrix3::from_columns(&[e1, e2, n]).transpose();
    let rot = nalgebra::Rotation3::from_matrix_unchecked(r);
    // Re-solve d, T and o' with R fixed: v x (d R X1 + T - R_m E o' - t) = 0.
    let mut a = DMatrix::zeros(rows, 6);
    let mut rhs = DVector::zeros(rows);
    let mut row = 0;
    for (m, g) in design.orientations.iter().enumerate() {
        let vx = skew(&v_m[m]);
        let rmo = vx * g.rotation.matrix();
        for &i in &g.samples {
            let rx = vx * (r * x1[i]);
            let vt = vx * samples[i].base_from_ee.translation.vector;
            for k in 0..3 {
                a[(row + k, 0)] = rx[k];
                for c in 0..3 {
                    a[(row + k, 1 + c)] = vx[(k, c)];
                }
                a[(row + k, 4)] = -rmo[(k, fi)];
                a[(row + k, 5)] = -rmo[(k, fj)];
                rhs[row + k] = vt[k];
            }
            row += 3;
        }
    }
    let sol = solve_lsq(a, rhs, "plane-first (distance and translation)")?;
    let d = if sol[0] > 0.0 { sol[0] } else { d };
    let t_cam = Vector3::new(sol[1], sol[2], sol[3]);
    let mut o = Point3::origin();
    o[fi] = sol[4];
    o[fj] = sol[5];
    // The beam points from its origin towards the spots.
    let mut ahead = 0.0;
    for (m, g) in design.orientations.iter().enumerate() {
        for &i in &g.samples {
            let spot = r * (x1[i] * d) + t_cam;
            let origin = g.rotation * o.coords + samples[i].base_from_ee.translation.vector;
            ahead += v_m[m].dot(&(spot - origin));
        }
    }
    if ahead < 0.0 {
        ue = -ue;
    }
    let beam = Beam::new(ue, o, axis)?;
    let plane = WorkPlane::new(n, d)?;
    let base_from_camera = Isometry3::from_parts(Translation3::from(t_cam), rot.into());
    Ok(LaserParams::new(base_from_camera, plane, beam))
}

/// Candidate plane normals (camera frame) in rings: the extra normals given and the
/// optical axis, then 8 normals each at 15, 30, 45 and 60 degrees of tilt.
pub(crate) fn candidate_normals(extra: &[Vector3<f64>]) -> Vec<Vec<Unit<Vector3<f64>>>> {
    let mut first: Vec<Unit<Vector3<f64>>> = extra
        .iter()
        .filter(|v| v.norm() > 0.0 && v.iter().all(|c| c.is_finite()))
        .map(|v| Unit::new_normalize(if v.z < 0.0 { -v } else { *v }))
        .collect();
    first.push(Unit::new_normalize(Vector3::z()));
    let mut out = vec![first];
    for tilt in [15.0f64, 30.0, 45.0, 60.0] {
        let t = tilt.to_radians();
        out.push(
            (0..8)
                .map(|k| {
                    let az = (k as f64) * std::f64::consts::FRAC_PI_4;
                    Unit::new_normalize(Vector3::new(
                        t.sin() * az.cos(),
                        t.sin() * az.sin(),
                        t.cos(),
                    ))
                })
                .collect(),
        );
    }
    out
}
