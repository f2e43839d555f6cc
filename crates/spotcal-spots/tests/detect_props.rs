//! Property tests: the detector never panics on any image, decoding never panics on
//! any bytes, and a rendered disc is found once, where it is.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point2;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal_render::{Disc, SpotScene, render};
use spotcal_spots::{
    Detector, DetectorConfig, Frame, FrameView, LaserConfig, Polarity, SpotsError,
};

fn check<T: spotcal_spots::Pixel>(data: &[T], w: usize, h: usize) -> Result<(), TestCaseError> {
    let view = FrameView::new(data, w, h).unwrap();
    for cfg in [
        DetectorConfig::default(),
        DetectorConfig::default()
            .polarity(Polarity::Dark)
            .min_area(1),
        DetectorConfig::default().laser(LaserConfig::default()),
        DetectorConfig::default().threshold(spotcal_spots::Threshold::Otsu),
    ] {
        match Detector::new(cfg).unwrap().detect_view(&view) {
            Ok(spots) => {
                for s in spots {
                    prop_assert!(s.centre.x.is_finite() && s.centre.y.is_finite());
                    prop_assert!(
                        s.centre.x >= -0.5 && s.centre.x <= w as f64 - 0.5,
                        "{:?}",
                        s.centre
                    );
                    prop_assert!(
                        s.centre.y >= -0.5 && s.centre.y <= h as f64 - 0.5,
                        "{:?}",
                        s.centre
                    );
                }
            }
            Err(SpotsError::TooSmall { .. }) => prop_assert!(w < 3 || h < 3),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn any_small_8_bit_image(w in 0usize..24, h in 0usize..24, seed in any::<u64>(), sparse in any::<bool>()) {
        // Pixels from a seed: either uniform noise or a dark frame with a few bright pixels.
        let mut s = seed | 1;
        let data: Vec<u8> = (0..w * h).map(|_| {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            if sparse { if s % 17 == 0 { 255 } else { (s % 8) as u8 } } else { s as u8 }
        }).collect();
        check(&data, w, h)?;
    }

    #[test]
    fn any_small_16_bit_image(w in 3usize..20, h in 3usize..20, data in prop::collection::vec(any::<u16>(), 400)) {
        check(&data[..w * h], w, h)?;
    }

    #[test]
    fn arbitrary_bytes_never_panic_the_decoder(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let _ = Frame::decode(&bytes);
    }

    #[test]
    fn a_rendered_disc_is_found_once_where_it_is(
        cx in 20.0..44.0f64, cy in 20.0..44.0f64, r in 2.0..9.0f64, amp in 60.0..230.0f64, seed in any::<u64>(),
    ) {
        let scene = SpotScene::new(64, 64).disc(Disc { centre: Point2::new(cx, cy), radius: r, amplitude: amp });
        let img: Vec<u8> = render(&scene, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap().iter().map(|&v| v as u8).collect();
        let spots = Detector::new(DetectorConfig::default()).unwrap().detect_view(&FrameView::new(&img, 64, 64).unwrap()).unwrap();
        prop_assert_eq!(spots.len(), 1);
        // Six times a rough centre standard deviation: 0.0044 px for r = 3 at 208 DN
        // (the CRB test), scaling as 1 / amplitude and 1 / sqrt(perimeter). Accuracy
        // itself is the CRB test's job; this checks "found once, where it is".
        let sigma = 0.0044 * (208.0 / amp) * (3.0 / r).sqrt();
        let err = (spots[0].centre - Point2::new(cx, cy)).norm();
        prop_assert!(err < 6.0 * sigma * std::f64::consts::SQRT_2, "{:?} vs ({cx}, {cy}): {err} px", spots[0].centre);
        prop_assert!((spots[0].radius - r).abs() < 0.3, "radius {} vs {r}", spots[0].radius);
        if let Some(e) = &spots[0].ellipse {
            prop_assert!((e.centre - Point2::new(cx, cy)).norm() < 0.1);
            prop_assert!(e.axis_ratio() > 0.9);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// A spot's measurement reads its own window only (the run index, not a scan of every
    /// component): adding far-away spots anywhere else changes nothing about it but the
    /// reported standard deviation, which scales with the frame's one noise figure.
    #[test]
    fn a_spot_does_not_depend_on_far_away_spots(
        cx in 20.0..28.0f64, cy in 20.0..28.0f64, seed in any::<u64>(), extra in 1usize..40,
    ) {
        let disc = Disc { centre: Point2::new(cx, cy), radius: 4.0, amplitude: 200.0 };
        let alone = SpotScene::new(160, 120).noise_sigma(0.0).disc(disc);
        let mut crowded = alone.clone();
        let mut s = seed | 1;
        for _ in 0..extra {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            // Beyond x = 64: more than the window margin and the grown region away.
            let (x, y) = (70.0 + (s % 80) as f64, 6.0 + ((s >> 20) % 108) as f64);
            crowded = crowded.disc(Disc { centre: Point2::new(x, y), radius: 1.5, amplitude: 150.0 });
        }
        let find = |scene: &SpotScene| {
            let px: Vec<u8> = render(scene, &mut ChaCha8Rng::seed_from_u64(7)).unwrap().iter().map(|&v| v as u8).collect();
            // A fixed threshold: the background estimate itself sees the whole frame.
            Detector::new(DetectorConfig::default().threshold(spotcal_spots::Threshold::Value(60.0)))
                .unwrap()
                .detect_view(&FrameView::new(&px, 160, 120).unwrap())
                .unwrap()
                .into_iter()
                .find(|s| s.bbox[2] < 40)
                .map(|mut s| {
                    // The one frame-wide figure: the noise behind the reported std.
                    s.centre_std = None;
                    s
                })
        };
        prop_assert_eq!(find(&alone), find(&crowded));
    }
}

#[test]
fn truncated_and_non_image_files_are_errors() {
    let scene = SpotScene::new(32, 32).disc(Disc {
        centre: Point2::new(16.0, 16.0),
        radius: 4.0,
        amplitude: 200.0,
    });
    let px = render(&scene, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let img = spotcal_render::to_gray8(&px, 32, 32).unwrap();
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    assert!(Frame::decode(&png).is_ok());
    for cut in [0, 8, 30, png.len() / 2, png.len() - 5] {
        assert!(
            matches!(Frame::decode(&png[..cut]), Err(SpotsError::Decode { .. })),
            "cut at {cut}"
        );
    }
    assert!(
        Frame::decode(b"P5\n2 2\n255\n\x01").is_err(),
        "truncated PGM"
    );
    assert!(Frame::decode(b"hello, world").is_err());
}

/// With the `serde` feature, spots and configurations survive a JSON round trip, and a
/// partial configuration takes the defaults.
#[cfg(feature = "serde")]
#[test]
fn serde_round_trips() {
    let cfg = DetectorConfig::default()
        .min_area(5)
        .polarity(spotcal_spots::Polarity::Dark);
    let text = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<DetectorConfig>(&text).unwrap(), cfg);
    let partial: DetectorConfig = serde_json::from_str(r#"{"min_area": 7}"#).unwrap();
    assert_eq!(partial, DetectorConfig::default().min_area(7));
    let scene = SpotScene::new(48, 40).disc(Disc {
        centre: Point2::new(20.3, 18.6),
        radius: 5.0,
        amplitude: 200.0,
    });
    let px: Vec<u8> = render(&scene, &mut ChaCha8Rng::seed_from_u64(2))
        .unwrap()
        .iter()
        .map(|&v| v as u8)
        .collect();
    let view = FrameView::new(&px, 48, 40).unwrap();
    let spots = Detector::new(DetectorConfig::default())
        .unwrap()
        .detect_view(&view)
        .unwrap();
    assert!(!spots.is_empty());
    let text = serde_json::to_string(&spots).unwrap();
    let back: Vec<spotcal_spots::Spot> = serde_json::from_str(&text).unwrap();
    // serde_json's default float parser may be one ulp off: compare to 1e-14.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * a.abs().max(1.0);
    assert_eq!(back.len(), spots.len());
    for (b, s) in back.iter().zip(&spots) {
        assert!(close(b.centre.x, s.centre.x) && close(b.centre.y, s.centre.y));
        assert!(close(b.radius, s.radius) && close(b.amplitude, s.amplitude));
        assert_eq!(
            (b.area, b.bbox, b.method, b.saturated),
            (s.area, s.bbox, s.method, s.saturated)
        );
        assert_eq!(b.contour.len(), s.contour.len());
        assert_eq!(b.ellipse.is_some(), s.ellipse.is_some());
    }
}
