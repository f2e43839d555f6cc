//! Hu & Chang 2012, figures 6 and 7, reproduced: relative errors of `base_from_camera`
//! against the pixel noise (0-1 px, 50 samples) and against the number of samples
//! (30-120 at 0.5 px), for the laser method (the paper's closed form, and our refined
//! estimate) and for the Dornaika-Horaud AX=YB baseline (closed form, and refinement
//! on the reprojection error), with the laser estimate's efficiency against the
//! Cramér-Rao bound. Trials run in parallel (rayon), each with its own seeded ChaCha8
//! stream, so the output does not depend on the thread count.

use std::fmt::Write as _;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{DMatrix, Isometry3};
use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use spotcal::geometry::pnp::{PnpConfig, solve_pnp};
use spotcal::geometry::rotation::rotation_vector_from_rotation;
use spotcal::handeye::{self, HandEyeConfig, HandEyePose, ReprojectionConfig, ReprojectionView};
use spotcal::laser::{CalibrationConfig, RelativeErrors, calibrate, plan_precision};

use crate::laser_scene::{
    laser_samples, object_views, paper_camera, paper_ee_from_target, paper_truth, reference_object,
};

/// Which axis a study varies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sweep {
    /// Figure 6: pixel noise, 5 orientations (50 samples).
    Noise,
    /// Figure 7: orientations 3-12 (30-120 samples) at 0.5 px.
    Samples,
}

/// Errors of one trial, relative (fractions), `[rotation, translation]`.
#[derive(Debug, Clone, Copy, Default)]
struct Trial {
    laser_closed: Option<[f64; 2]>,
    laser_refined: Option<[f64; 2]>,
    dh_closed: Option<[f64; 2]>,
    dh_refined: Option<[f64; 2]>,
    /// Refined laser: squared errors of the rotation (local, rad^2) and T (mm^2), and the
    /// Cramér-Rao bound's traces of the same blocks.
    laser_sq: Option<[f64; 4]>,
}

/// One row of a study table.
#[derive(Debug, Clone)]
pub struct Row {
    /// The swept value (noise px, or samples).
    pub x: f64,
    /// Method: `laser` or `dornaika`.
    pub method: &'static str,
    /// Stage: `closed_form` or `refined`.
    pub stage: &'static str,
    /// Mean relative rotation error, percent.
    pub rotation_pct: f64,
    /// Mean relative translation error, percent.
    pub translation_pct: f64,
    /// Trials that produced an estimate.
    pub ok: usize,
    /// Trials run.
    pub trials: usize,
    /// For the refined laser estimate: `sqrt(mean(|e|^2 / trace(CRB)))` over trials for
    /// the rotation (rad, local) and the translation (mm); 1 is efficient.
    pub crb_ratio: Option<[f64; 2]>,
}

fn rel(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> [f64; 2] {
    let e = RelativeErrors::of(est, truth);
    [e.rotation, e.translation]
}

fn trial(sweep: Sweep, x: f64, seed: u64) -> Result<Trial, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (sigma, orientations) = match sweep {
        Sweep::Noise => (x, 5),
        Sweep::Samples => (0.5, (x / 10.0).round() as usize),
    };
    let camera = paper_camera()?;
    let truth = paper_truth(&mut rng)?;
    let samples = laser_samples(&camera, &truth, orientations, sigma, &mut rng)?;
    let mut t = Trial::default();
    if let Ok(cal) = calibrate(&camera, &samples, &CalibrationConfig::default()) {
        if let Ok(cf) = &cal.closed_form {
            t.laser_closed = Some(rel(&cf.params.base_from_camera, &truth.base_from_camera));
        }
        t.laser_refined = Some(rel(&cal.params.base_from_camera, &truth.base_from_camera));
        if sigma > 0.0 {
            let poses: Vec<_> = samples.iter().map(|s| s.base_from_ee).collect();
            if let Ok(crb) = plan_precision(&camera, &truth, &poses, sigma) {
                let c: &DMatrix<f64> = &crb.covariance;
                let dr = rotation_vector_from_rotation(
                    &(truth
                        .base_from_camera
                        .rotation
                        .to_rotation_matrix()
                        .inverse()
                        * cal.params.base_from_camera.rotation.to_rotation_matrix()),
                );
                let dt = cal.params.base_from_camera.translation.vector
                    - truth.base_from_camera.translation.vector;
                let tr = |k: usize| c[(k, k)] + c[(k + 1, k + 1)] + c[(k + 2, k + 2)];
                t.laser_sq = Some([dr.norm_squared(), dt.norm_squared(), tr(0), tr(3)]);
            }
        }
    }
    // The baseline: the same camera and base; an object on the hand.
    let camera_from_base = truth.base_from_camera.inverse();
    let ee_from_target = paper_ee_from_target();
    let views = object_views(
        &camera,
        &camera_from_base,
        &ee_from_target,
        orientations,
        sigma,
        &mut rng,
    )?;
    let object = reference_object();
    let mut poses = Vec::with_capacity(views.len());
    for v in &views {
        if let Ok(p) = solve_pnp(&camera, &object, &v.pixels, &PnpConfig::default()) {
            poses.push(HandEyePose::new(v.base_from_ee, p.camera_from_object));
        }
    }
    let truth_bfc = truth.base_from_camera;
    if poses.len() == views.len()
        && let Ok(closed) = handeye::closed_form(&poses, &HandEyeConfig::default())
    {
        t.dh_closed = Some(rel(&closed.camera_from_base.inverse(), &truth_bfc));
        let rv: Vec<ReprojectionView> = views
            .iter()
            .map(|v| {
                ReprojectionView::new(v.base_from_ee, v.pixels.iter().map(|p| Some(*p)).collect())
            })
            .collect();
        if let Ok(r) = handeye::refine_reprojection(
            &camera,
            &object,
            &rv,
            &closed,
            &ReprojectionConfig::default(),
        ) {
            t.dh_refined = Some(rel(&r.camera_from_base.inverse(), &truth_bfc));
        }
    }
    Ok(t)
}

/// A study line: method, stage and how to read its errors from a trial.
type Stage = (&'static str, &'static str, fn(&Trial) -> Option<[f64; 2]>);

/// The swept values of a study.
pub fn sweep_values(sweep: Sweep, noise: (f64, f64, f64)) -> Vec<f64> {
    match sweep {
        Sweep::Noise => {
            let (from, to, step) = noise;
            let n = ((to - from) / step + 1e-9).floor() as usize;
            // Rounded to 1e-9 so that 0.1 steps print as 0.3, not 0.30000000000000004.
            (0..=n)
                .map(|k| ((from + step * k as f64) * 1e9).round() / 1e9)
                .collect()
        }
        Sweep::Samples => (3..=12).map(|m| 10.0 * m as f64).collect(),
    }
}

/// Run a study: `trials` per swept value, trial `k` of value `i` seeded with
/// `seed * 1_000_003 + i * 10_007 + k`. Progress goes to stderr.
pub fn run(
    sweep: Sweep,
    values: &[f64],
    trials: usize,
    seed: u64,
    progress: bool,
) -> Result<Vec<Row>, String> {
    let jobs: Vec<(usize, usize)> = (0..values.len())
        .flat_map(|i| (0..trials).map(move |k| (i, k)))
        .collect();
    let bar = if progress {
        let b = ProgressBar::new(jobs.len() as u64);
        if let Ok(style) =
            ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} trials {elapsed}")
        {
            b.set_style(style);
        }
        b.set_prefix(match sweep {
            Sweep::Noise => "noise study",
            Sweep::Samples => "samples study",
        });
        b
    } else {
        ProgressBar::hidden()
    };
    let results: Vec<Result<Trial, String>> = jobs
        .par_iter()
        .map(|&(i, k)| {
            let s = seed
                .wrapping_mul(1_000_003)
                .wrapping_add((i as u64) * 10_007 + k as u64);
            let r = trial(sweep, values[i], s);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (i, &x) in values.iter().enumerate() {
        let ts: Vec<Trial> = results[i * trials..(i + 1) * trials]
            .iter()
            .cloned()
            .collect::<Result<_, _>>()?;
        let stages: [Stage; 4] = [
            ("laser", "closed_form", |t| t.laser_closed),
            ("laser", "refined", |t| t.laser_refined),
            ("dornaika", "closed_form", |t| t.dh_closed),
            ("dornaika", "refined", |t| t.dh_refined),
        ];
        for (method, stage, get) in stages {
            let v: Vec<[f64; 2]> = ts.iter().filter_map(get).collect();
            let n = v.len().max(1) as f64;
            let crb_ratio = if method == "laser" && stage == "refined" {
                let sq: Vec<[f64; 4]> = ts.iter().filter_map(|t| t.laser_sq).collect();
                if sq.is_empty() {
                    None
                } else {
                    // Each trial has its own design, so normalise per trial:
                    // sqrt(mean(|e|^2 / trace(CRB))) is 1 for an efficient estimator.
                    let n = sq.len() as f64;
                    let r = sq.iter().map(|q| q[0] / q[2]).sum::<f64>() / n;
                    let t = sq.iter().map(|q| q[1] / q[3]).sum::<f64>() / n;
                    Some([r.sqrt(), t.sqrt()])
                }
            } else {
                None
            };
            rows.push(Row {
                x,
                method,
                stage,
                rotation_pct: 100.0 * v.iter().map(|e| e[0]).sum::<f64>() / n,
                translation_pct: 100.0 * v.iter().map(|e| e[1]).sum::<f64>() / n,
                ok: v.len(),
                trials,
                crb_ratio,
            });
        }
    }
    Ok(rows)
}

/// Write `DIR/<name>.csv` and `DIR/<name>.svg` (two panels: closed form, refined; both
/// methods, rotation and translation errors).
pub fn write(rows: &[Row], sweep: Sweep, dir: &Path, name: &str) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let xname = match sweep {
        Sweep::Noise => "noise_px",
        Sweep::Samples => "samples",
    };
    let mut csv = format!(
        "{xname},method,stage,rotation_err_pct,translation_err_pct,ok,trials,rms_over_crb_rotation,rms_over_crb_translation\n"
    );
    for r in rows {
        let (a, b) = r.crb_ratio.map_or((String::new(), String::new()), |c| {
            (format!("{:.4}", c[0]), format!("{:.4}", c[1]))
        });
        let _ = writeln!(
            csv,
            "{},{},{},{:.6},{:.6},{},{},{a},{b}",
            r.x, r.method, r.stage, r.rotation_pct, r.translation_pct, r.ok, r.trials
        );
    }
    let csv_path = dir.join(format!("{name}.csv"));
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let svg = dir.join(format!("{name}.svg"));
    let root = SVGBackend::new(&svg, (1000, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 2));
    let xs: Vec<f64> = rows.iter().map(|r| r.x).collect();
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    for (panel, stage) in panels.iter().zip(["closed_form", "refined"]) {
        let sel: Vec<&Row> = rows.iter().filter(|r| r.stage == stage).collect();
        let ymax = sel
            .iter()
            .flat_map(|r| [r.rotation_pct, r.translation_pct])
            .filter(|v| v.is_finite())
            .fold(0.1, f64::max)
            * 1.1;
        let title = match stage {
            "closed_form" => "(a) closed-form solution",
            _ => "(b) nonlinear optimisation",
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{title}: relative error (%)"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), 0.0..ymax)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(xname)
            .y_desc("%")
            .draw()
            .map_err(|e| e.to_string())?;
        let series: [(&str, &str, bool, RGBColor); 4] = [
            ("laser", "laser R", false, RED),
            ("laser", "laser T", true, MAGENTA),
            ("dornaika", "Dornaika-Horaud R", false, BLUE),
            ("dornaika", "Dornaika-Horaud T", true, CYAN),
        ];
        for (method, label, is_t, colour) in series {
            let pts: Vec<(f64, f64)> = sel
                .iter()
                .filter(|r| r.method == method)
                .map(|r| {
                    (
                        r.x,
                        if is_t {
                            r.translation_pct
                        } else {
                            r.rotation_pct
                        },
                    )
                })
                .collect();
            crate::plot::draw_marked_line(&mut chart, &pts, label, colour)?;
        }
        crate::plot::draw_legend(&mut chart)?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
