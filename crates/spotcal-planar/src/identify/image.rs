//! Hypotheses in the image (calibration, the view unknown): affine maps from ordered
//! triples of neighbouring LEDs to triples of neighbouring spots, the best few grown by
//! refitting the view model and re-matching.

use nalgebra::{Matrix2, Point2};

use super::model::{ViewModel, fit};
use super::spatial::{Grid, median_spacing};
use super::{IdentifyConfig, Match, Observation, match_predictions};

/// Seeds grown per identification.
const SEEDS: usize = 48;
/// Neighbours per spot / per LED whose triples seed hypotheses.
const SPOT_NEIGHBOURS: usize = 6;
const LED_NEIGHBOURS: usize = 4;
/// Spots considered at most (the nearest to the spots' median): bounds the search on
/// frames full of strays; the verification refuses what it then cannot resolve.
const MAX_SPOTS: usize = 400;
/// Largest singular-value ratio of a seed's affine map (tilts up to ~75 degrees).
const MAX_ANISOTROPY: f64 = 4.0;
/// Matching radius as a fraction of the local predicted LED spacing.
const CAPTURE: f64 = 0.3;

/// Unordered index triples (sorted) of each point with two of its `k` nearest
/// neighbours (all triples when there are at most `k + 1` points).
fn triples(grid: &Grid, subset: &[usize], k: usize) -> Vec<[usize; 3]> {
    let mut out = Vec::new();
    for &a in subset {
        let nb = grid.nearest_k(a, k, f64::INFINITY);
        for (u, &b) in nb.iter().enumerate() {
            for &c in &nb[u + 1..] {
                let mut t = [a, b, c];
                t.sort_unstable();
                out.push(t);
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Candidate assignments for [`super::in_image`].
pub(crate) fn candidates(
    obs: &[Observation],
    ee: &[Point2<f64>],
    spacing: f64,
    config: &IdentifyConfig,
) -> (Vec<Vec<Match>>, usize) {
    let pts: Vec<Point2<f64>> = obs.iter().map(|o| o.position).collect();
    let grid = Grid::new(&pts, median_spacing(&pts));
    // Bound the search: keep the MAX_SPOTS spots nearest to the spots' median.
    let mut subset: Vec<usize> = (0..pts.len()).collect();
    if pts.len() > MAX_SPOTS {
        let mut xs: Vec<f64> = pts.iter().map(|p| p.x).collect();
        let mut ys: Vec<f64> = pts.iter().map(|p| p.y).collect();
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        let med = Point2::new(xs[xs.len() / 2], ys[ys.len() / 2]);
        subset.sort_by(|&a, &b| (pts[a] - med).norm().total_cmp(&(pts[b] - med).norm()));
        subset.truncate(MAX_SPOTS);
    }
    let led_grid = Grid::new(ee, spacing);
    let all_leds: Vec<usize> = (0..ee.len()).collect();
    let led_triples: Vec<[usize; 3]> = triples(&led_grid, &all_leds, LED_NEIGHBOURS)
        .into_iter()
        .flat_map(|[a, b, c]| {
            [
                [a, b, c],
                [a, c, b],
                [b, a, c],
                [b, c, a],
                [c, a, b],
                [c, b, a],
            ]
        })
        .collect();
    let spot_triples = triples(&grid, &subset, SPOT_NEIGHBOURS);
    let mut seeds: Vec<(usize, f64, Vec<Match>)> = Vec::new();
    let mut tests = 0usize;
    for &[i, j, k] in &spot_triples {
        let (p0, p1, p2) = (pts[i], pts[j], pts[k]);
        let dp = Matrix2::from_columns(&[p1 - p0, p2 - p0]);
        if dp.determinant().abs() < 1e-9 {
            continue;
        }
        for &[a, b, c] in &led_triples {
            let dx = Matrix2::from_columns(&[ee[b] - ee[a], ee[c] - ee[a]]);
            let Some(dx_inv) = dx.try_inverse() else {
                continue;
            };
            // Mirrored seeds are kept: the verification rejects them, and says so.
            let lin = dp * dx_inv;
            let sv = lin.svd(false, false).singular_values;
            let (s0, s1) = (sv[0].max(sv[1]), sv[0].min(sv[1]));
            if !(s1 > 0.0 && s0 / s1 < MAX_ANISOTROPY) {
                continue;
            }
            tests += 1;
            let off = p0.coords - lin * ee[a].coords;
            let pred: Vec<Option<Point2<f64>>> = ee
                .iter()
                .map(|x| Some(Point2::from(lin * x.coords + off)))
                .collect();
            let (m, ss) = match_predictions(&pred, &grid, CAPTURE * spacing * s1);
            if m.len() >= 3 {
                keep_best(&mut seeds, m, ss);
            }
        }
    }
    let grown = seeds
        .into_iter()
        .map(|(_, _, m)| grow(m, obs, &grid, ee, spacing, &config.model))
        .collect();
    (grown, tests)
}

/// Keep the `SEEDS` best distinct match sets by (count, -ss).
fn keep_best(c: &mut Vec<(usize, f64, Vec<Match>)>, m: Vec<Match>, ss: f64) {
    let key = (m.len(), -ss);
    if c.len() == SEEDS && c.last().is_some_and(|w| (w.0, -w.1) >= key) {
        return;
    }
    if c.iter().any(|x| x.2 == m) {
        return;
    }
    c.push((m.len(), ss, m));
    c.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)));
    c.truncate(SEEDS);
}

/// Refit the view (affine until the model's minimal set is matched), re-predict every
/// LED, re-match within the capture radius of the local spacing, until stable.
fn grow(
    mut matches: Vec<Match>,
    obs: &[Observation],
    grid: &Grid,
    ee: &[Point2<f64>],
    spacing: f64,
    model: &ViewModel,
) -> Vec<Match> {
    for _ in 0..20 {
        let use_model = if matches.len() > model.minimal_points() {
            model
        } else {
            &ViewModel::Affine
        };
        let src: Vec<_> = matches.iter().map(|m| ee[m.led]).collect();
        let dst: Vec<_> = matches.iter().map(|m| obs[m.spot].position).collect();
        let w: Vec<f64> = matches
            .iter()
            .map(|m| 1.0 / obs[m.spot].sigma.powi(2))
            .collect();
        let Some(f) = fit(use_model, &src, &dst, &w, None) else {
            break;
        };
        let pred: Vec<Option<Point2<f64>>> = ee.iter().map(|x| f.predict(x)).collect();
        let scale = ee.first().and_then(|x| f.jacobian(x)).map_or(0.0, |j| {
            let sv = j.svd(false, false).singular_values;
            sv[0].min(sv[1])
        });
        if !(scale > 0.0) {
            break;
        }
        let (next, _) = match_predictions(&pred, grid, CAPTURE * spacing * scale);
        if next == matches || next.len() < 3 {
            break;
        }
        matches = next;
    }
    matches
}
