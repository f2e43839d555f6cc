//! Laser eye-to-hand-workspace calibration (Hu & Chang 2012): plan poses, predict how well
//! they will determine the 13 parameters, simulate the spots, calibrate.
//!
//! `cargo run --release -p spotcal --example laser_calibration`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal::geometry::nalgebra::{Isometry3, Point3, Translation3, Vector3};
use spotcal::geometry::rotation::EulerZyx;
use spotcal::laser::{
    Beam, CalibrationConfig, LaserParams, OriginAxis, PosePlan, Sample, WorkPlane, calibrate,
    plan_poses, plan_precision,
};
use spotcal::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let camera = Camera::new(
        Intrinsics::new(543.0, 543.0, 27.15, 320.0, 240.0)?,
        Distortion::none(),
    )
    .with_image_size(640, 480);
    // What we expect (a rough guess is enough to plan).
    let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
    let base_from_camera = Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
    let u = Beam::direction_from_spherical(21.8f64.to_radians(), 53.39f64.to_radians());
    let truth = LaserParams::new(
        base_from_camera,
        WorkPlane::new(Vector3::new(0.02, -0.03, 1.0), 550.0)?,
        Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X)?,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let poses = plan_poses(
        &camera,
        &truth,
        &PosePlan::default().orientations(6),
        &mut rng,
    )?;
    let plan = plan_precision(&camera, &truth, &poses, 0.5)?;
    println!(
        "planned: T std {:?} mm at 0.5 px",
        plan.std.base_from_camera_translation
    );
    // The "measurements": the model's own pixels, slightly disturbed.
    let samples: Vec<Sample> = poses
        .iter()
        .enumerate()
        .map(|(k, q)| {
            let p = truth.predict(&camera, q).unwrap_or(Point2::origin());
            Sample::new(
                *q,
                Point2::new(
                    p.x + 0.4 * (k as f64).sin(),
                    p.y + 0.4 * (k as f64 * 0.7).cos(),
                ),
            )
        })
        .collect();
    let cal = calibrate(&camera, &samples, &CalibrationConfig::default())?;
    let t = cal.params.base_from_camera.translation.vector;
    println!(
        "T = ({:.2}, {:.2}, {:.2}) mm +- {:?}, rms {:.3} px, outliers {:?}",
        t.x, t.y, t.z, cal.std.base_from_camera_translation, cal.rms_px, cal.outliers
    );
    Ok(())
}
