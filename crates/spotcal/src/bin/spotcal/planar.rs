//! `spotcal planar calibrate | measure [--joint]` (contract: `../shared/cli-contract.md`).

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use serde_json::json;
use spotcal::io;
use spotcal::planar::identify::{Handedness, IdentifyConfig};
use spotcal::planar::{
    Calibration, CalibrationConfig, CalibrationMethod, CalibrationView, PlanarError, PlanarPose,
    PoseMeasurement, calibrate_views, measure, measure_joint,
};
use spotcal::spots::{Detector, DetectorConfig, Polarity, Spot};

use super::Failure;

/// Planar pose measurement of the PDTPM with an LED plate (Neumayr et al. 2011).
#[derive(Subcommand)]
pub(crate) enum Command {
    /// Calibrate the camera at the known calibration pose (or several images at known
    /// poses): writes `ff_from_image`.
    Calibrate(CalibrateArgs),
    /// Measure EE poses (a, b, phi) with a calibration.
    Measure(MeasureArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum PolarityArg {
    /// Bright LEDs on a dark ground.
    Bright,
    /// Dark discs on a bright ground (a printed circle grid).
    Dark,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum HandednessArg {
    /// The layout's coordinates, seen from the camera, run like the image's (x right, y
    /// down, at any rotation).
    Image,
    /// Seen from the camera, the layout is mirrored (x right, y up).
    Mirrored,
    /// Either (a mirrored layout file is then not detected).
    Any,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum MethodArg {
    /// The LEDs' contours fitted to the known circles (eqs. 17-21, the paper's method;
    /// 1-3 um of model error on small blurred LEDs).
    Contours,
    /// Maximum likelihood on the blob centres, perspective bias modelled (the default).
    CentreMl,
    /// The Harker-O'Leary closed form only.
    ClosedForm,
}

/// `A,B,PHI` (mm, mm, rad); may start with a minus sign.
fn parse_pose(s: &str) -> Result<[f64; 3], String> {
    match io::parse_numbers(s)?[..] {
        [a, b, phi] => Ok([a, b, phi]),
        _ => Err(format!(
            "expected A,B,PHI (three finite numbers), got {s:?}"
        )),
    }
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct CalibrateArgs {
    /// LED layout file.
    #[arg(long, value_name = "FILE")]
    layout: PathBuf,
    /// Calibration pose of the EE in FF: A,B,PHI (mm, mm, rad).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true, value_name = "A,B,PHI",
          required_unless_present = "poses", conflicts_with = "poses", requires = "image")]
    pose: Option<[f64; 3]>,
    /// Image of the LED plate at the calibration pose.
    #[arg(required_unless_present = "poses", conflicts_with = "poses")]
    image: Option<PathBuf>,
    /// Several calibration images at known poses: `{"images": [{"image": "cal_1.png",
    /// "pose": [a, b, phi]}, ...]}`, paths relative to this file. The map is fitted to
    /// every image's LEDs; an image that does not fit the others is refused.
    #[arg(long, value_name = "FILE")]
    poses: Option<PathBuf>,
    /// Spot polarity.
    #[arg(long, value_enum, default_value = "bright")]
    polarity: PolarityArg,
    /// Estimator after the closed form.
    #[arg(long, value_enum, default_value = "centre-ml")]
    method: MethodArg,
    /// Known intrinsics and distortion (spotcal JSON): centres and contours are
    /// undistorted before the homography, and a 4-LED plate can be identified (its pose
    /// is then fitted instead of a homography).
    #[arg(long, value_name = "FILE")]
    intrinsics: Option<PathBuf>,
    /// How the layout appears from the camera.
    #[arg(long, value_enum, default_value = "image")]
    handedness: HandednessArg,
    /// How well a homography describes the LED centres, px, when you know it better than
    /// the spot noise says (e.g. lens distortion without --intrinsics). Default: the
    /// noise and the redundancy decide.
    #[arg(long, value_name = "PX")]
    model_tolerance: Option<f64>,
    /// Also write the calibration JSON here.
    #[arg(short, long, value_name = "CALIBRATION")]
    output: Option<PathBuf>,
}

#[derive(clap::Args)]
pub(crate) struct MeasureArgs {
    /// Calibration file from `spotcal planar calibrate`.
    #[arg(long, value_name = "CALIBRATION")]
    calibration: PathBuf,
    /// Images to measure.
    #[arg(required = true, value_name = "IMAGE")]
    images: Vec<PathBuf>,
    /// Spot polarity.
    #[arg(long, value_enum, default_value = "bright")]
    polarity: PolarityArg,
    /// Refine the calibration's map together with every image's pose (the map's prior is
    /// the calibration's covariance). The poses are printed; `-o` writes the refined
    /// calibration.
    #[arg(long)]
    joint: bool,
    /// Write the JSON here instead of stdout (with `--joint`: the refined calibration).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

fn detector(p: PolarityArg) -> Result<Detector, Failure> {
    let polarity = match p {
        PolarityArg::Bright => Polarity::Bright,
        PolarityArg::Dark => Polarity::Dark,
    };
    Detector::new(DetectorConfig::default().polarity(polarity))
        .map_err(|e| Failure::Input(e.to_string()))
}

pub(crate) fn run(cmd: &Command) -> Result<(), Failure> {
    match cmd {
        Command::Calibrate(a) => run_calibrate(a),
        Command::Measure(a) => run_measure(a),
    }
}

fn run_calibrate(a: &CalibrateArgs) -> Result<(), Failure> {
    let layout = io::read_layout(&a.layout)?;
    // The images and their poses: one from the command line, or a poses file.
    let images: Vec<(PathBuf, PlanarPose)> = match (&a.poses, &a.pose, &a.image) {
        (Some(file), _, _) => io::read_calibration_images(file)?
            .into_iter()
            .map(|c| (c.image, c.pose))
            .collect(),
        (None, Some(p), Some(image)) => {
            let pose = PlanarPose::new(p[0], p[1], p[2])
                .map_err(|e| Failure::Input(format!("--pose: {e}")))?;
            vec![(image.clone(), pose)]
        }
        // clap requires --poses or both --pose and IMAGE.
        _ => {
            return Err(Failure::Input(
                "give --pose A,B,PHI and an IMAGE, or --poses FILE".into(),
            ));
        }
    };
    let det = detector(a.polarity)?;
    let method = match a.method {
        MethodArg::Contours => CalibrationMethod::Contours,
        MethodArg::CentreMl => CalibrationMethod::CentreMl,
        MethodArg::ClosedForm => CalibrationMethod::ClosedForm,
    };
    let handedness = match a.handedness {
        HandednessArg::Image => Handedness::Image,
        HandednessArg::Mirrored => Handedness::Mirrored,
        HandednessArg::Any => Handedness::Any,
    };
    let mut identify = IdentifyConfig::default().handedness(handedness);
    if let Some(t) = a.model_tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(Failure::Input(format!(
                "--model-tolerance: must be a positive number of pixels, got {t}"
            )));
        }
        identify = identify.tolerance(t);
    }
    let mut cfg = CalibrationConfig::default()
        .method(method)
        .identify(identify);
    let camera = a
        .intrinsics
        .as_ref()
        .map(|p| io::read_intrinsics(p).map(|c| (p, c)))
        .transpose()?;
    let mut spots: Vec<Vec<Spot>> = Vec::with_capacity(images.len());
    for (path, _) in &images {
        let frame = io::read_frame(path)?;
        if let Some((p, c)) = &camera {
            same_size(c, &frame).map_err(|e| {
                Failure::Input(format!(
                    "--intrinsics {}: {e} ({})",
                    p.display(),
                    path.display()
                ))
            })?;
        }
        spots.push(
            det.detect(&frame)
                .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?,
        );
    }
    if let Some((_, c)) = camera {
        cfg = cfg.camera(c);
    }
    let views: Vec<CalibrationView<'_>> = spots
        .iter()
        .zip(&images)
        .map(|(s, (_, pose))| CalibrationView {
            spots: s,
            pose: *pose,
        })
        .collect();
    let cal = calibrate_views(&views, &layout, &cfg).map_err(|e| {
        // Which image: the single one, or the one the error names.
        let (path, e) = match e {
            PlanarError::InView { view, source } => {
                (&images[view.min(images.len() - 1)].0, *source)
            }
            e => (&images[0].0, e),
        };
        match e {
            // The contract's refusal: the line says `not identified:` first, then where.
            PlanarError::Identification { reason } => {
                Failure::Input(format!("not identified: {}: {reason}", path.display()))
            }
            e => Failure::Input(format!("{}: {e}", path.display())),
        }
    })?;
    if !layout.symmetries().is_empty() {
        eprintln!(
            "spotcal: warning: the layout is symmetric; LED ids hold only up to its symmetry"
        );
    }
    let mut out = io::calibration_json(&cal);
    if let Some(obj) = out.as_object_mut() {
        obj.insert("image".into(), json!(images[0].0.display().to_string()));
        obj.insert("spots".into(), json!(spots[0].len()));
        if let Some(serde_json::Value::Array(views)) = obj.get_mut("views") {
            for ((v, (path, _)), s) in views.iter_mut().zip(&images).zip(&spots) {
                if let Some(v) = v.as_object_mut() {
                    v.insert("image".into(), json!(path.display().to_string()));
                    v.insert("spots".into(), json!(s.len()));
                }
            }
        }
    }
    if let Some(p) = &a.output {
        io::write_json(&out, Some(p))?;
    }
    io::write_json(&out, None)?;
    Ok(())
}

fn run_measure(a: &MeasureArgs) -> Result<(), Failure> {
    let cal = io::read_calibration(&a.calibration)?;
    let det = detector(a.polarity)?;
    let detected: Vec<Result<Vec<Spot>, String>> = a
        .images
        .iter()
        .map(|path| {
            io::read_frame(path)
                .map_err(|e| e.to_string())
                .and_then(|f| match &cal.camera {
                    Some(c) => same_size(c, &f)
                        .map(|()| f)
                        .map_err(|e| format!("the calibration's camera: {e}")),
                    None => Ok(f),
                })
                .and_then(|f| det.detect(&f).map_err(|e| e.to_string()))
        })
        .collect();
    // The spots' own centre uncertainties are used; 0.01 px where a spot has none.
    let (results, refined): (Vec<Result<PoseMeasurement, String>>, Option<Calibration>) = if a.joint
    {
        let spots: Vec<&[Spot]> = detected
            .iter()
            .filter_map(|d| d.as_ref().ok().map(Vec::as_slice))
            .collect();
        let joint = measure_joint(&spots, &cal, 0.01)
            .map_err(|e| Failure::Input(format!("--joint: {e}")))?;
        let mut each = joint.poses.into_iter();
        let results = detected
            .iter()
            .map(|d| match d {
                Ok(_) => each
                    .next()
                    .unwrap_or_else(|| {
                        Err(PlanarError::Degenerate {
                            reason: "not measured".into(),
                        })
                    })
                    .map_err(|e| e.to_string()),
                Err(e) => Err(e.clone()),
            })
            .collect();
        (results, Some(joint.calibration))
    } else {
        let results = detected
            .iter()
            .map(|d| {
                d.as_ref()
                    .map_err(Clone::clone)
                    .and_then(|spots| measure(spots, &cal, 0.01).map_err(|e| e.to_string()))
            })
            .collect();
        (results, None)
    };
    let mut poses = Vec::new();
    let mut measured = 0;
    let mut last_error = String::new();
    for (path, result) in a.images.iter().zip(results) {
        let name = path.display().to_string();
        match result {
            Ok(m) => {
                measured += 1;
                let sd = m.std();
                poses.push(json!({
                    "image": name, "a": m.pose.a, "b": m.pose.b, "phi": m.pose.phi,
                    "leds": m.leds, "rms_mm": m.rms_mm,
                    "std": {"a": sd[0], "b": sd[1], "phi": sd[2]},
                }));
            }
            Err(e) => {
                last_error = format!("{name}: {e}");
                poses.push(json!({"image": name, "error": e}));
            }
        }
    }
    if measured == 0 {
        return Err(Failure::Input(format!(
            "no image could be measured ({last_error})"
        )));
    }
    match &refined {
        Some(c) => {
            if let Some(p) = &a.output {
                io::write_json(&io::calibration_json(c), Some(p))?;
            }
            io::write_json(&json!({ "poses": poses }), None)?;
        }
        None => io::write_json(&json!({ "poses": poses }), a.output.as_deref())?,
    }
    Ok(())
}

/// The camera's image size, when it has one, is the frame's: intrinsics of another
/// resolution (or another camera) would place every ray wrongly.
fn same_size(
    camera: &spotcal::geometry::camera::Camera,
    frame: &spotcal::spots::Frame,
) -> Result<(), String> {
    match camera.image_size {
        Some([w, h]) if (w as usize, h as usize) != (frame.width(), frame.height()) => {
            Err(format!(
                "intrinsics for a {w} x {h} image, the image is {} x {}",
                frame.width(),
                frame.height()
            ))
        }
        _ => Ok(()),
    }
}
