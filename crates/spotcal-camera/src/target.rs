//! Calibration targets: the centres of their circles on the target's plane (z = 0, mm)
//! and the circles' radius.

use nalgebra::Point2;
use spotcal_planar::{Led, LedLayout};

use crate::{CameraError, Result};

/// A planar target of equal circles (printed dots, LEDs).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Target {
    /// Circle centres on the target plane, mm.
    pub points: Vec<Point2<f64>>,
    /// Circle radius, mm (0 for points: no perspective bias is modelled).
    pub radius: f64,
    /// Dark circles on a bright ground (printed grids) rather than bright ones.
    pub dark: bool,
}

/// Most circles a target may have: each is identified and fitted in every view.
pub const MAX_TARGET_POINTS: usize = 100_000;

impl Target {
    /// A symmetric `rows x cols` grid of circles `pitch` apart (row-major from the
    /// origin, x along the columns), dark by default (a printed grid).
    pub fn circle_grid(rows: usize, cols: usize, pitch: f64, radius: f64) -> Result<Self> {
        Self::grid(rows, cols, pitch, radius, false)
    }

    /// OpenCV's asymmetric grid: `rows` rows of `cols` circles, odd rows shifted by half
    /// a column; the spacing between rows is `pitch / 2` and along a row `pitch`.
    pub fn asymmetric_circle_grid(
        rows: usize,
        cols: usize,
        pitch: f64,
        radius: f64,
    ) -> Result<Self> {
        Self::grid(rows, cols, pitch, radius, true)
    }

    fn grid(rows: usize, cols: usize, pitch: f64, radius: f64, asymmetric: bool) -> Result<Self> {
        if rows < 2 || cols < 2 || rows.saturating_mul(cols) > MAX_TARGET_POINTS {
            return Err(CameraError::Invalid {
                name: "target",
                reason: format!(
                    "a grid needs at least 2 x 2 and at most {MAX_TARGET_POINTS} circles, got {rows} x {cols}"
                ),
            });
        }
        if !(pitch.is_finite() && pitch > 0.0 && pitch <= 1e5) {
            return Err(CameraError::Invalid {
                name: "pitch",
                reason: format!("{pitch} must be in (0, 1e5] mm"),
            });
        }
        let gap = if asymmetric { pitch / 2.0 } else { pitch };
        if !(radius.is_finite() && radius >= 0.0 && radius < gap / 2.0) {
            return Err(CameraError::Invalid {
                name: "radius",
                reason: format!(
                    "{radius} must be in [0, {}) mm (circles may not touch)",
                    gap / 2.0
                ),
            });
        }
        let mut points = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let shift = if asymmetric && r % 2 == 1 {
                    pitch / 2.0
                } else {
                    0.0
                };
                points.push(Point2::new(c as f64 * pitch + shift, r as f64 * gap));
            }
        }
        Ok(Self {
            points,
            radius,
            dark: true,
        })
    }

    /// A target from an LED layout (bright circles by default).
    pub fn from_layout(layout: &LedLayout) -> Self {
        Self {
            points: layout.positions(),
            radius: layout.radius(),
            dark: false,
        }
    }

    /// Set the polarity.
    pub fn dark(mut self, dark: bool) -> Self {
        self.dark = dark;
        self
    }

    /// The target as a layout, for the identification (ids `p0`, `p1`, ...).
    pub(crate) fn layout(&self) -> Result<LedLayout> {
        let leds = self
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| Led {
                id: format!("p{i}"),
                position: *p,
            })
            .collect();
        // A layout needs a positive radius; a point target identifies as tiny discs.
        Ok(LedLayout::new(self.radius.max(1e-6), leds)?)
    }
}
