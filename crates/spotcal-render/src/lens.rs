//! Plane discs seen through a distorting lens: every sample point of the distorted image
//! is undistorted before it is mapped to the plane.

use nalgebra::{Point2, Vector3};

use crate::pixel_box::PixelBox;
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

/// Coverage of a plane disc seen through a distorting lens: every sample point of every
/// pixel of `bbox` is undistorted, mapped to the plane and tested (no shortcuts: the
/// pixel preimages are no longer the homography's convex quadrilaterals). A sample whose
/// undistortion fails counts as outside.
pub(crate) fn lens_disc_coverage(
    map: &PlaneMap,
    disc: &PlaneDisc,
    cam: &spotcal_geometry::camera::Camera,
    bbox: &PixelBox,
    supersample: usize,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(bbox.width * bbox.height, 0.0);
    let inv = &map.plane_from_image;
    let r2 = disc.radius * disc.radius;
    let inv_n = 1.0 / supersample as f64;
    for row in 0..bbox.height {
        for col in 0..bbox.width {
            let (i, j) = ((bbox.x0 + col) as f64, (bbox.y0 + row) as f64);
            let mut inside = 0usize;
            for sj in 0..supersample {
                let v = j - 0.5 + (sj as f64 + 0.5) * inv_n;
                for si in 0..supersample {
                    let u = i - 0.5 + (si as f64 + 0.5) * inv_n;
                    let Ok(ideal) = cam.undistort_pixel(&Point2::new(u, v)) else {
                        continue;
                    };
                    let q = inv * Vector3::new(ideal.x, ideal.y, 1.0);
                    let dx = q.x - disc.centre.x * q.z;
                    let dy = q.y - disc.centre.y * q.z;
                    if dx * dx + dy * dy < r2 * q.z * q.z {
                        inside += 1;
                    }
                }
            }
            out[row * bbox.width + col] = inside as f64 * inv_n * inv_n;
        }
    }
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
        assert!(diff < 1e-9, "{diff}");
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
