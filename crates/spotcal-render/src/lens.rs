//! Plane discs seen through a distorting lens: the bounds of the distorted image (the
//! image itself is integrated over the ideal ellipse, `conic_blur`).

use nalgebra::{Point2, Vector3};

use crate::plane::PlaneMap;
use crate::scene::PlaneDisc;

/// Bounding box of the distorted image of a plane disc (from 64 outline points).
pub(crate) fn distorted_bounds(
    map: &PlaneMap,
    disc: &PlaneDisc,
    cam: &spotcal_geometry::camera::Camera,
) -> (f64, f64, f64, f64) {
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for k in 0..64 {
        let t = std::f64::consts::TAU * k as f64 / 64.0;
        let q = map.image_from_plane
            * Vector3::new(
                disc.centre.x + disc.radius * t.cos(),
                disc.centre.y + disc.radius * t.sin(),
                1.0,
            );
        let ideal = Point2::new(q.x / q.z, q.y / q.z);
        let x = cam.intrinsics.normalized_from_pixel(&ideal);
        let p = cam
            .intrinsics
            .pixel_from_normalized(&cam.distortion.distort(&x));
        x_lo = x_lo.min(p.x);
        x_hi = x_hi.max(p.x);
        y_lo = y_lo.min(p.y);
        y_hi = y_hi.max(p.y);
    }
    (x_lo, x_hi, y_lo, y_hi)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use crate::scene::SpotScene;
    use crate::{PlaneDisc, render_ideal};
    use nalgebra::{Matrix3, Point2};
    use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};

    fn scene(lens: Option<Camera>) -> SpotScene {
        let h = Matrix3::new(2.5, 0.1, 300.0, -0.05, 2.4, 200.0, 1e-5, 2e-5, 1.0);
        let mut s = SpotScene::new(640, 480)
            .image_from_plane(h)
            .plane_disc(PlaneDisc {
                centre: Point2::new(100.0, 90.0),
                radius: 3.0,
                amplitude: 200.0,
            });
        if let Some(c) = lens {
            s = s.lens(c);
        }
        s
    }

    #[test]
    fn an_undistorting_lens_changes_nothing_and_a_distorting_one_moves_the_disc() {
        let k = Intrinsics::new(800.0, 800.0, 0.0, 319.5, 239.5).unwrap();
        let plain = render_ideal(&scene(None)).unwrap();
        let none = render_ideal(&scene(Some(Camera::new(k, Distortion::none())))).unwrap();
        let diff = plain
            .iter()
            .zip(&none)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // Two quadratures of one integral (closed-form chords; Gauss-Legendre along them).
        assert!(diff < 1e-4, "{diff}");
        let barrel = Distortion::from_opencv(&[-0.3, 0.0, 0.0, 0.0]).unwrap();
        let bent = render_ideal(&scene(Some(Camera::new(k, barrel)))).unwrap();
        // Barrel distortion pulls the disc towards the principal point; flux is kept to
        // within the area change of the distortion.
        let centroid = |img: &[f64]| {
            let (mut s, mut sx) = (0.0, 0.0);
            for (i, v) in img.iter().enumerate() {
                let v = v - 12.0;
                s += v;
                sx += v * (i % 640) as f64;
            }
            sx / s
        };
        let (c0, c1) = (centroid(&plain), centroid(&bent));
        // At ~(560, 410) px, r^2 ~ 0.13: a shift of about -0.3 * 0.13 * 240 = -10 px.
        assert!(c1 < c0 - 5.0 && (c0 - c1) < 20.0, "{c0} -> {c1}");
    }
}
