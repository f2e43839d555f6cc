//! Pose measurement (Neumayr et al. 2011, sec. 4.3, eq. 22): identified LEDs mapped to
//! FF with `ff_from_image`, then the planar rigid motion by weighted 2-D Procrustes, with
//! the covariance of the pose from the centres' noise and the calibration's uncertainty.

use nalgebra::{DMatrix, Matrix2, Matrix3, Point2, SMatrix};
use spotcal_spots::Spot;

use crate::PlanarPose;
use crate::calibrate::{Calibration, CalibrationMethod, undistort};
use crate::identify::{self, IdentifyConfig, Observation};
use crate::joint;
use crate::pose::fit_pose;
use crate::{PlanarError, Result};

/// A measured pose.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PoseMeasurement {
    /// The pose `ff_from_ee`.
    pub pose: PlanarPose,
    /// Covariance of (a, b, phi).
    pub covariance: Matrix3<f64>,
    /// Ids of the LEDs used.
    pub leds: Vec<String>,
    /// RMS distance between the LEDs' mapped centres and the fitted layout, mm.
    pub rms_mm: f64,
}

impl PoseMeasurement {
    /// Standard deviations of (a, b, phi).
    pub fn std(&self) -> [f64; 3] {
        [
            self.covariance[(0, 0)].max(0.0).sqrt(),
            self.covariance[(1, 1)].max(0.0).sqrt(),
            self.covariance[(2, 2)].max(0.0).sqrt(),
        ]
    }
}

/// Measure the EE pose from the spots of one image. The LEDs are identified on the plane
/// and verified (`identify::on_plane`): at least 3 are needed. Each spot's `centre_std`
/// (px) enters the covariance; spots without one count with `fallback_std_px`.
///
/// # Example
///
/// The [crate-level quick start](crate) renders a plate at a known pose, calibrates and measures a new pose.
pub fn measure(spots: &[Spot], cal: &Calibration, fallback_std_px: f64) -> Result<PoseMeasurement> {
    measure_detail(spots, cal, fallback_std_px, true).map(|(m, _)| m)
}

/// An image's identified LEDs as the joint refinement takes them.
pub(crate) struct Matched {
    pub ee: Vec<Point2<f64>>,
    pub centres: Vec<Point2<f64>>,
    pub centre_cov: Vec<Matrix2<f64>>,
}

/// [`measure`], with the identified LEDs when the pose came from their centres (not from
/// contour circles). `refine_map`: refine the pose together with the map (off when the
/// caller refines all its images' poses together with the map anyway).
pub(crate) fn measure_detail(
    spots: &[Spot],
    cal: &Calibration,
    fallback_std_px: f64,
    refine_map: bool,
) -> Result<(PoseMeasurement, Option<Matched>)> {
    let h = &cal.ff_from_image;
    let centres: Vec<Point2<f64>> = spots
        .iter()
        .map(|s| undistort(&cal.camera, &s.centre))
        .collect::<Result<_>>()?;
    let g = h.plane_from_image() / h.plane_from_image()[(2, 2)];
    let on_plane: Vec<FfPoint> = centres
        .iter()
        .map(|p| ff_point(&g, p))
        .collect::<Option<_>>()
        .ok_or_else(|| PlanarError::Degenerate {
            reason: "a spot maps to infinity on the plane".into(),
        })?;
    let mapped: Vec<Point2<f64>> = on_plane.iter().map(|f| f.position).collect();
    // The calibration's own fit residual is the model error of the image-to-plane map;
    // no spot is trusted beyond it.
    let model_px = cal.rms_px / std::f64::consts::SQRT_2;
    let obs: Vec<Observation> = spots
        .iter()
        .zip(&on_plane)
        .map(|(s, f)| {
            let px = Observation::from_spot(s, f.position, fallback_std_px)
                .sigma
                .max(model_px);
            let mut var = px * px * (f.jq * f.jq.transpose()).trace() / 2.0;
            if let Some(c) = &cal.covariance {
                var += (f.jh * c * f.jh.transpose()).trace() / 2.0;
            }
            let mut o = Observation::from_spot(s, f.position, fallback_std_px);
            o.sigma = var.sqrt();
            let scale = f.jq.determinant().abs().sqrt();
            o.radius = Some(s.radius * scale);
            // The outline's shape in FF is not needed: the plane's discs are circles.
            o.ellipse = None;
            o
        })
        .collect();
    let id = identify::on_plane(&obs, &cal.layout, &IdentifyConfig::default())?;
    let ee_all = cal.layout.positions();
    let ee: Vec<_> = id.matches.iter().map(|m| ee_all[m.led]).collect();
    // With a contour calibration, each LED's FF centre is the centre of the circle its
    // mapped contour draws: free of the perspective bias of blob centres (about
    // f (R/Z)^2 sin(2 tilt) / 2 px, 3-4 um in the paper's set-up), which a contour-refined
    // homography does not absorb the way a centre-fitted one does at the calibration pose.
    let use_contours = cal.method == CalibrationMethod::Contours;
    let offset = cal.radius_offset.unwrap_or(0.0);
    let circles: Vec<Option<(Point2<f64>, f64)>> = id
        .matches
        .iter()
        .map(|m| {
            if !use_contours {
                return Ok(None);
            }
            let pts = spots[m.spot]
                .contour
                .iter()
                .map(|p| undistort(&cal.camera, p))
                .collect::<Result<Vec<_>>>()?;
            Ok(contour_circle(&pts, h, offset))
        })
        .collect::<Result<_>>()?;
    let ff: Vec<_> = id
        .matches
        .iter()
        .zip(&circles)
        .map(|(m, c)| c.map_or(mapped[m.spot], |c| c.0))
        .collect();
    // Covariance of the FF points: centre noise through H (independent per LED) plus the
    // homography's uncertainty (shared by all LEDs).
    let n = ee.len();
    let mut j_h = DMatrix::zeros(2 * n, 8);
    let mut cov = DMatrix::zeros(2 * n, 2 * n);
    for (k, m) in id.matches.iter().enumerate() {
        let p = centres[m.spot];
        let w = g[(2, 0)] * p.x + g[(2, 1)] * p.y + 1.0;
        let (x, y) = (ff[k].x, ff[k].y);
        let q = [p.x / w, p.y / w, 1.0 / w];
        for c in 0..3 {
            j_h[(2 * k, c)] = q[c];
            j_h[(2 * k + 1, 3 + c)] = q[c];
        }
        j_h[(2 * k, 6)] = -x * q[0];
        j_h[(2 * k, 7)] = -x * q[1];
        j_h[(2 * k + 1, 6)] = -y * q[0];
        j_h[(2 * k + 1, 7)] = -y * q[1];
        let jq = on_plane[m.spot].jq;
        let cx = match circles[k] {
            Some((_, var)) => Matrix2::new(var, 0.0, 0.0, var),
            None => {
                let sd = spots[m.spot].centre_std.unwrap_or([fallback_std_px; 2]);
                let cq = Matrix2::new(sd[0] * sd[0], 0.0, 0.0, sd[1] * sd[1]);
                jq * cq * jq.transpose()
            }
        };
        for r in 0..2 {
            for c in 0..2 {
                cov[(2 * k + r, 2 * k + c)] += cx[(r, c)];
            }
        }
    }
    if let Some(ch) = &cal.covariance {
        let ch: SMatrix<f64, 8, 8> = *ch;
        let chd = DMatrix::from_fn(8, 8, |r, c| ch[(r, c)]);
        cov += &j_h * chd * j_h.transpose();
    }
    let mut fit = fit_pose(&ee, &ff, &cov)?;
    if !use_contours {
        // Blob centres are the images' centres of the discs: correct them for the
        // perspective bias at the LEDs' fitted positions and fit again (the bias varies
        // slowly with the pose: two rounds leave nothing measurable).
        let radius = cal.layout.radius();
        for _ in 0..2 {
            let at: Vec<Point2<f64>> = ee.iter().map(|p| fit.pose.apply(p)).collect();
            let seen: Vec<Point2<f64>> = id.matches.iter().map(|m| centres[m.spot]).collect();
            let corrected = identify::unbiased(&seen, &at, h.image_from_plane(), radius)
                .ok_or_else(|| PlanarError::Degenerate {
                    reason: "an LED's disc has no image".into(),
                })?;
            let ff: Vec<Point2<f64>> = corrected
                .iter()
                .map(|p| ff_point(&g, p).map(|f| f.position))
                .collect::<Option<_>>()
                .ok_or_else(|| PlanarError::Degenerate {
                    reason: "a spot maps to infinity on the plane".into(),
                })?;
            fit = fit_pose(&ee, &ff, &cov)?;
        }
    }
    // The pose and the map together from this image's centres and the calibration's
    // prior on the map (`joint`): the sequential estimate's error was 1.7-2.1x the
    // per-image bound, the joint one's is at it.
    let matched = (!use_contours).then(|| Matched {
        ee: ee.clone(),
        centres: id.matches.iter().map(|m| centres[m.spot]).collect(),
        centre_cov: id
            .matches
            .iter()
            .map(|m| {
                let sd = spots[m.spot].centre_std.unwrap_or([fallback_std_px; 2]);
                Matrix2::new(sd[0] * sd[0], 0.0, 0.0, sd[1] * sd[1])
            })
            .collect(),
    });
    let joint = match (&cal.covariance, &matched) {
        (Some(cov_g), Some(m)) if refine_map => joint::refine(
            &g,
            cov_g,
            joint::View {
                ee: &m.ee,
                centres: &m.centres,
                centre_cov: &m.centre_cov,
                start: fit.pose,
            },
            cal.layout.radius(),
        ),
        _ => None,
    };
    let (pose, covariance) = joint.map_or((fit.pose, fit.covariance), |j| (j.pose, j.covariance));
    let measured = PoseMeasurement {
        pose,
        covariance,
        leds: id
            .matches
            .iter()
            .map(|m| cal.layout.leds()[m.led].id.clone())
            .collect(),
        rms_mm: fit.rms_mm,
    };
    Ok((measured, matched))
}

/// A pixel mapped to FF with the map's derivatives.
struct FfPoint {
    position: Point2<f64>,
    /// `d position / d pixel`.
    jq: Matrix2<f64>,
    /// `d position / d (the 8 entries of ff_from_image, [2][2] = 1)`.
    jh: SMatrix<f64, 2, 8>,
}

/// `p` through `g` (`ff_from_image` scaled to `[2][2] = 1`), or `None` at the horizon.
fn ff_point(g: &Matrix3<f64>, p: &Point2<f64>) -> Option<FfPoint> {
    let w = g[(2, 0)] * p.x + g[(2, 1)] * p.y + 1.0;
    if !(w.abs() > 1e-12) {
        return None;
    }
    let x = (g[(0, 0)] * p.x + g[(0, 1)] * p.y + g[(0, 2)]) / w;
    let y = (g[(1, 0)] * p.x + g[(1, 1)] * p.y + g[(1, 2)]) / w;
    let q = [p.x / w, p.y / w, 1.0 / w];
    let mut jh = SMatrix::<f64, 2, 8>::zeros();
    for c in 0..3 {
        jh[(0, c)] = q[c];
        jh[(1, 3 + c)] = q[c];
    }
    jh[(0, 6)] = -x * q[0];
    jh[(0, 7)] = -x * q[1];
    jh[(1, 6)] = -y * q[0];
    jh[(1, 7)] = -y * q[1];
    let jq = Matrix2::new(
        (g[(0, 0)] - x * g[(2, 0)]) / w,
        (g[(0, 1)] - x * g[(2, 1)]) / w,
        (g[(1, 0)] - y * g[(2, 0)]) / w,
        (g[(1, 1)] - y * g[(2, 1)]) / w,
    );
    (x.is_finite() && y.is_finite()).then_some(FfPoint {
        position: Point2::new(x, y),
        jq,
        jh,
    })
}

/// The FF circle drawn by a contour: points moved by `offset` px along their outward
/// directions (the calibration's contour offset), mapped to FF, and fitted by the
/// algebraic (Kasa) circle fit. Returns the centre and its variance per axis,
/// `2 s^2 / N` with `s` the RMS radial residual; `None` for fewer than 8 points.
fn contour_circle(
    pts: &[Point2<f64>],
    h: &spotcal_geometry::homography::Homography,
    offset: f64,
) -> Option<(Point2<f64>, f64)> {
    if pts.len() < 8 {
        return None;
    }
    let n = pts.len() as f64;
    let mean = pts
        .iter()
        .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords)
        / n;
    let mapped: Vec<Point2<f64>> = pts
        .iter()
        .map(|p| {
            let d = p.coords - mean;
            let len = d.norm();
            let q = if len > 0.0 {
                p + d * (offset / len)
            } else {
                *p
            };
            h.to_plane(&q)
        })
        .collect::<Option<_>>()?;
    let c0 = mapped
        .iter()
        .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords)
        / n;
    // x^2 + y^2 + D x + E y + F = 0 on centred points, by linear least squares.
    let mut ata = Matrix3::zeros();
    let mut atb = nalgebra::Vector3::zeros();
    for p in &mapped {
        let (x, y) = (p.x - c0.x, p.y - c0.y);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb -= row * (x * x + y * y);
    }
    let sol = ata.cholesky()?.solve(&atb);
    let centre = Point2::new(c0.x - sol.x / 2.0, c0.y - sol.y / 2.0);
    let r2 = (sol.x * sol.x + sol.y * sol.y) / 4.0 - sol.z;
    if !(r2 > 0.0) {
        return None;
    }
    let r = r2.sqrt();
    let ss: f64 = mapped
        .iter()
        .map(|p| ((p - centre).norm() - r).powi(2))
        .sum();
    let var = 2.0 * ss / (n - 3.0).max(1.0) / n;
    Some((centre, var))
}
