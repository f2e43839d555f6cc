//! A camera looking at a metric plane: the forward model of the homography tests.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use spotcal::geometry::GeometryError;
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::homography::Homography;
use spotcal::geometry::nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Translation3, UnitQuaternion, Vector3,
};
use spotcal::io::Pairs;

/// A pinhole camera viewing the plane z = 0 of a metric frame.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct PlaneScene {
    /// The camera (no distortion: a plane then maps by an exact homography).
    pub camera: Camera,
    /// Pose of the plane frame in the camera frame.
    pub camera_from_plane: Isometry3<f64>,
}

impl PlaneScene {
    /// A camera `distance` mm from the plane's origin, its optical axis tilted by `tilt`
    /// rad from the plane normal about the plane's x axis, with focal length `f` px and
    /// a `width` x `height` image whose centre sees the plane origin.
    pub fn tilted(
        f: f64,
        width: u32,
        height: u32,
        distance: f64,
        tilt: f64,
    ) -> Result<Self, GeometryError> {
        let k = Intrinsics::new(
            f,
            f,
            0.0,
            (width as f64 - 1.0) / 2.0,
            (height as f64 - 1.0) / 2.0,
        )?;
        let camera = Camera::new(k, Distortion::none()).with_image_size(width, height);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt);
        let camera_from_plane =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, distance), rotation);
        Ok(Self {
            camera,
            camera_from_plane,
        })
    }

    /// Project a plane point (mm) to pixels with the camera model.
    pub fn project(&self, plane: &Point2<f64>) -> Result<Point2<f64>, GeometryError> {
        self.camera
            .project(&(self.camera_from_plane * Point3::new(plane.x, plane.y, 0.0)))
    }

    /// The true `image_from_plane = K [r1 r2 t]`.
    pub fn homography(&self) -> Result<Homography, GeometryError> {
        let r = self.camera_from_plane.rotation.to_rotation_matrix();
        let t = self.camera_from_plane.translation.vector;
        let rt = Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            t,
        ]);
        Homography::from_image_from_plane(self.camera.intrinsics.matrix() * rt)
    }

    /// `n` plane points drawn uniformly in a square of side `field` mm centred on the
    /// origin, their images with Gaussian noise `sigma` px per coordinate. Points whose
    /// image leaves the frame are redrawn.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        n: usize,
        field: f64,
        sigma: f64,
        rng: &mut R,
    ) -> Result<Pairs, GeometryError> {
        let noise =
            Normal::new(0.0, sigma.max(0.0)).map_err(|e| GeometryError::InvalidParameter {
                name: "sigma",
                reason: e.to_string(),
            })?;
        let mut image = Vec::with_capacity(n);
        let mut plane = Vec::with_capacity(n);
        let mut attempts = 0;
        while plane.len() < n {
            attempts += 1;
            if attempts > 1000 * n.max(1) {
                return Err(GeometryError::Degenerate {
                    reason: "the field is not in view of the camera".into(),
                });
            }
            let q = Point2::new(
                rng.random_range(-0.5..0.5) * field,
                rng.random_range(-0.5..0.5) * field,
            );
            let p = self.project(&q)?;
            if !self.camera.contains(&p) {
                continue;
            }
            let p = Point2::new(p.x + noise.sample(rng), p.y + noise.sample(rng));
            image.push(p);
            plane.push(q);
        }
        // Both lists grew together, so their lengths agree.
        Pairs::new(image, plane).ok_or_else(|| GeometryError::Degenerate {
            reason: "internal: unequal point lists".into(),
        })
    }
}
