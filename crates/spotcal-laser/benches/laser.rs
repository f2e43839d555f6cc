#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `laser/calibrate_90`: the full calibration (design checks, closed form, plane-first
//! starts, robust refinement, rejection, covariance) on 90 samples of the paper's
//! protocol (9 orientations x 10) at 0.5 px; `laser/closed_form_90`: the paper's closed
//! form alone.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point2, Point3, Translation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::rotation::EulerZyx;
use spotcal_laser::design::validate_design;
use spotcal_laser::{
    Beam, CalibrationConfig, LaserParams, OriginAxis, PosePlan, Sample, WorkPlane, calibrate,
    plan_poses,
};

fn scene() -> (Camera, Vec<Sample>) {
    let cam = Camera::new(
        Intrinsics::new(543.0, 543.0, 0.05 * 543.0, 320.0, 240.0).unwrap(),
        Distortion::none(),
    )
    .with_image_size(640, 480);
    let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
    let bfc = Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
    let u = Beam::direction_from_spherical(21.80f64.to_radians(), 53.39f64.to_radians());
    let beam = Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X).unwrap();
    let plane = WorkPlane::new(Vector3::new(0.03, -0.04, 1.0), 550.0).unwrap();
    let truth = LaserParams::new(bfc, plane, beam);
    let mut rng = ChaCha8Rng::seed_from_u64(90);
    let poses = plan_poses(&cam, &truth, &PosePlan::default().orientations(9), &mut rng).unwrap();
    let n = Normal::new(0.0, 0.5).unwrap();
    let s = poses
        .iter()
        .map(|q| {
            let p = truth.predict(&cam, q).unwrap();
            Sample::new(
                *q,
                Point2::new(p.x + n.sample(&mut rng), p.y + n.sample(&mut rng)),
            )
        })
        .collect();
    (cam, s)
}

fn bench(c: &mut Criterion) {
    let (cam, s) = scene();
    let cfg = CalibrationConfig::default();
    c.bench_function("laser/calibrate_90", |b| {
        b.iter(|| calibrate(&cam, &s, &cfg).unwrap())
    });
    let d = validate_design(&s).unwrap();
    c.bench_function("laser/closed_form_90", |b| {
        b.iter(|| spotcal_laser::closed_form::closed_form(&cam, &s, &d).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
