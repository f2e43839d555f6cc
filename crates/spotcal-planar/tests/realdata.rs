//! Real images from `../shared/realdata/` (read in place; skipped with a printed reason
//! when absent): the visp 6 x 6 circle grid (34 mm pitch) and smocap's 4-LED marker.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point2;
use spotcal_geometry::homography::{self, MlConfig};
use spotcal_planar::identify::{self, Handedness, IdentifyConfig, Observation, ViewModel};
use spotcal_planar::{Led, LedLayout};
use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity};
use spotcal_testkit::realdata;

fn grid() -> LedLayout {
    let leds = (0..36)
        .map(|i| Led {
            id: format!("c{}{}", i / 6, i % 6),
            position: Point2::new(34.0 * (i % 6) as f64, 34.0 * (i / 6) as f64),
        })
        .collect();
    LedLayout::new(8.0, leds).unwrap()
}

#[test]
fn visp_circle_grid_homography_residuals() {
    for k in 1..=5 {
        let Some(path) = realdata(&format!("visp-circles/circles-0{k}.jpg")) else {
            return;
        };
        let frame = Frame::decode(&std::fs::read(&path).unwrap()).unwrap();
        // What a user runs: dark polarity, defaults otherwise (dirt specks included).
        let spots = Detector::new(DetectorConfig::default().polarity(Polarity::Dark))
            .unwrap()
            .detect(&frame)
            .unwrap();
        let centres: Vec<Point2<f64>> = spots.iter().map(|s| s.centre).collect();
        let obs: Vec<Observation> = spots
            .iter()
            .map(|s| Observation::from_spot(s, s.centre, 0.05))
            .collect();
        let layout = grid();
        let id = match identify::in_image(&obs, &layout, &IdentifyConfig::default()) {
            Ok(id) => id,
            Err(e) => panic!("circles-0{k}: {e}"),
        };
        assert!(id.ambiguous, "the grid is symmetric");
        let img: Vec<_> = id.matches.iter().map(|m| centres[m.spot]).collect();
        let pl: Vec<_> = id
            .matches
            .iter()
            .map(|m| layout.leds()[m.led].position)
            .collect();
        let h = homography::harker(&img, &pl).unwrap();
        let ml = homography::refine_ml(&h, &img, &pl, &MlConfig::default()).unwrap();
        let rms_mm = (img
            .iter()
            .zip(&pl)
            .map(|(p, q)| (ml.homography.to_plane(p).unwrap() - q).norm_squared())
            .sum::<f64>()
            / img.len() as f64)
            .sqrt();
        eprintln!(
            "circles-0{k}: {} of 36 circles identified, homography RMS {:.5} px, {:.3} mm",
            id.matches.len(),
            ml.rms_px,
            rms_mm
        );
        // The anchor: OpenCV 5.1 findCirclesGrid finds all 36, and a homography from the
        // grid to its centres leaves these RMS (tools/opencv_baseline/detect_baseline.py
        // circles; the same with spotcal's ML homography on OpenCV's centres). The
        // residual is mostly the print and the lens, not the centres, so centres a few
        // hundredths of a pixel apart fit it 1 % better or worse: spotcal's must fit it no
        // worse in every photo.
        let opencv = [0.23676, 0.33943, 0.25727, 0.34847, 0.30840][k - 1];
        assert_eq!(
            id.matches.len(),
            36,
            "circles-0{k}: {} identified",
            id.matches.len()
        );
        assert!(
            ml.rms_px <= opencv,
            "circles-0{k}: {} px against OpenCV's {opencv} px",
            ml.rms_px
        );
    }
}

#[test]
fn smocap_marker_m0_is_identified() {
    let Some(path) = realdata("smocap/image_10.png") else {
        return;
    };
    let frame = Frame::decode(&std::fs::read(&path).unwrap()).unwrap();
    let spots = Detector::new(DetectorConfig::default())
        .unwrap()
        .detect(&frame)
        .unwrap();
    let centres: Vec<Point2<f64>> = spots.iter().map(|s| s.centre).collect();
    let obs: Vec<Observation> = spots
        .iter()
        .map(|s| Observation::from_spot(s, s.centre, 0.05))
        .collect();
    // smocap's m0: (0, 0), (0, 45), (0, -45), (40, 0) mm: mirror-symmetric about y = 0.
    let p = [(0.0, 0.0), (0.0, 45.0), (0.0, -45.0), (40.0, 0.0)];
    let layout = LedLayout::new(
        3.0,
        p.iter()
            .enumerate()
            .map(|(i, &(x, y))| Led {
                id: format!("m{i}"),
                position: Point2::new(x, y),
            })
            .collect(),
    )
    .unwrap();
    // Four LEDs with three on a line: no homography can be checked. The ceiling camera
    // looks straight down, so the view is a similarity, known to about a pixel (lens
    // distortion, the LEDs' blooming).
    let config = IdentifyConfig::default()
        .model(ViewModel::Similarity)
        .handedness(Handedness::Any)
        .tolerance(1.5);
    let id = identify::in_image(&obs, &layout, &config).unwrap();
    assert_eq!(id.matches.len(), 4);
    assert!(id.ambiguous, "m0 is mirror-symmetric");
    assert!(
        identify::in_image(&obs, &layout, &IdentifyConfig::default()).is_err(),
        "a 4-LED marker under an unknown homography is refused"
    );
    // The centre LED (0, 0) is unique under the symmetry: the spot near (807.9, 729.0)
    // (README cross-check), between the other three.
    let centre_spot = id.matches.iter().find(|m| m.led == 0).unwrap().spot;
    assert!(
        (centres[centre_spot] - Point2::new(807.9, 729.0)).norm() < 1.0,
        "{:?}",
        centres[centre_spot]
    );
    // Three of m0's LEDs are collinear, so m0 defines no homography (calibrate() says
    // so); the ceiling camera looks straight down, so the residual is that of a 2-D
    // similarity (rotation, scale, translation) from the layout to the spots.
    let img: Vec<_> = id.matches.iter().map(|m| centres[m.spot]).collect();
    let pl: Vec<_> = id
        .matches
        .iter()
        .map(|m| layout.leds()[m.led].position)
        .collect();
    let (ci, cp) = (mean(&img), mean(&pl));
    let si: f64 = img.iter().map(|p| (p - ci).norm_squared()).sum();
    let sp: f64 = pl.iter().map(|p| (p - cp).norm_squared()).sum();
    let scale = (si / sp).sqrt();
    let moved: Vec<_> = img.iter().map(|p| Point2::from(p - ci)).collect();
    // The image's y axis points down: the view may be mirrored, so fit both hands.
    let fit = [1.0, -1.0]
        .iter()
        .map(|hand| {
            let scaled: Vec<_> = pl
                .iter()
                .map(|p| Point2::new((p.x - cp.x) * scale, hand * (p.y - cp.y) * scale))
                .collect();
            spotcal_geometry::rigid::fit_rigid_2d(&scaled, &moved, None).unwrap()
        })
        .min_by(|a, b| a.rms.total_cmp(&b.rms))
        .unwrap();
    eprintln!(
        "smocap m0: identified, {scale:.3} px/mm, similarity residual {:.2} px RMS",
        fit.rms
    );
    assert!(fit.rms < 1.0, "residual {} px", fit.rms);
    assert!(scale > 0.5 && scale < 3.0);
}

fn mean(p: &[Point2<f64>]) -> Point2<f64> {
    Point2::from(
        p.iter()
            .fold(nalgebra::Vector2::zeros(), |a, q| a + q.coords)
            / p.len() as f64,
    )
}

/// The ukatc precision dot grid (0.5 mm pitch): 1260 complete interior dots, 45 x 28
/// (README cross-check), identified through the lattice.
#[test]
fn ukatc_dot_grid_is_identified() {
    let Some(dir) = realdata("ukatc-dotgrid") else {
        return;
    };
    let Some(path) = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bmp")))
    else {
        return;
    };
    let frame = Frame::decode(&std::fs::read(&path).unwrap()).unwrap();
    let spots = Detector::new(
        DetectorConfig::default()
            .polarity(Polarity::Dark)
            .reject_border(true),
    )
    .unwrap()
    .detect(&frame)
    .unwrap();
    let obs: Vec<Observation> = spots
        .iter()
        .map(|s| Observation::from_spot(s, s.centre, 0.05))
        .collect();
    let layout = spotcal_testkit::planar::ukatc_layout();
    let t = std::time::Instant::now();
    let id = identify::in_image(
        &obs,
        &layout,
        &IdentifyConfig::default().handedness(Handedness::Any),
    );
    let elapsed = t.elapsed();
    let id = match id {
        Ok(id) => id,
        Err(e) => panic!("{} spots: {e}", spots.len()),
    };
    eprintln!(
        "ukatc: {} spots, {} of 1260 dots identified, RMS {:.3} px, variance factor {:.1}, {elapsed:?}",
        spots.len(),
        id.matches.len(),
        id.rms,
        id.variance_factor
    );
    assert!(id.matches.len() >= 1250, "{}", id.matches.len());
    assert!(id.rms < 0.3, "{}", id.rms);
}
