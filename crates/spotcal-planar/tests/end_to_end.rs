//! End to end on rendered scenes at the paper's scale: a 1024 x 768 camera seeing a
//! ~400 mm field, 7 LEDs of 3 mm radius, camera tilted 20 degrees from the plate normal,
//! blur 0.8 px, read noise 1.5 DN. Calibrate at the calibration pose, then measure other
//! poses; also with one LED hidden and with two stray spots.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Point2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_planar::{
    CalibrationConfig, CalibrationMethod, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal_render::{PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView};

use common::{H, W};
use spotcal_testkit::planar as common;

/// Camera tilt (degrees) and LED radius (mm) of a scene. The default scene is 20 deg, 3 mm.
#[derive(Clone, Copy)]
struct Setup {
    tilt_deg: f64,
    radius: f64,
}

const DEFAULT: Setup = Setup {
    tilt_deg: 20.0,
    radius: 3.0,
};

thread_local! {
    static SETUP: std::cell::Cell<Setup> = const { std::cell::Cell::new(DEFAULT) };
}

fn layout() -> LedLayout {
    common::layout(SETUP.with(|c| c.get()).radius)
}

fn image_from_ff() -> Matrix3<f64> {
    common::image_from_ff(SETUP.with(|c| c.get()).tilt_deg)
}

fn frame(
    pose: &PlanarPose,
    hidden: Option<usize>,
    strays: &[Point2<f64>],
    rng: &mut ChaCha8Rng,
) -> Vec<u8> {
    let lay = layout();
    let mut scene = SpotScene::new(W, H).image_from_plane(image_from_ff());
    for (i, l) in lay.leds().iter().enumerate() {
        if Some(i) == hidden {
            continue;
        }
        scene = scene.plane_disc(PlaneDisc {
            centre: pose.apply(&l.position),
            radius: lay.radius(),
            amplitude: 208.0,
        });
    }
    for s in strays {
        scene = scene.plane_disc(PlaneDisc {
            centre: *s,
            radius: 2.0,
            amplitude: 180.0,
        });
    }
    render(&scene, rng)
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect()
}

fn detect(img: &[u8]) -> Vec<spotcal_spots::Spot> {
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect_view(&FrameView::new(img, W as usize, H as usize).unwrap())
        .unwrap()
}

#[test]
fn calibrate_then_measure_at_the_papers_scale() {
    // Tilts of 10-30 degrees and LED radii of 2-4 mm (issue 4's range).
    for setup in [
        Setup {
            tilt_deg: 10.0,
            radius: 2.0,
        },
        DEFAULT,
        Setup {
            tilt_deg: 30.0,
            radius: 4.0,
        },
    ] {
        SETUP.with(|c| c.set(setup));
        eprintln!(
            "tilt {} deg, LED radius {} mm:",
            setup.tilt_deg, setup.radius
        );
        calibrate_then_measure();
    }
}

fn calibrate_then_measure() {
    let mut rng = ChaCha8Rng::seed_from_u64(2011);
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0).unwrap();
    let cal_spots = detect(&frame(&cal_pose, None, &[], &mut rng));
    assert_eq!(cal_spots.len(), 7);
    for method in [CalibrationMethod::CentreMl, CalibrationMethod::Contours] {
        let cal = calibrate(
            &cal_spots,
            &layout(),
            cal_pose,
            &CalibrationConfig::default().method(method),
        )
        .unwrap();
        assert_eq!(cal.identified.len(), 7);
        eprintln!("{method:?}: rms {:.5} mm {:.4} px", cal.rms_mm, cal.rms_px);
        let (mut ea, mut eb, mut ep) = (vec![], vec![], vec![]);
        for trial in 0..20 {
            let truth = PlanarPose::new(
                rng.random_range(-40.0..40.0),
                690.0 + rng.random_range(-40.0..40.0),
                rng.random_range(-0.5..0.5),
            )
            .unwrap();
            let hidden = (trial % 4 == 1).then_some(trial % 7);
            let strays: Vec<Point2<f64>> = if trial % 4 == 2 {
                vec![Point2::new(-120.0, 600.0), Point2::new(150.0, 820.0)]
            } else {
                vec![]
            };
            let spots = detect(&frame(&truth, hidden, &strays, &mut rng));
            let m = measure(&spots, &cal, 0.01).unwrap();
            assert_eq!(m.leds.len(), if hidden.is_some() { 6 } else { 7 });
            ea.push((m.pose.a - truth.a).abs());
            eb.push((m.pose.b - truth.b).abs());
            ep.push((m.pose.phi - truth.phi).abs());
        }
        let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &Vec<f64>| v.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "{method:?}: a mean {:.5} max {:.5} mm; b mean {:.5} max {:.5} mm; phi mean {:.2e} max {:.2e} rad",
            mean(&ea),
            max(&ea),
            mean(&eb),
            max(&eb),
            mean(&ep),
            max(&ep)
        );
        // Issue 4's bounds (the paper reports ~0.2 mm on its hardware).
        assert!(
            mean(&ea) <= 0.005 && mean(&eb) <= 0.005,
            "{method:?}: mean error"
        );
        assert!(
            max(&ea) <= 0.02 && max(&eb) <= 0.02,
            "{method:?}: max error"
        );
        assert!(
            mean(&ep) <= 5e-5 && max(&ep) <= 2e-4,
            "{method:?}: phi error"
        );
    }
}

/// The reported standard deviations agree with the Monte Carlo spread (calibration and
/// measurement images both re-rendered with fresh noise in every trial).
#[test]
fn reported_std_matches_the_monte_carlo_spread() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0).unwrap();
    let truth = PlanarPose::new(25.0, 700.0, 0.2).unwrap();
    let mut ratios = Vec::new();
    for method in [CalibrationMethod::CentreMl, CalibrationMethod::Contours] {
        let trials = 120;
        let (mut se, mut sv) = ([0.0f64; 3], [0.0f64; 3]);
        for _ in 0..trials {
            let cal_spots = detect(&frame(&cal_pose, None, &[], &mut rng));
            let cal = calibrate(
                &cal_spots,
                &layout(),
                cal_pose,
                &CalibrationConfig::default().method(method),
            )
            .unwrap();
            let m = measure(&detect(&frame(&truth, None, &[], &mut rng)), &cal, 0.01).unwrap();
            let e = [
                m.pose.a - truth.a,
                m.pose.b - truth.b,
                m.pose.phi - truth.phi,
            ];
            let sd = m.std();
            for k in 0..3 {
                se[k] += e[k] * e[k];
                sv[k] += sd[k] * sd[k];
            }
        }
        for (k, name) in ["a", "b", "phi"].iter().enumerate() {
            let rms = (se[k] / trials as f64).sqrt();
            let rep = (sv[k] / trials as f64).sqrt();
            eprintln!(
                "{method:?} {name}: Monte Carlo RMS {rms:.3e}, reported std {rep:.3e}, ratio {:.3}",
                rep / rms
            );
            ratios.push((format!("{method:?} {name}"), rep / rms));
        }
    }
    for (name, r) in &ratios {
        assert!(
            (r - 1.0).abs() <= 0.25,
            "{name}: reported std / Monte Carlo spread = {r:.3}"
        );
    }
}
