//! `spotcal homography --pairs FILE [--method harker|dlt] [--refine none|ml]`.

use std::path::PathBuf;

use clap::ValueEnum;
use spotcal::commands::{HomographyMethod, HomographyOptions, HomographyRefine, homography};
use spotcal::io;

use super::Failure;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Method {
    /// Harker-O'Leary closed form (Neumayr et al. 2011, eqs. 1-16).
    Harker,
    /// Normalised DLT (Hartley & Zisserman alg. 4.2).
    Dlt,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Refine {
    /// The closed form only.
    None,
    /// Maximum likelihood: image reprojection error, Levenberg-Marquardt.
    Ml,
}

/// Estimate `plane_from_image` and `image_from_plane` from point pairs.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct Args {
    /// JSON file `{"pairs": [{"image": [u, v], "plane": [x, y]}, ...]}` (n >= 4).
    #[arg(long, value_name = "FILE")]
    pairs: PathBuf,
    /// Closed-form estimator.
    #[arg(long, value_enum, default_value = "harker")]
    method: Method,
    /// Refinement after the closed form.
    #[arg(long, value_enum, default_value = "ml")]
    refine: Refine,
    /// Reject outliers with MSAC before refining; adds "inliers" to the output.
    #[arg(long)]
    robust: bool,
    /// MSAC inlier threshold on the reprojection distance, px.
    #[arg(long, default_value_t = 3.0, value_name = "PX")]
    threshold: f64,
    /// Seed of the MSAC sampler (ChaCha8).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the JSON here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub(crate) fn run(args: &Args) -> Result<(), Failure> {
    let pairs = io::read_pairs(&args.pairs)?;
    let mut options = HomographyOptions::default()
        .method(match args.method {
            Method::Harker => HomographyMethod::Harker,
            Method::Dlt => HomographyMethod::Dlt,
        })
        .refine(match args.refine {
            Refine::None => HomographyRefine::None,
            Refine::Ml => HomographyRefine::Ml,
        });
    if args.robust {
        options = options.robust(args.threshold, args.seed);
    }
    let out = homography(
        &pairs.image,
        &pairs.plane,
        &options,
        &args.pairs.display().to_string(),
    )?;
    io::write_json(&out, args.output.as_deref())?;
    Ok(())
}
