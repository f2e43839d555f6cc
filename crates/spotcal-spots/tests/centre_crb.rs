//! Seeded Monte Carlo: sub-pixel centres against the Cramér-Rao bound.
//!
//! Fronto-parallel discs of radius 3-10 px at random sub-pixel positions, blur sigma
//! 0.8 px, peak 220 DN over a 12 DN background (amplitude 208), read noise 1.5 DN,
//! 8-bit quantisation, rendered by `spotcal_spots::render`. The bound for each image is
//! `[F^-1]` for the parameters (cx, cy, r, amplitude, background), with the Fisher
//! matrix `F = J^T J / sigma^2` from central differences of `render_ideal` and
//! `sigma^2 = 1.5^2 + 1/12` (read noise plus quantisation). Every trial also checks that
//! exactly one spot is found and that the 16-bit copy (values x 257) gives the same centre.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{DMatrix, Point2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spotcal_render::{Disc, SpotScene, render, render_ideal};
use spotcal_spots::{Detector, DetectorConfig, FrameView};

const AMPLITUDE: f64 = 208.0;
const BACKGROUND: f64 = 12.0;
const NOISE: f64 = 1.5;
const BLUR: f64 = 0.8;
const TRIALS: usize = 300;

fn scene(size: u32, c: Point2<f64>, r: f64, a: f64, bg: f64) -> SpotScene {
    SpotScene::new(size, size)
        .background(bg)
        .blur_sigma(BLUR)
        .noise_sigma(NOISE)
        .disc(Disc {
            centre: c,
            radius: r,
            amplitude: a,
        })
}

/// CRB variances of (cx, cy) for one image.
fn crb(size: u32, c: Point2<f64>, r: f64) -> [f64; 2] {
    let base =
        |c: Point2<f64>, r: f64, a: f64, bg: f64| render_ideal(&scene(size, c, r, a, bg)).unwrap();
    let h = 1e-4;
    let diff = |p: Vec<f64>, m: Vec<f64>, step: f64| -> Vec<f64> {
        p.iter()
            .zip(&m)
            .map(|(a, b)| (a - b) / (2.0 * step))
            .collect()
    };
    let cols = [
        diff(
            base(c + nalgebra::Vector2::new(h, 0.0), r, AMPLITUDE, BACKGROUND),
            base(c - nalgebra::Vector2::new(h, 0.0), r, AMPLITUDE, BACKGROUND),
            h,
        ),
        diff(
            base(c + nalgebra::Vector2::new(0.0, h), r, AMPLITUDE, BACKGROUND),
            base(c - nalgebra::Vector2::new(0.0, h), r, AMPLITUDE, BACKGROUND),
            h,
        ),
        diff(
            base(c, r + h, AMPLITUDE, BACKGROUND),
            base(c, r - h, AMPLITUDE, BACKGROUND),
            h,
        ),
        diff(
            base(c, r, AMPLITUDE + 1.0, BACKGROUND),
            base(c, r, AMPLITUDE - 1.0, BACKGROUND),
            1.0,
        ),
        diff(
            base(c, r, AMPLITUDE, BACKGROUND + 1.0),
            base(c, r, AMPLITUDE, BACKGROUND - 1.0),
            1.0,
        ),
    ];
    let n = cols[0].len();
    let j = DMatrix::from_fn(n, 5, |i, k| cols[k][i]);
    let sigma2 = NOISE * NOISE + 1.0 / 12.0;
    let cov = (j.transpose() * &j / sigma2).try_inverse().unwrap();
    [cov[(0, 0)], cov[(1, 1)]]
}

#[test]
fn centres_reach_the_bound_without_bias_in_8_and_16_bit() {
    let detector = Detector::new(DetectorConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for radius in [3.0, 5.0, 7.0, 10.0] {
        let size = (2.0 * radius + 24.0) as u32;
        let mid = size as f64 / 2.0;
        let (mut se, mut sb, mut crb_var, mut sc, mut rep) = (
            [0.0f64; 2],
            [0.0f64; 2],
            [0.0f64; 2],
            [0.0f64; 2],
            [0.0f64; 2],
        );
        for _ in 0..TRIALS {
            let c = Point2::new(
                mid + rng.random_range(-0.5..0.5),
                mid + rng.random_range(-0.5..0.5),
            );
            let img = render(&scene(size, c, radius, AMPLITUDE, BACKGROUND), &mut rng).unwrap();
            let img8: Vec<u8> = img.iter().map(|&v| v as u8).collect();
            let img16: Vec<u16> = img.iter().map(|&v| v as u16 * 257).collect();
            let n = size as usize;
            let s8 = detector
                .detect_view(&FrameView::new(&img8, n, n).unwrap())
                .unwrap();
            let s16 = detector
                .detect_view(&FrameView::new(&img16, n, n).unwrap())
                .unwrap();
            assert_eq!(s8.len(), 1, "r = {radius}: {} spots", s8.len());
            assert_eq!(s16.len(), 1);
            let e = s8[0].centre - c;
            assert!(e.norm() < 0.5, "r = {radius}: missed by {e:?}");
            assert!(
                (s8[0].centre - s16[0].centre).norm() < 1e-6,
                "8 vs 16 bit: {:?} vs {:?}",
                s8[0].centre,
                s16[0].centre
            );
            let b = crb(size, c, radius);
            let ec = s8[0].centroid - c;
            let std = s8[0]
                .centre_std
                .expect("the disc fit reports its uncertainty");
            for k in 0..2 {
                rep[k] += std[k] * std[k];
                sc[k] += ec[k] * ec[k];
                se[k] += e[k] * e[k];
                sb[k] += e[k];
                crb_var[k] += b[k];
            }
        }
        let t = TRIALS as f64;
        for (k, axis) in ["x", "y"].iter().enumerate() {
            let rms = (se[k] / t).sqrt();
            let bound = (crb_var[k] / t).sqrt();
            let bias = sb[k] / t;
            let centroid = (sc[k] / t).sqrt() / bound;
            eprintln!(
                "r = {radius:>4}: {axis} RMS {rms:.5} px, CRB {bound:.5} px, ratio {:.3}, bias {bias:+.5} px (centroid alone: {centroid:.2} x CRB)",
                rms / bound
            );
            assert!(
                rms <= 1.5 * bound,
                "r = {radius} {axis}: RMS {rms} > 1.5 x CRB {bound}"
            );
            assert!(bias.abs() < 0.002, "r = {radius} {axis}: bias {bias}");
            // The reported standard deviations are honest: they match the spread, erring
            // high by 5-20 % (the residual variance includes the disc model's mismatch).
            let reported = (rep[k] / t).sqrt() / rms;
            eprintln!("          reported std / Monte Carlo RMS = {reported:.3}");
            assert!(
                (0.8..1.35).contains(&reported),
                "r = {radius} {axis}: reported {reported}"
            );
        }
    }
}
