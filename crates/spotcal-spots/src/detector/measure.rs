//! Measurement of one component: its window with the other components masked out, the
//! local background, the centroid and its noise, the optional disc fit, the half-level
//! outline and ellipse.
//!
//! Tiny spots (a lattice of 262,144 one-pixel spots in a megapixel frame) take short cuts
//! that give the general path's numbers bit for bit (same pixels, same floating-point
//! operations, same order), each documented where it is taken: a component that fills
//! its bounding box grows to the whole grown box without a mask ([`Grown`], checked by
//! the test `full_box_grows_like_the_mask`); the moments re-read the grown pixels the
//! centroid recorded instead of visiting the region again; the outline's samples are
//! written on the tracer's block only ([`contour_samples`]); a one-pixel spot's 3 x 3
//! block is traced directly (`crate::contour`, checked against the general tracer by
//! the proptest `lone_centre_matches_the_general_tracer`); a one-run component holds its
//! run inline (`crate::components::Runs`). Spot lists (`{:?}`) were compared byte for
//! byte before and after each of them on the bench frames, 60 seeded crowded renders and
//! 80 frames of 1-4 pixel spots with close neighbours (with their inverses), under up to
//! seven configurations (default, `min_area(1)`, dark polarity, margin 2, centroid only
//! without contours, disc fit forced).

use nalgebra::Point2;

use super::config::{CentreChoice, DetectorConfig};
use crate::background::{Background, median};
use crate::components::Component;
use crate::contour::{ContourScratch, Placement, trace_contours};
use crate::disc_fit::{DiscFit, DiscStart, Samples, fit_disc};
use crate::ellipse::{Ellipse, fit_ellipse};
use crate::frame::{FrameView, Pixel};
use crate::run_index::RunCursor;
use crate::spot::{CentreMethod, Spot};

/// Pixels the grown region adds around the component (Chebyshev distance), so that the
/// blurred tail below the threshold counts too.
const GROW: usize = 2;

/// What a window pixel is: free (background or the spot's faint tail), one of the
/// component's own pixels, or a pixel of another component (excluded from every sum).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Free,
    Own,
    Other,
}

/// Buffers the measurement of one spot fills, kept from one spot to the next: with
/// hundreds of thousands of tiny spots in a frame, allocating them per spot cost more
/// than the measurement itself.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    values: Vec<f64>,
    class: Vec<Class>,
    grown: Vec<bool>,
    points: Vec<GrownPixel>,
    ring: Vec<f64>,
    samples: Samples,
    sub: Vec<f64>,
    outline: Outline,
}

/// The pixels around one component that its measurement reads.
struct Window<'a> {
    /// Inclusive pixel bounds.
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    /// Width and height.
    ww: usize,
    wh: usize,
    /// Values, row-major.
    values: &'a [f64],
    /// Class of each pixel, row-major.
    class: &'a [Class],
}

impl<'a> Window<'a> {
    /// The component's bounding box grown by `margin`, clipped to the frame, with its own
    /// pixels and those of every other component (found through `index`, so that the cost
    /// is the window's, not the number of components) classified. The values and classes
    /// are written into `values` and `class`.
    fn around<T: Pixel>(
        view: &FrameView<'_, T>,
        index: &mut RunCursor<'_>,
        (c, idx): (&Component, usize),
        margin: usize,
        values: &'a mut Vec<f64>,
        class: &'a mut Vec<Class>,
    ) -> Self {
        let (w, h) = (view.width(), view.height());
        let (x0, y0) = (c.x0.saturating_sub(margin), c.y0.saturating_sub(margin));
        let (x1, y1) = ((c.x1 + margin).min(w - 1), (c.y1 + margin).min(h - 1));
        let (ww, wh) = (x1 - x0 + 1, y1 - y0 + 1);
        class.clear();
        class.resize(ww * wh, Class::Free);
        index.for_each_other(idx, [x0, y0, x1, y1], |y, xa, xb| {
            let row = (y - y0) * ww;
            mark(class, row + xa - x0..row + xb - x0, Class::Other);
        });
        for r in &c.runs {
            let row = (r.y - y0) * ww;
            mark(class, row + r.x0 - x0..row + r.x1 - x0, Class::Own);
        }
        values.clear();
        for y in y0..=y1 {
            let row = view.row(y);
            values.extend(row[x0..=x1].iter().map(|&v| Into::<f64>::into(v)));
        }
        Self {
            x0,
            y0,
            x1,
            y1,
            ww,
            wh,
            values,
            class,
        }
    }

    /// Whether window pixel `i` belongs to another component.
    #[inline]
    fn excluded(&self, i: usize) -> bool {
        self.class[i] == Class::Other
    }
}

/// Set `class[range]` to `k`. A one-pixel run (every run of a lattice of tiny spots) is
/// one store: `fill` calls `memset`, which cost more than the rest of the marking.
#[inline]
fn mark(class: &mut [Class], range: std::ops::Range<usize>, k: Class) {
    if range.len() == 1 {
        class[range.start] = k;
    } else {
        class[range].fill(k);
    }
}

/// Local background: the median of the window's outer ring (without other components
/// and the component itself), or the tile background when fewer than 4 ring pixels
/// remain. Only the ring is visited (the median does not depend on the order).
fn local_background(win: &Window, c: &Component, bg: &Background, ring: &mut Vec<f64>) -> f64 {
    let (ww, wh) = (win.ww, win.wh);
    ring.clear();
    // The same pixels in the same order as a raster scan of the ring, a row slice at a
    // time (a per-pixel closure with its bounds checks cost twice as much).
    let free = |(v, k): (&f64, &Class)| (*k == Class::Free).then_some(*v);
    let full_row = |yy: usize| {
        let r = yy * ww..(yy + 1) * ww;
        win.values[r.clone()]
            .iter()
            .zip(&win.class[r])
            .filter_map(free)
    };
    ring.extend(full_row(0));
    for yy in 1..wh.saturating_sub(1) {
        let (a, b) = (yy * ww, yy * ww + ww - 1);
        ring.extend(free((&win.values[a], &win.class[a])));
        if ww > 1 {
            ring.extend(free((&win.values[b], &win.class[b])));
        }
    }
    if wh > 1 {
        ring.extend(full_row(wh - 1));
    }
    if ring.len() >= 4 {
        ring_median(ring)
    } else {
        bg.at((c.x0 + c.x1) as f64 / 2.0, (c.y0 + c.y1) as f64 / 2.0)
    }
}

/// The ring's [`median`], without the selection when every value has the same bits (a
/// flat 8-bit background, every ring of the lattice bench: the selection was ~40 % of
/// the local background's cost there); the selection would pick one of those equal
/// values, so the answer is the same. Any differing value stops the check at once.
fn ring_median(ring: &mut [f64]) -> f64 {
    match ring.split_first() {
        Some((&first, rest)) if rest.iter().all(|v| v.to_bits() == first.to_bits()) => first,
        _ => median(ring),
    }
}

/// Largest value of the component and whether any pixel is at the ceiling.
fn peak_and_saturation<T: Pixel>(view: &FrameView<'_, T>, c: &Component) -> (f64, bool) {
    let mut peak = f64::NEG_INFINITY;
    let mut saturated = false;
    for r in &c.runs {
        for x in r.x0..r.x1 {
            let v = view.get(x, r.y);
            peak = peak.max(v);
            saturated |= v >= T::MAX;
        }
    }
    (peak, saturated)
}

/// The component dilated by [`GROW`] px (Chebyshev) within the window, as a mask over
/// its own box (the component's box grown by [`GROW`] and clipped to the window), so that
/// the sums over it visit that box only.
struct Grown<'a> {
    /// Offset of the box in the window, and its width and height.
    ox: usize,
    oy: usize,
    gw: usize,
    gh: usize,
    /// Whether every pixel of the box is grown: a component that fills its bounding box
    /// (one pixel, a 2 x 2 square, a straight line) dilates to the whole box, and `mask`
    /// is then left empty instead of filled with `true`.
    full: bool,
    mask: &'a [bool],
}

/// The component's bounding box grown by [`GROW`], clipped to the window, inclusive:
/// `[x0, y0, x1, y1]` in frame pixels.
fn grown_box(win: &Window, c: &Component) -> [usize; 4] {
    [
        c.x0.saturating_sub(GROW).max(win.x0),
        c.y0.saturating_sub(GROW).max(win.y0),
        (c.x1 + GROW).min(win.x1),
        (c.y1 + GROW).min(win.y1),
    ]
}

impl<'a> Grown<'a> {
    fn new(win: &Window, c: &Component, mask: &'a mut Vec<bool>) -> Self {
        let [bx0, by0, bx1, by1] = grown_box(win, c);
        let (gw, gh) = (bx1 - bx0 + 1, by1 - by0 + 1);
        mask.clear();
        let full = c.area == (c.x1 - c.x0 + 1) * (c.y1 - c.y0 + 1);
        if full {
            return Self {
                ox: bx0 - win.x0,
                oy: by0 - win.y0,
                gw,
                gh,
                full,
                mask,
            };
        }
        Self::masked(win, c, mask)
    }

    /// The general path of [`Grown::new`]: the dilation as a mask over the box.
    fn masked(win: &Window, c: &Component, mask: &'a mut Vec<bool>) -> Self {
        let [bx0, by0, bx1, by1] = grown_box(win, c);
        let (gw, gh) = (bx1 - bx0 + 1, by1 - by0 + 1);
        let full = false;
        mask.clear();
        mask.resize(gw * gh, false);
        for r in &c.runs {
            let (gy0, gy1) = (r.y.saturating_sub(GROW).max(by0), (r.y + GROW).min(by1));
            let (gx0, gx1) = (
                r.x0.saturating_sub(GROW).max(bx0),
                (r.x1 - 1 + GROW).min(bx1),
            );
            for gy in gy0..=gy1 {
                mask[(gy - by0) * gw + (gx0 - bx0)..=(gy - by0) * gw + (gx1 - bx0)].fill(true);
            }
        }
        Self {
            ox: bx0 - win.x0,
            oy: by0 - win.y0,
            gw,
            gh,
            full,
            mask,
        }
    }

    /// Call `f(x, y, window index)` for the grown pixels that are not excluded, in raster
    /// order (the order of the sums is part of the result: keep it).
    #[inline]
    fn for_each(&self, win: &Window, mut f: impl FnMut(usize, usize, usize)) {
        if self.full {
            for gy in 0..self.gh {
                let wy = self.oy + gy;
                for gx in 0..self.gw {
                    let i = wy * win.ww + self.ox + gx;
                    if !win.excluded(i) {
                        f(win.x0 + self.ox + gx, win.y0 + wy, i);
                    }
                }
            }
            return;
        }
        for gy in 0..self.gh {
            let (wy, row) = (self.oy + gy, &self.mask[gy * self.gw..(gy + 1) * self.gw]);
            for (gx, _) in row.iter().enumerate().filter(|(_, g)| **g) {
                let i = wy * win.ww + self.ox + gx;
                if !win.excluded(i) {
                    f(win.x0 + self.ox + gx, win.y0 + wy, i);
                }
            }
        }
    }
}

/// Centroid and flux over the grown region, background-subtracted and unclipped (so
/// that noise averages out instead of biasing the centre towards the window). A faint
/// spot on texture whose centroid leaves its box falls back to clipped weights on its
/// own pixels; `None` when even those carry no flux.
fn centroid<T: Pixel>(
    view: &FrameView<'_, T>,
    win: &Window,
    c: &Component,
    grown: &Grown,
    local_bg: f64,
    points: &mut Vec<GrownPixel>,
) -> Option<(f64, Point2<f64>)> {
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    points.clear();
    grown.for_each(win, |x, y, i| {
        let d = win.values[i] - local_bg;
        let (x, y) = (x as f64, y as f64);
        points.push(GrownPixel { x, y, d });
        sw += d;
        sx += d * x;
        sy += d * y;
    });
    let inside = |p: &Point2<f64>| {
        p.x >= c.x0 as f64 && p.x <= c.x1 as f64 && p.y >= c.y0 as f64 && p.y <= c.y1 as f64
    };
    let centroid = Point2::new(sx / sw, sy / sw);
    if sw > 0.0 && inside(&centroid) {
        return Some((sw, centroid));
    }
    (sw, sx, sy) = (0.0, 0.0, 0.0);
    for r in &c.runs {
        for x in r.x0..r.x1 {
            let d = (view.get(x, r.y) - local_bg).max(0.0);
            sw += d;
            sx += d * x as f64;
            sy += d * r.y as f64;
        }
    }
    (sw > 0.0).then(|| (sw, Point2::new(sx / sw, sy / sw)))
}

/// One pixel of the grown region as [`centroid`] summed it: its coordinates and its
/// background-subtracted value.
#[derive(Debug, Clone, Copy)]
struct GrownPixel {
    x: f64,
    y: f64,
    d: f64,
}

/// Second-order statistics about the centroid over the grown region.
struct Moments {
    /// `sum (x - cx)^2` and `sum (y - cy)^2` over the pixels: the centroid's noise is
    /// `sigma sqrt(v) / flux` per axis (first order).
    vx: f64,
    vy: f64,
    /// Whether the intensity moments' axis ratio is below 0.98: fit the elliptical model
    /// (an LED seen at >= ~11 degrees).
    elliptical: bool,
    /// The intensity moments' shape, inverted and scaled to unit determinant
    /// (`[nxx, nxy, nyy]`): `q^T N q` is the squared radius of the moment ellipse through
    /// `q` that has the same area as the circle of that radius.
    shape: [f64; 3],
}

/// The moments over the grown pixels [`centroid`] recorded (the same pixels, values and
/// order as a second pass over the grown region, without its mask and class tests).
fn moments(points: &[GrownPixel], centroid: &Point2<f64>) -> Moments {
    let (mut vx, mut vy) = (0.0, 0.0);
    let (mut mxx, mut mxy, mut myy) = (0.0, 0.0, 0.0);
    for &GrownPixel { x, y, d } in points {
        let (dx, dy) = (x - centroid.x, y - centroid.y);
        vx += dx * dx;
        vy += dy * dy;
        mxx += d * dx * dx;
        mxy += d * dx * dy;
        myy += d * dy * dy;
    }
    let (tr, det) = (mxx + myy, mxx * myy - mxy * mxy);
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (l1, l2) = (0.5 * tr + disc, 0.5 * tr - disc);
    let elliptical = !(l1 > 0.0 && l2 > 0.0 && (l2 / l1).sqrt() >= 0.98);
    let shape = if elliptical && det > 0.0 {
        let k = 1.0 / det.sqrt();
        [myy * k, -mxy * k, mxx * k]
    } else {
        [1.0, 0.0, 1.0]
    };
    Moments {
        vx,
        vy,
        elliptical,
        shape,
    }
}

/// What the disc fit starts from and is judged against.
struct FitStart {
    centroid: Point2<f64>,
    radius: f64,
    amplitude: f64,
    background: f64,
    noise: f64,
    elliptical: bool,
    /// [`Moments::shape`]: the band follows the moment ellipse.
    shape: [f64; 3],
}

/// The blurred-disc fit on the edge band (+-2 px about the starting radius: it holds the
/// blurred edge, 2.4 sigma for the usual 0.8-1 px edge width, and the plateau and
/// background pixels that fix the amplitude and background), kept only if plausible. The
/// band follows the moment ellipse of the spot's area: a circle of the area's radius
/// leaves out the outer edge along a foreshortened disc's major axis and cuts into the
/// plateau along its minor axis (on ViSP's `circles-03` that moved three small discs
/// near the paper's edge by 0.04-0.06 px).
fn fit_centre<T: Pixel>(win: &Window, start: &FitStart, s: &mut Samples) -> Option<DiscFit> {
    let band = 2.0;
    s.x.clear();
    s.y.clear();
    s.v.clear();
    for yy in 0..win.wh {
        for xx in 0..win.ww {
            let i = yy * win.ww + xx;
            let (px, py) = ((win.x0 + xx) as f64, (win.y0 + yy) as f64);
            let (dx, dy) = (px - start.centroid.x, py - start.centroid.y);
            let [nxx, nxy, nyy] = start.shape;
            let rho = (nxx * dx * dx + 2.0 * nxy * dx * dy + nyy * dy * dy)
                .max(0.0)
                .sqrt();
            if win.excluded(i) || win.values[i] >= T::MAX || (rho - start.radius).abs() > band {
                continue;
            }
            s.x.push(px);
            s.y.push(py);
            s.v.push(win.values[i]);
        }
    }
    let (r0, a0) = (start.radius, start.amplitude);
    let plausible = |f: &DiscFit| {
        f.radius > 0.3 * r0
            && f.radius < 3.0 * r0 + 2.0
            && f.edge_width < 2.0 * f.radius.max(1.0)
            && f.amplitude < 20.0 * a0.max(start.noise)
    };
    fit_disc(
        s,
        DiscStart {
            centre: start.centroid,
            radius: r0,
            amplitude: a0,
            background: start.background,
            edge_width: 1.0,
        },
        start.noise,
        start.elliptical,
    )
    .filter(plausible)
}

/// Write into `sub` the window's samples for the outline (background-subtracted, 0 on
/// other components) and return the part of it that can hold the outline: the box of the
/// samples `>= level` grown by one sample (clipped to the window). Outside it every cell
/// has four low corners and carries no contour, so the tracer, told where the block lies,
/// gives what it gives on the whole window, while a tiny spot's 9 x 9 window shrinks to
/// 3 x 3 for it. No sample high: an empty block (no contour).
///
/// The box is found first, from the samples computed on the fly, and only the block is
/// written (the tracer reads nothing else; `sub` keeps the window's layout, stale values
/// outside the block): for a tiny spot that is 9 samples written instead of 81.
fn contour_samples(win: &Window, background: f64, level: f64, sub: &mut Vec<f64>) -> Placement {
    let (mut bx0, mut by0, mut bx1, mut by1) = (usize::MAX, usize::MAX, 0, 0);
    let sample = |v: f64, k: Class| {
        if k == Class::Other {
            0.0
        } else {
            v - background
        }
    };
    // `sample(v, k) >= level`, with the other components' test (0 >= level) made once.
    let other_high = 0.0 >= level;
    let high = |(&v, &k): (&f64, &Class)| {
        if k == Class::Other {
            other_high
        } else {
            v - background >= level
        }
    };
    let rows = win
        .values
        .chunks_exact(win.ww)
        .zip(win.class.chunks_exact(win.ww));
    for (yy, (values, class)) in rows.enumerate() {
        if let Some(first) = values.iter().zip(class).position(high) {
            let last = values.iter().zip(class).rposition(high).unwrap_or(first);
            (bx0, bx1) = (bx0.min(first), bx1.max(last));
            (by0, by1) = (by0.min(yy), yy);
        }
    }
    let mut place = Placement {
        width: 0,
        height: 0,
        stride: win.ww,
        offset: [0, 0],
        origin: Point2::new(win.x0 as f64, win.y0 as f64),
    };
    if bx0 != usize::MAX {
        let (bx0, by0) = (bx0.saturating_sub(1), by0.saturating_sub(1));
        let (bx1, by1) = ((bx1 + 1).min(win.ww - 1), (by1 + 1).min(win.wh - 1));
        (place.width, place.height) = (bx1 - bx0 + 1, by1 - by0 + 1);
        place.offset = [bx0, by0];
        sub.resize(win.values.len(), 0.0);
        for yy in by0..=by1 {
            let r = yy * win.ww + bx0..=yy * win.ww + bx1;
            let (values, class) = (&win.values[r.clone()], &win.class[r.clone()]);
            for ((s, &v), &k) in sub[r].iter_mut().zip(values).zip(class) {
                *s = sample(v, k);
            }
        }
    }
    place
}

/// Buffers of [`half_level_outline`]: the contour tracer's, and the best contour so far.
#[derive(Debug, Default)]
pub(crate) struct Outline {
    contours: ContourScratch,
    best: Vec<Point2<f64>>,
}

/// The spot's outline: the longest closed iso-contour of the background-subtracted
/// window at `level` (else the longest open one; the last of equals, in the order of
/// [`crate::contour::iso_contours`]), with the ellipse fitted to it.
pub(crate) fn half_level_outline(
    values: &[f64],
    place: Placement,
    level: f64,
    scratch: &mut Outline,
) -> (Vec<Point2<f64>>, Option<Ellipse>) {
    let Outline { contours, best } = scratch;
    best.clear();
    let mut best_key = None;
    trace_contours(values, place, level, contours, |points, closed| {
        let key = Some((closed, points.len()));
        if key >= best_key {
            best_key = key;
            best.clear();
            best.extend_from_slice(points);
        }
    });
    let ellipse = fit_ellipse(best).ok();
    (best.clone(), ellipse)
}

/// Measure component `idx`: centroid, optional disc fit, contour, ellipse. The buffers
/// in `scratch` are reused; what they held before does not matter.
pub(super) fn measure<T: Pixel>(
    view: &FrameView<'_, T>,
    bg: &Background,
    index: &mut RunCursor<'_>,
    (comps, idx): (&[Component], usize),
    cfg: &DetectorConfig,
    scratch: &mut Scratch,
) -> Option<Spot> {
    let c = comps.get(idx)?;
    let Scratch {
        values,
        class,
        grown,
        points,
        ring,
        samples,
        sub,
        outline,
    } = scratch;
    let (w, h) = (view.width(), view.height());
    let win = Window::around(view, index, (c, idx), cfg.margin, values, class);
    let local_bg = local_background(&win, c, bg, ring);
    let (peak, saturated) = peak_and_saturation(view, c);
    let grown = Grown::new(&win, c, grown);
    let (sw, centroid) = centroid(view, &win, c, &grown, local_bg, points)?;
    let m = moments(points, &centroid);
    let centroid_std = [bg.noise * m.vx.sqrt() / sw, bg.noise * m.vy.sqrt() / sw];
    let touches_border = c.x0 == 0 || c.y0 == 0 || c.x1 == w - 1 || c.y1 == h - 1;
    let a0 = peak - local_bg;
    let r0 = (sw / (std::f64::consts::PI * a0.max(1e-9))).sqrt().max(0.5);
    let try_fit = match cfg.centre {
        CentreChoice::Centroid => false,
        CentreChoice::DiscFit => true,
        // Saturated spots have no measurable amplitude (and real ones bloom): centroid.
        CentreChoice::Auto => a0 >= 20.0 * bg.noise && r0 >= 1.5 && !touches_border && !saturated,
    };
    let fit = if try_fit {
        fit_centre::<T>(
            &win,
            &FitStart {
                centroid,
                radius: r0,
                amplitude: a0,
                background: local_bg,
                noise: bg.noise,
                elliptical: m.elliptical,
                shape: m.shape,
            },
            samples,
        )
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
        let place = contour_samples(&win, background, level, sub);
        half_level_outline(sub, place, level, outline)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::{Run, Runs};

    /// The regression guard of the full-box path of [`Grown::new`]: for every rectangle
    /// component of up to 4 x 3 pixels at every place in a 9 x 8 window (clipped at its
    /// edges, with other components' pixels excluded), it visits the pixels the mask
    /// path visits, in the same order.
    #[test]
    fn full_box_grows_like_the_mask() {
        let (ww, wh) = (9usize, 8usize);
        let values = vec![0.0; ww * wh];
        let class: Vec<Class> = (0..ww * wh)
            .map(|i| {
                if i % 7 == 3 {
                    Class::Other
                } else {
                    Class::Free
                }
            })
            .collect();
        let win = Window {
            x0: 10,
            y0: 20,
            x1: 10 + ww - 1,
            y1: 20 + wh - 1,
            ww,
            wh,
            values: &values,
            class: &class,
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (w, h) in [(1, 1), (2, 1), (1, 2), (2, 2), (3, 1), (4, 3)] {
            for y in win.y0..=win.y1 + 1 - h {
                for x in win.x0..=win.x1 + 1 - w {
                    let runs: Vec<Run> = (y..y + h)
                        .map(|y| Run {
                            y,
                            x0: x,
                            x1: x + w,
                        })
                        .collect();
                    let c = Component {
                        runs: Runs::from(runs),
                        area: w * h,
                        x0: x,
                        y0: y,
                        x1: x + w - 1,
                        y1: y + h - 1,
                    };
                    let (mut fast, mut general) = (Vec::new(), Vec::new());
                    let g = Grown::new(&win, &c, &mut a);
                    assert!(g.full);
                    g.for_each(&win, |x, y, i| fast.push((x, y, i)));
                    Grown::masked(&win, &c, &mut b)
                        .for_each(&win, |x, y, i| general.push((x, y, i)));
                    assert_eq!(fast, general, "{w} x {h} at ({x}, {y})");
                }
            }
        }
    }
}
