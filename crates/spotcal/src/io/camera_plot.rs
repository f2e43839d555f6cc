//! The coverage and residual plot of `spotcal camera calibrate --plot FILE` (SVG,
//! plotters): where the views put the target's circles in the image, each centre's
//! residual scaled up, the outliers, and each view's RMS.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use spotcal_camera::CameraCalibration;
use spotcal_geometry::nalgebra::Point2;

use super::IoError;

/// Figure width, px: the image panel and the per-view panel.
const LEFT_W: u32 = 640;
const RIGHT_W: u32 = 460;
/// Height of the legend strip under both panels, px.
const LEGEND_H: u32 = 60;
/// The layout of a chart (the studies' plots): margin, x and y label areas, px.
const MARGIN: u32 = 10;
const X_LABELS: u32 = 35;
const Y_LABELS: u32 = 60;
/// Largest side of the image in the image panel, px.
const IMAGE_BOX: f64 = (LEFT_W - 2 * MARGIN - Y_LABELS) as f64;
/// Height of a view's row in the per-view panel, px.
const ROW_H: u32 = 18;
/// The longest non-outlier residual, scaled, is at most this fraction of the image width.
const RESIDUAL_FRACTION: f64 = 0.03;

/// Colours of the views (cycled; no red, which marks outliers, and no grey, which marks
/// views not used).
const VIEW_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Points of views not used.
const GREY: RGBColor = RGBColor(160, 160, 160);

fn view_colour(k: usize) -> RGBColor {
    VIEW_COLOURS[k % VIEW_COLOURS.len()]
}

/// The residual scale: the largest of 1, 2, 5 x 10^k that keeps the longest residual
/// `max_px` within [`RESIDUAL_FRACTION`] of the image width `width`, as its text (exact)
/// and its value; 1 when there is no residual.
fn residual_scale(max_px: f64, width: f64) -> (String, f64) {
    let target = RESIDUAL_FRACTION * width / max_px;
    if !(target.is_finite() && target > 0.0) {
        return ("1".into(), 1.0);
    }
    let mut k = target.log10().floor() as i32;
    // log10 may land one decade off near a power of ten.
    if 10f64.powi(k) > target {
        k -= 1;
    } else if 10f64.powi(k + 1) <= target {
        k += 1;
    }
    let m = target / 10f64.powi(k);
    let mantissa = if m >= 5.0 {
        5
    } else if m >= 2.0 {
        2
    } else {
        1
    };
    let text = if k >= 0 {
        format!("{mantissa}{}", "0".repeat(k as usize))
    } else {
        format!("0.{}{mantissa}", "0".repeat((-k - 1) as usize))
    };
    let value = text.parse::<f64>().unwrap_or(1.0);
    (text, value)
}

/// A tick label: whole numbers without a decimal point.
fn tick(v: &f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// A view's label in the per-view panel: its index and the image's file name (at most
/// 24 characters, its end kept).
fn view_label(k: usize, name: &str) -> String {
    let short = Path::new(name)
        .file_name()
        .map_or_else(|| name.to_owned(), |f| f.to_string_lossy().into_owned());
    let chars: Vec<char> = short.chars().collect();
    let short = if chars.len() > 24 {
        format!(
            "...{}",
            chars[chars.len() - 21..].iter().collect::<String>()
        )
    } else {
        short
    };
    format!("{k} {short}")
}

/// The coverage and residual plot of a camera calibration (`names`: the images, in the
/// order of the views), an SVG document. Left, the image (x right, y down, pixel
/// centres at integers): each used view's detected centres as dots in the view's
/// colour, each residual (detected minus model, outliers excepted) as a line from its
/// centre scaled by the caption's factor (the largest of 1, 2, 5 x 10^k that keeps the
/// longest within 3 % of the image width), outlier centres as red crosses, the centres
/// of views not used (outlier views included) in grey. Right, each view's RMS (px) as a
/// bar in its colour, the RMS over all used views as a line, outlier views and views
/// not used marked. The same calibration gives the same bytes.
///
/// # Errors
/// [`IoError::Plot`] if plotters fails to lay the figure out (not expected: the figure's
/// sizes are fixed).
pub fn camera_calibration_svg(
    cal: &CameraCalibration,
    names: &[String],
) -> Result<String, IoError> {
    let mut svg = String::new();
    draw(cal, names, &mut svg).map_err(|reason| IoError::Plot { reason })?;
    Ok(svg)
}

fn draw(cal: &CameraCalibration, names: &[String], svg: &mut String) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let [w, h] = match cal.camera.image_size {
        Some([w, h]) if w > 0 && h > 0 => [f64::from(w), f64::from(h)],
        _ => {
            // No size: the centres' extent.
            let (mut w, mut h) = (1.0f64, 1.0f64);
            for p in cal.views.iter().flat_map(|v| &v.centres) {
                if p.x.is_finite() && p.y.is_finite() {
                    w = w.max(p.x + 1.0);
                    h = h.max(p.y + 1.0);
                }
            }
            [w.ceil(), h.ceil()]
        }
    };
    let n = cal.views.len();
    // The longest residual of a centre that took part in the fit.
    let mut longest = 0.0f64;
    for v in cal.views.iter().filter(|v| v.used) {
        for (i, r) in v.identified.iter().zip(&v.residuals_px) {
            if !v.outliers.contains(i) && r.norm().is_finite() {
                longest = longest.max(r.norm());
            }
        }
    }
    let (scale_text, scale) = residual_scale(longest, w);

    let s = (IMAGE_BOX / w).min(IMAGE_BOX / h);
    let caption_h = 22.0;
    let chrome = f64::from(2 * MARGIN + X_LABELS) + caption_h;
    let left_h = (h * s + chrome).ceil() as u32;
    let right_h = 2 * MARGIN + X_LABELS + 22 + ROW_H * n.max(4) as u32;
    let height = left_h.max(right_h) + LEGEND_H;
    let width = LEFT_W + RIGHT_W;

    let root = SVGBackend::with_string(svg, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (panels, legend) = root.split_vertically(height - LEGEND_H);
    let (left, right) = panels.split_horizontally(LEFT_W);
    let (left, _) = left.split_vertically(left_h);

    // (a) The image: coverage and residuals.
    let area = left
        .titled(
            &format!("detected centres and residuals x {scale_text} (px)"),
            ("sans-serif", 16),
        )
        .map_err(|x| e(&x))?;
    let (aw, ah) = area.dim_in_pixel();
    let pw = f64::from(aw) - f64::from(2 * MARGIN + Y_LABELS);
    let ph = f64::from(ah) - f64::from(2 * MARGIN + X_LABELS);
    let ppu = (pw / w).min(ph / h).max(1e-9);
    let (cx, cy) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let (hx, hy) = (pw / ppu / 2.0, ph / ppu / 2.0);
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        // y down, as in the image.
        .build_cartesian_2d((cx - hx)..(cx + hx), (cy + hy)..(cy - hy))
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc("x (px)")
        .y_desc("y (px)")
        .draw()
        .map_err(|x| e(&x))?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(-0.5, -0.5), (w - 0.5, h - 0.5)],
            BLACK.stroke_width(1),
        )))
        .map_err(|x| e(&x))?;
    let finite = |p: &Point2<f64>| p.x.is_finite() && p.y.is_finite();
    // Views not used first, underneath.
    for v in cal.views.iter().filter(|v| !v.used) {
        chart
            .draw_series(
                v.centres
                    .iter()
                    .filter(|p| finite(p))
                    .map(|p| Circle::new((p.x, p.y), 2, GREY.filled())),
            )
            .map_err(|x| e(&x))?;
    }
    for (k, v) in cal.views.iter().enumerate().filter(|(_, v)| v.used) {
        let colour = view_colour(k);
        let lines = v
            .identified
            .iter()
            .zip(&v.centres)
            .zip(&v.residuals_px)
            .filter(|((i, p), r)| {
                !v.outliers.contains(i) && finite(p) && r.x.is_finite() && r.y.is_finite()
            })
            .map(|((_, p), r)| {
                PathElement::new(
                    vec![(p.x, p.y), (p.x + scale * r.x, p.y + scale * r.y)],
                    colour.stroke_width(1),
                )
            });
        chart.draw_series(lines).map_err(|x| e(&x))?;
        chart
            .draw_series(
                v.centres
                    .iter()
                    .filter(|p| finite(p))
                    .map(|p| Circle::new((p.x, p.y), 2, colour.filled())),
            )
            .map_err(|x| e(&x))?;
        let crosses = v
            .identified
            .iter()
            .zip(&v.centres)
            .filter(|(i, p)| v.outliers.contains(i) && finite(p))
            .map(|(_, p)| Cross::new((p.x, p.y), 4, RED.stroke_width(2)));
        chart.draw_series(crosses).map_err(|x| e(&x))?;
    }

    // (b) Each view's RMS.
    let labels: Vec<String> = (0..n)
        .map(|k| view_label(k, names.get(k).map_or("", String::as_str)))
        .collect();
    let label_w = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let label_area = (12.0 + 5.5 * label_w as f64).clamp(40.0, 200.0) as u32;
    let worst = cal
        .views
        .iter()
        .filter(|v| v.used && v.rms_px.is_finite())
        .map(|v| v.rms_px)
        .fold(cal.rms_px.max(0.0), f64::max);
    let top = if worst.is_finite() && worst > 0.0 {
        worst * 1.25
    } else {
        1.0
    };
    let (right, _) = right.split_vertically(right_h);
    let rows = n.max(1) as f64;
    let mut chart = ChartBuilder::on(&right)
        .caption("RMS per view (px)", ("sans-serif", 16))
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(label_area)
        .build_cartesian_2d(0.0..top, (rows - 0.5)..-0.5)
        .map_err(|x| e(&x))?;
    let label_of = |y: &f64| {
        let k = y.round();
        if (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
            labels[k as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n.max(1))
        .y_label_formatter(&label_of)
        .x_desc("RMS of the detected centres from the model (px)")
        .draw()
        .map_err(|x| e(&x))?;
    // A note in a view's row, just right of the axis.
    let note = |text: &str, k: usize, colour: &'static RGBColor| {
        EmptyElement::at((0.0, k as f64))
            + Text::new(
                text.to_owned(),
                (6, 0),
                TextStyle::from(("sans-serif", 12).into_font())
                    .color(colour)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            )
    };
    for (k, v) in cal.views.iter().enumerate() {
        if v.used && v.rms_px.is_finite() {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(0.0, k as f64 - 0.35), (v.rms_px, k as f64 + 0.35)],
                    view_colour(k).filled(),
                )))
                .map_err(|x| e(&x))?;
        } else if v.outlier_view {
            chart
                .draw_series(std::iter::once(note(
                    "outlier view: left out of the fit",
                    k,
                    &RED,
                )))
                .map_err(|x| e(&x))?;
        } else if !v.used {
            chart
                .draw_series(std::iter::once(note("not used", k, &GREY)))
                .map_err(|x| e(&x))?;
        }
    }
    if cal.rms_px.is_finite() {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(cal.rms_px, rows - 0.5), (cal.rms_px, -0.5)],
                BLACK.stroke_width(1),
            )))
            .map_err(|x| e(&x))?;
    }

    // The legend under both panels: a black border on translucent white.
    let (lw, _) = legend.dim_in_pixel();
    let (lw, lh) = (lw as i32, LEGEND_H as i32);
    legend
        .draw(&Rectangle::new(
            [(MARGIN as i32, 4), (lw - MARGIN as i32, lh - 6)],
            WHITE.mix(0.8).filled(),
        ))
        .map_err(|x| e(&x))?;
    legend
        .draw(&Rectangle::new(
            [(MARGIN as i32, 4), (lw - MARGIN as i32, lh - 6)],
            BLACK.stroke_width(1),
        ))
        .map_err(|x| e(&x))?;
    let colour0 = view_colour(0);
    let rms_text = format!("RMS over all used views: {:.3} px", cal.rms_px);
    let residual_text = format!("residual (detected - model) x {scale_text}");
    let column = (lw - 2 * MARGIN as i32) / 3;
    let style =
        TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (slot, text) in [
        "detected centre (colour: its view, as on the right)",
        residual_text.as_str(),
        "outlier centre (left out of the fit)",
        "centre in a view not used (an outlier view too)",
        "RMS of a used view",
        rms_text.as_str(),
    ]
    .iter()
    .enumerate()
    {
        let x = MARGIN as i32 + 10 + column * (slot % 3) as i32;
        let y = 17 + 22 * (slot / 3) as i32;
        let glyph = (x + 8, y);
        match slot {
            0 => legend.draw(&Circle::new(glyph, 3, colour0.filled())),
            1 => legend.draw(&PathElement::new(
                vec![(x, y), (x + 16, y)],
                colour0.stroke_width(1),
            )),
            2 => legend.draw(&Cross::new(glyph, 4, RED.stroke_width(2))),
            3 => legend.draw(&Circle::new(glyph, 3, GREY.filled())),
            4 => legend.draw(&Rectangle::new(
                [(x + 2, y - 5), (x + 14, y + 5)],
                colour0.filled(),
            )),
            _ => legend.draw(&PathElement::new(
                vec![(x + 8, y - 7), (x + 8, y + 7)],
                BLACK.stroke_width(1),
            )),
        }
        .map_err(|x| e(&x))?;
        legend
            .draw_text(text, &style, (x + 22, y))
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_residual_scale_is_one_two_five_within_three_percent() {
        for (max_px, width, text) in [
            (0.3, 320.0, "20"),
            (0.0048, 1280.0, "5000"),
            (1.0, 1000.0, "20"),
            (0.03, 1000.0, "1000"),
            (50.0, 320.0, "0.1"),
            (0.0, 320.0, "1"),
            (f64::NAN, 320.0, "1"),
        ] {
            let (t, v) = residual_scale(max_px, width);
            assert_eq!(t, text, "{max_px} {width}");
            if max_px > 0.0 {
                let frac = v * max_px / width;
                assert!(frac <= RESIDUAL_FRACTION * (1.0 + 1e-12), "{frac}");
                assert!(frac > RESIDUAL_FRACTION / 2.5 * (1.0 - 1e-12), "{frac}");
            }
        }
    }

    #[test]
    fn labels_keep_the_end_of_long_names() {
        assert_eq!(view_label(3, "/a/b/circles-04.jpg"), "3 circles-04.jpg");
        let l = view_label(0, "a_very_long_image_name_from_the_camera_0001.png");
        assert_eq!(l.chars().count(), 26);
        assert!(l.ends_with("camera_0001.png"), "{l}");
    }
}
