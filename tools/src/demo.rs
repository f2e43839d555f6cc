//! The end-to-end demo (`spotcal-tools demo`): the whole mission on simulated hardware.
//!
//! 1. A PDTPM whose true geometry differs from its nominal one ([`crate::pdtpm_sim`]).
//! 2. A camera looking at the LED plate on the end effector: render the plate at the
//!    calibration pose, calibrate the camera (`spotcal-planar`).
//! 3. Command poses; the robot moves by its true geometry, each image is rendered and
//!    the pose measured with the planar pipeline, with its covariance.
//! 4. Calibrate the kinematics from readings and measured poses; DK accuracy on held-out
//!    poses before and after, as the paper's tables (mean, max, std of |error|).
//! 5. The laser eye-to-hand-workspace calibration on the paper's protocol: the 13
//!    parameters beside the truth, as the paper's table I.
//! 6. Everything written under one folder: images, JSON, CSV, SVG.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spotcal::io;

use crate::Failure;
use spotcal::kinematics::calibration::{self, Measurement};
use spotcal::kinematics::{PlanarPose, direct_nearest, inverse, nominal};
use spotcal::laser::precision::reported_values;
use spotcal::laser::{CalibrationConfig as LaserConfig, LaserParams};
use spotcal::planar::{CalibrationConfig, calibrate, measure};
use spotcal::spots::{Detector, DetectorConfig};

use crate::led_scene::LedCamera;
use crate::{laser_scene, pdtpm_sim, planar_study};

/// Options of [`run`]. Defaults are the README's demo.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct DemoConfig {
    /// Seed of everything (ChaCha8). Default 2011.
    pub seed: u64,
    /// Commanded (measured) poses for the kinematic calibration. Default 40.
    pub poses: usize,
    /// Held-out poses for the accuracy table. Default 30.
    pub held_out: usize,
    /// Pixel noise of the laser spots, px. Default 0.5.
    pub laser_noise_px: f64,
    /// Write the rendered images (PNG). Default true.
    pub images: bool,
    /// Print progress on stderr. Default true.
    pub progress: bool,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            seed: 2011,
            poses: 40,
            held_out: 30,
            laser_noise_px: 0.5,
            images: true,
            progress: true,
        }
    }
}

/// Mean, max and standard deviation of |error| for a, b (mm) and phi (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorStats {
    /// `[mean, max, std]` of |a error|, mm.
    pub a: [f64; 3],
    /// Same for b, mm.
    pub b: [f64; 3],
    /// Same for phi, rad.
    pub phi: [f64; 3],
}

fn stats(errors: &[[f64; 3]]) -> ErrorStats {
    let n = errors.len().max(1) as f64;
    let comp = |k: usize| {
        let v: Vec<f64> = errors.iter().map(|e| e[k].abs()).collect();
        let mean = v.iter().sum::<f64>() / n;
        let max = v.iter().copied().fold(0.0, f64::max);
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        [mean, max, var.sqrt()]
    };
    ErrorStats {
        a: comp(0),
        b: comp(1),
        phi: comp(2),
    }
}

/// One row of the laser table (the paper's table I).
#[derive(Debug, Clone)]
pub struct LaserRow {
    /// Parameter name.
    pub name: &'static str,
    /// Unit (deg or mm).
    pub unit: &'static str,
    /// True value.
    pub truth: f64,
    /// The paper's closed form (NaN if it failed).
    pub closed_form: f64,
    /// The refined estimate.
    pub refined: f64,
    /// Its reported standard deviation.
    pub std: f64,
}

/// What the demo computed.
#[derive(Debug, Clone)]
pub struct DemoReport {
    /// Camera calibration: RMS of the calibration fit, px.
    pub camera_rms_px: f64,
    /// Errors of the measured poses against the robot's true poses.
    pub pose_measurement: ErrorStats,
    /// DK errors on held-out poses with the nominal geometry.
    pub before: ErrorStats,
    /// DK errors on held-out poses with the calibrated geometry.
    pub after: ErrorStats,
    /// Identified kinematic parameters.
    pub identifiable: usize,
    /// Condition number of the identification Jacobian.
    pub condition: f64,
    /// The laser table.
    pub laser: Vec<LaserRow>,
    /// The laser fit's RMS, px.
    pub laser_rms_px: f64,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The output folder and every file written into it.
struct Written {
    dir: PathBuf,
    files: Vec<PathBuf>,
}

impl Written {
    /// The path of `name` in the folder, recorded as written.
    fn record(&mut self, name: &str) -> PathBuf {
        let p = self.dir.join(name);
        self.files.push(p.clone());
        p
    }
    // Writing fails on the output folder (full, read-only): bad input, exit 2.
    fn json(&mut self, name: &str, v: &serde_json::Value) -> Result<(), Failure> {
        let p = self.record(name);
        io::write_json(v, Some(&p)).map_err(|e| Failure::Input(e.to_string()))
    }
    fn text(&mut self, name: &str, text: &str) -> Result<(), Failure> {
        let p = self.record(name);
        std::fs::write(&p, text).map_err(|e| Failure::Input(format!("{}: {e}", p.display())))
    }
    fn image(&mut self, name: &str, px: &[f64], width: u32, height: u32) -> Result<(), Failure> {
        let p = self.record(name);
        spotcal::render::to_gray8(px, width, height)
            .map_err(|e| e.to_string())?
            .save(&p)
            .map_err(|e| Failure::Input(format!("{}: {e}", p.display())))
    }
}

fn note(progress: bool, msg: &str) {
    if progress {
        eprintln!("demo: {msg}");
    }
}

fn laser_rows(truth: &LaserParams, cal: &spotcal::laser::LaserCalibration) -> Vec<LaserRow> {
    // The table's order is `reported_values`' order; angles (0-2, 6-7) in degrees.
    let vals = |p: &LaserParams| -> [f64; 13] {
        let mut v = reported_values(p);
        for k in [0, 1, 2, 6, 7] {
            v[k] = v[k].to_degrees();
        }
        v
    };
    let s = &cal.std;
    let deg = |r: f64| r.to_degrees();
    let stds = [
        deg(s.base_from_camera_rotation_rad[0]),
        deg(s.base_from_camera_rotation_rad[1]),
        deg(s.base_from_camera_rotation_rad[2]),
        s.base_from_camera_translation[0],
        s.base_from_camera_translation[1],
        s.base_from_camera_translation[2],
        deg(s.direction_ee_rad[0]),
        deg(s.direction_ee_rad[1]),
        s.origin_ee[0],
        s.origin_ee[1],
        s.plane[0],
        s.plane[1],
        s.plane[2],
    ];
    let names = [
        ("theta (base_from_camera)", "deg"),
        ("phi (base_from_camera)", "deg"),
        ("psi (base_from_camera)", "deg"),
        ("T_x", "mm"),
        ("T_y", "mm"),
        ("T_z", "mm"),
        ("beam theta", "deg"),
        ("beam phi", "deg"),
        ("origin y", "mm"),
        ("origin z", "mm"),
        ("plane a_x", "mm"),
        ("plane a_y", "mm"),
        ("plane a_z", "mm"),
    ];
    let t = vals(truth);
    let r = vals(&cal.params);
    let c = cal
        .closed_form
        .as_ref()
        .map(|c| vals(&c.params))
        .unwrap_or([f64::NAN; 13]);
    (0..13)
        .map(|k| LaserRow {
            name: names[k].0,
            unit: names[k].1,
            truth: t[k],
            closed_form: c[k],
            refined: r[k],
            std: stds[k],
        })
        .collect()
}

/// Run the demo, writing into `out`.
///
/// # Errors
/// A message naming the step that failed.
pub fn run(config: &DemoConfig, out: &Path) -> Result<DemoReport, Failure> {
    std::fs::create_dir_all(out.join("images"))
        .map_err(|e| Failure::Input(format!("{}: {e}", out.display())))?;
    let mut files = Written {
        dir: out.to_path_buf(),
        files: Vec::new(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    // 1. The robot.
    note(
        config.progress,
        "1/6 a PDTPM whose true geometry differs from the nominal",
    );
    let truth = pdtpm_sim::true_geometry(&mut rng)?;
    let nominal = nominal();
    files.json("pdtpm_nominal.json", &io::geometry_json(&nominal))?;
    files.json("pdtpm_truth.json", &io::geometry_json(&truth))?;
    // 2. The camera.
    note(
        config.progress,
        "2/6 render the LED plate at the calibration pose, calibrate the camera",
    );
    let cam = LedCamera::default();
    let layout = planar_study::study_layout()?;
    let detector = Detector::new(DetectorConfig::default()).map_err(|e| e.to_string())?;
    let shoot = |pose: &PlanarPose,
                 name: Option<String>,
                 files: &mut Written,
                 rng: &mut ChaCha8Rng|
     -> Result<Vec<spotcal::spots::Spot>, Failure> {
        let px = cam.render(&layout, pose, &[], 0, rng)?;
        if let Some(n) = name {
            files.image(&format!("images/{n}"), &px, cam.width, cam.height)?;
        }
        Ok(planar_study::detect_rendered(&cam, &px, &detector)?)
    };
    let cal_pose = PlanarPose::new(0.0, 690.0, 0.0).map_err(|e| e.to_string())?;
    let img = |name: &str| config.images.then(|| name.to_string());
    let spots = shoot(&cal_pose, img("calibration.png"), &mut files, &mut rng)?;
    let camera_cal = calibrate(&spots, &layout, cal_pose, &CalibrationConfig::default())
        .map_err(|e| format!("camera calibration: {e}"))?;
    files.json(
        "camera_calibration.json",
        &io::calibration_json(&camera_cal),
    )?;
    files.json("led_layout.json", &io::layout_json(&layout))?;
    // 3. Commanded poses, measured by the camera.
    note(
        config.progress,
        &format!(
            "3/6 command {} poses, render and measure each",
            config.poses
        ),
    );
    let commanded = pdtpm_sim::commanded_poses(&mut rng, config.poses)?;
    let mut data = Vec::with_capacity(commanded.len());
    let mut meas_err = Vec::new();
    let mut csv = String::from(
        "pose,readings_1,readings_2,readings_3,true_a,true_b,true_phi,measured_a,measured_b,measured_phi,std_a,std_b,std_phi\n",
    );
    for (k, c) in commanded.iter().enumerate() {
        // The controller commands readings from the nominal model, in whole steps; the
        // robot moves by its true geometry.
        let m = inverse(&nominal, c)
            .map_err(|e| e.to_string())?
            .readings
            .map(f64::round);
        let actual = direct_nearest(&truth, &m, c)
            .map_err(|e| e.to_string())?
            .ok_or("commanded pose unreachable")?;
        let spots = shoot(
            &actual,
            img(&format!("pose_{k:02}.png")),
            &mut files,
            &mut rng,
        )?;
        let pm = measure(&spots, &camera_cal, 0.01).map_err(|e| format!("pose {k}: {e}"))?;
        meas_err.push([
            pm.pose.a - actual.a,
            pm.pose.b - actual.b,
            spotcal::planar::wrap(pm.pose.phi - actual.phi),
        ]);
        let sd = pm.std();
        let _ = writeln!(
            csv,
            "{k},{},{},{},{:.6},{:.6},{:.8},{:.6},{:.6},{:.8},{:.3e},{:.3e},{:.3e}",
            m[0],
            m[1],
            m[2],
            actual.a,
            actual.b,
            actual.phi,
            pm.pose.a,
            pm.pose.b,
            pm.pose.phi,
            sd[0],
            sd[1],
            sd[2]
        );
        data.push(Measurement::new(m, pm.pose).with_covariance(pm.covariance));
        if config.progress && (k + 1) % 10 == 0 {
            eprintln!("demo:     {} / {} poses measured", k + 1, commanded.len());
        }
    }
    files.text("poses.csv", &csv)?;
    files.json("pdtpm_measurements.json", &io::measurements_json(&data))?;
    // 4. Kinematic calibration.
    note(
        config.progress,
        "4/6 kinematic calibration from readings and measured poses",
    );
    let kc = calibration::calibrate(&nominal, &data, &calibration::CalibrationConfig::default())
        .map_err(|e| format!("kinematic calibration: {e}"))?;
    files.json("pdtpm_calibrated.json", &io::geometry_json(&kc.geometry))?;
    files.json(
        "pdtpm_calibration_report.json",
        &io::kinematic_calibration_json(&kc),
    )?;
    let held = pdtpm_sim::commanded_poses(&mut rng, config.held_out)?;
    let (eb, ea) = (
        pdtpm_sim::dk_error_list(&nominal, &truth, &held)?,
        pdtpm_sim::dk_error_list(&kc.geometry, &truth, &held)?,
    );
    let mut kcsv = String::from(
        "pose,nominal_err_a_mm,nominal_err_b_mm,nominal_err_phi_rad,calibrated_err_a_mm,calibrated_err_b_mm,calibrated_err_phi_rad\n",
    );
    for (k, (b, a)) in eb.iter().zip(&ea).enumerate() {
        let _ = writeln!(
            kcsv,
            "{k},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            b[0], b[1], b[2], a[0], a[1], a[2]
        );
    }
    files.text("dk_held_out.csv", &kcsv)?;
    // 5. The laser.
    note(
        config.progress,
        "5/6 laser eye-to-hand-workspace calibration on the paper's protocol",
    );
    let lcam = laser_scene::paper_camera()?;
    let ltruth = laser_scene::paper_truth(&mut rng)?;
    let samples = laser_scene::laser_samples(&lcam, &ltruth, 5, config.laser_noise_px, &mut rng)?;
    files.json("laser_samples.json", &io::laser_samples_json(&samples))?;
    files.json("laser_intrinsics.json", &io::intrinsics_json(&lcam))?;
    files.json("laser_truth.json", &io::laser_params_json(&ltruth))?;
    let lc = spotcal::laser::calibrate(&lcam, &samples, &LaserConfig::default())
        .map_err(|e| format!("laser calibration: {e}"))?;
    files.json("laser_calibration.json", &io::laser_calibration_json(&lc))?;
    // 6. Plots.
    note(config.progress, "6/6 plots");
    plot(&eb, &ea, &lc, &files.record("demo.svg")).map_err(Failure::Input)?;
    Ok(DemoReport {
        camera_rms_px: camera_cal.rms_px,
        pose_measurement: stats(&meas_err),
        before: stats(&eb),
        after: stats(&ea),
        identifiable: kc.identifiability.rank,
        condition: kc.identifiability.condition,
        laser: laser_rows(&ltruth, &lc),
        laser_rms_px: lc.rms_px,
        files: files.files,
    })
}

fn plot(
    before: &[[f64; 3]],
    after: &[[f64; 3]],
    lc: &spotcal::laser::LaserCalibration,
    path: &Path,
) -> Result<(), String> {
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (left, right) = root.split_horizontally(560);
    let pos = |e: &[f64; 3]| e[0].hypot(e[1]);
    let lo = after
        .iter()
        .map(pos)
        .fold(f64::INFINITY, f64::min)
        .max(1e-7)
        * 0.5;
    let hi = before.iter().map(pos).fold(0.0, f64::max).max(lo * 10.0) * 2.0;
    let n = before.len() as f64;
    let mut chart = crate::plot::index_log_chart(
        &left,
        "PDTPM held-out DK position error (mm)",
        n,
        (lo, hi),
        ("held-out pose", "mm"),
    )?;
    for (label, data, colour) in [
        ("nominal geometry", before, BLACK),
        ("calibrated", after, RED),
    ] {
        chart
            .draw_series(
                data.iter()
                    .enumerate()
                    .map(|(k, e)| Circle::new((k as f64, pos(e)), 4, colour.filled())),
            )
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    }
    crate::plot::draw_legend(&mut chart)?;
    let res: Vec<(f64, f64)> = lc.residuals.iter().flatten().map(|r| (r.x, r.y)).collect();
    let lim = res
        .iter()
        .map(|p| p.0.abs().max(p.1.abs()))
        .fold(0.5, f64::max)
        * 1.2;
    let mut c2 = ChartBuilder::on(&right)
        .caption("laser spot residuals (px)", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(-lim..lim, -lim..lim)
        .map_err(|e| e.to_string())?;
    c2.configure_mesh()
        .x_desc("du")
        .y_desc("dv")
        .draw()
        .map_err(|e| e.to_string())?;
    c2.draw_series(res.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// The report as text: the accuracy tables and the laser table.
pub fn format(r: &DemoReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Camera calibration at (0, 690, 0): fit RMS {:.3} px",
        r.camera_rms_px
    );
    let row = |s: &mut String, name: &str, e: &ErrorStats| {
        let _ = writeln!(
            s,
            "  {name:<26} a {:>9.4} {:>9.4} {:>9.4} | b {:>9.4} {:>9.4} {:>9.4} | phi {:>9.2e} {:>9.2e} {:>9.2e}",
            e.a[0], e.a[1], e.a[2], e.b[0], e.b[1], e.b[2], e.phi[0], e.phi[1], e.phi[2]
        );
    };
    let _ = writeln!(
        s,
        "\nPose accuracy (mean, max, std of |error|; a, b in mm, phi in rad)"
    );
    row(&mut s, "camera-measured poses", &r.pose_measurement);
    row(&mut s, "DK, nominal geometry", &r.before);
    row(&mut s, "DK, calibrated geometry", &r.after);
    let _ = writeln!(
        s,
        "  identifiable parameters {} of 24, condition number {:.0}; held-out max position error {:.4} -> {:.4} mm",
        r.identifiable,
        r.condition,
        r.before.a[1].hypot(r.before.b[1]),
        r.after.a[1].hypot(r.after.b[1])
    );
    let _ = writeln!(
        s,
        "\nLaser eye-to-hand-workspace calibration (Hu & Chang table I layout), fit RMS {:.3} px",
        r.laser_rms_px
    );
    let _ = writeln!(
        s,
        "  {:<26} {:>4} {:>11} {:>11} {:>11} {:>9}",
        "parameter", "unit", "truth", "closed form", "refined", "sigma"
    );
    for l in &r.laser {
        let _ = writeln!(
            s,
            "  {:<26} {:>4} {:>11.3} {:>11.3} {:>11.3} {:>9.3}",
            l.name, l.unit, l.truth, l.closed_form, l.refined, l.std
        );
    }
    s
}
