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
