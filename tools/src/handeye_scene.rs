//! An eye-in-hand scene from images: issue 15's camera (1280 x 960, f = 1100 px,
//! k1 = -0.2, k2 = 0.08) on a robot's hand looking at OpenCV's asymmetric circle grid (9
//! rows of 5, 36 mm pitch, 6.5 mm radius, dark on white) fixed in the world, rendered by
//! `spotcal-render` through the lens. For `spotcal handeye --setup eye-in-hand --target
//! --intrinsics --robot-poses` and OpenCV's pipeline on the same images
//! (`tools/opencv_baseline/handeye_from_images.py`).

use rand::{Rng, RngExt};
use spotcal::camera::Target;
use spotcal::geometry::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Grid rows.
pub const ROWS: usize = 9;
/// Circles per row.
pub const COLS: usize = 5;
/// Pitch along a row, mm (rows are half of it apart).
pub const PITCH_MM: f64 = 36.0;
/// Circle radius, mm.
pub const RADIUS_MM: f64 = 6.5;

/// The target (dark circles).
///
/// # Errors
/// The camera crate's refusal, as text (not for these constants).
pub fn target() -> Result<Target, String> {
    Target::asymmetric_circle_grid(ROWS, COLS, PITCH_MM, RADIUS_MM).map_err(|e| e.to_string())
}

/// Its target file.
pub fn target_json() -> serde_json::Value {
    serde_json::json!({
        "kind": "asymmetric-circle-grid", "rows": ROWS, "cols": COLS,
        "pitch": PITCH_MM, "radius": RADIUS_MM, "polarity": "dark",
    })
}

/// The true hand-eye transform: the camera 60 mm out on the flange, turned 1.2 rad
/// about it.
pub fn ee_from_camera() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(35.0, -20.0, 60.0),
        Vector3::new(0.05, -0.1, 1.2),
    )
}

/// The target in the robot's base, 650 mm out, facing up.
pub fn base_from_target() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(650.0, 40.0, -30.0),
        Vector3::new(0.1, 3.05, 0.2),
    )
}

/// A view: the grid's centre 420-560 mm in front of the camera and up to 40 mm off its
/// axis, tilted 10-40 degrees about a random axis in the grid's plane, rolled +-0.6 rad.
pub fn camera_from_target<R: Rng + ?Sized>(rng: &mut R, target: &Target) -> Isometry3<f64> {
    let n = target.points.len() as f64;
    let c = target
        .points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::new(p.x, p.y, 0.0))
        / n;
    let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let tilt: f64 = rng.random_range(10.0f64..40.0).to_radians();
    let roll: f64 = rng.random_range(-0.6..0.6);
    let r = UnitQuaternion::from_scaled_axis(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt)
        * UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
    let shift = Vector3::new(
        rng.random_range(-40.0..40.0),
        rng.random_range(-30.0..30.0),
        rng.random_range(420.0..560.0),
    );
    Isometry3::from_parts(Translation3::from(shift - r * c), r)
}

/// The robot pose at which the camera sees the target from `camera_from_target`.
pub fn base_from_ee(camera_from_target: &Isometry3<f64>) -> Isometry3<f64> {
    base_from_target() * camera_from_target.inverse() * ee_from_camera().inverse()
}
