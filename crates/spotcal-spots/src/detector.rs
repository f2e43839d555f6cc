//! The detector: configuration, segmentation and per-spot measurement.

use nalgebra::Point2;

use crate::background::{Background, median};
use crate::components::{Component, Run, deblend, label};
use crate::contour::iso_contours;
use crate::disc_fit::{DiscStart, Samples, fit_disc};
use crate::ellipse::fit_ellipse;
use crate::frame::{Frame, FrameView, Pixel};
use crate::spot::{CentreMethod, Spot};
use crate::{Result, SpotsError};

/// How the detection threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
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
#[non_exhaustive]
pub enum Polarity {
    /// Bright spots on a dark ground (LEDs, lasers).
    Bright,
    /// Dark discs on a bright ground (printed circle grids).
    Dark,
}

/// Centre estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// Background tile side, px. Default 64.
    pub tile: usize,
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
            tile: 64,
            margin: 4,
            centre: CentreChoice::Auto,
            contours: true,
            laser: None,
            deblend: true,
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
        self.tile = t;
        self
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
    /// Switch to laser mode.
    pub fn laser(mut self, l: LaserConfig) -> Self {
        self.laser = Some(l);
        self
    }

    fn validate(&self) -> Result<()> {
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
        if self.tile < 8 {
            return bad("tile", format!("must be at least 8 px, got {}", self.tile));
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

/// A configured spot detector. Corresponds roughly to OpenCV's `SimpleBlobDetector`
/// (threshold, components, filters), with sub-pixel centres, contours and ellipses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    config: DetectorConfig,
}

/// Smallest frame side the detector accepts.
const MIN_SIDE: usize = 3;

impl Detector {
    /// Validate the configuration.
    pub fn new(config: DetectorConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Detect spots in a frame of either bit depth.
    pub fn detect(&self, frame: &Frame) -> Result<Vec<Spot>> {
        match frame {
            Frame::Gray8 {
                width,
                height,
                data,
            } => self.detect_view(&FrameView::new(data, *width, *height)?),
            Frame::Gray16 {
                width,
                height,
                data,
            } => self.detect_view(&FrameView::new(data, *width, *height)?),
        }
    }

    /// Detect spots in a borrowed frame.
    pub fn detect_view<T: Pixel>(&self, view: &FrameView<'_, T>) -> Result<Vec<Spot>> {
        let (w, h) = (view.width(), view.height());
        if w < MIN_SIDE || h < MIN_SIDE {
            return Err(SpotsError::TooSmall {
                width: w,
                height: h,
                min: MIN_SIDE,
            });
        }
        if self.config.polarity == Polarity::Dark {
            let inverted: Vec<T> = view.data().iter().map(|v| v.invert()).collect();
            let inv = FrameView::new(&inverted, w, h)?;
            return self.detect_bright(&inv);
        }
        self.detect_bright(view)
    }

    fn detect_bright<T: Pixel>(&self, view: &FrameView<'_, T>) -> Result<Vec<Spot>> {
        let cfg = &self.config;
        let tile = cfg.tile.min(view.width().max(view.height())).max(8);
        let bg = Background::estimate(view, tile, (tile / 8).max(1));
        if let Some(laser) = cfg.laser {
            return Ok(crate::detector::laser::detect(view, &bg, cfg, &laser)
                .into_iter()
                .collect());
        }
        let thresholds: Vec<f64> = match cfg.threshold {
            Threshold::Auto { k_sigma } => bg
                .levels
                .iter()
                .zip(&bg.spread)
                .map(|(l, s)| l + k_sigma * s.max(bg.noise))
                .collect(),
            Threshold::Otsu => vec![otsu(view, (tile / 8).max(1)); bg.levels.len()],
            Threshold::Value(v) => vec![v; bg.levels.len()],
        };
        let raw = segment(view, &bg, &thresholds);
        let value = |x: usize, y: usize| view.get(x, y);
        let mut comps = Vec::with_capacity(raw.len());
        for c in &raw {
            if c.area < cfg.min_area || c.area > cfg.max_area {
                continue;
            }
            if cfg.deblend {
                // Start just above the component's own threshold.
                let base = thresholds[bg.tile_index(c.x0, c.y0)];
                comps.extend(deblend(c, &value, base, cfg.min_area, 5.0 * bg.noise));
            } else {
                comps.push(c.clone());
            }
        }
        let mut spots = Vec::new();
        for i in 0..comps.len() {
            let Some(spot) = measure(view, &bg, &comps, i, cfg) else {
                continue;
            };
            if cfg.reject_border && spot.touches_border {
                continue;
            }
            if spot.amplitude < cfg.min_contrast {
                continue;
            }
            // With the automatic threshold a spot must also stand out from its own
            // surroundings (the ring around it), not only from its tile: this removes
            // bright patches of background texture that cross the tile threshold.
            if let Threshold::Auto { k_sigma } = cfg.threshold {
                let sigma = bg.spread[bg.tile_index(spot.bbox[0], spot.bbox[1])].max(bg.noise);
                // The peak is the largest of `area` noisy pixels: noise alone lifts it
                // by about sigma sqrt(2 ln area) above the local mean.
                let lift = (2.0 * (spot.area.max(1) as f64).ln()).sqrt();
                if spot.peak - spot.background < (k_sigma + lift) * sigma {
                    continue;
                }
            }
            if cfg.min_axis_ratio > 0.0
                && spot
                    .ellipse
                    .as_ref()
                    .is_none_or(|e| e.axis_ratio() < cfg.min_axis_ratio)
            {
                continue;
            }
            spots.push(spot);
        }
        Ok(spots)
    }
}

/// Threshold the frame against per-tile thresholds and label it.
fn segment<T: Pixel>(view: &FrameView<'_, T>, bg: &Background, thr: &[f64]) -> Vec<Component> {
    let (w, tile) = (view.width(), bg.tile);
    // Thresholds in the pixels' own integer domain: `v > t` iff `v > floor(t)`. A
    // negative threshold makes every pixel foreground (`None`).
    let thr_px: Vec<Option<T>> = thr.iter().map(|&t| T::floor_of(t)).collect();
    // The lowest threshold of each row of tiles (None if any is negative).
    let row_min: Vec<Option<T>> = (0..bg.rows)
        .map(|ty| {
            let row = &thr_px[ty * bg.cols..(ty + 1) * bg.cols];
            row.iter().try_fold(None, |m: Option<T>, t| {
                t.map(|t| Some(m.map_or(t, |m| m.min(t))))
            })?
        })
        .collect();
    label(view.height(), |y, out| {
        let row = view.row(y);
        let ty = (y / tile).min(bg.rows - 1);
        // Fast path: most rows hold no spot at all; one vectorised max tells.
        if let Some(t) = row_min[ty]
            && seg_max(row).is_none_or(|m| m <= t)
        {
            return;
        }
        let mut start: Option<usize> = None;
        for tx in 0..bg.cols {
            let (x0, x1) = (tx * tile, ((tx + 1) * tile).min(w));
            let seg = &row[x0..x1];
            let t = thr_px[ty * bg.cols + tx];
            // Within a row that holds a spot, skip the tiles that do not.
            if let Some(t) = t
                && start.is_none()
                && seg_max(seg).is_none_or(|m| m <= t)
            {
                continue;
            }
            for (x, &v) in seg.iter().enumerate() {
                let fg = t.is_none_or(|t| v > t);
                match (fg, start) {
                    (true, None) => start = Some(x0 + x),
                    (false, Some(s)) => {
                        out.push(Run {
                            y,
                            x0: s,
                            x1: x0 + x,
                        });
                        start = None;
                    }
                    _ => {}
                }
            }
        }
        if let Some(s) = start {
            out.push(Run { y, x0: s, x1: w });
        }
    })
}

/// The spot's outline: the longest closed iso-contour of the background-subtracted
/// window at `level` (else the longest open one), with the ellipse fitted to it.
pub(crate) fn half_level_outline(
    values: &[f64],
    width: usize,
    height: usize,
    level: f64,
    origin: Point2<f64>,
) -> (Vec<Point2<f64>>, Option<crate::ellipse::Ellipse>) {
    let best = iso_contours(values, width, height, level, origin)
        .into_iter()
        .max_by_key(|k| (k.closed, k.points.len()))
        .map(|k| k.points)
        .unwrap_or_default();
    let ellipse = fit_ellipse(&best).ok();
    (best, ellipse)
}

/// Largest value of a slice, in 16 independent lanes so that it vectorises.
#[inline]
fn seg_max<T: Pixel>(seg: &[T]) -> Option<T> {
    let first = *seg.first()?;
    let mut lanes = [first; 16];
    let mut chunks = seg.chunks_exact(16);
    for c in &mut chunks {
        for k in 0..16 {
            lanes[k] = lanes[k].max(c[k]);
        }
    }
    // Fold the lanes pairwise (a fixed tree the compiler keeps in registers), then the tail.
    for half in [8, 4, 2, 1] {
        for k in 0..half {
            lanes[k] = lanes[k].max(lanes[k + half]);
        }
    }
    let mut m = lanes[0];
    for &v in chunks.remainder() {
        m = m.max(v);
    }
    Some(m)
}

/// Otsu's threshold over the sub-sampled pixels (256 bins between their min and max).
fn otsu<T: Pixel>(view: &FrameView<'_, T>, step: usize) -> f64 {
    let mut vals = Vec::new();
    for y in (0..view.height()).step_by(step) {
        for x in (0..view.width()).step_by(step) {
            vals.push(view.get(x, y));
        }
    }
    let (lo, hi) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(hi > lo) {
        return hi;
    }
    let bins = 256usize;
    let width = (hi - lo) / bins as f64;
    let mut hist = vec![0f64; bins];
    for v in &vals {
        let b = (((v - lo) / width) as usize).min(bins - 1);
        hist[b] += 1.0;
    }
    let total: f64 = hist.iter().sum();
    let sum_all: f64 = hist.iter().enumerate().map(|(i, c)| i as f64 * c).sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0, 0.0, -1.0, 0usize);
    for (t, c) in hist.iter().enumerate() {
        w0 += c;
        sum0 += t as f64 * c;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    lo + (best_t + 1) as f64 * width
}

/// Measure component `idx`: centroid, optional disc fit, contour, ellipse.
fn measure<T: Pixel>(
    view: &FrameView<'_, T>,
    bg: &Background,
    comps: &[Component],
    idx: usize,
    cfg: &DetectorConfig,
) -> Option<Spot> {
    let c = &comps[idx];
    let (w, h) = (view.width(), view.height());
    let m = cfg.margin;
    let (x0, y0) = (c.x0.saturating_sub(m), c.y0.saturating_sub(m));
    let (x1, y1) = ((c.x1 + m).min(w - 1), (c.y1 + m).min(h - 1));
    let (ww, wh) = (x1 - x0 + 1, y1 - y0 + 1);
    // Pixels of other components inside the window are excluded from the measurement.
    let mut excluded = vec![false; ww * wh];
    for (j, o) in comps.iter().enumerate() {
        if j == idx || o.x1 < x0 || o.x0 > x1 || o.y1 < y0 || o.y0 > y1 {
            continue;
        }
        for r in &o.runs {
            if r.y < y0 || r.y > y1 {
                continue;
            }
            for x in r.x0.max(x0)..r.x1.min(x1 + 1) {
                excluded[(r.y - y0) * ww + (x - x0)] = true;
            }
        }
    }
    let mut values = Vec::with_capacity(ww * wh);
    for y in y0..=y1 {
        let row = view.row(y);
        values.extend(row[x0..=x1].iter().map(|&v| Into::<f64>::into(v)));
    }
    // Local background: median of the window's outer ring.
    let mut ring = Vec::with_capacity(2 * (ww + wh));
    for yy in 0..wh {
        for xx in 0..ww {
            let on_ring = yy == 0 || xx == 0 || yy + 1 == wh || xx + 1 == ww;
            if on_ring && !excluded[yy * ww + xx] && !c.contains(x0 + xx, y0 + yy) {
                ring.push(values[yy * ww + xx]);
            }
        }
    }
    let local_bg = if ring.len() >= 4 {
        median(&mut ring)
    } else {
        bg.at((c.x0 + c.x1) as f64 / 2.0, (c.y0 + c.y1) as f64 / 2.0)
    };
    let mut peak = f64::NEG_INFINITY;
    let mut saturated = false;
    for r in &c.runs {
        for x in r.x0..r.x1 {
            let v = view.get(x, r.y);
            peak = peak.max(v);
            saturated |= v >= T::MAX;
        }
    }
    // The grown region: the component dilated by GROW px (Chebyshev), so that the
    // blurred tail below the threshold counts too.
    const GROW: usize = 2;
    let mut grown = vec![false; ww * wh];
    for r in &c.runs {
        let (gy0, gy1) = (r.y.saturating_sub(GROW).max(y0), (r.y + GROW).min(y1));
        let (gx0, gx1) = (r.x0.saturating_sub(GROW).max(x0), (r.x1 - 1 + GROW).min(x1));
        for gy in gy0..=gy1 {
            for gx in gx0..=gx1 {
                grown[(gy - y0) * ww + (gx - x0)] = true;
            }
        }
    }
    // Centroid and flux over the grown region, background-subtracted, unclipped (so
    // that noise averages out instead of biasing the centre towards the window).
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for i in 0..ww * wh {
        if excluded[i] || !grown[i] {
            continue;
        }
        let d = values[i] - local_bg;
        sw += d;
        sx += d * (x0 + i % ww) as f64;
        sy += d * (y0 + i / ww) as f64;
    }
    let inside = |p: &Point2<f64>| {
        p.x >= c.x0 as f64 && p.x <= c.x1 as f64 && p.y >= c.y0 as f64 && p.y <= c.y1 as f64
    };
    let mut centroid = Point2::new(sx / sw, sy / sw);
    if !(sw > 0.0) || !inside(&centroid) {
        // A faint spot on texture: fall back to clipped weights on its own pixels.
        (sw, sx, sy) = (0.0, 0.0, 0.0);
        for r in &c.runs {
            for x in r.x0..r.x1 {
                let d = (view.get(x, r.y) - local_bg).max(0.0);
                sw += d;
                sx += d * x as f64;
                sy += d * r.y as f64;
            }
        }
        if !(sw > 0.0) {
            return None;
        }
        centroid = Point2::new(sx / sw, sy / sw);
    }
    // First-order centroid noise: sigma^2 sum (x - cx)^2 / flux^2; and the intensity
    // second moments, whose axis ratio tells a round spot from a tilted (elliptical) one.
    let (mut vx, mut vy) = (0.0, 0.0);
    let (mut mxx, mut mxy, mut myy) = (0.0, 0.0, 0.0);
    for i in 0..ww * wh {
        if grown[i] && !excluded[i] {
            let (dx, dy) = (
                (x0 + i % ww) as f64 - centroid.x,
                (y0 + i / ww) as f64 - centroid.y,
            );
            vx += dx * dx;
            vy += dy * dy;
            let d = values[i] - local_bg;
            mxx += d * dx * dx;
            mxy += d * dx * dy;
            myy += d * dy * dy;
        }
    }
    let (tr, det) = (mxx + myy, mxx * myy - mxy * mxy);
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (l1, l2) = (0.5 * tr + disc, 0.5 * tr - disc);
    // Axis ratio below 0.98: fit the elliptical model (an LED seen at >= ~11 degrees).
    let elliptical = !(l1 > 0.0 && l2 > 0.0 && (l2 / l1).sqrt() >= 0.98);
    let centroid_std = [bg.noise * vx.sqrt() / sw, bg.noise * vy.sqrt() / sw];
    let touches_border = c.x0 == 0 || c.y0 == 0 || c.x1 == w - 1 || c.y1 == h - 1;
    let a0 = peak - local_bg;
    let r0 = (sw / (std::f64::consts::PI * a0.max(1e-9))).sqrt().max(0.5);
    let try_fit = match cfg.centre {
        CentreChoice::Centroid => false,
        CentreChoice::DiscFit => true,
        // Saturated spots have no measurable amplitude (and real ones bloom): centroid.
        CentreChoice::Auto => a0 >= 20.0 * bg.noise && r0 >= 1.5 && !touches_border && !saturated,
    };
    let plausible = |f: &crate::disc_fit::DiscFit| {
        f.radius > 0.3 * r0
            && f.radius < 3.0 * r0 + 2.0
            && f.edge_width < 2.0 * f.radius.max(1.0)
            && f.amplitude < 20.0 * a0.max(bg.noise)
    };
    let fit = if try_fit {
        // The edge band: +-2 px holds the blurred edge (2.4 sigma for the usual
        // 0.8-1 px edge width) and the plateau and background pixels that fix A and b.
        let band = 2.0;
        let mut s = Samples {
            x: Vec::new(),
            y: Vec::new(),
            v: Vec::new(),
        };
        for yy in 0..wh {
            for xx in 0..ww {
                let i = yy * ww + xx;
                let (px, py) = ((x0 + xx) as f64, (y0 + yy) as f64);
                let rho = ((px - centroid.x).powi(2) + (py - centroid.y).powi(2)).sqrt();
                if excluded[i] || values[i] >= T::MAX || (rho - r0).abs() > band {
                    continue;
                }
                s.x.push(px);
                s.y.push(py);
                s.v.push(values[i]);
            }
        }
        fit_disc(
            &s,
            DiscStart {
                centre: centroid,
                radius: r0,
                amplitude: a0,
                background: local_bg,
                edge_width: 1.0,
            },
            bg.noise,
            elliptical,
        )
        .filter(plausible)
    } else {
        None
    };
    let (centre, centre_std, method, amplitude, fitted_radius, edge_width) = match &fit {
        Some(f) => (
            f.centre,
            Some([f.centre_cov[(0, 0)].sqrt(), f.centre_cov[(1, 1)].sqrt()]),
            CentreMethod::DiscFit,
            f.amplitude,
            Some(f.radius),
            Some(f.edge_width),
        ),
        None => (
            centroid,
            Some(centroid_std),
            CentreMethod::Centroid,
            a0,
            None,
            None,
        ),
    };
    let background = fit.as_ref().map_or(local_bg, |f| f.background);
    let (contour, ellipse) = if cfg.contours {
        let level = 0.5 * amplitude;
        let sub: Vec<f64> = values
            .iter()
            .zip(&excluded)
            .map(|(v, &e)| if e { 0.0 } else { v - background })
            .collect();
        half_level_outline(&sub, ww, wh, level, Point2::new(x0 as f64, y0 as f64))
    } else {
        (Vec::new(), None)
    };
    let radius = fitted_radius
        .or_else(|| {
            ellipse
                .as_ref()
                .map(|e| (e.semi_major * e.semi_minor).sqrt())
        })
        .unwrap_or_else(|| (c.area as f64 / std::f64::consts::PI).sqrt());
    Some(Spot {
        centre,
        centre_std,
        method,
        centroid,
        area: c.area,
        bbox: [c.x0, c.y0, c.x1, c.y1],
        peak,
        background,
        amplitude,
        flux: sw,
        radius,
        edge_width,
        saturated,
        touches_border,
        contour,
        ellipse,
    })
}

mod laser;

#[cfg(test)]
mod tests {
    use super::*;

    /// Supersampled discs (8x8 per pixel) with a little deterministic noise.
    fn frame(w: usize, h: usize, discs: &[(f64, f64, f64)], level: f64) -> Vec<u8> {
        let mut img = vec![0u8; w * h];
        let mut s: u32 = 99;
        for y in 0..h {
            for x in 0..w {
                let mut cover = 0.0;
                for &(cx, cy, r) in discs {
                    for j in 0..8 {
                        for i in 0..8 {
                            let px = x as f64 - 0.5 + (i as f64 + 0.5) / 8.0;
                            let py = y as f64 - 0.5 + (j as f64 + 0.5) / 8.0;
                            if (px - cx).powi(2) + (py - cy).powi(2) < r * r {
                                cover += 1.0 / 64.0;
                            }
                        }
                    }
                }
                s = s.wrapping_mul(1664525).wrapping_add(1013904223);
                let n = ((s >> 16) % 3) as f64 - 1.0;
                img[y * w + x] = (12.0 + n + level * cover).round().clamp(0.0, 255.0) as u8;
            }
        }
        img
    }

    #[test]
    fn finds_each_disc_once_near_its_centre() {
        let discs = [(20.3, 30.7, 4.0), (60.5, 22.25, 6.0), (90.1, 70.9, 3.0)];
        let img = frame(128, 96, &discs, 200.0);
        let view = FrameView::new(&img, 128, 96).unwrap();
        let spots = Detector::new(DetectorConfig::default())
            .unwrap()
            .detect_view(&view)
            .unwrap();
        assert_eq!(spots.len(), 3);
        for (cx, cy, r) in discs {
            let s = spots
                .iter()
                .find(|s| (s.centre.x - cx).abs() < 0.5 && (s.centre.y - cy).abs() < 0.5)
                .expect("each disc found");
            assert!(
                (s.centre - Point2::new(cx, cy)).norm() < 0.05,
                "{:?} vs {cx},{cy}",
                s.centre
            );
            assert!((s.radius - r).abs() < 0.5, "radius {} vs {r}", s.radius);
            assert!(!s.saturated && !s.touches_border);
        }
    }

    #[test]
    fn dark_polarity_finds_dark_discs() {
        let img: Vec<u8> = frame(64, 64, &[(30.2, 31.6, 5.0)], 200.0)
            .iter()
            .map(|v| 255 - v)
            .collect();
        let view = FrameView::new(&img, 64, 64).unwrap();
        let bright = Detector::new(DetectorConfig::default())
            .unwrap()
            .detect_view(&view)
            .unwrap();
        assert!(bright.is_empty());
        let dark = Detector::new(DetectorConfig::default().polarity(Polarity::Dark))
            .unwrap()
            .detect_view(&view)
            .unwrap();
        assert_eq!(dark.len(), 1);
        assert!((dark[0].centre - Point2::new(30.2, 31.6)).norm() < 0.05);
    }

    #[test]
    fn degenerate_frames_give_errors_or_nothing() {
        let d = Detector::new(DetectorConfig::default()).unwrap();
        let one = [7u8];
        assert!(matches!(
            d.detect_view(&FrameView::new(&one, 1, 1).unwrap()),
            Err(SpotsError::TooSmall { .. })
        ));
        let empty: [u8; 0] = [];
        assert!(
            d.detect_view(&FrameView::new(&empty, 0, 0).unwrap())
                .is_err()
        );
        let uniform = vec![100u16; 50 * 40];
        assert!(
            d.detect_view(&FrameView::new(&uniform, 50, 40).unwrap())
                .unwrap()
                .is_empty()
        );
        let white = vec![255u8; 50 * 40];
        assert!(
            d.detect_view(&FrameView::new(&white, 50, 40).unwrap())
                .unwrap()
                .is_empty()
        );
        assert!(FrameView::new(&white, 50, 41).is_err());
        assert!(Detector::new(DetectorConfig::default().min_area(10).max_area(5)).is_err());
        assert!(
            Detector::new(DetectorConfig::default().threshold(Threshold::Value(f64::NAN))).is_err()
        );
    }

    #[test]
    fn sixteen_bit_copy_gives_the_same_centres() {
        let img = frame(96, 96, &[(40.4, 50.6, 5.0), (70.0, 20.0, 3.5)], 200.0);
        let img16: Vec<u16> = img.iter().map(|&v| v as u16 * 257).collect();
        let d = Detector::new(DetectorConfig::default()).unwrap();
        let a = d
            .detect_view(&FrameView::new(&img, 96, 96).unwrap())
            .unwrap();
        let b = d
            .detect_view(&FrameView::new(&img16, 96, 96).unwrap())
            .unwrap();
        assert_eq!(a.len(), b.len());
        for (s, t) in a.iter().zip(&b) {
            assert!(
                (s.centre - t.centre).norm() < 1e-9,
                "{:?} vs {:?}",
                s.centre,
                t.centre
            );
            assert_eq!(s.area, t.area);
        }
    }

    #[test]
    fn laser_mode_returns_the_dominant_spot() {
        let img = frame(120, 90, &[(70.3, 40.8, 12.0), (20.0, 20.0, 2.0)], 150.0);
        let d = Detector::new(DetectorConfig::default().laser(LaserConfig::default())).unwrap();
        let s = d
            .detect_view(&FrameView::new(&img, 120, 90).unwrap())
            .unwrap();
        assert_eq!(s.len(), 1);
        assert!(
            (s[0].centre - Point2::new(70.3, 40.8)).norm() < 0.1,
            "{:?}",
            s[0].centre
        );
        assert_eq!(s[0].method, CentreMethod::Laser);
    }
}
