//! Identification: which detected spot is which LED ("the extracted midpoints are then
//! sorted", Neumayr et al. 2011, sec. 4), verified before it is reported.
//!
//! No ordering is given, the plate may be at any rotation, some LEDs may be hidden and
//! stray bright spots (reflections) may be present. An assignment is reported only when
//! it is verified (`cli-contract.md`, "Identification must be verified"):
//!
//! 1. **It fits within the noise.** The view model ([`ViewModel`]) is fitted to the
//!    matched spots and every residual is tested against the spot's own noise (a χ² gate
//!    at 5 sigma, with the model error the redundancy can estimate; see `verify`).
//!    Spots that fail it, or whose disc is too large or too small for its neighbours (a
//!    stray merged into an LED), are excluded and the model refitted.
//! 2. **It is checked beyond the minimal fit.** At least two more equations than the
//!    model has parameters: a homography needs 5 LEDs, so a 4-LED plate needs a prior
//!    (a camera of known intrinsics, [`ViewModel::Camera`], or a simpler view); a pose on
//!    the plane needs 3 LEDs.
//! 3. **Nothing else fits nearly as well.** Every other assignment the search found that
//!    is not the same up to a symmetry of the layout must cost at least a margin more
//!    (residuals at the gate plus a gate's worth per LED left unexplained).
//! 4. **The view is not mirrored** (unless allowed, [`Handedness`]): a camera sees the
//!    plate's front.
//!
//! Otherwise the answer is an error whose reason starts the contract's
//! `not identified:`.
//!
//! - [`in_image`] (calibration, the view unknown): hypotheses are affine maps from
//!   ordered triples of neighbouring LEDs to triples of neighbouring spots; the best few
//!   grow by refitting the view model and re-matching. Large regular grids go through
//!   their lattice (`lattice`), in time linear in the number of spots.
//! - [`on_plane`] (measurement, `ff_from_image` known): hypotheses are rigid motions from
//!   an ordered pair of LEDs to a pair of spots at the same distance (found with a
//!   spatial index), kept only if a third LED lands on a spot.

mod image;
mod lattice;
mod model;
pub(crate) use model::{disc_image_centre, unbiased};
mod plane;
mod spatial;
mod verify;

pub use model::ViewModel;

use nalgebra::Point2;
use spotcal_spots::Spot;

use crate::layout::LedLayout;
use crate::{PlanarError, Result};
pub(crate) use verify::effective_sigma;
use verify::{Context, MARGIN, Scored, score};

/// A spot matched to an LED.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Match {
    /// Index into the layout.
    pub led: usize,
    /// Index into the spots.
    pub spot: usize,
}

/// One spot to identify: where it is, how well, and how large.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Observation {
    /// Position (image px, or FF mm on the plane).
    pub position: Point2<f64>,
    /// Standard deviation of the position per axis, same unit (> 0).
    pub sigma: f64,
    /// Apparent disc radius, same unit, if measured.
    pub radius: Option<f64>,
    /// RMS distance of the spot's outline from the ellipse fitted to it, relative to the
    /// radius (a disc's image is an ellipse; a stray merged into it is not), if measured.
    pub outline_residual: Option<f64>,
    /// The outline's ellipse (semi-axes a >= b and the major axis' angle, rad), if
    /// measured, in the observation's unit.
    pub ellipse: Option<(f64, f64, f64)>,
}

impl Observation {
    /// An observation with its noise; `sigma` is floored at 1e-4 of the unit.
    pub fn new(position: Point2<f64>, sigma: f64) -> Self {
        Self {
            position,
            sigma: if sigma.is_finite() {
                sigma.max(1e-4)
            } else {
                1.0
            },
            radius: None,
            outline_residual: None,
            ellipse: None,
        }
    }

    /// With the apparent disc radius.
    pub fn with_radius(mut self, radius: f64) -> Self {
        self.radius = (radius.is_finite() && radius > 0.0).then_some(radius);
        self
    }

    /// A detected spot at `position` (its centre, maybe undistorted): its centre's
    /// standard deviation (RMS of the two axes; `fallback_sigma` without one), its
    /// radius and how elliptical its outline is.
    pub fn from_spot(spot: &Spot, position: Point2<f64>, fallback_sigma: f64) -> Self {
        let sigma = spot.centre_std.map_or(fallback_sigma, |s| {
            (0.5 * (s[0] * s[0] + s[1] * s[1])).sqrt()
        });
        let mut o = Self::new(position, sigma).with_radius(spot.radius);
        o.outline_residual = outline_residual(spot);
        o.ellipse = spot
            .ellipse
            .as_ref()
            .map(|e| (e.semi_major, e.semi_minor, e.angle));
        o
    }

    /// How far the disc reaches from its centre towards the unit direction `d`: the
    /// ellipse's support function, else the radius.
    fn reach(&self, d: &nalgebra::Vector2<f64>) -> Option<f64> {
        match self.ellipse {
            Some((a, b, angle)) => {
                let (s, c) = angle.sin_cos();
                let (u, v) = (c * d.x + s * d.y, -s * d.x + c * d.y);
                Some((a * a * u * u + b * b * v * v).sqrt())
            }
            None => self.radius,
        }
    }
}

/// RMS radial distance of a spot's contour points from its ellipse, over its radius.
fn outline_residual(spot: &Spot) -> Option<f64> {
    let e = spot.ellipse.as_ref()?;
    if spot.contour.len() < 8 || !(e.semi_minor > 0.0) {
        return None;
    }
    let (s, c) = e.angle.sin_cos();
    let ss: f64 = spot
        .contour
        .iter()
        .map(|p| {
            let d = p - e.centre;
            let (u, v) = (c * d.x + s * d.y, -s * d.x + c * d.y);
            let rho = ((u / e.semi_major).powi(2) + (v / e.semi_minor).powi(2)).sqrt();
            // Distance along the ray from the centre, to first order.
            ((rho - 1.0) * d.norm() / rho.max(1e-9)).powi(2)
        })
        .sum();
    let r = (e.semi_major * e.semi_minor).sqrt();
    Some((ss / spot.contour.len() as f64).sqrt() / r)
}

/// Which way round the layout may appear in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Handedness {
    /// The layout's coordinates, seen from the camera, run like image coordinates (x
    /// right, y down, at any rotation): the view preserves orientation. The default.
    #[default]
    Image,
    /// Seen from the camera, the layout is mirrored (x right, y up, as on a drawing).
    Mirrored,
    /// Either (a mirrored layout file is then not detected).
    Any,
}

impl Handedness {
    /// Whether a view of orientation sign `s` (+1 preserving) is allowed.
    pub(crate) fn allows(&self, s: f64) -> bool {
        match self {
            Self::Image => s > 0.0,
            Self::Mirrored => s < 0.0,
            Self::Any => true,
        }
    }
}

/// Options of [`in_image`] and [`on_plane`]. Build by value:
/// `IdentifyConfig::default().model(ViewModel::Camera(k))`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct IdentifyConfig {
    /// The view model in the image. Default [`ViewModel::Homography`] (an unknown
    /// camera); [`on_plane`] always uses [`ViewModel::Rigid`].
    pub model: ViewModel,
    /// Default [`Handedness::Image`].
    pub handedness: Handedness,
    /// How well the model describes the positions, in the observations' unit, when the
    /// user knows it better than the spot noise says (e.g. 1 px for a similarity of a
    /// ceiling camera with lens distortion). Default `None`: the noise and the
    /// redundancy decide.
    pub tolerance: Option<f64>,
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        Self {
            model: ViewModel::Homography,
            handedness: Handedness::Image,
            tolerance: None,
        }
    }
}

impl IdentifyConfig {
    /// Set the view model.
    pub fn model(mut self, m: ViewModel) -> Self {
        self.model = m;
        self
    }
    /// Set the handedness.
    pub fn handedness(mut self, h: Handedness) -> Self {
        self.handedness = h;
        self
    }
    /// Set the model tolerance (observation units).
    pub fn tolerance(mut self, t: f64) -> Self {
        self.tolerance = Some(t);
        self
    }
}

/// A verified identification.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Identification {
    /// Matches, sorted by LED index.
    pub matches: Vec<Match>,
    /// RMS distance between the matched spots and the fitted model's predictions, in the
    /// observations' unit (px for [`in_image`], mm for [`on_plane`]).
    pub rms: f64,
    /// The ids hold only up to a symmetry of the layout (another assignment, related by
    /// the symmetry, fits exactly as well).
    pub ambiguous: bool,
    /// Spots that were matched at first and then excluded (gate or disc size).
    pub excluded: Vec<usize>,
    /// The noise's variance factor the fit needed (1: at the spot noise).
    pub variance_factor: f64,
    /// How much worse the best rival assignment fits (cost units: a gated residual counts
    /// at most 25, an unexplained LED 25); infinite without a rival.
    pub margin: f64,
    /// Expected number of assignments at least this good that stray spots alone would
    /// produce in the search (the number of false alarms; at most 1e-3 when reported).
    pub false_alarms: f64,
}

fn refuse(reason: impl Into<String>) -> PlanarError {
    PlanarError::Identification {
        reason: reason.into(),
    }
}

fn validate_observations(obs: &[Observation]) -> Result<()> {
    match obs
        .iter()
        .position(|o| !(o.position.x.is_finite() && o.position.y.is_finite() && o.sigma > 0.0))
    {
        Some(i) => Err(PlanarError::Invalid {
            name: "observations",
            reason: format!("observation {i} is not finite or has no positive sigma"),
        }),
        None => Ok(()),
    }
}

/// Identify LEDs among image spots without any prior on the view (calibration). See the
/// module docs for what is verified.
///
/// # Errors
/// [`PlanarError::Identification`] (message `not identified: ...`) when no verified
/// assignment exists; [`PlanarError::Invalid`] for non-finite observations.
pub fn in_image(
    obs: &[Observation],
    layout: &LedLayout,
    config: &IdentifyConfig,
) -> Result<Identification> {
    validate_observations(obs)?;
    let model = config.model;
    let needed = (model.parameters() + verify::MIN_DOF)
        .div_ceil(2)
        .max(model.minimal_points());
    if layout.len() < needed {
        return Err(refuse(format!(
            "a {}-LED layout cannot be checked beyond the minimal fit of an unknown view \
             ({} LEDs needed): give an approximate camera (intrinsics) or use more LEDs",
            layout.len(),
            needed
        )));
    }
    if obs.len() < needed {
        return Err(refuse(format!(
            "{} spots found, {needed} LEDs needed",
            obs.len()
        )));
    }
    let ee = layout.positions();
    let (usable, crowded) = uncrowded(obs);
    let lat = lattice::Lattice::of(&ee);
    let (candidates, tests) = match lat {
        Some(lat) => lattice::candidates(&lat, &usable),
        None => image::candidates(&usable, &ee, layout.min_spacing(), config),
    };
    let ctx = config_context(config, layout);
    let id = decide(candidates, tests, &usable, layout, &ctx);
    restore_indices(id, &crowded, obs.len())
}

/// Two discs closer than this many times the sum of their reaches towards each other
/// (plus a pixel of blur) touch: their centres are biased by each other's light.
const TOUCHING: f64 = 1.05;

/// The observations whose disc touches another's, and the others: a stray touching an
/// LED biases its centre by up to a pixel while its own noise looks small, so neither
/// takes part in a fit. Returns the usable observations and the indices left out.
fn uncrowded(obs: &[Observation]) -> (Vec<Observation>, Vec<usize>) {
    let pts: Vec<Point2<f64>> = obs.iter().map(|o| o.position).collect();
    let rmax = obs.iter().filter_map(|o| o.radius).fold(0.0, f64::max);
    if rmax <= 0.0 || obs.len() < 2 {
        return (obs.to_vec(), Vec::new());
    }
    let grid = spatial::Grid::new(&pts, 2.0 * rmax);
    let mut crowded = Vec::new();
    for (i, o) in obs.iter().enumerate() {
        if o.radius.is_none() {
            continue;
        }
        let mut touch = false;
        grid.within(&o.position, TOUCHING * 2.0 * rmax + 1.0, |j, d| {
            if j == i || !(d > 0.0) {
                return;
            }
            let dir = (obs[j].position - o.position) / d;
            if let (Some(ri), Some(rj)) = (o.reach(&dir), obs[j].reach(&-dir))
                && d < TOUCHING * (ri + rj) + 1.0
            {
                touch = true;
            }
        });
        if touch {
            crowded.push(i);
        }
    }
    let usable = obs
        .iter()
        .enumerate()
        .filter(|(i, _)| crowded.binary_search(i).is_err())
        .map(|(_, o)| *o)
        .collect();
    (usable, crowded)
}

/// Map the spot indices of an identification on the usable observations back to the
/// caller's, and list the crowded ones as excluded.
fn restore_indices(
    id: Result<Identification>,
    crowded: &[usize],
    total: usize,
) -> Result<Identification> {
    let mut id = id?;
    if crowded.is_empty() {
        return Ok(id);
    }
    let kept: Vec<usize> = (0..total)
        .filter(|i| crowded.binary_search(i).is_err())
        .collect();
    for m in &mut id.matches {
        m.spot = kept[m.spot];
    }
    for e in &mut id.excluded {
        *e = kept[*e];
    }
    id.excluded.extend_from_slice(crowded);
    id.excluded.sort_unstable();
    Ok(id)
}

fn config_context<'a>(config: &'a IdentifyConfig, layout: &LedLayout) -> Context<'a> {
    Context {
        model: &config.model,
        handedness: config.handedness,
        layout_spacing: layout.min_spacing(),
        layout_extent: {
            let p = layout.positions();
            p.iter()
                .flat_map(|a| p.iter().map(move |b| (a - b).norm()))
                .fold(0.0, f64::max)
        },
        tolerance: config.tolerance,
        layout_radius: layout.radius(),
    }
}

/// Identify LEDs among spots already mapped to the plane (FF mm), under an unknown rigid
/// motion (measurement). Needs 3 LEDs (a pose from 2 is refused: nothing checks it).
///
/// # Errors
/// As [`in_image`].
pub fn on_plane(
    obs: &[Observation],
    layout: &LedLayout,
    config: &IdentifyConfig,
) -> Result<Identification> {
    validate_observations(obs)?;
    let config = IdentifyConfig {
        model: ViewModel::Rigid,
        handedness: Handedness::Image,
        ..*config
    };
    if obs.len() < 3 {
        return Err(refuse(format!(
            "{} spots found: a pose needs 3 LEDs (2 are not checked by anything)",
            obs.len()
        )));
    }
    let ee = layout.positions();
    let (usable, crowded) = uncrowded(obs);
    let (candidates, tests) = plane::candidates(&usable, &ee, layout.min_spacing());
    let id = decide(
        candidates,
        tests,
        &usable,
        layout,
        &config_context(&config, layout),
    );
    restore_indices(id, &crowded, obs.len())
}

/// Whether two assignments are the same hypothesis: no LED or spot matched differently.
fn consistent(a: &[Match], b: &[Match]) -> bool {
    a.iter()
        .all(|x| b.iter().all(|y| (x.led == y.led) == (x.spot == y.spot)))
}

/// Whether `b` is `a` up to one of the layout's `perms` (LED permutations).
fn equivalent(a: &[Match], b: &[Match], perms: &[Vec<usize>]) -> bool {
    perms.iter().any(|p| {
        let mapped: Vec<Match> = a
            .iter()
            .map(|m| Match {
                led: p[m.led],
                spot: m.spot,
            })
            .collect();
        consistent(&mapped, b)
    })
}

/// Score every candidate, pick the best verified one and check its margin and its
/// significance against the clutter (`tests` hypotheses were examined).
fn decide(
    candidates: Vec<Vec<Match>>,
    tests: usize,
    obs: &[Observation],
    layout: &LedLayout,
    ctx: &Context<'_>,
) -> Result<Identification> {
    let ee = layout.positions();
    let mut seen = std::collections::HashSet::new();
    let mut scored: Vec<Scored> = Vec::new();
    for mut c in candidates {
        c.sort_unstable();
        if c.is_empty() || !seen.insert(c.clone()) {
            continue;
        }
        if let Some(s) = score(&c, obs, &ee, ctx) {
            scored.push(s);
        }
    }
    // One noise level for every comparison: that of the verified assignment explaining
    // the most LEDs (a partial assignment fits its few points better, and at its variance
    // factor the complete one would look worse than it is).
    let lambda = scored
        .iter()
        .filter(|s| s.rejected.is_none())
        .max_by(|a, b| {
            a.matches
                .len()
                .cmp(&b.matches.len())
                .then(b.cost(b.lambda).total_cmp(&a.cost(a.lambda)))
        })
        .map_or(1.0, |s| s.lambda);
    let best = scored
        .iter()
        .enumerate()
        .filter(|(_, s)| s.rejected.is_none())
        .min_by(|a, b| a.1.cost(lambda).total_cmp(&b.1.cost(lambda)))
        .map(|(i, _)| i);
    let Some(best) = best else {
        // Report the reason of the most complete assignment.
        let reason = scored
            .iter()
            .max_by_key(|s| s.matches.len())
            .and_then(|s| s.rejected.clone())
            .unwrap_or_else(|| "no group of spots forms a view of the layout".into());
        return Err(refuse(reason));
    };
    // Rotations always map a view onto an equally possible view; reflections only when
    // either handedness is allowed.
    let perms: Vec<Vec<usize>> = layout
        .symmetries()
        .into_iter()
        .filter(|s| !s.reflection || matches!(ctx.handedness, Handedness::Any))
        .map(|s| s.permutation)
        .collect();
    let b = &scored[best];
    let cost = b.cost(lambda);
    let mut margin = f64::INFINITY;
    for (i, s) in scored.iter().enumerate() {
        if i == best
            || s.rejected
                .as_deref()
                .is_some_and(|r| r.contains("mirrored"))
            || consistent(&b.matches, &s.matches)
            || equivalent(&b.matches, &s.matches, &perms)
        {
            continue;
        }
        margin = margin.min(s.cost(lambda) - cost);
    }
    if margin < MARGIN {
        return Err(refuse(format!(
            "several assignments of spots to LEDs fit almost equally well (cost {cost:.1} \
             against {:.1}): the layout's view is ambiguous among these spots",
            cost + margin
        )));
    }
    let nfa = verify::false_alarms(b, tests, obs, &ee, ctx);
    if nfa > verify::MAX_FALSE_ALARMS {
        return Err(refuse(format!(
            "{} LEDs matched among {} spots, but chance alone would match as many about \
             {nfa:.2} times in this search (too many stray spots for so few LEDs)",
            b.matches.len(),
            obs.len()
        )));
    }
    let mut matches = b.matches.clone();
    matches.sort_by_key(|m| m.led);
    Ok(Identification {
        rms: b.rms(),
        matches,
        ambiguous: !perms.is_empty(),
        excluded: b.excluded.clone(),
        variance_factor: b.lambda,
        margin,
        false_alarms: nfa,
    })
}

/// Greedy nearest matching of predicted LED positions to observations within `tol`
/// (one LED per observation), using the spatial index. Returns the matches and the sum
/// of squared distances.
pub(crate) fn match_predictions(
    pred: &[Option<Point2<f64>>],
    grid: &spatial::Grid,
    tol: f64,
) -> (Vec<Match>, f64) {
    let mut cand: Vec<(f64, usize, usize)> = Vec::new();
    for (l, p) in pred.iter().enumerate() {
        let Some(p) = p else { continue };
        grid.within(p, tol, |s, d| cand.push((d, l, s)));
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut led_used = vec![false; pred.len()];
    let mut spot_used = std::collections::HashSet::new();
    let mut out = Vec::new();
    let mut ss = 0.0;
    for (d, l, s) in cand {
        if !led_used[l] && !spot_used.contains(&s) {
            led_used[l] = true;
            spot_used.insert(s);
            out.push(Match { led: l, spot: s });
            ss += d * d;
        }
    }
    out.sort_unstable();
    (out, ss)
}
