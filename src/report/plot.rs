//! Line plots as inline SVG, drawn with `plotters`' SVG backend.
//!
//! Each plot is a string starting `<svg` that goes straight into the report's HTML. The
//! backend's `xmlns` attribute is removed: inline SVG in HTML needs none, and a report names
//! no address at all (nothing to fetch, nothing that looks like a link when printed).

use plotters::prelude::*;

/// One curve of a plot.
pub struct Series<'a> {
    /// Legend text; empty for a plot of one curve.
    pub label: String,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
}

/// What a plot shows.
pub struct Plot<'a> {
    /// Caption above the plot.
    pub title: String,
    /// Axis descriptions, with units.
    pub x_label: String,
    /// Axis descriptions, with units.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series<'a>>,
    /// Vertical dashed lines (e.g. buntons at integer spans), in x units.
    pub markers: Vec<f64>,
    /// Point sets drawn as dots (scatter: a return map, contacts marked on a path), after the
    /// curves, in the palette's following colours.
    pub points: Vec<Series<'a>>,
}

/// Size of every plot in SVG user units; the CSS scales it to its column.
const WIDTH: u32 = 560;
const HEIGHT: u32 = 300;

/// A colour palette that stays distinct when printed in grey.
const PALETTE: [RGBColor; 6] = [
    RGBColor(0x1f, 0x4e, 0x9c),
    RGBColor(0xc4, 0x3c, 0x1c),
    RGBColor(0x2e, 0x8b, 0x3a),
    RGBColor(0x7b, 0x3f, 0x9e),
    RGBColor(0xb8, 0x86, 0x0b),
    RGBColor(0x33, 0x33, 0x33),
];

/// Range of `values` (finite ones), padded by 5 %, never empty.
fn range(values: impl Iterator<Item = f64>, pad: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1e-300) {
        let d = if hi == 0.0 { 1.0 } else { hi.abs() * 0.1 };
        return (lo - d, hi + d);
    }
    if pad {
        let d = (hi - lo) * 0.05;
        (lo - d, hi + d)
    } else {
        (lo, hi)
    }
}

/// A tick label: at most four significant digits, no trailing zeros, exponent when large.
pub fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The plot as an inline `<svg>` element, or a short note when it cannot be drawn.
pub fn svg(plot: &Plot<'_>) -> String {
    let mut out = String::new();
    match draw(plot, &mut out) {
        Ok(()) => out.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1),
        Err(e) => format!("<p class=\"note\">The plot could not be drawn: {}</p>", super::escape(&e)),
    }
}

fn draw(plot: &Plot<'_>, out: &mut String) -> Result<(), String> {
    let e = |err: &dyn std::fmt::Display| err.to_string();
    let all = || plot.series.iter().chain(&plot.points);
    let (x0, x1) = range(all().flat_map(|s| s.x.iter().copied()), !plot.points.is_empty());
    let (y0, y1) = range(all().flat_map(|s| s.y.iter().copied()), true);
    let root = SVGBackend::with_string(out, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(10)
        .margin_right(26)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .x_labels(7)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .draw()
        .map_err(|x| e(&x))?;
    let grey = RGBColor(0x88, 0x88, 0x88);
    for &m in plot.markers.iter().filter(|m| (x0..=x1).contains(*m)) {
        chart
            .draw_series(DashedLineSeries::new([(m, y0), (m, y1)], 4, 4, grey.stroke_width(1)))
            .map_err(|x| e(&x))?;
    }
    let labelled = all().any(|s| !s.label.is_empty());
    for (i, s) in plot.series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let points =
            s.x.iter().copied().zip(s.y.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let drawn = chart.draw_series(LineSeries::new(points, colour.stroke_width(2))).map_err(|x| e(&x))?;
        if labelled && !s.label.is_empty() {
            drawn
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
        }
    }
    for (i, s) in plot.points.iter().enumerate() {
        let colour = PALETTE[(plot.series.len() + i) % PALETTE.len()];
        let points =
            s.x.iter().copied().zip(s.y.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let drawn =
            chart.draw_series(points.map(|p| Circle::new(p, 2, colour.filled()))).map_err(|x| e(&x))?;
        if labelled && !s.label.is_empty() {
            drawn.label(s.label.clone()).legend(move |(x, y)| Circle::new((x + 8, y), 3, colour.filled()));
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(grey)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.5), "0.5");
        assert_eq!(tick(12.25), "12.25");
        assert_eq!(tick(1234.6), "1235");
        assert_eq!(tick(250000.0), "2.50e5");
        assert_eq!(tick(-0.0125), "-0.0125");
    }

    #[test]
    fn a_plot_is_an_svg_without_addresses() {
        let x = [0.0, 1.0, 2.0];
        let plot = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series { label: String::new(), x: &x, y: vec![0.0, 1.0, 0.5] }],
            markers: vec![1.0],
            points: Vec::new(),
        };
        let s = svg(&plot);
        assert!(s.starts_with("<svg"), "{s}");
        assert!(!s.contains("http"), "{s}");
        assert!(s.contains("<polyline") || s.contains("<path"), "{s}");
    }
}
