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
    /// Point pairs of a camera viewing a plane: input for `spotcal homography`.
    HomographyPairs(PairsArgs),
    /// Render the LED plate at a pose as a camera sees it, with ground truth.
    RenderLeds(LedArgs),
    /// Neumayr et al. 2011 tables 1-3 on renders: CSV and SVG into --out.
    StudyPlanar(StudyArgs),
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
        8 => spotcal::spots::render::to_gray8(&px, cam.width, cam.height)
            .map_err(|e| e.to_string())?
            .save(&a.output)
            .map_err(|e| e.to_string())?,
        16 => spotcal::spots::render::to_gray16(&px, cam.width, cam.height, 257.0)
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
        Command::HomographyPairs(a) => homography_pairs(a),
        Command::RenderLeds(a) => render_leds(a),
        Command::StudyPlanar(a) => study_planar(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("spotcal-tools: {msg}");
            ExitCode::from(2)
        }
    }
}
