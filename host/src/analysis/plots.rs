//! PNG plots (plotters, with an embedded DejaVu font so no system font is
//! needed): named series of points or lines, one colour each, with a legend.

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The font family the plots use.
const FONT: &str = "sans-serif";

/// Registers the embedded font with plotters, once per process.
fn register_font() {
    static REGISTERED: Once = Once::new();
    REGISTERED.call_once(|| {
        // The embedded DejaVu Sans is a valid font, so registering it cannot fail.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A dot per point.
    Points,
    /// Small dots, for dense point clouds.
    Cloud,
    /// A line through the points in order.
    Line,
}

/// One named set of points.
pub struct Series<'a> {
    /// Its legend.
    pub name: &'a str,
    /// Its points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
}

/// Distinct colours for up to eight series, then repeating.
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The range holding every value, padded by 5 % (and never empty).
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad)..(hi + pad)
}

/// Draws `series` into the PNG file `path`.
pub fn plot(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    series: &[Series<'_>],
) -> Result<(), String> {
    register_font();
    let fail = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let xs = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let ys = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(xs, ys)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc(axes.0)
        .y_desc(axes.1)
        .label_style((FONT, 16))
        .draw()
        .map_err(|e| fail(&e))?;
    for (k, s) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let drawn = match s.style {
            Style::Points | Style::Cloud => {
                let (size, alpha) = if s.style == Style::Points {
                    (4, 0.8)
                } else {
                    (1, 0.4)
                };
                chart.draw_series(
                    s.points
                        .iter()
                        .map(move |&p| Circle::new(p, size, colour.mix(alpha).filled())),
                )
            }
            Style::Line => chart.draw_series(LineSeries::new(
                s.points.iter().copied(),
                colour.stroke_width(2),
            )),
        };
        drawn
            .map_err(|e| fail(&e))?
            .label(s.name)
            .legend(move |(x, y)| Circle::new((x, y), 5, colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 18))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_is_a_png_of_the_asked_size() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.png");
        let series = [
            Series {
                name: "a",
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                style: Style::Line,
            },
            Series {
                name: "b",
                points: vec![(0.5, 0.5)],
                style: Style::Points,
            },
        ];
        plot(&path, "test", ("x", "y"), &series).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((width, height), (900, 700));
    }
}
