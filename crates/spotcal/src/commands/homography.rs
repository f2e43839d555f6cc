//! `spotcal homography`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use spotcal_geometry::homography::{self, MlConfig, MsacConfig};
use spotcal_geometry::nalgebra::Point2;

use super::{CommandError, geometry_failure};
use crate::io;

/// The closed form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum HomographyMethod {
    /// Harker & O'Leary's (the default).
    #[default]
    Harker,
    /// The normalised DLT.
    Dlt,
}

/// The refinement after the closed form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum HomographyRefine {
    /// None.
    None,
    /// Maximum likelihood on the image errors (the default).
    #[default]
    Ml,
}

/// Options of [`homography()`]; defaults as `spotcal homography`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct HomographyOptions {
    /// The closed form.
    pub method: HomographyMethod,
    /// The refinement.
    pub refine: HomographyRefine,
    /// MSAC first, with this inlier threshold (px) and seed.
    pub robust: Option<(f64, u64)>,
}

impl HomographyOptions {
    /// Set the closed form.
    pub fn method(mut self, m: HomographyMethod) -> Self {
        self.method = m;
        self
    }
    /// Set the refinement.
    pub fn refine(mut self, r: HomographyRefine) -> Self {
        self.refine = r;
        self
    }
    /// Run MSAC first.
    pub fn robust(mut self, threshold_px: f64, seed: u64) -> Self {
        self.robust = Some((threshold_px, seed));
        self
    }
}

/// `spotcal homography` on point pairs.
///
/// # Errors
/// [`CommandError`] with the command's messages, each starting with `context`.
pub fn homography(
    image: &[Point2<f64>],
    plane: &[Point2<f64>],
    options: &HomographyOptions,
    context: &str,
) -> Result<Value, CommandError> {
    let fail = |e| geometry_failure(context, e);
    let (image, plane, inliers) = if let Some((threshold, seed)) = options.robust {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = MsacConfig::default().threshold_px(threshold);
        let r = homography::msac(image, plane, &cfg, &mut rng).map_err(fail)?;
        let im = r.inliers.iter().map(|&i| image[i]).collect();
        let pl = r.inliers.iter().map(|&i| plane[i]).collect();
        (im, pl, Some(r.inliers))
    } else {
        (image.to_vec(), plane.to_vec(), None)
    };
    let closed = match options.method {
        HomographyMethod::Harker => homography::harker(&image, &plane),
        HomographyMethod::Dlt => homography::dlt(&image, &plane),
    }
    .map_err(fail)?;
    let method = match options.method {
        HomographyMethod::Harker => "harker",
        HomographyMethod::Dlt => "dlt",
    };
    let mut extra = serde_json::Map::new();
    extra.insert("n".into(), json!(image.len()));
    let (h, rms_px, refine) = match options.refine {
        HomographyRefine::None => {
            let rms = closed.rms_image_error(&image, &plane).ok_or_else(|| {
                CommandError::compute(format!("{context}: a plane point maps to infinity"))
            })?;
            (closed, rms, "none")
        }
        HomographyRefine::Ml => {
            let est = homography::refine_ml(&closed, &image, &plane, &MlConfig::default())
                .map_err(fail)?;
            if !est.converged {
                return Err(CommandError::compute(format!(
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
    Ok(out)
}
