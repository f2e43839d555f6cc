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
