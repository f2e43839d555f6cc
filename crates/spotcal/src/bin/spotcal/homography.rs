//! `spotcal homography --pairs FILE [--method harker|dlt] [--refine none|ml]`.

use std::path::PathBuf;

use clap::ValueEnum;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use spotcal::geometry::homography::{self, MlConfig, MsacConfig};
use spotcal::io;

use super::{Failure, geometry_failure};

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
    let context = args.pairs.display().to_string();
    let fail = |e| geometry_failure(&context, e);
    let (image, plane, inliers) = if args.robust {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let cfg = MsacConfig::default().threshold_px(args.threshold);
        let r = homography::msac(&pairs.image, &pairs.plane, &cfg, &mut rng).map_err(fail)?;
        let im = r.inliers.iter().map(|&i| pairs.image[i]).collect();
        let pl = r.inliers.iter().map(|&i| pairs.plane[i]).collect();
        (im, pl, Some(r.inliers))
    } else {
        (pairs.image.clone(), pairs.plane.clone(), None)
    };
    let closed = match args.method {
        Method::Harker => homography::harker(&image, &plane),
        Method::Dlt => homography::dlt(&image, &plane),
    }
    .map_err(fail)?;
    let method = match args.method {
        Method::Harker => "harker",
        Method::Dlt => "dlt",
    };
    let mut extra = serde_json::Map::new();
    extra.insert("n".into(), json!(image.len()));
    let (h, rms_px, refine) = match args.refine {
        Refine::None => {
            let rms = closed.rms_image_error(&image, &plane).ok_or_else(|| {
                Failure::Compute(format!("{context}: a plane point maps to infinity"))
            })?;
            (closed, rms, "none")
        }
        Refine::Ml => {
            let est = homography::refine_ml(&closed, &image, &plane, &MlConfig::default())
                .map_err(fail)?;
            if !est.converged {
                return Err(Failure::Compute(format!(
                    "{context}: ML refinement did not converge in {} iterations",
                    est.iterations
                )));
            }
            extra.insert("iterations".into(), json!(est.iterations));
            if let Some(s) = est.sigma_px {
                extra.insert("sigma_px".into(), json!(s));
            }
            (est.homography, est.rms_px, "ml")
        }
    };
    let mut out = io::homography_json(&h, rms_px, method, refine);
    if let Some(obj) = out.as_object_mut() {
        obj.extend(extra);
        if let Some(inl) = inliers {
            obj.insert("inliers".into(), json!(inl));
        }
    }
    io::write_json(&out, args.output.as_deref())?;
    Ok(())
}
