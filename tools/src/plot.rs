//! The house style of the studies' SVG plots (plotters).

use plotters::coord::CoordTranslate;
use plotters::prelude::*;

/// The series legend every plot uses: a black border on a translucent white box.
///
/// # Errors
/// The backend's drawing error, as text.
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(|e| e.to_string())
}

/// A chart of one value per index (trial, pose) on a log scale: the studies' layout
/// (16 px caption, 10 px margin, 35 / 60 px label areas), x from -0.5 to `n - 0.5`,
/// y from `lo` to `hi`, with its mesh drawn.
///
/// # Errors
/// The backend's drawing error, as text.
pub fn index_log_chart<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    n: f64,
    (lo, hi): (f64, f64),
    (x_desc, y_desc): (&str, &str),
) -> Result<
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, LogCoord<f64>>>,
    String,
> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..n - 0.5, (lo..hi).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// A labelled series: a line of width 2 through `points` with a filled dot of radius 3 at
/// each, and its legend entry (a short line in its colour).
///
/// # Errors
/// The backend's drawing error, as text.
pub fn draw_marked_line<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    points: &[(f64, f64)],
    label: &str,
    colour: RGBColor,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart
        .draw_series(LineSeries::new(points.to_vec(), colour.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
    chart
        .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
        .map_err(|e| e.to_string())?;
    Ok(())
}
