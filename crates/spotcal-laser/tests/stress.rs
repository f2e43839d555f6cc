#![allow(clippy::unwrap_used, clippy::expect_used)]
//! A long, ignored stress run of the property tests' setups (deterministic stream), for
//! tolerances and failure rates that 48 random cases per CI run cannot show:
//!
//! ```text
//! STRESS_SETUPS=20000 cargo test --release -p spotcal-laser --test stress -- --ignored --nocapture
//! ```
//!
//! Measured (2026-12-13, 20 000 setups, 40 s): every calibration (noise-free and
//! perturbed) succeeded and noise-free ones recovered the truth below 1e-9; the closed
//! form's worst relative error was 9.8e-9 (15 above 1e-9).

mod common;

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use spotcal_laser::closed_form::closed_form;
use spotcal_laser::design::validate_design;
use spotcal_laser::{CalibrationConfig, OutlierRule, calibrate};

#[test]
#[ignore = "long: run with --ignored in release"]
fn random_setups() {
    let n: usize = std::env::var("STRESS_SETUPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let ls = CalibrationConfig::default().outliers(OutlierRule::None);
    let mut runner = TestRunner::deterministic();
    let mut failures = Vec::new();
    let (mut worst_cf, mut worst_cal) = (0.0f64, 0.0f64);
    for k in 0..n {
        let (truth, seed, distorted) = common::setup().new_tree(&mut runner).unwrap().current();
        let (cam, s) = common::setup_data(&truth, seed, distorted);
        let design = validate_design(&s).unwrap();
        match closed_form(&cam, &s, &design) {
            Ok(cf) => worst_cf = worst_cf.max(common::max_error(&cf.params, &truth)),
            Err(e) => failures.push(format!("{k}: closed form: {e}")),
        }
        match calibrate(&cam, &s, &ls) {
            Ok(c) => worst_cal = worst_cal.max(common::max_error(&c.params, &truth)),
            Err(e) => failures.push(format!("{k}: calibrate: {e}")),
        }
        let (cam, s) = common::setup_data(&truth, seed, false);
        if let Err(e) = calibrate(&cam, &common::perturbed(&s), &ls) {
            failures.push(format!("{k}: perturbed: {e}"));
        }
    }
    println!("{n} setups: closed form worst {worst_cf:e}, calibrated worst {worst_cal:e}");
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(worst_cf < 1e-7, "closed form {worst_cf:e}");
    assert!(worst_cal < 1e-9, "calibrated {worst_cal:e}");
}
