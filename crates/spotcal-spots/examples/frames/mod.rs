//! The frames of `benches/detect.rs`, shared with the `bench_frames` example that writes
//! them as PNG for the OpenCV baseline.

use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_render::{Disc, SpotScene, render};

/// 1024 x 768, 8 bit, 7 LEDs of radius 4-8 px, 208 DN over 12 DN, blur 0.8 px, read
/// noise 1.5 DN (seed 1).
pub fn leds_1024x768() -> Vec<u8> {
    let leds = [
        (200.3, 150.7, 6.0),
        (420.8, 180.2, 5.0),
        (610.5, 140.9, 7.0),
        (300.1, 400.4, 4.0),
        (520.6, 420.3, 8.0),
        (760.2, 380.8, 6.5),
        (880.9, 600.1, 5.5),
    ];
    let mut scene = SpotScene::new(1024, 768);
    for (x, y, r) in leds {
        scene = scene.disc(Disc {
            centre: Point2::new(x, y),
            radius: r,
            amplitude: 208.0,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    render(&scene, &mut rng)
        .expect("valid scene")
        .iter()
        .map(|&v| v as u8)
        .collect()
}

/// 1024 x 1024: 200 DN at every pixel of odd row and odd column, 10 DN elsewhere
/// (262,144 isolated one-pixel spots).
pub fn lattice_1024() -> Vec<u8> {
    (0..1024 * 1024)
        .map(|i| {
            if (i % 1024) % 2 == 1 && (i / 1024) % 2 == 1 {
                200
            } else {
                10
            }
        })
        .collect()
}
