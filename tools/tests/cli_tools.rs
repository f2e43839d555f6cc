//! `spotcal-tools render-leds` and `homography-pairs` from the command line.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn tools(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spotcal-tools"))
        .args(args)
        .output()
        .unwrap()
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-tools-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn render_leds_writes_image_truth_and_intrinsics_reproducibly() {
    let layout = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/planar/layout.json");
    let d = dir();
    let run = |name: &str, extra: &[&str]| {
        let img = d.join(format!("{name}.png"));
        let truth = d.join(format!("{name}.json"));
        let k = d.join(format!("{name}-k.json"));
        let mut args = vec![
            "render-leds",
            "--layout",
            layout.to_str().unwrap(),
            "--pose=-5,700,0.1",
            "--seed",
            "3",
            "-o",
            img.to_str().unwrap(),
            "--truth",
            truth.to_str().unwrap(),
            "--intrinsics",
            k.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = tools(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (
            std::fs::read(&img).unwrap(),
            std::fs::read_to_string(&truth).unwrap(),
            std::fs::read_to_string(&k).unwrap(),
        )
    };
    let (a, ta, ka) = run("a", &["--hide", "V2", "--strays", "1"]);
    let (b, tb, _) = run("b", &["--hide", "V2", "--strays", "1"]);
    assert_eq!(a, b, "same seed, same bytes");
    assert_eq!(ta, tb);
    let truth: serde_json::Value = serde_json::from_str(&ta).unwrap();
    assert_eq!(truth["leds"].as_array().unwrap().len(), 6);
    assert_eq!(truth["pose"], serde_json::json!([-5.0, 700.0, 0.1]));
    let k: serde_json::Value = serde_json::from_str(&ka).unwrap();
    assert_eq!(k["camera_matrix"][0][0], 2048.0);
    let img = image::load_from_memory(&a).unwrap();
    assert_eq!((img.width(), img.height()), (1024, 768));
    let (c, _, _) = run(
        "c",
        &[
            "--bit-depth",
            "16",
            "--distortion=-0.1,0,0,0",
            "--focal",
            "1800",
        ],
    );
    let img16 = image::load_from_memory(&c).unwrap();
    assert!(matches!(img16, image::DynamicImage::ImageLuma16(_)));
    for bad in [
        vec![
            "render-leds",
            "--layout",
            layout.to_str().unwrap(),
            "--pose",
            "1,2",
            "-o",
            "/tmp/x.png",
        ],
        vec![
            "render-leds",
            "--layout",
            "/no/layout.json",
            "--pose",
            "0,690,0",
            "-o",
            "/tmp/x.png",
        ],
        vec![
            "render-leds",
            "--layout",
            layout.to_str().unwrap(),
            "--pose",
            "0,690,0",
            "--hide",
            "V9",
            "-o",
            "/tmp/x.png",
        ],
    ] {
        let out = tools(&bad);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert_eq!(
            String::from_utf8_lossy(&out.stderr)
                .trim_end()
                .lines()
                .count(),
            1
        );
    }
}

#[test]
fn laser_noise_study_writes_both_figures_and_recovers_noise_free() {
    let out = dir().join("laser-study");
    let o = tools(&[
        "noise-study",
        "laser",
        "--trials",
        "3",
        "--noise",
        "0:0.5:0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["fig6.csv", "fig6.svg", "fig7.csv", "fig7.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("fig6.csv")).unwrap();
    // 2 noise levels x (2 methods x 2 stages) rows plus the header.
    assert_eq!(csv.lines().count(), 9);
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (noise, rot, trans): (f64, f64, f64) = (
            f[0].parse().unwrap(),
            f[3].parse().unwrap(),
            f[4].parse().unwrap(),
        );
        assert_eq!(f[5], "3", "every trial produced an estimate: {line}");
        if noise == 0.0 {
            assert!(rot < 1e-6 && trans < 1e-6, "noise-free: {line}");
        } else {
            assert!(rot > 0.0 && trans > 0.0 && rot < 100.0, "{line}");
        }
    }
    let fig7 = std::fs::read_to_string(out.join("fig7.csv")).unwrap();
    assert_eq!(fig7.lines().count(), 1 + 10 * 4);
    // Same seed, same bytes.
    let again = dir().join("laser-study-2");
    let o = tools(&[
        "noise-study",
        "laser",
        "--trials",
        "3",
        "--noise",
        "0:0.5:0.5",
        "--no-samples",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(out.join("fig6.csv")).unwrap(),
        std::fs::read(again.join("fig6.csv")).unwrap()
    );
    let bad = tools(&[
        "noise-study",
        "laser",
        "--noise",
        "1:0:0.1",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn laser_samples_are_valid_contract_input() {
    let out = dir().join("laser-samples");
    let o = tools(&[
        "laser-samples",
        "--noise",
        "0.5",
        "--seed",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = spotcal::io::read_laser_samples(&out.join("samples.json")).unwrap();
    assert_eq!(s.len(), 50);
    let cam = spotcal::io::read_intrinsics(&out.join("intrinsics.json")).unwrap();
    let cal =
        spotcal::laser::calibrate(&cam, &s, &spotcal::laser::CalibrationConfig::default()).unwrap();
    assert!(cal.rms_px > 0.3 && cal.rms_px < 1.0, "rms {}", cal.rms_px);
}

#[test]
fn pdtpm_study_and_measurements() {
    let out = dir().join("pdtpm-study");
    let o = tools(&[
        "study-pdtpm",
        "--trials",
        "3",
        "--poses",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("pdtpm.csv")).unwrap();
    // 3 trials x 2 selections x 4 models.
    assert_eq!(csv.lines().count(), 1 + 24);
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .skip(3)
            .map(|x| x.parse().unwrap())
            .collect();
        // Mean and max held-out position error fall by at least 20x; rank 18.
        assert!(f[0] / f[4] > 20.0 && f[1] / f[5] > 20.0, "{line}");
        assert_eq!(f[8], 18.0);
    }
    assert!(out.join("pdtpm.svg").exists());
    let m = dir().join("pdtpm-data");
    let o = tools(&[
        "pdtpm-measurements",
        "--seed",
        "3",
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let nominal = spotcal::io::read_geometry(&m.join("nominal.json")).unwrap();
    let data = spotcal::io::read_measurements(&m.join("measurements.json")).unwrap();
    assert_eq!(data.len(), 40);
    let cal =
        spotcal::kinematics::calibration::calibrate(&nominal, &data, &Default::default()).unwrap();
    assert!(cal.rms_after.readings < cal.rms_before.readings / 20.0);
}
