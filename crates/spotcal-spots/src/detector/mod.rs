//! The detector: background, segmentation, deblending, per-spot measurement and the
//! filters, in that order ([`Detector::detect`]).

mod config;
mod laser;
mod measure;
mod segment;

use config::measuring_threads;
pub use config::{CentreChoice, DetectorConfig, LaserConfig, MAX_THREADS, Polarity, Threshold};
pub(crate) use measure::{Outline, half_level_outline};

use crate::background::Background;
use crate::components::{Component, deblend};
use crate::frame::{Frame, FrameView, Pixel};
use crate::run_index::{RunCursor, RunIndex};
use crate::spot::Spot;
use crate::{Result, SpotsError};
use measure::{Scratch, measure};
use segment::{otsu, segment};
use std::ops::Range;
use std::sync::mpsc;

/// A configured spot detector. Corresponds roughly to OpenCV's `SimpleBlobDetector`
/// (threshold, components, filters), with sub-pixel centres, contours and ellipses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    config: DetectorConfig,
}

/// Components a measuring thread takes at a time when several measure a frame.
const ROUND_PER_THREAD: usize = 4096;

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
        let mut spots = Vec::new();
        self.detect_view_into(view, &mut spots)?;
        Ok(trimmed(spots))
    }

    /// Detect spots in a frame of either bit depth into `spots`, which is cleared first
    /// and keeps its capacity: a loop over the frames of a video reuses one vector (on
    /// a crowded frame, the spots of one call are tens of megabytes, which the system
    /// would map and clear again on every call). The spots are those of
    /// [`Detector::detect`]; on an error `spots` is left empty.
    pub fn detect_into(&self, frame: &Frame, spots: &mut Vec<Spot>) -> Result<()> {
        match frame {
            Frame::Gray8 {
                width,
                height,
                data,
            } => self.detect_view_into(&FrameView::new(data, *width, *height)?, spots),
            Frame::Gray16 {
                width,
                height,
                data,
            } => self.detect_view_into(&FrameView::new(data, *width, *height)?, spots),
        }
    }

    /// [`Detector::detect_into`] for a borrowed frame.
    pub fn detect_view_into<T: Pixel>(
        &self,
        view: &FrameView<'_, T>,
        spots: &mut Vec<Spot>,
    ) -> Result<()> {
        spots.clear();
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
            return self.detect_bright(&inv, spots);
        }
        self.detect_bright(view, spots)
    }

    fn detect_bright<T: Pixel>(
        &self,
        view: &FrameView<'_, T>,
        spots: &mut Vec<Spot>,
    ) -> Result<()> {
        let cfg = &self.config;
        let tile = cfg.tile_side().min(view.width().max(view.height())).max(8);
        let bg = Background::estimate(view, tile, (tile / 8).max(1));
        if let Some(laser) = cfg.laser {
            spots.extend(laser::detect(view, &bg, cfg, &laser));
            return Ok(());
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
        let mut comps = raw;
        comps.retain(|c| (cfg.min_area..=cfg.max_area).contains(&c.area));
        if cfg.deblend {
            // Split in place: a crowded frame's components are tens of megabytes, and most
            // frames split none or a few.
            let splits: Vec<(usize, Vec<Component>)> = comps
                .iter()
                .enumerate()
                .filter_map(|(i, c)| {
                    // Start just above the component's own threshold.
                    let base = thresholds[bg.tile_index(c.x0, c.y0)];
                    deblend(c, &value, base, cfg.min_area, 5.0 * bg.noise).map(|parts| (i, parts))
                })
                .collect();
            if !splits.is_empty() {
                comps = with_parts(comps, splits);
            }
        }
        let index = RunIndex::new(&comps, view.height());
        let threads = measuring_threads(cfg.threads, comps.len());
        let measure_range = |cursor: &mut RunCursor<'_>,
                             scratch: &mut Scratch,
                             range: Range<usize>,
                             out: &mut Vec<Spot>| {
            for i in range {
                if let Some(spot) = measure(view, &bg, cursor, (&comps, i), cfg, scratch)
                    && self.keeps(&spot, &bg)
                {
                    out.push(spot);
                }
            }
        };
        // Sized beforehand for all it may receive: the spots of a crowded frame are tens
        // of megabytes, and a growing vector would copy them.
        spots.reserve(comps.len());
        let (mut cursor, mut scratch) = (index.cursor(), Scratch::default());
        if threads <= 1 {
            measure_range(&mut cursor, &mut scratch, 0..comps.len(), spots);
            return Ok(());
        }
        // Each component is measured from the frame and the read-only index alone, so
        // consecutive pieces measured on their own threads and joined in order give the
        // same spots, byte for byte, as one thread. The pieces are handed out in rounds,
        // so that this thread writes its share straight into `spots` and each helper's
        // share passes through two small buffers that are reused (a helper's whole share
        // of a crowded frame, tens of megabytes, would be mapped afresh on every call).
        let round = threads * ROUND_PER_THREAD;
        let piece = |start: usize, t: usize| {
            let a = (start + t * ROUND_PER_THREAD).min(comps.len());
            a..(a + ROUND_PER_THREAD).min(comps.len())
        };
        std::thread::scope(|s| {
            let helpers: Vec<_> = (1..threads)
                .map(|_| {
                    let (to_helper, work) = mpsc::channel::<(Range<usize>, Vec<Spot>)>();
                    let (done, from_helper) = mpsc::channel::<Vec<Spot>>();
                    let measure_range = &measure_range;
                    let cursor = index.cursor();
                    s.spawn(move || {
                        let (mut cursor, mut scratch) = (cursor, Scratch::default());
                        for (range, mut out) in work {
                            measure_range(&mut cursor, &mut scratch, range, &mut out);
                            if done.send(out).is_err() {
                                break;
                            }
                        }
                    });
                    (to_helper, from_helper)
                })
                .collect();
            // Each helper holds two rounds of work, so that it measures the next while
            // this thread appends its last part.
            let starts: Vec<usize> = (0..comps.len()).step_by(round).collect();
            for &start in starts.iter().take(2) {
                for (t, (to_helper, _)) in helpers.iter().enumerate() {
                    // A helper stops only when this thread drops its channel.
                    let buf = Vec::with_capacity(ROUND_PER_THREAD);
                    let _ = to_helper.send((piece(start, t + 1), buf));
                }
            }
            for (k, &start) in starts.iter().enumerate() {
                measure_range(&mut cursor, &mut scratch, piece(start, 0), spots);
                for (t, (to_helper, from_helper)) in helpers.iter().enumerate() {
                    // A helper that panicked closed its channel: the scope re-raises the
                    // panic when it joins the helpers.
                    let Ok(mut part) = from_helper.recv() else {
                        return;
                    };
                    spots.append(&mut part);
                    if let Some(&next) = starts.get(k + 2) {
                        let _ = to_helper.send((piece(next, t + 1), part));
                    }
                }
            }
        });
        Ok(())
    }

    /// The filters applied to a measured spot: border, contrast, the ring test of the
    /// automatic threshold, circularity.
    fn keeps(&self, spot: &Spot, bg: &Background) -> bool {
        let cfg = &self.config;
        if cfg.reject_border && spot.touches_border {
            return false;
        }
        if spot.amplitude < cfg.min_contrast {
            return false;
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
                return false;
            }
        }
        if cfg.min_axis_ratio > 0.0
            && spot
                .ellipse
                .as_ref()
                .is_none_or(|e| e.axis_ratio() < cfg.min_axis_ratio)
        {
            return false;
        }
        true
    }
}

/// `comps` with each component `i` of `splits` replaced by its parts, in order.
fn with_parts(comps: Vec<Component>, splits: Vec<(usize, Vec<Component>)>) -> Vec<Component> {
    let extra: usize = splits.iter().map(|(_, p)| p.len().saturating_sub(1)).sum();
    let mut out = Vec::with_capacity(comps.len() + extra);
    let mut splits = splits.into_iter().peekable();
    for (i, c) in comps.into_iter().enumerate() {
        match splits.next_if(|(j, _)| *j == i) {
            Some((_, parts)) => out.extend(parts),
            None => out.push(c),
        }
    }
    out
}

/// `spots` without the capacity reserved for the components the filters dropped, when
/// that is most of it (a noisy frame: many components, few spots).
fn trimmed(mut spots: Vec<Spot>) -> Vec<Spot> {
    if spots.len() < spots.capacity() / 2 {
        spots.shrink_to_fit();
    }
    spots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CentreMethod;
    use nalgebra::Point2;

    /// The spots are the same, byte for byte, for every thread count: a 300 x 300 frame
    /// of 2,500 spots of one to four pixels, some touching (deblended), measured by one,
    /// two, three and the automatic number of threads.
    #[test]
    fn spots_do_not_depend_on_the_thread_count() {
        let (w, h) = (300, 300);
        let mut img = vec![10u8; w * h];
        let mut s: u32 = 7;
        let mut next = || {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            s >> 16
        };
        for gy in 0..50 {
            for gx in 0..50 {
                let (x, y) = (gx * 6 + 1, gy * 6 + 1);
                let (sw, sh) = (1 + next() as usize % 2, 1 + next() as usize % 2);
                let level = 60 + (next() % 180) as u8;
                for yy in y..y + sh {
                    for xx in x..x + sw {
                        img[yy * w + xx] = level;
                    }
                }
                if next() % 8 == 0 {
                    // A dimmer neighbour touching the spot: one component, two peaks.
                    img[y * w + x + sw] = level / 2;
                    img[y * w + x + sw + 1] = level;
                }
            }
        }
        for v in img.iter_mut() {
            *v = v.saturating_add((next() % 3) as u8);
        }
        let frame = Frame::gray8(w, h, img).unwrap();
        let dump = |threads| {
            let cfg = DetectorConfig::default().min_area(1).threads(threads);
            format!("{:?}", Detector::new(cfg).unwrap().detect(&frame).unwrap())
        };
        let one = dump(1);
        assert!(
            one.matches("Spot {").count() > 2000,
            "the frame must be crowded"
        );
        for threads in [2, 3, 0] {
            assert!(dump(threads) == one, "{threads} threads differ from one");
        }
        // Into a vector that held other spots: cleared, then the same spots.
        let d = Detector::new(DetectorConfig::default().min_area(1).threads(2)).unwrap();
        let mut spots = d.detect(&Frame::gray8(4, 4, vec![9; 16]).unwrap()).unwrap();
        spots.extend(d.detect(&frame).unwrap().into_iter().take(5));
        d.detect_into(&frame, &mut spots).unwrap();
        assert!(
            format!("{spots:?}") == one,
            "detect_into differs from detect"
        );
    }

    #[test]
    fn measuring_threads_follow_the_component_count() {
        assert_eq!(config::measuring_threads(4, 100), 1);
        assert_eq!(config::measuring_threads(4, 1500), 2);
        assert_eq!(config::measuring_threads(4, 1_000_000), 4);
        assert_eq!(config::measuring_threads(1, 1_000_000), 1);
        assert!((1..=8).contains(&config::measuring_threads(0, 1_000_000)));
        assert!(Detector::new(DetectorConfig::default().threads(MAX_THREADS + 1)).is_err());
    }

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
