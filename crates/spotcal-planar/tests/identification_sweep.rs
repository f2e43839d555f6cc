//! A seeded sweep of hostile identification cases (the front-end issue): 4/5/7/10-LED
//! layouts, hidden LEDs, 0-200 stray spots, strays touching LEDs, mismatched and mirrored
//! layouts, images of random spots. Rendered, detected, then calibrated and measured as a
//! user would. Asserted: **no wrong answer** (a result without an error whose ids are
//! wrong, or whose pose is more than 5 of its own standard deviations off), and at least
//! 95 % of the valid cases (all LEDs visible, at most 2 strays, enough LEDs for a check)
//! answered.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Point2, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_geometry::homography::Homography;
use spotcal_planar::{
    Calibration, CalibrationConfig, Led, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal_render::{Disc, PlaneDisc, SpotScene, render};
use spotcal_spots::{Detector, DetectorConfig, FrameView, Spot};
use spotcal_testkit::planar::{H, W, image_from_ff};

const RADIUS: f64 = 3.0;

/// A random layout of `n` LEDs in an 100 x 80 mm area, LEDs at least 14 mm apart, with no
/// symmetry.
fn random_layout(rng: &mut ChaCha8Rng, n: usize) -> LedLayout {
    loop {
        let mut pts: Vec<Point2<f64>> = Vec::new();
        let mut tries = 0;
        while pts.len() < n && tries < 10_000 {
            tries += 1;
            let p = Point2::new(rng.random_range(-50.0..50.0), rng.random_range(-40.0..40.0));
            if pts.iter().all(|q| (q - p).norm() >= 14.0) {
                pts.push(p);
            }
        }
        let leds: Vec<Led> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| Led {
                id: format!("L{i}"),
                position: *p,
            })
            .collect();
        if let Ok(l) = LedLayout::new(RADIUS, leds)
            && l.symmetries().is_empty()
        {
            return l;
        }
    }
}

fn mirrored(l: &LedLayout) -> LedLayout {
    let leds = l
        .leds()
        .iter()
        .map(|x| Led {
            id: x.id.clone(),
            position: Point2::new(-x.position.x, x.position.y),
        })
        .collect();
    LedLayout::new(l.radius(), leds).unwrap()
}

/// What is in a frame.
struct Scene<'a> {
    layout: Option<&'a LedLayout>,
    pose: PlanarPose,
    hidden: Vec<usize>,
    strays: Vec<Disc>,
    image_from_ff: Matrix3<f64>,
}

fn project(h: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    let q = h * p.to_homogeneous();
    Point2::new(q.x / q.z, q.y / q.z)
}

fn shoot(s: &Scene, rng: &mut ChaCha8Rng) -> Vec<Spot> {
    let mut scene = SpotScene::new(W, H).image_from_plane(s.image_from_ff);
    if let Some(l) = s.layout {
        for (i, led) in l.leds().iter().enumerate() {
            if s.hidden.contains(&i) {
                continue;
            }
            scene = scene.plane_disc(PlaneDisc {
                centre: s.pose.apply(&led.position),
                radius: l.radius(),
                amplitude: 200.0,
            });
        }
    }
    for d in &s.strays {
        scene = scene.disc(*d);
    }
    let px: Vec<u8> = render(&scene, rng)
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect();
    let view = FrameView::new(&px, W as usize, H as usize).unwrap();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect_view(&view)
        .unwrap()
}

fn random_strays(rng: &mut ChaCha8Rng, n: usize) -> Vec<Disc> {
    (0..n)
        .map(|_| Disc {
            centre: Point2::new(
                rng.random_range(20.0..W as f64 - 20.0),
                rng.random_range(20.0..H as f64 - 20.0),
            ),
            radius: rng.random_range(3.0..10.0),
            amplitude: rng.random_range(90.0..250.0),
        })
        .collect()
}

/// A stray disc touching LED `i` of the layout at `pose`.
fn touching(
    rng: &mut ChaCha8Rng,
    l: &LedLayout,
    pose: &PlanarPose,
    i: usize,
    h: &Matrix3<f64>,
) -> Disc {
    let c = project(h, &pose.apply(&l.leds()[i].position));
    let edge = project(
        h,
        &pose.apply(&(l.leds()[i].position + Vector2::new(RADIUS, 0.0))),
    );
    let r_led = (edge - c).norm();
    let r = rng.random_range(3.0..7.0);
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    Disc {
        centre: c + Vector2::new(a.cos(), a.sin()) * (r_led + r + rng.random_range(-1.0..0.5)),
        radius: r,
        amplitude: rng.random_range(120.0..250.0),
    }
}

#[derive(Debug, Default)]
struct Tally {
    cases: usize,
    valid: usize,
    valid_answered: usize,
    wrong: Vec<String>,
    refused: usize,
}

/// The calibration is right when it maps every LED of the true layout at the
/// calibration pose to within 1 px of its true image position.
fn calibration_error(
    cal: &Calibration,
    truth: &LedLayout,
    pose: &PlanarPose,
    h: &Matrix3<f64>,
) -> f64 {
    let hc: &Homography = &cal.ff_from_image;
    truth
        .leds()
        .iter()
        .map(|led| {
            let ff = pose.apply(&led.position);
            let want = project(h, &ff);
            hc.to_image(&ff)
                .map_or(f64::INFINITY, |p| (p - want).norm())
        })
        .fold(0.0, f64::max)
}

fn k() -> Intrinsics {
    Intrinsics::new(2048.0, 2048.0, 0.0, 511.5, 383.5).unwrap()
}

#[test]
fn no_wrong_answers_and_valid_cases_answered() {
    // SWEEP_SEED / SWEEP_CASES run other draws (the stress runs in docs/planar.md).
    let seed = std::env::var("SWEEP_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2012);
    let cases = std::env::var("SWEEP_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(192);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cal_tally = Tally::default();
    let mut meas_tally = Tally::default();
    let cal_pose = PlanarPose::new(0.0, 700.0, 0.0).unwrap();
    for case in 0..cases {
        let n = [4, 5, 7, 10][case % 4];
        let layout = random_layout(&mut rng, n);
        let tilt = rng.random_range(10.0..30.0);
        let h = image_from_ff(tilt);
        // With 4 LEDs a homography is not checkable: those cases get the camera (its
        // intrinsics, as a user would give `--intrinsics`) half of the time.
        let with_camera = n == 4 && case % 8 < 4;
        let mut cfg = CalibrationConfig::default();
        if with_camera {
            cfg = cfg.camera(Camera::new(k(), Distortion::none()));
        }
        let kind = case / 4 % 8;
        // The scene variant of this case.
        let (scene_layout, id_layout, hidden, strays, valid): (
            &LedLayout,
            LedLayout,
            Vec<usize>,
            Vec<Disc>,
            bool,
        ) = match kind {
            0 => (&layout, layout.clone(), vec![], vec![], true),
            1 => {
                let k = rng.random_range(1..=2);
                let s = random_strays(&mut rng, k);
                (&layout, layout.clone(), vec![], s, true)
            }
            2 => (
                &layout,
                layout.clone(),
                vec![rng.random_range(0..n)],
                vec![],
                false,
            ),
            3 => {
                let s = random_strays(&mut rng, [5, 20, 60, 200][case % 4]);
                (&layout, layout.clone(), vec![], s, false)
            }
            4 => {
                let i = rng.random_range(0..n);
                let s = vec![touching(&mut rng, &layout, &cal_pose, i, &h)];
                (&layout, layout.clone(), vec![], s, false)
            }
            5 => (&layout, random_layout(&mut rng, n), vec![], vec![], false),
            6 => (&layout, mirrored(&layout), vec![], vec![], false),
            _ => {
                let k = rng.random_range(4..40);
                (
                    &layout,
                    layout.clone(),
                    (0..n).collect(),
                    random_strays(&mut rng, k),
                    false,
                )
            }
        };
        let valid = valid && (n > 4 || with_camera);
        let scene = Scene {
            layout: Some(scene_layout),
            pose: cal_pose,
            hidden: hidden.clone(),
            strays: strays.clone(),
            image_from_ff: h,
        };
        let spots = shoot(&scene, &mut rng);
        cal_tally.cases += 1;
        cal_tally.valid += usize::from(valid);
        let label = format!(
            "case {case}: {n} LEDs, kind {kind}, camera {with_camera}, {} spots",
            spots.len()
        );
        match calibrate(&spots, &id_layout, cal_pose, &cfg) {
            Ok(cal) => {
                let right_layout = kind != 5 && kind != 6 && kind != 7;
                let err = calibration_error(&cal, &layout, &cal_pose, &h);
                if !right_layout || err > 1.0 {
                    cal_tally
                        .wrong
                        .push(format!("{label}: calibrated, error {err:.2} px"));
                }
                cal_tally.valid_answered += usize::from(valid);
            }
            Err(e) => {
                cal_tally.refused += 1;
                if valid {
                    eprintln!("{label}: valid case refused: {e}");
                }
                assert!(
                    e.to_string().starts_with("not identified:") || !valid,
                    "{label}: {e}"
                );
            }
        }
        // Measurement with a good calibration of this layout (a clean image).
        let clean = Scene {
            layout: Some(&layout),
            pose: cal_pose,
            hidden: vec![],
            strays: vec![],
            image_from_ff: h,
        };
        let clean_spots = shoot(&clean, &mut rng);
        let cal = match calibrate(&clean_spots, &layout, cal_pose, &cfg) {
            Ok(c) => c,
            Err(e) => {
                assert!(
                    n == 4 && !with_camera,
                    "{label}: clean calibration failed: {e}"
                );
                continue;
            }
        };
        let truth = PlanarPose::new(
            rng.random_range(-40.0..40.0),
            rng.random_range(680.0..740.0),
            rng.random_range(-3.0..3.0),
        )
        .unwrap();
        let visible = match kind % 4 {
            0 => n,
            1 => (n - 1).max(2),
            2 => 3.min(n),
            _ => 2,
        };
        let hidden: Vec<usize> = (visible..n).collect();
        let mstrays = match kind {
            0 | 1 => random_strays(&mut rng, kind * 2),
            2 | 3 => random_strays(&mut rng, [5, 20, 60, 200][case % 4]),
            4 => {
                let i = rng.random_range(0..visible);
                vec![touching(&mut rng, &layout, &truth, i, &h)]
            }
            _ => {
                let k = rng.random_range(4..40);
                random_strays(&mut rng, k)
            }
        };
        let no_plate = kind == 7;
        let mscene = Scene {
            layout: (!no_plate).then_some(&layout),
            pose: truth,
            hidden,
            strays: mstrays.clone(),
            image_from_ff: h,
        };
        let mspots = shoot(&mscene, &mut rng);
        let mvalid = !no_plate && visible == n && mstrays.len() <= 2;
        meas_tally.cases += 1;
        meas_tally.valid += usize::from(mvalid);
        let mlabel = format!(
            "case {case}: measure {n} LEDs, {visible} visible, {} strays, plate {}, {} spots",
            mstrays.len(),
            !no_plate,
            mspots.len()
        );
        match measure(&mspots, &cal, 0.01) {
            Ok(m) => {
                let sd = m.std();
                let d = [
                    m.pose.a - truth.a,
                    m.pose.b - truth.b,
                    spotcal_planar::wrap(m.pose.phi - truth.phi),
                ];
                let off = (0..3)
                    .map(|k| d[k].abs() / sd[k].max(1e-9))
                    .fold(0.0, f64::max);
                if no_plate || off > 5.0 || visible < 3 {
                    meas_tally.wrong.push(format!(
                        "{mlabel}: measured {:?}, truth {truth:?}, std {sd:?}, {off:.1} sigma off (calibration {:?} rms {:.4} px)",
                        m.pose, cal.method, cal.rms_px
                    ));
                }
                meas_tally.valid_answered += usize::from(mvalid);
            }
            Err(e) => {
                meas_tally.refused += 1;
                if mvalid {
                    eprintln!("{mlabel}: valid case refused: {e}");
                }
            }
        }
    }
    for (what, t) in [("calibrate", &cal_tally), ("measure", &meas_tally)] {
        println!(
            "{what}: {} cases, {} refused, {} wrong; valid {} answered of {}",
            t.cases,
            t.refused,
            t.wrong.len(),
            t.valid_answered,
            t.valid
        );
        for w in &t.wrong {
            println!("  WRONG {w}");
        }
    }
    assert!(cal_tally.cases + meas_tally.cases >= 150);
    assert!(
        cal_tally.wrong.is_empty() && meas_tally.wrong.is_empty(),
        "wrong answers"
    );
    for t in [&cal_tally, &meas_tally] {
        assert!(
            t.valid_answered as f64 >= 0.95 * t.valid as f64,
            "{} of {} valid cases answered",
            t.valid_answered,
            t.valid
        );
    }
}
