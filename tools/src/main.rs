//! `spotcal-tools`: synthetic data for spotcal (see `../shared/cli-contract.md`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use spotcal::io;
use spotcal_tools::plane_scene::PlaneScene;

/// Synthetic data, noise studies and the demo of spotcal.
#[derive(Parser)]
#[command(name = "spotcal-tools", version, about)]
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
}

#[derive(clap::Args)]
struct PdtpmMeasurementsArgs {
    /// Measured poses.
    #[arg(long, default_value_t = 40)]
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
struct PdtpmStudyArgs {
    /// Trials (each a new true geometry).
    #[arg(long, default_value_t = 20)]
    trials: usize,
    /// Measured poses per calibration.
    #[arg(long, default_value_t = 40)]
    poses: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn study_pdtpm(a: &PdtpmStudyArgs) -> Result<(), String> {
    use spotcal_tools::pdtpm_sim;
    if a.trials == 0 || a.poses < 7 {
        return Err("--trials >= 1 and --poses >= 7".into());
    }
    let rows = pdtpm_sim::run(a.seed, a.trials, a.poses)?;
    pdtpm_sim::write(&rows, &a.out)?;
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
struct DemoArgs {
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 2011)]
    seed: u64,
    /// Measured poses for the kinematic calibration.
    #[arg(long, default_value_t = 40)]
    poses: usize,
    /// Held-out poses for the accuracy table.
    #[arg(long, default_value_t = 30)]
    held_out: usize,
    /// Do not write the rendered images.
    #[arg(long)]
    no_images: bool,
    /// Output folder.
    #[arg(long, default_value = "spotcal-demo")]
    out: PathBuf,
}

fn demo(a: &DemoArgs) -> Result<(), String> {
    use spotcal_tools::demo;
    if a.poses < 7 || a.held_out == 0 {
        return Err("--poses >= 7 and --held-out >= 1".into());
    }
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
struct LaserStudyArgs {
    /// Trials per noise level (and per sample count).
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Noise levels FROM:TO:STEP, px per coordinate (figure 6).
    #[arg(long, default_value = "0:1:0.1", value_name = "FROM:TO:STEP")]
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

fn parse_range(s: &str) -> Result<(f64, f64, f64), String> {
    let v: Vec<f64> = s
        .split(':')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|e| format!("--noise {s}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    match v[..] {
        [a, b, c] if a.is_finite() && b.is_finite() && c > 0.0 && b >= a && a >= 0.0 => {
            Ok((a, b, c))
        }
        _ => Err(format!(
            "--noise {s}: expected FROM:TO:STEP with 0 <= FROM <= TO and STEP > 0"
        )),
    }
}

fn noise_study(cmd: &NoiseStudy) -> Result<(), String> {
    use spotcal_tools::laser_study::{self, Sweep};
    let NoiseStudy::Laser(a) = cmd;
    if a.trials == 0 {
        return Err("--trials must be at least 1".into());
    }
    let range = parse_range(&a.noise)?;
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
        laser_study::write(&rows, sweep, &a.out, name)?;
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
struct LaserSamplesArgs {
    /// Hand orientations (10 samples each).
    #[arg(long, default_value_t = 5)]
    orientations: usize,
    /// Pixel noise per coordinate, px.
    #[arg(long, default_value_t = 0.5)]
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
        return Err(format!("--noise must be finite and >= 0, got {}", a.noise));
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
struct StudyArgs {
    /// Repetitions per table.
    #[arg(long, default_value_t = 50)]
    trials: usize,
    /// Seed (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn study_planar(a: &StudyArgs) -> Result<(), String> {
    use spotcal_tools::planar_study;
    let rows = planar_study::run(a.seed, a.trials)?;
    planar_study::write(&rows, &a.out)?;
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
    /// Camera tilt from the plate normal, degrees.
    #[arg(long, default_value_t = 20.0)]
    tilt_deg: f64,
    /// Focal length, px (the principal point is the image centre).
    #[arg(long, default_value_t = 2048.0)]
    focal: f64,
    /// Distance from the camera to the FF point at the image centre, mm.
    #[arg(long, default_value_t = 800.0)]
    distance: f64,
    /// The FF point at the image centre: X,Y (mm).
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "30,720",
        value_name = "X,Y"
    )]
    look_at: String,
    /// Read noise, DN.
    #[arg(long, default_value_t = 1.5)]
    noise: f64,
    /// Blur sigma, px.
    #[arg(long, default_value_t = 0.8)]
    blur: f64,
    /// Bit depth of the output: 8 or 16 (16-bit values are the 8-bit ones x 257).
    #[arg(long, default_value_t = 8)]
    bit_depth: u32,
    /// Number of stray bright spots (reflections).
    #[arg(long, default_value_t = 0)]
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
struct PairsArgs {
    /// Number of points.
    #[arg(long, default_value_t = 7)]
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
    /// Camera distance to the plane origin, mm.
    #[arg(long, default_value_t = 1000.0)]
    distance: f64,
    /// Focal length, px (1024 x 768 image).
    #[arg(long, default_value_t = 1100.0)]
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

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match &cli.command {
        Command::Demo(a) => demo(a),
        Command::HomographyPairs(a) => homography_pairs(a),
        Command::RenderLeds(a) => render_leds(a),
        Command::StudyPlanar(a) => study_planar(a),
        Command::NoiseStudy(c) => noise_study(c),
        Command::LaserSamples(a) => laser_samples(a),
        Command::StudyPdtpm(a) => study_pdtpm(a),
        Command::PdtpmMeasurements(a) => pdtpm_measurements(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("spotcal-tools: {msg}");
            ExitCode::from(2)
        }
    }
}
