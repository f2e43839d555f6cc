#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
mod common;
use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_laser::{CalibrationConfig, OutlierRule, PosePlan, Sample, calibrate, plan_poses};
use spotcal_laser::design::validate_design;
#[test]
fn dbg() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cam = common::camera(false);
    let truth = common::paper_params(&mut rng);
    let poses = plan_poses(&cam, &truth, &PosePlan::default().orientations(9), &mut rng).unwrap();
    let clean = common::samples(&cam, &truth, &poses);
    let normal = Normal::new(0.0, 0.5).unwrap();
    let noisy: Vec<Sample> = clean.iter().map(|s| Sample::new(s.base_from_ee, Point2::new(s.pixel.x + normal.sample(&mut rng), s.pixel.y + normal.sample(&mut rng)))).collect();
    let t = std::time::Instant::now();
    let d = validate_design(&noisy).unwrap();
    for _ in 0..100 { let _ = spotcal_laser::closed_form::closed_form(&cam, &noisy, &d); }
    eprintln!("closed form {:?}", t.elapsed() / 100);
    for rule in [OutlierRule::None, OutlierRule::Robust { threshold: 4.0 }] {
        let t = std::time::Instant::now();
        let mut it = 0;
        for _ in 0..20 { it = calibrate(&cam, &noisy, &CalibrationConfig::default().outliers(rule)).unwrap().iterations; }
        eprintln!("{rule:?} calibrate {:?} final its {it}", t.elapsed() / 20);
    }
}
