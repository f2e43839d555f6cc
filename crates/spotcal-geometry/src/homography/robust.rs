//! Robust homography estimation: MSAC (Torr & Zisserman 2000) over minimal 4-point
//! samples, with the Harker-O'Leary closed form as the minimal solver and the ML
//! refinement on the consensus set.

use nalgebra::Point2;
use rand::{Rng, RngExt};

use super::{Homography, MlConfig, MlEstimate, harker, refine_ml};
use crate::{GeometryError, Result};

/// Options of [`msac`]. Build by value: `MsacConfig::default().threshold_px(2.0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MsacConfig {
    /// Inlier threshold on the image reprojection distance, px. Default 3.0
    /// (OpenCV's `ransacReprojThreshold` default).
    pub threshold_px: f64,
    /// Probability of drawing at least one all-inlier sample. Default 0.999.
    pub confidence: f64,
    /// Upper bound on samples. Default 2000 (OpenCV's `maxIters`).
    pub max_iterations: usize,
}

impl Default for MsacConfig {
    fn default() -> Self {
        Self {
            threshold_px: 3.0,
            confidence: 0.999,
            max_iterations: 2000,
        }
    }
}

impl MsacConfig {
    /// Set the inlier threshold, px.
    pub fn threshold_px(mut self, t: f64) -> Self {
        self.threshold_px = t;
        self
    }
    /// Set the confidence in (0, 1).
    pub fn confidence(mut self, c: f64) -> Self {
        self.confidence = c;
        self
    }
    /// Set the maximum number of samples.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
}

/// Result of [`msac`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RobustEstimate {
    /// ML estimate on the final inlier set.
    pub estimate: MlEstimate,
    /// Indices of the inliers, ascending.
    pub inliers: Vec<usize>,
    /// Samples drawn.
    pub samples: usize,
}

/// Robust estimate for correspondence sets with outliers (MSAC, truncated quadratic
/// cost on the image reprojection distance). Randomness comes from the injected `rng`
/// (spotcal uses `rand_chacha::ChaCha8Rng`): the same seed gives the same answer.
/// Corresponds to OpenCV's `cv::findHomography(src, dst, RANSAC)`.
///
/// Errors: invalid input as [`harker`]; [`GeometryError::InvalidParameter`] for a bad
/// configuration; [`GeometryError::Degenerate`] when no sample yields a consensus of at
/// least 4 points.
pub fn msac<R: Rng + ?Sized>(
    image: &[Point2<f64>],
    plane: &[Point2<f64>],
    config: &MsacConfig,
    rng: &mut R,
) -> Result<RobustEstimate> {
    if !(config.threshold_px.is_finite() && config.threshold_px > 0.0) {
        return Err(GeometryError::InvalidParameter {
            name: "threshold_px",
            reason: format!("must be finite and positive, got {}", config.threshold_px),
        });
    }
    if !(config.confidence > 0.0 && config.confidence < 1.0) {
        return Err(GeometryError::InvalidParameter {
            name: "confidence",
            reason: format!("must be in (0, 1), got {}", config.confidence),
        });
    }
    // Validate the whole set once (lengths, finiteness, duplicates, spread).
    super::validate(image, plane)?;
    let n = image.len();
    let t2 = config.threshold_px * config.threshold_px;
    let mut best: Option<(f64, Homography)> = None;
    let mut needed = config.max_iterations;
    let mut samples = 0;
    let mut sample_image = [Point2::origin(); 4];
    let mut sample_plane = [Point2::origin(); 4];
    while samples < needed.min(config.max_iterations) {
        samples += 1;
        let idx = draw_four(n, rng);
        for (k, &i) in idx.iter().enumerate() {
            sample_image[k] = image[i];
            sample_plane[k] = plane[i];
        }
        // Degenerate samples (three collinear) are simply skipped.
        let Ok(h) = harker(&sample_image, &sample_plane) else {
            continue;
        };
        let (cost, inliers) = score(&h, image, plane, t2);
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, h));
            let w = inliers as f64 / n as f64;
            needed = adaptive_samples(w, config.confidence);
        }
    }
    let (_, h) = best.ok_or_else(|| GeometryError::Degenerate {
        reason: "every 4-point sample was degenerate".into(),
    })?;
    // Refine on the consensus set, then re-select the inliers with the refined model
    // (twice at most: the set rarely changes after the first pass).
    let mut inliers = inlier_indices(&h, image, plane, t2);
    let mut estimate = None;
    for _ in 0..2 {
        if inliers.len() < 4 {
            return Err(GeometryError::Degenerate {
                reason: format!(
                    "no consensus: only {} points within {} px",
                    inliers.len(),
                    config.threshold_px
                ),
            });
        }
        let (im, pl): (Vec<_>, Vec<_>) = inliers.iter().map(|&i| (image[i], plane[i])).unzip();
        let start = harker(&im, &pl)?;
        let est = refine_ml(&start, &im, &pl, &MlConfig::default())?;
        let again = inlier_indices(&est.homography, image, plane, t2);
        let stable = again == inliers;
        estimate = Some(est);
        if stable {
            break;
        }
        inliers = again;
    }
    let estimate = estimate.ok_or_else(|| GeometryError::Degenerate {
        reason: "no consensus".into(),
    })?;
    Ok(RobustEstimate {
        estimate,
        inliers,
        samples,
    })
}

fn draw_four<R: Rng + ?Sized>(n: usize, rng: &mut R) -> [usize; 4] {
    let mut idx = [0usize; 4];
    let mut k = 0;
    while k < 4 {
        let i = rng.random_range(0..n);
        if !idx[..k].contains(&i) {
            idx[k] = i;
            k += 1;
        }
    }
    idx
}

fn residual2(h: &Homography, p: &Point2<f64>, q: &Point2<f64>) -> f64 {
    h.to_image(q)
        .map_or(f64::INFINITY, |r| (r - p).norm_squared())
}

fn score(h: &Homography, image: &[Point2<f64>], plane: &[Point2<f64>], t2: f64) -> (f64, usize) {
    let mut cost = 0.0;
    let mut inliers = 0;
    for (p, q) in image.iter().zip(plane) {
        let e2 = residual2(h, p, q);
        if e2 < t2 {
            inliers += 1;
            cost += e2;
        } else {
            cost += t2;
        }
    }
    (cost, inliers)
}

fn inlier_indices(
    h: &Homography,
    image: &[Point2<f64>],
    plane: &[Point2<f64>],
    t2: f64,
) -> Vec<usize> {
    (0..image.len())
        .filter(|&i| residual2(h, &image[i], &plane[i]) < t2)
        .collect()
}

/// Samples needed so that one is all-inlier with probability `confidence`.
fn adaptive_samples(inlier_ratio: f64, confidence: f64) -> usize {
    let p4 = inlier_ratio.powi(4);
    if p4 >= 1.0 {
        return 1;
    }
    if p4 <= 0.0 {
        return usize::MAX;
    }
    let k = (1.0 - confidence).ln() / (1.0 - p4).ln();
    if k.is_finite() {
        k.ceil().max(1.0) as usize
    } else {
        usize::MAX
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn finds_the_inliers_among_gross_outliers_and_is_reproducible() {
        let g = Matrix3::new(3.0, 0.4, 320.0, -0.1, 2.5, 240.0, 1e-3, 2e-3, 1.0);
        let h = Homography::from_image_from_plane(g).unwrap();
        let plane: Vec<_> = (0..30)
            .map(|i| Point2::new((i % 6) as f64 * 20.0 - 50.0, (i / 6) as f64 * 20.0 - 40.0))
            .collect();
        let mut image: Vec<_> = plane.iter().map(|q| h.to_image(q).unwrap()).collect();
        let outliers = [2usize, 7, 11, 19, 23, 28];
        for (k, &i) in outliers.iter().enumerate() {
            image[i].x += 25.0 + 10.0 * k as f64;
            image[i].y -= 30.0;
        }
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            msac(&image, &plane, &MsacConfig::default(), &mut rng).unwrap()
        };
        let a = run(7);
        let expected: Vec<_> = (0..30).filter(|i| !outliers.contains(i)).collect();
        assert_eq!(a.inliers, expected);
        assert!(a.estimate.rms_px < 1e-8);
        assert_eq!(a, run(7));
    }

    #[test]
    fn bad_configuration_is_an_error() {
        let p = [Point2::new(0.0, 0.0); 4];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let cfg = MsacConfig::default().threshold_px(-1.0);
        assert!(matches!(
            msac(&p, &p, &cfg, &mut rng),
            Err(GeometryError::InvalidParameter { .. })
        ));
    }
}
