//! A simulated PDTPM whose true geometry differs from its nominal one, with commanded
//! poses, motor readings quantised to steps and measured poses with the planar
//! pipeline's noise; and the seeded study of direct-kinematic accuracy before and after
//! kinematic calibration on held-out poses (Neumayr et al. 2011, sec. 4.4 and 5.4).
//! Everything uses spotcal-kinematics' own IK/DK.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spotcal::kinematics::calibration::{
    CalibrationConfig, Criterion, Measurement, Method, calibrate, identify, select_poses,
};
use spotcal::kinematics::{Geometry, PlanarPose, direct_nearest, inverse, nominal};

/// The true geometry: the nominal with every fixed edge and rail line moved by up to
/// 1 mm and turned by up to 0.3 deg, every scale off by up to 0.5 % and every offset by
/// up to 0.5 mm, uniformly (`spotcal_testkit::pdtpm::perturbed_truth`).
pub fn true_geometry(rng: &mut ChaCha8Rng) -> Result<Geometry, String> {
    Ok(spotcal_testkit::pdtpm::perturbed_truth(rng))
}

/// Commanded poses in the central workspace: a in [-60, 60] mm, b in [640, 760] mm,
/// phi in [-0.35, 0.35] rad (`spotcal_testkit::pdtpm::central_poses`).
pub fn commanded_poses(rng: &mut ChaCha8Rng, n: usize) -> Result<Vec<PlanarPose>, String> {
    Ok(spotcal_testkit::pdtpm::central_poses(rng, n))
}

/// What the robot and the camera report at commanded poses: the true IK readings
/// rounded to whole motor steps, and the true pose plus Gaussian noise `pose_std`
/// (a, b in mm, phi in rad).
pub fn measure(
    truth: &Geometry,
    poses: &[PlanarPose],
    pose_std: [f64; 3],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Measurement>, String> {
    let n: Vec<Normal<f64>> = pose_std
        .iter()
        .map(|s| Normal::new(0.0, *s).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    poses
        .iter()
        .map(|p| {
            let m = inverse(truth, p)
                .map_err(|e| e.to_string())?
                .readings
                .map(f64::round);
            let q = PlanarPose::new(
                p.a + n[0].sample(rng),
                p.b + n[1].sample(rng),
                p.phi + n[2].sample(rng),
            )
            .map_err(|e| e.to_string())?;
            Ok(Measurement::new(m, q))
        })
        .collect()
}

/// Signed DK errors `(a, b, phi)` of `g` at each pose: the truth's readings there, `g`'s
/// DK solution nearest the pose, minus the pose.
pub fn dk_error_list(
    g: &Geometry,
    truth: &Geometry,
    poses: &[PlanarPose],
) -> Result<Vec<[f64; 3]>, String> {
    poses
        .iter()
        .map(|p| {
            let m = inverse(truth, p).map_err(|e| e.to_string())?.readings;
            let est = direct_nearest(g, &m, p)
                .map_err(|e| e.to_string())?
                .ok_or("held-out pose unreachable")?;
            Ok([
                est.a - p.a,
                est.b - p.b,
                spotcal::planar::wrap(est.phi - p.phi),
            ])
        })
        .collect()
}

/// DK errors of `g` against the truth on poses: `[mean mm, max mm, mean rad, max rad]`.
pub fn dk_errors(g: &Geometry, truth: &Geometry, poses: &[PlanarPose]) -> Result<[f64; 4], String> {
    let mut e = [0.0; 4];
    for x in dk_error_list(g, truth, poses)? {
        let d = x[0].hypot(x[1]);
        let f = x[2].abs();
        e[0] += d;
        e[1] = e[1].max(d);
        e[2] += f;
        e[3] = e[3].max(f);
    }
    let n = poses.len().max(1) as f64;
    e[0] /= n;
    e[2] /= n;
    Ok(e)
}

/// One study row.
#[derive(Debug, Clone)]
pub struct StudyRow {
    /// Trial index.
    pub trial: usize,
    /// `ik`, `implicit`, `ik-unweighted` or `implicit-unweighted`.
    pub method: &'static str,
    /// `random` or `greedy-d` pose selection.
    pub selection: &'static str,
    /// DK errors of the nominal geometry on held-out poses.
    pub before: [f64; 4],
    /// DK errors of the calibrated geometry.
    pub after: [f64; 4],
    /// Identified parameters, condition number, O1, O3.
    pub rank: usize,
    /// Condition number of the identification Jacobian.
    pub condition: f64,
    /// O1 index.
    pub o1: f64,
    /// O3 index.
    pub o3: f64,
    /// Whitened RMS residual after calibration.
    pub normalised_rms: f64,
}

/// The study: per trial a new true geometry, `n_train` measured poses (random, or the
/// greedy D-optimal pick of them from 10x as many candidates) and 50 held-out poses;
/// both residual models.
pub fn run(seed: u64, trials: usize, n_train: usize) -> Result<Vec<StudyRow>, String> {
    let cfg = CalibrationConfig::default();
    let mut rows = Vec::new();
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(7919).wrapping_add(trial as u64));
        let truth = true_geometry(&mut rng)?;
        let held = commanded_poses(&mut rng, 50)?;
        let cands = commanded_poses(&mut rng, 10 * n_train)?;
        let greedy = select_poses(&nominal(), &cands, n_train, Criterion::D, &cfg)
            .map_err(|e| e.to_string())?;
        let designs: [(&'static str, Vec<PlanarPose>); 2] = [
            ("random", cands[..n_train].to_vec()),
            ("greedy-d", greedy.iter().map(|&i| cands[i]).collect()),
        ];
        let before = dk_errors(&nominal(), &truth, &held)?;
        for (selection, train) in &designs {
            let data = measure(&truth, train, cfg.pose_std, &mut rng)?;
            for (method, m, w) in [
                ("ik", Method::InverseKinematic, true),
                ("implicit", Method::Implicit, true),
                ("ik-unweighted", Method::InverseKinematic, false),
                ("implicit-unweighted", Method::Implicit, false),
            ] {
                let c = cfg.method(m).weighted(w);
                let cal = calibrate(&nominal(), &data, &c).map_err(|e| e.to_string())?;
                let id = identify(&nominal(), &data, &c).map_err(|e| e.to_string())?;
                rows.push(StudyRow {
                    trial,
                    method,
                    selection,
                    before,
                    after: dk_errors(&cal.geometry, &truth, &held)?,
                    rank: id.rank,
                    condition: id.condition,
                    o1: id.o1,
                    o3: id.o3,
                    normalised_rms: cal.normalised_rms,
                });
            }
        }
    }
    Ok(rows)
}

/// One line of the study's summary.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Residual model (see [`StudyRow::method`]).
    pub method: &'static str,
    /// Pose selection.
    pub selection: &'static str,
    /// Means over trials of the nominal's held-out `[mean mm, max mm, mean rad, max rad]`.
    pub before: [f64; 4],
    /// The same for the calibrated geometry.
    pub after: [f64; 4],
    /// Mean condition number.
    pub condition: f64,
    /// Mean O1.
    pub o1: f64,
}

/// Summary per (method, selection): means over trials of the held-out mean and max
/// errors, before and after.
pub fn summary(rows: &[StudyRow]) -> Vec<Summary> {
    let mut out = Vec::new();
    for method in ["ik", "implicit", "ik-unweighted", "implicit-unweighted"] {
        for selection in ["random", "greedy-d"] {
            let sel: Vec<&StudyRow> = rows
                .iter()
                .filter(|r| r.method == method && r.selection == selection)
                .collect();
            let n = sel.len().max(1) as f64;
            let avg = |f: &dyn Fn(&StudyRow) -> [f64; 4]| {
                let mut a = [0.0; 4];
                for r in &sel {
                    let v = f(r);
                    for k in 0..4 {
                        a[k] += v[k] / n;
                    }
                }
                a
            };
            let cond = sel.iter().map(|r| r.condition).sum::<f64>() / n;
            let o1 = sel.iter().map(|r| r.o1).sum::<f64>() / n;
            out.push(Summary {
                method,
                selection,
                before: avg(&|r| r.before),
                after: avg(&|r| r.after),
                condition: cond,
                o1,
            });
        }
    }
    out
}

/// Write `DIR/pdtpm.csv` (one row per trial, method, selection) and `DIR/pdtpm.svg`
/// (held-out max DK position error before vs after, log scale).
pub fn write(rows: &[StudyRow], dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut csv = String::from(
        "trial,method,selection,before_mean_mm,before_max_mm,before_mean_rad,before_max_rad,after_mean_mm,after_max_mm,after_mean_rad,after_max_rad,rank,condition,o1,o3,normalised_rms\n",
    );
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{:.4e},{:.4e},{:.4e},{:.4}",
            r.trial,
            r.method,
            r.selection,
            r.before[0],
            r.before[1],
            r.before[2],
            r.before[3],
            r.after[0],
            r.after[1],
            r.after[2],
            r.after[3],
            r.rank,
            r.condition,
            r.o1,
            r.o3,
            r.normalised_rms
        );
    }
    std::fs::write(dir.join("pdtpm.csv"), csv).map_err(|e| e.to_string())?;
    let svg = dir.join("pdtpm.svg");
    let root = SVGBackend::new(&svg, (700, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let ymin = rows
        .iter()
        .map(|r| r.after[1])
        .fold(f64::INFINITY, f64::min)
        .max(1e-6)
        * 0.5;
    let ymax = rows
        .iter()
        .map(|r| r.before[1])
        .fold(0.0, f64::max)
        .max(ymin * 10.0)
        * 2.0;
    let n = rows.iter().map(|r| r.trial).max().unwrap_or(0) as f64 + 1.0;
    let mut chart = crate::plot::index_log_chart(
        &root,
        "PDTPM: held-out max DK position error (mm)",
        n,
        (ymin, ymax),
        ("trial", "mm"),
    )?;
    let series: [(&str, &str, &str, RGBColor); 3] = [
        ("ik", "random", "nominal", BLACK),
        ("ik", "random", "calibrated, IK residuals", RED),
        ("implicit", "random", "calibrated, implicit model", BLUE),
    ];
    for (k, (method, selection, label, colour)) in series.into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.method == method && r.selection == selection)
            .map(|r| {
                (
                    r.trial as f64,
                    if k == 0 { r.before[1] } else { r.after[1] },
                )
            })
            .collect();
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    }
    crate::plot::draw_legend(&mut chart)?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
