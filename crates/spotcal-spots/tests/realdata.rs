//! The detector on real images from `../shared/realdata/` (read in place; each test
//! skips with a printed reason when the folder is absent). What is asserted is what the
//! folder's README allows: published centres, spot counts, no merged pair where the
//! LEDs are separable, no crash on 16-bit star fields.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point2;
use spotcal_spots::{Detector, DetectorConfig, Frame, LaserConfig, Polarity, Spot};
use spotcal_testkit::realdata;

fn detect(rel: &str, cfg: DetectorConfig) -> Option<(Frame, Vec<Spot>)> {
    let path = realdata(rel)?;
    let frame = Frame::decode(&std::fs::read(path).unwrap()).unwrap();
    let spots = Detector::new(cfg).unwrap().detect(&frame).unwrap();
    Some((frame, spots))
}

/// Every expected point has its own spot within `tol` px (no two share one).
fn assert_matched(spots: &[Spot], expected: &[(f64, f64)], tol: f64) {
    let mut used = vec![false; spots.len()];
    for &(x, y) in expected {
        let p = Point2::new(x, y);
        let (i, d) = spots
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, s)| (i, (s.centre - p).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a spot left");
        assert!(d < tol, "nearest spot to ({x}, {y}) is {d:.2} px away");
        used[i] = true;
    }
}

#[test]
fn smocap_image_10_four_saturated_leds() {
    let Some((frame, spots)) = detect("smocap/image_10.png", DetectorConfig::default()) else {
        return;
    };
    assert_eq!(frame.bit_depth(), 8);
    assert_eq!(spots.len(), 4, "{spots:#?}");
    // README cross-check centroids (background-subtracted, above DN 100).
    assert_matched(
        &spots,
        &[
            (805.8, 694.5),
            (847.3, 726.8),
            (807.9, 729.0),
            (768.0, 731.7),
        ],
        1.0,
    );
    assert!(spots.iter().all(|s| s.saturated));
}

#[test]
fn smocap_two_markers_bright_and_faint() {
    let Some((_, spots)) = detect("smocap/2_markers_diff_01.png", DetectorConfig::default()) else {
        return;
    };
    assert_eq!(
        spots.len(),
        7,
        "4 bright + 3 faint LEDs, no floor texture: {spots:#?}"
    );
    assert_matched(
        &spots,
        &[
            (1337.5, 527.3),
            (1348.7, 545.4),
            (1331.7, 555.7),
            (1359.8, 563.3),
            (1332.5, 182.3),
            (1346.3, 206.6),
            (1325.6, 221.8),
        ],
        1.0,
    );
}

#[test]
fn smocap_flare_case_is_deblended_into_four_leds() {
    let Some((_, spots)) = detect(
        "smocap/f111_cam1_detect_fail.png",
        DetectorConfig::default(),
    ) else {
        return;
    };
    // The two lower LEDs, ~22 px apart, merge below DN 120: each must have its own spot.
    assert_matched(
        &spots,
        &[
            (878.4, 496.1),
            (876.5, 517.7),
            (856.8, 515.7),
            (873.9, 539.2),
        ],
        1.5,
    );
    let bright = spots.iter().filter(|s| s.peak > 100.0).count();
    assert_eq!(bright, 4, "only the 4 LEDs are bright: {spots:#?}");
    let merged = Detector::new(DetectorConfig::default().deblend(false))
        .unwrap()
        .detect(
            &Frame::decode(
                &std::fs::read(realdata("smocap/f111_cam1_detect_fail.png").unwrap()).unwrap(),
            )
            .unwrap(),
        )
        .unwrap();
    assert!(
        merged.iter().filter(|s| s.peak > 100.0).count() < 4,
        "without deblending the flare joins them"
    );
}

#[test]
fn laser_spots_match_the_published_centres() {
    let laser = DetectorConfig::default().laser(LaserConfig::default());
    // Published laserbeamsize centre (2.44, 1.84) mm at 3.75 um/px, rounded to
    // 0.01 mm: +-1.3 px per axis.
    if let Some((_, s)) = detect("laserbeamsize/t-hene.pgm", laser) {
        assert_eq!(s.len(), 1);
        let (x, y) = (2.44 / 3.75e-3, 1.84 / 3.75e-3);
        assert!(
            (s[0].centre.x - x).abs() < 1.3 && (s[0].centre.y - y).abs() < 1.3,
            "{:?}",
            s[0].centre
        );
        assert!(
            (s[0].centre - Point2::new(651.26, 491.84)).norm() < 1.5,
            "ISO 11146 cross-check: {:?}",
            s[0].centre
        );
    }
    // A TEM00 spot with a vertical smear stripe: the spot is at (652.0, 517.8), the
    // second-moment centre (505 px) is pulled off by the stripe.
    if let Some((_, s)) = detect("laserbeamsize/TEM00_150mm.pgm", laser) {
        assert_eq!(s.len(), 1);
        assert!(
            (s[0].centre - Point2::new(652.0, 517.8)).norm() < 1.0,
            "{:?}",
            s[0].centre
        );
    }
    // A partly saturated spot on a raised background: centroid above 10 % of max.
    if let Some((_, s)) = detect("laserbeamsize/k-400mm.png", laser) {
        assert_eq!(s.len(), 1);
        assert!(
            (s[0].centre - Point2::new(653.3, 394.6)).norm() < 1.0,
            "{:?}",
            s[0].centre
        );
        assert!(s[0].saturated);
    }
}

#[test]
fn tetra3_star_fields_in_16_bit() {
    for (name, median) in [
        ("tetra3/2019-07-29T204726_Alt60_Azi45_Try1.tiff", 2256.0),
        ("tetra3/2019-07-29T204726_Alt40_Azi-45_Try1.tiff", 6416.0),
    ] {
        let Some((frame, spots)) = detect(name, DetectorConfig::default()) else {
            return;
        };
        assert_eq!(frame.bit_depth(), 16);
        assert_eq!((frame.width(), frame.height()), (1024, 768));
        // "Dozens of near-point stars": more than 10, far fewer than noise would give.
        assert!(
            (10..300).contains(&spots.len()),
            "{name}: {} spots",
            spots.len()
        );
        // Star backgrounds sit near the README's median level (gradient and vignetting
        // move them, but not by a factor).
        let mut bgs: Vec<f64> = spots.iter().map(|s| s.background).collect();
        bgs.sort_by(f64::total_cmp);
        let m = bgs[bgs.len() / 2];
        assert!(
            (m / median - 1.0).abs() < 0.5,
            "{name}: background {m} vs {median}"
        );
        assert!(
            spots
                .iter()
                .all(|s| s.centre.x.is_finite() && s.centre.y.is_finite())
        );
    }
}

#[test]
fn ukatc_dot_grid_finds_the_1260_complete_dots() {
    let cfg = DetectorConfig::default()
        .polarity(Polarity::Dark)
        .min_area(40);
    let Some((_, spots)) = detect("ukatc-dotgrid/distcor_01-edited-cropped.bmp", cfg) else {
        return;
    };
    // 45 x 28 complete interior dots of ~81+ px (README cross-check); nothing else.
    let complete: Vec<_> = spots
        .iter()
        .filter(|s| !s.touches_border && s.area > 90)
        .collect();
    assert_eq!(complete.len(), 1260, "{} complete dots", complete.len());
    // Nearest-neighbour pitch 21.5 px.
    let mut nn: Vec<f64> = complete
        .iter()
        .map(|a| {
            complete
                .iter()
                .filter(|b| !std::ptr::eq(*a, **b))
                .map(|b| (a.centre - b.centre).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    nn.sort_by(f64::total_cmp);
    let pitch = nn[nn.len() / 2];
    assert!((pitch - 21.5).abs() < 0.3, "pitch {pitch}");
}
