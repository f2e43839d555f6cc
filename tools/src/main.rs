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
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("spotcal-tools: {msg}");
            ExitCode::from(2)
        }
    }
}
