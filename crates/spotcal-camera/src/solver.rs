//! Levenberg-Marquardt for the bundle, with the Schur complement over the poses: the
//! normal equations are an intrinsics block `U`, one 6 x 6 block `V_j` per view and the
//! couplings `W_j`, so each step eliminates the poses (`S = U - sum W_j V_j^-1 W_j^T`)
//! and solves a system of the intrinsics' size (Triggs et al., "Bundle adjustment: a
//! modern synthesis", 2000, section 6.1). The damping, its update and the gain ratio are
//! those of `spotcal_geometry::lsq` (Marquardt's scaling, Nielsen's update); robust
//! losses by iteratively reweighted least squares on each centre's residual pair.
//! OpenCV's `calibrateCamera` eliminates nothing (it solves the dense system).

use nalgebra::{DMatrix, DVector, Matrix6, SMatrix, Vector6};
use spotcal_geometry::lsq::Loss;

use crate::bundle::{Bundle, MAX_INTRINSICS, PointBlock};
use crate::{CameraError, Result};

/// When to stop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Options {
    pub(crate) loss: Loss,
    /// Converged when the step moves the solution by less than this many of its
    /// standard deviations (`dx^T H dx <= tolerance^2 s^2`, `H` the normal matrix and
    /// `s^2` the residuals' variance factor): a smaller step changes nothing the
    /// covariance can resolve.
    pub(crate) tolerance: f64,
    pub(crate) max_iterations: usize,
}

impl Options {
    pub(crate) fn new(loss: Loss) -> Self {
        Self {
            loss,
            tolerance: 1e-4,
            max_iterations: 100,
        }
    }
}

/// The normal equations `J^T W J` and the gradient `J^T W r`, by blocks.
#[derive(Clone)]
struct Normal {
    u: DMatrix<f64>,
    gu: DVector<f64>,
    v: Vec<Matrix6<f64>>,
    w: Vec<DMatrix<f64>>,
    gv: Vec<Vector6<f64>>,
}

impl Normal {
    fn zeros(ni: usize, views: usize) -> Self {
        Self {
            u: DMatrix::zeros(ni, ni),
            gu: DVector::zeros(ni),
            v: vec![Matrix6::zeros(); views],
            w: vec![DMatrix::zeros(ni, 6); views],
            gv: vec![Vector6::zeros(); views],
        }
    }

    fn add(&mut self, view: usize, b: &PointBlock, weight: f64) {
        let ni = self.u.nrows();
        let a: SMatrix<f64, 2, MAX_INTRINSICS> = b.by_intrinsics;
        let p = &b.by_pose;
        let r = &b.residual;
        for i in 0..ni {
            let ai = a.column(i) * weight;
            for k in i..ni {
                self.u[(i, k)] += ai.dot(&a.column(k));
            }
            self.gu[i] += ai.dot(r);
            for k in 0..6 {
                self.w[view][(i, k)] += ai.dot(&p.column(k));
            }
        }
        self.v[view] += p.transpose() * p * weight;
        self.gv[view] += p.transpose() * r * weight;
    }

    fn finish(&mut self) {
        let ni = self.u.nrows();
        for i in 0..ni {
            for k in 0..i {
                self.u[(i, k)] = self.u[(k, i)];
            }
        }
    }

    /// `dx^T H dx` for a step split into its intrinsics and pose parts.
    fn quadratic(&self, di: &DVector<f64>, dp: &[Vector6<f64>]) -> f64 {
        let mut q = di.dot(&(&self.u * di));
        for (j, d) in dp.iter().enumerate() {
            q += 2.0 * di.dot(&(&self.w[j] * d)) + d.dot(&(self.v[j] * d));
        }
        q
    }

    /// The step of the damped system `(H + mu diag(H)) dx = -g`, or `None` when it is
    /// not positive definite.
    fn step(&self, mu: f64, floor: f64) -> Option<(DVector<f64>, Vec<Vector6<f64>>)> {
        let ni = self.u.nrows();
        let mut s = self.u.clone();
        for i in 0..ni {
            s[(i, i)] += mu * s[(i, i)].max(floor);
        }
        let mut rhs = -&self.gu;
        let mut vinv = Vec::with_capacity(self.v.len());
        for (j, v) in self.v.iter().enumerate() {
            let mut vd = *v;
            for i in 0..6 {
                vd[(i, i)] += mu * v[(i, i)].max(floor);
            }
            let inv = vd.cholesky()?.inverse();
            let wv = &self.w[j] * inv;
            s -= &wv * self.w[j].transpose();
            rhs += &wv * self.gv[j];
            vinv.push(inv);
        }
        let di = s.cholesky()?.solve(&rhs);
        let dp = vinv
            .iter()
            .enumerate()
            .map(|(j, inv)| inv * (-self.gv[j] - self.w[j].transpose() * &di))
            .collect();
        Some((di, dp))
    }
}

/// Why the solver stopped (converged in every case it returns `Ok` for).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Termination {
    /// The step was below the tolerance in standard deviations.
    Step,
    /// No step lowers the cost (at the minimum to precision).
    Stalled,
    /// The residuals are zero.
    ZeroResidual,
}

/// The solver's report: the solution, the residuals there (in units of each centre's
/// noise, before robust weights), the robust weights per centre, and the normal
/// equations at the solution for the covariance.
pub(crate) struct Report {
    pub(crate) params: DVector<f64>,
    pub(crate) residuals: DVector<f64>,
    pub(crate) iterations: usize,
    #[cfg_attr(
        not(test),
        expect(dead_code, reason = "the tests check why it stopped")
    )]
    pub(crate) termination: Termination,
    normal: Normal,
    /// `sum w r^2 / (m - n)`.
    variance_factor: f64,
}

fn cost(loss: &Loss, r: &[f64], w: &mut [f64]) -> f64 {
    let mut c = 0.0;
    for (k, pair) in r.chunks(2).enumerate() {
        let s = pair[0] * pair[0] + pair[1] * pair[1];
        c += loss.rho(s);
        w[k] = loss.weight(s);
    }
    0.5 * c
}

fn normal_equations(bundle: &Bundle, x: &DVector<f64>, weights: &[f64]) -> Result<Normal> {
    let mut n = Normal::zeros(bundle.intrinsic_count(), bundle.views.len());
    let mut at = 0;
    bundle.linearise(x, |v, _, b| {
        n.add(v, b, weights[at]);
        at += 1;
    })?;
    n.finish();
    Ok(n)
}

/// Minimise the bundle's cost from `x0`. Errors: the bundle's (a circle behind the
/// camera at the start), or [`CameraError::Degenerate`] when the iterations run out or
/// the normal equations stay singular.
pub(crate) fn solve(bundle: &Bundle, x0: DVector<f64>, options: &Options) -> Result<Report> {
    let (m, n) = (bundle.residual_count(), bundle.parameter_count());
    if m <= n {
        return Err(CameraError::Degenerate {
            reason: format!("{} centres for {n} parameters", m / 2),
        });
    }
    let ni = bundle.intrinsic_count();
    let dof = (m - n) as f64;
    let mut x = x0;
    let mut r = vec![0.0; m];
    bundle.residuals(&x, &mut r)?;
    if r.iter().any(|v| !v.is_finite()) {
        return Err(CameraError::Degenerate {
            reason: "non-finite residuals at the start".into(),
        });
    }
    let mut w = vec![1.0; m / 2];
    let mut current = cost(&options.loss, &r, &mut w);
    let (mut r_new, mut w_new) = (vec![0.0; m], vec![1.0; m / 2]);
    let mut mu = 1e-4;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut normal = normal_equations(bundle, &x, &w)?;
    let termination = loop {
        iterations += 1;
        if current == 0.0 {
            break Termination::ZeroResidual;
        }
        if iterations > options.max_iterations {
            return Err(CameraError::Degenerate {
                reason: format!(
                    "the bundle adjustment did not converge in {} iterations",
                    options.max_iterations
                ),
            });
        }
        let floor = {
            let mut d: f64 = 0.0;
            for i in 0..ni {
                d = d.max(normal.u[(i, i)]);
            }
            for v in &normal.v {
                for i in 0..6 {
                    d = d.max(v[(i, i)]);
                }
            }
            1e-12 * d.max(f64::MIN_POSITIVE)
        };
        // Inner loop: more damping until a step lowers the cost.
        let accepted = loop {
            let Some((di, dp)) = normal.step(mu, floor) else {
                mu *= nu;
                nu *= 2.0;
                if !mu.is_finite() || mu > 1e30 {
                    break None;
                }
                continue;
            };
            let mut x_new = x.clone();
            for i in 0..ni {
                x_new[i] += di[i];
            }
            for (j, d) in dp.iter().enumerate() {
                for k in 0..6 {
                    x_new[ni + 6 * j + k] += d[k];
                }
            }
            let s2 = 2.0 * current / dof;
            let small = normal.quadratic(&di, &dp) <= options.tolerance.powi(2) * s2;
            let ok =
                bundle.residuals(&x_new, &mut r_new).is_ok() && r_new.iter().all(|v| v.is_finite());
            let cost_new = if ok {
                cost(&options.loss, &r_new, &mut w_new)
            } else {
                f64::INFINITY
            };
            if cost_new < current {
                // Gain ratio: actual over predicted reduction (the damped model's).
                let mut predicted = 0.0;
                for i in 0..ni {
                    predicted += di[i] * (mu * normal.u[(i, i)].max(floor) * di[i] - normal.gu[i]);
                }
                for (j, d) in dp.iter().enumerate() {
                    for k in 0..6 {
                        predicted +=
                            d[k] * (mu * normal.v[j][(k, k)].max(floor) * d[k] - normal.gv[j][k]);
                    }
                }
                let rho = (current - cost_new) / (0.5 * predicted).max(f64::MIN_POSITIVE);
                mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                x = x_new;
                std::mem::swap(&mut r, &mut r_new);
                std::mem::swap(&mut w, &mut w_new);
                current = cost_new;
                break Some(small);
            }
            if small {
                // No decrease from a step below the tolerance: at the minimum.
                break Some(true);
            }
            mu *= nu;
            nu *= 2.0;
            if !mu.is_finite() || mu > 1e30 {
                break None;
            }
        };
        match accepted {
            None => break Termination::Stalled,
            Some(true) => {
                normal = normal_equations(bundle, &x, &w)?;
                break Termination::Step;
            }
            Some(false) => normal = normal_equations(bundle, &x, &w)?,
        }
    };
    let weighted: f64 = r
        .chunks(2)
        .zip(&w)
        .map(|(p, wk)| wk * (p[0] * p[0] + p[1] * p[1]))
        .sum();
    Ok(Report {
        params: x,
        residuals: DVector::from_vec(r),
        iterations,
        termination,
        normal,
        variance_factor: weighted / dof,
    })
}

/// [`spotcal_geometry::lsq::inverse_spd`], its refusal saying which block (`what`).
fn inverse_spd(m: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>> {
    spotcal_geometry::lsq::inverse_spd(m).map_err(|e| CameraError::Degenerate {
        reason: format!("{what}: {e}"),
    })
}

/// The covariance at the solution, `s^2 H^-1`, by blocks.
pub(crate) struct Covariance {
    /// The intrinsics' (ni x ni).
    pub(crate) intrinsics: DMatrix<f64>,
    /// Each view's pose's (6 x 6), the intrinsics' uncertainty included.
    pub(crate) poses: Vec<Matrix6<f64>>,
    /// Each view's cross-covariance of the intrinsics with its pose (ni x 6),
    /// `-S^-1 W V^-1`. With these and the intrinsics' block the joint covariance is
    /// whole: two poses covary only through the intrinsics,
    /// `cov(p_i, p_j) = X_i^T C^-1 X_j` (`X` these blocks, `C` the intrinsics' block).
    pub(crate) cross: Vec<DMatrix<f64>>,
}

impl Report {
    /// `sum w r^2 / (m - n)`.
    #[cfg_attr(not(test), expect(dead_code, reason = "the tests compare covariances"))]
    pub(crate) fn variance_factor(&self) -> f64 {
        self.variance_factor
    }

    /// `s^2 H^-1` by the Schur complement: the intrinsics' block is `S^-1`, a pose's
    /// `V^-1 + V^-1 W^T S^-1 W V^-1`.
    pub(crate) fn covariance(&self) -> Result<Covariance> {
        let nm = &self.normal;
        let mut s = nm.u.clone();
        let mut vinv = Vec::with_capacity(nm.v.len());
        for (j, v) in nm.v.iter().enumerate() {
            let inv = inverse_spd(&DMatrix::from_fn(6, 6, |r, c| v[(r, c)]), "a view's pose")?;
            let inv = Matrix6::from_fn(|r, c| inv[(r, c)]);
            s -= &nm.w[j] * inv * nm.w[j].transpose();
            vinv.push(inv);
        }
        let s = 0.5 * (&s + s.transpose());
        let sinv = inverse_spd(&s, "the intrinsics")?;
        let k = self.variance_factor;
        let mut poses = Vec::with_capacity(vinv.len());
        let mut cross = Vec::with_capacity(vinv.len());
        for (j, inv) in vinv.iter().enumerate() {
            let wv = &nm.w[j] * inv;
            let extra = wv.transpose() * &sinv * &wv;
            poses.push((inv + Matrix6::from_fn(|r, c| extra[(r, c)])) * k);
            let x = -(&sinv * &wv) * k;
            cross.push(DMatrix::from_fn(x.nrows(), 6, |r, c| x[(r, c)]));
        }
        Ok(Covariance {
            intrinsics: sinv * k,
            poses,
            cross,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::bundle::ViewData;
    use crate::model::{DistortionModel, Fitted, PlaneMap, camera_of, distorted_centre};

    const K1K2: Fitted = Fitted {
        model: DistortionModel::K1K2,
        skew: false,
    };

    /// Three views of a 6 x 5 grid through a distorted camera, their centres the
    /// model's plus a fixed pseudo-random pattern of 0.01-px errors.
    fn scene() -> (Vec<Point2<f64>>, Vec<ViewData>, DVector<f64>) {
        let points: Vec<Point2<f64>> = (0..5)
            .flat_map(|r| (0..6).map(move |c| Point2::new(30.0 * c as f64, 30.0 * r as f64)))
            .collect();
        let poses: Vec<Isometry3<f64>> = [(0.5, 0.2), (-0.3, 0.6), (0.1, -0.5)]
            .iter()
            .map(|&(a, b)| {
                Isometry3::from_parts(
                    Translation3::new(-75.0, -60.0, 450.0),
                    UnitQuaternion::from_scaled_axis(Vector3::new(a, b, 0.1)),
                )
            })
            .collect();
        let truth = [1000.0, 990.0, 640.0, 480.0, -0.25, 0.1];
        let cam = camera_of(&truth, K1K2).unwrap();
        let mut e = 0.3f64;
        let views: Vec<ViewData> = poses
            .iter()
            .map(|pose| {
                let map = PlaneMap::new(pose);
                let pixels = points
                    .iter()
                    .map(|p| {
                        let c = map.circle(p, 9.0).unwrap();
                        let q = cam
                            .intrinsics
                            .pixel_from_normalized(&distorted_centre(&cam.distortion, &c));
                        e = (e * 7.3 + 0.1).fract();
                        let f = (e * 3.1 + 0.2).fract();
                        Point2::new(q.x + 0.02 * (e - 0.5), q.y + 0.02 * (f - 0.5))
                    })
                    .collect();
                ViewData {
                    indices: (0..points.len()).collect(),
                    pixels,
                    sigmas: vec![0.01; points.len()],
                }
            })
            .collect();
        let bundle = Bundle::new(&views, &points, 9.0, K1K2);
        let x = bundle.pack(&truth, &poses);
        (points, views, x)
    }

    /// From a start 2 % off in the focal lengths and 5 px off in the principal point, the
    /// solver reaches the solution of a start at the truth; the Schur covariance is the
    /// dense `s^2 (J^T J)^-1`'s blocks.
    #[test]
    fn converges_and_its_covariance_is_the_dense_one() {
        let (points, views, truth) = scene();
        let bundle = Bundle::new(&views, &points, 9.0, K1K2);
        let options = Options::new(Loss::Squared);
        let a = solve(&bundle, truth.clone(), &options).unwrap();
        let mut start = truth.clone();
        start[0] *= 1.02;
        start[1] *= 0.98;
        start[2] += 5.0;
        start[3] -= 5.0;
        start[4] = 0.0;
        start[5] = 0.0;
        let b = solve(&bundle, start, &options).unwrap();
        assert_eq!(b.termination, Termination::Step);
        assert!(b.iterations < 30, "{} iterations", b.iterations);
        let cov = b.covariance().unwrap();
        for i in 0..bundle.parameter_count() {
            let tol = 1e-3 * cov_diag(&cov, i, bundle.intrinsic_count()).sqrt();
            assert!(
                (a.params[i] - b.params[i]).abs() <= tol,
                "parameter {i}: {} vs {}",
                a.params[i],
                b.params[i]
            );
        }
        let j = bundle.dense_jacobian(&b.params).unwrap();
        let dense = (j.transpose() * &j).try_inverse().unwrap() * b.variance_factor();
        let ni = bundle.intrinsic_count();
        for r in 0..ni {
            for c in 0..ni {
                let scale = (dense[(r, r)] * dense[(c, c)]).sqrt();
                assert!((cov.intrinsics[(r, c)] - dense[(r, c)]).abs() <= 1e-6 * scale);
            }
        }
        for (v, x) in cov.cross.iter().enumerate() {
            for r in 0..ni {
                for c in 0..6 {
                    let gc = ni + 6 * v + c;
                    let scale = (dense[(r, r)] * dense[(gc, gc)]).sqrt();
                    assert!((x[(r, c)] - dense[(r, gc)]).abs() <= 1e-6 * scale);
                }
            }
        }
        // Two poses through the intrinsics: X_i^T C^-1 X_j.
        let cinv = cov.intrinsics.clone().try_inverse().unwrap();
        let between = cov.cross[0].transpose() * &cinv * &cov.cross[2];
        for r in 0..6 {
            for c in 0..6 {
                let (gr, gc) = (ni + r, ni + 12 + c);
                let scale = (dense[(gr, gr)] * dense[(gc, gc)]).sqrt();
                assert!((between[(r, c)] - dense[(gr, gc)]).abs() <= 1e-6 * scale);
            }
        }
        for (v, p) in cov.poses.iter().enumerate() {
            for r in 0..6 {
                for c in 0..6 {
                    let (gr, gc) = (ni + 6 * v + r, ni + 6 * v + c);
                    let scale = (dense[(gr, gr)] * dense[(gc, gc)]).sqrt();
                    assert!((p[(r, c)] - dense[(gr, gc)]).abs() <= 1e-6 * scale);
                }
            }
        }
    }

    fn cov_diag(cov: &Covariance, i: usize, ni: usize) -> f64 {
        if i < ni {
            cov.intrinsics[(i, i)]
        } else {
            let (v, k) = ((i - ni) / 6, (i - ni) % 6);
            cov.poses[v][(k, k)]
        }
    }
}
