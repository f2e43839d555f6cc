//! A circle grid seen through a known camera, rendered by `spotcal-render` (the blurred
//! ellipse integrated exactly through the lens) and detected by the default detector:
//! issue 15's scene, as in `crates/spotcal-camera/tests/renders.rs`. 1280 x 960,
//! f = 1100 px, k1 = -0.2, k2 = 0.08, a 10 x 7 grid (25 mm pitch, 7 mm radius) of
//! bright discs (amplitude 180 DN on 30 DN), PSF sigma 0.9 px, at 450-600 mm.

use rand::{Rng, RngExt};
use spotcal::camera::Target;
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Translation3, UnitQuaternion, Vector3,
};
use spotcal::render::{PlaneDisc, SpotScene, render};
use spotcal::spots::{Detector, DetectorConfig, FrameView, Spot};

/// Image width, px.
pub const WIDTH: u32 = 1280;
/// Image height, px.
pub const HEIGHT: u32 = 960;
/// Grid rows (along the target's y).
pub const ROWS: usize = 7;
/// Grid columns (along the target's x).
pub const COLS: usize = 10;
/// Grid pitch, mm.
pub const PITCH_MM: f64 = 25.0;
/// Disc radius, mm.
pub const RADIUS_MM: f64 = 7.0;
/// The true camera's parameters fx, fy, cx, cy, k1, k2 (the rest of the distortion is 0).
pub const TRUTH: [f64; 6] = [1100.0, 1100.0, 641.3, 478.2, -0.2, 0.08];

/// The true camera (with its image size).
///
/// # Errors
/// The geometry crate's refusal, as text (not for these constants).
pub fn true_camera() -> Result<Camera, String> {
    let [fx, fy, cx, cy, k1, k2] = TRUTH;
    let k = Intrinsics::new(fx, fy, 0.0, cx, cy).map_err(|e| e.to_string())?;
    let d = Distortion::from_opencv(&[k1, k2, 0.0, 0.0, 0.0]).map_err(|e| e.to_string())?;
    Ok(Camera::new(k, d).with_image_size(WIDTH, HEIGHT))
}

/// The target: the 10 x 7 grid of bright discs.
///
/// # Errors
/// The camera crate's refusal, as text (not for these constants).
pub fn target() -> Result<Target, String> {
    Ok(Target::circle_grid(ROWS, COLS, PITCH_MM, RADIUS_MM)
        .map_err(|e| e.to_string())?
        .dark(false))
}

/// The target file of [`target`] (contract, "Target file"): a circle grid, bright.
pub fn target_json() -> serde_json::Value {
    serde_json::json!({
        "kind": "circle-grid", "rows": ROWS, "cols": COLS,
        "pitch": PITCH_MM, "radius": RADIUS_MM, "polarity": "bright",
    })
}

/// A random view of the grid: tilted by `tilt_deg.0 + u (tilt_deg.1 - tilt_deg.0)`
/// degrees (`u` uniform in [0, 1)) about an axis in the target's plane at a uniform
/// angle, rolled by up to +-0.5 rad about the target's normal, the grid's centre at
/// 450-600 mm in depth and +-30 mm, +-20 mm off the optical axis. The same draws at
/// another tilt band give the same view at the other tilt (paired bands).
pub fn pose<R: Rng + ?Sized>(rng: &mut R, tilt_deg: (f64, f64)) -> Isometry3<f64> {
    let centre = Vector3::new(
        (COLS - 1) as f64 * PITCH_MM / 2.0,
        (ROWS - 1) as f64 * PITCH_MM / 2.0,
        0.0,
    );
    let axis_angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let u: f64 = rng.random_range(0.0..1.0);
    let t = (tilt_deg.0 + u * (tilt_deg.1 - tilt_deg.0)).to_radians();
    let axis = Vector3::new(axis_angle.cos(), axis_angle.sin(), 0.0);
    let roll: f64 = rng.random_range(-0.5..0.5);
    let r = UnitQuaternion::from_scaled_axis(axis * t)
        * UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
    let z: f64 = rng.random_range(450.0..600.0);
    let shift = Vector3::new(
        rng.random_range(-30.0..30.0),
        rng.random_range(-20.0..20.0),
        z,
    );
    Isometry3::from_parts(Translation3::from(shift - r * centre), r)
}

/// The image (row-major, [`WIDTH`] x [`HEIGHT`], whole DN in 0..=255) of `target` seen
/// by `cam` from `camera_from_target`, with `noise` DN of Gaussian read noise.
///
/// # Errors
/// The renderer's refusal, as text.
pub fn render_view<R: Rng + ?Sized>(
    cam: &Camera,
    camera_from_target: &Isometry3<f64>,
    target: &Target,
    noise: f64,
    rng: &mut R,
) -> Result<Vec<f64>, String> {
    let rot = camera_from_target.rotation.to_rotation_matrix();
    let m = rot.matrix();
    let g = cam.intrinsics.matrix()
        * Matrix3::from_columns(&[
            m.column(0).into_owned(),
            m.column(1).into_owned(),
            camera_from_target.translation.vector,
        ]);
    let mut scene = SpotScene::new(WIDTH, HEIGHT)
        .image_from_plane(g)
        .lens(*cam)
        .background(30.0)
        .blur_sigma(0.9)
        .noise_sigma(noise)
        .supersample(8);
    for p in &target.points {
        scene = scene.plane_disc(PlaneDisc {
            centre: *p,
            radius: target.radius,
            amplitude: 180.0,
        });
    }
    render(&scene, rng).map_err(|e| format!("render: {e}"))
}

/// The 8-bit frame of a rendered image (its values are whole DN in 0..=255: the
/// renderer rounds and clamps them).
pub fn to_bytes(px: &[f64]) -> Vec<u8> {
    px.iter().map(|&v| v as u8).collect()
}

/// The bright spots of an 8-bit frame of [`WIDTH`] x [`HEIGHT`] (the default detector,
/// as `spotcal camera calibrate` runs it on a bright target).
///
/// # Errors
/// The detector's refusal, as text.
pub fn detect(px: &[u8], detector: &Detector) -> Result<Vec<Spot>, String> {
    let view = FrameView::new(px, WIDTH as usize, HEIGHT as usize).map_err(|e| e.to_string())?;
    detector
        .detect_view(&view)
        .map_err(|e| format!("detect: {e}"))
}

/// The default detector (bright spots).
///
/// # Errors
/// The detector's refusal of its configuration, as text.
pub fn detector() -> Result<Detector, String> {
    Detector::new(DetectorConfig::default()).map_err(|e| e.to_string())
}

/// The RMS distance, px, between `a`'s and `truth`'s projections of the rays that `truth`
/// sees at a 17 x 13 grid of the image (`covered`: only the grid points within 40 px of
/// one of these points, where the calibration has data).
pub fn projection_error(a: &Camera, truth: &Camera, covered: Option<&[Point2<f64>]>) -> f64 {
    let (mut ss, mut n) = (0.0, 0u32);
    for j in 0..=12 {
        for i in 0..=16 {
            let p = Point2::new(f64::from(i) * 79.9, f64::from(j) * 79.9);
            if let Some(c) = covered
                && !c.iter().any(|q| (q - p).norm() < 40.0)
            {
                continue;
            }
            let Ok(ray) = truth.unproject(&p) else {
                continue;
            };
            let Ok(q) = a.project(&Point3::from(ray)) else {
                continue;
            };
            ss += (q - p).norm_squared();
            n += 1;
        }
    }
    if n == 0 {
        return f64::NAN;
    }
    (ss / f64::from(n)).sqrt()
}
