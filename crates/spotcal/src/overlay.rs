//! Pictures for a person to check: detected centres and contours drawn on the image.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_line_segment_mut};
use spotcal_spots::{Frame, Spot};

/// Display copy of a frame: 16-bit data are stretched between the 0.5 and 99.9
/// percentiles (so faint stars stay visible); 8-bit data are shown as they are.
pub fn to_rgb(frame: &Frame) -> RgbImage {
    let (w, h) = (frame.width(), frame.height());
    let values: Vec<f64> = (0..w * h)
        .map(|i| frame.get(i % w, i / w).unwrap_or(0.0))
        .collect();
    let (lo, hi) = match frame {
        Frame::Gray8 { .. } => (0.0, 255.0),
        _ => {
            let mut s: Vec<f64> = values.iter().step_by(7).copied().collect();
            s.sort_by(f64::total_cmp);
            let q = |p: f64| {
                s.get(((s.len() as f64 - 1.0) * p) as usize)
                    .copied()
                    .unwrap_or(0.0)
            };
            let (a, b) = (q(0.005), q(0.999));
            if b > a { (a, b) } else { (a, a + 1.0) }
        }
    };
    let mut img = RgbImage::new(w as u32, h as u32);
    for (i, v) in values.iter().enumerate() {
        let g = ((v - lo) / (hi - lo) * 255.0).clamp(0.0, 255.0) as u8;
        img.put_pixel((i % w) as u32, (i / w) as u32, Rgb([g, g, g]));
    }
    img
}

/// Draw each spot's contour (green) and centre (red cross) on a display copy.
pub fn draw_spots(frame: &Frame, spots: &[Spot]) -> RgbImage {
    let mut img = to_rgb(frame);
    for s in spots {
        let n = s.contour.len();
        for i in 0..n {
            let (a, b) = (s.contour[i], s.contour[(i + 1) % n]);
            if i + 1 == n && (a - b).norm() > 2.0 {
                break; // an open contour: do not close it
            }
            draw_line_segment_mut(
                &mut img,
                (a.x as f32, a.y as f32),
                (b.x as f32, b.y as f32),
                Rgb([0, 255, 0]),
            );
        }
        draw_cross_mut(
            &mut img,
            Rgb([255, 0, 0]),
            s.centre.x.round() as i32,
            s.centre.y.round() as i32,
        );
    }
    img
}

/// Crop an overlay to the spots' bounding boxes plus `margin` px (the whole image when
/// there are no spots): for looking at a few small spots in a large frame.
pub fn crop_to_spots(img: &RgbImage, spots: &[Spot], margin: u32) -> RgbImage {
    if spots.is_empty() {
        return img.clone();
    }
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0u32, 0u32);
    for s in spots {
        x0 = x0.min(s.bbox[0] as u32);
        y0 = y0.min(s.bbox[1] as u32);
        x1 = x1.max(s.bbox[2] as u32);
        y1 = y1.max(s.bbox[3] as u32);
    }
    let (x0, y0) = (x0.saturating_sub(margin), y0.saturating_sub(margin));
    let x1 = (x1 + margin).min(img.width().saturating_sub(1));
    let y1 = (y1 + margin).min(img.height().saturating_sub(1));
    image::imageops::crop_imm(img, x0, y0, x1 - x0 + 1, y1 - y0 + 1).to_image()
}
