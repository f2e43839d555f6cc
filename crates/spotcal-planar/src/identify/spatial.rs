//! A uniform bucket grid over 2-D points: neighbours within a radius in time
//! proportional to the points found, so that identification stays linear in the number
//! of spots.

use nalgebra::Point2;

/// Points bucketed into square cells.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin: Point2<f64>,
    cell: f64,
    cols: usize,
    rows: usize,
    /// Start of each cell's run in `order` (`cols * rows + 1` entries).
    start: Vec<usize>,
    /// Point indices, grouped by cell.
    order: Vec<usize>,
    points: Vec<Point2<f64>>,
}

/// A point index with its distance from the query.
pub(crate) type Hit = Option<(usize, f64)>;

/// Cells per axis at most: the grid's memory stays bounded whatever the spread.
const MAX_CELLS_PER_AXIS: usize = 2048;

impl Grid {
    /// Bucket `points` (finite) into cells of about `cell` (> 0); a cell grows if the
    /// points spread over more than `MAX_CELLS_PER_AXIS` cells.
    pub(crate) fn new(points: &[Point2<f64>], cell: f64) -> Self {
        let (mut lo, mut hi) = (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in points {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if points.is_empty() {
            lo = Point2::origin();
            hi = Point2::origin();
        }
        let span = (hi.x - lo.x).max(hi.y - lo.y);
        let cell = cell
            .max(span / MAX_CELLS_PER_AXIS as f64)
            .max(f64::MIN_POSITIVE);
        // Both are at most MAX_CELLS_PER_AXIS + 1 by the choice of `cell`.
        let cols = ((hi.x - lo.x) / cell) as usize + 1;
        let rows = ((hi.y - lo.y) / cell) as usize + 1;
        let key = |p: &Point2<f64>| {
            let cx = (((p.x - lo.x) / cell) as usize).min(cols - 1);
            let cy = (((p.y - lo.y) / cell) as usize).min(rows - 1);
            cy * cols + cx
        };
        let mut count = vec![0usize; cols * rows + 1];
        for p in points {
            count[key(p) + 1] += 1;
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut order = vec![0; points.len()];
        for (i, p) in points.iter().enumerate() {
            let k = key(p);
            order[fill[k]] = i;
            fill[k] += 1;
        }
        Self {
            origin: lo,
            cell,
            cols,
            rows,
            start,
            order,
            points: points.to_vec(),
        }
    }

    /// Calls `f(index, distance)` for every point within `radius` of `q`.
    pub(crate) fn within(&self, q: &Point2<f64>, radius: f64, mut f: impl FnMut(usize, f64)) {
        if !(radius >= 0.0) || self.points.is_empty() {
            return;
        }
        let range = |v: f64, o: f64, n: usize| {
            let lo = ((v - radius - o) / self.cell).floor();
            let hi = ((v + radius - o) / self.cell).floor();
            if hi < 0.0 || lo > (n - 1) as f64 {
                return None;
            }
            // Clamped to [0, n - 1] first: the casts are exact.
            Some((lo.max(0.0) as usize, hi.min((n - 1) as f64) as usize))
        };
        let (Some((x0, x1)), Some((y0, y1))) = (
            range(q.x, self.origin.x, self.cols),
            range(q.y, self.origin.y, self.rows),
        ) else {
            return;
        };
        for cy in y0..=y1 {
            let row = cy * self.cols;
            for &i in &self.order[self.start[row + x0]..self.start[row + x1 + 1]] {
                let d = (self.points[i] - q).norm();
                if d <= radius {
                    f(i, d);
                }
            }
        }
    }

    /// The nearest and second-nearest point within `radius` of `q`, as
    /// `(index, distance)`.
    pub(crate) fn two_nearest(&self, q: &Point2<f64>, radius: f64) -> (Hit, Hit) {
        let (mut a, mut b): (Hit, Hit) = (None, None);
        self.within(q, radius, |i, d| {
            if a.is_none_or(|(_, da)| d < da) {
                b = a;
                a = Some((i, d));
            } else if b.is_none_or(|(_, db)| d < db) {
                b = Some((i, d));
            }
        });
        (a, b)
    }

    /// Up to `k` nearest points to point `i` (itself excluded), nearest first, searched
    /// within `radius`.
    pub(crate) fn nearest_k(&self, i: usize, k: usize, radius: f64) -> Vec<usize> {
        let q = self.points[i];
        let mut found: Vec<(f64, usize)> = Vec::new();
        self.within(&q, radius, |j, d| {
            if j != i {
                found.push((d, j));
            }
        });
        found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        found.truncate(k);
        found.into_iter().map(|(_, j)| j).collect()
    }
}

/// The distance of each point of `pts` (every `step`-th) to its nearest other point,
/// through a grid of about one point per cell.
pub(crate) fn nearest_distances(pts: &[Point2<f64>], step: usize) -> Vec<f64> {
    if pts.len() < 2 {
        return Vec::new();
    }
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let span = (hi.x - lo.x).max(hi.y - lo.y);
    let coarse = (span / (pts.len() as f64).sqrt()).max(f64::MIN_POSITIVE);
    let g = Grid::new(pts, coarse);
    (0..pts.len())
        .step_by(step.max(1))
        .filter_map(|i| {
            // Widen the search until a neighbour is found (at most the whole span).
            let mut r = coarse;
            loop {
                if let Some(&j) = g.nearest_k(i, 1, r).first() {
                    return Some((pts[j] - pts[i]).norm());
                }
                if r > 2.0 * span {
                    return None;
                }
                r *= 2.0;
            }
        })
        .collect()
}

/// The median nearest-neighbour distance of `pts` (a sample of about 200 points), or 1
/// without two points.
pub(crate) fn median_spacing(pts: &[Point2<f64>]) -> f64 {
    let mut d = nearest_distances(pts, (pts.len() / 200).max(1));
    if d.is_empty() {
        return 1.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2].max(1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_match_brute_force() {
        let pts: Vec<Point2<f64>> = (0..400)
            .map(|i| {
                let t = i as f64;
                Point2::new((t * 7.31).sin() * 100.0, (t * 3.17).cos() * 60.0)
            })
            .collect();
        let g = Grid::new(&pts, 10.0);
        for (qi, q) in pts.iter().enumerate().step_by(7) {
            for r in [0.0, 3.0, 25.0, 500.0] {
                let mut got = Vec::new();
                g.within(q, r, |i, _| got.push(i));
                got.sort_unstable();
                let want: Vec<usize> = (0..pts.len())
                    .filter(|&j| (pts[j] - q).norm() <= r)
                    .collect();
                assert_eq!(got, want, "query {qi} radius {r}");
            }
            let near = g.nearest_k(qi, 5, 1e9);
            let mut brute: Vec<(f64, usize)> = (0..pts.len())
                .filter(|&j| j != qi)
                .map(|j| ((pts[j] - q).norm(), j))
                .collect();
            brute.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            assert_eq!(near, brute[..5].iter().map(|x| x.1).collect::<Vec<_>>());
        }
        let empty = Grid::new(&[], 1.0);
        assert!(empty.two_nearest(&Point2::origin(), 10.0).0.is_none());
    }
}
