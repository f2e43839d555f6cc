#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]
// The bench's data, shared with `examples/dump_points.rs` (which writes it for the OpenCV
// baseline): 15 views of a 10 x 7 grid (25 mm pitch, 7 mm radius) through f = 1100 px,
// k1 = -0.2, k2 = 0.08, 1280 x 960, tilts 10-60 degrees, the detected centres the
// distorted conic centres plus 0.01 px of noise.

use nalgebra::{
    Isometry3, Matrix2, Matrix3, Point2, Translation3, UnitQuaternion, Vector2, Vector3,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};

pub const W: u32 = 1280;
pub const H: u32 = 960;

/// Grid points (mm), radius (mm), and per view (indices, centres px).
#[allow(clippy::type_complexity)]
pub fn data() -> (Vec<Point2<f64>>, f64, Vec<(Vec<usize>, Vec<Point2<f64>>)>) {
    let k = Intrinsics::new(1100.0, 1100.0, 0.0, 641.3, 478.2).unwrap();
    let cam = Camera::new(
        k,
        Distortion::from_opencv(&[-0.2, 0.08, 0.0, 0.0, 0.0]).unwrap(),
    );
    let points: Vec<Point2<f64>> = (0..70)
        .map(|i| Point2::new(25.0 * (i % 10) as f64, 25.0 * (i / 10) as f64))
        .collect();
    let radius = 7.0;
    let mut rng = ChaCha8Rng::seed_from_u64(2015);
    let normal = Normal::new(0.0, 0.01).unwrap();
    let centre = Vector3::new(112.5, 75.0, 0.0);
    let views = (0..15)
        .map(|_| {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let t = rng.random_range(10.0f64..60.0).to_radians();
            let r = UnitQuaternion::from_scaled_axis(Vector3::new(a.cos(), a.sin(), 0.0) * t)
                * UnitQuaternion::from_scaled_axis(Vector3::z() * rng.random_range(-0.5..0.5));
            let shift = Vector3::new(
                rng.random_range(-30.0..30.0),
                rng.random_range(-20.0..20.0),
                rng.random_range(450.0..600.0),
            );
            let pose = Isometry3::from_parts(Translation3::from(shift - r * centre), r);
            let rot = pose.rotation.to_rotation_matrix();
            let m = rot.matrix();
            let g = Matrix3::from_columns(&[
                m.column(0).into_owned(),
                m.column(1).into_owned(),
                pose.translation.vector,
            ]);
            let gi = g.try_inverse().unwrap();
            let (mut idx, mut px) = (Vec::new(), Vec::new());
            for (i, x) in points.iter().enumerate() {
                let q = Matrix3::new(
                    1.0,
                    0.0,
                    -x.x,
                    0.0,
                    1.0,
                    -x.y,
                    -x.x,
                    -x.y,
                    x.x * x.x + x.y * x.y - radius * radius,
                );
                let c = gi.transpose() * q * gi;
                let a2 = Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
                let n =
                    Point2::from(-(a2.try_inverse().unwrap() * Vector2::new(c[(0, 2)], c[(1, 2)])));
                let p = cam
                    .intrinsics
                    .pixel_from_normalized(&cam.distortion.distort(&n));
                idx.push(i);
                px.push(Point2::new(
                    p.x + normal.sample(&mut rng),
                    p.y + normal.sample(&mut rng),
                ));
            }
            (idx, px)
        })
        .collect();
    (points, radius, views)
}
