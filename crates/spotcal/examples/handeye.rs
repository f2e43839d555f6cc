//! Robot-world-hand-eye calibration AX = YB (Dornaika & Horaud 1998) from robot poses and
//! camera poses of a target carried by the hand.
//!
//! `cargo run --release -p spotcal --example handeye`

use spotcal::geometry::nalgebra::{Isometry3, Rotation3, Translation3, Vector3};
use spotcal::handeye::{HandEyeConfig, HandEyePose, calibrate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let camera_from_base = Isometry3::from_parts(
        Translation3::new(100.0, -50.0, 800.0),
        Rotation3::new(Vector3::new(0.3, -2.0, 0.5)).into(),
    );
    let ee_from_target = Isometry3::from_parts(
        Translation3::new(50.0, -20.0, 70.0),
        Rotation3::new(Vector3::new(-0.2, 0.1, 0.7)).into(),
    );
    let poses: Vec<HandEyePose> = (0..8)
        .map(|k| {
            let k = k as f64;
            let base_from_ee = Isometry3::from_parts(
                Translation3::new(300.0 + 30.0 * k.sin(), 40.0 * k.cos(), 200.0 + 8.0 * k),
                Rotation3::new(Vector3::new(
                    0.3 * k.sin(),
                    0.25 * (1.3 * k).cos(),
                    0.15 * k,
                ))
                .into(),
            );
            HandEyePose::new(
                base_from_ee,
                camera_from_base * base_from_ee * ee_from_target,
            )
        })
        .collect();
    let cal = calibrate(&poses, &HandEyeConfig::default())?;
    println!(
        "ee_from_target translation {:?} (true {:?})",
        cal.ee_from_target.translation.vector.as_slice(),
        ee_from_target.translation.vector.as_slice()
    );
    println!(
        "rms: {:.2e} rad, {:.2e} mm",
        cal.rms.rotation_rad, cal.rms.translation
    );
    Ok(())
}
