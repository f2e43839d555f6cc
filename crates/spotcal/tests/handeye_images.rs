//! Hand-eye from images (`spotcal::handeye_images`) on renders: eye-in-hand with an
//! asymmetric grid, eye-to-hand with a symmetric one (its half turn resolved from the
//! robot's motion), and a view with a wrong robot pose kept out.
//!
//! The images come from `spotcal-render`, whose plane discs are exact (they agree with
//! the independent `spotcal_testkit::exact_render` to 1e-5 DN, testkit's
//! `renderers_agree`) and far faster: these tests took 230 s on `exact_render`'s images,
//! 0.7 s on these.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::{Rng, RngExt};
use spotcal::camera::Target;
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use spotcal::handeye_images::{
    ImageView, ImagesCalibration, ImagesConfig, Plan, Setup, calibrate_from_images, predict,
};
use spotcal::render::{PlaneDisc, SpotScene, render};
use spotcal::spots::{Detector, DetectorConfig, FrameView, Polarity, Spot};

const W: usize = 640;
const H: usize = 480;

fn camera() -> Camera {
    Camera::new(
        Intrinsics::new(620.0, 620.0, 0.0, 321.5, 238.0).unwrap(),
        Distortion::none(),
    )
    .with_image_size(W as u32, H as u32)
}

/// A view of the target's centre from 380-480 mm, tilted 10-40 degrees about a random
/// in-plane axis, rolled +-0.6 rad.
fn view_pose<R: Rng>(rng: &mut R, target: &Target) -> Isometry3<f64> {
    let n = target.points.len() as f64;
    let c = target
        .points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::new(p.x, p.y, 0.0))
        / n;
    let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let tilt: f64 = rng.random_range(10.0f64..40.0).to_radians();
    let roll: f64 = rng.random_range(-0.6..0.6);
    let r = UnitQuaternion::from_scaled_axis(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt)
        * UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
    let shift = Vector3::new(
        rng.random_range(-15.0..15.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(380.0..480.0),
    );
    Isometry3::from_parts(Translation3::from(shift - r * c), r)
}

/// The spots of the target rendered at `pose` (dark discs on white for a dark target),
/// 1 DN of noise, 8-bit.
fn spots<R: Rng>(rng: &mut R, target: &Target, pose: &Isometry3<f64>) -> Vec<Spot> {
    let m = pose.rotation.to_rotation_matrix().into_inner();
    let g = camera().intrinsics.matrix()
        * Matrix3::from_columns(&[
            m.column(0).into_owned(),
            m.column(1).into_owned(),
            pose.translation.vector,
        ]);
    // Bright discs; a dark target's image is their negative (dark on 215 DN).
    let (background, amplitude) = (40.0, 170.0);
    let mut scene = SpotScene::new(W as u32, H as u32)
        .image_from_plane(g)
        .background(background)
        .blur_sigma(0.9)
        .noise_sigma(1.0)
        .supersample(8);
    for p in &target.points {
        scene = scene.plane_disc(PlaneDisc {
            centre: *p,
            radius: target.radius,
            amplitude,
        });
    }
    let px: Vec<u8> = render(&scene, rng)
        .unwrap()
        .iter()
        .map(|&v| if target.dark { 255 - v as u8 } else { v as u8 })
        .collect();
    let polarity = if target.dark {
        Polarity::Dark
    } else {
        Polarity::Bright
    };
    let det = Detector::new(DetectorConfig::default().polarity(polarity)).unwrap();
    det.detect_view(&FrameView::new(&px, W, H).unwrap())
        .unwrap()
}

fn errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let e = a.inverse() * b;
    (e.rotation.angle(), e.translation.vector.norm())
}

struct Scene {
    setup: Setup,
    first: Isometry3<f64>,
    second: Isometry3<f64>,
    robot: Vec<Isometry3<f64>>,
    spots: Vec<Vec<Spot>>,
}

/// `n` views: the camera's pose of the target drawn, the robot's pose following from
/// the true transforms.
fn scene(setup: Setup, target: &Target, n: usize, seed: u64) -> Scene {
    let mut rng = spotcal_testkit::rng(seed);
    let first = match setup {
        // ee_from_camera: a camera 60 mm out along the flange, looking along it.
        Setup::EyeInHand => Isometry3::new(
            Vector3::new(35.0, -20.0, 60.0),
            Vector3::new(0.05, -0.1, 1.2),
        ),
        // camera_from_base.
        _ => Isometry3::new(
            Vector3::new(-120.0, 80.0, 900.0),
            Vector3::new(2.9, 0.2, -0.3),
        ),
    };
    let second = match setup {
        // base_from_target.
        Setup::EyeInHand => Isometry3::new(
            Vector3::new(650.0, 40.0, -30.0),
            Vector3::new(0.1, 3.05, 0.2),
        ),
        // ee_from_target.
        _ => Isometry3::new(
            Vector3::new(20.0, -35.0, 110.0),
            Vector3::new(0.3, -0.2, 0.7),
        ),
    };
    let mut robot = Vec::new();
    let mut all = Vec::new();
    for _ in 0..n {
        let b = view_pose(&mut rng, target);
        let a = match setup {
            Setup::EyeInHand => second * b.inverse() * first.inverse(),
            _ => first.inverse() * b * second.inverse(),
        };
        robot.push(a);
        all.push(spots(&mut rng, target, &b));
    }
    Scene {
        setup,
        first,
        second,
        robot,
        spots: all,
    }
}

fn run(s: &Scene, target: &Target) -> ImagesCalibration {
    let images: Vec<ImageView<'_>> = s
        .spots
        .iter()
        .zip(&s.robot)
        .map(|(sp, a)| ImageView {
            spots: sp,
            base_from_ee: *a,
        })
        .collect();
    calibrate_from_images(
        s.setup,
        &camera(),
        target,
        &images,
        &ImagesConfig::default(),
    )
    .unwrap()
}

/// Error against the truth in units of the reported sigma, per transform: the largest
/// component's |z| over rotation and translation.
fn worst_z(
    cal: &ImagesCalibration,
    truth_first: &Isometry3<f64>,
    truth_second: &Isometry3<f64>,
) -> f64 {
    let std = cal.std();
    let mut worst: f64 = 0.0;
    for (k, (est, truth)) in [(cal.first, truth_first), (cal.second, truth_second)]
        .iter()
        .enumerate()
    {
        // The covariance's coordinates: the rotation's right increment, the translation
        // vector's own change.
        let d = truth.inverse() * est;
        let w = d.rotation.scaled_axis();
        let v = est.translation.vector - truth.translation.vector;
        for i in 0..3 {
            worst = worst
                .max((w[i] / std[2 * k][i]).abs())
                .max((v[i] / std[2 * k + 1][i]).abs());
        }
    }
    worst
}

#[test]
fn eye_in_hand_from_images_of_an_asymmetric_grid() {
    let target = Target::asymmetric_circle_grid(9, 5, 36.0, 6.5).unwrap();
    let s = scene(Setup::EyeInHand, &target, 12, 160);
    let cal = run(&s, &target);
    assert!(cal.converged);
    assert_eq!(
        cal.views.iter().filter(|v| v.used).count(),
        12,
        "{:?}",
        cal.views
    );
    let (r, t) = errors(&s.first, &cal.first);
    // 1 DN on 170 DN discs, 540 centres: measured 7e-6 rad and 0.001 mm.
    assert!(
        r < 2e-4 && t < 0.05,
        "ee_from_camera off by {r} rad, {t} mm"
    );
    let z = worst_z(&cal, &s.first, &s.second);
    eprintln!(
        "eye-in-hand: {r:.2e} rad, {t:.3} mm; worst |z| {z:.2}; variance factor {:.2}",
        cal.variance_factor
    );
    assert!(z < 4.5, "an error beyond 4.5 reported sigmas: {z}");
    assert!(
        (0.5..2.0).contains(&cal.variance_factor),
        "{}",
        cal.variance_factor
    );
    for v in &cal.views {
        assert!(v.rms_px.unwrap() < 0.1, "{v:?}");
    }
    // The planning aid at the true transforms, with the detector's RMS centre sigma,
    // predicts the reported sigmas.
    let cfg = spotcal::camera::CalibrationConfig::default();
    let sig: Vec<f64> = s
        .spots
        .iter()
        .flat_map(|sp| {
            spotcal::camera::identify_view(sp, &target, &cfg)
                .unwrap()
                .sigmas
        })
        .collect();
    let rms_sigma = (sig.iter().map(|x| x * x).sum::<f64>() / sig.len() as f64).sqrt();
    let plan = Plan::new(s.robot.clone(), s.first, s.second, rms_sigma);
    let p = predict(
        Setup::EyeInHand,
        &camera(),
        &target,
        &plan,
        &Default::default(),
    )
    .unwrap();
    let (ps, cs) = (p.std(), cal.std());
    for b in 0..4 {
        for k in 0..3 {
            let ratio = ps[b][k] / cs[b][k];
            assert!(
                (0.75..1.33).contains(&ratio),
                "block {b} axis {k}: predicted / reported {ratio}"
            );
        }
    }
    assert!(p.visible.iter().all(|&n| n == 45));
}

#[test]
fn eye_to_hand_with_a_symmetric_grid_resolves_the_half_turn() {
    let target = Target::circle_grid(6, 8, 30.0, 8.0).unwrap();
    let s = scene(Setup::EyeToHand, &target, 8, 161);
    let cal = run(&s, &target);
    assert!(cal.views.iter().any(|v| v.ambiguous));
    assert_eq!(
        cal.views.iter().filter(|v| v.used).count(),
        8,
        "{:?}",
        cal.views
    );
    // The camera's pose in the base does not depend on which symmetric frame the
    // target got.
    let (r, t) = errors(&s.first, &cal.first);
    assert!(
        r < 2e-3 && t < 1.0,
        "camera_from_base off by {r} rad, {t} mm"
    );
    for v in &cal.views {
        assert!(v.rms_px.unwrap() < 0.1, "{v:?}");
    }
}

#[test]
fn a_wrong_robot_pose_is_kept_out_and_named() {
    let target = Target::asymmetric_circle_grid(9, 5, 36.0, 6.5).unwrap();
    let mut s = scene(Setup::EyeInHand, &target, 8, 162);
    // The fifth image's robot pose is off by 2 degrees about z.
    s.robot[4] *= UnitQuaternion::from_scaled_axis(Vector3::z() * 2f64.to_radians());
    let cal = run(&s, &target);
    assert!(!cal.views[4].used);
    assert!(
        cal.views[4]
            .reason
            .as_deref()
            .unwrap()
            .contains("disagrees"),
        "{:?}",
        cal.views[4]
    );
    assert_eq!(cal.views.iter().filter(|v| v.used).count(), 7);
    assert!(cal.views[4].rms_px.unwrap() > 1.0);
    let (r, t) = errors(&s.first, &cal.first);
    assert!(
        r < 1.5e-3 && t < 0.5,
        "ee_from_camera off by {r} rad, {t} mm"
    );
    assert!(cal.warnings.iter().any(|w| w.contains("kept out")));
}
