//! `spotcal detect IMAGE... [--min-area PX] [--max-area PX] [--threshold auto|otsu|VALUE]
//! [--polarity bright|dark] [--laser] [--overlay FILE.png] [--contours] [--threads N]`.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use serde_json::json;
use spotcal::commands::{detect_image_json, parse_threshold};
use spotcal::io;
use spotcal::spots::{Detector, DetectorConfig, LaserConfig, Polarity};

use super::Failure;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum PolarityArg {
    /// Bright spots on a dark ground.
    Bright,
    /// Dark discs on a bright ground.
    Dark,
}

/// Detect bright spots with sub-pixel centres.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub(crate) struct Args {
    /// Images: PNG, TIFF, PGM, BMP, JPEG; 8 or 16 bit.
    #[arg(required = true, value_name = "IMAGE")]
    images: Vec<PathBuf>,
    /// Smallest spot area above threshold, px.
    #[arg(long, value_name = "PX")]
    min_area: Option<usize>,
    /// Largest spot area, px.
    #[arg(long, value_name = "PX")]
    max_area: Option<usize>,
    /// `auto` (5 noise sigmas above the local background), `otsu`, or a value in DN.
    #[arg(long, default_value = "auto")]
    threshold: String,
    /// Spot polarity.
    #[arg(long, value_enum, default_value = "bright")]
    polarity: PolarityArg,
    /// Laser mode: smooth against speckle and return the one dominant spot.
    #[arg(long)]
    laser: bool,
    /// Do not split blobs that hold several peaks.
    #[arg(long)]
    no_deblend: bool,
    /// Smallest spot amplitude above its local background, DN.
    #[arg(long, value_name = "DN")]
    min_contrast: Option<f64>,
    /// Threads measuring the spots of a crowded frame (0 = one per core, at most 8). The
    /// spots are the same for every count.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = clap::value_parser!(u16).range(0..=256))]
    threads: u16,
    /// Draw centres and contours on the image and write it as PNG (with several images,
    /// `-N` is added before the extension, N = 1, 2, ...).
    #[arg(long, value_name = "FILE.png")]
    overlay: Option<PathBuf>,
    /// Crop the overlay to the spots plus this many pixels.
    #[arg(long, value_name = "PX")]
    overlay_crop: Option<u32>,
    /// Include the sub-pixel contour points of each spot in the output.
    #[arg(long)]
    contours: bool,
    /// Write the JSON here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

fn config(a: &Args) -> Result<DetectorConfig, Failure> {
    let threshold = parse_threshold(&a.threshold).map_err(Failure::Input)?;
    let mut c = DetectorConfig::default()
        .threshold(threshold)
        .polarity(match a.polarity {
            PolarityArg::Bright => Polarity::Bright,
            PolarityArg::Dark => Polarity::Dark,
        });
    if let Some(m) = a.min_area {
        c = c.min_area(m);
    }
    if let Some(m) = a.max_area {
        c = c.max_area(m);
    }
    if a.no_deblend {
        c = c.deblend(false);
    }
    if let Some(m) = a.min_contrast {
        c = c.min_contrast(m);
    }
    if a.laser {
        c = c.laser(LaserConfig::default());
    }
    Ok(c.threads(usize::from(a.threads)))
}

fn overlay_path(base: &Path, index: usize, count: usize) -> PathBuf {
    if count == 1 {
        return base.to_owned();
    }
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = base
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "png".into());
    base.with_file_name(format!("{stem}-{}.{ext}", index + 1))
}

pub(crate) fn run(a: &Args) -> Result<(), Failure> {
    let detector = Detector::new(config(a)?).map_err(|e| Failure::Input(e.to_string()))?;
    let mut images = Vec::new();
    for (i, path) in a.images.iter().enumerate() {
        let frame = io::read_frame(path)?;
        let spots = detector
            .detect(&frame)
            .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
        if let Some(base) = &a.overlay {
            let target = overlay_path(base, i, a.images.len());
            let mut picture = spotcal::overlay::draw_spots(&frame, &spots);
            if let Some(m) = a.overlay_crop {
                picture = spotcal::overlay::crop_to_spots(&picture, &spots, m);
            }
            picture.save(&target).map_err(|e| {
                Failure::Input(format!("{}: cannot write overlay: {e}", target.display()))
            })?;
        }
        images.push(detect_image_json(
            &path.display().to_string(),
            &frame,
            &spots,
            a.contours,
        ));
    }
    io::write_json(&json!({ "images": images }), a.output.as_deref())?;
    Ok(())
}
