//! The paper's 8-step closed form (Hu & Chang 2012, eqs. 15-34; restated in
//! `shared/spec/methods.md`, section 4).
//!
//! Exact on noise-free data. With noise it is fragile (the per-orientation 3x4 DLT must
//! recover depth from a nearly affine view), so [`crate::calibrate`] uses it as one of
//! several starting points and reports it beside the refined estimate.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix3x4, Point3, Rotation3, SymmetricEigen,
    Translation3, Vector3, Vector4,
};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::rotation::{nearest_rotation, skew};

use crate::design::Design;
use crate::model::{Beam, LaserParams, OriginAxis, Sample, WorkPlane};
use crate::{LaserError, Result};

/// What the closed form found, step by step (for diagnosis).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ClosedForm {
    /// The 13 parameters.
    pub params: LaserParams,
    /// Per orientation: the beam direction in the camera frame (step 4-5).
    pub beam_camera: Vec<Vector3<f64>>,
    /// Per orientation: the DLT scale `lambda_m` of step 7.
    pub scales: Vec<f64>,
    /// RMS residual of the rotation fit of step 5 (relative to the vectors' RMS length).
    pub rotation_residual: f64,
}

/// Normalised ray `(x, y, 1)` of every sample (step 1).
pub(crate) fn rays(camera: &Camera, samples: &[Sample]) -> Result<Vec<Vector3<f64>>> {
    samples
        .iter()
        .map(|s| Ok(camera.unproject(&s.pixel)?))
        .collect()
}

/// The 8-step closed form on a validated design.
///
/// # Errors
/// [`LaserError::Degenerate`] when a step's linear system is rank-deficient (a DLT with
/// coplanar translations, beams that are all parallel, ...), and the geometry layer's
/// errors (undistortion failing to converge).
pub fn closed_form(camera: &Camera, samples: &[Sample], design: &Design) -> Result<ClosedForm> {
    let x = rays(camera, samples)?;
    // Step 2: per-orientation DLT x ~ H [w; 1].
    let mut hs = Vec::with_capacity(design.orientations.len());
    for (m, g) in design.orientations.iter().enumerate() {
        let t0 = samples[g.samples[0]].base_from_ee.translation.vector;
        let w: Vec<Vector3<f64>> = g
            .samples
            .iter()
            .map(|&i| samples[i].base_from_ee.translation.vector - t0)
            .collect();
        let xs: Vec<Vector3<f64>> = g.samples.iter().map(|&i| x[i]).collect();
        hs.push(dlt_3x4(&w, &xs).map_err(|e| match e {
            LaserError::Degenerate { reason } => LaserError::Degenerate {
                reason: format!("orientation {m}: {reason}"),
            },
            e => e,
        })?);
    }
    // Step 3: the plane normal is most orthogonal to every column of G_m R^T.
    let mut s = Matrix3::zeros();
    for h in &hs {
        let gh = h.fixed_view::<3, 3>(0, 0).into_owned();
        let f = gh.norm_squared();
        s += gh * gh.transpose() / f;
    }
    let eig = SymmetricEigen::new(s);
    let mut n = eig
        .eigenvectors
        .column(argmin(&eig.eigenvalues))
        .into_owned();
    let mean_ray = x.iter().fold(Vector3::zeros(), |a, b| a + b);
    if n.dot(&mean_ray) < 0.0 {
        n = -n;
    }
    // Step 4: per orientation, lambda and the beam direction up to the sign of p.
    let mut lambdas = Vec::new();
    let mut p_candidates = Vec::new();
    for h in &hs {
        let gh = h.fixed_view::<3, 3>(0, 0).into_owned();
        let e = SymmetricEigen::new(gh * gh.transpose());
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
        let (small, large) = (e.eigenvalues[idx[1]], e.eigenvalues[idx[2]]);
        if !(small > 0.0) {
            return Err(LaserError::Degenerate {
                reason: "a DLT map has rank below 2".into(),
            });
        }
        let sign = if h[(2, 3)] >= 0.0 { 1.0 } else { -1.0 };
        lambdas.push(sign * small.sqrt());
        let dir = e.eigenvectors.column(idx[2]).into_owned();
        let dir = dir - n * n.dot(&dir);
        let dn = dir.norm();
        let pn = (large / small - 1.0).max(0.0).sqrt();
        let p = if dn > 0.0 {
            dir * (pn / dn)
        } else {
            Vector3::zeros()
        };
        p_candidates.push(p);
    }
    // Step 5: rotation from the rows of Gh_m = lambda_m G_m R^T, with the sign of each
    // p_m chosen so that one rotation fits every orientation.
    let pairs_for = |m: usize, sign: f64| -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let u = n + p_candidates[m] * sign;
        let g = Matrix3::identity() - u * n.transpose() / u.dot(&n);
        let lg = g * lambdas[m];
        let gh = hs[m].fixed_view::<3, 3>(0, 0).into_owned();
        (0..3)
            .map(|i| (lg.row(i).transpose(), gh.row(i).transpose()))
            .collect()
    };
    let m_count = hs.len();
    // The rotation fit is additive over orientations: precompute each orientation's
    // cross-covariance and square sum for both signs, then score sign combinations by
    // `sum |b|^2 + |c|^2 - 2 trace(R^T H)` with one 3x3 SVD each.
    let parts: Vec<[(Matrix3<f64>, f64); 2]> = (0..m_count)
        .map(|m| {
            [1.0, -1.0].map(|sg| {
                let mut h = Matrix3::zeros();
                let mut ss = 0.0;
                for (c, b) in pairs_for(m, sg) {
                    h += b * c.transpose();
                    ss += b.norm_squared() + c.norm_squared();
                }
                (h, ss)
            })
        })
        .collect();
    let combo_residual = |signs: &[usize]| -> f64 {
        let mut h = Matrix3::zeros();
        let mut ss = 0.0;
        for (m, &k) in signs.iter().enumerate() {
            h += parts[m][k].0;
            ss += parts[m][k].1;
        }
        let r = nearest_rotation(&h).unwrap_or_else(Matrix3::identity);
        ((ss - 2.0 * (r.transpose() * h).trace()).max(0.0) / (0.5 * ss).max(f64::MIN_POSITIVE))
            .sqrt()
    };
    let signs: Vec<usize> = if m_count <= EXHAUSTIVE_SIGNS {
        // Every combination: a wrong sign admits no common rotation, but with small beam
        // tilts the two signs give similar single-orientation rotations, so greedy
        // choices can go wrong.
        let mut best = (f64::INFINITY, 0usize);
        for code in 0..(1usize << m_count) {
            let s: Vec<usize> = (0..m_count).map(|m| (code >> m) & 1).collect();
            let r = combo_residual(&s);
            if r < best.0 {
                best = (r, code);
            }
        }
        (0..m_count).map(|m| (best.1 >> m) & 1).collect()
    } else {
        let mut s = vec![0usize; m_count];
        let mut best = (f64::INFINITY, 0usize);
        for code in 0..(1usize << EXHAUSTIVE_SIGNS) {
            let t: Vec<usize> = (0..EXHAUSTIVE_SIGNS).map(|m| (code >> m) & 1).collect();
            let r = combo_residual(&t);
            if r < best.0 {
                best = (r, code);
            }
        }
        for (m, v) in s.iter_mut().enumerate().take(EXHAUSTIVE_SIGNS) {
            *v = (best.1 >> m) & 1;
        }
        for m in EXHAUSTIVE_SIGNS..m_count {
            s[m] = 0;
            let r0 = combo_residual(&s[..=m]);
            s[m] = 1;
            let r1 = combo_residual(&s[..=m]);
            s[m] = if r0 <= r1 { 0 } else { 1 };
        }
        let mut res = combo_residual(&s);
        loop {
            let mut improved = false;
            for m in 0..m_count {
                s[m] ^= 1;
                let r = combo_residual(&s);
                if r < res {
                    res = r;
                    improved = true;
                } else {
                    s[m] ^= 1;
                }
            }
            if !improved {
                break;
            }
        }
        s
    };
    let sign_of = |k: usize| if k == 0 { 1.0 } else { -1.0 };
    let pairs: Vec<_> = (0..m_count)
        .flat_map(|m| pairs_for(m, sign_of(signs[m])))
        .collect();
    let (r, rot_res) = rotation_from_vectors(&pairs)?;
    let signs: Vec<f64> = signs.iter().map(|&k| sign_of(k)).collect();
    let u_cam: Vec<Vector3<f64>> = (0..m_count)
        .map(|m| (n + p_candidates[m] * signs[m]).normalize())
        .collect();
    // Step 6: u_E from u_m = R^T R_m u_E.
    let mut ue = Vector3::zeros();
    for (m, g) in design.orientations.iter().enumerate() {
        ue += g.rotation.inverse() * (r * u_cam[m]);
    }
    if !(ue.norm() > 0.0) {
        return Err(LaserError::Degenerate {
            reason: "the beam directions of the orientations cancel".into(),
        });
    }
    let ue = ue.normalize();
    let axis = OriginAxis::steepest(&ue);
    let [fi, fj] = axis.free();
    // Step 7: u_m x (R^T (R_m o_E + t - T) - mu_m H_m [w; 1]) = 0, linear in
    // (o_free, T, mu_1..mu_M).
    let nrows = 3 * samples.len();
    let ncols = 5 + m_count;
    let mut a = DMatrix::zeros(nrows, ncols);
    let mut b = DVector::zeros(nrows);
    let rt = r.inverse();
    let mut row = 0;
    let mut hw_all = vec![Vector3::zeros(); samples.len()];
    for (m, g) in design.orientations.iter().enumerate() {
        let ux = skew(&u_cam[m]);
        let rm = g.rotation;
        let t0 = samples[g.samples[0]].base_from_ee.translation.vector;
        let c_o = ux * (rt * rm).matrix();
        let c_t = -(ux * rt.matrix());
        for &i in &g.samples {
            let t = samples[i].base_from_ee.translation.vector;
            let w = t - t0;
            let hw = hs[m] * Vector4::new(w.x, w.y, w.z, 1.0);
            hw_all[i] = hw;
            let c_mu = -(ux * hw);
            let rhs = -(ux * (rt * t));
            for k in 0..3 {
                a[(row + k, 0)] = c_o[(k, fi)];
                a[(row + k, 1)] = c_o[(k, fj)];
                for c in 0..3 {
                    a[(row + k, 2 + c)] = c_t[(k, c)];
                }
                a[(row + k, 5 + m)] = c_mu[k];
                b[row + k] = rhs[k];
            }
            row += 3;
        }
    }
    let sol = solve_lsq(a, b, "step 7 (translations and scales)")?;
    let mut o = Point3::origin();
    o[fi] = sol[0];
    o[fj] = sol[1];
    let t_cam = Vector3::new(sol[2], sol[3], sol[4]);
    let mus: Vec<f64> = (0..m_count).map(|m| sol[5 + m]).collect();
    // Step 8: the plane's distance from the spots.
    let mut dsum = 0.0;
    for (m, g) in design.orientations.iter().enumerate() {
        for &i in &g.samples {
            dsum += n.dot(&(hw_all[i] * mus[m]));
        }
    }
    let d = dsum / samples.len() as f64;
    let plane = WorkPlane::new(n, d)?;
    let beam = Beam::new(ue, o, axis)?;
    let base_from_camera = Isometry3::from_parts(Translation3::from(t_cam), r.into());
    Ok(ClosedForm {
        params: LaserParams::new(base_from_camera, plane, beam),
        beam_camera: u_cam,
        scales: mus.iter().map(|m| 1.0 / m).collect(),
        rotation_residual: rot_res,
    })
}

/// Up to this many orientations, step 5 tries every sign combination (2^M rotation fits
/// of one 3x3 SVD each); beyond, the first ones are solved exhaustively and each further
/// orientation takes the sign that fits best, then single flips are tried until none helps.
const EXHAUSTIVE_SIGNS: usize = 6;

fn argmin(v: &Vector3<f64>) -> usize {
    let mut k = 0;
    for i in 1..3 {
        if v[i] < v[k] {
            k = i;
        }
    }
    k
}

/// Least squares `min |A x - b|` by the column-scaled normal equations with a rank check
/// and one step of iterative refinement (which restores the accuracy the squared
/// condition number costs; for these well-scaled systems it matches an SVD to ~1e-14).
///
/// The normal matrix (unit diagonal after scaling, so its largest eigenvalue is between 1
/// and n) is factored by Cholesky; its smallest eigenvalue is estimated by four steps of
/// inverse iteration, which converge fastest exactly when it is tiny, the case the check
/// exists for. (A full eigen-decomposition cost 8x more, a fifth of plane-first.)
pub(crate) fn solve_lsq(a: DMatrix<f64>, b: DVector<f64>, what: &str) -> Result<DVector<f64>> {
    let mut a = a;
    let n = a.ncols();
    let mut scale = DVector::zeros(n);
    for (j, mut col) in a.column_iter_mut().enumerate() {
        let norm = col.norm();
        if !(norm > 0.0) || !norm.is_finite() {
            return Err(LaserError::Degenerate {
                reason: format!("{what}: unknown {j} has no equation"),
            });
        }
        col /= norm;
        scale[j] = norm;
    }
    let rank_deficient = || LaserError::Degenerate {
        reason: format!("{what}: the linear system is rank-deficient"),
    };
    // gemm through the explicit transpose: faster than `tr_mul` for tall systems.
    let at = a.transpose();
    let ata = &at * &a;
    let chol = ata.cholesky().ok_or_else(rank_deficient)?;
    let mut v = DVector::from_element(n, 1.0 / (n as f64).sqrt());
    let mut emin = f64::INFINITY;
    for _ in 0..4 {
        let w = chol.solve(&v);
        let wn = w.norm();
        if !(wn.is_finite() && wn > 0.0) {
            return Err(rank_deficient());
        }
        emin = emin.min(1.0 / wn);
        v = w / wn;
    }
    // Relative eigenvalue 1e-20 is a singular value ratio of 1e-10 (largest eigenvalue
    // bounded by the trace, n).
    if !(emin > 1e-20 * n as f64) {
        return Err(rank_deficient());
    }
    let mut x = chol.solve(&(&at * &b));
    let r = &b - &a * &x;
    x += chol.solve(&(&at * &r));
    Ok(x.component_div(&scale))
}

/// The rotation `R` minimising `sum |b - R c|^2` over pairs `(c, b)` (Kabsch without
/// translation) and its RMS residual relative to the RMS vector length.
pub(crate) fn rotation_from_vectors(
    pairs: &[(Vector3<f64>, Vector3<f64>)],
) -> Result<(Rotation3<f64>, f64)> {
    let mut h = Matrix3::zeros();
    let mut ss = 0.0;
    for (c, b) in pairs {
        h += b * c.transpose();
        ss += b.norm_squared() + c.norm_squared();
    }
    // The vectors must span at least a plane: the two largest singular values of H,
    // from the eigenvalues of H^T H (a 3x3 symmetric problem, cheaper than a second SVD).
    let mut ev: Vec<f64> = SymmetricEigen::new(h.transpose() * h)
        .eigenvalues
        .iter()
        .map(|e| e.max(0.0).sqrt())
        .collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    let sv = ev;
    if !(sv[1] > 1e-12 * sv[0].max(f64::MIN_POSITIVE)) {
        return Err(LaserError::Degenerate {
            reason: "rotation fit: the vectors are collinear".into(),
        });
    }
    let r = nearest_rotation(&h).ok_or_else(|| LaserError::Degenerate {
        reason: "rotation fit: SVD failed".into(),
    })?;
    let mut res = 0.0;
    for (c, b) in pairs {
        res += (b - r * c).norm_squared();
    }
    let rel = (res / (0.5 * ss).max(f64::MIN_POSITIVE)).sqrt();
    Ok((Rotation3::from_matrix_unchecked(r), rel))
}

/// Normalised DLT of `x ~ H [w; 1]`, H 3x4 (Hu & Chang eq. 16), with Hartley
/// normalisation of both sides.
pub(crate) fn dlt_3x4(w: &[Vector3<f64>], x: &[Vector3<f64>]) -> Result<Matrix3x4<f64>> {
    let n = w.len();
    if n < 6 {
        return Err(LaserError::NotEnoughPoints { needed: 6, got: n });
    }
    let nf = n as f64;
    let wm = w.iter().fold(Vector3::zeros(), |a, b| a + b) / nf;
    let ws = (w.iter().map(|v| (v - wm).norm_squared()).sum::<f64>() / nf).sqrt() / 3f64.sqrt();
    let xm = x.iter().fold(Vector3::zeros(), |a, b| a + b) / nf;
    let xs = (x
        .iter()
        .map(|v| ((v - xm).xy()).norm_squared())
        .sum::<f64>()
        / nf)
        .sqrt()
        / 2f64.sqrt();
    if !(ws > 0.0) || !(xs > 0.0) {
        return Err(LaserError::Degenerate {
            reason: "the translations or the spots do not move".into(),
        });
    }
    let mut a = DMatrix::zeros(2 * n, 12);
    for k in 0..n {
        let wh = (w[k] - wm) / ws;
        let wv = [wh.x, wh.y, wh.z, 1.0];
        let xh = (x[k].x - xm.x) / xs;
        let yh = (x[k].y - xm.y) / xs;
        for c in 0..4 {
            // Row 1: [0, -w, y w]; row 2: [w, 0, -x w] on h = rows of H.
            a[(2 * k, 4 + c)] = -wv[c];
            a[(2 * k, 8 + c)] = yh * wv[c];
            a[(2 * k + 1, c)] = wv[c];
            a[(2 * k + 1, 8 + c)] = -xh * wv[c];
        }
    }
    let svd = spotcal_geometry::linalg::svd(&a, false)?;
    // Non-increasing; V^T is 12 x 12 also for fewer than six samples (then rank-deficient).
    let sv = &svd.singular_values;
    let second_smallest = if sv.len() >= 12 { sv[10] } else { 0.0 };
    // The null vector is unique when the second-smallest singular value is clear of 0.
    if !(second_smallest > 1e-9 * sv[0]) {
        return Err(LaserError::Degenerate {
            reason: "the 3x4 DLT is rank-deficient (translations coplanar or the spot moving \
                     along a line)"
                .into(),
        });
    }
    let h = svd.null_vector();
    let hn = Matrix3x4::from_row_slice(h.as_slice());
    // Denormalise: H = Tx^-1 Hn Tw.
    let tx_inv = Matrix3::new(xs, 0.0, xm.x, 0.0, xs, xm.y, 0.0, 0.0, 1.0);
    let mut tw = nalgebra::Matrix4::identity() / ws;
    tw[(3, 3)] = 1.0;
    for i in 0..3 {
        tw[(i, 3)] = -wm[i] / ws;
    }
    Ok(tx_inv * hn * tw)
}
