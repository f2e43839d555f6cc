//! `spotcal planar calibrate | measure [--joint]` (contract: `../shared/cli-contract.md`).

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use spotcal::commands::{PlanarOptions, planar_calibrate, planar_measure};
use spotcal::io;
use spotcal::planar::identify::Handedness;
use spotcal::planar::{CalibrationMethod, PlanarPose};
use spotcal::spots::{Frame, Polarity};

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

fn options(polarity: PolarityArg) -> PlanarOptions {
    PlanarOptions::default().polarity(match polarity {
        PolarityArg::Bright => Polarity::Bright,
        PolarityArg::Dark => Polarity::Dark,
    })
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
    let mut options = options(a.polarity)
        .method(match a.method {
            MethodArg::Contours => CalibrationMethod::Contours,
            MethodArg::CentreMl => CalibrationMethod::CentreMl,
            MethodArg::ClosedForm => CalibrationMethod::ClosedForm,
        })
        .handedness(match a.handedness {
            HandednessArg::Image => Handedness::Image,
            HandednessArg::Mirrored => Handedness::Mirrored,
            HandednessArg::Any => Handedness::Any,
        });
    if let Some(t) = a.model_tolerance {
        options = options.model_tolerance(t);
    }
    if let Some(p) = &a.intrinsics {
        options = options.camera(p.display().to_string(), io::read_intrinsics(p)?);
    }
    let frames: Vec<Frame> = images
        .iter()
        .map(|(p, _)| io::read_frame(p))
        .collect::<Result<_, _>>()?;
    let named: Vec<(String, &Frame, PlanarPose)> = images
        .iter()
        .zip(&frames)
        .map(|((p, pose), f)| (p.display().to_string(), f, *pose))
        .collect();
    let (out, symmetric) = planar_calibrate(&layout, &named, &options)?;
    if symmetric {
        eprintln!(
            "spotcal: warning: the layout is symmetric; LED ids hold only up to its symmetry"
        );
    }
    if let Some(p) = &a.output {
        io::write_json(&out, Some(p))?;
    }
    io::write_json(&out, None)?;
    Ok(())
}

fn run_measure(a: &MeasureArgs) -> Result<(), Failure> {
    let cal = io::read_calibration(&a.calibration)?;
    let frames: Vec<Result<Frame, String>> = a
        .images
        .iter()
        .map(|p| io::read_frame(p).map_err(|e| e.to_string()))
        .collect();
    let named: Vec<(String, Result<&Frame, String>)> = a
        .images
        .iter()
        .zip(&frames)
        .map(|(p, f)| (p.display().to_string(), f.as_ref().map_err(Clone::clone)))
        .collect();
    let (poses, refined) = planar_measure(&cal, &named, &options(a.polarity).joint(a.joint))?;
    match &refined {
        Some(c) => {
            if let Some(p) = &a.output {
                io::write_json(c, Some(p))?;
            }
            io::write_json(&poses, None)?;
        }
        None => io::write_json(&poses, a.output.as_deref())?,
    }
    Ok(())
}
