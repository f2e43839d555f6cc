//! Tests of the whole pipeline: coverage against quadrature and brute force, derivatives,
//! blur, plane discs, validation, noise and reproducibility.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Point2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

use crate::blur::gaussian_kernel;
use crate::coverage::circle_rect_area;
use crate::plane::PlaneMap;
use crate::scene::validate;
use crate::*;

fn disc(cx: f64, cy: f64, radius: f64, amplitude: f64) -> Disc {
    Disc {
        centre: Point2::new(cx, cy),
        radius,
        amplitude,
    }
}

/// Ideal image of one disc with amplitude 1, no blur, no background.
fn coverage_image(width: u32, height: u32, d: Disc) -> Vec<f64> {
    let scene = SpotScene::new(width, height)
        .background(0.0)
        .blur_sigma(0.0)
        .disc(Disc {
            amplitude: 1.0,
            ..d
        });
    render_ideal(&scene).unwrap()
}

/// Compensated sum (the tests compare sums to 1e-10).
fn kahan_sum(values: &[f64]) -> f64 {
    let (mut sum, mut c) = (0.0, 0.0);
    for &v in values {
        let y = v - c;
        let t = sum + y;
        c = (t - sum) - y;
        sum = t;
    }
    sum
}

/// Midpoint-rule coverage of pixel (i, j) with n x n samples.
fn brute_force(d: &Disc, i: usize, j: usize, n: usize) -> f64 {
    let mut inside = 0usize;
    let r2 = d.radius * d.radius;
    for sj in 0..n {
        let y = j as f64 - 0.5 + (sj as f64 + 0.5) / n as f64 - d.centre.y;
        for si in 0..n {
            let x = i as f64 - 0.5 + (si as f64 + 0.5) / n as f64 - d.centre.x;
            if x * x + y * y < r2 {
                inside += 1;
            }
        }
    }
    inside as f64 / (n * n) as f64
}

#[test]
fn total_area_of_interior_discs_is_pi_r2() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..50 {
        let r = rng.random_range(0.05..12.0);
        let cx = rng.random_range(14.0..26.0);
        let cy = rng.random_range(14.0..26.0);
        let img = coverage_image(41, 41, disc(cx, cy, r, 1.0));
        let sum = kahan_sum(&img);
        assert!(
            (sum - PI * r * r).abs() < 1e-10,
            "r {r}: {sum} vs {}",
            PI * r * r
        );
        assert!(img.iter().all(|&v| (0.0..=1.0).contains(&v)));
    }
    // Large disc: still exact.
    let r = 180.0;
    let img = coverage_image(400, 400, disc(200.3, 199.8, r, 1.0));
    let sum = kahan_sum(&img);
    assert!((sum - PI * r * r).abs() < 1e-9, "{}", sum - PI * r * r);
}

#[test]
fn small_disc_inside_one_pixel() {
    let d = disc(3.1, 4.2, 0.25, 1.0);
    let img = coverage_image(8, 8, d);
    assert!((img[4 * 8 + 3] - PI * 0.0625).abs() < 1e-15);
    assert_eq!(img.iter().filter(|&&v| v != 0.0).count(), 1);
}

#[test]
fn straddling_pixels_match_brute_force() {
    // Generic sub-pixel centres (centres on the sample lattice's symmetry points
    // make the 1000 x 1000 midpoint rule itself err by up to 2e-5; those cases are
    // checked against closed forms in `symmetric_configurations`).
    let cases = [
        disc(5.123, 4.987, 2.345, 1.0),
        disc(6.013, 5.0271, 0.5, 1.0),
        disc(4.77, 6.31, 3.9, 1.0),
        disc(5.4711, 5.5293, 1.0137, 1.0),
        disc(5.2137, 4.9071, 0.7093, 1.0),
    ];
    let mut worst: f64 = 0.0;
    for d in cases {
        let img = coverage_image(12, 12, d);
        for (i, j) in [(5, 5), (4, 5), (6, 6), (3, 4), (7, 5), (5, 8), (2, 6)] {
            let want = brute_force(&d, i, j, 1000);
            let got = img[j * 12 + i];
            worst = worst.max((got - want).abs());
            assert!(
                (got - want).abs() < 1e-5,
                "{d:?} pixel ({i},{j}): {got} vs {want}"
            );
        }
    }
    println!("largest difference to the 1000 x 1000 midpoint rule: {worst:.2e}");
}

/// Coverage of pixel (i, j) by quadrature: x = cx + r sin(t) makes the chord
/// length smooth between its kinks, where composite Simpson converges fast.
fn quadrature(d: &Disc, i: usize, j: usize) -> f64 {
    let (cx, cy, r) = (d.centre.x, d.centre.y, d.radius);
    let (x0, x1) = ((i as f64 - 0.5).max(cx - r), (i as f64 + 0.5).min(cx + r));
    let (y0, y1) = (j as f64 - 0.5, j as f64 + 0.5);
    if x0 >= x1 {
        return 0.0;
    }
    let angle = |x: f64| ((x - cx) / r).clamp(-1.0, 1.0).asin();
    let (t0, t1) = (angle(x0), angle(x1));
    let mut cuts = vec![t0, t1];
    for y in [y0, y1] {
        if (y - cy).abs() < r {
            let t = ((y - cy).abs() / r).acos();
            cuts.extend([t, -t]);
        }
    }
    cuts.retain(|t| *t >= t0 && *t <= t1);
    cuts.sort_by(f64::total_cmp);
    let f = |t: f64| {
        let s = r * t.cos();
        ((cy + s).min(y1) - (cy - s).max(y0)).max(0.0) * s
    };
    let n = 2000;
    let mut total = 0.0;
    for w in cuts.windows(2) {
        let h = (w[1] - w[0]) / n as f64;
        let mut acc = f(w[0]) + f(w[1]);
        for k in 1..n {
            acc += f(w[0] + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        total += acc * h / 3.0;
    }
    total
}

#[test]
fn coverage_matches_quadrature_to_1e12() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let d = disc(
            rng.random_range(8.0..9.0),
            rng.random_range(8.0..9.0),
            rng.random_range(0.1..6.0),
            1.0,
        );
        let img = coverage_image(18, 18, d);
        for j in 0..18 {
            for i in 0..18 {
                let err = (img[j * 18 + i] - quadrature(&d, i, j)).abs();
                worst = worst.max(err);
                assert!(err < 1e-12, "{d:?} ({i},{j}): {err:e}");
            }
        }
    }
    println!("largest difference to quadrature: {worst:.2e}");
}

#[test]
fn symmetric_configurations() {
    // Centre on a pixel centre: 8-fold symmetry.
    let img = coverage_image(21, 21, disc(10.0, 10.0, 4.3, 1.0));
    for j in 0..21usize {
        for i in 0..21usize {
            let v = img[j * 21 + i];
            for (a, b) in [(20 - i, j), (i, 20 - j), (j, i)] {
                assert!((v - img[b * 21 + a]).abs() < 1e-13);
            }
        }
    }
    // Centre on a pixel corner: the four pixels around it are equal.
    let img = coverage_image(20, 20, disc(9.5, 9.5, 0.8, 1.0));
    let v = img[9 * 20 + 9];
    for idx in [9 * 20 + 10, 10 * 20 + 9, 10 * 20 + 10] {
        assert!((img[idx] - v).abs() < 1e-15);
    }
    assert!((4.0 * v - PI * 0.64).abs() < 1e-13);
}

/// Length of the chord of `d` on the segment `{x} x [y0, y1]`.
fn edge_length(d: &Disc, x: f64, y0: f64, y1: f64) -> f64 {
    let h2 = d.radius * d.radius - (x - d.centre.x).powi(2);
    if h2 <= 0.0 {
        return 0.0;
    }
    let s = h2.sqrt();
    ((d.centre.y + s).min(y1) - (d.centre.y - s).max(y0)).max(0.0)
}

/// Exact d(coverage)/d(cx) of every pixel: L(x0) - L(x1) over the pixel's left and
/// right edges (moving the disc right is moving the pixel left).
fn coverage_dx(width: usize, height: usize, d: &Disc) -> Vec<f64> {
    let mut out = vec![0.0; width * height];
    for j in 0..height {
        for i in 0..width {
            let (x0, y0) = (i as f64 - 0.5, j as f64 - 0.5);
            out[j * width + i] =
                edge_length(d, x0, y0, y0 + 1.0) - edge_length(d, x0 + 1.0, y0, y0 + 1.0);
        }
    }
    out
}

#[test]
fn centre_derivative_is_smooth_and_exact() {
    let step = 1e-4;
    // Circles kept >= 0.13 px from tangency with pixel edges, where the area is only
    // C^1 (its second derivative has a square-root singularity).
    for base in [
        disc(7.21, 6.77, 3.13, 1.0),
        disc(7.0, 7.0, 2.37, 1.0),
        disc(6.52, 7.49, 0.83, 1.0),
    ] {
        let plus = coverage_image(
            15,
            15,
            Disc {
                centre: base.centre + nalgebra::Vector2::new(step, 0.0),
                ..base
            },
        );
        let minus = coverage_image(
            15,
            15,
            Disc {
                centre: base.centre - nalgebra::Vector2::new(step, 0.0),
                ..base
            },
        );
        let want = coverage_dx(15, 15, &base);
        for (idx, w) in want.iter().enumerate() {
            let fd = (plus[idx] - minus[idx]) / (2.0 * step);
            assert!((fd - w).abs() < 1e-6, "{base:?} pixel {idx}: {fd} vs {w}");
        }
    }
}

#[test]
fn blurred_image_derivative_by_finite_differences() {
    // What the Fisher-information code does: central differences of render_ideal.
    let (w, h, amp, step) = (24usize, 20usize, 200.0, 1e-4);
    let base = disc(11.3, 9.71, 3.95, amp); // >= 0.15 px from tangency
    let scene = |d: Disc| SpotScene::new(w as u32, h as u32).disc(d);
    let shift = nalgebra::Vector2::new(step, 0.0);
    let plus = render_ideal(&scene(Disc {
        centre: base.centre + shift,
        ..base
    }))
    .unwrap();
    let minus = render_ideal(&scene(Disc {
        centre: base.centre - shift,
        ..base
    }))
    .unwrap();
    let dcov: Vec<f64> = coverage_dx(w, h, &base).iter().map(|v| amp * v).collect();
    let want = full_frame_blur(&dcov, w, h, &gaussian_kernel(0.8, 1000));
    let mut worst: f64 = 0.0;
    for (idx, wv) in want.iter().enumerate() {
        let fd = (plus[idx] - minus[idx]) / (2.0 * step);
        worst = worst.max((fd - wv).abs());
    }
    println!("blurred derivative, largest FD error: {worst:.2e} DN/px (amplitude {amp})");
    assert!(worst < 1e-6 * amp);
}

#[test]
fn partially_outside_disc_is_clipped() {
    // Disc centred on the top-left pixel centre: only the part with x >= -0.5 and
    // y >= -0.5 is on the sensor.
    let d = disc(0.0, 0.0, 3.0, 1.0);
    let img = coverage_image(10, 10, d);
    let sum = kahan_sum(&img);
    let want = circle_rect_area(-0.5, 20.0, -0.5, 20.0, 3.0);
    assert!((sum - want).abs() < 1e-12);
    // Far outside: nothing, no panic.
    let img = coverage_image(10, 10, disc(-50.0, 4.0, 3.0, 1.0));
    assert!(img.iter().all(|&v| v == 0.0));
    let img = coverage_image(10, 10, disc(1e11, -1e11, 1e3, 1.0));
    assert!(img.iter().all(|&v| v == 0.0));
}

#[test]
fn blur_preserves_flux_far_from_border() {
    for sigma in [0.5, 0.8, 2.3] {
        let (r, amp) = (4.2, 100.0);
        let scene = SpotScene::new(64, 48)
            .background(0.0)
            .blur_sigma(sigma)
            .disc(disc(30.37, 22.81, r, amp));
        let img = render_ideal(&scene).unwrap();
        let sum = kahan_sum(&img);
        assert!(
            (sum - amp * PI * r * r).abs() < 1e-9,
            "sigma {sigma}: {}",
            sum - amp * PI * r * r
        );
    }
}

/// Zero-padded full-frame separable convolution, for reference.
fn full_frame_blur(src: &[f64], width: usize, height: usize, kernel: &[f64]) -> Vec<f64> {
    let half = kernel.len() as isize / 2;
    let mut tmp = vec![0.0; src.len()];
    for y in 0..height {
        for x in 0..width {
            let mut acc = 0.0;
            for t in -half..=half {
                let xs = x as isize - t;
                if xs >= 0 && (xs as usize) < width {
                    acc += kernel[(t + half) as usize] * src[y * width + xs as usize];
                }
            }
            tmp[y * width + x] = acc;
        }
    }
    let mut out = vec![0.0; src.len()];
    for y in 0..height {
        for x in 0..width {
            let mut acc = 0.0;
            for t in -half..=half {
                let ys = y as isize - t;
                if ys >= 0 && (ys as usize) < height {
                    acc += kernel[(t + half) as usize] * tmp[ys as usize * width + x];
                }
            }
            out[y * width + x] = acc;
        }
    }
    out
}

#[test]
fn local_blur_equals_full_frame_blur() {
    let (w, h) = (30usize, 20usize);
    let discs = [
        disc(1.2, 2.7, 3.3, 50.0),
        disc(27.9, 18.4, 2.1, 80.0),
        disc(15.0, 10.0, 4.0, 20.0),
        disc(16.0, 12.0, 1.5, 30.0),
    ];
    for sigma in [0.8, 1.9] {
        let mut scene = SpotScene::new(w as u32, h as u32)
            .background(5.0)
            .blur_sigma(sigma);
        let mut coverage = vec![0.0; w * h];
        for d in discs {
            scene = scene.disc(d);
            let c = coverage_image(w as u32, h as u32, d);
            for (acc, v) in coverage.iter_mut().zip(c) {
                *acc += d.amplitude * v;
            }
        }
        let want = full_frame_blur(&coverage, w, h, &gaussian_kernel(sigma, 1000));
        let got = render_ideal(&scene).unwrap();
        for (g, wv) in got.iter().zip(&want) {
            assert!((g - 5.0 - wv).abs() < 1e-11);
        }
    }
}

#[test]
fn no_blur_is_amplitude_times_coverage_plus_background() {
    let d = disc(6.3, 5.8, 2.7, 40.0);
    let img = render_ideal(
        &SpotScene::new(14, 12)
            .blur_sigma(0.0)
            .background(12.0)
            .disc(d),
    )
    .unwrap();
    let cov = coverage_image(14, 12, d);
    for (v, c) in img.iter().zip(&cov) {
        assert!((v - (12.0 + 40.0 * c)).abs() < 1e-12);
    }
}

fn perspective() -> Matrix3<f64> {
    // Camera looking obliquely at a plane in millimetres.
    Matrix3::new(
        800.0, 120.0, 20_000.0, -60.0, 700.0, 15_000.0, 0.05, 0.12, 100.0,
    )
}

#[test]
fn plane_disc_under_similarity_matches_image_disc() {
    // image = 4 * plane + (10, 12): a plane disc of radius 2 is an image disc of
    // radius 8 centred at 4 * (3, 2) + (10, 12).
    let h = Matrix3::new(4.0, 0.0, 10.0, 0.0, 4.0, 12.0, 0.0, 0.0, 1.0);
    let scene = SpotScene::new(48, 40)
        .background(0.0)
        .blur_sigma(0.0)
        .supersample(64)
        .image_from_plane(h)
        .plane_disc(PlaneDisc {
            centre: Point2::new(3.0, 2.0),
            radius: 2.0,
            amplitude: 1.0,
        });
    let got = render_ideal(&scene).unwrap();
    let want = coverage_image(48, 40, disc(22.0, 20.0, 8.0, 1.0));
    let sum = kahan_sum(&got);
    assert!((sum - PI * 64.0).abs() < 0.02, "{sum}");
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 0.02);
    }
    // Neither the sign nor the scale of the homography matters.
    let mut flipped = scene.clone();
    flipped.image_from_plane = Some(-h);
    assert_eq!(render_ideal(&flipped).unwrap(), got);
    flipped.image_from_plane = Some(h * 3e-3);
    let scaled = render_ideal(&flipped).unwrap();
    // Only rounding changes.
    let worst = scaled
        .iter()
        .zip(&got)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst}");
}

fn shoelace_area(h: &Matrix3<f64>, d: &PlaneDisc, n: usize) -> (f64, Vec<Point2<f64>>) {
    let pts: Vec<Point2<f64>> = (0..n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            let p = h * Vector3::new(
                d.centre.x + d.radius * t.cos(),
                d.centre.y + d.radius * t.sin(),
                1.0,
            );
            Point2::new(p.x / p.z, p.y / p.z)
        })
        .collect();
    let mut area = 0.0;
    for k in 0..n {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        area += a.x * b.y - b.x * a.y;
    }
    (0.5 * area.abs(), pts)
}

#[test]
fn perspective_plane_disc_area_and_bounds() {
    let h = perspective();
    let d = PlaneDisc {
        centre: Point2::new(5.0, 3.0),
        radius: 3.0,
        amplitude: 1.0,
    };
    let (want_area, boundary) = shoelace_area(&h, &d, 20_000);
    let map = PlaneMap::new(&h).unwrap();
    let (x_lo, x_hi, y_lo, y_hi) = map.disc_image_bounds(&d, 0).unwrap();
    let eps = 1e-9 * (x_hi - x_lo);
    for p in &boundary {
        assert!(p.x >= x_lo - eps && p.x <= x_hi + eps && p.y >= y_lo - eps && p.y <= y_hi + eps);
    }
    // The box is tight.
    let max_x = boundary.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let min_y = boundary.iter().map(|p| p.y).fold(f64::MAX, f64::min);
    assert!((max_x - x_hi).abs() < 1e-4 && (min_y - y_lo).abs() < 1e-4);

    let scene = SpotScene::new(400, 300)
        .background(0.0)
        .blur_sigma(0.0)
        .supersample(32)
        .image_from_plane(h)
        .plane_disc(d);
    let img = render_ideal(&scene).unwrap();
    let sum = kahan_sum(&img);
    assert!(want_area > 100.0);
    assert!(
        (sum - want_area).abs() < 2e-3 * want_area,
        "{sum} vs {want_area}"
    );
    // Nothing outside the padded box.
    for (idx, &v) in img.iter().enumerate() {
        if v != 0.0 {
            let (i, j) = ((idx % 400) as f64, (idx / 400) as f64);
            assert!(i + 0.5 >= x_lo && i - 0.5 <= x_hi && j + 0.5 >= y_lo && j - 0.5 <= y_hi);
        }
    }
}

#[test]
fn plane_disc_errors() {
    let pd = PlaneDisc {
        centre: Point2::new(0.0, 0.0),
        radius: 1.0,
        amplitude: 10.0,
    };
    let base = SpotScene::new(32, 32).plane_disc(pd);
    assert!(matches!(
        render_ideal(&base),
        Err(RenderError::InvalidHomography { .. })
    ));
    let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0);
    assert!(matches!(
        render_ideal(&base.clone().image_from_plane(singular)),
        Err(RenderError::InvalidHomography { .. })
    ));
    let mut nan = Matrix3::identity();
    nan[(0, 1)] = f64::NAN;
    assert!(matches!(
        render_ideal(&base.clone().image_from_plane(nan)),
        Err(RenderError::InvalidHomography { .. })
    ));
    // The vanishing line x = 0.5 of the plane cuts the disc.
    let horizon = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -0.5);
    assert_eq!(
        render_ideal(&base.clone().image_from_plane(horizon)),
        Err(RenderError::BeyondHorizon { index: 0 })
    );
    // Moving the disc away from the vanishing line fixes it.
    let far = SpotScene::new(32, 32)
        .image_from_plane(horizon)
        .plane_disc(PlaneDisc {
            centre: Point2::new(3.0, 0.0),
            ..pd
        });
    assert!(render_ideal(&far).is_ok());
}

#[test]
fn parameter_validation() {
    let ok = SpotScene::new(16, 16).disc(disc(8.0, 8.0, 2.0, 50.0));
    assert!(render_ideal(&ok).is_ok());
    let bad = [
        SpotScene::new(0, 16),
        SpotScene::new(16, 0),
        SpotScene::new(1 << 14, (1 << 12) + 1),
        ok.clone().background(-1.0),
        ok.clone().background(f64::NAN),
        ok.clone().blur_sigma(-0.1),
        ok.clone().blur_sigma(f64::INFINITY),
        ok.clone().noise_sigma(f64::NAN),
        ok.clone().max_value(0.0),
        ok.clone().max_value(f64::INFINITY),
        ok.clone().supersample(0),
        ok.clone().disc(disc(1.0, 1.0, -1.0, 1.0)),
        ok.clone().disc(disc(1.0, 1.0, f64::NAN, 1.0)),
        ok.clone().disc(disc(1.0, 1.0, 1.0, -3.0)),
        ok.clone().disc(disc(f64::INFINITY, 1.0, 1.0, 3.0)),
        ok.clone().plane_disc(PlaneDisc {
            centre: Point2::new(0.0, 0.0),
            radius: -1.0,
            amplitude: 1.0,
        }),
    ];
    for scene in bad {
        let err = render_ideal(&scene).unwrap_err();
        assert!(matches!(err, RenderError::InvalidParameter { .. }), "{err}");
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(render(&scene, &mut rng).is_err());
    }
    // 2^26 pixels exactly is allowed (not rendered here: just validated).
    assert!(validate(&SpotScene::new(1 << 13, 1 << 13)).is_ok());
}

#[test]
fn same_seed_same_frame() {
    let scene = SpotScene::new(64, 48)
        .disc(disc(20.3, 17.9, 5.0, 120.0))
        .disc(disc(44.0, 30.1, 3.0, 80.0));
    let a = render(&scene, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
    let b = render(&scene, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
    let c = render(&scene, &mut ChaCha8Rng::seed_from_u64(43)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(
        a.iter()
            .all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v))
    );
}

#[test]
fn saturation_and_clamping() {
    let scene = SpotScene::new(40, 40)
        .background(3.0)
        .noise_sigma(5.0)
        .disc(disc(20.0, 20.0, 8.0, 1000.0));
    let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    assert_eq!(img[20 * 40 + 20], 255.0);
    assert!(img.iter().filter(|&&v| v == 255.0).count() > 100);
    assert!(img.contains(&0.0), "background 3 with noise 5 clamps at 0");
    assert!(
        img.iter()
            .all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v))
    );
    // A fractional ceiling is rounded down.
    let img = render(
        &scene.clone().max_value(100.7),
        &mut ChaCha8Rng::seed_from_u64(5),
    )
    .unwrap();
    assert_eq!(img.iter().copied().fold(0.0, f64::max), 100.0);
    // Without noise, render is the rounded ideal image.
    let quiet = scene.noise_sigma(0.0).max_value(4095.0);
    let ideal = render_ideal(&quiet).unwrap();
    let img = render(&quiet, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    for (a, b) in img.iter().zip(&ideal) {
        assert_eq!(*a, b.round());
    }
}

#[test]
fn noise_statistics() {
    let scene = SpotScene::new(200, 200).background(100.0).noise_sigma(3.0);
    let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let n = img.len() as f64;
    let mean = img.iter().sum::<f64>() / n;
    let var = img.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Rounding adds 1/12 DN^2 of variance.
    let want_var = 9.0 + 1.0 / 12.0;
    assert!((mean - 100.0).abs() < 0.05, "{mean}");
    assert!((var / want_var - 1.0).abs() < 0.03, "{var}");
}

#[test]
fn gray_conversions() {
    let scene = SpotScene::new(33, 21).disc(disc(16.2, 10.7, 6.0, 300.0));
    let img = render(&scene, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let g8 = to_gray8(&img, 33, 21).unwrap();
    let g16 = to_gray16(&img, 33, 21, 257.0).unwrap();
    assert_eq!((g16.width(), g16.height()), (33, 21));
    for (idx, v) in img.iter().enumerate() {
        let (x, y) = ((idx % 33) as u32, (idx / 33) as u32);
        assert_eq!(f64::from(g8.get_pixel(x, y)[0]), *v);
        assert_eq!(f64::from(g16.get_pixel(x, y)[0]), v * 257.0);
    }
    assert!(matches!(
        to_gray8(&img, 33, 20),
        Err(RenderError::LengthMismatch {
            expected: 660,
            got: 693
        })
    ));
    assert!(matches!(
        to_gray8(&[1.5], 1, 1),
        Err(RenderError::InvalidPixel { index: 0, .. })
    ));
    assert!(matches!(
        to_gray8(&[0.0, 256.0], 2, 1),
        Err(RenderError::InvalidPixel { index: 1, .. })
    ));
    assert!(matches!(
        to_gray8(&[f64::NAN], 1, 1),
        Err(RenderError::InvalidPixel { .. })
    ));
    assert!(to_gray16(&[1.0], 1, 1, 0.0).is_err());
    assert!(to_gray16(&[f64::INFINITY], 1, 1, 1.0).is_err());
    let g = to_gray16(&[-3.0, 1e9, 2.4], 3, 1, 1.0).unwrap();
    assert_eq!(g.into_raw(), vec![0, 65535, 2]);
}
