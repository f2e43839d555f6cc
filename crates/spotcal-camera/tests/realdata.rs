//! The five ViSP circle-grid photos (`../shared/realdata/visp-circles/`, 6 x 6 dark
//! circles, 34 mm pitch, 320 x 240 JPEG; read in place, skipped when absent) against
//! OpenCV 5.1's `findCirclesGrid` + `calibrateCamera` on the same photos (issue 15's
//! anchor): pinhole RMS 0.3266 px, fx 276.51, fy 272.96, cx 163.87, cy 113.30 (ViSP's
//! published values); with k1 RMS 0.3022 px, fx 272.47, fy 268.74, k1 0.0307.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use spotcal_camera::{CalibrationConfig, DistortionModel, Target, calibrate};

use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity, Spot};
use spotcal_testkit::realdata;

fn spots() -> Option<Vec<Vec<Spot>>> {
    let mut out = Vec::new();
    for k in 1..=5 {
        let path = realdata(&format!("visp-circles/circles-0{k}.jpg"))?;
        let frame = Frame::decode(&std::fs::read(&path).unwrap()).unwrap();
        out.push(
            Detector::new(DetectorConfig::default().polarity(Polarity::Dark))
                .unwrap()
                .detect(&frame)
                .unwrap(),
        );
    }
    Some(out)
}

#[test]
fn visp_circle_grid_calibrates_like_opencv_or_better() {
    let Some(spots) = spots() else {
        return;
    };
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let target = Target::circle_grid(6, 6, 34.0, 11.4).unwrap();
    for (model, rms_anchor, f_anchor) in [
        (DistortionModel::Pinhole, 0.330, [276.51, 272.96]),
        (DistortionModel::K1, 0.305, [272.47, 268.74]),
    ] {
        let cal = calibrate(
            &refs,
            &target,
            [320, 240],
            &CalibrationConfig::default().model(model),
        )
        .unwrap();
        let k = cal.camera.intrinsics;
        let sd = cal.std();
        eprintln!(
            "{}: rms {:.4} px; fx {:.2} +- {:.2}, fy {:.2} +- {:.2}, cx {:.2} +- {:.2}, cy {:.2} +- {:.2}, dist {:?}; views {:?}",
            model.name(),
            cal.rms_px,
            k.fu,
            sd[0],
            k.fv,
            sd[1],
            k.u0,
            sd[2],
            k.v0,
            sd[3],
            cal.camera.distortion.to_opencv(),
            cal.views
                .iter()
                .map(|v| (v.identified.len(), v.rms_px))
                .collect::<Vec<_>>()
        );
        // Issue 15: 36 of 36 circles in 5 of 5 photos; RMS at OpenCV's level or below;
        // the focal lengths within 1.6 px of OpenCV's, the principal point within 0.7 px.
        assert!(cal.views.iter().all(|v| v.used && v.identified.len() == 36));
        // No centre of these photos is an outlier.
        assert!(
            cal.views.iter().all(|v| v.outliers.is_empty()),
            "{:?}",
            cal.views
        );
        assert!(
            cal.rms_px <= rms_anchor,
            "{}: rms {}",
            model.name(),
            cal.rms_px
        );
        assert!(
            (k.fu - f_anchor[0]).abs() <= 1.6 && (k.fv - f_anchor[1]).abs() <= 1.6,
            "{k:?}"
        );
        let cv = cal.cross_validation.as_ref().unwrap();
        eprintln!(
            "{}: held-out RMS {:.4} px (OpenCV's leave-one-view-out: 0.346 pinhole, 0.332 k1); \
             jackknife sigma fx {:.2}, reported {:.2} (the fit's {:.2}, inflation {:.2})",
            model.name(),
            cv.heldout_rms_px,
            cv.jackknife_std[0],
            sd[0],
            cal.fit_covariance[(0, 0)].sqrt(),
            cal.variance_inflation
        );
        // Issue 15: the reported sigma(fx) at least 0.6x the jackknife's (OpenCV's is
        // 2.3-4.2x smaller on real photos).
        assert!(
            sd[0] >= 0.6 * cv.jackknife_std[0],
            "{} < 0.6 x {}",
            sd[0],
            cv.jackknife_std[0]
        );
        if model == DistortionModel::Pinhole {
            assert!(
                (k.u0 - 163.87).abs() <= 0.7 && (k.v0 - 113.30).abs() <= 0.7,
                "{k:?}"
            );
        }
    }
}

/// `--model auto` on the photos: chosen by held-out error, and not the 5-parameter model
/// (which overfits five views of a 6 x 6 grid: OpenCV gets cy 117.8, k3 1.9).
#[test]
fn visp_auto_model_does_not_overfit() {
    let Some(spots) = spots() else {
        return;
    };
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let target = Target::circle_grid(6, 6, 34.0, 11.4).unwrap();
    let cal = calibrate(&refs, &target, [320, 240], &CalibrationConfig::default()).unwrap();
    for c in &cal.candidates {
        eprintln!(
            "auto: {} held-out RMS {:.4} px",
            c.model.name(),
            c.heldout_rms_px
        );
    }
    eprintln!("auto: chose {}", cal.model.name());
    assert_eq!(cal.candidates.len(), 4);
    assert_ne!(cal.model, DistortionModel::OpenCv5);
    let chosen = cal.cross_validation.as_ref().unwrap().heldout_rms_px;
    assert!(
        cal.candidates
            .iter()
            .all(|c| c.heldout_rms_px >= chosen * (1.0 - 0.011))
    );
}
