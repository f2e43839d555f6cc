//! `spotcal handeye --setup eye-in-hand --target --intrinsics --robot-poses IMAGE...` and
//! `--plan` against the contract, on rendered images (`spotcal-render`, exact plane
//! discs) of an asymmetric grid seen by a camera on the hand.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use rand::RngExt;
use serde_json::json as j;
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use spotcal::io;
use spotcal::render::{PlaneDisc, SpotScene, render, to_gray8};

mod common;
use common::{assert_bad_input, json, spotcal};

const W: u32 = 640;
const H: u32 = 480;

fn camera() -> Camera {
    Camera::new(
        Intrinsics::new(620.0, 620.0, 0.0, 321.5, 238.0).unwrap(),
        Distortion::from_opencv(&[-0.1, 0.02, 0.0, 0.0, 0.0]).unwrap(),
    )
    .with_image_size(W, H)
}

fn ee_from_camera() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(35.0, -20.0, 60.0),
        Vector3::new(0.05, -0.1, 1.2),
    )
}

fn base_from_target() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(650.0, 40.0, -30.0),
        Vector3::new(0.1, 3.05, 0.2),
    )
}

/// A folder with `n` views (view-1.png ...), one blank image (blank.png), the target,
/// the intrinsics and the robot poses (the blank one's too); returns it and the images.
fn dataset(name: &str, n: usize) -> (PathBuf, Vec<String>) {
    let d = std::env::temp_dir().join(format!("spotcal-he-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let target = spotcal::camera::Target::asymmetric_circle_grid(9, 5, 36.0, 6.5).unwrap();
    let c = target
        .points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::new(p.x, p.y, 0.0))
        / target.points.len() as f64;
    let mut rng = spotcal_testkit::rng(1616);
    let mut robot = Vec::new();
    let mut images = Vec::new();
    for i in 0..n {
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt: f64 = rng.random_range(10.0f64..40.0).to_radians();
        let roll: f64 = rng.random_range(-0.6..0.6);
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt)
            * UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
        let b = Isometry3::from_parts(
            Translation3::from(Vector3::new(0.0, 0.0, rng.random_range(380.0..460.0)) - r * c),
            r,
        );
        let m = b.rotation.to_rotation_matrix().into_inner();
        let g = camera().intrinsics.matrix()
            * Matrix3::from_columns(&[
                m.column(0).into_owned(),
                m.column(1).into_owned(),
                b.translation.vector,
            ]);
        let mut scene = SpotScene::new(W, H)
            .image_from_plane(g)
            .lens(camera())
            .background(40.0)
            .blur_sigma(0.9)
            .noise_sigma(1.0)
            .supersample(8);
        for p in &target.points {
            scene = scene.plane_disc(PlaneDisc {
                centre: *p,
                radius: target.radius,
                amplitude: 170.0,
            });
        }
        // Dark circles on white: the negative of the bright render.
        let px: Vec<f64> = render(&scene, &mut rng)
            .unwrap()
            .iter()
            .map(|v| 255.0 - v)
            .collect();
        let name = format!("view-{i}.png");
        to_gray8(&px, W, H).unwrap().save(d.join(&name)).unwrap();
        robot.push((
            name.clone(),
            base_from_target() * b.inverse() * ee_from_camera().inverse(),
        ));
        images.push(d.join(&name).display().to_string());
    }
    to_gray8(&vec![215.0; (W * H) as usize], W, H)
        .unwrap()
        .save(d.join("blank.png"))
        .unwrap();
    robot.push(("blank.png".into(), Isometry3::identity()));
    let w = |f: &str, v: &serde_json::Value| std::fs::write(d.join(f), v.to_string()).unwrap();
    w("robot_poses.json", &io::robot_poses_json(&robot));
    w("intrinsics.json", &io::intrinsics_json(&camera()));
    w(
        "target.json",
        &j!({"kind": "asymmetric-circle-grid", "rows": 9, "cols": 5, "pitch": 36.0,
             "radius": 6.5, "polarity": "dark"}),
    );
    (d, images)
}

fn args<'a>(d: &'a Path, images: &'a [String]) -> Vec<String> {
    let mut a: Vec<String> = [
        "handeye",
        "--setup",
        "eye-in-hand",
        "--target",
        &d.join("target.json").display().to_string(),
        "--intrinsics",
        &d.join("intrinsics.json").display().to_string(),
        "--robot-poses",
        &d.join("robot_poses.json").display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(images.iter().cloned());
    a
}

fn iso(v: &serde_json::Value) -> Isometry3<f64> {
    let r: Vec<Vec<f64>> = serde_json::from_value(v["rotation"].clone()).unwrap();
    let t: Vec<f64> = serde_json::from_value(v["translation"].clone()).unwrap();
    let m = Matrix3::from_fn(|i, k| r[i][k]);
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_matrix(&m),
    )
}

#[test]
fn calibrates_from_images_and_reports_every_view() {
    let (d, mut images) = dataset("images", 8);
    images.push(d.join("blank.png").display().to_string());
    let a = args(&d, &images);
    let argv: Vec<&str> = a.iter().map(String::as_str).collect();
    let v = json(&spotcal(&argv));
    assert_eq!(v["setup"], "eye-in-hand");
    let x = iso(&v["ee_from_camera"]);
    let e = ee_from_camera().inverse() * x;
    assert!(e.rotation.angle() < 2e-4, "{}", e.rotation.angle());
    assert!(
        e.translation.vector.norm() < 0.1,
        "{}",
        e.translation.vector.norm()
    );
    // Within 5 reported sigmas, per translation axis.
    for k in 0..3 {
        let s = v["std"]["ee_from_camera"]["translation"][k]
            .as_f64()
            .unwrap();
        assert!(s > 0.0);
        assert!(
            e.translation.vector[k].abs() < 5.0 * s,
            "axis {k}: {} vs sigma {s}",
            e.translation.vector[k]
        );
    }
    assert!(v["base_from_target"]["rotation"].is_array());
    assert!(v["rms"]["px"].as_f64().unwrap() < 0.05);
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 9);
    for view in &views[..8] {
        assert_eq!(view["used"], true, "{view}");
        assert_eq!(view["points"], 45);
        assert!(view["camera_from_target"]["rotation"].is_array());
        assert!(view["rms_px"].as_f64().unwrap() < 0.05);
    }
    assert_eq!(views[8]["used"], false);
    assert!(
        views[8]["reason"]
            .as_str()
            .unwrap()
            .contains("target not found"),
        "{}",
        views[8]
    );
    assert!(
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("kept out"))
    );
}

#[test]
fn an_image_without_a_robot_pose_is_bad_input() {
    let (d, mut images) = dataset("nopose", 3);
    let stray = d.join("stray.png");
    std::fs::copy(&images[0], &stray).unwrap();
    images.push(stray.display().to_string());
    let a = args(&d, &images);
    let argv: Vec<&str> = a.iter().map(String::as_str).collect();
    assert_bad_input(&spotcal(&argv), "no pose for image stray.png");
}

#[test]
fn the_plan_scales_with_noise_and_poses_and_warns_about_blind_ones() {
    let (d, _) = dataset("plan", 8);
    let robot = io::read_robot_poses(&d.join("robot_poses.json")).unwrap();
    let plan = |n: usize, sigma: f64| {
        let p = d.join(format!("plan-{n}-{sigma}.json"));
        let poses: Vec<serde_json::Value> = robot[..n]
            .iter()
            .map(|(_, a)| j!({"base_from_ee": io::rigid_json(a)}))
            .collect();
        std::fs::write(
            &p,
            j!({"poses": poses, "ee_from_camera": io::rigid_json(&ee_from_camera()),
                "base_from_target": io::rigid_json(&base_from_target()), "pixel_sigma": sigma})
            .to_string(),
        )
        .unwrap();
        let out = spotcal(&[
            "handeye",
            "--setup",
            "eye-in-hand",
            "--plan",
            &p.display().to_string(),
            "--target",
            &d.join("target.json").display().to_string(),
            "--intrinsics",
            &d.join("intrinsics.json").display().to_string(),
        ]);
        json(&out)
    };
    let full = plan(8, 0.02);
    assert_eq!(full["visible"], j!([45, 45, 45, 45, 45, 45, 45, 45]));
    let s = |v: &serde_json::Value, k: usize| {
        v["predicted_std"]["ee_from_camera"]["translation"][k]
            .as_f64()
            .unwrap()
    };
    // Linear in the pixel noise; fewer poses, larger sigma.
    let double = plan(8, 0.04);
    let few = plan(3, 0.02);
    for k in 0..3 {
        assert!((s(&double, k) / s(&full, k) - 2.0).abs() < 1e-6);
        assert!(s(&few, k) > s(&full, k));
    }
    assert!(
        few["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("pose"))
    );
    // The blank pose's plan entry (the identity) sees nothing: left out, with a warning.
    let p = d.join("plan-blank.json");
    let mut poses: Vec<serde_json::Value> = robot[..8]
        .iter()
        .map(|(_, a)| j!({"base_from_ee": io::rigid_json(a)}))
        .collect();
    poses.push(j!({"base_from_ee": io::rigid_json(&Isometry3::identity())}));
    std::fs::write(
        &p,
        j!({"poses": poses, "ee_from_camera": io::rigid_json(&ee_from_camera()),
            "base_from_target": io::rigid_json(&base_from_target())})
        .to_string(),
    )
    .unwrap();
    let v = json(&spotcal(&[
        "handeye",
        "--setup",
        "eye-in-hand",
        "--plan",
        &p.display().to_string(),
        "--target",
        &d.join("target.json").display().to_string(),
        "--intrinsics",
        &d.join("intrinsics.json").display().to_string(),
    ]));
    assert_eq!(v["visible"][8], 0);
    assert!(
        v["warnings"][0]
            .as_str()
            .unwrap()
            .contains("planned pose 8")
    );
}

#[test]
fn too_few_usable_images_or_a_wrong_size_is_bad_input() {
    let (d, mut images) = dataset("few", 2);
    images.push(d.join("blank.png").display().to_string());
    let a = args(&d, &images);
    let argv: Vec<&str> = a.iter().map(String::as_str).collect();
    let out = spotcal(&argv);
    assert_bad_input(&out, "fewer than 3 usable images of 3");
    // The reason names the image that failed.
    assert!(String::from_utf8_lossy(&out.stderr).contains("image 2: target not found"));

    let small = d.join("small.png");
    to_gray8(&vec![215.0; 100 * 80], 100, 80)
        .unwrap()
        .save(&small)
        .unwrap();
    let mut robot = io::read_robot_poses(&d.join("robot_poses.json")).unwrap();
    robot.push(("small.png".into(), Isometry3::identity()));
    std::fs::write(
        d.join("robot_poses.json"),
        io::robot_poses_json(&robot).to_string(),
    )
    .unwrap();
    let a = args(&d, &[small.display().to_string()]);
    let argv: Vec<&str> = a.iter().map(String::as_str).collect();
    assert_bad_input(&spotcal(&argv), "the intrinsics are for 640 x 480");
}
