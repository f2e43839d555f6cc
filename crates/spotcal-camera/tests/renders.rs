//! The whole pipeline on rendered images: `spotcal-render` draws the grid's discs through
//! the true camera (the blurred ellipse integrated exactly, through the lens by the
//! distortion's Jacobian), the detector finds them, the calibration fits them. Issue 15's
//! scene: 1280 x 960, f = 1100 px, k1 = -0.2, k2 = 0.08, a 10 x 7 grid, 15 views at 10-60
//! degrees, 0.5-1 DN of noise.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Matrix3, Point2, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_camera::{CalibrationConfig, DistortionModel, Target, calibrate};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_render::{PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView, Spot};

const W: u32 = 1280;
const H: u32 = 960;

fn truth() -> Camera {
    let k = Intrinsics::new(1100.0, 1100.0, 0.0, 641.3, 478.2).unwrap();
    Camera::new(
        k,
        Distortion::from_opencv(&[-0.2, 0.08, 0.0, 0.0, 0.0]).unwrap(),
    )
}

fn pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let centre = Vector3::new(112.5, 75.0, 0.0);
    let axis_angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let t = rng.random_range(10.0f64..60.0).to_radians();
    let axis = Vector3::new(axis_angle.cos(), axis_angle.sin(), 0.0);
    let roll = rng.random_range(-0.5..0.5);
    let r = UnitQuaternion::from_scaled_axis(axis * t)
        * UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
    let z = rng.random_range(450.0..600.0);
    let shift = Vector3::new(
        rng.random_range(-30.0..30.0),
        rng.random_range(-20.0..20.0),
        z,
    );
    Isometry3::from_parts(Translation3::from(shift - r * centre), r)
}

fn shoot(
    cam: &Camera,
    pose: &Isometry3<f64>,
    target: &Target,
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Spot> {
    let rot = pose.rotation.to_rotation_matrix();
    let m = rot.matrix();
    let g = cam.intrinsics.matrix()
        * Matrix3::from_columns(&[
            m.column(0).into_owned(),
            m.column(1).into_owned(),
            pose.translation.vector,
        ]);
    let mut scene = SpotScene::new(W, H)
        .image_from_plane(g)
        .lens(*cam)
        .background(30.0)
        .blur_sigma(0.9)
        .noise_sigma(noise)
        .supersample(8);
    for p in &target.points {
        scene = scene.plane_disc(PlaneDisc {
            centre: *p,
            radius: target.radius,
            amplitude: 180.0,
        });
    }
    let px: Vec<u8> = render(&scene, rng)
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect_view(&FrameView::new(&px, W as usize, H as usize).unwrap())
        .unwrap()
}

/// The RMS distance between the calibrated camera's and the true camera's projections of
/// rays, px, over a 17 x 13 grid of the image (`covered`: only the grid points within
/// 40 px of a detected centre, where the calibration has data).
fn projection_error(a: &Camera, b: &Camera, covered: Option<&[Point2<f64>]>) -> f64 {
    let (mut ss, mut n) = (0.0, 0);
    for j in 0..=12 {
        for i in 0..=16 {
            let p = Point2::new(f64::from(i) * 79.9, f64::from(j) * 79.9);
            if let Some(c) = covered
                && !c.iter().any(|q| (q - p).norm() < 40.0)
            {
                continue;
            }
            let Ok(ray) = b.unproject(&p) else { continue };
            let Ok(q) = a.project(&nalgebra::Point3::from(ray)) else {
                continue;
            };
            ss += (q - p).norm_squared();
            n += 1;
        }
    }
    (ss / f64::from(n.max(1))).sqrt()
}

#[test]
fn rendered_views_calibrate_without_bias() {
    let cam = truth();
    let target = Target::circle_grid(7, 10, 25.0, 7.0).unwrap().dark(false);
    let mut rng = ChaCha8Rng::seed_from_u64(15_15);
    let poses: Vec<Isometry3<f64>> = (0..15).map(|_| pose(&mut rng)).collect();
    let spots: Vec<Vec<Spot>> = poses
        .iter()
        .map(|p| shoot(&cam, p, &target, 0.75, &mut rng))
        .collect();
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let config = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    let cal = calibrate(&refs, &target, [W, H], &config).unwrap();
    let mut naive_target = target.clone();
    naive_target.radius = 0.0;
    let naive = calibrate(&refs, &naive_target, [W, H], &config).unwrap();
    let used = cal.views.iter().filter(|v| v.used).count();
    let centres: Vec<Point2<f64>> = spots.iter().flatten().map(|s| s.centre).collect();
    let sd = cal.std();
    for (name, c) in [("bias-free", &cal), ("naive", &naive)] {
        let k = c.camera.intrinsics;
        let d = c.camera.distortion.to_opencv();
        let s = c.std();
        eprintln!(
            "{name}: rms {:.4} px, fx {:+.3} ({:+.1} sigma), fy {:+.3} ({:+.1}), cx {:+.3} ({:+.1}), cy {:+.3} ({:+.1}), k1 {:+.5} ({:+.1}), k2 {:+.5} ({:+.1}); projection error {:.4} px where there are data, {:.4} px over the whole image",
            c.rms_px,
            k.fu - 1100.0,
            (k.fu - 1100.0) / s[0],
            k.fv - 1100.0,
            (k.fv - 1100.0) / s[1],
            k.u0 - 641.3,
            (k.u0 - 641.3) / s[2],
            k.v0 - 478.2,
            (k.v0 - 478.2) / s[3],
            d[0] + 0.2,
            (d[0] + 0.2) / s[4],
            d[1] - 0.08,
            (d[1] - 0.08) / s[5],
            projection_error(&c.camera, &cam, Some(&centres)),
            projection_error(&c.camera, &cam, None),
        );
    }
    // Issue 15: every view used (>= 99 %), projection error against the true camera at
    // most 0.025 px, and the estimates within a few of their sigmas.
    assert_eq!(used, 15);
    // The 10 x 7 grid is symmetric under a half turn: each view's pose holds only up to
    // it, and says so.
    assert!(cal.views.iter().all(|v| v.ambiguous));
    // The centroid model (what OpenCV's calibrateCamera assumes) is far off its sigma.
    assert!((naive.camera.intrinsics.fu - 1100.0) / naive.std()[0] < -10.0);
    assert!(projection_error(&cal.camera, &cam, Some(&centres)) <= 0.025);
    let k = cal.camera.intrinsics;
    for (e, s) in [
        (k.fu - 1100.0, sd[0]),
        (k.fv - 1100.0, sd[1]),
        (k.u0 - 641.3, sd[2]),
        (k.v0 - 478.2, sd[3]),
    ] {
        assert!(e.abs() < 4.0 * s, "{e} vs sigma {s}");
    }
}

/// Issue 15's Monte Carlo on renders: `RENDER_TRIALS` (default 40) trials of 15 views, the
/// z-scores of fx, fy, cx, cy, k1, k2, held to |mean z| <= 0.5 and RMS z 0.8-1.25 (the
/// RMS of 40 unit normals lies in 0.78-1.22 with 95 %: 8 trials, the minimum,
/// give 0.52-1.48, too wide to tell). About 15 s per trial:
/// `cargo test --release -p spotcal-camera --test renders -- --ignored --nocapture`.
#[test]
#[ignore]
fn rendered_monte_carlo() {
    let trials: usize = std::env::var("RENDER_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let cam = truth();
    let target = Target::circle_grid(7, 10, 25.0, 7.0).unwrap().dark(false);
    let truth_p = [1100.0, 1100.0, 641.3, 478.2, -0.2, 0.08];
    let names = ["fx", "fy", "cx", "cy", "k1", "k2"];
    let mut z = vec![Vec::new(); 6];
    let (mut used, mut views, mut proj) = (0, 0, Vec::new());
    let mut rng = ChaCha8Rng::seed_from_u64(15_000);
    let config = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    for _ in 0..trials {
        let poses: Vec<Isometry3<f64>> = (0..15).map(|_| pose(&mut rng)).collect();
        let spots: Vec<Vec<Spot>> = poses
            .iter()
            .map(|p| {
                let noise = rng.random_range(0.5..1.0);
                shoot(&cam, p, &target, noise, &mut rng)
            })
            .collect();
        let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
        let cal = calibrate(&refs, &target, [W, H], &config).unwrap();
        used += cal.views.iter().filter(|v| v.used).count();
        views += 15;
        let centres: Vec<Point2<f64>> = spots.iter().flatten().map(|s| s.centre).collect();
        proj.push(projection_error(&cal.camera, &cam, Some(&centres)));
        let k = cal.camera.intrinsics;
        let d = cal.camera.distortion.to_opencv();
        let est = [k.fu, k.fv, k.u0, k.v0, d[0], d[1]];
        let sd = cal.std();
        for i in 0..6 {
            z[i].push((est[i] - truth_p[i]) / sd[i]);
        }
    }
    for i in 0..6 {
        let n = z[i].len() as f64;
        let mean = z[i].iter().sum::<f64>() / n;
        let rms = (z[i].iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        eprintln!(
            "renders, {trials} trials: {}: mean z {mean:+.2}, RMS z {rms:.2}",
            names[i]
        );
        assert!(mean.abs() <= 0.5, "{}: mean z {mean}", names[i]);
        assert!((0.8..=1.25).contains(&rms), "{}: RMS z {rms}", names[i]);
    }
    let mean_proj = proj.iter().sum::<f64>() / proj.len() as f64;
    eprintln!(
        "renders: {used} of {views} views used; mean projection error {mean_proj:.4} px where there are data"
    );
    assert!(used as f64 >= 0.99 * views as f64);
    assert!(mean_proj <= 0.025);
}

/// Issue 15 on renders: 5 % of the detected centres displaced by 2-20 px. At least 95 %
/// of them are flagged (left out by the identification's gate or as outliers of the fit)
/// and the intrinsics stay within 1.5 sigma of the clean solve.
#[test]
fn displaced_centres_on_renders_are_flagged() {
    let cam = truth();
    let target = Target::circle_grid(7, 10, 25.0, 7.0).unwrap().dark(false);
    let mut rng = ChaCha8Rng::seed_from_u64(1516);
    let poses: Vec<Isometry3<f64>> = (0..15).map(|_| pose(&mut rng)).collect();
    let clean: Vec<Vec<Spot>> = poses
        .iter()
        .map(|p| shoot(&cam, p, &target, 0.75, &mut rng))
        .collect();
    let mut dirty = clean.clone();
    let mut displaced: Vec<(usize, Point2<f64>)> = Vec::new();
    for (v, spots) in dirty.iter_mut().enumerate() {
        for s in spots.iter_mut() {
            if rng.random_range(0.0..1.0) < 0.05 {
                let len = rng.random_range(2.0..20.0);
                let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                s.centre += nalgebra::Vector2::new(len * angle.cos(), len * angle.sin());
                displaced.push((v, s.centre));
            }
        }
    }
    let config = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    let a_refs: Vec<&[Spot]> = clean.iter().map(Vec::as_slice).collect();
    let b_refs: Vec<&[Spot]> = dirty.iter().map(Vec::as_slice).collect();
    let a = calibrate(&a_refs, &target, [W, H], &config).unwrap();
    let b = calibrate(&b_refs, &target, [W, H], &config).unwrap();
    // A displaced centre is flagged when the fit did not use it: the identification's
    // gate left it out (it is not among the view's identified circles) or the fit
    // called it an outlier.
    let in_fit = |v: usize, at: &Point2<f64>| {
        let view = &b.views[v];
        view.identified
            .iter()
            .zip(&view.centres)
            .any(|(i, c)| !view.outliers.contains(i) && (c - at).norm() < 1e-9)
    };
    let flagged = displaced.iter().filter(|(v, at)| !in_fit(*v, at)).count();
    let gated = displaced
        .iter()
        .filter(|(v, at)| !b.views[*v].centres.iter().any(|c| (c - at).norm() < 1e-9))
        .count();
    let (ka, kb) = (a.camera.intrinsics, b.camera.intrinsics);
    let (da, db) = (
        a.camera.distortion.to_opencv(),
        b.camera.distortion.to_opencv(),
    );
    let ea = [ka.fu, ka.fv, ka.u0, ka.v0, da[0], da[1]];
    let eb = [kb.fu, kb.fv, kb.u0, kb.v0, db[0], db[1]];
    let sd = a.std();
    let moved: Vec<f64> = (0..6).map(|i| (eb[i] - ea[i]) / sd[i]).collect();
    let used = b.views.iter().filter(|v| v.used).count();
    let outliers: usize = b.views.iter().map(|v| v.outliers.len()).sum();
    // No centre that was not displaced is called an outlier.
    let false_flags = b
        .views
        .iter()
        .enumerate()
        .flat_map(|(v, view)| {
            view.identified
                .iter()
                .zip(&view.centres)
                .filter(|(i, _)| view.outliers.contains(i))
                .map(move |(_, c)| (v, *c))
        })
        .filter(|(v, c)| {
            !displaced
                .iter()
                .any(|(w, at)| w == v && (at - c).norm() < 1e-9)
        })
        .count();
    eprintln!(
        "renders: {} displaced, {flagged} flagged ({gated} by the identification's gate, {outliers} outliers of the fit); {used} views used; moved {moved:.2?} sigma",
        displaced.len()
    );
    assert_eq!(used, 15);
    assert!(flagged as f64 >= 0.95 * displaced.len() as f64);
    assert_eq!(false_flags, 0);
    assert!(moved.iter().all(|m| m.abs() <= 1.5), "{moved:?}");
}
