//! End-to-end tests of `spotcal detect` against the contract: output fields, bit depths
//! and formats, the overlay, and bad input (exit 2, one line on stderr).

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use image::{ImageBuffer, Luma};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

mod common;
use common::{assert_bad_input, json, spotcal};
use spotcal::geometry::nalgebra::Point2;
use spotcal::render::{Disc, SpotScene, render};

const DISCS: [(f64, f64, f64); 3] = [(40.3, 30.7, 5.0), (100.6, 60.2, 4.0), (70.1, 90.9, 6.0)];

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-detect-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pixels() -> Vec<f64> {
    let mut scene = SpotScene::new(140, 120);
    for (x, y, r) in DISCS {
        scene = scene.disc(Disc {
            centre: Point2::new(x, y),
            radius: r,
            amplitude: 208.0,
        });
    }
    render(&scene, &mut ChaCha8Rng::seed_from_u64(3)).unwrap()
}

fn write8(name: &str) -> PathBuf {
    let p = dir().join(name);
    spotcal::render::to_gray8(&pixels(), 140, 120)
        .unwrap()
        .save(&p)
        .unwrap();
    p
}

fn write16(name: &str) -> PathBuf {
    let p = dir().join(name);
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        spotcal::render::to_gray16(&pixels(), 140, 120, 257.0).unwrap();
    img.save(&p).unwrap();
    p
}

fn centres(v: &Value, image: usize) -> Vec<(f64, f64)> {
    v["images"][image]["spots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["x"].as_f64().unwrap(), s["y"].as_f64().unwrap()))
        .collect()
}

#[test]
fn contract_fields_and_sub_pixel_centres() {
    let png = write8("leds.png");
    let v = json(&spotcal(&["detect", png.to_str().unwrap()]));
    let img = &v["images"][0];
    assert_eq!(img["path"], png.to_str().unwrap());
    assert_eq!(img["width"], 140);
    assert_eq!(img["height"], 120);
    let spots = img["spots"].as_array().unwrap();
    assert_eq!(spots.len(), 3);
    for s in spots {
        for field in ["x", "y", "area", "peak", "saturated"] {
            assert!(!s[field].is_null(), "missing {field}");
        }
        assert_eq!(s["saturated"], false);
        assert!(s["area"].as_u64().unwrap() > 40);
    }
    for (x, y, _) in DISCS {
        let best = centres(&v, 0)
            .iter()
            .map(|(a, b)| ((a - x).powi(2) + (b - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(best < 0.02, "({x}, {y}) found within {best} px");
    }
}

#[test]
fn same_answer_for_8_and_16_bit_png_pgm_and_tiff() {
    let a = json(&spotcal(&["detect", write8("a.png").to_str().unwrap()]));
    for (name, p) in [
        ("16-bit PNG", write16("b.png")),
        ("8-bit PGM", write8("c.pgm")),
        ("16-bit TIFF", write16("d.tiff")),
    ] {
        let b = json(&spotcal(&["detect", p.to_str().unwrap()]));
        let (ca, cb) = (centres(&a, 0), centres(&b, 0));
        assert_eq!(ca.len(), cb.len(), "{name}");
        for (p, q) in ca.iter().zip(&cb) {
            assert!(
                (p.0 - q.0).abs() < 1e-6 && (p.1 - q.1).abs() < 1e-6,
                "{name}: {p:?} vs {q:?}"
            );
        }
    }
    let b16 = json(&spotcal(&["detect", write16("e.png").to_str().unwrap()]));
    assert_eq!(b16["images"][0]["bit_depth"], 16);
}

#[test]
fn several_images_options_and_overlay() {
    let (p1, p2) = (write8("one.png"), write8("two.png"));
    let ov = dir().join("ov.png");
    let v = json(&spotcal(&[
        "detect",
        p1.to_str().unwrap(),
        p2.to_str().unwrap(),
        "--min-area",
        "60",
        "--overlay",
        ov.to_str().unwrap(),
        "--contours",
    ]));
    assert_eq!(v["images"].as_array().unwrap().len(), 2);
    // --min-area 60 drops the r = 4 disc (area ~ 55-60 px above threshold) or keeps it;
    // every reported spot obeys it.
    for s in v["images"][0]["spots"].as_array().unwrap() {
        assert!(s["area"].as_u64().unwrap() >= 60);
        assert!(s["contour"].as_array().unwrap().len() > 10);
    }
    for k in 1..=2 {
        let f = dir().join(format!("ov-{k}.png"));
        let img = image::open(&f).unwrap();
        assert_eq!((img.width(), img.height()), (140, 120));
    }
    let v = json(&spotcal(&[
        "detect",
        p1.to_str().unwrap(),
        "--threshold",
        "100",
    ]));
    assert_eq!(centres(&v, 0).len(), 3);
    let dark = json(&spotcal(&[
        "detect",
        p1.to_str().unwrap(),
        "--polarity",
        "dark",
    ]));
    assert_eq!(centres(&dark, 0).len(), 0);
    let laser = json(&spotcal(&["detect", p1.to_str().unwrap(), "--laser"]));
    assert_eq!(centres(&laser, 0).len(), 1);
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let d = dir();
    let text = d.join("not-an-image.png");
    std::fs::write(&text, "this is not a PNG").unwrap();
    assert_bad_input(
        &spotcal(&["detect", text.to_str().unwrap()]),
        "not-an-image.png",
    );
    let png = std::fs::read(write8("full.png")).unwrap();
    let cut = d.join("truncated.png");
    std::fs::write(&cut, &png[..png.len() / 2]).unwrap();
    assert_bad_input(
        &spotcal(&["detect", cut.to_str().unwrap()]),
        "truncated.png",
    );
    let empty = d.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    assert_bad_input(&spotcal(&["detect", empty.to_str().unwrap()]), "empty.png");
    let tiny = d.join("tiny.png");
    image::GrayImage::new(1, 1).save(&tiny).unwrap();
    assert_bad_input(&spotcal(&["detect", tiny.to_str().unwrap()]), "1x1");
    assert_bad_input(
        &spotcal(&["detect", "/no/such/image.png"]),
        "/no/such/image.png",
    );
    let png8 = write8("ok.png");
    assert_bad_input(
        &spotcal(&["detect", png8.to_str().unwrap(), "--threshold", "lots"]),
        "--threshold",
    );
    assert_bad_input(
        &spotcal(&[
            "detect",
            png8.to_str().unwrap(),
            "--min-area",
            "9",
            "--max-area",
            "3",
        ]),
        "min_area",
    );
    assert_bad_input(&spotcal(&["detect"]), "IMAGE");
    // A uniform image is not an error: it has no spots.
    let flat = d.join("flat.png");
    image::GrayImage::from_pixel(50, 40, Luma([90]))
        .save(&flat)
        .unwrap();
    let v = json(&spotcal(&["detect", flat.to_str().unwrap()]));
    assert_eq!(centres(&v, 0).len(), 0);
}

/// `--threads`: a crowded frame (2,500 spots) gives the same JSON on one and two
/// measuring threads; an out-of-range count is refused naming the option.
#[test]
fn threads_give_the_same_spots() {
    let p = dir().join("crowded.png");
    image::GrayImage::from_fn(200, 200, |x, y| {
        let on = x % 4 == 1 && y % 4 == 1;
        Luma([if on {
            120 + ((x * 7 + y * 13) % 100) as u8
        } else {
            10
        }])
    })
    .save(&p)
    .unwrap();
    let path = p.to_str().unwrap();
    let run = |threads: &str| {
        json(&spotcal(&[
            "detect",
            path,
            "--min-area",
            "1",
            "--threads",
            threads,
        ]))
    };
    let one = run("1");
    assert_eq!(one["images"][0]["spots"].as_array().unwrap().len(), 2500);
    assert_eq!(run("2"), one);
    assert_eq!(run("0"), one);
    assert_bad_input(&spotcal(&["detect", path, "--threads", "300"]), "--threads");
}
