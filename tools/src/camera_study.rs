//! Issue 15's tilt study: the bias of the centroid model (a blob's centre taken as the
//! image of its circle's centre, what OpenCV's `calibrateCamera` assumes on
//! `findCirclesGrid` centres) against spotcal-camera's feature model (the distorted
//! image's area centroid), on rendered views ([`crate::camera_scene`]).
//!
//! Five tilt bands (10-20, ..., 50-60 degrees); per band `trials` trials of 15 views,
//! each rendered, detected once and calibrated twice on the same spots (k1 k2, no
//! cross-validation): with the target's true radius (ours) and with radius 0 (the
//! centroid model). Trial `k` is seeded with `seed * 1_000_003 + k` in every band: the
//! bands share their trials' view directions, rolls, distances and noise levels and
//! differ in the tilt (paired). Trials run in parallel (rayon), each with its own
//! ChaCha8 stream, so the output does not depend on the thread count.

use std::fmt::Write as _;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use spotcal::camera::{CalibrationConfig, CameraCalibration, DistortionModel, calibrate};
use spotcal::geometry::camera::Camera;
use spotcal::geometry::nalgebra::{Isometry3, Point2};
use spotcal::spots::Spot;

use crate::camera_scene::{self, TRUTH};

/// The tilt bands, degrees.
pub const BANDS: [(f64, f64); 5] = [
    (10.0, 20.0),
    (20.0, 30.0),
    (30.0, 40.0),
    (40.0, 50.0),
    (50.0, 60.0),
];
/// Views per trial.
pub const VIEWS: usize = 15;
/// Read noise of each view, DN: uniform in this range.
pub const NOISE_DN: (f64, f64) = (0.5, 1.0);
/// The methods, in the order of [`Trial::methods`].
pub const METHODS: [&str; 2] = ["ours", "centroid"];
/// The parameters, in the order of the estimates and sigmas.
pub const PARAMS: [&str; 6] = ["fx", "fy", "cx", "cy", "k1", "k2"];

/// One method's calibration in one trial.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Fit {
    /// fx, fy, cx, cy (px), k1, k2 minus the truth.
    pub error: [f64; 6],
    /// Their reported standard deviations.
    pub sigma: [f64; 6],
    /// Views used of [`VIEWS`].
    pub used: usize,
    /// The fit's RMS residual, px.
    pub rms_px: f64,
    /// Projection error against the true camera where there are data, px
    /// ([`camera_scene::projection_error`] with the detected centres).
    pub projection_px: f64,
    /// The same over the whole image (k1, k2 extrapolated into the corners), px.
    pub projection_whole_px: f64,
}

/// One trial: both methods on the same detected spots.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Trial {
    /// Index into [`BANDS`].
    pub band: usize,
    /// Trial index within the band.
    pub trial: usize,
    /// The trial's seed.
    pub seed: u64,
    /// Each method's fit (in the order of [`METHODS`]), or why it failed.
    pub methods: [Result<Fit, String>; 2],
}

/// One (band, method) row of the summary.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Row {
    /// The band, degrees.
    pub tilt: (f64, f64),
    /// [`METHODS`] entry.
    pub method: &'static str,
    /// Trials whose calibration succeeded, of `trials`.
    pub ok: usize,
    /// Trials run.
    pub trials: usize,
    /// Views used over the successful trials.
    pub used: usize,
    /// Mean error of each parameter (fx, fy, cx, cy px; k1, k2).
    pub mean_error: [f64; 6],
    /// Mean reported standard deviation of each parameter.
    pub mean_sigma: [f64; 6],
    /// Mean z = error / reported sigma.
    pub mean_z: [f64; 6],
    /// RMS z.
    pub rms_z: [f64; 6],
    /// Mean RMS residual of the fits, px.
    pub rms_px: f64,
    /// Mean projection error against the true camera where there are data, px.
    pub projection_px: f64,
    /// Mean projection error over the whole image, px.
    pub projection_whole_px: f64,
}

/// The seed of trial `k` (the same in every band).
pub fn trial_seed(seed: u64, k: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(k as u64)
}

fn fit(cal: &CameraCalibration, truth: &Camera, centres: &[Point2<f64>]) -> Result<Fit, String> {
    let k = cal.camera.intrinsics;
    let d = cal.camera.distortion.to_opencv();
    let est = [k.fu, k.fv, k.u0, k.v0, d[0], d[1]];
    let sd = cal.std();
    if sd.len() < 6 {
        return Err(format!("{} standard deviations, expected 6", sd.len()));
    }
    let mut error = [0.0; 6];
    let mut sigma = [0.0; 6];
    for i in 0..6 {
        error[i] = est[i] - TRUTH[i];
        sigma[i] = sd[i];
    }
    Ok(Fit {
        error,
        sigma,
        used: cal.views.iter().filter(|v| v.used).count(),
        rms_px: cal.rms_px,
        projection_px: camera_scene::projection_error(&cal.camera, truth, Some(centres)),
        projection_whole_px: camera_scene::projection_error(&cal.camera, truth, None),
    })
}

/// One trial of `band`: 15 views rendered, detected, calibrated by both methods. A
/// failed calibration is the trial's result for that method; a failed render or
/// detection is an error.
pub fn trial(band: usize, k: usize, seed: u64) -> Result<Trial, String> {
    let tilt = BANDS[band];
    let truth = camera_scene::true_camera()?;
    let target = camera_scene::target()?;
    let detector = camera_scene::detector()?;
    let s = trial_seed(seed, k);
    let mut rng = ChaCha8Rng::seed_from_u64(s);
    // Poses and noise levels first: they are the same draws in every band.
    let poses: Vec<Isometry3<f64>> = (0..VIEWS)
        .map(|_| camera_scene::pose(&mut rng, tilt))
        .collect();
    let noise: Vec<f64> = (0..VIEWS)
        .map(|_| rng.random_range(NOISE_DN.0..NOISE_DN.1))
        .collect();
    let mut spots: Vec<Vec<Spot>> = Vec::with_capacity(VIEWS);
    for (p, &n) in poses.iter().zip(&noise) {
        let px = camera_scene::render_view(&truth, p, &target, n, &mut rng)?;
        spots.push(camera_scene::detect(
            &camera_scene::to_bytes(&px),
            &detector,
        )?);
    }
    let refs: Vec<&[Spot]> = spots.iter().map(Vec::as_slice).collect();
    let centres: Vec<Point2<f64>> = spots.iter().flatten().map(|s| s.centre).collect();
    let config = CalibrationConfig::default()
        .model(DistortionModel::K1K2)
        .cross_validate(false);
    let mut centroid_target = target.clone();
    centroid_target.radius = 0.0;
    let size = [camera_scene::WIDTH, camera_scene::HEIGHT];
    let run = |t| {
        calibrate(&refs, t, size, &config)
            .map_err(|e| e.to_string())
            .and_then(|c| fit(&c, &truth, &centres))
    };
    Ok(Trial {
        band,
        trial: k,
        seed: s,
        methods: [run(&target), run(&centroid_target)],
    })
}

/// Run the study: `trials` per band; progress on stderr.
///
/// # Errors
/// A render or detection that failed, as text.
pub fn run(seed: u64, trials: usize, progress: bool) -> Result<Vec<Trial>, String> {
    let jobs: Vec<(usize, usize)> = (0..BANDS.len())
        .flat_map(|b| (0..trials).map(move |k| (b, k)))
        .collect();
    let bar = if progress {
        let b = ProgressBar::new(jobs.len() as u64);
        if let Ok(style) =
            ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} trials {elapsed}")
        {
            b.set_style(style);
        }
        b.set_prefix("camera study");
        b
    } else {
        ProgressBar::hidden()
    };
    let out: Vec<Result<Trial, String>> = jobs
        .par_iter()
        .map(|&(b, k)| {
            let r = trial(b, k, seed);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    out.into_iter().collect()
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// The summary: one row per band and method, over the trials whose calibration
/// succeeded.
pub fn summary(trials: &[Trial]) -> Vec<Row> {
    let mut rows = Vec::new();
    for (b, &tilt) in BANDS.iter().enumerate() {
        let band: Vec<&Trial> = trials.iter().filter(|t| t.band == b).collect();
        for (m, &method) in METHODS.iter().enumerate() {
            let fits: Vec<&Fit> = band
                .iter()
                .filter_map(|t| t.methods[m].as_ref().ok())
                .collect();
            let (mut mean_error, mut mean_sigma) = ([0.0; 6], [0.0; 6]);
            let (mut mean_z, mut rms_z) = ([0.0; 6], [0.0; 6]);
            for i in 0..6 {
                mean_error[i] = mean(fits.iter().map(|f| f.error[i]));
                mean_sigma[i] = mean(fits.iter().map(|f| f.sigma[i]));
                mean_z[i] = mean(fits.iter().map(|f| f.error[i] / f.sigma[i]));
                rms_z[i] = mean(fits.iter().map(|f| (f.error[i] / f.sigma[i]).powi(2))).sqrt();
            }
            rows.push(Row {
                tilt,
                method,
                ok: fits.len(),
                trials: band.len(),
                used: fits.iter().map(|f| f.used).sum(),
                mean_error,
                mean_sigma,
                mean_z,
                rms_z,
                rms_px: mean(fits.iter().map(|f| f.rms_px)),
                projection_px: mean(fits.iter().map(|f| f.projection_px)),
                projection_whole_px: mean(fits.iter().map(|f| f.projection_whole_px)),
            });
        }
    }
    rows
}

/// The two markdown tables of the summary: mean errors and projection error; mean z
/// (RMS z) of each parameter.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| tilt (deg) | model | trials | views used | fx error (px) | fy error (px) | fx sigma (px) | cx error (px) | cy error (px) | k1 error | k2 error | RMS residual (px) | projection error (px) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let e = r.mean_error;
        let _ = writeln!(
            s,
            "| {:.0}-{:.0} | {} | {}/{} | {}/{} | {:+.3} | {:+.3} | {:.4} | {:+.3} | {:+.3} | {:+.1e} | {:+.1e} | {:.4} | {:.4} |",
            r.tilt.0,
            r.tilt.1,
            r.method,
            r.ok,
            r.trials,
            r.used,
            r.ok * VIEWS,
            e[0],
            e[1],
            r.mean_sigma[0],
            e[2],
            e[3],
            e[4],
            e[5],
            r.rms_px,
            r.projection_px
        );
    }
    s.push_str(
        "\n| tilt (deg) | model | fx mean z (RMS) | fy mean z (RMS) | cx mean z (RMS) | cy mean z (RMS) | k1 mean z (RMS) | k2 mean z (RMS) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = write!(s, "| {:.0}-{:.0} | {} |", r.tilt.0, r.tilt.1, r.method);
        for i in 0..6 {
            let _ = write!(s, " {:+.2} ({:.2}) |", r.mean_z[i], r.rms_z[i]);
        }
        s.push('\n');
    }
    s
}

/// Write `study-camera.csv` (the summary), `study-camera-trials.csv` (every trial and
/// method) and `study-camera.svg` (mean z of fx and fy against the tilt, both methods)
/// into `dir`.
///
/// # Errors
/// A file that cannot be written, or the plot's drawing error, as text.
pub fn write(trials: &[Trial], rows: &[Row], dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut csv = String::from("tilt_min_deg,tilt_max_deg,method,ok,trials,views_used");
    for p in PARAMS {
        let _ = write!(csv, ",{p}_mean_error,{p}_mean_sigma,{p}_mean_z,{p}_rms_z");
    }
    csv.push_str(",rms_px,projection_px,projection_whole_px\n");
    for r in rows {
        let _ = write!(
            csv,
            "{},{},{},{},{},{}",
            r.tilt.0, r.tilt.1, r.method, r.ok, r.trials, r.used
        );
        for i in 0..6 {
            let _ = write!(
                csv,
                ",{:.6e},{:.6e},{:.4},{:.4}",
                r.mean_error[i], r.mean_sigma[i], r.mean_z[i], r.rms_z[i]
            );
        }
        let _ = writeln!(
            csv,
            ",{:.6},{:.6},{:.6}",
            r.rms_px, r.projection_px, r.projection_whole_px
        );
    }
    let path = dir.join("study-camera.csv");
    std::fs::write(&path, csv).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut per = String::from("tilt_min_deg,tilt_max_deg,trial,seed,method,views_used");
    for p in PARAMS {
        let _ = write!(per, ",{p}_error,{p}_sigma");
    }
    per.push_str(",rms_px,projection_px,projection_whole_px,error\n");
    for t in trials {
        let (lo, hi) = BANDS[t.band];
        for (m, r) in t.methods.iter().enumerate() {
            let _ = write!(per, "{lo},{hi},{},{},{}", t.trial, t.seed, METHODS[m]);
            match r {
                Ok(f) => {
                    let _ = write!(per, ",{}", f.used);
                    for i in 0..6 {
                        let _ = write!(per, ",{:.6e},{:.6e}", f.error[i], f.sigma[i]);
                    }
                    let _ = writeln!(
                        per,
                        ",{:.6},{:.6},{:.6},",
                        f.rms_px, f.projection_px, f.projection_whole_px
                    );
                }
                Err(e) => {
                    // Empty fields up to the last, the reason (one line, quoted).
                    let reason: String = e
                        .chars()
                        .map(|c| if c == '"' || c.is_control() { ' ' } else { c })
                        .collect();
                    let _ = writeln!(per, "{}\"{reason}\"", ",".repeat(17));
                }
            }
        }
    }
    let path = dir.join("study-camera-trials.csv");
    std::fs::write(&path, per).map_err(|e| format!("{}: {e}", path.display()))?;
    plot(trials, rows, &dir.join("study-camera.svg"))
}

/// Mean z of fx and fy against the band's centre, both methods, with +-1 and the zero
/// line; and the mean errors in px. Each trial's value is a small ring beside its mean.
fn plot(trials: &[Trial], rows: &[Row], svg: &Path) -> Result<(), String> {
    let root = SVGBackend::new(svg, (1000, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 2));
    let x = |r: &Row| 0.5 * (r.tilt.0 + r.tilt.1);
    let series: [(&str, usize, &str, RGBColor); 4] = [
        ("ours", 0, "ours fx", BLUE),
        ("ours", 1, "ours fy", CYAN),
        ("centroid", 0, "centroid fx", RED),
        ("centroid", 1, "centroid fy", MAGENTA),
    ];
    for (pi, panel) in panels.iter().enumerate() {
        let value = |r: &Row, i: usize| {
            if pi == 0 {
                r.mean_z[i]
            } else {
                r.mean_error[i]
            }
        };
        let trial_value = |f: &Fit, i: usize| {
            if pi == 0 {
                f.error[i] / f.sigma[i]
            } else {
                f.error[i]
            }
        };
        let vals: Vec<f64> = rows
            .iter()
            .flat_map(|r| [value(r, 0), value(r, 1)])
            .chain(trials.iter().flat_map(|t| {
                t.methods
                    .iter()
                    .filter_map(|m| m.as_ref().ok())
                    .flat_map(|f| [trial_value(f, 0), trial_value(f, 1)])
            }))
            .filter(|v| v.is_finite())
            .collect();
        // z: at least +-1 shown; errors: zero shown.
        let base = if pi == 0 { 1.0 } else { 0.0 };
        let lo = vals.iter().copied().fold(-base, f64::min);
        let hi = vals.iter().copied().fold(base, f64::max);
        let pad = 0.08 * (hi - lo);
        let (caption, y_desc) = if pi == 0 {
            (
                "(a) mean z = error / reported sigma (rings: each trial)",
                "z",
            )
        } else {
            ("(b) mean error of fx, fy (rings: each trial)", "px")
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(10.0..60.0, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("tilt (degrees), band centre")
            .y_desc(y_desc)
            .draw()
            .map_err(|e| e.to_string())?;
        let guides: &[f64] = if pi == 0 { &[-1.0, 0.0, 1.0] } else { &[0.0] };
        for &g in guides {
            let style = if g == 0.0 {
                BLACK.stroke_width(1)
            } else {
                BLACK.mix(0.4).stroke_width(1)
            };
            chart
                .draw_series(LineSeries::new([(10.0, g), (60.0, g)], style))
                .map_err(|e| e.to_string())?;
        }
        for (k, &(method, i, _, colour)) in series.iter().enumerate() {
            let m = METHODS.iter().position(|&n| n == method).unwrap_or(0);
            // The trials a little to the side of their band's centre, one side per series.
            let dx = (k as f64 - 1.5) * 0.8;
            let pts: Vec<(f64, f64)> = trials
                .iter()
                .filter_map(|t| {
                    let f = t.methods[m].as_ref().ok()?;
                    let (lo, hi) = BANDS[t.band];
                    let v = trial_value(f, i);
                    v.is_finite().then_some((0.5 * (lo + hi) + dx, v))
                })
                .collect();
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 2, colour.mix(0.6))))
                .map_err(|e| e.to_string())?;
        }
        for (method, i, label, colour) in series {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.method == method && value(r, i).is_finite())
                .map(|r| (x(r), value(r, i)))
                .collect();
            crate::plot::draw_marked_line(&mut chart, &pts, label, colour)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn fit(fx_error: f64) -> Fit {
        Fit {
            error: [fx_error, -0.1, 0.0, 0.0, 1e-4, -1e-4],
            sigma: [0.1, 0.05, 0.1, 0.1, 1e-4, 1e-4],
            used: VIEWS,
            rms_px: 0.01,
            projection_px: 0.002,
            projection_whole_px: 0.02,
        }
    }

    #[test]
    fn summary_tables_and_csv_hold_every_band_method_and_failure() {
        let trials = vec![
            Trial {
                band: 0,
                trial: 0,
                seed: trial_seed(1, 0),
                methods: [Ok(fit(0.1)), Ok(fit(-0.3))],
            },
            Trial {
                band: 0,
                trial: 1,
                seed: trial_seed(1, 1),
                methods: [Ok(fit(-0.1)), Err("not \"identified\"\nat all".into())],
            },
        ];
        let rows = summary(&trials);
        assert_eq!(rows.len(), BANDS.len() * METHODS.len());
        let (ours, centroid) = (&rows[0], &rows[1]);
        assert_eq!((ours.ok, ours.trials, ours.used), (2, 2, 2 * VIEWS));
        assert!(ours.mean_z[0].abs() < 1e-12 && (ours.rms_z[0] - 1.0).abs() < 1e-12);
        assert!((ours.mean_z[1] + 2.0).abs() < 1e-12);
        assert_eq!((centroid.ok, centroid.trials), (1, 2));
        assert!((centroid.mean_error[0] + 0.3).abs() < 1e-12);
        // Bands without trials: no numbers, no panic.
        assert_eq!(rows[2].ok, 0);
        assert!(rows[2].mean_z[0].is_nan());
        let md = markdown(&rows);
        assert_eq!(md.lines().filter(|l| l.starts_with("| 10-20 |")).count(), 4);
        let dir = std::env::temp_dir().join(format!("spotcal-camera-study-{}", std::process::id()));
        write(&trials, &rows, &dir).unwrap();
        let csv = std::fs::read_to_string(dir.join("study-camera.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + rows.len());
        let per = std::fs::read_to_string(dir.join("study-camera-trials.csv")).unwrap();
        let fields: Vec<usize> = per.lines().map(|l| l.split(',').count()).collect();
        assert_eq!(fields.len(), 1 + 4);
        assert!(fields.iter().all(|&n| n == fields[0]), "{per}");
        assert!(
            per.lines()
                .last()
                .unwrap()
                .ends_with("\"not  identified  at all\"")
        );
        assert!(dir.join("study-camera.svg").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
