//! Camera calibration with an LED plate at a known pose, then pose measurement at a new
//! pose: render (the library's own renderer stands in for a camera), detect, calibrate,
//! measure.
//!
//! `cargo run --release -p spotcal --example planar_pose`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal::geometry::nalgebra::Matrix3;
use spotcal::planar::{CalibrationConfig, Led, LedLayout, PlanarPose, calibrate, measure};
use spotcal::prelude::*;
use spotcal::render::{PlaneDisc, SpotScene, render};

fn shoot(
    layout: &LedLayout,
    pose: &PlanarPose,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Spot>, Box<dyn std::error::Error>> {
    // ff_from_image of a camera 800 mm above the plate, looking at (30, 720) mm.
    let image_from_ff = Matrix3::new(2.5, 0.1, 400.0, -0.05, 2.4, -1350.0, 0.0, 0.0002, 1.0);
    let mut scene = SpotScene::new(1024, 768)
        .image_from_plane(image_from_ff)
        .blur_sigma(0.8)
        .noise_sigma(1.5)
        .background(12.0);
    for l in layout.leds() {
        scene = scene.plane_disc(PlaneDisc {
            centre: pose.apply(&l.position),
            radius: layout.radius(),
            amplitude: 200.0,
        });
    }
    let px: Vec<u8> = render(&scene, rng)?.iter().map(|&v| v as u8).collect();
    let view = spotcal::spots::FrameView::new(&px, 1024, 768)?;
    Ok(Detector::new(DetectorConfig::default())?.detect_view(&view)?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Your plate: LED centres in the end-effector frame, mm. No two distances alike, so
    // the identification of the spots needs no ordering.
    let pos = [
        (0.0, 0.0),
        (50.0, 5.0),
        (10.0, 40.0),
        (45.0, 62.0),
        (-30.0, 35.0),
        (70.0, 38.0),
    ];
    let leds = pos
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| Led {
            id: format!("V{}", i + 1),
            position: Point2::new(x, y),
        })
        .collect();
    let layout = LedLayout::new(3.0, leds)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0)?;
    let cal = calibrate(
        &shoot(&layout, &cal_pose, &mut rng)?,
        &layout,
        cal_pose,
        &CalibrationConfig::default(),
    )?;
    println!("calibrated: fit RMS {:.3} px", cal.rms_px);
    let truth = PlanarPose::new(-12.5, 701.0, 0.25)?;
    let m = measure(&shoot(&layout, &truth, &mut rng)?, &cal, 0.01)?;
    let sd = m.std();
    println!(
        "measured ({:.4}, {:.4}, {:.6}) +- ({:.4}, {:.4}, {:.2e}); truth ({}, {}, {})",
        m.pose.a, m.pose.b, m.pose.phi, sd[0], sd[1], sd[2], truth.a, truth.b, truth.phi
    );
    Ok(())
}
