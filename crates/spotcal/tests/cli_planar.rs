//! End-to-end tests of `spotcal planar calibrate | measure` against the contract.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

mod common;
use common::{assert_bad_input, json, spotcal};
use spotcal::geometry::nalgebra::Matrix3;
use spotcal::planar::PlanarPose;
use spotcal::render::{PlaneDisc, SpotScene, render, to_gray8};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/planar")
        .join(name)
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-planar-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A mild perspective view of FF around (30, 720): 2.5 px/mm.
fn image_from_ff() -> Matrix3<f64> {
    let m = Matrix3::new(
        2.5,
        0.1,
        511.5 - 2.5 * 30.0 - 0.1 * 720.0,
        -0.05,
        -2.4,
        383.5 + 0.05 * 30.0 + 2.4 * 720.0,
        0.0,
        2e-5,
        1.0,
    );
    // Keep the plate centre at the image centre after the perspective term.
    let w = m[(2, 1)] * 720.0 + 1.0;
    Matrix3::new(
        m[(0, 0)] * w,
        m[(0, 1)] * w,
        m[(0, 2)] * w,
        m[(1, 0)] * w,
        m[(1, 1)] * w,
        m[(1, 2)] * w,
        0.0,
        2e-5,
        1.0,
    )
}

fn render_plate(pose: &PlanarPose, hide: &[&str], name: &str, seed: u64) -> PathBuf {
    let layout = spotcal::io::read_layout(&fixture("layout.json")).unwrap();
    let mut scene = SpotScene::new(1024, 768).image_from_plane(image_from_ff());
    for l in layout.leds() {
        if !hide.contains(&l.id.as_str()) {
            scene = scene.plane_disc(PlaneDisc {
                centre: pose.apply(&l.position),
                radius: 3.0,
                amplitude: 208.0,
            });
        }
    }
    let px = render(&scene, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
    let p = dir().join(name);
    to_gray8(&px, 1024, 768).unwrap().save(&p).unwrap();
    p
}

fn calibrate(cal_img: &Path) -> PathBuf {
    // One output per calibration image: the tests run in parallel in one directory.
    let stem = cal_img.file_stem().unwrap().to_string_lossy();
    let out = dir().join(format!("calibration-{stem}.json"));
    let layout = fixture("layout.json");
    let v = json(&spotcal(&[
        "planar",
        "calibrate",
        "--layout",
        layout.to_str().unwrap(),
        "--pose",
        "0,690,0",
        // This view shows the layout like a drawing, y up (`image_from_ff` flips y).
        "--handedness",
        "mirrored",
        cal_img.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]));
    for field in [
        "ff_from_image",
        "layout",
        "pose",
        "identified",
        "rms_mm",
        "rms_px",
    ] {
        assert!(!v[field].is_null(), "missing {field}");
    }
    assert_eq!(v["identified"].as_array().unwrap().len(), 7);
    assert!(v["rms_px"].as_f64().unwrap() < 0.05);
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(written["ff_from_image"], v["ff_from_image"]);
    out
}

#[test]
fn calibrate_then_measure_with_a_hidden_led() {
    let cal = calibrate(&render_plate(
        &PlanarPose::new(0.0, 690.0, 0.0).unwrap(),
        &[],
        "cal.png",
        1,
    ));
    let truth = PlanarPose::new(-12.5, 701.0, 0.25).unwrap();
    let img = render_plate(&truth, &["V3"], "m1.png", 2);
    let v = json(&spotcal(&[
        "planar",
        "measure",
        "--calibration",
        cal.to_str().unwrap(),
        img.to_str().unwrap(),
        "/no/such.png",
    ]));
    let p = &v["poses"][0];
    assert!((p["a"].as_f64().unwrap() - truth.a).abs() < 0.01);
    assert!((p["b"].as_f64().unwrap() - truth.b).abs() < 0.01);
    assert!((p["phi"].as_f64().unwrap() - truth.phi).abs() < 1e-4);
    assert_eq!(p["leds"].as_array().unwrap().len(), 6);
    for k in ["a", "b", "phi"] {
        assert!(p["std"][k].as_f64().unwrap() > 0.0);
    }
    assert!(p["rms_mm"].as_f64().unwrap() < 0.02);
    // The unreadable image gets an error entry; the command still succeeds.
    assert!(
        v["poses"][1]["error"]
            .as_str()
            .unwrap()
            .contains("/no/such.png")
    );
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let d = dir();
    let layout = fixture("layout.json");
    let ls = layout.to_str().unwrap();
    let cal_img = render_plate(
        &PlanarPose::new(0.0, 690.0, 0.0).unwrap(),
        &[],
        "cal2.png",
        3,
    );
    let ci = cal_img.to_str().unwrap();
    // A layout with 3 LEDs.
    let three = d.join("three.json");
    std::fs::write(&three, r#"{"radius": 2, "leds": [{"id": "a", "x": 0, "y": 0}, {"id": "b", "x": 30, "y": 0}, {"id": "c", "x": 0, "y": 20}]}"#).unwrap();
    assert_bad_input(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            three.to_str().unwrap(),
            "--pose",
            "0,690,0",
            ci,
        ]),
        "not enough LEDs",
    );
    // Duplicate ids.
    let dup = d.join("dup.json");
    std::fs::write(&dup, r#"{"radius": 2, "leds": [{"id": "a", "x": 0, "y": 0}, {"id": "a", "x": 30, "y": 0}, {"id": "c", "x": 0, "y": 20}, {"id": "d", "x": 20, "y": 25}]}"#).unwrap();
    assert_bad_input(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            dup.to_str().unwrap(),
            "--pose",
            "0,690,0",
            ci,
        ]),
        "duplicate",
    );
    // An image with no LEDs.
    let dark = d.join("dark.png");
    image::GrayImage::from_pixel(200, 100, image::Luma([12]))
        .save(&dark)
        .unwrap();
    assert_bad_input(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            ls,
            "--pose",
            "0,690,0",
            dark.to_str().unwrap(),
        ]),
        "not identified:",
    );
    // Too few LEDs found (3 of 7 visible).
    let few = render_plate(
        &PlanarPose::new(0.0, 690.0, 0.0).unwrap(),
        &["V1", "V2", "V4", "V5"],
        "few.png",
        4,
    );
    assert_bad_input(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            ls,
            "--pose",
            "0,690,0",
            few.to_str().unwrap(),
        ]),
        "LEDs",
    );
    // Bad pose argument (negative values are fine, words are not).
    assert_bad_input(
        &spotcal(&["planar", "calibrate", "--layout", ls, "--pose", "0,x,0", ci]),
        "--pose",
    );
    // The view is mirrored: refused with the reason by default.
    assert_bad_input(
        &spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            ls,
            "--pose",
            "0,690,0",
            ci,
        ]),
        "mirrored",
    );
    let neg = json(&spotcal(&[
        "planar",
        "calibrate",
        "--handedness",
        "mirrored",
        "--layout",
        ls,
        "--pose",
        "-5,690,-0.1",
        ci,
    ]));
    assert_eq!(neg["pose"], serde_json::json!([-5.0, 690.0, -0.1]));
    // A calibration file of the wrong kind (a homography pairs file), and one that names
    // an unknown LED id.
    let pairs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/homography/pairs.json");
    assert_bad_input(
        &spotcal(&[
            "planar",
            "measure",
            "--calibration",
            pairs.to_str().unwrap(),
            ci,
        ]),
        "pairs.json",
    );
    let cal = calibrate(&cal_img);
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    v["identified"][0] = "V99".into();
    let bad = d.join("bad-cal.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    assert_bad_input(
        &spotcal(&[
            "planar",
            "measure",
            "--calibration",
            bad.to_str().unwrap(),
            ci,
        ]),
        "V99",
    );
    // No measurable image at all.
    assert_bad_input(
        &spotcal(&[
            "planar",
            "measure",
            "--calibration",
            cal.to_str().unwrap(),
            dark.to_str().unwrap(),
        ]),
        "no image could be measured",
    );
}

/// The contract's "Identification must be verified": refusals start with
/// `not identified:` and say why; a 4-LED plate needs the camera.
#[test]
fn unverifiable_identifications_are_refused() {
    let d = dir();
    let pose = PlanarPose::new(0.0, 690.0, 0.0).unwrap();
    // A pose from 2 LEDs is refused in measure (the other image is measured).
    let cal = calibrate(&render_plate(&pose, &[], "cal3.png", 5));
    let two = render_plate(
        &PlanarPose::new(3.0, 695.0, 0.1).unwrap(),
        &["V1", "V2", "V3", "V4", "V5"],
        "two.png",
        6,
    );
    let ok = render_plate(&PlanarPose::new(3.0, 695.0, 0.1).unwrap(), &[], "ok.png", 7);
    let v = json(&spotcal(&[
        "planar",
        "measure",
        "--calibration",
        cal.to_str().unwrap(),
        ok.to_str().unwrap(),
        two.to_str().unwrap(),
    ]));
    assert!(v["poses"][0]["error"].is_null());
    let e = v["poses"][1]["error"].as_str().unwrap();
    assert!(e.starts_with("not identified:"), "{e}");
    // A layout that does not match the image.
    let other = d.join("other.json");
    std::fs::write(&other, r#"{"radius": 3, "leds": [{"id": "a", "x": 0, "y": 0}, {"id": "b", "x": 52, "y": 3}, {"id": "c", "x": 8, "y": 41}, {"id": "d", "x": 47, "y": 60}, {"id": "e", "x": -33, "y": 28}, {"id": "f", "x": 71, "y": 35}]}"#).unwrap();
    let img = render_plate(&pose, &[], "cal4.png", 8);
    let out = spotcal(&[
        "planar",
        "calibrate",
        "--handedness",
        "mirrored",
        "--layout",
        other.to_str().unwrap(),
        "--pose",
        "0,690,0",
        img.to_str().unwrap(),
    ]);
    assert_bad_input(&out, "not identified:");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("spotcal: not identified:"), "{err}");
    // A 4-LED plate: refused without a camera, calibrated (by its pose) with one.
    let four = d.join("four.json");
    std::fs::write(&four, r#"{"radius": 3, "leds": [{"id": "V1", "x": 0, "y": 0}, {"id": "V2", "x": 60, "y": 0}, {"id": "V3", "x": 0, "y": 45}, {"id": "V4", "x": 35, "y": 70}]}"#).unwrap();
    let plate4 = render_plate(&pose, &["V5", "V6", "V7"], "four.png", 9);
    let args = [
        "planar",
        "calibrate",
        "--handedness",
        "mirrored",
        "--layout",
        four.to_str().unwrap(),
        "--pose",
        "0,690,0",
        plate4.to_str().unwrap(),
    ];
    let out = spotcal(&args);
    assert_bad_input(&out, "not identified:");
    // The refusal names the fix (4-LED plates with a camera: the library sweep test).
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.contains("intrinsics"), "{err}");
}

/// `planar measure --joint`: four images measured with the map; the poses keep every
/// field of the single-image form, an unreadable image keeps its error, `-o` writes the
/// refined calibration (readable by `measure` again).
#[test]
fn joint_measurement_refines_the_calibration() {
    let cal = calibrate(&render_plate(
        &PlanarPose::new(0.0, 690.0, 0.0).unwrap(),
        &[],
        "joint-cal.png",
        11,
    ));
    let truths = [
        (-20.0, 680.0, 0.3),
        (15.0, 700.0, -0.2),
        (25.0, 675.0, 1.0),
        (-5.0, 705.0, -0.7),
    ];
    let mut args: Vec<String> = ["planar", "measure", "--joint", "--calibration"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(cal.to_str().unwrap().into());
    for (k, &(a, b, phi)) in truths.iter().enumerate() {
        let p = render_plate(
            &PlanarPose::new(a, b, phi).unwrap(),
            &[],
            &format!("joint-{k}.png"),
            20 + k as u64,
        );
        args.push(p.to_str().unwrap().into());
    }
    args.push("/no/such.png".into());
    let refined = dir().join("joint-refined.json");
    args.extend(["-o".into(), refined.to_str().unwrap().to_string()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = json(&spotcal(&argv));
    for (p, &(a, b, phi)) in v["poses"].as_array().unwrap().iter().zip(&truths) {
        assert!((p["a"].as_f64().unwrap() - a).abs() < 0.01, "{p}");
        assert!((p["b"].as_f64().unwrap() - b).abs() < 0.01, "{p}");
        assert!((p["phi"].as_f64().unwrap() - phi).abs() < 1e-4, "{p}");
        for k in ["a", "b", "phi"] {
            assert!(p["std"][k].as_f64().unwrap() > 0.0);
        }
        assert_eq!(p["leds"].as_array().unwrap().len(), 7);
    }
    assert!(v["poses"][4]["error"].is_string(), "{}", v["poses"][4]);
    // The refined calibration is a calibration: `measure` reads it.
    let again = json(&spotcal(&[
        "planar",
        "measure",
        "--calibration",
        refined.to_str().unwrap(),
        args[5].as_str(),
    ]));
    assert!((again["poses"][0]["a"].as_f64().unwrap() - truths[0].0).abs() < 0.01);
}

/// `planar calibrate --poses FILE`: three images at known poses, paths relative to the
/// poses file; the output keeps every field of the single-image form and adds `views`;
/// a pose that is wrong by 0.5 mm is refused naming its image.
#[test]
fn calibrate_from_several_images_at_known_poses() {
    let sub = dir().join("several");
    std::fs::create_dir_all(&sub).unwrap();
    let poses = [(0.0, 690.0, 0.0), (-25.0, 705.0, 0.8), (30.0, 678.0, -0.6)];
    let mut entries = Vec::new();
    for (k, &(a, b, phi)) in poses.iter().enumerate() {
        let pose = PlanarPose::new(a, b, phi).unwrap();
        let p = render_plate(&pose, &[], &format!("several/cal-{k}.png"), 40 + k as u64);
        assert!(p.starts_with(&sub));
        entries.push((format!("cal-{k}.png"), pose));
    }
    let file = sub.join("poses.json");
    spotcal::io::write_json(&spotcal::io::calibration_images_json(&entries), Some(&file)).unwrap();
    let out = sub.join("calibration.json");
    let layout = fixture("layout.json");
    let run = |file: &Path| {
        spotcal(&[
            "planar",
            "calibrate",
            "--layout",
            layout.to_str().unwrap(),
            "--poses",
            file.to_str().unwrap(),
            "--handedness",
            "mirrored",
            "-o",
            out.to_str().unwrap(),
        ])
    };
    let v = json(&run(&file));
    for field in [
        "ff_from_image",
        "layout",
        "pose",
        "identified",
        "rms_mm",
        "rms_px",
        "image",
    ] {
        assert!(!v[field].is_null(), "missing {field}");
    }
    assert_eq!(v["pose"], serde_json::json!([0.0, 690.0, 0.0]));
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 3);
    for (view, (name, _)) in views.iter().zip(&entries) {
        assert!(
            view["image"].as_str().unwrap().ends_with(name.as_str()),
            "{view}"
        );
        assert_eq!(view["identified"].as_array().unwrap().len(), 7);
        assert!(view["rms_px"].as_f64().unwrap() < 0.05, "{view}");
    }
    // The calibration measures a new pose.
    let truth = PlanarPose::new(-12.5, 701.0, 0.25).unwrap();
    let img = render_plate(&truth, &[], "several/m.png", 50);
    let m = json(&spotcal(&[
        "planar",
        "measure",
        "--calibration",
        out.to_str().unwrap(),
        img.to_str().unwrap(),
    ]));
    let p = &m["poses"][0];
    assert!((p["a"].as_f64().unwrap() - truth.a).abs() < 0.01, "{p}");
    assert!((p["b"].as_f64().unwrap() - truth.b).abs() < 0.01, "{p}");
    // One pose off by 0.5 mm: refused, the line names that image.
    let mut wrong = entries.clone();
    wrong[2].1 = PlanarPose::new(30.5, 678.0, -0.6).unwrap();
    let bad = sub.join("poses-wrong.json");
    spotcal::io::write_json(&spotcal::io::calibration_images_json(&wrong), Some(&bad)).unwrap();
    assert_bad_input(&run(&bad), "cal-2.png");
    let err = String::from_utf8_lossy(&run(&bad).stderr).to_string();
    assert!(err.contains("is its pose right"), "{err}");
    // --poses with --pose, or neither: a usage error naming the option.
    let both = spotcal(&[
        "planar",
        "calibrate",
        "--layout",
        layout.to_str().unwrap(),
        "--poses",
        file.to_str().unwrap(),
        "--pose",
        "0,690,0",
    ]);
    assert_bad_input(&both, "--pose");
    let neither = spotcal(&["planar", "calibrate", "--layout", layout.to_str().unwrap()]);
    assert_bad_input(&neither, "--pose");
}
