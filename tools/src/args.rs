//! Command-line hardening shared by the `spotcal-tools` subcommands: ranged counts,
//! the noise sweep `FROM:TO:STEP`, and clap errors folded into the contract's one line.
//!
//! Every count option has a range, checked when clap parses it (before anything is
//! allocated) and stated in its `--help` text. The maxima keep each command within
//! minutes and a few hundred MB: a count of 1e11 would otherwise ask the allocator for
//! terabytes and abort, which the contract forbids ("never a panic").

use clap::error::{ContextKind, ContextValue, ErrorKind};

/// `homography-pairs --n`: a homography needs 4 pairs; 100,000 pairs are ~100 MB of JSON
/// in memory.
pub(crate) const PAIRS: (usize, usize) = (4, 100_000);
/// `demo --poses`: the kinematic calibration needs 7; each pose is rendered and measured
/// (~25 ms), so 1000 poses take about half a minute.
pub(crate) const DEMO_POSES: (usize, usize) = (7, 1000);
/// `demo --held-out`: direct kinematics only, cheap.
pub(crate) const DEMO_HELD_OUT: (usize, usize) = (1, 100_000);
/// `noise-study laser --trials`.
pub(crate) const LASER_TRIALS: (usize, usize) = (1, 10_000);
/// `noise-study laser --noise`: at most this many levels.
pub(crate) const NOISE_LEVELS: usize = 1000;
/// `noise-study laser --noise`: the largest level, px (beyond it nothing is measured).
pub(crate) const MAX_NOISE_PX: f64 = 1000.0;
/// `noise-study laser`: levels x trials (one job each, ~1 ms), about a minute.
pub(crate) const LASER_JOBS: usize = 1_000_000;
/// `laser-samples --orientations` (10 samples each).
pub(crate) const ORIENTATIONS: (usize, usize) = (1, 1000);
/// `study-planar --trials` (~0.1 s each).
pub(crate) const PLANAR_TRIALS: (usize, usize) = (1, 1000);
/// `render-leds --strays`: 100,000 take ~10 s to render.
pub(crate) const STRAYS: (usize, usize) = (0, 100_000);
/// `study-pdtpm --trials`.
pub(crate) const PDTPM_TRIALS: (usize, usize) = (1, 1000);
/// `study-pdtpm --poses`: the greedy pick from 10x as many candidates grows with the
/// square of the count (1000 poses: ~20 s per trial).
pub(crate) const PDTPM_POSES: (usize, usize) = (7, 1000);
/// `study-pdtpm`: trials x poses, a few minutes at most.
pub(crate) const PDTPM_WORK: usize = 10_000;
/// `camera-renders --views`: each view is rendered exactly (~1 s), so 200 views take a
/// few minutes (on 2 cores about 2).
pub(crate) const CAMERA_VIEWS: (usize, usize) = (1, 200);
/// `study-camera --trials`: per band; each trial renders 15 views (~1 s each) in each of
/// the 5 bands, so 25 trials are 1875 views, about 15 minutes on 2 cores.
pub(crate) const CAMERA_TRIALS: (usize, usize) = (1, 25);
/// `camera-renders --tilt-min, --tilt-max`, degrees: beyond 80 the discs are slivers.
pub(crate) const CAMERA_TILT_DEG: (f64, f64) = (0.0, 80.0);
/// `camera-renders --noise`, DN (the discs are 180 DN on 30 DN).
pub(crate) const CAMERA_NOISE_DN: (f64, f64) = (0.0, 100.0);
/// `pdtpm-measurements --poses`: fewer than 7 are allowed (test data for the
/// calibration's own "not enough measurements" error).
pub(crate) const MEASUREMENT_POSES: (usize, usize) = (1, 100_000);

/// A clap value parser for a count in `range` (inclusive). Accepts a plain integer or an
/// integral number in exponent form (`1e3`), so that `1e11` is reported as out of range
/// rather than as a parse failure.
pub(crate) fn count(
    range: (usize, usize),
) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync + 'static {
    move |s: &str| {
        let (lo, hi) = range;
        let t = s.trim();
        let value = match t.parse::<u128>() {
            Ok(v) => Some(v),
            Err(_) => t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0 && v.fract() == 0.0)
                // Saturating: anything beyond u128 is out of range anyway.
                .map(|v| v as u128),
        };
        match value {
            Some(v) if v >= lo as u128 && v <= hi as u128 => Ok(v as usize),
            Some(_) => Err(format!("must be from {lo} to {hi}")),
            None => Err(format!("expected a whole number from {lo} to {hi}")),
        }
    }
}

/// A clap value parser for a finite number in `[lo, hi]` (`unit` for the message): the
/// scene options (focal length, distance, blur, noise), whose extremes would overflow a
/// render or write non-finite output.
pub(crate) fn within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("must be a number from {lo} to {hi} {unit}")),
    }
}

/// The noise levels of `FROM:TO:STEP` (px): `0 <= FROM <= TO <= MAX_NOISE_PX`, `STEP > 0`,
/// at most [`NOISE_LEVELS`] levels. The count is checked in floating point before the
/// levels are built: `0:1:1e-300` would be 1e300 levels.
pub(crate) fn noise_range(s: &str) -> Result<(f64, f64, f64), String> {
    let v: Vec<f64> = s
        .split(':')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|e| format!("--noise: {s:?}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let [from, to, step] = v[..] else {
        return Err(format!(
            "--noise: {s:?}: expected FROM:TO:STEP (three numbers, px)"
        ));
    };
    if !(from >= 0.0 && to >= from && to <= MAX_NOISE_PX && step > 0.0 && step.is_finite()) {
        return Err(format!(
            "--noise: {s}: expected 0 <= FROM <= TO <= {MAX_NOISE_PX} px and STEP > 0"
        ));
    }
    // The same count as `laser_study::sweep_values`, in f64 (no overflow).
    let levels = ((to - from) / step + 1e-9).floor() + 1.0;
    if !(levels <= NOISE_LEVELS as f64) {
        return Err(format!(
            "--noise: {s}: {levels:.3e} levels, at most {NOISE_LEVELS} (use a larger STEP)"
        ));
    }
    Ok((from, to, step))
}

/// The number of noise levels of a range accepted by [`noise_range`].
pub(crate) fn noise_levels((from, to, step): (f64, f64, f64)) -> usize {
    // Bounded by NOISE_LEVELS: the cast cannot saturate.
    (((to - from) / step + 1e-9).floor() as usize).saturating_add(1)
}

/// A clap error as the contract's one line (without the program name): the offending
/// argument's name first where clap knows it (`--noise: ...`), the message up to clap's
/// usage block, folded onto one line.
pub(crate) fn clap_error_line(e: &clap::Error) -> String {
    // "--poses <POSES>": the option itself.
    let first = |s: &str| s.split_whitespace().next().map(str::to_owned);
    let name = match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(s)) => first(s),
        Some(ContextValue::Strings(v)) => v.first().and_then(|s| first(s)),
        _ => None,
    };
    let value = match e.get(ContextKind::InvalidValue) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        _ => None,
    };
    let body = match (e.kind(), std::error::Error::source(e), value) {
        // "--poses: invalid value '0': must be from 7 to 1000", without clap's repeat of
        // the option and its value name.
        (ErrorKind::ValueValidation, Some(src), Some(v)) => format!("invalid value '{v}': {src}"),
        _ => {
            let text = e.to_string();
            let head = text.split("\n\n").next().unwrap_or("invalid arguments");
            head.split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
                .trim_start_matches("error: ")
                .to_owned()
        }
    };
    let body = body.split_whitespace().collect::<Vec<_>>().join(" ");
    match name {
        Some(n) if !body.starts_with(&format!("{n}:")) => format!("{n}: {body}"),
        _ => body,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn counts_are_ranged_and_accept_exponent_form() {
        let c = count((7, 1000));
        assert_eq!(c("40"), Ok(40));
        assert_eq!(c("1e3"), Ok(1000));
        assert_eq!(c("1e11").unwrap_err(), "must be from 7 to 1000");
        assert!(c("100000000000000000000000000000000000000000").is_err());
        assert!(c("0").is_err());
        assert!(c("-1").is_err());
        assert!(c("2.5").is_err());
        assert!(c("nan").is_err());
    }

    #[test]
    fn noise_sweeps_are_bounded_before_allocation() {
        assert_eq!(noise_range("0:1:0.1"), Ok((0.0, 1.0, 0.1)));
        assert_eq!(noise_levels((0.0, 1.0, 0.1)), 11);
        assert_eq!(noise_levels((0.0, 0.5, 0.5)), 2);
        for bad in [
            "0:1:1e-300",
            "0:1e300:1",
            "-1",
            "-1:1:0.1",
            "1:0:0.1",
            "0:1:0",
            "0:inf:1",
            "nan:1:1",
            "0:1",
        ] {
            let e = noise_range(bad).unwrap_err();
            assert!(e.starts_with("--noise: "), "{bad}: {e}");
        }
    }
}
