//! The structure of Neumayr et al. 2011, tables 1-3, on rendered scenes:
//! 1. calibration repeatability: recalibrate with fresh noise, measure the calibration
//!    pose each time;
//! 2. pose at a displaced position: one calibration, repeated measurements of one pose;
//! 3. a commanded move: the measured displacement between two poses against the command.
//!
//! Each row gives mean, max and standard deviation of `|measured - reference|` per
//! component, for both calibration methods (centre ML and contours).

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal::planar::stats::{PoseStats, pose_stats};
use spotcal::planar::{
    CalibrationConfig, CalibrationMethod, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal::spots::{Detector, DetectorConfig, FrameView};

use crate::led_scene::LedCamera;

/// One table row.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct StudyRow {
    /// Table number (1-3).
    pub table: u32,
    /// Calibration method.
    pub method: &'static str,
    /// The statistics.
    pub stats: PoseStats,
    /// The signed errors (a, b, phi) of each repetition.
    pub errors: Vec<[f64; 3]>,
}

/// The layout of the study (7 LEDs, 3 mm radius, asymmetric; the planar tests' scene).
pub fn study_layout() -> Result<LedLayout, String> {
    Ok(spotcal_testkit::planar::layout(3.0))
}

fn shoot(
    cam: &LedCamera,
    layout: &LedLayout,
    pose: &PlanarPose,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<spotcal::spots::Spot>, String> {
    let px = cam.render(layout, pose, &[], 0, rng)?;
    let detector = Detector::new(DetectorConfig::default()).map_err(|e| e.to_string())?;
    detect_rendered(cam, &px, &detector)
}

/// Detect the spots of a rendered frame of `cam` (8-bit values as f64).
pub(crate) fn detect_rendered(
    cam: &LedCamera,
    px: &[f64],
    detector: &Detector,
) -> Result<Vec<spotcal::spots::Spot>, String> {
    let bytes: Vec<u8> = px.iter().map(|&v| v as u8).collect();
    let view = FrameView::new(&bytes, cam.width as usize, cam.height as usize)
        .map_err(|e| e.to_string())?;
    detector.detect_view(&view).map_err(|e| e.to_string())
}

/// Run the study with `trials` repetitions per table; progress on stderr.
pub fn run(seed: u64, trials: usize) -> Result<Vec<StudyRow>, String> {
    let cam = LedCamera::default();
    let layout = study_layout()?;
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0).map_err(|e| e.to_string())?;
    let displaced = PlanarPose::new(40.0, 720.0, 0.3).map_err(|e| e.to_string())?;
    let moved = PlanarPose::new(-20.0, 705.0, -0.2).map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    for (method, name) in [
        (CalibrationMethod::CentreMl, "centre_ml"),
        (CalibrationMethod::Contours, "contours"),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = CalibrationConfig::default().method(method);
        let cal_at = |rng: &mut ChaCha8Rng| -> Result<_, String> {
            let spots = shoot(&cam, &layout, &cal_pose, rng)?;
            calibrate(&spots, &layout, cal_pose, &cfg).map_err(|e| e.to_string())
        };
        let meas = |cal: &spotcal::planar::Calibration,
                    pose: &PlanarPose,
                    rng: &mut ChaCha8Rng|
         -> Result<PlanarPose, String> {
            let spots = shoot(&cam, &layout, pose, rng)?;
            measure(&spots, cal, 0.01)
                .map(|m| m.pose)
                .map_err(|e| e.to_string())
        };
        eprintln!("study: {name}: table 1 (calibration repeatability), {trials} trials");
        let mut t1 = Vec::new();
        for _ in 0..trials {
            let cal = cal_at(&mut rng)?;
            t1.push(meas(&cal, &cal_pose, &mut rng)?);
        }
        eprintln!("study: {name}: table 2 (displaced pose)");
        let cal = cal_at(&mut rng)?;
        let mut t2 = Vec::new();
        for _ in 0..trials {
            t2.push(meas(&cal, &displaced, &mut rng)?);
        }
        eprintln!("study: {name}: table 3 (commanded move)");
        let command = PlanarPose::new(
            moved.a - displaced.a,
            moved.b - displaced.b,
            moved.phi - displaced.phi,
        )
        .map_err(|e| e.to_string())?;
        let mut t3 = Vec::new();
        for _ in 0..trials {
            let (p, q) = (
                meas(&cal, &displaced, &mut rng)?,
                meas(&cal, &moved, &mut rng)?,
            );
            t3.push(
                PlanarPose::new(q.a - p.a, q.b - p.b, q.phi - p.phi).map_err(|e| e.to_string())?,
            );
        }
        for (table, m, reference) in [
            (1, &t1, &cal_pose),
            (2, &t2, &displaced),
            (3, &t3, &command),
        ] {
            let errors = m
                .iter()
                .map(|p| [p.a - reference.a, p.b - reference.b, p.phi - reference.phi])
                .collect();
            rows.push(StudyRow {
                table,
                method: name,
                stats: pose_stats(m, reference),
                errors,
            });
        }
    }
    Ok(rows)
}

/// Write `tables.csv`, `errors.csv` and `errors.svg` into `dir`.
pub fn write(rows: &[StudyRow], dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut t = String::from("table,method,component,mean,max,std,count\n");
    let mut e = String::from("table,method,trial,err_a_mm,err_b_mm,err_phi_rad\n");
    for r in rows {
        for (c, s) in [
            ("a_mm", r.stats.a),
            ("b_mm", r.stats.b),
            ("phi_rad", r.stats.phi),
        ] {
            let _ = writeln!(
                t,
                "{},{},{c},{:.6e},{:.6e},{:.6e},{}",
                r.table, r.method, s.mean, s.max, s.std, r.stats.count
            );
        }
        for (k, x) in r.errors.iter().enumerate() {
            let _ = writeln!(
                e,
                "{},{},{k},{:.6e},{:.6e},{:.6e}",
                r.table, r.method, x[0], x[1], x[2]
            );
        }
    }
    std::fs::write(dir.join("tables.csv"), t).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("errors.csv"), e).map_err(|e| e.to_string())?;
    // Scatter of the a and b errors, in micrometres, per table and method.
    let svg = dir.join("errors.svg");
    let root = SVGBackend::new(&svg, (900, 320)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let lim = rows
        .iter()
        .flat_map(|r| r.errors.iter())
        .map(|x| x[0].abs().max(x[1].abs()) * 1e3)
        .fold(1.0, f64::max)
        * 1.1;
    let panels = root.split_evenly((1, 3));
    for (i, panel) in panels.iter().enumerate() {
        let table = i as u32 + 1;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("table {table}: errors in a, b (um)"),
                ("sans-serif", 14),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(-lim..lim, -lim..lim)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("a")
            .y_desc("b")
            .draw()
            .map_err(|e| e.to_string())?;
        for r in rows.iter().filter(|r| r.table == table) {
            let colour = if r.method == "contours" { RED } else { BLUE };
            chart
                .draw_series(
                    r.errors
                        .iter()
                        .map(|x| Circle::new((x[0] * 1e3, x[1] * 1e3), 2, colour.filled())),
                )
                .map_err(|e| e.to_string())?
                .label(r.method)
                .legend(move |(x, y)| Circle::new((x, y), 3, colour.filled()));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
