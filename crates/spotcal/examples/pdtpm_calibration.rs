//! PDTPM kinematics and kinematic calibration: IK, both DK assembly modes, then
//! calibration from readings and measured poses, and the DK accuracy it buys.
//!
//! `cargo run --release -p spotcal --example pdtpm_calibration`

use spotcal::kinematics::calibration::{CalibrationConfig, Measurement, calibrate};
use spotcal::kinematics::{Geometry, PlanarPose, direct, direct_nearest, inverse, nominal};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let nominal = nominal();
    let pose = PlanarPose::new(12.5, 701.0, 0.1)?;
    let j = inverse(&nominal, &pose)?;
    println!("IK readings {:?}", j.readings);
    for s in direct(&nominal, &j.readings)? {
        println!(
            "DK {:?}: ({:.4}, {:.4}, {:.5})",
            s.mode, s.pose.a, s.pose.b, s.pose.phi
        );
    }
    // A robot whose scale and offset of leg 2 differ from the nominal.
    let mut p = nominal.params();
    p[8 + 6] *= 1.004;
    p[8 + 7] += 0.4;
    let truth = Geometry::from_params(&p)?;
    let data: Vec<Measurement> = (0..30)
        .map(|k| {
            let k = k as f64;
            let q = PlanarPose::new(
                50.0 * k.sin(),
                700.0 + 50.0 * (0.7 * k).cos(),
                0.3 * (1.3 * k).sin(),
            )?;
            Ok(Measurement::new(
                inverse(&truth, &q)?.readings.map(f64::round),
                q,
            ))
        })
        .collect::<Result<_, Box<dyn std::error::Error>>>()?;
    let cal = calibrate(&nominal, &data, &CalibrationConfig::default())?;
    let m = inverse(&truth, &pose)?.readings;
    let before = direct_nearest(&nominal, &m, &pose)?.ok_or("unreachable")?;
    let after = direct_nearest(&cal.geometry, &m, &pose)?.ok_or("unreachable")?;
    println!(
        "{} parameters identified; DK error at the test pose {:.4} mm -> {:.5} mm",
        cal.identifiability.rank,
        (before.a - pose.a).hypot(before.b - pose.b),
        (after.a - pose.a).hypot(after.b - pose.b)
    );
    Ok(())
}
