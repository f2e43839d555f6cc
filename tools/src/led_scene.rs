//! A camera above the PDTPM's fixed-frame plane viewing the LED plate: the forward model
//! of `spotcal-tools render-leds` (camera pose, LEDs as uniform discs on the plane,
//! rendered by `spotcal_spots::render`).

use rand::{Rng, RngExt};
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::nalgebra::{
    Isometry3, Matrix3, Point2, Translation3, UnitQuaternion, Vector3,
};
use spotcal::planar::{LedLayout, PlanarPose};
use spotcal::render::{PlaneDisc, SpotScene, render};

/// Camera and rendering settings (defaults: the paper's scale).
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct LedCamera {
    /// Image width, px (default 1024).
    pub width: u32,
    /// Image height, px (default 768).
    pub height: u32,
    /// Focal length, px (default 2048: 2.56 px/mm at 800 mm, a ~400 mm field).
    pub focal: f64,
    /// Distance from the camera to the looked-at FF point, mm (default 800).
    pub distance: f64,
    /// Tilt of the optical axis from the plate normal, rad (default 20 degrees).
    pub tilt: f64,
    /// The FF point at the image centre, mm (default (30, 720)).
    pub look_at: Point2<f64>,
    /// Blur sigma, px (default 0.8).
    pub blur: f64,
    /// Read noise, DN (default 1.5).
    pub noise: f64,
    /// LED amplitude above the background, DN (default 208).
    pub amplitude: f64,
    /// Background, DN (default 12).
    pub background: f64,
    /// Lens distortion, OpenCV order (default none).
    pub distortion: Distortion,
}

impl Default for LedCamera {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 768,
            focal: 2048.0,
            distance: 800.0,
            tilt: 20f64.to_radians(),
            look_at: Point2::new(30.0, 720.0),
            blur: 0.8,
            noise: 1.5,
            amplitude: 208.0,
            background: 12.0,
            distortion: Distortion::none(),
        }
    }
}

impl LedCamera {
    /// The camera model (intrinsics with the principal point at the image centre, and
    /// the distortion).
    pub fn camera(&self) -> Result<Camera, String> {
        let k = Intrinsics::new(
            self.focal,
            self.focal,
            0.0,
            (self.width as f64 - 1.0) / 2.0,
            (self.height as f64 - 1.0) / 2.0,
        )
        .map_err(|e| e.to_string())?;
        Ok(Camera::new(k, self.distortion).with_image_size(self.width, self.height))
    }

    /// `image_from_ff` of this camera (FF is the plane z = 0), to ideal (undistorted)
    /// pixels.
    pub fn image_from_ff(&self) -> Result<Matrix3<f64>, String> {
        let k = self.camera()?.intrinsics;
        let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.tilt);
        let look = rot * Vector3::new(self.look_at.x, self.look_at.y, 0.0);
        let cam = Isometry3::from_parts(
            Translation3::from(Vector3::new(0.0, 0.0, self.distance) - look),
            rot,
        );
        let r = cam.rotation.to_rotation_matrix();
        Ok(k.matrix()
            * Matrix3::from_columns(&[
                r.matrix().column(0).into_owned(),
                r.matrix().column(1).into_owned(),
                cam.translation.vector,
            ]))
    }

    /// Render the plate at `pose` (8-bit values as f64), with LED `hidden` left out and
    /// `strays` extra discs (reflections) of radius 2 mm at random FF points in view.
    pub fn render<R: Rng + ?Sized>(
        &self,
        layout: &LedLayout,
        pose: &PlanarPose,
        hidden: &[usize],
        strays: usize,
        rng: &mut R,
    ) -> Result<Vec<f64>, String> {
        let mut scene = SpotScene::new(self.width, self.height)
            .image_from_plane(self.image_from_ff()?)
            .blur_sigma(self.blur)
            .noise_sigma(self.noise)
            .background(self.background);
        if !self.distortion.is_none() {
            scene = scene.lens(self.camera()?);
        }
        for (i, l) in layout.leds().iter().enumerate() {
            if !hidden.contains(&i) {
                scene = scene.plane_disc(PlaneDisc {
                    centre: pose.apply(&l.position),
                    radius: layout.radius(),
                    amplitude: self.amplitude,
                });
            }
        }
        for _ in 0..strays {
            let c = Point2::new(
                self.look_at.x + rng.random_range(-150.0..150.0),
                self.look_at.y + rng.random_range(-100.0..100.0),
            );
            scene = scene.plane_disc(PlaneDisc {
                centre: c,
                radius: 2.0,
                amplitude: 0.8 * self.amplitude,
            });
        }
        render(&scene, rng).map_err(|e| e.to_string())
    }
}
