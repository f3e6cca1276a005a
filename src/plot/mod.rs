//! Chart rendering: line charts with shaded P10-P90 fans and dashed reference lines, as PNG
//! (in memory, so the caller can write it atomically) and SVG. Text is drawn with plotters'
//! ab_glyph renderer and an embedded font (a Latin/Greek subset of DejaVu Sans,
//! `data/fonts/`), so charts render the same on a machine without system fonts.
//!
//! Knows charts, not trackdet's tables: `planner` builds the `Chart`s. Depends on nothing in
//! the crate but `error`; never touches files.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

/// DejaVu Sans, subset (see data/fonts/README.md; Bitstream Vera licence next to it).
const FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans-subset.ttf");

/// Colours of successive series (colour-blind-safe Okabe-Ito order).
const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// One line, optionally with a band (low, high) around it.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Abscissae, in the x axis's unit.
    pub x: Vec<f64>,
    /// Ordinates, one per x.
    pub y: Vec<f64>,
    /// Lower and upper edges of a band (e.g. P10-P90), one pair per x.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
}

/// A horizontal reference line (e.g. an intervention limit).
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Legend entry.
    pub label: String,
    /// Height, in the y axis's unit.
    pub y: f64,
}

/// A vertical reference line (e.g. a route segment's start), labelled at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Text at the top of the line.
    pub label: String,
    /// Position, in the x axis's unit.
    pub x: f64,
}

/// A line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Axis descriptions with units, e.g. "time (years)".
    pub x_label: String,
    /// The y axis's description with its unit.
    pub y_label: String,
    /// The lines, in legend order.
    pub series: Vec<Series>,
    /// Horizontal reference lines (dashed).
    pub levels: Vec<Level>,
    /// Vertical marks across the plot (linear x axes).
    pub marks: Vec<Mark>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Start a linear y axis at zero.
    pub y_from_zero: bool,
    /// Where the legend goes (away from the data).
    pub legend: Corner,
}

/// A corner of the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    /// Upper left.
    UpperLeft,
    /// Lower right.
    LowerRight,
}

/// Allowed image sizes (pixels, each side).
pub const SIZES: std::ops::RangeInclusive<u32> = 200..=4000;

fn check_size((width, height): (u32, u32)) -> Result<()> {
    if SIZES.contains(&width) && SIZES.contains(&height) {
        Ok(())
    } else {
        Err(Error::input(format!(
            "image size {width} x {height} px: allowed {} to {} px each side",
            SIZES.start(),
            SIZES.end()
        )))
    }
}

fn register_font() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Format(
            "the embedded chart font could not be loaded".into(),
        ))
    }
}

/// The chart as a PNG image of `size` (width, height) pixels.
pub fn png(chart: &Chart, size: (u32, u32)) -> Result<Vec<u8>> {
    check_size(size)?;
    register_font()?;
    let (width, height) = size;
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        draw(&root, chart).map_err(|e| Error::Format(format!("chart '{}': {e}", chart.title)))?;
    }
    let mut bytes = Vec::new();
    let png_error = |e: png::EncodingError| Error::Format(format!("chart '{}': {e}", chart.title));
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_filter(png::FilterType::Paeth);
    let mut writer = encoder.write_header().map_err(png_error)?;
    writer.write_image_data(&pixels).map_err(png_error)?;
    writer.finish().map_err(png_error)?;
    Ok(bytes)
}

/// The chart as an SVG document of `size` (width, height) pixels.
pub fn svg(chart: &Chart, size: (u32, u32)) -> Result<String> {
    check_size(size)?;
    register_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw(&root, chart).map_err(|e| Error::Format(format!("chart '{}': {e}", chart.title)))?;
    }
    Ok(text)
}

/// Axis range of `values` with 5 % padding; a single value gets +-0.5.
fn range(values: impl Iterator<Item = f64>, from_zero: bool) -> std::ops::Range<f64> {
    let (mut low, mut high) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !low.is_finite() {
        return 0.0..1.0;
    }
    if from_zero {
        low = low.min(0.0);
    }
    if high - low < 1e-12 {
        return (low - 0.5)..(high + 0.5);
    }
    let pad = 0.05 * (high - low);
    high += pad;
    if !(from_zero && low == 0.0) {
        low -= pad;
    }
    low..high
}

/// Values as plotted: log10 on a log axis (non-positive values dropped as NaN).
fn scaled(values: &[f64], log: bool) -> Vec<f64> {
    values
        .iter()
        .map(|&v| match (log, v > 0.0) {
            (false, _) => v,
            (true, true) => v.log10(),
            (true, false) => f64::NAN,
        })
        .collect()
}

/// Tick text: the value, or 10^v on a log axis.
fn tick(value: f64, log: bool) -> String {
    let v = if log { 10f64.powf(value) } else { value };
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&v.abs()) {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

type Points = Vec<(f64, f64)>;

/// Plotted series: line points and band polygon, in axis coordinates, NaNs dropped.
fn geometry(series: &Series, chart: &Chart) -> (Points, Option<Points>) {
    let x = scaled(&series.x, chart.log_x);
    let y = scaled(&series.y, chart.log_y);
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let line: Points = x.iter().copied().zip(y).filter(finite).collect();
    let band = series.band.as_ref().map(|(low, high)| {
        let low = scaled(low, chart.log_y);
        let high = scaled(high, chart.log_y);
        let mut polygon: Points = x.iter().copied().zip(low).filter(finite).collect();
        let upper: Points = x.iter().copied().zip(high).filter(finite).collect();
        polygon.extend(upper.into_iter().rev());
        polygon
    });
    (line, band)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let shapes: Vec<(Points, Option<Points>)> =
        chart.series.iter().map(|s| geometry(s, chart)).collect();
    let all = || {
        shapes
            .iter()
            .flat_map(|(line, band)| line.iter().chain(band.iter().flatten()))
    };
    let x_range = range(all().map(|p| p.0), false);
    let levels: Vec<f64> = chart
        .levels
        .iter()
        .map(|l| scaled(&[l.y], chart.log_y)[0])
        .collect();
    let y_range = range(
        all().map(|p| p.1).chain(levels.iter().copied()),
        chart.y_from_zero && !chart.log_y,
    );
    let mut area = ChartBuilder::on(root)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())?;
    let (log_x, log_y) = (chart.log_x, chart.log_y);
    // On a log axis, about one label per decade so ticks land on powers of ten.
    let labels = |log: bool, range: &std::ops::Range<f64>| {
        if log {
            ((range.end - range.start).ceil() as usize + 1).max(2)
        } else {
            10
        }
    };
    area.configure_mesh()
        .x_labels(labels(log_x, &x_range))
        .y_labels(labels(log_y, &y_range))
        .max_light_lines(4)
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .x_label_formatter(&|v| tick(*v, log_x))
        .y_label_formatter(&|v| tick(*v, log_y))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for (i, (series, (line, band))) in chart.series.iter().zip(shapes).enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        if let Some(polygon) = band {
            area.draw_series(std::iter::once(Polygon::new(
                polygon,
                colour.mix(0.2).filled(),
            )))?;
        }
        area.draw_series(LineSeries::new(line, colour.stroke_width(2)))?
            .label(series.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3))
            });
    }
    for (level, y) in chart.levels.iter().zip(levels) {
        let points = vec![(x_range.start, y), (x_range.end, y)];
        area.draw_series(DashedLineSeries::new(points, 10, 6, BLACK.stroke_width(1)))?
            .label(level.label.as_str())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], BLACK.stroke_width(1)));
    }
    let grey = RGBColor(110, 110, 110);
    // Labels of neighbouring marks alternate between two heights, so close marks stay legible.
    let step = 0.05 * (y_range.end - y_range.start);
    let marks = chart.marks.iter().filter(|m| x_range.contains(&m.x));
    for (i, mark) in marks.enumerate() {
        let points = vec![(mark.x, y_range.start), (mark.x, y_range.end)];
        area.draw_series(DashedLineSeries::new(points, 6, 4, grey.stroke_width(1)))?;
        area.draw_series(std::iter::once(Text::new(
            mark.label.clone(),
            (mark.x, y_range.end - (i % 2) as f64 * step),
            ("sans-serif", 13).into_font().color(&grey),
        )))?;
    }
    area.configure_series_labels()
        .position(match chart.legend {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
        })
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Chart {
        Chart {
            title: "test".into(),
            x_label: "time (years)".into(),
            y_label: "SD D1 (mm)".into(),
            series: vec![Series {
                label: "a".into(),
                x: vec![0.0, 1.0, 2.0],
                y: vec![1.0, 1.5, 2.0],
                band: Some((vec![0.8, 1.2, 1.6], vec![1.2, 1.8, 2.4])),
            }],
            levels: vec![Level {
                label: "limit".into(),
                y: 2.2,
            }],
            marks: vec![Mark {
                label: "bridge".into(),
                x: 1.2,
            }],
            log_x: false,
            log_y: false,
            y_from_zero: true,
            legend: Corner::UpperLeft,
        }
    }

    #[test]
    fn png_has_the_size_and_more_than_one_colour() {
        let bytes = png(&chart(), (640, 400)).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!((info.width, info.height), (640, 400));
        let distinct: std::collections::BTreeSet<&[u8]> = pixels.chunks(3).collect();
        assert!(distinct.len() > 20, "{} colours", distinct.len());
        assert!(png(&chart(), (10, 400)).is_err());
    }

    #[test]
    fn svg_is_an_svg_document_with_the_labels() {
        let text = svg(&chart(), (640, 400)).unwrap();
        assert!(text.contains("<svg") && text.contains("SD D1 (mm)"));
    }

    #[test]
    fn ranges_and_ticks() {
        assert_eq!(range([1.0, 3.0].into_iter(), true), 0.0..3.15);
        assert_eq!(range(std::iter::empty(), false), 0.0..1.0);
        assert_eq!(tick(2.0, true), "100");
        assert_eq!(tick(-6.0, true), "1e-6");
        assert_eq!(tick(1.25, false), "1.25");
    }
}
