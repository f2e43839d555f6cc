//! `spotcal detect`: the threshold option and one image's entry of the output.

use serde_json::{Value, json};
use spotcal_spots::{Frame, Spot, Threshold};

use crate::io;

/// The `--threshold` value: `auto`, `otsu` or a number (DN).
///
/// # Errors
/// The message of `spotcal detect --threshold` for anything else.
pub fn parse_threshold(v: &str) -> Result<Threshold, String> {
    match v {
        "auto" => Ok(Threshold::Auto { k_sigma: 5.0 }),
        "otsu" => Ok(Threshold::Otsu),
        v => v
            .parse::<f64>()
            .map(Threshold::Value)
            .map_err(|_| format!("--threshold: expected auto, otsu or a number, got {v:?}")),
    }
}

/// One image of `spotcal detect`'s `"images"`: `path`, `width`, `height`, `bit_depth` and
/// its `spots` (each with its contour when `contours`).
pub fn detect_image_json(path: &str, frame: &Frame, spots: &[Spot], contours: bool) -> Value {
    let list: Vec<_> = spots.iter().map(|s| io::spot_json(s, contours)).collect();
    json!({
        "path": path,
        "width": frame.width(), "height": frame.height(),
        "bit_depth": frame.bit_depth(),
        "spots": list,
    })
}
