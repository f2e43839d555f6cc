//! The detector's options: threshold rule, polarity, filters, centre estimator, laser
//! mode, with their defaults and range checks.

use crate::{Result, SpotsError};

/// Most measuring threads a configuration may ask for.
pub const MAX_THREADS: usize = 256;
/// Threads used when [`DetectorConfig::threads`] is 0 are at most this many.
const AUTO_THREADS_CAP: usize = 8;
/// Components a measuring thread is given at least.
const MIN_COMPONENTS_PER_THREAD: usize = 512;

/// The threads that measure `components` components when `requested` are asked for
/// (0 = one per available core): at least one, and no more than give each thread
/// [`MIN_COMPONENTS_PER_THREAD`].
pub(super) fn measuring_threads(requested: usize, components: usize) -> usize {
    let most = components / MIN_COMPONENTS_PER_THREAD;
    if most <= 1 || requested == 1 {
        // The usual frame: no need to ask the system for its cores (which reads cgroup
        // files on Linux).
        return 1;
    }
    let wanted = match requested {
        0 => std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(AUTO_THREADS_CAP),
        n => n,
    };
    wanted.min(most).max(1)
}

/// How the detection threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Threshold {
    /// `k_sigma` noise standard deviations above the local (tile) background.
    Auto {
        /// Multiple of the noise. Default 5.
        k_sigma: f64,
    },
    /// Otsu's threshold on the sub-sampled histogram (one global value).
    Otsu,
    /// A fixed value in DN (after polarity inversion for dark spots).
    Value(f64),
}

/// Which spots are sought.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Polarity {
    /// Bright spots on a dark ground (LEDs, lasers).
    Bright,
    /// Dark discs on a bright ground (printed circle grids).
    Dark,
}

/// Centre estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum CentreChoice {
    /// Disc fit for spots with amplitude >= 20 noise sigmas and radius >= 1.5 px that
    /// neither touch the border nor saturate; centroid otherwise.
    Auto,
    /// Always the centroid.
    Centroid,
    /// Always try the disc fit (centroid if it fails).
    DiscFit,
}

/// Laser mode: speckle-tolerant, one dominant spot.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct LaserConfig {
    /// Gaussian smoothing before the centre estimate, px. Default 2.
    pub smoothing_sigma: f64,
    /// The spot is the connected region of the smoothed image above
    /// `background + fraction * (peak - background)` around the peak. Default 0.1.
    pub fraction: f64,
}

impl Default for LaserConfig {
    fn default() -> Self {
        Self {
            smoothing_sigma: 2.0,
            fraction: 0.1,
        }
    }
}

impl LaserConfig {
    /// Set the smoothing sigma, px.
    pub fn smoothing_sigma(mut self, s: f64) -> Self {
        self.smoothing_sigma = s;
        self
    }
    /// Set the fraction of the peak that bounds the spot.
    pub fn fraction(mut self, f: f64) -> Self {
        self.fraction = f;
        self
    }
}

/// Detector options. Build by value: `DetectorConfig::default().min_area(5)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct DetectorConfig {
    /// Threshold rule. Default `Auto { k_sigma: 5.0 }`.
    pub threshold: Threshold,
    /// Default `Bright`.
    pub polarity: Polarity,
    /// Smallest accepted area above threshold, px. Default 3.
    pub min_area: usize,
    /// Largest accepted area, px. Default unlimited.
    pub max_area: usize,
    /// Smallest accepted ellipse axis ratio b/a (circularity), 0 = off. Default 0.
    pub min_axis_ratio: f64,
    /// Smallest accepted amplitude above the background, DN, 0 = off. Default 0.
    pub min_contrast: f64,
    /// Drop spots that touch the border (they are flagged either way). Default false.
    pub reject_border: bool,
    /// Background tile side, px. Default `None`: 64 px for bright spots, 32 px for dark
    /// discs ([`Polarity::Dark`]: printed grids photographed close up, whose lighting
    /// changes within a few disc pitches; see `docs/decisions.md`, D32).
    pub tile: Option<usize>,
    /// Pixels added around each spot's bounding box for its measurement. Default 4.
    pub margin: usize,
    /// Centre estimator. Default `Auto`.
    pub centre: CentreChoice,
    /// Compute contours and ellipses. Default true.
    pub contours: bool,
    /// Laser mode (one dominant spot). Default off.
    pub laser: Option<LaserConfig>,
    /// Split components holding several peaks (max-tree deblending; parts need
    /// `min_area` pixels, 5 noise sigmas of rise and 1 % of the flux). Default true.
    pub deblend: bool,
    /// Threads measuring the spots, 0 = one per available core
    /// ([`std::thread::available_parallelism`], at most 8). Frames with fewer than 512
    /// components per thread use fewer threads (one for a usual LED frame): starting a
    /// thread costs more than measuring a few hundred spots. The spots are the same, byte
    /// for byte, for every thread count. Default 0.
    pub threads: usize,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            threshold: Threshold::Auto { k_sigma: 5.0 },
            polarity: Polarity::Bright,
            min_area: 3,
            max_area: usize::MAX,
            min_axis_ratio: 0.0,
            min_contrast: 0.0,
            reject_border: false,
            tile: None,
            margin: 4,
            centre: CentreChoice::Auto,
            contours: true,
            laser: None,
            deblend: true,
            threads: 0,
        }
    }
}

impl DetectorConfig {
    /// Set the threshold rule.
    pub fn threshold(mut self, t: Threshold) -> Self {
        self.threshold = t;
        self
    }
    /// Set the polarity.
    pub fn polarity(mut self, p: Polarity) -> Self {
        self.polarity = p;
        self
    }
    /// Set the minimum area, px.
    pub fn min_area(mut self, a: usize) -> Self {
        self.min_area = a;
        self
    }
    /// Set the maximum area, px.
    pub fn max_area(mut self, a: usize) -> Self {
        self.max_area = a;
        self
    }
    /// Set the minimum ellipse axis ratio.
    pub fn min_axis_ratio(mut self, r: f64) -> Self {
        self.min_axis_ratio = r;
        self
    }
    /// Set the minimum contrast, DN.
    pub fn min_contrast(mut self, c: f64) -> Self {
        self.min_contrast = c;
        self
    }
    /// Drop spots touching the border.
    pub fn reject_border(mut self, r: bool) -> Self {
        self.reject_border = r;
        self
    }
    /// Set the background tile side, px.
    pub fn tile(mut self, t: usize) -> Self {
        self.tile = Some(t);
        self
    }
    /// The background tile side in effect, px: [`DetectorConfig::tile`] if set, else by
    /// polarity (64 bright, 32 dark).
    pub fn tile_side(&self) -> usize {
        self.tile.unwrap_or(match self.polarity {
            Polarity::Bright => 64,
            Polarity::Dark => 32,
        })
    }
    /// Set the measurement margin, px.
    pub fn margin(mut self, m: usize) -> Self {
        self.margin = m;
        self
    }
    /// Set the centre estimator.
    pub fn centre(mut self, c: CentreChoice) -> Self {
        self.centre = c;
        self
    }
    /// Compute contours and ellipses or not.
    pub fn contours(mut self, on: bool) -> Self {
        self.contours = on;
        self
    }
    /// Switch deblending on or off.
    pub fn deblend(mut self, on: bool) -> Self {
        self.deblend = on;
        self
    }
    /// Set the number of measuring threads (0 = one per available core).
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = n;
        self
    }
    /// Switch to laser mode.
    pub fn laser(mut self, l: LaserConfig) -> Self {
        self.laser = Some(l);
        self
    }

    pub(super) fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(SpotsError::InvalidParameter { name, reason });
        match self.threshold {
            Threshold::Auto { k_sigma } if !(k_sigma.is_finite() && k_sigma > 0.0) => {
                return bad(
                    "threshold",
                    format!("k_sigma must be positive, got {k_sigma}"),
                );
            }
            Threshold::Value(v) if !v.is_finite() => {
                return bad("threshold", format!("must be finite, got {v}"));
            }
            _ => {}
        }
        if self.min_area > self.max_area {
            return bad(
                "min_area",
                format!("{} exceeds max_area {}", self.min_area, self.max_area),
            );
        }
        if !(0.0..=1.0).contains(&self.min_axis_ratio) {
            return bad(
                "min_axis_ratio",
                format!("must be in [0, 1], got {}", self.min_axis_ratio),
            );
        }
        if !(self.min_contrast.is_finite() && self.min_contrast >= 0.0) {
            return bad(
                "min_contrast",
                format!("must be >= 0, got {}", self.min_contrast),
            );
        }
        if let Some(t) = self.tile
            && t < 8
        {
            return bad("tile", format!("must be at least 8 px, got {t}"));
        }
        if self.threads > MAX_THREADS {
            return bad(
                "threads",
                format!("must be at most {MAX_THREADS}, got {}", self.threads),
            );
        }
        if let Some(l) = self.laser {
            if !(l.smoothing_sigma.is_finite() && (0.0..=50.0).contains(&l.smoothing_sigma)) {
                return bad(
                    "smoothing_sigma",
                    format!("must be in [0, 50], got {}", l.smoothing_sigma),
                );
            }
            if !(l.fraction > 0.0 && l.fraction < 1.0) {
                return bad("fraction", format!("must be in (0, 1), got {}", l.fraction));
            }
        }
        Ok(())
    }
}
