//! The detector: background, segmentation, deblending, per-spot measurement and the
//! filters, in that order ([`Detector::detect`]).

mod config;
mod laser;
mod measure;
mod segment;

pub use config::{CentreChoice, DetectorConfig, LaserConfig, Polarity, Threshold};
pub(crate) use measure::{Outline, half_level_outline};

use crate::background::Background;
use crate::components::deblend;
use crate::frame::{Frame, FrameView, Pixel};
use crate::run_index::RunIndex;
use crate::spot::Spot;
use crate::{Result, SpotsError};
use measure::{Scratch, measure};
use segment::{otsu, segment};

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
    ///
    /// # Example
    ///
    /// ```
    /// use spotcal_spots::{Detector, DetectorConfig, Frame};
    ///
    /// // A 16 x 16 frame with a 3 x 3 bright square centred on pixel (7, 9).
    /// let mut data = vec![5u8; 256];
    /// for y in 8..=10 {
    ///     for x in 6..=8 {
    ///         data[y * 16 + x] = 180;
    ///     }
    /// }
    /// let frame = Frame::gray8(16, 16, data)?;
    /// let spots = Detector::new(DetectorConfig::default())?.detect(&frame)?;
    /// assert_eq!(spots.len(), 1);
    /// assert!((spots[0].centre.x - 7.0).abs() < 1e-6 && (spots[0].centre.y - 9.0).abs() < 1e-6);
    /// # Ok::<(), spotcal_spots::SpotsError>(())
    /// ```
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
        let tile = cfg.tile_side().min(view.width().max(view.height())).max(8);
        let bg = Background::estimate(view, tile, (tile / 8).max(1));
        if let Some(laser) = cfg.laser {
            return Ok(laser::detect(view, &bg, cfg, &laser).into_iter().collect());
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
        for c in raw {
            if c.area < cfg.min_area || c.area > cfg.max_area {
                continue;
            }
            // Start just above the component's own threshold.
            let base = thresholds[bg.tile_index(c.x0, c.y0)];
            match cfg
                .deblend
                .then(|| deblend(&c, &value, base, cfg.min_area, 5.0 * bg.noise))
                .flatten()
            {
                Some(parts) => comps.extend(parts),
                None => comps.push(c),
            }
        }
        let mut index = RunIndex::new(&comps, view.height());
        let mut scratch = Scratch::default();
        let mut spots = Vec::new();
        for i in 0..comps.len() {
            let Some(spot) = measure(view, &bg, &mut index, (&comps, i), cfg, &mut scratch) else {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CentreMethod;
    use nalgebra::Point2;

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
