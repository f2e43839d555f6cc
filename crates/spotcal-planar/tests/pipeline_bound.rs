//! The default method against the Cramér-Rao bound of the whole pipeline, on images of
//! the exact second renderer (`spotcal_testkit::exact_render`) with read noise.
//!
//! The bound: each LED's image position has the Fisher information of its pixels,
//! `sum g g^T / sigma^2` with `g` the pixels' derivatives with respect to a shift of the
//! disc's image (`render_shift_gradients`; amplitude, background and shape are taken as
//! known, so the bound is a little optimistic). The design: the calibration image's LED
//! centres are the disc-image centres `c(H, X_i)` at the known pose, a measurement image's
//! are `c(H, pose(e_i))`, with the 8 homography entries and the 3 pose parameters
//! unknown (issue 14's per-image bound, K = 1 calibration image). Its inverse Fisher
//! information gives the bound on (a, b, phi) for each measurement pose.
//!
//! The Monte Carlo: 1.5 DN Gaussian noise added to the noise-free renders and the result
//! quantised to 8 bits (the bound counts the quantisation's 1/12 DN^2), `calibrate` and
//! `measure` with the defaults.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{DMatrix, Matrix2, Matrix3, Point2};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use spotcal_planar::measure_joint;
use spotcal_planar::{
    CalibrationConfig, CalibrationView, PlanarPose, PoseMeasurement, calibrate, calibrate_views,
    measure,
};
use spotcal_spots::{Detector, DetectorConfig, Frame};
use spotcal_testkit::exact_render::{self, PlaneDisc, render, render_shift_gradients};
use spotcal_testkit::planar::small_leds::{H, RADIUS, W, image_from_ff, layout};

const NOISE: f64 = 1.5;
const PSF: f64 = 0.9;

/// The image centre of the disc of radius `RADIUS` at `x` under `h` (the conic's centre;
/// the test renderer's, not the library's).
fn disc_image_centre(h: &Matrix3<f64>, x: &Point2<f64>) -> Point2<f64> {
    let disc = PlaneDisc {
        centre: *x,
        radius: RADIUS,
        amplitude: 1.0,
    };
    exact_render::disc_image_centre(h, &disc)
}

fn discs(pose: &PlanarPose) -> Vec<PlaneDisc> {
    layout()
        .positions()
        .iter()
        .map(|p| PlaneDisc {
            centre: pose.apply(p),
            radius: RADIUS,
            amplitude: 200.0,
        })
        .collect()
}

/// Each LED's centre information matrix (1/px^2) in an image of `discs`.
fn centre_information(h: &Matrix3<f64>, discs: &[PlaneDisc], sigma: f64) -> Vec<Matrix2<f64>> {
    discs
        .iter()
        .map(|d| {
            let (gu, gv) = render_shift_gradients(W, H, h, std::slice::from_ref(d), PSF);
            let mut f = Matrix2::zeros();
            for (u, v) in gu.iter().zip(&gv) {
                f += Matrix2::new(u * u, u * v, u * v, v * v);
            }
            f / (sigma * sigma)
        })
        .collect()
}

/// The bounds on (a, b, phi) at each of `poses`, from the calibration images at the
/// known poses `cals` and one image at each pose, the homography unknown (`poses.len()` =
/// 1: the per-image bound; more: the joint estimate's).
fn pose_bounds(
    h: &Matrix3<f64>,
    cals: &[PlanarPose],
    poses: &[PlanarPose],
    info_cals: &[Vec<Matrix2<f64>>],
    info_poses: &[Vec<Matrix2<f64>>],
) -> Vec<[f64; 3]> {
    let ee = layout().positions();
    let np = 8 + 3 * poses.len();
    // theta: the 8 entries of h (h[2][2] fixed), then a, b, phi of each pose.
    let predict = |t: &[f64]| -> Vec<Point2<f64>> {
        let m = Matrix3::new(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], h[(2, 2)]);
        let mut out: Vec<Point2<f64>> = cals
            .iter()
            .flat_map(|cal| ee.iter().map(move |e| cal.apply(e)))
            .map(|x| disc_image_centre(&m, &x))
            .collect();
        for k in 0..poses.len() {
            let p = PlanarPose::new(t[8 + 3 * k], t[9 + 3 * k], t[10 + 3 * k]).unwrap();
            out.extend(ee.iter().map(|e| disc_image_centre(&m, &p.apply(e))));
        }
        out
    };
    let mut t0: Vec<f64> = (0..8).map(|k| h[(k / 3, k % 3)]).collect();
    for p in poses {
        t0.extend([p.a, p.b, p.phi]);
    }
    let n = ee.len() * (cals.len() + poses.len());
    let mut j = DMatrix::zeros(2 * n, np);
    for k in 0..np {
        let step = 1e-6 * t0[k].abs().max(1e-3);
        let (mut tp, mut tm) = (t0.clone(), t0.clone());
        tp[k] += step;
        tm[k] -= step;
        let (p, m) = (predict(&tp), predict(&tm));
        for i in 0..n {
            j[(2 * i, k)] = (p[i].x - m[i].x) / (2.0 * step);
            j[(2 * i + 1, k)] = (p[i].y - m[i].y) / (2.0 * step);
        }
    }
    let mut fisher = DMatrix::zeros(np, np);
    for (i, f) in info_cals
        .iter()
        .flatten()
        .chain(info_poses.iter().flatten())
        .enumerate()
    {
        let rows = j.rows(2 * i, 2);
        fisher += rows.transpose() * f * rows;
    }
    let cov = fisher.try_inverse().unwrap();
    (0..poses.len())
        .map(|k| {
            let o = 8 + 3 * k;
            [
                cov[(o, o)].sqrt(),
                cov[(o + 1, o + 1)].sqrt(),
                cov[(o + 2, o + 2)].sqrt(),
            ]
        })
        .collect()
}

fn noisy(base: &[f64], rng: &mut rand_chacha::ChaCha8Rng) -> Frame {
    let normal = Normal::new(0.0, NOISE).unwrap();
    let px: Vec<u8> = base
        .iter()
        .map(|v| (v + normal.sample(rng)).round().clamp(0.0, 255.0) as u8)
        .collect();
    Frame::gray8(W, H, px).unwrap()
}

/// Sums over measured poses of (error / bound)^2 and (reported sigma / bound)^2 for
/// (a, b, phi).
#[derive(Default)]
struct Tally {
    err: [f64; 3],
    rep: [f64; 3],
    n: usize,
}

impl Tally {
    fn add(&mut self, m: &PoseMeasurement, truth: &PlanarPose, bound: &[f64; 3]) {
        let d = [
            m.pose.a - truth.a,
            m.pose.b - truth.b,
            spotcal_planar::wrap(m.pose.phi - truth.phi),
        ];
        let sd = m.std();
        for k in 0..3 {
            self.err[k] += (d[k] / bound[k]).powi(2);
            self.rep[k] += (sd[k] / bound[k]).powi(2);
        }
        self.n += 1;
    }

    /// RMS of error / bound and of reported sigma / bound.
    fn ratios(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.n as f64;
        (
            self.err.map(|e| (e / n).sqrt()),
            self.rep.map(|r| (r / n).sqrt()),
        )
    }

    /// Each parameter's error at most `limit` times the bound, its reported sigma within
    /// 25 % of the spread.
    fn check(&self, limit: f64) {
        let (ratio, reported) = self.ratios();
        for k in 0..3 {
            assert!(
                ratio[k] <= limit,
                "parameter {k}: error {:.3} x the bound",
                ratio[k]
            );
            let honest = reported[k] / ratio[k];
            assert!(
                (0.75..=1.25).contains(&honest),
                "parameter {k}: reported / spread {honest:.3}"
            );
        }
    }
}

/// The noise-free image of `discs`: by the exact renderer, or by the project's own
/// (`spotcal-render`, a different method for the same integral).
fn base(project: bool, h: &Matrix3<f64>, discs: &[PlaneDisc]) -> Vec<f64> {
    if !project {
        return render(W, H, h, discs, 10.0, PSF);
    }
    let mut scene = spotcal_render::SpotScene::new(W as u32, H as u32)
        .image_from_plane(*h)
        .background(10.0)
        .blur_sigma(PSF)
        .noise_sigma(0.0)
        .max_value(1e9);
    for d in discs {
        scene = scene.plane_disc(spotcal_render::PlaneDisc {
            centre: d.centre,
            radius: d.radius,
            amplitude: d.amplitude,
        });
    }
    spotcal_render::render_ideal(&scene).unwrap()
}

#[test]
fn default_method_at_the_pipeline_bound() {
    per_image_bound(false, 14);
}

/// The same Monte Carlo on images of the project's renderer (the bound is the model's,
/// whichever renderer draws it).
#[test]
fn default_method_at_the_pipeline_bound_on_the_project_renders() {
    per_image_bound(true, 1414);
}

fn per_image_bound(project: bool, seed: u64) {
    let h = image_from_ff(20.0, 0.4);
    let cal_pose = PlanarPose::new(0.0, 0.0, 0.0).unwrap();
    let poses: Vec<PlanarPose> = [(-50.0, 40.0, 2.0), (35.0, -45.0, -1.2), (60.0, 30.0, 0.5)]
        .iter()
        .map(|&(a, b, phi)| PlanarPose::new(a, b, phi).unwrap())
        .collect();
    let sigma = (NOISE * NOISE + 1.0 / 12.0).sqrt();
    let cal_base = base(project, &h, &discs(&cal_pose));
    let info_cal = centre_information(&h, &discs(&cal_pose), sigma);
    let bases: Vec<Vec<f64>> = poses.iter().map(|p| base(project, &h, &discs(p))).collect();
    let bounds: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| {
            let info = centre_information(&h, &discs(p), sigma);
            pose_bounds(
                &h,
                &[cal_pose],
                std::slice::from_ref(p),
                std::slice::from_ref(&info_cal),
                &[info],
            )[0]
        })
        .collect();
    let per_spot = (info_cal[0].try_inverse().unwrap()[(0, 0)]).sqrt();
    let detector = Detector::new(DetectorConfig::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let trials = 40;
    let mut tally = Tally::default();
    for _ in 0..trials {
        let spots = detector.detect(&noisy(&cal_base, &mut rng)).unwrap();
        let cal = calibrate(&spots, &layout(), cal_pose, &CalibrationConfig::default()).unwrap();
        for ((pose, base), bound) in poses.iter().zip(&bases).zip(&bounds) {
            let m = measure(
                &detector.detect(&noisy(base, &mut rng)).unwrap(),
                &cal,
                0.01,
            )
            .unwrap();
            tally.add(&m, pose, bound);
        }
    }
    let (ratio, reported) = tally.ratios();
    eprintln!(
        "pipeline bound (K = 1, {} renders, {NOISE} DN): spot centre bound {per_spot:.4} px; \
         pose bounds a/b/phi {:?}; error / bound {ratio:.3?}; reported / bound {reported:.3?}",
        if project { "spotcal-render" } else { "exact" },
        bounds
            .iter()
            .map(|b| [b[0] * 1e3, b[1] * 1e3, b[2] * 1e6])
            .collect::<Vec<_>>()
    );
    // Issue 14: the default's pose RMS at most 1.3x the per-image bound, and its
    // reported sigma within 25 % of the spread.
    tally.check(1.3);
}

/// Ten images over the workspace measured together (`measure_joint`): the map is refined
/// with all ten poses. Against the bound of that design (the calibration image and the
/// ten images, the homography and the ten poses unknown), which is lower than the
/// per-image one.
#[test]
fn joint_measurement_at_the_k_image_bound() {
    joint_bound(false, 1410);
}

/// The same on images of the project's renderer.
#[test]
fn joint_measurement_at_the_k_image_bound_on_the_project_renders() {
    joint_bound(true, 141_014);
}

fn joint_bound(project: bool, seed: u64) {
    let h = image_from_ff(20.0, 0.4);
    let cal_pose = PlanarPose::new(0.0, 0.0, 0.0).unwrap();
    let poses: Vec<PlanarPose> = (0..10)
        .map(|k| {
            let k = f64::from(k);
            let angle = 0.63 * k;
            PlanarPose::new(65.0 * angle.cos(), 55.0 * angle.sin(), -3.0 + 0.6 * k).unwrap()
        })
        .collect();
    let sigma = (NOISE * NOISE + 1.0 / 12.0).sqrt();
    let cal_base = base(project, &h, &discs(&cal_pose));
    let info_cal = centre_information(&h, &discs(&cal_pose), sigma);
    let bases: Vec<Vec<f64>> = poses.iter().map(|p| base(project, &h, &discs(p))).collect();
    let infos: Vec<Vec<Matrix2<f64>>> = poses
        .iter()
        .map(|p| centre_information(&h, &discs(p), sigma))
        .collect();
    let info_cal = [info_cal];
    let joint_bounds = pose_bounds(&h, &[cal_pose], &poses, &info_cal, &infos);
    let single_bounds: Vec<[f64; 3]> = poses
        .iter()
        .zip(&infos)
        .map(|(p, info)| {
            pose_bounds(
                &h,
                &[cal_pose],
                std::slice::from_ref(p),
                &info_cal,
                std::slice::from_ref(info),
            )[0]
        })
        .collect();
    let detector = Detector::new(DetectorConfig::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let trials = 20;
    let mut tally = Tally::default();
    for _ in 0..trials {
        let spots = detector.detect(&noisy(&cal_base, &mut rng)).unwrap();
        let cal = calibrate(&spots, &layout(), cal_pose, &CalibrationConfig::default()).unwrap();
        let images: Vec<_> = bases
            .iter()
            .map(|b| detector.detect(&noisy(b, &mut rng)).unwrap())
            .collect();
        let refs: Vec<&[spotcal_spots::Spot]> = images.iter().map(Vec::as_slice).collect();
        let joint = measure_joint(&refs, &cal, 0.01).unwrap();
        for ((m, pose), bound) in joint.poses.iter().zip(&poses).zip(&joint_bounds) {
            tally.add(m.as_ref().unwrap(), pose, bound);
        }
    }
    let (ratio, reported) = tally.ratios();
    let rms = |b: &[[f64; 3]], k: usize| {
        (b.iter().map(|v| v[k] * v[k]).sum::<f64>() / b.len() as f64).sqrt()
    };
    eprintln!(
        "joint over {} images ({} renders): bound RMS a/b/phi {:.2} / {:.2} um / {:.1} urad (per image {:.2} / {:.2} um / {:.1} urad); \
         error / bound {ratio:.3?}; reported / bound {reported:.3?}",
        poses.len(),
        if project { "spotcal-render" } else { "exact" },
        rms(&joint_bounds, 0) * 1e3,
        rms(&joint_bounds, 1) * 1e3,
        rms(&joint_bounds, 2) * 1e6,
        rms(&single_bounds, 0) * 1e3,
        rms(&single_bounds, 1) * 1e3,
        rms(&single_bounds, 2) * 1e6,
    );
    // Issue 14: joint estimation over >= 10 images at most 1.2x the K-image bound, the
    // reported sigma within 25 % of the spread.
    tally.check(1.2);
}

/// `k` calibration poses spread over the workspace (the first at the origin).
fn spread_poses(k: usize) -> Vec<PlanarPose> {
    (0..k)
        .map(|i| {
            if i == 0 {
                return PlanarPose::new(0.0, 0.0, 0.0).unwrap();
            }
            let t = i as f64;
            let angle = 2.4 * t;
            let r = 70.0 * (t / k as f64).sqrt();
            PlanarPose::new(r * angle.cos(), 0.85 * r * angle.sin(), 1.9 * t).unwrap()
        })
        .collect()
}

/// Calibration from `k` images at known poses (`calibrate_views`), then each measurement
/// image on its own (`measure`), against the bound of that design: the `k` calibration
/// images and the one measurement image, homography and pose unknown.
fn k_image_calibration(k: usize, trials: usize, seed: u64) -> ([f64; 3], [f64; 3]) {
    let h = image_from_ff(20.0, 0.4);
    let cals = spread_poses(k);
    let poses: Vec<PlanarPose> = [(-50.0, 40.0, 2.0), (35.0, -45.0, -1.2), (60.0, 30.0, 0.5)]
        .iter()
        .map(|&(a, b, phi)| PlanarPose::new(a, b, phi).unwrap())
        .collect();
    let sigma = (NOISE * NOISE + 1.0 / 12.0).sqrt();
    let cal_bases: Vec<Vec<f64>> = cals
        .iter()
        .map(|p| render(W, H, &h, &discs(p), 10.0, PSF))
        .collect();
    let info_cals: Vec<Vec<Matrix2<f64>>> = cals
        .iter()
        .map(|p| centre_information(&h, &discs(p), sigma))
        .collect();
    let bases: Vec<Vec<f64>> = poses
        .iter()
        .map(|p| render(W, H, &h, &discs(p), 10.0, PSF))
        .collect();
    let bounds: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| {
            let info = centre_information(&h, &discs(p), sigma);
            pose_bounds(&h, &cals, std::slice::from_ref(p), &info_cals, &[info])[0]
        })
        .collect();
    let one_bounds: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| {
            let info = centre_information(&h, &discs(p), sigma);
            pose_bounds(
                &h,
                &cals[..1],
                std::slice::from_ref(p),
                &info_cals[..1],
                &[info],
            )[0]
        })
        .collect();
    let detector = Detector::new(DetectorConfig::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    for _ in 0..trials {
        let spots: Vec<_> = cal_bases
            .iter()
            .map(|b| detector.detect(&noisy(b, &mut rng)).unwrap())
            .collect();
        let views: Vec<CalibrationView<'_>> = spots
            .iter()
            .zip(&cals)
            .map(|(s, &pose)| CalibrationView { spots: s, pose })
            .collect();
        let cal = calibrate_views(&views, &layout(), &CalibrationConfig::default()).unwrap();
        assert_eq!(cal.views.len(), k);
        for ((pose, base), bound) in poses.iter().zip(&bases).zip(&bounds) {
            let m = measure(
                &detector.detect(&noisy(base, &mut rng)).unwrap(),
                &cal,
                0.01,
            )
            .unwrap();
            tally.add(&m, pose, bound);
        }
    }
    let (ratio, reported) = tally.ratios();
    let rms = |b: &[[f64; 3]], i: usize| {
        (b.iter().map(|v| v[i] * v[i]).sum::<f64>() / b.len() as f64).sqrt()
    };
    eprintln!(
        "K = {k} calibration images: bound RMS a/b/phi {:.2} / {:.2} um / {:.1} urad (K = 1: {:.2} / {:.2} um / {:.1} urad); \
         error / bound {ratio:.3?}; reported / bound {reported:.3?}",
        rms(&bounds, 0) * 1e3,
        rms(&bounds, 1) * 1e3,
        rms(&bounds, 2) * 1e6,
        rms(&one_bounds, 0) * 1e3,
        rms(&one_bounds, 1) * 1e3,
        rms(&one_bounds, 2) * 1e6,
    );
    // The same targets as K = 1: the error at most 1.3x the bound of the design, the
    // reported sigma within 25 % of the spread.
    tally.check(1.3);
    (ratio, reported)
}

#[test]
fn three_calibration_images_at_the_bound() {
    k_image_calibration(3, 20, 143);
}

#[test]
fn ten_calibration_images_at_the_bound() {
    k_image_calibration(10, 10, 141_010);
}
