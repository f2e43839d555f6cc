//! Prints every spot (`{:?}`) the detector finds on a fixed set of frames under several
//! configurations: the LED and lattice frames of the benchmarks, 12 crowded 512 x 512
//! frames of blurred discs (300-4,700 discs of radius 0.5-6 px, seeded) and 6 frames of
//! 6,000 tiny discs, each with the default, dark, no-contour, disc-fit, no-deblend and
//! `min_area(1)` configurations. A change meant to keep the detector's output must keep
//! this output byte for byte:
//!
//! ```text
//! cargo run --release -p spotcal-spots --example dump_spots > before.txt   # old commit
//! cargo run --release -p spotcal-spots --example dump_spots -- 1 2 3 > after.txt
//! ```
//!
//! Arguments are measuring-thread counts: each frame and configuration is printed once per
//! count (none: the default).
#![allow(clippy::unwrap_used, clippy::expect_used)]
#[path = "frames/mod.rs"]
mod frames;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_spots::{CentreChoice, Detector, DetectorConfig, Frame, Polarity};
use std::io::Write;

fn crowd(seed: u64, n: usize, w: usize, h: usize, rmax: f64) -> Vec<u8> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut img = vec![0f64; w * h];
    for _ in 0..n {
        let (cx, cy) = (
            rng.random_range(0.0..w as f64),
            rng.random_range(0.0..h as f64),
        );
        let r = rng.random_range(0.5..rmax);
        let a = rng.random_range(30.0..200.0);
        let (x0, x1) = (
            (cx - r - 3.0).max(0.0) as usize,
            ((cx + r + 3.0) as usize).min(w - 1),
        );
        let (y0, y1) = (
            (cy - r - 3.0).max(0.0) as usize,
            ((cy + r + 3.0) as usize).min(h - 1),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                let v = 1.0 / (1.0 + ((d - r) / 0.6).exp());
                img[y * w + x] += a * v;
            }
        }
    }
    img.iter()
        .map(|v| {
            (v + 10.0 + rng.random_range(-2.0..2.0))
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn main() {
    let threads: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let threads = if threads.is_empty() {
        vec![usize::MAX]
    } else {
        threads
    };
    let mut out = std::io::BufWriter::new(std::io::stdout());
    let mut set: Vec<(String, usize, usize, Vec<u8>)> = vec![
        ("leds".into(), 1024, 768, frames::leds_1024x768()),
        ("lattice".into(), 1024, 1024, frames::lattice_1024()),
    ];
    for s in 0..12 {
        set.push((
            format!("crowd{s}"),
            512,
            512,
            crowd(s, 300 + 400 * s as usize, 512, 512, 6.0),
        ));
    }
    for s in 0..6 {
        set.push((
            format!("tiny{s}"),
            1024,
            512,
            crowd(100 + s, 6000, 1024, 512, 2.0),
        ));
    }
    for (name, w, h, data) in &set {
        let frame = Frame::gray8(*w, *h, data.clone()).unwrap();
        let cfgs = [
            ("default", DetectorConfig::default()),
            ("dark", DetectorConfig::default().polarity(Polarity::Dark)),
            ("nocontour", DetectorConfig::default().contours(false)),
            (
                "disc",
                DetectorConfig::default().centre(CentreChoice::DiscFit),
            ),
            ("nodeblend", DetectorConfig::default().deblend(false)),
            ("min1", DetectorConfig::default().min_area(1)),
            (
                "min1nc",
                DetectorConfig::default().min_area(1).contours(false),
            ),
        ];
        for (cname, cfg) in cfgs {
            for &t in &threads {
                let cfg = if t == usize::MAX { cfg } else { cfg.threads(t) };
                let spots = Detector::new(cfg).unwrap().detect(&frame).unwrap();
                writeln!(out, "{name} {cname} {}", spots.len()).unwrap();
                for s in &spots {
                    writeln!(out, "{s:?}").unwrap();
                }
            }
        }
    }
}
