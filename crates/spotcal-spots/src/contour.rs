//! Sub-pixel iso-contours by marching squares.
//!
//! [`iso_contours`] traces the lines where a sampled image crosses a level, with the crossing
//! points placed by linear interpolation along the edges of the grid of pixel centres
//! (Lorensen & Cline 1987, "Marching cubes: a high resolution 3D surface construction
//! algorithm", in its two-dimensional form, marching squares). The result is a set of
//! polylines with sub-pixel vertices, suited to ellipse fitting of blurred spots.
//!
//! This is not OpenCV's `cv::findContours`: that one follows the boundary pixels of a
//! binary image (Suzuki & Abe 1985) and returns chains of integer pixel positions, whereas
//! here the grey values themselves are interpolated and every vertex lies on the iso-line at
//! sub-pixel precision (as in scikit-image's `measure.find_contours`).
//!
//! # Conventions
//!
//! - Pixel centres are at integer coordinates, the centre of the top-left pixel is (0, 0),
//!   x is the column and y the row (y down).
//! - Images are row-major `&[f64]` of `width * height` samples.

use nalgebra::Point2;

/// One closed or open iso-line, points in pixel coordinates.
///
/// Every point lies on an edge between two horizontally or vertically adjacent pixel centres,
/// one of which is `>= level` and the other `< level`, at the place where the linear
/// interpolation between the two equals the level. Consecutive points lie on edges of the same
/// grid cell, so the polyline is the marching-squares segments joined end to end; each
/// crossing edge contributes its point once.
///
/// Orientation: walking along `points`, the high region (values `>= level`) is on the left
/// when the (x, y) plane is drawn the mathematical way (y up); as displayed on screen with y
/// down it is on the right. A closed contour around a bright blob is therefore
/// counter-clockwise in the (x, y) frame and has a positive shoelace sum
/// `sum(x_i * y_(i+1) - x_(i+1) * y_i)`; one around a dark hole has a negative sum.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Contour {
    /// Vertices in full-image pixel coordinates. A closed contour does not repeat its first
    /// point at the end.
    pub points: Vec<Point2<f64>>,
    /// `true` when the line returns to its start, `false` when both ends lie on the border of
    /// the window (it continues outside what was given).
    pub closed: bool,
}

/// Marching-squares table, one entry per cell configuration.
///
/// Corners of a cell, in counter-clockwise order in the (x, y) frame: 0 = (x, y),
/// 1 = (x + 1, y), 2 = (x + 1, y + 1), 3 = (x, y + 1); edge k joins corner k to corner k + 1
/// (mod 4): 0 = top, 1 = right, 2 = bottom, 3 = left. The configuration has bit k set when
/// corner k is high. Indices 0..16 are the plain configurations (the saddles 5 and 10 with
/// their low corners connected), 16 and 17 are the saddles 5 and 10 with their high corners
/// connected.
///
/// An entry packs, in bits 0..4, the set of edges where a segment starts (corner k high,
/// corner k + 1 low), and, in bits 4 + 2k..6 + 2k, the edge where the segment that starts at
/// edge k ends (corner j low, corner j + 1 high). With this orientation the high corners are on
/// the left of every segment.
const CELL_TABLE: [u16; 18] = build_cell_table();

/// Whether corner `k` (mod 4) is high in configuration `case`.
const fn corner_high(case: usize, k: usize) -> bool {
    (case >> (k % 4)) & 1 == 1
}

const fn build_cell_table() -> [u16; 18] {
    let mut table = [0u16; 18];
    let mut variant = 0;
    while variant < 18 {
        let (case, high_connected) = match variant {
            16 => (5, true),
            17 => (10, true),
            v => (v, false),
        };
        let saddle = case == 5 || case == 10;
        let mut entry = 0u16;
        let mut k = 0;
        while k < 4 {
            if corner_high(case, k) && !corner_high(case, k + 1) {
                let end = if saddle {
                    // High corners connected: cut off the low corner k + 1, so the segment
                    // ends at the next edge; low corners connected: cut off the high corner
                    // k, so it ends at the previous edge.
                    if high_connected {
                        (k + 1) % 4
                    } else {
                        (k + 3) % 4
                    }
                } else {
                    // The only low-to-high edge of the cell.
                    let mut j = 0;
                    let mut found = 0;
                    while j < 4 {
                        if !corner_high(case, j) && corner_high(case, j + 1) {
                            found = j;
                        }
                        j += 1;
                    }
                    found
                };
                entry |= 1 << k;
                entry |= (end as u16) << (4 + 2 * k);
            }
            k += 1;
        }
        table[variant] = entry;
        variant += 1;
    }
    table
}

/// Iso-contours of `values` (row-major, width x height, a window cut out of an image) at
/// `level`, offset by `origin` (the pixel coordinates of `values[0]`) so that returned points
/// are in full-image coordinates.
///
/// Marching squares over the grid of pixel centres (see the [module docs](self)): a sample is
/// *high* when `value >= level` and *low* otherwise, NaN counting as low. Every cell edge
/// between a high and a low sample carries one crossing point, placed by linear
/// interpolation; the segments of all cells are chained into polylines, closed when they
/// return to their start and open when they run into the border of the window (an open
/// contour starts and ends on the border). The two saddle configurations (diagonally
/// opposite corners high) are resolved by the mean of the four corners: when it is `>= level`
/// the high corners are connected, otherwise the low ones are. The orientation of the
/// polylines is described on [`Contour`].
///
/// Unlike OpenCV's `cv::findContours`, which traces boundary pixels of a binary image, the
/// points are sub-pixel positions on the iso-line itself.
///
/// Details:
/// - When the interpolation is undefined (a NaN or infinite sample on the edge, an infinite
///   level, or a difference that overflows) the crossing is put at the midpoint of the edge.
/// - A sample exactly equal to `level` is high, and the crossings on its edges to low
///   neighbours all fall on the sample itself; such coinciding consecutive points are merged
///   into one, and a contour that shrinks to a single point this way is left out.
/// - Contours are returned open ones first (in order of their starting point along the top,
///   right, bottom and left border), then closed ones (in row-major order of their first
///   cell).
/// - The work is one pass over the samples into a bit per sample, one pass over the cells a
///   64-bit word at a time (cells with all corners on one side are skipped without being
///   looked at) into a table of one `u16` per cell, then a walk along the segments; nothing
///   is allocated per pixel or per segment, one `Vec` per contour.
///
/// Returns an empty `Vec` when `width` or `height` is below 2 or when `values.len()` is not
/// `width * height`; it never panics.
pub fn iso_contours(
    values: &[f64],
    width: usize,
    height: usize,
    level: f64,
    origin: Point2<f64>,
) -> Vec<Contour> {
    let mut contours = Vec::new();
    if width.checked_mul(height) != Some(values.len()) {
        return contours;
    }
    trace_contours(
        values,
        Placement {
            width,
            height,
            stride: width,
            offset: [0, 0],
            origin,
        },
        level,
        &mut ContourScratch::default(),
        |points, closed| {
            contours.push(Contour {
                points: points.to_vec(),
                closed,
            });
        },
    );
    contours
}

/// Buffers of [`trace_contours`], kept between calls so that a detector measuring many
/// spots allocates them once, not once per spot.
#[derive(Debug, Clone, Default)]
pub(crate) struct ContourScratch {
    high: Vec<u64>,
    cells: Vec<u16>,
    active: Vec<usize>,
    points: Vec<Point2<f64>>,
}

/// Which samples [`trace_contours`] traces: the block of `width` x `height` samples at
/// sample `offset` (x, y) of a row-major grid of rows of `stride` samples, whose sample
/// (0, 0) is at `origin`. Points are computed from the grid's edge indices, so a block
/// around every sample `>= level` (with a one-sample margin of low samples, or the grid's
/// own border) gives the very points, bit for bit, and in the same order, as the whole
/// grid: outside such a block no cell has a high corner.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placement {
    pub width: usize,
    pub height: usize,
    pub stride: usize,
    pub offset: [usize; 2],
    pub origin: Point2<f64>,
}

impl Placement {
    /// Index of the block's first sample, if the block lies within `len` samples.
    fn start(&self, len: usize) -> Option<usize> {
        let start = self.offset[1]
            .checked_mul(self.stride)?
            .checked_add(self.offset[0])?;
        let end = (self.height.checked_sub(1)?)
            .checked_mul(self.stride)?
            .checked_add(start)?
            .checked_add(self.width)?;
        (self.offset[0].checked_add(self.width)? <= self.stride && end <= len).then_some(start)
    }
}

/// The work of [`iso_contours`], with its buffers in `scratch`: `sink(points, closed)`
/// receives each contour, in the order [`iso_contours`] returns them.
pub(crate) fn trace_contours(
    values: &[f64],
    place: Placement,
    level: f64,
    scratch: &mut ContourScratch,
    mut sink: impl FnMut(&[Point2<f64>], bool),
) {
    let Placement {
        width,
        height,
        stride,
        offset,
        origin,
    } = place;
    if width < 2 || height < 2 {
        return;
    }
    // From here on sample (x, y) of the block is `values[y * stride + x]`.
    let Some(values) = place.start(values.len()).map(|start| &values[start..]) else {
        return;
    };
    let nx = width - 1;
    let ny = height - 1;
    if width == 3 && height == 3 && lone_centre(values, stride, level) {
        let mut tracer = Tracer {
            values,
            stride,
            nx,
            ny,
            level,
            origin,
            offset,
            cells: Vec::new(),
            buffer: std::mem::take(&mut scratch.points),
        };
        tracer.trace_diamond(&mut sink);
        scratch.points = tracer.buffer;
        return;
    }
    trace_block(values, place, level, scratch, sink);
}

/// The general path of [`trace_contours`]: `values` starts at the block's first sample.
fn trace_block(
    values: &[f64],
    place: Placement,
    level: f64,
    scratch: &mut ContourScratch,
    mut sink: impl FnMut(&[Point2<f64>], bool),
) {
    let Placement {
        width,
        height,
        stride,
        offset,
        origin,
    } = place;
    let nx = width - 1;
    let ny = height - 1;

    // Pass 1a: one bit per sample, `value >= level` (false for NaN), 64 samples a word.
    let words = width.div_ceil(64);
    let high = &mut scratch.high;
    high.clear();
    high.resize(words * height, 0);
    let rows = (0..height).map(|y| &values[y * stride..y * stride + width]);
    for (row, bits) in rows.zip(high.chunks_exact_mut(words)) {
        for (chunk, word) in row.chunks(64).zip(bits.iter_mut()) {
            *word = chunk
                .iter()
                .enumerate()
                .fold(0u64, |acc, (i, &v)| acc | (u64::from(v >= level) << i));
        }
    }

    // Pass 1b: the configuration of the cells that have both high and low corners, found a
    // word at a time; their indices are kept, in row-major order, for the closed loops.
    let mut cells = std::mem::take(&mut scratch.cells);
    cells.clear();
    cells.resize(nx * ny, 0);
    let active = &mut scratch.active;
    active.clear();
    // Whether any mixed cell lies on the border of the window: open contours can only
    // start there, and a small spot's window usually has none (pass 2a is then skipped).
    let mut on_border = false;
    for cy in 0..ny {
        let top = &high[cy * words..(cy + 1) * words];
        let bottom = &high[(cy + 1) * words..(cy + 2) * words];
        for wi in 0..words {
            // Bit i of `*_right` is the sample right of bit i (x + 1).
            let right = |row: &[u64]| {
                let carry = row.get(wi + 1).map_or(0, |next| next << 63);
                (row[wi] >> 1) | carry
            };
            let (tl, bl) = (top[wi], bottom[wi]);
            let (tr, br) = (right(top), right(bottom));
            let first = wi * 64;
            // Cells of this word: x in first..min(first + 64, nx).
            let valid = match nx - first {
                n if n >= 64 => u64::MAX,
                n => (1u64 << n) - 1,
            };
            let mut mixed = ((tl ^ tr) | (bl ^ br) | (tl ^ bl)) & valid;
            while mixed != 0 {
                let i = mixed.trailing_zeros() as usize;
                mixed &= mixed - 1;
                let bit = |w: u64| ((w >> i) & 1) as usize;
                let case = bit(tl) | (bit(tr) << 1) | (bit(br) << 2) | (bit(bl) << 3);
                let x = first + i;
                let variant = if case == 5 || case == 10 {
                    let (r0, r1) = (cy * stride + x, (cy + 1) * stride + x);
                    let mean = 0.25 * (values[r0] + values[r0 + 1] + values[r1] + values[r1 + 1]);
                    match (case, mean >= level) {
                        (5, true) => 16,
                        (_, true) => 17,
                        _ => case,
                    }
                } else {
                    case
                };
                let c = cy * nx + x;
                cells[c] = CELL_TABLE[variant];
                active.push(c);
                on_border |= x == 0 || x + 1 == nx || cy == 0 || cy + 1 == ny;
            }
        }
    }
    if active.is_empty() {
        scratch.cells = cells;
        return;
    }

    let mut tracer = Tracer {
        values,
        stride,
        nx,
        ny,
        level,
        origin,
        offset,
        cells,
        buffer: std::mem::take(&mut scratch.points),
    };

    // Pass 2a: open contours start on the border, at an edge of a border cell that lies on
    // the border of the window.
    if on_border {
        tracer.trace_open(&mut sink);
    }

    // Pass 2b: what is left forms closed loops.
    for &c in scratch.active.iter() {
        // At most two segments start in a cell: the loop runs at most twice.
        loop {
            let starts = tracer.cells[c] & 0xf;
            if starts == 0 {
                break;
            }
            // `starts < 16`, so the edge index is in 0..4.
            let k = starts.trailing_zeros() as usize;
            tracer.trace_from(c % nx, c / nx, k, &mut sink);
        }
    }
    scratch.cells = tracer.cells;
    scratch.points = tracer.buffer;
}

/// Whether the 3 x 3 block whose first sample is `values[0]` (rows `stride` apart) has
/// its centre high and its eight other samples low (NaN counting as low): the block
/// [`crate::detector`] gives the tracer for a one-pixel spot, traced by
/// [`Tracer::trace_diamond`].
#[inline]
fn lone_centre(values: &[f64], stride: usize, level: f64) -> bool {
    let high = |i: usize| values.get(i).is_some_and(|&v| v >= level);
    high(stride + 1)
        && [
            0,
            1,
            2,
            stride,
            stride + 2,
            2 * stride,
            2 * stride + 1,
            2 * stride + 2,
        ]
        .into_iter()
        .all(|i| !high(i))
}

/// State of the segment walk: the samples and the cell table, whose start bits are cleared as
/// segments are used, and a buffer for the points of the current polyline.
struct Tracer<'a> {
    /// From the block's first sample on, rows `stride` apart.
    values: &'a [f64],
    stride: usize,
    nx: usize,
    ny: usize,
    level: f64,
    origin: Point2<f64>,
    /// [`Placement::offset`].
    offset: [usize; 2],
    cells: Vec<u16>,
    buffer: Vec<Point2<f64>>,
}

impl Tracer<'_> {
    /// Follows the chain whose first segment starts at edge `k` of cell (`x`, `y`), if that
    /// segment is still unused, and hands the polyline to `sink`. (Inlined: the border
    /// scan asks this of every border cell, and most have no segment.)
    #[inline(always)]
    fn trace_from(
        &mut self,
        x: usize,
        y: usize,
        k: usize,
        sink: &mut impl FnMut(&[Point2<f64>], bool),
    ) {
        if self.cells[y * self.nx + x] & (1 << k) != 0 {
            self.trace(x, y, k, sink);
        }
    }

    /// The open contours: the chains that start on the window's border, in the order of
    /// their first edge along the top, right, bottom and left border.
    fn trace_open(&mut self, sink: &mut impl FnMut(&[Point2<f64>], bool)) {
        let (nx, ny) = (self.nx, self.ny);
        for x in 0..nx {
            self.trace_from(x, 0, 0, sink);
        }
        for y in 0..ny {
            self.trace_from(nx - 1, y, 1, sink);
        }
        for x in (0..nx).rev() {
            self.trace_from(x, ny - 1, 2, sink);
        }
        for y in (0..ny).rev() {
            self.trace_from(0, y, 3, sink);
        }
    }

    /// The fast path for a 3 x 3 block whose only high sample is its centre (see
    /// [`lone_centre`]), what a one-pixel spot gives: its one contour is the closed
    /// 4-point loop around the centre. The general path (pass 1, then [`Tracer::trace`]
    /// from the first start of the first active cell, cell (0, 0) at edge 2) visits the
    /// four cells in the order (0, 0), (1, 0), (1, 1), (0, 1) and pushes the crossings
    /// below: the left, top, right and bottom edges of the centre. The same
    /// [`Tracer::crossing`] calls, de-duplication and closing make the points identical
    /// bit for bit (checked against the general tracer by the test
    /// `lone_centre_matches_the_general_tracer`); no border scan is needed, since every
    /// border edge of the block joins two low samples.
    fn trace_diamond(&mut self, sink: &mut impl FnMut(&[Point2<f64>], bool)) {
        let mut points = std::mem::take(&mut self.buffer);
        points.clear();
        for (x, y, k) in [(0, 0, 2), (0, 0, 1), (1, 0, 2), (1, 1, 3)] {
            push_distinct(&mut points, self.crossing(x, y, k));
        }
        if points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        if points.len() > 1 {
            sink(&points, true);
        }
        self.buffer = points;
    }

    /// [`Tracer::trace_from`] for a segment known to be unused.
    fn trace(&mut self, x: usize, y: usize, k: usize, sink: &mut impl FnMut(&[Point2<f64>], bool)) {
        let start = (x, y, k);
        let (mut x, mut y, mut k) = start;
        let mut points = std::mem::take(&mut self.buffer);
        points.clear();
        push_distinct(&mut points, self.crossing(x, y, k));
        let closed = loop {
            let i = y * self.nx + x;
            let code = self.cells[i];
            if code & (1 << k) == 0 {
                // Cannot happen (a chain only meets its own first segment again, handled
                // below); stop rather than loop.
                break false;
            }
            self.cells[i] = code & !(1 << k);
            let end = usize::from((code >> (4 + 2 * k)) & 3);
            let next = match end {
                0 => y.checked_sub(1).map(|ny| (x, ny, 2)),
                1 => (x + 1 < self.nx).then_some((x + 1, y, 3)),
                2 => (y + 1 < self.ny).then_some((x, y + 1, 0)),
                _ => x.checked_sub(1).map(|nx| (nx, y, 1)),
            };
            match next {
                Some(n) if n == start => break true,
                Some(n) => {
                    push_distinct(&mut points, self.crossing(x, y, end));
                    (x, y, k) = n;
                }
                None => {
                    push_distinct(&mut points, self.crossing(x, y, end));
                    break false;
                }
            }
        };
        if closed && points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        if points.len() > 1 {
            sink(&points, closed);
        }
        self.buffer = points;
    }

    /// The crossing point on edge `k` of cell (`x`, `y`), computed from the global edge so
    /// that the two cells sharing an edge give bit-identical points.
    fn crossing(&self, x: usize, y: usize, k: usize) -> Point2<f64> {
        let (ex, ey, horizontal) = match k {
            0 => (x, y, true),
            1 => (x + 1, y, false),
            2 => (x, y + 1, true),
            _ => (x, y, false),
        };
        let i = ey * self.stride + ex;
        let v0 = self.values[i];
        let (gx, gy) = ((ex + self.offset[0]) as f64, (ey + self.offset[1]) as f64);
        if horizontal {
            let t = fraction(v0, self.values[i + 1], self.level);
            Point2::new(self.origin.x + (gx + t), self.origin.y + gy)
        } else {
            let t = fraction(v0, self.values[i + self.stride], self.level);
            Point2::new(self.origin.x + gx, self.origin.y + (gy + t))
        }
    }
}

/// Position in [0, 1] of the level between `v0` (at 0) and `v1` (at 1), the midpoint when it
/// is undefined (non-finite sample or level, or an overflowing difference).
fn fraction(v0: f64, v1: f64, level: f64) -> f64 {
    if !(v0.is_finite() && v1.is_finite() && level.is_finite()) {
        return 0.5;
    }
    let t = (level - v0) / (v1 - v0);
    if t.is_nan() { 0.5 } else { t.clamp(0.0, 1.0) }
}

/// Appends `p` unless it equals the last point.
#[inline]
fn push_distinct(points: &mut Vec<Point2<f64>>, p: Point2<f64>) {
    if points.last() != Some(&p) {
        points.push(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn radial(w: usize, h: usize, c: Point2<f64>, r: f64, s: f64) -> Vec<f64> {
        let mut v = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let d = ((x as f64 - c.x).powi(2) + (y as f64 - c.y).powi(2)).sqrt();
                v.push(1.0 / (1.0 + ((d - r) / s).exp()));
            }
        }
        v
    }

    fn shoelace(points: &[Point2<f64>]) -> f64 {
        let n = points.len();
        (0..n)
            .map(|i| {
                let (p, q) = (points[i], points[(i + 1) % n]);
                p.x * q.y - q.x * p.y
            })
            .sum()
    }

    /// Checks that `p` lies on a grid edge between a high and a low sample where the linear
    /// interpolation equals `level`, returning that edge as (x, y, horizontal).
    fn edge_of(
        values: &[f64],
        w: usize,
        h: usize,
        level: f64,
        p: Point2<f64>,
    ) -> Option<(usize, usize, bool)> {
        let mut candidates = Vec::new();
        let fx = p.x.floor();
        let fy = p.y.floor();
        if p.y == fy && fx >= 0.0 && fy >= 0.0 {
            // On a horizontal edge (or at a sample).
            let (x, y) = (fx as usize, fy as usize);
            candidates.push((x, y, true, p.x - fx));
            if p.x == fx && x > 0 {
                candidates.push((x - 1, y, true, 1.0));
            }
        }
        if p.x == fx && fx >= 0.0 && fy >= 0.0 {
            let (x, y) = (fx as usize, fy as usize);
            candidates.push((x, y, false, p.y - fy));
            if p.y == fy && y > 0 {
                candidates.push((x, y - 1, false, 1.0));
            }
        }
        candidates.into_iter().find_map(|(x, y, horizontal, t)| {
            let (x1, y1) = if horizontal { (x + 1, y) } else { (x, y + 1) };
            if x1 >= w || y1 >= h {
                return None;
            }
            let v0 = values[y * w + x];
            let v1 = values[y1 * w + x1];
            let crosses = (v0 >= level) != (v1 >= level);
            let interp = v0 + t * (v1 - v0);
            (crosses && (interp - level).abs() <= 1e-12).then_some((x, y, horizontal))
        })
    }

    /// The cells (x, y) having the edge as one of their sides.
    fn cells_of(e: (usize, usize, bool), w: usize, h: usize) -> Vec<(usize, usize)> {
        let (x, y, horizontal) = e;
        let mut out = Vec::new();
        if horizontal {
            if y + 1 < h {
                out.push((x, y));
            }
            if y > 0 {
                out.push((x, y - 1));
            }
        } else {
            if x + 1 < w {
                out.push((x, y));
            }
            if x > 0 {
                out.push((x - 1, y));
            }
        }
        out
    }

    fn on_border(e: (usize, usize, bool), w: usize, h: usize) -> bool {
        let (x, y, horizontal) = e;
        if horizontal {
            y == 0 || y == h - 1
        } else {
            x == 0 || x == w - 1
        }
    }

    /// Full structural check of the result of `iso_contours` on a grid without samples
    /// exactly at `level`.
    fn check_structure(values: &[f64], w: usize, h: usize, level: f64, contours: &[Contour]) {
        let mut seen = std::collections::HashSet::new();
        for c in contours {
            assert!(c.points.len() >= 2);
            let edges: Vec<_> = c
                .points
                .iter()
                .map(|&p| {
                    let e = edge_of(values, w, h, level, p);
                    assert!(e.is_some(), "point {p:?} is not on a crossing edge");
                    e.unwrap_or((0, 0, true))
                })
                .collect();
            for e in &edges {
                assert!(seen.insert(*e), "edge {e:?} used twice");
            }
            let n = edges.len();
            let steps = if c.closed { n } else { n - 1 };
            for i in 0..steps {
                let a = cells_of(edges[i], w, h);
                let b = cells_of(edges[(i + 1) % n], w, h);
                assert!(
                    a.iter().any(|cell| b.contains(cell)),
                    "consecutive points not in one cell"
                );
            }
            if !c.closed {
                assert!(on_border(edges[0], w, h));
                assert!(on_border(edges[n - 1], w, h));
            }
        }
        // Every crossing edge is used.
        let mut crossing = 0;
        for y in 0..h {
            for x in 0..w {
                let hi = values[y * w + x] >= level;
                if x + 1 < w && hi != (values[y * w + x + 1] >= level) {
                    crossing += 1;
                }
                if y + 1 < h && hi != (values[(y + 1) * w + x] >= level) {
                    crossing += 1;
                }
            }
        }
        assert_eq!(seen.len(), crossing);
    }

    /// Largest distance from the circle of radius `r` about `c` of the contour points.
    fn worst_radial_error(contour: &Contour, c: Point2<f64>, r: f64) -> f64 {
        contour
            .points
            .iter()
            .map(|p| ((p - c).norm() - r).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn blurred_disc_gives_one_circle() {
        let (w, h) = (20, 18);
        let c = Point2::new(9.37, 8.71);
        let r = 5.0;
        let values = radial(w, h, c, r, 0.5);
        let origin = Point2::new(100.0, 200.0);
        let contours = iso_contours(&values, w, h, 0.5, origin);
        assert_eq!(contours.len(), 1);
        let contour = &contours[0];
        assert!(contour.closed);
        assert!(contour.points.len() > 20);
        let centre = Point2::new(c.x + origin.x, c.y + origin.y);
        let worst = worst_radial_error(contour, centre, r);
        // Linear interpolation of the logistic edge of width 0.5 px is off by up to 0.029 px
        // along a radial edge, and the circle's curvature adds up to 1 / (8 r) = 0.025 px on
        // edges that cut it at a slant: the 0.02 px goal holds on average, not everywhere.
        println!("disc r = 5, edge width 0.5 px: worst radial error {worst:.4} px");
        assert!(worst < 0.03, "worst radial error {worst}");
        let mean = contour
            .points
            .iter()
            .map(|p| ((p - centre).norm() - r).abs())
            .sum::<f64>()
            / contour.points.len() as f64;
        assert!(mean < 0.02, "mean radial error {mean}");
        // Bright blob: positive shoelace sum (high region on the left in the x/y frame).
        let local: Vec<_> = contour.points.iter().map(|p| p - origin.coords).collect();
        let area = 0.5 * shoelace(&local);
        assert!(
            (area - std::f64::consts::PI * r * r).abs() < 1.0,
            "area {area}"
        );
        check_structure(
            &values,
            w,
            h,
            0.5,
            &iso_contours(&values, w, h, 0.5, Point2::origin()),
        );
    }

    #[test]
    fn soft_discs_are_within_the_curvature_bound() {
        // Edge width 1 px: the interpolation bias along an edge is below 0.008 px, what is left
        // is the chord-versus-arc bias of linear interpolation, at most 1 / (8 r).
        for (r, c) in [
            (5.0, Point2::new(9.37, 8.71)),
            (7.0, Point2::new(10.52, 9.13)),
            (10.0, Point2::new(12.2, 12.9)),
        ] {
            let (w, h) = (26, 26);
            let contours = iso_contours(&radial(w, h, c, r, 1.0), w, h, 0.5, Point2::origin());
            assert_eq!(contours.len(), 1);
            assert!(contours[0].closed);
            let worst = worst_radial_error(&contours[0], c, r);
            println!("disc r = {r}, edge width 1 px: worst radial error {worst:.4} px");
            assert!(
                worst < 1.0 / (8.0 * r) + 0.002,
                "r = {r}: worst radial error {worst}"
            );
        }
    }

    #[test]
    fn dark_hole_runs_the_other_way() {
        let (w, h) = (16, 16);
        let values: Vec<f64> = radial(w, h, Point2::new(7.6, 7.2), 4.0, 0.7)
            .into_iter()
            .map(|v| 1.0 - v)
            .collect();
        let contours = iso_contours(&values, w, h, 0.5, Point2::origin());
        assert_eq!(contours.len(), 1);
        assert!(contours[0].closed);
        assert!(shoelace(&contours[0].points) < 0.0);
    }

    #[test]
    fn saddle_two_by_two() {
        let values = [1.0, 0.0, 0.0, 1.0];
        // Mean 0.5 >= 0.5: high corners connected, the low corners (1, 0) and (0, 1) cut off.
        let c = iso_contours(&values, 2, 2, 0.5, Point2::origin());
        assert_eq!(c.len(), 2);
        let mut got: Vec<_> = c.iter().map(|c| (c.closed, c.points.clone())).collect();
        got.sort_by(|a, b| a.1[0].y.total_cmp(&b.1[0].y));
        assert_eq!(
            got,
            vec![
                (false, vec![Point2::new(0.5, 0.0), Point2::new(1.0, 0.5)]),
                (false, vec![Point2::new(0.5, 1.0), Point2::new(0.0, 0.5)]),
            ]
        );
        // Mean 0.5 < 0.6: low corners connected, the high corners cut off.
        let c = iso_contours(&values, 2, 2, 0.6, Point2::origin());
        assert_eq!(c.len(), 2);
        for contour in &c {
            assert!(!contour.closed);
            let mid = (contour.points[0].coords + contour.points[1].coords) * 0.5;
            let d00 = mid.norm();
            let d11 = (mid - nalgebra::Vector2::new(1.0, 1.0)).norm();
            assert!(d00.min(d11) < 0.3, "segment does not cut off a high corner");
        }
    }

    #[test]
    fn saddle_joins_or_splits_two_blobs() {
        #[rustfmt::skip]
        let values = [
            0.0, 0.0, 0.0, 0.0,
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 0.0,
        ];
        let joined = iso_contours(&values, 4, 4, 0.5, Point2::origin());
        assert_eq!(joined.len(), 1);
        assert!(joined[0].closed);
        assert_eq!(joined[0].points.len(), 8);
        assert!(shoelace(&joined[0].points) > 0.0);
        check_structure(&values, 4, 4, 0.5, &joined);
        let split = iso_contours(&values, 4, 4, 0.6, Point2::origin());
        assert_eq!(split.len(), 2);
        for c in &split {
            assert!(c.closed);
            assert_eq!(c.points.len(), 4);
            assert!(shoelace(&c.points) > 0.0);
        }
        check_structure(&values, 4, 4, 0.6, &split);
    }

    #[test]
    fn blob_on_border_gives_open_contour() {
        let (w, h) = (16, 12);
        // Centre left of the window: the circle leaves through the left border.
        let c = Point2::new(1.3, 5.6);
        let values = radial(w, h, c, 4.0, 0.7);
        let contours = iso_contours(&values, w, h, 0.5, Point2::new(10.0, 20.0));
        assert_eq!(contours.len(), 1);
        let contour = &contours[0];
        assert!(!contour.closed);
        let first = contour.points[0];
        let last = contour.points[contour.points.len() - 1];
        assert!((first.x - 10.0).abs() < 1e-12 && (last.x - 10.0).abs() < 1e-12);
        // High region on the left in the (x, y) frame: along the right-hand arc of the circle
        // the line runs towards +y.
        assert!(first.y < last.y);
        for p in &contour.points {
            let d = (p - Point2::new(c.x + 10.0, c.y + 20.0)).norm();
            assert!((d - 4.0).abs() < 0.02, "radius {d}");
        }
        check_structure(
            &values,
            w,
            h,
            0.5,
            &iso_contours(&values, w, h, 0.5, Point2::origin()),
        );
    }

    #[test]
    fn constant_and_tiny_inputs_give_nothing() {
        let v = vec![0.3; 25];
        assert!(iso_contours(&v, 5, 5, 0.5, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 5, 5, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 5, 5, 0.1, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 25, 1, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 1, 25, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 0, 0, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&[], 0, 5, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 4, 5, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, usize::MAX, 2, 0.3, Point2::origin()).is_empty());
        assert!(iso_contours(&v, 5, 5, f64::NAN, Point2::origin()).is_empty());
    }

    #[test]
    fn checkerboard_does_not_panic() {
        for (w, h) in [(2, 2), (7, 5), (12, 13)] {
            let values: Vec<f64> = (0..w * h).map(|i| ((i % w + i / w) % 2) as f64).collect();
            for level in [0.25, 0.5, 0.75] {
                let c = iso_contours(&values, w, h, level, Point2::origin());
                assert!(!c.is_empty());
                check_structure(&values, w, h, level, &c);
            }
        }
    }

    #[test]
    fn non_finite_samples_do_not_panic() {
        let (w, h) = (9, 7);
        let mut values = radial(w, h, Point2::new(4.2, 3.1), 2.5, 0.6);
        values[3] = f64::NAN;
        values[20] = f64::INFINITY;
        values[31] = f64::NEG_INFINITY;
        values[40] = f64::NAN;
        for level in [0.5, f64::INFINITY, f64::NEG_INFINITY, 0.0] {
            for c in iso_contours(&values, w, h, level, Point2::origin()) {
                assert!(c.points.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
            }
        }
        let all_nan = vec![f64::NAN; 16];
        assert!(iso_contours(&all_nan, 4, 4, 0.5, Point2::origin()).is_empty());
    }

    #[test]
    fn samples_exactly_at_level_are_merged() {
        // A single sample exactly at the level among low ones: all four crossings coincide
        // with the sample, the contour shrinks to a point and is dropped.
        let mut values = vec![0.0; 9];
        values[4] = 0.5;
        assert!(iso_contours(&values, 3, 3, 0.5, Point2::origin()).is_empty());
        // A plateau at the level: no consecutive duplicates.
        #[rustfmt::skip]
        let values = [
            0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.5, 0.5, 0.5, 0.0,
            0.0, 0.5, 1.0, 0.5, 0.0,
            0.0, 0.5, 0.5, 0.5, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0,
        ];
        let c = iso_contours(&values, 5, 5, 0.5, Point2::origin());
        assert_eq!(c.len(), 1);
        assert!(c[0].closed);
        let n = c[0].points.len();
        for i in 0..n {
            assert_ne!(c[0].points[i], c[0].points[(i + 1) % n]);
        }
        assert_eq!(n, 8);
    }

    #[test]
    fn timing_40x40() {
        let (w, h) = (40, 40);
        let values = radial(w, h, Point2::new(19.6, 20.3), 10.0, 1.0);
        let origin = Point2::new(500.0, 300.0);
        let reps = 20_000;
        let mut total_points = 0;
        let start = std::time::Instant::now();
        for _ in 0..reps {
            let c = iso_contours(std::hint::black_box(&values), w, h, 0.5, origin);
            total_points += c.iter().map(|c| c.points.len()).sum::<usize>();
        }
        let per_call = start.elapsed() / reps;
        println!(
            "iso_contours 40x40 (one disc r = 10, {} points): {per_call:?} per call",
            total_points / reps as usize
        );
        // Same window without any contour (empty scan).
        let flat = vec![0.0; w * h];
        let start = std::time::Instant::now();
        for _ in 0..reps {
            std::hint::black_box(iso_contours(std::hint::black_box(&flat), w, h, 0.5, origin));
        }
        println!(
            "iso_contours 40x40 (no contour): {:?} per call",
            start.elapsed() / reps
        );
    }

    /// Both paths of [`trace_contours`] on one block: (fast or general, general).
    #[allow(clippy::type_complexity)]
    fn both_paths(
        values: &[f64],
        place: Placement,
        level: f64,
    ) -> (Vec<(Vec<Point2<f64>>, bool)>, Vec<(Vec<Point2<f64>>, bool)>) {
        let mut fast = Vec::new();
        let mut scratch = ContourScratch::default();
        trace_contours(values, place, level, &mut scratch, |p, c| {
            fast.push((p.to_vec(), c))
        });
        let mut general = Vec::new();
        let start = place.start(values.len()).unwrap_or(0);
        trace_block(&values[start..], place, level, &mut scratch, |p, c| {
            general.push((p.to_vec(), c))
        });
        (fast, general)
    }

    proptest! {
        /// The one-pixel-spot fast path gives the general tracer's points bit for bit,
        /// including samples at the level and infinite ones (the regression guard of
        /// [`Tracer::trace_diamond`]).
        #[test]
        fn lone_centre_matches_the_general_tracer(
            around in proptest::collection::vec(
                prop_oneof![-5.0..0.5f64, Just(0.0), Just(f64::NAN), Just(f64::NEG_INFINITY)], 8),
            centre in prop_oneof![0.5..200.0f64, Just(0.5), Just(f64::INFINITY)],
            pad in 0usize..3,
            at in (0usize..3, 0usize..3),
            origin in (-50.0..2000.0f64, -50.0..2000.0f64),
        ) {
            let level = 0.5;
            let stride = 3 + pad + at.0;
            let rows = 3 + at.1 + 1;
            let mut values = vec![0.0; stride * rows];
            let mut k = 0;
            for yy in 0..3 {
                for xx in 0..3 {
                    let v = if (xx, yy) == (1, 1) { centre } else { k += 1; around[k - 1] };
                    values[(at.1 + yy) * stride + at.0 + xx] = v;
                }
            }
            let place = Placement {
                width: 3,
                height: 3,
                stride,
                offset: [at.0, at.1],
                origin: Point2::new(origin.0, origin.1),
            };
            let start = place.start(values.len()).unwrap_or(0);
            prop_assert!(lone_centre(&values[start..], stride, level));
            let (fast, general) = both_paths(&values, place, level);
            prop_assert_eq!(format!("{fast:?}"), format!("{general:?}"));
        }
    }

    fn grid() -> impl Strategy<Value = (usize, usize, Vec<f64>)> {
        (2usize..12, 2usize..12).prop_flat_map(|(w, h)| {
            (
                Just(w),
                Just(h),
                proptest::collection::vec(0.0..=1.0f64, w * h),
            )
        })
    }

    proptest! {
        #[test]
        fn points_lie_on_crossing_edges((w, h, values) in grid(), level in 0.0..=1.0f64) {
            let contours = iso_contours(&values, w, h, level, Point2::origin());
            for c in &contours {
                for &p in &c.points {
                    prop_assert!(edge_of(&values, w, h, level, p).is_some(), "{:?}", p);
                }
            }
            if values.iter().all(|&v| v != level) {
                check_structure(&values, w, h, level, &contours);
            }
        }

        #[test]
        fn wide_grids_cross_word_boundaries(
            (w, h, values) in (60usize..140, 2usize..5).prop_flat_map(|(w, h)| {
                (Just(w), Just(h), proptest::collection::vec(0.0..=1.0f64, w * h))
            }),
            level in 0.2..=0.8f64,
        ) {
            let contours = iso_contours(&values, w, h, level, Point2::origin());
            if values.iter().all(|&v| v != level) {
                check_structure(&values, w, h, level, &contours);
            }
        }

        #[test]
        fn quantised_values_stay_on_edges(
            (w, h, values) in grid(),
            level in prop_oneof![Just(0.25), Just(0.5), Just(0.75)],
        ) {
            let values: Vec<f64> = values.iter().map(|v| (v * 4.0).round() / 4.0).collect();
            let contours = iso_contours(&values, w, h, level, Point2::new(3.0, -2.0));
            for c in &contours {
                prop_assert!(c.points.len() >= 2);
                for (i, &p) in c.points.iter().enumerate() {
                    let local = Point2::new(p.x - 3.0, p.y + 2.0);
                    prop_assert!(edge_of(&values, w, h, level, local).is_some(), "{:?}", p);
                    if i > 0 {
                        prop_assert_ne!(p, c.points[i - 1]);
                    }
                }
            }
        }
    }
}
