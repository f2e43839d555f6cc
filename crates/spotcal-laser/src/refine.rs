//! Levenberg-Marquardt over all 13 parameters (Hu & Chang 2012, eq. 35): minimise the
//! pixel reprojection error of the spots, `sum |m - pi(S; R_m, t)|^2`, with our
//! [`spotcal_geometry::lsq`] solver and the exact Jacobian of [`crate::model`].

use nalgebra::{DMatrix, DVector, Vector2};
use spotcal_geometry::camera::Camera;
use spotcal_geometry::lsq::{LevenbergMarquardt, Loss, Problem, Termination};

use crate::model::{LaserParams, Local, PARAMETER_COUNT, Sample};
use crate::{LaserError, Result};

/// The least-squares problem on a subset of the samples, in local coordinates around a
/// reference point.
pub(crate) struct LaserProblem<'a> {
    pub camera: &'a Camera,
    pub samples: &'a [Sample],
    pub used: &'a [usize],
    pub reference: LaserParams,
}

fn delta_of(x: &DVector<f64>) -> [f64; PARAMETER_COUNT] {
    let mut d = [0.0; PARAMETER_COUNT];
    for (i, v) in d.iter_mut().enumerate() {
        *v = x[i];
    }
    d
}

impl Problem for LaserProblem<'_> {
    type Error = LaserError;
    fn residual_count(&self) -> usize {
        2 * self.used.len()
    }
    fn parameter_count(&self) -> usize {
        PARAMETER_COUNT
    }
    fn block_size(&self) -> usize {
        2
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let local = Local::new(&self.reference, &delta_of(x))?;
        for (k, &i) in self.used.iter().enumerate() {
            let s = &self.samples[i];
            let p = local.pixel(self.camera, &s.base_from_ee)?;
            out[2 * k] = p.x - s.pixel.x;
            out[2 * k + 1] = p.y - s.pixel.y;
        }
        Ok(())
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        let local = Local::new(&self.reference, &delta_of(x))?;
        for (k, &i) in self.used.iter().enumerate() {
            let s = &self.samples[i];
            let p = local.predict(self.camera, &s.base_from_ee)?;
            for c in 0..PARAMETER_COUNT {
                out[(2 * k, c)] = p.jacobian[(0, c)];
                out[(2 * k + 1, c)] = p.jacobian[(1, c)];
            }
        }
        Ok(())
    }
}

/// One refinement's outcome.
#[derive(Debug, Clone)]
pub(crate) struct Refined {
    pub params: LaserParams,
    pub cost: f64,
    pub iterations: usize,
    pub termination: Termination,
}

/// Refine `start` on the samples `used` with `loss`.
pub(crate) fn refine_subset(
    camera: &Camera,
    samples: &[Sample],
    used: &[usize],
    start: &LaserParams,
    loss: Loss,
    max_iterations: usize,
) -> Result<Refined> {
    let problem = LaserProblem {
        camera,
        samples,
        used,
        reference: *start,
    };
    let lm = LevenbergMarquardt::default()
        .loss(loss)
        .max_iterations(max_iterations)
        // A relative cost change of 1e-10 leaves a parameter error of ~1e-4 standard
        // deviations; tighter tolerances only add iterations.
        .step_tolerance(1e-12)
        .cost_tolerance(1e-10);
    let report = lm.solve(&problem, DVector::zeros(PARAMETER_COUNT))?;
    let params = start.retract(&delta_of(&report.params))?;
    Ok(Refined {
        params,
        cost: report.cost,
        iterations: report.iterations,
        termination: report.termination,
    })
}

/// Residuals `measured - predicted` of every sample (None where the model has no spot).
pub(crate) fn residuals(
    camera: &Camera,
    samples: &[Sample],
    params: &LaserParams,
) -> Vec<Option<Vector2<f64>>> {
    let Ok(local) = Local::new(params, &[0.0; PARAMETER_COUNT]) else {
        return vec![None; samples.len()];
    };
    samples
        .iter()
        .map(|s| {
            local
                .pixel(camera, &s.base_from_ee)
                .ok()
                .map(|p| s.pixel - p)
        })
        .collect()
}

/// `J^T J` (13 x 13) at `params` over the samples `used`.
pub(crate) fn normal_matrix(
    camera: &Camera,
    samples: &[Sample],
    used: &[usize],
    params: &LaserParams,
) -> Result<DMatrix<f64>> {
    let mut jtj = DMatrix::zeros(PARAMETER_COUNT, PARAMETER_COUNT);
    let local = Local::new(params, &[0.0; PARAMETER_COUNT])?;
    for &i in used {
        let p = local.predict(camera, &samples[i].base_from_ee)?;
        let j = p.jacobian;
        let jt = j.transpose() * j;
        jtj += DMatrix::from_iterator(PARAMETER_COUNT, PARAMETER_COUNT, jt.iter().copied());
    }
    Ok(jtj)
}
