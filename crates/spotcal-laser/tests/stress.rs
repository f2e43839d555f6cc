#![allow(clippy::unwrap_used, clippy::expect_used)]
//! A long, ignored stress run of the property tests' setups (deterministic stream), for
//! tolerances and failure rates that 48 random cases per CI run cannot show:
//!
//! ```text
//! STRESS_SETUPS=20000 cargo test --release -p spotcal-laser --test stress -- --ignored --nocapture
//! ```
//!
//! Measured (2026-12-13, 20 000 setups, 43 s): every calibration (noise-free and
//! perturbed) succeeded and noise-free ones recovered the truth below 1e-9; the closed
//! form's worst relative error was 9.8e-9 (15 above 1e-9). With the fixed 0.35 px
//! perturbation, 4 fits (2e-4) ended in a local minimum (RMS 0.26-2.05 px instead of
//! 0.24 px, the minimum a refinement from the truth reaches): plane tilts of 10-24
//! degrees whose nearest ring normals (15 degrees apart) start in another basin.

mod common;

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use spotcal_laser::closed_form::closed_form;
use spotcal_laser::design::validate_design;
use spotcal_laser::{CalibrationConfig, OutlierRule, calibrate, refine};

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
    let mut local_minima = Vec::new();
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
        // Perturbed: the global minimum is the one a refinement from the truth reaches.
        let (cam, s) = common::setup_data(&truth, seed, false);
        let noisy = common::perturbed(&s);
        match (
            calibrate(&cam, &noisy, &ls),
            refine(&cam, &noisy, &truth, &ls),
        ) {
            (Ok(c), Ok(t)) if c.rms_px > t.rms_px * (1.0 + 1e-6) => {
                local_minima.push(format!("{k}: rms {} instead of {}", c.rms_px, t.rms_px));
            }
            (Err(e), _) => failures.push(format!("{k}: perturbed: {e}")),
            _ => {}
        }
    }
    println!(
        "{n} setups: closed form worst {worst_cf:e}, calibrated worst {worst_cal:e}, \
         perturbed fits in a local minimum: {}",
        local_minima.len()
    );
    for m in &local_minima {
        println!("  {m}");
    }
    assert!(failures.is_empty(), "{failures:#?}");
    // Measured 4 in 20 000 (2e-4); a regression of the starting points would show here.
    assert!(
        local_minima.len() * 2000 <= n,
        "{} local minima",
        local_minima.len()
    );
    assert!(worst_cf < 1e-7, "closed form {worst_cf:e}");
    assert!(worst_cal < 1e-9, "calibrated {worst_cal:e}");
}
