//! The project's renderer (`spotcal-render`) against the exact one written for the tests
//! (`exact_render`): two methods for one integral. `spotcal-render` integrates each image
//! ellipse row by row (closed-form chords of the pixel-integrated PSF, rows in
//! `v = mid + h sin(theta)`; through a lens, over the ideal ellipse with the distortion's
//! Jacobian and Gauss-Legendre chords); `exact_render` takes the PSF by chord integrals
//! in the ellipse's own axes and the pixel by Gauss-Legendre. Agreement to a small
//! fraction of the amplitude means each is what it says.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point2;
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal_planar::PlanarPose;
use spotcal_testkit::exact_render;
use spotcal_testkit::planar::small_leds::{H, RADIUS, W, image_from_ff, layout};

fn worst(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn plane_discs_render_alike() {
    let pose = PlanarPose::new(10.0, -5.0, 0.7).unwrap();
    let centres: Vec<Point2<f64>> = layout().positions().iter().map(|p| pose.apply(p)).collect();
    let k = Intrinsics::new(1350.0, 1350.0, 0.0, 639.5, 511.5).unwrap();
    for (tilt, psf) in [(20.0, 0.9), (45.0, 0.5), (5.0, 1.6)] {
        let h = image_from_ff(tilt, 0.4);
        let exact = exact_render::render(
            W,
            H,
            &h,
            &centres
                .iter()
                .map(|c| exact_render::PlaneDisc {
                    centre: *c,
                    radius: RADIUS,
                    amplitude: 200.0,
                })
                .collect::<Vec<_>>(),
            10.0,
            psf,
        );
        let scene = |lens: bool| {
            let mut s = spotcal_render::SpotScene::new(W as u32, H as u32)
                .image_from_plane(h)
                .background(10.0)
                .blur_sigma(psf)
                .noise_sigma(0.0);
            if lens {
                s = s.lens(Camera::new(k, Distortion::none()));
            }
            for c in &centres {
                s = s.plane_disc(spotcal_render::PlaneDisc {
                    centre: *c,
                    radius: RADIUS,
                    amplitude: 200.0,
                });
            }
            s
        };
        let plain = spotcal_render::render_ideal(&scene(false)).unwrap();
        let lens = spotcal_render::render_ideal(&scene(true)).unwrap();
        let (d_plain, d_lens) = (worst(&plain, &exact), worst(&lens, &exact));
        eprintln!(
            "tilt {tilt} deg, psf {psf} px: largest pixel difference {d_plain:.1e} DN (no lens), \
             {d_lens:.1e} DN (undistorting lens), of 200 DN"
        );
        // 1e-6 of the amplitude: far below the read noise of any camera (the detector's
        // centres move by less than 1e-4 px for 1e-3 DN).
        assert!(d_plain < 2e-4 && d_lens < 2e-4, "{d_plain} {d_lens}");
    }
}
