//! `spotcal._spotcal`: the compiled half of the Python package `spotcal`.
//!
//! Each function takes what the Python layer (`python/spotcal/*.py`) gives it: numpy
//! arrays for images and points, the command's input files as JSON text (the Python
//! dicts, `json.dumps`-ed: exact for every float), and returns the command's JSON output
//! as text. They call `spotcal::commands`, the functions the `spotcal` binary calls, so
//! a Python result's `to_dict()` is the command's JSON to the bit. The GIL is released
//! while they compute.
//!
//! # Conventions
//!
//! As the command line (`cli-contract.md`): millimetres and radians; pixels x right, y
//! down, the centre of the top-left pixel at (0, 0); frames `a_from_b`.

use std::path::{Path, PathBuf};

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::Value;
use spotcal::commands::{self, CommandError};
use spotcal::io;
use spotcal::spots::{Detector, DetectorConfig, Frame, FrameView, Polarity};

create_exception!(
    _spotcal,
    SpotcalError,
    PyValueError,
    "Any spotcal error; the message is the command line's."
);
create_exception!(
    _spotcal,
    InputError,
    SpotcalError,
    "Bad input (the command line's exit status 2)."
);
create_exception!(
    _spotcal,
    ComputationError,
    SpotcalError,
    "A computation that failed for another reason, e.g. did not converge (exit status 1)."
);

fn raise(e: CommandError) -> PyErr {
    match e {
        CommandError::Compute { message } => ComputationError::new_err(message),
        e => InputError::new_err(e.to_string()),
    }
}

fn input_err(e: impl std::fmt::Display) -> PyErr {
    InputError::new_err(e.to_string())
}

fn text(v: &Value) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| ComputationError::new_err(e.to_string()))
}

fn polarity(p: &str) -> PyResult<Polarity> {
    match p {
        "bright" => Ok(Polarity::Bright),
        "dark" => Ok(Polarity::Dark),
        p => Err(input_err(format!(
            "polarity: expected \"bright\" or \"dark\", got {p:?}"
        ))),
    }
}

fn detector_config(
    polarity_name: &str,
    min_area: Option<usize>,
    max_area: Option<usize>,
    threshold: &str,
) -> PyResult<DetectorConfig> {
    let mut c = DetectorConfig::default()
        .threshold(commands::parse_threshold(threshold).map_err(input_err)?)
        .polarity(polarity(polarity_name)?);
    if let Some(m) = min_area {
        c = c.min_area(m);
    }
    if let Some(m) = max_area {
        c = c.max_area(m);
    }
    Ok(c)
}

/// Spots of an image as `spotcal detect` reports them (a JSON list). The pixels are
/// read in place when the array is C-contiguous.
macro_rules! detect_fn {
    ($name:ident, $t:ty) => {
        #[pyfunction]
        #[pyo3(signature = (image, polarity, min_area, max_area, threshold, contours))]
        fn $name(
            py: Python<'_>,
            image: PyReadonlyArray2<'_, $t>,
            polarity: &str,
            min_area: Option<usize>,
            max_area: Option<usize>,
            threshold: &str,
            contours: bool,
        ) -> PyResult<String> {
            let config = detector_config(polarity, min_area, max_area, threshold)?;
            let detector = Detector::new(config).map_err(input_err)?;
            let [h, w] = [image.shape()[0], image.shape()[1]];
            let owned;
            // In place only when C-contiguous: `as_slice` also accepts Fortran order,
            // whose memory is column by column.
            let data: &[$t] = match image.as_slice() {
                Ok(s) if image.is_c_contiguous() => s,
                _ => {
                    owned = image.as_array().iter().copied().collect::<Vec<$t>>();
                    &owned
                }
            };
            let spots = py
                .detach(|| FrameView::new(data, w, h).and_then(|v| detector.detect_view(&v)))
                .map_err(input_err)?;
            let list: Vec<Value> = spots.iter().map(|s| io::spot_json(s, contours)).collect();
            text(&Value::Array(list))
        }
    };
}

detect_fn!(detect_u8, u8);
detect_fn!(detect_u16, u16);

/// An image given as a path or a (H, W) uint8 / uint16 array (normalised by the Python
/// layer), with the name errors and reports give it.
fn frame(obj: &Bound<'_, PyAny>, index: usize) -> PyResult<(String, Frame)> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u8>>() {
        let [h, w] = [a.shape()[0], a.shape()[1]];
        let data = a.as_array().iter().copied().collect();
        return Ok((
            format!("images[{index}]"),
            Frame::gray8(w, h, data).map_err(input_err)?,
        ));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u16>>() {
        let [h, w] = [a.shape()[0], a.shape()[1]];
        let data = a.as_array().iter().copied().collect();
        return Ok((
            format!("images[{index}]"),
            Frame::gray16(w, h, data).map_err(input_err)?,
        ));
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        input_err(format!(
            "images[{index}]: expected a path or a (H, W) uint8 or uint16 array"
        ))
    })?;
    let f = io::read_frame(&path).map_err(input_err)?;
    Ok((path.display().to_string(), f))
}

fn frames(images: &Bound<'_, PyAny>) -> PyResult<Vec<(String, Frame)>> {
    let mut out = Vec::new();
    for (i, item) in images.try_iter()?.enumerate() {
        out.push(frame(&item?, i)?);
    }
    Ok(out)
}

/// `spotcal homography` on (N, 2) arrays.
#[pyfunction]
#[pyo3(signature = (image_points, plane_points, method, refine))]
fn homography(
    py: Python<'_>,
    image_points: PyReadonlyArray2<'_, f64>,
    plane_points: PyReadonlyArray2<'_, f64>,
    method: &str,
    refine: &str,
) -> PyResult<String> {
    let points = |a: &PyReadonlyArray2<'_, f64>, name: &str| -> PyResult<Vec<_>> {
        if a.shape()[1] != 2 {
            return Err(input_err(format!(
                "{name}: expected an (N, 2) array, got {:?}",
                a.shape()
            )));
        }
        Ok(a.as_array()
            .rows()
            .into_iter()
            .map(|r| spotcal::geometry::nalgebra::Point2::new(r[0], r[1]))
            .collect())
    };
    let image = points(&image_points, "image_points")?;
    let plane = points(&plane_points, "plane_points")?;
    if image.len() != plane.len() {
        return Err(input_err(format!(
            "image_points and plane_points: {} and {} points",
            image.len(),
            plane.len()
        )));
    }
    let options = commands::HomographyOptions::default()
        .method(match method {
            "harker" => commands::HomographyMethod::Harker,
            "dlt" => commands::HomographyMethod::Dlt,
            m => {
                return Err(input_err(format!(
                    "method: expected \"harker\" or \"dlt\", got {m:?}"
                )));
            }
        })
        .refine(match refine {
            "ml" => commands::HomographyRefine::Ml,
            "none" => commands::HomographyRefine::None,
            r => {
                return Err(input_err(format!(
                    "refine: expected \"ml\" or \"none\", got {r:?}"
                )));
            }
        });
    let out = py
        .detach(|| commands::homography(&image, &plane, &options, "points"))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal planar calibrate`: images, the layout file's JSON, one pose per image.
#[pyfunction]
#[pyo3(signature = (images, layout, poses, polarity, method, intrinsics))]
fn planar_calibrate(
    py: Python<'_>,
    images: &Bound<'_, PyAny>,
    layout: &str,
    poses: Vec<[f64; 3]>,
    polarity: &str,
    method: &str,
    intrinsics: Option<&str>,
) -> PyResult<String> {
    let layout = io::parse_layout(layout, Path::new("layout")).map_err(input_err)?;
    let frames = frames(images)?;
    if frames.len() != poses.len() {
        return Err(input_err(format!(
            "poses: {} poses for {} images",
            poses.len(),
            frames.len()
        )));
    }
    let mut named = Vec::with_capacity(frames.len());
    for ((name, f), p) in frames.iter().zip(&poses) {
        let pose = spotcal::planar::PlanarPose::new(p[0], p[1], p[2])
            .map_err(|e| input_err(format!("pose: {e}")))?;
        named.push((name.clone(), f, pose));
    }
    let mut options = commands::PlanarOptions::default()
        .polarity(self::polarity(polarity)?)
        .method(match method {
            "centre-ml" => spotcal::planar::CalibrationMethod::CentreMl,
            "contours" => spotcal::planar::CalibrationMethod::Contours,
            "closed-form" => spotcal::planar::CalibrationMethod::ClosedForm,
            m => {
                return Err(input_err(format!(
                    "method: expected \"centre-ml\", \"contours\" or \"closed-form\", got {m:?}"
                )));
            }
        });
    if let Some(t) = intrinsics {
        options = options.camera(
            "intrinsics",
            io::parse_intrinsics(t, Path::new("intrinsics")).map_err(input_err)?,
        );
    }
    let (out, _) = py
        .detach(|| commands::planar_calibrate(&layout, &named, &options))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal planar measure [--joint]`: `{"poses": [..]}` and, with `joint`, the refined
/// calibration (or null), as a JSON pair.
#[pyfunction]
#[pyo3(signature = (images, calibration, polarity, joint))]
fn planar_measure(
    py: Python<'_>,
    images: &Bound<'_, PyAny>,
    calibration: &str,
    polarity: &str,
    joint: bool,
) -> PyResult<String> {
    let cal = io::parse_calibration(calibration, Path::new("calibration")).map_err(input_err)?;
    let frames = frames(images)?;
    let named: Vec<(String, Result<&Frame, String>)> =
        frames.iter().map(|(n, f)| (n.clone(), Ok(f))).collect();
    let options = commands::PlanarOptions::default()
        .polarity(self::polarity(polarity)?)
        .joint(joint);
    let (poses, refined) = py
        .detach(|| commands::planar_measure(&cal, &named, &options))
        .map_err(raise)?;
    text(&serde_json::json!([poses, refined]))
}

/// `spotcal laser calibrate`.
#[pyfunction]
#[pyo3(signature = (intrinsics, samples, outliers, threshold, keep, sigma_px))]
fn laser_calibrate(
    py: Python<'_>,
    intrinsics: &str,
    samples: &str,
    outliers: &str,
    threshold: f64,
    keep: Option<usize>,
    sigma_px: Option<f64>,
) -> PyResult<String> {
    let camera = io::parse_intrinsics(intrinsics, Path::new("intrinsics")).map_err(input_err)?;
    let samples = io::parse_laser_samples(samples, Path::new("samples")).map_err(input_err)?;
    use spotcal::laser::OutlierRule;
    let rule = match outliers {
        "robust" => OutlierRule::Robust { threshold },
        "none" => OutlierRule::None,
        "keep-best" => OutlierRule::KeepBest {
            count: keep.ok_or_else(|| input_err("outliers=\"keep-best\" needs keep=N"))?,
        },
        o => {
            return Err(input_err(format!(
                "outliers: expected \"robust\", \"none\" or \"keep-best\", got {o:?}"
            )));
        }
    };
    let mut options = commands::LaserOptions::default().outliers(rule);
    if let Some(s) = sigma_px {
        options = options.sigma_px(s);
    }
    let out = py
        .detach(|| commands::laser_calibrate(&camera, &samples, &options, "samples"))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal handeye --poses FILE`.
#[pyfunction]
#[pyo3(signature = (poses, setup, residual_frame, rotation_weight))]
fn handeye_calibrate(
    py: Python<'_>,
    poses: &str,
    setup: &str,
    residual_frame: &str,
    rotation_weight: Option<f64>,
) -> PyResult<String> {
    let poses = io::parse_handeye_poses(poses, Path::new("poses")).map_err(input_err)?;
    let mut options = commands::HandEyeOptions::default()
        .setup(self::setup(setup)?)
        .residual_frame(match residual_frame {
            "target" => spotcal::handeye::ResidualFrame::Target,
            "camera" => spotcal::handeye::ResidualFrame::Camera,
            f => {
                return Err(input_err(format!(
                    "residual_frame: expected \"target\" or \"camera\", got {f:?}"
                )));
            }
        });
    if let Some(w) = rotation_weight {
        options = options.rotation_weight(w);
    }
    let out = py
        .detach(|| commands::handeye_poses(&poses, &options, "poses"))
        .map_err(raise)?;
    text(&out)
}

fn setup(s: &str) -> PyResult<spotcal::handeye_images::Setup> {
    match s {
        "eye-to-hand" => Ok(spotcal::handeye_images::Setup::EyeToHand),
        "eye-in-hand" => Ok(spotcal::handeye_images::Setup::EyeInHand),
        s => Err(input_err(format!(
            "setup: expected \"eye-to-hand\" or \"eye-in-hand\", got {s:?}"
        ))),
    }
}

/// `spotcal handeye --target --intrinsics --robot-poses IMAGE...`: `robot_poses` is the
/// robot poses file's JSON with one entry per image, in order.
#[pyfunction]
#[pyo3(signature = (target, intrinsics, images, robot_poses, setup))]
fn handeye_images(
    py: Python<'_>,
    target: &str,
    intrinsics: &str,
    images: &Bound<'_, PyAny>,
    robot_poses: &str,
    setup: &str,
) -> PyResult<String> {
    let target = io::parse_target(target, Path::new("target")).map_err(input_err)?;
    let camera = io::parse_intrinsics(intrinsics, Path::new("intrinsics")).map_err(input_err)?;
    let robot = io::parse_robot_poses(robot_poses, Path::new("base_from_ee")).map_err(input_err)?;
    let setup = self::setup(setup)?;
    let frames = frames(images)?;
    if frames.len() != robot.len() {
        return Err(input_err(format!(
            "base_from_ee: {} poses for {} images",
            robot.len(),
            frames.len()
        )));
    }
    let named: Vec<_> = frames
        .iter()
        .zip(&robot)
        .map(|((n, f), (_, p))| (n.clone(), f, *p))
        .collect();
    let out = py
        .detach(|| commands::handeye_images(setup, &camera, &target, &named, "base_from_ee"))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal handeye --plan FILE --target --intrinsics`.
#[pyfunction]
#[pyo3(signature = (target, intrinsics, plan, setup))]
fn handeye_plan(
    py: Python<'_>,
    target: &str,
    intrinsics: &str,
    plan: &str,
    setup: &str,
) -> PyResult<String> {
    let target = io::parse_target(target, Path::new("target")).map_err(input_err)?;
    let camera = io::parse_intrinsics(intrinsics, Path::new("intrinsics")).map_err(input_err)?;
    let setup = self::setup(setup)?;
    let plan = io::parse_plan(plan, Path::new("plan"), setup).map_err(input_err)?;
    let out = py
        .detach(|| commands::handeye_plan(setup, &camera, &target, &plan, "plan"))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal pdtpm ik`.
#[pyfunction]
fn pdtpm_ik(py: Python<'_>, geometry: &str, pose: [f64; 3]) -> PyResult<String> {
    let g = io::parse_geometry(geometry, Path::new("geometry")).map_err(input_err)?;
    let out = py
        .detach(|| commands::pdtpm_ik(&g, pose, "geometry"))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal pdtpm dk`.
#[pyfunction]
fn pdtpm_dk(py: Python<'_>, geometry: &str, readings: [f64; 3]) -> PyResult<String> {
    let g = io::parse_geometry(geometry, Path::new("geometry")).map_err(input_err)?;
    let out = py
        .detach(|| commands::pdtpm_dk(&g, readings))
        .map_err(raise)?;
    text(&out)
}

/// `spotcal pdtpm calibrate`: the report and the calibrated geometry, as a JSON pair.
#[pyfunction]
#[pyo3(signature = (geometry, measurements, method, pose_std, reading_std))]
fn pdtpm_calibrate(
    py: Python<'_>,
    geometry: &str,
    measurements: &str,
    method: &str,
    pose_std: Option<[f64; 3]>,
    reading_std: Option<f64>,
) -> PyResult<String> {
    let g = io::parse_geometry(geometry, Path::new("geometry")).map_err(input_err)?;
    let data =
        io::parse_measurements(measurements, Path::new("measurements")).map_err(input_err)?;
    use spotcal::kinematics::calibration::Method;
    let mut options = commands::PdtpmOptions::default().method(match method {
        "ik" => Method::InverseKinematic,
        "implicit" => Method::Implicit,
        m => {
            return Err(input_err(format!(
                "method: expected \"ik\" or \"implicit\", got {m:?}"
            )));
        }
    });
    if let Some(s) = pose_std {
        options = options.pose_std(s);
    }
    if let Some(s) = reading_std {
        options = options.reading_std(s);
    }
    let (out, geometry) = py
        .detach(|| commands::pdtpm_calibrate(&g, &data, &options, "measurements"))
        .map_err(raise)?;
    text(&serde_json::json!([out, geometry]))
}

/// `spotcal camera calibrate`.
#[pyfunction]
#[pyo3(signature = (target, images, model, skew))]
fn camera_calibrate(
    py: Python<'_>,
    target: &str,
    images: &Bound<'_, PyAny>,
    model: &str,
    skew: bool,
) -> PyResult<String> {
    let target = io::parse_target(target, Path::new("target")).map_err(input_err)?;
    let frames = frames(images)?;
    let named: Vec<(String, &Frame)> = frames.iter().map(|(n, f)| (n.clone(), f)).collect();
    use spotcal::camera::{DistortionModel, ModelChoice};
    let model = match model {
        "auto" => ModelChoice::Auto,
        "pinhole" => ModelChoice::Fixed(DistortionModel::Pinhole),
        "k1" => ModelChoice::Fixed(DistortionModel::K1),
        "k1k2" => ModelChoice::Fixed(DistortionModel::K1K2),
        "opencv5" => ModelChoice::Fixed(DistortionModel::OpenCv5),
        m => {
            return Err(input_err(format!(
                "model: expected auto, pinhole, k1, k1k2 or opencv5, got {m:?}"
            )));
        }
    };
    let options = commands::CameraOptions::default().model(model).skew(skew);
    let (out, _) = py
        .detach(|| commands::camera_calibrate(&target, &named, &options))
        .map_err(raise)?;
    text(&out)
}

/// The compiled module.
#[pymodule]
fn _spotcal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpotcalError", m.py().get_type::<SpotcalError>())?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("ComputationError", m.py().get_type::<ComputationError>())?;
    m.add_function(wrap_pyfunction!(detect_u8, m)?)?;
    m.add_function(wrap_pyfunction!(detect_u16, m)?)?;
    m.add_function(wrap_pyfunction!(homography, m)?)?;
    m.add_function(wrap_pyfunction!(planar_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(planar_measure, m)?)?;
    m.add_function(wrap_pyfunction!(laser_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(handeye_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(handeye_images, m)?)?;
    m.add_function(wrap_pyfunction!(handeye_plan, m)?)?;
    m.add_function(wrap_pyfunction!(pdtpm_ik, m)?)?;
    m.add_function(wrap_pyfunction!(pdtpm_dk, m)?)?;
    m.add_function(wrap_pyfunction!(pdtpm_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(camera_calibrate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
