//! `spotcal-tools`: synthetic data for spotcal (see `../shared/cli-contract.md`).

mod args;

use std::path::PathBuf;
use std::process::ExitCode;

use spotcal_tools::Failure;

use clap::{Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use spotcal::io;
use spotcal_tools::plane_scene::PlaneScene;

/// Synthetic data, noise studies and the demo of spotcal.
#[derive(Parser)]
#[command(name = "spotcal-tools", version, about, allow_negative_numbers = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The end-to-end demo: simulated PDTPM, camera calibration, pose measurement,
    /// kinematic calibration, laser calibration; everything written under --out.
    Demo(DemoArgs),
    /// Point pairs of a camera viewing a plane: input for `spotcal homography`.
    HomographyPairs(PairsArgs),
    /// Render the LED plate at a pose as a camera sees it, with ground truth.
    RenderLeds(LedArgs),
    /// Neumayr et al. 2011 tables 1-3 on renders: CSV and SVG into --out.
    StudyPlanar(StudyArgs),
    /// Noise studies of the calibration methods.
    #[command(subcommand)]
    NoiseStudy(NoiseStudy),
    /// Laser samples of the paper's simulation protocol: input for `spotcal laser calibrate`.
    LaserSamples(LaserSamplesArgs),
    /// PDTPM kinematic calibration study: DK accuracy on held-out poses before and after,
    /// IK residuals vs implicit model, random vs greedy pose selection: CSV + SVG.
    StudyPdtpm(PdtpmStudyArgs),
    /// A simulated PDTPM's measurements (quantised readings, noisy measured poses): input
    /// for `spotcal pdtpm calibrate`, with the nominal and true geometries.
    PdtpmMeasurements(PdtpmMeasurementsArgs),
    /// Renders of a circle grid through a known camera: input for `spotcal camera
    /// calibrate`, with the target file and the truth (camera and poses).
    CameraRenders(CameraRendersArgs),
    /// Camera calibration tilt study: the centroid model (OpenCV's) against spotcal's
    /// feature model on renders, 5 tilt bands: CSV, SVG and a markdown table.
    StudyCamera(CameraStudyArgs),
    /// Eye-in-hand renders: a camera on the hand viewing an asymmetric circle grid, with
    /// the images, target.json, intrinsics.json, robot_poses.json and truth.json (input
    /// for `spotcal handeye --setup eye-in-hand --target --intrinsics --robot-poses`).
    HandeyeRenders(HandeyeRendersArgs),
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct HandeyeRendersArgs {
    /// Views, 1 to 200 (about 0.3 s each; hand-eye needs at least 3).
    #[arg(long, default_value_t = 15, value_parser = args::count(args::CAMERA_VIEWS))]
    views: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Read noise, DN, 0 to 100 (dark circles 180 DN below a 225 DN ground).
    #[arg(long, default_value_t = 1.0, value_parser = args::within(args::CAMERA_NOISE_DN.0, args::CAMERA_NOISE_DN.1, "DN"))]
    noise: f64,
    /// Output folder: view-001.png ..., target.json, intrinsics.json, robot_poses.json,
    /// truth.json.
    #[arg(long)]
    out: PathBuf,
}

fn handeye_renders(a: &HandeyeRendersArgs) -> Result<(), Failure> {
    use rayon::prelude::*;
    use spotcal_tools::{camera_scene, handeye_scene as scene};
    make_dir(&a.out)?;
    let cam = camera_scene::true_camera()?;
    let target = scene::target()?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let views: Vec<_> = (0..a.views)
        .map(|_| scene::camera_from_target(&mut rng, &target))
        .collect();
    let names: Vec<String> = (1..=a.views).map(|i| format!("view-{i:03}.png")).collect();
    views
        .par_iter()
        .zip(&names)
        .enumerate()
        .map(|(i, (p, name))| -> Result<(), Failure> {
            let mut r = ChaCha8Rng::seed_from_u64(
                a.seed.wrapping_mul(1_000_003).wrapping_add(i as u64 + 1),
            );
            // Bright discs on 40 DN, then the negative: dark circles on 215 DN.
            let px = camera_scene::render_view(&cam, p, &target, a.noise, &mut r)?;
            let px: Vec<f64> = px.iter().map(|v| 255.0 - v).collect();
            let path = a.out.join(name);
            spotcal::render::to_gray8(&px, camera_scene::WIDTH, camera_scene::HEIGHT)
                .map_err(|e| Failure::Compute(e.to_string()))?
                .save(&path)
                .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
        })
        .collect::<Result<Vec<()>, Failure>>()?;
    let robot: Vec<(String, _)> = names
        .iter()
        .zip(&views)
        .map(|(n, b)| (n.clone(), scene::base_from_ee(b)))
        .collect();
    let truth = json!({
        "ee_from_camera": io::rigid_json(&scene::ee_from_camera()),
        "base_from_target": io::rigid_json(&scene::base_from_target()),
        "views": names.iter().zip(&views).map(|(n, b)| json!({
            "image": n, "camera_from_target": io::rigid_json(b),
        })).collect::<Vec<_>>(),
        "noise_dn": a.noise,
        "seed": a.seed,
    });
    let w = |name: &str, v: &serde_json::Value| {
        io::write_json(v, Some(&a.out.join(name))).map_err(|e| Failure::Input(e.to_string()))
    };
    w("target.json", &scene::target_json())?;
    w("intrinsics.json", &io::intrinsics_json(&cam))?;
    w("robot_poses.json", &io::robot_poses_json(&robot))?;
    w("truth.json", &truth)?;
    eprintln!(
        "handeye-renders: {} views and their files in {}",
        a.views,
        a.out.display()
    );
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct CameraRendersArgs {
    /// Views, 1 to 200 (about 1 s each; `spotcal camera calibrate` needs at least 3).
    #[arg(long, default_value_t = 15, value_parser = args::count(args::CAMERA_VIEWS))]
    views: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Smallest tilt of the target from fronto-parallel, degrees, 0 to 80.
    #[arg(long, default_value_t = 10.0, value_parser = args::within(args::CAMERA_TILT_DEG.0, args::CAMERA_TILT_DEG.1, "degrees"))]
    tilt_min: f64,
    /// Largest tilt, degrees, --tilt-min to 80.
    #[arg(long, default_value_t = 60.0, value_parser = args::within(args::CAMERA_TILT_DEG.0, args::CAMERA_TILT_DEG.1, "degrees"))]
    tilt_max: f64,
    /// Read noise, DN, 0 to 100 (the discs are 180 DN on a 30 DN ground).
    #[arg(long, default_value_t = 0.75, value_parser = args::within(args::CAMERA_NOISE_DN.0, args::CAMERA_NOISE_DN.1, "DN"))]
    noise: f64,
    /// Output folder: view-001.png ..., target.json, truth.json.
    #[arg(long)]
    out: PathBuf,
}

fn camera_renders(a: &CameraRendersArgs) -> Result<(), Failure> {
    use rayon::prelude::*;
    use spotcal_tools::camera_scene as scene;
    if a.tilt_min > a.tilt_max {
        return Err(Failure::Input(format!(
            "--tilt-min: {} is above --tilt-max {}",
            a.tilt_min, a.tilt_max
        )));
    }
    make_dir(&a.out)?;
    let cam = scene::true_camera()?;
    let target = scene::target()?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let poses: Vec<_> = (0..a.views)
        .map(|_| scene::pose(&mut rng, (a.tilt_min, a.tilt_max)))
        .collect();
    let names: Vec<String> = (1..=a.views).map(|i| format!("view-{i:03}.png")).collect();
    // Each view's noise has its own stream: the views render in parallel, the same
    // bytes whatever the number of threads.
    poses
        .par_iter()
        .zip(&names)
        .enumerate()
        .map(|(i, (p, name))| -> Result<(), Failure> {
            let mut r = ChaCha8Rng::seed_from_u64(
                a.seed.wrapping_mul(1_000_003).wrapping_add(i as u64 + 1),
            );
            let px = scene::render_view(&cam, p, &target, a.noise, &mut r)?;
            let path = a.out.join(name);
            spotcal::render::to_gray8(&px, scene::WIDTH, scene::HEIGHT)
                .map_err(|e| Failure::Compute(e.to_string()))?
                .save(&path)
                .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
        })
        .collect::<Result<Vec<()>, Failure>>()?;
    let views: Vec<serde_json::Value> = poses
        .iter()
        .zip(&names)
        .map(|(p, name)| {
            let normal = p.rotation * spotcal::geometry::nalgebra::Vector3::z();
            json!({
                "image": name,
                "camera_from_target": io::rigid_json(p),
                "tilt_deg": normal.z.abs().min(1.0).acos().to_degrees(),
            })
        })
        .collect();
    let mut truth = io::intrinsics_json(&cam);
    if let Some(obj) = truth.as_object_mut() {
        obj.insert("views".into(), json!(views));
        obj.insert("target".into(), scene::target_json());
        obj.insert("noise_dn".into(), json!(a.noise));
        obj.insert("seed".into(), json!(a.seed));
    }
    let w = |name: &str, v: &serde_json::Value| {
        io::write_json(v, Some(&a.out.join(name))).map_err(|e| Failure::Input(e.to_string()))
    };
    w("target.json", &scene::target_json())?;
    w("truth.json", &truth)?;
    eprintln!(
        "camera-renders: {} view{}, target.json and truth.json in {}",
        a.views,
        if a.views == 1 { "" } else { "s" },
        a.out.display()
    );
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct CameraStudyArgs {
    /// Trials per tilt band (5 bands, 15 rendered views per trial, ~1 s per view), 1 to
    /// 25.
    #[arg(long, default_value_t = 4, value_parser = args::count(args::CAMERA_TRIALS))]
    trials: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: study-camera.csv, study-camera-trials.csv, study-camera.svg.
    #[arg(long)]
    out: PathBuf,
}

fn study_camera(a: &CameraStudyArgs) -> Result<(), Failure> {
    use spotcal_tools::camera_study;
    make_dir(&a.out)?;
    let t = std::time::Instant::now();
    let trials = camera_study::run(a.seed, a.trials, true)?;
    let rows = camera_study::summary(&trials);
    camera_study::write(&trials, &rows, &a.out).map_err(Failure::Input)?;
    print!("{}", camera_study::markdown(&rows));
    let failed: usize = rows.iter().map(|r| r.trials - r.ok).sum();
    if failed > 0 {
        eprintln!(
            "study-camera: {failed} calibrations failed (their reasons in study-camera-trials.csv)"
        );
    }
    if rows.iter().all(|r| r.ok == 0) {
        return Err(Failure::Compute(
            "study-camera: every calibration failed".into(),
        ));
    }
    eprintln!(
        "study-camera: wrote {} in {:.0} s",
        a.out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct PdtpmMeasurementsArgs {
    /// Measured poses, 1 to 100000 (`spotcal pdtpm calibrate` needs at least 7).
    #[arg(long, default_value_t = 40, value_parser = args::count(args::MEASUREMENT_POSES))]
    poses: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: nominal.json, truth.json, measurements.json, held_out.json.
    #[arg(long)]
    out: PathBuf,
}

fn pdtpm_measurements(a: &PdtpmMeasurementsArgs) -> Result<(), String> {
    use spotcal::kinematics::calibration::CalibrationConfig;
    use spotcal_tools::pdtpm_sim;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let truth = pdtpm_sim::true_geometry(&mut rng)?;
    let poses = pdtpm_sim::commanded_poses(&mut rng, a.poses)?;
    let data = pdtpm_sim::measure(
        &truth,
        &poses,
        CalibrationConfig::default().pose_std,
        &mut rng,
    )?;
    let held = pdtpm_sim::commanded_poses(&mut rng, 20)?;
    let held_data = pdtpm_sim::measure(&truth, &held, [0.0; 3], &mut rng)?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let w = |name: &str, v: &serde_json::Value| {
        io::write_json(v, Some(&a.out.join(name))).map_err(|e| e.to_string())
    };
    w(
        "nominal.json",
        &io::geometry_json(&spotcal::kinematics::nominal()),
    )?;
    w("truth.json", &io::geometry_json(&truth))?;
    w("measurements.json", &io::measurements_json(&data))?;
    w("held_out.json", &io::measurements_json(&held_data))?;
    eprintln!(
        "pdtpm-measurements: {} measurements in {}",
        data.len(),
        a.out.display()
    );
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct PdtpmStudyArgs {
    /// Trials (each a new true geometry), 1 to 1000; trials x poses at most 10000.
    #[arg(long, default_value_t = 20, value_parser = args::count(args::PDTPM_TRIALS))]
    trials: usize,
    /// Measured poses per calibration, 7 to 1000; trials x poses at most 10000.
    #[arg(long, default_value_t = 40, value_parser = args::count(args::PDTPM_POSES))]
    poses: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn study_pdtpm(a: &PdtpmStudyArgs) -> Result<(), Failure> {
    use spotcal_tools::pdtpm_sim;
    // Each trial picks its poses greedily from 10x as many candidates: the work grows
    // with trials x poses (and more), so bound the product as well as each count.
    if a.trials.saturating_mul(a.poses) > args::PDTPM_WORK {
        return Err(Failure::Input(format!(
            "--trials: {} trials x {} poses is more than {}: fewer trials or poses",
            a.trials,
            a.poses,
            args::PDTPM_WORK
        )));
    }
    make_dir(&a.out)?;
    let rows = pdtpm_sim::run(a.seed, a.trials, a.poses)?;
    pdtpm_sim::write(&rows, &a.out).map_err(Failure::Input)?;
    println!(
        "method              selection  held-out DK error (mean of trials): before mean/max mm, rad -> after mean/max mm, rad | cond O1"
    );
    for r in pdtpm_sim::summary(&rows) {
        let (m, s, b, af, cond, o1) = (r.method, r.selection, r.before, r.after, r.condition, r.o1);
        println!(
            "{m:<19} {s:<9} {:.4}/{:.4} mm {:.2e}/{:.2e} rad -> {:.5}/{:.5} mm {:.2e}/{:.2e} rad (x{:.0} / x{:.0}) | {cond:.0} {o1:.3e}",
            b[0],
            b[1],
            b[2],
            b[3],
            af[0],
            af[1],
            af[2],
            af[3],
            b[0] / af[0],
            b[1] / af[1]
        );
    }
    eprintln!("study-pdtpm: wrote {}", a.out.display());
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct DemoArgs {
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 2011)]
    seed: u64,
    /// Measured poses for the kinematic calibration, 7 to 1000 (each one rendered).
    #[arg(long, default_value_t = 40, value_parser = args::count(args::DEMO_POSES))]
    poses: usize,
    /// Held-out poses for the accuracy table, 1 to 100000.
    #[arg(long, default_value_t = 30, value_parser = args::count(args::DEMO_HELD_OUT))]
    held_out: usize,
    /// Do not write the rendered images.
    #[arg(long)]
    no_images: bool,
    /// Output folder.
    #[arg(long, default_value = "spotcal-demo")]
    out: PathBuf,
}

fn demo(a: &DemoArgs) -> Result<(), Failure> {
    use spotcal_tools::demo;
    let mut cfg = demo::DemoConfig::default();
    cfg.seed = a.seed;
    cfg.poses = a.poses;
    cfg.held_out = a.held_out;
    cfg.images = !a.no_images;
    let t = std::time::Instant::now();
    let report = demo::run(&cfg, &a.out)?;
    print!("{}", demo::format(&report));
    println!(
        "
Wrote {} files under {} in {:.1} s.",
        report.files.len() + if cfg.images { a.poses + 1 } else { 0 },
        a.out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

#[derive(Subcommand)]
enum NoiseStudy {
    /// Hu & Chang 2012 figures 6 (error vs noise) and 7 (error vs samples), laser method
    /// and Dornaika-Horaud, closed form and refined: DIR/fig6.{csv,svg}, DIR/fig7.{csv,svg}.
    Laser(LaserStudyArgs),
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct LaserStudyArgs {
    /// Trials per noise level (and per sample count), 1 to 10000; levels x trials at
    /// most 1000000.
    #[arg(long, default_value_t = 100, value_parser = args::count(args::LASER_TRIALS))]
    trials: usize,
    /// Noise levels FROM:TO:STEP, px per coordinate (figure 6): 0 <= FROM <= TO <= 1000,
    /// STEP > 0, at most 1000 levels.
    #[arg(
        long,
        default_value = "0:1:0.1",
        value_name = "FROM:TO:STEP",
        allow_hyphen_values = true
    )]
    noise: String,
    /// Skip figure 7 (error vs number of samples).
    #[arg(long)]
    no_samples: bool,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn noise_study(cmd: &NoiseStudy) -> Result<(), Failure> {
    use spotcal_tools::laser_study::{self, Sweep};
    let NoiseStudy::Laser(a) = cmd;
    let range = args::noise_range(&a.noise).map_err(Failure::Input)?;
    // One job per (level, trial) is allocated up front: bound the product too. Figure 7
    // has 10 sample counts, never more than the levels' bound.
    let levels = args::noise_levels(range).max(10);
    if levels.saturating_mul(a.trials) > args::LASER_JOBS {
        return Err(Failure::Input(format!(
            "--trials: {} trials x {levels} levels is more than {} trials in all",
            a.trials,
            args::LASER_JOBS
        )));
    }
    make_dir(&a.out)?;
    let mut runs = vec![(
        Sweep::Noise,
        "fig6",
        laser_study::sweep_values(Sweep::Noise, range),
    )];
    if !a.no_samples {
        runs.push((
            Sweep::Samples,
            "fig7",
            laser_study::sweep_values(Sweep::Samples, range),
        ));
    }
    for (sweep, name, values) in runs {
        let rows = laser_study::run(sweep, &values, a.trials, a.seed, true)?;
        laser_study::write(&rows, sweep, &a.out, name).map_err(Failure::Input)?;
        for r in &rows {
            let crb = r.crb_ratio.map_or(String::new(), |c| {
                format!("  rms/CRB R {:.3} T {:.3}", c[0], c[1])
            });
            println!(
                "{name} x={:<6} {:<9} {:<12} R {:>8.4} %  T {:>8.4} %  ({}/{}){crb}",
                r.x, r.method, r.stage, r.rotation_pct, r.translation_pct, r.ok, r.trials
            );
        }
    }
    eprintln!("noise-study laser: wrote {}", a.out.display());
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct LaserSamplesArgs {
    /// Hand orientations (10 samples each), 1 to 1000.
    #[arg(long, default_value_t = 5, value_parser = args::count(args::ORIENTATIONS))]
    orientations: usize,
    /// Pixel noise per coordinate, px, 0 to 1000.
    #[arg(long, default_value_t = 0.5, value_parser = args::within(0.0, 1000.0, "px"))]
    noise: f64,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: samples.json, intrinsics.json, truth.json.
    #[arg(long)]
    out: PathBuf,
}

fn laser_samples(a: &LaserSamplesArgs) -> Result<(), String> {
    use spotcal_tools::laser_scene;
    if !(a.noise >= 0.0) || !a.noise.is_finite() {
        return Err(format!("--noise: must be finite and >= 0, got {}", a.noise));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let camera = laser_scene::paper_camera()?;
    let truth = laser_scene::paper_truth(&mut rng)?;
    let samples = laser_scene::laser_samples(&camera, &truth, a.orientations, a.noise, &mut rng)?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let w = |name: &str, v: &serde_json::Value| {
        io::write_json(v, Some(&a.out.join(name))).map_err(|e| e.to_string())
    };
    w("samples.json", &io::laser_samples_json(&samples))?;
    w("intrinsics.json", &io::intrinsics_json(&camera))?;
    w("truth.json", &io::laser_params_json(&truth))?;
    eprintln!(
        "laser-samples: {} samples in {}",
        samples.len(),
        a.out.display()
    );
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct StudyArgs {
    /// Repetitions per table, 1 to 1000.
    #[arg(long, default_value_t = 50, value_parser = args::count(args::PLANAR_TRIALS))]
    trials: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn study_planar(a: &StudyArgs) -> Result<(), Failure> {
    use spotcal_tools::planar_study;
    make_dir(&a.out)?;
    let rows = planar_study::run(a.seed, a.trials)?;
    planar_study::write(&rows, &a.out).map_err(Failure::Input)?;
    for r in &rows {
        let s = &r.stats;
        println!(
            "table {} {:>9}: a mean {:.4} max {:.4} std {:.4} mm | b mean {:.4} max {:.4} std {:.4} mm | phi mean {:.2e} max {:.2e} std {:.2e} rad",
            r.table,
            r.method,
            s.a.mean,
            s.a.max,
            s.a.std,
            s.b.mean,
            s.b.max,
            s.b.std,
            s.phi.mean,
            s.phi.max,
            s.phi.std
        );
    }
    eprintln!("study: wrote {}", a.out.display());
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct LedArgs {
    /// LED layout file.
    #[arg(long)]
    layout: PathBuf,
    /// EE pose in FF: A,B,PHI (mm, mm, rad).
    #[arg(long, allow_hyphen_values = true, value_name = "A,B,PHI")]
    pose: String,
    /// Camera tilt from the plate normal, degrees, -89 to 89.
    #[arg(long, default_value_t = 20.0, value_parser = args::within(-89.0, 89.0, "degrees"))]
    tilt_deg: f64,
    /// Focal length, px (the principal point is the image centre), 1 to 1e7.
    #[arg(long, default_value_t = 2048.0, value_parser = args::within(1.0, 1e7, "px"))]
    focal: f64,
    /// Distance from the camera to the FF point at the image centre, mm, 1 to 1e6.
    #[arg(long, default_value_t = 800.0, value_parser = args::within(1.0, 1e6, "mm"))]
    distance: f64,
    /// The FF point at the image centre: X,Y (mm).
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "30,720",
        value_name = "X,Y"
    )]
    look_at: String,
    /// Read noise, DN, 0 to 1e4.
    #[arg(long, default_value_t = 1.5, value_parser = args::within(0.0, 1e4, "DN"))]
    noise: f64,
    /// Blur sigma, px, 0 to 100.
    #[arg(long, default_value_t = 0.8, value_parser = args::within(0.0, 100.0, "px"))]
    blur: f64,
    /// Bit depth of the output: 8 or 16 (16-bit values are the 8-bit ones x 257).
    #[arg(long, default_value_t = 8)]
    bit_depth: u32,
    /// Number of stray bright spots (reflections), 0 to 100000.
    #[arg(long, default_value_t = 0, value_parser = args::count(args::STRAYS))]
    strays: usize,
    /// Lens distortion k1,k2,p1,p2[,k3] (OpenCV order); none by default.
    #[arg(long, allow_hyphen_values = true, value_name = "K1,K2,P1,P2[,K3]")]
    distortion: Option<String>,
    /// Also write the camera's intrinsics file (spotcal JSON) here.
    #[arg(long)]
    intrinsics: Option<PathBuf>,
    /// Leave out these LED ids (comma-separated).
    #[arg(long, default_value = "")]
    hide: String,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output image (PNG).
    #[arg(short, long)]
    output: PathBuf,
    /// Ground-truth JSON.
    #[arg(long)]
    truth: Option<PathBuf>,
}

fn render_leds(a: &LedArgs) -> Result<(), String> {
    use spotcal::planar::PlanarPose;
    use spotcal_tools::led_scene::LedCamera;
    let layout = io::read_layout(&a.layout).map_err(|e| e.to_string())?;
    let v: Vec<f64> = io::parse_numbers(&a.pose).map_err(|e| format!("--pose: {e}"))?;
    let [pa, pb, pphi] = v[..] else {
        return Err("--pose: expected A,B,PHI".into());
    };
    let pose = PlanarPose::new(pa, pb, pphi).map_err(|e| e.to_string())?;
    let hidden: Vec<usize> = a
        .hide
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|id| {
            layout
                .index_of(id)
                .ok_or_else(|| format!("--hide: unknown LED id {id:?}"))
        })
        .collect::<Result<_, _>>()?;
    let mut cam = LedCamera::default();
    cam.tilt = a.tilt_deg.to_radians();
    cam.focal = a.focal;
    cam.distance = a.distance;
    let look: Vec<f64> = io::parse_numbers(&a.look_at).map_err(|e| format!("--look-at: {e}"))?;
    let [lx, ly] = look[..] else {
        return Err("--look-at: expected X,Y".into());
    };
    cam.look_at = spotcal::geometry::nalgebra::Point2::new(lx, ly);
    if !(a.distance > 0.0 && a.focal > 0.0) {
        return Err("--distance and --focal must be positive".into());
    }
    cam.noise = a.noise;
    cam.blur = a.blur;
    if let Some(d) = &a.distortion {
        let c: Vec<f64> = io::parse_numbers(d).map_err(|e| format!("--distortion: {e}"))?;
        cam.distortion = spotcal::geometry::camera::Distortion::from_opencv(&c)
            .map_err(|e| format!("--distortion: {e}"))?;
    }
    if let Some(p) = &a.intrinsics {
        io::write_json(&io::intrinsics_json(&cam.camera()?), Some(p)).map_err(|e| e.to_string())?;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let px = cam.render(&layout, &pose, &hidden, a.strays, &mut rng)?;
    match a.bit_depth {
        8 => spotcal::render::to_gray8(&px, cam.width, cam.height)
            .map_err(|e| e.to_string())?
            .save(&a.output)
            .map_err(|e| e.to_string())?,
        16 => spotcal::render::to_gray16(&px, cam.width, cam.height, 257.0)
            .map_err(|e| e.to_string())?
            .save(&a.output)
            .map_err(|e| e.to_string())?,
        d => return Err(format!("--bit-depth must be 8 or 16, got {d}")),
    }
    if let Some(t) = &a.truth {
        let g = cam.image_from_ff()?;
        let leds: Vec<_> = layout
            .leds()
            .iter()
            .enumerate()
            .filter(|(i, _)| !hidden.contains(i))
            .map(|(_, l)| {
                let x = pose.apply(&l.position);
                json!({"id": l.id, "ff": [x.x, x.y]})
            })
            .collect();
        let truth = json!({
            "pose": [pose.a, pose.b, pose.phi],
            "image_from_ff": io::matrix3_json(&g),
            "leds": leds, "seed": a.seed, "tilt_deg": a.tilt_deg,
            "noise_dn": a.noise, "blur_px": a.blur, "strays": a.strays,
        });
        io::write_json(&truth, Some(t)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
struct PairsArgs {
    /// Number of points, 4 to 100000.
    #[arg(long, default_value_t = 7, value_parser = args::count(args::PAIRS))]
    n: usize,
    /// Pixel noise per coordinate, px.
    #[arg(long, default_value_t = 0.5)]
    sigma: f64,
    /// Camera tilt from the plane normal, degrees.
    #[arg(long, default_value_t = 30.0)]
    tilt_deg: f64,
    /// Side of the square field on the plane, mm.
    #[arg(long, default_value_t = 400.0)]
    field: f64,
    /// Camera distance to the plane origin, mm, 1 to 1e6.
    #[arg(long, default_value_t = 1000.0, value_parser = args::within(1.0, 1e6, "mm"))]
    distance: f64,
    /// Focal length, px (1024 x 768 image), 1 to 1e7.
    #[arg(long, default_value_t = 1100.0, value_parser = args::within(1.0, 1e7, "px"))]
    focal: f64,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Pairs file to write (stdout if absent).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write the true homography and scene here.
    #[arg(long)]
    truth: Option<PathBuf>,
}

fn homography_pairs(a: &PairsArgs) -> Result<(), String> {
    // NaN noise or field would write `null` pixels; check before sampling.
    if !(a.sigma >= 0.0 && a.sigma <= 1e3) {
        return Err(format!("--sigma: {}: must be from 0 to 1000 px", a.sigma));
    }
    if !(a.field > 0.0 && a.field <= 1e5) {
        return Err(format!("--field: {}: must be > 0 and <= 1e5 mm", a.field));
    }
    if !(a.tilt_deg.abs() < 90.0) {
        return Err(format!(
            "--tilt-deg: {:e}: must be within (-90, 90)",
            a.tilt_deg
        ));
    }
    let scene = PlaneScene::tilted(a.focal, 1024, 768, a.distance, a.tilt_deg.to_radians())
        .map_err(|e| e.to_string())?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let pairs = scene
        .sample(a.n, a.field, a.sigma, &mut rng)
        .map_err(|e| e.to_string())?;
    io::write_json(&io::pairs_json(&pairs), a.output.as_deref()).map_err(|e| e.to_string())?;
    if let Some(path) = &a.truth {
        let h = scene.homography().map_err(|e| e.to_string())?;
        let truth = json!({
            "image_from_plane": io::matrix3_json(h.image_from_plane()),
            "plane_from_image": io::matrix3_json(h.plane_from_image()),
            "sigma_px": a.sigma, "n": a.n, "tilt_deg": a.tilt_deg, "seed": a.seed,
            "field_mm": a.field, "distance_mm": a.distance, "focal_px": a.focal,
        });
        io::write_json(&truth, Some(path)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The output folder, made before any work: a study that cannot write is bad input, found
/// before minutes of computing.
fn make_dir(dir: &std::path::Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("{}: {e}", dir.display())))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                // `spotcal-tools` or `noise-study` alone: one line, with the usage.
                let text = e.to_string();
                let usage = text
                    .lines()
                    .find_map(|l| l.trim().strip_prefix("Usage: "))
                    .unwrap_or("spotcal-tools <COMMAND>");
                eprintln!("spotcal-tools: a subcommand is required: {usage} (see --help)");
                return ExitCode::from(2);
            }
            eprintln!("spotcal-tools: {}", args::clap_error_line(&e));
            return ExitCode::from(2);
        }
    };
    let result = match &cli.command {
        Command::Demo(a) => demo(a),
        Command::StudyPlanar(a) => study_planar(a),
        Command::NoiseStudy(c) => noise_study(c),
        Command::StudyPdtpm(a) => study_pdtpm(a),
        Command::StudyCamera(a) => study_camera(a),
        Command::CameraRenders(a) => camera_renders(a),
        Command::HandeyeRenders(a) => handeye_renders(a),
        // Generators: their failures are the scene's or the output's (bad input).
        Command::HomographyPairs(a) => homography_pairs(a).map_err(Failure::Input),
        Command::RenderLeds(a) => render_leds(a).map_err(Failure::Input),
        Command::LaserSamples(a) => laser_samples(a).map_err(Failure::Input),
        Command::PdtpmMeasurements(a) => pdtpm_measurements(a).map_err(Failure::Input),
    };
    // Contract: 2 bad input, 1 a computation that failed for another reason.
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("spotcal-tools: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Compute(msg)) => {
            eprintln!("spotcal-tools: {msg}");
            ExitCode::from(1)
        }
    }
}
