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
    for cfg in [
        DetectorConfig::default()
            .polarity(Polarity::Dark)
            .min_area(40),
        DetectorConfig::default().polarity(Polarity::Dark),
    ] {
        ukatc_dots(cfg);
    }
}

fn ukatc_dots(cfg: DetectorConfig) {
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

/// Convex hull (Andrew's monotone chain), counter-clockwise in (x, y), as indices.
fn hull(p: &[Point2<f64>]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x).then(p[a].y.total_cmp(&p[b].y)));
    let cross = |o: usize, a: usize, b: usize| {
        (p[a].x - p[o].x) * (p[b].y - p[o].y) - (p[a].y - p[o].y) * (p[b].x - p[o].x)
    };
    let mut h: Vec<usize> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let order: Vec<usize> = if pass == 0 {
            idx.clone()
        } else {
            idx.iter().rev().copied().collect()
        };
        for i in order {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], i) <= 0.0 {
                h.pop();
            }
            h.push(i);
        }
        h.pop();
    }
    h
}

/// The 6 x 6 grid in a ViSP photo: the circle-sized spots, the four corners of their
/// convex hull (its sharpest vertices), the homography of the unit grid onto them, and
/// the spot nearest each projected node. Returns the 36 centres in grid order, or why
/// the grid was not found.
fn visp_grid(spots: &[Spot]) -> Result<Vec<Point2<f64>>, String> {
    use spotcal_geometry::homography;
    // Circles are 180-700 px above the threshold, round, away from the border; dirt
    // specks are below 100 px, the map beside the sheet is ragged.
    let disc = |s: &Spot| {
        (100..3000).contains(&s.area)
            && !s.touches_border
            && s.ellipse.is_some_and(|e| e.axis_ratio() > 0.6)
    };
    let discs: Vec<Point2<f64>> = spots.iter().filter(|s| disc(s)).map(|s| s.centre).collect();
    // Grid members have two or more neighbours at about the pitch (the median
    // nearest-neighbour distance); a blob of the map beside the sheet has fewer.
    let nn = |p: &Point2<f64>| {
        discs
            .iter()
            .map(|q| (p - q).norm())
            .filter(|&d| d > 0.0)
            .fold(f64::INFINITY, f64::min)
    };
    let mut dists: Vec<f64> = discs.iter().map(nn).collect();
    dists.sort_by(f64::total_cmp);
    let pitch = dists.get(dists.len() / 2).copied().ok_or("no discs")?;
    let pts: Vec<Point2<f64>> = discs
        .iter()
        .filter(|p| {
            discs
                .iter()
                .filter(|q| (*p - *q).norm() > 0.0 && (*p - *q).norm() < 1.6 * pitch)
                .count()
                >= 2
        })
        .copied()
        .collect();
    let h = hull(&pts);
    if h.len() < 4 {
        return Err(format!("hull of {} points", h.len()));
    }
    let angle = |k: usize| {
        let (a, b, c) = (
            pts[h[(k + h.len() - 1) % h.len()]],
            pts[h[k]],
            pts[h[(k + 1) % h.len()]],
        );
        let (u, v) = (a - b, c - b);
        (u.dot(&v) / (u.norm() * v.norm())).acos()
    };
    let mut by_angle: Vec<usize> = (0..h.len()).collect();
    by_angle.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
    let mut corners: Vec<usize> = by_angle[..4].to_vec();
    corners.sort_unstable(); // hull order
    let image: Vec<Point2<f64>> = corners.iter().map(|&k| pts[h[k]]).collect();
    let unit = [(0.0, 0.0), (5.0, 0.0), (5.0, 5.0), (0.0, 5.0)].map(|(x, y)| Point2::new(x, y));
    let coarse = homography::dlt(&image, &unit).map_err(|e| e.to_string())?;
    let mut centres = Vec::new();
    for j in 0..6 {
        for i in 0..6 {
            let node = coarse
                .to_image(&Point2::new(i as f64, j as f64))
                .ok_or("node at infinity")?;
            // Exactly one spot of any size near the node: no split, no miss. (Within 0.4
            // pitch: the four corners fix the perspective, not the lens distortion.)
            let near: Vec<&Spot> = spots
                .iter()
                .filter(|s| (s.centre - node).norm() < 0.4 * pitch && s.area >= 30)
                .collect();
            match near.as_slice() {
                [s] if disc(s) => centres.push(s.centre),
                _ => {
                    return Err(format!(
                        "node ({i}, {j}) at {node:?}: {} spots near",
                        near.len()
                    ));
                }
            }
        }
    }
    Ok(centres)
}

#[test]
fn visp_circle_grids_give_the_36_circles_once_each() {
    use spotcal_geometry::homography;
    // OpenCV 5.1 findCirclesGrid((6, 6), SYMMETRIC) centres through cv2.findHomography
    // (tools/opencv_baseline/detect_baseline.py circles): RMS px per photo.
    let opencv_rms = [0.23676, 0.33943, 0.25727, 0.34847, 0.30840];
    for (k, cv) in opencv_rms.iter().enumerate() {
        let name = format!("visp-circles/circles-0{}.jpg", k + 1);
        let Some((_, spots)) = detect(&name, DetectorConfig::default().polarity(Polarity::Dark))
        else {
            return;
        };
        let centres = visp_grid(&spots).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Each circle exactly once: the 36 nodes hold 36 distinct spots.
        for (a, p) in centres.iter().enumerate() {
            assert!(
                centres[a + 1..].iter().all(|q| (p - q).norm() > 5.0),
                "{name}"
            );
        }
        let plane: Vec<Point2<f64>> = (0..36)
            .map(|n| Point2::new(34.0 * (n % 6) as f64, 34.0 * (n / 6) as f64))
            .collect();
        let fit = homography::estimate(&centres, &plane).unwrap();
        let rms = fit.homography.rms_image_error(&centres, &plane).unwrap();
        eprintln!("{name}: 36/36 circles, homography RMS {rms:.5} px (OpenCV {cv:.5})");
        // No worse than OpenCV's centres in any photo.
        assert!(rms <= *cv, "{name}: RMS {rms} vs OpenCV {cv}");
    }
}

#[test]
fn large_beam_is_found_in_the_default_mode() {
    // The HeNe beam (260 px across at the threshold) is larger than the background
    // tiles; the crowded-tile pass keeps it out of the background.
    let Some((_, spots)) = detect("laserbeamsize/t-hene.pgm", DetectorConfig::default()) else {
        return;
    };
    let beam = spots
        .iter()
        .max_by_key(|s| s.area)
        .expect("at least one spot");
    assert!(beam.area > 50_000, "{beam:?}");
    let published = Point2::new(2.44 / 3.75e-3, 1.84 / 3.75e-3);
    let d = beam.centre - published;
    assert!(d.norm() < 2.5, "{:?} vs {published:?}", beam.centre);
    // Nothing else of any size: the rest is the 3-px hot spot in the corner.
    assert!(
        spots.iter().filter(|s| s.area > 20).count() == 1,
        "{spots:#?}"
    );
}
