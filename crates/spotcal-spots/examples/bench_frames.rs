//! Write the frames of `benches/detect.rs` as PNG, for the OpenCV baseline
//! (`tools/opencv_baseline/detect_baseline.py bench DIR`):
//! `cargo run --release -p spotcal-spots --example bench_frames -- DIR`.

// An example may panic on a broken invariant: that is its failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod frames;

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&dir).expect("output folder");
    for (name, w, h, data) in [
        ("leds_1024x768.png", 1024, 768, frames::leds_1024x768()),
        ("isolated_262k.png", 1024, 1024, frames::lattice_1024()),
    ] {
        let img = image::GrayImage::from_raw(w, h, data).expect("sized");
        img.save(dir.join(name)).expect("written");
        println!("{}", dir.join(name).display());
    }
}
