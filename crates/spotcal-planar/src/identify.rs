//! Identification: which detected spot is which LED ("the extracted midpoints are then
//! sorted", Neumayr et al. 2011, sec. 4).
//!
//! No ordering is given, the plate may be at any rotation, some LEDs may be hidden and
//! stray bright spots (reflections) may be present.
//!
//! - In the image (calibration): hypotheses are affine maps from an ordered triple of
//!   LEDs to an unordered triple of spots (an affine map is the first-order view of a
//!   small plate); each predicts every LED, and the one that explains most spots (then
//!   the smallest residual) wins. Its matches seed a Harker-O'Leary homography, which
//!   predicts again and re-matches until the set is stable.
//! - On the plane (measurement, with `ff_from_image` known): hypotheses are rigid motions
//!   from an ordered pair of LEDs to a pair of spots at the same distance; the winner is
//!   refined by 2-D Procrustes and re-matched.

use nalgebra::{Matrix2, Point2, Vector2};
use spotcal_geometry::homography::harker;
use spotcal_geometry::rigid::fit_rigid_2d;

use crate::layout::LedLayout;
use crate::{PlanarError, Result};

/// A spot matched to an LED.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Match {
    /// Index into the layout.
    pub led: usize,
    /// Index into the spots.
    pub spot: usize,
}

/// The result of an identification.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Identification {
    /// Matches, sorted by LED index.
    pub matches: Vec<Match>,
    /// RMS distance between the matched spots and their predicted positions, in the
    /// frame of the matching (px for [`in_image`], mm for [`on_plane`]).
    pub rms: f64,
    /// Another assignment explains the spots equally well (a symmetric layout).
    pub ambiguous: bool,
}

/// Greedy nearest matching of predicted LED positions to spots within `tol`.
fn match_predictions(
    pred: &[Option<Point2<f64>>],
    spots: &[Point2<f64>],
    tol: f64,
) -> (Vec<Match>, f64) {
    let mut cand: Vec<(f64, usize, usize)> = Vec::new();
    for (l, p) in pred.iter().enumerate() {
        let Some(p) = p else { continue };
        for (s, q) in spots.iter().enumerate() {
            let d = (p - q).norm();
            if d < tol {
                cand.push((d, l, s));
            }
        }
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut led_used, mut spot_used) = (vec![false; pred.len()], vec![false; spots.len()]);
    let mut out = Vec::new();
    let mut ss = 0.0;
    for (d, l, s) in cand {
        if !led_used[l] && !spot_used[s] {
            led_used[l] = true;
            spot_used[s] = true;
            out.push(Match { led: l, spot: s });
            ss += d * d;
        }
    }
    out.sort_by_key(|m| m.led);
    (out, ss)
}

/// Unordered index triples (sorted, distinct): all of them when there are at most
/// `all_up_to` points, else each point with two of its `k` nearest neighbours.
fn triples(pts: &[Point2<f64>], all_up_to: usize, k: usize) -> Vec<[usize; 3]> {
    let n = pts.len();
    let mut out = Vec::new();
    for a in 0..n {
        let nb: Vec<usize> = if n <= all_up_to {
            (a + 1..n).collect()
        } else {
            let mut nb: Vec<usize> = (0..n).filter(|&b| b != a).collect();
            nb.sort_by(|&x, &y| {
                (pts[x] - pts[a])
                    .norm()
                    .total_cmp(&(pts[y] - pts[a]).norm())
            });
            nb.truncate(k);
            nb
        };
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

/// Identify LEDs among image spots without any prior on the view (calibration).
/// Needs at least `min_matches` (>= 4) LEDs.
pub fn in_image(
    spots: &[Point2<f64>],
    layout: &LedLayout,
    min_matches: usize,
) -> Result<Identification> {
    let min_matches = min_matches.max(4);
    if spots.len() < min_matches {
        return Err(PlanarError::NotEnoughLeds {
            needed: min_matches,
            got: spots.len(),
        });
    }
    let ee = layout.positions();
    let m = spots.len();
    // Bound the search: with many stray spots keep the 24 nearest to the spots' median.
    let mut idx: Vec<usize> = (0..m).collect();
    if m > 24 {
        let mut xs: Vec<f64> = spots.iter().map(|p| p.x).collect();
        let mut ys: Vec<f64> = spots.iter().map(|p| p.y).collect();
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        let med = Point2::new(xs[m / 2], ys[m / 2]);
        idx.sort_by(|&a, &b| (spots[a] - med).norm().total_cmp(&(spots[b] - med).norm()));
        idx.truncate(24);
    }
    let spacing = layout.min_spacing();
    // Seeds: the best few affine hypotheses by (matches, -sum of squared distances).
    let mut candidates: Vec<(usize, f64, Vec<Match>)> = Vec::new();
    // Hypothesis triples: all of them for small sets; for large ones (circle grids),
    // triples of near neighbours only, which any view keeps near each other.
    // The LED side needs every order of each triple; the spot side one order.
    let led_triples: Vec<[usize; 3]> = triples(&ee, 10, 4)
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
    let spot_pts: Vec<Point2<f64>> = idx.iter().map(|&i| spots[i]).collect();
    let spot_triples = triples(&spot_pts, 16, 5);
    for &[i, j, k] in &spot_triples {
        let (p0, p1, p2) = (spot_pts[i], spot_pts[j], spot_pts[k]);
        let dp = Matrix2::from_columns(&[p1 - p0, p2 - p0]);
        if dp.determinant().abs() < 1e-6 {
            continue;
        }
        for &[a, b, c] in &led_triples {
            let dx = Matrix2::from_columns(&[ee[b] - ee[a], ee[c] - ee[a]]);
            let Some(dx_inv) = dx.try_inverse() else {
                continue;
            };
            let lin = dp * dx_inv;
            // Plausible views only: singular value ratio below 4 (tilts up to ~75 deg).
            let svd = lin.svd(false, false);
            let (s0, s1) = (svd.singular_values[0], svd.singular_values[1]);
            if !(s1 > 0.0 && s0 / s1 < 4.0) {
                continue;
            }
            let off = p0.coords - lin * ee[a].coords;
            let pred: Vec<Option<Point2<f64>>> = ee
                .iter()
                .map(|x| Some(Point2::from(lin * x.coords + off)))
                .collect();
            let tol = 0.3 * spacing * s0.min(s1);
            let (mt, ss) = match_predictions(&pred, spots, tol);
            if mt.len() >= 3 {
                keep_best(&mut candidates, mt, ss);
            }
        }
    }
    if candidates.is_empty() {
        return Err(PlanarError::Identification {
            reason: "no three spots form a view of the layout".into(),
        });
    }
    // An affine seed is only locally right; on a periodic layout (a circle grid) a seed
    // shifted by one pitch can explain almost as many spots near the seed. So every
    // kept seed is refined by homographies, and the final match sets are compared.
    let mut best: Option<(Vec<Match>, f64)> = None;
    for (_, _, seed) in candidates {
        let (m, r) = refine_with_homography(seed, spots, &ee);
        if best
            .as_ref()
            .is_none_or(|(bm, br)| (m.len(), -r) > (bm.len(), -*br))
        {
            best = Some((m, r));
        }
    }
    let Some((matches, rms)) = best else {
        return Err(PlanarError::Identification {
            reason: "no three spots form a view of the layout".into(),
        });
    };
    if matches.len() < min_matches {
        return Err(PlanarError::NotEnoughLeds {
            needed: min_matches,
            got: matches.len(),
        });
    }
    // A symmetric layout admits other assignments that fit equally well.
    let ambiguous = !layout.symmetries().is_empty();
    Ok(Identification {
        matches,
        rms,
        ambiguous,
    })
}

/// Keep the `SEEDS` best distinct match sets by (count, -ss).
const SEEDS: usize = 32;
fn keep_best(c: &mut Vec<(usize, f64, Vec<Match>)>, m: Vec<Match>, ss: f64) {
    let key = (m.len(), -ss);
    if c.len() == SEEDS && c.last().is_some_and(|w| (w.0, -w.1) >= key) {
        return;
    }
    if c.iter().any(|x| x.2 == m) {
        return;
    }
    c.push((m.len(), ss, m));
    c.sort_by(|a, b| {
        (b.0, -b.1)
            .partial_cmp(&(a.0, -a.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    c.truncate(SEEDS);
}

/// Re-predict every LED with a homography fitted to the current matches, re-match, and
/// repeat until the set is stable; returns the matches and their RMS distance, px.
fn refine_with_homography(
    mut matches: Vec<Match>,
    spots: &[Point2<f64>],
    ee: &[Point2<f64>],
) -> (Vec<Match>, f64) {
    let mut rms = f64::INFINITY;
    for _ in 0..30 {
        if matches.len() < 4 {
            break;
        }
        let img: Vec<_> = matches.iter().map(|m| spots[m.spot]).collect();
        let pl: Vec<_> = matches.iter().map(|m| ee[m.led]).collect();
        let Ok(h) = harker(&img, &pl) else { break };
        let pred: Vec<Option<Point2<f64>>> = ee.iter().map(|x| h.to_image(x)).collect();
        // Local image scale around the plate: the predicted spacing.
        let mut px_spacing = f64::INFINITY;
        for (i, p) in pred.iter().enumerate() {
            for q in &pred[i + 1..] {
                if let (Some(p), Some(q)) = (p, q) {
                    px_spacing = px_spacing.min((p - q).norm());
                }
            }
        }
        let (next, ss) = match_predictions(&pred, spots, 0.3 * px_spacing);
        rms = (ss / next.len().max(1) as f64).sqrt();
        if next == matches {
            break;
        }
        matches = next;
    }
    (matches, rms)
}

/// Identify LEDs among spots already mapped to the plane (mm), under an unknown rigid
/// motion (measurement). Needs at least 2 LEDs.
pub fn on_plane(spots_ff: &[Point2<f64>], layout: &LedLayout) -> Result<Identification> {
    if spots_ff.len() < 2 {
        return Err(PlanarError::NotEnoughLeds {
            needed: 2,
            got: spots_ff.len(),
        });
    }
    let ee = layout.positions();
    let spacing = layout.min_spacing();
    let tol_pair = (0.1 * spacing).max(0.5);
    let tol = 0.3 * spacing;
    let mut best: Option<(usize, f64, Vec<Match>)> = None;
    for i in 0..spots_ff.len() {
        for j in 0..spots_ff.len() {
            if i == j {
                continue;
            }
            let ds = spots_ff[j] - spots_ff[i];
            for a in 0..ee.len() {
                for b in 0..ee.len() {
                    if a == b {
                        continue;
                    }
                    let dx = ee[b] - ee[a];
                    if (ds.norm() - dx.norm()).abs() > tol_pair {
                        continue;
                    }
                    let phi = ds.y.atan2(ds.x) - dx.y.atan2(dx.x);
                    let (s, c) = phi.sin_cos();
                    let rot = Matrix2::new(c, -s, s, c);
                    let t: Vector2<f64> = spots_ff[i].coords - rot * ee[a].coords;
                    let pred: Vec<Option<Point2<f64>>> = ee
                        .iter()
                        .map(|x| Some(Point2::from(rot * x.coords + t)))
                        .collect();
                    let (mt, ss) = match_predictions(&pred, spots_ff, tol);
                    let better = best
                        .as_ref()
                        .is_none_or(|(k, bss, _)| (mt.len(), -ss) > (*k, -*bss));
                    if better {
                        best = Some((mt.len(), ss, mt));
                    }
                }
            }
        }
    }
    let Some((_, _, mut matches)) = best else {
        return Err(PlanarError::Identification {
            reason: "no pair of spots is at an LED pair's distance".into(),
        });
    };
    let mut rms = f64::INFINITY;
    for _ in 0..4 {
        if matches.len() < 2 {
            break;
        }
        let src: Vec<_> = matches.iter().map(|m| ee[m.led]).collect();
        let dst: Vec<_> = matches.iter().map(|m| spots_ff[m.spot]).collect();
        let Ok(fit) = fit_rigid_2d(&src, &dst, None) else {
            break;
        };
        let pred: Vec<Option<Point2<f64>>> =
            ee.iter().map(|x| Some(fit.dst_from_src * x)).collect();
        let (next, ss) = match_predictions(&pred, spots_ff, tol);
        rms = (ss / next.len().max(1) as f64).sqrt();
        if next == matches {
            break;
        }
        matches = next;
    }
    if matches.len() < 2 {
        return Err(PlanarError::NotEnoughLeds {
            needed: 2,
            got: matches.len(),
        });
    }
    Ok(Identification {
        matches,
        rms,
        ambiguous: !layout.symmetries().is_empty(),
    })
}
