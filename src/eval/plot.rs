//! Line plots with error bars, to PNG or SVG (chosen by the file extension), shared by every
//! figure. PNGs are drawn into an RGB buffer and saved with `image`; text uses the embedded
//! DejaVu Sans, so no system fonts are needed.

use super::EvalError;
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The font every plot uses (DejaVu licence beside it in `assets/fonts/`).
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// Plot size in pixels.
pub(crate) const PLOT_SIZE_PX: (u32, u32) = (800, 560);

/// One line of a plot: a name for the legend and points `(x, y, err)`, drawn with a vertical
/// bar from `y − err` to `y + err` (err 0 draws no bar).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend's text.
    pub name: String,
    /// `(x, y, error bar)` points, in x order.
    pub points: Vec<(f64, f64, f64)>,
}

static FONT_ONCE: Once = Once::new();

/// Registers the embedded font with plotters (once); every drawing of text needs it.
pub(crate) fn register_font() {
    FONT_ONCE.call_once(|| {
        // The font is embedded, so it always parses; if not, text would fail visibly later.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> EvalError {
    EvalError::Plot {
        path: path.into(),
        message: e.to_string(),
    }
}

/// The data ranges, padded by 5 %, and never empty.
fn ranges(series: &[Series], log_x: bool) -> ((f64, f64), (f64, f64)) {
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y, e) in pts {
        if !(x.is_finite() && y.is_finite()) || (log_x && x <= 0.0) {
            continue;
        }
        let e = if e.is_finite() { e.abs() } else { 0.0 };
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y - e);
        y1 = y1.max(y + e);
    }
    if !x0.is_finite() {
        return if log_x {
            ((1.0, 10.0), (0.0, 1.0))
        } else {
            ((0.0, 1.0), (0.0, 1.0))
        };
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.5f64.max(0.05 * a.abs())
        };
        (a - d, b + d)
    };
    let x = if log_x {
        let (a, b) = if x1 > x0 {
            (x0, x1)
        } else {
            (x0 / 2.0, x1 * 2.0)
        };
        (a / 1.2, b * 1.2)
    } else {
        pad(x0, x1)
    };
    (x, pad(y0, y1))
}

/// An axis tick without a trailing `.0` and with at most three significant decimals, so
/// neighbouring labels stay short and apart.
fn tick_label(v: f64) -> String {
    if v == v.round() && v.abs() < 1e9 {
        return format!("{v:.0}");
    }
    let decimals = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    crate::media::format_decimal(v, decimals)
}

macro_rules! draw_chart {
    ($root:expr, $xr:expr, $yr:expr, $title:expr, $xl:expr, $yl:expr, $series:expr, $labels:expr) => {{
        let root = $root;
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption($title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d($xr, $yr)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_labels(7)
            .y_labels(8)
            .x_label_formatter(&|v: &f64| tick_label(*v))
            .y_label_formatter(&|v: &f64| tick_label(*v))
            .x_desc($xl)
            .y_desc($yl)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, s) in $series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let style = ShapeStyle::from(&colour).stroke_width(2);
            let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|e| e.to_string())?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, style.filled())))
                .map_err(|e| e.to_string())?;
            for &(x, y, e) in &s.points {
                if e.is_finite() && e > 0.0 {
                    chart
                        .draw_series([PathElement::new(vec![(x, y - e), (x, y + e)], style)])
                        .map_err(|e| e.to_string())?;
                    for yy in [y - e, y + e] {
                        chart
                            .draw_series([EmptyElement::at((x, yy))
                                + PathElement::new(vec![(-5, 0), (5, 0)], style)])
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
        }
        for (x, y, text) in $labels.iter() {
            chart
                .draw_series([EmptyElement::at((*x, *y))
                    + Text::new(text.clone(), (6, -18), ("sans-serif", 15))])
                .map_err(|e| e.to_string())?;
        }
        if $series.len() > 1 || $series.iter().any(|s| !s.name.is_empty()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
        Ok::<(), String>(())
    }};
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
    labels: &[(f64, f64, String)],
) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = ranges(series, log_x);
    if log_x {
        draw_chart!(
            root,
            (x0..x1).log_scale(),
            y0..y1,
            title,
            x_label,
            y_label,
            series,
            labels
        )
    } else {
        draw_chart!(
            root,
            x0..x1,
            y0..y1,
            title,
            x_label,
            y_label,
            series,
            labels
        )
    }
}

fn render(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
    labels: &[(f64, f64, String)],
) -> Result<(), EvalError> {
    register_font();
    let (w, h) = PLOT_SIZE_PX;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("png") => {
            let mut buf = vec![255u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                draw(root, title, x_label, y_label, series, log_x, labels)
                    .map_err(|e| plot_err(path, e))?;
            }
            let img = RgbImage::from_raw(w, h, buf).expect("buffer has w*h*3 bytes");
            Ok(crate::media::write_png(path, &img)?)
        }
        Some("svg") => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                draw(root, title, x_label, y_label, series, log_x, labels)
                    .map_err(|e| plot_err(path, e))?;
            }
            crate::output::write_bytes_atomic(path, svg.as_bytes())
                .map_err(|e| EvalError::io(path, e))
        }
        _ => Err(plot_err(path, "expected a .png or .svg file name")),
    }
}

/// Draws `series` as lines with points and error bars to `path` (`.png` or `.svg`).
pub fn plot_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), EvalError> {
    render(path, title, x_label, y_label, series, false, &[])
}

/// As [`plot_lines`] with a logarithmic x axis (points with x ≤ 0 are left out of the range).
pub fn plot_lines_log_x(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), EvalError> {
    render(path, title, x_label, y_label, series, true, &[])
}

/// As [`plot_lines`], with a text label drawn beside each `(x, y, text)` (e.g. the number of
/// modes at each point of Figure 5).
pub fn plot_lines_labelled(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    labels: &[(f64, f64, String)],
) -> Result<(), EvalError> {
    render(path, title, x_label, y_label, series, false, labels)
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(400.0), "400");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(31.5), "31.5");
        assert_eq!(tick_label(1234.5678), "1235");
        assert_eq!(tick_label(0.001234), "0.00123");
        assert_eq!(tick_label(-0.0001), "-0.0001");
    }
}
