//! The default planar method on images of a second renderer, written for the tests and
//! sharing nothing with `spotcal-render` (`spotcal_testkit::exact_render`: the exact
//! conic image of each disc, blurred by a Gaussian PSF through a chord integral, the
//! pixel's box by Gauss-Legendre). Issue 14's scene: f = 1350 px at 760 mm, 7 LEDs of
//! 2.5 mm radius (4.4 px), PSF 0.9 px, tilt 20 degrees, poses up to 60 mm and 3 rad from
//! the calibration pose. Noise-free, 16 bits: what is left is each method's deterministic
//! error.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use spotcal_planar::{
    Calibration, CalibrationConfig, CalibrationMethod, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal_spots::{Detector, DetectorConfig, Frame, Spot};
use spotcal_testkit::exact_render::{PlaneDisc, render};

use spotcal_testkit::planar::small_leds::{H, RADIUS, W, image_from_ff, layout};

/// Which renderer makes the images.
#[derive(Clone, Copy)]
enum Renderer {
    /// `spotcal_testkit::exact_render`.
    Exact,
    /// The project's `spotcal-render` (plane discs integrated row by row).
    Project,
}

fn shoot_with(renderer: Renderer, layout: &LedLayout, pose: &PlanarPose) -> Vec<Spot> {
    let h = image_from_ff(20.0, 0.4);
    let ideal = match renderer {
        Renderer::Exact => return shoot_exact(layout, pose),
        Renderer::Project => {
            let mut scene = spotcal_render::SpotScene::new(W as u32, H as u32)
                .image_from_plane(h)
                .background(10.0)
                .blur_sigma(0.9)
                .noise_sigma(0.0);
            for p in layout.positions() {
                scene = scene.plane_disc(spotcal_render::PlaneDisc {
                    centre: pose.apply(&p),
                    radius: RADIUS,
                    amplitude: 200.0,
                });
            }
            spotcal_render::render_ideal(&scene).unwrap()
        }
    };
    let px: Vec<u16> = ideal.iter().map(|v| (v * 257.0).round() as u16).collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect(&Frame::gray16(W, H, px).unwrap())
        .unwrap()
}

fn shoot_exact(layout: &LedLayout, pose: &PlanarPose) -> Vec<Spot> {
    let discs: Vec<PlaneDisc> = layout
        .positions()
        .iter()
        .map(|p| PlaneDisc {
            centre: pose.apply(p),
            radius: RADIUS,
            amplitude: 200.0,
        })
        .collect();
    let px: Vec<u16> = render(W, H, &image_from_ff(20.0, 0.4), &discs, 10.0, 0.9)
        .iter()
        .map(|v| (v * 257.0).round() as u16)
        .collect();
    Detector::new(DetectorConfig::default())
        .unwrap()
        .detect(&Frame::gray16(W, H, px).unwrap())
        .unwrap()
}

/// RMS error of a, b (mm) and phi (rad) over `images`.
fn errors(cal: &Calibration, images: &[(PlanarPose, Vec<Spot>)]) -> [f64; 3] {
    let mut ss = [0.0; 3];
    for (truth, spots) in images {
        let m = measure(spots, cal, 0.01).unwrap();
        ss[0] += (m.pose.a - truth.a).powi(2);
        ss[1] += (m.pose.b - truth.b).powi(2);
        ss[2] += spotcal_planar::wrap(m.pose.phi - truth.phi).powi(2);
    }
    ss.map(|s| (s / images.len() as f64).sqrt())
}

#[test]
fn default_method_has_no_deterministic_error_on_exact_renders() {
    deterministic_error(Renderer::Exact, "exact renders");
}

/// The same on the project's own renderer, which integrates the blurred discs by another
/// method (its pixels agree with the exact renderer's to 1e-5 DN and better:
/// `spotcal-testkit`'s `renderers_agree`).
#[test]
fn default_method_has_no_deterministic_error_on_the_project_renders() {
    deterministic_error(Renderer::Project, "spotcal-render");
}

fn deterministic_error(renderer: Renderer, name: &str) {
    let shoot = |layout: &LedLayout, pose: &PlanarPose| shoot_with(renderer, layout, pose);
    let layout = layout();
    let cal_pose = PlanarPose::new(0.0, 0.0, 0.0).unwrap();
    let cal_spots = shoot(&layout, &cal_pose);
    let images: Vec<(PlanarPose, Vec<Spot>)> = (0..6)
        .map(|k| {
            let k = f64::from(k);
            let pose = PlanarPose::new(-60.0 + 24.0 * k, 55.0 - 21.0 * k, -3.0 + 1.1 * k).unwrap();
            (pose, shoot(&layout, &pose))
        })
        .collect();
    let default = calibrate(&cal_spots, &layout, cal_pose, &CalibrationConfig::default()).unwrap();
    assert_eq!(default.method, CalibrationMethod::CentreMl);
    let [a, b, phi] = errors(&default, &images);
    let contours = calibrate(
        &cal_spots,
        &layout,
        cal_pose,
        &CalibrationConfig::default().method(CalibrationMethod::Contours),
    )
    .unwrap();
    let [ca, cb, cphi] = errors(&contours, &images);
    eprintln!(
        "{name}, noise-free: default (centre-ml) a {:.3} um, b {:.3} um, phi {:.2} urad; \
         contours a {:.3} um, b {:.3} um, phi {:.2} urad",
        a * 1e3,
        b * 1e3,
        phi * 1e6,
        ca * 1e3,
        cb * 1e3,
        cphi * 1e6
    );
    // Issue 14: at most 0.5 um and 10 urad of deterministic error at this scale.
    assert!(a < 0.5e-3 && b < 0.5e-3, "a {a} mm, b {b} mm");
    assert!(phi < 10e-6, "phi {phi} rad");
}
