//! The paper's simulation protocol (Hu & Chang 2012, sec. 4.1), built on spotcal-laser's
//! own forward model and pose planner: the true parameters, hand poses, noisy spot
//! pixels; and the Dornaika-Horaud baseline's scene (a 10-point object on the hand seen
//! by the same camera).

use nalgebra::{Isometry3, Point2, Point3, Rotation3, Translation3, Unit, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal::geometry::camera::{Camera, Distortion, Intrinsics};
use spotcal::geometry::rotation::EulerZyx;
use spotcal::laser::plan::random_unit;
use spotcal::laser::{Beam, LaserParams, OriginAxis, PosePlan, Sample, WorkPlane, plan_poses};

/// The paper's camera: fu = fv = 543, alpha_c = 0.05, (u0, v0) = (320, 240), 640 x 480,
/// no distortion.
pub fn paper_camera() -> Result<Camera, String> {
    let k = Intrinsics::new(543.0, 543.0, 0.05 * 543.0, 320.0, 240.0).map_err(|e| e.to_string())?;
    Ok(Camera::new(k, Distortion::none()).with_image_size(640, 480))
}

/// The paper's true parameters: `base_from_camera` ZYX (-90, -10, -170) deg and
/// T = (510, 151, 430) mm; beam (theta, phi) = (21.80, 53.39) deg from (0, -10, 30) mm;
/// the plane 550 mm in front of the camera, parallel to the image, then tilted by random
/// angles in [-5, 5] deg about x and then y.
pub fn paper_truth(rng: &mut ChaCha8Rng) -> Result<LaserParams, String> {
    let r = EulerZyx::from_degrees(-90.0, -10.0, -170.0).to_rotation();
    let base_from_camera = Isometry3::from_parts(Translation3::new(510.0, 151.0, 430.0), r.into());
    let u = Beam::direction_from_spherical(21.80f64.to_radians(), 53.39f64.to_radians());
    let beam =
        Beam::new(u, Point3::new(0.0, -10.0, 30.0), OriginAxis::X).map_err(|e| e.to_string())?;
    let ax = rng.random_range(-5.0f64..5.0).to_radians();
    let ay = rng.random_range(-5.0f64..5.0).to_radians();
    let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), ay)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), ax);
    let plane = WorkPlane::new(tilt * Vector3::z(), 550.0).map_err(|e| e.to_string())?;
    Ok(LaserParams::new(base_from_camera, plane, beam))
}

/// Gaussian noise of standard deviation `sigma` per coordinate (none for 0).
pub fn add_noise(p: Point2<f64>, sigma: f64, rng: &mut ChaCha8Rng) -> Result<Point2<f64>, String> {
    if sigma == 0.0 {
        return Ok(p);
    }
    let n = Normal::new(0.0, sigma).map_err(|e| e.to_string())?;
    Ok(Point2::new(p.x + n.sample(rng), p.y + n.sample(rng)))
}

/// One simulated data set: `orientations` x 10 samples of the paper's procedure.
pub fn laser_samples(
    camera: &Camera,
    truth: &LaserParams,
    orientations: usize,
    sigma: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Sample>, String> {
    let plan = PosePlan::default().orientations(orientations);
    let poses = plan_poses(camera, truth, &plan, rng).map_err(|e| e.to_string())?;
    poses
        .iter()
        .map(|q| {
            let px = truth.predict(camera, q).map_err(|e| e.to_string())?;
            Ok(Sample::new(*q, add_noise(px, sigma, rng)?))
        })
        .collect()
}

/// The baseline's reference object: ten points, 25 mm apart along three axes (the
/// origin and three per axis), in the object (target) frame.
pub fn reference_object() -> Vec<Point3<f64>> {
    let mut pts = vec![Point3::origin()];
    for axis in 0..3 {
        for k in 1..=3 {
            let mut p = Point3::origin();
            p[axis] = 25.0 * k as f64;
            pts.push(p);
        }
    }
    pts
}

/// The baseline's `ee_from_target` (the paper: ZYX (-10, -20, -45) deg, (50, -20, 70) mm).
pub fn paper_ee_from_target() -> Isometry3<f64> {
    let r = EulerZyx::from_degrees(-10.0, -20.0, -45.0).to_rotation();
    Isometry3::from_parts(Translation3::new(50.0, -20.0, 70.0), r.into())
}

/// One baseline view: the hand pose and the object's noisy pixels.
#[derive(Debug, Clone)]
pub struct ObjectView {
    /// The hand pose.
    pub base_from_ee: Isometry3<f64>,
    /// Noisy pixels of [`reference_object`]'s points.
    pub pixels: Vec<Point2<f64>>,
}

/// `poses` random hand poses carrying the object in view: about a nominal pose that
/// puts the object 500 mm in front of the camera, each rotated about a random axis by a
/// random angle in [-15, 15] deg and translated by up to 60 mm per axis (the paper's
/// description); pixels with Gaussian noise `sigma`.
pub fn object_views(
    camera: &Camera,
    camera_from_base: &Isometry3<f64>,
    ee_from_target: &Isometry3<f64>,
    poses: usize,
    sigma: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<ObjectView>, String> {
    let object = reference_object();
    let nominal_cam_from_target = Isometry3::from_parts(
        Translation3::new(-30.0, -30.0, 500.0),
        Rotation3::from_euler_angles(0.4, -0.5, 0.2).into(),
    );
    let mut out = Vec::with_capacity(poses);
    let mut attempts = 0;
    while out.len() < poses {
        attempts += 1;
        if attempts > 1000 * poses {
            return Err("cannot keep the reference object in view".into());
        }
        let axis = Unit::new_normalize(random_unit(rng));
        let angle = rng.random_range(-15.0f64..15.0).to_radians();
        let t = Vector3::new(
            rng.random_range(-60.0..60.0),
            rng.random_range(-60.0..60.0),
            rng.random_range(-60.0..60.0),
        );
        let cam_from_target = Isometry3::from_parts(
            Translation3::from(t),
            Rotation3::from_axis_angle(&axis, angle).into(),
        ) * nominal_cam_from_target;
        let base_from_ee = camera_from_base.inverse() * cam_from_target * ee_from_target.inverse();
        let mut pixels = Vec::with_capacity(object.len());
        let mut ok = true;
        for p in &object {
            match camera.project(&(cam_from_target * p)) {
                Ok(px) if camera.contains(&px) => pixels.push(add_noise(px, sigma, rng)?),
                _ => ok = false,
            }
        }
        if ok {
            out.push(ObjectView {
                base_from_ee,
                pixels,
            });
        }
    }
    Ok(out)
}
