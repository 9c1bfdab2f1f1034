//! Line plots as inline SVG, drawn with `plotters`' SVG backend.
//!
//! Each plot is a string starting `<svg` that goes straight into the report's HTML. The
//! backend's `xmlns` attribute is removed: inline SVG in HTML needs none, and a report names
//! no address at all (nothing to fetch, nothing that looks like a link when printed).
//!
//! The legend is a strip below the plot area, never inside it: a legend box in a corner hid a
//! quarter of a plot whose curves fill it (a sustained run's paths span their whole height).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One curve of a plot.
#[derive(Default)]
pub struct Series<'a> {
    /// Legend text; empty for a plot of one curve.
    pub label: String,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
}

/// What a plot shows.
#[derive(Default)]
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
    /// curves, in the palette's following colours unless `point_colours` says.
    pub points: Vec<Series<'a>>,
    /// The palette index of each point set, when a set stands for something with a colour of
    /// its own elsewhere (guides A and B are green and orange on the page and in every plot
    /// of the report); empty: the colours after the curves'.
    pub point_colours: Vec<usize>,
    /// Curves drawn dashed, after the others: what the data is read against (the guide faces,
    /// an identity line), not data of their own.
    pub references: Vec<Reference<'a>>,
    /// The ordinates shown, when not those of the data: curves are cut where they leave it
    /// and dots outside it left out (a zoom on part of the data, e.g. the free play between
    /// two guide faces, with the paths beyond it running off the plot).
    pub y_range: Option<(f64, f64)>,
}

/// A dashed curve of a plot.
pub struct Reference<'a> {
    pub curve: Series<'a>,
    /// The colour of the data curve (by index into `series`) it belongs to; `None`: grey, for
    /// a reference shared by all of them.
    pub colour_of: Option<usize>,
}

/// Size of every plot in SVG user units; the CSS scales it to its column. The legend strip,
/// when there is one, adds its rows below `HEIGHT`.
const WIDTH: u32 = 560;
const HEIGHT: u32 = 300;

/// The font of tick labels, axis descriptions and legend entries, in plotters' sizes (written
/// to the SVG as `font-size` s/1.24). Chosen for print: two plots to a row of the A4 text
/// column (186 mm) make one user unit ~0.16 mm, so 19 prints at ~7 pt, a little under the
/// captions' 8.5 pt (15 printed at 5.6 pt, too small to read on paper).
const TEXT_FONT: u32 = 19;
/// The plot's title, above it.
const TITLE_FONT: u32 = 22;

/// Legend rows: their height, the font size, the width of an entry's sample.
const LEGEND_ROW: u32 = 26;
const LEGEND_FONT: u32 = TEXT_FONT;
const LEGEND_SAMPLE: i32 = 22;

/// Dash and gap of a reference curve, in SVG user units.
const DASH: (u32, u32) = (6, 4);

/// Grey of the references shared by all curves.
const REFERENCE_GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);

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

/// How a legend entry shows its curve.
enum Sample {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
}

/// The colour of point set `i` of `plot` (see [`Plot::point_colours`]).
fn point_colour(plot: &Plot<'_>, i: usize) -> RGBColor {
    let index = plot.point_colours.get(i).copied().unwrap_or(plot.series.len() + i);
    PALETTE[index % PALETTE.len()]
}

/// The legend's entries: every labelled curve, reference and point set, in drawing order.
fn legend_entries<'p>(plot: &'p Plot<'_>) -> Vec<(Sample, &'p str)> {
    let series = plot.series.iter().enumerate().map(|(i, s)| (Sample::Line(PALETTE[i % PALETTE.len()]), s));
    let references = plot.references.iter().map(|r| (Sample::Dashed(reference_colour(r)), &r.curve));
    let points = plot.points.iter().enumerate().map(|(i, s)| (Sample::Dot(point_colour(plot, i)), s));
    series
        .chain(references)
        .chain(points)
        .filter(|(_, s)| !s.label.is_empty())
        .map(|(k, s)| (k, s.label.as_str()))
        .collect()
}

fn reference_colour(r: &Reference<'_>) -> RGBColor {
    r.colour_of.map_or(REFERENCE_GREY, |i| PALETTE[i % PALETTE.len()])
}

/// Width of a legend entry in SVG user units: its sample, its text, the space to the next
/// entry. The SVG backend writes a font of size s as `font-size` s/1.24, and sans-serif
/// averages about 0.55 of that per character: 0.45·s, a little more to be safe.
fn entry_width(label: &str) -> i32 {
    LEGEND_SAMPLE + 6 + (label.chars().count() as i32 * LEGEND_FONT as i32 * 10) / 20 + 18
}

/// The legend's entries laid out in rows across the plot's width: the entries' left edges,
/// by row.
fn legend_rows(entries: &[(Sample, &str)]) -> Vec<Vec<(i32, usize)>> {
    let usable = WIDTH as i32 - 20;
    let mut rows: Vec<Vec<(i32, usize)>> = Vec::new();
    let mut x = usable;
    for (k, (_, label)) in entries.iter().enumerate() {
        let w = entry_width(label);
        if x + w > usable && x > 0 {
            rows.push(Vec::new());
            x = 0;
        }
        rows.last_mut().expect("a row was started").push((x, k));
        x += w;
    }
    rows
}

/// The parts of the polyline `points` inside `lo..=hi` in y, each a polyline of its own,
/// the points where it leaves and re-enters the range interpolated on its segments.
fn clipped(points: &[(f64, f64)], (lo, hi): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    if let [p] = points {
        return if (lo..=hi).contains(&p.1) { vec![vec![*p]] } else { Vec::new() };
    }
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    // Whether the last run reaches the current segment's first point.
    let mut open = false;
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let dy = y1 - y0;
        // The segment's visible part, as fractions of it.
        let (t0, t1) = if dy == 0.0 {
            if (lo..=hi).contains(&y0) {
                (0.0, 1.0)
            } else {
                (1.0, 0.0)
            }
        } else {
            let (a, b) = ((lo - y0) / dy, (hi - y0) / dy);
            (a.min(b).max(0.0), a.max(b).min(1.0))
        };
        if t0 > t1 {
            open = false;
            continue;
        }
        let at = |t: f64| match t {
            0.0 => w[0],
            1.0 => w[1],
            t => (x0 + (x1 - x0) * t, y0 + dy * t),
        };
        if !(open && t0 == 0.0) {
            runs.push(vec![at(t0)]);
        }
        runs.last_mut().expect("a run was started").push(at(t1));
        open = t1 == 1.0;
    }
    runs
}

fn draw(plot: &Plot<'_>, out: &mut String) -> Result<(), String> {
    let e = |err: &dyn std::fmt::Display| err.to_string();
    let all = || plot.series.iter().chain(&plot.points).chain(plot.references.iter().map(|r| &r.curve));
    let (x0, x1) = range(all().flat_map(|s| s.x.iter().copied()), !plot.points.is_empty());
    let (y0, y1) = plot.y_range.unwrap_or_else(|| range(all().flat_map(|s| s.y.iter().copied()), true));
    let entries = legend_entries(plot);
    let rows = legend_rows(&entries);
    let legend_height = if rows.is_empty() { 0 } else { rows.len() as u32 * LEGEND_ROW + 8 };
    let root = SVGBackend::with_string(out, (WIDTH, HEIGHT + legend_height)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (area, legend) = root.split_vertically(HEIGHT);
    let mut chart = ChartBuilder::on(&area)
        .caption(&plot.title, ("sans-serif", TITLE_FONT))
        .margin(10)
        .margin_right(26)
        .x_label_area_size(52)
        .y_label_area_size(84)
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
        .label_style(("sans-serif", TEXT_FONT))
        .axis_desc_style(("sans-serif", TEXT_FONT))
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .draw()
        .map_err(|x| e(&x))?;
    let grey = RGBColor(0x88, 0x88, 0x88);
    for &m in plot.markers.iter().filter(|m| (x0..=x1).contains(*m)) {
        chart
            .draw_series(DashedLineSeries::new([(m, y0), (m, y1)], 4, 4, grey.stroke_width(1)))
            .map_err(|x| e(&x))?;
    }
    let finite = |s: &Series<'_>| -> Vec<(f64, f64)> {
        s.x.iter().copied().zip(s.y.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite()).collect()
    };
    // The polylines of a curve: the curve itself, or its parts inside a y range given.
    let runs = |s: &Series<'_>| match plot.y_range {
        None => vec![finite(s)],
        Some(r) => clipped(&finite(s), r),
    };
    for (i, s) in plot.series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        for run in runs(s) {
            chart.draw_series(LineSeries::new(run, colour.stroke_width(2))).map_err(|x| e(&x))?;
        }
    }
    for r in &plot.references {
        let colour = reference_colour(r);
        for run in runs(&r.curve) {
            chart
                .draw_series(DashedLineSeries::new(run, DASH.0, DASH.1, colour.stroke_width(2)))
                .map_err(|x| e(&x))?;
        }
    }
    for (i, s) in plot.points.iter().enumerate() {
        let colour = point_colour(plot, i);
        let shown: Vec<(f64, f64)> = finite(s).into_iter().filter(|(_, y)| (y0..=y1).contains(y)).collect();
        // A few dots are drawn larger, to be found on the curves they mark; many stay small, not
        // to merge into a blot.
        let radius = if shown.len() <= 60 { 3 } else { 2 };
        chart
            .draw_series(shown.into_iter().map(|p| Circle::new(p, radius, colour.filled())))
            .map_err(|x| e(&x))?;
    }
    for (row, entries_of_row) in rows.iter().enumerate() {
        let y = 4 + row as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
        for &(left, k) in entries_of_row {
            let x = 10 + left;
            let (sample, label) = &entries[k];
            match *sample {
                Sample::Line(c) => {
                    legend.draw(&PathElement::new(vec![(x, y), (x + LEGEND_SAMPLE, y)], c.stroke_width(2)))
                }
                Sample::Dashed(c) => {
                    let (dash, gap) = (DASH.0 as i32, DASH.1 as i32);
                    (0..LEGEND_SAMPLE).step_by((dash + gap) as usize).try_for_each(|a| {
                        let b = (a + dash).min(LEGEND_SAMPLE);
                        legend.draw(&PathElement::new(vec![(x + a, y), (x + b, y)], c.stroke_width(2)))
                    })
                }
                Sample::Dot(c) => legend.draw(&Circle::new((x + LEGEND_SAMPLE / 2, y), 3, c.filled())),
            }
            .map_err(|x| e(&x))?;
            let style =
                ("sans-serif", LEGEND_FONT).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
            legend
                .draw(&Text::new(label.to_string(), (x + LEGEND_SAMPLE + 6, y), style))
                .map_err(|x| e(&x))?;
        }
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
            ..Default::default()
        };
        let s = svg(&plot);
        assert!(s.starts_with("<svg"), "{s}");
        assert!(!s.contains("http"), "{s}");
        assert!(s.contains("<polyline") || s.contains("<path"), "{s}");
        assert!(s.contains(&format!("height=\"{HEIGHT}\"")), "no legend, no strip: {s}");
    }

    /// Every text of a plot prints at 7 pt or more: a plot is drawn across half the A4 text
    /// column, (186 mm − the 4 mm gap)/2 over `WIDTH` user units (`report::mod`'s `.figs`).
    #[test]
    fn every_text_prints_at_seven_points_or_more() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let plot = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series { label: "a curve".into(), x: &x, y: x.iter().map(|v| v.sin()).collect() }],
            ..Default::default()
        };
        let s = svg(&plot);
        let mm_per_unit = (186.0 - 4.0) / 2.0 / f64::from(WIDTH);
        let sizes: Vec<f64> = s
            .match_indices("font-size=\"")
            .map(|(i, m)| {
                let v = &s[i + m.len()..];
                v[..v.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        assert!(sizes.len() >= 10, "ticks, axis descriptions, title, legend: {sizes:?}");
        for size in sizes {
            let points = size * mm_per_unit / 25.4 * 72.0;
            assert!(points >= 7.0, "{size} user units print at {points:.1} pt");
        }
    }

    /// The `y` of every `<text>` with `label` as its content.
    fn text_y(svg: &str, label: &str) -> Vec<f64> {
        svg.match_indices(&format!(">\n{label}\n</text>"))
            .map(|(end, _)| {
                let tag = &svg[svg[..end].rfind("<text").unwrap()..end];
                let y = &tag[tag.find(" y=\"").unwrap() + 4..];
                y[..y.find('"').unwrap()].parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn the_legend_is_below_the_plot_area() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let plot = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![
                Series { label: "first curve".into(), x: &x, y: x.iter().map(|v| v.sin()).collect() },
                Series { label: "second curve".into(), x: &x, y: x.iter().map(|v| v.cos()).collect() },
            ],
            references: vec![Reference {
                curve: Series { label: "a face".into(), x: &x, y: vec![0.5; x.len()] },
                colour_of: None,
            }],
            points: vec![Series { label: "dots".into(), x: &x[..3], y: vec![0.0; 3] }],
            ..Default::default()
        };
        let s = svg(&plot);
        for label in ["first curve", "second curve", "a face", "dots"] {
            let y = text_y(&s, label);
            assert!(y.len() == 1 && y[0] > f64::from(HEIGHT), "{label} at {y:?}: below the plot area");
        }
        assert!(!s.contains(&format!("height=\"{HEIGHT}\"")), "the strip adds to the height");
    }

    #[test]
    fn a_long_legend_wraps_into_rows() {
        let x = [0.0, 1.0];
        let series = (0..8)
            .map(|i| Series { label: format!("a rather long legend entry {i}"), x: &x, y: vec![0.0, 1.0] })
            .collect();
        let s = svg(&Plot { title: "t".into(), series, ..Default::default() });
        let rows: std::collections::BTreeSet<u64> =
            (0..8).map(|i| text_y(&s, &format!("a rather long legend entry {i}"))[0] as u64).collect();
        assert!(rows.len() >= 3, "rows at {rows:?}");
    }

    #[test]
    fn a_y_range_cuts_curves_where_they_leave_it() {
        // Up through the range and out, back in, a point on its edge.
        let runs = clipped(&[(0.0, -2.0), (1.0, 0.0), (2.0, 2.0), (3.0, 0.5), (4.0, 1.0)], (-1.0, 1.0));
        assert_eq!(
            runs,
            vec![
                vec![(0.5, -1.0), (1.0, 0.0), (1.5, 1.0)],
                vec![(2.0 + 1.0 / 1.5, 1.0), (3.0, 0.5), (4.0, 1.0)]
            ]
        );
        assert!(clipped(&[(0.0, 2.0), (1.0, 3.0)], (-1.0, 1.0)).is_empty());
        assert_eq!(clipped(&[(0.0, 2.0), (1.0, -2.0)], (-1.0, 1.0)), vec![vec![(0.25, 1.0), (0.75, -1.0)]]);
        assert_eq!(clipped(&[(0.0, 0.0)], (-1.0, 1.0)), vec![vec![(0.0, 0.0)]]);
    }
}
