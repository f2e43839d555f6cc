//! The measured spot.

use nalgebra::Point2;

use crate::ellipse::Ellipse;

/// How a spot's centre was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum CentreMethod {
    /// Background-subtracted intensity-weighted centroid over the grown region.
    Centroid,
    /// Blurred-disc model fit (high-SNR spots).
    DiscFit,
    /// Centroid of the smoothed image above a fraction of the peak (laser mode).
    Laser,
}

/// One detected spot. Coordinates in pixels (top-left pixel centre at (0, 0)),
/// intensities in DN of the input bit depth.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Spot {
    /// Best sub-pixel centre (see [`Spot::method`]).
    pub centre: Point2<f64>,
    /// Standard deviation of the centre per axis, px, when the method provides one.
    pub centre_std: Option<[f64; 2]>,
    /// How the centre was measured.
    pub method: CentreMethod,
    /// The background-subtracted intensity-weighted centroid (always computed).
    pub centroid: Point2<f64>,
    /// Pixels above the detection threshold.
    pub area: usize,
    /// Bounding box of those pixels, inclusive: `[x0, y0, x1, y1]`.
    pub bbox: [usize; 4],
    /// Largest pixel value, DN.
    pub peak: f64,
    /// Local background, DN.
    pub background: f64,
    /// Spot amplitude above the background, DN (fitted when the disc model was used).
    pub amplitude: f64,
    /// Background-subtracted sum over the grown region, DN.
    pub flux: f64,
    /// Radius, px: fitted, else from the half-level contour's area, else sqrt(area/pi).
    pub radius: f64,
    /// Fitted edge width (Gaussian sigma of the blur plus pixel), px.
    pub edge_width: Option<f64>,
    /// Some pixel reached the saturation level.
    pub saturated: bool,
    /// The spot touches the frame border (its centre is then unreliable).
    pub touches_border: bool,
    /// Sub-pixel contour at the half level between background and spot, closed.
    pub contour: Vec<Point2<f64>>,
    /// Direct least-squares ellipse fitted to the contour.
    pub ellipse: Option<Ellipse>,
}
