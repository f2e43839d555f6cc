//! Contour refinement of `ff_from_image` (Neumayr et al. 2011, eqs. 17-21).
//!
//! # Method
//!
//! Each LED `j` is a circle on the metric plane (the robot's fixed frame FF, mm) with a
//! machined centre `X_j` and a common radius `r`. The blob detector delivers, per LED,
//! sub-pixel contour points `p_jk` (pixels) at the blob's half level. A homography maps
//! a circle to a conic and back, so a correct `H = ff_from_image` must put every mapped
//! contour point on its circle. The refinement therefore minimises the *geometric*
//! distances on the plane
//!
//! ```text
//! e_jk = | H(p_jk + d u_jk) - X_j | - r
//! ```
//!
//! (H applied with dehomogenisation; `u_jk` the unit direction from the contour's mean to
//! the point, i.e. the outward normal of a near-circular blob) over the eight free entries
//! of H and one nuisance parameter `d`, by Levenberg-Marquardt ([`spotcal_geometry::lsq`]) with an analytic
//! Jacobian, starting from a closed form (Harker-O'Leary on the blob centres). This is
//! the "contour refinement" of Neumayr, Zsombor-Murray & O'Leary 2011, eqs. 17-21. It
//! uses the whole outline of every LED instead of one centre per LED, and it avoids the
//! perspective bias of blob centres (the centroid of the image of a circle is not the
//! image of the circle's centre).
//!
//! # The contour offset `d`
//!
//! The half-level contour of a blurred disc does not sit on the disc's true edge: on a
//! curved edge the blur moves the half level inwards by about `sigma_blur^2 / (2 R)` px
//! (R the blob radius in px), and thresholds, saturation and the LED's emission profile
//! add their own offsets. These are image-side effects, the same in every direction in
//! pixels, so the offset is one common shift `d` (px) of every contour point along its
//! outward normal in the image, estimated together with H unless
//! [`ContourRefineConfig::estimate_radius_offset`] is off. (A radius offset on the
//! plane, in mm, was tried first: on a tilted view the foreshortening makes a pixel offset
//! anisotropic in mm, and the misfit biased the measured poses by 2-4 um at 20 degrees.)
//! `d` is identifiable because the scale of H is fixed by the known distances between the
//! LED centres.
//!
//! # Centre residuals
//!
//! Optionally ([`ContourRefineConfig::centre_weight`] > 0, default off) each LED with a
//! detected blob centre `c_j` adds the two residuals `w_c (H(c_j) - X_j)`. They help
//! when the contours are short arcs, at the price of the blob centres' perspective bias.
//!
//! # Numerics
//!
//! As in `spotcal_geometry::homography::refine_ml`, the problem is solved in Hartley-
//! normalised coordinates ([`Normalization`] of the contour pixels and of the LED
//! centres), where `h9 = 1` is safe: there `h9` is the projective depth of the contour
//! points' centroid, and every contour point shares its sign for a real view. A
//! similarity of the plane scales all residuals alike, so the minimiser is the same.
//!
//! OpenCV has no counterpart: `cv::findHomography` and its LM refinement only use point
//! correspondences.

use spotcal_geometry::homography::Homography;
use spotcal_geometry::lsq::{LevenbergMarquardt, Problem, Report};
use spotcal_geometry::nalgebra::{DMatrix, DVector, Matrix3, Point2, SMatrix, Vector2};
use spotcal_geometry::normalize::Normalization;

use crate::{PlanarError, Result};

/// Number of LEDs (circles) the refinement needs at least.
const MIN_LEDS: usize = 4;

/// Smallest accepted projective depth of a normalised point (their centroid has 1).
const MIN_DEPTH: f64 = 1e-12;

/// One LED's observations for the refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct LedContour {
    /// The LED's known centre on the plane, FF, mm.
    pub centre_ff: Point2<f64>,
    /// Sub-pixel contour points of its blob at the half level, pixels.
    pub contour_px: Vec<Point2<f64>>,
    /// The detected blob centre, pixels; used only when
    /// [`ContourRefineConfig::centre_weight`] is positive.
    pub centre_px: Option<Point2<f64>>,
}

impl LedContour {
    /// An LED with a contour and no blob centre.
    pub fn new(centre_ff: Point2<f64>, contour_px: Vec<Point2<f64>>) -> Self {
        Self {
            centre_ff,
            contour_px,
            centre_px: None,
        }
    }

    /// Attach the detected blob centre (pixels).
    pub fn with_centre(mut self, centre_px: Point2<f64>) -> Self {
        self.centre_px = Some(centre_px);
        self
    }
}

/// Options of [`refine_on_contours`]. Build by value:
/// `ContourRefineConfig::default().centre_weight(0.5).max_iterations(50)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ContourRefineConfig {
    /// Estimate the common radius offset `dr` (see the module docs). Default `true`;
    /// when `false`, `dr` is fixed to 0.
    pub estimate_radius_offset: bool,
    /// Weight `w_c` of the blob-centre residuals `w_c (H(c_j) - X_j)` relative to the
    /// contour residuals (a centre then counts like `w_c^2` contour points per
    /// coordinate). Must be finite and non-negative. Default 0 (off).
    pub centre_weight: f64,
    /// Maximum Levenberg-Marquardt iterations (Jacobian evaluations). Default 100.
    pub max_iterations: usize,
    /// LEDs with fewer contour points than this are ignored entirely (also their
    /// centre). Values below 1 act as 1. Default 8.
    pub min_points_per_led: usize,
}

impl Default for ContourRefineConfig {
    fn default() -> Self {
        Self {
            estimate_radius_offset: true,
            centre_weight: 0.0,
            max_iterations: 100,
            min_points_per_led: 8,
        }
    }
}

impl ContourRefineConfig {
    /// Estimate (`true`) or fix to 0 (`false`) the radius offset `dr`.
    pub fn estimate_radius_offset(mut self, on: bool) -> Self {
        self.estimate_radius_offset = on;
        self
    }
    /// Set the weight of the blob-centre residuals (0 switches them off).
    pub fn centre_weight(mut self, w: f64) -> Self {
        self.centre_weight = w;
        self
    }
    /// Set the maximum number of LM iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Set the minimum number of contour points for an LED to be used.
    pub fn min_points_per_led(mut self, n: usize) -> Self {
        self.min_points_per_led = n;
        self
    }
}

/// Result of [`refine_on_contours`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ContourRefinement {
    /// The refined `ff_from_image` (its `plane_from_image` maps pixels to FF, mm).
    pub homography: Homography,
    /// The estimated contour offset `d`, px along the contours' outward normals (0 when
    /// not estimated): the contours shifted by `d` fit the circles of radius `r`.
    pub radius_offset: f64,
    /// RMS of the contour residuals `e_jk` at the solution, mm.
    pub rms_mm: f64,
    /// LM iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Number of contour points used (from the LEDs that passed
    /// [`ContourRefineConfig::min_points_per_led`]).
    pub points_used: usize,
    /// 8x8 covariance of the entries of `plane_from_image`, scaled so that `[2][2] = 1`,
    /// in the order `h11 h12 h13 h21 h22 h23 h31 h32` (row-major, `[2][2]` excluded).
    /// Units follow the entries: `h11 h12 h21 h22` in mm/px, `h13 h23` in mm, `h31 h32`
    /// in 1/px (squared and multiplied in the covariance). It is `s^2 (J^T J)^-1` with
    /// `s^2` estimated from the residuals, marginalised over `dr`, and transformed
    /// analytically from the normalised parameters, so it can be propagated with the
    /// Jacobian of any function of these entries. `None` when the data leave no
    /// redundancy or do not determine all parameters (`J^T J` numerically singular).
    pub covariance: Option<SMatrix<f64, 8, 8>>,
}

/// Refine `initial` (`ff_from_image`) on the LEDs' contours (see the module docs).
///
/// `radius` is the LEDs' common radius, mm.
///
/// Errors:
/// - [`PlanarError::Degenerate`] for a non-finite input value, `radius <= 0`, a negative
///   or non-finite [`ContourRefineConfig::centre_weight`], an `initial` homography that
///   maps a contour point to (or beyond) the line at infinity, and when the solver did
///   not converge (the reason names the termination);
/// - [`PlanarError::NotEnoughLeds`] when fewer than 4 LEDs have at least
///   [`ContourRefineConfig::min_points_per_led`] contour points;
/// - [`PlanarError::Geometry`] from the geometry layer (coincident points, fewer
///   residuals than parameters, a singular result).
pub fn refine_on_contours(
    initial: &Homography,
    leds: &[LedContour],
    radius: f64,
    config: &ContourRefineConfig,
) -> Result<ContourRefinement> {
    let prepared = prepare(initial, leds, radius, config)?;
    let Prepared {
        problem,
        x0,
        image_t,
        plane_t,
    } = prepared;

    let report = LevenbergMarquardt::default()
        .max_iterations(config.max_iterations)
        .solve(&problem, x0)?;
    if !report.termination.converged() {
        return Err(PlanarError::Degenerate {
            reason: format!(
                "contour refinement did not converge (termination {:?} after {} iterations)",
                report.termination, report.iterations
            ),
        });
    }

    let x = &report.params;
    let hn = matrix_from_params(x);
    // H_pix = T_plane^-1 H_n T_image.
    let h_raw = plane_t.inverse_matrix() * hn * image_t.matrix();
    let homography = Homography::from_plane_from_image(h_raw)?;

    let s = plane_t.scale;
    let radius_offset = if problem.estimate_offset {
        x[8] / image_t.scale
    } else {
        0.0
    };
    let n_contour = problem.contour.len();
    let ss: f64 = report.residuals.iter().take(n_contour).map(|e| e * e).sum();
    let rms_mm = (ss / n_contour as f64).sqrt() / s;
    let covariance = pixel_covariance(&report, &h_raw, &image_t, &plane_t);

    Ok(ContourRefinement {
        homography,
        radius_offset,
        rms_mm,
        iterations: report.iterations,
        points_used: n_contour,
        covariance,
    })
}

/// The normalised problem and its start point.
struct Prepared {
    problem: ContourProblem,
    x0: DVector<f64>,
    image_t: Normalization,
    plane_t: Normalization,
}

/// Validate the input, normalise it and build the LM problem.
fn prepare(
    initial: &Homography,
    leds: &[LedContour],
    radius: f64,
    config: &ContourRefineConfig,
) -> Result<Prepared> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(degenerate(format!(
            "LED radius must be finite and positive, got {radius}"
        )));
    }
    let wc = config.centre_weight;
    if !(wc.is_finite() && wc >= 0.0) {
        return Err(degenerate(format!(
            "centre weight must be finite and non-negative, got {wc}"
        )));
    }
    if initial.plane_from_image().iter().any(|v| !v.is_finite()) {
        return Err(degenerate("initial homography is not finite".into()));
    }
    for (j, led) in leds.iter().enumerate() {
        if !finite(&led.centre_ff) {
            return Err(degenerate(format!("LED {j}: centre_ff is not finite")));
        }
        if let Some(k) = led.contour_px.iter().position(|p| !finite(p)) {
            return Err(degenerate(format!(
                "LED {j}: contour point {k} is not finite"
            )));
        }
        if let Some(c) = &led.centre_px
            && !finite(c)
        {
            return Err(degenerate(format!("LED {j}: centre_px is not finite")));
        }
    }

    let min_points = config.min_points_per_led.max(1);
    let used: Vec<&LedContour> = leds
        .iter()
        .filter(|l| l.contour_px.len() >= min_points)
        .collect();
    if used.len() < MIN_LEDS {
        return Err(PlanarError::NotEnoughLeds {
            needed: MIN_LEDS,
            got: used.len(),
        });
    }

    let all_contour: Vec<Point2<f64>> = used
        .iter()
        .flat_map(|l| l.contour_px.iter().copied())
        .collect();
    let centres: Vec<Point2<f64>> = used.iter().map(|l| l.centre_ff).collect();
    let image_t = Normalization::of("contour points", &all_contour)?;
    let plane_t = Normalization::of("LED centres", &centres)?;

    // H_n = T_plane H T_image^-1, scaled to h9 = 1.
    let hn = plane_t.matrix() * initial.plane_from_image() * image_t.inverse_matrix();
    if !(hn[(2, 2)].abs() > 1e-8 * hn.norm()) {
        return Err(degenerate(
            "initial homography maps the contour points' centroid to infinity".into(),
        ));
    }
    let hn = hn / hn[(2, 2)];

    let mut contour = Vec::with_capacity(all_contour.len());
    let mut normals = Vec::with_capacity(all_contour.len());
    let mut centre_obs = Vec::new();
    for led in &used {
        let x = plane_t.apply(&led.centre_ff);
        contour.extend(led.contour_px.iter().map(|p| (image_t.apply(p), x)));
        let n = led.contour_px.len() as f64;
        let mean = led
            .contour_px
            .iter()
            .fold(Vector2::zeros(), |a, p| a + p.coords)
            / n;
        normals.extend(led.contour_px.iter().map(|p| {
            let d = p.coords - mean;
            let len = d.norm();
            if len > 0.0 { d / len } else { Vector2::zeros() }
        }));
        if wc > 0.0
            && let Some(c) = &led.centre_px
        {
            centre_obs.push((image_t.apply(c), x));
        }
    }

    let estimate_offset = config.estimate_radius_offset;
    let mut x0 = DVector::zeros(8 + usize::from(estimate_offset));
    for k in 0..8 {
        x0[k] = hn[(k / 3, k % 3)];
    }
    let problem = ContourProblem {
        contour,
        normals,
        centres: centre_obs,
        radius: radius * plane_t.scale,
        centre_weight: wc,
        estimate_offset,
    };
    // Every projective depth must start positive (their centroid's is 1) and stay so.
    let horizon = problem
        .contour
        .iter()
        .chain(&problem.centres)
        .any(|(p, _)| map(&x0, p).is_none());
    if horizon {
        return Err(degenerate(
            "initial homography maps a contour point to (or beyond) the line at infinity".into(),
        ));
    }
    Ok(Prepared {
        problem,
        x0,
        image_t,
        plane_t,
    })
}

/// The least-squares problem in normalised coordinates.
///
/// Parameters: `h11 h12 h13 h21 h22 h23 h31 h32` of `H_n` (`h33 = 1`), then `dr`
/// (normalised plane units) when estimated. Residuals: one per contour point, then two
/// per weighted centre.
struct ContourProblem {
    /// (normalised contour pixel, normalised LED centre).
    contour: Vec<(Point2<f64>, Point2<f64>)>,
    /// Unit outward direction of each contour point (the same in normalised pixels).
    normals: Vec<Vector2<f64>>,
    /// (normalised blob centre, normalised LED centre); empty when the weight is 0.
    centres: Vec<(Point2<f64>, Point2<f64>)>,
    /// LED radius, normalised plane units.
    radius: f64,
    centre_weight: f64,
    estimate_offset: bool,
}

/// Mapped point `(u, v)` and `1 / w` of a normalised pixel under the parameters `x`;
/// `None` when the projective depth `w` is not positive.
#[inline]
fn map(x: &DVector<f64>, p: &Point2<f64>) -> Option<(f64, f64, f64)> {
    let w = x[6] * p.x + x[7] * p.y + 1.0;
    if !(w > MIN_DEPTH) {
        return None;
    }
    let iw = 1.0 / w;
    let u = (x[0] * p.x + x[1] * p.y + x[2]) * iw;
    let v = (x[3] * p.x + x[4] * p.y + x[5]) * iw;
    Some((u, v, iw))
}

fn horizon_error() -> PlanarError {
    PlanarError::Degenerate {
        reason: "a contour point crossed the line at infinity".into(),
    }
}

impl ContourProblem {
    fn offset(&self, x: &DVector<f64>) -> f64 {
        if self.estimate_offset { x[8] } else { 0.0 }
    }
}

impl Problem for ContourProblem {
    type Error = PlanarError;
    fn residual_count(&self) -> usize {
        self.contour.len() + 2 * self.centres.len()
    }

    fn parameter_count(&self) -> usize {
        8 + usize::from(self.estimate_offset)
    }

    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<()> {
        let (r, d) = (self.radius, self.offset(x));
        for (i, (p, c)) in self.contour.iter().enumerate() {
            let q = p + self.normals[i] * d;
            let (u, v, _) = map(x, &q).ok_or_else(horizon_error)?;
            out[i] = (u - c.x).hypot(v - c.y) - r;
        }
        let base = self.contour.len();
        for (i, (p, c)) in self.centres.iter().enumerate() {
            let (u, v, _) = map(x, p).ok_or_else(horizon_error)?;
            out[base + 2 * i] = self.centre_weight * (u - c.x);
            out[base + 2 * i + 1] = self.centre_weight * (v - c.y);
        }
        Ok(())
    }

    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<()> {
        // d(u, v)/dh = [[a b c 0 0 0 -u a -u b], [0 0 0 a b c -v a -v b]] with
        // (a, b, c) = (p_x, p_y, 1) / w; e = |(u, v) - X| - r - dr has gradient
        // n^T d(u, v)/dh with n the unit vector from X to (u, v), and -1 for dr.
        let d_off = self.offset(x);
        for (i, (p0, c)) in self.contour.iter().enumerate() {
            let p = &(p0 + self.normals[i] * d_off);
            let (u, v, iw) = map(x, p).ok_or_else(horizon_error)?;
            let (dx, dy) = (u - c.x, v - c.y);
            let d = dx.hypot(dy);
            // At d = 0 the distance has a kink; any unit vector is a subgradient, and 0
            // is the minimum-norm choice.
            let (nx, ny) = if d > 0.0 {
                (dx / d, dy / d)
            } else {
                (0.0, 0.0)
            };
            let (a, b, cc) = (p.x * iw, p.y * iw, iw);
            let t = nx * u + ny * v;
            let row = [
                nx * a,
                nx * b,
                nx * cc,
                ny * a,
                ny * b,
                ny * cc,
                -t * a,
                -t * b,
            ];
            for (k, val) in row.iter().enumerate() {
                out[(i, k)] = *val;
            }
            if self.estimate_offset {
                // d(u, v)/dp along the normal: (H_2x2 - (u, v) h_xy^T) / w.
                let nrm = self.normals[i];
                let du = ((x[0] - u * x[6]) * nrm.x + (x[1] - u * x[7]) * nrm.y) * iw;
                let dv = ((x[3] - v * x[6]) * nrm.x + (x[4] - v * x[7]) * nrm.y) * iw;
                out[(i, 8)] = nx * du + ny * dv;
            }
        }
        let base = self.contour.len();
        let w = self.centre_weight;
        for (i, (p, _)) in self.centres.iter().enumerate() {
            let (u, v, iw) = map(x, p).ok_or_else(horizon_error)?;
            let (a, b, cc) = (p.x * iw, p.y * iw, iw);
            let ru = [a, b, cc, 0.0, 0.0, 0.0, -u * a, -u * b];
            let rv = [0.0, 0.0, 0.0, a, b, cc, -v * a, -v * b];
            for k in 0..8 {
                out[(base + 2 * i, k)] = w * ru[k];
                out[(base + 2 * i + 1, k)] = w * rv[k];
            }
            if self.estimate_offset {
                out[(base + 2 * i, 8)] = 0.0;
                out[(base + 2 * i + 1, 8)] = 0.0;
            }
        }
        Ok(())
    }
}

/// `H_n` from the parameters (`h33 = 1`).
fn matrix_from_params(x: &DVector<f64>) -> Matrix3<f64> {
    Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 1.0)
}

/// The 8x8 covariance of `plane_from_image` (`[2][2] = 1`) in pixel/mm units, from the
/// normalised `s^2 (J^T J)^-1` and `d g_pix / d g_n`.
fn pixel_covariance(
    report: &Report,
    h_raw: &Matrix3<f64>,
    image_t: &Normalization,
    plane_t: &Normalization,
) -> Option<SMatrix<f64, 8, 8>> {
    let full = report.covariance().ok()?;
    // Marginal covariance of the eight H entries: the leading block of the inverse.
    let cov_n: SMatrix<f64, 8, 8> = full.fixed_view::<8, 8>(0, 0).into_owned();
    // g_pix = vec8(M / M22), M = T_plane^-1 H_n T_image, so
    // dM / dh_rc = (column r of T_plane^-1)(row c of T_image).
    let (tp, ti) = (plane_t.inverse_matrix(), image_t.matrix());
    let m22 = h_raw[(2, 2)];
    if !(m22.abs() > 1e-12 * h_raw.norm()) {
        return None;
    }
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    for k in 0..8 {
        let dm = tp.column(k / 3) * ti.row(k % 3);
        let d = dm / m22 - h_raw * (dm[(2, 2)] / (m22 * m22));
        for j in 0..8 {
            a[(j, k)] = d[(j / 3, j % 3)];
        }
    }
    let cov = a * cov_n * a.transpose();
    // Symmetrise against rounding.
    let cov = (cov + cov.transpose()) * 0.5;
    cov.iter().all(|v| v.is_finite()).then_some(cov)
}

fn finite(p: &Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

fn degenerate(reason: String) -> PlanarError {
    PlanarError::Degenerate { reason }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};
    use spotcal_geometry::lsq::check_jacobian;
    use spotcal_geometry::nalgebra::Vector3;

    const RADIUS: f64 = 3.0;

    /// A plausible view: f = 1100 px, plane tilted 25 degrees (and turned 10 degrees
    /// about the optical axis), array centre 700 mm in front of the camera.
    /// Returns `image_from_plane`.
    fn true_image_from_plane() -> Matrix3<f64> {
        let k = Matrix3::new(1100.0, 0.0, 640.0, 0.0, 1100.0, 480.0, 0.0, 0.0, 1.0);
        let (t, z) = (25f64.to_radians(), 10f64.to_radians());
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
        let rz = Matrix3::new(z.cos(), -z.sin(), 0.0, z.sin(), z.cos(), 0.0, 0.0, 0.0, 1.0);
        let r = rz * rx;
        let centre = Vector3::new(250.0, 150.0, 0.0);
        let tr = Vector3::new(0.0, 0.0, 700.0) - r * centre;
        let mut m = Matrix3::zeros();
        m.set_column(0, &r.column(0));
        m.set_column(1, &r.column(1));
        m.set_column(2, &tr);
        k * m
    }

    fn led_centres() -> Vec<Point2<f64>> {
        [
            (0.0, 0.0),
            (60.0, 5.0),
            (-45.0, 30.0),
            (20.0, -50.0),
            (-30.0, -40.0),
            (55.0, 45.0),
            (-10.0, 62.0),
        ]
        .iter()
        .map(|&(x, y)| Point2::new(250.0 + x, 150.0 + y))
        .collect()
    }

    fn project(g: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
        let y = g * Vector3::new(p.x, p.y, 1.0);
        Point2::new(y.x / y.z, y.y / y.z)
    }

    /// LEDs whose contours are the exact images of 40 points on circles of radius
    /// `contour_radius`, plus `noise_px` Gaussian noise per coordinate.
    fn leds(contour_radius: f64, noise_px: f64, rng: &mut ChaCha8Rng) -> Vec<LedContour> {
        let g = true_image_from_plane();
        let noise = Normal::new(0.0, noise_px.max(1e-300)).unwrap();
        led_centres()
            .iter()
            .enumerate()
            .map(|(j, x)| {
                let contour = (0..40)
                    .map(|k| {
                        let th = std::f64::consts::TAU * k as f64 / 40.0 + 0.1 * j as f64;
                        let q = Point2::new(
                            x.x + contour_radius * th.cos(),
                            x.y + contour_radius * th.sin(),
                        );
                        let p = project(&g, &q);
                        if noise_px > 0.0 {
                            Point2::new(p.x + noise.sample(rng), p.y + noise.sample(rng))
                        } else {
                            p
                        }
                    })
                    .collect();
                LedContour::new(*x, contour).with_centre(project(&g, x))
            })
            .collect()
    }

    fn true_h() -> Homography {
        Homography::from_image_from_plane(true_image_from_plane()).unwrap()
    }

    /// The true `plane_from_image` with 1e-3 relative noise on its eight free entries.
    fn perturbed(rng: &mut ChaCha8Rng) -> Homography {
        let n = Normal::new(0.0, 1e-3).unwrap();
        let mut h = *true_h().plane_from_image();
        for k in 0..8 {
            h[(k / 3, k % 3)] *= 1.0 + n.sample(rng);
        }
        Homography::from_plane_from_image(h).unwrap()
    }

    /// Largest relative difference of mapped points (LED centres' images and the image
    /// corners) between two homographies.
    fn max_mapped_error(a: &Homography, b: &Homography) -> f64 {
        let g = true_image_from_plane();
        let mut pix: Vec<Point2<f64>> = led_centres().iter().map(|x| project(&g, x)).collect();
        pix.extend([
            Point2::new(0.0, 0.0),
            Point2::new(1279.0, 0.0),
            Point2::new(0.0, 959.0),
            Point2::new(1279.0, 959.0),
        ]);
        pix.iter()
            .map(|p| {
                let (xa, xb) = (a.to_plane(p).unwrap(), b.to_plane(p).unwrap());
                (xa - xb).norm() / xb.coords.norm()
            })
            .fold(0.0, f64::max)
    }

    /// d x / d h (2 x 8) of the plane point `x` a fixed pixel maps to under `h`
    /// (`plane_from_image`, `[2][2] = 1`), in the covariance's parameter order.
    fn point_jacobian(h: &Matrix3<f64>, pix: &Point2<f64>) -> (Point2<f64>, SMatrix<f64, 2, 8>) {
        let w = h[(2, 0)] * pix.x + h[(2, 1)] * pix.y + 1.0;
        let x = project(h, pix);
        let (a, b, c) = (pix.x / w, pix.y / w, 1.0 / w);
        #[rustfmt::skip]
        let j = SMatrix::<f64, 2, 8>::from_row_slice(&[
            a, b, c, 0.0, 0.0, 0.0, -x.x * a, -x.x * b,
            0.0, 0.0, 0.0, a, b, c, -x.y * a, -x.y * b,
        ]);
        (x, j)
    }

    #[test]
    fn exact_contours_recover_the_homography() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let data = leds(RADIUS, 0.0, &mut rng);
        let init = perturbed(&mut rng);
        assert!(max_mapped_error(&init, &true_h()) > 1e-5);
        let cfg = ContourRefineConfig::default();
        let res = refine_on_contours(&init, &data, RADIUS, &cfg).unwrap();
        let err = max_mapped_error(&res.homography, &true_h());
        assert!(err < 1e-9, "relative error {err:e}");
        assert!(
            res.radius_offset.abs() < 1e-9,
            "dr = {:e}",
            res.radius_offset
        );
        assert!(res.rms_mm < 1e-9, "rms {:e}", res.rms_mm);
        assert_eq!(res.points_used, 7 * 40);
        assert!(res.iterations >= 1);

        // The same with dr fixed, and with exact centres weighted in.
        for cfg in [
            cfg.estimate_radius_offset(false),
            cfg.centre_weight(1.0),
            cfg.centre_weight(3.0).estimate_radius_offset(false),
        ] {
            let res = refine_on_contours(&init, &data, RADIUS, &cfg).unwrap();
            let err = max_mapped_error(&res.homography, &true_h());
            assert!(err < 1e-9, "{cfg:?}: relative error {err:e}");
            assert!(res.radius_offset.abs() < 1e-9);
        }
    }

    #[test]
    fn contour_offset_is_recovered() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        // Exact contours moved 0.05 px inwards along their radial directions in the
        // image (as blur does to a half-level contour): d = +0.05 px moves them back.
        let mut data = leds(RADIUS, 0.0, &mut rng);
        for led in &mut data {
            let n = led.contour_px.len() as f64;
            let mean = led
                .contour_px
                .iter()
                .fold(Vector2::zeros(), |a, p| a + p.coords)
                / n;
            for p in &mut led.contour_px {
                let u = (p.coords - mean).normalize();
                *p -= u * 0.05;
            }
        }
        let init = perturbed(&mut rng);
        let res =
            refine_on_contours(&init, &data, RADIUS, &ContourRefineConfig::default()).unwrap();
        assert!(
            (res.radius_offset - 0.05).abs() < 1e-9,
            "d = {:e}",
            res.radius_offset
        );
        let err = max_mapped_error(&res.homography, &true_h());
        assert!(err < 1e-9, "relative error {err:e}");

        // With dr fixed to 0 the radius error has to go somewhere: H is biased.
        let fixed = refine_on_contours(
            &init,
            &data,
            RADIUS,
            &ContourRefineConfig::default().estimate_radius_offset(false),
        )
        .unwrap();
        assert_eq!(fixed.radius_offset, 0.0);
        assert!(fixed.rms_mm > 1e-4, "rms {:e}", fixed.rms_mm);
    }

    #[test]
    fn noisy_contours_give_micrometre_centres_and_a_covariance() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let data = leds(RADIUS, 0.05, &mut rng);
        let init = perturbed(&mut rng);
        let cfg = ContourRefineConfig::default();
        let res = refine_on_contours(&init, &data, RADIUS, &cfg).unwrap();

        // Each LED centre's error against its predicted radial standard deviation
        // (about 5-9 um here: 0.05 px is ~0.03 mm on the plane, over 40 points per LED
        // and 8 parameters for 7 LEDs).
        let g = true_image_from_plane();
        let cov = res.covariance.unwrap();
        for x in led_centres() {
            let (m, j) = point_jacobian(res.homography.plane_from_image(), &project(&g, &x));
            let err = (m - x).norm();
            let sigma = (j * cov * j.transpose()).trace().sqrt();
            assert!(sigma > 3e-3 && sigma < 12e-3, "predicted sigma {sigma} mm");
            assert!(
                err < 3.5 * sigma && err < 0.025,
                "{x}: error {err} mm, sigma {sigma}"
            );
        }
        // Zero-mean noise: d is ~0 within its spread (0.05 px / sqrt(280) = 0.003 px).
        assert!(res.radius_offset.abs() < 0.015, "d = {}", res.radius_offset);
        // 0.05 px at ~0.64 mm/px: about 0.03 mm per point.
        assert!(
            res.rms_mm > 0.015 && res.rms_mm < 0.05,
            "rms {}",
            res.rms_mm
        );

        let eig = cov.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "eigenvalues {eig}");

        let prep = prepare(&init, &data, RADIUS, &cfg).unwrap();
        let mut x = prep.x0.clone();
        x[8] = 0.05 * prep.image_t.scale;
        let check = check_jacobian(&prep.problem, &x, 1e-6).unwrap();
        assert!(check.max_relative_error < 1e-6, "{check:?}");

        let prep = prepare(&init, &data, RADIUS, &cfg.centre_weight(2.0)).unwrap();
        assert_eq!(prep.problem.centres.len(), 7);
        let check = check_jacobian(&prep.problem, &prep.x0, 1e-6).unwrap();
        assert!(check.max_relative_error < 1e-6, "{check:?}");
    }

    /// The covariance, propagated to a mapped point, matches the Monte Carlo spread:
    /// this checks the transform from normalised to pixel/mm parameters.
    #[test]
    fn covariance_matches_monte_carlo() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        // A pixel near the image corner, where perspective entries matter.
        let pix = Point2::new(100.0, 80.0);
        let truth = true_h().to_plane(&pix).unwrap();
        let trials = 300;
        let mut samples = Vec::with_capacity(trials);
        let mut predicted = SMatrix::<f64, 2, 2>::zeros();
        for _ in 0..trials {
            let data = leds(RADIUS, 0.05, &mut rng);
            let init = perturbed(&mut rng);
            let res =
                refine_on_contours(&init, &data, RADIUS, &ContourRefineConfig::default()).unwrap();
            let (x, j) = point_jacobian(res.homography.plane_from_image(), &pix);
            predicted += j * res.covariance.unwrap() * j.transpose();
            samples.push(x - truth);
        }
        predicted /= trials as f64;
        let mut empirical = SMatrix::<f64, 2, 2>::zeros();
        for d in &samples {
            empirical += d * d.transpose();
        }
        empirical /= trials as f64;
        for i in 0..2 {
            let ratio = empirical[(i, i)] / predicted[(i, i)];
            assert!(
                (0.75..1.33).contains(&ratio),
                "axis {i}: empirical {empirical} vs predicted {predicted}"
            );
        }
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let data = leds(RADIUS, 0.0, &mut rng);
        let init = true_h();
        let cfg = ContourRefineConfig::default();

        assert!(matches!(
            refine_on_contours(&init, &data[..3], RADIUS, &cfg),
            Err(PlanarError::NotEnoughLeds { needed: 4, got: 3 })
        ));
        assert!(matches!(
            refine_on_contours(&init, &[], RADIUS, &cfg),
            Err(PlanarError::NotEnoughLeds { needed: 4, got: 0 })
        ));
        let empty: Vec<LedContour> = data
            .iter()
            .map(|l| LedContour::new(l.centre_ff, Vec::new()))
            .collect();
        assert!(matches!(
            refine_on_contours(&init, &empty, RADIUS, &cfg),
            Err(PlanarError::NotEnoughLeds { needed: 4, got: 0 })
        ));
        // Short contours on all but three LEDs.
        let mut short = data.clone();
        for l in &mut short[3..] {
            l.contour_px.truncate(7);
        }
        assert!(matches!(
            refine_on_contours(&init, &short, RADIUS, &cfg),
            Err(PlanarError::NotEnoughLeds { needed: 4, got: 3 })
        ));
        assert!(refine_on_contours(&init, &short, RADIUS, &cfg.min_points_per_led(7)).is_ok());

        let mut nan = data.clone();
        nan[2].contour_px[5].y = f64::NAN;
        assert!(matches!(
            refine_on_contours(&init, &nan, RADIUS, &cfg),
            Err(PlanarError::Degenerate { .. })
        ));
        let mut nan = data.clone();
        nan[1].centre_ff.x = f64::INFINITY;
        assert!(matches!(
            refine_on_contours(&init, &nan, RADIUS, &cfg),
            Err(PlanarError::Degenerate { .. })
        ));
        let mut nan = data.clone();
        nan[0].centre_px = Some(Point2::new(f64::NAN, 1.0));
        assert!(matches!(
            refine_on_contours(&init, &nan, RADIUS, &cfg),
            Err(PlanarError::Degenerate { .. })
        ));

        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                refine_on_contours(&init, &data, r, &cfg),
                Err(PlanarError::Degenerate { .. })
            ));
        }
        for w in [-1.0, f64::NAN] {
            assert!(matches!(
                refine_on_contours(&init, &data, RADIUS, &cfg.centre_weight(w)),
                Err(PlanarError::Degenerate { .. })
            ));
        }

        // All contour points of an LED collapsed onto one pixel, all LEDs at one place.
        let mut same = data.clone();
        for l in &mut same {
            l.centre_ff = Point2::new(1.0, 2.0);
        }
        assert!(refine_on_contours(&init, &same, RADIUS, &cfg).is_err());
    }

    #[test]
    fn initial_homography_through_the_contours_is_degenerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let data = leds(RADIUS, 0.0, &mut rng);
        // Move the line at infinity of plane_from_image onto a contour point of LED 0.
        let mut h = *true_h().plane_from_image();
        let p = data[0].contour_px[0];
        let w = h[(2, 0)] * p.x + h[(2, 1)] * p.y + h[(2, 2)];
        h[(2, 2)] -= w;
        let bad = Homography::from_plane_from_image(h).unwrap();
        let res = refine_on_contours(&bad, &data, RADIUS, &ContourRefineConfig::default());
        assert!(
            matches!(&res, Err(PlanarError::Degenerate { reason }) if reason.contains("infinity")),
            "{res:?}"
        );
    }

    #[test]
    fn not_converging_is_degenerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let data = leds(RADIUS, 0.05, &mut rng);
        let init = perturbed(&mut rng);
        let res = refine_on_contours(
            &init,
            &data,
            RADIUS,
            &ContourRefineConfig::default().max_iterations(1),
        );
        assert!(
            matches!(&res, Err(PlanarError::Degenerate { reason })
                if reason.contains("did not converge") && reason.contains("MaxIterations")),
            "{res:?}"
        );
    }
}
