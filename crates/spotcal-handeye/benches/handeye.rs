#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `handeye/axyb_10`: Dornaika-Horaud closed form + pose-residual refinement (with
//! variance-component weighting and covariance) on 10 noise-free poses (until issue 11
//! this was `laser/handeye_10`).
//!
//! `handeye/pixels_15x45`: the maximum-likelihood refinement on the pixels
//! (`axyb::refine_pixels`, a caller's projection, central-difference Jacobian) of 15
//! views of 45 points, from a start 1 mm / 0.5 degree off; `handeye/reprojection_15x45`
//! is the same problem by `refine_reprojection` (pinhole points, analytic Jacobian), the
//! baseline of the ratio.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point2, Point3, Rotation3, Translation3, Vector3};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::rotation::EulerZyx;
use spotcal_handeye::axyb::{PixelObservation, TargetProjection};
use spotcal_handeye::{HandEyeConfig, HandEyePose};
use spotcal_handeye::{HandEyeTransforms, ReprojectionConfig, ReprojectionView};

fn handeye_poses() -> Vec<HandEyePose> {
    let y = Isometry3::from_parts(
        Translation3::new(100.0, -50.0, 800.0),
        Rotation3::new(Vector3::new(0.3, -2.0, 0.5)).into(),
    );
    let x = Isometry3::from_parts(
        Translation3::new(50.0, -20.0, 70.0),
        EulerZyx::from_degrees(-10.0, -20.0, -45.0)
            .to_rotation()
            .into(),
    );
    (0..10)
        .map(|k| {
            let k = k as f64;
            let b = Isometry3::from_parts(
                Translation3::new(300.0 + 20.0 * k.sin(), 40.0 * k.cos(), 200.0 + 5.0 * k),
                Rotation3::new(Vector3::new(0.2 * k.sin(), 0.25 * (1.3 * k).cos(), 0.1 * k)).into(),
            );
            HandEyePose::new(b, y * b * x)
        })
        .collect()
}

struct Points<'a> {
    camera: &'a Camera,
    points: &'a [Point3<f64>],
}

impl TargetProjection for Points<'_> {
    fn project(&self, camera_from_target: &Isometry3<f64>, point: usize) -> Option<Point2<f64>> {
        self.camera
            .project(&(camera_from_target * self.points[point]))
            .ok()
    }
}

fn bench(c: &mut Criterion) {
    let camera = Camera::new(
        Intrinsics::new(1100.0, 1100.0, 0.0, 640.0, 480.0).unwrap(),
        Distortion::none(),
    );
    let points: Vec<Point3<f64>> = (0..45)
        .map(|k| {
            Point3::new(
                36.0 * (k % 5) as f64 + 18.0 * ((k / 5) % 2) as f64,
                18.0 * (k / 5) as f64,
                0.0,
            )
        })
        .collect();
    let y = Isometry3::new(
        Vector3::new(-80.0, 60.0, 700.0),
        Vector3::new(2.9, 0.2, -0.3),
    );
    let x = Isometry3::new(
        Vector3::new(20.0, -35.0, 110.0),
        Vector3::new(0.3, -0.2, 0.7),
    );
    let robot: Vec<Isometry3<f64>> = (0..15)
        .map(|k| {
            let k = k as f64;
            Isometry3::new(
                Vector3::new(20.0 * k.sin(), 30.0 * k.cos(), 10.0 * (0.7 * k).sin()),
                Vector3::new(0.3 * k.sin(), 0.3 * (1.3 * k).cos(), 0.2 * (0.5 * k).sin()),
            )
        })
        .collect();
    let proj = Points {
        camera: &camera,
        points: &points,
    };
    let mut obs = Vec::new();
    let mut views = Vec::new();
    for (i, a) in robot.iter().enumerate() {
        let b = y * a * x;
        let pixels: Vec<Option<Point2<f64>>> =
            (0..points.len()).map(|k| proj.project(&b, k)).collect();
        for (k, p) in pixels.iter().enumerate() {
            obs.push(PixelObservation {
                view: i,
                point: k,
                pixel: p.unwrap(),
                sigma: 0.05,
            });
        }
        views.push(ReprojectionView::new(*a, pixels));
    }
    let start = HandEyeTransforms::new(
        y * Isometry3::new(Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 0.0087, 0.0)),
        x * Isometry3::new(Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.0087, 0.0, 0.0)),
    );
    let hc = HandEyeConfig::default();
    c.bench_function("handeye/pixels_15x45", |b| {
        b.iter(|| spotcal_handeye::axyb::refine_pixels(&proj, &robot, &obs, &start, &hc).unwrap())
    });
    let rc = ReprojectionConfig::default();
    c.bench_function("handeye/reprojection_15x45", |b| {
        b.iter(|| {
            spotcal_handeye::refine_reprojection(&camera, &points, &views, &start, &rc).unwrap()
        })
    });

    let he = handeye_poses();
    let hc = HandEyeConfig::default();
    c.bench_function("handeye/axyb_10", |b| {
        b.iter(|| spotcal_handeye::calibrate(&he, &hc).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
