//! Scoring and verification of an assignment: the fitted view model's residuals against
//! the observations' noise (a χ² gate), the LED discs' apparent sizes against each
//! other (stray light merged into an LED), the view's handedness, and the redundancy
//! beyond the minimal fit.
//!
//! The noise of observation k is its own standard deviation `sigma_k` (from the spot
//! detector, or propagated to the plane) with the systematic error of a disc's centre
//! (its perspective bias, taken as 0.3 % of the disc's apparent radius). Real images add model error (lens distortion,
//! the centroid's perspective bias): the residuals' variance factor
//! `lambda = max(1, median(z) / median(chi2_2) * 2n / (2n - p))`, `z_k = |e_k|^2 /
//! sigma_k^2`, is estimated from the assignment itself, but only as far as the
//! redundancy supports it: below 8 degrees of freedom the model must explain the
//! positions at the noise level (`lambda <= 9`), otherwise to 1 % of the LED spacing (5 %
//! from 30 degrees of freedom: a grid; a wrong LED lands a whole spacing away). An
//! outlier is found by its deleted residual (its prediction from the others). An
//! explicit model tolerance (the user's statement of how well the model describes the
//! image) widens the bound.

use nalgebra::{Matrix2, Point2};

use super::model::{Fitted, ViewModel, fit};
use super::{Handedness, Match, Observation};

/// Per-point gate on `z / lambda` (a 5-sigma error in two dimensions).
pub(crate) const GATE: f64 = 25.0;
/// Per-point gate of the batch exclusion in large sets, at the median's variance factor.
const BATCH_GATE: f64 = 4.0 * GATE;
/// Cost of an LED with no observation (as a residual at the gate).
pub(crate) const MISSING: f64 = GATE;
/// The best assignment must beat any other (not equivalent by a layout symmetry) by this.
pub(crate) const MARGIN: f64 = 0.5 * GATE;
/// Median of the chi-square distribution with 2 degrees of freedom, `2 ln 2`.
const MEDIAN_CHI2_2: f64 = std::f64::consts::LN_2 * 2.0;
/// Largest variance factor when the redundancy cannot estimate model error (3 sigma).
const LAMBDA_SMALL: f64 = 9.0;
/// From this redundancy on, model error may be estimated from the residuals (up to a
/// fraction of the spacing); below it the model must explain the positions at the noise.
const ROBUST_DOF: isize = 8;
/// Deleted residuals (one refit per point) up to this many points; beyond, the point's
/// residual against the median of the others'.
const DELETION_MAX: usize = 16;
/// Systematic centre error as a fraction of the disc's apparent radius. The perspective
/// bias (`r^2 sin(2 tilt) / (2 f)` px, 0.009 px for r = 7.7 px at f = 2048 px and 20
/// degrees) is modelled (the predictions are disc-image centres); what remains is the
/// disc fit's own, measured 0.0022-0.0026 px RMS (0.004 max) on noise-free renders of
/// r = 7.7 px discs at 10-30 degrees: 0.1 % of the radius.
const SYSTEMATIC_OF_RADIUS: f64 = 0.001;
/// With redundancy, the model error may reach this fraction of the LED spacing; with much
/// redundancy (a grid) the larger one.
const MODEL_ERROR_OF_SPACING: f64 = 0.01;
const MODEL_ERROR_OF_SPACING_GRID: f64 = 0.05;
/// The redundancy from which the grid fraction applies.
const GRID_DOF: isize = 30;
/// A disc's normalised size may differ from the median by this fraction.
const SIZE_TOLERANCE: f64 = 0.35;
/// A disc's outline may depart from its ellipse by this many times the median departure
/// plus this fraction of its radius (noise and blur make every outline a little rough).
const OUTLINE_FACTOR: f64 = 3.0;
const OUTLINE_FLOOR: f64 = 0.01;
/// Redundancy an answer needs beyond the minimal fit (equations minus parameters).
pub(crate) const MIN_DOF: usize = 2;

/// What the verification needs to know besides the assignment.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Context<'a> {
    pub model: &'a ViewModel,
    pub handedness: Handedness,
    /// Smallest distance between two LEDs in the layout, mm.
    pub layout_spacing: f64,
    /// Largest distance between two LEDs in the layout, mm.
    pub layout_extent: f64,
    /// The LEDs' disc radius, mm.
    pub layout_radius: f64,
    /// Model tolerance in observation units (px or mm), if the user gave one.
    pub tolerance: Option<f64>,
}

/// A verified (or rejected) assignment.
#[derive(Debug, Clone)]
pub(crate) struct Scored {
    pub matches: Vec<Match>,
    pub fit: Fitted,
    /// Variance factor of the observation noise (model error).
    pub lambda: f64,
    /// `z_k / lambda` of each match.
    pub z: Vec<f64>,
    /// Observations dropped by the size test or the gate.
    pub excluded: Vec<usize>,
    /// LEDs without an observation (and a finite prediction).
    pub missing: usize,
    /// Why the assignment cannot be the answer (`None`: it passed every test).
    pub rejected: Option<String>,
}

impl Scored {
    /// Equations minus parameters.
    pub fn dof(&self, model: &ViewModel) -> isize {
        2 * self.matches.len() as isize - model.parameters() as isize
    }

    /// RMS of the residuals, observation units.
    pub fn rms(&self) -> f64 {
        let n = self.fit.residuals.len().max(1) as f64;
        (self
            .fit
            .residuals
            .iter()
            .map(|r| r.norm_squared())
            .sum::<f64>()
            / n)
            .sqrt()
    }

    /// The comparison cost at the variance factor `lambda`: gated residuals plus the
    /// missing LEDs.
    pub fn cost(&self, lambda: f64) -> f64 {
        let scale = self.lambda / lambda.max(f64::MIN_POSITIVE);
        self.z.iter().map(|z| (z * scale).min(GATE)).sum::<f64>() + MISSING * self.missing as f64
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Fit and test an assignment, dropping observations that fail the size test or the
/// gate (and refitting) while enough remain. `None` when the matches do not determine
/// the model at all.
pub(crate) fn score(
    matches: &[Match],
    obs: &[Observation],
    layout: &[Point2<f64>],
    ctx: &Context<'_>,
) -> Option<Scored> {
    let mut matches: Vec<Match> = matches.to_vec();
    let mut excluded = Vec::new();
    let minimal = ctx.model.minimal_points();
    for _round in 0..matches.len() + 1 {
        let src: Vec<_> = matches.iter().map(|m| layout[m.led]).collect();
        let dst: Vec<_> = matches.iter().map(|m| obs[m.spot].position).collect();
        let sig: Vec<f64> = matches
            .iter()
            .map(|m| effective_sigma(&obs[m.spot]))
            .collect();
        let w: Vec<f64> = sig.iter().map(|s| 1.0 / (s * s)).collect();
        let fitted = fit(ctx.model, &src, &dst, &w, Some(ctx.layout_radius))?;
        let n = matches.len();
        let raw: Vec<f64> = fitted
            .residuals
            .iter()
            .zip(&sig)
            .map(|(e, s)| e.norm_squared() / (s * s))
            .collect();
        let p = ctx.model.parameters();
        let dof = 2 * n as isize - p as isize;
        // Discs that do not look like their neighbours (a stray merged in), and, in large
        // sets, every point beyond the gate at the median's variance factor: out at once.
        let mut out = shape_outliers(&matches, obs, &src, &fitted);
        if n > DELETION_MAX && dof > 0 {
            let mut zs = raw.clone();
            let robust = (median(&mut zs) / MEDIAN_CHI2_2 * (2 * n) as f64 / dof as f64).max(1.0);
            // Lens distortion gives the residuals a tail that the median does not see:
            // in a batch only the gross misses (10 robust sigmas) go; the single-point
            // gate below takes the rest one at a time.
            out.extend((0..n).filter(|&k| raw[k] / robust > BATCH_GATE));
        } else {
            out.truncate(1);
        }
        out.sort_unstable();
        out.dedup();
        if !out.is_empty() && n - out.len() >= minimal {
            for &k in out.iter().rev() {
                excluded.push(matches[k].spot);
                matches.remove(k);
            }
            continue;
        }
        let lambda_hat = if dof > 0 {
            (raw.iter().sum::<f64>() / dof as f64).max(1.0)
        } else {
            1.0
        };
        let sigma_med = {
            let mut s = sig.clone();
            median(&mut s)
        };
        let cap = lambda_cap(dof, sigma_med, &fitted, layout, ctx);
        // Above the noise: is one point to blame? Its prediction from the others tells.
        if lambda_hat > LAMBDA_SMALL
            && n > minimal + 1
            && n <= DELETION_MAX
            && let Some(k) = deleted_outlier(&matches, obs, layout, &sig, ctx)
        {
            excluded.push(matches[k].spot);
            matches.remove(k);
            continue;
        }
        let lambda = lambda_hat.min(cap);
        let z: Vec<f64> = raw.iter().map(|z| z / lambda).collect();
        // The worst point beyond the gate goes, and the rest is refitted.
        let worst = z
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, &v)| (k, v));
        if let Some((k, zk)) = worst
            && zk > GATE
            && n > minimal
        {
            excluded.push(matches[k].spot);
            matches.remove(k);
            continue;
        }
        let missing = missing_leds(&matches, layout, &fitted);
        let mut s = Scored {
            matches,
            fit: fitted,
            lambda,
            z,
            excluded,
            missing,
            rejected: None,
        };
        s.rejected = rejection(&s, lambda_hat, cap, layout, ctx);
        return Some(s);
    }
    None
}

/// An observation's noise with the systematic error of a disc centre.
pub(crate) fn effective_sigma(o: &Observation) -> f64 {
    let sys = o.radius.map_or(0.0, |r| SYSTEMATIC_OF_RADIUS * r);
    (o.sigma * o.sigma + sys * sys).sqrt()
}

/// The largest variance factor the redundancy supports (see the module docs).
fn lambda_cap(
    dof: isize,
    sigma: f64,
    fitted: &Fitted,
    layout: &[Point2<f64>],
    ctx: &Context<'_>,
) -> f64 {
    let tol = ctx.tolerance.map_or(0.0, |t| (t / sigma).powi(2));
    if dof < ROBUST_DOF {
        return LAMBDA_SMALL.max(tol);
    }
    // The LED spacing in observation units, at the layout's scale.
    let scale = layout
        .first()
        .and_then(|x| fitted.jacobian(x))
        .map_or(1.0, |j| j.determinant().abs().sqrt());
    let spacing = ctx.layout_spacing * scale;
    let fraction = if dof >= GRID_DOF {
        MODEL_ERROR_OF_SPACING_GRID
    } else {
        MODEL_ERROR_OF_SPACING
    };
    ((fraction * spacing / sigma).powi(2))
        .max(LAMBDA_SMALL)
        .max(tol)
}

/// The match whose prediction from all the others misses it by the most, if that miss
/// is beyond the gate at the others' own variance factor (an externally studentised
/// residual).
fn deleted_outlier(
    matches: &[Match],
    obs: &[Observation],
    layout: &[Point2<f64>],
    sig: &[f64],
    ctx: &Context<'_>,
) -> Option<usize> {
    let n = matches.len();
    let p = ctx.model.parameters() as isize;
    let mut worst: Option<(usize, f64)> = None;
    for k in 0..n {
        let keep: Vec<usize> = (0..n).filter(|&j| j != k).collect();
        let src: Vec<_> = keep.iter().map(|&j| layout[matches[j].led]).collect();
        let dst: Vec<_> = keep
            .iter()
            .map(|&j| obs[matches[j].spot].position)
            .collect();
        let w: Vec<f64> = keep.iter().map(|&j| 1.0 / (sig[j] * sig[j])).collect();
        let Some(f) = fit(ctx.model, &src, &dst, &w, Some(ctx.layout_radius)) else {
            continue;
        };
        let dof = 2 * keep.len() as isize - p;
        let lam = if dof > 0 {
            let ss: f64 = f
                .residuals
                .iter()
                .zip(&keep)
                .map(|(e, &j)| e.norm_squared() / (sig[j] * sig[j]))
                .sum();
            (ss / dof as f64).max(1.0)
        } else {
            1.0
        };
        let Some(pred) = f.predict(&layout[matches[k].led]) else {
            continue;
        };
        let score = (pred - obs[matches[k].spot].position).norm_squared() / (sig[k] * sig[k]) / lam;
        if worst.is_none_or(|(_, w)| score > w) {
            worst = Some((k, score));
        }
    }
    // A prediction from the others has about twice the variance of a fitted residual.
    worst.filter(|&(_, w)| w > 2.0 * GATE).map(|(k, _)| k)
}

/// The matches whose disc is too large or too small for its neighbours, or whose
/// outline is not an ellipse, worst first: each disc's radius is normalised by the
/// view's local scale `sqrt(|det J|)`, each outline's departure compared with the
/// median departure.
fn shape_outliers(
    matches: &[Match],
    obs: &[Observation],
    src: &[Point2<f64>],
    fitted: &Fitted,
) -> Vec<usize> {
    let sizes: Vec<Option<f64>> = matches
        .iter()
        .zip(src)
        .map(|(m, x)| {
            let r = obs[m.spot].radius?;
            let j = fitted.jacobian(x)?;
            let s = j.determinant().abs().sqrt();
            (s > 0.0 && r > 0.0).then(|| r / s)
        })
        .collect();
    let mut found: Vec<(usize, f64)> = Vec::new();
    let mut known: Vec<f64> = sizes.iter().flatten().copied().collect();
    if known.len() >= 3 {
        let med = median(&mut known);
        found.extend(
            sizes
                .iter()
                .enumerate()
                .filter_map(|(k, s)| s.map(|s| (k, (s / med - 1.0).abs() / SIZE_TOLERANCE)))
                .filter(|&(_, d)| d > 1.0),
        );
    }
    // The outline: an LED's image is an ellipse; an LED with a stray merged in is not.
    let outlines: Vec<Option<f64>> = matches
        .iter()
        .map(|m| obs[m.spot].outline_residual)
        .collect();
    let mut known: Vec<f64> = outlines.iter().flatten().copied().collect();
    if known.len() >= 3 {
        let limit = OUTLINE_FACTOR * median(&mut known) + OUTLINE_FLOOR;
        found.extend(
            outlines
                .iter()
                .enumerate()
                .filter_map(|(k, o)| o.map(|o| (k, o / limit)))
                .filter(|&(_, d)| d > 1.0),
        );
    }
    found.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut out: Vec<usize> = Vec::new();
    for (k, _) in found {
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

/// LEDs without a match whose predicted observation is finite. (Every one counts: an
/// LED predicted off the image is as unexplained for one assignment as for another.)
fn missing_leds(matches: &[Match], layout: &[Point2<f64>], fitted: &Fitted) -> usize {
    let mut used = vec![false; layout.len()];
    for m in matches {
        used[m.led] = true;
    }
    layout
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .filter(|(x, _)| fitted.predict(x).is_some())
        .count()
}

/// Why a scored assignment cannot be reported, if it cannot.
fn rejection(
    s: &Scored,
    lambda_hat: f64,
    cap: f64,
    layout: &[Point2<f64>],
    ctx: &Context<'_>,
) -> Option<String> {
    let n = s.matches.len();
    let dof = s.dof(ctx.model);
    if dof < MIN_DOF as isize {
        return Some(format!(
            "{n} LEDs found: a {} fit needs at least {} for a check beyond the minimal fit",
            model_name(ctx.model),
            (ctx.model.parameters() + MIN_DOF).div_ceil(2)
        ));
    }
    if lambda_hat > cap {
        return Some(format!(
            "the LEDs fit the layout only to {:.3} (RMS) while their noise allows about {:.3}: \
             the layout does not match the spots, or the view is not a {}",
            s.rms(),
            s.rms() * (cap / lambda_hat).sqrt(),
            model_name(ctx.model)
        ));
    }
    match handedness_sign(s, layout, ctx) {
        None => Some(
            "the fitted view folds the layout over its horizon: no camera sees a plate so".into(),
        ),
        Some(sign) if !ctx.handedness.allows(sign) => Some(
            "the spots fit the layout only mirrored (is the layout given as seen from the \
             camera? see --handedness)"
                .into(),
        ),
        Some(_) => None,
    }
}

fn model_name(m: &ViewModel) -> &'static str {
    match m {
        ViewModel::Rigid => "rigid motion",
        ViewModel::Similarity => "similarity",
        ViewModel::Affine => "affine view",
        ViewModel::Camera(_) => "view by the given camera",
        ViewModel::Homography => "homography",
    }
}

/// The sign of the view's orientation over the whole layout (+1 as in the image, -1
/// mirrored), or `None` if it changes sign or is undefined somewhere (the layout crosses
/// the fitted view's horizon).
fn handedness_sign(s: &Scored, layout: &[Point2<f64>], ctx: &Context<'_>) -> Option<f64> {
    if matches!(ctx.model, ViewModel::Rigid) {
        return Some(1.0);
    }
    let signs: Vec<f64> = layout
        .iter()
        .map(|x| {
            s.fit
                .jacobian(x)
                .map(|j: Matrix2<f64>| j.determinant().signum())
        })
        .collect::<Option<_>>()?;
    let first = *signs.first()?;
    signs.iter().all(|&v| v == first).then_some(first)
}

/// Assignments reported only if clutter would produce one at least as good less often
/// than this in the whole search.
pub(crate) const MAX_FALSE_ALARMS: f64 = 1e-3;

/// The number of false alarms of an assignment (Desolneux, Moisan & Morel's a-contrario
/// test): the `tests` hypotheses examined times the probability that, beyond the
/// minimal set a hypothesis starts from, at least as many of the other LEDs land within
/// the gate of a spot by chance. The unmatched spots are the clutter, spread uniformly
/// over their bounding box (at least the plate's surroundings); a gate is the disc of
/// radius `sqrt(GATE lambda) sigma`.
///
/// An LED that the assignment predicts among the spots (inside their bounding box) but
/// that no spot explains must be hidden. Hidden LEDs are the exception, not the rule: each
/// is taken to be at most as likely as not under the right view, a factor
/// [`HIDDEN_ODDS`] on the false alarms. (Without it, a wrong view matching 5 of 10 LEDs
/// with the other 5 predicted in empty places among the spots scored like a right view
/// of a 5-LED plate: one such wrong answer in 2000 hostile sweep cases.)
pub(crate) fn false_alarms(
    s: &Scored,
    tests: usize,
    obs: &[Observation],
    layout: &[Point2<f64>],
    ctx: &Context<'_>,
) -> f64 {
    let leds = layout.len();
    let n = s.matches.len();
    let k0 = ctx.model.minimal_points().min(n);
    let clutter = obs.len().saturating_sub(n);
    if clutter == 0 || tests == 0 {
        return 0.0;
    }
    let [x0, y0, x1, y1] = obs.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, o| {
            [
                b[0].min(o.position.x),
                b[1].min(o.position.y),
                b[2].max(o.position.x),
                b[3].max(o.position.y),
            ]
        },
    );
    let mut sig: Vec<f64> = s
        .matches
        .iter()
        .map(|m| effective_sigma(&obs[m.spot]))
        .collect();
    let sigma = median(&mut sig);
    let r2 = GATE * s.lambda * sigma * sigma;
    // Strays spread over at least the plate's surroundings (four times its extent), in
    // observation units through the fitted view's scale.
    let scale = s
        .matches
        .first()
        .and_then(|m| s.fit.jacobian(&layout[m.led]))
        .map_or(1.0, |j| j.determinant().abs().sqrt());
    let surroundings = (LOCAL_REGION * ctx.layout_extent * scale).powi(2);
    let area = ((x1 - x0) * (y1 - y0))
        .max(surroundings)
        .max(std::f64::consts::PI * r2 * clutter as f64);
    let density = clutter as f64 / area;
    let p = 1.0 - (-density * std::f64::consts::PI * r2).exp();
    let trials = leds.saturating_sub(k0);
    let m = n - k0;
    let hidden = hidden_among_spots(s, layout, [x0, y0, x1, y1]);
    tests as f64 * binomial_tail(trials, m, p) * HIDDEN_ODDS.powi(hidden as i32)
}

/// Prior odds against an LED being hidden, per LED predicted among the spots and
/// unexplained (see [`false_alarms`]).
const HIDDEN_ODDS: f64 = 2.0;

/// LEDs without a match predicted inside the spots' bounding box `[x0, y0, x1, y1]`.
fn hidden_among_spots(s: &Scored, layout: &[Point2<f64>], bbox: [f64; 4]) -> usize {
    let mut used = vec![false; layout.len()];
    for m in &s.matches {
        used[m.led] = true;
    }
    layout
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .filter_map(|(x, _)| s.fit.predict(x))
        .filter(|p| p.x >= bbox[0] && p.x <= bbox[2] && p.y >= bbox[1] && p.y <= bbox[3])
        .count()
}

/// Strays are taken to spread over at least this many plate extents squared.
const LOCAL_REGION: f64 = 4.0;

/// `P(X >= m)` for `X ~ Binomial(n, p)`, summed in logs (no overflow for any n).
fn binomial_tail(n: usize, m: usize, p: f64) -> f64 {
    if m == 0 {
        return 1.0;
    }
    if m > n || !(p > 0.0) {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    let mut log_c = 0.0; // ln C(n, j), built up from j = 0
    let mut total = 0.0;
    for j in 0..=n {
        if j > 0 {
            log_c += ((n - j + 1) as f64).ln() - (j as f64).ln();
        }
        if j >= m {
            total += (log_c + j as f64 * lp + (n - j) as f64 * lq).exp();
        }
    }
    total.min(1.0)
}
