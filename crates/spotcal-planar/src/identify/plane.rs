//! Hypotheses on the plane (measurement, `ff_from_image` known): rigid motions from an
//! ordered pair of LEDs to a pair of spots at the same distance, found with a spatial
//! index, kept only when a third LED lands on a spot.

use nalgebra::{Matrix2, Point2};

use super::model::{ViewModel, fit};
use super::spatial::Grid;
use super::{Match, Observation, match_predictions};

/// Hypotheses refined per identification.
const SEEDS: usize = 32;
/// The pair-distance test and the first matching accept this fraction of the layout's
/// spacing (plus the noise), generous for hypothesis generation only.
const PAIR_TOLERANCE: f64 = 0.05;
/// Noise multiples added to the pair tolerance.
const NOISE_SIGMAS: f64 = 6.0;

/// Candidate assignments for [`super::on_plane`].
pub(crate) fn candidates(
    obs: &[Observation],
    ee: &[Point2<f64>],
    spacing: f64,
) -> (Vec<Vec<Match>>, usize) {
    if obs.len() < 3 {
        return (Vec::new(), 0);
    }
    let pts: Vec<Point2<f64>> = obs.iter().map(|o| o.position).collect();
    let grid = Grid::new(&pts, 0.5 * spacing);
    let mut sig: Vec<f64> = obs.iter().map(|o| o.sigma).collect();
    sig.sort_by(f64::total_cmp);
    let sigma = sig[sig.len() / 2];
    let tol = PAIR_TOLERANCE * spacing + NOISE_SIGMAS * sigma;
    let mut seeds: Vec<(usize, f64, Vec<Match>)> = Vec::new();
    let mut tests = 0usize;
    for a in 0..ee.len() {
        for b in 0..ee.len() {
            if a == b {
                continue;
            }
            let dx = ee[b] - ee[a];
            let d = dx.norm();
            for (i, p) in pts.iter().enumerate() {
                grid.within(p, d + tol, |j, dist| {
                    if j == i || dist < d - tol {
                        return;
                    }
                    tests += 1;
                    let ds = pts[j] - p;
                    let phi = ds.y.atan2(ds.x) - dx.y.atan2(dx.x);
                    let (s, c) = phi.sin_cos();
                    let rot = Matrix2::new(c, -s, s, c);
                    let t = p.coords - rot * ee[a].coords;
                    let pred: Vec<Option<Point2<f64>>> = ee
                        .iter()
                        .map(|x| Some(Point2::from(rot * x.coords + t)))
                        .collect();
                    // Early rejection: a third LED must land on a spot.
                    let third = ee.iter().enumerate().any(|(l, _)| {
                        l != a && l != b && {
                            let mut hit = false;
                            if let Some(q) = pred[l] {
                                grid.within(&q, tol, |_, _| hit = true);
                            }
                            hit
                        }
                    });
                    if !third {
                        return;
                    }
                    let (m, ss) = match_predictions(&pred, &grid, tol);
                    if m.len() >= 3 {
                        keep_best(&mut seeds, m, ss);
                    }
                });
            }
        }
    }
    let grown = seeds
        .into_iter()
        .map(|(_, _, m)| grow(m, obs, &grid, ee, tol))
        .collect();
    (grown, tests)
}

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

/// Refit the rigid motion and re-match until stable.
fn grow(
    mut matches: Vec<Match>,
    obs: &[Observation],
    grid: &Grid,
    ee: &[Point2<f64>],
    tol: f64,
) -> Vec<Match> {
    for _ in 0..8 {
        let src: Vec<_> = matches.iter().map(|m| ee[m.led]).collect();
        let dst: Vec<_> = matches.iter().map(|m| obs[m.spot].position).collect();
        let w: Vec<f64> = matches
            .iter()
            .map(|m| 1.0 / obs[m.spot].sigma.powi(2))
            .collect();
        let Some(f) = fit(&ViewModel::Rigid, &src, &dst, &w, None) else {
            break;
        };
        let pred: Vec<Option<Point2<f64>>> = ee.iter().map(|x| f.predict(x)).collect();
        let (next, _) = match_predictions(&pred, grid, tol);
        if next == matches || next.len() < 3 {
            break;
        }
        matches = next;
    }
    matches
}
