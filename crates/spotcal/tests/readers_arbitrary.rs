//! Issue 13: every reader of `spotcal::io` on arbitrary bytes, and on valid files with one
//! number replaced by an extreme value, returns a value or an error: never a panic. (The
//! `fuzz/` targets explore the same readers for minutes; this runs in CI in seconds.)

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use spotcal::io;

type Reader = fn(&Path) -> bool;

/// Each reader, as "did it return Ok".
const READERS: [(&str, Reader); 13] = [
    ("layout", |p| io::read_layout(p).is_ok()),
    ("calibration", |p| io::read_calibration(p).is_ok()),
    ("intrinsics", |p| io::read_intrinsics(p).is_ok()),
    ("pairs", |p| io::read_pairs(p).is_ok()),
    ("laser samples", |p| io::read_laser_samples(p).is_ok()),
    ("handeye poses", |p| io::read_handeye_poses(p).is_ok()),
    ("pdtpm geometry", |p| io::read_geometry(p).is_ok()),
    ("pdtpm measurements", |p| io::read_measurements(p).is_ok()),
    ("target", |p| io::read_target(p).is_ok()),
    ("calibration images", |p| {
        io::read_calibration_images(p).is_ok()
    }),
    ("robot poses", |p| io::read_robot_poses(p).is_ok()),
    ("eye-in-hand plan", |p| {
        io::read_plan(p, spotcal::handeye_images::Setup::EyeInHand).is_ok()
    }),
    ("eye-to-hand plan", |p| {
        io::read_plan(p, spotcal::handeye_images::Setup::EyeToHand).is_ok()
    }),
];

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-arbitrary-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(format!("{tag}.txt"))
}

/// Valid inputs of the readers, to mutate: the repository's fixtures.
fn seeds() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let mut out = Vec::new();
    for sub in ["planar", "pdtpm", "homography"] {
        if let Ok(entries) = std::fs::read_dir(root.join(sub)) {
            // truth.json is the generator's record, not an input of any reader.
            for e in entries.flatten().filter(|e| e.file_name() != "truth.json") {
                if let Ok(t) = std::fs::read_to_string(e.path()) {
                    out.push(t);
                }
            }
        }
    }
    let rigid = r#"{"rotation": [[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]], "translation": [10.5, -20, 300]}"#;
    out.push(format!(
        r#"{{"samples": [{{"base_from_ee": {rigid}, "pixel": [512.25, 300.5]}}, {{"base_from_ee": {rigid}, "pixel": [100, 700]}}]}}"#
    ));
    out.push(format!(
        r#"{{"poses": [{{"base_from_ee": {rigid}, "camera_from_target": {rigid}}}, {{"base_from_ee": {rigid}, "camera_from_target": {rigid}}}]}}"#
    ));
    out.push(format!(
        r#"{{"poses": [{{"image": "a.png", "base_from_ee": {rigid}}}, {{"image": "b.png", "base_from_ee": {rigid}}}]}}"#
    ));
    out.push(format!(
        r#"{{"poses": [{{"base_from_ee": {rigid}}}], "ee_from_camera": {rigid}, "base_from_target": {rigid}, "camera_from_base": {rigid}, "ee_from_target": {rigid}, "pixel_sigma": 0.05}}"#
    ));
    out.push(r#"{"image_size": [1024, 768], "camera_matrix": [[2048, 0, 511.5], [0, 2048, 383.5], [0, 0, 1]], "dist_coeffs": [0.1, 0, 0, 0, 0]}"#.into());
    out.push("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [500., 0., 320., 0., 500., 240., 0., 0., 1.]\ndistortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 5\n  dt: d\n  data: [0.1, 0., 0., 0., 0.]\n".into());
    out
}

/// Replace the `k`-th number of `text` by `value`.
fn replace_number(text: &str, k: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut starts = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let prev_ok = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if prev_ok
            && (c.is_ascii_digit()
                || (c == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)))
        {
            let s = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            starts.push((s, i));
        } else {
            i += 1;
        }
    }
    if starts.is_empty() {
        return text.to_owned();
    }
    let (s, e) = starts[k % starts.len()];
    format!("{}{}{}", &text[..s], value, &text[e..])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn readers_never_panic_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let p = scratch("bytes");
        std::fs::write(&p, &bytes).unwrap();
        for (_, read) in READERS {
            let _ = read(&p);
        }
    }

    #[test]
    fn readers_never_panic_on_an_extreme_number(
        seed in any::<prop::sample::Index>(),
        k in 0usize..400,
        value in prop::sample::select(vec![
            "1e308", "-1e308", "1e300", "1e-320", "0", "-0", "-1", "4294967296",
            "18446744073709551616", "1e20", "0.5", "-7", "1e6", "3.0e-9",
        ]),
    ) {
        let seeds = seeds();
        let text = replace_number(&seeds[seed.index(seeds.len())], k, value);
        let p = scratch("number");
        std::fs::write(&p, &text).unwrap();
        for (_, read) in READERS {
            let _ = read(&p);
        }
    }
}

#[test]
fn the_seeds_are_read_by_some_reader() {
    // Guards the mutation test: its inputs start valid, so the mutations test the checks.
    for (i, t) in seeds().iter().enumerate() {
        let p = scratch(&format!("seed{i}"));
        std::fs::write(&p, t).unwrap();
        assert!(
            READERS.iter().any(|(_, read)| read(&p)),
            "seed {i} is read by no reader"
        );
    }
}
