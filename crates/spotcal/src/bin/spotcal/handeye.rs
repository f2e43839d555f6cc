//! `spotcal handeye --poses FILE [--method dornaika]`, `spotcal handeye --target FILE
//! --intrinsics FILE --robot-poses FILE IMAGE...` (from images) and `spotcal handeye
//! --plan FILE --target FILE --intrinsics FILE` (the planning aid).

use std::path::PathBuf;

use clap::ValueEnum;
use spotcal::commands::{HandEyeOptions, handeye_images, handeye_plan, handeye_poses};
use spotcal::handeye::ResidualFrame;
use spotcal::handeye_images::Setup;
use spotcal::io;

use super::Failure;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Method {
    /// Dornaika & Horaud (1998) closed form, then Levenberg-Marquardt on the pose
    /// residuals.
    Dornaika,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum SetupArg {
    /// Camera fixed, target on the hand: `camera_from_target_i = camera_from_base *
    /// base_from_ee_i * ee_from_target` (AX = YB, Dornaika & Horaud).
    EyeToHand,
    /// Camera on the hand, target fixed: `base_from_target = base_from_ee_i *
    /// ee_from_camera * camera_from_target_i` (AX = XB: Park & Martin, then the same
    /// refinement on the poses as measured).
    EyeInHand,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum FrameArg {
    /// `measured^-1 * predicted`: the error of the target origin. Right when
    /// `camera_from_target` is measured directly (PnP of a target on the hand).
    Target,
    /// `predicted * measured^-1`: the error of the camera origin. Right when
    /// `camera_from_target` is the inverse of a measured pose, e.g. eye-in-hand data
    /// fed as `base_from_ee = fMe`, `camera_from_target = cMo^-1`.
    Camera,
}

/// Robot-world-hand-eye calibration AX = YB: `camera_from_target_i = camera_from_base *
/// base_from_ee_i * ee_from_target` (eye-to-hand, target on the hand; eye-in-hand data
/// fit with the camera poses inverted, see docs/handeye.md).
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct Args {
    /// `{"poses": [{"base_from_ee": {rotation, translation}, "camera_from_target":
    /// {rotation, translation}}, ...]}` (mm), at least 3 poses rotating about two axes.
    /// Or give images with --target, --intrinsics and --robot-poses.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["robot_poses", "plan"])]
    poses: Option<PathBuf>,
    /// From images: the target file (contract, "Target file").
    #[arg(long, value_name = "FILE")]
    target: Option<PathBuf>,
    /// From images: the camera's intrinsics (any `--intrinsics` format).
    #[arg(long, value_name = "FILE")]
    intrinsics: Option<PathBuf>,
    /// From images: `{"poses": [{"image": "img_03.png", "base_from_ee": {..}}, ...]}`,
    /// matched to the images by file name.
    #[arg(long, value_name = "FILE", requires_all = ["target", "intrinsics"])]
    robot_poses: Option<PathBuf>,
    /// Planning aid: `{"poses": [{"base_from_ee": {..}}, ...], "<first>": {..},
    /// "<second>": {..}, "pixel_sigma": 0.05}` (the setup's two transforms as guesses);
    /// prints the standard deviations a calibration from images at these poses would
    /// have. Needs --target and --intrinsics (with the image size).
    #[arg(long, value_name = "FILE", requires_all = ["target", "intrinsics"], conflicts_with = "robot_poses")]
    plan: Option<PathBuf>,
    /// From images: the images (PNG, TIFF, PGM; 8 or 16 bit).
    #[arg(value_name = "IMAGE", requires = "robot_poses")]
    images: Vec<PathBuf>,
    /// Where the camera is. The input is the same in both: `camera_from_target` as the
    /// camera measures it (OpenCV's rvec/tvec, ViSP's cMo), never inverted.
    #[arg(long, value_enum, default_value = "eye-to-hand")]
    setup: SetupArg,
    /// Solver.
    #[arg(long, value_enum, default_value = "dornaika")]
    method: Method,
    /// Frame of the pose residuals (default `target`: the measured `camera_from_target`'s
    /// own; `camera` for eye-to-hand data fed inverted).
    #[arg(long, value_enum, default_value = "target")]
    residual_frame: FrameArg,
    /// Fixed weight of the rotation residuals, mm/rad (default: estimated from the data
    /// by variance-component estimation).
    #[arg(long, value_name = "MM_PER_RAD")]
    rotation_weight: Option<f64>,
    /// Write the JSON here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub(crate) fn run(a: &Args) -> Result<(), Failure> {
    let setup = match a.setup {
        SetupArg::EyeToHand => Setup::EyeToHand,
        SetupArg::EyeInHand => Setup::EyeInHand,
    };
    if let (Some(plan), Some(target), Some(intrinsics)) = (&a.plan, &a.target, &a.intrinsics) {
        return run_plan(a, setup, plan, target, intrinsics);
    }
    if let (Some(robot), Some(target), Some(intrinsics)) =
        (&a.robot_poses, &a.target, &a.intrinsics)
    {
        return run_images(a, setup, robot, target, intrinsics);
    }
    let Some(poses_path) = &a.poses else {
        return Err(Failure::Input(
            "give --poses FILE, or images with --target, --intrinsics and --robot-poses, or \
             --plan with --target and --intrinsics"
                .into(),
        ));
    };
    let poses = io::read_handeye_poses(poses_path)?;
    let mut options =
        HandEyeOptions::default()
            .setup(setup)
            .residual_frame(match a.residual_frame {
                FrameArg::Target => ResidualFrame::Target,
                FrameArg::Camera => ResidualFrame::Camera,
            });
    if let Some(w) = a.rotation_weight {
        options = options.rotation_weight(w);
    }
    // One method per setup today (`--method dornaika`; Park-Martin's closed form starts
    // eye-in-hand).
    let Method::Dornaika = a.method;
    let out = handeye_poses(&poses, &options, &poses_path.display().to_string())?;
    io::write_json(&out, a.output.as_deref())?;
    Ok(())
}

fn run_images(
    a: &Args,
    setup: Setup,
    robot_path: &std::path::Path,
    target_path: &std::path::Path,
    intrinsics_path: &std::path::Path,
) -> Result<(), Failure> {
    let target = io::read_target(target_path)?;
    let camera = io::read_intrinsics(intrinsics_path)?;
    let robot = io::read_robot_poses(robot_path)?;
    if a.images.is_empty() {
        return Err(Failure::Input("no images given".into()));
    }
    let mut frames = Vec::with_capacity(a.images.len());
    for path in &a.images {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let pose = robot
            .iter()
            .find(|(image, _)| {
                std::path::Path::new(image)
                    .file_name()
                    .map(|n| n.to_string_lossy())
                    == Some(name.as_str().into())
            })
            .map(|(_, p)| *p)
            .ok_or_else(|| {
                Failure::Input(format!(
                    "{}: no pose for image {name}",
                    robot_path.display()
                ))
            })?;
        frames.push((path.display().to_string(), io::read_frame(path)?, pose));
    }
    let images: Vec<_> = frames.iter().map(|(n, f, p)| (n.clone(), f, *p)).collect();
    let out = handeye_images(
        setup,
        &camera,
        &target,
        &images,
        &robot_path.display().to_string(),
    )?;
    io::write_json(&out, a.output.as_deref())?;
    Ok(())
}

fn run_plan(
    a: &Args,
    setup: Setup,
    plan_path: &std::path::Path,
    target_path: &std::path::Path,
    intrinsics_path: &std::path::Path,
) -> Result<(), Failure> {
    let target = io::read_target(target_path)?;
    let camera = io::read_intrinsics(intrinsics_path)?;
    let plan = io::read_plan(plan_path, setup)?;
    let out = handeye_plan(
        setup,
        &camera,
        &target,
        &plan,
        &plan_path.display().to_string(),
    )?;
    io::write_json(&out, a.output.as_deref())?;
    Ok(())
}
