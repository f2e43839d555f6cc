//! Regular grids (circle grids, dot grids, symmetric or asymmetric): identification
//! through the lattice, in time linear in the number of spots.
//!
//! 1. The layout's lattice: two shortest independent difference vectors `e1, e2` and
//!    integer coordinates of every LED (an asymmetric circle grid is the lattice spanned
//!    by its diagonals).
//! 2. The spots' lattice: from a spot near the middle, its two nearest non-parallel
//!    neighbours give the first cells; the grid then grows cell by cell, each neighbour
//!    cell predicted by an affine fit to the assigned cells around it (so perspective and
//!    lens distortion only have to be locally affine) and taken if a spot lies within a
//!    third of the local spacing.
//! 3. Lattice coordinates of spots and LEDs are related by an integer unimodular matrix
//!    (entries -1..=1) and an integer offset; every plausible pair is counted with a hash
//!    of the layout's cells, and the best few become candidate assignments for the
//!    verification (which also sees a grid shifted by one row as a rival).
//!
//! Like OpenCV's `findCirclesGrid`, but partial views are allowed and the answer is
//! verified.

use std::collections::{HashMap, VecDeque};

use nalgebra::{Matrix2, Point2, Vector2};

use super::spatial::{Grid, median_spacing, nearest_distances};
use super::{Match, Observation};

/// Layouts with at least this many points on a lattice go through it.
pub(crate) const MIN_POINTS: usize = 12;
/// Candidate (matrix, offset) pairs handed to the verification.
const CANDIDATES: usize = 12;
/// Cells a grown spot lattice may extend beyond the layout's box (stray cells).
const SLACK: i64 = 3;
/// A cell is taken if a spot lies within this fraction of the local spacing.
const CAPTURE: f64 = 0.33;

/// A layout on a lattice: `position = origin + i e1 + j e2` for integer `(i, j)`.
#[derive(Debug, Clone)]
pub(crate) struct Lattice {
    /// Integer coordinates of each LED.
    cells: Vec<(i64, i64)>,
    /// LED index by cell.
    by_cell: HashMap<(i64, i64), usize>,
}

impl Lattice {
    /// The lattice of `pts`, if they lie on one (to 1e-6 of the spacing).
    pub(crate) fn of(pts: &[Point2<f64>]) -> Option<Self> {
        if pts.len() < MIN_POINTS {
            return None;
        }
        let spacing = nearest_distances(pts, 1)
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        if !(spacing > 0.0) {
            return None;
        }
        let g = Grid::new(pts, spacing);
        // The shortest difference vectors around a point in the middle of the layout.
        let mid = {
            let c = pts.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / pts.len() as f64;
            (0..pts.len()).min_by(|&a, &b| {
                (pts[a].coords - c)
                    .norm()
                    .total_cmp(&(pts[b].coords - c).norm())
            })?
        };
        let near = g.nearest_k(mid, 8, 3.0 * spacing);
        let e1 = near.first().map(|&j| pts[j] - pts[mid])?;
        let e2 = near
            .iter()
            .map(|&j| pts[j] - pts[mid])
            .find(|v| (e1.perp(v) / (e1.norm() * v.norm())).abs() > 0.2)?;
        let basis = Matrix2::from_columns(&[e1, e2]);
        let inv = basis.try_inverse()?;
        let o = pts[mid];
        let mut cells = Vec::with_capacity(pts.len());
        let mut by_cell = HashMap::with_capacity(pts.len());
        for (k, p) in pts.iter().enumerate() {
            let c = inv * (p - o);
            let (i, j) = (c.x.round(), c.y.round());
            if (basis * Vector2::new(i, j) - (p - o)).norm() > 1e-6 * spacing {
                return None;
            }
            // Integers well inside i64 (the layout is finite and validated).
            let cell = (i as i64, j as i64);
            if by_cell.insert(cell, k).is_some() {
                return None;
            }
            cells.push(cell);
        }
        Some(Self { cells, by_cell })
    }
}

/// Spots with lattice coordinates, grown from one spot.
fn grow_spot_lattice(pts: &[Point2<f64>], grid: &Grid, seed: usize) -> HashMap<(i64, i64), usize> {
    let mut cell_of: HashMap<(i64, i64), usize> = HashMap::new();
    let near = grid.nearest_k(seed, 8, f64::INFINITY);
    let Some(u) = near.first().map(|&j| pts[j] - pts[seed]) else {
        return cell_of;
    };
    let Some(v) = near
        .iter()
        .map(|&j| pts[j] - pts[seed])
        .find(|v| (u.perp(v) / (u.norm() * v.norm())).abs() > 0.5)
    else {
        return cell_of;
    };
    let mut taken = vec![false; pts.len()];
    cell_of.insert((0, 0), seed);
    taken[seed] = true;
    // The two neighbours that define the basis are the first cells (so that the affine
    // fits never start from a single row).
    for (cell, d) in [((1, 0), u), ((0, 1), v)] {
        if let (Some((s, _)), _) = grid.two_nearest(&(pts[seed] + d), 1e-9 * d.norm())
            && !taken[s]
        {
            taken[s] = true;
            cell_of.insert(cell, s);
        }
    }
    let mut queue: VecDeque<(i64, i64)> = cell_of.keys().copied().collect();
    let steps = [(1, 0), (-1, 0), (0, 1), (0, -1)];
    while let Some((ci, cj)) = queue.pop_front() {
        for (di, dj) in steps {
            let target = (ci + di, cj + dj);
            if cell_of.contains_key(&target) {
                continue;
            }
            let Some((pred, local)) = predict(target, &cell_of, pts, (u, v)) else {
                continue;
            };
            let (best, second) = grid.two_nearest(&pred, CAPTURE * local);
            let Some((s, d)) = best else { continue };
            // Unambiguous and free: the nearest spot clearly nearer than the next.
            if taken[s] || second.is_some_and(|(_, d2)| d2 < 2.0 * d.max(0.05 * local)) {
                continue;
            }
            taken[s] = true;
            cell_of.insert(target, s);
            queue.push_back(target);
        }
    }
    cell_of
}

/// The image position of `target` from an affine fit to the assigned cells within two
/// steps (the seed basis when fewer than three), and the local spacing.
fn predict(
    target: (i64, i64),
    cell_of: &HashMap<(i64, i64), usize>,
    pts: &[Point2<f64>],
    (u, v): (Vector2<f64>, Vector2<f64>),
) -> Option<(Point2<f64>, f64)> {
    let mut near: Vec<((f64, f64), Point2<f64>)> = Vec::new();
    for di in -2..=2i64 {
        for dj in -2..=2i64 {
            if let Some(&s) = cell_of.get(&(target.0 + di, target.1 + dj)) {
                near.push((((target.0 + di) as f64, (target.1 + dj) as f64), pts[s]));
            }
        }
    }
    let t = (target.0 as f64, target.1 as f64);
    // Too few cells, or all on a line: step from the nearest assigned cell with the
    // seed's basis.
    let from_nearest = || {
        let ((i, j), p) = *near.iter().min_by(|a, b| {
            let da = (a.0.0 - t.0).abs() + (a.0.1 - t.1).abs();
            let db = (b.0.0 - t.0).abs() + (b.0.1 - t.1).abs();
            da.total_cmp(&db)
        })?;
        Some((p + u * (t.0 - i) + v * (t.1 - j), u.norm().min(v.norm())))
    };
    if near.len() < 3 {
        return from_nearest();
    }
    // Least squares p = A (i, j) + b about the target.
    let (mut ata, mut atx, mut aty) = (
        nalgebra::Matrix3::zeros(),
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::zeros(),
    );
    for ((i, j), p) in &near {
        let r = nalgebra::Vector3::new(i - t.0, j - t.1, 1.0);
        ata += r * r.transpose();
        atx += r * p.x;
        aty += r * p.y;
    }
    let Some(inv) = ata.try_inverse() else {
        return from_nearest();
    };
    let (cx, cy) = (inv * atx, inv * aty);
    let a = Matrix2::new(cx[0], cx[1], cy[0], cy[1]);
    let local = a.column(0).norm().min(a.column(1).norm());
    if !(local > 0.0) || a.determinant().abs() < 1e-3 * local * local {
        return from_nearest();
    }
    Some((Point2::new(cx[2], cy[2]), local))
}

/// Candidate assignments of a lattice layout.
pub(crate) fn candidates(lat: &Lattice, obs: &[Observation]) -> (Vec<Vec<Match>>, usize) {
    // A grid's discs are alike: specks of dirt, much smaller, would only mislead the
    // lattice's growth (its first neighbours). They stay clutter for the verification.
    let keep = alike(obs);
    let pts: Vec<Point2<f64>> = keep.iter().map(|&i| obs[i].position).collect();
    if pts.len() < 4 {
        return (Vec::new(), 0);
    }
    let grid = Grid::new(&pts, median_spacing(&pts));
    // Seeds: the spot nearest the spots' median, and a few more around it, so that a
    // stray seed does not decide alone.
    let med = {
        let mut xs: Vec<f64> = pts.iter().map(|p| p.x).collect();
        let mut ys: Vec<f64> = pts.iter().map(|p| p.y).collect();
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        Point2::new(xs[xs.len() / 2], ys[ys.len() / 2])
    };
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| (pts[a] - med).norm().total_cmp(&(pts[b] - med).norm()));
    let mut out: Vec<(usize, Vec<Match>)> = Vec::new();
    // Each seed tries every matrix and its offsets: a few thousand tests at most.
    let mut tests = 0usize;
    for &seed in order.iter().take(5) {
        let cells = grow_spot_lattice(&pts, &grid, seed);
        if cells.len() < 4 {
            continue;
        }
        let (found, n) = assignments(lat, &cells);
        tests += n;
        out.extend(found);
    }
    out.sort_by_key(|a| std::cmp::Reverse(a.0));
    out.truncate(CANDIDATES * 5);
    let back = |mut m: Vec<Match>| {
        for x in &mut m {
            x.spot = keep[x.spot];
        }
        m
    };
    (out.into_iter().map(|(_, m)| back(m)).collect(), tests)
}

/// The observations of a size like the larger ones (radius within a factor of 2 of the
/// 90th percentile), all of them when radii are unknown.
fn alike(obs: &[Observation]) -> Vec<usize> {
    let mut r: Vec<f64> = obs.iter().filter_map(|o| o.radius).collect();
    if r.len() < obs.len() / 2 || r.is_empty() {
        return (0..obs.len()).collect();
    }
    r.sort_by(f64::total_cmp);
    let p90 = r[(9 * r.len() / 10).min(r.len() - 1)];
    (0..obs.len())
        .filter(|&i| {
            obs[i]
                .radius
                .is_none_or(|x| x >= 0.5 * p90 && x <= 2.0 * p90)
        })
        .collect()
}

/// The best (matrix, offset) assignments of spot cells to layout cells, by count.
fn assignments(
    lat: &Lattice,
    cells: &HashMap<(i64, i64), usize>,
) -> (Vec<(usize, Vec<Match>)>, usize) {
    let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
    for &(i, j) in &lat.cells {
        lo = (lo.0.min(i), lo.1.min(j));
        hi = (hi.0.max(i), hi.1.max(j));
    }
    let mut found: Vec<(usize, Vec<Match>)> = Vec::new();
    let mut tests = 0;
    for m in unimodular() {
        let mapped: Vec<((i64, i64), usize)> = cells
            .iter()
            .map(|(&(i, j), &s)| ((m[0] * i + m[1] * j, m[2] * i + m[3] * j), s))
            .collect();
        let (mut mlo, mut mhi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
        for &((i, j), _) in &mapped {
            mlo = (mlo.0.min(i), mlo.1.min(j));
            mhi = (mhi.0.max(i), mhi.1.max(j));
        }
        // A view of the grid is no larger than the grid (a few stray cells aside): a
        // matrix that stretches the spots' box beyond the layout's is not a candidate.
        if (mhi.0 - mlo.0) > (hi.0 - lo.0) + SLACK || (mhi.1 - mlo.1) > (hi.1 - lo.1) + SLACK {
            continue;
        }
        // Offsets that keep the mapped box within the layout's (with the slack).
        let range = |l: i64, h: i64, ml: i64, mh: i64| (l - ml - SLACK, h - mh + SLACK);
        let (ti0, ti1) = range(lo.0, hi.0, mlo.0, mhi.0);
        let (tj0, tj1) = range(lo.1, hi.1, mlo.1, mhi.1);
        let mut best: Vec<(usize, (i64, i64))> = Vec::new();
        for ti in ti0..=ti1 {
            for tj in tj0..=tj1 {
                tests += 1;
                let count = mapped
                    .iter()
                    .filter(|((i, j), _)| lat.by_cell.contains_key(&(i + ti, j + tj)))
                    .count();
                if count >= 4 {
                    best.push((count, (ti, tj)));
                }
            }
        }
        best.sort_by_key(|a| std::cmp::Reverse(a.0));
        for &(count, (ti, tj)) in best.iter().take(3) {
            let mut ms: Vec<Match> = mapped
                .iter()
                .filter_map(|((i, j), s)| {
                    lat.by_cell
                        .get(&(i + ti, j + tj))
                        .map(|&led| Match { led, spot: *s })
                })
                .collect();
            ms.sort_unstable();
            found.push((count, ms));
        }
    }
    found.sort_by_key(|a| std::cmp::Reverse(a.0));
    found.truncate(CANDIDATES);
    (found, tests)
}

/// Integer 2x2 matrices `[a, b, c, d]` with entries in -1..=1 and determinant +-1.
fn unimodular() -> Vec<[i64; 4]> {
    let mut out = Vec::new();
    for a in -1..=1_i64 {
        for b in -1..=1 {
            for c in -1..=1 {
                for d in -1..=1 {
                    if (a * d - b * c).abs() == 1 {
                        out.push([a, b, c, d]);
                    }
                }
            }
        }
    }
    out
}
